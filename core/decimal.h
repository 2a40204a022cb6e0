/*
 * decimal: doubles as JSON number text, fast.
 *
 * The text is exactly what printf's "%.17g" gives (17 significant digits,
 * correctly rounded, half to even), with ".0" added to whole numbers as
 * jansson writes reals, so answers read the same as the rest of the API's;
 * -0 is written 0. printf's general conversion costs a quarter of a
 * microsecond a number, and a whole figure's answer has thousands: most of
 * the fixed-notation range (1e-4 <= |v| < 2^52), nearly every number of an
 * answer, takes a branch-free path (exact integer digits, rounded without
 * comparing, sixteen written at a time), about 13 ns a number in a list,
 * which goes in two passes (every value's digits, then every value's text);
 * the rest of 1e-6 <= |v| < 1e38 is converted with 128-bit integer
 * arithmetic, exactly; the rest falls back to snprintf.
 */
#ifndef DSOND_DECIMAL_H
#define DSOND_DECIMAL_H

#include <stdbool.h>
#include <stddef.h>

/* Room decimal_format needs, NUL included. */
#define DECIMAL_MAX 40

/* Writes finite `v` into `out` (DECIMAL_MAX bytes); returns the length. */
size_t decimal_format(double v, char out[DECIMAL_MAX]);

/* The same text by the digit path of a processor without SSE2 (integer
 * lanes), which an x86-64 build never takes otherwise: for the tests. */
size_t decimal_format_portable(double v, char out[DECIMAL_MAX]);

/* Writes `count` finite values separated by ',' into `out` (room for
 * count * (DECIMAL_MAX + 1) bytes), NUL-terminated; returns the length.
 * The same text as decimal_format's, faster for many values. */
size_t decimal_format_list(const double *values, size_t count, char *out);

#endif
