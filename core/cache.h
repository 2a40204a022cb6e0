/*
 * cache: the SQLite store of ingested files, their nodes and channels,
 * modifiers and formulas.
 *
 * One `struct cache` is one connection with its prepared statements; it is
 * not thread-safe, so each thread opens its own and writers serialise (the
 * server keeps one writer behind a mutex). Schema migrations from schema/
 * are applied by cache_open. Every write is one transaction: it happens
 * whole or not at all.
 *
 * References (parent, source) are stored by target key and resolved when
 * read, so a file that arrives later resolves the references to it at once.
 *
 * Errors: ERR_NOT_FOUND "file-not-found"/"node-not-found" where stated,
 * ERR_UNAVAILABLE "cache-busy" when the database stays locked past the busy
 * timeout, ERR_NO_SPACE "insufficient-storage" when a write finds the disk
 * full (nothing of it is stored), ERR_UNAVAILABLE "draining" once the
 * process is stopping (stop.h: a write not yet committed, or a read
 * snapshot, gives up and rolls back), ERR_INTERNAL "out-of-memory" when
 * SQLite runs out of memory, ERR_INTERNAL "cache-error" for anything else
 * SQLite reports.
 */
#ifndef DSOND_CACHE_H
#define DSOND_CACHE_H

#include <stdbool.h>
#include <stddef.h>

#include "dson.h"
#include "err.h"
#include "formula.h"

struct cache;

/*
 * Opens (creating it and its folder when missing) the cache at `path` and
 * brings its schema to the newest version. *out is new: cache_close it.
 * Errors: ERR_INTERNAL "cache-open" (cannot create or open), "cache-too-new"
 * (written by a newer dsond), "cache-error" (a migration failed; nothing
 * of it is applied).
 */
int cache_open(const char *path, struct cache **out, struct err *err);

/*
 * Opens the cache at `path` read-only: nothing is created, migrated or
 * written through this connection (PRAGMA query_only), and the file may be
 * one that another process writes (then in WAL mode, whose -shm that
 * process made) or a snapshot. *out is new: cache_close it. Errors:
 * ERR_INTERNAL "cache-open" (missing, unreadable, not a dsond cache),
 * "cache-too-new" (a newer schema), "cache-too-old" (an older schema, which
 * only a writing dsond can migrate).
 */
int cache_open_read_only(const char *path, struct cache **out, struct err *err);

/* Whether the connection was opened by cache_open_read_only. */
bool cache_is_read_only(const struct cache *cache);

/* How many change-feed entries writes through this connection keep (the
 * oldest are pruned as new ones come); LIMIT_DEFAULT_CHANGE_LOG unless
 * set. 0 is taken as 1. */
void cache_set_change_log(struct cache *cache, size_t entries);

/* Finalises statements and closes the connection. Accepts NULL. */
void cache_close(struct cache *cache);

/* Schema version of the open cache (PRAGMA user_version). */
int cache_schema_version(struct cache *cache);

struct cache_file {
    long long file_id;
    char *path; /* decoded, normalised content path */
    char sha256[65];
    long long bytes;
    long long inflated_bytes;
    char *encoding;
    char *file_version; /* may be NULL */
    char *asset_id;     /* may be NULL */
    char *asset_type;   /* may be NULL */
    long long node_count;
    long long modifier_count; /* modifier_library entries */
    long long formula_count;  /* formulas of nodes and modifiers */
    bool stale;               /* stored by a dsond that read less: the same bytes are
                                 stored again */
    long long generation;
    char *ingested_at;
};

/* Releases the members of `file` and zeroes it. Accepts NULL. */
void cache_file_free(struct cache_file *file);
/* Releases `count` files and the array. Accepts NULL. */
void cache_file_array_free(struct cache_file *files, size_t count);

enum cache_store_status { CACHE_CREATED = 0, CACHE_REPLACED, CACHE_UNCHANGED };

/* Where a file read from a content root lives on the host. */
struct cache_origin {
    const char *host_path;
    long long host_size;
    long long host_mtime_ns;
};

/* What one ingest stores; all borrowed. doc's refs must be resolved. */
struct cache_upload {
    const char *path;   /* normalised content path */
    const char *sha256; /* hex digest of the bytes as uploaded */
    size_t bytes;
    size_t inflated_bytes;
    const char *encoding;
    const struct dson_file *doc;
    const struct cache_origin *origin; /* NULL for an upload over HTTP */
    /* Called inside the transaction once everything is written, before the
     * commit (may be NULL), with the new file's id and status: what must not
     * fail once the file is committed (the ingest's answer) is built here,
     * and its failure (-1 with err) rolls the store back. */
    int (*before_commit)(void *context, struct cache *cache, long long file_id,
                         enum cache_store_status status, struct err *err);
    void *before_commit_context;
};

/*
 * Stores `upload` in one transaction: a new file is created; a file at the
 * same path (case-insensitive) with other bytes is replaced whole; the same
 * bytes again change nothing. *status and *file_id say which. Errors:
 * those above and upload->before_commit's; nothing is stored after any.
 */
int cache_store(struct cache *cache, const struct cache_upload *upload,
                enum cache_store_status *status, long long *file_id, struct err *err);

/* Records that file `file_id` was read from a content root (host path, size,
 * mtime), as cache_store does for an upload with an origin. */
int cache_set_origin(struct cache *cache, long long file_id, const struct cache_origin *origin,
                     struct err *err);

/* A file read from a content root, as the last scan or on-demand ingest saw it. */
struct cache_root_file {
    long long file_id;
    char *host_path;
    long long host_size;
    long long host_mtime_ns;
};

/* Returns 1 and fills *out (host_path new) when the file at `key` came from
 * a content root, 0 when it is absent or was uploaded, -1 on error. */
int cache_get_root_file(struct cache *cache, const char *key, struct cache_root_file *out,
                        struct err *err);

/* Path keys of every file that came from a content root (new array of new
 * strings; free each and the array). */
int cache_list_root_keys(struct cache *cache, char ***keys, size_t *count, struct err *err);

/* A file that came from a content root: its path key and host path. */
struct cache_root_entry {
    char *key;
    char *host_path; /* NULL when the row has none */
};
/* Every file that came from a content root, by path key. *out is new
 * (cache_root_file_array_free). */
int cache_list_root_files(struct cache *cache, struct cache_root_entry **out, size_t *count,
                          struct err *err);
void cache_root_file_array_free(struct cache_root_entry *files, size_t count);

/*
 * What a cache connection does on a miss: ingests the file at a content
 * path from wherever the backing store is (the content roots) into the
 * cache, on demand. Returns 1 when it ingested the file, 0 when it has
 * none, -1 on error. `cache` is the connection that missed.
 */
typedef int (*cache_ingest_fn)(void *context, struct cache *cache, const char *content_path,
                               struct err *err);

/* Installs (or with NULL removes) the connection's on-demand ingest. */
void cache_set_ingest(struct cache *cache, cache_ingest_fn ingest, void *context);

/* Ingests `content_path` on demand (the installed cache_ingest_fn): 1
 * ingested, 0 not available (or none installed), -1 on error. */
int cache_ingest_missing(struct cache *cache, const char *content_path, struct err *err);

/* How many files were ingested on demand through this connection: a
 * reader inside a read transaction does not see them until it starts a
 * new one, so it compares counts to know. */
long long cache_ingest_count(const struct cache *cache);

/* The instances (scene.nodes) of file `file_id`, in file order. *out is new:
 * cache_instance_array_free. */
int cache_get_instances(struct cache *cache, long long file_id, struct dson_instance **out,
                        size_t *count, struct err *err);
void cache_instance_array_free(struct dson_instance *instances, size_t count);

/* 1 when file `file_id` has a scene instance `instance_id`, 0 when not, -1 on error. */
int cache_has_instance(struct cache *cache, long long file_id, const char *instance_id,
                       struct err *err);

/* The animations (scene.animations) of file `file_id`, in file order. *out
 * is new: cache_animation_array_free. */
int cache_get_animations(struct cache *cache, long long file_id, struct dson_animation **out,
                         size_t *count, struct err *err);
void cache_animation_array_free(struct dson_animation *animations, size_t count);

/* Metadata of the file at path key `key` into *out. ERR_NOT_FOUND "file-not-found". */
int cache_get_file(struct cache *cache, const char *key, struct cache_file *out, struct err *err);

/* Deletes the file at `key` and everything of it; *out (may be NULL) gets its
 * metadata as it was. ERR_NOT_FOUND "file-not-found". On a full disk it
 * runs in the connection's reserve (cache_set_reserve), which it gives back
 * for the purpose. */
int cache_delete_file(struct cache *cache, const char *key, struct cache_file *out,
                      struct err *err);

/*
 * Gives the connection the storage reserve of its database (borrowed; NULL
 * for none): every write that finds the disk full tells it, and a delete
 * may spend it (see reserve.h).
 */
struct reserve;
void cache_set_reserve(struct cache *cache, struct reserve *reserve);

/* Bytes of the database's free pages (SQLite fills them before it grows the
 * file) into *bytes. Errors: ERR_INTERNAL "cache-error". */
int cache_free_bytes(struct cache *cache, long long *bytes, struct err *err);

/* Up to `limit` files with path_key > `after_key` ("" from the start), by key. */
int cache_list_files(struct cache *cache, const char *after_key, size_t limit,
                     struct cache_file **out, size_t *count, struct err *err);

/* How many references in the whole cache are unresolved (as cache_unresolved lists). */
int cache_count_unresolved(struct cache *cache, long long *count, struct err *err);

/* Total files and nodes in the cache. */
int cache_totals(struct cache *cache, long long *files, long long *nodes, struct err *err);

/*
 * Gets node `node_id` of file `file_id`, channels and resolved-ref keys
 * included, into *out (release with dson_node_free). ERR_NOT_FOUND
 * "node-not-found".
 */
int cache_get_node(struct cache *cache, long long file_id, const char *node_id,
                   struct dson_node *out, struct err *err);

/* The same without the channels' verbatim JSON (dson_channel.raw stays
 * NULL): what evaluating transforms needs, read from one row. */
int cache_get_node_values(struct cache *cache, long long file_id, const char *node_id,
                          struct dson_node *out, struct err *err);

/* The id of the first node (by ordinal) named `name` in the file; *id is
 * new. ERR_NOT_FOUND "node-not-found". */
int cache_resolve_name(struct cache *cache, long long file_id, const char *name, char **id,
                       struct err *err);

/* Up to `limit` nodes of a file with ordinal > `after_ordinal`, in file order,
 * without their channels. Release with cache_node_array_free. */
int cache_list_nodes(struct cache *cache, long long file_id, long after_ordinal, size_t limit,
                     struct dson_node **out, size_t *count, struct err *err);
void cache_node_array_free(struct dson_node *nodes, size_t count);

/* A node as a key: which file, which id. */
struct cache_node_key {
    long long file_id;
    char *path;
    char *node_id;
};
void cache_node_key_array_free(struct cache_node_key *keys, size_t count);

/*
 * The nodes whose parent is the node (target_key, target_id) whose name is
 * `target_name` (references by id, and name-scheme references by its name
 * or id), ordered by file path then file order. *out is new (may be NULL
 * when *count is 0). `target_name` NULL means the id.
 */
int cache_children(struct cache *cache, const char *target_key, const char *target_id,
                   const char *target_name, struct cache_node_key **out, size_t *count,
                   struct err *err);

/* The same for the nodes whose `source` is that node (derived from it). */
int cache_derived(struct cache *cache, const char *target_key, const char *target_id,
                  const char *target_name, struct cache_node_key **out, size_t *count,
                  struct err *err);

/*
 * Every node of file `file_id` as cache_get_node_values reads one (label,
 * source, parent, extra and the channels' raw JSON left NULL), handed to
 * `each` one at a time in node id order: what a walk that needs many nodes
 * of a file reads with one statement instead of three per node. The node
 * and its texts are borrowed for the call only. Returns 0, or -1 when
 * `each` returned non-zero (it set err) or on the cache's errors.
 */
typedef int (*cache_node_fn)(void *context, const struct dson_node *node, struct err *err);
int cache_each_node_values(struct cache *cache, long long file_id, cache_node_fn each,
                           void *context, struct err *err);

/* A reference into a file, with the node that makes it (cache_each_referrer). */
struct cache_referrer {
    const char *target_id; /* the node named: an id, or a name (cache_ref_by_name) */
    long long file_id;     /* the referring node's file, */
    const char *path;      /* that file's path and key, */
    const char *path_key;
    const char *node_id; /* and the node's id */
};
typedef int (*cache_referrer_fn)(void *context, const struct cache_referrer *referrer,
                                 struct err *err);

/*
 * Every reference of `field` ("parent" | "source") into the file at
 * `target_key`, in target_id order (byte order): the rows cache_children
 * gives for each node of that file, all at once, but not in its order
 * within a target (by file key, then the referring node's position, which
 * is not read here), nor whether each is by name: an index holds the rest.
 * Borrowed for the call of `each` only. Returns 0, or -1 as
 * cache_each_node_values.
 */
int cache_each_referrer(struct cache *cache, const char *target_key, const char *field,
                        cache_referrer_fn each, void *context, struct err *err);

/* Whether node (file_id, node_id)'s reference `field` is by name (the name
 * scheme): 1 and *by_name, 0 when it has none, -1 on the cache's errors. */
int cache_ref_by_name(struct cache *cache, long long file_id, const char *node_id,
                      const char *field, bool *by_name, struct err *err);

/*
 * Resolves a stored reference, by id or (by_name) by name then id. Returns 1
 * with *file_id, *path and *node_id (new) when the target is in the cache,
 * 0 when not, -1 on error.
 */
int cache_resolve_ref(struct cache *cache, const struct dson_ref *ref, long long *file_id,
                      char **path, char **node_id, struct err *err);

/*
 * Resolves a node key: *file_id and *path (new) of the file at `key` when it
 * holds node `id`. Returns 1 when found, 0 when not (no error), -1 on error.
 */
int cache_resolve(struct cache *cache, const char *key, const char *id, long long *file_id,
                  char **path, struct err *err);

/* One reference whose target is not in the cache. */
struct cache_ref {
    char *from_path;
    char *from_id;
    char *field;       /* "parent" | "source" | "url" (a scene instance's definition) */
    char *target;      /* as written */
    char *target_path; /* decoded, normalised */
    char *target_id;
};
void cache_ref_array_free(struct cache_ref *refs, size_t count);

/*
 * Unresolved references of file `file_id` (or of every file when it is
 * -1), ordered by (from path, from ordinal, field), skipping the first
 * `offset`, at most `limit`.
 */
int cache_unresolved(struct cache *cache, long long file_id, size_t offset, size_t limit,
                     struct cache_ref **out, size_t *count, struct err *err);

/* ---- Finding nodes (schema 6) -------------------------------------------- */

/*
 * A definition (node_library entry) or a scene instance, as a search finds
 * it or a file lists it: enough to show it and to address it, not its
 * channels. Instance fields are NULL for a definition.
 */
struct cache_hit {
    bool instance;
    long long file_id;
    char *path;              /* content path of its file */
    char *id;                /* node id, or instance id */
    long ordinal;            /* position in node_library or scene.nodes */
    char *name;              /* NULL for an instance that names none */
    char *label;             /* NULL when absent */
    char *type;              /* NULL for an instance whose preview has none */
    char *parent;            /* as written, NULL for a root */
    char *url;               /* instance: its definition as written */
    struct dson_ref url_ref; /* instance: the definition's key; all NULL when unusable */
    char *parent_id;         /* instance: its parent's decoded instance id, NULL for a root */
    char *sort;              /* search: the value its order is by (the cursor's), else NULL */
};
void cache_hit_array_free(struct cache_hit *hits, size_t count);

/* One filter of a search: texts from `low` to `high` inclusive (NULL low:
 * no filter). Exact is [v, v]; a prefix p is [p, p "\xff"]. */
struct cache_range {
    const char *low;
    const char *high;
};

/* The index a search walks: the others are checked on the rows it meets. */
enum cache_search_by { CACHE_BY_NAME, CACHE_BY_LABEL, CACHE_BY_TYPE, CACHE_BY_FILE };

struct cache_search {
    bool instances;           /* scene instances, else definitions */
    enum cache_search_by by;  /* its range must be given */
    struct cache_range name;  /* exact, case-sensitive */
    struct cache_range label; /* ASCII case-insensitive: give it lower-cased */
    struct cache_range type;
    struct cache_range file; /* path keys (uri_path_key) */
    /* Continue after this row of an earlier page (after_sort NULL: from the start). */
    const char *after_sort;
    long long after_file;
    long after_ordinal;
    size_t limit;
};

/*
 * Up to search->limit matches in the walked index's order: by the `by`
 * column, then file_id, then ordinal (by file: path key, then ordinal).
 * *out is new (release with cache_hit_array_free).
 */
int cache_search_nodes(struct cache *cache, const struct cache_search *search,
                       struct cache_hit **out, size_t *count, struct err *err);

/*
 * The plan SQLite chooses for `search`: EXPLAIN QUERY PLAN's steps, one a
 * line ("SEARCH n USING INDEX nodes_search_name (name>? AND name<?)"), so
 * that a test or an operator can see which index serves it. *plan is new.
 */
int cache_search_plan(struct cache *cache, const struct cache_search *search, char **plan,
                      struct err *err);

/* The same for cache_list_files_filtered with these filters (each may be NULL). */
int cache_files_plan(struct cache *cache, const char *asset_type, const char *since, char **plan,
                     struct err *err);

/* Up to `limit` scene instances of a file with ordinal > `after_ordinal`, in file order. */
int cache_list_instances(struct cache *cache, long long file_id, long after_ordinal, size_t limit,
                         struct cache_hit **out, size_t *count, struct err *err);

/* The instances of file `file_id` whose parent is instance `instance_id`, in file order. */
int cache_instance_children(struct cache *cache, long long file_id, const char *instance_id,
                            struct cache_hit **out, size_t *count, struct err *err);

/* Instance `instance_id` of file `file_id` into *out (release with
 * dson_instance_free). ERR_NOT_FOUND "node-not-found". */
int cache_get_instance(struct cache *cache, long long file_id, const char *instance_id,
                       struct dson_instance *out, struct err *err);

/*
 * Like cache_list_files, filtered: `asset_type` (NULL: any) is
 * asset_info.type exactly, `since` (NULL: any) the earliest ingested_at,
 * in its stored form (RFC 3339 UTC with milliseconds, "…T…:…:…..mmmZ").
 */
int cache_list_files_filtered(struct cache *cache, const char *after_key, const char *asset_type,
                              const char *since, size_t limit, struct cache_file **out,
                              size_t *count, struct err *err);

/* ---- Modifiers and formulas (schema 5) ---------------------------------- */

/* A modifier_library entry as stored (its morph deltas and skin weights are
 * counted, not kept). */
struct cache_modifier {
    long long file_id;
    char *path; /* content path of its file */
    char *id;
    char *name;          /* falls back to id */
    char *label;         /* NULL when absent */
    char *parent;        /* as written, NULL when absent */
    char *parent_path;   /* the file the parent names (the modifier's own file when
                            the parent is "#id" or absent), normalised */
    char *parent_key;    /* uri_path_key(parent_path) */
    char *parent_id;     /* decoded id the parent names, NULL when absent */
    bool parent_by_name; /* the parent was written with the name scheme */
    char *channel_id;    /* the channel's id ("value"), NULL when there is no channel */
    char *type;          /* float | int | bool | alias (default float) */
    bool has_value;
    double value;
    bool has_current_value;
    double current_value;
    bool has_min, has_max;
    double min, max;
    bool clamped;
    bool locked;
    char *target_channel;      /* an alias's target as written, NULL otherwise */
    struct formula_url target; /* parsed; all NULL (slot FORMULA_PROPERTY_OTHER) when
                                  not an alias */
    char *region;              /* NULL when absent */
    char *group;               /* NULL when absent */
    long long delta_count;     /* morph.deltas.count (or the array's length); 0 when none */
    long long skin_count;      /* skin joints; 0 when none */
    long long formula_count;
    long ordinal; /* index in modifier_library */
};
void cache_modifier_free(struct cache_modifier *modifier);
void cache_modifier_array_free(struct cache_modifier *modifiers, size_t count);

/* A formula as stored, decoded. */
struct cache_formula {
    long long file_id;
    char *path;             /* content path of the file that holds the formula */
    char *owner_kind;       /* "node" | "modifier" */
    char *owner_id;         /* the node or modifier the formula is written in */
    long ordinal;           /* index among the file's formulas, in file order */
    char *output_text;      /* output as written */
    char *operations;       /* the operations array as written (compact JSON) */
    struct formula formula; /* parsed: output, stage, operations, inputs */
};
void cache_formula_free(struct cache_formula *formula);
void cache_formula_array_free(struct cache_formula *formulas, size_t count);

/*
 * The modifiers whose parent names a node (or a non-node id, such as a
 * geometry) of the file at path key `parent_key`, ordered by file path then
 * ordinal. *out is new (may be NULL when *count is 0).
 */
int cache_modifiers_by_parent_key(struct cache *cache, const char *parent_key,
                                  struct cache_modifier **out, size_t *count, struct err *err);

/* The formulas (in any file) whose output names an asset of the file at
 * path key `output_key`, ordered by file path then ordinal: what compiling
 * a rig needs, so output_text and operations are NULL (the program is all). */
int cache_formulas_by_output_key(struct cache *cache, const char *output_key,
                                 struct cache_formula **out, size_t *count, struct err *err);

/* Modifier `id` of file `file_id`. ERR_NOT_FOUND "modifier-not-found". */
int cache_get_modifier(struct cache *cache, long long file_id, const char *id,
                       struct cache_modifier *out, struct err *err);

/* Up to `limit` modifiers of a file with ordinal > `after_ordinal`, in file order. */
int cache_list_modifiers(struct cache *cache, long long file_id, long after_ordinal, size_t limit,
                         struct cache_modifier **out, size_t *count, struct err *err);

/* The formulas written in node or modifier `owner_id` ("node"/"modifier"
 * `owner_kind`) of file `file_id`, in order. */
int cache_formulas_of_owner(struct cache *cache, long long file_id, const char *owner_kind,
                            const char *owner_id, struct cache_formula **out, size_t *count,
                            struct err *err);

/* The modifier instances (scene.modifiers) of file `file_id`, in file
 * order. Release with cache_modifier_instance_array_free. */
int cache_get_modifier_instances(struct cache *cache, long long file_id, struct dson_modifier **out,
                                 size_t *count, struct err *err);
void cache_modifier_instance_array_free(struct dson_modifier *modifiers, size_t count);

/* ---- Snapshots and change notices ---------------------------------------- */

/*
 * SQLite's data_version of this connection: it changes when another
 * connection (in this process or another) has committed since the last
 * call. On a connection that only this process writes through, a change
 * means someone else wrote (`dsond ingest` into a served cache).
 * Errors: ERR_INTERNAL "cache-error".
 */
int cache_data_version(struct cache *cache, long long *version, struct err *err);

/*
 * Opens a read transaction: every read until cache_read_end sees one
 * version of the cache, whatever writers commit meanwhile (the cache is in
 * WAL mode, so writers are not held up). Not nested, and no write of this
 * connection (a store, an on-demand ingest) may happen inside it.
 * Errors: ERR_UNAVAILABLE "cache-busy", ERR_INTERNAL "cache-error".
 */
int cache_read_begin(struct cache *cache, struct err *err);
/* Ends the read transaction (a no-op when none is open). */
void cache_read_end(struct cache *cache);

/*
 * Told after each committed write of this connection (a store that changed
 * something, a delete): `path_key` is the file's key and `touched_keys` the
 * path keys of every other file whose rigs the new version can join (the
 * targets of node parents and sources, modifier parents and formula
 * outputs; not what it only reads), sorted and deduplicated, `path_key` itself
 * left out; none (NULL, 0) for a delete. Borrowed for the call. The list is
 * made before the commit, so running out of memory fails the write rather
 * than the notice.
 */
/* ---- The change feed (schema 7) -------------------------------------------- */

/*
 * Every store that changes a file and every delete adds one change to the
 * feed, in its own transaction: kind "ingest" (a new file), "replace" (new
 * bytes, or the same bytes stored again over a stale row) or "delete".
 * Sequence numbers only grow, and are never reused.
 */
struct cache_change {
    long long seq;
    char *kind;      /* ingest | replace | delete */
    char *path;      /* content path */
    char sha256[65]; /* of the version stored, or deleted */
    long long generation;
    char *at; /* RFC 3339, UTC */
};
void cache_change_array_free(struct cache_change *changes, size_t count);

/* Up to `limit` changes with seq > `after_seq`, oldest first. *out is new. */
int cache_list_changes(struct cache *cache, long long after_seq, size_t limit,
                       struct cache_change **out, size_t *count, struct err *err);

struct cache_change_bounds {
    long long oldest;  /* the oldest change kept (latest + 1 when none is) */
    long long latest;  /* the newest change ever made (0: none yet) */
    char cache_id[64]; /* the cache's random identity (cache_meta) */
};
int cache_change_bounds(struct cache *cache, struct cache_change_bounds *out, struct err *err);

/* What cache_snapshot copied. */
struct cache_snapshot_info {
    long long latest; /* the newest change in the copy */
    char cache_id[64];
    long long bytes; /* the copy's size */
};

/*
 * Copies the whole cache, as it is at the call (one read transaction of
 * `cache`, so commits meanwhile are not in it and do not wait for it), into
 * a new SQLite file at `dest_path` (an empty or missing file), in rollback
 * journal mode so that it opens read-only as a single file. `cancelled`
 * (may be NULL) is asked between steps of CACHE_SNAPSHOT_STEP_PAGES pages.
 * On error the caller removes `dest_path`. Errors: ERR_INTERNAL
 * "snapshot-failed", ERR_UNAVAILABLE "draining" (cancelled), "cache-busy".
 */
int cache_snapshot(struct cache *cache, const char *dest_path, bool (*cancelled)(void *),
                   void *context, struct cache_snapshot_info *info, struct err *err);

/* The size the cache's own header gives it (page count times page size):
 * a copy shorter than this was cut short. Errors: ERR_INTERNAL "cache-error". */
int cache_file_bytes(struct cache *cache, long long *bytes, struct err *err);
/*
 * A batch: the stores between cache_batch_begin and cache_batch_end share
 * one SQLite transaction, each still all or nothing (a savepoint: a store
 * that fails leaves the others), so that a scan of many small files pays
 * one commit for many of them. The listener hears of the batch's stores
 * after its commit. Nothing else (delete, read transactions) may run on the
 * connection inside a batch. Errors: cache-error (begin inside a batch; the
 * commit failing, which loses the batch's stores: the listener is then
 * told nothing).
 */
int cache_batch_begin(struct cache *cache, struct err *err);
/* Commits an open batch; 0 when none is open. */
int cache_batch_end(struct cache *cache, struct err *err);

typedef void (*cache_write_listener_fn)(void *context, const char *path_key,
                                        const char *const *touched_keys, size_t touched_count);
/* Installs (or with NULL removes) the connection's listener. */
void cache_set_write_listener(struct cache *cache, cache_write_listener_fn listener, void *context);

/*
 * A check that the next write of this connection (a store, a delete) makes
 * inside its own transaction: once it holds the database's write lock and
 * before it changes anything, so that what the check reads still holds at
 * the commit, whoever else writes the file (another process included). A
 * conditional write is so decided and made in one step. The check returns
 * 0 to let the write go on, or -1 with `err` set, which fails the write
 * (nothing changed) with that error. It stays set until a write of the
 * connection commits, so that a write the cache retries (a delete on a
 * full disk) is checked again and what that write brings along (files
 * ingested on demand for it) is not; clear it with NULL once the write is
 * done. `context` is borrowed.
 */
typedef int (*cache_write_check_fn)(void *context, struct cache *cache, struct err *err);
void cache_set_write_check(struct cache *cache, cache_write_check_fn check, void *context);

#endif
