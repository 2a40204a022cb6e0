/*
 * utf8: validating, scrubbing and cutting UTF-8 text.
 */
#include "utf8.h"

#include <stdlib.h>
#include <string.h>

/*
 * The length (1..4) of the valid sequence at `p`, with `left` bytes
 * available, or 0 when none starts there. The second byte's range depends
 * on the first: that is where overlongs (E0 80..9F, F0 80..8F), surrogates
 * (ED A0..BF) and code points past U+10FFFF (F4 90.., F5..) are refused.
 */
static size_t sequence_length(const unsigned char *p, size_t left)
{
    unsigned char c = p[0];
    size_t need;
    unsigned char low = 0x80, high = 0xBF;
    if (c < 0x80)
        return 1;
    if (c >= 0xC2 && c <= 0xDF) {
        need = 2;
    } else if (c >= 0xE0 && c <= 0xEF) {
        need = 3;
        if (c == 0xE0)
            low = 0xA0;
        else if (c == 0xED)
            high = 0x9F;
    } else if (c >= 0xF0 && c <= 0xF4) {
        need = 4;
        if (c == 0xF0)
            low = 0x90;
        else if (c == 0xF4)
            high = 0x8F;
    } else {
        return 0; /* 80..C1 (continuation, overlong 2-byte lead) and F5..FF */
    }
    if (left < need || p[1] < low || p[1] > high)
        return 0;
    for (size_t i = 2; i < need; i++)
        if (p[i] < 0x80 || p[i] > 0xBF)
            return 0;
    return need;
}

bool utf8_valid(const char *text, size_t len, size_t *bad_offset)
{
    const unsigned char *p = (const unsigned char *)text;
    size_t i = 0;
    while (i < len) {
        /* ASCII runs are most of every path and id. */
        if (p[i] < 0x80) {
            i++;
            continue;
        }
        size_t n = sequence_length(p + i, len - i);
        if (n == 0) {
            if (bad_offset != NULL)
                *bad_offset = i;
            return false;
        }
        i += n;
    }
    return true;
}

int utf8_check(const char *text, size_t len, const char *what, const char *field, struct err *err)
{
    size_t bad = 0;
    if (utf8_valid(text, len, &bad))
        return 0;
    /* The text itself is not quoted: it is what cannot be shown. */
    err_set(err, ERR_INVALID, "invalid-utf8",
            "%s is not valid UTF-8: byte 0x%02X at offset %zu does not begin a valid sequence",
            what, (unsigned)(unsigned char)text[bad], bad);
    err_set_field(err, field);
    return -1;
}

size_t utf8_scrub(const char *text, char *out, size_t out_size)
{
    static const char replacement[] = "\xEF\xBF\xBD"; /* U+FFFD */
    const unsigned char *p = (const unsigned char *)text;
    size_t len = strlen(text), used = 0, i = 0;
    while (i < len) {
        size_t n = sequence_length(p + i, len - i);
        const char *piece = n > 0 ? text + i : replacement;
        size_t piece_len = n > 0 ? n : sizeof replacement - 1;
        if (used + piece_len + 1 > out_size)
            break;
        memcpy(out + used, piece, piece_len);
        used += piece_len;
        i += n > 0 ? n : 1;
    }
    out[used] = '\0';
    return used;
}

char *utf8_scrub_dup(const char *text)
{
    /* Each byte becomes at most the three of U+FFFD. */
    size_t size = strlen(text) * 3 + 1;
    char *out = malloc(size);
    if (out != NULL)
        utf8_scrub(text, out, size);
    return out;
}

size_t utf8_cut(const char *text, size_t len)
{
    const unsigned char *p = (const unsigned char *)text;
    /* A sequence is at most 4 bytes: look back at most 3 for its lead. */
    for (size_t back = 1; back <= 3 && back <= len; back++) {
        unsigned char c = p[len - back];
        if (c < 0x80)
            return len; /* ASCII: nothing open */
        if (c >= 0xC0) {
            size_t need = c >= 0xF0 ? 4 : c >= 0xE0 ? 3 : 2;
            return need > back ? len - back : len;
        }
    }
    return len; /* continuation bytes only: not a sequence cut short */
}
