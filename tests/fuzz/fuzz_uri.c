/*
 * fuzz_uri: arbitrary text as a DSON URI, a channel key and a content path.
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "channel_key.h"
#include "uri.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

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
    if (uri_parse(text, &parsed, &err) == 0)
        uri_free(&parsed);
    if (channel_key_parse(text, &key, &err) == 0)
        channel_key_free(&key);
    if (uri_normalize_path(text, "/data/base", &normalized, &err) == 0) {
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
