/*
 * crash_test: kill -9 during ingest (issue 10, Tests). Ten times a real
 * dsond is killed with SIGKILL at a random moment of an ingest: on even
 * rounds while it stores an uploaded figure of some 6,000 nodes (a PUT
 * that replaces the version stored), on odd rounds while a scan of a
 * content root re-ingests its 12 files (rewritten before each scan). After
 * each kill, with no server running:
 *
 *   - PRAGMA integrity_check answers "ok" and foreign keys hold;
 *   - every file in the cache is whole: its sha256 is one of the versions
 *     written, and its node and channel rows are exactly that version's
 *     (a file may also be absent, never half there);
 *
 * and the restarted server answers /readyz and lists the same files.
 *
 * The kill moment is uniform in [0, 1.2 D] after the request was sent,
 * where D is how long the same work took uninterrupted just before; the
 * seed is printed and DSOND_CRASH_SEED replays a run. Where each kill fell
 * (before the answer, or after it) is printed, never asserted.
 */
#define _GNU_SOURCE /* asprintf */
#include <arpa/inet.h>
#include <errno.h>
#include <jansson.h>
#include <netinet/in.h>
#include <signal.h>
#include <sqlite3.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "../unit/harness.h"
#include "api_client.h"
#include "sha256.h"

#define ROUNDS          10
#define FIGURE_PATH     "/data/dsond/Crash/Big.dsf"
#define FIGURE_NODES    6000
#define ROOT_FILES      12
#define ROOT_FILE_NODES 500

/* What one version of one file is: the test checks the cache against it. */
struct version {
    char sha[65];
    long long nodes;
    long long channels;
};

/* Every version of every content path the test has written. */
struct expected {
    json_t *versions; /* path -> [{sha, nodes, channels}, ...] */
};

static void expect(struct expected *e, const char *path, const char *text, size_t len,
                   long long nodes, long long channels)
{
    char sha[65];
    sha256_hex(text, len, sha);
    json_t *list = json_object_get(e->versions, path);
    if (list == NULL) {
        list = json_array();
        json_object_set_new(e->versions, path, list);
    }
    json_array_append_new(list, json_pack("{s:s, s:I, s:I}", "sha", sha, "nodes", (json_int_t)nodes,
                                          "channels", (json_int_t)channels));
}

/*
 * A figure "Fig" and `bones` bones under it, each with a center point and
 * a rotation (6 channels); `shift` moves every center so that versions
 * differ. New text; *nodes and *channels say what the cache must hold.
 */
static char *figure_text(const char *path, int bones, int shift, long long *nodes,
                         long long *channels)
{
    size_t cap = (size_t)bones * 260 + 512, used = 0;
    char *text = malloc(cap);
    if (text == NULL)
        return NULL;
    used += (size_t)snprintf(text + used, cap - used,
                             "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"%s\"},"
                             "\"node_library\":[{\"id\":\"Fig\",\"type\":\"figure\"}",
                             path);
    for (int i = 0; i < bones; i++)
        used += (size_t)snprintf(
            text + used, cap - used,
            ",{\"id\":\"b%d\",\"type\":\"bone\",\"parent\":\"#Fig\",\"center_point\":["
            "{\"id\":\"x\",\"value\":%d},{\"id\":\"y\",\"value\":%d},{\"id\":\"z\",\"value\":0}],"
            "\"rotation\":[{\"id\":\"x\",\"value\":0},{\"id\":\"y\",\"value\":0},"
            "{\"id\":\"z\",\"value\":0}]}",
            i, i % 100 + shift, i / 100);
    used += (size_t)snprintf(text + used, cap - used, "]}");
    *nodes = 1 + bones;
    *channels = 6LL * bones;
    return text;
}

/* ---- the cache, read directly ---- */

static long long count_rows(sqlite3 *db, const char *sql, long long file_id)
{
    sqlite3_stmt *stmt = NULL;
    long long count = -1;
    if (sqlite3_prepare_v2(db, sql, -1, &stmt, NULL) == SQLITE_OK) {
        sqlite3_bind_int64(stmt, 1, file_id);
        if (sqlite3_step(stmt) == SQLITE_ROW)
            count = sqlite3_column_int64(stmt, 0);
    }
    sqlite3_finalize(stmt);
    return count;
}

/*
 * Opens the cache the killed server left (its WAL is recovered by the
 * open), checks its integrity and that each file is one whole version of
 * what was written. Returns the number of files, or -1.
 */
static int check_cache(const char *db_path, const struct expected *e, int round)
{
    sqlite3 *db = NULL;
    int files = -1;
    if (sqlite3_open_v2(db_path, &db, SQLITE_OPEN_READWRITE, NULL) != SQLITE_OK) {
        harness_fail(__FILE__, __LINE__, "round %d: cannot open %s: %s", round, db_path,
                     db != NULL ? sqlite3_errmsg(db) : "?");
        sqlite3_close(db);
        return -1;
    }
    sqlite3_busy_timeout(db, 5000);
    sqlite3_stmt *stmt = NULL;
    if (sqlite3_prepare_v2(db, "PRAGMA integrity_check", -1, &stmt, NULL) == SQLITE_OK) {
        int rows = 0;
        while (sqlite3_step(stmt) == SQLITE_ROW) {
            const char *line = (const char *)sqlite3_column_text(stmt, 0);
            CHECK_MSG(rows++ == 0 && line != NULL && strcmp(line, "ok") == 0,
                      "round %d: integrity_check: %s", round, line != NULL ? line : "(null)");
        }
        CHECK_MSG(rows == 1, "round %d: integrity_check gave %d rows", round, rows);
    } else {
        harness_fail(__FILE__, __LINE__, "round %d: integrity_check: %s", round,
                     sqlite3_errmsg(db));
    }
    sqlite3_finalize(stmt);
    if (sqlite3_prepare_v2(db, "PRAGMA foreign_key_check", -1, &stmt, NULL) == SQLITE_OK) {
        CHECK_MSG(sqlite3_step(stmt) == SQLITE_DONE, "round %d: a foreign key does not hold",
                  round);
    }
    sqlite3_finalize(stmt);

    if (sqlite3_prepare_v2(db, "SELECT file_id, path, sha256, node_count FROM files", -1, &stmt,
                           NULL) != SQLITE_OK) {
        harness_fail(__FILE__, __LINE__, "round %d: %s", round, sqlite3_errmsg(db));
        goto out;
    }
    files = 0;
    while (sqlite3_step(stmt) == SQLITE_ROW) {
        long long file_id = sqlite3_column_int64(stmt, 0);
        const char *path = (const char *)sqlite3_column_text(stmt, 1);
        const char *sha = (const char *)sqlite3_column_text(stmt, 2);
        long long node_count = sqlite3_column_int64(stmt, 3);
        long long nodes = count_rows(db, "SELECT count(*) FROM nodes WHERE file_id = ?", file_id);
        long long channels =
            count_rows(db, "SELECT count(*) FROM channels WHERE file_id = ?", file_id) +
            count_rows(db,
                       "SELECT coalesce(sum(length(channel_texts) - "
                       "length(replace(channel_texts, char(10), ''))), 0) FROM nodes "
                       "WHERE file_id = ?",
                       file_id);
        const json_t *match = NULL;
        size_t i;
        json_t *v;
        json_array_foreach(json_object_get(e->versions, path != NULL ? path : ""), i, v)
        {
            if (strcmp(json_string_value(json_object_get(v, "sha")), sha != NULL ? sha : "") == 0)
                match = v;
        }
        if (match == NULL) {
            harness_fail(__FILE__, __LINE__, "round %d: %s has sha256 %s, no version written",
                         round, path != NULL ? path : "(null)", sha != NULL ? sha : "(null)");
        } else {
            long long want_nodes = json_integer_value(json_object_get(match, "nodes"));
            long long want_channels = json_integer_value(json_object_get(match, "channels"));
            CHECK_MSG(node_count == want_nodes && nodes == want_nodes && channels == want_channels,
                      "round %d: %s (sha256 %.12s) is not whole: node_count %lld, %lld node "
                      "rows, %lld channel rows; its version has %lld nodes and %lld channels",
                      round, path, sha, node_count, nodes, channels, want_nodes, want_channels);
        }
        files++;
    }
out:
    sqlite3_finalize(stmt);
    sqlite3_close(db);
    return files;
}

/* ---- the server ---- */

/* A request sent on a new connection, its answer not read yet. Returns the
 * socket, or -1. */
static int send_request(int port, const char *request, size_t len)
{
    int fd = raw_connect(port, NULL);
    if (fd >= 0 && !raw_send_all(fd, request, len)) {
        close(fd);
        fd = -1;
    }
    return fd;
}

/* The status of the answer on `fd` (waiting at most `seconds`), 0 when none. */
static int read_status(int fd, double seconds)
{
    struct timeval timeout = {(time_t)seconds, (suseconds_t)((seconds - (time_t)seconds) * 1e6)};
    setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
    char head[64] = "";
    size_t used = 0;
    while (used < 12) {
        ssize_t n = recv(fd, head + used, sizeof head - 1 - used, 0);
        if (n <= 0)
            break;
        used += (size_t)n;
    }
    head[used] = '\0';
    return strncmp(head, "HTTP/1.", 7) == 0 && used >= 12 ? atoi(head + 9) : 0;
}

/* Whether an answer has arrived on `fd` by now. */
static bool answered(int fd)
{
    char byte;
    return recv(fd, &byte, 1, MSG_PEEK | MSG_DONTWAIT) > 0;
}

static void kill_server(struct api_server *s)
{
    kill(s->pid, SIGKILL);
    int status = 0;
    waitpid(s->pid, &status, 0);
    CHECK_MSG(WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL,
              "dsond ended on its own before the kill (status 0x%x)", (unsigned)status);
    s->pid = 0;
}

static void sleep_seconds(double seconds)
{
    struct timespec t = {(time_t)seconds, (long)((seconds - (time_t)seconds) * 1e9)};
    while (nanosleep(&t, &t) != 0 && errno == EINTR)
        ;
}

static char *put_request(const char *path, const char *body, size_t len, size_t *out_len)
{
    char *text = NULL;
    int n = asprintf(&text,
                     "PUT /v1/files%s HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n"
                     "Content-Length: %zu\r\n\r\n",
                     path, len);
    if (n < 0)
        return NULL;
    char *whole = realloc(text, (size_t)n + len);
    if (whole == NULL) {
        free(text);
        return NULL;
    }
    memcpy(whole + n, body, len);
    *out_len = (size_t)n + len;
    return whole;
}

static const char scan_request[] =
    "POST /v1/scan HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\nContent-Length: 0\r\n\r\n";

/* Whether the scan has ended (any state but walking and ingesting). */
static bool scan_over(const struct api_server *s)
{
    struct api_response r;
    api_get(s, "/v1/scan", &r);
    const char *state = api_json_str(r.json, "state");
    bool over = r.status == 200 && state != NULL && strcmp(state, "walking") != 0 &&
                strcmp(state, "ingesting") != 0;
    api_response_free(&r);
    return over;
}

/* Writes the content root's files as version `v`, recording each. */
static bool write_root(const char *root, int v, struct expected *e)
{
    for (int i = 0; i < ROOT_FILES; i++) {
        char path[128], host[512];
        snprintf(path, sizeof path, "/data/dsond/Crash/Root%02d.dsf", i);
        snprintf(host, sizeof host, "%s%s", root, path);
        long long nodes, channels;
        char *text = figure_text(path, ROOT_FILE_NODES + 50 * v + i, v, &nodes, &channels);
        FILE *f = text != NULL ? fopen(host, "w") : NULL;
        bool ok = f != NULL && fputs(text, f) >= 0;
        if (f != NULL && fclose(f) != 0)
            ok = false;
        if (ok)
            expect(e, path, text, strlen(text), nodes, channels);
        free(text);
        if (!ok) {
            harness_fail(__FILE__, __LINE__, "cannot write %s", host);
            return false;
        }
    }
    return true;
}

static bool make_dirs(const char *root)
{
    char path[512];
    const char *parts[] = {"", "/data", "/data/dsond", "/data/dsond/Crash"};
    for (size_t i = 0; i < sizeof parts / sizeof parts[0]; i++) {
        snprintf(path, sizeof path, "%s%s", root, parts[i]);
        if (mkdir(path, 0755) != 0 && errno != EEXIST)
            return false;
    }
    return true;
}

static void remove_root(const char *root)
{
    for (int i = 0; i < ROOT_FILES; i++) {
        char host[512];
        snprintf(host, sizeof host, "%s/data/dsond/Crash/Root%02d.dsf", root, i);
        unlink(host);
    }
    const char *parts[] = {"/data/dsond/Crash", "/data/dsond", "/data", ""};
    for (size_t i = 0; i < sizeof parts / sizeof parts[0]; i++) {
        char path[512];
        snprintf(path, sizeof path, "%s%s", root, parts[i]);
        rmdir(path);
    }
}

/* Which version of the figure the server holds: 0 or 1, -1 for none. */
static int stored_version(const struct api_server *s, const struct expected *e)
{
    struct api_response r;
    api_get(s, "/v1/files" FIGURE_PATH, &r);
    const char *sha = api_json_str(r.json, "sha256");
    int v = -1;
    json_t *versions = json_object_get(e->versions, FIGURE_PATH);
    for (int i = 0; i < 2 && sha != NULL; i++)
        if (strcmp(json_string_value(json_object_get(json_array_get(versions, (size_t)i), "sha")),
                   sha) == 0)
            v = i;
    api_response_free(&r);
    return v;
}

/* The files the restarted server lists: their count, or -1. */
static int listed_files(const struct api_server *s)
{
    struct api_response r;
    api_get(s, "/v1/files?limit=1000", &r);
    int count = r.status == 200 ? (int)json_array_size(json_object_get(r.json, "files")) : -1;
    api_response_free(&r);
    return count;
}

TEST(kill_9_during_ingest_leaves_every_file_whole_or_absent)
{
    const char *seed_text = getenv("DSOND_CRASH_SEED");
    unsigned seed = seed_text != NULL && seed_text[0] != '\0'
                        ? (unsigned)strtoul(seed_text, NULL, 10)
                        : (unsigned)time(NULL) ^ (unsigned)getpid();
    printf("# seed %u (DSOND_CRASH_SEED=%u replays it)\n", seed, seed);
    srand(seed);

    char root[] = "/tmp/dsond-crash-root-XXXXXX";
    if (mkdtemp(root) == NULL || !make_dirs(root)) {
        harness_fail(__FILE__, __LINE__, "cannot make a content root: %s", strerror(errno));
        return;
    }
    struct expected e = {json_object()};
    struct api_server s;
    const char *const args[] = {"--content-root", root, NULL};
    if (api_server_start(&s, args) != 0) {
        api_server_cleanup(&s);
        remove_root(root);
        return;
    }
    /* Two versions of the figure, and how long one PUT takes. */
    char *figure[2];
    size_t figure_len[2];
    for (int v = 0; v < 2; v++) {
        long long nodes, channels;
        figure[v] = figure_text(FIGURE_PATH, FIGURE_NODES + 500 * v, v, &nodes, &channels);
        figure_len[v] = figure[v] != NULL ? strlen(figure[v]) : 0;
        if (figure[v] != NULL)
            expect(&e, FIGURE_PATH, figure[v], figure_len[v], nodes, channels);
    }
    size_t put_len[2] = {0, 0};
    char *put[2] = {put_request(FIGURE_PATH, figure[0], figure_len[0], &put_len[0]),
                    put_request(FIGURE_PATH, figure[1], figure_len[1], &put_len[1])};
    double put_seconds = 0, scan_seconds = 0;
    if (put[0] != NULL && put[1] != NULL) {
        double t0 = api_now_seconds();
        int fd = send_request(s.port, put[1], put_len[1]);
        int status = fd >= 0 ? read_status(fd, 60) : 0;
        put_seconds = api_now_seconds() - t0;
        CHECK_MSG(status == 201, "the timed PUT answered %d", status);
        if (fd >= 0)
            close(fd);
    }
    /* And one scan of the root. */
    if (write_root(root, 1, &e)) {
        double t0 = api_now_seconds();
        int fd = send_request(s.port, scan_request, sizeof scan_request - 1);
        int status = fd >= 0 ? read_status(fd, 10) : 0;
        if (fd >= 0)
            close(fd);
        CHECK_MSG(status == 202, "the timed scan answered %d", status);
        while (!scan_over(&s) && api_now_seconds() < t0 + 60)
            api_sleep_ms(5);
        scan_seconds = api_now_seconds() - t0;
    }
    printf("# uninterrupted: a PUT of %zu bytes %.3f s, a scan of %d files %.3f s\n", figure_len[1],
           put_seconds, ROOT_FILES, scan_seconds);

    int before_answer = 0, after_answer = 0;
    for (int round = 0; round < ROUNDS && put[0] != NULL && put[1] != NULL; round++) {
        bool scan = round % 2 == 1;
        /* The version the cache does not hold, so that the PUT replaces. */
        int v = scan ? 0 : stored_version(&s, &e) == 0 ? 1 : 0;
        double span = 1.2 * (scan ? scan_seconds : put_seconds);
        double delay = span * (double)rand() / RAND_MAX;
        if (scan && !write_root(root, round / 2 % 2, &e))
            break;
        int fd = scan ? send_request(s.port, scan_request, sizeof scan_request - 1)
                      : send_request(s.port, put[v], put_len[v]);
        CHECK_MSG(fd >= 0, "round %d: cannot send the request", round);
        sleep_seconds(delay);
        /* A scan is answered at once; it is over when its report says so. */
        bool done = scan ? scan_over(&s) : fd >= 0 && answered(fd);
        kill_server(&s);
        if (fd >= 0)
            close(fd);
        done ? after_answer++ : before_answer++;
        /* Frames in the WAL that no checkpoint took: the kill met a write. */
        char wal[400];
        struct stat wal_info;
        snprintf(wal, sizeof wal, "%s-wal", s.db);
        long long wal_bytes = stat(wal, &wal_info) == 0 ? (long long)wal_info.st_size : 0;
        printf("# round %d: %s, killed after %.3f s, %s; the WAL held %lld bytes\n", round,
               scan     ? "a scan"
               : v == 0 ? "a PUT of version 0"
                        : "a PUT of version 1",
               delay, done ? "after it ended" : "while it ran", wal_bytes);
        int files = check_cache(s.db, &e, round);
        if (api_server_restart(&s) != 0)
            break;
        struct api_response r;
        api_get(&s, "/readyz", &r);
        CHECK_MSG(r.status == 200, "round %d: /readyz after the restart: %s", round,
                  api_describe(&r));
        api_response_free(&r);
        CHECK_MSG(listed_files(&s) == files,
                  "round %d: the server lists %d files, the cache "
                  "holds %d",
                  round, listed_files(&s), files);
    }
    printf("# %d kills while the ingest ran, %d after it ended\n", before_answer, after_answer);
    CHECK_INT(api_server_stop(&s), 0);
    CHECK_MSG(check_cache(s.db, &e, ROUNDS) >= 0, "the cache after the last clean stop");
    api_server_cleanup(&s);
    remove_root(root);
    for (int v = 0; v < 2; v++) {
        free(figure[v]);
        free(put[v]);
    }
    json_decref(e.versions);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "crash");
}
