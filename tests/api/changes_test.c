/*
 * changes_test: GET /v1/changes against a real dsond.
 *
 *   what is recorded      ingest, replace and delete, in order, with the path,
 *                         sha256 and generation the uploads answered; an
 *                         unchanged upload and a refused one add nothing; a
 *                         bundle, a scan (and what it drops) add theirs
 *   paging                limit, next and since walk the feed; bad since,
 *                         limit and wait are 400 invalid-parameter
 *   long polls            wait parks the request until a change commits,
 *                         with the change in the answer; without a change it
 *                         answers empty at its end (--max-changes-wait cuts a
 *                         longer wait); parked polls hold no worker thread
 *                         (other requests are answered meanwhile on a
 *                         two-thread server); past --max-change-waiters 503
 *                         too-many-waiters; a write by another process
 *                         (dsond ingest) wakes them; SIGTERM answers them
 *   pruning               past --max-change-log, an old since is 410
 *                         changes-pruned with the oldest kept
 *   migration             a cache of schema 5 starts its feed with its files
 */
#define _GNU_SOURCE
#include <curl/curl.h>
#include <errno.h>
#include <fcntl.h>
#include <jansson.h>
#include <math.h>
#include <pthread.h>
#include <regex.h>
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

/* What a bundle upload is labelled as. */
static const char *const zip_type[] = {"Content-Type: application/zip", NULL};

#define DEMO_FILE "deploy/demo/DemoFigure.dsf"
#define DEMO_PATH "/data/dsond/Demo/DemoFigure.dsf"
#define DEMO_URL  "/v1/files/data/dsond/Demo/DemoFigure.dsf"

static char *demo(size_t *len)
{
    char *data = harness_read_file(DEMO_FILE, len);
    if (data == NULL)
        harness_fail(__FILE__, __LINE__, "cannot read %s", DEMO_FILE);
    return data;
}

/* A small DSON file of one figure node named `id` at content path `path`. */
static char *small_file(const char *path, const char *id)
{
    char *text = NULL;
    if (asprintf(&text,
                 "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"%s\"},"
                 "\"node_library\":[{\"id\":\"%s\",\"type\":\"figure\"}]}",
                 path, id) < 0)
        return NULL;
    return text;
}

/* PUT `text` at `url`; the answer's sha256 into `sha` (65 bytes) when not NULL. */
#define PUT_TEXT(s, url, text, status, sha) put_text_at(s, url, text, status, sha, __LINE__)
static void put_text_at(const struct api_server *s, const char *url, const char *text, long status,
                        char *sha, int line)
{
    struct api_response r;
    api_put(s, url, text, strlen(text), &r);
    if (r.status != status)
        harness_fail(__FILE__, line, "PUT %s: %s, expected %ld", url, api_describe(&r), status);
    if (sha != NULL)
        snprintf(sha, 65, "%s",
                 api_json_str(r.json, "sha256") ? api_json_str(r.json, "sha256") : "");
    api_response_free(&r);
}

/* GET /v1/changes with `query` (after the '?'); the answer (new JSON) and its status. */
static json_t *changes(const struct api_server *s, const char *query, long *status)
{
    char path[512];
    struct api_response r;
    snprintf(path, sizeof path, "/v1/changes%s%s", query[0] ? "?" : "", query);
    api_get(s, path, &r);
    *status = r.status;
    json_t *out = json_incref(r.json);
    if (r.status != 200 && r.status != 400 && r.status != 410 && r.status != 503)
        harness_fail(__FILE__, __LINE__, "GET %s: %s", path, api_describe(&r));
    api_response_free(&r);
    return out;
}

static long long latest_of(const struct api_server *s)
{
    long status;
    json_t *feed = changes(s, "", &status);
    long long latest = (long long)json_integer_value(json_object_get(feed, "latest"));
    json_decref(feed);
    return latest;
}

static const json_t *change_at(const json_t *feed, size_t i)
{
    return json_array_get(json_object_get(feed, "changes"), i);
}

static bool is_rfc3339(const char *text)
{
    regex_t re;
    regcomp(&re, "^[0-9]{4}-[0-9]{2}-[0-9]{2}T[0-9]{2}:[0-9]{2}:[0-9]{2}(\\.[0-9]+)?Z$",
            REG_EXTENDED | REG_NOSUB);
    bool ok = text != NULL && regexec(&re, text, 0, NULL, 0) == 0;
    regfree(&re);
    return ok;
}

#define CHECK_CHANGE(feed, i, seq, kind, path, sha, generation)                                    \
    check_change(feed, i, seq, kind, path, sha, generation, __LINE__)
static void check_change(const json_t *feed, size_t i, long long seq, const char *kind,
                         const char *path, const char *sha, long long generation, int line)
{
    const json_t *c = change_at(feed, i);
    if (c == NULL) {
        harness_fail(__FILE__, line, "no change %zu", i);
        return;
    }
    if (json_integer_value(json_object_get(c, "seq")) != seq ||
        strcmp(api_json_str(c, "kind") ? api_json_str(c, "kind") : "", kind) != 0 ||
        strcmp(api_json_str(c, "path") ? api_json_str(c, "path") : "", path) != 0 ||
        (sha != NULL &&
         strcmp(api_json_str(c, "sha256") ? api_json_str(c, "sha256") : "", sha) != 0) ||
        json_integer_value(json_object_get(c, "generation")) != generation ||
        !is_rfc3339(api_json_str(c, "at"))) {
        char *text = json_dumps(c, JSON_COMPACT);
        harness_fail(__FILE__, line, "change %zu is %s; expected seq %lld %s %s generation %lld", i,
                     text, seq, kind, path, generation);
        free(text);
    }
}

TEST(ingest_replace_and_delete_in_order_and_nothing_else)
{
    struct api_server s;
    if (api_server_start(&s, NULL) != 0)
        return;
    long status;
    json_t *feed = changes(&s, "", &status);
    CHECK_INT(status, 200);
    CHECK_INT(json_array_size(json_object_get(feed, "changes")), 0);
    CHECK_INT(json_integer_value(json_object_get(feed, "latest")), 0);
    CHECK_INT(json_integer_value(json_object_get(feed, "next")), 0);
    const char *cache_id = api_json_str(feed, "cache_id");
    CHECK(cache_id != NULL && strlen(cache_id) == 32);
    char id[64];
    snprintf(id, sizeof id, "%s", cache_id ? cache_id : "");
    json_decref(feed);

    char sha1[65], sha2[65];
    char *one = small_file("/data/F/One.dsf", "One"), *two = small_file("/data/F/One.dsf", "Two");
    PUT_TEXT(&s, "/v1/files/data/F/One.dsf", one, 201, sha1);
    PUT_TEXT(&s, "/v1/files/data/F/One.dsf", one, 200, NULL); /* unchanged: nothing */
    PUT_TEXT(&s, "/v1/files/data/F/One.dsf", "{\"file_version\": 1", 400, NULL); /* refused */
    PUT_TEXT(&s, "/v1/files/data/F/One.dsf", two, 200, sha2);                    /* replaced */
    struct api_response r;
    api_delete(&s, "/v1/files/data/F/One.dsf", &r);
    CHECK_INT(r.status, 200);
    api_response_free(&r);
    api_delete(&s, "/v1/files/data/F/One.dsf", &r); /* not there: nothing */
    CHECK_INT(r.status, 404);
    api_response_free(&r);

    feed = changes(&s, "since=0", &status);
    CHECK_INT(json_array_size(json_object_get(feed, "changes")), 3);
    CHECK_CHANGE(feed, 0, 1, "ingest", "/data/F/One.dsf", sha1, 1);
    CHECK_CHANGE(feed, 1, 2, "replace", "/data/F/One.dsf", sha2, 2);
    CHECK_CHANGE(feed, 2, 3, "delete", "/data/F/One.dsf", sha2, 2);
    CHECK_STR(api_json_str(change_at(feed, 0), "uri"), "/data/F/One.dsf");
    CHECK_INT(json_integer_value(json_object_get(feed, "next")), 3);
    CHECK_INT(json_integer_value(json_object_get(feed, "latest")), 3);
    CHECK_INT(json_integer_value(json_object_get(feed, "oldest")), 1);
    CHECK_STR(api_json_str(feed, "cache_id"), id);
    json_decref(feed);

    /* Paging: one at a time, next as the next since. */
    long long since = 0;
    for (int i = 0; i < 3; i++) {
        char query[64];
        snprintf(query, sizeof query, "since=%lld&limit=1", since);
        feed = changes(&s, query, &status);
        CHECK_INT(json_array_size(json_object_get(feed, "changes")), 1);
        CHECK_INT(json_integer_value(json_object_get(change_at(feed, 0), "seq")), since + 1);
        since = (long long)json_integer_value(json_object_get(feed, "next"));
        json_decref(feed);
    }
    feed = changes(&s, "since=3", &status);
    CHECK_INT(json_array_size(json_object_get(feed, "changes")), 0);
    CHECK_INT(json_integer_value(json_object_get(feed, "next")), 3);
    json_decref(feed);
    /* A since past the latest (a rebuilt cache) answers at once, empty. */
    feed = changes(&s, "since=99&wait=30", &status);
    CHECK_INT(status, 200);
    CHECK_INT(json_array_size(json_object_get(feed, "changes")), 0);
    json_decref(feed);

    /* Parameters as the other pages take them. */
    static const char *const bad[][2] = {
        {"since=-1", "since"},  {"since=%2B5", "since"}, {"since=abc", "since"},
        {"since=1.5", "since"}, {"limit=0", "limit"},    {"limit=1001", "limit"},
        {"wait=-1", "wait"},    {"wait=1.5", "wait"},    {"wait=soon", "wait"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        feed = changes(&s, bad[i][0], &status);
        CHECK_MSG(status == 400, "%s: %ld", bad[i][0], status);
        CHECK_STR(api_json_str(feed, "code"), "invalid-parameter");
        CHECK_STR(api_json_str(feed, "field"), bad[i][1]);
        json_decref(feed);
    }
    /* Survives a restart, and so does the cache id. */
    CHECK_INT(api_server_stop(&s), 0);
    if (api_server_restart(&s) == 0) {
        feed = changes(&s, "since=0", &status);
        CHECK_INT(json_array_size(json_object_get(feed, "changes")), 3);
        CHECK_STR(api_json_str(feed, "cache_id"), id);
        json_decref(feed);
    }
    free(one);
    free(two);
    api_server_cleanup(&s);
}

TEST(bundles_and_scans_record_their_changes)
{
    char root[300];
    const char *tmp = getenv("TMPDIR");
    snprintf(root, sizeof root, "%s/dsond-changes-XXXXXX", tmp != NULL && tmp[0] ? tmp : "/tmp");
    CHECK(mkdtemp(root) != NULL);
    char folder[400], file[450];
    snprintf(folder, sizeof folder, "%s/data", root);
    mkdir(folder, 0755);
    snprintf(file, sizeof file, "%s/data/Root.dsf", root);
    char *text = small_file("/data/Root.dsf", "Root");
    FILE *f = fopen(file, "w");
    fputs(text, f);
    fclose(f);
    free(text);
    const char *const args[] = {"--content-root", root, NULL};
    struct api_server s;
    if (api_server_start(&s, args) != 0)
        return;
    size_t len = 0;
    char *zip = harness_read_file("deploy/demo/DemoPackage.zip", &len);
    struct api_response r;
    api_request(&s, "POST", "/v1/bundles", zip, len, zip_type, &r);
    CHECK_MSG(r.status == 200, "%s", api_describe(&r));
    api_response_free(&r);
    free(zip);
    long status;
    json_t *feed = changes(&s, "since=0", &status);
    CHECK_INT(json_array_size(json_object_get(feed, "changes")), 4);
    CHECK_CHANGE(feed, 0, 1, "ingest", DEMO_PATH, NULL, 1);
    json_decref(feed);
    /* A scan's ingest, then the drop of the file gone from its root. */
    api_post(&s, "/v1/scan", "", 0, &r);
    api_response_free(&r);
    for (int i = 0; i < 500 && latest_of(&s) < 5; i++)
        api_sleep_ms(10);
    unlink(file);
    for (int i = 0; i < 500; i++) {
        api_get(&s, "/v1/scan", &r);
        bool done = json_is_false(json_object_get(r.json, "running"));
        api_response_free(&r);
        if (done)
            break;
        api_sleep_ms(10);
    }
    api_post(&s, "/v1/scan", "", 0, &r);
    api_response_free(&r);
    for (int i = 0; i < 500 && latest_of(&s) < 6; i++)
        api_sleep_ms(10);
    feed = changes(&s, "since=4", &status);
    CHECK_INT(json_array_size(json_object_get(feed, "changes")), 2);
    CHECK_CHANGE(feed, 0, 5, "ingest", "/data/Root.dsf", NULL, 1);
    CHECK_CHANGE(feed, 1, 6, "delete", "/data/Root.dsf", NULL, 1);
    json_decref(feed);
    api_server_cleanup(&s);
    char command[400];
    snprintf(command, sizeof command, "rm -rf '%s'", root);
    CHECK_INT(system(command), 0);
}

/* ---- long polls ---- */

struct poll_call {
    const struct api_server *server;
    char query[128];
    pthread_t thread;
    _Atomic bool done;
    long status;
    json_t *answer;
};

static void *poll_main(void *argument)
{
    struct poll_call *p = argument;
    p->answer = changes(p->server, p->query, &p->status);
    atomic_store(&p->done, true);
    return NULL;
}

static void poll_start(struct poll_call *p, const struct api_server *s, const char *query)
{
    memset(p, 0, sizeof *p);
    p->server = s;
    snprintf(p->query, sizeof p->query, "%s", query);
    atomic_init(&p->done, false);
    pthread_create(&p->thread, NULL, poll_main, p);
}

static void poll_join(struct poll_call *p)
{
    pthread_join(p->thread, NULL);
}

TEST(a_long_poll_answers_with_the_change_that_wakes_it)
{
    struct api_server s;
    if (api_server_start(&s, NULL) != 0)
        return;
    size_t len = 0;
    char *figure = demo(&len);
    char query[64];
    snprintf(query, sizeof query, "since=%lld&wait=30", latest_of(&s));
    struct poll_call p;
    poll_start(&p, &s, query);
    /* It waits: nothing has changed. */
    api_sleep_ms(300);
    CHECK_MSG(!atomic_load(&p.done), "the long poll answered before anything changed");
    struct api_response r;
    api_put(&s, DEMO_URL, figure, len, &r);
    CHECK_INT(r.status, 201);
    api_response_free(&r);
    poll_join(&p);
    CHECK_INT(p.status, 200);
    CHECK_INT(json_array_size(json_object_get(p.answer, "changes")), 1);
    CHECK_CHANGE(p.answer, 0, 1, "ingest", DEMO_PATH, NULL, 1);
    json_decref(p.answer);
    /* Without a change it ends empty, at the end of its wait. */
    poll_start(&p, &s, "since=1&wait=1");
    poll_join(&p);
    CHECK_INT(p.status, 200);
    CHECK_INT(json_array_size(json_object_get(p.answer, "changes")), 0);
    CHECK_INT(json_integer_value(json_object_get(p.answer, "next")), 1);
    json_decref(p.answer);
    free(figure);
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

/* /metrics tells an operator how many long polls wait and where the feed is. */
TEST(waiters_and_the_feed_position_are_in_metrics)
{
    struct api_server s;
    if (api_server_start(&s, NULL) != 0)
        return;
    CHECK(metric(&s, "dsond_changes_latest_seq") == 0);
    CHECK(metric(&s, "dsond_changes_waiters") == 0);
    CHECK(metric(&s, "dsond_snapshots_in_progress") == 0);
    size_t len = 0;
    char *figure = demo(&len);
    struct api_response r;
    api_put(&s, DEMO_URL, figure, len, &r);
    CHECK_INT(r.status, 201);
    api_response_free(&r);
    CHECK(metric(&s, "dsond_changes_latest_seq") == 1);
    enum { POLLS = 3 };
    struct poll_call polls[POLLS];
    for (int i = 0; i < POLLS; i++)
        poll_start(&polls[i], &s, "since=1&wait=30");
    /* Parked within moments; counted while they wait (bounded: they never
     * answer before a change, so a gauge that stays 0 fails here). */
    double waiters = 0;
    for (int i = 0; i < 200 && waiters != POLLS; i++) {
        waiters = metric(&s, "dsond_changes_waiters");
        if (waiters != POLLS)
            api_sleep_ms(25);
    }
    CHECK_MSG(waiters == POLLS, "dsond_changes_waiters %g with %d polls parked", waiters, POLLS);
    for (int i = 0; i < POLLS; i++)
        CHECK(!atomic_load(&polls[i].done));
    char *other = small_file("/data/Other.dsf", "Other");
    PUT_TEXT(&s, "/v1/files/data/Other.dsf", other, 201, NULL);
    free(other);
    for (int i = 0; i < POLLS; i++) {
        poll_join(&polls[i]);
        CHECK_INT(polls[i].status, 200);
        json_decref(polls[i].answer);
    }
    /* A slot is given back when its request ends, a moment after its
     * answer left: bounded, a gauge that stays up fails here. */
    for (int i = 0; i < 100 && waiters != 0; i++) {
        waiters = metric(&s, "dsond_changes_waiters");
        if (waiters != 0)
            api_sleep_ms(20);
    }
    CHECK_MSG(waiters == 0, "dsond_changes_waiters %g once every poll was answered", waiters);
    CHECK(metric(&s, "dsond_changes_latest_seq") == 2);
    free(figure);
    api_server_cleanup(&s);
}

TEST(max_changes_wait_cuts_a_longer_wait)
{
    static const char *const args[] = {"--max-changes-wait", "1", NULL};
    struct api_server s;
    if (api_server_start(&s, args) != 0)
        return;
    /* The client's own timeout is 30 s: an hour's wait must be cut. */
    long status;
    json_t *feed = changes(&s, "since=0&wait=3600", &status);
    CHECK_INT(status, 200);
    CHECK_INT(json_array_size(json_object_get(feed, "changes")), 0);
    json_decref(feed);
    api_server_cleanup(&s);
}

/*
 * libmicrohttpd's worker threads each serve many connections; a handler
 * that slept in a long poll would hold its thread and every connection on
 * it. Parked polls are suspended connections instead: with two threads and
 * eight polls waiting, probes, reads and writes are answered meanwhile.
 */
TEST(parked_long_polls_hold_no_worker_thread)
{
    struct api_server s;
    if (api_server_start(&s, NULL) != 0) /* --threads 2 */
        return;
    enum { POLLS = 8 };
    struct poll_call polls[POLLS];
    for (int i = 0; i < POLLS; i++)
        poll_start(&polls[i], &s, "since=0&wait=30");
    api_sleep_ms(300);
    struct api_response r;
    for (int i = 0; i < 5; i++) {
        api_get(&s, "/healthz", &r);
        CHECK_INT(r.status, 200);
        api_response_free(&r);
        api_get(&s, "/v1/files", &r);
        CHECK_INT(r.status, 200);
        api_response_free(&r);
    }
    int waiting = 0;
    for (int i = 0; i < POLLS; i++)
        waiting += !atomic_load(&polls[i].done);
    CHECK_INT(waiting, POLLS);
    size_t len = 0;
    char *figure = demo(&len);
    api_put(&s, DEMO_URL, figure, len, &r);
    CHECK_INT(r.status, 201);
    api_response_free(&r);
    for (int i = 0; i < POLLS; i++) {
        poll_join(&polls[i]);
        CHECK_INT(polls[i].status, 200);
        CHECK_INT(json_array_size(json_object_get(polls[i].answer, "changes")), 1);
        json_decref(polls[i].answer);
    }
    /* A transform query too, while polls wait again. */
    for (int i = 0; i < POLLS; i++)
        poll_start(&polls[i], &s, "since=1&wait=30");
    api_sleep_ms(200);
    api_post_text(&s, "/v1/transforms", "{\"nodes\": [\"" DEMO_PATH "#l_hand\"], \"channels\": {}}",
                  &r);
    CHECK_MSG(r.status == 200, "%s", api_describe(&r));
    api_response_free(&r);
    api_delete(&s, DEMO_URL, &r);
    api_response_free(&r);
    for (int i = 0; i < POLLS; i++) {
        poll_join(&polls[i]);
        CHECK_CHANGE(polls[i].answer, 0, 2, "delete", DEMO_PATH, NULL, 1);
        json_decref(polls[i].answer);
    }
    free(figure);
    api_server_cleanup(&s);
}

TEST(past_max_change_waiters_is_503_too_many_waiters)
{
    static const char *const args[] = {"--max-change-waiters", "2", NULL};
    struct api_server s;
    if (api_server_start(&s, args) != 0)
        return;
    struct poll_call a, b;
    poll_start(&a, &s, "since=0&wait=30");
    poll_start(&b, &s, "since=0&wait=30");
    api_sleep_ms(300);
    struct api_response r;
    api_get(&s, "/v1/changes?since=0&wait=30", &r);
    CHECK_INT(r.status, 503);
    CHECK_STR(api_json_str(r.json, "code"), "too-many-waiters");
    char retry[16] = "";
    CHECK(api_response_header(&r, "Retry-After", retry, sizeof retry) && strcmp(retry, "1") == 0);
    api_response_free(&r);
    /* A poll that does not wait needs no slot. */
    api_get(&s, "/v1/changes?since=0", &r);
    CHECK_INT(r.status, 200);
    api_response_free(&r);
    char *text = small_file("/data/W.dsf", "W");
    PUT_TEXT(&s, "/v1/files/data/W.dsf", text, 201, NULL);
    poll_join(&a);
    poll_join(&b);
    json_decref(a.answer);
    json_decref(b.answer);
    /* The slots are given back. */
    struct poll_call c;
    poll_start(&c, &s, "since=1&wait=1");
    poll_join(&c);
    CHECK_INT(c.status, 200);
    json_decref(c.answer);
    free(text);
    api_server_cleanup(&s);
}

TEST(a_write_by_another_process_wakes_long_polls)
{
    struct api_server s;
    if (api_server_start(&s, NULL) != 0)
        return;
    struct poll_call p;
    poll_start(&p, &s, "since=0&wait=30");
    api_sleep_ms(300);
    /* dsond ingest into the served cache, as a batch job would. */
    char command[1200];
    snprintf(command, sizeof command,
             "'%s' ingest --db '%s' --as /data/dsond/Demo/DemoFigure.dsf "
             "'%s' > /dev/null",
             api_dsond_bin(), s.db, DEMO_FILE);
    CHECK_INT(system(command), 0);
    poll_join(&p);
    CHECK_INT(p.status, 200);
    CHECK_INT(json_array_size(json_object_get(p.answer, "changes")), 1);
    CHECK_CHANGE(p.answer, 0, 1, "ingest", DEMO_PATH, NULL, 1);
    json_decref(p.answer);
    api_server_cleanup(&s);
}

TEST(sigterm_answers_parked_long_polls_and_exits_0)
{
    struct api_server s;
    if (api_server_start(&s, NULL) != 0)
        return;
    struct poll_call p;
    poll_start(&p, &s, "since=0&wait=30");
    api_sleep_ms(300);
    CHECK_INT(api_server_stop(&s), 0); /* within its 15 s, so not after the 30 s wait */
    poll_join(&p);
    CHECK_INT(p.status, 200);
    CHECK_INT(json_array_size(json_object_get(p.answer, "changes")), 0);
    json_decref(p.answer);
    api_server_cleanup(&s);
}

TEST(past_max_change_log_an_old_since_is_410_changes_pruned)
{
    static const char *const args[] = {"--max-change-log", "3", NULL};
    struct api_server s;
    if (api_server_start(&s, args) != 0)
        return;
    for (int i = 0; i < 5; i++) {
        char url[64], path[64], id[16];
        snprintf(url, sizeof url, "/v1/files/data/P%d.dsf", i);
        snprintf(path, sizeof path, "/data/P%d.dsf", i);
        snprintf(id, sizeof id, "P%d", i);
        char *text = small_file(path, id);
        PUT_TEXT(&s, url, text, 201, NULL);
        free(text);
    }
    long status;
    json_t *feed = changes(&s, "since=0", &status);
    CHECK_INT(status, 410);
    CHECK_STR(api_json_str(feed, "code"), "changes-pruned");
    CHECK_STR(api_json_str(feed, "field"), "since");
    CHECK_INT(json_integer_value(json_object_get(feed, "oldest")), 3);
    CHECK_INT(json_integer_value(json_object_get(feed, "latest")), 5);
    json_decref(feed);
    feed = changes(&s, "since=2", &status);
    CHECK_INT(status, 200);
    CHECK_INT(json_array_size(json_object_get(feed, "changes")), 3);
    CHECK_INT(json_integer_value(json_object_get(change_at(feed, 0), "seq")), 3);
    json_decref(feed);
    api_server_cleanup(&s);
}

/* A cache written by a dsond before the feed (schema 6; what versions 7 to
 * 9 added is taken away again): its files are the feed's first changes, so
 * a follower starting from 0 misses none. */
TEST(a_cache_from_before_the_feed_starts_it_with_its_files)
{
    struct api_server s;
    if (api_server_start(&s, NULL) != 0)
        return;
    size_t len = 0;
    char *figure = demo(&len);
    struct api_response r;
    api_put(&s, DEMO_URL, figure, len, &r);
    api_response_free(&r);
    char *other = small_file("/data/Other.dsf", "Other");
    PUT_TEXT(&s, "/v1/files/data/Other.dsf", other, 201, NULL);
    CHECK_INT(api_server_stop(&s), 0);
    sqlite3 *db = NULL;
    CHECK(sqlite3_open(s.db, &db) == SQLITE_OK);
    CHECK(sqlite3_exec(db,
                       "DROP TABLE changes; DROP TABLE cache_meta; "
                       "DELETE FROM sqlite_sequence WHERE name = 'changes'; "
                       "ALTER TABLE nodes DROP COLUMN channel_texts; "
                       "PRAGMA user_version = 6;",
                       NULL, NULL, NULL) == SQLITE_OK);
    sqlite3_close(db);
    if (api_server_restart(&s) == 0) {
        long status;
        json_t *feed = changes(&s, "since=0", &status);
        CHECK_INT(json_array_size(json_object_get(feed, "changes")), 2);
        CHECK_CHANGE(feed, 0, 1, "ingest", DEMO_PATH, NULL, 1);
        CHECK_CHANGE(feed, 1, 2, "ingest", "/data/Other.dsf", NULL, 1);
        CHECK(api_json_str(feed, "cache_id") != NULL);
        json_decref(feed);
        /* And it goes on from there. */
        api_delete(&s, "/v1/files/data/Other.dsf", &r);
        api_response_free(&r);
        feed = changes(&s, "since=2", &status);
        CHECK_CHANGE(feed, 0, 3, "delete", "/data/Other.dsf", NULL, 1);
        json_decref(feed);
    }
    free(other);
    free(figure);
    api_server_cleanup(&s);
}

int main(int argc, char **argv)
{
    curl_global_init(CURL_GLOBAL_DEFAULT);
    return harness_main(argc, argv, "changes");
}
