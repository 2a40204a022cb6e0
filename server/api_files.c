/*
 * api_files: file resources. Writes go through the single writer
 * connection; reads (and the parse of an upload) use the calling thread's
 * own connection or none.
 */
#include "api_files.h"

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
 * Uploads are decoded and parsed without the writer (the expensive part,
 * which concurrent uploads then do side by side); only the store holds it.
 * Identical bytes are answered from the thread's read connection.
 */
static void ingest(const struct api_request *request, struct api_reply *reply, const char *path)
{
    struct err err;
    json_t *answer = NULL;
    struct ingest_prepared *prepared = NULL;
    enum cache_store_status status = CACHE_UNCHANGED;
    int rc = -1;
    err_init(&err);
    if (path != NULL) {
        struct cache *reader = api_reader(request, &err);
        int unchanged = reader != NULL ? ingest_check_unchanged(reader, request->limits, path, NULL,
                                                                request->body, request->body_len,
                                                                &answer, &err)
                                       : -1;
        if (unchanged != 0) {
            rc = unchanged < 0 ? -1 : 0;
            goto out;
        }
    }
    if (ingest_prepare(request->limits, path, request->body, request->body_len, &prepared, &err) !=
        0)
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
}

void api_files_post(const struct api_request *request, struct api_reply *reply)
{
    ingest(request, reply, NULL);
}

void api_files_put(const struct api_request *request, struct api_reply *reply)
{
    ingest(request, reply, request->subpath);
}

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
