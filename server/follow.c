/*
 * follow: the follower thread, and the snapshot download it shares with
 * `dsond snapshot`.
 */
#include "follow.h"

#include <errno.h>
#include <jansson.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "fetch.h"
#include "log.h"

/* A change-feed answer is small (one change asked for); more is not one. */
#define FOLLOW_FEED_MAX_BYTES (1024 * 1024)
#define FOLLOW_BACKOFF_MAX    30.0

struct follow {
    char *url;
    const char *db_path;
    unsigned long long max_bytes;
    unsigned interval;
    struct follow_hooks hooks;
    pthread_t thread;
    pthread_mutex_t lock;
    pthread_cond_t wake;
    _Atomic bool stopping;
    _Atomic unsigned long long applied, failures;
    _Atomic bool failing;
};

static double now_seconds(void)
{
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)now.tv_sec + (double)now.tv_nsec / 1e9;
}

static bool follow_cancelled(void *context)
{
    struct follow *follow = context;
    return atomic_load(&follow->stopping);
}

/* Sleeps `seconds`, or less when stopped. */
static void pause_for(struct follow *follow, double seconds)
{
    struct timespec until;
    clock_gettime(CLOCK_MONOTONIC, &until);
    until.tv_sec += (time_t)seconds;
    until.tv_nsec += (long)((seconds - (double)(time_t)seconds) * 1e9);
    if (until.tv_nsec >= 1000000000L) {
        until.tv_sec++;
        until.tv_nsec -= 1000000000L;
    }
    pthread_mutex_lock(&follow->lock);
    while (!atomic_load(&follow->stopping) &&
           pthread_cond_timedwait(&follow->wake, &follow->lock, &until) != ETIMEDOUT)
        continue;
    pthread_mutex_unlock(&follow->lock);
}

int follow_download(const char *url, const char *db_path, unsigned long long max_bytes,
                    bool (*cancelled)(void *), void *context, char *temp_path, size_t temp_size,
                    struct cache_snapshot_info *info, struct err *err)
{
    struct fetch_answer answer;
    struct cache *copy = NULL;
    int rc = -1;
    const char *slash = strrchr(db_path, '/');
    int n = snprintf(temp_path, temp_size, "%.*s/.dsond-fetch-XXXXXX",
                     slash != NULL ? (int)(slash - db_path) : 1, slash != NULL ? db_path : ".");
    if (n < 0 || (size_t)n >= temp_size)
        return err_set(err, ERR_INTERNAL, "snapshot-failed",
                       "the cache's folder name is too long for a file beside it");
    int fd = mkstemp(temp_path);
    if (fd < 0)
        return err_set(err, ERR_INTERNAL, "snapshot-failed",
                       "cannot create a file beside the cache (%s): %s", temp_path,
                       strerror(errno));
    if (fetch_get(url, "/v1/snapshot", fd, max_bytes, FOLLOW_IDLE_SECONDS, cancelled, context,
                  &answer, err) != 0)
        goto out;
    if (answer.status != 200) {
        err_set(err, ERR_UNAVAILABLE, "snapshot-failed", "%s/v1/snapshot answered %u; see its log",
                url, answer.status);
        goto out;
    }
    if (fsync(fd) != 0) {
        err_set(err, ERR_INTERNAL, "snapshot-failed", "cannot write %s: %s", temp_path,
                strerror(errno));
        goto out;
    }
    /* A whole cache, of this schema: it opens read-only, and its header's
     * size is the file's. */
    struct stat file;
    long long bytes = 0;
    struct cache_change_bounds bounds;
    if (cache_open_read_only(temp_path, &copy, err) != 0 ||
        cache_file_bytes(copy, &bytes, err) != 0 || cache_change_bounds(copy, &bounds, err) != 0)
        goto out;
    if (fstat(fd, &file) != 0 || (long long)file.st_size != bytes) {
        err_set(err, ERR_INTERNAL, "snapshot-failed",
                "the snapshot has %lld bytes where its header says %lld: cut short",
                (long long)file.st_size, bytes);
        goto out;
    }
    info->latest = bounds.latest;
    memcpy(info->cache_id, bounds.cache_id, sizeof info->cache_id);
    info->bytes = bytes;
    rc = 0;
out:
    cache_close(copy);
    fetch_answer_free(&answer);
    close(fd);
    if (rc != 0)
        unlink(temp_path);
    return rc;
}

/* Whether the writer's feed says the served cache is behind (or not its). */
static bool writer_moved(const struct fetch_answer *answer, long long latest, const char *cache_id,
                         struct err *err)
{
    if (answer->status == 410)
        return true; /* changes-pruned: too far behind for the feed */
    json_t *feed = answer->status == 200 ? json_loads(answer->body, 0, NULL) : NULL;
    if (feed == NULL) {
        err_set(err, ERR_UNAVAILABLE, "fetch-failed", "the change feed answered %u: %.200s",
                answer->status, answer->body != NULL ? answer->body : "");
        return false;
    }
    const char *remote_id = json_string_value(json_object_get(feed, "cache_id"));
    json_t *remote_latest = json_object_get(feed, "latest");
    bool moved = remote_id == NULL || strcmp(remote_id, cache_id) != 0 ||
                 !json_is_integer(remote_latest) || json_integer_value(remote_latest) != latest;
    json_decref(feed);
    return moved;
}

static void *follow_main(void *argument)
{
    struct follow *follow = argument;
    double backoff = 1.0, last_snapshot = -1e9;
    bool failing = false;
    while (!atomic_load(&follow->stopping)) {
        struct err err;
        struct fetch_answer answer;
        long long latest = 0;
        char cache_id[64] = "";
        char target[128];
        err_init(&err);
        memset(&answer, 0, sizeof answer);
        bool moved = false;
        int rc = follow->hooks.position(follow->hooks.context, &latest, cache_id, &err);
        if (rc == 0) {
            (void)snprintf(target, sizeof target, "/v1/changes?since=%lld&limit=1&wait=%d", latest,
                           FOLLOW_WAIT_SECONDS);
            rc = fetch_get(follow->url, target, -1, FOLLOW_FEED_MAX_BYTES,
                           FOLLOW_WAIT_SECONDS + FOLLOW_IDLE_SECONDS, follow_cancelled, follow,
                           &answer, &err);
        }
        if (rc == 0) {
            moved = writer_moved(&answer, latest, cache_id, &err);
            rc = moved || err.kind == ERR_NONE ? 0 : -1;
        }
        fetch_answer_free(&answer);
        if (rc == 0 && moved) {
            double wait = last_snapshot + follow->interval - now_seconds();
            if (wait > 0)
                pause_for(follow, wait);
            if (atomic_load(&follow->stopping))
                break;
            char temp[4200];
            struct cache_snapshot_info info;
            double started = now_seconds();
            rc = follow_download(follow->url, follow->db_path, follow->max_bytes, follow_cancelled,
                                 follow, temp, sizeof temp, &info, &err);
            if (rc == 0) {
                rc = follow->hooks.swap(follow->hooks.context, temp, &err);
                if (rc != 0)
                    unlink(temp);
            }
            if (rc == 0) {
                last_snapshot = now_seconds();
                atomic_fetch_add(&follow->applied, 1);
                log_event("info", "snapshot applied",
                          json_pack("{s:s, s:I, s:s, s:I, s:I, s:f}", "from", follow->url, "latest",
                                    (json_int_t)info.latest, "cache_id", info.cache_id, "was",
                                    (json_int_t)latest, "bytes", (json_int_t)info.bytes, "seconds",
                                    last_snapshot - started));
            }
        }
        if (rc != 0 && !atomic_load(&follow->stopping)) {
            /* Said once when it starts failing, and when it recovers. */
            if (!failing)
                log_event("warn", "following failed",
                          json_pack("{s:s, s:s, s:s}", "from", follow->url, "code", err.code,
                                    "detail", err.detail));
            failing = true;
            atomic_fetch_add(&follow->failures, 1);
            atomic_store(&follow->failing, true);
            pause_for(follow, backoff);
            backoff = backoff * 2 > FOLLOW_BACKOFF_MAX ? FOLLOW_BACKOFF_MAX : backoff * 2;
        } else if (rc == 0) {
            if (failing)
                log_event("info", "following again", json_pack("{s:s}", "from", follow->url));
            failing = false;
            atomic_store(&follow->failing, false);
            backoff = 1.0;
        }
        err_free(&err);
    }
    return NULL;
}

int follow_start(const char *url, const char *db_path, unsigned long long max_bytes,
                 unsigned interval, const struct follow_hooks *hooks, struct follow **out,
                 struct err *err)
{
    struct follow *follow = calloc(1, sizeof *follow);
    if (follow == NULL)
        return err_nomem(err);
    follow->url = strdup(url);
    if (follow->url == NULL) {
        free(follow);
        return err_nomem(err);
    }
    size_t len = strlen(follow->url);
    if (len > 0 && follow->url[len - 1] == '/')
        follow->url[len - 1] = '\0';
    follow->db_path = db_path;
    follow->max_bytes = max_bytes;
    follow->interval = interval;
    follow->hooks = *hooks;
    atomic_init(&follow->stopping, false);
    atomic_init(&follow->applied, 0);
    atomic_init(&follow->failures, 0);
    atomic_init(&follow->failing, false);
    pthread_mutex_init(&follow->lock, NULL);
    pthread_condattr_t attr;
    pthread_condattr_init(&attr);
    pthread_condattr_setclock(&attr, CLOCK_MONOTONIC);
    pthread_cond_init(&follow->wake, &attr);
    pthread_condattr_destroy(&attr);
    if (pthread_create(&follow->thread, NULL, follow_main, follow) != 0) {
        pthread_cond_destroy(&follow->wake);
        pthread_mutex_destroy(&follow->lock);
        free(follow->url);
        free(follow);
        return err_set(err, ERR_INTERNAL, "internal", "cannot start the follower thread");
    }
    log_event("info", "following",
              json_pack("{s:s, s:I, s:i}", "from", follow->url, "max_snapshot_bytes",
                        (json_int_t)max_bytes, "follow_interval", (int)interval));
    *out = follow;
    return 0;
}

void follow_stats(const struct follow *follow, struct follow_stats *out)
{
    out->applied = atomic_load(&follow->applied);
    out->failures = atomic_load(&follow->failures);
    out->failing = atomic_load(&follow->failing);
}

void follow_stop(struct follow *follow)
{
    if (follow == NULL)
        return;
    pthread_mutex_lock(&follow->lock);
    atomic_store(&follow->stopping, true);
    pthread_cond_broadcast(&follow->wake);
    pthread_mutex_unlock(&follow->lock);
    pthread_join(follow->thread, NULL);
    pthread_cond_destroy(&follow->wake);
    pthread_mutex_destroy(&follow->lock);
    free(follow->url);
    free(follow);
}
