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
#define CATALOG_PAGE_MAX     1000

/* {"files": [...], "next": cursor|null}; each file as in catalog_file without "unresolved".
 * ERR_INVALID "invalid-utf8" (field "cursor") for a cursor that is not UTF-8,
 * which no page ever hands out. ERR_INTERNAL "cache-corrupt" when a file's
 * path is not UTF-8 (only a cache written by a dsond that did not check can
 * hold one). */
int catalog_files(struct cache *cache, const char *cursor, const char *limit_text, json_t **answer,
                  struct err *err);

/*
 * catalog_files filtered: `type` (NULL or "": any) is asset_info.type
 * exactly ("figure", "scene", "preset_pose", "modifier"...), `since` (NULL
 * or "": any) an RFC 3339 date-time (2024-05-01T12:00:00Z, an offset or
 * fractional seconds allowed; a space before the offset is read as '+',
 * since query strings turn '+' into a space) of the earliest write to list:
 * files created or replaced at or after it. Paged as catalog_files.
 * Errors: ERR_INVALID "invalid-parameter" (field "type", "since", "limit"
 * or "cursor"), "invalid-utf8" (field "type"), the cache's.
 */
int catalog_files_filtered(struct cache *cache, const char *cursor, const char *limit_text,
                           const char *type, const char *since, json_t **answer, struct err *err);

/* Metadata of the file at decoded content path `path`, with its unresolved references. */
int catalog_file(struct cache *cache, const char *path, json_t **answer, struct err *err);

/*
 * {"uri", "path", "nodes": [...], "next"}: the file's definitions
 * (node_library, {uri, kind "definition", id, name, type, label, parent})
 * in file order, then its scene instances (scene.nodes, {uri, kind
 * "instance", id, name, label, type, parent, definition, stand_in}) in file
 * order. A definition page's cursor is its ordinal ("12"), an instance
 * page's "i" and the ordinal ("i12").
 */
int catalog_file_nodes(struct cache *cache, const char *path, const char *cursor,
                       const char *limit_text, json_t **answer, struct err *err);

/*
 * One node in full: every field read from the file, the effective
 * inherits_scale, channels with values and limits, parent and children as
 * URIs. `uri` as the client wrote it (percent-encoded). A URI that names a
 * scene instance (SCENE#instance_id; instance ids are looked up first, as
 * transform queries do) answers the instance: its definition (URI, whether
 * it is in the cache), parent, children, preview and channel overrides.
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

/* The parameters of a search, as the client gave them (each NULL when absent). */
struct catalog_search_params {
    const char *name;  /* exact, or a prefix ending in '*' ("lShldr*"); case-sensitive */
    const char *label; /* the same, ASCII case-insensitive */
    const char *type;  /* the same, case-sensitive ("figure", "bone", "fig*") */
    const char *file;  /* a content path as URIs write it, or a prefix ending in '*' */
    const char *kind;  /* "definition" or "instance"; NULL for both */
    const char *cursor;
    const char *limit;
};

/*
 * {"nodes": [...], "next"}: every definition, then every scene instance, in
 * the cache that matches all the filters given (at least one of name,
 * label, type, file), each as catalog_file_nodes lists it plus "file". The
 * search walks one index (an exact name, else an exact label, an exact
 * file, a name prefix, a label prefix, a file prefix, the type), in its
 * order, and checks the other filters on the rows it meets.
 * Errors: ERR_INVALID "invalid-parameter" (field: the parameter; a cursor
 * of another search), "invalid-utf8", "invalid-uri" / "path-escape" /
 * ERR_TOO_LONG "path-too-long" (field "file"), the cache's.
 */
int catalog_search(struct cache *cache, const struct catalog_search_params *params, json_t **answer,
                   struct err *err);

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
