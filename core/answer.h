/*
 * answer: the JSON text of a transform answer, written once, straight from
 * the rig and the evaluation (no intermediate JSON tree for the nodes: an
 * answer of a whole figure is thousands of numbers).
 *
 * {"nodes": [{uri, id, name, type, parent, matrix[16], position[3],
 *   rotation[4], scale[9], (definition, stand_in), (values)}],
 *  "clamped": [...], "unmatched": [...], "files": [{uri, sha256, generation}],
 *  "unresolved": [...], "warnings": [...], ("modifiers": [{uri, name, figure, value}])}
 * Numbers have 17 significant digits; -0 is written 0.
 */
#ifndef DSOND_ANSWER_H
#define DSOND_ANSWER_H

#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>

#include "err.h"
#include "eval.h"
#include "rig.h"

/* What an answer includes beyond the transforms ("include" of the request). */
struct answer_include {
    bool values; /* each node's final channel values; the dials that are not 0 */
    bool local;  /* each node's matrix relative to its parent (xform_local_matrix) */
};

/*
 * Writes the answer for `rig` evaluated as `result`, with `unmatched`
 * (borrowed) channel keys and extra `warnings` (borrowed; the rig's cycles
 * are added), ending in a newline, with what `include` asks for.
 * *text is new (free). Errors: ERR_INTERNAL.
 */
int answer_write(const struct rig *rig, const struct eval_result *result, json_t *unmatched,
                 struct answer_include include, char **text, size_t *len, struct err *err);

#endif
