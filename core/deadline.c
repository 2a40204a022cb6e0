/*
 * deadline: per-request time budgets (see deadline.h).
 */
#include "deadline.h"

#include <math.h>

#include "stop.h"

void deadline_start(struct deadline *d, double seconds)
{
    d->set = false;
    d->seconds = seconds;
    if (!(seconds > 0) || !isfinite(seconds))
        return;
    clock_gettime(CLOCK_MONOTONIC, &d->at);
    double whole = floor(seconds);
    /* Past a year the budget is no budget: keep time_t arithmetic safe. */
    if (whole > 365.0 * 86400.0)
        return;
    d->at.tv_sec += (time_t)whole;
    d->at.tv_nsec += (long)((seconds - whole) * 1e9);
    if (d->at.tv_nsec >= 1000000000L) {
        d->at.tv_sec++;
        d->at.tv_nsec -= 1000000000L;
    }
    d->set = true;
}

bool deadline_passed(const struct deadline *d)
{
    if (d == NULL || !d->set)
        return false;
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return now.tv_sec > d->at.tv_sec ||
           (now.tv_sec == d->at.tv_sec && now.tv_nsec >= d->at.tv_nsec);
}

int deadline_check(const struct deadline *d, struct err *err)
{
    /* A stopping process gives up every query, whatever its budget. */
    if (stop_check(err) != 0)
        return -1;
    if (!deadline_passed(d))
        return 0;
    return err_set(err, ERR_UNAVAILABLE, "query-timeout",
                   "the query did not finish within %g s (query_timeout)", d->seconds);
}
