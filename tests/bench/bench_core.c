/*
 * bench_core: speed and memory of ingest and transform queries through the
 * core API (no HTTP), on generated figures and on the real files. Prints
 * figures; asserts nothing (tests assert behaviour, benchmarks measure).
 */
#define _GNU_SOURCE
#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

#include "cache.h"
#include "err.h"
#include "ingest.h"
#include "limits.h"
#include "query.h"
#include "rig_cache.h"

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec / 1e9;
}

static long peak_rss_kib(void)
{
    struct rusage usage;
    getrusage(RUSAGE_SELF, &usage);
    return usage.ru_maxrss;
}

/* A figure of `bones` bones: a chain of spines with branches, every channel
 * written the way DAZ Studio writes them (labels, limits, clamped flags). */
static char *generate_figure(const char *path, size_t bones, size_t *len)
{
    json_t *nodes = json_array();
    json_array_append_new(nodes, json_pack("{s:s, s:s, s:s}", "id", "Figure", "type", "figure",
                                           "label", "Generated"));
    for (size_t i = 0; i < bones; i++) {
        char id[32], parent[40];
        snprintf(id, sizeof id, "bone%zu", i);
        if (i == 0)
            snprintf(parent, sizeof parent, "#Figure");
        else
            snprintf(parent, sizeof parent, "#bone%zu", (i - 1) / 3);
        json_t *channels[6];
        const char *names[6] = {"center_point", "end_point",   "orientation",
                                "rotation",     "translation", "scale"};
        for (int p = 0; p < 6; p++) {
            channels[p] = json_array();
            for (int a = 0; a < 3; a++) {
                char axis[2] = {(char)('x' + a), 0};
                double value = p == 0   ? (double)(i % 97) + a
                               : p == 5 ? 1.0
                               : p == 2 ? 5.0 * a
                                        : 0.0;
                json_array_append_new(channels[p],
                                      json_pack("{s:s, s:s, s:f, s:f, s:b, s:f}", "id", axis,
                                                "label", names[p], "min", -180.0, "max", 180.0,
                                                "clamped", p == 3, "value", value));
            }
        }
        json_t *node =
            json_pack("{s:s, s:s, s:s, s:s, s:s, s:o, s:o, s:o, s:o, s:o, s:o}", "id", id, "name",
                      id, "type", "bone", "parent", parent, "rotation_order", "YZX", "center_point",
                      channels[0], "end_point", channels[1], "orientation", channels[2], "rotation",
                      channels[3], "translation", channels[4], "scale", channels[5]);
        json_object_set_new(node, "general_scale",
                            json_pack("{s:s, s:f}", "id", "general_scale", "value", 1.0));
        json_array_append_new(nodes, node);
    }
    json_t *doc = json_pack("{s:s, s:{s:s}, s:o}", "file_version", "0.6.0.0", "asset_info", "id",
                            path, "node_library", nodes);
    char *text = json_dumps(doc, JSON_COMPACT);
    json_decref(doc);
    *len = strlen(text);
    return text;
}

static void bench_figure(struct cache *cache, size_t bones)
{
    char path[64];
    size_t len = 0;
    struct err err;
    json_t *answer = NULL;
    enum cache_store_status status;
    struct limits limits = LIMITS_DEFAULT;
    err_init(&err);
    snprintf(path, sizeof path, "/data/bench/Figure%zu.dsf", bones);
    char *text = generate_figure(path, bones, &len);
    double start = now_seconds();
    if (ingest_upload(cache, &limits, NULL, (const unsigned char *)text, len, &answer, &status,
                      &err) != 0) {
        printf("ingest failed: %s\n", err.detail);
        goto out;
    }
    double ingest_s = now_seconds() - start;
    json_decref(answer);
    answer = NULL;

    char figure[96];
    snprintf(figure, sizeof figure, "%s#Figure", path);
    json_t *request = json_pack("{s:s, s:{s:f, s:f}}", "figure", figure, "channels",
                                "bone1?rotation/x", 30.0, "bone2?rotation/z", -20.0);
    int rounds = bones >= 5000 ? 5 : 50;
    start = now_seconds();
    for (int i = 0; i < rounds; i++) {
        if (query_transforms(cache, &limits, request, &answer, &err) != 0) {
            printf("query failed: %s\n", err.detail);
            break;
        }
        json_decref(answer);
        answer = NULL;
    }
    double query_s = (now_seconds() - start) / rounds;

    /* The same query against a rig cache: the first compiles the rig, the
     * others evaluate it (what a serving dsond does on a hit). */
    struct rig_cache *rigs = NULL;
    double compile_s = 0, warm_s = 0;
    if (rig_cache_new(LIMIT_DEFAULT_RIG_CACHE_BYTES, &rigs, &err) == 0) {
        int warm_rounds = bones >= 5000 ? 20 : 500;
        for (int i = 0; i <= warm_rounds; i++) {
            char *answer_text = NULL;
            size_t answer_len = 0;
            double at = now_seconds();
            if (query_transforms_text(rigs, cache, &limits, request, &answer_text, &answer_len,
                                      NULL, &err) != 0) {
                printf("cached query failed: %s\n", err.detail);
                break;
            }
            free(answer_text);
            if (i == 0)
                compile_s = now_seconds() - at;
            else
                warm_s += now_seconds() - at;
        }
        warm_s /= warm_rounds;
        rig_cache_free(rigs);
    }
    json_decref(request);

    /* One channel key per bone (up to the channels_per_request limit), by id
     * and in the pose-preset form: what a full-body pose costs on top of the
     * hierarchy. */
    json_t *keys = json_object();
    size_t key_count = bones < limits.channels_per_request ? bones : limits.channels_per_request;
    for (size_t i = 0; i < key_count; i++) {
        char key[96];
        if (i % 2 == 0)
            snprintf(key, sizeof key, "bone%zu?rotation/x", i);
        else
            snprintf(key, sizeof key, "name://@selection/bone%zu:?rotation/x/value", i);
        json_object_set_new(keys, key, json_real(5.0));
    }
    request = json_pack("{s:s, s:o}", "figure", figure, "channels", keys);
    start = now_seconds();
    if (query_transforms(cache, &limits, request, &answer, &err) != 0)
        printf("posed query failed: %s\n", err.detail);
    double posed_s = now_seconds() - start;
    json_decref(answer);
    answer = NULL;
    json_decref(request);
    printf("figure of %5zu bones: %8.2f MB JSON, ingest %7.1f ms (%6.1f MB/s), "
           "whole-figure query %7.2f ms (%.1f us/node), with %zu keys %8.2f ms; "
           "rig cache: first query %7.2f ms, then %7.3f ms (%.2f us/node)\n",
           bones, (double)len / 1e6, ingest_s * 1e3, (double)len / 1e6 / ingest_s, query_s * 1e3,
           query_s * 1e6 / (double)(bones + 1), key_count, posed_s * 1e3, compile_s * 1e3,
           warm_s * 1e3, warm_s * 1e6 / (double)(bones + 1));
out:
    free(text);
    err_free(&err);
}

int main(void)
{
    char dir[] = "/tmp/dsond-bench-XXXXXX";
    char db[128];
    struct cache *cache = NULL;
    struct err err;
    err_init(&err);
    if (mkdtemp(dir) == NULL)
        return 1;
    snprintf(db, sizeof db, "%s/bench.sqlite", dir);
    if (cache_open(db, &cache, &err) != 0) {
        printf("cache_open: %s\n", err.detail);
        return 1;
    }
    printf("dsond core benchmark (one thread, SQLite in %s)\n", dir);
    size_t sizes[] = {22, 200, 1000, 5000, 20000};
    for (size_t i = 0; i < sizeof sizes / sizeof sizes[0]; i++)
        bench_figure(cache, sizes[i]);
    printf("peak RSS: %ld MiB\n", peak_rss_kib() / 1024);
    cache_close(cache);
    char command[160];
    snprintf(command, sizeof command, "rm -rf %s", dir);
    if (system(command) != 0)
        return 1;
    return 0;
}
