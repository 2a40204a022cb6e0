/*
 * keys: channel keys to rig slots, through the rig's sorted indexes, so
 * that each lookup is O(log n) rather than a scan of the hierarchy.
 */
#include "keys.h"

#include <assert.h>
#include <stdlib.h>
#include <string.h>

#include "uri.h"

static int compare_texts(const char *a, const char *b)
{
    return strcmp(a != NULL ? a : "", b != NULL ? b : "");
}

/* The entries whose text is (`text`, `id`): *first and the count; they
 * are in ascending index. */
static size_t index_range(const struct rig_text_index *index, const char *text, const char *id,
                          size_t *first)
{
    size_t low = 0, high = index->count;
    while (low < high) {
        size_t mid = (low + high) / 2;
        const struct rig_text_entry *e = &index->entries[mid];
        int c = strcmp(e->text, text);
        if (c == 0)
            c = compare_texts(e->id, id);
        if (c < 0)
            low = mid + 1;
        else
            high = mid;
    }
    size_t end = low;
    while (end < index->count && strcmp(index->entries[end].text, text) == 0 &&
           compare_texts(index->entries[end].id, id) == 0)
        end++;
    *first = low;
    return end - low;
}

static long index_first(const struct rig_text_index *index, const char *text, const char *id)
{
    size_t first;
    return index_range(index, text, id, &first) > 0 ? index->entries[first].index : -1;
}

/* Breadth-first search below `from` for a node whose name (or id) is
 * `text`: the spec's node paths search descendants breadth first, so the
 * nearest match wins (a figure's own "head" over a prop's deeper one). */
static long search_below(const struct rig *rig, long from, const char *text, bool by_name)
{
    /* The index gives the candidates; the rig's pre-order numbers say in
     * O(1) whether one is below `from` and how deep, with no walk up a
     * chain. Breadth-first order is (depth, pre-order): among the
     * shallowest, the first in pre-order is the one a search would meet. */
    const struct rig_text_index *index = by_name ? &rig->by_name : &rig->by_id;
    const struct rig_node *top = &rig->nodes[from];
    size_t first, count = index_range(index, text, NULL, &first);
    long best = -1;
    for (size_t k = 0; k < count; k++) {
        long candidate = index->entries[first + k].index;
        const struct rig_node *n = &rig->nodes[candidate];
        if (n->pre <= top->pre || n->pre > top->last)
            continue; /* not below `from` */
        if (best < 0 || n->depth < rig->nodes[best].depth ||
            (n->depth == rig->nodes[best].depth && n->pre < rig->nodes[best].pre))
            best = candidate;
    }
    return best;
}

static long match_selection(const struct rig *rig, const struct channel_key *key)
{
    for (size_t r = 0; r < rig->root_count; r++) {
        long at = rig->roots[r];
        if (key->node[0] == '\0')
            return at;
        char *path = strdup(key->node);
        if (path == NULL)
            return -1;
        char *save = NULL;
        for (char *part = strtok_r(path, "/", &save); part != NULL && at >= 0;
             part = strtok_r(NULL, "/", &save)) {
            long found = search_below(rig, at, part, key->scheme == URI_SCHEME_NAME);
            if (found < 0 && key->scheme == URI_SCHEME_NAME)
                found = search_below(rig, at, part, false);
            at = found;
        }
        free(path);
        if (at >= 0)
            return at;
    }
    return -1;
}

/* *out (new): the context file of "#id" keys, normalised and keyed; NULL
 * when the key names none and the rig has none. 0, or -1 on error. */
static int key_file(const struct rig *rig, const struct channel_key *key, char **out,
                    struct err *err)
{
    char *path = NULL;
    *out = NULL;
    if (key->file_path[0] == '\0') {
        if (rig->context_path == NULL)
            return 0;
        path = strdup(rig->context_path);
    } else if (uri_normalize_path(key->file_path, NULL, &path, err) != 0) {
        return -1;
    }
    *out = path != NULL ? uri_path_key(path) : NULL;
    free(path);
    return *out != NULL ? 0 : err_nomem(err);
}

/* The node `key` names, or -1 when none. */
static long match_node(const struct rig *rig, const struct channel_key *key, const char *path_key)
{
    switch (key->form) {
    case CHANNEL_KEY_NODE: {
        long found = index_first(&rig->by_id, key->node, NULL);
        if (found < 0)
            found = index_first(&rig->by_definition, key->node, NULL);
        if (found < 0)
            found = index_first(&rig->by_name, key->node, NULL);
        return found;
    }
    case CHANNEL_KEY_URI: {
        if (path_key == NULL)
            return -1;
        /* Keys written against a base figure address the derived node. */
        long found = index_first(&rig->by_source, path_key, key->node_id);
        if (found < 0)
            found = index_first(&rig->by_file_id, path_key, key->node_id);
        if (found < 0) /* an instance of that definition */
            found = index_first(&rig->by_definition_ref, path_key, key->node_id);
        return found;
    }
    case CHANNEL_KEY_SELECTION:
        return match_selection(rig, key);
    }
    return -1;
}

/* Of the modifiers listed under (text, id), the one of `figure`, else
 * the first; -1 when none. */
static long modifier_of(const struct rig *rig, const struct rig_text_index *index, const char *text,
                        const char *id, long figure)
{
    size_t first, count = index_range(index, text, id, &first);
    for (size_t k = 0; k < count; k++)
        if (rig->modifiers[index->entries[first + k].index].figure == figure)
            return index->entries[first + k].index;
    return count > 0 ? index->entries[first].index : -1;
}

/* The modifier `key` names, or -1 when none. */
static long match_modifier(const struct rig *rig, const struct channel_key *key,
                           const char *path_key)
{
    long figure = rig->root_count > 0 ? rig->nodes[rig->roots[0]].figure : -1;
    switch (key->form) {
    case CHANNEL_KEY_NODE: {
        long found = modifier_of(rig, &rig->modifier_by_id, key->node, NULL, figure);
        return found >= 0 ? found
                          : modifier_of(rig, &rig->modifier_by_name, key->node, NULL, figure);
    }
    case CHANNEL_KEY_URI:
        if (path_key == NULL)
            return -1;
        return modifier_of(rig, &rig->modifier_by_file_id, path_key, key->node_id, figure);
    case CHANNEL_KEY_SELECTION: {
        if (key->modifier == NULL)
            return -1;
        long node = match_selection(rig, key);
        if (node < 0)
            return -1;
        figure = rig->nodes[node].figure;
        /* Presets write the name (body_ctrl_HipBend for id CTRLHipBend). */
        long found = modifier_of(rig, &rig->modifier_by_name, key->modifier, NULL, figure);
        return found >= 0 ? found
                          : modifier_of(rig, &rig->modifier_by_id, key->modifier, NULL, figure);
    }
    }
    return -1;
}

int keys_match(const struct rig *rig, const struct channel_key *key, long *slot, struct err *err)
{
    char *path_key = NULL;
    *slot = -1;
    if (key->form == CHANNEL_KEY_URI && key_file(rig, key, &path_key, err) != 0)
        return -1;
    if (key->slot == CHANNEL_KEY_VALUE) {
        long m = match_modifier(rig, key, path_key);
        if (m >= 0)
            *slot = (long)rig->modifiers[m].slot;
    } else {
        long node = match_node(rig, key, path_key);
        if (node >= 0)
            *slot = (long)rig_node_slot(node, key->slot);
    }
    free(path_key);
    assert(*slot < 0 || (size_t)*slot < rig->slot_count);
    /* A key that sets an alias sets its target. */
    for (int hops = 0; *slot >= 0 && rig_slot_alias(&rig->slots[*slot]) >= 0 && hops < 64; hops++)
        *slot = rig_slot_alias(&rig->slots[*slot]);
    return 0;
}
