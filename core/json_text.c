/*
 * json_text: compact JSON writer with a fast path for short decimals (see
 * json_text.h).
 */
#include "json_text.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

struct text {
    char *data;
    size_t len, cap;
    bool failed;
};

static bool reserve(struct text *t, size_t more)
{
    if (t->failed)
        return false;
    if (t->len + more + 1 <= t->cap)
        return true;
    size_t cap = t->cap < 256 ? 256 : t->cap;
    while (cap < t->len + more + 1)
        cap *= 2;
    char *bigger = realloc(t->data, cap);
    if (bigger == NULL) {
        t->failed = true;
        return false;
    }
    t->data = bigger;
    t->cap = cap;
    return true;
}

static void put(struct text *t, const char *data, size_t len)
{
    if (!reserve(t, len))
        return;
    memcpy(t->data + t->len, data, len);
    t->len += len;
}

static void put_char(struct text *t, char c)
{
    if (reserve(t, 1))
        t->data[t->len++] = c;
}

/* Digits of `value` (< 10^19) into the end of `digits`; returns the first. */
static char *unsigned_digits(unsigned long long value, char *end)
{
    do {
        *--end = (char)('0' + value % 10);
        value /= 10;
    } while (value != 0);
    return end;
}

size_t json_text_integer(long long value, char out[JSON_TEXT_INTEGER_MAX])
{
    char digits[JSON_TEXT_INTEGER_MAX];
    char *end = digits + sizeof digits;
    unsigned long long magnitude =
        value < 0 ? 0ULL - (unsigned long long)value : (unsigned long long)value;
    char *start = unsigned_digits(magnitude, end);
    if (value < 0)
        *--start = '-';
    size_t len = (size_t)(end - start);
    memcpy(out, start, len);
    out[len] = '\0';
    return len;
}

static void put_integer(struct text *t, long long value)
{
    char digits[JSON_TEXT_INTEGER_MAX];
    put(t, digits, json_text_integer(value, digits));
}

/* Scale of the short decimals: six places, what DAZ Studio writes. */
#define SHORT_PLACES    6
#define SHORT_SCALE     1e6
#define SHORT_SCALE_INT 1000000LL

/*
 * `value` as an exact decimal of at most SHORT_PLACES places, when it is
 * the double nearest to one: k = value * 10^6 rounded is exact (below
 * 2^53), and the correctly rounded k / 10^6 is `value`, so the text of
 * k * 10^-6 reads back (strtod rounds to nearest as well) as `value`.
 * Returns false when it is no such decimal.
 */
static bool put_short_real(struct text *t, double value)
{
    double scaled = value * SHORT_SCALE;
    if (!(fabs(scaled) < 9e15))
        return false;
    long long k = llrint(scaled);
    if ((double)k / SHORT_SCALE != value)
        return false;
    if (k == 0) {
        /* 0.0 and -0.0 differ (both read back as themselves). */
        put(t, signbit(value) ? "-0.0" : "0.0", signbit(value) ? 4 : 3);
        return true;
    }
    char text[32];
    char *end = text + sizeof text;
    unsigned long long magnitude = k < 0 ? 0ULL - (unsigned long long)k : (unsigned long long)k;
    unsigned long long whole = magnitude / SHORT_SCALE_INT;
    unsigned long long fraction = magnitude % SHORT_SCALE_INT;
    char *at = end;
    if (fraction == 0) {
        *--at = '0'; /* a real keeps its '.': "2.0", not "2" */
    } else {
        int places = SHORT_PLACES;
        while (fraction % 10 == 0) {
            fraction /= 10;
            places--;
        }
        for (int i = 0; i < places; i++) {
            *--at = (char)('0' + fraction % 10);
            fraction /= 10;
        }
    }
    *--at = '.';
    at = unsigned_digits(whole, at);
    if (k < 0)
        *--at = '-';
    put(t, at, (size_t)(end - at));
    return true;
}

static bool put_real(struct text *t, double value)
{
    if (!isfinite(value))
        return false;
    if (put_short_real(t, value))
        return true;
    char text[40];
    int n = snprintf(text, sizeof text, "%.17g", value);
    if (n <= 0 || (size_t)n >= sizeof text)
        return false;
    put(t, text, (size_t)n);
    if (strpbrk(text, ".eE") == NULL)
        put(t, ".0", 2);
    return true;
}

static void put_string(struct text *t, const char *s, size_t len)
{
    static const char hex[] = "0123456789abcdef";
    put_char(t, '"');
    size_t run = 0; /* bytes copied as they are, since the last escape */
    for (size_t i = 0; i < len; i++) {
        unsigned char c = (unsigned char)s[i];
        if (c >= 0x20 && c != '"' && c != '\\')
            continue;
        put(t, s + run, i - run);
        run = i + 1;
        char escape[6] = {'\\', 0, 0, 0, 0, 0};
        size_t escape_len = 2;
        switch (c) {
        case '"':
            escape[1] = '"';
            break;
        case '\\':
            escape[1] = '\\';
            break;
        case '\b':
            escape[1] = 'b';
            break;
        case '\f':
            escape[1] = 'f';
            break;
        case '\n':
            escape[1] = 'n';
            break;
        case '\r':
            escape[1] = 'r';
            break;
        case '\t':
            escape[1] = 't';
            break;
        default:
            escape[1] = 'u';
            escape[2] = '0';
            escape[3] = '0';
            escape[4] = hex[c >> 4];
            escape[5] = hex[c & 15];
            escape_len = 6;
        }
        put(t, escape, escape_len);
    }
    put(t, s + run, len - run);
    put_char(t, '"');
}

static bool put_value(struct text *t, const json_t *value, int depth)
{
    if (depth > JSON_TEXT_MAX_DEPTH)
        return false;
    switch (json_typeof(value)) {
    case JSON_OBJECT: {
        const char *key;
        json_t *member;
        bool first = true;
        put_char(t, '{');
        json_object_foreach((json_t *)value, key, member)
        {
            if (!first)
                put_char(t, ',');
            first = false;
            put_string(t, key, strlen(key));
            put_char(t, ':');
            if (!put_value(t, member, depth + 1))
                return false;
        }
        put_char(t, '}');
        return true;
    }
    case JSON_ARRAY: {
        put_char(t, '[');
        for (size_t i = 0; i < json_array_size(value); i++) {
            if (i > 0)
                put_char(t, ',');
            if (!put_value(t, json_array_get(value, i), depth + 1))
                return false;
        }
        put_char(t, ']');
        return true;
    }
    case JSON_STRING:
        put_string(t, json_string_value(value), json_string_length(value));
        return true;
    case JSON_INTEGER:
        put_integer(t, (long long)json_integer_value(value));
        return true;
    case JSON_REAL:
        return put_real(t, json_real_value(value));
    case JSON_TRUE:
        put(t, "true", 4);
        return true;
    case JSON_FALSE:
        put(t, "false", 5);
        return true;
    case JSON_NULL:
        put(t, "null", 4);
        return true;
    }
    return false;
}

char *json_text_compact(const json_t *value)
{
    struct text t = {0};
    if (value == NULL || !put_value(&t, value, 0) || !reserve(&t, 0)) {
        free(t.data);
        return NULL;
    }
    t.data[t.len] = '\0';
    return t.data;
}
