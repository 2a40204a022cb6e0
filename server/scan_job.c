/*
 * scan_job: the background scan thread and its latest report (see
 * scan_job.h). The scan takes the writer for each file (scan_hooks), so
 * requests interleave with it; its reports are copied under scan_lock.
 */
#include "scan_job.h"

#include <pthread.h>
#include <stdbool.h>
#include <stdlib.h>

#include "log.h"
#include "scan.h"

struct scan_job {
    const struct roots *roots;
    const struct limits *limits;
    struct workers *workers;
    pthread_mutex_t scan_lock;
    pthread_t scan_thread;
    bool scan_running;
    bool scan_joinable;
    bool stopping;
    json_t *scan_report;
};

static struct cache *scan_acquire(void *context)
{
    struct scan_job *job = context;
    return workers_writer_lock(job->workers);
}

static void scan_release(void *context)
{
    struct scan_job *job = context;
    workers_writer_unlock(job->workers);
}

static bool scan_cancelled(void *context)
{
    struct scan_job *job = context;
    pthread_mutex_lock(&job->scan_lock);
    bool stopping = job->stopping;
    pthread_mutex_unlock(&job->scan_lock);
    return stopping;
}

static void scan_report(void *context, const struct scan_progress *progress)
{
    struct scan_job *job = context;
    /* A deep copy: the scan thread goes on appending to its own arrays. */
    json_t *report = scan_progress_json(progress);
    json_t *copy = report != NULL ? json_deep_copy(report) : NULL;
    json_decref(report);
    if (copy == NULL)
        return;
    workers_note_write(job->workers);
    pthread_mutex_lock(&job->scan_lock);
    json_decref(job->scan_report);
    job->scan_report = copy;
    pthread_mutex_unlock(&job->scan_lock);
}

static void *scan_main(void *argument)
{
    struct scan_job *job = argument;
    struct scan_progress progress;
    struct scan_hooks hooks = {scan_acquire, scan_release, scan_report, scan_cancelled, job};
    struct err err;
    err_init(&err);
    log_event("info", "scan started", NULL);
    scan_run(job->roots, job->limits, false, &hooks, &progress, &err);
    json_t *summary = scan_progress_json(&progress);
    json_object_del(summary, "failures");
    json_object_del(summary, "duplicate_paths");
    log_event(progress.state == SCAN_DONE ? "info" : "warn", "scan finished", summary);
    scan_progress_free(&progress);
    err_free(&err);
    pthread_mutex_lock(&job->scan_lock);
    job->scan_running = false;
    pthread_mutex_unlock(&job->scan_lock);
    return NULL;
}

int scan_job_new(const struct roots *roots, const struct limits *limits, struct workers *workers,
                 struct scan_job **out, struct err *err)
{
    struct scan_job *job = calloc(1, sizeof *job);
    if (job == NULL)
        return err_nomem(err);
    job->roots = roots;
    job->limits = limits;
    job->workers = workers;
    pthread_mutex_init(&job->scan_lock, NULL);
    *out = job;
    return 0;
}

void scan_job_cancel(struct scan_job *job)
{
    pthread_mutex_lock(&job->scan_lock);
    job->stopping = true;
    pthread_mutex_unlock(&job->scan_lock);
}

void scan_job_stop(struct scan_job *job)
{
    pthread_mutex_lock(&job->scan_lock);
    job->stopping = true;
    bool join = job->scan_joinable;
    pthread_t thread = job->scan_thread;
    job->scan_joinable = false;
    pthread_mutex_unlock(&job->scan_lock);
    if (join)
        pthread_join(thread, NULL);
}

void scan_job_free(struct scan_job *job)
{
    if (job == NULL)
        return;
    scan_job_stop(job);
    json_decref(job->scan_report);
    pthread_mutex_destroy(&job->scan_lock);
    free(job);
}

int scan_job_start(struct scan_job *job, json_t **status, struct err *err)
{
    int rc = -1;
    if (roots_count(job->roots) == 0)
        return err_set(err, ERR_CONFLICT, "no-content-roots",
                       "no content root is configured (--content-root or DSOND_CONTENT_ROOTS)");
    pthread_mutex_lock(&job->scan_lock);
    if (job->scan_running) {
        err_set(err, ERR_CONFLICT, "scan-running", "a scan is already running; see GET /v1/scan");
        goto out;
    }
    if (job->scan_joinable) {
        pthread_join(job->scan_thread, NULL);
        job->scan_joinable = false;
    }
    json_decref(job->scan_report);
    job->scan_report = json_pack("{s:s}", "state", "walking");
    if (pthread_create(&job->scan_thread, NULL, scan_main, job) != 0) {
        err_set(err, ERR_INTERNAL, "internal", "cannot start the scan thread");
        goto out;
    }
    job->scan_running = true;
    job->scan_joinable = true;
    *status = json_deep_copy(job->scan_report);
    rc = 0;
out:
    pthread_mutex_unlock(&job->scan_lock);
    return rc;
}

json_t *scan_job_status(struct scan_job *job)
{
    pthread_mutex_lock(&job->scan_lock);
    json_t *copy = job->scan_report != NULL ? json_deep_copy(job->scan_report)
                                            : json_pack("{s:s}", "state", "idle");
    if (copy != NULL)
        json_object_set_new(copy, "running", json_boolean(job->scan_running));
    pthread_mutex_unlock(&job->scan_lock);
    return copy;
}
