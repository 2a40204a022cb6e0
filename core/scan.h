/*
 * scan: bringing the content roots into the cache.
 *
 * A scan walks every root, ingests each .dsf/.duf it finds (the first root
 * that has a content path wins; later copies are reported as duplicates),
 * skips files whose size and mtime are what the cache last saw, and drops
 * from the cache the files of the roots scanned that are gone from them
 * (files of other roots stay, unless pruned). Uploaded files are never
 * dropped. Each file is its own transaction, so a scan can run while
 * the cache serves, and a failure of one file is reported, not fatal. A
 * file whose content path (its name, or a folder's) is not UTF-8 is not
 * read: it is reported with code "invalid-utf8".
 *
 * The same module ingests single files on demand (scan_ingest), which is
 * what a cache connection calls on a miss (cache_ingest_fn).
 */
#ifndef DSOND_SCAN_H
#define DSOND_SCAN_H

#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>
#include <sys/stat.h>

#include "cache.h"
#include "err.h"
#include "limits.h"
#include "roots.h"

/* Failures listed in a progress report at most (the count goes on). */
#define SCAN_FAILURES_LISTED 1000
/* Nested on-demand ingests at most (a file needing a file needing ...). */
#define SCAN_INGEST_DEPTH 16

enum scan_state {
    SCAN_IDLE = 0,
    SCAN_WALKING,
    SCAN_INGESTING,
    SCAN_DONE,
    SCAN_FAILED,
    SCAN_CANCELLED
};

struct scan_progress {
    enum scan_state state;
    size_t total;     /* DSON files found by the walk */
    size_t seen;      /* files handled so far */
    size_t read;      /* files read from disk (new, or size/mtime changed) */
    size_t ingested;  /* read and stored (created or replaced) */
    size_t unchanged; /* size and mtime unchanged, or same bytes */
    size_t failed;
    size_t dropped;           /* root files gone from disk, removed from the cache */
    size_t duplicates;        /* content paths found in more than one root */
    unsigned long long bytes; /* bytes read */
    double started;           /* CLOCK_MONOTONIC seconds */
    double finished;
    json_t *failures;        /* owned: [{path, host_path, code, detail}]; a name that is not
                                UTF-8 is shown with U+FFFD for its bad bytes */
    json_t *duplicate_paths; /* owned: [{path, used, ignored}] */
    char error[480];         /* why the scan as a whole failed (state SCAN_FAILED) */
};

/* How a scan reaches the writer, and reports. All optional but acquire. */
struct scan_hooks {
    struct cache *(*acquire)(void *context); /* the writer connection, locked */
    void (*release)(void *context);
    /* Called now and then (at most every 100 ms) and once at the end. */
    void (*report)(void *context, const struct scan_progress *progress);
    /* Asked between files; true stops the scan early (state "cancelled"). */
    bool (*cancelled)(void *context);
    void *context;
};

/*
 * Runs a whole scan. `progress` is reset first and owned by the caller
 * (scan_progress_free). A file that came from a root of `roots` and is no
 * longer there is dropped; files of other roots (a cache built from root A,
 * then scanned with root B) are kept, unless `prune`, which drops every
 * root file that no root of `roots` has. Returns 0 when the scan completed
 * (with or without per-file failures), -1 when it could not run at all (a
 * root unreadable, the cache failing).
 */
int scan_run(const struct roots *roots, const struct limits *limits, bool prune,
             const struct scan_hooks *hooks, struct scan_progress *progress, struct err *err);

/* Releases what `progress` owns. Accepts NULL. */
void scan_progress_free(struct scan_progress *progress);

/* A report: state, counts, bytes, rate (files/s, MB/s), ETA, failures (new). */
json_t *scan_progress_json(const struct scan_progress *progress);

/*
 * Opens the regular file `host_path` for reading (an fd the caller closes)
 * after checking it, so that it can be streamed rather than read whole;
 * *info gets its stat. Returns -1 on error: ERR_NOT_FOUND / ERR_INVALID
 * "unreadable-file" (cannot open, not a regular file), ERR_TOO_LARGE
 * "body-too-large" (past `limit` bytes).
 */
int scan_open_file(const char *host_path, size_t limit, struct stat *info, struct err *err);

/* What an on-demand ingest needs; `depth` is its nesting guard. */
struct scan_ingest_context {
    const struct roots *roots;
    const struct limits *limits;
    int depth;
};

/*
 * Ingests the file at `content_path` from the roots into `cache` (a
 * writer). Matches cache_ingest_fn with `context` a struct
 * scan_ingest_context. Returns 1 ingested, 0 not under any root, -1 on error (the file's ingest
 * failed, or its path escapes its root).
 */
int scan_ingest(void *context, struct cache *cache, const char *content_path, struct err *err);

#endif
