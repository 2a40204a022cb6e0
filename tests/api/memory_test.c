/*
 * memory_test: what one document may cost a real dsond in memory (issue 10,
 * finding 4). The inflated-bytes limit bounds an upload's text, not the tree
 * jansson builds from it: a 58 KB gzip body of `[],` twenty million times
 * once took 2.7 GB of RSS (4.8 GB for the 99 KB one), and under a
 * memory limit the failed parse was answered 400 invalid-json at byte 0.
 *
 *   a_million_empty_arrays_are_413_at_the_values_limit
 *                                 the body at a million arrays, under
 *                                 --max-json-values 1000000: 413 with the
 *                                 offset, low VmHWM, /healthz; one value more
 *                                 of limit and it is parsed (and is not DSON)
 *   twenty_million_arrays_are_refused_under_the_default_limit
 *                                 the same shape past the default limit:
 *                                 refused before jansson, VmHWM under 200 MB
 *   parse_memory_past_the_limit_is_413
 *                                 cheap values, costly tree (empty objects):
 *                                 --max-parse-bytes answers 413 parse-too-large
 *   out_of_memory_is_reported_as_such_and_the_daemon_stays_up
 *                                 a daemon under RLIMIT_AS: 500 out-of-memory,
 *                                 then /healthz and an ingest still work
 *   real_files_all_ingest_under_the_default_limits
 *                                 every DSON file of tests/data/realdata
 *
 * Memory is read from /proc/PID/status (VmHWM: the daemon's peak RSS).
 */
#define _GNU_SOURCE
#include <dirent.h>
#include <jansson.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>

#include "../unit/harness.h"
#include "api_client.h"

/* The daemon's peak RSS after each hostile body must stay under this; under
 * AddressSanitizer, which keeps up to 256 MB of freed blocks in quarantine
 * (the inflated text's buffers among them) and shadows what it maps, under
 * the second. Both are far below the gigabytes of the trees refused. */
#define HWM_BOUND_KB      (200L * 1024)
#define HWM_BOUND_ASAN_KB (512L * 1024)
/* LIMIT_DEFAULT_JSON_VALUES, as the daemon's defaults have it. */
#define DEFAULT_VALUES 16000000L

/* `head`, then `item` with a comma `count` times, then `last` and `tail`:
 * "[" + "[],"*n + "[]]" and its kin. New NUL-terminated text. */
static char *repeat(const char *head, const char *item, size_t count, const char *last,
                    const char *tail, size_t *len)
{
    size_t h = strlen(head), i = strlen(item), l = strlen(last), t = strlen(tail);
    size_t total = h + (i + 1) * count + l + t;
    char *text = malloc(total + 1);
    if (text == NULL)
        return NULL;
    char *p = text;
    memcpy(p, head, h);
    p += h;
    for (size_t k = 0; k < count; k++) {
        memcpy(p, item, i);
        p[i] = ',';
        p += i + 1;
    }
    memcpy(p, last, l);
    p += l;
    memcpy(p, tail, t);
    p += t;
    *p = '\0';
    *len = total;
    return text;
}

/* The same, gzipped (the way the issue sent it). */
static unsigned char *repeat_gz(const char *item, size_t count, size_t *len)
{
    size_t text_len = 0;
    char *text = repeat("[", item, count, item, "]", &text_len);
    unsigned char *gz = text != NULL ? api_deflate(text, text_len, 31, len) : NULL;
    free(text);
    return gz;
}

static long long problem_int(const struct api_response *r, const char *key)
{
    json_t *v = json_object_get(r->json, key);
    return json_is_integer(v) ? (long long)json_integer_value(v) : -1;
}

/* The daemon answers and holds nothing it should not. */
static void check_alive_and_empty(const struct api_server *s)
{
    struct api_response r;
    api_get(s, "/healthz", &r);
    CHECK_MSG(r.status == 200, "/healthz after the body: %s", api_describe(&r));
    api_response_free(&r);
    api_get(s, "/v1/files", &r);
    CHECK_MSG(r.status == 200 && json_array_size(json_object_get(r.json, "files")) == 0,
              "files after a refused body: %s", api_describe(&r));
    api_response_free(&r);
}

static void check_hwm(const struct api_server *s, const char *what)
{
    long hwm = api_proc_status_kb(s->pid, "VmHWM");
    long bound = api_runs_under_asan(s->pid) ? HWM_BOUND_ASAN_KB : HWM_BOUND_KB;
    printf("# %s: dsond VmHWM %ld kB\n", what, hwm);
    CHECK_MSG(hwm > 0 && hwm < bound, "%s: dsond VmHWM %ld kB, the bound is %ld kB", what, hwm,
              bound);
}

static void put_demo_figure(const struct api_server *s)
{
    size_t len = 0;
    char *figure = harness_read_file("deploy/demo/DemoFigure.dsf", &len);
    CHECK_MSG(figure != NULL, "cannot read deploy/demo/DemoFigure.dsf");
    if (figure == NULL)
        return;
    struct api_response r;
    api_put(s, "/v1/files/data/dsond/Demo/DemoFigure.dsf", figure, len, &r);
    CHECK_MSG(r.status == 201, "the demo figure after the refusal: %s", api_describe(&r));
    api_response_free(&r);
    free(figure);
}

TEST(a_million_empty_arrays_are_413_at_the_values_limit)
{
    /* "[" then "[]," a million times then "[]]": 1,000,002 values (the
     * outer array and 1,000,001 inner ones). Under a limit of a million,
     * value 1,000,001 is the millionth inner array, at byte 1 + 3 * 999,999. */
    static const char *const args[] = {"--max-json-values", "1000000", NULL};
    struct api_server s;
    if (!api_start(&s, args))
        return;
    size_t gz_len = 0;
    unsigned char *gz = repeat_gz("[]", 1000000, &gz_len);
    CHECK(gz != NULL);
    struct api_response r;
    api_put(&s, "/v1/files/data/hostile/arrays.dsf", gz, gz_len, &r);
    CHECK_PROBLEM(r, 413, "too-many-json-values");
    CHECK_INT(problem_int(&r, "offset"), 2999998);
    CHECK_INT(problem_int(&r, "limit_values"), 1000000);
    const char *detail = api_json_str(r.json, "detail");
    CHECK_MSG(detail != NULL && strstr(detail, "--max-json-values") != NULL &&
                  strstr(detail, "1000000") != NULL && strstr(detail, "byte 2999998") != NULL,
              "the detail names neither the limit nor the byte: %s", r.body);
    api_response_free(&r);
    api_post(&s, "/v1/files", gz, gz_len, &r);
    CHECK_PROBLEM(r, 413, "too-many-json-values");
    api_response_free(&r);

    /* Transform requests are counted the same way (plain text here, so the
     * offset is a body byte too). */
    size_t text_len = 0;
    char *text = repeat("[", "[]", 1000000, "[]", "]", &text_len);
    api_post(&s, "/v1/transforms", text, text_len, &r);
    CHECK_PROBLEM(r, 413, "too-many-json-values");
    CHECK_INT(problem_int(&r, "offset"), 2999998);
    api_response_free(&r);
    check_hwm(&s, "a million arrays");
    check_alive_and_empty(&s);
    api_server_cleanup(&s);

    /* With room for exactly those values it parses, and is refused for what
     * it is: not a DSON document. */
    static const char *const exact[] = {"--max-json-values", "1000002", NULL};
    if (api_start(&s, exact)) {
        api_put(&s, "/v1/files/data/hostile/arrays.dsf", gz, gz_len, &r);
        CHECK_PROBLEM(r, 422, "not-dson");
        api_response_free(&r);
        api_server_cleanup(&s);
    }
    free(text);
    free(gz);
}

TEST(twenty_million_arrays_are_refused_under_the_default_limit)
{
    /* 58 KB of gzip, 60 MB of text: before the values limit this took the
     * daemon to 2.7 GB of RSS for 17 s. Now the flat scan stops at value
     * 16,000,001 (inner array 16,000,000, at byte 1 + 3 * 15,999,999) and
     * jansson never runs. */
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    size_t gz_len = 0;
    unsigned char *gz = repeat_gz("[]", 20000000, &gz_len);
    CHECK(gz != NULL && gz_len < 100 * 1024);
    struct api_response r;
    api_put(&s, "/v1/files/data/hostile/arrays.dsf", gz, gz_len, &r);
    CHECK_PROBLEM(r, 413, "too-many-json-values");
    CHECK_INT(problem_int(&r, "offset"), 1 + 3 * (DEFAULT_VALUES - 1));
    CHECK_INT(problem_int(&r, "limit_values"), DEFAULT_VALUES);
    api_response_free(&r);
    check_hwm(&s, "twenty million arrays");
    check_alive_and_empty(&s);
    put_demo_figure(&s);
    free(gz);
    api_server_cleanup(&s);
}

TEST(parse_memory_past_the_limit_is_413)
{
    /* A million empty objects are few values but about 240 MB of jansson
     * tree: past 64 MiB of parse memory, 413 naming that limit. */
    static const char *const args[] = {"--max-parse-bytes", "64M", NULL};
    struct api_server s;
    if (!api_start(&s, args))
        return;
    size_t gz_len = 0;
    unsigned char *gz = repeat_gz("{}", 1000000, &gz_len);
    struct api_response r;
    api_put(&s, "/v1/files/data/hostile/objects.dsf", gz, gz_len, &r);
    CHECK_PROBLEM(r, 413, "parse-too-large");
    CHECK_INT(problem_int(&r, "limit_bytes"), 64LL << 20);
    const char *detail = api_json_str(r.json, "detail");
    CHECK_MSG(detail != NULL && strstr(detail, "--max-parse-bytes") != NULL &&
                  strstr(detail, "67108864") != NULL,
              "the detail does not name the limit: %s", r.body);
    api_response_free(&r);
    check_hwm(&s, "a million objects under 64M");
    check_alive_and_empty(&s);
    /* A real figure is well inside it. */
    put_demo_figure(&s);
    free(gz);
    api_server_cleanup(&s);
}

TEST(out_of_memory_is_reported_as_such_and_the_daemon_stays_up)
{
    /* Six million empty objects are well under the values limit and need
     * about 1.4 GB of tree: malloc fails once the daemon has used the 384 MB
     * of address space it is given here above what it has, before the
     * default 1 GiB of --max-parse-bytes is reached. Before, the failed
     * allocation came back as 400 invalid-json at byte 0. */
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    if (api_runs_under_asan(s.pid)) {
        printf("# skipped under AddressSanitizer (no RLIMIT_AS)\n");
        api_server_cleanup(&s);
        return;
    }
    long size_kb = api_proc_status_kb(s.pid, "VmSize");
    struct rlimit cap = {(rlim_t)(size_kb + 384L * 1024) * 1024,
                         (rlim_t)(size_kb + 384L * 1024) * 1024};
    CHECK_MSG(size_kb > 0 && prlimit(s.pid, RLIMIT_AS, &cap, NULL) == 0,
              "cannot limit the daemon's address space");
    size_t gz_len = 0;
    unsigned char *gz = repeat_gz("{}", 6000000, &gz_len);
    struct api_response r;
    api_put(&s, "/v1/files/data/hostile/objects.dsf", gz, gz_len, &r);
    CHECK_PROBLEM(r, 500, "out-of-memory");
    api_response_free(&r);
    check_alive_and_empty(&s);
    put_demo_figure(&s);
    free(gz);
    api_server_cleanup(&s);
}

/* ---- every real file ---- */

struct real_files {
    char paths[64][512]; /* relative to the realdata directory */
    size_t count;
};

static bool is_dson_name(const char *name)
{
    size_t len = strlen(name);
    return len > 4 && (strcmp(name + len - 4, ".duf") == 0 || strcmp(name + len - 4, ".dsf") == 0);
}

static void collect(const char *root, const char *relative, struct real_files *out)
{
    char dir_path[1024];
    snprintf(dir_path, sizeof dir_path, "%s%s%s", root, relative[0] ? "/" : "", relative);
    DIR *dir = opendir(dir_path);
    if (dir == NULL)
        return;
    struct dirent *e;
    while ((e = readdir(dir)) != NULL) {
        if (e->d_name[0] == '.')
            continue;
        char rel[512], full[1536];
        snprintf(rel, sizeof rel, "%s%s%s", relative, relative[0] ? "/" : "", e->d_name);
        snprintf(full, sizeof full, "%s/%s", root, rel);
        struct stat info;
        if (stat(full, &info) != 0)
            continue;
        if (S_ISDIR(info.st_mode))
            collect(root, rel, out);
        else if (is_dson_name(e->d_name) && out->count < 64)
            snprintf(out->paths[out->count++], sizeof out->paths[0], "%s", rel);
    }
    closedir(dir);
}

/* "/v1/files/realdata/" and the relative path, each segment percent-encoded. */
static void file_url(const char *relative, char *url, size_t size)
{
    size_t n = (size_t)snprintf(url, size, "/v1/files/realdata");
    char copy[512], *save = NULL;
    snprintf(copy, sizeof copy, "%s", relative);
    for (char *part = strtok_r(copy, "/", &save); part != NULL && n < size;
         part = strtok_r(NULL, "/", &save)) {
        char *escaped = api_escape(part);
        n += (size_t)snprintf(url + n, size - n, "/%s", escaped != NULL ? escaped : part);
        free(escaped);
    }
}

TEST(real_files_all_ingest_under_the_default_limits)
{
    struct real_files *files = calloc(1, sizeof *files);
    if (files == NULL)
        return;
    collect(harness_realdata_dir(), "", files);
    CHECK_MSG(files->count >= 28, "%zu DSON files under %s (set DSOND_REALDATA?)", files->count,
              harness_realdata_dir());
    struct api_server s;
    if (!api_start(&s, NULL)) {
        free(files);
        return;
    }
    for (size_t i = 0; i < files->count; i++) {
        char full[1536], url[2048];
        snprintf(full, sizeof full, "%s/%s", harness_realdata_dir(), files->paths[i]);
        size_t len = 0;
        char *bytes = harness_read_file(full, &len);
        CHECK_MSG(bytes != NULL, "cannot read %s", full);
        if (bytes == NULL)
            continue;
        file_url(files->paths[i], url, sizeof url);
        struct api_response r;
        api_put(&s, url, bytes, len, &r);
        CHECK_MSG(r.status == 201, "%s: %s", files->paths[i], api_describe(&r));
        api_response_free(&r);
        free(bytes);
    }
    printf("# %zu real files ingested\n", files->count);
    api_server_cleanup(&s);
    free(files);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "memory");
}
