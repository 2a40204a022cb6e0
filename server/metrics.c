/*
 * metrics: counters kept with atomics (and one mutex for the request
 * series), written out in the Prometheus text format on each scrape.
 */
#include "metrics.h"

#include <pthread.h>
#include <stdarg.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Upper bounds of the duration buckets, in seconds; +Inf follows. */
static const double bucket_bounds[] = {0.0005, 0.001, 0.0025, 0.005, 0.01, 0.025, 0.05,
                                       0.1,    0.25,  0.5,    1,     2.5,  5,     10};
#define BUCKET_COUNT (sizeof bucket_bounds / sizeof bucket_bounds[0])

/* The method label; the last one stands for every other method. */
static const char *const method_names[] = {"GET",    "HEAD",    "POST",  "PUT",
                                           "DELETE", "OPTIONS", "PATCH", "other"};
#define METHOD_COUNT (sizeof method_names / sizeof method_names[0])

struct histogram {
    /* Not cumulative: render adds them up, from one read of each. */
    _Atomic unsigned long long buckets[BUCKET_COUNT + 1];
    _Atomic unsigned long long sum_ns;
};

struct request_series {
    size_t route;
    size_t method;
    unsigned status;
    unsigned long long count;
};

struct metrics {
    const char **routes; /* unique templates, METRICS_UNMATCHED last */
    size_t route_count;
    struct histogram *durations; /* one per route */
    pthread_mutex_t series_lock;
    struct request_series *series;
    size_t series_count, series_capacity;
    _Atomic unsigned long long bytes_in, bytes_out;
    _Atomic unsigned long long ingest_files, ingest_bytes, ingest_failures;
};

int metrics_create(const char *const *routes, size_t count, struct metrics **out)
{
    struct metrics *metrics = calloc(1, sizeof *metrics);
    *out = NULL;
    if (metrics == NULL)
        return -1;
    pthread_mutex_init(&metrics->series_lock, NULL);
    metrics->routes = calloc(count + 1, sizeof *metrics->routes);
    metrics->durations = calloc(count + 1, sizeof *metrics->durations);
    if (metrics->routes == NULL || metrics->durations == NULL)
        goto fail;
    for (size_t i = 0; i < count; i++) {
        bool seen = false;
        /* The analyzer forgets, past pthread_mutex_init(&metrics->...), that
         * calloc zeroed route_count, and so that routes[j] was set. */
        for (size_t j = 0; j < metrics->route_count && !seen; j++)
            // NOLINTNEXTLINE(clang-analyzer-core.NonNullParamChecker)
            seen = strcmp(metrics->routes[j], routes[i]) == 0;
        if (!seen)
            metrics->routes[metrics->route_count++] = routes[i];
    }
    metrics->routes[metrics->route_count++] = METRICS_UNMATCHED;
    /* calloc's zero bytes are zero atomics on every platform dsond targets;
     * initialise them properly all the same. */
    for (size_t i = 0; i < metrics->route_count; i++) {
        for (size_t b = 0; b <= BUCKET_COUNT; b++)
            atomic_init(&metrics->durations[i].buckets[b], 0);
        atomic_init(&metrics->durations[i].sum_ns, 0);
    }
    atomic_init(&metrics->bytes_in, 0);
    atomic_init(&metrics->bytes_out, 0);
    atomic_init(&metrics->ingest_files, 0);
    atomic_init(&metrics->ingest_bytes, 0);
    atomic_init(&metrics->ingest_failures, 0);
    *out = metrics;
    return 0;
fail:
    metrics_free(metrics);
    return -1;
}

void metrics_free(struct metrics *metrics)
{
    if (metrics == NULL)
        return;
    pthread_mutex_destroy(&metrics->series_lock);
    free(metrics->series);
    free(metrics->durations);
    free(metrics->routes);
    free(metrics);
}

static size_t route_index(const struct metrics *metrics, const char *route)
{
    for (size_t i = 0; route != NULL && i + 1 < metrics->route_count; i++)
        if (strcmp(metrics->routes[i], route) == 0)
            return i;
    return metrics->route_count - 1; /* METRICS_UNMATCHED */
}

static size_t method_index(const char *method)
{
    for (size_t i = 0; method != NULL && i + 1 < METHOD_COUNT; i++)
        if (strcmp(method_names[i], method) == 0)
            return i;
    return METHOD_COUNT - 1;
}

void metrics_count_request(struct metrics *metrics, const char *route, const char *method,
                           unsigned status, double seconds, size_t bytes_in, size_t bytes_out)
{
    size_t r = route_index(metrics, route), m = method_index(method);
    if (status > 999)
        status = 0; /* not an HTTP status; count it with the unanswered */

    pthread_mutex_lock(&metrics->series_lock);
    size_t i = 0;
    while (i < metrics->series_count &&
           !(metrics->series[i].route == r && metrics->series[i].method == m &&
             metrics->series[i].status == status))
        i++;
    if (i == metrics->series_count && metrics->series_count == metrics->series_capacity) {
        size_t capacity = metrics->series_capacity == 0 ? 32 : metrics->series_capacity * 2;
        struct request_series *bigger =
            realloc(metrics->series, capacity * sizeof *metrics->series);
        if (bigger != NULL) {
            metrics->series = bigger;
            metrics->series_capacity = capacity;
        }
    }
    if (i < metrics->series_capacity) {
        if (i == metrics->series_count) {
            metrics->series[i] = (struct request_series){r, m, status, 0};
            metrics->series_count++;
        }
        metrics->series[i].count++;
    }
    pthread_mutex_unlock(&metrics->series_lock);

    struct histogram *h = &metrics->durations[r];
    size_t b = 0;
    while (b < BUCKET_COUNT && seconds > bucket_bounds[b])
        b++;
    atomic_fetch_add_explicit(&h->buckets[b], 1, memory_order_relaxed);
    if (seconds > 0)
        atomic_fetch_add_explicit(&h->sum_ns, (unsigned long long)(seconds * 1e9),
                                  memory_order_relaxed);
    atomic_fetch_add_explicit(&metrics->bytes_in, bytes_in, memory_order_relaxed);
    atomic_fetch_add_explicit(&metrics->bytes_out, bytes_out, memory_order_relaxed);
}

void metrics_count_ingest(struct metrics *metrics, bool ok, size_t bytes)
{
    if (ok) {
        atomic_fetch_add_explicit(&metrics->ingest_files, 1, memory_order_relaxed);
        atomic_fetch_add_explicit(&metrics->ingest_bytes, bytes, memory_order_relaxed);
    } else {
        atomic_fetch_add_explicit(&metrics->ingest_failures, 1, memory_order_relaxed);
    }
}

/* ---- the text ---- */

struct text {
    char *data;
    size_t len, capacity;
    bool failed; /* out of memory once: everything after is dropped */
};

static void text_printf(struct text *t, const char *format, ...)
    __attribute__((format(printf, 2, 3)));

static void text_printf(struct text *t, const char *format, ...)
{
    if (t->failed)
        return;
    for (;;) {
        va_list ap;
        va_start(ap, format);
        int n = vsnprintf(t->data + t->len, t->capacity - t->len, format, ap);
        va_end(ap);
        if (n < 0) {
            t->failed = true;
            return;
        }
        if ((size_t)n < t->capacity - t->len) {
            t->len += (size_t)n;
            return;
        }
        size_t capacity = t->capacity * 2;
        while (capacity - t->len <= (size_t)n)
            capacity *= 2;
        char *bigger = realloc(t->data, capacity);
        if (bigger == NULL) {
            t->failed = true;
            return;
        }
        t->data = bigger;
        t->capacity = capacity;
    }
}

/* A label value as the format wants it: \ " and newline escaped. */
static void text_label_value(struct text *t, const char *value)
{
    for (const char *p = value; *p != '\0'; p++) {
        if (*p == '\\')
            text_printf(t, "\\\\");
        else if (*p == '"')
            text_printf(t, "\\\"");
        else if (*p == '\n')
            text_printf(t, "\\n");
        else
            text_printf(t, "%c", *p);
    }
}

/* # HELP and # TYPE of a family; help texts here have no \ or newline. */
static void text_family(struct text *t, const char *name, const char *type, const char *help)
{
    text_printf(t, "# HELP %s %s\n# TYPE %s %s\n", name, help, name, type);
}

static void text_gauge(struct text *t, const char *name, const char *help, long long value)
{
    text_family(t, name, "gauge", help);
    if (value >= 0)
        text_printf(t, "%s %lld\n", name, value);
}

static void text_counter(struct text *t, const char *name, const char *help,
                         unsigned long long value)
{
    text_family(t, name, "counter", help);
    text_printf(t, "%s %llu\n", name, value);
}

static int compare_series(const void *a, const void *b)
{
    const struct request_series *x = a, *y = b;
    if (x->route != y->route)
        return x->route < y->route ? -1 : 1;
    if (x->method != y->method)
        return x->method < y->method ? -1 : 1;
    return x->status < y->status ? -1 : x->status > y->status;
}

static void render_requests(struct metrics *metrics, struct text *t)
{
    text_family(t, "dsond_http_requests_total", "counter",
                "HTTP requests by route template, method and status (\"aborted\": no answer "
                "was sent)");
    pthread_mutex_lock(&metrics->series_lock);
    size_t count = metrics->series_count;
    struct request_series *copy = count > 0 ? malloc(count * sizeof *copy) : NULL;
    if (copy != NULL)
        memcpy(copy, metrics->series, count * sizeof *copy);
    pthread_mutex_unlock(&metrics->series_lock);
    if (count > 0 && copy == NULL) {
        t->failed = true;
        return;
    }
    if (count > 0) /* qsort wants a real pointer even for no elements */
        qsort(copy, count, sizeof *copy, compare_series);
    for (size_t i = 0; i < count; i++) {
        text_printf(t, "dsond_http_requests_total{route=\"");
        text_label_value(t, metrics->routes[copy[i].route]);
        text_printf(t, "\",method=\"%s\",status=\"", method_names[copy[i].method]);
        if (copy[i].status == 0)
            text_printf(t, "aborted");
        else
            text_printf(t, "%u", copy[i].status);
        text_printf(t, "\"} %llu\n", copy[i].count);
    }
    free(copy);
}

static void render_durations(struct metrics *metrics, struct text *t)
{
    const char *name = "dsond_http_request_duration_seconds";
    text_family(t, name, "histogram",
                "time from a request's headers to its end (body upload included), by route "
                "template");
    for (size_t r = 0; r < metrics->route_count; r++) {
        struct histogram *h = &metrics->durations[r];
        unsigned long long counts[BUCKET_COUNT + 1], total = 0;
        for (size_t b = 0; b <= BUCKET_COUNT; b++) {
            counts[b] = atomic_load_explicit(&h->buckets[b], memory_order_relaxed);
            total += counts[b];
        }
        if (total == 0)
            continue; /* as client libraries do: a label set appears when first observed */
        unsigned long long cumulative = 0;
        for (size_t b = 0; b <= BUCKET_COUNT; b++) {
            cumulative += counts[b];
            text_printf(t, "%s_bucket{route=\"", name);
            text_label_value(t, metrics->routes[r]);
            if (b < BUCKET_COUNT)
                text_printf(t, "\",le=\"%g\"} %llu\n", bucket_bounds[b], cumulative);
            else
                text_printf(t, "\",le=\"+Inf\"} %llu\n", cumulative);
        }
        double sum = (double)atomic_load_explicit(&h->sum_ns, memory_order_relaxed) / 1e9;
        text_printf(t, "%s_sum{route=\"", name);
        text_label_value(t, metrics->routes[r]);
        text_printf(t, "\"} %.9g\n", sum);
        /* _count is the +Inf bucket as read above, so the two always agree. */
        text_printf(t, "%s_count{route=\"", name);
        text_label_value(t, metrics->routes[r]);
        text_printf(t, "\"} %llu\n", total);
    }
}

char *metrics_render(struct metrics *metrics, const struct metrics_snapshot *s, size_t *len)
{
    struct text t = {malloc(16384), 0, 16384, false};
    if (t.data == NULL)
        return NULL;
    t.data[0] = '\0';

    text_family(&t, "dsond_build_info", "gauge", "always 1; the labels say which dsond this is");
    text_printf(&t, "dsond_build_info{version=\"");
    text_label_value(&t, s->version != NULL ? s->version : "");
    text_printf(&t, "\",commit=\"");
    text_label_value(&t, s->commit != NULL ? s->commit : "");
    text_printf(&t, "\"} 1\n");
    text_family(&t, "dsond_start_time_seconds", "gauge", "when the server started, Unix time");
    text_printf(&t, "dsond_start_time_seconds %.3f\n", s->start_time);
    text_gauge(&t, "dsond_draining", "1 once a stop signal arrived: /readyz answers 503",
               s->draining ? 1 : 0);

    render_requests(metrics, &t);
    render_durations(metrics, &t);
    text_gauge(&t, "dsond_http_requests_in_flight",
               "requests whose request line arrived and that have not ended yet", s->in_flight);
    text_gauge(&t, "dsond_http_open_connections", "open client connections", s->open_connections);
    text_counter(&t, "dsond_http_request_body_bytes_total", "request body bytes received",
                 atomic_load_explicit(&metrics->bytes_in, memory_order_relaxed));
    text_counter(&t, "dsond_http_response_body_bytes_total", "response body bytes sent",
                 atomic_load_explicit(&metrics->bytes_out, memory_order_relaxed));

    text_counter(&t, "dsond_ingest_files_total",
                 "files stored over HTTP (PUT or POST /v1/files answered 2xx)",
                 atomic_load_explicit(&metrics->ingest_files, memory_order_relaxed));
    text_counter(&t, "dsond_ingest_bytes_total", "bytes of the files stored over HTTP, as uploaded",
                 atomic_load_explicit(&metrics->ingest_bytes, memory_order_relaxed));
    text_counter(&t, "dsond_ingest_failures_total",
                 "uploads refused (PUT or POST /v1/files answered 4xx or 5xx)",
                 atomic_load_explicit(&metrics->ingest_failures, memory_order_relaxed));

    text_gauge(&t, "dsond_scan_running", "1 while a scan of the content roots runs",
               s->scan_running);
    text_gauge(&t, "dsond_scan_files_found", "DSON files the current or last scan found",
               s->scan_found);
    text_gauge(&t, "dsond_scan_files_seen", "files the current or last scan has handled",
               s->scan_seen);
    text_gauge(&t, "dsond_scan_files_ingested", "files the current or last scan stored",
               s->scan_ingested);
    text_gauge(&t, "dsond_scan_files_failed", "files the current or last scan could not ingest",
               s->scan_failed);

    text_gauge(&t, "dsond_cache_files", "files in the cache", s->cache_files);
    text_gauge(&t, "dsond_cache_nodes", "nodes in the cache", s->cache_nodes);
    text_gauge(&t, "dsond_cache_unresolved_references",
               "parent and source references whose target is not in the cache",
               s->cache_unresolved);

    if (s->has_rig_cache) {
        text_gauge(&t, "dsond_rig_cache_entries",
                   "rig cache entries held in memory: compiled rigs, parsed pose presets, "
                   "presets bound to a rig (builds in progress included)",
                   (long long)s->rig_entries);
        text_gauge(&t, "dsond_rig_cache_bytes",
                   "memory the rig cache holds, roughly, in bytes (at most --rig-cache-bytes)",
                   (long long)s->rig_bytes);
        text_counter(&t, "dsond_rig_cache_hits_total",
                     "rig cache lookups answered by an entry already built (a query looks up its "
                     "rig, and with a pose also the preset and its binding)",
                     s->rig_hits);
        text_counter(&t, "dsond_rig_cache_builds_total",
                     "rig cache entries built from the SQLite cache, kept or not", s->rig_builds);
        text_counter(&t, "dsond_rig_cache_invalidations_total",
                     "rig cache entries dropped because a file they depend on was written (all "
                     "of them when another process wrote the SQLite cache)",
                     s->rig_invalidations);
        text_counter(&t, "dsond_rig_cache_evictions_total",
                     "rig cache entries dropped, least recently used first, to stay within "
                     "--rig-cache-bytes",
                     s->rig_evictions);
    }

    text_gauge(&t, "dsond_changes_latest_seq",
               "the newest change-feed sequence number of the cache served (GET /v1/changes "
               "latest); a replica's trails its writer's until it has caught up",
               s->change_latest);
    text_gauge(&t, "dsond_changes_waiters",
               "long polls of GET /v1/changes under way: parked until a change or their "
               "wait ends, or being answered (at most --max-change-waiters)",
               s->change_waiters);
    text_gauge(&t, "dsond_snapshots_in_progress",
               "GET /v1/snapshot copies being made or sent now (at most --max-snapshots)",
               s->snapshots_running);
    if (s->has_follow) {
        text_counter(&t, "dsond_follow_snapshots_applied_total",
                     "snapshots of the writer (--follow) downloaded and swapped in",
                     s->follow_applied);
        text_counter(&t, "dsond_follow_failures_total",
                     "rounds of following the writer (a poll of its change feed, a snapshot "
                     "download, a swap) that failed and were retried",
                     s->follow_failures);
        text_gauge(&t, "dsond_follow_failing",
                   "1 while the writer cannot be followed (the replica serves what it has)",
                   s->follow_failing ? 1 : 0);
    }

    if (t.failed) {
        free(t.data);
        return NULL;
    }
    *len = t.len;
    return t.data;
}
