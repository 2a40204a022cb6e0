/*
 * api_files: file resources. Writes go through the single writer
 * connection; reads (and the parse of an upload) use the calling thread's
 * own connection or none. A conditional write (If-Match, If-None-Match) is
 * decided inside the write's own transaction (cache_set_write_check), in
 * one step with the write, whoever else writes the cache file.
 */
#include "api_files.h"

#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "catalog.h"
#include "ingest.h"
#include "negotiate.h"
#include "sha256.h"

/* A file path with one of these after it lists that part of the file. */
static const struct {
    const char *suffix;
    int (*list)(struct cache *, const char *, const char *, const char *, json_t **, struct err *);
} file_lists[] = {
    {"/nodes", catalog_file_nodes},
    {"/modifiers", catalog_file_modifiers},
};

/*
 * Whether `list` (If-Match: strongly, If-None-Match: weakly) names the file
 * at `path`: by its sha256, the tag PUT and POST answer with, or by the
 * ETag that GET /v1/files/{path} answers with in any coding, so that a
 * client can send back either. The second costs a catalog read, done only
 * when the first does not match.
 */
static bool file_tag_listed(struct cache *cache, const char *path, const char *sha256,
                            const char *list, bool weak)
{
    if (negotiate_etag_listed(list, sha256, weak))
        return true;
    json_t *metadata = NULL;
    bool listed = false;
    size_t len = 0;
    char *text = NULL;
    if (catalog_file(cache, path, &metadata, NULL) == 0)
        text = api_json_text(metadata, &len);
    if (text != NULL) {
        static const char *const suffixes[] = {"", "-gzip", "-deflate"};
        char hex[65], tag[80];
        sha256_hex(text, len, hex);
        for (size_t i = 0; i < 3 && !listed; i++) {
            (void)snprintf(tag, sizeof tag, "%s%s", hex, suffixes[i]);
            listed = negotiate_etag_listed(list, tag, weak);
        }
    }
    free(text);
    json_decref(metadata);
    return listed;
}

/*
 * The preconditions of a write to `path` (RFC 9110 13.1.1 and 13.1.2): on
 * the writer inside the write's transaction (precondition_holds), so that
 * nothing, in this process or another, is written between the check and
 * the write; or on a reader, to refuse a doomed upload before its body
 * (api_files_put_precheck), the write deciding again. If-Match holds when the file exists and is
 * named ("*": exists), If-None-Match when it is not ("*": does not exist). Returns 0 when they hold
 * or none was sent; -1 with `err` set (ERR_CONFLICT "precondition-failed", answered 412, with the
 * stored sha256 or null as `sha256`; or the cache's error) when not.
 */
static int check_preconditions(const struct api_request *request, struct cache *writer,
                               const char *path, struct err *err)
{
    char *if_match = api_header(request, "If-Match");
    char *if_none_match = api_header(request, "If-None-Match");
    bool exists = false;
    char sha256[65];
    const char *failed_header = "If-Match";
    int rc = -1;
    if (if_match == NULL && if_none_match == NULL) {
        rc = 0;
        goto out;
    }
    if (ingest_stored_sha256(writer, path, &exists, sha256, err) != 0)
        goto out;
    if (if_match != NULL && !(exists && (negotiate_etag_is_any(if_match) ||
                                         file_tag_listed(writer, path, sha256, if_match, false)))) {
        if (exists)
            err_set(err, ERR_CONFLICT, "precondition-failed",
                    "If-Match %.200s: the file at %.300s is another version now (sha256 %s)",
                    if_match, path, sha256);
        else
            err_set(err, ERR_CONFLICT, "precondition-failed",
                    "If-Match %.200s: there is no file at %.300s", if_match, path);
        goto failed;
    }
    if (if_none_match != NULL && exists &&
        (negotiate_etag_is_any(if_none_match) ||
         file_tag_listed(writer, path, sha256, if_none_match, true))) {
        err_set(err, ERR_CONFLICT, "precondition-failed",
                "If-None-Match %.200s: the file at %.300s %s (sha256 %s)", if_none_match, path,
                negotiate_etag_is_any(if_none_match) ? "exists" : "is that version", sha256);
        failed_header = "If-None-Match";
        goto failed;
    }
    rc = 0;
    goto out;
failed:
    err_set_field(err, failed_header);
    err_add_extra(err, "sha256", exists ? json_string(sha256) : json_null());
out:
    free(if_match);
    free(if_none_match);
    return rc;
}

/* What a conditional write is conditional on: its request's headers, for
 * the file at `path`. */
struct precondition {
    const struct api_request *request;
    const char *path;
};

static int precondition_holds(void *context, struct cache *writer, struct err *err)
{
    const struct precondition *p = context;
    return check_preconditions(p->request, writer, p->path, err);
}

/* Whether the request makes its write conditional. */
static bool is_conditional(const struct api_request *request)
{
    char *if_match = api_header(request, "If-Match");
    char *if_none_match = api_header(request, "If-None-Match");
    bool conditional = if_match != NULL || if_none_match != NULL;
    free(if_match);
    free(if_none_match);
    return conditional;
}

/* A content path as the path of a URL: every byte but RFC 3986's
 * unreserved ones, sub-delims, ':', '@' and '/' percent-encoded. New. */
static char *path_url(const char *prefix, const char *path)
{
    static const char hex[] = "0123456789ABCDEF";
    size_t prefix_len = strlen(prefix), len = strlen(path);
    char *url = malloc(prefix_len + 3 * len + 1);
    if (url == NULL)
        return NULL;
    memcpy(url, prefix, prefix_len);
    char *out = url + prefix_len;
    for (const unsigned char *p = (const unsigned char *)path; *p != '\0'; p++) {
        if ((*p >= 'a' && *p <= 'z') || (*p >= 'A' && *p <= 'Z') || (*p >= '0' && *p <= '9') ||
            strchr("-._~!$&'()*+,;=:@/", *p) != NULL) {
            *out++ = (char)*p;
        } else {
            *out++ = '%';
            *out++ = hex[*p >> 4];
            *out++ = hex[*p & 15];
        }
    }
    *out = '\0';
    return url;
}

/*
 * Uploads are decoded and parsed as they arrive, without the writer (the
 * expensive part, which concurrent uploads then do side by side); only the
 * store holds it. Identical bytes are answered from the thread's read
 * connection once the body is in and its hash known.
 */
struct upload {
    struct ingest_stream *stream;
    char *path; /* decoded, as in the URL; NULL for POST */
};

static void upload_discard(void *state)
{
    struct upload *u = state;
    if (u == NULL)
        return;
    ingest_stream_free(u->stream);
    free(u->path);
    free(u);
}

static int upload_open(const struct api_request *request, void **state, struct api_reply *reply)
{
    struct err err;
    err_init(&err);
    struct upload *u = calloc(1, sizeof *u);
    bool put = strcmp(request->method, "PUT") == 0;
    if (u == NULL || (put && (u->path = strdup(request->subpath)) == NULL)) {
        err_nomem(&err);
        goto fail;
    }
    if (ingest_stream_new(request->limits, u->path, &u->stream, &err) != 0)
        goto fail;
    *state = u;
    err_free(&err);
    return 0;
fail:
    api_reply_error(reply, &err);
    err_free(&err);
    upload_discard(u);
    return -1;
}

static int upload_feed(void *state, const unsigned char *data, size_t len, struct api_reply *reply)
{
    struct upload *u = state;
    struct err err;
    err_init(&err);
    int rc = ingest_stream_feed(u->stream, data, len, &err);
    if (rc != 0)
        api_reply_error(reply, &err);
    err_free(&err);
    return rc;
}

static void upload_close(void *state, const struct api_request *request, struct api_reply *reply)
{
    struct upload *u = state;
    struct err err;
    json_t *answer = NULL;
    struct ingest_prepared *prepared = NULL;
    enum cache_store_status status = CACHE_UNCHANGED;
    err_init(&err);
    int rc = ingest_stream_finish(u->stream, &prepared, &err);
    /* A conditional write is decided against what the writer sees, so the
     * shortcut for identical bytes, which reads without it, is not taken. */
    if (u->path != NULL && !is_conditional(request)) {
        /* Bytes the cache has at this path: unchanged, as before, whether or
         * not they would be accepted under today's limits. */
        struct err check;
        err_init(&check);
        struct cache *reader = api_reader(request, &check);
        int unchanged =
            reader != NULL
                ? ingest_check_unchanged_hash(reader, request->limits, u->path, NULL,
                                              ingest_stream_sha(u->stream),
                                              ingest_stream_bytes(u->stream), &answer, &check)
                : -1;
        err_free(&check);
        if (unchanged == 1) {
            rc = 0;
            goto out;
        }
    }
    if (rc != 0)
        goto out;
    struct cache *writer = api_writer_lock(request, &err);
    struct precondition condition = {request, u->path};
    if (writer != NULL && u->path != NULL && is_conditional(request))
        cache_set_write_check(writer, precondition_holds, &condition);
    rc = writer != NULL ? ingest_commit(writer, prepared, NULL, &answer, &status, &err) : -1;
    if (writer != NULL)
        cache_set_write_check(writer, NULL, NULL);
    api_writer_unlock(request);
out:
    if (rc == 0) {
        const char *sha256 = json_string_value(json_object_get(answer, "sha256"));
        const char *stored = json_string_value(json_object_get(answer, "path"));
        if (sha256 != NULL && strlen(sha256) < sizeof reply->tag)
            (void)snprintf(reply->tag, sizeof reply->tag, "%s", sha256);
        if (status == CACHE_CREATED && stored != NULL)
            reply->location = path_url("/v1/files", stored);
        api_reply_json(reply, status == CACHE_CREATED ? 201 : 200, answer);
    } else if (strcmp(err.code, "precondition-failed") == 0) {
        api_reply_status_error(reply, 412, &err);
    } else {
        api_reply_error(reply, &err);
    }
    ingest_prepared_free(prepared);
    err_free(&err);
    upload_discard(u);
}

const struct api_stream api_files_upload = {upload_open, upload_feed, upload_close, upload_discard};

int api_files_put_precheck(const struct api_request *request, struct api_reply *reply)
{
    struct err err;
    int rc = 0;
    if (!is_conditional(request))
        return 0;
    err_init(&err);
    struct cache *reader = api_reader(request, &err);
    if (reader != NULL && check_preconditions(request, reader, request->subpath, &err) != 0 &&
        strcmp(err.code, "precondition-failed") == 0) {
        api_reply_status_error(reply, 412, &err);
        rc = -1;
    }
    err_free(&err);
    return rc;
}

void api_files_delete(const struct api_request *request, struct api_reply *reply)
{
    struct err err;
    json_t *answer = NULL;
    err_init(&err);
    struct cache *writer = api_writer_lock(request, &err);
    struct precondition condition = {request, request->subpath};
    if (writer != NULL && is_conditional(request))
        cache_set_write_check(writer, precondition_holds, &condition);
    int rc = writer != NULL ? ingest_delete(writer, request->subpath, &answer, &err) : -1;
    if (writer != NULL)
        cache_set_write_check(writer, NULL, NULL);
    api_writer_unlock(request);
    if (rc == 0)
        api_reply_json(reply, 200, answer);
    else if (strcmp(err.code, "precondition-failed") == 0)
        api_reply_status_error(reply, 412, &err);
    else
        api_reply_error(reply, &err);
    err_free(&err);
}

void api_files_list(const struct api_request *request, struct api_reply *reply)
{
    struct err err;
    json_t *answer = NULL;
    err_init(&err);
    struct cache *reader = api_reader(request, &err);
    if (reader != NULL &&
        catalog_files_filtered(reader, api_query_arg(request, "cursor"),
                               api_query_arg(request, "limit"), api_query_arg(request, "type"),
                               api_query_arg(request, "since"), &answer, &err) == 0)
        api_reply_json(reply, 200, answer);
    else
        api_reply_error(reply, &err);
    err_free(&err);
}

void api_files_get(const struct api_request *request, struct api_reply *reply)
{
    struct err err;
    json_t *answer = NULL;
    int rc = -1;
    err_init(&err);
    struct cache *reader = api_reader(request, &err);
    if (reader == NULL)
        goto out;
    /* ".../Genesis9.dsf/nodes" lists the nodes of Genesis9.dsf; should no
     * such file exist, the whole path is taken as a file's path. */
    size_t len = strlen(request->subpath);
    for (size_t i = 0; i < sizeof file_lists / sizeof file_lists[0]; i++) {
        size_t suffix = strlen(file_lists[i].suffix);
        if (len <= suffix || strcmp(request->subpath + len - suffix, file_lists[i].suffix) != 0)
            continue;
        char *file = strndup(request->subpath, len - suffix);
        if (file == NULL) {
            err_nomem(&err);
            goto out;
        }
        rc = file_lists[i].list(reader, file, api_query_arg(request, "cursor"),
                                api_query_arg(request, "limit"), &answer, &err);
        free(file);
        if (rc == 0 || err.kind != ERR_NOT_FOUND)
            goto out;
        err_clear(&err);
        break;
    }
    rc = catalog_file(reader, request->subpath, &answer, &err);
out:
    if (rc == 0)
        api_reply_json(reply, 200, answer);
    else
        api_reply_error(reply, &err);
    err_free(&err);
}

void api_files_unresolved(const struct api_request *request, struct api_reply *reply)
{
    struct err err;
    json_t *answer = NULL;
    err_init(&err);
    struct cache *reader = api_reader(request, &err);
    if (reader != NULL && catalog_unresolved(reader, api_query_arg(request, "cursor"),
                                             api_query_arg(request, "limit"), &answer, &err) == 0)
        api_reply_json(reply, 200, answer);
    else
        api_reply_error(reply, &err);
    err_free(&err);
}
