/*
 * workers: the cache connections of a server. One writer connection, behind
 * a lock, through which every write of this process goes (so that its
 * listener sees every change a compiled rig could depend on); one reader
 * connection per thread, opened on first use, whose misses ingest the file
 * through the writer. Also what depends on the writer's contents: the
 * compiled rigs, the disk reserve, the write epoch /metrics reuses counts
 * by, and the generation of the cache file a follower swapped in.
 */
#ifndef DSOND_WORKERS_H
#define DSOND_WORKERS_H

#include <stdbool.h>

#include "cache.h"
#include "config.h"
#include "err.h"
#include "rig_cache.h"
#include "roots.h"

struct workers;

/*
 * Opens the writer (read-only on a read-only server, where nothing is
 * ingested and there is no reserve), the reserve and the rig cache.
 * `config` and `roots` are borrowed and must outlive *out (new,
 * workers_free). `changed` (may be NULL) is called with `context` after
 * every write that commits through the writer. Errors: the cache's
 * ("cache-open", ...), the reserve's, ERR_INTERNAL "internal" (no thread
 * key), out of memory; nothing is left open.
 */
int workers_open(const struct config *config, struct roots *roots, void (*changed)(void *context),
                 void *context, struct workers **out, struct err *err);

/* Closes the writer and frees what workers_open made. Readers of threads
 * still running must be gone. Accepts NULL. */
void workers_free(struct workers *workers);

/*
 * The calling thread's read connection, opened on first use: owned by the
 * thread (closed when it ends), borrowed by the caller for the request.
 * NULL with `err` set when it cannot be opened.
 */
struct cache *workers_reader(struct workers *workers, struct err *err);

/* At a request's start: a reader opened on a cache file that a follower
 * has swapped out since is closed, to be opened on the new one. */
void workers_refresh_reader(struct workers *workers);

/* The writer, locked (borrowed until workers_writer_unlock). Cannot fail. */
struct cache *workers_writer_lock(struct workers *workers);
void workers_writer_unlock(struct workers *workers);

/*
 * The writer connection's data_version (it moves with every commit of
 * another connection), asked without waiting: -1 when a write holds the
 * writer or the cache did not answer.
 */
int workers_writer_version(struct workers *workers, long long *version);

/* The compiled rigs (borrowed), dropped first when another process wrote
 * the cache (looked at once a second at most). */
struct rig_cache *workers_rigs(struct workers *workers);

/* Drops every compiled rig (a swapped file's, say). Cannot fail. */
void workers_drop_rigs(struct workers *workers);

/* The compiled rigs' counters, without looking for outside writes. */
void workers_rig_stats(struct workers *workers, struct rig_cache_stats *stats);

/* The disk reserve (borrowed; NULL on a read-only server). */
struct reserve *workers_reserve(struct workers *workers);

/* A write committed outside the writer's listener's sight (a handler's, a
 * scan's report): counts are recounted at the next scrape. */
void workers_note_write(struct workers *workers);

/* The cache file generation: 0 at the start, one more at each swap. */
unsigned long workers_generation(struct workers *workers);

/*
 * Files, nodes and unresolved references of the cache, recounted only
 * after a write. -1 with `err` set when the cache does not answer.
 */
int workers_totals(struct workers *workers, long long *files, long long *nodes,
                   long long *unresolved, struct err *err);

/* The change feed's position of the served cache (its latest sequence and
 * cache id), read through the calling thread's reader. Errors: the cache's. */
int workers_cache_position(struct workers *workers, long long *latest, char cache_id[64],
                           struct err *err);

/*
 * A follower's swap: `new_path` (a complete cache file) is opened, renamed
 * over the served one, and becomes the writer; readers are reopened at
 * their next request, compiled rigs are dropped. *old_generation is the
 * generation swapped out. Errors: the cache's (nothing changed),
 * ERR_INTERNAL "snapshot-failed" (the rename failed; the old file is still
 * served).
 */
int workers_swap(struct workers *workers, const char *new_path, unsigned long *old_generation,
                 struct err *err);

#endif
