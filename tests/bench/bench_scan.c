/*
 * bench_scan: a content root of 10,000 generated files, scanned, rescanned
 * with nothing changed, and rescanned after touching 10 files. Prints the
 * figures against issue 9's targets (first scan >= 4,000 files/s on the
 * 2-core reference machine, the unchanged rescan <= 0.2 s), with the CPU
 * time beside the elapsed one since the machine may be shared; asserts
 * nothing.
 */
#define _GNU_SOURCE
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "cache.h"
#include "roots.h"
#include "scan.h"

#define BENCH_FILES 10000

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec / 1e9;
}

static struct cache *the_cache(void *context)
{
    return context;
}

static void generate(const char *root)
{
    char path[512];
    snprintf(path, sizeof path, "%s/data", root);
    mkdir(path, 0755);
    for (int i = 0; i < BENCH_FILES; i++) {
        if (i % 100 == 0) {
            snprintf(path, sizeof path, "%s/data/Vendor %03d", root, i / 100);
            mkdir(path, 0755);
        }
        snprintf(path, sizeof path, "%s/data/Vendor %03d/Item %05d.dsf", root, i / 100, i);
        FILE *f = fopen(path, "w");
        if (f == NULL)
            continue;
        fprintf(f, "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"node_library\":[");
        fprintf(f, "{\"id\":\"Item%d\",\"type\":\"figure\"}", i);
        for (int b = 0; b < 8; b++) {
            char parent[32];
            snprintf(parent, sizeof parent, b == 0 ? "#Item%d" : "#b0", i);
            fprintf(
                f,
                ",{\"id\":\"b%d\",\"type\":\"bone\",\"parent\":\"%s\",\"center_point\":["
                "{\"id\":\"x\",\"value\":%d},{\"id\":\"y\",\"value\":%d}],\"rotation\":[{\"id\":"
                "\"x\",\"value\":0,\"min\":-90,\"max\":90,\"clamped\":true}]}",
                b, parent, b, i % 180);
        }
        fprintf(f, "]}");
        fclose(f);
    }
}

static double cpu_seconds(void)
{
    struct rusage usage;
    getrusage(RUSAGE_SELF, &usage);
    return (double)usage.ru_utime.tv_sec + usage.ru_utime.tv_usec / 1e6 +
           (double)usage.ru_stime.tv_sec + usage.ru_stime.tv_usec / 1e6;
}

/* Returns the elapsed seconds. */
static double run(const char *what, const struct roots *roots, struct cache *cache)
{
    struct limits limits = LIMITS_DEFAULT;
    struct scan_hooks hooks = {the_cache, NULL, NULL, NULL, cache};
    struct scan_progress progress;
    struct err err;
    err_init(&err);
    double start = now_seconds(), cpu = cpu_seconds();
    int rc = scan_run(roots, &limits, false, &hooks, &progress, &err);
    double seconds = now_seconds() - start;
    cpu = cpu_seconds() - cpu;
    printf("%-34s %7.3f s [cpu %.3f s, both cores]  files %zu, read %zu, ingested %zu, "
           "unchanged %zu, failed %zu (%.0f files/s)%s\n",
           what, seconds, cpu, progress.total, progress.read, progress.ingested, progress.unchanged,
           progress.failed, (double)progress.total / seconds, rc == 0 ? "" : "  SCAN FAILED");
    scan_progress_free(&progress);
    err_free(&err);
    return rc == 0 ? seconds : -1;
}

int main(void)
{
    char dir[] = "/tmp/dsond-bench-scan-XXXXXX";
    char root[600], db[600], command[700];
    struct cache *cache = NULL;
    struct roots *roots = NULL;
    struct err err;
    err_init(&err);
    if (mkdtemp(dir) == NULL)
        return 1;
    snprintf(root, sizeof root, "%s/root", dir);
    snprintf(db, sizeof db, "%s/cache.sqlite", dir);
    mkdir(root, 0755);
    double start = now_seconds();
    generate(root);
    printf("generated %d files in %.2f s under %s\n", BENCH_FILES, now_seconds() - start, root);
    char *dirs[] = {root};
    if (roots_open(dirs, 1, &roots, &err) != 0) {
        printf("setup failed: %s\n", err.detail);
        return 1;
    }
    /* The first scan into a new cache, BENCH_ROUNDS times (default 3), the
     * best kept: one run on a shared machine measures the neighbours as
     * much as the scan. The rescans use the last round's cache. */
    int rounds = getenv("BENCH_ROUNDS") != NULL ? atoi(getenv("BENCH_ROUNDS")) : 3;
    if (rounds < 1)
        rounds = 1;
    double first = -1;
    for (int r = 0; r < rounds; r++) {
        cache_close(cache);
        cache = NULL;
        snprintf(command, sizeof command, "rm -f '%s' '%s-wal' '%s-shm' '%s-reserve'", db, db, db,
                 db);
        if (system(command) != 0 || cache_open(db, &cache, &err) != 0) {
            printf("setup failed: %s\n", err.detail);
            return 1;
        }
        double seconds = run("first scan", roots, cache);
        if (seconds < 0) {
            first = -1;
            break;
        }
        if (first < 0 || seconds < first)
            first = seconds;
    }
    double rescan = run("rescan, nothing changed", roots, cache);
    printf("first scan, best of %d: %.0f files/s (target >= 4000) %s\n", rounds,
           first > 0 ? BENCH_FILES / first : 0.0,
           first > 0 && BENCH_FILES / first >= 4000 ? "PASS" : "MISS");
    printf("unchanged rescan: %.3f s (target <= 0.2 s) %s\n", rescan,
           rescan >= 0 && rescan <= 0.2 ? "PASS" : "MISS");
    struct timespec times[2] = {{0, UTIME_OMIT}, {1700000000, 0}};
    for (int i = 0; i < 10; i++) {
        char path[700];
        snprintf(path, sizeof path, "%s/data/Vendor %03d/Item %05d.dsf", root, i * 7, i * 700);
        utimensat(AT_FDCWD, path, times, 0);
    }
    run("rescan after touching 10 files", roots, cache);
    struct rusage usage;
    getrusage(RUSAGE_SELF, &usage);
    printf("peak RSS %ld MiB\n", usage.ru_maxrss / 1024);
    cache_close(cache);
    roots_free(roots);
    snprintf(command, sizeof command, "rm -rf '%s'", dir);
    return system(command) == 0 ? 0 : 1;
}
