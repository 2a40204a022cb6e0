/*
 * hierarchy: walk the cache for the nodes a transform query needs (see
 * hierarchy.h): definitions and their subtrees across files, ancestors,
 * scenes with their instances, stand-ins and followers.
 */
#define _GNU_SOURCE
#include "hierarchy.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "locate.h"
#include "uri.h"
#include "xform.h"

static uint64_t hash_key(const char *key, const char *id)
{
    uint64_t h = 1469598103934665603ull;
    for (const char *p = key; *p; p++)
        h = (h ^ (unsigned char)*p) * 1099511628211ull;
    h = (h ^ 0x1f) * 1099511628211ull;
    for (const char *p = id; *p; p++)
        h = (h ^ (unsigned char)*p) * 1099511628211ull;
    return h;
}

long hierarchy_find(const struct hierarchy *q, const char *key, const char *id)
{
    if (q->table_size == 0)
        return -1;
    size_t mask = q->table_size - 1;
    for (size_t at = hash_key(key, id) & mask;; at = (at + 1) & mask) {
        long index = q->table[at];
        if (index < 0)
            return -1;
        if (strcmp(q->nodes[index].node.id, id) == 0 && strcmp(q->nodes[index].key, key) == 0)
            return index;
    }
}

static int table_insert(struct hierarchy *q, long index, struct err *err)
{
    if ((q->count + 1) * 2 > q->table_size) {
        size_t size = q->table_size == 0 ? 64 : q->table_size * 2;
        long *table = malloc(size * sizeof *table);
        if (table == NULL)
            return err_nomem(err);
        for (size_t i = 0; i < size; i++)
            table[i] = -1;
        free(q->table);
        q->table = table;
        q->table_size = size;
        for (size_t i = 0; i < q->count; i++) {
            size_t at = hash_key(q->nodes[i].key, q->nodes[i].node.id) & (size - 1);
            while (table[at] >= 0)
                at = (at + 1) & (size - 1);
            table[at] = (long)i;
        }
        if ((size_t)index < q->count)
            return 0; /* already re-inserted above */
    }
    size_t mask = q->table_size - 1;
    size_t at = hash_key(q->nodes[index].key, q->nodes[index].node.id) & mask;
    while (q->table[at] >= 0)
        at = (at + 1) & mask;
    q->table[at] = index;
    return 0;
}

void hierarchy_free(struct hierarchy *q)
{
    if (q == NULL)
        return;
    for (size_t i = 0; i < q->count; i++) {
        free(q->nodes[i].path);
        free(q->nodes[i].key);
        free(q->nodes[i].definition_uri);
        free(q->nodes[i].definition_key);
        free(q->nodes[i].definition_id);
        dson_node_free(&q->nodes[i].node);
    }
    for (size_t i = 0; i < q->scene_count; i++)
        free(q->scenes[i].path);
    free(q->scenes);
    free(q->nodes);
    free(q->table);
    free(q->roots);
    json_decref(q->missing);
    memset(q, 0, sizeof *q);
}

/* Appends a node; steals `node` (freed on failure too). */
static int append_node(struct hierarchy *q, long long file_id, const char *path,
                       struct dson_node *node, long *index_out, struct err *err)
{
    if (q->count >= q->limits->nodes_per_query) {
        dson_node_free(node);
        err_set(err, ERR_TOO_LARGE, "too-many-nodes",
                "the request needs more than %zu nodes (nodes_per_query)",
                q->limits->nodes_per_query);
        return -1;
    }
    if (q->count == q->capacity) {
        size_t capacity = q->capacity == 0 ? 64 : q->capacity * 2;
        struct hierarchy_node *bigger = realloc(q->nodes, capacity * sizeof *bigger);
        if (bigger == NULL) {
            dson_node_free(node);
            return err_nomem(err);
        }
        q->nodes = bigger;
        q->capacity = capacity;
    }
    struct hierarchy_node *n = &q->nodes[q->count];
    memset(n, 0, sizeof *n);
    n->parent = n->first_child = n->next_sibling = n->last_child = n->follow = -1;
    n->file_id = file_id;
    n->path = strdup(path);
    n->key = uri_path_key(path);
    if (n->path == NULL || n->key == NULL) {
        free(n->path);
        free(n->key);
        dson_node_free(node);
        return err_nomem(err);
    }
    n->node = *node;
    memset(node, 0, sizeof *node);
    long index = (long)q->count;
    q->count++;
    if (table_insert(q, index, err) != 0)
        return -1;
    *index_out = index;
    return 0;
}

/* Loads node (file_id, path, node_id) from the cache and appends it. */
static int add_node(struct hierarchy *q, long long file_id, const char *path, const char *node_id,
                    long *index_out, struct err *err)
{
    struct dson_node node;
    if (cache_load_node_values(q->cache, file_id, node_id, &node, err) != 0)
        return -1;
    return append_node(q, file_id, path, &node, index_out, err);
}

static int load_if_absent(struct hierarchy *q, const struct dson_ref *ref, struct err *err);

/* Merges an instance's normalised channel overrides into `node`, field by
 * field: a "value" override without a "current_value" one drops the
 * definition's current_value, so that what the instance says wins. */
static void merge_overrides(struct dson_node *node, const char *channels_json)
{
    json_t *channels = channels_json != NULL ? json_loads(channels_json, 0, NULL) : NULL;
    const char *property_name;
    json_t *axes;
    json_object_foreach(channels, property_name, axes)
    {
        enum dson_property property;
        if (dson_property_parse(property_name, &property) != 0)
            continue;
        const char *axis_name;
        json_t *fields;
        json_object_foreach(axes, axis_name, fields)
        {
            int axis = axis_name[0] == 'y' ? 1 : axis_name[0] == 'z' ? 2 : 0;
            struct dson_channel *c = &node->channels[dson_slot(property, axis)];
            json_t *v;
            c->present = true;
            if ((v = json_object_get(fields, "value")) != NULL) {
                c->has_value = true;
                c->value = json_number_value(v);
                c->has_current_value = false;
            }
            if ((v = json_object_get(fields, "current_value")) != NULL) {
                c->has_current_value = true;
                c->current_value = json_number_value(v);
            }
            if ((v = json_object_get(fields, "min")) != NULL) {
                c->has_min = true;
                c->min = json_number_value(v);
            }
            if ((v = json_object_get(fields, "max")) != NULL) {
                c->has_max = true;
                c->max = json_number_value(v);
            }
            if ((v = json_object_get(fields, "clamped")) != NULL)
                c->clamped = json_is_true(v);
            if ((v = json_object_get(fields, "locked")) != NULL)
                c->locked = json_is_true(v);
        }
    }
    json_decref(channels);
}

/* A node made of an instance's preview: what DAZ Studio shows when the
 * definition's file is missing. */
static int stand_in_node(const struct dson_instance *instance, struct dson_node *node,
                         struct err *err)
{
    json_t *preview = instance->preview != NULL ? json_loads(instance->preview, 0, NULL) : NULL;
    memset(node, 0, sizeof *node);
    node->inherits_scale = -1;
    node->order = XFORM_XYZ;
    const char *type = json_string_value(json_object_get(preview, "type"));
    node->type = strdup(type != NULL ? type : "node");
    const char *order = json_string_value(json_object_get(preview, "rotation_order"));
    if (order != NULL)
        xform_order_parse(order, &node->order);
    const char *points[2] = {"center_point", "end_point"};
    enum dson_property properties[2] = {DSON_CENTER_POINT, DSON_END_POINT};
    for (int p = 0; p < 2; p++) {
        json_t *point = json_object_get(preview, points[p]);
        for (int axis = 0; axis < 3 && json_is_array(point); axis++) {
            json_t *v = json_array_get(point, (size_t)axis);
            if (!json_is_number(v))
                continue;
            struct dson_channel *c = &node->channels[dson_slot(properties[p], axis)];
            c->present = c->has_value = true;
            c->value = json_number_value(v);
        }
    }
    json_decref(preview);
    return node->type != NULL ? 0 : err_nomem(err);
}

static int replace_string(char **field, const char *value, struct err *err)
{
    char *copy = strdup(value);
    if (copy == NULL)
        return err_nomem(err);
    free(*field);
    *field = copy;
    return 0;
}

/* Builds the node of one instance (definition + overrides, or stand-in). */
static int instance_node(struct hierarchy *q, const struct dson_instance *instance,
                         struct dson_node *node, bool *stand_in, char **definition_uri,
                         struct err *err)
{
    long long def_file = 0;
    char *def_path = NULL, *def_id = NULL;
    int found = 0;
    if (instance->url_ref.key != NULL) {
        found = cache_resolve_ref(q->cache, &instance->url_ref, &def_file, &def_path, &def_id, err);
        if (found == 0 && load_if_absent(q, &instance->url_ref, err) == 1)
            found = cache_resolve_ref(q->cache, &instance->url_ref, &def_file, &def_path, &def_id,
                                      err);
        if (found < 0)
            return -1;
    }
    if (found == 1) {
        int rc = cache_load_node_values(q->cache, def_file, def_id, node, err);
        *definition_uri = uri_for_node(def_path, def_id);
        free(def_path);
        free(def_id);
        if (rc != 0)
            return -1;
        *stand_in = false;
    } else {
        if (stand_in_node(instance, node, err) != 0)
            return -1;
        *definition_uri = instance->url_ref.key != NULL
                              ? uri_for_node(instance->url_ref.path, instance->url_ref.id)
                              : strdup(instance->url);
        *stand_in = true;
    }
    /* Parents of instances are instances; the definition's own parent is not. */
    dson_ref_free(&node->parent_ref);
    free(node->parent);
    node->parent = instance->parent != NULL ? strdup(instance->parent) : NULL;
    const char *name = instance->name != NULL ? instance->name
                       : node->name != NULL    ? node->name
                                               : instance->id;
    if (replace_string(&node->name, name, err) != 0 ||
        replace_string(&node->id, instance->id, err) != 0)
        return -1;
    if (instance->label != NULL && replace_string(&node->label, instance->label, err) != 0)
        return -1;
    if (instance->rotation_order != NULL)
        xform_order_parse(instance->rotation_order, &node->order);
    if (instance->inherits_scale >= 0)
        node->inherits_scale = instance->inherits_scale;
    merge_overrides(node, instance->channels);
    return 0;
}

static bool is_ancestor_or_self(const struct hierarchy *q, long candidate, long of);
static void link_child(struct hierarchy *q, long parent, long child);

/* Breadth first under `target` for a node named `name`, not looking into
 * the follower's own subtree (followers are usually children of their
 * target, and carry copies of its bones' names). */
static long find_namesake(struct hierarchy *q, long target, long follower, const char *name,
                          long *queue)
{
    size_t head = 0, tail = 0;
    queue[tail++] = target;
    while (head < tail) {
        long at = queue[head++];
        if (strcmp(q->nodes[at].node.name, name) == 0)
            return at;
        for (long child = q->nodes[at].first_child; child >= 0;
             child = q->nodes[child].next_sibling)
            if (child != follower && tail < q->count)
                queue[tail++] = child;
    }
    return -1;
}

/*
 * conform_target: every node under the follower (itself included) whose
 * name is the name of a node under the target takes that node's world
 * transform; the others evaluate normally under their follower parent.
 * A target that is not an instance of this scene leaves the follower alone.
 */
static void conform(struct hierarchy *q, const char *scene_key, long follower, const char *target_uri)
{
    struct uri parsed;
    if (uri_parse(target_uri, &parsed, NULL) != 0)
        return;
    long target = parsed.asset_id != NULL ? hierarchy_find(q, scene_key, parsed.asset_id) : -1;
    uri_free(&parsed);
    if (target < 0 || is_ancestor_or_self(q, follower, target))
        return;
    long *stack = malloc(q->count * sizeof *stack);
    long *queue = malloc(q->count * sizeof *queue);
    size_t depth = 0;
    if (stack == NULL || queue == NULL) {
        free(stack);
        free(queue);
        return;
    }
    stack[depth++] = follower;
    while (depth > 0) {
        long at = stack[--depth];
        q->nodes[at].follow = find_namesake(q, target, follower, q->nodes[at].node.name, queue);
        for (long child = q->nodes[at].first_child; child >= 0 && depth < q->count;
             child = q->nodes[child].next_sibling)
            stack[depth++] = child;
    }
    free(stack);
    free(queue);
}

/*
 * The spec: an instance instantiates its definition "and all its
 * descendants". DAZ Studio also writes one instance per bone, so only the
 * definitions' children (in the definition's own file) that no instance of
 * the scene names are added, as instances with the definition's values and
 * id, under the instance of their parent.
 */
static int instantiate_descendants(struct hierarchy *q, long long file_id, const char *path,
                                   const char *scene_key, size_t first, struct err *err)
{
    json_t *named = json_object();
    long *queue = NULL;
    size_t head = 0, tail = 0, capacity = 0;
    int rc = -1;
    if (named == NULL)
        return err_nomem(err);
    for (size_t i = first; i < q->count; i++) {
        const struct hierarchy_node *n = &q->nodes[i];
        if (n->definition_key == NULL)
            continue;
        char *pair = NULL;
        if (asprintf(&pair, "%s\x1f%s", n->definition_key, n->definition_id) < 0)
            goto nomem;
        json_object_set_new(named, pair, json_true());
        free(pair);
    }
    capacity = q->count - first + 16;
    queue = malloc(capacity * sizeof *queue);
    if (queue == NULL)
        goto nomem;
    for (size_t i = first; i < q->count; i++)
        if (!q->nodes[i].stand_in && q->nodes[i].definition_key != NULL)
            queue[tail++] = (long)i;
    while (head < tail) {
        long at = queue[head++];
        struct cache_node_key *children = NULL;
        size_t child_count = 0;
        char *def_key = strdup(q->nodes[at].definition_key);
        char *def_id = strdup(q->nodes[at].definition_id);
        if (def_key == NULL || def_id == NULL ||
            cache_children(q->cache, def_key, def_id, NULL, &children, &child_count, err) != 0) {
            if (def_key == NULL || def_id == NULL)
                err_nomem(err);
            free(def_key);
            free(def_id);
            goto out;
        }
        for (size_t c = 0; c < child_count; c++) {
            char *child_key = uri_path_key(children[c].path), *pair = NULL;
            bool same_file = child_key != NULL && strcmp(child_key, def_key) == 0;
            if (same_file && asprintf(&pair, "%s\x1f%s", child_key, children[c].node_id) < 0)
                pair = NULL;
            bool skip = !same_file || pair == NULL || json_object_get(named, pair) != NULL ||
                        hierarchy_find(q, scene_key, children[c].node_id) >= 0;
            if (!skip) {
                struct dson_node node;
                long index;
                json_object_set_new(named, pair, json_true());
                int loaded = cache_load_node_values(q->cache, children[c].file_id,
                                                    children[c].node_id, &node, err);
                /* Its parent is the instance it hangs under, not a reference. */
                if (loaded == 0)
                    dson_ref_free(&node.parent_ref);
                if (loaded != 0 || append_node(q, file_id, path, &node, &index, err) != 0) {
                    free(child_key);
                    free(pair);
                    cache_node_key_array_free(children, child_count);
                    free(def_key);
                    free(def_id);
                    goto out;
                }
                struct hierarchy_node *n = &q->nodes[index];
                n->is_instance = true;
                n->definition_uri = uri_for_node(children[c].path, children[c].node_id);
                n->definition_key = strdup(child_key);
                n->definition_id = strdup(children[c].node_id);
                link_child(q, at, index);
                if (tail == capacity) {
                    capacity *= 2;
                    long *bigger = realloc(queue, capacity * sizeof *bigger);
                    if (bigger == NULL) {
                        free(child_key);
                        free(pair);
                        cache_node_key_array_free(children, child_count);
                        free(def_key);
                        free(def_id);
                        goto nomem;
                    }
                    queue = bigger;
                }
                queue[tail++] = index;
            }
            free(child_key);
            free(pair);
        }
        cache_node_key_array_free(children, child_count);
        free(def_key);
        free(def_id);
    }
    rc = 0;
    goto out;
nomem:
    err_nomem(err);
out:
    json_decref(named);
    free(queue);
    return rc;
}

/* Loads every instance of the scene file into the query (once per file). */
static int add_scene(struct hierarchy *q, long long file_id, const char *path, struct err *err)
{
    struct dson_instance *instances = NULL;
    size_t count = 0;
    char *key = uri_path_key(path);
    int rc = -1;
    if (key == NULL)
        return err_nomem(err);
    for (size_t i = 0; i < q->count; i++)
        if (q->nodes[i].is_instance && strcmp(q->nodes[i].key, key) == 0) {
            free(key);
            return 0;
        }
    struct hierarchy_scene *scenes = realloc(q->scenes, (q->scene_count + 1) * sizeof *scenes);
    if (scenes == NULL) {
        err_nomem(err);
        goto out;
    }
    q->scenes = scenes;
    scenes[q->scene_count].file_id = file_id;
    scenes[q->scene_count].path = strdup(path);
    if (scenes[q->scene_count].path == NULL) {
        err_nomem(err);
        goto out;
    }
    q->scene_count++;
    if (cache_load_instances(q->cache, file_id, &instances, &count, err) != 0)
        goto out;
    size_t first = q->count;
    for (size_t i = 0; i < count; i++) {
        struct dson_node node;
        bool stand_in = false;
        char *definition_uri = NULL;
        long index;
        if (instance_node(q, &instances[i], &node, &stand_in, &definition_uri, err) != 0) {
            dson_node_free(&node);
            free(definition_uri);
            goto out;
        }
        if (append_node(q, file_id, path, &node, &index, err) != 0) {
            free(definition_uri);
            goto out;
        }
        struct hierarchy_node *n = &q->nodes[index];
        n->is_instance = true;
        n->stand_in = stand_in;
        n->definition_uri = definition_uri;
        if (instances[i].url_ref.key != NULL) {
            n->definition_key = strdup(instances[i].url_ref.key);
            n->definition_id = strdup(instances[i].url_ref.id);
        }
    }
    for (size_t i = 0; i < count; i++) {
        if (instances[i].parent_id == NULL)
            continue;
        long child = (long)(first + i);
        long parent = hierarchy_find(q, key, instances[i].parent_id);
        if (parent < 0 || !q->nodes[parent].is_instance)
            continue; /* a parent outside this scene: the instance is a root here */
        if (is_ancestor_or_self(q, child, parent)) {
            err_set(err, ERR_UNPROCESSABLE, "parent-cycle",
                    "scene instance %.200s is its own ancestor", instances[i].id);
            goto out;
        }
        link_child(q, parent, child);
        q->nodes[child].in_place = instances[i].parent_in_place;
    }
    if (instantiate_descendants(q, file_id, path, key, first, err) != 0)
        goto out;
    for (size_t i = 0; i < count; i++)
        if (instances[i].conform_target != NULL)
            conform(q, key, (long)(first + i), instances[i].conform_target);
    rc = 0;
out:
    cache_instance_array_free(instances, count);
    free(key);
    return rc;
}

static void link_child(struct hierarchy *q, long parent, long child)
{
    q->nodes[child].parent = parent;
    if (q->nodes[parent].last_child < 0)
        q->nodes[parent].first_child = child;
    else
        q->nodes[q->nodes[parent].last_child].next_sibling = child;
    q->nodes[parent].last_child = child;
}

static bool is_ancestor_or_self(const struct hierarchy *q, long candidate, long of)
{
    for (long at = of; at >= 0; at = q->nodes[at].parent)
        if (at == candidate)
            return true;
    return false;
}

/* A new parent link would close a loop: `to` reaches `from` through its
 * parents. Lists the loop from `to` up to `from`. */
static int cycle_error(struct hierarchy *q, long from, long to, struct err *err)
{
    json_t *cycle = json_array();
    for (long at = to; at >= 0; at = q->nodes[at].parent) {
        char *uri = uri_for_node(q->nodes[at].path, q->nodes[at].node.id);
        json_array_append_new(cycle, json_string(uri));
        free(uri);
        if (at == from)
            break;
    }
    err_set(err, ERR_CONFLICT, "reference-cycle",
            "the parents of %.200s loop back to it across files", q->nodes[from].node.id);
    err_add_extra(err, "cycle", cycle);
    return -1;
}

/*
 * The children of node `at`: nodes whose parent names it, and nodes of
 * other files whose parent names the node it is derived from (`source`):
 * a wearable parented to Genesis9.dsf#hip follows a character's hip. The
 * source's own children in its own file are the base figure's skeleton,
 * which the derived figure has its own copy of, so they are not taken.
 */
static int children_of(struct hierarchy *q, long at, struct cache_node_key **out, size_t *count,
                       struct err *err)
{
    const struct hierarchy_node *n = &q->nodes[at];
    struct cache_node_key *own = NULL, *inherited = NULL;
    size_t own_count = 0, inherited_count = 0;
    if (cache_children(q->cache, n->key, n->node.id, n->node.name, &own, &own_count, err) != 0)
        return -1;
    const struct dson_ref *source = &n->node.source_ref;
    if (source->key == NULL || source->by_name) {
        *out = own;
        *count = own_count;
        return 0;
    }
    if (cache_children(q->cache, source->key, source->id, NULL, &inherited, &inherited_count,
                       err) != 0) {
        cache_node_key_array_free(own, own_count);
        return -1;
    }
    struct cache_node_key *all = realloc(own, (own_count + inherited_count + 1) * sizeof *all);
    if (all == NULL) {
        cache_node_key_array_free(own, own_count);
        cache_node_key_array_free(inherited, inherited_count);
        return err_nomem(err);
    }
    size_t total = own_count;
    for (size_t i = 0; i < inherited_count; i++) {
        char *child_key = uri_path_key(inherited[i].path);
        bool base_file = child_key != NULL && strcmp(child_key, source->key) == 0;
        free(child_key);
        if (base_file) {
            free(inherited[i].path);
            free(inherited[i].node_id);
            continue;
        }
        all[total++] = inherited[i];
    }
    free(inherited);
    *out = all;
    *count = total;
    return 0;
}

/* The loaded node derived from (key, id) through `source`, or -1. */
static long find_derived(const struct hierarchy *q, const char *key, const char *id)
{
    for (size_t i = 0; i < q->count; i++) {
        const struct dson_ref *source = &q->nodes[i].node.source_ref;
        if (source->key != NULL && !source->by_name && strcmp(source->id, id) == 0 &&
            strcmp(source->key, key) == 0)
            return (long)i;
    }
    return -1;
}

/* A loaded node of the file `key` whose name (then id) is `name`, or -1. */
static long find_by_name(const struct hierarchy *q, const char *key, const char *name)
{
    for (size_t i = 0; i < q->count; i++)
        if (strcmp(q->nodes[i].key, key) == 0 && strcmp(q->nodes[i].node.name, name) == 0)
            return (long)i;
    return hierarchy_find(q, key, name);
}

/* Adds every node under `root` (breadth first), following parent references
 * from any file. */
static int load_subtree(struct hierarchy *q, long root, struct err *err)
{
    long *queue = NULL;
    size_t head = 0, tail = 0, capacity = 0;
    int rc = -1;
    q->epoch++;
    q->nodes[root].visit = q->epoch;
    capacity = 64;
    queue = malloc(capacity * sizeof *queue);
    if (queue == NULL)
        return err_nomem(err);
    queue[tail++] = root;
    while (head < tail) {
        long at = queue[head++];
        struct cache_node_key *children = NULL;
        size_t child_count = 0;
        if (children_of(q, at, &children, &child_count, err) != 0)
            goto out;
        for (size_t i = 0; i < child_count; i++) {
            char *child_key = uri_path_key(children[i].path);
            long child = child_key != NULL ? hierarchy_find(q, child_key, children[i].node_id) : -1;
            free(child_key);
            if (child < 0) {
                if (add_node(q, children[i].file_id, children[i].path, children[i].node_id,
                             &child, err) != 0) {
                    cache_node_key_array_free(children, child_count);
                    goto out;
                }
                link_child(q, at, child);
            } else if (q->nodes[child].parent < 0 && !is_ancestor_or_self(q, child, at)) {
                link_child(q, at, child);
            } else if (q->nodes[child].parent != at) {
                if (is_ancestor_or_self(q, child, at)) {
                    cache_node_key_array_free(children, child_count);
                    rc = cycle_error(q, child, at, err);
                    goto out;
                }
                continue;
            }
            if (q->nodes[child].visit == q->epoch)
                continue;
            q->nodes[child].visit = q->epoch;
            if (tail == capacity) {
                capacity *= 2;
                long *bigger = realloc(queue, capacity * sizeof *bigger);
                if (bigger == NULL) {
                    cache_node_key_array_free(children, child_count);
                    err_nomem(err);
                    goto out;
                }
                queue = bigger;
            }
            queue[tail++] = child;
        }
        cache_node_key_array_free(children, child_count);
    }
    rc = 0;
out:
    free(queue);
    return rc;
}

static int note_missing(struct hierarchy *q, const struct dson_ref *ref, struct err *err)
{
    char *uri = uri_for_node(ref->path, ref->id);
    if (uri == NULL)
        return err_nomem(err);
    size_t i;
    json_t *seen;
    json_array_foreach(q->missing, i, seen)
    {
        if (strcmp(json_string_value(seen), uri) == 0) {
            free(uri);
            return 0;
        }
    }
    json_array_append_new(q->missing, json_string(uri));
    free(uri);
    return 0;
}

/* When the file a reference names is not in the cache at all, asks the
 * cache's loader for it: 1 loaded, 0 not (a load error counts as not: the
 * reference is then reported missing). */
static int load_if_absent(struct hierarchy *q, const struct dson_ref *ref, struct err *err)
{
    struct cache_file present = {0};
    struct err load_err;
    (void)err;
    if (cache_get_file(q->cache, ref->key, &present, NULL) == 0) {
        cache_file_free(&present);
        return 0;
    }
    err_init(&load_err);
    int loaded = cache_load_missing(q->cache, ref->path, &load_err);
    err_free(&load_err);
    return loaded == 1;
}

/* Links `index` to its parent, loading ancestors as needed, up to a root,
 * a node already linked, or a parent missing from the cache. */
static int link_ancestors(struct hierarchy *q, long index, struct err *err)
{
    long at = index;
    while (q->nodes[at].parent < 0 && q->nodes[at].node.parent_ref.key != NULL) {
        const struct dson_ref *ref = &q->nodes[at].node.parent_ref;
        /* A parent written against a base figure means the figure derived
         * from it, when that one is in the hierarchy. */
        long parent = ref->by_name ? -1 : find_derived(q, ref->key, ref->id);
        if (parent < 0)
            parent = ref->by_name ? find_by_name(q, ref->key, ref->id)
                                  : hierarchy_find(q, ref->key, ref->id);
        if (parent >= 0) {
            if (is_ancestor_or_self(q, at, parent))
                return cycle_error(q, at, parent, err);
            link_child(q, parent, at);
            at = parent;
            continue;
        }
        long long file_id = 0;
        char *path = NULL, *node_id = NULL;
        int found = cache_resolve_ref(q->cache, ref, &file_id, &path, &node_id, err);
        if (found == 0 && load_if_absent(q, ref, err) == 1)
            found = cache_resolve_ref(q->cache, ref, &file_id, &path, &node_id, err);
        if (found < 0)
            return -1;
        if (found == 0)
            return note_missing(q, ref, err);
        /* By name, the node found may already be loaded under its id. */
        char *path_key = uri_path_key(path);
        parent = path_key != NULL ? hierarchy_find(q, path_key, node_id) : -1;
        free(path_key);
        int rc = parent >= 0 ? 0 : add_node(q, file_id, path, node_id, &parent, err);
        free(path);
        free(node_id);
        if (rc != 0)
            return -1;
        if (is_ancestor_or_self(q, at, parent))
            return cycle_error(q, at, parent, err);
        link_child(q, parent, at);
        at = parent;
    }
    return 0;
}

/* Marks `root` and everything under it for the answer (iteratively: a
 * chain can be deeper than the stack). */
static void mark_subtree(struct hierarchy *q, long root)
{
    q->nodes[root].output = true;
    long at = q->nodes[root].first_child;
    while (at >= 0) {
        q->nodes[at].output = true;
        if (q->nodes[at].first_child >= 0) {
            at = q->nodes[at].first_child;
            continue;
        }
        while (at >= 0 && at != root && q->nodes[at].next_sibling < 0)
            at = q->nodes[at].parent;
        if (at < 0 || at == root)
            break;
        at = q->nodes[at].next_sibling;
    }
}

static long root_of(const struct hierarchy *q, long index)
{
    while (q->nodes[index].parent >= 0)
        index = q->nodes[index].parent;
    return index;
}

static int add_root(struct hierarchy *q, long root, struct err *err)
{
    for (size_t i = 0; i < q->root_count; i++)
        if (q->roots[i] == root)
            return 0;
    long *bigger = realloc(q->roots, (q->root_count + 1) * sizeof *bigger);
    if (bigger == NULL)
        return err_nomem(err);
    q->roots = bigger;
    q->roots[q->root_count++] = root;
    return 0;
}

/*
 * When `uri` names an instance of a scene (FILE.duf#instance_id), loads the
 * scene's instances and sets *index: 1. When it names no instance: 0.
 */
static int locate_instance(struct hierarchy *q, const char *uri, long *index, struct err *err)
{
    struct uri parsed;
    struct cache_file file = {0};
    const char *path = NULL;
    char *key = NULL;
    int rc = 0;
    if (uri_parse(uri, &parsed, NULL) != 0)
        return 0;
    if (parsed.asset_id == NULL || parsed.file_path == NULL || parsed.node_path != NULL)
        goto out;
    path = parsed.file_path[0] != '\0' ? parsed.file_path : q->context_path;
    /* A probe: what is not an instance is looked up as a definition next. */
    if (path == NULL || locate_file(q->cache, path, false, NULL, &file, NULL) != 0)
        goto out;
    key = uri_path_key(file.path);
    if (key == NULL)
        goto out;
    rc = cache_has_instance(q->cache, file.file_id, parsed.asset_id, err);
    if (rc != 1)
        goto out;
    if (add_scene(q, file.file_id, file.path, err) != 0) {
        rc = -1;
        goto out;
    }
    *index = hierarchy_find(q, key, parsed.asset_id);
    rc = *index >= 0 ? 1 : 0;
out:
    uri_free(&parsed);
    cache_file_free(&file);
    free(key);
    return rc;
}

/* Finds or loads the node `uri` names: a scene instance first, then a
 * definition. */
static int locate_and_add(struct hierarchy *q, const char *uri, const char *field, long *index,
                          struct err *err)
{
    int instance = locate_instance(q, uri, index, err);
    if (instance != 0)
        return instance < 0 ? -1 : 0;
    struct located_node where;
    if (locate_node(q->cache, uri, q->context_path, field, &where, err) != 0)
        return -1;
    char *key = uri_path_key(where.path);
    int rc = -1;
    if (key == NULL) {
        err_nomem(err);
        goto out;
    }
    *index = hierarchy_find(q, key, where.node_id);
    if (*index < 0 && add_node(q, where.file_id, where.path, where.node_id, index, err) != 0)
        goto out;
    rc = 0;
out:
    free(key);
    located_node_free(&where);
    return rc;
}

int hierarchy_build(struct cache *cache, const struct limits *limits, const char *figure,
                    const char *const *nodes, size_t node_count, struct hierarchy *out,
                    struct err *err)
{
    struct hierarchy *q = out;
    memset(q, 0, sizeof *q);
    q->cache = cache;
    q->limits = limits;
    q->missing = json_array();
    if (q->missing == NULL)
        return err_nomem(err);
    if (figure != NULL) {
        long root;
        if (locate_and_add(q, figure, "figure", &root, err) != 0)
            return -1;
        q->context_path = q->nodes[root].path;
        if (!q->nodes[root].is_instance && load_subtree(q, root, err) != 0)
            return -1;
        if (node_count == 0)
            mark_subtree(q, root);
        if (link_ancestors(q, root, err) != 0 || add_root(q, root, err) != 0)
            return -1;
        q->context_path = q->nodes[root].path;
    }
    for (size_t i = 0; i < node_count; i++) {
        long index;
        char field[32];
        snprintf(field, sizeof field, "nodes/%zu", i);
        if (locate_and_add(q, nodes[i], field, &index, err) != 0 ||
            link_ancestors(q, index, err) != 0)
            return -1;
        q->nodes[index].output = true;
        if (figure == NULL) {
            long root = root_of(q, index);
            size_t before = q->root_count;
            if (add_root(q, root, err) != 0)
                return -1;
            if (q->root_count > before && !q->nodes[root].is_instance &&
                load_subtree(q, root, err) != 0)
                return -1;
            if (q->context_path == NULL)
                q->context_path = q->nodes[root].path;
        }
    }
    /* The pointer may have moved with the array; take it again. */
    q->context_path = q->root_count > 0 ? q->nodes[q->roots[0]].path : NULL;
    if (json_array_size(q->missing) > 0) {
        char first[300];
        snprintf(first, sizeof first, "%s", json_string_value(json_array_get(q->missing, 0)));
        err_set(err, ERR_CONFLICT, "unresolved-parent",
                "the answer depends on %zu node(s) not in the cache, first %s",
                json_array_size(q->missing), first);
        err_add_extra(err, "missing", json_incref(q->missing));
        return -1;
    }
    return 0;
}
