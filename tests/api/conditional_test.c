/*
 * conditional_test: dsond as a content store's backend, against a real
 * server. Writes answer Location (201) and the stored file's tag (ETag: its
 * sha256); If-Match and If-None-Match make PUT and DELETE conditional (412
 * precondition-failed, nothing changed), decided against what the writer
 * sees, so that of concurrent conditional writes exactly one wins, also
 * against a write by another process on the same cache file.
 */
#define _GNU_SOURCE
#include <jansson.h>
#include <pthread.h>
#include <sqlite3.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>

#include "../unit/harness.h"
#include "api_client.h"
#include "sha256.h"

#define DEMO_FILE "deploy/demo/DemoFigure.dsf"
#define DEMO_URL  "/v1/files/data/dsond/Demo/DemoFigure.dsf"
#define HAT_URL   "/v1/files/data/dsond/Demo/Hat.dsf"

#define CHECK_CODE(r, expected)                                                                    \
    CHECK_MSG((r).json != NULL && api_json_str((r).json, "code") != NULL &&                        \
                  strcmp(api_json_str((r).json, "code"), (expected)) == 0,                         \
              "%s: expected code %s, got %s", #r, (expected), api_describe(&(r)))

/* A one-node prop; `label` makes versions with other bytes. */
static char *hat(const char *label)
{
    char *text = NULL;
    if (asprintf(&text,
                 "{\"file_version\": \"0.6.0.0\", \"asset_info\": {\"id\": "
                 "\"/data/dsond/Demo/Hat.dsf\", \"type\": \"prop\"}, \"node_library\": [{\"id\": "
                 "\"hat\", \"name\": \"hat\", \"type\": \"prop\", \"label\": \"%s\"}]}",
                 label) < 0)
        return NULL;
    return text;
}

static void quoted_sha(const char *text, char out[70])
{
    char hex[65];
    sha256_hex(text, strlen(text), hex);
    snprintf(out, 70, "\"%s\"", hex);
}

static void header_of(const struct api_response *r, const char *name, char *out, size_t size)
{
    if (!api_response_header(r, name, out, size))
        snprintf(out, size, "(none)");
}

/* PUT `body` at `url` with one optional header line. */
static void put(const struct api_server *server, const char *url, const char *body,
                const char *header, struct api_response *out)
{
    const char *headers[] = {header, NULL};
    api_request(server, "PUT", url, body, strlen(body), headers, out);
}

static void delete_with(const struct api_server *server, const char *url, const char *header,
                        struct api_response *out)
{
    const char *headers[] = {header, NULL};
    api_request(server, "DELETE", url, NULL, 0, headers, out);
}

/* The stored sha256 of the file at `url`, into `out` ("" when there is none). */
static void stored_sha(const struct api_server *server, const char *url, char out[65])
{
    struct api_response r;
    api_get(server, url, &r);
    const char *sha = r.status == 200 ? api_json_str(r.json, "sha256") : NULL;
    snprintf(out, 65, "%s", sha != NULL ? sha : "");
    api_response_free(&r);
}

TEST(writes_answer_location_and_the_stored_tag)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    char *v1 = hat("one"), tag[70], value[300];
    quoted_sha(v1, tag);
    struct api_response r;
    put(&s, HAT_URL, v1, NULL, &r);
    CHECK_STATUS(r, 201);
    header_of(&r, "Location", value, sizeof value);
    CHECK_STR(value, HAT_URL);
    header_of(&r, "ETag", value, sizeof value);
    CHECK_STR(value, tag);
    api_response_free(&r);
    /* The same bytes again: 200 unchanged, the same tag, nothing created. */
    put(&s, HAT_URL, v1, NULL, &r);
    CHECK_STATUS(r, 200);
    CHECK(!api_response_header(&r, "Location", value, sizeof value));
    header_of(&r, "ETag", value, sizeof value);
    CHECK_STR(value, tag);
    api_response_free(&r);
    /* A path that needs encoding comes back encoded, and can be fetched. */
    static const char odd[] = "/v1/files/data/dsond/Demo/Copy%20of%20%231%25%3F.dsf";
    put(&s, odd, v1, NULL, &r);
    CHECK_STATUS(r, 201);
    header_of(&r, "Location", value, sizeof value);
    CHECK_STR(value, odd);
    api_response_free(&r);
    api_get(&s, value, &r);
    CHECK_STATUS(r, 200);
    CHECK_STR(api_json_str(r.json, "path"), "/data/dsond/Demo/Copy of #1%?.dsf");
    api_response_free(&r);
    /* POST takes the path from asset_info.id: Location says where it went. */
    size_t len = 0;
    char *figure = harness_read_file(DEMO_FILE, &len);
    api_post(&s, "/v1/files", figure, len, &r);
    CHECK_STATUS(r, 201);
    header_of(&r, "Location", value, sizeof value);
    CHECK_STR(value, DEMO_URL);
    char hex[65], expected[70];
    sha256_hex(figure, len, hex);
    snprintf(expected, sizeof expected, "\"%s\"", hex);
    header_of(&r, "ETag", value, sizeof value);
    CHECK_STR(value, expected);
    api_response_free(&r);
    /* Replaced: 200, the new tag, no Location. */
    char *v2 = hat("two");
    quoted_sha(v2, tag);
    put(&s, HAT_URL, v2, NULL, &r);
    CHECK_STATUS(r, 200);
    CHECK_STR(api_json_str(r.json, "status"), "replaced");
    header_of(&r, "ETag", value, sizeof value);
    CHECK_STR(value, tag);
    CHECK(!api_response_header(&r, "Location", value, sizeof value));
    api_response_free(&r);
    free(figure);
    free(v1);
    free(v2);
    api_server_cleanup(&s);
}

TEST(if_match_guards_put_and_delete)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    char *v1 = hat("one"), *v2 = hat("two"), *v3 = hat("three");
    char tag1[70], tag2[70], line[300], sha[65];
    quoted_sha(v1, tag1);
    quoted_sha(v2, tag2);
    struct api_response r;
    /* If-Match on a file that is not there: nothing to match, nothing made. */
    put(&s, HAT_URL, v1, "If-Match: *", &r);
    CHECK_STATUS(r, 412);
    CHECK_CODE(r, "precondition-failed");
    CHECK_STR(api_json_str(r.json, "field"), "If-Match");
    CHECK(json_is_null(json_object_get(r.json, "sha256")));
    api_response_free(&r);
    stored_sha(&s, HAT_URL, sha);
    CHECK_STR(sha, "");
    put(&s, HAT_URL, v1, NULL, &r);
    CHECK_STATUS(r, 201);
    api_response_free(&r);
    /* A stale tag: 412 naming the stored version, which stays. */
    for (int i = 0; i < 3; i++) {
        if (i == 0)
            snprintf(line, sizeof line, "If-Match: \"0000\"");
        else if (i == 1) /* weak tags never match If-Match */
            snprintf(line, sizeof line, "If-Match: W/%s", tag1);
        else /* a quote left open ends the list */
            snprintf(line, sizeof line, "If-Match: %.65s", tag1);
        put(&s, HAT_URL, v2, line, &r);
        CHECK_MSG(r.status == 412, "PUT with %s: %s", line, api_describe(&r));
        CHECK_CODE(r, "precondition-failed");
        char expected[65];
        snprintf(expected, sizeof expected, "%.64s", tag1 + 1);
        CHECK_STR(api_json_str(r.json, "sha256"), expected);
        api_response_free(&r);
    }
    stored_sha(&s, HAT_URL, sha);
    CHECK_MSG(strncmp(sha, tag1 + 1, 64) == 0, "a refused PUT replaced the file");
    /* The current tag, alone or in a list, unquoted too: the write goes through. */
    snprintf(line, sizeof line, "If-Match: \"other\", %s", tag1);
    put(&s, HAT_URL, v2, line, &r);
    CHECK_STATUS(r, 200);
    CHECK_STR(api_json_str(r.json, "status"), "replaced");
    api_response_free(&r);
    snprintf(line, sizeof line, "If-Match: %.64s", tag2 + 1);
    put(&s, HAT_URL, v3, line, &r);
    CHECK_STATUS(r, 200);
    api_response_free(&r);
    /* The ETag of GET /v1/files/{path} names the file as well, in any coding. */
    api_get(&s, HAT_URL, &r);
    char meta[200];
    header_of(&r, "ETag", meta, sizeof meta);
    api_response_free(&r);
    snprintf(line, sizeof line, "If-Match: %.*s-gzip\"", (int)strlen(meta) - 1, meta);
    put(&s, HAT_URL, v1, line, &r);
    CHECK_MSG(r.status == 200, "PUT with the metadata tag in gzip (%s): %s", line,
              api_describe(&r));
    api_response_free(&r);
    snprintf(line, sizeof line, "If-Match: %s", meta);
    put(&s, HAT_URL, v2, line, &r);
    CHECK_MSG(r.status == 412, "PUT with the metadata tag of a replaced version: %s",
              api_describe(&r));
    api_response_free(&r);
    /* DELETE: the same rules. */
    delete_with(&s, HAT_URL, "If-Match: \"0000\"", &r);
    CHECK_STATUS(r, 412);
    api_response_free(&r);
    stored_sha(&s, HAT_URL, sha);
    CHECK_MSG(strncmp(sha, tag1 + 1, 64) == 0, "a refused DELETE deleted the file");
    snprintf(line, sizeof line, "If-Match: %s", tag1);
    delete_with(&s, HAT_URL, line, &r);
    CHECK_STATUS(r, 200);
    api_response_free(&r);
    delete_with(&s, HAT_URL, "If-Match: *", &r);
    CHECK_STATUS(r, 412);
    api_response_free(&r);
    delete_with(&s, HAT_URL, NULL, &r);
    CHECK_STATUS(r, 404);
    api_response_free(&r);
    free(v1);
    free(v2);
    free(v3);
    api_server_cleanup(&s);
}

TEST(if_none_match_makes_create_only_writes)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    char *v1 = hat("one"), *v2 = hat("two"), tag1[70], line[300];
    quoted_sha(v1, tag1);
    struct api_response r;
    put(&s, HAT_URL, v1, "If-None-Match: *", &r);
    CHECK_STATUS(r, 201);
    api_response_free(&r);
    /* Not again, not even with the same bytes (no "unchanged" shortcut). */
    put(&s, HAT_URL, v1, "If-None-Match: *", &r);
    CHECK_STATUS(r, 412);
    CHECK_CODE(r, "precondition-failed");
    CHECK_STR(api_json_str(r.json, "field"), "If-None-Match");
    api_response_free(&r);
    put(&s, HAT_URL, v2, "If-None-Match: *", &r);
    CHECK_STATUS(r, 412);
    api_response_free(&r);
    /* A list: refused when it names the stored version (weakly). */
    snprintf(line, sizeof line, "If-None-Match: W/%s", tag1);
    put(&s, HAT_URL, v2, line, &r);
    CHECK_STATUS(r, 412);
    api_response_free(&r);
    put(&s, HAT_URL, v2, "If-None-Match: \"some-other-version\"", &r);
    CHECK_STATUS(r, 200);
    api_response_free(&r);
    delete_with(&s, HAT_URL, "If-None-Match: *", &r);
    CHECK_STATUS(r, 412);
    api_response_free(&r);
    /* Both headers: If-Match first, then If-None-Match. */
    char tag2[70];
    quoted_sha(v2, tag2);
    char both[300];
    snprintf(line, sizeof line, "If-Match: %s", tag2);
    snprintf(both, sizeof both, "If-None-Match: %s", tag2);
    const char *headers[] = {line, both, NULL};
    api_request(&s, "PUT", HAT_URL, v1, strlen(v1), headers, &r);
    CHECK_STATUS(r, 412);
    CHECK_STR(api_json_str(r.json, "field"), "If-None-Match");
    api_response_free(&r);
    free(v1);
    free(v2);
    api_server_cleanup(&s);
}

TEST(a_doomed_conditional_upload_is_refused_before_its_body)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    char *v1 = hat("one");
    struct api_response r;
    put(&s, HAT_URL, v1, NULL, &r);
    CHECK_STATUS(r, 201);
    api_response_free(&r);
    /* 4 MB that would replace it, if it were not there. */
    size_t big_len = 4 << 20;
    char *big = malloc(big_len + 1);
    memset(big, ' ', big_len);
    memcpy(big, v1, strlen(v1));
    big[big_len] = '\0';
    const char *headers[] = {"If-None-Match: *", "Expect: 100-continue", NULL};
    api_request(&s, "PUT", HAT_URL, big, big_len, headers, &r);
    CHECK_STATUS(r, 412);
    CHECK_CODE(r, "precondition-failed");
    api_response_free(&r);
    const char *stale[] = {"If-Match: \"0000\"", "Expect: 100-continue", NULL};
    api_request(&s, "PUT", HAT_URL, big, big_len, stale, &r);
    CHECK_STATUS(r, 412);
    api_response_free(&r);
    /* Neither body was read: the log's request lines say 0 bytes in. */
    CHECK_INT(api_server_stop(&s), 0);
    char *log = harness_read_file(s.out_log, NULL);
    int refused = 0;
    char *save = NULL;
    for (char *line = log != NULL ? strtok_r(log, "\n", &save) : NULL; line != NULL;
         line = strtok_r(NULL, "\n", &save)) {
        json_t *event = json_loads(line, 0, NULL);
        const char *msg = api_json_str(event, "msg");
        if (msg != NULL && strcmp(msg, "request") == 0 &&
            json_integer_value(json_object_get(event, "status")) == 412) {
            refused++;
            CHECK_MSG(json_integer_value(json_object_get(event, "bytes_in")) == 0,
                      "a refused conditional PUT read its body: %s", line);
        }
        json_decref(event);
    }
    CHECK_INT(refused, 2);
    free(log);
    free(big);
    free(v1);
    api_server_cleanup(&s);
}

struct racer {
    const struct api_server *server;
    char *body;
    const char *condition;
    long status;
};

static void *race(void *argument)
{
    struct racer *racer = argument;
    struct api_response r;
    put(racer->server, HAT_URL, racer->body, racer->condition, &r);
    racer->status = r.status;
    api_response_free(&r);
    return NULL;
}

/* Runs `count` PUTs at once, each with its own body and `condition`; how many got `status`. */
static int run_race(const struct api_server *server, struct racer *racers, int count,
                    const char *condition, long status)
{
    pthread_t threads[16];
    int got = 0;
    for (int i = 0; i < count; i++) {
        racers[i].server = server;
        racers[i].condition = condition;
        pthread_create(&threads[i], NULL, race, &racers[i]);
    }
    for (int i = 0; i < count; i++) {
        pthread_join(threads[i], NULL);
        got += racers[i].status == status;
        CHECK_MSG(racers[i].status == status || racers[i].status == 412,
                  "a racing conditional PUT answered %ld", racers[i].status);
    }
    return got;
}

TEST(of_racing_conditional_writes_exactly_one_wins)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    enum { RACERS = 8 };
    struct racer racers[RACERS];
    char label[16], sha[65];
    for (int i = 0; i < RACERS; i++) {
        snprintf(label, sizeof label, "racer %d", i);
        racers[i].body = hat(label);
    }
    struct api_response probe;
    api_get(&s, "/healthz", &probe); /* curl's global setup, before the threads */
    api_response_free(&probe);
    /* Create-only: one is created, every other is told it exists. */
    CHECK_INT(run_race(&s, racers, RACERS, "If-None-Match: *", 201), 1);
    stored_sha(&s, HAT_URL, sha);
    int winner = -1;
    for (int i = 0; i < RACERS; i++) {
        char hex[65];
        sha256_hex(racers[i].body, strlen(racers[i].body), hex);
        if (racers[i].status == 201 && strcmp(hex, sha) == 0)
            winner = i;
    }
    CHECK_MSG(winner >= 0, "the stored version is not the one answered 201");
    /* Compare-and-swap from the winner's version: no update is lost. */
    char condition[100];
    snprintf(condition, sizeof condition, "If-Match: \"%s\"", sha);
    for (int i = 0; i < RACERS; i++) {
        free(racers[i].body);
        snprintf(label, sizeof label, "round %d", i);
        racers[i].body = hat(label);
    }
    CHECK_INT(run_race(&s, racers, RACERS, condition, 200), 1);
    stored_sha(&s, HAT_URL, sha);
    bool found = false;
    for (int i = 0; i < RACERS; i++) {
        char hex[65];
        sha256_hex(racers[i].body, strlen(racers[i].body), hex);
        found |= racers[i].status == 200 && strcmp(hex, sha) == 0;
        free(racers[i].body);
    }
    CHECK_MSG(found, "the stored version is not the one answered 200");
    api_server_cleanup(&s);
}

/* A conditional write racing a write from outside the server. */
struct outside_race {
    const struct api_server *server;
    const char *method;
    const char *body; /* PUT's, or NULL for DELETE */
    char condition[100];
    struct api_response r;
};

static void *outside_race_main(void *argument)
{
    struct outside_race *race = argument;
    const char *headers[] = {race->condition, NULL};
    api_request(race->server, race->method, HAT_URL, race->body,
                race->body != NULL ? strlen(race->body) : 0, headers, &race->r);
    return NULL;
}

/*
 * Another process on the same cache file (a `dsond ingest`, here a plain
 * SQLite connection) holds the write lock with a new version of the file
 * not yet committed, while a conditional write naming the old version
 * arrives: the server's check then still sees the old version, and its
 * write waits for the lock. The other process commits; the server's write
 * must now be refused, since the version it was conditional on is gone. A
 * check made before the write's own transaction let it through (and
 * replaced, or deleted, the other process's version).
 */
TEST(a_write_by_another_process_between_check_and_write_is_seen)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    char *v1 = hat("one"), *v2 = hat("two"), tag1[70], sha[65];
    quoted_sha(v1, tag1);
    static const char outside_sha[] =
        "0123456789abcdef0123456789abcdef0123456789abcdef0123456789abcdef";
    static const char *const methods[] = {"PUT", "DELETE"};
    for (int m = 0; m < 2; m++) {
        struct api_response r;
        put(&s, HAT_URL, v1, NULL, &r);
        CHECK_MSG(r.status == 201 || r.status == 200, "PUT v1: %s", api_describe(&r));
        api_response_free(&r);
        sqlite3 *db = NULL;
        CHECK(sqlite3_open_v2(s.db, &db, SQLITE_OPEN_READWRITE, NULL) == SQLITE_OK);
        sqlite3_busy_timeout(db, 5000);
        char sql[300];
        snprintf(sql, sizeof sql,
                 "BEGIN IMMEDIATE; UPDATE files SET sha256 = '%s' WHERE path = "
                 "'/data/dsond/Demo/Hat.dsf'",
                 outside_sha);
        CHECK_MSG(sqlite3_exec(db, sql, NULL, NULL, NULL) == SQLITE_OK && sqlite3_changes(db) == 1,
                  "the outside write: %s", sqlite3_errmsg(db));
        struct outside_race race = {.server = &s, .method = methods[m], .body = m == 0 ? v2 : NULL};
        snprintf(race.condition, sizeof race.condition, "If-Match: %s", tag1);
        pthread_t thread;
        pthread_create(&thread, NULL, outside_race_main, &race);
        /* Time for the server to check and queue behind the lock (it waits up
         * to 5 s for it); a server that is slower only makes the old bug
         * harder to see, never this test fail. */
        api_sleep_ms(800);
        CHECK(sqlite3_exec(db, "COMMIT", NULL, NULL, NULL) == SQLITE_OK);
        sqlite3_close(db);
        pthread_join(thread, NULL);
        CHECK_MSG(race.r.status == 412, "%s If-Match of the version another process replaced: %s",
                  methods[m], api_describe(&race.r));
        CHECK_CODE(race.r, "precondition-failed");
        CHECK_STR(api_json_str(race.r.json, "sha256"), outside_sha);
        api_response_free(&race.r);
        stored_sha(&s, HAT_URL, sha);
        CHECK_MSG(strcmp(sha, outside_sha) == 0, "%s overwrote the other process's version (%s)",
                  methods[m], sha);
        /* Put v1 back for the next round (the stored hash is not v1's bytes). */
        delete_with(&s, HAT_URL, NULL, &r);
        CHECK_STATUS(r, 200);
        api_response_free(&r);
    }
    free(v1);
    free(v2);
    api_server_cleanup(&s);
}

/*
 * 202 Accepted: POST /v1/scan starts a job whose status is GET /v1/scan,
 * and its Location says so (RFC 9110 15.3.3: a 202 points to a status
 * monitor); the answer there is the scan's state.
 */
TEST(an_accepted_scan_points_at_its_status)
{
    char root[300], file[400];
    const char *tmp = getenv("TMPDIR");
    snprintf(root, sizeof root, "%s/dsond-accepted-XXXXXX", tmp != NULL && tmp[0] ? tmp : "/tmp");
    CHECK(mkdtemp(root) != NULL);
    snprintf(file, sizeof file, "%s/Hat.dsf", root);
    char *v1 = hat("one");
    FILE *f = fopen(file, "w");
    CHECK(f != NULL);
    if (f != NULL) {
        fputs(v1, f);
        fclose(f);
    }
    const char *const args[] = {"--content-root", root, NULL};
    struct api_server s;
    if (api_start(&s, args)) {
        struct api_response r;
        char value[300];
        api_post(&s, "/v1/scan", "", 0, &r);
        CHECK_STATUS(r, 202);
        header_of(&r, "Location", value, sizeof value);
        CHECK_STR(value, "/v1/scan");
        api_response_free(&r);
        api_get(&s, value, &r);
        CHECK_STATUS(r, 200);
        CHECK_MSG(api_json_str(r.json, "state") != NULL, "%s", api_describe(&r));
        api_response_free(&r);
        /* A scan refused (one runs, or has no roots) points nowhere. */
        api_post(&s, "/v1/scan", "", 0, &r);
        if (r.status != 202)
            CHECK(!api_response_header(&r, "Location", value, sizeof value));
        api_response_free(&r);
        api_server_cleanup(&s);
    }
    struct api_server bare;
    if (api_start(&bare, NULL)) {
        struct api_response r;
        char value[300];
        api_post(&bare, "/v1/scan", "", 0, &r);
        CHECK_STATUS(r, 409);
        CHECK(!api_response_header(&r, "Location", value, sizeof value));
        api_response_free(&r);
        api_server_cleanup(&bare);
    }
    unlink(file);
    rmdir(root);
    free(v1);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "conditional");
}
