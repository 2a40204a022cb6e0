/*
 * fixture: a temporary cache for tests that go through the core API
 * (ingest, then query), shared so that each test file need not carry its own.
 * Failures are recorded with harness_fail; the calls return 0 or -1 too.
 */
#ifndef DSOND_FIXTURE_H
#define DSOND_FIXTURE_H

#include <jansson.h>
#include <stddef.h>

#include "cache.h"
#include "limits.h"

struct fixture {
    char dir[64];
    struct cache *cache;
    struct limits limits;
};

/* A fresh cache in a new temporary folder, with the default limits. */
void fixture_open(struct fixture *f);
/* Closes the cache and removes the folder. */
void fixture_close(struct fixture *f);

/* Ingests `len` bytes as content path `path`; *answer (may be NULL) gets the ingest answer. */
int fixture_ingest(struct fixture *f, const char *path, const char *data, size_t len,
                   json_t **answer);
/* The same for a NUL-terminated text. */
int fixture_ingest_text(struct fixture *f, const char *path, const char *text);
/* The same for a file under harness_realdata_dir(). */
int fixture_ingest_realdata(struct fixture *f, const char *path, const char *file);
/* The same for a file of the repository (tests run from its root). */
int fixture_ingest_file(struct fixture *f, const char *path, const char *file);

/* Runs a transform query; steals `request`. The answer (new), or NULL after
 * recording the failure. */
json_t *fixture_query(struct fixture *f, json_t *request);

/* The answer's entry for node id `id`, or NULL (borrowed). */
const json_t *fixture_entry(const json_t *answer, const char *id);
/* Coordinate `axis` of that node's position, NAN when absent. */
double fixture_coordinate(const json_t *answer, const char *id, int axis);

#endif
