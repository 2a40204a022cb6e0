/*
 * rigs_test: modifiers and formulas through a real dsond: dials set by GET
 * and POST in every key form with include=values, splines and a bool gate,
 * cycles reported (and refused when strict), scene instances and a pose
 * preset, writes of morph files seen by the very next query (the server's
 * rig cache is dropped by its writer's listener), and queries running
 * while the figure is re-ingested for 10 s, each answer one whole version
 * (its positions, its node count and every files[] sha256).
 *
 * The files are tests/fixtures/rigs/ (content paths in FIGURE, MORPHS...):
 *   Figure.dsf    Fig > A (0,100,0) > B (0,150,0) > C (0,200,0)
 *   RigMorphs.dsf CTRLBend "body_ctrl_Bend" (clamped [-1,1]): A 30 and B 20
 *                 about z, C -10 about x per unit; Shape: B's center +10,
 *                 C's +20 per unit; pJCMBend: DAZ Studio's spline_tcb
 *                 (0,0) (70,1) (110,1) (155.5,0) of A's rotation/z, gated
 *                 (mult stage) by the bool "JCMs On", turns C 10 about y
 *                 per unit
 *   Cycle.dsf     P (own 0.5) = Q + 1, Q = 2 P: a cycle; A += 60 P
 *   Two.duf       two instances of Fig, CTRLBend 1 and 0.5, the second
 *                 100 along x
 *   HalfBend.duf  a preset: body_ctrl_Bend 0.5, Shape 0 -> 1 over 1 s
 * With A turned by a and B by b about z, B is at (-50 sin a, 100 + 50 cos
 * a, 0) and C at B + (-50 sin(a+b), 50 cos(a+b), 0).
 */
#define _GNU_SOURCE
#include <jansson.h>
#include <math.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../unit/harness.h"
#include "api_client.h"

#define PI  3.14159265358979323846
#define DEG (PI / 180.0)

#define FIGURE_PATH "/data/dsond/Rigs/Figure.dsf"
#define FIGURE      FIGURE_PATH "#Fig"
#define MORPHS      "/data/dsond/Rigs/Morphs/Rig%20Morphs.dsf"
#define CYCLE       "/data/dsond/Rigs/Morphs/Cycle.dsf"
#define SCENE       "/Scenes/dsond/Rigs/Two.duf"
#define PRESET      "/Presets/dsond/Rigs/Half%20Bend.duf"

#define FIXTURES "tests/fixtures/rigs/"

/* PUTs fixture `file` at `path` (percent-encoded); the answer's sha256 into
 * `sha` when given. */
static bool put_fixture(const struct api_server *s, const char *path, const char *file, char *sha)
{
    char name[256], url[512];
    size_t len = 0;
    snprintf(name, sizeof name, FIXTURES "%s", file);
    char *data = harness_read_file(name, &len);
    if (data == NULL) {
        harness_fail(__FILE__, __LINE__, "cannot read %s", name);
        return false;
    }
    snprintf(url, sizeof url, "/v1/files%s", path);
    struct api_response r;
    api_put(s, url, data, len, &r);
    free(data);
    bool ok = r.status == 200 || r.status == 201;
    CHECK_MSG(ok, "PUT %s: %s", path, api_describe(&r));
    if (sha != NULL)
        snprintf(sha, 65, "%s",
                 api_json_str(r.json, "sha256") ? api_json_str(r.json, "sha256") : "");
    api_response_free(&r);
    return ok;
}

static bool start_with_rig(struct api_server *s)
{
    return api_start(s, NULL) && put_fixture(s, FIGURE_PATH, "Figure.dsf", NULL) &&
           put_fixture(s, MORPHS, "RigMorphs.dsf", NULL);
}

/* GET /v1/transforms with `query` (already encoded). The JSON (new) or NULL. */
static json_t *get_transforms(const struct api_server *s, const char *query, long *status)
{
    char url[4096];
    snprintf(url, sizeof url, "/v1/transforms?%s", query);
    struct api_response r;
    api_get(s, url, &r);
    *status = r.status;
    if (r.status != 200 && r.status != 422)
        harness_fail(__FILE__, __LINE__, "GET %s: %s", url, api_describe(&r));
    json_t *body = json_incref(r.json);
    api_response_free(&r);
    return body;
}

/* POST /v1/transforms with `text`; the JSON (new). */
static json_t *post_transforms(const struct api_server *s, const char *text, long *status)
{
    struct api_response r;
    api_post_text(s, "/v1/transforms", text, &r);
    *status = r.status;
    json_t *body = json_incref(r.json);
    if (r.status == 0)
        harness_fail(__FILE__, __LINE__, "POST: %s", api_describe(&r));
    api_response_free(&r);
    return body;
}

static json_t *post_ok(const struct api_server *s, const char *text)
{
    long status = 0;
    json_t *body = post_transforms(s, text, &status);
    if (status != 200) {
        char *dumped = json_dumps(body, JSON_COMPACT);
        harness_fail(__FILE__, __LINE__, "POST %s: status %ld %s", text, status,
                     dumped != NULL ? dumped : "");
        free(dumped);
    }
    return body;
}

static const json_t *node(const json_t *answer, const char *id)
{
    size_t i;
    json_t *entry;
    json_array_foreach(json_object_get(answer, "nodes"), i, entry)
    {
        const char *text = api_json_str(entry, "id");
        if (text != NULL && strcmp(text, id) == 0)
            return entry;
    }
    return NULL;
}

static double pos(const json_t *answer, const char *id, int axis)
{
    return api_json_at(json_object_get(node(answer, id), "position"), (size_t)axis);
}

static double value_of(const json_t *answer, const char *id, const char *property, int axis)
{
    json_t *v = json_object_get(json_object_get(node(answer, id), "values"), property);
    return json_is_array(v)    ? api_json_at(v, (size_t)axis)
           : json_is_number(v) ? json_number_value(v)
                               : NAN;
}

/* The value of dial `uri` of figure `figure` (any when NULL) as listed in
 * "modifiers"; 0 when not listed, NAN without a "modifiers" list. */
static double dial(const json_t *answer, const char *uri, const char *figure)
{
    json_t *list = json_object_get(answer, "modifiers");
    if (!json_is_array(list))
        return NAN;
    size_t i;
    json_t *entry;
    json_array_foreach(list, i, entry)
    {
        const char *u = api_json_str(entry, "uri"), *f = api_json_str(entry, "figure");
        if (u != NULL && strcmp(u, uri) == 0 &&
            (figure == NULL || (f != NULL && strcmp(f, figure) == 0)))
            return api_json_num(entry, "value");
    }
    return 0;
}

static void check_bent(const json_t *answer, const char *b_id, const char *c_id, double x0,
                       double a, double b)
{
    double bx = x0 - 50 * sin(a * DEG), by = 100 + 50 * cos(a * DEG);
    CHECK_NEAR(pos(answer, b_id, 0), bx, 1e-9);
    CHECK_NEAR(pos(answer, b_id, 1), by, 1e-9);
    CHECK_NEAR(pos(answer, c_id, 0), bx - 50 * sin((a + b) * DEG), 1e-9);
    CHECK_NEAR(pos(answer, c_id, 1), by + 50 * cos((a + b) * DEG), 1e-9);
}

TEST(a_dial_by_get_with_include_values)
{
    struct api_server s;
    if (!start_with_rig(&s))
        return;
    long status = 0;
    char *figure = api_escape(FIGURE);
    char query[1024];
    /* CTRLBend?value=0.5: A 15, B 10 about z, C -5 about x. */
    snprintf(query, sizeof query, "figure=%s&CTRLBend?value=0.5&include=values", figure);
    json_t *answer = get_transforms(&s, query, &status);
    CHECK_INT(status, 200);
    check_bent(answer, "B", "C", 0, 15, 10);
    CHECK_NEAR(value_of(answer, "A", "rotation", 2), 15, 1e-12);
    CHECK_NEAR(value_of(answer, "B", "rotation", 2), 10, 1e-12);
    CHECK_NEAR(value_of(answer, "C", "rotation", 0), -5, 1e-12);
    /* Every node has all its values. */
    const char *properties[] = {"center_point", "end_point",   "orientation",
                                "rotation",     "translation", "scale"};
    for (size_t i = 0; i < 6; i++)
        CHECK_MSG(json_array_size(json_object_get(json_object_get(node(answer, "C"), "values"),
                                                  properties[i])) == 3,
                  "values.%s", properties[i]);
    CHECK_NEAR(value_of(answer, "C", "general_scale", 0), 1, 0);
    CHECK_NEAR(value_of(answer, "C", "center_point", 1), 200, 0);
    /* The dials that are not 0: CTRLBend, the gate, and the corrective
     * (A's 15 on the spline: t = 3/14, 324/2744 - (99/2744)(70/110)). */
    json_t *modifiers = json_object_get(answer, "modifiers");
    CHECK_INT(json_array_size(modifiers), 3);
    CHECK_NEAR(dial(answer, MORPHS "#CTRLBend", FIGURE), 0.5, 0);
    CHECK_NEAR(dial(answer, MORPHS "#JCMs%20On", FIGURE), 1, 0);
    CHECK_NEAR(dial(answer, MORPHS "#pJCMBend", FIGURE), 324.0 / 2744 - 99.0 / 2744 * 7 / 11,
               1e-12);
    size_t i;
    json_t *entry;
    json_array_foreach(modifiers, i, entry)
    {
        const char *uri = api_json_str(entry, "uri");
        if (uri != NULL && strcmp(uri, MORPHS "#CTRLBend") == 0)
            CHECK_STR(api_json_str(entry, "name"), "body_ctrl_Bend");
    }
    CHECK_INT(json_array_size(json_object_get(answer, "warnings")), 0);
    json_decref(answer);

    /* Without include values: the same positions, no values. */
    snprintf(query, sizeof query, "figure=%s&CTRLBend?value=0.5", figure);
    answer = get_transforms(&s, query, &status);
    check_bent(answer, "B", "C", 0, 15, 10);
    CHECK(json_object_get(answer, "modifiers") == NULL);
    CHECK(json_object_get(node(answer, "A"), "values") == NULL);
    json_decref(answer);

    /* FILE#MODIFIER in a GET: %23 for the '#', and the name:// form. */
    char *key = api_escape(MORPHS);
    snprintf(query, sizeof query, "figure=%s&%s%%23CTRLBend?value=-0.5", figure, key);
    free(key);
    answer = get_transforms(&s, query, &status);
    CHECK_INT(json_array_size(json_object_get(answer, "unmatched")), 0);
    check_bent(answer, "B", "C", 0, -15, -10);
    json_decref(answer);
    snprintf(query, sizeof query, "figure=%s&name://@selection%%23body_ctrl_Bend:?value/value=1",
             figure);
    answer = get_transforms(&s, query, &status);
    CHECK_INT(json_array_size(json_object_get(answer, "unmatched")), 0);
    check_bent(answer, "B", "C", 0, 30, 20);
    json_decref(answer);
    free(figure);
    api_server_stop(&s);
    api_server_cleanup(&s);
}

TEST(dials_by_post_in_every_key_form)
{
    struct api_server s;
    if (!start_with_rig(&s))
        return;
    const char *keys[] = {"CTRLBend?value", "body_ctrl_Bend?value", MORPHS "#CTRLBend?value",
                          "name://@selection#body_ctrl_Bend:?value/value",
                          "name://@selection#CTRLBend:?value/value"};
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++) {
        json_t *request = json_pack("{s:s, s:{s:f}, s:b}", "figure", FIGURE, "channels", keys[i],
                                    0.5, "strict", 1);
        struct api_response r;
        api_post_json(&s, "/v1/transforms", request, &r);
        CHECK_MSG(r.status == 200, "key %s: %s", keys[i], api_describe(&r));
        check_bent(r.json, "B", "C", 0, 15, 10);
        api_response_free(&r);
        json_decref(request);
    }
    /* Held to the control's max, and listed. */
    json_t *answer = post_ok(&s, "{\"figure\": \"" FIGURE "\", \"channels\": "
                                 "{\"CTRLBend?value\": 3}}");
    check_bent(answer, "B", "C", 0, 30, 20);
    json_t *held = json_array_get(json_object_get(answer, "clamped"), 0);
    CHECK_STR(api_json_str(held, "key"), "CTRLBend?value");
    CHECK_STR(api_json_str(held, "uri"), MORPHS "#CTRLBend");
    CHECK_STR(api_json_str(held, "property"), "value");
    CHECK_NEAR(api_json_num(held, "requested"), 3, 0);
    CHECK_NEAR(api_json_num(held, "value"), 1, 0);
    json_decref(answer);
    /* Two forms of one dial: 400. */
    long status = 0;
    answer = post_transforms(&s,
                             "{\"figure\": \"" FIGURE "\", \"channels\": "
                             "{\"CTRLBend?value\": 1, \"body_ctrl_Bend?value\": 1}}",
                             &status);
    CHECK_INT(status, 400);
    CHECK_STR(api_json_str(answer, "code"), "conflicting-channel-keys");
    json_decref(answer);
    /* A dial the figure does not have, strict: 422. */
    answer = post_transforms(&s,
                             "{\"figure\": \"" FIGURE "\", \"strict\": true, \"channels\": "
                             "{\"Nothing?value\": 1}}",
                             &status);
    CHECK_INT(status, 422);
    CHECK_STR(api_json_str(answer, "code"), "unmatched-channel-keys");
    json_decref(answer);
    api_server_stop(&s);
    api_server_cleanup(&s);
}

TEST(a_tcb_corrective_and_its_bool_gate)
{
    struct api_server s;
    if (!start_with_rig(&s))
        return;
    /* The DAZ Studio numbers at A's rotation/z = 30, 60, 90, 120, 150. */
    const double x[] = {30, 60, 90, 120, 150};
    const double ds[] = {0.3268, 0.8778, 1.1039, 0.8051, 0.0335};
    for (size_t i = 0; i < 5; i++) {
        char text[512];
        snprintf(text, sizeof text,
                 "{\"figure\": \"" FIGURE "\", \"channels\": {\"A?rotation/z\": %g},"
                 " \"include\": [\"values\"]}",
                 x[i]);
        json_t *answer = post_ok(&s, text);
        double v = dial(answer, MORPHS "#pJCMBend", NULL);
        CHECK_MSG(fabs(v - ds[i]) <= 5e-5, "at %g: %.6f, DAZ Studio %.4f", x[i], v, ds[i]);
        CHECK_NEAR(value_of(answer, "C", "rotation", 1), 10 * v, 1e-12);
        json_decref(answer);
    }
    /* Gate off: 0, and C is not turned about y. */
    json_t *answer = post_ok(&s, "{\"figure\": \"" FIGURE "\", \"channels\": {\"A?rotation/z\": "
                                 "90, \"JCMs%20On?value\": 0}, \"include\": [\"values\"]}");
    CHECK_NEAR(dial(answer, MORPHS "#pJCMBend", NULL), 0, 0);
    CHECK_NEAR(value_of(answer, "C", "rotation", 1), 0, 0);
    json_decref(answer);
    api_server_stop(&s);
    api_server_cleanup(&s);
}

TEST(a_shape_dial_moves_the_joints)
{
    struct api_server s;
    if (!start_with_rig(&s))
        return;
    /* formulas.md 7.9 with C: A at 90 about z, Shape 0.5: B (-55,100,0),
     * C (-110,100,0). */
    json_t *answer = post_ok(&s, "{\"figure\": \"" FIGURE "\", \"channels\": "
                                 "{\"A?rotation/z\": 90, \"Shape?value\": 0.5}}");
    CHECK_NEAR(pos(answer, "B", 0), -55, 1e-12);
    CHECK_NEAR(pos(answer, "B", 1), 100, 1e-12);
    CHECK_NEAR(pos(answer, "C", 0), -110, 1e-12);
    CHECK_NEAR(pos(answer, "C", 1), 100, 1e-12);
    json_decref(answer);
    api_server_stop(&s);
    api_server_cleanup(&s);
}

TEST(a_cycle_is_a_warning_and_strict_refuses_it)
{
    struct api_server s;
    if (!start_with_rig(&s) || !put_fixture(&s, CYCLE, "Cycle.dsf", NULL))
        return;
    /* P keeps its own 0.5 (the cycle contributes nothing): A turns 30. */
    json_t *answer = post_ok(&s, "{\"figure\": \"" FIGURE "\", \"include\": [\"values\"]}");
    CHECK_NEAR(value_of(answer, "A", "rotation", 2), 30, 1e-12);
    CHECK_NEAR(dial(answer, CYCLE "#P", NULL), 0.5, 0);
    CHECK_NEAR(dial(answer, CYCLE "#Q", NULL), 0, 0);
    json_t *warnings = json_object_get(answer, "warnings");
    CHECK_INT(json_array_size(warnings), 2);
    size_t i;
    json_t *w;
    json_array_foreach(warnings, i, w)
    {
        CHECK_STR(api_json_str(w, "code"), "formula-cycle");
        const char *output = api_json_str(w, "output");
        CHECK_MSG(output != NULL && (strstr(output, CYCLE "#P?value") != NULL ||
                                     strstr(output, CYCLE "#Q?value") != NULL),
                  "warning output %s", output != NULL ? output : "(none)");
    }
    json_decref(answer);
    /* By GET too. */
    long status = 0;
    char *figure = api_escape(FIGURE);
    char query[512];
    snprintf(query, sizeof query, "figure=%s", figure);
    answer = get_transforms(&s, query, &status);
    CHECK_INT(status, 200);
    CHECK_INT(json_array_size(json_object_get(answer, "warnings")), 2);
    json_decref(answer);
    /* strict: 422 formula-cycle, a problem. */
    snprintf(query, sizeof query, "figure=%s&strict=true", figure);
    struct api_response r;
    char url[600];
    snprintf(url, sizeof url, "/v1/transforms?%s", query);
    api_get(&s, url, &r);
    CHECK_PROBLEM(r, 422, "formula-cycle");
    api_response_free(&r);
    /* The cycle's file gone: no warnings, A at rest. */
    api_delete(&s, "/v1/files" CYCLE, &r);
    CHECK_STATUS(r, 200);
    api_response_free(&r);
    snprintf(query, sizeof query, "figure=%s&strict=true", figure);
    answer = get_transforms(&s, query, &status);
    CHECK_INT(status, 200);
    CHECK_INT(json_array_size(json_object_get(answer, "warnings")), 0);
    CHECK_NEAR(pos(answer, "B", 0), 0, 0);
    json_decref(answer);
    free(figure);
    api_server_stop(&s);
    api_server_cleanup(&s);
}

TEST(scene_instances_and_a_pose_preset)
{
    struct api_server s;
    if (!start_with_rig(&s) || !put_fixture(&s, SCENE, "Two.duf", NULL) ||
        !put_fixture(&s, PRESET, "HalfBend.duf", NULL))
        return;
    json_t *answer = post_ok(&s, "{\"nodes\": [\"" SCENE "#B-1\", \"" SCENE "#C-1\", \"" SCENE
                                 "#B-2\", \"" SCENE "#C-2\"], \"include\": [\"values\"]}");
    check_bent(answer, "B-1", "C-1", 0, 30, 20);
    check_bent(answer, "B-2", "C-2", 100, 15, 10);
    CHECK_NEAR(dial(answer, MORPHS "#CTRLBend", SCENE "#Fig-1"), 1, 0);
    CHECK_NEAR(dial(answer, MORPHS "#CTRLBend", SCENE "#Fig-2"), 0.5, 0);
    json_decref(answer);
    /* The preset at 0.5 s: the control at 0.5 and Shape at 0.5 (B's center
     * 155, C's 210: C 55 from B). */
    answer = post_ok(&s, "{\"figure\": \"" FIGURE "\", \"pose\": \"" PRESET "\", \"time\": 0.5}");
    CHECK_INT(json_array_size(json_object_get(answer, "unmatched")), 0);
    double bx = -55 * sin(15 * DEG), by = 100 + 55 * cos(15 * DEG);
    CHECK_NEAR(pos(answer, "B", 0), bx, 1e-9);
    CHECK_NEAR(pos(answer, "B", 1), by, 1e-9);
    CHECK_NEAR(pos(answer, "C", 0), bx - 55 * sin(25 * DEG), 1e-9);
    CHECK_NEAR(pos(answer, "C", 1), by + 55 * cos(25 * DEG), 1e-9);
    json_decref(answer);
    api_server_stop(&s);
    api_server_cleanup(&s);
}

TEST(morph_writes_are_seen_by_the_next_query)
{
    struct api_server s;
    if (!start_with_rig(&s))
        return;
    const char *request = "{\"figure\": \"" FIGURE "\", \"channels\": {\"CTRLBend?value\": 0.5}}";
    json_t *answer = post_ok(&s, request);
    check_bent(answer, "B", "C", 0, 15, 10);
    json_decref(answer);
    /* A second version of the morphs: 60 and 40 per unit. */
    char *data = harness_read_file(FIXTURES "RigMorphs.dsf", NULL);
    if (data == NULL)
        return;
    char *twice = strdup(data);
    char *at = strstr(twice, "\"val\": 30}");
    if (at != NULL)
        memcpy(at, "\"val\": 60}", 10);
    at = strstr(twice, "\"val\": 20}");
    if (at != NULL)
        memcpy(at, "\"val\": 40}", 10);
    struct api_response r;
    api_put(&s, "/v1/files" MORPHS, twice, strlen(twice), &r);
    CHECK_STATUS(r, 200);
    api_response_free(&r);
    answer = post_ok(&s, request);
    check_bent(answer, "B", "C", 0, 30, 20);
    json_decref(answer);
    /* Deleted: the key is unmatched and the figure at rest. */
    api_delete(&s, "/v1/files" MORPHS, &r);
    CHECK_STATUS(r, 200);
    api_response_free(&r);
    answer = post_ok(&s, request);
    CHECK_INT(json_array_size(json_object_get(answer, "unmatched")), 1);
    check_bent(answer, "B", "C", 0, 0, 0);
    CHECK_INT(json_array_size(json_object_get(answer, "files")), 1);
    json_decref(answer);
    /* Back (created again): the first version's numbers. */
    api_put(&s, "/v1/files" MORPHS, data, strlen(data), &r);
    CHECK_STATUS(r, 201);
    api_response_free(&r);
    answer = post_ok(&s, request);
    check_bent(answer, "B", "C", 0, 15, 10);
    CHECK_INT(json_array_size(json_object_get(answer, "files")), 2);
    json_decref(answer);
    /* The scene's rig follows a write of the figure: B 10 further up. */
    put_fixture(&s, SCENE, "Two.duf", NULL);
    answer = post_ok(&s, "{\"figure\": \"" SCENE "#Fig-1\"}");
    check_bent(answer, "B-1", "C-1", 0, 30, 20);
    json_decref(answer);
    char *figure = harness_read_file(FIXTURES "Figure.dsf", NULL);
    char *moved = figure != NULL ? strdup(figure) : NULL;
    at = moved != NULL ? strstr(moved, "\"value\": 100}") : NULL;
    if (at != NULL) {
        memcpy(at, "\"value\": 90} ", 13);
        api_put(&s, "/v1/files" FIGURE_PATH, moved, strlen(moved), &r);
        CHECK_STATUS(r, 200);
        api_response_free(&r);
        /* A at (0,90,0): B and C 10 lower, and B 60 from A. */
        answer = post_ok(&s, "{\"figure\": \"" SCENE "#Fig-1\"}");
        CHECK_NEAR(pos(answer, "A-1", 1), 90, 0);
        double bx = -60 * sin(30 * DEG), by = 90 + 60 * cos(30 * DEG);
        CHECK_NEAR(pos(answer, "B-1", 0), bx, 1e-9);
        CHECK_NEAR(pos(answer, "B-1", 1), by, 1e-9);
        json_decref(answer);
    } else {
        harness_fail(__FILE__, __LINE__, "Figure.dsf has no \"value\": 100}");
    }
    free(figure);
    free(moved);
    free(data);
    free(twice);
    api_server_stop(&s);
    api_server_cleanup(&s);
}

/* ---- which rigs a write drops, by /metrics ----------------------------------- */

/* The value of the unlabelled series `name` in one scrape, NAN when absent. */
/* The rig cache hears of writes through the server's own writer; a
 * `dsond ingest` into the served database is noticed by the writer's
 * data_version, looked at once a second at most. */
TEST(an_ingest_by_another_process_is_seen_within_seconds)
{
    struct api_server s;
    if (!api_start(&s, NULL) || !put_fixture(&s, FIGURE_PATH, "Figure.dsf", NULL))
        return;
    const char *request = "{\"figure\": \"" FIGURE "\", \"channels\": {\"CTRLBend?value\": 0.5}}";
    json_t *answer = post_ok(&s, request);
    CHECK_INT(json_array_size(json_object_get(answer, "unmatched")), 1);
    json_decref(answer);
    char command[1400];
    snprintf(command, sizeof command, "'%s' ingest --db '%s' --as '%s' '%s' >/dev/null",
             api_dsond_bin(), s.db, MORPHS, FIXTURES "RigMorphs.dsf");
    CHECK_INT(system(command), 0);
    /* A deadline, not a timing: the check runs at most once a second. */
    bool seen = false;
    for (int attempt = 0; attempt < 40 && !seen; attempt++) {
        answer = post_ok(&s, request);
        seen = json_array_size(json_object_get(answer, "unmatched")) == 0;
        if (seen)
            check_bent(answer, "B", "C", 0, 15, 10);
        json_decref(answer);
        if (!seen)
            usleep(100000);
    }
    CHECK_MSG(seen, "the morph ingested by another process was not seen within 4 s");
    api_server_stop(&s);
    api_server_cleanup(&s);
}

static double metric(const struct api_server *s, const char *name)
{
    struct api_response r;
    api_get(s, "/metrics", &r);
    double value = NAN;
    size_t n = strlen(name);
    for (const char *line = r.body; line != NULL && *line != '\0';) {
        if (strncmp(line, name, n) == 0 && line[n] == ' ')
            value = strtod(line + n + 1, NULL);
        const char *next = strchr(line, '\n');
        line = next != NULL ? next + 1 : NULL;
    }
    api_response_free(&r);
    if (isnan(value))
        harness_fail(__FILE__, __LINE__, "no %s in /metrics", name);
    return value;
}

#define CHECK_RIGS(s, want_builds, want_hits, want_invalidations, want_entries)                    \
    do {                                                                                           \
        double b_ = metric((s), "dsond_rig_cache_builds_total"),                                   \
               h_ = metric((s), "dsond_rig_cache_hits_total"),                                     \
               i_ = metric((s), "dsond_rig_cache_invalidations_total"),                            \
               e_ = metric((s), "dsond_rig_cache_entries");                                        \
        CHECK_MSG(b_ == (want_builds) && h_ == (want_hits) && i_ == (want_invalidations) &&        \
                      e_ == (want_entries),                                                        \
                  "builds %g hits %g invalidations %g entries %g, expected %d %d %d %d", b_, h_,   \
                  i_, e_, (want_builds), (want_hits), (want_invalidations), (want_entries));       \
    } while (0)

#define OTHER_PATH "/data/dsond/Rigs/Other.dsf"

/* A second figure, FigB > hipB (0,90,0) > tipB (x,140,0). */
static char *other_figure(int x)
{
    char *text = NULL;
    if (asprintf(&text,
                 "{\"file_version\": \"0.6.0.0\", \"asset_info\": {}, \"node_library\": ["
                 "{\"id\": \"FigB\", \"type\": \"figure\"},"
                 "{\"id\": \"hipB\", \"type\": \"bone\", \"parent\": \"#FigB\", \"center_point\":"
                 " [{\"id\": \"y\", \"value\": 90}]},"
                 "{\"id\": \"tipB\", \"type\": \"bone\", \"parent\": \"#hipB\", \"center_point\":"
                 " [{\"id\": \"x\", \"value\": %d}, {\"id\": \"y\", \"value\": 140}]}]}",
                 x) < 0)
        return NULL;
    return text;
}

static const char query_a[] =
    "{\"figure\": \"" FIGURE "\", \"channels\": {\"CTRLBend?value\": 0.5}}";
static const char query_b[] = "{\"figure\": \"" OTHER_PATH "#FigB\"}";
static const char query_s[] = "{\"figure\": \"" SCENE "#Fig-1\"}";

/* The three queries, checked: A turned by `a` about z by the request's
 * CTRLBend 0.5 (30 per unit, or 60 in the second morph version), the
 * scene's A-1 by `scene_a` (its own dial value), tipB at x = `tip_b`. */
static void ask_three(const struct api_server *s, double a, double scene_a, int tip_b)
{
    json_t *answer = post_ok(s, query_a);
    CHECK_NEAR(pos(answer, "B", 0), -50 * sin(a * DEG), 1e-9);
    json_decref(answer);
    answer = post_ok(s, query_b);
    CHECK_NEAR(pos(answer, "tipB", 0), tip_b, 0);
    json_decref(answer);
    answer = post_ok(s, query_s);
    CHECK_NEAR(pos(answer, "B-1", 0), -50 * sin(scene_a * DEG), 1e-9);
    json_decref(answer);
}

static bool put_text(const struct api_server *s, const char *path, const char *text, long expected)
{
    char url[512];
    snprintf(url, sizeof url, "/v1/files%s", path);
    struct api_response r;
    api_put(s, url, text, strlen(text), &r);
    CHECK_MSG(r.status == expected, "PUT %s: expected %ld, %s", path, expected, api_describe(&r));
    bool ok = r.status == expected;
    api_response_free(&r);
    return ok;
}

TEST(a_write_drops_exactly_the_rigs_built_from_it)
{
    struct api_server s;
    char *b1 = other_figure(0), *b2 = other_figure(5);
    char *morphs = harness_read_file(FIXTURES "RigMorphs.dsf", NULL);
    char *scene = harness_read_file(FIXTURES "Two.duf", NULL);
    if (b1 == NULL || b2 == NULL || morphs == NULL || scene == NULL || !start_with_rig(&s)) {
        free(b1), free(b2), free(morphs), free(scene);
        return;
    }
    put_text(&s, SCENE, scene, 201);
    put_text(&s, OTHER_PATH, b1, 201);
    CHECK_RIGS(&s, 0, 0, 0, 0);
    /* Figure A (with its morphs), figure B, and the scene of A. */
    ask_three(&s, 15, 30, 0);
    CHECK_RIGS(&s, 3, 0, 0, 3);
    ask_three(&s, 15, 30, 0);
    CHECK_RIGS(&s, 3, 3, 0, 3);

    /* A new version of A's morphs: A's rig and the scene's go, B's stays. */
    char *morphs2 = strdup(morphs);
    char *at = strstr(morphs2, "\"val\": 30}");
    if (at != NULL)
        memcpy(at, "\"val\": 60}", 10);
    put_text(&s, MORPHS, morphs2, 200);
    CHECK_RIGS(&s, 3, 3, 2, 1);
    ask_three(&s, 30, 60, 0);
    CHECK_RIGS(&s, 5, 4, 2, 3);
    /* The same bytes again drop nothing, even a second later (when
     * writes from outside the server would be looked for). */
    put_text(&s, MORPHS, morphs2, 200);
    api_sleep_ms(1100);
    ask_three(&s, 30, 60, 0);
    CHECK_RIGS(&s, 5, 7, 2, 3);

    /* B's figure: only B's rig. */
    put_text(&s, OTHER_PATH, b2, 200);
    CHECK_RIGS(&s, 5, 7, 3, 2);
    ask_three(&s, 30, 60, 5);
    CHECK_RIGS(&s, 6, 9, 3, 3);

    /* The scene, its Fig-1 dial at 0 now: only the scene's rig. */
    char *scene2 = strdup(scene);
    at = strstr(scene2, "\"current_value\": 1}");
    if (at != NULL)
        memcpy(at, "\"current_value\": 0}", 19);
    put_text(&s, SCENE, scene2, 200);
    CHECK_RIGS(&s, 6, 9, 4, 2);
    ask_three(&s, 30, 0, 5);
    CHECK_RIGS(&s, 7, 11, 4, 3);

    /* A's figure: A's rig and the scene's (its instances' definitions). */
    char *figure = harness_read_file(FIXTURES "Figure.dsf", NULL);
    if (figure != NULL) {
        char *touched = NULL;
        if (asprintf(&touched, "%s\n", figure) >= 0) {
            put_text(&s, FIGURE_PATH, touched, 200);
            free(touched);
        }
        free(figure);
    }
    CHECK_RIGS(&s, 7, 11, 6, 1);
    ask_three(&s, 30, 0, 5);
    CHECK_RIGS(&s, 9, 12, 6, 3);

    /* A refused write (a bad formula) and the delete of a file no rig was
     * built from drop nothing. */
    char *bad = strdup(morphs);
    at = strstr(bad, "{\"op\": \"mult\"}");
    if (at != NULL)
        memcpy(at, "{\"op\": \"pow\"} ", 14);
    struct api_response r;
    api_put(&s, "/v1/files" MORPHS, bad, strlen(bad), &r);
    CHECK_STATUS(r, 422);
    CHECK_STR(api_json_str(r.json, "code"), "unknown-formula-operation");
    api_response_free(&r);
    put_text(&s, "/data/dsond/Rigs/Unrelated.dsf",
             "{\"file_version\": \"0.6.0.0\", \"asset_info\": {}, \"node_library\": "
             "[{\"id\": \"U\"}]}",
             201);
    api_delete(&s, "/v1/files/data/dsond/Rigs/Unrelated.dsf", &r);
    CHECK_STATUS(r, 200);
    api_response_free(&r);
    CHECK_RIGS(&s, 9, 12, 6, 3);
    ask_three(&s, 30, 0, 5);
    CHECK_RIGS(&s, 9, 15, 6, 3);
    free(bad);
    free(b1), free(b2), free(morphs), free(morphs2), free(scene), free(scene2);
    api_server_stop(&s);
    api_server_cleanup(&s);
}

/* ---- queries while the figure is re-ingested -------------------------------- */

/*
 * Two versions of the figure: version v has every center moved by
 * (10 v, 20 v, 0). With CTRLBend 0.5, A is at (10 v, 100 + 20 v, 0) and B
 * and C where check_bent says, moved the same.
 */
static char *figure_version(int v)
{
    char *text = NULL;
    double dx = 10.0 * v, dy = 20.0 * v;
    if (asprintf(&text,
                 "{\"file_version\": \"0.6.0.0\", \"asset_info\": {\"id\": \"" FIGURE_PATH "\"},"
                 " \"node_library\": ["
                 "{\"id\": \"Fig\", \"type\": \"figure\", \"center_point\": [{\"id\": \"x\","
                 " \"value\": %g}, {\"id\": \"y\", \"value\": %g}]},"
                 "{\"id\": \"A\", \"type\": \"bone\", \"parent\": \"#Fig\", \"center_point\":"
                 " [{\"id\": \"x\", \"value\": %g}, {\"id\": \"y\", \"value\": %g}]},"
                 "{\"id\": \"B\", \"type\": \"bone\", \"parent\": \"#A\", \"center_point\":"
                 " [{\"id\": \"x\", \"value\": %g}, {\"id\": \"y\", \"value\": %g}]},"
                 "{\"id\": \"C\", \"type\": \"bone\", \"parent\": \"#B\", \"center_point\":"
                 " [{\"id\": \"x\", \"value\": %g}, {\"id\": \"y\", \"value\": %g}]}]}",
                 dx, dy, dx, 100 + dy, dx, 150 + dy, dx, 200 + dy) < 0)
        return NULL;
    return text;
}

#define READERS 4
/* How long the writer alternates the versions (issue 10: 10 s). */
#define RACE_SECONDS 10.0

struct race {
    const struct api_server *server;
    char sha[2][65];
    /* The whole answer's shape: its nodes, and files[] but for the figure. */
    size_t nodes;
    json_t *other_files; /* uri -> sha256 */
    atomic_int done;
    atomic_int answers;
};

struct reader {
    struct race *race;
    int answers, seen[2], failures;
    char failure[512];
};

static const char race_request[] =
    "{\"figure\": \"" FIGURE "\", \"channels\": {\"CTRLBend?value\": 0.5}}";

/* Which version `answer` is, or -1 (with why in `why`) when it is not
 * exactly one of them. */
static int version_of(const struct race *race, const json_t *answer, char *why, size_t size)
{
    double ax = pos(answer, "A", 0);
    int v = ax == 0 ? 0 : ax == 10 ? 1 : -1;
    if (v < 0) {
        snprintf(why, size, "A at x = %.17g", ax);
        return -1;
    }
    double dx = 10.0 * v, dy = 20.0 * v;
    double bx = dx - 50 * sin(15 * DEG), by = 100 + dy + 50 * cos(15 * DEG);
    double want[3][2] = {
        {dx, 100 + dy}, {bx, by}, {bx - 50 * sin(25 * DEG), by + 50 * cos(25 * DEG)}};
    const char *ids[] = {"A", "B", "C"};
    for (int n = 0; n < 3; n++)
        for (int axis = 0; axis < 2; axis++)
            if (!(fabs(pos(answer, ids[n], axis) - want[n][axis]) <= 1e-9)) {
                snprintf(why, size, "version %d by A, but %s[%d] = %.17g (expected %.17g)", v,
                         ids[n], axis, pos(answer, ids[n], axis), want[n][axis]);
                return -1;
            }
    if (json_array_size(json_object_get(answer, "nodes")) != race->nodes) {
        snprintf(why, size, "version %d by A, but %zu nodes (expected %zu)", v,
                 json_array_size(json_object_get(answer, "nodes")), race->nodes);
        return -1;
    }
    const char *sha = NULL;
    size_t i, others = 0;
    json_t *file;
    json_array_foreach(json_object_get(answer, "files"), i, file)
    {
        const char *uri = api_json_str(file, "uri");
        const char *file_sha = api_json_str(file, "sha256");
        if (uri != NULL && strcmp(uri, FIGURE_PATH) == 0) {
            sha = file_sha;
            continue;
        }
        const char *want_sha =
            json_string_value(json_object_get(race->other_files, uri ? uri : ""));
        if (want_sha == NULL || file_sha == NULL || strcmp(want_sha, file_sha) != 0) {
            snprintf(why, size, "files[%zu] %s has sha256 %s (expected %s)", i,
                     uri ? uri : "(none)", file_sha ? file_sha : "(none)",
                     want_sha ? want_sha : "no such file");
            return -1;
        }
        others++;
    }
    if (others != json_object_size(race->other_files)) {
        snprintf(why, size, "files[] lists %zu files besides the figure (expected %zu)", others,
                 json_object_size(race->other_files));
        return -1;
    }
    if (sha == NULL || strcmp(sha, race->sha[v]) != 0) {
        snprintf(why, size, "positions of version %d, figure sha256 %s (expected %s)", v,
                 sha != NULL ? sha : "(none)", race->sha[v]);
        return -1;
    }
    return v;
}

static void *read_main(void *context)
{
    struct reader *reader = context;
    struct race *race = reader->race;
    while (!atomic_load(&race->done)) {
        struct api_response r;
        api_post_text(race->server, "/v1/transforms", race_request, &r);
        char why[400] = "";
        int v = -1;
        if (r.status != 200)
            snprintf(why, sizeof why, "%s", api_describe(&r));
        else
            v = version_of(race, r.json, why, sizeof why);
        if (v < 0) {
            if (reader->failures++ == 0)
                snprintf(reader->failure, sizeof reader->failure, "%s", why);
        } else {
            reader->seen[v]++;
        }
        reader->answers++;
        atomic_fetch_add(&race->answers, 1);
        api_response_free(&r);
    }
    return NULL;
}

TEST(queries_during_reingests_see_one_whole_version)
{
    struct api_server s;
    if (!start_with_rig(&s))
        return;
    struct race race = {.server = &s};
    char *versions[2] = {figure_version(0), figure_version(1)};
    struct api_response r;
    /* Each version once, for its sha256; version 0 stays. */
    for (int v = 1; v >= 0; v--) {
        api_put(&s, "/v1/files" FIGURE_PATH, versions[v], strlen(versions[v]), &r);
        CHECK_STATUS(r, 200);
        snprintf(race.sha[v], sizeof race.sha[v], "%s",
                 api_json_str(r.json, "sha256") ? api_json_str(r.json, "sha256") : "");
        api_response_free(&r);
    }
    CHECK(strcmp(race.sha[0], race.sha[1]) != 0);
    /* curl's global setup happens here, before any thread. The first answer
     * gives the shape every later one must have. */
    json_t *answer = post_ok(&s, race_request);
    race.nodes = json_array_size(json_object_get(answer, "nodes"));
    race.other_files = json_object();
    size_t f;
    json_t *file;
    json_array_foreach(json_object_get(answer, "files"), f, file)
    {
        const char *uri = api_json_str(file, "uri"), *sha = api_json_str(file, "sha256");
        if (uri != NULL && sha != NULL && strcmp(uri, FIGURE_PATH) != 0)
            json_object_set_new(race.other_files, uri, json_string(sha));
    }
    CHECK_MSG(race.nodes >= 4 && json_object_size(race.other_files) >= 1,
              "before the race: %zu nodes, %zu other files", race.nodes,
              json_object_size(race.other_files));
    char why[400] = "";
    CHECK_MSG(version_of(&race, answer, why, sizeof why) == 0, "before the race: %s", why);
    json_decref(answer);

    struct reader readers[READERS];
    pthread_t threads[READERS];
    memset(readers, 0, sizeof readers);
    for (int i = 0; i < READERS; i++) {
        readers[i].race = &race;
        pthread_create(&threads[i], NULL, read_main, &readers[i]);
    }
    /* The writer: alternate versions, letting some queries run between two
     * writes; after each write the very next query sees the new version. */
    int stale = 0, puts = 0;
    double race_end = api_now_seconds() + RACE_SECONDS;
    for (int k = 0; api_now_seconds() < race_end; k++, puts++) {
        int v = (k + 1) % 2;
        api_put(&s, "/v1/files" FIGURE_PATH, versions[v], strlen(versions[v]), &r);
        CHECK_STATUS(r, 200);
        api_response_free(&r);
        struct api_response q;
        api_post_text(&s, "/v1/transforms", race_request, &q);
        why[0] = '\0';
        int got = q.status == 200 ? version_of(&race, q.json, why, sizeof why) : -1;
        if (got != v && stale++ == 0)
            harness_fail(__FILE__, __LINE__, "write %d: the next query answered version %d (%s)", k,
                         got, why);
        api_response_free(&q);
        int mark = atomic_load(&race.answers);
        double deadline = api_now_seconds() + 5;
        while (atomic_load(&race.answers) < mark + READERS && api_now_seconds() < deadline)
            api_sleep_ms(1);
    }
    atomic_store(&race.done, 1);
    int total = 0, seen[2] = {0, 0};
    for (int i = 0; i < READERS; i++) {
        pthread_join(threads[i], NULL);
        CHECK_MSG(readers[i].failures == 0, "reader %d: %d of %d answers not one version: %s", i,
                  readers[i].failures, readers[i].answers, readers[i].failure);
        total += readers[i].answers;
        seen[0] += readers[i].seen[0];
        seen[1] += readers[i].seen[1];
    }
    printf("# %d writes and %d answers in %.0f s (%d of version 0, %d of version 1)\n", puts, total,
           RACE_SECONDS, seen[0], seen[1]);
    CHECK_MSG(puts >= 2 && total >= puts * READERS, "only %d answers during %d writes", total,
              puts);
    CHECK_MSG(seen[0] > 0 && seen[1] > 0, "versions seen: %d and %d", seen[0], seen[1]);
    CHECK_INT(stale, 0);
    json_decref(race.other_files);
    free(versions[0]);
    free(versions[1]);
    api_server_stop(&s);
    api_server_cleanup(&s);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "rigs");
}
