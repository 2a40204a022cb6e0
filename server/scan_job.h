/*
 * scan_job: the server's background scan of its content roots. One scan
 * runs at a time, in its own thread, writing through the workers' writer
 * one file at a time; its latest report is kept for GET /v1/scan and
 * /metrics.
 */
#ifndef DSOND_SCAN_JOB_H
#define DSOND_SCAN_JOB_H

#include <jansson.h>

#include "err.h"
#include "limits.h"
#include "roots.h"
#include "workers.h"

struct scan_job;

/* A job that scans `roots` within `limits` through `workers`' writer (all
 * borrowed, outliving *out: new, scan_job_free). Errors: out of memory. */
int scan_job_new(const struct roots *roots, const struct limits *limits, struct workers *workers,
                 struct scan_job **out, struct err *err);

/*
 * Cancels a running scan (it stops after its current file), joins its
 * thread and frees `job`. Accepts NULL.
 */
void scan_job_free(struct scan_job *job);

/*
 * Starts a scan in the background; *status (new) is its first report.
 * Errors: ERR_CONFLICT "scan-running" while one runs, ERR_CONFLICT
 * "no-content-roots" when no root is configured, ERR_INTERNAL "internal"
 * (no thread).
 */
int scan_job_start(struct scan_job *job, json_t **status, struct err *err);

/* The latest report (new, with "running"): state "idle" before the first
 * scan; NULL when memory runs out. */
json_t *scan_job_status(struct scan_job *job);

/* Tells a running scan to stop after its current file, and every later
 * one at once. Cannot fail. */
void scan_job_cancel(struct scan_job *job);

/* scan_job_cancel, then waits for a running scan to end. Cannot fail. */
void scan_job_stop(struct scan_job *job);

#endif
