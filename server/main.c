/*
 * main: dsond's entry point: `serve` runs the daemon until SIGTERM/SIGINT;
 * `ingest` ingests files into the cache offline (batch jobs, image builds).
 */
#include <errno.h>
#include <jansson.h>
#ifdef __GLIBC__
#include <malloc.h>
#endif
#include <netdb.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/time.h>
#include <time.h>
#include <unistd.h>

#include "api.h"
#include "cache.h"
#include "config.h"
#include "follow.h"
#include "formula.h"
#include "http.h"
#include "ingest.h"
#include "log.h"
#include "pipeline.h"
#include "roots.h"
#include "scan.h"
#include "uri.h"
#include "utf8.h"

static double monotonic_now(void)
{
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)now.tv_sec + (double)now.tv_nsec / 1e9;
}

/* The part of --drain-seconds kept for the answers of what is cut off at
 * its end: half a second, or half the drain when it is shorter. */
#define DRAIN_CUT_MARGIN_SECONDS 0.5
/* The least time those answers get, when the drain left none (a drain of 0,
 * or a second signal): a few milliseconds is what they take. */
#define DRAIN_CUT_FLUSH_SECONDS 0.25

/*
 * Waits until `deadline` (monotonic seconds) or until `until_idle` and
 * nothing is pending (http_pending), whichever is first, looking every
 * 10 ms. Returns the number of a stop signal that arrived meanwhile (the
 * operator asking twice: stop waiting), or 0.
 */
static int wait_for(const sigset_t *signals, struct http_server *server, double deadline,
                    bool until_idle)
{
    for (;;) {
        if (until_idle && http_pending(server) == 0)
            return 0;
        double left = deadline - monotonic_now();
        if (left <= 0)
            return 0;
        if (left > 0.01)
            left = 0.01;
        struct timespec step = {0, (long)(left * 1e9)};
        int number = sigtimedwait(signals, NULL, &step);
        if (number > 0)
            return number;
    }
}

/* The option that an error of http_start is about, when it is one. */
static const char *config_option_for(const char *code)
{
    static const struct {
        const char *code, *option;
    } table[] = {
        {"invalid-content-root", "--content-root"},
        {"invalid-listen", "--listen"},
        {"insecure-listen", "--listen"},
        {"cache-open", "--db"},
        {"cache-too-new", "--db"},
        {"cache-too-old", "--db"},
    };
    for (size_t i = 0; i < sizeof table / sizeof table[0]; i++)
        if (strcmp(code, table[i].code) == 0)
            return table[i].option;
    return NULL;
}

/*
 * --heap-keep-bytes. glibc gives freed memory back to the system past
 * 128 KiB at the top of a heap, and serves allocations past its mmap
 * threshold (128 KiB, rising to at most 32 MiB on 64-bit systems as they
 * are freed) with fresh mappings; a query's buffers are then new memory
 * every time, and on a virtual machine a page touched for the first time
 * costs more than most of the work (a 100,000-bone chain's leaf query:
 * 0.18 s of page faults against 0.02 s kept). Each malloc arena (glibc
 * makes up to 8 a CPU, shared by the threads) keeps up to `bytes`;
 * mappings stay for allocations past glibc's most, 4 MiB times the size of
 * a long. Returns 1 when the C library took the settings, 0 when `bytes`
 * is 0 or the library is not glibc (nothing changed), -1 when glibc
 * refused one.
 */
static int keep_heap(size_t bytes)
{
    if (bytes == 0)
        return 0;
#ifdef __GLIBC__
    const size_t most_mapped = (size_t)4 * 1024 * 1024 * sizeof(long);
    size_t mapped_above = bytes < most_mapped ? bytes : most_mapped;
    if (mallopt(M_MMAP_THRESHOLD, (int)mapped_above) != 1 ||
        mallopt(M_TRIM_THRESHOLD, (int)bytes) != 1)
        return -1;
    return 1;
#else
    return 0;
#endif
}

/*
 * Runs the daemon until SIGTERM or SIGINT, then stops gracefully: readiness
 * turns 503 for --drain-delay, new connections are refused, in-flight
 * requests get --drain-seconds to finish, and the cache is closed. What
 * still runs when the drain is about to end is cut (http_cut): it gives up,
 * rolls back and is answered 503 draining in the drain's last moments,
 * rather than left to commit after its client was cut off. Returns the exit
 * status: 0 after a stop, CONFIG_EXIT_CONFIG when the configuration cannot
 * be served, 1 for other start-up failures.
 */
static int serve(const struct config *config)
{
    struct http_server *server = NULL;
    struct err err;
    unsigned port = 0;
    sigset_t signals;
    int signal_number = 0;
    err_init(&err);

    /* Block the stop signals before any thread exists, so that every MHD
     * thread inherits the mask and only sigwait below receives them. */
    sigemptyset(&signals);
    sigaddset(&signals, SIGTERM);
    sigaddset(&signals, SIGINT);
    pthread_sigmask(SIG_BLOCK, &signals, NULL);
    /* A file-size limit (RLIMIT_FSIZE, systemd's LimitFSIZE=) is a full disk
     * to dsond: the write fails with EFBIG and is answered 507, rather than
     * the signal killing the process. */
    (void)signal(SIGXFSZ, SIG_IGN);

    int kept = keep_heap(config->heap_keep_bytes);
    if (kept < 0 || (kept == 0 && config->heap_keep_bytes > 0))
        log_event("warn", "heap settings not applied",
                  json_pack("{s:I, s:s}", "heap_keep_bytes", (json_int_t)config->heap_keep_bytes,
                            "detail",
                            kept < 0 ? "glibc refused them: it keeps its own trim and mmap "
                                       "thresholds"
                                     : "not glibc: the C library keeps its own settings"));
    char *described = config_describe(config);
    json_t *effective = described != NULL ? json_loads(described, 0, NULL) : NULL;
    free(described);
    log_event("info", "configuration",
              json_pack("{s:s, s:s, s:o?}", "version", DSOND_VERSION, "commit", DSOND_COMMIT,
                        "config", effective));
    if (http_start(config, &server, &port, &err) != 0) {
        const char *option = config_option_for(err.code);
        log_event("error", "start-up failed",
                  json_pack("{s:s, s:s}", "code", err.code, "detail", err.detail));
        if (option != NULL && strstr(err.detail, option) == NULL)
            (void)fprintf(stderr, "dsond: %s: %s\n", option, err.detail);
        else
            (void)fprintf(stderr, "dsond: %s\n", err.detail);
        int status = option != NULL ? CONFIG_EXIT_CONFIG : 1;
        err_free(&err);
        return status;
    }
    log_event("info", "listening",
              json_pack("{s:s, s:i, s:s, s:b}", "host", config->listen_host, "port", (int)port,
                        "db", config->db_path, "writes_need_token", config->token != NULL));
    sigwait(&signals, &signal_number);

    double started = monotonic_now();
    log_event("info", "shutting down",
              json_pack("{s:i, s:I, s:i, s:i}", "signal", signal_number, "in_flight",
                        (json_int_t)http_in_flight(server), "drain_delay",
                        (int)config->drain_delay_seconds, "drain_seconds",
                        (int)config->drain_seconds));
    http_drain_begin(server);
    int again = 0;
    if (config->drain_delay_seconds > 0)
        again = wait_for(&signals, server, started + config->drain_delay_seconds, false);
    if (http_quiesce(server, &err) != 0) {
        log_event("warn", "quiesce failed", json_pack("{s:s}", "detail", err.detail));
        err_clear(&err);
    }
    log_event("info", "draining",
              json_pack("{s:I}", "in_flight", (json_int_t)http_in_flight(server)));
    double drain_end = monotonic_now() + config->drain_seconds;
    double margin = config->drain_seconds / 2.0 < DRAIN_CUT_MARGIN_SECONDS
                        ? config->drain_seconds / 2.0
                        : DRAIN_CUT_MARGIN_SECONDS;
    if (again == 0)
        again = wait_for(&signals, server, drain_end - margin, true);
    long cut = http_pending(server);
    if (cut > 0) {
        log_event("warn", "drain time running out",
                  json_pack("{s:I, s:s}", "in_flight", (json_int_t)http_in_flight(server), "detail",
                            "what still runs gives up and is answered 503 draining; writes "
                            "not yet committed roll back"));
        http_cut(server);
        double flush_end = monotonic_now() + DRAIN_CUT_FLUSH_SECONDS;
        if (again == 0 && drain_end > flush_end)
            flush_end = drain_end;
        int third = wait_for(&signals, server, flush_end, true);
        if (again == 0)
            again = third;
    }
    long left = http_in_flight(server);
    json_t *drained = json_pack("{s:I, s:f, s:I}", "in_flight", (json_int_t)left, "seconds",
                                monotonic_now() - started, "cut", (json_int_t)cut);
    if (again != 0)
        json_object_set_new(drained, "second_signal", json_integer(again));
    /* Requests still in flight are cut off by http_stop, except those in a
     * handler, which finish first: no transaction is left half-done. */
    log_event(left == 0 ? "info" : "warn", left == 0 ? "drained" : "drain cut short", drained);
    http_stop(server);
    log_event("info", "stopped", json_pack("{s:i}", "exit_status", 0));
    err_free(&err);
    return 0;
}

static struct cache *single_cache(void *context)
{
    return context;
}

/* A one-line progress bar, redrawn in place, for people at a terminal. */
static void draw_progress(void *context, const struct scan_progress *progress)
{
    (void)context;
    json_t *report = scan_progress_json(progress);
    double rate = json_real_value(json_object_get(report, "bytes_per_second")) / 1e6;
    json_t *eta = json_object_get(report, "eta_seconds");
    size_t width = 30, filled = progress->total > 0 ? width * progress->seen / progress->total : 0;
    char bar[64];
    for (size_t i = 0; i < width; i++)
        bar[i] = i < filled ? '#' : '.';
    bar[width] = '\0';
    if (progress->state == SCAN_WALKING)
        (void)fprintf(stderr, "\rwalking the content roots...");
    else {
        char remaining[32] = "--";
        if (json_is_real(eta))
            (void)snprintf(remaining, sizeof remaining, "%.0fs", json_real_value(eta));
        (void)fprintf(stderr, "\r[%s] %zu/%zu files, %zu failed, %.1f MB/s, ETA %s      ", bar,
                      progress->seen, progress->total, progress->failed, rate, remaining);
    }
    (void)fflush(stderr);
    json_decref(report);
}

static int scan_roots(const struct config *config, struct cache *cache, struct roots *roots)
{
    struct scan_progress progress;
    struct err err;
    bool terminal = isatty(STDERR_FILENO);
    struct scan_hooks hooks = {single_cache, NULL, terminal ? draw_progress : NULL, NULL, cache};
    err_init(&err);
    int rc = scan_run(roots, &config->limits, config->prune, &hooks, &progress, &err);
    if (terminal)
        (void)fputc('\n', stderr);
    json_t *report = scan_progress_json(&progress);
    char *text = report != NULL ? json_dumps(report, JSON_COMPACT | JSON_REAL_PRECISION(6)) : NULL;
    if (text != NULL)
        printf("%s\n", text);
    free(text);
    json_decref(report);
    int status = rc == 0 && progress.failed == 0 ? 0 : 1;
    if (rc != 0)
        (void)fprintf(stderr, "dsond ingest: %s\n", err.detail);
    scan_progress_free(&progress);
    err_free(&err);
    return status;
}

/* A file named on the command line, as a JSON string: its name need not be
 * UTF-8, which jansson would refuse, so such bytes are shown as U+FFFD. */
static json_t *shown_file(const char *name)
{
    char *shown = utf8_scrub_dup(name);
    json_t *out = json_string(shown != NULL ? shown : "");
    free(shown);
    return out;
}

/* Prints one file's answer (stdout) or problem (stderr); 1 when it failed. */
static int print_outcome(const char *file, int rc, json_t *answer, const struct err *err)
{
    if (rc == 0) {
        json_object_set_new(answer, "file", shown_file(file));
        char *text = json_dumps(answer, JSON_COMPACT);
        if (text != NULL)
            printf("%s\n", text);
        free(text);
        json_decref(answer);
        return 0;
    }
    json_t *problem = api_problem_body(err, api_status_for(err->kind), NULL);
    json_object_set_new(problem, "file", shown_file(file));
    char *text = json_dumps(problem, JSON_COMPACT);
    (void)fprintf(stderr, "%s\n", text != NULL ? text : err->detail);
    free(text);
    json_decref(problem);
    return 1;
}

struct cli_run {
    const struct config *config;
    struct cache *cache;
    int failures;
};

struct cli_file {
    int rc;
    struct err err;
    struct ingest_prepared *prepared;
};

/* On a worker: the file read and parsed, streamed. */
static void cli_prepare(void *ctx, size_t index, void **result)
{
    struct cli_run *run = ctx;
    struct cli_file *f = calloc(1, sizeof *f);
    if (f == NULL)
        return;
    err_init(&f->err);
    struct stat info;
    int fd =
        scan_open_file(run->config->files[index], run->config->limits.body_bytes, &info, &f->err);
    f->rc = fd >= 0 ? ingest_prepare_fd(&run->config->limits, NULL, fd, &f->prepared, &f->err) : -1;
    if (fd >= 0)
        close(fd);
    *result = f;
}

static void cli_drop(void *ctx, void *result)
{
    (void)ctx;
    struct cli_file *f = result;
    if (f == NULL)
        return;
    ingest_prepared_free(f->prepared);
    err_free(&f->err);
    free(f);
}

/* On the main thread, in order: stored and answered. */
static bool cli_take(void *ctx, size_t index, void *result, bool more_ready)
{
    (void)more_ready;
    struct cli_run *run = ctx;
    struct cli_file *f = result;
    json_t *answer = NULL;
    enum cache_store_status status;
    struct err err;
    err_init(&err);
    int rc = -1;
    if (f == NULL)
        err_nomem(&err);
    else if (f->rc != 0)
        rc = -1, err = f->err, f->err.extra = NULL;
    else
        rc = ingest_commit(run->cache, f->prepared, NULL, &answer, &status, &err);
    run->failures += print_outcome(run->config->files[index], rc, answer, &err);
    err_free(&err);
    cli_drop(ctx, f);
    return true;
}

static int ingest_files(const struct config *config)
{
    struct cache *cache = NULL;
    struct roots *roots = NULL;
    struct scan_ingest_context on_demand = {0};
    struct err err;
    int failures = 0;
    char *as_path = NULL;
    err_init(&err);
    (void)signal(SIGXFSZ, SIG_IGN); /* a file-size limit is a full disk, as in serve */
    if (roots_open(config->content_roots, config->content_root_count, &roots, &err) != 0) {
        (void)fprintf(stderr, "dsond ingest: %s\n", err.detail);
        err_free(&err);
        return CONFIG_EXIT_CONFIG;
    }
    if (cache_open(config->db_path, &cache, &err) != 0) {
        (void)fprintf(stderr, "dsond ingest: %s\n", err.detail);
        err_free(&err);
        roots_free(roots);
        return 1;
    }
    on_demand.roots = roots;
    on_demand.limits = &config->limits;
    cache_set_ingest(cache, scan_ingest, &on_demand);
    cache_set_change_log(cache, config->limits.change_log);
    if (config->file_count == 0) {
        int status = scan_roots(config, cache, roots);
        cache_close(cache);
        roots_free(roots);
        return status;
    }
    if (config->ingest_as != NULL &&
        uri_decode(config->ingest_as, strlen(config->ingest_as), &as_path, &err) != 0) {
        (void)fprintf(stderr, "dsond ingest: --as: %s\n", err.detail);
        cache_close(cache);
        roots_free(roots);
        err_free(&err);
        return 1;
    }
    if (config->file_count == 1) {
        /* One file (perhaps --as): streamed and stored on this thread. */
        json_t *answer = NULL;
        enum cache_store_status status;
        struct stat info;
        int fd = scan_open_file(config->files[0], config->limits.body_bytes, &info, &err);
        int rc =
            fd >= 0 ? ingest_fd(cache, &config->limits, as_path, fd, &answer, &status, &err) : -1;
        if (fd >= 0)
            close(fd);
        failures += print_outcome(config->files[0], rc, answer, &err);
    } else {
        /* Many: parsed on every core, stored one by one in the order given. */
        struct cli_run run = {config, cache, 0};
        static const struct pipeline_fns fns = {cli_prepare, cli_take, cli_drop};
        unsigned workers = pipeline_workers(config->file_count);
        if (pipeline_run(config->file_count, workers > 1 ? workers : 0,
                         (size_t)(workers > 0 ? workers : 1) * 4, &fns, &run, &err) != 0) {
            (void)fprintf(stderr, "dsond ingest: %s\n", err.detail);
            failures++;
        }
        failures += run.failures;
    }
    free(as_path);
    err_free(&err);
    cache_close(cache);
    roots_free(roots);
    return failures == 0 ? 0 : 1;
}

/* mkdir -p of the folder that will hold `path`. */
static int make_folders_for(const char *path)
{
    char *copy = strdup(path);
    if (copy == NULL)
        return -1;
    for (char *p = copy + 1; *p != '\0'; p++) {
        if (*p != '/')
            continue;
        *p = '\0';
        if (mkdir(copy, 0755) != 0 && errno != EEXIST) {
            free(copy);
            return -1;
        }
        *p = '/';
    }
    free(copy);
    return 0;
}

/*
 * `dsond snapshot --from URL`: the writer's GET /v1/snapshot, checked, then
 * renamed over --db (atomically: a cache file there is replaced whole or not
 * at all). One JSON line on stdout; exit 0, or 1 after a problem on stderr.
 */
static int fetch_snapshot(const struct config *config)
{
    struct err err;
    struct cache_snapshot_info info;
    char temp[4200];
    err_init(&err);
    if (make_folders_for(config->db_path) != 0) {
        (void)fprintf(stderr, "dsond snapshot: cannot create the folder of %s: %s\n",
                      config->db_path, strerror(errno));
        return 1;
    }
    if (follow_download(config->follow_url, config->db_path, config->max_snapshot_bytes, NULL, NULL,
                        temp, sizeof temp, &info, &err) != 0 ||
        (rename(temp, config->db_path) != 0 &&
         err_set(&err, ERR_INTERNAL, "snapshot-failed", "cannot rename %s over %s: %s", temp,
                 config->db_path, strerror(errno)) != 0)) {
        json_t *problem = api_problem_body(&err, api_status_for(err.kind), NULL);
        char *text = problem != NULL ? json_dumps(problem, JSON_COMPACT) : NULL;
        (void)fprintf(stderr, "%s\n", text != NULL ? text : err.detail);
        free(text);
        json_decref(problem);
        unlink(temp);
        err_free(&err);
        return 1;
    }
    json_t *line = json_pack("{s:s, s:s, s:I, s:s, s:I}", "from", config->follow_url, "db",
                             config->db_path, "latest", (json_int_t)info.latest, "cache_id",
                             info.cache_id, "bytes", (json_int_t)info.bytes);
    char *text = line != NULL ? json_dumps(line, JSON_COMPACT) : NULL;
    if (text != NULL)
        printf("%s\n", text);
    free(text);
    json_decref(line);
    err_free(&err);
    return 0;
}

/*
 * One GET /healthz over a raw socket: the container image has no curl, and
 * the probe must not need the token or the database. A wildcard listen
 * address is probed on loopback.
 */
static int healthcheck(const struct config *config)
{
    const char *host = config->listen_host;
    if (strcmp(host, "0.0.0.0") == 0 || strcmp(host, "*") == 0)
        host = "127.0.0.1";
    else if (strcmp(host, "::") == 0)
        host = "::1";
    char port[8];
    (void)snprintf(port, sizeof port, "%u", config->listen_port);
    struct addrinfo hints = {0}, *result = NULL;
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_STREAM;
    hints.ai_flags = AI_NUMERICSERV;
    if (getaddrinfo(host, port, &hints, &result) != 0 || result == NULL) {
        (void)fprintf(stderr, "dsond healthcheck: cannot resolve %s\n", host);
        return 1;
    }
    int fd = socket(result->ai_family, SOCK_STREAM | SOCK_CLOEXEC, 0);
    int status = 1;
    struct timeval timeout = {2, 0};
    if (fd < 0)
        goto out;
    setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
    setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &timeout, sizeof timeout);
    if (connect(fd, result->ai_addr, result->ai_addrlen) != 0) {
        (void)fprintf(stderr, "dsond healthcheck: cannot connect to %s:%s\n", host, port);
        goto out;
    }
    char request[400], answer[64] = "";
    /* Host as a URL writes it (an IPv6 address in brackets), with the port. */
    bool ipv6 = strchr(host, ':') != NULL;
    int len = snprintf(request, sizeof request,
                       "GET /healthz HTTP/1.1\r\nHost: %s%s%s:%s\r\nConnection: close\r\n\r\n",
                       ipv6 ? "[" : "", host, ipv6 ? "]" : "", port);
    if (write(fd, request, (size_t)len) != len)
        goto out;
    ssize_t got = read(fd, answer, sizeof answer - 1);
    if (got > 0)
        answer[got] = '\0';
    if (strncmp(answer, "HTTP/1.1 200", 12) == 0 || strncmp(answer, "HTTP/1.0 200", 12) == 0)
        status = 0;
    else
        (void)fprintf(stderr, "dsond healthcheck: /healthz did not answer 200\n");
out:
    if (fd >= 0)
        close(fd);
    freeaddrinfo(result);
    return status;
}

int main(int argc, char **argv)
{
    struct config config;
    int rc = config_parse(&config, argc, argv);
    if (rc != 0) {
        config_free(&config);
        return rc;
    }
    json_object_seed(0);
    /* Bounds that core/ applies process-wide, set before any thread starts. */
    uri_set_max_path_bytes(config.limits.path_bytes);
    formula_set_max_operations(config.limits.formula_operations);
    switch (config.command) {
    case CONFIG_HELP:
        config_print_help(stdout);
        break;
    case CONFIG_HEALTHCHECK:
        rc = healthcheck(&config);
        break;
    case CONFIG_VERSION:
        printf("dsond %s (%s)\n", DSOND_VERSION, DSOND_COMMIT);
        break;
    case CONFIG_SERVE:
        rc = serve(&config);
        break;
    case CONFIG_INGEST:
        rc = ingest_files(&config);
        break;
    case CONFIG_SNAPSHOT:
        rc = fetch_snapshot(&config);
        break;
    }
    /* --help and --version succeed only when their text was written (not to a full disk). */
    if ((config.command == CONFIG_HELP || config.command == CONFIG_VERSION) &&
        (fflush(stdout) != 0 || ferror(stdout))) {
        (void)fprintf(stderr, "dsond: cannot write to the standard output: %s\n", strerror(errno));
        if (rc == 0)
            rc = 1;
    }
    config_free(&config);
    return rc;
}
