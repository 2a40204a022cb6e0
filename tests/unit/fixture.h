/*
 * fixture: the one temporary cache of the core tests that go through the
 * core API (ingest, then query), and the helpers they share, so that no test
 * file carries its own. Failures are recorded with harness_fail; the calls
 * return 0 or -1 too. Documents and requests may be written with single
 * quotes (fixture_json, fixture_ingest_try, QUERY_OK...), which become double
 * quotes: no id of a test contains a quote.
 */
#ifndef DSOND_FIXTURE_H
#define DSOND_FIXTURE_H

#include <jansson.h>
#include <stddef.h>

#include "cache.h"
#include "limits.h"

struct fixture {
    char dir[64];
    char db[128]; /* the cache file */
    struct cache *cache;
    struct limits limits;
};

/* A fresh cache in a new temporary folder, with the default limits. */
int fixture_open(struct fixture *f);
/* The same with the cache file at `name` in that folder, which may name a
 * folder not made yet (cache_open makes it). */
int fixture_open_at(struct fixture *f, const char *name);
/* The same in a folder under /dev/shm when it can be written (else /tmp),
 * for a test that writes and syncs thousands of caches. */
int fixture_open_in_memory(struct fixture *f, const char *name);
/*
 * A new folder with f->db as a dsond of schema `version` (1 up to the
 * current one less one) left it: the embedded migrations 1 to `version`
 * applied and user_version set, no rows; f->cache is NULL. The test adds
 * the rows of that time (sqlite3 on f->db), then fixture_reopen migrates it.
 * Old rows on the current schema (test_cache) and a cache a dsond process
 * wrote (changes_test, black-box) are faked where they are, not here.
 */
int fixture_create_at_schema(struct fixture *f, int version);
/* Opens f->db again, after the test closed f->cache itself. */
int fixture_reopen(struct fixture *f);
/* Closes the cache and removes the folder. */
void fixture_close(struct fixture *f);

/* Ingests `len` bytes as content path `path`; *answer (may be NULL) gets the ingest answer. */
int fixture_ingest(struct fixture *f, const char *path, const char *data, size_t len,
                   json_t **answer);
/* The same for a NUL-terminated text. */
int fixture_ingest_text(struct fixture *f, const char *path, const char *text);
/* The same for a text with single quotes for double ones. */
int fixture_ingest_quoted(struct fixture *f, const char *path, const char *text);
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
/* The position of node `id` in the answer's list, or -1. */
long fixture_index(const json_t *answer, const char *id);
/* How many nodes the answer lists. */
size_t fixture_node_count(const json_t *answer);
/* The string member `key` of `object`, or NULL (borrowed). */
const char *fixture_text(const json_t *object, const char *key);

/* ---- single-quoted JSON ---- */

/* `text` with every single quote made double (new). */
char *fixture_quotes(const char *text);
/* `text` (single quotes) parsed (new), or NULL after recording the failure. */
json_t *fixture_json(const char *text);

/* Ingests `text` (single quotes) at `path` into `c`; `status`, `answer` and
 * `err` may be NULL. Returns ingest_upload's result. */
int fixture_ingest_try(struct cache *c, const char *path, const char *text,
                       enum cache_store_status *status, json_t **answer, struct err *err);
/* The same, recording a failure at file:line. */
int fixture_ingest_ok_at(const char *file, int line, struct cache *c, const char *path,
                         const char *text, enum cache_store_status *status);
#define INGEST_OK(c, path, text) fixture_ingest_ok_at(__FILE__, __LINE__, (c), (path), (text), NULL)

/* Runs the transform query `request_text` (single quotes) with `limits` (NULL:
 * the defaults); -2 when the text does not parse, else query_transforms'. */
int fixture_query_try(struct cache *c, const struct limits *limits, const char *request_text,
                      json_t **answer, struct err *err);
/* The answer (new), or NULL after recording the failure at file:line. */
json_t *fixture_query_ok_at(const char *file, int line, struct cache *c, const char *request_text);
#define QUERY_OK(c, request) fixture_query_ok_at(__FILE__, __LINE__, (c), (request))
/* Records a failure unless the query fails with `kind` and `code`; *out (may
 * be NULL) gets the error, for the caller to free. */
void fixture_query_error_at(const char *file, int line, struct cache *c,
                            const struct limits *limits, const char *request_text,
                            enum err_kind kind, const char *code, struct err *out);
#define QUERY_ERROR(c, limits, request, kind, code)                                                \
    fixture_query_error_at(__FILE__, __LINE__, (c), (limits), (request), (kind), (code), NULL)

/* Records a failure unless node `id`'s array `member` has the `n` values of
 * `want`, each within `eps`. */
void fixture_check_array_at(const char *file, int line, const json_t *answer, const char *id,
                            const char *member, const double *want, size_t n, double eps);
#define CHECK_POS(answer, id, x, y, z, eps)                                                        \
    do {                                                                                           \
        const double want_[3] = {(x), (y), (z)};                                                   \
        fixture_check_array_at(__FILE__, __LINE__, (answer), (id), "position", want_, 3, (eps));   \
    } while (0)
#define CHECK_QUAT(answer, id, x, y, z, w, eps)                                                    \
    do {                                                                                           \
        const double want_[4] = {(x), (y), (z), (w)};                                              \
        fixture_check_array_at(__FILE__, __LINE__, (answer), (id), "rotation", want_, 4, (eps));   \
    } while (0)
/* scale as a diagonal */
#define CHECK_SCALE_DIAG(answer, id, x, y, z, eps)                                                 \
    do {                                                                                           \
        const double want_[9] = {(x), 0, 0, 0, (y), 0, 0, 0, (z)};                                 \
        fixture_check_array_at(__FILE__, __LINE__, (answer), (id), "scale", want_, 9, (eps));      \
    } while (0)
#define CHECK_MATRIX(answer, id, want16, eps)                                                      \
    fixture_check_array_at(__FILE__, __LINE__, (answer), (id), "matrix", (want16), 16, (eps))

#endif
