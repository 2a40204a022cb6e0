/*
 * fuzz_formula: arbitrary bytes as a formula object (parse and check), its
 * cache encoding (must decode to the same program and evaluate the same),
 * arbitrary bytes as an encoding (must be refused or decode to something
 * that runs), and arbitrary doubles through decimal_format (must read back
 * as the same double).
 */
#include <jansson.h>
#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "decimal.h"
#include "formula.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void run(const struct formula *f, double *result, int *rc)
{
    double inputs[FORMULA_MAX_OPERATIONS];
    for (size_t i = 0; i < f->input_count; i++)
        inputs[i] = (double)i * 7.5 - 20.0;
    *rc = formula_evaluate(f->ops, f->op_count, inputs, result);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    struct err err;
    err_init(&err);
    json_t *object = json_loadb((const char *)data, size, JSON_DECODE_ANY, NULL);
    struct formula parsed = {0}, decoded = {0};
    if (object != NULL &&
        formula_parse(object, "/data/Fuzz/Figure.dsf", "/formulas/0", &parsed, &err) == 0) {
        unsigned char *bytes = NULL;
        size_t length = 0;
        if (formula_encode(&parsed, &bytes, &length, &err) != 0)
            abort(); /* what parses must encode */
        if (formula_decode(bytes, length, &decoded, &err) != 0)
            abort(); /* and decode */
        double a = 0, b = 0;
        int rc_a, rc_b;
        run(&parsed, &a, &rc_a);
        run(&decoded, &b, &rc_b);
        if (rc_a != rc_b || (rc_a == 0 && memcmp(&a, &b, sizeof a) != 0))
            abort();
        free(bytes);
    }
    formula_free(&parsed);
    formula_free(&decoded);
    json_decref(object);
    /* The bytes as a stored program: refused, or a program that runs. */
    struct formula stored = {0};
    if (formula_decode(data, size, &stored, &err) == 0) {
        double r;
        int rc;
        run(&stored, &r, &rc);
    }
    formula_free(&stored);
    /* Every 8 bytes as a double, printed and read back. */
    for (size_t at = 0; at + 8 <= size && at < 256; at += 8) {
        double v;
        memcpy(&v, data + at, sizeof v);
        if (!isfinite(v))
            continue;
        char text[DECIMAL_MAX];
        decimal_format(v, text);
        if (strtod(text, NULL) != v)
            abort();
    }
    err_free(&err);
    return 0;
}
