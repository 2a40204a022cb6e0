/*
 * jstream: a push tokenizer over JSON text that arrives in pieces.
 *
 * The grammar is checked by a small state machine (what may come next) and
 * tokens by scanners that run over the piece at hand; a token cut off at the
 * end of a piece is either carried in a buffer (numbers and literals, which
 * are short) or continued from its saved state (strings, which are not).
 * Skipped text costs one pass over its bytes and no allocation, apart from
 * the keys of open objects, which duplicate keys are checked against (in
 * skipped objects too: jansson refuses them anywhere).
 */
#include "jstream.h"

#include <assert.h>
#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "decode.h"
#include "hex.h"

/* jansson's own ceiling; decode_json caps json_depth the same way. */
#define JSTREAM_MAX_DEPTH DECODE_MAX_DEPTH
/* Stray commas tolerated per text, as decode_json tolerates them. */
#define MAX_STRAY_COMMAS 65536u
/* Objects with more keys than this get a hash index for duplicate checks. */
#define LINEAR_KEYS 8u
/* A literal is at most "false"; one byte more proves it is none. */
#define LITERAL_MAX 6u

enum expect {
    X_VALUE,             /* top level */
    X_VALUE_OR_CLOSE,    /* after [ */
    X_VALUE_AFTER_COMMA, /* in an array after a comma: a value, or a stray ] */
    X_KEY_OR_CLOSE,      /* after { */
    X_KEY_AFTER_COMMA,   /* in an object after a comma: a key, or a stray } */
    X_COLON,
    X_COMMA_OR_CLOSE,
    X_END
};

enum token { T_NONE, T_STRING, T_NUMBER, T_LITERAL };

enum string_state { S_NORMAL, S_ESCAPE, S_HEX, S_LOW_BACKSLASH, S_LOW_U, S_UTF8 };

/* Where decode_json's flat scan would be at the byte where the text was
 * found not to be JSON: in plain text, inside a string, inside a number or
 * literal, or just past an object key. */
enum resume_mode { R_NORMAL, R_STRING, R_TOKEN, R_AFTER_KEY };

/* One key of an open skipped or descended object. */
struct key_entry {
    size_t offset; /* in the key arena */
    uint32_t len;
    uint32_t hash;
};

struct level {
    unsigned char mode; /* enum jstream_action of this container */
    bool is_object;
    bool unit_root; /* built, and its parent is not: done() gets it */
    json_t *value;  /* the container being built (mode BUILD) */
    size_t children;
    size_t key_base;   /* arena bytes below this level's keys */
    size_t entry_base; /* entries below this level's keys */
    uint32_t *index;   /* open-addressed positions in entries, + 1; or NULL */
    size_t index_size; /* slots; a power of two */
};

struct buffer {
    char *data;
    size_t len, cap;
};

struct jstream {
    const struct limits *limits;
    const struct jstream_hooks *hooks;
    void *ctx;
    unsigned depth_limit;

    struct level *levels;
    unsigned depth, levels_cap;
    enum expect expect;

    size_t offset;     /* bytes before the current piece */
    size_t line;       /* 1-based */
    size_t line_start; /* offset of the current line's first byte */
    size_t values;
    unsigned stray_commas;

    /* The token in progress. */
    enum token token;
    size_t token_start;
    unsigned char value_mode; /* mode of the scalar being read */
    bool value_unit_root;
    struct buffer carry; /* a number or literal cut by the end of a piece */

    /* Strings */
    enum string_state str_state;
    bool str_key, str_collect;
    unsigned hex_count;
    uint32_t hex_value, high;
    unsigned utf8_need;
    unsigned char utf8_lo, utf8_hi;
    struct buffer str;

    /* Keys of open objects: the arena holds their bytes, entries their
     * places; both are stacks that a closing object pops. */
    struct buffer arena;
    struct key_entry *entries;
    size_t entry_count, entry_cap;

    struct decode_budget budget; /* of the value being built */
    bool building;

    /*
     * decode_json measures depth and values over the whole text before it
     * parses, so a text that is not JSON but passes a limit later on is
     * refused for the limit. After "invalid-json" the stream goes on with
     * that flat scan (the tail), keeping the refusal for finish.
     */
    size_t resume; /* where in the piece the tail scan starts */
    enum resume_mode resume_mode;
    bool tail;
    struct err refusal; /* the first refusal, or the tail's limit */
    bool refused, final;
    struct decode_shape tail_shape; /* decode_json's own scan, continued */
};

/* ------------------------------------------------------------ errors */

static int fail(struct jstream *s, struct err *err, enum err_kind kind, const char *code, size_t at,
                const char *fmt, ...) __attribute__((format(printf, 6, 7)));

static int fail(struct jstream *s, struct err *err, enum err_kind kind, const char *code, size_t at,
                const char *fmt, ...)
{
    char detail[sizeof err->detail];
    va_list ap;
    (void)s;
    va_start(ap, fmt);
    (void)vsnprintf(detail, sizeof detail, fmt, ap);
    va_end(ap);
    err_set(err, kind, code, "%s", detail);
    err_set_offset(err, (long long)at);
    return -1;
}

/* "invalid-json" at byte `at`, with its line and column. The line is known
 * for bytes on the current line only; a token that began on an earlier line
 * cannot span one, as JSON tokens hold no raw newline. */
static int invalid_json(struct jstream *s, struct err *err, size_t at, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

static int invalid_json(struct jstream *s, struct err *err, size_t at, const char *fmt, ...)
{
    char what[256];
    va_list ap;
    va_start(ap, fmt);
    (void)vsnprintf(what, sizeof what, fmt, ap);
    va_end(ap);
    long long column = at >= s->line_start ? (long long)(at - s->line_start) + 1 : 1;
    fail(s, err, ERR_INVALID, "invalid-json", at,
         "invalid JSON at byte %zu (line %zu, column %lld): %s", at, s->line, column, what);
    err_add_extra(err, "line", json_integer((json_int_t)s->line));
    err_add_extra(err, "column", json_integer(column));
    return -1;
}

static int nomem(struct jstream *s, struct err *err)
{
    (void)s;
    return err_nomem(err);
}

/* A jansson call inside a built value returned NULL or failed. */
static int build_failed(struct jstream *s, struct err *err)
{
    if (decode_budget_error(&s->budget, err) != 0)
        return -1;
    return err_nomem(err);
}

/* ------------------------------------------------------------ buffers */

static int buffer_reserve(struct buffer *b, size_t more)
{
    if (b->cap - b->len > more)
        return 0;
    size_t cap = b->cap == 0 ? 64 : b->cap;
    while (cap - b->len <= more) {
        if (cap > SIZE_MAX / 2)
            return -1;
        cap *= 2;
    }
    char *bigger = realloc(b->data, cap);
    if (bigger == NULL)
        return -1;
    b->data = bigger;
    b->cap = cap;
    return 0;
}

static int buffer_add(struct buffer *b, const char *data, size_t len)
{
    if (buffer_reserve(b, len) != 0)
        return -1;
    memcpy(b->data + b->len, data, len);
    b->len += len;
    b->data[b->len] = '\0';
    return 0;
}

/* ------------------------------------------------------------ lifecycle */

struct jstream *jstream_new(const struct limits *limits, const struct jstream_hooks *hooks,
                            void *ctx)
{
    struct jstream *s = calloc(1, sizeof *s);
    if (s == NULL)
        return NULL;
    s->limits = limits;
    s->hooks = hooks;
    s->ctx = ctx;
    s->depth_limit =
        limits->json_depth < JSTREAM_MAX_DEPTH ? limits->json_depth : JSTREAM_MAX_DEPTH;
    s->expect = X_VALUE;
    s->line = 1;
    err_init(&s->refusal);
    return s;
}

size_t jstream_offset(const struct jstream *s)
{
    return s->offset;
}

void jstream_free(struct jstream *s)
{
    if (s == NULL)
        return;
    for (unsigned d = 0; d < s->depth; d++) {
        free(s->levels[d].index);
        /* An open container joins its parent only when it closes. */
        json_decref(s->levels[d].value);
    }
    free(s->levels);
    free(s->carry.data);
    free(s->str.data);
    free(s->arena.data);
    free(s->entries);
    err_free(&s->refusal);
    free(s);
}

/* ------------------------------------------------------------ keys */

static uint32_t key_hash(const char *key, size_t len)
{
    uint32_t h = 2166136261u; /* FNV-1a */
    for (size_t i = 0; i < len; i++)
        h = (h ^ (unsigned char)key[i]) * 16777619u;
    return h;
}

static bool key_equal(const struct jstream *s, const struct key_entry *e, const char *key,
                      size_t len, uint32_t hash)
{
    return e->hash == hash && e->len == len && memcmp(s->arena.data + e->offset, key, len) == 0;
}

static int index_insert(struct level *l, const struct jstream *s, size_t entry)
{
    size_t mask = l->index_size - 1;
    size_t slot = s->entries[entry].hash & mask;
    while (l->index[slot] != 0)
        slot = (slot + 1) & mask;
    l->index[slot] = (uint32_t)(entry - l->entry_base + 1);
    return 0;
}

static int index_rebuild(struct level *l, const struct jstream *s, size_t size)
{
    uint32_t *index = calloc(size, sizeof *index);
    if (index == NULL)
        return -1;
    free(l->index);
    l->index = index;
    l->index_size = size;
    for (size_t e = l->entry_base; e < s->entry_count; e++)
        index_insert(l, s, e);
    return 0;
}

/* Records key `key` of the innermost (skipped or descended) object; 1 when
 * the object has it already, 0 when added, -1 out of memory. */
static int key_add(struct jstream *s, struct level *l, const char *key, size_t len)
{
    uint32_t hash = key_hash(key, len);
    size_t count = s->entry_count - l->entry_base;
    if (l->index != NULL) {
        size_t mask = l->index_size - 1;
        for (size_t slot = hash & mask; l->index[slot] != 0; slot = (slot + 1) & mask)
            if (key_equal(s, &s->entries[l->entry_base + l->index[slot] - 1], key, len, hash))
                return 1;
    } else {
        for (size_t e = l->entry_base; e < s->entry_count; e++)
            if (key_equal(s, &s->entries[e], key, len, hash))
                return 1;
    }
    if (len > UINT32_MAX || count >= UINT32_MAX - 1)
        return -1;
    if (s->entry_count == s->entry_cap) {
        size_t cap = s->entry_cap == 0 ? 64 : s->entry_cap * 2;
        struct key_entry *bigger = realloc(s->entries, cap * sizeof *bigger);
        if (bigger == NULL)
            return -1;
        s->entries = bigger;
        s->entry_cap = cap;
    }
    size_t at = s->arena.len;
    if (buffer_add(&s->arena, key, len) != 0 || buffer_add(&s->arena, "", 1) != 0)
        return -1;
    s->entries[s->entry_count++] = (struct key_entry){at, (uint32_t)len, hash};
    count++;
    if (count > LINEAR_KEYS && (l->index == NULL || count * 2 > l->index_size)) {
        if (index_rebuild(l, s, l->index == NULL ? 64 : l->index_size * 2) != 0)
            return -1;
    } else if (l->index != NULL) {
        index_insert(l, s, s->entry_count - 1);
    }
    return 0;
}

/* The key of the member in progress in the innermost object (a descended
 * or skipped one: its last entry; a built one: the pending key). */
static const char *current_key(const struct jstream *s, const struct level *l, size_t *len)
{
    if (l->mode == JSTREAM_BUILD) {
        *len = s->arena.len - l->key_base - 1;
        return s->arena.data + l->key_base;
    }
    const struct key_entry *e = &s->entries[s->entry_count - 1];
    *len = e->len;
    return s->arena.data + e->offset;
}

/* A key has been read into s->str: check it and keep it. */
static int key_done(struct jstream *s, struct err *err)
{
    struct level *l = &s->levels[s->depth - 1];
    const char *key = s->str.len > 0 ? s->str.data : "";
    size_t len = s->str.len;
    if (l->mode == JSTREAM_BUILD) {
        if (json_object_get(l->value, key) != NULL)
            return invalid_json(s, err, s->token_start, "duplicate object key \"%.100s\"", key);
        /* Only the pending key is kept; the object holds the others. */
        s->arena.len = l->key_base;
        if (buffer_add(&s->arena, key, len) != 0 || buffer_add(&s->arena, "", 1) != 0)
            return nomem(s, err);
    } else {
        int added = key_add(s, l, key, len);
        if (added < 0)
            return nomem(s, err);
        if (added > 0)
            return invalid_json(s, err, s->token_start, "duplicate object key \"%.100s\"", key);
    }
    if (s->arena.len > s->limits->parse_bytes) {
        err_set(err, ERR_TOO_LARGE, "parse-too-large",
                "the keys of one JSON object take more than the limit of %zu bytes of memory "
                "(--max-parse-bytes)",
                s->limits->parse_bytes);
        err_set_offset(err, (long long)s->token_start);
        err_add_extra(err, "limit_bytes", json_integer((json_int_t)s->limits->parse_bytes));
        return -1;
    }
    s->expect = X_COLON;
    return 0;
}

/* ------------------------------------------------------------ values */

static void place_of(const struct jstream *s, struct jstream_place *place)
{
    place->depth = s->depth;
    place->key = NULL;
    place->key_len = 0;
    place->index = 0;
    if (s->depth == 0)
        return;
    assert(s->levels != NULL && s->depth <= s->levels_cap);
    const struct level *l = &s->levels[s->depth - 1];
    if (l->is_object)
        place->key = current_key(s, l, &place->key_len);
    else
        place->index = l->children;
}

/*
 * A value starts at `at`: count it, and decide how to read it. Sets
 * *mode and *unit_root; a built value whose parent is not built starts a
 * budget of its own.
 */
static int value_begin(struct jstream *s, enum jstream_kind kind, size_t at, unsigned char *mode,
                       bool *unit_root, struct err *err)
{
    if (++s->values > s->limits->json_values) {
        fail(s, err, ERR_TOO_LARGE, "too-many-json-values", at,
             "the JSON text holds more than the limit of %zu values (--max-json-values): "
             "value %zu starts at byte %zu",
             s->limits->json_values, s->values, at);
        err_add_extra(err, "limit_values", json_integer((json_int_t)s->limits->json_values));
        return -1;
    }
    unsigned char parent = s->depth == 0 ? JSTREAM_DESCEND : s->levels[s->depth - 1].mode;
    *unit_root = false;
    if (parent != JSTREAM_DESCEND) {
        *mode = parent;
        return 0;
    }
    struct jstream_place place;
    place_of(s, &place);
    int action = s->hooks->start(s->ctx, &place, kind, err);
    if (action < 0) {
        return -1;
    }
    if (action == JSTREAM_DESCEND && kind != JSTREAM_OBJECT && kind != JSTREAM_ARRAY)
        action = JSTREAM_SKIP;
    *mode = (unsigned char)action;
    if (action == JSTREAM_BUILD) {
        *unit_root = true;
        s->budget = (struct decode_budget){.limit = s->limits->parse_bytes};
        s->building = true;
        decode_budget_enter(&s->budget);
    }
    return 0;
}

/*
 * A value has ended: a built one (`value`, owned) joins its parent, or goes
 * to done() when it is a unit's root; a skipped or descended one is
 * reported to done() when its parent is descended.
 */
static int value_end(struct jstream *s, unsigned char mode, bool unit_root, json_t *value,
                     size_t children, struct err *err)
{
    struct level *parent = s->depth == 0 ? NULL : &s->levels[s->depth - 1];
    if (mode == JSTREAM_BUILD && !unit_root) {
        assert(parent != NULL); /* a built value that is not a unit's root is in a container */
        size_t key_len;
        int rc = parent->is_object
                     ? json_object_setn_new_nocheck(parent->value, current_key(s, parent, &key_len),
                                                    s->arena.len - parent->key_base - 1, value)
                     : json_array_append_new(parent->value, value);
        if (rc != 0)
            return build_failed(s, err);
    } else if (parent == NULL || parent->mode == JSTREAM_DESCEND) {
        if (unit_root) {
            s->building = false;
            decode_budget_enter(NULL);
        }
        struct jstream_place place;
        place_of(s, &place);
        if (s->hooks->done(s->ctx, &place, value, children, err) != 0) {
            return -1;
        }
    }
    if (parent == NULL) {
        s->expect = X_END;
        return 0;
    }
    parent->children++;
    s->expect = X_COMMA_OR_CLOSE;
    return 0;
}

static int open_container(struct jstream *s, bool is_object, size_t at, struct err *err)
{
    if (s->depth == s->depth_limit)
        return fail(s, err, ERR_INVALID, "json-too-deep", at,
                    "JSON nesting passes the depth limit of %u at byte %zu ('%c')", s->depth_limit,
                    at, is_object ? '{' : '[');
    unsigned char mode;
    bool unit_root;
    if (value_begin(s, is_object ? JSTREAM_OBJECT : JSTREAM_ARRAY, at, &mode, &unit_root, err) != 0)
        return -1;
    if (s->depth == s->levels_cap) {
        unsigned cap = s->levels_cap == 0 ? 16 : s->levels_cap * 2;
        struct level *bigger = realloc(s->levels, cap * sizeof *bigger);
        if (bigger == NULL)
            return nomem(s, err);
        s->levels = bigger;
        s->levels_cap = cap;
    }
    struct level *l = &s->levels[s->depth];
    *l = (struct level){.mode = mode,
                        .is_object = is_object,
                        .unit_root = unit_root,
                        .key_base = s->arena.len,
                        .entry_base = s->entry_count};
    if (mode == JSTREAM_BUILD) {
        l->value = is_object ? json_object() : json_array();
        if (l->value == NULL)
            return build_failed(s, err);
    }
    s->depth++;
    s->expect = is_object ? X_KEY_OR_CLOSE : X_VALUE_OR_CLOSE;
    return 0;
}

static int close_container(struct jstream *s, struct err *err)
{
    struct level l = s->levels[s->depth - 1];
    free(l.index);
    s->arena.len = l.key_base;
    s->entry_count = l.entry_base;
    s->depth--;
    return value_end(s, l.mode, l.unit_root, l.mode == JSTREAM_BUILD ? l.value : NULL, l.children,
                     err);
}

/* ------------------------------------------------------------ numbers and literals */

static bool is_digit(unsigned char c)
{
    return c >= '0' && c <= '9';
}

/* The bytes a number token may hold; the grammar is checked afterwards. */
static bool is_number_byte(unsigned char c)
{
    return is_digit(c) || c == '.' || c == 'e' || c == 'E' || c == '+' || c == '-';
}

static bool is_letter(unsigned char c)
{
    return (c | 0x20) >= 'a' && (c | 0x20) <= 'z';
}

/* strtod/strtoll want a terminated text; numbers are short, so a copy. */
static int terminated(const char *t, size_t n, char *local, size_t local_size, char **out)
{
    char *copy = n < local_size ? local : malloc(n + 1);
    if (copy == NULL)
        return -1;
    memcpy(copy, t, n);
    copy[n] = '\0';
    *out = copy;
    return 0;
}

/*
 * One number token `t` (n bytes, starting at text offset `at`), checked as
 * jansson's lexer checks it: RFC 8259's grammar, an integer (no fraction, no
 * exponent) within json_int_t, a real within the double range. Built when
 * `build`.
 */
static int number_token(struct jstream *s, const char *t, size_t n, size_t at, bool build,
                        json_t **out, struct err *err)
{
    size_t i = 0;
    bool negative = t[0] == '-';
    if (negative)
        i++;
    size_t int_start = i;
    if (i < n && t[i] == '0')
        i++;
    else if (i < n && t[i] >= '1' && t[i] <= '9')
        while (i < n && is_digit((unsigned char)t[i]))
            i++;
    else
        return invalid_json(s, err, at, "invalid number");
    size_t int_digits = i - int_start;
    bool real = false;
    long first_nonzero = t[int_start] != '0' ? (long)int_digits - 1 : 0; /* decimal exponent */
    bool zero = t[int_start] == '0';
    if (i < n && t[i] == '.') {
        real = true;
        i++;
        if (i >= n || !is_digit((unsigned char)t[i]))
            return invalid_json(s, err, at, "invalid number");
        size_t frac_start = i;
        while (i < n && is_digit((unsigned char)t[i])) {
            if (zero && t[i] != '0') {
                zero = false;
                first_nonzero = -(long)(i - frac_start + 1);
            }
            i++;
        }
    }
    long exponent = 0;
    if (i < n && (t[i] == 'e' || t[i] == 'E')) {
        real = true;
        i++;
        bool exp_negative = false;
        if (i < n && (t[i] == '+' || t[i] == '-'))
            exp_negative = t[i++] == '-';
        if (i >= n || !is_digit((unsigned char)t[i]))
            return invalid_json(s, err, at, "invalid number");
        while (i < n && is_digit((unsigned char)t[i])) {
            if (exponent < 1000000)
                exponent = exponent * 10 + (t[i] - '0');
            i++;
        }
        if (exp_negative)
            exponent = -exponent;
    }
    if (i != n)
        return invalid_json(s, err, at, "invalid number '%.*s'", (int)(n < 40 ? n : 40), t);

    char local[64], *text = NULL;
    if (!real) {
        /* 9223372036854775807 has 19 digits: fewer always fit. */
        bool fits = int_digits < 19;
        if (int_digits == 19)
            fits = memcmp(t + int_start, negative ? "9223372036854775808" : "9223372036854775807",
                          19) <= 0;
        if (!fits)
            return invalid_json(s, err, at,
                                negative ? "too big negative integer" : "too big integer");
        if (!build)
            return 0;
        if (terminated(t, n, local, sizeof local, &text) != 0)
            return nomem(s, err);
        json_int_t value = (json_int_t)strtoll(text, NULL, 10);
        if (text != local)
            free(text);
        *out = json_integer(value);
        return *out != NULL ? 0 : build_failed(s, err);
    }
    /* Only a magnitude near 1e308 needs strtod to tell; DBL_MAX is 1.8e308. */
    bool may_overflow = !zero && first_nonzero + exponent >= 308;
    if (!may_overflow && !build)
        return 0;
    if (terminated(t, n, local, sizeof local, &text) != 0)
        return nomem(s, err);
    errno = 0;
    double value = strtod(text, NULL);
    bool overflow = (value == HUGE_VAL || value == -HUGE_VAL) && errno == ERANGE;
    if (text != local)
        free(text);
    if (overflow)
        return invalid_json(s, err, at, "real number overflow");
    if (!build)
        return 0;
    *out = json_real(value);
    return *out != NULL ? 0 : build_failed(s, err);
}

static int literal_token(struct jstream *s, const char *t, size_t n, size_t at, bool build,
                         json_t **out, struct err *err)
{
    json_t *value = NULL;
    if (n == 4 && memcmp(t, "true", 4) == 0)
        value = build ? json_true() : NULL;
    else if (n == 5 && memcmp(t, "false", 5) == 0)
        value = build ? json_false() : NULL;
    else if (n == 4 && memcmp(t, "null", 4) == 0)
        value = build ? json_null() : NULL;
    else
        return invalid_json(s, err, at, "invalid token '%.*s'", (int)(n < 8 ? n : 8), t);
    *out = value;
    return 0;
}

/* A complete number or literal token. */
static int scalar_token(struct jstream *s, const char *t, size_t n, struct err *err)
{
    json_t *value = NULL;
    bool build = s->value_mode == JSTREAM_BUILD;
    int rc = s->token == T_NUMBER ? number_token(s, t, n, s->token_start, build, &value, err)
                                  : literal_token(s, t, n, s->token_start, build, &value, err);
    s->token = T_NONE;
    if (rc != 0)
        return -1;
    return value_end(s, s->value_mode, s->value_unit_root, value, 0, err);
}

/*
 * Continues (or starts, at p[i]) a number or literal; returns the index past
 * what it used. A token that reaches the end of the piece is carried.
 */
static size_t scan_scalar(struct jstream *s, const char *p, size_t i, size_t n, int *rc,
                          struct err *err)
{
    bool number = s->token == T_NUMBER;
    size_t j = i;
    if (number)
        while (j < n && is_number_byte((unsigned char)p[j]))
            j++;
    else
        while (j < n && is_letter((unsigned char)p[j]) && s->carry.len + (j - i) < LITERAL_MAX)
            j++;
    if (j == n) {
        if (buffer_add(&s->carry, p + i, j - i) != 0)
            *rc = nomem(s, err);
        if (s->carry.len > s->limits->parse_bytes)
            *rc =
                fail(s, err, ERR_TOO_LARGE, "parse-too-large", s->token_start,
                     "a number of more than %zu bytes (--max-parse-bytes)", s->limits->parse_bytes);
        return j;
    }
    s->resume = j;
    s->resume_mode = R_TOKEN;
    if (s->carry.len == 0) {
        *rc = scalar_token(s, p + i, j - i, err);
    } else {
        if (buffer_add(&s->carry, p + i, j - i) != 0) {
            *rc = nomem(s, err);
            return j;
        }
        *rc = scalar_token(s, s->carry.data, s->carry.len, err);
        s->carry.len = 0;
    }
    return j;
}

/* ------------------------------------------------------------ strings */

/* 0: a byte that stands for itself; 1 '"'; 2 '\'; 3 control; 4 UTF-8 lead. */
static const unsigned char string_class[256] = {
    3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3,
    0, 0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
    0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 2, 0, 0, 0,
    0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
    4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4,
    4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4,
    4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4,
    4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4, 4,
};

static int collect(struct jstream *s, const char *data, size_t len, struct err *err)
{
    if (!s->str_collect)
        return 0;
    if (buffer_add(&s->str, data, len) != 0)
        return nomem(s, err);
    if (s->str.len > s->limits->parse_bytes)
        return fail(s, err, ERR_TOO_LARGE, "parse-too-large", s->token_start,
                    "a string of more than %zu bytes (--max-parse-bytes)", s->limits->parse_bytes);
    return 0;
}

static int collect_code_point(struct jstream *s, uint32_t cp, struct err *err)
{
    char out[4];
    size_t n;
    if (cp < 0x80) {
        out[0] = (char)cp;
        n = 1;
    } else if (cp < 0x800) {
        out[0] = (char)(0xC0 | (cp >> 6));
        out[1] = (char)(0x80 | (cp & 0x3F));
        n = 2;
    } else if (cp < 0x10000) {
        out[0] = (char)(0xE0 | (cp >> 12));
        out[1] = (char)(0x80 | ((cp >> 6) & 0x3F));
        out[2] = (char)(0x80 | (cp & 0x3F));
        n = 3;
    } else {
        out[0] = (char)(0xF0 | (cp >> 18));
        out[1] = (char)(0x80 | ((cp >> 12) & 0x3F));
        out[2] = (char)(0x80 | ((cp >> 6) & 0x3F));
        out[3] = (char)(0x80 | (cp & 0x3F));
        n = 4;
    }
    return collect(s, out, n, err);
}

/* The string ended (its closing quote read). */
static int string_done(struct jstream *s, struct err *err)
{
    s->token = T_NONE;
    if (s->str_key)
        return key_done(s, err);
    json_t *value = NULL;
    if (s->value_mode == JSTREAM_BUILD) {
        value = json_stringn_nocheck(s->str.len > 0 ? s->str.data : "", s->str.len);
        if (value == NULL)
            return build_failed(s, err);
    }
    return value_end(s, s->value_mode, s->value_unit_root, value, 0, err);
}

/* The escape's four hex digits are in: what they stand for. */
static int escape_done(struct jstream *s, size_t at, struct err *err)
{
    uint32_t v = s->hex_value;
    if (s->high != 0) {
        if (v < 0xDC00 || v > 0xDFFF)
            return invalid_json(s, err, at, "invalid Unicode '\\u%04X\\u%04X'", s->high, v);
        uint32_t cp = 0x10000 + ((s->high - 0xD800) << 10) + (v - 0xDC00);
        s->high = 0;
        s->str_state = S_NORMAL;
        return collect_code_point(s, cp, err);
    }
    if (v >= 0xD800 && v <= 0xDBFF) {
        s->high = v;
        s->str_state = S_LOW_BACKSLASH;
        return 0;
    }
    if (v >= 0xDC00 && v <= 0xDFFF)
        return invalid_json(s, err, at, "invalid Unicode '\\u%04X'", v);
    if (v == 0)
        return invalid_json(s, err, at, "\\u0000 is not allowed");
    s->str_state = S_NORMAL;
    return collect_code_point(s, v, err);
}

/* The continuation bytes a UTF-8 lead byte allows next; 0 when invalid. */
static unsigned utf8_lead(unsigned char c, unsigned char *lo, unsigned char *hi)
{
    *lo = 0x80;
    *hi = 0xBF;
    if (c >= 0xC2 && c <= 0xDF)
        return 1;
    if (c == 0xE0)
        *lo = 0xA0;
    else if (c == 0xED)
        *hi = 0x9F;
    if (c >= 0xE0 && c <= 0xEF)
        return 2;
    if (c == 0xF0)
        *lo = 0x90;
    else if (c == 0xF4)
        *hi = 0x8F;
    if (c >= 0xF0 && c <= 0xF4)
        return 3;
    return 0;
}

static void resume_in_string(struct jstream *s, size_t at)
{
    s->resume = at;
    s->resume_mode = R_STRING;
}

/* Continues the string in progress from p[i]; returns the index past what
 * it used (past the closing quote when the string ended). */
static size_t scan_string(struct jstream *s, const char *p, size_t i, size_t n, int *rc,
                          struct err *err)
{
    while (i < n) {
        unsigned char c = (unsigned char)p[i];
        size_t at = s->offset + i;
        switch (s->str_state) {
        case S_NORMAL: {
            size_t run = i;
            while (run < n && string_class[(unsigned char)p[run]] == 0)
                run++;
            if (run > i && collect(s, p + i, run - i, err) != 0)
                goto error;
            i = run;
            if (i == n)
                return i;
            c = (unsigned char)p[i];
            at = s->offset + i;
            switch (string_class[c]) {
            case 1:
                /* A duplicate key is refused at its end: the scan for the
                 * limits goes on after it. */
                s->resume = i + 1;
                s->resume_mode = R_AFTER_KEY;
                *rc = string_done(s, err);
                return i + 1;
            case 2:
                s->str_state = S_ESCAPE;
                break;
            case 3:
                invalid_json(s, err, at, "control character 0x%x in a string", c);
                resume_in_string(s, i + 1);
                goto error;
            default:
                s->utf8_need = utf8_lead(c, &s->utf8_lo, &s->utf8_hi);
                if (s->utf8_need == 0) {
                    invalid_json(s, err, at, "unable to decode byte 0x%x", c);
                    resume_in_string(s, i + 1);
                    goto error;
                }
                if (collect(s, p + i, 1, err) != 0)
                    goto error;
                s->str_state = S_UTF8;
                break;
            }
            i++;
            break;
        }
        case S_UTF8:
            if (c < s->utf8_lo || c > s->utf8_hi) {
                invalid_json(s, err, at, "unable to decode byte 0x%x", c);
                resume_in_string(s, i);
                goto error;
            }
            if (collect(s, p + i, 1, err) != 0)
                goto error;
            s->utf8_lo = 0x80;
            s->utf8_hi = 0xBF;
            if (--s->utf8_need == 0)
                s->str_state = S_NORMAL;
            i++;
            break;
        case S_ESCAPE: {
            char decoded = 0;
            switch (c) {
            case '"':
            case '\\':
            case '/':
                decoded = (char)c;
                break;
            case 'b':
                decoded = '\b';
                break;
            case 'f':
                decoded = '\f';
                break;
            case 'n':
                decoded = '\n';
                break;
            case 'r':
                decoded = '\r';
                break;
            case 't':
                decoded = '\t';
                break;
            case 'u':
                s->str_state = S_HEX;
                s->hex_count = 0;
                s->hex_value = 0;
                i++;
                continue;
            default:
                invalid_json(s, err, at, "invalid escape '\\%c'", c >= 0x20 && c < 0x7F ? c : '?');
                resume_in_string(s, i + 1);
                goto error;
            }
            if (collect(s, &decoded, 1, err) != 0)
                goto error;
            s->str_state = S_NORMAL;
            i++;
            break;
        }
        case S_HEX: {
            int h = hex_value(c);
            if (h < 0) {
                invalid_json(s, err, at, "invalid escape: '%c' is not a hex digit",
                             c >= 0x20 && c < 0x7F ? c : '?');
                resume_in_string(s, i);
                goto error;
            }
            s->hex_value = s->hex_value * 16 + (uint32_t)h;
            i++;
            if (++s->hex_count == 4 && escape_done(s, at, err) != 0) {
                resume_in_string(s, i);
                goto error;
            }
            break;
        }
        case S_LOW_BACKSLASH:
        case S_LOW_U:
            if (c != (s->str_state == S_LOW_BACKSLASH ? '\\' : 'u')) {
                invalid_json(s, err, at, "invalid Unicode '\\u%04X'", s->high);
                resume_in_string(s, i);
                goto error;
            }
            i++;
            if (s->str_state == S_LOW_BACKSLASH) {
                s->str_state = S_LOW_U;
            } else {
                s->str_state = S_HEX;
                s->hex_count = 0;
                s->hex_value = 0;
            }
            break;
        }
    }
    return i;
error:
    *rc = -1;
    return n;
}

static int string_begin(struct jstream *s, bool key, struct err *err)
{
    s->token = T_STRING;
    s->str_state = S_NORMAL;
    s->str_key = key;
    s->high = 0;
    s->str.len = 0;
    if (!key && value_begin(s, JSTREAM_STRING, s->token_start, &s->value_mode, &s->value_unit_root,
                            err) != 0)
        return -1;
    s->str_collect = key || s->value_mode == JSTREAM_BUILD;
    return 0;
}

/* ------------------------------------------------------------ the tail */

/* Enters the tail: decode_json's flat scan, from the state the stream was
 * in where the text stopped being JSON. */
static void tail_begin(struct jstream *s)
{
    struct decode_shape *t = &s->tail_shape;
    s->tail = true;
    *t = (struct decode_shape){.depth_limit = s->depth_limit,
                               .value_limit = s->limits->json_values,
                               .depth = s->depth,
                               .values = s->values};
    for (unsigned d = 0; d < s->depth; d++)
        if (s->levels[d].is_object)
            t->is_object[d / 64] |= (uint64_t)1 << (d % 64);
    t->key_next = s->resume_mode == R_NORMAL &&
                  (s->expect == X_KEY_OR_CLOSE || s->expect == X_KEY_AFTER_COMMA);
    t->in_string = s->resume_mode == R_STRING;
    t->in_token = s->resume_mode == R_TOKEN;
}

/* The flat scan over p[i..n): 0, or -1 with a limit found (err set). */
static int tail_scan(struct jstream *s, const char *p, size_t i, size_t n, struct err *err)
{
    int rc = decode_shape_scan(&s->tail_shape, p + i, n - i, s->offset + i, err);
    s->values = s->tail_shape.values;
    return rc;
}

/* Keeps a refusal (moved out of `from`) as the stream's answer. */
static void keep_refusal(struct jstream *s, struct err *from, bool final)
{
    err_free(&s->refusal);
    s->refusal = *from;
    from->extra = NULL;
    s->refused = true;
    s->final = final;
}

/* Hands the kept refusal to the caller's err (a copy; extras too). */
static int report_refusal(struct jstream *s, struct err *err)
{
    if (err != NULL) {
        err_set(err, s->refusal.kind, s->refusal.code, "%s", s->refusal.detail);
        err_set_offset(err, s->refusal.offset);
        err_set_field(err, s->refusal.field);
        const char *key;
        json_t *value;
        json_object_foreach(s->refusal.extra, key, value)
            err_add_extra(err, key, json_incref(value));
    }
    return -1;
}

/* ------------------------------------------------------------ the grammar */

static bool is_space(unsigned char c)
{
    return c == ' ' || c == '\t' || c == '\n' || c == '\r';
}

static int stray_comma(struct jstream *s, size_t at, struct err *err)
{
    if (++s->stray_commas > MAX_STRAY_COMMAS)
        return invalid_json(s, err, at, "more than %u commas before a closing bracket",
                            MAX_STRAY_COMMAS);
    return close_container(s, err);
}

/* The byte p[i] outside any token. */
static int structural(struct jstream *s, unsigned char c, size_t at, struct err *err)
{
    switch (s->expect) {
    case X_COLON:
        if (c != ':')
            return invalid_json(s, err, at, "':' expected");
        s->expect = X_VALUE;
        return 0;
    case X_COMMA_OR_CLOSE: {
        struct level *l = &s->levels[s->depth - 1];
        if (c == ',') {
            s->expect = l->is_object ? X_KEY_AFTER_COMMA : X_VALUE_AFTER_COMMA;
            return 0;
        }
        if (c == (l->is_object ? '}' : ']'))
            return close_container(s, err);
        return invalid_json(s, err, at,
                            l->is_object ? "'}' or ',' expected" : "']' or ',' expected");
    }
    case X_KEY_OR_CLOSE:
    case X_KEY_AFTER_COMMA:
        if (c == '"') {
            s->token_start = at;
            return string_begin(s, true, err);
        }
        if (c == '}')
            return s->expect == X_KEY_OR_CLOSE ? close_container(s, err) : stray_comma(s, at, err);
        return invalid_json(s, err, at, "string or '}' expected");
    case X_END:
        return invalid_json(s, err, at, "end of text expected");
    case X_VALUE_OR_CLOSE:
    case X_VALUE_AFTER_COMMA:
        if (c == ']')
            return s->expect == X_VALUE_OR_CLOSE ? close_container(s, err)
                                                 : stray_comma(s, at, err);
        break;
    case X_VALUE:
        break;
    }
    s->token_start = at;
    switch (c) {
    case '{':
    case '[':
        return open_container(s, c == '{', at, err);
    case '"':
        return string_begin(s, false, err);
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
        s->token = T_NUMBER;
        return value_begin(s, JSTREAM_NUMBER, at, &s->value_mode, &s->value_unit_root, err);
    case 't':
    case 'f':
    case 'n':
        s->token = T_LITERAL;
        return value_begin(s, JSTREAM_LITERAL, at, &s->value_mode, &s->value_unit_root, err);
    default:
        if (c >= 0x20 && c < 0x7F)
            return invalid_json(s, err, at, "invalid token '%c'", c);
        return invalid_json(s, err, at, "invalid byte 0x%x", c);
    }
}

/* A plain number: -?(0|[1-9][0-9]*)(.[0-9]+)?, under 19 integer digits, so
 * that it can neither be malformed nor overflow; anything else (an
 * exponent, a long integer) goes to number_token. */
static bool plain_number(const char *t, size_t n)
{
    size_t i = t[0] == '-';
    size_t start = i;
    if (i >= n || !is_digit((unsigned char)t[i]))
        return false;
    if (t[i] == '0') {
        i++;
    } else {
        while (i < n && is_digit((unsigned char)t[i]))
            i++;
        if (i - start >= 19)
            return false;
    }
    if (i == n)
        return true;
    if (t[i] != '.' || ++i >= n || !is_digit((unsigned char)t[i]))
        return false;
    while (i < n && is_digit((unsigned char)t[i]))
        i++;
    return i == n;
}

/*
 * The bulk of a skipped subtree (geometry: arrays of arrays of numbers)
 * without the general machinery: while the innermost container is skipped
 * and so is its parent, brackets, commas, blanks and numbers are taken here.
 * Returns where it stopped: at anything else (a string, a key, a token cut
 * by the end of the piece, an error to report, a limit), which the general
 * path then takes, byte for byte as it would have.
 */
static size_t skip_run(struct jstream *s, const char *p, size_t i, size_t n, int *rc,
                       struct err *err)
{
    while (i < n) {
        struct level *l = &s->levels[s->depth - 1];
        if (l->mode != JSTREAM_SKIP)
            return i;
        unsigned char c = (unsigned char)p[i];
        if (is_space(c)) {
            if (c == '\n') {
                s->line++;
                s->line_start = s->offset + i + 1;
            }
            i++;
            continue;
        }
        switch (s->expect) {
        case X_COMMA_OR_CLOSE:
            if (c == ',') {
                s->expect = l->is_object ? X_KEY_AFTER_COMMA : X_VALUE_AFTER_COMMA;
                i++;
                continue;
            }
            break;
        case X_VALUE_OR_CLOSE:
        case X_VALUE_AFTER_COMMA:
        case X_VALUE:
            if (c == '[' && s->depth < s->depth_limit && s->values < s->limits->json_values) {
                if (s->depth == s->levels_cap)
                    return i;
                s->values++;
                s->levels[s->depth++] = (struct level){
                    .mode = JSTREAM_SKIP, .key_base = s->arena.len, .entry_base = s->entry_count};
                s->expect = X_VALUE_OR_CLOSE;
                i++;
                continue;
            }
            if ((is_digit(c) || c == '-') && s->values < s->limits->json_values) {
                size_t j = i + 1;
                while (j < n && is_number_byte((unsigned char)p[j]))
                    j++;
                if (j == n)
                    return i; /* it may go on in the next piece */
                if (!plain_number(p + i, j - i) &&
                    number_token(s, p + i, j - i, s->offset + i, false, NULL, err) != 0) {
                    s->resume = j;
                    s->resume_mode = R_TOKEN;
                    *rc = -1;
                    return n;
                }
                s->values++;
                l->children++;
                s->expect = X_COMMA_OR_CLOSE;
                i = j;
                continue;
            }
            break;
        default:
            break;
        }
        /* A close whose parent is skipped too: pop it here. */
        bool closes = (c == ']' && !l->is_object &&
                       (s->expect == X_COMMA_OR_CLOSE || s->expect == X_VALUE_OR_CLOSE)) ||
                      (c == '}' && l->is_object &&
                       (s->expect == X_COMMA_OR_CLOSE || s->expect == X_KEY_OR_CLOSE));
        if (!closes || s->depth < 2 || s->levels[s->depth - 2].mode != JSTREAM_SKIP)
            return i;
        free(l->index);
        s->arena.len = l->key_base;
        s->entry_count = l->entry_base;
        s->depth--;
        s->levels[s->depth - 1].children++;
        s->expect = X_COMMA_OR_CLOSE;
        i++;
    }
    return i;
}

int jstream_feed(struct jstream *s, const char *p, size_t n, struct err *err)
{
    int rc = 0;
    size_t i = 0;
    struct err local;
    if (s->refused) {
        /* Refused already: only the tail's flat scan, which may find a limit. */
        if (s->tail && !s->final) {
            err_init(&local);
            if (tail_scan(s, p, 0, n, &local) != 0)
                keep_refusal(s, &local, true);
            err_free(&local);
        }
        s->offset += n;
        return -1; /* err was set at the refusal; finish says the last word */
    }
    err_init(&local);
    if (s->building)
        decode_budget_enter(&s->budget);
    while (i < n && rc == 0) {
        if (s->token == T_NONE && s->depth > 0 && s->levels[s->depth - 1].mode == JSTREAM_SKIP) {
            size_t before = i;
            i = skip_run(s, p, i, n, &rc, &local);
            if (i != before || rc != 0)
                continue;
        }
        if (s->token == T_STRING) {
            i = scan_string(s, p, i, n, &rc, &local);
            continue;
        }
        if (s->token != T_NONE) {
            i = scan_scalar(s, p, i, n, &rc, &local);
            continue;
        }
        unsigned char c = (unsigned char)p[i];
        if (is_space(c)) {
            do {
                if (c == '\n') {
                    s->line++;
                    s->line_start = s->offset + i + 1;
                }
                if (++i == n)
                    break;
                c = (unsigned char)p[i];
            } while (is_space(c));
            continue;
        }
        s->resume = i;
        s->resume_mode = R_NORMAL;
        rc = structural(s, c, s->offset + i, &local);
        i++;
        /* A number or literal starts with the byte just read. */
        if (rc == 0 && (s->token == T_NUMBER || s->token == T_LITERAL))
            i--;
    }
    if (s->building)
        decode_budget_enter(NULL);
    if (rc != 0) {
        bool syntax = strcmp(local.code, "invalid-json") == 0;
        keep_refusal(s, &local, !syntax);
        if (syntax) {
            tail_begin(s);
            if (tail_scan(s, p, s->resume, n, &local) != 0)
                keep_refusal(s, &local, true);
        }
    }
    err_free(&local);
    s->offset += n;
    return rc != 0 ? report_refusal(s, err) : 0;
}

int jstream_finish(struct jstream *s, struct err *err)
{
    if (s->refused)
        return report_refusal(s, err);
    if (s->token == T_NUMBER || s->token == T_LITERAL) {
        /* The text ended in the token: it ends there. */
        int rc;
        if (s->building)
            decode_budget_enter(&s->budget);
        rc = scalar_token(s, s->carry.data != NULL ? s->carry.data : "", s->carry.len, err);
        s->carry.len = 0;
        if (s->building)
            decode_budget_enter(NULL);
        if (rc != 0)
            return -1;
    }
    if (s->token == T_STRING)
        return invalid_json(s, err, s->offset, "premature end of text in a string");
    if (s->expect != X_END)
        return invalid_json(s, err, s->offset,
                            s->depth > 0 || s->values > 0 ? "premature end of text"
                                                          : "no JSON value");
    return 0;
}
