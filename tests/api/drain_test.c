/*
 * drain_test: a graceful stop (SIGTERM) under load, against a real dsond
 * (issue 10, finding 9). Every request dsond read before the signal gets a
 * whole answer, its result or 503 draining, within --drain-seconds; a
 * write still running when the drain time ends is rolled back and answered
 * 503, never committed with no answer; 64 keep-alive clients under load
 * never get an empty reply.
 *
 * What a client may see once the server has stopped listening is a refused
 * connection: that is the server being gone, not a request it dropped. A
 * request on a reused keep-alive connection that the server closed in the
 * meantime is retried by libcurl on a new one, as every HTTP client does,
 * and is then refused the same way.
 */
#include <curl/curl.h>
#include <errno.h>
#include <jansson.h>
#include <pthread.h>
#include <signal.h>
#include <sqlite3.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/wait.h>
#include <unistd.h>

#include "../unit/harness.h"
#include "api_client.h"
#include "sha256.h"

#define FIGURE_PATH "/data/dsond/Test/F.dsf"
#define FIGURE_URL  "/v1/files" FIGURE_PATH

/* ---- small helpers ---- */

/* ---- one request on a libcurl handle the caller may reuse ---- */

struct answer {
    CURLcode rc;
    long status;   /* 0 when no answer */
    long connects; /* new connections the request made (0: a reused one) */
    char content_type[96];
    char *body;
    size_t body_len;
    json_t *json;
    char error[CURL_ERROR_SIZE];
};

static size_t on_body(char *data, size_t size, size_t count, void *context)
{
    struct answer *a = context;
    size_t n = size * count;
    char *bigger = realloc(a->body, a->body_len + n + 1);
    if (bigger == NULL)
        return 0;
    a->body = bigger;
    memcpy(a->body + a->body_len, data, n);
    a->body_len += n;
    a->body[a->body_len] = '\0';
    return n;
}

static size_t on_header(char *data, size_t size, size_t count, void *context)
{
    struct answer *a = context;
    size_t n = size * count;
    if (n > 13 && strncasecmp(data, "Content-Type:", 13) == 0) {
        const char *value = data + 13;
        while (*value == ' ')
            value++;
        size_t len = strcspn(value, "\r\n");
        if (len >= sizeof a->content_type)
            len = sizeof a->content_type - 1;
        memcpy(a->content_type, value, len);
        a->content_type[len] = '\0';
    }
    return n;
}

/* `method` `path` on `curl` (a handle kept between calls reuses its
 * connection); `body` may be NULL. */
static void request_on(CURL *curl, int port, const char *method, const char *path, const void *body,
                       size_t body_len, struct answer *out)
{
    char url[512];
    memset(out, 0, sizeof *out);
    snprintf(url, sizeof url, "http://127.0.0.1:%d%s", port, path);
    curl_easy_setopt(curl, CURLOPT_URL, url);
    curl_easy_setopt(curl, CURLOPT_NOSIGNAL, 1L);
    curl_easy_setopt(curl, CURLOPT_TIMEOUT, 60L);
    curl_easy_setopt(curl, CURLOPT_CONNECTTIMEOUT, 5L);
    curl_easy_setopt(curl, CURLOPT_PROXY, "");
    curl_easy_setopt(curl, CURLOPT_WRITEFUNCTION, on_body);
    curl_easy_setopt(curl, CURLOPT_WRITEDATA, out);
    curl_easy_setopt(curl, CURLOPT_HEADERFUNCTION, on_header);
    curl_easy_setopt(curl, CURLOPT_HEADERDATA, out);
    curl_easy_setopt(curl, CURLOPT_ERRORBUFFER, out->error);
    /* An upload names its type: libcurl's default (a web form) is refused. */
    struct curl_slist *headers = NULL;
    if (body != NULL) {
        headers = curl_slist_append(NULL, "Content-Type: application/octet-stream");
        curl_easy_setopt(curl, CURLOPT_CUSTOMREQUEST, method);
        curl_easy_setopt(curl, CURLOPT_POSTFIELDS, body);
        curl_easy_setopt(curl, CURLOPT_POSTFIELDSIZE_LARGE, (curl_off_t)body_len);
    } else {
        curl_easy_setopt(curl, CURLOPT_CUSTOMREQUEST, NULL);
        curl_easy_setopt(curl, CURLOPT_HTTPGET, 1L);
    }
    curl_easy_setopt(curl, CURLOPT_HTTPHEADER, headers);
    out->rc = curl_easy_perform(curl);
    curl_easy_setopt(curl, CURLOPT_HTTPHEADER, NULL);
    curl_slist_free_all(headers);
    if (out->rc == CURLE_OK)
        curl_easy_getinfo(curl, CURLINFO_RESPONSE_CODE, &out->status);
    else if (out->error[0] == '\0')
        snprintf(out->error, sizeof out->error, "%s", curl_easy_strerror(out->rc));
    curl_easy_getinfo(curl, CURLINFO_NUM_CONNECTS, &out->connects);
    if (out->body_len > 0)
        out->json = json_loadb(out->body, out->body_len, 0, NULL);
}

static void answer_free(struct answer *a)
{
    free(a->body);
    json_decref(a->json);
    memset(a, 0, sizeof *a);
}

/* Whether `a` is a whole 503 draining problem. */
static bool is_draining(const struct answer *a)
{
    const char *code = api_json_str(a->json, "code");
    return a->status == 503 && code != NULL && strcmp(code, "draining") == 0 &&
           strncmp(a->content_type, "application/problem+json", 24) == 0 &&
           api_json_num(a->json, "status") == 503;
}

static const char *describe(const struct answer *a)
{
    static _Thread_local char text[700];
    if (a->status == 0)
        snprintf(text, sizeof text, "no answer (curl %d: %s)", (int)a->rc, a->error);
    else
        snprintf(text, sizeof text, "status %ld: %.500s", a->status, a->body ? a->body : "");
    return text;
}

/* 1 when the file at `url` is in the cache with the bytes `data` and
 * `nodes` nodes, 0 when absent; a failure is recorded for anything else. */
static int file_state(const struct api_server *s, const char *url, const char *data, size_t len,
                      long nodes)
{
    struct api_response r;
    char sha[65];
    sha256_hex(data, len, sha);
    api_get(s, url, &r);
    int state = -1;
    if (r.status == 404) {
        state = 0;
    } else if (r.status == 200 && api_json_str(r.json, "sha256") != NULL &&
               strcmp(api_json_str(r.json, "sha256"), sha) == 0 &&
               api_json_num(r.json, "nodes") == (double)nodes) {
        state = 1;
    } else {
        harness_fail(__FILE__, __LINE__, "GET %s: neither absent nor whole: %s", url,
                     api_describe(&r));
    }
    api_response_free(&r);
    return state;
}

/* ---- tests: a write that outlasts the drain ---- */

struct upload {
    pthread_t thread;
    int port;
    char url[128];
    char *data;
    size_t len;
    struct answer answer;
    _Atomic size_t sent;
    _Atomic bool done;
};

static int on_progress(void *context, curl_off_t down_total, curl_off_t down_now,
                       curl_off_t up_total, curl_off_t up_now)
{
    struct upload *u = context;
    (void)down_total;
    (void)down_now;
    (void)up_total;
    atomic_store(&u->sent, (size_t)up_now);
    return 0;
}

static void *upload_main(void *argument)
{
    struct upload *u = argument;
    CURL *curl = curl_easy_init();
    curl_easy_setopt(curl, CURLOPT_NOPROGRESS, 0L);
    curl_easy_setopt(curl, CURLOPT_XFERINFOFUNCTION, on_progress);
    curl_easy_setopt(curl, CURLOPT_XFERINFODATA, u);
    request_on(curl, u->port, "PUT", u->url, u->data, u->len, &u->answer);
    curl_easy_cleanup(curl);
    atomic_store(&u->done, true);
    return NULL;
}

/*
 * A write waiting for the database (another process holds its write lock,
 * as `dsond ingest` into the served cache does) when the drain time ends:
 * answered 503 draining within the drain, nothing stored. Fails before the
 * fix: the handler went on waiting for the lock past the drain, and the stop
 * closed the connection with no answer.
 */
TEST(a_write_still_waiting_when_the_drain_ends_is_answered_503_draining)
{
    struct api_server s;
    static const char *const args[] = {"--drain-seconds", "1", NULL};
    if (!api_start(&s, args))
        return;
    sqlite3 *db = NULL;
    CHECK_INT(sqlite3_open(s.db, &db), SQLITE_OK);
    CHECK_INT(sqlite3_exec(db, "BEGIN IMMEDIATE", NULL, NULL, NULL), SQLITE_OK);

    struct upload u = {.port = s.port};
    snprintf(u.url, sizeof u.url, "%s", FIGURE_URL);
    u.data = api_fixture("api_figure.dsf", &u.len);
    pthread_create(&u.thread, NULL, upload_main, &u);
    /* The request is read and its handler waits for the lock. */
    api_sleep_ms(500);
    CHECK_MSG(!atomic_load(&u.done), "the upload was answered while the lock was held: %s",
              describe(&u.answer));
    kill(s.pid, SIGTERM);
    CHECK_INT(api_server_stop_with(&s, 0, 10.0), 0);
    pthread_join(u.thread, NULL);
    CHECK_MSG(is_draining(&u.answer), "the write waiting at the drain's end: %s",
              describe(&u.answer));
    sqlite3_exec(db, "ROLLBACK", NULL, NULL, NULL);
    sqlite3_close(db);
    if (api_server_restart(&s) == 0)
        CHECK_INT(file_state(&s, FIGURE_URL, u.data, u.len, 3), 0);
    answer_free(&u.answer);
    free(u.data);
    api_server_cleanup(&s);
}

/*
 * An upload that takes seconds to parse and store, read whole before the
 * signal, with a 1 s drain: it is answered, 201 and stored whole or 503
 * draining and absent; never stored without an answer. Fails before the
 * fix: the ingest ran on past the drain, committed, and its client got an
 * empty reply.
 */
TEST(an_ingest_outlasting_the_drain_is_answered_and_stored_whole_or_not_at_all)
{
    enum { BONES = 12000 };
    struct api_server s;
    static const char *const args[] = {"--drain-seconds", "1", NULL};
    if (!api_start(&s, args))
        return;
    struct upload u = {.port = s.port};
    snprintf(u.url, sizeof u.url, "/v1/files/data/dsond/Drain/Big.dsf");
    u.data = api_big_figure("/data/dsond/Drain/Big.dsf", BONES, 1, &u.len);
    pthread_create(&u.thread, NULL, upload_main, &u);
    /* Until the whole body is sent: dsond's handler then has the request. */
    double deadline = api_now_seconds() + 30.0;
    while (atomic_load(&u.sent) < u.len && !atomic_load(&u.done) && api_now_seconds() < deadline)
        api_sleep_ms(5);
    CHECK_MSG(atomic_load(&u.sent) == u.len && !atomic_load(&u.done),
              "the upload was not in dsond's hands when the signal was to come (%zu of %zu "
              "bytes sent; %s)",
              atomic_load(&u.sent), u.len, atomic_load(&u.done) ? describe(&u.answer) : "");
    kill(s.pid, SIGTERM);
    CHECK_INT(api_server_stop_with(&s, 0, 20.0), 0);
    pthread_join(u.thread, NULL);
    bool stored = u.answer.status == 201;
    CHECK_MSG(stored || is_draining(&u.answer), "the ingest in flight at SIGTERM: %s",
              describe(&u.answer));
    printf("    the ingest was %s\n", stored                   ? "stored (201)"
                                      : is_draining(&u.answer) ? "given up (503 draining)"
                                                               : "not answered");
    if (api_server_restart(&s) == 0)
        CHECK_INT(file_state(&s, u.url, u.data, u.len, BONES + 1), stored ? 1 : 0);
    answer_free(&u.answer);
    free(u.data);
    api_server_cleanup(&s);
}

/* ---- tests: keep-alive clients under load ---- */

#define CLIENTS 64

struct client {
    pthread_t thread;
    int port;
    int index;
    _Atomic bool *signalled;
    const double *signal_time;
    double stop_by; /* monotonic: give up then */
    long answered, draining, refused_after, failed;
    long after_signal; /* requests sent after the signal */
    char first_failure[600];
};

static const char *const load_paths[] = {
    "/healthz",
    "/v1/files",
    FIGURE_URL,
    "/v1/transforms?node=%2Fdata%2Fdsond%2FTest%2FF.dsf%23B",
    "/v1/nodes?uri=%2Fdata%2Fdsond%2FTest%2FF.dsf%23A",
};

static void *client_main(void *argument)
{
    struct client *c = argument;
    CURL *curl = curl_easy_init();
    size_t paths = sizeof load_paths / sizeof load_paths[0];
    for (long i = 0; api_now_seconds() < c->stop_by; i++) {
        bool after = atomic_load(c->signalled);
        double sent_at = api_now_seconds();
        struct answer a;
        request_on(curl, c->port, "GET", load_paths[(size_t)(i + c->index) % paths], NULL, 0, &a);
        if (after)
            c->after_signal++;
        if (a.status == 200) {
            c->answered++;
        } else if (is_draining(&a)) {
            c->draining++;
        } else if (a.rc == CURLE_COULDNT_CONNECT && atomic_load(c->signalled)) {
            /* The listener is closed: the server is going, and this client stops. */
            c->refused_after++;
            answer_free(&a);
            break;
        } else {
            char when[64] = "before the signal";
            /* signal_time is written before `signalled` is set. */
            if (after)
                snprintf(when, sizeof when, "%.3f s after the signal", sent_at - *c->signal_time);
            if (c->failed++ == 0)
                snprintf(c->first_failure, sizeof c->first_failure,
                         "%s on a %s connection, sent %s", describe(&a),
                         a.connects == 0 ? "reused" : "new", when);
        }
        answer_free(&a);
    }
    curl_easy_cleanup(curl);
    return NULL;
}

/*
 * 64 clients, each on its own keep-alive connection, ask as fast as they
 * can; SIGTERM arrives among them. Every request is answered 200 or 503
 * draining, until the client finds the listener closed. Run a few times,
 * since what this catches is a race. Fails before the fix: requests on
 * connections dsond had accepted but not yet read were closed unanswered
 * (curl: "Empty reply from server").
 */
static void keep_alive_round(const char *const *args, int round)
{
    struct api_server s;
    if (!api_start(&s, args))
        return;
    size_t len = 0;
    char *figure = api_fixture("api_figure.dsf", &len);
    struct api_response r;
    api_put(&s, FIGURE_URL, figure, len, &r);
    CHECK_MSG(r.status == 201, "PUT the figure: %s", api_describe(&r));
    api_response_free(&r);
    free(figure);

    _Atomic bool signalled = false;
    double signal_time = 0;
    struct client *clients = calloc(CLIENTS, sizeof *clients);
    double stop_by = api_now_seconds() + 40.0;
    for (int i = 0; i < CLIENTS; i++) {
        clients[i] = (struct client){.port = s.port,
                                     .index = i,
                                     .signalled = &signalled,
                                     .signal_time = &signal_time,
                                     .stop_by = stop_by};
        pthread_create(&clients[i].thread, NULL, client_main, &clients[i]);
    }
    api_sleep_ms(1500);
    signal_time = api_now_seconds();
    atomic_store(&signalled, true);
    kill(s.pid, SIGTERM);
    CHECK_INT(api_server_stop_with(&s, 0, 20.0), 0);
    long answered = 0, draining = 0, refused = 0, failed = 0, after = 0;
    for (int i = 0; i < CLIENTS; i++) {
        pthread_join(clients[i].thread, NULL);
        answered += clients[i].answered;
        draining += clients[i].draining;
        refused += clients[i].refused_after;
        failed += clients[i].failed;
        after += clients[i].after_signal;
        if (clients[i].failed > 0)
            harness_fail(__FILE__, __LINE__,
                         "round %d, client %d: %ld requests unanswered; "
                         "the first: %s",
                         round, i, clients[i].failed, clients[i].first_failure);
    }
    printf("    round %d: %ld answered 200, %ld 503 draining, %ld after the signal, %ld "
           "refused once the listener closed, %ld unanswered\n",
           round, answered, draining, after, refused, failed);
    CHECK_MSG(answered > CLIENTS, "round %d: the load never got going (%ld answers)", round,
              answered);
    free(clients);
    api_server_cleanup(&s);
}

TEST(keep_alive_clients_under_load_get_an_answer_to_every_request_at_sigterm)
{
    /* With a drain delay every answer closes its connection, so clients
     * reconnect all the while and some are mid-handshake, or accepted and
     * not yet read, when the listener closes. */
    static const char *const plain[] = {"--drain-seconds", "5", NULL};
    static const char *const delayed[] = {"--drain-seconds", "5", "--drain-delay", "1", NULL};
    keep_alive_round(plain, 0);
    keep_alive_round(delayed, 1);
    keep_alive_round(delayed, 2);
}

int main(int argc, char **argv)
{
    curl_global_init(CURL_GLOBAL_DEFAULT);
    int rc = harness_main(argc, argv, "drain");
    curl_global_cleanup();
    return rc;
}
