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

#include "resolve.h"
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
 * one added is the one found (what a scan in walk order found), and a
 * thousand namesakes do not make one long probe chain. One probe finds
 * either the pair or the empty slot it goes into. */
/* Makes room in `index` for `more` entries (at most half full). */
static int index_reserve(struct hierarchy_index *index, size_t more, struct err *err)
{
    if ((index->count + more) * 2 <= index->size)
        return 0;
    size_t size = index->size == 0 ? 64 : index->size * 2;
    while ((index->count + more) * 2 > size)
        size *= 2;
    struct hierarchy_slot *slots = malloc(size * sizeof *slots);
    if (slots == NULL)
        return err_nomem(err);
    for (size_t i = 0; i < size; i++)
        slots[i].node = -1;
    for (size_t i = 0; i < index->size; i++) {
        if (index->slots[i].node < 0)
            continue;
        size_t at = index->slots[i].hash & (size - 1);
        /* Every slot was set above (empty: node -1). */
        // NOLINTNEXTLINE(clang-analyzer-core.UndefinedBinaryOperatorResult)
        while (slots[at].node >= 0)
            at = (at + 1) & (size - 1);
        slots[at] = index->slots[i];
    }
    free(index->slots);
    index->slots = slots;
    index->size = size;
    return 0;
}

/* Puts (hash, at) in `index`, which has room, without looking for a twin:
 * for texts that are unique (a file's node ids, a group's first). */
static void index_put(struct hierarchy_index *index, uint64_t hash, long at)
{
    assert(index->slots != NULL && index->size > 0);
    size_t mask = index->size - 1;
    size_t slot = hash & mask;
    while (index->slots[slot].node >= 0)
        slot = (slot + 1) & mask;
    index->slots[slot] = (struct hierarchy_slot){hash, at};
    index->count++;
}

static int index_add(struct hierarchy *q, struct hierarchy_index *index, enum index_kind kind,
                     long node, struct err *err)
{
    const char *a, *b;
    index_pair(&q->nodes[node], kind, &a, &b);
    if (a == NULL)
        return 0;
    if (index_reserve(index, 1, err) != 0)
        return -1;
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

/* Remembers that the file at `key` (the file entry's own text) is `file_id`. */
static int file_key_put(struct hierarchy *q, const char *key, long long file_id)
{
    if ((q->file_count + 1) * 2 > q->file_key_size) {
        size_t size = q->file_key_size == 0 ? 16 : q->file_key_size * 2;
        while ((q->file_count + 1) * 2 > size)
            size *= 2;
        struct hierarchy_key_slot *slots = calloc(size, sizeof *slots);
        if (slots == NULL)
            return -1;
        for (size_t i = 0; i < q->file_key_size; i++) {
            if (q->file_keys[i].key == NULL)
                continue;
            size_t at = q->file_keys[i].hash & (size - 1);
            while (slots[at].key != NULL)
                at = (at + 1) & (size - 1);
            slots[at] = q->file_keys[i];
        }
        free(q->file_keys);
        q->file_keys = slots;
        q->file_key_size = size;
    }
    uint64_t hash = hash_key("", key);
    size_t mask = q->file_key_size - 1, at = hash & mask;
    while (q->file_keys[at].key != NULL) {
        if (q->file_keys[at].hash == hash && strcmp(q->file_keys[at].key, key) == 0)
            return 0; /* two ids for one key: the first stays (one snapshot has one) */
        at = (at + 1) & mask;
    }
    q->file_keys[at] = (struct hierarchy_key_slot){hash, key, file_id};
    return 0;
}

/* The file entry of `file_id`, or NULL when none was made. */
static struct hierarchy_file *file_by_id(struct hierarchy *q, long long file_id)
{
    if (q->file_size == 0)
        return NULL;
    size_t mask = q->file_size - 1;
    size_t at = (size_t)((uint64_t)file_id * 0x9e3779b97f4a7c15ull) & mask;
    while (q->files[at].path != NULL && q->files[at].file_id != file_id)
        at = (at + 1) & mask;
    return q->files[at].path != NULL ? &q->files[at] : NULL;
}

/* The file entry at `key`, or NULL when the walk has met no file there. */
static struct hierarchy_file *file_by_key(struct hierarchy *q, const char *key)
{
    if (q->file_key_size == 0)
        return NULL;
    uint64_t hash = hash_key("", key);
    size_t mask = q->file_key_size - 1;
    for (size_t at = hash & mask; q->file_keys[at].key != NULL; at = (at + 1) & mask)
        if (q->file_keys[at].hash == hash && strcmp(q->file_keys[at].key, key) == 0)
            return file_by_id(q, q->file_keys[at].file_id);
    return NULL;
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
    if (file_key_put(q, f->key, file_id) != 0)
        return NULL;
    return f;
}

long hierarchy_find(const struct hierarchy *q, const char *key, const char *id)
{
    return index_find(q, &q->by_id, INDEX_ID, key, id);
}

/* The nodes' texts and channels live in q->blocks (blocks.h), for as
 * long as the walk. */

static bool channel_is_default(const struct dson_channel *c)
{
    return !c->present && !c->has_value && !c->has_current_value && !c->has_min && !c->has_max &&
           !c->clamped && !c->locked && c->value == 0 && c->current_value == 0 && c->min == 0 &&
           c->max == 0;
}

/* What the rig takes of `node`, copied into q's blocks as *def; `previous`
 * (may be NULL) lends its reference texts when they are the same. */
static int def_from_node(struct hierarchy *q, const struct dson_node *node,
                         const struct hierarchy_def *previous, struct hierarchy_def *def,
                         struct err *err)
{
    bool failed = false;
    memset(def, 0, sizeof *def);
    def->id = blocks_text(&q->blocks, node->id, &failed);
    def->name = node->name != NULL && node->id != NULL && strcmp(node->name, node->id) == 0
                    ? def->id
                    : blocks_text(&q->blocks, node->name, &failed);
    def->type = previous != NULL && node->type != NULL && strcmp(node->type, previous->type) == 0
                    ? previous->type
                    : blocks_text(&q->blocks, node->type, &failed);
    def->order = node->order;
    def->inherits_scale = node->inherits_scale;
    def->ordinal = node->ordinal;
    const struct dson_ref *refs[2] = {&node->parent_ref, &node->source_ref};
    struct dson_ref *copies[2] = {&def->parent_ref, &def->source_ref};
    for (int r = 0; r < 2; r++) {
        if (refs[r]->key == NULL)
            continue;
        const struct dson_ref *same = previous == NULL ? NULL
                                      : r == 0         ? &previous->parent_ref
                                                       : &previous->source_ref;
        copies[r]->path = blocks_text_shared(&q->blocks, refs[r]->path,
                                             same != NULL ? same->path : NULL, &failed);
        copies[r]->key =
            blocks_text_shared(&q->blocks, refs[r]->key, same != NULL ? same->key : NULL, &failed);
        copies[r]->id = blocks_text(&q->blocks, refs[r]->id, &failed);
        copies[r]->by_name = refs[r]->by_name;
    }
    /* The channels the file says anything of, found in one pass. */
    int kept[DSON_SLOT_COUNT];
    size_t count = 0;
    for (int slot = 0; slot < DSON_SLOT_COUNT; slot++)
        if (!channel_is_default(&node->channels[slot]))
            kept[count++] = slot;
    if (count > 0) {
        struct hierarchy_channel *channels =
            blocks_alloc(&q->blocks, count * sizeof *channels, false);
        if (channels == NULL)
            return err_nomem(err);
        for (size_t k = 0; k < count; k++) {
            channels[k].slot = kept[k];
            channels[k].channel = node->channels[kept[k]];
            channels[k].channel.raw = NULL;
        }
        def->channels = channels;
        def->channel_count = count;
    }
    return failed ? err_nomem(err) : 0;
}

/* A dson_node of its own (release with dson_node_free) made of `def`: for
 * the scene code, which edits a definition into an instance. */
static int node_from_def(const struct hierarchy_def *def, struct dson_node *node, struct err *err)
{
    memset(node, 0, sizeof *node);
    node->id = strdup(def->id);
    node->name = strdup(def->name);
    node->type = strdup(def->type);
    node->order = def->order;
    node->inherits_scale = def->inherits_scale;
    bool failed = node->id == NULL || node->name == NULL || node->type == NULL;
    const struct dson_ref *refs[2] = {&def->parent_ref, &def->source_ref};
    struct dson_ref *copies[2] = {&node->parent_ref, &node->source_ref};
    for (int r = 0; r < 2; r++) {
        if (refs[r]->key == NULL)
            continue;
        copies[r]->path = strdup(refs[r]->path);
        copies[r]->key = strdup(refs[r]->key);
        copies[r]->id = strdup(refs[r]->id);
        copies[r]->by_name = refs[r]->by_name;
        failed =
            failed || copies[r]->path == NULL || copies[r]->key == NULL || copies[r]->id == NULL;
    }
    for (size_t c = 0; c < def->channel_count; c++)
        node->channels[def->channels[c].slot] = def->channels[c].channel;
    if (failed) {
        dson_node_free(node);
        return err_nomem(err);
    }
    return 0;
}

/* ---- files: all of a file's nodes, read at once ---------------------- */

struct rows_read {
    struct hierarchy *q;
    struct hierarchy_def *rows;
    size_t count, capacity;
};

static int read_row(void *context, const struct dson_node *node, struct err *err)
{
    struct rows_read *r = context;
    if ((r->count & (DEADLINE_STRIDE - 1)) == 0 && deadline_check(r->q->deadline, err) != 0)
        return -1;
    if (r->count == r->capacity) {
        size_t capacity = r->capacity == 0 ? 64 : r->capacity * 2;
        struct hierarchy_def *bigger = realloc(r->rows, capacity * sizeof *bigger);
        if (bigger == NULL)
            return err_nomem(err);
        r->rows = bigger;
        r->capacity = capacity;
    }
    const struct hierarchy_def *previous = r->count > 0 ? &r->rows[r->count - 1] : NULL;
    if (def_from_node(r->q, node, previous, &r->rows[r->count], err) != 0)
        return -1;
    r->count++;
    return 0;
}

/* The row of node `id` in `f` (has_rows), or NULL. */
static const struct hierarchy_def *row_find(const struct hierarchy_file *f, const char *id)
{
    if (f->by_id.size == 0)
        return NULL;
    uint64_t hash = hash_key("", id);
    size_t mask = f->by_id.size - 1;
    for (size_t at = hash & mask; f->by_id.slots[at].node >= 0; at = (at + 1) & mask)
        if (f->by_id.slots[at].hash == hash && strcmp(f->rows[f->by_id.slots[at].node].id, id) == 0)
            return &f->rows[f->by_id.slots[at].node];
    return NULL;
}

/* The definition of node `node_id` of file `file_id` (at `path`), reading
 * the whole file the first time one of its nodes is needed.
 * Errors: "node-not-found" when the file has no such node, and the cache's. */
static int get_def(struct hierarchy *q, long long file_id, const char *path, const char *node_id,
                   const struct hierarchy_def **out, struct err *err)
{
    if (file_entry(q, file_id, path) == NULL)
        return err_nomem(err);
    struct hierarchy_file *f = file_by_id(q, file_id);
    if (!f->has_rows) {
        struct rows_read r = {q, NULL, 0, 0};
        struct hierarchy_index by_id = {0};
        if (cache_each_node_values(q->cache, file_id, read_row, &r, err) != 0 ||
            index_reserve(&by_id, r.count, err) != 0) {
            free(r.rows);
            free(by_id.slots);
            return -1;
        }
        for (size_t i = 0; i < r.count; i++)
            index_put(&by_id, hash_key("", r.rows[i].id), (long)i);
        f = file_by_id(q, file_id); /* nothing above adds files; looked up again all the same */
        f->rows = r.rows;
        f->row_count = r.count;
        f->by_id = by_id;
        f->has_rows = true;
        /* A walk that reads a file mostly takes its nodes: append_def
         * makes room for them at its next growth rather than doubling,
         * which copied a 100,000-node chain's nodes over and over. (Not
         * here: callers hold node pointers across this call.) */
        if (q->count + r.count > q->expected_nodes)
            q->expected_nodes = q->count + r.count;
    }
    *out = row_find(f, node_id);
    if (*out == NULL)
        return err_set(err, ERR_NOT_FOUND, "node-not-found", "no node \"%s\" in that file",
                       node_id);
    return 0;
}

/* ---- children: every parent reference into a file, read at once ----- */

struct referrers_read {
    struct hierarchy *q;
    struct hierarchy_referrers *table;
    size_t capacity;
    long long last_file_id;    /* the last referring file and its key's copy, shared by */
    const char *last_path_key; /* the rows of that file that follow */
};

static int read_referrer(void *context, const struct cache_referrer *r, struct err *err)
{
    struct referrers_read *read = context;
    struct hierarchy *q = read->q;
    struct hierarchy_referrers *t = read->table;
    if ((t->count & (DEADLINE_STRIDE - 1)) == 0 && deadline_check(q->deadline, err) != 0)
        return -1;
    if (t->count == read->capacity) {
        size_t capacity = read->capacity == 0 ? 16 : read->capacity * 2;
        struct hierarchy_referrer *bigger = realloc(t->items, capacity * sizeof *bigger);
        if (bigger == NULL)
            return err_nomem(err);
        t->items = bigger;
        read->capacity = capacity;
    }
    const struct hierarchy_file *file = file_entry(q, r->file_id, r->path);
    bool failed = file == NULL;
    assert(t->items != NULL && t->count < read->capacity);
    struct hierarchy_referrer *item = &t->items[t->count];
    const struct hierarchy_referrer *previous = t->count > 0 ? &t->items[t->count - 1] : NULL;
    item->target_id = previous != NULL && strcmp(previous->target_id, r->target_id) == 0
                          ? previous->target_id
                          : blocks_text(&q->blocks, r->target_id, &failed);
    item->by_name = -1;
    item->file_id = r->file_id;
    item->path = file != NULL ? file->path : NULL;
    item->file_key = file != NULL ? file->key : NULL;
    if (read->last_path_key == NULL || read->last_file_id != r->file_id) {
        read->last_path_key = blocks_text(&q->blocks, r->path_key, &failed);
        read->last_file_id = r->file_id;
    }
    item->path_key = read->last_path_key;
    item->node_id = blocks_text(&q->blocks, r->node_id, &failed);
    item->ordinal = -1;
    item->group_end = -1;
    item->group_sorted = false;
    if (failed)
        return err_nomem(err);
    t->count++;
    return 0;
}

/* The order of cache_children: by file key, then position in the file. */
static int compare_referrers(const void *a, const void *b)
{
    const struct hierarchy_referrer *x = a, *y = b;
    int c = strcmp(x->path_key, y->path_key);
    return c != 0 ? c : (x->ordinal > y->ordinal) - (x->ordinal < y->ordinal);
}

/* The parent references into the file at `key`, read on first use. */
static int referrers_of(struct hierarchy *q, const char *key, struct hierarchy_referrers **out,
                        struct err *err)
{
    uint64_t hash = hash_key("", key);
    struct hierarchy_index *index = &q->referrers_by_key;
    if (index->size > 0) {
        size_t mask = index->size - 1;
        for (size_t at = hash & mask; index->slots[at].node >= 0; at = (at + 1) & mask)
            if (index->slots[at].hash == hash &&
                strcmp(q->referrers[index->slots[at].node].key, key) == 0) {
                *out = &q->referrers[index->slots[at].node];
                return 0;
            }
    }
    struct hierarchy_referrers *bigger =
        realloc(q->referrers, (q->referrer_count + 1) * sizeof *bigger);
    if (bigger == NULL)
        return err_nomem(err);
    q->referrers = bigger;
    struct hierarchy_referrers *t = &q->referrers[q->referrer_count];
    memset(t, 0, sizeof *t);
    t->key = strdup(key);
    if (t->key == NULL || index_reserve(index, 1, err) != 0) {
        free(t->key);
        return t->key == NULL ? err_nomem(err) : -1;
    }
    q->referrer_count++; /* from here hierarchy_free releases it */
    struct referrers_read read = {q, t, 0, 0, NULL};
    if (cache_each_referrer(q->cache, key, "parent", read_referrer, &read, err) != 0)
        return -1;
    /* Rows come by target; a target's group is put in cache_children's
     * order when first asked for (a group of one is in it already). */
    size_t groups = 0;
    for (size_t i = 0; i < t->count;) {
        size_t end = i + 1;
        while (end < t->count && strcmp(t->items[end].target_id, t->items[i].target_id) == 0)
            end++;
        t->items[i].group_end = (long)end;
        t->items[i].group_sorted = end == i + 1;
        groups++;
        i = end;
    }
    if (index_reserve(&t->groups, groups, err) != 0)
        return -1;
    for (size_t i = 0; i < t->count; i = (size_t)t->items[i].group_end)
        index_put(&t->groups, hash_key("", t->items[i].target_id), (long)i);
    index_put(index, hash, (long)(q->referrer_count - 1));
    *out = t;
    return 0;
}

/* Reads which of referrers [first, end) are by name, where not read yet. */
static int group_schemes(struct hierarchy *q, struct hierarchy_referrers *t, size_t first,
                         size_t end, struct err *err)
{
    for (size_t k = first; k < end; k++) {
        struct hierarchy_referrer *r = &t->items[k];
        bool by_name = false;
        if (r->by_name >= 0)
            continue;
        if (cache_ref_by_name(q->cache, r->file_id, r->node_id, "parent", &by_name, err) < 0)
            return -1;
        r->by_name = by_name ? 1 : 0;
    }
    return 0;
}

/* Reads the positions of referrers [first, end) not read yet. */
static int group_ordinals(struct hierarchy *q, struct hierarchy_referrers *t, size_t first,
                          size_t end, struct err *err)
{
    for (size_t k = first; k < end; k++) {
        struct hierarchy_referrer *r = &t->items[k];
        const struct hierarchy_def *def;
        if (r->ordinal >= 0)
            continue;
        if (get_def(q, r->file_id, r->path, r->node_id, &def, err) != 0)
            return -1;
        r->ordinal = def->ordinal;
    }
    return 0;
}

/* The referrers of `t` that name `target_id`: [*first, *end), in
 * cache_children's order (found the first time: the referring nodes'
 * positions come with their files' rows, which the walk reads next). */
static int referrer_group(struct hierarchy *q, struct hierarchy_referrers *t, const char *target_id,
                          size_t *first, size_t *end, struct err *err)
{
    *first = *end = 0;
    if (t->groups.size == 0)
        return 0;
    uint64_t hash = hash_key("", target_id);
    size_t mask = t->groups.size - 1;
    for (size_t at = hash & mask; t->groups.slots[at].node >= 0; at = (at + 1) & mask) {
        long i = t->groups.slots[at].node;
        if (t->groups.slots[at].hash != hash || strcmp(t->items[i].target_id, target_id) != 0)
            continue;
        *first = (size_t)i;
        *end = (size_t)t->items[i].group_end;
        if (t->items[i].group_sorted)
            return 0;
        if (group_ordinals(q, t, *first, *end, err) != 0)
            return -1;
        qsort(&t->items[*first], *end - *first, sizeof *t->items, compare_referrers);
        t->items[*first].group_end = (long)*end;
        t->items[*first].group_sorted = true;
        return 0;
    }
    return 0;
}

/* Appends to q->children the nodes whose parent is the node (key, id) whose
 * name is `name` (NULL: the id), as cache_children orders them: references
 * by id (any scheme), merged with name-scheme references by its name. */
static int add_children(struct hierarchy *q, const char *key, const char *id, const char *name,
                        size_t *count, struct err *err)
{
    struct hierarchy_referrers *t = NULL;
    size_t a, a_end, b = 0, b_end = 0;
    if (referrers_of(q, key, &t, err) != 0 || referrer_group(q, t, id, &a, &a_end, err) != 0 ||
        (name != NULL && strcmp(name, id) != 0 && referrer_group(q, t, name, &b, &b_end, err) != 0))
        return -1;
    /* Of the name's group only name-scheme references count; the two
     * groups are merged by position. */
    if (b < b_end && group_schemes(q, t, b, b_end, err) != 0)
        return -1;
    if (a < a_end && b < b_end &&
        (group_ordinals(q, t, a, a_end, err) != 0 || group_ordinals(q, t, b, b_end, err) != 0))
        return -1;
    size_t need = *count + (a_end - a) + (b_end - b);
    if (need > q->children_capacity) {
        size_t capacity = q->children_capacity == 0 ? 16 : q->children_capacity;
        while (capacity < need)
            capacity *= 2;
        const struct hierarchy_referrer **bigger = realloc(q->children, capacity * sizeof *bigger);
        if (bigger == NULL)
            return err_nomem(err);
        q->children = bigger;
        q->children_capacity = capacity;
    }
    while (b < b_end && t->items[b].by_name != 1)
        b++;
    while (a < a_end || b < b_end) {
        bool take_a =
            b >= b_end || (a < a_end && compare_referrers(&t->items[a], &t->items[b]) < 0);
        q->children[(*count)++] = take_a ? &t->items[a++] : &t->items[b++];
        while (b < b_end && t->items[b].by_name != 1)
            b++;
    }
    return 0;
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
        free(q->files[i].rows);
        free(q->files[i].by_id.slots);
    }
    free(q->files);
    free(q->file_keys);
    for (size_t i = 0; i < q->referrer_count; i++) {
        free(q->referrers[i].key);
        free(q->referrers[i].items);
        free(q->referrers[i].groups.slots);
    }
    free(q->referrers);
    free(q->referrers_by_key.slots);
    free(q->children);
    blocks_free(&q->blocks);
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

/* Appends a node made of `def` (its texts and channels borrowed). */
static int append_def(struct hierarchy *q, long long file_id, const char *path,
                      const struct hierarchy_def *def, long *index_out, struct err *err)
{
    if (q->count >= q->limits->nodes_per_query) {
        err_set(err, ERR_TOO_LARGE, "too-many-nodes",
                "the request needs more than %zu nodes (nodes_per_query)",
                q->limits->nodes_per_query);
        return -1;
    }
    if (q->count == q->capacity) {
        size_t capacity = q->capacity == 0 ? 64 : q->capacity * 2;
        if (capacity < q->expected_nodes)
            capacity = q->expected_nodes < q->limits->nodes_per_query ? q->expected_nodes
                                                                      : q->limits->nodes_per_query;
        if (capacity <= q->count)
            capacity = q->count + 1;
        struct hierarchy_node *bigger = realloc(q->nodes, capacity * sizeof *bigger);
        if (bigger == NULL)
            return err_nomem(err);
        q->nodes = bigger;
        q->capacity = capacity;
    }
    const struct hierarchy_file *file = file_entry(q, file_id, path);
    if (file == NULL)
        return err_nomem(err);
    struct hierarchy_node *n = &q->nodes[q->count];
    memset(n, 0, sizeof *n);
    n->parent = n->first_child = n->next_sibling = n->last_child = n->follow = -1;
    n->file_id = file_id;
    n->path = file->path;
    n->key = file->key;
    n->node = *def;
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

/* Appends a node made of `node` (a scene's instance), which it frees. */
static int append_node(struct hierarchy *q, long long file_id, const char *path,
                       struct dson_node *node, long *index_out, struct err *err)
{
    struct hierarchy_def def;
    int rc = def_from_node(q, node, NULL, &def, err);
    dson_node_free(node);
    if (rc != 0)
        return -1;
    return append_def(q, file_id, path, &def, index_out, err);
}

/* Gets node (file_id, path, node_id) from the cache and appends it.
 * Errors: "node-not-found" when the file has no such node, and the cache's. */
static int add_node(struct hierarchy *q, long long file_id, const char *path, const char *node_id,
                    long *index_out, struct err *err)
{
    const struct hierarchy_def *def;
    if (get_def(q, file_id, path, node_id, &def, err) != 0)
        return -1;
    return append_def(q, file_id, path, def, index_out, err);
}

/* The definition of node (file_id, node_id) as a dson_node of its own. */
static int get_node(struct hierarchy *q, long long file_id, const char *path, const char *node_id,
                    struct dson_node *node, struct err *err)
{
    const struct hierarchy_def *def;
    memset(node, 0, sizeof *node);
    if (get_def(q, file_id, path, node_id, &def, err) != 0)
        return -1;
    return node_from_def(def, node, err);
}

static int ingest_if_absent(struct hierarchy *q, const struct dson_ref *ref, struct err *err);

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
        if (found == 0 && ingest_if_absent(q, &instance->url_ref, err) == 1)
            found =
                cache_resolve_ref(q->cache, &instance->url_ref, &def_file, &def_path, &def_id, err);
        if (found < 0)
            return -1;
    }
    if (found == 1) {
        int rc = get_node(q, def_file, def_path, def_id, node, err);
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
        size_t child_count = 0;
        if (deadline_check(q->deadline, err) != 0)
            goto out;
        /* The texts stay where they are when the node array moves. */
        const char *def_key = q->nodes[at].definition_key;
        const char *def_id = q->nodes[at].definition_id;
        if (add_children(q, def_key, def_id, NULL, &child_count, err) != 0)
            goto out;
        for (size_t c = 0; c < child_count; c++) {
            const struct hierarchy_referrer *child = q->children[c];
            char *pair = NULL;
            bool same_file = strcmp(child->file_key, def_key) == 0;
            if (same_file && asprintf(&pair, "%s\x1f%s", child->file_key, child->node_id) < 0)
                pair = NULL;
            bool skip = !same_file || pair == NULL || json_object_get(named, pair) != NULL ||
                        hierarchy_find(q, scene_key, child->node_id) >= 0;
            if (!skip) {
                struct dson_node node;
                long index;
                json_object_set_new(named, pair, json_true());
                int got = get_node(q, child->file_id, child->path, child->node_id, &node, err);
                /* Its parent is the instance it hangs under, not a reference. */
                if (got == 0)
                    dson_ref_free(&node.parent_ref);
                if (got != 0 || append_node(q, file_id, path, &node, &index, err) != 0) {
                    free(pair);
                    goto out;
                }
                struct hierarchy_node *n = &q->nodes[index];
                n->is_instance = true;
                n->definition_uri = uri_for_node(child->path, child->node_id);
                n->definition_key = strdup(child->file_key);
                n->definition_id = strdup(child->node_id);
                if (n->definition_uri == NULL || n->definition_key == NULL ||
                    n->definition_id == NULL) {
                    free(pair);
                    goto nomem;
                }
                link_child(q, at, index);
                if (tail == capacity) {
                    capacity *= 2;
                    long *bigger = realloc(queue, capacity * sizeof *bigger);
                    if (bigger == NULL) {
                        free(pair);
                        goto nomem;
                    }
                    queue = bigger;
                }
                queue[tail++] = index;
            }
            free(pair);
        }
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

/* Adds every instance of the scene file to the walk (once per file). */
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
    if (cache_get_instances(q->cache, file_id, &instances, &count, err) != 0)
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
static int children_of(struct hierarchy *q, long at, size_t *count, struct err *err)
{
    const struct hierarchy_node *n = &q->nodes[at];
    *count = 0;
    if (add_children(q, n->key, n->node.id, n->node.name, count, err) != 0)
        return -1;
    const struct dson_ref *source = &n->node.source_ref;
    if (source->key == NULL || source->by_name)
        return 0;
    size_t own = *count;
    if (add_children(q, source->key, source->id, NULL, count, err) != 0)
        return -1;
    size_t total = own;
    for (size_t i = own; i < *count; i++)
        if (strcmp(q->children[i]->file_key, source->key) != 0)
            q->children[total++] = q->children[i];
    *count = total;
    return 0;
}

/* The first node added that is derived from (key, id) through `source`, or -1. */
static long find_derived(const struct hierarchy *q, const char *key, const char *id)
{
    return index_find(q, &q->by_source, INDEX_SOURCE, key, id);
}

/* The first node added of the file `key` whose name (then id) is `name`:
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
static int add_subtree(struct hierarchy *q, long root, struct err *err)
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
        size_t child_count = 0;
        if (deadline_check(q->deadline, err) != 0 || children_of(q, at, &child_count, err) != 0)
            goto out;
        for (size_t i = 0; i < child_count; i++) {
            const struct hierarchy_referrer *r = q->children[i];
            long child = hierarchy_find(q, r->file_key, r->node_id);
            if (child < 0) {
                if (add_node(q, r->file_id, r->path, r->node_id, &child, err) != 0)
                    goto out;
                link_child(q, at, child);
            } else if (q->nodes[child].parent < 0) {
                /* A root is above `at` exactly when it is the root of at's tree. */
                if (tree_root(q, at) == child) {
                    rc = cycle_error(q, child, at, err);
                    goto out;
                }
                link_child(q, at, child);
            } else if (q->nodes[child].parent != at) {
                if (note_claim(q, child, at, err) != 0)
                    goto out;
                continue;
            }
            if (q->nodes[child].visit == q->epoch)
                continue;
            q->nodes[child].visit = q->epoch;
            if (tail == capacity) {
                capacity *= 2;
                long *bigger = realloc(queue, capacity * sizeof *bigger);
                if (bigger == NULL) {
                    err_nomem(err);
                    goto out;
                }
                queue = bigger;
            }
            queue[tail++] = child;
        }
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
 * cache to ingest it on demand: 1 ingested, 0 not (an error counts as not: the
 * reference is then reported missing). */
static int ingest_if_absent(struct hierarchy *q, const struct dson_ref *ref, struct err *err)
{
    struct cache_file present = {0};
    struct err ingest_err;
    (void)err;
    if (cache_get_file(q->cache, ref->key, &present, NULL) == 0) {
        cache_file_free(&present);
        return 0;
    }
    err_init(&ingest_err);
    int ingested = cache_ingest_missing(q->cache, ref->path, &ingest_err);
    err_free(&ingest_err);
    return ingested == 1;
}

/* Links `index` to its parent, adding ancestors as needed, up to a root,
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
        /* A parent by id in a file the walk has met (a chain's next link)
         * is in that file's rows or nowhere: the file is in the cache, so
         * the lookup below would find the same, one query per node later. */
        struct hierarchy_file *known = ref->by_name ? NULL : file_by_key(q, ref->key);
        if (known != NULL) {
            const struct hierarchy_def *def;
            long long known_id = known->file_id;
            const char *known_path = known->path;
            struct err attempt;
            err_init(&attempt);
            int got = get_def(q, known_id, known_path, ref->id, &def, &attempt);
            if (got != 0 && attempt.kind != ERR_NOT_FOUND) {
                if (err != NULL) {
                    err_free(err);
                    *err = attempt;
                } else {
                    err_free(&attempt);
                }
                return -1;
            }
            err_free(&attempt);
            if (got != 0)
                return note_missing(q, ref, err);
            if (append_def(q, known_id, known_path, def, &parent, err) != 0)
                return -1;
            if (tree_root(q, parent) == at)
                return cycle_error(q, at, parent, err);
            link_child(q, parent, at);
            at = parent;
            continue;
        }
        long long file_id = 0;
        char *path = NULL, *node_id = NULL;
        int found = cache_resolve_ref(q->cache, ref, &file_id, &path, &node_id, err);
        if (found == 0 && ingest_if_absent(q, ref, err) == 1)
            found = cache_resolve_ref(q->cache, ref, &file_id, &path, &node_id, err);
        if (found < 0)
            return -1;
        if (found == 0)
            return note_missing(q, ref, err);
        /* By name, the node found may already be added under its id (by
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
 * When `uri` names an instance of a scene (FILE.duf#instance_id), adds the
 * scene's instances and sets *index: 1. When it names no instance: 0.
 */
static int resolve_instance(struct hierarchy *q, const char *uri, long *index, struct err *err)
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
    if (path == NULL || resolve_file(q->cache, path, false, NULL, &file, NULL) != 0)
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

/* Resolves the node `uri` names and adds it: a scene instance first, then a
 * definition. */
static int resolve_and_add(struct hierarchy *q, const char *uri, const char *field, long *index,
                           struct err *err)
{
    int instance = resolve_instance(q, uri, index, err);
    if (instance != 0)
        return instance < 0 ? -1 : 0;
    struct resolved_node where;
    if (resolve_node(q->cache, uri, q->context_path, field, &where, err) != 0)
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
    resolved_node_free(&where);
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
        if (resolve_and_add(q, figure, "figure", &root, err) != 0)
            return -1;
        q->context_path = q->nodes[root].path;
        if (!q->nodes[root].is_instance && add_subtree(q, root, err) != 0)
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
            resolve_and_add(q, nodes[i], field, &index, err) != 0 ||
            link_ancestors(q, index, err) != 0)
            return -1;
        q->nodes[index].output = true;
        if (figure == NULL) {
            long root = tree_root(q, index);
            size_t before = q->root_count;
            if (add_root(q, root, err) != 0)
                return -1;
            if (q->root_count > before && !q->nodes[root].is_instance &&
                add_subtree(q, root, err) != 0)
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
