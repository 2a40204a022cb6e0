/*
 * scan: walking content roots into the cache, incrementally.
 */
#include "scan.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include "ingest.h"
#include "pipeline.h"
#include "uri.h"
#include "utf8.h"

/* Folders nested deeper than this are not walked (a loop guard; DAZ
 * libraries are a dozen levels deep). */
#define SCAN_MAX_FOLDER_DEPTH 64

struct walk_entry {
    char *content_path;
    char *key;
    char *host_path;
    long long size;
    long long mtime_ns;
    size_t root;
    size_t order;
    bool duplicate;
};

struct walk {
    struct walk_entry *entries;
    size_t count, capacity;
};

static double monotonic_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec / 1e9;
}

void scan_progress_free(struct scan_progress *progress)
{
    if (progress == NULL)
        return;
    json_decref(progress->failures);
    json_decref(progress->duplicate_paths);
    progress->failures = NULL;
    progress->duplicate_paths = NULL;
}

static const char *state_name(enum scan_state state)
{
    switch (state) {
    case SCAN_IDLE:
        return "idle";
    case SCAN_WALKING:
        return "walking";
    case SCAN_INGESTING:
        return "ingesting";
    case SCAN_DONE:
        return "done";
    case SCAN_CANCELLED:
        return "cancelled";
    default:
        return "failed";
    }
}

json_t *scan_progress_json(const struct scan_progress *p)
{
    bool over = p->state == SCAN_DONE || p->state == SCAN_FAILED || p->state == SCAN_CANCELLED;
    double end = over ? p->finished : monotonic_seconds();
    double elapsed = p->started > 0 ? end - p->started : 0;
    double files_per_second = elapsed > 0 ? (double)p->seen / elapsed : 0;
    double bytes_per_second = elapsed > 0 ? (double)p->bytes / elapsed : 0;
    json_t *eta = json_null();
    if (p->state == SCAN_INGESTING && files_per_second > 0 && p->total >= p->seen)
        eta = json_real((double)(p->total - p->seen) / files_per_second);
    json_t *out = json_pack(
        "{s:s, s:I, s:I, s:I, s:I, s:I, s:I, s:I, s:I, s:I, s:f, s:f, s:f, s:o, s:O, s:O}", "state",
        state_name(p->state), "files_total", (json_int_t)p->total, "files_seen",
        (json_int_t)p->seen, "files_read", (json_int_t)p->read, "files_ingested",
        (json_int_t)p->ingested, "files_unchanged", (json_int_t)p->unchanged, "files_failed",
        (json_int_t)p->failed, "files_dropped", (json_int_t)p->dropped, "duplicates",
        (json_int_t)p->duplicates, "bytes", (json_int_t)p->bytes, "elapsed_seconds", elapsed,
        "files_per_second", files_per_second, "bytes_per_second", bytes_per_second, "eta_seconds",
        eta, "failures", p->failures != NULL ? p->failures : json_array(), "duplicate_paths",
        p->duplicate_paths != NULL ? p->duplicate_paths : json_array());
    if (out != NULL && p->error[0] != '\0')
        json_object_set_new(out, "error", json_string(p->error));
    return out;
}

static void walk_free(struct walk *walk)
{
    for (size_t i = 0; i < walk->count; i++) {
        free(walk->entries[i].content_path);
        free(walk->entries[i].key);
        free(walk->entries[i].host_path);
    }
    free(walk->entries);
}

/*
 * A report names files on disk, whose names need not be UTF-8 (that is one
 * reason a file fails): such names are shown with U+FFFD for their bad
 * bytes rather than lost, since jansson refuses them as they are. New
 * string, or NULL for NULL or out of memory.
 */
static char *shown_name(const char *name)
{
    if (name == NULL)
        return NULL;
    return utf8_valid(name, strlen(name), NULL) ? strdup(name) : utf8_scrub_dup(name);
}

static void record_failure(struct scan_progress *progress, const char *path, const char *host_path,
                           const char *code, const char *detail)
{
    progress->failed++;
    if (json_array_size(progress->failures) >= SCAN_FAILURES_LISTED)
        return;
    char *shown_path = shown_name(path), *shown_host = shown_name(host_path);
    json_array_append_new(progress->failures,
                          json_pack("{s:s?, s:s?, s:s, s:s}", "path", shown_path, "host_path",
                                    shown_host, "code", code, "detail", detail));
    free(shown_path);
    free(shown_host);
}

static int add_entry(struct walk *walk, const char *content_path, const char *host_path,
                     const struct stat *info, size_t root, struct err *err)
{
    if (walk->count == walk->capacity) {
        size_t capacity = walk->capacity == 0 ? 256 : walk->capacity * 2;
        struct walk_entry *bigger = realloc(walk->entries, capacity * sizeof *bigger);
        if (bigger == NULL)
            return err_nomem(err);
        walk->entries = bigger;
        walk->capacity = capacity;
    }
    struct walk_entry *e = &walk->entries[walk->count];
    memset(e, 0, sizeof *e);
    e->content_path = strdup(content_path);
    e->key = uri_path_key(content_path);
    e->host_path = strdup(host_path);
    e->size = (long long)info->st_size;
    e->mtime_ns = (long long)info->st_mtim.tv_sec * 1000000000LL + info->st_mtim.tv_nsec;
    e->root = root;
    e->order = walk->count;
    walk->count++;
    if (e->content_path == NULL || e->key == NULL || e->host_path == NULL)
        return err_nomem(err);
    return 0;
}

/* Walks `host_dir` (the folder of content path `content_dir`) under `root`. */
static int walk_folder(struct walk *walk, const char *root_dir, size_t root, const char *host_dir,
                       const char *content_dir, int depth, struct scan_progress *progress,
                       struct err *err)
{
    if (depth > SCAN_MAX_FOLDER_DEPTH)
        return 0;
    DIR *dir = opendir(host_dir);
    if (dir == NULL) {
        char detail[400];
        (void)snprintf(detail, sizeof detail, "cannot read folder %s: %s", host_dir,
                       strerror(errno));
        record_failure(progress, content_dir, host_dir, "unreadable-folder", detail);
        return 0;
    }
    struct dirent *entry;
    int rc = 0;
    while (rc == 0 && (entry = readdir(dir)) != NULL) {
        const char *name = entry->d_name;
        if (strcmp(name, ".") == 0 || strcmp(name, "..") == 0)
            continue;
        size_t host_len = strlen(host_dir) + strlen(name) + 2;
        size_t content_len = strlen(content_dir) + strlen(name) + 2;
        char *host_path = malloc(host_len), *content_path = malloc(content_len);
        struct stat info;
        if (host_path == NULL || content_path == NULL) {
            free(host_path);
            free(content_path);
            rc = err_nomem(err);
            break;
        }
        (void)snprintf(host_path, host_len, "%s/%s", host_dir, name);
        (void)snprintf(content_path, content_len, "%s/%s",
                       strcmp(content_dir, "/") == 0 ? "" : content_dir, name);
        if (lstat(host_path, &info) == 0) {
            if (S_ISDIR(info.st_mode)) {
                rc = walk_folder(walk, root_dir, root, host_path, content_path, depth + 1, progress,
                                 err);
            } else if (roots_is_dson_name(name) &&
                       (S_ISREG(info.st_mode) || S_ISLNK(info.st_mode))) {
                bool ok = S_ISREG(info.st_mode);
                /* The content path is the file's name under its root, and what
                 * is not UTF-8 could be stored but never listed: skipped, with
                 * the reason, before it is read. A folder's name counts too. */
                struct err name_err;
                err_init(&name_err);
                bool named = utf8_check(content_path, strlen(content_path),
                                        "the file's content path", NULL, &name_err) == 0;
                if (!named) {
                    record_failure(progress, content_path, host_path, name_err.code,
                                   name_err.detail);
                    ok = false;
                }
                err_free(&name_err);
                if (named && S_ISLNK(info.st_mode)) {
                    /* A link is followed only when it stays inside its root. */
                    char *real = realpath(host_path, NULL);
                    size_t root_len = strlen(root_dir);
                    ok = real != NULL && strncmp(real, root_dir, root_len) == 0 &&
                         real[root_len] == '/' && stat(real, &info) == 0 && S_ISREG(info.st_mode);
                    if (!ok && real != NULL)
                        record_failure(progress, content_path, host_path, "path-escape",
                                       "symbolic link out of its content root; not read");
                    free(real);
                }
                if (ok)
                    rc = add_entry(walk, content_path, host_path, &info, root, err);
            }
        }
        free(host_path);
        free(content_path);
    }
    closedir(dir);
    return rc;
}

static int compare_entries(const void *a, const void *b)
{
    const struct walk_entry *x = a, *y = b;
    int c = strcmp(x->key, y->key);
    if (c != 0)
        return c;
    if (x->root != y->root)
        return x->root < y->root ? -1 : 1;
    return x->order < y->order ? -1 : x->order > y->order;
}

static void maybe_report(const struct scan_hooks *hooks, const struct scan_progress *progress,
                         double *last, bool force)
{
    double now = monotonic_seconds();
    if (hooks->report != NULL && (force || now - *last >= 0.1)) {
        hooks->report(hooks->context, progress);
        *last = now;
    }
}

int scan_open_file(const char *host_path, size_t limit, struct stat *info, struct err *err)
{
    int fd = open(host_path, O_RDONLY | O_CLOEXEC);
    if (fd < 0) {
        err_set(err, ERR_NOT_FOUND, "unreadable-file", "cannot open %s: %s", host_path,
                strerror(errno));
        return -1;
    }
    if (fstat(fd, info) != 0 || !S_ISREG(info->st_mode)) {
        err_set(err, ERR_INVALID, "unreadable-file", "%s is not a regular file", host_path);
        close(fd);
        return -1;
    }
    if ((unsigned long long)info->st_size > limit) {
        err_set(err, ERR_TOO_LARGE, "body-too-large", "%s has %lld bytes; the limit is %zu",
                host_path, (long long)info->st_size, limit);
        close(fd);
        return -1;
    }
    return fd;
}

/* Reads and prepares (decodes, parses) one file, noting where it lives;
 * streamed from the file, so that memory is bounded by what the cache
 * keeps of it. Thread-safe. */
static int prepare_host_file(const struct limits *limits, const char *content_path,
                             const char *host_path, struct cache_origin *origin,
                             struct ingest_prepared **prepared, unsigned long long *bytes,
                             struct err *err)
{
    struct stat info;
    int fd = scan_open_file(host_path, limits->body_bytes, &info, err);
    if (fd < 0)
        return -1;
    origin->host_path = host_path;
    origin->host_size = (long long)info.st_size;
    origin->host_mtime_ns = (long long)info.st_mtim.tv_sec * 1000000000LL + info.st_mtim.tv_nsec;
    *bytes += (unsigned long long)info.st_size;
    int rc = ingest_prepare_fd(limits, content_path, fd, prepared, err);
    close(fd);
    return rc;
}

/* ---- Ingesting what the walk found: parsed in parallel, stored in order */

/* Files a batch holds at most, and how long it may hold the writer. */
#define SCAN_BATCH_FILES   512
#define SCAN_BATCH_SECONDS 0.05
/* Prepared files waiting for the writer, per worker. */
#define SCAN_WINDOW_PER_WORKER 8

struct prepared_file {
    int rc;
    struct err err;
    struct ingest_prepared *prepared;
    struct cache_origin origin;
    unsigned long long bytes;
};

struct ingest_run {
    struct walk_entry **todo; /* the entries to read, in walk order */
    size_t todo_count;
    const struct limits *limits;
    const struct scan_hooks *hooks;
    struct scan_progress *progress;
    double *last_report;
    bool *cancelled;
    struct cache *writer; /* acquired while a batch is open */
    size_t batch_files;
    double batch_started;
    bool failed;
    struct err *err;
};

static void prepare_file(void *ctx, size_t index, void **result)
{
    struct ingest_run *run = ctx;
    struct walk_entry *e = run->todo[index];
    struct prepared_file *f = calloc(1, sizeof *f);
    if (f == NULL)
        return;
    err_init(&f->err);
    f->rc = prepare_host_file(run->limits, e->content_path, e->host_path, &f->origin, &f->prepared,
                              &f->bytes, &f->err);
    *result = f;
}

static void drop_file(void *ctx, void *result)
{
    (void)ctx;
    struct prepared_file *f = result;
    if (f == NULL)
        return;
    ingest_prepared_free(f->prepared);
    err_free(&f->err);
    free(f);
}

static int end_batch(struct ingest_run *run)
{
    if (run->writer == NULL)
        return 0;
    int rc = cache_batch_end(run->writer, run->err);
    if (run->hooks->release != NULL)
        run->hooks->release(run->hooks->context);
    run->writer = NULL;
    return rc;
}

/* The writer is not held while a file is being parsed. */
static void idle_file(void *ctx)
{
    struct ingest_run *run = ctx;
    if (end_batch(run) != 0)
        run->failed = true;
}

static bool take_file(void *ctx, size_t index, void *result, bool more_ready)
{
    (void)more_ready;
    struct ingest_run *run = ctx;
    struct walk_entry *e = run->todo[index];
    struct prepared_file *f = result;
    struct scan_progress *progress = run->progress;
    progress->read++;
    if (f == NULL) {
        record_failure(progress, e->content_path, e->host_path, "out-of-memory",
                       "out of memory while reading the file");
    } else if (f->rc != 0) {
        progress->bytes += f->bytes;
        record_failure(progress, e->content_path, e->host_path, f->err.code, f->err.detail);
    } else {
        progress->bytes += f->bytes;
        if (run->writer == NULL) {
            run->writer = run->hooks->acquire(run->hooks->context);
            if (cache_batch_begin(run->writer, run->err) != 0) {
                if (run->hooks->release != NULL)
                    run->hooks->release(run->hooks->context);
                run->writer = NULL;
                run->failed = true;
                drop_file(ctx, f);
                return false;
            }
            run->batch_files = 0;
            run->batch_started = monotonic_seconds();
        }
        enum cache_store_status status = CACHE_UNCHANGED;
        struct err file_err;
        err_init(&file_err);
        int committed =
            ingest_commit(run->writer, f->prepared, &f->origin, NULL, &status, &file_err);
        run->batch_files++;
        if (committed == 0 && status == CACHE_UNCHANGED)
            progress->unchanged++;
        else if (committed == 0)
            progress->ingested++;
        else
            record_failure(progress, e->content_path, e->host_path, file_err.code, file_err.detail);
        err_free(&file_err);
    }
    drop_file(ctx, f);
    progress->seen++;
    /* A batch ends at its size or its time, or when the next file is long
     * in coming (idle_file), or when there is no next file. */
    if (run->writer != NULL &&
        (index + 1 == run->todo_count || run->batch_files >= SCAN_BATCH_FILES ||
         monotonic_seconds() - run->batch_started >= SCAN_BATCH_SECONDS)) {
        if (end_batch(run) != 0) {
            run->failed = true;
            return false;
        }
    }
    maybe_report(run->hooks, progress, run->last_report, false);
    if (run->hooks->cancelled != NULL && run->hooks->cancelled(run->hooks->context)) {
        *run->cancelled = true;
        return false;
    }
    return true;
}

/*
 * Every entry of the walk: those whose size and mtime the cache knows are
 * unchanged, checked here; the others read and parsed by the workers and
 * stored, in walk order, in batches (one transaction for the files that are
 * ready, each file a savepoint of its own).
 */
static int ingest_walk(struct walk *walk, const struct limits *limits,
                       const struct scan_hooks *hooks, struct scan_progress *progress,
                       double *last_report, bool *cancelled, struct err *err)
{
    struct ingest_run run = {.limits = limits,
                             .hooks = hooks,
                             .progress = progress,
                             .last_report = last_report,
                             .cancelled = cancelled,
                             .err = err};
    int rc = -1;
    run.todo = malloc((walk->count > 0 ? walk->count : 1) * sizeof *run.todo);
    if (run.todo == NULL)
        return err_nomem(err);
    struct cache *cache = NULL;
    for (size_t i = 0; i < walk->count; i++) {
        struct walk_entry *e = &walk->entries[i];
        if (e->duplicate)
            continue;
        /* The writer is taken for a run of lookups, not for each. */
        if (cache == NULL)
            cache = hooks->acquire(hooks->context);
        struct cache_root_file known = {0};
        struct err file_err;
        err_init(&file_err);
        int found = cache_get_root_file(cache, e->key, &known, &file_err);
        bool same = found == 1 && known.host_path != NULL &&
                    strcmp(known.host_path, e->host_path) == 0 && known.host_size == e->size &&
                    known.host_mtime_ns == e->mtime_ns;
        free(known.host_path);
        if (found >= 0 && !same) {
            run.todo[run.todo_count++] = e;
        } else if (same) {
            progress->unchanged++;
            progress->seen++;
        } else {
            record_failure(progress, e->content_path, e->host_path, file_err.code, file_err.detail);
            progress->seen++;
        }
        err_free(&file_err);
        if (i % 256 == 255 || i + 1 == walk->count) {
            if (hooks->release != NULL)
                hooks->release(hooks->context);
            cache = NULL;
            maybe_report(hooks, progress, last_report, false);
        }
    }
    if (cache != NULL && hooks->release != NULL)
        hooks->release(hooks->context);
    if (hooks->cancelled != NULL && hooks->cancelled(hooks->context)) {
        *cancelled = true;
        rc = 0;
        goto out;
    }
    static const struct pipeline_fns fns = {prepare_file, take_file, drop_file, idle_file};
    unsigned workers = pipeline_workers(run.todo_count);
    if (pipeline_run(run.todo_count, workers > 1 ? workers : 0,
                     (size_t)(workers > 0 ? workers : 1) * SCAN_WINDOW_PER_WORKER, &fns, &run,
                     err) != 0)
        goto out;
    if (end_batch(&run) != 0 || run.failed)
        goto out;
    rc = 0;
out:
    if (run.writer != NULL)
        end_batch(&run);
    free(run.todo);
    return rc;
}

static bool key_walked(const struct walk *walk, const char *key)
{
    size_t low = 0, high = walk->count;
    while (low < high) {
        size_t mid = (low + high) / 2;
        int c = strcmp(walk->entries[mid].key, key);
        if (c == 0)
            return true;
        if (c < 0)
            low = mid + 1;
        else
            high = mid;
    }
    return false;
}

/* Whether `host_path` lies under one of `roots` (their real paths, which
 * is how the walk and on-demand ingests spell host paths). */
static bool under_a_root(const struct roots *roots, const char *host_path)
{
    if (host_path == NULL)
        return false;
    for (size_t r = 0; r < roots_count(roots); r++) {
        const char *dir = roots_dir(roots, r);
        size_t len = strlen(dir);
        if (strncmp(host_path, dir, len) == 0 && (host_path[len] == '/' || dir[len - 1] == '/'))
            return true;
    }
    return false;
}

int scan_run(const struct roots *roots, const struct limits *limits, bool prune,
             const struct scan_hooks *hooks, struct scan_progress *progress, struct err *err)
{
    struct walk walk = {0};
    struct cache_root_entry *stored = NULL;
    size_t stored_count = 0;
    double last_report = 0;
    bool cancelled = false;
    int rc = -1;

    memset(progress, 0, sizeof *progress);
    progress->failures = json_array();
    progress->duplicate_paths = json_array();
    progress->started = monotonic_seconds();
    progress->state = SCAN_WALKING;
    maybe_report(hooks, progress, &last_report, true);

    for (size_t r = 0; r < roots_count(roots); r++)
        if (walk_folder(&walk, roots_dir(roots, r), r, roots_dir(roots, r), "/", 0, progress,
                        err) != 0)
            goto out;
    if (walk.count > 0)
        qsort(walk.entries, walk.count, sizeof *walk.entries, compare_entries);
    for (size_t i = 1; i < walk.count; i++) {
        if (strcmp(walk.entries[i].key, walk.entries[i - 1].key) != 0)
            continue;
        walk.entries[i].duplicate = true;
        progress->duplicates++;
        size_t first = i - 1;
        while (walk.entries[first].duplicate)
            first--;
        if (json_array_size(progress->duplicate_paths) < SCAN_FAILURES_LISTED) {
            /* Content paths are UTF-8 by now; the roots' own folders need not be. */
            char *used = shown_name(walk.entries[first].host_path);
            char *ignored = shown_name(walk.entries[i].host_path);
            json_array_append_new(progress->duplicate_paths,
                                  json_pack("{s:s, s:s?, s:s?}", "path",
                                            walk.entries[i].content_path, "used", used, "ignored",
                                            ignored));
            free(used);
            free(ignored);
        }
    }
    progress->total = walk.count - progress->duplicates;
    progress->state = SCAN_INGESTING;
    maybe_report(hooks, progress, &last_report, true);

    if (ingest_walk(&walk, limits, hooks, progress, &last_report, &cancelled, err) != 0)
        goto out;

    /* Files that came from a root and are on no root any more; a scan cut
     * short has not seen every file, so it drops nothing. */
    if (cancelled) {
        rc = 0;
        goto out;
    }
    struct cache *cache = hooks->acquire(hooks->context);
    int listed = cache_list_root_files(cache, &stored, &stored_count, err);
    for (size_t i = 0; listed == 0 && i < stored_count; i++) {
        if (key_walked(&walk, stored[i].key) ||
            !(prune || under_a_root(roots, stored[i].host_path)))
            continue;
        struct err drop_err;
        err_init(&drop_err);
        if (cache_delete_file(cache, stored[i].key, NULL, &drop_err) == 0)
            progress->dropped++;
        else
            record_failure(progress, stored[i].key, stored[i].host_path, drop_err.code,
                           drop_err.detail);
        err_free(&drop_err);
    }
    if (hooks->release != NULL)
        hooks->release(hooks->context);
    if (listed != 0)
        goto out;
    rc = 0;
out:
    progress->finished = monotonic_seconds();
    progress->state = rc != 0 ? SCAN_FAILED : cancelled ? SCAN_CANCELLED : SCAN_DONE;
    if (rc != 0 && err != NULL)
        (void)snprintf(progress->error, sizeof progress->error, "%s", err->detail);
    maybe_report(hooks, progress, &last_report, true);
    cache_root_file_array_free(stored, stored_count);
    walk_free(&walk);
    return rc;
}

int scan_ingest(void *context, struct cache *cache, const char *content_path, struct err *err)
{
    struct scan_ingest_context *on_demand = context;
    char *host_path = NULL, *real_path = NULL;
    enum cache_store_status status;
    if (on_demand == NULL || on_demand->roots == NULL || on_demand->depth >= SCAN_INGEST_DEPTH)
        return 0;
    int found = roots_locate(on_demand->roots, content_path, &host_path, &real_path, NULL, err);
    if (found <= 0)
        return found;
    struct ingest_prepared *prepared = NULL;
    struct cache_origin origin;
    unsigned long long bytes = 0;
    json_t *answer = NULL;
    on_demand->depth++;
    int rc =
        prepare_host_file(on_demand->limits, real_path, host_path, &origin, &prepared, &bytes, err);
    if (rc == 0)
        rc = ingest_commit(cache, prepared, &origin, &answer, &status, err);
    on_demand->depth--;
    json_decref(answer);
    ingest_prepared_free(prepared);
    free(host_path);
    free(real_path);
    return rc == 0 ? 1 : -1;
}
