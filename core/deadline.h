/*
 * deadline: a point in time (CLOCK_MONOTONIC) after which a query gives up,
 * checked inside the long loops of hierarchy walks and rig compiles so that
 * no request holds a worker past its budget, however deep its hierarchy.
 *
 * A deadline is a value: the caller starts one per request and passes a
 * pointer down (NULL means none). Checking reads the clock (a vDSO call,
 * some 20 ns), so loops that do little per step check every few hundred
 * steps.
 */
#ifndef DSOND_DEADLINE_H
#define DSOND_DEADLINE_H

#include <stdbool.h>
#include <time.h>

#include "err.h"

struct deadline {
    struct timespec at; /* CLOCK_MONOTONIC */
    double seconds;     /* the budget it was started with, for messages */
    bool set;           /* false: no deadline */
};

/* A deadline `seconds` from now; none when `seconds` is not above 0 (or not finite). */
void deadline_start(struct deadline *d, double seconds);

/* True once the deadline has passed; false for NULL or none. */
bool deadline_passed(const struct deadline *d);

/*
 * 0 while time remains (and for NULL or none); once passed, -1 with
 * ERR_UNAVAILABLE "query-timeout" (the request took longer than its
 * --query-timeout; a retry may find the rig compiled, or may not). Once the
 * process is stopping (stop.h), -1 with ERR_UNAVAILABLE "draining", for
 * NULL or none too.
 */
int deadline_check(const struct deadline *d, struct err *err);

#endif
