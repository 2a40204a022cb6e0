/*
 * stop: the process-wide request that long work give up, made once by a
 * server whose drain time is running out (SIGTERM). What runs then (an
 * ingest being parsed or stored, a delete, a transform query) fails with
 * ERR_UNAVAILABLE "draining" and leaves the cache as it was, so that its
 * client hears 503 draining within the drain time instead of nothing at
 * all when the process exits. A write that has committed is not undone:
 * the request is only asked to stop before it commits.
 *
 * One flag for the process rather than one per request: a process stops
 * once, and everything it is still doing then is what has to stop.
 * Thread-safe; checking is one atomic load.
 */
#ifndef DSOND_STOP_H
#define DSOND_STOP_H

#include <stdbool.h>

#include "err.h"

/* From now on stop_requested is true. Cannot fail; never undone. */
void stop_request(void);

/* Whether stop_request was called. */
bool stop_requested(void);

/*
 * 0 while no stop is requested; then -1 with ERR_UNAVAILABLE "draining"
 * (dsond is shutting down; nothing of the request was stored; retry it
 * against another instance or after the restart).
 */
int stop_check(struct err *err);

#endif
