/*
 * follow: a read replica's view of its writer. A thread long-polls the
 * writer's change feed (GET /v1/changes?since=LATEST&wait=...) from the
 * position of the cache it serves; when the writer has moved on (a newer
 * sequence number, or another cache_id: a rebuilt writer), it downloads a
 * whole snapshot (GET /v1/snapshot) beside the served file, checks it, and
 * has the server swap it in. Snapshots are fetched at most once per
 * `interval` seconds, however often the writer changes: a burst of uploads
 * costs one download. Failures are logged and retried with a growing
 * pause (1 s to 30 s); the replica goes on serving what it has.
 *
 * The same download is `dsond snapshot --from URL`, which an init
 * container runs to start a replica.
 */
#ifndef DSOND_FOLLOW_H
#define DSOND_FOLLOW_H

#include <stdbool.h>
#include <stddef.h>

#include "cache.h"
#include "err.h"

/* Seconds a follower's long poll asks to wait (the writer cuts it to its
 * --max-changes-wait), and how long after that it gives up on an answer. */
#define FOLLOW_WAIT_SECONDS 25
#define FOLLOW_IDLE_SECONDS 60.0

struct follow_hooks {
    /* The served cache's latest sequence number and cache id. */
    int (*position)(void *context, long long *latest, char cache_id[64], struct err *err);
    /* Swap the checked cache file at `new_path` in (it is renamed away). */
    int (*swap)(void *context, const char *new_path, struct err *err);
    void *context;
};

struct follow;

/* Starts following `url` (http://HOST:PORT; copied) for the cache at
 * `db_path` (borrowed). *out is new (follow_stop). Errors: ERR_INTERNAL
 * "internal" (no thread), out of memory. */
int follow_start(const char *url, const char *db_path, unsigned long long max_bytes,
                 unsigned interval, const struct follow_hooks *hooks, struct follow **out,
                 struct err *err);

/* What a follower has done so far, for /metrics. */
struct follow_stats {
    unsigned long long applied;  /* snapshots downloaded and swapped in */
    unsigned long long failures; /* rounds (a poll, a download, a swap) that failed */
    bool failing;                /* the last round failed: the writer is not followed now */
};
/* Thread-safe; cannot fail. */
void follow_stats(const struct follow *follow, struct follow_stats *out);

/* Stops the thread (a download in progress is cut within a quarter of a
 * second) and frees `follow`. Accepts NULL. */
void follow_stop(struct follow *follow);

/*
 * Downloads `url`/v1/snapshot into a new temporary file in the folder of
 * `db_path`, and checks that it is a whole dsond cache of this schema
 * (cache_open_read_only; its size is its page count times its page size).
 * On success `temp_path` (`temp_size` bytes) names the file, the caller's
 * to rename or remove, and *info says what it holds. Errors: fetch_get's;
 * ERR_UNAVAILABLE "snapshot-failed" (the writer answered other than 200:
 * the status and its problem code are in the detail), ERR_INTERNAL
 * "snapshot-failed" (a file that is not a whole cache; it is removed),
 * cache_open_read_only's.
 */
int follow_download(const char *url, const char *db_path, unsigned long long max_bytes,
                    bool (*cancelled)(void *), void *context, char *temp_path, size_t temp_size,
                    struct cache_snapshot_info *info, struct err *err);

#endif
