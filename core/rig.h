/*
 * rig: a figure (or scene, or set of nodes) compiled from the cache into an
 * immutable structure that transform queries evaluate without SQL.
 *
 * A rig holds its nodes parent-first, every channel as a numbered value
 * slot (19 per node, then one per modifier copy), the formulas that drive
 * those slots as small programs over slot numbers, and the order in which
 * to run them. Everything is read in one read transaction, so a rig is one
 * version of the cache even while writers commit. Once built it is never
 * changed: many queries share it at once (see rig_cache.h).
 *
 * Modifiers belong to the figure whose hierarchy holds the node their
 * parent names; each figure of the rig (two instances of one figure in a
 * scene, say) has its own copy of them and so its own dial values.
 */
#ifndef DSOND_RIG_H
#define DSOND_RIG_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "blocks.h"
#include "cache.h"
#include "deadline.h"
#include "dson.h"
#include "err.h"
#include "formula.h"
#include "limits.h"
#include "xform.h"

/* What a query asks for, which decides the hierarchy it needs. */
struct rig_spec {
    const char *figure;       /* node URI, or NULL */
    const char *const *nodes; /* node URIs (may be NULL when node_count is 0) */
    size_t node_count;
};

/* A node of a rig. Its texts (id to head) live in rig->texts. */
struct rig_node {
    const char *path; /* content path of the node's file (scene instances: the scene's), */
    const char *key;  /* and uri_path_key(path): one copy per file, in rig->file_texts */
    char *id;         /* node id (instances: the instance id) */
    char *name;
    char *type;
    char *uri;        /* uri_for_node(path, id) */
    long parent;      /* index (< own), or -1 */
    long first_child; /* index, or -1; then next_sibling: children in walk order */
    long next_sibling;
    long pre, last; /* pre-order number, and the last one of its subtree: node x is
                       under-or-at n exactly when n.pre <= x.pre <= n.last */
    long depth;     /* 0 for a root */
    long follow;    /* conform_target: index of the node whose transform it takes, or -1 */
    long figure;    /* index of the figure it belongs to (nearest figure-typed ancestor
                       or itself, else its root): the scope of its modifiers */
    bool in_place;  /* parent_in_place */
    bool output;    /* answered */
    bool evaluated; /* needed by an answered node (itself, an ancestor, a followed bone) */
    bool is_instance;
    bool stand_in;
    bool inherits_scale; /* effective */
    enum xform_order order;
    int32_t orientation;  /* 1 + its index in rig->orientations, or 0: none kept */
    char *definition_uri; /* instances: the definition, encoded; NULL for definitions */
    char *definition_key; /* instances: the definition's file key and id; NULL otherwise */
    char *definition_id;
    char *source_key; /* `source` by id: the node it is derived from; NULL otherwise */
    char *source_id;
    char *head; /* "uri":..,"id":..,"name":..,"type":..,"parent":.. as JSON text,
                   escaped once here rather than in every answer; NULL for a
                   node that is not answered, or when a text is not UTF-8 (the
                   answer escapes it itself) */
    size_t head_len;
};

/* An evaluated node's orientation matrix (xform_euler, XYZ) at the angles
 * its channels hold before any request: most joints of a real figure are
 * oriented and few queries change that, so the three sines and cosines are
 * taken once here rather than in every query. */
struct rig_orientation {
    double degrees[3];
    double matrix[9];
};

struct rig_modifier {
    char *uri; /* its definition: uri_for_node(path, id) */
    char *key; /* its file's key */
    char *id;
    char *name;
    long figure; /* the rig node (a figure) this copy belongs to */
    size_t slot;
};

/* A channel slot: what the files say of its limits. Its value before the
 * pose and the request is rig->base_values[slot]. All zeros is a slot
 * without limits, flags or alias, which is what most node channels are:
 * the slots are calloc'd and such ones never written, so that the pages
 * of a rig of plain bones are never touched. */
struct rig_slot {
    double min, max;
    bool has_min, has_max;
    bool clamped;
    bool boolean;        /* a bool channel: 0 or 1 */
    bool integer;        /* an int channel: whole numbers */
    long alias_plus_one; /* an alias reads and sets slot alias_plus_one - 1 instead; 0: none */
};

/* The slot `slot` reads and sets instead, or -1. */
static inline long rig_slot_alias(const struct rig_slot *slot)
{
    return slot->alias_plus_one - 1;
}

/* A formula as a program over slots: its operations are
 * rig->ops[first_op ..] and the slots its inputs read rig->inputs[first_input ..]
 * (pools, so that 20,000 formulas are a few allocations, not 60,000). */
struct rig_formula {
    size_t output; /* slot */
    enum formula_stage stage;
    size_t first_op, op_count;
    size_t first_input, input_count;
};

/* Formulas [first, first + count) all drive `slot`; steps run in order. */
struct rig_step {
    size_t slot;
    size_t first;
    size_t count;
};

struct rig_file {
    char *uri;
    char *key;
    char sha256[65];
    long long generation;
};

/* Sorted (text, id) → index lists for channel keys (see keys.h). */
struct rig_text_entry {
    const char *text;
    const char *id; /* of a (file key, id) pair; NULL when `text` is alone */
    long index;
};
struct rig_text_index {
    struct rig_text_entry *entries;
    size_t count;
};

struct rig {
    struct rig_node *nodes; /* parent-first */
    size_t node_count;
    struct blocks texts; /* the nodes' texts */
    char **file_texts;   /* the paths and keys nodes point to, one per file (owned) */
    size_t file_text_count;
    struct rig_modifier *modifiers;
    size_t modifier_count;
    struct rig_slot *slots; /* node i's slot s is i * DSON_SLOT_COUNT + s; then modifiers */
    size_t slot_count;
    double *base_values;          /* slots[s].base, as one array to copy */
    double *held_values[2];       /* the same held to limits: [0] clamp off, [1] clamp on;
                                     base_values itself when holding changes nothing */
    struct rig_formula *formulas; /* grouped by output slot, in step order */
    size_t formula_count;
    struct formula_op *ops; /* every formula's operations; spline knots in `knots` */
    size_t op_count;
    size_t *inputs; /* every formula's input slots */
    size_t input_count;
    double *knots;
    size_t knot_count;
    struct rig_step *transform_steps; /* what the evaluated nodes' transforms depend on */
    size_t transform_step_count;
    struct rig_step *all_steps; /* every formula (for include=values) */
    size_t all_step_count;
    long *evaluated; /* indexes of the evaluated nodes, ascending */
    size_t evaluated_count;
    struct rig_orientation *orientations; /* of the evaluated nodes with one; a rig_node's
                                             `orientation` names its entry */
    size_t orientation_count;
    bool any_in_place;
    long *roots; /* the @selection roots, first = the figure */
    size_t root_count;
    const char *context_path; /* the first root's file path (borrowed from nodes) */
    struct rig_file *files;   /* every file the rig was built from, first needed first */
    size_t file_count;
    unsigned char files_digest[32]; /* SHA-256 of each file's URI, content hash and
                                       generation, in that order: what an answer's tag
                                       says of where it came from, hashed once */
    char **unresolved;              /* stand-ins' definitions and formula inputs not in the
                                       cache, as URIs */
    size_t unresolved_count;
    char **cycle_outputs; /* outputs of formulas on a cycle (they contribute nothing) */
    size_t cycle_count;
    char **depends; /* sorted path keys whose writes make the rig stale */
    size_t depend_count;
    /* channel-key indexes over nodes */
    struct rig_text_index by_id, by_definition, by_name, by_source, by_definition_ref, by_file_id;
    /* and over modifiers: (key, id), id, name */
    struct rig_text_index modifier_by_file_id, modifier_by_id, modifier_by_name;
    size_t bytes; /* memory held, roughly */
};

/*
 * Compiles the rig `spec` asks for from `cache` (one read transaction;
 * files that a content root can supply are ingested on demand, then the
 * compile starts again on the new version). *out is new (rig_free).
 * `deadline` (borrowed, may be NULL) is checked all along: the walk and
 * the compile are linear in the rig's nodes, modifiers and formulas, and
 * give up once it passes.
 * Errors: those query_transforms lists for locating nodes and walking
 * parents ("invalid-uri", "file-not-found", "node-not-found",
 * "unresolved-parent" with extra "missing", "reference-cycle",
 * "too-many-nodes", "parent-cycle"), ERR_UNAVAILABLE "query-timeout",
 * and the cache's.
 */
int rig_compile(struct cache *cache, const struct limits *limits, const struct deadline *deadline,
                const struct rig_spec *spec, struct rig **out, struct err *err);

/* `v` held to the slot's limits when it is clamped and `clamp` is on,
 * then made 0/1 for a bool channel, whole for an int one. */
double rig_slot_hold(const struct rig_slot *slot, double v, bool clamp);

/* What slot `slot` is, as "URI?property" ("...#l_forearm?rotation/y",
 * "...Morphs.dsf#LongArms?value"), into `buffer` (truncated to `size`). */
void rig_slot_label(const struct rig *rig, size_t slot, char *buffer, size_t size);

/* Releases everything of `rig`. Accepts NULL. */
void rig_free(struct rig *rig);

/* Slot of node `node`'s channel `slot`. */
static inline size_t rig_node_slot(long node, int slot)
{
    return (size_t)node * DSON_SLOT_COUNT + (size_t)slot;
}

#endif
