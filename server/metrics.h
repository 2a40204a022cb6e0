/*
 * metrics: dsond's counters and histograms, and their exposition in the
 * Prometheus text format (version 0.0.4).
 *
 * What is counted here (requests, durations, ingests) is updated from any
 * HTTP thread: fixed series are C11 atomics, the request series (which
 * appear as route/method/status combinations are seen) sit behind a mutex.
 * What other modules own (cache totals, scan progress, open connections,
 * the rig cache's counts) is not copied in as it changes; the caller hands
 * a snapshot to metrics_render at scrape time.
 */
#ifndef DSOND_METRICS_H
#define DSOND_METRICS_H

#include <stdbool.h>
#include <stddef.h>

/* The route label of requests that matched no route (404). */
#define METRICS_UNMATCHED "unmatched"
/* The content type of metrics_render's text. */
#define METRICS_CONTENT_TYPE "text/plain; version=0.0.4; charset=utf-8"

struct metrics;

/*
 * Creates the counters for the route templates `routes[0..count)`
 * (borrowed: static strings that outlive the metrics; duplicates are
 * allowed and share a series) plus METRICS_UNMATCHED. Returns 0 with *out
 * new (metrics_free), or -1 when out of memory (*out NULL).
 */
int metrics_create(const char *const *routes, size_t count, struct metrics **out);

/* Releases `metrics`. Accepts NULL. No other thread may be using it. */
void metrics_free(struct metrics *metrics);

/*
 * Counts one finished request: `route` is one of the templates given to
 * metrics_create (anything else counts as METRICS_UNMATCHED), `method` the
 * request's (methods outside GET, HEAD, POST, PUT, DELETE, OPTIONS, PATCH
 * count as "other", so a client cannot grow the series without bound),
 * `status` 0 when no answer was sent (labelled "aborted"). Thread-safe;
 * cannot fail (a series that cannot be allocated is dropped).
 */
void metrics_count_request(struct metrics *metrics, const char *route, const char *method,
                           unsigned status, double seconds, size_t bytes_in, size_t bytes_out);

/* Counts one ingest over HTTP: stored (`ok`, with its `bytes` as
 * uploaded) or refused. Thread-safe. */
void metrics_count_ingest(struct metrics *metrics, bool ok, size_t bytes);

/* What the caller knows at scrape time. Counts of -1 are left out. */
struct metrics_snapshot {
    const char *version;        /* borrowed */
    const char *commit;         /* borrowed */
    double start_time;          /* Unix seconds */
    long long in_flight;        /* requests between their first byte and their end */
    long long open_connections; /* -1 when unknown */
    bool draining;
    long long scan_running; /* 0 or 1 */
    long long scan_found;   /* of the current or last scan, -1 when none ran */
    long long scan_seen;
    long long scan_ingested;
    long long scan_failed;
    long long cache_files; /* -1 when the cache did not answer */
    long long cache_nodes;
    long long cache_unresolved;
    /* The rig cache (rig_cache_stats): compiled rigs, pose presets, bindings. */
    bool has_rig_cache;                   /* false: the rig cache series are left out */
    unsigned long long rig_entries;       /* held now, builds in progress included */
    unsigned long long rig_bytes;         /* memory they hold, roughly */
    unsigned long long rig_hits;          /* lookups that found a built entry */
    unsigned long long rig_builds;        /* entries built (kept or not) */
    unsigned long long rig_invalidations; /* dropped because a file they read changed, or
                                             all of them after another process wrote */
    unsigned long long rig_evictions;     /* dropped for memory (least recently used) */
    /* The change feed and snapshots. */
    long long change_latest;     /* the served cache's newest change; -1 when unknown */
    long long change_waiters;    /* long polls of GET /v1/changes under way */
    long long snapshots_running; /* GET /v1/snapshot copies being made or sent now */
    /* A follower (--follow); false: its series are left out. */
    bool has_follow;
    unsigned long long follow_applied;  /* snapshots of the writer swapped in */
    unsigned long long follow_failures; /* rounds that failed */
    bool follow_failing;                /* the last round failed */
};

/*
 * The whole exposition (new, NUL-terminated, *len bytes without the NUL;
 * caller frees): # HELP and # TYPE before every family, escaped label
 * values, cumulative histogram buckets ending in le="+Inf", a final
 * newline. Returns NULL when out of memory.
 */
char *metrics_render(struct metrics *metrics, const struct metrics_snapshot *snapshot, size_t *len);

#endif
