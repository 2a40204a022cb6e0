/*
 * jstream: a validating JSON tokenizer that takes its text in pieces.
 *
 * Ingest reads DSON files whose bulk (geometry, UV sets, morph deltas, skin
 * weights) the cache never keeps. jstream checks every byte of such text as
 * strictly as jansson's parser does (the same grammar, UTF-8 and escape
 * rules, duplicate keys, integer and real overflow, the depth and value
 * limits, and the one leniency DSON needs: a stray comma before ] or }),
 * but only the values its caller asks for become jansson values; the rest
 * is skipped, costing no allocation. The text may be cut anywhere: a token
 * split between two pieces is carried over.
 *
 * The caller decides per value through two hooks, called only for values
 * whose container it descended into (and for the top-level value):
 *   start  a value begins; answer JSTREAM_SKIP (validate only),
 *          JSTREAM_BUILD (build it whole as a jansson value) or
 *          JSTREAM_DESCEND (an array or object: call the hooks for each of
 *          its children); -1 (err set) stops the stream
 *   done   the value ended: a built value (stolen), or NULL for a skipped or
 *          descended one, with its number of children (elements, members)
 * jansson's allocations while a value is built are charged to a per-value
 * budget of limits->parse_bytes (decode_budget, see decode.h): what one
 * kept value may cost, not what the whole text may.
 */
#ifndef DSOND_JSTREAM_H
#define DSOND_JSTREAM_H

#include <jansson.h>
#include <stddef.h>

#include "err.h"
#include "limits.h"

enum jstream_kind {
    JSTREAM_OBJECT = 0,
    JSTREAM_ARRAY,
    JSTREAM_STRING,
    JSTREAM_NUMBER,
    JSTREAM_LITERAL /* true, false or null */
};

enum jstream_action { JSTREAM_SKIP = 0, JSTREAM_BUILD, JSTREAM_DESCEND };

/* Where a value is: depth 0 is the top level; inside an object, key (NUL-
 * terminated, decoded, borrowed for the call) names the member; inside an
 * array, key is NULL and index is the element's position. */
struct jstream_place {
    unsigned depth;
    const char *key;
    size_t key_len;
    size_t index;
};

struct jstream_hooks {
    int (*start)(void *ctx, const struct jstream_place *place, enum jstream_kind kind,
                 struct err *err);
    int (*done)(void *ctx, const struct jstream_place *place, json_t *value, size_t children,
                struct err *err);
};

struct jstream;

/* A new stream (NULL when out of memory). `limits` and `hooks` are borrowed
 * and must outlive it; of limits it reads json_depth, json_values and
 * parse_bytes. */
struct jstream *jstream_new(const struct limits *limits, const struct jstream_hooks *hooks,
                            void *ctx);

/*
 * Feeds the next `len` bytes of text. Returns 0, or -1 with err set; after an
 * error the stream takes no more text. Errors (offset = byte offset in the
 * whole text fed so far; "invalid-json" also has extras "line" and "column",
 * 1-based, the column counted in bytes):
 *   ERR_INVALID   "invalid-json"          not JSON, where it stops being JSON:
 *                                         the offending byte, or the start of
 *                                         the offending token
 *   ERR_INVALID   "json-too-deep"         nesting past json_depth (at the [ or {)
 *   ERR_TOO_LARGE "too-many-json-values"  value json_values + 1 starts (extra
 *                                         "limit_values")
 *   ERR_TOO_LARGE "parse-too-large"       one built value, or the keys of one
 *                                         open object, past parse_bytes (extra
 *                                         "limit_bytes")
 *   ERR_INTERNAL  "out-of-memory"
 *   whatever a hook sets
 * Values are counted as decode_json counts them (keys are not values), so
 * both refuse the same text at the same byte.
 * After a refusal, feed returns -1 and leaves err alone; the caller may
 * stop, or go on feeding the rest of the text: after "invalid-json" jstream
 * then goes on with decode_json's flat scan (decode_json measures depth and
 * values over the whole text before it parses), so that jstream_finish
 * reports what decode_json would: a depth or value limit passed later in
 * the text, or else the "invalid-json".
 */
int jstream_feed(struct jstream *stream, const char *data, size_t len, struct err *err);

/* The text has ended: 0 when it held exactly one complete JSON value, else
 * -1 with the refusal (see above; "invalid-json" at the end, or a pending
 * token's error, when the text was fine up to its end). */
int jstream_finish(struct jstream *stream, struct err *err);

/* Bytes fed so far. */
size_t jstream_offset(const struct jstream *stream);

/* Accepts NULL; frees any value still being built. */
void jstream_free(struct jstream *stream);

#endif
