/*
 * fuzz_dson: arbitrary bytes through the whole ingest front end short of
 * the cache: decode, JSON, DSON validation, reference resolution.
 */
#include <stdint.h>
#include <stdlib.h>

#include "decode.h"
#include "dson.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    struct limits limits = LIMITS_DEFAULT;
    struct err err;
    char *text = NULL;
    size_t text_len = 0;
    enum decode_encoding encoding;
    json_t *root = NULL;
    struct dson_file doc;
    err_init(&err);
    limits.nodes_per_file = 1000;
    if (decode_body(data, size, (size_t)1 << 20, &text, &text_len, &encoding, &err) != 0)
        goto out;
    if (decode_json(text, text_len, 64, &root, &err) != 0)
        goto out;
    if (dson_parse(root, &limits, &doc, &err) == 0)
        dson_resolve_refs(&doc, "/data/fuzz/Figure.dsf", &err);
    dson_file_free(&doc);
out:
    json_decref(root);
    free(text);
    err_free(&err);
    return 0;
}
