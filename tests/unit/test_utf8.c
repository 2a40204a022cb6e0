/*
 * test_utf8: the validator against RFC 3629's edges (overlongs, surrogates,
 * past U+10FFFF, sequences cut short, every valid length), the error it
 * records, scrubbing and cutting.
 */
#include "harness.h"
#include "utf8.h"

#include <stdlib.h>
#include <string.h>

struct sample {
    const char *text;
    size_t len; /* 0 = strlen(text) */
    long bad;   /* offset of the first bad byte, -1 when valid */
    const char *why;
};

static void check_samples(const struct sample *samples, size_t count)
{
    for (size_t i = 0; i < count; i++) {
        const struct sample *s = &samples[i];
        size_t len = s->len != 0 ? s->len : strlen(s->text);
        size_t bad = 12345;
        bool valid = utf8_valid(s->text, len, &bad);
        CHECK_MSG(valid == (s->bad < 0), "%s: utf8_valid says %s", s->why,
                  valid ? "valid" : "invalid");
        if (!valid && s->bad >= 0)
            CHECK_MSG((long)bad == s->bad, "%s: first bad byte at %zu, expected %ld", s->why, bad,
                      s->bad);
        /* A NULL offset pointer is allowed. */
        CHECK(utf8_valid(s->text, len, NULL) == valid);
    }
}

TEST(valid_sequences_of_every_length)
{
    static const struct sample samples[] = {
        {"", 0, -1, "empty"},
        {"plain ASCII /data/x.dsf#id?rotation/x", 0, -1, "ASCII"},
        {"\x7F", 0, -1, "DEL is ASCII"},
        {"\xC2\x80", 0, -1, "U+0080, the smallest 2-byte"},
        {"caf\xC3\xA9", 0, -1, "U+00E9"},
        {"\xDF\xBF", 0, -1, "U+07FF, the largest 2-byte"},
        {"\xE0\xA0\x80", 0, -1, "U+0800, the smallest 3-byte"},
        {"\xE2\x82\xAC", 0, -1, "U+20AC euro"},
        {"\xED\x9F\xBF", 0, -1, "U+D7FF, just below the surrogates"},
        {"\xEE\x80\x80", 0, -1, "U+E000, just above the surrogates"},
        {"\xEF\xBF\xBD", 0, -1, "U+FFFD"},
        {"\xEF\xBF\xBF", 0, -1, "U+FFFF (a noncharacter, still UTF-8)"},
        {"\xF0\x90\x80\x80", 0, -1, "U+10000, the smallest 4-byte"},
        {"\xF0\x9F\x98\x80", 0, -1, "U+1F600, a valid 4-byte"},
        {"\xF3\xBF\xBF\xBF", 0, -1, "U+FFFFF"},
        {"\xF4\x8F\xBF\xBF", 0, -1, "U+10FFFF, the largest"},
        {"a\0b", 3, -1, "U+0000 inside the length"},
    };
    check_samples(samples, sizeof samples / sizeof samples[0]);
}

TEST(overlongs_are_refused)
{
    static const struct sample samples[] = {
        {"\xC0\xAF", 0, 0, "'/' as C0 AF"},
        {"\xC0\x80", 0, 0, "NUL as C0 80 (modified UTF-8)"},
        {"\xC1\xBF", 0, 0, "U+007F as C1 BF"},
        {"\xE0\x80\xAF", 0, 0, "'/' as E0 80 AF"},
        {"\xE0\x9F\xBF", 0, 0, "U+07FF as E0 9F BF"},
        {"\xF0\x80\x80\xAF", 0, 0, "'/' as F0 80 80 AF"},
        {"\xF0\x8F\xBF\xBF", 0, 0, "U+FFFF as F0 8F BF BF"},
        {"/data/..\xC0\xAF..", 0, 8, "a hidden '/' after valid text"},
    };
    check_samples(samples, sizeof samples / sizeof samples[0]);
}

TEST(surrogates_are_refused)
{
    static const struct sample samples[] = {
        {"\xED\xA0\x80", 0, 0, "U+D800, the first high surrogate"},
        {"\xED\xAD\xBF", 0, 0, "U+DB7F"},
        {"\xED\xB0\x80", 0, 0, "U+DC00, the first low surrogate"},
        {"\xED\xBF\xBF", 0, 0, "U+DFFF, the last"},
        {"\xED\xA0\xBD\xED\xB8\x80", 0, 0, "a CESU-8 pair for U+1F600"},
    };
    check_samples(samples, sizeof samples / sizeof samples[0]);
}

TEST(past_u10ffff_and_bytes_never_used_are_refused)
{
    static const struct sample samples[] = {
        {"\xF4\x90\x80\x80", 0, 0, "U+110000"},
        {"\xF5\x80\x80\x80", 0, 0, "an F5 lead"},
        {"\xF7\xBF\xBF\xBF", 0, 0, "U+1FFFFF"},
        {"\xF8\x88\x80\x80\x80", 0, 0, "a 5-byte form"},
        {"\xFC\x84\x80\x80\x80\x80", 0, 0, "a 6-byte form"},
        {"\xFE", 0, 0, "FE"},
        {"\xFF", 0, 0, "FF"},
        {"d/\xFF.dsf", 0, 2, "the finding's %ff path"},
    };
    check_samples(samples, sizeof samples / sizeof samples[0]);
}

TEST(truncated_and_broken_sequences_are_refused)
{
    static const struct sample samples[] = {
        {"\xC3", 0, 0, "a 2-byte lead at the end"},
        {"ab\xE2\x82", 0, 2, "a 3-byte sequence one short"},
        {"\xF0\x9F\x98", 0, 0, "a 4-byte sequence one short"},
        {"\xF0\x9F", 0, 0, "a 4-byte sequence two short"},
        {"\x80", 0, 0, "a lone continuation byte"},
        {"a\xBFz", 0, 1, "a continuation byte after ASCII"},
        {"\xC3\x28", 0, 0, "a lead followed by ASCII"},
        {"\xE2\x28\xA1", 0, 0, "a 3-byte lead with a bad second byte"},
        {"\xE2\x82\x28", 0, 0, "a 3-byte lead with a bad third byte"},
        {"\xF0\x9F\x98\x28", 0, 0, "a 4-byte lead with a bad fourth byte"},
        {"\xC3\xA9\xC3", 0, 2, "a valid character, then a cut one"},
        /* The length bounds the check: a sequence past it is cut short. */
        {"\xC3\xA9", 1, 0, "a sequence cut by the length"},
    };
    check_samples(samples, sizeof samples / sizeof samples[0]);
}

TEST(check_records_invalid_utf8_without_quoting_the_text)
{
    struct err err;
    err_init(&err);
    CHECK_INT(utf8_check("ok \xC3\xA9", 5, "the content path", "path", &err), 0);
    CHECK_INT(err.kind, ERR_NONE);
    CHECK_INT(utf8_check("/d/\xFF.dsf", 8, "the content path", "path", &err), -1);
    CHECK_INT(err.kind, ERR_INVALID);
    CHECK_STR(err.code, "invalid-utf8");
    CHECK_STR(err.field, "path");
    CHECK_MSG(strstr(err.detail, "the content path") != NULL && strstr(err.detail, "0xFF") &&
                  strstr(err.detail, "offset 3") != NULL,
              "detail: %s", err.detail);
    CHECK(utf8_valid(err.detail, strlen(err.detail), NULL));
    /* Without a field the caller names one (err_set starts afresh); a
     * NULL err is allowed. */
    err_clear(&err);
    err_set_field(&err, "/node_library/1/parent");
    CHECK_INT(utf8_check("\xED\xA0\x80", 3, "the decoded text", NULL, &err), -1);
    CHECK_STR(err.field, "");
    CHECK_INT(utf8_check("\xFF", 1, "x", "y", NULL), -1);
    err_free(&err);
}

TEST(scrub_replaces_bad_bytes_and_keeps_good_ones)
{
    char out[64];
    CHECK_INT(utf8_scrub("caf\xC3\xA9 \xF0\x9F\x98\x80", out, sizeof out), 10);
    CHECK_STR(out, "caf\xC3\xA9 \xF0\x9F\x98\x80");
    utf8_scrub("/d/\xFF.dsf", out, sizeof out);
    CHECK_STR(out, "/d/\xEF\xBF\xBD.dsf");
    /* Each byte of a bad sequence is replaced on its own. */
    utf8_scrub("a\xC0\xAF"
               "b",
               out, sizeof out);
    CHECK_STR(out, "a\xEF\xBF\xBD\xEF\xBF\xBD"
                   "b");
    utf8_scrub("\xE2\x82", out, sizeof out);
    CHECK_STR(out, "\xEF\xBF\xBD\xEF\xBF\xBD");
    /* What does not fit is cut at a character boundary. */
    CHECK_INT(utf8_scrub("ab\xFF", out, 5), 2);
    CHECK_STR(out, "ab");
    CHECK_INT(utf8_scrub("ab\xC3\xA9", out, 4), 2);
    CHECK_STR(out, "ab");
    CHECK_INT(utf8_scrub("anything", out, 1), 0);
    CHECK_STR(out, "");
    char *copy = utf8_scrub_dup("\xFF\xFF\xFF");
    CHECK_STR(copy, "\xEF\xBF\xBD\xEF\xBF\xBD\xEF\xBF\xBD");
    free(copy);
}

TEST(cut_drops_only_a_sequence_cut_short)
{
    CHECK_INT(utf8_cut("abc", 3), 3);
    CHECK_INT(utf8_cut("ab\xC3", 3), 2);
    CHECK_INT(utf8_cut("ab\xC3\xA9", 4), 4);
    CHECK_INT(utf8_cut("ab\xE2\x82", 4), 2);
    CHECK_INT(utf8_cut("ab\xE2\x82\xAC", 5), 5);
    CHECK_INT(utf8_cut("\xF0\x9F\x98", 3), 0);
    CHECK_INT(utf8_cut("\xF0\x9F\x98\x80", 4), 4);
    CHECK_INT(utf8_cut("", 0), 0);
    /* Not its job to judge what came before: stray continuations stay. */
    CHECK_INT(utf8_cut("\x80\x80\x80\x80", 4), 4);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "utf8");
}
