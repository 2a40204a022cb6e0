/*
 * fuzz_http: arbitrary bytes as what a client sends, to dsond's HTTP server
 * running in this process: libmicrohttpd's request parser, then dsond's
 * checks of the request line and head (server/http.c), its router, the
 * token check and the handlers, down to core/ and a cache.
 *
 * The server starts on the first input (http_start, as `dsond serve` does,
 * on 127.0.0.1 and a port of its choosing, with a bearer token, a fresh
 * cache holding one figure, and small bounds so that inputs reach them)
 * and stops at exit. Each input goes to it on a connection of its own,
 * written whole and then shut for writing, so that a request cut short is
 * answered or closed at once rather than at a deadline. What must hold:
 *
 *   - every answer on the connection has a status line and a head;
 *   - every 4xx or 5xx answer is problem+json whose status is the answer's,
 *     with a code, unless it is one of libmicrohttpd's own HTML refusals
 *     (README, "HTTP-level refusals and slow clients": 400, 413, 414, 431,
 *     505), which no hook of libmicrohttpd 0.9.75 replaces;
 *   - every JSON answer parses;
 *   - the connection is answered or closed within 10 s, and afterwards
 *     GET /healthz answers 200.
 *
 * A violation aborts, which libFuzzer reports with the input. Inputs may
 * write to the cache (seeds of the corpus carry the token), so a crash
 * found after many inputs may need their sequence to reproduce.
 */
#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <jansson.h>
#include <netinet/in.h>
#include <poll.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "../../server/config.h"
#include "../../server/http.h"
#include "../api/raw_http.h"

#define FUZZ_TOKEN "fuzz-token-5d1e"
#define FUZZ_FIGURE                                                                                \
    "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"/data/fuzz/Fig.dsf\"},"                \
    "\"node_library\":[{\"id\":\"Fig\",\"type\":\"figure\"},{\"id\":\"hip\",\"type\":\"bone\","    \
    "\"parent\":\"#Fig\",\"center_point\":[{\"id\":\"y\",\"value\":100}]}]}"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static struct {
    bool started;
    char dir[64];
    char db[128];
    char token_file[128];
    struct config config;
    struct http_server *server;
    unsigned port;
} fuzz;

static void stop_server(void)
{
    http_stop(fuzz.server);
    config_free(&fuzz.config);
    unlink(fuzz.token_file);
    char path[200];
    const char *suffixes[] = {"", "-wal", "-shm", "-reserve"};
    for (size_t i = 0; i < sizeof suffixes / sizeof suffixes[0]; i++) {
        snprintf(path, sizeof path, "%s%s", fuzz.db, suffixes[i]);
        unlink(path);
    }
    rmdir(fuzz.dir);
}

/* Sends `len` bytes, shuts the connection for writing and reads all that
 * comes back until the server closes (at most `seconds`). */
static void exchange(const void *request, size_t len, double seconds, struct raw_exchange *out)
{
    if (raw_exchange((int)fuzz.port, request, len, seconds, RAW_SHUT_WRITE, out) != 0)
        abort(); /* the server stopped listening, or no memory */
}

/* Whether the body of one answer is the problem or JSON it must be. A body
 * compressed for an Accept-Encoding (`coded`) is judged by its type alone. */
static bool body_ok(int status, const char *type, bool coded, const char *body, size_t body_len)
{
    if (status >= 400) {
        /* libmicrohttpd's own refusals, which no hook replaces. */
        if (body_len >= 6 && strncmp(body, "<html>", 6) == 0)
            return status == 400 || status == 413 || status == 414 || status == 431 ||
                   status == 505;
        if (coded)
            return strncmp(type, "application/problem+json", 24) == 0;
        json_t *problem = json_loadb(body, body_len, 0, NULL);
        bool ok = strncmp(type, "application/problem+json", 24) == 0 &&
                  json_is_string(json_object_get(problem, "code")) &&
                  json_integer_value(json_object_get(problem, "status")) == status;
        json_decref(problem);
        return ok;
    }
    if (coded || strncmp(type, "application/json", 16) != 0 || body_len == 0)
        return true;
    json_t *value = json_loadb(body, body_len, JSON_DECODE_ANY, NULL);
    json_decref(value);
    return value != NULL;
}

/*
 * Checks every answer in the `len` bytes of `text` (pipelined requests get
 * one each); aborts on a violation.
 */
static void check_answers(const char *text, size_t len)
{
    size_t at = 0;
    while (at < len) {
        const char *answer = text + at;
        if (len - at < 12 || strncmp(answer, "HTTP/1.1 ", 9) != 0)
            abort(); /* bytes that are no answer */
        int status = atoi(answer + 9);
        if (status < 100 || status > 599)
            abort();
        const char *end = strstr(answer, "\r\n\r\n");
        if (end == NULL)
            abort(); /* a head that never ends */
        size_t head_len = (size_t)(end - answer);
        char type[128], length[32], coding[32];
        raw_head_value(answer, head_len, "Content-Type", type, sizeof type);
        raw_head_value(answer, head_len, "Content-Length", length, sizeof length);
        raw_head_value(answer, head_len, "Content-Encoding", coding, sizeof coding);
        bool coded = coding[0] != '\0' && strcasecmp(coding, "identity") != 0;
        const char *body = end + 4;
        size_t available = len - (size_t)(body - text);
        size_t body_len = length[0] != '\0' ? (size_t)strtoull(length, NULL, 10) : available;
        /* A head followed at once by another answer, or by nothing, had
         * no body: an answer to HEAD, or libmicrohttpd 0.9.75's head sent
         * twice for a Content-Length that is not a number. No body of
         * dsond's (JSON) nor of libmicrohttpd's (HTML) starts so. */
        bool head_only = body_len > 0 && (available == 0 || strncmp(body, "HTTP/1.1 ", 9) == 0);
        if (head_only) {
            at = (size_t)(body - text);
            continue;
        }
        if (body_len > available || !body_ok(status, type, coded, body, body_len))
            abort(); /* cut inside an answer, or a body that is not what it must be */
        at = (size_t)(body - text) + body_len;
    }
}

static void check_alive(void)
{
    size_t len = 0;
    char *request = raw_request("GET", "/healthz", 8, NULL, NULL, 0, false, &len);
    if (request == NULL)
        abort();
    struct raw_exchange e;
    exchange(request, len, 10.0, &e);
    free(request);
    if (strncmp(e.text, "HTTP/1.1 200", 12) != 0)
        abort();
    free(e.text);
}

static void start_once(void)
{
    if (fuzz.started)
        return;
    fuzz.started = true;
    snprintf(fuzz.dir, sizeof fuzz.dir, "%s/dsond-fuzz-http-XXXXXX",
             access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp");
    if (mkdtemp(fuzz.dir) == NULL)
        abort();
    snprintf(fuzz.db, sizeof fuzz.db, "%s/db.sqlite", fuzz.dir);
    snprintf(fuzz.token_file, sizeof fuzz.token_file, "%s/token", fuzz.dir);
    FILE *token = fopen(fuzz.token_file, "w");
    if (token == NULL || fputs(FUZZ_TOKEN "\n", token) < 0 || fclose(token) != 0)
        abort();
    char *argv[] = {"dsond",
                    "serve",
                    "--listen",
                    "127.0.0.1:0",
                    "--db",
                    fuzz.db,
                    "--threads",
                    "2",
                    "--token-file",
                    fuzz.token_file,
                    "--max-body-bytes",
                    "64K",
                    "--max-inflated-bytes",
                    "1M",
                    "--max-json-values",
                    "20000",
                    "--max-nodes-per-file",
                    "200",
                    "--max-channels-per-request",
                    "50",
                    "--header-timeout",
                    "5",
                    "--query-timeout",
                    "2",
                    NULL};
    int argc = (int)(sizeof argv / sizeof argv[0]) - 1;
    if (config_parse(&fuzz.config, argc, argv) != 0)
        abort();
    /* The server's log lines (fd 1) go nowhere; stdout (a replay's RESULT
     * line) keeps the terminal. */
    int keep = dup(STDOUT_FILENO), null = open("/dev/null", O_WRONLY | O_CLOEXEC);
    FILE *out = keep >= 0 ? fdopen(keep, "w") : NULL;
    if (out == NULL || null < 0 || dup2(null, STDOUT_FILENO) < 0)
        abort();
    close(null);
    stdout = out;
    struct err err;
    err_init(&err);
    if (http_start(&fuzz.config, &fuzz.server, &fuzz.port, &err) != 0) {
        fprintf(stderr, "fuzz_http: http_start: %s %s\n", err.code, err.detail);
        abort();
    }
    err_free(&err);
    atexit(stop_server);
    static const char target[] = "/v1/files/data/fuzz/Fig.dsf";
    static const char *const auth[] = {"Authorization: Bearer " FUZZ_TOKEN "\r\n", NULL};
    size_t len = 0;
    char *request = raw_request("PUT", target, sizeof target - 1, auth, FUZZ_FIGURE,
                                sizeof FUZZ_FIGURE - 1, true, &len);
    if (request == NULL)
        abort();
    struct raw_exchange e;
    exchange(request, len, 10.0, &e);
    free(request);
    if (strncmp(e.text, "HTTP/1.1 201", 12) != 0)
        abort();
    free(e.text);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    start_once();
    struct raw_exchange e;
    exchange(data, size, 10.0, &e);
    /* Answered and closed, or closed unanswered: never left hanging. */
    if (!e.closed)
        abort();
    check_answers(e.text, e.len);
    free(e.text);
    check_alive();
    return 0;
}
