/*
 * stop: the process-wide give-up flag (see stop.h).
 */
#include "stop.h"

#include <stdatomic.h>

static atomic_bool requested;

void stop_request(void)
{
    atomic_store(&requested, true);
}

bool stop_requested(void)
{
    return atomic_load_explicit(&requested, memory_order_relaxed);
}

int stop_check(struct err *err)
{
    if (!stop_requested())
        return 0;
    return err_set(err, ERR_UNAVAILABLE, "draining",
                   "dsond is shutting down and gave up on this request before it changed "
                   "anything; retry it once the service is back");
}
