/*
 * fuzz_uri: arbitrary text as a DSON URI, a channel key and a content path.
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "channel_key.h"
#include "uri.h"
#include "utf8.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* What parses or normalises is stored and shown: it must be UTF-8, and so
 * must every error, which becomes a problem body. */
static void require_utf8(const char *text)
{
    if (text != NULL && !utf8_valid(text, strlen(text), NULL))
        abort();
}

static void require_utf8_err(const struct err *err)
{
    require_utf8(err->detail);
    require_utf8(err->field);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char *text = malloc(size + 1);
    struct err err;
    struct uri parsed;
    struct channel_key key;
    char *normalized = NULL, *decoded = NULL;
    if (text == NULL)
        return 0;
    memcpy(text, data, size);
    text[size] = '\0';
    err_init(&err);
    if (uri_parse(text, &parsed, &err) == 0) {
        require_utf8(parsed.node_path);
        require_utf8(parsed.node_selector);
        require_utf8(parsed.file_path);
        require_utf8(parsed.asset_id);
        require_utf8(parsed.property);
        uri_free(&parsed);
    }
    require_utf8_err(&err);
    if (channel_key_parse(text, &key, &err) == 0)
        channel_key_free(&key);
    require_utf8_err(&err);
    if (uri_decode(text, size, &decoded, &err) == 0) {
        require_utf8(decoded);
        free(decoded);
        decoded = NULL;
    }
    require_utf8_err(&err);
    int normalized_rc = uri_normalize_path(text, "/data/base", &normalized, &err);
    require_utf8_err(&err);
    if (normalized_rc == 0) {
        require_utf8(normalized);
        char *key_text = uri_path_key(normalized);
        char *dir = uri_dirname(normalized);
        char *encoded = uri_for_node(normalized, text);
        /* What we encode must decode back to the same text. */
        char *plain = uri_encode(normalized);
        if (plain != NULL && uri_decode(plain, strlen(plain), &decoded, &err) == 0 &&
            strcmp(decoded, normalized) != 0)
            abort();
        free(plain);
        free(key_text);
        free(dir);
        free(encoded);
        free(normalized);
    }
    free(decoded);
    err_free(&err);
    free(text);
    return 0;
}
