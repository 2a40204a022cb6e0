/*
 * test_json_text: the compact writer's text reads back (json_loads) as the
 * value it was written from: the same types, the same doubles to the bit,
 * the same strings and member order; short decimals are written short;
 * what it cannot write (depth, non-finite) is NULL.
 */
#include "harness.h"
#include "json_text.h"

#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* Bit-exact equality, types included (json_equal takes -0.0 == 0.0). */
static bool same_value(const json_t *a, const json_t *b)
{
    if (json_typeof(a) != json_typeof(b))
        return false;
    if (json_is_real(a)) {
        double x = json_real_value(a), y = json_real_value(b);
        return memcmp(&x, &y, sizeof x) == 0;
    }
    if (json_is_object(a)) {
        if (json_object_size(a) != json_object_size(b))
            return false;
        const char *key;
        json_t *member;
        void *other = json_object_iter((json_t *)b);
        json_object_foreach((json_t *)a, key, member)
        {
            if (other == NULL || strcmp(key, json_object_iter_key(other)) != 0 ||
                !same_value(member, json_object_iter_value(other)))
                return false;
            other = json_object_iter_next((json_t *)b, other);
        }
        return true;
    }
    if (json_is_array(a)) {
        if (json_array_size(a) != json_array_size(b))
            return false;
        for (size_t i = 0; i < json_array_size(a); i++)
            if (!same_value(json_array_get(a, i), json_array_get(b, i)))
                return false;
        return true;
    }
    return json_equal((json_t *)a, (json_t *)b);
}

/* Writes `value` (stolen), reads it back and compares; returns the text. */
static char *round_trip(json_t *value)
{
    char *text = json_text_compact(value);
    CHECK(text != NULL);
    if (text == NULL) {
        json_decref(value);
        return NULL;
    }
    json_error_t error;
    json_t *back = json_loads(text, JSON_DECODE_ANY | JSON_ALLOW_NUL, &error);
    CHECK_MSG(back != NULL, "%s does not parse: %s", text, error.text);
    CHECK_MSG(back != NULL && same_value(value, back), "%s reads back as another value", text);
    json_decref(back);
    json_decref(value);
    return text;
}

static void check_real_text(double value, const char *expected)
{
    char *text = round_trip(json_real(value));
    CHECK_MSG(text != NULL && strcmp(text, expected) == 0, "%.17g written as %s, expected %s",
              value, text != NULL ? text : "NULL", expected);
    free(text);
}

TEST(short_decimals_are_written_short)
{
    check_real_text(-29.3571, "-29.3571");
    check_real_text(0.5, "0.5");
    check_real_text(2.0, "2.0");
    check_real_text(-180.0, "-180.0");
    check_real_text(0.000001, "0.000001");
    check_real_text(-0.000001, "-0.000001");
    check_real_text(123456789.123456, "123456789.123456");
    check_real_text(0.0, "0.0");
    check_real_text(-0.0, "-0.0");
}

TEST(other_reals_read_back_to_the_same_bits)
{
    double values[] = {0.1 + 0.2,
                       1e-7,
                       5e-324,
                       2.2250738585072014e-308,
                       1.7976931348623157e308,
                       -1e300,
                       9007199254740993.0,
                       1e22,
                       3.14159265358979,
                       0.0000005,
                       1234567890123.4567,
                       1e15,
                       8999999999.9999995};
    for (size_t i = 0; i < sizeof values / sizeof values[0]; i++)
        free(round_trip(json_real(values[i])));
    /* A sweep of doubles from their bits, and of decimals near the short
     * form's edges (a seventh place, a value past 2^53 / 10^6). */
    uint64_t state = 0x9e3779b97f4a7c15ULL;
    for (int i = 0; i < 20000; i++) {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        double d;
        memcpy(&d, &state, sizeof d);
        if (isfinite(d))
            free(round_trip(json_real(d)));
        double decimal = (double)(long long)(state % 2000000001ULL) / 1e6 - 1000.0;
        free(round_trip(json_real(decimal)));
        free(round_trip(json_real(decimal / 10.0)));
    }
}

TEST(types_strings_and_member_order_are_kept)
{
    json_t *value =
        json_pack("{s:i, s:f, s:s, s:b, s:b, s:n, s:[i, f, s], s:{s:s}}", "id", 7, "value", 1.0,
                  "label", "Z \xc3\xa9 \"q\" \\ /", "visible", 1, "clamped", 0, "none", "list",
                  -9223372036854775807LL - 1, -2.5, "\t\n\r\b\f\x01\x1f", "b", "a", "");
    CHECK(value != NULL);
    char *text = round_trip(value);
    CHECK(text != NULL && strncmp(text, "{\"id\":7,\"value\":1.0,\"label\":", 28) == 0);
    CHECK(text != NULL && strstr(text, "\\u0001\\u001f") != NULL);
    free(text);
    /* A string holding a NUL (jansson allows one through json_stringn). */
    free(round_trip(json_stringn("a\0b", 3)));
    free(round_trip(json_object()));
    free(round_trip(json_array()));
}

TEST(what_it_cannot_write_is_null)
{
    CHECK(json_text_compact(NULL) == NULL);
    json_t *deep = json_array(), *at = deep;
    for (int i = 0; i < JSON_TEXT_MAX_DEPTH + 1; i++) {
        json_t *inner = json_array();
        json_array_append_new(at, inner);
        at = inner;
    }
    CHECK(json_text_compact(deep) == NULL);
    json_decref(deep);
    json_t *shallow = json_array(), *level = shallow;
    for (int i = 0; i < JSON_TEXT_MAX_DEPTH - 1; i++) {
        json_t *inner = json_array();
        json_array_append_new(level, inner);
        level = inner;
    }
    free(round_trip(shallow));
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "json_text");
}
