/*
 * keys: channel keys (of a request, or of a pose preset's animations) to
 * the value slots of a rig.
 *
 * A key names a node's transform channel or a modifier's dial (see
 * channel_key.h for the forms). Nodes are found, in this order, by id
 * (instance ids for scene instances), by the definition id an instance was
 * made from, by name; URI keys written against a base figure address the
 * node derived from it; @selection paths search breadth first below the
 * request's figure. Modifiers are the figure's own first: a key of a scene
 * instance's dial sets that instance's copy.
 */
#ifndef DSOND_KEYS_H
#define DSOND_KEYS_H

#include "channel_key.h"
#include "err.h"
#include "rig.h"

/*
 * The slot `key` addresses in `rig` into *slot (aliases followed to their
 * target), -1 when it addresses nothing of the rig. Returns 0, or -1 for a
 * key whose file path uri_normalize_path refuses ("path-escape",
 * "invalid-path") or when out of memory.
 */
int keys_match(const struct rig *rig, const struct channel_key *key, long *slot, struct err *err);

#endif
