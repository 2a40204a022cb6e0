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

struct http_server;

struct api_request {
    const char *method;
    const char *path;           /* decoded URL path */
    const char *subpath;        /* decoded rest after a prefix route ("/v1/files/"), or "" */
    const unsigned char *body;  /* NULL when empty */
    size_t body_len;
    const struct limits *limits;
    const struct config *config;
    struct http_server *server;
    void *connection;           /* opaque: use api_query_arg / api_query_foreach */
    /* A handler that parks (api_reply_park) is called again for the same
     * request; what it keeps meanwhile is *state, freed by *state_free (may
     * be NULL) when the request ends, however it ends. */
    void **state;
    void (**state_free)(void *state);
    bool resumed;               /* called again after a park */
    bool timed_out;             /* ... and the park's seconds have passed */
    bool draining;              /* the server is stopping: answer now */
};

/* An extra response header (name and value copied). */
struct api_header {
    char name[40];
    char value[120];
};
#define API_REPLY_HEADERS 4

struct api_reply {
    unsigned status;
    json_t *body;       /* owned; NULL for an empty body */
    char *text;         /* owned: a JSON body already written (wins over body), or NULL */
    size_t text_len;
    char tag[65];       /* the ETag's hex when core computed one, else "" (the body's SHA-256) */
    bool is_problem;    /* body is application/problem+json */
    /* Answer later: park the request (see api_reply_park). */
    bool park;
    double park_seconds;
    /* A file answer (api_reply_file): fd is owned and sent as the body. */
    bool is_file;
    int fd;
    unsigned long long fd_size;
    const char *content_type; /* static; for a file answer */
    struct api_header headers[API_REPLY_HEADERS];
    size_t header_count;
};

/* One query-string argument (decoded), or NULL. The first one when repeated. */
const char *api_query_arg(const struct api_request *request, const char *name);

/* Calls fn for every query argument in order (value NULL for "?flag").
 * Stops early when fn returns non-zero and returns that value. */
int api_query_foreach(const struct api_request *request,
                      int (*fn)(void *context, const char *key, const char *value),
                      void *context);

/* The server's compiled rigs, shared by every thread. */
struct rig_cache *api_rig_cache(const struct api_request *request);

/* The calling thread's read connection to the cache (opened on first use). */
struct cache *api_reader(const struct api_request *request, struct err *err);

/* The single writer connection, locked; pair with api_writer_unlock. */
struct cache *api_writer_lock(const struct api_request *request, struct err *err);
void api_writer_unlock(const struct api_request *request);

/* HTTP status for an error kind. */
unsigned api_status_for(enum err_kind kind);

/* Sets a JSON reply; steals `body`. A NULL body (out of memory) becomes a 500. */
void api_reply_json(struct api_reply *reply, unsigned status, json_t *body);

/* Sets a JSON reply from text core wrote; steals `text` (ends in a newline). */
void api_reply_text(struct api_reply *reply, unsigned status, char *text, size_t len);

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

/* Adds a response header (dropped beyond API_REPLY_HEADERS; the caller
 * knows how many it adds). */
void api_reply_header(struct api_reply *reply, const char *name, const char *value);

/* Builds a problem+json body (new) for `err` with `status` and `request_id`. */
json_t *api_problem_body(const struct err *err, unsigned status, const char *request_id);

#endif
