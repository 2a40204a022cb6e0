/*
 * hierarchy: the nodes a rig needs, walked out of the cache.
 *
 * From a figure (or a list of nodes) this adds every node below it,
 * following parent references from any file, the ancestors above it, the
 * derived nodes (`source`), and for a scene instance the whole scene with
 * its instanced descendants, stand-ins and followers. The result is a flat
 * array with parent links, in walk order; core/rig.c turns it into a rig.
 *
 * Every walk is iterative (a chain can be deeper than any stack) and linear
 * in the nodes it adds: nodes are found through hashes on (file key, node
 * id), (file key, name) and (source key, source id), never by scanning what
 * is added; each tree's root is kept by union-find, so a new parent link is
 * checked for a cycle without walking to the root; the checks that need
 * the whole tree (a child claimed by two parents, conform_target followers)
 * run once at the end over a pre-order numbering of the forest.
 *
 * The cache is read a file at a time, not a node at a time: the first node
 * needed from a file reads all of that file's nodes (one statement), and
 * the first children asked of a file read every parent reference into it
 * (one more), joined here through hashes. A node keeps only what the rig
 * takes of it, its channels sparse (the default ones are left out).
 */
#ifndef DSOND_HIERARCHY_H
#define DSOND_HIERARCHY_H

#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>

#include "blocks.h"
#include "cache.h"
#include "deadline.h"
#include "dson.h"
#include "err.h"
#include "limits.h"

/* A channel that is not all defaults (a channel left out is all zeros:
 * absent, its value the property's default). */
struct hierarchy_channel {
    int slot;
    struct dson_channel channel; /* raw is NULL */
};

/* What the rig takes of a node's definition. Texts, references and
 * channels live in the hierarchy's blocks (borrowed, never freed alone). */
struct hierarchy_def {
    const char *id;
    const char *name; /* falls back to id */
    const char *type;
    enum xform_order order;
    int inherits_scale;                       /* -1 when absent */
    long ordinal;                             /* position in its file */
    struct dson_ref parent_ref, source_ref;   /* all NULL when none */
    const struct hierarchy_channel *channels; /* by slot */
    size_t channel_count;
};

struct hierarchy_node {
    long long file_id;
    const char *path; /* the file's content path and key, shared by its nodes (owned by */
    const char *key;  /* the hierarchy's `files`) */
    struct hierarchy_def node;
    long parent;      /* index, or -1 */
    long first_child; /* index, or -1; children in walk order */
    long next_sibling;
    long last_child;
    bool output;
    unsigned visit;   /* epoch marker for traversals */
    long set;         /* union-find over the forest: towards the representative of its tree */
    long set_root;    /* at a representative: the root of the tree */
    size_t set_size;  /* at a representative: the nodes of the tree */
    bool root_listed; /* in `roots` */
    /* Scene instances: node.id is the instance id; the definition is kept
     * apart (its own namespace), or the instance stands in for it. */
    bool is_instance;
    bool stand_in;
    bool in_place;        /* parent_in_place */
    long follow;          /* conform_target: the target bone to take the transform of, or -1 */
    char *definition_uri; /* as resolved, encoded; NULL for definitions */
    char *definition_key;
    char *definition_id;
};

/* A scene file whose instances are in the hierarchy. */
struct hierarchy_scene {
    long long file_id;
    char *path;
    char *key;
};

/* Node indexes by two texts of the node (open addressing); the first node
 * stored for a pair is the one found. Slots keep the hash, so that a probe
 * reads the node (a cache miss) only when the hash matches. */
struct hierarchy_slot {
    unsigned long long hash;
    long node; /* -1 = empty */
};
struct hierarchy_index {
    struct hierarchy_slot *slots;
    size_t size; /* a power of two, or 0 */
    size_t count;
};

/* A file's path and key, once per file rather than once per node, and
 * once its nodes are read (has_rows) every node of it, found by id. */
struct hierarchy_file {
    long long file_id;
    char *path; /* NULL = empty slot */
    char *key;
    bool has_rows;
    struct hierarchy_def *rows; /* in node id order */
    size_t row_count;
    struct hierarchy_index by_id; /* rows by id (hierarchy_slot.node = row) */
};

/* Files by key (the key is the file's own text). */
struct hierarchy_key_slot {
    unsigned long long hash;
    const char *key; /* NULL = empty */
    long long file_id;
};

/* A node whose parent reference names a node of some file: a row of
 * cache_children, read for the whole file at once. */
struct hierarchy_referrer {
    const char *target_id;
    signed char by_name; /* the name scheme: 1, 0, or -1 until asked (group_schemes) */
    long long file_id;
    const char *path, *file_key; /* the referring node's file (the hierarchy's texts) */
    const char *path_key;        /* as the cache orders it */
    const char *node_id;
    long ordinal;      /* the referring node's position in its file, once group_sorted */
    long group_end;    /* at the first of a target's referrers: past its last */
    bool group_sorted; /* at the first: the group is in cache_children's order */
};

/* Every parent reference into the file `key`, grouped by target. */
struct hierarchy_referrers {
    char *key;
    struct hierarchy_referrer *items;
    size_t count;
    struct hierarchy_index groups; /* target_id → first of its group */
};

/* Checks left for the end of the walk (see hierarchy.c). */
struct hierarchy_claim {
    long child, parent; /* `child`'s parent reference names `parent`, but it hangs elsewhere */
};
struct hierarchy_conform {
    long follower, target;
};

struct hierarchy {
    struct cache *cache;
    const struct limits *limits;
    const struct deadline *deadline; /* may be NULL */
    struct hierarchy_node *nodes;
    size_t count, capacity;
    size_t expected_nodes;        /* room the next growth of `nodes` makes: the rows read so far */
    struct hierarchy_file *files; /* open addressing on file_id */
    size_t file_size, file_count;
    struct hierarchy_key_slot *file_keys; /* the same by key; file_key_size slots */
    size_t file_key_size;
    struct hierarchy_referrers *referrers; /* per file key, in the order first asked */
    size_t referrer_count;
    struct hierarchy_index referrers_by_key;    /* hierarchy_slot.node = index into referrers */
    const struct hierarchy_referrer **children; /* children_of's answer (reused) */
    size_t children_capacity;
    struct blocks blocks;           /* the nodes' texts and channels */
    struct hierarchy_index by_id;   /* (key, node.id) */
    struct hierarchy_index by_name; /* (key, node.name), once by_name_built */
    bool by_name_built;
    struct hierarchy_index by_source; /* (source key, source id), sources by id only */
    json_t *missing;                  /* URIs of parents not in the cache */
    json_t *missing_seen;             /* the same as an object's keys */
    struct hierarchy_claim *claims;
    size_t claim_count, claim_capacity;
    struct hierarchy_conform *conforms;
    size_t conform_count, conform_capacity;
    long *roots; /* the @selection roots */
    size_t root_count;
    const char *context_path;
    unsigned epoch;
    struct hierarchy_scene *scenes;
    size_t scene_count;
};

/*
 * Walks the cache for `figure` (may be NULL) and `nodes` (node_count URIs),
 * as a transform query describes them, into *out (zeroed first; release
 * with hierarchy_free even on failure). Nodes named by `nodes`, or every
 * node under `figure` when there are none, are marked `output`.
 * `deadline` (borrowed, may be NULL) is checked as the walk goes.
 * Errors: "invalid-uri", "file-not-found", "node-not-found",
 * "too-many-nodes", "parent-cycle", "reference-cycle" (extra "cycle"),
 * "unresolved-parent" (extra "missing"), ERR_UNAVAILABLE "query-timeout",
 * and the cache's.
 */
int hierarchy_build(struct cache *cache, const struct limits *limits,
                    const struct deadline *deadline, const char *figure, const char *const *nodes,
                    size_t node_count, struct hierarchy *out, struct err *err);

/* The node at (file key, id), or -1. */
long hierarchy_find(const struct hierarchy *h, const char *key, const char *id);

/* Releases everything of `h` and zeroes it. Accepts NULL. */
void hierarchy_free(struct hierarchy *h);

#endif
