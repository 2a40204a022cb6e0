/*
 * eval: the per-query arithmetic over an immutable rig: own values, the
 * formula steps in order, holding to limits, then the worlds of the nodes
 * the answer needs and the outputs of those it answers
 * (xform_evaluate_worlds).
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

/*
 * What the caller supplied, by slot: an open-addressing table of the
 * slots the inputs set, each with its last input (later ones win) and its
 * value before holding (for `clamped`). A query sets a few slots of a rig
 * of any size; a copy of every slot's own value for them, and another of
 * the values before holding, were 30 MB to touch on a 100,000-bone chain.
 */
struct supplied_slot {
    long slot; /* -1: an empty entry */
    size_t last;
    double prehold;
};
struct supplied {
    struct supplied_slot *entries;
    size_t mask;
};

static struct supplied_slot *supplied_find(const struct supplied *supplied, long slot)
{
    if (supplied == NULL || supplied->entries == NULL)
        return NULL;
    for (size_t at = ((size_t)slot * 0x9E3779B97F4A7C15ull) >> 20 & supplied->mask;;
         at = (at + 1) & supplied->mask) {
        struct supplied_slot *entry = &supplied->entries[at];
        if (entry->slot == slot)
            return entry;
        if (entry->slot < 0)
            return NULL;
    }
}

/* Fills `supplied` from the inputs; -1 when out of memory. */
static int supplied_build(struct supplied *supplied, const struct eval_input *inputs,
                          size_t input_count)
{
    size_t size = 16;
    while (size < input_count * 2)
        size *= 2;
    supplied->entries = malloc(size * sizeof *supplied->entries);
    if (supplied->entries == NULL)
        return -1;
    supplied->mask = size - 1;
    for (size_t at = 0; at < size; at++)
        supplied->entries[at].slot = -1;
    for (size_t i = 0; i < input_count; i++) {
        long slot = inputs[i].slot;
        size_t at = ((size_t)slot * 0x9E3779B97F4A7C15ull) >> 20 & supplied->mask;
        while (supplied->entries[at].slot >= 0 && supplied->entries[at].slot != slot)
            at = (at + 1) & supplied->mask;
        supplied->entries[at].slot = slot;
        supplied->entries[at].last = i;
        supplied->entries[at].prehold = inputs[i].value;
    }
    return 0;
}

/* Runs `steps` over `values` (final values so far); a slot's own value is
 * its base value unless `supplied` (may be NULL) has it, whose entry then
 * gets the slot's value before holding. */
static int run_steps(const struct rig *rig, const struct rig_step *steps, size_t step_count,
                     const struct supplied *supplied, const struct eval_input *inputs,
                     double *values, bool clamp, json_t *warnings, struct err *err)
{
    double operands[FORMULA_MAX_OPERATIONS];
    for (size_t k = 0; k < step_count; k++) {
        const struct rig_step *step = &steps[k];
        struct supplied_slot *given = supplied_find(supplied, (long)step->slot);
        double own = given != NULL ? inputs[given->last].value : rig->base_values[step->slot];
        double sum = own, product = 1.0;
        for (size_t i = step->first; i < step->first + step->count; i++) {
            const struct rig_formula *f = &rig->formulas[i];
            const size_t *slots = rig->inputs + f->first_input;
            for (size_t j = 0; j < f->input_count; j++)
                operands[j] = values[slots[j]];
            double result;
            if (formula_evaluate(rig->ops + f->first_op, f->op_count, operands, &result) != 0) {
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
            v = own;
        }
        if (given != NULL)
            given->prehold = v;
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
    /* The rig's matrix, when the angles are still the ones it was made of. */
    input->orientation_matrix = NULL;
    int32_t kept = rig->nodes[node].orientation;
    if (kept > 0 && xform_same_bits(rig->orientations[kept - 1].degrees, input->orientation, 3))
        input->orientation_matrix = rig->orientations[kept - 1].matrix;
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

/* Whether every one of `values` is finite: an exponent field of all ones
 * is an infinity or a NaN. Integer lanes, no branch per number. */
static bool all_finite(const double *values, size_t count)
{
    uint64_t non_finite = 0;
    for (size_t i = 0; i < count; i++) {
        uint64_t bits;
        memcpy(&bits, &values[i], sizeof bits);
        non_finite |= (((bits >> 52) & 0x7FF) + 1) >> 11;
    }
    return non_finite == 0;
}

/* Whether an output can be printed: its matrix, scale and quaternion. */
static bool output_is_finite(const struct xform_output *r)
{
    return all_finite(r->matrix, 16) && all_finite(r->scale, 9) && all_finite(r->quaternion, 4);
}

/* The same of a world that is not answered: finite rotation, scale and
 * position, and so the matrix and quaternion made of them. */
static bool world_is_finite(const struct xform_world *w)
{
    double product[9];
    xform_mat3_mul(w->rotation, w->scale, product);
    return all_finite(w->rotation, 9) && all_finite(w->scale, 9) && all_finite(product, 9) &&
           all_finite(w->position, 3);
}

int eval_run(const struct rig *rig, const struct eval_input *inputs, size_t input_count, bool clamp,
             bool all_formulas, struct eval_result *out, struct err *err)
{
    size_t slots = rig->slot_count, count = rig->evaluated_count;
    struct supplied supplied = {NULL, 0};
    struct xform_input *xin = malloc((count + 1) * sizeof *xin);
    struct xform_world *worlds = malloc((count + 1) * sizeof *worlds);
    bool *answered = calloc(count + 1, sizeof *answered);
    struct xform_input *scene_in = NULL;
    struct xform_world *scene_worlds = NULL;
    double *scene_values = NULL;
    int rc = -1;
    memset(out, 0, sizeof *out);
    out->values = malloc((slots + 1) * sizeof *out->values);
    /* Written only for the answered nodes and their parents (what answers
     * and pictures read): the rest of a chain's 500 bytes a node stays
     * untouched memory. */
    out->transforms = malloc((count + 1) * sizeof *out->transforms);
    out->position = malloc((rig->node_count + 1) * sizeof *out->position);
    out->clamped = json_array();
    out->warnings = json_array();
    if (xin == NULL || worlds == NULL || answered == NULL || out->values == NULL ||
        out->transforms == NULL || out->position == NULL || out->clamped == NULL ||
        out->warnings == NULL)
        goto nomem;
    if (input_count > 0 && supplied_build(&supplied, inputs, input_count) != 0)
        goto nomem;
    memcpy(out->values, rig->held_values[clamp], slots * sizeof *out->values);
    for (size_t i = 0; i < input_count; i++) {
        long slot = inputs[i].slot;
        out->values[slot] = rig_slot_hold(&rig->slots[slot], inputs[i].value, clamp);
    }
    const struct rig_step *steps = all_formulas ? rig->all_steps : rig->transform_steps;
    size_t step_count = all_formulas ? rig->all_step_count : rig->transform_step_count;
    if (run_steps(rig, steps, step_count, &supplied, inputs, out->values, clamp, out->warnings,
                  err) != 0)
        goto out;
    /* Only what the caller supplied is reported as held, once per slot (at
     * its last key). */
    for (size_t i = 0; i < input_count; i++) {
        long slot = inputs[i].slot;
        const struct supplied_slot *given = supplied_find(&supplied, slot);
        if (given->last == i && given->prehold != out->values[slot] && rig->slots[slot].clamped &&
            clamp &&
            clamped_entry(rig, slot, inputs[i].key, given->prehold, out->values[slot], out->clamped,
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
        xin[k].follows = n->follow >= 0;
        xin[k].follow = n->follow >= 0 ? out->position[n->follow] : -1;
        xin[k].in_place = false;
        xin[k].parent_then = xin[k].self_then = NULL;
        if (n->output) {
            answered[k] = true;
            if (xin[k].parent >= 0)
                answered[xin[k].parent] = true;
        }
    }
    if (rig->any_in_place) {
        /* parent_in_place: where each such node and its parent were at the
         * scene's own values, the node then being on its own. */
        scene_values = malloc((slots + 1) * sizeof *scene_values);
        scene_in = calloc(count + 1, sizeof *scene_in);
        scene_worlds = malloc((count + 1) * sizeof *scene_worlds);
        if (scene_values == NULL || scene_in == NULL || scene_worlds == NULL)
            goto nomem;
        memcpy(scene_values, rig->held_values[clamp], slots * sizeof *scene_values);
        if (run_steps(rig, rig->transform_steps, rig->transform_step_count, NULL, NULL,
                      scene_values, clamp, NULL, err) != 0)
            goto out;
        for (size_t k = 0; k < count; k++) {
            long node = rig->evaluated[k];
            const struct rig_node *n = &rig->nodes[node];
            node_input(rig, node, scene_values, &scene_in[k]);
            scene_in[k].parent = n->parent >= 0 && !n->in_place ? out->position[n->parent] : -1;
            scene_in[k].follows = xin[k].follows;
            scene_in[k].follow = xin[k].follow;
        }
        if (xform_evaluate_worlds(scene_in, scene_worlds, NULL, NULL, count) != 0)
            goto conform_cycle;
        for (size_t k = 0; k < count; k++) {
            const struct rig_node *n = &rig->nodes[rig->evaluated[k]];
            if (!n->in_place)
                continue;
            xin[k].in_place = true;
            xin[k].parent_then = &scene_worlds[out->position[n->parent]];
            xin[k].self_then = &scene_worlds[k];
        }
    }
    if (xform_evaluate_worlds(xin, worlds, answered, out->transforms, count) != 0)
        goto conform_cycle;
    /* Finite inputs can still overflow (1e308 * 2); an answer with inf or
     * NaN in it would be invalid JSON, so say which node broke instead. */
    for (size_t k = 0; k < count; k++) {
        bool finite =
            answered[k] ? output_is_finite(&out->transforms[k]) : world_is_finite(&worlds[k]);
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
    free(supplied.entries);
    free(xin);
    free(worlds);
    free(answered);
    free(scene_in);
    free(scene_worlds);
    free(scene_values);
    return rc;
}
