/*
 * api_changes: the change feed and its long poll. The wait is counted from
 * the first call; a wake-up before it (any write, or another process's)
 * reads the feed again, and parks again when there is still nothing new.
 */
#include "api_changes.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "catalog.h"

/* What a parked long poll keeps between its calls. */
struct changes_wait {
    const struct api_services *services;
    double deadline; /* monotonic seconds */
    bool has_slot;   /* holds one of --max-change-waiters */
};

static double now_seconds(void)
{
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)now.tv_sec + (double)now.tv_nsec / 1e9;
}

static void wait_free(void *state)
{
    struct changes_wait *wait = state;
    if (wait == NULL)
        return;
    if (wait->has_slot)
        api_slot_give(wait->services, API_SLOT_CHANGE_WAITER);
    free(wait);
}

/* `wait`: decimal digits of whole seconds, cut to `max`; absent is 0. */
static int parse_wait(const char *text, unsigned max, unsigned *out, struct err *err)
{
    *out = 0;
    if (text == NULL || text[0] == '\0')
        return 0;
    unsigned long long value = 0;
    for (const char *p = text; *p != '\0'; p++) {
        if (*p < '0' || *p > '9' || value > 1000000000ull) {
            err_set(err, ERR_INVALID, "invalid-parameter",
                    "wait \"%.40s\" must be whole seconds in decimal digits", text);
            err_set_field(err, "wait");
            return -1;
        }
        value = value * 10 + (unsigned)(*p - '0');
    }
    *out = value > max ? max : (unsigned)value;
    return 0;
}

void api_changes_get(const struct api_request *request, struct api_reply *reply)
{
    struct err err;
    json_t *answer = NULL;
    bool caught_up = false;
    unsigned wait_seconds = 0;
    struct changes_wait *wait = *request->state;
    err_init(&err);
    /* Parameters are checked on the first call; a resumed one has them. */
    if (wait == NULL && parse_wait(api_query_arg(request, "wait"),
                                   request->config->max_changes_wait, &wait_seconds, &err) != 0)
        goto fail;
    struct cache *reader = api_reader(request, &err);
    if (reader == NULL ||
        catalog_changes(reader, api_query_arg(request, "since"), api_query_arg(request, "limit"),
                        &answer, &caught_up, &err) != 0)
        goto fail;
    double now = now_seconds();
    bool waiting =
        caught_up && !request->draining && (wait != NULL ? now < wait->deadline : wait_seconds > 0);
    if (!waiting) {
        api_reply_json(reply, 200, answer);
        err_free(&err);
        return;
    }
    json_decref(answer);
    if (wait == NULL) {
        wait = calloc(1, sizeof *wait);
        if (wait == NULL) {
            err_nomem(&err);
            goto fail;
        }
        wait->services = request->services;
        wait->deadline = now + wait_seconds;
        *request->state = wait;
        *request->state_free = wait_free;
        if (!api_slot_take(request->services, API_SLOT_CHANGE_WAITER)) {
            err_set(&err, ERR_UNAVAILABLE, "too-many-waiters",
                    "%u long polls wait already (--max-change-waiters); retry, or poll "
                    "without wait",
                    request->config->max_change_waiters);
            api_reply_error(reply, &err);
            api_reply_header(reply, "Retry-After", "1");
            err_free(&err);
            return;
        }
        wait->has_slot = true;
    }
    api_reply_park(reply, wait->deadline - now);
    err_free(&err);
    return;
fail:
    api_reply_error(reply, &err);
    err_free(&err);
}
