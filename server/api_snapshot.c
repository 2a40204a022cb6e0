/*
 * api_snapshot: one copy job per request, bounded by --max-snapshots; the
 * request looks at its job every HTTP_SNAPSHOT_LOOK seconds while parked.
 */
#include "api_snapshot.h"

#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* Seconds between two looks of a parked request at its copy. */
#define SNAPSHOT_LOOK_SECONDS 0.05

struct snapshot_job {
    const struct api_services *services;
    const char *db_path;
    pthread_t thread;
    bool started;
    _Atomic bool done;
    int rc;
    struct err err;
    struct cache_snapshot_info info;
    char path[4200]; /* the cache's folder, and a name */
    bool path_made;  /* the temporary file exists, to be removed */
    bool has_slot;   /* holds one of --max-snapshots */
};

static bool job_cancelled(void *context)
{
    struct snapshot_job *job = context;
    return api_stopping(job->services);
}

static void *job_main(void *argument)
{
    struct snapshot_job *job = argument;
    struct cache *source = NULL;
    job->rc = cache_open_read_only(job->db_path, &source, &job->err);
    if (job->rc == 0)
        job->rc = cache_snapshot(source, job->path, job_cancelled, job, &job->info, &job->err);
    cache_close(source);
    atomic_store(&job->done, true);
    return NULL;
}

static void job_free(void *state)
{
    struct snapshot_job *job = state;
    if (job == NULL)
        return;
    if (job->started)
        pthread_join(job->thread, NULL); /* a stop cancels the copy between steps */
    if (job->path_made)
        unlink(job->path);
    if (job->has_slot)
        api_slot_give(job->services, API_SLOT_SNAPSHOT);
    err_free(&job->err);
    free(job);
}

/* Starts the copy into a new temporary file in the cache's folder. */
static int job_start(const struct api_request *request, struct snapshot_job *job, struct err *err)
{
    const char *db = request->config->db_path;
    const char *slash = strrchr(db, '/');
    int dir_len = slash != NULL ? (int)(slash - db) : 1;
    int n = snprintf(job->path, sizeof job->path, "%.*s/.dsond-snapshot-XXXXXX", dir_len,
                     slash != NULL ? db : ".");
    if (n < 0 || (size_t)n >= sizeof job->path)
        return err_set(err, ERR_INTERNAL, "snapshot-failed",
                       "the cache's folder name is too long for a temporary file beside it");
    int fd = mkstemp(job->path);
    if (fd < 0)
        return err_set(err, ERR_INTERNAL, "snapshot-failed",
                       "cannot create a temporary file beside the cache (%s): %s", job->path,
                       strerror(errno));
    close(fd);
    job->path_made = true;
    job->db_path = db;
    err_init(&job->err);
    if (pthread_create(&job->thread, NULL, job_main, job) != 0)
        return err_set(err, ERR_INTERNAL, "snapshot-failed", "cannot start the copy's thread");
    job->started = true;
    return 0;
}

void api_snapshot_get(const struct api_request *request, struct api_reply *reply)
{
    struct err err;
    struct snapshot_job *job = *request->state;
    err_init(&err);
    if (job == NULL) {
        if (!api_slot_take(request->services, API_SLOT_SNAPSHOT)) {
            err_set(&err, ERR_UNAVAILABLE, "snapshot-busy",
                    "%u snapshots are being made already (--max-snapshots); retry",
                    request->config->max_snapshots);
            api_reply_error(reply, &err);
            api_reply_header(reply, "Retry-After", "1");
            err_free(&err);
            return;
        }
        job = calloc(1, sizeof *job);
        if (job == NULL) {
            api_slot_give(request->services, API_SLOT_SNAPSHOT);
            err_nomem(&err);
            goto fail;
        }
        job->services = request->services;
        job->has_slot = true;
        *request->state = job;
        *request->state_free = job_free;
        if (job_start(request, job, &err) != 0)
            goto fail;
    }
    if (!atomic_load(&job->done)) {
        api_reply_park(reply, SNAPSHOT_LOOK_SECONDS);
        err_free(&err);
        return;
    }
    pthread_join(job->thread, NULL);
    job->started = false;
    if (job->rc != 0) {
        api_reply_error(reply, &job->err);
        err_free(&err);
        return;
    }
    int fd = open(job->path, O_RDONLY | O_CLOEXEC);
    struct stat info;
    if (fd < 0 || fstat(fd, &info) != 0) {
        err_set(&err, ERR_INTERNAL, "snapshot-failed", "cannot read the copy %s: %s", job->path,
                strerror(errno));
        if (fd >= 0)
            close(fd);
        goto fail;
    }
    /* Gone from the folder now; its blocks go when the download ends. */
    unlink(job->path);
    job->path_made = false;
    char seq[32];
    (void)snprintf(seq, sizeof seq, "%lld", job->info.latest);
    api_reply_file(reply, 200, fd, (unsigned long long)info.st_size, "application/vnd.sqlite3");
    api_reply_header(reply, "X-Change-Seq", seq);
    api_reply_header(reply, "X-Cache-Id", job->info.cache_id);
    api_reply_header(reply, "Content-Disposition", "attachment; filename=\"dsond.sqlite\"");
    err_free(&err);
    return;
fail:
    api_reply_error(reply, &err);
    err_free(&err);
}
