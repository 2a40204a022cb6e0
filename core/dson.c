/*
 * dson: reading and validating a DSON document: its node_library, its
 * modifier_library and their formulas, its scene (node and modifier
 * instances, animations), from a parsed tree or as the stream's records.
 */
#include "dson.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "anim.h"
#include "json_text.h"
#include "spill.h"
#include "stop.h"
#include "uri.h"

static const char *const property_names[DSON_PROPERTY_COUNT] = {
    "center_point", "end_point", "orientation", "rotation", "translation", "scale", "general_scale",
};

enum dson_property dson_slot_property(int slot)
{
    return slot >= 18 ? DSON_GENERAL_SCALE : (enum dson_property)(slot / 3);
}

int dson_slot_axis(int slot)
{
    return slot >= 18 ? 0 : slot % 3;
}

const char *dson_property_name(enum dson_property property)
{
    if ((int)property < 0 || property >= DSON_PROPERTY_COUNT)
        return "?";
    return property_names[property];
}

const char *dson_slot_axis_name(int slot)
{
    static const char *const axes[] = {"x", "y", "z"};
    return slot >= 18 ? "general" : axes[slot % 3];
}

int dson_property_parse(const char *name, enum dson_property *out)
{
    for (int i = 0; i < DSON_PROPERTY_COUNT; i++) {
        if (strcmp(name, property_names[i]) == 0) {
            *out = (enum dson_property)i;
            return 0;
        }
    }
    return -1;
}

double dson_property_default(enum dson_property property)
{
    return property == DSON_SCALE || property == DSON_GENERAL_SCALE ? 1.0 : 0.0;
}

bool dson_default_inherits_scale(const char *type, const char *parent_type)
{
    /* The spec: true, except a bone whose parent is a bone. */
    return !(type != NULL && parent_type != NULL && strcmp(type, "bone") == 0 &&
             strcmp(parent_type, "bone") == 0);
}

double dson_channel_base(const struct dson_channel *channel, enum dson_property property)
{
    if (channel->has_current_value)
        return channel->current_value;
    if (channel->has_value)
        return channel->value;
    return dson_property_default(property);
}

void dson_ref_free(struct dson_ref *ref)
{
    if (ref == NULL)
        return;
    free(ref->path);
    free(ref->key);
    free(ref->id);
    memset(ref, 0, sizeof *ref);
}

void dson_node_free(struct dson_node *node)
{
    if (node == NULL)
        return;
    free(node->id);
    free(node->name);
    free(node->type);
    free(node->label);
    free(node->source);
    free(node->parent);
    free(node->extra);
    for (int i = 0; i < DSON_SLOT_COUNT; i++)
        free(node->channels[i].raw);
    dson_ref_free(&node->parent_ref);
    dson_ref_free(&node->source_ref);
    memset(node, 0, sizeof *node);
}

void dson_animation_free(struct dson_animation *animation)
{
    if (animation == NULL)
        return;
    free(animation->url);
    free(animation->keys);
    memset(animation, 0, sizeof *animation);
}

void dson_instance_free(struct dson_instance *instance)
{
    if (instance == NULL)
        return;
    free(instance->id);
    free(instance->name);
    free(instance->label);
    free(instance->url);
    dson_ref_free(&instance->url_ref);
    free(instance->parent);
    free(instance->parent_id);
    free(instance->conform_target);
    free(instance->rotation_order);
    free(instance->preview);
    free(instance->type);
    free(instance->channels);
    memset(instance, 0, sizeof *instance);
}

void dson_modifier_free(struct dson_modifier *modifier)
{
    if (modifier == NULL)
        return;
    free(modifier->id);
    free(modifier->url);
    free(modifier->parent);
    free(modifier->raw);
    memset(modifier, 0, sizeof *modifier);
}

void dson_modifier_def_free(struct dson_modifier_def *modifier)
{
    if (modifier == NULL)
        return;
    free(modifier->id);
    free(modifier->name);
    free(modifier->label);
    free(modifier->parent);
    dson_ref_free(&modifier->parent_ref);
    free(modifier->channel_id);
    free(modifier->type);
    free(modifier->target_channel);
    formula_url_free(&modifier->target);
    free(modifier->region);
    free(modifier->group);
    memset(modifier, 0, sizeof *modifier);
}

void dson_formula_free(struct dson_formula *formula)
{
    if (formula == NULL)
        return;
    free(formula->owner_id);
    json_decref(formula->object);
    free(formula->output);
    free(formula->operations);
    formula_free(&formula->formula);
    memset(formula, 0, sizeof *formula);
}

void dson_file_free(struct dson_file *file)
{
    if (file == NULL)
        return;
    for (size_t i = 0; i < file->formula_count; i++)
        dson_formula_free(&file->formulas[i]);
    free(file->formulas);
    for (size_t i = 0; i < file->modifier_def_count; i++)
        dson_modifier_def_free(&file->modifier_defs[i]);
    free(file->modifier_defs);
    for (size_t i = 0; i < file->animation_count; i++)
        dson_animation_free(&file->animations[i]);
    free(file->animations);
    for (size_t i = 0; i < file->instance_count; i++)
        dson_instance_free(&file->instances[i]);
    free(file->instances);
    for (size_t i = 0; i < file->modifier_count; i++)
        dson_modifier_free(&file->modifiers[i]);
    free(file->modifiers);
    for (size_t i = 0; i < file->node_count; i++)
        dson_node_free(&file->nodes[i]);
    free(file->nodes);
    free(file->file_version);
    free(file->asset_id);
    free(file->asset_type);
    spill_free(file->spill);
    memset(file, 0, sizeof *file);
}

/* ---- Node texts that wait in the spill ---------------------------------- */

/* A spilled node's record: for each channel slot, then for extra, a
 * uint32_t size (0 for NULL, else the length with its NUL) and the bytes. */
enum { TEXT_COUNT = DSON_SLOT_COUNT + 1 };

static const char *text_of(const struct dson_node *node, int i)
{
    return i < DSON_SLOT_COUNT ? node->channels[i].raw : node->extra;
}

static size_t texts_size(const struct dson_node *node)
{
    size_t size = 0;
    for (int i = 0; i < TEXT_COUNT; i++) {
        const char *text = text_of(node, i);
        size += sizeof(uint32_t) + (text != NULL ? strlen(text) + 1 : 0);
    }
    return size;
}

int dson_node_texts(const struct dson_file *file, const struct dson_node *node,
                    struct dson_node_texts *out, struct err *err)
{
    memset(out, 0, sizeof *out);
    if (node->spilled_len == 0) {
        for (int i = 0; i < DSON_SLOT_COUNT; i++)
            out->raw[i] = node->channels[i].raw;
        out->extra = node->extra;
        return 0;
    }
    out->buffer = malloc(node->spilled_len);
    if (out->buffer == NULL)
        return err_nomem(err);
    if (spill_read(file->spill, node->spilled_at, out->buffer, node->spilled_len, err) != 0)
        goto fail;
    size_t at = 0;
    for (int i = 0; i < TEXT_COUNT; i++) {
        uint32_t size;
        if (at + sizeof size > node->spilled_len)
            goto corrupt;
        memcpy(&size, out->buffer + at, sizeof size);
        at += sizeof size;
        if (size > node->spilled_len - at || (size > 0 && out->buffer[at + size - 1] != '\0'))
            goto corrupt;
        const char *text = size > 0 ? out->buffer + at : NULL;
        if (i < DSON_SLOT_COUNT)
            out->raw[i] = text;
        else
            out->extra = text;
        at += size;
    }
    return 0;
corrupt:
    err_set(err, ERR_INTERNAL, "spill-failed",
            "a record of the ingest's temporary file is damaged");
fail:
    dson_node_texts_free(out);
    return -1;
}

void dson_node_texts_free(struct dson_node_texts *texts)
{
    free(texts->buffer);
    memset(texts, 0, sizeof *texts);
}

/*
 * Moves the node's texts to the file's spill. Returns 0 whether or not it
 * could (a spill that fails leaves them in memory, as before there was
 * one), -1 only when out of memory.
 */
static int spill_node(struct dson_file *file, struct dson_node *node, char **record,
                      size_t *record_cap, struct err *err)
{
    if (file->spill == NULL && (file->spill = spill_new()) == NULL)
        return err_nomem(err);
    size_t size = texts_size(node);
    if (size > *record_cap) {
        char *bigger = realloc(*record, size);
        if (bigger == NULL)
            return err_nomem(err);
        *record = bigger;
        *record_cap = size;
    }
    size_t at = 0;
    for (int i = 0; i < TEXT_COUNT; i++) {
        const char *text = text_of(node, i);
        size_t len = text != NULL ? strlen(text) + 1 : 0;
        uint32_t stored = (uint32_t)len;
        memcpy(*record + at, &stored, sizeof stored);
        at += sizeof stored;
        if (len > 0)
            memcpy(*record + at, text, len);
        at += len;
    }
    struct err spill_err;
    err_init(&spill_err);
    long long where = 0;
    int rc = spill_append(file->spill, *record, size, &where, &spill_err);
    bool nomem =
        rc != 0 && spill_err.kind == ERR_INTERNAL && strcmp(spill_err.code, "out-of-memory") == 0;
    err_free(&spill_err);
    if (nomem)
        return err_nomem(err);
    if (rc != 0)
        return 0;
    for (int i = 0; i < DSON_SLOT_COUNT; i++) {
        free(node->channels[i].raw);
        node->channels[i].raw = NULL;
    }
    free(node->extra);
    node->extra = NULL;
    node->spilled_at = where;
    node->spilled_len = size;
    return 0;
}

bool dson_each_ref_key(const struct dson_file *doc, unsigned fields,
                       bool (*each)(void *context, const char *key), void *context)
{
    const char *key;
    if (fields & (DSON_REF_NODE_PARENT | DSON_REF_NODE_SOURCE))
        for (size_t i = 0; i < doc->node_count; i++) {
            if ((fields & DSON_REF_NODE_PARENT) && (key = doc->nodes[i].parent_ref.key) != NULL &&
                each(context, key))
                return true;
            if ((fields & DSON_REF_NODE_SOURCE) && (key = doc->nodes[i].source_ref.key) != NULL &&
                each(context, key))
                return true;
        }
    if (fields & DSON_REF_MODIFIER_PARENT)
        for (size_t i = 0; i < doc->modifier_def_count; i++)
            if ((key = doc->modifier_defs[i].parent_ref.key) != NULL && each(context, key))
                return true;
    if (fields & DSON_REF_FORMULA_OUTPUT)
        for (size_t i = 0; i < doc->formula_count; i++)
            if ((key = doc->formulas[i].formula.output.key) != NULL && each(context, key))
                return true;
    if (fields & DSON_REF_INSTANCE_URL)
        for (size_t i = 0; i < doc->instance_count; i++)
            if ((key = doc->instances[i].url_ref.key) != NULL && each(context, key))
                return true;
    return false;
}

long dson_find_node(const struct dson_file *file, const char *id)
{
    for (size_t i = 0; i < file->node_count; i++)
        if (strcmp(file->nodes[i].id, id) == 0)
            return (long)i;
    return -1;
}

long dson_find_modifier_def(const struct dson_file *file, const char *id)
{
    for (size_t i = 0; i < file->modifier_def_count; i++)
        if (strcmp(file->modifier_defs[i].id, id) == 0)
            return (long)i;
    return -1;
}

static int wrong_type(struct err *err, const char *pointer, const char *expected)
{
    err_set(err, ERR_UNPROCESSABLE, "invalid-field-type", "%s must be %s", pointer, expected);
    err_set_field(err, pointer);
    return -1;
}

/* Copies an optional string member; absent and JSON null leave *out NULL. */
static int optional_string(json_t *object, const char *key, const char *pointer_prefix, char **out,
                           struct err *err)
{
    json_t *value = json_object_get(object, key);
    char pointer[256];
    if (value == NULL || json_is_null(value))
        return 0;
    if (!json_is_string(value)) {
        (void)snprintf(pointer, sizeof pointer, "%s/%s", pointer_prefix, key);
        return wrong_type(err, pointer, "a string");
    }
    *out = strdup(json_string_value(value));
    return *out == NULL ? err_nomem(err) : 0;
}

static int optional_number(json_t *object, const char *key, const char *pointer_prefix,
                           bool *present, double *out, struct err *err)
{
    json_t *value = json_object_get(object, key);
    char pointer[300];
    if (value == NULL || json_is_null(value))
        return 0;
    if (!json_is_number(value)) {
        (void)snprintf(pointer, sizeof pointer, "%s/%s", pointer_prefix, key);
        return wrong_type(err, pointer, "a number");
    }
    *present = true;
    *out = json_number_value(value);
    return 0;
}

static int optional_bool(json_t *object, const char *key, const char *pointer_prefix, bool *out,
                         struct err *err)
{
    json_t *value = json_object_get(object, key);
    char pointer[300];
    if (value == NULL || json_is_null(value))
        return 0;
    if (!json_is_boolean(value)) {
        (void)snprintf(pointer, sizeof pointer, "%s/%s", pointer_prefix, key);
        return wrong_type(err, pointer, "true or false");
    }
    *out = json_is_true(value);
    return 0;
}

/* The text the cache keeps of a value as written (NULL when out of memory):
 * json_text's, or json_dumps's for what json_text does not write. */
static char *kept_text(const json_t *value)
{
    char *text = json_text_compact(value);
    return text != NULL ? text : json_dumps(value, JSON_COMPACT);
}

static int read_channel(json_t *object, const char *pointer, struct dson_channel *channel,
                        struct err *err)
{
    if (optional_number(object, "value", pointer, &channel->has_value, &channel->value, err) ||
        optional_number(object, "current_value", pointer, &channel->has_current_value,
                        &channel->current_value, err) ||
        optional_number(object, "min", pointer, &channel->has_min, &channel->min, err) ||
        optional_number(object, "max", pointer, &channel->has_max, &channel->max, err) ||
        optional_bool(object, "clamped", pointer, &channel->clamped, err) ||
        optional_bool(object, "locked", pointer, &channel->locked, err))
        return -1;
    channel->raw = kept_text(object);
    if (channel->raw == NULL)
        return err_nomem(err);
    channel->present = true;
    return 0;
}

static int read_general_scale(json_t *value, const char *node_pointer, struct dson_node *node,
                              struct err *err)
{
    char pointer[280];
    (void)snprintf(pointer, sizeof pointer, "%s/general_scale", node_pointer);
    /* Real files write one channel object; tolerate a one-element array. */
    if (json_is_array(value) && json_array_size(value) == 1) {
        value = json_array_get(value, 0);
        (void)snprintf(pointer, sizeof pointer, "%s/general_scale/0", node_pointer);
    }
    if (!json_is_object(value))
        return wrong_type(err, pointer, "a channel object");
    return read_channel(value, pointer, &node->channels[dson_slot(DSON_GENERAL_SCALE, 0)], err);
}

static int read_vector_property(json_t *value, enum dson_property property,
                                const char *node_pointer, struct dson_node *node, struct err *err)
{
    char pointer[300];
    (void)snprintf(pointer, sizeof pointer, "%s/%s", node_pointer, dson_property_name(property));
    if (!json_is_array(value))
        return wrong_type(err, pointer, "an array of channels");
    size_t index;
    json_t *entry;
    json_array_foreach(value, index, entry)
    {
        char entry_pointer[320];
        (void)snprintf(entry_pointer, sizeof entry_pointer, "%s/%zu", pointer, index);
        if (!json_is_object(entry))
            return wrong_type(err, entry_pointer, "a channel object");
        json_t *id = json_object_get(entry, "id");
        char id_pointer[330];
        (void)snprintf(id_pointer, sizeof id_pointer, "%s/id", entry_pointer);
        if (!json_is_string(id))
            return wrong_type(err, id_pointer, "a string");
        const char *axis_name = json_string_value(id);
        int axis = -1;
        if (strcmp(axis_name, "x") == 0)
            axis = 0;
        else if (strcmp(axis_name, "y") == 0)
            axis = 1;
        else if (strcmp(axis_name, "z") == 0)
            axis = 2;
        if (axis < 0) {
            err_set(err, ERR_UNPROCESSABLE, "invalid-channel",
                    "%s is \"%s\"; transform channels are x, y and z", id_pointer, axis_name);
            err_set_field(err, id_pointer);
            return -1;
        }
        struct dson_channel *channel = &node->channels[dson_slot(property, axis)];
        if (channel->present) {
            err_set(err, ERR_UNPROCESSABLE, "invalid-channel", "%s: channel \"%s\" is given twice",
                    pointer, axis_name);
            err_set_field(err, entry_pointer);
            return -1;
        }
        if (read_channel(entry, entry_pointer, channel, err) != 0)
            return -1;
    }
    return 0;
}

static const char *const node_members_read[] = {
    "id",           "name",      "type",           "label",
    "source",       "parent",    "rotation_order", "inherits_scale",
    "center_point", "end_point", "orientation",    "rotation",
    "translation",  "scale",     "general_scale",  NULL,
};

static bool is_member_read(const char *key)
{
    for (int i = 0; node_members_read[i] != NULL; i++)
        if (strcmp(key, node_members_read[i]) == 0)
            return true;
    return false;
}

static int read_node(json_t *object, size_t index, struct dson_node *node, struct err *err)
{
    char pointer[64];
    (void)snprintf(pointer, sizeof pointer, "/node_library/%zu", index);
    node->ordinal = (long)index;
    node->inherits_scale = -1;
    node->order = XFORM_XYZ;
    if (!json_is_object(object))
        return wrong_type(err, pointer, "a node object");

    json_t *id = json_object_get(object, "id");
    if (!json_is_string(id) || json_string_length(id) == 0) {
        err_set(err, ERR_UNPROCESSABLE, "node-missing-id", "%s has no \"id\" string", pointer);
        err_set_field(err, pointer);
        return -1;
    }
    node->id = strdup(json_string_value(id));
    if (node->id == NULL)
        return err_nomem(err);
    if (optional_string(object, "name", pointer, &node->name, err) ||
        optional_string(object, "type", pointer, &node->type, err) ||
        optional_string(object, "label", pointer, &node->label, err) ||
        optional_string(object, "source", pointer, &node->source, err) ||
        optional_string(object, "parent", pointer, &node->parent, err))
        return -1;
    /* An empty URI is the spec's default for source: no reference at all. */
    if (node->source != NULL && node->source[0] == '\0') {
        free(node->source);
        node->source = NULL;
    }
    if (node->parent != NULL && node->parent[0] == '\0') {
        free(node->parent);
        node->parent = NULL;
    }
    if (node->name == NULL || node->name[0] == '\0') {
        free(node->name);
        node->name = strdup(node->id);
    }
    if (node->type == NULL)
        node->type = strdup("node");
    if (node->name == NULL || node->type == NULL)
        return err_nomem(err);

    char *order = NULL;
    if (optional_string(object, "rotation_order", pointer, &order, err) != 0)
        return -1;
    if (order != NULL && xform_order_parse(order, &node->order) != 0) {
        err_set(err, ERR_UNPROCESSABLE, "unknown-rotation-order",
                "%s/rotation_order is \"%.16s\"; expected one of XYZ XZY YXZ YZX ZXY ZYX", pointer,
                order);
        char field[96];
        (void)snprintf(field, sizeof field, "%s/rotation_order", pointer);
        err_set_field(err, field);
        free(order);
        return -1;
    }
    free(order);

    json_t *inherits = json_object_get(object, "inherits_scale");
    if (inherits != NULL && !json_is_null(inherits)) {
        char field[96];
        (void)snprintf(field, sizeof field, "%s/inherits_scale", pointer);
        if (!json_is_boolean(inherits))
            return wrong_type(err, field, "true or false");
        node->inherits_scale = json_is_true(inherits) ? 1 : 0;
    }

    for (int p = 0; p < DSON_PROPERTY_COUNT; p++) {
        json_t *value = json_object_get(object, property_names[p]);
        if (value == NULL || json_is_null(value))
            continue;
        int rc = p == DSON_GENERAL_SCALE
                     ? read_general_scale(value, pointer, node, err)
                     : read_vector_property(value, (enum dson_property)p, pointer, node, err);
        if (rc != 0)
            return -1;
    }

    json_t *rest = json_object();
    if (rest == NULL)
        return err_nomem(err);
    const char *key;
    json_t *member;
    json_object_foreach(object, key, member)
    {
        if (!is_member_read(key))
            json_object_set(rest, key, member);
    }
    if (json_object_size(rest) > 0) {
        node->extra = kept_text(rest);
        if (node->extra == NULL) {
            json_decref(rest);
            return err_nomem(err);
        }
    }
    json_decref(rest);
    return 0;
}

struct id_entry {
    const char *id;
    size_t index;
};

static int compare_id_entries(const void *a, const void *b)
{
    const struct id_entry *x = a, *y = b;
    int c = strcmp(x->id, y->id);
    if (c != 0)
        return c;
    return x->index < y->index ? -1 : x->index > y->index;
}

/*
 * The first entry (by file position) whose id an earlier entry has: 1 with
 * *first and *second (indexes), 0 when ids are unique, -1 out of memory.
 * Sorting keeps this O(n log n) for libraries of 100k entries.
 */
static int first_duplicate(const char *(*id_of)(const struct dson_file *, size_t),
                           const struct dson_file *file, size_t n, size_t *first, size_t *second)
{
    if (n < 2)
        return 0;
    struct id_entry *entries = malloc(n * sizeof *entries);
    if (entries == NULL)
        return -1;
    for (size_t i = 0; i < n; i++) {
        entries[i].id = id_of(file, i);
        entries[i].index = i;
    }
    qsort(entries, n, sizeof *entries, compare_id_entries);
    size_t best_second = (size_t)-1, best_first = 0;
    for (size_t i = 1; i < n; i++) {
        if (strcmp(entries[i].id, entries[i - 1].id) == 0 && entries[i].index < best_second) {
            best_second = entries[i].index;
            best_first = entries[i - 1].index;
        }
    }
    free(entries);
    if (best_second == (size_t)-1)
        return 0;
    *first = best_first;
    *second = best_second;
    return 1;
}

static const char *node_id_of(const struct dson_file *file, size_t i)
{
    return file->nodes[i].id;
}

static const char *modifier_def_id_of(const struct dson_file *file, size_t i)
{
    return file->modifier_defs[i].id;
}

static int check_duplicate_ids(const struct dson_file *file, struct err *err)
{
    size_t first = 0, second = 0;
    int found = first_duplicate(node_id_of, file, file->node_count, &first, &second);
    if (found < 0)
        return err_nomem(err);
    if (found == 0)
        return 0;
    char field[64];
    (void)snprintf(field, sizeof field, "/node_library/%zu/id", second);
    err_set(err, ERR_UNPROCESSABLE, "duplicate-node-id",
            "node id \"%.200s\" at /node_library/%zu is already used at /node_library/%zu",
            file->nodes[second].id, second, first);
    err_set_field(err, field);
    return -1;
}

static const char *const channel_fields[] = {"value",   "current_value", "min", "max",
                                             "clamped", "locked",        NULL};

/* One axis of an override: only the fields DSON defines, type-checked. */
static json_t *override_fields(json_t *channel, const char *pointer, struct err *err)
{
    json_t *out = json_object();
    if (out == NULL) {
        err_nomem(err);
        return NULL;
    }
    for (int f = 0; channel_fields[f] != NULL; f++) {
        json_t *value = json_object_get(channel, channel_fields[f]);
        if (value == NULL || json_is_null(value))
            continue;
        bool is_flag = f >= 4;
        if (is_flag ? !json_is_boolean(value) : !json_is_number(value)) {
            char field[400];
            (void)snprintf(field, sizeof field, "%s/%s", pointer, channel_fields[f]);
            json_decref(out);
            wrong_type(err, field, is_flag ? "true or false" : "a number");
            return NULL;
        }
        json_object_set(out, channel_fields[f], value);
    }
    return out;
}

/*
 * Normalises one property's override, in any of the three shapes found in
 * DSON files: [{"id": "z", "current_value": 30}], [x, y, z] and
 * {"value": [x, y, z]} (one number or object for general_scale), into
 * {"x": {fields}, ...}. Returns 0, or -1 with err set.
 */
static int normalise_override(json_t *value, enum dson_property property, const char *pointer,
                              json_t *into, struct err *err)
{
    static const char *const axes[] = {"x", "y", "z"};
    json_t *out = json_object();
    int rc = -1;
    if (out == NULL)
        return err_nomem(err);
    if (property == DSON_GENERAL_SCALE) {
        json_t *fields = NULL;
        if (json_is_number(value))
            fields = json_pack("{s:O}", "value", value);
        else if (json_is_object(value))
            fields = override_fields(value, pointer, err);
        else if (json_is_array(value) && json_array_size(value) == 1 &&
                 json_is_object(json_array_get(value, 0)))
            fields = override_fields(json_array_get(value, 0), pointer, err);
        else {
            wrong_type(err, pointer, "a channel object or a number");
            goto out;
        }
        if (fields == NULL)
            goto out;
        json_object_set_new(out, "general", fields);
    } else {
        json_t *numbers = json_is_object(value) ? json_object_get(value, "value") : value;
        if (json_is_object(value) && !json_is_array(numbers)) {
            wrong_type(err, pointer, "channels, [x, y, z] or {\"value\": [x, y, z]}");
            goto out;
        }
        if (!json_is_array(numbers)) {
            wrong_type(err, pointer, "channels, [x, y, z] or {\"value\": [x, y, z]}");
            goto out;
        }
        size_t index;
        json_t *entry;
        json_array_foreach(numbers, index, entry)
        {
            char where[400];
            (void)snprintf(where, sizeof where, "%s/%zu", pointer, index);
            if (json_is_number(entry)) {
                if (index > 2) {
                    wrong_type(err, where, "one of three numbers (x, y, z)");
                    goto out;
                }
                json_object_set_new(out, axes[index], json_pack("{s:O}", "value", entry));
                continue;
            }
            json_t *id = json_object_get(entry, "id");
            const char *axis = json_string_value(id);
            if (!json_is_object(entry) || axis == NULL ||
                (strcmp(axis, "x") != 0 && strcmp(axis, "y") != 0 && strcmp(axis, "z") != 0)) {
                err_set(err, ERR_UNPROCESSABLE, "invalid-instance",
                        "%s must be a number or a channel with id x, y or z", where);
                err_set_field(err, where);
                goto out;
            }
            json_t *fields = override_fields(entry, where, err);
            if (fields == NULL)
                goto out;
            json_object_set_new(out, axis, fields);
        }
    }
    json_object_set_new(into, dson_property_name(property), out);
    out = NULL;
    rc = 0;
out:
    json_decref(out);
    return rc;
}

static int read_instance(json_t *entry, size_t index, struct dson_instance *instance,
                         struct err *err)
{
    char pointer[64];
    (void)snprintf(pointer, sizeof pointer, "/scene/nodes/%zu", index);
    instance->inherits_scale = -1;
    if (!json_is_object(entry))
        return wrong_type(err, pointer, "a node instance object");
    json_t *id = json_object_get(entry, "id");
    json_t *url = json_object_get(entry, "url");
    if (!json_is_string(id) || json_string_length(id) == 0 || !json_is_string(url)) {
        err_set(err, ERR_UNPROCESSABLE, "invalid-instance",
                "%s needs an \"id\" and a \"url\" string", pointer);
        err_set_field(err, pointer);
        return -1;
    }
    instance->id = strdup(json_string_value(id));
    instance->url = strdup(json_string_value(url));
    if (instance->id == NULL || instance->url == NULL)
        return err_nomem(err);
    if (optional_string(entry, "name", pointer, &instance->name, err) ||
        optional_string(entry, "label", pointer, &instance->label, err) ||
        optional_string(entry, "conform_target", pointer, &instance->conform_target, err) ||
        optional_string(entry, "rotation_order", pointer, &instance->rotation_order, err))
        return -1;
    char *parent = NULL, *in_place = NULL;
    if (optional_string(entry, "parent", pointer, &parent, err) ||
        optional_string(entry, "parent_in_place", pointer, &in_place, err)) {
        free(parent);
        return -1;
    }
    instance->parent_in_place = in_place != NULL && parent == NULL;
    instance->parent = parent != NULL ? parent : in_place;
    if (parent != NULL)
        free(in_place);
    enum xform_order order;
    if (instance->rotation_order != NULL &&
        xform_order_parse(instance->rotation_order, &order) != 0) {
        char field[96];
        (void)snprintf(field, sizeof field, "%s/rotation_order", pointer);
        err_set(err, ERR_UNPROCESSABLE, "unknown-rotation-order",
                "%s is \"%.16s\"; expected one of XYZ XZY YXZ YZX ZXY ZYX", field,
                instance->rotation_order);
        err_set_field(err, field);
        return -1;
    }
    json_t *inherits = json_object_get(entry, "inherits_scale");
    if (inherits != NULL && !json_is_null(inherits)) {
        char field[96];
        (void)snprintf(field, sizeof field, "%s/inherits_scale", pointer);
        if (!json_is_boolean(inherits))
            return wrong_type(err, field, "true or false");
        instance->inherits_scale = json_is_true(inherits) ? 1 : 0;
    }
    json_t *preview = json_object_get(entry, "preview");
    if (preview != NULL && !json_is_null(preview)) {
        char field[96];
        (void)snprintf(field, sizeof field, "%s/preview", pointer);
        if (!json_is_object(preview))
            return wrong_type(err, field, "an object");
        instance->preview = json_dumps(preview, JSON_COMPACT);
        if (instance->preview == NULL)
            return err_nomem(err);
        const char *type = json_string_value(json_object_get(preview, "type"));
        if (type != NULL && (instance->type = strdup(type)) == NULL)
            return err_nomem(err);
    }
    json_t *channels = json_object();
    if (channels == NULL)
        return err_nomem(err);
    for (int p = 0; p < DSON_PROPERTY_COUNT; p++) {
        json_t *value = json_object_get(entry, property_names[p]);
        if (value == NULL || json_is_null(value))
            continue;
        char field[96];
        (void)snprintf(field, sizeof field, "%s/%s", pointer, property_names[p]);
        if (normalise_override(value, (enum dson_property)p, field, channels, err) != 0) {
            json_decref(channels);
            return -1;
        }
    }
    if (json_object_size(channels) > 0) {
        instance->channels = json_dumps(channels, JSON_COMPACT);
        if (instance->channels == NULL) {
            json_decref(channels);
            return err_nomem(err);
        }
    }
    json_decref(channels);
    return 0;
}

/* scene.nodes: every instance validated before anything is stored. */
static int read_instances(json_t *root, const struct limits *limits, struct dson_file *out,
                          struct err *err)
{
    json_t *scene = json_object_get(root, "scene");
    json_t *nodes = json_is_object(scene) ? json_object_get(scene, "nodes") : NULL;
    if (nodes == NULL || json_is_null(nodes))
        return 0;
    if (!json_is_array(nodes))
        return wrong_type(err, "/scene/nodes", "an array of node instances");
    size_t count = json_array_size(nodes);
    if (count > limits->nodes_per_file) {
        err_set(err, ERR_TOO_LARGE, "too-many-nodes",
                "/scene/nodes has %zu instances; the limit is %zu (nodes_per_file)", count,
                limits->nodes_per_file);
        err_set_field(err, "/scene/nodes");
        return -1;
    }
    if (count == 0)
        return 0;
    out->instances = calloc(count, sizeof *out->instances);
    if (out->instances == NULL)
        return err_nomem(err);
    for (size_t i = 0; i < count; i++) {
        out->instance_count = i + 1;
        if (read_instance(json_array_get(nodes, i), i, &out->instances[i], err) != 0)
            return -1;
    }
    /* Instance ids are keys: two of one id would make "#id" ambiguous. */
    struct id_entry *entries = malloc(count * sizeof *entries);
    if (entries == NULL)
        return err_nomem(err);
    for (size_t i = 0; i < count; i++)
        entries[i] = (struct id_entry){out->instances[i].id, i};
    qsort(entries, count, sizeof *entries, compare_id_entries);
    int rc = 0;
    for (size_t i = 1; i < count && rc == 0; i++) {
        if (strcmp(entries[i].id, entries[i - 1].id) == 0) {
            char field[64];
            (void)snprintf(field, sizeof field, "/scene/nodes/%zu/id", entries[i].index);
            err_set(err, ERR_UNPROCESSABLE, "invalid-instance",
                    "instance id \"%.200s\" at /scene/nodes/%zu is already used at "
                    "/scene/nodes/%zu",
                    entries[i].id, entries[i].index, entries[i - 1].index);
            err_set_field(err, field);
            rc = -1;
        }
    }
    free(entries);
    return rc;
}

/* scene.modifiers: ids, what they act on, their dial value, the rest verbatim. */
static int read_modifiers(json_t *root, const struct limits *limits, struct dson_file *out,
                          struct err *err)
{
    json_t *scene = json_object_get(root, "scene");
    json_t *modifiers = json_is_object(scene) ? json_object_get(scene, "modifiers") : NULL;
    if (modifiers == NULL || json_is_null(modifiers))
        return 0;
    if (!json_is_array(modifiers))
        return wrong_type(err, "/scene/modifiers", "an array");
    size_t count = json_array_size(modifiers);
    if (count > limits->nodes_per_file) {
        err_set(err, ERR_TOO_LARGE, "too-many-nodes",
                "/scene/modifiers has %zu entries; the limit is %zu (nodes_per_file)", count,
                limits->nodes_per_file);
        err_set_field(err, "/scene/modifiers");
        return -1;
    }
    if (count == 0)
        return 0;
    out->modifiers = calloc(count, sizeof *out->modifiers);
    if (out->modifiers == NULL)
        return err_nomem(err);
    for (size_t i = 0; i < count; i++) {
        json_t *entry = json_array_get(modifiers, i);
        struct dson_modifier *m = &out->modifiers[i];
        char pointer[64];
        (void)snprintf(pointer, sizeof pointer, "/scene/modifiers/%zu", i);
        out->modifier_count = i + 1;
        if (!json_is_object(entry))
            return wrong_type(err, pointer, "a modifier instance object");
        json_t *id = json_object_get(entry, "id");
        if (!json_is_string(id) || json_string_length(id) == 0) {
            err_set(err, ERR_UNPROCESSABLE, "invalid-instance", "%s needs an \"id\" string",
                    pointer);
            err_set_field(err, pointer);
            return -1;
        }
        m->id = strdup(json_string_value(id));
        if (m->id == NULL || optional_string(entry, "url", pointer, &m->url, err) ||
            optional_string(entry, "parent", pointer, &m->parent, err))
            return m->id == NULL ? err_nomem(err) : -1;
        json_t *channel = json_object_get(entry, "channel");
        if (json_is_object(channel)) {
            json_t *v = json_object_get(channel, "current_value");
            if (!json_is_number(v))
                v = json_object_get(channel, "value");
            if (json_is_number(v)) {
                m->has_value = true;
                m->value = json_number_value(v);
            }
        }
        m->raw = json_dumps(entry, JSON_COMPACT);
        if (m->raw == NULL)
            return err_nomem(err);
    }
    /* Two modifier instances of one id would collide in the cache's key. */
    for (size_t i = 1; i < count; i++)
        for (size_t j = 0; j < i && i < 4096; j++)
            if (strcmp(out->modifiers[i].id, out->modifiers[j].id) == 0) {
                char field[64];
                (void)snprintf(field, sizeof field, "/scene/modifiers/%zu/id", i);
                err_set(err, ERR_UNPROCESSABLE, "invalid-instance",
                        "modifier instance id \"%.200s\" is used twice", out->modifiers[i].id);
                err_set_field(err, field);
                return -1;
            }
    return 0;
}

/* scene.animations: kept as written once every entry is known good. */
static int read_animations(json_t *root, const struct limits *limits, struct dson_file *out,
                           struct err *err)
{
    json_t *scene = json_object_get(root, "scene");
    if (scene == NULL || json_is_null(scene))
        return 0;
    if (!json_is_object(scene))
        return wrong_type(err, "/scene", "an object");
    json_t *animations = json_object_get(scene, "animations");
    if (animations == NULL || json_is_null(animations))
        return 0;
    if (!json_is_array(animations))
        return wrong_type(err, "/scene/animations", "an array");
    size_t count = json_array_size(animations);
    /* Bounded like node_library: one preset pose is a few hundred entries. */
    if (count > limits->nodes_per_file) {
        err_set(err, ERR_TOO_LARGE, "too-many-nodes",
                "/scene/animations has %zu entries; the limit is %zu (nodes_per_file)", count,
                limits->nodes_per_file);
        err_set_field(err, "/scene/animations");
        return -1;
    }
    if (count == 0)
        return 0;
    out->animations = calloc(count, sizeof *out->animations);
    if (out->animations == NULL)
        return err_nomem(err);
    for (size_t i = 0; i < count; i++) {
        json_t *entry = json_array_get(animations, i);
        char pointer[64];
        (void)snprintf(pointer, sizeof pointer, "/scene/animations/%zu", i);
        out->animation_count = i + 1;
        if (!json_is_object(entry))
            return wrong_type(err, pointer, "an animation object");
        json_t *url = json_object_get(entry, "url");
        if (!json_is_string(url)) {
            char field[96];
            (void)snprintf(field, sizeof field, "%s/url", pointer);
            err_set(err, ERR_UNPROCESSABLE, "invalid-animation", "%s has no \"url\" string",
                    pointer);
            err_set_field(err, field);
            return -1;
        }
        char keys_pointer[96];
        (void)snprintf(keys_pointer, sizeof keys_pointer, "%s/keys", pointer);
        struct anim_key *keys = NULL;
        size_t key_count = 0;
        if (anim_parse_keys(json_object_get(entry, "keys"), keys_pointer, &keys, &key_count, err) !=
            0)
            return -1;
        free(keys);
        out->animations[i].url = strdup(json_string_value(url));
        out->animations[i].keys = json_dumps(json_object_get(entry, "keys"), JSON_COMPACT);
        if (out->animations[i].url == NULL || out->animations[i].keys == NULL)
            return err_nomem(err);
    }
    return 0;
}

/* A channel value: a number, or for bool channels true/false as 1/0. */
static int modifier_channel_number(json_t *channel, const char *key, const char *pointer,
                                   const char *type, bool *present, double *out, struct err *err)
{
    json_t *value = json_object_get(channel, key);
    if (value == NULL || json_is_null(value))
        return 0;
    bool is_bool = strcmp(type, "bool") == 0;
    if (is_bool && json_is_boolean(value)) {
        *present = true;
        *out = json_is_true(value) ? 1.0 : 0.0;
        return 0;
    }
    if (json_is_number(value)) {
        *present = true;
        *out = json_number_value(value);
        return 0;
    }
    bool known = is_bool || strcmp(type, "float") == 0 || strcmp(type, "int") == 0 ||
                 strcmp(type, "alias") == 0;
    if (!known)
        return 0; /* a channel type dsond does not evaluate: kept by type only */
    char field[320];
    (void)snprintf(field, sizeof field, "%s/%s", pointer, key);
    return wrong_type(err, field, is_bool ? "a number or true or false" : "a number");
}

static int read_modifier_channel(json_t *channel, const char *modifier_pointer,
                                 struct dson_modifier_def *m, struct err *err)
{
    char pointer[96];
    (void)snprintf(pointer, sizeof pointer, "%s/channel", modifier_pointer);
    if (!json_is_object(channel))
        return wrong_type(err, pointer, "a channel object");
    if (optional_string(channel, "id", pointer, &m->channel_id, err) ||
        optional_string(channel, "type", pointer, &m->type, err))
        return -1;
    if (m->type == NULL && (m->type = strdup("float")) == NULL)
        return err_nomem(err);
    if (modifier_channel_number(channel, "value", pointer, m->type, &m->has_value, &m->value,
                                err) ||
        modifier_channel_number(channel, "current_value", pointer, m->type, &m->has_current_value,
                                &m->current_value, err) ||
        optional_number(channel, "min", pointer, &m->has_min, &m->min, err) ||
        optional_number(channel, "max", pointer, &m->has_max, &m->max, err) ||
        optional_bool(channel, "clamped", pointer, &m->clamped, err) ||
        optional_bool(channel, "locked", pointer, &m->locked, err))
        return -1;
    if (strcmp(m->type, "alias") == 0 &&
        optional_string(channel, "target_channel", pointer, &m->target_channel, err) != 0)
        return -1;
    return 0;
}

/* The sizes of what a modifier carries but dsond does not keep. Shapes
 * that do not match are counted as 0: the data is not read either way. */
static void count_modifier_data(json_t *object, struct dson_modifier_def *m)
{
    json_t *deltas = json_object_get(json_object_get(object, "morph"), "deltas");
    json_t *count = json_object_get(deltas, "count");
    if (json_is_integer(count) && json_integer_value(count) >= 0)
        m->delta_count = (long long)json_integer_value(count);
    else if (json_is_array(json_object_get(deltas, "values")))
        m->delta_count = (long long)json_array_size(json_object_get(deltas, "values"));
    json_t *joints = json_object_get(json_object_get(object, "skin"), "joints");
    if (json_is_array(joints))
        m->skin_count = (long long)json_array_size(joints);
}

static int read_modifier_def(json_t *object, size_t index, struct dson_modifier_def *m,
                             struct err *err)
{
    char pointer[64];
    (void)snprintf(pointer, sizeof pointer, "/modifier_library/%zu", index);
    m->ordinal = (long)index;
    m->target.slot = FORMULA_PROPERTY_OTHER;
    if (!json_is_object(object))
        return wrong_type(err, pointer, "a modifier object");
    json_t *id = json_object_get(object, "id");
    if (!json_is_string(id) || json_string_length(id) == 0) {
        err_set(err, ERR_UNPROCESSABLE, "modifier-missing-id", "%s has no \"id\" string", pointer);
        err_set_field(err, pointer);
        return -1;
    }
    m->id = strdup(json_string_value(id));
    if (m->id == NULL)
        return err_nomem(err);
    if (optional_string(object, "name", pointer, &m->name, err) ||
        optional_string(object, "label", pointer, &m->label, err) ||
        optional_string(object, "parent", pointer, &m->parent, err) ||
        optional_string(object, "region", pointer, &m->region, err) ||
        optional_string(object, "group", pointer, &m->group, err))
        return -1;
    if (m->parent != NULL && m->parent[0] == '\0') {
        free(m->parent);
        m->parent = NULL;
    }
    if (m->name == NULL || m->name[0] == '\0') {
        free(m->name);
        if ((m->name = strdup(m->id)) == NULL)
            return err_nomem(err);
    }
    json_t *channel = json_object_get(object, "channel");
    if (channel != NULL && !json_is_null(channel)) {
        if (read_modifier_channel(channel, pointer, m, err) != 0)
            return -1;
    } else if ((m->type = strdup("float")) == NULL) {
        return err_nomem(err);
    }
    count_modifier_data(object, m);
    return 0;
}

/* modifier_library: every entry validated, ids unique. */
static int read_modifier_library(json_t *root, const struct limits *limits, struct dson_file *out,
                                 struct err *err)
{
    json_t *library = json_object_get(root, "modifier_library");
    if (library == NULL || json_is_null(library))
        return 0;
    if (!json_is_array(library))
        return wrong_type(err, "/modifier_library", "an array of modifiers");
    size_t count = json_array_size(library);
    if (count > limits->nodes_per_file) {
        err_set(err, ERR_TOO_LARGE, "too-many-nodes",
                "/modifier_library has %zu modifiers; the limit is %zu (nodes_per_file)", count,
                limits->nodes_per_file);
        err_set_field(err, "/modifier_library");
        return -1;
    }
    if (count == 0)
        return 0;
    out->modifier_defs = calloc(count, sizeof *out->modifier_defs);
    if (out->modifier_defs == NULL)
        return err_nomem(err);
    for (size_t i = 0; i < count; i++) {
        out->modifier_def_count = i + 1;
        if (read_modifier_def(json_array_get(library, i), i, &out->modifier_defs[i], err) != 0)
            return -1;
    }
    size_t first = 0, second = 0;
    int found = first_duplicate(modifier_def_id_of, out, count, &first, &second);
    if (found < 0)
        return err_nomem(err);
    if (found == 1) {
        char field[64];
        (void)snprintf(field, sizeof field, "/modifier_library/%zu/id", second);
        err_set(err, ERR_UNPROCESSABLE, "duplicate-modifier-id",
                "modifier id \"%.200s\" at /modifier_library/%zu is already used at "
                "/modifier_library/%zu",
                out->modifier_defs[second].id, second, first);
        err_set_field(err, field);
        return -1;
    }
    return 0;
}

/* The formulas array of entry `index` of `library_name` (the entry is a
 * validated object), NULL when it has none. */
static int formulas_of(json_t *library, const char *library_name, size_t index, json_t **out,
                       struct err *err)
{
    json_t *formulas = json_object_get(json_array_get(library, index), "formulas");
    *out = NULL;
    if (formulas == NULL || json_is_null(formulas))
        return 0;
    if (!json_is_array(formulas)) {
        char field[96];
        (void)snprintf(field, sizeof field, "/%s/%zu/formulas", library_name, index);
        return wrong_type(err, field, "an array of formulas");
    }
    *out = formulas;
    return 0;
}

/* Counts the formulas of every entry of `library_name`, within the limit. */
static int count_formulas(json_t *root, const char *library_name, size_t entries,
                          const struct limits *limits, size_t *total, struct err *err)
{
    json_t *library = json_object_get(root, library_name);
    for (size_t i = 0; i < entries; i++) {
        json_t *formulas;
        if (formulas_of(library, library_name, i, &formulas, err) != 0)
            return -1;
        size_t size = json_array_size(formulas);
        if (size > limits->formulas_per_file - *total) {
            char field[96];
            (void)snprintf(field, sizeof field, "/%s/%zu/formulas", library_name, i);
            err_set(err, ERR_TOO_LARGE, "too-many-formulas",
                    "%s takes the file past %zu formulas (formulas_per_file)", field,
                    limits->formulas_per_file);
            err_set_field(err, field);
            return -1;
        }
        *total += size;
    }
    return 0;
}

/* Keeps each formula object of `library_name`'s entries, in order. */
static int keep_formulas(json_t *root, const char *library_name, enum dson_owner_kind kind,
                         size_t entries, struct dson_file *out, struct err *err)
{
    json_t *library = json_object_get(root, library_name);
    for (size_t i = 0; i < entries; i++) {
        json_t *formulas;
        if (formulas_of(library, library_name, i, &formulas, err) != 0)
            return -1;
        const char *owner_id =
            kind == DSON_OWNER_NODE ? out->nodes[i].id : out->modifier_defs[i].id;
        if (kind == DSON_OWNER_MODIFIER)
            out->modifier_defs[i].formula_count = json_array_size(formulas);
        for (size_t f = 0; f < json_array_size(formulas); f++) {
            struct dson_formula *formula = &out->formulas[out->formula_count];
            formula->owner_kind = kind;
            formula->owner_index = i;
            formula->index = f;
            formula->owner_id = strdup(owner_id);
            formula->object = json_incref(json_array_get(formulas, f));
            out->formula_count++;
            if (formula->owner_id == NULL)
                return err_nomem(err);
        }
    }
    return 0;
}

/* The formulas of node_library, then of modifier_library, kept unparsed. */
static int read_formulas(json_t *root, const struct limits *limits, struct dson_file *out,
                         struct err *err)
{
    size_t total = 0;
    if (count_formulas(root, "node_library", out->node_count, limits, &total, err) != 0 ||
        count_formulas(root, "modifier_library", out->modifier_def_count, limits, &total, err) != 0)
        return -1;
    if (total == 0)
        return 0;
    out->formulas = calloc(total, sizeof *out->formulas);
    if (out->formulas == NULL)
        return err_nomem(err);
    if (keep_formulas(root, "node_library", DSON_OWNER_NODE, out->node_count, out, err) != 0 ||
        keep_formulas(root, "modifier_library", DSON_OWNER_MODIFIER, out->modifier_def_count, out,
                      err) != 0)
        return -1;
    return 0;
}

static int read_node_library(json_t *root, const struct limits *limits, struct dson_file *out,
                             struct err *err)
{
    json_t *library = json_object_get(root, "node_library");
    if (library == NULL || json_is_null(library))
        return 0;
    if (!json_is_array(library))
        return wrong_type(err, "/node_library", "an array of nodes");
    size_t count = json_array_size(library);
    if (count > limits->nodes_per_file) {
        err_set(err, ERR_TOO_LARGE, "too-many-nodes",
                "/node_library has %zu nodes; the limit is %zu (nodes_per_file)", count,
                limits->nodes_per_file);
        err_set_field(err, "/node_library");
        return -1;
    }
    if (count == 0)
        return 0;
    out->nodes = calloc(count, sizeof *out->nodes);
    if (out->nodes == NULL)
        return err_nomem(err);
    for (size_t i = 0; i < count; i++) {
        out->node_count = i + 1;
        /* A stopping process gives up (stop.h); every thousand nodes is
         * often enough for a 100,000-node library. */
        if ((i % 1024) == 0 && stop_check(err) != 0)
            return -1;
        if (read_node(json_array_get(library, i), i, &out->nodes[i], err) != 0)
            return -1;
    }
    return check_duplicate_ids(out, err);
}

static int not_dson(struct err *err, const char *why)
{
    err_set(err, ERR_UNPROCESSABLE, "not-dson", "not a DSON document: %s", why);
    return -1;
}

/* What makes a document DSON, read by both readers: file_version, an
 * asset_info object (its id and type), and a *_library or a scene. */
static int read_header(json_t *root, struct dson_file *out, struct err *err)
{
    json_t *version = json_object_get(root, "file_version");
    if (version == NULL)
        return not_dson(err, "there is no \"file_version\"");
    if (!json_is_string(version))
        return wrong_type(err, "/file_version", "a string");
    json_t *asset_info = json_object_get(root, "asset_info");
    if (asset_info == NULL)
        return not_dson(err, "there is no \"asset_info\"");
    if (!json_is_object(asset_info))
        return wrong_type(err, "/asset_info", "an object");
    bool has_content = json_object_get(root, "scene") != NULL;
    const char *key;
    json_t *member;
    json_object_foreach(root, key, member)
    {
        size_t len = strlen(key);
        if (len > 8 && strcmp(key + len - 8, "_library") == 0)
            has_content = true;
    }
    if (!has_content)
        return not_dson(err, "it has neither a *_library nor a scene");
    out->file_version = strdup(json_string_value(version));
    if (out->file_version == NULL)
        return err_nomem(err);
    if (optional_string(asset_info, "id", "/asset_info", &out->asset_id, err) ||
        optional_string(asset_info, "type", "/asset_info", &out->asset_type, err))
        return -1;
    return 0;
}

int dson_parse(json_t *root, const struct limits *limits, struct dson_file *out, struct err *err)
{
    memset(out, 0, sizeof *out);
    if (!json_is_object(root))
        return not_dson(err, "the top level is not a JSON object");
    if (read_header(root, out, err) != 0)
        return -1;

    if (read_animations(root, limits, out, err) != 0 ||
        read_instances(root, limits, out, err) != 0 ||
        read_modifiers(root, limits, out, err) != 0 ||
        read_node_library(root, limits, out, err) != 0 ||
        read_modifier_library(root, limits, out, err) != 0 ||
        read_formulas(root, limits, out, err) != 0)
        return -1;
    return 0;
}

/*
 * Resolves one reference to (path, key, id). Returns 1 when resolved, 0 when
 * the URI does not name a node by id (kept as written), -1 on error.
 */
static int resolve_ref(const char *text, const char *file_path, const char *file_dir,
                       struct dson_ref *ref, struct err *err)
{
    struct uri parsed;
    int rc = -1;
    if (uri_parse(text, &parsed, err) != 0)
        return -1;
    if (parsed.node_path != NULL || parsed.asset_id == NULL || parsed.asset_id[0] == '\0' ||
        parsed.file_path == NULL) {
        rc = 0;
        goto out;
    }
    ref->by_name = parsed.scheme == URI_SCHEME_NAME;
    if (parsed.file_path[0] == '\0')
        ref->path = strdup(file_path);
    else if (uri_normalize_path(parsed.file_path, file_dir, &ref->path, err) != 0) {
        /* A request naming such a path is told its URI is too long (414);
         * here the request is fine and the document is what cannot be used. */
        if (err != NULL && err->kind == ERR_TOO_LONG)
            err->kind = ERR_UNPROCESSABLE;
        goto out;
    }
    ref->key = ref->path != NULL ? uri_path_key(ref->path) : NULL;
    ref->id = strdup(parsed.asset_id);
    if (ref->path == NULL || ref->key == NULL || ref->id == NULL) {
        dson_ref_free(ref);
        err_nomem(err);
        goto out;
    }
    rc = 1;
out:
    uri_free(&parsed);
    return rc;
}

/* Nodes sorted by id (and by name), so that resolving the parents of a
 * 100k-node library is O(n log n), not a scan per node. */
struct node_index {
    struct id_entry *by_id;
    struct id_entry *by_name;
    size_t count;
};

static int compare_entry_keys(const void *key, const void *entry)
{
    return strcmp(key, ((const struct id_entry *)entry)->id);
}

static int index_build(const struct dson_file *file, struct node_index *index, struct err *err)
{
    index->count = file->node_count;
    index->by_id = malloc((file->node_count + 1) * sizeof *index->by_id);
    index->by_name = malloc((file->node_count + 1) * sizeof *index->by_name);
    if (index->by_id == NULL || index->by_name == NULL)
        return err_nomem(err);
    for (size_t i = 0; i < file->node_count; i++) {
        index->by_id[i] = (struct id_entry){file->nodes[i].id, i};
        index->by_name[i] = (struct id_entry){file->nodes[i].name, i};
    }
    qsort(index->by_id, index->count, sizeof *index->by_id, compare_id_entries);
    qsort(index->by_name, index->count, sizeof *index->by_name, compare_id_entries);
    return 0;
}

static void index_free(struct node_index *index)
{
    free(index->by_id);
    free(index->by_name);
}

/* The first entry (lowest file position) with key `text` in a sorted list. */
static long index_find(const struct id_entry *entries, size_t count, const char *text)
{
    const struct id_entry *hit = bsearch(text, entries, count, sizeof *entries, compare_entry_keys);
    if (hit == NULL)
        return -1;
    while (hit > entries && strcmp(hit[-1].id, text) == 0)
        hit--;
    return (long)hit->index;
}

/* Modifier parents (an absent one is this file) and alias targets. */
static int resolve_modifier_defs(struct dson_file *file, const char *file_path,
                                 const char *file_dir, struct err *err)
{
    for (size_t i = 0; i < file->modifier_def_count; i++) {
        struct dson_modifier_def *m = &file->modifier_defs[i];
        char field[96];
        dson_ref_free(&m->parent_ref);
        if (m->parent == NULL) {
            m->parent_ref.path = strdup(file_path);
            m->parent_ref.key = uri_path_key(file_path);
            if (m->parent_ref.path == NULL || m->parent_ref.key == NULL)
                return err_nomem(err);
        } else {
            (void)snprintf(field, sizeof field, "/modifier_library/%zu/parent", i);
            int resolved = resolve_ref(m->parent, file_path, file_dir, &m->parent_ref, err);
            if (resolved < 0) {
                err_set_field(err, field);
                return -1;
            }
            if (resolved == 0) {
                err_set(err, ERR_UNPROCESSABLE, "invalid-reference",
                        "%s \"%.200s\" does not name an asset (expected FILE#ID or #ID)", field,
                        m->parent);
                err_set_field(err, field);
                return -1;
            }
        }
        if (m->target_channel != NULL) {
            (void)snprintf(field, sizeof field, "/modifier_library/%zu/channel/target_channel", i);
            formula_url_free(&m->target);
            if (formula_url_parse(m->target_channel, file_path, &m->target, err) != 0) {
                formula_url_free(&m->target);
                m->target.slot = FORMULA_PROPERTY_OTHER;
                err_set_field(err, field);
                return -1;
            }
        }
    }
    return 0;
}

/* Every formula kept by dson_parse through formula_parse. */
static int parse_formulas(struct dson_file *file, const char *file_path, struct err *err)
{
    for (size_t i = 0; i < file->formula_count; i++) {
        struct dson_formula *f = &file->formulas[i];
        if (f->object == NULL)
            continue; /* parsed by an earlier call */
        char pointer[96];
        (void)snprintf(pointer, sizeof pointer, "/%s/%zu/formulas/%zu",
                       f->owner_kind == DSON_OWNER_NODE ? "node_library" : "modifier_library",
                       f->owner_index, f->index);
        if (formula_parse(f->object, file_path, pointer, &f->formula, err) != 0)
            return -1;
        f->output = strdup(json_string_value(json_object_get(f->object, "output")));
        f->operations = json_dumps(json_object_get(f->object, "operations"), JSON_COMPACT);
        if (f->output == NULL || f->operations == NULL)
            return err_nomem(err);
        json_decref(f->object);
        f->object = NULL;
    }
    return 0;
}

/* The index of the scene instance a "#id" reference names, or -1. */
static long instance_named(const struct id_entry *by_id, size_t count, const char *uri)
{
    struct uri parsed;
    long found = -1;
    if (uri == NULL || uri_parse(uri, &parsed, NULL) != 0)
        return -1;
    /* As hierarchy.c reads them: the fragment names an instance of this
     * scene, whatever file part is written before it. */
    if (parsed.asset_id != NULL && parsed.asset_id[0] != '\0')
        found = index_find(by_id, count, parsed.asset_id);
    uri_free(&parsed);
    return found;
}

/* "a -> b -> ... -> a" of a loop in `next` from `at`, into `out`. */
static void describe_loop(const struct dson_file *file, const long *next, long at, char *out,
                          size_t size)
{
    size_t used = 0;
    long walk = at;
    out[0] = '\0';
    do {
        int n =
            snprintf(out + used, size - used, "%s%s", used ? " -> " : "", file->instances[walk].id);
        if (n < 0 || (size_t)n >= size - used)
            return;
        used += (size_t)n;
        walk = next[walk];
    } while (walk != at);
    (void)snprintf(out + used, size - used, " -> %s", file->instances[at].id);
}

/*
 * The first loop in `next` (each instance's one successor, -1 for none),
 * as the index of an instance on it; -1 when there is none. `state` is
 * scratch of `count` bytes: 1 = on the chain being walked, 2 = known to
 * end. Linear: every instance is walked once.
 */
static long find_loop(const long *next, size_t count, unsigned char *state)
{
    memset(state, 0, count);
    for (size_t i = 0; i < count; i++) {
        long at = (long)i;
        while (at >= 0 && state[at] == 0) {
            state[at] = 1;
            at = next[at];
        }
        if (at >= 0 && state[at] == 1)
            return at;
        at = (long)i;
        while (at >= 0 && state[at] == 1) {
            state[at] = 2;
            at = next[at];
        }
    }
    return -1;
}

/*
 * Scene instances whose parents loop, and followers that follow themselves:
 * refused at ingest rather than found by every query. A query refuses the
 * parent loop too, but a conform_target naming the follower or one of its
 * own descendants is silently ignored there, and conform_targets that follow
 * each other round make every answer 422 conform-cycle once the names of
 * their nodes match.
 */
static int check_scene_cycles(const struct dson_file *file, struct err *err)
{
    size_t count = file->instance_count;
    struct id_entry *by_id = NULL;
    long *parent = NULL, *target = NULL, *first_child = NULL, *next_sibling = NULL;
    long *stack = NULL;
    size_t *enter = NULL, *leave = NULL;
    unsigned char *state = NULL;
    char loop[360], field[96];
    int rc = -1;
    if (count == 0)
        return 0;
    by_id = malloc(count * sizeof *by_id);
    parent = malloc(count * sizeof *parent);
    target = malloc(count * sizeof *target);
    first_child = malloc(count * sizeof *first_child);
    next_sibling = malloc(count * sizeof *next_sibling);
    stack = malloc(count * sizeof *stack);
    enter = malloc(count * sizeof *enter);
    leave = malloc(count * sizeof *leave);
    state = malloc(count);
    if (by_id == NULL || parent == NULL || target == NULL || first_child == NULL ||
        next_sibling == NULL || stack == NULL || enter == NULL || leave == NULL || state == NULL) {
        err_nomem(err);
        goto out;
    }
    for (size_t i = 0; i < count; i++)
        by_id[i] = (struct id_entry){file->instances[i].id, i};
    qsort(by_id, count, sizeof *by_id, compare_id_entries);
    for (size_t i = 0; i < count; i++) {
        const struct dson_instance *instance = &file->instances[i];
        parent[i] =
            instance->parent_id != NULL ? index_find(by_id, count, instance->parent_id) : -1;
        target[i] = instance_named(by_id, count, instance->conform_target);
    }

    long at = find_loop(parent, count, state);
    if (at >= 0) {
        describe_loop(file, parent, at, loop, sizeof loop);
        (void)snprintf(field, sizeof field, "/scene/nodes/%ld/%s", at,
                       file->instances[at].parent_in_place ? "parent_in_place" : "parent");
        err_set(err, ERR_UNPROCESSABLE, "parent-cycle", "scene instance parent cycle: %s", loop);
        err_set_field(err, field);
        goto out;
    }

    /* The parent forest in depth-first order: b is under a (or is a) when
     * enter[a] <= enter[b] < leave[a]. Children are listed in reverse file
     * order, which the test does not mind. */
    for (size_t i = 0; i < count; i++)
        first_child[i] = next_sibling[i] = -1;
    for (size_t i = 0; i < count; i++) {
        if (parent[i] >= 0) {
            next_sibling[i] = first_child[parent[i]];
            first_child[parent[i]] = (long)i;
        }
    }
    size_t clock = 0;
    for (size_t root = 0; root < count; root++) {
        if (parent[root] >= 0)
            continue;
        size_t depth = 0;
        stack[depth++] = (long)root;
        enter[root] = clock++;
        while (depth > 0) {
            long top = stack[depth - 1];
            long child = first_child[top];
            if (child >= 0) {
                first_child[top] = next_sibling[child]; /* consumed */
                enter[child] = clock++;
                stack[depth++] = child;
            } else {
                leave[top] = clock;
                depth--;
            }
        }
    }

    for (size_t i = 0; i < count; i++) {
        long t = target[i];
        if (t < 0 || !(enter[i] <= enter[t] && enter[t] < leave[i]))
            continue;
        (void)snprintf(field, sizeof field, "/scene/nodes/%zu/conform_target", i);
        if ((size_t)t == i)
            err_set(err, ERR_UNPROCESSABLE, "conform-cycle",
                    "scene instance %.200s has itself as its conform_target",
                    file->instances[i].id);
        else
            err_set(err, ERR_UNPROCESSABLE, "conform-cycle",
                    "scene instance %.150s follows %.150s, which is under it",
                    file->instances[i].id, file->instances[t].id);
        err_set_field(err, field);
        goto out;
    }
    at = find_loop(target, count, state);
    if (at >= 0) {
        describe_loop(file, target, at, loop, sizeof loop);
        (void)snprintf(field, sizeof field, "/scene/nodes/%ld/conform_target", at);
        err_set(err, ERR_UNPROCESSABLE, "conform-cycle",
                "scene instances follow each other round: %s", loop);
        err_set_field(err, field);
        goto out;
    }
    rc = 0;
out:
    free(by_id);
    free(parent);
    free(target);
    free(first_child);
    free(next_sibling);
    free(stack);
    free(enter);
    free(leave);
    free(state);
    return rc;
}

int dson_resolve_refs(struct dson_file *file, const char *file_path, struct err *err)
{
    struct node_index index = {0};
    char *file_key = uri_path_key(file_path);
    char *file_dir = uri_dirname(file_path);
    long *same_file_parent = NULL;
    unsigned char *state = NULL;
    int rc = -1;
    if (file_key == NULL || file_dir == NULL) {
        err_nomem(err);
        goto out;
    }
    same_file_parent = malloc((file->node_count + 1) * sizeof *same_file_parent);
    state = calloc(file->node_count + 1, 1);
    if (same_file_parent == NULL || state == NULL) {
        err_nomem(err);
        goto out;
    }
    if (index_build(file, &index, err) != 0)
        goto out;
    for (size_t i = 0; i < file->node_count; i++) {
        struct dson_node *node = &file->nodes[i];
        char field[80];
        same_file_parent[i] = -1;
        if (node->parent != NULL) {
            (void)snprintf(field, sizeof field, "/node_library/%zu/parent", i);
            int resolved = resolve_ref(node->parent, file_path, file_dir, &node->parent_ref, err);
            if (resolved < 0) {
                err_set_field(err, field);
                goto out;
            }
            if (resolved == 0) {
                err_set(err, ERR_UNPROCESSABLE, "invalid-reference",
                        "%s \"%.200s\" does not name a node (expected FILE#ID, #ID or "
                        "name:FILE#NAME)",
                        field, node->parent);
                err_set_field(err, field);
                goto out;
            }
            if (strcmp(node->parent_ref.key, file_key) == 0) {
                long by_id = index_find(index.by_id, index.count, node->parent_ref.id);
                long by_name = index_find(index.by_name, index.count, node->parent_ref.id);
                same_file_parent[i] = node->parent_ref.by_name && by_name >= 0 ? by_name : by_id;
                if (same_file_parent[i] < 0) {
                    err_set(err, ERR_UNPROCESSABLE, "unknown-parent",
                            "%s \"%.200s\" names no node of this file", field, node->parent);
                    err_set_field(err, field);
                    goto out;
                }
            }
        }
        if (node->source != NULL) {
            (void)snprintf(field, sizeof field, "/node_library/%zu/source", i);
            if (resolve_ref(node->source, file_path, file_dir, &node->source_ref, err) < 0) {
                err_set_field(err, field);
                goto out;
            }
        }
    }
    for (size_t i = 0; i < file->instance_count; i++) {
        struct dson_instance *instance = &file->instances[i];
        char field[80];
        (void)snprintf(field, sizeof field, "/scene/nodes/%zu/url", i);
        if (resolve_ref(instance->url, file_path, file_dir, &instance->url_ref, err) < 0) {
            err_set_field(err, field);
            goto out;
        }
        /* Instance parents are other instances of this scene: "#id". */
        if (instance->parent != NULL) {
            struct uri parent;
            struct err parse_err;
            err_init(&parse_err);
            if (uri_parse(instance->parent, &parent, &parse_err) == 0) {
                if (parent.asset_id != NULL && parent.asset_id[0] != '\0' &&
                    (instance->parent_id = strdup(parent.asset_id)) == NULL)
                    err_nomem(&parse_err);
                uri_free(&parent);
            }
            /* A parent that does not parse leaves a root, as it always has;
             * but an id that decodes to text that is not UTF-8 is refused
             * like every other decoded id, and memory running out is not a
             * root either. */
            if (parse_err.kind == ERR_INTERNAL || strcmp(parse_err.code, "invalid-utf8") == 0) {
                (void)snprintf(field, sizeof field, "/scene/nodes/%zu/%s", i,
                               instance->parent_in_place ? "parent_in_place" : "parent");
                err_set(err, parse_err.kind, parse_err.code, "%s: %s", field, parse_err.detail);
                err_set_field(err, field);
                err_free(&parse_err);
                goto out;
            }
            err_free(&parse_err);
        }
    }
    if (check_scene_cycles(file, err) != 0)
        goto out;
    /* Walk each parent chain; state 1 = on the current chain, 2 = known to end at a root. */
    for (size_t i = 0; i < file->node_count; i++) {
        long at = (long)i;
        while (at >= 0 && state[at] == 0) {
            state[at] = 1;
            at = same_file_parent[at];
        }
        if (at >= 0 && state[at] == 1) {
            char cycle[360] = "";
            long walk = at;
            size_t used = 0;
            do {
                int n = snprintf(cycle + used, sizeof cycle - used, "%s%s", used ? " -> " : "",
                                 file->nodes[walk].id);
                if (n < 0 || (size_t)n >= sizeof cycle - used)
                    break;
                used += (size_t)n;
                walk = same_file_parent[walk];
            } while (walk != at);
            char field[80];
            (void)snprintf(field, sizeof field, "/node_library/%ld/parent", at);
            err_set(err, ERR_UNPROCESSABLE, "parent-cycle", "parent cycle: %s -> %s", cycle,
                    file->nodes[at].id);
            err_set_field(err, field);
            goto out;
        }
        at = (long)i;
        while (at >= 0 && state[at] == 1) {
            state[at] = 2;
            at = same_file_parent[at];
        }
    }
    if (resolve_modifier_defs(file, file_path, file_dir, err) != 0 ||
        parse_formulas(file, file_path, err) != 0)
        goto out;
    rc = 0;
out:
    free(file_key);
    free(file_dir);
    free(same_file_parent);
    free(state);
    index_free(&index);
    return rc;
}

/* ------------------------------------------------------------ streaming */

struct dson_stream {
    const struct limits *limits;
    json_t *root; /* the top-level members kept whole, and placeholders */
    struct dson_file file;
    /* node_library and modifier_library, when they arrived entry by entry */
    bool nodes_streamed, modifiers_streamed;
    size_t nodes_seen, modifiers_seen; /* entries in the file */
    size_t nodes_cap, modifiers_cap;
    json_t *node_stubs, *modifier_stubs; /* per entry: null, or {"formulas": ...} */
    struct err node_err, modifier_err;   /* the first entry refused, as read_* would */
    bool node_failed, modifier_failed;
    size_t held_bytes; /* nodes' texts kept in memory (limits->hold_bytes) */
    char *record;      /* a node's texts on their way to the spill */
    size_t record_cap;
};

struct dson_stream *dson_stream_new(const struct limits *limits)
{
    struct dson_stream *s = calloc(1, sizeof *s);
    if (s == NULL)
        return NULL;
    s->limits = limits;
    s->root = json_object();
    s->node_stubs = json_array();
    s->modifier_stubs = json_array();
    err_init(&s->node_err);
    err_init(&s->modifier_err);
    if (s->root == NULL || s->node_stubs == NULL || s->modifier_stubs == NULL) {
        dson_stream_free(s);
        return NULL;
    }
    return s;
}

void dson_stream_free(struct dson_stream *s)
{
    if (s == NULL)
        return;
    json_decref(s->root);
    json_decref(s->node_stubs);
    json_decref(s->modifier_stubs);
    dson_file_free(&s->file);
    err_free(&s->node_err);
    err_free(&s->modifier_err);
    free(s->record);
    free(s);
}

int dson_stream_member(struct dson_stream *s, const char *key, json_t *value, struct err *err)
{
    if (value == NULL)
        return err_nomem(err);
    if (strcmp(key, "node_library") == 0)
        s->nodes_streamed = false;
    else if (strcmp(key, "modifier_library") == 0)
        s->modifiers_streamed = false;
    if (json_object_set_new(s->root, key, value) != 0)
        return err_nomem(err);
    return 0;
}

int dson_stream_library(struct dson_stream *s, const char *key, struct err *err)
{
    if (strcmp(key, "node_library") == 0)
        s->nodes_streamed = true;
    else if (strcmp(key, "modifier_library") == 0)
        s->modifiers_streamed = true;
    /* The member is there (has_content looks at its name), its entries are not. */
    if (json_object_set_new(s->root, key, json_null()) != 0)
        return err_nomem(err);
    return 0;
}

/* Keeps `saved` as the first error of a library; `err` is left clear. */
static void keep_error(struct err *saved, struct err *err)
{
    if (err == NULL) /* the caller takes no error: there is none to keep */
        return;
    err_free(saved);
    *saved = *err;
    err->extra = NULL;
    err_clear(err);
}

/* The formulas member of a library entry, for read_formulas to find. */
static int add_stub(json_t *stubs, json_t *entry)
{
    json_t *formulas = json_is_object(entry) ? json_object_get(entry, "formulas") : NULL;
    json_t *stub = formulas == NULL ? json_null() : json_pack("{s:O}", "formulas", formulas);
    if (stub == NULL)
        return -1;
    return json_array_append_new(stubs, stub);
}

int dson_stream_node(struct dson_stream *s, json_t *entry, struct err *err)
{
    size_t index = s->nodes_seen++;
    int rc = 0;
    /* Past the limit, or past an error, entries are only counted: the
     * answer is already known and holding them would cost memory. */
    if (s->node_failed || s->nodes_seen > s->limits->nodes_per_file)
        goto out;
    if (s->file.node_count == s->nodes_cap) {
        size_t cap = s->nodes_cap == 0 ? 64 : s->nodes_cap * 2;
        struct dson_node *bigger = realloc(s->file.nodes, cap * sizeof *bigger);
        if (bigger == NULL) {
            rc = err_nomem(err);
            goto out;
        }
        s->file.nodes = bigger;
        s->nodes_cap = cap;
    }
    struct dson_node *node = &s->file.nodes[s->file.node_count++];
    memset(node, 0, sizeof *node);
    if (read_node(entry, index, node, err) != 0) {
        if (err != NULL && err->kind == ERR_INTERNAL) {
            rc = -1;
            goto out;
        }
        s->node_failed = true;
        keep_error(&s->node_err, err);
        goto out;
    }
    if (add_stub(s->node_stubs, entry) != 0) {
        rc = err_nomem(err);
        goto out;
    }
    /* Within the budget the texts stay; past it they wait in the spill, so
     * that a library of any size holds the budget and the nodes' fixed
     * parts, not its whole text. */
    size_t size = texts_size(node);
    if (s->held_bytes + size <= s->limits->hold_bytes)
        s->held_bytes += size;
    else
        rc = spill_node(&s->file, node, &s->record, &s->record_cap, err);
out:
    json_decref(entry);
    return rc;
}

int dson_stream_modifier_def(struct dson_stream *s, json_t *entry, long long delta_count,
                             long long skin_count, struct err *err)
{
    size_t index = s->modifiers_seen++;
    int rc = 0;
    if (s->modifier_failed || s->modifiers_seen > s->limits->nodes_per_file)
        goto out;
    if (s->file.modifier_def_count == s->modifiers_cap) {
        size_t cap = s->modifiers_cap == 0 ? 64 : s->modifiers_cap * 2;
        struct dson_modifier_def *bigger = realloc(s->file.modifier_defs, cap * sizeof *bigger);
        if (bigger == NULL) {
            rc = err_nomem(err);
            goto out;
        }
        s->file.modifier_defs = bigger;
        s->modifiers_cap = cap;
    }
    struct dson_modifier_def *m = &s->file.modifier_defs[s->file.modifier_def_count++];
    memset(m, 0, sizeof *m);
    if (read_modifier_def(entry, index, m, err) != 0) {
        if (err != NULL && err->kind == ERR_INTERNAL) {
            rc = -1;
            goto out;
        }
        s->modifier_failed = true;
        keep_error(&s->modifier_err, err);
        goto out;
    }
    /* The entry came without its morph and skin, which were counted. */
    m->delta_count = delta_count;
    m->skin_count = skin_count;
    if (add_stub(s->modifier_stubs, entry) != 0)
        rc = err_nomem(err);
out:
    json_decref(entry);
    return rc;
}

static int too_many(struct err *err, const char *library, size_t count, const char *what,
                    size_t limit)
{
    char field[32];
    (void)snprintf(field, sizeof field, "/%s", library);
    err_set(err, ERR_TOO_LARGE, "too-many-nodes",
            "/%s has %zu %s; the limit is %zu (nodes_per_file)", library, count, what, limit);
    err_set_field(err, field);
    return -1;
}

static int restore_error(struct err *saved, struct err *err)
{
    if (err != NULL) {
        err_free(err);
        *err = *saved;
        saved->extra = NULL;
    }
    return -1;
}

static int check_duplicate_modifier_ids(const struct dson_file *out, struct err *err)
{
    size_t first = 0, second = 0;
    int found = first_duplicate(modifier_def_id_of, out, out->modifier_def_count, &first, &second);
    if (found < 0)
        return err_nomem(err);
    if (found == 0)
        return 0;
    char field[64];
    (void)snprintf(field, sizeof field, "/modifier_library/%zu/id", second);
    err_set(err, ERR_UNPROCESSABLE, "duplicate-modifier-id",
            "modifier id \"%.200s\" at /modifier_library/%zu is already used at "
            "/modifier_library/%zu",
            out->modifier_defs[second].id, second, first);
    err_set_field(err, field);
    return -1;
}

/* dson_parse's checks, in dson_parse's order, over what was streamed. */
int dson_stream_finish(struct dson_stream *s, struct dson_file *out, struct err *err)
{
    struct dson_file *f = &s->file;
    json_t *root = s->root;
    if (read_header(root, f, err) != 0)
        return -1;
    if (read_animations(root, s->limits, f, err) != 0 ||
        read_instances(root, s->limits, f, err) != 0 ||
        read_modifiers(root, s->limits, f, err) != 0)
        return -1;

    if (!s->nodes_streamed) {
        if (read_node_library(root, s->limits, f, err) != 0)
            return -1;
    } else if (s->nodes_seen > s->limits->nodes_per_file) {
        return too_many(err, "node_library", s->nodes_seen, "nodes", s->limits->nodes_per_file);
    } else if (s->node_failed) {
        return restore_error(&s->node_err, err);
    } else if (check_duplicate_ids(f, err) != 0) {
        return -1;
    }
    if (!s->modifiers_streamed) {
        if (read_modifier_library(root, s->limits, f, err) != 0)
            return -1;
    } else if (s->modifiers_seen > s->limits->nodes_per_file) {
        return too_many(err, "modifier_library", s->modifiers_seen, "modifiers",
                        s->limits->nodes_per_file);
    } else if (s->modifier_failed) {
        return restore_error(&s->modifier_err, err);
    } else if (check_duplicate_modifier_ids(f, err) != 0) {
        return -1;
    }
    /* read_formulas finds each entry's formulas in the stubs. */
    json_t *formula_root = json_pack(
        "{s:O?, s:O?}", "node_library",
        s->nodes_streamed ? s->node_stubs : json_object_get(root, "node_library"),
        "modifier_library",
        s->modifiers_streamed ? s->modifier_stubs : json_object_get(root, "modifier_library"));
    if (formula_root == NULL)
        return err_nomem(err);
    int rc = read_formulas(formula_root, s->limits, f, err);
    json_decref(formula_root);
    if (rc != 0)
        return -1;
    *out = *f;
    memset(f, 0, sizeof *f);
    return 0;
}
