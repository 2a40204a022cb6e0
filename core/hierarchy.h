/*
 * hierarchy: the nodes a rig needs, walked out of the cache.
 *
 * From a figure (or a list of nodes) this loads every node below it,
 * following parent references from any file, the ancestors above it, the
 * derived nodes (`source`), and for a scene instance the whole scene with
 * its instanced descendants, stand-ins and followers. The result is a flat
 * array with parent links, in load order; core/rig.c turns it into a rig.
 * Nodes are found through a small hash on (file key, node id), so cross-file
 * hierarchies and cycles are found without quadratic scans.
 */
#ifndef DSOND_HIERARCHY_H
#define DSOND_HIERARCHY_H

#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>

#include "cache.h"
#include "dson.h"
#include "err.h"
#include "limits.h"

struct hierarchy_node {
    long long file_id;
    char *path;
    char *key;
    struct dson_node node;
    long parent;        /* index, or -1 */
    long first_child;   /* index, or -1; children in load order */
    long next_sibling;
    long last_child;
    bool output;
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

/* A scene file whose instances are in the hierarchy. */
struct hierarchy_scene {
    long long file_id;
    char *path;
};

struct hierarchy {
    struct cache *cache;
    const struct limits *limits;
    struct hierarchy_node *nodes;
    size_t count, capacity;
    long *table;        /* open addressing, -1 = empty */
    size_t table_size;
    json_t *missing;    /* URIs of parents not in the cache */
    long *roots;        /* the @selection roots */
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
 * Errors: "invalid-uri", "file-not-found", "node-not-found",
 * "too-many-nodes", "parent-cycle", "reference-cycle" (extra "cycle"),
 * "unresolved-parent" (extra "missing"), and the cache's.
 */
int hierarchy_build(struct cache *cache, const struct limits *limits, const char *figure,
                    const char *const *nodes, size_t node_count, struct hierarchy *out,
                    struct err *err);

/* The node at (file key, id), or -1. */
long hierarchy_find(const struct hierarchy *h, const char *key, const char *id);

/* Releases everything of `h` and zeroes it. Accepts NULL. */
void hierarchy_free(struct hierarchy *h);

#endif
