/*
 * test_archive: core/archive (the zip and tar reader) and core/bundle (a
 * bundle into the cache, file by file).
 *
 * Archives made by the real tools (tests/fixtures/bundles, see its make.sh:
 * Info-ZIP with folders, data descriptors, zip64 and a symbolic link; GNU
 * tar in gnu, pax and gzipped ustar formats) read to the same entries and
 * bytes. Hostile archives are built here byte by byte, since no tool writes
 * them: entries that share bytes, sizes and CRCs that lie, offsets outside
 * the buffer, unknown methods, encryption, more entries than allowed, a tar
 * with a bad checksum or a size past its end, names that are not safe
 * content paths. Each is refused with its own code.
 */
#include "archive.h"
#include "bundle.h"
#include "fixture.h"
#include "harness.h"

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

#define FIXTURES "tests/fixtures/bundles/"
#define FIG_NAME "Content/data/Bundle Co/Fig.dsf"
#define LONG_NAME                                                                                  \
    "Content/data/Bundle Co/Deep/"                                                                 \
    "aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa"       \
    "aaaa.dsf"

/* ------------------------------------------------------------ building archives */

struct buffer {
    unsigned char *data;
    size_t len;
};

static void put(struct buffer *b, const void *data, size_t len)
{
    b->data = realloc(b->data, b->len + len + 1);
    memcpy(b->data + b->len, data, len);
    b->len += len;
}

static void put16(struct buffer *b, unsigned v)
{
    unsigned char bytes[2] = {(unsigned char)v, (unsigned char)(v >> 8)};
    put(b, bytes, 2);
}

static void put32(struct buffer *b, uint32_t v)
{
    unsigned char bytes[4] = {(unsigned char)v, (unsigned char)(v >> 8), (unsigned char)(v >> 16),
                              (unsigned char)(v >> 24)};
    put(b, bytes, 4);
}

/* One entry of a zip the tests write; the fields that lie are set by hand. */
struct zip_entry {
    const char *name;
    size_t name_len; /* 0: strlen(name) */
    const char *data;
    unsigned method; /* 0 or 8, or anything to test refusal */
    bool encrypted;
    long long size_delta;      /* added to the declared uncompressed size */
    uint32_t crc_xor;          /* xored into the CRC */
    long long offset_override; /* >= 0: the central directory's local header offset */
};

/* Raw deflate of `len` bytes (new buffer, *out_len). */
static unsigned char *deflate_raw(const char *data, size_t len, size_t *out_len)
{
    z_stream z;
    memset(&z, 0, sizeof z);
    deflateInit2(&z, 9, Z_DEFLATED, -15, 8, Z_DEFAULT_STRATEGY);
    size_t capacity = deflateBound(&z, len) + 16;
    unsigned char *out = malloc(capacity);
    z.next_in = (unsigned char *)data;
    z.avail_in = (unsigned)len;
    z.next_out = out;
    z.avail_out = (unsigned)capacity;
    deflate(&z, Z_FINISH);
    *out_len = capacity - z.avail_out;
    deflateEnd(&z);
    return out;
}

static struct buffer make_zip(const struct zip_entry *entries, size_t count)
{
    struct buffer zip = {0}, central = {0};
    uint32_t offsets[32];
    for (size_t i = 0; i < count; i++) {
        const struct zip_entry *e = &entries[i];
        size_t name_len = e->name_len != 0 ? e->name_len : strlen(e->name);
        size_t len = strlen(e->data), stored_len = len;
        unsigned char *stored = (unsigned char *)strdup(e->data);
        if (e->method == 8) {
            free(stored);
            stored = deflate_raw(e->data, len, &stored_len);
        }
        uint32_t crc = (uint32_t)crc32(0, (const unsigned char *)e->data, (uInt)len) ^ e->crc_xor;
        uint32_t size = (uint32_t)((long long)len + e->size_delta);
        offsets[i] = (uint32_t)zip.len;
        unsigned flags = e->encrypted ? 1 : 0;
        put32(&zip, 0x04034b50);
        put16(&zip, 20);
        put16(&zip, flags);
        put16(&zip, e->method);
        put16(&zip, 0);
        put16(&zip, 0);
        put32(&zip, crc);
        put32(&zip, (uint32_t)stored_len);
        put32(&zip, size);
        put16(&zip, (unsigned)name_len);
        put16(&zip, 0);
        put(&zip, e->name, name_len);
        put(&zip, stored, stored_len);
        put32(&central, 0x02014b50);
        put16(&central, 20);
        put16(&central, 20);
        put16(&central, flags);
        put16(&central, e->method);
        put16(&central, 0);
        put16(&central, 0);
        put32(&central, crc);
        put32(&central, (uint32_t)stored_len);
        put32(&central, size);
        put16(&central, (unsigned)name_len);
        put16(&central, 0);
        put16(&central, 0);
        put16(&central, 0);
        put16(&central, 0);
        put32(&central, 0);
        put32(&central, e->offset_override >= 0 ? (uint32_t)e->offset_override : offsets[i]);
        put(&central, e->name, name_len);
        free(stored);
    }
    uint32_t central_offset = (uint32_t)zip.len;
    put(&zip, central.data, central.len);
    put32(&zip, 0x06054b50);
    put16(&zip, 0);
    put16(&zip, 0);
    put16(&zip, (unsigned)count);
    put16(&zip, (unsigned)count);
    put32(&zip, (uint32_t)central.len);
    put32(&zip, central_offset);
    put16(&zip, 0);
    free(central.data);
    return zip;
}

/* A ustar entry: its 512-byte header and the data padded to blocks. */
static void put_tar(struct buffer *tar, const char *name, char type, const char *data,
                    long long size_override)
{
    unsigned char header[512] = {0};
    size_t len = data != NULL ? strlen(data) : 0;
    snprintf((char *)header, 100, "%s", name);
    snprintf((char *)header + 100, 8, "%07o", 0644);
    snprintf((char *)header + 108, 8, "%07o", 0);
    snprintf((char *)header + 116, 8, "%07o", 0);
    snprintf((char *)header + 124, 12, "%011llo",
             size_override >= 0 ? (unsigned long long)size_override : (unsigned long long)len);
    snprintf((char *)header + 136, 12, "%011o", 0);
    header[156] = (unsigned char)type;
    memcpy(header + 257, "ustar", 6);
    memcpy(header + 263, "00", 2);
    memset(header + 148, ' ', 8);
    unsigned sum = 0;
    for (int i = 0; i < 512; i++)
        sum += header[i];
    snprintf((char *)header + 148, 8, "%06o", sum);
    header[155] = ' ';
    put(tar, header, 512);
    if (len > 0) {
        put(tar, data, len);
        static const unsigned char zeros[512] = {0};
        if (len % 512 != 0)
            put(tar, zeros, 512 - len % 512);
    }
}

static void end_tar(struct buffer *tar)
{
    static const unsigned char zeros[1024] = {0};
    put(tar, zeros, sizeof zeros);
}

static struct archive *open_buffer(const struct buffer *b, size_t max_entries, struct err *err)
{
    struct archive *archive = NULL;
    err_init(err);
    if (archive_open(b->data, b->len, max_entries, 1 << 20, &archive, err) != 0)
        return NULL;
    return archive;
}

#define CHECK_REFUSED(b, max, expected)                                                            \
    do {                                                                                           \
        struct err e_;                                                                             \
        struct archive *a_ = open_buffer(b, max, &e_);                                             \
        CHECK_MSG(a_ == NULL, "archive accepted, expected %s", expected);                          \
        CHECK_STR(e_.code, expected);                                                              \
        archive_free(a_);                                                                          \
        err_free(&e_);                                                                             \
    } while (0)

/* The entry named `name`, or -1. */
static long find(const struct archive *archive, const char *name)
{
    for (size_t i = 0; i < archive->count; i++)
        if (strcmp(archive->entries[i].name, name) == 0)
            return (long)i;
    return -1;
}

static char *extract_text(const struct archive *archive, long index, struct err *err)
{
    unsigned char *data = NULL;
    size_t len = 0;
    if (index < 0 || archive_extract(archive, (size_t)index, &data, &len, err) != 0)
        return NULL;
    return (char *)data;
}

/* ------------------------------------------------------------ real tools' archives */

static void check_fixture(const char *file, enum archive_format format, size_t files, bool has_link)
{
    char path[256];
    size_t len = 0;
    snprintf(path, sizeof path, FIXTURES "%s", file);
    char *body = harness_read_file(path, &len);
    CHECK_MSG(body != NULL, "cannot read %s", path);
    if (body == NULL)
        return;
    struct archive *archive = NULL;
    struct err err;
    err_init(&err);
    CHECK_MSG(archive_open((unsigned char *)body, len, 100, 1 << 20, &archive, &err) == 0,
              "%s: %s %s", file, err.code, err.detail);
    if (archive != NULL) {
        CHECK_INT(archive->format, format);
        size_t regular = 0, folders = 0, others = 0;
        for (size_t i = 0; i < archive->count; i++) {
            regular += archive->entries[i].type == ARCHIVE_FILE;
            folders += archive->entries[i].type == ARCHIVE_FOLDER;
            others += archive->entries[i].type == ARCHIVE_OTHER;
        }
        CHECK_MSG(regular == files, "%s: %zu files, expected %zu", file, regular, files);
        CHECK_MSG(folders == 6, "%s: %zu folders", file, folders);
        CHECK_INT(others, has_link ? 1 : 0);
        char *fig = extract_text(archive, find(archive, FIG_NAME), &err);
        CHECK_MSG(fig != NULL && strstr(fig, "\"id\":\"Fig\"") != NULL &&
                      strstr(fig, "\"id\":\"hip\"") != NULL && strlen(fig) == 245,
                  "%s: Fig.dsf extracts to %s (%s)", file, fig != NULL ? fig : "nothing",
                  err.detail);
        free(fig);
        /* A name past tar's 100 bytes comes back whole, however it was stored. */
        char *deep = extract_text(archive, find(archive, LONG_NAME), &err);
        CHECK_MSG(deep != NULL && strstr(deep, "\"id\":\"Deep\"") != NULL,
                  "%s: the long name is not found or does not extract", file);
        free(deep);
    }
    archive_free(archive);
    err_free(&err);
    free(body);
}

TEST(zips_written_by_info_zip_read_whole)
{
    check_fixture("tree.zip", ARCHIVE_ZIP, 4, false);
    check_fixture("stream.zip", ARCHIVE_ZIP, 4, false); /* data descriptors */
    check_fixture("zip64.zip", ARCHIVE_ZIP, 4, false);  /* zip64 records */
    check_fixture("links.zip", ARCHIVE_ZIP, 4, true);   /* a symbolic link, never extracted */
}

TEST(tars_written_by_gnu_tar_read_whole)
{
    check_fixture("gnu.tar", ARCHIVE_TAR, 4, false);           /* ././@LongLink */
    check_fixture("pax.tar", ARCHIVE_TAR, 4, false);           /* pax path= */
    check_fixture("ustar.tar.gz", ARCHIVE_TAR_GZIP, 4, false); /* prefix + name, gzipped */
}

/* ------------------------------------------------------------ what is refused whole */

TEST(what_is_no_archive_is_not_an_archive)
{
    struct buffer json = {(unsigned char *)"{\"file_version\":\"0.6.0.0\"}", 26};
    CHECK_REFUSED(&json, 10, "not-an-archive");
    size_t gz_len = compressBound(26) + 32;
    unsigned char *gz = malloc(gz_len);
    z_stream z;
    memset(&z, 0, sizeof z);
    deflateInit2(&z, 9, Z_DEFLATED, 31, 8, Z_DEFAULT_STRATEGY);
    z.next_in = json.data;
    z.avail_in = (unsigned)json.len;
    z.next_out = gz;
    z.avail_out = (unsigned)gz_len;
    deflate(&z, Z_FINISH);
    struct buffer gzipped = {gz, gz_len - z.avail_out};
    deflateEnd(&z);
    CHECK_REFUSED(&gzipped, 10, "not-an-archive"); /* gzip, but of JSON, not of a tar */
    free(gz);
    struct buffer empty = {(unsigned char *)"", 0};
    CHECK_REFUSED(&empty, 10, "not-an-archive");
}

TEST(more_entries_than_allowed_are_refused_before_reading_them)
{
    struct zip_entry entries[3] = {
        {.name = "a.dsf", .data = "{}", .offset_override = -1},
        {.name = "b.dsf", .data = "{}", .offset_override = -1},
        {.name = "c/", .data = "", .offset_override = -1},
    };
    struct buffer zip = make_zip(entries, 3);
    CHECK_REFUSED(&zip, 2, "too-many-entries");
    struct err err;
    struct archive *archive = open_buffer(&zip, 3, &err);
    CHECK(archive != NULL && archive->count == 3);
    archive_free(archive);
    free(zip.data);
    struct buffer tar = {0};
    put_tar(&tar, "a.dsf", '0', "{}", -1);
    put_tar(&tar, "b.dsf", '0', "{}", -1);
    put_tar(&tar, "c/", '5', NULL, -1);
    end_tar(&tar);
    CHECK_REFUSED(&tar, 2, "too-many-entries");
    archive = open_buffer(&tar, 3, &err);
    CHECK(archive != NULL && archive->count == 3 && archive->entries[2].type == ARCHIVE_FOLDER);
    archive_free(archive);
    free(tar.data);
}

TEST(damaged_zips_are_corrupt_archives_with_the_offset)
{
    struct zip_entry one = {.name = "a.dsf", .data = "{\"x\":1}", .offset_override = -1};
    struct buffer zip = make_zip(&one, 1);
    /* Cut anywhere before the end record's end: no end record, or one that
     * names a directory outside what is left. */
    for (size_t cut = 1; zip.len - cut >= 4; cut += 7) {
        struct buffer cut_zip = {zip.data, zip.len - cut};
        CHECK_REFUSED(&cut_zip, 10, "corrupt-archive");
    }
    free(zip.data);
    /* A central directory that points past the buffer. */
    struct zip_entry far = {.name = "a.dsf", .data = "{}", .offset_override = 1 << 20};
    zip = make_zip(&far, 1);
    CHECK_REFUSED(&zip, 10, "corrupt-archive");
    free(zip.data);
    /* Two central entries that share one local header: one stream read as
     * many files, the shape of a zip bomb. */
    struct zip_entry shared[2] = {
        {.name = "a.dsf", .data = "{\"x\":1}", .method = 8, .offset_override = 0},
        {.name = "a.dsf", .data = "{\"x\":1}", .method = 8, .offset_override = 0},
    };
    zip = make_zip(shared, 2);
    struct err err;
    struct archive *archive = open_buffer(&zip, 10, &err);
    CHECK(archive == NULL);
    CHECK_STR(err.code, "corrupt-archive");
    CHECK(strstr(err.detail, "share") != NULL);
    CHECK_INT(err.offset, 0);
    archive_free(archive);
    err_free(&err);
    free(zip.data);
}

TEST(damaged_tars_are_corrupt_archives)
{
    struct buffer tar = {0};
    put_tar(&tar, "a.dsf", '0', "{}", -1);
    end_tar(&tar);
    tar.data[20] ^= 1;                         /* the checksum no longer holds */
    CHECK_REFUSED(&tar, 10, "not-an-archive"); /* the first header: not a tar at all */
    free(tar.data);
    tar = (struct buffer){0};
    put_tar(&tar, "a.dsf", '0', "{}", -1);
    put_tar(&tar, "b.dsf", '0', "{}", -1);
    end_tar(&tar);
    tar.data[512 * 2 + 20] ^= 1;
    CHECK_REFUSED(&tar, 10, "corrupt-archive");
    free(tar.data);
    /* A size that runs past the end. */
    tar = (struct buffer){0};
    put_tar(&tar, "a.dsf", '0', "{}", 1 << 20);
    put_tar(&tar, "b.dsf", '0', "{}", -1);
    CHECK_REFUSED(&tar, 10, "corrupt-archive");
    free(tar.data);
}

TEST(a_tar_gz_inflating_past_the_limit_is_refused)
{
    size_t len = 0;
    char *body = harness_read_file(FIXTURES "ustar.tar.gz", &len);
    struct archive *archive = NULL;
    struct err err;
    err_init(&err);
    CHECK(archive_open((unsigned char *)body, len, 100, 4096, &archive, &err) != 0);
    CHECK_STR(err.code, "inflated-too-large");
    archive_free(archive);
    err_free(&err);
    free(body);
}

/* ------------------------------------------------------------ one entry at a time */

TEST(entries_that_lie_fail_to_extract)
{
    const char *text = "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"/x.dsf\"}}";
    struct zip_entry entries[] = {
        {.name = "good-stored.dsf", .data = text, .offset_override = -1},
        {.name = "good-deflated.dsf", .data = text, .method = 8, .offset_override = -1},
        {.name = "bad-crc.dsf", .data = text, .method = 8, .crc_xor = 1, .offset_override = -1},
        {.name = "short.dsf", .data = text, .method = 8, .size_delta = -5, .offset_override = -1},
        {.name = "long.dsf", .data = text, .method = 8, .size_delta = 5, .offset_override = -1},
        {.name = "stored-size.dsf", .data = text, .size_delta = 3, .offset_override = -1},
        {.name = "bzip2.dsf", .data = text, .method = 12, .offset_override = -1},
        {.name = "secret.dsf", .data = text, .encrypted = true, .offset_override = -1},
    };
    const char *codes[] = {NULL,
                           NULL,
                           "corrupt-entry",
                           "corrupt-entry",
                           "corrupt-entry",
                           "corrupt-entry",
                           "unsupported-compression",
                           "encrypted-entry"};
    size_t count = sizeof entries / sizeof entries[0];
    struct buffer zip = make_zip(entries, count);
    struct err err;
    struct archive *archive = open_buffer(&zip, 100, &err);
    CHECK_MSG(archive != NULL, "%s", err.detail);
    for (size_t i = 0; archive != NULL && i < count; i++) {
        unsigned char *data = NULL;
        size_t len = 0;
        err_clear(&err);
        int rc = archive_extract(archive, i, &data, &len, &err);
        if (codes[i] == NULL) {
            CHECK_MSG(rc == 0 && len == strlen(text) && memcmp(data, text, len) == 0, "%s: %s",
                      entries[i].name, err.detail);
        } else {
            CHECK_MSG(rc != 0, "%s extracted", entries[i].name);
            CHECK_STR(err.code, codes[i]);
        }
        free(data);
    }
    archive_free(archive);
    err_free(&err);
    free(zip.data);
}

/* ------------------------------------------------------------ names */

TEST(entry_names_become_content_paths_or_are_refused)
{
    static const struct {
        const char *name;
        size_t len;
        const char *path; /* NULL: refused with `code` */
        const char *code;
    } cases[] = {
        {"Content/data/Vendor/Fig.dsf", 0, "/data/Vendor/Fig.dsf", NULL},
        {"content/People/Genesis 9/x.duf", 0, "/People/Genesis 9/x.duf", NULL},
        {"data/Vendor/Fig.dsf", 0, "/data/Vendor/Fig.dsf", NULL},
        {"./Content/data/a.dsf", 0, "/data/a.dsf", NULL},
        {"data\\Vendor\\Fig.dsf", 0, "/data/Vendor/Fig.dsf", NULL},
        {"Content/Content/data/a.dsf", 0, "/Content/data/a.dsf", NULL},
        {"data//a/./b.dsf", 0, "/data/a/b.dsf", NULL},
        {"../escape.dsf", 0, NULL, "path-escape"},
        {"data/../../escape.dsf", 0, NULL, "path-escape"},
        {"Content\\..\\..\\escape.dsf", 0, NULL, "path-escape"},
        {"/etc/absolute.dsf", 0, NULL, "path-escape"},
        {"\\absolute.dsf", 0, NULL, "path-escape"},
        {"C:/Users/x.dsf", 0, NULL, "path-escape"},
        {"data/\xff\xfe.dsf", 0, NULL, "invalid-utf8"},
        {"data/\xc0\xaf.dsf", 0, NULL, "invalid-utf8"},
        {"data/a\0b.dsf", 12, NULL, "invalid-path"},
        {"data/tab\there.dsf", 0, NULL, "invalid-path"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char *path = NULL;
        struct err err;
        err_init(&err);
        size_t len = cases[i].len != 0 ? cases[i].len : strlen(cases[i].name);
        int rc = bundle_content_path(cases[i].name, len, &path, &err);
        if (cases[i].path != NULL) {
            CHECK_MSG(rc == 0 && path != NULL && strcmp(path, cases[i].path) == 0,
                      "case %zu: %s (%s)", i, path != NULL ? path : "refused", err.detail);
        } else {
            CHECK_MSG(rc != 0, "case %zu accepted as %s", i, path);
            CHECK_MSG(strcmp(err.code, cases[i].code) == 0, "case %zu: %s, expected %s", i,
                      err.code, cases[i].code);
            CHECK_STR(err.field, "name");
        }
        free(path);
        err_free(&err);
    }
}

/* ------------------------------------------------------------ bundles into a cache */

static struct cache *fixture_cache(void *context)
{
    return ((struct fixture *)context)->cache;
}

static const json_t *file_named(const json_t *answer, const char *name)
{
    size_t i;
    json_t *item;
    json_array_foreach(json_object_get(answer, "files"), i, item)
    {
        const char *n = json_string_value(json_object_get(item, "name"));
        if (n != NULL && strcmp(n, name) == 0)
            return item;
    }
    return NULL;
}

static const char *status_of(const json_t *answer, const char *name)
{
    const char *status = json_string_value(json_object_get(file_named(answer, name), "status"));
    return status != NULL ? status : "(absent)";
}

static const char *code_of(const json_t *answer, const char *name)
{
    const char *code = json_string_value(json_object_get(file_named(answer, name), "code"));
    return code != NULL ? code : "(none)";
}

TEST(a_bundle_stores_each_file_alone_and_reports_each)
{
    const char *fig = "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"/data/B/Fig.dsf\"},"
                      "\"node_library\":[{\"id\":\"Fig\",\"type\":\"figure\"}]}";
    const char *child = "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"/x\"},"
                        "\"node_library\":[{\"id\":\"Kid\",\"parent\":\"/data/B/Fig.dsf#Fig\"}]}";
    const char *bad = "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"/x\"},"
                      "\"node_library\":[{\"type\":\"bone\"}]}";
    struct zip_entry entries[] = {
        {.name = "Content/", .data = "", .offset_override = -1},
        {.name = "Content/data/B/Fig.dsf", .data = fig, .method = 8, .offset_override = -1},
        {.name = "Content/data/B/Kid.duf", .data = child, .offset_override = -1},
        {.name = "Content/data/B/Bad.dsf", .data = bad, .offset_override = -1},
        {.name = "Content/data/b/fig.DSF", .data = child, .offset_override = -1},
        {.name = "Content/../evil.dsf", .data = fig, .offset_override = -1},
        {.name = "Content/data/B/crc.dsf", .data = fig, .crc_xor = 7, .offset_override = -1},
        {.name = "Content/Runtime/skin.jpg", .data = "JFIF", .offset_override = -1},
    };
    struct buffer zip = make_zip(entries, sizeof entries / sizeof entries[0]);
    struct fixture f;
    fixture_open(&f);
    struct bundle_hooks hooks = {fixture_cache, NULL, NULL, &f};
    json_t *answer = NULL;
    struct err err;
    err_init(&err);
    CHECK_MSG(bundle_ingest(&f.limits, zip.data, zip.len, &hooks, &answer, &err) == 0, "%s",
              err.detail);
    CHECK_STR(json_string_value(json_object_get(answer, "format")), "zip");
    CHECK_INT(json_integer_value(json_object_get(answer, "entries")), 8);
    CHECK_INT(json_array_size(json_object_get(answer, "files")), 7); /* the folder is not listed */
    CHECK_STR(status_of(answer, "Content/data/B/Fig.dsf"), "created");
    CHECK_STR(status_of(answer, "Content/data/B/Kid.duf"), "created");
    CHECK_STR(status_of(answer, "Content/data/B/Bad.dsf"), "failed");
    CHECK_STR(code_of(answer, "Content/data/B/Bad.dsf"), "node-missing-id");
    CHECK_STR(status_of(answer, "Content/data/b/fig.DSF"), "skipped");
    CHECK_STR(code_of(answer, "Content/data/b/fig.DSF"), "duplicate-path");
    CHECK_STR(status_of(answer, "Content/../evil.dsf"), "failed");
    CHECK_STR(code_of(answer, "Content/../evil.dsf"), "path-escape");
    CHECK_STR(code_of(answer, "Content/data/B/crc.dsf"), "corrupt-entry");
    CHECK_STR(status_of(answer, "Content/Runtime/skin.jpg"), "skipped");
    CHECK_STR(code_of(answer, "Content/Runtime/skin.jpg"), "not-dson-extension");
    CHECK_INT(json_integer_value(json_object_get(answer, "created")), 2);
    CHECK_INT(json_integer_value(json_object_get(answer, "failed")), 3);
    CHECK_INT(json_integer_value(json_object_get(answer, "skipped")), 2);
    /* The kid's parent is in the same bundle, stored before it: resolved. */
    CHECK_INT(json_integer_value(
                  json_object_get(file_named(answer, "Content/data/B/Kid.duf"), "unresolved")),
              0);
    struct cache_file file = {0};
    CHECK(cache_get_file(f.cache, "/data/b/fig.dsf", &file, NULL) == 0);
    CHECK_INT(file.node_count, 1);
    cache_file_free(&file);
    CHECK(cache_get_file(f.cache, "/data/b/bad.dsf", &file, NULL) != 0);
    json_decref(answer);

    /* The same bundle again changes nothing and says so per file. */
    answer = NULL;
    CHECK(bundle_ingest(&f.limits, zip.data, zip.len, &hooks, &answer, &err) == 0);
    CHECK_STR(status_of(answer, "Content/data/B/Fig.dsf"), "unchanged");
    CHECK_INT(json_integer_value(json_object_get(answer, "unchanged")), 2);
    json_decref(answer);
    err_free(&err);
    fixture_close(&f);
    free(zip.data);
}

TEST(bundle_limits_refuse_the_whole_bundle_or_one_entry)
{
    const char *fig = "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"/x\"},"
                      "\"node_library\":[{\"id\":\"Fig\",\"type\":\"figure\"}]}";
    struct zip_entry entries[] = {
        {.name = "data/A.dsf", .data = fig, .offset_override = -1},
        {.name = "data/B.dsf", .data = fig, .offset_override = -1},
        {.name = "data/notes.txt",
         .data = "a long text that is not DSON and costs nothing",
         .offset_override = -1},
    };
    struct buffer zip = make_zip(entries, 3);
    size_t fig_len = strlen(fig);
    struct fixture f;
    fixture_open(&f);
    struct bundle_hooks hooks = {fixture_cache, NULL, NULL, &f};
    json_t *answer = NULL;
    struct err err;
    err_init(&err);
    /* Together past the limit: nothing is stored, though each would fit. */
    f.limits.bundle_inflated_bytes = 2 * fig_len - 1;
    CHECK(bundle_ingest(&f.limits, zip.data, zip.len, &hooks, &answer, &err) != 0);
    CHECK_STR(err.code, "bundle-too-large");
    struct cache_file file = {0};
    CHECK(cache_get_file(f.cache, "/data/a.dsf", &file, NULL) != 0);
    /* Only the DSON files count: the text file is not extracted. */
    f.limits.bundle_inflated_bytes = 2 * fig_len;
    err_clear(&err);
    CHECK_MSG(bundle_ingest(&f.limits, zip.data, zip.len, &hooks, &answer, &err) == 0, "%s",
              err.detail);
    CHECK_INT(json_integer_value(json_object_get(answer, "created")), 2);
    json_decref(answer);
    /* One entry past its own limit fails alone. */
    f.limits.bundle_entry_bytes = fig_len - 1;
    err_clear(&err);
    answer = NULL;
    CHECK(bundle_ingest(&f.limits, zip.data, zip.len, &hooks, &answer, &err) == 0);
    CHECK_STR(code_of(answer, "data/A.dsf"), "entry-too-large");
    json_decref(answer);
    /* Entries: the limit counts every entry. */
    f.limits.bundle_entries = 2;
    err_clear(&err);
    CHECK(bundle_ingest(&f.limits, zip.data, zip.len, &hooks, &answer, &err) != 0);
    CHECK_STR(err.code, "too-many-entries");
    err_free(&err);
    fixture_close(&f);
    free(zip.data);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "archive");
}
