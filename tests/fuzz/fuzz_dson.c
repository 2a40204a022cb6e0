/*
 * fuzz_dson: arbitrary bytes through the whole ingest front end short of
 * the cache: decode, JSON, DSON validation, reference resolution.
 */
#include <stdint.h>
#include <stdlib.h>

#include "anim.h"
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
    limits.json_depth = 64;
    if (decode_body(data, size, (size_t)1 << 20, &text, &text_len, &encoding, &err) != 0)
        goto out;
    if (decode_json(text, text_len, &limits, &root, &err) != 0)
        goto out;
    if (dson_parse(root, &limits, &doc, &err) == 0) {
        dson_resolve_refs(&doc, "/data/fuzz/Figure.dsf", &err);
        /* Evaluate what was accepted, at the ends, between and outside keys. */
        for (size_t i = 0; i < doc.animation_count; i++) {
            json_t *keys_json = json_loads(doc.animations[i].keys, 0, NULL);
            struct anim_key *keys = NULL;
            size_t count = 0;
            if (anim_parse_keys(keys_json, "/keys", &keys, &count, &err) == 0) {
                const double times[] = {-1, 0, 0.25, 0.5, 1, 1.5, 1e9};
                for (size_t t = 0; t < sizeof times / sizeof times[0]; t++)
                    (void)anim_evaluate(keys, count, times[t]);
            }
            free(keys);
            json_decref(keys_json);
        }
    }
    dson_file_free(&doc);
out:
    json_decref(root);
    free(text);
    err_free(&err);
    return 0;
}
