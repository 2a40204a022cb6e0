/*
 * api_client: black-box helpers for the API tests. They start a real dsond
 * (`serve --listen 127.0.0.1:0`) on a temporary database, talk to it with
 * libcurl and stop it with SIGTERM.
 *
 * The binary is $DSOND_BIN, or build/dsond. Every start gets its own
 * stdout/stderr log files in the server's temporary directory; stopping
 * fails the running test (harness_fail) when the server did not exit 0 or
 * when its stderr holds a sanitizer report.
 */
#ifndef DSOND_API_CLIENT_H
#define DSOND_API_CLIENT_H

#include <jansson.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stddef.h>
#include <sys/types.h>

#include "../unit/harness.h"
#include "raw_http.h"

#define API_MAX_ARGS 16

struct api_server {
    pid_t pid; /* 0 when not running */
    int port;
    int starts;               /* how many times it was started (log file suffix) */
    char dir[256];            /* temporary directory (mkdtemp) */
    char db[320];             /* dir/db.sqlite */
    char out_log[320];        /* stdout of the current run */
    char err_log[320];        /* stderr of the current run */
    char *args[API_MAX_ARGS]; /* extra serve arguments (owned copies) */
    int arg_count;
};

/*
 * Creates a temporary directory and starts dsond on a fresh database in it,
 * with `--threads 2` and `extra_args` (NULL-terminated, may be NULL), and
 * waits (at most 10 s) for its "listening" log line. Returns 0, or -1 after
 * recording a test failure.
 */
int api_server_start(struct api_server *server, const char *const *extra_args);

/* Starts the server again on the same database and arguments (it must be stopped). */
int api_server_restart(struct api_server *server);

/*
 * Sends SIGTERM and waits (at most 15 s, then SIGKILL). Records a failure
 * unless the exit status is 0 and stderr is free of sanitizer reports.
 * Returns the exit status (or 128 + signal), 0 when not running.
 */
int api_server_stop(struct api_server *server);

/* Waits at most `seconds` for process `pid` to exit, then kills it
 * (SIGKILL) and reaps it. Returns its exit status (128 + signal when
 * signalled), or -1 when it had to be killed. */
int api_wait_exit(pid_t pid, double seconds);

/* Stops the server when it still runs and removes its directory. */
void api_server_cleanup(struct api_server *server);

/* Fails the test when the current stderr log holds a sanitizer report. */
void api_server_check_stderr(const struct api_server *server);

/*
 * Sends `signal_number` (0: none, for a signal sent earlier) and waits at
 * most `seconds` for the exit, as api_server_stop does, but leaves the
 * server stopped so that the test decides what to check. Returns the exit
 * status (128 + signal when killed), or -1 after a failure when it did not
 * exit in time (it is then killed).
 */
int api_server_stop_with(struct api_server *server, int signal_number, double seconds);

/* A new directory $TMPDIR/dsond-`name`-XXXXXX of the test's own (token
 * files, config runs) into `dir`; false after recording a failure. */
bool api_temp_dir(const char *name, char *dir, size_t size);
/* Writes `text` to `path`, created or emptied; records a failure when it cannot. */
void api_write_file(const char *path, const char *text);
/* Removes `dir` and all in it, unless DSOND_API_KEEP is set. */
void api_remove_dir(const char *dir);

/* The "Name: 123 kB" line `name` (VmHWM, VmRSS, VmSize) of /proc/`pid`/status,
 * in kB; -1 when absent. */
long api_proc_status_kb(pid_t pid, const char *name);
/* Whether process `pid` runs under AddressSanitizer (libasan is mapped),
 * which reserves terabytes of address space and keeps freed blocks. */
bool api_runs_under_asan(pid_t pid);

/*
 * The log lines (JSON objects) of the current run that have msg == `msg`
 * and, when `request_id` is not NULL, that request id; new array. The log
 * is read a few times for up to 2 s when nothing matches yet, because the
 * server writes a request's line after the answer has left.
 */
json_t *api_log_lines(const struct api_server *server, const char *msg, const char *request_id);
/* Records a failure unless every line of the stdout log is a JSON object
 * with ts, level and msg, and there is one at least. */
void api_check_log_is_json(const struct api_server *server);

struct api_response {
    long status; /* HTTP status; 0 when the request failed */
    char content_type[128];
    char request_id[128];
    char allow[128];
    bool has_request_id;
    bool has_allow;
    char *body; /* NUL-terminated, may be empty */
    size_t body_len;
    json_t *json;    /* body parsed with json_loadb, or NULL */
    char error[256]; /* curl's error text when status is 0 */
    char *headers;   /* the final answer's header lines as received, or NULL */
    size_t headers_len;
};

/*
 * One request. `path` is sent as is (already percent-encoded, with any
 * query string). `body` may be NULL; `headers` is a NULL-terminated list of
 * "Name: value" lines (may be NULL). Returns 0 when an HTTP answer arrived.
 */
int api_request(const struct api_server *server, const char *method, const char *path,
                const void *body, size_t body_len, const char *const *headers,
                struct api_response *out);

/* A body sent slowly: `chunk` bytes a read, `delay_ms` before each read
 * after the first; `sent` counts the bytes handed to libcurl (another
 * thread may watch it). */
struct api_slow_body {
    const char *data;
    size_t len;
    size_t chunk;
    long delay_ms;
    _Atomic size_t sent;
};

/* api_request with the body read from `body` (borrowed; its `sent` is
 * updated), sent with Content-Length. Returns 0 when an HTTP answer arrived. */
int api_request_slow(const struct api_server *server, const char *method, const char *path,
                     struct api_slow_body *body, const char *const *headers,
                     struct api_response *out);

void api_response_free(struct api_response *response);

/* The value of the answer's header `name` (case-insensitive; the first of
 * several) into `out`, trimmed; false when it has none. */
bool api_response_header(const struct api_response *response, const char *name, char *out,
                         size_t size);

/* Shorthands. */
int api_get(const struct api_server *server, const char *path, struct api_response *out);
int api_put(const struct api_server *server, const char *path, const void *body, size_t len,
            struct api_response *out);
int api_post(const struct api_server *server, const char *path, const void *body, size_t len,
             struct api_response *out);
int api_delete(const struct api_server *server, const char *path, struct api_response *out);
/* POST `text` (a NUL-terminated JSON text). */
int api_post_text(const struct api_server *server, const char *path, const char *text,
                  struct api_response *out);
/* POST json_dumps(value) (value borrowed). */
int api_post_json(const struct api_server *server, const char *path, const json_t *value,
                  struct api_response *out);

/* The dsond binary under test: $DSOND_BIN, or build/dsond. */
const char *api_dsond_bin(void);
/* CLOCK_MONOTONIC in seconds. */
double api_now_seconds(void);
/* Sleeps `ms` milliseconds, resuming after signals. */
void api_sleep_ms(long ms);

/* Percent-encodes `text` for a query string (curl_easy_escape); caller frees with free(). */
char *api_escape(const char *text);

/* Compresses `data` with zlib: windowBits 31 = gzip, 15 = zlib. New buffer (free). */
unsigned char *api_deflate(const void *data, size_t len, int window_bits, size_t *out_len);

/* JSON helpers that never crash on a missing member. */
const char *api_json_str(const json_t *object, const char *key); /* NULL unless a string */
double api_json_num(const json_t *object, const char *key);      /* NAN unless a number */
double api_json_at(const json_t *array, size_t index);           /* NAN unless a number */
/* Follows a '.'-separated path of object keys ("channels.center_point.x.base"). */
json_t *api_json_path(const json_t *root, const char *path);

/* A readable summary of a response for failure messages (static buffer). */
const char *api_describe(const struct api_response *response);

/* ---- shared by the test programs ---- */

/* Starts `server` (api_server_start); on failure cleans it up. Whether it runs. */
bool api_start(struct api_server *server, const char *const *args);

/* The bytes of tests/fixtures/`name` (or $DSOND_FIXTURES/`name`), NUL-terminated
 * (new), or NULL after recording a failure; *len gets their count. */
char *api_fixture(const char *name, size_t *len);
/* That fixture parsed (new), or NULL after recording a failure. */
json_t *api_fixture_json(const char *name);

/* A figure at content path `path` (its root "Big") with `bones` bones in a
 * binary tree, each with a clamped rotation and about 1.2 KB of extra data
 * (`salt` changes those bytes): megabytes that take the server a while to
 * parse and store. New text (free), *len its length; NULL when out of
 * memory. */
char *api_big_figure(const char *path, int bones, int salt, size_t *len);

/* `value` as compact JSON with sorted keys and 17 digits (new): comparable text. */
char *api_dump(const json_t *value);

/* A problem answer as a client read it: libcurl (api_request) or a raw socket. */
struct api_problem_answer {
    long status;              /* 0 when no answer arrived */
    const char *content_type; /* may be NULL */
    const json_t *json;       /* the body parsed, or NULL */
    const char *body;         /* the body's text for messages, or NULL */
    const char *request_id;   /* the X-Request-ID header; NULL: not compared */
};

/* Records failures at file:line (prefixed `what`, or the code when NULL)
 * unless `got` is a problem: `status`, problem+json, a "status" member of
 * `status`, the stable `code`, a detail, a type naming the code, the
 * offending `field` when `field` is not NULL, and, unless got->request_id is
 * NULL, a request_id equal to it. */
void api_check_problem_answer_at(const struct api_problem_answer *got, long status,
                                 const char *code, const char *field, const char *what,
                                 const char *file, int line);
/* The same for an api_request answer, whose request id is always compared. */
void api_check_problem_at(const struct api_response *r, long status, const char *code,
                          const char *field, const char *what, const char *file, int line);
/* Records a failure unless `r` is a `status` answer of a JSON object. */
void api_check_ok_at(const struct api_response *r, long status, const char *file, int line);

#define CHECK_STATUS(r, expected)                                                                  \
    CHECK_MSG((r).status == (expected), "%s: expected status %d, got %s", #r, (int)(expected),     \
              api_describe(&(r)))
#define CHECK_PROBLEM(r, status, code)                                                             \
    api_check_problem_at(&(r), (status), (code), NULL, NULL, __FILE__, __LINE__)
#define CHECK_PROBLEM_FIELD(r, status, code, field)                                                \
    api_check_problem_at(&(r), (status), (code), (field), NULL, __FILE__, __LINE__)
#define CHECK_OK(r, status) api_check_ok_at(&(r), status, __FILE__, __LINE__)

#endif
