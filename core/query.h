/*
 * query: world transforms of nodes under the channel values a caller gives.
 *
 * The request is a JSON object:
 *   {"figure": URI, "nodes": [URI, ...], "channels": {KEY: number, ...},
 *    "clamp": true, "strict": false, "pose": URI, "time": seconds}
 * `figure` alone answers every node of the hierarchy under it (itself
 * included); `nodes` alone just those nodes; both, those nodes with the
 * figure as the context of channel keys (see channel_key.h). Values replace
 * the channel's base value (current_value, else value, else the default);
 * with clamp, a channel marked clamped is held to its min/max. A pose (an
 * ingested preset's scene.animations, evaluated at `time`, default 0)
 * supplies values before the request's own channels, which win.
 *
 * The answer: {"nodes": [{uri, id, name, type, parent, matrix[16],
 * position[3], rotation[4], scale[9]}], "clamped": [...], "unmatched": [...]},
 * parents before children.
 */
#ifndef DSOND_QUERY_H
#define DSOND_QUERY_H

#include <jansson.h>

#include "cache.h"
#include "err.h"
#include "limits.h"

/*
 * Answers `request` (borrowed). *answer is new.
 * Errors:
 *   ERR_INVALID "invalid-request"      not an object, an unknown member, a member of the
 *                                      wrong type, neither figure nor nodes
 *   ERR_INVALID "invalid-channel-value" a value that is not a finite number (field = key)
 *   ERR_INVALID "invalid-channel-key" / "unknown-property" (channel_key_parse)
 *   ERR_INVALID "conflicting-channel-keys" two keys that address one channel
 *   ERR_INVALID "invalid-uri"          a figure or node URI that names no node
 *   ERR_TOO_LARGE "too-many-channels" / "too-many-nodes"
 *   ERR_NOT_FOUND "file-not-found" / "node-not-found"
 *   ERR_CONFLICT "unresolved-parent"   a parent on the way is not in the cache; extra
 *                                      member "missing": [URI, ...]
 *   ERR_CONFLICT "reference-cycle"     parents that loop across files; extra "cycle"
 *   ERR_UNPROCESSABLE "unmatched-channel-keys" with "strict": true; extra "unmatched"
 *   ERR_UNPROCESSABLE "non-finite-result" values so large that a transform overflows
 */
int query_transforms(struct cache *cache, const struct limits *limits, json_t *request,
                     json_t **answer, struct err *err);

#endif
