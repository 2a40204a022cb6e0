/*
 * dson: a DSON document (a .dsf or .duf file) read into plain structs.
 *
 * Everything of a node that the DSON spec defines is read with the spec's
 * defaults; each transform channel is found by its id (x/y/z) in any order
 * and is kept verbatim too, so that nothing a later feature needs is lost.
 * Validation is complete before anything is stored: a document either
 * parses whole or is rejected with the JSON pointer of the offending field.
 */
#ifndef DSOND_DSON_H
#define DSOND_DSON_H

#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>

#include "err.h"
#include "limits.h"
#include "xform.h"

enum dson_property {
    DSON_CENTER_POINT = 0,
    DSON_END_POINT,
    DSON_ORIENTATION,
    DSON_ROTATION,
    DSON_TRANSLATION,
    DSON_SCALE,
    DSON_GENERAL_SCALE,
    DSON_PROPERTY_COUNT
};

/* Six three-axis properties and general_scale: 19 channel slots per node. */
#define DSON_SLOT_COUNT 19

/* Slot of (property, axis); axis 0..2 is x..z and is ignored for general_scale. */
int dson_slot(enum dson_property property, int axis);
/* Property and axis of a slot. */
enum dson_property dson_slot_property(int slot);
int dson_slot_axis(int slot);
/* "center_point", ..., "general_scale". Never NULL. */
const char *dson_property_name(enum dson_property property);
/* "x", "y", "z", or "general" for general_scale. Never NULL. */
const char *dson_slot_axis_name(int slot);
/* Parses a property name; returns 0 or -1. */
int dson_property_parse(const char *name, enum dson_property *out);
/* The spec's default value: 1 for scale and general_scale, else 0. */
double dson_property_default(enum dson_property property);

struct dson_channel {
    bool present;           /* the file has this channel */
    bool has_value;
    double value;
    bool has_current_value;
    double current_value;
    bool has_min, has_max;
    double min, max;
    bool clamped;
    bool locked;
    char *raw;              /* the channel object as compact JSON, or NULL */
};

/* Whether a node of `type` under a parent of `parent_type` inherits scale
 * when it does not say (the spec: yes, unless a bone under a bone). */
bool dson_default_inherits_scale(const char *type, const char *parent_type);

/* current_value when present, else value, else the property's default. */
double dson_channel_base(const struct dson_channel *channel, enum dson_property property);

/* A reference to a node, resolved to a cache key: never NULL members when set. */
struct dson_ref {
    char *path;   /* normalised, decoded content path of the target file */
    char *key;    /* its lookup key (lower case) */
    char *id;     /* decoded node id in that file (a name when by_name) */
    bool by_name; /* the name scheme: match names first, then ids */
};

struct dson_node {
    char *id;
    char *name;              /* falls back to id */
    char *type;              /* defaults to "node" */
    char *label;             /* NULL when absent */
    char *source;            /* URI as written, NULL when absent */
    char *parent;            /* URI as written, NULL when absent */
    enum xform_order order;  /* rotation_order, default XYZ */
    int inherits_scale;      /* -1 when absent, else 0 or 1 */
    struct dson_channel channels[DSON_SLOT_COUNT];
    char *extra;             /* the node's other members as a JSON object text, or NULL */
    long ordinal;            /* index in node_library */
    struct dson_ref parent_ref; /* filled by dson_resolve_refs; all NULL for roots */
    struct dson_ref source_ref; /* filled by dson_resolve_refs when source names a node */
};

/* One entry of scene.animations: a channel URI and its keys. */
struct dson_animation {
    char *url;   /* as written, e.g. name://@selection/l_hand:?rotation/x/value */
    char *keys;  /* the keys array as compact JSON (validated by anim_parse_keys) */
};

/* One entry of scene.nodes: an instance of a node definition. */
struct dson_instance {
    char *id;               /* instance id (its own namespace) */
    char *name;             /* NULL when not overridden */
    char *label;
    char *url;              /* the definition, as written */
    struct dson_ref url_ref;/* resolved key of the definition; all NULL when unusable */
    char *parent;           /* as written (parent or parent_in_place), NULL for a root */
    char *parent_id;        /* decoded instance id of the parent in this scene */
    bool parent_in_place;
    char *conform_target;   /* as written, NULL when none */
    char *rotation_order;   /* override, NULL when none (validated) */
    int inherits_scale;     /* override: -1 none, 0, 1 */
    char *preview;          /* the preview object as JSON, NULL when none */
    char *channels;         /* normalised overrides {"rotation":{"x":{...}}}, NULL when none */
};

/* One entry of scene.modifiers, kept for formulas. */
struct dson_modifier {
    char *id;
    char *url;     /* NULL when absent */
    char *parent;  /* NULL when absent */
    bool has_value;
    double value;  /* channel current_value, else value */
    char *raw;     /* the entry verbatim */
};

struct dson_file {
    struct dson_modifier *modifiers;
    size_t modifier_count;
    struct dson_instance *instances;
    size_t instance_count;
    struct dson_animation *animations;
    size_t animation_count;
    char *file_version;
    char *asset_id;     /* asset_info.id as written (percent-encoded), or NULL */
    char *asset_type;   /* asset_info.type, or NULL */
    struct dson_node *nodes;
    size_t node_count;
};

/*
 * Reads `root` (borrowed) into `out` (zeroed first; release with
 * dson_file_free even on failure). Errors, all with field = JSON pointer:
 *   ERR_UNPROCESSABLE "not-dson"            not an object, no file_version/asset_info,
 *                                           or neither a *_library nor a scene
 *   ERR_UNPROCESSABLE "invalid-field-type"  a field of the wrong JSON type
 *   ERR_UNPROCESSABLE "node-missing-id"     a node without a non-empty string id
 *   ERR_UNPROCESSABLE "duplicate-node-id"   two nodes with one id
 *   ERR_UNPROCESSABLE "unknown-rotation-order"
 *   ERR_UNPROCESSABLE "invalid-channel"     a transform channel whose id is not x/y/z,
 *                                           or given twice
 *   ERR_UNPROCESSABLE "invalid-instance"    a scene.nodes entry without id or url, or
 *                                           with an id used twice, or a bad override
 *   ERR_UNPROCESSABLE "invalid-animation"   a scene.animations entry without a string
 *                                           url or with keys anim_parse_keys refuses
 *   ERR_TOO_LARGE     "too-many-nodes"      more than limits->nodes_per_file
 *   ERR_INTERNAL
 */
int dson_parse(json_t *root, const struct limits *limits, struct dson_file *out, struct err *err);

/*
 * Resolves every node's parent and source against the file's own content
 * path `file_path` (normalised): "#id" and "/same/path#id" name this file,
 * other paths are normalised (relative ones against this file's folder);
 * the name scheme ("name:/path#Name") names a node by name, then by id.
 * Checks that same-file parents exist and form no cycle. A source that does
 * not name a node (no '#', or the name scheme) is kept as written, unresolved.
 * Errors (field = JSON pointer of the reference):
 *   ERR_UNPROCESSABLE "unknown-parent"   "#id" parent that is not a node of this file
 *   ERR_UNPROCESSABLE "parent-cycle"     (detail lists the cycle)
 *   ERR_UNPROCESSABLE "invalid-reference" a parent that cannot name a node
 *   ERR_INVALID       "path-escape" / "invalid-path" from uri_normalize_path
 */
int dson_resolve_refs(struct dson_file *file, const char *file_path, struct err *err);

/* Index of the node with `id`, or -1. */
long dson_find_node(const struct dson_file *file, const char *id);

/* Releases a node's members and zeroes it. Accepts NULL. */
void dson_node_free(struct dson_node *node);
/* Releases a ref's members and zeroes it. Accepts NULL. */
void dson_ref_free(struct dson_ref *ref);
/* Release the members of one animation / instance and zero it. Accept NULL. */
void dson_animation_free(struct dson_animation *animation);
void dson_instance_free(struct dson_instance *instance);

/* Releases everything of `file` and zeroes it. Accepts NULL. */
void dson_file_free(struct dson_file *file);

#endif
