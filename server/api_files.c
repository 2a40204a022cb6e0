/*
 * api_files: file resources. Writes go through the single writer
 * connection; reads (and the parse of an upload) use the calling thread's
 * own connection or none.
 */
#include "api_files.h"

#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

#include "catalog.h"
#include "ingest.h"

/* A file path with one of these after it lists that part of the file. */
static const struct {
    const char *suffix;
    int (*list)(struct cache *, const char *, const char *, const char *, json_t **,
                struct err *);
} file_lists[] = {
    {"/nodes", catalog_file_nodes},
    {"/modifiers", catalog_file_modifiers},
};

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
    if (u->path != NULL) {
        /* Bytes the cache has at this path: unchanged, as before, whether or
         * not they would be accepted under today's limits. */
        struct err check;
        err_init(&check);
        struct cache *reader = api_reader(request, &check);
        int unchanged = reader != NULL ? ingest_check_unchanged_hash(
                                             reader, request->limits, u->path, NULL,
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
    rc = writer != NULL ? ingest_commit(writer, prepared, NULL, &answer, &status, &err) : -1;
    api_writer_unlock(request);
out:
    if (rc == 0)
        api_reply_json(reply, status == CACHE_CREATED ? 201 : 200, answer);
    else
        api_reply_error(reply, &err);
    ingest_prepared_free(prepared);
    err_free(&err);
    upload_discard(u);
}

const struct api_stream api_files_upload = {upload_open, upload_feed, upload_close,
                                            upload_discard};

void api_files_delete(const struct api_request *request, struct api_reply *reply)
{
    struct err err;
    json_t *answer = NULL;
    err_init(&err);
    struct cache *writer = api_writer_lock(request, &err);
    int rc = writer != NULL ? ingest_delete(writer, request->subpath, &answer, &err) : -1;
    api_writer_unlock(request);
    if (rc == 0)
        api_reply_json(reply, 200, answer);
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
    if (reader != NULL && catalog_files(reader, api_query_arg(request, "cursor"),
                                        api_query_arg(request, "limit"), &answer, &err) == 0)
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
