/*
 * catalog: JSON views of files and nodes for browsing the cache.
 */
#include "catalog.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ingest.h"
#include "locate.h"
#include "uri.h"

/* Whether `text` is decimal digits only: strtoll alone would also take a
 * sign and leading space ("+5", " 5"), which no cursor of ours has. */
static bool all_digits(const char *text)
{
    for (const char *p = text; *p != '\0'; p++)
        if (*p < '0' || *p > '9')
            return false;
    return text[0] != '\0';
}

static int parse_limit(const char *text, size_t *out, struct err *err)
{
    if (text == NULL || text[0] == '\0') {
        *out = CATALOG_PAGE_DEFAULT;
        return 0;
    }
    char *end = NULL;
    errno = 0;
    long long value = all_digits(text) ? strtoll(text, &end, 10) : -1;
    if (errno != 0 || value < 1 || value > CATALOG_PAGE_MAX) {
        err_set(err, ERR_INVALID, "invalid-parameter",
                "limit \"%.40s\" must be an integer from 1 to %d", text, CATALOG_PAGE_MAX);
        err_set_field(err, "limit");
        return -1;
    }
    *out = (size_t)value;
    return 0;
}

static int parse_offset_cursor(const char *text, long long *out, struct err *err)
{
    if (text == NULL || text[0] == '\0') {
        *out = 0;
        return 0;
    }
    char *end = NULL;
    errno = 0;
    long long value = all_digits(text) ? strtoll(text, &end, 10) : -1;
    if (errno != 0 || value < 0) {
        err_set(err, ERR_INVALID, "invalid-parameter",
                "cursor \"%.40s\" is not one this server handed out", text);
        err_set_field(err, "cursor");
        return -1;
    }
    *out = value;
    return 0;
}

/*
 * Why a view could not be built, when jansson refused it (`jerr` from the
 * json_pack_ex that returned NULL). Ingest and scans refuse text that is not
 * UTF-8, so only a cache written by an earlier dsond holds such a path; that
 * is reported as what it is rather than as memory running out.
 */
static int build_failed(struct err *err, const json_error_t *jerr)
{
    if (json_error_code(jerr) != json_error_invalid_utf8)
        return err_nomem(err);
    return err_set(err, ERR_INTERNAL, "cache-corrupt",
                   "the cache holds a content path that is not UTF-8, stored by an earlier "
                   "dsond; remove the cache file and ingest again, or rescan if the file "
                   "came from a content root (the scan drops it)");
}

/* The file's metadata, or NULL with *jerr saying why. */
static json_t *file_json(const struct cache_file *file, json_error_t *jerr)
{
    char *uri = uri_for_node(file->path, NULL);
    json_t *out = json_pack_ex(jerr, 0,
        "{s:s?, s:s, s:s, s:I, s:I, s:s, s:s?, s:s?, s:s?, s:I, s:I, s:I, s:I, s:s}", "uri", uri,
        "path", file->path, "sha256", file->sha256, "bytes", (json_int_t)file->bytes,
        "inflated_bytes", (json_int_t)file->inflated_bytes, "encoding", file->encoding,
        "file_version", file->file_version, "asset_id", file->asset_id, "asset_type",
        file->asset_type, "nodes", (json_int_t)file->node_count, "modifiers",
        (json_int_t)file->modifier_count, "formulas", (json_int_t)file->formula_count,
        "generation", (json_int_t)file->generation, "ingested_at", file->ingested_at);
    free(uri);
    return out;
}

int catalog_files(struct cache *cache, const char *cursor, const char *limit_text,
                  json_t **answer, struct err *err)
{
    struct cache_file *files = NULL;
    size_t count = 0, limit;
    json_t *list = NULL;
    char *next = NULL;
    json_error_t jerr = {0};
    int rc = -1;
    if (parse_limit(limit_text, &limit, err) != 0)
        return -1;
    /* One extra row tells whether another page exists. */
    if (cache_list_files(cache, cursor, limit + 1, &files, &count, err) != 0)
        return -1;
    list = json_array();
    if (list == NULL)
        goto nomem;
    for (size_t i = 0; i < count && i < limit; i++)
        if (json_array_append_new(list, file_json(&files[i], &jerr)) != 0)
            goto failed;
    if (count > limit && (next = uri_path_key(files[limit - 1].path)) == NULL)
        goto nomem;
    *answer = json_pack_ex(&jerr, 0, "{s:o, s:s?}", "files", list, "next", next);
    list = NULL;
    if (*answer == NULL)
        goto failed;
    rc = 0;
    goto out;
nomem:
    err_nomem(err);
    goto out;
failed:
    build_failed(err, &jerr);
out:
    json_decref(list);
    free(next);
    cache_file_array_free(files, count);
    return rc;
}

/* File views answer from the cache as it is: no on-demand loads. */
static int find_file(struct cache *cache, const char *path, struct cache_file *file,
                     struct err *err)
{
    return locate_file(cache, path, false, NULL, file, err);
}

int catalog_file(struct cache *cache, const char *path, json_t **answer, struct err *err)
{
    struct cache_file file = {0};
    json_t *unresolved = NULL;
    json_error_t jerr = {0};
    int truncated = 0, rc = -1;
    if (find_file(cache, path, &file, err) != 0)
        return -1;
    if (ingest_unresolved_json(cache, file.file_id, &unresolved, &truncated, err) != 0)
        goto out;
    *answer = file_json(&file, &jerr);
    if (*answer == NULL) {
        build_failed(err, &jerr);
        goto out;
    }
    json_object_set_new(*answer, "unresolved", unresolved);
    json_object_set_new(*answer, "unresolved_truncated", json_boolean(truncated));
    unresolved = NULL;
    rc = 0;
out:
    json_decref(unresolved);
    cache_file_free(&file);
    return rc;
}

static json_t *node_summary_json(const char *path, const struct dson_node *node)
{
    char *uri = uri_for_node(path, node->id);
    json_t *out = json_pack("{s:s?, s:s, s:s, s:s, s:s?, s:s?}", "uri", uri, "id", node->id,
                            "name", node->name, "type", node->type, "label", node->label,
                            "parent", node->parent);
    free(uri);
    return out;
}

int catalog_file_nodes(struct cache *cache, const char *path, const char *cursor,
                       const char *limit_text, json_t **answer, struct err *err)
{
    struct cache_file file = {0};
    struct dson_node *nodes = NULL;
    size_t count = 0, limit;
    long long after = 0;
    json_t *list = NULL;
    char *uri = NULL;
    int rc = -1;
    if (parse_limit(limit_text, &limit, err) != 0 || parse_offset_cursor(cursor, &after, err) != 0)
        return -1;
    if (find_file(cache, path, &file, err) != 0)
        return -1;
    /* The cursor is the ordinal of the next node; ordinals start at 0. */
    if (cache_list_nodes(cache, file.file_id, (long)after - 1, limit + 1, &nodes, &count, err) !=
        0)
        goto out;
    list = json_array();
    uri = uri_for_node(file.path, NULL);
    if (list == NULL || uri == NULL)
        goto nomem;
    for (size_t i = 0; i < count && i < limit; i++)
        if (json_array_append_new(list, node_summary_json(file.path, &nodes[i])) != 0)
            goto nomem;
    json_t *next = count > limit ? json_sprintf("%ld", nodes[limit].ordinal) : json_null();
    *answer = json_pack("{s:s, s:s, s:o, s:o}", "uri", uri, "path", file.path, "nodes", list,
                        "next", next);
    list = NULL;
    if (*answer == NULL)
        goto nomem;
    rc = 0;
    goto out;
nomem:
    err_nomem(err);
out:
    json_decref(list);
    free(uri);
    cache_node_array_free(nodes, count);
    cache_file_free(&file);
    return rc;
}

static json_t *channel_json(const struct dson_channel *channel, enum dson_property property)
{
    json_t *out = NULL;
    if (channel->present && channel->raw != NULL) {
        out = json_loads(channel->raw, 0, NULL);
    }
    if (out == NULL)
        out = json_object();
    if (out == NULL)
        return NULL;
    json_object_set_new(out, "base", json_real(dson_channel_base(channel, property)));
    json_object_set_new(out, "present", json_boolean(channel->present));
    if (!channel->present) {
        json_object_set_new(out, "value", json_real(dson_property_default(property)));
        json_object_set_new(out, "clamped", json_false());
        json_object_set_new(out, "locked", json_false());
    }
    return out;
}

static json_t *channels_json(const struct dson_node *node)
{
    json_t *out = json_object();
    if (out == NULL)
        return NULL;
    for (int p = 0; p < DSON_PROPERTY_COUNT; p++) {
        enum dson_property property = (enum dson_property)p;
        if (property == DSON_GENERAL_SCALE) {
            json_object_set_new(out, dson_property_name(property),
                                channel_json(&node->channels[dson_slot(property, 0)], property));
            continue;
        }
        json_t *axes = json_object();
        for (int axis = 0; axis < 3; axis++) {
            int slot = dson_slot(property, axis);
            json_object_set_new(axes, dson_slot_axis_name(slot),
                                channel_json(&node->channels[slot], property));
        }
        json_object_set_new(out, dson_property_name(property), axes);
    }
    return out;
}

static json_t *keys_json(const struct cache_node_key *keys, size_t count)
{
    json_t *list = json_array();
    for (size_t i = 0; list != NULL && i < count; i++) {
        char *uri = uri_for_node(keys[i].path, keys[i].node_id);
        json_array_append_new(list, json_string(uri));
        free(uri);
    }
    return list;
}

/* {"as_written", "uri", "resolved"} of a node's source, or JSON null. */
static int source_json(struct cache *cache, const struct dson_node *node, json_t **out)
{
    if (node->source == NULL) {
        *out = json_null();
        return 0;
    }
    json_t *resolved = json_null();
    bool found = false;
    if (node->source_ref.key != NULL) {
        long long file_id = 0;
        char *path = NULL, *id = NULL;
        found = cache_resolve_ref(cache, &node->source_ref, &file_id, &path, &id, NULL) == 1;
        char *uri = found ? uri_for_node(path, id)
                          : uri_for_node(node->source_ref.path, node->source_ref.id);
        if (uri != NULL)
            resolved = json_string(uri);
        free(uri);
        free(path);
        free(id);
    }
    *out = json_pack("{s:s, s:o, s:b}", "as_written", node->source, "uri", resolved, "resolved",
                     found);
    return *out != NULL ? 0 : -1;
}

int catalog_node(struct cache *cache, const char *uri, json_t **answer, struct err *err)
{
    struct located_node where = {0};
    struct dson_node node = {0}, parent = {0};
    struct cache_node_key *children = NULL, *derived = NULL;
    size_t child_count = 0, derived_count = 0;
    char *self_uri = NULL, *parent_uri = NULL, *parent_path = NULL, *key = NULL;
    json_t *out = NULL, *child_list = NULL, *derived_list = NULL, *source = NULL;
    bool parent_found = false;
    int rc = -1;

    if (locate_node(cache, uri, NULL, "uri", &where, err) != 0)
        return -1;
    if (cache_load_node(cache, where.file_id, where.node_id, &node, err) != 0)
        goto out;
    if (node.parent_ref.key != NULL) {
        long long parent_file = 0;
        char *parent_id = NULL;
        int found = cache_resolve_ref(cache, &node.parent_ref, &parent_file, &parent_path,
                                      &parent_id, err);
        if (found < 0)
            goto out;
        parent_uri = found ? uri_for_node(parent_path, parent_id)
                           : uri_for_node(node.parent_ref.path, node.parent_ref.id);
        if (found == 1) {
            int loaded = cache_load_node(cache, parent_file, parent_id, &parent, err);
            free(parent_id);
            if (loaded != 0)
                goto out;
            parent_found = true;
        }
    }
    key = uri_path_key(where.path);
    if (key == NULL ||
        cache_children(cache, key, node.id, node.name, &children, &child_count, err) != 0) {
        if (key == NULL)
            err_nomem(err);
        goto out;
    }
    child_list = keys_json(children, child_count);
    if (cache_derived(cache, key, node.id, node.name, &derived, &derived_count, err) != 0)
        goto out;
    derived_list = keys_json(derived, derived_count);
    if (source_json(cache, &node, &source) != 0) {
        err_nomem(err);
        goto out;
    }
    self_uri = uri_for_node(where.path, node.id);

    json_t *effective;
    if (node.inherits_scale >= 0)
        effective = json_boolean(node.inherits_scale);
    else if (node.parent_ref.key == NULL)
        effective = json_true();
    else if (parent_found)
        effective = json_boolean(dson_default_inherits_scale(node.type, parent.type));
    else
        effective = json_null(); /* depends on a parent that is not in the cache */

    out = json_pack("{s:s?, s:s, s:s, s:s, s:s, s:s?, s:o, s:s?, s:s?, s:b, s:s, s:o, s:o, s:o}",
                    "uri", self_uri, "file", where.path, "id", node.id, "name", node.name, "type",
                    node.type, "label", node.label, "source", source, "parent", parent_uri,
                    "parent_as_written", node.parent, "parent_resolved",
                    node.parent_ref.key == NULL || parent_found, "rotation_order",
                    xform_order_name(node.order), "inherits_scale",
                    node.inherits_scale >= 0 ? json_boolean(node.inherits_scale) : json_null(),
                    "effective_inherits_scale", effective, "children", child_list);
    child_list = NULL;
    source = NULL;
    if (out != NULL) {
        json_object_set_new(out, "derived", derived_list);
        derived_list = NULL;
    }
    if (out == NULL) {
        err_nomem(err);
        goto out;
    }
    json_object_set_new(out, "channels", channels_json(&node));
    if (node.extra != NULL) {
        json_t *extra = json_loads(node.extra, 0, NULL);
        if (extra != NULL)
            json_object_set_new(out, "other_fields", extra);
    }
    *answer = out;
    out = NULL;
    rc = 0;
out:
    json_decref(out);
    json_decref(child_list);
    json_decref(derived_list);
    json_decref(source);
    cache_node_key_array_free(derived, derived_count);
    located_node_free(&where);
    dson_node_free(&node);
    dson_node_free(&parent);
    cache_node_key_array_free(children, child_count);
    free(self_uri);
    free(parent_uri);
    free(parent_path);
    free(key);
    return rc;
}

/* ---- modifiers ------------------------------------------------------------ */

static json_t *optional_real(bool present, double value)
{
    return present ? json_real(value) : json_null();
}

/* The parent the modifier names, as an absolute URI (new), or NULL when it
 * has none; *failed when memory ran out. */
static char *parent_uri(const struct cache_modifier *m, bool *failed)
{
    *failed = false;
    if (m->parent == NULL)
        return NULL;
    char *uri = uri_for_node(m->parent_path, m->parent_id);
    if (uri != NULL && m->parent_by_name) {
        char *named = malloc(strlen(uri) + sizeof "name:");
        if (named != NULL)
            sprintf(named, "name:%s", uri);
        free(uri);
        uri = named;
    }
    *failed = uri == NULL;
    return uri;
}

static json_t *modifier_summary_json(const struct cache_modifier *m)
{
    bool failed;
    char *uri = uri_for_node(m->path, m->id);
    char *parent = parent_uri(m, &failed);
    json_t *out = NULL;
    if (uri != NULL && !failed)
        out = json_pack("{s:s, s:s, s:s, s:s?, s:s?, s:s?, s:s, s:s?, s:s?, s:I}", "uri", uri,
                        "id", m->id, "name", m->name, "label", m->label, "parent", m->parent,
                        "parent_uri", parent, "type", m->type, "region", m->region, "group",
                        m->group, "formula_count", (json_int_t)m->formula_count);
    free(uri);
    free(parent);
    return out;
}

int catalog_file_modifiers(struct cache *cache, const char *path, const char *cursor,
                           const char *limit_text, json_t **answer, struct err *err)
{
    struct cache_file file = {0};
    struct cache_modifier *modifiers = NULL;
    size_t count = 0, limit;
    long long after = 0;
    json_t *list = NULL;
    char *uri = NULL;
    int rc = -1;
    if (parse_limit(limit_text, &limit, err) != 0 || parse_offset_cursor(cursor, &after, err) != 0)
        return -1;
    if (find_file(cache, path, &file, err) != 0)
        return -1;
    /* As for nodes: the cursor is the ordinal of the next modifier. */
    if (cache_list_modifiers(cache, file.file_id, (long)after - 1, limit + 1, &modifiers, &count,
                             err) != 0)
        goto out;
    list = json_array();
    uri = uri_for_node(file.path, NULL);
    if (list == NULL || uri == NULL)
        goto nomem;
    for (size_t i = 0; i < count && i < limit; i++)
        if (json_array_append_new(list, modifier_summary_json(&modifiers[i])) != 0)
            goto nomem;
    json_t *next = count > limit ? json_sprintf("%ld", modifiers[limit].ordinal) : json_null();
    *answer = json_pack("{s:s, s:s, s:o, s:o}", "uri", uri, "path", file.path, "modifiers", list,
                        "next", next);
    list = NULL;
    if (*answer == NULL)
        goto nomem;
    rc = 0;
    goto out;
nomem:
    err_nomem(err);
out:
    json_decref(list);
    free(uri);
    cache_modifier_array_free(modifiers, count);
    cache_file_free(&file);
    return rc;
}

static json_t *modifier_channel_json(const struct cache_modifier *m)
{
    char *target = m->target_channel != NULL ? formula_url_text(&m->target) : NULL;
    json_t *out = NULL;
    if (m->target_channel == NULL || target != NULL)
        out = json_pack("{s:s?, s:s, s:o, s:o, s:o, s:o, s:b, s:b, s:s?, s:s?}", "id",
                        m->channel_id, "type", m->type, "value",
                        optional_real(m->has_value, m->value), "current_value",
                        optional_real(m->has_current_value, m->current_value), "min",
                        optional_real(m->has_min, m->min), "max",
                        optional_real(m->has_max, m->max), "clamped", m->clamped, "locked",
                        m->locked, "target_channel", m->target_channel, "target_uri", target);
    free(target);
    return out;
}

/* A JSON array of the URLs' texts, or NULL out of memory. */
static json_t *url_texts_json(const struct formula_url *urls, size_t count)
{
    json_t *list = json_array();
    for (size_t i = 0; list != NULL && i < count; i++) {
        char *text = formula_url_text(&urls[i]);
        if (text == NULL || json_array_append_new(list, json_string(text)) != 0) {
            json_decref(list);
            list = NULL;
        }
        free(text);
    }
    return list;
}

static json_t *formula_json(const struct cache_formula *f)
{
    json_t *operations = json_loads(f->operations, 0, NULL);
    char *output = formula_url_text(&f->formula.output);
    json_t *inputs = url_texts_json(f->formula.inputs, f->formula.input_count);
    json_t *out = NULL;
    if (operations != NULL && output != NULL && inputs != NULL)
        out = json_pack("{s:s, s:s, s:O, s:s, s:O}", "output", f->output_text, "stage",
                        f->formula.stage == FORMULA_STAGE_MULT ? "mult" : "sum", "operations",
                        operations, "output_uri", output, "inputs", inputs);
    json_decref(operations);
    json_decref(inputs);
    free(output);
    return out;
}

/* The formulas as written and resolved, and the outputs they drive once each. */
static int formulas_json(const struct cache_formula *formulas, size_t count, json_t **list_out,
                         json_t **drives_out)
{
    json_t *list = json_array(), *drives = json_array();
    for (size_t i = 0; list != NULL && drives != NULL && i < count; i++) {
        json_t *entry = formula_json(&formulas[i]);
        json_t *output = json_object_get(entry, "output_uri");
        bool seen = false;
        size_t j;
        json_t *driven;
        json_array_foreach(drives, j, driven) seen = seen || json_equal(driven, output);
        if (entry == NULL || json_array_append_new(list, entry) != 0 ||
            (!seen && json_array_append(drives, output) != 0)) {
            json_decref(list);
            list = NULL;
        }
    }
    if (list == NULL || drives == NULL) {
        json_decref(list);
        json_decref(drives);
        return -1;
    }
    *list_out = list;
    *drives_out = drives;
    return 0;
}

/* FILE#ID of a modifier: *path and *id new (decoded). */
static int parse_modifier_uri(const char *uri, char **path, char **id, struct err *err)
{
    struct uri parsed;
    int rc = -1;
    if (uri_parse_strict(uri, &parsed, err) != 0) {
        err_set_field(err, "uri");
        return -1;
    }
    if (parsed.asset_id == NULL || parsed.asset_id[0] == '\0' || parsed.file_path == NULL ||
        parsed.file_path[0] == '\0' || parsed.node_path != NULL || parsed.property != NULL) {
        err_set(err, ERR_INVALID, "invalid-uri",
                "uri \"%.200s\" is not a modifier URI (expected /path/file.dsf#modifier_id)", uri);
        err_set_field(err, "uri");
        goto out;
    }
    *path = parsed.file_path;
    *id = parsed.asset_id;
    parsed.file_path = parsed.asset_id = NULL;
    rc = 0;
out:
    uri_free(&parsed);
    return rc;
}

int catalog_modifier(struct cache *cache, const char *uri, json_t **answer, struct err *err)
{
    struct cache_file file = {0};
    struct cache_modifier m = {0};
    struct cache_formula *formulas = NULL;
    size_t formula_count = 0;
    char *path = NULL, *id = NULL, *self = NULL, *parent = NULL;
    json_t *out = NULL, *channel = NULL, *list = NULL, *drives = NULL;
    bool failed = false;
    int rc = -1;
    if (parse_modifier_uri(uri, &path, &id, err) != 0)
        return -1;
    if (locate_file(cache, path, true, "uri", &file, err) != 0)
        goto out;
    if (cache_get_modifier(cache, file.file_id, id, &m, err) != 0) {
        if (err != NULL && err->kind == ERR_NOT_FOUND)
            err_set(err, ERR_NOT_FOUND, "modifier-not-found",
                    "uri: file %.200s has no modifier \"%.100s\"", file.path, id);
        err_set_field(err, "uri");
        goto out;
    }
    if (cache_formulas_of_owner(cache, file.file_id, "modifier", m.id, &formulas, &formula_count,
                                err) != 0)
        goto out;
    self = uri_for_node(m.path, m.id);
    parent = parent_uri(&m, &failed);
    channel = modifier_channel_json(&m);
    if (self == NULL || failed || channel == NULL ||
        formulas_json(formulas, formula_count, &list, &drives) != 0)
        goto nomem;
    out = json_pack("{s:s, s:s, s:s, s:s, s:s?, s:s?, s:s?, s:O, s:s?, s:s?, s:I, s:I, s:O, "
                    "s:O}",
                    "uri", self, "file", m.path, "id", m.id, "name", m.name, "label", m.label,
                    "parent", m.parent, "parent_uri", parent, "channel", channel, "region",
                    m.region, "group", m.group, "delta_count", (json_int_t)m.delta_count,
                    "skin_count", (json_int_t)m.skin_count, "formulas", list, "drives", drives);
    if (out == NULL)
        goto nomem;
    *answer = out;
    rc = 0;
    goto out;
nomem:
    err_nomem(err);
out:
    json_decref(channel);
    json_decref(list);
    json_decref(drives);
    cache_formula_array_free(formulas, formula_count);
    cache_modifier_free(&m);
    cache_file_free(&file);
    free(path);
    free(id);
    free(self);
    free(parent);
    return rc;
}

int catalog_unresolved(struct cache *cache, const char *cursor, const char *limit_text,
                       json_t **answer, struct err *err)
{
    struct cache_ref *refs = NULL;
    size_t count = 0, limit;
    long long offset = 0;
    json_t *list = NULL;
    int rc = -1;
    if (parse_limit(limit_text, &limit, err) != 0 ||
        parse_offset_cursor(cursor, &offset, err) != 0)
        return -1;
    if (cache_unresolved(cache, -1, (size_t)offset, limit + 1, &refs, &count, err) != 0)
        return -1;
    list = json_array();
    if (list == NULL)
        goto nomem;
    for (size_t i = 0; i < count && i < limit; i++) {
        json_t *entry = ingest_ref_json(&refs[i]);
        if (entry == NULL || json_array_append_new(list, entry) != 0)
            goto nomem;
    }
    json_t *next = count > limit ? json_sprintf("%lld", offset + (long long)limit) : json_null();
    *answer = json_pack("{s:o, s:o}", "unresolved", list, "next", next);
    list = NULL;
    if (*answer == NULL)
        goto nomem;
    rc = 0;
    goto out;
nomem:
    err_nomem(err);
out:
    json_decref(list);
    cache_ref_array_free(refs, count);
    return rc;
}

/* A sequence number of the change feed: decimal digits, 0 when absent. */
static int parse_since(const char *text, long long *out, struct err *err)
{
    if (text == NULL || text[0] == '\0') {
        *out = 0;
        return 0;
    }
    char *end = NULL;
    errno = 0;
    long long value = all_digits(text) ? strtoll(text, &end, 10) : -1;
    if (errno != 0 || value < 0) {
        err_set(err, ERR_INVALID, "invalid-parameter",
                "since \"%.40s\" must be a sequence number (decimal digits) of the change feed",
                text);
        err_set_field(err, "since");
        return -1;
    }
    *out = value;
    return 0;
}

static json_t *change_json(const struct cache_change *change)
{
    char *uri = uri_for_node(change->path, NULL);
    json_t *out = json_pack("{s:I, s:s, s:s, s:s?, s:s, s:I, s:s}", "seq",
                            (json_int_t)change->seq, "kind", change->kind, "path", change->path,
                            "uri", uri, "sha256", change->sha256, "generation",
                            (json_int_t)change->generation, "at", change->at);
    free(uri);
    return out;
}

int catalog_changes(struct cache *cache, const char *since_text, const char *limit_text,
                    json_t **answer, bool *caught_up, struct err *err)
{
    struct cache_change *changes = NULL;
    struct cache_change_bounds bounds;
    size_t count = 0, limit;
    long long since;
    json_t *list = NULL;
    int rc = -1;
    if (parse_since(since_text, &since, err) != 0 || parse_limit(limit_text, &limit, err) != 0)
        return -1;
    /* The bounds and the page from one version of the cache. */
    if (cache_read_begin(cache, err) != 0)
        return -1;
    if (cache_change_bounds(cache, &bounds, err) != 0)
        goto out;
    if (since < bounds.oldest - 1) {
        err_set(err, ERR_GONE, "changes-pruned",
                "the changes after %lld are no longer kept: the oldest kept is %lld (the "
                "cache keeps the last --max-change-log); start again from a snapshot or the "
                "file list, then from \"latest\"",
                since, bounds.oldest);
        err_set_field(err, "since");
        err_add_extra(err, "oldest", json_integer(bounds.oldest));
        err_add_extra(err, "latest", json_integer(bounds.latest));
        err_add_extra(err, "cache_id", json_string(bounds.cache_id));
        goto out;
    }
    if (cache_list_changes(cache, since, limit, &changes, &count, err) != 0)
        goto out;
    list = json_array();
    if (list == NULL)
        goto nomem;
    for (size_t i = 0; i < count; i++)
        if (json_array_append_new(list, change_json(&changes[i])) != 0)
            goto nomem;
    long long next = count > 0 ? changes[count - 1].seq : since;
    *answer = json_pack("{s:s, s:o, s:I, s:I, s:I}", "cache_id", bounds.cache_id, "changes",
                        list, "next", (json_int_t)next, "latest", (json_int_t)bounds.latest,
                        "oldest", (json_int_t)bounds.oldest);
    list = NULL;
    if (*answer == NULL)
        goto nomem;
    /* Nothing newer, and `since` is where the feed is: what a long poll
     * waits on. A `since` past the latest (a rebuilt cache) is answered at
     * once, so that the client sees cache_id. */
    *caught_up = count == 0 && since == bounds.latest;
    rc = 0;
    goto out;
nomem:
    err_nomem(err);
out:
    cache_read_end(cache);
    json_decref(list);
    cache_change_array_free(changes, count);
    return rc;
}
