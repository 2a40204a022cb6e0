/*
 * workers: the writer connection and the per-thread readers of a server
 * (see workers.h). A reader's miss ingests the file through the writer
 * (ingest_through_writer), so that every write of this process goes through
 * the one connection whose listener drops the rigs it touches.
 */
#include "workers.h"

#include <errno.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "log.h"
#include "reserve.h"
#include "scan.h"

struct workers {
    const struct config *config;
    struct cache *writer;
    struct reserve *reserve; /* the disk space kept for deletes on a full disk */
    pthread_mutex_t writer_lock;
    struct scan_ingest_context writer_ingest; /* used only with writer_lock held */
    struct rig_cache *rigs;                   /* compiled rigs, dropped by the writer's listener */
    void (*changed)(void *context);
    void *changed_context;
    _Atomic double outside_check; /* when workers_rigs last looked for outside writes */
    long long data_version;       /* the writer's, under writer_lock */
    bool data_version_known;
    pthread_key_t reader_key;
    bool reader_key_made;
    _Atomic unsigned long write_epoch; /* bumped by every write, so /metrics can reuse counts */
    /* db_generation counts the cache files swapped in (--follow);
     * connections opened on an older one are reopened at their next use. */
    _Atomic unsigned long db_generation;
    /* Cache totals of the last count, valid while write_epoch stays the same. */
    pthread_mutex_t stats_lock;
    bool stats_valid;
    unsigned long stats_epoch;
    long long stats_files, stats_nodes, stats_unresolved;
};

/* A thread's read connection, and the cache file generation it is on. */
struct reader_slot {
    struct cache *cache;
    unsigned long generation;
};

static void close_reader(void *slot)
{
    if (slot == NULL)
        return;
    cache_close(((struct reader_slot *)slot)->cache);
    free(slot);
}

/* A reader connection's miss: ingest the file through the writer. */
static int ingest_through_writer(void *context, struct cache *reader, const char *content_path,
                                 struct err *err)
{
    struct workers *workers = context;
    (void)reader;
    pthread_mutex_lock(&workers->writer_lock);
    int rc = scan_ingest(&workers->writer_ingest, workers->writer, content_path, err);
    pthread_mutex_unlock(&workers->writer_lock);
    if (rc == 1) {
        atomic_fetch_add(&workers->write_epoch, 1);
        log_event("info", "ingested on demand", json_pack("{s:s}", "path", content_path));
    }
    return rc;
}

/* A new connection to the served cache: read-only (and without on-demand
 * ingests, which write) on a read-only server. */
static struct cache *open_reader(struct workers *workers, struct err *err)
{
    struct cache *cache = NULL;
    if (workers->config->read_only) {
        if (cache_open_read_only(workers->config->db_path, &cache, err) != 0)
            return NULL;
        return cache;
    }
    if (cache_open(workers->config->db_path, &cache, err) != 0)
        return NULL;
    cache_set_ingest(cache, ingest_through_writer, workers);
    cache_set_reserve(cache, workers->reserve);
    return cache;
}

struct cache *workers_reader(struct workers *workers, struct err *err)
{
    struct reader_slot *slot = pthread_getspecific(workers->reader_key);
    if (slot != NULL && slot->cache != NULL)
        return slot->cache;
    if (slot == NULL) {
        slot = calloc(1, sizeof *slot);
        if (slot == NULL || pthread_setspecific(workers->reader_key, slot) != 0) {
            free(slot);
            err_nomem(err);
            return NULL;
        }
    }
    /* The generation before the open: a swap meanwhile reopens it again. */
    slot->generation = atomic_load(&workers->db_generation);
    slot->cache = open_reader(workers, err);
    return slot->cache;
}

void workers_refresh_reader(struct workers *workers)
{
    struct reader_slot *slot = pthread_getspecific(workers->reader_key);
    if (slot != NULL && slot->cache != NULL &&
        slot->generation != atomic_load(&workers->db_generation)) {
        cache_close(slot->cache);
        slot->cache = NULL;
    }
}

/* The writer's listener: compiled rigs that depend on the file go, and
 * whoever waits for changes is told. */
static void writer_written(void *context, const char *path_key, const char *const *touched_keys,
                           size_t touched_count)
{
    struct workers *workers = context;
    rig_cache_file_written(workers->rigs, path_key, touched_keys, touched_count);
    if (workers->changed != NULL)
        workers->changed(workers->changed_context);
}

int workers_open(const struct config *config, struct roots *roots, void (*changed)(void *context),
                 void *context, struct workers **out, struct err *err)
{
    struct workers *workers = calloc(1, sizeof *workers);
    if (workers == NULL)
        return err_nomem(err);
    workers->config = config;
    workers->changed = changed;
    workers->changed_context = context;
    atomic_init(&workers->write_epoch, 0);
    pthread_mutex_init(&workers->writer_lock, NULL);
    pthread_mutex_init(&workers->stats_lock, NULL);
    workers->writer_ingest.roots = roots;
    workers->writer_ingest.limits = &config->limits;
    if (pthread_key_create(&workers->reader_key, close_reader) != 0) {
        err_set(err, ERR_INTERNAL, "internal", "cannot create a thread key");
        goto fail;
    }
    workers->reader_key_made = true;
    /* Read-only, the "writer" is one more read connection (what
     * workers_writer_version asks for writes by another process), and there
     * is no reserve: it would be a file written beside the cache. */
    if (config->read_only) {
        if (cache_open_read_only(config->db_path, &workers->writer, err) != 0)
            goto fail;
    } else {
        /* The cache first, which makes its folder; on a disk full to the
         * last byte, opening it (its WAL index) needs the reserve's room. */
        int opened = cache_open(config->db_path, &workers->writer, err);
        if (opened != 0 && err->kind != ERR_NO_SPACE)
            goto fail;
        err_clear(err);
        if (reserve_open(config->db_path, config->storage_reserve, &workers->reserve, err) != 0)
            goto fail;
        if (opened != 0) {
            reserve_release(workers->reserve);
            if (cache_open(config->db_path, &workers->writer, err) != 0)
                goto fail;
        }
        cache_set_ingest(workers->writer, scan_ingest, &workers->writer_ingest);
        cache_set_change_log(workers->writer, config->limits.change_log);
        cache_set_reserve(workers->writer, workers->reserve);
        reserve_probe(workers->reserve, workers->writer);
    }
    if (reserve_is_full(workers->reserve))
        log_event("warn", "storage full",
                  json_pack("{s:s, s:I, s:s}", "db", config->db_path, "storage_reserve",
                            (json_int_t)config->storage_reserve, "detail",
                            "the disk under the cache is full at start-up: /readyz answers 503 "
                            "insufficient-storage until it has room"));
    if (rig_cache_new(config->limits.rig_cache_bytes, &workers->rigs, err) != 0)
        goto fail;
    cache_set_write_listener(workers->writer, writer_written, workers);
    *out = workers;
    return 0;
fail:
    workers_free(workers);
    return -1;
}

void workers_free(struct workers *workers)
{
    if (workers == NULL)
        return;
    if (workers->writer != NULL) {
        cache_close(workers->writer);
        log_event("info", "cache closed", json_pack("{s:s}", "db", workers->config->db_path));
    }
    rig_cache_free(workers->rigs);
    reserve_free(workers->reserve);
    pthread_mutex_destroy(&workers->stats_lock);
    if (workers->reader_key_made)
        pthread_key_delete(workers->reader_key);
    pthread_mutex_destroy(&workers->writer_lock);
    free(workers);
}

struct cache *workers_writer_lock(struct workers *workers)
{
    pthread_mutex_lock(&workers->writer_lock);
    return workers->writer;
}

void workers_writer_unlock(struct workers *workers)
{
    pthread_mutex_unlock(&workers->writer_lock);
}

int workers_writer_version(struct workers *workers, long long *version)
{
    if (pthread_mutex_trylock(&workers->writer_lock) != 0)
        return -1;
    int rc = cache_data_version(workers->writer, version, NULL);
    pthread_mutex_unlock(&workers->writer_lock);
    return rc == 0 ? 0 : -1;
}

/*
 * Writes through this server reach the rig cache through the writer's
 * listener; a write by another process (`dsond ingest` into the served
 * cache) does not. Such a write changes the writer connection's
 * data_version, since nothing else writes through it: looked at once a
 * second at most, so that a hit stays free of SQL.
 */
static void notice_outside_writes(struct workers *workers)
{
    struct timespec clock;
    clock_gettime(CLOCK_MONOTONIC, &clock);
    double now = (double)clock.tv_sec + (double)clock.tv_nsec / 1e9;
    double last = atomic_load(&workers->outside_check);
    if (now - last < 1.0 || !atomic_compare_exchange_strong(&workers->outside_check, &last, now))
        return;
    if (pthread_mutex_trylock(&workers->writer_lock) != 0)
        return; /* a write is under way; the next second looks again */
    long long version = 0;
    if (cache_data_version(workers->writer, &version, NULL) == 0) {
        if (workers->data_version_known && version != workers->data_version)
            rig_cache_clear(workers->rigs);
        workers->data_version = version;
        workers->data_version_known = true;
    }
    pthread_mutex_unlock(&workers->writer_lock);
}

struct rig_cache *workers_rigs(struct workers *workers)
{
    notice_outside_writes(workers);
    return workers->rigs;
}

void workers_drop_rigs(struct workers *workers)
{
    rig_cache_clear(workers->rigs);
}

void workers_rig_stats(struct workers *workers, struct rig_cache_stats *stats)
{
    rig_cache_stats(workers->rigs, stats);
}

struct reserve *workers_reserve(struct workers *workers)
{
    return workers->reserve;
}

void workers_note_write(struct workers *workers)
{
    atomic_fetch_add(&workers->write_epoch, 1);
}

unsigned long workers_generation(struct workers *workers)
{
    return atomic_load(&workers->db_generation);
}

int workers_totals(struct workers *workers, long long *files, long long *nodes,
                   long long *unresolved, struct err *err)
{
    unsigned long epoch = atomic_load(&workers->write_epoch);
    pthread_mutex_lock(&workers->stats_lock);
    bool fresh = workers->stats_valid && workers->stats_epoch == epoch;
    if (fresh) {
        *files = workers->stats_files;
        *nodes = workers->stats_nodes;
        *unresolved = workers->stats_unresolved;
    }
    pthread_mutex_unlock(&workers->stats_lock);
    if (fresh)
        return 0;
    struct cache *reader = workers_reader(workers, err);
    long long file_count = -1, node_count = -1, unresolved_count = 0;
    /* The unresolved count joins every reference against the nodes; counts
     * are kept between writes so that idle scrapes cost nothing. */
    if (reader == NULL || cache_totals(reader, &file_count, &node_count, err) != 0 ||
        cache_count_unresolved(reader, &unresolved_count, err) != 0)
        return -1;
    *files = file_count;
    *nodes = node_count;
    *unresolved = unresolved_count;
    pthread_mutex_lock(&workers->stats_lock);
    workers->stats_valid = true;
    workers->stats_epoch = epoch;
    workers->stats_files = file_count;
    workers->stats_nodes = node_count;
    workers->stats_unresolved = unresolved_count;
    pthread_mutex_unlock(&workers->stats_lock);
    return 0;
}

int workers_cache_position(struct workers *workers, long long *latest, char cache_id[64],
                           struct err *err)
{
    workers_refresh_reader(workers);
    struct cache *reader = workers_reader(workers, err);
    struct cache_change_bounds bounds;
    if (reader == NULL || cache_change_bounds(reader, &bounds, err) != 0)
        return -1;
    *latest = bounds.latest;
    memcpy(cache_id, bounds.cache_id, sizeof bounds.cache_id);
    return 0;
}

int workers_swap(struct workers *workers, const char *new_path, unsigned long *old_generation,
                 struct err *err)
{
    struct cache *replacement = NULL;
    /* Opened before the rename: what cannot be served is not put in place. */
    if (cache_open_read_only(new_path, &replacement, err) != 0)
        return -1;
    pthread_mutex_lock(&workers->writer_lock);
    if (rename(new_path, workers->config->db_path) != 0) {
        pthread_mutex_unlock(&workers->writer_lock);
        cache_close(replacement);
        return err_set(err, ERR_INTERNAL, "snapshot-failed", "cannot rename %s over %s: %s",
                       new_path, workers->config->db_path, strerror(errno));
    }
    /* Reopened under the served name (SQLite keeps the name a connection
     * was opened with); the checked connection stands in if that fails. */
    struct cache *reopened = NULL;
    if (cache_open_read_only(workers->config->db_path, &reopened, NULL) == 0) {
        cache_close(replacement);
        replacement = reopened;
    }
    cache_close(workers->writer);
    workers->writer = replacement;
    workers->data_version_known = false;
    *old_generation = atomic_fetch_add(&workers->db_generation, 1);
    pthread_mutex_unlock(&workers->writer_lock);
    rig_cache_clear(workers->rigs);
    atomic_fetch_add(&workers->write_epoch, 1);
    return 0;
}
