/*
 * ops_lifecycle_test: black-box tests of a dsond's life as operators see
 * it: liveness and readiness (also while draining), the healthcheck
 * command, the signals that stop it, a graceful stop during an ingest
 * (complete or absent, never half-written) and the query deadline (503
 * while /healthz answers meanwhile).
 *
 * Every test starts its own server on its own temporary database;
 * requests go through api_client (a slow body too).
 */
#include <curl/curl.h>
#include <jansson.h>
#include <pthread.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>
#include <unistd.h>

#include "../unit/harness.h"
#include "api_client.h"
#include "prom_text.h"
#include "sha256.h"

#define BIG_PATH "/data/dsond/Ops/Big.dsf"
#define BIG_URL  "/v1/files" BIG_PATH
/* The generated figure: a root and this many bones, ~1.4 KB each. */
#define BIG_BONES 2500

/* Whether the big file is in the cache whole: its bytes' hash, every node
 * in the node list. Returns 1 complete, 0 absent; records a failure and
 * returns -1 for anything else. */
static int big_file_state(const struct api_server *s, const char *data, size_t len)
{
    struct api_response r;
    char sha[65];
    sha256_hex(data, len, sha);
    api_get(s, BIG_URL, &r);
    if (r.status == 404) {
        api_response_free(&r);
        return 0;
    }
    int state = 1;
    CHECK_MSG(r.status == 200, "GET the big file: %s", api_describe(&r));
    if (r.status != 200)
        state = -1;
    CHECK_STR(api_json_str(r.json, "sha256"), sha);
    CHECK_INT(api_json_num(r.json, "nodes"), BIG_BONES + 1);
    api_response_free(&r);
    /* The node rows themselves, page by page. */
    long listed = 0;
    char url[512], cursor[64] = "";
    for (int page = 0; page < 20; page++) {
        snprintf(url, sizeof url, "%s/nodes?limit=1000%s%s", BIG_URL, cursor[0] ? "&cursor=" : "",
                 cursor);
        api_get(s, url, &r);
        if (r.status != 200) {
            harness_fail(__FILE__, __LINE__, "GET %s: %s", url, api_describe(&r));
            api_response_free(&r);
            return -1;
        }
        listed += (long)json_array_size(json_object_get(r.json, "nodes"));
        const char *next = api_json_str(r.json, "next");
        snprintf(cursor, sizeof cursor, "%s", next != NULL ? next : "");
        api_response_free(&r);
        if (next == NULL)
            break;
    }
    CHECK_MSG(listed == BIG_BONES + 1, "the big file lists %ld nodes, not %d", listed,
              BIG_BONES + 1);
    return listed == BIG_BONES + 1 ? state : -1;
}

struct upload_thread {
    pthread_t thread;
    const struct api_server *server;
    struct api_slow_body body;
    struct api_response response;
    _Atomic bool done;
};

static void *upload_main(void *argument)
{
    struct upload_thread *u = argument;
    api_request_slow(u->server, "PUT", BIG_URL, &u->body, NULL, &u->response);
    atomic_store(&u->done, true);
    return NULL;
}

/* Waits at most `seconds` until the upload has sent `bytes` (or ended). */
static bool wait_sent(struct upload_thread *u, size_t bytes, double seconds)
{
    double deadline = api_now_seconds() + seconds;
    while (atomic_load(&u->body.sent) < bytes && !atomic_load(&u->done) &&
           api_now_seconds() < deadline)
        api_sleep_ms(2);
    return atomic_load(&u->body.sent) >= bytes;
}

/* ---- tests: health and readiness ---- */

TEST(health_and_readiness)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    struct api_response r;
    api_get(&s, "/healthz", &r);
    CHECK_STATUS(r, 200);
    CHECK_STR(api_json_str(r.json, "status"), "ok");
    api_response_free(&r);
    api_get(&s, "/readyz", &r);
    CHECK_STATUS(r, 200);
    CHECK_STR(api_json_str(r.json, "status"), "ready");
    CHECK(api_json_num(r.json, "schema") >= 1);
    api_response_free(&r);
    api_get(&s, "/", &r);
    bool listed = false;
    json_t *route;
    size_t i;
    json_array_foreach(json_object_get(r.json, "routes"), i, route) listed =
        listed || strcmp(json_string_value(route), "GET /metrics") == 0;
    CHECK_MSG(listed, "GET / does not list GET /metrics: %s", r.body);
    api_response_free(&r);
    api_server_cleanup(&s);
}

TEST(healthcheck_command_probes_healthz)
{
    struct api_server s;
    char command[700];
    if (!api_start(&s, NULL))
        return;
    /* What the container HEALTHCHECK runs: 0 while the server answers. */
    snprintf(command, sizeof command, "'%s' healthcheck --listen 127.0.0.1:%d 2>/dev/null",
             api_dsond_bin(), s.port);
    CHECK_INT(system(command), 0);
    snprintf(command, sizeof command,
             "DSOND_LISTEN=0.0.0.0:%d DSOND_TOKEN_FILE=/nonexistent '%s' healthcheck 2>/dev/null",
             s.port, api_dsond_bin());
    CHECK_INT(system(command), 0);
    api_server_stop(&s);
    /* Nothing listening: exit 1. */
    snprintf(command, sizeof command, "'%s' healthcheck --listen 127.0.0.1:%d 2>/dev/null",
             api_dsond_bin(), s.port);
    int status = system(command);
    CHECK(WIFEXITED(status) && WEXITSTATUS(status) == 1);
    api_server_cleanup(&s);
}

TEST(readiness_is_503_draining_after_sigterm)
{
    struct api_server s;
    static const char *const args[] = {"--drain-delay", "2", NULL};
    if (!api_start(&s, args))
        return;
    struct api_response r;
    api_get(&s, "/readyz", &r);
    CHECK_STATUS(r, 200);
    api_response_free(&r);
    double signalled = api_now_seconds();
    kill(s.pid, SIGTERM);
    /* The delay keeps the listener open: the 503 can be seen. */
    bool seen = false;
    while (!seen && api_now_seconds() < signalled + 1.5) {
        api_get(&s, "/readyz", &r);
        if (r.status == 503) {
            seen = true;
            CHECK_PROBLEM(r, 503, "draining");
            char connection[64];
            CHECK(api_response_header(&r, "Connection", connection, sizeof connection));
            CHECK_STR(connection, "close");
        } else {
            CHECK_STATUS(r, 200);
        }
        api_response_free(&r);
        if (!seen)
            api_sleep_ms(10);
    }
    CHECK_MSG(seen, "/readyz never answered 503 after SIGTERM");
    api_get(&s, "/healthz", &r);
    CHECK_STATUS(r, 200); /* alive all the same */
    api_response_free(&r);
    struct prom *p = SCRAPE(&s);
    if (p != NULL)
        CHECK_INT(prom_get(p, "dsond_draining", ""), 1);
    free(p);
    CHECK_INT(api_server_stop_with(&s, 0, 10.0), 0); /* signal 0: just wait */
    CHECK_MSG(api_now_seconds() - signalled >= 1.9, "exited %.2f s after SIGTERM, before the delay",
              api_now_seconds() - signalled);
    /* The shutdown, in order, in the log. */
    static const char *const steps[] = {"shutting down", "draining", "drained", "cache closed",
                                        "stopped"};
    char *log = harness_read_file(s.out_log, NULL);
    const char *at = log;
    for (size_t k = 0; k < sizeof steps / sizeof steps[0] && at != NULL; k++) {
        char needle[64];
        snprintf(needle, sizeof needle, "\"msg\":\"%s\"", steps[k]);
        const char *found = strstr(at, needle);
        CHECK_MSG(found != NULL, "no %s log line after the previous step", steps[k]);
        at = found;
    }
    free(log);
    api_check_log_is_json(&s);
    api_server_cleanup(&s);
}

TEST(a_second_signal_ends_the_drain_wait)
{
    struct api_server s;
    static const char *const args[] = {"--drain-delay", "30", NULL};
    if (!api_start(&s, args))
        return;
    double t0 = api_now_seconds();
    kill(s.pid, SIGTERM);
    api_sleep_ms(200);
    CHECK_INT(api_server_stop_with(&s, SIGINT, 5.0), 0);
    CHECK_MSG(api_now_seconds() - t0 < 5.0, "took %.1f s", api_now_seconds() - t0);
    json_t *lines = api_log_lines(&s, "drained", NULL);
    CHECK_INT(json_integer_value(json_object_get(json_array_get(lines, 0), "second_signal")),
              SIGINT);
    json_decref(lines);
    api_server_cleanup(&s);
}

/* ---- tests: stopping during an ingest ---- */

TEST(sigterm_during_a_slow_upload_lets_it_finish)
{
    struct api_server s;
    static const char *const args[] = {"--drain-seconds", "30", NULL};
    if (!api_start(&s, args))
        return;
    struct upload_thread u;
    memset(&u, 0, sizeof u);
    u.server = &s;
    u.body.data = api_big_figure(BIG_PATH, BIG_BONES, 1, &u.body.len);
    u.body.chunk = 256 * 1024;
    u.body.delay_ms = 40;
    pthread_create(&u.thread, NULL, upload_main, &u);
    CHECK(wait_sent(&u, 2 * u.body.chunk, 10));
    kill(s.pid, SIGTERM);
    pthread_join(u.thread, NULL);
    CHECK_MSG(u.response.status == 201, "the upload in flight at SIGTERM: %s",
              api_describe(&u.response));
    CHECK_INT(api_server_stop_with(&s, 0, 30.0), 0);
    json_t *lines = api_log_lines(&s, "drained", NULL);
    CHECK_INT(json_array_size(lines), 1);
    json_decref(lines);
    if (api_server_restart(&s) == 0)
        CHECK_INT(big_file_state(&s, u.body.data, u.body.len), 1);
    api_response_free(&u.response);
    free((void *)u.body.data);
    api_server_cleanup(&s);
}

TEST(sigterm_with_a_short_drain_leaves_no_half_file)
{
    struct api_server s;
    static const char *const args[] = {"--drain-seconds", "1", NULL};
    if (!api_start(&s, args))
        return;
    struct upload_thread u;
    memset(&u, 0, sizeof u);
    u.server = &s;
    u.body.data = api_big_figure(BIG_PATH, BIG_BONES, 2, &u.body.len);
    u.body.chunk = 128 * 1024;
    u.body.delay_ms = 150; /* ~4 s for the body: longer than the drain */
    pthread_create(&u.thread, NULL, upload_main, &u);
    CHECK(wait_sent(&u, 2 * u.body.chunk, 10));
    kill(s.pid, SIGTERM);
    CHECK_INT(api_server_stop_with(&s, 0, 10.0), 0);
    pthread_join(u.thread, NULL);
    CHECK_MSG(u.response.status == 0, "an upload cut off by the stop got %s",
              api_describe(&u.response));
    json_t *lines = api_log_lines(&s, "drain cut short", NULL);
    CHECK_INT(json_array_size(lines), 1);
    CHECK_INT(api_json_num(json_array_get(lines, 0), "in_flight"), 1);
    json_decref(lines);
    if (api_server_restart(&s) == 0)
        CHECK_INT(big_file_state(&s, u.body.data, u.body.len), 0);
    api_response_free(&u.response);
    free((void *)u.body.data);
    api_server_cleanup(&s);
}

TEST(sigterm_while_the_ingest_runs_is_all_or_nothing)
{
    struct api_server s;
    /* No drain at all: the stop cuts in while the handler works. */
    static const char *const args[] = {"--drain-seconds", "0", NULL};
    if (!api_start(&s, args))
        return;
    struct upload_thread u;
    memset(&u, 0, sizeof u);
    u.server = &s;
    u.body.data = api_big_figure(BIG_PATH, BIG_BONES, 3, &u.body.len);
    u.body.chunk = 1024 * 1024;
    u.body.delay_ms = 0;
    pthread_create(&u.thread, NULL, upload_main, &u);
    CHECK(wait_sent(&u, u.body.len, 10));
    api_sleep_ms(30);
    kill(s.pid, SIGTERM);
    CHECK_INT(api_server_stop_with(&s, 0, 30.0), 0);
    pthread_join(u.thread, NULL);
    if (api_server_restart(&s) == 0) {
        int state = big_file_state(&s, u.body.data, u.body.len);
        CHECK_MSG(state == 0 || state == 1, "the file is neither absent nor complete");
        if (u.response.status == 201)
            CHECK_INT(state, 1); /* acknowledged means stored */
    }
    api_response_free(&u.response);
    free((void *)u.body.data);
    api_server_cleanup(&s);
}

/* ---- tests: the query deadline ---- */

#define CHAIN_PATH "/data/dsond/Ops/Chain.dsf"
/* Long enough that no machine walks and compiles it within a millisecond,
 * short enough to upload in a moment. */
#define CHAIN_NODES 20000

/* n0 .. n{CHAIN_NODES-1}, each the parent of the next, each 1 along x. */
static char *chain_document(size_t *len)
{
    size_t capacity = 256 + CHAIN_NODES * 96, used = 0;
    char *text = malloc(capacity);
    if (text == NULL)
        return NULL;
    used += (size_t)snprintf(text + used, capacity - used,
                             "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"%s\"},"
                             "\"node_library\":[",
                             CHAIN_PATH);
    for (int i = 0; i < CHAIN_NODES; i++) {
        char parent[40] = "";
        if (i > 0)
            snprintf(parent, sizeof parent, ",\"parent\":\"#n%d\"", i - 1);
        used += (size_t)snprintf(text + used, capacity - used,
                                 "%s{\"id\":\"n%d\",\"type\":\"bone\"%s,"
                                 "\"translation\":[{\"id\":\"x\",\"value\":1}]}",
                                 i > 0 ? "," : "", i, parent);
    }
    used += (size_t)snprintf(text + used, capacity - used, "]}");
    *len = used;
    return text;
}

struct deep_reader {
    const struct api_server *server;
    const char *request;
    int queries;
    int timeouts;    /* 503 query-timeout */
    char other[200]; /* the first other answer */
};

static void *deep_reader_main(void *argument)
{
    struct deep_reader *reader = argument;
    for (int i = 0; i < reader->queries; i++) {
        struct api_response r;
        api_post_text(reader->server, "/v1/transforms", reader->request, &r);
        const char *code = api_json_str(r.json, "code");
        if (r.status == 503 && code != NULL && strcmp(code, "query-timeout") == 0)
            reader->timeouts++;
        else if (reader->other[0] == '\0')
            snprintf(reader->other, sizeof reader->other, "%s", api_describe(&r));
        api_response_free(&r);
    }
    return NULL;
}

/*
 * A query that cannot finish within --query-timeout answers 503
 * query-timeout (problem+json), every time (a failed rig is not kept), and
 * /healthz answers all the while several of them run. The same query
 * answers 200 under the default timeout. Fails before the deadline
 * existed: dsond did not know --query-timeout (exit 64), and a deep walk
 * held its worker for as long as it took.
 */
TEST(a_query_past_query_timeout_is_503_and_healthz_answers_meanwhile)
{
    struct api_server s;
    size_t len = 0;
    char *chain = chain_document(&len);
    char request[160];
    snprintf(request, sizeof request, "{\"nodes\":[\"%s#n%d\"]}", CHAIN_PATH, CHAIN_NODES - 1);

    /* The default deadline: the chain answers, its leaf at the sum. */
    if (chain == NULL || !api_start(&s, NULL)) {
        free(chain);
        return;
    }
    struct api_response r;
    api_put(&s, "/v1/files" CHAIN_PATH, chain, len, &r);
    CHECK_MSG(r.status == 201, "PUT chain: %s", api_describe(&r));
    api_response_free(&r);
    api_post_text(&s, "/v1/transforms", request, &r);
    CHECK_MSG(r.status == 200, "default timeout: %s", api_describe(&r));
    json_t *leaf = json_array_get(json_object_get(r.json, "nodes"), 0);
    CHECK_NEAR(api_json_at(json_object_get(leaf, "position"), 0), CHAIN_NODES, 0);
    api_response_free(&r);
    api_server_cleanup(&s);

    /* A millisecond: walking 20,000 nodes out of SQLite takes longer. */
    static const char *const args[] = {"--query-timeout", "0.001", NULL};
    if (!api_start(&s, args)) {
        free(chain);
        return;
    }
    api_put(&s, "/v1/files" CHAIN_PATH, chain, len, &r);
    CHECK_MSG(r.status == 201, "PUT chain: %s", api_describe(&r));
    api_response_free(&r);
    char path[200];
    snprintf(path, sizeof path, "/v1/transforms?node=%%2Fdata%%2Fdsond%%2FOps%%2FChain.dsf%%23n%d",
             CHAIN_NODES - 1);
    for (int attempt = 0; attempt < 2; attempt++) {
        struct api_response o;
        api_get(&s, path, &o);
        CHECK_PROBLEM(o, 503, "query-timeout");
        const char *detail = api_json_str(o.json, "detail");
        CHECK(detail != NULL && strstr(detail, "query_timeout") != NULL);
        api_response_free(&o);
    }

    enum { READERS = 3 };
    struct deep_reader readers[READERS];
    pthread_t threads[READERS];
    for (int i = 0; i < READERS; i++) {
        readers[i] = (struct deep_reader){.server = &s, .request = request, .queries = 10};
        pthread_create(&threads[i], NULL, deep_reader_main, &readers[i]);
    }
    int healthy = 0;
    for (int i = 0; i < 20; i++) {
        api_get(&s, "/healthz", &r);
        if (r.status == 200)
            healthy++;
        else
            harness_fail(__FILE__, __LINE__, "/healthz during deep queries: %s", api_describe(&r));
        api_response_free(&r);
    }
    for (int i = 0; i < READERS; i++) {
        pthread_join(threads[i], NULL);
        CHECK_MSG(readers[i].timeouts == readers[i].queries, "reader %d: %d of %d timed out; %s", i,
                  readers[i].timeouts, readers[i].queries, readers[i].other);
    }
    CHECK_INT(healthy, 20);
    /* Small work still fits: a request refused before any walk is not late. */
    api_post_text(&s, "/v1/transforms", "{\"nodes\":[\"#x\"]}", &r);
    CHECK_STR(api_json_str(r.json, "code"), "invalid-uri");
    api_response_free(&r);
    free(chain);
    api_server_cleanup(&s);
}

int main(int argc, char **argv)
{
    curl_global_init(CURL_GLOBAL_DEFAULT);
    int rc = harness_main(argc, argv, "ops_lifecycle");
    curl_global_cleanup();
    return rc;
}
