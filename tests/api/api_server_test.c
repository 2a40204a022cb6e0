/*
 * api_server_test: the server as a whole: request ids echoed or generated,
 * the cache surviving a restart, concurrent ingests and queries.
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

static bool is_generated_id(const char *id)
{
    if (strlen(id) != 32)
        return false;
    for (const char *p = id; *p; p++)
        if (!((*p >= '0' && *p <= '9') || (*p >= 'a' && *p <= 'f')))
            return false;
    return true;
}

TEST(request_ids_are_echoed_or_generated)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    struct api_response r;
    static const char *const sane[] = {"X-Request-ID: abc-123_DEF.9", NULL};
    api_request(&s, "GET", "/healthz", NULL, 0, sane, &r);
    CHECK_STATUS(r, 200);
    CHECK_STR(r.request_id, "abc-123_DEF.9");
    api_response_free(&r);
    api_request(&s, "GET", "/v1/files/data/none.dsf", NULL, 0, sane, &r);
    CHECK_PROBLEM(r, 404, "file-not-found");
    CHECK_STR(r.request_id, "abc-123_DEF.9");
    CHECK_STR(api_json_str(r.json, "request_id"), "abc-123_DEF.9");
    api_response_free(&r);
    api_request(&s, "DELETE", "/v1/transforms", NULL, 0, sane, &r);
    CHECK_PROBLEM(r, 405, "method-not-allowed");
    CHECK_STR(api_json_str(r.json, "request_id"), "abc-123_DEF.9");
    api_response_free(&r);

    char longest[100] = "X-Request-ID: ";
    memset(longest + strlen(longest), 'a', 64);
    const char *const at_limit[] = {longest, NULL};
    api_request(&s, "GET", "/healthz", NULL, 0, at_limit, &r);
    CHECK_INT(strlen(r.request_id), 64);
    api_response_free(&r);

    char too_long[100] = "X-Request-ID: ";
    memset(too_long + strlen(too_long), 'b', 65);
    static const char *const insane[] = {"X-Request-ID: bad id!", "X-Request-ID: a/b",
                                         "X-Request-ID: <script>", "X-Request-ID: ", NULL};
    for (int i = 0; insane[i] != NULL; i++) {
        const char *const headers[] = {insane[i], NULL};
        api_request(&s, "GET", "/nope", NULL, 0, headers, &r);
        CHECK_PROBLEM(r, 404, "route-not-found");
        CHECK_MSG(is_generated_id(r.request_id), "%s: got id \"%s\"", insane[i], r.request_id);
        api_response_free(&r);
    }
    const char *const long_header[] = {too_long, NULL};
    api_request(&s, "GET", "/healthz", NULL, 0, long_header, &r);
    CHECK_MSG(is_generated_id(r.request_id), "65 chars: got id \"%s\"", r.request_id);
    api_response_free(&r);

    char first[128];
    api_get(&s, "/healthz", &r);
    CHECK(r.has_request_id && is_generated_id(r.request_id));
    snprintf(first, sizeof first, "%s", r.request_id);
    api_response_free(&r);
    api_get(&s, "/healthz", &r);
    CHECK(is_generated_id(r.request_id));
    CHECK_MSG(strcmp(first, r.request_id) != 0, "two requests got the same id %s", first);
    api_response_free(&r);
    api_server_cleanup(&s);
}

TEST(cache_survives_a_restart)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    PUT_FIXTURE(&s, "/v1/files/data/dsond/Test/Child.dsf", "api_child.dsf", 201);
    const char *request = "{\"figure\": \"" FIGURE_URI "\", \"channels\": {\"A?rotation/z\": 90}}";
    json_t *before = TRANSFORM(&s, request);
    json_t *meta_before = GET_JSON(&s, FIGURE_URL);
    json_t *files_before = GET_JSON(&s, "/v1/files");
    json_t *unresolved_before = GET_JSON(&s, "/v1/unresolved");
    CHECK_INT(api_server_stop(&s), 0);
    if (api_server_restart(&s) != 0) {
        api_server_cleanup(&s);
        return;
    }
    json_t *files = GET_JSON(&s, "/v1/files");
    CHECK_INT(json_array_size(json_object_get(files, "files")), 2);
    CHECK_MSG(json_equal(files, files_before), "file list differs after restart");
    json_t *meta = GET_JSON(&s, FIGURE_URL);
    CHECK_MSG(json_equal(meta, meta_before), "metadata differs after restart");
    json_t *unresolved = GET_JSON(&s, "/v1/unresolved");
    CHECK_MSG(json_equal(unresolved, unresolved_before), "unresolved differs after restart");
    json_t *after = TRANSFORM(&s, request);
    CHECK_MSG(before != NULL && after != NULL && json_equal(before, after),
              "transform differs after restart");
    CHECK_POS(checks_answer_node(after, "B"), -100, 100, 0);
    /* Same bytes after the restart: still unchanged. */
    size_t len = 0;
    char *data = api_fixture("api_figure.dsf", &len);
    struct api_response r;
    api_put(&s, FIGURE_URL, data, len, &r);
    CHECK_OK(r, 200);
    CHECK_STR(api_json_str(r.json, "status"), "unchanged");
    api_response_free(&r);
    free(data);
    json_decref(before);
    json_decref(after);
    json_decref(meta);
    json_decref(meta_before);
    json_decref(files);
    json_decref(files_before);
    json_decref(unresolved);
    json_decref(unresolved_before);
    CHECK_INT(api_server_stop(&s), 0);
    api_server_cleanup(&s);
}

/* One worker process: its own files, queries on them, and on the shared figure. */
static int concurrent_worker(const struct api_server *s, int worker, const char *figure, size_t len)
{
    int failures = 0;
    for (int i = 0; i < 6; i++) {
        char url[256], request[512];
        snprintf(url, sizeof url, "/v1/files/data/par/w%d/f%d.dsf", worker, i);
        struct api_response r;
        api_put(s, url, figure, len, &r);
        if (r.status != 201) {
            fprintf(stderr, "    worker %d PUT %s: %s\n", worker, url, api_describe(&r));
            failures++;
        }
        api_response_free(&r);
        snprintf(request, sizeof request,
                 "{\"figure\": \"/data/par/w%d/f%d.dsf#F\", \"channels\": {\"A?rotation/z\": 90}}",
                 worker, i);
        api_post_text(s, "/v1/transforms", request, &r);
        json_t *b = checks_answer_node(r.json, "B");
        if (r.status != 200 || b == NULL ||
            fabs(api_json_at(json_object_get(b, "position"), 0) + 100) > 1e-9) {
            fprintf(stderr, "    worker %d transform: %s\n", worker, api_describe(&r));
            failures++;
        }
        api_response_free(&r);
        api_post_text(s, "/v1/transforms", "{\"figure\": \"" FIGURE_URI "\"}", &r);
        if (r.status != 200) {
            fprintf(stderr, "    worker %d shared transform: %s\n", worker, api_describe(&r));
            failures++;
        }
        api_response_free(&r);
        api_get(s, "/v1/files?limit=5", &r);
        if (r.status != 200) {
            fprintf(stderr, "    worker %d list: %s\n", worker, api_describe(&r));
            failures++;
        }
        api_response_free(&r);
    }
    return failures;
}

TEST(concurrent_ingests_and_queries)
{
    enum { WORKERS = 8 };
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    size_t len = 0;
    char *figure = api_fixture("api_figure.dsf", &len);
    pid_t pids[WORKERS];
    fflush(NULL);
    for (int w = 0; w < WORKERS; w++) {
        pids[w] = fork();
        if (pids[w] == 0)
            _exit(concurrent_worker(&s, w, figure, len) == 0 ? 0 : 1);
    }
    for (int w = 0; w < WORKERS; w++) {
        int status = 0;
        if (pids[w] < 0) {
            CHECK_MSG(0, "fork failed for worker %d", w);
            continue;
        }
        waitpid(pids[w], &status, 0);
        CHECK_MSG(WIFEXITED(status) && WEXITSTATUS(status) == 0, "worker %d failed", w);
    }
    json_t *files = GET_JSON(&s, "/v1/files?limit=1000");
    CHECK_INT(json_array_size(json_object_get(files, "files")), 1 + WORKERS * 6);
    json_decref(files);
    free(figure);
    api_server_cleanup(&s);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "api_server");
}
