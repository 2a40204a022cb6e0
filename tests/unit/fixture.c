/*
 * fixture: temporary caches for core-level tests.
 */
#define _GNU_SOURCE
#include "fixture.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "harness.h"
#include "ingest.h"
#include "query.h"

void fixture_open(struct fixture *f)
{
    struct err err;
    char db[128];
    err_init(&err);
    memset(f, 0, sizeof *f);
    f->limits = LIMITS_DEFAULT;
    snprintf(f->dir, sizeof f->dir, "/tmp/dsond-test-XXXXXX");
    if (mkdtemp(f->dir) == NULL)
        harness_fail(__FILE__, __LINE__, "mkdtemp");
    snprintf(db, sizeof db, "%s/db.sqlite", f->dir);
    if (cache_open(db, &f->cache, &err) != 0)
        harness_fail(__FILE__, __LINE__, "cache_open: %s", err.detail);
    err_free(&err);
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
    size_t i;
    json_t *entry;
    json_array_foreach(json_object_get(answer, "nodes"), i, entry)
    {
        if (strcmp(json_string_value(json_object_get(entry, "id")), id) == 0)
            return entry;
    }
    return NULL;
}

double fixture_coordinate(const json_t *answer, const char *id, int axis)
{
    const json_t *entry = fixture_entry(answer, id);
    return entry != NULL
               ? json_number_value(json_array_get(json_object_get(entry, "position"), (size_t)axis))
               : NAN;
}
