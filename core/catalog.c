/*
 * catalog: JSON views of files and nodes for browsing the cache.
 */
#include "catalog.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>

#include "ingest.h"
#include "locate.h"
#include "uri.h"

static int parse_limit(const char *text, size_t *out, struct err *err)
{
    if (text == NULL || text[0] == '\0') {
        *out = CATALOG_PAGE_DEFAULT;
        return 0;
    }
    char *end = NULL;
    errno = 0;
    long long value = strtoll(text, &end, 10);
    if (errno != 0 || end == text || *end != '\0' || value < 1 || value > CATALOG_PAGE_MAX) {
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
    long long value = strtoll(text, &end, 10);
    if (errno != 0 || end == text || *end != '\0' || value < 0) {
        err_set(err, ERR_INVALID, "invalid-parameter",
                "cursor \"%.40s\" is not one this server handed out", text);
        err_set_field(err, "cursor");
        return -1;
    }
    *out = value;
    return 0;
}

static json_t *file_json(const struct cache_file *file)
{
    char *uri = uri_for_node(file->path, NULL);
    json_t *out = json_pack(
        "{s:s?, s:s, s:s, s:I, s:I, s:s, s:s?, s:s?, s:s?, s:I, s:I, s:s}", "uri", uri, "path",
        file->path, "sha256", file->sha256, "bytes", (json_int_t)file->bytes, "inflated_bytes",
        (json_int_t)file->inflated_bytes, "encoding", file->encoding, "file_version",
        file->file_version, "asset_id", file->asset_id, "asset_type", file->asset_type, "nodes",
        (json_int_t)file->node_count, "generation", (json_int_t)file->generation, "ingested_at",
        file->ingested_at);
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
        if (json_array_append_new(list, file_json(&files[i])) != 0)
            goto nomem;
    if (count > limit && (next = uri_path_key(files[limit - 1].path)) == NULL)
        goto nomem;
    *answer = json_pack("{s:o, s:s?}", "files", list, "next", next);
    list = NULL;
    if (*answer == NULL)
        goto nomem;
    rc = 0;
    goto out;
nomem:
    err_nomem(err);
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
    int truncated = 0, rc = -1;
    if (find_file(cache, path, &file, err) != 0)
        return -1;
    if (ingest_unresolved_json(cache, file.file_id, &unresolved, &truncated, err) != 0)
        goto out;
    *answer = file_json(&file);
    if (*answer == NULL) {
        err_nomem(err);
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
