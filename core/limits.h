/*
 * limits: every bound on input that dsond enforces, in one place.
 *
 * Each limit is configurable (flag and environment variable, see
 * server/config.c) and has its own error code when exceeded, so that a caller
 * can tell which one it hit.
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
/* Seconds a request may take from its first byte to its answer. */
#define LIMIT_DEFAULT_REQUEST_SECONDS 60u
/* Seconds a transform query may spend walking, compiling and evaluating
 * (decimal: 0.001 is a millisecond). Past it: 503 query-timeout. */
#define LIMIT_DEFAULT_QUERY_SECONDS 10.0

struct limits {
    size_t body_bytes;
    size_t inflated_bytes;
    unsigned json_depth;
    size_t nodes_per_file;
    size_t channels_per_request;
    size_t nodes_per_query;
    size_t formulas_per_file;
    size_t rig_cache_bytes;
    unsigned request_seconds;
    double query_seconds;
};

#define LIMITS_DEFAULT                                                                  \
    ((struct limits){                                                                   \
        .body_bytes = LIMIT_DEFAULT_BODY_BYTES,                                         \
        .inflated_bytes = LIMIT_DEFAULT_INFLATED_BYTES,                                 \
        .json_depth = LIMIT_DEFAULT_JSON_DEPTH,                                         \
        .nodes_per_file = LIMIT_DEFAULT_NODES_PER_FILE,                                 \
        .channels_per_request = LIMIT_DEFAULT_CHANNELS_PER_REQUEST,                     \
        .nodes_per_query = LIMIT_DEFAULT_NODES_PER_QUERY,                               \
        .formulas_per_file = LIMIT_DEFAULT_FORMULAS_PER_FILE,                           \
        .rig_cache_bytes = LIMIT_DEFAULT_RIG_CACHE_BYTES,                               \
        .request_seconds = LIMIT_DEFAULT_REQUEST_SECONDS,                               \
        .query_seconds = LIMIT_DEFAULT_QUERY_SECONDS,                                   \
    })

#endif
