/*
 * answer: a growing text buffer and the few JSON shapes of an answer.
 * Numbers are formatted as jansson formats reals (17 significant digits,
 * ".0" kept on whole numbers), so that answers read the same as the rest of
 * the API's.
 */
#include "answer.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "decimal.h"
#include "dson.h"
#include "json_text.h"

struct text {
    char *data;
    size_t len, capacity;
    bool failed;
};

static bool reserve(struct text *t, size_t more)
{
    if (t->failed)
        return false;
    if (t->len + more + 1 <= t->capacity)
        return true;
    size_t capacity = t->capacity == 0 ? 4096 : t->capacity;
    while (capacity < t->len + more + 1)
        capacity *= 2;
    char *bigger = realloc(t->data, capacity);
    if (bigger == NULL) {
        t->failed = true;
        return false;
    }
    t->data = bigger;
    t->capacity = capacity;
    return true;
}

static void put(struct text *t, const char *s, size_t n)
{
    if (!reserve(t, n))
        return;
    memcpy(t->data + t->len, s, n);
    t->len += n;
    t->data[t->len] = '\0';
}

#define PUT_LITERAL(t, s) put((t), (s), sizeof(s) - 1)

/* A whole number (generations: no printf per file). */
static void put_integer(struct text *t, long long value)
{
    char digits[JSON_TEXT_INTEGER_MAX];
    put(t, digits, json_text_integer(value, digits));
}

static void put_string(struct text *t, const char *s)
{
    static const char hex[] = "0123456789abcdef";
    if (s == NULL) {
        PUT_LITERAL(t, "null");
        return;
    }
    size_t n = strlen(s);
    if (!reserve(t, n * 6 + 2))
        return;
    char *out = t->data + t->len;
    *out++ = '"';
    for (const unsigned char *p = (const unsigned char *)s; *p; p++) {
        unsigned char c = *p;
        if (c >= 0x20 && c != '"' && c != '\\') {
            *out++ = (char)c;
        } else if (c == '"' || c == '\\') {
            *out++ = '\\';
            *out++ = (char)c;
        } else {
            const char *named = c == '\n'   ? "\\n"
                                : c == '\t' ? "\\t"
                                : c == '\r' ? "\\r"
                                : c == '\b' ? "\\b"
                                : c == '\f' ? "\\f"
                                            : NULL;
            if (named != NULL) {
                *out++ = named[0];
                *out++ = named[1];
            } else {
                memcpy(out, "\\u00", 4);
                out[4] = hex[c >> 4];
                out[5] = hex[c & 15];
                out += 6;
            }
        }
    }
    *out++ = '"';
    t->len = (size_t)(out - t->data);
    t->data[t->len] = '\0';
}

static void put_number(struct text *t, double v)
{
    if (!reserve(t, DECIMAL_MAX))
        return;
    t->len += decimal_format(v, t->data + t->len);
}

/* [v, v, ...], formatted straight into the buffer. */
static void put_numbers(struct text *t, const double *values, size_t count)
{
    if (!reserve(t, count * (DECIMAL_MAX + 1) + 2))
        return;
    char *out = t->data + t->len;
    *out++ = '[';
    out += decimal_format_list(values, count, out);
    *out++ = ']';
    *out = '\0';
    t->len = (size_t)(out - t->data);
}

static void put_key(struct text *t, const char *key)
{
    put_string(t, key);
    PUT_LITERAL(t, ":");
}

static void put_json(struct text *t, json_t *value)
{
    if (json_is_array(value) && json_array_size(value) == 0) {
        PUT_LITERAL(t, "[]");
        return;
    }
    char *dumped = json_dumps(value, JSON_COMPACT | JSON_REAL_PRECISION(17) | JSON_ENCODE_ANY);
    if (dumped == NULL) {
        t->failed = true;
        return;
    }
    put(t, dumped, strlen(dumped));
    free(dumped);
}

static void put_values(struct text *t, const double *v)
{
    static const enum dson_property properties[] = {DSON_CENTER_POINT, DSON_END_POINT,
                                                    DSON_ORIENTATION,  DSON_ROTATION,
                                                    DSON_TRANSLATION,  DSON_SCALE};
    PUT_LITERAL(t, "{");
    for (size_t p = 0; p < sizeof properties / sizeof properties[0]; p++) {
        double axes[3];
        for (int axis = 0; axis < 3; axis++)
            axes[axis] = v[dson_slot(properties[p], axis)];
        put_key(t, dson_property_name(properties[p]));
        put_numbers(t, axes, 3);
        PUT_LITERAL(t, ",");
    }
    put_key(t, "general_scale");
    put_number(t, v[dson_slot(DSON_GENERAL_SCALE, 0)]);
    PUT_LITERAL(t, "}");
}

/* Where a run of numbers sits in the text: offsets, not pointers, as the
 * text may move as it grows. */
struct span {
    size_t offset, len;
};

/*
 * Where a written node's numbers sit: a child whose world turn and scale
 * are its parent's to the bit (every unposed bone below a posed one)
 * copies their text instead of formatting them again.
 */
struct written {
    struct span linear;   /* the matrix's first 12 numbers */
    struct span rotation; /* the quaternion's 4 */
    struct span scale;    /* the scale's 9 */
    bool set;
};

/* `count` values at `out`, copied from the text at `same` when it is not
 * NULL (the same numbers written before), else formatted; `here` gets where
 * they went. Returns the end. */
static char *put_run(const struct text *t, char *out, const double *values, size_t count,
                     const struct span *same, struct span *here)
{
    here->offset = (size_t)(out - t->data);
    if (same != NULL) {
        memcpy(out, t->data + same->offset, same->len);
        out += same->len;
    } else {
        out += decimal_format_list(values, count, out);
    }
    here->len = (size_t)(out - t->data) - here->offset;
    return out;
}

#define LITERAL_AT(out, s) (memcpy((out), (s), sizeof(s) - 1), (out) + sizeof(s) - 1)

static void put_node(struct text *t, const struct rig *rig, const struct eval_result *result,
                     long index, struct answer_include include, struct written *written)
{
    const struct rig_node *n = &rig->nodes[index];
    long at = result->position[index];
    const struct xform_output *r = &result->transforms[at];
    double scale_columns[9];
    for (int c = 0; c < 3; c++)
        for (int row = 0; row < 3; row++)
            scale_columns[c * 3 + row] = r->scale[row * 3 + c];
    /* The parent's text, when its numbers are ours. */
    const struct written *same = NULL;
    if (written != NULL && n->parent >= 0 && result->position[n->parent] >= 0) {
        long parent_at = result->position[n->parent];
        const struct xform_output *p = &result->transforms[parent_at];
        if (written[parent_at].set && xform_same_bits(p->matrix, r->matrix, 12) &&
            xform_same_bits(p->quaternion, r->quaternion, 4) &&
            xform_same_bits(p->scale, r->scale, 9))
            same = &written[parent_at];
    }
    PUT_LITERAL(t, "{");
    if (n->head != NULL) {
        put(t, n->head, n->head_len);
    } else {
        PUT_LITERAL(t, "\"uri\":");
        put_string(t, n->uri);
        PUT_LITERAL(t, ",\"id\":");
        put_string(t, n->id);
        PUT_LITERAL(t, ",\"name\":");
        put_string(t, n->name);
        PUT_LITERAL(t, ",\"type\":");
        put_string(t, n->type);
        PUT_LITERAL(t, ",\"parent\":");
        put_string(t, n->parent >= 0 ? rig->nodes[n->parent].uri : NULL);
    }
    /* The numbers, in one piece. The position is the matrix's translation
     * column (its 13th to 15th numbers): the matrix is written in three
     * runs so that the middle one's text can be copied rather than
     * formatted again. */
    if (!reserve(t, 32 * (DECIMAL_MAX + 1) + 128))
        return;
    char *out = t->data + t->len;
    struct written here = {.set = true};
    struct span translation;
    out = LITERAL_AT(out, ",\"matrix\":[");
    out = put_run(t, out, r->matrix, 12, same != NULL ? &same->linear : NULL, &here.linear);
    *out++ = ',';
    out = put_run(t, out, r->matrix + 12, 3, NULL, &translation);
    *out++ = ',';
    out += decimal_format_list(r->matrix + 15, 1, out);
    out = LITERAL_AT(out, "],\"position\":[");
    bool at_translation = r->position[0] == r->matrix[12] && r->position[1] == r->matrix[13] &&
                          r->position[2] == r->matrix[14];
    struct span position;
    out = put_run(t, out, r->position, 3, at_translation ? &translation : NULL, &position);
    out = LITERAL_AT(out, "],\"rotation\":[");
    out = put_run(t, out, r->quaternion, 4, same != NULL ? &same->rotation : NULL, &here.rotation);
    out = LITERAL_AT(out, "],\"scale\":[");
    out = put_run(t, out, scale_columns, 9, same != NULL ? &same->scale : NULL, &here.scale);
    *out++ = ']';
    *out = '\0';
    t->len = (size_t)(out - t->data);
    if (written != NULL)
        written[at] = here;
    if (n->is_instance) {
        PUT_LITERAL(t, ",");
        put_key(t, "definition");
        put_string(t, n->definition_uri);
        PUT_LITERAL(t, ",");
        put_key(t, "stand_in");
        if (n->stand_in)
            PUT_LITERAL(t, "true");
        else
            PUT_LITERAL(t, "false");
    }
    if (include.local) {
        long parent = n->parent >= 0 ? result->position[n->parent] : -1;
        double local[16];
        xform_local_matrix(parent >= 0 ? &result->transforms[parent] : NULL, r, local);
        PUT_LITERAL(t, ",");
        put_key(t, "local_matrix");
        put_numbers(t, local, 16);
    }
    if (include.values) {
        PUT_LITERAL(t, ",");
        put_key(t, "values");
        put_values(t, &result->values[rig_node_slot(index, 0)]);
    }
    PUT_LITERAL(t, "}");
}

static void put_strings(struct text *t, char *const *items, size_t count)
{
    PUT_LITERAL(t, "[");
    for (size_t i = 0; i < count; i++) {
        if (i > 0)
            PUT_LITERAL(t, ",");
        put_string(t, items[i]);
    }
    PUT_LITERAL(t, "]");
}

int answer_write(const struct rig *rig, const struct eval_result *result, json_t *unmatched,
                 struct answer_include include, char **out, size_t *len, struct err *err)
{
    bool values = include.values;
    struct text t = {0};
    /* Where each node's numbers went. Without it (out of memory) every
     * node's numbers are formatted: the same text. */
    struct written *written = calloc(rig->evaluated_count + 1, sizeof *written);
    /* Room for the usual answer at once: growing by doubling would copy
     * the whole text several times over. */
    size_t heads = 0;
    for (size_t k = 0; k < rig->evaluated_count; k++)
        heads += rig->nodes[rig->evaluated[k]].head_len;
    reserve(&t, heads + rig->evaluated_count * (values ? 1400 : 640) + 4096);
    PUT_LITERAL(&t, "{\"nodes\":[");
    bool first = true;
    for (size_t k = 0; k < rig->evaluated_count; k++) {
        long index = rig->evaluated[k];
        if (!rig->nodes[index].output)
            continue;
        if (!first)
            PUT_LITERAL(&t, ",");
        first = false;
        put_node(&t, rig, result, index, include, written);
    }
    PUT_LITERAL(&t, "],");
    put_key(&t, "clamped");
    put_json(&t, result->clamped);
    PUT_LITERAL(&t, ",");
    put_key(&t, "unmatched");
    put_json(&t, unmatched);
    PUT_LITERAL(&t, ",");
    put_key(&t, "files");
    PUT_LITERAL(&t, "[");
    for (size_t i = 0; i < rig->file_count; i++) {
        if (i > 0)
            PUT_LITERAL(&t, ",");
        PUT_LITERAL(&t, "{");
        put_key(&t, "uri");
        put_string(&t, rig->files[i].uri);
        PUT_LITERAL(&t, ",");
        put_key(&t, "sha256");
        put_string(&t, rig->files[i].sha256);
        PUT_LITERAL(&t, ",");
        put_key(&t, "generation");
        put_integer(&t, rig->files[i].generation);
        PUT_LITERAL(&t, "}");
    }
    PUT_LITERAL(&t, "],");
    put_key(&t, "unresolved");
    put_strings(&t, rig->unresolved, rig->unresolved_count);
    PUT_LITERAL(&t, ",");
    put_key(&t, "warnings");
    PUT_LITERAL(&t, "[");
    for (size_t i = 0; i < rig->cycle_count; i++) {
        if (i > 0)
            PUT_LITERAL(&t, ",");
        PUT_LITERAL(&t, "{\"code\":\"formula-cycle\",\"output\":");
        put_string(&t, rig->cycle_outputs[i]);
        PUT_LITERAL(&t, "}");
    }
    size_t i;
    json_t *warning;
    json_array_foreach(result->warnings, i, warning)
    {
        if (rig->cycle_count > 0 || i > 0)
            PUT_LITERAL(&t, ",");
        put_json(&t, warning);
    }
    PUT_LITERAL(&t, "]");
    if (values) {
        PUT_LITERAL(&t, ",");
        put_key(&t, "modifiers");
        PUT_LITERAL(&t, "[");
        bool any = false;
        for (size_t m = 0; m < rig->modifier_count; m++) {
            const struct rig_modifier *modifier = &rig->modifiers[m];
            size_t slot = modifier->slot;
            /* An alias shows what it reads: its target's value. */
            for (int hops = 0; rig_slot_alias(&rig->slots[slot]) >= 0 && hops < 64; hops++)
                slot = (size_t)rig_slot_alias(&rig->slots[slot]);
            double v = result->values[slot];
            if (v == 0.0)
                continue;
            if (any)
                PUT_LITERAL(&t, ",");
            any = true;
            PUT_LITERAL(&t, "{");
            put_key(&t, "uri");
            put_string(&t, modifier->uri);
            PUT_LITERAL(&t, ",");
            put_key(&t, "name");
            put_string(&t, modifier->name);
            PUT_LITERAL(&t, ",");
            put_key(&t, "figure");
            put_string(&t, rig->nodes[modifier->figure].uri);
            PUT_LITERAL(&t, ",");
            put_key(&t, "value");
            put_number(&t, v);
            PUT_LITERAL(&t, "}");
        }
        PUT_LITERAL(&t, "]");
    }
    PUT_LITERAL(&t, "}\n");
    free(written);
    if (t.failed) {
        free(t.data);
        return err_nomem(err);
    }
    *out = t.data;
    *len = t.len;
    return 0;
}
