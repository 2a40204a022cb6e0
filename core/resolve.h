/*
 * resolve: from a node URI written by a client to a node in the cache.
 */
#ifndef DSOND_RESOLVE_H
#define DSOND_RESOLVE_H

#include <stdbool.h>

#include "cache.h"
#include "err.h"

struct resolved_node {
    long long file_id;
    char *path;    /* decoded content path of the file (as stored) */
    char *node_id; /* decoded id */
};

/*
 * The file at content path `path` (decoded; normalised here) into *out
 * (release with cache_file_free). With `on_demand`, a file that is not in
 * the cache is ingested on demand (from the content roots) first.
 * Errors: uri_normalize_path's; ERR_NOT_FOUND "file-not-found" naming the
 * path; cache_ingest_missing's and the cache's. `field` (may be NULL) names the
 * request member in the detail and as the error's field.
 */
int resolve_file(struct cache *cache, const char *path, bool on_demand, const char *field,
                 struct cache_file *out, struct err *err);

/* Releases the members of `node`. Accepts NULL. */
void resolved_node_free(struct resolved_node *node);

/*
 * Finds the node `uri` names: FILE#ID (FILE percent-encoded, matched
 * case-insensitively), or "#ID" within `context_path` when that is not
 * NULL. With the name scheme (`name:/FILE#NAME`) the fragment is a node name,
 * falling back to an id. Fills *out (new members).
 * `uri` is a request's, parsed with uri_parse_strict.
 * Errors: ERR_INVALID "invalid-uri" (field = `field_name`), resolve_file's
 * (uri_normalize_path's: ERR_TOO_LONG "path-too-long"...),
 * ERR_NOT_FOUND "file-not-found" / "node-not-found".
 */
int resolve_node(struct cache *cache, const char *uri, const char *context_path,
                 const char *field_name, struct resolved_node *out, struct err *err);

#endif
