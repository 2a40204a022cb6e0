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
    struct http_server *server;
    void *connection;           /* opaque: use api_query_arg / api_query_foreach */
};

struct api_reply {
    unsigned status;
    json_t *body;       /* owned; NULL for an empty body */
    char *text;         /* owned: a JSON body already written (wins over body), or NULL */
    size_t text_len;
    char tag[65];       /* the ETag's hex when core computed one, else "" (the body's SHA-256);
                         * for a write, the stored file's sha256 */
    bool is_problem;    /* body is application/problem+json */
    char *location;     /* owned: the Location of a 201 (an absolute path), or NULL */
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

/*
 * Every value of request header `name` (case-insensitive), joined with
 * ", " as one list: new (free), or NULL when the request has none (or
 * memory ran out).
 */
char *api_header(const struct api_request *request, const char *name);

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
