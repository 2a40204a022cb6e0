/*
 * decode: from the bytes of an upload to a JSON value, within the limits.
 *
 * DSON files are gzip streams, zlib streams or plain UTF-8 JSON (with or
 * without a BOM); which one is decided from the bytes only, never from a
 * header or a file extension. Inflation is bounded by a cap on the output;
 * nesting depth and the number of values are checked before jansson sees the
 * text (jansson recurses once per level and its own ceiling is a
 * compile-time 2048; each value it builds costs 30 to 230 bytes), and what
 * jansson allocates while it parses is counted and capped.
 *
 * To count jansson's allocations, decode installs its own allocation
 * functions (json_set_alloc_funcs) before main runs: plain malloc and free,
 * counted only while the calling thread is inside decode_json. Code that
 * replaces them (an allocation-failure test) should allocate through
 * decode_jansson_malloc, or decode_json's byte limit no longer holds.
 */
#ifndef DSOND_DECODE_H
#define DSOND_DECODE_H

#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "err.h"
#include "limits.h"

enum decode_encoding {
    DECODE_PLAIN = 0, /* UTF-8 JSON, BOM removed if present */
    DECODE_GZIP,      /* starts with 1f 8b */
    DECODE_ZLIB       /* 0x78 and (b0*256+b1) % 31 == 0 */
};

/* "plain", "gzip" or "zlib". Never NULL ("unknown" for a value out of range). */
const char *decode_encoding_name(enum decode_encoding encoding);

/*
 * Detects the encoding of `body` and returns the JSON text.
 * On success: *text is a new NUL-terminated buffer of *text_len bytes (caller
 * frees with free()), without a UTF-8 BOM; *encoding says what was found.
 * Concatenated gzip members are inflated one after the other, as gzip(1) does.
 * Errors (return -1, *text untouched):
 *   ERR_TOO_LARGE "inflated-too-large"   output would exceed max_inflated
 *   ERR_INVALID   "truncated-body"       compressed stream ends early
 *   ERR_INVALID   "corrupt-body"         compressed stream is not valid (offset = input byte)
 *   ERR_INVALID   "unsupported-encoding" UTF-16/UTF-32 BOM, or NUL bytes in plain text
 *   ERR_INVALID   "empty-body"           no bytes, or only a BOM/whitespace
 *   ERR_INTERNAL  "out-of-memory"
 *   ERR_INTERNAL  "inflate-failed"       zlib broke its own contract (a bug)
 * max_inflated bounds what gzip/zlib produce (a BOM in it included); a plain
 * body is not inflated and is bounded by the caller's body limit instead.
 * Offsets are body byte offsets; a problem found in the inflated text (NUL,
 * UTF-16 BOM) has offset -1 and names the inflated offset in the detail. A
 * body that is the single byte 1f (half a gzip magic) is "truncated-body".
 */
int decode_body(const unsigned char *body, size_t len, size_t max_inflated, char **text,
                size_t *text_len, enum decode_encoding *encoding, struct err *err);

/*
 * Parses JSON text into a new value (caller owns it: json_decref). The top
 * level may be any JSON value. Duplicate object keys are rejected. One
 * leniency that real DSON files need: a stray comma before a closing ] or }
 * is tolerated: when the first parse stops at one, every such comma is dropped
 * in one string-aware pass and the text parsed again (two parses at most).
 * Of `limits` (borrowed) it reads json_depth, json_values and parse_bytes.
 * Errors:
 *   ERR_INVALID "json-too-deep"         nesting beyond json_depth (offset = where)
 *   ERR_TOO_LARGE "too-many-json-values" more than json_values values; offset =
 *                                       the first byte of the first value past
 *                                       the limit; extra "limit_values"
 *   ERR_TOO_LARGE "parse-too-large"     jansson would allocate more than
 *                                       parse_bytes; extra "limit_bytes"
 *   ERR_INVALID "invalid-json"          parse error; offset, and extra members
 *                                       "line" and "column" (1-based)
 *   ERR_INTERNAL "out-of-memory"        malloc failed, during the parse or not
 *   ERR_UNAVAILABLE "draining"          the process is stopping (stop.h): the
 *                                       parse gave up
 * Offsets are byte offsets in `text`, also after a dropped comma; for
 * "invalid-json" it is jansson's position, just past the offending token.
 * Duplicate keys are "invalid-json" too. json_depth counts arrays and objects
 * ("[[1]]" is 2) and is capped at 2047, the most jansson itself accepts.
 * Values are counted ("[1,\"a\",{\"k\":null}]" is 5: the array, 1, "a", the
 * object and null; the key is not) and depth checked in one flat scan of the
 * text before jansson runs, so text past either limit costs no allocation.
 * parse_bytes is charged for every block jansson asks for, as glibc's malloc
 * sizes it (8 bytes of header, rounded up to 16, 32 at least); frees during
 * the parse are not subtracted, so the charge bounds the peak from above.
 * It bounds each of the (at most two) parses, not their sum.
 */
int decode_json(const char *text, size_t len, const struct limits *limits, json_t **out,
                struct err *err);

/* The deepest nesting decode_json lets through: jansson counts every value
 * on the path, the innermost scalar too, against JSON_PARSER_MAX_DEPTH, so
 * one level fewer of arrays and objects is what it is guaranteed to accept. */
#ifdef JSON_PARSER_MAX_DEPTH
#define DECODE_MAX_DEPTH ((unsigned)JSON_PARSER_MAX_DEPTH - 1u)
#else
#define DECODE_MAX_DEPTH 2047u
#endif

/*
 * decode_json's flat scan of depth and values, fed in pieces: jstream goes
 * on with it where a text stops being JSON, so that both refuse a text for
 * the same limit at the same byte. Start from zero with the two limits set
 * (depth_limit at most DECODE_MAX_DEPTH); jstream starts it from where its
 * tokenizer was. Strings are read as jansson's lexer reads them (a
 * backslash takes the next byte), and a string right after `{` or after a
 * comma inside an object is a key, which is not a value.
 */
struct decode_shape {
    unsigned depth_limit;
    size_t value_limit;
    unsigned depth;
    size_t values;
    uint64_t is_object[(DECODE_MAX_DEPTH + 64u) / 64u]; /* bit d: level d+1 is an object */
    bool key_next;                                      /* a string here would be an object key */
    bool in_string;                                     /* inside a string... */
    bool escaped;                                       /* ...whose next byte a backslash takes */
    bool in_token;                                      /* inside a number or a literal */
};

/*
 * Scans the next `len` bytes of the text, the first of them at byte
 * `offset` of the whole. Returns 0, or -1: ERR_INVALID "json-too-deep"
 * (depth past depth_limit) or ERR_TOO_LARGE "too-many-json-values" (extra
 * "limit_values"), offset = the byte, as decode_json reports them.
 */
int decode_shape_scan(struct decode_shape *shape, const char *text, size_t len, size_t offset,
                      struct err *err);

/*
 * The malloc that decode installs for jansson: malloc, charged to the
 * calling thread's parse when one is running. For allocation functions that
 * wrap it (see above); returns NULL when the parse's budget is spent or
 * malloc fails.
 */
void *decode_jansson_malloc(size_t size);

/*
 * What jansson may allocate on this thread while a budget is entered: each
 * request is charged as decode_json charges it (frees are not given back),
 * and one that would pass `limit` is refused (jansson then returns NULL).
 * decode_json uses one per parse; jstream one per kept value.
 */
struct decode_budget {
    size_t limit;
    size_t used;  /* charged so far */
    bool refused; /* a request would have passed the limit */
    bool failed;  /* malloc itself returned NULL */
    bool stopped; /* refused because the process is stopping (stop.h) */
};

/* Charges this thread's jansson allocations to `budget` (borrowed; NULL:
 * to none) from now on; returns the budget that was entered before. */
struct decode_budget *decode_budget_enter(struct decode_budget *budget);

/*
 * Sets err for a budget that refused or failed a request and returns -1:
 * ERR_TOO_LARGE "parse-too-large" (extra "limit_bytes") or ERR_INTERNAL
 * "out-of-memory"; returns 0 (err untouched) when neither happened.
 */
int decode_budget_error(const struct decode_budget *budget, struct err *err);

/*
 * Reads `text` (NUL-terminated), which must be exactly one number as JSON
 * writes it (RFC 8259: an optional '-', digits with no leading zero, then an
 * optional fraction and exponent; nothing before or after), into *out. This
 * is the grammar of a number in a POSTed body, so that query parameters that
 * are numbers accept what the body accepts and no more: strtod's hex
 * ("0x10"), "inf", "nan", a leading '+' or space, ".5" and "5." are refused.
 * A magnitude past the double range is refused (jansson refuses it too); one
 * below it reads as strtod rounds it, to 0 or a subnormal, as in a body.
 * Returns 0, or -1 with *out untouched; the caller names the field.
 */
int decode_json_number(const char *text, double *out);

#endif
