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

/* 10^0 .. 10^38, filled before main (no lock needed afterwards). */
static u128 powers_of_ten[39];

__attribute__((constructor)) static void fill_powers(void)
{
    powers_of_ten[0] = 1;
    for (int i = 1; i < 39; i++)
        powers_of_ten[i] = powers_of_ten[i - 1] * 10;
}

/* 10^0 .. 10^19: every one that fits 64 bits. */
static const uint64_t powers_of_ten_64[20] = {1ull,
                                              10ull,
                                              100ull,
                                              1000ull,
                                              10000ull,
                                              100000ull,
                                              1000000ull,
                                              10000000ull,
                                              100000000ull,
                                              1000000000ull,
                                              10000000000ull,
                                              100000000000ull,
                                              1000000000000ull,
                                              10000000000000ull,
                                              100000000000000ull,
                                              1000000000000000ull,
                                              10000000000000000ull,
                                              100000000000000000ull,
                                              1000000000000000000ull,
                                              10000000000000000000ull};

/* 10^0 .. 10^22: every one a double exactly. */
static const double exact_tens[23] = {1e0,  1e1,  1e2,  1e3,  1e4,  1e5,  1e6,  1e7,
                                      1e8,  1e9,  1e10, 1e11, 1e12, 1e13, 1e14, 1e15,
                                      1e16, 1e17, 1e18, 1e19, 1e20, 1e21, 1e22};

/*
 * The same for 1e-6 <= |v| < 1e17 without integer division: with n =
 * 16 - X (X the decimal exponent) 10^n is a double exactly, and
 * v * 10^n = p + r exactly, p the rounded product and r = fma(v, 10^n, -p)
 * its error. In [10^16, 10^17) p is a whole number and |r| is at most half
 * its spacing, so rounding p + r to a whole number, half to even, is exact.
 */
/* 10^-7 .. 10^17 as the nearest doubles: good enough to guess the decimal
 * exponent, which the exact test below then confirms. */
static const double nearest_tens[25] = {1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1, 1e0, 1e1,
                                        1e2,  1e3,  1e4,  1e5,  1e6,  1e7,  1e8,  1e9, 1e10,
                                        1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17};

static bool digits_by_fma(double magnitude, int x, uint64_t *digits, int *exponent)
{
    /* The binary exponent guesses x or one less. */
    if (x >= -8 && x <= 16 && magnitude >= nearest_tens[x + 8])
        x++;
    for (int attempt = 0; attempt < 3; attempt++) {
        int n = 16 - x;
        if (n < 0 || n > 22)
            return false;
        double p = magnitude * exact_tens[n];
        double r = fma(magnitude, exact_tens[n], -p);
        /* The digit count is decided on the exact product, before rounding. */
        if (p < 1e16 || (p == 1e16 && r < 0)) {
            x--;
            continue;
        }
        if (p > 1e17 || (p == 1e17 && r >= 0)) {
            x++;
            continue;
        }
        double whole = floor(r);
        double fraction = r - whole;
        int64_t q = (int64_t)p + (int64_t)whole;
        if (fraction > 0.5 || (fraction == 0.5 && (q & 1)))
            q++;
        if ((uint64_t)q >= ten_17) {
            *digits = ten_16; /* 99999999999999999.5 and up: one digit fewer */
            *exponent = x + 1 - 16;
            return true;
        }
        *digits = (uint64_t)q;
        *exponent = x - 16;
        return true;
    }
    return false;
}

/* D and k with |v| ~ D * 10^k, or false outside the exact range. */
static bool digits_of(double v, uint64_t *digits, int *exponent)
{
    double magnitude = fabs(v);
    if (!(magnitude >= 1e-6 && magnitude < 1e38))
        return false;
    uint64_t bits;
    memcpy(&bits, &magnitude, sizeof bits);
    int biased = (int)(bits >> 52); /* normal here: the range excludes subnormals */
    uint64_t m = (bits & ((1ull << 52) - 1)) | (1ull << 52);
    int e = biased - 1075; /* |v| = m * 2^e */
    /* floor(log10(2^(e + 52))) from the binary exponent (78913 / 2^18 is
     * log10(2) to 6 digits); the loops correct it by one either way. */
    int x = ((e + 52) * 78913) >> 18;
    if (magnitude < 1e17 && digits_by_fma(magnitude, x, digits, exponent))
        return true;
    int k = x - 16;
    for (int attempt = 0; attempt < 4; attempt++) {
        /* m * 10^23 would not fit in 128 bits. */
        if (k < -22 || k > 38)
            return false;
        u128 quotient, remainder, half;
        bool exact_half;
        if (e < 0 && k <= 0) {
            /* m * 10^-k / 2^-e: a shift, not a division. */
            u128 numerator = (u128)m * powers_of_ten[-k];
            int shift = -e;
            quotient = numerator >> shift;
            remainder = numerator & ((((u128)1) << shift) - 1);
            half = ((u128)1) << (shift - 1);
            exact_half = remainder == half;
            bool above = remainder > half;
            if (quotient < ten_16) {
                k--;
                continue;
            }
            if (above || (exact_half && (quotient & 1)))
                quotient++;
        } else {
            u128 numerator = m, denominator = 1;
            if (e >= 0)
                numerator <<= e;
            else
                denominator <<= -e;
            if (k >= 0)
                denominator *= powers_of_ten[k];
            else
                numerator *= powers_of_ten[-k];
            quotient = numerator / denominator;
            remainder = numerator % denominator;
            /* The digit count is decided before rounding: a value just
             * under 10^n rounds up to 10^n at the wrong k otherwise. */
            if (quotient < ten_16) {
                k--;
                continue;
            }
            u128 twice = remainder << 1;
            if (twice > denominator || (twice == denominator && (quotient & 1)))
                quotient++;
        }
        if (quotient >= ten_17) {
            /* 99999999999999999.5 rounds up to 10^17: one digit fewer. */
            if (quotient == ten_17 && remainder != 0) {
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

/* 17 digits D and exponent k of |v| ~ D * 10^k, written out as %.17g does. */
static size_t layout(double v, uint64_t digits, int k, char *out)
{
    /* Two digits at a time from a table: 17 digits as 1 + 8 pairs. */
    static const char pairs[] =
        "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
        "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
        "8081828384858687888990919293949596979899";
    char text[18];
    uint32_t high = (uint32_t)(digits / 100000000ull); /* 9 digits */
    uint32_t low = (uint32_t)(digits % 100000000ull);  /* 8 digits */
    /* Each pair from its own quotient, so the divisions (multiplications by
     * constants) do not wait for one another. */
    memcpy(text + 1, pairs + (high / 1000000 % 100) * 2, 2);
    memcpy(text + 3, pairs + (high / 10000 % 100) * 2, 2);
    memcpy(text + 5, pairs + (high / 100 % 100) * 2, 2);
    memcpy(text + 7, pairs + (high % 100) * 2, 2);
    memcpy(text + 9, pairs + (low / 1000000) * 2, 2);
    memcpy(text + 11, pairs + (low / 10000 % 100) * 2, 2);
    memcpy(text + 13, pairs + (low / 100 % 100) * 2, 2);
    memcpy(text + 15, pairs + (low % 100) * 2, 2);
    text[0] = (char)('0' + high / 100000000);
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

/*
 * The fast path, for 1e-4 <= |v| < 1e17 (the fixed notation of "%.17g",
 * which nearly every number of an answer falls in): the digits from the
 * exact integer product of the mantissa and a power of ten, written eight
 * at a time by integer lanes, and laid out with fixed-size copies, so that the
 * processor has almost nothing to mispredict.
 */

/* 8 decimal digits of v < 10^8 as 8 byte values 0-9, the first digit in the
 * lowest byte (its first byte in memory): v splits into 4-digit halves in
 * two 32-bit lanes, each into 2-digit quarters in 16-bit lanes, each into
 * digits in bytes. The multiply-shift pairs divide exactly in their ranges
 * (x / 100 for x < 43,699, x / 10 for x < 179). */
static inline uint64_t eight_digits(uint32_t v)
{
    uint64_t halves = (uint64_t)(v / 10000) | ((uint64_t)(v % 10000) << 32);
    uint64_t hundreds = ((halves * 10486) >> 20) & 0x0000007F0000007Full;
    uint64_t quarters = hundreds | ((halves - hundreds * 100) << 16);
    uint64_t tens = ((quarters * 103) >> 10) & 0x000F000F000F000Full;
    return tens | ((quarters - tens * 10) << 8);
}

/* The number of trailing zero digits in an eight_digits word (8 for 0). */
static inline int trailing_zero_digits(uint64_t digits)
{
    return digits == 0 ? 8 : __builtin_clzll(digits) / 8;
}

/* Fixed-notation text of v with 1e-4 <= |v| < 1e17 into out (which has
 * DECIMAL_MAX bytes, some written past the returned length); false, with
 * nothing promised about out, when the digits could not be had this way. */
static inline bool fixed_notation(double v, char *out, size_t *length)
{
    double magnitude = fabs(v);
    if (!(magnitude >= 1e-4 && magnitude < 1e17))
        return false;
    uint64_t bits;
    memcpy(&bits, &magnitude, sizeof bits);
    int binary = (int)(bits >> 52) - 1023; /* 2^binary <= magnitude < 2^(binary + 1) */
    int x = (binary * 78913) >> 18;        /* floor(log10(2^binary)), from below */
    if (x + 1 <= 16 && magnitude >= nearest_tens[x + 8])
        x++;
    /* magnitude = mantissa * 2^e exactly, so magnitude * 10^n is the
     * integer product mantissa * 10^n (one 64x64-bit multiplication; 10^20
     * is 10^19 * 10) shifted by e: the 17 digits and their rounding come
     * out exact, from integers alone. */
    uint64_t mantissa = (bits & ((1ull << 52) - 1)) | (1ull << 52);
    int e = (int)(bits >> 52) - 1075;
    uint64_t q = 0;
    u128 remainder = 0, half = 0;
    for (int attempt = 0;; attempt++) {
        if (attempt == 3 || x < -4 || x > 16)
            return false;
        int n = 16 - x;
        u128 product = n <= 19 ? (u128)mantissa * powers_of_ten_64[n]
                               : (u128)mantissa * powers_of_ten_64[19] * 10u;
        u128 whole;
        if (e >= 0) {
            whole = product << e;
            remainder = 0;
            half = 1;
        } else {
            whole = product >> -e;
            remainder = product & ((((u128)1) << -e) - 1);
            half = ((u128)1) << (-e - 1);
        }
        /* The digit count is decided on the exact product, before rounding. */
        if (whole < ten_16) {
            x--;
            continue;
        }
        if (whole >= ten_17) {
            x++;
            continue;
        }
        q = (uint64_t)whole;
        break;
    }
    q += remainder > half || (remainder == half && (q & 1));
    if (q >= ten_17) { /* 99999999999999999.5 and up: 10^17 */
        if (x == 16)
            return false;
        q = ten_16;
        x++;
    }
    /* The digits, padded with '0' so that fixed-size copies may overrun. */
    char text[40];
    uint64_t high = eight_digits((uint32_t)(q / 100000000ull % 100000000ull));
    uint64_t low = eight_digits((uint32_t)(q % 100000000ull));
    int zeros = low == 0 ? 8 + trailing_zero_digits(high) : trailing_zero_digits(low);
    int count = 17 - zeros; /* significant digits; q >= 10^16, so at least 1 */
    const uint64_t ascii = 0x3030303030303030ull;
    text[0] = (char)('0' + q / ten_16);
    high += ascii;
    low += ascii;
    memcpy(text + 1, &high, 8);
    memcpy(text + 9, &low, 8);
    memcpy(text + 17, "000000000000000000000000", 23);
    char *o = out;
    *o = '-';
    o += v < 0;
    if (x >= 0) {
        /* d...d.d...d, or d...d.0 for a whole number */
        memcpy(o, text, 17);
        o[x + 1] = '.';
        memcpy(o + x + 2, text + x + 1, 16);
        int digits = count > x + 2 ? count : x + 2;
        o += digits + 1;
    } else {
        /* 0.000d...d */
        memcpy(o, "0.000000", 8);
        memcpy(o + 1 - x, text, 24);
        o += 1 - x + count;
    }
    *o = '\0';
    *length = (size_t)(o - out);
    return true;
}

/* The general path: zero, then digits_of's exact range, then snprintf. */
static size_t format_general(double v, char *out)
{
    if (v == 0.0) {
        memcpy(out, "0.0", 4);
        return 3;
    }
    uint64_t digits = 0;
    int k = 0;
    if (digits_of(v, &digits, &k))
        return layout(v, digits, k, out);
    return fallback(v, out);
}

static inline size_t format_one(double v, char *out)
{
    size_t length;
    if (v == 0.0) {
        memcpy(out, "0.0", 4);
        return 3;
    }
    if (fixed_notation(v, out, &length))
        return length;
    return format_general(v, out);
}

size_t decimal_format(double v, char out[DECIMAL_MAX])
{
    return format_one(v + 0.0, out); /* + 0.0: no -0 */
}

/* format_one through the memo: a hit is a fixed-size copy. */
static inline size_t format_remembered(double v, char *out, struct decimal_memo *memo)
{
    if (v == 0.0) {
        memcpy(out, "0.0", 4);
        return 3;
    }
    if (v == 1.0) { /* scale matrices are mostly ones */
        memcpy(out, "1.0", 4);
        return 3;
    }
    if (memo->bypass)
        return format_one(v, out);
    uint64_t bits;
    memcpy(&bits, &v, sizeof bits);
    size_t slot = (size_t)((bits * 0x9E3779B97F4A7C15ull) >> 56);
    if (++memo->lookups == DECIMAL_MEMO_TRIAL)
        memo->bypass = memo->hits < DECIMAL_MEMO_TRIAL / 8;
    if (memo->entries[slot].bits == bits) {
        memo->hits++;
        memcpy(out, memo->entries[slot].text, DECIMAL_MEMO_TEXT);
        return memo->entries[slot].len;
    }
    size_t length = format_one(v, out);
    if (length <= DECIMAL_MEMO_TEXT) {
        memo->entries[slot].bits = bits;
        memcpy(memo->entries[slot].text, out, DECIMAL_MEMO_TEXT);
        memo->entries[slot].len = (unsigned char)length;
    }
    return length;
}

size_t decimal_format_list(const double *values, size_t count, char *out, struct decimal_memo *memo)
{
    char *p = out;
    for (size_t i = 0; i < count; i++) {
        if (i > 0)
            *p++ = ',';
        if (memo != NULL)
            p += format_remembered(values[i] + 0.0, p, memo);
        else
            p += format_one(values[i] + 0.0, p);
    }
    *p = '\0';
    return (size_t)(p - out);
}
