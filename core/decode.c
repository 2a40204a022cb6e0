/*
 * decode: from the bytes of an upload to a JSON value, within the limits.
 *
 * An upload is hostile until proven otherwise, so every step is bounded
 * before it does work proportional to what the sender controls: inflation
 * stops the moment the output would pass the cap (a gzip bomb costs us at
 * most the cap), nesting and the number of values are measured by a flat
 * scan before jansson, which recurses once per level and allocates for each
 * value, ever sees the text, and what jansson does allocate is counted.
 */
#define ZLIB_CONST
#include "decode.h"

#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

#include "stop.h"

/* zlib counts in uInt; larger bodies are fed to it in pieces of this size. */
#define ZCHUNK ((size_t)1 << 30)
/* First guess at the inflated size when the body gives no better hint. */
#define INFLATE_MIN_START ((size_t)64 << 10)
/* Trailing commas tolerated per document. They are all dropped in one pass
 * once the first is found, so a document costs at most two parses. */
#define MAX_COMMA_FIXES 65536u

/* err_set, plus the offset, in one expression so that callers can return it. */
static int fail_at(struct err *err, enum err_kind kind, const char *code, long long offset,
                   const char *fmt, ...) __attribute__((format(printf, 5, 6)));

static int fail_at(struct err *err, enum err_kind kind, const char *code, long long offset,
                   const char *fmt, ...)
{
    char detail[sizeof err->detail];
    va_list ap;
    if (err == NULL)
        return -1;
    va_start(ap, fmt);
    (void)vsnprintf(detail, sizeof detail, fmt, ap);
    va_end(ap);
    err_set(err, kind, code, "%s", detail);
    err_set_offset(err, offset);
    return -1;
}

const char *decode_encoding_name(enum decode_encoding encoding)
{
    switch (encoding) {
    case DECODE_PLAIN:
        return "plain";
    case DECODE_GZIP:
        return "gzip";
    case DECODE_ZLIB:
        return "zlib";
    }
    /* Only a bug gets here; a string still beats a NULL in a log line. */
    return "unknown";
}

static bool is_json_space(unsigned char c)
{
    return c == ' ' || c == '\t' || c == '\n' || c == '\r';
}

/*
 * The checks shared by plain bodies and inflated text: refuses what jansson
 * would misread (UTF-16/32, NUL bytes) and what holds no JSON at all, and
 * tells where the text starts past a UTF-8 BOM. `input` says whether offsets
 * in `p` are offsets in the request body (plain) or only in the inflated
 * text, which the caller cannot map back to body bytes.
 */
static int check_text(const unsigned char *p, size_t len, bool input, const char *what,
                      size_t *start, struct err *err)
{
    long long where = input ? 0 : -1;
    const char *bom = NULL;

    /* UTF-32 first: its little-endian BOM begins with the UTF-16 one. */
    if (len >= 4 && p[0] == 0x00 && p[1] == 0x00 && p[2] == 0xFE && p[3] == 0xFF)
        bom = "UTF-32BE";
    else if (len >= 4 && p[0] == 0xFF && p[1] == 0xFE && p[2] == 0x00 && p[3] == 0x00)
        bom = "UTF-32LE";
    else if (len >= 2 && p[0] == 0xFF && p[1] == 0xFE)
        bom = "UTF-16LE";
    else if (len >= 2 && p[0] == 0xFE && p[1] == 0xFF)
        bom = "UTF-16BE";
    if (bom != NULL)
        return fail_at(err, ERR_INVALID, "unsupported-encoding", where,
                       "the %s starts at byte 0 with a %s byte order mark; only UTF-8 is accepted",
                       what, bom);

    size_t skip = len >= 3 && p[0] == 0xEF && p[1] == 0xBB && p[2] == 0xBF ? 3 : 0;
    const unsigned char *nul = memchr(p + skip, 0, len - skip);
    if (nul != NULL) {
        size_t at = (size_t)(nul - p);
        return fail_at(err, ERR_INVALID, "unsupported-encoding", input ? (long long)at : -1,
                       "the %s has a NUL byte at byte %zu; UTF-16/UTF-32 without a byte order "
                       "mark, or binary data, is not accepted",
                       what, at);
    }

    size_t i = skip;
    while (i < len && is_json_space(p[i]))
        i++;
    if (i == len)
        return fail_at(err, ERR_INVALID, "empty-body", -1,
                       "the %s holds no JSON text: its %zu bytes are only a byte order mark "
                       "and whitespace",
                       what, len);
    *start = skip;
    return 0;
}

/* DSON text deflates about 4-6:1, so 4x the body saves most of the regrowth
 * without reserving much more than the text will need. */
static size_t initial_capacity(size_t len, size_t max_inflated)
{
    size_t cap = len <= SIZE_MAX / 4 ? len * 4 : SIZE_MAX;
    if (cap < INFLATE_MIN_START)
        cap = INFLATE_MIN_START;
    return cap < max_inflated ? cap : max_inflated;
}

/*
 * Inflates a gzip (any number of members) or zlib stream into a buffer that
 * never holds more than max_inflated bytes. When the buffer is full, inflate
 * is given a one-byte scratch target: whatever it writes there is proof that
 * the output would pass the cap, while a stream that ends exactly at the cap
 * still finishes its trailer into it without writing.
 */
static int inflate_body(const unsigned char *body, size_t len, enum decode_encoding encoding,
                        size_t max_inflated, unsigned char **out, size_t *out_len, struct err *err)
{
    const char *name = decode_encoding_name(encoding);
    z_stream zs;
    bool zs_ready = false;
    unsigned char *buf = NULL;
    unsigned char scratch;
    size_t cap, used = 0, fed = 0;
    unsigned members = 0;
    int rc = -1;

    memset(&zs, 0, sizeof zs);
    /* The buffer carries one more byte for the NUL. */
    if (max_inflated > SIZE_MAX - 1)
        max_inflated = SIZE_MAX - 1;
    cap = initial_capacity(len, max_inflated);
    buf = malloc(cap + 1);
    if (buf == NULL) {
        err_nomem(err);
        goto out;
    }
    if (inflateInit2(&zs, encoding == DECODE_GZIP ? 15 + 16 : 15) != Z_OK) {
        err_nomem(err);
        goto out;
    }
    zs_ready = true;

    for (;;) {
        if (zs.avail_in == 0 && fed < len) {
            size_t piece = len - fed < ZCHUNK ? len - fed : ZCHUNK;
            zs.next_in = body + fed;
            zs.avail_in = (uInt)piece;
            fed += piece;
        }
        if (used == cap && cap < max_inflated) {
            size_t grown = cap <= max_inflated / 2 ? cap * 2 : max_inflated;
            unsigned char *bigger = realloc(buf, grown + 1);
            if (bigger == NULL) {
                err_nomem(err);
                goto out;
            }
            buf = bigger;
            cap = grown;
        }

        unsigned char *target = used < cap ? buf + used : &scratch;
        size_t room = used < cap ? cap - used : 1;
        if (room > ZCHUNK)
            room = ZCHUNK;
        zs.next_out = target;
        zs.avail_out = (uInt)room;
        int zr = inflate(&zs, Z_NO_FLUSH);
        size_t produced = room - zs.avail_out;
        size_t at = fed - zs.avail_in; /* body bytes consumed so far */

        if (target == &scratch && produced > 0) {
            fail_at(err, ERR_TOO_LARGE, "inflated-too-large", (long long)at,
                    "the %s body inflates to more than the limit of %zu bytes (passed while "
                    "reading input byte %zu)",
                    name, max_inflated, at);
            goto out;
        }
        if (target != &scratch)
            used += produced;

        switch (zr) {
        case Z_OK:
            continue;
        case Z_STREAM_END:
            members++;
            if (at == len)
                break;
            /* gzip(1) reads on when another member follows; a zlib stream has no
             * such thing, and anything else after the end is not ours to guess. */
            if (encoding == DECODE_GZIP && body[at] == 0x1f) {
                if (inflateReset(&zs) != Z_OK) {
                    fail_at(err, ERR_INTERNAL, "inflate-failed", (long long)at,
                            "inflateReset failed at input byte %zu", at);
                    goto out;
                }
                continue;
            }
            if (encoding == DECODE_GZIP)
                fail_at(err, ERR_INVALID, "corrupt-body", (long long)at,
                        "%zu bytes that are not a gzip member follow member %u, at input "
                        "byte %zu",
                        len - at, members, at);
            else
                fail_at(err, ERR_INVALID, "corrupt-body", (long long)at,
                        "%zu bytes of trailing data follow the end of the zlib stream at "
                        "input byte %zu",
                        len - at, at);
            goto out;
        case Z_BUF_ERROR:
            /* Output room is always given, so no progress means no more input. */
            if (zs.avail_in == 0 && fed == len) {
                fail_at(err, ERR_INVALID, "truncated-body", (long long)len,
                        "the %s stream ends early: input byte %zu is the end of the body but "
                        "the stream is not finished",
                        name, len);
                goto out;
            }
            fail_at(err, ERR_INTERNAL, "inflate-failed", (long long)at,
                    "inflate made no progress at input byte %zu", at);
            goto out;
        case Z_NEED_DICT:
            fail_at(err, ERR_INVALID, "corrupt-body", (long long)at,
                    "the zlib stream asks for a preset dictionary at input byte %zu", at);
            goto out;
        case Z_DATA_ERROR:
            fail_at(err, ERR_INVALID, "corrupt-body", (long long)at,
                    "the %s stream is corrupt (detected at input byte %zu): %s", name, at,
                    zs.msg != NULL ? zs.msg : "invalid data");
            goto out;
        case Z_MEM_ERROR:
            err_nomem(err);
            goto out;
        default:
            fail_at(err, ERR_INTERNAL, "inflate-failed", (long long)at,
                    "inflate returned %d at input byte %zu", zr, at);
            goto out;
        }
        break;
    }

    size_t start = 0;
    if (check_text(buf, used, false, "inflated text", &start, err) != 0)
        goto out;
    if (start > 0) {
        memmove(buf, buf + start, used - start);
        used -= start;
    }
    buf[used] = '\0';
    /* The early guess may be far above the text; give the surplus back. */
    if (cap - used > used / 4 + INFLATE_MIN_START) {
        unsigned char *fitted = realloc(buf, used + 1);
        if (fitted != NULL)
            buf = fitted;
    }
    *out = buf;
    *out_len = used;
    buf = NULL;
    rc = 0;
out:
    if (zs_ready)
        inflateEnd(&zs);
    free(buf);
    return rc;
}

int decode_body(const unsigned char *body, size_t len, size_t max_inflated, char **text,
                size_t *text_len, enum decode_encoding *encoding, struct err *err)
{
    if (len == 0)
        return fail_at(err, ERR_INVALID, "empty-body", -1, "the body is empty (0 bytes)");

    enum decode_encoding found = DECODE_PLAIN;
    if (len >= 2 && body[0] == 0x1f && body[1] == 0x8b)
        found = DECODE_GZIP;
    else if (len >= 2 && body[0] == 0x78 && ((unsigned)body[0] * 256u + body[1]) % 31u == 0)
        found = DECODE_ZLIB;
    else if (len == 1 && body[0] == 0x1f)
        /* Half a gzip magic: a cut-off gzip upload, not JSON that starts with 0x1f. */
        return fail_at(err, ERR_INVALID, "truncated-body", 1,
                       "the body ends at input byte 1, inside the gzip magic");

    if (found != DECODE_PLAIN) {
        unsigned char *inflated = NULL;
        size_t inflated_len = 0;
        if (inflate_body(body, len, found, max_inflated, &inflated, &inflated_len, err) != 0)
            return -1;
        *text = (char *)inflated;
        *text_len = inflated_len;
        *encoding = found;
        return 0;
    }

    size_t start = 0;
    if (check_text(body, len, true, "body", &start, err) != 0)
        return -1;
    char *copy = malloc(len - start + 1);
    if (copy == NULL)
        return err_nomem(err);
    memcpy(copy, body + start, len - start);
    copy[len - start] = '\0';
    *text = copy;
    *text_len = len - start;
    *encoding = DECODE_PLAIN;
    return 0;
}

/* The bytes that may continue a number or a literal once it has started. */
static bool is_token_byte(unsigned char c)
{
    return (c >= '0' && c <= '9') || ((c | 0x20) >= 'a' && (c | 0x20) <= 'z') || c == '.' ||
           c == '+' || c == '-';
}

/*
 * Where the string whose first content byte is `from` ends: the offset of
 * its closing quote, or `len` when it has none. A quote preceded by an odd
 * run of backslashes is escaped: that is jansson's lexer, where a backslash
 * always takes the next byte. memchr finds the quotes; each backslash is
 * looked at once, so the whole scan stays linear.
 */
static size_t string_end(const char *text, size_t len, size_t from)
{
    size_t i = from;
    while (i < len) {
        const char *quote = memchr(text + i, '"', len - i);
        if (quote == NULL)
            break;
        size_t at = (size_t)(quote - text), slashes = 0;
        while (at - slashes > from && text[at - slashes - 1] == '\\')
            slashes++;
        if (slashes % 2 == 0)
            return at;
        i = at + 1;
    }
    return len;
}

/* string_end for a scan in pieces, from text[i] inside a string: when the
 * piece ends first, shape->escaped says whether a backslash takes the next
 * piece's first byte. */
static size_t shape_string_end(struct decode_shape *shape, const char *text, size_t len, size_t i)
{
    if (shape->escaped) {
        shape->escaped = false;
        i++;
    }
    size_t end = string_end(text, len, i);
    if (end < len) {
        shape->in_string = false;
        return end;
    }
    size_t slashes = 0; /* text[i] is not escaped: the run is counted from there */
    while (len - slashes > i && text[len - slashes - 1] == '\\')
        slashes++;
    shape->escaped = slashes % 2 == 1;
    return len;
}

/*
 * One flat scan, so that a hostile `[[[[...` or `[],[],[],...` is refused in
 * linear time, constant stack and no allocation. Wherever jansson is still
 * parsing, the depth and the count here are at least jansson's (exactly,
 * for valid JSON); once it would stop at an error, what follows only makes
 * the count larger, never smaller.
 */
int decode_shape_scan(struct decode_shape *shape, const char *text, size_t len, size_t offset,
                      struct err *err)
{
    /* In locals, which the compiler need not reload after every read of
     * `text` (a char may alias them); written back once at the end. */
    unsigned depth = shape->depth;
    size_t values = shape->values;
    bool key_next = shape->key_next;
    int rc = 0;
    size_t i = 0;
    /* Where the last piece ended inside a string or a token; within the
     * loop, only the piece's end leaves one open. */
    if (shape->in_string) {
        i = shape_string_end(shape, text, len, 0);
        if (i < len)
            i++; /* past the closing quote */
    } else if (shape->in_token) {
        while (i < len && is_token_byte((unsigned char)text[i]))
            i++;
        shape->in_token = i == len;
    }
    for (; i < len; i++) {
        unsigned char c = (unsigned char)text[i];
        size_t at = offset + i;
        bool value = true;
        switch (c) {
        case '"':
            value = !key_next;
            key_next = false;
            shape->in_string = true;
            i = shape_string_end(shape, text, len, i + 1);
            break;
        case '[':
        case '{':
            if (depth == shape->depth_limit) {
                rc = fail_at(err, ERR_INVALID, "json-too-deep", (long long)at,
                             "JSON nesting passes the depth limit of %u at byte %zu ('%c')",
                             shape->depth_limit, at, c);
                goto out;
            }
            if (c == '{')
                shape->is_object[depth / 64] |= (uint64_t)1 << (depth % 64);
            else
                shape->is_object[depth / 64] &= ~((uint64_t)1 << (depth % 64));
            depth++;
            key_next = c == '{';
            break;
        case ']':
        case '}':
            /* Unbalanced closers are jansson's to report, with its message. */
            if (depth > 0)
                depth--;
            key_next = false;
            value = false;
            break;
        case ',':
            key_next =
                depth > 0 && ((shape->is_object[(depth - 1) / 64] >> ((depth - 1) % 64)) & 1);
            value = false;
            break;
        case '-':
        case '0':
        case '1':
        case '2':
        case '3':
        case '4':
        case '5':
        case '6':
        case '7':
        case '8':
        case '9':
        case 't':
        case 'f':
        case 'n':
            /* A number or a literal, counted once however long it is. */
            while (i + 1 < len && is_token_byte((unsigned char)text[i + 1]))
                i++;
            shape->in_token = i + 1 == len; /* it may go on in the next piece */
            key_next = false;
            break;
        default:
            /* Blanks, colons, and bytes jansson will refuse. */
            value = false;
            break;
        }
        if (value && ++values > shape->value_limit) {
            rc = fail_at(err, ERR_TOO_LARGE, "too-many-json-values", (long long)at,
                         "the JSON text holds more than the limit of %zu values "
                         "(--max-json-values): value %zu starts at byte %zu",
                         shape->value_limit, values, at);
            err_add_extra(err, "limit_values", json_integer((json_int_t)shape->value_limit));
            goto out;
        }
    }
out:
    shape->depth = depth;
    shape->values = values;
    shape->key_next = key_next;
    return rc;
}

/*
 * When jansson stops at a ] or } (its position is one past the token) and the
 * previous non-blank byte is a comma, that comma is the stray one real DSON
 * exporters leave behind. Only syntax errors qualify: an unterminated string
 * or bad UTF-8 can also leave a ']' just before the position, inside a string.
 */
static bool find_stray_comma(const char *text, size_t len, const json_error_t *jerr, size_t *comma)
{
    if (json_error_code(jerr) != json_error_invalid_syntax)
        return false;
    if (jerr->position < 1 || (size_t)jerr->position > len)
        return false;
    size_t i = (size_t)jerr->position - 1;
    if (text[i] != ']' && text[i] != '}')
        return false;
    while (i > 0) {
        unsigned char c = (unsigned char)text[--i];
        if (is_json_space(c))
            continue;
        if (c != ',')
            return false;
        *comma = i;
        return true;
    }
    return false;
}

/* Maps an offset in the comma-stripped copy back to the caller's text. */
static size_t original_offset(size_t offset, const size_t *removed, unsigned n_removed)
{
    for (unsigned k = 0; k < n_removed && removed[k] <= offset; k++)
        offset++;
    return offset;
}

static int invalid_json(const char *text, size_t len, const json_error_t *jerr,
                        const size_t *removed, unsigned n_removed, struct err *err)
{
    size_t position = jerr->position < 0 ? 0 : (size_t)jerr->position;
    size_t offset = original_offset(position, removed, n_removed);
    long long line = jerr->line < 1 ? 1 : jerr->line;
    long long column = jerr->column;

    if (offset > len)
        offset = len;
    /* Dropped commas never held a newline, so only the column can be off, by
     * one for each comma dropped earlier on the same line. */
    size_t line_start = offset;
    while (line_start > 0 && text[line_start - 1] != '\n')
        line_start--;
    for (unsigned k = 0; k < n_removed; k++)
        if (removed[k] >= line_start && removed[k] < offset)
            column++;
    if (column < 1)
        column = 1;

    fail_at(err, ERR_INVALID, "invalid-json", (long long)offset,
            "invalid JSON at byte %zu (line %lld, column %lld): %s", offset, line, column,
            jerr->text);
    err_add_extra(err, "line", json_integer(line));
    err_add_extra(err, "column", json_integer(column));
    return -1;
}

/*
 * Copies `text` without every comma that stands (blanks aside) just before a
 * ']' or '}' outside a string: the stray commas of real DSON exporters.
 * *removed gets their offsets in `text`, ascending (new array).
 */
static int drop_stray_commas(const char *text, size_t len, char **out, size_t *out_len,
                             size_t **removed, unsigned *n_removed, struct err *err)
{
    char *copy = malloc(len + 1);
    size_t *offsets = NULL, capacity = 0, used = 0, count = 0;
    if (copy == NULL)
        return err_nomem(err);
    for (size_t i = 0; i < len; i++) {
        char c = text[i];
        if (c == '"') {
            /* A string, up to its closing quote, is copied as it stands. */
            size_t end = string_end(text, len, i + 1);
            size_t n = (end < len ? end + 1 : len) - i;
            memcpy(copy + used, text + i, n);
            used += n;
            i += n - 1;
            continue;
        }
        if (c == ',') {
            size_t next = i + 1;
            while (next < len && is_json_space((unsigned char)text[next]))
                next++;
            if (next < len && (text[next] == ']' || text[next] == '}') && count < MAX_COMMA_FIXES) {
                if (count == capacity) {
                    capacity = capacity == 0 ? 16 : capacity * 2;
                    size_t *bigger = realloc(offsets, capacity * sizeof *bigger);
                    if (bigger == NULL) {
                        free(copy);
                        free(offsets);
                        return err_nomem(err);
                    }
                    offsets = bigger;
                }
                offsets[count++] = i;
                continue;
            }
        }
        copy[used++] = c;
    }
    copy[used] = '\0';
    *out = copy;
    *out_len = used;
    *removed = offsets;
    *n_removed = (unsigned)count;
    return 0;
}

/*
 * What one parse may allocate, and what became of its requests. jansson
 * takes a single, process-wide pair of allocation functions, so the budget
 * of the parse running on this thread is found through a thread-local
 * pointer; other threads, and this one outside decode_json, allocate freely.
 */
static _Thread_local struct decode_budget *current_budget;

struct decode_budget *decode_budget_enter(struct decode_budget *budget)
{
    struct decode_budget *before = current_budget;
    current_budget = budget;
    return before;
}

int decode_budget_error(const struct decode_budget *budget, struct err *err)
{
    if (budget->stopped)
        return stop_check(err);
    if (budget->refused) {
        err_set(err, ERR_TOO_LARGE, "parse-too-large",
                "parsing the JSON text takes more than the limit of %zu bytes of memory "
                "(--max-parse-bytes)",
                budget->limit);
        err_add_extra(err, "limit_bytes", json_integer((json_int_t)budget->limit));
        return -1;
    }
    if (budget->failed) {
        err_set(err, ERR_INTERNAL, "out-of-memory",
                "out of memory while parsing the JSON text (after %zu bytes)", budget->used);
        return -1;
    }
    return 0;
}

/* The heap a request takes in glibc: an 8-byte header, rounded up to 16
 * bytes, 32 at least; close enough to what RSS sees for any malloc. */
static size_t block_cost(size_t size)
{
    if (size > SIZE_MAX - 64)
        return SIZE_MAX;
    size_t cost = (size + 8 + 15) & ~(size_t)15;
    return cost < 32 ? 32 : cost;
}

void *decode_jansson_malloc(size_t size)
{
    struct decode_budget *budget = current_budget;
    if (budget != NULL) {
        /* jansson has no other way to be told to give up a long parse. */
        if (stop_requested()) {
            budget->stopped = true;
            return NULL;
        }
        size_t cost = block_cost(size);
        if (cost > budget->limit - budget->used) {
            budget->refused = true;
            return NULL;
        }
        budget->used += cost;
    }
    void *block = malloc(size);
    if (block == NULL && budget != NULL)
        budget->failed = true;
    return block;
}

/* Installed before main, while there is one thread: jansson reads its
 * allocation functions without a lock, so replacing them later would race
 * with any thread already using jansson. */
__attribute__((constructor)) static void install_jansson_malloc(void)
{
    json_set_alloc_funcs(decode_jansson_malloc, free);
}

/* json_loadb, its allocations charged to `budget` (reset first). jansson
 * frees what it built when it fails, so a failed parse leaves nothing. */
static json_t *parse_counted(const char *text, size_t len, size_t limit,
                             struct decode_budget *budget, json_error_t *jerr)
{
    *budget = (struct decode_budget){.limit = limit};
    current_budget = budget;
    json_t *value = json_loadb(text, len, JSON_REJECT_DUPLICATES | JSON_DECODE_ANY, jerr);
    current_budget = NULL;
    return value;
}

/*
 * Why a parse that returned NULL failed, when memory is the reason: jansson
 * reports some failed allocations as json_error_out_of_memory and returns
 * NULL from others with no error set at all (an "invalid-json" at byte 0
 * with an empty message), so the budget's own record comes first.
 */
static bool memory_failure(const struct decode_budget *budget, const json_error_t *jerr,
                           struct err *err)
{
    if (budget->stopped) {
        stop_check(err);
        return true;
    }
    if (budget->refused) {
        err_set(err, ERR_TOO_LARGE, "parse-too-large",
                "parsing the JSON text takes more than the limit of %zu bytes of memory "
                "(--max-parse-bytes)",
                budget->limit);
        err_add_extra(err, "limit_bytes", json_integer((json_int_t)budget->limit));
        return true;
    }
    if (budget->failed || json_error_code(jerr) == json_error_out_of_memory) {
        err_set(err, ERR_INTERNAL, "out-of-memory",
                "out of memory while parsing the JSON text (after %zu bytes)", budget->used);
        return true;
    }
    return false;
}

int decode_json(const char *text, size_t len, const struct limits *limits, json_t **out,
                struct err *err)
{
    /* jansson's own ceiling would answer "invalid-json"; ours answers first. */
    struct decode_shape shape = {.depth_limit = limits->json_depth < DECODE_MAX_DEPTH
                                                    ? limits->json_depth
                                                    : DECODE_MAX_DEPTH,
                                 .value_limit = limits->json_values};
    char *copy = NULL; /* private text once the stray commas are dropped */
    size_t copy_len = 0;
    size_t *removed = NULL; /* offsets in `text`, ascending */
    unsigned n_removed = 0;
    json_t *value = NULL;
    struct decode_budget budget;
    json_error_t jerr;
    size_t comma;
    int rc = -1;

    if (decode_shape_scan(&shape, text, len, 0, err) != 0)
        goto out;
    value = parse_counted(text, len, limits->parse_bytes, &budget, &jerr);
    if (value == NULL && memory_failure(&budget, &jerr, err))
        goto out;
    if (value == NULL && find_stray_comma(text, len, &jerr, &comma)) {
        if (drop_stray_commas(text, len, &copy, &copy_len, &removed, &n_removed, err) != 0)
            goto out;
        value = parse_counted(copy, copy_len, limits->parse_bytes, &budget, &jerr);
        if (value == NULL && memory_failure(&budget, &jerr, err))
            goto out;
    }
    if (value == NULL) {
        if (json_error_code(&jerr) == json_error_stack_overflow) {
            /* Unreachable while decode_shape_scan holds; kept so that a jansson built
             * with a lower ceiling still answers with the right code. */
            size_t at =
                original_offset(jerr.position > 0 ? (size_t)jerr.position : 0, removed, n_removed);
            fail_at(err, ERR_INVALID, "json-too-deep", (long long)at,
                    "JSON nesting passes jansson's depth limit near byte %zu", at);
        } else {
            invalid_json(text, len, &jerr, removed, n_removed, err);
        }
        goto out;
    }
    *out = value;
    rc = 0;
out:
    free(copy);
    free(removed);
    return rc;
}

static bool is_digit(char c)
{
    return c >= '0' && c <= '9';
}

int decode_json_number(const char *text, double *out)
{
    /* The grammar is checked here, not left to strtod, which also reads hex,
     * inf, nan, a '+', leading space and the current locale's decimal point. */
    const char *p = text;
    if (p == NULL)
        return -1;
    if (*p == '-')
        p++;
    if (*p == '0')
        p++;
    else if (*p >= '1' && *p <= '9')
        while (is_digit(*p))
            p++;
    else
        return -1;
    if (*p == '.') {
        p++;
        if (!is_digit(*p))
            return -1;
        while (is_digit(*p))
            p++;
    }
    if (*p == 'e' || *p == 'E') {
        p++;
        if (*p == '+' || *p == '-')
            p++;
        if (!is_digit(*p))
            return -1;
        while (is_digit(*p))
            p++;
    }
    if (*p != '\0')
        return -1;
    char *end = NULL;
    double value = strtod(text, &end);
    if (end != p || !isfinite(value))
        return -1;
    *out = value;
    return 0;
}
