/*
 * negotiate: list elements are read one at a time, "token *( ; param )"
 * between commas, whitespace around each part ignored; nothing here
 * allocates.
 */
#include "negotiate.h"

#include <string.h>
#include <strings.h>

/* One element of a comma-separated header list. */
struct element {
    const char *value; /* the element up to its first ';', trimmed */
    size_t value_len;
    int q; /* its q parameter in thousandths (1000 when absent), -1 when malformed */
};

static bool is_space(char c)
{
    return c == ' ' || c == '\t';
}

/*
 * A qvalue (RFC 9110 12.4.2): "0" or "1", optionally a '.' and up to three
 * digits ("1" only with zeros after it). In thousandths, or -1.
 */
static int parse_q(const char *text, size_t len)
{
    if (len == 0 || (text[0] != '0' && text[0] != '1'))
        return -1;
    int value = (text[0] - '0') * 1000;
    if (len == 1)
        return value;
    if (text[1] != '.' || len > 5)
        return -1;
    int scale = 100;
    for (size_t i = 2; i < len; i++, scale /= 10) {
        if (text[i] < '0' || text[i] > '9')
            return -1;
        value += (text[i] - '0') * scale;
    }
    return value <= 1000 ? value : -1;
}

/*
 * Reads the element at *cursor and moves the cursor past it and its comma.
 * Returns false at the end of the list. Empty elements ("a,,b") are skipped,
 * as RFC 9110 5.6.1 says recipients must.
 */
static bool next_element(const char **cursor, struct element *out)
{
    const char *p = *cursor;
    for (;;) {
        while (is_space(*p) || *p == ',')
            p++;
        if (*p == '\0') {
            *cursor = p;
            return false;
        }
        const char *end = p + strcspn(p, ",");
        const char *semicolon = memchr(p, ';', (size_t)(end - p));
        const char *value_end = semicolon != NULL ? semicolon : end;
        while (value_end > p && is_space(value_end[-1]))
            value_end--;
        out->value = p;
        out->value_len = (size_t)(value_end - p);
        out->q = 1000;
        for (const char *param = semicolon; param != NULL && param < end;) {
            param++;
            while (param < end && is_space(*param))
                param++;
            if (param >= end)
                break;
            const char *param_end = memchr(param, ';', (size_t)(end - param));
            if (param_end == NULL)
                param_end = end;
            const char *trim = param_end;
            while (trim > param && is_space(trim[-1]))
                trim--;
            if (trim - param >= 2 && (param[0] == 'q' || param[0] == 'Q') && param[1] == '=')
                out->q = parse_q(param + 2, (size_t)(trim - param - 2));
            param = param_end < end ? param_end : NULL;
        }
        *cursor = *end == ',' ? end + 1 : end;
        if (out->value_len > 0)
            return true;
        p = *cursor;
    }
}

static bool element_is(const struct element *e, const char *text)
{
    size_t len = strlen(text);
    return e->value_len == len && strncasecmp(e->value, text, len) == 0;
}

bool negotiate_accepts_type(const char *accept, const char *type)
{
    if (accept == NULL)
        return true;
    const char *slash = strchr(type, '/');
    size_t major_len = slash != NULL ? (size_t)(slash - type) : strlen(type);
    int best_rank = -1, best_q = 0;
    bool any = false;
    const char *cursor = accept;
    struct element e;
    while (next_element(&cursor, &e)) {
        if (e.q < 0)
            continue;
        const char *range_slash = memchr(e.value, '/', e.value_len);
        if (range_slash == NULL)
            continue;
        any = true;
        size_t range_major = (size_t)(range_slash - e.value);
        size_t range_minor = e.value_len - range_major - 1;
        int rank;
        if (range_major == 1 && e.value[0] == '*' && range_minor == 1 && range_slash[1] == '*')
            rank = 0;
        else if (range_major == major_len && strncasecmp(e.value, type, major_len) == 0 &&
                 range_minor == 1 && range_slash[1] == '*')
            rank = 1;
        else if (slash != NULL && e.value_len == strlen(type) &&
                 strncasecmp(e.value, type, e.value_len) == 0)
            rank = 2;
        else
            continue;
        /* Of two equally specific ranges, the one that accepts wins. */
        if (rank > best_rank || (rank == best_rank && e.q > best_q)) {
            best_rank = rank;
            best_q = e.q;
        }
    }
    /* A field with no element that parses says nothing: anything goes. */
    if (!any)
        return true;
    return best_rank >= 0 && best_q > 0;
}

enum negotiate_coding negotiate_coding(const char *accept_encoding, bool worth_it)
{
    if (accept_encoding == NULL)
        return NEGOTIATE_IDENTITY;
    /* -1: not named. */
    int gzip = -1, deflate = -1, identity = -1, star = -1;
    const char *cursor = accept_encoding;
    struct element e;
    while (next_element(&cursor, &e)) {
        if (e.q < 0)
            continue;
        int *slot = element_is(&e, "gzip") || element_is(&e, "x-gzip") ? &gzip
                    : element_is(&e, "deflate")                        ? &deflate
                    : element_is(&e, "identity")                       ? &identity
                    : element_is(&e, "*")                              ? &star
                                                                       : NULL;
        if (slot != NULL && e.q > *slot)
            *slot = e.q;
    }
    /* What is not named takes "*"'s q, or is refused; identity is acceptable
     * unless refused by name or by "*", and unnamed it comes last: a client
     * that names a coding wants it. */
    if (gzip < 0)
        gzip = star > 0 ? star : 0;
    if (deflate < 0)
        deflate = star > 0 ? star : 0;
    if (identity < 0)
        identity = star >= 0 ? star : 1;
    enum negotiate_coding coding = gzip >= deflate ? NEGOTIATE_GZIP : NEGOTIATE_DEFLATE;
    int coding_q = gzip >= deflate ? gzip : deflate;
    if (coding_q > 0 && (worth_it || identity == 0) && coding_q >= identity)
        return coding;
    if (identity > 0)
        return NEGOTIATE_IDENTITY;
    return coding_q > 0 ? coding : NEGOTIATE_NONE;
}

const char *negotiate_coding_name(enum negotiate_coding coding)
{
    switch (coding) {
    case NEGOTIATE_GZIP:
        return "gzip";
    case NEGOTIATE_DEFLATE:
        return "deflate";
    case NEGOTIATE_IDENTITY:
    case NEGOTIATE_NONE:
        break;
    }
    return NULL;
}

/* Whether `content_type` (parameters aside) is one of the `count` kinds. */
static bool type_is_one_of(const char *content_type, const char *const *kinds, size_t count)
{
    const char *p = content_type;
    while (is_space(*p))
        p++;
    size_t len = strcspn(p, ";");
    while (len > 0 && is_space(p[len - 1]))
        len--;
    for (size_t i = 0; i < count; i++)
        if (strlen(kinds[i]) == len && strncasecmp(p, kinds[i], len) == 0)
            return true;
    return false;
}

bool negotiate_bundle_type(const char *content_type)
{
    static const char *const kinds[] = {"application/zip",    "application/x-zip-compressed",
                                        "application/x-tar",  "application/gzip",
                                        "application/x-gzip", "application/octet-stream"};
    return type_is_one_of(content_type, kinds, sizeof kinds / sizeof kinds[0]);
}

bool negotiate_upload_type(const char *content_type)
{
    static const char *const kinds[] = {"application/json", "application/gzip",
                                        "application/x-gzip", "application/zlib",
                                        "application/octet-stream"};
    const char *p = content_type;
    while (is_space(*p))
        p++;
    size_t len = strcspn(p, ";");
    while (len > 0 && is_space(p[len - 1]))
        len--;
    for (size_t i = 0; i < sizeof kinds / sizeof kinds[0]; i++)
        if (strlen(kinds[i]) == len && strncasecmp(p, kinds[i], len) == 0)
            return true;
    return false;
}

bool negotiate_request_coding(const char *content_encoding)
{
    unsigned codings = 0;
    const char *cursor = content_encoding;
    struct element e;
    while (next_element(&cursor, &e)) {
        if (element_is(&e, "identity"))
            continue;
        if (!element_is(&e, "gzip") && !element_is(&e, "x-gzip") && !element_is(&e, "deflate"))
            return false;
        codings++;
    }
    return codings <= 1;
}

bool negotiate_etag_is_any(const char *list)
{
    while (is_space(*list))
        list++;
    size_t len = strlen(list);
    while (len > 0 && is_space(list[len - 1]))
        len--;
    return len == 1 && list[0] == '*';
}

bool negotiate_etag_listed(const char *list, const char *tag, bool weak)
{
    size_t tag_len = strlen(tag);
    const char *p = list;
    for (;;) {
        while (is_space(*p) || *p == ',')
            p++;
        if (*p == '\0')
            return false;
        bool is_weak = p[0] == 'W' && p[1] == '/';
        if (is_weak)
            p += 2;
        const char *start, *end;
        if (*p == '"') {
            start = ++p;
            end = strchr(start, '"');
            if (end == NULL)
                return false;
            p = end + 1;
        } else {
            start = p;
            while (*p != '\0' && *p != ',' && !is_space(*p))
                p++;
            end = p;
        }
        if ((weak || !is_weak) && (size_t)(end - start) == tag_len &&
            memcmp(start, tag, tag_len) == 0)
            return true;
    }
}
