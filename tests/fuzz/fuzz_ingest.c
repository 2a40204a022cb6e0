/*
 * fuzz_ingest: the streaming ingest against the whole-document path, on
 * arbitrary bodies (gzip, zlib or plain), up to the struct the cache is
 * given. The first input byte chooses the size of the pieces the body is
 * fed in (1 to 256 bytes). Both must accept and refuse the same bodies, for
 * the same code and field, and what they read must be the same: every
 * node (its fields, channels and other members as kept), modifier
 * definition (deltas and skin joints counted), formula, scene instance,
 * modifier and animation. Allowed differences, as the README says: a body
 * jansson's rewrite of stray commas accepted and the stream refuses
 * ("[,]"), and --max-parse-bytes, which bounds the whole tree in one and
 * each kept object in the other. Failures abort.
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "ingest.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static bool same_text(const char *a, const char *b)
{
    return (a == NULL && b == NULL) || (a != NULL && b != NULL && strcmp(a, b) == 0);
}

static void compare(const struct dson_file *a, const struct dson_file *b)
{
    if (a->node_count != b->node_count || a->modifier_def_count != b->modifier_def_count ||
        a->formula_count != b->formula_count || a->instance_count != b->instance_count ||
        a->modifier_count != b->modifier_count || a->animation_count != b->animation_count ||
        !same_text(a->file_version, b->file_version) || !same_text(a->asset_id, b->asset_id) ||
        !same_text(a->asset_type, b->asset_type))
        abort();
    for (size_t i = 0; i < a->node_count; i++) {
        const struct dson_node *x = &a->nodes[i], *y = &b->nodes[i];
        if (!same_text(x->id, y->id) || !same_text(x->name, y->name) ||
            !same_text(x->type, y->type) || !same_text(x->label, y->label) ||
            !same_text(x->parent, y->parent) || !same_text(x->source, y->source) ||
            !same_text(x->extra, y->extra) || x->order != y->order ||
            x->inherits_scale != y->inherits_scale)
            abort();
        for (int c = 0; c < DSON_SLOT_COUNT; c++)
            if (!same_text(x->channels[c].raw, y->channels[c].raw) ||
                x->channels[c].present != y->channels[c].present)
                abort();
    }
    for (size_t i = 0; i < a->modifier_def_count; i++) {
        const struct dson_modifier_def *x = &a->modifier_defs[i], *y = &b->modifier_defs[i];
        if (!same_text(x->id, y->id) || !same_text(x->parent, y->parent) ||
            !same_text(x->channel_id, y->channel_id) || !same_text(x->type, y->type) ||
            x->delta_count != y->delta_count || x->skin_count != y->skin_count ||
            x->formula_count != y->formula_count || !same_text(x->region, y->region) ||
            !same_text(x->group, y->group))
            abort();
    }
    for (size_t i = 0; i < a->formula_count; i++)
        if (!same_text(a->formulas[i].output, b->formulas[i].output) ||
            !same_text(a->formulas[i].operations, b->formulas[i].operations))
            abort();
    for (size_t i = 0; i < a->instance_count; i++)
        if (!same_text(a->instances[i].id, b->instances[i].id) ||
            !same_text(a->instances[i].url, b->instances[i].url) ||
            !same_text(a->instances[i].channels, b->instances[i].channels) ||
            !same_text(a->instances[i].preview, b->instances[i].preview))
            abort();
    for (size_t i = 0; i < a->modifier_count; i++)
        if (!same_text(a->modifiers[i].raw, b->modifiers[i].raw))
            abort();
    for (size_t i = 0; i < a->animation_count; i++)
        if (!same_text(a->animations[i].url, b->animations[i].url) ||
            !same_text(a->animations[i].keys, b->animations[i].keys))
            abort();
}

static bool is(const struct err *err, const char *code)
{
    return strcmp(err->code, code) == 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1)
        return 0;
    size_t piece = (size_t)data[0] + 1;
    const unsigned char *body = data + 1;
    size_t len = size - 1;
    struct limits limits = LIMITS_DEFAULT;
    limits.nodes_per_file = 1000;
    limits.json_depth = 64;
    limits.inflated_bytes = (size_t)1 << 20;
    const char *path = "/data/fuzz/Figure.dsf";

    struct err old_err, new_err;
    err_init(&old_err);
    err_init(&new_err);
    struct ingest_prepared *old = NULL, *now = NULL;
    int old_rc = ingest_prepare_dom(&limits, path, body, len, &old, &old_err);

    struct ingest_stream *s = NULL;
    int new_rc = ingest_stream_new(&limits, path, &s, &new_err);
    for (size_t at = 0; new_rc == 0 && at < len; at += piece)
        new_rc = ingest_stream_feed(s, body + at, len - at < piece ? len - at : piece, &new_err);
    if (new_rc == 0)
        new_rc = ingest_stream_finish(s, &now, &new_err);
    ingest_stream_free(s);

    bool lenient = is(&old_err, "parse-too-large") || is(&new_err, "parse-too-large");
    if (new_rc == 0 && old_rc != 0 && !lenient)
        abort();
    if (old_rc == 0 && new_rc != 0 && !lenient && !is(&new_err, "invalid-json"))
        abort();
    if (old_rc == 0 && new_rc == 0) {
        compare(ingest_prepared_doc(old), ingest_prepared_doc(now));
        if (!same_text(ingest_prepared_path(old), ingest_prepared_path(now)))
            abort();
    }
    /* Both refused: for the same reason, unless one is a syntax error the
     * other found elsewhere first (two faults in one text). */
    if (old_rc != 0 && new_rc != 0 && !lenient && !is(&old_err, "invalid-json") &&
        !is(&new_err, "invalid-json") &&
        (strcmp(old_err.code, new_err.code) != 0 || strcmp(old_err.field, new_err.field) != 0))
        abort();
    ingest_prepared_free(old);
    ingest_prepared_free(now);
    err_free(&old_err);
    err_free(&new_err);
    return 0;
}
