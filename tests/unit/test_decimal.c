/*
 * test_decimal: decimal_format against printf's "%.17g" (plus jansson's
 * ".0" on whole numbers), for chosen hard cases and a few million random
 * doubles of every magnitude the answers carry.
 */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "decimal.h"
#include "harness.h"

static void reference(double v, char *out)
{
    v += 0.0;
    int n = snprintf(out, 64, "%.17g", v);
    if (strpbrk(out, ".eni") == NULL) {
        out[n++] = '.';
        out[n++] = '0';
        out[n] = '\0';
    }
}

/* decimal_format and its portable digit path against printf. */
static int check_one(double v)
{
    char got[DECIMAL_MAX], portable[DECIMAL_MAX], want[64];
    size_t n = decimal_format(v, got);
    size_t portable_n = decimal_format_portable(v, portable);
    reference(v, want);
    if (strcmp(got, want) != 0 || n != strlen(want)) {
        harness_fail(__FILE__, __LINE__, "%a: \"%s\", printf says \"%s\"", v, got, want);
        return 1;
    }
    if (strcmp(portable, want) != 0 || portable_n != strlen(want)) {
        harness_fail(__FILE__, __LINE__, "%a: portably \"%s\", printf says \"%s\"", v, portable,
                     want);
        return 1;
    }
    return 0;
}

/* decimal_format_list of `values` against decimal_format's texts joined
 * by ','. `list` and `joined` have count * (DECIMAL_MAX + 1) bytes. */
static void check_list(const double *values, size_t count, char *list, char *joined)
{
    size_t at = 0;
    for (size_t i = 0; i < count; i++) {
        if (i > 0)
            joined[at++] = ',';
        at += decimal_format(values[i], joined + at);
    }
    joined[at] = '\0';
    size_t n = decimal_format_list(values, count, list);
    CHECK_INT(n, at);
    CHECK_STR(list, joined);
}

TEST(chosen_values)
{
    static const double values[] = {
        0.0, -0.0, 1.0, -1.0, 0.5, 0.1, 0.2, 0.3, 1.0 / 3.0, 2.0 / 3.0, 10.0, 100.0, 1e15, 1e16,
        1e17, 1e20, 1e37, 9.9999999999999999e37, 1e-6, 1e-5, 1e-4, 9.99999e-5, 123456789012345678.0,
        0.70710678118654757, 6.123233995736766e-17, 1e300, 5e-324, 2.2250738585072014e-308,
        1.7976931348623157e308, 99999999999999999.0, 9999999999999998.0, 0.1 + 0.2, 140.0, -3.0,
        49.848484848484851, 184.56030000000001, 1e-7, 4.35, 0.000123456, 12345.678,
        /* The edges of the fixed-notation fast path. */
        0.000244140625, 0.00024414062499999997, 0.00024414062500000005, 4503599627370496.0,
        4503599627370495.5, 4503599627370495.0, 4503599627370497.0, 99999999.999999985, 100000000.0,
        12345678.901234567, 1.5, 2.5, 0.5e-3, 8.881784197001252e-16 * 1e12, 0.0001,
        0.00010000000000000002, 9.9999999999999991e-05, 0.99999999999999989, 0.99999999999999994,
        9.9999999999999982, 99999999999999984.0, 99999999999999992.0, 1e16 - 2.0, 1e16 + 2.0, 0.001,
        0.01, 123.0, 4503599627370497.5, -0.25, -1e-4, 1e-4 * (1 - 1e-16)};
    for (size_t i = 0; i < sizeof values / sizeof values[0]; i++)
        check_one(values[i]);
}

TEST(random_doubles_match_printf)
{
    uint64_t state = 0x9e3779b97f4a7c15ull;
    int failures = 0;
    for (int i = 0; i < 2000000 && failures < 10; i++) {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        double v;
        if (i % 2 == 0) {
            /* Any bit pattern that is a finite double. */
            memcpy(&v, &state, sizeof v);
            if (!isfinite(v))
                continue;
        } else {
            /* Magnitudes answers carry: cm positions, unit matrices, degrees. */
            double unit = (double)(state >> 11) / 9007199254740992.0;
            int scale = (int)(state % 24) - 12;
            v = (unit - 0.5) * pow(10.0, scale);
        }
        failures += check_one(v);
    }
}

/* k / 2^e for small odd k: exact decimal expansions, many of them 18
 * digits or more ending in 5, so ties at the 17th digit, at every binary
 * exponent of the fast path (and past its ends). */
TEST(short_binary_fractions_round_as_printf)
{
    int failures = 0;
    for (int e = -60; e <= 80 && failures < 10; e++) {
        for (uint64_t k = 1; k < 4096 && failures < 10; k += 2) {
            double v = ldexp((double)k, -e);
            failures += check_one(v) + check_one(-v);
            failures += check_one(ldexp((double)((1ull << 52) + k), -e));
        }
    }
}

TEST(whole_numbers_and_ties)
{
    for (int i = -1000; i <= 1000; i++)
        check_one((double)i);
    /* Halfway cases at the 17th digit round to even as printf does. */
    check_one(1.00000000000000005);
    check_one(0.125);
    check_one(0.375);
    check_one(2.5e-6);
}

TEST(lists_write_what_single_values_do)
{
    static const double values[] = {0.0,
                                    -0.0,
                                    1.0,
                                    -140.0,
                                    0.70710678118654757,
                                    1e-7,
                                    1e300,
                                    49.848418089998347,
                                    2.5e-6,
                                    123456789.125,
                                    -3.0,
                                    0.1,
                                    5e-324,
                                    99999999999999999.0,
                                    0.5,
                                    7.0,
                                    -0.25,
                                    1e16,
                                    33.0};
    char list[sizeof values / sizeof values[0] * (DECIMAL_MAX + 1)];
    char expected[sizeof list];
    check_list(values, sizeof values / sizeof values[0], list, expected);
}

/* A long list of every magnitude, repeats, -0, 1.0 and texts longer than
 * the fast path writes: the list is the single values joined by ','. */
TEST(long_lists_write_what_single_values_do)
{
    enum { COUNT = 4000 };
    static double values[COUNT];
    uint64_t state = 0x2545f4914f6cdd1dull;
    for (size_t i = 0; i < COUNT; i++) {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        if (i % 3 == 0 || i < 600) {
            double unit = (double)(state >> 11) / 9007199254740992.0;
            values[i] = (unit - 0.5) * pow(10.0, (int)(state % 30) - 15);
        } else if (i % 7 == 0) {
            values[i] = 1.0;
        } else {
            values[i] = values[state % i]; /* an earlier value again */
        }
    }
    values[7] = -0.0;
    values[8] = 1e-300;
    values[9] = -1.2345678901234567e-100;
    values[10] = 4503599627370496.0;
    static char list[COUNT * (DECIMAL_MAX + 1)], joined[COUNT * (DECIMAL_MAX + 1)];
    check_list(values, COUNT, list, joined);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "decimal");
}
