/*
 * hierarchy: walk the cache for the nodes a transform query needs (see
 * hierarchy.h): definitions and their subtrees across files, ancestors,
 * scenes with their instances, stand-ins and followers.
 */
#define _GNU_SOURCE
#include "hierarchy.h"

#include <assert.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "locate.h"
#include "uri.h"
#include "xform.h"

/* Loops that do little per step read the clock every this many steps. */
#define DEADLINE_STRIDE 256u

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

/* ---- indexes: nodes by two of their texts, instead of scans ---------- */

enum index_kind { INDEX_ID, INDEX_NAME, INDEX_SOURCE };

/* The two texts of `n` that index `kind` is keyed by; NULLs when it has none. */
static void index_pair(const struct hierarchy_node *n, enum index_kind kind, const char **a,
                       const char **b)
{
    *a = *b = NULL;
    switch (kind) {
    case INDEX_ID:
        *a = n->key;
        *b = n->node.id;
        break;
    case INDEX_NAME:
        *a = n->key;
        *b = n->node.name;
        break;
    case INDEX_SOURCE:
        /* A source by name names whatever has that name: no derivation. */
        if (n->node.source_ref.key != NULL && !n->node.source_ref.by_name) {
            *a = n->node.source_ref.key;
            *b = n->node.source_ref.id;
        }
        break;
    }
    if (*a == NULL || *b == NULL)
        *a = *b = NULL;
}

static long index_find(const struct hierarchy *q, const struct hierarchy_index *index,
                       enum index_kind kind, const char *a, const char *b)
{
    if (index->size == 0)
        return -1;
    size_t mask = index->size - 1;
    uint64_t hash = hash_key(a, b);
    for (size_t at = hash & mask;; at = (at + 1) & mask) {
        const struct hierarchy_slot *slot = &index->slots[at];
        if (slot->node < 0)
            return -1;
        if (slot->hash != hash)
            continue;
        const char *fa, *fb;
        index_pair(&q->nodes[slot->node], kind, &fa, &fb);
        assert(fa != NULL && fb != NULL); /* index_add keeps only nodes with both texts */
        if (strcmp(fb, b) == 0 && strcmp(fa, a) == 0)
            return slot->node;
    }
}

/* Adds node `node` unless a node with its pair is there already: the first
 * one loaded is the one found (what a scan in load order found), and a
 * thousand namesakes do not make one long probe chain. One probe finds
 * either the pair or the empty slot it goes into. */
static int index_add(struct hierarchy *q, struct hierarchy_index *index, enum index_kind kind,
                     long node, struct err *err)
{
    const char *a, *b;
    index_pair(&q->nodes[node], kind, &a, &b);
    if (a == NULL)
        return 0;
    if ((index->count + 1) * 2 > index->size) {
        size_t size = index->size == 0 ? 64 : index->size * 2;
        struct hierarchy_slot *slots = malloc(size * sizeof *slots);
        if (slots == NULL)
            return err_nomem(err);
        memset(slots, 0xff, size * sizeof *slots); /* every bit set: node -1, empty */
        for (size_t i = 0; i < index->size; i++) {
            if (index->slots[i].node < 0)
                continue;
            size_t at = index->slots[i].hash & (size - 1);
            while (slots[at].node >= 0)
                at = (at + 1) & (size - 1);
            slots[at] = index->slots[i];
        }
        free(index->slots);
        index->slots = slots;
        index->size = size;
    }
    size_t mask = index->size - 1;
    uint64_t hash = hash_key(a, b);
    size_t at = hash & mask;
    for (; index->slots[at].node >= 0; at = (at + 1) & mask) {
        if (index->slots[at].hash != hash)
            continue;
        const char *fa, *fb;
        index_pair(&q->nodes[index->slots[at].node], kind, &fa, &fb);
        assert(fa != NULL && fb != NULL);
        if (strcmp(fb, b) == 0 && strcmp(fa, a) == 0)
            return 0;
    }
    index->slots[at] = (struct hierarchy_slot){hash, node};
    index->count++;
    return 0;
}

/* The shared path and key of file `file_id` (`path` as the cache gives it),
 * stored on first use; NULL when out of memory. */
static const struct hierarchy_file *file_entry(struct hierarchy *q, long long file_id,
                                               const char *path)
{
    if ((q->file_count + 1) * 2 > q->file_size) {
        size_t size = q->file_size == 0 ? 16 : q->file_size * 2;
        struct hierarchy_file *files = calloc(size, sizeof *files);
        if (files == NULL)
            return NULL;
        for (size_t i = 0; i < q->file_size; i++) {
            if (q->files[i].path == NULL)
                continue;
            size_t at =
                (size_t)((uint64_t)q->files[i].file_id * 0x9e3779b97f4a7c15ull) & (size - 1);
            while (files[at].path != NULL)
                at = (at + 1) & (size - 1);
            files[at] = q->files[i];
        }
        free(q->files);
        q->files = files;
        q->file_size = size;
    }
    size_t mask = q->file_size - 1;
    size_t at = (size_t)((uint64_t)file_id * 0x9e3779b97f4a7c15ull) & mask;
    while (q->files[at].path != NULL && q->files[at].file_id != file_id)
        at = (at + 1) & mask;
    struct hierarchy_file *f = &q->files[at];
    if (f->path != NULL)
        return f;
    f->path = strdup(path);
    f->key = uri_path_key(path);
    if (f->path == NULL || f->key == NULL) {
        free(f->path);
        free(f->key);
        f->path = f->key = NULL;
        return NULL;
    }
    f->file_id = file_id;
    q->file_count++;
    return f;
}

long hierarchy_find(const struct hierarchy *q, const char *key, const char *id)
{
    return index_find(q, &q->by_id, INDEX_ID, key, id);
}

/* ---- trees: union-find, so that a link's cycle check is not a walk ---- */

static long set_find(struct hierarchy *q, long x)
{
    long top = x;
    while (q->nodes[top].set != top)
        top = q->nodes[top].set;
    while (q->nodes[x].set != top) { /* path compression */
        long next = q->nodes[x].set;
        q->nodes[x].set = top;
        x = next;
    }
    return top;
}

/* The root of the tree `x` is in. */
static long tree_root(struct hierarchy *q, long x)
{
    return q->nodes[set_find(q, x)].set_root;
}

/* Hangs `child`, a root, with its tree under `parent`. Links only ever
 * join a root to a node, so a parent link is never undone and a tree's
 * root changes only by its own root being linked. The caller has checked
 * that this closes no loop: tree_root(parent) != child. */
static void link_child(struct hierarchy *q, long parent, long child)
{
    q->nodes[child].parent = parent;
    if (q->nodes[parent].last_child < 0)
        q->nodes[parent].first_child = child;
    else
        q->nodes[q->nodes[parent].last_child].next_sibling = child;
    q->nodes[parent].last_child = child;
    long big = set_find(q, parent), small = set_find(q, child);
    long root = q->nodes[big].set_root;
    if (big != small) {
        if (q->nodes[big].set_size < q->nodes[small].set_size) {
            long swap = big;
            big = small;
            small = swap;
        }
        q->nodes[small].set = big;
        q->nodes[big].set_size += q->nodes[small].set_size;
    }
    q->nodes[big].set_root = root;
}

void hierarchy_free(struct hierarchy *q)
{
    if (q == NULL)
        return;
    for (size_t i = 0; i < q->count; i++) {
        free(q->nodes[i].definition_uri);
        free(q->nodes[i].definition_key);
        free(q->nodes[i].definition_id);
        dson_node_free(&q->nodes[i].node);
    }
    for (size_t i = 0; i < q->scene_count; i++)
        free(q->scenes[i].path);
    for (size_t i = 0; i < q->scene_count; i++)
        free(q->scenes[i].key);
    free(q->scenes);
    free(q->nodes);
    for (size_t i = 0; i < q->file_size; i++) {
        free(q->files[i].path);
        free(q->files[i].key);
    }
    free(q->files);
    free(q->by_id.slots);
    free(q->by_name.slots);
    free(q->by_source.slots);
    free(q->claims);
    free(q->conforms);
    free(q->roots);
    json_decref(q->missing);
    json_decref(q->missing_seen);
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
    const struct hierarchy_file *file = file_entry(q, file_id, path);
    if (file == NULL) {
        dson_node_free(node);
        return err_nomem(err);
    }
    n->path = file->path;
    n->key = file->key;
    n->node = *node;
    memset(node, 0, sizeof *node);
    long index = (long)q->count;
    n->set = n->set_root = index;
    n->set_size = 1;
    q->count++;
    /* The name index is made the first time a name is looked up (most
     * walks never do): until then it costs nothing per node. */
    if (index_add(q, &q->by_id, INDEX_ID, index, err) != 0 ||
        (q->by_name_built && index_add(q, &q->by_name, INDEX_NAME, index, err) != 0) ||
        index_add(q, &q->by_source, INDEX_SOURCE, index, err) != 0)
        return -1;
    *index_out = index;
    return 0;
}

/* Loads node (file_id, path, node_id) from the cache and appends it.
 * Errors: "node-not-found" when the file has no such node, and the cache's. */
static int add_node(struct hierarchy *q, long long file_id, const char *path, const char *node_id,
                    long *index_out, struct err *err)
{
    struct dson_node node;
    if (cache_load_node_values(q->cache, file_id, node_id, &node, err) != 0)
        return -1;
    if (append_node(q, file_id, path, &node, index_out, err) != 0)
        return -1;
    q->last_file_id = file_id;
    q->last_file_key = q->nodes[*index_out].key;
    q->last_file_path = q->nodes[*index_out].path;
    return 0;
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
            found =
                cache_resolve_ref(q->cache, &instance->url_ref, &def_file, &def_path, &def_id, err);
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
                       : node->name != NULL   ? node->name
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
        if (deadline_check(q->deadline, err) != 0)
            goto out;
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

/* Remembers that `follower` conforms to the instance `target_uri` names in
 * the scene `scene_key`. A target that is not an instance of this scene
 * leaves the follower alone. */
static int note_conform(struct hierarchy *q, const char *scene_key, long follower,
                        const char *target_uri, struct err *err)
{
    struct uri parsed;
    if (uri_parse(target_uri, &parsed, NULL) != 0)
        return 0;
    long target = parsed.asset_id != NULL ? hierarchy_find(q, scene_key, parsed.asset_id) : -1;
    uri_free(&parsed);
    if (target < 0)
        return 0;
    if (q->conform_count == q->conform_capacity) {
        size_t capacity = q->conform_capacity == 0 ? 16 : q->conform_capacity * 2;
        struct hierarchy_conform *bigger = realloc(q->conforms, capacity * sizeof *bigger);
        if (bigger == NULL)
            return err_nomem(err);
        q->conforms = bigger;
        q->conform_capacity = capacity;
    }
    q->conforms[q->conform_count++] = (struct hierarchy_conform){follower, target};
    return 0;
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
    for (size_t i = 0; i < q->scene_count; i++)
        if (strcmp(q->scenes[i].key, key) == 0) {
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
    scenes[q->scene_count].key = strdup(key);
    if (scenes[q->scene_count].path == NULL || scenes[q->scene_count].key == NULL) {
        free(scenes[q->scene_count].path);
        free(scenes[q->scene_count].key);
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
        if (deadline_check(q->deadline, err) != 0)
            goto out;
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
        /* The child is still a root (each instance has one parent), so it
         * is its parent's ancestor exactly when it is that tree's root. */
        if (tree_root(q, parent) == child) {
            err_set(err, ERR_UNPROCESSABLE, "parent-cycle",
                    "scene instance %.200s is its own ancestor", instances[i].id);
            goto out;
        }
        link_child(q, parent, child);
        q->nodes[child].in_place = instances[i].parent_in_place;
    }
    if (instantiate_descendants(q, file_id, path, key, first, err) != 0)
        goto out;
    /* Followers take their targets' bones at the end, when the trees are
     * whole and numbered (see apply_conforms). */
    for (size_t i = 0; i < count; i++)
        if (instances[i].conform_target != NULL &&
            note_conform(q, key, (long)(first + i), instances[i].conform_target, err) != 0)
            goto out;
    rc = 0;
out:
    cache_instance_array_free(instances, count);
    free(key);
    return rc;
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

/* The first loaded node derived from (key, id) through `source`, or -1. */
static long find_derived(const struct hierarchy *q, const char *key, const char *id)
{
    return index_find(q, &q->by_source, INDEX_SOURCE, key, id);
}

/* The first loaded node of the file `key` whose name (then id) is `name`:
 * 1 and *found, 0 when none, -1 when out of memory. */
static int find_by_name(struct hierarchy *q, const char *key, const char *name, long *found,
                        struct err *err)
{
    if (!q->by_name_built) {
        for (size_t i = 0; i < q->count; i++)
            if (index_add(q, &q->by_name, INDEX_NAME, (long)i, err) != 0)
                return -1;
        q->by_name_built = true;
    }
    *found = index_find(q, &q->by_name, INDEX_NAME, key, name);
    if (*found < 0)
        *found = hierarchy_find(q, key, name);
    return *found >= 0;
}

/* `child`'s parent reference names `parent` too, but it hangs under another
 * node (two nodes derived from one base, say). That is a loop only when
 * `child` is above `parent`, which needs the whole tree to tell: checked
 * at the end (check_claims), not by walking up from here every time. */
static int note_claim(struct hierarchy *q, long child, long parent, struct err *err)
{
    if (q->claim_count == q->claim_capacity) {
        size_t capacity = q->claim_capacity == 0 ? 16 : q->claim_capacity * 2;
        struct hierarchy_claim *bigger = realloc(q->claims, capacity * sizeof *bigger);
        if (bigger == NULL)
            return err_nomem(err);
        q->claims = bigger;
        q->claim_capacity = capacity;
    }
    q->claims[q->claim_count++] = (struct hierarchy_claim){child, parent};
    return 0;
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
        if (deadline_check(q->deadline, err) != 0 ||
            children_of(q, at, &children, &child_count, err) != 0)
            goto out;
        for (size_t i = 0; i < child_count; i++) {
            const struct hierarchy_file *file =
                file_entry(q, children[i].file_id, children[i].path);
            if (file == NULL) {
                cache_node_key_array_free(children, child_count);
                err_nomem(err);
                goto out;
            }
            long child = hierarchy_find(q, file->key, children[i].node_id);
            if (child < 0) {
                if (add_node(q, children[i].file_id, children[i].path, children[i].node_id, &child,
                             err) != 0) {
                    cache_node_key_array_free(children, child_count);
                    goto out;
                }
                link_child(q, at, child);
            } else if (q->nodes[child].parent < 0) {
                /* A root is above `at` exactly when it is the root of at's tree. */
                if (tree_root(q, at) == child) {
                    cache_node_key_array_free(children, child_count);
                    rc = cycle_error(q, child, at, err);
                    goto out;
                }
                link_child(q, at, child);
            } else if (q->nodes[child].parent != at) {
                if (note_claim(q, child, at, err) != 0) {
                    cache_node_key_array_free(children, child_count);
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

/* Lists the URI of `ref` once (an object remembers what is listed, so that
 * many missing parents are not a scan each). */
static int note_missing(struct hierarchy *q, const struct dson_ref *ref, struct err *err)
{
    char *uri = uri_for_node(ref->path, ref->id);
    if (uri == NULL)
        return err_nomem(err);
    if (json_object_get(q->missing_seen, uri) == NULL) {
        json_object_set_new(q->missing_seen, uri, json_true());
        json_array_append_new(q->missing, json_string(uri));
    }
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
    /* `at` is a root all along: it is its new parent's ancestor exactly
     * when it is the root of that parent's tree. */
    while (q->nodes[at].parent < 0 && q->nodes[at].node.parent_ref.key != NULL) {
        const struct dson_ref *ref = &q->nodes[at].node.parent_ref;
        if (deadline_check(q->deadline, err) != 0)
            return -1;
        /* A parent written against a base figure means the figure derived
         * from it, when that one is in the hierarchy. */
        long parent = ref->by_name ? -1 : find_derived(q, ref->key, ref->id);
        if (parent < 0 && ref->by_name && find_by_name(q, ref->key, ref->id, &parent, err) < 0)
            return -1;
        if (parent < 0 && !ref->by_name)
            parent = hierarchy_find(q, ref->key, ref->id);
        if (parent >= 0) {
            if (tree_root(q, parent) == at)
                return cycle_error(q, at, parent, err);
            link_child(q, parent, at);
            at = parent;
            continue;
        }
        /* A parent in the file the last node came from (a chain's next link)
         * is loaded straight away: the file is known to be there, so the
         * lookup that finds it is one query per node saved. */
        if (!ref->by_name && q->last_file_key != NULL && strcmp(ref->key, q->last_file_key) == 0) {
            struct err attempt;
            err_init(&attempt);
            int loaded =
                add_node(q, q->last_file_id, q->last_file_path, ref->id, &parent, &attempt);
            bool absent = loaded != 0 && attempt.kind == ERR_NOT_FOUND;
            if (loaded != 0 && !absent && err != NULL) {
                err_free(err);
                *err = attempt;
                return -1;
            }
            err_free(&attempt);
            if (loaded != 0 && !absent)
                return -1;
            if (loaded == 0) {
                if (tree_root(q, parent) == at)
                    return cycle_error(q, at, parent, err);
                link_child(q, parent, at);
                at = parent;
                continue;
            }
            ref = &q->nodes[at].node.parent_ref; /* not in that file: the slow way */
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
        /* By name, the node found may already be loaded under its id (by
         * id it is not: it was looked up above). */
        parent = -1;
        if (ref->by_name) {
            const struct hierarchy_file *file = file_entry(q, file_id, path);
            parent = file != NULL ? hierarchy_find(q, file->key, node_id) : -1;
        }
        int rc = parent >= 0 ? 0 : add_node(q, file_id, path, node_id, &parent, err);
        free(path);
        free(node_id);
        if (rc != 0)
            return -1;
        if (tree_root(q, parent) == at)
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

static int add_root(struct hierarchy *q, long root, struct err *err)
{
    if (q->nodes[root].root_listed)
        return 0;
    long *bigger = realloc(q->roots, (q->root_count + 1) * sizeof *bigger);
    if (bigger == NULL)
        return err_nomem(err);
    q->roots = bigger;
    q->roots[q->root_count++] = root;
    q->nodes[root].root_listed = true;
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
    if (rc <= 0)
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

/* ---- the checks that need whole trees ------------------------------- */

/* Pre-order numbers of the forest: node a is above-or-at x exactly when
 * pre[a] <= pre[x] <= end[a]; depth counts from the root. */
struct numbering {
    long *pre, *end, *depth;
};

static void numbering_free(struct numbering *f)
{
    free(f->pre);
    free(f->end);
    free(f->depth);
}

/* Numbers every tree by one iterative walk (no recursion: a chain is as
 * deep as it is long). */
static int number_forest(const struct hierarchy *q, struct numbering *f, struct err *err)
{
    size_t n = q->count;
    f->pre = malloc((n + 1) * sizeof *f->pre);
    f->end = malloc((n + 1) * sizeof *f->end);
    f->depth = malloc((n + 1) * sizeof *f->depth);
    if (f->pre == NULL || f->end == NULL || f->depth == NULL)
        return err_nomem(err);
    long counter = 0;
    for (size_t r = 0; r < n; r++) {
        if (q->nodes[r].parent >= 0)
            continue;
        long at = (long)r;
        f->depth[at] = 0;
        for (;;) {
            f->pre[at] = counter++;
            long child = q->nodes[at].first_child;
            if (child >= 0) {
                f->depth[child] = f->depth[at] + 1;
                at = child;
                continue;
            }
            /* A leaf: close it and each ancestor it is the last of. */
            while (at != (long)r && q->nodes[at].next_sibling < 0) {
                f->end[at] = counter - 1;
                at = q->nodes[at].parent;
            }
            f->end[at] = counter - 1;
            if (at == (long)r)
                break;
            long sibling = q->nodes[at].next_sibling;
            f->depth[sibling] = f->depth[at];
            at = sibling;
        }
    }
    return 0;
}

static bool is_above_or_at(const struct numbering *f, long above, long node)
{
    return f->pre[above] <= f->pre[node] && f->pre[node] <= f->end[above];
}

/* A child claimed by a second parent that it is above: the references loop. */
static int check_claims(struct hierarchy *q, const struct numbering *f, struct err *err)
{
    for (size_t i = 0; i < q->claim_count; i++)
        if (is_above_or_at(f, q->claims[i].child, q->claims[i].parent))
            return cycle_error(q, q->claims[i].child, q->claims[i].parent, err);
    return 0;
}

/*
 * conform_target (DAZ Studio's "fit to"): every node under a follower
 * (itself included) whose name is the name of a node under the target
 * takes that node's world transform; the others evaluate normally under
 * their follower parent. The namesake is the first breadth first under the
 * target, not looking into the follower's own subtree (followers are
 * usually children of their target and carry copies of its bones' names).
 * When followers nest, the one listed last wins, as if each were applied
 * in turn; a follower above its own target is left alone.
 *
 * Breadth-first order is (depth, pre-order number), so the namesake is the
 * node of that name with the least (depth, pre) in the target's pre range
 * less the follower's: a range minimum over the nodes sorted by (name,
 * pre). O(n log n) in all, where a search per node was O(n) each.
 */
struct namesake {
    const char *name;
    long pre;
    long node;
};

static int compare_namesakes(const void *a, const void *b)
{
    const struct namesake *x = a, *y = b;
    int c = strcmp(x->name, y->name);
    return c != 0 ? c : (x->pre > y->pre) - (x->pre < y->pre);
}

struct namesakes {
    struct namesake *sorted;
    size_t count;
    long *tree; /* a minimum segment tree over `sorted`: positions, -1 = none */
    size_t leaves;
    const struct numbering *f;
};

static long earlier(const struct namesakes *s, long a, long b)
{
    if (a < 0 || b < 0)
        return a < 0 ? b : a;
    long da = s->f->depth[s->sorted[a].node], db = s->f->depth[s->sorted[b].node];
    if (da != db)
        return da < db ? a : b;
    return s->sorted[a].pre < s->sorted[b].pre ? a : b;
}

/* The breadth-first-earliest of sorted[lo, hi). */
static long range_earliest(const struct namesakes *s, size_t lo, size_t hi)
{
    long best = -1;
    for (lo += s->leaves, hi += s->leaves; lo < hi; lo >>= 1, hi >>= 1) {
        if (lo & 1)
            best = earlier(s, best, s->tree[lo++]);
        if (hi & 1)
            best = earlier(s, best, s->tree[--hi]);
    }
    return best;
}

/* First position in sorted[lo, hi) whose pre is at least `pre`. */
static size_t first_pre(const struct namesakes *s, size_t lo, size_t hi, long pre)
{
    while (lo < hi) {
        size_t mid = lo + (hi - lo) / 2;
        if (s->sorted[mid].pre < pre)
            lo = mid + 1;
        else
            hi = mid;
    }
    return lo;
}

static long namesake_of(const struct namesakes *s, long target, long follower, const char *name)
{
    size_t lo = 0, hi = s->count;
    while (lo < hi) { /* the first entry of `name` */
        size_t mid = lo + (hi - lo) / 2;
        if (strcmp(s->sorted[mid].name, name) < 0)
            lo = mid + 1;
        else
            hi = mid;
    }
    size_t group = lo;
    hi = s->count;
    while (lo < hi) { /* past the last */
        size_t mid = lo + (hi - lo) / 2;
        if (strcmp(s->sorted[mid].name, name) <= 0)
            lo = mid + 1;
        else
            hi = mid;
    }
    size_t group_end = lo;
    const struct numbering *f = s->f;
    long ranges[2][2] = {{f->pre[target], f->end[target]}, {1, 0}};
    if (is_above_or_at(f, target, follower)) {
        ranges[0][1] = f->pre[follower] - 1;
        ranges[1][0] = f->end[follower] + 1;
        ranges[1][1] = f->end[target];
    }
    long best = -1;
    for (int r = 0; r < 2; r++) {
        if (ranges[r][0] > ranges[r][1])
            continue;
        size_t from = first_pre(s, group, group_end, ranges[r][0]);
        size_t to = first_pre(s, from, group_end, ranges[r][1] + 1);
        best = earlier(s, best, range_earliest(s, from, to));
    }
    return best >= 0 ? s->sorted[best].node : -1;
}

static int apply_conforms(struct hierarchy *q, const struct numbering *f, struct err *err)
{
    size_t n = q->count;
    long *governs = malloc((n + 1) * sizeof *governs);
    long *by_pre = malloc((n + 1) * sizeof *by_pre);
    struct namesakes s = {.f = f};
    int rc = -1;
    if (governs == NULL || by_pre == NULL)
        goto nomem;
    /* Which follower's conform decides each node: the last listed of those
     * it is under, found top-down in pre-order (parents before children). */
    for (size_t i = 0; i < n; i++)
        governs[i] = -1;
    bool any = false;
    for (size_t r = 0; r < q->conform_count; r++) {
        const struct hierarchy_conform *c = &q->conforms[r];
        if (is_above_or_at(f, c->follower, c->target))
            continue;
        governs[c->follower] = (long)r;
        any = true;
    }
    if (!any) {
        rc = 0;
        goto out;
    }
    for (size_t i = 0; i < n; i++)
        by_pre[f->pre[i]] = (long)i;
    for (size_t k = 0; k < n; k++) {
        long at = by_pre[k], parent = q->nodes[at].parent;
        if (parent >= 0 && governs[parent] > governs[at])
            governs[at] = governs[parent];
    }
    s.sorted = malloc((n + 1) * sizeof *s.sorted);
    s.count = n;
    for (s.leaves = 1; s.leaves < n; s.leaves <<= 1)
        ;
    s.tree = malloc(2 * s.leaves * sizeof *s.tree);
    if (s.sorted == NULL || s.tree == NULL)
        goto nomem;
    for (size_t i = 0; i < n; i++) {
        const char *name = q->nodes[i].node.name;
        s.sorted[i] = (struct namesake){name != NULL ? name : "", f->pre[i], (long)i};
    }
    qsort(s.sorted, n, sizeof *s.sorted, compare_namesakes);
    for (size_t i = 0; i < s.leaves; i++)
        s.tree[s.leaves + i] = i < n ? (long)i : -1;
    for (size_t i = s.leaves - 1; i >= 1; i--)
        s.tree[i] = earlier(&s, s.tree[2 * i], s.tree[2 * i + 1]);
    for (size_t k = 0; k < n; k++) {
        if ((k % DEADLINE_STRIDE) == 0 && deadline_check(q->deadline, err) != 0)
            goto out;
        long at = by_pre[k];
        if (governs[at] < 0)
            continue;
        const struct hierarchy_conform *c = &q->conforms[governs[at]];
        const char *name = q->nodes[at].node.name;
        q->nodes[at].follow = namesake_of(&s, c->target, c->follower, name != NULL ? name : "");
    }
    rc = 0;
    goto out;
nomem:
    err_nomem(err);
out:
    free(governs);
    free(by_pre);
    free(s.sorted);
    free(s.tree);
    return rc;
}

/* The checks left for the end: claims, then conform targets. */
static int finish_trees(struct hierarchy *q, struct err *err)
{
    struct numbering f = {0};
    int rc = -1;
    if (q->claim_count == 0 && q->conform_count == 0)
        return 0;
    if (number_forest(q, &f, err) == 0 && check_claims(q, &f, err) == 0 &&
        apply_conforms(q, &f, err) == 0)
        rc = 0;
    numbering_free(&f);
    return rc;
}

int hierarchy_build(struct cache *cache, const struct limits *limits,
                    const struct deadline *deadline, const char *figure, const char *const *nodes,
                    size_t node_count, struct hierarchy *out, struct err *err)
{
    struct hierarchy *q = out;
    memset(q, 0, sizeof *q);
    q->cache = cache;
    q->limits = limits;
    q->deadline = deadline;
    q->missing = json_array();
    q->missing_seen = json_object();
    if (q->missing == NULL || q->missing_seen == NULL)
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
        (void)snprintf(field, sizeof field, "nodes/%zu", i);
        if (deadline_check(q->deadline, err) != 0 ||
            locate_and_add(q, nodes[i], field, &index, err) != 0 ||
            link_ancestors(q, index, err) != 0)
            return -1;
        q->nodes[index].output = true;
        if (figure == NULL) {
            long root = tree_root(q, index);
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
    if (finish_trees(q, err) != 0)
        return -1;
    if (json_array_size(q->missing) > 0) {
        char first[300];
        (void)snprintf(first, sizeof first, "%s", json_string_value(json_array_get(q->missing, 0)));
        err_set(err, ERR_CONFLICT, "unresolved-parent",
                "the answer depends on %zu node(s) not in the cache, first %s",
                json_array_size(q->missing), first);
        err_add_extra(err, "missing", json_incref(q->missing));
        return -1;
    }
    return 0;
}
