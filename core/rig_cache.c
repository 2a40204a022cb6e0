/*
 * rig_cache: a mutex-guarded hash of immutable entries with reference
 * counts, an LRU list for the memory bound, and a list of the files written
 * while each entry was being built, so that a build that read the old
 * version of a file is used once and not kept.
 */
#include "rig_cache.h"

#include <pthread.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

struct rig_cache_entry {
    char *key;
    void *value;
    rig_cache_free_fn free_value;
    size_t bytes;
    char **depends; /* sorted */
    size_t depend_count;
    unsigned refs; /* holders, plus one while in the table */
    bool ready;    /* built; false while a build runs */
    bool in_table;
    bool stale;     /* cleared while building: used once, not kept */
    char **written; /* while building: files written meanwhile */
    size_t written_count, written_capacity;
    struct rig_cache_entry *hash_next;
    struct rig_cache_entry *newer, *older; /* LRU, ready entries only */
};

struct rig_cache {
    pthread_mutex_t lock;
    pthread_cond_t built;
    size_t max_bytes, bytes;
    struct rig_cache_entry **buckets;
    size_t bucket_count; /* a power of two */
    size_t count;
    struct rig_cache_entry *newest, *oldest;
    struct rig_cache_stats stats;
};

static uint64_t hash_text(const char *text)
{
    uint64_t h = 1469598103934665603ull;
    for (const unsigned char *p = (const unsigned char *)text; *p; p++)
        h = (h ^ *p) * 1099511628211ull;
    return h;
}

int rig_cache_new(size_t max_bytes, struct rig_cache **out, struct err *err)
{
    struct rig_cache *rc = calloc(1, sizeof *rc);
    if (rc == NULL)
        return err_nomem(err);
    rc->bucket_count = 256;
    rc->buckets = calloc(rc->bucket_count, sizeof *rc->buckets);
    if (rc->buckets == NULL) {
        free(rc);
        return err_nomem(err);
    }
    pthread_mutex_init(&rc->lock, NULL);
    pthread_cond_init(&rc->built, NULL);
    rc->max_bytes = max_bytes;
    *out = rc;
    return 0;
}

static void entry_free(struct rig_cache_entry *e)
{
    if (e->value != NULL && e->free_value != NULL)
        e->free_value(e->value);
    for (size_t i = 0; i < e->depend_count; i++)
        free(e->depends[i]);
    free(e->depends);
    for (size_t i = 0; i < e->written_count; i++)
        free(e->written[i]);
    free(e->written);
    free(e->key);
    free(e);
}

static void unref(struct rig_cache_entry *e)
{
    if (--e->refs == 0)
        entry_free(e);
}

static void lru_unlink(struct rig_cache *rc, struct rig_cache_entry *e)
{
    if (e->newer != NULL)
        e->newer->older = e->older;
    else if (rc->newest == e)
        rc->newest = e->older;
    if (e->older != NULL)
        e->older->newer = e->newer;
    else if (rc->oldest == e)
        rc->oldest = e->newer;
    e->newer = e->older = NULL;
}

static void lru_push(struct rig_cache *rc, struct rig_cache_entry *e)
{
    e->older = rc->newest;
    e->newer = NULL;
    if (rc->newest != NULL)
        rc->newest->newer = e;
    rc->newest = e;
    if (rc->oldest == NULL)
        rc->oldest = e;
}

static struct rig_cache_entry **find_slot(struct rig_cache *rc, const char *key)
{
    struct rig_cache_entry **at = &rc->buckets[hash_text(key) & (rc->bucket_count - 1)];
    while (*at != NULL && strcmp((*at)->key, key) != 0)
        at = &(*at)->hash_next;
    return at;
}

/* Takes `e` out of the table (and the LRU); drops the table's reference. */
static void remove_entry(struct rig_cache *rc, struct rig_cache_entry *e)
{
    struct rig_cache_entry **at = find_slot(rc, e->key);
    if (*at == e)
        *at = e->hash_next;
    e->hash_next = NULL;
    if (e->ready) {
        lru_unlink(rc, e);
        rc->bytes -= e->bytes;
    }
    e->in_table = false;
    rc->count--;
    unref(e);
}

static void grow_table(struct rig_cache *rc)
{
    if (rc->count * 2 < rc->bucket_count)
        return;
    size_t size = rc->bucket_count * 2;
    struct rig_cache_entry **buckets = calloc(size, sizeof *buckets);
    if (buckets == NULL)
        return; /* longer chains, still correct */
    for (size_t b = 0; b < rc->bucket_count; b++) {
        struct rig_cache_entry *e = rc->buckets[b];
        while (e != NULL) {
            struct rig_cache_entry *next = e->hash_next;
            size_t at = hash_text(e->key) & (size - 1);
            e->hash_next = buckets[at];
            buckets[at] = e;
            e = next;
        }
    }
    free(rc->buckets);
    rc->buckets = buckets;
    rc->bucket_count = size;
}

static int compare_keys(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

static bool depends_on(const struct rig_cache_entry *e, const char *key)
{
    return e->depend_count > 0 &&
           bsearch(&key, e->depends, e->depend_count, sizeof *e->depends, compare_keys) != NULL;
}

void rig_cache_free(struct rig_cache *rc)
{
    if (rc == NULL)
        return;
    for (size_t b = 0; b < rc->bucket_count; b++) {
        struct rig_cache_entry *e = rc->buckets[b];
        while (e != NULL) {
            struct rig_cache_entry *next = e->hash_next;
            e->in_table = false;
            unref(e);
            e = next;
        }
    }
    free(rc->buckets);
    pthread_mutex_destroy(&rc->lock);
    pthread_cond_destroy(&rc->built);
    free(rc);
}

int rig_cache_get(struct rig_cache *rc, const char *key, struct cache *cache,
                  rig_cache_build_fn build, rig_cache_free_fn free_value, void *context,
                  struct rig_cache_entry **entry_out, const void **value, struct err *err)
{
    struct rig_cache_entry *e;
    pthread_mutex_lock(&rc->lock);
    for (;;) {
        e = *find_slot(rc, key);
        if (e == NULL)
            break;
        if (e->ready) {
            e->refs++;
            lru_unlink(rc, e);
            lru_push(rc, e);
            rc->stats.hits++;
            pthread_mutex_unlock(&rc->lock);
            *entry_out = e;
            *value = e->value;
            return 0;
        }
        /* Someone is building it: wait rather than build it twice. */
        pthread_cond_wait(&rc->built, &rc->lock);
    }
    e = calloc(1, sizeof *e);
    if (e == NULL || (e->key = strdup(key)) == NULL) {
        free(e);
        pthread_mutex_unlock(&rc->lock);
        return err_nomem(err);
    }
    e->free_value = free_value;
    e->refs = 2; /* the table's and ours */
    e->in_table = true;
    struct rig_cache_entry **at = find_slot(rc, key);
    *at = e;
    rc->count++;
    rc->stats.builds++;
    grow_table(rc);
    pthread_mutex_unlock(&rc->lock);

    void *built = NULL;
    size_t bytes = 0;
    char **depends = NULL;
    size_t depend_count = 0;
    int rc_build = build(context, cache, &built, &bytes, &depends, &depend_count, err);

    pthread_mutex_lock(&rc->lock);
    if (rc_build != 0) {
        remove_entry(rc, e);
        pthread_cond_broadcast(&rc->built);
        pthread_mutex_unlock(&rc->lock);
        unref(e);
        for (size_t i = 0; i < depend_count; i++)
            free(depends[i]);
        free(depends);
        return -1;
    }
    e->value = built;
    e->bytes = bytes + sizeof *e + strlen(key);
    e->depends = depends;
    e->depend_count = depend_count;
    qsort(e->depends, e->depend_count, sizeof *e->depends, compare_keys);
    bool stale = e->stale;
    for (size_t i = 0; i < e->written_count && !stale; i++)
        stale = depends_on(e, e->written[i]);
    if (stale || e->bytes > rc->max_bytes) {
        /* Read before a write landed, or too big to keep: used once. */
        remove_entry(rc, e);
    } else {
        e->ready = true;
        lru_push(rc, e);
        rc->bytes += e->bytes;
        while (rc->bytes > rc->max_bytes && rc->oldest != NULL && rc->oldest != e) {
            rc->stats.evictions++;
            remove_entry(rc, rc->oldest);
        }
    }
    pthread_cond_broadcast(&rc->built);
    pthread_mutex_unlock(&rc->lock);
    *entry_out = e;
    *value = e->value;
    return 0;
}

void rig_cache_release(struct rig_cache *rc, struct rig_cache_entry *entry)
{
    if (entry == NULL)
        return;
    pthread_mutex_lock(&rc->lock);
    unref(entry);
    pthread_mutex_unlock(&rc->lock);
}

static void note_written(struct rig_cache_entry *e, const char *key)
{
    if (e->written_count == e->written_capacity) {
        size_t capacity = e->written_capacity == 0 ? 8 : e->written_capacity * 2;
        char **bigger = realloc(e->written, capacity * sizeof *bigger);
        if (bigger == NULL)
            return;
        e->written = bigger;
        e->written_capacity = capacity;
    }
    char *copy = strdup(key);
    if (copy != NULL)
        e->written[e->written_count++] = copy;
}

void rig_cache_file_written(void *context, const char *path_key, const char *const *touched_keys,
                            size_t touched_count)
{
    struct rig_cache *rc = context;
    if (rc == NULL)
        return;
    pthread_mutex_lock(&rc->lock);
    for (size_t b = 0; b < rc->bucket_count; b++) {
        struct rig_cache_entry *e = rc->buckets[b];
        while (e != NULL) {
            struct rig_cache_entry *next = e->hash_next;
            if (!e->ready) {
                note_written(e, path_key);
                for (size_t i = 0; i < touched_count; i++)
                    note_written(e, touched_keys[i]);
            } else {
                bool stale = depends_on(e, path_key);
                for (size_t i = 0; i < touched_count && !stale; i++)
                    stale = depends_on(e, touched_keys[i]);
                if (stale) {
                    rc->stats.invalidations++;
                    remove_entry(rc, e);
                }
            }
            e = next;
        }
    }
    pthread_mutex_unlock(&rc->lock);
}

void rig_cache_clear(struct rig_cache *rc)
{
    pthread_mutex_lock(&rc->lock);
    for (size_t b = 0; b < rc->bucket_count; b++) {
        struct rig_cache_entry *e = rc->buckets[b];
        while (e != NULL) {
            struct rig_cache_entry *next = e->hash_next;
            if (e->ready) {
                rc->stats.invalidations++;
                remove_entry(rc, e);
            } else {
                e->stale = true;
            }
            e = next;
        }
    }
    pthread_mutex_unlock(&rc->lock);
}

void rig_cache_stats(struct rig_cache *rc, struct rig_cache_stats *out)
{
    pthread_mutex_lock(&rc->lock);
    *out = rc->stats;
    out->entries = rc->count;
    out->bytes = rc->bytes;
    pthread_mutex_unlock(&rc->lock);
}
