/*
 * query: load the hierarchy a request needs from the cache, apply the
 * request's channel values, evaluate world transforms, and answer.
 *
 * Nodes are loaded into one array with parent links; a small hash index on
 * (file key, node id) keeps lookups O(1) so that cross-file hierarchies and
 * cycles are found without quadratic scans.
 */
#define _GNU_SOURCE
#include "query.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "anim.h"
#include "channel_key.h"
#include "dson.h"
#include "locate.h"
#include "uri.h"
#include "xform.h"

struct query_node {
    long long file_id;
    char *path;
    char *key;
    struct dson_node node;
    long parent;        /* index, or -1 */
    long first_child;   /* index, or -1; children in load order */
    long next_sibling;
    long last_child;
    bool output;
    bool supplied[DSON_SLOT_COUNT];
    bool from_pose[DSON_SLOT_COUNT]; /* supplied by the pose preset, not the request */
    double requested[DSON_SLOT_COUNT];
    const char *supplied_key[DSON_SLOT_COUNT];
    unsigned visit;     /* epoch marker for traversals */
    /* Scene instances: node.id is the instance id; the definition is kept
     * apart (its own namespace), or the instance stands in for it. */
    bool is_instance;
    bool stand_in;
    bool in_place;      /* parent_in_place */
    long follow;        /* conform_target: the target bone to take the transform of, or -1 */
    char *definition_uri; /* as resolved, encoded; NULL for definitions */
    char *definition_key;
    char *definition_id;
};

struct text_entry {
    const char *text;   /* borrowed from the node */
    const char *second; /* for (file key, id) pairs; NULL for single texts */
    long index;
};

struct text_index {
    struct text_entry *entries; /* sorted by (text, index) */
    size_t count;
};

struct query {
    struct cache *cache;
    const struct limits *limits;
    struct query_node *nodes;
    size_t count, capacity;
    long *table;        /* open addressing, -1 = empty */
    size_t table_size;
    json_t *missing;    /* URIs of parents not in the cache */
    long *roots;        /* the @selection roots */
    size_t root_count;
    const char *context_path;
    unsigned epoch;
    struct dson_animation *pose;   /* the preset's animations (their urls are keys) */
    size_t pose_count;
    /* Channel keys name nodes by id, definition id or name: sorted lists,
     * built on the first key, make each lookup O(log n), not a scan. */
    struct text_index by_id, by_definition, by_name;
    struct text_index by_source, by_definition_ref; /* (file key, id) pairs */
    bool indexed;
};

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

static long find_index(const struct query *q, const char *key, const char *id)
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

static int table_insert(struct query *q, long index, struct err *err)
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

static void query_free(struct query *q)
{
    for (size_t i = 0; i < q->count; i++) {
        free(q->nodes[i].path);
        free(q->nodes[i].key);
        free(q->nodes[i].definition_uri);
        free(q->nodes[i].definition_key);
        free(q->nodes[i].definition_id);
        dson_node_free(&q->nodes[i].node);
    }
    free(q->nodes);
    free(q->table);
    free(q->roots);
    json_decref(q->missing);
    cache_animation_array_free(q->pose, q->pose_count);
    free(q->by_id.entries);
    free(q->by_definition.entries);
    free(q->by_name.entries);
    free(q->by_source.entries);
    free(q->by_definition_ref.entries);
}

/* Appends a node; steals `node` (freed on failure too). */
static int append_node(struct query *q, long long file_id, const char *path,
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
        struct query_node *bigger = realloc(q->nodes, capacity * sizeof *bigger);
        if (bigger == NULL) {
            dson_node_free(node);
            return err_nomem(err);
        }
        q->nodes = bigger;
        q->capacity = capacity;
    }
    struct query_node *n = &q->nodes[q->count];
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
static int add_node(struct query *q, long long file_id, const char *path, const char *node_id,
                    long *index_out, struct err *err)
{
    struct dson_node node;
    if (cache_load_node_values(q->cache, file_id, node_id, &node, err) != 0)
        return -1;
    return append_node(q, file_id, path, &node, index_out, err);
}

static int load_if_absent(struct query *q, const struct dson_ref *ref, struct err *err);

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
static int instance_node(struct query *q, const struct dson_instance *instance,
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

static bool is_ancestor_or_self(const struct query *q, long candidate, long of);
static void link_child(struct query *q, long parent, long child);

/* Breadth first under `target` for a node named `name`, not looking into
 * the follower's own subtree (followers are usually children of their
 * target, and carry copies of its bones' names). */
static long find_namesake(struct query *q, long target, long follower, const char *name,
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
static void conform(struct query *q, const char *scene_key, long follower, const char *target_uri)
{
    struct uri parsed;
    if (uri_parse(target_uri, &parsed, NULL) != 0)
        return;
    long target = parsed.asset_id != NULL ? find_index(q, scene_key, parsed.asset_id) : -1;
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
static int instantiate_descendants(struct query *q, long long file_id, const char *path,
                                   const char *scene_key, size_t first, struct err *err)
{
    json_t *named = json_object();
    long *queue = NULL;
    size_t head = 0, tail = 0, capacity = 0;
    int rc = -1;
    if (named == NULL)
        return err_nomem(err);
    for (size_t i = first; i < q->count; i++) {
        const struct query_node *n = &q->nodes[i];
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
                        find_index(q, scene_key, children[c].node_id) >= 0;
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
                struct query_node *n = &q->nodes[index];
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
static int add_scene(struct query *q, long long file_id, const char *path, struct err *err)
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
        struct query_node *n = &q->nodes[index];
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
        long parent = find_index(q, key, instances[i].parent_id);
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

static void link_child(struct query *q, long parent, long child)
{
    q->nodes[child].parent = parent;
    if (q->nodes[parent].last_child < 0)
        q->nodes[parent].first_child = child;
    else
        q->nodes[q->nodes[parent].last_child].next_sibling = child;
    q->nodes[parent].last_child = child;
}

static bool is_ancestor_or_self(const struct query *q, long candidate, long of)
{
    for (long at = of; at >= 0; at = q->nodes[at].parent)
        if (at == candidate)
            return true;
    return false;
}

/* A new parent link would close a loop: `to` reaches `from` through its
 * parents. Lists the loop from `to` up to `from`. */
static int cycle_error(struct query *q, long from, long to, struct err *err)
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
static int children_of(struct query *q, long at, struct cache_node_key **out, size_t *count,
                       struct err *err)
{
    const struct query_node *n = &q->nodes[at];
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
static long index_pair_first(const struct text_index *index, const char *text,
                             const char *second);

static long find_derived(const struct query *q, const char *key, const char *id)
{
    if (q->indexed)
        return index_pair_first(&q->by_source, key, id);
    for (size_t i = 0; i < q->count; i++) {
        const struct dson_ref *source = &q->nodes[i].node.source_ref;
        if (source->key != NULL && !source->by_name && strcmp(source->id, id) == 0 &&
            strcmp(source->key, key) == 0)
            return (long)i;
    }
    return -1;
}

/* A loaded node of the file `key` whose name (then id) is `name`, or -1. */
static long find_by_name(const struct query *q, const char *key, const char *name)
{
    for (size_t i = 0; i < q->count; i++)
        if (strcmp(q->nodes[i].key, key) == 0 && strcmp(q->nodes[i].node.name, name) == 0)
            return (long)i;
    return find_index(q, key, name);
}

/* Adds every node under `root` (breadth first), following parent references
 * from any file. */
static int load_subtree(struct query *q, long root, struct err *err)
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
            long child = child_key != NULL ? find_index(q, child_key, children[i].node_id) : -1;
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

static int note_missing(struct query *q, const struct dson_ref *ref, struct err *err)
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
static int load_if_absent(struct query *q, const struct dson_ref *ref, struct err *err)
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
static int link_ancestors(struct query *q, long index, struct err *err)
{
    long at = index;
    while (q->nodes[at].parent < 0 && q->nodes[at].node.parent_ref.key != NULL) {
        const struct dson_ref *ref = &q->nodes[at].node.parent_ref;
        /* A parent written against a base figure means the figure derived
         * from it, when that one is in the hierarchy. */
        long parent = ref->by_name ? -1 : find_derived(q, ref->key, ref->id);
        if (parent < 0)
            parent = ref->by_name ? find_by_name(q, ref->key, ref->id)
                                  : find_index(q, ref->key, ref->id);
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
        parent = path_key != NULL ? find_index(q, path_key, node_id) : -1;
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

/* Marks `root` and everything under it for the answer. */
static void mark_subtree(struct query *q, long root)
{
    q->nodes[root].output = true;
    for (long child = q->nodes[root].first_child; child >= 0; child = q->nodes[child].next_sibling)
        mark_subtree(q, child);
}

static long root_of(const struct query *q, long index)
{
    while (q->nodes[index].parent >= 0)
        index = q->nodes[index].parent;
    return index;
}

static int add_root(struct query *q, long root, struct err *err)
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

static int invalid_request(struct err *err, const char *field, const char *detail)
{
    err_set(err, ERR_INVALID, "invalid-request", "%s", detail);
    err_set_field(err, field);
    return -1;
}

/*
 * When `uri` names an instance of a scene (FILE.duf#instance_id), loads the
 * scene's instances and sets *index: 1. When it names no instance: 0.
 */
static int locate_instance(struct query *q, const char *uri, long *index, struct err *err)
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
    *index = find_index(q, key, parsed.asset_id);
    rc = *index >= 0 ? 1 : 0;
out:
    uri_free(&parsed);
    cache_file_free(&file);
    free(key);
    return rc;
}

/* Finds or loads the node `uri` names: a scene instance first, then a
 * definition. */
static int locate_and_add(struct query *q, const char *uri, const char *field, long *index,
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
    *index = find_index(q, key, where.node_id);
    if (*index < 0 && add_node(q, where.file_id, where.path, where.node_id, index, err) != 0)
        goto out;
    rc = 0;
out:
    free(key);
    located_node_free(&where);
    return rc;
}

static int compare_texts(const char *a, const char *b)
{
    return strcmp(a != NULL ? a : "", b != NULL ? b : "");
}

static int compare_text_entries(const void *a, const void *b)
{
    const struct text_entry *x = a, *y = b;
    int c = strcmp(x->text, y->text);
    if (c == 0)
        c = compare_texts(x->second, y->second);
    return c != 0 ? c : (x->index > y->index) - (x->index < y->index);
}

/* Which text of a node an index is about. */
enum text_field { TEXT_ID, TEXT_DEFINITION_ID, TEXT_NAME, TEXT_SOURCE, TEXT_DEFINITION_REF };

/* The text (and second text) of `n` for `field`; false when it has none. */
static bool text_of(const struct query_node *n, enum text_field field, const char **text,
                    const char **second)
{
    *second = NULL;
    switch (field) {
    case TEXT_ID:
        *text = n->node.id;
        break;
    case TEXT_NAME:
        *text = n->node.name;
        break;
    case TEXT_DEFINITION_ID:
        *text = n->definition_id;
        break;
    case TEXT_SOURCE:
        if (n->node.source_ref.by_name)
            return false;
        *text = n->node.source_ref.key;
        *second = n->node.source_ref.id;
        break;
    case TEXT_DEFINITION_REF:
        *text = n->definition_key;
        *second = n->definition_id;
        break;
    }
    return *text != NULL;
}

static int build_index(const struct query *q, enum text_field field, struct text_index *out,
                       struct err *err)
{
    out->entries = malloc((q->count + 1) * sizeof *out->entries);
    out->count = 0;
    if (out->entries == NULL)
        return err_nomem(err);
    for (size_t i = 0; i < q->count; i++) {
        const char *text, *second;
        if (text_of(&q->nodes[i], field, &text, &second))
            out->entries[out->count++] = (struct text_entry){text, second, (long)i};
    }
    qsort(out->entries, out->count, sizeof *out->entries, compare_text_entries);
    return 0;
}

static int build_indexes(struct query *q, struct err *err)
{
    if (q->indexed)
        return 0;
    if (build_index(q, TEXT_ID, &q->by_id, err) != 0 ||
        build_index(q, TEXT_DEFINITION_ID, &q->by_definition, err) != 0 ||
        build_index(q, TEXT_NAME, &q->by_name, err) != 0 ||
        build_index(q, TEXT_SOURCE, &q->by_source, err) != 0 ||
        build_index(q, TEXT_DEFINITION_REF, &q->by_definition_ref, err) != 0)
        return -1;
    q->indexed = true;
    return 0;
}

/* The entries whose text is (`text`, `second`): *first and the count (0 when
 * none); they are in ascending node index. */
static size_t index_range_of(const struct text_index *index, const char *text,
                             const char *second, size_t *first)
{
    struct text_entry probe = {text, second, -1};
    size_t low = 0, high = index->count;
    while (low < high) {
        size_t mid = (low + high) / 2;
        if (compare_text_entries(&index->entries[mid], &probe) < 0)
            low = mid + 1;
        else
            high = mid;
    }
    size_t end = low;
    while (end < index->count && strcmp(index->entries[end].text, text) == 0 &&
           compare_texts(index->entries[end].second, second) == 0)
        end++;
    *first = low;
    return end - low;
}

static size_t index_range(const struct text_index *index, const char *text, size_t *first)
{
    return index_range_of(index, text, NULL, first);
}

/* The node with the lowest index whose (text, second) is given, or -1. */
static long index_pair_first(const struct text_index *index, const char *text,
                             const char *second)
{
    size_t first;
    return index_range_of(index, text, second, &first) > 0 ? index->entries[first].index : -1;
}

/* The node with the lowest index whose text is `text`, or -1. */
static long index_first(const struct text_index *index, const char *text)
{
    size_t first;
    return index_range(index, text, &first) > 0 ? index->entries[first].index : -1;
}

/* Breadth-first search below `from` for a node whose name (or id) is `text`:
 * the spec's node paths search descendants breadth first, so the nearest
 * match wins (a figure's own "head" over a prop's deeper one). */
static long search_below(struct query *q, long from, const char *text, bool by_name)
{
    /* The index gives the candidates; the nearest descendant is the answer
     * when only one candidate is that near. A tie at one depth is settled
     * by walking the levels, which is what decides breadth-first order. */
    if (q->indexed) {
        const struct text_index *index = by_name ? &q->by_name : &q->by_id;
        size_t first, count = index_range(index, text, &first);
        long best = -1;
        size_t best_depth = (size_t)-1, at_best = 0;
        for (size_t k = 0; k < count; k++) {
            long candidate = index->entries[first + k].index;
            size_t depth = 0;
            long at = candidate;
            while (at >= 0 && at != from) {
                at = q->nodes[at].parent;
                depth++;
            }
            if (at != from || candidate == from)
                continue; /* not below `from` */
            if (depth < best_depth) {
                best = candidate;
                best_depth = depth;
                at_best = 1;
            } else if (depth == best_depth) {
                at_best++;
            }
        }
        if (at_best <= 1)
            return best;
    }
    long *order = malloc(q->count * sizeof *order);
    long result = -1;
    size_t head = 0, tail = 0;
    if (order == NULL)
        return -1;
    order[tail++] = from;
    while (head < tail) {
        long at = order[head++];
        for (long child = q->nodes[at].first_child; child >= 0;
             child = q->nodes[child].next_sibling) {
            const char *value = by_name ? q->nodes[child].node.name : q->nodes[child].node.id;
            if (strcmp(value, text) == 0) {
                result = child;
                goto out;
            }
            if (tail < q->count)
                order[tail++] = child;
        }
    }
out:
    free(order);
    return result;
}

static long match_selection(struct query *q, const struct channel_key *key)
{
    for (size_t r = 0; r < q->root_count; r++) {
        long at = q->roots[r];
        char *path = strdup(key->node);
        if (path == NULL)
            return -1;
        char *save = NULL;
        for (char *part = strtok_r(path, "/", &save); part != NULL && at >= 0;
             part = strtok_r(NULL, "/", &save)) {
            long found = search_below(q, at, part, key->scheme == URI_SCHEME_NAME);
            if (found < 0 && key->scheme == URI_SCHEME_NAME)
                found = search_below(q, at, part, false);
            at = found;
        }
        free(path);
        if (at >= 0)
            return at;
    }
    return -1;
}

static long match_key(struct query *q, const struct channel_key *key, struct err *err,
                      int *failed)
{
    *failed = 0;
    if (build_indexes(q, err) != 0) {
        *failed = 1;
        return -1;
    }
    switch (key->form) {
    case CHANNEL_KEY_NODE: {
        /* Three namespaces, in this order: ids (instance ids for scene
         * instances), the definition ids instances were made from, names. */
        long found = index_first(&q->by_id, key->node);
        if (found < 0)
            found = index_first(&q->by_definition, key->node);
        if (found < 0)
            found = index_first(&q->by_name, key->node);
        return found;
    }
    case CHANNEL_KEY_URI: {
        char *path = NULL, *path_key = NULL;
        long found = -1;
        if (key->file_path[0] == '\0') {
            if (q->context_path == NULL)
                return -1;
            path = strdup(q->context_path);
        } else if (uri_normalize_path(key->file_path, NULL, &path, err) != 0) {
            *failed = 1;
            return -1;
        }
        path_key = path != NULL ? uri_path_key(path) : NULL;
        if (path_key == NULL) {
            free(path);
            *failed = 1;
            err_nomem(err);
            return -1;
        }
        /* Keys written against a base figure address the derived node. */
        found = find_derived(q, path_key, key->node_id);
        if (found < 0)
            found = find_index(q, path_key, key->node_id);
        if (found < 0) /* an instance of that definition */
            found = index_pair_first(&q->by_definition_ref, path_key, key->node_id);
        free(path);
        free(path_key);
        return found;
    }
    case CHANNEL_KEY_SELECTION:
        if (key->node[0] == '\0')
            return q->root_count > 0 ? q->roots[0] : -1;
        return match_selection(q, key);
    }
    return -1;
}

static int apply_channels(struct query *q, json_t *channels, json_t *unmatched, struct err *err)
{
    const char *text;
    json_t *value;
    json_object_foreach(channels, text, value)
    {
        struct channel_key key;
        if (!json_is_number(value) || !isfinite(json_number_value(value))) {
            err_set(err, ERR_INVALID, "invalid-channel-value",
                    "the value of channel key \"%.200s\" is not a finite number", text);
            err_set_field(err, text);
            return -1;
        }
        if (channel_key_parse(text, &key, err) != 0)
            return -1;
        int failed = 0;
        long target = key.slot == CHANNEL_KEY_VALUE ? -1 : match_key(q, &key, err, &failed);
        int slot = key.slot;
        channel_key_free(&key);
        if (failed) {
            err_set_field(err, text);
            return -1;
        }
        if (target < 0) {
            json_array_append_new(unmatched, json_string(text));
            continue;
        }
        struct query_node *n = &q->nodes[target];
        if (n->supplied[slot] && !n->from_pose[slot]) {
            err_set(err, ERR_INVALID, "conflicting-channel-keys",
                    "channel keys \"%.150s\" and \"%.150s\" address the same channel", n->supplied_key[slot],
                    text);
            err_set_field(err, text);
            return -1;
        }
        n->supplied[slot] = true;
        n->from_pose[slot] = false; /* the request's own value wins over the pose */
        n->supplied_key[slot] = text;
        n->requested[slot] = json_number_value(value);
    }
    return 0;
}

/*
 * Applies the animations of the preset file `pose_uri` at `time`: each entry
 * whose URI addresses a transform channel of the hierarchy supplies that
 * channel's value; the others (modifier dials, materials, nodes the figure
 * does not have) are listed in `unmatched`. Later entries for one channel
 * win, as they would when DAZ Studio applies the preset in order.
 */
static int apply_pose(struct query *q, const char *pose_uri, double time, json_t *unmatched,
                      struct err *err)
{
    struct uri parsed;
    struct cache_file file = {0};
    int rc = -1;
    if (uri_parse(pose_uri, &parsed, err) != 0) {
        err_set_field(err, "pose");
        return -1;
    }
    if (parsed.file_path == NULL || parsed.file_path[0] == '\0') {
        err_set(err, ERR_INVALID, "invalid-uri", "pose \"%.200s\" names no preset file",
                pose_uri);
        err_set_field(err, "pose");
        goto out;
    }
    if (locate_file(q->cache, parsed.file_path, true, "pose", &file, err) != 0)
        goto out;
    if (cache_load_animations(q->cache, file.file_id, &q->pose, &q->pose_count, err) != 0)
        goto out;
    for (size_t i = 0; i < q->pose_count; i++) {
        const char *url = q->pose[i].url;
        struct channel_key channel;
        struct err key_err;
        err_init(&key_err);
        int parsed_key = channel_key_parse(url, &channel, &key_err);
        err_free(&key_err);
        if (parsed_key != 0) {
            json_array_append_new(unmatched, json_string(url));
            continue;
        }
        int failed = 0;
        long target = channel.slot == CHANNEL_KEY_VALUE ? -1 : match_key(q, &channel, err, &failed);
        int slot = channel.slot;
        channel_key_free(&channel);
        if (failed)
            goto out;
        if (target < 0) {
            json_array_append_new(unmatched, json_string(url));
            continue;
        }
        json_t *keys_json = json_loads(q->pose[i].keys, 0, NULL);
        struct anim_key *keys = NULL;
        size_t key_count = 0;
        int parsed_keys = anim_parse_keys(keys_json, url, &keys, &key_count, err);
        json_decref(keys_json);
        if (parsed_keys != 0)
            goto out;
        struct query_node *n = &q->nodes[target];
        n->supplied[slot] = true;
        n->from_pose[slot] = true;
        n->supplied_key[slot] = url;
        n->requested[slot] = anim_evaluate(keys, key_count, time);
        free(keys);
    }
    rc = 0;
out:
    uri_free(&parsed);
    cache_file_free(&file);
    return rc;
}

static json_t *real_array(const double *values, size_t count)
{
    json_t *array = json_array();
    for (size_t i = 0; i < count; i++)
        json_array_append_new(array, json_real(values[i] + 0.0));
    return array;
}

static char *property_path(int slot)
{
    char buffer[48];
    enum dson_property property = dson_slot_property(slot);
    if (property == DSON_GENERAL_SCALE)
        snprintf(buffer, sizeof buffer, "general_scale");
    else
        snprintf(buffer, sizeof buffer, "%s/%s", dson_property_name(property),
                 dson_slot_axis_name(slot));
    return strdup(buffer);
}

/* Channel values of node `n` into `input` (parent index left to the caller).
 * With `scene_only`, what the files say, without the pose and the request. */
static int node_input(const struct query *q, const struct query_node *n, bool clamp,
                      bool scene_only, json_t *clamped, struct xform_input *input,
                      struct err *err)
{
    double values[DSON_SLOT_COUNT];
    for (int slot = 0; slot < DSON_SLOT_COUNT; slot++) {
        const struct dson_channel *channel = &n->node.channels[slot];
        enum dson_property property = dson_slot_property(slot);
        bool supplied = n->supplied[slot] && !scene_only;
        double v = supplied ? n->requested[slot] : dson_channel_base(channel, property);
        if (clamp && channel->clamped) {
            double held = v;
            if (channel->has_min && held < channel->min)
                held = channel->min;
            if (channel->has_max && held > channel->max)
                held = channel->max;
            if (held != v && supplied) {
                char *uri = uri_for_node(n->path, n->node.id);
                char *prop = property_path(slot);
                json_t *entry = json_pack("{s:s, s:s?, s:s?, s:f, s:f, s:o, s:o}", "key",
                                          n->supplied_key[slot], "uri", uri, "property", prop,
                                          "requested", v, "value", held, "min",
                                          channel->has_min ? json_real(channel->min) : json_null(),
                                          "max",
                                          channel->has_max ? json_real(channel->max) : json_null());
                free(uri);
                free(prop);
                if (entry == NULL || json_array_append_new(clamped, entry) != 0)
                    return err_nomem(err);
            }
            v = held;
        }
        values[slot] = v;
    }
    for (int axis = 0; axis < 3; axis++) {
        input->center[axis] = values[dson_slot(DSON_CENTER_POINT, axis)];
        input->translation[axis] = values[dson_slot(DSON_TRANSLATION, axis)];
        input->rotation[axis] = values[dson_slot(DSON_ROTATION, axis)];
        input->orientation[axis] = values[dson_slot(DSON_ORIENTATION, axis)];
        input->scale[axis] = values[dson_slot(DSON_SCALE, axis)];
    }
    input->general_scale = values[dson_slot(DSON_GENERAL_SCALE, 0)];
    input->order = n->node.order;
    if (n->node.inherits_scale >= 0)
        input->inherits_scale = n->node.inherits_scale != 0;
    else if (n->parent >= 0)
        input->inherits_scale = dson_default_inherits_scale(
                                    n->node.type, q->nodes[n->parent].node.type) != 0;
    else
        input->inherits_scale = true;
    return 0;
}

/*
 * Every file the answer was computed from, with its content hash and
 * generation, in the order they were first needed: what a client (or an ETag) needs to know that
 * the answer is still current.
 */
static json_t *input_files(struct query *q, struct err *err)
{
    json_t *seen = json_object(), *files = json_array();
    if (seen == NULL || files == NULL)
        goto nomem;
    for (size_t i = 0; i < q->count; i++) {
        if (json_object_get(seen, q->nodes[i].key) != NULL)
            continue;
        struct cache_file file = {0};
        if (cache_get_file(q->cache, q->nodes[i].key, &file, err) != 0)
            goto fail;
        char *uri = uri_for_node(file.path, NULL);
        json_t *entry = json_pack("{s:s?, s:s, s:I}", "uri", uri, "sha256", file.sha256,
                                  "generation", (json_int_t)file.generation);
        free(uri);
        cache_file_free(&file);
        if (entry == NULL || json_object_set_new(seen, q->nodes[i].key, entry) != 0)
            goto nomem;
    }
    const char *key;
    json_t *entry;
    json_object_foreach(seen, key, entry)
    {
        json_array_append(files, entry);
    }
    json_decref(seen);
    return files;
nomem:
    err_nomem(err);
fail:
    json_decref(seen);
    json_decref(files);
    return NULL;
}

static int compare_long(const void *a, const void *b)
{
    long x = *(const long *)a, y = *(const long *)b;
    return x < y ? -1 : x > y;
}

static int evaluate_and_answer(struct query *q, bool clamp, json_t *clamped, json_t *unmatched,
                               json_t **answer, struct err *err)
{
    size_t n = q->count;
    long *order = malloc(n * sizeof *order);       /* position -> index */
    long *position = malloc(n * sizeof *position); /* index -> position */
    long *stack = malloc(n * sizeof *stack);
    long *outputs = malloc(n * sizeof *outputs);
    struct xform_input *inputs = calloc(n, sizeof *inputs);
    struct xform_output *results = calloc(n, sizeof *results);
    struct xform_input *scene_inputs = NULL;
    struct xform_output *scene_results = NULL;
    json_t *list = NULL;
    size_t placed = 0, output_count = 0;
    int rc = -1;
    if (!order || !position || !stack || !outputs || !inputs || !results) {
        err_nomem(err);
        goto out;
    }
    for (size_t i = 0; i < n; i++)
        position[i] = -1;
    /* Parents first, and the bones followers follow before the followers:
     * place each node's unplaced ancestors, topmost first, with conform
     * targets placed before anything else. */
    for (int round = 0; round < 2; round++) {
        for (size_t i = 0; i < n; i++) {
            long start = round == 0 ? q->nodes[i].follow : (long)i;
            if (start < 0)
                continue;
            size_t depth = 0;
            for (long at = start; at >= 0 && position[at] < 0; at = q->nodes[at].parent)
                stack[depth++] = at;
            while (depth > 0) {
                long at = stack[--depth];
                position[at] = (long)placed;
                order[placed++] = at;
            }
        }
    }
    bool any_in_place = false;
    for (size_t p = 0; p < n; p++) {
        const struct query_node *node = &q->nodes[order[p]];
        if (node_input(q, node, clamp, false, clamped, &inputs[p], err) != 0)
            goto out;
        inputs[p].parent = node->parent >= 0 ? position[node->parent] : -1;
        if (node->follow >= 0) {
            inputs[p].follows = true;
            inputs[p].follow = position[node->follow];
        }
        any_in_place = any_in_place || (node->in_place && node->parent >= 0);
    }
    if (any_in_place) {
        /* parent_in_place: where each such node and its parent were at the
         * scene's own values, the node then being on its own. */
        scene_inputs = calloc(n, sizeof *scene_inputs);
        scene_results = calloc(n, sizeof *scene_results);
        if (scene_inputs == NULL || scene_results == NULL) {
            err_nomem(err);
            goto out;
        }
        for (size_t p = 0; p < n; p++) {
            const struct query_node *node = &q->nodes[order[p]];
            if (node_input(q, node, clamp, true, NULL, &scene_inputs[p], err) != 0)
                goto out;
            scene_inputs[p].parent = node->parent >= 0 && !node->in_place ? position[node->parent]
                                                                          : -1;
            scene_inputs[p].follows = inputs[p].follows;
            scene_inputs[p].follow = inputs[p].follow;
        }
        if (xform_evaluate(scene_inputs, scene_results, n) != 0) {
            err_set(err, ERR_UNPROCESSABLE, "conform-cycle",
                    "followers and their targets depend on each other");
            goto out;
        }
        for (size_t p = 0; p < n; p++) {
            const struct query_node *node = &q->nodes[order[p]];
            if (!node->in_place || node->parent < 0)
                continue;
            inputs[p].in_place = true;
            inputs[p].parent_then = &scene_results[position[node->parent]];
            inputs[p].self_then = &scene_results[p];
        }
    }
    if (xform_evaluate(inputs, results, n) != 0) {
        err_set(err, ERR_UNPROCESSABLE, "conform-cycle",
                "followers and their targets depend on each other");
        goto out;
    }
    /* Finite inputs can still overflow (1e308 * 2); an answer with inf or
     * NaN in it would be invalid JSON, so say which node broke instead. */
    for (size_t p = 0; p < n; p++) {
        bool finite = true;
        for (int k = 0; k < 16; k++)
            finite = finite && isfinite(results[p].matrix[k]);
        for (int k = 0; k < 9; k++)
            finite = finite && isfinite(results[p].scale[k]);
        for (int k = 0; k < 4; k++)
            finite = finite && isfinite(results[p].quaternion[k]);
        if (!finite) {
            const struct query_node *bad = &q->nodes[order[p]];
            char *uri = uri_for_node(bad->path, bad->node.id);
            err_set(err, ERR_UNPROCESSABLE, "non-finite-result",
                    "the transform of %.300s overflows (a channel value is too large)",
                    uri != NULL ? uri : bad->node.id);
            err_set_field(err, uri != NULL ? uri : bad->node.id);
            free(uri);
            goto out;
        }
    }
    for (size_t i = 0; i < n; i++)
        if (q->nodes[i].output)
            outputs[output_count++] = position[i];
    qsort(outputs, output_count, sizeof *outputs, compare_long);

    list = json_array();
    if (list == NULL) {
        err_nomem(err);
        goto out;
    }
    for (size_t k = 0; k < output_count; k++) {
        long p = outputs[k];
        const struct query_node *node = &q->nodes[order[p]];
        const struct xform_output *r = &results[p];
        double scale_columns[9];
        for (int c = 0; c < 3; c++)
            for (int row = 0; row < 3; row++)
                scale_columns[c * 3 + row] = r->scale[row * 3 + c];
        char *uri = uri_for_node(node->path, node->node.id);
        char *parent_uri = node->parent >= 0 ? uri_for_node(q->nodes[node->parent].path,
                                                            q->nodes[node->parent].node.id)
                                             : NULL;
        json_t *entry = json_pack("{s:s?, s:s, s:s, s:s, s:s?, s:o, s:o, s:o, s:o}", "uri", uri,
                                  "id", node->node.id, "name", node->node.name, "type",
                                  node->node.type, "parent", parent_uri, "matrix",
                                  real_array(r->matrix, 16), "position",
                                  real_array(r->position, 3), "rotation",
                                  real_array(r->quaternion, 4), "scale",
                                  real_array(scale_columns, 9));
        free(uri);
        free(parent_uri);
        if (entry == NULL || json_array_append_new(list, entry) != 0) {
            err_nomem(err);
            goto out;
        }
        if (node->is_instance) {
            json_object_set_new(entry, "definition", json_string(node->definition_uri));
            json_object_set_new(entry, "stand_in", json_boolean(node->stand_in));
        }
    }
    json_t *files = input_files(q, err);
    if (files == NULL)
        goto out;
    /* Stand-ins answer from their preview; which definitions they stand for. */
    json_t *missing = json_array();
    for (size_t i = 0; missing != NULL && i < n; i++) {
        const struct query_node *node = &q->nodes[i];
        if (!node->stand_in || node->definition_uri == NULL)
            continue;
        bool seen = false;
        size_t k;
        json_t *m;
        json_array_foreach(missing, k, m)
        {
            seen = seen || strcmp(json_string_value(m), node->definition_uri) == 0;
        }
        if (!seen)
            json_array_append_new(missing, json_string(node->definition_uri));
    }
    *answer = json_pack("{s:o, s:O, s:O, s:o, s:o}", "nodes", list, "clamped", clamped,
                        "unmatched", unmatched, "files", files, "unresolved",
                        missing != NULL ? missing : json_array());
    list = NULL;
    rc = *answer != NULL ? 0 : err_nomem(err);
out:
    json_decref(list);
    free(order);
    free(position);
    free(stack);
    free(outputs);
    free(inputs);
    free(results);
    free(scene_inputs);
    free(scene_results);
    return rc;
}

static const char *const request_members[] = {"figure", "nodes", "channels", "clamp",
                                              "strict", "pose",  "time",     NULL};

static int check_request(json_t *request, struct err *err)
{
    if (!json_is_object(request))
        return invalid_request(err, "", "the request must be a JSON object");
    const char *member;
    json_t *value;
    json_object_foreach(request, member, value)
    {
        bool known = false;
        for (int i = 0; request_members[i] != NULL; i++)
            known = known || strcmp(member, request_members[i]) == 0;
        if (!known) {
            err_set(err, ERR_INVALID, "invalid-request",
                    "unknown member \"%.100s\"; expected figure, nodes, channels, clamp, strict, "
                    "pose, time",
                    member);
            err_set_field(err, member);
            return -1;
        }
    }
    json_t *figure = json_object_get(request, "figure");
    json_t *nodes = json_object_get(request, "nodes");
    json_t *channels = json_object_get(request, "channels");
    json_t *clamp = json_object_get(request, "clamp");
    json_t *strict = json_object_get(request, "strict");
    if (figure != NULL && !json_is_string(figure))
        return invalid_request(err, "figure", "figure must be a node URI string");
    if (nodes != NULL) {
        if (!json_is_array(nodes))
            return invalid_request(err, "nodes", "nodes must be an array of node URIs");
        size_t i;
        json_t *entry;
        json_array_foreach(nodes, i, entry)
        {
            if (!json_is_string(entry))
                return invalid_request(err, "nodes", "every entry of nodes must be a URI string");
        }
    }
    if (figure == NULL && (nodes == NULL || json_array_size(nodes) == 0))
        return invalid_request(err, "figure", "give a figure, nodes, or both");
    if (channels != NULL && !json_is_object(channels))
        return invalid_request(err, "channels", "channels must be an object of KEY: number");
    if (clamp != NULL && !json_is_boolean(clamp))
        return invalid_request(err, "clamp", "clamp must be true or false");
    if (strict != NULL && !json_is_boolean(strict))
        return invalid_request(err, "strict", "strict must be true or false");
    json_t *pose = json_object_get(request, "pose");
    json_t *time = json_object_get(request, "time");
    if (pose != NULL && !json_is_string(pose))
        return invalid_request(err, "pose", "pose must be the URI of an ingested preset file");
    if (time != NULL && (!json_is_number(time) || !isfinite(json_number_value(time))))
        return invalid_request(err, "time", "time must be a number of seconds");
    if (time != NULL && pose == NULL)
        return invalid_request(err, "time", "time needs a pose");
    return 0;
}

int query_transforms(struct cache *cache, const struct limits *limits, json_t *request,
                     json_t **answer, struct err *err)
{
    struct query q = {.cache = cache, .limits = limits};
    json_t *clamped = NULL, *unmatched = NULL;
    int rc = -1;

    if (check_request(request, err) != 0)
        return -1;
    json_t *figure = json_object_get(request, "figure");
    json_t *nodes = json_object_get(request, "nodes");
    json_t *channels = json_object_get(request, "channels");
    bool clamp = !json_is_false(json_object_get(request, "clamp"));
    bool strict = json_is_true(json_object_get(request, "strict"));
    if (channels != NULL && json_object_size(channels) > limits->channels_per_request) {
        err_set(err, ERR_TOO_LARGE, "too-many-channels",
                "the request has %zu channel keys; the limit is %zu (channels_per_request)",
                json_object_size(channels), limits->channels_per_request);
        err_set_field(err, "channels");
        return -1;
    }
    q.missing = json_array();
    clamped = json_array();
    unmatched = json_array();
    if (q.missing == NULL || clamped == NULL || unmatched == NULL) {
        err_nomem(err);
        goto out;
    }

    if (figure != NULL) {
        long root;
        if (locate_and_add(&q, json_string_value(figure), "figure", &root, err) != 0)
            goto out;
        q.context_path = q.nodes[root].path;
        if (!q.nodes[root].is_instance && load_subtree(&q, root, err) != 0)
            goto out;
        if (nodes == NULL)
            mark_subtree(&q, root);
        if (link_ancestors(&q, root, err) != 0 || add_root(&q, root, err) != 0)
            goto out;
        q.context_path = q.nodes[root].path;
    }
    if (nodes != NULL) {
        size_t i;
        json_t *entry;
        json_array_foreach(nodes, i, entry)
        {
            long index;
            char field[32];
            snprintf(field, sizeof field, "nodes/%zu", i);
            if (locate_and_add(&q, json_string_value(entry), field, &index, err) != 0 ||
                link_ancestors(&q, index, err) != 0)
                goto out;
            q.nodes[index].output = true;
            if (figure == NULL) {
                long root = root_of(&q, index);
                size_t before = q.root_count;
                if (add_root(&q, root, err) != 0)
                    goto out;
                if (q.root_count > before && !q.nodes[root].is_instance &&
                    load_subtree(&q, root, err) != 0)
                    goto out;
                if (q.context_path == NULL)
                    q.context_path = q.nodes[root].path;
            }
        }
    }
    /* The pointer may have moved with the array; take it again. */
    q.context_path = q.root_count > 0 ? q.nodes[q.roots[0]].path : NULL;

    if (json_array_size(q.missing) > 0) {
        char first[300];
        snprintf(first, sizeof first, "%s", json_string_value(json_array_get(q.missing, 0)));
        err_set(err, ERR_CONFLICT, "unresolved-parent",
                "the answer depends on %zu node(s) not in the cache, first %s",
                json_array_size(q.missing), first);
        err_add_extra(err, "missing", json_incref(q.missing));
        goto out;
    }
    json_t *pose = json_object_get(request, "pose");
    if (pose != NULL &&
        apply_pose(&q, json_string_value(pose), json_number_value(json_object_get(request, "time")),
                   unmatched, err) != 0)
        goto out;
    if (channels != NULL && apply_channels(&q, channels, unmatched, err) != 0)
        goto out;
    if (strict && json_array_size(unmatched) > 0) {
        err_set(err, ERR_UNPROCESSABLE, "unmatched-channel-keys",
                "%zu channel key(s) address no node of the hierarchy, first \"%.200s\"",
                json_array_size(unmatched), json_string_value(json_array_get(unmatched, 0)));
        err_set_field(err, json_string_value(json_array_get(unmatched, 0)));
        err_add_extra(err, "unmatched", json_incref(unmatched));
        goto out;
    }
    rc = evaluate_and_answer(&q, clamp, clamped, unmatched, answer, err);
out:
    json_decref(clamped);
    json_decref(unmatched);
    query_free(&q);
    return rc;
}
