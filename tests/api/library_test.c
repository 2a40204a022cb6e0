/*
 * library_test: a whole content library through a real dsond: references
 * across files (wearables, characters derived through `source`, relative
 * paths, spaces, '#' and mismatched case in paths, cycles), the unresolved
 * -> resolved -> unresolved lifecycle, content roots (scans, rescans,
 * on-demand ingests) and every way a content path could escape its root.
 *
 * The library is tests/fixtures/library (a content root); expected numbers
 * are computed by hand in the comments next to them.
 */
#define _GNU_SOURCE
#include <fcntl.h>
#include <jansson.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "../unit/harness.h"
#include "api_client.h"

#define LIBRARY     "tests/fixtures/library"
#define BASE_PATH   "/data/Test Co/Figures/Base Figure.dsf"
#define BASE_URL    "/v1/files/data/Test%20Co/Figures/Base%20Figure.dsf"
#define BASE_URI    "/data/Test%20Co/Figures/Base%20Figure.dsf"
#define JACKET_PATH "/data/Test Co/Wearables/Jacket #1.dsf"
#define JACKET_URL  "/v1/files/data/Test%20Co/Wearables/Jacket%20%231.dsf"
#define JACKET_URI  "/data/Test%20Co/Wearables/Jacket%20%231.dsf"
#define BELT_PATH   "/data/Test Co/Wearables/Accessories/Belt.dsf"
#define BELT_URL    "/v1/files/data/Test%20Co/Wearables/Accessories/Belt.dsf"
#define HERO_PATH   "/data/Test Co/Characters/Hero.dsf"
#define HERO_URL    "/v1/files/data/Test%20Co/Characters/Hero.dsf"
#define HERO_URI    "/data/Test%20Co/Characters/Hero.dsf"

static const char *library_dir(void)
{
    const char *dir = getenv("DSOND_LIBRARY");
    return dir != NULL && dir[0] != '\0' ? dir : LIBRARY;
}

static char *library_file(const char *content_path, size_t *len)
{
    char path[600];
    snprintf(path, sizeof path, "%s%s", library_dir(), content_path);
    char *data = harness_read_file(path, len);
    if (data == NULL)
        harness_fail(__FILE__, __LINE__, "cannot read %s", path);
    return data;
}

#define PUT_LIBRARY(server, url, path, status) put_library_at(server, url, path, status, __LINE__)
static void put_library_at(const struct api_server *server, const char *url,
                           const char *content_path, long status, int line)
{
    size_t len = 0;
    struct api_response r;
    char *data = library_file(content_path, &len);
    if (data == NULL)
        return;
    api_put(server, url, data, len, &r);
    if (r.status != status)
        harness_fail(__FILE__, line, "PUT %s: %s, expected %ld", url, api_describe(&r), status);
    api_response_free(&r);
    free(data);
}

/* POSTs a transform request; the answer's status and JSON (new, or NULL). */
static json_t *transforms(const struct api_server *server, const char *request, long *status)
{
    struct api_response r;
    api_post_text(server, "/v1/transforms", request, &r);
    *status = r.status;
    json_t *body = json_incref(r.json);
    api_response_free(&r);
    return body;
}

static json_t *node_named(const json_t *answer, const char *id)
{
    size_t i;
    json_t *entry;
    json_array_foreach(json_object_get(answer, "nodes"), i, entry)
    {
        if (strcmp(api_json_str(entry, "id"), id) == 0)
            return entry;
    }
    return NULL;
}

#define CHECK_AT(answer, id, x, y, z) check_at(answer, id, x, y, z, __LINE__)
static void check_at(const json_t *answer, const char *id, double x, double y, double z, int line)
{
    json_t *entry = node_named(answer, id);
    if (entry == NULL) {
        harness_fail(__FILE__, line, "node %s is not in the answer", id);
        return;
    }
    json_t *position = json_object_get(entry, "position");
    double got[3] = {api_json_at(position, 0), api_json_at(position, 1), api_json_at(position, 2)};
    if (fabs(got[0] - x) > 1e-9 || fabs(got[1] - y) > 1e-9 || fabs(got[2] - z) > 1e-9)
        harness_fail(__FILE__, line, "%s at (%g, %g, %g), expected (%g, %g, %g)", id, got[0],
                     got[1], got[2], x, y, z);
}

static bool list_has(const json_t *list, const char *text)
{
    size_t i;
    json_t *entry;
    json_array_foreach(list, i, entry)
    {
        if (json_is_string(entry) && strcasecmp(json_string_value(entry), text) == 0)
            return true;
    }
    return false;
}

static char *files_snapshot(const struct api_server *server)
{
    struct api_response r;
    api_get(server, "/v1/files?limit=1000", &r);
    char *text = r.json != NULL ? json_dumps(r.json, JSON_COMPACT | JSON_SORT_KEYS) : NULL;
    api_response_free(&r);
    return text;
}

static bool unresolved_has(const struct api_server *server, const char *target)
{
    struct api_response r;
    api_get(server, "/v1/unresolved?limit=1000", &r);
    bool found = false;
    size_t i;
    json_t *entry;
    json_array_foreach(json_object_get(r.json, "unresolved"), i, entry)
    {
        const char *uri = api_json_str(entry, "target_uri");
        if (uri != NULL && strcasecmp(uri, target) == 0)
            found = true;
    }
    api_response_free(&r);
    return found;
}

/* Waits (at most 20 s) for the background scan to end; its last report (new). */
static json_t *wait_for_scan(const struct api_server *server)
{
    for (int i = 0; i < 400; i++) {
        struct api_response r;
        api_get(server, "/v1/scan", &r);
        const char *state = api_json_str(r.json, "state");
        if (state != NULL && json_is_false(json_object_get(r.json, "running")) &&
            strcmp(state, "walking") != 0 && strcmp(state, "ingesting") != 0) {
            json_t *report = json_incref(r.json);
            api_response_free(&r);
            return report;
        }
        api_response_free(&r);
        usleep(50 * 1000);
    }
    harness_fail(__FILE__, __LINE__, "the scan did not end within 20 s");
    return NULL;
}

static json_t *scan(const struct api_server *server)
{
    struct api_response r;
    api_post(server, "/v1/scan", NULL, 0, &r);
    CHECK_MSG(r.status == 202, "POST /v1/scan: %s", api_describe(&r));
    api_response_free(&r);
    return wait_for_scan(server);
}

TEST(wearable_first_is_409_then_resolves_then_409_again)
{
    struct api_server s;
    long status = 0;
    if (api_server_start(&s, NULL) != 0)
        return;
    const char *request =
        "{\"figure\": \"" JACKET_URI "#jacket_sleeve\", \"channels\": {\"" BASE_URI
        "#l_arm?rotation/z\": 90}}";

    /* The wearable arrives first: its parent is listed as unresolved. */
    PUT_LIBRARY(&s, JACKET_URL, JACKET_PATH, 201);
    CHECK(unresolved_has(&s, BASE_URI "#l_arm"));
    json_t *answer = transforms(&s, request, &status);
    CHECK_INT(status, 409);
    CHECK_STR(api_json_str(answer, "code"), "unresolved-parent");
    CHECK(list_has(json_object_get(answer, "missing"), BASE_URI "#l_arm"));
    json_decref(answer);

    /* The figure arrives: nothing is re-ingested, the same query answers.
     * l_arm at (20,140,0) turns 90 about z; the sleeve (30,140,0) is 10 along
     * +x from it, so it goes to (20,150,0); the cuff, 15 further along the
     * sleeve, to (20,165,0). */
    PUT_LIBRARY(&s, BASE_URL, BASE_PATH, 201);
    CHECK(!unresolved_has(&s, BASE_URI "#l_arm"));
    answer = transforms(&s, request, &status);
    CHECK_INT(status, 200);
    CHECK_AT(answer, "jacket_sleeve", 20, 150, 0);
    CHECK_AT(answer, "jacket_cuff", 20, 165, 0);
    json_decref(answer);

    /* The figure goes: unresolved again, and no stale answer is served. */
    struct api_response r;
    api_delete(&s, BASE_URL, &r);
    CHECK_INT(r.status, 200);
    api_response_free(&r);
    CHECK(unresolved_has(&s, BASE_URI "#l_arm"));
    answer = transforms(&s, request, &status);
    CHECK_INT(status, 409);
    CHECK(list_has(json_object_get(answer, "missing"), BASE_URI "#l_arm"));
    json_decref(answer);

    /* A replacement without the target node unresolves it too. */
    PUT_LIBRARY(&s, BASE_URL, BASE_PATH, 201);
    const char *no_arm = "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"node_library\":"
                         "[{\"id\":\"BaseFigure\",\"type\":\"figure\"}]}";
    api_put(&s, BASE_URL, no_arm, strlen(no_arm), &r);
    CHECK_INT(r.status, 200);
    api_response_free(&r);
    answer = transforms(&s, request, &status);
    CHECK_INT(status, 409);
    json_decref(answer);
    api_server_cleanup(&s);
}

TEST(figure_query_takes_wearables_from_other_files)
{
    struct api_server s;
    long status = 0;
    if (api_server_start(&s, NULL) != 0)
        return;
    PUT_LIBRARY(&s, BASE_URL, BASE_PATH, 201);
    PUT_LIBRARY(&s, JACKET_URL, JACKET_PATH, 201);
    PUT_LIBRARY(&s, BELT_URL, BELT_PATH, 201);
    json_t *answer = transforms(&s, "{\"figure\": \"" BASE_URI "#BaseFigure\"}", &status);
    CHECK_INT(status, 200);
    /* At rest every joint sits on its center point, in whichever file it is. */
    CHECK_AT(answer, "l_hand", 50, 140, 0);
    CHECK_AT(answer, "jacket_sleeve", 30, 140, 0);
    CHECK_AT(answer, "jacket_cuff", 45, 140, 0);
    CHECK_AT(answer, "belt", 0, 95, 0);
    CHECK_AT(answer, "jacket_belt_anchor", 0, 95, 0);
    /* Parents before children, across files. */
    size_t i;
    json_t *entry;
    json_t *seen = json_object();
    json_array_foreach(json_object_get(answer, "nodes"), i, entry)
    {
        const char *parent = api_json_str(entry, "parent");
        if (parent != NULL)
            CHECK_MSG(json_object_get(seen, parent) != NULL, "%s comes before its parent %s",
                      api_json_str(entry, "uri"), parent);
        json_object_set_new(seen, api_json_str(entry, "uri"), json_true());
    }
    json_decref(seen);
    CHECK_INT(json_array_size(json_object_get(answer, "nodes")), 9);
    json_decref(answer);
    api_server_cleanup(&s);
}

TEST(relative_paths_spaces_hash_and_case)
{
    struct api_server s;
    struct api_response r;
    if (api_server_start(&s, NULL) != 0)
        return;
    PUT_LIBRARY(&s, BASE_URL, BASE_PATH, 201);
    PUT_LIBRARY(&s, JACKET_URL, JACKET_PATH, 201);
    PUT_LIBRARY(&s, BELT_URL, BELT_PATH, 201);

    /* "Accessories/Belt.dsf#belt" is relative to the jacket's folder. */
    char *uri = api_escape(JACKET_URI "#jacket_belt_anchor");
    char path[700];
    snprintf(path, sizeof path, "/v1/nodes?uri=%s", uri);
    free(uri);
    api_get(&s, path, &r);
    CHECK_INT(r.status, 200);
    CHECK_STR(api_json_str(r.json, "parent"),
              "/data/Test%20Co/Wearables/Accessories/Belt.dsf#belt");
    CHECK(json_is_true(json_object_get(r.json, "parent_resolved")));
    api_response_free(&r);

    /* The sleeve's parent is written in other case, with %20. */
    uri = api_escape(JACKET_URI "#jacket_sleeve");
    snprintf(path, sizeof path, "/v1/nodes?uri=%s", uri);
    free(uri);
    api_get(&s, path, &r);
    CHECK_STR(api_json_str(r.json, "parent"), BASE_URI "#l_arm");
    api_response_free(&r);

    /* Files are found whatever the case of the path; ids are exact. */
    api_get(&s, "/v1/files/data/test%20co/figures/BASE%20FIGURE.DSF", &r);
    CHECK_INT(r.status, 200);
    CHECK_STR(api_json_str(r.json, "path"), BASE_PATH);
    api_response_free(&r);
    uri = api_escape("/data/test%20co/figures/base%20figure.dsf#L_ARM");
    snprintf(path, sizeof path, "/v1/nodes?uri=%s", uri);
    free(uri);
    api_get(&s, path, &r);
    CHECK_INT(r.status, 404);
    CHECK_STR(api_json_str(r.json, "code"), "node-not-found");
    api_response_free(&r);

    /* The '#' inside a file name is %23 in URIs and stays in the path. */
    api_get(&s, JACKET_URL, &r);
    CHECK_STR(api_json_str(r.json, "path"), JACKET_PATH);
    CHECK_STR(api_json_str(r.json, "uri"), JACKET_URI);
    api_response_free(&r);
    api_server_cleanup(&s);
}

TEST(character_derived_through_source_takes_keys_written_against_the_base)
{
    struct api_server s;
    long status = 0;
    struct api_response r;
    if (api_server_start(&s, NULL) != 0)
        return;
    PUT_LIBRARY(&s, BASE_URL, BASE_PATH, 201);
    PUT_LIBRARY(&s, HERO_URL, HERO_PATH, 201);
    PUT_LIBRARY(&s, JACKET_URL, JACKET_PATH, 201);

    /* The key names the base's l_arm; the figure is Hero, so it is Hero's
     * l_arm (22,152,0) that turns: Hero's hand, 33 along +x, goes to
     * (22,185,0). Hero keeps its own values (hip at 110, not 100). */
    json_t *answer = transforms(&s,
                                "{\"figure\": \"" HERO_URI "#Hero\", \"channels\": {\"" BASE_URI
                                "#l_arm?rotation/z\": 90}}",
                                &status);
    CHECK_INT(status, 200);
    CHECK_AT(answer, "hip", 0, 110, 0);
    CHECK_AT(answer, "l_hand", 22, 185, 0);
    CHECK_INT(json_array_size(json_object_get(answer, "unmatched")), 0);
    /* The jacket, parented to the base's l_arm, follows Hero's: the sleeve
     * (30,140,0) is (8,-12,0) from Hero's l_arm; turned 90 about z that is
     * (12,8,0), so (34,160,0). The base's own bones are not pulled in. */
    CHECK_AT(answer, "jacket_sleeve", 34, 160, 0);
    CHECK_INT(json_array_size(json_object_get(answer, "nodes")), 7);
    json_t *hand = node_named(answer, "l_hand");
    CHECK_STR(api_json_str(hand, "uri"), HERO_URI "#l_hand");
    json_decref(answer);

    /* A pose-preset key by name reaches the same node. */
    answer = transforms(&s,
                        "{\"figure\": \"" HERO_URI "#Hero\", \"channels\": "
                        "{\"name://@selection/l_arm:?rotation/z/value\": 90}}",
                        &status);
    CHECK_AT(answer, "l_hand", 22, 185, 0);
    json_decref(answer);

    /* The node shows its resolved source, and the base shows what derives from it. */
    char *uri = api_escape(HERO_URI "#l_arm");
    char path[600];
    snprintf(path, sizeof path, "/v1/nodes?uri=%s", uri);
    free(uri);
    api_get(&s, path, &r);
    CHECK_STR(api_json_str(api_json_path(r.json, "source"), "uri"), BASE_URI "#l_arm");
    CHECK(json_is_true(api_json_path(r.json, "source.resolved")));
    api_response_free(&r);
    uri = api_escape(BASE_URI "#l_arm");
    snprintf(path, sizeof path, "/v1/nodes?uri=%s", uri);
    free(uri);
    api_get(&s, path, &r);
    CHECK(list_has(json_object_get(r.json, "derived"), HERO_URI "#l_arm"));
    api_response_free(&r);
    api_server_cleanup(&s);
}

TEST(cross_file_cycle_is_409_naming_it)
{
    struct api_server s;
    long status = 0;
    if (api_server_start(&s, NULL) != 0)
        return;
    PUT_LIBRARY(&s, "/v1/files/data/Test%20Co/Cycle/A.dsf", "/data/Test Co/Cycle/A.dsf", 201);
    PUT_LIBRARY(&s, "/v1/files/data/Test%20Co/Cycle/B.dsf", "/data/Test Co/Cycle/B.dsf", 201);
    const char *requests[] = {"{\"figure\": \"/data/Test%20Co/Cycle/A.dsf#a\"}",
                              "{\"nodes\": [\"/data/Test%20Co/Cycle/B.dsf#b\"]}"};
    for (int i = 0; i < 2; i++) {
        json_t *answer = transforms(&s, requests[i], &status);
        CHECK_INT(status, 409);
        CHECK_STR(api_json_str(answer, "code"), "reference-cycle");
        json_t *cycle = json_object_get(answer, "cycle");
        CHECK(list_has(cycle, "/data/Test%20Co/Cycle/A.dsf#a"));
        CHECK(list_has(cycle, "/data/Test%20Co/Cycle/B.dsf#b"));
        json_decref(answer);
    }
    api_server_cleanup(&s);
}

TEST(scan_ingests_the_library_and_rescans_incrementally)
{
    struct api_server s;
    const char *args[] = {"--content-root", library_dir(), NULL};
    if (api_server_start(&s, args) != 0)
        return;
    json_t *report = scan(&s);
    CHECK_STR(api_json_str(report, "state"), "done");
    CHECK_INT(api_json_num(report, "files_total"), 6);
    CHECK_INT(api_json_num(report, "files_failed"), 0);
    CHECK_INT(api_json_num(report, "files_ingested") + api_json_num(report, "files_unchanged"), 6);
    json_decref(report);

    report = scan(&s);
    CHECK_INT(api_json_num(report, "files_read"), 0);
    CHECK_INT(api_json_num(report, "files_unchanged"), 6);
    CHECK_INT(api_json_num(report, "files_dropped"), 0);
    json_decref(report);

    long status = 0;
    json_t *answer = transforms(&s, "{\"figure\": \"" HERO_URI "#Hero\"}", &status);
    CHECK_INT(status, 200);
    CHECK_AT(answer, "l_hand", 55, 152, 0);
    json_decref(answer);

    struct api_response r;
    api_get(&s, "/v1/scan", &r);
    CHECK_INT(r.status, 200);
    CHECK(json_is_number(json_object_get(r.json, "bytes_per_second")));
    api_response_free(&r);
    api_server_cleanup(&s);
}

TEST(files_under_a_root_load_on_demand)
{
    struct api_server s;
    long status = 0;
    const char *args[] = {"--content-root", library_dir(), NULL};
    if (api_server_start(&s, args) != 0)
        return;
    /* Nothing was scanned: the jacket is ingested for the query, and the base
     * figure for the jacket's parent. */
    json_t *answer = transforms(&s, "{\"figure\": \"" JACKET_URI "#jacket_sleeve\"}", &status);
    CHECK_INT(status, 200);
    CHECK_AT(answer, "jacket_cuff", 45, 140, 0);
    json_decref(answer);
    struct api_response r;
    api_get(&s, BASE_URL, &r);
    CHECK_INT(r.status, 200);
    CHECK_STR(api_json_str(r.json, "path"), BASE_PATH);
    api_response_free(&r);

    /* An upload that needs a file under a root gets it too. */
    const char *child = "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"node_library\":[{\"id\":"
                        "\"prop\",\"parent\":\"" HERO_URI "#l_hand\"}]}";
    api_put(&s, "/v1/files/data/Uploads/Prop.dsf", child, strlen(child), &r);
    CHECK_INT(r.status, 201);
    CHECK_INT(json_array_size(json_object_get(r.json, "unresolved")), 0);
    api_response_free(&r);
    api_get(&s, HERO_URL, &r);
    CHECK_INT(r.status, 200);
    api_response_free(&r);
    api_server_cleanup(&s);
}

/* A temporary root with one good file and a link that leaves the root. */
static void make_escape_root(char *root, size_t size, char *outside, size_t outside_size)
{
    char dir[] = "/tmp/dsond-escape-XXXXXX";
    if (mkdtemp(dir) == NULL)
        return;
    snprintf(root, size, "%s/root", dir);
    snprintf(outside, outside_size, "%s/outside.dsf", dir);
    char data_dir[600];
    snprintf(data_dir, sizeof data_dir, "%s/data", root);
    mkdir(root, 0755);
    mkdir(data_dir, 0755);
    const char *doc = "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"node_library\":"
                      "[{\"id\":\"x\",\"type\":\"figure\"}]}";
    FILE *f = fopen(outside, "w");
    if (f != NULL) {
        fputs(doc, f);
        fclose(f);
    }
    char good[700], link[700];
    snprintf(good, sizeof good, "%s/good.dsf", data_dir);
    f = fopen(good, "w");
    if (f != NULL) {
        fputs(doc, f);
        fclose(f);
    }
    snprintf(link, sizeof link, "%s/evil.dsf", data_dir);
    if (symlink(outside, link) != 0)
        harness_fail(__FILE__, __LINE__, "cannot create the symbolic link");
}

TEST(content_paths_never_escape_the_roots)
{
    struct api_server s;
    char root[600] = "", outside[600] = "";
    make_escape_root(root, sizeof root, outside, sizeof outside);
    const char *args[] = {"--content-root", root, NULL};
    if (api_server_start(&s, args) != 0)
        return;
    const char *doc = "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"node_library\":"
                      "[{\"id\":\"a\"}]}";
    struct api_response r;
    api_put(&s, "/v1/files/data/Keep.dsf", doc, strlen(doc), &r);
    CHECK_INT(r.status, 201);
    api_response_free(&r);
    char *before = files_snapshot(&s);

    struct {
        const char *method, *url, *body, *code;
    } cases[] = {
        {"PUT", "/v1/files/data/%2e%2e/x.dsf", NULL, "path-escape"},
        {"PUT", "/v1/files/data/sub/%2E%2E/%2E%2E/x.dsf", NULL, "path-escape"},
        {"PUT", "/v1/files/data/..%5Cx.dsf", NULL, "path-escape"},
        {"PUT", "/v1/files/C:/Windows/x.dsf", NULL, "path-escape"},
        {"PUT", "/v1/files/data/x%00.dsf", NULL, "invalid-path"},
        {"GET", "/v1/files/data/%2e%2e/%2e%2e/etc/passwd", NULL, "path-escape"},
        {"DELETE", "/v1/files/data/%2e%2e/Keep.dsf", NULL, "path-escape"},
        {"PUT", "/v1/files/data/Rel.dsf",
         "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"node_library\":[{\"id\":\"a\","
         "\"parent\":\"../../../etc/x.dsf#a\"}]}",
         "path-escape"},
        {"POST", "/v1/files",
         "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"/C%3A/Users/me/x.dsf\"},"
         "\"node_library\":[{\"id\":\"a\"}]}",
         "path-escape"},
        {"POST", "/v1/transforms", "{\"figure\": \"/data/evil.dsf#x\"}", "path-escape"},
        {"POST", "/v1/transforms", "{\"figure\": \"/data/../evil.dsf#x\"}", "path-escape"},
        {"GET", "/v1/nodes?uri=%2Fdata%2Fevil.dsf%23x", NULL, "path-escape"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        const char *body = cases[i].body != NULL ? cases[i].body : doc;
        api_request(&s, cases[i].method, cases[i].url, body, strlen(body), NULL, &r);
        CHECK_MSG(r.status == 400, "%s %s: %s, expected 400", cases[i].method, cases[i].url,
                  api_describe(&r));
        CHECK_MSG(api_json_str(r.json, "code") != NULL &&
                      strcmp(api_json_str(r.json, "code"), cases[i].code) == 0,
                  "%s %s: code %s, expected %s", cases[i].method, cases[i].url,
                  api_json_str(r.json, "code"), cases[i].code);
        CHECK_MSG(api_json_str(r.json, "field") != NULL, "%s %s names no path", cases[i].method,
                  cases[i].url);
        api_response_free(&r);
        char *after = files_snapshot(&s);
        CHECK_MSG(before != NULL && after != NULL && strcmp(before, after) == 0,
                  "%s %s changed the cache", cases[i].method, cases[i].url);
        free(after);
    }
    free(before);

    /* A scan reads the good file and reports the link, without reading it. */
    json_t *report = scan(&s);
    CHECK_INT(api_json_num(report, "files_failed"), 1);
    json_t *failure = json_array_get(json_object_get(report, "failures"), 0);
    CHECK_STR(api_json_str(failure, "code"), "path-escape");
    CHECK_STR(api_json_str(failure, "path"), "/data/evil.dsf");
    json_decref(report);
    api_get(&s, "/v1/files/data/evil.dsf", &r);
    CHECK_INT(r.status, 404);
    api_response_free(&r);
    api_server_cleanup(&s);
    char command[1400];
    snprintf(command, sizeof command, "rm -rf \"%s\" \"%s\"", root, outside);
    CHECK(system(command) == 0);
}

/* Writes `count` small figure files under `root`/data/gen/NNN/. */
static void generate_root(const char *root, int count)
{
    char path[700];
    for (int i = 0; i < count; i++) {
        snprintf(path, sizeof path, "%s/data", root);
        mkdir(path, 0755);
        snprintf(path, sizeof path, "%s/data/gen", root);
        mkdir(path, 0755);
        snprintf(path, sizeof path, "%s/data/gen/%03d", root, i / 50);
        mkdir(path, 0755);
        snprintf(path, sizeof path, "%s/data/gen/%03d/File%05d.dsf", root, i / 50, i);
        FILE *f = fopen(path, "w");
        if (f == NULL)
            continue;
        fprintf(f,
                "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"node_library\":["
                "{\"id\":\"F%d\",\"type\":\"figure\"},{\"id\":\"b\",\"type\":\"bone\","
                "\"parent\":\"#F%d\",\"center_point\":[{\"id\":\"y\",\"value\":%d}]}]}",
                i, i, i);
        fclose(f);
    }
}

TEST(rescan_after_touching_ten_files_reads_exactly_those)
{
    struct api_server s;
    char dir[] = "/tmp/dsond-rescan-XXXXXX";
    if (mkdtemp(dir) == NULL)
        return;
    generate_root(dir, 300);
    const char *args[] = {"--content-root", dir, NULL};
    if (api_server_start(&s, args) != 0)
        return;
    json_t *report = scan(&s);
    CHECK_INT(api_json_num(report, "files_read"), 300);
    CHECK_INT(api_json_num(report, "files_ingested"), 300);
    json_decref(report);

    /* Ten files get a new mtime, two new bytes, one disappears. */
    struct timespec times[2] = {{0, UTIME_OMIT}, {1700000000, 0}};
    for (int i = 0; i < 10; i++) {
        char path[700];
        snprintf(path, sizeof path, "%s/data/gen/%03d/File%05d.dsf", dir, (i * 29) / 50, i * 29);
        CHECK(utimensat(AT_FDCWD, path, times, 0) == 0);
    }
    report = scan(&s);
    CHECK_INT(api_json_num(report, "files_read"), 10);
    CHECK_INT(api_json_num(report, "files_unchanged"), 300);
    CHECK_INT(api_json_num(report, "files_ingested"), 0);
    json_decref(report);

    char path[700];
    snprintf(path, sizeof path, "%s/data/gen/000/File00001.dsf", dir);
    FILE *f = fopen(path, "w");
    if (f != NULL) {
        fputs(
            "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"node_library\":[{\"id\":\"new\"}]}",
            f);
        fclose(f);
    }
    snprintf(path, sizeof path, "%s/data/gen/000/File00002.dsf", dir);
    CHECK(unlink(path) == 0);
    report = scan(&s);
    CHECK_INT(api_json_num(report, "files_read"), 1);
    CHECK_INT(api_json_num(report, "files_ingested"), 1);
    CHECK_INT(api_json_num(report, "files_dropped"), 1);
    json_decref(report);
    struct api_response r;
    api_get(&s, "/v1/files/data/gen/000/File00002.dsf", &r);
    CHECK_INT(r.status, 404);
    api_response_free(&r);
    api_get(&s, "/v1/files/data/gen/000/File00001.dsf/nodes", &r);
    CHECK_STR(api_json_str(json_array_get(json_object_get(r.json, "nodes"), 0), "id"), "new");
    api_response_free(&r);

    /* Uploads are never dropped by a scan. */
    const char *doc = "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"node_library\":[]}";
    api_put(&s, "/v1/files/data/Uploaded.dsf", doc, strlen(doc), &r);
    api_response_free(&r);
    report = scan(&s);
    CHECK_INT(api_json_num(report, "files_dropped"), 0);
    json_decref(report);
    api_get(&s, "/v1/files/data/Uploaded.dsf", &r);
    CHECK_INT(r.status, 200);
    api_response_free(&r);
    api_server_cleanup(&s);
    char command[700];
    snprintf(command, sizeof command, "rm -rf %s", dir);
    CHECK(system(command) == 0);
}

TEST(scan_without_roots_and_twice_at_once)
{
    struct api_server s;
    struct api_response r;
    if (api_server_start(&s, NULL) != 0)
        return;
    api_post(&s, "/v1/scan", NULL, 0, &r);
    CHECK_INT(r.status, 409);
    CHECK_STR(api_json_str(r.json, "code"), "no-content-roots");
    api_response_free(&r);
    api_get(&s, "/v1/scan", &r);
    CHECK_STR(api_json_str(r.json, "state"), "idle");
    api_response_free(&r);
    api_server_cleanup(&s);

    /* A second scan asked for while one runs is refused; 2,000 files keep
     * the first busy for about a second here, far longer than two requests. */
    char dir[] = "/tmp/dsond-twice-XXXXXX";
    if (mkdtemp(dir) == NULL)
        return;
    generate_root(dir, 2000);
    const char *args[] = {"--content-root", dir, NULL};
    if (api_server_start(&s, args) != 0)
        return;
    api_post(&s, "/v1/scan", NULL, 0, &r);
    CHECK_INT(r.status, 202);
    api_response_free(&r);
    api_post(&s, "/v1/scan", NULL, 0, &r);
    CHECK_INT(r.status, 409);
    CHECK_STR(api_json_str(r.json, "code"), "scan-running");
    api_response_free(&r);
    json_t *report = wait_for_scan(&s);
    CHECK_INT(api_json_num(report, "files_ingested"), 2000);
    json_decref(report);
    api_server_cleanup(&s);
    char command[700];
    snprintf(command, sizeof command, "rm -rf %s", dir);
    CHECK(system(command) == 0);
}

/* Writes `text` to root/relative (the folders must exist). */
static void write_root_file(const char *root, const char *relative, const char *text)
{
    char path[700];
    snprintf(path, sizeof path, "%s/%s", root, relative);
    FILE *f = fopen(path, "w");
    CHECK_MSG(f != NULL, "cannot write %s", path);
    if (f == NULL)
        return;
    fputs(text, f);
    fclose(f);
}

TEST(scan_skips_file_names_that_are_not_utf8_with_their_reason)
{
    /* Issue 10, finding 2: a content-root file named with byte 0xff was
     * stored through a scan, after which the listings answered 500; the scan
     * counted it as failed with no reason given. */
    struct api_server s;
    char dir[] = "/tmp/dsond-utf8-XXXXXX";
    if (mkdtemp(dir) == NULL)
        return;
    char path[700];
    snprintf(path, sizeof path, "%s/data", dir);
    CHECK(mkdir(path, 0755) == 0);
    snprintf(path, sizeof path, "%s/data/Dir\xFE", dir);
    CHECK(mkdir(path, 0755) == 0);
#define FIGURE_DOC(id)                                                                             \
    "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"node_library\":[{\"id\":\"" id              \
    "\",\"type\":\"figure\"}]}"
    write_root_file(dir, "data/Good.dsf", FIGURE_DOC("good"));
    write_root_file(dir, "data/caf\xC3\xA9.dsf", FIGURE_DOC("cafe"));
    write_root_file(dir, "data/Bad\xFF.dsf", FIGURE_DOC("bad"));
    write_root_file(dir, "data/Dir\xFE/Inner.dsf", FIGURE_DOC("inner"));
    /* A good name whose reference decodes to the bad one. */
    write_root_file(dir, "data/Ref.dsf",
                    "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"node_library\":[{\"id\":"
                    "\"r\",\"parent\":\"/data/Bad%ff.dsf#bad\"}]}");
#undef FIGURE_DOC
    const char *args[] = {"--content-root", dir, NULL};
    if (api_server_start(&s, args) != 0)
        return;
    for (int pass = 0; pass < 2; pass++) {
        /* Refused files are not in the cache, so the rescan reports them again. */
        json_t *report = scan(&s);
        CHECK_STR(api_json_str(report, "state"), "done");
        CHECK_INT(api_json_num(report, "files_failed"), 3);
        CHECK_INT(api_json_num(report, pass == 0 ? "files_ingested" : "files_unchanged"), 2);
        json_t *failures = json_object_get(report, "failures");
        CHECK_INT(json_array_size(failures), 3);
        bool bad_seen = false, inner_seen = false, ref_seen = false;
        size_t i;
        json_t *failure;
        json_array_foreach(failures, i, failure)
        {
            const char *failed = api_json_str(failure, "path");
            const char *detail = api_json_str(failure, "detail");
            CHECK_STR(api_json_str(failure, "code"), "invalid-utf8");
            CHECK_MSG(detail != NULL && strstr(detail, "UTF-8") != NULL,
                      "failure without a "
                      "reason: %s",
                      detail != NULL ? detail : "(none)");
            CHECK(api_json_str(failure, "host_path") != NULL);
            if (failed == NULL)
                continue;
            /* The names are shown with U+FFFD for the bytes that are not UTF-8. */
            bad_seen = bad_seen || strcmp(failed, "/data/Bad\xEF\xBF\xBD.dsf") == 0;
            inner_seen = inner_seen || strcmp(failed, "/data/Dir\xEF\xBF\xBD/Inner.dsf") == 0;
            ref_seen = ref_seen || strcmp(failed, "/data/Ref.dsf") == 0;
        }
        char *text = json_dumps(failures, 0);
        CHECK_MSG(bad_seen && inner_seen && ref_seen, "failures: %s", text ? text : "");
        free(text);
        json_decref(report);

        struct api_response r;
        api_get(&s, "/v1/files", &r);
        CHECK_INT(r.status, 200);
        CHECK_INT(json_array_size(json_object_get(r.json, "files")), 2);
        api_response_free(&r);
        api_get(&s, "/v1/unresolved", &r);
        CHECK_INT(r.status, 200);
        api_response_free(&r);
        api_get(&s, "/v1/files/data/caf%C3%A9.dsf/nodes", &r);
        CHECK_INT(r.status, 200);
        api_response_free(&r);
        long status = 0;
        json_t *answer = transforms(&s, "{\"figure\": \"/data/Good.dsf#good\"}", &status);
        CHECK_INT(status, 200);
        json_decref(answer);
    }
    api_server_cleanup(&s);
    char command[700];
    snprintf(command, sizeof command, "rm -rf %s", dir);
    CHECK(system(command) == 0);
}

TEST(get_transforms_refuses_a_repeated_single_parameter)
{
    struct api_server s;
    struct api_response r;
    if (api_server_start(&s, NULL) != 0)
        return;
    PUT_LIBRARY(&s, BASE_URL, BASE_PATH, 201);
    const char *paths[] = {
        "/v1/transforms?figure=%2Fdata%2FTest%2520Co%2FFigures%2FBase%2520Figure.dsf%23BaseFigure"
        "&figure=%2Fdata%2Fother.dsf%23x",
        "/v1/transforms?figure=%2Fdata%2FTest%2520Co%2FFigures%2FBase%2520Figure.dsf%23BaseFigure"
        "&clamp=true&clamp=false",
    };
    const char *fields[] = {"figure", "clamp"};
    for (int i = 0; i < 2; i++) {
        api_get(&s, paths[i], &r);
        CHECK_INT(r.status, 400);
        CHECK_STR(api_json_str(r.json, "code"), "invalid-request");
        CHECK_STR(api_json_str(r.json, "field"), fields[i]);
        api_response_free(&r);
    }
    api_server_cleanup(&s);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "library");
}
