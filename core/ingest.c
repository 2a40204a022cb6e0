/*
 * ingest: decode -> parse -> validate -> resolve -> store, in that order,
 * so that nothing reaches the cache before the whole document is known good.
 */
#include "ingest.h"

#define ZLIB_CONST
#include <errno.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <zlib.h>

#include "decode.h"
#include "dson.h"
#include "jstream.h"
#include "sha256.h"
#include "stop.h"
#include "uri.h"

static const char *status_name(enum cache_store_status status)
{
    switch (status) {
    case CACHE_CREATED:
        return "created";
    case CACHE_REPLACED:
        return "replaced";
    default:
        return "unchanged";
    }
}

json_t *ingest_ref_json(const struct cache_ref *ref)
{
    char *from = uri_for_node(ref->from_path, ref->from_id);
    char *target = uri_for_node(ref->target_path, ref->target_id);
    json_t *entry = json_pack("{s:s?, s:s, s:s, s:s?}", "from", from, "field", ref->field, "target",
                              ref->target, "target_uri", target);
    free(from);
    free(target);
    return entry;
}

int ingest_unresolved_json(struct cache *cache, long long file_id, json_t **out, int *truncated,
                           struct err *err)
{
    struct cache_ref *refs = NULL;
    size_t count = 0;
    json_t *list = NULL;
    int rc = -1;
    if (cache_unresolved(cache, file_id, 0, INGEST_UNRESOLVED_LISTED + 1, &refs, &count, err) != 0)
        return -1;
    list = json_array();
    if (list == NULL) {
        err_nomem(err);
        goto out;
    }
    for (size_t i = 0; i < count && i < INGEST_UNRESOLVED_LISTED; i++) {
        json_t *entry = ingest_ref_json(&refs[i]);
        if (entry == NULL || json_array_append_new(list, entry) != 0) {
            err_nomem(err);
            goto out;
        }
    }
    if (truncated != NULL)
        *truncated = count > INGEST_UNRESOLVED_LISTED;
    *out = list;
    list = NULL;
    rc = 0;
out:
    json_decref(list);
    cache_ref_array_free(refs, count);
    return rc;
}

/* The content path asset_info.id gives, decoded and normalised. */
static int content_path(const struct dson_file *doc, char **out, struct err *err)
{
    char *decoded = NULL;
    int rc;
    if (doc->asset_id == NULL || doc->asset_id[0] == '\0') {
        err_set(err, ERR_INVALID, "missing-asset-id",
                "the document has no asset_info.id; PUT it to /v1/files/{content path} instead");
        err_set_field(err, "/asset_info/id");
        return -1;
    }
    if (uri_decode(doc->asset_id, strlen(doc->asset_id), &decoded, err) != 0) {
        err_set_field(err, "/asset_info/id");
        return -1;
    }
    rc = uri_normalize_path(decoded, NULL, out, err);
    if (rc != 0)
        err_set_field(err, "/asset_info/id");
    free(decoded);
    return rc;
}

/* What one file holds, as the answer counts it. */
struct answer_counts {
    long long nodes;
    long long modifiers;
    long long formulas;
};

static json_t *answer_json(const char *path, const char *sha256, size_t bytes,
                           enum cache_store_status status, const struct answer_counts *counts,
                           json_t *unresolved)
{
    char *uri = uri_for_node(path, NULL);
    json_t *answer =
        json_pack("{s:s?, s:s, s:s, s:I, s:s, s:I, s:I, s:I, s:o}", "uri", uri, "path", path,
                  "sha256", sha256, "bytes", (json_int_t)bytes, "status", status_name(status),
                  "nodes", (json_int_t)counts->nodes, "modifiers", (json_int_t)counts->modifiers,
                  "formulas", (json_int_t)counts->formulas, "unresolved", unresolved);
    free(uri);
    return answer;
}

/* Ingests on demand every file that a reference of `file_id` names and
 * the cache lacks. A file that cannot be ingested stays unresolved: that is
 * not an error of this ingest. */
static int ingest_missing_targets(struct cache *cache, long long file_id, struct err *err)
{
    struct cache_ref *refs = NULL;
    size_t count = 0;
    if (cache_unresolved(cache, file_id, 0, INGEST_UNRESOLVED_LISTED, &refs, &count, err) != 0)
        return -1;
    for (size_t i = 0; i < count; i++) {
        bool seen = false;
        for (size_t j = 0; j < i && !seen; j++)
            seen = strcmp(refs[j].target_path, refs[i].target_path) == 0;
        if (seen)
            continue;
        char *key = uri_path_key(refs[i].target_path);
        struct cache_file present = {0};
        if (key != NULL && cache_get_file(cache, key, &present, NULL) != 0) {
            struct err ingest_err;
            err_init(&ingest_err);
            cache_ingest_missing(cache, refs[i].target_path, &ingest_err);
            err_free(&ingest_err);
        }
        cache_file_free(&present);
        free(key);
    }
    cache_ref_array_free(refs, count);
    return 0;
}

/* Whether a reference that ingest_missing_targets follows (a node's parent or
 * source, a scene instance's definition) names another file: most files
 * name only themselves, and the search for missing targets is then spared.
 * True when unsure (out of memory). */
static bool is_other_key(void *own_key, const char *key)
{
    return strcmp(key, own_key) != 0;
}

static bool names_other_files(const struct dson_file *doc, const char *path)
{
    char *own = uri_path_key(path);
    bool other =
        own == NULL ||
        dson_each_ref_key(doc, DSON_REF_NODE_PARENT | DSON_REF_NODE_SOURCE | DSON_REF_INSTANCE_URL,
                          is_other_key, own);
    free(own);
    return other;
}

struct ingest_prepared {
    char sha[65];
    size_t bytes;
    size_t inflated_bytes;
    enum decode_encoding encoding;
    char *path; /* normalised content path */
    struct dson_file doc;
};

void ingest_prepared_free(struct ingest_prepared *prepared)
{
    if (prepared == NULL)
        return;
    free(prepared->path);
    dson_file_free(&prepared->doc);
    free(prepared);
}

const struct dson_file *ingest_prepared_doc(const struct ingest_prepared *prepared)
{
    return &prepared->doc;
}

const char *ingest_prepared_path(const struct ingest_prepared *prepared)
{
    return prepared->path;
}

static int check_body_size(const struct limits *limits, size_t len, struct err *err)
{
    if (len <= limits->body_bytes)
        return 0;
    err_set(err, ERR_TOO_LARGE, "body-too-large", "the body has %zu bytes; the limit is %zu", len,
            limits->body_bytes);
    err_add_extra(err, "limit_bytes", json_integer((json_int_t)limits->body_bytes));
    return -1;
}

int ingest_check_unchanged_hash(struct cache *cache, const struct limits *limits, const char *path,
                                const struct cache_origin *origin, const char *sha, size_t len,
                                json_t **answer, struct err *err)
{
    char *stored_path = NULL, *key = NULL;
    struct cache_file existing = {0};
    if (sha == NULL)
        return 0;
    json_t *unresolved = NULL;
    int rc = -1;
    if (check_body_size(limits, len, err) != 0)
        return -1;
    if (uri_normalize_path(path, NULL, &stored_path, err) != 0)
        return -1;
    key = uri_path_key(stored_path);
    if (key == NULL) {
        err_nomem(err);
        goto out;
    }
    if (cache_get_file(cache, key, &existing, NULL) != 0 || strcmp(existing.sha256, sha) != 0 ||
        existing.stale) {
        rc = 0;
        goto out;
    }
    if (origin != NULL && cache_set_origin(cache, existing.file_id, origin, err) != 0)
        goto out;
    if (ingest_unresolved_json(cache, existing.file_id, &unresolved, NULL, err) != 0)
        goto out;
    struct answer_counts counts = {existing.node_count, existing.modifier_count,
                                   existing.formula_count};
    *answer = answer_json(existing.path, sha, len, CACHE_UNCHANGED, &counts, unresolved);
    unresolved = NULL;
    rc = *answer != NULL ? 1 : err_nomem(err);
out:
    free(stored_path);
    free(key);
    json_decref(unresolved);
    cache_file_free(&existing);
    return rc;
}

int ingest_check_unchanged(struct cache *cache, const struct limits *limits, const char *path,
                           const struct cache_origin *origin, const unsigned char *body, size_t len,
                           json_t **answer, struct err *err)
{
    char sha[65];
    if (check_body_size(limits, len, err) != 0)
        return -1;
    sha256_hex(body, len, sha);
    return ingest_check_unchanged_hash(cache, limits, path, origin, sha, len, answer, err);
}

/* ------------------------------------------------------------ the stream */

/* Inflated text is handed to the tokenizer in pieces of this size: small
 * enough to stay in the CPU cache between inflate and the scan. */
#define TEXT_PIECE ((size_t)128 << 10)
/* Files are read in pieces of this size. */
#define FILE_PIECE ((size_t)256 << 10)
/* Descended containers: top, library/scene, modifier entry, morph/skin, deltas. */
#define GLUE_DEPTH 8

/* What a descended container at some depth is, for the glue's decisions. */
enum glue_place {
    G_TOP,       /* the top-level object */
    G_NODES,     /* node_library */
    G_MODIFIERS, /* modifier_library */
    G_SCENE,     /* scene */
    G_MODIFIER,  /* one modifier_library entry */
    G_MORPH,     /* its morph */
    G_SKIN,      /* its skin */
    G_DELTAS     /* its morph.deltas */
};

struct ingest_stream {
    const struct limits *limits;
    char *path; /* normalised, NULL until asset_info gives it */
    struct sha256 sha;
    bool hash; /* false when the caller knows the hash already */
    char sha_hex[65];
    size_t bytes;

    /* Sniffing */
    bool sniffed;
    unsigned char head[2];
    size_t head_len;
    enum decode_encoding encoding;

    /* Inflating */
    z_stream zs;
    bool zs_ready;
    bool member_ended; /* a gzip member or the zlib stream has ended */
    unsigned members;
    unsigned char *piece; /* TEXT_PIECE bytes of inflated text */

    /* The text */
    size_t text_bytes;      /* inflated or plain text so far, BOM included */
    unsigned char start[4]; /* its first bytes, until the BOM checks are done */
    size_t start_len;
    bool started;     /* the BOM checks are done */
    size_t bom;       /* 3 when the text began with a UTF-8 BOM */
    bool nonblank;    /* a byte other than JSON whitespace was seen */
    long long nul_at; /* first NUL byte (text offset), or -1 */

    bool failed;        /* a body error: the rest is only hashed */
    bool too_large;     /* past body_bytes: nothing more is taken */
    struct err failure; /* that error, for finish */

    struct jstream *json;
    bool json_failed;
    struct err json_err; /* a refusal of the JSON, reported after body errors */

    struct dson_stream *dson;
    /* A top level that is not an object is not DSON, but decode_json has the
     * final word on it (parse-too-large before not-dson): its text is kept,
     * as decode_body kept every text. */
    bool top_known, top_object;
    char *top_text;
    size_t top_len, top_cap;
    enum glue_place places[GLUE_DEPTH];
    json_t *scene;    /* scene, pruned to what dson reads */
    json_t *modifier; /* the modifier entry being read, without morph and skin */
    long long delta_count, delta_values, skin_count;
    bool delta_count_set;
    bool counting; /* the member being skipped is an array to count */
};

static bool is_space_byte(unsigned char c)
{
    return c == ' ' || c == '\t' || c == '\n' || c == '\r';
}

static bool ends_with_library(const char *key, size_t len)
{
    return len > 8 && memcmp(key + len - 8, "_library", 8) == 0;
}

static int glue_start(void *ctx, const struct jstream_place *place, enum jstream_kind kind,
                      struct err *err)
{
    struct ingest_stream *s = ctx;
    bool object = kind == JSTREAM_OBJECT, array = kind == JSTREAM_ARRAY;
    unsigned depth = place->depth;
    const char *key = place->key;
    if (depth == 0) {
        /* Not an object: checked here, and its text kept for decode_json. */
        if (!object)
            return JSTREAM_SKIP;
        s->places[0] = G_TOP;
        return JSTREAM_DESCEND;
    }
    if (depth >= GLUE_DEPTH)
        return JSTREAM_SKIP;
    enum glue_place parent = s->places[depth - 1];
    enum glue_place next;
    switch (parent) {
    case G_TOP:
        if (strcmp(key, "node_library") == 0 && array) {
            if (dson_stream_library(s->dson, key, err) != 0)
                return -1;
            next = G_NODES;
        } else if (strcmp(key, "modifier_library") == 0 && array) {
            if (dson_stream_library(s->dson, key, err) != 0)
                return -1;
            next = G_MODIFIERS;
        } else if (strcmp(key, "scene") == 0 && object) {
            s->scene = json_object();
            if (s->scene == NULL)
                return err_nomem(err);
            next = G_SCENE;
        } else if (strcmp(key, "file_version") == 0 || strcmp(key, "asset_info") == 0 ||
                   strcmp(key, "scene") == 0 || strcmp(key, "node_library") == 0 ||
                   strcmp(key, "modifier_library") == 0) {
            return JSTREAM_BUILD;
        } else {
            return JSTREAM_SKIP;
        }
        break;
    case G_NODES:
        return JSTREAM_BUILD;
    case G_MODIFIERS:
        if (!object)
            return JSTREAM_BUILD;
        s->modifier = json_object();
        if (s->modifier == NULL)
            return err_nomem(err);
        s->delta_count = s->delta_values = s->skin_count = 0;
        s->delta_count_set = false;
        next = G_MODIFIER;
        break;
    case G_SCENE:
        return strcmp(key, "nodes") == 0 || strcmp(key, "modifiers") == 0 ||
                       strcmp(key, "animations") == 0
                   ? JSTREAM_BUILD
                   : JSTREAM_SKIP;
    case G_MODIFIER:
        if (strcmp(key, "morph") == 0)
            next = G_MORPH;
        else if (strcmp(key, "skin") == 0)
            next = G_SKIN;
        else
            return JSTREAM_BUILD;
        if (!object)
            return JSTREAM_SKIP;
        break;
    case G_MORPH:
        if (strcmp(key, "deltas") != 0 || !object)
            return JSTREAM_SKIP;
        next = G_DELTAS;
        break;
    case G_DELTAS:
        /* Only the count is read; the values are counted while skipped
         * (jstream counts the children of a skipped object too). */
        if (strcmp(key, "values") == 0)
            s->counting = array;
        return strcmp(key, "count") == 0 && kind == JSTREAM_NUMBER ? JSTREAM_BUILD : JSTREAM_SKIP;
    case G_SKIN:
        if (strcmp(key, "joints") == 0)
            s->counting = array;
        return JSTREAM_SKIP;
    default:
        return JSTREAM_SKIP;
    }
    s->places[depth] = next;
    return JSTREAM_DESCEND;
}

static int glue_done(void *ctx, const struct jstream_place *place, json_t *value, size_t children,
                     struct err *err)
{
    struct ingest_stream *s = ctx;
    unsigned depth = place->depth;
    const char *key = place->key;
    if (depth == 0)
        return 0;
    if (depth >= GLUE_DEPTH) {
        json_decref(value);
        return 0;
    }
    switch (s->places[depth - 1]) {
    case G_TOP:
        if (value != NULL)
            return dson_stream_member(s->dson, key, value, err);
        if (strcmp(key, "scene") == 0 && s->scene != NULL) {
            json_t *scene = s->scene;
            s->scene = NULL;
            return dson_stream_member(s->dson, key, scene, err);
        }
        /* A skipped member still tells dson that the file has a library. */
        if (ends_with_library(key, place->key_len) && strcmp(key, "node_library") != 0 &&
            strcmp(key, "modifier_library") != 0)
            return dson_stream_member(s->dson, key, json_null(), err);
        return 0;
    case G_NODES:
        return dson_stream_node(s->dson, value, err);
    case G_MODIFIERS: {
        if (value != NULL)
            return dson_stream_modifier_def(s->dson, value, 0, 0, err);
        json_t *entry = s->modifier;
        s->modifier = NULL;
        long long deltas = s->delta_count_set ? s->delta_count : s->delta_values;
        return dson_stream_modifier_def(s->dson, entry, deltas, s->skin_count, err);
    }
    case G_SCENE:
        if (value != NULL && json_object_set_new(s->scene, key, value) != 0)
            return err_nomem(err);
        return 0;
    case G_MODIFIER:
        if (value != NULL && json_object_set_new(s->modifier, key, value) != 0)
            return err_nomem(err);
        return 0;
    case G_DELTAS:
        if (strcmp(key, "count") == 0 && json_is_integer(value) && json_integer_value(value) >= 0) {
            s->delta_count = (long long)json_integer_value(value);
            s->delta_count_set = true;
        } else if (strcmp(key, "values") == 0 && s->counting) {
            s->delta_values = (long long)children;
        }
        json_decref(value);
        return 0;
    case G_SKIN:
        if (strcmp(key, "joints") == 0 && s->counting)
            s->skin_count = (long long)children;
        json_decref(value);
        return 0;
    default:
        json_decref(value);
        return 0;
    }
}

static const struct jstream_hooks glue_hooks = {glue_start, glue_done};

void ingest_stream_free(struct ingest_stream *s)
{
    if (s == NULL)
        return;
    if (s->zs_ready)
        inflateEnd(&s->zs);
    free(s->piece);
    free(s->path);
    jstream_free(s->json);
    err_free(&s->json_err);
    err_free(&s->failure);
    dson_stream_free(s->dson);
    free(s->top_text);
    json_decref(s->scene);
    json_decref(s->modifier);
    free(s);
}

int ingest_stream_new(const struct limits *limits, const char *path, struct ingest_stream **out,
                      struct err *err)
{
    struct ingest_stream *s = calloc(1, sizeof *s);
    if (s == NULL)
        return err_nomem(err);
    s->limits = limits;
    s->hash = true;
    s->nul_at = -1;
    sha256_init(&s->sha);
    err_init(&s->json_err);
    err_init(&s->failure);
    /* A given path is checked before the bytes: a bad path is the first
     * thing a client should hear about. */
    if (path != NULL && uri_normalize_path(path, NULL, &s->path, err) != 0) {
        ingest_stream_free(s);
        return -1;
    }
    s->json = jstream_new(limits, &glue_hooks, s);
    s->dson = dson_stream_new(limits);
    if (s->json == NULL || s->dson == NULL) {
        ingest_stream_free(s);
        return err_nomem(err);
    }
    *out = s;
    return 0;
}

/* The UTF-16/32 byte order marks decode_body refuses (UTF-32 first: its
 * little-endian mark begins with UTF-16's). */
static const char *foreign_bom(const unsigned char *p, size_t len)
{
    if (len >= 4 && p[0] == 0x00 && p[1] == 0x00 && p[2] == 0xFE && p[3] == 0xFF)
        return "UTF-32BE";
    if (len >= 4 && p[0] == 0xFF && p[1] == 0xFE && p[2] == 0x00 && p[3] == 0x00)
        return "UTF-32LE";
    if (len >= 2 && p[0] == 0xFF && p[1] == 0xFE)
        return "UTF-16LE";
    if (len >= 2 && p[0] == 0xFE && p[1] == 0xFF)
        return "UTF-16BE";
    return NULL;
}

static const char *text_name(const struct ingest_stream *s)
{
    return s->encoding == DECODE_PLAIN ? "body" : "inflated text";
}

/* Text bytes (from after the BOM) to the tokenizer, watching for NUL;
 * `at` is the text offset (BOM included) of p[0]. */
static int keep_top_text(struct ingest_stream *s, const unsigned char *p, size_t len)
{
    /* Nothing to keep (a body that is a BOM alone): no buffer yet, and
     * memcpy to NULL is undefined even for no bytes. */
    if (len == 0)
        return 0;
    if (len > s->top_cap - s->top_len) {
        size_t cap = s->top_cap == 0 ? 4096 : s->top_cap;
        while (cap - s->top_len < len)
            cap *= 2;
        char *bigger = realloc(s->top_text, cap);
        if (bigger == NULL)
            return -1;
        s->top_text = bigger;
        s->top_cap = cap;
    }
    memcpy(s->top_text + s->top_len, p, len);
    s->top_len += len;
    return 0;
}

static int feed_json(struct ingest_stream *s, const unsigned char *p, size_t len, size_t at,
                     struct err *err)
{
    if (!s->nonblank)
        for (size_t i = 0; i < len && !s->nonblank; i++)
            if (!is_space_byte(p[i])) {
                s->nonblank = true;
                s->top_known = true;
                s->top_object = p[i] == '{';
            }
    if (s->nul_at >= 0)
        return 0;
    if ((!s->top_known || !s->top_object) && !s->json_failed && keep_top_text(s, p, len) != 0)
        return err_nomem(err);
    if (s->top_known && s->top_object && s->top_text != NULL) {
        free(s->top_text);
        s->top_text = NULL;
        s->top_len = s->top_cap = 0;
    }
    const unsigned char *nul = memchr(p, 0, len);
    size_t usable = nul != NULL ? (size_t)(nul - p) : len;
    if (nul != NULL)
        s->nul_at = (long long)at + (long long)usable;
    /* After the JSON was refused jstream only looks for a limit, which
     * decode_json would have answered first; the body checks go on too. */
    if (usable > 0 && jstream_feed(s->json, (const char *)p, usable, &s->json_err) != 0)
        s->json_failed = true;
    return 0;
}

/* The BOM checks on the first bytes of text, then those bytes to the tokenizer. */
static int text_start(struct ingest_stream *s, struct err *err)
{
    const char *bom = foreign_bom(s->start, s->start_len);
    s->started = true;
    if (bom != NULL) {
        err_set(err, ERR_INVALID, "unsupported-encoding",
                "the %s starts at byte 0 with a %s byte order mark; only UTF-8 is accepted",
                text_name(s), bom);
        err_set_offset(err, s->encoding == DECODE_PLAIN ? 0 : -1);
        return -1;
    }
    s->bom = s->start_len >= 3 && s->start[0] == 0xEF && s->start[1] == 0xBB && s->start[2] == 0xBF
                 ? 3
                 : 0;
    return feed_json(s, s->start + s->bom, s->start_len - s->bom, s->bom, err);
}

/* The next bytes of text (plain body or inflated). */
static int take_text(struct ingest_stream *s, const unsigned char *p, size_t len, struct err *err)
{
    size_t at = s->text_bytes;
    s->text_bytes += len;
    if (!s->started) {
        size_t take = len < 4 - s->start_len ? len : 4 - s->start_len;
        memcpy(s->start + s->start_len, p, take);
        s->start_len += take;
        p += take;
        len -= take;
        at += take;
        if (s->start_len < 4)
            return 0;
        if (text_start(s, err) != 0)
            return -1;
    }
    return len > 0 ? feed_json(s, p, len, at, err) : 0;
}

static int inflate_some(struct ingest_stream *s, const unsigned char *data, size_t len,
                        size_t body_at, struct err *err)
{
    const char *name = decode_encoding_name(s->encoding);
    bool output_full = false; /* inflate may hold output for the input it took */
    s->zs.next_in = data;
    s->zs.avail_in = (uInt)len;
    while (s->zs.avail_in > 0 || output_full) {
        size_t at = body_at + (len - s->zs.avail_in);
        if (s->member_ended) {
            if (s->zs.avail_in == 0)
                return 0;
            if (s->encoding == DECODE_GZIP && *s->zs.next_in == 0x1f) {
                if (inflateReset(&s->zs) != Z_OK) {
                    err_set(err, ERR_INTERNAL, "inflate-failed",
                            "inflateReset failed at input "
                            "byte %zu",
                            at);
                    err_set_offset(err, (long long)at);
                    return -1;
                }
                s->member_ended = false;
                continue;
            }
            if (s->encoding == DECODE_GZIP)
                err_set(err, ERR_INVALID, "corrupt-body",
                        "bytes that are not a gzip member follow member %u, at input byte %zu",
                        s->members, at);
            else
                err_set(err, ERR_INVALID, "corrupt-body",
                        "trailing data follows the end of the zlib stream at input byte %zu", at);
            err_set_offset(err, (long long)at);
            return -1;
        }
        s->zs.next_out = s->piece;
        s->zs.avail_out = (uInt)TEXT_PIECE;
        int zr = inflate(&s->zs, Z_NO_FLUSH);
        size_t produced = TEXT_PIECE - s->zs.avail_out;
        output_full = s->zs.avail_out == 0;
        at = body_at + (len - s->zs.avail_in);
        if (produced > 0) {
            if (produced > s->limits->inflated_bytes - s->text_bytes) {
                err_set(err, ERR_TOO_LARGE, "inflated-too-large",
                        "the %s body inflates to more than the limit of %zu bytes (passed "
                        "while reading input byte %zu)",
                        name, s->limits->inflated_bytes, at);
                err_set_offset(err, (long long)at);
                return -1;
            }
            if (take_text(s, s->piece, produced, err) != 0)
                return -1;
        }
        switch (zr) {
        case Z_OK:
            continue;
        case Z_STREAM_END:
            s->members++;
            s->member_ended = true;
            continue;
        case Z_BUF_ERROR:
            /* All input given and output room left: it wants more input. */
            if (s->zs.avail_in == 0)
                return 0;
            err_set(err, ERR_INTERNAL, "inflate-failed",
                    "inflate made no progress at input "
                    "byte %zu",
                    at);
            err_set_offset(err, (long long)at);
            return -1;
        case Z_NEED_DICT:
            err_set(err, ERR_INVALID, "corrupt-body",
                    "the zlib stream asks for a preset dictionary at input byte %zu", at);
            err_set_offset(err, (long long)at);
            return -1;
        case Z_DATA_ERROR:
            err_set(err, ERR_INVALID, "corrupt-body",
                    "the %s stream is corrupt (detected at input byte %zu): %s", name, at,
                    s->zs.msg != NULL ? s->zs.msg : "invalid data");
            err_set_offset(err, (long long)at);
            return -1;
        case Z_MEM_ERROR:
            return err_nomem(err);
        default:
            err_set(err, ERR_INTERNAL, "inflate-failed", "inflate returned %d at input byte %zu",
                    zr, at);
            err_set_offset(err, (long long)at);
            return -1;
        }
    }
    return 0;
}

/* Body bytes once the encoding is known. */
static int take_body(struct ingest_stream *s, const unsigned char *data, size_t len, size_t body_at,
                     struct err *err)
{
    if (s->encoding == DECODE_PLAIN)
        return take_text(s, data, len, err);
    /* zlib counts in uInt; bodies are fed to it in pieces below that. */
    while (len > 0) {
        size_t piece = len < ((size_t)1 << 30) ? len : (size_t)1 << 30;
        if (inflate_some(s, data, piece, body_at, err) != 0)
            return -1;
        data += piece;
        len -= piece;
        body_at += piece;
    }
    return 0;
}

static int sniff(struct ingest_stream *s, struct err *err)
{
    const unsigned char *b = s->head;
    s->sniffed = true;
    if (s->head_len >= 2 && b[0] == 0x1f && b[1] == 0x8b)
        s->encoding = DECODE_GZIP;
    else if (s->head_len >= 2 && b[0] == 0x78 && ((unsigned)b[0] * 256u + b[1]) % 31u == 0)
        s->encoding = DECODE_ZLIB;
    else
        s->encoding = DECODE_PLAIN;
    if (s->encoding == DECODE_PLAIN)
        return 0;
    s->piece = malloc(TEXT_PIECE);
    if (s->piece == NULL)
        return err_nomem(err);
    if (inflateInit2(&s->zs, s->encoding == DECODE_GZIP ? 15 + 16 : 15) != Z_OK)
        return err_nomem(err);
    s->zs_ready = true;
    return 0;
}

/* The body's bytes after the hash: sniffed, inflated, tokenized. */
static int process(struct ingest_stream *s, const unsigned char *data, size_t len, struct err *err)
{
    size_t body_at = s->bytes - len;
    if (!s->sniffed) {
        while (len > 0 && s->head_len < 2) {
            s->head[s->head_len++] = *data++;
            len--;
        }
        if (s->head_len < 2)
            return 0;
        if (sniff(s, err) != 0 || take_body(s, s->head, 2, 0, err) != 0)
            return -1;
        body_at = 2;
    }
    return len > 0 ? take_body(s, data, len, body_at, err) : 0;
}

int ingest_stream_feed(struct ingest_stream *s, const unsigned char *data, size_t len,
                       struct err *err)
{
    if (len > s->limits->body_bytes - s->bytes) {
        s->too_large = true;
        return check_body_size(s->limits, s->bytes + len, err);
    }
    if (s->hash)
        sha256_update(&s->sha, data, len);
    s->bytes += len;
    /* After a refusal the rest is only hashed: whether the body is one the
     * cache has already is still worth knowing (see ingest_stream_sha). */
    if (s->failed)
        return 0;
    struct err local;
    err_init(&local);
    if (process(s, data, len, &local) != 0) {
        s->failed = true;
        err_free(&s->failure);
        s->failure = local;
        return 0;
    }
    err_free(&local);
    return 0;
}

size_t ingest_stream_bytes(const struct ingest_stream *s)
{
    return s->bytes;
}

const char *ingest_stream_sha(struct ingest_stream *s)
{
    if (s->too_large)
        return NULL;
    if (s->hash) {
        unsigned char digest[32];
        sha256_final(&s->sha, digest);
        for (int i = 0; i < 32; i++)
            (void)snprintf(s->sha_hex + 2 * i, 3, "%02x", digest[i]);
        s->hash = false;
    }
    return s->sha_hex;
}

/* What decode_body and decode_json would have said, in their order. */
static int finish_text(struct ingest_stream *s, struct err *err)
{
    if (s->failed) {
        if (err != NULL) {
            err_free(err);
            *err = s->failure;
            s->failure.extra = NULL;
        }
        return -1;
    }
    if (s->bytes == 0) {
        err_set(err, ERR_INVALID, "empty-body", "the body is empty (0 bytes)");
        err_set_offset(err, -1);
        return -1;
    }
    if (!s->sniffed) {
        if (s->head_len == 1 && s->head[0] == 0x1f) {
            /* Half a gzip magic: a cut-off gzip upload, not JSON that starts with 0x1f. */
            err_set(err, ERR_INVALID, "truncated-body",
                    "the body ends at input byte 1, inside the gzip magic");
            err_set_offset(err, 1);
            return -1;
        }
        if (sniff(s, err) != 0 || take_body(s, s->head, s->head_len, 0, err) != 0)
            return -1;
    }
    if (s->encoding != DECODE_PLAIN && !s->member_ended) {
        err_set(err, ERR_INVALID, "truncated-body",
                "the %s stream ends early: input byte %zu is the end of the body but the "
                "stream is not finished",
                decode_encoding_name(s->encoding), s->bytes);
        err_set_offset(err, (long long)s->bytes);
        return -1;
    }
    /* Fewer than 4 bytes of text: the checks on what there is. */
    if (!s->started && text_start(s, err) != 0)
        return -1;
    if (s->nul_at >= 0) {
        size_t at = (size_t)s->nul_at;
        err_set(err, ERR_INVALID, "unsupported-encoding",
                "the %s has a NUL byte at byte %zu; UTF-16/UTF-32 without a byte order mark, "
                "or binary data, is not accepted",
                text_name(s), at);
        err_set_offset(err, s->encoding == DECODE_PLAIN ? (long long)at : -1);
        return -1;
    }
    if (!s->nonblank) {
        err_set(err, ERR_INVALID, "empty-body",
                "the %s holds no JSON text: its %zu bytes are only a byte order mark and "
                "whitespace",
                text_name(s), s->text_bytes);
        err_set_offset(err, -1);
        return -1;
    }
    if (jstream_finish(s->json, &s->json_err) != 0)
        s->json_failed = true;
    if (s->json_failed) {
        if (err != NULL) {
            err_free(err);
            *err = s->json_err;
            s->json_err.extra = NULL;
        }
        return -1;
    }
    return 0;
}

void ingest_stream_set_sha(struct ingest_stream *s, const char sha[65])
{
    s->hash = false;
    memcpy(s->sha_hex, sha, 65);
}

int ingest_stream_finish(struct ingest_stream *s, struct ingest_prepared **out, struct err *err)
{
    struct ingest_prepared *prepared = NULL;
    int rc = -1;
    if (finish_text(s, err) != 0)
        return -1;
    prepared = calloc(1, sizeof *prepared);
    if (prepared == NULL)
        return err_nomem(err);
    memcpy(prepared->sha, ingest_stream_sha(s), 65);
    prepared->bytes = s->bytes;
    prepared->inflated_bytes = s->text_bytes - s->bom;
    prepared->encoding = s->encoding;
    if (!s->top_object) {
        /* Not an object: decode_json and dson_parse say what it is not. */
        json_t *top = NULL;
        int parsed =
            decode_json(s->top_text != NULL ? s->top_text : "", s->top_len, s->limits, &top, err);
        free(s->top_text);
        s->top_text = NULL;
        if (parsed != 0)
            goto out;
        parsed = dson_parse(top, s->limits, &prepared->doc, err);
        json_decref(top);
        if (parsed != 0)
            goto out;
    } else if (dson_stream_finish(s->dson, &prepared->doc, err) != 0) {
        goto out;
    }
    prepared->path = s->path;
    s->path = NULL;
    if (prepared->path == NULL && content_path(&prepared->doc, &prepared->path, err) != 0)
        goto out;
    if (dson_resolve_refs(&prepared->doc, prepared->path, err) != 0)
        goto out;
    *out = prepared;
    prepared = NULL;
    rc = 0;
out:
    ingest_prepared_free(prepared);
    return rc;
}

/* One body in memory through the stream; `sha` when already known. */
static int prepare_body(const struct limits *limits, const char *path, const unsigned char *body,
                        size_t len, const char *sha, struct ingest_prepared **out, struct err *err)
{
    struct ingest_stream *s = NULL;
    if (check_body_size(limits, len, err) != 0)
        return -1;
    if (ingest_stream_new(limits, path, &s, err) != 0)
        return -1;
    if (sha != NULL)
        ingest_stream_set_sha(s, sha);
    int rc = ingest_stream_feed(s, body, len, err) == 0 ? ingest_stream_finish(s, out, err) : -1;
    ingest_stream_free(s);
    return rc;
}

int ingest_prepare(const struct limits *limits, const char *path, const unsigned char *body,
                   size_t len, struct ingest_prepared **out, struct err *err)
{
    return prepare_body(limits, path, body, len, NULL, out, err);
}

int ingest_prepare_dom(const struct limits *limits, const char *path, const unsigned char *body,
                       size_t len, struct ingest_prepared **out, struct err *err)
{
    struct ingest_prepared *prepared = NULL;
    char *text = NULL;
    json_t *root = NULL;
    int rc = -1;
    if (check_body_size(limits, len, err) != 0)
        return -1;
    prepared = calloc(1, sizeof *prepared);
    if (prepared == NULL)
        return err_nomem(err);
    sha256_hex(body, len, prepared->sha);
    prepared->bytes = len;
    if (path != NULL && uri_normalize_path(path, NULL, &prepared->path, err) != 0)
        goto out;
    if (decode_body(body, len, limits->inflated_bytes, &text, &prepared->inflated_bytes,
                    &prepared->encoding, err) != 0)
        goto out;
    if (decode_json(text, prepared->inflated_bytes, limits, &root, err) != 0)
        goto out;
    free(text);
    text = NULL;
    if (dson_parse(root, limits, &prepared->doc, err) != 0)
        goto out;
    json_decref(root);
    root = NULL;
    if (prepared->path == NULL && content_path(&prepared->doc, &prepared->path, err) != 0)
        goto out;
    if (dson_resolve_refs(&prepared->doc, prepared->path, err) != 0 || stop_check(err) != 0)
        goto out;
    *out = prepared;
    prepared = NULL;
    rc = 0;
out:
    free(text);
    json_decref(root);
    ingest_prepared_free(prepared);
    return rc;
}

/* The answer of an ingest, built inside its transaction. */
struct answer_build {
    const struct ingest_prepared *prepared;
    json_t *answer;
};

/*
 * cache_store's before_commit: the answer, unresolved references included,
 * is built before the commit, so that an ingest that answers an error
 * (memory, SQLite) has stored nothing, and one that is stored has its
 * answer. The path was checked to be UTF-8 before the store, and references
 * are answered as written (JSON strings) and encoded (ASCII): only memory
 * or the cache can fail it.
 */
static int build_answer(void *context, struct cache *cache, long long file_id,
                        enum cache_store_status status, struct err *err)
{
    struct answer_build *build = context;
    const struct ingest_prepared *prepared = build->prepared;
    json_t *unresolved = NULL;
    if (ingest_unresolved_json(cache, file_id, &unresolved, NULL, err) != 0)
        return -1;
    struct answer_counts counts = {(long long)prepared->doc.node_count,
                                   (long long)prepared->doc.modifier_def_count,
                                   (long long)prepared->doc.formula_count};
    build->answer =
        answer_json(prepared->path, prepared->sha, prepared->bytes, status, &counts, unresolved);
    return build->answer != NULL ? 0 : err_nomem(err);
}

int ingest_commit(struct cache *cache, const struct ingest_prepared *prepared,
                  const struct cache_origin *origin, json_t **answer,
                  enum cache_store_status *status, struct err *err)
{
    long long file_id = 0;
    struct answer_build build = {prepared, NULL};
    struct cache_upload upload = {
        .path = prepared->path,
        .sha256 = prepared->sha,
        .bytes = prepared->bytes,
        .inflated_bytes = prepared->inflated_bytes,
        .encoding = decode_encoding_name(prepared->encoding),
        .doc = &prepared->doc,
        .origin = origin,
        /* A scan stores thousands of files and answers none of them. */
        .before_commit = answer != NULL ? build_answer : NULL,
        .before_commit_context = &build,
    };
    if (cache_store(cache, &upload, status, &file_id, err) != 0) {
        json_decref(build.answer);
        return -1;
    }
    /* Committed: from here nothing may fail the ingest. Files its references
     * need come from the roots each in a transaction of its own; when some
     * came, the answer lists what stays unresolved after them, or (should
     * that listing fail) what was unresolved at the commit, which was true. */
    struct err after;
    err_init(&after);
    long long ingests = cache_ingest_count(cache);
    json_t *unresolved = NULL;
    if (names_other_files(&prepared->doc, prepared->path) &&
        ingest_missing_targets(cache, file_id, &after) == 0 && answer != NULL &&
        cache_ingest_count(cache) != ingests &&
        ingest_unresolved_json(cache, file_id, &unresolved, NULL, &after) == 0)
        json_object_set_new(build.answer, "unresolved", unresolved);
    err_free(&after);
    if (answer != NULL)
        *answer = build.answer;
    return 0;
}

/* The three steps in one, on one connection. */
int ingest_upload(struct cache *cache, const struct limits *limits, const char *path,
                  const unsigned char *body, size_t len, json_t **answer,
                  enum cache_store_status *status, struct err *err)
{
    struct ingest_prepared *prepared = NULL;
    char sha[65];
    if (check_body_size(limits, len, err) != 0)
        return -1;
    /* Hashed once: for the check, and handed to the stream. */
    sha256_hex(body, len, sha);
    if (path != NULL) {
        int unchanged =
            ingest_check_unchanged_hash(cache, limits, path, NULL, sha, len, answer, err);
        if (unchanged != 0) {
            *status = CACHE_UNCHANGED;
            return unchanged < 0 ? -1 : 0;
        }
    }
    if (prepare_body(limits, path, body, len, sha, &prepared, err) != 0)
        return -1;
    int rc = ingest_commit(cache, prepared, NULL, answer, status, err);
    ingest_prepared_free(prepared);
    return rc;
}

int ingest_delete(struct cache *cache, const char *path, json_t **answer, struct err *err)
{
    char *normalized = NULL, *key = NULL, *uri = NULL;
    struct cache_file deleted = {0};
    int rc = -1;
    if (uri_normalize_path(path, NULL, &normalized, err) != 0)
        goto out;
    key = uri_path_key(normalized);
    if (key == NULL) {
        err_nomem(err);
        goto out;
    }
    if (cache_delete_file(cache, key, &deleted, err) != 0) {
        if (err != NULL && err->kind == ERR_NOT_FOUND)
            err_set(err, ERR_NOT_FOUND, "file-not-found", "no file %.300s in the cache",
                    normalized);
        goto out;
    }
    uri = uri_for_node(deleted.path, NULL);
    *answer = json_pack("{s:s?, s:s, s:s, s:I}", "uri", uri, "path", deleted.path, "status",
                        "deleted", "nodes", (json_int_t)deleted.node_count);
    rc = *answer != NULL ? 0 : err_nomem(err);
out:
    free(normalized);
    free(key);
    free(uri);
    cache_file_free(&deleted);
    return rc;
}

int ingest_stored_sha256(struct cache *cache, const char *path, bool *exists, char sha256[65],
                         struct err *err)
{
    char *normalized = NULL, *key = NULL;
    struct cache_file stored = {0};
    int rc = -1;
    *exists = false;
    sha256[0] = '\0';
    if (uri_normalize_path(path, NULL, &normalized, err) != 0)
        goto out;
    key = uri_path_key(normalized);
    if (key == NULL) {
        err_nomem(err);
        goto out;
    }
    struct err lookup;
    err_init(&lookup);
    if (cache_get_file(cache, key, &stored, &lookup) == 0) {
        *exists = true;
        memcpy(sha256, stored.sha256, 65);
        rc = 0;
    } else if (lookup.kind == ERR_NOT_FOUND) {
        rc = 0;
    } else if (err != NULL) {
        err_free(err);
        *err = lookup;
        err_init(&lookup);
    }
    err_free(&lookup);
out:
    free(normalized);
    free(key);
    cache_file_free(&stored);
    return rc;
}

/* Feeds the stream what `fd` reads, to its end. */
static int feed_fd(struct ingest_stream *s, int fd, struct err *err)
{
    unsigned char *buffer = malloc(FILE_PIECE);
    int rc = -1;
    if (buffer == NULL)
        return err_nomem(err);
    for (;;) {
        ssize_t got = read(fd, buffer, FILE_PIECE);
        if (got < 0 && errno == EINTR)
            continue;
        if (got < 0) {
            err_set(err, ERR_INTERNAL, "unreadable-file", "cannot read the file: %s",
                    strerror(errno));
            break;
        }
        if (got == 0) {
            rc = 0;
            break;
        }
        if (ingest_stream_feed(s, buffer, (size_t)got, err) != 0)
            break;
    }
    free(buffer);
    return rc;
}

int ingest_prepare_fd(const struct limits *limits, const char *path, int fd,
                      struct ingest_prepared **out, struct err *err)
{
    struct ingest_stream *s = NULL;
    if (ingest_stream_new(limits, path, &s, err) != 0)
        return -1;
    int rc = feed_fd(s, fd, err) == 0 ? ingest_stream_finish(s, out, err) : -1;
    ingest_stream_free(s);
    return rc;
}

int ingest_fd(struct cache *cache, const struct limits *limits, const char *path, int fd,
              json_t **answer, enum cache_store_status *status, struct err *err)
{
    struct ingest_stream *s = NULL;
    struct ingest_prepared *prepared = NULL;
    int rc = -1;
    if (ingest_stream_new(limits, path, &s, err) != 0)
        return -1;
    if (feed_fd(s, fd, err) != 0)
        goto out;
    rc = ingest_stream_finish(s, &prepared, err);
    /* Bytes the cache has at this path are answered as before: unchanged,
     * whether or not they would parse under today's limits. */
    if (path != NULL) {
        struct err check;
        err_init(&check);
        int unchanged = ingest_check_unchanged_hash(cache, limits, path, NULL, ingest_stream_sha(s),
                                                    s->bytes, answer, &check);
        err_free(&check);
        if (unchanged == 1) {
            *status = CACHE_UNCHANGED;
            err_clear(err);
            rc = 0;
            goto out;
        }
    }
    if (rc == 0)
        rc = ingest_commit(cache, prepared, NULL, answer, status, err);
out:
    ingest_prepared_free(prepared);
    ingest_stream_free(s);
    return rc;
}
