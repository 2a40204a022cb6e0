/*
 * test_ingest_stream: the streaming ingest (ingest_stream, jstream,
 * dson_stream) against the whole-document path it replaced
 * (ingest_prepare_dom: decode_body, decode_json, dson_parse).
 *
 * Every real file the tests have, every fixture and the demo files are
 * ingested both ways, the stream also fed in pieces of 1, 7 and 4,093
 * bytes (the last with every node's texts spilled to a temporary file),
 * and everything the cache keeps is compared table by table. Then
 * what the stream skips is shown to be checked all the same: malformed
 * JSON, stray commas, duplicate keys, bad UTF-8 and the limits inside
 * geometry, and a gzip body cut off in the middle of it.
 */
#define _GNU_SOURCE
#include <dirent.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <zlib.h>

#include "cache.h"
#include "fixture.h"
#include "harness.h"
#include "ingest.h"

/* ---------------------------------------------------------------- helpers */

struct outcome {
    int rc;
    struct err err;
    struct ingest_prepared *prepared;
};

static void outcome_free(struct outcome *o)
{
    err_free(&o->err);
    ingest_prepared_free(o->prepared);
}

/* The stream, fed `piece` bytes at a time (0: all at once). */
static void run_stream(const struct limits *limits, const char *path, const unsigned char *body,
                       size_t len, size_t piece, struct outcome *o)
{
    struct ingest_stream *s = NULL;
    memset(o, 0, sizeof *o);
    err_init(&o->err);
    o->rc = ingest_stream_new(limits, path, &s, &o->err);
    if (o->rc != 0)
        return;
    if (piece == 0)
        piece = len > 0 ? len : 1;
    for (size_t at = 0; at < len && o->rc == 0; at += piece)
        o->rc = ingest_stream_feed(s, body + at, len - at < piece ? len - at : piece, &o->err);
    if (o->rc == 0)
        o->rc = ingest_stream_finish(s, &o->prepared, &o->err);
    ingest_stream_free(s);
}

static void run_dom(const struct limits *limits, const char *path, const unsigned char *body,
                    size_t len, struct outcome *o)
{
    memset(o, 0, sizeof *o);
    err_init(&o->err);
    o->rc = ingest_prepare_dom(limits, path, body, len, &o->prepared, &o->err);
}

static int compare_strings(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

/* Every row of every table of the cache at `db`, as one text; what differs
 * between two identical ingests (the time of the ingest) is left out. */
static char *dump_cache(const char *db)
{
    sqlite3 *conn = NULL;
    char *out = NULL;
    size_t out_len = 0;
    FILE *mem = open_memstream(&out, &out_len);
    if (mem == NULL || sqlite3_open_v2(db, &conn, SQLITE_OPEN_READONLY, NULL) != SQLITE_OK) {
        harness_fail(__FILE__, __LINE__, "cannot open %s", db);
        if (mem != NULL)
            fclose(mem);
        sqlite3_close(conn);
        free(out);
        return NULL;
    }
    sqlite3_stmt *tables = NULL;
    sqlite3_prepare_v2(conn,
                       "SELECT name FROM sqlite_master WHERE type = 'table' AND name NOT LIKE "
                       "'sqlite_%' ORDER BY name",
                       -1, &tables, NULL);
    while (sqlite3_step(tables) == SQLITE_ROW) {
        const char *table = (const char *)sqlite3_column_text(tables, 0);
        char sql[512];
        snprintf(sql, sizeof sql, "SELECT * FROM \"%s\"", table);
        sqlite3_stmt *rows = NULL;
        if (sqlite3_prepare_v2(conn, sql, -1, &rows, NULL) != SQLITE_OK)
            continue;
        fprintf(mem, "== %s\n", table);
        int columns = sqlite3_column_count(rows);
        /* Rows in a stable order whatever the table's key: sorted as text. */
        char **lines = NULL;
        size_t count = 0;
        while (sqlite3_step(rows) == SQLITE_ROW) {
            char *line = NULL;
            size_t line_len = 0;
            FILE *lm = open_memstream(&line, &line_len);
            for (int c = 0; c < columns; c++) {
                const char *name = sqlite3_column_name(rows, c);
                /* When it was stored, and the cache's random identity, are
                 * not what the paths stored. */
                if (strcmp(name, "ingested_at") == 0 || strstr(name, "mtime") != NULL ||
                    (strcmp(table, "changes") == 0 && strcmp(name, "at") == 0) ||
                    (strcmp(table, "cache_meta") == 0 && strcmp(name, "value") == 0))
                    continue;
                const unsigned char *v = sqlite3_column_text(rows, c);
                fprintf(lm, "%s=%s|", name, v != NULL ? (const char *)v : "NULL");
            }
            fclose(lm);
            lines = realloc(lines, (count + 1) * sizeof *lines);
            lines[count++] = line;
        }
        if (count > 0)
            qsort(lines, count, sizeof *lines, compare_strings);
        for (size_t i = 0; i < count; i++) {
            fprintf(mem, "%s\n", lines[i]);
            free(lines[i]);
        }
        free(lines);
        sqlite3_finalize(rows);
    }
    sqlite3_finalize(tables);
    sqlite3_close(conn);
    fclose(mem);
    return out;
}

/* Files (relative to `dir`) whose names end in .dsf or .duf, recursively. */
static void find_files(const char *dir, const char *rel, char ***list, size_t *count)
{
    char here[1024];
    snprintf(here, sizeof here, "%s%s%s", dir, rel[0] ? "/" : "", rel);
    DIR *d = opendir(here);
    if (d == NULL)
        return;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (e->d_name[0] == '.')
            continue;
        char child[1024], full[2048];
        snprintf(child, sizeof child, "%s%s%s", rel, rel[0] ? "/" : "", e->d_name);
        snprintf(full, sizeof full, "%s/%s", dir, child);
        struct stat st;
        if (stat(full, &st) != 0)
            continue;
        if (S_ISDIR(st.st_mode)) {
            find_files(dir, child, list, count);
            continue;
        }
        size_t n = strlen(child);
        if (n > 4 && (strcmp(child + n - 4, ".dsf") == 0 || strcmp(child + n - 4, ".duf") == 0)) {
            *list = realloc(*list, (*count + 1) * sizeof **list);
            (*list)[(*count)++] = strdup(full);
        }
    }
    closedir(d);
}

/* A content path for a host file: the file's own path, under /compare. */
static void content_path_for(const char *file, char *out, size_t size)
{
    snprintf(out, size, "/compare/%s", file[0] == '/' ? file + 1 : file);
    for (char *p = out; *p; p++)
        if (*p == '#' || *p == '?' || *p == '%')
            *p = '_';
}

/* ---------------------------------------------------------------- every real file */

TEST(every_file_is_kept_the_same_by_the_stream_and_the_old_path)
{
    char **files = NULL;
    size_t count = 0;
    find_files(harness_realdata_dir(), "", &files, &count);
    size_t real = count;
    find_files("tests/fixtures", "", &files, &count);
    find_files("deploy/demo", "", &files, &count);
    qsort(files, count, sizeof *files, compare_strings);
    /* Every file MANIFEST.tsv lists (one line each, after the header). */
    char manifest[1024];
    snprintf(manifest, sizeof manifest, "%s/MANIFEST.tsv", harness_realdata_dir());
    size_t manifest_len = 0, listed = 0;
    char *list = harness_read_file(manifest, &manifest_len);
    for (size_t i = 0; list != NULL && i < manifest_len; i++)
        listed += list[i] == '\n';
    free(list);
    CHECK_MSG(listed > 1 && real == listed - 1, "%zu real files under %s, MANIFEST.tsv lists %zu",
              real, harness_realdata_dir(), listed - 1);

    /* One cache per way of reading; the same files in the same order. */
    static const size_t pieces[] = {0, 1, 7, 4093};
    enum { WAYS = 1 + sizeof pieces / sizeof pieces[0] };
    struct fixture f[WAYS];
    for (int w = 0; w < WAYS; w++)
        fixture_open(&f[w]);
    /* The last way holds no node text in memory: every node's texts go
     * through the spill and back (spill.h). */
    f[WAYS - 1].limits.hold_bytes = 0;
    size_t stored = 0, refused = 0;
    for (size_t i = 0; i < count; i++) {
        size_t len = 0;
        char *body = harness_read_file(files[i], &len);
        CHECK_MSG(body != NULL, "cannot read %s", files[i]);
        if (body == NULL)
            continue;
        char path[1200];
        content_path_for(files[i], path, sizeof path);
        struct outcome o[WAYS];
        run_dom(&f[0].limits, path, (const unsigned char *)body, len, &o[0]);
        for (int w = 1; w < WAYS; w++)
            run_stream(&f[w].limits, path, (const unsigned char *)body, len, pieces[w - 1], &o[w]);
        for (int w = 1; w < WAYS; w++) {
            CHECK_MSG(o[w].rc == o[0].rc, "%s (pieces of %zu): rc %d, the old path %d (%s / %s)",
                      files[i], pieces[w - 1], o[w].rc, o[0].rc, o[w].err.code, o[0].err.code);
            if (o[0].rc != 0 && o[w].rc != 0) {
                CHECK_MSG(strcmp(o[w].err.code, o[0].err.code) == 0 &&
                              strcmp(o[w].err.field, o[0].err.field) == 0,
                          "%s: refused as %s at %s, the old path %s at %s", files[i], o[w].err.code,
                          o[w].err.field, o[0].err.code, o[0].err.field);
            }
        }
        if (o[0].rc == 0) {
            stored++;
            for (int w = 0; w < WAYS; w++) {
                if (o[w].rc != 0)
                    continue;
                json_t *answer = NULL;
                enum cache_store_status status;
                struct err err;
                err_init(&err);
                CHECK_MSG(ingest_commit(f[w].cache, o[w].prepared, NULL, &answer, &status, &err) ==
                              0,
                          "%s: commit: %s", files[i], err.detail);
                json_decref(answer);
                err_free(&err);
            }
        } else {
            refused++;
        }
        for (int w = 0; w < WAYS; w++)
            outcome_free(&o[w]);
        free(body);
    }
    printf("# %zu files (%zu real): %zu stored, %zu refused by both paths\n", count, real, stored,
           refused);
    CHECK(stored >= real);

    char db[128];
    snprintf(db, sizeof db, "%s", f[0].db);
    char *reference = dump_cache(db);
    CHECK(reference != NULL && strlen(reference) > 100000);
    for (int w = 1; w < WAYS; w++) {
        snprintf(db, sizeof db, "%s", f[w].db);
        char *dump = dump_cache(db);
        bool same = dump != NULL && reference != NULL && strcmp(dump, reference) == 0;
        if (!same && dump != NULL && reference != NULL) {
            size_t at = 0;
            while (dump[at] == reference[at])
                at++;
            size_t from = at > 200 ? at - 200 : 0;
            /* Both dumps stay behind for a diff. */
            FILE *o1 = fopen("build/tests/ingest_stream_old.txt", "w");
            FILE *o2 = fopen("build/tests/ingest_stream_new.txt", "w");
            if (o1 != NULL)
                fputs(reference, o1);
            if (o2 != NULL)
                fputs(dump, o2);
            if (o1 != NULL)
                fclose(o1);
            if (o2 != NULL)
                fclose(o2);
            harness_fail(__FILE__, __LINE__,
                         "the cache differs (pieces of %zu) at byte %zu:\n  stream: %.400s\n  "
                         "old:    %.400s",
                         pieces[w - 1], at, dump + from, reference + from);
        }
        free(dump);
    }
    free(reference);
    for (int w = 0; w < WAYS; w++)
        fixture_close(&f[w]);
    for (size_t i = 0; i < count; i++)
        free(files[i]);
    free(files);
}

/* ---------------------------------------------------------------- skipped, yet checked */

/* A figure whose geometry (skipped by the stream) is `geometry`. */
static char *figure_with_geometry(const char *geometry)
{
    char *text = NULL;
    if (asprintf(&text,
                 "{\"file_version\": \"0.6.0.0\",\n"
                 " \"asset_info\": {\"id\": \"/data/t/G.dsf\", \"type\": \"figure\"},\n"
                 " \"geometry_library\": [%s],\n"
                 " \"node_library\": [{\"id\": \"G\", \"type\": \"figure\"},\n"
                 "   {\"id\": \"hip\", \"type\": \"bone\", \"parent\": \"#G\"}]}\n",
                 geometry) < 0)
        return NULL;
    return text;
}

/* Both ways; the stream's answer (rc, code, offset) must be the old one. */
static void both(const char *text, const char *code, long long offset)
{
    struct limits limits = LIMITS_DEFAULT;
    struct outcome a, b, c;
    size_t len = strlen(text);
    run_dom(&limits, "/data/t/G.dsf", (const unsigned char *)text, len, &a);
    run_stream(&limits, "/data/t/G.dsf", (const unsigned char *)text, len, 0, &b);
    run_stream(&limits, "/data/t/G.dsf", (const unsigned char *)text, len, 3, &c);
    if (code == NULL) {
        CHECK_MSG(a.rc == 0 && b.rc == 0 && c.rc == 0, "refused: %s / %s / %s (%s)", a.err.code,
                  b.err.code, c.err.code, b.err.detail);
    } else {
        CHECK_MSG(b.rc != 0 && strcmp(b.err.code, code) == 0, "stream: %s, expected %s (%s)",
                  b.rc == 0 ? "accepted" : b.err.code, code, text);
        CHECK_MSG(c.rc != 0 && strcmp(c.err.code, code) == 0, "stream in pieces: %s, expected %s",
                  c.rc == 0 ? "accepted" : c.err.code, code);
        CHECK_MSG(a.rc != 0 && strcmp(a.err.code, code) == 0, "old path: %s, expected %s",
                  a.rc == 0 ? "accepted" : a.err.code, code);
        if (offset >= 0) {
            CHECK_INT(b.err.offset, offset);
            CHECK_INT(c.err.offset, offset);
        }
        CHECK(b.err.offset == c.err.offset);
    }
    outcome_free(&a);
    outcome_free(&b);
    outcome_free(&c);
}

/* Where `needle` is in `text`. */
static long long at_of(const char *text, const char *needle)
{
    const char *p = strstr(text, needle);
    return p != NULL ? (long long)(p - text) : -1;
}

TEST(malformed_json_inside_geometry_is_refused_with_its_offset)
{
    static const char *const bad[] = {
        "{\"vertices\": {\"count\": 2, \"values\": [[1, 2, 3], [4, 5, @]]}}",
        "{\"vertices\": {\"count\": 2, \"values\": [[1, 2, 3], [4, 5, 01]]}}",
        "{\"vertices\": {\"count\": 2, \"values\": [[1, 2, 3], [4, 5, 1.e3]]}}",
        "{\"vertices\": {\"count\": 2, \"values\": [[1, 2, 3] [4, 5, 6]]}}",
        "{\"vertices\": {\"count\": 2, \"values\": [[1, 2, 3], [4, 5, tru]]}}",
        "{\"id\": \"geo\\x\", \"vertices\": []}",
        "{\"id\": \"geo\\ud800\", \"vertices\": []}",
        "{\"vertices\": {\"count\": 1, \"values\": [[1e999, 0, 0]]}}",
        "{\"vertices\": {\"count\": 1, \"values\": [[99999999999999999999, 0, 0]]}}",
    };
    /* Where each goes wrong: the token the stream stops at. */
    static const char *const where[] = {"@",   "01",        "1.e3",  "[4",   "tru",
                                        "\\x", "\\ud800\"", "1e999", "99999"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        char *text = figure_with_geometry(bad[i]);
        long long at = at_of(text, where[i]);
        /* The escapes are refused at the byte after the backslash or the
         * last hex digit; the others at the token's first byte. */
        if (i == 5)
            at += 1;
        else if (i == 6)
            at += 6; /* the byte after the lone high surrogate */
        both(text, "invalid-json", at);
        free(text);
    }
}

TEST(stray_commas_inside_geometry_are_tolerated_as_before)
{
    char *text = figure_with_geometry(
        "{\"vertices\": {\"count\": 2, \"values\": [[1, 2, 3,], [4, 5, 6],],}, \"x\": {},}");
    both(text, NULL, -1);
    free(text);
    /* Two commas are no stray comma. */
    text = figure_with_geometry("{\"vertices\": {\"values\": [[1, 2, 3,,]]}}");
    both(text, "invalid-json", at_of(text, ",,") + 1);
    free(text);
}

TEST(duplicate_keys_and_bad_utf8_inside_geometry_are_refused)
{
    char *text = figure_with_geometry("{\"vertices\": {\"count\": 1, \"count\": 2}}");
    both(text, "invalid-json", at_of(text, "\"count\": 2"));
    free(text);
    /* The same key written two ways is one key. */
    text = figure_with_geometry("{\"vertices\": {\"count\": 1, \"co\\u0075nt\": 2}}");
    both(text, "invalid-json", at_of(text, "\"co\\u"));
    free(text);
    /* Many keys, then a duplicate: found through the hash index. */
    char many[8192] = "{";
    for (int k = 0; k < 300; k++)
        snprintf(many + strlen(many), sizeof many - strlen(many), "\"k%d\": %d, ", k, k);
    strcat(many, "\"k17\": 0}");
    text = figure_with_geometry(many);
    both(text, "invalid-json", at_of(text, "\"k17\": 0"));
    free(text);
    text = figure_with_geometry("{\"id\": \"g\xc3\x28\"}");
    both(text, "invalid-json", at_of(text, "\x28\"}"));
    free(text);
    text = figure_with_geometry("{\"id\": \"g\xed\xa0\x80\"}"); /* an encoded surrogate */
    both(text, "invalid-json", at_of(text, "\xa0"));
    free(text);
    text = figure_with_geometry("{\"id\": \"tab\there\"}");
    both(text, "invalid-json", at_of(text, "\there"));
    free(text);
}

TEST(the_value_and_depth_limits_count_skipped_values)
{
    struct limits limits = LIMITS_DEFAULT;
    char *text = figure_with_geometry("{\"vertices\": [[[[[[1]]]]]]}");
    limits.json_depth = 6;
    struct outcome a, b;
    run_dom(&limits, NULL, (const unsigned char *)text, strlen(text), &a);
    run_stream(&limits, NULL, (const unsigned char *)text, strlen(text), 5, &b);
    CHECK_STR(b.err.code, "json-too-deep");
    CHECK_STR(a.err.code, "json-too-deep");
    CHECK_INT(b.err.offset, a.err.offset);
    outcome_free(&a);
    outcome_free(&b);

    /* The same count as decode_json's, so the same value is the one past it. */
    limits = (struct limits)LIMITS_DEFAULT;
    limits.json_values = 12;
    run_dom(&limits, NULL, (const unsigned char *)text, strlen(text), &a);
    run_stream(&limits, NULL, (const unsigned char *)text, strlen(text), 2, &b);
    CHECK_STR(b.err.code, "too-many-json-values");
    CHECK_STR(a.err.code, "too-many-json-values");
    CHECK_INT(b.err.offset, a.err.offset);
    outcome_free(&a);
    outcome_free(&b);
    free(text);
}

TEST(a_limit_after_a_syntax_error_is_the_answer_as_before)
{
    /* decode_json measures the whole text before it parses: a text that is
     * malformed early and too deep (or too big) later is refused for the
     * limit. The stream goes on with the same flat scan after the error. */
    static const char *const geometries[] = {
        "{\"bad\": @, \"v\": [[[[[[[[1]]]]]]]]}",
        "{\"bad\": \"\\x\", \"v\": [[[[[[[[1]]]]]]]]}",
        "{\"bad\": 01, \"v\": [[[[[[[[1]]]]]]]]}",
        "{\"bad\": 1, \"bad\": [[[[[[[[1]]]]]]]]}",
        "{\"bad\": \"\xff\\\"]]]]\", \"v\": [[[[[[[[1]]]]]]]]}",
    };
    for (size_t i = 0; i < sizeof geometries / sizeof geometries[0]; i++) {
        char *text = figure_with_geometry(geometries[i]);
        for (int limit = 0; limit < 2; limit++) {
            struct limits limits = LIMITS_DEFAULT;
            if (limit == 0)
                limits.json_depth = 6;
            else
                limits.json_values = 14;
            struct outcome a, b;
            run_dom(&limits, NULL, (const unsigned char *)text, strlen(text), &a);
            run_stream(&limits, NULL, (const unsigned char *)text, strlen(text), 3, &b);
            CHECK_MSG(a.rc != 0 && b.rc != 0 && strcmp(a.err.code, b.err.code) == 0 &&
                          a.err.offset == b.err.offset,
                      "case %zu/%d: the old path %s at %lld, the stream %s at %lld", i, limit,
                      a.err.code, a.err.offset, b.err.code, b.err.offset);
            CHECK_STR(b.err.code, limit == 0 ? "json-too-deep" : "too-many-json-values");
            outcome_free(&a);
            outcome_free(&b);
        }
        free(text);
    }
}

TEST(parse_bytes_bounds_each_kept_object_not_the_skipped_geometry)
{
    /* 20,000 vertices (about 600 kB of jansson tree in the old path) under a
     * parse budget of 64 kB: the stream never builds them. */
    size_t cap = 20000 * 24 + 256;
    char *geometry = malloc(cap);
    strcpy(geometry, "{\"vertices\": {\"values\": [");
    for (int v = 0; v < 20000; v++)
        snprintf(geometry + strlen(geometry), cap - strlen(geometry), "%s[%d.5, 1.25, -3]",
                 v ? ", " : "", v);
    strcat(geometry, "]}}");
    char *text = figure_with_geometry(geometry);
    struct limits limits = LIMITS_DEFAULT;
    limits.parse_bytes = 64 << 10;
    struct outcome a, b;
    run_dom(&limits, NULL, (const unsigned char *)text, strlen(text), &a);
    run_stream(&limits, NULL, (const unsigned char *)text, strlen(text), 0, &b);
    CHECK_STR(a.err.code, "parse-too-large");
    CHECK_MSG(b.rc == 0, "the stream refused it: %s", b.err.detail);
    outcome_free(&a);
    outcome_free(&b);

    /* A kept node past the budget is refused, naming the limit. */
    size_t node_cap = 200000;
    char *node = malloc(node_cap);
    strcpy(node, "{\"file_version\": \"0.6.0.0\", \"asset_info\": {}, \"node_library\": [{\"id\": "
                 "\"a\", \"extra\": [");
    for (int k = 0; k < 10000; k++)
        strcat(node, k ? ",{}" : "{}");
    strcat(node, "]}]}");
    run_stream(&limits, "/data/t/N.dsf", (const unsigned char *)node, strlen(node), 100, &b);
    CHECK_STR(b.err.code, "parse-too-large");
    CHECK(b.err.kind == ERR_TOO_LARGE);
    outcome_free(&b);
    free(node);
    free(text);
    free(geometry);
}

static unsigned char *gzip_bytes(const char *text, size_t len, size_t *out_len)
{
    z_stream zs;
    memset(&zs, 0, sizeof zs);
    deflateInit2(&zs, 6, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY);
    size_t cap = deflateBound(&zs, len);
    unsigned char *out = malloc(cap);
    zs.next_in = (unsigned char *)text;
    zs.avail_in = (uInt)len;
    zs.next_out = out;
    zs.avail_out = (uInt)cap;
    deflate(&zs, Z_FINISH);
    *out_len = cap - zs.avail_out;
    deflateEnd(&zs);
    return out;
}

TEST(gzip_cut_off_in_the_middle_of_geometry_changes_nothing)
{
    size_t cap = 60000 * 30 + 256;
    char *geometry = malloc(cap);
    strcpy(geometry, "{\"vertices\": {\"values\": [");
    unsigned seed = 7;
    for (int v = 0; v < 60000; v++) {
        seed = seed * 1103515245u + 12345u;
        snprintf(geometry + strlen(geometry), cap - strlen(geometry), "%s[%u.%u, 1, -3]",
                 v ? ", " : "", seed % 1000, seed % 97);
    }
    strcat(geometry, "]}}");
    char *text = figure_with_geometry(geometry);
    size_t gz_len = 0;
    unsigned char *gz = gzip_bytes(text, strlen(text), &gz_len);
    CHECK(gz_len > 10000);

    struct fixture f;
    fixture_open(&f);
    struct outcome o;
    for (size_t cut = gz_len / 4; cut < gz_len; cut += gz_len / 4) {
        run_stream(&f.limits, "/data/t/G.dsf", gz, cut, 1000, &o);
        CHECK_MSG(o.rc != 0 && strcmp(o.err.code, "truncated-body") == 0, "cut at %zu of %zu: %s",
                  cut, gz_len, o.rc == 0 ? "accepted" : o.err.code);
        CHECK_INT(o.err.offset, cut);
        outcome_free(&o);
        /* Through ingest_upload: refused, and the cache holds nothing. */
        json_t *answer = NULL;
        enum cache_store_status status;
        struct err err;
        err_init(&err);
        CHECK(ingest_upload(f.cache, &f.limits, "/data/t/G.dsf", gz, cut, &answer, &status, &err) !=
              0);
        CHECK_STR(err.code, "truncated-body");
        err_free(&err);
        struct cache_file file = {0};
        CHECK(cache_get_file(f.cache, "/data/t/g.dsf", &file, NULL) != 0);
        cache_file_free(&file);
    }
    /* Whole, it is stored. */
    run_stream(&f.limits, "/data/t/G.dsf", gz, gz_len, 1000, &o);
    CHECK_MSG(o.rc == 0, "the whole body: %s", o.err.detail);
    outcome_free(&o);
    /* Past the inflated limit while streaming: 413, at an input byte. */
    f.limits.inflated_bytes = 100000;
    run_stream(&f.limits, "/data/t/G.dsf", gz, gz_len, 1000, &o);
    CHECK_STR(o.err.code, "inflated-too-large");
    CHECK(o.err.offset > 0 && o.err.offset < (long long)gz_len);
    outcome_free(&o);
    fixture_close(&f);
    free(gz);
    free(text);
    free(geometry);
}

TEST(morph_deltas_and_skin_joints_are_counted_while_skipped)
{
    const char *text =
        "{\"file_version\": \"0.6.0.0\", \"asset_info\": {\"id\": \"/data/t/M.dsf\"},\n"
        " \"modifier_library\": [\n"
        "  {\"id\": \"a\", \"channel\": {\"id\": \"value\", \"value\": 0.5},\n"
        "   \"morph\": {\"vertex_count\": 9, \"deltas\": {\"count\": 5, \"values\": "
        "[[0,1,2,3]]}}},\n"
        "  {\"id\": \"b\", \"morph\": {\"deltas\": {\"values\": "
        "[[0,1,2,3],[1,1,2,3],[2,1,2,3],]}}},\n"
        "  {\"id\": \"c\", \"skin\": {\"joints\": [{\"id\": \"j1\"}, {\"id\": \"j2\"}]}},\n"
        "  {\"id\": \"d\", \"morph\": {\"deltas\": {\"count\": 2.5, \"values\": {\"a\": 1}}},\n"
        "   \"skin\": {\"joints\": {\"x\": []}}, \"formulas\": []},\n"
        "  {\"id\": \"e\", \"morph\": [], \"skin\": 3}\n"
        " ]}";
    struct fixture a, b;
    fixture_open(&a);
    fixture_open(&b);
    struct outcome old, now;
    run_dom(&a.limits, NULL, (const unsigned char *)text, strlen(text), &old);
    run_stream(&b.limits, NULL, (const unsigned char *)text, strlen(text), 5, &now);
    CHECK_MSG(old.rc == 0 && now.rc == 0, "%s / %s", old.err.detail, now.err.detail);
    json_t *answer = NULL;
    enum cache_store_status status;
    if (old.rc == 0 && now.rc == 0) {
        CHECK(ingest_commit(a.cache, old.prepared, NULL, &answer, &status, NULL) == 0);
        json_decref(answer);
        CHECK(ingest_commit(b.cache, now.prepared, NULL, &answer, &status, NULL) == 0);
        json_decref(answer);
        char db[128];
        snprintf(db, sizeof db, "%s", a.db);
        char *x = dump_cache(db);
        snprintf(db, sizeof db, "%s", b.db);
        char *y = dump_cache(db);
        CHECK(x != NULL && y != NULL && strcmp(x, y) == 0);
        /* The counts themselves: 5 (count), 3 (values), 2 joints, then 0s. */
        CHECK(x != NULL && strstr(x, "delta_count=5|") != NULL);
        CHECK(x != NULL && strstr(x, "delta_count=3|") != NULL);
        CHECK(x != NULL && strstr(x, "skin_count=2|") != NULL);
        free(x);
        free(y);
    }
    outcome_free(&old);
    outcome_free(&now);
    fixture_close(&a);
    fixture_close(&b);
}

TEST(dson_errors_keep_the_old_order_whatever_the_member_order)
{
    /* A bad node before the missing file_version: not-dson, as before. */
    both("{\"asset_info\": {}, \"node_library\": [{\"name\": \"no id\"}]}", "not-dson", -1);
    /* A bad node and a bad scene: the scene's error comes first in dson_parse. */
    both("{\"file_version\": \"0.6\", \"asset_info\": {}, \"node_library\": [{\"name\": \"x\"}], "
         "\"scene\": {\"animations\": 5}}",
         "invalid-field-type", -1);
    both("{\"file_version\": \"0.6\", \"asset_info\": {}, \"node_library\": [{\"name\": \"x\"}]}",
         "node-missing-id", -1);
    both("{\"file_version\": \"0.6\", \"asset_info\": {}, \"node_library\": [{\"id\": \"x\"}, "
         "{\"id\": \"x\"}]}",
         "duplicate-node-id", -1);
    both("{\"file_version\": \"0.6\", \"asset_info\": {}, \"node_library\": 7}",
         "invalid-field-type", -1);
    both("{\"file_version\": 1, \"asset_info\": {}, \"uv_set_library\": []}", "invalid-field-type",
         -1);
    both("{\"file_version\": \"1\", \"asset_info\": {}, \"uv_set_library\": []}", NULL, -1);
    both("{\"file_version\": \"1\", \"asset_info\": {}, \"extra\": []}", "not-dson", -1);
    both("[1, 2]", "not-dson", -1);
    both("\xef\xbb\xbf{\"file_version\": \"1\", \"asset_info\": {}, \"scene\": null}", NULL, -1);
    both("\xef\xbb\xbf{\"file_version\": \"1\", \"asset_info\": {}, \"scene\": @}", "invalid-json",
         49);
    both("   \n  ", "empty-body", -1);
    /* A BOM and nothing after it (the sanitized build once found memcpy to
     * a buffer not yet made here). */
    both("\xef\xbb\xbf", "empty-body", -1);
    both("{\"a\": \"\xff\xfe\"}", "invalid-json", 7);
    both("\xff\xfe{}", "unsupported-encoding", 0);
}

TEST(too_many_nodes_is_answered_before_a_bad_entry_past_the_limit)
{
    struct limits limits = LIMITS_DEFAULT;
    limits.nodes_per_file = 2;
    const char *text = "{\"file_version\": \"0.6\", \"asset_info\": {}, \"node_library\": "
                       "[{\"id\": \"a\"}, {\"name\": \"no id\"}, {\"id\": \"c\"}]}";
    struct outcome a, b;
    run_dom(&limits, "/data/t/N.dsf", (const unsigned char *)text, strlen(text), &a);
    run_stream(&limits, "/data/t/N.dsf", (const unsigned char *)text, strlen(text), 0, &b);
    CHECK_STR(a.err.code, "too-many-nodes");
    CHECK_STR(b.err.code, "too-many-nodes");
    CHECK_STR(b.err.detail, a.err.detail);
    outcome_free(&a);
    outcome_free(&b);
}

static int notices;
static void count_notice(void *context, const char *key, const char *const *touched, size_t count)
{
    (void)context, (void)key, (void)touched, (void)count;
    notices++;
}

/* A figure of `bones` bones, each with three rotation channels. */
static char *bones_figure(int bones)
{
    size_t cap = 256 + (size_t)bones * 400, used = 0;
    char *text = malloc(cap);
    if (text == NULL)
        return NULL;
    used += (size_t)snprintf(text + used, cap - used,
                             "{\"file_version\": \"0.6.0.0\", \"asset_info\": {\"id\": "
                             "\"/data/Spill/Figure.dsf\"}, \"node_library\": [{\"id\": "
                             "\"Figure\", \"type\": \"figure\"}");
    for (int b = 0; b < bones; b++)
        used +=
            (size_t)snprintf(text + used, cap - used,
                             ", {\"id\": \"bone%d\", \"type\": \"bone\", \"parent\": \"#%s\", "
                             "\"label\": \"Bone %d\", \"presentation\": {\"type\": \"b%d\"}, "
                             "\"rotation\": [{\"id\": \"x\", \"value\": %d.25}, {\"id\": \"y\"}, "
                             "{\"id\": \"z\", \"value\": -1e-3, \"label\": \"Z \\u00e9\"}]}",
                             b, b == 0 ? "Figure" : "bone0", b, b, b);
    snprintf(text + used, cap - used, "]}");
    return text;
}

/* Ingests `text`; *spilled = how many of its nodes had their texts spilled. */
static void ingest_with(struct fixture *f, const char *text, size_t *spilled)
{
    struct outcome o;
    *spilled = 0;
    run_stream(&f->limits, NULL, (const unsigned char *)text, strlen(text), 0, &o);
    CHECK_MSG(o.rc == 0, "prepare: %s", o.err.detail);
    if (o.rc == 0) {
        const struct dson_file *doc = ingest_prepared_doc(o.prepared);
        for (size_t i = 0; i < doc->node_count; i++)
            *spilled += doc->nodes[i].spilled_len > 0;
        json_t *answer = NULL;
        enum cache_store_status status;
        struct err err;
        err_init(&err);
        CHECK_MSG(ingest_commit(f->cache, o.prepared, NULL, &answer, &status, &err) == 0,
                  "commit: %s", err.detail);
        json_decref(answer);
        err_free(&err);
    }
    outcome_free(&o);
}

/* Past hold_bytes the nodes' texts wait in a temporary file; where none can
 * be made they stay in memory: the cache is the same either way. */
TEST(node_texts_past_the_hold_budget_are_spilled_and_stored_the_same)
{
    char *text = bones_figure(2000);
    CHECK(text != NULL && strlen(text) > 300000);
    struct fixture held, spilled, unspillable;
    fixture_open(&held);
    fixture_open(&spilled);
    fixture_open(&unspillable);
    spilled.limits.hold_bytes = 4096;
    unspillable.limits.hold_bytes = 0;
    size_t count[3];
    ingest_with(&held, text, &count[0]);
    ingest_with(&spilled, text, &count[1]);
    const char *tmpdir = getenv("TMPDIR");
    char *saved = tmpdir != NULL ? strdup(tmpdir) : NULL;
    setenv("TMPDIR", "/nonexistent/dsond-spill-test", 1);
    ingest_with(&unspillable, text, &count[2]);
    CHECK_INT(count[0], 0);
    CHECK(count[1] > 1900 && count[1] < 2001);
    CHECK_INT(count[2], 0);
    if (saved != NULL)
        setenv("TMPDIR", saved, 1);
    else
        unsetenv("TMPDIR");
    free(saved);
    char db[128];
    snprintf(db, sizeof db, "%s/db.sqlite", held.dir);
    char *reference = dump_cache(db);
    snprintf(db, sizeof db, "%s/db.sqlite", spilled.dir);
    char *dump = dump_cache(db);
    snprintf(db, sizeof db, "%s/db.sqlite", unspillable.dir);
    char *dump2 = dump_cache(db);
    CHECK(reference != NULL && strstr(reference, "Z \xc3\xa9") != NULL);
    CHECK(reference != NULL && dump != NULL && strcmp(reference, dump) == 0);
    CHECK(reference != NULL && dump2 != NULL && strcmp(reference, dump2) == 0);
    free(reference);
    free(dump);
    free(dump2);
    fixture_close(&held);
    fixture_close(&spilled);
    fixture_close(&unspillable);
    free(text);
}

TEST(a_batch_keeps_each_file_all_or_nothing)
{
    /* Scans store the files that are ready in one transaction; a file
     * refused inside it changes nothing, the others are stored, and the
     * listener hears of them once the batch commits. */
    struct fixture f;
    fixture_open(&f);
    cache_set_write_listener(f.cache, count_notice, NULL);
    /* A store the database itself refuses halfway (after the file row,
     * at its node): what a full disk would do. */
    char db[128];
    snprintf(db, sizeof db, "%s", f.db);
    sqlite3 *conn = NULL;
    CHECK(sqlite3_open(db, &conn) == SQLITE_OK &&
          sqlite3_exec(conn,
                       "CREATE TRIGGER refuse_b BEFORE INSERT ON nodes WHEN NEW.node_id = 'b' "
                       "BEGIN SELECT RAISE(ABORT, 'refused'); END;",
                       NULL, NULL, NULL) == SQLITE_OK);
    sqlite3_close(conn);
    static const char *const bodies[] = {
        "{\"file_version\": \"1\", \"asset_info\": {}, \"node_library\": [{\"id\": \"a\"}]}",
        "{\"file_version\": \"1\", \"asset_info\": {}, \"node_library\": [{\"id\": \"b\"}]}",
        "{\"file_version\": \"1\", \"asset_info\": {}, \"node_library\": [{\"id\": \"c\"}]}",
    };
    static const char *const paths[] = {"/data/b/A.dsf", "/data/b/B.dsf", "/data/b/C.dsf"};
    CHECK_INT(cache_batch_begin(f.cache, NULL), 0);
    CHECK(cache_batch_begin(f.cache, NULL) != 0);
    for (int i = 0; i < 3; i++) {
        struct outcome o;
        run_stream(&f.limits, paths[i], (const unsigned char *)bodies[i], strlen(bodies[i]), 0, &o);
        json_t *answer = NULL;
        enum cache_store_status status;
        struct err err;
        err_init(&err);
        CHECK(o.rc == 0);
        int stored =
            o.rc == 0 ? ingest_commit(f.cache, o.prepared, NULL, &answer, &status, &err) : -1;
        CHECK_MSG(i == 1 ? stored != 0 : stored == 0, "file %d: %d %s", i, stored, err.detail);
        json_decref(answer);
        err_free(&err);
        outcome_free(&o);
    }
    CHECK_INT(notices, 0);
    CHECK_INT(cache_batch_end(f.cache, NULL), 0);
    CHECK_INT(notices, 2);
    struct cache_file file = {0};
    CHECK(cache_get_file(f.cache, "/data/b/a.dsf", &file, NULL) == 0);
    cache_file_free(&file);
    CHECK(cache_get_file(f.cache, "/data/b/b.dsf", &file, NULL) != 0);
    cache_file_free(&file);
    CHECK(cache_get_file(f.cache, "/data/b/c.dsf", &file, NULL) == 0);
    cache_file_free(&file);
    CHECK_INT(cache_batch_end(f.cache, NULL), 0);
    fixture_close(&f);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "ingest_stream");
}
