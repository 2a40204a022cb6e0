/*
 * storage_test: a full disk under a real dsond (issue 10, finding 8). The
 * ingest that meets it answers 507 insufficient-storage (problem+json) and
 * stores nothing; /readyz answers 503 insufficient-storage until space is
 * back; DELETE still works, so that space can be freed through the API.
 *
 * The disk is really full: the database lives on a small tmpfs of the
 * test's own, mounted in a private mount namespace (as root, or in a user
 * namespace without root), so its writes meet ENOSPC. Where neither can be
 * had, the test falls back to a file-size limit (RLIMIT_FSIZE, inherited by
 * dsond, whose writes then meet EFBIG): a real failure of write(2) as
 * well, but one no other process can free, so the part where space comes
 * back from outside the API is left out. Each run says which it used;
 * DSOND_TEST_FSIZE=1 asks for the fallback.
 */
#define _GNU_SOURCE
#include <curl/curl.h>
#include <errno.h>
#include <fcntl.h>
#include <jansson.h>
#include <sched.h>
#include <sqlite3.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mount.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <unistd.h>

#include "../unit/harness.h"
#include "api_client.h"
#include "sha256.h"

/* The small disk, and the reserve dsond keeps on it. */
#define DISK_BYTES (32u << 20)
#define RESERVE    "3M"
/* Files of this many bones, each with PAD_LARGE bytes of padding: 470 KB
 * of DSON, about 0.7 MB in the cache, less than the 1 MiB write that has to
 * fit again before dsond is ready; and with PAD_SMALL, 0.18 MB in the cache,
 * so that many more go in and the last free pages are small ones. */
#define BONES     150
#define PAD_LARGE 3000
#define PAD_SMALL 600
#define MAX_FILES 400
/* What another program holds on the disk, until the test frees it. */
#define FILLER_BYTES (4u << 20)

/* ---- the small disk ---- */

enum disk_kind { DISK_NONE, DISK_TMPFS, DISK_FSIZE };

static bool write_text(const char *path, const char *text)
{
    int fd = open(path, O_WRONLY | O_CLOEXEC);
    if (fd < 0)
        return false;
    ssize_t len = (ssize_t)strlen(text);
    bool ok = write(fd, text, (size_t)len) == len;
    close(fd);
    return ok;
}

/* A tmpfs of DISK_BYTES at `dir`, in a mount namespace of this test's
 * process (and so of the dsond it starts). */
static bool mount_tmpfs(const char *dir, char *why, size_t why_size)
{
    uid_t uid = getuid();
    gid_t gid = getgid();
    if (geteuid() == 0) {
        if (unshare(CLONE_NEWNS) != 0) {
            snprintf(why, why_size, "unshare(CLONE_NEWNS): %s", strerror(errno));
            return false;
        }
    } else {
        char map[64];
        if (unshare(CLONE_NEWUSER | CLONE_NEWNS) != 0) {
            snprintf(why, why_size, "unshare(CLONE_NEWUSER | CLONE_NEWNS): %s", strerror(errno));
            return false;
        }
        write_text("/proc/self/setgroups", "deny");
        snprintf(map, sizeof map, "0 %u 1", (unsigned)uid);
        bool mapped = write_text("/proc/self/uid_map", map);
        snprintf(map, sizeof map, "0 %u 1", (unsigned)gid);
        mapped = mapped && write_text("/proc/self/gid_map", map);
        if (!mapped) {
            snprintf(why, why_size, "cannot map the user namespace: %s", strerror(errno));
            return false;
        }
    }
    /* Nothing mounted here may reach the namespace the test came from. */
    if (mount(NULL, "/", NULL, MS_REC | MS_PRIVATE, NULL) != 0) {
        snprintf(why, why_size, "making / private: %s", strerror(errno));
        return false;
    }
    char options[64];
    snprintf(options, sizeof options, "size=%u,mode=0700", DISK_BYTES);
    if (mount("dsond-test-disk", dir, "tmpfs", MS_NOSUID | MS_NODEV, options) != 0) {
        snprintf(why, why_size, "mount -t tmpfs: %s", strerror(errno));
        return false;
    }
    return true;
}

/* Makes `dir` (new) a small disk; says which kind on stdout. */
static enum disk_kind small_disk(char *dir, size_t size)
{
    const char *tmp = getenv("TMPDIR");
    snprintf(dir, size, "%s/dsond-disk-XXXXXX", tmp != NULL && tmp[0] != '\0' ? tmp : "/tmp");
    if (mkdtemp(dir) == NULL) {
        harness_fail(__FILE__, __LINE__, "mkdtemp: %s", strerror(errno));
        return DISK_NONE;
    }
    char why[200] = "DSOND_TEST_FSIZE is set";
    /* DSOND_TEST_FSIZE: the fallback, where a tmpfs could be had. */
    if (getenv("DSOND_TEST_FSIZE") == NULL && mount_tmpfs(dir, why, sizeof why)) {
        printf("    a %u MiB tmpfs in a private mount namespace: writes meet ENOSPC\n",
               DISK_BYTES >> 20);
        return DISK_TMPFS;
    }
    struct rlimit limit = {DISK_BYTES, DISK_BYTES};
    if (setrlimit(RLIMIT_FSIZE, &limit) != 0) {
        harness_fail(__FILE__, __LINE__, "no tmpfs (%s) and no RLIMIT_FSIZE: %s", why,
                     strerror(errno));
        return DISK_NONE;
    }
    printf("    no private tmpfs (%s): RLIMIT_FSIZE of %u MiB, writes meet EFBIG\n", why,
           DISK_BYTES >> 20);
    return DISK_FSIZE;
}

static void remove_disk(const char *dir, enum disk_kind kind)
{
    char path[400];
    static const char *const names[] = {
        "db.sqlite", "db.sqlite-wal", "db.sqlite-shm", "db.sqlite-reserve", "filler", "brim", NULL};
    for (int i = 0; names[i] != NULL; i++) {
        snprintf(path, sizeof path, "%s/%s", dir, names[i]);
        unlink(path);
    }
    if (kind == DISK_TMPFS)
        umount2(dir, MNT_DETACH);
    rmdir(dir);
}

/* `bytes` of the disk taken by `dir`/filler, as another program would. */
static bool take_space(const char *dir, size_t bytes)
{
    char path[400];
    static char block[64 * 1024];
    snprintf(path, sizeof path, "%s/filler", dir);
    int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
    if (fd < 0)
        return false;
    memset(block, 'f', sizeof block);
    size_t done = 0;
    while (done < bytes) {
        ssize_t n = write(fd, block, sizeof block);
        if (n <= 0)
            break;
        done += (size_t)n;
    }
    close(fd);
    return done >= bytes;
}

/* What is left of the disk, taken by `path`, to the last byte. */
static void fill_up(const char *path)
{
    static char block[64 * 1024];
    int fd = open(path, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
    if (fd < 0)
        return;
    memset(block, 'b', sizeof block);
    for (size_t size = sizeof block; size > 0; size /= 2)
        while (write(fd, block, size) == (ssize_t)size)
            continue;
    close(fd);
}

/* ---- documents and checks ---- */

/* The padding of each bone of the files the running test makes. */
static size_t pad_bytes = PAD_LARGE;

/* A figure of BONES bones at /data/dsond/Disk/F<index>.dsf; new text. */
static char *figure(int index, size_t *len)
{
    size_t cap = (size_t)BONES * (pad_bytes + 200) + 4096, used = 0;
    char *out = malloc(cap);
    char pad[PAD_LARGE + 1];
    if (out == NULL)
        return NULL;
    memset(pad, 'a' + index % 26, pad_bytes);
    pad[pad_bytes] = '\0';
    used += (size_t)snprintf(out + used, cap - used,
                             "{\"file_version\": \"0.6.0.0\", \"asset_info\": {\"id\": "
                             "\"/data/dsond/Disk/F%d.dsf\", \"type\": \"figure\"}, "
                             "\"node_library\": [{\"id\": \"F\", \"type\": \"figure\"}",
                             index);
    for (int i = 0; i < BONES; i++) {
        char parent[32];
        if (i == 0)
            snprintf(parent, sizeof parent, "#F");
        else
            snprintf(parent, sizeof parent, "#b%d", (i - 1) / 2);
        used += (size_t)snprintf(out + used, cap - used,
                                 ",\n{\"id\": \"b%d\", \"type\": \"bone\", \"parent\": \"%s\", "
                                 "\"center_point\": [{\"id\": \"x\", \"value\": %d}], "
                                 "\"extra\": [{\"type\": \"disk\", \"pad\": \"%d%s\"}]}",
                                 i, parent, i, index, pad);
    }
    used += (size_t)snprintf(out + used, cap - used, "\n]}\n");
    *len = used;
    return out;
}

static void url_of(int index, char *out, size_t size)
{
    snprintf(out, size, "/v1/files/data/dsond/Disk/F%d.dsf", index);
}

/* A 507 insufficient-storage problem, as problem+json. */
#define CHECK_INSUFFICIENT(r, status) CHECK_PROBLEM(r, status, "insufficient-storage")

/* 1 when the file at `url` is stored whole (its bytes' hash, its nodes),
 * 0 when absent; a failure is recorded otherwise. */
static int file_state(const struct api_server *s, const char *url, const char *data, size_t len)
{
    struct api_response r;
    char sha[65];
    sha256_hex(data, len, sha);
    api_get(s, url, &r);
    int state = -1;
    if (r.status == 404)
        state = 0;
    else if (r.status == 200 && api_json_str(r.json, "sha256") != NULL &&
             strcmp(api_json_str(r.json, "sha256"), sha) == 0 &&
             api_json_num(r.json, "nodes") == BONES + 1)
        state = 1;
    else
        harness_fail(__FILE__, __LINE__, "GET %s: %s", url, api_describe(&r));
    api_response_free(&r);
    return state;
}

/* How many files GET /v1/files lists. */
static long listed_files(const struct api_server *s)
{
    struct api_response r;
    api_get(s, "/v1/files?limit=1000", &r);
    long count = r.status == 200 ? (long)json_array_size(json_object_get(r.json, "files")) : -1;
    if (r.status != 200)
        harness_fail(__FILE__, __LINE__, "GET /v1/files: %s", api_describe(&r));
    api_response_free(&r);
    return count;
}

static long readyz(const struct api_server *s, struct api_response *r)
{
    api_get(s, "/readyz", r);
    return r->status;
}

static void check_integrity(const char *db_path)
{
    sqlite3 *db = NULL;
    sqlite3_stmt *st = NULL;
    CHECK_INT(sqlite3_open_v2(db_path, &db, SQLITE_OPEN_READONLY, NULL), SQLITE_OK);
    if (sqlite3_prepare_v2(db, "PRAGMA integrity_check", -1, &st, NULL) == SQLITE_OK &&
        sqlite3_step(st) == SQLITE_ROW)
        CHECK_STR((const char *)sqlite3_column_text(st, 0), "ok");
    else
        harness_fail(__FILE__, __LINE__, "integrity_check: %s", sqlite3_errmsg(db));
    sqlite3_finalize(st);
    sqlite3_close(db);
}

/* ---- the test ---- */

struct library {
    char *data[MAX_FILES];
    size_t len[MAX_FILES];
    bool stored[MAX_FILES];
    int made; /* files made so far: data[0 .. made-1] */
};

/* Ingests new files until one meets the full disk; returns its index, or
 * -1 (a failure recorded) when the disk never filled. */
static int ingest_until_full(const struct api_server *s, struct library *lib)
{
    while (lib->made < MAX_FILES) {
        int i = lib->made++;
        char url[128];
        struct api_response r;
        lib->data[i] = figure(i, &lib->len[i]);
        url_of(i, url, sizeof url);
        api_put(s, url, lib->data[i], lib->len[i], &r);
        bool full = r.status != 201;
        if (full)
            CHECK_INSUFFICIENT(r, 507);
        else
            lib->stored[i] = true;
        api_response_free(&r);
        if (full)
            return i;
    }
    harness_fail(__FILE__, __LINE__, "%d files went in and the disk never filled", MAX_FILES);
    return -1;
}

/* Every file is as the answers said: stored whole, or absent. */
static void check_library(const struct api_server *s, const struct library *lib)
{
    long stored = 0;
    for (int i = 0; i < lib->made; i++) {
        char url[128];
        url_of(i, url, sizeof url);
        CHECK_MSG(file_state(s, url, lib->data[i], lib->len[i]) == (lib->stored[i] ? 1 : 0),
                  "file %d should be %s", i, lib->stored[i] ? "stored" : "absent");
        stored += lib->stored[i];
    }
    CHECK_INT(listed_files(s), stored);
}

/* The refused file `index` again: still 507 and still absent while full,
 * 201 once there is room. */
static long ingest_again(const struct api_server *s, struct library *lib, int index)
{
    char url[128];
    struct api_response r;
    url_of(index, url, sizeof url);
    api_put(s, url, lib->data[index], lib->len[index], &r);
    long status = r.status;
    if (status == 201)
        lib->stored[index] = true;
    else
        CHECK_INSUFFICIENT(r, 507);
    api_response_free(&r);
    return status;
}

static void check_not_ready(const struct api_server *s, int line)
{
    struct api_response r;
    readyz(s, &r);
    api_check_problem_at(&r, 503, "insufficient-storage", NULL, NULL, __FILE__, line);
    api_response_free(&r);
}

/*
 * Fills the disk through the API, frees it through the API, and (on the
 * tmpfs) fills it from outside and frees it from outside. Fails before the
 * fix: the ingest that met the full disk answered 500 cache-error, /readyz
 * stayed 200, and DELETE failed with 500 as well.
 */
static void full_disk(void)
{
    char disk[256], db[320], db_arg[340];
    struct library lib;
    memset(&lib, 0, sizeof lib);
    enum disk_kind kind = small_disk(disk, sizeof disk);
    if (kind == DISK_NONE)
        return;
    /* Another program's share of the disk, given back at the end. */
    if (kind == DISK_TMPFS)
        CHECK(take_space(disk, FILLER_BYTES));
    snprintf(db, sizeof db, "%s/db.sqlite", disk);
    snprintf(db_arg, sizeof db_arg, "--db=%s", db);
    const char *const args[] = {db_arg, "--storage-reserve", RESERVE, NULL};
    struct api_server s;
    if (api_server_start(&s, args) != 0) {
        api_server_cleanup(&s);
        remove_disk(disk, kind);
        return;
    }
    struct api_response r;
    CHECK_INT(readyz(&s, &r), 200);
    api_response_free(&r);

    /* Full: 507 problem+json, nothing of it stored, not ready, alive. */
    int refused = ingest_until_full(&s, &lib);
    printf("    %d files stored before the disk was full\n", refused);
    CHECK_MSG(refused > 1, "the disk was full from the start (%d files went in)", refused);
    if (refused <= 1)
        goto out;
    check_library(&s, &lib);
    check_not_ready(&s, __LINE__);
    api_get(&s, "/healthz", &r);
    CHECK_INT(r.status, 200);
    api_response_free(&r);
    CHECK_INT(ingest_again(&s, &lib, refused), 507);
    check_not_ready(&s, __LINE__);
    check_library(&s, &lib);

    /* Freed through the API: deletes work on the full disk, and readiness
     * returns once they have made room. */
    int deleted = 0;
    for (bool ready = false; !ready && deleted < refused;) {
        char victim[128];
        url_of(deleted, victim, sizeof victim);
        api_delete(&s, victim, &r);
        CHECK_MSG(r.status == 200, "DELETE %s on the full disk: %s", victim, api_describe(&r));
        api_response_free(&r);
        lib.stored[deleted++] = false;
        ready = readyz(&s, &r) == 200;
        api_response_free(&r);
    }
    printf("    ready again after %d deletes\n", deleted);
    CHECK_MSG(readyz(&s, &r) == 200, "not ready after deleting every file: %s", api_describe(&r));
    api_response_free(&r);
    CHECK_INT(ingest_again(&s, &lib, refused), 201);
    check_library(&s, &lib);

    if (kind == DISK_TMPFS) {
        /* Another program fills the disk to the last byte while dsond was
         * stopped, which took its write-ahead log away (SQLite removes it at
         * the last close): a delete has to grow the log, in the room the
         * reserve gives back. */
        CHECK_INT(api_server_stop(&s), 0);
        char brim[400];
        snprintf(brim, sizeof brim, "%s/brim", disk);
        fill_up(brim);
        if (api_server_restart(&s) != 0)
            goto out;
        check_not_ready(&s, __LINE__);
        /* The start gave the reserve back for the log's index, and the disk
         * cannot take it again: writes are refused from the first (even
         * one that free pages would take), so that the delete below has
         * the reserve's room to run in. */
        refused = ingest_until_full(&s, &lib);
        if (refused < 0)
            goto out;
        char victim[128];
        url_of(deleted, victim, sizeof victim);
        api_delete(&s, victim, &r);
        CHECK_MSG(r.status == 200, "DELETE %s with the disk filled to the brim: %s", victim,
                  api_describe(&r));
        api_response_free(&r);
        lib.stored[deleted++] = false;
        check_library(&s, &lib);
        /* The reserve is spent, and the disk has nothing to take it back
         * from: not ready until the other program frees its space. */
        check_not_ready(&s, __LINE__);
        char filler[400];
        snprintf(filler, sizeof filler, "%s/filler", disk);
        CHECK_INT(unlink(filler), 0);
        CHECK_INT(unlink(brim), 0);
        CHECK_MSG(readyz(&s, &r) == 200, "not ready once the disk was freed: %s", api_describe(&r));
        api_response_free(&r);
        CHECK_INT(ingest_again(&s, &lib, refused), 201);
        check_library(&s, &lib);
    }

    /* A clean stop, and the cache as the answers said, intact. */
    CHECK_INT(api_server_stop(&s), 0);
    check_integrity(db);
    if (api_server_restart(&s) == 0) {
        check_library(&s, &lib);
        if (kind == DISK_TMPFS)
            CHECK_INT(readyz(&s, &r), 200);
        api_response_free(&r);
    }
out:
    for (int i = 0; i < MAX_FILES; i++)
        free(lib.data[i]);
    api_server_cleanup(&s);
    remove_disk(disk, kind);
}

TEST(a_full_disk_is_507_not_ready_and_deletes_free_it)
{
    pad_bytes = PAD_LARGE;
    full_disk();
}

/* The same with files a quarter the size: the disk fills to the brim with
 * smaller writes, and the delete still has to find its room. Failed before
 * the fix: the DELETE after the brim fill answered 507. */
TEST(a_full_disk_of_small_files_deletes_too)
{
    pad_bytes = PAD_SMALL;
    full_disk();
}

int main(int argc, char **argv)
{
    curl_global_init(CURL_GLOBAL_DEFAULT);
    int rc = harness_main(argc, argv, "storage");
    curl_global_cleanup();
    return rc;
}
