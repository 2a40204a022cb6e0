/*
 * api: what handlers see of a request (its query and headers, read from
 * libmicrohttpd's connection; the server's services), replies, problem
 * bodies, and the status of each error kind.
 */
#include "api.h"

#include <microhttpd.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "workers.h"

const char *api_query_arg(const struct api_request *request, const char *name)
{
    return MHD_lookup_connection_value(request->connection, MHD_GET_ARGUMENT_KIND, name);
}

struct foreach_context {
    int (*fn)(void *, const char *, const char *);
    void *context;
    int result;
};

static enum MHD_Result foreach_argument(void *cls, enum MHD_ValueKind kind, const char *key,
                                        const char *value)
{
    struct foreach_context *fc = cls;
    (void)kind;
    fc->result = fc->fn(fc->context, key, value);
    return fc->result == 0 ? MHD_YES : MHD_NO;
}

int api_query_foreach(const struct api_request *request,
                      int (*fn)(void *context, const char *key, const char *value), void *context)
{
    struct foreach_context fc = {fn, context, 0};
    MHD_get_connection_values(request->connection, MHD_GET_ARGUMENT_KIND, foreach_argument, &fc);
    return fc.result;
}

/* Every value of one header joined (RFC 9110 5.3: repeated lines are one list). */
struct joined {
    const char *name;
    char *text;
    bool failed;
};

static enum MHD_Result join_header(void *cls, enum MHD_ValueKind kind, const char *key,
                                   const char *value)
{
    struct joined *j = cls;
    (void)kind;
    if (key == NULL || value == NULL || strcasecmp(key, j->name) != 0 || j->failed)
        return MHD_YES;
    size_t had = j->text != NULL ? strlen(j->text) : 0, add = strlen(value);
    char *bigger = realloc(j->text, had + add + 3);
    if (bigger == NULL) {
        j->failed = true;
        return MHD_NO;
    }
    if (had > 0) {
        memcpy(bigger + had, ", ", 2);
        had += 2;
    }
    memcpy(bigger + had, value, add + 1);
    j->text = bigger;
    return MHD_YES;
}

char *api_connection_header(void *connection, const char *name)
{
    struct joined j = {name, NULL, false};
    MHD_get_connection_values(connection, MHD_HEADER_KIND, join_header, &j);
    if (j.failed) {
        free(j.text);
        return NULL;
    }
    return j.text;
}

char *api_header(const struct api_request *request, const char *name)
{
    return api_connection_header(request->connection, name);
}

struct rig_cache *api_rig_cache(const struct api_request *request)
{
    return workers_rigs(request->services->workers);
}

struct cache *api_reader(const struct api_request *request, struct err *err)
{
    return workers_reader(request->services->workers, err);
}

struct reserve *api_reserve(const struct api_request *request)
{
    return workers_reserve(request->services->workers);
}

struct cache *api_writer_lock(const struct api_request *request, struct err *err)
{
    (void)err;
    return workers_writer_lock(request->services->workers);
}

void api_writer_unlock(const struct api_request *request)
{
    workers_writer_unlock(request->services->workers);
}

struct scan_job *api_scan_job(const struct api_request *request)
{
    return request->services->scan;
}

struct metrics *api_metrics(const struct api_request *request)
{
    return request->services->metrics;
}

void api_gauges(const struct api_request *request, struct metrics_snapshot *snapshot)
{
    request->services->gauges(request->services->context, snapshot);
}

bool api_draining(const struct api_services *services)
{
    return services->draining(services->context);
}

bool api_stopping(const struct api_services *services)
{
    return services->stopping(services->context);
}

bool api_slot_take(const struct api_services *services, enum api_slot slot)
{
    return services->slot_take(services->context, slot);
}

void api_slot_give(const struct api_services *services, enum api_slot slot)
{
    services->slot_give(services->context, slot);
}

unsigned api_status_for(enum err_kind kind)
{
    switch (kind) {
    case ERR_NONE:
        return 200;
    case ERR_INVALID:
        return 400;
    case ERR_UNPROCESSABLE:
        return 422;
    case ERR_TOO_LARGE:
        return 413;
    case ERR_TOO_LONG:
        return 414;
    case ERR_NOT_FOUND:
        return 404;
    case ERR_CONFLICT:
        return 409;
    case ERR_GONE:
        return 410;
    case ERR_UNAVAILABLE:
        return 503;
    case ERR_NO_SPACE:
        return 507;
    case ERR_INTERNAL:
        return 500;
    }
    return 500;
}

static const char *title_for(unsigned status)
{
    switch (status) {
    case 400:
        return "Bad Request";
    case 401:
        return "Unauthorized";
    case 403:
        return "Forbidden";
    case 404:
        return "Not Found";
    case 405:
        return "Method Not Allowed";
    case 406:
        return "Not Acceptable";
    case 408:
        return "Request Timeout";
    case 409:
        return "Conflict";
    case 410:
        return "Gone";
    case 411:
        return "Length Required";
    case 412:
        return "Precondition Failed";
    case 413:
        return "Content Too Large";
    case 414:
        return "URI Too Long";
    case 415:
        return "Unsupported Media Type";
    case 421:
        return "Misdirected Request";
    case 422:
        return "Unprocessable Content";
    case 431:
        return "Request Header Fields Too Large";
    case 501:
        return "Not Implemented";
    case 503:
        return "Service Unavailable";
    case 505:
        return "HTTP Version Not Supported";
    case 507:
        return "Insufficient Storage";
    default:
        return "Internal Server Error";
    }
}

json_t *api_problem_body(const struct err *err, unsigned status, const char *request_id)
{
    const char *code = err->code[0] != '\0' ? err->code : "internal";
    json_t *body =
        json_pack("{s:s+, s:s, s:i, s:s, s:s}", "type", "/problems/", code, "title",
                  title_for(status), "status", (int)status, "code", code, "detail", err->detail);
    if (body == NULL)
        return NULL;
    if (err->field[0] != '\0')
        json_object_set_new(body, "field", json_string(err->field));
    if (err->offset >= 0)
        json_object_set_new(body, "offset", json_integer(err->offset));
    if (err->extra != NULL)
        json_object_update_missing(body, err->extra);
    if (request_id != NULL)
        json_object_set_new(body, "request_id", json_string(request_id));
    return body;
}

char *api_json_text(const json_t *body, size_t *len)
{
    char *text = json_dumps(body, JSON_COMPACT | JSON_REAL_PRECISION(17));
    if (text == NULL)
        return NULL;
    *len = strlen(text);
    /* One answer per line reads better in a terminal; json_dumps gives no
     * spare byte, so grow by one. */
    char *with_newline = realloc(text, *len + 2);
    if (with_newline != NULL) {
        text = with_newline;
        text[(*len)++] = '\n';
        text[*len] = '\0';
    }
    return text;
}

void api_reply_json(struct api_reply *reply, unsigned status, json_t *body)
{
    json_decref(reply->body);
    reply->body = body;
    reply->status = status;
    reply->is_problem = false;
    if (body == NULL) {
        struct err err;
        err_init(&err);
        err_nomem(&err);
        api_reply_error(reply, &err);
    }
}

void api_reply_text(struct api_reply *reply, unsigned status, char *text, size_t len)
{
    json_decref(reply->body);
    reply->body = NULL;
    free(reply->text);
    reply->text = text;
    reply->text_len = len;
    reply->tag[0] = '\0';
    reply->status = status;
    reply->is_problem = false;
    reply->content_type = NULL;
}

void api_reply_document(struct api_reply *reply, unsigned status, char *text, size_t len,
                        const char *content_type)
{
    api_reply_text(reply, status, text, len);
    reply->content_type = content_type;
}

void api_reply_error(struct api_reply *reply, const struct err *err)
{
    json_decref(reply->body);
    free(reply->text);
    reply->text = NULL;
    if (reply->is_file) {
        close(reply->fd);
        reply->is_file = false;
    }
    reply->content_type = NULL;
    reply->status = api_status_for(err->kind);
    /* The request id is added by the HTTP layer, which knows it. */
    reply->body = api_problem_body(err, reply->status, NULL);
    reply->is_problem = true;
}

void api_reply_park(struct api_reply *reply, double seconds)
{
    reply->park = true;
    reply->park_seconds = seconds > 0 ? seconds : 0;
}

void api_reply_file(struct api_reply *reply, unsigned status, int fd, unsigned long long size,
                    const char *content_type)
{
    json_decref(reply->body);
    reply->body = NULL;
    free(reply->text);
    reply->text = NULL;
    if (reply->is_file && reply->fd != fd)
        close(reply->fd);
    reply->is_file = true;
    reply->fd = fd;
    reply->fd_size = size;
    reply->content_type = content_type;
    reply->status = status;
    reply->is_problem = false;
}

void api_reply_header(struct api_reply *reply, const char *name, const char *value)
{
    for (size_t i = 0; i < API_REPLY_HEADERS; i++) {
        if (reply->headers[i].name != NULL)
            continue;
        (void)snprintf(reply->header_values[i], sizeof reply->header_values[i], "%s", value);
        reply->headers[i].name = name;
        reply->headers[i].value = reply->header_values[i];
        return;
    }
}

void api_reply_status_error(struct api_reply *reply, unsigned status, const struct err *err)
{
    api_reply_error(reply, err);
    reply->status = status;
    json_decref(reply->body);
    reply->body = api_problem_body(err, status, NULL);
}
