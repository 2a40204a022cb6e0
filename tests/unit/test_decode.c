/*
 * test_decode: encoding detection, bounded inflation and JSON parsing of
 * uploads, including hostile ones (truncated and corrupt streams, a gzip
 * bomb, deep nesting) and two real DSON files from tests/data/realdata.
 *
 * Compressed test data is made here with zlib, so that what is tested is
 * visible next to the test and no binary fixtures need to be kept.
 */
#define ZLIB_CONST
#include "decode.h"
#include "harness.h"
#include "limits.h"

#include <dirent.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdlib.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <time.h>
#include <zlib.h>

#define MiB       ((size_t)1 << 20)
#define GZIP_BITS (15 + 16)
#define ZLIB_BITS 15

struct decoded {
    int rc;
    char *text;
    size_t len;
    enum decode_encoding encoding;
    struct err err;
};

/* Runs decode_body and checks the part of the contract every call shares:
 * on failure the outputs are untouched, on success the text is terminated. */
static struct decoded decode(const void *body, size_t len, size_t max_inflated)
{
    static char sentinel;
    struct decoded d;
    memset(&d, 0, sizeof d);
    err_init(&d.err);
    d.text = &sentinel;
    d.len = 12345;
    d.rc = decode_body(body, len, max_inflated, &d.text, &d.len, &d.encoding, &d.err);
    if (d.rc != 0) {
        CHECK_MSG(d.text == &sentinel, "*text was changed by a failed decode_body");
        CHECK_INT(d.len, 12345);
        CHECK(d.err.kind != ERR_NONE);
        CHECK(d.err.code[0] != '\0');
        d.text = NULL;
    } else {
        CHECK(d.text != NULL && d.text != &sentinel);
        if (d.text != NULL && d.text != &sentinel)
            CHECK_INT(d.text[d.len], '\0');
    }
    return d;
}

static void decoded_free(struct decoded *d)
{
    free(d->text);
    d->text = NULL;
    err_free(&d->err);
}

static unsigned char *compress_bytes(const void *data, size_t len, int window_bits, int level,
                                     size_t *out_len)
{
    z_stream zs;
    memset(&zs, 0, sizeof zs);
    if (deflateInit2(&zs, level, Z_DEFLATED, window_bits, 8, Z_DEFAULT_STRATEGY) != Z_OK)
        return NULL;
    size_t cap = deflateBound(&zs, len) + 64;
    unsigned char *out = malloc(cap);
    if (out == NULL) {
        deflateEnd(&zs);
        return NULL;
    }
    zs.next_in = data;
    zs.avail_in = (uInt)len;
    zs.next_out = out;
    zs.avail_out = (uInt)cap;
    int rc = deflate(&zs, Z_FINISH);
    *out_len = zs.total_out;
    deflateEnd(&zs);
    if (rc != Z_STREAM_END) {
        free(out);
        return NULL;
    }
    return out;
}

static unsigned char *gz(const char *text, size_t *out_len)
{
    return compress_bytes(text, strlen(text), GZIP_BITS, 6, out_len);
}

static unsigned char *concat(const void *a, size_t a_len, const void *b, size_t b_len)
{
    unsigned char *out = malloc(a_len + b_len + 1);
    if (out == NULL)
        return NULL;
    memcpy(out, a, a_len);
    memcpy(out + a_len, b, b_len);
    return out;
}

/* `total` zero bytes, gzipped in pieces so that the input never has to exist. */
static unsigned char *gzip_zeros(size_t total, size_t *out_len)
{
    static const unsigned char zeros[64 << 10];
    z_stream zs;
    memset(&zs, 0, sizeof zs);
    if (deflateInit2(&zs, 9, Z_DEFLATED, GZIP_BITS, 9, Z_DEFAULT_STRATEGY) != Z_OK)
        return NULL;
    size_t cap = 0, fed = 0;
    unsigned char *out = NULL;
    int rc;
    do {
        if (zs.avail_in == 0 && fed < total) {
            size_t piece = total - fed < sizeof zeros ? total - fed : sizeof zeros;
            zs.next_in = zeros;
            zs.avail_in = (uInt)piece;
            fed += piece;
        }
        if (zs.avail_out == 0) {
            size_t grown = cap == 0 ? 4096 : cap * 2;
            unsigned char *bigger = realloc(out, grown);
            if (bigger == NULL) {
                free(out);
                deflateEnd(&zs);
                return NULL;
            }
            out = bigger;
            zs.next_out = out + zs.total_out;
            zs.avail_out = (uInt)(grown - zs.total_out);
            cap = grown;
        }
        rc = deflate(&zs, fed == total && zs.avail_in == 0 ? Z_FINISH : Z_NO_FLUSH);
    } while (rc == Z_OK || rc == Z_BUF_ERROR);
    *out_len = zs.total_out;
    deflateEnd(&zs);
    if (rc != Z_STREAM_END) {
        free(out);
        return NULL;
    }
    return out;
}

/* A DSON-shaped document of about `approx` bytes, deterministic. */
static char *make_document(size_t approx)
{
    size_t cap = approx + 256;
    char *doc = malloc(cap);
    if (doc == NULL)
        return NULL;
    size_t n = (size_t)snprintf(doc, cap,
                                "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"/t.dsf\"},"
                                "\"node_library\":[");
    for (unsigned i = 0; n + 128 < approx; i++)
        n += (size_t)snprintf(doc + n, cap - n,
                              "%s{\"id\":\"node_%u\",\"label\":\"Node %u\",\"rotation\":[%u.5,-%u,"
                              "0]}",
                              i == 0 ? "" : ",", i, i * 7, i % 360, (i * 13) % 90);
    snprintf(doc + n, cap - n, "]}");
    return doc;
}

static char *nested(unsigned depth, char open, char close)
{
    char *s = malloc(2 * (size_t)depth + 1);
    if (s == NULL)
        return NULL;
    memset(s, open, depth);
    memset(s + depth, close, depth);
    s[2 * depth] = '\0';
    return s;
}

static const char *realdata_path(char *buf, size_t size, const char *relative)
{
    snprintf(buf, size, "%s/%s", harness_realdata_dir(), relative);
    return buf;
}

/* The default limits, with another depth limit. */
static struct limits with_depth(unsigned depth)
{
    struct limits limits = LIMITS_DEFAULT;
    limits.json_depth = depth;
    return limits;
}

/* ------------------------------------------------------------ decode_body */

TEST(encoding_names)
{
    CHECK_STR(decode_encoding_name(DECODE_PLAIN), "plain");
    CHECK_STR(decode_encoding_name(DECODE_GZIP), "gzip");
    CHECK_STR(decode_encoding_name(DECODE_ZLIB), "zlib");
    CHECK(decode_encoding_name((enum decode_encoding)42) != NULL);
}

TEST(plain_text_is_copied)
{
    const char *text = "{\"a\": [1, 2, 3]}\n";
    struct decoded d = decode(text, strlen(text), MiB);
    CHECK_INT(d.rc, 0);
    CHECK_INT(d.encoding, DECODE_PLAIN);
    CHECK_INT(d.len, strlen(text));
    CHECK_STR(d.text, text);
    CHECK(d.text != text);
    decoded_free(&d);
}

TEST(plain_max_inflated_does_not_apply)
{
    /* The cap is on inflation; plain bodies are bounded by the body limit. */
    const char *text = "[1, 2, 3]";
    struct decoded d = decode(text, strlen(text), 2);
    CHECK_INT(d.rc, 0);
    CHECK_STR(d.text, text);
    decoded_free(&d);
}

TEST(utf8_bom_is_removed)
{
    const char *text = "\xEF\xBB\xBF{\"a\":1}";
    struct decoded d = decode(text, strlen(text), MiB);
    CHECK_INT(d.rc, 0);
    CHECK_INT(d.encoding, DECODE_PLAIN);
    CHECK_STR(d.text, "{\"a\":1}");
    CHECK_INT(d.len, 7);
    decoded_free(&d);

    /* Only one BOM is removed: a second one is text, for jansson to reject. */
    text = "\xEF\xBB\xBF\xEF\xBB\xBF[]";
    d = decode(text, strlen(text), MiB);
    CHECK_INT(d.rc, 0);
    CHECK_STR(d.text, "\xEF\xBB\xBF[]");
    decoded_free(&d);
}

TEST(gzip_is_inflated)
{
    const char *text = "{\"file_version\":\"0.6.0.0\",\"x\":[1,2,3]}";
    size_t n = 0;
    unsigned char *z = gz(text, &n);
    CHECK(z != NULL);
    if (z == NULL)
        return;
    CHECK_INT(z[0], 0x1f);
    CHECK_INT(z[1], 0x8b);
    struct decoded d = decode(z, n, MiB);
    CHECK_INT(d.rc, 0);
    CHECK_INT(d.encoding, DECODE_GZIP);
    CHECK_STR(d.text, text);
    CHECK_INT(d.len, strlen(text));
    decoded_free(&d);
    free(z);
}

TEST(zlib_is_inflated)
{
    const char *text = "{\"zlib\":true,\"levels\":[1,6,9]}";
    static const int levels[] = {1, 6, 9, 0};
    for (size_t i = 0; i < sizeof levels / sizeof levels[0]; i++) {
        size_t n = 0;
        unsigned char *z = compress_bytes(text, strlen(text), ZLIB_BITS, levels[i], &n);
        CHECK(z != NULL);
        if (z == NULL)
            return;
        CHECK_INT(z[0], 0x78);
        struct decoded d = decode(z, n, MiB);
        CHECK_MSG(d.rc == 0, "level %d: %s", levels[i], d.err.detail);
        CHECK_INT(d.encoding, DECODE_ZLIB);
        CHECK_STR(d.text, text);
        decoded_free(&d);
        free(z);
    }
}

TEST(bom_inside_compressed_text_is_removed)
{
    const char *text = "\xEF\xBB\xBF[\"after a BOM\"]";
    size_t n = 0;
    unsigned char *z = gz(text, &n);
    CHECK(z != NULL);
    if (z == NULL)
        return;
    struct decoded d = decode(z, n, MiB);
    CHECK_INT(d.rc, 0);
    CHECK_STR(d.text, "[\"after a BOM\"]");
    CHECK_INT(d.len, strlen("[\"after a BOM\"]"));
    decoded_free(&d);
    free(z);
}

TEST(concatenated_gzip_members)
{
    size_t n1 = 0, n2 = 0, n3 = 0;
    unsigned char *a = gz("[1,", &n1), *b = gz("", &n2), *c = gz("2]", &n3);
    CHECK(a != NULL && b != NULL && c != NULL);
    if (a == NULL || b == NULL || c == NULL)
        return;
    unsigned char *ab = concat(a, n1, b, n2);
    unsigned char *abc = concat(ab, n1 + n2, c, n3);
    struct decoded d = decode(abc, n1 + n2 + n3, MiB);
    CHECK_MSG(d.rc == 0, "%s", d.err.detail);
    CHECK_INT(d.encoding, DECODE_GZIP);
    CHECK_STR(d.text, "[1,2]");
    decoded_free(&d);

    /* The cap covers all members together. */
    d = decode(abc, n1 + n2 + n3, 5);
    CHECK_INT(d.rc, 0);
    decoded_free(&d);
    d = decode(abc, n1 + n2 + n3, 4);
    CHECK_INT(d.rc, -1);
    CHECK_STR(d.err.code, "inflated-too-large");
    decoded_free(&d);

    /* A second member cut short is a truncated body. */
    d = decode(abc, n1 + n2 + n3 - 3, MiB);
    CHECK_STR(d.err.code, "truncated-body");
    decoded_free(&d);
    free(a);
    free(b);
    free(c);
    free(ab);
    free(abc);
}

TEST(trailing_garbage_is_corrupt)
{
    size_t n = 0;
    unsigned char *z = gz("{\"a\":1}", &n);
    CHECK(z != NULL);
    if (z == NULL)
        return;
    static const struct {
        const char *bytes;
        size_t len;
    } tails[] = {{"xyz", 3}, {"\0\0\0\0", 4}, {"\n", 1}, {"\x1f\x00garbage", 9}};
    for (size_t i = 0; i < sizeof tails / sizeof tails[0]; i++) {
        unsigned char *body = concat(z, n, tails[i].bytes, tails[i].len);
        struct decoded d = decode(body, n + tails[i].len, MiB);
        CHECK_INT(d.rc, -1);
        CHECK_STR(d.err.code, "corrupt-body");
        CHECK_INT(d.err.kind, ERR_INVALID);
        if (i < 3) {
            /* Non-gzip bytes: the offset is the first byte after the member. */
            CHECK_INT(d.err.offset, n);
            char want[32];
            snprintf(want, sizeof want, "byte %zu", n);
            CHECK_MSG(strstr(d.err.detail, want) != NULL, "detail \"%s\" lacks \"%s\"",
                      d.err.detail, want);
        } else {
            CHECK(d.err.offset >= (long long)n);
        }
        decoded_free(&d);
        free(body);
    }

    /* A zlib stream has no members: anything after it is corrupt too. */
    size_t zn = 0;
    unsigned char *zl = compress_bytes("[]", 2, ZLIB_BITS, 6, &zn);
    unsigned char *body = concat(zl, zn, zl, zn);
    struct decoded d = decode(body, 2 * zn, MiB);
    CHECK_STR(d.err.code, "corrupt-body");
    CHECK_INT(d.err.offset, zn);
    decoded_free(&d);
    free(body);
    free(zl);
    free(z);
}

TEST(gzip_zlib_and_plain_twins_are_identical)
{
    char *doc = make_document(300000);
    CHECK(doc != NULL);
    if (doc == NULL)
        return;
    size_t len = strlen(doc);
    size_t gn = 0, zn = 0;
    unsigned char *g = compress_bytes(doc, len, GZIP_BITS, 9, &gn);
    unsigned char *z = compress_bytes(doc, len, ZLIB_BITS, 1, &zn);
    unsigned char *bom = concat("\xEF\xBB\xBF", 3, doc, len);
    CHECK(g != NULL && z != NULL && bom != NULL);
    if (g == NULL || z == NULL || bom == NULL)
        return;
    size_t bgn = 0;
    unsigned char *bg = compress_bytes(bom, len + 3, GZIP_BITS, 6, &bgn);

    struct decoded plain = decode(doc, len, LIMIT_DEFAULT_INFLATED_BYTES);
    struct decoded gzip = decode(g, gn, LIMIT_DEFAULT_INFLATED_BYTES);
    struct decoded zlib = decode(z, zn, LIMIT_DEFAULT_INFLATED_BYTES);
    struct decoded with_bom = decode(bom, len + 3, LIMIT_DEFAULT_INFLATED_BYTES);
    struct decoded gzip_bom = decode(bg, bgn, LIMIT_DEFAULT_INFLATED_BYTES);
    struct decoded *all[] = {&plain, &gzip, &zlib, &with_bom, &gzip_bom};
    for (size_t i = 0; i < sizeof all / sizeof all[0]; i++) {
        CHECK_MSG(all[i]->rc == 0, "twin %zu: %s", i, all[i]->err.detail);
        CHECK_INT(all[i]->len, len);
        CHECK_MSG(all[i]->text != NULL && memcmp(all[i]->text, doc, len) == 0, "twin %zu differs",
                  i);
    }
    CHECK_INT(gzip.encoding, DECODE_GZIP);
    CHECK_INT(zlib.encoding, DECODE_ZLIB);
    CHECK_INT(with_bom.encoding, DECODE_PLAIN);

    json_t *from_plain = NULL, *from_gzip = NULL;
    struct err e1, e2;
    err_init(&e1);
    err_init(&e2);
    struct limits limits = LIMITS_DEFAULT;
    CHECK_INT(decode_json(plain.text, plain.len, &limits, &from_plain, &e1), 0);
    CHECK_INT(decode_json(gzip.text, gzip.len, &limits, &from_gzip, &e2), 0);
    CHECK(json_equal(from_plain, from_gzip));
    json_decref(from_plain);
    json_decref(from_gzip);
    err_free(&e1);
    err_free(&e2);
    for (size_t i = 0; i < sizeof all / sizeof all[0]; i++)
        decoded_free(all[i]);
    free(bg);
    free(bom);
    free(g);
    free(z);
    free(doc);
}

TEST(truncated_gzip_at_every_cut_point)
{
    char *doc = make_document(3000);
    size_t n = 0;
    unsigned char *z = compress_bytes(doc, strlen(doc), GZIP_BITS, 6, &n);
    CHECK(z != NULL);
    if (z == NULL)
        return;
    for (size_t cut = 1; cut < n; cut++) {
        /* An exact-size copy, so that any read past the cut is an ASan report. */
        unsigned char *prefix = malloc(cut);
        memcpy(prefix, z, cut);
        struct decoded d = decode(prefix, cut, MiB);
        CHECK_MSG(d.rc == -1 && strcmp(d.err.code, "truncated-body") == 0,
                  "cut at %zu of %zu: rc %d code \"%s\"", cut, n, d.rc, d.err.code);
        CHECK_INT(d.err.kind, ERR_INVALID);
        CHECK_INT(d.err.offset, cut);
        decoded_free(&d);
        free(prefix);
    }
    /* zlib the same way; the first byte alone is plain text ('x'), so from 2. */
    size_t zn = 0;
    unsigned char *zl = compress_bytes(doc, strlen(doc), ZLIB_BITS, 6, &zn);
    for (size_t cut = 2; cut < zn; cut++) {
        unsigned char *prefix = malloc(cut);
        memcpy(prefix, zl, cut);
        struct decoded d = decode(prefix, cut, MiB);
        CHECK_MSG(d.rc == -1 && strcmp(d.err.code, "truncated-body") == 0,
                  "zlib cut at %zu of %zu: rc %d code \"%s\"", cut, zn, d.rc, d.err.code);
        decoded_free(&d);
        free(prefix);
    }
    free(zl);
    free(z);
    free(doc);
}

TEST(corrupt_bytes_are_corrupt_or_truncated)
{
    char *doc = make_document(2000);
    size_t len = strlen(doc), n = 0;
    unsigned char *z = compress_bytes(doc, len, GZIP_BITS, 6, &n);
    CHECK(z != NULL);
    if (z == NULL)
        return;
    static const unsigned char flips[] = {0xff, 0x01, 0x80, 0x10};
    unsigned errors = 0, tries = 0;
    unsigned char *body = malloc(n);
    /* From byte 2: a damaged magic is no longer gzip, and is tested elsewhere. */
    for (size_t at = 2; at < n; at++) {
        for (size_t f = 0; f < sizeof flips; f++) {
            memcpy(body, z, n);
            body[at] ^= flips[f];
            struct decoded d = decode(body, n, 64 * MiB);
            tries++;
            if (d.rc == 0) {
                /* MTIME, XFL, OS and the final padding bits carry no data; CRC-32
                 * and ISIZE guarantee the text is the original. */
                CHECK_MSG(d.len == len && memcmp(d.text, doc, len) == 0,
                          "flip 0x%02x at %zu decoded to different text", flips[f], at);
            } else {
                errors++;
                CHECK_MSG(strcmp(d.err.code, "corrupt-body") == 0 ||
                              strcmp(d.err.code, "truncated-body") == 0,
                          "flip 0x%02x at %zu: code \"%s\"", flips[f], at, d.err.code);
                CHECK(d.err.offset >= 0 && d.err.offset <= (long long)n);
            }
            decoded_free(&d);
        }
    }
    CHECK_MSG(errors > tries * 9 / 10, "only %u of %u damaged bodies were refused", errors, tries);

    /* Random bytes behind a gzip magic. */
    uint32_t x = 88172645u;
    for (int round = 0; round < 2000; round++) {
        size_t rn = 2 + (size_t)(round % 300);
        unsigned char *r = malloc(rn);
        r[0] = 0x1f;
        r[1] = 0x8b;
        for (size_t i = 2; i < rn; i++) {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            r[i] = (unsigned char)x;
        }
        if (rn > 2 && round % 2 == 0)
            r[2] = 8; /* get past the method check into the deflate data */
        if (rn > 3 && round % 2 == 0)
            r[3] = 0;
        struct decoded d = decode(r, rn, MiB);
        CHECK(d.rc == -1);
        CHECK_MSG(strcmp(d.err.code, "corrupt-body") == 0 ||
                      strcmp(d.err.code, "truncated-body") == 0 ||
                      strcmp(d.err.code, "inflated-too-large") == 0,
                  "random round %d: code \"%s\"", round, d.err.code);
        decoded_free(&d);
        free(r);
    }
    free(body);
    free(z);
    free(doc);
}

TEST(zlib_preset_dictionary_is_corrupt)
{
    z_stream zs;
    unsigned char out[256];
    memset(&zs, 0, sizeof zs);
    CHECK_INT(deflateInit2(&zs, 6, Z_DEFLATED, ZLIB_BITS, 8, Z_DEFAULT_STRATEGY), Z_OK);
    CHECK_INT(deflateSetDictionary(&zs, (const Bytef *)"dictionary", 10), Z_OK);
    zs.next_in = (const Bytef *)"[\"dictionary\"]";
    zs.avail_in = 14;
    zs.next_out = out;
    zs.avail_out = sizeof out;
    CHECK_INT(deflate(&zs, Z_FINISH), Z_STREAM_END);
    size_t n = zs.total_out;
    deflateEnd(&zs);
    struct decoded d = decode(out, n, MiB);
    CHECK_STR(d.err.code, "corrupt-body");
    CHECK(strstr(d.err.detail, "byte") != NULL);
    decoded_free(&d);
}

TEST(inflated_limit_exact)
{
    /* Large enough that the buffer has to grow before reaching the cap. */
    char *doc = make_document(300000);
    size_t len = strlen(doc);
    size_t gn = 0, zn = 0;
    unsigned char *g = compress_bytes(doc, len, GZIP_BITS, 9, &gn);
    unsigned char *z = compress_bytes(doc, len, ZLIB_BITS, 9, &zn);
    CHECK(g != NULL && z != NULL);
    if (g == NULL || z == NULL)
        return;
    const unsigned char *bodies[] = {g, z};
    size_t sizes[] = {gn, zn};
    for (int k = 0; k < 2; k++) {
        struct decoded d = decode(bodies[k], sizes[k], len);
        CHECK_MSG(d.rc == 0, "limit == size: %s", d.err.detail);
        CHECK_INT(d.len, len);
        decoded_free(&d);

        d = decode(bodies[k], sizes[k], len + 1);
        CHECK_INT(d.rc, 0);
        decoded_free(&d);

        d = decode(bodies[k], sizes[k], len - 1);
        CHECK_INT(d.rc, -1);
        CHECK_INT(d.err.kind, ERR_TOO_LARGE);
        CHECK_STR(d.err.code, "inflated-too-large");
        CHECK(d.err.offset > 0 && d.err.offset <= (long long)sizes[k]);
        char want[48];
        snprintf(want, sizeof want, "%zu bytes", len - 1);
        CHECK_MSG(strstr(d.err.detail, want) != NULL, "detail \"%s\" lacks \"%s\"", d.err.detail,
                  want);
        decoded_free(&d);

        d = decode(bodies[k], sizes[k], 0);
        CHECK_STR(d.err.code, "inflated-too-large");
        decoded_free(&d);
    }

    /* Small text, and the BOM counts: the cap is on what inflate produces. */
    size_t sn = 0;
    unsigned char *s = gz("\xEF\xBB\xBF[1]", &sn);
    struct decoded d = decode(s, sn, 6);
    CHECK_INT(d.rc, 0);
    CHECK_STR(d.text, "[1]");
    decoded_free(&d);
    d = decode(s, sn, 5);
    CHECK_STR(d.err.code, "inflated-too-large");
    decoded_free(&d);
    free(s);
    free(g);
    free(z);
    free(doc);
}

TEST(gzip_bomb_is_refused_fast)
{
    size_t n = 0;
    unsigned char *bomb = gzip_zeros(64 * MiB, &n);
    CHECK(bomb != NULL);
    if (bomb == NULL)
        return;
    CHECK_MSG(n < 256 * 1024, "bomb compressed to %zu bytes", n);

    struct decoded d = decode(bomb, n, MiB);
    CHECK_INT(d.rc, -1);
    CHECK_INT(d.err.kind, ERR_TOO_LARGE);
    CHECK_STR(d.err.code, "inflated-too-large");
    /* Stopping at the cap means reading about 1/64 of the input, not all of it. */
    CHECK_MSG(d.err.offset > 0 && d.err.offset < (long long)(n / 8),
              "stopped at input byte %lld of %zu", d.err.offset, n);
    decoded_free(&d);

    /* Under a cap it fits in, the zeros are inflated and then refused as text. */
    d = decode(bomb, n, 64 * MiB);
    CHECK_STR(d.err.code, "unsupported-encoding");
    decoded_free(&d);
    free(bomb);
}

TEST(utf16_and_utf32_are_refused)
{
    static const struct {
        const char *bytes;
        size_t len;
    } cases[] = {
        {"\xFF\xFE[\0]\0", 6},              /* UTF-16LE */
        {"\xFE\xFF\0[\0]", 6},              /* UTF-16BE */
        {"\xFF\xFE\0\0[\0\0\0]\0\0\0", 12}, /* UTF-32LE */
        {"\0\0\xFE\xFF\0\0\0[\0\0\0]", 12}, /* UTF-32BE */
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        struct decoded d = decode(cases[i].bytes, cases[i].len, MiB);
        CHECK_INT(d.rc, -1);
        CHECK_INT(d.err.kind, ERR_INVALID);
        CHECK_STR(d.err.code, "unsupported-encoding");
        CHECK_INT(d.err.offset, 0);
        CHECK(strstr(d.err.detail, "byte 0") != NULL);
        decoded_free(&d);

        /* The same inside gzip: offsets then are not body offsets. */
        size_t n = 0;
        unsigned char *z = compress_bytes(cases[i].bytes, cases[i].len, GZIP_BITS, 6, &n);
        d = decode(z, n, MiB);
        CHECK_STR(d.err.code, "unsupported-encoding");
        CHECK_INT(d.err.offset, -1);
        decoded_free(&d);
        free(z);
    }

    /* UTF-16 without a BOM shows as NUL bytes. */
    struct decoded d = decode("[\0001\0]\0", 6, MiB);
    CHECK_STR(d.err.code, "unsupported-encoding");
    CHECK_INT(d.err.offset, 1);
    CHECK(strstr(d.err.detail, "byte 1") != NULL);
    decoded_free(&d);
    d = decode("\xEF\xBB\xBF[1,\0]", 8, MiB);
    CHECK_STR(d.err.code, "unsupported-encoding");
    CHECK_INT(d.err.offset, 6);
    decoded_free(&d);
}

TEST(empty_bodies)
{
    static const struct {
        const char *bytes;
        size_t len;
    } cases[] = {
        {"", 0},
        {"\xEF\xBB\xBF", 3},
        {" \t\r\n", 4},
        {"\xEF\xBB\xBF \n", 5},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        struct decoded d = decode(cases[i].bytes, cases[i].len, MiB);
        CHECK_INT(d.rc, -1);
        CHECK_INT(d.err.kind, ERR_INVALID);
        CHECK_STR(d.err.code, "empty-body");
        decoded_free(&d);

        size_t n = 0;
        unsigned char *z = compress_bytes(cases[i].bytes, cases[i].len, GZIP_BITS, 6, &n);
        d = decode(z, n, MiB);
        CHECK_STR(d.err.code, "empty-body");
        decoded_free(&d);
        free(z);
        z = compress_bytes(cases[i].bytes, cases[i].len, ZLIB_BITS, 6, &n);
        d = decode(z, n, MiB);
        CHECK_STR(d.err.code, "empty-body");
        decoded_free(&d);
        free(z);
    }
    struct decoded d = decode(NULL, 0, MiB);
    CHECK_STR(d.err.code, "empty-body");
    decoded_free(&d);
}

TEST(magic_prefixes)
{
    /* Half a gzip magic is a cut-off upload. */
    struct decoded d = decode("\x1f", 1, MiB);
    CHECK_STR(d.err.code, "truncated-body");
    decoded_free(&d);
    d = decode("\x1f\x8b", 2, MiB);
    CHECK_STR(d.err.code, "truncated-body");
    CHECK_INT(d.err.offset, 2);
    decoded_free(&d);
    /* 'x' followed by a byte that fails the check is plain text (bad JSON). */
    d = decode("xy", 2, MiB);
    CHECK_INT(d.rc, 0);
    CHECK_INT(d.encoding, DECODE_PLAIN);
    decoded_free(&d);
    /* A valid zlib header with nothing after it. */
    d = decode("\x78\x9c", 2, MiB);
    CHECK_STR(d.err.code, "truncated-body");
    decoded_free(&d);
}

/* ------------------------------------------------------------ decode_json */

struct parsed {
    int rc;
    json_t *value;
    struct err err;
};

static struct parsed parse(const char *text, unsigned max_depth)
{
    struct parsed p;
    memset(&p, 0, sizeof p);
    err_init(&p.err);
    struct limits limits = with_depth(max_depth);
    p.rc = decode_json(text, strlen(text), &limits, &p.value, &p.err);
    if (p.rc != 0)
        CHECK(p.value == NULL);
    return p;
}

static void parsed_free(struct parsed *p)
{
    json_decref(p->value);
    p->value = NULL;
    err_free(&p->err);
}

static long long extra_int(const struct err *e, const char *key)
{
    json_t *v = e->extra != NULL ? json_object_get(e->extra, key) : NULL;
    return json_is_integer(v) ? json_integer_value(v) : -999;
}

/* Parses `text` and checks it equals `strict`, parsed with no leniency. */
static void check_same_as(const char *text, const char *strict)
{
    struct parsed p = parse(text, 64);
    CHECK_MSG(p.rc == 0, "\"%s\": %s", text, p.err.detail);
    json_error_t jerr;
    json_t *want = json_loads(strict, JSON_DECODE_ANY, &jerr);
    CHECK_MSG(want != NULL, "reference \"%s\": %s", strict, jerr.text);
    CHECK_MSG(json_equal(p.value, want), "\"%s\" differs from \"%s\"", text, strict);
    json_decref(want);
    parsed_free(&p);
}

TEST(any_top_level_value)
{
    check_same_as("42", "42");
    check_same_as("\"s\"", "\"s\"");
    check_same_as("null", "null");
    check_same_as(" true ", "true");
    check_same_as("[]", "[]");
    check_same_as("{\"a\":{\"b\":[1,2.5,\"c\"]}}", "{\"a\":{\"b\":[1,2.5,\"c\"]}}");
}

TEST(length_bounds_the_text)
{
    struct parsed p;
    memset(&p, 0, sizeof p);
    err_init(&p.err);
    struct limits limits = with_depth(8);
    p.rc = decode_json("[1]garbage", 3, &limits, &p.value, &p.err);
    CHECK_INT(p.rc, 0);
    CHECK(json_is_array(p.value));
    parsed_free(&p);
}

TEST(depth_limit)
{
    for (unsigned limit = 1; limit <= 40; limit += 13) {
        char *at = nested(limit, '[', ']');
        char *past = nested(limit + 1, '[', ']');
        struct parsed p = parse(at, limit);
        CHECK_MSG(p.rc == 0, "depth %u at limit: %s", limit, p.err.detail);
        parsed_free(&p);
        p = parse(past, limit);
        CHECK_INT(p.rc, -1);
        CHECK_INT(p.err.kind, ERR_INVALID);
        CHECK_STR(p.err.code, "json-too-deep");
        CHECK_INT(p.err.offset, limit);
        char want[32];
        snprintf(want, sizeof want, "byte %u", limit);
        CHECK_MSG(strstr(p.err.detail, want) != NULL, "detail \"%s\"", p.err.detail);
        parsed_free(&p);
        free(at);
        free(past);
    }

    /* Objects count the same as arrays, siblings do not add up. */
    struct parsed p = parse("{\"a\":[{\"b\":[]}],\"c\":[{\"d\":[]}],\"e\":[[[]]]}", 4);
    CHECK_INT(p.rc, 0);
    parsed_free(&p);
    p = parse("{\"a\":[{\"b\":[{}]}]}", 4);
    CHECK_STR(p.err.code, "json-too-deep");
    CHECK_INT(p.err.offset, 12);
    parsed_free(&p);

    /* Limit 0 allows scalars only. */
    p = parse("\"[[[\"", 0);
    CHECK_INT(p.rc, 0);
    parsed_free(&p);
    p = parse(" []", 0);
    CHECK_STR(p.err.code, "json-too-deep");
    CHECK_INT(p.err.offset, 1);
    parsed_free(&p);
}

TEST(depth_ignores_brackets_in_strings)
{
    struct parsed p = parse("[\"[[[[[[[[[[{{{{{{{{\", \"]]]]]]\", {\"[[[\": \"{{{\"}]", 2);
    CHECK_MSG(p.rc == 0, "%s", p.err.detail);
    parsed_free(&p);

    /* An escaped quote does not end the string... */
    p = parse("[\"\\\"[[[[[[\\\"\", \"x\"]", 1);
    CHECK_MSG(p.rc == 0, "%s", p.err.detail);
    parsed_free(&p);

    /* ...but an escaped backslash before a quote does. */
    p = parse("[\"\\\\\",[[1]]]", 3);
    CHECK_MSG(p.rc == 0, "%s", p.err.detail);
    parsed_free(&p);
    p = parse("[\"\\\\\",[[1]]]", 2);
    CHECK_STR(p.err.code, "json-too-deep");
    CHECK_INT(p.err.offset, 7);
    parsed_free(&p);

    /* Closing brackets inside strings do not lower the depth either. */
    p = parse("[[\"]]]]\",[[1]]]]", 3);
    CHECK_STR(p.err.code, "json-too-deep");
    CHECK_INT(p.err.offset, 10);
    parsed_free(&p);
}

/* {"a":{"a":...1}}: `depth` objects around a scalar. */
static char *nested_objects(size_t depth)
{
    char *s = malloc(6 * depth + 2);
    if (s == NULL)
        return NULL;
    size_t n = 0;
    for (size_t i = 0; i < depth; i++) {
        memcpy(s + n, "{\"a\":", 5);
        n += 5;
    }
    s[n++] = '1';
    memset(s + n, '}', depth);
    s[n + depth] = '\0';
    return s;
}

TEST(our_depth_limit_comes_before_janssons)
{
    /* jansson's ceiling is 2048 values on a path, the innermost scalar
     * included; a deeper document must never reach it. */
    char *deep = nested(3000, '[', ']');
    struct parsed p = parse(deep, LIMIT_DEFAULT_JSON_DEPTH);
    CHECK_STR(p.err.code, "json-too-deep");
    CHECK_INT(p.err.offset, LIMIT_DEFAULT_JSON_DEPTH);
    parsed_free(&p);

    /* Even with a configured limit above jansson's: still "json-too-deep". */
    p = parse(deep, 100000);
    CHECK_STR(p.err.code, "json-too-deep");
    CHECK_INT(p.err.offset, 2047);
    parsed_free(&p);
    free(deep);

    /* 2047 objects and the scalar: exactly what jansson accepts. */
    char *objs = nested_objects(2047);
    p = parse(objs, 100000);
    CHECK_MSG(p.rc == 0, "2047 levels: %s", p.err.detail);
    parsed_free(&p);
    p = parse(objs, 2046);
    CHECK_STR(p.err.code, "json-too-deep");
    CHECK_INT(p.err.offset, 2046 * 5);
    parsed_free(&p);
    free(objs);

    /* One more level is past jansson's ceiling, whatever limit is asked for. */
    objs = nested_objects(2048);
    p = parse(objs, 100000);
    CHECK_STR(p.err.code, "json-too-deep");
    CHECK_INT(p.err.offset, 2047 * 5);
    parsed_free(&p);
    free(objs);
}

TEST(invalid_json_has_offset_line_column)
{
    struct parsed p = parse("[1,\n2 x]", 8);
    CHECK_INT(p.rc, -1);
    CHECK_INT(p.err.kind, ERR_INVALID);
    CHECK_STR(p.err.code, "invalid-json");
    CHECK_INT(p.err.offset, 7);
    CHECK_INT(extra_int(&p.err, "line"), 2);
    CHECK_INT(extra_int(&p.err, "column"), 3);
    CHECK_MSG(strstr(p.err.detail, "byte 7") != NULL, "detail \"%s\"", p.err.detail);
    parsed_free(&p);

    static const char *bad[] = {"",         "   ",           "[1 2]",      "{\"a\" 1}", "[1] 2",
                                "[tru]",    "\"abc",         "[\"\xff\"]", "{1:2}",     "[1,,]",
                                "[,]",      "{,}",           "{\"a\":,}",  "]",         "[1,]]",
                                "{\"a\",}", "[\"\\u0000\"]", "[1,\"a,]"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        p = parse(bad[i], 8);
        CHECK_MSG(p.rc == -1 && strcmp(p.err.code, "invalid-json") == 0,
                  "\"%s\": rc %d code \"%s\"", bad[i], p.rc, p.err.code);
        CHECK(p.err.offset >= 0 && p.err.offset <= (long long)strlen(bad[i]));
        CHECK(extra_int(&p.err, "line") >= 1);
        CHECK(extra_int(&p.err, "column") >= 1);
        parsed_free(&p);
    }
}

TEST(duplicate_keys_are_refused)
{
    struct parsed p = parse("{\"a\":1,\"a\":2}", 8);
    CHECK_STR(p.err.code, "invalid-json");
    CHECK(strstr(p.err.detail, "duplicate") != NULL);
    CHECK_INT(p.err.offset, 10);
    parsed_free(&p);
    p = parse("[{\"x\":{\"k\":1,\"j\":2,\"k\":3}}]", 8);
    CHECK_STR(p.err.code, "invalid-json");
    parsed_free(&p);
    /* Keys differing in case, or the same key in sibling objects, are fine. */
    p = parse("[{\"k\":1,\"K\":2},{\"k\":3}]", 8);
    CHECK_INT(p.rc, 0);
    parsed_free(&p);
}

TEST(trailing_commas_are_tolerated)
{
    check_same_as("[1,2,]", "[1,2]");
    check_same_as("{\"a\":1,}", "{\"a\":1}");
    check_same_as("{\"a\":[1, 2 ,\n\t],\n\"b\":{\"c\":[],},\n}", "{\"a\":[1,2],\"b\":{\"c\":[]}}");
    check_same_as("[[[1,],],]", "[[[1]]]");
    check_same_as("[\"a,]\",]", "[\"a,]\"]");
    check_same_as("{\"s\":\"},\",}", "{\"s\":\"},\"}");
    check_same_as("[{},\r\n ]", "[{}]");
    /* An escaped quote does not end a string; an escaped backslash does not escape it. */
    check_same_as("[\"a\\\",]\",]", "[\"a\\\",]\"]");
    check_same_as("[\"a\\\\\",]", "[\"a\\\\\"]");
}

TEST(many_trailing_commas_cost_two_parses_at_most)
{
    /* 1000 nested arrays, each closed after a stray comma: all tolerated in
     * one pass, and the value is the one without the commas. */
    enum { DEPTH = 1000 };
    char *text = malloc(DEPTH * 3 + 8), *clean = malloc(DEPTH * 2 + 8);
    size_t n = 0, m = 0;
    for (int i = 0; i < DEPTH; i++)
        text[n++] = clean[m++] = '[';
    text[n++] = clean[m++] = '1';
    for (int i = 0; i < DEPTH; i++) {
        text[n++] = ',';
        text[n++] = clean[m++] = ']';
    }
    text[n] = clean[m] = '\0';
    struct parsed p = parse(text, 2000);
    CHECK_MSG(p.rc == 0, "%d commas: %s", DEPTH, p.err.detail);
    json_t *expected = json_loads(clean, JSON_DECODE_ANY, NULL);
    CHECK(p.value != NULL && expected != NULL && json_equal(p.value, expected));
    json_decref(expected);
    parsed_free(&p);

    /* An error after the commas is still reported where it is in the
     * caller's text: "[1,] x" fails at the x, byte 6, column 6. */
    p = parse("[1,] x", 100);
    CHECK_STR(p.err.code, "invalid-json");
    CHECK_INT(p.err.offset, 6);
    CHECK_INT(extra_int(&p.err, "column"), 6);
    parsed_free(&p);
    free(text);
    free(clean);
}

TEST(offsets_after_a_dropped_comma_are_the_callers)
{
    /* The error after a dropped comma is where it would be without the comma. */
    static const struct {
        const char *lenient;
        const char *reference;
    } cases[] = {
        {"[[1,], x]", "[[1 ], x]"},
        {"{\"a\":[1,],\n\"b\":{\"c\":2,}, \"d\": tru}",
         "{\"a\":[1 ],\n\"b\":{\"c\":2 }, \"d\": tru}"},
        {"[1,\n],[", "[1 \n],["},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        struct parsed a = parse(cases[i].lenient, 8);
        struct parsed b = parse(cases[i].reference, 8);
        CHECK_STR(a.err.code, "invalid-json");
        CHECK_STR(b.err.code, "invalid-json");
        CHECK_MSG(a.err.offset == b.err.offset, "case %zu: offset %lld, reference %lld", i,
                  a.err.offset, b.err.offset);
        CHECK_INT(extra_int(&a.err, "line"), extra_int(&b.err, "line"));
        CHECK_INT(extra_int(&a.err, "column"), extra_int(&b.err, "column"));
        parsed_free(&a);
        parsed_free(&b);
    }
}

/* ------------------------------------------------- values and parse memory */

static struct parsed parse_limited(const char *text, size_t len, size_t values, size_t parse_bytes)
{
    struct limits limits = LIMITS_DEFAULT;
    limits.json_values = values;
    limits.parse_bytes = parse_bytes;
    struct parsed p;
    memset(&p, 0, sizeof p);
    err_init(&p.err);
    p.rc = decode_json(text, len, &limits, &p.value, &p.err);
    if (p.rc != 0)
        CHECK(p.value == NULL);
    return p;
}

/* The values decode_json counts in `text`: the least limit it is parsed
 * under. -2 when it is refused for something else. */
static long long values_in(const char *text)
{
    for (size_t n = 0; n <= 64; n++) {
        struct parsed p = parse_limited(text, strlen(text), n, LIMIT_DEFAULT_PARSE_BYTES);
        bool parsed = p.rc == 0;
        bool counted = p.rc != 0 && strcmp(p.err.code, "too-many-json-values") == 0;
        parsed_free(&p);
        if (parsed)
            return (long long)n;
        if (!counted)
            return -2;
    }
    return -1;
}

TEST(every_value_counts_one_and_keys_none)
{
    static const struct {
        const char *text;
        long long values;
    } cases[] = {
        {"1", 1},
        {"-0.5e+3", 1},
        {"\"s\"", 1},
        {"true", 1},
        {"false", 1},
        {"null", 1},
        {"[]", 1},
        {"{}", 1},
        {"[1,2,3]", 4},
        {"{\"a\":1}", 2},
        {"{\"a\":\"b\",\"c\":\"d\"}", 3},
        {"{\"a\":{\"b\":[true,false,null]}}", 6},
        {"[\"a\",{\"k\":\"v\",\"k2\":[]},-1.5e+3,{}]", 7},
        /* Keys and strings that hold syntax, quotes and backslashes. */
        {"{\"a,b\":\"c:d\",\"{[\":\"]}\"}", 3},
        {"[\"\\\"{[\",\"\\\\\",\"x\"]", 4},
        {"{\"k\\\"\":[\"\\\\\\\"\"]}", 3},
        {"[\"\\\\\",{\"\\\\\":\"\\\\\"}]", 4},
        /* Stray commas add nothing. */
        {"[1,2,]", 3},
        {"{\"a\":1,}", 2},
        {"[[1,],{\"a\":[],},]", 5},
        /* Blanks of every kind. */
        {" \t\r\n[ 1 ,\n\t{ \"a\" :\r\n null } ] ", 4},
        /* A DSON channel: the node, "hip", the array, the channel, "x", 0, -45, 45. */
        {"{\"id\":\"hip\",\"rotation\":[{\"id\":\"x\",\"value\":0,\"min\":-45,\"max\":45}]}", 8},
        /* Objects in arrays in objects: a comma's key-ness follows the level. */
        {"{\"a\":[{\"b\":1},\"s\"],\"c\":\"t\"}", 6},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++)
        CHECK_MSG(values_in(cases[i].text) == cases[i].values, "%s: %lld values, expected %lld",
                  cases[i].text, values_in(cases[i].text), cases[i].values);
}

TEST(the_refusal_names_the_limit_and_the_first_value_past_it)
{
    /* [1,"two",{"k":[3]}]: values start at bytes 0, 1, 3, 9, 14 and 15. */
    const char *text = "[1,\"two\",{\"k\":[3]}]";
    static const long long starts[] = {0, 1, 3, 9, 14, 15};
    for (size_t limit = 0; limit < 6; limit++) {
        struct parsed p = parse_limited(text, strlen(text), limit, LIMIT_DEFAULT_PARSE_BYTES);
        CHECK_INT(p.rc, -1);
        CHECK_INT(p.err.kind, ERR_TOO_LARGE);
        CHECK_STR(p.err.code, "too-many-json-values");
        CHECK_INT(p.err.offset, starts[limit]);
        CHECK_INT(extra_int(&p.err, "limit_values"), limit);
        char want[96];
        snprintf(want, sizeof want,
                 "limit of %zu values (--max-json-values): value %zu starts at byte %lld", limit,
                 limit + 1, starts[limit]);
        CHECK_MSG(strstr(p.err.detail, want) != NULL, "detail \"%s\" lacks \"%s\"", p.err.detail,
                  want);
        parsed_free(&p);
    }
    struct parsed p = parse_limited(text, strlen(text), 6, LIMIT_DEFAULT_PARSE_BYTES);
    CHECK_INT(p.rc, 0);
    parsed_free(&p);
}

/* "[" + "[],"*(n-2) + "[]]": n values, the shape. */
static char *empty_arrays(size_t values, size_t *len)
{
    size_t inner = values - 1, n = 0;
    char *text = malloc(3 * inner + 2);
    if (text == NULL)
        return NULL;
    text[n++] = '[';
    for (size_t i = 0; i < inner; i++) {
        text[n++] = '[';
        text[n++] = ']';
        text[n++] = i + 1 < inner ? ',' : ']';
    }
    text[n] = '\0';
    *len = n;
    return text;
}

TEST(a_million_values_pass_at_a_million_and_one_more_does_not)
{
    size_t at_len = 0, past_len = 0;
    char *at = empty_arrays(1000000, &at_len);
    char *past = empty_arrays(1000001, &past_len);
    CHECK(at != NULL && past != NULL);
    if (at == NULL || past == NULL)
        return;
    struct parsed p = parse_limited(at, at_len, 1000000, LIMIT_DEFAULT_PARSE_BYTES);
    CHECK_MSG(p.rc == 0, "%s", p.err.detail);
    CHECK_INT(json_array_size(p.value), 999999);
    parsed_free(&p);
    /* Value 1,000,001 is the millionth inner array, at byte 1 + 3 * 999,999;
     * and it is found before jansson runs: no parse memory at all is needed
     * to say so. */
    p = parse_limited(past, past_len, 1000000, 0);
    CHECK_STR(p.err.code, "too-many-json-values");
    CHECK_INT(p.err.offset, 2999998);
    parsed_free(&p);
    free(at);
    free(past);
}

TEST(parse_memory_is_bounded_and_refusals_are_not_invalid_json)
{
    /* Every budget below what a document needs is refused as
     * parse-too-large (never "invalid-json" at byte 0, which is what
     * jansson's NULL looked like), and leaves nothing behind (ASan). */
    const char *text = "{\"a\":[1,2.5,\"three\",{\"b\":null}],\"c\":{},\"d\":\"x\"}";
    size_t needed = 0;
    for (size_t budget = 0; budget < 16384 && needed == 0; budget++) {
        struct parsed p = parse_limited(text, strlen(text), LIMIT_DEFAULT_JSON_VALUES, budget);
        if (p.rc == 0) {
            needed = budget;
        } else {
            CHECK_MSG(strcmp(p.err.code, "parse-too-large") == 0 && p.err.kind == ERR_TOO_LARGE,
                      "budget %zu: %s %s", budget, p.err.code, p.err.detail);
            CHECK_INT(extra_int(&p.err, "limit_bytes"), budget);
            CHECK(strstr(p.err.detail, "--max-parse-bytes") != NULL);
        }
        parsed_free(&p);
    }
    printf("# %zu bytes of text take %zu bytes of parse memory\n", strlen(text), needed);
    CHECK(needed > strlen(text));
    struct parsed p = parse_limited(text, strlen(text), LIMIT_DEFAULT_JSON_VALUES, needed + 1);
    CHECK_INT(p.rc, 0);
    parsed_free(&p);

    /* The parse after a stray comma has the same budget. */
    char *doc = make_document(300000);
    size_t len = doc != NULL ? strlen(doc) : 0;
    char *lenient = len > 2 ? malloc(len + 2) : NULL;
    CHECK(lenient != NULL && strcmp(doc + len - 2, "]}") == 0);
    if (lenient == NULL) {
        free(doc);
        return;
    }
    memcpy(lenient, doc, len - 2);
    memcpy(lenient + len - 2, ",]}", 4);
    p = parse_limited(lenient, len + 1, LIMIT_DEFAULT_JSON_VALUES, (size_t)1 << 20);
    CHECK_STR(p.err.code, "parse-too-large");
    parsed_free(&p);
    p = parse_limited(lenient, len + 1, LIMIT_DEFAULT_JSON_VALUES, LIMIT_DEFAULT_PARSE_BYTES);
    CHECK_MSG(p.rc == 0, "%s", p.err.detail);
    parsed_free(&p);
    free(lenient);
    free(doc);
}

#if defined(__SANITIZE_ADDRESS__)
#define UNDER_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define UNDER_ASAN 1
#endif
#endif

TEST(a_failed_allocation_is_out_of_memory)
{
#ifdef UNDER_ASAN
    /* AddressSanitizer reserves terabytes of address space: no RLIMIT_AS. */
    printf("# skipped under AddressSanitizer\n");
#else
    /* Three million empty objects need about 700 MB of tree; this process
     * gets 128 MB of address space more than it has. Before, jansson's
     * NULL was reported as "invalid-json" at byte 0 with an empty message. */
    size_t len = 0;
    char *text = malloc(9000002);
    CHECK(text != NULL);
    if (text == NULL)
        return;
    text[len++] = '[';
    for (int i = 0; i < 3000000; i++) {
        memcpy(text + len, i + 1 < 3000000 ? "{}," : "{}]", 3);
        len += 3;
    }
    text[len] = '\0';
    long size_kb = -1;
    FILE *status = fopen("/proc/self/status", "r");
    char line[256];
    while (status != NULL && fgets(line, sizeof line, status) != NULL)
        if (strncmp(line, "VmSize:", 7) == 0)
            size_kb = strtol(line + 7, NULL, 10);
    if (status != NULL)
        fclose(status);
    struct rlimit before, capped;
    CHECK(size_kb > 0 && getrlimit(RLIMIT_AS, &before) == 0);
    capped = before;
    capped.rlim_cur = (rlim_t)(size_kb + 128L * 1024) * 1024;
    CHECK(setrlimit(RLIMIT_AS, &capped) == 0);
    struct parsed p =
        parse_limited(text, len, LIMIT_DEFAULT_JSON_VALUES, LIMIT_DEFAULT_PARSE_BYTES);
    setrlimit(RLIMIT_AS, &before);
    CHECK_INT(p.rc, -1);
    CHECK_INT(p.err.kind, ERR_INTERNAL);
    CHECK_STR(p.err.code, "out-of-memory");
    parsed_free(&p);
    free(text);
#endif
}

/* ------------------------------------------------------------ real files */

static void check_real_file(const char *relative, enum decode_encoding expected)
{
    char path[1024];
    size_t size = 0;
    char *bytes = harness_read_file(realdata_path(path, sizeof path, relative), &size);
    CHECK_MSG(bytes != NULL, "cannot read %s (set DSOND_REALDATA?)", path);
    if (bytes == NULL)
        return;
    struct decoded d = decode(bytes, size, LIMIT_DEFAULT_INFLATED_BYTES);
    CHECK_MSG(d.rc == 0, "%s: %s", relative, d.err.detail);
    CHECK_INT(d.encoding, expected);
    if (d.rc == 0) {
        struct parsed p;
        memset(&p, 0, sizeof p);
        err_init(&p.err);
        struct limits limits = LIMITS_DEFAULT;
        p.rc = decode_json(d.text, d.len, &limits, &p.value, &p.err);
        CHECK_MSG(p.rc == 0, "%s: %s", relative, p.err.detail);
        CHECK(json_is_object(p.value));
        CHECK(json_is_string(json_object_get(p.value, "file_version")));
        CHECK(json_is_object(json_object_get(p.value, "asset_info")));
        CHECK(json_array_size(json_object_get(p.value, "geometry_library")) > 0);
        CHECK(json_array_size(json_object_get(p.value, "node_library")) > 0);
        parsed_free(&p);
    }
    decoded_free(&d);
    free(bytes);
}

TEST(real_gzip_file)
{
    check_real_file("danielbui78__DazToGodot/Test/G9 geograft arms.duf", DECODE_GZIP);
}

TEST(real_plain_file)
{
    check_real_file("daz3d__DazToRoblox/InternalAssets/game_engine_mouth_geograft.duf",
                    DECODE_PLAIN);
}

TEST(real_gzip_file_truncated)
{
    char path[1024];
    size_t size = 0;
    char *bytes = harness_read_file(
        realdata_path(path, sizeof path, "danielbui78__DazToGodot/Test/G9 geograft arms.duf"),
        &size);
    CHECK_MSG(bytes != NULL, "cannot read %s", path);
    if (bytes == NULL)
        return;
    for (size_t k = 1; k < 120; k++) {
        /* Spread over the whole file, plus every cut inside the 8-byte trailer. */
        size_t cut = k < 112 ? size * k / 112 : size - (k - 111);
        if (cut == 0 || cut >= size)
            continue;
        unsigned char *prefix = malloc(cut);
        memcpy(prefix, bytes, cut);
        struct decoded d = decode(prefix, cut, LIMIT_DEFAULT_INFLATED_BYTES);
        CHECK_MSG(d.rc == -1 && strcmp(d.err.code, "truncated-body") == 0,
                  "cut at %zu of %zu: code \"%s\"", cut, size, d.err.code);
        decoded_free(&d);
        free(prefix);
    }
    /* And the real file under a cap below its inflated size. */
    struct decoded d = decode(bytes, size, 100000);
    CHECK_STR(d.err.code, "inflated-too-large");
    decoded_free(&d);
    free(bytes);
}

/* Every .duf and .dsf under `dir`, recursively, into `out` (at most `max`). */
static void collect_dson(const char *dir, char (*out)[1024], size_t max, size_t *count)
{
    DIR *d = opendir(dir);
    if (d == NULL)
        return;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (e->d_name[0] == '.')
            continue;
        char path[1024];
        snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
        struct stat info;
        size_t len = strlen(e->d_name);
        if (stat(path, &info) != 0)
            continue;
        if (S_ISDIR(info.st_mode))
            collect_dson(path, out, max, count);
        else if (len > 4 &&
                 (strcmp(e->d_name + len - 4, ".duf") == 0 ||
                  strcmp(e->d_name + len - 4, ".dsf") == 0) &&
                 *count < max)
            snprintf(out[(*count)++], 1024, "%s", path);
    }
    closedir(d);
}

TEST(every_real_file_fits_the_default_limits_ten_times_over)
{
    /* A tenth of the default values and parse memory is still enough for
     * each real DAZ file (limits.h gives their numbers). */
    static char paths[64][1024];
    size_t count = 0;
    collect_dson(harness_realdata_dir(), paths, 64, &count);
    CHECK_MSG(count >= 28, "%zu DSON files under %s (set DSOND_REALDATA?)", count,
              harness_realdata_dir());
    for (size_t i = 0; i < count; i++) {
        size_t size = 0;
        char *bytes = harness_read_file(paths[i], &size);
        CHECK_MSG(bytes != NULL, "cannot read %s", paths[i]);
        if (bytes == NULL)
            continue;
        struct decoded d = decode(bytes, size, LIMIT_DEFAULT_INFLATED_BYTES);
        CHECK_MSG(d.rc == 0, "%s: %s", paths[i], d.err.detail);
        if (d.rc == 0) {
            struct parsed p = parse_limited(d.text, d.len, LIMIT_DEFAULT_JSON_VALUES / 10,
                                            LIMIT_DEFAULT_PARSE_BYTES / 10);
            CHECK_MSG(p.rc == 0, "%s: %s", paths[i], p.err.detail);
            parsed_free(&p);
        }
        decoded_free(&d);
        free(bytes);
    }
}

/* ---- decode_json_number --------------------------------------------- */

TEST(json_numbers_are_read)
{
    static const struct {
        const char *text;
        double value;
    } good[] = {
        {"0", 0},         {"-0", -0.0},
        {"7", 7},         {"-12.5", -12.5},
        {"1.5e1", 15},    {"2E-1", 0.2},
        {"1e+2", 100},    {"0.25", 0.25},
        {"-0.0e0", -0.0}, {"123456789012345678901234567890", 1.2345678901234568e29},
        {"1e-400", 0},    {"4.9e-324", 4.9e-324},
    };
    for (size_t i = 0; i < sizeof good / sizeof good[0]; i++) {
        double got = 12345;
        CHECK_MSG(decode_json_number(good[i].text, &got) == 0, "\"%s\" refused", good[i].text);
        CHECK_MSG(got == good[i].value, "\"%s\" read as %.17g", good[i].text, got);
    }
    double negative_zero = 1;
    CHECK_INT(decode_json_number("-0", &negative_zero), 0);
    CHECK(signbit(negative_zero));
}

TEST(what_strtod_reads_and_json_does_not_write_is_refused)
{
    static const char *const bad[] = {
        "0x10",   "0X1p3", "0x",    "inf",          "-inf",  "INF",    "infinity", "nan", "NAN",
        "nan(1)", "+1",    " 1",    "1 ",           "\t1",   "1\n",    "1.",       ".5",  "-.5",
        "01",     "-01",   "00",    "1e",           "1e+",   "1E-",    "--1",      "-",   "",
        "1e5x",   "1,5",   "1_000", "\xef\xbc\x91", "1e999", "-1e999", "1.0.0",    "e5",  "0e",
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        double got = 12345;
        CHECK_MSG(decode_json_number(bad[i], &got) == -1, "\"%s\" read as %.17g", bad[i], got);
        CHECK_MSG(got == 12345, "\"%s\": *out changed on failure", bad[i]);
    }
    double got = 12345;
    CHECK_INT(decode_json_number(NULL, &got), -1);
}

/* decode_shape_scan fed a text in pieces of every size says what it says of
 * the text whole (jstream feeds it so): the same limit at the same byte,
 * also when a piece ends inside a string, after a backslash, or in a number. */
TEST(shape_scan_in_pieces_is_the_scan_whole)
{
    static const char *const texts[] = {
        "[[[[[1]]]]]",
        "[\"a\\\\\",[[[[0]]]]]",
        "[\"\\\"[[[[[[\",1,2,3]",
        "{\"k\\\\\\\"[[[[[\":[1,2],\"x\":{\"y\":[[[[true]]]]}}",
        "[12345678,-1.5e+10,null,false,\"\\\\\\\\\",[[[[[]]]]]]",
        "{\"a\":1,\"b\":2,\"c\":3,\"d\":4,\"e\":5,\"f\":6}",
        "[\"unterminated \\\" [[[[[[[[",
    };
    for (size_t t = 0; t < sizeof texts / sizeof texts[0]; t++) {
        const char *text = texts[t];
        size_t len = strlen(text);
        for (unsigned depth = 2; depth <= 6; depth += 4) {
            for (size_t values = 3; values <= 12; values += 9) {
                struct decode_shape whole = {.depth_limit = depth, .value_limit = values};
                struct err want;
                err_init(&want);
                int want_rc = decode_shape_scan(&whole, text, len, 0, &want);
                for (size_t piece = 1; piece <= len; piece++) {
                    struct decode_shape cut = {.depth_limit = depth, .value_limit = values};
                    struct err got;
                    err_init(&got);
                    int rc = 0;
                    for (size_t at = 0; at < len && rc == 0; at += piece)
                        rc = decode_shape_scan(&cut, text + at, len - at < piece ? len - at : piece,
                                               at, &got);
                    CHECK_MSG(rc == want_rc && strcmp(got.code, want.code) == 0 &&
                                  got.offset == want.offset,
                              "text %zu, depth %u, values %zu, pieces of %zu: %d %s@%lld, "
                              "whole %d %s@%lld",
                              t, depth, values, piece, rc, got.code, got.offset, want_rc, want.code,
                              want.offset);
                    if (want_rc == 0)
                        CHECK_MSG(cut.values == whole.values && cut.depth == whole.depth,
                                  "text %zu, pieces of %zu: %zu values, depth %u; whole %zu, %u", t,
                                  piece, cut.values, cut.depth, whole.values, whole.depth);
                    err_free(&got);
                }
                err_free(&want);
            }
        }
    }
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "decode");
}
