/*
 * strict_test: inputs dsond used to accept too leniently (issue 10,
 * finding 7), through a real dsond. Each refusal is followed by a check
 * that the daemon is unharmed: /healthz answers and a known transform
 * query answers byte for byte what it answered before.
 *
 *   GET numbers        time and channel values are JSON numbers, no more;
 *                      limit and cursor are decimal digits
 *   NUL in the URL     raw or %00, in the path or a query argument
 *   percent-encoding   '%' without two hex digits in the URL path, in
 *                      channel keys and in request URIs
 *   long paths         content paths past 4,096 bytes
 *   scene cycles       conform_target loops and instance parent loops
 */
#define _GNU_SOURCE /* strcasestr */
#include <arpa/inet.h>
#include <jansson.h>
#include <math.h>
#include <netinet/in.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include "../unit/harness.h"
#include "api_client.h"

#define KEYS_PATH "/data/dsond/Test/Keys.dsf"
#define KEYS_URL  "/v1/files" KEYS_PATH
#define KEYS_FIG  KEYS_PATH "#Fig"
/* The known query: the keys fixture with its hip turned. */
#define KNOWN_QUERY                                                                                \
    "/v1/transforms?figure=%2Fdata%2Fdsond%2FTest%2FKeys.dsf%23Fig&hip%3Frotation%2Fz=90"

/* A server with the keys fixture, and the known query's answer (new). */
static bool start(struct api_server *s, char **known)
{
    *known = NULL;
    if (!api_start(s, NULL))
        return false;
    size_t len = 0;
    char *data = api_fixture("api_keys.dsf", &len);
    struct api_response r;
    api_put(s, KEYS_URL, data, len, &r);
    CHECK_MSG(r.status == 201, "PUT %s: %s", KEYS_URL, api_describe(&r));
    api_response_free(&r);
    free(data);
    api_get(s, KNOWN_QUERY, &r);
    CHECK_MSG(r.status == 200, "the known query: %s", api_describe(&r));
    *known = strdup(r.body != NULL ? r.body : "");
    api_response_free(&r);
    return *known != NULL;
}

/* After a refusal: /healthz answers and the known query is unchanged. */
static void check_unharmed_at(const struct api_server *s, const char *known, const char *what,
                              const char *file, int line)
{
    struct api_response r;
    api_get(s, "/healthz", &r);
    if (r.status != 200)
        harness_fail(file, line, "after %s: /healthz %s", what, api_describe(&r));
    api_response_free(&r);
    api_get(s, KNOWN_QUERY, &r);
    if (r.status != 200 || r.body == NULL || strcmp(r.body, known) != 0)
        harness_fail(file, line, "after %s: the known query answers differently: %s", what,
                     api_describe(&r));
    api_response_free(&r);
}
#define CHECK_UNHARMED(s, known, what) check_unharmed_at((s), (known), (what), __FILE__, __LINE__)

/* A problem with `code` and, when not NULL, `field`; `what` names the case. */
#define CHECK_REFUSAL(r, status, code, field, what)                                                \
    api_check_problem_at(&(r), (status), (code), (field), (what), __FILE__, __LINE__)

/* "/v1/transforms?figure=KEYS_FIG&KEY=VALUE", both escaped (new). */
static char *keys_query(const char *key, const char *value)
{
    char *k = api_escape(key), *v = api_escape(value), *f = api_escape(KEYS_FIG);
    size_t size = strlen(k) + strlen(v) + strlen(f) + 64;
    char *out = malloc(size);
    if (out != NULL)
        snprintf(out, size, "/v1/transforms?figure=%s&%s=%s", f, k, v);
    free(k);
    free(v);
    free(f);
    return out;
}

/* ==== GET numbers ==== */

/* What strtod reads and JSON does not write. */
static const char *const not_json_numbers[] = {
    "0x10", "0X1p3", "inf", "-inf", "infinity", "nan", "+1",   " 1", "1 ",  "\t1", "1.",    ".5",
    "01",   "-01",   "1e",  "1e+",  "--1",      "-",   "1e5x", "",   "1,5", "0x",  "1_000",
};

TEST(get_numbers_are_json_numbers)
{
    struct api_server s;
    char *known;
    if (!start(&s, &known))
        return;
    for (size_t i = 0; i < sizeof not_json_numbers / sizeof not_json_numbers[0]; i++) {
        const char *value = not_json_numbers[i];
        char what[160];
        struct api_response r;
        char *path = keys_query("hip?rotation/x", value);
        api_get(&s, path, &r);
        snprintf(what, sizeof what, "channel value \"%s\"", value);
        CHECK_REFUSAL(r, 400, "invalid-channel-value", "hip?rotation/x", what);
        api_response_free(&r);
        free(path);
        CHECK_UNHARMED(&s, known, what);

        path = keys_query("time", value);
        api_get(&s, path, &r);
        snprintf(what, sizeof what, "time \"%s\"", value);
        CHECK_REFUSAL(r, 400, "invalid-parameter", "time", what);
        api_response_free(&r);
        free(path);
        CHECK_UNHARMED(&s, known, what);
    }
    /* A key or time given without '=' has no number either. */
    struct api_response r;
    api_get(&s, "/v1/transforms?figure=%2Fdata%2Fdsond%2FTest%2FKeys.dsf%23Fig&time", &r);
    CHECK_REFUSAL(r, 400, "invalid-parameter", "time", "time without a value");
    api_response_free(&r);
    CHECK_UNHARMED(&s, known, "time without a value");

    /* JSON numbers of every shape answer as the same number in a POST does. */
    static const char *const numbers[] = {
        "0", "-0", "7", "-12.5", "1.5e1", "2E-1", "1e+2", "1e-400", "90.000000000000000000001"};
    for (size_t i = 0; i < sizeof numbers / sizeof numbers[0]; i++) {
        char *path = keys_query("hip?rotation/z", numbers[i]);
        api_get(&s, path, &r);
        CHECK_MSG(r.status == 200, "GET value %s: %s", numbers[i], api_describe(&r));
        char body[256];
        snprintf(body, sizeof body, "{\"figure\": \"%s\", \"channels\": {\"hip?rotation/z\": %s}}",
                 KEYS_FIG, numbers[i]);
        struct api_response post;
        api_post_text(&s, "/v1/transforms", body, &post);
        CHECK_MSG(post.status == 200 && r.body != NULL && post.body != NULL &&
                      strcmp(r.body, post.body) == 0,
                  "GET and POST of %s differ:\n%s\n%s", numbers[i], api_describe(&r),
                  api_describe(&post));
        api_response_free(&post);
        api_response_free(&r);
        free(path);
    }
    /* A good time gets past the parameter to the request's own rule. */
    char *path = keys_query("time", "1.5");
    api_get(&s, path, &r);
    CHECK_REFUSAL(r, 400, "invalid-request", "time", "time 1.5 without a pose");
    api_response_free(&r);
    free(path);
    CHECK_UNHARMED(&s, known, "the number checks");
    free(known);
    api_server_cleanup(&s);
}

TEST(limits_and_cursors_are_decimal_digits)
{
    struct api_server s;
    char *known;
    if (!start(&s, &known))
        return;
    /* strtoll reads a sign and leading space as well; no page size or
     * cursor of ours has them. */
    static const char *const bad[] = {"%2B5",
                                      "%205",
                                      "5%20",
                                      "-1",
                                      "0x5",
                                      "5.0",
                                      "1e2",
                                      "%09"
                                      "5"};
    static const char *const lists[] = {"/v1/files", "/v1/unresolved", KEYS_URL "/nodes",
                                        KEYS_URL "/modifiers"};
    for (size_t l = 0; l < sizeof lists / sizeof lists[0]; l++) {
        for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
            char url[300], what[300];
            struct api_response r;
            snprintf(url, sizeof url, "%s?limit=%s", lists[l], bad[i]);
            api_get(&s, url, &r);
            snprintf(what, sizeof what, "GET %s", url);
            CHECK_REFUSAL(r, 400, "invalid-parameter", "limit", what);
            api_response_free(&r);
            CHECK_UNHARMED(&s, known, what);
            if (l == 0)
                continue; /* the file list's cursor is a path */
            snprintf(url, sizeof url, "%s?cursor=%s", lists[l], bad[i]);
            api_get(&s, url, &r);
            snprintf(what, sizeof what, "GET %s", url);
            CHECK_REFUSAL(r, 400, "invalid-parameter", "cursor", what);
            api_response_free(&r);
            CHECK_UNHARMED(&s, known, what);
        }
    }
    struct api_response r;
    api_get(&s, KEYS_URL "/nodes?limit=2&cursor=1", &r);
    CHECK_MSG(r.status == 200 && json_array_size(json_object_get(r.json, "nodes")) == 2,
              "limit=2&cursor=1: %s", api_describe(&r));
    api_response_free(&r);
    free(known);
    api_server_cleanup(&s);
}

/* ==== NUL in the URL ==== */

/*
 * Sends `len` bytes as they are, for what curl cannot send (a raw NUL in a
 * URL) or api_request cuts (URLs past 8 KB), and reads the answer of a
 * "Connection: close" request into *out (status 0 when none came; release
 * with api_response_free).
 */
static void send_raw(const struct api_server *s, const char *request, size_t len,
                     struct api_response *out)
{
    struct raw_exchange e;
    memset(out, 0, sizeof *out);
    raw_exchange(s->port, request, len, 10, 0, &e);
    const char *answer = e.text != NULL ? e.text : "";
    if (sscanf(answer, "HTTP/1.%*d %ld", &out->status) != 1)
        out->status = 0;
    const char *type = strcasestr(answer, "\r\nContent-Type:");
    if (type != NULL)
        sscanf(type + 15, " %127[^\r\n]", out->content_type);
    const char *start = strstr(answer, "\r\n\r\n");
    if (start != NULL) {
        raw_head_value(answer, (size_t)(start - answer), "X-Request-ID", out->request_id,
                       sizeof out->request_id);
        out->has_request_id = out->request_id[0] != '\0';
    }
    out->body = strdup(start != NULL ? start + 4 : "");
    out->body_len = out->body != NULL ? strlen(out->body) : 0;
    out->json = out->body != NULL ? json_loads(out->body, 0, NULL) : NULL;
    free(e.text);
}

/* A raw METHOD of `target` (`len` bytes, NULs allowed) with `body`. */
static void raw_call(const struct api_server *s, const char *method, const char *target, size_t len,
                     const char *body, size_t body_len, struct api_response *out)
{
    char head[160];
    int head_len = snprintf(head, sizeof head,
                            " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n"
                            "Content-Length: %zu\r\n\r\n",
                            body_len);
    size_t total = strlen(method) + 1 + len + (size_t)head_len + body_len;
    char *request = malloc(total);
    if (request == NULL) {
        memset(out, 0, sizeof *out);
        return;
    }
    size_t at = 0;
    memcpy(request + at, method, strlen(method));
    at += strlen(method);
    request[at++] = ' ';
    memcpy(request + at, target, len);
    at += len;
    memcpy(request + at, head, (size_t)head_len);
    at += (size_t)head_len;
    if (body_len > 0)
        memcpy(request + at, body, body_len);
    send_raw(s, request, total, out);
    free(request);
}

TEST(nul_in_the_url_is_400_invalid_path)
{
    struct api_server s;
    char *known;
    if (!start(&s, &known))
        return;
    /* Raw NUL bytes, which libmicrohttpd hands on as the end of the string. */
    static const struct {
        const char *target;
        size_t len;
    } raw[] = {
        {"/healthz\0/x", 11},
        {"/healthz?a=\0b", 13},
        {"/v1/files\0/data/dsond/Test/Keys.dsf", 35},
        {KNOWN_QUERY "\0"
                     "0",
         sizeof KNOWN_QUERY + 1},
    };
    for (size_t i = 0; i < sizeof raw / sizeof raw[0]; i++) {
        struct api_response r;
        raw_call(&s, "GET", raw[i].target, raw[i].len, NULL, 0, &r);
        char what[300];
        snprintf(what, sizeof what, "a raw NUL after \"%s\"", raw[i].target);
        /* The field is the URL as far as the NUL. */
        CHECK_REFUSAL(r, 400, "invalid-path", raw[i].target, what);
        api_response_free(&r);
        CHECK_UNHARMED(&s, known, what);
    }
    /* %00, decoded in place by libmicrohttpd, anywhere in the URL. */
    static const struct {
        const char *method, *url, *field;
    } encoded[] = {
        {"GET", "/healthz%00/x", ""},
        {"GET", "/healthz%00", ""},
        {"GET", "/healthz?x=%00", "x"},
        {"GET", "/healthz?a%00b=1", "a%00b"},
        {"GET", "/v1/files/data/dsond/Test/Keys.dsf%00/nodes", ""},
        {"GET", "/v1/files?limit=1%00", "limit"},
        {"GET", KNOWN_QUERY "%00", "hip?rotation/z"},
        {"GET", "/v1/transforms?figure=%2Fdata%2Fdsond%2FTest%2FKeys.dsf%00%23Fig", "figure"},
        {"GET", "/v1/nodes?uri=%2Fdata%2Fdsond%2FTest%2FKeys.dsf%23hip%00", "uri"},
        {"DELETE", "/v1/files/data/dsond/Test/Keys.dsf%00", ""},
        {"PUT", "/v1/files/data/dsond/Test/Keys.dsf%00.txt", ""},
    };
    size_t len = 0;
    char *data = api_fixture("api_keys.dsf", &len);
    for (size_t i = 0; i < sizeof encoded / sizeof encoded[0]; i++) {
        struct api_response r;
        bool put = strcmp(encoded[i].method, "PUT") == 0;
        api_request(&s, encoded[i].method, encoded[i].url, put ? data : NULL, put ? len : 0, NULL,
                    &r);
        char what[300], path[300];
        snprintf(what, sizeof what, "%s %s", encoded[i].method, encoded[i].url);
        /* A NUL in the path is named by the path as sent, one in a query
         * argument by the argument's name. */
        snprintf(path, sizeof path, "%.*s", (int)strcspn(encoded[i].url, "?"), encoded[i].url);
        CHECK_REFUSAL(r, 400, "invalid-path", encoded[i].field[0] != '\0' ? encoded[i].field : path,
                      what);
        api_response_free(&r);
        CHECK_UNHARMED(&s, known, what);
    }
    free(data);
    /* The file is there still, and no other arrived. */
    json_t *files = NULL;
    struct api_response r;
    api_get(&s, "/v1/files", &r);
    files = json_object_get(r.json, "files");
    CHECK_MSG(r.status == 200 && json_array_size(files) == 1, "files after the refusals: %s",
              api_describe(&r));
    api_response_free(&r);
    free(known);
    api_server_cleanup(&s);
}

TEST(bad_percent_encoding_in_the_url_path_is_400_invalid_path)
{
    struct api_server s;
    char *known;
    if (!start(&s, &known))
        return;
    static const char *const urls[] = {
        "/v1/files/data/dsond/Test/Keys%zz.dsf",
        "/v1/files/data/dsond/Test/Keys.dsf%4",
        "/v1/files/data/dsond/Test/Keys.dsf%",
        "/v1/files/data/100%.dsf",
        "/v1/files/data/%g0.dsf",
        "/healthz%2",
        "/v1/transforms%zz",
        "/%",
    };
    static const char *const methods[] = {"GET", "PUT", "DELETE"};
    size_t len = 0;
    char *data = api_fixture("api_keys.dsf", &len);
    for (size_t i = 0; i < sizeof urls / sizeof urls[0]; i++) {
        for (size_t m = 0; m < sizeof methods / sizeof methods[0]; m++) {
            struct api_response r;
            bool put = strcmp(methods[m], "PUT") == 0;
            api_request(&s, methods[m], urls[i], put ? data : NULL, put ? len : 0, NULL, &r);
            char what[300];
            snprintf(what, sizeof what, "%s %s", methods[m], urls[i]);
            CHECK_REFUSAL(r, 400, "invalid-path", urls[i], what);
            api_response_free(&r);
            CHECK_UNHARMED(&s, known, what);
        }
    }
    /* %25 is how a '%' of a file name is written, and it works. */
    struct api_response r;
    api_put(&s, "/v1/files/data/100%25.dsf", data, len, &r);
    CHECK_MSG(r.status == 201 && api_json_str(r.json, "path") != NULL &&
                  strcmp(api_json_str(r.json, "path"), "/data/100%.dsf") == 0,
              "PUT /v1/files/data/100%%25.dsf: %s", api_describe(&r));
    api_response_free(&r);
    api_get(&s, "/v1/files/data/100%25.dsf", &r);
    CHECK_MSG(r.status == 200, "GET /v1/files/data/100%%25.dsf: %s", api_describe(&r));
    api_response_free(&r);
    free(data);
    CHECK_UNHARMED(&s, known, "a file named with a '%'");
    free(known);
    api_server_cleanup(&s);
}

/* ==== percent-encoding in channel keys and request URIs ==== */

TEST(bad_percent_encoding_in_channel_keys_is_400_invalid_channel_key)
{
    struct api_server s;
    char *known;
    if (!start(&s, &known))
        return;
    static const char *const keys[] = {
        "hip%zz?rotation/x",
        "hip%4?rotation/x",
        "hip%?rotation/x",
        "#hip%g1?rotation/x",
        KEYS_PATH "%zz#hip?rotation/x",
        "name://@selection/hip%2:?rotation/x",
        "hip?rotation/x%",
        "Long%zzArms?value",
    };
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++) {
        char what[300];
        struct api_response r;
        json_t *request = json_pack("{s:s, s:{s:i}}", "figure", KEYS_FIG, "channels", keys[i], 5);
        api_post_json(&s, "/v1/transforms", request, &r);
        json_decref(request);
        snprintf(what, sizeof what, "POST key \"%s\"", keys[i]);
        CHECK_REFUSAL(r, 400, "invalid-channel-key", keys[i], what);
        api_response_free(&r);
        CHECK_UNHARMED(&s, known, what);

        /* GET, the key encoded for the URL (what curl --data-urlencode sends). */
        char *path = keys_query(keys[i], "5");
        api_get(&s, path, &r);
        snprintf(what, sizeof what, "GET key \"%s\"", keys[i]);
        CHECK_REFUSAL(r, 400, "invalid-channel-key", keys[i], what);
        api_response_free(&r);
        free(path);
        CHECK_UNHARMED(&s, known, what);
    }
    /* And written into the URL as it is: HTTP's decoding keeps "%zz". */
    struct api_response r;
    api_get(&s,
            "/v1/transforms?figure=%2Fdata%2Fdsond%2FTest%2FKeys.dsf%23Fig&hip%zz%3Frotation%2Fx=5",
            &r);
    CHECK_REFUSAL(r, 400, "invalid-channel-key", "hip%zz?rotation/x", "a raw %zz in the URL");
    api_response_free(&r);
    CHECK_UNHARMED(&s, known, "a raw %zz in the URL");
    free(known);
    api_server_cleanup(&s);
}

TEST(bad_percent_encoding_in_request_uris_is_400_invalid_uri)
{
    struct api_server s;
    char *known;
    if (!start(&s, &known))
        return;
    static const struct {
        const char *body, *field;
    } posts[] = {
        {"{\"figure\": \"" KEYS_PATH "%zz#Fig\"}", "figure"},
        {"{\"figure\": \"" KEYS_PATH "#Fig%4\"}", "figure"},
        {"{\"nodes\": [\"" KEYS_PATH "#hip\", \"" KEYS_PATH "#hip%\"]}", "nodes/1"},
        {"{\"figure\": \"" KEYS_FIG "\", \"pose\": \"/Presets/Wave%zz.duf\"}", "pose"},
    };
    for (size_t i = 0; i < sizeof posts / sizeof posts[0]; i++) {
        struct api_response r;
        api_post_text(&s, "/v1/transforms", posts[i].body, &r);
        CHECK_REFUSAL(r, 400, "invalid-uri", posts[i].field, posts[i].body);
        api_response_free(&r);
        CHECK_UNHARMED(&s, known, posts[i].body);
    }
    static const struct {
        const char *url, *field;
    } gets[] = {
        {"/v1/transforms?figure=%2Fdata%2Fdsond%2FTest%2FKeys.dsf%25zz%23Fig", "figure"},
        {"/v1/transforms?figure=%2Fdata%2Fdsond%2FTest%2FKeys.dsf%zz%23Fig", "figure"},
        {"/v1/transforms?node=%2Fdata%2Fdsond%2FTest%2FKeys.dsf%23hip%254", "nodes/0"},
        {"/v1/nodes?uri=%2Fdata%2Fdsond%2FTest%2FKeys.dsf%23hip%25", "uri"},
        {"/v1/nodes?uri=%2Fdata%2Fdsond%2FTest%2FKeys%zz.dsf%23hip", "uri"},
        {"/v1/modifiers?uri=%2Fdata%2Fdsond%2FTest%2FKeys.dsf%23m%25g0", "uri"},
    };
    for (size_t i = 0; i < sizeof gets / sizeof gets[0]; i++) {
        struct api_response r;
        api_get(&s, gets[i].url, &r);
        CHECK_REFUSAL(r, 400, "invalid-uri", gets[i].field, gets[i].url);
        api_response_free(&r);
        CHECK_UNHARMED(&s, known, gets[i].url);
    }
    /* "%2525zz" in the URL is "%25zz" in the URI: a file named "Keys.dsf%zz". */
    struct api_response r;
    api_get(&s, "/v1/transforms?figure=%2Fdata%2Fdsond%2FTest%2FKeys.dsf%2525zz%23Fig", &r);
    CHECK_REFUSAL(r, 404, "file-not-found", "figure", "a file named with %zz");
    api_response_free(&r);
    free(known);
    api_server_cleanup(&s);
}

TEST(documents_keep_a_lone_percent_and_requests_reach_it_as_25)
{
    struct api_server s;
    char *known;
    if (!start(&s, &known))
        return;
    /* A bone whose id has a '%' as real files write it, and a child that
     * names it so; the request writes the '%' as %25. */
    const char *doc =
        "{\"file_version\": \"0.6.0.0\", \"asset_info\": {\"id\": \"/data/dsond/Test/Pct.dsf\"},"
        " \"node_library\": [{\"id\": \"Fig\", \"type\": \"figure\"},"
        " {\"id\": \"50%off\", \"type\": \"bone\", \"parent\": \"#Fig\"},"
        " {\"id\": \"tip\", \"type\": \"bone\", \"parent\": \"#50%off\","
        " \"center_point\": [{\"id\": \"x\", \"value\": 10}, {\"id\": \"y\", \"value\": 0},"
        " {\"id\": \"z\", \"value\": 0}]}]}";
    struct api_response r;
    api_put(&s, "/v1/files/data/dsond/Test/Pct.dsf", doc, strlen(doc), &r);
    CHECK_MSG(r.status == 201 && json_array_size(json_object_get(r.json, "unresolved")) == 0,
              "PUT Pct.dsf: %s", api_describe(&r));
    api_response_free(&r);
    api_post_text(&s, "/v1/transforms",
                  "{\"figure\": \"/data/dsond/Test/Pct.dsf#Fig\", \"channels\": "
                  "{\"50%25off?rotation/z\": 90}}",
                  &r);
    json_t *unmatched = json_object_get(r.json, "unmatched");
    json_t *tip = NULL;
    size_t i;
    json_t *entry;
    json_array_foreach(
        json_object_get(r.json, "nodes"), i,
        entry) if (strcmp(api_json_str(entry, "id") != NULL ? api_json_str(entry, "id") : "",
                          "tip") == 0) tip = entry;
    json_t *position = json_object_get(tip, "position");
    CHECK_MSG(r.status == 200 && json_array_size(unmatched) == 0 && tip != NULL &&
                  fabs(api_json_at(position, 0)) < 1e-9 &&
                  fabs(api_json_at(position, 1) - 10) < 1e-9,
              "the %%25 key: %s", api_describe(&r));
    api_response_free(&r);
    /* A node URI in answers is written with %25, which reads back. */
    api_get(&s, "/v1/nodes?uri=%2Fdata%2Fdsond%2FTest%2FPct.dsf%2350%2525off", &r);
    CHECK_MSG(r.status == 200 && api_json_str(r.json, "uri") != NULL &&
                  strcmp(api_json_str(r.json, "uri"), "/data/dsond/Test/Pct.dsf#50%25off") == 0,
              "GET /v1/nodes of 50%%off: %s", api_describe(&r));
    api_response_free(&r);
    CHECK_UNHARMED(&s, known, "a '%' in a document");
    free(known);
    api_server_cleanup(&s);
}

/* ==== content paths past 4,096 bytes ==== */

/* "/data/" then segments of 'p' up to `len` bytes in all (new). */
static char *long_content_path(size_t len)
{
    char *path = malloc(len + 1);
    if (path == NULL)
        return NULL;
    memcpy(path, "/data/", 6);
    for (size_t i = 6; i < len; i++)
        path[i] = i % 100 == 0 ? '/' : 'p';
    path[len] = '\0';
    return path;
}

/* `prefix` + `middle` + `suffix` (new). */
static char *concat3(const char *prefix, const char *middle, const char *suffix)
{
    size_t size = strlen(prefix) + strlen(middle) + strlen(suffix) + 1;
    char *out = malloc(size);
    if (out != NULL)
        snprintf(out, size, "%s%s%s", prefix, middle, suffix);
    return out;
}

TEST(content_paths_past_4096_bytes_are_414_and_in_documents_422)
{
    struct api_server s;
    char *known;
    if (!start(&s, &known))
        return;
    size_t len = 0;
    char *data = api_fixture("api_keys.dsf", &len);
    struct api_response r;
    /* At the limit a path is stored, one byte past it is refused, and so is
     * the 120 KB path of the hardening run. */
    char *at_limit = long_content_path(4096);
    char *url = concat3("/v1/files", at_limit, "");
    api_put(&s, url, data, len, &r);
    CHECK_MSG(r.status == 201, "PUT a 4096-byte path: %s", api_describe(&r));
    api_response_free(&r);
    api_delete(&s, url, &r);
    CHECK_MSG(r.status == 200, "DELETE a 4096-byte path: %s", api_describe(&r));
    api_response_free(&r);
    free(url);
    free(at_limit);
    CHECK_UNHARMED(&s, known, "a 4096-byte path");

    static const size_t lengths[] = {4097, 12 * 1024, 120 * 1024};
    for (size_t l = 0; l < sizeof lengths / sizeof lengths[0]; l++) {
        char *path = long_content_path(lengths[l]);
        char *file_url = concat3("/v1/files", path, "");
        char *nodes_url = concat3("/v1/files", path, "/nodes");
        char *escaped = api_escape(path);
        char *figure = concat3("/v1/transforms?figure=", escaped, "%23Fig");
        char *node = concat3("/v1/nodes?uri=", escaped, "%23Fig");
        char what[160];
        /* Past 16 KiB the request target itself is refused first (414
         * uri-too-long, the HTTP layer's); below it the path's own 414. */
        const char *in_url = strlen(file_url) > 16384 ? "uri-too-long" : "path-too-long";
        snprintf(what, sizeof what, "PUT a %zu-byte path", lengths[l]);
        raw_call(&s, "PUT", file_url, strlen(file_url), data, len, &r);
        CHECK_REFUSAL(r, 414, in_url, NULL, what);
        api_response_free(&r);
        CHECK_UNHARMED(&s, known, what);
        const char *const gets[] = {file_url, nodes_url, figure, node};
        for (size_t i = 0; i < sizeof gets / sizeof gets[0]; i++) {
            snprintf(what, sizeof what, "GET %.60s... (%zu-byte path)", gets[i], lengths[l]);
            raw_call(&s, "GET", gets[i], strlen(gets[i]), NULL, 0, &r);
            CHECK_REFUSAL(r, 414, in_url, NULL, what);
            api_response_free(&r);
            CHECK_UNHARMED(&s, known, what);
        }
        snprintf(what, sizeof what, "DELETE a %zu-byte path", lengths[l]);
        raw_call(&s, "DELETE", file_url, strlen(file_url), NULL, 0, &r);
        CHECK_REFUSAL(r, 414, in_url, NULL, what);
        api_response_free(&r);
        CHECK_UNHARMED(&s, known, what);

        /* The path of a POST is its asset_info.id: the same 414. */
        json_t *doc = json_loads(data, 0, NULL);
        json_object_set_new(json_object_get(doc, "asset_info"), "id", json_string(path));
        snprintf(what, sizeof what, "POST an asset_info.id of %zu bytes", lengths[l]);
        api_post_json(&s, "/v1/files", doc, &r);
        CHECK_REFUSAL(r, 414, "path-too-long", "/asset_info/id", what);
        api_response_free(&r);
        CHECK_UNHARMED(&s, known, what);

        /* A document that references such a path is unprocessable. */
        json_object_set_new(json_object_get(doc, "asset_info"), "id",
                            json_string("/data/dsond/Test/Long.dsf"));
        char *parent = concat3(path, "#hip", "");
        json_object_set_new(json_array_get(json_object_get(doc, "node_library"), 1), "parent",
                            json_string(parent));
        snprintf(what, sizeof what, "a parent with a %zu-byte path", lengths[l]);
        api_post_json(&s, "/v1/files", doc, &r);
        CHECK_REFUSAL(r, 422, "path-too-long", "/node_library/1/parent", what);
        api_response_free(&r);
        CHECK_UNHARMED(&s, known, what);
        /* In a POSTed query, the figure is the request's: 414. */
        json_t *query = json_pack("{s:s}", "figure", parent);
        snprintf(what, sizeof what, "POST a figure with a %zu-byte path", lengths[l]);
        api_post_json(&s, "/v1/transforms", query, &r);
        CHECK_REFUSAL(r, 414, "path-too-long", "figure", what);
        api_response_free(&r);
        CHECK_UNHARMED(&s, known, what);
        json_decref(query);
        free(parent);
        json_decref(doc);
        free(path);
        free(file_url);
        free(nodes_url);
        free(escaped);
        free(figure);
        free(node);
    }
    /* Nothing of it was stored. */
    api_get(&s, "/v1/files", &r);
    CHECK_MSG(r.status == 200 && json_array_size(json_object_get(r.json, "files")) == 1,
              "files after the refusals: %s", api_describe(&r));
    api_response_free(&r);
    free(data);
    free(known);
    api_server_cleanup(&s);
}

/* ==== scene cycles ==== */

#define SCENE_URL "/v1/files/Scenes/dsond/Loop.duf"
#define SCENE_OPEN                                                                                 \
    "{\"file_version\": \"0.6.0.0\", \"asset_info\": {\"id\": \"/Scenes/dsond/Loop.duf\"}, "       \
    "\"scene\": {\"nodes\": ["
#define SCENE_CLOSE "]}}"
/* An instance of the keys figure, with more members. */
#define INSTANCE(id, more)                                                                         \
    "{\"id\": \"" id "\", \"url\": \"/data/dsond/Test/Keys.dsf#Fig\"" more "}"

TEST(scene_parent_and_conform_loops_are_422_at_ingest)
{
    struct api_server s;
    char *known;
    if (!start(&s, &known))
        return;
    static const struct {
        const char *what, *doc, *code, *field;
    } cases[] = {
        {"conformed to itself",
         SCENE_OPEN INSTANCE("Fig", "") ", " INSTANCE("Shirt", ", \"conform_target\": \"#Shirt\"")
             SCENE_CLOSE,
         "conform-cycle", "/scene/nodes/1/conform_target"},
        {"conformed to its own child",
         SCENE_OPEN INSTANCE("Shirt", ", \"conform_target\": \"#Sleeve\"") ", " INSTANCE(
             "Sleeve", ", \"parent\": \"#Shirt\"") SCENE_CLOSE,
         "conform-cycle", "/scene/nodes/0/conform_target"},
        {"conformed to each other",
         SCENE_OPEN INSTANCE("Fig", "") ", " INSTANCE(
             "A", ", \"parent\": \"#Fig\", \"conform_target\": "
                  "\"#B\"") ", " INSTANCE("B", ", \"parent\": \"#Fig\", \"conform_target\": \"#A\"")
             SCENE_CLOSE,
         "conform-cycle", "/scene/nodes/1/conform_target"},
        {"its own parent", SCENE_OPEN INSTANCE("A", ", \"parent\": \"#A\"") SCENE_CLOSE,
         "parent-cycle", "/scene/nodes/0/parent"},
        {"parents round three instances",
         SCENE_OPEN INSTANCE("A", ", \"parent\": \"#C\"") ", " INSTANCE(
             "B", ", \"parent\": \"#A\"") ", " INSTANCE("C", ", \"parent\": \"#B\"") SCENE_CLOSE,
         "parent-cycle", "/scene/nodes/0/parent"},
        {"parent_in_place round two",
         SCENE_OPEN INSTANCE("A", ", \"parent_in_place\": \"#B\"") ", " INSTANCE(
             "B", ", \"parent\": \"#A\"") SCENE_CLOSE,
         "parent-cycle", "/scene/nodes/0/parent_in_place"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        struct api_response r;
        api_put(&s, SCENE_URL, cases[i].doc, strlen(cases[i].doc), &r);
        CHECK_REFUSAL(r, 422, cases[i].code, cases[i].field, cases[i].what);
        api_response_free(&r);
        CHECK_UNHARMED(&s, known, cases[i].what);
        /* By POST (the path from asset_info.id) the same. */
        api_post_text(&s, "/v1/files", cases[i].doc, &r);
        CHECK_REFUSAL(r, 422, cases[i].code, cases[i].field, cases[i].what);
        api_response_free(&r);
        api_get(&s, SCENE_URL, &r);
        CHECK_MSG(r.status == 404, "%s: the scene was stored: %s", cases[i].what, api_describe(&r));
        api_response_free(&r);
        CHECK_UNHARMED(&s, known, cases[i].what);
    }
    /* A follower as DAZ Studio writes it (parented to the figure and
     * conformed to it) is no loop, and answers. */
    const char *good = SCENE_OPEN INSTANCE("Fig", "") ", " INSTANCE(
        "Shirt", ", \"parent\": \"#Fig\", \"conform_target\": \"#Fig\"") SCENE_CLOSE;
    struct api_response r;
    api_put(&s, SCENE_URL, good, strlen(good), &r);
    CHECK_MSG(r.status == 201, "a conformed follower: %s", api_describe(&r));
    api_response_free(&r);
    api_post_text(&s, "/v1/transforms", "{\"figure\": \"/Scenes/dsond/Loop.duf#Fig\"}", &r);
    CHECK_MSG(r.status == 200, "a query of the good scene: %s", api_describe(&r));
    api_response_free(&r);
    CHECK_UNHARMED(&s, known, "the good scene");
    free(known);
    api_server_cleanup(&s);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "strict");
}
