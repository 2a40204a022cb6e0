/*
 * bench_ingest: what an ingest costs in time and memory (issue 9's targets),
 * each figure a ratio to a reference measured in the same run, so that it
 * compares across machines. Asserts nothing; prints PASS or MISS per target.
 *
 * Files (tests/bench/gen_big_figure.py, in a temporary folder):
 *   big.dsf(.gz)     170 bones, 300,000 vertices, polygons, UVs, a skin
 *   big10.dsf.gz     the same with ten times the vertices (ingested with
 *                    --max-json-values 200000000: it holds 79 million)
 *   bones20k.dsf     20,000 bones written as DAZ Studio writes them
 * Figures (best of BENCH_ROUNDS, default 3, each reference run next to what
 * it is compared with; elapsed time, and CPU time in brackets, as the
 * machine may be shared):
 *   dsond ingest of big.dsf.gz        <= 1.5x gzip -dc of it
 *   python3 json.load(gzip.open())    >= 10x dsond ingest of big.dsf.gz
 *   dsond ingest of big.dsf           <= 1.5x (cat big.dsf + the same parse
 *                                     in memory: ingest_prepare)
 *   peak RSS of those ingests and of big10.dsf.gz    <= 64 MiB
 *   bones20k.dsf                      >= 40 MB/s of JSON, peak RSS <= 64 MiB
 *   dsond serve after a PUT of big.dsf.gz and 10 s of transform queries:
 *                                     VmRSS <= 64 MiB (VmHWM printed)
 * The scan figures are bench_scan's.
 */
#define _GNU_SOURCE
#include <curl/curl.h>
#include <errno.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "../api/api_client.h"
#include "ingest.h"

struct measure {
    double wall, cpu; /* seconds */
    long rss_kb;      /* peak */
    int status;
};

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec / 1e9;
}

/* Runs argv with stdout to `out` (NULL: /dev/null); wall, CPU and peak RSS. */
static struct measure run(char *const argv[], const char *out)
{
    struct measure m = {0};
    double start = now_seconds();
    pid_t pid = fork();
    if (pid == 0) {
        int fd = open(out != NULL ? out : "/dev/null", O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fd >= 0)
            dup2(fd, 1);
        execvp(argv[0], argv);
        _exit(127);
    }
    struct rusage usage;
    int status = 0;
    if (pid < 0 || wait4(pid, &status, 0, &usage) < 0) {
        m.status = -1;
        return m;
    }
    m.wall = now_seconds() - start;
    m.cpu = (double)usage.ru_utime.tv_sec + usage.ru_utime.tv_usec / 1e6 +
            (double)usage.ru_stime.tv_sec + usage.ru_stime.tv_usec / 1e6;
    m.rss_kb = usage.ru_maxrss;
    m.status = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return m;
}

static void keep_best(struct measure *best, struct measure m)
{
    if (best->wall == 0 || m.wall < best->wall)
        best->wall = m.wall;
    if (best->cpu == 0 || m.cpu < best->cpu)
        best->cpu = m.cpu;
    if (m.rss_kb > best->rss_kb)
        best->rss_kb = m.rss_kb;
    if (m.status != 0)
        best->status = m.status;
}

static char work[] = "/tmp/dsond-bench-ingest-XXXXXX";

static void path_of(char *out, size_t size, const char *name)
{
    snprintf(out, size, "%s/%s", work, name);
}

static int sh(const char *command)
{
    int rc = system(command);
    if (rc != 0)
        fprintf(stderr, "bench_ingest: failed: %s\n", command);
    return rc;
}

/* A dsond ingest into a fresh cache, with `extra` options (may be NULL). */
static struct measure ingest_with(const char *file, const char *extra, const char *value)
{
    char db[700], cmd[800];
    path_of(db, sizeof db, "cache.sqlite");
    snprintf(cmd, sizeof cmd, "rm -f '%s' '%s-wal' '%s-shm'", db, db, db);
    sh(cmd);
    const char *bin = getenv("DSOND_BIN") != NULL ? getenv("DSOND_BIN") : "build/dsond";
    char *argv[] = {(char *)bin, "ingest", "--db", db, (char *)file, NULL, NULL, NULL};
    if (extra != NULL) {
        argv[4] = (char *)extra;
        argv[5] = (char *)value;
        argv[6] = (char *)file;
    }
    return run(argv, NULL);
}

static struct measure ingest(const char *file)
{
    return ingest_with(file, NULL, NULL);
}

static const char *verdict(int pass)
{
    return pass ? "PASS" : "MISS";
}

static size_t file_size(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 ? (size_t)st.st_size : 0;
}

/* ingest_prepare of the plain bytes already in memory: the parse alone. */
static double parse_in_memory(const char *path)
{
    size_t len = file_size(path);
    unsigned char *body = malloc(len > 0 ? len : 1);
    FILE *f = fopen(path, "rb");
    if (body == NULL || f == NULL || fread(body, 1, len, f) != len) {
        if (f != NULL)
            fclose(f);
        free(body);
        return -1;
    }
    fclose(f);
    struct limits limits = LIMITS_DEFAULT;
    struct ingest_prepared *prepared = NULL;
    struct err err;
    err_init(&err);
    double start = now_seconds();
    int rc = ingest_prepare(&limits, NULL, body, len, &prepared, &err);
    double seconds = now_seconds() - start;
    ingest_prepared_free(prepared);
    err_free(&err);
    free(body);
    return rc == 0 ? seconds : -1;
}

/* ---------------------------------------------------------------- the daemon */

static size_t discard(char *data, size_t size, size_t n, void *ctx)
{
    (void)data, (void)ctx;
    return size * n;
}

static long http(CURL *curl, const char *url, const char *upload)
{
    long code = 0;
    FILE *f = NULL;
    curl_easy_reset(curl);
    curl_easy_setopt(curl, CURLOPT_URL, url);
    curl_easy_setopt(curl, CURLOPT_WRITEFUNCTION, discard);
    curl_easy_setopt(curl, CURLOPT_TIMEOUT, 120L);
    if (upload != NULL) {
        f = fopen(upload, "rb");
        if (f == NULL)
            return -1;
        curl_easy_setopt(curl, CURLOPT_UPLOAD, 1L);
        curl_easy_setopt(curl, CURLOPT_READDATA, f);
        curl_easy_setopt(curl, CURLOPT_INFILESIZE_LARGE, (curl_off_t)file_size(upload));
    }
    if (curl_easy_perform(curl) == CURLE_OK)
        curl_easy_getinfo(curl, CURLINFO_RESPONSE_CODE, &code);
    if (f != NULL)
        fclose(f);
    return code;
}

static void daemon_rss(const char *gz)
{
    char base[96], url[512];
    /* api_client's dsond: serve --threads 2 on a fresh database of its own. */
    struct api_server server;
    if (api_server_start(&server, NULL) != 0) {
        api_server_cleanup(&server);
        printf("dsond serve: did not start: target <= 64 MiB %s\n", verdict(0));
        return;
    }
    pid_t pid = server.pid;
    snprintf(base, sizeof base, "http://127.0.0.1:%d", server.port);
    CURL *curl = curl_easy_init();
    snprintf(url, sizeof url, "%s/healthz", base);
    long code = http(curl, url, NULL);
    long before = api_proc_status_kb(pid, "VmRSS");
    snprintf(url, sizeof url, "%s/v1/files/data/dsond/Bench/BigFigure/BigFigure.dsf", base);
    double start = now_seconds();
    long put = code == 200 ? http(curl, url, gz) : -1;
    double put_seconds = now_seconds() - start;
    long after_put = api_proc_status_kb(pid, "VmRSS");
    static const char *const queries[] = {
        "/v1/transforms?figure=/data/dsond/Bench/BigFigure/BigFigure.dsf%23BigFigure",
        "/v1/transforms?node=/data/dsond/Bench/BigFigure/BigFigure.dsf%23bone169",
        "/v1/files/data/dsond/Bench/BigFigure/BigFigure.dsf/nodes",
    };
    size_t answered = 0, asked = 0;
    start = now_seconds();
    while (put >= 200 && put < 300 && now_seconds() - start < 10) {
        snprintf(url, sizeof url, "%s%s", base, queries[asked % 3]);
        answered += http(curl, url, NULL) == 200;
        asked++;
    }
    long rss = api_proc_status_kb(pid, "VmRSS"), hwm = api_proc_status_kb(pid, "VmHWM");
    printf("dsond serve: PUT of big.dsf.gz answered %ld in %.2f s; %zu of %zu queries in 10 s "
           "answered 200\n",
           put, put_seconds, answered, asked);
    printf("  VmRSS %.1f MiB before, %.1f MiB after the PUT, %.1f MiB after the queries "
           "(VmHWM %.1f MiB): target <= 64 MiB %s\n",
           before / 1024.0, after_put / 1024.0, rss / 1024.0, hwm / 1024.0,
           verdict(rss > 0 && rss <= 64 * 1024 && put >= 200 && put < 300));
    curl_easy_cleanup(curl);
    api_server_cleanup(&server);
}

/* ---------------------------------------------------------------- main */

int main(void)
{
    int rounds = getenv("BENCH_ROUNDS") != NULL ? atoi(getenv("BENCH_ROUNDS")) : 3;
    if (rounds < 1)
        rounds = 1;
    if (mkdtemp(work) == NULL)
        return 1;
    char big[700], big_gz[700], big10[700], bones[700], cmd[2400];
    path_of(big, sizeof big, "big.dsf");
    path_of(big_gz, sizeof big_gz, "big.dsf.gz");
    path_of(big10, sizeof big10, "big10.dsf.gz");
    path_of(bones, sizeof bones, "bones20k.dsf");
    double start = now_seconds();
    snprintf(cmd, sizeof cmd,
             "python3 tests/bench/gen_big_figure.py '%s' && gzip -k -6 '%s' && "
             "python3 tests/bench/gen_big_figure.py - --vertices 3000000 | gzip -6 > '%s' && "
             "python3 tests/bench/gen_big_figure.py '%s' --bones 20000 --daz-bones --vertices 2000",
             big, big, big10, bones);
    if (sh(cmd) != 0)
        return 1;
    printf("generated in %.0f s: big.dsf %.1f MB (gzip %.1f MB), big10.dsf.gz %.1f MB, "
           "bones20k.dsf %.1f MB\n",
           now_seconds() - start, file_size(big) / 1e6, file_size(big_gz) / 1e6,
           file_size(big10) / 1e6, file_size(bones) / 1e6);

    struct measure gunzip = {0}, gz = {0}, cat = {0}, plain = {0};
    double parse = 0;
    for (int r = 0; r < rounds; r++) {
        char *gzip_argv[] = {"gzip", "-dc", big_gz, NULL};
        char *cat_argv[] = {"cat", big, NULL};
        keep_best(&gunzip, run(gzip_argv, NULL));
        keep_best(&gz, ingest(big_gz));
        keep_best(&cat, run(cat_argv, NULL));
        keep_best(&plain, ingest(big));
        double p = parse_in_memory(big);
        if (p > 0 && (parse == 0 || p < parse))
            parse = p;
    }
    char script[1200];
    snprintf(script, sizeof script, "import json,gzip; json.load(gzip.open('%s'))", big_gz);
    char *python_argv[] = {"python3", "-c", script, NULL};
    struct measure python = run(python_argv, NULL);

    double r1 = gz.wall / gunzip.wall, r1c = gz.cpu / gunzip.cpu;
    printf("ingest big.dsf.gz %.3f s [cpu %.3f], gzip -dc %.3f s [cpu %.3f]: %.2fx [cpu %.2fx] "
           "(target <= 1.5x) %s\n",
           gz.wall, gz.cpu, gunzip.wall, gunzip.cpu, r1, r1c, verdict(r1 <= 1.5));
    double r2 = python.wall / gz.wall, r2c = python.cpu / gz.cpu;
    printf("python3 json.load %.3f s [cpu %.3f]: %.1fx [cpu %.1fx] the ingest's time (target "
           ">= 10x) %s\n",
           python.wall, python.cpu, r2, r2c, verdict(r2 >= 10 && python.status == 0));
    double reference = cat.wall + parse, r3 = plain.wall / reference;
    printf("ingest big.dsf %.3f s [cpu %.3f], cat %.3f s + parse in memory %.3f s: %.2fx "
           "(target <= 1.5x) %s\n",
           plain.wall, plain.cpu, cat.wall, parse, r3, verdict(parse > 0 && r3 <= 1.5));
    printf("peak RSS: ingest of big.dsf.gz %.1f MiB, of big.dsf %.1f MiB (target <= 64 MiB) %s\n",
           gz.rss_kb / 1024.0, plain.rss_kb / 1024.0,
           verdict(gz.rss_kb <= 64 * 1024 && plain.rss_kb <= 64 * 1024 && gz.status == 0 &&
                   plain.status == 0));

    /* 79 million values: past the default --max-json-values (16 million),
     * which counts skipped values too, as it did. */
    struct measure ten = ingest_with(big10, "--max-json-values", "200000000");
    char *gzip10_argv[] = {"gzip", "-dc", big10, NULL};
    struct measure gunzip10 = run(gzip10_argv, NULL);
    printf("ingest big10.dsf.gz %.2f s (gzip -dc %.2f s: %.2fx), peak RSS %.1f MiB (target <= "
           "64 MiB) %s\n",
           ten.wall, gunzip10.wall, ten.wall / gunzip10.wall, ten.rss_kb / 1024.0,
           verdict(ten.rss_kb <= 64 * 1024 && ten.status == 0));

    /* The best of the rounds, as for big.dsf: one run on a shared machine
     * measures the neighbours as much as the ingest. */
    struct measure many = {0};
    for (int r = 0; r < rounds; r++)
        keep_best(&many, ingest(bones));
    double mb = file_size(bones) / 1e6;
    printf("ingest bones20k.dsf (20,001 nodes, %.0f MB), best of %d: %.2f s [cpu %.2f], %.1f MB/s "
           "[cpu %.1f MB/s] (target >= 40) %s; peak RSS %.1f MiB (target <= 64 MiB) %s\n",
           mb, rounds, many.wall, many.cpu, mb / many.wall, mb / many.cpu,
           verdict(mb / many.wall >= 40 && many.status == 0), many.rss_kb / 1024.0,
           verdict(many.rss_kb <= 64 * 1024));

    curl_global_init(CURL_GLOBAL_DEFAULT);
    daemon_rss(big_gz);
    curl_global_cleanup();

    snprintf(cmd, sizeof cmd, "rm -rf '%s'", work);
    return sh(cmd) == 0 ? 0 : 1;
}
