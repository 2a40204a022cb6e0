/*
 * api_errors_test: what is refused and changes nothing: bad bodies, fields of
 * the wrong type (422 with the pointer), size limits (413), unknown routes and
 * wrong methods, unknown files and nodes (404), an unresolved parent (409
 * until its file arrives).
 *
 * One of the topics of the HTTP API's black-box tests (api_checks.h has what
 * they share): every test starts its own server on its own temporary
 * database (the harness runs each test in a forked child), talks to it with
 * libcurl and stops it with SIGTERM, which must end it with status 0 and a
 * clean stderr. Fixtures are tests/fixtures/api_* (or $DSOND_FIXTURES).
 */
#include <jansson.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/wait.h>
#include <unistd.h>

#include "../unit/harness.h"
#include "api_checks.h"
#include "api_client.h"
#include "sha256.h"

/* The figure fixture with node_library[index][key] set to `value` (stolen). */
static char *figure_with(size_t index, const char *key, json_t *value)
{
    json_t *doc = api_fixture_json("api_figure.dsf");
    if (doc == NULL) {
        json_decref(value);
        return NULL;
    }
    json_t *node = json_array_get(json_object_get(doc, "node_library"), index);
    if (value == NULL)
        json_object_del(node, key);
    else
        json_object_set_new(node, key, value);
    char *text = api_dump(doc);
    json_decref(doc);
    return text;
}

struct bad_body {
    const char *what;
    const void *data;
    size_t len;
    long status;
    const char *code;
    const char *field; /* or NULL */
};

static void send_bad_bodies(const struct api_server *s, const struct bad_body *cases, size_t count,
                            const char *before)
{
    for (size_t i = 0; i < count; i++) {
        struct api_response r;
        api_put(s, FIGURE_URL, cases[i].data, cases[i].len, &r);
        CHECK_MSG(r.status == cases[i].status, "%s: expected %ld, got %s", cases[i].what,
                  cases[i].status, api_describe(&r));
        CHECK_PROBLEM(r, cases[i].status, cases[i].code);
        if (cases[i].field != NULL)
            CHECK_FIELD(r, cases[i].field);
        api_response_free(&r);
        CHECK_SNAPSHOT(s, FIGURE_URL, before, cases[i].what);
    }
}

TEST(bad_bodies_are_problems_and_change_nothing)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    char *before = checks_snapshot(&s, FIGURE_URL);

    size_t len = 0, gz_len = 0, zl_len = 0;
    char *plain = api_fixture("api_figure.dsf", &len);
    unsigned char *gz = api_deflate(plain, len, 31, &gz_len);
    unsigned char *zl = api_deflate(plain, len, 15, &zl_len);
    unsigned char *corrupt = malloc(gz_len);
    memcpy(corrupt, gz, gz_len);
    for (size_t i = 12; i < gz_len - 8 && i < 40; i++)
        corrupt[i] ^= 0x5a;

    json_t *missing_id = api_fixture_json("api_figure.dsf");
    json_object_del(json_array_get(json_object_get(missing_id, "node_library"), 1), "id");
    char *missing_id_text = api_dump(missing_id);
    json_decref(missing_id);
    char *empty_id = figure_with(1, "id", json_string(""));
    char *duplicate = figure_with(2, "id", json_string("A"));
    json_t *cycle = api_fixture_json("api_figure.dsf");
    json_object_set_new(json_array_get(json_object_get(cycle, "node_library"), 1), "parent",
                        json_string("#B"));
    char *cycle_text = api_dump(cycle);
    json_decref(cycle);
    char *self_parent = figure_with(2, "parent", json_string("#B"));
    char *bad_order = figure_with(1, "rotation_order", json_string("QQQ"));
    char *lower_order = figure_with(1, "rotation_order", json_string("yzx"));
    char *unknown_parent = figure_with(2, "parent", json_string("#Nope"));
    const char *not_json = "{\"file_version\": \"0.6.0.0\", \"asset_info\": oops}";
    const char *no_library =
        "{\"file_version\": \"0.6.0.0\", \"asset_info\": {\"id\": \"/x.dsf\"}}";
    const char *version_only = "{\"file_version\": \"0.6.0.0\", \"node_library\": []}";

    const struct bad_body cases[] = {
        {"not JSON", not_json, strlen(not_json), 400, "invalid-json", NULL},
        {"truncated gzip", gz, gz_len / 2, 400, "truncated-body", NULL},
        {"truncated zlib", zl, zl_len / 2, 400, "truncated-body", NULL},
        {"gzip without its trailer", gz, gz_len - 4, 400, "truncated-body", NULL},
        {"corrupt gzip", corrupt, gz_len, 400, "corrupt-body", NULL},
        {"empty body", "", 0, 400, "empty-body", NULL},
        {"not DSON: plain object", "{\"hello\": \"world\"}", 18, 422, "not-dson", NULL},
        {"not DSON: array", "[1, 2, 3]", 9, 422, "not-dson", NULL},
        {"not DSON: no library", no_library, strlen(no_library), 422, "not-dson", NULL},
        {"not DSON: file_version only", version_only, strlen(version_only), 422, "not-dson", NULL},
        {"not DSON: a JSON string", "\"text\"", 6, 422, "not-dson", NULL},
        {"node without id", missing_id_text, strlen(missing_id_text), 422, "node-missing-id",
         "/node_library/1"},
        {"node with empty id", empty_id, strlen(empty_id), 422, "node-missing-id",
         "/node_library/1"},
        {"duplicate node id", duplicate, strlen(duplicate), 422, "duplicate-node-id",
         "/node_library/2/id"},
        {"parent cycle", cycle_text, strlen(cycle_text), 422, "parent-cycle", NULL},
        {"own parent", self_parent, strlen(self_parent), 422, "parent-cycle", NULL},
        {"unknown rotation order", bad_order, strlen(bad_order), 422, "unknown-rotation-order",
         "/node_library/1/rotation_order"},
        {"lower-case rotation order", lower_order, strlen(lower_order), 422,
         "unknown-rotation-order", "/node_library/1/rotation_order"},
        {"unknown same-file parent", unknown_parent, strlen(unknown_parent), 422, "unknown-parent",
         "/node_library/2/parent"},
    };
    send_bad_bodies(&s, cases, sizeof cases / sizeof cases[0], before);

    /* invalid-json carries the byte offset (and line/column). */
    struct api_response r;
    api_put(&s, FIGURE_URL, not_json, strlen(not_json), &r);
    json_t *offset = json_object_get(r.json, "offset");
    CHECK_MSG(json_is_integer(offset) && json_integer_value(offset) >= 40 &&
                  json_integer_value(offset) <= (json_int_t)strlen(not_json),
              "invalid-json offset: %s", r.body);
    CHECK(json_is_integer(json_object_get(r.json, "line")));
    CHECK(json_is_integer(json_object_get(r.json, "column")));
    api_response_free(&r);

    /* The same documents POSTed (their asset_info.id is the same file). */
    api_post_text(&s, "/v1/files", duplicate, &r);
    CHECK_PROBLEM(r, 422, "duplicate-node-id");
    api_response_free(&r);
    api_post_text(&s, "/v1/files", cycle_text, &r);
    CHECK_PROBLEM(r, 422, "parent-cycle");
    api_response_free(&r);
    api_post(&s, "/v1/files", gz, gz_len / 2, &r);
    CHECK_PROBLEM(r, 400, "truncated-body");
    api_response_free(&r);
    CHECK_SNAPSHOT(&s, FIGURE_URL, before, "POSTed bad documents");

    free(before);
    free(plain);
    free(gz);
    free(zl);
    free(corrupt);
    free(missing_id_text);
    free(empty_id);
    free(duplicate);
    free(cycle_text);
    free(self_parent);
    free(bad_order);
    free(lower_order);
    free(unknown_parent);
    api_server_cleanup(&s);
}

TEST(wrong_field_types_are_422_with_the_pointer)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    char *before = checks_snapshot(&s, FIGURE_URL);

    char *texts[9];
    texts[0] = figure_with(1, "rotation_order", json_integer(5));
    texts[1] = figure_with(1, "inherits_scale", json_string("yes"));
    texts[2] = figure_with(1, "center_point", json_object());
    texts[3] = figure_with(1, "center_point", json_pack("[{s:s, s:s}]", "id", "x", "value", "x"));
    texts[4] = figure_with(1, "name", json_integer(3));
    texts[5] = figure_with(1, "label", json_array());
    texts[6] = figure_with(1, "parent", json_integer(7));
    texts[7] = figure_with(1, "general_scale", json_string("big"));
    texts[8] = figure_with(1, "rotation",
                           json_pack("[{s:s, s:i, s:s}]", "id", "x", "value", 1, "clamped", "no"));
    const struct bad_body cases[] = {
        {"rotation_order 5", texts[0], strlen(texts[0]), 422, "invalid-field-type",
         "/node_library/1/rotation_order"},
        {"inherits_scale \"yes\"", texts[1], strlen(texts[1]), 422, "invalid-field-type",
         "/node_library/1/inherits_scale"},
        {"center_point {}", texts[2], strlen(texts[2]), 422, "invalid-field-type",
         "/node_library/1/center_point"},
        {"channel value \"x\"", texts[3], strlen(texts[3]), 422, "invalid-field-type",
         "/node_library/1/center_point/0/value"},
        {"name 3", texts[4], strlen(texts[4]), 422, "invalid-field-type", "/node_library/1/name"},
        {"label []", texts[5], strlen(texts[5]), 422, "invalid-field-type",
         "/node_library/1/label"},
        {"parent 7", texts[6], strlen(texts[6]), 422, "invalid-field-type",
         "/node_library/1/parent"},
        {"general_scale \"big\"", texts[7], strlen(texts[7]), 422, "invalid-field-type",
         "/node_library/1/general_scale"},
        {"clamped \"no\"", texts[8], strlen(texts[8]), 422, "invalid-field-type",
         "/node_library/1/rotation/0/clamped"},
    };
    send_bad_bodies(&s, cases, sizeof cases / sizeof cases[0], before);
    for (int i = 0; i < 9; i++)
        free(texts[i]);
    free(before);
    api_server_cleanup(&s);
}

/* A document that inflates to `pad` spaces plus a little. */
static char *padded_document(size_t pad, size_t *len)
{
    const char *head = "{\"file_version\": \"0.6.0.0\", \"asset_info\": {\"id\": "
                       "\"/data/dsond/Test/F.dsf\"}, \"node_library\": [{\"id\": \"F\", "
                       "\"type\": \"figure\"}], \"pad\": \"";
    const char *tail = "\"}";
    size_t h = strlen(head), t = strlen(tail);
    char *doc = malloc(h + pad + t + 1);
    memcpy(doc, head, h);
    memset(doc + h, ' ', pad);
    memcpy(doc + h + pad, tail, t + 1);
    *len = h + pad + t;
    return doc;
}

TEST(size_limits_are_413_and_change_nothing)
{
    static const char *const args[] = {"--max-inflated-bytes", "1M", "--max-body-bytes", "256K",
                                       NULL};
    struct api_server s;
    if (!api_start(&s, args))
        return;
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    char *before = checks_snapshot(&s, FIGURE_URL);

    size_t big_len = 0, gz_len = 0, zl_len = 0;
    char *big = padded_document((size_t)2 << 20, &big_len);
    unsigned char *gz = api_deflate(big, big_len, 31, &gz_len);
    unsigned char *zl = api_deflate(big, big_len, 15, &zl_len);
    CHECK(gz_len < 64 * 1024);

    struct api_response r;
    api_put(&s, FIGURE_URL, gz, gz_len, &r);
    CHECK_PROBLEM(r, 413, "inflated-too-large");
    api_response_free(&r);
    CHECK_SNAPSHOT(&s, FIGURE_URL, before, "gzip past max_inflated_bytes");
    api_put(&s, FIGURE_URL, zl, zl_len, &r);
    CHECK_PROBLEM(r, 413, "inflated-too-large");
    api_response_free(&r);
    api_post(&s, "/v1/files", gz, gz_len, &r);
    CHECK_PROBLEM(r, 413, "inflated-too-large");
    api_response_free(&r);
    CHECK_SNAPSHOT(&s, FIGURE_URL, before, "zlib past max_inflated_bytes");

    /* 300 KiB as received is past 256K: with a Content-Length, with
     * Expect: 100-continue, and chunked. */
    size_t plain_len = 0;
    char *plain = padded_document(300 * 1024, &plain_len);
    api_put(&s, FIGURE_URL, plain, plain_len, &r);
    CHECK_PROBLEM(r, 413, "body-too-large");
    api_response_free(&r);
    static const char *const expect[] = {"Expect: 100-continue", NULL};
    api_request(&s, "PUT", FIGURE_URL, plain, plain_len, expect, &r);
    CHECK_PROBLEM(r, 413, "body-too-large");
    api_response_free(&r);
    static const char *const chunked[] = {"Transfer-Encoding: chunked", NULL};
    api_request(&s, "PUT", FIGURE_URL, plain, plain_len, chunked, &r);
    CHECK_PROBLEM(r, 413, "body-too-large");
    api_response_free(&r);
    api_request(&s, "POST", "/v1/files", plain, plain_len, chunked, &r);
    CHECK_PROBLEM(r, 413, "body-too-large");
    api_response_free(&r);
    CHECK_SNAPSHOT(&s, FIGURE_URL, before, "bodies past max_body_bytes");

    /* Under both limits it is accepted: 900 KiB inflated, sent chunked. */
    size_t ok_len = 0, ok_gz_len = 0;
    char *ok = padded_document(900 * 1024, &ok_len);
    unsigned char *ok_gz = api_deflate(ok, ok_len, 31, &ok_gz_len);
    api_request(&s, "PUT", "/v1/files/data/dsond/Test/Padded.dsf", ok_gz, ok_gz_len, chunked, &r);
    CHECK_OK(r, 201);
    CHECK_INT(api_json_num(r.json, "nodes"), 1);
    api_response_free(&r);
    /* A body just under 256K, plain. */
    size_t near_len = 0;
    char *near = padded_document(250 * 1024, &near_len);
    api_put(&s, "/v1/files/data/dsond/Test/Near.dsf", near, near_len, &r);
    CHECK_OK(r, 201);
    api_response_free(&r);

    free(near);
    free(ok);
    free(ok_gz);
    free(plain);
    free(big);
    free(gz);
    free(zl);
    free(before);
    api_server_cleanup(&s);
}

TEST(unknown_routes_and_wrong_methods)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    struct api_response r;
    static const char *const unknown[] = {
        "/nope", "/v1", "/v1/files/", "/v1/filesx", "/v1/transforms/x", "/v2/files", NULL};
    for (int i = 0; unknown[i] != NULL; i++) {
        api_get(&s, unknown[i], &r);
        CHECK_MSG(r.status == 404, "GET %s: %s", unknown[i], api_describe(&r));
        CHECK_PROBLEM(r, 404, "route-not-found");
        CHECK(!r.has_allow);
        api_response_free(&r);
    }
    static const struct {
        const char *method, *path, *allow;
    } wrong[] = {
        {"DELETE", "/v1/files", "GET, HEAD, POST, OPTIONS"},
        {"PUT", "/v1/files", "GET, HEAD, POST, OPTIONS"},
        {"PATCH", "/v1/transforms", "GET, HEAD, POST, OPTIONS"},
        {"DELETE", "/v1/transforms", "GET, HEAD, POST, OPTIONS"},
        {"POST", "/v1/nodes", "GET, HEAD, OPTIONS"},
        {"POST", "/v1/unresolved", "GET, HEAD, OPTIONS"},
        {"PUT", "/healthz", "GET, HEAD, OPTIONS"},
        {"POST", "/v1/files/data/x.dsf", "GET, HEAD, PUT, DELETE, OPTIONS"},
        {"PATCH", "/v1/files/data/x.dsf", "GET, HEAD, PUT, DELETE, OPTIONS"},
    };
    for (size_t i = 0; i < sizeof wrong / sizeof wrong[0]; i++) {
        api_request(&s, wrong[i].method, wrong[i].path, NULL, 0, NULL, &r);
        CHECK_MSG(r.status == 405, "%s %s: %s", wrong[i].method, wrong[i].path, api_describe(&r));
        CHECK_PROBLEM(r, 405, "method-not-allowed");
        CHECK_MSG(r.has_allow && strcmp(r.allow, wrong[i].allow) == 0,
                  "%s %s: Allow \"%s\", expected \"%s\"", wrong[i].method, wrong[i].path, r.allow,
                  wrong[i].allow);
        api_response_free(&r);
    }

    json_t *index = GET_JSON(&s, "/");
    CHECK_STR(api_json_str(index, "service"), "dsond");
    CHECK(json_array_size(json_object_get(index, "routes")) > 5);
    json_decref(index);
    json_t *health = GET_JSON(&s, "/healthz");
    CHECK_STR(api_json_str(health, "status"), "ok");
    json_decref(health);
    json_t *ready = GET_JSON(&s, "/readyz");
    CHECK_STR(api_json_str(ready, "status"), "ready");
    json_decref(ready);
    api_request(&s, "HEAD", "/healthz", NULL, 0, NULL, &r);
    CHECK_STATUS(r, 200);
    api_response_free(&r);
    api_server_cleanup(&s);
}

TEST(unknown_file_and_node_are_404)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    struct api_response r;
    char url[1024];

    char *q = api_escape("/data/none/Nope.dsf#A");
    snprintf(url, sizeof url, "/v1/nodes?uri=%s", q);
    free(q);
    api_get(&s, url, &r);
    CHECK_PROBLEM(r, 404, "file-not-found");
    api_response_free(&r);
    q = api_escape(FIGURE_PATH "#Nope");
    snprintf(url, sizeof url, "/v1/nodes?uri=%s", q);
    free(q);
    api_get(&s, url, &r);
    CHECK_PROBLEM(r, 404, "node-not-found");
    api_response_free(&r);
    api_get(&s, "/v1/nodes", &r);
    CHECK_PROBLEM(r, 400, "invalid-parameter");
    CHECK_FIELD(r, "uri");
    api_response_free(&r);

    static const struct {
        const char *request, *code;
    } posts[] = {
        {"{\"figure\": \"/data/none/Nope.dsf#F\"}", "file-not-found"},
        {"{\"figure\": \"" FIGURE_PATH "#Nope\"}", "node-not-found"},
        {"{\"nodes\": [\"" FIGURE_PATH "#Nope\"]}", "node-not-found"},
        {"{\"nodes\": [\"/data/none/Nope.dsf#B\"]}", "file-not-found"},
        {"{\"figure\": \"" FIGURE_URI "\", \"nodes\": [\"#Nope\"]}", "node-not-found"},
    };
    for (size_t i = 0; i < sizeof posts / sizeof posts[0]; i++) {
        api_post_text(&s, "/v1/transforms", posts[i].request, &r);
        CHECK_MSG(r.status == 404, "%s: %s", posts[i].request, api_describe(&r));
        CHECK_PROBLEM(r, 404, posts[i].code);
        api_response_free(&r);
    }
    const char *get_file[] = {"figure", "/data/none/Nope.dsf#F", NULL};
    char *path = checks_transforms_query(get_file);
    api_get(&s, path, &r);
    CHECK_PROBLEM(r, 404, "file-not-found");
    api_response_free(&r);
    free(path);
    const char *get_node[] = {"node", FIGURE_PATH "#Nope", NULL};
    path = checks_transforms_query(get_node);
    api_get(&s, path, &r);
    CHECK_PROBLEM(r, 404, "node-not-found");
    api_response_free(&r);
    free(path);

    api_get(&s, "/v1/files/data/none/Nope.dsf", &r);
    CHECK_PROBLEM(r, 404, "file-not-found");
    api_response_free(&r);
    api_get(&s, "/v1/files/data/none/Nope.dsf/nodes", &r);
    CHECK_PROBLEM(r, 404, "file-not-found");
    api_response_free(&r);
    api_delete(&s, "/v1/files/data/none/Nope.dsf", &r);
    CHECK_PROBLEM(r, 404, "file-not-found");
    api_response_free(&r);
    api_server_cleanup(&s);
}

static bool unresolved_lists(const json_t *list, const char *from, const char *target)
{
    size_t i;
    json_t *entry;
    json_array_foreach(list, i, entry)
    {
        const char *f = api_json_str(entry, "from"), *t = api_json_str(entry, "target"),
                   *field = api_json_str(entry, "field");
        if (f && t && field && strcmp(f, from) == 0 && strcmp(t, target) == 0 &&
            strcmp(field, "parent") == 0)
            return true;
    }
    return false;
}

TEST(unresolved_parent_is_409_until_the_file_arrives)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    const char *from = "/data/dsond/Test/Child.dsf#root";
    const char *target = "/data/other/Missing.dsf#hip";
    size_t len = 0;
    char *child = api_fixture("api_child.dsf", &len);
    struct api_response r;
    api_put(&s, "/v1/files/data/dsond/Test/Child.dsf", child, len, &r);
    CHECK_OK(r, 201);
    json_t *unresolved = json_object_get(r.json, "unresolved");
    CHECK_INT(json_array_size(unresolved), 1);
    CHECK_MSG(unresolved_lists(unresolved, from, target), "ingest answer: %s", r.body);
    api_response_free(&r);

    json_t *meta = GET_JSON(&s, "/v1/files/data/dsond/Test/Child.dsf");
    CHECK_MSG(unresolved_lists(json_object_get(meta, "unresolved"), from, target),
              "file metadata lacks the unresolved parent");
    CHECK_INT(json_array_size(json_object_get(meta, "unresolved")), 1);
    json_decref(meta);
    json_t *all = GET_JSON(&s, "/v1/unresolved");
    CHECK_MSG(unresolved_lists(json_object_get(all, "unresolved"), from, target),
              "GET /v1/unresolved lacks it");
    CHECK_INT(json_array_size(json_object_get(all, "unresolved")), 1);
    json_decref(all);

    static const char *const queries[] = {
        "{\"figure\": \"/data/dsond/Test/Child.dsf#root\"}",
        "{\"nodes\": [\"/data/dsond/Test/Child.dsf#kid\"]}",
        "{\"figure\": \"/data/dsond/Test/Child.dsf#root\", \"nodes\": [\"#kid\"]}",
    };
    const char *get_pairs[] = {"figure", "/data/dsond/Test/Child.dsf#root", NULL};
    char *get_path = checks_transforms_query(get_pairs);
    for (size_t i = 0; i < 3; i++) {
        api_post_text(&s, "/v1/transforms", queries[i], &r);
        CHECK_PROBLEM(r, 409, "unresolved-parent");
        json_t *missing = json_object_get(r.json, "missing");
        CHECK_MSG(json_array_size(missing) == 1 &&
                      strcmp(json_string_value(json_array_get(missing, 0)), target) == 0,
                  "%s: missing: %s", queries[i], r.body);
        api_response_free(&r);
    }
    api_get(&s, get_path, &r);
    CHECK_PROBLEM(r, 409, "unresolved-parent");
    api_response_free(&r);

    /* The missing file arrives: the same query answers. */
    PUT_FIXTURE(&s, "/v1/files/data/other/Missing.dsf", "api_missing.dsf", 201);
    all = GET_JSON(&s, "/v1/unresolved");
    CHECK_INT(json_array_size(json_object_get(all, "unresolved")), 0);
    json_decref(all);
    meta = GET_JSON(&s, "/v1/files/data/dsond/Test/Child.dsf");
    CHECK_INT(json_array_size(json_object_get(meta, "unresolved")), 0);
    json_decref(meta);
    json_t *answer = TRANSFORM(&s, queries[0]);
    CHECK_INT(json_array_size(json_object_get(answer, "nodes")), 2);
    CHECK_POS(checks_answer_node(answer, "root"), 3, 10, 0);
    CHECK_POS(checks_answer_node(answer, "kid"), 3, 20, 0);
    CHECK_STR(api_json_str(checks_answer_node(answer, "root"), "parent"), target);
    json_decref(answer);
    answer = TRANSFORM(&s, queries[1]);
    CHECK_INT(json_array_size(json_object_get(answer, "nodes")), 1);
    CHECK_POS(checks_answer_node(answer, "kid"), 3, 20, 0);
    json_decref(answer);
    /* A channel key of the other file's node, through the child's query. */
    answer = TRANSFORM(&s, "{\"nodes\": [\"/data/dsond/Test/Child.dsf#kid\"], \"channels\": "
                           "{\"/data/other/Missing.dsf#hip?translation/x\": 7}}");
    CHECK_POS(checks_answer_node(answer, "kid"), 7, 20, 0);
    CHECK_INT(json_array_size(json_object_get(answer, "unmatched")), 0);
    json_decref(answer);
    api_get(&s, get_path, &r);
    CHECK_OK(r, 200);
    api_response_free(&r);

    /* It goes again: 409 again. */
    api_delete(&s, "/v1/files/data/other/Missing.dsf", &r);
    CHECK_OK(r, 200);
    CHECK_STR(api_json_str(r.json, "status"), "deleted");
    CHECK_STR(api_json_str(r.json, "path"), "/data/other/Missing.dsf");
    CHECK_INT(api_json_num(r.json, "nodes"), 2);
    api_response_free(&r);
    api_get(&s, "/v1/files/data/other/Missing.dsf", &r);
    CHECK_PROBLEM(r, 404, "file-not-found");
    api_response_free(&r);
    api_post_text(&s, "/v1/transforms", queries[0], &r);
    CHECK_PROBLEM(r, 409, "unresolved-parent");
    CHECK_STR(json_string_value(json_array_get(json_object_get(r.json, "missing"), 0)), target);
    api_response_free(&r);
    all = GET_JSON(&s, "/v1/unresolved");
    CHECK_MSG(unresolved_lists(json_object_get(all, "unresolved"), from, target),
              "unresolved again after the delete");
    json_decref(all);

    free(get_path);
    free(child);
    api_server_cleanup(&s);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "api_errors");
}
