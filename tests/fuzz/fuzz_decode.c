/*
 * fuzz_decode: arbitrary bytes through the whole upload path, decode_body
 * then decode_json, as the server runs them. Only crashes, sanitizer reports
 * and leaks count as failures; refusing the input is the expected outcome.
 * Built with libFuzzer by `make fuzz`, and replayed over the seed corpus by
 * tests/fuzz/replay.c in `make test`.
 */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>

#include "decode.h"

/* Small caps keep each run fast and reachable by a fuzzer's inputs; the
 * limits' logic is the same at any size. */
#define FUZZ_MAX_INFLATED    ((size_t)1 << 20)
#define FUZZ_MAX_DEPTH       64u
#define FUZZ_MAX_VALUES      ((size_t)20000)
#define FUZZ_MAX_PARSE_BYTES ((size_t)1 << 20)

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    struct err err;
    char *text = NULL;
    size_t text_len = 0;
    enum decode_encoding encoding = DECODE_PLAIN;
    json_t *value = NULL;
    struct limits limits = LIMITS_DEFAULT;

    limits.json_depth = FUZZ_MAX_DEPTH;
    limits.json_values = FUZZ_MAX_VALUES;
    limits.parse_bytes = FUZZ_MAX_PARSE_BYTES;
    err_init(&err);
    if (decode_body(data, size, FUZZ_MAX_INFLATED, &text, &text_len, &encoding, &err) == 0) {
        /* The contract promises a terminated text: make ASan check it. */
        if (text[text_len] != '\0' || decode_encoding_name(encoding) == NULL)
            abort();
        err_clear(&err);
        if (decode_json(text, text_len, &limits, &value, &err) == 0 && value == NULL)
            abort();
    }
    json_decref(value);
    free(text);
    err_free(&err);
    return 0;
}
