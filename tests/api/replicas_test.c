/*
 * replicas_test: building caches offline and serving them to read
 * replicas, through real dsond processes.
 *
 *   ingest --root A, then --root B      A's files stay (the second run scans
 *                                      only B); --prune drops them; a file
 *                                      gone from a root named is dropped
 *   --read-only                         serves a cache it never writes: every
 *                                      write route is 405 read-only, the file
 *                                      and its folder are untouched, scans
 *                                      are refused, queries answer
 *   GET /v1/snapshot                   a consistent copy of the cache that
 *                                      opens as a cache, the same files and
 *                                      answers, taken while uploads go on
 *   dsond snapshot, --follow           a replica starts from the writer's
 *                                      snapshot and follows its change feed
 */
#define _GNU_SOURCE
#include <curl/curl.h>
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <jansson.h>
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <sqlite3.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "../unit/harness.h"
#include "api_client.h"
#include "sha256.h"

#define DEMO_FILE "deploy/demo/DemoFigure.dsf"
#define DEMO_URL  "/v1/files/data/dsond/Demo/DemoFigure.dsf"

static bool make_temp_dir(char *dir, size_t size)
{
    const char *tmp = getenv("TMPDIR");
    snprintf(dir, size, "%s/dsond-replicas-XXXXXX", tmp != NULL && tmp[0] != '\0' ? tmp : "/tmp");
    if (mkdtemp(dir) == NULL) {
        harness_fail(__FILE__, __LINE__, "mkdtemp: %s", strerror(errno));
        return false;
    }
    return true;
}

static void remove_dir(const char *dir)
{
    char command[600];
    if (getenv("DSOND_API_KEEP") != NULL || dir[0] == '\0')
        return;
    snprintf(command, sizeof command, "rm -rf '%s'", dir);
    if (system(command) != 0)
        fprintf(stderr, "    (could not remove %s)\n", dir);
}

/* Writes `text` to `dir`/`relative`, making its folders. */
static void write_at(const char *dir, const char *relative, const char *text)
{
    char path[1024];
    snprintf(path, sizeof path, "%s/%s", dir, relative);
    for (char *p = path + 1; *p != '\0'; p++) {
        if (*p != '/')
            continue;
        *p = '\0';
        mkdir(path, 0755);
        *p = '/';
    }
    FILE *f = fopen(path, "wb");
    if (f == NULL) {
        harness_fail(__FILE__, __LINE__, "cannot write %s: %s", path, strerror(errno));
        return;
    }
    fputs(text, f);
    fclose(f);
}

/* A one-node DSON file whose asset_info.id is `content_path`. */
static void write_dson(const char *root, const char *content_path, const char *node)
{
    char text[1024];
    snprintf(text, sizeof text,
             "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"%s\"},"
             "\"node_library\":[{\"id\":\"%s\",\"type\":\"figure\"}]}",
             content_path, node);
    write_at(root, content_path + 1, text);
}

/*
 * Runs `dsond ARGS...` (NULL-terminated) to its end, stdout to `out_path`
 * (may be NULL), stderr to `err_path` (may be NULL). Returns the exit
 * status, or -1 when it did not end within 60 s.
 */
static int run_dsond(const char *const *args, const char *out_path, const char *err_path)
{
    const char *argv[40];
    int argc = 0;
    argv[argc++] = api_dsond_bin();
    for (int i = 0; args[i] != NULL && argc < 39; i++)
        argv[argc++] = args[i];
    argv[argc] = NULL;
    fflush(NULL);
    pid_t pid = fork();
    if (pid == 0) {
        int out =
            open(out_path != NULL ? out_path : "/dev/null", O_WRONLY | O_CREAT | O_TRUNC, 0600);
        int err =
            open(err_path != NULL ? err_path : "/dev/null", O_WRONLY | O_CREAT | O_TRUNC, 0600);
        int null = open("/dev/null", O_RDONLY);
        if (out < 0 || err < 0 || null < 0)
            _exit(126);
        dup2(null, STDIN_FILENO);
        dup2(out, STDOUT_FILENO);
        dup2(err, STDERR_FILENO);
        execv(argv[0], (char *const *)argv);
        _exit(127);
    }
    if (pid < 0)
        return -1;
    return api_wait_exit(pid, 60.0);
}

/* The last JSON line of `path` (new), or NULL. */
static json_t *last_json_line(const char *path)
{
    char *text = harness_read_file(path, NULL);
    json_t *last = NULL;
    char *save = NULL;
    for (char *line = text != NULL ? strtok_r(text, "\n", &save) : NULL; line != NULL;
         line = strtok_r(NULL, "\n", &save)) {
        json_t *parsed = json_loads(line, 0, NULL);
        if (parsed != NULL) {
            json_decref(last);
            last = parsed;
        }
    }
    free(text);
    return last;
}

/* The content paths of every file the server at `server` holds, one per line (new). */
static char *file_paths(const struct api_server *server)
{
    struct api_response r;
    api_get(server, "/v1/files?limit=1000", &r);
    CHECK_MSG(r.status == 200, "GET /v1/files: %s", api_describe(&r));
    size_t len = 0, i;
    char *out = calloc(1, 1);
    json_t *file;
    json_array_foreach(json_object_get(r.json, "files"), i, file)
    {
        const char *path = api_json_str(file, "path");
        size_t add = path != NULL ? strlen(path) + 1 : 0;
        out = realloc(out, len + add + 1);
        snprintf(out + len, add + 1, "%s\n", path);
        len += add;
    }
    api_response_free(&r);
    return out;
}

/* Serves `db` (no scan, no upload) just long enough to list its files (new text). */
static char *files_of_cache(const char *db)
{
    struct api_server s;
    const char *const args[] = {"--db", db, NULL};
    if (api_server_start(&s, args) != 0) {
        api_server_cleanup(&s);
        return strdup("");
    }
    char *paths = file_paths(&s);
    api_server_cleanup(&s);
    return paths;
}

/*
 * `ingest --root A` then `ingest --root B` into one cache dropped every file
 * of A (the README's fixes list): the second scan took every root file it
 * did not walk for one gone from disk. Files of roots not named now stay;
 * a root that is named drops what it no longer has; --prune drops the files
 * of every root not named.
 */
TEST(ingest_root_a_then_b_keeps_a_unless_prune)
{
    char dir[256], root_a[300], root_b[300], db[300], out[300], err[300];
    if (!make_temp_dir(dir, sizeof dir))
        return;
    snprintf(root_a, sizeof root_a, "%s/A", dir);
    snprintf(root_b, sizeof root_b, "%s/B", dir);
    snprintf(db, sizeof db, "%s/cache/dsond.sqlite", dir);
    snprintf(out, sizeof out, "%s/out.txt", dir);
    snprintf(err, sizeof err, "%s/err.txt", dir);
    write_dson(root_a, "/data/A/One.dsf", "One");
    write_dson(root_a, "/data/A/Two.dsf", "Two");
    write_dson(root_b, "/data/B/Three.dsf", "Three");

    const char *const first[] = {"ingest", "--root", root_a, "--db", db, NULL};
    CHECK_INT(run_dsond(first, out, err), 0);
    const char *const second[] = {"ingest", "--root", root_b, "--db", db, NULL};
    CHECK_INT(run_dsond(second, out, err), 0);
    json_t *report = last_json_line(out);
    CHECK_INT(api_json_num(report, "files_dropped"), 0);
    CHECK_INT(api_json_num(report, "files_ingested"), 1);
    json_decref(report);
    char *paths = files_of_cache(db);
    CHECK_STR(paths, "/data/A/One.dsf\n/data/A/Two.dsf\n/data/B/Three.dsf\n");
    free(paths);

    /* A root that is named drops what is gone from it, and only that. */
    char gone[400];
    snprintf(gone, sizeof gone, "%s/data/A/Two.dsf", root_a);
    CHECK_INT(unlink(gone), 0);
    CHECK_INT(run_dsond(first, out, err), 0);
    report = last_json_line(out);
    CHECK_INT(api_json_num(report, "files_dropped"), 1);
    json_decref(report);
    paths = files_of_cache(db);
    CHECK_STR(paths, "/data/A/One.dsf\n/data/B/Three.dsf\n");
    free(paths);

    /* --prune: the cache holds the roots named and nothing else of roots. */
    const char *const pruned[] = {"ingest", "--root", root_b, "--prune", "--db", db, NULL};
    CHECK_INT(run_dsond(pruned, out, err), 0);
    report = last_json_line(out);
    CHECK_INT(api_json_num(report, "files_dropped"), 1);
    json_decref(report);
    paths = files_of_cache(db);
    CHECK_STR(paths, "/data/B/Three.dsf\n");
    free(paths);
    remove_dir(dir);
}

/* ---- serving a cache read-only ---- */

/*
 * Starts dsond on the existing cache `db` (in `dir`, which the caller owns:
 * clean up with server_end, which leaves the folder) with `args`.
 */
static int start_on(struct api_server *s, const char *dir, const char *db, const char *const *args)
{
    memset(s, 0, sizeof *s);
    snprintf(s->dir, sizeof s->dir, "%s", dir);
    snprintf(s->db, sizeof s->db, "%s", db);
    for (int i = 0; args != NULL && args[i] != NULL && i < API_MAX_ARGS; i++)
        s->args[s->arg_count++] = strdup(args[i]);
    return api_server_restart(s);
}

static void server_end(struct api_server *s)
{
    CHECK_INT(api_server_stop(s), 0);
    for (int i = 0; i < s->arg_count; i++)
        free(s->args[i]);
    s->arg_count = 0;
}

#define PUT_FILE(s, url, file, status) put_file_at(s, url, file, status, __LINE__)
static void put_file_at(const struct api_server *s, const char *url, const char *file, long status,
                        int line)
{
    size_t len = 0;
    char *data = harness_read_file(file, &len);
    struct api_response r;
    api_put(s, url, data != NULL ? data : "", len, &r);
    if (r.status != status)
        harness_fail(__FILE__, line, "PUT %s: %s, expected %ld", url, api_describe(&r), status);
    api_response_free(&r);
    free(data);
}

#define MORPHS_URL "/v1/files/data/dsond/Demo/Morphs/DemoMorphs.dsf"
#define HAND_QUERY                                                                                 \
    "{\"nodes\": [\"/data/dsond/Demo/DemoFigure.dsf#l_hand\"], \"channels\": "                     \
    "{\"LongArms?value\": 1}}"

/* The transform answer to HAND_QUERY (new text), and its x coordinate. */
static char *hand_answer(const struct api_server *s, double *x)
{
    struct api_response r;
    api_post_text(s, "/v1/transforms", HAND_QUERY, &r);
    CHECK_MSG(r.status == 200, "%s", api_describe(&r));
    *x = api_json_at(api_json_path(json_array_get(json_object_get(r.json, "nodes"), 0), "position"),
                     0);
    char *text = strdup(r.body);
    api_response_free(&r);
    return text;
}

/* The SHA-256 of a whole file, as hex (static buffer), and its mtime. */
static const char *file_digest(const char *path, long long *mtime_ns)
{
    static char hex[65];
    size_t len = 0;
    char *data = harness_read_file(path, &len);
    struct stat info;
    *mtime_ns = stat(path, &info) == 0
                    ? (long long)info.st_mtim.tv_sec * 1000000000LL + info.st_mtim.tv_nsec
                    : -1;
    sha256_hex(data != NULL ? data : "", len, hex);
    free(data);
    return hex;
}

TEST(read_only_serves_a_cache_it_never_writes)
{
    char dir[256], db[320], root[320], token[320];
    if (!make_temp_dir(dir, sizeof dir))
        return;
    snprintf(db, sizeof db, "%s/cache.sqlite", dir);
    snprintf(root, sizeof root, "%s/root", dir);
    snprintf(token, sizeof token, "%s/token", dir);
    write_at(dir, "token", "ro-token\n");
    write_dson(root, "/data/Root/Only.dsf", "Only");
    struct api_server s;
    if (start_on(&s, dir, db, NULL) != 0)
        return;
    PUT_FILE(&s, DEMO_URL, DEMO_FILE, 201);
    PUT_FILE(&s, MORPHS_URL, "deploy/demo/DemoMorphs.dsf", 201);
    double writer_x = 0;
    char *writer_answer = hand_answer(&s, &writer_x);
    server_end(&s);

    long long mtime_before = 0, mtime_after = 0;
    char before[65];
    snprintf(before, sizeof before, "%s", file_digest(db, &mtime_before));
    const char *const args[] = {"--read-only", "--token-file", token, "--content-root", root, NULL};
    if (start_on(&s, dir, db, args) != 0)
        return;
    struct api_response r;
    api_get(&s, "/readyz", &r);
    CHECK_INT(r.status, 200);
    api_response_free(&r);
    char *paths = file_paths(&s);
    CHECK_STR(paths, "/data/dsond/Demo/DemoFigure.dsf\n/data/dsond/Demo/Morphs/DemoMorphs.dsf\n");
    free(paths);
    /* Queries compile rigs and answer as the writer did. */
    double x = 0;
    char *answer = hand_answer(&s, &x);
    CHECK_NEAR(x, 78.0, 1e-9);
    CHECK_STR(answer, writer_answer);
    free(answer);
    api_get(&s, "/v1/changes?since=0", &r);
    CHECK_INT(json_array_size(json_object_get(r.json, "changes")), 2);
    api_response_free(&r);
    /* Every write is 405 read-only, token or not, and Allow says what is left. */
    static const struct {
        const char *method, *path, *allow;
    } writes[] = {
        {"PUT", DEMO_URL, "GET, HEAD, OPTIONS"},     {"DELETE", DEMO_URL, "GET, HEAD, OPTIONS"},
        {"POST", "/v1/files", "GET, HEAD, OPTIONS"}, {"POST", "/v1/scan", "GET, HEAD, OPTIONS"},
        {"POST", "/v1/bundles", "OPTIONS"},
    };
    const char *const with_token[] = {"Authorization: Bearer ro-token", NULL};
    for (size_t i = 0; i < sizeof writes / sizeof writes[0]; i++) {
        for (int t = 0; t < 2; t++) {
            api_request(&s, writes[i].method, writes[i].path, "{}", 2, t ? with_token : NULL, &r);
            CHECK_MSG(r.status == 405, "%s %s: %s", writes[i].method, writes[i].path,
                      api_describe(&r));
            CHECK_STR(api_json_str(r.json, "code"), "read-only");
            if (writes[i].allow != NULL)
                CHECK_STR(r.allow, writes[i].allow);
            api_response_free(&r);
        }
    }
    /* OPTIONS offers what a read-only server takes, as the 405s do; another
     * method is 405 method-not-allowed with the same Allow. */
    static const struct {
        const char *path, *allow;
    } options[] = {
        {DEMO_URL, "GET, HEAD, OPTIONS"},
        {"/v1/files", "GET, HEAD, OPTIONS"},
        {"/v1/bundles", "OPTIONS"},
        {"/v1/scan", "GET, HEAD, OPTIONS"},
        {"/v1/transforms", "GET, HEAD, POST, OPTIONS"},
        {"/v1/changes", "GET, HEAD, OPTIONS"},
    };
    for (size_t i = 0; i < sizeof options / sizeof options[0]; i++) {
        api_request(&s, "OPTIONS", options[i].path, NULL, 0, NULL, &r);
        CHECK_MSG(r.status == 204, "OPTIONS %s: %s", options[i].path, api_describe(&r));
        CHECK_STR(r.allow, options[i].allow);
        api_response_free(&r);
        api_request(&s, "PATCH", options[i].path, "{}", 2, NULL, &r);
        CHECK_MSG(r.status == 405, "PATCH %s: %s", options[i].path, api_describe(&r));
        CHECK_STR(api_json_str(r.json, "code"), "method-not-allowed");
        CHECK_STR(r.allow, options[i].allow);
        api_response_free(&r);
    }
    {
        char star_answer[2048] = "";
        int fd = raw_connect(s.port, NULL);
        static const char star[] =
            "OPTIONS * HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n";
        CHECK(fd >= 0 && raw_send_all(fd, star, sizeof star - 1));
        size_t got = 0;
        ssize_t n;
        while (fd >= 0 && got + 1 < sizeof star_answer &&
               (n = read(fd, star_answer + got, sizeof star_answer - 1 - got)) > 0)
            got += (size_t)n;
        star_answer[got] = 0;
        if (fd >= 0)
            close(fd);
        char allow[128];
        raw_head_value(star_answer, got, "Allow", allow, sizeof allow);
        CHECK_MSG(strcmp(allow, "GET, HEAD, POST, OPTIONS") == 0, "OPTIONS *: %s", star_answer);
    }
    /* No on-demand ingest from the content root either: that would write. */
    api_get(&s, "/v1/nodes?uri=/data/Root/Only.dsf%23Only", &r);
    CHECK_INT(r.status, 404);
    api_response_free(&r);
    api_get(&s, "/v1/scan", &r);
    CHECK_INT(r.status, 200);
    CHECK_STR(api_json_str(r.json, "state"), "idle");
    api_response_free(&r);
    server_end(&s);
    CHECK_STR(file_digest(db, &mtime_after), before);
    CHECK_MSG(mtime_after == mtime_before, "the cache file was written");

    /* No write to guard: any address without a token, a token file that is
     * not there and content roots that are not (a replica mounts neither)
     * are not read. */
    char nowhere[340];
    snprintf(nowhere, sizeof nowhere, "%s/no-such-root", dir);
    const char *const open_args[] = {"--read-only", "--listen",     "0.0.0.0:0", "--content-root",
                                     nowhere,       "--token-file", nowhere,     NULL};
    if (start_on(&s, dir, db, open_args) == 0) {
        paths = file_paths(&s);
        CHECK_STR(paths,
                  "/data/dsond/Demo/DemoFigure.dsf\n/data/dsond/Demo/Morphs/DemoMorphs.dsf\n");
        free(paths);
        server_end(&s);
    }

    /* What cannot be served read-only stops dsond at start, naming --db. */
    char bad[340], out[340], err_path[340];
    snprintf(bad, sizeof bad, "%s/not-a-cache.sqlite", dir);
    snprintf(out, sizeof out, "%s/out.txt", dir);
    snprintf(err_path, sizeof err_path, "%s/err.txt", dir);
    write_at(dir, "not-a-cache.sqlite", "this is text, not SQLite");
    char missing[340];
    snprintf(missing, sizeof missing, "%s/missing.sqlite", dir);
    const char *const cases[] = {bad, missing};
    for (int i = 0; i < 2; i++) {
        const char *const serve[] = {"serve", "--read-only", "--listen", "127.0.0.1:0",
                                     "--db",  cases[i],      NULL};
        CHECK_INT(run_dsond(serve, out, err_path), 78);
        char *text = harness_read_file(err_path, NULL);
        CHECK_MSG(text != NULL && strstr(text, "--db") != NULL, "stderr: %s", text);
        free(text);
    }
    struct stat info;
    CHECK_MSG(stat(missing, &info) != 0, "--read-only created the missing cache");
    free(writer_answer);
    remove_dir(dir);
}

/* ---- snapshots ---- */

struct uploader {
    const struct api_server *server;
    pthread_t thread;
    _Atomic bool stop;
    int count;
};

static void *upload_main(void *argument)
{
    struct uploader *u = argument;
    while (!atomic_load(&u->stop) && u->count < 400) {
        char path[64], url[80], id[32], text[400];
        snprintf(path, sizeof path, "/data/Load/F%03d.dsf", u->count);
        snprintf(url, sizeof url, "/v1/files%s", path);
        snprintf(id, sizeof id, "F%03d", u->count);
        snprintf(text, sizeof text,
                 "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"%s\"},"
                 "\"node_library\":[{\"id\":\"%s\",\"type\":\"figure\"}]}",
                 path, id);
        struct api_response r;
        api_put(u->server, url, text, strlen(text), &r);
        api_response_free(&r);
        /* Every third one goes again, so that deletes are in the feed too. */
        if (u->count % 3 == 2) {
            api_delete(u->server, url, &r);
            api_response_free(&r);
        }
        u->count++;
    }
    return NULL;
}

/* Checks that the snapshot at `path` is one moment of the cache: SQLite's
 * integrity check, a single file, and its files exactly what replaying its
 * change feed gives. Returns its latest sequence number. */
static long long check_snapshot_file(const char *path, long long header_seq)
{
    sqlite3 *db = NULL;
    long long latest = -1;
    CHECK(sqlite3_open_v2(path, &db, SQLITE_OPEN_READONLY, NULL) == SQLITE_OK);
    sqlite3_stmt *st = NULL;
    sqlite3_prepare_v2(db, "PRAGMA integrity_check", -1, &st, NULL);
    CHECK(sqlite3_step(st) == SQLITE_ROW &&
          strcmp((const char *)sqlite3_column_text(st, 0), "ok") == 0);
    sqlite3_finalize(st);
    sqlite3_prepare_v2(db, "PRAGMA journal_mode", -1, &st, NULL);
    CHECK(sqlite3_step(st) == SQLITE_ROW &&
          strcmp((const char *)sqlite3_column_text(st, 0), "delete") == 0);
    sqlite3_finalize(st);
    sqlite3_prepare_v2(db, "SELECT coalesce(max(seq), 0) FROM changes", -1, &st, NULL);
    if (sqlite3_step(st) == SQLITE_ROW)
        latest = sqlite3_column_int64(st, 0);
    sqlite3_finalize(st);
    CHECK_INT(latest, header_seq);
    /* The last change of each path says whether it is there: exactly the files. */
    sqlite3_prepare_v2(db,
                       "SELECT (SELECT count(*) FROM files), (SELECT count(*) FROM (SELECT path, "
                       "kind FROM changes c WHERE seq = (SELECT max(seq) FROM changes d WHERE "
                       "d.path = c.path)) WHERE kind <> 'delete'), (SELECT count(*) FROM files f "
                       "WHERE NOT EXISTS (SELECT 1 FROM changes c WHERE c.path = f.path AND "
                       "c.sha256 = f.sha256 AND c.seq = (SELECT max(seq) FROM changes d WHERE "
                       "d.path = f.path)))",
                       -1, &st, NULL);
    CHECK(sqlite3_step(st) == SQLITE_ROW);
    CHECK_INT(sqlite3_column_int64(st, 0), sqlite3_column_int64(st, 1));
    CHECK_INT(sqlite3_column_int64(st, 2), 0);
    sqlite3_finalize(st);
    sqlite3_close(db);
    return latest;
}

/* GET /v1/snapshot into `path`; its X-Change-Seq and X-Cache-Id. */
static long save_snapshot(const struct api_server *s, const char *path, long long *seq,
                          char *cache_id, size_t id_size)
{
    struct api_response r;
    api_get(s, "/v1/snapshot", &r);
    long status = r.status;
    char value[80] = "";
    *seq = -1;
    if (r.status == 200) {
        CHECK_STR(r.content_type, "application/vnd.sqlite3");
        CHECK(api_response_header(&r, "X-Change-Seq", value, sizeof value));
        *seq = atoll(value);
        CHECK(api_response_header(&r, "X-Cache-Id", cache_id, id_size));
        FILE *f = fopen(path, "wb");
        fwrite(r.body, 1, r.body_len, f);
        fclose(f);
    }
    api_response_free(&r);
    return status;
}

TEST(a_snapshot_is_the_cache_at_one_moment_while_uploads_go_on)
{
    struct api_server s;
    if (api_server_start(&s, NULL) != 0)
        return;
    PUT_FILE(&s, DEMO_URL, DEMO_FILE, 201);
    PUT_FILE(&s, MORPHS_URL, "deploy/demo/DemoMorphs.dsf", 201);
    char id[80] = "";
    struct api_response r;
    api_get(&s, "/v1/changes", &r);
    snprintf(id, sizeof id, "%s", api_json_str(r.json, "cache_id"));
    api_response_free(&r);
    struct uploader u = {.server = &s};
    atomic_init(&u.stop, false);
    pthread_create(&u.thread, NULL, upload_main, &u);
    char path[400];
    long long seqs[6];
    for (int i = 0; i < 6; i++) {
        char got_id[80] = "";
        snprintf(path, sizeof path, "%s/snapshot-%d.sqlite", s.dir, i);
        CHECK_INT(save_snapshot(&s, path, &seqs[i], got_id, sizeof got_id), 200);
        CHECK_STR(got_id, id);
        check_snapshot_file(path, seqs[i]);
        CHECK_MSG(i == 0 || seqs[i] >= seqs[i - 1], "snapshots went back: %lld then %lld",
                  seqs[i - 1], seqs[i]);
        api_sleep_ms(30);
    }
    atomic_store(&u.stop, true);
    pthread_join(u.thread, NULL);
    CHECK_MSG(seqs[5] > seqs[0], "no upload landed between the snapshots (%lld)", seqs[0]);

    /* HEAD: the size, no body; and no copy is left behind. */
    api_request(&s, "HEAD", "/v1/snapshot", NULL, 0, NULL, &r);
    CHECK_INT(r.status, 200);
    CHECK_INT(r.body_len, 0);
    api_response_free(&r);
    DIR *folder = opendir(s.dir);
    struct dirent *entry;
    while (folder != NULL && (entry = readdir(folder)) != NULL)
        CHECK_MSG(strncmp(entry->d_name, ".dsond-snapshot", 15) != 0, "left behind: %s",
                  entry->d_name);
    if (folder != NULL)
        closedir(folder);

    /* The last copy serves read-only as the writer would have at that moment. */
    long long seq = 0;
    char got_id[80];
    snprintf(path, sizeof path, "%s/final.sqlite", s.dir);
    CHECK_INT(save_snapshot(&s, path, &seq, got_id, sizeof got_id), 200);
    double writer_x = 0, x = 0;
    char *writer_answer = hand_answer(&s, &writer_x);
    char *writer_files = file_paths(&s);
    const char *const args[] = {"--read-only", NULL};
    struct api_server replica;
    if (start_on(&replica, s.dir, path, args) == 0) {
        char *answer = hand_answer(&replica, &x);
        CHECK_STR(answer, writer_answer);
        free(answer);
        char *files = file_paths(&replica);
        CHECK_STR(files, writer_files);
        free(files);
        server_end(&replica);
    }
    free(writer_files);
    free(writer_answer);
    api_server_cleanup(&s);
}

/* The value of the unlabelled series `name` in a /metrics scrape; NAN when it has none. */
static double metric(const struct api_server *s, const char *name)
{
    struct api_response r;
    api_get(s, "/metrics", &r);
    double value = NAN;
    size_t len = strlen(name);
    for (const char *line = r.body; line != NULL && *line != '\0';) {
        if (strncmp(line, name, len) == 0 && line[len] == ' ')
            value = strtod(line + len + 1, NULL);
        line = strchr(line, '\n');
        line = line != NULL ? line + 1 : NULL;
    }
    api_response_free(&r);
    return value;
}

/* The series `name` once it is `expected`, or its value after 5 s: what a
 * request or a thread updates a moment after its answer is seen. */
static double await_metric(const struct api_server *s, const char *name, double expected)
{
    double value = metric(s, name);
    for (int i = 0; i < 250 && value != expected; i++) {
        api_sleep_ms(20);
        value = metric(s, name);
    }
    return value;
}

struct snapshot_call {
    const struct api_server *s;
    pthread_t thread;
    struct api_response r;
};

static void *snapshot_main(void *argument)
{
    struct snapshot_call *call = argument;
    api_get(call->s, "/v1/snapshot", &call->r);
    return NULL;
}

TEST(snapshots_past_max_snapshots_are_503_snapshot_busy)
{
    static const char *const args[] = {"--max-snapshots", "1", NULL};
    struct api_server s;
    if (api_server_start(&s, args) != 0)
        return;
    PUT_FILE(&s, DEMO_URL, DEMO_FILE, 201);
    /* Many at once: each is a whole copy, or 503 snapshot-busy with Retry-After. */
    enum { CALLS = 8 };
    struct snapshot_call calls[CALLS];
    for (int i = 0; i < CALLS; i++) {
        calls[i].s = &s;
        pthread_create(&calls[i].thread, NULL, snapshot_main, &calls[i]);
    }
    for (int i = 0; i < CALLS; i++) {
        pthread_join(calls[i].thread, NULL);
        struct api_response *r = &calls[i].r;
        char retry[16] = "";
        if (r->status == 503) {
            CHECK_STR(api_json_str(r->json, "code"), "snapshot-busy");
            CHECK(api_response_header(r, "Retry-After", retry, sizeof retry));
        } else {
            CHECK_MSG(r->status == 200 && r->body_len > 4096 &&
                          memcmp(r->body, "SQLite format 3", 16) == 0,
                      "%s", api_describe(r));
        }
        api_response_free(r);
    }
    struct api_response r;
    api_get(&s, "/v1/snapshot", &r); /* the slots are given back */
    CHECK_INT(r.status, 200);
    api_response_free(&r);
    /* ... as /metrics says, once each request has ended (a moment after its
     * last byte left). */
    double running = await_metric(&s, "dsond_snapshots_in_progress", 0);
    CHECK_MSG(running == 0, "dsond_snapshots_in_progress %g with no snapshot asked for", running);
    api_server_cleanup(&s);
}

/* ---- following a writer ---- */

/* The replica's own feed, long-polled past `since`: it moves when a
 * snapshot is swapped in. Returns the new latest. */
static long long await_past(const struct api_server *replica, long long since)
{
    for (int i = 0; i < 6; i++) {
        char path[96];
        snprintf(path, sizeof path, "/v1/changes?since=%lld&wait=10", since);
        struct api_response r;
        api_get(replica, path, &r);
        long long latest = (long long)json_integer_value(json_object_get(r.json, "latest"));
        api_response_free(&r);
        if (latest != since)
            return latest;
    }
    harness_fail(__FILE__, __LINE__, "the replica did not move past %lld in a minute", since);
    return since;
}

static long long latest_of(const struct api_server *s, char *cache_id, size_t size)
{
    struct api_response r;
    api_get(s, "/v1/changes", &r);
    long long latest = (long long)json_integer_value(json_object_get(r.json, "latest"));
    if (cache_id != NULL)
        snprintf(cache_id, size, "%s",
                 api_json_str(r.json, "cache_id") ? api_json_str(r.json, "cache_id") : "");
    api_response_free(&r);
    return latest;
}

/* GET `path` from the writer and the replica: the same status, bytes and ETag. */
static void check_same_answer(const struct api_server *writer, const struct api_server *replica,
                              const char *path)
{
    struct api_response w, r;
    api_get(writer, path, &w);
    api_get(replica, path, &r);
    CHECK_MSG(w.status == 200, "writer GET %s: %s", path, api_describe(&w));
    CHECK_MSG(r.status == w.status && r.body_len == w.body_len &&
                  memcmp(r.body, w.body, w.body_len) == 0,
              "GET %s: the replica answered other bytes than the writer:\n%.300s\n%.300s", path,
              w.body, r.body);
    char writer_tag[128] = "", replica_tag[128] = "";
    api_response_header(&w, "ETag", writer_tag, sizeof writer_tag);
    api_response_header(&r, "ETag", replica_tag, sizeof replica_tag);
    CHECK_MSG(strcmp(writer_tag, replica_tag) == 0,
              "GET %s: ETag %s on the writer, %s on the replica", path, writer_tag, replica_tag);
    api_response_free(&w);
    api_response_free(&r);
}

TEST(a_replica_starts_from_a_snapshot_and_follows_the_writer)
{
    char dir[256], db[320], out[320], err_path[320], url[64];
    if (!make_temp_dir(dir, sizeof dir))
        return;
    snprintf(db, sizeof db, "%s/replica/dsond.sqlite", dir);
    snprintf(out, sizeof out, "%s/out.txt", dir);
    snprintf(err_path, sizeof err_path, "%s/err.txt", dir);
    struct api_server writer;
    if (api_server_start(&writer, NULL) != 0)
        return;
    PUT_FILE(&writer, DEMO_URL, DEMO_FILE, 201);
    snprintf(url, sizeof url, "http://127.0.0.1:%d", writer.port);

    /* The init container's step. */
    const char *const fetch[] = {"snapshot", "--from", url, "--db", db, NULL};
    CHECK_INT(run_dsond(fetch, out, err_path), 0);
    json_t *line = last_json_line(out);
    CHECK_INT(api_json_num(line, "latest"), 1);
    json_decref(line);

    const char *const args[] = {"--follow", url, "--follow-interval", "0", NULL};
    struct api_server replica;
    if (start_on(&replica, dir, db, args) != 0) {
        api_server_cleanup(&writer);
        return;
    }
    char *paths = file_paths(&replica);
    CHECK_STR(paths, "/data/dsond/Demo/DemoFigure.dsf\n");
    free(paths);
    struct api_response r;
    api_put(&replica, MORPHS_URL, "{}", 2, &r);
    CHECK_INT(r.status, 405);
    CHECK_STR(api_json_str(r.json, "code"), "read-only");
    api_response_free(&r);

    /* A write to the writer reaches the replica, whole. */
    double applied = metric(&replica, "dsond_follow_snapshots_applied_total");
    CHECK_MSG(applied == 0, "applied %g before the writer changed", applied);
    PUT_FILE(&writer, MORPHS_URL, "deploy/demo/DemoMorphs.dsf", 201);
    CHECK_INT(await_past(&replica, 1), 2);
    /* /metrics says so: a snapshot applied, following, at the writer's position. */
    CHECK(await_metric(&replica, "dsond_follow_snapshots_applied_total", 1) == 1);
    CHECK(metric(&replica, "dsond_follow_failing") == 0);
    CHECK(metric(&replica, "dsond_changes_latest_seq") == 2);
    CHECK(metric(&writer, "dsond_changes_latest_seq") == 2);
    CHECK(await_metric(&writer, "dsond_snapshots_in_progress", 0) == 0);
    CHECK(isnan(metric(&writer, "dsond_follow_failing"))); /* a writer follows nobody */
    double x = 0, writer_x = 0;
    char *answer = hand_answer(&replica, &x), *writer_answer = hand_answer(&writer, &writer_x);
    CHECK_NEAR(x, 78.0, 1e-9);
    CHECK_STR(answer, writer_answer);
    free(answer);
    free(writer_answer);
    /* Every answer the same bytes and tags, local matrices, dials and the
     * picture included: a replica serves the writer's rows with the same
     * code, and its rigs are compiled from them afresh. */
    static const char *const same[] = {
        "/v1/transforms?figure=%2Fdata%2Fdsond%2FDemo%2FDemoFigure.dsf%23DemoFigure"
        "&include=local&include=values&l_upperarm%3Frotation%2Fz=33.3"
        "&l_forearm%3Frotation%2Fy=-71.7&head%3Frotation%2Fx=12.5&LongArms%3Fvalue=0.37",
        "/v1/transforms?figure=%2Fdata%2Fdsond%2FDemo%2FDemoFigure.dsf%23DemoFigure"
        "&include=local&r_thigh%3Frotation%2Fx=-45.1&r_shin%3Frotation%2Fx=60.2",
        "/v1/transforms.svg?figure=%2Fdata%2Fdsond%2FDemo%2FDemoFigure.dsf%23DemoFigure"
        "&l_upperarm%3Frotation%2Fz=33.3&LongArms%3Fvalue=0.37",
        "/v1/files/data/dsond/Demo/DemoFigure.dsf",
        "/v1/files/data/dsond/Demo/DemoFigure.dsf/nodes?limit=50",
        "/v1/nodes?uri=%2Fdata%2Fdsond%2FDemo%2FDemoFigure.dsf%23l_hand",
        "/v1/nodes?name=l_*",
        "/v1/files",
        "/v1/changes?since=0",
    };
    for (size_t i = 0; i < sizeof same / sizeof same[0]; i++)
        check_same_answer(&writer, &replica, same[i]);
    api_delete(&writer, MORPHS_URL, &r);
    api_response_free(&r);
    CHECK_INT(await_past(&replica, 2), 3);
    answer = hand_answer(&replica, &x);
    CHECK_NEAR(x, 68.0, 1e-9); /* LongArms is gone with its file */
    free(answer);

    /* The writer goes away: the replica serves on. */
    int port = writer.port;
    CHECK_INT(api_server_stop(&writer), 0);
    /* It notices (its next poll finds no writer) and says so once. */
    bool noticed = false;
    for (int i = 0; i < 300 && !noticed; i++) {
        char *text = harness_read_file(replica.out_log, NULL);
        noticed = text != NULL && strstr(text, "\"msg\":\"following failed\"") != NULL;
        free(text);
        if (!noticed)
            api_sleep_ms(50);
    }
    CHECK_MSG(noticed, "the replica did not log that following failed");
    CHECK(await_metric(&replica, "dsond_follow_failing", 1) == 1);
    CHECK(metric(&replica, "dsond_follow_failures_total") >= 1);
    paths = file_paths(&replica);
    CHECK_STR(paths, "/data/dsond/Demo/DemoFigure.dsf\n");
    free(paths);
    /* A new writer at the same address, with a cache of its own (another
     * cache_id, its sequence numbers from 1 again): the replica starts over. */
    char listen[64];
    snprintf(listen, sizeof listen, "127.0.0.1:%d", port);
    char writer_dir[300], writer_db[340];
    snprintf(writer_dir, sizeof writer_dir, "%s/writer2", dir);
    mkdir(writer_dir, 0755);
    snprintf(writer_db, sizeof writer_db, "%s/dsond.sqlite", writer_dir);
    struct api_server second;
    const char *const second_args[] = {"--listen", listen, NULL};
    if (start_on(&second, writer_dir, writer_db, second_args) == 0) {
        write_at(dir, "Other.dsf",
                 "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"/data/Other.dsf\"},"
                 "\"node_library\":[{\"id\":\"Other\",\"type\":\"figure\"}]}");
        char other[400];
        snprintf(other, sizeof other, "%s/Other.dsf", dir);
        PUT_FILE(&second, "/v1/files/data/Other.dsf", other, 201);
        char second_id[80], replica_id[80];
        latest_of(&second, second_id, sizeof second_id);
        for (int i = 0; i < 600; i++) {
            latest_of(&replica, replica_id, sizeof replica_id);
            if (strcmp(replica_id, second_id) == 0)
                break;
            api_sleep_ms(100);
        }
        CHECK_STR(replica_id, second_id);
        paths = file_paths(&replica);
        CHECK_STR(paths, "/data/Other.dsf\n");
        free(paths);
        server_end(&second);
    }
    server_end(&replica);
    char *log = harness_read_file(replica.out_log, NULL);
    CHECK(log != NULL && strstr(log, "\"msg\":\"snapshot applied\"") != NULL);
    CHECK(log != NULL && strstr(log, "\"msg\":\"following failed\"") != NULL);
    free(log);
    /* Nothing of the downloads is left beside the cache. */
    char replica_dir[300];
    snprintf(replica_dir, sizeof replica_dir, "%s/replica", dir);
    DIR *folder = opendir(replica_dir);
    struct dirent *entry;
    while (folder != NULL && (entry = readdir(folder)) != NULL)
        CHECK_MSG(strncmp(entry->d_name, ".dsond-", 7) != 0, "left behind: %s", entry->d_name);
    if (folder != NULL)
        closedir(folder);
    api_server_cleanup(&writer);
    remove_dir(dir);
}

TEST(dsond_snapshot_replaces_nothing_when_it_fails)
{
    char dir[256], db[320], out[320], err_path[320];
    if (!make_temp_dir(dir, sizeof dir))
        return;
    snprintf(db, sizeof db, "%s/dsond.sqlite", dir);
    snprintf(out, sizeof out, "%s/out.txt", dir);
    snprintf(err_path, sizeof err_path, "%s/err.txt", dir);
    write_at(dir, "dsond.sqlite", "the old cache");
    /* Nothing listens there (port 1 needs root to bind, and nothing does). */
    const char *const nowhere[] = {"snapshot", "--from", "http://127.0.0.1:1", "--db", db, NULL};
    CHECK_INT(run_dsond(nowhere, out, err_path), 1);
    char *text = harness_read_file(err_path, NULL);
    CHECK_MSG(text != NULL && strstr(text, "fetch-failed") != NULL, "stderr: %s", text);
    free(text);
    text = harness_read_file(db, NULL);
    CHECK_STR(text, "the old cache");
    free(text);
    static const char *const bad[][6] = {
        {"snapshot", "--from", "https://example.com", NULL},
        {"snapshot", "--from", "http://host/path", NULL},
        {"snapshot", NULL},
    };
    const int expected[] = {78, 78, 64};
    for (size_t i = 0; i < 3; i++)
        CHECK_INT(run_dsond(bad[i], out, err_path), expected[i]);
    remove_dir(dir);
}

int main(int argc, char **argv)
{
    curl_global_init(CURL_GLOBAL_DEFAULT);
    return harness_main(argc, argv, "replicas");
}
