/*
 * catalog: JSON views of files and nodes for browsing the cache.
 */
#include "catalog.h"

#include <ctype.h>
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "hex.h"
#include "ingest.h"
#include "resolve.h"
#include "uri.h"
#include "utf8.h"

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
    json_t *out = json_pack_ex(
        jerr, 0, "{s:s?, s:s, s:s, s:I, s:I, s:s, s:s?, s:s?, s:s?, s:I, s:I, s:I, s:I, s:s}",
        "uri", uri, "path", file->path, "sha256", file->sha256, "bytes", (json_int_t)file->bytes,
        "inflated_bytes", (json_int_t)file->inflated_bytes, "encoding", file->encoding,
        "file_version", file->file_version, "asset_id", file->asset_id, "asset_type",
        file->asset_type, "nodes", (json_int_t)file->node_count, "modifiers",
        (json_int_t)file->modifier_count, "formulas", (json_int_t)file->formula_count, "generation",
        (json_int_t)file->generation, "ingested_at", file->ingested_at);
    free(uri);
    return out;
}

/* Two decimal digits at `p`, or -1. */
static int two_digits(const char *p)
{
    return isdigit((unsigned char)p[0]) && isdigit((unsigned char)p[1])
               ? (p[0] - '0') * 10 + (p[1] - '0')
               : -1;
}

/*
 * An RFC 3339 date-time as ingested_at is stored (UTC, milliseconds, "Z"),
 * so that the text comparison is the time comparison. Fractions finer than
 * a millisecond are dropped, which keeps the bound inclusive of the
 * millisecond the stored time names.
 */
static int parse_since(const char *text, char out[32], struct err *err)
{
    const char *p = text;
    int year = -1, month = -1, day = -1, hour = -1, minute = -1, second = -1, offset = 0,
        millis = 0;
    if (strlen(text) < 19)
        p = "x"; /* too short to read the fields below: refused */
    else if (isdigit((unsigned char)p[0]) && isdigit((unsigned char)p[1]) &&
             isdigit((unsigned char)p[2]) && isdigit((unsigned char)p[3]) && p[4] == '-' &&
             p[7] == '-' && (p[10] == 'T' || p[10] == 't') && p[13] == ':' && p[16] == ':')
        year = (p[0] - '0') * 1000 + (p[1] - '0') * 100 + (p[2] - '0') * 10 + (p[3] - '0');
    if (year >= 0) {
        month = two_digits(p + 5);
        day = two_digits(p + 8);
        hour = two_digits(p + 11);
        minute = two_digits(p + 14);
        second = two_digits(p + 17);
        p += 19;
    }
    bool ok = year >= 0 && month >= 1 && month <= 12 && day >= 1 && day <= 31 && hour >= 0 &&
              hour <= 23 && minute >= 0 && minute <= 59 && second >= 0 && second <= 60;
    if (ok && *p == '.') {
        int digits = 0;
        for (p++; isdigit((unsigned char)*p); p++, digits++)
            if (digits < 3)
                millis = millis * 10 + (*p - '0');
        for (int d = digits; d < 3; d++)
            millis *= 10;
        ok = digits > 0;
    }
    if (ok && (*p == 'Z' || *p == 'z')) {
        p++;
    } else if (ok && (*p == '+' || *p == '-' || *p == ' ')) {
        int oh = two_digits(p + 1),
            om = p[1] != '\0' && p[2] != '\0' && p[3] == ':' ? two_digits(p + 4) : -1;
        ok = oh >= 0 && oh <= 23 && om >= 0 && om <= 59;
        if (ok)
            offset = (*p == '-' ? -1 : 1) * (oh * 60 + om);
        p += ok ? 6 : 0;
    } else {
        ok = false;
    }
    /* A leap second is the last instant of its minute here: timegm would
     * carry it into the next day's first second. */
    if (ok && second == 60) {
        second = 59;
        millis = 999;
    }
    struct tm when = {0};
    when.tm_year = year - 1900;
    when.tm_mon = month - 1;
    when.tm_mday = day;
    when.tm_hour = hour;
    when.tm_min = minute;
    when.tm_sec = second;
    time_t seconds = ok && *p == '\0' ? timegm(&when) : (time_t)-1;
    /* timegm carries 31 April into May: a day the month does not have. */
    struct tm back;
    ok = ok && *p == '\0' && seconds != (time_t)-1 && gmtime_r(&seconds, &back) != NULL &&
         back.tm_mday == day;
    if (ok) {
        seconds -= (time_t)offset * 60;
        ok = gmtime_r(&seconds, &back) != NULL && back.tm_year + 1900 <= 9999 &&
             back.tm_year + 1900 >= 0;
    }
    if (!ok) {
        err_set(err, ERR_INVALID, "invalid-parameter",
                "since \"%.60s\" is not an RFC 3339 date-time such as 2024-05-01T12:00:00Z", text);
        err_set_field(err, "since");
        return -1;
    }
    (void)snprintf(out, 32, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", back.tm_year + 1900,
                   back.tm_mon + 1, back.tm_mday, back.tm_hour, back.tm_min, back.tm_sec, millis);
    return 0;
}

int catalog_files(struct cache *cache, const char *cursor, const char *limit_text, json_t **answer,
                  struct err *err)
{
    return catalog_files_filtered(cache, cursor, limit_text, NULL, NULL, answer, err);
}

int catalog_files_filtered(struct cache *cache, const char *cursor, const char *limit_text,
                           const char *type, const char *since, json_t **answer, struct err *err)
{
    struct cache_file *files = NULL;
    size_t count = 0, limit;
    json_t *list = NULL;
    char *next = NULL, since_text[32];
    json_error_t jerr = {0};
    int rc = -1;
    if (parse_limit(limit_text, &limit, err) != 0)
        return -1;
    /* Every "next" is a stored path, and those are UTF-8. */
    if (cursor != NULL && utf8_check(cursor, strlen(cursor), "the cursor", "cursor", err) != 0)
        return -1;
    if (type != NULL && type[0] == '\0')
        type = NULL;
    if (type != NULL && utf8_check(type, strlen(type), "type", "type", err) != 0)
        return -1;
    if (since != NULL && since[0] == '\0')
        since = NULL;
    if (since != NULL && parse_since(since, since_text, err) != 0)
        return -1;
    /* One extra row tells whether another page exists. */
    if (cache_list_files_filtered(cache, cursor, type, since != NULL ? since_text : NULL, limit + 1,
                                  &files, &count, err) != 0)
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

/* File views answer from the cache as it is: no on-demand ingests. */
static int find_file(struct cache *cache, const char *path, struct cache_file *file,
                     struct err *err)
{
    return resolve_file(cache, path, false, NULL, file, err);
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
    json_t *out = json_pack("{s:s?, s:s, s:s, s:s, s:s, s:s?, s:s?}", "uri", uri, "kind",
                            "definition", "id", node->id, "name", node->name, "type", node->type,
                            "label", node->label, "parent", node->parent);
    free(uri);
    return out;
}

/* The URI of an instance's definition (new): resolved when its URL could
 * be read, else as written. NULL when memory ran out. */
static char *definition_uri(const char *url, const struct dson_ref *ref)
{
    return ref->key != NULL ? uri_for_node(ref->path, ref->id) : strdup(url);
}

/* 1 when the definition `ref` names is in the cache, 0 when not (a stand-in), -1 on error. */
static int definition_present(struct cache *cache, const struct dson_ref *ref, struct err *err)
{
    if (ref->key == NULL)
        return 0;
    long long file_id = 0;
    char *path = NULL, *id = NULL;
    int found = cache_resolve_ref(cache, ref, &file_id, &path, &id, err);
    free(path);
    free(id);
    return found;
}

/* A definition or an instance as lists show it; with `file`, its file's path too. */
static int hit_json(struct cache *cache, const struct cache_hit *hit, bool file, json_t **out,
                    struct err *err)
{
    char *uri = uri_for_node(hit->path, hit->id);
    char *definition = hit->instance ? definition_uri(hit->url, &hit->url_ref) : NULL;
    int present = hit->instance ? definition_present(cache, &hit->url_ref, err) : 1;
    int rc = -1;
    *out = NULL;
    if (present < 0)
        goto out;
    if (uri == NULL || (hit->instance && definition == NULL))
        goto nomem;
    *out = json_pack("{s:s, s:s, s:s, s:s?, s:s?, s:s?, s:s?}", "uri", uri, "kind",
                     hit->instance ? "instance" : "definition", "id", hit->id, "name", hit->name,
                     "label", hit->label, "type", hit->type, "parent", hit->parent);
    if (*out == NULL)
        goto nomem;
    if (file && json_object_set_new(*out, "file", json_string(hit->path)) != 0)
        goto nomem;
    if (hit->instance && (json_object_set_new(*out, "definition", json_string(definition)) != 0 ||
                          json_object_set_new(*out, "stand_in", json_boolean(!present)) != 0))
        goto nomem;
    rc = 0;
    goto out;
nomem:
    err_nomem(err);
out:
    if (rc != 0) {
        json_decref(*out);
        *out = NULL;
    }
    free(uri);
    free(definition);
    return rc;
}

static int append_hits(struct cache *cache, json_t *list, const struct cache_hit *hits,
                       size_t count, bool file, struct err *err)
{
    for (size_t i = 0; i < count; i++) {
        json_t *entry = NULL;
        if (hit_json(cache, &hits[i], file, &entry, err) != 0)
            return -1;
        if (json_array_append_new(list, entry) != 0)
            return err_nomem(err);
    }
    return 0;
}

/* A file listing's cursor: the ordinal of the next definition ("12"), or
 * of the next instance ("i12"). */
static int parse_file_cursor(const char *text, bool *instances, long long *ordinal, struct err *err)
{
    *instances = text != NULL && text[0] == 'i';
    if (*instances && text[1] == '\0') {
        err_set(err, ERR_INVALID, "invalid-parameter",
                "cursor \"%.40s\" is not one this server handed out", text);
        err_set_field(err, "cursor");
        return -1;
    }
    return parse_offset_cursor(*instances ? text + 1 : text, ordinal, err);
}

int catalog_file_nodes(struct cache *cache, const char *path, const char *cursor,
                       const char *limit_text, json_t **answer, struct err *err)
{
    struct cache_file file = {0};
    struct dson_node *nodes = NULL;
    struct cache_hit *instances = NULL;
    size_t count = 0, instance_count = 0, limit;
    long long after = 0;
    bool in_instances = false;
    json_t *list = NULL, *next = NULL;
    char *uri = NULL;
    int rc = -1;
    if (parse_limit(limit_text, &limit, err) != 0 ||
        parse_file_cursor(cursor, &in_instances, &after, err) != 0)
        return -1;
    if (find_file(cache, path, &file, err) != 0)
        return -1;
    list = json_array();
    uri = uri_for_node(file.path, NULL);
    if (list == NULL || uri == NULL)
        goto nomem;
    /* Cursors are the ordinal of the next entry; ordinals start at 0. */
    size_t room = limit;
    if (!in_instances) {
        if (cache_list_nodes(cache, file.file_id, (long)after - 1, limit + 1, &nodes, &count,
                             err) != 0)
            goto out;
        for (size_t i = 0; i < count && i < limit; i++)
            if (json_array_append_new(list, node_summary_json(file.path, &nodes[i])) != 0)
                goto nomem;
        if (count > limit && (next = json_sprintf("%ld", nodes[limit].ordinal)) == NULL)
            goto nomem;
        room = count > limit ? 0 : limit - count;
        after = 0;
    }
    if (next == NULL) {
        /* One more than fits tells whether a page of instances follows. */
        if (cache_list_instances(cache, file.file_id, (long)after - 1, room + 1, &instances,
                                 &instance_count, err) != 0)
            goto out;
        size_t shown = instance_count < room ? instance_count : room;
        if (append_hits(cache, list, instances, shown, false, err) != 0)
            goto out;
        next = instance_count > room ? json_sprintf("i%ld", instances[room].ordinal) : json_null();
    }
    *answer = json_pack("{s:s, s:s, s:o, s:o}", "uri", uri, "path", file.path, "nodes", list,
                        "next", next);
    list = next = NULL;
    if (*answer == NULL)
        goto nomem;
    rc = 0;
    goto out;
nomem:
    err_nomem(err);
out:
    json_decref(list);
    json_decref(next);
    free(uri);
    cache_node_array_free(nodes, count);
    cache_hit_array_free(instances, instance_count);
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

/* A JSON value from stored JSON text (new), or JSON null when there is none. */
static json_t *stored_json(const char *text)
{
    json_t *value = text != NULL ? json_loads(text, 0, NULL) : NULL;
    return value != NULL ? value : json_null();
}

/* Scene instance `instance_id` of `file` in full. */
static int instance_json(struct cache *cache, const struct cache_file *file,
                         const char *instance_id, json_t **answer, struct err *err)
{
    struct dson_instance instance = {0};
    struct cache_hit *children = NULL;
    size_t child_count = 0;
    char *self = NULL, *definition = NULL, *parent = NULL;
    json_t *out = NULL, *child_list = NULL;
    int rc = -1;
    if (cache_get_instance(cache, file->file_id, instance_id, &instance, err) != 0 ||
        cache_instance_children(cache, file->file_id, instance_id, &children, &child_count, err) !=
            0)
        goto out;
    int present = definition_present(cache, &instance.url_ref, err);
    if (present < 0)
        goto out;
    self = uri_for_node(file->path, instance.id);
    definition = definition_uri(instance.url, &instance.url_ref);
    parent = instance.parent_id != NULL ? uri_for_node(file->path, instance.parent_id) : NULL;
    child_list = json_array();
    if (self == NULL || definition == NULL || (instance.parent_id != NULL && parent == NULL) ||
        child_list == NULL)
        goto nomem;
    for (size_t i = 0; i < child_count; i++) {
        char *child = uri_for_node(file->path, children[i].id);
        if (child == NULL || json_array_append_new(child_list, json_string(child)) != 0) {
            free(child);
            goto nomem;
        }
        free(child);
    }
    out = json_pack("{s:s, s:s, s:s, s:s, s:s?, s:s?, s:s?, s:s, s:s, s:b, s:s?, s:s?, s:b, "
                    "s:s?, s:s?, s:o, s:o, s:o, s:O}",
                    "uri", self, "kind", "instance", "file", file->path, "id", instance.id, "name",
                    instance.name, "label", instance.label, "type", instance.type, "definition",
                    definition, "definition_as_written", instance.url, "stand_in", !present,
                    "parent", parent, "parent_as_written", instance.parent, "parent_in_place",
                    instance.parent_in_place, "conform_target", instance.conform_target,
                    "rotation_order", instance.rotation_order, "inherits_scale",
                    instance.inherits_scale >= 0 ? json_boolean(instance.inherits_scale)
                                                 : json_null(),
                    "preview", stored_json(instance.preview), "overrides",
                    instance.channels != NULL ? stored_json(instance.channels) : json_object(),
                    "children", child_list);
    if (out == NULL)
        goto nomem;
    *answer = out;
    rc = 0;
    goto out;
nomem:
    err_nomem(err);
out:
    json_decref(child_list);
    dson_instance_free(&instance);
    cache_hit_array_free(children, child_count);
    free(self);
    free(definition);
    free(parent);
    return rc;
}

/*
 * 1 and *answer when `uri` names a scene instance, 0 when it names
 * something else (a definition, or nothing: resolve_node says which), -1 on
 * error. The file is looked up as resolve_node would, ingesting it from a
 * content root when it is not in the cache.
 */
static int instance_answer(struct cache *cache, const char *uri, json_t **answer, struct err *err)
{
    struct uri parsed;
    struct cache_file file = {0};
    struct err probe;
    int rc = 0;
    err_init(&probe);
    if (uri_parse_strict(uri, &parsed, NULL) != 0)
        return 0;
    if (parsed.asset_id == NULL || parsed.asset_id[0] == '\0' || parsed.file_path == NULL ||
        parsed.file_path[0] == '\0' || parsed.node_path != NULL || parsed.property != NULL ||
        resolve_file(cache, parsed.file_path, true, "uri", &file, &probe) != 0)
        goto out;
    rc = cache_has_instance(cache, file.file_id, parsed.asset_id, err);
    if (rc == 1 && instance_json(cache, &file, parsed.asset_id, answer, err) != 0)
        rc = -1;
out:
    err_free(&probe);
    uri_free(&parsed);
    cache_file_free(&file);
    return rc;
}

int catalog_node(struct cache *cache, const char *uri, json_t **answer, struct err *err)
{
    int instance = instance_answer(cache, uri, answer, err);
    if (instance != 0)
        return instance > 0 ? 0 : -1;
    struct resolved_node where = {0};
    struct dson_node node = {0}, parent = {0};
    struct cache_node_key *children = NULL, *derived = NULL;
    size_t child_count = 0, derived_count = 0;
    char *self_uri = NULL, *parent_uri = NULL, *parent_path = NULL, *key = NULL;
    json_t *out = NULL, *child_list = NULL, *derived_list = NULL, *source = NULL;
    bool parent_found = false;
    int rc = -1;

    if (resolve_node(cache, uri, NULL, "uri", &where, err) != 0)
        return -1;
    if (cache_get_node(cache, where.file_id, where.node_id, &node, err) != 0)
        goto out;
    if (node.parent_ref.key != NULL) {
        long long parent_file = 0;
        char *parent_id = NULL;
        int found =
            cache_resolve_ref(cache, &node.parent_ref, &parent_file, &parent_path, &parent_id, err);
        if (found < 0)
            goto out;
        parent_uri = found ? uri_for_node(parent_path, parent_id)
                           : uri_for_node(node.parent_ref.path, node.parent_ref.id);
        if (found == 1) {
            int got = cache_get_node(cache, parent_file, parent_id, &parent, err);
            free(parent_id);
            if (got != 0)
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
        json_object_set_new(out, "kind", json_string("definition"));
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
    resolved_node_free(&where);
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
            (void)sprintf(named, "name:%s", uri);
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
        out = json_pack("{s:s, s:s, s:s, s:s?, s:s?, s:s?, s:s, s:s?, s:s?, s:I}", "uri", uri, "id",
                        m->id, "name", m->name, "label", m->label, "parent", m->parent,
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
        out =
            json_pack("{s:s?, s:s, s:o, s:o, s:o, s:o, s:b, s:b, s:s?, s:s?}", "id", m->channel_id,
                      "type", m->type, "value", optional_real(m->has_value, m->value),
                      "current_value", optional_real(m->has_current_value, m->current_value), "min",
                      optional_real(m->has_min, m->min), "max", optional_real(m->has_max, m->max),
                      "clamped", m->clamped, "locked", m->locked, "target_channel",
                      m->target_channel, "target_uri", target);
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
    if (resolve_file(cache, path, true, "uri", &file, err) != 0)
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

/* ---- search ------------------------------------------------------------- */

/* One filter as given: exact, or a prefix (the value ended in '*'). */
struct term {
    bool given;
    bool prefix;
    char *low;  /* the text (lower-cased for labels) */
    char *high; /* low itself, or low "\xff" for a prefix */
};

static void term_free(struct term *term)
{
    free(term->low);
    free(term->high);
    memset(term, 0, sizeof *term);
}

static int term_empty(const char *field, struct err *err)
{
    err_set(err, ERR_INVALID, "invalid-parameter",
            "%s is empty: give a text, or a prefix followed by '*' (\"lShldr*\")", field);
    err_set_field(err, field);
    return -1;
}

/* `text` as the range of an exact match or, with `prefix`, of a prefix. */
static int term_set(struct term *term, const char *text, size_t len, bool prefix, struct err *err)
{
    term->given = true;
    term->prefix = prefix;
    term->low = strndup(text, len);
    term->high = malloc(len + 2);
    if (term->low == NULL || term->high == NULL)
        return err_nomem(err);
    memcpy(term->high, text, len);
    /* No UTF-8 text holds 0xff: [p, p 0xff] is exactly what starts with p. */
    if (prefix)
        term->high[len++] = '\xff';
    term->high[len] = '\0';
    return 0;
}

static int parse_term(const char *value, const char *field, bool lower_case, struct term *out,
                      struct err *err)
{
    memset(out, 0, sizeof *out);
    if (value == NULL)
        return 0;
    size_t len = strlen(value);
    if (utf8_check(value, len, field, field, err) != 0)
        return -1;
    bool prefix = len > 0 && value[len - 1] == '*';
    if (prefix)
        len--;
    if (len == 0)
        return term_empty(field, err);
    if (term_set(out, value, len, prefix, err) != 0)
        return -1;
    for (size_t i = 0; lower_case && i < len; i++)
        out->low[i] = out->high[i] = (char)tolower((unsigned char)out->low[i]);
    return 0;
}

/* `file` as a range of path keys: a content path written as URIs write it
 * ("/data/Daz%203D/Genesis%209/Base/Genesis9.dsf"), or a prefix of one
 * ending in '*' ("/data/Daz%203D/" then '*'), matched case-insensitively. */
static int parse_file_term(const char *value, struct term *out, struct err *err)
{
    struct uri parsed = {0};
    char *text = NULL, *normalized = NULL, *key = NULL;
    int rc = -1;
    memset(out, 0, sizeof *out);
    if (value == NULL)
        return 0;
    size_t len = strlen(value);
    bool prefix = len > 0 && value[len - 1] == '*';
    if (prefix)
        len--;
    if (len == 0)
        return term_empty("file", err);
    text = strndup(value, len);
    if (text == NULL)
        return err_nomem(err);
    if (uri_parse_strict(text, &parsed, err) != 0) {
        err_set_field(err, "file");
        goto out;
    }
    if (parsed.file_path == NULL || parsed.file_path[0] == '\0' || parsed.asset_id != NULL ||
        parsed.property != NULL || parsed.node_path != NULL) {
        err_set(err, ERR_INVALID, "invalid-parameter",
                "file \"%.200s\" is not a content path (/data/.../Figure.dsf, or a prefix of "
                "one ending in '*')",
                value);
        err_set_field(err, "file");
        goto out;
    }
    if (uri_normalize_path(parsed.file_path, NULL, &normalized, err) != 0) {
        err_set_field(err, "file");
        goto out;
    }
    key = uri_path_key(normalized);
    if (key == NULL) {
        err_nomem(err);
        goto out;
    }
    /* A prefix "/data/Demo/" is the folder's files, not "/data/Demo2.dsf":
     * keep the '/' that normalising drops. */
    size_t key_len = strlen(key);
    char last = parsed.file_path[strlen(parsed.file_path) - 1];
    bool folder = prefix && (last == '/' || last == '\\') && key[key_len - 1] != '/';
    char *with_slash = NULL;
    if (folder) {
        with_slash = malloc(key_len + 2);
        if (with_slash == NULL) {
            err_nomem(err);
            goto out;
        }
        memcpy(with_slash, key, key_len);
        with_slash[key_len++] = '/';
        with_slash[key_len] = '\0';
    }
    rc = term_set(out, folder ? with_slash : key, key_len, prefix, err);
    free(with_slash);
out:
    uri_free(&parsed);
    free(text);
    free(normalized);
    free(key);
    return rc;
}

static const char search_by_letters[] = "nltf"; /* by cache_search_by */

/* Where a search's page starts: the phase (0 definitions, 1 instances),
 * and the keyset of the last row shown when it is within that phase. */
struct search_cursor {
    int phase;
    char *after_sort; /* NULL: the phase from its start */
    long long after_file;
    long after_ordinal;
};

static int invalid_cursor(const char *text, const char *why, struct err *err)
{
    err_set(err, ERR_INVALID, "invalid-parameter", "cursor \"%.60s\" %s", text, why);
    err_set_field(err, "cursor");
    return -1;
}

/* "dn" / "in" (a phase from its start) or "dn.HEX.FILE.ORDINAL": phase,
 * the walked index's letter, then the last row's sort text in hex, its
 * file id and its ordinal. */
static int parse_search_cursor(const char *text, enum cache_search_by by, struct search_cursor *out,
                               struct err *err)
{
    memset(out, 0, sizeof *out);
    if (text == NULL || text[0] == '\0')
        return 0;
    if ((text[0] != 'd' && text[0] != 'i') || text[1] == '\0' ||
        strchr(search_by_letters, text[1]) == NULL)
        return invalid_cursor(text, "is not one this server handed out", err);
    if (text[1] != search_by_letters[by])
        return invalid_cursor(text, "belongs to a search with other filters", err);
    out->phase = text[0] == 'i';
    if (text[2] == '\0')
        return 0;
    const char *hex = text + 3, *dot = text[2] == '.' ? strchr(hex, '.') : NULL;
    size_t hex_len = dot != NULL ? (size_t)(dot - hex) : 0;
    char *file_end = NULL, *ordinal_end = NULL;
    if (dot == NULL || hex_len % 2 != 0 || !isdigit((unsigned char)dot[1]))
        return invalid_cursor(text, "is not one this server handed out", err);
    errno = 0;
    long long file = strtoll(dot + 1, &file_end, 10);
    long ordinal = file_end[0] == '.' && isdigit((unsigned char)file_end[1])
                       ? strtol(file_end + 1, &ordinal_end, 10)
                       : -1;
    if (errno != 0 || ordinal < 0 || ordinal_end == NULL || *ordinal_end != '\0')
        return invalid_cursor(text, "is not one this server handed out", err);
    out->after_sort = malloc(hex_len / 2 + 1);
    if (out->after_sort == NULL)
        return err_nomem(err);
    for (size_t i = 0; i < hex_len; i += 2) {
        int high = hex_value(hex[i]), low = hex_value(hex[i + 1]);
        if (high < 0 || low < 0 || (high == 0 && low == 0)) {
            free(out->after_sort);
            out->after_sort = NULL;
            return invalid_cursor(text, "is not one this server handed out", err);
        }
        out->after_sort[i / 2] = (char)(high * 16 + low);
    }
    out->after_sort[hex_len / 2] = '\0';
    out->after_file = file;
    out->after_ordinal = ordinal;
    return 0;
}

/* The cursor after `hit` (NULL: phase `phase` from its start), as JSON. */
static json_t *search_cursor_json(int phase, enum cache_search_by by, const struct cache_hit *hit)
{
    static const char hex[] = "0123456789abcdef";
    char head[3] = {phase ? 'i' : 'd', search_by_letters[by], '\0'};
    if (hit == NULL)
        return json_string(head);
    const char *sort = hit->sort != NULL ? hit->sort : "";
    size_t len = strlen(sort);
    char *text = malloc(len * 2 + 64);
    if (text == NULL)
        return NULL;
    char *at = text + snprintf(text, 4, "%s.", head);
    for (size_t i = 0; i < len; i++) {
        *at++ = hex[(unsigned char)sort[i] >> 4];
        *at++ = hex[(unsigned char)sort[i] & 15];
    }
    (void)snprintf(at, 48, ".%lld.%ld", hit->file_id, hit->ordinal);
    json_t *out = json_string(text);
    free(text);
    return out;
}

int catalog_search(struct cache *cache, const struct catalog_search_params *params, json_t **answer,
                   struct err *err)
{
    struct term name = {0}, label = {0}, type = {0}, file = {0};
    struct search_cursor cursor = {0};
    struct cache_hit *hits = NULL;
    size_t hit_count = 0, limit;
    json_t *list = NULL, *next = NULL;
    int rc = -1;
    if (parse_limit(params->limit, &limit, err) != 0)
        return -1;
    int first_phase = 0, last_phase = 1;
    if (params->kind != NULL && strcmp(params->kind, "definition") == 0) {
        last_phase = 0;
    } else if (params->kind != NULL && strcmp(params->kind, "instance") == 0) {
        first_phase = 1;
    } else if (params->kind != NULL) {
        err_set(err, ERR_INVALID, "invalid-parameter",
                "kind \"%.40s\" is neither \"definition\" nor \"instance\"", params->kind);
        err_set_field(err, "kind");
        return -1;
    }
    if (parse_term(params->name, "name", false, &name, err) != 0 ||
        parse_term(params->label, "label", true, &label, err) != 0 ||
        parse_term(params->type, "type", false, &type, err) != 0 ||
        parse_file_term(params->file, &file, err) != 0)
        goto out;
    enum cache_search_by by;
    if (name.given && !name.prefix)
        by = CACHE_BY_NAME;
    else if (label.given && !label.prefix)
        by = CACHE_BY_LABEL;
    else if (file.given && !file.prefix)
        by = CACHE_BY_FILE;
    else if (name.given)
        by = CACHE_BY_NAME;
    else if (label.given)
        by = CACHE_BY_LABEL;
    else if (file.given)
        by = CACHE_BY_FILE;
    else if (type.given)
        by = CACHE_BY_TYPE;
    else {
        err_set(err, ERR_INVALID, "invalid-parameter",
                "give ?uri=FILE%%23ID for one node, or search with name, label, type or file");
        err_set_field(err, "uri");
        goto out;
    }
    if (parse_search_cursor(params->cursor, by, &cursor, err) != 0)
        goto out;
    bool has_cursor = params->cursor != NULL && params->cursor[0] != '\0';
    if (!has_cursor) {
        cursor.phase = first_phase;
    } else if (cursor.phase < first_phase || cursor.phase > last_phase) {
        invalid_cursor(params->cursor, "belongs to a search of another kind", err);
        goto out;
    }
    list = json_array();
    if (list == NULL)
        goto nomem;
    size_t room = limit;
    for (int phase = cursor.phase; phase <= last_phase && next == NULL; phase++) {
        bool continuing = phase == cursor.phase && cursor.after_sort != NULL;
        struct cache_search search = {
            .instances = phase == 1,
            .by = by,
            .name = {name.low, name.high},
            .label = {label.low, label.high},
            .type = {type.low, type.high},
            .file = {file.low, file.high},
            .after_sort = continuing ? cursor.after_sort : NULL,
            .after_file = cursor.after_file,
            .after_ordinal = cursor.after_ordinal,
            .limit = room + 1, /* one more than fits says whether more follow */
        };
        if (cache_search_nodes(cache, &search, &hits, &hit_count, err) != 0)
            goto out;
        size_t shown = hit_count < room ? hit_count : room;
        if (append_hits(cache, list, hits, shown, true, err) != 0)
            goto out;
        if (hit_count > room) {
            next = search_cursor_json(phase, by, room > 0 ? &hits[room - 1] : NULL);
            if (next == NULL)
                goto nomem;
        }
        room -= shown;
        cache_hit_array_free(hits, hit_count);
        hits = NULL;
        hit_count = 0;
    }
    *answer = json_pack("{s:o, s:o}", "nodes", list, "next", next != NULL ? next : json_null());
    list = next = NULL;
    if (*answer == NULL)
        goto nomem;
    rc = 0;
    goto out;
nomem:
    err_nomem(err);
out:
    json_decref(list);
    json_decref(next);
    cache_hit_array_free(hits, hit_count);
    free(cursor.after_sort);
    term_free(&name);
    term_free(&label);
    term_free(&type);
    term_free(&file);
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
    if (parse_limit(limit_text, &limit, err) != 0 || parse_offset_cursor(cursor, &offset, err) != 0)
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
static int parse_change_since(const char *text, long long *out, struct err *err)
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
    json_t *out =
        json_pack("{s:I, s:s, s:s, s:s?, s:s, s:I, s:s}", "seq", (json_int_t)change->seq, "kind",
                  change->kind, "path", change->path, "uri", uri, "sha256", change->sha256,
                  "generation", (json_int_t)change->generation, "at", change->at);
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
    if (parse_change_since(since_text, &since, err) != 0 ||
        parse_limit(limit_text, &limit, err) != 0)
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
    *answer = json_pack("{s:s, s:o, s:I, s:I, s:I}", "cache_id", bounds.cache_id, "changes", list,
                        "next", (json_int_t)next, "latest", (json_int_t)bounds.latest, "oldest",
                        (json_int_t)bounds.oldest);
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
