/*
 * discovery_test: finding things and seeing them, through a real dsond
 * holding the demo figure, its morphs, the demo scene and the pose preset
 * (what `make run` ingests): a scene's instances listed and answered one by
 * one, the whole-cache search (names, labels, types, files, kinds; exact
 * and prefix; paged), files filtered by type and since, local matrices
 * (parent x local = world for every node of a posed figure), the SVG
 * picture of a pose (one linear map from every world position to its
 * circle, in both views), and the page at / for browsers.
 */
#include <ctype.h>
#include <jansson.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../unit/harness.h"
#include "api_client.h"
#include "sha256.h"

#define FIGURE   "/data/dsond/Demo/DemoFigure.dsf#DemoFigure"
#define SCENE    "/Scenes/dsond/DemoScene.duf"
#define INSTANCE SCENE "#DemoFigure-1"

static const struct {
    const char *url, *file;
} demo[] = {
    {"/v1/files/data/dsond/Demo/DemoFigure.dsf", "deploy/demo/DemoFigure.dsf"},
    {"/v1/files/data/dsond/Demo/Morphs/DemoMorphs.dsf", "deploy/demo/DemoMorphs.dsf"},
    {"/v1/files/Scenes/dsond/DemoScene.duf", "deploy/demo/DemoScene.duf"},
    {"/v1/files/Presets/dsond/DemoWave.duf", "deploy/demo/DemoWave.duf"},
};

static bool start_with_demo(struct api_server *s)
{
    if (!api_start(s, NULL))
        return false;
    for (size_t i = 0; i < sizeof demo / sizeof demo[0]; i++) {
        size_t len = 0;
        char *data = harness_read_file(demo[i].file, &len);
        struct api_response r;
        api_put(s, demo[i].url, data, len, &r);
        CHECK_MSG(r.status == 201, "PUT %s: %s", demo[i].file, api_describe(&r));
        api_response_free(&r);
        free(data);
    }
    return true;
}

/* GET `path` + the query built from NULL-terminated name, value pairs (values escaped). */
static void get_query(const struct api_server *s, const char *path, const char *const *pairs,
                      const char *const *headers, struct api_response *r)
{
    char target[8192];
    size_t at = (size_t)snprintf(target, sizeof target, "%s", path);
    for (size_t i = 0; pairs != NULL && pairs[i] != NULL; i += 2) {
        char *name = api_escape(pairs[i]), *value = api_escape(pairs[i + 1]);
        at += (size_t)snprintf(target + at, sizeof target - at, "%s%s=%s", i == 0 ? "?" : "&", name,
                               value);
        free(name);
        free(value);
    }
    api_request(s, "GET", target, NULL, 0, headers, r);
}

static const char *str(const json_t *object, const char *key)
{
    const char *value = api_json_str(object, key);
    return value != NULL ? value : "(none)";
}

TEST(scene_files_list_their_instances)
{
    struct api_server s;
    if (!start_with_demo(&s))
        return;
    struct api_response r;
    /* Every instance of the scene, across pages of 5, in file order. */
    json_t *all = json_array();
    char cursor[64] = "";
    for (int page = 0; page < 20; page++) {
        char target[256];
        snprintf(target, sizeof target, "/v1/files" SCENE "/nodes?limit=5%s%s",
                 cursor[0] ? "&cursor=" : "", cursor);
        api_get(&s, target, &r);
        CHECK_STATUS(r, 200);
        json_array_extend(all, json_object_get(r.json, "nodes"));
        const char *next = api_json_str(r.json, "next");
        snprintf(cursor, sizeof cursor, "%s", next != NULL ? next : "");
        api_response_free(&r);
        if (cursor[0] == '\0')
            break;
    }
    CHECK_INT(json_array_size(all), 22);
    json_t *figure = json_array_get(all, 0);
    CHECK_STR(str(figure, "uri"), INSTANCE);
    CHECK_STR(str(figure, "kind"), "instance");
    CHECK_STR(str(figure, "id"), "DemoFigure-1");
    CHECK_STR(str(figure, "name"), "DemoFigure");
    CHECK_STR(str(figure, "label"), "dsond Demo Figure");
    CHECK_STR(str(figure, "type"), "figure");
    CHECK_STR(str(figure, "definition"), FIGURE);
    CHECK(json_is_false(json_object_get(figure, "stand_in")));
    CHECK(json_is_null(json_object_get(figure, "parent")));
    json_t *hip = json_array_get(all, 1);
    CHECK_STR(str(hip, "parent"), "#DemoFigure-1");
    json_decref(all);

    /* Each listed instance answers /v1/nodes?uri=, with an ETag. */
    get_query(&s, "/v1/nodes", (const char *[]){"uri", SCENE "#l_forearm-1", NULL}, NULL, &r);
    CHECK_STATUS(r, 200);
    CHECK_STR(str(r.json, "kind"), "instance");
    CHECK_STR(str(r.json, "definition"), "/data/dsond/Demo/DemoFigure.dsf#l_forearm");
    CHECK_STR(str(r.json, "parent"), SCENE "#l_upperarm-1");
    json_t *children = json_object_get(r.json, "children");
    CHECK_INT(json_array_size(children), 1);
    CHECK_STR(json_string_value(json_array_get(children, 0)), SCENE "#l_hand-1");
    json_t *override = api_json_path(r.json, "overrides.rotation.y.current_value");
    CHECK_MSG(json_number_value(override) == -45, "override %s", r.body);
    char etag[128] = "";
    CHECK(api_response_header(&r, "ETag", etag, sizeof etag));
    api_response_free(&r);
    char if_none[160];
    snprintf(if_none, sizeof if_none, "If-None-Match: %s", etag);
    get_query(&s, "/v1/nodes", (const char *[]){"uri", SCENE "#l_forearm-1", NULL},
              (const char *[]){if_none, NULL}, &r);
    CHECK_STATUS(r, 304);
    api_response_free(&r);
    /* The ids the README's examples use are these: a transform query takes them. */
    get_query(&s, "/v1/transforms",
              (const char *[]){"figure", INSTANCE, SCENE "#l_forearm-1?rotation/y", "-30", NULL},
              NULL, &r);
    CHECK_STATUS(r, 200);
    CHECK_INT(json_array_size(json_object_get(r.json, "unmatched")), 0);
    api_response_free(&r);
    /* A scene that lost its figure lists stand-ins. */
    api_delete(&s, "/v1/files/data/dsond/Demo/DemoFigure.dsf", &r);
    CHECK_STATUS(r, 200);
    api_response_free(&r);
    api_get(&s, "/v1/files" SCENE "/nodes?limit=1", &r);
    CHECK(json_is_true(
        json_object_get(json_array_get(json_object_get(r.json, "nodes"), 0), "stand_in")));
    api_response_free(&r);
    api_get(&s, "/v1/files" SCENE "/nodes?cursor=i", &r);
    CHECK_PROBLEM_FIELD(r, 400, "invalid-parameter", "cursor");
    api_response_free(&r);
    api_server_cleanup(&s);
}

/* Every entry of a search through pages of `limit`; the URIs in order. */
static json_t *search(const struct api_server *s, const char *const *pairs, int limit)
{
    json_t *uris = json_array();
    char cursor[512] = "", limit_text[16];
    snprintf(limit_text, sizeof limit_text, "%d", limit);
    for (int page = 0; page < 200; page++) {
        const char *query[24];
        size_t n = 0;
        for (size_t i = 0; pairs[i] != NULL && n < 18; i++)
            query[n++] = pairs[i];
        query[n++] = "limit";
        query[n++] = limit_text;
        if (cursor[0] != '\0') {
            query[n++] = "cursor";
            query[n++] = cursor;
        }
        query[n] = NULL;
        struct api_response r;
        get_query(s, "/v1/nodes", query, NULL, &r);
        CHECK_STATUS(r, 200);
        size_t i;
        json_t *entry;
        json_array_foreach(json_object_get(r.json, "nodes"), i, entry)
            json_array_append(uris, json_object_get(entry, "uri"));
        CHECK(json_array_size(json_object_get(r.json, "nodes")) <= (size_t)limit);
        const char *next = api_json_str(r.json, "next");
        snprintf(cursor, sizeof cursor, "%s", next != NULL ? next : "");
        api_response_free(&r);
        if (cursor[0] == '\0')
            break;
    }
    return uris;
}

static bool listed(json_t *uris, const char *uri)
{
    size_t i;
    json_t *u;
    json_array_foreach(uris, i, u) if (strcmp(json_string_value(u), uri) == 0) return true;
    return false;
}

TEST(nodes_are_found_by_name_label_type_and_file)
{
    struct api_server s;
    if (!start_with_demo(&s))
        return;
    /* name prefix: the demo figure's 7 left bones and the scene's 7 instances of them. */
    json_t *left = search(&s, (const char *[]){"name", "l_*", NULL}, 4);
    CHECK_INT(json_array_size(left), 14);
    CHECK(listed(left, "/data/dsond/Demo/DemoFigure.dsf#l_hand"));
    CHECK(listed(left, SCENE "#l_hand-1"));
    CHECK(!listed(left, "/data/dsond/Demo/DemoFigure.dsf#r_hand"));
    /* The same with pages of one, and of a thousand: the same list. */
    json_t *one = search(&s, (const char *[]){"name", "l_*", NULL}, 1);
    json_t *big = search(&s, (const char *[]){"name", "l_*", NULL}, 1000);
    CHECK(json_equal(left, one) && json_equal(left, big));
    json_decref(one);
    json_decref(big);
    json_decref(left);
    /* exact name, definitions only */
    json_t *hands = search(&s, (const char *[]){"name", "l_hand", "kind", "definition", NULL}, 10);
    CHECK_INT(json_array_size(hands), 1);
    json_decref(hands);
    /* label, any case, prefix */
    json_t *forearms = search(&s, (const char *[]){"label", "LEFT FORE*", NULL}, 10);
    CHECK_INT(json_array_size(forearms), 2);
    json_decref(forearms);
    /* type: the figure and its scene instance */
    json_t *figures = search(&s, (const char *[]){"type", "figure", NULL}, 10);
    CHECK_INT(json_array_size(figures), 2);
    CHECK_STR(json_string_value(json_array_get(figures, 0)), FIGURE);
    CHECK_STR(json_string_value(json_array_get(figures, 1)), INSTANCE);
    json_decref(figures);
    /* file: a folder, case-insensitively, with a type */
    json_t *scene_bones =
        search(&s, (const char *[]){"file", "/scenes/DSOND/*", "type", "bone", NULL}, 7);
    CHECK_INT(json_array_size(scene_bones), 21);
    json_decref(scene_bones);
    json_t *in_file = search(
        &s, (const char *[]){"file", "/data/dsond/Demo/DemoFigure.dsf", "name", "r_*", NULL}, 3);
    CHECK_INT(json_array_size(in_file), 7);
    json_decref(in_file);

    struct api_response r;
    get_query(&s, "/v1/nodes", (const char *[]){"name", "hip", NULL}, NULL, &r);
    CHECK_STATUS(r, 200);
    json_t *hip = json_array_get(json_object_get(r.json, "nodes"), 0);
    CHECK_STR(str(hip, "file"), "/data/dsond/Demo/DemoFigure.dsf");
    CHECK_STR(str(hip, "kind"), "definition");
    CHECK_STR(str(hip, "label"), "Hip");
    api_response_free(&r);
    /* Refusals, each naming its parameter. */
    struct {
        const char *const *pairs;
        const char *code, *field;
    } bad[] = {
        {(const char *[]){NULL}, "invalid-parameter", "uri"},
        {(const char *[]){"uri", FIGURE, "name", "hip", NULL}, "invalid-parameter", "uri"},
        {(const char *[]){"name", "*", NULL}, "invalid-parameter", "name"},
        {(const char *[]){"label", "", NULL}, "invalid-parameter", "label"},
        {(const char *[]){"type", "bone", "kind", "bones", NULL}, "invalid-parameter", "kind"},
        {(const char *[]){"file", "/data/../etc*", NULL}, "path-escape", "file"},
        {(const char *[]){"name", "hip", "cursor", "not-a-cursor", NULL}, "invalid-parameter",
         "cursor"},
        {(const char *[]){"name", "hip", "cursor", "dl.6869.1.1", NULL}, "invalid-parameter",
         "cursor"},
        {(const char *[]){"name", "hip", "limit", "+5", NULL}, "invalid-parameter", "limit"},
        {(const char *[]){"name", "\xff", NULL}, "invalid-utf8", "name"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        get_query(&s, "/v1/nodes", bad[i].pairs, NULL, &r);
        CHECK_PROBLEM_FIELD(r, 400, bad[i].code, bad[i].field);
        api_response_free(&r);
    }
    api_server_cleanup(&s);
}

TEST(files_are_filtered_by_type_and_since)
{
    struct api_server s;
    if (!start_with_demo(&s))
        return;
    struct api_response r;
    get_query(&s, "/v1/files", (const char *[]){"type", "figure", NULL}, NULL, &r);
    CHECK_STATUS(r, 200);
    CHECK_INT(json_array_size(json_object_get(r.json, "files")), 1);
    CHECK_STR(str(json_array_get(json_object_get(r.json, "files"), 0), "asset_type"), "figure");
    api_response_free(&r);
    get_query(&s, "/v1/files", (const char *[]){"type", "preset_pose", NULL}, NULL, &r);
    CHECK_INT(json_array_size(json_object_get(r.json, "files")), 1);
    api_response_free(&r);
    /* since: everything written after 2000; nothing after the newest write. */
    get_query(&s, "/v1/files", (const char *[]){"since", "2000-01-01T00:00:00+01:00", NULL}, NULL,
              &r);
    CHECK_INT(json_array_size(json_object_get(r.json, "files")), 4);
    api_response_free(&r);
    /* A raw '+' in a query string arrives as a space, which is read as '+'. */
    api_get(&s, "/v1/files?since=2000-01-01T00:00:00+01:00", &r);
    CHECK_STATUS(r, 200);
    CHECK_INT(json_array_size(json_object_get(r.json, "files")), 4);
    api_response_free(&r);
    api_get(&s, "/v1/files?type=scene", &r);
    char newest[64];
    snprintf(newest, sizeof newest, "%s",
             str(json_array_get(json_object_get(r.json, "files"), 0), "ingested_at"));
    api_response_free(&r);
    /* The preset was written after the scene: since the scene's time, two files at least. */
    get_query(&s, "/v1/files", (const char *[]){"since", newest, NULL}, NULL, &r);
    size_t since_scene = json_array_size(json_object_get(r.json, "files"));
    CHECK_MSG(since_scene >= 2 && since_scene <= 4, "%zu files since %s", since_scene, newest);
    api_response_free(&r);
    get_query(&s, "/v1/files", (const char *[]){"since", "2999-01-01T00:00:00Z", NULL}, NULL, &r);
    CHECK_INT(json_array_size(json_object_get(r.json, "files")), 0);
    api_response_free(&r);
    /* Paged with the filter: one a page, the same 4 paths in order. */
    char cursor[512] = "";
    int total = 0;
    for (int page = 0; page < 10; page++) {
        get_query(&s, "/v1/files",
                  cursor[0] ? (const char *[]){"since", "2000-01-01T00:00:00Z", "limit", "1",
                                               "cursor", cursor, NULL}
                            : (const char *[]){"since", "2000-01-01T00:00:00Z", "limit", "1", NULL},
                  NULL, &r);
        total += (int)json_array_size(json_object_get(r.json, "files"));
        const char *next = api_json_str(r.json, "next");
        snprintf(cursor, sizeof cursor, "%s", next != NULL ? next : "");
        api_response_free(&r);
        if (cursor[0] == '\0')
            break;
    }
    CHECK_INT(total, 4);
    get_query(&s, "/v1/files", (const char *[]){"since", "2024-02-30T00:00:00Z", NULL}, NULL, &r);
    CHECK_PROBLEM_FIELD(r, 400, "invalid-parameter", "since");
    api_response_free(&r);
    api_server_cleanup(&s);
}

/* The 4x4 column-major product a x b. */
static void multiply(const double a[16], const double b[16], double out[16])
{
    for (int c = 0; c < 4; c++)
        for (int row = 0; row < 4; row++) {
            double sum = 0;
            for (int k = 0; k < 4; k++)
                sum += a[k * 4 + row] * b[c * 4 + k];
            out[c * 4 + row] = sum;
        }
}

static bool numbers(const json_t *array, double *out, size_t count)
{
    if (json_array_size(array) != count)
        return false;
    for (size_t i = 0; i < count; i++)
        out[i] = json_number_value(json_array_get(array, i));
    return true;
}

/* For every node of an answer: parent.matrix x local_matrix = matrix. */
static void check_locals(json_t *answer, double tolerance)
{
    json_t *nodes = json_object_get(answer, "nodes");
    size_t i;
    json_t *node;
    size_t checked = 0;
    json_array_foreach(nodes, i, node)
    {
        double world[16], local[16], parent_world[16], product[16];
        CHECK_MSG(numbers(json_object_get(node, "matrix"), world, 16) &&
                      numbers(json_object_get(node, "local_matrix"), local, 16),
                  "%s has no 16-number matrix and local_matrix", str(node, "uri"));
        const char *parent = api_json_str(node, "parent");
        bool found = false;
        size_t j;
        json_t *other;
        json_array_foreach(nodes, j, other)
        {
            if (parent != NULL && strcmp(str(other, "uri"), parent) == 0) {
                found = numbers(json_object_get(other, "matrix"), parent_world, 16);
                break;
            }
        }
        if (parent == NULL) {
            for (int k = 0; k < 16; k++)
                CHECK_MSG(local[k] == world[k], "root %s: local %d is %g, world %g",
                          str(node, "uri"), k, local[k], world[k]);
            checked++;
            continue;
        }
        if (!found)
            continue; /* its parent is not in the answer */
        multiply(parent_world, local, product);
        for (int k = 0; k < 16; k++)
            CHECK_MSG(fabs(product[k] - world[k]) <= tolerance,
                      "%s: (parent x local)[%d] = %.17g, world %.17g", str(node, "uri"), k,
                      product[k], world[k]);
        checked++;
    }
    CHECK_MSG(checked == json_array_size(nodes), "%zu of %zu nodes checked", checked,
              json_array_size(nodes));
}

TEST(local_matrices_compose_into_world_matrices)
{
    struct api_server s;
    if (!start_with_demo(&s))
        return;
    struct api_response r;
    /* At rest a bone's local matrix is its offset from its parent, exactly. */
    get_query(&s, "/v1/transforms", (const char *[]){"figure", FIGURE, "include", "local", NULL},
              NULL, &r);
    CHECK_STATUS(r, 200);
    check_locals(r.json, 1e-9);
    json_t *hand = NULL;
    size_t i;
    json_t *node;
    json_array_foreach(json_object_get(r.json, "nodes"), i,
                       node) if (strcmp(str(node, "id"), "l_hand") == 0) hand = node;
    double local[16];
    CHECK(numbers(json_object_get(hand, "local_matrix"), local, 16));
    static const double hand_at_rest[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 25, -1, 1, 1};
    for (int k = 0; k < 16; k++)
        CHECK_MSG(local[k] == hand_at_rest[k], "l_hand local[%d] = %.17g at rest", k, local[k]);
    api_response_free(&r);
    /* Posed, with dials, and in the scene: still parent x local = world. */
    get_query(&s, "/v1/transforms",
              (const char *[]){"figure", FIGURE, "include", "local", "include", "values",
                               "l_upperarm?rotation/z", "45", "l_forearm?rotation/y", "-70",
                               "head?rotation/x", "20", "LongArms?value", "0.5",
                               "body_ctrl_ArmsUp?value", "0.75", NULL},
              NULL, &r);
    CHECK_STATUS(r, 200);
    check_locals(r.json, 1e-9);
    CHECK(json_object_get(json_array_get(json_object_get(r.json, "nodes"), 0), "values") != NULL);
    api_response_free(&r);
    get_query(&s, "/v1/transforms",
              (const char *[]){"figure", INSTANCE, "include", "local", "pose",
                               "/Presets/dsond/DemoWave.duf", "time", "0.4", NULL},
              NULL, &r);
    CHECK_STATUS(r, 200);
    check_locals(r.json, 1e-9);
    api_response_free(&r);
    /* POST takes it too; without it there is no local_matrix. */
    api_post_text(&s, "/v1/transforms",
                  "{\"nodes\": [\"/data/dsond/Demo/DemoFigure.dsf#l_hand\"], \"include\": "
                  "[\"local\"], \"channels\": {\"l_forearm?rotation/y\": -90}}",
                  &r);
    CHECK_STATUS(r, 200);
    double turned[16];
    CHECK(
        numbers(api_json_path(json_array_get(json_object_get(r.json, "nodes"), 0), "local_matrix"),
                turned, 16));
    /* The corrective turns the hand 20 degrees about x relative to the forearm. */
    CHECK_NEAR(turned[5], cos(20 * M_PI / 180), 1e-12);
    CHECK_NEAR(turned[6], sin(20 * M_PI / 180), 1e-12);
    CHECK(turned[12] == 25 && turned[13] == -1 && turned[14] == 1);
    api_response_free(&r);
    get_query(&s, "/v1/transforms", (const char *[]){"figure", FIGURE, NULL}, NULL, &r);
    CHECK(json_object_get(json_array_get(json_object_get(r.json, "nodes"), 0), "local_matrix") ==
          NULL);
    api_response_free(&r);
    get_query(&s, "/v1/transforms", (const char *[]){"figure", FIGURE, "include", "locals", NULL},
              NULL, &r);
    CHECK_PROBLEM_FIELD(r, 400, "invalid-request", "include");
    api_response_free(&r);
    api_server_cleanup(&s);
}

/* A circle of the picture: its view, URI and centre. */
struct joint {
    char view[8];
    char uri[256];
    double x, y;
};

/* The value of attribute `name` in the element text at `tag` (up to its '>'), or false. */
static bool attribute(const char *tag, const char *name, char *out, size_t size)
{
    const char *end = strchr(tag, '>');
    char needle[64];
    snprintf(needle, sizeof needle, " %s=\"", name);
    const char *at = strstr(tag, needle);
    if (at == NULL || (end != NULL && at > end))
        return false;
    at += strlen(needle);
    const char *close = strchr(at, '"');
    if (close == NULL)
        return false;
    snprintf(out, size, "%.*s", (int)(close - at), at);
    return true;
}

/* Every circle.joint of an SVG document, with its view from the enclosing <g data-view>. */
static size_t joints_of(const char *svg, struct joint *out, size_t max)
{
    size_t count = 0;
    char view[8] = "";
    for (const char *p = svg; (p = strchr(p, '<')) != NULL; p++) {
        char value[256];
        if (strncmp(p, "<g ", 3) == 0 && attribute(p, "data-view", value, sizeof value))
            snprintf(view, sizeof view, "%s", value);
        if (strncmp(p, "<circle ", 8) != 0 || count >= max)
            continue;
        struct joint *j = &out[count];
        char cx[64], cy[64];
        if (!attribute(p, "cx", cx, sizeof cx) || !attribute(p, "cy", cy, sizeof cy) ||
            !attribute(p, "data-uri", j->uri, sizeof j->uri))
            continue;
        snprintf(j->view, sizeof j->view, "%s", view);
        j->x = strtod(cx, NULL);
        j->y = strtod(cy, NULL);
        count++;
    }
    return count;
}

/* Least squares of v = a + k u: the slope, and the worst residual. */
static double fit(const double *u, const double *v, size_t n, double *worst)
{
    double su = 0, sv = 0, suu = 0, suv = 0;
    for (size_t i = 0; i < n; i++) {
        su += u[i];
        sv += v[i];
        suu += u[i] * u[i];
        suv += u[i] * v[i];
    }
    double k = (n * suv - su * sv) / (n * suu - su * su), a = (sv - k * su) / n;
    *worst = 0;
    for (size_t i = 0; i < n; i++)
        *worst = fmax(*worst, fabs(a + k * u[i] - v[i]));
    return k;
}

/* Every joint of the picture sits where its world position maps to: one
 * scale for x, z (right) and y (up) in both views. */
static void check_picture(const char *svg, json_t *answer)
{
    struct joint joints[256];
    size_t count = joints_of(svg, joints, 256);
    json_t *nodes = json_object_get(answer, "nodes");
    CHECK_MSG(count == 2 * json_array_size(nodes), "%zu circles for %zu nodes", count,
              json_array_size(nodes));
    double u[3][256], v[3][256];
    size_t n[3] = {0, 0, 0};
    for (size_t i = 0; i < count; i++) {
        const json_t *position = NULL;
        size_t k;
        json_t *node;
        json_array_foreach(nodes, k, node) if (strcmp(str(node, "uri"), joints[i].uri) == 0)
            position = json_object_get(node, "position");
        CHECK_MSG(position != NULL, "circle %s is no answered node", joints[i].uri);
        if (position == NULL)
            continue;
        bool front = strcmp(joints[i].view, "front") == 0;
        size_t across = front ? 0 : 2;
        u[across / 2][n[across / 2]] = api_json_at(position, front ? 0 : 2);
        v[across / 2][n[across / 2]++] = joints[i].x;
        u[2][n[2]] = api_json_at(position, 1);
        v[2][n[2]++] = joints[i].y;
    }
    double worst[3];
    double kx = fit(u[0], v[0], n[0], &worst[0]);
    double kz = fit(u[1], v[1], n[1], &worst[1]);
    double ky = fit(u[2], v[2], n[2], &worst[2]);
    /* Coordinates are written to 0.001 px, so the slopes agree to about 1e-5. */
    CHECK_MSG(kx > 0 && fabs(kx - kz) < 1e-4 * kx && fabs(kx + ky) < 1e-4 * kx,
              "scales: x %.9g, z %.9g, y %.9g (y must be -x: up is up)", kx, kz, ky);
    for (int a = 0; a < 3; a++)
        CHECK_MSG(worst[a] < 0.002, "a joint is %.4f px from where its position maps to", worst[a]);
}

TEST(svg_draws_the_pose_the_transforms_give)
{
    struct api_server s;
    if (!start_with_demo(&s))
        return;
    const char *const posed[] = {"figure",
                                 FIGURE,
                                 "l_upperarm?rotation/z",
                                 "60",
                                 "l_forearm?rotation/y",
                                 "-80",
                                 "head?rotation/y",
                                 "30",
                                 NULL};
    struct api_response svg, json;
    get_query(&s, "/v1/transforms.svg", posed, NULL, &svg);
    get_query(&s, "/v1/transforms", posed, NULL, &json);
    CHECK_STATUS(svg, 200);
    CHECK_STR(svg.content_type, "image/svg+xml");
    CHECK(strncmp(svg.body, "<svg xmlns=\"http://www.w3.org/2000/svg\"", 39) == 0);
    CHECK(strstr(svg.body, "</svg>") != NULL);
    check_picture(svg.body, json.json);
    /* Bones: one line from each joint to its parent's (21 of 22 have one), a tip on
     * each leaf bone (head, hands, feet). */
    size_t bones = 0, links = 0, tips = 0;
    for (const char *p = svg.body; (p = strstr(p, "<line class=\"")) != NULL; p++) {
        bones += strncmp(p + 13, "bone\"", 5) == 0;
        links += strncmp(p + 13, "link\"", 5) == 0;
        tips += strncmp(p + 13, "tip\"", 4) == 0;
    }
    CHECK_INT(bones + links, 2 * 21);
    CHECK_INT(links, 2 * 1); /* the figure's origin to its hip */
    CHECK_INT(tips, 2 * 5);
    CHECK(strstr(svg.body, "<title>l_hand, bone at ") != NULL);
    /* Its tag is its own: not the JSON answer's, and If-None-Match gives 304. */
    char svg_tag[128] = "", json_tag[128] = "", header[160];
    CHECK(api_response_header(&svg, "ETag", svg_tag, sizeof svg_tag));
    CHECK(api_response_header(&json, "ETag", json_tag, sizeof json_tag));
    CHECK_MSG(strcmp(svg_tag, json_tag) != 0, "the picture and the JSON share the tag %s", svg_tag);
    snprintf(header, sizeof header, "If-None-Match: %s", svg_tag);
    api_response_free(&svg);
    get_query(&s, "/v1/transforms.svg", posed, (const char *[]){header, NULL}, &svg);
    CHECK_STATUS(svg, 304);
    api_response_free(&svg);
    api_response_free(&json);
    /* A scene instance, nodes only, a pose preset: the same check. */
    const char *const *others[] = {
        (const char *[]){"figure", INSTANCE, NULL},
        (const char *[]){"node", "/data/dsond/Demo/DemoFigure.dsf#l_hand", "node",
                         "/data/dsond/Demo/DemoFigure.dsf#r_foot", NULL},
        (const char *[]){"figure", FIGURE, "pose", "/Presets/dsond/DemoWave.duf", "time", "0.5",
                         NULL},
    };
    for (size_t i = 0; i < sizeof others / sizeof others[0]; i++) {
        get_query(&s, "/v1/transforms.svg", others[i], NULL, &svg);
        get_query(&s, "/v1/transforms", others[i], NULL, &json);
        CHECK_STATUS(svg, 200);
        check_picture(svg.body, json.json);
        api_response_free(&svg);
        api_response_free(&json);
    }
    /* Refusals are the transform query's, as problem+json. */
    get_query(&s, "/v1/transforms.svg",
              (const char *[]){"figure", "/data/dsond/Demo/DemoFigure.dsf#tail", NULL}, NULL, &svg);
    CHECK_PROBLEM_FIELD(svg, 404, "node-not-found", "figure");
    api_response_free(&svg);
    get_query(&s, "/v1/transforms.svg",
              (const char *[]){"figure", FIGURE, "head?rotation/w", "1", NULL}, NULL, &svg);
    CHECK_PROBLEM_FIELD(svg, 400, "unknown-property", "head?rotation/w");
    api_response_free(&svg);
    api_request(&s, "POST", "/v1/transforms.svg", "{}", 2, NULL, &svg);
    CHECK_STATUS(svg, 405);
    api_response_free(&svg);
    api_server_cleanup(&s);
}

TEST(svg_escapes_what_the_files_say)
{
    struct api_server s;
    if (api_server_start(&s, NULL) != 0) {
        api_server_cleanup(&s);
        return;
    }
    static const char figure[] =
        "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"/data/x/Evil.dsf\"},"
        "\"node_library\":[{\"id\":\"fig\",\"type\":\"figure\"},"
        "{\"id\":\"a&b\",\"name\":\"<script>alert(1)</script>\",\"type\":\"bone\","
        "\"parent\":\"#fig\",\"center_point\":[{\"id\":\"y\",\"value\":10}]},"
        "{\"id\":\"q\",\"name\":\"\\\" onmouseover=\\\"alert(2)\",\"type\":\"b<o>ne\","
        "\"parent\":\"#a&b\",\"center_point\":[{\"id\":\"y\",\"value\":20}]}]}";
    struct api_response r;
    api_put(&s, "/v1/files/data/x/Evil.dsf", figure, strlen(figure), &r);
    CHECK_STATUS(r, 201);
    api_response_free(&r);
    get_query(&s, "/v1/transforms.svg", (const char *[]){"figure", "/data/x/Evil.dsf#fig", NULL},
              NULL, &r);
    CHECK_STATUS(r, 200);
    CHECK(strstr(r.body, "<script") == NULL);
    CHECK(strstr(r.body, "onmouseover=\"") == NULL);
    CHECK(strstr(r.body, "&lt;script&gt;alert(1)&lt;/script&gt;") != NULL);
    CHECK(strstr(r.body, "data-uri=\"/data/x/Evil.dsf#a&amp;b\"") != NULL);
    CHECK(strstr(r.body, "&quot; onmouseover=&quot;alert(2)") != NULL);
    CHECK(strstr(r.body, "b&lt;o&gt;ne at ") != NULL);
    /* Still three circles per view, parsed where they are. */
    struct joint joints[16];
    CHECK_INT(joints_of(r.body, joints, 16), 6);
    api_response_free(&r);
    api_server_cleanup(&s);
}

/* base64 of `len` bytes, as a CSP hash source writes it. */
static void base64(const unsigned char *data, size_t len, char *out)
{
    static const char alphabet[] =
        "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    size_t o = 0;
    for (size_t i = 0; i < len; i += 3) {
        unsigned v = (unsigned)data[i] << 16 | (i + 1 < len ? (unsigned)data[i + 1] << 8 : 0) |
                     (i + 2 < len ? data[i + 2] : 0);
        out[o++] = alphabet[v >> 18 & 63];
        out[o++] = alphabet[v >> 12 & 63];
        out[o++] = i + 1 < len ? alphabet[v >> 6 & 63] : '=';
        out[o++] = i + 2 < len ? alphabet[v & 63] : '=';
    }
    out[o] = '\0';
}

TEST(the_page_is_served_to_browsers)
{
    struct api_server s;
    if (!start_with_demo(&s))
        return;
    struct api_response r;
    char value[600];
    api_request(&s, "GET", "/", NULL, 0,
                (const char *[]){"Accept: text/html,application/xhtml+xml,*/*;q=0.8", NULL}, &r);
    CHECK_STATUS(r, 200);
    CHECK_STR(r.content_type, "text/html; charset=utf-8");
    CHECK(strncmp(r.body, "<!doctype html>", 15) == 0);
    /* One Vary: the page depends on Accept, its coding on Accept-Encoding. */
    CHECK(api_response_header(&r, "Vary", value, sizeof value) &&
          strcmp(value, "Accept, Accept-Encoding") == 0);
    /* Nothing from elsewhere: no URL with a scheme or a protocol-relative one. */
    CHECK(strstr(r.body, "http://") == NULL && strstr(r.body, "https://") == NULL &&
          strstr(r.body, "src=") == NULL && strstr(r.body, "href=") == NULL);
    /* The one script is allowed by its hash, and nothing else is. */
    const char *open = strstr(r.body, "<script>"), *close = strstr(r.body, "</script>");
    CHECK(open != NULL && close != NULL && strstr(close + 1, "<script") == NULL);
    CHECK(api_response_header(&r, "Content-Security-Policy", value, sizeof value));
    if (open != NULL && close != NULL) {
        struct sha256 h;
        unsigned char digest[32];
        char hash[64], expected[128];
        sha256_init(&h);
        sha256_update(&h, open + 8, (size_t)(close - open - 8));
        sha256_final(&h, digest);
        base64(digest, 32, hash);
        snprintf(expected, sizeof expected, "script-src 'sha256-%s';", hash);
        CHECK_MSG(strstr(value, expected) != NULL, "CSP %s lacks %s", value, expected);
    }
    CHECK(strstr(value, "default-src 'none'") != NULL &&
          strstr(value, "connect-src 'self'") != NULL);
    /* What the page calls exists. */
    static const char *const calls[] = {"\"/v1/nodes?", "\"/v1/transforms?",
                                        "\"/v1/transforms.svg?",
                                        "\"/v1/modifiers?uri=", "/modifiers?limit="};
    for (size_t i = 0; i < sizeof calls / sizeof calls[0]; i++)
        CHECK_MSG(strstr(r.body, calls[i]) != NULL, "the page does not call %s", calls[i]);
    api_response_free(&r);
    /* Without text/html (curl, fetch, q=0): the JSON index, also with Vary. */
    static const char *const others[] = {NULL, "Accept: */*", "Accept: application/json",
                                         "Accept: text/html;q=0, application/json"};
    for (size_t i = 0; i < sizeof others / sizeof others[0]; i++) {
        api_request(&s, "GET", "/", NULL, 0,
                    others[i] != NULL ? (const char *[]){others[i], NULL} : NULL, &r);
        CHECK_STATUS(r, 200);
        CHECK_MSG(strncmp(r.content_type, "application/json", 16) == 0, "%s: %s",
                  others[i] ? others[i] : "(no Accept)", r.content_type);
        CHECK_STR(api_json_str(r.json, "service"), "dsond");
        CHECK(api_response_header(&r, "Vary", value, sizeof value));
        api_response_free(&r);
    }
    api_server_cleanup(&s);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "discovery");
}
