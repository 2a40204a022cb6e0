/*
 * bounds_test: the bounds that were fixed constants (request target,
 * request head, content path, formula operations) are options; set lower,
 * each refusal happens at the lower bound and answers its problem+json,
 * and what fits the lower bound is served as before. Black-box: a real
 * dsond, libcurl and raw sockets.
 */
#define _GNU_SOURCE
#include <curl/curl.h>
#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../unit/harness.h"
#include "api_client.h"

#define TARGET_MAX     1024
#define HEAD_MAX       2048
#define PATH_MAX_BYTES 64
#define FORMULA_OPS    4

static struct api_server server;

/* A server with every bound of this suite set lower (one per test). */
static bool start_once(void)
{
    static const char *const args[] = {"--max-target-bytes",
                                       "1K",
                                       "--max-head-bytes",
                                       "2K",
                                       "--max-path-bytes",
                                       "64",
                                       "--max-formula-operations",
                                       "4",
                                       NULL};
    return api_start(&server, args);
}

static void stop(void)
{
    CHECK_INT(api_server_stop(&server), 0);
    api_server_cleanup(&server);
}

/* GET /healthz with a query string that makes the target `len` bytes. */
static void get_target(size_t len, struct api_response *out)
{
    char *path = malloc(len + 1);
    strcpy(path, "/healthz?x=");
    size_t used = strlen(path);
    memset(path + used, 'a', len - used);
    path[len] = '\0';
    api_get(&server, path, out);
    free(path);
}

TEST(a_lower_max_target_bytes_refuses_past_it)
{
    struct api_response r;
    if (!start_once())
        return;
    get_target(TARGET_MAX, &r);
    CHECK_MSG(r.status == 200, "a target of exactly the bound: %s", api_describe(&r));
    api_response_free(&r);
    get_target(TARGET_MAX + 1, &r);
    CHECK_PROBLEM(r, 414, "uri-too-long");
    api_response_free(&r);
    stop();
}

/* Sends a GET /healthz whose head is `len` bytes (one padding header) on
 * a raw connection; the status of the answer, or 0. */
static int raw_head(size_t len, char *answer, size_t size)
{
    int fd = raw_connect(server.port, NULL);
    if (fd < 0)
        return 0;
    const char *start = "GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\nX-Pad: ";
    size_t fixed = strlen(start) + 4; /* and "\r\n\r\n" */
    char *head = malloc(len + 1);
    strcpy(head, start);
    memset(head + strlen(start), 'p', len - fixed);
    memcpy(head + len - 4, "\r\n\r\n", 5);
    raw_send_all(fd, head, len);
    free(head);
    size_t used = 0;
    ssize_t n;
    while (used + 1 < size && (n = read(fd, answer + used, size - 1 - used)) > 0)
        used += (size_t)n;
    answer[used] = '\0';
    close(fd);
    int status = 0;
    sscanf(answer, "HTTP/1.%*d %d", &status);
    return status;
}

TEST(a_lower_max_head_bytes_refuses_past_it)
{
    char answer[4096];
    if (!start_once())
        return;
    CHECK_INT(raw_head(HEAD_MAX / 2, answer, sizeof answer), 200);
    /* Half again past the bound (not the default 32 KiB): 431 problem+json. */
    CHECK_INT(raw_head(HEAD_MAX + HEAD_MAX / 2, answer, sizeof answer), 431);
    CHECK_MSG(strstr(answer, "application/problem+json") != NULL, "%s", answer);
    CHECK_MSG(strstr(answer, "\"headers-too-large\"") != NULL, "%s", answer);
    stop();
}

/* A content path of exactly `len` bytes: /data/ then padding then .dsf. */
static void content_path(size_t len, char *out)
{
    strcpy(out, "/data/");
    size_t used = strlen(out);
    memset(out + used, 'p', len - used - 4);
    strcpy(out + len - 4, ".dsf");
}

TEST(a_lower_max_path_bytes_refuses_past_it)
{
    char path[PATH_MAX_BYTES + 8], url[PATH_MAX_BYTES + 32], body[512];
    struct api_response r;
    if (!start_once())
        return;
    content_path(PATH_MAX_BYTES, path);
    snprintf(url, sizeof url, "/v1/files%s", path);
    snprintf(body, sizeof body,
             "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"%s\"},"
             "\"node_library\":[{\"id\":\"a\",\"type\":\"bone\"}]}",
             path);
    api_put(&server, url, body, strlen(body), &r);
    CHECK_MSG(r.status == 201, "a path of exactly the bound: %s", api_describe(&r));
    api_response_free(&r);
    content_path(PATH_MAX_BYTES + 1, path);
    snprintf(url, sizeof url, "/v1/files%s", path);
    snprintf(body, sizeof body,
             "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"%s\"},"
             "\"node_library\":[{\"id\":\"a\",\"type\":\"bone\"}]}",
             path);
    api_put(&server, url, body, strlen(body), &r);
    CHECK_PROBLEM(r, 414, "path-too-long");
    api_response_free(&r);
    /* A query naming such a path is refused the same way. */
    char query[256];
    snprintf(query, sizeof query, "{\"figure\":\"%s#a\"}", path);
    api_post_text(&server, "/v1/transforms", query, &r);
    CHECK_PROBLEM(r, 414, "path-too-long");
    api_response_free(&r);
    stop();
}

/* A document whose one modifier drives a bone with `ops` operations
 * (pushes of 1 added up). */
static void formula_doc(const char *path, int ops, char *out, size_t size)
{
    size_t used = (size_t)snprintf(
        out, size,
        "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"%s\"},"
        "\"node_library\":[{\"id\":\"a\",\"type\":\"bone\"}],\"modifier_library\":[{\"id\":\"m\","
        "\"channel\":{\"id\":\"value\",\"type\":\"float\"},\"formulas\":[{\"output\":"
        "\"#a?rotation/x\",\"operations\":[{\"op\":\"push\",\"val\":1}",
        path);
    for (int i = 1; i + 1 < ops; i += 2)
        used += (size_t)snprintf(out + used, size - used,
                                 ",{\"op\":\"push\",\"val\":1},{\"op\":\"add\"}");
    if (ops % 2 == 0)
        used += (size_t)snprintf(out + used, size - used, ",{\"op\":\"neg\"}");
    snprintf(out + used, size - used, "]}]}]}");
}

TEST(a_lower_max_formula_operations_refuses_past_it)
{
    char body[2048];
    struct api_response r;
    if (!start_once())
        return;
    formula_doc("/data/f/Four.dsf", FORMULA_OPS, body, sizeof body);
    api_put(&server, "/v1/files/data/f/Four.dsf", body, strlen(body), &r);
    CHECK_MSG(r.status == 201, "a formula of exactly the bound: %s", api_describe(&r));
    api_response_free(&r);
    formula_doc("/data/f/Five.dsf", FORMULA_OPS + 1, body, sizeof body);
    api_put(&server, "/v1/files/data/f/Five.dsf", body, strlen(body), &r);
    CHECK_PROBLEM(r, 422, "formula-too-long");
    api_response_free(&r);
    api_get(&server, "/v1/files/data/f/Five.dsf", &r);
    CHECK_INT(r.status, 404); /* nothing of it was stored */
    api_response_free(&r);
    stop();
}

int main(int argc, char **argv)
{
    curl_global_init(CURL_GLOBAL_DEFAULT);
    int rc = harness_main(argc, argv, "bounds");
    curl_global_cleanup();
    return rc;
}
