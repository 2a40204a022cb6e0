/*
 * api_paths_test: paging through files, nodes and unresolved references,
 * configurable limits with codes of their own, content paths normalised, and
 * a NUL in a content path refused.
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

TEST(paging_walks_files_nodes_and_unresolved)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    PUT_FIXTURE(&s, "/v1/files/data/Daz%203D/Paged%20%23One.dsf", "api_figure.dsf", 201);
    PUT_FIXTURE(&s, "/v1/files/data/dsond/Test/Child.dsf", "api_child.dsf", 201);
    /* A second unresolved reference. */
    char *twice = NULL;
    {
        json_t *doc = api_fixture_json("api_child.dsf");
        json_object_set_new(json_array_get(json_object_get(doc, "node_library"), 1), "parent",
                            json_string("/data/other/Gone.dsf#x"));
        twice = api_dump(doc);
        json_decref(doc);
    }
    struct api_response r;
    api_put(&s, "/v1/files/data/dsond/Test/Child2.dsf", twice, strlen(twice), &r);
    CHECK_OK(r, 201);
    CHECK_INT(json_array_size(json_object_get(r.json, "unresolved")), 2);
    api_response_free(&r);
    free(twice);

    /* Files, one per page. */
    char seen[8][256];
    int pages = 0;
    char cursor[512] = "";
    for (;;) {
        char url[1024];
        char *q = api_escape(cursor);
        snprintf(url, sizeof url, "/v1/files?limit=1%s%s", cursor[0] ? "&cursor=" : "",
                 cursor[0] ? q : "");
        free(q);
        json_t *page = GET_JSON(&s, url);
        if (page == NULL || pages == 8)
            break;
        json_t *files = json_object_get(page, "files");
        CHECK_INT(json_array_size(files), 1);
        snprintf(seen[pages++], sizeof seen[0], "%s",
                 api_json_str(json_array_get(files, 0), "path")
                     ? api_json_str(json_array_get(files, 0), "path")
                     : "");
        json_t *next = json_object_get(page, "next");
        if (!json_is_string(next)) {
            CHECK(json_is_null(next));
            json_decref(page);
            break;
        }
        snprintf(cursor, sizeof cursor, "%s", json_string_value(next));
        json_decref(page);
    }
    CHECK_INT(pages, 4);
    for (int i = 1; i < pages; i++)
        CHECK_MSG(strcasecmp(seen[i - 1], seen[i]) < 0, "files out of order: %s, %s", seen[i - 1],
                  seen[i]);
    json_t *all = GET_JSON(&s, "/v1/files?limit=1000");
    CHECK_INT(json_array_size(json_object_get(all, "files")), 4);
    CHECK(json_is_null(json_object_get(all, "next")));
    json_decref(all);

    /* Nodes, two per page: F A | B. */
    json_t *page = GET_JSON(&s, FIGURE_URL "/nodes?limit=2");
    CHECK_INT(json_array_size(json_object_get(page, "nodes")), 2);
    const char *next = api_json_str(page, "next");
    CHECK(next != NULL);
    char url[512];
    snprintf(url, sizeof url, FIGURE_URL "/nodes?limit=2&cursor=%s", next ? next : "");
    json_decref(page);
    page = GET_JSON(&s, url);
    CHECK_INT(json_array_size(json_object_get(page, "nodes")), 1);
    CHECK_STR(api_json_str(json_array_get(json_object_get(page, "nodes"), 0), "id"), "B");
    CHECK(json_is_null(json_object_get(page, "next")));
    json_decref(page);

    /* Unresolved, one per page: three in all. */
    int refs = 0;
    cursor[0] = '\0';
    for (int guard = 0; guard < 6; guard++) {
        snprintf(url, sizeof url, "/v1/unresolved?limit=1%s%s", cursor[0] ? "&cursor=" : "",
                 cursor);
        page = GET_JSON(&s, url);
        if (page == NULL)
            break;
        refs += (int)json_array_size(json_object_get(page, "unresolved"));
        json_t *n = json_object_get(page, "next");
        if (!json_is_string(n)) {
            json_decref(page);
            break;
        }
        snprintf(cursor, sizeof cursor, "%s", json_string_value(n));
        json_decref(page);
    }
    CHECK_INT(refs, 3);

    static const char *const bad[] = {
        "/v1/files?limit=0",
        "/v1/files?limit=1001",
        "/v1/files?limit=abc",
        FIGURE_URL "/nodes?cursor=-1",
        FIGURE_URL "/nodes?limit=-5",
        "/v1/unresolved?cursor=abc",
        NULL,
    };
    for (int i = 0; bad[i] != NULL; i++) {
        api_get(&s, bad[i], &r);
        CHECK_MSG(r.status == 400, "GET %s: %s", bad[i], api_describe(&r));
        CHECK_PROBLEM(r, 400, "invalid-parameter");
        const char *field = api_json_str(r.json, "field");
        CHECK_MSG(field != NULL && (strcmp(field, "limit") == 0 || strcmp(field, "cursor") == 0),
                  "GET %s: field %s", bad[i], field ? field : "(none)");
        api_response_free(&r);
    }
    api_server_cleanup(&s);
}

TEST(configurable_limits_have_their_own_codes)
{
    static const char *const ingest_args[] = {"--max-nodes-per-file", "2", "--max-json-depth", "8",
                                              NULL};
    struct api_server s;
    if (!api_start(&s, ingest_args))
        return;
    struct api_response r;
    size_t len = 0;
    char *figure = api_fixture("api_figure.dsf", &len);
    api_put(&s, FIGURE_URL, figure, len, &r);
    CHECK_PROBLEM(r, 413, "too-many-nodes");
    api_response_free(&r);
    const char *deep = "{\"file_version\": \"0.6.0.0\", \"asset_info\": {}, \"node_library\": "
                       "[{\"id\": \"a\", \"x\": [[[[[[[[1]]]]]]]]}]}";
    api_put(&s, "/v1/files/data/deep.dsf", deep, strlen(deep), &r);
    CHECK_PROBLEM(r, 400, "json-too-deep");
    CHECK(json_is_integer(json_object_get(r.json, "offset")));
    api_response_free(&r);
    api_post_text(&s, "/v1/transforms",
                  "{\"figure\": \"/x.dsf#a\", \"channels\": "
                  "{\"a?rotation/x\": [[[[[[[[1]]]]]]]]}}",
                  &r);
    CHECK_PROBLEM(r, 400, "json-too-deep");
    api_response_free(&r);
    json_t *files = GET_JSON(&s, "/v1/files");
    CHECK_INT(json_array_size(json_object_get(files, "files")), 0);
    json_decref(files);
    api_server_cleanup(&s);

    static const char *const query_args[] = {"--max-nodes-per-query", "2",
                                             "--max-channels-per-request", "1", NULL};
    if (!api_start(&s, query_args)) {
        free(figure);
        return;
    }
    api_put(&s, FIGURE_URL, figure, len, &r);
    CHECK_OK(r, 201);
    api_response_free(&r);
    api_post_text(&s, "/v1/transforms", "{\"figure\": \"" FIGURE_URI "\"}", &r);
    CHECK_PROBLEM(r, 413, "too-many-nodes");
    api_response_free(&r);
    api_post_text(&s, "/v1/transforms",
                  "{\"figure\": \"" FIGURE_PATH "#B\", \"channels\": "
                  "{\"B?rotation/x\": 1, \"B?rotation/y\": 2}}",
                  &r);
    CHECK_PROBLEM(r, 413, "too-many-channels");
    CHECK_FIELD(r, "channels");
    api_response_free(&r);
    /* Ancestors count as well: B's subtree is B alone, but F and A come with it. */
    api_post_text(&s, "/v1/transforms",
                  "{\"figure\": \"" FIGURE_PATH "#B\", \"channels\": "
                  "{\"B?rotation/x\": 1}}",
                  &r);
    CHECK_PROBLEM(r, 413, "too-many-nodes");
    api_response_free(&r);
    free(figure);
    api_server_cleanup(&s);
}

TEST(content_paths_are_normalised)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    size_t len = 0;
    char *data = api_fixture("api_figure.dsf", &len);
    struct api_response r;
    static const char *const same[] = {"/v1/files/data//dsond/./Test/F.dsf",
                                       "/v1/files/data%5Cdsond%5CTest%5CF.dsf",
                                       "/v1/files//data/dsond/Test/f.DSF", NULL};
    for (int i = 0; same[i] != NULL; i++) {
        api_put(&s, same[i], data, len, &r);
        CHECK_MSG(r.status == 200, "PUT %s: %s", same[i], api_describe(&r));
        CHECK_STR(api_json_str(r.json, "status"), "unchanged");
        CHECK_STR(api_json_str(r.json, "path"), FIGURE_PATH);
        api_response_free(&r);
    }
    char *before = checks_snapshot(&s, FIGURE_URL);
    static const struct {
        const char *url, *code;
    } bad[] = {
        {"/v1/files/data/../x.dsf", "path-escape"},
        {"/v1/files/data/dsond/Test/../../../F.dsf", "path-escape"},
        {"/v1/files/data/x%01y.dsf", "invalid-path"},
        {"/v1/files/C:/dev/x.dsf", "path-escape"},
        {"/v1/files/C%3A/dev/x.dsf", "path-escape"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        api_put(&s, bad[i].url, data, len, &r);
        CHECK_MSG(r.status == 400, "PUT %s: %s", bad[i].url, api_describe(&r));
        CHECK_PROBLEM(r, 400, bad[i].code);
        api_response_free(&r);
    }
    /* asset_info.id that is a host path (as real Windows exports write it). */
    static const char *const host_ids[] = {"C:/dev/x.dsf", "/C%3A/dev/x.dsf", NULL};
    for (int i = 0; host_ids[i] != NULL; i++) {
        json_t *doc = api_fixture_json("api_figure.dsf");
        json_object_set_new(json_object_get(doc, "asset_info"), "id", json_string(host_ids[i]));
        char *drive = api_dump(doc);
        json_decref(doc);
        api_post_text(&s, "/v1/files", drive, &r);
        CHECK_MSG(r.status == 400, "POST asset_info.id %s: %s", host_ids[i], api_describe(&r));
        CHECK_PROBLEM(r, 400, "path-escape");
        CHECK_FIELD(r, "/asset_info/id");
        api_response_free(&r);
        free(drive);
    }
    api_delete(&s, "/v1/files/data/../x.dsf", &r);
    CHECK_PROBLEM(r, 400, "path-escape");
    api_response_free(&r);
    api_get(&s, "/v1/files/data/../x.dsf", &r);
    CHECK_PROBLEM(r, 400, "path-escape");
    api_response_free(&r);
    CHECK_SNAPSHOT(&s, FIGURE_URL, before, "bad content paths");
    free(before);
    free(data);
    api_server_cleanup(&s);
}

TEST(nul_in_content_path_is_rejected)
{
    /* MHD percent-decodes the URL in place, so "%00" ends the C string. */
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    size_t len = 0;
    char *data = api_fixture("api_figure.dsf", &len);
    struct api_response r;
    api_put(&s, "/v1/files/data/x.dsf%00.txt", data, len, &r);
    CHECK_MSG(r.status == 400, "PUT /v1/files/data/x.dsf%%00.txt: expected 400, got %s",
              api_describe(&r));
    CHECK_PROBLEM(r, 400, "invalid-path");
    api_response_free(&r);
    api_get(&s, "/v1/files/data/x.dsf%00.txt", &r);
    CHECK_PROBLEM(r, 400, "invalid-path");
    api_response_free(&r);
    char *q = api_escape("/data/x.dsf%00.txt#A");
    char url[512];
    snprintf(url, sizeof url, "/v1/nodes?uri=%s", q);
    free(q);
    api_get(&s, url, &r);
    CHECK_MSG(r.status == 400, "GET %s: %s", url, api_describe(&r));
    api_response_free(&r);
    api_get(&s, "/v1/files/data/x.dsf", &r);
    CHECK_MSG(r.status == 404, "the %%00 upload landed at /data/x.dsf: %s", api_describe(&r));
    api_response_free(&r);
    free(data);
    api_server_cleanup(&s);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "api_paths");
}
