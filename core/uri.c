/*
 * uri: splitting, decoding, encoding and normalising DSON addresses.
 */
#include "uri.h"

#include <ctype.h>
#include <stdlib.h>
#include <string.h>

#include "hex.h"
#include "limits.h"
#include "utf8.h"

/*
 * Percent-decodes `len` bytes of `text`; `offset` is where they start in the
 * text the caller was given, for the error's offset. With `strict`, a '%'
 * not followed by two hex digits is an error; without, it stays as written.
 */
static int decode(const char *text, size_t len, size_t offset, bool strict, char **out,
                  struct err *err)
{
    char *result = malloc(len + 1);
    size_t used = 0;
    if (result == NULL)
        return err_nomem(err);
    for (size_t i = 0; i < len; i++) {
        unsigned char c = (unsigned char)text[i];
        if (c == '%') {
            int hi = i + 2 < len ? hex_value((unsigned char)text[i + 1]) : -1;
            int lo = i + 2 < len ? hex_value((unsigned char)text[i + 2]) : -1;
            if (hi >= 0 && lo >= 0) {
                int byte = hi * 16 + lo;
                if (byte == 0) {
                    free(result);
                    err_set(err, ERR_INVALID, "invalid-uri", "%%00 (NUL) in a URI at offset %zu",
                            offset + i);
                    err_set_offset(err, (long long)offset + (long long)i);
                    return -1;
                }
                result[used++] = (char)byte;
                i += 2;
                continue;
            }
            if (strict) {
                free(result);
                err_set(err, ERR_INVALID, "invalid-uri",
                        "'%%' not followed by two hex digits at offset %zu (a '%%' itself is "
                        "written %%25)",
                        offset + i);
                err_set_offset(err, (long long)offset + (long long)i);
                return -1;
            }
        }
        if (c == '\0') {
            free(result);
            return err_set(err, ERR_INVALID, "invalid-uri", "NUL byte in a URI at offset %zu",
                           offset + i);
        }
        result[used++] = (char)c;
    }
    result[used] = '\0';
    /* What decodes is what gets stored and shown (paths, ids), so it is
     * checked here, once for every caller: "%ff" or "%c0%af" are ASCII as
     * written and become bytes that are not UTF-8 only now. */
    if (utf8_check(result, used, "the percent-decoded text", NULL, err) != 0) {
        free(result);
        return -1;
    }
    *out = result;
    return 0;
}

int uri_decode(const char *text, size_t len, char **out, struct err *err)
{
    return decode(text, len, 0, false, out, err);
}

char *uri_encode(const char *text)
{
    static const char hex[] = "0123456789ABCDEF";
    size_t len = strlen(text);
    char *out = malloc(len * 3 + 1);
    size_t used = 0;
    if (out == NULL)
        return NULL;
    for (size_t i = 0; i < len; i++) {
        unsigned char c = (unsigned char)text[i];
        bool keep = isalnum(c) || strchr("-._~/!$&'()*+,;=@", c) != NULL;
        if (c >= 0x80 || c < 0x20)
            keep = false;
        if (keep) {
            out[used++] = (char)c;
        } else {
            out[used++] = '%';
            out[used++] = hex[c >> 4];
            out[used++] = hex[c & 15];
        }
    }
    out[used] = '\0';
    return out;
}

void uri_free(struct uri *u)
{
    if (u == NULL)
        return;
    free(u->node_path);
    free(u->node_selector);
    free(u->file_path);
    free(u->asset_id);
    free(u->property);
    memset(u, 0, sizeof *u);
}

struct part_decoder {
    const char *text; /* the whole URI, for offsets */
    bool strict;
};

static int decode_part(const struct part_decoder *d, const char *start, const char *end, char **out,
                       struct err *err)
{
    return decode(start, (size_t)(end - start), (size_t)(start - d->text), d->strict, out, err);
}

static int parse(const char *text, bool strict, struct uri *out, struct err *err)
{
    const struct part_decoder d = {text, strict};
    memset(out, 0, sizeof *out);
    if (text == NULL || text[0] == '\0')
        return err_set(err, ERR_INVALID, "invalid-uri", "empty URI");
    for (const char *p = text; *p; p++)
        if ((unsigned char)*p < 0x20 || (unsigned char)*p == 0x7f)
            return err_set(err, ERR_INVALID, "invalid-uri",
                           "NUL or control character in URI at offset %zu", (size_t)(p - text));
    /* The text as written too: "\xc3%a9" decodes to UTF-8 but is not, and
     * callers echo what was written (an unmatched channel key). */
    if (utf8_check(text, strlen(text), "the URI", NULL, err) != 0)
        return -1;

    const char *p = text;
    if (strncmp(p, "name:", 5) == 0) {
        out->scheme = URI_SCHEME_NAME;
        out->explicit_scheme = true;
        p += 5;
    } else if (strncmp(p, "id:", 3) == 0) {
        out->scheme = URI_SCHEME_ID;
        out->explicit_scheme = true;
        p += 3;
    }
    if (out->explicit_scheme && strncmp(p, "//", 2) == 0)
        p += 2;
    else if (out->explicit_scheme && strncmp(p, "/@", 2) == 0)
        p += 1; /* "name:/@selection/..." is written too */

    const char *end = p + strlen(p);
    const char *query = strchr(p, '?');
    const char *body_end = query != NULL ? query : end;
    /* The node path ends at the first ':' of the part before '?'. */
    const char *colon = memchr(p, ':', (size_t)(body_end - p));
    const char *file_start = p;
    if (colon != NULL) {
        const char *node_end = colon;
        const char *selector = memchr(p, '#', (size_t)(colon - p));
        if (selector != NULL) {
            if (decode_part(&d, selector + 1, colon, &out->node_selector, err) != 0)
                goto fail;
            node_end = selector;
        }
        if (decode_part(&d, p, node_end, &out->node_path, err) != 0)
            goto fail;
        file_start = colon + 1;
    }
    const char *hash = memchr(file_start, '#', (size_t)(body_end - file_start));
    const char *file_end = hash != NULL ? hash : body_end;
    if (file_end > file_start || hash != NULL || colon == NULL) {
        if (decode_part(&d, file_start, file_end, &out->file_path, err) != 0)
            goto fail;
    }
    if (hash != NULL && decode_part(&d, hash + 1, body_end, &out->asset_id, err) != 0)
        goto fail;
    if (query != NULL && decode_part(&d, query + 1, end, &out->property, err) != 0)
        goto fail;
    return 0;
fail:
    uri_free(out);
    err_set_field(err, text);
    return -1;
}

int uri_parse(const char *text, struct uri *out, struct err *err)
{
    return parse(text, false, out, err);
}

int uri_parse_strict(const char *text, struct uri *out, struct err *err)
{
    return parse(text, true, out, err);
}

/* Written once at startup (uri_set_max_path_bytes), read by every thread after. */
static size_t max_path_bytes = LIMIT_CONTENT_PATH_BYTES;

void uri_set_max_path_bytes(size_t bytes)
{
    max_path_bytes =
        bytes > 0 && bytes <= LIMIT_CONTENT_PATH_BYTES ? bytes : LIMIT_CONTENT_PATH_BYTES;
}

size_t uri_max_path_bytes(void)
{
    return max_path_bytes;
}

int uri_normalize_path(const char *path, const char *base_dir, char **out, struct err *err)
{
    char *joined = NULL, *result = NULL;
    int rc = -1;
    if (path == NULL || path[0] == '\0') {
        err_set(err, ERR_INVALID, "invalid-path", "empty content path");
        goto out;
    }
    /* Every content path goes through here before it is stored or looked
     * up: one that is not UTF-8 could be stored but never listed. The field
     * names it rather than quoting it, which would not be UTF-8 either. */
    if (utf8_check(path, strlen(path), "the content path", "path", err) != 0)
        goto out;
    /* "C:\...", "/C:/..." and "file:..." are host paths (real asset_info.id
     * values carry them), which would name files outside any content root. */
    const char *first = path;
    while (*first == '/' || *first == '\\')
        first++;
    size_t first_len = strcspn(first, "/\\");
    if (first_len > 0 && first[first_len - 1] == ':') {
        err_set(err, ERR_INVALID, "path-escape",
                "'%s' is an absolute host path, not a path relative to a content root", path);
        err_set_field(err, path);
        goto out;
    }
    bool absolute = path[0] == '/' || path[0] == '\\';
    size_t base_len = (!absolute && base_dir != NULL) ? strlen(base_dir) : 0;
    joined = malloc(base_len + strlen(path) + 3);
    if (joined == NULL) {
        err_nomem(err);
        goto out;
    }
    size_t at = 0;
    if (base_len > 0) {
        memcpy(joined, base_dir, base_len);
        joined[base_len] = '/';
        at = base_len + 1;
    }
    memcpy(joined + at, path, strlen(path) + 1);

    result = malloc(strlen(joined) + 2);
    if (result == NULL) {
        err_nomem(err);
        goto out;
    }
    size_t used = 0;
    const char *segment = joined;
    while (*segment != '\0') {
        while (*segment == '/' || *segment == '\\')
            segment++;
        if (*segment == '\0')
            break;
        const char *stop = segment;
        while (*stop != '\0' && *stop != '/' && *stop != '\\') {
            if ((unsigned char)*stop < 0x20 || (unsigned char)*stop == 0x7f) {
                err_set(err, ERR_INVALID, "invalid-path",
                        "NUL or control character in content path '%s'", path);
                err_set_field(err, path);
                goto out;
            }
            stop++;
        }
        size_t seg_len = (size_t)(stop - segment);
        if (seg_len == 2 && segment[0] == '.' && segment[1] == '.') {
            err_set(err, ERR_INVALID, "path-escape",
                    "content path '%s' has a '..' segment; content paths cannot leave the root",
                    path);
            err_set_field(err, path);
            goto out;
        }
        if (!(seg_len == 1 && segment[0] == '.')) {
            if (used + 1 + seg_len > max_path_bytes) {
                err_set(err, ERR_TOO_LONG, "path-too-long",
                        "the content path '%.80s...' is longer than %zu bytes (max_path_bytes)",
                        path, max_path_bytes);
                err_set_field(err, path);
                goto out;
            }
            result[used++] = '/';
            memcpy(result + used, segment, seg_len);
            used += seg_len;
        }
        segment = stop;
    }
    if (used == 0) {
        err_set(err, ERR_INVALID, "invalid-path", "content path '%s' names no file", path);
        err_set_field(err, path);
        goto out;
    }
    result[used] = '\0';
    *out = result;
    result = NULL;
    rc = 0;
out:
    free(joined);
    free(result);
    return rc;
}

char *uri_path_key(const char *path)
{
    char *key = strdup(path);
    if (key == NULL)
        return NULL;
    for (char *p = key; *p; p++)
        if (*p >= 'A' && *p <= 'Z')
            *p = (char)(*p - 'A' + 'a');
    return key;
}

char *uri_dirname(const char *path)
{
    const char *slash = strrchr(path, '/');
    if (slash == NULL || slash == path)
        return strdup("/");
    return strndup(path, (size_t)(slash - path));
}

char *uri_for_node(const char *path, const char *id)
{
    char *encoded_path = uri_encode(path);
    char *encoded_id = id != NULL ? uri_encode(id) : NULL;
    char *result = NULL;
    if (encoded_path == NULL || (id != NULL && encoded_id == NULL))
        goto out;
    size_t path_len = strlen(encoded_path);
    size_t id_len = encoded_id != NULL ? strlen(encoded_id) : 0;
    result = malloc(path_len + (encoded_id != NULL ? 1 + id_len : 0) + 1);
    if (result == NULL)
        goto out;
    memcpy(result, encoded_path, path_len + 1);
    if (encoded_id != NULL) {
        result[path_len] = '#';
        memcpy(result + path_len + 1, encoded_id, id_len + 1);
    }
out:
    free(encoded_path);
    free(encoded_id);
    return result;
}
