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

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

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
    *p = '\0';
    return (size_t)(p - out);
}

/*
 * The fast path, for 1e-4 <= |v| < 2^52 (the fixed notation of "%.17g",
 * which nearly every number of an answer falls in): the digits from the
 * exact integer product of the mantissa and a power of five, rounded without
 * a branch, turned into text sixteen at a time (SSE2 lanes, which every
 * x86-64 has; integer lanes elsewhere) and laid out with fixed-size stores,
 * so that the processor has almost nothing to mispredict. Rounding by
 * comparison was a coin toss on every posed bone's numbers.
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

#if defined(__SSE2__)
/* The 8 decimal digits of v < 10^8 in 16-bit lanes, the first digit in the
 * lowest: v / 10^4 and v % 10^4 by one 32-bit multiply, then each half
 * spread over four lanes and divided by 10^3, 10^2, 10 and 1 at once with
 * 16-bit multiply-highs (W. Mula's reciprocals, exact below 10^4), then
 * each lane less ten times its left neighbour. */
static inline __m128i eight_digit_lanes(uint32_t v)
{
    const __m128i value = _mm_cvtsi32_si128((int)v);
    const __m128i upper = _mm_srli_epi64(_mm_mul_epu32(value, _mm_set1_epi32((int)0xd1b71759)), 45);
    const __m128i lower = _mm_sub_epi32(value, _mm_mul_epu32(upper, _mm_set1_epi32(10000)));
    const __m128i quadrupled = _mm_slli_epi64(_mm_unpacklo_epi16(upper, lower), 2);
    const __m128i paired = _mm_unpacklo_epi16(quadrupled, quadrupled);
    const __m128i spread = _mm_unpacklo_epi32(paired, paired);
    const __m128i reciprocals =
        _mm_setr_epi16(8389, 5243, 13108, (short)32768, 8389, 5243, 13108, (short)32768);
    const __m128i shifts = _mm_setr_epi16(1 << 7, 1 << 11, 1 << 13, (short)(1 << 15), 1 << 7,
                                          1 << 11, 1 << 13, (short)(1 << 15));
    const __m128i prefixes = _mm_mulhi_epu16(_mm_mulhi_epu16(spread, reciprocals), shifts);
    const __m128i tens = _mm_slli_epi64(_mm_mullo_epi16(prefixes, _mm_set1_epi16(10)), 16);
    return _mm_sub_epi16(prefixes, tens);
}
#endif

/* The 16 digits after the first of q (10^16 <= q < 10^17) as ASCII in two
 * words (the first digit in the lowest byte of `high`), and the count of
 * q's significant digits. `lanes`: by SSE2 where there is SSE2. */
static inline void sixteen_digits(uint32_t middle, uint32_t last, bool lanes, uint64_t *high,
                                  uint64_t *low, int *count)
{
#if defined(__SSE2__)
    if (lanes) {
        __m128i digits = _mm_packus_epi16(eight_digit_lanes(middle), eight_digit_lanes(last));
        unsigned nonzero =
            (unsigned)_mm_movemask_epi8(_mm_cmpeq_epi8(digits, _mm_setzero_si128())) ^ 0xFFFFu;
        *count = nonzero == 0 ? 1 : 2 + (31 - __builtin_clz(nonzero));
        digits = _mm_add_epi8(digits, _mm_set1_epi8('0'));
        *high = (uint64_t)_mm_cvtsi128_si64(digits);
        *low = (uint64_t)_mm_cvtsi128_si64(_mm_unpackhi_epi64(digits, digits));
        return;
    }
#else
    (void)lanes;
#endif
    *high = eight_digits(middle);
    *low = eight_digits(last);
    int zeros = *low == 0 ? 8 + trailing_zero_digits(*high) : trailing_zero_digits(*low);
    *count = 17 - zeros;
    *high += 0x3030303030303030ull;
    *low += 0x3030303030303030ull;
}

/* 5^0 .. 5^20. */
static const uint64_t powers_of_five[21] = {1ull,
                                            5ull,
                                            25ull,
                                            125ull,
                                            625ull,
                                            3125ull,
                                            15625ull,
                                            78125ull,
                                            390625ull,
                                            1953125ull,
                                            9765625ull,
                                            48828125ull,
                                            244140625ull,
                                            1220703125ull,
                                            6103515625ull,
                                            30517578125ull,
                                            152587890625ull,
                                            762939453125ull,
                                            3814697265625ull,
                                            19073486328125ull,
                                            95367431640625ull};

/*
 * The 17 digits q (10^16 <= q < 10^17) and decimal exponent x of the first
 * of 1e-4 <= magnitude < 2^52, exactly rounded; false (rare: the guess of x
 * missed twice) sends the value to the general path.
 *
 * magnitude = mantissa * 2^-shift exactly, so magnitude * 10^(16 - x) =
 * mantissa * 5^n / 2^s with n = 16 - x and s = shift - n: one 64x64-bit
 * product (below 2^100), and in this range 0 <= s < 64, so the whole part
 * and the remainder come out of 64-bit shifts and masks, exact.
 */
static inline bool fast_digits(double magnitude, uint64_t *digits, int *exponent)
{
    uint64_t bits;
    memcpy(&bits, &magnitude, sizeof bits);
    int biased = (int)(bits >> 52);
    int x = ((biased - 1023) * 78913) >> 18; /* floor(log10(2^(biased - 1023))), from below */
    x += magnitude >= nearest_tens[x + 8];   /* x + 8 is 3 .. 23 here */
    uint64_t mantissa = (bits & ((1ull << 52) - 1)) | (1ull << 52);
    int shift = 1075 - biased; /* 1 .. 66 */
    for (int attempt = 0; attempt < 3; attempt++) {
        int n = 16 - x;
        int s = shift - n;
        if (n < 0 || n > 20 || s < 0 || s > 63)
            return false;
        u128 product = (u128)mantissa * powers_of_five[n];
        uint64_t low = (uint64_t)product, high = (uint64_t)(product >> 64);
        if ((high >> s) != 0)
            return false; /* not from a guess of x one off */
        uint64_t whole = (low >> s) | ((high << 1) << (63 - s));
        /* The digit count is decided on the exact product, before rounding. */
        if (whole < ten_16) {
            x--;
            continue;
        }
        if (whole >= ten_17) {
            x++;
            continue;
        }
        /* Half to even: up when twice the remainder, plus one for an odd
         * whole part, passes 2^s (never when s is 0: nothing remains). */
        uint64_t remainder = low & ((1ull << s) - 1);
        uint64_t q = whole + ((2 * remainder + (whole & 1)) > (1ull << s));
        if (q >= ten_17) { /* 99999999999999999.5 and up: 10^17 */
            q = ten_16;
            x++;
        }
        *digits = q;
        *exponent = x;
        return true;
    }
    return false;
}

/* Writes the fixed-notation text of fast_digits' q and x (with a '-' when
 * `negative`) at o; returns the end. Stores run up to DECIMAL_MAX bytes
 * past o. */
static inline __attribute__((always_inline)) char *fixed_text(char *o, bool negative, uint64_t q,
                                                              int x, bool lanes)
{
    uint64_t above = q / 100000000ull; /* the first 9 digits */
    uint64_t leading = above / 100000000ull;
    uint64_t high, low;
    int count; /* significant digits; q >= 10^16, so at least 1 */
    sixteen_digits((uint32_t)(above - leading * 100000000ull), (uint32_t)(q - above * 100000000ull),
                   lanes, &high, &low, &count);
    /* Stored straight into out, never through a buffer read back (a wide
     * load of narrower stores stalls); stores may run past the end. */
    *o = '-';
    o += negative;
    if (x >= 0 && x < 8) {
        /* d...d.d...d (or d...d.0): the digits, then from digit x + 1 on
         * again one byte further, after the point. */
        o[0] = (char)('0' + leading);
        memcpy(o + 1, &high, 8);
        o[x + 1] = '.';
        int bit_shift = 8 * x;
        uint64_t after = bit_shift == 0 ? high : (high >> bit_shift) | (low << (64 - bit_shift));
        uint64_t rest = low >> bit_shift;
        memcpy(o + x + 2, &after, 8);
        memcpy(o + x + 10, &rest, 8);
        int digits = count > x + 2 ? count : x + 2;
        o += digits + 1;
    } else if (x < 0) {
        /* 0.000d...d */
        memcpy(o, "0.000000", 8);
        o[1 - x] = (char)('0' + leading);
        memcpy(o + 2 - x, &high, 8);
        memcpy(o + 10 - x, &low, 8);
        o += 1 - x + count;
    } else {
        /* 10^8 and above: the point falls in the last eight digits. */
        char text[40];
        text[0] = (char)('0' + leading);
        memcpy(text + 1, &high, 8);
        memcpy(text + 9, &low, 8);
        memcpy(text + 17, "000000000000000000000000", 23);
        memcpy(o, text, 17);
        o[x + 1] = '.';
        memcpy(o + x + 2, text + x + 1, 16);
        int digits = count > x + 2 ? count : x + 2;
        o += digits + 1;
    }
    return o;
}

static inline bool in_fast_range(double magnitude)
{
    return magnitude >= 1e-4 && magnitude < 4503599627370496.0;
}

/* The general path: digits_of's exact range, then snprintf. */
static size_t format_general(double v, char *out)
{
    uint64_t digits = 0;
    int k = 0;
    if (digits_of(v, &digits, &k))
        return layout(v, digits, k, out);
    return fallback(v, out);
}

/* How a value is written: 0.0 and 1.0 (scale matrices are mostly ones and
 * zeros) as they are, the fast path's digits, or the general path. */
enum number_kind { NUMBER_ZERO, NUMBER_ONE, NUMBER_FAST, NUMBER_GENERAL };

/* v's kind, and for NUMBER_FAST its digits and exponent (fast_digits');
 * 0 and 0 for the other kinds. */
static inline enum number_kind classify(double v, uint64_t *digits, int *exponent)
{
    double magnitude = fabs(v);
    *digits = 0;
    *exponent = 0;
    if (v == 0.0)
        return NUMBER_ZERO;
    if (v == 1.0)
        return NUMBER_ONE;
    if (in_fast_range(magnitude) && fast_digits(magnitude, digits, exponent))
        return NUMBER_FAST;
    return NUMBER_GENERAL;
}

/* The text of v (finite; -0 is NUMBER_ZERO) by its kind at out
 * (DECIMAL_MAX bytes, some written past the end, no NUL); returns the
 * end. `lanes`: the fast path's SSE2 digits. */
static inline __attribute__((always_inline)) char *put_classified(char *out, double v,
                                                                  enum number_kind kind,
                                                                  uint64_t digits, int exponent,
                                                                  bool lanes)
{
    switch (kind) {
    case NUMBER_ZERO:
        memcpy(out, "0.0", 4);
        return out + 3;
    case NUMBER_ONE:
        memcpy(out, "1.0", 4);
        return out + 3;
    case NUMBER_FAST:
        return fixed_text(out, v < 0, digits, exponent, lanes);
    default:
        return out + format_general(v, out);
    }
}

/* Any finite v (not -0). */
static inline size_t format_one(double v, char *out, bool lanes)
{
    uint64_t digits;
    int exponent;
    enum number_kind kind = classify(v, &digits, &exponent);
    char *end = put_classified(out, v, kind, digits, exponent, lanes);
    *end = '\0';
    return (size_t)(end - out);
}

size_t decimal_format(double v, char out[DECIMAL_MAX])
{
    return format_one(v + 0.0, out, true); /* + 0.0: no -0 */
}

size_t decimal_format_portable(double v, char out[DECIMAL_MAX])
{
    return format_one(v + 0.0, out, false);
}

/*
 * A list goes in chunks, each in two passes: the digits of every value,
 * then the text of every value. The digits of one value do not wait for
 * the text of the one before, so the processor works on several values'
 * chains of dependent multiplications at once: a tenth faster than one
 * pass per value, on a whole figure's answer.
 */
enum { LIST_CHUNK = 16 };

size_t decimal_format_list(const double *values, size_t count, char *out)
{
    char *p = out;
    for (size_t start = 0; start < count; start += LIST_CHUNK) {
        size_t n = count - start < LIST_CHUNK ? count - start : LIST_CHUNK;
        uint64_t digits[LIST_CHUNK];
        int exponents[LIST_CHUNK];
        enum number_kind kinds[LIST_CHUNK];
        for (size_t i = 0; i < n; i++)
            kinds[i] = classify(values[start + i], &digits[i], &exponents[i]);
        for (size_t i = 0; i < n; i++) {
            if (start + i > 0)
                *p++ = ',';
            p = put_classified(p, values[start + i], kinds[i], digits[i], exponents[i], true);
        }
    }
    *p = '\0';
    return (size_t)(p - out);
}
