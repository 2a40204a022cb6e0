/*
 * test_pipeline: items prepared on worker threads are taken in order, each
 * once; at most `window` results wait; a stop drops what was not taken.
 */
#include <pthread.h>
#include <stdatomic.h>
#include <stdlib.h>
#include <unistd.h>

#include "harness.h"
#include "pipeline.h"

#define ITEMS 2000

struct counts {
    atomic_int prepared[ITEMS];
    int taken[ITEMS];
    size_t next_taken;
    bool in_order;
    atomic_int in_flight, most_in_flight;
    size_t stop_at;
    atomic_int dropped;
    int idles;
};

static void prepare(void *ctx, size_t index, void **result)
{
    struct counts *c = ctx;
    atomic_fetch_add(&c->prepared[index], 1);
    int now = atomic_fetch_add(&c->in_flight, 1) + 1;
    int most = atomic_load(&c->most_in_flight);
    while (now > most && !atomic_compare_exchange_weak(&c->most_in_flight, &most, now))
        ;
    if (index % 97 == 0)
        usleep(1000); /* some items are slow: later ones finish first */
    size_t *value = malloc(sizeof *value);
    *value = index;
    *result = value;
}

static bool take(void *ctx, size_t index, void *result, bool more_ready)
{
    (void)more_ready;
    struct counts *c = ctx;
    size_t *value = result;
    if (value == NULL || *value != index || index != c->next_taken)
        c->in_order = false;
    c->next_taken = index + 1;
    c->taken[index]++;
    atomic_fetch_sub(&c->in_flight, 1);
    free(value);
    return index + 1 != c->stop_at;
}

static void drop(void *ctx, void *result)
{
    struct counts *c = ctx;
    atomic_fetch_add(&c->dropped, 1);
    atomic_fetch_sub(&c->in_flight, 1);
    free(result);
}

static void idle(void *ctx)
{
    ((struct counts *)ctx)->idles++;
}

static struct counts *fresh(void)
{
    struct counts *c = calloc(1, sizeof *c);
    c->in_order = true;
    return c;
}

TEST(every_item_is_taken_once_in_order_on_workers)
{
    struct counts *c = fresh();
    static const struct pipeline_fns fns = {prepare, take, drop, idle};
    CHECK_INT(pipeline_run(ITEMS, 3, 6, &fns, c, NULL), 0);
    CHECK(c->in_order);
    for (size_t i = 0; i < ITEMS; i++) {
        CHECK_INT(atomic_load(&c->prepared[i]), 1);
        CHECK_INT(c->taken[i], 1);
    }
    /* The window bounds what waits to be taken (plus the one being taken). */
    CHECK_MSG(atomic_load(&c->most_in_flight) <= 7, "%d results at once",
              atomic_load(&c->most_in_flight));
    CHECK_INT(atomic_load(&c->dropped), 0);
    free(c);
}

TEST(a_stop_drops_what_was_prepared_and_not_taken)
{
    struct counts *c = fresh();
    c->stop_at = 500;
    static const struct pipeline_fns fns = {prepare, take, drop, NULL};
    CHECK_INT(pipeline_run(ITEMS, 2, 8, &fns, c, NULL), 0);
    CHECK_INT(c->next_taken, 500);
    int prepared = 0;
    for (size_t i = 0; i < ITEMS; i++)
        prepared += atomic_load(&c->prepared[i]);
    /* Everything prepared was either taken or dropped: nothing leaks. */
    CHECK_INT(prepared, 500 + atomic_load(&c->dropped));
    CHECK(prepared <= 500 + 8);
    CHECK_INT(atomic_load(&c->in_flight), 0);
    free(c);
}

TEST(without_workers_it_runs_inline)
{
    struct counts *c = fresh();
    static const struct pipeline_fns fns = {prepare, take, drop, idle};
    CHECK_INT(pipeline_run(100, 0, 4, &fns, c, NULL), 0);
    CHECK(c->in_order);
    CHECK_INT(c->next_taken, 100);
    CHECK_INT(atomic_load(&c->most_in_flight), 1);
    CHECK(pipeline_workers(1) == 1);
    CHECK(pipeline_workers(0) == 0);
    free(c);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "pipeline");
}
