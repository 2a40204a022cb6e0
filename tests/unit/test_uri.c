/*
 * test_uri: DSON URI parsing, the percent codec, content-path normalisation,
 * path keys, folders and node URIs, against core/uri.h and dson-spec §2.
 */
#include "harness.h"
#include "limits.h"
#include "uri.h"
#include "utf8.h"

#include <stdlib.h>
#include <string.h>

/* CHECK_STR that also accepts an expected NULL. */
#define CHECK_STR_OR_NULL(a, b)                                                                    \
    do {                                                                                           \
        const char *csn_a_ = (a), *csn_b_ = (b);                                                   \
        if (csn_b_ == NULL) {                                                                      \
            CHECK_MSG(csn_a_ == NULL, "%s == \"%s\", expected NULL", #a, csn_a_);                  \
        } else {                                                                                   \
            CHECK_STR(csn_a_, csn_b_);                                                             \
        }                                                                                          \
    } while (0)

struct expected_uri {
    const char *text;
    enum uri_scheme scheme;
    bool explicit_scheme;
    const char *node_path;
    const char *node_selector;
    const char *file_path;
    const char *asset_id;
    const char *property;
};

static void check_parse(const struct expected_uri *want)
{
    struct uri u;
    struct err err;
    err_init(&err);
    int rc = uri_parse(want->text, &u, &err);
    CHECK_MSG(rc == 0, "uri_parse(\"%s\") failed: %s %s", want->text, err.code, err.detail);
    if (rc == 0) {
        CHECK_MSG(u.scheme == want->scheme, "%s: scheme %d, expected %d", want->text, (int)u.scheme,
                  (int)want->scheme);
        CHECK_MSG(u.explicit_scheme == want->explicit_scheme, "%s: explicit_scheme %d", want->text,
                  (int)u.explicit_scheme);
        CHECK_STR_OR_NULL(u.node_path, want->node_path);
        CHECK_STR_OR_NULL(u.node_selector, want->node_selector);
        CHECK_STR_OR_NULL(u.file_path, want->file_path);
        CHECK_STR_OR_NULL(u.asset_id, want->asset_id);
        CHECK_STR_OR_NULL(u.property, want->property);
    }
    uri_free(&u);
    err_free(&err);
}

/* ---- uri_parse: the forms of dson-spec §2.2 ----------------------------- */

TEST(parse_definition_uri)
{
    struct expected_uri w = {
        "/data/DAZ%203D/Genesis%209/Base/Genesis9.dsf#hip", URI_SCHEME_ID, false, NULL, NULL,
        "/data/DAZ 3D/Genesis 9/Base/Genesis9.dsf",         "hip",         NULL};
    check_parse(&w);
}

TEST(parse_same_document_id)
{
    struct expected_uri w = {"#Genesis9", URI_SCHEME_ID, false, NULL, NULL, "", "Genesis9", NULL};
    check_parse(&w);
}

TEST(parse_formula_target_same_file)
{
    struct expected_uri w = {"lShin:#lShin?translation/x",
                             URI_SCHEME_ID,
                             false,
                             "lShin",
                             NULL,
                             "",
                             "lShin",
                             "translation/x"};
    check_parse(&w);
}

TEST(parse_erc_target_with_node_path_and_file)
{
    struct expected_uri w = {
        "head:/data/Daz%203D/Genesis%209/Base/Genesis9.dsf#head?center_point/y",
        URI_SCHEME_ID,
        false,
        "head",
        NULL,
        "/data/Daz 3D/Genesis 9/Base/Genesis9.dsf",
        "head",
        "center_point/y"};
    check_parse(&w);
}

TEST(parse_name_selection_descendant)
{
    struct expected_uri w = {"name://@selection/lShldrBend:?rotation/x/value",
                             URI_SCHEME_NAME,
                             true,
                             "@selection/lShldrBend",
                             NULL,
                             NULL,
                             NULL,
                             "rotation/x/value"};
    check_parse(&w);
}

TEST(parse_name_selection_itself)
{
    struct expected_uri w = {"name://@selection:?translation/x/value",
                             URI_SCHEME_NAME,
                             true,
                             "@selection",
                             NULL,
                             NULL,
                             NULL,
                             "translation/x/value"};
    check_parse(&w);
}

TEST(parse_name_selection_with_selector)
{
    struct expected_uri w = {"name://@selection#body_ctrl_HipBend:?value/value",
                             URI_SCHEME_NAME,
                             true,
                             "@selection",
                             "body_ctrl_HipBend",
                             NULL,
                             NULL,
                             "value/value"};
    check_parse(&w);
}

TEST(parse_name_selection_parent_form_without_property)
{
    struct expected_uri w = {"name://@selection/head:",
                             URI_SCHEME_NAME,
                             true,
                             "@selection/head",
                             NULL,
                             NULL,
                             NULL,
                             NULL};
    check_parse(&w);
}

TEST(parse_encoded_hash_stays_in_file_name)
{
    /* dson-spec §2.3: decoding before splitting would give asset GirlMorph.dsf. */
    struct expected_uri w = {"/foo/bar/my%20file%23GirlMorph.dsf", URI_SCHEME_ID, false, NULL, NULL,
                             "/foo/bar/my file#GirlMorph.dsf",     NULL,          NULL};
    check_parse(&w);
}

TEST(parse_encoded_fragment)
{
    struct expected_uri w = {"#G8F%20arm%20geografts%201_140", URI_SCHEME_ID, false, NULL, NULL, "",
                             "G8F arm geografts 1_140",        NULL};
    check_parse(&w);
}

TEST(parse_encoded_structural_characters_stay_in_their_part)
{
    /* %3F ('?') and %3A (':') must not split the URI either. */
    struct expected_uri w = {"/a%3Fb%3Ac.dsf#x%3Fy%3Az?rotation/x",
                             URI_SCHEME_ID,
                             false,
                             NULL,
                             NULL,
                             "/a?b:c.dsf",
                             "x?y:z",
                             "rotation/x"};
    check_parse(&w);
}

TEST(parse_explicit_id_scheme)
{
    struct expected_uri w = {"id:/data/x.dsf#a", URI_SCHEME_ID, true, NULL, NULL,
                             "/data/x.dsf",      "a",           NULL};
    check_parse(&w);
}

TEST(parse_name_scheme_file_form)
{
    struct expected_uri w = {"name:/data/x.dsf#My%20Name",
                             URI_SCHEME_NAME,
                             true,
                             NULL,
                             NULL,
                             "/data/x.dsf",
                             "My Name",
                             NULL};
    check_parse(&w);
}

TEST(parse_file_only)
{
    struct expected_uri w = {"/data/x.dsf", URI_SCHEME_ID, false, NULL,
                             NULL,          "/data/x.dsf", NULL,  NULL};
    check_parse(&w);
}

TEST(parse_node_and_property_without_file)
{
    /* "NODE?PROP": no ':' and no '#', the node text sits in the file part. */
    struct expected_uri w = {
        "my%20node?rotation/x", URI_SCHEME_ID, false, NULL, NULL, "my node", NULL, "rotation/x"};
    check_parse(&w);
}

TEST(parse_rejects_percent_00)
{
    const char *bad[] = {"#a%00b", "/data/x%00.dsf#a", "#a?rotation%00/x", "n%00ode:#a?x"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        struct uri u;
        struct err err;
        err_init(&err);
        int rc = uri_parse(bad[i], &u, &err);
        CHECK_MSG(rc == -1, "uri_parse(\"%s\") accepted %%00", bad[i]);
        CHECK_INT(err.kind, ERR_INVALID);
        CHECK_STR(err.code, "invalid-uri");
        if (rc == 0)
            uri_free(&u);
        err_free(&err);
    }
}

TEST(parse_refuses_parts_that_are_not_utf8)
{
    /* Each part is decoded, then checked: "%ff" is ASCII as written. The
     * text as written is checked too ("\xC3%A9" decodes to UTF-8). */
    const char *bad[] = {"#bone%ff",
                         "/data/x%ff.dsf#a",
                         "#a?rotation%c0%af",
                         "n%ed%a0%80:#a?x",
                         "name://@selection/a%e2%82:?x",
                         "#\xff",
                         "\xC3%A9#a",
                         "#a%f4%90%80%80"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        struct uri u;
        struct err err;
        err_init(&err);
        int rc = uri_parse(bad[i], &u, &err);
        CHECK_MSG(rc == -1, "uri_parse(bad[%zu]) accepted it", i);
        CHECK_INT(err.kind, ERR_INVALID);
        CHECK_STR(err.code, "invalid-utf8");
        CHECK(utf8_valid(err.detail, strlen(err.detail), NULL));
        CHECK(utf8_valid(err.field, strlen(err.field), NULL));
        if (rc == 0)
            uri_free(&u);
        err_free(&err);
    }
    /* UTF-8, written or encoded, is any other text. */
    struct expected_uri ok = {"/data/caf%C3%A9.dsf#\xC3\xA9t\xC3\xA9%F0%9F%98%80",
                              URI_SCHEME_ID,
                              false,
                              NULL,
                              NULL,
                              "/data/caf\xC3\xA9.dsf",
                              "\xC3\xA9t\xC3\xA9\xF0\x9F\x98\x80",
                              NULL};
    check_parse(&ok);
}

TEST(parse_rejects_empty_and_control_characters)
{
    const char *bad[] = {"", "#a\tb", "/data/x.dsf#a\n", "\x01#a", "#a\x7f"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        struct uri u;
        struct err err;
        err_init(&err);
        int rc = uri_parse(bad[i], &u, &err);
        CHECK_MSG(rc == -1, "uri_parse(bad[%zu]) accepted it", i);
        CHECK_INT(err.kind, ERR_INVALID);
        CHECK_STR(err.code, "invalid-uri");
        if (rc == 0)
            uri_free(&u);
        err_free(&err);
    }
}

TEST(parse_keeps_lone_percent)
{
    struct expected_uri a = {"#100%", URI_SCHEME_ID, false, NULL, NULL, "", "100%", NULL};
    struct expected_uri b = {"/data/50%zz.dsf#a%2", URI_SCHEME_ID, false, NULL, NULL,
                             "/data/50%zz.dsf",     "a%2",         NULL};
    struct expected_uri c = {"#%%20x", URI_SCHEME_ID, false, NULL, NULL, "", "% x", NULL};
    check_parse(&a);
    check_parse(&b);
    check_parse(&c);
}

TEST(parse_strict_refuses_bad_percent_encoding)
{
    /* What a request gives is strict; each text says where its bad '%' is. */
    static const struct {
        const char *text;
        long long offset;
    } bad[] = {
        {"#100%", 4},
        {"/data/50%zz.dsf#a", 8},
        {"/data/x.dsf#a%2", 13},
        {"#%%20x", 1},
        {"a%4?rotation/x", 1},
        {"#a?rotation%2", 11},
        {"name://@selection/l%g0:?rotation/x", 19},
        {"n%:/data/x.dsf#a", 1},
        {"#sel%zz:/data/x.dsf#a", 4},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        struct uri u;
        struct err err;
        err_init(&err);
        int rc = uri_parse_strict(bad[i].text, &u, &err);
        CHECK_MSG(rc == -1, "uri_parse_strict(\"%s\") accepted it", bad[i].text);
        CHECK_INT(err.kind, ERR_INVALID);
        CHECK_STR(err.code, "invalid-uri");
        CHECK_STR(err.field, bad[i].text);
        CHECK_MSG(err.offset == bad[i].offset, "\"%s\": offset %lld, expected %lld", bad[i].text,
                  err.offset, bad[i].offset);
        if (rc == 0)
            uri_free(&u);
        err_free(&err);
        /* The same text from a document is kept as written. */
        err_init(&err);
        CHECK_MSG(uri_parse(bad[i].text, &u, &err) == 0, "uri_parse(\"%s\"): %s", bad[i].text,
                  err.detail);
        uri_free(&u);
        err_free(&err);
    }
}

TEST(parse_strict_reads_well_formed_uris_as_uri_parse_does)
{
    static const char *const good[] = {
        "/data/DAZ%203D/Genesis%209/Base/Genesis9.dsf#hip",
        "head:/data/Daz%203D/G.dsf#head?center_point/y",
        "/a%3Fb%3Ac.dsf#x%3Fy%3Az?rotation/x",
        "name://@selection/hip/l%20thigh:?rotation/z",
        "#100%25",
        "/data/x%2f%2F.dsf#%C3%A9",
        "plain?rotation/x",
    };
    for (size_t i = 0; i < sizeof good / sizeof good[0]; i++) {
        struct uri lenient, strict;
        struct err err;
        err_init(&err);
        CHECK_MSG(uri_parse(good[i], &lenient, &err) == 0, "uri_parse(\"%s\")", good[i]);
        CHECK_MSG(uri_parse_strict(good[i], &strict, &err) == 0, "uri_parse_strict(\"%s\"): %s",
                  good[i], err.detail);
        CHECK_INT(strict.scheme, lenient.scheme);
        CHECK_STR_OR_NULL(strict.node_path, lenient.node_path);
        CHECK_STR_OR_NULL(strict.node_selector, lenient.node_selector);
        CHECK_STR_OR_NULL(strict.file_path, lenient.file_path);
        CHECK_STR_OR_NULL(strict.asset_id, lenient.asset_id);
        CHECK_STR_OR_NULL(strict.property, lenient.property);
        uri_free(&lenient);
        uri_free(&strict);
        err_free(&err);
    }
}

TEST(uri_free_accepts_null_and_zeroes)
{
    uri_free(NULL);
    struct uri u;
    struct err err;
    err_init(&err);
    CHECK_INT(uri_parse("a:/b.dsf#c?d", &u, &err), 0);
    uri_free(&u);
    CHECK(u.node_path == NULL && u.file_path == NULL && u.asset_id == NULL && u.property == NULL &&
          u.node_selector == NULL);
    err_free(&err);
}

/* ---- uri_decode / uri_encode -------------------------------------------- */

static void check_decode(const char *text, size_t len, const char *want)
{
    char *out = NULL;
    struct err err;
    err_init(&err);
    int rc = uri_decode(text, len, &out, &err);
    CHECK_MSG(rc == 0, "uri_decode(\"%s\", %zu) failed: %s", text, len, err.code);
    if (rc == 0)
        CHECK_STR(out, want);
    free(out);
    err_free(&err);
}

TEST(decode_basic)
{
    check_decode("a%20b", 5, "a b");
    check_decode("%2f%2F", 6, "//");
    check_decode("%C3%A9", 6, "\xC3\xA9");
    check_decode("abc%20", 3, "abc"); /* only len bytes */
    check_decode("", 0, "");
}

TEST(decode_keeps_malformed_percent)
{
    check_decode("100%", 4, "100%");
    check_decode("%2", 2, "%2");
    check_decode("%g0", 3, "%g0");
    check_decode("%%41", 4, "%A");
    check_decode("a%20b", 4, "a ");  /* len ends right after the escape */
    check_decode("a%20b", 3, "a%2"); /* the escape is cut by len */
}

TEST(decode_rejects_percent_00)
{
    char *out = NULL;
    struct err err;
    err_init(&err);
    CHECK_INT(uri_decode("ab%00cd", 7, &out, &err), -1);
    CHECK_INT(err.kind, ERR_INVALID);
    CHECK_STR(err.code, "invalid-uri");
    CHECK(out == NULL);
    err_free(&err);
}

TEST(decode_refuses_what_decodes_to_bytes_that_are_not_utf8)
{
    const char *bad[] = {"%ff",       "a%c3",         "%c3%28", "%c0%af",
                         "%ed%bf%bf", "%f4%90%80%80", "%e2%82", "\xff"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        char *out = NULL;
        struct err err;
        err_init(&err);
        CHECK_MSG(uri_decode(bad[i], strlen(bad[i]), &out, &err) == -1,
                  "uri_decode(bad[%zu]) gave \"%s\"", i, out != NULL ? out : "");
        CHECK_INT(err.kind, ERR_INVALID);
        CHECK_STR(err.code, "invalid-utf8");
        CHECK(out == NULL);
        free(out);
        err_free(&err);
    }
    check_decode("%C3%A9%E2%82%AC%F0%9F%98%80", 27, "\xC3\xA9\xE2\x82\xAC\xF0\x9F\x98\x80");
    /* A sequence split between an escape and a raw byte is still one. */
    check_decode("%C3\xA9", 4, "\xC3\xA9");
}

TEST(encode_reserved_and_specials)
{
    char *e = uri_encode("a b#c?d%e");
    CHECK_STR(e, "a%20b%23c%3Fd%25e");
    free(e);
    e = uri_encode("/data/DAZ 3D/Genesis 9/Base/Genesis9.dsf");
    CHECK_STR(e, "/data/DAZ%203D/Genesis%209/Base/Genesis9.dsf");
    free(e);
    /* unreserved, '/' and sub-delimiters stay */
    e = uri_encode("AZaz09-._~/!$&'()*+,;=");
    CHECK_STR(e, "AZaz09-._~/!$&'()*+,;=");
    free(e);
    /* control and non-ASCII bytes */
    e = uri_encode("\t\x7f\xC3\xA9");
    CHECK(e != NULL);
    if (e != NULL) {
        CHECK(strstr(e, "%09") == e);
        CHECK(strstr(e, "%C3%A9") != NULL);
    }
    free(e);
    e = uri_encode("");
    CHECK_STR(e, "");
    free(e);
}

TEST(encode_decode_round_trip)
{
    const char *samples[] = {
        "plain",
        "with space",
        "G8F arm geografts 1_140",
        "my file#GirlMorph.dsf",
        "q?uestion",
        "100% sure",
        "colon:in:it",
        "/data/DAZ 3D/Genesis 9/Base/Genesis9.dsf",
        "tab\there",
        "\xC3\xA9t\xC3\xA9 \xE2\x82\xAC",
        "%20 literal",
        "back\\slash",
    };
    for (size_t i = 0; i < sizeof samples / sizeof samples[0]; i++) {
        char *encoded = uri_encode(samples[i]);
        CHECK(encoded != NULL);
        if (encoded == NULL)
            continue;
        CHECK_MSG(strpbrk(encoded, " #?") == NULL, "encode(\"%s\") = \"%s\" keeps a special",
                  samples[i], encoded);
        char *decoded = NULL;
        struct err err;
        err_init(&err);
        CHECK_INT(uri_decode(encoded, strlen(encoded), &decoded, &err), 0);
        CHECK_STR(decoded, samples[i]);
        free(decoded);
        free(encoded);
        err_free(&err);
    }
}

/* ---- uri_normalize_path ------------------------------------------------- */

static void check_norm(const char *path, const char *base, const char *want)
{
    char *out = NULL;
    struct err err;
    err_init(&err);
    int rc = uri_normalize_path(path, base, &out, &err);
    CHECK_MSG(rc == 0, "normalize(\"%s\", %s) failed: %s %s", path, base ? base : "NULL", err.code,
              err.detail);
    if (rc == 0)
        CHECK_STR(out, want);
    free(out);
    err_free(&err);
}

static void check_norm_error(const char *path, const char *base, const char *code)
{
    char *out = NULL;
    struct err err;
    err_init(&err);
    int rc = uri_normalize_path(path, base, &out, &err);
    CHECK_MSG(rc == -1, "normalize(\"%s\") accepted it as \"%s\"", path ? path : "NULL",
              out ? out : "");
    CHECK_INT(err.kind, ERR_INVALID);
    CHECK_STR(err.code, code);
    if (rc == 0)
        free(out);
    err_free(&err);
}

/* "/" then `len` - 1 bytes of "aaaa...", with a '/' every 200 bytes (new). */
static char *long_path(size_t len)
{
    char *path = malloc(len + 1);
    for (size_t i = 0; i < len; i++)
        path[i] = i % 200 == 0 ? '/' : 'a';
    path[len] = '\0';
    if (len > 1 && path[len - 1] == '/')
        path[len - 1] = 'b';
    return path;
}

TEST(normalize_refuses_paths_past_4096_bytes)
{
    CHECK_INT(LIMIT_CONTENT_PATH_BYTES, 4096);
    /* At the limit: stored. */
    char *path = long_path(LIMIT_CONTENT_PATH_BYTES);
    check_norm(path, NULL, path);
    free(path);
    /* One byte past it, and 120 KB, as the hardening run sent. */
    static const size_t lengths[] = {LIMIT_CONTENT_PATH_BYTES + 1, 120 * 1024};
    for (size_t i = 0; i < sizeof lengths / sizeof lengths[0]; i++) {
        path = long_path(lengths[i]);
        char *out = NULL;
        struct err err;
        err_init(&err);
        CHECK_INT(uri_normalize_path(path, NULL, &out, &err), -1);
        CHECK_INT(err.kind, ERR_TOO_LONG);
        CHECK_STR(err.code, "path-too-long");
        CHECK(strncmp(err.field, path, 100) == 0);
        CHECK(out == NULL);
        err_free(&err);
        free(path);
    }
    /* What counts is the normalised path: "." segments and doubled '/' go. */
    size_t dots = 3000;
    char *padded = malloc(dots * 2 + 16);
    strcpy(padded, "/data");
    for (size_t i = 0; i < dots; i++)
        strcat(padded, "/.");
    strcat(padded, "//x.dsf");
    check_norm(padded, NULL, "/data/x.dsf");
    free(padded);
    /* A relative path counts with the folder it is read against. */
    char *base = long_path(4050);
    char *out = NULL;
    struct err err;
    err_init(&err);
    CHECK_INT(uri_normalize_path("sub/folder/that/goes/past/the/limit/by/a/little/more/than/"
                                 "ninety/six/bytes/in/all/x.dsf",
                                 base, &out, &err),
              -1);
    CHECK_STR(err.code, "path-too-long");
    err_free(&err);
    free(base);
}

TEST(normalize_separators_and_dots)
{
    check_norm("/data/x/y.dsf", NULL, "/data/x/y.dsf");
    check_norm("\\data\\x\\y.dsf", NULL, "/data/x/y.dsf");
    check_norm("/data\\x/y.dsf", NULL, "/data/x/y.dsf");
    check_norm("//data///x//y.dsf", NULL, "/data/x/y.dsf");
    check_norm("/data/./x/./y.dsf", NULL, "/data/x/y.dsf");
    check_norm("./data/x.dsf", NULL, "/data/x.dsf");
    check_norm("/data/x/", NULL, "/data/x");
    check_norm("data/x.dsf", NULL, "/data/x.dsf");
    /* Names that merely start with dots are not '..' segments. */
    check_norm("/data/..x/...y/.z", NULL, "/data/..x/...y/.z");
    /* Spaces and '#' are ordinary characters in a decoded path. */
    check_norm("/data/DAZ 3D/my file#1.dsf", NULL, "/data/DAZ 3D/my file#1.dsf");
}

TEST(normalize_relative_against_base)
{
    check_norm("morphs/a.dsf", "/data/fig", "/data/fig/morphs/a.dsf");
    check_norm("./a.dsf", "/data/fig", "/data/fig/a.dsf");
    check_norm("a.dsf", "/", "/a.dsf");
    check_norm("sub\\b.dsf", "/data", "/data/sub/b.dsf");
    check_norm("/abs/a.dsf", "/data/fig", "/abs/a.dsf");
    check_norm("\\abs\\a.dsf", "/data/fig", "/abs/a.dsf");
}

TEST(normalize_rejects_dot_dot)
{
    check_norm_error("/data/../x.dsf", NULL, "path-escape");
    check_norm_error("../x.dsf", "/data/fig", "path-escape");
    check_norm_error("/data/x/..", NULL, "path-escape");
    check_norm_error("\\data\\..\\x.dsf", NULL, "path-escape");
}

TEST(normalize_error_field_is_the_path)
{
    char *out = NULL;
    struct err err;
    err_init(&err);
    CHECK_INT(uri_normalize_path("/data/../x.dsf", NULL, &out, &err), -1);
    CHECK_STR(err.field, "/data/../x.dsf");
    err_clear(&err);
    CHECK_INT(uri_normalize_path("C:/x.dsf", NULL, &out, &err), -1);
    CHECK_STR(err.field, "C:/x.dsf");
    err_free(&err);
}

TEST(normalize_rejects_host_paths)
{
    /* uri.h: absolute host paths (a first segment ending in ':') are
     * "path-escape"; real asset_info.id values carry "/C%3A/..." */
    check_norm_error("C:/dev/x.dsf", NULL, "path-escape");
    check_norm_error("c:\\dev\\x.dsf", NULL, "path-escape");
    check_norm_error("C:", NULL, "path-escape");
    check_norm_error("/C:/dev/TopSecret/G8F geograft arms - no cap.duf", NULL, "path-escape");
    check_norm_error("\\C:\\dev\\x.dsf", NULL, "path-escape");
    check_norm_error("file:/x.dsf", NULL, "path-escape");
    /* a ':' later in the path is an ordinary character */
    check_norm("/data/a:b/c.dsf", NULL, "/data/a:b/c.dsf");
}

TEST(normalize_rejects_empty_and_controls)
{
    check_norm_error("", NULL, "invalid-path");
    check_norm_error("", "/data", "invalid-path");
    check_norm_error("/data/a\x01.dsf", NULL, "invalid-path");
    check_norm_error("/data/a\n.dsf", NULL, "invalid-path");
    check_norm_error("/data/a\x7f.dsf", NULL, "invalid-path");
}

TEST(normalize_refuses_paths_that_are_not_utf8_naming_path)
{
    check_norm_error("/d/\xff.dsf", NULL, "invalid-utf8");
    check_norm_error("/d\xfe/x.dsf", "/data", "invalid-utf8");
    check_norm_error("/data/..\xc0\xaf..\xc0\xafx.dsf", NULL, "invalid-utf8");
    check_norm_error("x\xed\xa0\x80.dsf", "/data", "invalid-utf8");
    char *out = NULL;
    struct err err;
    err_init(&err);
    CHECK_INT(uri_normalize_path("/d/\xff.dsf", NULL, &out, &err), -1);
    /* The field names the path rather than quoting what cannot be shown. */
    CHECK_STR(err.field, "path");
    CHECK_MSG(strstr(err.detail, "0xFF") != NULL, "detail: %s", err.detail);
    err_free(&err);
    check_norm("/d/caf\xC3\xA9/\xF0\x9F\x98\x80.dsf", NULL, "/d/caf\xC3\xA9/\xF0\x9F\x98\x80.dsf");
}

/* ---- keys, folders, node URIs ------------------------------------------- */

TEST(path_key_lowercases_ascii_only)
{
    char *k = uri_path_key("/Data/DAZ 3D/Genesis9.DSF");
    CHECK_STR(k, "/data/daz 3d/genesis9.dsf");
    free(k);
    /* UTF-8 "ÄÉ" (C3 84 C3 89) must be left byte-for-byte. */
    k = uri_path_key("/X/\xC3\x84\xC3\x89.dsf");
    CHECK_STR(k, "/x/\xC3\x84\xC3\x89.dsf");
    free(k);
    k = uri_path_key("");
    CHECK_STR(k, "");
    free(k);
}

TEST(dirname_of_paths)
{
    char *d = uri_dirname("/data/x/y.dsf");
    CHECK_STR(d, "/data/x");
    free(d);
    d = uri_dirname("/data/y.dsf");
    CHECK_STR(d, "/data");
    free(d);
    d = uri_dirname("/y.dsf");
    CHECK_STR(d, "/");
    free(d);
    d = uri_dirname("/My Dir/sub dir/f.dsf");
    CHECK_STR(d, "/My Dir/sub dir");
    free(d);
}

TEST(for_node_encodes_specials)
{
    char *u = uri_for_node("/data/My Fig#1?.dsf", "a b:c%d#e?f");
    CHECK_STR(u, "/data/My%20Fig%231%3F.dsf#a%20b%3Ac%25d%23e%3Ff");
    free(u);
    u = uri_for_node("/data/DAZ 3D/G.dsf", "hip");
    CHECK_STR(u, "/data/DAZ%203D/G.dsf#hip");
    free(u);
    u = uri_for_node("/data/DAZ 3D/G.dsf", NULL);
    CHECK_STR(u, "/data/DAZ%203D/G.dsf");
    free(u);
    u = uri_for_node("/data/a:b.dsf", "x");
    CHECK_STR(u, "/data/a%3Ab.dsf#x");
    free(u);
}

TEST(for_node_parses_back)
{
    const char *paths[] = {"/data/My Fig#1?.dsf", "/data/a:b/c.dsf", "/x/100%.dsf"};
    const char *ids[] = {"a b:c%d#e?f", "G8F arm geografts 1_140", "lShin:x?y"};
    for (size_t i = 0; i < 3; i++) {
        char *u = uri_for_node(paths[i], ids[i]);
        struct uri parsed;
        struct err err;
        err_init(&err);
        CHECK(u != NULL);
        int rc = u != NULL ? uri_parse(u, &parsed, &err) : -1;
        CHECK_INT(rc, 0);
        if (rc == 0) {
            CHECK(parsed.node_path == NULL);
            CHECK_STR(parsed.file_path, paths[i]);
            CHECK_STR(parsed.asset_id, ids[i]);
            CHECK(parsed.property == NULL);
            uri_free(&parsed);
        }
        free(u);
        err_free(&err);
    }
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "uri");
}
