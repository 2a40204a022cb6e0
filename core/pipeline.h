/*
 * pipeline: work on many items with every core, results taken in order.
 *
 * Ingesting many files is parsing (which any thread can do, side by side)
 * then storing (which the one writer does, one file at a time, in the
 * order the files were given). pipeline_run runs `prepare` for the items
 * on worker threads, and `take` for each result on the calling thread, in
 * item order, as soon as it is ready. At most `window` results wait to be
 * taken, so memory is bounded by that many prepared items, however many
 * items there are.
 */
#ifndef DSOND_PIPELINE_H
#define DSOND_PIPELINE_H

#include <stdbool.h>
#include <stddef.h>

#include "err.h"

struct pipeline_fns {
    /* On a worker thread: prepares item `index`; *result (owned by the
     * pipeline until taken) may be NULL. Must be thread-safe. */
    void (*prepare)(void *ctx, size_t index, void **result);
    /* On the caller's thread, in order: takes (and owns) the result of
     * item `index`; `more_ready` says whether the next result is ready
     * already (a writer can keep its transaction open for it). Returns
     * false to stop the run: items not yet taken are dropped. */
    bool (*take)(void *ctx, size_t index, void *result, bool more_ready);
    /* Frees a result that was prepared but never taken (after a stop). */
    void (*drop)(void *ctx, void *result);
    /* Optional, on the caller's thread: the next result has not come for
     * PIPELINE_IDLE_MS (a writer should not hold its lock while it waits). */
    void (*idle)(void *ctx);
};

#define PIPELINE_IDLE_MS 5

/* Worker threads for `count` items: the online CPUs, at most `count`,
 * capped at 64; 0 means none (prepare on the caller's thread). */
unsigned pipeline_workers(size_t count);

/*
 * Runs the items 0 .. count-1. With `workers` 0 (or when threads cannot
 * be started) everything runs on the calling thread, item after item.
 * Returns 0, or -1 (ERR_INTERNAL "out-of-memory") when it could not even
 * start; a stop asked by take is not an error.
 */
int pipeline_run(size_t count, unsigned workers, size_t window, const struct pipeline_fns *fns,
                 void *ctx, struct err *err);

#endif
