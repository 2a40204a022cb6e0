/*
 * decimal: |v| = m * 2^e exactly (m < 2^53); the 17 significant digits are
 * D = round(m * 2^e / 10^k) for the k that puts D in [10^16, 10^17). In the
 * range handled here the numerator and denominator of that fraction both
 * fit in 128 bits, so the division and its rounding are exact.
 */
#include "decimal.h"

#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

typedef unsigned __int128 u128;

static const uint64_t ten_16 = 10000000000000000ull;
static const uint64_t ten_17 = 100000000000000000ull;

static u128 power_of_ten(int n)
{
    u128 p = 1;
    while (n-- > 0)
        p *= 10;
    return p;
}

/* D and k with |v| ~ D * 10^k, or false outside the exact range. */
static bool digits_of(double v, uint64_t *digits, int *exponent)
{
    double magnitude = fabs(v);
    if (!(magnitude >= 1e-6 && magnitude < 1e38))
        return false;
    int e2;
    double fraction = frexp(magnitude, &e2);
    uint64_t m = (uint64_t)ldexp(fraction, 53);
    int e = e2 - 53;
    int k = (int)floor(log10(magnitude)) - 16;
    for (int attempt = 0; attempt < 3; attempt++) {
        /* m * 10^23 would not fit in 128 bits. */
        if (k < -22)
            return false;
        u128 numerator = m, denominator = 1;
        if (e >= 0)
            numerator <<= e;
        else
            denominator <<= -e;
        if (k >= 0)
            denominator *= power_of_ten(k);
        else
            numerator *= power_of_ten(-k);
        u128 quotient = numerator / denominator, remainder = numerator % denominator;
        /* The digit count is decided before rounding: a value just under
         * 10^n rounds up to 10^n at the wrong k otherwise. */
        if (quotient < ten_16) {
            k--;
            continue;
        }
        u128 twice = remainder << 1;
        if (twice > denominator || (twice == denominator && (quotient & 1)))
            quotient++;
        if (quotient >= ten_17) {
            /* 99999999999999999.5 rounds up to 10^17: one digit fewer. */
            if (quotient == ten_17) {
                *digits = ten_16;
                *exponent = k + 1;
                return true;
            }
            k++;
            continue;
        }
        *digits = (uint64_t)quotient;
        *exponent = k;
        return true;
    }
    return false;
}

static size_t fallback(double v, char *out)
{
    int n = snprintf(out, DECIMAL_MAX, "%.17g", v);
    if (strpbrk(out, ".eni") == NULL && n < DECIMAL_MAX - 3) {
        out[n++] = '.';
        out[n++] = '0';
        out[n] = '\0';
    }
    return (size_t)n;
}

size_t decimal_format(double v, char out[DECIMAL_MAX])
{
    v += 0.0; /* no -0 */
    if (v == 0.0) {
        memcpy(out, "0.0", 4);
        return 3;
    }
    uint64_t digits;
    int k;
    if (!digits_of(v, &digits, &k))
        return fallback(v, out);
    char text[17];
    for (int i = 16; i >= 0; i--) {
        text[i] = (char)('0' + digits % 10);
        digits /= 10;
    }
    int count = 17;
    while (count > 1 && text[count - 1] == '0')
        count--;
    int x = k + 16; /* the decimal exponent of the first digit */
    char *p = out;
    if (v < 0)
        *p++ = '-';
    if (x < -4 || x >= 17) {
        *p++ = text[0];
        if (count > 1) {
            *p++ = '.';
            memcpy(p, text + 1, (size_t)count - 1);
            p += count - 1;
        }
        p += snprintf(p, 8, "e%c%02d", x < 0 ? '-' : '+', x < 0 ? -x : x);
    } else if (x >= 0) {
        for (int i = 0; i <= x; i++)
            *p++ = i < count ? text[i] : '0';
        *p++ = '.';
        if (count > x + 1) {
            memcpy(p, text + x + 1, (size_t)(count - x - 1));
            p += count - x - 1;
        } else {
            *p++ = '0'; /* a whole number, written as jansson writes reals */
        }
    } else {
        *p++ = '0';
        *p++ = '.';
        for (int i = 0; i < -x - 1; i++)
            *p++ = '0';
        memcpy(p, text, (size_t)count);
        p += count;
    }
    *p = '\0';
    return (size_t)(p - out);
}
