/*
 * http_test: dsond's HTTP layer against a real dsond, over plain sockets,
 * since what is tested here is what a well-behaved client never sends:
 * ambiguous framing, transfer codings other than chunked, HTTP versions
 * other than 1.0 and 1.1, request heads past dsond's bounds, headers and
 * bodies that come too slowly, more connections than --max-connections,
 * and one client address past --max-connections-per-ip.
 *
 * Every refusal of dsond's is application/problem+json with a stable code,
 * and closes the connection when the request's framing cannot be trusted.
 * What libmicrohttpd 0.9.75 refuses before dsond sees a request (README,
 * "HTTP-level refusals and slow clients") is pinned too, by status and
 * close: its bodies are its own HTML, which no hook of that version can
 * replace.
 *
 * After each refusal /healthz must still answer, byte for byte.
 */
#include <arpa/inet.h>
#include <errno.h>
#include <jansson.h>
#include <netinet/in.h>
#include <poll.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <unistd.h>

#include "../unit/harness.h"
#include "api_client.h"

#define FIGURE_URL "/v1/files/data/dsond/Http/F.dsf"
/* A DSON document small enough to write into a request by hand. */
#define FIGURE                                                                                     \
    "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"/data/dsond/Http/F.dsf\"},"            \
    "\"node_library\":[{\"id\":\"root\",\"type\":\"bone\"}]}"
#define HEALTHZ_ANSWER "{\"status\":\"ok\"}\n"

/* ---- raw requests ---- */

struct raw_reply {
    int status;             /* of the first status line; 0 when none arrived */
    char content_type[128]; /* of the first answer's head */
    char retry_after[32];
    char connection[32];
    char *text; /* every byte received, NUL-terminated */
    size_t len;
    const char *body; /* into text: after the first head */
    json_t *json;     /* body parsed, or NULL */
    bool closed;      /* the server closed the connection (end or reset) */
    double seconds;   /* from the last byte sent to the close (or the timeout) */
};

static void raw_reply_free(struct raw_reply *r)
{
    free(r->text);
    json_decref(r->json);
    memset(r, 0, sizeof *r);
}

static const char *raw_describe(const struct raw_reply *r)
{
    static char text[700];
    snprintf(text, sizeof text, "status %d, %s after %.2f s: %.500s", r->status,
             r->closed ? "closed" : "still open", r->seconds, r->text != NULL ? r->text : "");
    return text;
}

/* Reads until the server closes or `timeout` seconds pass, then parses the
 * first answer. */
static void raw_read_reply(int fd, double timeout, struct raw_reply *out)
{
    memset(out, 0, sizeof *out);
    double start = api_now_seconds();
    struct raw_exchange got;
    (void)raw_read(fd, timeout, 0, &got);
    out->text = got.text != NULL ? got.text : strdup("");
    out->len = got.text != NULL ? got.len : 0;
    out->closed = got.closed;
    out->seconds = api_now_seconds() - start;
    if (strncmp(out->text, "HTTP/1.", 7) == 0 && out->len >= 12)
        out->status = atoi(out->text + 9);
    const char *end = strstr(out->text, "\r\n\r\n");
    if (end != NULL) {
        size_t head_len = (size_t)(end - out->text);
        raw_head_value(out->text, head_len, "Content-Type", out->content_type,
                       sizeof out->content_type);
        raw_head_value(out->text, head_len, "Retry-After", out->retry_after,
                       sizeof out->retry_after);
        raw_head_value(out->text, head_len, "Connection", out->connection, sizeof out->connection);
        char length[32];
        raw_head_value(out->text, head_len, "Content-Length", length, sizeof length);
        out->body = end + 4;
        size_t body_len = strlen(out->body);
        if (length[0] != '\0' && (size_t)atol(length) < body_len)
            body_len = (size_t)atol(length);
        out->json = json_loadb(out->body, body_len, 0, NULL);
    }
}

/* One request on a new connection; the answer as raw_read_reply gives it. */
static void exchange(int port, const void *request, size_t len, double timeout,
                     struct raw_reply *out)
{
    int fd = raw_connect(port, NULL);
    if (fd < 0) {
        memset(out, 0, sizeof *out);
        out->text = strdup("(cannot connect)");
        return;
    }
    raw_send_all(fd, request, len);
    raw_read_reply(fd, timeout, out);
    close(fd);
}

/* A problem+json answer of `status` with `code`, and the connection closed. */
static void check_problem_at(const struct raw_reply *r, int status, const char *code,
                             const char *what, const char *file, int line)
{
    struct api_problem_answer got = {r->status, r->content_type, r->json, r->body, NULL};
    api_check_problem_answer_at(&got, status, code, NULL, what, file, line);
    if (!r->closed)
        harness_fail(file, line, "%s: the connection was left open", what);
}
#define CHECK_RAW_PROBLEM(r, status, code, what)                                                   \
    check_problem_at(r, status, code, what, __FILE__, __LINE__)

/* GET /healthz answers 200 with its one known body. */
static void check_healthz_at(int port, const char *after, const char *file, int line)
{
    static const char request[] =
        "GET /healthz HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n";
    struct raw_reply r;
    exchange(port, request, sizeof request - 1, 5.0, &r);
    if (r.status != 200 || r.body == NULL || strcmp(r.body, HEALTHZ_ANSWER) != 0)
        harness_fail(file, line, "after %s: /healthz gave %s", after, raw_describe(&r));
    raw_reply_free(&r);
}
#define CHECK_HEALTHZ(port, after) check_healthz_at(port, after, __FILE__, __LINE__)

/* A request with a head of `pad` more bytes (in one header, or in `count`
 * headers of equal size) or a target of `target_pad` more bytes. New. */
static char *padded_request(const char *path, size_t target_pad, size_t pad, size_t count,
                            size_t *len)
{
    size_t cap = strlen(path) + target_pad + pad + count * 32 + 256;
    char *text = malloc(cap), *p = text;
    p += sprintf(p, "GET %s", path);
    memset(p, 'a', target_pad);
    p += target_pad;
    p += sprintf(p, " HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n");
    for (size_t i = 0; i < count; i++) {
        p += sprintf(p, "X-Pad-%zu: ", i);
        memset(p, 'b', pad / count);
        p += pad / count;
        p += sprintf(p, "\r\n");
    }
    p += sprintf(p, "\r\n");
    *len = (size_t)(p - text);
    return text;
}

/* ---- refusals dsond makes ---- */

TEST(framing_versions_and_big_heads_are_refused_as_problems)
{
    struct api_server s;
    static const char *const args[] = {"--max-body-bytes", "1K", NULL};
    if (!api_start(&s, args))
        return;
    static const struct {
        const char *what, *request;
        int status;
        const char *code;
    } cases[] = {
        {"two different Content-Length values",
         "PUT " FIGURE_URL
         " HTTP/1.1\r\nHost: localhost\r\nContent-Length: 5\r\nContent-Length: 6\r\n\r\n"
         "hello!",
         400, "invalid-content-length"},
        {"Content-Length with chunked",
         "PUT " FIGURE_URL " HTTP/1.1\r\nHost: localhost\r\nContent-Length: 5\r\n"
         "Transfer-Encoding: chunked\r\n\r\n5\r\nhello\r\n0\r\n\r\n",
         400, "invalid-content-length"},
        {"Transfer-Encoding: gzip",
         "PUT " FIGURE_URL " HTTP/1.1\r\nHost: localhost\r\nTransfer-Encoding: gzip\r\n\r\nabc",
         400, "invalid-transfer-encoding"},
        {"chunked not last",
         "PUT " FIGURE_URL
         " HTTP/1.1\r\nHost: localhost\r\nTransfer-Encoding: chunked, gzip\r\n\r\n"
         "3\r\nabc\r\n0\r\n\r\n",
         400, "invalid-transfer-encoding"},
        {"chunked twice",
         "PUT " FIGURE_URL " HTTP/1.1\r\nHost: localhost\r\nTransfer-Encoding: chunked\r\n"
         "Transfer-Encoding: chunked\r\n\r\n3\r\nabc\r\n0\r\n\r\n",
         400, "invalid-transfer-encoding"},
        {"a coding before chunked",
         "PUT " FIGURE_URL
         " HTTP/1.1\r\nHost: localhost\r\nTransfer-Encoding: gzip, chunked\r\n\r\n"
         "3\r\nabc\r\n0\r\n\r\n",
         501, "unsupported-transfer-encoding"},
        {"HTTP/1.2", "GET /healthz HTTP/1.2\r\nHost: localhost\r\n\r\n", 505,
         "http-version-not-supported"},
        {"HTTP/1.9", "GET /v1/files HTTP/1.9\r\nHost: localhost\r\n\r\n", 505,
         "http-version-not-supported"},
        {"PUT without a length", "PUT " FIGURE_URL " HTTP/1.1\r\nHost: localhost\r\n\r\n", 411,
         "length-required"},
        {"POST /v1/files without a length", "POST /v1/files HTTP/1.1\r\nHost: localhost\r\n\r\n",
         411, "length-required"},
        {"Content-Length past --max-body-bytes",
         "PUT " FIGURE_URL " HTTP/1.1\r\nHost: localhost\r\nContent-Length: 5000\r\n\r\nabc", 413,
         "body-too-large"},
        {"a chunked body past --max-body-bytes", NULL, 413, "body-too-large"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char chunked[4096];
        const char *request = cases[i].request;
        if (request == NULL) {
            /* Three chunks of 600 bytes: over 1K only once they are in (and
             * then read whole, so the connection could go on but for the
             * Connection: close asked). */
            char *p = chunked;
            p +=
                sprintf(p, "PUT " FIGURE_URL " HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n"
                           "Transfer-Encoding: chunked\r\n\r\n");
            for (int c = 0; c < 3; c++) {
                p += sprintf(p, "258\r\n");
                memset(p, ' ', 600);
                p += 600;
                p += sprintf(p, "\r\n");
            }
            sprintf(p, "0\r\n\r\n");
            request = chunked;
        }
        struct raw_reply r;
        exchange(s.port, request, strlen(request), 5.0, &r);
        CHECK_RAW_PROBLEM(&r, cases[i].status, cases[i].code, cases[i].what);
        raw_reply_free(&r);
        CHECK_HEALTHZ(s.port, cases[i].what);
    }

    /* Heads: the target past 16 KiB, the whole head past 32 KiB (in one
     * header or in many), well inside what libmicrohttpd itself holds. */
    static const struct {
        const char *what, *path;
        size_t target_pad, pad, count;
        int status;
        const char *code;
    } heads[] = {
        {"a 20 KiB path", "/v1/files/", 20 * 1024, 0, 0, 414, "uri-too-long"},
        {"a 20 KiB query", "/v1/transforms?figure=", 20 * 1024, 0, 0, 414, "uri-too-long"},
        {"a 40 KiB header", "/healthz", 0, 40 * 1024, 1, 431, "headers-too-large"},
        {"400 headers of 100 bytes", "/healthz", 0, 40000, 400, 431, "headers-too-large"},
    };
    for (size_t i = 0; i < sizeof heads / sizeof heads[0]; i++) {
        size_t len;
        char *request =
            padded_request(heads[i].path, heads[i].target_pad, heads[i].pad, heads[i].count, &len);
        struct raw_reply r;
        exchange(s.port, request, len, 5.0, &r);
        CHECK_RAW_PROBLEM(&r, heads[i].status, heads[i].code, heads[i].what);
        raw_reply_free(&r);
        free(request);
        CHECK_HEALTHZ(s.port, heads[i].what);
    }
    /* Just inside both bounds is served. */
    size_t len;
    char *request = padded_request("/healthz?x=", 15 * 1024, 15 * 1024, 3, &len);
    struct raw_reply r;
    exchange(s.port, request, len, 5.0, &r);
    CHECK_MSG(r.status == 200, "a 15 KiB target with 15 KiB of headers: %s", raw_describe(&r));
    raw_reply_free(&r);
    free(request);

    /* The same Content-Length twice is no ambiguity (RFC 9110 8.6). */
    char twice[1024];
    snprintf(twice, sizeof twice,
             "PUT " FIGURE_URL " HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n"
             "Content-Length: %zu\r\nContent-Length: %zu\r\n\r\n%s",
             strlen(FIGURE), strlen(FIGURE), FIGURE);
    exchange(s.port, twice, strlen(twice), 5.0, &r);
    CHECK_MSG(r.status == 201, "the same Content-Length twice: %s", raw_describe(&r));
    raw_reply_free(&r);
    CHECK_INT(api_server_stop(&s), 0);
    api_server_cleanup(&s);
}

/*
 * What libmicrohttpd 0.9.75 refuses before calling dsond at all (request
 * lines it cannot parse or whose version it does not take, a first
 * Content-Length that is not a number, header lines without a colon, heads
 * past its connection memory, bad chunk sizes) it answered in HTML or
 * closed unanswered; server/precheck.c checks each head before
 * libmicrohttpd reads it, so these are problem+json now, and closed.
 */
TEST(what_libmicrohttpd_refused_itself_is_problem_json)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    static const struct {
        const char *what, *request;
        int status;
        const char *code;
    } cases[] = {
        {"a request line without a space", "GETnospace\r\n\r\n", 400, "invalid-path"},
        {"an HTTP/0.9 request line", "GET /healthz\r\n\r\n", 505, "http-version-not-supported"},
        {"HTTP/0.9 named", "GET /healthz HTTP/0.9\r\nHost: localhost\r\n\r\n", 505,
         "http-version-not-supported"},
        {"HTTP/2.0", "GET /healthz HTTP/2.0\r\nHost: localhost\r\n\r\n", 505,
         "http-version-not-supported"},
        {"Content-Length: abc",
         "PUT " FIGURE_URL " HTTP/1.1\r\nHost: localhost\r\nContent-Length: abc\r\n\r\n", 400,
         "invalid-content-length"},
        {"Content-Length past 2^64",
         "PUT " FIGURE_URL
         " HTTP/1.1\r\nHost: localhost\r\nContent-Length: 99999999999999999999\r\n\r\n",
         413, "body-too-large"},
        {"a header line without a colon",
         "GET /healthz HTTP/1.1\r\nHost: localhost\r\nnonsense\r\n\r\n", 400, "invalid-header"},
        {"a chunk size that is not hex",
         "PUT " FIGURE_URL
         " HTTP/1.1\r\nHost: localhost\r\nTransfer-Encoding: chunked\r\n\r\nzz\r\nab\r\n",
         400, "invalid-transfer-encoding"},
        {"a chunk size past 2^64",
         "PUT " FIGURE_URL " HTTP/1.1\r\nHost: localhost\r\nTransfer-Encoding: chunked\r\n\r\n"
         "10000000000000000\r\nab\r\n",
         413, "body-too-large"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        struct raw_reply r;
        exchange(s.port, cases[i].request, strlen(cases[i].request), 5.0, &r);
        CHECK_RAW_PROBLEM(&r, cases[i].status, cases[i].code, cases[i].what);
        raw_reply_free(&r);
        CHECK_HEALTHZ(s.port, cases[i].what);
    }
    static const struct {
        const char *what, *path;
        size_t target_pad, pad;
        int status;
        const char *code;
    } heads[] = {
        {"a 200 KiB header", "/healthz", 0, 200 * 1024, 431, "headers-too-large"},
        {"a 200 KiB path", "/v1/files/", 200 * 1024, 0, 414, "uri-too-long"},
    };
    for (size_t i = 0; i < sizeof heads / sizeof heads[0]; i++) {
        size_t len;
        char *request = padded_request(heads[i].path, heads[i].target_pad, heads[i].pad,
                                       heads[i].pad > 0 ? 1 : 0, &len);
        struct raw_reply r;
        exchange(s.port, request, len, 5.0, &r);
        CHECK_RAW_PROBLEM(&r, heads[i].status, heads[i].code, heads[i].what);
        raw_reply_free(&r);
        free(request);
        CHECK_HEALTHZ(s.port, heads[i].what);
    }
    CHECK_INT(api_server_stop(&s), 0);
    api_server_cleanup(&s);
}

/* ---- slow clients ---- */

TEST(slow_bodies_are_cut_with_408_and_a_steady_one_is_not)
{
    struct api_server s;
    static const char *const args[] = {"--header-timeout", "1", "--min-body-rate", "2K", NULL};
    if (!api_start(&s, args))
        return;
    /* A chunk that claims 2^64-1 bytes never ends: before, the connection
     * was held until the idle timeout and closed with no answer. */
    static const char endless[] = "PUT " FIGURE_URL " HTTP/1.1\r\nHost: localhost\r\n"
                                  "Transfer-Encoding: chunked\r\n\r\nffffffffffffffff\r\nabc";
    struct raw_reply r;
    exchange(s.port, endless, sizeof endless - 1, 5.0, &r);
    CHECK_RAW_PROBLEM(&r, 408, "body-timeout", "a chunk of 2^64-1 bytes");
    CHECK_MSG(r.seconds >= 0.9 && r.seconds <= 2.5, "cut after %.2f s, expected 1-2.5", r.seconds);
    raw_reply_free(&r);

    /* 100 bytes of a declared 100,000, then nothing: cut once the grace
     * (--header-timeout) and the bytes' share (100 / 2048 s) are spent. */
    char stalled[512];
    int n = snprintf(stalled, sizeof stalled,
                     "PUT " FIGURE_URL
                     " HTTP/1.1\r\nHost: localhost\r\nContent-Length: 100000\r\n\r\n");
    memset(stalled + n, ' ', 100);
    exchange(s.port, stalled, (size_t)n + 100, 5.0, &r);
    CHECK_RAW_PROBLEM(&r, 408, "body-timeout", "a stalled body");
    CHECK_MSG(r.seconds >= 0.9 && r.seconds <= 2.5, "cut after %.2f s, expected 1-2.5", r.seconds);
    raw_reply_free(&r);
    CHECK_HEALTHZ(s.port, "the cut bodies");

    /* 12 KiB at 4 KiB/s, for three seconds (three times the grace): the
     * average stays above 2K, so it is stored. */
    size_t body_len = 12 * 1024;
    char *body = malloc(body_len);
    memset(body, ' ', body_len);
    memcpy(body, FIGURE, strlen(FIGURE));
    int fd = raw_connect(s.port, NULL);
    char head[256];
    n = snprintf(head, sizeof head,
                 "PUT " FIGURE_URL " HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n"
                 "Content-Length: %zu\r\n\r\n",
                 body_len);
    bool sent = fd >= 0 && raw_send_all(fd, head, (size_t)n);
    for (size_t off = 0; sent && off < body_len; off += 1024) {
        if (off > 0)
            api_sleep_ms(250);
        sent = raw_send_all(fd, body + off, 1024);
    }
    raw_read_reply(fd, 5.0, &r);
    CHECK_MSG(sent && r.status == 201, "a steady 4 KiB/s body: %s", raw_describe(&r));
    raw_reply_free(&r);
    if (fd >= 0)
        close(fd);
    free(body);
    CHECK_INT(api_server_stop(&s), 0);
    api_server_cleanup(&s);
}

TEST(dribbled_headers_and_idle_keep_alive_meet_the_header_deadline)
{
    struct api_server s;
    static const char *const args[] = {"--header-timeout", "2", NULL};
    if (!api_start(&s, args))
        return;
    /* One byte every 250 ms: libmicrohttpd's idle timeout never fires on
     * that, the header deadline does, counted from the accept. */
    static const char line[] = "GET /healthz HTTP/1.1\r\nHost: localhost\r\nX-Slow: ";
    int fd = raw_connect(s.port, NULL);
    double opened = api_now_seconds();
    bool alive = fd >= 0;
    for (size_t i = 0; alive && api_now_seconds() - opened < 6.0; i++) {
        struct pollfd p = {.fd = fd, .events = POLLIN};
        if (poll(&p, 1, 250) > 0)
            break;
        alive = raw_send_all(fd, i < sizeof line - 1 ? line + i : "a", 1);
    }
    struct raw_reply r;
    raw_read_reply(fd, 3.0, &r);
    double lived = api_now_seconds() - opened;
    CHECK_RAW_PROBLEM(&r, 408, "header-timeout", "dribbled headers");
    CHECK_MSG(lived >= 1.9 && lived <= 3.3, "the dribbler lived %.2f s, expected 2-3.3", lived);
    raw_reply_free(&r);
    if (fd >= 0)
        close(fd);

    /* A keep-alive connection idle after its answer: the next request's
     * deadline runs from that answer. */
    static const char get[] = "GET /healthz HTTP/1.1\r\nHost: localhost\r\n\r\n";
    fd = raw_connect(s.port, NULL);
    raw_send_all(fd, get, sizeof get - 1);
    raw_read_reply(fd, 5.0, &r);
    CHECK_MSG(r.status == 200 && r.closed && r.seconds >= 1.9 && r.seconds <= 3.3,
              "an idle keep-alive connection: %s", raw_describe(&r));
    const char *second = strstr(r.text, "HTTP/1.1 408 ");
    CHECK_MSG(second != NULL && strstr(second, "\"code\":\"header-timeout\"") != NULL,
              "no 408 header-timeout after the idle period: %s", r.text);
    raw_reply_free(&r);
    close(fd);
    CHECK_HEALTHZ(s.port, "the dribblers");
    CHECK_INT(api_server_stop(&s), 0);
    api_server_cleanup(&s);
}

/* A slow client that reconnects as soon as it is cut, until told to stop. */
struct dribbler {
    int port;
    _Atomic bool *stop;
    int cut;              /* connections the server closed */
    int answered;         /* of those, with a 408 header-timeout problem */
    double longest;       /* the longest a connection lived */
    char unexpected[300]; /* the first other answer */
};

static void *dribble_main(void *argument)
{
    struct dribbler *d = argument;
    static const char line[] = "GET /healthz HTTP/1.1\r\nHost: localhost\r\nX-Slow: ";
    while (!atomic_load(d->stop)) {
        int fd = raw_connect(d->port, NULL);
        if (fd < 0) {
            api_sleep_ms(20);
            continue;
        }
        double opened = api_now_seconds();
        bool readable = false;
        for (size_t i = 0; !atomic_load(d->stop); i++) {
            if (!raw_send_all(fd, i < sizeof line - 1 ? line + i : "a", 1)) {
                readable = true;
                break;
            }
            struct pollfd p = {.fd = fd, .events = POLLIN};
            if (poll(&p, 1, 250) > 0) {
                readable = true;
                break;
            }
        }
        if (readable) {
            struct raw_reply r;
            raw_read_reply(fd, 2.0, &r);
            double lived = api_now_seconds() - opened;
            d->cut++;
            if (lived > d->longest)
                d->longest = lived;
            const char *code = json_string_value(json_object_get(r.json, "code"));
            if (r.status == 408 && code != NULL && strcmp(code, "header-timeout") == 0)
                d->answered++;
            else if (d->unexpected[0] == '\0')
                snprintf(d->unexpected, sizeof d->unexpected, "%s", raw_describe(&r));
            raw_reply_free(&r);
        }
        close(fd);
    }
    return NULL;
}

TEST(healthz_answers_while_slow_clients_hold_every_connection)
{
    struct api_server s;
    /* 16 connections served, 16 more accepted as overflow; 24 slow
     * clients take all 16 and half the overflow, forever reconnecting. */
    static const char *const args[] = {"--max-connections", "16", "--header-timeout", "2", NULL};
    if (!api_start(&s, args))
        return;
    enum { DRIBBLERS = 24 };
    _Atomic bool stop = false;
    struct dribbler dribblers[DRIBBLERS];
    pthread_t threads[DRIBBLERS];
    for (int i = 0; i < DRIBBLERS; i++) {
        dribblers[i] = (struct dribbler){.port = s.port, .stop = &stop};
        pthread_create(&threads[i], NULL, dribble_main, &dribblers[i]);
    }
    api_sleep_ms(300);
    double slowest = 0;
    int probes = 0, refused = 0;
    double until = api_now_seconds() + 5.0;
    while (api_now_seconds() < until) {
        static const char health[] =
            "GET /healthz HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n";
        struct raw_reply r;
        double asked = api_now_seconds();
        exchange(s.port, health, sizeof health - 1, 3.0, &r);
        double took = api_now_seconds() - asked;
        CHECK_MSG(r.status == 200 && r.body != NULL && strcmp(r.body, HEALTHZ_ANSWER) == 0,
                  "/healthz while the slow clients hold on: %s", raw_describe(&r));
        if (took > slowest)
            slowest = took;
        probes++;
        raw_reply_free(&r);
        /* Any other route, beyond --max-connections, is told to come back. */
        static const char files[] = "GET /v1/files HTTP/1.1\r\nHost: localhost\r\n\r\n";
        exchange(s.port, files, sizeof files - 1, 3.0, &r);
        if (r.status == 503) {
            CHECK_RAW_PROBLEM(&r, 503, "too-many-connections", "GET /v1/files beyond the limit");
            CHECK_STR(r.retry_after, "1");
            refused++;
        } else {
            CHECK_MSG(r.status == 200, "GET /v1/files: %s", raw_describe(&r));
        }
        raw_reply_free(&r);
        api_sleep_ms(200);
    }
    atomic_store(&stop, true);
    int cut = 0, answered = 0;
    double longest = 0;
    for (int i = 0; i < DRIBBLERS; i++) {
        pthread_join(threads[i], NULL);
        cut += dribblers[i].cut;
        answered += dribblers[i].answered;
        if (dribblers[i].longest > longest)
            longest = dribblers[i].longest;
        CHECK_MSG(dribblers[i].unexpected[0] == '\0', "a slow client got %s",
                  dribblers[i].unexpected);
    }
    printf("# %d probes, the slowest %.3f s; %d refused 503; %d slow connections cut (%d with "
           "their 408), the longest lived %.2f s\n",
           probes, slowest, refused, cut, answered, longest);
    CHECK_MSG(probes >= 10, "only %d probes in 5 s", probes);
    CHECK_MSG(slowest < 1.0, "a /healthz took %.3f s", slowest);
    CHECK_MSG(refused > 0, "no request was refused 503 beyond --max-connections");
    /* Each of the 24 is cut at least twice in 5 s (2 s, overflow 1 s). */
    CHECK_MSG(cut >= 2 * DRIBBLERS, "only %d slow connections were cut", cut);
    CHECK_MSG(answered == cut, "%d of %d cut connections got no 408", cut - answered, cut);
    CHECK_MSG(longest <= 3.3, "a slow connection lived %.2f s, past 2 s and the linger", longest);
    CHECK_HEALTHZ(s.port, "the slow clients");
    CHECK_INT(api_server_stop(&s), 0);
    api_server_cleanup(&s);
}

TEST(one_address_past_its_cap_is_closed_others_get_in)
{
    struct api_server s;
    static const char *const args[] = {"--max-connections-per-ip", "4", "--header-timeout", "30",
                                       NULL};
    if (!api_start(&s, args))
        return;
    int held[4];
    for (int i = 0; i < 4; i++)
        held[i] = raw_connect(s.port, NULL);
    api_sleep_ms(200); /* all four accepted */
    static const char health[] =
        "GET /healthz HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n";
    struct raw_reply r;
    exchange(s.port, health, sizeof health - 1, 3.0, &r);
    CHECK_MSG(r.status == 0 && r.closed && r.seconds < 1.0,
              "a fifth connection from 127.0.0.1 was not closed at once: %s", raw_describe(&r));
    raw_reply_free(&r);

    /* Another address of this machine is another client. */
    int other = raw_connect(s.port, "127.0.0.2");
    CHECK_MSG(other >= 0, "cannot connect from 127.0.0.2");
    if (other >= 0) {
        raw_send_all(other, health, sizeof health - 1);
        raw_read_reply(other, 3.0, &r);
        CHECK_MSG(r.status == 200, "from 127.0.0.2: %s", raw_describe(&r));
        raw_reply_free(&r);
        close(other);
    }

    /* One of the four goes: the address has a slot again. */
    close(held[0]);
    api_sleep_ms(300);
    CHECK_HEALTHZ(s.port, "one of four connections closed");
    for (int i = 1; i < 4; i++)
        if (held[i] >= 0)
            close(held[i]);
    CHECK_INT(api_server_stop(&s), 0);
    api_server_cleanup(&s);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "http");
}
