/*
 * test_alloc: every allocation of an ingest and a query fails, one at a
 * time (issue 10, Tests). The scenario, through the core API in-process:
 * ingest a figure (gzip), ingest its morphs (a modifier with formulas),
 * query the figure with a dial set through a rig cache (a compile), and
 * the same query again (a hit). It runs once to count its allocations,
 * then once for every N up to that count with the Nth allocation failing,
 * whichever layer makes it:
 *
 *   dsond   malloc, calloc, realloc, strdup, strndup, asprintf and
 *           vasprintf of core/, wrapped at link time (-Wl,--wrap, this
 *           program only: see the Makefile), so core/ carries no hook;
 *   jansson through json_set_alloc_funcs, chained to the functions
 *           core/decode.c installed (which count a parse's memory) and so
 *           failing where their malloc fails;
 *   SQLite  through sqlite3_config(SQLITE_CONFIG_MALLOC), chained to its
 *           own allocator.
 *
 * zlib's own allocations (inflateInit's state) go through libz's calls to
 * malloc, which the link cannot wrap, and are not failed.
 *
 * For every N: no crash; a step that fails says "out-of-memory" (never
 * another code) and only when an allocation was refused; a failed ingest
 * leaves the cache as it was; and the rest of the scenario, then run with
 * memory back, answers byte for byte what the run without failures
 * answered, so nothing a failure left behind (a half-built rig, a
 * statement, a transaction) harms what follows. Under ASan, LeakSanitizer
 * checks at the test's exit that no N leaked.
 */
#define _GNU_SOURCE /* asprintf */
#include <execinfo.h>
#include <jansson.h>
#include <sqlite3.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <zlib.h>

#include "cache.h"
#include "decode.h"
#include "fixture.h"
#include "harness.h"
#include "ingest.h"
#include "limits.h"
#include "query.h"
#include "rig_cache.h"

/* ---- the failing allocator ---- */

enum layer { LAYER_DSOND, LAYER_JANSSON, LAYER_SQLITE, LAYER_COUNT };

static const char *const layer_names[LAYER_COUNT] = {"dsond", "jansson", "SQLite"};

static struct {
    bool armed;
    long long count;   /* allocations since armed */
    long long fail_at; /* the one to refuse (1-based); 0: none */
    bool refused;      /* it came */
    enum layer refused_layer;
    long long by_layer[LAYER_COUNT];
    int in_jansson; /* inside jansson's allocation function */
    bool trace;     /* DSOND_ALLOC_TRACE: print where the refusal was */
} hook;

static void arm(long long fail_at)
{
    hook.armed = true;
    hook.count = 0;
    hook.fail_at = fail_at;
    hook.refused = false;
    memset(hook.by_layer, 0, sizeof hook.by_layer);
}

static void disarm(void)
{
    hook.armed = false;
}

/* Counts one allocation of `layer`; whether it is the one to refuse. */
static bool refuse(enum layer layer)
{
    if (!hook.armed)
        return false;
    if (layer == LAYER_DSOND && hook.in_jansson > 0)
        layer = LAYER_JANSSON;
    hook.count++;
    hook.by_layer[layer]++;
    if (hook.count != hook.fail_at)
        return false;
    hook.refused = true;
    hook.refused_layer = layer;
    if (hook.trace) {
        void *frames[32];
        int depth = backtrace(frames, 32);
        fprintf(stderr, "refused allocation %lld (%s):\n", hook.count, layer_names[layer]);
        backtrace_symbols_fd(frames, depth, 2);
    }
    return true;
}

/* The link wraps core/'s calls (-Wl,--wrap=NAME): __wrap_NAME is called in
 * its place, __real_NAME is the C library's. */
void *__real_malloc(size_t size);
void *__real_calloc(size_t count, size_t size);
void *__real_realloc(void *block, size_t size);
char *__real_strdup(const char *text);
char *__real_strndup(const char *text, size_t size);
int __real_vasprintf(char **out, const char *format, va_list args);
void *__wrap_malloc(size_t size);
void *__wrap_calloc(size_t count, size_t size);
void *__wrap_realloc(void *block, size_t size);
char *__wrap_strdup(const char *text);
char *__wrap_strndup(const char *text, size_t size);
int __wrap_vasprintf(char **out, const char *format, va_list args);
int __wrap_asprintf(char **out, const char *format, ...);

void *__wrap_malloc(size_t size)
{
    return refuse(LAYER_DSOND) ? NULL : __real_malloc(size);
}

void *__wrap_calloc(size_t count, size_t size)
{
    return refuse(LAYER_DSOND) ? NULL : __real_calloc(count, size);
}

void *__wrap_realloc(void *block, size_t size)
{
    return refuse(LAYER_DSOND) ? NULL : __real_realloc(block, size);
}

char *__wrap_strdup(const char *text)
{
    return refuse(LAYER_DSOND) ? NULL : __real_strdup(text);
}

char *__wrap_strndup(const char *text, size_t size)
{
    return refuse(LAYER_DSOND) ? NULL : __real_strndup(text, size);
}

int __wrap_vasprintf(char **out, const char *format, va_list args)
{
    return refuse(LAYER_DSOND) ? -1 : __real_vasprintf(out, format, args);
}

int __wrap_asprintf(char **out, const char *format, ...)
{
    va_list args;
    va_start(args, format);
    int n = __wrap_vasprintf(out, format, args);
    va_end(args);
    return n;
}

/* jansson's, chained to what decode.c installed before main. */
static json_malloc_t decode_malloc;
static json_free_t decode_free;

static void *jansson_malloc(size_t size)
{
    hook.in_jansson++;
    void *block = decode_malloc(size);
    hook.in_jansson--;
    return block;
}

/* SQLite's, chained to its own. */
static sqlite3_mem_methods sqlite_own;

static void *sqlite_malloc(int size)
{
    return refuse(LAYER_SQLITE) ? NULL : sqlite_own.xMalloc(size);
}

static void *sqlite_realloc(void *block, int size)
{
    return refuse(LAYER_SQLITE) ? NULL : sqlite_own.xRealloc(block, size);
}

/* Before anything opens a database or parses: both libraries read their
 * allocation functions once. */
static int install_allocators(void)
{
    json_get_alloc_funcs(&decode_malloc, &decode_free);
    if (decode_malloc == NULL || decode_free == NULL)
        return -1;
    json_set_alloc_funcs(jansson_malloc, decode_free);
    if (sqlite3_config(SQLITE_CONFIG_GETMALLOC, &sqlite_own) != SQLITE_OK)
        return -1;
    sqlite3_mem_methods wrapped = sqlite_own;
    wrapped.xMalloc = sqlite_malloc;
    wrapped.xRealloc = sqlite_realloc;
    return sqlite3_config(SQLITE_CONFIG_MALLOC, &wrapped) == SQLITE_OK ? 0 : -1;
}

/* ---- the scenario ---- */

#define FIGURE_PATH "/data/dsond/Rigs/Figure.dsf"
#define MORPHS_PATH "/data/dsond/Rigs/Morphs/Rig Morphs.dsf"
#define REQUEST                                                                                    \
    "{\"figure\": \"/data/dsond/Rigs/Figure.dsf#Fig\", \"channels\": {\"CTRLBend?value\": "        \
    "0.5, \"C?rotation/y\": 12}, \"include\": [\"values\"]}"

enum step { STEP_FIGURE, STEP_MORPHS, STEP_COMPILE, STEP_HIT, STEP_COUNT };

static const char *const step_names[STEP_COUNT] = {"ingest of the figure", "ingest of the morphs",
                                                   "the query that compiles the rig",
                                                   "the query the rig cache answers"};

struct inputs {
    unsigned char *figure; /* gzip */
    size_t figure_len;
    char *morphs;
    size_t morphs_len;
    /* folder.db: a cache with the schema applied, copied for each run into
     * folder.dir; folder.cache stays NULL. */
    struct fixture folder;
};

struct run {
    char db[160];
    struct cache *cache;
    struct rig_cache *rigs;
    struct limits limits;
    char *answer[2]; /* the two queries' text */
    size_t answer_len[2];
};

static int copy_file(const char *from, const char *to)
{
    size_t len = 0;
    char *data = harness_read_file(from, &len);
    FILE *f = data != NULL ? fopen(to, "wb") : NULL;
    int rc = f != NULL && fwrite(data, 1, len, f) == len ? 0 : -1;
    if (f != NULL && fclose(f) != 0)
        rc = -1;
    free(data);
    return rc;
}

/* A fresh cache (a copy of the template) and rig cache, memory unhooked. */
static int run_open(const struct inputs *in, struct run *r, long long n)
{
    struct err err;
    err_init(&err);
    memset(r, 0, sizeof *r);
    r->limits = LIMITS_DEFAULT;
    snprintf(r->db, sizeof r->db, "%s/run-%lld.sqlite", in->folder.dir, n);
    int rc = -1;
    if (copy_file(in->folder.db, r->db) != 0)
        harness_fail(__FILE__, __LINE__, "cannot copy %s", in->folder.db);
    else if (cache_open(r->db, &r->cache, &err) != 0)
        harness_fail(__FILE__, __LINE__, "cache_open: %s %s", err.code, err.detail);
    else if (rig_cache_new(r->limits.rig_cache_bytes, &r->rigs, &err) != 0)
        harness_fail(__FILE__, __LINE__, "rig_cache_new: %s", err.detail);
    else
        rc = 0;
    if (r->cache != NULL && r->rigs != NULL)
        cache_set_write_listener(r->cache, rig_cache_file_written, r->rigs);
    err_free(&err);
    return rc;
}

static void run_close(struct run *r)
{
    if (r->cache != NULL)
        cache_set_write_listener(r->cache, NULL, NULL);
    cache_close(r->cache);
    rig_cache_free(r->rigs);
    free(r->answer[0]);
    free(r->answer[1]);
    char path[200];
    unlink(r->db);
    snprintf(path, sizeof path, "%s-wal", r->db);
    unlink(path);
    snprintf(path, sizeof path, "%s-shm", r->db);
    unlink(path);
}

/* One step; 0 or -1 with `err`. */
static int run_step(const struct inputs *in, struct run *r, enum step step, struct err *err)
{
    json_t *answer = NULL;
    enum cache_store_status status;
    int rc;
    switch (step) {
    case STEP_FIGURE:
        rc = ingest_upload(r->cache, &r->limits, FIGURE_PATH, in->figure, in->figure_len, &answer,
                           &status, err);
        json_decref(answer);
        return rc;
    case STEP_MORPHS:
        rc = ingest_upload(r->cache, &r->limits, MORPHS_PATH, (const unsigned char *)in->morphs,
                           in->morphs_len, &answer, &status, err);
        json_decref(answer);
        return rc;
    case STEP_COMPILE:
    case STEP_HIT: {
        int q = step == STEP_COMPILE ? 0 : 1;
        /* The request is parsed with memory unhooked: it stands for what
         * the server parsed before the query started. */
        bool was_armed = hook.armed;
        hook.armed = false;
        json_t *request = json_loads(REQUEST, 0, NULL);
        hook.armed = was_armed;
        if (request == NULL)
            return err_set(err, ERR_INTERNAL, "test", "the request does not parse");
        char tag[65];
        free(r->answer[q]);
        r->answer[q] = NULL;
        rc = query_transforms_text(r->rigs, r->cache, &r->limits, request, &r->answer[q],
                                   &r->answer_len[q], tag, err);
        bool again = hook.armed;
        hook.armed = false;
        json_decref(request);
        hook.armed = again;
        return rc;
    }
    default:
        return err_set(err, ERR_INTERNAL, "test", "no such step");
    }
}

/* Files and nodes in the cache after `steps` ingests: none, the figure's, both. */
static void check_totals(struct run *r, int ingests, long long n, const char *after)
{
    static const long long files[] = {0, 1, 2}, nodes[] = {0, 4, 4};
    long long f = -1, nd = -1;
    struct err err;
    err_init(&err);
    if (cache_totals(r->cache, &f, &nd, &err) != 0)
        harness_fail(__FILE__, __LINE__, "N = %lld: cache_totals after %s: %s %s", n, after,
                     err.code, err.detail);
    else if (f != files[ingests] || nd != nodes[ingests])
        harness_fail(__FILE__, __LINE__,
                     "N = %lld: after %s the cache holds %lld files and %lld nodes, expected "
                     "%lld and %lld",
                     n, after, f, nd, files[ingests], nodes[ingests]);
    err_free(&err);
}

struct tally {
    long long refusals; /* N that met a refusal */
    long long failures; /* ... and made a step fail */
    long long absorbed; /* ... that a step absorbed (the run still succeeded) */
    long long by_step[STEP_COUNT];
    long long by_layer[LAYER_COUNT];
};

/*
 * The scenario with the Nth allocation refused (0: none), then finished
 * with memory back. `reference` (NULL for the first run) is what the two
 * queries must answer.
 */
static void run_with(const struct inputs *in, long long n, char *const reference[2],
                     struct tally *tally, long long *allocations, char *answers_out[2])
{
    struct run r;
    if (run_open(in, &r, n) != 0) {
        run_close(&r);
        return;
    }
    struct err err;
    err_init(&err);
    int failed = -1;
    arm(n);
    for (int step = 0; step < STEP_COUNT; step++) {
        if (run_step(in, &r, (enum step)step, &err) != 0) {
            failed = step;
            break;
        }
    }
    disarm();
    if (allocations != NULL)
        *allocations = hook.count;
    if (hook.refused) {
        tally->refusals++;
        tally->by_layer[hook.refused_layer]++;
    }
    if (failed >= 0) {
        tally->failures++;
        tally->by_step[failed]++;
        if (!hook.refused)
            harness_fail(__FILE__, __LINE__,
                         "N = %lld: %s failed with no allocation refused: %s %s", n,
                         step_names[failed], err.code, err.detail);
        else if (strcmp(err.code, "out-of-memory") != 0)
            harness_fail(__FILE__, __LINE__,
                         "N = %lld (%s allocation %lld): %s failed with \"%s\", not "
                         "out-of-memory: %s",
                         n, layer_names[hook.refused_layer], hook.by_layer[hook.refused_layer],
                         step_names[failed], err.code, err.detail);
        /* A failed ingest changed nothing. */
        int ingests = failed < STEP_MORPHS ? 0 : failed == STEP_MORPHS ? 1 : 2;
        check_totals(&r, ingests, n, step_names[failed]);
        /* Memory is back: the same step and the rest answer as ever. */
        for (int step = failed; step < STEP_COUNT; step++) {
            err_free(&err);
            err_init(&err);
            if (run_step(in, &r, (enum step)step, &err) != 0) {
                harness_fail(__FILE__, __LINE__,
                             "N = %lld: after %s failed, %s fails with memory back: %s %s", n,
                             step_names[failed], step_names[step], err.code, err.detail);
                break;
            }
        }
    } else if (hook.refused) {
        tally->absorbed++;
    }
    check_totals(&r, 2, n, "the scenario");
    for (int q = 0; q < 2; q++) {
        if (reference != NULL && (r.answer[q] == NULL || strcmp(r.answer[q], reference[q]) != 0)) {
            const char *got = r.answer[q] != NULL ? r.answer[q] : "";
            size_t at = 0;
            while (got[at] != '\0' && got[at] == reference[q][at])
                at++;
            size_t from = at > 60 ? at - 60 : 0;
            harness_fail(__FILE__, __LINE__,
                         "N = %lld (%s allocation %lld): query %d answers differently from the "
                         "run without failures, from byte %zu:\n...%.160s\n...%.160s",
                         n, hook.refused ? layer_names[hook.refused_layer] : "no",
                         hook.refused ? hook.by_layer[hook.refused_layer] : 0, q + 1, at,
                         got + (from < strlen(got) ? from : strlen(got)), reference[q] + from);
        }
        if (answers_out != NULL) {
            answers_out[q] = r.answer[q];
            r.answer[q] = NULL;
        }
    }
    err_free(&err);
    run_close(&r);
}

/* `len` bytes as a gzip stream (new), or NULL. */
static unsigned char *gzip(const char *data, size_t len, size_t *out_len)
{
    z_stream zs;
    memset(&zs, 0, sizeof zs);
    if (deflateInit2(&zs, Z_BEST_COMPRESSION, Z_DEFLATED, 31, 8, Z_DEFAULT_STRATEGY) != Z_OK)
        return NULL;
    size_t cap = deflateBound(&zs, (uLong)len) + 64;
    unsigned char *out = malloc(cap);
    if (out != NULL) {
        zs.next_in = (Bytef *)(uintptr_t)data;
        zs.avail_in = (uInt)len;
        zs.next_out = out;
        zs.avail_out = (uInt)cap;
        if (deflate(&zs, Z_FINISH) == Z_STREAM_END) {
            *out_len = cap - zs.avail_out;
        } else {
            free(out);
            out = NULL;
        }
    }
    deflateEnd(&zs);
    return out;
}

static int load_inputs(struct inputs *in)
{
    memset(in, 0, sizeof *in);
    size_t figure_len = 0;
    char *figure = harness_read_file("tests/fixtures/rigs/Figure.dsf", &figure_len);
    in->morphs = harness_read_file("tests/fixtures/rigs/RigMorphs.dsf", &in->morphs_len);
    if (figure == NULL || in->morphs == NULL) {
        harness_fail(__FILE__, __LINE__, "cannot read tests/fixtures/rigs/");
        free(figure);
        return -1;
    }
    /* gzip, as most DSON is: the inflate is part of the ingest. */
    size_t packed_len = 0;
    unsigned char *packed = gzip(figure, figure_len, &packed_len);
    free(figure);
    if (packed == NULL)
        return -1;
    in->figure = packed;
    in->figure_len = packed_len;
    /* Thousands of caches, each written and synced: in memory when /dev/shm
     * is there, where a sync costs nothing. The template has the schema. */
    int rc = fixture_open_in_memory(&in->folder, "template.sqlite");
    cache_close(in->folder.cache);
    in->folder.cache = NULL;
    return rc;
}

static void free_inputs(struct inputs *in)
{
    free(in->figure);
    free(in->morphs);
    fixture_close(&in->folder);
}

TEST(every_allocation_of_an_ingest_and_a_query_may_fail)
{
    struct inputs in;
    if (load_inputs(&in) != 0)
        return;
    struct tally tally = {0};
    long long total = 0;
    char *reference[2] = {NULL, NULL};
    run_with(&in, 0, NULL, &tally, &total, reference);
    CHECK_MSG(reference[0] != NULL && reference[1] != NULL && total > 0,
              "the run without failures did not answer");
    CHECK_MSG(reference[0] != NULL && reference[1] != NULL &&
                  strcmp(reference[0], reference[1]) == 0,
              "the compiled and the cached query differ");
    printf("# %lld allocations: %lld dsond, %lld jansson, %lld SQLite\n", total,
           hook.by_layer[LAYER_DSOND], hook.by_layer[LAYER_JANSSON], hook.by_layer[LAYER_SQLITE]);
    /* DSOND_ALLOC_TRACE=N runs N alone and prints where its refusal was. */
    const char *trace = getenv("DSOND_ALLOC_TRACE");
    long long only = trace != NULL ? atoll(trace) : 0;
    hook.trace = only > 0;
    for (long long n = only > 0 ? only : 1;
         n <= (only > 0 ? only : total) && reference[0] != NULL && reference[1] != NULL; n++)
        run_with(&in, n, reference, &tally, NULL, NULL);
    hook.trace = false;
    printf("# %lld runs refused an allocation (%lld dsond, %lld jansson, %lld SQLite); %lld "
           "failed a step (%lld, %lld, %lld and %lld by step), %lld went on regardless\n",
           tally.refusals, tally.by_layer[LAYER_DSOND], tally.by_layer[LAYER_JANSSON],
           tally.by_layer[LAYER_SQLITE], tally.failures, tally.by_step[0], tally.by_step[1],
           tally.by_step[2], tally.by_step[3], tally.absorbed);
    CHECK_MSG(only > 0 || tally.refusals == total, "%lld of %lld runs met their refusal",
              tally.refusals, total);
    free(reference[0]);
    free(reference[1]);
    free_inputs(&in);
}

int main(int argc, char **argv)
{
    if (install_allocators() != 0) {
        fprintf(stderr, "test_alloc: cannot install the allocators\n");
        return 1;
    }
    return harness_main(argc, argv, "alloc");
}
