/*
 * dson: a DSON document (a .dsf or .duf file) read into plain structs.
 *
 * What is read: node_library (every field of a node that the DSON spec
 * defines, with the spec's defaults; each transform channel found by its id
 * (x/y/z) in any order and kept verbatim too, so that nothing a later
 * feature needs is lost), modifier_library (ids, parents, the one channel,
 * region and group; morph deltas and skin weights are counted, not kept),
 * the formulas of nodes and modifiers (checked by formula_parse, their
 * operations kept as written), and the scene (node instances, modifier
 * instances, animations). Validation is complete before anything is stored:
 * a document either parses and resolves whole or is rejected with the JSON
 * pointer of the offending field.
 */
#ifndef DSOND_DSON_H
#define DSOND_DSON_H

#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>

#include "err.h"
#include "formula.h"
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

/* Slot of (property, axis); axis 0..2 is x..z and is ignored for general_scale.
 * Inline: the transform pass reads 16 slots a node. */
static inline int dson_slot(enum dson_property property, int axis)
{
    return property == DSON_GENERAL_SCALE ? 18 : (int)property * 3 + axis;
}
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

/* The doubles first and the flags together: 19 of these are in every node
 * a query loads, so 48 bytes rather than 72 is a third less memory to touch. */
struct dson_channel {
    double value;
    double current_value;
    double min, max;
    char *raw;    /* the channel object as compact JSON, or NULL */
    bool present; /* the file has this channel */
    bool has_value;
    bool has_current_value;
    bool has_min, has_max;
    bool clamped;
    bool locked;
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
    char *name;             /* falls back to id */
    char *type;             /* defaults to "node" */
    char *label;            /* NULL when absent */
    char *source;           /* URI as written, NULL when absent */
    char *parent;           /* URI as written, NULL when absent */
    enum xform_order order; /* rotation_order, default XYZ */
    int inherits_scale;     /* -1 when absent, else 0 or 1 */
    struct dson_channel channels[DSON_SLOT_COUNT];
    char *extra;                /* the node's other members as a JSON object text, or NULL */
    long ordinal;               /* index in node_library */
    struct dson_ref parent_ref; /* filled by dson_resolve_refs; all NULL for roots */
    struct dson_ref source_ref; /* filled by dson_resolve_refs when source names a node */
    /* > 0 when the channels' raw and extra were moved to the file's spill
     * (read them with dson_node_texts): record offset and length */
    long long spilled_at;
    size_t spilled_len;
};

/* One entry of scene.animations: a channel URI and its keys. */
struct dson_animation {
    char *url;  /* as written, e.g. name://@selection/l_hand:?rotation/x/value */
    char *keys; /* the keys array as compact JSON (validated by anim_parse_keys) */
};

/* One entry of scene.nodes: an instance of a node definition. */
struct dson_instance {
    char *id;   /* instance id (its own namespace) */
    char *name; /* NULL when not overridden */
    char *label;
    char *url;               /* the definition, as written */
    struct dson_ref url_ref; /* resolved key of the definition; all NULL when unusable */
    char *parent;            /* as written (parent or parent_in_place), NULL for a root */
    char *parent_id;         /* decoded instance id of the parent in this scene */
    bool parent_in_place;
    char *conform_target; /* as written, NULL when none */
    char *rotation_order; /* override, NULL when none (validated) */
    int inherits_scale;   /* override: -1 none, 0, 1 */
    char *preview;        /* the preview object as JSON, NULL when none */
    char *type;           /* preview.type when a string (what the scene says it is), or NULL */
    char *channels;       /* normalised overrides {"rotation":{"x":{...}}}, NULL when none */
};

/* One entry of scene.modifiers, kept for formulas. */
struct dson_modifier {
    char *id;
    char *url;    /* NULL when absent */
    char *parent; /* NULL when absent */
    bool has_value;
    double value; /* channel current_value, else value */
    char *raw;    /* the entry verbatim */
};

/* A modifier_library entry: a morph, a skin binding or a pure dial. */
struct dson_modifier_def {
    char *id;
    char *name;   /* falls back to id */
    char *label;  /* NULL when absent */
    char *parent; /* URI as written, NULL when absent */
    /* Filled by dson_resolve_refs: the file the parent names (this file for
     * "#id" and when there is no parent) and the id, NULL without a parent.
     * The id may name a geometry or another non-node asset. */
    struct dson_ref parent_ref;
    char *channel_id; /* channel.id, NULL when there is no channel */
    char *type;       /* channel.type: float (default), int, bool, alias, or as written */
    bool has_value;
    double value; /* for bool channels, true and false read as 1 and 0 */
    bool has_current_value;
    double current_value;
    bool has_min, has_max;
    double min, max;
    bool clamped;
    bool locked;
    char *target_channel;      /* an alias's channel.target_channel as written, else NULL */
    struct formula_url target; /* target_channel parsed by dson_resolve_refs; all NULL
                                  (slot FORMULA_PROPERTY_OTHER) otherwise */
    char *region;              /* NULL when absent */
    char *group;               /* NULL when absent */
    long long delta_count;     /* morph.deltas.count, else the length of morph.deltas.values */
    long long skin_count;      /* the length of skin.joints */
    size_t formula_count;      /* entries of its formulas array */
    long ordinal;              /* index in modifier_library */
};

enum dson_owner_kind { DSON_OWNER_NODE = 0, DSON_OWNER_MODIFIER };

/*
 * One formula of a node_library or modifier_library entry. dson_parse keeps
 * the object as written; dson_resolve_refs parses it (URLs are relative to
 * the file) and fills output, operations and formula, dropping the object.
 */
struct dson_formula {
    enum dson_owner_kind owner_kind;
    char *owner_id;         /* the node's or the modifier's id */
    size_t owner_index;     /* index in nodes or modifier_defs */
    size_t index;           /* index in the owner's formulas array */
    json_t *object;         /* owned reference until parsed, then NULL */
    char *output;           /* output as written (after parsing) */
    char *operations;       /* the operations array as compact JSON (after parsing) */
    struct formula formula; /* parsed (after parsing) */
};

struct spill;

struct dson_file {
    struct dson_modifier_def *modifier_defs;
    size_t modifier_def_count;
    struct dson_formula *formulas; /* node formulas in node order, then modifier formulas */
    size_t formula_count;
    struct dson_modifier *modifiers;
    size_t modifier_count;
    struct dson_instance *instances;
    size_t instance_count;
    struct dson_animation *animations;
    size_t animation_count;
    char *file_version;
    char *asset_id;   /* asset_info.id as written (percent-encoded), or NULL */
    char *asset_type; /* asset_info.type, or NULL */
    struct dson_node *nodes;
    size_t node_count;
    struct spill *spill; /* nodes' texts past limits->hold_bytes, or NULL */
};

/* A node's texts, wherever they are: its channels' raw JSON (NULL where
 * absent) and its extra members. */
struct dson_node_texts {
    const char *raw[DSON_SLOT_COUNT];
    const char *extra;
    char *buffer; /* owned: the record read back from the spill, or NULL */
};

/*
 * The texts of `node` (of `file`; both borrowed): pointers into the node
 * when it holds them, else into out->buffer, read back from the spill.
 * Release with dson_node_texts_free. Returns 0, or -1 with ERR_INTERNAL
 * ("out-of-memory", "spill-failed").
 */
int dson_node_texts(const struct dson_file *file, const struct dson_node *node,
                    struct dson_node_texts *out, struct err *err);
/* Accepts a zeroed or already freed one. */
void dson_node_texts_free(struct dson_node_texts *texts);

/*
 * Reads `root` (borrowed) into `out` (zeroed first; release with
 * dson_file_free even on failure). Errors, all with field = JSON pointer:
 *   ERR_UNAVAILABLE "draining"              the process is stopping (stop.h); no field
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
 *   ERR_UNPROCESSABLE "modifier-missing-id" a modifier_library entry without a non-empty
 *                                           string id
 *   ERR_UNPROCESSABLE "duplicate-modifier-id" two modifier_library entries with one id
 *   ERR_TOO_LARGE     "too-many-nodes"      more than limits->nodes_per_file entries in
 *                                           node_library, modifier_library or a scene list
 *   ERR_TOO_LARGE     "too-many-formulas"   more than limits->formulas_per_file formulas
 *                                           (field: the formulas array that goes past it)
 *   ERR_INTERNAL
 * Formulas are checked by dson_resolve_refs, which needs the file's path.
 */
int dson_parse(json_t *root, const struct limits *limits, struct dson_file *out, struct err *err);

/*
 * Resolves every node's parent and source against the file's own content
 * path `file_path` (normalised): "#id" and "/same/path#id" name this file,
 * other paths are normalised (relative ones against this file's folder);
 * the name scheme ("name:/path#Name") names a node by name, then by id.
 * Checks that same-file parents exist and form no cycle, and that scene
 * instances (by their "#id" parent and conform_target) do not loop either;
 * references to ids that are no instance of the scene are left alone, as a
 * query leaves them. A source that does
 * not name a node (no '#', or the name scheme) is kept as written, unresolved.
 * Modifier parents resolve the same way (an absent one names this file,
 * id NULL; "#geometry" need not be a node); alias targets are parsed with
 * formula_url_parse and every formula with formula_parse, against the same
 * path. Errors (field = JSON pointer of the reference):
 *   ERR_UNPROCESSABLE "unknown-parent"   "#id" parent that is not a node of this file
 *   ERR_UNPROCESSABLE "parent-cycle"     node parents, or scene instance parents, that
 *                                        loop (detail lists the cycle; field: the
 *                                        parent or parent_in_place of one on it)
 *   ERR_UNPROCESSABLE "conform-cycle"    a scene instance whose conform_target is itself
 *                                        or one of its own descendants, or instances
 *                                        whose conform_targets follow each other round
 *                                        (field: the conform_target of one of them)
 *   ERR_UNPROCESSABLE "invalid-reference" a node or modifier parent that cannot name
 *                                        an asset
 *   ERR_UNPROCESSABLE "invalid-formula-url" an alias target_channel that does not parse
 *   ERR_UNPROCESSABLE formula_parse's codes, field = the formula's pointer
 *                                        ("/modifier_library/4/formulas/0/operations/2")
 *   ERR_INVALID       "path-escape" / "invalid-path" from uri_normalize_path
 *   ERR_INVALID       "invalid-utf8"     a parent, source, instance url or parent, alias
 *                                        target or formula url whose path or id is not
 *                                        UTF-8 once percent-decoded ("#bone%ff"); ids
 *                                        as written are JSON strings, UTF-8 already
 *   ERR_UNPROCESSABLE "path-too-long"   a reference whose path is past
 *                                        LIMIT_CONTENT_PATH_BYTES
 */
int dson_resolve_refs(struct dson_file *file, const char *file_path, struct err *err);

/* The references of a document to a file, for dson_each_ref_key. */
enum dson_ref_field {
    DSON_REF_NODE_PARENT = 1u << 0,     /* nodes[].parent_ref */
    DSON_REF_NODE_SOURCE = 1u << 1,     /* nodes[].source_ref */
    DSON_REF_MODIFIER_PARENT = 1u << 2, /* modifier_defs[].parent_ref */
    DSON_REF_FORMULA_OUTPUT = 1u << 3,  /* formulas[].formula.output */
    DSON_REF_INSTANCE_URL = 1u << 4     /* instances[].url_ref */
};

/*
 * Hands `each` the file key (lower case, as dson_ref.key) of every reference
 * of `doc` in `fields` (enum dson_ref_field values or-ed) that names a
 * file: node by node its parent then its source, then the modifiers', the
 * formulas', the instances'. The one walk of what a file points at, for
 * the sets that need it (the files whose rigs a store touches, whether an
 * ingest must look for missing targets), so that they cannot drift apart.
 * Stops at the first call that returns true and returns true; false when
 * none did. Keys are borrowed from `doc` for the call.
 */
bool dson_each_ref_key(const struct dson_file *doc, unsigned fields,
                       bool (*each)(void *context, const char *key), void *context);

/* Index of the node with `id`, or -1. */
long dson_find_node(const struct dson_file *file, const char *id);

/* Releases a node's members and zeroes it. Accepts NULL. */
void dson_node_free(struct dson_node *node);
/* Releases a ref's members and zeroes it. Accepts NULL. */
void dson_ref_free(struct dson_ref *ref);
/* Release the members of one animation / instance and zero it. Accept NULL. */
void dson_animation_free(struct dson_animation *animation);
void dson_instance_free(struct dson_instance *instance);
/* Release the members of one modifier instance / definition / formula and
 * zero it. Accept NULL. */
void dson_modifier_free(struct dson_modifier *modifier);
void dson_modifier_def_free(struct dson_modifier_def *modifier);
void dson_formula_free(struct dson_formula *formula);

/* Index of the modifier_library entry with `id`, or -1. */
long dson_find_modifier_def(const struct dson_file *file, const char *id);

/* Releases everything of `file` and zeroes it. Accepts NULL. */
void dson_file_free(struct dson_file *file);

/*
 * dson_parse for a document that arrives in pieces (see jstream.h), so that
 * node_library and modifier_library entries are read, and their JSON freed,
 * one at a time; only the structs dson_parse fills are held. The caller
 * hands over what dson_parse would read from a top-level object:
 *   dson_stream_member       a top-level member kept whole (file_version,
 *                            asset_info, scene pruned to nodes, modifiers
 *                            and animations, a *_library that is not an
 *                            array), or a placeholder (json_null()) for a
 *                            member that was skipped; `value` is stolen
 *   dson_stream_library      node_library or modifier_library is an array
 *                            whose entries follow one by one
 *   dson_stream_node         one node_library entry (stolen)
 *   dson_stream_modifier_def one modifier_library entry (stolen) without
 *                            its morph and skin members, and what
 *                            dson_parse would count of them: morph.deltas
 *                            .count (when a non-negative integer), else the
 *                            length of morph.deltas.values; the length of
 *                            skin.joints (0 when a shape does not match)
 *   dson_stream_finish       the top level has ended: dson_parse's checks
 *                            in dson_parse's order, so that a document is
 *                            refused for the same reason (and field) either
 *                            way; on success *out gets the file (release
 *                            with dson_file_free)
 * Entry errors are kept until finish, as dson_parse reports a missing
 * file_version before a bad node; past nodes_per_file or a refused entry,
 * entries are only counted. The calls before finish return -1 only when
 * out of memory (ERR_INTERNAL). Errors of finish: dson_parse's.
 * A top level that is not an object is dson_parse's to refuse.
 */
struct dson_stream;
/* NULL when out of memory; `limits` is borrowed. */
struct dson_stream *dson_stream_new(const struct limits *limits);
int dson_stream_member(struct dson_stream *stream, const char *key, json_t *value, struct err *err);
int dson_stream_library(struct dson_stream *stream, const char *key, struct err *err);
int dson_stream_node(struct dson_stream *stream, json_t *entry, struct err *err);
int dson_stream_modifier_def(struct dson_stream *stream, json_t *entry, long long delta_count,
                             long long skin_count, struct err *err);
int dson_stream_finish(struct dson_stream *stream, struct dson_file *out, struct err *err);
/* Accepts NULL. */
void dson_stream_free(struct dson_stream *stream);

#endif
