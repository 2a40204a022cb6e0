/*
 * catalog: the read-only views of the cache that clients browse (files,
 * a file's nodes and modifiers, one node or modifier in full, unresolved
 * references), as JSON.
 *
 * Paging: `limit_text` is the client's page size (NULL = CATALOG_PAGE_DEFAULT,
 * at most CATALOG_PAGE_MAX), `cursor` the "next" value of the previous page
 * (NULL or "" = the first page). Answers carry "next": null on the last page.
 * Errors: ERR_INVALID "invalid-parameter" (field "limit" or "cursor"),
 * ERR_NOT_FOUND "file-not-found" / "node-not-found" / "modifier-not-found",
 * and the cache's errors.
 */
#ifndef DSOND_CATALOG_H
#define DSOND_CATALOG_H

#include <jansson.h>
#include <stdbool.h>

#include "cache.h"
#include "err.h"

#define CATALOG_PAGE_DEFAULT 100
#define CATALOG_PAGE_MAX 1000

/* {"files": [...], "next": cursor|null}; each file as in catalog_file without "unresolved".
 * ERR_INTERNAL "cache-corrupt" when a file's path is not UTF-8 (only a cache
 * written by a dsond that did not check can hold one). */
int catalog_files(struct cache *cache, const char *cursor, const char *limit_text,
                  json_t **answer, struct err *err);

/* Metadata of the file at decoded content path `path`, with its unresolved references. */
int catalog_file(struct cache *cache, const char *path, json_t **answer, struct err *err);

/* {"uri", "path", "nodes": [{uri, id, name, type, label, parent}], "next"} in file order. */
int catalog_file_nodes(struct cache *cache, const char *path, const char *cursor,
                       const char *limit_text, json_t **answer, struct err *err);

/*
 * One node in full: every field read from the file, the effective
 * inherits_scale, channels with values and limits, parent and children as
 * URIs. `uri` as the client wrote it (percent-encoded).
 */
int catalog_node(struct cache *cache, const char *uri, json_t **answer, struct err *err);

/*
 * {"uri", "path", "modifiers": [{uri, id, name, label, parent, parent_uri,
 * type, region, group, formula_count}], "next"}: a file's modifier_library
 * in file order, paged as catalog_file_nodes pages nodes.
 */
int catalog_file_modifiers(struct cache *cache, const char *path, const char *cursor,
                           const char *limit_text, json_t **answer, struct err *err);

/*
 * One modifier in full: {uri, file, id, name, label, parent (as written),
 * parent_uri, channel {id, type, value, current_value, min, max, clamped,
 * locked, target_channel, target_uri}, region, group, delta_count,
 * skin_count, formulas [{output, stage, operations (as written), output_uri,
 * inputs}], drives [the outputs its formulas drive, once each]}. `uri` as
 * the client wrote it, FILE#ID. Errors: ERR_INVALID "invalid-uri" (field
 * "uri"), ERR_NOT_FOUND "file-not-found" / "modifier-not-found".
 */
int catalog_modifier(struct cache *cache, const char *uri, json_t **answer, struct err *err);

/* {"unresolved": [{from, field, target, target_uri}], "next"} over the whole cache. */
int catalog_unresolved(struct cache *cache, const char *cursor, const char *limit_text,
                       json_t **answer, struct err *err);

/*
 * The change feed after sequence number `since_text` (decimal digits; NULL
 * or "" = 0, the beginning): {"cache_id", "changes": [{seq, kind, path,
 * uri, sha256, generation, at}], "next" (the last seq listed, or since:
 * the next call's since), "latest" (the newest seq), "oldest" (the oldest
 * kept)}, at most `limit_text` changes (as other pages), read in one read
 * transaction. *caught_up says that nothing is newer than `since` and
 * `since` is the latest: what a long poll waits on. Errors: ERR_INVALID
 * "invalid-parameter" (field "since" or "limit"); ERR_GONE
 * "changes-pruned" (field "since", extras oldest, latest, cache_id) when
 * changes after `since` were pruned; the cache's.
 */
int catalog_changes(struct cache *cache, const char *since_text, const char *limit_text,
                    json_t **answer, bool *caught_up, struct err *err);


#endif
