/*
 * pipeline: a fixed set of workers that claim items in order, a ring of
 * `window` result slots, and the caller's thread taking results in order.
 * A worker claims item i only when slot i % window is free (the caller
 * has taken item i - window), which is what bounds memory.
 */
#include "pipeline.h"

#include <pthread.h>
#include <stdlib.h>
#include <time.h>
#include <unistd.h>

struct slot {
    void *result;
    bool ready;
};

struct run {
    const struct pipeline_fns *fns;
    void *ctx;
    size_t count, window;
    pthread_mutex_t lock;
    pthread_cond_t changed;
    size_t next;  /* next item to claim */
    size_t taken; /* items taken by the caller */
    bool stop;
    struct slot *slots;
};

unsigned pipeline_workers(size_t count)
{
    long cpus = sysconf(_SC_NPROCESSORS_ONLN);
    if (cpus < 1)
        cpus = 1;
    if (cpus > 64)
        cpus = 64;
    return count < (size_t)cpus ? (unsigned)count : (unsigned)cpus;
}

static void *worker(void *arg)
{
    struct run *r = arg;
    pthread_mutex_lock(&r->lock);
    for (;;) {
        while (!r->stop && r->next < r->count && r->next - r->taken >= r->window)
            pthread_cond_wait(&r->changed, &r->lock);
        if (r->stop || r->next >= r->count)
            break;
        size_t index = r->next++;
        pthread_mutex_unlock(&r->lock);
        void *result = NULL;
        r->fns->prepare(r->ctx, index, &result);
        pthread_mutex_lock(&r->lock);
        struct slot *slot = &r->slots[index % r->window];
        slot->result = result;
        slot->ready = true;
        pthread_cond_broadcast(&r->changed);
    }
    pthread_mutex_unlock(&r->lock);
    return NULL;
}

static void run_inline(size_t count, const struct pipeline_fns *fns, void *ctx)
{
    for (size_t i = 0; i < count; i++) {
        void *result = NULL;
        fns->prepare(ctx, i, &result);
        if (!fns->take(ctx, i, result, false))
            return;
    }
}

int pipeline_run(size_t count, unsigned workers, size_t window, const struct pipeline_fns *fns,
                 void *ctx, struct err *err)
{
    if (count == 0)
        return 0;
    if (workers == 0 || count == 1) {
        run_inline(count, fns, ctx);
        return 0;
    }
    if (window < workers)
        window = workers;
    struct run r = {.fns = fns, .ctx = ctx, .count = count, .window = window};
    pthread_t *threads = calloc(workers, sizeof *threads);
    r.slots = calloc(window, sizeof *r.slots);
    if (threads == NULL || r.slots == NULL) {
        free(threads);
        free(r.slots);
        return err_nomem(err);
    }
    pthread_mutex_init(&r.lock, NULL);
    pthread_cond_init(&r.changed, NULL);
    unsigned started = 0;
    for (; started < workers; started++)
        if (pthread_create(&threads[started], NULL, worker, &r) != 0)
            break;
    if (started == 0) {
        free(threads);
        free(r.slots);
        pthread_mutex_destroy(&r.lock);
        pthread_cond_destroy(&r.changed);
        run_inline(count, fns, ctx);
        return 0;
    }

    pthread_mutex_lock(&r.lock);
    for (size_t i = 0; i < count && !r.stop; i++) {
        struct slot *slot = &r.slots[i % window];
        if (!slot->ready && fns->idle != NULL) {
            struct timespec until;
            clock_gettime(CLOCK_REALTIME, &until);
            until.tv_nsec += PIPELINE_IDLE_MS * 1000000L;
            if (until.tv_nsec >= 1000000000L) {
                until.tv_sec++;
                until.tv_nsec -= 1000000000L;
            }
            while (!slot->ready && pthread_cond_timedwait(&r.changed, &r.lock, &until) == 0)
                ;
            if (!slot->ready) {
                pthread_mutex_unlock(&r.lock);
                fns->idle(ctx);
                pthread_mutex_lock(&r.lock);
            }
        }
        while (!slot->ready)
            pthread_cond_wait(&r.changed, &r.lock);
        void *result = slot->result;
        slot->result = NULL;
        slot->ready = false;
        bool more = i + 1 < count && r.slots[(i + 1) % window].ready;
        pthread_mutex_unlock(&r.lock);
        bool go_on = fns->take(ctx, i, result, more);
        pthread_mutex_lock(&r.lock);
        r.taken = i + 1;
        if (!go_on)
            r.stop = true;
        pthread_cond_broadcast(&r.changed);
    }
    r.stop = true;
    pthread_cond_broadcast(&r.changed);
    pthread_mutex_unlock(&r.lock);
    for (unsigned t = 0; t < started; t++)
        pthread_join(threads[t], NULL);
    /* Results prepared past a stop were never taken. */
    for (size_t w = 0; w < window; w++)
        if (r.slots[w].ready && fns->drop != NULL)
            fns->drop(ctx, r.slots[w].result);
    free(threads);
    free(r.slots);
    pthread_mutex_destroy(&r.lock);
    pthread_cond_destroy(&r.changed);
    return 0;
}
