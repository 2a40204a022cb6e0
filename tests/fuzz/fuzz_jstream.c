/*
 * fuzz_jstream: the streaming tokenizer against decode_json, byte for byte.
 *
 * The first input byte chooses the size of the pieces the rest is fed in
 * (1 to 256 bytes, so that every token is cut somewhere); the rest is JSON
 * text. jstream reads it three ways: building everything, skipping
 * everything, and descending into every container. All three must accept
 * what decode_json accepts and refuse what it refuses, and what is built
 * must equal decode_json's value; a text past the depth or value limit is
 * refused for that limit at the same byte, whatever else is wrong with it
 * (decode_json checks the limits over the whole text first; jstream goes
 * on with the same flat scan after a syntax error). Two differences are
 * allowed, both documented in the README: which of two syntax errors, or
 * of a syntax error and --max-parse-bytes, a text is refused for, and
 * decode_json's acceptance of "[,]" once another stray comma made it drop
 * all of them. Text with a NUL byte is only run, not compared
 * (decode_body refuses it before any parse). Failures abort, which libFuzzer and replay.c report.
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "decode.h"
#include "jstream.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

struct outcome {
    json_t *value; /* what a built top level came to */
    size_t calls;  /* start() calls */
};

static int start_build(void *ctx, const struct jstream_place *place, enum jstream_kind kind,
                       struct err *err)
{
    (void)place, (void)kind, (void)err;
    ((struct outcome *)ctx)->calls++;
    return JSTREAM_BUILD;
}

static int start_skip(void *ctx, const struct jstream_place *place, enum jstream_kind kind,
                      struct err *err)
{
    (void)place, (void)kind, (void)err;
    ((struct outcome *)ctx)->calls++;
    return JSTREAM_SKIP;
}

static int start_descend(void *ctx, const struct jstream_place *place, enum jstream_kind kind,
                         struct err *err)
{
    (void)place, (void)err;
    ((struct outcome *)ctx)->calls++;
    /* Scalars inside descended containers are built, to cover both. */
    return kind == JSTREAM_OBJECT || kind == JSTREAM_ARRAY ? JSTREAM_DESCEND : JSTREAM_BUILD;
}

static int done(void *ctx, const struct jstream_place *place, json_t *value, size_t children,
                struct err *err)
{
    (void)children, (void)err;
    struct outcome *o = ctx;
    if (place->depth == 0) {
        json_decref(o->value);
        o->value = value;
    } else {
        json_decref(value);
    }
    return 0;
}

/* Feeds `text` in pieces of `piece` bytes; 0 when accepted. */
static int run(const char *text, size_t len, size_t piece, const struct limits *limits,
               const struct jstream_hooks *hooks, struct outcome *o, struct err *err)
{
    struct jstream *s = jstream_new(limits, hooks, o);
    int rc = -1;
    if (s == NULL)
        abort();
    /* Fed to the end even once refused, as ingest does: the refusal that
     * finish reports is then the one decode_json gives first. */
    for (size_t at = 0; at < len; at += piece) {
        size_t n = len - at < piece ? len - at : piece;
        jstream_feed(s, text + at, n, err);
    }
    err_clear(err);
    rc = jstream_finish(s, err);
    jstream_free(s);
    return rc;
}

static bool is_limit(const struct err *err)
{
    return strcmp(err->code, "too-many-json-values") == 0 ||
           strcmp(err->code, "json-too-deep") == 0 || strcmp(err->code, "parse-too-large") == 0 ||
           strcmp(err->code, "out-of-memory") == 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1)
        return 0;
    size_t piece = (size_t)data[0] + 1;
    const char *text = (const char *)data + 1;
    size_t len = size - 1;
    struct limits limits = LIMITS_DEFAULT;
    limits.json_depth = 64;
    limits.json_values = 20000;
    limits.parse_bytes = (size_t)4 << 20;

    /* decode_body refuses NUL bytes before any parse (and jansson reads one
     * as the end of the text), so with one there is nothing to compare. */
    bool comparable = memchr(text, 0, len) == NULL;
    struct err old_err, new_err;
    err_init(&old_err);
    err_init(&new_err);
    json_t *old_value = NULL;
    int old_rc = decode_json(text, len, &limits, &old_value, &old_err);
    bool strict_ok = false;
    if (old_rc == 0) {
        json_t *strict = json_loadb(text, len, JSON_REJECT_DUPLICATES | JSON_DECODE_ANY, NULL);
        strict_ok = strict != NULL;
        json_decref(strict);
    }

    static const struct jstream_hooks build = {start_build, done};
    static const struct jstream_hooks skip = {start_skip, done};
    static const struct jstream_hooks descend = {start_descend, done};
    const struct jstream_hooks *modes[] = {&build, &skip, &descend};
    for (size_t m = 0; m < sizeof modes / sizeof modes[0]; m++) {
        struct outcome o = {0};
        err_clear(&new_err);
        int new_rc = run(text, len, piece, &limits, modes[m], &o, &new_err);
        if (!comparable) {
            json_decref(o.value);
            continue;
        }
        if (new_rc == 0 && old_rc != 0 && !is_limit(&old_err))
            abort(); /* accepted what decode_json refuses as not JSON */
        if (new_rc != 0 && old_rc == 0 && !is_limit(&new_err) && strict_ok)
            abort(); /* refused JSON */
        if (new_rc != 0 && new_err.offset < 0)
            abort(); /* every refusal names a byte */
        if (new_rc != 0 && (size_t)new_err.offset > len)
            abort();
        if (new_rc == 0 && old_rc == 0 && modes[m] == &build && !json_equal(o.value, old_value))
            abort(); /* built something else */
        if (new_rc == 0 && o.calls == 0)
            abort();
        /* The limits over the whole text come before a syntax error, in both. */
        bool old_shape = old_rc != 0 && (strcmp(old_err.code, "too-many-json-values") == 0 ||
                                         strcmp(old_err.code, "json-too-deep") == 0);
        bool new_shape = new_rc != 0 && (strcmp(new_err.code, "too-many-json-values") == 0 ||
                                         strcmp(new_err.code, "json-too-deep") == 0);
        if (old_shape != new_shape && strcmp(new_err.code, "parse-too-large") != 0 &&
            strcmp(old_err.code, "parse-too-large") != 0)
            abort();
        if (old_shape && new_shape &&
            (strcmp(old_err.code, new_err.code) != 0 || old_err.offset != new_err.offset))
            abort();
        json_decref(o.value);
    }
    json_decref(old_value);
    err_free(&old_err);
    err_free(&new_err);
    return 0;
}
