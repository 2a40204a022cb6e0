/*
 * http: libmicrohttpd glue. One struct http_request per request, created on
 * the first callback (headers only), fed the body in chunks within the
 * limit, dispatched on the last callback, freed in the completion callback.
 *
 * What every request goes through lives here too, driven by the route
 * table's flags: the bearer token of writes, ETags and If-None-Match of the
 * answers that have them, the request counters of /metrics, the in-flight
 * count that a graceful stop waits for, and one log line per request; and
 * what browsers and clients negotiate: Host and Origin (access.c), OPTIONS
 * and CORS headers, Accept, the coding of answers (negotiate.c, compress.c)
 * and the type and coding of write bodies.
 *
 * So do the HTTP-level refusals. libmicrohttpd 0.9.75 answers malformed
 * requests itself, with HTML bodies and no hook to replace them, so what
 * dsond can see first it refuses first, as problem+json, in the handler's
 * first call: versions other than 1.0 and 1.1, framing that is ambiguous or
 * not chunked, request targets and heads past dsond's bounds (which sit well
 * inside the connection memory, so that libmicrohttpd's own 414 and 431
 * only meet requests far beyond them). Deadlines for slow clients, and the
 * overflow beyond --max-connections, are conns.c's; what they need from
 * libmicrohttpd (a start and an end per connection, the request line) is
 * wired here.
 *
 * And so does waiting. libmicrohttpd serves every connection of a worker
 * thread from that thread, so a handler that waited (a long poll of the
 * change feed, a snapshot being copied) would stall all of them: such a
 * request is parked instead (api_reply_park), its connection suspended
 * (MHD_ALLOW_SUSPEND_RESUME), and one waker thread resumes it at its
 * deadline or at a change, when its handler runs again. A read-only server
 * following a writer swaps its cache file under running requests: each
 * request stays on the file it started on (workers_refresh_reader, active[]).
 *
 * What is not HTTP lives beside it: the cache connections (workers.c), the
 * background scan (scan_job.c), and each route's answer (api_*.c, /metrics
 * too), which reach the server only through struct api_services (api.h).
 */
#include "http.h"

#include <arpa/inet.h>
#include <ctype.h>
#include <errno.h>
#include <fcntl.h>
#include <linux/filter.h>
#include <microhttpd.h>
#include <netdb.h>
#include <netinet/in.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <time.h>
#include <unistd.h>

#include "access.h"
#include "api.h"
#include "api_bundles.h"
#include "api_changes.h"
#include "api_files.h"
#include "api_health.h"
#include "api_metrics.h"
#include "api_modifiers.h"
#include "api_nodes.h"
#include "api_scan.h"
#include "api_snapshot.h"
#include "api_transforms.h"
#include "api_ui.h"
#include "compress.h"
#include "conns.h"
#include "follow.h"
#include "log.h"
#include "metrics.h"
#include "negotiate.h"
#include "precheck.h"
#include "roots.h"
#include "scan_job.h"
#include "sha256.h"
#include "stop.h"
#include "workers.h"

/* MHD's per-connection pool: headers plus one upload chunk. MHD reads
 * the head into half of it at first and grows into the rest, so heads up
 * to about 100 KiB fit; beyond, MHD answers 414 or 431 itself, in HTML. */
#define HTTP_CONNECTION_MEMORY (128 * 1024)
#define HTTP_REQUEST_ID_MAX    64
/* Seconds an overflow connection (beyond --max-connections) gets for its
 * request line and headers: a real client sends them at once, and each
 * overflow slot a slow client holds is one a health probe cannot have. */
#define HTTP_OVERFLOW_HEADER_SECONDS 1u
/* Connections accepted beyond --max-connections to be answered 503 (and
 * GET /healthz 200) rather than left in the listen queue: an eighth more,
 * at least 16. */
#define HTTP_OVERFLOW_SLOTS(max) ((max) / 8 > 16 ? (max) / 8 : 16u)
/* Answers shorter than this go uncompressed whatever the client accepts:
 * a gzip header and trailer are 18 bytes, and below a kilobyte a
 * compressed answer still takes one packet. */
#define HTTP_COMPRESS_MIN_BYTES 1024
/* At a graceful stop, a connection accepted less than this long ago that
 * has not sent its request yet is waited for: its client is sending it. */
#define HTTP_FRESH_SECONDS 1.0
/* Milliseconds between refusing new handshakes and closing the listener:
 * the handshakes under way complete and are accepted, rather than reset
 * with their requests unanswered when the listener closes. */
#define HTTP_QUIESCE_SETTLE_MS 100

typedef void (*route_handler)(const struct api_request *, struct api_reply *);

enum route_match { ROUTE_EXACT, ROUTE_PREFIX };

enum route_flags {
    ROUTE_WRITE = 1 << 0,   /* changes the cache: needs the bearer token when one is set */
    ROUTE_ETAG = 1 << 1,    /* 200 answers carry an ETag; If-None-Match can make them 304 */
    ROUTE_INGEST = 1 << 2,  /* an upload: counted and logged as an ingest */
    ROUTE_METRICS = 1 << 3, /* the Prometheus text format; answered even once cut */
    ROUTE_BUNDLE = 1 << 4,  /* an upload of many files: needs a length, logged per file */
};

struct route {
    const char *pattern; /* exact path, or a prefix ending in '/' */
    enum route_match match;
    const char *method;
    route_handler handler; /* NULL for a streamed body */
    const char *name;      /* route template for logs and metrics */
    unsigned flags;
    const struct api_stream *stream; /* takes the body as it arrives (handler NULL) */
};

static const struct route routes[] = {
    {"/", ROUTE_EXACT, "GET", api_ui_index, "/", 0},
    {"/healthz", ROUTE_EXACT, "GET", api_health_live, "/healthz", 0},
    {"/readyz", ROUTE_EXACT, "GET", api_health_ready, "/readyz", 0},
    {"/metrics", ROUTE_EXACT, "GET", api_metrics_get, "/metrics", ROUTE_METRICS},
    {"/v1/files", ROUTE_EXACT, "GET", api_files_list, "/v1/files", 0},
    {"/v1/files", ROUTE_EXACT, "POST", NULL, "/v1/files", ROUTE_WRITE | ROUTE_INGEST,
     &api_files_upload},
    {"/v1/files/", ROUTE_PREFIX, "GET", api_files_get, "/v1/files/{path}", ROUTE_ETAG},
    {"/v1/files/", ROUTE_PREFIX, "PUT", NULL, "/v1/files/{path}", ROUTE_WRITE | ROUTE_INGEST,
     &api_files_upload},
    {"/v1/files/", ROUTE_PREFIX, "DELETE", api_files_delete, "/v1/files/{path}", ROUTE_WRITE},
    {"/v1/unresolved", ROUTE_EXACT, "GET", api_files_unresolved, "/v1/unresolved", 0},
    {"/v1/nodes", ROUTE_EXACT, "GET", api_nodes_get, "/v1/nodes", ROUTE_ETAG},
    {"/v1/modifiers", ROUTE_EXACT, "GET", api_modifiers_get, "/v1/modifiers", ROUTE_ETAG},
    {"/v1/scan", ROUTE_EXACT, "GET", api_scan_status, "/v1/scan", 0},
    {"/v1/scan", ROUTE_EXACT, "POST", api_scan_start, "/v1/scan", ROUTE_WRITE},
    {"/v1/transforms", ROUTE_EXACT, "GET", api_transforms_get, "/v1/transforms", ROUTE_ETAG},
    {"/v1/transforms", ROUTE_EXACT, "POST", api_transforms_post, "/v1/transforms", ROUTE_ETAG},
    {"/v1/changes", ROUTE_EXACT, "GET", api_changes_get, "/v1/changes", 0},
    {"/v1/snapshot", ROUTE_EXACT, "GET", api_snapshot_get, "/v1/snapshot", 0},
    {"/v1/bundles", ROUTE_EXACT, "POST", api_bundles_post, "/v1/bundles",
     ROUTE_WRITE | ROUTE_BUNDLE},
    {"/v1/transforms.svg", ROUTE_EXACT, "GET", api_transforms_svg, "/v1/transforms.svg",
     ROUTE_ETAG},
};

#define ROUTE_COUNT (sizeof routes / sizeof routes[0])

struct http_server {
    struct MHD_Daemon *daemon;
    const struct config *config;
    struct conns *conns;     /* every connection's deadline (conns.c) */
    struct access *access;   /* Host, Origin and CORS (access.c) */
    struct workers *workers; /* the writer and the readers (workers.c) */
    struct roots *roots;
    struct scan_job *scan;        /* the background scan (scan_job.c) */
    struct api_services services; /* what handlers get of the above */
    /* Operations. */
    struct metrics *metrics;
    double start_time;      /* Unix seconds */
    _Atomic long in_flight; /* requests between first callback and completion */
    _Atomic bool draining;  /* a stop signal arrived */
    _Atomic bool cut;       /* the drain time ran out: what is left gives up */
    int quiesced_fd;        /* the listening socket after MHD_quiesce_daemon, or -1 */
    bool has_token;
    unsigned char token_digest[32]; /* SHA-256 of the token */
    /*
     * Parked requests (long polls of the change feed, snapshots being
     * copied): their connections are suspended, so that they hold no worker
     * thread, in a list the waker thread resumes them from, at their
     * deadline or at a change. change_mark counts changes; a request that
     * saw another mark than the current one is not parked but asked again.
     */
    pthread_mutex_t park_lock;
    pthread_cond_t park_cond;
    struct http_request *parked;
    size_t parked_count;
    bool park_closed; /* http_stop began: nothing more parks */
    pthread_t waker;
    bool waker_started;
    _Atomic unsigned long change_mark;
    unsigned long watcher_generation; /* the waker's look at writes by other processes */
    long long watcher_version;
    bool watcher_known;
    _Atomic unsigned change_waiters;
    _Atomic unsigned snapshots;
    _Atomic bool shutting_down;
    /* Replicas: active[g & 1] counts the requests running on the cache
     * file generation g (workers_generation). */
    _Atomic long active[2];
    struct follow *follow;
};

/* What on_request_line found wrong with a request's URL, answered before routing. */
struct url_problem {
    bool found;
    char detail[200];
    char field[160]; /* the query argument's name, or the URL (path) as sent */
};

/*
 * One request, from its request line (the URI log callback, which is the
 * first thing libmicrohttpd tells) to its completion callback. The access
 * handler's first call, with the headers, is `head_done`.
 */
struct http_request {
    char request_id[HTTP_REQUEST_ID_MAX + 1];
    struct conn *conn;      /* its connection's deadlines (NULL when untracked) */
    char target[201];       /* the request target as sent, cut to 200 bytes, for logs */
    size_t target_len;      /* its whole length */
    bool head_done;         /* the handler's first call happened */
    uintptr_t raw_uri_end;  /* where the request line's copy of the URL ended (its NUL) */
    struct url_problem url; /* what scan_url found */
    bool in_flight;         /* counted in server->in_flight */
    bool body_expected;     /* the connection's body deadline runs */
    bool must_close;        /* the answer carries Connection: close */
    const struct route *route;
    const char *route_name;
    char *path;
    char method[16];
    struct timespec started;
    unsigned char *body;
    size_t body_len, body_capacity;
    size_t bytes_received; /* body bytes that arrived, kept or not */
    /* A streamed body (route->stream): the handler's state, and its reply
     * once open or feed refused the body. */
    void *stream_state;
    bool stream_opened, stream_refused;
    struct api_reply stream_reply;
    bool too_large;
    bool answered;
    bool authorized;       /* got past the token check (always, for reads) */
    char *accept_encoding; /* every Accept-Encoding line joined, or NULL */
    const char *origin;    /* the Origin to answer with CORS headers, or NULL (MHD's copy) */
    bool options;          /* an OPTIONS request, answered with `allowed` after its body */
    char allowed[64];
    enum access_origin from;
    unsigned status;
    size_t bytes_out;
    /* Parking (see struct http_server). */
    struct MHD_Connection *connection;
    struct http_request *park_next;
    bool parked;             /* in the list, its connection suspended */
    bool park_due;           /* resumed because its deadline passed */
    double park_deadline;    /* monotonic seconds */
    unsigned parks;          /* how many times it was parked */
    unsigned long mark_seen; /* change_mark when its handler last looked */
    void *state;             /* the handler's (api_request.state) */
    void (*state_free)(void *);
    int generation_slot; /* active[] it counts in, or -1 */
};

static double seconds_since(const struct timespec *start)
{
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)(now.tv_sec - start->tv_sec) + (double)(now.tv_nsec - start->tv_nsec) / 1e9;
}

/* ---- parked requests ---------------------------------------------------- */

static double monotonic_seconds(void)
{
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)now.tv_sec + (double)now.tv_nsec / 1e9;
}

/* Takes `req` out of the list and resumes its connection; park_lock held. */
static void unpark_locked(struct http_server *server, struct http_request *req, bool due)
{
    for (struct http_request **at = &server->parked; *at != NULL; at = &(*at)->park_next) {
        if (*at != req)
            continue;
        *at = req->park_next;
        break;
    }
    req->park_next = NULL;
    req->parked = false;
    req->park_due = due;
    server->parked_count--;
    MHD_resume_connection(req->connection);
}

static void unpark_all_locked(struct http_server *server)
{
    while (server->parked != NULL)
        unpark_locked(server, server->parked, false);
}

/* A change that long polls wait for: a write committed, the cache file was
 * swapped, another process wrote, or the server stops. */
static void notify_change(struct http_server *server)
{
    atomic_fetch_add(&server->change_mark, 1);
    pthread_mutex_lock(&server->park_lock);
    unpark_all_locked(server);
    pthread_mutex_unlock(&server->park_lock);
}

/*
 * Parks `req` for `seconds`: 1 when its connection is suspended, 0 when a
 * change came since its handler looked (ask it again), -1 when the server
 * stops (answer now). A suspended connection holds no thread; MHD calls
 * the handler again once it is resumed.
 */
static int park(struct http_server *server, struct MHD_Connection *connection,
                struct http_request *req, double seconds)
{
    int rc = 1;
    pthread_mutex_lock(&server->park_lock);
    if (server->park_closed) {
        rc = -1;
    } else if (atomic_load(&server->change_mark) != req->mark_seen) {
        rc = 0;
    } else {
        MHD_suspend_connection(connection);
        /* A parked request builds nothing: a swap need not wait for it, and
         * it counts again, on the file served then, once it is resumed. */
        if (req->generation_slot >= 0)
            atomic_fetch_sub(&server->active[req->generation_slot], 1);
        req->generation_slot = -1;
        req->connection = connection;
        req->parked = true;
        req->park_due = false;
        req->park_deadline = monotonic_seconds() + seconds;
        req->park_next = server->parked;
        server->parked = req;
        server->parked_count++;
        req->parks++;
        pthread_cond_signal(&server->park_cond);
    }
    pthread_mutex_unlock(&server->park_lock);
    return rc;
}

/*
 * Whether another process wrote the cache since the last look: the writer
 * connection's data_version moves with every commit of another connection
 * (nothing of this server writes through another one), as
 * workers.c reads it for the rigs. Asked without waiting for
 * the writer: when a write holds it, the next look asks again. Called by
 * the waker without park_lock. No connection of its own: one held open
 * beside the writer would keep SQLite's write-ahead log from being reset,
 * which a full disk cannot afford.
 */
static bool outside_change(struct http_server *server)
{
    unsigned long generation = workers_generation(server->workers);
    if (server->watcher_generation != generation) {
        server->watcher_generation = generation; /* a new writer connection: a new count */
        server->watcher_known = false;
    }
    long long version = 0;
    if (workers_writer_version(server->workers, &version) != 0)
        return false;
    bool changed = server->watcher_known && version != server->watcher_version;
    server->watcher_version = version;
    server->watcher_known = true;
    return changed;
}

/* Seconds between looks for writes by other processes while requests are parked. */
#define HTTP_WATCH_SECONDS 1.0

/* The waker: resumes parked requests at their deadlines, and all of them
 * when another process has written the cache. */
static void *waker_main(void *argument)
{
    struct http_server *server = argument;
    double last_watch = 0;
    /* The baseline, so that a write between a first poll's read and the
     * first look counts. */
    outside_change(server);
    pthread_mutex_lock(&server->park_lock);
    while (!server->park_closed) {
        double now = monotonic_seconds(), next = now + HTTP_WATCH_SECONDS;
        for (struct http_request *req = server->parked, *after; req != NULL; req = after) {
            after = req->park_next;
            if (req->park_deadline <= now)
                unpark_locked(server, req, true);
            else if (req->park_deadline < next)
                next = req->park_deadline;
        }
        if (server->parked_count > 0 && now - last_watch >= HTTP_WATCH_SECONDS) {
            last_watch = now;
            pthread_mutex_unlock(&server->park_lock);
            bool changed = outside_change(server);
            if (changed)
                atomic_fetch_add(&server->change_mark, 1);
            pthread_mutex_lock(&server->park_lock);
            if (changed)
                unpark_all_locked(server);
            continue;
        }
        struct timespec until;
        clock_gettime(CLOCK_MONOTONIC, &until);
        double wait = next - now;
        if (wait < 0.001)
            wait = 0.001;
        until.tv_sec += (time_t)wait;
        until.tv_nsec += (long)((wait - (double)(time_t)wait) * 1e9);
        if (until.tv_nsec >= 1000000000L) {
            until.tv_sec++;
            until.tv_nsec -= 1000000000L;
        }
        pthread_cond_timedwait(&server->park_cond, &server->park_lock, &until);
    }
    pthread_mutex_unlock(&server->park_lock);
    return NULL;
}

static bool request_id_is_sane(const char *id)
{
    size_t len = strlen(id);
    if (len == 0 || len > HTTP_REQUEST_ID_MAX)
        return false;
    for (const char *p = id; *p; p++) {
        char c = *p;
        if (!((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
              c == '.' || c == '_' || c == '-'))
            return false;
    }
    return true;
}

/* Request ids: 64 random bits drawn once per process, then a counter.
 * Uniqueness, not secrecy, is what a request id needs, and reading
 * /dev/urandom for each request cost three system calls a request. */
static pthread_once_t request_id_once = PTHREAD_ONCE_INIT;
static uint64_t request_id_prefix;
static _Atomic uint64_t request_id_counter;

static void draw_request_id_prefix(void)
{
    unsigned char bytes[8];
    int fd = open("/dev/urandom", O_RDONLY | O_CLOEXEC);
    ssize_t got = fd >= 0 ? read(fd, bytes, sizeof bytes) : -1;
    if (fd >= 0)
        close(fd);
    uint64_t prefix = 0;
    if (got == (ssize_t)sizeof bytes) {
        memcpy(&prefix, bytes, sizeof prefix);
    } else {
        struct timespec now;
        clock_gettime(CLOCK_REALTIME, &now);
        prefix = ((uint64_t)now.tv_nsec ^ ((uint64_t)now.tv_sec << 20) ^ (uint64_t)getpid()) *
                 6364136223846793005ull;
    }
    request_id_prefix = prefix;
}

static void make_request_id(char out[HTTP_REQUEST_ID_MAX + 1])
{
    static const char hex[] = "0123456789abcdef";
    pthread_once(&request_id_once, draw_request_id_prefix);
    /* The counter is mixed so that consecutive ids do not look alike
     * (a bijection of 64 bits: ids stay unique). */
    uint64_t n = atomic_fetch_add_explicit(&request_id_counter, 1, memory_order_relaxed);
    n += 0x9e3779b97f4a7c15ull; /* so that the first id is not all zeros */
    n ^= n >> 31;
    n *= 0x7fb5d329728ea185ull;
    n ^= n >> 27;
    uint64_t halves[2] = {request_id_prefix, n};
    for (int h = 0; h < 2; h++)
        for (int i = 0; i < 16; i++)
            out[h * 16 + i] = hex[(halves[h] >> (60 - 4 * i)) & 15];
    out[32] = '\0';
}

/* Logs an upload's outcome: what was stored, or why it was refused. */
static void log_ingest(const struct http_request *req, const struct api_reply *reply)
{
    if (reply->status >= 200 && reply->status < 300) {
        const json_t *body = reply->body;
        log_event("info", "file ingested",
                  json_pack("{s:s, s:O?, s:O?, s:O?, s:O?, s:O?, s:I}", "request_id",
                            req->request_id, "path", json_object_get(body, "path"), "status",
                            json_object_get(body, "status"), "sha256",
                            json_object_get(body, "sha256"), "bytes",
                            json_object_get(body, "bytes"), "nodes", json_object_get(body, "nodes"),
                            "unresolved",
                            (json_int_t)json_array_size(json_object_get(body, "unresolved"))));
    } else {
        log_event(reply->status >= 500 ? "error" : "warn", "ingest failed",
                  json_pack("{s:s, s:s, s:i, s:O?, s:O?}", "request_id", req->request_id, "path",
                            req->path, "status", (int)reply->status, "code",
                            json_object_get(reply->body, "code"), "detail",
                            json_object_get(reply->body, "detail")));
    }
}

/* Logs a bundle's files one line each, as single uploads are, and counts them. */
static void log_bundle(struct http_server *server, const struct http_request *req,
                       const struct api_reply *reply)
{
    if (reply->status < 200 || reply->status >= 300) {
        log_event(reply->status >= 500 ? "error" : "warn", "bundle failed",
                  json_pack("{s:s, s:i, s:O?, s:O?}", "request_id", req->request_id, "status",
                            (int)reply->status, "code", json_object_get(reply->body, "code"),
                            "detail", json_object_get(reply->body, "detail")));
        return;
    }
    size_t i;
    json_t *item;
    json_array_foreach(json_object_get(reply->body, "files"), i, item)
    {
        const char *status = json_string_value(json_object_get(item, "status"));
        if (status == NULL || strcmp(status, "skipped") == 0)
            continue;
        bool stored = strcmp(status, "failed") != 0;
        log_event(stored ? "info" : "warn", stored ? "file ingested" : "ingest failed",
                  json_pack("{s:s, s:O?, s:O?, s:s, s:O?, s:O?}", "request_id", req->request_id,
                            "name", json_object_get(item, "name"), "path",
                            json_object_get(item, "path"), "status", status, "sha256",
                            json_object_get(item, "sha256"), "code",
                            json_object_get(item, "code")));
        json_t *bytes = json_object_get(item, "bytes");
        metrics_count_ingest(server->metrics, stored,
                             json_is_integer(bytes) ? (size_t)json_integer_value(bytes) : 0);
    }
    log_event("info", "bundle ingested",
              json_pack("{s:s, s:O?, s:O?, s:O?, s:O?, s:O?, s:O?}", "request_id", req->request_id,
                        "format", json_object_get(reply->body, "format"), "created",
                        json_object_get(reply->body, "created"), "replaced",
                        json_object_get(reply->body, "replaced"), "unchanged",
                        json_object_get(reply->body, "unchanged"), "failed",
                        json_object_get(reply->body, "failed"), "skipped",
                        json_object_get(reply->body, "skipped")));
}

/* An extra response header, or {NULL, NULL}. */
struct extra_header {
    const char *name;
    const char *value;
};

/* Every value of request header `name`, joined with ", " as RFC 9110
 * allows for lists (new), or NULL when there is none or no memory. */

/*
 * What every answer carries: its request id, no-cache, Vary (the coding of
 * any answer depends on Accept-Encoding, and with --cors-origin its headers
 * on Origin), CORS headers for a listed origin, and Connection: close while
 * draining or after a refused framing.
 */
static void add_common_headers(struct MHD_Response *response, struct http_server *server,
                               const struct http_request *req)
{
    MHD_add_response_header(response, "X-Request-ID", req->request_id);
    MHD_add_response_header(response, MHD_HTTP_HEADER_CACHE_CONTROL, "no-cache");
    bool cors = access_has_cors(server->access);
    /* GET / answers the page or the JSON index by Accept. */
    bool by_accept = req->route != NULL && req->route->handler == api_ui_index;
    MHD_add_response_header(
        response, MHD_HTTP_HEADER_VARY,
        by_accept ? (cors ? "Accept, Accept-Encoding, Origin" : "Accept, Accept-Encoding")
                  : (cors ? "Accept-Encoding, Origin" : "Accept-Encoding"));
    if (req->origin != NULL) {
        MHD_add_response_header(response, MHD_HTTP_HEADER_ACCESS_CONTROL_ALLOW_ORIGIN, req->origin);
        MHD_add_response_header(response, "Access-Control-Expose-Headers", ACCESS_EXPOSE_HEADERS);
    }
    /* While draining, keep-alive clients are told to go elsewhere; after
     * a refused framing nothing more can be read from the connection. */
    if (atomic_load(&server->draining) || req->must_close)
        MHD_add_response_header(response, MHD_HTTP_HEADER_CONNECTION, "close");
}

/*
 * `*text` (owned, `*len` bytes) in the content coding the request accepts:
 * replaced by its compressed bytes, and the coding returned, when the
 * client takes gzip or deflate and the text is long enough; else left as
 * it is (also when memory runs out) and identity returned.
 */
static enum negotiate_coding choose_coding(const struct http_request *req, size_t len)
{
    enum negotiate_coding coding =
        negotiate_coding(req->accept_encoding, len >= HTTP_COMPRESS_MIN_BYTES);
    /* NONE was refused 406 before the request ran; an answer that is
     * sent anyway (a refusal) goes as it is. */
    return coding == NEGOTIATE_NONE || len == 0 ? NEGOTIATE_IDENTITY : coding;
}

static enum negotiate_coding encode_text(enum negotiate_coding coding, char **text, size_t *len)
{
    char *compressed = NULL;
    size_t compressed_len = 0;
    if (coding == NEGOTIATE_IDENTITY ||
        compress_body(coding == NEGOTIATE_GZIP, *text, *len, &compressed, &compressed_len) != 0)
        return NEGOTIATE_IDENTITY;
    free(*text);
    *text = compressed;
    *len = compressed_len;
    return coding;
}

static enum MHD_Result send_reply(struct MHD_Connection *connection, struct http_server *server,
                                  struct http_request *req, struct api_reply *reply,
                                  struct extra_header extra)
{
    char *text = NULL;
    size_t len = 0;
    unsigned status = reply->status;
    char etag[80] = "";
    char hex[65] = "";
    if (reply->is_problem && reply->body != NULL)
        json_object_set_new(reply->body, "request_id", json_string(req->request_id));
    if (req->route != NULL && (req->route->flags & ROUTE_INGEST) && req->authorized)
        log_ingest(req, reply);
    else if (req->route != NULL && (req->route->flags & ROUTE_BUNDLE) && req->authorized)
        log_bundle(server, req, reply);
    else if (req->route != NULL && (req->route->flags & ROUTE_WRITE) &&
             strcmp(req->route->method, "DELETE") == 0 && reply->status == 200)
        log_event("info", "file deleted",
                  json_pack("{s:s, s:O?, s:O?}", "request_id", req->request_id, "path",
                            json_object_get(reply->body, "path"), "nodes",
                            json_object_get(reply->body, "nodes")));
    if (reply->text != NULL) {
        text = reply->text; /* written by core, newline included */
        len = reply->text_len;
        reply->text = NULL;
    } else if (reply->body != NULL) {
        text = api_json_text(reply->body, &len);
    }
    enum negotiate_coding coding = text != NULL ? choose_coding(req, len) : NEGOTIATE_IDENTITY;
    const char *suffix = coding == NEGOTIATE_GZIP      ? "-gzip"
                         : coding == NEGOTIATE_DEFLATE ? "-deflate"
                                                       : "";
    if (text != NULL && status == 200 && !reply->is_problem && req->route != NULL &&
        (req->route->flags & ROUTE_ETAG)) {
        /* The tag is the hash of the very bytes sent (equal answers, equal
         * tags), unless core gave one: a transform answer's is the hash of
         * its inputs, which names the same bytes without hashing 100 KB.
         * Each coding is a representation of its own, with a tag of its
         * own (RFC 9110 8.8.3): the coding's name after the hash. */
        if (reply->tag[0] != '\0')
            memcpy(hex, reply->tag, sizeof hex);
        else
            sha256_hex(text, len, hex);
        (void)snprintf(etag, sizeof etag, "\"%s%s\"", hex, suffix);
        char tag[80];
        (void)snprintf(tag, sizeof tag, "%s%s", hex, suffix);
        char *if_none_match = api_connection_header(connection, MHD_HTTP_HEADER_IF_NONE_MATCH);
        bool matched = if_none_match != NULL && (negotiate_etag_is_any(if_none_match) ||
                                                 negotiate_etag_listed(if_none_match, tag, true));
        free(if_none_match);
        if (matched) {
            free(text);
            text = NULL;
            len = 0;
            status = 304;
        }
    } else if (req->route != NULL && (req->route->flags & ROUTE_WRITE) && status >= 200 &&
               status < 300 && reply->tag[0] != '\0') {
        /* A write's tag is the stored file's, what If-Match compares. */
        (void)snprintf(etag, sizeof etag, "\"%s\"", reply->tag);
    }
    if (text != NULL && coding != NEGOTIATE_IDENTITY &&
        encode_text(coding, &text, &len) == NEGOTIATE_IDENTITY) {
        /* No memory to compress: the identity representation, and its tag. */
        coding = NEGOTIATE_IDENTITY;
        if (hex[0] != '\0')
            (void)snprintf(etag, sizeof etag, "\"%s\"", hex);
    }
    struct MHD_Response *response;
    if (reply->is_file) {
        /* MHD sends it with sendfile and closes the descriptor when done. */
        response = MHD_create_response_from_fd64(reply->fd_size, reply->fd);
        if (response == NULL)
            close(reply->fd);
        reply->is_file = false;
        len = (size_t)reply->fd_size;
    } else {
        response = text != NULL
                       ? MHD_create_response_from_buffer(len, text, MHD_RESPMEM_MUST_FREE)
                       : MHD_create_response_from_buffer(0, (void *)"", MHD_RESPMEM_PERSISTENT);
    }
    if (response == NULL) {
        free(text);
        return MHD_NO;
    }
    if (reply->content_type != NULL)
        MHD_add_response_header(response, MHD_HTTP_HEADER_CONTENT_TYPE, reply->content_type);
    else if (text != NULL)
        MHD_add_response_header(response, MHD_HTTP_HEADER_CONTENT_TYPE,
                                reply->is_problem             ? "application/problem+json"
                                : reply->content_type != NULL ? reply->content_type
                                                              : "application/json");
    if (text != NULL && coding != NEGOTIATE_IDENTITY)
        MHD_add_response_header(response, MHD_HTTP_HEADER_CONTENT_ENCODING,
                                negotiate_coding_name(coding));
    for (int i = 0; i < API_REPLY_HEADERS && reply->headers[i].name != NULL; i++)
        MHD_add_response_header(response, reply->headers[i].name, reply->headers[i].value);
    if (etag[0] != '\0')
        MHD_add_response_header(response, MHD_HTTP_HEADER_ETAG, etag);
    if (reply->location != NULL && (status == 201 || status == 202))
        MHD_add_response_header(response, MHD_HTTP_HEADER_LOCATION, reply->location);
    if (extra.name != NULL)
        MHD_add_response_header(response, extra.name, extra.value);
    add_common_headers(response, server, req);
    enum MHD_Result result = MHD_queue_response(connection, status, response);
    MHD_destroy_response(response);
    req->answered = true;
    req->status = status;
    req->bytes_out = len;
    json_decref(reply->body);
    reply->body = NULL;
    free(reply->location);
    reply->location = NULL;
    return result;
}

static enum MHD_Result send_error(struct MHD_Connection *connection, struct http_server *server,
                                  struct http_request *req, unsigned status, const char *code,
                                  struct extra_header extra, const char *detail_format, ...)
    __attribute__((format(printf, 7, 8)));

static enum MHD_Result send_error(struct MHD_Connection *connection, struct http_server *server,
                                  struct http_request *req, unsigned status, const char *code,
                                  struct extra_header extra, const char *detail_format, ...)
{
    struct err err;
    char detail[sizeof err.detail];
    va_list ap;
    va_start(ap, detail_format);
    (void)vsnprintf(detail, sizeof detail, detail_format, ap);
    va_end(ap);
    err_init(&err);
    err_set(&err, ERR_INVALID, code, "%s", detail);
    struct api_reply reply = {0};
    reply.status = status;
    reply.body = api_problem_body(&err, status, NULL);
    reply.is_problem = true;
    err_free(&err);
    return send_reply(connection, server, req, &reply, extra);
}

static const struct extra_header no_header = {NULL, NULL};

/*
 * The route for (path, method), or NULL; *allowed lists the methods the
 * path takes and *path_route is the first route whose path matches (NULL
 * when none does), which names a 405 in logs and metrics.
 */
static const struct route *find_route(const char *path, const char *method, char *allowed,
                                      size_t allowed_size, const struct route **path_route)
{
    const struct route *found = NULL;
    allowed[0] = '\0';
    *path_route = NULL;
    for (size_t i = 0; i < ROUTE_COUNT; i++) {
        const struct route *r = &routes[i];
        bool matches = r->match == ROUTE_EXACT
                           ? strcmp(path, r->pattern) == 0
                           : strncmp(path, r->pattern, strlen(r->pattern)) == 0 &&
                                 path[strlen(r->pattern)] != '\0';
        if (!matches)
            continue;
        if (*path_route == NULL)
            *path_route = r;
        if (strstr(allowed, r->method) == NULL) {
            if (allowed[0] != '\0')
                strncat(allowed, ", ", allowed_size - strlen(allowed) - 1);
            strncat(allowed, r->method, allowed_size - strlen(allowed) - 1);
            if (strcmp(r->method, "GET") == 0)
                strncat(allowed, ", HEAD", allowed_size - strlen(allowed) - 1);
        }
        bool method_matches = strcmp(method, r->method) == 0 ||
                              (strcmp(method, "HEAD") == 0 && strcmp(r->method, "GET") == 0);
        if (method_matches && found == NULL)
            found = r;
    }
    /* Every path answers OPTIONS itself (send_options). */
    if (*path_route != NULL)
        strncat(allowed, ", OPTIONS", allowed_size - strlen(allowed) - 1);
    return found;
}

/* The methods `path` takes that do not write (a path dsond has), OPTIONS
 * included, as an Allow value: what a read-only server offers. */
static void read_methods(const char *path, char *allowed, size_t allowed_size)
{
    allowed[0] = '\0';
    for (size_t i = 0; i < ROUTE_COUNT; i++) {
        const struct route *r = &routes[i];
        bool matches = r->match == ROUTE_EXACT
                           ? strcmp(path, r->pattern) == 0
                           : strncmp(path, r->pattern, strlen(r->pattern)) == 0 &&
                                 path[strlen(r->pattern)] != '\0';
        if (!matches || (r->flags & ROUTE_WRITE) || strstr(allowed, r->method) != NULL)
            continue;
        if (allowed[0] != '\0')
            strncat(allowed, ", ", allowed_size - strlen(allowed) - 1);
        strncat(allowed, r->method, allowed_size - strlen(allowed) - 1);
        if (strcmp(r->method, "GET") == 0)
            strncat(allowed, ", HEAD", allowed_size - strlen(allowed) - 1);
    }
    /* Every path answers OPTIONS itself (send_options). */
    strncat(allowed, allowed[0] != '\0' ? ", OPTIONS" : "OPTIONS",
            allowed_size - strlen(allowed) - 1);
}

/* The media type a route answers with, which Accept must allow (406). */
static const char *route_media_type(const struct route *route)
{
    if (route->flags & ROUTE_METRICS)
        return "text/plain";
    if (route->handler == api_transforms_svg)
        return "image/svg+xml";
    if (route->handler == api_snapshot_get)
        return "application/vnd.sqlite3";
    return "application/json";
}

/* Whether `accept` takes what the route answers. GET / answers the pose
 * page to a browser (Accept naming text/html) and the JSON index to
 * everyone else, so either will do there. */
static bool route_acceptable(const struct route *route, const char *accept)
{
    if (negotiate_accepts_type(accept, route_media_type(route)))
        return true;
    return route->handler == api_ui_index && negotiate_accepts_type(accept, "text/html");
}

/* What OPTIONS * (the server as a whole) allows: every method of the table
 * (on a read-only server, of the routes that do not write). */
static void all_methods(char *allowed, size_t allowed_size, bool read_only)
{
    static const char *const order[] = {"GET", "HEAD", "POST", "PUT", "DELETE", NULL};
    allowed[0] = '\0';
    for (int m = 0; order[m] != NULL; m++) {
        bool used = strcmp(order[m], "HEAD") == 0;
        for (size_t i = 0; i < ROUTE_COUNT && !used; i++)
            used = strcmp(routes[i].method, order[m]) == 0 &&
                   !(read_only && (routes[i].flags & ROUTE_WRITE));
        if (!used)
            continue;
        if (allowed[0] != '\0')
            strncat(allowed, ", ", allowed_size - strlen(allowed) - 1);
        strncat(allowed, order[m], allowed_size - strlen(allowed) - 1);
    }
    strncat(allowed, ", OPTIONS", allowed_size - strlen(allowed) - 1);
}

static enum MHD_Result count_host(void *cls, enum MHD_ValueKind kind, const char *key,
                                  const char *value)
{
    unsigned *count = cls;
    (void)kind;
    (void)value;
    if (key != NULL && strcasecmp(key, MHD_HTTP_HEADER_HOST) == 0)
        (*count)++;
    return MHD_YES;
}

/*
 * OPTIONS on a path dsond has (or on "*"): 204 with Allow. A browser's
 * preflight (Origin and Access-Control-Request-Method) from a
 * --cors-origin also gets what it may send: methods, headers, how long to
 * remember; from any other origin it is refused, 403 origin-not-allowed,
 * which the browser then reports to the page.
 */
static enum MHD_Result send_options(struct MHD_Connection *connection, struct http_server *server,
                                    struct http_request *req, const char *allowed,
                                    enum access_origin from)
{
    bool preflight = from != ACCESS_NO_ORIGIN &&
                     MHD_lookup_connection_value(connection, MHD_HEADER_KIND,
                                                 "Access-Control-Request-Method") != NULL;
    if (preflight && from == ACCESS_ORIGIN_FOREIGN)
        return send_error(connection, server, req, 403, "origin-not-allowed",
                          (struct extra_header){MHD_HTTP_HEADER_ALLOW, allowed},
                          "pages of this origin may not call dsond; an operator allows one with "
                          "--cors-origin ORIGIN");
    struct MHD_Response *response =
        MHD_create_response_from_buffer(0, (void *)"", MHD_RESPMEM_PERSISTENT);
    if (response == NULL)
        return MHD_NO;
    MHD_add_response_header(response, MHD_HTTP_HEADER_ALLOW, allowed);
    if (preflight && req->origin != NULL) {
        MHD_add_response_header(response, "Access-Control-Allow-Methods", allowed);
        MHD_add_response_header(response, "Access-Control-Allow-Headers", ACCESS_ALLOW_HEADERS);
        MHD_add_response_header(response, "Access-Control-Max-Age", ACCESS_MAX_AGE);
    }
    add_common_headers(response, server, req);
    enum MHD_Result result = MHD_queue_response(connection, 204, response);
    MHD_destroy_response(response);
    req->answered = true;
    req->status = 204;
    return result;
}

/*
 * The token check of a write: 0 when allowed, 401 when the request has no
 * bearer token, 403 when it has the wrong one. Tokens are compared by
 * their SHA-256 digests, byte by byte without an early exit, so that the
 * time taken says nothing about how much of a guess was right, nor about
 * the token's length.
 */
static unsigned authorize(const struct http_server *server, struct MHD_Connection *connection)
{
    if (!server->has_token)
        return 0;
    const char *header =
        MHD_lookup_connection_value(connection, MHD_HEADER_KIND, MHD_HTTP_HEADER_AUTHORIZATION);
    if (header == NULL)
        return 401;
    while (*header == ' ' || *header == '\t')
        header++;
    if (strncasecmp(header, "Bearer", 6) != 0 || (header[6] != ' ' && header[6] != '\t'))
        return 401;
    const char *token = header + 7;
    while (*token == ' ' || *token == '\t')
        token++;
    size_t len = strlen(token);
    while (len > 0 && (token[len - 1] == ' ' || token[len - 1] == '\t'))
        len--;
    if (len == 0)
        return 401;
    unsigned char digest[32];
    struct sha256 ctx;
    sha256_init(&ctx);
    sha256_update(&ctx, token, len);
    sha256_final(&ctx, digest);
    volatile unsigned char difference = 0;
    for (size_t i = 0; i < sizeof digest; i++)
        difference |= (unsigned char)(digest[i] ^ server->token_digest[i]);
    return difference == 0 ? 0 : 403;
}

/* What a handler sees of `req` (its body as far as it has come). */
static struct api_request handler_request(struct http_server *server,
                                          struct MHD_Connection *connection,
                                          const struct http_request *req)
{
    const char *subpath = "";
    if (req->route->match == ROUTE_PREFIX)
        subpath = req->path + strlen(req->route->pattern) - 1; /* keep the leading '/' */
    return (struct api_request){
        .method = req->method,
        .path = req->path,
        .subpath = subpath,
        .body = req->body,
        .body_len = req->body_len,
        .limits = &server->config->limits,
        .config = server->config,
        .services = &server->services,
        .connection = connection,
    };
}

/* The first piece of a streamed body (or its end, for an empty one). */
static void stream_open(struct http_server *server, struct MHD_Connection *connection,
                        struct http_request *req)
{
    struct api_request request = handler_request(server, connection, req);
    req->stream_opened = true;
    if (req->route->stream->open(&request, &req->stream_state, &req->stream_reply) != 0) {
        req->stream_refused = true;
        req->stream_state = NULL;
    }
}

static void stream_feed(struct http_request *req, const char *data, size_t len)
{
    if (req->stream_refused)
        return;
    if (req->route->stream->feed(req->stream_state, (const unsigned char *)data, len,
                                 &req->stream_reply) != 0) {
        req->route->stream->discard(req->stream_state);
        req->stream_state = NULL;
        req->stream_refused = true;
    }
}

static void dispatch(struct http_server *server, struct MHD_Connection *connection,
                     struct http_request *req, struct api_reply *reply, bool resumed)
{
    if (req->generation_slot < 0) {
        /* The request's cache file is the one served when it starts. */
        workers_refresh_reader(server->workers);
        req->generation_slot = (int)(workers_generation(server->workers) & 1);
        atomic_fetch_add(&server->active[req->generation_slot], 1);
    }
    req->mark_seen = atomic_load(&server->change_mark);
    struct api_request request = handler_request(server, connection, req);
    request.state = &req->state;
    request.state_free = &req->state_free;
    request.resumed = resumed;
    request.timed_out = req->park_due;
    request.draining = atomic_load(&server->draining) || atomic_load(&server->shutting_down);
    if (req->route->stream != NULL) {
        if (!req->stream_opened)
            stream_open(server, connection, req);
        if (req->stream_refused) {
            *reply = req->stream_reply;
            memset(&req->stream_reply, 0, sizeof req->stream_reply);
        } else {
            /* close frees the state; nothing is left to discard. */
            void *state = req->stream_state;
            req->stream_state = NULL;
            req->route->stream->close(state, &request, reply);
        }
    } else {
        req->route->handler(&request, reply);
    }
    if ((req->route->flags & ROUTE_WRITE) && reply->status >= 200 && reply->status < 300)
        workers_note_write(server->workers);
}

/* The deadlines of the connection `connection` (NULL when untracked). */
static struct conn *connection_conn(struct MHD_Connection *connection)
{
    const union MHD_ConnectionInfo *info =
        MHD_get_connection_info(connection, MHD_CONNECTION_INFO_SOCKET_CONTEXT);
    return info != NULL ? info->socket_context : NULL;
}

/* MHD_OPTION_NOTIFY_CONNECTION: every connection is known from its accept
 * to its close, so that its deadlines run whatever it sends. */
static void on_connection(void *cls, struct MHD_Connection *connection, void **socket_context,
                          enum MHD_ConnectionNotificationCode code)
{
    struct http_server *server = cls;
    if (code == MHD_CONNECTION_NOTIFY_STARTED) {
        const union MHD_ConnectionInfo *info =
            MHD_get_connection_info(connection, MHD_CONNECTION_INFO_CONNECTION_FD);
        if (info == NULL)
            return;
        *socket_context = conns_open(server->conns, info->connect_fd);
        /* A connection without deadlines is what a slow client wants, and
         * one whose heads are not checked gets libmicrohttpd's HTML; out of
         * memory, this one is not served: MHD reads the end and closes it. */
        if (*socket_context == NULL || precheck_open(info->connect_fd, *socket_context) != 0)
            shutdown(info->connect_fd, SHUT_RDWR);
    } else if (*socket_context != NULL) {
        const union MHD_ConnectionInfo *info =
            MHD_get_connection_info(connection, MHD_CONNECTION_INFO_CONNECTION_FD);
        if (info != NULL)
            precheck_close(info->connect_fd);
        conns_close(server->conns, *socket_context);
        *socket_context = NULL;
    }
}

static bool is_hex(char c)
{
    return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f') || (c >= 'A' && c <= 'F');
}

/* Whether text[i] starts "%00"; `len` bounds the text. */
static bool is_percent_00(const char *text, size_t i, size_t len)
{
    return i + 2 < len && text[i] == '%' && text[i + 1] == '0' && text[i + 2] == '0';
}

/*
 * `len` bytes of a URL for a problem's field: printable ASCII as it is, other
 * bytes as %XX, so that the field is text whatever was sent. With
 * `decode`, escapes of printable ASCII are decoded (a query argument's name
 * reads as the key it is); a %00 and a '%' without two hex digits stay as
 * written. Stops at '=' when `stop_at_equals`.
 */
static void url_field(const char *text, size_t len, bool decode, bool stop_at_equals, char *out,
                      size_t size)
{
    static const char hex[] = "0123456789ABCDEF";
    size_t used = 0;
    for (size_t i = 0; i < len && used + 4 < size; i++) {
        unsigned char c = (unsigned char)text[i];
        if (stop_at_equals && c == '=')
            break;
        if (decode && c == '%' && i + 2 < len && is_hex(text[i + 1]) && is_hex(text[i + 2])) {
            char pair[3] = {text[i + 1], text[i + 2], '\0'};
            unsigned char byte = (unsigned char)strtol(pair, NULL, 16);
            if (byte >= 0x20 && byte < 0x7f) {
                out[used++] = (char)byte;
                i += 2;
                continue;
            }
        }
        if (c >= 0x20 && c < 0x7f) {
            out[used++] = (char)c;
        } else {
            out[used++] = '%';
            out[used++] = hex[c >> 4];
            out[used++] = hex[c & 15];
        }
    }
    out[used] = '\0';
}

/*
 * Where the path of an absolute-form target ("http://host:port/path",
 * RFC 9112 3.2.2, which a server must accept) starts, "" when it has none;
 * NULL when `uri` is not in that form.
 */
static const char *absolute_form_path(const char *uri)
{
    size_t scheme = strncasecmp(uri, "http://", 7) == 0    ? 7
                    : strncasecmp(uri, "https://", 8) == 0 ? 8
                                                           : 0;
    if (scheme == 0)
        return NULL;
    return uri + scheme + strcspn(uri + scheme, "/");
}

/*
 * The URL as received, before MHD splits and decodes it in place: the only
 * moment a %00 can be told from the rest. A target is a path from '/' (or
 * an absolute http URL, or "*"), without spaces or control bytes, which
 * libmicrohttpd would otherwise route as part of the path ("/heal thz"). The path must be
 * well-formed percent-encoding (a '%' and two hex digits; %25 for a '%' itself), and no part of the
 * URL may encode a NUL. A '%' without two hex digits in a query argument is left to whoever reads
 * the argument: a channel key or a URI refuses it with its own code and field, and a route that
 * ignores the argument ignores it. The request object starts here (on_request finds it in
 * *con_cls), so that what was found reaches the answer.
 */
static void scan_url(struct http_request *req, const char *uri)
{
    size_t len = strlen(uri);
    req->raw_uri_end = (uintptr_t)(uri + len);
    /* Should a raw NUL have cut the URL short, the field shows where. */
    url_field(uri, len, false, false, req->url.field, sizeof req->url.field);
    for (size_t i = 0; i < len; i++) {
        unsigned char c = (unsigned char)uri[i];
        if (c > 0x20 && c != 0x7f)
            continue;
        (void)snprintf(req->url.detail, sizeof req->url.detail,
                       "the URL has %s (byte 0x%02X) at offset %zu; a request target holds none "
                       "(percent-encode it: %%%02X)",
                       c == ' ' ? "a space" : "a control byte", c, i, c);
        req->url.found = true;
        return;
    }
    if (uri[0] != '/' && strcmp(uri, "*") != 0 && absolute_form_path(uri) == NULL) {
        (void)snprintf(req->url.detail, sizeof req->url.detail,
                       "the request target must be a path that starts with '/' (or an absolute "
                       "http URL)");
        req->url.found = true;
        return;
    }
    const char *query = strchr(uri, '?');
    size_t path_len = query != NULL ? (size_t)(query - uri) : len;
    for (size_t i = 0; i < path_len; i++) {
        if (uri[i] != '%')
            continue;
        if (is_percent_00(uri, i, path_len)) {
            (void)snprintf(req->url.detail, sizeof req->url.detail,
                           "the URL path has %%00 (a NUL byte) at offset %zu", i);
        } else if (i + 2 >= path_len || !is_hex(uri[i + 1]) || !is_hex(uri[i + 2])) {
            (void)snprintf(req->url.detail, sizeof req->url.detail,
                           "the URL path has a '%%' not followed by two hex digits at offset %zu "
                           "(a '%%' itself is written %%25)",
                           i);
        } else {
            continue;
        }
        url_field(uri, path_len, false, false, req->url.field, sizeof req->url.field);
        req->url.found = true;
        return;
    }
    /* Query arguments: "name=value" between '&'s, as MHD splits them. */
    for (const char *arg = query; arg != NULL;) {
        arg++;
        size_t arg_len = strcspn(arg, "&");
        for (size_t i = 0; i < arg_len; i++) {
            if (!is_percent_00(arg, i, arg_len))
                continue;
            url_field(arg, arg_len, true, true, req->url.field, sizeof req->url.field);
            (void)snprintf(req->url.detail, sizeof req->url.detail,
                           "query argument \"%.120s\" has %%00 (a NUL byte)", req->url.field);
            req->url.found = true;
            return;
        }
        arg = arg[arg_len] == '&' ? arg + arg_len : NULL;
    }
}

static enum MHD_Result send_url_problem(struct MHD_Connection *connection,
                                        struct http_server *server, struct http_request *req)
{
    struct err err;
    err_init(&err);
    err_set(&err, ERR_INVALID, "invalid-path", "%s", req->url.detail);
    err_set_field(&err, req->url.field);
    struct api_reply reply = {0};
    api_reply_error(&reply, &err);
    err_free(&err);
    return send_reply(connection, server, req, &reply, no_header);
}

/*
 * MHD_OPTION_URI_LOG_CALLBACK, called once the request line is in: the
 * request starts here rather than at the handler's first call, so that what
 * MHD refuses after this point (a Content-Length that is not a number, a
 * header line without a colon) still reaches on_completed and its log
 * line, and so that the target is measured as sent.
 */
static void *on_request_line(void *cls, const char *uri, struct MHD_Connection *connection)
{
    struct http_server *server = cls;
    struct http_request *req = calloc(1, sizeof *req);
    if (req == NULL)
        return NULL;
    /* Counted from its request line to on_completed: a graceful stop waits
     * for what it has begun to read, not only for what it has routed. */
    req->in_flight = true;
    atomic_fetch_add(&server->in_flight, 1);
    clock_gettime(CLOCK_MONOTONIC, &req->started);
    req->generation_slot = -1;
    req->route_name = METRICS_UNMATCHED;
    req->conn = connection_conn(connection);
    if (uri != NULL) {
        scan_url(req, uri);
        req->target_len = strlen(uri);
        /* For the log line, which must stay valid UTF-8 JSON. */
        size_t i = 0;
        for (; uri[i] != '\0' && i < sizeof req->target - 1; i++) {
            unsigned char c = (unsigned char)uri[i];
            req->target[i] = c >= 0x20 && c < 0x7f ? (char)c : '?';
        }
        req->target[i] = '\0';
    }
    return req;
}

/* What begin_request finds wrong with the header fields, if anything. */
struct header_check {
    const char *head;        /* MHD's copy of the head: the request line's start */
    const char *head_end;    /* and its end; NULL when unknown */
    const char *last_end;    /* where the previous field's value ended in it */
    char last_name[64];      /* that field's name */
    unsigned hosts;          /* Host fields */
    unsigned authorizations; /* Authorization fields */
    bool bad;
    char field[160]; /* the header's name, as url_field writes it */
    char detail[240];
};

/*
 * MHD parses the head in place, ending each name and value with a NUL
 * where its ':' and line end were, so a value that ends before the bytes
 * up to the next name (or the head's end) are only such NULs, line ends or
 * blanks held a NUL of the client's. Pointers outside the head (a copy of
 * MHD's own) are not judged. Returns whether the gap is clean.
 */
static bool gap_is_clean(const struct header_check *h, const char *next)
{
    if (h->head_end == NULL || h->last_end == NULL || next == NULL || h->last_end < h->head ||
        next > h->head_end || next < h->last_end)
        return true;
    for (const char *p = h->last_end; p < next; p++)
        if (*p != '\0' && *p != '\r' && *p != '\n' && *p != ' ' && *p != '\t')
            return false;
    return true;
}

static void header_nul_found(struct header_check *h)
{
    (void)snprintf(h->field, sizeof h->field, "%s", h->last_name);
    (void)snprintf(h->detail, sizeof h->detail,
                   "the value of header %.60s has a NUL byte; a header value holds none",
                   h->last_name);
    h->bad = true;
}

/* RFC 9110 5.6.2: the bytes a header name (a token) is made of. */
static bool is_token_byte(unsigned char c)
{
    return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
           (c != '\0' && strchr("!#$%&'*+-.^_`|~", c) != NULL);
}

/*
 * MHD takes a header line up to its colon as the name, so "Host : t" is a
 * field "Host " and "Content-Length : 5" no length at all (RFC 9112 5.1:
 * answer 400), and keeps a value up to a NUL, so "Bearer TOKEN<NUL>junk"
 * would be the token (RFC 9110 5.5: a NUL, CR or LF in a value is an
 * error). The sizes MHD counted show what its C strings hide.
 */
static enum MHD_Result check_header(void *cls, enum MHD_ValueKind kind, const char *key,
                                    size_t key_size, const char *value, size_t value_size)
{
    struct header_check *h = cls;
    (void)kind;
    if (key == NULL)
        return MHD_YES;
    if (h->head_end != NULL && (key < h->head || key >= h->head_end)) {
        /* Only a line folded onto the one before (obs-fold) has MHD build a
         * name of its own, and one that joins both lines' words: RFC 9112
         * 5.2 lets a server refuse the fold instead. */
        h->field[0] = '\0';
        (void)snprintf(h->detail, sizeof h->detail,
                       "a header line starts with a space or a tab (a value folded onto the next "
                       "line, obs-fold), which dsond does not take: send each header on one line");
        h->bad = true;
        return MHD_NO;
    }
    if (!gap_is_clean(h, key)) {
        header_nul_found(h);
        return MHD_NO;
    }
    size_t at = 0;
    while (at < key_size && is_token_byte((unsigned char)key[at]))
        at++;
    if (key_size == 0 || at < key_size || strlen(key) != key_size) {
        url_field(key, key_size, false, false, h->field, sizeof h->field);
        (void)snprintf(
            h->detail, sizeof h->detail,
            "header name \"%.100s\" is not a token: byte %zu is neither a letter, a digit "
            "nor one of !#$%%&'*+-.^_`|~ (a space before the colon?)",
            h->field, at);
        h->bad = true;
        return MHD_NO;
    }
    size_t bad = 0;
    while (value != NULL && bad < value_size && value[bad] != '\0' && value[bad] != '\r' &&
           value[bad] != '\n')
        bad++;
    if (value != NULL && (bad < value_size || strlen(value) != value_size)) {
        url_field(key, key_size, false, false, h->field, sizeof h->field);
        (void)snprintf(h->detail, sizeof h->detail,
                       "the value of header %.100s has a NUL, CR or LF byte at offset %zu",
                       h->field, bad);
        h->bad = true;
        return MHD_NO;
    }
    h->last_end = value != NULL ? value + value_size : key + key_size;
    url_field(key, key_size, false, false, h->last_name, sizeof h->last_name);
    if (strcasecmp(key, MHD_HTTP_HEADER_HOST) == 0)
        h->hosts++;
    else if (strcasecmp(key, MHD_HTTP_HEADER_AUTHORIZATION) == 0)
        h->authorizations++;
    return MHD_YES;
}

/* What a request says about its body's length, from every header. */
struct framing {
    unsigned lengths;   /* Content-Length headers */
    const char *length; /* the first one's value */
    bool lengths_differ;
    unsigned encodings;   /* Transfer-Encoding headers */
    const char *encoding; /* the first one's value */
    unsigned codings;     /* transfer codings in all of them */
    unsigned chunked;     /* how many of those are chunked */
    bool last_chunked;    /* the final coding is chunked */
    bool empty_coding;    /* an empty list element */
};

static enum MHD_Result collect_framing(void *cls, enum MHD_ValueKind kind, const char *key,
                                       const char *value)
{
    struct framing *f = cls;
    (void)kind;
    if (key == NULL || value == NULL)
        return MHD_YES;
    if (strcasecmp(key, MHD_HTTP_HEADER_CONTENT_LENGTH) == 0) {
        /* MHD checked the first one only, and uses it. */
        if (f->lengths++ == 0)
            f->length = value;
        else if (strcmp(value, f->length) != 0)
            f->lengths_differ = true;
    } else if (strcasecmp(key, MHD_HTTP_HEADER_TRANSFER_ENCODING) == 0) {
        if (f->encodings++ == 0)
            f->encoding = value;
        for (const char *p = value;; p++) {
            while (*p == ' ' || *p == '\t')
                p++;
            const char *start = p;
            while (*p != '\0' && *p != ',')
                p++;
            const char *end = p;
            while (end > start && (end[-1] == ' ' || end[-1] == '\t'))
                end--;
            size_t len = (size_t)(end - start);
            f->codings++;
            f->last_chunked = len == 7 && strncasecmp(start, "chunked", 7) == 0;
            f->chunked += f->last_chunked;
            f->empty_coding |= len == 0;
            if (*p == '\0')
                break;
        }
    }
    return MHD_YES;
}

/*
 * The handler's first call: the request line and headers are in, the body
 * is not. Everything that refuses a request on its headers alone answers
 * here, since a response queued now tells MHD to skip the body.
 */
static enum MHD_Result begin_request(struct http_server *server, struct MHD_Connection *connection,
                                     struct http_request *req, const char *url, const char *method,
                                     const char *version)
{
    req->head_done = true;
    if (req->conn != NULL && !conn_begin(server->conns, req->conn))
        return MHD_NO; /* cut while its headers came in: the sweeper answered it */
    (void)snprintf(req->method, sizeof req->method, "%s", method);
    const char *absolute = absolute_form_path(url);
    req->path = strdup(absolute == NULL ? url : absolute[0] != '\0' ? absolute : "/");
    const char *incoming = MHD_lookup_connection_value(connection, MHD_HEADER_KIND, "X-Request-ID");
    if (incoming != NULL && request_id_is_sane(incoming))
        (void)snprintf(req->request_id, sizeof req->request_id, "%s", incoming);
    else
        make_request_id(req->request_id);
    if (req->path == NULL)
        return MHD_NO;

    /* The protocol's refusals first, on any route: after them nothing more
     * of the connection can be read as a request, so each one closes it.
     * MHD itself answers HTTP/0.x and 2+ (in HTML); 1.2 to 1.9 reach here. */
    if (strcmp(version, MHD_HTTP_VERSION_1_1) != 0 && strcmp(version, MHD_HTTP_VERSION_1_0) != 0) {
        req->must_close = true;
        return send_error(connection, server, req, 505, "http-version-not-supported", no_header,
                          "%.20s is not supported; dsond speaks HTTP/1.1 and HTTP/1.0", version);
    }
    struct framing framing = {0};
    MHD_get_connection_values(connection, MHD_HEADER_KIND, collect_framing, &framing);
    /* Exactly what MHD decodes as chunked: one header, that one word. */
    bool chunked = framing.encodings == 1 && strcasecmp(framing.encoding, "chunked") == 0;
    if (framing.encodings > 0 && !chunked) {
        /* Otherwise MHD reads the body until the client closes, and answers
         * nothing. RFC 9112 6.1: 501 for a coding the server does not know,
         * 400 when chunked is not the final one (the length is unknowable). */
        req->must_close = true;
        if (framing.last_chunked && framing.chunked == 1 && framing.codings > 1 &&
            !framing.empty_coding)
            return send_error(connection, server, req, 501, "unsupported-transfer-encoding",
                              no_header,
                              "Transfer-Encoding \"%.100s\": dsond decodes no transfer coding but "
                              "chunked (send a gzip body as it is: it is recognised by its bytes)",
                              framing.encoding);
        return send_error(connection, server, req, 400, "invalid-transfer-encoding", no_header,
                          "Transfer-Encoding \"%.100s\" leaves the body's length unknown: "
                          "chunked must be its one and final coding",
                          framing.encoding);
    }
    if (framing.lengths > 0 && framing.encodings > 0) {
        req->must_close = true;
        return send_error(connection, server, req, 400, "invalid-content-length", no_header,
                          "Content-Length together with Transfer-Encoding: the body's length is "
                          "ambiguous");
    }
    if (framing.lengths_differ) {
        req->must_close = true;
        return send_error(connection, server, req, 400, "invalid-content-length", no_header,
                          "two different Content-Length values: the body's length is ambiguous");
    }
    /* The request target as sent (path and query), and the request line
     * and headers together: --max-target-bytes, --max-head-bytes. */
    if (req->target_len > server->config->max_target_bytes) {
        req->must_close = true;
        return send_error(connection, server, req, 414, "uri-too-long", no_header,
                          "the request target has %zu bytes, past the limit of %zu "
                          "(max_target_bytes; many channel keys fit in the body of POST "
                          "/v1/transforms)",
                          req->target_len, server->config->max_target_bytes);
    }
    const union MHD_ConnectionInfo *head =
        MHD_get_connection_info(connection, MHD_CONNECTION_INFO_REQUEST_HEADER_SIZE);
    if (head != NULL && head->header_size > server->config->max_head_bytes) {
        req->must_close = true;
        return send_error(connection, server, req, 431, "headers-too-large", no_header,
                          "the request line and headers have %zu bytes, past the limit of %zu "
                          "(max_head_bytes)",
                          head->header_size, server->config->max_head_bytes);
    }
    /* The header fields, once the head is known to be within its bound (and
     * so within the half of the connection memory that MHD parses it in
     * place in, which the checks below rely on). A name that is not a token
     * may be a Content-Length that MHD did not take for one: the body is not
     * read before this answer. */
    struct header_check headers = {.head = method};
    const union MHD_ConnectionInfo *head_size =
        MHD_get_connection_info(connection, MHD_CONNECTION_INFO_REQUEST_HEADER_SIZE);
    if (head_size != NULL && head_size->header_size <= HTTP_CONNECTION_MEMORY)
        headers.head_end = method + head_size->header_size;
    MHD_get_connection_values_n(connection, MHD_HEADER_KIND, check_header, &headers);
    if (!headers.bad && !gap_is_clean(&headers, headers.head_end))
        header_nul_found(&headers);
    const char *header_code = "invalid-header";
    if (!headers.bad && headers.hosts == 0 && strcmp(version, MHD_HTTP_VERSION_1_1) == 0) {
        /* RFC 9112 3.2: a server must answer 400 (two are the Host check's,
         * below). */
        header_code = "invalid-host";
        (void)snprintf(headers.field, sizeof headers.field, "Host");
        (void)snprintf(headers.detail, sizeof headers.detail,
                       "an HTTP/1.1 request needs a Host header");
        headers.bad = true;
    }
    if (!headers.bad && headers.authorizations > 1) {
        /* Which one would be the credentials is anyone's guess. */
        (void)snprintf(headers.field, sizeof headers.field, "Authorization");
        (void)snprintf(headers.detail, sizeof headers.detail,
                       "%u Authorization headers; a request has one at most",
                       headers.authorizations);
        headers.bad = true;
    }
    if (headers.bad) {
        req->must_close = true;
        struct err err;
        err_init(&err);
        err_set(&err, ERR_INVALID, header_code, "%s", headers.detail);
        if (headers.field[0] != '\0')
            err_set_field(&err, headers.field);
        struct api_reply reply = {0};
        api_reply_error(&reply, &err);
        err_free(&err);
        return send_reply(connection, server, req, &reply, no_header);
    }
    /* A NUL in the URL (raw, or %00 that MHD decodes in place) would cut
     * the path or an argument short, "/healthz\0/x" being served as
     * /healthz; a raw NUL shows as the request line's copy of the URL ending
     * before the HTTP version that MHD split off after it. */
    if (version != NULL && version[0] != '\0' && req->raw_uri_end != 0 &&
        (uintptr_t)version > req->raw_uri_end + 1 &&
        (uintptr_t)version - req->raw_uri_end <= HTTP_CONNECTION_MEMORY) {
        (void)snprintf(req->url.detail, sizeof req->url.detail,
                       "the URL has a NUL byte after \"%.120s\"; neither its path nor its query "
                       "string can hold one",
                       req->url.field);
        req->url.found = true;
    }
    if (req->url.found)
        return send_url_problem(connection, server, req);

    char allowed[64];
    const struct route *path_route;
    req->route = find_route(req->path, method, allowed, sizeof allowed, &path_route);
    if (path_route != NULL)
        req->route_name = path_route->name;
    /* A read-only server offers what it takes: OPTIONS and every 405 say so. */
    if (server->config->read_only && path_route != NULL)
        read_methods(req->path, allowed, sizeof allowed);
    /* Once the drain time has run out, what arrives is not started: it is
     * answered 503 draining (liveness still answers) and its connection
     * closed, so that its client knows to retry elsewhere. */
    if (atomic_load(&server->cut) &&
        (req->route == NULL || req->route->handler != api_health_live)) {
        req->must_close = true;
        return send_error(connection, server, req, 503, "draining", no_header,
                          "dsond is shutting down and takes no new requests; retry against "
                          "another instance or once it is back");
    }
    /* Beyond --max-connections: told to come back, at once, rather than
     * left unaccepted; liveness still answers, since a probe that fails
     * under load would have the process restarted. */
    if (req->conn != NULL && conn_is_overflow(req->conn)) {
        req->must_close = true;
        if (req->route == NULL || req->route->handler != api_health_live)
            return send_error(connection, server, req, 503, "too-many-connections",
                              (struct extra_header){MHD_HTTP_HEADER_RETRY_AFTER, "1"},
                              "dsond is serving --max-connections (%u) connections; retry in "
                              "a moment",
                              server->config->max_connections);
    }
    /* Before anything is looked up: a name that is not dsond's may be a
     * web page's own, pointed at this address (access.h). */
    const char *host =
        MHD_lookup_connection_value(connection, MHD_HEADER_KIND, MHD_HTTP_HEADER_HOST);
    unsigned hosts = 0;
    MHD_get_connection_values(connection, MHD_HEADER_KIND, count_host, &hosts);
    if (hosts > 1)
        return send_error(connection, server, req, 400, "invalid-host", no_header,
                          "the request has %u Host headers; it may have one", hosts);
    enum access_host host_verdict = access_check_host(server->access, host);
    if (host_verdict == ACCESS_HOST_INVALID)
        return send_error(connection, server, req, 400, "invalid-host", no_header,
                          "Host \"%.200s\" is not a host name or IP address with an optional "
                          "port",
                          host);
    if (host_verdict == ACCESS_HOST_UNKNOWN)
        return send_error(connection, server, req, 421, "misdirected-host", no_header,
                          "dsond does not answer to the name \"%.200s\" (Host); it answers to "
                          "its --listen address, localhost and loopback addresses, and the names "
                          "given with --allowed-host",
                          host);
    const char *origin = MHD_lookup_connection_value(connection, MHD_HEADER_KIND, "Origin");
    enum access_origin from = access_check_origin(server->access, origin, host);
    if (from == ACCESS_ORIGIN_LISTED)
        req->origin = origin;
    /* OPTIONS is answered once its (empty) body is read, unlike the
     * refusals here: an answer queued before then closes the connection,
     * and browsers send a preflight before many requests. */
    bool any = strcmp(req->path, "*") == 0;
    if (strcmp(method, "OPTIONS") == 0 && (any || path_route != NULL)) {
        if (any)
            all_methods(allowed, sizeof allowed, server->config->read_only);
        (void)snprintf(req->allowed, sizeof req->allowed, "%s", allowed);
        req->options = true;
        req->from = from;
        /* A body, which OPTIONS may have and nothing reads, still keeps to
         * the body deadline. */
        req->body_expected =
            chunked || (framing.lengths > 0 && strtoull(framing.length, NULL, 10) > 0);
        if (req->body_expected && req->conn != NULL)
            conn_expect_body(server->conns, req->conn, req->route_name, req->method,
                             req->request_id);
        return MHD_YES;
    }
    if (path_route == NULL)
        return send_error(connection, server, req, 404, "route-not-found", no_header,
                          "no route %.200s; see GET / for the routes", req->path);
    if (req->route == NULL)
        return send_error(connection, server, req, 405, "method-not-allowed",
                          (struct extra_header){MHD_HTTP_HEADER_ALLOW, allowed},
                          "%s is not allowed on %.200s; allowed: %s", method, req->path, allowed);
    req->route_name = req->route->name;
    /* A read-only server has no write to offer, with or without a token;
     * Allow lists what the path still takes (OPTIONS at least). */
    if (server->config->read_only && (req->route->flags & ROUTE_WRITE))
        return send_error(connection, server, req, 405, "read-only",
                          (struct extra_header){MHD_HTTP_HEADER_ALLOW, allowed},
                          "%s %s writes the cache, and this dsond serves it read-only "
                          "(--read-only or --follow): write to the writer; allowed: %s",
                          method, req->route->name, allowed);
    /* What the client can take: the route's media type, and a coding. */
    const char *produces = route_media_type(req->route);
    char *accept = api_connection_header(connection, MHD_HTTP_HEADER_ACCEPT);
    bool acceptable = route_acceptable(req->route, accept);
    free(accept);
    if (!acceptable)
        return send_error(connection, server, req, 406, "not-acceptable", no_header,
                          "%s %s answers %s, which the Accept header excludes", method,
                          req->route->name, produces);
    req->accept_encoding = api_connection_header(connection, MHD_HTTP_HEADER_ACCEPT_ENCODING);
    if (req->accept_encoding != NULL &&
        negotiate_coding(req->accept_encoding, true) == NEGOTIATE_NONE)
        return send_error(connection, server, req, 406, "not-acceptable", no_header,
                          "Accept-Encoding \"%.200s\" refuses identity and allows neither gzip "
                          "nor deflate, the codings dsond has",
                          req->accept_encoding);
    /* A browser's write from a page of another origin, which the page could
     * send without asking (a form, a fetch without preflight). */
    if ((req->route->flags & ROUTE_WRITE) && from == ACCESS_ORIGIN_FOREIGN)
        return send_error(connection, server, req, 403, "origin-not-allowed", no_header,
                          "%s %s changes the cache, and pages of origin \"%.200s\" may not; "
                          "an operator allows one with --cors-origin ORIGIN",
                          method, req->route->name, origin);
    /* Before the body is read: a write without the token goes no further. */
    unsigned denied = (req->route->flags & ROUTE_WRITE) ? authorize(server, connection) : 0;
    if (denied == 401)
        return send_error(
            connection, server, req, 401, "unauthorized",
            (struct extra_header){MHD_HTTP_HEADER_WWW_AUTHENTICATE, "Bearer realm=\"dsond\""},
            "%s %s changes the cache and needs an Authorization: Bearer "
            "header with the token",
            method, req->route->name);
    if (denied == 403)
        return send_error(connection, server, req, 403, "forbidden", no_header,
                          "the bearer token is not the one this server was given");
    req->authorized = true;
    /* A write's body is one of the upload kinds: never what a web form or a
     * request without preflight sends (urlencoded, multipart, text/plain).
     * Without Content-Type (curl -T) the bytes say what it is. */
    const char *type =
        MHD_lookup_connection_value(connection, MHD_HEADER_KIND, MHD_HTTP_HEADER_CONTENT_TYPE);
    bool bundle = (req->route->flags & ROUTE_BUNDLE) != 0;
    if ((req->route->flags & ROUTE_WRITE) && type != NULL &&
        !(bundle ? negotiate_bundle_type(type) : negotiate_upload_type(type)))
        return send_error(connection, server, req, 415, "unsupported-media-type", no_header,
                          "%s %s takes a body of type %s (or none named), not \"%.100s\"", method,
                          req->route->name,
                          bundle ? NEGOTIATE_BUNDLE_TYPES : NEGOTIATE_UPLOAD_TYPES, type);
    char *coding = api_connection_header(connection, MHD_HTTP_HEADER_CONTENT_ENCODING);
    bool readable = coding == NULL || negotiate_request_coding(coding);
    if (!readable) {
        enum MHD_Result refused = send_error(
            connection, server, req, 415, "unsupported-content-encoding", no_header,
            "Content-Encoding \"%.100s\": dsond reads bodies as they are, gzip or deflate "
            "(zlib), in one coding",
            coding);
        free(coding);
        return refused;
    }
    free(coding);
    /* An upload without either header has no body by definition (RFC 9112
     * 6.3): most likely a client that forgot it, or one that means to send
     * it until it closes, which HTTP/1.1 requests cannot do. */
    if ((req->route->flags & (ROUTE_INGEST | ROUTE_BUNDLE)) && framing.lengths == 0 && !chunked) {
        req->must_close = true;
        return send_error(connection, server, req, 411, "length-required", no_header,
                          "%s %s uploads a file: send it with Content-Length or "
                          "Transfer-Encoding: chunked",
                          method, req->route->name);
    }
    unsigned long long declared = 0;
    if (framing.lengths > 0) {
        declared = strtoull(framing.length, NULL, 10);
        if (declared > server->config->limits.body_bytes)
            return send_error(connection, server, req, 413, "body-too-large", no_header,
                              "Content-Length %llu is past the limit of %zu bytes "
                              "(max_body_bytes)",
                              declared, server->config->limits.body_bytes);
    }
    /* A conditional upload whose condition fails already is refused before
     * its body comes (with Expect: 100-continue, none is sent); the write
     * decides again, under the writer, once the body is in. */
    if (req->route->stream == &api_files_upload && strcmp(req->method, "PUT") == 0) {
        struct api_request request = handler_request(server, connection, req);
        struct api_reply reply = {0};
        if (api_files_put_precheck(&request, &reply) != 0)
            return send_reply(connection, server, req, &reply, no_header);
    }
    req->body_expected = chunked || declared > 0;
    if (req->body_expected && req->conn != NULL)
        conn_expect_body(server->conns, req->conn, req->route_name, req->method, req->request_id);
    return MHD_YES;
}

/*
 * Runs the handler, and parks the request when it asks to: the connection
 * is suspended and MHD calls on_request again once it is resumed, which
 * comes back here. A park refused because a change came meanwhile asks the
 * handler again at once; one refused because the server stops is answered
 * 503 draining, unless the handler answers when told it is draining.
 */
static enum MHD_Result answer(struct http_server *server, struct MHD_Connection *connection,
                              struct http_request *req)
{
    bool resumed = req->parks > 0;
    for (;;) {
        struct api_reply reply = {0};
        dispatch(server, connection, req, &reply, resumed);
        if (reply.park) {
            int parked = park(server, connection, req, reply.park_seconds);
            if (parked > 0)
                return MHD_YES;
            resumed = true;
            if (parked == 0)
                continue;
            /* Parking is closed once shutting_down is set: the handler sees
             * `draining` now. */
            struct api_reply last = {0};
            dispatch(server, connection, req, &last, true);
            if (!last.park)
                return send_reply(connection, server, req, &last, no_header);
            req->must_close = true;
            return send_error(connection, server, req, 503, "draining", no_header,
                              "dsond is stopping; retry on another instance or later");
        }
        if (reply.status == 0) {
            struct err err;
            err_init(&err);
            err_set(&err, ERR_INTERNAL, "internal", "the handler gave no answer");
            api_reply_error(&reply, &err);
            err_free(&err);
        }
        return send_reply(connection, server, req, &reply, no_header);
    }
}

static enum MHD_Result on_request(void *cls, struct MHD_Connection *connection, const char *url,
                                  const char *method, const char *version, const char *upload_data,
                                  size_t *upload_data_size, void **con_cls)
{
    struct http_server *server = cls;
    struct http_request *req = *con_cls;

    if (req == NULL) {
        /* on_request_line had no memory; start here, as best we can. */
        req = on_request_line(server, NULL, connection);
        if (req == NULL)
            return MHD_NO;
        *con_cls = req;
    }
    if (!req->head_done)
        return begin_request(server, connection, req, url, method, version);

    if (*upload_data_size > 0) {
        size_t chunk = *upload_data_size;
        *upload_data_size = 0;
        req->bytes_received += chunk;
        /* Too slow a body is cut by the sweeper (408), which answered it. */
        if (req->conn != NULL && !conn_body(server->conns, req->conn, chunk))
            return MHD_NO;
        if (req->answered || req->too_large || req->options)
            return MHD_YES;
        if (req->bytes_received > server->config->limits.body_bytes) {
            req->too_large = true;
            free(req->body);
            req->body = NULL;
            req->body_len = req->body_capacity = 0;
            return MHD_YES;
        }
        if (req->route->stream != NULL) {
            /* Handed on as it came: never held whole. */
            if (!req->stream_opened)
                stream_open(server, connection, req);
            stream_feed(req, upload_data, chunk);
            return MHD_YES;
        }
        if (req->body_len + chunk > req->body_capacity) {
            size_t capacity = req->body_capacity == 0 ? 64 * 1024 : req->body_capacity;
            while (capacity < req->body_len + chunk)
                capacity *= 2;
            if (capacity > server->config->limits.body_bytes)
                capacity = server->config->limits.body_bytes;
            unsigned char *bigger = realloc(req->body, capacity);
            if (bigger == NULL)
                return MHD_NO;
            req->body = bigger;
            req->body_capacity = capacity;
        }
        memcpy(req->body + req->body_len, upload_data, chunk);
        req->body_len += chunk;
        return MHD_YES;
    }

    if (req->answered)
        return MHD_YES;
    if (req->parks > 0) /* resumed: its body and framing were checked before it parked */
        return answer(server, connection, req);
    if (req->body_expected && req->conn != NULL && !conn_body_done(server->conns, req->conn))
        return MHD_NO;
    if (req->too_large)
        return send_error(connection, server, req, 413, "body-too-large", no_header,
                          "the body is past the limit of %zu bytes (max_body_bytes)",
                          server->config->limits.body_bytes);
    if (req->options)
        return send_options(connection, server, req, req->allowed, req->from);
    /* A body that came in whole after the drain time ran out (a scrape is
     * still answered). */
    if (atomic_load(&server->cut) && req->route->handler != api_health_live &&
        !(req->route->flags & ROUTE_METRICS)) {
        req->must_close = true;
        return send_error(connection, server, req, 503, "draining", no_header,
                          "dsond is shutting down and did not start this request; retry it "
                          "against another instance or once it is back");
    }
    return answer(server, connection, req);
}

static void on_completed(void *cls, struct MHD_Connection *connection, void **con_cls,
                         enum MHD_RequestTerminationCode code)
{
    struct http_server *server = cls;
    struct http_request *req = *con_cls;
    if (req == NULL)
        return;
    /* A request the sweeper cut was logged and counted as it was cut. */
    bool cut = req->conn != NULL && conn_end(server->conns, req->conn);
    /* A head refused behind this request is answered after it. */
    const union MHD_ConnectionInfo *socket_info =
        MHD_get_connection_info(connection, MHD_CONNECTION_INFO_CONNECTION_FD);
    if (socket_info != NULL)
        precheck_answered(socket_info->connect_fd);
    if (!cut) {
        if (!req->head_done) {
            /* Refused by MHD after the request line, or abandoned. */
            const union MHD_ConnectionInfo *info =
                MHD_get_connection_info(connection, MHD_CONNECTION_INFO_HTTP_STATUS);
            req->status = info != NULL ? info->http_status : 0;
            make_request_id(req->request_id);
        }
        double seconds = seconds_since(&req->started);
        json_t *fields = json_pack(
            "{s:s, s:s, s:s, s:s, s:i, s:f, s:I, s:I, s:b}", "request_id", req->request_id,
            "method", req->method, "route", req->route_name, "path",
            req->path != NULL ? req->path : req->target, "status", (int)req->status, "duration_ms",
            seconds * 1000.0, "bytes_in", (json_int_t)req->bytes_received, "bytes_out",
            (json_int_t)req->bytes_out, "completed", code == MHD_REQUEST_TERMINATED_COMPLETED_OK);
        /* A client that leaves before its headers are in is no failure of
         * dsond's; one that gets an answer here got libmicrohttpd's. */
        if (!req->head_done && req->status != 0 && fields != NULL)
            json_object_set_new(fields, "answered_by", json_string("libmicrohttpd"));
        bool failed = req->status >= 500 || (req->status == 0 && req->head_done);
        log_event(failed ? "error" : "info", "request", fields);
        metrics_count_request(server->metrics, req->route_name, req->method, req->status, seconds,
                              req->bytes_received, req->bytes_out);
        if (req->route != NULL && (req->route->flags & ROUTE_INGEST) && req->authorized)
            metrics_count_ingest(server->metrics, req->status >= 200 && req->status < 300,
                                 req->bytes_received);
    }
    if (req->parked) {
        /* Only a daemon that stops with suspended connections ends one. */
        pthread_mutex_lock(&server->park_lock);
        for (struct http_request **at = &server->parked; *at != NULL; at = &(*at)->park_next) {
            if (*at == req) {
                *at = req->park_next;
                server->parked_count--;
                break;
            }
        }
        pthread_mutex_unlock(&server->park_lock);
    }
    if (req->state_free != NULL)
        req->state_free(req->state);
    if (req->generation_slot >= 0)
        atomic_fetch_sub(&server->active[req->generation_slot], 1);
    if (req->in_flight)
        atomic_fetch_sub(&server->in_flight, 1);
    free(req->accept_encoding);
    /* A body cut off, too large or never answered: nothing of it is kept. */
    if (req->route != NULL && req->route->stream != NULL)
        req->route->stream->discard(req->stream_state);
    json_decref(req->stream_reply.body);
    free(req->stream_reply.text);
    free(req->body);
    free(req->path);
    free(req);
    *con_cls = NULL;
}

/* An HTTP date (RFC 9110 5.6.7) of now. */
static void http_date(char *out, size_t size)
{
    time_t now = time(NULL);
    struct tm tm;
    static const char *const days[] = {"Sun", "Mon", "Tue", "Wed", "Thu", "Fri", "Sat"};
    static const char *const months[] = {"Jan", "Feb", "Mar", "Apr", "May", "Jun",
                                         "Jul", "Aug", "Sep", "Oct", "Nov", "Dec"};
    if (gmtime_r(&now, &tm) == NULL) {
        (void)snprintf(out, size, "Thu, 01 Jan 1970 00:00:00 GMT");
        return;
    }
    (void)snprintf(out, size, "%s, %02d %s %04d %02d:%02d:%02d GMT", days[tm.tm_wday % 7],
                   tm.tm_mday, months[tm.tm_mon % 12], tm.tm_year + 1900, tm.tm_hour, tm.tm_min,
                   tm.tm_sec);
}

/*
 * conns' cut callback, on the sweeper's thread: a 408 problem written to
 * the socket directly (MHD can answer only from inside the handler, which a
 * slow request never reaches), then its log line and count, since MHD will
 * report the connection's end as an abort.
 */
static void on_cut(void *context, const struct conn_cut *cut)
{
    struct http_server *server = context;
    char request_id[HTTP_REQUEST_ID_MAX + 1];
    struct err err;
    bool header = strcmp(cut->code, "header-timeout") == 0;
    if (cut->request_id[0] != '\0')
        (void)snprintf(request_id, sizeof request_id, "%s", cut->request_id);
    else
        make_request_id(request_id);
    err_init(&err);
    if (header && cut->overflow)
        err_set(&err, ERR_INVALID, cut->code,
                "no request line and headers within %u s, all that a connection beyond "
                "--max-connections gets",
                HTTP_OVERFLOW_HEADER_SECONDS);
    else if (header)
        err_set(&err, ERR_INVALID, cut->code,
                "no request line and headers within %u s (--header-timeout)",
                server->config->header_timeout);
    else
        err_set(&err, ERR_INVALID, cut->code,
                "%zu bytes of the body in %.1f s: less than %zu bytes/s after the first %u s "
                "(--min-body-rate, --header-timeout)",
                cut->bytes_in, cut->seconds, server->config->min_body_rate,
                server->config->header_timeout);
    json_t *body = api_problem_body(&err, 408, request_id);
    err_free(&err);
    char *text = body != NULL ? json_dumps(body, JSON_COMPACT) : NULL;
    json_decref(body);
    size_t text_len = text != NULL ? strlen(text) : 0;
    size_t body_len = text != NULL ? text_len + 1 : 0; /* with a newline, as send_reply's */
    char date[40], head[512];
    http_date(date, sizeof date);
    int head_len = snprintf(head, sizeof head,
                            "HTTP/1.1 408 Request Timeout\r\n"
                            "Date: %s\r\n"
                            "Connection: close\r\n"
                            "Content-Type: application/problem+json\r\n"
                            "Content-Length: %zu\r\n"
                            "Cache-Control: no-cache\r\n"
                            "X-Request-ID: %s\r\n\r\n",
                            date, body_len, request_id);
    struct iovec parts[3] = {{head, (size_t)head_len}, {text, text_len}, {(void *)"\n", 1}};
    struct msghdr message = {.msg_iov = parts, .msg_iovlen = text != NULL ? 3 : 1};
    /* The socket is non-blocking and its send buffer empty (nothing is
     * being answered): the few hundred bytes go at once or not at all. */
    ssize_t sent = sendmsg(cut->fd, &message, MSG_DONTWAIT | MSG_NOSIGNAL);
    free(text);
    size_t bytes_out = sent > 0 ? (size_t)sent : 0;
    log_event("info", "request",
              json_pack("{s:s, s:s, s:s, s:s, s:i, s:s, s:f, s:I, s:I, s:b}", "request_id",
                        request_id, "method", cut->method, "route",
                        cut->route != NULL ? cut->route : METRICS_UNMATCHED, "path", "", "status",
                        408, "code", cut->code, "duration_ms", cut->seconds * 1000.0, "bytes_in",
                        (json_int_t)cut->bytes_in, "bytes_out", (json_int_t)bytes_out, "completed",
                        false));
    metrics_count_request(server->metrics, cut->route != NULL ? cut->route : METRICS_UNMATCHED,
                          cut->method, 408, cut->seconds, cut->bytes_in, bytes_out);
}

/*
 * precheck's refusal, inside libmicrohttpd's read of the connection: the
 * head libmicrohttpd would have refused in HTML is answered here as
 * problem+json, written to the socket directly, then logged and counted as
 * on_cut does (libmicrohttpd sees the end of input and closes). The
 * sweeper is told first, so that only one of them answers.
 */
static void on_precheck_refuse(void *context, const struct precheck_refusal *refusal)
{
    struct http_server *server = context;
    if (refusal->owner != NULL && !conn_refuse(server->conns, refusal->owner))
        return; /* the sweeper answered it already */
    char request_id[HTTP_REQUEST_ID_MAX + 1];
    struct err err;
    make_request_id(request_id);
    err_init(&err);
    err_set(&err, ERR_INVALID, refusal->code, "%s", refusal->detail);
    json_t *body = api_problem_body(&err, (unsigned)refusal->status, request_id);
    err_free(&err);
    char *text = body != NULL ? json_dumps(body, JSON_COMPACT) : NULL;
    json_decref(body);
    size_t text_len = text != NULL ? strlen(text) : 0;
    size_t body_len = text != NULL ? text_len + 1 : 0; /* with a newline, as send_reply's */
    const char *reason = MHD_get_reason_phrase_for((unsigned)refusal->status);
    char date[40], head[512];
    http_date(date, sizeof date);
    int head_len =
        snprintf(head, sizeof head,
                 "HTTP/1.1 %d %s\r\n"
                 "Date: %s\r\n"
                 "Connection: close\r\n"
                 "Content-Type: application/problem+json\r\n"
                 "Content-Length: %zu\r\n"
                 "Cache-Control: no-cache\r\n"
                 "X-Request-ID: %s\r\n\r\n",
                 refusal->status, reason != NULL ? reason : "", date, body_len, request_id);
    struct iovec parts[3] = {{head, (size_t)head_len}, {text, text_len}, {(void *)"\n", 1}};
    struct msghdr message = {.msg_iov = parts, .msg_iovlen = text != NULL ? 3 : 1};
    /* Non-blocking, and nothing else is being written to it: the few
     * hundred bytes go at once or not at all. */
    ssize_t sent = sendmsg(refusal->fd, &message, MSG_DONTWAIT | MSG_NOSIGNAL);
    free(text);
    shutdown(refusal->fd, SHUT_WR);
    size_t bytes_out = sent > 0 ? (size_t)sent : 0;
    log_event("info", "request",
              json_pack("{s:s, s:s, s:s, s:s, s:i, s:s, s:f, s:I, s:I, s:b}", "request_id",
                        request_id, "method", "", "route", METRICS_UNMATCHED, "path", "", "status",
                        refusal->status, "code", refusal->code, "duration_ms", 0.0, "bytes_in",
                        (json_int_t)0, "bytes_out", (json_int_t)bytes_out, "completed", false));
    metrics_count_request(server->metrics, METRICS_UNMATCHED, "", (unsigned)refusal->status, 0.0, 0,
                          bytes_out);
}

/* MHD's messages are printf formats of its own; the attribute tells clang's
 * -Wformat-nonliteral so (make fuzz builds server/ with clang). */
__attribute__((format(printf, 2, 0))) static void on_mhd_log(void *cls, const char *format,
                                                             va_list ap)
{
    char message[512];
    (void)cls;
    (void)vsnprintf(message, sizeof message, format, ap);
    size_t len = strlen(message);
    while (len > 0 && (message[len - 1] == '\n' || message[len - 1] == '\r'))
        message[--len] = '\0';
    log_event("warn", "libmicrohttpd", json_pack("{s:s}", "detail", message));
}

/*
 * Percent-decodes URLs and query arguments in place, as MHD's own does, but
 * turns %00 into DEL (0x7f): a NUL would silently cut the path short, while
 * DEL is refused by core/ as the control character it is.
 */
static size_t unescape(void *cls, struct MHD_Connection *connection, char *text)
{
    (void)cls;
    (void)connection;
    char *out = text;
    for (const char *in = text; *in != '\0'; in++) {
        if (in[0] == '%' && isxdigit((unsigned char)in[1]) && isxdigit((unsigned char)in[2])) {
            char hex[3] = {in[1], in[2], '\0'};
            char byte = (char)strtol(hex, NULL, 16);
            *out++ = byte == '\0' ? (char)0x7f : byte;
            in += 2;
        } else {
            *out++ = *in;
        }
    }
    *out = '\0';
    return (size_t)(out - text);
}

static int resolve_listen(const struct config *config, struct sockaddr_storage *address, bool *ipv6,
                          struct err *err)
{
    struct addrinfo hints = {0}, *result = NULL;
    char port[8];
    (void)snprintf(port, sizeof port, "%u", config->listen_port);
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_STREAM;
    hints.ai_flags = AI_PASSIVE | AI_NUMERICSERV;
    int rc = getaddrinfo(config->listen_host, port, &hints, &result);
    if (rc != 0 || result == NULL)
        return err_set(err, ERR_INVALID, "invalid-listen",
                       "--listen: cannot resolve the host \"%s\": %s", config->listen_host,
                       gai_strerror(rc));
    memcpy(address, result->ai_addr, result->ai_addrlen);
    *ipv6 = result->ai_family == AF_INET6;
    freeaddrinfo(result);
    return 0;
}

/* 127.0.0.0/8, ::1, and ::ffff:127.x.y.z: only this machine can connect. */
static bool is_loopback(const struct sockaddr_storage *address)
{
    if (address->ss_family == AF_INET) {
        const struct sockaddr_in *in = (const struct sockaddr_in *)address;
        return (ntohl(in->sin_addr.s_addr) >> 24) == 127;
    }
    if (address->ss_family == AF_INET6) {
        const struct in6_addr *in6 = &((const struct sockaddr_in6 *)address)->sin6_addr;
        return IN6_IS_ADDR_LOOPBACK(in6) || (IN6_IS_ADDR_V4MAPPED(in6) && in6->s6_addr[12] == 127);
    }
    return false;
}

/*
 * MHD stops accepting while accept() fails for want of descriptors, which
 * would leave the overflow unanswered in the listen queue: the soft limit
 * is raised (within the hard one) to cover every connection MHD may hold,
 * the cache's files and the threads' own. A limit that cannot be raised
 * enough is said at start-up rather than found under load.
 */
static void ensure_descriptors(unsigned connections, unsigned threads)
{
    struct rlimit limit;
    if (getrlimit(RLIMIT_NOFILE, &limit) != 0)
        return;
    rlim_t want = (rlim_t)connections + 64 + 4 * (rlim_t)threads;
    if (limit.rlim_cur >= want)
        return;
    rlim_t was = limit.rlim_cur;
    limit.rlim_cur =
        limit.rlim_max == RLIM_INFINITY || limit.rlim_max >= want ? want : limit.rlim_max;
    if (limit.rlim_cur > was && setrlimit(RLIMIT_NOFILE, &limit) != 0)
        limit.rlim_cur = was;
    if (limit.rlim_cur < want)
        log_event("warn", "too few file descriptors",
                  json_pack("{s:I, s:I, s:s}", "open_files_limit", (json_int_t)limit.rlim_cur,
                            "wanted", (json_int_t)want, "detail",
                            "RLIMIT_NOFILE is below what --max-connections and its overflow "
                            "need: lower --max-connections or raise the limit (LimitNOFILE=, "
                            "ulimit -n)"));
}

/* ---- what handlers get of the server (struct api_services) ------------- */

static void notify_change_hook(void *context)
{
    notify_change(context);
}

static bool services_draining(void *context)
{
    struct http_server *server = context;
    return atomic_load(&server->draining);
}

static bool services_stopping(void *context)
{
    struct http_server *server = context;
    return atomic_load(&server->shutting_down);
}

/* Takes one of `max` slots counted by `counter`. */
static bool take_slot(_Atomic unsigned *counter, unsigned max)
{
    unsigned now = atomic_load(counter);
    while (now < max)
        if (atomic_compare_exchange_weak(counter, &now, now + 1))
            return true;
    return false;
}

static bool services_slot_take(void *context, enum api_slot slot)
{
    struct http_server *server = context;
    if (slot == API_SLOT_CHANGE_WAITER)
        return take_slot(&server->change_waiters, server->config->max_change_waiters);
    return take_slot(&server->snapshots, server->config->max_snapshots);
}

static void services_slot_give(void *context, enum api_slot slot)
{
    struct http_server *server = context;
    atomic_fetch_sub(slot == API_SLOT_CHANGE_WAITER ? &server->change_waiters : &server->snapshots,
                     1);
}

/* What /metrics reads of this layer: requests, connections, waiting work,
 * the follower. */
static void services_gauges(void *context, struct metrics_snapshot *snapshot)
{
    struct http_server *server = context;
    snapshot->start_time = server->start_time;
    snapshot->in_flight = atomic_load(&server->in_flight);
    snapshot->draining = atomic_load(&server->draining);
    snapshot->change_waiters = atomic_load(&server->change_waiters);
    snapshot->snapshots_running = atomic_load(&server->snapshots);
    const union MHD_DaemonInfo *info =
        MHD_get_daemon_info(server->daemon, MHD_DAEMON_INFO_CURRENT_CONNECTIONS);
    if (info != NULL)
        snapshot->open_connections = (long long)info->num_connections;
    if (server->follow != NULL) {
        struct follow_stats following;
        follow_stats(server->follow, &following);
        snapshot->has_follow = true;
        snapshot->follow_applied = following.applied;
        snapshot->follow_failures = following.failures;
        snapshot->follow_failing = following.failing;
    }
}

/* The change feed's position of the served cache, for the follower. */
static int follow_position(void *context, long long *latest, char cache_id[64], struct err *err)
{
    struct http_server *server = context;
    return workers_cache_position(server->workers, latest, cache_id, err);
}

/*
 * A follower's swap: `new_path` (a complete cache file, checked) is renamed
 * over the served cache file; connections are reopened on it (each
 * thread's at its next request), compiled rigs are dropped, and long polls
 * are woken. Requests already running finish on the file they opened,
 * which stays readable until they let go of it. Errors: ERR_INTERNAL
 * "snapshot-failed" (the rename or the reopen failed; the old file is
 * still served).
 */
static int follow_swap(void *context, const char *new_path, struct err *err)
{
    struct http_server *server = context;
    unsigned long old = 0;
    if (workers_swap(server->workers, new_path, &old, err) != 0)
        return -1;
    notify_change(server);
    /* A request that started on the old file may still build a rig from
     * it and keep it; once they are done, rigs are dropped again. */
    double give_up = monotonic_seconds() + server->config->limits.query_seconds + 1.0;
    while (atomic_load(&server->active[old & 1]) > 0 && monotonic_seconds() < give_up &&
           !atomic_load(&server->shutting_down)) {
        struct timespec pause = {0, 10 * 1000 * 1000};
        nanosleep(&pause, NULL);
    }
    workers_drop_rigs(server->workers);
    return 0;
}

int http_start(const struct config *config, struct http_server **out, unsigned *bound_port,
               struct err *err)
{
    struct http_server *server = calloc(1, sizeof *server);
    struct sockaddr_storage address;
    bool ipv6 = false;
    if (server == NULL)
        return err_nomem(err);
    server->config = config;
    server->quiesced_fd = -1;
    struct timespec now;
    clock_gettime(CLOCK_REALTIME, &now);
    server->start_time = (double)now.tv_sec + (double)now.tv_nsec / 1e9;
    atomic_init(&server->in_flight, 0);
    atomic_init(&server->draining, false);
    pthread_mutex_init(&server->park_lock, NULL);
    pthread_condattr_t park_attr;
    pthread_condattr_init(&park_attr);
    pthread_condattr_setclock(&park_attr, CLOCK_MONOTONIC);
    pthread_cond_init(&server->park_cond, &park_attr);
    pthread_condattr_destroy(&park_attr);
    /* Configuration problems first, before anything is created on disk. */
    if (resolve_listen(config, &address, &ipv6, err) != 0)
        goto fail;
    /* Read-only, there is no write to guard. */
    if (config->token == NULL && !config->allow_anonymous_writes && !config->read_only &&
        !is_loopback(&address)) {
        err_set(err, ERR_INVALID, "insecure-listen",
                "--listen %s is not a loopback address and no --token-file is set, so anyone "
                "who can reach it could change the cache; give --token-file (or "
                "--allow-anonymous-writes to accept that)",
                config->listen_host);
        goto fail;
    }
    if (access_new(config, is_loopback(&address), &server->access, err) != 0)
        goto fail;
    if (config->token != NULL) {
        struct sha256 ctx;
        sha256_init(&ctx);
        sha256_update(&ctx, config->token, strlen(config->token));
        sha256_final(&ctx, server->token_digest);
        server->has_token = true;
    }
    const char *names[ROUTE_COUNT];
    for (size_t i = 0; i < ROUTE_COUNT; i++)
        names[i] = routes[i].name;
    if (metrics_create(names, ROUTE_COUNT, &server->metrics) != 0) {
        err_nomem(err);
        goto fail;
    }
    /* Read-only, nothing is ingested from the roots (that is a write): a
     * replica need not mount them. */
    if (roots_open(config->content_roots, config->read_only ? 0 : config->content_root_count,
                   &server->roots, err) != 0)
        goto fail;
    if (config->read_only && config->content_root_count > 0)
        log_event("info", "content roots unused",
                  json_pack("{s:s}", "detail",
                            "a read-only dsond never ingests from its content roots (that would "
                            "write the cache); they are not opened"));
    /* Every write goes through the workers' one writer, so its listener
     * sees every change a compiled rig could depend on, and wakes long polls. */
    if (workers_open(config, server->roots, notify_change_hook, server, &server->workers, err) != 0)
        goto fail;
    if (scan_job_new(server->roots, &config->limits, server->workers, &server->scan, err) != 0)
        goto fail;
    server->services = (struct api_services){
        .workers = server->workers,
        .scan = server->scan,
        .metrics = server->metrics,
        .context = server,
        .draining = services_draining,
        .stopping = services_stopping,
        .slot_take = services_slot_take,
        .slot_give = services_slot_give,
        .gauges = services_gauges,
    };
    if (pthread_create(&server->waker, NULL, waker_main, server) != 0) {
        err_set(err, ERR_INTERNAL, "internal", "cannot start the waker thread");
        goto fail;
    }
    server->waker_started = true;

    long cpus = sysconf(_SC_NPROCESSORS_ONLN);
    unsigned threads = config->threads != 0 ? config->threads : (unsigned)(cpus > 0 ? cpus : 1);
    unsigned connection_limit =
        config->max_connections + HTTP_OVERFLOW_SLOTS(config->max_connections);
    ensure_descriptors(connection_limit, threads);
    struct conns_options guard = {
        .header_seconds = config->header_timeout,
        .overflow_seconds = config->header_timeout < HTTP_OVERFLOW_HEADER_SECONDS
                                ? config->header_timeout
                                : HTTP_OVERFLOW_HEADER_SECONDS,
        .min_body_rate = config->min_body_rate,
        .max_connections = config->max_connections,
        .cut = on_cut,
        .context = server,
    };
    if (conns_start(&guard, &server->conns, err) != 0)
        goto fail;
    struct precheck_options heads = {
        .max_head_bytes = config->max_head_bytes,
        .max_target_bytes = config->max_target_bytes,
        .refuse = on_precheck_refuse,
        .context = server,
    };
    if (precheck_start(&heads, err) != 0)
        goto fail;
    /* MHD_USE_ITC is what MHD_quiesce_daemon needs. poll, not epoll: with
     * an epoll thread pool, libmicrohttpd 0.9.75's quiesce removes the
     * listening socket from each worker's epoll set while the worker may be
     * removing it too, and aborts the process when it loses that race
     * ("Failed to remove listen FD from epoll set"). With poll, quiesce only
     * tells the workers, through the ITC, to stop watching the socket. */
    /* MHD_ALLOW_SUSPEND_RESUME: long polls and snapshot copies park their
     * connection instead of a worker thread (see park()). */
    unsigned flags = MHD_USE_INTERNAL_POLLING_THREAD | MHD_USE_POLL | MHD_USE_ERROR_LOG |
                     MHD_USE_ITC | MHD_ALLOW_SUSPEND_RESUME;
    if (ipv6)
        flags |= MHD_USE_IPv6;
    struct MHD_OptionItem options[14];
    size_t count = 0;
    /* The logger goes first, or MHD prints its earlier messages itself. */
    options[count++] =
        (struct MHD_OptionItem){MHD_OPTION_EXTERNAL_LOGGER, (intptr_t)on_mhd_log, NULL};
    options[count++] = (struct MHD_OptionItem){MHD_OPTION_SOCK_ADDR, 0, &address};
    options[count++] =
        (struct MHD_OptionItem){MHD_OPTION_UNESCAPE_CALLBACK, (intptr_t)unescape, NULL};
    /* A pool of one is no pool (MHD warns); one thread runs in the poller. */
    if (threads > 1)
        options[count++] =
            (struct MHD_OptionItem){MHD_OPTION_THREAD_POOL_SIZE, (intptr_t)threads, NULL};
    /* MHD's own limit sits above --max-connections: at it MHD stops
     * accepting, and what it does not accept waits unanswered. */
    options[count++] =
        (struct MHD_OptionItem){MHD_OPTION_CONNECTION_LIMIT, (intptr_t)connection_limit, NULL};
    /* Past it MHD closes the connection at once, unanswered: a client that
     * opens that many is not owed one, and the slot stays free. */
    if (config->max_connections_per_ip > 0)
        options[count++] = (struct MHD_OptionItem){MHD_OPTION_PER_IP_CONNECTION_LIMIT,
                                                   (intptr_t)config->max_connections_per_ip, NULL};
    options[count++] =
        (struct MHD_OptionItem){MHD_OPTION_NOTIFY_CONNECTION, (intptr_t)on_connection, server};
    options[count++] =
        (struct MHD_OptionItem){MHD_OPTION_URI_LOG_CALLBACK, (intptr_t)on_request_line, server};
    options[count++] = (struct MHD_OptionItem){MHD_OPTION_CONNECTION_TIMEOUT,
                                               (intptr_t)config->limits.request_seconds, NULL};
    options[count++] = (struct MHD_OptionItem){MHD_OPTION_CONNECTION_MEMORY_LIMIT,
                                               (intptr_t)HTTP_CONNECTION_MEMORY, NULL};
    options[count++] =
        (struct MHD_OptionItem){MHD_OPTION_NOTIFY_COMPLETED, (intptr_t)on_completed, server};
    options[count++] = (struct MHD_OptionItem){MHD_OPTION_END, 0, NULL};
    server->daemon = MHD_start_daemon(flags, 0, NULL, NULL, on_request, server, MHD_OPTION_ARRAY,
                                      options, MHD_OPTION_END);
    if (server->daemon == NULL) {
        err_set(err, ERR_INTERNAL, "listen-failed", "cannot listen on %s:%u (%s)",
                config->listen_host, config->listen_port, strerror(errno));
        goto fail;
    }
    const union MHD_DaemonInfo *info =
        MHD_get_daemon_info(server->daemon, MHD_DAEMON_INFO_BIND_PORT);
    *bound_port = info != NULL ? info->port : config->listen_port;
    if (config->follow_url != NULL) {
        struct follow_hooks hooks = {follow_position, follow_swap, server};
        if (follow_start(config->follow_url, config->db_path, config->max_snapshot_bytes,
                         config->follow_interval, &hooks, &server->follow, err) != 0)
            goto fail;
    }
    *out = server;
    return 0;
fail:
    http_stop(server);
    return -1;
}

void http_drain_begin(struct http_server *server)
{
    atomic_store(&server->draining, true);
    /* Long polls answer now, with what they have. */
    notify_change(server);
}

long http_in_flight(struct http_server *server)
{
    return atomic_load(&server->in_flight);
}

long http_pending(struct http_server *server)
{
    return atomic_load(&server->in_flight) + conns_fresh(server->conns, HTTP_FRESH_SECONDS);
}

void http_cut(struct http_server *server)
{
    stop_request();
    atomic_store(&server->cut, true);
    atomic_store(&server->draining, true);
}

/*
 * A classic BPF filter on the listening socket that drops every segment
 * without ACK, that is the SYNs of new connections: no handshake starts
 * any more, while those under way complete (their ACKs pass) and are
 * accepted. A TCP socket's filter sees the segment from its TCP header on;
 * byte 13 holds the flags, ACK being 0x10.
 */
static void refuse_new_handshakes(int fd)
{
    struct sock_filter code[] = {
        BPF_STMT(BPF_LD | BPF_B | BPF_ABS, 13),
        BPF_JUMP(BPF_JMP | BPF_JSET | BPF_K, 0x10, 0, 1),
        BPF_STMT(BPF_RET | BPF_K, 0xffffffffu),
        BPF_STMT(BPF_RET | BPF_K, 0),
    };
    struct sock_fprog program = {(unsigned short)(sizeof code / sizeof code[0]), code};
    if (setsockopt(fd, SOL_SOCKET, SO_ATTACH_FILTER, &program, sizeof program) != 0)
        log_event("warn", "cannot filter new connections",
                  json_pack("{s:s}", "detail", strerror(errno)));
}

int http_quiesce(struct http_server *server, struct err *err)
{
    http_drain_begin(server);
    /* A running scan stops between two files; http_stop joins it. */
    scan_job_cancel(server->scan);
    if (server->quiesced_fd >= 0)
        return 0;
    /* Closing a listener resets the connections in its accept queue, whose
     * clients have sent their requests: first no new handshakes, then a
     * moment for libmicrohttpd to accept those under way. */
    const union MHD_DaemonInfo *listening =
        MHD_get_daemon_info(server->daemon, MHD_DAEMON_INFO_LISTEN_FD);
    if (listening != NULL && listening->listen_fd != MHD_INVALID_SOCKET) {
        refuse_new_handshakes(listening->listen_fd);
        struct timespec settle = {0, HTTP_QUIESCE_SETTLE_MS * 1000000L};
        nanosleep(&settle, NULL);
    }
    MHD_socket fd = MHD_quiesce_daemon(server->daemon);
    if (fd == MHD_INVALID_SOCKET)
        return err_set(err, ERR_INTERNAL, "quiesce-failed", "cannot stop accepting connections");
    server->quiesced_fd = fd;
    /* What the settle left in the accept queue is handed to libmicrohttpd
     * by hand: no new handshake can join the queue now, so it empties. */
    int flags = fcntl(fd, F_GETFL);
    if (flags >= 0 && fcntl(fd, F_SETFL, flags | O_NONBLOCK) == 0) {
        for (;;) {
            struct sockaddr_storage peer;
            socklen_t peer_len = sizeof peer;
            int client = accept(fd, (struct sockaddr *)&peer, &peer_len);
            if (client < 0 && errno == EINTR)
                continue;
            if (client < 0)
                break;
            fcntl(client, F_SETFD, FD_CLOEXEC);
            /* On failure libmicrohttpd has closed the socket itself. */
            if (MHD_add_connection(server->daemon, client, (struct sockaddr *)&peer, peer_len) !=
                MHD_YES)
                log_event("warn", "a connection queued at the stop was dropped",
                          json_pack("{s:s}", "detail", strerror(errno)));
        }
    }
    /* MHD's threads may still hold the descriptor until MHD_stop_daemon, so
     * it is not closed yet; shutting it down makes the kernel refuse new
     * connections now instead of queueing them until the exit. */
    shutdown(fd, SHUT_RDWR);
    return 0;
}

void http_stop(struct http_server *server)
{
    if (server == NULL)
        return;
    atomic_store(&server->shutting_down, true);
    /* The follower first: it may be swapping the cache file. */
    follow_stop(server->follow);
    server->follow = NULL;
    if (server->scan != NULL)
        scan_job_stop(server->scan);
    /* MHD must not be stopped with suspended connections: every parked
     * request is resumed (and answers, being told the server stops), and
     * nothing parks any more. */
    pthread_mutex_lock(&server->park_lock);
    server->park_closed = true;
    unpark_all_locked(server);
    pthread_cond_broadcast(&server->park_cond);
    pthread_mutex_unlock(&server->park_lock);
    if (server->waker_started)
        pthread_join(server->waker, NULL);
    /* Waits for handlers that are running: an ingest in its transaction
     * commits or rolls back whole before the cache is closed below. */
    if (server->daemon != NULL)
        MHD_stop_daemon(server->daemon);
    precheck_stop();
    /* After the daemon: every connection has been closed and told. */
    conns_stop(server->conns);
    if (server->quiesced_fd >= 0)
        close(server->quiesced_fd);
    scan_job_free(server->scan);
    workers_free(server->workers);
    roots_free(server->roots);
    access_free(server->access);
    metrics_free(server->metrics);
    pthread_cond_destroy(&server->park_cond);
    pthread_mutex_destroy(&server->park_lock);
    memset(server->token_digest, 0, sizeof server->token_digest);
    free(server);
}
