/*
 * decimal: doubles as JSON number text, fast.
 *
 * The text is exactly what printf's "%.17g" gives (17 significant digits,
 * correctly rounded, half to even), with ".0" added to whole numbers as
 * jansson writes reals, so answers read the same as the rest of the API's;
 * -0 is written 0. printf's general conversion costs a quarter of a
 * microsecond a number, and a whole figure's answer has thousands: the
 * common range (1e-6 <= |v| < 1e38) is converted here with 128-bit integer
 * arithmetic, exactly; the rest falls back to snprintf.
 */
#ifndef DSOND_DECIMAL_H
#define DSOND_DECIMAL_H

#include <stddef.h>

/* Room decimal_format needs, NUL included. */
#define DECIMAL_MAX 40

/* Writes finite `v` into `out` (DECIMAL_MAX bytes); returns the length. */
size_t decimal_format(double v, char out[DECIMAL_MAX]);

/* Writes `count` finite values separated by ',' into `out` (room for
 * count * (DECIMAL_MAX + 1) bytes), NUL-terminated; returns the length.
 * The same text as decimal_format's, faster for many values. */
size_t decimal_format_list(const double *values, size_t count, char *out);

#endif
