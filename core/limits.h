/*
 * limits: every bound on input that dsond enforces, in one place.
 *
 * Each limit is configurable (flag and environment variable, see
 * server/config.c), and each has its own error code when exceeded, so that
 * a caller can tell which one it hit.
 */
#ifndef DSOND_LIMITS_H
#define DSOND_LIMITS_H

#include <stddef.h>

/* Request body as received (compressed or not). Past it: 413 body-too-large. */
#define LIMIT_DEFAULT_BODY_BYTES ((size_t)256 << 20)
/* Body after gzip/zlib inflation. Past it: 413 inflated-too-large. */
#define LIMIT_DEFAULT_INFLATED_BYTES ((size_t)1 << 30)
/* Nesting of JSON arrays and objects. Past it: 400 json-too-deep. jansson's
 * own compile-time ceiling is 2048; ours is checked before parsing. */
#define LIMIT_DEFAULT_JSON_DEPTH 128u
/*
 * JSON values in one document: every object, array, string, number, true,
 * false and null counts one, object keys do not. Past it: 413
 * too-many-json-values, found by the flat scan before jansson allocates
 * anything. The inflated-bytes limit bounds the text, not the tree jansson
 * builds from it, and the tree is what costs: 64 bytes a value in real DSON,
 * and more than 100 for each `[]` or `{}` of a 3-byte `[],` (1 GiB of text is
 * 358 million of them, tens of gigabytes of tree).
 *
 * Measured (values / bytes of text, gunzipped):
 *   tests/data/realdata, 28 DSON files: 2,725 to 96,263 values, 9.2 to 24.8
 *     bytes a value; the most is the Genesis 9 UV set (0.9 MB), the densest
 *     text the UV sets (9.2 to 9.8 bytes a value)
 *   tests/bench/gen_rig_figure.py's morph file: 365,408 values in 5.2 MB
 *   tests/bench/gen_big_figure.py, a Genesis-like figure of 300,000 vertices
 *     (quads, UVs, 4 joint weights a vertex, DAZ Studio's indentation):
 *     7,891,735 values in 72 MB, 9.1 bytes a value; a 44 MB figure at that
 *     density holds 4.8 million
 * 16 million is twice the 300,000-vertex figure, 3.3 times a 44 MB one and
 * 166 times the largest real file; at 64 bytes a value it is also about what
 * LIMIT_DEFAULT_PARSE_BYTES holds.
 */
#define LIMIT_DEFAULT_JSON_VALUES ((size_t)16000000)
/*
 * Bytes jansson may allocate while parsing one document (counted per parse
 * in decode_json, each block as glibc's malloc sizes it). Past it: 413
 * parse-too-large. Its own limit rather than a multiple of the values limit
 * because it is what a memory budget is written in, and because a value's
 * cost depends on what it is (a number 32 bytes, a string 80 and up, an
 * empty array 128, an empty object 224, and each member's key 112 more).
 * Measured: real DSON takes 7 to 13 times its text (the 300,000-vertex
 * figure 505 MB for its 72 MB, so a 44 MB figure about 310 MB; the realdata
 * files 0.4 to 11 MB; the generated morph file 67 MB for its 5.2 MB).
 */
#define LIMIT_DEFAULT_PARSE_BYTES ((size_t)1 << 30)
/* Entries of node_library in one file. Past it: 413 too-many-nodes. */
#define LIMIT_DEFAULT_NODES_PER_FILE ((size_t)100000)
/* Channel keys in one transform request. Past it: 413 too-many-channels. */
#define LIMIT_DEFAULT_CHANNELS_PER_REQUEST ((size_t)10000)
/* Nodes evaluated for one transform request. Past it: 413 too-many-nodes. */
#define LIMIT_DEFAULT_NODES_PER_QUERY ((size_t)100000)
/* Formulas (of nodes and modifiers together) in one file. Past it: 413
 * too-many-formulas. */
#define LIMIT_DEFAULT_FORMULAS_PER_FILE ((size_t)1000000)
/* Memory the compiled rigs of transform queries may hold together; the
 * least recently used rig goes first. */
#define LIMIT_DEFAULT_RIG_CACHE_BYTES ((size_t)256 << 20)
/* Bytes of a content path, decoded and normalised (as stored). Past it: 414
 * path-too-long (422 for a reference inside a document). The default is
 * also the most (--max-path-bytes only lowers it): it is Linux's PATH_MAX,
 * so no file under a content root has a longer relative path, and a longer
 * one names nothing dsond could ever load. Applied process-wide through
 * uri_set_max_path_bytes (core/uri.h). */
#define LIMIT_CONTENT_PATH_BYTES ((size_t)4096)
/* Operations of one formula. Past it: 422 formula-too-long. The default is
 * also the most (--max-formula-operations only lowers it): the evaluator's
 * stack is sized for it (FORMULA_MAX_OPERATIONS). Applied process-wide
 * through formula_set_max_operations (core/formula.h). */
#define LIMIT_DEFAULT_FORMULA_OPERATIONS ((size_t)1024)
/* Seconds a connection may stay idle (nothing received or sent); slow
 * headers and bodies have their own deadlines (server/conns.c). */
#define LIMIT_DEFAULT_REQUEST_SECONDS 60u
/* Seconds a transform query may spend walking, compiling and evaluating
 * (decimal: 0.001 is a millisecond). Past it: 503 query-timeout. */
#define LIMIT_DEFAULT_QUERY_SECONDS 10.0
/* Entries of the change feed (GET /v1/changes) the cache keeps; older ones
 * are pruned in the transaction that adds a new one. A follower further
 * behind than this is told 410 changes-pruned and starts from a snapshot.
 * About 150 bytes of cache a change. */
#define LIMIT_DEFAULT_CHANGE_LOG ((size_t)100000)
/* Entries (files, folders, anything) of one bundle upload (POST
 * /v1/bundles, a zip or tar). Past it: 413 too-many-entries, read from the
 * archive's index before anything is inflated. A large DAZ package has a
 * few thousand. */
#define LIMIT_DEFAULT_BUNDLE_ENTRIES ((size_t)100000)
/* Bytes one DSON entry of a bundle may have once extracted (what an upload
 * of it alone would be bounded by: --max-body-bytes' default). Past it the
 * entry fails with entry-too-large and the others go on. */
#define LIMIT_DEFAULT_BUNDLE_ENTRY_BYTES ((size_t)256 << 20)
/* Bytes all the DSON entries of one bundle may have together once
 * extracted (their sizes in the archive's index, which extraction holds
 * them to). Past it: 413 bundle-too-large before anything is stored. */
#define LIMIT_DEFAULT_BUNDLE_INFLATED_BYTES ((size_t)4 << 30)
/* Not a refusal: what an ingest holds in memory of its nodes' texts (the
 * channels as written, the other members) between parse and store; past
 * it they wait in a temporary file (spill.h). */
#define LIMIT_DEFAULT_HOLD_BYTES ((size_t)8 << 20)

struct limits {
    size_t body_bytes;
    size_t inflated_bytes;
    unsigned json_depth;
    size_t json_values;
    size_t parse_bytes;
    size_t nodes_per_file;
    size_t channels_per_request;
    size_t nodes_per_query;
    size_t formulas_per_file;
    size_t rig_cache_bytes;
    unsigned request_seconds;
    double query_seconds;
    size_t change_log;
    size_t bundle_entries;
    size_t bundle_entry_bytes;
    size_t bundle_inflated_bytes;
    size_t hold_bytes;
    size_t path_bytes;
    size_t formula_operations;
};

#define LIMITS_DEFAULT                                                                             \
    ((struct limits){                                                                              \
        .body_bytes = LIMIT_DEFAULT_BODY_BYTES,                                                    \
        .inflated_bytes = LIMIT_DEFAULT_INFLATED_BYTES,                                            \
        .json_depth = LIMIT_DEFAULT_JSON_DEPTH,                                                    \
        .json_values = LIMIT_DEFAULT_JSON_VALUES,                                                  \
        .parse_bytes = LIMIT_DEFAULT_PARSE_BYTES,                                                  \
        .nodes_per_file = LIMIT_DEFAULT_NODES_PER_FILE,                                            \
        .channels_per_request = LIMIT_DEFAULT_CHANNELS_PER_REQUEST,                                \
        .nodes_per_query = LIMIT_DEFAULT_NODES_PER_QUERY,                                          \
        .formulas_per_file = LIMIT_DEFAULT_FORMULAS_PER_FILE,                                      \
        .rig_cache_bytes = LIMIT_DEFAULT_RIG_CACHE_BYTES,                                          \
        .request_seconds = LIMIT_DEFAULT_REQUEST_SECONDS,                                          \
        .query_seconds = LIMIT_DEFAULT_QUERY_SECONDS,                                              \
        .change_log = LIMIT_DEFAULT_CHANGE_LOG,                                                    \
        .bundle_entries = LIMIT_DEFAULT_BUNDLE_ENTRIES,                                            \
        .bundle_entry_bytes = LIMIT_DEFAULT_BUNDLE_ENTRY_BYTES,                                    \
        .bundle_inflated_bytes = LIMIT_DEFAULT_BUNDLE_INFLATED_BYTES,                              \
        .hold_bytes = LIMIT_DEFAULT_HOLD_BYTES,                                                    \
        .path_bytes = LIMIT_CONTENT_PATH_BYTES,                                                    \
        .formula_operations = LIMIT_DEFAULT_FORMULA_OPERATIONS,                                    \
    })

#endif
