/*
 * eval: channel values → formulas → world transforms, against a rig.
 *
 * The final value of a slot with own value v (its base, or the pose's or
 * the request's value that replaced it) is (v + Σ sum-stage results) ×
 * Π mult-stage results, then held to [min, max] when the channel is clamped
 * and clamping is on; a bool channel is then 0 or 1, an int one a whole
 * number. Formulas run in the rig's dependency order and read final values;
 * the transform pass then reads the final values of all 19 channels of
 * each evaluated node. Nothing here touches the cache.
 */
#ifndef DSOND_EVAL_H
#define DSOND_EVAL_H

#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>

#include "err.h"
#include "rig.h"
#include "xform.h"

/* A value a caller supplies for one slot. */
struct eval_input {
    long slot;
    double value;
    const char *key; /* the channel key as written (borrowed), for `clamped` */
};

struct eval_result {
    double *values;                  /* final value of every slot */
    struct xform_output *transforms; /* one per rig->evaluated entry, in that order; written
                                        for the answered nodes (rig_node.output) and their
                                        parents only */
    long *position;                  /* node index → index into transforms, or -1 */
    json_t *clamped;                 /* [{key, uri, property, requested, value, min, max}] */
    json_t *warnings;                /* [{code: "formula-not-finite", output}] */
};

/*
 * Evaluates `rig` with `inputs` (later entries for one slot win) into *out
 * (release with eval_result_free, also after a failure). With
 * `all_formulas`, every formula runs (for reporting every dial's value);
 * otherwise only those the evaluated nodes' transforms depend on.
 * Errors: ERR_UNPROCESSABLE "non-finite-result" (field = the node's URI)
 * when a transform overflows, "conform-cycle"; ERR_INTERNAL.
 */
int eval_run(const struct rig *rig, const struct eval_input *inputs, size_t input_count, bool clamp,
             bool all_formulas, struct eval_result *out, struct err *err);

/* Releases what eval_run filled and zeroes it. Accepts NULL. */
void eval_result_free(struct eval_result *result);

/* The property path of node slot `slot` ("rotation/x", "general_scale"), or
 * "value" for CHANNEL_KEY_VALUE-style modifier slots (slot < 0). Never NULL. */
void eval_property_path(int slot, char *buffer, size_t size);

#endif
