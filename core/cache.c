/*
 * cache: SQLite connection, migrations, and every statement dsond runs.
 * All SQL of the project lives in this file and in schema/.
 */
#include "cache.h"

#include <assert.h>
#include <errno.h>
#include <math.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>

#include "limits.h"
#include "reserve.h"
#include "schema_sql.h"
#include "stop.h"
#include "uri.h"

/* "DSND" in the database header, so that tools can tell what the file is. */
#define CACHE_APPLICATION_ID  0x44534e44
#define CACHE_BUSY_TIMEOUT_MS 5000
/* SQLite virtual-machine steps between two looks at the stop flag: a
 * relaxed atomic load every thousand steps costs nothing measurable. */
#define CACHE_STOP_STRIDE 1000
/* WAL pages after which a commit checkpoints: SQLite's own default. */
#define CACHE_WAL_CHECKPOINT_PAGES 1000

enum statement_id {
    ST_FILE_BY_KEY,
    ST_FILE_INSERT,
    ST_FILE_UPDATE,
    ST_FILE_DELETE,
    ST_FILE_LIST,
    ST_NODES_DELETE,
    ST_NODE_INSERT,
    ST_REF_INSERT,
    ST_NODE_GET,
    ST_NODE_BY_NAME,
    ST_NODE_LIST,
    ST_CHANNELS_OF_NODE,
    ST_REFS_OF_NODE,
    ST_CHILDREN,
    ST_FILE_NODE_VALUES,
    ST_FILE_REFS,
    ST_REFERRERS_OF_FILE,
    ST_REF_SCHEME,
    ST_RESOLVE,
    ST_RESOLVE_NAME,
    ST_UNRESOLVED_FILE,
    ST_UNRESOLVED_ALL,
    ST_UNRESOLVED_COUNT,
    ST_TOTALS,
    ST_SET_ORIGIN,
    ST_SET_UPLOADED,
    ST_ROOT_FILE,
    ST_ROOT_KEYS,
    ST_ANIMATION_INSERT,
    ST_ANIMATIONS_DELETE,
    ST_ANIMATIONS_OF_FILE,
    ST_INSTANCE_INSERT,
    ST_INSTANCES_DELETE,
    ST_INSTANCES_OF_FILE,
    ST_INSTANCE_EXISTS,
    ST_MODIFIER_INSERT,
    ST_MODIFIERS_DELETE,
    ST_MODIFIERS_OF_FILE,
    ST_MODIFIER_DEF_INSERT,
    ST_MODIFIER_DEFS_DELETE,
    ST_MODIFIER_DEF_GET,
    ST_MODIFIER_DEF_LIST,
    ST_MODIFIER_DEFS_BY_PARENT,
    ST_FORMULA_INSERT,
    ST_FORMULAS_DELETE,
    ST_FORMULAS_BY_OUTPUT,
    ST_FORMULAS_OF_OWNER,
    ST_CHANGE_INSERT,
    ST_CHANGES_PRUNE,
    ST_CHANGES_AFTER,
    ST_CHANGES_BOUNDS,
    ST_ROOT_FILES,
    ST_INSTANCE_GET,
    ST_INSTANCE_LIST,
    ST_INSTANCE_CHILDREN,
    ST_SEARCH_NODES_NAME,
    ST_SEARCH_NODES_LABEL,
    ST_SEARCH_NODES_TYPE,
    ST_SEARCH_NODES_FILE,
    ST_SEARCH_INSTANCES_NAME,
    ST_SEARCH_INSTANCES_LABEL,
    ST_SEARCH_INSTANCES_TYPE,
    ST_SEARCH_INSTANCES_FILE,
    ST_FILE_LIST_TYPE,
    ST_FILE_LIST_SINCE,
    ST_COUNT
};

#define FILE_COLUMNS                                                                               \
    "file_id, path, sha256, bytes, inflated_bytes, encoding, file_version, asset_id, "             \
    "asset_type, node_count, generation, ingested_at, modifier_count, formula_count, "             \
    "stale"

/* What read_instance_item reads, in order. */
#define INSTANCE_COLUMNS                                                                           \
    "instance_id, name, label, url, url_path, url_key, url_id, parent, parent_id, "                \
    "parent_in_place, conform_target, rotation_order, inherits_scale, preview, channels, "         \
    "type"

/* What read_hit_item reads, in order: a definition or an instance found by
 * a search or listed with its file; the last column is what the search's
 * order is by (its keyset cursor continues after it). */
#define NODE_HIT_COLUMNS                                                                           \
    "0, n.file_id, f.path, n.node_id, n.ordinal, n.name, n.label, n.type, n.parent, "              \
    "NULL, NULL, NULL, NULL, NULL"
#define INSTANCE_HIT_COLUMNS                                                                       \
    "1, i.file_id, f.path, i.instance_id, i.ordinal, i.name, i.label, i.type, i.parent, "          \
    "i.url, i.url_path, i.url_key, i.url_id, i.parent_id"
#define INSTANCE_HIT_SELECT                                                                        \
    "SELECT " INSTANCE_HIT_COLUMNS ", NULL FROM instances i "                                      \
    "JOIN files f ON f.file_id = i.file_id "

/*
 * Searches. ?1..?2 is the range of the column the search walks (SORT, whose
 * index leads with it); ?3..?10 are the ranges of name, label, type and
 * file path key (NULL: no such filter), checked on each row the walk
 * meets; ?11..?13 the keyset (SORT, file_id, ordinal) of the previous
 * page's last row; ?14 the page size. An exact match is the range [v, v],
 * a prefix [p, p + 0xff]: no UTF-8 text has that byte, so the range holds
 * exactly the texts that start with p, and it is one index range.
 */
#define SEARCH_FILTERS(T)                                                                          \
    "(?3 IS NULL OR " T ".name BETWEEN ?3 AND ?4) "                                                \
    "AND (?5 IS NULL OR " T ".label COLLATE NOCASE BETWEEN ?5 AND ?6) "                            \
    "AND (?7 IS NULL OR " T ".type BETWEEN ?7 AND ?8) "                                            \
    "AND (?9 IS NULL OR f.path_key BETWEEN ?9 AND ?10) "
#define SEARCH_BY_COLUMN(COLUMNS, TABLE, T, SORT)                                                  \
    "SELECT " COLUMNS ", " SORT " FROM " TABLE " JOIN files f ON f.file_id = " T                   \
    ".file_id WHERE " SORT                                                                         \
    " BETWEEN ?1 AND ?2 AND " SEARCH_FILTERS(T) "AND (" SORT ", " T ".file_id, " T                 \
                                                ".ordinal) > (?11, ?12, ?13) ORDER BY " SORT       \
                                                ", " T ".file_id, " T ".ordinal LIMIT ?14"
#define SEARCH_NODES(SORT)     SEARCH_BY_COLUMN(NODE_HIT_COLUMNS, "nodes n", "n", SORT)
#define SEARCH_INSTANCES(SORT) SEARCH_BY_COLUMN(INSTANCE_HIT_COLUMNS, "instances i", "i", SORT)
/* By file: files in path order, each one's entries in file order. */
#define SEARCH_BY_FILE(COLUMNS, TABLE, T)                                                          \
    "SELECT " COLUMNS ", f.path_key FROM files f JOIN " TABLE " ON " T                             \
    ".file_id = f.file_id WHERE f.path_key BETWEEN ?1 AND ?2 AND " SEARCH_FILTERS(                 \
        T) "AND (f.path_key, " T ".ordinal) > (?11, ?13) ORDER BY f.path_key, " T ".ordinal "      \
           "LIMIT ?14"

/* What read_modifier_row reads, in order. */
#define MODIFIER_SELECT                                                                            \
    "SELECT m.file_id, f.path, m.modifier_id, m.name, m.label, m.parent, m.parent_path, "          \
    "m.parent_key, m.parent_id, m.parent_scheme, m.channel_id, m.type, m.value, "                  \
    "m.current_value, m.min, m.max, m.clamped, m.locked, m.target_channel, "                       \
    "m.target_node, m.target_path, m.target_key, m.target_asset, m.target_slot, "                  \
    "m.target_property, m.region, m.group_path, m.delta_count, m.skin_count, "                     \
    "m.formula_count, m.ordinal FROM modifiers m JOIN files f ON f.file_id = m.file_id "

/* What read_formula_row reads, in order. */
#define FORMULA_SELECT                                                                             \
    "SELECT fo.file_id, f.path, fo.owner_kind, fo.owner_id, fo.ordinal, fo.output, "               \
    "fo.operations, fo.program FROM formulas fo JOIN files f ON f.file_id = fo.file_id "

/* References (parent, source) and instance definitions (url) whose target is
 * not in the cache, with sort columns so that the union pages stably. */
#define UNRESOLVED_ROWS                                                                            \
    "SELECT f.path, r.node_id, r.field, r.target, r.target_path, r.target_id, "                    \
    "       f.path_key AS sort_key, n.ordinal AS sort_ordinal, r.file_id AS file_id "              \
    "FROM refs r JOIN files f ON f.file_id = r.file_id "                                           \
    "JOIN nodes n ON n.file_id = r.file_id AND n.node_id = r.node_id "                             \
    "WHERE NOT EXISTS (SELECT 1 FROM files t JOIN nodes tn ON tn.file_id = t.file_id "             \
    "                  WHERE t.path_key = r.target_key AND tn.node_id = r.target_id) "             \
    "  AND NOT (r.target_scheme = 'name' AND EXISTS (SELECT 1 FROM files t "                       \
    "           JOIN nodes tn ON tn.file_id = t.file_id "                                          \
    "           WHERE t.path_key = r.target_key AND tn.name = r.target_id)) "                      \
    "UNION ALL "                                                                                   \
    "SELECT f.path, i.instance_id, 'url', i.url, i.url_path, i.url_id, "                           \
    "       f.path_key, 1000000000 + i.ordinal, i.file_id "                                        \
    "FROM instances i JOIN files f ON f.file_id = i.file_id "                                      \
    "WHERE i.url_key IS NOT NULL AND NOT EXISTS (SELECT 1 FROM files t JOIN nodes tn "             \
    "      ON tn.file_id = t.file_id WHERE t.path_key = i.url_key AND tn.node_id = i.url_id)"      \
    ""

#define UNRESOLVED_SELECT(FILTER)                                                                  \
    "SELECT * FROM (" UNRESOLVED_ROWS ") " FILTER                                                  \
    " ORDER BY sort_key, sort_ordinal, 3 LIMIT ?3 OFFSET ?2"

static const char *const statement_sql[ST_COUNT] = {
    [ST_FILE_BY_KEY] = "SELECT " FILE_COLUMNS " FROM files WHERE path_key = ?1",
    [ST_FILE_INSERT] = "INSERT INTO files (path, path_key, sha256, bytes, inflated_bytes, "
                       "encoding, file_version, asset_id, asset_type, node_count, generation, "
                       "ingested_at, modifier_count, formula_count, stale) "
                       "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, 1, "
                       "strftime('%Y-%m-%dT%H:%M:%fZ', 'now'), ?12, ?13, 0)",
    [ST_FILE_UPDATE] = "UPDATE files SET path = ?1, sha256 = ?3, bytes = ?4, inflated_bytes = ?5, "
                       "encoding = ?6, file_version = ?7, asset_id = ?8, asset_type = ?9, "
                       "node_count = ?10, generation = generation + 1, "
                       "ingested_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now'), "
                       "modifier_count = ?12, formula_count = ?13, stale = 0 WHERE file_id = ?11",
    [ST_FILE_DELETE] = "DELETE FROM files WHERE file_id = ?1",
    [ST_FILE_LIST] = "SELECT " FILE_COLUMNS ", path_key FROM files WHERE path_key > ?1 "
                     "ORDER BY path_key LIMIT ?2",
    [ST_NODES_DELETE] = "DELETE FROM nodes WHERE file_id = ?1",
    [ST_NODE_INSERT] = "INSERT INTO nodes (file_id, node_id, ordinal, name, type, label, source, "
                       "parent, rotation_order, inherits_scale, extra, channel_pack, "
                       "channel_texts) "
                       "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13)",
    [ST_REF_INSERT] = "INSERT INTO refs (file_id, node_id, field, target, target_path, "
                      "target_key, target_id, target_scheme) "
                      "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)",
    [ST_NODE_GET] = "SELECT node_id, ordinal, name, type, label, source, parent, rotation_order, "
                    "inherits_scale, extra, channel_pack, channel_texts FROM nodes "
                    "WHERE file_id = ?1 AND node_id = ?2",
    [ST_NODE_BY_NAME] = "SELECT node_id FROM nodes WHERE file_id = ?1 AND name = ?2 "
                        "ORDER BY ordinal LIMIT 1",
    [ST_NODE_LIST] = "SELECT node_id, ordinal, name, type, label, source, parent, rotation_order, "
                     "inherits_scale, extra FROM nodes WHERE file_id = ?1 AND ordinal > ?2 "
                     "ORDER BY ordinal LIMIT ?3",
    [ST_CHANNELS_OF_NODE] = "SELECT property, axis, value, current_value, min, max, clamped, "
                            "locked, raw FROM channels WHERE file_id = ?1 AND node_id = ?2",
    [ST_REFS_OF_NODE] = "SELECT field, target_path, target_key, target_id, target_scheme "
                        "FROM refs WHERE file_id = ?1 AND node_id = ?2",
    /* By id, or by name for name-scheme references (which fall back to ids).
     * Two indexed lookups: an OR across them would scan every reference
     * into the file, once per node of a hierarchy. UNION ALL, with the name
     * lookup skipped when the name is the id (the one row both would give):
     * a UNION builds a temporary B-tree on every call, which tripled the
     * cost of the query that a hierarchy walk runs once per node. */
    [ST_CHILDREN] = "SELECT file_id, path, node_id FROM ("
                    "SELECT r.file_id, f.path, r.node_id, f.path_key, n.ordinal FROM refs r "
                    "JOIN files f ON f.file_id = r.file_id "
                    "JOIN nodes n ON n.file_id = r.file_id AND n.node_id = r.node_id "
                    "WHERE r.target_key = ?1 AND r.target_id = ?2 AND r.field = ?4 "
                    "UNION ALL "
                    "SELECT r.file_id, f.path, r.node_id, f.path_key, n.ordinal FROM refs r "
                    "JOIN files f ON f.file_id = r.file_id "
                    "JOIN nodes n ON n.file_id = r.file_id AND n.node_id = r.node_id "
                    "WHERE ?3 <> ?2 AND r.target_key = ?1 AND r.target_id = ?3 AND r.field = ?4 "
                    "AND r.target_scheme = 'name') "
                    "ORDER BY path_key, ordinal",
    /* A file's every node, and its every reference, both in node id order
     * (their keys' order), joined in C: two statements where a walk of the
     * file ran three per node, and no lookup per row. */
    [ST_FILE_NODE_VALUES] = "SELECT node_id, ordinal, name, type, rotation_order, inherits_scale, "
                            "channel_pack FROM nodes WHERE file_id = ?1 ORDER BY node_id",
    [ST_FILE_REFS] = "SELECT node_id, field, target_path, target_key, target_id, target_scheme "
                     "FROM refs WHERE file_id = ?1 ORDER BY node_id, field",
    /* ST_CHILDREN's rows for every node of a file at once, in target order,
     * from the index alone (refs_by_target holds the referring node's key
     * too): without the referring nodes' positions or the references'
     * schemes, which the caller asks for where it needs them. */
    [ST_REFERRERS_OF_FILE] = "SELECT r.target_id, r.file_id, f.path, f.path_key, r.node_id "
                             "FROM refs r JOIN files f ON f.file_id = r.file_id "
                             "WHERE r.target_key = ?1 AND r.field = ?2 ORDER BY r.target_id",
    [ST_REF_SCHEME] = "SELECT target_scheme FROM refs WHERE file_id = ?1 AND node_id = ?2 "
                      "AND field = ?3",
    [ST_RESOLVE] = "SELECT f.file_id, f.path FROM files f JOIN nodes n ON n.file_id = f.file_id "
                   "WHERE f.path_key = ?1 AND n.node_id = ?2",
    [ST_RESOLVE_NAME] = "SELECT f.file_id, f.path, n.node_id FROM files f "
                        "JOIN nodes n ON n.file_id = f.file_id "
                        "WHERE f.path_key = ?1 AND (n.name = ?2 OR n.node_id = ?2) "
                        "ORDER BY n.name = ?2 DESC, n.ordinal LIMIT 1",
    [ST_UNRESOLVED_FILE] = UNRESOLVED_SELECT("WHERE file_id = ?1"),
    [ST_UNRESOLVED_ALL] = UNRESOLVED_SELECT(""),
    [ST_UNRESOLVED_COUNT] = "SELECT count(*) FROM (" UNRESOLVED_ROWS ")",
    [ST_TOTALS] = "SELECT (SELECT count(*) FROM files), (SELECT count(*) FROM nodes)",
    [ST_SET_ORIGIN] = "UPDATE files SET origin = 'root', host_path = ?2, host_size = ?3, "
                      "host_mtime_ns = ?4 WHERE file_id = ?1",
    [ST_SET_UPLOADED] = "UPDATE files SET origin = 'upload', host_path = NULL, host_size = NULL, "
                        "host_mtime_ns = NULL WHERE file_id = ?1",
    [ST_ROOT_FILE] = "SELECT file_id, host_path, host_size, host_mtime_ns FROM files "
                     "WHERE path_key = ?1 AND origin = 'root'",
    [ST_ROOT_KEYS] = "SELECT path_key FROM files WHERE origin = 'root' ORDER BY path_key",
    [ST_ANIMATION_INSERT] = "INSERT INTO animations (file_id, ordinal, url, keys) "
                            "VALUES (?1, ?2, ?3, ?4)",
    [ST_ANIMATIONS_DELETE] = "DELETE FROM animations WHERE file_id = ?1",
    [ST_ANIMATIONS_OF_FILE] = "SELECT url, keys FROM animations WHERE file_id = ?1 "
                              "ORDER BY ordinal",
    [ST_INSTANCE_INSERT] =
        "INSERT INTO instances (file_id, instance_id, ordinal, name, label, url, "
        "url_path, url_key, url_id, parent, parent_id, parent_in_place, "
        "conform_target, rotation_order, inherits_scale, preview, channels, "
        "type) "
        "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, "
        "?15, ?16, ?17, ?18)",
    [ST_INSTANCES_DELETE] = "DELETE FROM instances WHERE file_id = ?1",
    [ST_INSTANCES_OF_FILE] = "SELECT " INSTANCE_COLUMNS " FROM instances WHERE file_id = ?1 "
                             "ORDER BY ordinal",
    [ST_INSTANCE_EXISTS] = "SELECT 1 FROM instances WHERE file_id = ?1 AND instance_id = ?2",
    [ST_MODIFIER_INSERT] = "INSERT INTO modifier_instances (file_id, instance_id, ordinal, url, "
                           "parent, value, raw) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7)",
    [ST_MODIFIERS_DELETE] = "DELETE FROM modifier_instances WHERE file_id = ?1",
    [ST_MODIFIERS_OF_FILE] = "SELECT instance_id, url, parent, value, raw FROM modifier_instances "
                             "WHERE file_id = ?1 ORDER BY ordinal",
    [ST_MODIFIER_DEF_INSERT] =
        "INSERT INTO modifiers (file_id, modifier_id, ordinal, name, label, parent, parent_path, "
        "parent_key, parent_id, parent_scheme, channel_id, type, value, current_value, min, max, "
        "clamped, locked, target_channel, target_node, target_path, target_key, target_asset, "
        "target_slot, target_property, region, group_path, delta_count, skin_count, "
        "formula_count) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12, ?13, ?14, "
        "?15, ?16, ?17, ?18, ?19, ?20, ?21, ?22, ?23, ?24, ?25, ?26, ?27, ?28, ?29, ?30)",
    [ST_MODIFIER_DEFS_DELETE] = "DELETE FROM modifiers WHERE file_id = ?1",
    [ST_MODIFIER_DEF_GET] = MODIFIER_SELECT "WHERE m.file_id = ?1 AND m.modifier_id = ?2",
    [ST_MODIFIER_DEF_LIST] = MODIFIER_SELECT "WHERE m.file_id = ?1 AND m.ordinal > ?2 "
                                             "ORDER BY m.ordinal LIMIT ?3",
    [ST_MODIFIER_DEFS_BY_PARENT] = MODIFIER_SELECT "WHERE m.parent_key = ?1 "
                                                   "ORDER BY f.path_key, m.ordinal",
    [ST_FORMULA_INSERT] = "INSERT INTO formulas (file_id, ordinal, owner_kind, owner_id, output, "
                          "output_key, output_asset, output_slot, stage, operations, program) "
                          "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11)",
    [ST_FORMULAS_DELETE] = "DELETE FROM formulas WHERE file_id = ?1",
    /* For compiling rigs: the program, not the text it was written as. */
    [ST_FORMULAS_BY_OUTPUT] = "SELECT fo.file_id, f.path, fo.owner_kind, fo.owner_id, fo.ordinal, "
                              "NULL, NULL, fo.program FROM formulas fo "
                              "JOIN files f ON f.file_id = fo.file_id WHERE fo.output_key = ?1 "
                              /* The index's own order (its key ends in the primary key), so
                               * that SQLite sorts nothing: cache_formulas_by_output_key puts
                               * the files in path order itself. */
                              "ORDER BY fo.file_id, fo.ordinal",
    [ST_FORMULAS_OF_OWNER] = FORMULA_SELECT "WHERE fo.file_id = ?1 AND fo.owner_kind = ?2 "
                                            "AND fo.owner_id = ?3 ORDER BY fo.ordinal",
    [ST_CHANGE_INSERT] = "INSERT INTO changes (kind, path, sha256, generation, at) "
                         "VALUES (?1, ?2, ?3, ?4, strftime('%Y-%m-%dT%H:%M:%fZ', 'now'))",
    [ST_CHANGES_PRUNE] = "DELETE FROM changes WHERE seq <= ?1",
    [ST_CHANGES_AFTER] = "SELECT seq, kind, path, sha256, generation, at FROM changes "
                         "WHERE seq > ?1 ORDER BY seq LIMIT ?2",
    /* The sequence counter, not max(seq): after every row is pruned (or
     * with none yet) the next number is still known. */
    [ST_CHANGES_BOUNDS] = "SELECT (SELECT min(seq) FROM changes), "
                          "coalesce((SELECT seq FROM sqlite_sequence WHERE name = 'changes'), 0), "
                          "(SELECT value FROM cache_meta WHERE key = 'cache_id')",
    [ST_ROOT_FILES] = "SELECT path_key, host_path FROM files WHERE origin = 'root' "
                      "ORDER BY path_key",
    [ST_INSTANCE_GET] = "SELECT " INSTANCE_COLUMNS " FROM instances "
                        "WHERE file_id = ?1 AND instance_id = ?2",
    [ST_INSTANCE_LIST] = INSTANCE_HIT_SELECT "WHERE i.file_id = ?1 AND i.ordinal > ?2 "
                                             "ORDER BY i.ordinal LIMIT ?3",
    [ST_INSTANCE_CHILDREN] = INSTANCE_HIT_SELECT "WHERE i.file_id = ?1 AND i.parent_id = ?2 "
                                                 "ORDER BY i.ordinal",
    [ST_SEARCH_NODES_NAME] = SEARCH_NODES("n.name"),
    [ST_SEARCH_NODES_LABEL] = SEARCH_NODES("n.label COLLATE NOCASE"),
    [ST_SEARCH_NODES_TYPE] = SEARCH_NODES("n.type"),
    [ST_SEARCH_NODES_FILE] = SEARCH_BY_FILE(NODE_HIT_COLUMNS, "nodes n", "n"),
    [ST_SEARCH_INSTANCES_NAME] = SEARCH_INSTANCES("i.name"),
    [ST_SEARCH_INSTANCES_LABEL] = SEARCH_INSTANCES("i.label COLLATE NOCASE"),
    [ST_SEARCH_INSTANCES_TYPE] = SEARCH_INSTANCES("i.type"),
    [ST_SEARCH_INSTANCES_FILE] = SEARCH_BY_FILE(INSTANCE_HIT_COLUMNS, "instances i", "i"),
    /* By type, the type's index gives the path order; since alone, the
     * time index finds the few files written lately and they are sorted
     * (walking every path to find them would read the whole table). */
    [ST_FILE_LIST_TYPE] = "SELECT " FILE_COLUMNS " FROM files WHERE asset_type = ?2 "
                          "AND path_key > ?1 AND (?3 IS NULL OR ingested_at >= ?3) "
                          "ORDER BY path_key LIMIT ?4",
    [ST_FILE_LIST_SINCE] = "SELECT " FILE_COLUMNS " FROM files INDEXED BY files_by_ingested "
                           "WHERE ingested_at >= ?3 AND path_key > ?1 ORDER BY path_key LIMIT ?4",
};

struct cache {
    sqlite3 *db;
    sqlite3_stmt *statements[ST_COUNT];
    cache_ingest_fn ingest;
    void *ingest_context;
    long long ingests; /* files ingested on demand on this connection */
    cache_write_listener_fn listener;
    void *listener_context;
    cache_write_check_fn write_check; /* see cache_set_write_check */
    void *write_check_context;
    bool reading;            /* inside cache_read_begin */
    bool read_only;          /* opened by cache_open_read_only */
    size_t change_log_max;   /* change-feed rows kept (cache_set_change_log) */
    bool writing;            /* inside a write transaction of cache_store or cache_delete_file */
    struct reserve *reserve; /* told when the disk is full; NULL for none */
    /* Inside cache_batch_begin: stores are savepoints, and what the
     * listener is to hear waits for the batch's commit. */
    bool batch;
    struct batch_notice *notices;
    size_t notice_count, notice_capacity;
};

struct batch_notice {
    char *key;
    char **touched;
    size_t touched_count;
};

/* Whether `rc` (from `cache`) means that the disk is full: SQLITE_FULL, or
 * an I/O error whose system error is one of running out of room (a quota,
 * or the process's file-size limit, which writes meet as EFBIG). */
static bool out_of_space(struct cache *cache, int rc)
{
    if ((rc & 0xff) == SQLITE_FULL)
        return true;
    if ((rc & 0xff) != SQLITE_IOERR || cache == NULL || cache->db == NULL)
        return false;
    int code = sqlite3_system_errno(cache->db);
    return code == ENOSPC || code == EDQUOT || code == EFBIG;
}

static int sqlite_error(struct cache *cache, int rc, struct err *err, const char *doing)
{
    /* Interrupted by the progress handler, or told by the busy handler to
     * stop waiting: the process is stopping, and this is why. */
    if (stop_requested() && ((rc & 0xff) == SQLITE_INTERRUPT || (rc & 0xff) == SQLITE_BUSY))
        return stop_check(err);
    if (out_of_space(cache, rc)) {
        char why[200];
        (void)snprintf(why, sizeof why, "SQLite: %s while %s",
                       cache != NULL && cache->db != NULL ? sqlite3_errmsg(cache->db)
                                                          : sqlite3_errstr(rc),
                       doing);
        reserve_note_full(cache != NULL ? cache->reserve : NULL, why);
        return err_set(err, ERR_NO_SPACE, "insufficient-storage",
                       "the disk under the cache is full (%s); nothing of this request was "
                       "stored: DELETE files or free space on the disk, then retry",
                       why);
    }
    if (rc == SQLITE_BUSY || rc == SQLITE_LOCKED)
        return err_set(err, ERR_UNAVAILABLE, "cache-busy",
                       "the cache stayed locked while %s; retry", doing);
    /* Memory, not the cache, failed: said so, as every other allocation is. */
    if ((rc & 0xff) == SQLITE_NOMEM ||
        (cache != NULL && cache->db != NULL && sqlite3_errcode(cache->db) == SQLITE_NOMEM))
        return err_set(err, ERR_INTERNAL, "out-of-memory", "out of memory while %s (SQLite)",
                       doing);
    return err_set(err, ERR_INTERNAL, "cache-error", "SQLite error while %s: %s", doing,
                   cache != NULL && cache->db != NULL ? sqlite3_errmsg(cache->db)
                                                      : sqlite3_errstr(rc));
}

/* The prepared statement `id`, reset and unbound, ready to bind. */
static sqlite3_stmt *statement(struct cache *cache, enum statement_id id, struct err *err)
{
    sqlite3_stmt *st = cache->statements[id];
    if (st == NULL) {
        int rc = sqlite3_prepare_v3(cache->db, statement_sql[id], -1, SQLITE_PREPARE_PERSISTENT,
                                    &st, NULL);
        if (rc != SQLITE_OK) {
            sqlite_error(cache, rc, err, "preparing a statement");
            return NULL;
        }
        cache->statements[id] = st;
    }
    sqlite3_reset(st);
    sqlite3_clear_bindings(st);
    return st;
}

static int exec_sql(struct cache *cache, const char *sql, struct err *err, const char *doing)
{
    int rc = sqlite3_exec(cache->db, sql, NULL, NULL, NULL);
    return rc == SQLITE_OK ? 0 : sqlite_error(cache, rc, err, doing);
}

static void bind_text_or_null(sqlite3_stmt *st, int index, const char *text)
{
    if (text != NULL)
        sqlite3_bind_text(st, index, text, -1, SQLITE_STATIC);
    else
        sqlite3_bind_null(st, index);
}

static char *column_strdup(sqlite3_stmt *st, int column)
{
    const unsigned char *text = sqlite3_column_text(st, column);
    return text != NULL ? strdup((const char *)text) : NULL;
}

/* Creates every missing folder above `path` (mkdir -p of its dirname). */
static int make_parent_folders(const char *path, struct err *err)
{
    char *copy = strdup(path);
    int rc = 0;
    if (copy == NULL)
        return err_nomem(err);
    for (char *p = copy + 1; *p; p++) {
        if (*p != '/')
            continue;
        *p = '\0';
        if (mkdir(copy, 0755) != 0 && errno != EEXIST) {
            rc = err_set(err, ERR_INTERNAL, "cache-open", "cannot create folder %s: %s", copy,
                         strerror(errno));
            break;
        }
        *p = '/';
    }
    free(copy);
    return rc;
}

static int migrate(struct cache *cache, struct err *err)
{
    sqlite3_stmt *st = NULL;
    int version = 0, rc = -1;
    if (exec_sql(cache, "BEGIN IMMEDIATE", err, "starting the migration") != 0)
        return -1;
    if (sqlite3_prepare_v2(cache->db, "PRAGMA user_version", -1, &st, NULL) != SQLITE_OK ||
        sqlite3_step(st) != SQLITE_ROW) {
        sqlite_error(cache, sqlite3_errcode(cache->db), err, "reading the schema version");
        goto out;
    }
    version = sqlite3_column_int(st, 0);
    /* A statement still running would lock the schema against a DROP. */
    sqlite3_finalize(st);
    st = NULL;
    if (version > schema_migration_count) {
        err_set(err, ERR_INTERNAL, "cache-too-new",
                "the cache has schema version %d; this dsond knows up to %d", version,
                schema_migration_count);
        goto out;
    }
    for (int i = version; i < schema_migration_count; i++) {
        char pragma[64];
        if (exec_sql(cache, schema_migrations[i].sql, err, "applying a schema migration") != 0) {
            char detail[sizeof err->detail];
            (void)snprintf(detail, sizeof detail, "%s", err->detail);
            err_set(err, ERR_INTERNAL, "cache-error", "schema/%s: %s", schema_migrations[i].name,
                    detail);
            goto out;
        }
        (void)snprintf(pragma, sizeof pragma, "PRAGMA user_version = %d", i + 1);
        if (exec_sql(cache, pragma, err, "recording the schema version") != 0)
            goto out;
    }
    if (version == 0) {
        char pragma[64];
        (void)snprintf(pragma, sizeof pragma, "PRAGMA application_id = %d", CACHE_APPLICATION_ID);
        if (exec_sql(cache, pragma, err, "setting the application id") != 0)
            goto out;
    }
    rc = exec_sql(cache, "COMMIT", err, "committing the migration");
out:
    sqlite3_finalize(st);
    if (rc != 0)
        sqlite3_exec(cache->db, "ROLLBACK", NULL, NULL, NULL);
    return rc;
}

/*
 * After a write found the disk full: the reserve is given back so that the
 * checkpoint can move what the WAL holds into the database, which lets the
 * next write start the WAL over (in the room the failed one took, too), and
 * the reserve is taken again if the disk has room for it. Without this,
 * committed pages the database could not take in would stay in the WAL,
 * every later write would have to grow it, and nothing, deletes included,
 * could be written again.
 */
/* Takes the reserve again after it was given back. When the disk lacks
 * the room, the write-ahead log is what grew into it: the log is cut back
 * to nothing (TRUNCATE hands its space to the filesystem) and the reserve
 * tried once more, so that deletes alone can make the storage writable
 * again. Best effort, as every checkpoint here. */
static void retake_reserve(struct cache *cache)
{
    if (reserve_refill(cache->reserve))
        return;
    sqlite3_wal_checkpoint_v2(cache->db, NULL, SQLITE_CHECKPOINT_TRUNCATE, NULL, NULL);
    reserve_refill(cache->reserve);
}

static void make_room(struct cache *cache)
{
    if (!reserve_release(cache->reserve))
        return;
    /* Best effort: a reader may hold the WAL; the next checkpoint goes on.
     * RESTART, not TRUNCATE: the WAL file stays the size it is, so that the
     * next write reuses it from its start instead of growing it again. */
    sqlite3_wal_checkpoint_v2(cache->db, NULL, SQLITE_CHECKPOINT_RESTART, NULL, NULL);
    retake_reserve(cache);
}

/* SQLite's automatic checkpoint (sqlite3_wal_autocheckpoint's, at as many
 * pages), except that a checkpoint that finds the disk full is not ignored:
 * it makes room as a failed write does. */
static int on_wal_commit(void *context, sqlite3 *db, const char *name, int pages)
{
    struct cache *cache = context;
    if (pages < CACHE_WAL_CHECKPOINT_PAGES)
        return SQLITE_OK;
    int rc = sqlite3_wal_checkpoint_v2(db, name, SQLITE_CHECKPOINT_PASSIVE, NULL, NULL);
    if (out_of_space(cache, rc)) {
        reserve_note_full(cache->reserve, "the database could not take in its write-ahead log");
        make_room(cache);
    }
    /* The commit has happened whatever the checkpoint did. */
    return SQLITE_OK;
}

/* Gives up a statement once the process is stopping, but only inside a
 * transaction of dsond's own (a write not yet committed, a read snapshot):
 * what runs outside one, such as the reads that answer a committed ingest,
 * must finish. */
static int on_progress(void *context)
{
    const struct cache *cache = context;
    return (cache->writing || cache->reading) && stop_requested();
}

/* sqlite3_busy_timeout's waits (its delays, up to CACHE_BUSY_TIMEOUT_MS in
 * all), except that a stop ends the wait: a write queued behind another
 * writer is then answered at once. */
static int on_busy(void *context, int attempt)
{
    static const int delays_ms[] = {1, 2, 5, 10, 15, 20, 25, 25, 25, 50, 50, 100};
    const int count = (int)(sizeof delays_ms / sizeof delays_ms[0]);
    (void)context;
    if (stop_requested())
        return 0;
    int waited = 0;
    for (int i = 0; i < attempt && i < count; i++)
        waited += delays_ms[i];
    if (attempt >= count)
        waited += (attempt - count) * delays_ms[count - 1];
    int delay = delays_ms[attempt < count ? attempt : count - 1];
    if (waited >= CACHE_BUSY_TIMEOUT_MS)
        return 0;
    if (waited + delay > CACHE_BUSY_TIMEOUT_MS)
        delay = CACHE_BUSY_TIMEOUT_MS - waited;
    struct timespec pause = {0, (long)delay * 1000000L};
    nanosleep(&pause, NULL);
    return 1;
}

/* SQLite's page cache of each connection, in KiB (negative, as the PRAGMA
 * takes it): what a write transaction of any size holds before it spills
 * dirty pages to the WAL, so part of every ingest's peak memory. Compiled
 * rigs keep queries off SQLite; a large ingest measured the same CPU time
 * with 8 MiB as with 32 MiB (bones20k.dsf, commit 2.53 s against 2.55 s). */
#define CACHE_PAGE_CACHE "-8192"

int cache_open(const char *path, struct cache **out, struct err *err)
{
    struct cache *cache = calloc(1, sizeof *cache);
    int rc;
    if (cache == NULL)
        return err_nomem(err);
    if (make_parent_folders(path, err) != 0)
        goto fail;
    rc = sqlite3_open_v2(path, &cache->db,
                         SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_NOMUTEX, NULL);
    if (rc != SQLITE_OK) {
        err_set(err, ERR_INTERNAL, "cache-open", "cannot open the cache %s: %s", path,
                cache->db != NULL ? sqlite3_errmsg(cache->db) : sqlite3_errstr(rc));
        goto fail;
    }
    sqlite3_busy_handler(cache->db, on_busy, cache);
    sqlite3_progress_handler(cache->db, CACHE_STOP_STRIDE, on_progress, cache);
    sqlite3_wal_hook(cache->db, on_wal_commit, cache);
    /* Debian's SQLite defaults to synchronous=FULL and secure_delete=ON; a
     * cache that can be rebuilt wants neither. WAL lets readers run while
     * the single writer commits. The page cache (CACHE_PAGE_CACHE) is per
     * connection. */
    if (exec_sql(cache,
                 "PRAGMA journal_mode = WAL; PRAGMA synchronous = NORMAL; "
                 "PRAGMA secure_delete = OFF; PRAGMA foreign_keys = ON; "
                 "PRAGMA temp_store = MEMORY; PRAGMA cache_size = " CACHE_PAGE_CACHE ";",
                 err, "configuring the connection") != 0)
        goto fail;
    if (migrate(cache, err) != 0)
        goto fail;
    cache->change_log_max = LIMIT_DEFAULT_CHANGE_LOG;
    *out = cache;
    return 0;
fail:
    cache_close(cache);
    return -1;
}

/* PRAGMA `name` of the open connection as an integer, or -1. */
static long long pragma_integer(struct cache *cache, const char *name)
{
    char sql[64];
    sqlite3_stmt *st = NULL;
    long long value = -1;
    (void)snprintf(sql, sizeof sql, "PRAGMA %s", name);
    if (sqlite3_prepare_v2(cache->db, sql, -1, &st, NULL) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW)
        value = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
    return value;
}

int cache_open_read_only(const char *path, struct cache **out, struct err *err)
{
    struct cache *cache = calloc(1, sizeof *cache);
    if (cache == NULL)
        return err_nomem(err);
    cache->read_only = true;
    int rc = sqlite3_open_v2(path, &cache->db, SQLITE_OPEN_READONLY | SQLITE_OPEN_NOMUTEX, NULL);
    if (rc != SQLITE_OK) {
        err_set(err, ERR_INTERNAL, "cache-open", "cannot open the cache %s read-only: %s", path,
                cache->db != NULL ? sqlite3_errmsg(cache->db) : sqlite3_errstr(rc));
        goto fail;
    }
    sqlite3_busy_timeout(cache->db, CACHE_BUSY_TIMEOUT_MS);
    /* query_only: even a statement that would write (a bug) is refused. */
    if (sqlite3_exec(cache->db,
                     "PRAGMA query_only = ON; PRAGMA temp_store = MEMORY; "
                     "PRAGMA cache_size = " CACHE_PAGE_CACHE ";",
                     NULL, NULL, NULL) != SQLITE_OK) {
        err_set(err, ERR_INTERNAL, "cache-open", "cannot read the cache %s: %s", path,
                sqlite3_errmsg(cache->db));
        goto fail;
    }
    /* The first read is what finds a file that is not SQLite, or a WAL
     * cache whose -shm cannot be made (the folder is read-only). */
    long long application_id = pragma_integer(cache, "application_id");
    long long version = pragma_integer(cache, "user_version");
    if (application_id < 0 || version < 0) {
        err_set(err, ERR_INTERNAL, "cache-open", "cannot read the cache %s: %s", path,
                sqlite3_errmsg(cache->db));
        goto fail;
    }
    if (application_id != CACHE_APPLICATION_ID) {
        err_set(err, ERR_INTERNAL, "cache-open",
                "%s is not a dsond cache (its SQLite application_id is %lld)", path,
                application_id);
        goto fail;
    }
    if (version > schema_migration_count) {
        err_set(err, ERR_INTERNAL, "cache-too-new",
                "the cache has schema version %lld; this dsond knows up to %d", version,
                schema_migration_count);
        goto fail;
    }
    if (version < schema_migration_count) {
        err_set(err, ERR_INTERNAL, "cache-too-old",
                "the cache has schema version %lld and this dsond needs %d, which a read-only "
                "dsond cannot migrate to: open it once with dsond serve or dsond ingest",
                version, schema_migration_count);
        goto fail;
    }
    *out = cache;
    return 0;
fail:
    cache_close(cache);
    return -1;
}

bool cache_is_read_only(const struct cache *cache)
{
    return cache->read_only;
}

void cache_set_change_log(struct cache *cache, size_t entries)
{
    cache->change_log_max = entries > 0 ? entries : 1;
}

void cache_close(struct cache *cache)
{
    if (cache == NULL)
        return;
    /* A batch left open is committed, as each of its stores would have been. */
    cache_batch_end(cache, NULL);
    free(cache->notices);
    for (int i = 0; i < ST_COUNT; i++)
        sqlite3_finalize(cache->statements[i]);
    if (cache->db != NULL)
        sqlite3_close(cache->db);
    free(cache);
}

int cache_schema_version(struct cache *cache)
{
    sqlite3_stmt *st = NULL;
    int version = -1;
    if (sqlite3_prepare_v2(cache->db, "PRAGMA user_version", -1, &st, NULL) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW)
        version = sqlite3_column_int(st, 0);
    sqlite3_finalize(st);
    return version;
}

void cache_file_free(struct cache_file *file)
{
    if (file == NULL)
        return;
    free(file->path);
    free(file->encoding);
    free(file->file_version);
    free(file->asset_id);
    free(file->asset_type);
    free(file->ingested_at);
    memset(file, 0, sizeof *file);
}

static int read_file_row(sqlite3_stmt *st, struct cache_file *out, struct err *err)
{
    memset(out, 0, sizeof *out);
    out->file_id = sqlite3_column_int64(st, 0);
    out->path = column_strdup(st, 1);
    (void)snprintf(out->sha256, sizeof out->sha256, "%s", (const char *)sqlite3_column_text(st, 2));
    out->bytes = sqlite3_column_int64(st, 3);
    out->inflated_bytes = sqlite3_column_int64(st, 4);
    out->encoding = column_strdup(st, 5);
    out->file_version = column_strdup(st, 6);
    out->asset_id = column_strdup(st, 7);
    out->asset_type = column_strdup(st, 8);
    out->node_count = sqlite3_column_int64(st, 9);
    out->generation = sqlite3_column_int64(st, 10);
    out->ingested_at = column_strdup(st, 11);
    out->modifier_count = sqlite3_column_int64(st, 12);
    out->formula_count = sqlite3_column_int64(st, 13);
    out->stale = sqlite3_column_int(st, 14) != 0;
    if (out->path == NULL || out->encoding == NULL || out->ingested_at == NULL) {
        cache_file_free(out);
        return err_nomem(err);
    }
    return 0;
}

/* 1 found (into *out), 0 absent, -1 error. */
static int find_file(struct cache *cache, const char *key, struct cache_file *out, struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_FILE_BY_KEY, err);
    if (st == NULL)
        return -1;
    sqlite3_bind_text(st, 1, key, -1, SQLITE_STATIC);
    int rc = sqlite3_step(st);
    if (rc == SQLITE_DONE)
        return 0;
    if (rc != SQLITE_ROW)
        return sqlite_error(cache, rc, err, "reading a file");
    int result = read_file_row(st, out, err) == 0 ? 1 : -1;
    sqlite3_reset(st);
    return result;
}

int cache_get_file(struct cache *cache, const char *key, struct cache_file *out, struct err *err)
{
    int found = find_file(cache, key, out, err);
    if (found < 0)
        return -1;
    if (found == 0)
        return err_set(err, ERR_NOT_FOUND, "file-not-found", "no file %s in the cache", key);
    return 0;
}

static int step_done(struct cache *cache, sqlite3_stmt *st, struct err *err, const char *doing)
{
    int rc = sqlite3_step(st);
    sqlite3_reset(st);
    return rc == SQLITE_DONE ? 0 : sqlite_error(cache, rc, err, doing);
}

/*
 * The channel pack, in the machine's own byte order (the cache is a local
 * file of this machine, rebuilt from the content). Version 2: a version
 * byte, then for each channel that is not all zeros its slot, its flags,
 * a mask of which of its four doubles (value, current_value, min, max) are
 * not zero, and those doubles: a node has a few channels, and the pack of
 * all 19 was most of its row, which a walk of a file reads whole.
 * Version 1 (rows written before): per slot a flags byte and the four
 * doubles.
 */
#define PACK_VERSION_FULL 1
#define PACK_VERSION      2
#define PACK_FULL_BYTES   (1 + DSON_SLOT_COUNT * (1 + 4 * sizeof(double)))
#define PACK_BYTES        (1 + DSON_SLOT_COUNT * (3 + 4 * sizeof(double)))

enum pack_flag {
    PACK_PRESENT = 1,
    PACK_VALUE = 2,
    PACK_CURRENT = 4,
    PACK_MIN = 8,
    PACK_MAX = 16,
    PACK_CLAMPED = 32,
    PACK_LOCKED = 64
};

/* +0.0 exactly (-0.0 is kept: a pack keeps the sign). */
static bool is_zero_bits(double v)
{
    return v == 0.0 && !signbit(v);
}

/* The pack of `node` into `pack`; returns its size. */
static size_t pack_channels(const struct dson_node *node, unsigned char pack[PACK_BYTES])
{
    unsigned char *at = pack;
    *at++ = PACK_VERSION;
    for (int slot = 0; slot < DSON_SLOT_COUNT; slot++) {
        const struct dson_channel *c = &node->channels[slot];
        unsigned char flags =
            (unsigned char)((c->present ? PACK_PRESENT : 0) | (c->has_value ? PACK_VALUE : 0) |
                            (c->has_current_value ? PACK_CURRENT : 0) |
                            (c->has_min ? PACK_MIN : 0) | (c->has_max ? PACK_MAX : 0) |
                            (c->clamped ? PACK_CLAMPED : 0) | (c->locked ? PACK_LOCKED : 0));
        double values[4] = {c->value, c->current_value, c->min, c->max};
        unsigned char mask = 0;
        for (int v = 0; v < 4; v++)
            mask |= (unsigned char)(is_zero_bits(values[v]) ? 0 : 1 << v);
        if (flags == 0 && mask == 0)
            continue;
        *at++ = (unsigned char)slot;
        *at++ = flags;
        *at++ = mask;
        for (int v = 0; v < 4; v++)
            if (mask & (1 << v)) {
                memcpy(at, &values[v], sizeof values[v]);
                at += sizeof values[v];
            }
    }
    return (size_t)(at - pack);
}

static void set_channel(struct dson_channel *c, unsigned char flags, const double values[4])
{
    c->present = flags & PACK_PRESENT;
    c->has_value = flags & PACK_VALUE;
    c->has_current_value = flags & PACK_CURRENT;
    c->has_min = flags & PACK_MIN;
    c->has_max = flags & PACK_MAX;
    c->clamped = flags & PACK_CLAMPED;
    c->locked = flags & PACK_LOCKED;
    c->value = values[0];
    c->current_value = values[1];
    c->min = values[2];
    c->max = values[3];
}

/* 0 when `blob` is a pack of either version (channels filled, raw left
 * NULL; the node's channels are zeros before); -1 for anything else, and
 * the channels are then read from their table. */
static int unpack_channels(const void *blob, int size, struct dson_node *node)
{
    const unsigned char *at = blob, *end = at + (size > 0 ? size : 0);
    if (blob == NULL || size < 1)
        return -1;
    if (at[0] == PACK_VERSION_FULL) {
        if (size != (int)PACK_FULL_BYTES)
            return -1;
        at++;
        for (int slot = 0; slot < DSON_SLOT_COUNT; slot++) {
            unsigned char flags = *at++;
            double values[4];
            memcpy(values, at, sizeof values);
            at += sizeof values;
            set_channel(&node->channels[slot], flags, values);
        }
        return 0;
    }
    if (at[0] != PACK_VERSION)
        return -1;
    at++;
    while (at < end) {
        if (end - at < 3 || at[0] >= DSON_SLOT_COUNT)
            goto bad;
        int slot = at[0];
        unsigned char flags = at[1], mask = at[2];
        double values[4] = {0, 0, 0, 0};
        at += 3;
        for (int v = 0; v < 4; v++) {
            if (!(mask & (1 << v)))
                continue;
            if (end - at < (long)sizeof values[v])
                goto bad;
            memcpy(&values[v], at, sizeof values[v]);
            at += sizeof values[v];
        }
        set_channel(&node->channels[slot], flags, values);
    }
    return 0;
bad:
    memset(node->channels, 0, sizeof node->channels);
    return -1;
}

/* Insert statement `insert` of a file's row with its first three parameters
 * bound, as every per-file table starts: file id, the row's id, its ordinal
 * in the file. NULL on error. */
static sqlite3_stmt *file_row(struct cache *cache, enum statement_id insert, long long file_id,
                              const char *id, long long ordinal, struct err *err)
{
    sqlite3_stmt *st = statement(cache, insert, err);
    if (st == NULL)
        return NULL;
    sqlite3_bind_int64(st, 1, file_id);
    sqlite3_bind_text(st, 2, id, -1, SQLITE_STATIC);
    sqlite3_bind_int64(st, 3, ordinal);
    return st;
}

/*
 * The node's channels as written, for its channel_texts column (schema
 * 9): "SLOT:JSON\n" per channel it has, in slot order; NULL when it has
 * none. *out is new; -1 when out of memory.
 */
static int channel_texts(const struct dson_node *node, const struct dson_node_texts *texts,
                         char **out, struct err *err)
{
    size_t size = 1;
    *out = NULL;
    for (int slot = 0; slot < DSON_SLOT_COUNT; slot++)
        if (node->channels[slot].present)
            size += 4 + strlen(texts->raw[slot] != NULL ? texts->raw[slot] : "{}");
    if (size == 1)
        return 0;
    char *text = malloc(size), *at = text;
    if (text == NULL)
        return err_nomem(err);
    for (int slot = 0; slot < DSON_SLOT_COUNT; slot++) {
        if (!node->channels[slot].present)
            continue;
        const char *raw = texts->raw[slot] != NULL ? texts->raw[slot] : "{}";
        size_t len = strlen(raw);
        if (slot >= 10)
            *at++ = (char)('0' + slot / 10);
        *at++ = (char)('0' + slot % 10);
        *at++ = ':';
        memcpy(at, raw, len);
        at += len;
        *at++ = '\n';
    }
    *at = '\0';
    *out = text;
    return 0;
}

static int insert_node(struct cache *cache, long long file_id, const struct dson_node *node,
                       const struct dson_node_texts *texts, struct err *err)
{
    unsigned char pack[PACK_BYTES];
    char *channels = NULL;
    sqlite3_stmt *st = file_row(cache, ST_NODE_INSERT, file_id, node->id, node->ordinal, err);
    if (st == NULL || channel_texts(node, texts, &channels, err) != 0)
        return -1;
    sqlite3_bind_text(st, 4, node->name, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 5, node->type, -1, SQLITE_STATIC);
    bind_text_or_null(st, 6, node->label);
    bind_text_or_null(st, 7, node->source);
    bind_text_or_null(st, 8, node->parent);
    sqlite3_bind_text(st, 9, xform_order_name(node->order), -1, SQLITE_STATIC);
    if (node->inherits_scale >= 0)
        sqlite3_bind_int(st, 10, node->inherits_scale);
    bind_text_or_null(st, 11, texts->extra);
    size_t pack_len = pack_channels(node, pack);
    sqlite3_bind_blob(st, 12, pack, (int)pack_len, SQLITE_STATIC);
    bind_text_or_null(st, 13, channels);
    int stored = step_done(cache, st, err, "storing a node");
    free(channels);
    if (stored != 0)
        return -1;

    const struct dson_ref *refs[2] = {&node->parent_ref, &node->source_ref};
    const char *fields[2] = {"parent", "source"};
    const char *targets[2] = {node->parent, node->source};
    for (int i = 0; i < 2; i++) {
        if (refs[i]->key == NULL)
            continue;
        st = statement(cache, ST_REF_INSERT, err);
        if (st == NULL)
            return -1;
        sqlite3_bind_int64(st, 1, file_id);
        sqlite3_bind_text(st, 2, node->id, -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 3, fields[i], -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 4, targets[i], -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 5, refs[i]->path, -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 6, refs[i]->key, -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 7, refs[i]->id, -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 8, refs[i]->by_name ? "name" : "id", -1, SQLITE_STATIC);
        if (step_done(cache, st, err, "storing a reference") != 0)
            return -1;
    }
    return 0;
}

/* A file's nodes in file order, each with its texts (from the spill when
 * they wait there). Storing them in id order instead was measured: the
 * same commit time (bones20k.dsf 1.56 s against 1.59 s), so not done. */
static int insert_nodes(struct cache *cache, long long file_id, const struct dson_file *doc,
                        struct err *err)
{
    int rc = 0;
    for (size_t i = 0; i < doc->node_count && rc == 0; i++) {
        struct dson_node_texts texts;
        rc = dson_node_texts(doc, &doc->nodes[i], &texts, err);
        if (rc == 0)
            rc = insert_node(cache, file_id, &doc->nodes[i], &texts, err);
        dson_node_texts_free(&texts);
    }
    return rc;
}

/* Grows *array (of `size`-byte items) to hold one more; 0 or -1. */
static int grow(void **array, size_t *capacity, size_t count, size_t size, struct err *err)
{
    if (count < *capacity)
        return 0;
    size_t wanted = *capacity == 0 ? 16 : *capacity * 2;
    void *bigger = realloc(*array, wanted * size);
    if (bigger == NULL)
        return err_nomem(err);
    memset((char *)bigger + *capacity * size, 0, (wanted - *capacity) * size);
    *array = bigger;
    *capacity = wanted;
    return 0;
}

static int set_origin(struct cache *cache, long long file_id, const struct cache_origin *origin,
                      struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_SET_ORIGIN, err);
    if (st == NULL)
        return -1;
    sqlite3_bind_int64(st, 1, file_id);
    sqlite3_bind_text(st, 2, origin->host_path, -1, SQLITE_STATIC);
    sqlite3_bind_int64(st, 3, origin->host_size);
    sqlite3_bind_int64(st, 4, origin->host_mtime_ns);
    return step_done(cache, st, err, "recording where a file came from");
}

int cache_set_origin(struct cache *cache, long long file_id, const struct cache_origin *origin,
                     struct err *err)
{
    return set_origin(cache, file_id, origin, err);
}

int cache_get_root_file(struct cache *cache, const char *key, struct cache_root_file *out,
                        struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_ROOT_FILE, err);
    if (st == NULL)
        return -1;
    sqlite3_bind_text(st, 1, key, -1, SQLITE_STATIC);
    int rc = sqlite3_step(st);
    if (rc == SQLITE_DONE) {
        sqlite3_reset(st);
        return 0;
    }
    if (rc != SQLITE_ROW) {
        sqlite3_reset(st);
        return sqlite_error(cache, rc, err, "reading a root file");
    }
    out->file_id = sqlite3_column_int64(st, 0);
    out->host_path = column_strdup(st, 1);
    out->host_size = sqlite3_column_int64(st, 2);
    out->host_mtime_ns = sqlite3_column_int64(st, 3);
    sqlite3_reset(st);
    return 1;
}

void cache_set_ingest(struct cache *cache, cache_ingest_fn ingest, void *context)
{
    cache->ingest = ingest;
    cache->ingest_context = context;
}

int cache_ingest_missing(struct cache *cache, const char *content_path, struct err *err)
{
    if (cache->ingest == NULL)
        return 0;
    int ingested = cache->ingest(cache->ingest_context, cache, content_path, err);
    if (ingested == 1)
        cache->ingests++;
    return ingested;
}

/* Runs statement `id`, whose only parameter is a file id, to its end. */
static int run_for_file(struct cache *cache, enum statement_id id, long long file_id,
                        const char *doing, struct err *err)
{
    sqlite3_stmt *st = statement(cache, id, err);
    if (st == NULL)
        return -1;
    sqlite3_bind_int64(st, 1, file_id);
    return step_done(cache, st, err, doing);
}

/* Drops the rows of a file's old version (its file row stays, to be
 * updated): done only when there is one, since a DELETE costs a search of
 * each table even when it finds nothing. */
static int drop_old_version(struct cache *cache, long long file_id, struct err *err)
{
    static const struct {
        enum statement_id id;
        const char *doing;
    } drops[] = {
        {ST_NODES_DELETE, "dropping the old version"},
        {ST_ANIMATIONS_DELETE, "dropping old animations"},
        {ST_INSTANCES_DELETE, "dropping old instances"},
        {ST_MODIFIERS_DELETE, "dropping old modifier instances"},
        {ST_MODIFIER_DEFS_DELETE, "dropping old modifiers"},
        {ST_FORMULAS_DELETE, "dropping old formulas"},
    };
    for (size_t i = 0; i < sizeof drops / sizeof drops[0]; i++)
        if (run_for_file(cache, drops[i].id, file_id, drops[i].doing, err) != 0)
            return -1;
    return 0;
}

static int store_animations(struct cache *cache, long long file_id, const struct dson_file *doc,
                            struct err *err)
{
    sqlite3_stmt *st;
    for (size_t i = 0; i < doc->animation_count; i++) {
        st = statement(cache, ST_ANIMATION_INSERT, err);
        if (st == NULL)
            return -1;
        sqlite3_bind_int64(st, 1, file_id);
        sqlite3_bind_int64(st, 2, (sqlite3_int64)i);
        sqlite3_bind_text(st, 3, doc->animations[i].url, -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 4, doc->animations[i].keys, -1, SQLITE_STATIC);
        if (step_done(cache, st, err, "storing an animation") != 0)
            return -1;
    }
    return 0;
}

static int store_instances(struct cache *cache, long long file_id, const struct dson_file *doc,
                           struct err *err)
{
    sqlite3_stmt *st;
    for (size_t i = 0; i < doc->instance_count; i++) {
        const struct dson_instance *instance = &doc->instances[i];
        st = file_row(cache, ST_INSTANCE_INSERT, file_id, instance->id, (long long)i, err);
        if (st == NULL)
            return -1;
        bind_text_or_null(st, 4, instance->name);
        bind_text_or_null(st, 5, instance->label);
        sqlite3_bind_text(st, 6, instance->url, -1, SQLITE_STATIC);
        bind_text_or_null(st, 7, instance->url_ref.path);
        bind_text_or_null(st, 8, instance->url_ref.key);
        bind_text_or_null(st, 9, instance->url_ref.id);
        bind_text_or_null(st, 10, instance->parent);
        bind_text_or_null(st, 11, instance->parent_id);
        sqlite3_bind_int(st, 12, instance->parent_in_place);
        bind_text_or_null(st, 13, instance->conform_target);
        bind_text_or_null(st, 14, instance->rotation_order);
        if (instance->inherits_scale >= 0)
            sqlite3_bind_int(st, 15, instance->inherits_scale);
        bind_text_or_null(st, 16, instance->preview);
        bind_text_or_null(st, 17, instance->channels);
        bind_text_or_null(st, 18, instance->type);
        if (step_done(cache, st, err, "storing an instance") != 0)
            return -1;
    }
    return 0;
}

static int store_modifiers(struct cache *cache, long long file_id, const struct dson_file *doc,
                           struct err *err)
{
    sqlite3_stmt *st;
    for (size_t i = 0; i < doc->modifier_count; i++) {
        const struct dson_modifier *m = &doc->modifiers[i];
        st = file_row(cache, ST_MODIFIER_INSERT, file_id, m->id, (long long)i, err);
        if (st == NULL)
            return -1;
        bind_text_or_null(st, 4, m->url);
        bind_text_or_null(st, 5, m->parent);
        if (m->has_value)
            sqlite3_bind_double(st, 6, m->value);
        sqlite3_bind_text(st, 7, m->raw, -1, SQLITE_STATIC);
        if (step_done(cache, st, err, "storing a modifier instance") != 0)
            return -1;
    }
    return 0;
}

static int store_modifier_defs(struct cache *cache, long long file_id, const struct dson_file *doc,
                               struct err *err)
{
    for (size_t i = 0; i < doc->modifier_def_count; i++) {
        const struct dson_modifier_def *m = &doc->modifier_defs[i];
        sqlite3_stmt *st = file_row(cache, ST_MODIFIER_DEF_INSERT, file_id, m->id, m->ordinal, err);
        if (st == NULL)
            return -1;
        sqlite3_bind_text(st, 4, m->name, -1, SQLITE_STATIC);
        bind_text_or_null(st, 5, m->label);
        bind_text_or_null(st, 6, m->parent);
        sqlite3_bind_text(st, 7, m->parent_ref.path, -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 8, m->parent_ref.key, -1, SQLITE_STATIC);
        bind_text_or_null(st, 9, m->parent_ref.id);
        sqlite3_bind_text(st, 10, m->parent_ref.by_name ? "name" : "id", -1, SQLITE_STATIC);
        bind_text_or_null(st, 11, m->channel_id);
        sqlite3_bind_text(st, 12, m->type, -1, SQLITE_STATIC);
        if (m->has_value)
            sqlite3_bind_double(st, 13, m->value);
        if (m->has_current_value)
            sqlite3_bind_double(st, 14, m->current_value);
        if (m->has_min)
            sqlite3_bind_double(st, 15, m->min);
        if (m->has_max)
            sqlite3_bind_double(st, 16, m->max);
        sqlite3_bind_int(st, 17, m->clamped);
        sqlite3_bind_int(st, 18, m->locked);
        bind_text_or_null(st, 19, m->target_channel);
        if (m->target_channel != NULL) {
            bind_text_or_null(st, 20, m->target.node);
            bind_text_or_null(st, 21, m->target.path);
            bind_text_or_null(st, 22, m->target.key);
            bind_text_or_null(st, 23, m->target.asset);
            sqlite3_bind_int(st, 24, m->target.slot);
            bind_text_or_null(st, 25, m->target.property);
        }
        bind_text_or_null(st, 26, m->region);
        bind_text_or_null(st, 27, m->group);
        sqlite3_bind_int64(st, 28, m->delta_count);
        sqlite3_bind_int64(st, 29, m->skin_count);
        sqlite3_bind_int64(st, 30, (sqlite3_int64)m->formula_count);
        if (step_done(cache, st, err, "storing a modifier") != 0)
            return -1;
    }
    return 0;
}

static int store_formulas(struct cache *cache, long long file_id, const struct dson_file *doc,
                          struct err *err)
{
    for (size_t i = 0; i < doc->formula_count; i++) {
        const struct dson_formula *f = &doc->formulas[i];
        unsigned char *program = NULL;
        size_t program_size = 0;
        if (formula_encode(&f->formula, &program, &program_size, err) != 0)
            return -1;
        sqlite3_stmt *st = statement(cache, ST_FORMULA_INSERT, err);
        if (st == NULL) {
            free(program);
            return -1;
        }
        sqlite3_bind_int64(st, 1, file_id);
        sqlite3_bind_int64(st, 2, (sqlite3_int64)i);
        sqlite3_bind_text(st, 3, f->owner_kind == DSON_OWNER_NODE ? "node" : "modifier", -1,
                          SQLITE_STATIC);
        sqlite3_bind_text(st, 4, f->owner_id, -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 5, f->output, -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 6, f->formula.output.key, -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 7, f->formula.output.asset, -1, SQLITE_STATIC);
        sqlite3_bind_int(st, 8, f->formula.output.slot);
        sqlite3_bind_text(st, 9, f->formula.stage == FORMULA_STAGE_MULT ? "mult" : "sum", -1,
                          SQLITE_STATIC);
        sqlite3_bind_text(st, 10, f->operations, -1, SQLITE_STATIC);
        sqlite3_bind_blob(st, 11, program, (int)program_size, SQLITE_STATIC);
        int rc = step_done(cache, st, err, "storing a formula");
        free(program);
        if (rc != 0)
            return -1;
    }
    return 0;
}

static int compare_key_pointers(const void *a, const void *b)
{
    return strcmp(*(const char *const *)a, *(const char *const *)b);
}

/* Adds `key` to the list unless it is NULL or the file's own key. */
/* The keys touched_keys collects: every key but the file's own. */
struct touched {
    const char **keys;
    size_t count;
    const char *own_key;
};

static bool touch(void *context, const char *key)
{
    struct touched *t = context;
    if (strcmp(key, t->own_key) != 0)
        t->keys[t->count++] = key;
    return false; /* all of them */
}

/*
 * The path keys of the other files whose rigs `doc` can join, sorted and
 * unique: the targets of node parents and sources (a wearable parented to
 * a figure, a character derived from one), of modifier parents (a morph of
 * a figure) and of formula outputs (formulas that drive another file's
 * assets). What a file only reads (formula inputs, alias targets, scene
 * instance definitions) changes nothing of another file's rig: a rig that
 * reads a missing file lists it among its own dependencies instead.
 * borrowed from `doc` into the new array *out (free it; NULL when *count
 * is 0). Made before the store commits, so that a listener is never told
 * less for want of memory.
 */
static int touched_keys(const struct dson_file *doc, const char *own_key, const char ***out,
                        size_t *count, struct err *err)
{
    /* At most one key per reference walked. */
    size_t capacity = doc->node_count * 2 + doc->modifier_def_count + doc->formula_count;
    *out = NULL;
    *count = 0;
    if (capacity == 0)
        return 0;
    const char **keys = malloc(capacity * sizeof *keys);
    if (keys == NULL)
        return err_nomem(err);
    struct touched t = {keys, 0, own_key};
    (void)dson_each_ref_key(doc,
                            DSON_REF_NODE_PARENT | DSON_REF_NODE_SOURCE | DSON_REF_MODIFIER_PARENT |
                                DSON_REF_FORMULA_OUTPUT,
                            touch, &t);
    size_t used = t.count;
    qsort(keys, used, sizeof *keys, compare_key_pointers);
    size_t unique = 0;
    for (size_t i = 0; i < used; i++)
        if (unique == 0 || strcmp(keys[unique - 1], keys[i]) != 0)
            keys[unique++] = keys[i];
    if (unique == 0) {
        free(keys);
        keys = NULL;
    }
    *out = keys;
    *count = unique;
    return 0;
}

void cache_set_write_listener(struct cache *cache, cache_write_listener_fn listener, void *context)
{
    cache->listener = listener;
    cache->listener_context = context;
}

int cache_has_instance(struct cache *cache, long long file_id, const char *instance_id,
                       struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_INSTANCE_EXISTS, err);
    if (st == NULL)
        return -1;
    sqlite3_bind_int64(st, 1, file_id);
    sqlite3_bind_text(st, 2, instance_id, -1, SQLITE_STATIC);
    int rc = sqlite3_step(st);
    sqlite3_reset(st);
    if (rc == SQLITE_ROW)
        return 1;
    return rc == SQLITE_DONE ? 0 : sqlite_error(cache, rc, err, "finding an instance");
}

/* Appends one change to the feed and prunes what is past the log's size:
 * inside the caller's transaction, so that the feed and the files agree. */
static int record_change(struct cache *cache, const char *kind, const char *path,
                         const char *sha256, long long generation, struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_CHANGE_INSERT, err);
    if (st == NULL)
        return -1;
    sqlite3_bind_text(st, 1, kind, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 2, path, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 3, sha256, -1, SQLITE_STATIC);
    sqlite3_bind_int64(st, 4, generation);
    if (step_done(cache, st, err, "recording a change") != 0)
        return -1;
    long long seq = sqlite3_last_insert_rowid(cache->db);
    if (seq <= (long long)cache->change_log_max)
        return 0;
    st = statement(cache, ST_CHANGES_PRUNE, err);
    if (st == NULL)
        return -1;
    sqlite3_bind_int64(st, 1, seq - (long long)cache->change_log_max);
    return step_done(cache, st, err, "pruning the change feed");
}

static void bind_file_fields(sqlite3_stmt *st, const struct cache_upload *upload, const char *key)
{
    const struct dson_file *doc = upload->doc;
    sqlite3_bind_text(st, 1, upload->path, -1, SQLITE_STATIC);
    if (key != NULL)
        sqlite3_bind_text(st, 2, key, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 3, upload->sha256, -1, SQLITE_STATIC);
    sqlite3_bind_int64(st, 4, (sqlite3_int64)upload->bytes);
    sqlite3_bind_int64(st, 5, (sqlite3_int64)upload->inflated_bytes);
    sqlite3_bind_text(st, 6, upload->encoding, -1, SQLITE_STATIC);
    bind_text_or_null(st, 7, doc->file_version);
    bind_text_or_null(st, 8, doc->asset_id);
    bind_text_or_null(st, 9, doc->asset_type);
    sqlite3_bind_int64(st, 10, (sqlite3_int64)doc->node_count);
    sqlite3_bind_int64(st, 12, (sqlite3_int64)doc->modifier_def_count);
    sqlite3_bind_int64(st, 13, (sqlite3_int64)doc->formula_count);
}

/*
 * Before a write commits: whether the disk can take what it adds to the
 * database. Its pages are in the WAL (or about to be); the checkpoint then
 * copies them into the database file, which grows by what the free pages
 * do not hold. A commit whose growth does not fit would leave pages in the
 * WAL that the database can never take in, and every later write, deletes
 * included, would have to grow the WAL: such a write is refused instead,
 * before it commits. Only with a reserve (a server's writer).
 */
static int check_room(struct cache *cache, struct err *err)
{
    if (cache->reserve == NULL)
        return 0;
    sqlite3_stmt *st = NULL;
    long long size = -1;
    if (sqlite3_prepare_v2(cache->db,
                           "SELECT c.page_count * s.page_size "
                           "FROM pragma_page_count AS c, pragma_page_size AS s",
                           -1, &st, NULL) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW)
        size = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
    if (size < 0)
        return 0; /* the commit itself will say what is wrong */
    return reserve_check_growth(cache->reserve, size, err);
}

/* Copies what a store in a batch has to tell the listener at the commit. */
static int keep_notice(struct cache *cache, const char *key, const char **touched, size_t count,
                       struct err *err)
{
    if (cache->notice_count == cache->notice_capacity) {
        size_t capacity = cache->notice_capacity == 0 ? 64 : cache->notice_capacity * 2;
        struct batch_notice *bigger = realloc(cache->notices, capacity * sizeof *bigger);
        if (bigger == NULL)
            return err_nomem(err);
        cache->notices = bigger;
        cache->notice_capacity = capacity;
    }
    struct batch_notice n = {strdup(key), count > 0 ? calloc(count, sizeof(char *)) : NULL, count};
    bool ok = n.key != NULL && (count == 0 || n.touched != NULL);
    for (size_t i = 0; ok && i < count; i++)
        ok = (n.touched[i] = strdup(touched[i])) != NULL;
    cache->notices[cache->notice_count++] = n;
    return ok ? 0 : err_nomem(err);
}

static void drop_notices(struct cache *cache, bool tell)
{
    for (size_t i = 0; i < cache->notice_count; i++) {
        struct batch_notice *n = &cache->notices[i];
        if (tell && cache->listener != NULL && n->key != NULL)
            cache->listener(cache->listener_context, n->key, (const char *const *)n->touched,
                            n->touched_count);
        for (size_t t = 0; t < n->touched_count; t++)
            free(n->touched[t]);
        free(n->touched);
        free(n->key);
    }
    cache->notice_count = 0;
}

void cache_set_write_check(struct cache *cache, cache_write_check_fn check, void *context)
{
    cache->write_check = check;
    cache->write_check_context = context;
}

/* The connection's write check, inside the write's transaction. */
static int run_write_check(struct cache *cache, struct err *err)
{
    if (cache->write_check == NULL)
        return 0;
    return cache->write_check(cache->write_check_context, cache, err) == 0 ? 0 : -1;
}

int cache_batch_begin(struct cache *cache, struct err *err)
{
    if (cache->batch)
        return err_set(err, ERR_INTERNAL, "cache-error", "a batch is already open");
    if (exec_sql(cache, "BEGIN IMMEDIATE", err, "starting a batch of ingests") != 0)
        return -1;
    cache->batch = true;
    return 0;
}

int cache_batch_end(struct cache *cache, struct err *err)
{
    if (!cache->batch)
        return 0;
    cache->batch = false;
    /* The batch's commit is its stores' commit: the same last checks as
     * cache_store's own (a stop, the room the growth needs), and the same
     * recovery when the disk is full. */
    if (stop_check(err) != 0 || check_room(cache, err) != 0 ||
        exec_sql(cache, "COMMIT", err, "committing a batch of ingests") != 0) {
        sqlite3_exec(cache->db, "ROLLBACK", NULL, NULL, NULL);
        drop_notices(cache, false);
        if (err != NULL && err->kind == ERR_NO_SPACE)
            make_room(cache);
        return -1;
    }
    drop_notices(cache, true);
    return 0;
}

int cache_store(struct cache *cache, const struct cache_upload *upload,
                enum cache_store_status *status, long long *file_id, struct err *err)
{
    struct cache_file existing = {0};
    char *key = uri_path_key(upload->path);
    const char **touched = NULL;
    size_t touched_count = 0;
    int rc = -1, found;
    bool in_transaction = false;
    if (key == NULL) {
        err_nomem(err);
        goto out;
    }
    if (cache->listener != NULL &&
        touched_keys(upload->doc, key, &touched, &touched_count, err) != 0)
        goto out;
    if (stop_check(err) != 0 ||
        exec_sql(cache, cache->batch ? "SAVEPOINT ingest" : "BEGIN IMMEDIATE", err,
                 "starting an ingest") != 0)
        goto out;
    in_transaction = true;
    cache->writing = true;
    if (run_write_check(cache, err) != 0)
        goto out;
    found = find_file(cache, key, &existing, err);
    if (found < 0)
        goto out;
    if (found == 1 && strcmp(existing.sha256, upload->sha256) == 0 && !existing.stale) {
        *status = CACHE_UNCHANGED;
        *file_id = existing.file_id;
    } else if (found == 1) {
        if (drop_old_version(cache, existing.file_id, err) != 0)
            goto out;
        sqlite3_stmt *st = statement(cache, ST_FILE_UPDATE, err);
        if (st == NULL)
            goto out;
        bind_file_fields(st, upload, NULL);
        sqlite3_bind_int64(st, 11, existing.file_id);
        if (step_done(cache, st, err, "updating a file") != 0)
            goto out;
        *status = CACHE_REPLACED;
        *file_id = existing.file_id;
    } else {
        sqlite3_stmt *st = statement(cache, ST_FILE_INSERT, err);
        if (st == NULL)
            goto out;
        bind_file_fields(st, upload, key);
        if (step_done(cache, st, err, "storing a file") != 0)
            goto out;
        *status = CACHE_CREATED;
        *file_id = sqlite3_last_insert_rowid(cache->db);
    }
    if (*status != CACHE_UNCHANGED) {
        long long generation = *status == CACHE_CREATED ? 1 : existing.generation + 1;
        if (record_change(cache, *status == CACHE_CREATED ? "ingest" : "replace", upload->path,
                          upload->sha256, generation, err) != 0)
            goto out;
        if (insert_nodes(cache, *file_id, upload->doc, err) != 0)
            goto out;
        if (store_animations(cache, *file_id, upload->doc, err) != 0 ||
            store_instances(cache, *file_id, upload->doc, err) != 0 ||
            store_modifiers(cache, *file_id, upload->doc, err) != 0 ||
            store_modifier_defs(cache, *file_id, upload->doc, err) != 0 ||
            store_formulas(cache, *file_id, upload->doc, err) != 0)
            goto out;
    }
    /* A new version over HTTP is an upload, whatever the old one was; the
     * same bytes again keep their origin. */
    if (upload->origin != NULL) {
        if (set_origin(cache, *file_id, upload->origin, err) != 0)
            goto out;
    } else if (*status != CACHE_UNCHANGED) {
        sqlite3_stmt *st = statement(cache, ST_SET_UPLOADED, err);
        if (st == NULL)
            goto out;
        sqlite3_bind_int64(st, 1, *file_id);
        if (step_done(cache, st, err, "recording an upload") != 0)
            goto out;
    }
    if (upload->before_commit != NULL &&
        upload->before_commit(upload->before_commit_context, cache, *file_id, *status, err) != 0)
        goto out;
    /* The last moment a stop can still undo the ingest: after the commit
     * it is stored, and answered so. In a batch each store is checked here
     * (so that one file too many is refused alone) and the batch's commit
     * again in cache_batch_end. */
    if (stop_check(err) != 0 || check_room(cache, err) != 0)
        goto out;
    if (cache->batch) {
        if (cache->listener != NULL && *status != CACHE_UNCHANGED &&
            keep_notice(cache, key, touched, touched_count, err) != 0)
            goto out;
        if (exec_sql(cache, "RELEASE ingest", err, "committing an ingest") != 0)
            goto out;
    } else if (exec_sql(cache, "COMMIT", err, "committing an ingest") != 0) {
        goto out;
    }
    in_transaction = false;
    cache->writing = false;
    cache->write_check = NULL;
    if (!cache->batch && cache->listener != NULL && *status != CACHE_UNCHANGED)
        cache->listener(cache->listener_context, key, touched, touched_count);
    rc = 0;
out:
    if (in_transaction)
        sqlite3_exec(cache->db, cache->batch ? "ROLLBACK TO ingest; RELEASE ingest" : "ROLLBACK",
                     NULL, NULL, NULL);
    cache->writing = false;
    if (rc != 0 && err != NULL && err->kind == ERR_NO_SPACE)
        make_room(cache);
    cache_file_free(&existing);
    free(touched);
    free(key);
    return rc;
}

/* One delete transaction; see cache_delete_file. */
static int delete_once(struct cache *cache, const char *key, struct cache_file *out,
                       struct err *err)
{
    struct cache_file existing = {0};
    int rc = -1, found;
    bool in_transaction = false;
    if (stop_check(err) != 0 || exec_sql(cache, "BEGIN IMMEDIATE", err, "starting a delete") != 0)
        goto out;
    in_transaction = true;
    cache->writing = true;
    if (run_write_check(cache, err) != 0)
        goto out;
    found = find_file(cache, key, &existing, err);
    if (found < 0)
        goto out;
    if (found == 0) {
        err_set(err, ERR_NOT_FOUND, "file-not-found", "no file %s in the cache", key);
        goto out;
    }
    if (run_for_file(cache, ST_FILE_DELETE, existing.file_id, "deleting a file", err) != 0 ||
        record_change(cache, "delete", existing.path, existing.sha256, existing.generation, err) !=
            0)
        goto out;
    if (stop_check(err) != 0 || exec_sql(cache, "COMMIT", err, "committing a delete") != 0)
        goto out;
    in_transaction = false;
    cache->writing = false;
    cache->write_check = NULL;
    if (cache->listener != NULL)
        cache->listener(cache->listener_context, key, NULL, 0);
    if (out != NULL) {
        *out = existing;
        memset(&existing, 0, sizeof existing);
    }
    rc = 0;
out:
    if (in_transaction)
        sqlite3_exec(cache->db, "ROLLBACK", NULL, NULL, NULL);
    cache->writing = false;
    cache_file_free(&existing);
    return rc;
}

/*
 * On a full disk a delete needs the reserve: its pages go to the WAL
 * first. The reserve is given back when the storage is known to be full,
 * or when the delete fails for want of space (then it is tried once more).
 * Once it has run in the room the reserve made, the WAL is checkpointed
 * into the database (the delete's pages free for the next write), and the
 * reserve is taken back if the disk has it.
 */
int cache_delete_file(struct cache *cache, const char *key, struct cache_file *out, struct err *err)
{
    bool released = reserve_is_full(cache->reserve) && reserve_release(cache->reserve);
    int rc = delete_once(cache, key, out, err);
    if (rc != 0 && err != NULL && err->kind == ERR_NO_SPACE && !released &&
        reserve_release(cache->reserve)) {
        released = true;
        err_clear(err);
        rc = delete_once(cache, key, out, err);
    }
    if (released) {
        /* As make_room, the reserve already given back. */
        sqlite3_wal_checkpoint_v2(cache->db, NULL, SQLITE_CHECKPOINT_RESTART, NULL, NULL);
        retake_reserve(cache);
    }
    return rc;
}

void cache_set_reserve(struct cache *cache, struct reserve *reserve)
{
    cache->reserve = reserve;
}

int cache_free_bytes(struct cache *cache, long long *bytes, struct err *err)
{
    sqlite3_stmt *st = NULL;
    int rc = sqlite3_prepare_v2(cache->db,
                                "SELECT f.freelist_count * s.page_size "
                                "FROM pragma_freelist_count AS f, pragma_page_size AS s",
                                -1, &st, NULL);
    if (rc == SQLITE_OK && (rc = sqlite3_step(st)) == SQLITE_ROW) {
        *bytes = sqlite3_column_int64(st, 0);
        sqlite3_finalize(st);
        return 0;
    }
    sqlite3_finalize(st);
    return sqlite_error(cache, rc, err, "counting free pages");
}

int cache_count_unresolved(struct cache *cache, long long *count, struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_UNRESOLVED_COUNT, err);
    if (st == NULL)
        return -1;
    int rc = sqlite3_step(st);
    if (rc != SQLITE_ROW) {
        sqlite3_reset(st);
        return sqlite_error(cache, rc, err, "counting unresolved references");
    }
    *count = sqlite3_column_int64(st, 0);
    sqlite3_reset(st);
    return 0;
}

int cache_totals(struct cache *cache, long long *files, long long *nodes, struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_TOTALS, err);
    if (st == NULL)
        return -1;
    int rc = sqlite3_step(st);
    if (rc != SQLITE_ROW) {
        sqlite3_reset(st);
        return sqlite_error(cache, rc, err, "counting");
    }
    *files = sqlite3_column_int64(st, 0);
    *nodes = sqlite3_column_int64(st, 1);
    sqlite3_reset(st);
    return 0;
}

/* Reads the node columns of ST_NODE_GET / ST_NODE_LIST. */
static int read_node_row(sqlite3_stmt *st, struct dson_node *node, struct err *err)
{
    memset(node, 0, sizeof *node);
    node->id = column_strdup(st, 0);
    node->ordinal = (long)sqlite3_column_int64(st, 1);
    node->name = column_strdup(st, 2);
    node->type = column_strdup(st, 3);
    node->label = column_strdup(st, 4);
    node->source = column_strdup(st, 5);
    node->parent = column_strdup(st, 6);
    if (xform_order_parse((const char *)sqlite3_column_text(st, 7), &node->order) != 0)
        node->order = XFORM_XYZ;
    node->inherits_scale =
        sqlite3_column_type(st, 8) == SQLITE_NULL ? -1 : (sqlite3_column_int(st, 8) != 0);
    node->extra = column_strdup(st, 9);
    if (node->id == NULL || node->name == NULL || node->type == NULL) {
        dson_node_free(node);
        return err_nomem(err);
    }
    return 0;
}

static int get_channels(struct cache *cache, long long file_id, struct dson_node *node,
                        struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_CHANNELS_OF_NODE, err);
    int rc;
    if (st == NULL)
        return -1;
    sqlite3_bind_int64(st, 1, file_id);
    sqlite3_bind_text(st, 2, node->id, -1, SQLITE_STATIC);
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
        enum dson_property property;
        const char *axis = (const char *)sqlite3_column_text(st, 1);
        if (dson_property_parse((const char *)sqlite3_column_text(st, 0), &property) != 0)
            continue;
        int axis_index = axis[0] == 'y' ? 1 : axis[0] == 'z' ? 2 : 0;
        struct dson_channel *channel = &node->channels[dson_slot(property, axis_index)];
        channel->present = true;
        /* raw is freed below before it is replaced, and by the caller: the
         * analyzer loses track of it in the indexed element. */
        // NOLINTNEXTLINE(clang-analyzer-unix.Malloc)
        channel->has_value = sqlite3_column_type(st, 2) != SQLITE_NULL;
        channel->value = sqlite3_column_double(st, 2);
        channel->has_current_value = sqlite3_column_type(st, 3) != SQLITE_NULL;
        channel->current_value = sqlite3_column_double(st, 3);
        channel->has_min = sqlite3_column_type(st, 4) != SQLITE_NULL;
        channel->min = sqlite3_column_double(st, 4);
        channel->has_max = sqlite3_column_type(st, 5) != SQLITE_NULL;
        channel->max = sqlite3_column_double(st, 5);
        channel->clamped = sqlite3_column_int(st, 6) != 0;
        channel->locked = sqlite3_column_int(st, 7) != 0;
        /* One row per (property, axis) by the schema's key; a second would
         * replace the first, not leak it. */
        free(channel->raw);
        channel->raw = column_strdup(st, 8);
    }
    sqlite3_reset(st);
    return rc == SQLITE_DONE ? 0 : sqlite_error(cache, rc, err, "reading channels");
}

/* Fills each channel's raw from a channel_texts column (see channel_texts);
 * the values came from the pack. -1 when out of memory. */
static int read_channel_texts(const char *text, struct dson_node *node, struct err *err)
{
    while (text != NULL && *text != '\0') {
        const char *end = strchr(text, '\n');
        if (end == NULL)
            end = text + strlen(text);
        int slot = 0;
        const char *at = text;
        while (at < end && *at >= '0' && *at <= '9')
            slot = slot * 10 + (*at++ - '0');
        if (at < end && *at == ':' && slot < DSON_SLOT_COUNT) {
            struct dson_channel *channel = &node->channels[slot];
            free(channel->raw);
            channel->raw = strndup(at + 1, (size_t)(end - at - 1));
            if (channel->raw == NULL)
                return err_nomem(err);
        }
        text = *end != '\0' ? end + 1 : end;
    }
    return 0;
}

static int get_refs(struct cache *cache, long long file_id, struct dson_node *node, struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_REFS_OF_NODE, err);
    int rc;
    if (st == NULL)
        return -1;
    sqlite3_bind_int64(st, 1, file_id);
    sqlite3_bind_text(st, 2, node->id, -1, SQLITE_STATIC);
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
        const char *field = (const char *)sqlite3_column_text(st, 0);
        struct dson_ref *ref = strcmp(field, "parent") == 0 ? &node->parent_ref : &node->source_ref;
        dson_ref_free(ref);
        ref->path = column_strdup(st, 1);
        ref->key = column_strdup(st, 2);
        ref->id = column_strdup(st, 3);
        const unsigned char *scheme = sqlite3_column_text(st, 4);
        ref->by_name = scheme != NULL && strcmp((const char *)scheme, "name") == 0;
        if (ref->path == NULL || ref->key == NULL || ref->id == NULL) {
            sqlite3_reset(st);
            return err_nomem(err);
        }
    }
    sqlite3_reset(st);
    return rc == SQLITE_DONE ? 0 : sqlite_error(cache, rc, err, "reading references");
}

static int get_node(struct cache *cache, long long file_id, const char *node_id,
                    struct dson_node *out, bool verbatim, struct err *err);

int cache_get_node(struct cache *cache, long long file_id, const char *node_id,
                   struct dson_node *out, struct err *err)
{
    return get_node(cache, file_id, node_id, out, true, err);
}

int cache_get_node_values(struct cache *cache, long long file_id, const char *node_id,
                          struct dson_node *out, struct err *err)
{
    return get_node(cache, file_id, node_id, out, false, err);
}

/* `verbatim`: also each channel's JSON as written (the channels table);
 * without it the pack in the node row is enough when there is one. */
static int get_node(struct cache *cache, long long file_id, const char *node_id,
                    struct dson_node *out, bool verbatim, struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_NODE_GET, err);
    if (st == NULL)
        return -1;
    sqlite3_bind_int64(st, 1, file_id);
    sqlite3_bind_text(st, 2, node_id, -1, SQLITE_STATIC);
    int rc = sqlite3_step(st);
    if (rc == SQLITE_DONE) {
        sqlite3_reset(st);
        return err_set(err, ERR_NOT_FOUND, "node-not-found", "no node \"%s\" in that file",
                       node_id);
    }
    if (rc != SQLITE_ROW) {
        sqlite3_reset(st);
        return sqlite_error(cache, rc, err, "reading a node");
    }
    rc = read_node_row(st, out, err);
    bool packed = rc == 0 && unpack_channels(sqlite3_column_blob(st, 10),
                                             sqlite3_column_bytes(st, 10), out) == 0;
    /* The texts as written: in the row since schema 9, else in the
     * channels table (which also has the values of rows from before 4). */
    if (rc == 0 && packed && verbatim) {
        if (sqlite3_column_type(st, 11) == SQLITE_NULL)
            packed = false;
        else
            rc = read_channel_texts((const char *)sqlite3_column_text(st, 11), out, err);
    }
    sqlite3_reset(st);
    if (rc != 0) {
        dson_node_free(out);
        return -1;
    }
    if ((!packed && get_channels(cache, file_id, out, err) != 0) ||
        get_refs(cache, file_id, out, err) != 0) {
        dson_node_free(out);
        return -1;
    }
    return 0;
}

int cache_resolve_name(struct cache *cache, long long file_id, const char *name, char **id,
                       struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_NODE_BY_NAME, err);
    if (st == NULL)
        return -1;
    sqlite3_bind_int64(st, 1, file_id);
    sqlite3_bind_text(st, 2, name, -1, SQLITE_STATIC);
    int rc = sqlite3_step(st);
    if (rc == SQLITE_ROW) {
        *id = column_strdup(st, 0);
        sqlite3_reset(st);
        return *id != NULL ? 0 : err_nomem(err);
    }
    sqlite3_reset(st);
    if (rc == SQLITE_DONE)
        return err_set(err, ERR_NOT_FOUND, "node-not-found", "no node named \"%s\" in that file",
                       name);
    return sqlite_error(cache, rc, err, "finding a node by name");
}

int cache_resolve_ref(struct cache *cache, const struct dson_ref *ref, long long *file_id,
                      char **path, char **node_id, struct err *err)
{
    if (!ref->by_name) {
        int found = cache_resolve(cache, ref->key, ref->id, file_id, path, err);
        if (found == 1 && (*node_id = strdup(ref->id)) == NULL) {
            free(*path);
            *path = NULL;
            return err_nomem(err);
        }
        return found;
    }
    sqlite3_stmt *st = statement(cache, ST_RESOLVE_NAME, err);
    if (st == NULL)
        return -1;
    sqlite3_bind_text(st, 1, ref->key, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 2, ref->id, -1, SQLITE_STATIC);
    int rc = sqlite3_step(st);
    if (rc == SQLITE_ROW) {
        *file_id = sqlite3_column_int64(st, 0);
        *path = column_strdup(st, 1);
        *node_id = column_strdup(st, 2);
        sqlite3_reset(st);
        if (*path == NULL || *node_id == NULL) {
            free(*path);
            free(*node_id);
            *path = *node_id = NULL;
            return err_nomem(err);
        }
        return 1;
    }
    sqlite3_reset(st);
    return rc == SQLITE_DONE ? 0 : sqlite_error(cache, rc, err, "resolving a reference by name");
}

int cache_resolve(struct cache *cache, const char *key, const char *id, long long *file_id,
                  char **path, struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_RESOLVE, err);
    if (st == NULL)
        return -1;
    sqlite3_bind_text(st, 1, key, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 2, id, -1, SQLITE_STATIC);
    int rc = sqlite3_step(st);
    if (rc == SQLITE_ROW) {
        *file_id = sqlite3_column_int64(st, 0);
        *path = column_strdup(st, 1);
        sqlite3_reset(st);
        return *path != NULL ? 1 : err_nomem(err);
    }
    sqlite3_reset(st);
    return rc == SQLITE_DONE ? 0 : sqlite_error(cache, rc, err, "resolving a reference");
}

/*
 * Lists: every statement that answers many rows is read by collect_rows into
 * an array of items. A reader fills one zeroed item from the current row and
 * returns 0, or -1 with err set (the item is then freed, whatever it holds).
 */
typedef int (*row_reader)(sqlite3_stmt *st, void *item, struct err *err);
typedef void (*item_freer)(void *item);

static void free_items(void *items, size_t count, size_t size, item_freer free_item)
{
    if (items == NULL)
        return;
    for (size_t i = 0; i < count; i++)
        free_item((char *)items + i * size);
    free(items);
}

/* Steps the bound statement `st` to its end; *out (new) and *count. */
static int collect_rows(struct cache *cache, sqlite3_stmt *st, size_t size, row_reader read,
                        item_freer free_item, void **out, size_t *count, const char *doing,
                        struct err *err)
{
    char *items = NULL;
    size_t used = 0, capacity = 0;
    int rc;
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
        if (grow((void **)&items, &capacity, used, size, err) != 0)
            break;
        if (read(st, items + used * size, err) != 0) {
            free_item(items + used * size);
            break;
        }
        used++;
    }
    sqlite3_reset(st);
    if (rc == SQLITE_DONE) {
        *out = items;
        *count = used;
        return 0;
    }
    if (rc != SQLITE_ROW) /* SQLite's own failure; the others set err already */
        sqlite_error(cache, rc, err, doing);
    free_items(items, used, size, free_item);
    return -1;
}

static int read_string_item(sqlite3_stmt *st, void *item, struct err *err)
{
    char **text = item;
    *text = column_strdup(st, 0);
    return *text != NULL ? 0 : err_nomem(err);
}

static void free_string_item(void *item)
{
    free(*(char **)item);
}

static int read_file_item(sqlite3_stmt *st, void *item, struct err *err)
{
    return read_file_row(st, item, err);
}

static void free_file_item(void *item)
{
    cache_file_free(item);
}

static int read_node_item(sqlite3_stmt *st, void *item, struct err *err)
{
    return read_node_row(st, item, err);
}

static void free_node_item(void *item)
{
    dson_node_free(item);
}

static int read_key_item(sqlite3_stmt *st, void *item, struct err *err)
{
    struct cache_node_key *key = item;
    key->file_id = sqlite3_column_int64(st, 0);
    key->path = column_strdup(st, 1);
    key->node_id = column_strdup(st, 2);
    return key->path != NULL && key->node_id != NULL ? 0 : err_nomem(err);
}

static void free_key_item(void *item)
{
    struct cache_node_key *key = item;
    free(key->path);
    free(key->node_id);
}

static int read_ref_item(sqlite3_stmt *st, void *item, struct err *err)
{
    struct cache_ref *ref = item;
    ref->from_path = column_strdup(st, 0);
    ref->from_id = column_strdup(st, 1);
    ref->field = column_strdup(st, 2);
    ref->target = column_strdup(st, 3);
    ref->target_path = column_strdup(st, 4);
    ref->target_id = column_strdup(st, 5);
    return ref->from_path && ref->from_id && ref->field && ref->target && ref->target_path &&
                   ref->target_id
               ? 0
               : err_nomem(err);
}

static void free_ref_item(void *item)
{
    struct cache_ref *ref = item;
    free(ref->from_path);
    free(ref->from_id);
    free(ref->field);
    free(ref->target);
    free(ref->target_path);
    free(ref->target_id);
}

static int read_instance_item(sqlite3_stmt *st, void *item, struct err *err)
{
    struct dson_instance *instance = item;
    instance->id = column_strdup(st, 0);
    instance->name = column_strdup(st, 1);
    instance->label = column_strdup(st, 2);
    instance->url = column_strdup(st, 3);
    instance->url_ref.path = column_strdup(st, 4);
    instance->url_ref.key = column_strdup(st, 5);
    instance->url_ref.id = column_strdup(st, 6);
    instance->parent = column_strdup(st, 7);
    instance->parent_id = column_strdup(st, 8);
    instance->parent_in_place = sqlite3_column_int(st, 9) != 0;
    instance->conform_target = column_strdup(st, 10);
    instance->rotation_order = column_strdup(st, 11);
    instance->inherits_scale =
        sqlite3_column_type(st, 12) == SQLITE_NULL ? -1 : sqlite3_column_int(st, 12) != 0;
    instance->preview = column_strdup(st, 13);
    instance->channels = column_strdup(st, 14);
    instance->type = column_strdup(st, 15);
    return instance->id != NULL && instance->url != NULL ? 0 : err_nomem(err);
}

static void free_instance_item(void *item)
{
    dson_instance_free(item);
}

static int read_animation_item(sqlite3_stmt *st, void *item, struct err *err)
{
    struct dson_animation *animation = item;
    animation->url = column_strdup(st, 0);
    animation->keys = column_strdup(st, 1);
    return animation->url != NULL && animation->keys != NULL ? 0 : err_nomem(err);
}

static void free_animation_item(void *item)
{
    dson_animation_free(item);
}

void cache_file_array_free(struct cache_file *files, size_t count)
{
    free_items(files, count, sizeof *files, free_file_item);
}

void cache_node_array_free(struct dson_node *nodes, size_t count)
{
    free_items(nodes, count, sizeof *nodes, free_node_item);
}

void cache_node_key_array_free(struct cache_node_key *keys, size_t count)
{
    free_items(keys, count, sizeof *keys, free_key_item);
}

void cache_ref_array_free(struct cache_ref *refs, size_t count)
{
    free_items(refs, count, sizeof *refs, free_ref_item);
}

void cache_instance_array_free(struct dson_instance *instances, size_t count)
{
    free_items(instances, count, sizeof *instances, free_instance_item);
}

void cache_animation_array_free(struct dson_animation *animations, size_t count)
{
    free_items(animations, count, sizeof *animations, free_animation_item);
}

int cache_list_root_keys(struct cache *cache, char ***keys, size_t *count, struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_ROOT_KEYS, err);
    if (st == NULL)
        return -1;
    return collect_rows(cache, st, sizeof **keys, read_string_item, free_string_item, (void **)keys,
                        count, "listing root files", err);
}

int cache_get_instances(struct cache *cache, long long file_id, struct dson_instance **out,
                        size_t *count, struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_INSTANCES_OF_FILE, err);
    if (st == NULL)
        return -1;
    sqlite3_bind_int64(st, 1, file_id);
    return collect_rows(cache, st, sizeof **out, read_instance_item, free_instance_item,
                        (void **)out, count, "reading instances", err);
}

int cache_get_animations(struct cache *cache, long long file_id, struct dson_animation **out,
                         size_t *count, struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_ANIMATIONS_OF_FILE, err);
    if (st == NULL)
        return -1;
    sqlite3_bind_int64(st, 1, file_id);
    return collect_rows(cache, st, sizeof **out, read_animation_item, free_animation_item,
                        (void **)out, count, "reading animations", err);
}

int cache_list_files(struct cache *cache, const char *after_key, size_t limit,
                     struct cache_file **out, size_t *count, struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_FILE_LIST, err);
    if (st == NULL)
        return -1;
    sqlite3_bind_text(st, 1, after_key != NULL ? after_key : "", -1, SQLITE_STATIC);
    sqlite3_bind_int64(st, 2, (sqlite3_int64)limit);
    return collect_rows(cache, st, sizeof **out, read_file_item, free_file_item, (void **)out,
                        count, "listing files", err);
}

int cache_list_nodes(struct cache *cache, long long file_id, long after_ordinal, size_t limit,
                     struct dson_node **out, size_t *count, struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_NODE_LIST, err);
    if (st == NULL)
        return -1;
    sqlite3_bind_int64(st, 1, file_id);
    sqlite3_bind_int64(st, 2, after_ordinal);
    sqlite3_bind_int64(st, 3, (sqlite3_int64)limit);
    return collect_rows(cache, st, sizeof **out, read_node_item, free_node_item, (void **)out,
                        count, "listing nodes", err);
}

static int referrers(struct cache *cache, const char *target_key, const char *target_id,
                     const char *target_name, const char *field, struct cache_node_key **out,
                     size_t *count, struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_CHILDREN, err);
    if (st == NULL)
        return -1;
    sqlite3_bind_text(st, 1, target_key, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 2, target_id, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 3, target_name != NULL ? target_name : target_id, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 4, field, -1, SQLITE_STATIC);
    return collect_rows(cache, st, sizeof **out, read_key_item, free_key_item, (void **)out, count,
                        "finding referring nodes", err);
}

int cache_unresolved(struct cache *cache, long long file_id, size_t offset, size_t limit,
                     struct cache_ref **out, size_t *count, struct err *err)
{
    sqlite3_stmt *st = statement(cache, file_id >= 0 ? ST_UNRESOLVED_FILE : ST_UNRESOLVED_ALL, err);
    if (st == NULL)
        return -1;
    if (file_id >= 0)
        sqlite3_bind_int64(st, 1, file_id);
    sqlite3_bind_int64(st, 2, (sqlite3_int64)offset);
    sqlite3_bind_int64(st, 3, (sqlite3_int64)limit);
    return collect_rows(cache, st, sizeof **out, read_ref_item, free_ref_item, (void **)out, count,
                        "listing unresolved references", err);
}

int cache_children(struct cache *cache, const char *target_key, const char *target_id,
                   const char *target_name, struct cache_node_key **out, size_t *count,
                   struct err *err)
{
    return referrers(cache, target_key, target_id, target_name, "parent", out, count, err);
}

int cache_derived(struct cache *cache, const char *target_key, const char *target_id,
                  const char *target_name, struct cache_node_key **out, size_t *count,
                  struct err *err)
{
    return referrers(cache, target_key, target_id, target_name, "source", out, count, err);
}

/* Room for the texts of one reference, reused from row to row. */
struct ref_copy {
    char *text;
    size_t size;
};

/* The reference of the current ST_FILE_REFS row into `node`, its texts in
 * `copies` (the row moves on before the node is handed over): "parent"
 * into parent_ref, the other field into source_ref (as get_refs). */
static int take_ref(sqlite3_stmt *refs, struct dson_node *node, struct ref_copy copies[2])
{
    const char *field = (const char *)sqlite3_column_text(refs, 1);
    bool parent = field != NULL && strcmp(field, "parent") == 0;
    struct dson_ref *ref = parent ? &node->parent_ref : &node->source_ref;
    struct ref_copy *copy = &copies[parent ? 0 : 1];
    const char *texts[3];
    size_t lens[3], need = 0;
    for (int i = 0; i < 3; i++) {
        texts[i] = (const char *)sqlite3_column_text(refs, 2 + i);
        if (texts[i] == NULL)
            return -1;
        lens[i] = strlen(texts[i]) + 1;
        need += lens[i];
    }
    if (need > copy->size) {
        char *bigger = realloc(copy->text, need);
        if (bigger == NULL)
            return -1;
        copy->text = bigger;
        copy->size = need;
    }
    assert(copy->text != NULL); /* need > 0, so the copy was made above */
    char *at = copy->text;
    char **fields[3] = {&ref->path, &ref->key, &ref->id};
    for (int i = 0; i < 3; i++) {
        *fields[i] = memcpy(at, texts[i], lens[i]);
        at += lens[i];
    }
    const unsigned char *scheme = sqlite3_column_text(refs, 5);
    ref->by_name = scheme != NULL && strcmp((const char *)scheme, "name") == 0;
    return 0;
}

int cache_each_node_values(struct cache *cache, long long file_id, cache_node_fn each,
                           void *context, struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_FILE_NODE_VALUES, err);
    sqlite3_stmt *refs = st != NULL ? statement(cache, ST_FILE_REFS, err) : NULL;
    struct ref_copy copies[2] = {{NULL, 0}, {NULL, 0}};
    int rc, ref_rc;
    if (refs == NULL)
        return -1;
    sqlite3_bind_int64(st, 1, file_id);
    sqlite3_bind_int64(refs, 1, file_id);
    ref_rc = sqlite3_step(refs);
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
        struct dson_node node;
        memset(&node, 0, sizeof node);
        node.id = (char *)sqlite3_column_text(st, 0);
        node.ordinal = (long)sqlite3_column_int64(st, 1);
        node.name = (char *)sqlite3_column_text(st, 2);
        node.type = (char *)sqlite3_column_text(st, 3);
        if (xform_order_parse((const char *)sqlite3_column_text(st, 4), &node.order) != 0)
            node.order = XFORM_XYZ;
        node.inherits_scale =
            sqlite3_column_type(st, 5) == SQLITE_NULL ? -1 : (sqlite3_column_int(st, 5) != 0);
        if (node.id == NULL || node.name == NULL || node.type == NULL) {
            rc = SQLITE_NOMEM;
            break;
        }
        /* Both statements go in node id order (byte order, as strcmp):
         * the references of this node are the next rows of `refs`. */
        int order = -1;
        while (ref_rc == SQLITE_ROW) {
            const char *ref_node = (const char *)sqlite3_column_text(refs, 0);
            order = ref_node != NULL ? strcmp(ref_node, node.id) : -1;
            if (order > 0)
                break;
            if (order == 0 && take_ref(refs, &node, copies) != 0) {
                ref_rc = SQLITE_NOMEM;
                break;
            }
            ref_rc = sqlite3_step(refs);
        }
        if (ref_rc != SQLITE_ROW && ref_rc != SQLITE_DONE) {
            rc = ref_rc;
            break;
        }
        /* Rows written before the pack read their channels one by one. */
        bool packed =
            unpack_channels(sqlite3_column_blob(st, 6), sqlite3_column_bytes(st, 6), &node) == 0;
        int failed = !packed && get_channels(cache, file_id, &node, err) != 0;
        if (!packed)
            /* NOLINTNEXTLINE(clang-analyzer-unix.Malloc): each raw is freed here */
            for (int slot = 0; slot < DSON_SLOT_COUNT; slot++) {
                free(node.channels[slot].raw);
                node.channels[slot].raw = NULL;
            }
        if (failed || each(context, &node, err) != 0) {
            rc = -1;
            break;
        }
    }
    sqlite3_reset(st);
    sqlite3_reset(refs);
    free(copies[0].text);
    free(copies[1].text);
    if (rc == -1)
        return -1;
    if (rc == SQLITE_NOMEM)
        return err_nomem(err);
    return rc == SQLITE_DONE ? 0 : sqlite_error(cache, rc, err, "reading a file's nodes");
}

int cache_each_referrer(struct cache *cache, const char *target_key, const char *field,
                        cache_referrer_fn each, void *context, struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_REFERRERS_OF_FILE, err);
    int rc;
    if (st == NULL)
        return -1;
    sqlite3_bind_text(st, 1, target_key, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 2, field, -1, SQLITE_STATIC);
    while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
        struct cache_referrer r = {
            .target_id = (const char *)sqlite3_column_text(st, 0),
            .file_id = sqlite3_column_int64(st, 1),
            .path = (const char *)sqlite3_column_text(st, 2),
            .path_key = (const char *)sqlite3_column_text(st, 3),
            .node_id = (const char *)sqlite3_column_text(st, 4),
        };
        if (r.target_id == NULL || r.path == NULL || r.path_key == NULL || r.node_id == NULL) {
            sqlite3_reset(st);
            return err_nomem(err);
        }
        if (each(context, &r, err) != 0) {
            sqlite3_reset(st);
            return -1;
        }
    }
    sqlite3_reset(st);
    return rc == SQLITE_DONE ? 0 : sqlite_error(cache, rc, err, "finding referring nodes");
}

int cache_ref_by_name(struct cache *cache, long long file_id, const char *node_id,
                      const char *field, bool *by_name, struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_REF_SCHEME, err);
    if (st == NULL)
        return -1;
    sqlite3_bind_int64(st, 1, file_id);
    sqlite3_bind_text(st, 2, node_id, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 3, field, -1, SQLITE_STATIC);
    int rc = sqlite3_step(st);
    if (rc == SQLITE_ROW) {
        const unsigned char *scheme = sqlite3_column_text(st, 0);
        *by_name = scheme != NULL && strcmp((const char *)scheme, "name") == 0;
        sqlite3_reset(st);
        return 1;
    }
    sqlite3_reset(st);
    return rc == SQLITE_DONE ? 0 : sqlite_error(cache, rc, err, "reading a reference");
}

/* ---- Modifiers and formulas ---------------------------------------------- */

void cache_modifier_free(struct cache_modifier *modifier)
{
    if (modifier == NULL)
        return;
    free(modifier->path);
    free(modifier->id);
    free(modifier->name);
    free(modifier->label);
    free(modifier->parent);
    free(modifier->parent_path);
    free(modifier->parent_key);
    free(modifier->parent_id);
    free(modifier->channel_id);
    free(modifier->type);
    free(modifier->target_channel);
    formula_url_free(&modifier->target);
    free(modifier->region);
    free(modifier->group);
    memset(modifier, 0, sizeof *modifier);
}

void cache_formula_free(struct cache_formula *formula)
{
    if (formula == NULL)
        return;
    free(formula->path);
    free(formula->owner_kind);
    free(formula->owner_id);
    free(formula->output_text);
    free(formula->operations);
    formula_free(&formula->formula);
    memset(formula, 0, sizeof *formula);
}

static bool column_double(sqlite3_stmt *st, int column, double *out)
{
    if (sqlite3_column_type(st, column) == SQLITE_NULL)
        return false;
    *out = sqlite3_column_double(st, column);
    return true;
}

/* Reads the columns of MODIFIER_SELECT. */
static int read_modifier_row(sqlite3_stmt *st, void *item, struct err *err)
{
    struct cache_modifier *m = item;
    m->file_id = sqlite3_column_int64(st, 0);
    m->path = column_strdup(st, 1);
    m->id = column_strdup(st, 2);
    m->name = column_strdup(st, 3);
    m->label = column_strdup(st, 4);
    m->parent = column_strdup(st, 5);
    m->parent_path = column_strdup(st, 6);
    m->parent_key = column_strdup(st, 7);
    m->parent_id = column_strdup(st, 8);
    const unsigned char *scheme = sqlite3_column_text(st, 9);
    m->parent_by_name = scheme != NULL && strcmp((const char *)scheme, "name") == 0;
    m->channel_id = column_strdup(st, 10);
    m->type = column_strdup(st, 11);
    m->has_value = column_double(st, 12, &m->value);
    m->has_current_value = column_double(st, 13, &m->current_value);
    m->has_min = column_double(st, 14, &m->min);
    m->has_max = column_double(st, 15, &m->max);
    m->clamped = sqlite3_column_int(st, 16) != 0;
    m->locked = sqlite3_column_int(st, 17) != 0;
    m->target_channel = column_strdup(st, 18);
    m->target.node = column_strdup(st, 19);
    m->target.path = column_strdup(st, 20);
    m->target.key = column_strdup(st, 21);
    m->target.asset = column_strdup(st, 22);
    m->target.slot = sqlite3_column_type(st, 23) == SQLITE_NULL ? FORMULA_PROPERTY_OTHER
                                                                : sqlite3_column_int(st, 23);
    m->target.property = column_strdup(st, 24);
    m->region = column_strdup(st, 25);
    m->group = column_strdup(st, 26);
    m->delta_count = sqlite3_column_int64(st, 27);
    m->skin_count = sqlite3_column_int64(st, 28);
    m->formula_count = sqlite3_column_int64(st, 29);
    m->ordinal = (long)sqlite3_column_int64(st, 30);
    /* Every NOT NULL column must have come back; a NULL there is memory. */
    bool complete =
        m->path && m->id && m->name && m->parent_path && m->parent_key && m->type &&
        (m->target_channel == NULL || (m->target.path && m->target.key && m->target.asset));
    return complete ? 0 : err_nomem(err);
}

static void free_modifier_item(void *item)
{
    cache_modifier_free(item);
}

/* Reads the columns of FORMULA_SELECT, decoding the program. */
static int read_formula_row(sqlite3_stmt *st, void *item, struct err *err)
{
    struct cache_formula *f = item;
    f->file_id = sqlite3_column_int64(st, 0);
    f->path = column_strdup(st, 1);
    f->owner_kind = column_strdup(st, 2);
    f->owner_id = column_strdup(st, 3);
    f->ordinal = (long)sqlite3_column_int64(st, 4);
    f->output_text = column_strdup(st, 5);
    f->operations = column_strdup(st, 6);
    bool texts_read = (f->output_text != NULL || sqlite3_column_type(st, 5) == SQLITE_NULL) &&
                      (f->operations != NULL || sqlite3_column_type(st, 6) == SQLITE_NULL);
    if (!(f->path && f->owner_kind && f->owner_id && texts_read))
        return err_nomem(err);
    return formula_decode(sqlite3_column_blob(st, 7), (size_t)sqlite3_column_bytes(st, 7),
                          &f->formula, err);
}

static void free_formula_item(void *item)
{
    cache_formula_free(item);
}

static int read_modifier_instance_item(sqlite3_stmt *st, void *item, struct err *err)
{
    struct dson_modifier *m = item;
    m->id = column_strdup(st, 0);
    m->url = column_strdup(st, 1);
    m->parent = column_strdup(st, 2);
    m->has_value = column_double(st, 3, &m->value);
    m->raw = column_strdup(st, 4);
    return m->id != NULL && m->raw != NULL ? 0 : err_nomem(err);
}

static void free_modifier_instance_item(void *item)
{
    dson_modifier_free(item);
}

void cache_modifier_array_free(struct cache_modifier *modifiers, size_t count)
{
    free_items(modifiers, count, sizeof *modifiers, free_modifier_item);
}

void cache_formula_array_free(struct cache_formula *formulas, size_t count)
{
    free_items(formulas, count, sizeof *formulas, free_formula_item);
}

void cache_modifier_instance_array_free(struct dson_modifier *modifiers, size_t count)
{
    free_items(modifiers, count, sizeof *modifiers, free_modifier_instance_item);
}

int cache_modifiers_by_parent_key(struct cache *cache, const char *parent_key,
                                  struct cache_modifier **out, size_t *count, struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_MODIFIER_DEFS_BY_PARENT, err);
    if (st == NULL)
        return -1;
    sqlite3_bind_text(st, 1, parent_key, -1, SQLITE_STATIC);
    return collect_rows(cache, st, sizeof **out, read_modifier_row, free_modifier_item,
                        (void **)out, count, "finding the modifiers of a file", err);
}

/* One file's run of formulas in a cache_formulas_by_output_key answer. */
struct formula_run {
    char *path_key;
    size_t start, count;
};

static int compare_runs(const void *a, const void *b)
{
    return strcmp(((const struct formula_run *)a)->path_key,
                  ((const struct formula_run *)b)->path_key);
}

/* Puts the runs of rows (each file's, already in ordinal order) in path-key
 * order: the order does not depend on when each file was ingested, and a
 * sort of a few runs is far cheaper than SQLite sorting every row with its
 * program. */
static int order_runs_by_path(struct cache_formula *formulas, size_t count, struct err *err)
{
    size_t run_count = 0;
    for (size_t i = 0; i < count; i++)
        run_count += i == 0 || formulas[i].file_id != formulas[i - 1].file_id;
    if (run_count < 2)
        return 0;
    int rc = -1;
    struct formula_run *runs = calloc(run_count, sizeof *runs);
    struct cache_formula *ordered = malloc(count * sizeof *ordered);
    if (runs == NULL || ordered == NULL)
        goto nomem;
    size_t r = 0;
    for (size_t i = 0; i < count; i++) {
        if (i > 0 && formulas[i].file_id == formulas[i - 1].file_id) {
            runs[r - 1].count++;
            continue;
        }
        runs[r] = (struct formula_run){uri_path_key(formulas[i].path), i, 1};
        if (runs[r++].path_key == NULL)
            goto nomem;
    }
    qsort(runs, run_count, sizeof *runs, compare_runs);
    size_t at = 0;
    for (r = 0; r < run_count; r++) {
        memcpy(ordered + at, formulas + runs[r].start, runs[r].count * sizeof *ordered);
        at += runs[r].count;
    }
    memcpy(formulas, ordered, count * sizeof *ordered);
    rc = 0;
    goto out;
nomem:
    err_nomem(err);
out:
    for (r = 0; runs != NULL && r < run_count; r++)
        free(runs[r].path_key);
    free(runs);
    free(ordered);
    return rc;
}

int cache_formulas_by_output_key(struct cache *cache, const char *output_key,
                                 struct cache_formula **out, size_t *count, struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_FORMULAS_BY_OUTPUT, err);
    if (st == NULL)
        return -1;
    sqlite3_bind_text(st, 1, output_key, -1, SQLITE_STATIC);
    if (collect_rows(cache, st, sizeof **out, read_formula_row, free_formula_item, (void **)out,
                     count, "finding the formulas that drive a file", err) != 0)
        return -1;
    if (order_runs_by_path(*out, *count, err) != 0) {
        cache_formula_array_free(*out, *count);
        *out = NULL;
        *count = 0;
        return -1;
    }
    return 0;
}

int cache_get_modifier(struct cache *cache, long long file_id, const char *id,
                       struct cache_modifier *out, struct err *err)
{
    memset(out, 0, sizeof *out);
    sqlite3_stmt *st = statement(cache, ST_MODIFIER_DEF_GET, err);
    if (st == NULL)
        return -1;
    sqlite3_bind_int64(st, 1, file_id);
    sqlite3_bind_text(st, 2, id, -1, SQLITE_STATIC);
    int rc = sqlite3_step(st);
    if (rc == SQLITE_DONE) {
        sqlite3_reset(st);
        return err_set(err, ERR_NOT_FOUND, "modifier-not-found",
                       "no modifier \"%.200s\" in that file", id);
    }
    if (rc != SQLITE_ROW) {
        sqlite3_reset(st);
        return sqlite_error(cache, rc, err, "reading a modifier");
    }
    rc = read_modifier_row(st, out, err);
    sqlite3_reset(st);
    if (rc != 0)
        cache_modifier_free(out);
    return rc;
}

int cache_list_modifiers(struct cache *cache, long long file_id, long after_ordinal, size_t limit,
                         struct cache_modifier **out, size_t *count, struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_MODIFIER_DEF_LIST, err);
    if (st == NULL)
        return -1;
    sqlite3_bind_int64(st, 1, file_id);
    sqlite3_bind_int64(st, 2, after_ordinal);
    sqlite3_bind_int64(st, 3, (sqlite3_int64)limit);
    return collect_rows(cache, st, sizeof **out, read_modifier_row, free_modifier_item,
                        (void **)out, count, "listing modifiers", err);
}

int cache_formulas_of_owner(struct cache *cache, long long file_id, const char *owner_kind,
                            const char *owner_id, struct cache_formula **out, size_t *count,
                            struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_FORMULAS_OF_OWNER, err);
    if (st == NULL)
        return -1;
    sqlite3_bind_int64(st, 1, file_id);
    sqlite3_bind_text(st, 2, owner_kind, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, 3, owner_id, -1, SQLITE_STATIC);
    return collect_rows(cache, st, sizeof **out, read_formula_row, free_formula_item, (void **)out,
                        count, "reading formulas", err);
}

int cache_get_modifier_instances(struct cache *cache, long long file_id, struct dson_modifier **out,
                                 size_t *count, struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_MODIFIERS_OF_FILE, err);
    if (st == NULL)
        return -1;
    sqlite3_bind_int64(st, 1, file_id);
    return collect_rows(cache, st, sizeof **out, read_modifier_instance_item,
                        free_modifier_instance_item, (void **)out, count,
                        "reading modifier instances", err);
}

/* ---- Snapshots ----------------------------------------------------------- */

int cache_read_begin(struct cache *cache, struct err *err)
{
    /* A deferred BEGIN takes its snapshot at the first read, so read at
     * once: the snapshot is then the cache as it was at this call. */
    if (cache->reading)
        return err_set(err, ERR_INTERNAL, "cache-error", "a read transaction is already open");
    if (exec_sql(cache, "BEGIN DEFERRED; SELECT 1 FROM files LIMIT 1", err, "starting a read") !=
        0) {
        if (!sqlite3_get_autocommit(cache->db))
            sqlite3_exec(cache->db, "ROLLBACK", NULL, NULL, NULL);
        return -1;
    }
    cache->reading = true;
    return 0;
}

void cache_read_end(struct cache *cache)
{
    if (cache == NULL || !cache->reading)
        return;
    cache->reading = false;
    /* A read-only transaction has nothing to keep; a failed COMMIT (a
     * statement still stepping) is the same as a rollback. */
    if (sqlite3_exec(cache->db, "COMMIT", NULL, NULL, NULL) != SQLITE_OK)
        sqlite3_exec(cache->db, "ROLLBACK", NULL, NULL, NULL);
}

long long cache_ingest_count(const struct cache *cache)
{
    return cache->ingests;
}

int cache_data_version(struct cache *cache, long long *version, struct err *err)
{
    sqlite3_stmt *st = NULL;
    int rc = sqlite3_prepare_v2(cache->db, "PRAGMA data_version", -1, &st, NULL);
    if (rc == SQLITE_OK && (rc = sqlite3_step(st)) == SQLITE_ROW) {
        *version = sqlite3_column_int64(st, 0);
        sqlite3_finalize(st);
        return 0;
    }
    sqlite3_finalize(st);
    return sqlite_error(cache, rc, err, "reading the data version");
}

/* ---- The change feed, root files, snapshots ------------------------------- */

void cache_change_array_free(struct cache_change *changes, size_t count)
{
    if (changes == NULL)
        return;
    for (size_t i = 0; i < count; i++) {
        free(changes[i].kind);
        free(changes[i].path);
        free(changes[i].at);
    }
    free(changes);
}

static int read_change_item(sqlite3_stmt *st, void *item, struct err *err)
{
    struct cache_change *change = item;
    change->seq = sqlite3_column_int64(st, 0);
    change->kind = column_strdup(st, 1);
    change->path = column_strdup(st, 2);
    (void)snprintf(change->sha256, sizeof change->sha256, "%s",
                   (const char *)sqlite3_column_text(st, 3));
    change->generation = sqlite3_column_int64(st, 4);
    change->at = column_strdup(st, 5);
    return change->kind != NULL && change->path != NULL && change->at != NULL ? 0 : err_nomem(err);
}

static void free_change_item(void *item)
{
    struct cache_change *change = item;
    free(change->kind);
    free(change->path);
    free(change->at);
}

int cache_list_changes(struct cache *cache, long long after_seq, size_t limit,
                       struct cache_change **out, size_t *count, struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_CHANGES_AFTER, err);
    if (st == NULL)
        return -1;
    sqlite3_bind_int64(st, 1, after_seq);
    sqlite3_bind_int64(st, 2, (sqlite3_int64)limit);
    return collect_rows(cache, st, sizeof **out, read_change_item, free_change_item, (void **)out,
                        count, "reading the change feed", err);
}

int cache_change_bounds(struct cache *cache, struct cache_change_bounds *out, struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_CHANGES_BOUNDS, err);
    if (st == NULL)
        return -1;
    int rc = sqlite3_step(st);
    if (rc != SQLITE_ROW) {
        sqlite3_reset(st);
        return sqlite_error(cache, rc, err, "reading the change feed's bounds");
    }
    out->latest = sqlite3_column_int64(st, 1);
    /* No row left: the next change will be the oldest. */
    out->oldest =
        sqlite3_column_type(st, 0) == SQLITE_NULL ? out->latest + 1 : sqlite3_column_int64(st, 0);
    const unsigned char *id = sqlite3_column_text(st, 2);
    (void)snprintf(out->cache_id, sizeof out->cache_id, "%s", id != NULL ? (const char *)id : "");
    sqlite3_reset(st);
    return 0;
}

void cache_root_file_array_free(struct cache_root_entry *files, size_t count)
{
    if (files == NULL)
        return;
    for (size_t i = 0; i < count; i++) {
        free(files[i].key);
        free(files[i].host_path);
    }
    free(files);
}

static int read_root_entry_item(sqlite3_stmt *st, void *item, struct err *err)
{
    struct cache_root_entry *entry = item;
    entry->key = column_strdup(st, 0);
    entry->host_path = column_strdup(st, 1);
    return entry->key != NULL ? 0 : err_nomem(err);
}

static void free_root_entry_item(void *item)
{
    struct cache_root_entry *entry = item;
    free(entry->key);
    free(entry->host_path);
}

int cache_list_root_files(struct cache *cache, struct cache_root_entry **out, size_t *count,
                          struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_ROOT_FILES, err);
    if (st == NULL)
        return -1;
    return collect_rows(cache, st, sizeof **out, read_root_entry_item, free_root_entry_item,
                        (void **)out, count, "listing root files", err);
}

/* Pages copied per backup step: between steps the copy can be cancelled. */
#define CACHE_SNAPSHOT_STEP_PAGES 1024

int cache_snapshot(struct cache *cache, const char *dest_path, bool (*cancelled)(void *),
                   void *context, struct cache_snapshot_info *info, struct err *err)
{
    sqlite3 *dest = NULL;
    sqlite3_backup *backup = NULL;
    int rc = -1, step;
    bool reading = false;
    if (cache->reading)
        return err_set(err, ERR_INTERNAL, "cache-error", "a read transaction is already open");
    /* The copy is taken inside one read transaction of the source: every
     * step reads the same version of the cache, whatever is committed
     * meanwhile, so the copy is the cache at one moment (WAL: the writer is
     * not held up). */
    if (cache_read_begin(cache, err) != 0)
        return -1;
    reading = true;
    step = sqlite3_open_v2(dest_path, &dest, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE, NULL);
    if (step != SQLITE_OK) {
        err_set(err, ERR_INTERNAL, "snapshot-failed", "cannot create the snapshot file %s: %s",
                dest_path, dest != NULL ? sqlite3_errmsg(dest) : sqlite3_errstr(step));
        goto out;
    }
    backup = sqlite3_backup_init(dest, "main", cache->db, "main");
    if (backup == NULL) {
        err_set(err, ERR_INTERNAL, "snapshot-failed", "cannot start the snapshot: %s",
                sqlite3_errmsg(dest));
        goto out;
    }
    do {
        if (cancelled != NULL && cancelled(context)) {
            err_set(err, ERR_UNAVAILABLE, "draining", "the snapshot was cancelled: dsond stops");
            goto out;
        }
        step = sqlite3_backup_step(backup, CACHE_SNAPSHOT_STEP_PAGES);
    } while (step == SQLITE_OK || step == SQLITE_BUSY || step == SQLITE_LOCKED);
    if (step != SQLITE_DONE) {
        err_set(err, ERR_INTERNAL, "snapshot-failed", "the snapshot copy failed: %s",
                sqlite3_errstr(step));
        goto out;
    }
    step = sqlite3_backup_finish(backup);
    backup = NULL;
    if (step != SQLITE_OK) {
        err_set(err, ERR_INTERNAL, "snapshot-failed", "the snapshot copy failed: %s",
                sqlite3_errmsg(dest));
        goto out;
    }
    cache_read_end(cache);
    reading = false;
    /* A rollback journal rather than WAL: one file, which a reader opens
     * read-only without a -shm beside it. */
    char *fault = NULL;
    if (sqlite3_exec(dest, "PRAGMA journal_mode = DELETE", NULL, NULL, &fault) != SQLITE_OK) {
        err_set(err, ERR_INTERNAL, "snapshot-failed", "the snapshot copy failed: %s",
                fault != NULL ? fault : "journal mode");
        sqlite3_free(fault);
        goto out;
    }
    sqlite3_stmt *st = NULL;
    if (sqlite3_prepare_v2(dest,
                           "SELECT coalesce((SELECT seq FROM sqlite_sequence WHERE name = "
                           "'changes'), 0), (SELECT value FROM cache_meta WHERE key = 'cache_id'), "
                           "(SELECT page_count * page_size FROM pragma_page_count(), "
                           "pragma_page_size())",
                           -1, &st, NULL) != SQLITE_OK ||
        sqlite3_step(st) != SQLITE_ROW) {
        err_set(err, ERR_INTERNAL, "snapshot-failed", "cannot read the snapshot: %s",
                sqlite3_errmsg(dest));
        sqlite3_finalize(st);
        goto out;
    }
    info->latest = sqlite3_column_int64(st, 0);
    const unsigned char *id = sqlite3_column_text(st, 1);
    (void)snprintf(info->cache_id, sizeof info->cache_id, "%s", id != NULL ? (const char *)id : "");
    info->bytes = sqlite3_column_int64(st, 2);
    sqlite3_finalize(st);
    rc = 0;
out:
    if (backup != NULL)
        sqlite3_backup_finish(backup);
    if (dest != NULL)
        sqlite3_close(dest);
    if (reading)
        cache_read_end(cache);
    return rc;
}

int cache_file_bytes(struct cache *cache, long long *bytes, struct err *err)
{
    long long pages = pragma_integer(cache, "page_count"),
              size = pragma_integer(cache, "page_size");
    if (pages < 0 || size < 0)
        return sqlite_error(cache, sqlite3_errcode(cache->db), err, "reading the cache's size");
    *bytes = pages * size;
    return 0;
}

/* ---- Finding nodes ------------------------------------------------------- */

static void free_hit_item(void *item)
{
    struct cache_hit *hit = item;
    free(hit->path);
    free(hit->id);
    free(hit->name);
    free(hit->label);
    free(hit->type);
    free(hit->parent);
    free(hit->url);
    dson_ref_free(&hit->url_ref);
    free(hit->parent_id);
    free(hit->sort);
    memset(hit, 0, sizeof *hit);
}

void cache_hit_array_free(struct cache_hit *hits, size_t count)
{
    free_items(hits, count, sizeof *hits, free_hit_item);
}

/* A column that may be NULL: false only when it is not NULL and memory ran out. */
static bool optional_column(sqlite3_stmt *st, int column, char **out)
{
    *out = column_strdup(st, column);
    return *out != NULL || sqlite3_column_type(st, column) == SQLITE_NULL;
}

static int read_hit_item(sqlite3_stmt *st, void *item, struct err *err)
{
    struct cache_hit *hit = item;
    hit->instance = sqlite3_column_int(st, 0) != 0;
    hit->file_id = sqlite3_column_int64(st, 1);
    hit->path = column_strdup(st, 2);
    hit->id = column_strdup(st, 3);
    hit->ordinal = (long)sqlite3_column_int64(st, 4);
    bool ok = hit->path != NULL && hit->id != NULL && optional_column(st, 5, &hit->name) &&
              optional_column(st, 6, &hit->label) && optional_column(st, 7, &hit->type) &&
              optional_column(st, 8, &hit->parent) && optional_column(st, 9, &hit->url) &&
              optional_column(st, 10, &hit->url_ref.path) &&
              optional_column(st, 11, &hit->url_ref.key) &&
              optional_column(st, 12, &hit->url_ref.id) &&
              optional_column(st, 13, &hit->parent_id) && optional_column(st, 14, &hit->sort);
    return ok ? 0 : err_nomem(err);
}

static void bind_range(sqlite3_stmt *st, int index, const struct cache_range *range)
{
    if (range->low == NULL)
        return; /* unbound parameters are NULL */
    sqlite3_bind_text(st, index, range->low, -1, SQLITE_STATIC);
    sqlite3_bind_text(st, index + 1, range->high, -1, SQLITE_STATIC);
}

/* The statement of `search`, or -1 when it lacks the range it walks. */
static int search_statement(const struct cache_search *search, enum statement_id *id,
                            struct err *err)
{
    static const enum statement_id by_statement[2][4] = {
        {ST_SEARCH_NODES_NAME, ST_SEARCH_NODES_LABEL, ST_SEARCH_NODES_TYPE, ST_SEARCH_NODES_FILE},
        {ST_SEARCH_INSTANCES_NAME, ST_SEARCH_INSTANCES_LABEL, ST_SEARCH_INSTANCES_TYPE,
         ST_SEARCH_INSTANCES_FILE},
    };
    const struct cache_range *walked[4] = {&search->name, &search->label, &search->type,
                                           &search->file};
    if (walked[search->by]->low == NULL)
        return err_set(err, ERR_INTERNAL, "internal", "a search without the range it walks");
    *id = by_statement[search->instances][search->by];
    return 0;
}

static void bind_search(sqlite3_stmt *st, const struct cache_search *search)
{
    const struct cache_range *walked[4] = {&search->name, &search->label, &search->type,
                                           &search->file};
    bind_range(st, 1, walked[search->by]);
    bind_range(st, 3, &search->name);
    bind_range(st, 5, &search->label);
    bind_range(st, 7, &search->type);
    bind_range(st, 9, &search->file);
    /* From the start: every text is >= "" and every id and ordinal >= 0. */
    sqlite3_bind_text(st, 11, search->after_sort != NULL ? search->after_sort : "", -1,
                      SQLITE_STATIC);
    sqlite3_bind_int64(st, 12, search->after_sort != NULL ? search->after_file : -1);
    sqlite3_bind_int64(st, 13, search->after_sort != NULL ? search->after_ordinal : -1);
    sqlite3_bind_int64(st, 14, (sqlite3_int64)search->limit);
}

int cache_search_nodes(struct cache *cache, const struct cache_search *search,
                       struct cache_hit **out, size_t *count, struct err *err)
{
    enum statement_id id = ST_COUNT;
    if (search_statement(search, &id, err) != 0)
        return -1;
    sqlite3_stmt *st = statement(cache, id, err);
    if (st == NULL)
        return -1;
    bind_search(st, search);
    return collect_rows(cache, st, sizeof **out, read_hit_item, free_hit_item, (void **)out, count,
                        "searching nodes", err);
}

/* EXPLAIN QUERY PLAN of statement `id`, its parameters bound by `bind`. */
static int explain(struct cache *cache, enum statement_id id,
                   void (*bind)(sqlite3_stmt *, const void *), const void *context, char **plan,
                   struct err *err)
{
    static const char prefix[] = "EXPLAIN QUERY PLAN ";
    size_t len = strlen(statement_sql[id]);
    char *sql = malloc(sizeof prefix + len);
    sqlite3_stmt *st = NULL;
    char *text = NULL;
    size_t used = 0;
    int rc = -1, step;
    if (sql == NULL)
        return err_nomem(err);
    memcpy(sql, prefix, sizeof prefix - 1);
    memcpy(sql + sizeof prefix - 1, statement_sql[id], len + 1);
    step = sqlite3_prepare_v2(cache->db, sql, -1, &st, NULL);
    if (step != SQLITE_OK) {
        sqlite_error(cache, step, err, "explaining a statement");
        goto out;
    }
    bind(st, context);
    while ((step = sqlite3_step(st)) == SQLITE_ROW) {
        const char *detail = (const char *)sqlite3_column_text(st, 3);
        size_t add = detail != NULL ? strlen(detail) : 0;
        char *bigger = realloc(text, used + add + 2);
        if (bigger == NULL) {
            err_nomem(err);
            goto out;
        }
        text = bigger;
        memcpy(text + used, detail != NULL ? detail : "", add);
        used += add;
        text[used++] = '\n';
        text[used] = '\0';
    }
    if (step != SQLITE_DONE) {
        sqlite_error(cache, step, err, "explaining a statement");
        goto out;
    }
    *plan = text != NULL ? text : strdup("");
    text = NULL;
    rc = *plan != NULL ? 0 : err_nomem(err);
out:
    sqlite3_finalize(st);
    free(sql);
    free(text);
    return rc;
}

static void bind_search_context(sqlite3_stmt *st, const void *context)
{
    bind_search(st, context);
}

int cache_search_plan(struct cache *cache, const struct cache_search *search, char **plan,
                      struct err *err)
{
    enum statement_id id = ST_COUNT;
    if (search_statement(search, &id, err) != 0)
        return -1;
    return explain(cache, id, bind_search_context, search, plan, err);
}

struct file_filters {
    const char *asset_type;
    const char *since;
};

static void bind_file_filters(sqlite3_stmt *st, const void *context)
{
    const struct file_filters *filters = context;
    sqlite3_bind_text(st, 1, "", -1, SQLITE_STATIC);
    bind_text_or_null(st, 2, filters->asset_type);
    bind_text_or_null(st, 3, filters->since);
    sqlite3_bind_int64(st, 4, 100);
}

int cache_files_plan(struct cache *cache, const char *asset_type, const char *since, char **plan,
                     struct err *err)
{
    struct file_filters filters = {asset_type, since};
    enum statement_id id = asset_type != NULL ? ST_FILE_LIST_TYPE
                           : since != NULL    ? ST_FILE_LIST_SINCE
                                              : ST_FILE_LIST;
    return explain(cache, id, bind_file_filters, &filters, plan, err);
}

int cache_list_instances(struct cache *cache, long long file_id, long after_ordinal, size_t limit,
                         struct cache_hit **out, size_t *count, struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_INSTANCE_LIST, err);
    if (st == NULL)
        return -1;
    sqlite3_bind_int64(st, 1, file_id);
    sqlite3_bind_int64(st, 2, after_ordinal);
    sqlite3_bind_int64(st, 3, (sqlite3_int64)limit);
    return collect_rows(cache, st, sizeof **out, read_hit_item, free_hit_item, (void **)out, count,
                        "listing instances", err);
}

int cache_instance_children(struct cache *cache, long long file_id, const char *instance_id,
                            struct cache_hit **out, size_t *count, struct err *err)
{
    sqlite3_stmt *st = statement(cache, ST_INSTANCE_CHILDREN, err);
    if (st == NULL)
        return -1;
    sqlite3_bind_int64(st, 1, file_id);
    sqlite3_bind_text(st, 2, instance_id, -1, SQLITE_STATIC);
    return collect_rows(cache, st, sizeof **out, read_hit_item, free_hit_item, (void **)out, count,
                        "listing an instance's children", err);
}

int cache_get_instance(struct cache *cache, long long file_id, const char *instance_id,
                       struct dson_instance *out, struct err *err)
{
    memset(out, 0, sizeof *out);
    sqlite3_stmt *st = statement(cache, ST_INSTANCE_GET, err);
    if (st == NULL)
        return -1;
    sqlite3_bind_int64(st, 1, file_id);
    sqlite3_bind_text(st, 2, instance_id, -1, SQLITE_STATIC);
    int rc = sqlite3_step(st);
    if (rc == SQLITE_DONE) {
        sqlite3_reset(st);
        return err_set(err, ERR_NOT_FOUND, "node-not-found", "no instance %.200s", instance_id);
    }
    if (rc != SQLITE_ROW)
        return sqlite_error(cache, rc, err, "reading an instance");
    int result = read_instance_item(st, out, err);
    if (result != 0)
        dson_instance_free(out);
    sqlite3_reset(st);
    return result;
}

int cache_list_files_filtered(struct cache *cache, const char *after_key, const char *asset_type,
                              const char *since, size_t limit, struct cache_file **out,
                              size_t *count, struct err *err)
{
    if (asset_type == NULL && since == NULL)
        return cache_list_files(cache, after_key, limit, out, count, err);
    sqlite3_stmt *st =
        statement(cache, asset_type != NULL ? ST_FILE_LIST_TYPE : ST_FILE_LIST_SINCE, err);
    if (st == NULL)
        return -1;
    sqlite3_bind_text(st, 1, after_key != NULL ? after_key : "", -1, SQLITE_STATIC);
    bind_text_or_null(st, 2, asset_type);
    bind_text_or_null(st, 3, since);
    sqlite3_bind_int64(st, 4, (sqlite3_int64)limit);
    return collect_rows(cache, st, sizeof **out, read_file_item, free_file_item, (void **)out,
                        count, "listing files", err);
}
