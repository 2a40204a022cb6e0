/*
 * rig_cache: compiled rigs (and other values built from the cache, such as
 * parsed pose presets) kept in memory, shared by concurrent queries.
 *
 * An entry is keyed by text and remembers the path keys of the files it
 * was built from (and of files it looked for and did not find). A write to
 * a file (cache_write_listener_fn, see rig_cache_file_written) drops every
 * entry that depends on it or on a file the written one refers to, so the
 * next query builds again from the new version; nothing else is dropped.
 * Entries are immutable; many threads read one at a time. A value is built
 * once even when many requests want it at the same moment: the others wait
 * for it. Memory is bounded: past `max_bytes` the least recently used
 * entries go.
 */
#ifndef DSOND_RIG_CACHE_H
#define DSOND_RIG_CACHE_H

#include <stddef.h>

#include "cache.h"
#include "err.h"

struct rig_cache;
struct rig_cache_entry;

/*
 * Builds the value of a missing entry with `cache` (a read connection).
 * *value is new (freed with the free function given to rig_cache_get),
 * *bytes its size, *depends a new sorted array of new path keys (*count of
 * them; the entry takes them over). Returns 0 or -1 with err set.
 */
typedef int (*rig_cache_build_fn)(void *context, struct cache *cache, void **value, size_t *bytes,
                                  char ***depends, size_t *depend_count, struct err *err);
typedef void (*rig_cache_free_fn)(void *value);

/* A new, empty cache holding at most `max_bytes` (0: nothing is kept, every
 * query builds its own). *out is new (rig_cache_free). */
int rig_cache_new(size_t max_bytes, struct rig_cache **out, struct err *err);

/* Releases everything; entries still held are freed when released. Accepts NULL. */
void rig_cache_free(struct rig_cache *rig_cache);

/*
 * The value at `key`: kept, or built now with `build`. *value stays valid
 * until rig_cache_release(*entry). Errors: those of `build` (not kept, so
 * the next request tries again); ERR_INTERNAL.
 */
int rig_cache_get(struct rig_cache *rig_cache, const char *key, struct cache *cache,
                  rig_cache_build_fn build, rig_cache_free_fn free_value, void *context,
                  struct rig_cache_entry **entry, const void **value, struct err *err);

/* Lets go of an entry from rig_cache_get. Accepts NULL. */
void rig_cache_release(struct rig_cache *rig_cache, struct rig_cache_entry *entry);

/*
 * A cache_write_listener_fn (context = the rig_cache): file `path_key` was
 * stored or deleted; `touched_keys` are the files its new version refers to.
 */
void rig_cache_file_written(void *context, const char *path_key, const char *const *touched_keys,
                            size_t touched_count);

/* Drops every entry (the cache was written by someone who does not tell
 * the listener); entries in use stay valid until released. */
void rig_cache_clear(struct rig_cache *rig_cache);

struct rig_cache_stats {
    size_t entries;
    size_t bytes;
    unsigned long long hits;
    unsigned long long builds;
    unsigned long long invalidations; /* entries dropped because a file changed */
    unsigned long long evictions;     /* entries dropped for memory */
};
void rig_cache_stats(struct rig_cache *rig_cache, struct rig_cache_stats *out);

#endif
