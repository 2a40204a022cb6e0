/*
 * api: what an HTTP handler sees of a request and gives back as a reply.
 *
 * Handlers are thin: they read parameters, make one core/ call and put its
 * JSON (or its error) into the reply. Nothing here knows DSON; nothing in
 * core/ knows HTTP. Statuses come from error kinds in one place
 * (api_status_for).
 */
#ifndef DSOND_API_H
#define DSOND_API_H

#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>

#include "cache.h"
#include "config.h"
#include "err.h"
#include "limits.h"
#include "rig_cache.h"

struct metrics;
struct metrics_snapshot;
struct scan_job;
struct workers;

/* Bounded kinds of waiting work a handler holds a slot of while it runs. */
enum api_slot {
    API_SLOT_CHANGE_WAITER, /* a long poll of the change feed (--max-change-waiters) */
    API_SLOT_SNAPSHOT,      /* a snapshot copy (--max-snapshots) */
};

/*
 * What handlers may use of the server that runs them: filled by http.c,
 * which owns every pointer and keeps it valid until the server is freed
 * (after its last request). The hooks are http.c's, called with `context`;
 * handlers call them through the api_* functions below.
 */
struct api_services {
    struct workers *workers; /* the cache connections (workers.h) */
    struct scan_job *scan;   /* the background scan (scan_job.h) */
    struct metrics *metrics; /* the request counters (metrics.h) */
    void *context;
    bool (*draining)(void *context); /* a stop signal arrived */
    bool (*stopping)(void *context); /* the server is being freed */
    bool (*slot_take)(void *context, enum api_slot slot);
    void (*slot_give)(void *context, enum api_slot slot);
    /* Fills what the HTTP layer counts (requests, connections, start
     * time, waiting work, the follower) into `snapshot`. */
    void (*gauges)(void *context, struct metrics_snapshot *snapshot);
};

struct api_request {
    const char *method;
    const char *path;          /* decoded URL path */
    const char *subpath;       /* decoded rest after a prefix route ("/v1/files/"), or "" */
    const unsigned char *body; /* NULL when empty */
    size_t body_len;
    const struct limits *limits;
    const struct config *config;
    const struct api_services *services; /* borrowed, outlives the request */
    void *connection;                    /* opaque: use api_query_arg / api_query_foreach */
    /* A handler that parks (api_reply_park) is called again for the same
     * request; what it keeps meanwhile is *state, freed by *state_free (may
     * be NULL) when the request ends, however it ends. */
    void **state;
    void (**state_free)(void *state);
    bool resumed;   /* called again after a park */
    bool timed_out; /* ... and the park's seconds have passed */
    bool draining;  /* the server is stopping: answer now */
};

/* A response header a handler adds (both strings static). */
struct api_header {
    const char *name;
    const char *value;
};
#define API_REPLY_HEADERS    4
#define API_HEADER_VALUE_MAX 120

struct api_reply {
    unsigned status;
    json_t *body; /* owned; NULL for an empty body */
    char *text;   /* owned: a body already written (wins over body), or NULL */
    size_t text_len;
    const char *content_type; /* of `text` when it is not JSON (static), or NULL */
    struct api_header headers[API_REPLY_HEADERS]; /* extra headers; unused ones NULL */
    char tag[65];    /* the ETag's hex when core computed one, else "" (the body's SHA-256);
                      * for a write, the stored file's sha256 */
    bool is_problem; /* body is application/problem+json */
    char *location;  /* owned: the Location of a 201 (the resource made) or a 202 (its
                      * job's status), an absolute path; or NULL */
    /* Answer later: park the request (see api_reply_park). */
    bool park;
    double park_seconds;
    /* A file answer (api_reply_file): fd is owned and sent as the body,
     * with content_type. */
    bool is_file;
    int fd;
    unsigned long long fd_size;
    /* Values api_reply_header copied, which headers[] point into. */
    char header_values[API_REPLY_HEADERS][API_HEADER_VALUE_MAX];
};

/*
 * A handler that takes its body as it arrives rather than whole (uploads:
 * memory bounded by what the cache keeps, not by the body). For a request
 * the server calls open once the head is in (request->body is NULL), feed
 * for each piece of the body as libmicrohttpd hands it over, then close
 * once the body is complete, which sets the reply. Whenever the request
 * ends otherwise (the client left, the body was cut or too large, open or
 * feed refused it), discard is called instead of close; it accepts NULL.
 * open and feed return 0, or -1 with the reply set: the rest of the body is
 * then read and dropped, and that reply sent.
 */
struct api_stream {
    int (*open)(const struct api_request *request, void **state, struct api_reply *reply);
    int (*feed)(void *state, const unsigned char *data, size_t len, struct api_reply *reply);
    void (*close)(void *state, const struct api_request *request, struct api_reply *reply);
    void (*discard)(void *state);
};

/* One query-string argument (decoded), or NULL. The first one when repeated. */
const char *api_query_arg(const struct api_request *request, const char *name);

/* Calls fn for every query argument in order (value NULL for "?flag").
 * Stops early when fn returns non-zero and returns that value. */
int api_query_foreach(const struct api_request *request,
                      int (*fn)(void *context, const char *key, const char *value), void *context);

/* The server's compiled rigs, shared by every thread. */
struct rig_cache *api_rig_cache(const struct api_request *request);

/*
 * Every value of request header `name` (case-insensitive), joined with
 * ", " as one list: new (free), or NULL when the request has none (or
 * memory ran out).
 */
char *api_header(const struct api_request *request, const char *name);

/* The same for a libmicrohttpd connection (struct MHD_Connection *,
 * borrowed), for the HTTP layer before a request reaches a handler. */
char *api_connection_header(void *connection, const char *name);

/* The calling thread's read connection to the cache (opened on first use). */
struct cache *api_reader(const struct api_request *request, struct err *err);

/* The storage reserve of the server's cache (reserve.h), shared. */
struct reserve *api_reserve(const struct api_request *request);

/* The single writer connection, locked; pair with api_writer_unlock. */
struct cache *api_writer_lock(const struct api_request *request, struct err *err);
void api_writer_unlock(const struct api_request *request);

/* The background scan (borrowed). */
struct scan_job *api_scan_job(const struct api_request *request);

/* The request counters of /metrics (borrowed). */
struct metrics *api_metrics(const struct api_request *request);

/* Fills what the HTTP layer counts into `snapshot` (metrics.h). Cannot fail. */
void api_gauges(const struct api_request *request, struct metrics_snapshot *snapshot);

/* Whether the server began to stop (readiness turns 503 then). */
bool api_draining(const struct api_services *services);

/* Whether the server is being freed: long work (a snapshot copy, a bundle)
 * gives up. */
bool api_stopping(const struct api_services *services);

/* Takes one slot of `slot`'s kind: false when all are in use. A slot taken
 * is given back with api_slot_give, once. */
bool api_slot_take(const struct api_services *services, enum api_slot slot);
void api_slot_give(const struct api_services *services, enum api_slot slot);

/* HTTP status for an error kind. */
unsigned api_status_for(enum err_kind kind);

/* Sets a JSON reply; steals `body`. A NULL body (out of memory) becomes a 500. */
void api_reply_json(struct api_reply *reply, unsigned status, json_t *body);

/* Sets a JSON reply from text core wrote; steals `text` (ends in a newline). */
void api_reply_text(struct api_reply *reply, unsigned status, char *text, size_t len);

/* Sets a reply of another media type (an SVG picture, an HTML page) from
 * `text`, stolen; `content_type` is static. */
void api_reply_document(struct api_reply *reply, unsigned status, char *text, size_t len,
                        const char *content_type);

/* Sets a problem+json reply from `err` (borrowed). */
void api_reply_error(struct api_reply *reply, const struct err *err);

/*
 * No answer yet: the request is parked, its connection suspended (holding
 * no worker thread), and the handler is called again, with `resumed`, when
 * a write to the cache commits, after `seconds` (then `timed_out`), or when
 * the server begins to stop (`draining`: a handler must answer then; a
 * park is answered 503 draining). A wake-up may come early (any write
 * counts): the handler looks again and may park again.
 */
void api_reply_park(struct api_reply *reply, double seconds);

/* Sets a file answer: `fd` (stolen; read from its start, `size` bytes) with
 * `content_type` (static). */
void api_reply_file(struct api_reply *reply, unsigned status, int fd, unsigned long long size,
                    const char *content_type);

/* Adds a response header: `name` static, `value` copied (cut to
 * API_HEADER_VALUE_MAX - 1 bytes); dropped beyond API_REPLY_HEADERS, whose
 * caller knows how many it adds. */
void api_reply_header(struct api_reply *reply, const char *name, const char *value);
/* The same with a status of HTTP's own that no error kind maps to (412). */
void api_reply_status_error(struct api_reply *reply, unsigned status, const struct err *err);

/*
 * `body` as answers carry it: compact JSON, doubles with 17 significant
 * digits, a newline at the end. New (free) with *len bytes; NULL when
 * memory runs out.
 */
char *api_json_text(const json_t *body, size_t *len);

/* Builds a problem+json body (new) for `err` with `status` and `request_id`. */
json_t *api_problem_body(const struct err *err, unsigned status, const char *request_id);

#endif
