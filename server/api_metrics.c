/*
 * api_metrics: gathers one snapshot of what other modules own (the HTTP
 * layer's gauges, the cache totals, the scan, rigs, the change feed) and
 * renders it with the request counters (metrics.c).
 */
#include "api_metrics.h"

#include <stdlib.h>

#include "log.h"
#include "metrics.h"
#include "rig_cache.h"
#include "scan_job.h"
#include "workers.h"

static long long json_count(const json_t *object, const char *key)
{
    json_t *value = json_object_get(object, key);
    return json_is_integer(value) ? (long long)json_integer_value(value) : -1;
}

/* Files, nodes and unresolved references; left at -1 when the cache does
 * not answer (logged: the scrape still answers). */
static void cache_stats(const struct api_request *request, struct metrics_snapshot *snapshot)
{
    struct err err;
    long long files = -1, nodes = -1, unresolved = 0;
    err_init(&err);
    if (workers_totals(request->services->workers, &files, &nodes, &unresolved, &err) != 0) {
        log_event("warn", "metrics: the cache did not answer",
                  json_pack("{s:s, s:s}", "code", err.code, "detail", err.detail));
        err_free(&err);
        return;
    }
    err_free(&err);
    snapshot->cache_files = files;
    snapshot->cache_nodes = nodes;
    snapshot->cache_unresolved = unresolved;
}

void api_metrics_get(const struct api_request *request, struct api_reply *reply)
{
    struct metrics_snapshot snapshot = {
        .version = DSOND_VERSION,
        .commit = DSOND_COMMIT,
        .open_connections = -1,
        .cache_files = -1,
        .cache_nodes = -1,
        .cache_unresolved = -1,
        .change_latest = -1,
    };
    api_gauges(request, &snapshot);
    json_t *scan = scan_job_status(api_scan_job(request));
    snapshot.scan_running = json_is_true(json_object_get(scan, "running")) ? 1 : 0;
    snapshot.scan_found = json_count(scan, "files_total");
    snapshot.scan_seen = json_count(scan, "files_seen");
    snapshot.scan_ingested = json_count(scan, "files_ingested");
    snapshot.scan_failed = json_count(scan, "files_failed");
    json_decref(scan);
    cache_stats(request, &snapshot);
    struct rig_cache_stats rigs;
    workers_rig_stats(request->services->workers, &rigs);
    snapshot.has_rig_cache = true;
    snapshot.rig_entries = rigs.entries;
    snapshot.rig_bytes = rigs.bytes;
    snapshot.rig_hits = rigs.hits;
    snapshot.rig_builds = rigs.builds;
    snapshot.rig_invalidations = rigs.invalidations;
    snapshot.rig_evictions = rigs.evictions;
    struct err err;
    long long latest = 0;
    char cache_id[64];
    err_init(&err);
    if (workers_cache_position(request->services->workers, &latest, cache_id, &err) == 0)
        snapshot.change_latest = latest;
    err_free(&err);

    size_t len = 0;
    char *text = metrics_render(api_metrics(request), &snapshot, &len);
    if (text == NULL) {
        err_init(&err);
        err_set(&err, ERR_INTERNAL, "out-of-memory", "cannot render the metrics");
        api_reply_error(reply, &err);
        err_free(&err);
        return;
    }
    api_reply_document(reply, 200, text, len, METRICS_CONTENT_TYPE);
}
