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
#include <errno.h>
#include <fcntl.h>
#include <jansson.h>
#include <signal.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "../unit/harness.h"
#include "api_client.h"

#define DEMO_FILE "deploy/demo/DemoFigure.dsf"
#define DEMO_URL "/v1/files/data/dsond/Demo/DemoFigure.dsf"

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
    int argc = 0, status = 0;
    argv[argc++] = api_dsond_bin();
    for (int i = 0; args[i] != NULL && argc < 39; i++)
        argv[argc++] = args[i];
    argv[argc] = NULL;
    fflush(NULL);
    pid_t pid = fork();
    if (pid == 0) {
        int out = open(out_path != NULL ? out_path : "/dev/null", O_WRONLY | O_CREAT | O_TRUNC,
                       0600);
        int err = open(err_path != NULL ? err_path : "/dev/null", O_WRONLY | O_CREAT | O_TRUNC,
                       0600);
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
    double deadline = api_now_seconds() + 60.0;
    pid_t done;
    while ((done = waitpid(pid, &status, WNOHANG)) == 0 && api_now_seconds() < deadline)
        api_sleep_ms(5);
    if (done == 0) {
        kill(pid, SIGKILL);
        waitpid(pid, &status, 0);
        return -1;
    }
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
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
    json_array_foreach(json_object_get(r.json, "files"), i, file) {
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

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "replicas");
}
