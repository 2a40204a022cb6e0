/*
 * ops_requests_test: what operators rely on in each request, against a
 * real dsond: request ids and their log lines, the bearer token of
 * writes, and ETags with If-None-Match.
 *
 * Every test starts its own server on its own temporary database.
 */
#include <curl/curl.h>
#include <jansson.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../unit/harness.h"
#include "api_client.h"
#include "sha256.h"

#define FIGURE_PATH "/data/dsond/Test/F.dsf"
#define FIGURE_URL  "/v1/files" FIGURE_PATH

/* ---- tests: request ids and log lines ---- */

TEST(request_ids_and_log_lines)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    struct api_response r;
    char rid[128];
    static const char *const mine[] = {"X-Request-ID: ops-42.a_B", NULL};
    api_request(&s, "GET", "/v1/files/data/none.dsf", NULL, 0, mine, &r);
    CHECK_PROBLEM(r, 404, "file-not-found");
    CHECK(api_response_header(&r, "X-Request-ID", rid, sizeof rid));
    CHECK_STR(rid, "ops-42.a_B");
    size_t problem_len = r.body_len;
    api_response_free(&r);
    static const char *const insane[] = {"X-Request-ID: no spaces please", NULL};
    api_request(&s, "GET", "/healthz", NULL, 0, insane, &r);
    CHECK(api_response_header(&r, "X-Request-ID", rid, sizeof rid));
    CHECK_MSG(strlen(rid) == 32 && strspn(rid, "0123456789abcdef") == 32,
              "insane id replaced by \"%s\"", rid);
    api_response_free(&r);

    /* The request's log line has everything an operator greps for. */
    json_t *lines = api_log_lines(&s, "request", "ops-42.a_B");
    CHECK_INT(json_array_size(lines), 1);
    json_t *line = json_array_get(lines, 0);
    const char *ts = api_json_str(line, "ts");
    CHECK_MSG(ts != NULL && strlen(ts) == 24 && ts[10] == 'T' && ts[23] == 'Z', "ts \"%s\"",
              ts ? ts : "");
    CHECK_STR(api_json_str(line, "level"), "info");
    CHECK_STR(api_json_str(line, "method"), "GET");
    CHECK_STR(api_json_str(line, "route"), "/v1/files/{path}");
    CHECK_STR(api_json_str(line, "path"), "/v1/files/data/none.dsf");
    CHECK_INT(api_json_num(line, "status"), 404);
    CHECK(api_json_num(line, "duration_ms") >= 0);
    CHECK_INT(api_json_num(line, "bytes_in"), 0);
    CHECK_INT(api_json_num(line, "bytes_out"), problem_len);
    json_decref(lines);

    /* An ingest logs what it stored, under the request's id. */
    size_t len = 0;
    char *figure = api_fixture("api_figure.dsf", &len);
    static const char *const ingest_id[] = {"X-Request-ID: ops-ingest", NULL};
    api_request(&s, "PUT", FIGURE_URL, figure, len, ingest_id, &r);
    CHECK_STATUS(r, 201);
    api_response_free(&r);
    lines = api_log_lines(&s, "file ingested", "ops-ingest");
    CHECK_INT(json_array_size(lines), 1);
    CHECK_STR(api_json_str(json_array_get(lines, 0), "path"), FIGURE_PATH);
    CHECK_INT(api_json_num(json_array_get(lines, 0), "nodes"), 3);
    CHECK_STR(api_json_str(json_array_get(lines, 0), "status"), "created");
    json_decref(lines);
    lines = api_log_lines(&s, "request", "ops-ingest");
    CHECK_INT(api_json_num(json_array_get(lines, 0), "bytes_in"), len);
    json_decref(lines);
    static const char *const bad_id[] = {"X-Request-ID: ops-bad", NULL};
    api_request(&s, "PUT", FIGURE_URL, "[1,", 3, bad_id, &r);
    CHECK_PROBLEM(r, 400, "invalid-json");
    api_response_free(&r);
    lines = api_log_lines(&s, "ingest failed", "ops-bad");
    CHECK_INT(json_array_size(lines), 1);
    CHECK_STR(api_json_str(json_array_get(lines, 0), "code"), "invalid-json");
    json_decref(lines);
    free(figure);

    /* Start-up: the configuration once, then listening. */
    lines = api_log_lines(&s, "configuration", NULL);
    CHECK_INT(json_array_size(lines), 1);
    json_t *config = json_object_get(json_array_get(lines, 0), "config");
    CHECK_INT(json_integer_value(json_object_get(config, "drain_seconds")), 10);
    CHECK_INT(json_integer_value(json_object_get(config, "drain_delay")), 0);
    CHECK(json_is_false(json_object_get(config, "writes_need_token")));
    json_decref(lines);
    lines = api_log_lines(&s, "listening", NULL);
    CHECK_INT(json_array_size(lines), 1);
    json_decref(lines);
    CHECK_INT(api_server_stop(&s), 0);
    lines = api_log_lines(&s, "stopped", NULL);
    CHECK_INT(json_array_size(lines), 1);
    json_decref(lines);
    api_check_log_is_json(&s);
    api_server_cleanup(&s);
}

/* ---- tests: the bearer token ---- */

TEST(writes_need_the_token_reads_do_not)
{
    char dir[256], token_file[320];
    if (!api_temp_dir("ops", dir, sizeof dir))
        return;
    snprintf(token_file, sizeof token_file, "%s/token", dir);
    api_write_file(token_file, "s3cret-Token_value\n");
    struct api_server s;
    const char *const args[] = {"--token-file", token_file, NULL};
    if (!api_start(&s, args)) {
        api_remove_dir(dir);
        return;
    }
    struct api_response r;
    char value[256];
    size_t len = 0;
    char *figure = api_fixture("api_figure.dsf", &len);
    static const char *const none[] = {NULL};
    static const char *const wrong[] = {"Authorization: Bearer s3cret-Token_valuX", NULL};
    static const char *const shorter[] = {"Authorization: Bearer s3cret", NULL};
    static const char *const basic[] = {"Authorization: Basic czNjcmV0", NULL};
    static const char *const empty[] = {"Authorization: Bearer ", NULL};
    static const char *const right[] = {"Authorization: Bearer s3cret-Token_value", NULL};
    static const char *const lower[] = {"Authorization: bearer   s3cret-Token_value", NULL};

    api_request(&s, "PUT", FIGURE_URL, figure, len, none, &r);
    CHECK_PROBLEM(r, 401, "unauthorized");
    CHECK_MSG(api_response_header(&r, "WWW-Authenticate", value, sizeof value) &&
                  strncmp(value, "Bearer", 6) == 0,
              "WWW-Authenticate \"%s\"", value);
    api_response_free(&r);
    const char *const *unauthorized[] = {basic, empty};
    for (size_t i = 0; i < 2; i++) {
        api_request(&s, "PUT", FIGURE_URL, figure, len, unauthorized[i], &r);
        CHECK_PROBLEM(r, 401, "unauthorized");
        CHECK(api_response_header(&r, "WWW-Authenticate", value, sizeof value));
        api_response_free(&r);
    }
    const char *const *forbidden[] = {wrong, shorter};
    for (size_t i = 0; i < 2; i++) {
        api_request(&s, "PUT", FIGURE_URL, figure, len, forbidden[i], &r);
        CHECK_PROBLEM(r, 403, "forbidden");
        api_response_free(&r);
    }
    /* Nothing was written by the refused requests. */
    api_get(&s, FIGURE_URL, &r);
    CHECK_STATUS(r, 404);
    api_response_free(&r);
    api_request(&s, "POST", "/v1/files", figure, len, none, &r);
    CHECK_PROBLEM(r, 401, "unauthorized");
    api_response_free(&r);
    api_request(&s, "POST", "/v1/scan", "", 0, wrong, &r);
    CHECK_PROBLEM(r, 403, "forbidden");
    api_response_free(&r);

    api_request(&s, "PUT", FIGURE_URL, figure, len, right, &r);
    CHECK_STATUS(r, 201);
    api_response_free(&r);
    api_request(&s, "PUT", FIGURE_URL, figure, len, lower, &r);
    CHECK_STATUS(r, 200); /* the scheme is case-insensitive; same bytes: unchanged */
    api_response_free(&r);
    api_request(&s, "DELETE", FIGURE_URL, NULL, 0, none, &r);
    CHECK_PROBLEM(r, 401, "unauthorized");
    api_response_free(&r);

    /* Reads stay open, POST /v1/transforms included. */
    static const char *const reads[] = {"/healthz", "/readyz",        "/metrics", "/v1/files",
                                        FIGURE_URL, "/v1/unresolved", "/v1/scan", NULL};
    for (int i = 0; reads[i] != NULL; i++) {
        api_get(&s, reads[i], &r);
        CHECK_MSG(r.status == 200, "GET %s without a token: %s", reads[i], api_describe(&r));
        api_response_free(&r);
    }
    const char *query = "{\"figure\": \"" FIGURE_PATH "#F\"}";
    api_request(&s, "POST", "/v1/transforms", query, strlen(query), none, &r);
    CHECK_STATUS(r, 200);
    api_response_free(&r);
    api_request(&s, "DELETE", FIGURE_URL, NULL, 0, right, &r);
    CHECK_STATUS(r, 200);
    api_response_free(&r);

    /* The token is never logged. */
    CHECK_INT(api_server_stop(&s), 0);
    char *log = harness_read_file(s.out_log, NULL);
    CHECK_MSG(log != NULL && strstr(log, "s3cret") == NULL, "the token is in the log");
    CHECK(log != NULL && strstr(log, "\"writes_need_token\":true") != NULL);
    free(log);
    free(figure);
    api_server_cleanup(&s);
    api_remove_dir(dir);
}

/* ---- tests: ETags ---- */

/* GET (or POST) and return the ETag, checking it is the body's quoted
 * SHA-256; a transform answer's is the SHA-256 of its inputs instead (the
 * build, the request, every input file's hash), so only its form is checked. */
static void etag_of_at(const struct api_server *s, const char *method, const char *path,
                       const char *body, char *etag, size_t size, const char *file, int line)
{
    struct api_response r;
    char hex[65], expected[70];
    api_request(s, method, path, body, body != NULL ? strlen(body) : 0, NULL, &r);
    if (r.status != 200)
        harness_fail(file, line, "%s %s: %s", method, path, api_describe(&r));
    if (!api_response_header(&r, "ETag", etag, size))
        harness_fail(file, line, "%s %s: no ETag", method, path);
    sha256_hex(r.body, r.body_len, hex);
    snprintf(expected, sizeof expected, "\"%s\"", hex);
    bool of_inputs = strncmp(path, "/v1/transforms", 14) == 0;
    if (of_inputs && (strlen(etag) != 66 || strspn(etag + 1, "0123456789abcdef") != 64))
        harness_fail(file, line, "%s %s: ETag %s is not a quoted SHA-256", method, path, etag);
    else if (!of_inputs && strcmp(etag, expected) != 0)
        harness_fail(file, line, "%s %s: ETag %s is not the body's SHA-256 %s", method, path, etag,
                     expected);
    api_response_free(&r);
}
#define ETAG_OF(s, method, path, body, etag)                                                       \
    etag_of_at((s), (method), (path), (body), (etag), sizeof(etag), __FILE__, __LINE__)

/* A conditional request: the status, and with 304 no body but the ETag. */
static long conditional_at(const struct api_server *s, const char *method, const char *path,
                           const char *body, const char *if_none_match, const char *etag,
                           const char *file, int line)
{
    struct api_response r;
    char header[400], got[128];
    snprintf(header, sizeof header, "If-None-Match: %s", if_none_match);
    const char *const headers[] = {header, NULL};
    api_request(s, method, path, body, body != NULL ? strlen(body) : 0, headers, &r);
    long status = r.status;
    if (status == 304) {
        if (r.body_len != 0)
            harness_fail(file, line, "304 with a body: %s", r.body);
        if (!api_response_header(&r, "ETag", got, sizeof got) || strcmp(got, etag) != 0)
            harness_fail(file, line, "304 ETag \"%s\", expected %s", got, etag);
        if (!api_response_header(&r, "X-Request-ID", got, sizeof got))
            harness_fail(file, line, "304 without X-Request-ID");
    }
    api_response_free(&r);
    return status;
}
#define CONDITIONAL(s, method, path, body, inm, etag)                                              \
    conditional_at((s), (method), (path), (body), (inm), (etag), __FILE__, __LINE__)

TEST(etags_and_if_none_match)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    size_t len = 0;
    char *figure = api_fixture("api_figure.dsf", &len);
    struct api_response r;
    api_request(&s, "PUT", FIGURE_URL, figure, len, NULL, &r);
    CHECK_STATUS(r, 201);
    api_response_free(&r);

    char file_etag[128], node_etag[128], get_etag[128], post_etag[128], list_etag[128];
    char *uri = api_escape(FIGURE_PATH "#A");
    char node_url[512], transform_url[512];
    snprintf(node_url, sizeof node_url, "/v1/nodes?uri=%s", uri);
    free(uri);
    char *figure_uri = api_escape(FIGURE_PATH "#F");
    snprintf(transform_url, sizeof transform_url, "/v1/transforms?figure=%s&A%%3Frotation%%2Fz=45",
             figure_uri);
    free(figure_uri);
    const char *query = "{\"figure\": \"" FIGURE_PATH "#F\", \"channels\": {\"A?rotation/z\": 45}}";
    ETAG_OF(&s, "GET", FIGURE_URL, NULL, file_etag);
    ETAG_OF(&s, "GET", node_url, NULL, node_etag);
    ETAG_OF(&s, "GET", transform_url, NULL, get_etag);
    ETAG_OF(&s, "POST", "/v1/transforms", query, post_etag);
    ETAG_OF(&s, "GET", FIGURE_URL "/nodes", NULL, list_etag);

    /* Matching: exact, weak, in a list, "*"; not matching: another tag. */
    char weak[140], list[300];
    snprintf(weak, sizeof weak, "W/%s", file_etag);
    snprintf(list, sizeof list, "\"0000\", W/\"1111\" ,%s", file_etag);
    CHECK_INT(CONDITIONAL(&s, "GET", FIGURE_URL, NULL, file_etag, file_etag), 304);
    CHECK_INT(CONDITIONAL(&s, "GET", FIGURE_URL, NULL, weak, file_etag), 304);
    CHECK_INT(CONDITIONAL(&s, "GET", FIGURE_URL, NULL, list, file_etag), 304);
    CHECK_INT(CONDITIONAL(&s, "GET", FIGURE_URL, NULL, "*", file_etag), 304);
    CHECK_INT(CONDITIONAL(&s, "GET", FIGURE_URL, NULL, "\"0000\", W/\"1111\"", file_etag), 200);
    CHECK_INT(CONDITIONAL(&s, "GET", FIGURE_URL, NULL, node_etag, file_etag), 200);
    CHECK_INT(CONDITIONAL(&s, "GET", node_url, NULL, node_etag, node_etag), 304);
    CHECK_INT(CONDITIONAL(&s, "GET", transform_url, NULL, get_etag, get_etag), 304);
    CHECK_INT(CONDITIONAL(&s, "POST", "/v1/transforms", query, post_etag, post_etag), 304);
    CHECK_INT(CONDITIONAL(&s, "HEAD", FIGURE_URL, NULL, file_etag, file_etag), 304);
    /* Errors and unlisted routes carry none, and "*" does not turn a 404 into 304. */
    CHECK_INT(CONDITIONAL(&s, "GET", "/v1/files/data/none.dsf", NULL, "*", ""), 404);
    api_get(&s, "/v1/files/data/none.dsf", &r);
    char tag[128];
    CHECK(!api_response_header(&r, "ETag", tag, sizeof tag));
    api_response_free(&r);
    api_get(&s, "/v1/files", &r);
    CHECK(!api_response_header(&r, "ETag", tag, sizeof tag));
    api_response_free(&r);

    /* The transform answer lists its input files; new bytes, new tags. */
    api_request(&s, "POST", "/v1/transforms", query, strlen(query), NULL, &r);
    json_t *files = json_object_get(r.json, "files");
    CHECK_MSG(json_array_size(files) == 1, "transform \"files\": %s", r.body);
    json_t *input = json_array_get(files, 0);
    char sha[65];
    sha256_hex(figure, len, sha);
    CHECK_STR(api_json_str(input, "sha256"), sha);
    CHECK_INT(api_json_num(input, "generation"), 1);
    api_response_free(&r);
    char *changed = malloc(len + 2);
    memcpy(changed, figure, len);
    changed[len] = '\n'; /* same document, other bytes */
    api_request(&s, "PUT", FIGURE_URL, changed, len + 1, NULL, &r);
    CHECK_STATUS(r, 200);
    CHECK_STR(api_json_str(r.json, "status"), "replaced");
    api_response_free(&r);
    char new_post[128], new_get[128], new_file[128];
    ETAG_OF(&s, "POST", "/v1/transforms", query, new_post);
    ETAG_OF(&s, "GET", transform_url, NULL, new_get);
    ETAG_OF(&s, "GET", FIGURE_URL, NULL, new_file);
    CHECK_MSG(strcmp(new_post, post_etag) != 0, "POST transform ETag unchanged after re-upload");
    CHECK_MSG(strcmp(new_get, get_etag) != 0, "GET transform ETag unchanged after re-upload");
    CHECK_MSG(strcmp(new_file, file_etag) != 0, "file ETag unchanged after re-upload");
    CHECK_INT(CONDITIONAL(&s, "POST", "/v1/transforms", query, post_etag, new_post), 200);
    CHECK_INT(CONDITIONAL(&s, "POST", "/v1/transforms", query, new_post, new_post), 304);
    free(changed);
    free(figure);
    api_server_cleanup(&s);
}

int main(int argc, char **argv)
{
    curl_global_init(CURL_GLOBAL_DEFAULT);
    int rc = harness_main(argc, argv, "ops_requests");
    curl_global_cleanup();
    return rc;
}
