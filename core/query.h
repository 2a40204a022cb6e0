/*
 * query: world transforms of nodes under the channel values a caller gives.
 *
 * The request is a JSON object:
 *   {"figure": URI, "nodes": [URI, ...], "channels": {KEY: number, ...},
 *    "clamp": true, "strict": false, "pose": URI, "time": seconds,
 *    "include": ["values"]}
 * `figure` alone answers every node of the hierarchy under it (itself
 * included); `nodes` alone just those nodes; both, those nodes with the
 * figure as the context of channel keys (see channel_key.h). Values replace
 * the channel's own value (current_value, else value, else the default); a
 * pose (an ingested preset's scene.animations, evaluated at `time`, default
 * 0) supplies values before the request's own channels, which win. Then the
 * formulas of the figure's nodes and modifiers run (see eval.h) and, with
 * clamp, a channel marked clamped is held to its min/max.
 *
 * The answer (see answer.h): nodes parents before children, each with its
 * world matrix, position, rotation and scale; the keys that were held
 * (`clamped`) or matched nothing (`unmatched`); the files it was computed
 * from; what is missing (`unresolved`); `warnings` (formula-cycle,
 * formula-not-finite). With include values, final channel values and dials.
 *
 * The data path is one way: the request is checked and its keys parsed
 * before anything is read; the rig is taken from the rig cache (compiled
 * when missing, see rig.h); keys become slots (keys.h); eval.h evaluates;
 * answer.h writes.
 */
#ifndef DSOND_QUERY_H
#define DSOND_QUERY_H

#include <jansson.h>

#include "cache.h"
#include "err.h"
#include "limits.h"
#include "rig_cache.h"

/*
 * Answers `request` (borrowed) as JSON text (*text new, ending in a
 * newline). `rig_cache` may be NULL: the rig is then compiled for this
 * request alone. `tag` (may be NULL) gets a strong validator of the
 * answer: the hex SHA-256 of everything it is computed from (this build of
 * dsond, the request as written, the sha256 and generation of every input
 * file), so equal tags mean equal answers without hashing the answer.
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
 *   ERR_UNPROCESSABLE "formula-cycle"  with "strict": true, formulas on a cycle; extra
 *                                      "outputs"
 *   ERR_UNPROCESSABLE "non-finite-result" values so large that a transform overflows
 *   ERR_UNAVAILABLE "query-timeout"    the walk, the rig compile or the evaluation took
 *                                      longer than limits->query_seconds (from the call)
 * Everything that can be checked without the cache (the request's shape, its URIs, its
 * channel keys) is checked first, so a bad request loads nothing.
 */
int query_transforms_text(struct rig_cache *rig_cache, struct cache *cache,
                          const struct limits *limits, json_t *request, char **text, size_t *len,
                          char tag[65], struct err *err);

/*
 * The same query answered as a picture of the pose (svg.h: front and side
 * views of the answered nodes), SVG text in *text (new). `tag` is the
 * answer's validator as above, and differs from the JSON answer's. Errors
 * as above.
 */
int query_transforms_svg(struct rig_cache *rig_cache, struct cache *cache,
                         const struct limits *limits, json_t *request, char **text, size_t *len,
                         char tag[65], struct err *err);

/* The same as a JSON value (*answer new), with no rig cache: for callers
 * that want the tree (tests, tools). Errors as above. */
int query_transforms(struct cache *cache, const struct limits *limits, json_t *request,
                     json_t **answer, struct err *err);

#endif
