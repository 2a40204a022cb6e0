/*
 * resolve: URI -> (file, node id), through the cache.
 */
#include "resolve.h"

#include <stdlib.h>
#include <string.h>

#include "uri.h"

void resolved_node_free(struct resolved_node *node)
{
    if (node == NULL)
        return;
    free(node->path);
    free(node->node_id);
    memset(node, 0, sizeof *node);
}

int resolve_file(struct cache *cache, const char *path, bool on_demand, const char *field,
                 struct cache_file *out, struct err *err)
{
    char *normalized = NULL, *key = NULL;
    struct err lookup;
    int rc = -1;
    memset(out, 0, sizeof *out);
    err_init(&lookup);
    if (uri_normalize_path(path, NULL, &normalized, err) != 0) {
        err_set_field(err, field);
        return -1;
    }
    key = uri_path_key(normalized);
    if (key == NULL) {
        err_nomem(err);
        goto out;
    }
    int got = cache_get_file(cache, key, out, &lookup);
    if (got != 0 && lookup.kind == ERR_NOT_FOUND && on_demand) {
        /* Not in the cache: a content root may have it. */
        int ingested = cache_ingest_missing(cache, normalized, err);
        if (ingested < 0)
            goto out;
        if (ingested == 1) {
            err_clear(&lookup);
            got = cache_get_file(cache, key, out, &lookup);
        }
    }
    if (got != 0 && lookup.kind == ERR_NOT_FOUND) {
        err_set(err, ERR_NOT_FOUND, "file-not-found", "%s%sno file %.300s in the cache",
                field != NULL ? field : "", field != NULL ? ": " : "", normalized);
        err_set_field(err, field);
        goto out;
    }
    if (got != 0) {
        if (err != NULL) {
            err_free(err);
            *err = lookup; /* the cache's own error, extra members and all */
            err_init(&lookup);
        }
        goto out;
    }
    rc = 0;
out:
    err_free(&lookup);
    free(normalized);
    free(key);
    return rc;
}

int resolve_node(struct cache *cache, const char *uri, const char *context_path,
                 const char *field_name, struct resolved_node *out, struct err *err)
{
    struct uri parsed;
    struct cache_file file = {0};
    char *path = NULL, *key = NULL;
    int rc = -1;
    memset(out, 0, sizeof *out);
    if (uri_parse_strict(uri, &parsed, err) != 0) {
        err_set_field(err, field_name);
        return -1;
    }
    if (parsed.asset_id == NULL || parsed.asset_id[0] == '\0' || parsed.file_path == NULL ||
        parsed.node_path != NULL || parsed.property != NULL) {
        err_set(err, ERR_INVALID, "invalid-uri",
                "%s \"%.200s\" is not a node URI (expected /path/file.dsf#node_id)", field_name,
                uri);
        err_set_field(err, field_name);
        goto out;
    }
    if (parsed.file_path[0] == '\0') {
        if (context_path == NULL) {
            err_set(err, ERR_INVALID, "invalid-uri",
                    "%s \"%.200s\" names no file, and there is no file to read it against",
                    field_name, uri);
            err_set_field(err, field_name);
            goto out;
        }
        path = strdup(context_path);
        if (path == NULL) {
            err_nomem(err);
            goto out;
        }
    } else if ((path = strdup(parsed.file_path)) == NULL) {
        err_nomem(err);
        goto out;
    }
    if (resolve_file(cache, path, true, field_name, &file, err) != 0)
        goto out;
    key = uri_path_key(file.path);
    if (key == NULL) {
        err_nomem(err);
        goto out;
    }
    char *found_path = NULL;
    long long file_id = 0;
    int found = cache_resolve(cache, key, parsed.asset_id, &file_id, &found_path, err);
    if (found < 0)
        goto out;
    free(found_path);
    if (found == 1) {
        out->node_id = strdup(parsed.asset_id);
    } else if (parsed.scheme == URI_SCHEME_NAME) {
        if (cache_resolve_name(cache, file.file_id, parsed.asset_id, &out->node_id, err) != 0)
            goto not_found;
    } else {
        goto not_found;
    }
    out->file_id = file.file_id;
    out->path = strdup(file.path);
    if (out->path == NULL || out->node_id == NULL) {
        resolved_node_free(out);
        err_nomem(err);
        goto out;
    }
    rc = 0;
    goto out;
not_found:
    err_set(err, ERR_NOT_FOUND, "node-not-found", "%s: file %.200s has no node \"%.100s\"",
            field_name, file.path, parsed.asset_id);
    err_set_field(err, field_name);
out:
    uri_free(&parsed);
    cache_file_free(&file);
    free(path);
    free(key);
    return rc;
}
