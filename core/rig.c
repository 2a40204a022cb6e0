/*
 * rig: compile a hierarchy, its modifiers and their formulas into the
 * immutable structure queries evaluate (see rig.h).
 *
 * The compile reads the cache in one read transaction: the hierarchy
 * (hierarchy.c), the modifiers whose parent names a node of it, and the
 * formulas whose output names an asset of one of its files. Formula URLs
 * are resolved to slots within the figure the formula's modifier belongs
 * to, inputs that are not there are reported, and the formulas are put in
 * dependency order with Tarjan's strongly connected components, so that a
 * cycle is found and left out rather than evaluated.
 */
#define _GNU_SOURCE
#include "rig.h"

#include <assert.h>
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hierarchy.h"
#include "json_text.h"
#include "sha256.h"
#include "uri.h"

/* A compile that ingested files on demand starts again on the new version;
 * each attempt can only add files, so this bounds a chain of ingests. */
#define RIG_COMPILE_ATTEMPTS 16

/* ---- a text → index map (open addressing; keys owned) ---------------- */

struct name_map {
    char **keys;
    long *values;
    size_t size; /* a power of two, or 0 */
    size_t count;
};

/* Eight bytes a step: keys are a file path and an id, 60 to 100 bytes, and
 * a byte-at-a-time hash of them was a tenth of a big rig's compile. */
static uint64_t hash_text(const char *text)
{
    size_t len = strlen(text);
    uint64_t h = 1469598103934665603ull ^ (len * 0x9E3779B97F4A7C15ull);
    const char *p = text;
    for (; len >= 8; len -= 8, p += 8) {
        uint64_t word;
        memcpy(&word, p, sizeof word);
        h = (h ^ word) * 0xff51afd7ed558ccdull;
        h ^= h >> 32;
    }
    uint64_t tail = 0;
    memcpy(&tail, p, len);
    h = (h ^ tail) * 0xc4ceb9fe1a85ec53ull;
    return h ^ (h >> 29);
}

static long map_get(const struct name_map *map, const char *key)
{
    if (map->size == 0)
        return -1;
    for (size_t at = hash_text(key) & (map->size - 1);; at = (at + 1) & (map->size - 1)) {
        if (map->keys[at] == NULL)
            return -1;
        if (strcmp(map->keys[at], key) == 0)
            return map->values[at];
    }
}

/* Stores key → value unless key is there; steals `key` either way. */
static int map_put(struct name_map *map, char *key, long value, struct err *err)
{
    if (key == NULL)
        return err_nomem(err);
    if ((map->count + 1) * 2 > map->size) {
        size_t size = map->size == 0 ? 64 : map->size * 2;
        char **keys = calloc(size, sizeof *keys);
        long *values = calloc(size, sizeof *values);
        if (keys == NULL || values == NULL) {
            free(keys);
            free(values);
            free(key);
            return err_nomem(err);
        }
        for (size_t i = 0; i < map->size; i++) {
            if (map->keys[i] == NULL)
                continue;
            size_t at = hash_text(map->keys[i]) & (size - 1);
            while (keys[at] != NULL)
                at = (at + 1) & (size - 1);
            keys[at] = map->keys[i];
            values[at] = map->values[i];
        }
        free(map->keys);
        free(map->values);
        map->keys = keys;
        map->values = values;
        map->size = size;
    }
    size_t at = hash_text(key) & (map->size - 1);
    while (map->keys[at] != NULL) {
        if (strcmp(map->keys[at], key) == 0) {
            free(key);
            return 0;
        }
        at = (at + 1) & (map->size - 1);
    }
    map->keys[at] = key;
    map->values[at] = value;
    map->count++;
    return 0;
}

static void map_free(struct name_map *map)
{
    for (size_t i = 0; i < map->size; i++)
        free(map->keys[i]);
    free(map->keys);
    free(map->values);
    memset(map, 0, sizeof *map);
}

/* "key\x1fid" or, with figure >= 0, "key\x1fid\x1ffigure": the texts the
 * compile's maps are keyed by. Built by hand, not by printf, which was a
 * tenth of a big rig's compile time. Writes into out (which has room for
 * it) when out is not NULL; returns the size the text needs, NUL included. */
static size_t build_text(char *out, const char *key, const char *id, long figure)
{
    size_t key_len = strlen(key), id_len = strlen(id);
    char digits[JSON_TEXT_INTEGER_MAX];
    size_t digit_count = figure >= 0 ? json_text_integer(figure, digits) : 0;
    size_t need = key_len + 1 + id_len + (figure >= 0 ? 1 + digit_count : 0) + 1;
    if (out == NULL)
        return need;
    char *p = out;
    memcpy(p, key, key_len);
    p += key_len;
    *p++ = '\x1f';
    memcpy(p, id, id_len);
    p += id_len;
    if (figure >= 0) {
        *p++ = '\x1f';
        memcpy(p, digits, digit_count);
        p += digit_count;
    }
    *p = '\0';
    return need;
}

/* build_text's text, new (free it); NULL when out of memory. */
static char *new_text(const char *key, const char *id, long figure)
{
    char *text = malloc(build_text(NULL, key, id, figure));
    if (text != NULL)
        build_text(text, key, id, figure);
    return text;
}

static int grow(void **array, size_t *capacity, size_t count, size_t size, struct err *err)
{
    if (count < *capacity)
        return 0;
    size_t bigger = *capacity == 0 ? 16 : *capacity * 2;
    void *grown = realloc(*array, bigger * size);
    if (grown == NULL)
        return err_nomem(err);
    *array = grown;
    *capacity = bigger;
    return 0;
}

/* A list of texts without repeats (the map remembers what is in). */
struct text_set {
    char **items;
    size_t count, capacity;
    struct name_map seen;
};

static int set_add(struct text_set *set, const char *text, struct err *err)
{
    if (map_get(&set->seen, text) >= 0)
        return 0;
    char *copy = strdup(text);
    if (copy == NULL ||
        grow((void **)&set->items, &set->capacity, set->count, sizeof *set->items, err) != 0) {
        free(copy);
        return err_nomem(err);
    }
    set->items[set->count] = copy;
    if (map_put(&set->seen, strdup(text), (long)set->count, err) != 0) {
        free(copy);
        return -1;
    }
    set->count++;
    return 0;
}

static void set_free(struct text_set *set)
{
    for (size_t i = 0; i < set->count; i++)
        free(set->items[i]);
    free(set->items);
    map_free(&set->seen);
    memset(set, 0, sizeof *set);
}

/* Hands the items over (the caller frees them and the array). */
static char **set_release(struct text_set *set, size_t *count)
{
    char **items = set->items;
    *count = set->count;
    set->items = NULL;
    set->count = set->capacity = 0;
    map_free(&set->seen);
    return items;
}

/* ---- compile state --------------------------------------------------- */

/* Lists of rig nodes (or modifiers) per (file key, id): several figures of
 * one rig can hold a copy of the same definition. */
struct link {
    long index;
    long next;
    long last; /* at a list's head: its last link, so that appending is not a walk */
};

/* Loops that do little per step read the clock every this many steps. */
#define DEADLINE_STRIDE 256u

struct compile {
    struct cache *cache;
    const struct limits *limits;
    const struct deadline *deadline; /* may be NULL */
    struct hierarchy h;
    struct name_map shared; /* text → index into rig->file_texts */
    char *scratch;          /* build_heads' escaping space */
    size_t scratch_size;
    const char *last_shared_from, *last_shared; /* the last shared_text, again */
    struct rig *rig;
    long *position;                 /* hierarchy index → rig index */
    struct name_map node_heads;     /* (key, id) → index into node_lists */
    struct name_map node_by_figure; /* (key, id, figure) → the first such node of that list */
    struct link *node_links;
    size_t node_link_count, node_link_capacity;
    struct name_map modifier_copies;     /* (key, id, figure) → modifier index */
    struct name_map modifier_heads;      /* (key, id) → first modifier of that definition */
    struct cache_modifier **definitions; /* per modifier copy, borrowed from `batches` */
    struct cache_modifier **batches;
    size_t *batch_counts;
    size_t batch_count, batch_capacity;
    size_t modifier_capacity, definition_capacity;
    struct text_set file_keys; /* in the order first needed */
    struct text_set depends;
    struct text_set unresolved;
    struct text_set asked;      /* files asked for on demand */
    struct text_set asset_keys; /* files the rig's nodes are defined in or derived from */
    long *figures;              /* distinct figure nodes */
    size_t figure_count;
    bool *figure_listed;  /* per rig node: in `figures` */
    bool node_pairs_made; /* node_heads and node_by_figure filled (make_node_pairs) */
    size_t formula_capacity, op_capacity, input_capacity, knot_capacity;
    /* A lookup could not make its (key, id) text: the compile fails at its
     * end rather than take the lookup for "not found" and answer wrongly. */
    bool out_of_memory;
    bool holds; /* some slot is clamped, bool or int (base_arrays) */
};

/* ---- nodes: (key, id) lists ------------------------------------------ */

static int node_pair_add(struct compile *c, const char *key, const char *id, long index,
                         struct err *err)
{
    char *text = new_text(key, id, -1);
    if (text == NULL)
        return err_nomem(err);
    if (grow((void **)&c->node_links, &c->node_link_capacity, c->node_link_count,
             sizeof *c->node_links, err) != 0) {
        free(text);
        return -1;
    }
    long link = (long)c->node_link_count++;
    c->node_links[link] = (struct link){index, -1, link};
    long head = map_get(&c->node_heads, text);
    if (head < 0)
        return map_put(&c->node_heads, text, link, err);
    free(text);
    /* A list of one answers every figure with its node; from the second
     * on, lookups by figure need the map (the first of each figure). */
    if (head == c->node_links[head].last &&
        map_put(&c->node_by_figure,
                new_text(key, id, c->rig->nodes[c->node_links[head].index].figure),
                c->node_links[head].index, err) != 0)
        return -1;
    if (map_put(&c->node_by_figure, new_text(key, id, c->rig->nodes[index].figure), index, err) !=
        0)
        return -1;
    c->node_links[c->node_links[head].last].next = link;
    c->node_links[head].last = link;
    return 0;
}

static bool same_pair(const char *key, const char *id, const char *other_key, const char *other_id)
{
    return key != NULL && other_key != NULL && strcmp(key, other_key) == 0 &&
           strcmp(id, other_id) == 0;
}

/* "key\x1fid[\x1ffigure]" in `buffer` when it fits, else in a new string
 * (*spill, freed by the caller); NULL when out of memory. Lookups run for
 * every formula input, so they do not allocate. */
static const char *lookup_text(char *buffer, size_t size, char **spill, const char *key,
                               const char *id, long figure)
{
    *spill = NULL;
    if (build_text(NULL, key, id, figure) > size) {
        *spill = new_text(key, id, figure);
        return *spill;
    }
    build_text(buffer, key, id, figure);
    return buffer;
}

static int make_node_pairs(struct compile *c, struct err *err);

/* The rig node for (key, id): the one of figure `figure` when there is
 * one, else the first; -1 when none. Two lookups, not a walk of the list:
 * a scene of a thousand copies of one figure has lists that long. */
static long find_node(struct compile *c, const char *key, const char *id, long figure)
{
    char buffer[512], *spill;
    struct err made;
    err_init(&made);
    if (make_node_pairs(c, &made) != 0) {
        err_free(&made);
        c->out_of_memory = true;
        return -1;
    }
    const char *text = lookup_text(buffer, sizeof buffer, &spill, key, id, -1);
    if (text == NULL) {
        c->out_of_memory = true;
        return -1;
    }
    long head = map_get(&c->node_heads, text);
    free(spill);
    if (head < 0)
        return -1;
    if (figure >= 0 && c->node_links[head].last != head) {
        text = lookup_text(buffer, sizeof buffer, &spill, key, id, figure);
        long found = text != NULL ? map_get(&c->node_by_figure, text) : -1;
        c->out_of_memory |= text == NULL;
        free(spill);
        if (found >= 0)
            return found;
    }
    return c->node_links[head].index;
}

/* ---- step 1: nodes, parent-first ------------------------------------- */

/* The nodes' texts (ids, names, URIs, heads...) live in rig->texts
 * (blocks.h): a chain of 100,000 bones was half a million allocations of a
 * few bytes, each with its own header, freed one by one again. */

/* Pre-order numbers and depths of the rig's trees, by one iterative walk
 * (a chain is as deep as it is long): the key searches below a node ask
 * "is it under, and how far down" in O(1) with them (see keys.c). */
static void number_nodes(struct rig *rig)
{
    long counter = 0;
    for (size_t r = 0; r < rig->node_count; r++) {
        if (rig->nodes[r].parent >= 0)
            continue;
        long at = (long)r;
        rig->nodes[at].depth = 0;
        for (;;) {
            rig->nodes[at].pre = counter++;
            long child = rig->nodes[at].first_child;
            if (child >= 0) {
                rig->nodes[child].depth = rig->nodes[at].depth + 1;
                at = child;
                continue;
            }
            /* A leaf: close it and each ancestor it is the last of. */
            while (at != (long)r && rig->nodes[at].next_sibling < 0) {
                rig->nodes[at].last = counter - 1;
                at = rig->nodes[at].parent;
            }
            rig->nodes[at].last = counter - 1;
            if (at == (long)r)
                break;
            long sibling = rig->nodes[at].next_sibling;
            rig->nodes[sibling].depth = rig->nodes[at].depth;
            at = sibling;
        }
    }
}

/* The rig's own copy of a path or key that nodes share (one per file
 * rather than one per node: a 100,000-node file is one path, not 100,000).
 * NULL when out of memory. */
static const char *shared_text(struct compile *c, const char *text)
{
    if (text == c->last_shared_from)
        return c->last_shared;
    struct rig *rig = c->rig;
    long found = map_get(&c->shared, text);
    if (found < 0) {
        char *copy = strdup(text);
        char **bigger = realloc(rig->file_texts, (rig->file_text_count + 1) * sizeof *bigger);
        if (copy == NULL || bigger == NULL) {
            free(copy);
            if (bigger != NULL)
                rig->file_texts = bigger;
            return NULL;
        }
        rig->file_texts = bigger;
        found = (long)rig->file_text_count;
        rig->file_texts[rig->file_text_count++] = copy;
        if (map_put(&c->shared, strdup(text), found, NULL) != 0)
            return NULL;
    }
    c->last_shared_from = text;
    c->last_shared = rig->file_texts[found];
    return c->last_shared;
}

static int freeze_nodes(struct compile *c, struct err *err)
{
    struct hierarchy *h = &c->h;
    struct rig *rig = c->rig;
    size_t n = h->count;
    long *order = malloc((n + 1) * sizeof *order);
    long *stack = malloc((n + 1) * sizeof *stack);
    c->position = malloc((n + 1) * sizeof *c->position);
    rig->nodes = calloc(n + 1, sizeof *rig->nodes);
    const char *encoded_for = NULL; /* the path encoded_path is of */
    char *encoded_path = NULL;
    size_t encoded_len = 0;
    int rc = -1;
    if (order == NULL || stack == NULL || c->position == NULL || rig->nodes == NULL) {
        err_nomem(err);
        goto out;
    }
    for (size_t i = 0; i < n; i++)
        c->position[i] = -1;
    /* Parents first, and the bones followers follow before the followers:
     * place each node's unplaced ancestors, topmost first, with conform
     * targets placed before anything else. Linear: a node is placed once,
     * and each climb stops at the first ancestor already placed. */
    size_t placed = 0;
    for (int round = 0; round < 2; round++) {
        for (size_t i = 0; i < n; i++) {
            long start = round == 0 ? h->nodes[i].follow : (long)i;
            if (start < 0)
                continue;
            size_t depth = 0;
            for (long at = start; at >= 0 && c->position[at] < 0; at = h->nodes[at].parent)
                stack[depth++] = at;
            while (depth > 0) {
                long at = stack[--depth];
                c->position[at] = (long)placed;
                order[placed++] = at;
            }
        }
    }
    rig->node_count = n;
    bool failed = false;
    char *previous_type = NULL; /* the type of the node before, as copied */
    for (size_t p = 0; p < n; p++) {
        if (p % DEADLINE_STRIDE == 0 && deadline_check(c->deadline, err) != 0)
            goto out;
        struct hierarchy_node *from = &h->nodes[order[p]];
        struct rig_node *to = &rig->nodes[p];
        to->path = shared_text(c, from->path);
        to->key = shared_text(c, from->key);
        failed = failed || to->path == NULL || to->key == NULL;
        to->id = blocks_text(&rig->texts, from->node.id, &failed);
        to->name = blocks_text_shared(&rig->texts, from->node.name, to->id, &failed);
        to->type = blocks_text_shared(&rig->texts, from->node.type, previous_type, &failed);
        previous_type = to->type;
        /* The file's part of the URI is one text for all its nodes:
         * encoded once a file rather than once a node. */
        if (from->path != encoded_for) {
            free(encoded_path);
            encoded_path = uri_encode(from->path);
            encoded_for = from->path;
            encoded_len = encoded_path != NULL ? strlen(encoded_path) : 0;
        }
        char *encoded_id = from->node.id != NULL ? uri_encode(from->node.id) : NULL;
        size_t id_len = encoded_id != NULL ? strlen(encoded_id) : 0;
        to->uri = encoded_path != NULL && (encoded_id != NULL || from->node.id == NULL)
                      ? blocks_alloc(&rig->texts,
                                     encoded_len + (encoded_id != NULL ? id_len + 1 : 0) + 1, true)
                      : NULL;
        if (to->uri != NULL) {
            memcpy(to->uri, encoded_path, encoded_len + 1);
            if (encoded_id != NULL) {
                to->uri[encoded_len] = '#';
                memcpy(to->uri + encoded_len + 1, encoded_id, id_len + 1);
            }
        }
        free(encoded_id);
        failed = failed || to->uri == NULL;
        to->parent = from->parent >= 0 ? c->position[from->parent] : -1;
        assert(to->parent < (long)p); /* pre-order: a parent is copied before its children */
        to->follow = from->follow >= 0 ? c->position[from->follow] : -1;
        to->first_child = to->next_sibling = -1;
        to->in_place = from->in_place && from->parent >= 0;
        to->output = from->output;
        to->is_instance = from->is_instance;
        to->stand_in = from->stand_in;
        to->order = from->node.order;
        if (from->node.inherits_scale >= 0)
            to->inherits_scale = from->node.inherits_scale != 0;
        else if (from->parent >= 0)
            to->inherits_scale =
                dson_default_inherits_scale(from->node.type, h->nodes[from->parent].node.type) != 0;
        else
            to->inherits_scale = true;
        to->definition_uri = blocks_text(&rig->texts, from->definition_uri, &failed);
        to->definition_key = blocks_text(&rig->texts, from->definition_key, &failed);
        to->definition_id = blocks_text(&rig->texts, from->definition_id, &failed);
        const struct dson_ref *source = &from->node.source_ref;
        if (source->key != NULL && !source->by_name) {
            to->source_key = blocks_text(&rig->texts, source->key, &failed);
            to->source_id = blocks_text(&rig->texts, source->id, &failed);
        }
        bool figure_typed = to->type != NULL && strcmp(to->type, "figure") == 0;
        to->figure = figure_typed || to->parent < 0 ? (long)p : rig->nodes[to->parent].figure;
        rig->any_in_place = rig->any_in_place || to->in_place;
    }
    if (failed) {
        err_nomem(err);
        goto out;
    }
    /* Children in the hierarchy's order: breadth-first key searches rely on it. */
    for (size_t i = 0; i < n; i++) {
        long last = -1;
        for (long child = h->nodes[i].first_child; child >= 0;
             child = h->nodes[child].next_sibling) {
            long to = c->position[child];
            if (rig->nodes[to].parent != c->position[i])
                continue;
            if (last < 0)
                rig->nodes[c->position[i]].first_child = to;
            else
                rig->nodes[last].next_sibling = to;
            last = to;
        }
    }
    number_nodes(rig);
    rig->roots = malloc((h->root_count + 1) * sizeof *rig->roots);
    if (rig->roots == NULL) {
        err_nomem(err);
        goto out;
    }
    for (size_t r = 0; r < h->root_count; r++)
        rig->roots[r] = c->position[h->roots[r]];
    rig->root_count = h->root_count;
    rig->context_path = rig->root_count > 0 ? rig->nodes[rig->roots[0]].path : NULL;
    rc = 0;
out:
    free(order);
    free(stack);
    free(encoded_path);
    return rc;
}

/* The length of the UTF-8 sequence at `p` when it is one jansson takes
 * (no overlong forms, surrogates or code points past U+10FFFF), else 0. */
static size_t utf8_length(const unsigned char *p)
{
    unsigned char c = p[0];
    size_t n;
    unsigned long code;
    if (c < 0x80)
        return 1;
    if (c >= 0xC2 && c <= 0xDF) {
        n = 2;
        code = c & 0x1F;
    } else if (c >= 0xE0 && c <= 0xEF) {
        n = 3;
        code = c & 0x0F;
    } else if (c >= 0xF0 && c <= 0xF4) {
        n = 4;
        code = c & 0x07;
    } else {
        return 0;
    }
    for (size_t i = 1; i < n; i++) {
        if ((p[i] & 0xC0) != 0x80)
            return 0;
        code = (code << 6) | (p[i] & 0x3F);
    }
    if ((n == 3 && code < 0x800) || (n == 4 && code < 0x10000) || code > 0x10FFFF ||
        (code >= 0xD800 && code <= 0xDFFF))
        return 0;
    return n;
}

/*
 * `text` as a JSON string appended at out[*used] (out has room for
 * 6 * strlen + 2 more bytes), escaped exactly as json_dumps writes it
 * (\" \\ \b \f \n \r \t, other controls \u00XX in capitals, the rest
 * as is), or "null" for NULL. False when the text is not UTF-8, which
 * jansson would refuse. By hand: json_string and json_dumps per text were
 * a tenth of a compile.
 */
static bool put_json_text(char *out, size_t *used, const char *text)
{
    static const char hex[] = "0123456789ABCDEF";
    char *at = out + *used;
    if (text == NULL) {
        memcpy(at, "null", 4);
        *used += 4;
        return true;
    }
    *at++ = '"';
    for (const unsigned char *p = (const unsigned char *)text; *p != '\0';) {
        size_t n = utf8_length(p);
        if (n == 0)
            return false;
        unsigned char c = *p;
        if (n > 1) {
            memcpy(at, p, n);
            at += n;
            p += n;
            continue;
        }
        p++;
        const char *named = c == '"'    ? "\\\""
                            : c == '\\' ? "\\\\"
                            : c == '\b' ? "\\b"
                            : c == '\f' ? "\\f"
                            : c == '\n' ? "\\n"
                            : c == '\r' ? "\\r"
                            : c == '\t' ? "\\t"
                                        : NULL;
        if (named != NULL) {
            *at++ = named[0];
            *at++ = named[1];
        } else if (c < 0x20) {
            memcpy(at, "\\u00", 4);
            at[4] = hex[c >> 4];
            at[5] = hex[c & 15];
            at += 6;
        } else {
            *at++ = (char)c;
        }
    }
    *at++ = '"';
    *used = (size_t)(at - out);
    return true;
}

static int build_heads(struct compile *c, struct err *err)
{
    struct rig *rig = c->rig;
    for (size_t i = 0; i < rig->node_count; i++) {
        struct rig_node *n = &rig->nodes[i];
        if (i % DEADLINE_STRIDE == 0 && deadline_check(c->deadline, err) != 0)
            return -1;
        /* Only answered nodes are written: a leaf's ancestors need none. */
        if (!n->output)
            continue;
        static const char *const names[5] = {
            "\"uri\":", ",\"id\":", ",\"name\":", ",\"type\":", ",\"parent\":"};
        const char *parts[5] = {n->uri, n->id, n->name, n->type,
                                n->parent >= 0 ? rig->nodes[n->parent].uri : NULL};
        size_t size = 64;
        for (int k = 0; k < 5; k++)
            size += (parts[k] != NULL ? strlen(parts[k]) * 6 : 4) + 2;
        /* Escaped into scratch space, kept at its own size: the worst case
         * is six times the text. */
        if (size > c->scratch_size) {
            char *bigger = realloc(c->scratch, size);
            if (bigger == NULL)
                continue; /* no head: the answer escapes for itself */
            c->scratch = bigger;
            c->scratch_size = size;
        }
        size_t used = 0;
        bool escaped = true;
        for (int k = 0; k < 5 && escaped; k++) {
            size_t name_len = strlen(names[k]);
            memcpy(c->scratch + used, names[k], name_len);
            used += name_len;
            escaped = put_json_text(c->scratch, &used, parts[k]);
        }
        n->head = escaped ? blocks_alloc(&rig->texts, used + 1, true) : NULL;
        if (n->head != NULL) {
            memcpy(n->head, c->scratch, used);
            n->head[used] = '\0';
            n->head_len = used;
        }
    }
    return 0; /* a missing head only costs the answer its own escaping */
}

/* The nodes an answer needs: answered nodes, their ancestors, the bones
 * followers follow and theirs. */
static int mark_evaluated(struct rig *rig, struct err *err)
{
    long *work = malloc((rig->node_count + 1) * sizeof *work);
    size_t depth = 0;
    if (work == NULL)
        return err_nomem(err);
    for (size_t i = 0; i < rig->node_count; i++)
        if (rig->nodes[i].output && !rig->nodes[i].evaluated) {
            rig->nodes[i].evaluated = true;
            work[depth++] = (long)i;
        }
    while (depth > 0) {
        long at = work[--depth];
        long next[2] = {rig->nodes[at].parent, rig->nodes[at].follow};
        for (int k = 0; k < 2; k++)
            if (next[k] >= 0 && !rig->nodes[next[k]].evaluated) {
                rig->nodes[next[k]].evaluated = true;
                work[depth++] = next[k];
            }
    }
    free(work);
    rig->evaluated = malloc((rig->node_count + 1) * sizeof *rig->evaluated);
    if (rig->evaluated == NULL)
        return err_nomem(err);
    for (size_t i = 0; i < rig->node_count; i++)
        if (rig->nodes[i].evaluated)
            rig->evaluated[rig->evaluated_count++] = (long)i;
    return 0;
}

/* ---- step 2: files and what a write would change ---------------------- */

static int note_file(struct compile *c, const char *key, struct err *err)
{
    return set_add(&c->file_keys, key, err) != 0 || set_add(&c->depends, key, err) != 0 ? -1 : 0;
}

static int note_nodes_files(struct compile *c, struct err *err)
{
    for (size_t i = 0; i < c->h.count; i++) {
        const struct hierarchy_node *n = &c->h.nodes[i];
        if (note_file(c, n->key, err) != 0)
            return -1;
        if (n->definition_key == NULL)
            continue;
        if (n->stand_in) {
            /* The definition is missing: its arrival changes the answer. */
            if (set_add(&c->depends, n->definition_key, err) != 0 ||
                (n->definition_uri != NULL && set_add(&c->unresolved, n->definition_uri, err) != 0))
                return -1;
        } else if (note_file(c, n->definition_key, err) != 0) {
            return -1;
        }
    }
    return 0;
}

/* ---- step 3: modifiers ----------------------------------------------- */

static int add_figure(struct compile *c, long figure, struct err *err)
{
    if (c->figure_listed[figure])
        return 0;
    long *bigger = realloc(c->figures, (c->figure_count + 1) * sizeof *bigger);
    if (bigger == NULL)
        return err_nomem(err);
    c->figures = bigger;
    c->figures[c->figure_count++] = figure;
    c->figure_listed[figure] = true;
    return 0;
}

/* The figures of the rig, each listed once (in `figures`). */
static int list_figures(struct compile *c, struct err *err)
{
    struct rig *rig = c->rig;
    c->figure_listed = calloc(rig->node_count + 1, sizeof *c->figure_listed);
    if (c->figure_listed == NULL)
        return err_nomem(err);
    for (size_t i = 0; i < rig->node_count; i++) {
        if (i % DEADLINE_STRIDE == 0 && deadline_check(c->deadline, err) != 0)
            return -1;
        if (add_figure(c, rig->nodes[i].figure, err) != 0)
            return -1;
    }
    return 0;
}

/* The (key, id) lists find_node reads, made at its first lookup: only
 * modifiers and formulas look nodes up, and a rig of plain bones (a chain
 * of 100,000) then hashes none of its keys. Derived-from pairs come first
 * (a morph written for Genesis 9 acts on a character derived from it),
 * then definitions. A node is in a list once: only its own pairs can
 * repeat it, so they are compared with each other rather than the list
 * searched. Made once: after a failure (out of memory) the compile fails
 * through c->out_of_memory. Returns 0, or -1 with `err` set. */
static int make_node_pairs(struct compile *c, struct err *err)
{
    if (c->node_pairs_made)
        return 0;
    c->node_pairs_made = true;
    struct rig *rig = c->rig;
    for (size_t i = 0; i < rig->node_count; i++) {
        const struct rig_node *n = &rig->nodes[i];
        if (n->source_key != NULL && node_pair_add(c, n->source_key, n->source_id, (long)i, err))
            return -1;
    }
    for (size_t i = 0; i < rig->node_count; i++) {
        const struct rig_node *n = &rig->nodes[i];
        bool definition = n->definition_key != NULL && !n->stand_in;
        if (definition &&
            !same_pair(n->definition_key, n->definition_id, n->source_key, n->source_id) &&
            node_pair_add(c, n->definition_key, n->definition_id, (long)i, err) != 0)
            return -1;
        if (!n->is_instance && !same_pair(n->key, n->id, n->source_key, n->source_id) &&
            !(definition && same_pair(n->key, n->id, n->definition_key, n->definition_id)) &&
            node_pair_add(c, n->key, n->id, (long)i, err) != 0)
            return -1;
    }
    return 0;
}

/* The nodes a modifier whose parent is not a node of file `key` acts on:
 * that file's root figures (its top nodes in the rig, figures first). */
static size_t file_roots(const struct compile *c, const char *key, long *out, size_t capacity)
{
    const struct rig *rig = c->rig;
    size_t count = 0;
    for (int want_figure = 1; want_figure >= 0 && count == 0; want_figure--) {
        for (size_t i = 0; i < rig->node_count && count < capacity; i++) {
            const struct rig_node *n = &rig->nodes[i];
            const char *node_key = n->definition_key != NULL ? n->definition_key : n->key;
            if (n->stand_in || strcmp(node_key, key) != 0)
                continue;
            if (n->parent >= 0) {
                const struct rig_node *p = &rig->nodes[n->parent];
                const char *parent_key = p->definition_key != NULL ? p->definition_key : p->key;
                if (strcmp(parent_key, key) == 0)
                    continue;
            }
            if (want_figure && (n->type == NULL || strcmp(n->type, "figure") != 0))
                continue;
            out[count++] = (long)i;
        }
    }
    return count;
}

static int add_modifier_copy(struct compile *c, struct cache_modifier *definition, long figure,
                             struct err *err)
{
    struct rig *rig = c->rig;
    char *key = uri_path_key(definition->path);
    if (key == NULL)
        return err_nomem(err);
    char *copy = new_text(key, definition->id, figure);
    if (copy == NULL || map_get(&c->modifier_copies, copy) >= 0) {
        free(copy);
        free(key);
        return copy == NULL ? err_nomem(err) : 0;
    }
    if (grow((void **)&rig->modifiers, &c->modifier_capacity, rig->modifier_count,
             sizeof *rig->modifiers, err) != 0 ||
        grow((void **)&c->definitions, &c->definition_capacity, rig->modifier_count,
             sizeof *c->definitions, err) != 0) {
        free(copy);
        free(key);
        return -1;
    }
    long index = (long)rig->modifier_count;
    struct rig_modifier *m = &rig->modifiers[index];
    memset(m, 0, sizeof *m);
    m->key = key;
    m->uri = uri_for_node(definition->path, definition->id);
    m->id = strdup(definition->id);
    m->name = strdup(definition->name != NULL ? definition->name : definition->id);
    m->figure = figure;
    c->definitions[index] = definition;
    rig->modifier_count++;
    if (m->uri == NULL || m->id == NULL || m->name == NULL) {
        free(copy);
        return err_nomem(err);
    }
    if (map_put(&c->modifier_copies, copy, index, err) != 0 ||
        map_put(&c->modifier_heads, new_text(key, definition->id, -1), index, err) != 0)
        return -1;
    return note_file(c, key, err);
}

static int attach_modifiers(struct compile *c, struct err *err)
{
    struct rig *rig = c->rig;
    /* Every file a node of the rig is defined in (or derived from): what
     * names one of them (a morph's parent, a formula's output) belongs to
     * the rig, so a write that names one of them makes the rig stale. */
    struct text_set *keys = &c->asset_keys;
    long *targets = malloc((rig->node_count + 1) * sizeof *targets);
    long *roots = malloc((rig->node_count + 1) * sizeof *roots);
    int rc = -1;
    if (targets == NULL || roots == NULL) {
        err_nomem(err);
        goto out;
    }
    for (size_t i = 0; i < rig->node_count; i++) {
        const struct rig_node *n = &rig->nodes[i];
        if ((!n->is_instance && set_add(keys, n->key, err) != 0) ||
            (n->definition_key != NULL && !n->stand_in &&
             set_add(keys, n->definition_key, err) != 0) ||
            (n->source_key != NULL && set_add(keys, n->source_key, err) != 0))
            goto out;
    }
    for (size_t k = 0; k < keys->count; k++)
        if (set_add(&c->depends, keys->items[k], err) != 0)
            goto out;
    for (size_t k = 0; k < keys->count; k++) {
        struct cache_modifier *found = NULL;
        size_t found_count = 0;
        /* The file's roots are the same for each of its modifiers: found
         * once, when the first needs them (it is a pass over the nodes). */
        size_t root_count = (size_t)-1;
        if (deadline_check(c->deadline, err) != 0 ||
            cache_modifiers_by_parent_key(c->cache, keys->items[k], &found, &found_count, err) != 0)
            goto out;
        if (found_count == 0)
            continue;
        if (grow((void **)&c->batches, &c->batch_capacity, c->batch_count, sizeof *c->batches,
                 err) != 0 ||
            (c->batch_counts =
                 realloc(c->batch_counts, c->batch_capacity * sizeof *c->batch_counts)) == NULL) {
            cache_modifier_array_free(found, found_count);
            if (c->batch_counts == NULL)
                err_nomem(err);
            goto out;
        }
        c->batches[c->batch_count] = found;
        c->batch_counts[c->batch_count++] = found_count;
        for (size_t m = 0; m < found_count; m++) {
            struct cache_modifier *definition = &found[m];
            size_t target_count = 0;
            long node = definition->parent_id != NULL
                            ? find_node(c, keys->items[k], definition->parent_id, -1)
                            : -1;
            if (node >= 0) {
                /* Every figure holding a copy of that node gets a copy. */
                char *text = new_text(keys->items[k], definition->parent_id, -1);
                if (text == NULL) {
                    err_nomem(err);
                    goto out;
                }
                long head = map_get(&c->node_heads, text);
                free(text);
                for (long at = head; at >= 0 && target_count < rig->node_count;
                     at = c->node_links[at].next)
                    targets[target_count++] = c->node_links[at].index;
            } else {
                if (root_count == (size_t)-1)
                    root_count = file_roots(c, keys->items[k], roots, rig->node_count);
                memcpy(targets, roots, root_count * sizeof *targets);
                target_count = root_count;
            }
            for (size_t t = 0; t < target_count; t++)
                if (add_modifier_copy(c, definition, rig->nodes[targets[t]].figure, err) != 0)
                    goto out;
        }
    }
    rc = 0;
out:
    free(targets);
    free(roots);
    return rc;
}

/* The modifier copy for (key, id) in `figure`, else any copy; -1 when none. */
static long find_modifier(struct compile *c, const char *key, const char *id, long figure)
{
    char buffer[512], *spill;
    const char *text = lookup_text(buffer, sizeof buffer, &spill, key, id, figure);
    long found = text != NULL ? map_get(&c->modifier_copies, text) : -1;
    c->out_of_memory |= text == NULL;
    free(spill);
    if (found >= 0)
        return found;
    text = lookup_text(buffer, sizeof buffer, &spill, key, id, -1);
    found = text != NULL ? map_get(&c->modifier_heads, text) : -1;
    c->out_of_memory |= text == NULL;
    free(spill);
    return found;
}

/* ---- step 4: slots --------------------------------------------------- */

static void modifier_slot(const struct cache_modifier *d, struct rig_slot *slot, double *base)
{
    memset(slot, 0, sizeof *slot);
    *base = d->has_current_value ? d->current_value : d->has_value ? d->value : 0.0;
    slot->clamped = d->clamped;
    /* The spec's defaults for a float channel's limits. */
    slot->has_min = slot->has_max = true;
    slot->min = d->has_min ? d->min : 0.0;
    slot->max = d->has_max ? d->max : 1.0;
    slot->boolean = d->type != NULL && strcmp(d->type, "bool") == 0;
    slot->integer = d->type != NULL && strcmp(d->type, "int") == 0;
}

static int build_slots(struct compile *c, struct err *err)
{
    struct rig *rig = c->rig;
    rig->slot_count = rig->node_count * DSON_SLOT_COUNT + rig->modifier_count;
    rig->slots = calloc(rig->slot_count + 1, sizeof *rig->slots);
    rig->base_values = malloc((rig->slot_count + 1) * sizeof *rig->base_values);
    if (rig->slots == NULL || rig->base_values == NULL)
        return err_nomem(err);
    rig->bytes += (rig->slot_count + 1) * sizeof(double);
    /* The hierarchy keeps only the channels that are not all defaults, and
     * a slot is written only when it has limits (see struct rig_slot). */
    double defaults[DSON_SLOT_COUNT];
    const struct dson_channel none = {0};
    for (int s = 0; s < DSON_SLOT_COUNT; s++)
        defaults[s] = dson_channel_base(&none, dson_slot_property(s));
    for (size_t h = 0; h < c->h.count; h++) {
        const struct hierarchy_def *node = &c->h.nodes[h].node;
        long at = c->position[h];
        memcpy(&rig->base_values[rig_node_slot(at, 0)], defaults, sizeof defaults);
        for (size_t k = 0; k < node->channel_count; k++) {
            int s = node->channels[k].slot;
            const struct dson_channel *channel = &node->channels[k].channel;
            rig->base_values[rig_node_slot(at, s)] =
                dson_channel_base(channel, dson_slot_property(s));
            if (!channel->clamped && !channel->has_min && !channel->has_max && channel->min == 0 &&
                channel->max == 0)
                continue;
            struct rig_slot *slot = &rig->slots[rig_node_slot(at, s)];
            slot->clamped = channel->clamped;
            slot->has_min = channel->has_min;
            slot->has_max = channel->has_max;
            slot->min = channel->min;
            slot->max = channel->max;
            c->holds = c->holds || slot->clamped;
        }
    }
    for (size_t m = 0; m < rig->modifier_count; m++) {
        rig->modifiers[m].slot = rig->node_count * DSON_SLOT_COUNT + m;
        struct rig_slot *slot = &rig->slots[rig->modifiers[m].slot];
        modifier_slot(c->definitions[m], slot, &rig->base_values[rig->modifiers[m].slot]);
        c->holds = c->holds || slot->clamped || slot->boolean || slot->integer;
    }
    return 0;
}

/* The slots' values before any request held to their limits, as arrays a
 * query copies whole (after the scene's dials and the aliases are in). */
static int base_arrays(const struct compile *c, struct rig *rig, struct err *err)
{
    size_t n = rig->slot_count + 1;
    /* Held values that are the base values (nothing clamped past its
     * limits, no bool or int dial off its grid: the usual case) are the
     * same array rather than two more copies to allocate and fault in; a
     * rig with no slot that holds anything is not even looked through. */
    for (int clamp = 0; clamp < 2; clamp++) {
        if (!c->holds) {
            rig->held_values[clamp] = rig->base_values;
            continue;
        }
        size_t s = 0;
        while (s < rig->slot_count && rig_slot_hold(&rig->slots[s], rig->base_values[s],
                                                    clamp != 0) == rig->base_values[s])
            s++;
        if (s == rig->slot_count) {
            rig->held_values[clamp] = rig->base_values;
            continue;
        }
        rig->held_values[clamp] = malloc(n * sizeof *rig->held_values[clamp]);
        if (rig->held_values[clamp] == NULL)
            return err_nomem(err);
        for (s = 0; s < rig->slot_count; s++)
            rig->held_values[clamp][s] =
                rig_slot_hold(&rig->slots[s], rig->base_values[s], clamp != 0);
        rig->bytes += n * sizeof(double);
    }
    return 0;
}

/* Node `node`'s orientation angles in `values` into `degrees`; whether
 * any is not 0. */
static bool node_orientation(const double *values, long node, double degrees[3])
{
    const double *v = &values[rig_node_slot(node, 0)];
    for (int axis = 0; axis < 3; axis++)
        degrees[axis] = v[dson_slot(DSON_ORIENTATION, axis)];
    return degrees[0] != 0.0 || degrees[1] != 0.0 || degrees[2] != 0.0;
}

/* The orientation matrices of the evaluated nodes that have one, at the
 * angles the clamped base values hold (a query's default); a query whose
 * angles differ computes its own. */
static int orient_nodes(struct rig *rig, struct err *err)
{
    const double *values = rig->held_values[1];
    double degrees[3];
    size_t count = 0;
    for (size_t k = 0; k < rig->evaluated_count; k++)
        count += node_orientation(values, rig->evaluated[k], degrees);
    if (count == 0 || count >= INT32_MAX)
        return 0;
    rig->orientations = malloc(count * sizeof *rig->orientations);
    if (rig->orientations == NULL)
        return err_nomem(err);
    for (size_t k = 0; k < rig->evaluated_count; k++) {
        long node = rig->evaluated[k];
        if (!node_orientation(values, node, degrees))
            continue;
        struct rig_orientation *o = &rig->orientations[rig->orientation_count++];
        memcpy(o->degrees, degrees, sizeof degrees);
        xform_euler(XFORM_XYZ, degrees, o->matrix);
        rig->nodes[node].orientation = (int32_t)rig->orientation_count;
    }
    rig->bytes += count * sizeof *rig->orientations;
    return 0;
}

double rig_slot_hold(const struct rig_slot *slot, double v, bool clamp)
{
    if (clamp && slot->clamped) {
        if (slot->has_min && v < slot->min)
            v = slot->min;
        if (slot->has_max && v > slot->max)
            v = slot->max;
    }
    if (slot->boolean)
        v = v != 0.0 ? 1.0 : 0.0;
    else if (slot->integer)
        v = round(v);
    return v;
}

/* When the file at `path` is not in the cache, asks for it on demand once
 * (the compile then starts again); records the key as a dependency. */
static int want_file(struct compile *c, const char *path, const char *key, struct err *err)
{
    if (set_add(&c->depends, key, err) != 0)
        return -1;
    if (map_get(&c->asked.seen, key) >= 0)
        return 0;
    if (set_add(&c->asked, key, err) != 0)
        return -1;
    struct cache_file present = {0};
    if (cache_get_file(c->cache, key, &present, NULL) == 0) {
        cache_file_free(&present);
        return 0;
    }
    struct err ingest_err;
    err_init(&ingest_err);
    /* An ingest that fails leaves the input unresolved, as a missing file does. */
    (void)cache_ingest_missing(c->cache, path, &ingest_err);
    err_free(&ingest_err);
    return 0;
}

/* The slot a formula URL names within `figure` (any figure when none
 * there), following aliases; -1 when it names nothing of the rig. */
static long resolve_url(struct compile *c, const struct formula_url *url, long figure)
{
    const struct rig *rig = c->rig;
    long slot = -1;
    if (url->slot == FORMULA_PROPERTY_VALUE) {
        long m = find_modifier(c, url->key, url->asset, figure);
        if (m >= 0)
            slot = (long)rig->modifiers[m].slot;
    } else if (url->slot >= 0) {
        long node = find_node(c, url->key, url->asset, figure);
        if (node >= 0)
            slot = (long)rig_node_slot(node, url->slot);
    }
    for (int hops = 0; slot >= 0 && rig_slot_alias(&rig->slots[slot]) >= 0 && hops < 64; hops++)
        slot = rig_slot_alias(&rig->slots[slot]);
    return slot;
}

static int resolve_aliases(struct compile *c, struct err *err)
{
    struct rig *rig = c->rig;
    for (size_t m = 0; m < rig->modifier_count; m++) {
        const struct cache_modifier *d = c->definitions[m];
        if (d->type == NULL || strcmp(d->type, "alias") != 0 || d->target.key == NULL)
            continue;
        /* Resolved one level here; resolve_url follows chains. */
        long target = -1;
        if (d->target.slot == FORMULA_PROPERTY_VALUE) {
            long t = find_modifier(c, d->target.key, d->target.asset, rig->modifiers[m].figure);
            target = t >= 0 ? (long)rig->modifiers[t].slot : -1;
        } else if (d->target.slot >= 0) {
            long node = find_node(c, d->target.key, d->target.asset, rig->modifiers[m].figure);
            target = node >= 0 ? (long)rig_node_slot(node, d->target.slot) : -1;
        }
        if (target == (long)rig->modifiers[m].slot)
            target = -1;
        if (target < 0) {
            char *text = formula_url_text(&d->target);
            int rc = text != NULL ? set_add(&c->unresolved, text, err) : err_nomem(err);
            free(text);
            if (rc != 0 || want_file(c, d->target.path, d->target.key, err) != 0)
                return -1;
            continue;
        }
        rig->slots[rig->modifiers[m].slot].alias_plus_one = target + 1;
    }
    /* An alias loop reads nothing: break it where it closes. */
    for (size_t m = 0; m < rig->modifier_count; m++) {
        long start = (long)rig->modifiers[m].slot, at = rig_slot_alias(&rig->slots[start]);
        for (int hops = 0; at >= 0 && hops < 64; hops++) {
            if (at == start) {
                rig->slots[start].alias_plus_one = 0;
                break;
            }
            at = rig_slot_alias(&rig->slots[at]);
        }
    }
    return 0;
}

/* scene.modifiers of the scenes in the rig: their dial values replace the
 * definitions' for the figure instance they belong to. */
static int apply_scene_modifiers(struct compile *c, struct err *err)
{
    struct rig *rig = c->rig;
    for (size_t s = 0; s < c->h.scene_count; s++) {
        const struct hierarchy_scene *scene = &c->h.scenes[s];
        struct dson_modifier *instances = NULL;
        size_t count = 0;
        char *scene_key = uri_path_key(scene->path);
        char *folder = uri_dirname(scene->path);
        int rc = -1;
        if (scene_key == NULL || folder == NULL) {
            err_nomem(err);
            goto next;
        }
        if (cache_get_modifier_instances(c->cache, scene->file_id, &instances, &count, err) != 0)
            goto next;
        for (size_t i = 0; i < count; i++) {
            const struct dson_modifier *instance = &instances[i];
            if (!instance->has_value || instance->url == NULL)
                continue;
            struct uri url;
            char *path = NULL, *key = NULL;
            if (uri_parse(instance->url, &url, NULL) != 0)
                continue;
            if (url.asset_id != NULL && url.file_path != NULL &&
                (url.file_path[0] == '\0'
                     ? (path = strdup(scene->path)) != NULL
                     : uri_normalize_path(url.file_path, folder, &path, NULL) == 0))
                key = uri_path_key(path);
            long figure = -1;
            struct uri parent;
            if (instance->parent != NULL && uri_parse(instance->parent, &parent, NULL) == 0) {
                long h = parent.asset_id != NULL ? hierarchy_find(&c->h, scene_key, parent.asset_id)
                                                 : -1;
                if (h >= 0)
                    figure = rig->nodes[c->position[h]].figure;
                uri_free(&parent);
            }
            bool applied = false;
            if (key != NULL && figure >= 0) {
                /* That figure's copy, by its key rather than by a scan of
                 * every copy for each scene dial. */
                char *copy_key = new_text(key, url.asset_id, figure);
                long m = copy_key != NULL ? map_get(&c->modifier_copies, copy_key) : -1;
                c->out_of_memory |= copy_key == NULL;
                free(copy_key);
                if (m >= 0) {
                    rig->base_values[rig->modifiers[m].slot] = instance->value;
                    applied = true;
                }
            }
            for (size_t m = 0; key != NULL && figure < 0 && m < rig->modifier_count; m++) {
                const struct rig_modifier *copy = &rig->modifiers[m];
                if (strcmp(copy->key, key) != 0 || strcmp(copy->id, url.asset_id) != 0)
                    continue;
                if (strcmp(rig->nodes[copy->figure].key, scene_key) != 0)
                    continue; /* no figure named: the copies of this scene's figures */
                rig->base_values[copy->slot] = instance->value;
                applied = true;
            }
            if (!applied && key != NULL) {
                char *uri = uri_for_node(path, url.asset_id);
                int failed = uri == NULL || set_add(&c->unresolved, uri, err) != 0 ||
                             want_file(c, path, key, err) != 0;
                free(uri);
                if (failed) {
                    free(path);
                    free(key);
                    uri_free(&url);
                    goto next;
                }
            }
            free(path);
            free(key);
            uri_free(&url);
        }
        rc = 0;
    next:
        cache_modifier_instance_array_free(instances, count);
        free(scene_key);
        free(folder);
        if (rc != 0)
            return -1;
    }
    return 0;
}

/* ---- step 5: formulas ------------------------------------------------ */

/* One formula of the rig: the program copied into the pools, inputs as
 * slots. Knots are placed by index now and pointed to once the pool stops
 * moving (finish_pools). */
static int add_formula(struct compile *c, const struct formula *formula, long output,
                       const long *inputs, struct err *err)
{
    struct rig *rig = c->rig;
    if (grow((void **)&rig->formulas, &c->formula_capacity, rig->formula_count,
             sizeof *rig->formulas, err) != 0)
        return -1;
    size_t knots = 0;
    for (size_t i = 0; i < formula->op_count; i++)
        knots += formula->ops[i].knot_count;
    while (rig->op_count + formula->op_count > c->op_capacity ||
           rig->input_count + formula->input_count > c->input_capacity ||
           rig->knot_count + knots * 5 > c->knot_capacity) {
        if (rig->op_count + formula->op_count > c->op_capacity &&
            grow((void **)&rig->ops, &c->op_capacity, c->op_capacity, sizeof *rig->ops, err) != 0)
            return -1;
        if (rig->input_count + formula->input_count > c->input_capacity &&
            grow((void **)&rig->inputs, &c->input_capacity, c->input_capacity, sizeof *rig->inputs,
                 err) != 0)
            return -1;
        if (rig->knot_count + knots * 5 > c->knot_capacity &&
            grow((void **)&rig->knots, &c->knot_capacity, c->knot_capacity, sizeof *rig->knots,
                 err) != 0)
            return -1;
    }
    struct rig_formula *f = &rig->formulas[rig->formula_count++];
    f->output = (size_t)output;
    f->stage = formula->stage;
    f->first_op = rig->op_count;
    f->op_count = formula->op_count;
    f->first_input = rig->input_count;
    f->input_count = formula->input_count;
    for (size_t i = 0; i < formula->op_count; i++) {
        struct formula_op *op = &rig->ops[rig->op_count++];
        *op = formula->ops[i];
        op->knots = NULL;
        if (op->knot_count > 0) {
            memcpy(rig->knots + rig->knot_count, formula->ops[i].knots,
                   op->knot_count * 5 * sizeof *rig->knots);
            op->input = rig->knot_count; /* a spline has no input of its own */
            rig->knot_count += op->knot_count * 5;
        }
    }
    for (size_t i = 0; i < formula->input_count; i++)
        rig->inputs[rig->input_count++] = (size_t)inputs[i];
    return 0;
}

static int finish_pools(struct rig *rig)
{
    for (size_t i = 0; i < rig->op_count; i++)
        if (rig->ops[i].knot_count > 0) {
            rig->ops[i].knots = rig->knots + rig->ops[i].input;
            rig->ops[i].input = 0;
        }
    rig->bytes += rig->formula_count * sizeof *rig->formulas + rig->op_count * sizeof *rig->ops +
                  rig->input_count * sizeof *rig->inputs + rig->knot_count * sizeof *rig->knots;
    return 0;
}

/* Compiles `formula` for figure `figure`: 1 added, 0 when its output is not
 * in the rig or an input is missing (then listed), -1 on error. */
static int compile_formula(struct compile *c, const struct formula *formula, long figure,
                           long *inputs, struct err *err)
{
    if (formula->output.slot == FORMULA_PROPERTY_OTHER)
        return 0;
    long output = resolve_url(c, &formula->output, figure);
    if (output < 0)
        return 0;
    bool complete = true;
    assert(formula->input_count == 0 || inputs != NULL); /* sized by the caller */
    for (size_t i = 0; i < formula->input_count; i++) {
        const struct formula_url *input = &formula->inputs[i];
        inputs[i] = resolve_url(c, input, figure);
        if (inputs[i] < 0)
            inputs[i] = resolve_url(c, input, -1);
        if (inputs[i] >= 0)
            continue;
        complete = false;
        char *text = formula_url_text(input);
        int rc = text != NULL ? set_add(&c->unresolved, text, err) : err_nomem(err);
        free(text);
        if (rc != 0 || want_file(c, input->path, input->key, err) != 0)
            return -1;
    }
    if (!complete)
        return 0;
    return add_formula(c, formula, output, inputs, err) == 0 ? 1 : -1;
}

static int collect_formulas(struct compile *c, struct err *err)
{
    struct rig *rig = c->rig;
    /* Formulas are found by the file their output names: the files of the
     * rig's nodes (and what they derive from) and of its modifiers. */
    struct text_set output_keys = {0};
    long *inputs = NULL;
    size_t input_capacity = 0;
    int rc = -1;
    for (size_t k = 0; k < c->asset_keys.count; k++)
        if (set_add(&output_keys, c->asset_keys.items[k], err) != 0)
            goto out;
    for (size_t m = 0; m < rig->modifier_count; m++)
        if (set_add(&output_keys, rig->modifiers[m].key, err) != 0)
            goto out;
    size_t key_count = output_keys.count;
    char **keys = output_keys.items;
    for (size_t k = 0; k < key_count; k++) {
        struct cache_formula *found = NULL;
        size_t count = 0;
        const char *key = keys[k];
        if (deadline_check(c->deadline, err) != 0 ||
            cache_formulas_by_output_key(c->cache, key, &found, &count, err) != 0)
            goto out;
        for (size_t i = 0; i < count; i++) {
            const struct cache_formula *stored = &found[i];
            const struct formula *formula = &stored->formula;
            if (i % DEADLINE_STRIDE == DEADLINE_STRIDE - 1 &&
                deadline_check(c->deadline, err) != 0) {
                cache_formula_array_free(found, count);
                goto out;
            }
            if (formula->input_count + 1 > input_capacity) {
                input_capacity = formula->input_count + 16;
                long *bigger = realloc(inputs, input_capacity * sizeof *bigger);
                if (bigger == NULL) {
                    cache_formula_array_free(found, count);
                    err_nomem(err);
                    goto out;
                }
                inputs = bigger;
            }
            char *owner_key = uri_path_key(stored->path);
            if (owner_key == NULL || note_file(c, owner_key, err) != 0) {
                free(owner_key);
                cache_formula_array_free(found, count);
                if (owner_key == NULL)
                    err_nomem(err);
                goto out;
            }
            /* A modifier's formulas act for each figure holding a copy of
             * it; other formulas for each figure their output is in. */
            bool done = false;
            if (strcmp(stored->owner_kind, "modifier") == 0) {
                for (size_t f = 0; f < c->figure_count; f++) {
                    char buffer[512], *spill;
                    const char *text = lookup_text(buffer, sizeof buffer, &spill, owner_key,
                                                   stored->owner_id, c->figures[f]);
                    long copy = text != NULL ? map_get(&c->modifier_copies, text) : -1;
                    c->out_of_memory |= text == NULL;
                    free(spill);
                    if (copy < 0)
                        continue;
                    done = true;
                    if (compile_formula(c, formula, rig->modifiers[copy].figure, inputs, err) < 0) {
                        free(owner_key);
                        cache_formula_array_free(found, count);
                        goto out;
                    }
                }
            }
            free(owner_key);
            for (size_t f = 0; !done && f < c->figure_count; f++) {
                long figure = c->figures[f];
                long output = resolve_url(c, &formula->output, figure);
                if (output < 0)
                    continue;
                /* Only the figure whose own copy the output is. */
                bool own = output >= (long)(rig->node_count * DSON_SLOT_COUNT)
                               ? rig->modifiers[output - (long)(rig->node_count * DSON_SLOT_COUNT)]
                                         .figure == figure
                               : rig->nodes[output / DSON_SLOT_COUNT].figure == figure;
                if (!own)
                    continue;
                if (compile_formula(c, formula, figure, inputs, err) < 0) {
                    cache_formula_array_free(found, count);
                    goto out;
                }
            }
        }
        cache_formula_array_free(found, count);
    }
    rc = 0;
out:
    free(inputs);
    set_free(&output_keys);
    return rc;
}

/* ---- step 6: order --------------------------------------------------- */

/*
 * Orders formulas by dependency (Tarjan's strongly connected components,
 * iteratively: a chain of formulas can be deeper than the stack). A formula
 * whose output and an input are in one component is on a cycle: it is
 * dropped and its output listed. What is left is acyclic, in the order
 * components are completed, which is dependencies first.
 */
static int order_formulas(struct compile *c, struct err *err)
{
    struct rig *rig = c->rig;
    size_t fc = rig->formula_count;
    long *computed = NULL, *slots = NULL, *first = NULL, *edge_start = NULL, *edges = NULL;
    long *index = NULL, *low = NULL, *component = NULL, *stack = NULL, *emitted = NULL;
    size_t *frame_node = NULL, *frame_edge = NULL;
    bool *on_stack = NULL, *dropped = NULL, *needed = NULL;
    struct rig_formula *ordered = NULL;
    int rc = -1;
    if (fc == 0) {
        /* Nothing to order: no arrays over every slot (30 MB of fresh
         * memory for a 100,000-node rig, faulted in for nothing). */
        rig->all_steps = calloc(1, sizeof *rig->all_steps);
        rig->transform_steps = calloc(1, sizeof *rig->transform_steps);
        return rig->all_steps != NULL && rig->transform_steps != NULL ? 0 : err_nomem(err);
    }
    computed = malloc((rig->slot_count + 1) * sizeof *computed);
    /* Group by output, stably (a counting sort): formulas of one output keep
     * the order they were found in, so sums add up the same every time. */
    {
        size_t *starts = calloc(rig->slot_count + 1, sizeof *starts);
        struct rig_formula *grouped = malloc((fc + 1) * sizeof *grouped);
        if (starts == NULL || grouped == NULL) {
            free(starts);
            free(grouped);
            goto nomem;
        }
        for (size_t i = 0; i < fc; i++)
            starts[rig->formulas[i].output + 1]++;
        for (size_t s = 1; s <= rig->slot_count; s++)
            starts[s] += starts[s - 1];
        for (size_t i = 0; i < fc; i++)
            grouped[starts[rig->formulas[i].output]++] = rig->formulas[i];
        free(starts);
        free(rig->formulas);
        rig->formulas = grouped;
    }
    slots = malloc((fc + 1) * sizeof *slots);
    first = malloc((fc + 2) * sizeof *first);
    if (computed == NULL || slots == NULL || first == NULL)
        goto nomem;
    for (size_t s = 0; s < rig->slot_count; s++)
        computed[s] = -1;
    size_t n = 0;
    for (size_t i = 0; i < fc; i++) {
        if (i == 0 || rig->formulas[i].output != rig->formulas[i - 1].output) {
            /* The analyzer cannot follow the counting sort above, which wrote every entry. */
            // NOLINTNEXTLINE(clang-analyzer-core.uninitialized.ArraySubscript)
            computed[rig->formulas[i].output] = (long)n;
            slots[n] = (long)rig->formulas[i].output;
            first[n++] = (long)i;
        }
    }
    first[n] = (long)fc;
    /* Edges: a computed slot → the computed slots its formulas read. */
    size_t edge_count = 0;
    for (size_t i = 0; i < fc; i++)
        edge_count += rig->formulas[i].input_count;
    edge_start = malloc((n + 1) * sizeof *edge_start);
    edges = malloc((edge_count + 1) * sizeof *edges);
    index = malloc((n + 1) * sizeof *index);
    low = malloc((n + 1) * sizeof *low);
    component = malloc((n + 1) * sizeof *component);
    stack = malloc((n + 1) * sizeof *stack);
    emitted = malloc((n + 1) * sizeof *emitted);
    frame_node = malloc((n + 1) * sizeof *frame_node);
    frame_edge = malloc((n + 1) * sizeof *frame_edge);
    on_stack = calloc(n + 1, sizeof *on_stack);
    dropped = calloc(fc + 1, sizeof *dropped);
    needed = calloc(n + 1, sizeof *needed);
    if (!edge_start || !edges || !index || !low || !component || !stack || !emitted ||
        !frame_node || !frame_edge || !on_stack || !dropped || !needed)
        goto nomem;
    size_t e = 0;
    for (size_t v = 0; v < n; v++) {
        edge_start[v] = (long)e;
        for (long i = first[v]; i < first[v + 1]; i++)
            for (size_t k = 0; k < rig->formulas[i].input_count; k++)
                if (computed[rig->inputs[rig->formulas[i].first_input + k]] >= 0)
                    edges[e++] = computed[rig->inputs[rig->formulas[i].first_input + k]];
    }
    for (size_t v = 0; v < n; v++)
        index[v] = -1;
    long counter = 0;
    size_t stack_depth = 0, emitted_count = 0, component_count = 0;
    for (size_t root = 0; root < n; root++) {
        if (root % DEADLINE_STRIDE == 0 && deadline_check(c->deadline, err) != 0)
            goto out;
        if (index[root] >= 0)
            continue;
        size_t frames = 0;
        frame_node[frames] = root;
        frame_edge[frames++] = 0;
        index[root] = low[root] = counter++;
        stack[stack_depth++] = (long)root;
        on_stack[root] = true;
        while (frames > 0) {
            size_t v = frame_node[frames - 1];
            size_t end = (size_t)(v + 1 < n ? edge_start[v + 1] : (long)e);
            bool descended = false;
            while (frame_edge[frames - 1] + (size_t)edge_start[v] < end) {
                size_t w = (size_t)edges[edge_start[v] + (long)frame_edge[frames - 1]++];
                if (index[w] < 0) {
                    index[w] = low[w] = counter++;
                    stack[stack_depth++] = (long)w;
                    on_stack[w] = true;
                    frame_node[frames] = w;
                    frame_edge[frames++] = 0;
                    descended = true;
                    break;
                }
                if (on_stack[w] && index[w] < low[v])
                    low[v] = index[w];
            }
            if (descended)
                continue;
            if (low[v] == index[v]) {
                long w;
                do {
                    w = stack[--stack_depth];
                    on_stack[w] = false;
                    component[w] = (long)component_count;
                    emitted[emitted_count++] = w;
                } while (w != (long)v);
                component_count++;
            }
            frames--;
            if (frames > 0) {
                size_t parent = frame_node[frames - 1];
                if (low[v] < low[parent])
                    low[parent] = low[v];
            }
        }
    }
    /* Formulas on a cycle. */
    for (size_t v = 0; v < n; v++)
        for (long i = first[v]; i < first[v + 1]; i++)
            for (size_t k = 0; k < rig->formulas[i].input_count && !dropped[i]; k++) {
                long w = computed[rig->inputs[rig->formulas[i].first_input + k]];
                if (w >= 0 && component[w] == component[v])
                    dropped[i] = true;
            }
    /* What the evaluated nodes' transforms depend on: dependents come after
     * their inputs in `emitted`, so one backward pass marks it all. */
    for (size_t k = 0; k < rig->evaluated_count; k++)
        for (int s = 0; s < DSON_SLOT_COUNT; s++) {
            long v = computed[rig_node_slot(rig->evaluated[k], s)];
            if (v >= 0)
                needed[v] = true;
        }
    for (size_t k = emitted_count; k-- > 0;) {
        long v = emitted[k];
        if (!needed[v])
            continue;
        for (long i = first[v]; i < first[v + 1]; i++)
            for (size_t j = 0; j < rig->formulas[i].input_count && !dropped[i]; j++) {
                long w = computed[rig->inputs[rig->formulas[i].first_input + j]];
                if (w >= 0)
                    needed[w] = true;
            }
    }
    ordered = calloc(fc + 1, sizeof *ordered);
    rig->all_steps = calloc(n + 1, sizeof *rig->all_steps);
    rig->transform_steps = calloc(n + 1, sizeof *rig->transform_steps);
    if (ordered == NULL || rig->all_steps == NULL || rig->transform_steps == NULL)
        goto nomem;
    struct text_set cycles = {0};
    size_t kept = 0;
    for (size_t k = 0; k < emitted_count; k++) {
        long v = emitted[k];
        struct rig_step step = {(size_t)slots[v], kept, 0};
        for (long i = first[v]; i < first[v + 1]; i++) {
            if (dropped[i]) {
                char label[600];
                rig_slot_label(rig, rig->formulas[i].output, label, sizeof label);
                if (set_add(&cycles, label, err) != 0) {
                    set_free(&cycles);
                    goto out;
                }
                continue;
            }
            ordered[kept++] = rig->formulas[i];
            step.count++;
        }
        if (step.count == 0)
            continue;
        rig->all_steps[rig->all_step_count++] = step;
        if (needed[v])
            rig->transform_steps[rig->transform_step_count++] = step;
    }
    free(rig->formulas);
    rig->formulas = ordered;
    rig->formula_count = kept;
    ordered = NULL;
    rig->cycle_outputs = set_release(&cycles, &rig->cycle_count);
    rc = 0;
    goto out;
nomem:
    err_nomem(err);
out:
    free(ordered);
    free(computed);
    free(slots);
    free(first);
    free(edge_start);
    free(edges);
    free(index);
    free(low);
    free(component);
    free(stack);
    free(emitted);
    free(frame_node);
    free(frame_edge);
    free(on_stack);
    free(dropped);
    free(needed);
    return rc;
}

/* ---- step 7: files and indexes ---------------------------------------- */

static int read_files(struct compile *c, struct err *err)
{
    struct rig *rig = c->rig;
    rig->files = calloc(c->file_keys.count + 1, sizeof *rig->files);
    if (rig->files == NULL)
        return err_nomem(err);
    /* The files_digest, file by file. */
    struct sha256 hash;
    sha256_init(&hash);
    for (size_t k = 0; k < c->file_keys.count; k++) {
        struct cache_file file = {0};
        struct err lookup;
        err_init(&lookup);
        int found = cache_get_file(c->cache, c->file_keys.items[k], &file, &lookup);
        if (found != 0) {
            bool absent = lookup.kind == ERR_NOT_FOUND;
            if (!absent && err != NULL) {
                err_free(err);
                *err = lookup;
                return -1;
            }
            err_free(&lookup);
            continue;
        }
        struct rig_file *to = &rig->files[rig->file_count];
        to->uri = uri_for_node(file.path, NULL);
        to->key = strdup(c->file_keys.items[k]);
        memcpy(to->sha256, file.sha256, sizeof to->sha256);
        to->generation = file.generation;
        cache_file_free(&file);
        rig->file_count++;
        if (to->uri == NULL || to->key == NULL)
            return err_nomem(err);
        sha256_update_part(&hash, 'u', to->uri, strlen(to->uri));
        sha256_update_part(&hash, 'h', to->sha256, strlen(to->sha256));
        sha256_update_part(&hash, 'g', &to->generation, sizeof to->generation);
    }
    sha256_final(&hash, rig->files_digest);
    return 0;
}

static int compare_texts(const char *a, const char *b)
{
    return strcmp(a != NULL ? a : "", b != NULL ? b : "");
}

static int compare_text_entries(const void *a, const void *b)
{
    const struct rig_text_entry *x = a, *y = b;
    /* A file's key is one string for all its nodes: equal without reading it. */
    int c = x->text == y->text ? 0 : strcmp(x->text, y->text);
    if (c == 0)
        c = compare_texts(x->id, y->id);
    return c != 0 ? c : (x->index > y->index) - (x->index < y->index);
}

enum text_field {
    TEXT_ID,
    TEXT_DEFINITION_ID,
    TEXT_NAME,
    TEXT_SOURCE,
    TEXT_DEFINITION_REF,
    TEXT_FILE_ID,
    TEXT_MODIFIER_FILE_ID,
    TEXT_MODIFIER_ID,
    TEXT_MODIFIER_NAME
};

static bool text_of(const struct rig *rig, size_t i, enum text_field field, const char **text,
                    const char **id)
{
    *id = NULL;
    *text = NULL;
    assert(field < TEXT_MODIFIER_FILE_ID ? i < rig->node_count && rig->nodes != NULL
                                         : i < rig->modifier_count && rig->modifiers != NULL);
    const struct rig_node *n = field < TEXT_MODIFIER_FILE_ID ? &rig->nodes[i] : NULL;
    const struct rig_modifier *m = n == NULL ? &rig->modifiers[i] : NULL;
    switch (field) {
    case TEXT_ID:
        *text = n->id;
        break;
    case TEXT_NAME:
        *text = n->name;
        break;
    case TEXT_DEFINITION_ID:
        *text = n->definition_id;
        break;
    case TEXT_SOURCE:
        *text = n->source_key;
        *id = n->source_id;
        break;
    case TEXT_DEFINITION_REF:
        *text = n->definition_key;
        *id = n->definition_id;
        break;
    case TEXT_FILE_ID:
        *text = n->key;
        *id = n->id;
        break;
    case TEXT_MODIFIER_FILE_ID:
        *text = m->key;
        *id = m->id;
        break;
    case TEXT_MODIFIER_ID:
        *text = m->id;
        break;
    case TEXT_MODIFIER_NAME:
        *text = m->name;
        break;
    }
    return *text != NULL;
}

/* The first eight bytes of `text` (may be NULL: "") as a big-endian
 * number, zeros after its end: numbers in the order strcmp puts the texts,
 * as far as eight bytes go. */
static uint64_t text_prefix(const char *text)
{
    uint64_t prefix = 0;
    int i = 0;
    for (; text != NULL && i < 8 && text[i] != '\0'; i++)
        prefix = prefix << 8 | (unsigned char)text[i];
    return i == 0 ? 0 : prefix << (8 * (8 - i));
}

/* An entry with the prefixes of its two texts, for the sort alone. */
struct sort_item {
    uint64_t prefix[2]; /* of text, of id */
    struct rig_text_entry entry;
};

static int compare_sort_items(const void *a, const void *b)
{
    const struct sort_item *x = a, *y = b;
    return compare_text_entries(&x->entry, &y->entry);
}

/*
 * Sorts `items` as compare_text_entries orders their entries: a radix sort
 * on the prefixes (the id's, then the text's: stable passes of a byte, those
 * where every item has the same byte skipped), then each run of equal
 * prefixes by the full comparison. The indexes of a 100,000-bone chain were
 * a sixth of its rig's compile by qsort and strcmp.
 */
static void sort_items(struct sort_item *items, struct sort_item *scratch, size_t count)
{
    /* Every pass's counts in one read of the items: a byte is where it is
     * whatever order the earlier passes left. */
    static_assert(sizeof(size_t) * 16 * 256 <= 32768, "the counts fit the stack");
    size_t counts[16][256];
    memset(counts, 0, sizeof counts);
    for (size_t i = 0; i < count; i++)
        for (int pass = 0; pass < 16; pass++)
            counts[pass][items[i].prefix[1 - pass / 8] >> (pass % 8 * 8) & 0xff]++;
    struct sort_item *from = items, *to = scratch;
    for (int pass = 0; pass < 16; pass++) {
        int word = 1 - pass / 8, shift = pass % 8 * 8;
        size_t *slot = counts[pass];
        if (slot[items[0].prefix[word] >> shift & 0xff] == count)
            continue; /* every item has this byte */
        size_t at = 0;
        for (int digit = 0; digit < 256; digit++) {
            size_t n = slot[digit];
            slot[digit] = at;
            at += n;
        }
        for (size_t i = 0; i < count; i++)
            to[slot[from[i].prefix[word] >> shift & 0xff]++] = from[i];
        struct sort_item *swap = from;
        from = to;
        to = swap;
    }
    if (from != items)
        memcpy(items, from, count * sizeof *items);
    /* Runs of one text prefix: where the texts are one text, the ids'
     * prefixes order them already and only runs equal in both are sorted
     * again; where the texts differ past their first eight bytes, the
     * ids' order is not theirs, and the whole run is sorted. */
    for (size_t i = 0; i < count;) {
        size_t end = i + 1;
        bool one_text = true;
        while (end < count && items[end].prefix[0] == items[i].prefix[0]) {
            one_text = one_text && (items[end].entry.text == items[i].entry.text ||
                                    strcmp(items[end].entry.text, items[i].entry.text) == 0);
            end++;
        }
        if (!one_text) {
            qsort(items + i, end - i, sizeof *items, compare_sort_items);
        } else {
            for (size_t k = i; k < end;) {
                size_t same = k + 1;
                while (same < end && items[same].prefix[1] == items[k].prefix[1])
                    same++;
                if (same - k > 1)
                    qsort(items + k, same - k, sizeof *items, compare_sort_items);
                k = same;
            }
        }
        i = end;
    }
}

static int build_index(struct rig *rig, enum text_field field, struct rig_text_index *out,
                       struct err *err)
{
    size_t count = field < TEXT_MODIFIER_FILE_ID ? rig->node_count : rig->modifier_count;
    out->entries = malloc((count + 1) * sizeof *out->entries);
    out->count = 0;
    if (out->entries == NULL)
        return err_nomem(err);
    for (size_t i = 0; i < count; i++) {
        const char *text, *id;
        if (text_of(rig, i, field, &text, &id))
            out->entries[out->count++] = (struct rig_text_entry){text, id, (long)i};
    }
    if (out->count > 1) {
        struct sort_item *items = malloc(2 * out->count * sizeof *items);
        if (items == NULL)
            return err_nomem(err);
        for (size_t i = 0; i < out->count; i++) {
            const struct rig_text_entry *e = &out->entries[i];
            items[i] = (struct sort_item){{text_prefix(e->text), text_prefix(e->id)}, *e};
        }
        sort_items(items, items + out->count, out->count);
        for (size_t i = 0; i < out->count; i++)
            out->entries[i] = items[i].entry;
        free(items);
    }
    rig->bytes += out->count * sizeof *out->entries;
    return 0;
}

static int build_indexes(struct rig *rig, struct err *err)
{
    if (build_index(rig, TEXT_ID, &rig->by_id, err) != 0 ||
        build_index(rig, TEXT_DEFINITION_ID, &rig->by_definition, err) != 0 ||
        build_index(rig, TEXT_NAME, &rig->by_name, err) != 0 ||
        build_index(rig, TEXT_SOURCE, &rig->by_source, err) != 0 ||
        build_index(rig, TEXT_DEFINITION_REF, &rig->by_definition_ref, err) != 0 ||
        build_index(rig, TEXT_FILE_ID, &rig->by_file_id, err) != 0 ||
        build_index(rig, TEXT_MODIFIER_FILE_ID, &rig->modifier_by_file_id, err) != 0 ||
        build_index(rig, TEXT_MODIFIER_ID, &rig->modifier_by_id, err) != 0 ||
        build_index(rig, TEXT_MODIFIER_NAME, &rig->modifier_by_name, err) != 0)
        return -1;
    return 0;
}

static int compare_strings(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

static size_t text_bytes(const char *text)
{
    return text != NULL ? strlen(text) + 1 : 0;
}

static void count_bytes(struct rig *rig)
{
    rig->bytes += sizeof *rig + rig->slot_count * sizeof *rig->slots +
                  rig->node_count * (sizeof *rig->nodes + sizeof(long)) +
                  rig->modifier_count * sizeof *rig->modifiers +
                  (rig->all_step_count + rig->transform_step_count) * sizeof(struct rig_step);
    for (size_t i = 0; i < rig->file_text_count; i++)
        rig->bytes += text_bytes(rig->file_texts[i]) + sizeof(char *);
    for (size_t i = 0; i < rig->node_count; i++) {
        const struct rig_node *n = &rig->nodes[i];
        rig->bytes += text_bytes(n->id) + text_bytes(n->name) + text_bytes(n->type) +
                      text_bytes(n->uri) + text_bytes(n->definition_uri) +
                      text_bytes(n->definition_key) + text_bytes(n->definition_id) +
                      text_bytes(n->source_key) + text_bytes(n->source_id) + text_bytes(n->head);
    }
    for (size_t i = 0; i < rig->modifier_count; i++) {
        const struct rig_modifier *m = &rig->modifiers[i];
        rig->bytes +=
            text_bytes(m->uri) + text_bytes(m->key) + text_bytes(m->id) + text_bytes(m->name);
    }
    for (size_t i = 0; i < rig->depend_count; i++)
        rig->bytes += text_bytes(rig->depends[i]) + sizeof(char *);
}

/* ---- the compile ---------------------------------------------------- */

static void compile_free(struct compile *c)
{
    hierarchy_free(&c->h);
    free(c->position);
    map_free(&c->node_heads);
    map_free(&c->node_by_figure);
    map_free(&c->shared);
    free(c->scratch);
    free(c->node_links);
    map_free(&c->modifier_copies);
    map_free(&c->modifier_heads);
    free(c->definitions);
    for (size_t b = 0; b < c->batch_count; b++)
        cache_modifier_array_free(c->batches[b], c->batch_counts[b]);
    free(c->batches);
    free(c->batch_counts);
    set_free(&c->file_keys);
    set_free(&c->depends);
    set_free(&c->unresolved);
    set_free(&c->asked);
    set_free(&c->asset_keys);
    free(c->figures);
    free(c->figure_listed);
}

static int compile_once(struct cache *cache, const struct limits *limits,
                        const struct deadline *deadline, const struct rig_spec *spec,
                        struct rig **out, struct err *err)
{
    struct compile c = {.cache = cache, .limits = limits, .deadline = deadline};
    int rc = -1;
    c.rig = calloc(1, sizeof *c.rig);
    if (c.rig == NULL)
        return err_nomem(err);
    if (cache_read_begin(cache, err) != 0)
        goto out;
    /* The deadline is checked between the steps and inside the long ones. */
    if (hierarchy_build(cache, limits, deadline, spec->figure, spec->nodes, spec->node_count, &c.h,
                        err) != 0 ||
        freeze_nodes(&c, err) != 0 || mark_evaluated(c.rig, err) != 0 ||
        build_heads(&c, err) != 0 || note_nodes_files(&c, err) != 0 || list_figures(&c, err) != 0 ||
        deadline_check(deadline, err) != 0 || attach_modifiers(&c, err) != 0 ||
        build_slots(&c, err) != 0 || resolve_aliases(&c, err) != 0 ||
        apply_scene_modifiers(&c, err) != 0 || base_arrays(&c, c.rig, err) != 0 ||
        orient_nodes(c.rig, err) != 0 || deadline_check(deadline, err) != 0 ||
        collect_formulas(&c, err) != 0 || finish_pools(c.rig) != 0 ||
        order_formulas(&c, err) != 0 || deadline_check(deadline, err) != 0 ||
        read_files(&c, err) != 0 || build_indexes(c.rig, err) != 0)
        goto out;
    if (c.out_of_memory) {
        err_nomem(err);
        goto out;
    }
    c.rig->unresolved = set_release(&c.unresolved, &c.rig->unresolved_count);
    c.rig->depends = set_release(&c.depends, &c.rig->depend_count);
    qsort(c.rig->depends, c.rig->depend_count, sizeof *c.rig->depends, compare_strings);
    count_bytes(c.rig);
    *out = c.rig;
    c.rig = NULL;
    rc = 0;
out:
    cache_read_end(cache);
    rig_free(c.rig);
    compile_free(&c);
    return rc;
}

int rig_compile(struct cache *cache, const struct limits *limits, const struct deadline *deadline,
                const struct rig_spec *spec, struct rig **out, struct err *err)
{
    *out = NULL;
    for (int attempt = 0;; attempt++) {
        long long ingests = cache_ingest_count(cache);
        struct rig *rig = NULL;
        struct err attempt_err;
        err_init(&attempt_err);
        int rc = compile_once(cache, limits, deadline, spec, &rig, &attempt_err);
        /* Files ingested meanwhile are not in the snapshot just read; out of
         * time, there is no point in another attempt. */
        if (cache_ingest_count(cache) != ingests && attempt + 1 < RIG_COMPILE_ATTEMPTS &&
            !deadline_passed(deadline)) {
            rig_free(rig);
            err_free(&attempt_err);
            continue;
        }
        if (rc != 0) {
            if (err != NULL) {
                err_free(err);
                *err = attempt_err;
            } else {
                err_free(&attempt_err);
            }
            return -1;
        }
        err_free(&attempt_err);
        *out = rig;
        return 0;
    }
}

void rig_slot_label(const struct rig *rig, size_t slot, char *buffer, size_t size)
{
    size_t node_slots = rig->node_count * DSON_SLOT_COUNT;
    if (slot >= node_slots) {
        (void)snprintf(buffer, size, "%s?value", rig->modifiers[slot - node_slots].uri);
        return;
    }
    int s = (int)(slot % DSON_SLOT_COUNT);
    enum dson_property property = dson_slot_property(s);
    const char *uri = rig->nodes[slot / DSON_SLOT_COUNT].uri;
    if (property == DSON_GENERAL_SCALE)
        (void)snprintf(buffer, size, "%s?general_scale", uri);
    else
        (void)snprintf(buffer, size, "%s?%s/%s", uri, dson_property_name(property),
                       dson_slot_axis_name(s));
}

static void free_texts(char **texts, size_t count)
{
    for (size_t i = 0; i < count; i++)
        free(texts[i]);
    free(texts);
}

void rig_free(struct rig *rig)
{
    if (rig == NULL)
        return;
    blocks_free(&rig->texts);
    free(rig->nodes);
    free_texts(rig->file_texts, rig->file_text_count);
    for (size_t i = 0; i < rig->modifier_count; i++) {
        free(rig->modifiers[i].uri);
        free(rig->modifiers[i].key);
        free(rig->modifiers[i].id);
        free(rig->modifiers[i].name);
    }
    free(rig->modifiers);
    free(rig->slots);
    free(rig->base_values);
    for (int clamp = 0; clamp < 2; clamp++)
        if (rig->held_values[clamp] != rig->base_values)
            free(rig->held_values[clamp]);
    free(rig->formulas);
    free(rig->ops);
    free(rig->inputs);
    free(rig->knots);
    free(rig->transform_steps);
    free(rig->all_steps);
    free(rig->evaluated);
    free(rig->orientations);
    free(rig->roots);
    for (size_t i = 0; i < rig->file_count; i++) {
        free(rig->files[i].uri);
        free(rig->files[i].key);
    }
    free(rig->files);
    free_texts(rig->unresolved, rig->unresolved_count);
    free_texts(rig->cycle_outputs, rig->cycle_count);
    free_texts(rig->depends, rig->depend_count);
    struct rig_text_index *indexes[] = {&rig->by_id,
                                        &rig->by_definition,
                                        &rig->by_name,
                                        &rig->by_source,
                                        &rig->by_definition_ref,
                                        &rig->by_file_id,
                                        &rig->modifier_by_file_id,
                                        &rig->modifier_by_id,
                                        &rig->modifier_by_name};
    for (size_t i = 0; i < sizeof indexes / sizeof indexes[0]; i++)
        free(indexes[i]->entries);
    free(rig);
}
