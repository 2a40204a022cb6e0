/*
 * ops_metrics_test: /metrics against a real dsond, read by a strict parser
 * of the Prometheus text format (prom_text): well-formed, and every
 * counter, gauge and histogram moves as the requests, ingests, the rig
 * cache and the scan job that it counts.
 *
 * Every test starts its own server on its own temporary database.
 */
#include <curl/curl.h>
#include <jansson.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "../unit/harness.h"
#include "api_client.h"
#include "prom_text.h"

#define FIGURE_PATH "/data/dsond/Test/F.dsf"
#define FIGURE_URL  "/v1/files" FIGURE_PATH

#define REQUESTS "dsond_http_requests_total"

/* ---- tests: metrics ---- */

TEST(the_checker_rejects_broken_expositions)
{
    static const struct {
        const char *what, *text;
    } bad[] = {
        {"no newline at the end", "# HELP a_total x\n# TYPE a_total counter\na_total 1"},
        {"no TYPE", "# HELP a_total x\na_total 1\n"},
        {"no HELP", "# TYPE a gauge\na 1\n"},
        {"counter without _total", "# HELP a x\n# TYPE a counter\na 1\n"},
        {"bad name", "# HELP 1a x\n# TYPE 1a gauge\n1a 1\n"},
        {"bad escape", "# HELP a x\n# TYPE a gauge\na{l=\"\\t\"} 1\n"},
        {"unquoted label", "# HELP a x\n# TYPE a gauge\na{l=1} 1\n"},
        {"other comment", "# a comment\n# HELP a x\n# TYPE a gauge\na 1\n"},
        {"not cumulative",
         "# HELP h x\n# TYPE h histogram\nh_bucket{le=\"1\"} 2\nh_bucket{le=\"+Inf\"} 1\n"
         "h_sum 1\nh_count 1\n"},
        {"+Inf != count",
         "# HELP h x\n# TYPE h histogram\nh_bucket{le=\"1\"} 1\nh_bucket{le=\"+Inf\"} 2\n"
         "h_sum 1\nh_count 3\n"},
        {"no +Inf", "# HELP h x\n# TYPE h histogram\nh_bucket{le=\"1\"} 1\nh_sum 1\nh_count 1\n"},
        {"bad value", "# HELP a x\n# TYPE a gauge\na one\n"},
        {"split family",
         "# HELP a x\n# TYPE a gauge\n# HELP b x\n# TYPE b gauge\na 1\nb 1\na{x=\"y\"} 2\n"},
        {"empty line", "# HELP a x\n# TYPE a gauge\n\na 1\n"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        struct prom *p = calloc(1, sizeof *p);
        prom_parse(p, bad[i].text);
        CHECK_MSG(p->problems > 0, "the checker accepted: %s", bad[i].what);
        free(p);
    }
    struct prom *p = calloc(1, sizeof *p);
    prom_parse(p, "# HELP h x\n# TYPE h histogram\nh_bucket{r=\"a\\\"b\\\\c\\n\",le=\"0.5\"} 1\n"
                  "h_bucket{r=\"a\\\"b\\\\c\\n\",le=\"+Inf\"} 2\nh_sum{r=\"a\\\"b\\\\c\\n\"} 1.5\n"
                  "h_count{r=\"a\\\"b\\\\c\\n\"} 2\n# HELP c_total y\n# TYPE c_total counter\n"
                  "c_total 3\n");
    CHECK_MSG(p->problems == 0, "the checker refused a good text:\n%s", p->report);
    CHECK_INT(prom_get(p, "h_count", "r=\"a\"b\\c\n\""), 2);
    free(p);
}

TEST(metrics_are_well_formed_and_move)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    struct api_response r;
    struct prom *before = SCRAPE(&s);
    CHECK(before != NULL && before->family_count >= 15);
    size_t figure_len = 0, missing_len = 0;
    char *figure = api_fixture("api_figure.dsf", &figure_len);
    char *missing = api_fixture("api_child.dsf", &missing_len);
    for (int i = 0; i < 3; i++) {
        api_get(&s, "/healthz", &r);
        api_response_free(&r);
    }
    api_get(&s, "/no/such/route", &r);
    CHECK_STATUS(r, 404);
    api_response_free(&r);
    api_request(&s, "PUT", "/healthz", NULL, 0, NULL, &r);
    CHECK_STATUS(r, 405);
    api_response_free(&r);
    api_request(&s, "BREW", "/healthz", NULL, 0, NULL, &r);
    api_response_free(&r);
    api_request(&s, "PUT", FIGURE_URL, figure, figure_len, NULL, &r);
    CHECK_STATUS(r, 201);
    api_response_free(&r);
    api_request(&s, "PUT", "/v1/files/data/dsond/Test/Child.dsf", missing, missing_len, NULL, &r);
    CHECK_STATUS(r, 201);
    api_response_free(&r);
    api_request(&s, "PUT", "/v1/files/data/dsond/Test/Bad.dsf", "{not json", 9, NULL, &r);
    CHECK_STATUS(r, 400);
    api_response_free(&r);
    const char *no_id = "{\"file_version\": \"0.6.0.0\", \"asset_info\": {}, \"node_library\": []}";
    api_request(&s, "POST", "/v1/files", no_id, strlen(no_id), NULL, &r);
    CHECK_STATUS(r, 400); /* missing-asset-id */
    api_response_free(&r);
    struct api_response unresolved;
    api_get(&s, "/v1/unresolved", &unresolved);
    size_t unresolved_count = json_array_size(json_object_get(unresolved.json, "unresolved"));
    api_response_free(&unresolved);
    CHECK(unresolved_count >= 1);

    /* A request is counted when it ends, a moment after its answer left. */
    api_sleep_ms(50);
    struct prom *after = SCRAPE(&s);
    if (before == NULL || after == NULL)
        goto out;
#define DELTA(name, labels) (prom_get0(after, name, labels) - prom_get0(before, name, labels))
    CHECK_INT(DELTA(REQUESTS, "route=\"/healthz\",method=\"GET\",status=\"200\""), 3);
    CHECK_INT(DELTA(REQUESTS, "route=\"unmatched\",method=\"GET\",status=\"404\""), 1);
    CHECK_INT(DELTA(REQUESTS, "route=\"/healthz\",method=\"PUT\",status=\"405\""), 1);
    CHECK_INT(DELTA(REQUESTS, "route=\"/healthz\",method=\"other\",status=\"405\""), 1);
    CHECK_INT(DELTA(REQUESTS, "route=\"/v1/files/{path}\",method=\"PUT\",status=\"201\""), 2);
    CHECK_INT(DELTA(REQUESTS, "route=\"/v1/files/{path}\",method=\"PUT\",status=\"400\""), 1);
    CHECK_INT(DELTA(REQUESTS, "route=\"/v1/files\",method=\"POST\",status=\"400\""), 1);
    /* The first scrape is counted once it has ended, so the second sees it. */
    CHECK_INT(prom_get(after, REQUESTS, "route=\"/metrics\",method=\"GET\",status=\"200\""), 1);
    /* Durations are by route, whatever the method: 3 GET, a PUT and a BREW. */
    CHECK_INT(DELTA("dsond_http_request_duration_seconds_count", "route=\"/healthz\""), 5);
    CHECK_INT(prom_get(after, "dsond_http_request_duration_seconds_bucket",
                       "route=\"/healthz\",le=\"+Inf\""),
              prom_get(after, "dsond_http_request_duration_seconds_count", "route=\"/healthz\""));
    CHECK(prom_get(after, "dsond_http_request_duration_seconds_sum", "route=\"/healthz\"") > 0);
    CHECK(!isnan(prom_get(after, "dsond_http_request_duration_seconds_bucket",
                          "route=\"/healthz\",le=\"0.0005\"")));
    CHECK(!isnan(prom_get(after, "dsond_http_request_duration_seconds_bucket",
                          "route=\"/healthz\",le=\"10\"")));
    CHECK_INT(DELTA("dsond_ingest_files_total", ""), 2);
    CHECK_INT(DELTA("dsond_ingest_bytes_total", ""), figure_len + missing_len);
    CHECK_INT(DELTA("dsond_ingest_failures_total", ""), 2);
    CHECK(DELTA("dsond_http_request_body_bytes_total", "") >= (double)(figure_len + missing_len));
    CHECK(DELTA("dsond_http_response_body_bytes_total", "") > 0);
    CHECK_INT(prom_get(after, "dsond_cache_files", ""), 2);
    CHECK_INT(prom_get(after, "dsond_cache_nodes", ""), 5);
    CHECK_INT(prom_get(after, "dsond_cache_unresolved_references", ""), unresolved_count);
    CHECK_INT(prom_get(before, "dsond_cache_files", ""), 0);
    CHECK(prom_get(after, "dsond_http_open_connections", "") >= 1);
    CHECK(prom_get(after, "dsond_http_requests_in_flight", "") >= 1); /* the scrape */
    CHECK_INT(prom_get(after, "dsond_scan_running", ""), 0);
    CHECK_INT(prom_get(after, "dsond_draining", ""), 0);
    CHECK(prom_get(after, "dsond_start_time_seconds", "") > 1.5e9);
    /* build info: the version this test was built with, some commit */
    bool build_info = false;
    for (int i = 0; i < after->sample_count; i++) {
        const struct prom_sample *sample = &after->samples[i];
        if (strcmp(sample->name, "dsond_build_info") != 0)
            continue;
        char expected[64];
        snprintf(expected, sizeof expected, "version=\"%s\",commit=\"", DSOND_VERSION);
        build_info = strncmp(sample->labels, expected, strlen(expected)) == 0 &&
                     strlen(sample->labels) > strlen(expected) + 1 && sample->value == 1;
    }
    CHECK_MSG(build_info, "no dsond_build_info{version=\"%s\",commit=\"...\"} 1", DSOND_VERSION);
    /* every family this dsond documents */
    static const char *const families[] = {"dsond_build_info",
                                           "dsond_start_time_seconds",
                                           "dsond_draining",
                                           REQUESTS,
                                           "dsond_http_request_duration_seconds",
                                           "dsond_http_requests_in_flight",
                                           "dsond_http_open_connections",
                                           "dsond_http_request_body_bytes_total",
                                           "dsond_http_response_body_bytes_total",
                                           "dsond_ingest_files_total",
                                           "dsond_ingest_bytes_total",
                                           "dsond_ingest_failures_total",
                                           "dsond_scan_running",
                                           "dsond_scan_files_found",
                                           "dsond_scan_files_seen",
                                           "dsond_scan_files_ingested",
                                           "dsond_scan_files_failed",
                                           "dsond_cache_files",
                                           "dsond_cache_nodes",
                                           "dsond_cache_unresolved_references",
                                           "dsond_rig_cache_entries",
                                           "dsond_rig_cache_bytes",
                                           "dsond_rig_cache_hits_total",
                                           "dsond_rig_cache_builds_total",
                                           "dsond_rig_cache_invalidations_total",
                                           "dsond_rig_cache_evictions_total",
                                           "dsond_changes_latest_seq",
                                           "dsond_changes_waiters",
                                           "dsond_snapshots_in_progress"};
    for (size_t i = 0; i < sizeof families / sizeof families[0]; i++)
        CHECK_MSG(prom_find_family(after, families[i]) >= 0, "no family %s", families[i]);
    /* A delete changes the cache gauges at once. */
    api_request(&s, "DELETE", "/v1/files/data/dsond/Test/Child.dsf", NULL, 0, NULL, &r);
    CHECK_STATUS(r, 200);
    api_response_free(&r);
    free(after);
    after = SCRAPE(&s);
    if (after != NULL) {
        CHECK_INT(prom_get(after, "dsond_cache_files", ""), 1);
        CHECK_INT(prom_get(after, "dsond_cache_nodes", ""), 3);
        CHECK_INT(prom_get(after, "dsond_cache_unresolved_references", ""), 0);
    }
#undef DELTA
out:
    free(before);
    free(after);
    free(figure);
    free(missing);
    api_server_cleanup(&s);
}

/* One transform query that must answer 200: GET `path`, or POST `body` when given. */
static void transform_at(const struct api_server *s, const char *path, const char *body,
                         const char *file, int line)
{
    struct api_response r;
    if (body != NULL)
        api_request(s, "POST", "/v1/transforms", body, strlen(body), NULL, &r);
    else
        api_get(s, path, &r);
    if (r.status != 200)
        harness_fail(file, line, "transform query: %s", api_describe(&r));
    api_response_free(&r);
}
#define TRANSFORM(s, path, body) transform_at((s), (path), (body), __FILE__, __LINE__)

#define RIG_QUERY_FIGURE "/v1/transforms?figure=%2Fdata%2Fdsond%2FTest%2FF.dsf%23F"
#define RIG_QUERY_NODES  "{\"nodes\": [\"" FIGURE_PATH "#B\"], \"channels\": {\"A?rotation/z\": 9}}"

/* The rig cache's series, read from one scrape. */
struct rig_counts {
    double entries, bytes, hits, builds, invalidations, evictions;
};

static struct rig_counts rig_counts_at(const struct api_server *s, const char *file, int line)
{
    struct rig_counts c = {NAN, NAN, NAN, NAN, NAN, NAN};
    struct prom *p = prom_scrape_at(s, file, line);
    if (p == NULL)
        return c;
    c.entries = prom_get(p, "dsond_rig_cache_entries", "");
    c.bytes = prom_get(p, "dsond_rig_cache_bytes", "");
    c.hits = prom_get(p, "dsond_rig_cache_hits_total", "");
    c.builds = prom_get(p, "dsond_rig_cache_builds_total", "");
    c.invalidations = prom_get(p, "dsond_rig_cache_invalidations_total", "");
    c.evictions = prom_get(p, "dsond_rig_cache_evictions_total", "");
    free(p);
    return c;
}
#define RIG_COUNTS(s) rig_counts_at((s), __FILE__, __LINE__)

TEST(rig_cache_is_in_metrics)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    size_t len = 0;
    char *figure = api_fixture("api_figure.dsf", &len);
    struct api_response r;
    api_request(&s, "PUT", FIGURE_URL, figure, len, NULL, &r);
    CHECK_STATUS(r, 201);
    api_response_free(&r);

    struct rig_counts c = RIG_COUNTS(&s);
    CHECK_INT(c.entries, 0);
    CHECK_INT(c.bytes, 0);
    CHECK_INT(c.hits, 0);
    CHECK_INT(c.builds, 0);
    CHECK_INT(c.invalidations, 0);
    CHECK_INT(c.evictions, 0);

    /* The first query builds the figure's rig, the second finds it. */
    TRANSFORM(&s, RIG_QUERY_FIGURE, NULL);
    c = RIG_COUNTS(&s);
    CHECK_INT(c.entries, 1);
    CHECK_INT(c.builds, 1);
    CHECK_INT(c.hits, 0);
    CHECK(c.bytes > 0);
    double figure_bytes = c.bytes;
    TRANSFORM(&s, RIG_QUERY_FIGURE, NULL);
    c = RIG_COUNTS(&s);
    CHECK_INT(c.builds, 1);
    CHECK_INT(c.hits, 1);
    CHECK_INT(c.bytes, figure_bytes);
    /* Another node set is another rig; its channel values are not part of the key. */
    TRANSFORM(&s, NULL, RIG_QUERY_NODES);
    TRANSFORM(&s, NULL,
              "{\"nodes\": [\"" FIGURE_PATH "#B\"], \"channels\": {\"A?rotation/z\": 30}}");
    c = RIG_COUNTS(&s);
    CHECK_INT(c.entries, 2);
    CHECK_INT(c.builds, 2);
    CHECK_INT(c.hits, 2);
    CHECK(c.bytes > figure_bytes);
    double both_bytes = c.bytes;
    CHECK_INT(c.invalidations, 0);
    CHECK_INT(c.evictions, 0);

    /* New bytes for the figure drop both rigs; the next query builds again. */
    char *changed = malloc(len + 2);
    memcpy(changed, figure, len);
    changed[len] = '\n';
    api_request(&s, "PUT", FIGURE_URL, changed, len + 1, NULL, &r);
    CHECK_STATUS(r, 200);
    api_response_free(&r);
    c = RIG_COUNTS(&s);
    CHECK_INT(c.entries, 0);
    CHECK_INT(c.bytes, 0);
    CHECK_INT(c.invalidations, 2);
    TRANSFORM(&s, RIG_QUERY_FIGURE, NULL);
    c = RIG_COUNTS(&s);
    CHECK_INT(c.entries, 1);
    CHECK_INT(c.builds, 3);
    CHECK_INT(c.hits, 2);
    CHECK_INT(c.evictions, 0);
    api_server_cleanup(&s);

    /* Room for one of the two rigs only: the second pushes the first out. */
    char limit[32];
    snprintf(limit, sizeof limit, "%.0f", both_bytes - 1);
    const char *small[] = {"--rig-cache-bytes", limit, NULL};
    if (api_start(&s, small)) {
        api_request(&s, "PUT", FIGURE_URL, figure, len, NULL, &r);
        CHECK_STATUS(r, 201);
        api_response_free(&r);
        TRANSFORM(&s, RIG_QUERY_FIGURE, NULL);
        TRANSFORM(&s, NULL, RIG_QUERY_NODES);
        c = RIG_COUNTS(&s);
        CHECK_INT(c.builds, 2);
        CHECK_INT(c.evictions, 1);
        CHECK_INT(c.entries, 1);
        CHECK(c.bytes > 0 && c.bytes <= both_bytes - 1);
        TRANSFORM(&s, NULL, RIG_QUERY_NODES);  /* the one kept */
        TRANSFORM(&s, RIG_QUERY_FIGURE, NULL); /* built again */
        c = RIG_COUNTS(&s);
        CHECK_INT(c.hits, 1);
        CHECK_INT(c.builds, 3);
        CHECK_INT(c.evictions, 2);
        CHECK_INT(c.invalidations, 0);
        api_server_cleanup(&s);
    }

    /* A budget below any rig keeps nothing: each query builds a rig and uses it once. */
    const char *none[] = {"--rig-cache-bytes", "1", NULL};
    if (api_start(&s, none)) {
        api_request(&s, "PUT", FIGURE_URL, figure, len, NULL, &r);
        CHECK_STATUS(r, 201);
        api_response_free(&r);
        TRANSFORM(&s, RIG_QUERY_FIGURE, NULL);
        TRANSFORM(&s, RIG_QUERY_FIGURE, NULL);
        c = RIG_COUNTS(&s);
        CHECK_INT(c.builds, 2);
        CHECK_INT(c.hits, 0);
        CHECK_INT(c.entries, 0);
        CHECK_INT(c.bytes, 0);
        CHECK_INT(c.evictions, 0);
        api_server_cleanup(&s);
    }
    free(changed);
    free(figure);
}

TEST(scan_progress_is_in_metrics)
{
    struct api_server s;
    const char *dir = getenv("DSOND_FIXTURES");
    char root[600];
    snprintf(root, sizeof root, "%s/library",
             dir != NULL && dir[0] != '\0' ? dir : "tests/fixtures");
    const char *const args[] = {"--content-root", root, NULL};
    if (!api_start(&s, args))
        return;
    struct api_response r;
    api_request(&s, "POST", "/v1/scan", "", 0, NULL, &r);
    CHECK_STATUS(r, 202);
    api_response_free(&r);
    json_t *status = NULL;
    for (double deadline = api_now_seconds() + 10; api_now_seconds() < deadline; api_sleep_ms(20)) {
        api_get(&s, "/v1/scan", &r);
        json_decref(status);
        status = json_incref(r.json);
        api_response_free(&r);
        if (!json_is_true(json_object_get(status, "running")))
            break;
    }
    CHECK_STR(api_json_str(status, "state"), "done");
    struct prom *p = SCRAPE(&s);
    if (p != NULL) {
        CHECK_INT(prom_get(p, "dsond_scan_running", ""), 0);
        CHECK_INT(prom_get(p, "dsond_scan_files_found", ""), api_json_num(status, "files_total"));
        CHECK_INT(prom_get(p, "dsond_scan_files_seen", ""), api_json_num(status, "files_seen"));
        CHECK_INT(prom_get(p, "dsond_scan_files_ingested", ""),
                  api_json_num(status, "files_ingested"));
        CHECK_INT(prom_get(p, "dsond_scan_files_failed", ""), api_json_num(status, "files_failed"));
        CHECK(prom_get(p, "dsond_scan_files_seen", "") >= 5);
        CHECK(prom_get(p, "dsond_cache_files", "") >= 1);
    }
    free(p);
    json_decref(status);
    json_t *lines = api_log_lines(&s, "scan finished", NULL);
    CHECK_INT(json_array_size(lines), 1);
    json_decref(lines);
    api_server_cleanup(&s);
}

int main(int argc, char **argv)
{
    curl_global_init(CURL_GLOBAL_DEFAULT);
    int rc = harness_main(argc, argv, "ops_metrics");
    curl_global_cleanup();
    return rc;
}
