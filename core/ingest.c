/*
 * ingest: decode -> parse -> validate -> resolve -> store, in that order,
 * so that nothing reaches the cache before the whole document is known good.
 */
#include "ingest.h"

#include <stdlib.h>
#include <string.h>

#include "decode.h"
#include "dson.h"
#include "sha256.h"
#include "stop.h"
#include "uri.h"

static const char *status_name(enum cache_store_status status)
{
    switch (status) {
    case CACHE_CREATED:
        return "created";
    case CACHE_REPLACED:
        return "replaced";
    default:
        return "unchanged";
    }
}

json_t *ingest_ref_json(const struct cache_ref *ref)
{
    char *from = uri_for_node(ref->from_path, ref->from_id);
    char *target = uri_for_node(ref->target_path, ref->target_id);
    json_t *entry = json_pack("{s:s?, s:s, s:s, s:s?}", "from", from, "field", ref->field,
                              "target", ref->target, "target_uri", target);
    free(from);
    free(target);
    return entry;
}

int ingest_unresolved_json(struct cache *cache, long long file_id, json_t **out, int *truncated,
                           struct err *err)
{
    struct cache_ref *refs = NULL;
    size_t count = 0;
    json_t *list = NULL;
    int rc = -1;
    if (cache_unresolved(cache, file_id, 0, INGEST_UNRESOLVED_LISTED + 1, &refs, &count, err) != 0)
        return -1;
    list = json_array();
    if (list == NULL) {
        err_nomem(err);
        goto out;
    }
    for (size_t i = 0; i < count && i < INGEST_UNRESOLVED_LISTED; i++) {
        json_t *entry = ingest_ref_json(&refs[i]);
        if (entry == NULL || json_array_append_new(list, entry) != 0) {
            err_nomem(err);
            goto out;
        }
    }
    if (truncated != NULL)
        *truncated = count > INGEST_UNRESOLVED_LISTED;
    *out = list;
    list = NULL;
    rc = 0;
out:
    json_decref(list);
    cache_ref_array_free(refs, count);
    return rc;
}

/* The content path asset_info.id gives, decoded and normalised. */
static int content_path(const struct dson_file *doc, char **out, struct err *err)
{
    char *decoded = NULL;
    int rc;
    if (doc->asset_id == NULL || doc->asset_id[0] == '\0') {
        err_set(err, ERR_INVALID, "missing-asset-id",
                "the document has no asset_info.id; PUT it to /v1/files/{content path} instead");
        err_set_field(err, "/asset_info/id");
        return -1;
    }
    if (uri_decode(doc->asset_id, strlen(doc->asset_id), &decoded, err) != 0) {
        err_set_field(err, "/asset_info/id");
        return -1;
    }
    rc = uri_normalize_path(decoded, NULL, out, err);
    if (rc != 0)
        err_set_field(err, "/asset_info/id");
    free(decoded);
    return rc;
}

/* What one file holds, as the answer counts it. */
struct answer_counts {
    long long nodes;
    long long modifiers;
    long long formulas;
};

static json_t *answer_json(const char *path, const char *sha256, size_t bytes,
                           enum cache_store_status status, const struct answer_counts *counts,
                           json_t *unresolved)
{
    char *uri = uri_for_node(path, NULL);
    json_t *answer = json_pack("{s:s?, s:s, s:s, s:I, s:s, s:I, s:I, s:I, s:o}", "uri", uri,
                               "path", path, "sha256", sha256, "bytes", (json_int_t)bytes,
                               "status", status_name(status), "nodes", (json_int_t)counts->nodes,
                               "modifiers", (json_int_t)counts->modifiers, "formulas",
                               (json_int_t)counts->formulas, "unresolved", unresolved);
    free(uri);
    return answer;
}

/* Asks the loader for every file that a reference of `file_id` names and
 * the cache lacks. A file that cannot be loaded stays unresolved: that is
 * not an error of this ingest. */
static int load_missing_targets(struct cache *cache, long long file_id, struct err *err)
{
    struct cache_ref *refs = NULL;
    size_t count = 0;
    if (cache_unresolved(cache, file_id, 0, INGEST_UNRESOLVED_LISTED, &refs, &count, err) != 0)
        return -1;
    for (size_t i = 0; i < count; i++) {
        bool seen = false;
        for (size_t j = 0; j < i && !seen; j++)
            seen = strcmp(refs[j].target_path, refs[i].target_path) == 0;
        if (seen)
            continue;
        char *key = uri_path_key(refs[i].target_path);
        struct cache_file present = {0};
        if (key != NULL && cache_get_file(cache, key, &present, NULL) != 0) {
            struct err load_err;
            err_init(&load_err);
            cache_load_missing(cache, refs[i].target_path, &load_err);
            err_free(&load_err);
        }
        cache_file_free(&present);
        free(key);
    }
    cache_ref_array_free(refs, count);
    return 0;
}

struct ingest_prepared {
    char sha[65];
    size_t bytes;
    size_t inflated_bytes;
    enum decode_encoding encoding;
    char *path; /* normalised content path */
    struct dson_file doc;
};

void ingest_prepared_free(struct ingest_prepared *prepared)
{
    if (prepared == NULL)
        return;
    free(prepared->path);
    dson_file_free(&prepared->doc);
    free(prepared);
}

static int check_body_size(const struct limits *limits, size_t len, struct err *err)
{
    if (len <= limits->body_bytes)
        return 0;
    err_set(err, ERR_TOO_LARGE, "body-too-large", "the body has %zu bytes; the limit is %zu", len,
            limits->body_bytes);
    err_add_extra(err, "limit_bytes", json_integer((json_int_t)limits->body_bytes));
    return -1;
}

int ingest_check_unchanged(struct cache *cache, const struct limits *limits, const char *path,
                           const struct cache_origin *origin, const unsigned char *body,
                           size_t len, json_t **answer, struct err *err)
{
    char sha[65];
    char *stored_path = NULL, *key = NULL;
    struct cache_file existing = {0};
    json_t *unresolved = NULL;
    int rc = -1;
    if (check_body_size(limits, len, err) != 0)
        return -1;
    if (uri_normalize_path(path, NULL, &stored_path, err) != 0)
        return -1;
    key = uri_path_key(stored_path);
    if (key == NULL) {
        err_nomem(err);
        goto out;
    }
    sha256_hex(body, len, sha);
    if (cache_get_file(cache, key, &existing, NULL) != 0 || strcmp(existing.sha256, sha) != 0 ||
        existing.stale) {
        rc = 0;
        goto out;
    }
    if (origin != NULL && cache_set_origin(cache, existing.file_id, origin, err) != 0)
        goto out;
    if (ingest_unresolved_json(cache, existing.file_id, &unresolved, NULL, err) != 0)
        goto out;
    struct answer_counts counts = {existing.node_count, existing.modifier_count,
                                   existing.formula_count};
    *answer = answer_json(existing.path, sha, len, CACHE_UNCHANGED, &counts, unresolved);
    unresolved = NULL;
    rc = *answer != NULL ? 1 : err_nomem(err);
out:
    free(stored_path);
    free(key);
    json_decref(unresolved);
    cache_file_free(&existing);
    return rc;
}

int ingest_prepare(const struct limits *limits, const char *path, const unsigned char *body,
                   size_t len, struct ingest_prepared **out, struct err *err)
{
    struct ingest_prepared *prepared = NULL;
    char *text = NULL;
    json_t *root = NULL;
    int rc = -1;
    if (check_body_size(limits, len, err) != 0)
        return -1;
    prepared = calloc(1, sizeof *prepared);
    if (prepared == NULL)
        return err_nomem(err);
    sha256_hex(body, len, prepared->sha);
    prepared->bytes = len;
    /* A given path is checked before the bytes: a bad path is the first
     * thing a client should hear about. */
    if (path != NULL && uri_normalize_path(path, NULL, &prepared->path, err) != 0)
        goto out;
    if (decode_body(body, len, limits->inflated_bytes, &text, &prepared->inflated_bytes,
                    &prepared->encoding, err) != 0)
        goto out;
    if (decode_json(text, prepared->inflated_bytes, limits, &root, err) != 0)
        goto out;
    free(text);
    text = NULL;
    if (dson_parse(root, limits, &prepared->doc, err) != 0)
        goto out;
    json_decref(root);
    root = NULL;
    if (prepared->path == NULL && content_path(&prepared->doc, &prepared->path, err) != 0)
        goto out;
    if (dson_resolve_refs(&prepared->doc, prepared->path, err) != 0 || stop_check(err) != 0)
        goto out;
    *out = prepared;
    prepared = NULL;
    rc = 0;
out:
    free(text);
    json_decref(root);
    ingest_prepared_free(prepared);
    return rc;
}

int ingest_commit(struct cache *cache, const struct ingest_prepared *prepared,
                  const struct cache_origin *origin, json_t **answer,
                  enum cache_store_status *status, struct err *err)
{
    json_t *unresolved = NULL;
    long long file_id = 0;
    struct cache_upload upload = {
        .path = prepared->path,
        .sha256 = prepared->sha,
        .bytes = prepared->bytes,
        .inflated_bytes = prepared->inflated_bytes,
        .encoding = decode_encoding_name(prepared->encoding),
        .doc = &prepared->doc,
        .origin = origin,
    };
    if (cache_store(cache, &upload, status, &file_id, err) != 0 ||
        load_missing_targets(cache, file_id, err) != 0 ||
        ingest_unresolved_json(cache, file_id, &unresolved, NULL, err) != 0)
        return -1;
    struct answer_counts counts = {(long long)prepared->doc.node_count,
                                   (long long)prepared->doc.modifier_def_count,
                                   (long long)prepared->doc.formula_count};
    /* The path was checked to be UTF-8 before the store, and references are
     * answered as written (JSON strings) and encoded (ASCII): only memory
     * can fail this answer now, not the text that was just committed. */
    *answer = answer_json(prepared->path, prepared->sha, prepared->bytes, *status, &counts,
                          unresolved);
    return *answer != NULL ? 0 : err_nomem(err);
}

/* The three steps in one, on one connection. */
int ingest_upload(struct cache *cache, const struct limits *limits, const char *path,
                  const unsigned char *body, size_t len, json_t **answer,
                  enum cache_store_status *status, struct err *err)
{
    struct ingest_prepared *prepared = NULL;
    if (path != NULL) {
        int unchanged = ingest_check_unchanged(cache, limits, path, NULL, body, len, answer, err);
        if (unchanged != 0) {
            *status = CACHE_UNCHANGED;
            return unchanged < 0 ? -1 : 0;
        }
    }
    if (ingest_prepare(limits, path, body, len, &prepared, err) != 0)
        return -1;
    int rc = ingest_commit(cache, prepared, NULL, answer, status, err);
    ingest_prepared_free(prepared);
    return rc;
}

int ingest_delete(struct cache *cache, const char *path, json_t **answer, struct err *err)
{
    char *normalized = NULL, *key = NULL, *uri = NULL;
    struct cache_file deleted = {0};
    int rc = -1;
    if (uri_normalize_path(path, NULL, &normalized, err) != 0)
        goto out;
    key = uri_path_key(normalized);
    if (key == NULL) {
        err_nomem(err);
        goto out;
    }
    if (cache_delete_file(cache, key, &deleted, err) != 0) {
        if (err != NULL && err->kind == ERR_NOT_FOUND)
            err_set(err, ERR_NOT_FOUND, "file-not-found", "no file %.300s in the cache",
                    normalized);
        goto out;
    }
    uri = uri_for_node(deleted.path, NULL);
    *answer = json_pack("{s:s?, s:s, s:s, s:I}", "uri", uri, "path", deleted.path, "status",
                        "deleted", "nodes", (json_int_t)deleted.node_count);
    rc = *answer != NULL ? 0 : err_nomem(err);
out:
    free(normalized);
    free(key);
    free(uri);
    cache_file_free(&deleted);
    return rc;
}

int ingest_stored_sha256(struct cache *cache, const char *path, bool *exists, char sha256[65],
                         struct err *err)
{
    char *normalized = NULL, *key = NULL;
    struct cache_file stored = {0};
    int rc = -1;
    *exists = false;
    sha256[0] = '\0';
    if (uri_normalize_path(path, NULL, &normalized, err) != 0)
        goto out;
    key = uri_path_key(normalized);
    if (key == NULL) {
        err_nomem(err);
        goto out;
    }
    struct err lookup;
    err_init(&lookup);
    if (cache_get_file(cache, key, &stored, &lookup) == 0) {
        *exists = true;
        memcpy(sha256, stored.sha256, 65);
        rc = 0;
    } else if (lookup.kind == ERR_NOT_FOUND) {
        rc = 0;
    } else if (err != NULL) {
        err_free(err);
        *err = lookup;
        err_init(&lookup);
    }
    err_free(&lookup);
out:
    free(normalized);
    free(key);
    cache_file_free(&stored);
    return rc;
}
