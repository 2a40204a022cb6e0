/*
 * api_transforms: turning an HTTP request into a transform query.
 */
#include "api_transforms.h"

#include <stdlib.h>
#include <string.h>

#include "decode.h"
#include "query.h"
#include "utf8.h"

/* Answers `query` as JSON, or with `svg` as a picture of the pose. */
static void reply_transforms(const struct api_request *request, struct api_reply *reply,
                             json_t *query, bool svg, struct err *err)
{
    char *text = NULL, tag[65];
    size_t len = 0;
    struct cache *reader = api_reader(request, err);
    int rc = -1;
    if (reader != NULL)
        rc = (svg ? query_transforms_svg : query_transforms_text)(
            api_rig_cache(request), reader, request->limits, query, &text, &len, tag, err);
    if (rc != 0) {
        api_reply_error(reply, err);
        return;
    }
    if (svg)
        api_reply_document(reply, 200, text, len, "image/svg+xml");
    else
        api_reply_text(reply, 200, text, len);
    memcpy(reply->tag, tag, sizeof reply->tag);
}

void api_transforms_post(const struct api_request *request, struct api_reply *reply)
{
    struct err err;
    json_t *query = NULL;
    char *text = NULL;
    size_t text_len = 0;
    enum decode_encoding encoding;
    err_init(&err);
    if (request->body_len == 0) {
        err_set(&err, ERR_INVALID, "invalid-request",
                "POST a JSON object {\"figure\", \"nodes\", \"channels\", ...}");
        api_reply_error(reply, &err);
    } else if (decode_body(request->body, request->body_len, request->limits->inflated_bytes, &text,
                           &text_len, &encoding, &err) == 0 &&
               decode_json(text, text_len, request->limits, &query, &err) == 0) {
        /* Gzip, zlib or plain, told by the bytes and inflated within
         * --max-inflated-bytes, as uploads are. */
        reply_transforms(request, reply, query, false, &err);
    } else {
        api_reply_error(reply, &err);
    }
    free(text);
    json_decref(query);
    err_free(&err);
}

struct get_builder {
    json_t *query;
    json_t *nodes;
    json_t *channels;
    struct err *err;
};

/* "true"/"false" (and 1/0) become booleans; anything else stays a string,
 * which the query rejects with its own message. */
static json_t *flag_value(const char *value)
{
    if (value == NULL || strcmp(value, "true") == 0 || strcmp(value, "1") == 0)
        return json_true();
    if (strcmp(value, "false") == 0 || strcmp(value, "0") == 0)
        return json_false();
    return json_string(value);
}

/*
 * A number parameter (time, a channel value) as JSON writes numbers, so that
 * GET accepts what POST accepts: "0x10", "inf", "+1" or " 1" are refused
 * here rather than read by strtod. Returns the number (new), or NULL after
 * recording the error: `code` with `field`.
 */
static json_t *number_value(const char *value, const char *code, const char *field, struct err *err)
{
    double number;
    if (value != NULL && decode_json_number(value, &number) == 0) {
        json_t *real = json_real(number);
        if (real == NULL)
            err_nomem(err);
        return real;
    }
    err_set(err, ERR_INVALID, code,
            "%.200s: \"%.60s\" is not a number as JSON writes one (an optional '-', digits, "
            "an optional fraction and exponent)",
            field, value != NULL ? value : "");
    err_set_field(err, field);
    return NULL;
}

static int add_argument(void *context, const char *key, const char *value)
{
    struct get_builder *b = context;
    static const char *const single[] = {"figure", "clamp", "strict", "pose", "time", NULL};
    /* The arguments become JSON strings and keys, and jansson drops what is
     * not UTF-8 without a word: a figure would be gone, a key ignored. */
    if (utf8_check(key, strlen(key), "a query parameter's name", key, b->err) != 0)
        return 1;
    if (value != NULL && !utf8_valid(value, strlen(value), NULL)) {
        char what[320];
        (void)snprintf(what, sizeof what, "the value of query parameter %.200s", key);
        return utf8_check(value, strlen(value), what, key, b->err) != 0;
    }
    for (int i = 0; single[i] != NULL; i++) {
        if (strcmp(key, single[i]) == 0 && json_object_get(b->query, key) != NULL) {
            err_set(b->err, ERR_INVALID, "invalid-request", "%s is given twice", key);
            err_set_field(b->err, key);
            return 1;
        }
    }
    if (strcmp(key, "figure") == 0) {
        json_object_set_new(b->query, "figure", json_string(value != NULL ? value : ""));
    } else if (strcmp(key, "node") == 0 || strcmp(key, "nodes") == 0) {
        json_array_append_new(b->nodes, json_string(value != NULL ? value : ""));
    } else if (strcmp(key, "clamp") == 0 || strcmp(key, "strict") == 0) {
        json_object_set_new(b->query, key, flag_value(value));
    } else if (strcmp(key, "include") == 0) {
        /* include=values, repeatable or comma-free: kept as a list. */
        json_t *include = json_object_get(b->query, "include");
        if (include == NULL) {
            include = json_array();
            json_object_set_new(b->query, "include", include);
        }
        json_array_append_new(include, json_string(value != NULL ? value : ""));
    } else if (strcmp(key, "pose") == 0) {
        json_object_set_new(b->query, "pose", json_string(value != NULL ? value : ""));
    } else if (strcmp(key, "time") == 0) {
        json_t *time = number_value(value, "invalid-parameter", key, b->err);
        if (time == NULL)
            return 1;
        json_object_set_new(b->query, "time", time);
    } else {
        if (json_object_get(b->channels, key) != NULL) {
            err_set(b->err, ERR_INVALID, "conflicting-channel-keys",
                    "channel key \"%.200s\" is given twice", key);
            err_set_field(b->err, key);
            return 1;
        }
        json_t *number = number_value(value, "invalid-channel-value", key, b->err);
        if (number == NULL)
            return 1;
        json_object_set_new(b->channels, key, number);
    }
    return 0;
}

/* GET /v1/transforms and GET /v1/transforms.svg: the request from the query string. */
static void answer_get(const struct api_request *request, struct api_reply *reply, bool svg)
{
    struct err err;
    err_init(&err);
    struct get_builder builder = {json_object(), json_array(), json_object(), &err};
    if (builder.query == NULL || builder.nodes == NULL || builder.channels == NULL) {
        err_nomem(&err);
        api_reply_error(reply, &err);
        goto out;
    }
    if (api_query_foreach(request, add_argument, &builder) != 0) {
        api_reply_error(reply, &err);
        goto out;
    }
    if (json_array_size(builder.nodes) > 0)
        json_object_set(builder.query, "nodes", builder.nodes);
    json_object_set(builder.query, "channels", builder.channels);
    reply_transforms(request, reply, builder.query, svg, &err);
out:
    json_decref(builder.query);
    json_decref(builder.nodes);
    json_decref(builder.channels);
    err_free(&err);
}

void api_transforms_get(const struct api_request *request, struct api_reply *reply)
{
    answer_get(request, reply, false);
}

void api_transforms_svg(const struct api_request *request, struct api_reply *reply)
{
    answer_get(request, reply, true);
}
