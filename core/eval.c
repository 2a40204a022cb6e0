/*
 * eval: the per-query arithmetic over an immutable rig: own values, the
 * formula steps in order, holding to limits, then xform_evaluate over the
 * nodes the answer needs.
 */
#include "eval.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dson.h"
#include "formula.h"

void eval_property_path(int slot, char *buffer, size_t size)
{
    if (slot < 0) {
        (void)snprintf(buffer, size, "value");
        return;
    }
    enum dson_property property = dson_slot_property(slot);
    if (property == DSON_GENERAL_SCALE)
        (void)snprintf(buffer, size, "general_scale");
    else
        (void)snprintf(buffer, size, "%s/%s", dson_property_name(property),
                       dson_slot_axis_name(slot));
}

static int warn(json_t *warnings, const char *code, const char *output, struct err *err)
{
    size_t i;
    json_t *seen;
    json_array_foreach(warnings, i, seen)
    {
        if (strcmp(json_string_value(json_object_get(seen, "output")), output) == 0)
            return 0;
    }
    json_t *entry = json_pack("{s:s, s:s}", "code", code, "output", output);
    if (entry == NULL || json_array_append_new(warnings, entry) != 0)
        return err_nomem(err);
    return 0;
}

static int warn_slot(const struct rig *rig, json_t *warnings, size_t slot, struct err *err)
{
    char label[600];
    rig_slot_label(rig, slot, label, sizeof label);
    return warn(warnings, "formula-not-finite", label, err);
}

/* Runs `steps` over `values` (final values so far) with own values `own`;
 * `prehold` (may be NULL) gets each computed slot's value before holding. */
static int run_steps(const struct rig *rig, const struct rig_step *steps, size_t step_count,
                     const double *own, double *values, double *prehold, bool clamp,
                     json_t *warnings, struct err *err)
{
    double inputs[FORMULA_MAX_OPERATIONS];
    for (size_t k = 0; k < step_count; k++) {
        const struct rig_step *step = &steps[k];
        double sum = own[step->slot], product = 1.0;
        for (size_t i = step->first; i < step->first + step->count; i++) {
            const struct rig_formula *f = &rig->formulas[i];
            const size_t *slots = rig->inputs + f->first_input;
            for (size_t j = 0; j < f->input_count; j++)
                inputs[j] = values[slots[j]];
            double result;
            if (formula_evaluate(rig->ops + f->first_op, f->op_count, inputs, &result) != 0) {
                if (warnings != NULL && warn_slot(rig, warnings, step->slot, err) != 0)
                    return -1;
                continue;
            }
            if (f->stage == FORMULA_STAGE_MULT)
                product *= result;
            else
                sum += result;
        }
        double v = sum * product;
        if (!isfinite(v)) {
            if (warnings != NULL && warn_slot(rig, warnings, step->slot, err) != 0)
                return -1;
            v = own[step->slot];
        }
        if (prehold != NULL)
            prehold[step->slot] = v;
        values[step->slot] = rig_slot_hold(&rig->slots[step->slot], v, clamp);
    }
    return 0;
}

static void node_input(const struct rig *rig, long node, const double *values,
                       struct xform_input *input)
{
    const double *v = &values[rig_node_slot(node, 0)];
    for (int axis = 0; axis < 3; axis++) {
        input->center[axis] = v[dson_slot(DSON_CENTER_POINT, axis)];
        input->translation[axis] = v[dson_slot(DSON_TRANSLATION, axis)];
        input->rotation[axis] = v[dson_slot(DSON_ROTATION, axis)];
        input->orientation[axis] = v[dson_slot(DSON_ORIENTATION, axis)];
        input->scale[axis] = v[dson_slot(DSON_SCALE, axis)];
    }
    input->general_scale = v[dson_slot(DSON_GENERAL_SCALE, 0)];
    input->order = rig->nodes[node].order;
    input->inherits_scale = rig->nodes[node].inherits_scale;
}

static int clamped_entry(const struct rig *rig, long slot, const char *key, double requested,
                         double value, json_t *clamped, struct err *err)
{
    size_t node_slots = rig->node_count * DSON_SLOT_COUNT;
    const struct rig_slot *s = &rig->slots[slot];
    char property[48];
    const char *uri;
    if ((size_t)slot < node_slots) {
        uri = rig->nodes[slot / DSON_SLOT_COUNT].uri;
        eval_property_path((int)(slot % DSON_SLOT_COUNT), property, sizeof property);
    } else {
        uri = rig->modifiers[(size_t)slot - node_slots].uri;
        eval_property_path(-1, property, sizeof property);
    }
    json_t *entry = json_pack("{s:s, s:s, s:s, s:f, s:f, s:o, s:o}", "key", key, "uri", uri,
                              "property", property, "requested", requested, "value", value, "min",
                              s->has_min ? json_real(s->min) : json_null(), "max",
                              s->has_max ? json_real(s->max) : json_null());
    if (entry == NULL || json_array_append_new(clamped, entry) != 0)
        return err_nomem(err);
    return 0;
}

void eval_result_free(struct eval_result *result)
{
    if (result == NULL)
        return;
    free(result->values);
    free(result->transforms);
    free(result->position);
    json_decref(result->clamped);
    json_decref(result->warnings);
    memset(result, 0, sizeof *result);
}

int eval_run(const struct rig *rig, const struct eval_input *inputs, size_t input_count, bool clamp,
             bool all_formulas, struct eval_result *out, struct err *err)
{
    size_t slots = rig->slot_count, count = rig->evaluated_count;
    /* The own values are the rig's base values unless the caller supplied
     * some: a copy only then (a 100,000-bone chain's is 15 MB to fault in). */
    double *own_copy = input_count > 0 ? malloc((slots + 1) * sizeof *own_copy) : NULL;
    const double *own = input_count > 0 ? own_copy : rig->base_values;
    double *prehold = NULL;
    struct xform_input *xin = calloc(count + 1, sizeof *xin);
    struct xform_input *scene_in = NULL;
    struct xform_output *scene_out = NULL;
    double *scene_values = NULL;
    uint64_t *seen = NULL;
    bool *last_key = NULL;
    int rc = -1;
    memset(out, 0, sizeof *out);
    out->values = malloc((slots + 1) * sizeof *out->values);
    out->transforms = calloc(count + 1, sizeof *out->transforms);
    out->position = malloc((rig->node_count + 1) * sizeof *out->position);
    out->clamped = json_array();
    out->warnings = json_array();
    if (own == NULL || xin == NULL || out->values == NULL || out->transforms == NULL ||
        out->position == NULL || out->clamped == NULL || out->warnings == NULL)
        goto nomem;
    if (own_copy != NULL)
        memcpy(own_copy, rig->base_values, slots * sizeof *own_copy);
    memcpy(out->values, rig->held_values[clamp], slots * sizeof *out->values);
    for (size_t i = 0; i < input_count; i++) {
        long slot = inputs[i].slot;
        own_copy[slot] = inputs[i].value;
        out->values[slot] = rig_slot_hold(&rig->slots[slot], own[slot], clamp);
    }
    if (input_count > 0) {
        prehold = malloc((slots + 1) * sizeof *prehold);
        if (prehold == NULL)
            goto nomem;
        memcpy(prehold, own, slots * sizeof *prehold);
    }
    const struct rig_step *steps = all_formulas ? rig->all_steps : rig->transform_steps;
    size_t step_count = all_formulas ? rig->all_step_count : rig->transform_step_count;
    if (run_steps(rig, steps, step_count, own, out->values, prehold, clamp, out->warnings, err) !=
        0)
        goto out;
    /* Only what the caller supplied is reported as held, once per slot (at
     * its last key). The last keys are found walking backwards over a set
     * of the slots seen: a 500-key pose compared pairwise cost more than
     * the rest of the query. */
    if (input_count > 0) {
        size_t words = slots / 64 + 1;
        seen = calloc(words, sizeof *seen);
        last_key = malloc(input_count * sizeof *last_key);
        if (seen == NULL || last_key == NULL)
            goto nomem;
        for (size_t i = input_count; i-- > 0;) {
            size_t slot = (size_t)inputs[i].slot;
            uint64_t bit = 1ull << (slot % 64);
            last_key[i] = (seen[slot / 64] & bit) == 0;
            seen[slot / 64] |= bit;
        }
    }
    for (size_t i = 0; i < input_count; i++) {
        long slot = inputs[i].slot;
        bool last = last_key[i];
        if (last && prehold[slot] != out->values[slot] && rig->slots[slot].clamped && clamp &&
            clamped_entry(rig, slot, inputs[i].key, prehold[slot], out->values[slot], out->clamped,
                          err) != 0)
            goto out;
    }
    for (size_t i = 0; i < rig->node_count; i++)
        out->position[i] = -1;
    for (size_t k = 0; k < count; k++)
        out->position[rig->evaluated[k]] = (long)k;
    for (size_t k = 0; k < count; k++) {
        long node = rig->evaluated[k];
        const struct rig_node *n = &rig->nodes[node];
        node_input(rig, node, out->values, &xin[k]);
        xin[k].parent = n->parent >= 0 ? out->position[n->parent] : -1;
        if (n->follow >= 0) {
            xin[k].follows = true;
            xin[k].follow = out->position[n->follow];
        }
    }
    if (rig->any_in_place) {
        /* parent_in_place: where each such node and its parent were at the
         * scene's own values, the node then being on its own. */
        scene_values = malloc((slots + 1) * sizeof *scene_values);
        scene_in = calloc(count + 1, sizeof *scene_in);
        scene_out = calloc(count + 1, sizeof *scene_out);
        if (scene_values == NULL || scene_in == NULL || scene_out == NULL)
            goto nomem;
        memcpy(scene_values, rig->held_values[clamp], slots * sizeof *scene_values);
        if (run_steps(rig, rig->transform_steps, rig->transform_step_count, rig->base_values,
                      scene_values, NULL, clamp, NULL, err) != 0)
            goto out;
        for (size_t k = 0; k < count; k++) {
            long node = rig->evaluated[k];
            const struct rig_node *n = &rig->nodes[node];
            node_input(rig, node, scene_values, &scene_in[k]);
            scene_in[k].parent = n->parent >= 0 && !n->in_place ? out->position[n->parent] : -1;
            scene_in[k].follows = xin[k].follows;
            scene_in[k].follow = xin[k].follow;
        }
        if (xform_evaluate(scene_in, scene_out, count) != 0)
            goto conform_cycle;
        for (size_t k = 0; k < count; k++) {
            const struct rig_node *n = &rig->nodes[rig->evaluated[k]];
            if (!n->in_place)
                continue;
            xin[k].in_place = true;
            xin[k].parent_then = &scene_out[out->position[n->parent]];
            xin[k].self_then = &scene_out[k];
        }
    }
    if (xform_evaluate(xin, out->transforms, count) != 0)
        goto conform_cycle;
    /* Finite inputs can still overflow (1e308 * 2); an answer with inf or
     * NaN in it would be invalid JSON, so say which node broke instead. */
    for (size_t k = 0; k < count; k++) {
        const struct xform_output *r = &out->transforms[k];
        bool finite = true;
        for (int i = 0; i < 16; i++)
            finite = finite && isfinite(r->matrix[i]);
        for (int i = 0; i < 9; i++)
            finite = finite && isfinite(r->scale[i]);
        for (int i = 0; i < 4; i++)
            finite = finite && isfinite(r->quaternion[i]);
        if (!finite) {
            const char *uri = rig->nodes[rig->evaluated[k]].uri;
            err_set(err, ERR_UNPROCESSABLE, "non-finite-result",
                    "the transform of %.300s overflows (a channel value is too large)", uri);
            err_set_field(err, uri);
            goto out;
        }
    }
    rc = 0;
    goto out;
conform_cycle:
    err_set(err, ERR_UNPROCESSABLE, "conform-cycle",
            "followers and their targets depend on each other");
    goto out;
nomem:
    err_nomem(err);
out:
    free(own_copy);
    free(prehold);
    free(xin);
    free(scene_in);
    free(scene_out);
    free(scene_values);
    free(seen);
    free(last_key);
    return rc;
}
