/*
 * fixture: temporary caches for core-level tests.
 */
#define _GNU_SOURCE
#include "fixture.h"

#include <math.h>
#include <sqlite3.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "harness.h"
#include "ingest.h"
#include "query.h"
#include "schema_sql.h"

/* A new folder under `parent` into f->dir, f->db at `name` in it. */
static int make_folder(struct fixture *f, const char *parent, const char *name)
{
    memset(f, 0, sizeof *f);
    f->limits = LIMITS_DEFAULT;
    snprintf(f->dir, sizeof f->dir, "%s/dsond-test-XXXXXX", parent);
    if (mkdtemp(f->dir) == NULL) {
        harness_fail(__FILE__, __LINE__, "mkdtemp %s", f->dir);
        f->dir[0] = '\0';
        return -1;
    }
    snprintf(f->db, sizeof f->db, "%s/%s", f->dir, name);
    return 0;
}

int fixture_open(struct fixture *f)
{
    return fixture_open_at(f, "db.sqlite");
}

int fixture_open_at(struct fixture *f, const char *name)
{
    if (make_folder(f, "/tmp", name) != 0)
        return -1;
    return fixture_reopen(f);
}

int fixture_open_in_memory(struct fixture *f, const char *name)
{
    if (make_folder(f, access("/dev/shm", W_OK) == 0 ? "/dev/shm" : "/tmp", name) != 0)
        return -1;
    return fixture_reopen(f);
}

int fixture_create_at_schema(struct fixture *f, int version)
{
    if (make_folder(f, "/tmp", "db.sqlite") != 0)
        return -1;
    if (version < 1 || version >= schema_migration_count) {
        harness_fail(__FILE__, __LINE__, "no schema %d before the current %d", version,
                     schema_migration_count);
        return -1;
    }
    sqlite3 *db = NULL;
    int rc = sqlite3_open(f->db, &db) == SQLITE_OK ? 0 : -1;
    /* As cache_open applies them: each migration's SQL, then its number. */
    for (int i = 0; rc == 0 && i < version; i++)
        if (sqlite3_exec(db, schema_migrations[i].sql, NULL, NULL, NULL) != SQLITE_OK) {
            harness_fail(__FILE__, __LINE__, "%s: %s", schema_migrations[i].name,
                         sqlite3_errmsg(db));
            rc = -1;
        }
    char pragma[48];
    snprintf(pragma, sizeof pragma, "PRAGMA user_version = %d", version);
    if (rc == 0 && sqlite3_exec(db, pragma, NULL, NULL, NULL) != SQLITE_OK) {
        harness_fail(__FILE__, __LINE__, "%s: %s", pragma, sqlite3_errmsg(db));
        rc = -1;
    }
    sqlite3_close(db);
    return rc;
}

int fixture_reopen(struct fixture *f)
{
    struct err err;
    err_init(&err);
    int rc = cache_open(f->db, &f->cache, &err);
    if (rc != 0)
        harness_fail(__FILE__, __LINE__, "cache_open(%s): %s %s", f->db, err.code, err.detail);
    err_free(&err);
    return rc;
}

void fixture_close(struct fixture *f)
{
    char command[128];
    cache_close(f->cache);
    f->cache = NULL;
    snprintf(command, sizeof command, "rm -rf %s", f->dir);
    if (system(command) != 0)
        harness_fail(__FILE__, __LINE__, "cannot remove %s", f->dir);
}

int fixture_ingest(struct fixture *f, const char *path, const char *data, size_t len,
                   json_t **answer_out)
{
    struct err err;
    json_t *answer = NULL;
    enum cache_store_status status;
    err_init(&err);
    int rc = ingest_upload(f->cache, &f->limits, path, (const unsigned char *)data, len, &answer,
                           &status, &err);
    if (rc != 0)
        harness_fail(__FILE__, __LINE__, "ingest %s: %s %s", path, err.code, err.detail);
    if (answer_out != NULL)
        *answer_out = answer;
    else
        json_decref(answer);
    err_free(&err);
    return rc;
}

int fixture_ingest_text(struct fixture *f, const char *path, const char *text)
{
    return fixture_ingest(f, path, text, strlen(text), NULL);
}

int fixture_ingest_quoted(struct fixture *f, const char *path, const char *text)
{
    char *doc = fixture_quotes(text);
    int rc = fixture_ingest_text(f, path, doc);
    free(doc);
    return rc;
}

int fixture_ingest_file(struct fixture *f, const char *path, const char *file)
{
    size_t len = 0;
    char *data = harness_read_file(file, &len);
    if (data == NULL) {
        harness_fail(__FILE__, __LINE__, "cannot read %s", file);
        return -1;
    }
    int rc = fixture_ingest(f, path, data, len, NULL);
    free(data);
    return rc;
}

int fixture_ingest_realdata(struct fixture *f, const char *path, const char *file)
{
    char full[600];
    snprintf(full, sizeof full, "%s/%s", harness_realdata_dir(), file);
    return fixture_ingest_file(f, path, full);
}

json_t *fixture_query(struct fixture *f, json_t *request)
{
    struct err err;
    json_t *answer = NULL;
    err_init(&err);
    if (request == NULL || query_transforms(f->cache, &f->limits, request, &answer, &err) != 0) {
        harness_fail(__FILE__, __LINE__, "query: %s %s", err.code, err.detail);
        answer = NULL;
    }
    json_decref(request);
    err_free(&err);
    return answer;
}

const json_t *fixture_entry(const json_t *answer, const char *id)
{
    long at = fixture_index(answer, id);
    return at >= 0 ? json_array_get(json_object_get(answer, "nodes"), (size_t)at) : NULL;
}

long fixture_index(const json_t *answer, const char *id)
{
    size_t i;
    json_t *entry;
    json_array_foreach(json_object_get(answer, "nodes"), i, entry)
    {
        if (strcmp(json_string_value(json_object_get(entry, "id")), id) == 0)
            return (long)i;
    }
    return -1;
}

size_t fixture_node_count(const json_t *answer)
{
    return json_array_size(json_object_get(answer, "nodes"));
}

const char *fixture_text(const json_t *object, const char *key)
{
    return json_string_value(json_object_get(object, key));
}

double fixture_coordinate(const json_t *answer, const char *id, int axis)
{
    const json_t *entry = fixture_entry(answer, id);
    return entry != NULL
               ? json_number_value(json_array_get(json_object_get(entry, "position"), (size_t)axis))
               : NAN;
}

char *fixture_quotes(const char *text)
{
    char *copy = strdup(text);
    for (char *p = copy; p != NULL && *p; p++)
        if (*p == '\'')
            *p = '"';
    return copy;
}

json_t *fixture_json(const char *text)
{
    char *copy = fixture_quotes(text);
    json_error_t jerr;
    json_t *v = json_loads(copy, JSON_DECODE_ANY, &jerr);
    if (v == NULL)
        harness_fail(__FILE__, __LINE__, "test JSON does not parse: %s (%s)", jerr.text, copy);
    free(copy);
    return v;
}

int fixture_ingest_try(struct cache *c, const char *path, const char *text,
                       enum cache_store_status *status, json_t **answer, struct err *err)
{
    struct limits limits = LIMITS_DEFAULT;
    char *body = fixture_quotes(text);
    json_t *local = NULL;
    enum cache_store_status st = CACHE_UNCHANGED;
    int rc = ingest_upload(c, &limits, path, (const unsigned char *)body, strlen(body),
                           answer != NULL ? answer : &local, status != NULL ? status : &st, err);
    json_decref(local);
    free(body);
    return rc;
}

int fixture_ingest_ok_at(const char *file, int line, struct cache *c, const char *path,
                         const char *text, enum cache_store_status *status)
{
    struct err err;
    err_init(&err);
    int rc = fixture_ingest_try(c, path, text, status, NULL, &err);
    if (rc != 0)
        harness_fail(file, line, "ingest %s failed: %s %s (field %s)", path ? path : "(null)",
                     err.code, err.detail, err.field);
    err_free(&err);
    return rc;
}

int fixture_query_try(struct cache *c, const struct limits *limits, const char *request_text,
                      json_t **answer, struct err *err)
{
    struct limits defaults = LIMITS_DEFAULT;
    json_t *request = fixture_json(request_text);
    *answer = NULL;
    if (request == NULL)
        return -2;
    int rc = query_transforms(c, limits != NULL ? limits : &defaults, request, answer, err);
    json_decref(request);
    return rc;
}

json_t *fixture_query_ok_at(const char *file, int line, struct cache *c, const char *request_text)
{
    json_t *answer = NULL;
    struct err err;
    err_init(&err);
    int rc = fixture_query_try(c, NULL, request_text, &answer, &err);
    if (rc != 0)
        harness_fail(file, line, "query failed: %s %s (field %s) for %s", err.code, err.detail,
                     err.field, request_text);
    err_free(&err);
    return rc == 0 ? answer : NULL;
}

void fixture_query_error_at(const char *file, int line, struct cache *c,
                            const struct limits *limits, const char *request_text,
                            enum err_kind kind, const char *code, struct err *out)
{
    json_t *answer = NULL;
    struct err err;
    err_init(&err);
    int rc = fixture_query_try(c, limits, request_text, &answer, &err);
    if (rc != -1)
        harness_fail(file, line, "query returned %d, expected -1 with %s", rc, code);
    if (err.kind != kind)
        harness_fail(file, line, "kind %d, expected %d (%s: %s)", (int)err.kind, (int)kind,
                     err.code, err.detail);
    if (strcmp(err.code, code) != 0)
        harness_fail(file, line, "code \"%s\", expected \"%s\" (%s)", err.code, code, err.detail);
    json_decref(answer);
    if (out != NULL)
        *out = err; /* the caller frees */
    else
        err_free(&err);
}

void fixture_check_array_at(const char *file, int line, const json_t *answer, const char *id,
                            const char *member, const double *want, size_t n, double eps)
{
    const json_t *node = fixture_entry(answer, id);
    if (node == NULL) {
        harness_fail(file, line, "node %s is not in the answer", id);
        return;
    }
    const json_t *array = json_object_get(node, member);
    if (!json_is_array(array) || json_array_size(array) != n) {
        harness_fail(file, line, "%s.%s is not an array of %zu", id, member, n);
        return;
    }
    for (size_t i = 0; i < n; i++) {
        double got = json_number_value(json_array_get(array, i));
        if (!(fabs(got - want[i]) <= eps))
            harness_fail(file, line, "%s.%s[%zu] == %.17g, expected %.17g", id, member, i, got,
                         want[i]);
    }
}
