/*
 * api_ingest_test: uploads: PUT (created, unchanged, replaced), percent-encoded
 * and case-insensitive paths, POST taking its path from asset_info.id, and
 * gzip, zlib and BOM twins answering alike.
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

TEST(put_created_unchanged_replaced)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    size_t len = 0;
    char *v1 = api_fixture("api_figure.dsf", &len);
    char sha1[65], sha2[65];
    sha256_hex(v1, len, sha1);

    struct api_response r;
    api_put(&s, FIGURE_URL, v1, len, &r);
    CHECK_OK(r, 201);
    CHECK_STR(api_json_str(r.json, "uri"), FIGURE_PATH);
    CHECK_STR(api_json_str(r.json, "path"), FIGURE_PATH);
    CHECK_STR(api_json_str(r.json, "sha256"), sha1);
    CHECK_INT(api_json_num(r.json, "bytes"), len);
    CHECK_STR(api_json_str(r.json, "status"), "created");
    CHECK_INT(api_json_num(r.json, "nodes"), 3);
    CHECK(json_is_array(json_object_get(r.json, "unresolved")));
    CHECK_INT(json_array_size(json_object_get(r.json, "unresolved")), 0);
    CHECK(r.has_request_id);
    api_response_free(&r);

    api_put(&s, FIGURE_URL, v1, len, &r);
    CHECK_OK(r, 200);
    CHECK_STR(api_json_str(r.json, "status"), "unchanged");
    CHECK_STR(api_json_str(r.json, "sha256"), sha1);
    CHECK_INT(api_json_num(r.json, "nodes"), 3);
    api_response_free(&r);

    /* Version 2: B goes, C arrives, A moves up. */
    json_t *doc = api_fixture_json("api_figure.dsf");
    json_t *library = json_object_get(doc, "node_library");
    json_t *c = json_deep_copy(json_array_get(library, 2));
    json_object_set_new(c, "id", json_string("C"));
    json_object_set_new(c, "name", json_string("C"));
    json_array_remove(library, 2);
    json_array_append_new(library, c);
    json_t *a_center_y =
        json_array_get(json_object_get(json_array_get(library, 1), "center_point"), 1);
    json_object_set_new(a_center_y, "value", json_integer(110));
    char *v2 = api_dump(doc);
    json_decref(doc);
    sha256_hex(v2, strlen(v2), sha2);
    api_put(&s, FIGURE_URL, v2, strlen(v2), &r);
    CHECK_OK(r, 200);
    CHECK_STR(api_json_str(r.json, "status"), "replaced");
    CHECK_STR(api_json_str(r.json, "sha256"), sha2);
    CHECK_INT(api_json_num(r.json, "bytes"), strlen(v2));
    CHECK_INT(api_json_num(r.json, "nodes"), 3);
    api_response_free(&r);

    json_t *nodes = GET_JSON(&s, FIGURE_URL "/nodes");
    json_t *list = json_object_get(nodes, "nodes");
    CHECK_INT(json_array_size(list), 3);
    CHECK_STR(api_json_str(json_array_get(list, 0), "id"), "F");
    CHECK_STR(api_json_str(json_array_get(list, 1), "id"), "A");
    CHECK_STR(api_json_str(json_array_get(list, 2), "id"), "C");
    CHECK_STR(api_json_str(json_array_get(list, 2), "uri"), FIGURE_PATH "#C");
    CHECK_STR(api_json_str(json_array_get(list, 0), "type"), "figure");
    CHECK_STR(api_json_str(json_array_get(list, 0), "label"), "Figure F");
    CHECK_STR(api_json_str(json_array_get(list, 1), "parent"), "#F");
    CHECK(json_is_null(json_object_get(nodes, "next")));
    json_decref(nodes);

    json_t *meta = GET_JSON(&s, FIGURE_URL);
    CHECK_STR(api_json_str(meta, "sha256"), sha2);
    CHECK_INT(api_json_num(meta, "nodes"), 3);
    CHECK_STR(api_json_str(meta, "encoding"), "plain");
    json_decref(meta);

    char *q = api_escape(FIGURE_PATH "#B");
    char url[512];
    snprintf(url, sizeof url, "/v1/nodes?uri=%s", q);
    free(q);
    api_get(&s, url, &r);
    CHECK_PROBLEM(r, 404, "node-not-found");
    api_response_free(&r);

    json_t *answer = TRANSFORM(&s, "{\"figure\": \"" FIGURE_URI "\"}");
    CHECK_INT(json_array_size(json_object_get(answer, "nodes")), 3);
    CHECK(checks_answer_node(answer, "B") == NULL);
    CHECK(checks_answer_node(answer, "C") != NULL);
    CHECK_POS(checks_answer_node(answer, "A"), 0, 110, 0);
    json_decref(answer);

    json_t *files = GET_JSON(&s, "/v1/files");
    CHECK_INT(json_array_size(json_object_get(files, "files")), 1);
    json_decref(files);

    /* And back to version 1. */
    api_put(&s, FIGURE_URL, v1, len, &r);
    CHECK_OK(r, 200);
    CHECK_STR(api_json_str(r.json, "status"), "replaced");
    api_response_free(&r);
    nodes = GET_JSON(&s, FIGURE_URL "/nodes");
    CHECK_STR(api_json_str(json_array_get(json_object_get(nodes, "nodes"), 2), "id"), "B");
    json_decref(nodes);

    free(v1);
    free(v2);
    api_server_cleanup(&s);
}

TEST(put_percent_encoded_and_case_insensitive_paths)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    size_t len = 0;
    char *data = api_fixture("api_figure.dsf", &len);
    struct api_response r;

    api_put(&s, "/v1/files/data/Daz%203D/Genesis%209/Base/Test.dsf", data, len, &r);
    CHECK_OK(r, 201);
    CHECK_STR(api_json_str(r.json, "uri"), "/data/Daz%203D/Genesis%209/Base/Test.dsf");
    CHECK_STR(api_json_str(r.json, "path"), "/data/Daz 3D/Genesis 9/Base/Test.dsf");
    api_response_free(&r);

    /* Other case, same file. */
    api_get(&s, "/v1/files/data/daz%203d/GENESIS%209/base/TEST.DSF", &r);
    CHECK_OK(r, 200);
    CHECK_STR(api_json_str(r.json, "path"), "/data/Daz 3D/Genesis 9/Base/Test.dsf");
    CHECK_STR(api_json_str(r.json, "uri"), "/data/Daz%203D/Genesis%209/Base/Test.dsf");
    api_response_free(&r);

    json_t *nodes = GET_JSON(&s, "/v1/files/DATA/daz%203D/genesis%209/Base/test.dsf/nodes");
    CHECK_STR(api_json_str(json_array_get(json_object_get(nodes, "nodes"), 1), "uri"),
              "/data/Daz%203D/Genesis%209/Base/Test.dsf#A");
    json_decref(nodes);

    /* The same bytes under another case are the same file, unchanged. */
    api_put(&s, "/v1/files/data/daz%203d/genesis%209/base/test.dsf", data, len, &r);
    CHECK_OK(r, 200);
    CHECK_STR(api_json_str(r.json, "status"), "unchanged");
    CHECK_STR(api_json_str(r.json, "path"), "/data/Daz 3D/Genesis 9/Base/Test.dsf");
    api_response_free(&r);

    json_t *answer = TRANSFORM(&s, "{\"figure\": \"/data/daz%203d/genesis%209/base/test.dsf#F\","
                                   " \"channels\": {\"A?rotation/z\": 90}}");
    CHECK_STR(api_json_str(checks_answer_node(answer, "F"), "uri"),
              "/data/Daz%203D/Genesis%209/Base/Test.dsf#F");
    CHECK_STR(api_json_str(checks_answer_node(answer, "B"), "parent"),
              "/data/Daz%203D/Genesis%209/Base/Test.dsf#A");
    CHECK_POS(checks_answer_node(answer, "B"), -100, 100, 0);
    json_decref(answer);

    char *q = api_escape("/data/Daz%203D/Genesis%209/Base/Test.dsf#A");
    char url[1024];
    snprintf(url, sizeof url, "/v1/nodes?uri=%s", q);
    free(q);
    json_t *node = GET_JSON(&s, url);
    CHECK_STR(api_json_str(node, "uri"), "/data/Daz%203D/Genesis%209/Base/Test.dsf#A");
    CHECK_STR(api_json_str(node, "file"), "/data/Daz 3D/Genesis 9/Base/Test.dsf");
    CHECK_STR(api_json_str(node, "parent"), "/data/Daz%203D/Genesis%209/Base/Test.dsf#F");
    json_decref(node);

    /* A '#' in a file name travels as %23 and stays in the name. */
    api_put(&s, "/v1/files/data/x/a%23b.dsf", data, len, &r);
    CHECK_OK(r, 201);
    CHECK_STR(api_json_str(r.json, "path"), "/data/x/a#b.dsf");
    CHECK_STR(api_json_str(r.json, "uri"), "/data/x/a%23b.dsf");
    api_response_free(&r);
    api_get(&s, "/v1/files/data/X/A%23B.DSF", &r);
    CHECK_OK(r, 200);
    CHECK_STR(api_json_str(r.json, "path"), "/data/x/a#b.dsf");
    api_response_free(&r);
    nodes = GET_JSON(&s, "/v1/files/data/x/a%23b.dsf/nodes");
    CHECK_STR(api_json_str(json_array_get(json_object_get(nodes, "nodes"), 2), "uri"),
              "/data/x/a%23b.dsf#B");
    json_decref(nodes);
    q = api_escape("/data/x/a%23b.dsf#B");
    snprintf(url, sizeof url, "/v1/nodes?uri=%s", q);
    free(q);
    node = GET_JSON(&s, url);
    CHECK_STR(api_json_str(node, "id"), "B");
    CHECK_STR(api_json_str(node, "file"), "/data/x/a#b.dsf");
    json_decref(node);
    answer = TRANSFORM(&s, "{\"figure\": \"/data/x/a%23b.dsf#F\"}");
    CHECK_STR(api_json_str(checks_answer_node(answer, "F"), "uri"), "/data/x/a%23b.dsf#F");
    CHECK_INT(json_array_size(json_object_get(answer, "nodes")), 3);
    json_decref(answer);

    json_t *files = GET_JSON(&s, "/v1/files");
    CHECK_INT(json_array_size(json_object_get(files, "files")), 2);
    json_decref(files);
    free(data);
    api_server_cleanup(&s);
}

TEST(post_takes_path_from_asset_id)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    json_t *doc = api_fixture_json("api_figure.dsf");
    json_object_set_new(json_object_get(doc, "asset_info"), "id",
                        json_string("/data/Daz%203D/Posted/Posted%20Figure%23x.dsf"));
    char *text = api_dump(doc);
    struct api_response r;
    api_post_text(&s, "/v1/files", text, &r);
    CHECK_OK(r, 201);
    CHECK_STR(api_json_str(r.json, "path"), "/data/Daz 3D/Posted/Posted Figure#x.dsf");
    CHECK_STR(api_json_str(r.json, "uri"), "/data/Daz%203D/Posted/Posted%20Figure%23x.dsf");
    CHECK_STR(api_json_str(r.json, "status"), "created");
    CHECK_INT(api_json_num(r.json, "nodes"), 3);
    api_response_free(&r);

    json_t *meta = GET_JSON(&s, "/v1/files/data/daz%203d/posted/posted%20figure%23X.dsf");
    CHECK_STR(api_json_str(meta, "asset_id"), "/data/Daz%203D/Posted/Posted%20Figure%23x.dsf");
    CHECK_STR(api_json_str(meta, "asset_type"), "figure");
    CHECK_STR(api_json_str(meta, "file_version"), "0.6.0.0");
    json_decref(meta);

    api_post_text(&s, "/v1/files", text, &r);
    CHECK_OK(r, 200);
    CHECK_STR(api_json_str(r.json, "status"), "unchanged");
    api_response_free(&r);

    /* Without asset_info.id there is no path: 400, and nothing changes. */
    const char *url = "/v1/files/data/Daz%203D/Posted/Posted%20Figure%23x.dsf";
    char *before = checks_snapshot(&s, url);
    json_object_del(json_object_get(doc, "asset_info"), "id");
    char *no_id = api_dump(doc);
    api_post_text(&s, "/v1/files", no_id, &r);
    CHECK_PROBLEM(r, 400, "missing-asset-id");
    CHECK_FIELD(r, "/asset_info/id");
    api_response_free(&r);
    json_object_set_new(json_object_get(doc, "asset_info"), "id", json_string(""));
    char *empty_id = api_dump(doc);
    api_post_text(&s, "/v1/files", empty_id, &r);
    CHECK_PROBLEM(r, 400, "missing-asset-id");
    api_response_free(&r);
    CHECK_SNAPSHOT(&s, url, before, "POST without asset_info.id");

    free(before);
    free(no_id);
    free(empty_id);
    free(text);
    json_decref(doc);
    api_server_cleanup(&s);
}

TEST(gzip_zlib_and_bom_twins_answer_alike)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    size_t len = 0, gz_len = 0, zl_len = 0, gzbom_len = 0;
    char *plain = api_fixture("api_figure.dsf", &len);
    unsigned char *gz = api_deflate(plain, len, 31, &gz_len);
    unsigned char *zl = api_deflate(plain, len, 15, &zl_len);
    char *bom = malloc(len + 3);
    memcpy(bom, "\xEF\xBB\xBF", 3);
    memcpy(bom + 3, plain, len);
    unsigned char *gzbom = api_deflate(bom, len + 3, 31, &gzbom_len);
    CHECK(gz != NULL && zl != NULL && gzbom != NULL);
    CHECK(gz[0] == 0x1f && gz[1] == 0x8b);
    CHECK(zl[0] == 0x78);

    struct {
        const char *name;
        const void *data;
        size_t len;
        const char *encoding;
    } twins[] = {
        {"plain", plain, len, "plain"},      {"gzip", gz, gz_len, "gzip"},
        {"zlib", zl, zl_len, "zlib"},        {"bom", bom, len + 3, "plain"},
        {"gzbom", gzbom, gzbom_len, "gzip"},
    };
    json_t *first = NULL;
    for (size_t i = 0; i < sizeof twins / sizeof twins[0]; i++) {
        char url[256], request[512], what[64];
        snprintf(url, sizeof url, "/v1/files/data/twins/%s.dsf", twins[i].name);
        struct api_response r;
        api_put(&s, url, twins[i].data, twins[i].len, &r);
        CHECK_OK(r, 201);
        CHECK_INT(api_json_num(r.json, "nodes"), 3);
        CHECK_INT(api_json_num(r.json, "bytes"), twins[i].len);
        api_response_free(&r);
        json_t *meta = GET_JSON(&s, url);
        CHECK_STR(api_json_str(meta, "encoding"), twins[i].encoding);
        CHECK_INT(api_json_num(meta, "inflated_bytes"), len);
        CHECK_INT(api_json_num(meta, "bytes"), twins[i].len);
        json_decref(meta);
        snprintf(request, sizeof request,
                 "{\"figure\": \"/data/twins/%s.dsf#F\", \"channels\": {\"A?rotation/z\": 90, "
                 "\"B?rotation/x\": 30, \"A?translation/x\": 1.25}}",
                 twins[i].name);
        json_t *answer = TRANSFORM(&s, request);
        if (answer == NULL)
            continue;
        snprintf(what, sizeof what, "%s vs plain", twins[i].name);
        if (first == NULL)
            first = answer;
        else {
            CHECK_SAME_TRANSFORMS(first, answer, what);
            json_decref(answer);
        }
    }
    json_decref(first);
    free(plain);
    free(gz);
    free(zl);
    free(bom);
    free(gzbom);
    api_server_cleanup(&s);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "api_ingest");
}
