/*
 * api_bundles: the archive is read and each file parsed without the
 * writer; the writer is held only while one file is stored, so queries and
 * other uploads go on between the files of a large bundle.
 */
#include "api_bundles.h"

#include "bundle.h"

static struct cache *bundle_acquire(void *context)
{
    return api_writer_lock(context, NULL);
}

static void bundle_release(void *context)
{
    api_writer_unlock(context);
}

/* Only a stop cuts a bundle short (between two files); a drain lets it end. */
static bool bundle_cancelled(void *context)
{
    const struct api_request *request = context;
    return api_stopping(request->services);
}

void api_bundles_post(const struct api_request *request, struct api_reply *reply)
{
    struct err err;
    json_t *answer = NULL;
    err_init(&err);
    if (request->body == NULL || request->body_len == 0) {
        err_set(&err, ERR_INVALID, "empty-body",
                "POST /v1/bundles takes a zip or tar (or gzip-compressed tar) as its body");
        api_reply_error(reply, &err);
        err_free(&err);
        return;
    }
    struct bundle_hooks hooks = {bundle_acquire, bundle_release, bundle_cancelled, (void *)request};
    if (bundle_ingest(request->limits, request->body, request->body_len, &hooks, &answer, &err) ==
        0)
        api_reply_json(reply, 200, answer);
    else
        api_reply_error(reply, &err);
    err_free(&err);
}
