/*
 * api_utf8_test: text that is not UTF-8 (content paths, references, asset
 * ids, query parameters, channel keys) is 400 naming where, and stores nothing.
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

/* The figure answers a transform query (every node) with 200. */
#define CHECK_FIGURE_ANSWERS(s) check_figure_answers_at((s), __FILE__, __LINE__)
static void check_figure_answers_at(const struct api_server *s, const char *file, int line)
{
    json_t *answer = checks_transform_at(s, "{\"figure\": \"" FIGURE_URI "\"}", file, line);
    if (answer != NULL && json_array_size(json_object_get(answer, "nodes")) != 3)
        harness_fail(file, line, "the figure answers with %zu nodes, expected 3",
                     json_array_size(json_object_get(answer, "nodes")));
    json_decref(answer);
}

/* A 400 invalid-utf8 problem (a JSON body, so UTF-8) naming `field`, when
 * not NULL; `what` says which request in a failure. */
static void check_invalid_utf8_at(const struct api_response *r, const char *field, const char *what,
                                  const char *file, int line)
{
    if (r->status != 400)
        harness_fail(file, line, "%s: %s, expected 400 invalid-utf8", what, api_describe(r));
    api_check_problem_at(r, 400, "invalid-utf8", NULL, NULL, file, line);
    const char *got = api_json_str(r->json, "field");
    if (field != NULL && (got == NULL || strcmp(got, field) != 0))
        harness_fail(file, line, "%s: problem field \"%s\", expected \"%s\"", what,
                     got != NULL ? got : "(none)", field);
}
#define CHECK_INVALID_UTF8(r, field, what)                                                         \
    check_invalid_utf8_at(&(r), (field), (what), __FILE__, __LINE__)

TEST(non_utf8_content_path_is_400_and_stores_nothing)
{
    /* The finding: PUT /v1/files/d/%ff.dsf was committed, then answered 500
     * out-of-memory, and every listing, the file's routes and transform
     * queries answered 500 from then on. */
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    size_t len = 0;
    char *data = api_fixture("api_figure.dsf", &len);
    char *before = checks_snapshot(&s, FIGURE_URL);
    struct api_response r;
    api_put(&s, "/v1/files/d/%ff.dsf", data, len, &r);
    CHECK_INVALID_UTF8(r, "path", "PUT /v1/files/d/%ff.dsf");
    api_response_free(&r);
    api_get(&s, "/v1/files", &r);
    CHECK_OK(r, 200);
    CHECK_INT(json_array_size(json_object_get(r.json, "files")), 1);
    api_response_free(&r);
    CHECK_FIGURE_ANSWERS(&s);
    CHECK_SNAPSHOT(&s, FIGURE_URL, before, "PUT /v1/files/d/%ff.dsf");

    /* Every way a path can fail to be UTF-8 once decoded, through each route
     * that takes a path. */
    static const char *const bad[] = {
        "/v1/files/d/%ff.dsf",               /* a byte UTF-8 never uses */
        "/v1/files/d/%c3%28.dsf",            /* a lead byte without its continuation */
        "/v1/files/d/%e2%82.dsf",            /* a sequence cut short */
        "/v1/files/d/..%c0%af..%c0%afx.dsf", /* overlong '/' */
        "/v1/files/d/%ed%a0%80.dsf",         /* a surrogate */
        "/v1/files/d/%f4%90%80%80.dsf",      /* past U+10FFFF */
        "/v1/files/d%ff/x.dsf",              /* in a folder name */
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        api_put(&s, bad[i], data, len, &r);
        CHECK_INVALID_UTF8(r, "path", bad[i]);
        api_response_free(&r);
        api_get(&s, bad[i], &r);
        CHECK_INVALID_UTF8(r, "path", bad[i]);
        api_response_free(&r);
        char nodes[256];
        snprintf(nodes, sizeof nodes, "%s/nodes", bad[i]);
        api_get(&s, nodes, &r);
        CHECK_INVALID_UTF8(r, "path", nodes);
        api_response_free(&r);
        api_delete(&s, bad[i], &r);
        CHECK_INVALID_UTF8(r, "path", bad[i]);
        api_response_free(&r);
    }
    CHECK_SNAPSHOT(&s, FIGURE_URL, before, "paths that are not UTF-8");
    CHECK_FIGURE_ANSWERS(&s);

    /* UTF-8 of every length is a content path like any other. */
    api_put(&s, "/v1/files/d/caf%C3%A9%20%E2%82%AC%20%F0%9F%98%80.dsf", data, len, &r);
    CHECK_OK(r, 201);
    CHECK_STR(api_json_str(r.json, "path"), "/d/caf\xC3\xA9 \xE2\x82\xAC \xF0\x9F\x98\x80.dsf");
    CHECK_STR(api_json_str(r.json, "uri"), "/d/caf%C3%A9%20%E2%82%AC%20%F0%9F%98%80.dsf");
    api_response_free(&r);
    api_get(&s, "/v1/files", &r);
    CHECK_OK(r, 200);
    CHECK_INT(json_array_size(json_object_get(r.json, "files")), 2);
    api_response_free(&r);
    api_get(&s, "/v1/files/d/caf%C3%A9%20%E2%82%AC%20%F0%9F%98%80.dsf/nodes", &r);
    CHECK_OK(r, 200);
    CHECK_INT(json_array_size(json_object_get(r.json, "nodes")), 3);
    api_response_free(&r);
    free(before);
    free(data);
    api_server_cleanup(&s);
}

#define BAD_DOC_URL "/v1/files/data/dsond/Test/Bad.dsf"
#define DOC_HEAD                                                                                   \
    "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"/data/dsond/Test/Bad.dsf\"},"

TEST(non_utf8_references_and_asset_ids_are_400_naming_the_pointer)
{
    /* Ids are kept as written, but every reference is percent-decoded: a %ff
     * in one decodes to a byte that is not UTF-8. Before the fix, a path in
     * a reference was committed and listed as unresolved, which no answer
     * could then hold (500 out-of-memory for the file, /v1/unresolved and
     * the upload itself); a same-file id was a 422 unknown-parent. */
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    char *before = checks_snapshot(&s, FIGURE_URL);
    static const struct {
        const char *doc, *field;
    } cases[] = {
        {DOC_HEAD
         "\"node_library\":[{\"id\":\"a\"},{\"id\":\"b\",\"parent\":\"/data/x%ff.dsf#a\"}]}",
         "/node_library/1/parent"},
        {DOC_HEAD "\"node_library\":[{\"id\":\"a\"},{\"id\":\"b\",\"parent\":\"#bone%ff\"}]}",
         "/node_library/1/parent"},
        {DOC_HEAD "\"node_library\":[{\"id\":\"a\"},{\"id\":\"b\",\"parent\":\"#a%c0%af\"}]}",
         "/node_library/1/parent"},
        {DOC_HEAD "\"node_library\":[{\"id\":\"a\",\"source\":\"/data/y%ff.dsf#a\"}]}",
         "/node_library/0/source"},
        {DOC_HEAD "\"node_library\":[{\"id\":\"a\",\"source\":\"#a%ed%a0%80\"}]}",
         "/node_library/0/source"},
        {DOC_HEAD "\"modifier_library\":[{\"id\":\"m\",\"parent\":\"/data/x%ff.dsf#geo\"}]}",
         "/modifier_library/0/parent"},
        {DOC_HEAD "\"modifier_library\":[{\"id\":\"m\",\"channel\":{\"id\":\"v\",\"type\":"
                  "\"alias\",\"target_channel\":\"F:/data/dsond/Test/F.dsf#F%ff?rotation/x\"}}]}",
         "/modifier_library/0/channel/target_channel"},
        {DOC_HEAD "\"modifier_library\":[{\"id\":\"m\",\"channel\":{\"id\":\"value\"},"
                  "\"formulas\":[{\"output\":\"A:/data/dsond/Test/F%ff.dsf#A?rotation/x\","
                  "\"operations\":[{\"op\":\"push\",\"url\":\"#m?value\"}]}]}]}",
         "/modifier_library/0/formulas/0/output"},
        {DOC_HEAD "\"modifier_library\":[{\"id\":\"m\",\"channel\":{\"id\":\"value\"},"
                  "\"formulas\":[{\"output\":\"A:/data/dsond/Test/F.dsf#A?rotation/x\","
                  "\"operations\":[{\"op\":\"push\",\"url\":\"#m%ff?value\"}]}]}]}",
         "/modifier_library/0/formulas/0/operations/0"},
        {DOC_HEAD "\"scene\":{\"nodes\":[{\"id\":\"i\",\"url\":\"/data/x%ff.dsf#F\"}]}}",
         "/scene/nodes/0/url"},
        {DOC_HEAD "\"scene\":{\"nodes\":[{\"id\":\"i\",\"url\":\"" FIGURE_URI "\"},"
                  "{\"id\":\"j\",\"url\":\"" FIGURE_PATH "#A\",\"parent\":\"#i%ff\"}]}}",
         "/scene/nodes/1/parent"},
        {DOC_HEAD "\"scene\":{\"nodes\":[{\"id\":\"i\",\"url\":\"" FIGURE_URI "\"},"
                  "{\"id\":\"j\",\"url\":\"" FIGURE_PATH "#A\",\"parent_in_place\":\"#i%ff\"}]}}",
         "/scene/nodes/1/parent_in_place"},
    };
    struct api_response r;
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        api_put(&s, BAD_DOC_URL, cases[i].doc, strlen(cases[i].doc), &r);
        CHECK_INVALID_UTF8(r, cases[i].field, cases[i].doc);
        api_response_free(&r);
        /* POST takes the path from asset_info.id, then fails the same way. */
        api_post_text(&s, "/v1/files", cases[i].doc, &r);
        CHECK_INVALID_UTF8(r, cases[i].field, cases[i].doc);
        api_response_free(&r);
    }
    /* asset_info.id is percent-decoded into the content path. */
    static const char *const ids[] = {"/data/x%ff.dsf", "/data/x%e2%82.dsf", "/data%ff/x.dsf"};
    for (size_t i = 0; i < sizeof ids / sizeof ids[0]; i++) {
        char doc[512];
        snprintf(doc, sizeof doc,
                 "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"%s\"},"
                 "\"node_library\":[{\"id\":\"a\"}]}",
                 ids[i]);
        api_post_text(&s, "/v1/files", doc, &r);
        CHECK_INVALID_UTF8(r, "/asset_info/id", doc);
        api_response_free(&r);
    }
    CHECK_SNAPSHOT(&s, FIGURE_URL, before, "documents with references that are not UTF-8");
    api_get(&s, BAD_DOC_URL, &r);
    CHECK_PROBLEM(r, 404, "file-not-found");
    api_response_free(&r);
    CHECK_FIGURE_ANSWERS(&s);

    /* A node id is not decoded: "a%ffb" is those five characters, and a
     * reference to it encodes its '%' as %25. */
    const char *doc = DOC_HEAD "\"node_library\":[{\"id\":\"a%ffb\",\"type\":\"figure\"},"
                               "{\"id\":\"c\",\"type\":\"bone\",\"parent\":\"#a%25ffb\"}]}";
    api_put(&s, BAD_DOC_URL, doc, strlen(doc), &r);
    CHECK_OK(r, 201);
    api_response_free(&r);
    json_t *nodes = GET_JSON(&s, BAD_DOC_URL "/nodes");
    json_t *first = json_array_get(json_object_get(nodes, "nodes"), 0);
    CHECK_STR(api_json_str(first, "id"), "a%ffb");
    CHECK_STR(api_json_str(first, "uri"), "/data/dsond/Test/Bad.dsf#a%25ffb");
    json_decref(nodes);
    json_t *answer = TRANSFORM(&s, "{\"figure\": \"/data/dsond/Test/Bad.dsf#a%25ffb\"}");
    CHECK_INT(json_array_size(json_object_get(answer, "nodes")), 2);
    json_decref(answer);
    api_get(&s, "/v1/files", &r);
    CHECK_OK(r, 200);
    api_response_free(&r);
    free(before);
    api_server_cleanup(&s);
}

TEST(non_utf8_query_parameters_and_channel_keys_are_400)
{
    /* Nothing is stored here, but each of these was echoed into an answer
     * that jansson could not build: an empty 404 body, or a 500. */
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    struct api_response r;
    static const char *const urls[] = {
        "/v1/nodes?uri=%2Fdata%2Fx%ff.dsf%23A",
        "/v1/nodes?uri=%2Fdata%2Fdsond%2FTest%2FF.dsf%23A%ff",
        "/v1/modifiers?uri=%2Fdata%2Fx%ff.dsf%23m",
        "/v1/transforms?figure=%2Fdata%2Fx%ff.dsf%23F",
        "/v1/transforms?node=%2Fdata%2Fdsond%2FTest%2FF.dsf%23B%ff",
        "/v1/transforms?figure=%2Fdata%2Fdsond%2FTest%2FF.dsf%23F&A%ff%3Frotation%2Fx=10",
        "/v1/transforms?figure=%2Fdata%2Fdsond%2FTest%2FF.dsf%23F&A%253F%ff%3Frotation%2Fx=10",
        "/v1/transforms?figure=%2Fdata%2Fdsond%2FTest%2FF.dsf%23F&%23A%ff%3Frotation%2Fx=10",
    };
    for (size_t i = 0; i < sizeof urls / sizeof urls[0]; i++) {
        api_get(&s, urls[i], &r);
        CHECK_INVALID_UTF8(r, NULL, urls[i]);
        api_response_free(&r);
    }
    /* A channel key with %ff inside a JSON request decodes to the same. */
    api_post_text(&s, "/v1/transforms",
                  "{\"figure\": \"" FIGURE_URI "\", \"channels\": {\"#A%ff?rotation/x\": 10}}", &r);
    CHECK_INVALID_UTF8(r, "#A%ff?rotation/x", "a channel key with %ff");
    api_response_free(&r);
    CHECK_FIGURE_ANSWERS(&s);
    api_server_cleanup(&s);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "api_utf8");
}
