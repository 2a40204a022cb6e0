/*
 * bench_deep: transform queries on one deep chain of bones (each bone the
 * parent of the next), the shape that made hierarchy walks quadratic and
 * recursive walks overflow the stack. For each chain length (arguments, or
 * 100,000 and 1,100,000): the ingest, a leaf query without a rig cache
 * (the hierarchy walk, the rig compile and the evaluation), the same leaf
 * through a rig cache (first = compile, then warm), and the root's whole
 * subtree. Prints figures; asserts nothing.
 */
#define _GNU_SOURCE
#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>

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

/* CPU time of this process: the figure to read on a machine that other
 * work shares (wall time waits for the other work too). */
static double cpu_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec / 1e9;
}

static long peak_rss_kib(void)
{
    struct rusage usage;
    getrusage(RUSAGE_SELF, &usage);
    return usage.ru_maxrss;
}

/* Page faults so far: fresh memory touched, which on a virtual machine
 * costs more than most of the work (about 12 us a page on the reference
 * machine). */
static long minor_faults(void)
{
    struct rusage usage;
    getrusage(RUSAGE_SELF, &usage);
    return usage.ru_minflt;
}

/* Files of the chain hold at most this many nodes: the default
 * --max-nodes-per-file, so a longer chain runs across files as real
 * content under the default limits would. */
#define FILE_NODES ((size_t)100000)

static void file_path(char *buffer, size_t size, size_t count, size_t file)
{
    snprintf(buffer, size, "/data/bench/Chain%zu-%zu.dsf", count, file);
}

/* File `file` of a chain of `count` nodes n0 (a figure) .. n{count-1},
 * each the parent of the next (across files by URI), each translated by
 * (i % 7) + 1 on x. Written by hand: jansson would hold the whole tree
 * twice over. NULL when out of memory. */
static char *chain_text(size_t count, size_t file, size_t *len)
{
    size_t first = file * FILE_NODES;
    size_t end = first + FILE_NODES < count ? first + FILE_NODES : count;
    size_t capacity = 256 + (end - first) * 96, used = 0;
    char path[64], parent_file[64] = "";
    char *text = malloc(capacity);
    if (text == NULL)
        return NULL;
    file_path(path, sizeof path, count, file);
    if (file > 0)
        file_path(parent_file, sizeof parent_file, count, file - 1);
    used += (size_t)snprintf(text + used, capacity - used,
                             "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"%s\"},"
                             "\"node_library\":[",
                             path);
    for (size_t i = first; i < end; i++) {
        char parent[96] = "";
        if (i > 0)
            snprintf(parent, sizeof parent, ",\"parent\":\"%s#n%zu\"",
                     i == first ? parent_file : "", i - 1);
        used += (size_t)snprintf(text + used, capacity - used,
                                 "%s{\"id\":\"n%zu\",\"type\":\"%s\"%s,\"translation\":"
                                 "[{\"id\":\"x\",\"value\":%zu}]}",
                                 i > first ? "," : "", i, i == 0 ? "figure" : "bone", parent,
                                 i % 7 + 1);
    }
    used += (size_t)snprintf(text + used, capacity - used, "]}");
    *len = used;
    return text;
}

struct timing {
    double wall, cpu;
    long faults;
};

/* One query: wall and CPU seconds (-1 when it failed). */
static struct timing timed_query(struct rig_cache *rigs, struct cache *cache,
                                 const struct limits *limits, json_t *request, size_t *answer_bytes)
{
    struct err err;
    char *text = NULL;
    size_t len = 0;
    err_init(&err);
    double start = now_seconds(), start_cpu = cpu_seconds();
    long start_faults = minor_faults();
    int rc = query_transforms_text(rigs, cache, limits, request, &text, &len, NULL, &err);
    struct timing t = {now_seconds() - start, cpu_seconds() - start_cpu,
                       minor_faults() - start_faults};
    if (rc != 0) {
        printf("  query failed: %s %s\n", err.code, err.detail);
        t.wall = t.cpu = -1.0;
    }
    if (answer_bytes != NULL)
        *answer_bytes = len;
    free(text);
    err_free(&err);
    return t;
}

static void bench_chain(struct cache *cache, size_t count)
{
    char leaf[96], root[96];
    size_t len = 0, answer_bytes = 0, bytes = 0;
    struct err err;
    json_t *answer = NULL;
    enum cache_store_status status;
    struct limits limits = LIMITS_DEFAULT;
    struct rig_cache *rigs = NULL;
    limits.nodes_per_query = count;
    limits.query_seconds = 0; /* measured, not bounded */
    err_init(&err);
    size_t files = (count + FILE_NODES - 1) / FILE_NODES;
    file_path(leaf, sizeof leaf, count, files - 1);
    snprintf(leaf + strlen(leaf), sizeof leaf - strlen(leaf), "#n%zu", count - 1);
    file_path(root, sizeof root, count, 0);
    snprintf(root + strlen(root), sizeof root - strlen(root), "#n0");
    double ingest_s = 0;
    for (size_t file = 0; file < files; file++) {
        char *text = chain_text(count, file, &len);
        if (text == NULL) {
            printf("chain of %zu: out of memory\n", count);
            return;
        }
        double start = now_seconds();
        int ingested = ingest_upload(cache, &limits, NULL, (const unsigned char *)text, len,
                                     &answer, &status, &err);
        ingest_s += now_seconds() - start;
        bytes += len;
        free(text);
        json_decref(answer);
        answer = NULL;
        if (ingested != 0) {
            printf("chain of %zu: ingest failed: %s %s\n", count, err.code, err.detail);
            err_free(&err);
            return;
        }
    }
    printf("chain of %zu nodes in %zu file(s) (%.1f MB JSON): ingest %.2f s\n", count, files,
           (double)bytes / 1e6, ingest_s);
    fflush(stdout);

    json_t *leaf_request =
        json_pack("{s:[s], s:{s:f}}", "nodes", leaf, "channels", "n1?rotation/z", 10.0);
    struct timing uncached = timed_query(NULL, cache, &limits, leaf_request, NULL);
    printf("  leaf query, no rig cache (walk + compile + evaluate): %.3f s (CPU %.3f s, "
           "%ld page faults)\n",
           uncached.wall, uncached.cpu, uncached.faults);
    fflush(stdout);
    if (rig_cache_new((size_t)8 << 30, &rigs, &err) == 0) {
        struct timing first = timed_query(rigs, cache, &limits, leaf_request, NULL);
        struct timing warm = timed_query(rigs, cache, &limits, leaf_request, NULL);
        printf("  leaf query through a rig cache: first (compile) %.3f s (CPU %.3f s, %ld page "
               "faults), warm %.4f s (CPU %.4f s, %ld page faults)\n",
               first.wall, first.cpu, first.faults, warm.wall, warm.cpu, warm.faults);
        rig_cache_free(rigs);
    }
    fflush(stdout);
    json_t *root_request = json_pack("{s:s}", "figure", root);
    struct timing whole = timed_query(NULL, cache, &limits, root_request, &answer_bytes);
    printf("  whole subtree of the root, no rig cache: %.3f s (CPU %.3f s, %.1f MB answer)\n",
           whole.wall, whole.cpu, (double)answer_bytes / 1e6);
    json_decref(leaf_request);
    json_decref(root_request);
    err_free(&err);
}

int main(int argc, char **argv)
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
    printf("dsond deep-chain benchmark (one thread, SQLite in %s)\n", dir);
    size_t defaults[] = {100000, 1100000};
    int sizes = argc > 1 ? argc - 1 : 2;
    for (int i = 0; i < sizes; i++)
        bench_chain(cache, argc > 1 ? strtoul(argv[i + 1], NULL, 10) : defaults[i]);
    printf("peak RSS: %ld MiB\n", peak_rss_kib() / 1024);
    cache_close(cache);
    char command[160];
    snprintf(command, sizeof command, "rm -rf %s", dir);
    return system(command) == 0 ? 0 : 1;
}
