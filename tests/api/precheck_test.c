/*
 * precheck_test: every request head of a connection is checked before
 * libmicrohttpd parses it (server/precheck.c), not only the first: on a
 * keep-alive connection, after requests with Content-Length and chunked
 * bodies, and behind pipelined requests, a head that libmicrohttpd would
 * refuse in HTML is answered problem+json, the requests before it get their
 * own answers first, in order, and bodies that look like heads are read as
 * bodies. Black-box, over plain sockets.
 */
#define _GNU_SOURCE
#include <curl/curl.h>
#include <jansson.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>

#include "../unit/harness.h"
#include "api_client.h"

#define HEALTHZ      "GET /healthz HTTP/1.1\r\nHost: localhost\r\n\r\n"
#define HEALTHZ_BODY "{\"status\":\"ok\"}\n"
#define DOC_PATH     "/data/pre/Check.dsf"

/* One answer read off a connection. */
struct answer {
    int status;
    char content_type[128];
    char code[64];
    char body[1024];
};

/* Everything the server sends until it closes (or 5 s pass). */
static size_t read_all(int fd, char *out, size_t size, bool *closed)
{
    size_t used = 0;
    *closed = false;
    for (;;) {
        struct pollfd p = {fd, POLLIN, 0};
        if (poll(&p, 1, 5000) <= 0)
            break;
        ssize_t n = read(fd, out + used, size - 1 - used);
        if (n <= 0) {
            *closed = true;
            break;
        }
        used += (size_t)n;
        if (used + 1 >= size)
            break;
    }
    out[used] = '\0';
    return used;
}

/* Reads exactly one answer (head and Content-Length body) from `fd`. */
static bool read_answer(int fd, struct answer *a)
{
    char head[4096];
    size_t used = 0;
    memset(a, 0, sizeof *a);
    while (used + 1 < sizeof head) {
        struct pollfd p = {fd, POLLIN, 0};
        if (poll(&p, 1, 5000) <= 0 || read(fd, head + used, 1) != 1)
            return false;
        used++;
        if (used >= 4 && memcmp(head + used - 4, "\r\n\r\n", 4) == 0)
            break;
    }
    head[used] = '\0';
    if (sscanf(head, "HTTP/1.%*d %d", &a->status) != 1)
        return false;
    char length[32];
    raw_head_value(head, used, "Content-Type", a->content_type, sizeof a->content_type);
    raw_head_value(head, used, "Content-Length", length, sizeof length);
    size_t body = (size_t)strtoul(length, NULL, 10), got = 0;
    if (body >= sizeof a->body)
        return false;
    while (got < body) {
        struct pollfd p = {fd, POLLIN, 0};
        ssize_t n = poll(&p, 1, 5000) > 0 ? read(fd, a->body + got, body - got) : -1;
        if (n <= 0)
            return false;
        got += (size_t)n;
    }
    json_t *json = json_loads(a->body, 0, NULL);
    snprintf(a->code, sizeof a->code, "%s",
             json_string_value(json_object_get(json, "code")) != NULL
                 ? json_string_value(json_object_get(json, "code"))
                 : "");
    json_decref(json);
    return true;
}

static void check_problem_at(const struct answer *a, int status, const char *code, const char *what,
                             const char *file, int line)
{
    json_t *json = json_loads(a->body, 0, NULL);
    struct api_problem_answer got = {a->status, a->content_type, json, a->body, NULL};
    api_check_problem_answer_at(&got, status, code, NULL, what, file, line);
    json_decref(json);
}
#define CHECK_RAW_PROBLEM(a, status, code, what)                                                   \
    check_problem_at((a), (status), (code), (what), __FILE__, __LINE__)

static void check_healthz(const struct answer *a, const char *what)
{
    CHECK_MSG(a->status == 200 && strcmp(a->body, HEALTHZ_BODY) == 0, "%s: %d %s", what, a->status,
              a->body);
}

/* After the refusal, nothing more: the server closes. */
static void check_closed(int fd, const char *what)
{
    char rest[256];
    bool closed;
    size_t n = read_all(fd, rest, sizeof rest, &closed);
    CHECK_MSG(closed && n == 0, "%s: %s after the refusal (%zu more bytes)", what,
              closed ? "closed" : "not closed", n);
}

TEST(a_bad_head_after_keep_alive_requests_is_problem_json)
{
    struct api_server s;
    struct answer a;
    if (api_server_start(&s, NULL) != 0)
        return;
    static const struct {
        const char *what, *bad;
        int status;
        const char *code;
    } cases[] = {
        {"HTTP/2.0", "GET /healthz HTTP/2.0\r\nHost: localhost\r\n\r\n", 505,
         "http-version-not-supported"},
        {"Content-Length: abc",
         "PUT /v1/files" DOC_PATH " HTTP/1.1\r\nHost: localhost\r\n"
         "Content-Length: abc\r\n\r\n",
         400, "invalid-content-length"},
        {"a header line without a colon",
         "GET /healthz HTTP/1.1\r\nHost: localhost\r\nnonsense\r\n\r\n", 400, "invalid-header"},
        {"a chunk size that is not hex",
         "PUT /v1/files" DOC_PATH " HTTP/1.1\r\nHost: localhost\r\n"
         "Transfer-Encoding: chunked\r\n\r\nzz\r\nab\r\n",
         400, "invalid-transfer-encoding"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        /* Two requests answered on the connection, then the bad one. */
        int fd = raw_connect(s.port, NULL);
        CHECK(fd >= 0);
        for (int k = 0; k < 2 && fd >= 0; k++) {
            raw_send_all(fd, HEALTHZ, strlen(HEALTHZ));
            CHECK_MSG(read_answer(fd, &a), "%s: no answer %d", cases[i].what, k);
            check_healthz(&a, cases[i].what);
        }
        raw_send_all(fd, cases[i].bad, strlen(cases[i].bad));
        CHECK_MSG(read_answer(fd, &a), "%s: no answer", cases[i].what);
        CHECK_RAW_PROBLEM(&a, cases[i].status, cases[i].code, cases[i].what);
        check_closed(fd, cases[i].what);
        close(fd);
    }
    CHECK_INT(api_server_stop(&s), 0);
    api_server_cleanup(&s);
}

TEST(pipelined_requests_before_a_bad_head_are_answered_first)
{
    struct api_server s;
    struct answer a;
    if (api_server_start(&s, NULL) != 0)
        return;
    static const char pipeline[] = HEALTHZ HEALTHZ "GET /healthz HTTP/0.9\r\n\r\n" HEALTHZ;
    int fd = raw_connect(s.port, NULL);
    CHECK(fd >= 0);
    raw_send_all(fd, pipeline, sizeof pipeline - 1);
    for (int k = 0; k < 2; k++) {
        CHECK_MSG(read_answer(fd, &a), "pipelined request %d: no answer", k);
        check_healthz(&a, "a pipelined request before the bad one");
    }
    CHECK_MSG(read_answer(fd, &a), "the bad request: no answer");
    CHECK_RAW_PROBLEM(&a, 505, "http-version-not-supported", "HTTP/0.9 behind two requests");
    check_closed(fd, "HTTP/0.9 behind two requests");
    close(fd);
    CHECK_INT(api_server_stop(&s), 0);
    api_server_cleanup(&s);
}

TEST(bodies_that_look_like_heads_are_read_as_bodies)
{
    struct api_server s;
    struct answer a;
    if (api_server_start(&s, NULL) != 0)
        return;
    int fd = raw_connect(s.port, NULL);
    CHECK(fd >= 0);
    /* A Content-Length body that reads as a bad head: dsond's answer to the
     * body (not JSON), and the connection goes on. */
    static const char fake[] = "GET / HTTP/2.0\r\nnonsense\r\n\r\n";
    char request[512];
    int n = snprintf(request, sizeof request,
                     "POST /v1/transforms HTTP/1.1\r\nHost: localhost\r\nContent-Type: "
                     "application/json\r\nContent-Length: %zu\r\n\r\n%s",
                     sizeof fake - 1, fake);
    raw_send_all(fd, request, (size_t)n);
    CHECK_MSG(read_answer(fd, &a), "a body like a head: no answer");
    CHECK_RAW_PROBLEM(&a, 400, "invalid-json", "a body like a head");
    raw_send_all(fd, HEALTHZ, strlen(HEALTHZ));
    CHECK_MSG(read_answer(fd, &a), "after a body like a head: no answer");
    check_healthz(&a, "after a body like a head");
    /* A chunked upload whose chunks hold head-like lines, with a chunk
     * extension and a trailer: stored, and the connection goes on. */
    char chunked[1024];
    static const char part1[] = "{\"file_version\":\"0.6.0.0\",\r\n\r\n\"asset_info\":{\"id\":"
                                "\"" DOC_PATH "\"},";
    static const char part2[] = "\r\n\"node_library\":[{\"id\":\"a\",\"type\":\"bone\","
                                "\"label\":\"GET / HTTP/2.0\"}]}\r\n\r\n";
    n = snprintf(chunked, sizeof chunked,
                 "PUT /v1/files" DOC_PATH " HTTP/1.1\r\nHost: localhost\r\n"
                 "Transfer-Encoding: chunked\r\n\r\n"
                 "%zx;note=1\r\n%s\r\n%zX\r\n%s\r\n0\r\nX-Trailer: t\r\n\r\n",
                 sizeof part1 - 1, part1, sizeof part2 - 1, part2);
    raw_send_all(fd, chunked, (size_t)n);
    CHECK_MSG(read_answer(fd, &a), "a chunked upload: no answer");
    CHECK_MSG(a.status == 201, "a chunked upload with head-like chunks: %d %s", a.status, a.body);
    /* And then a bad head on the same connection is still found. */
    static const char bad[] =
        "GET /healthz HTTP/1.1\r\nHost: localhost\r\nContent-Length: -1\r\n\r\n";
    raw_send_all(fd, bad, sizeof bad - 1);
    CHECK_MSG(read_answer(fd, &a), "a bad head after a chunked upload: no answer");
    CHECK_RAW_PROBLEM(&a, 400, "invalid-content-length", "a bad head after a chunked upload");
    check_closed(fd, "a bad head after a chunked upload");
    close(fd);
    CHECK_INT(api_server_stop(&s), 0);
    api_server_cleanup(&s);
}

int main(int argc, char **argv)
{
    curl_global_init(CURL_GLOBAL_DEFAULT);
    int rc = harness_main(argc, argv, "precheck");
    curl_global_cleanup();
    return rc;
}
