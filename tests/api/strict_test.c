/*
 * strict_test: inputs dsond used to accept too leniently (issue 10,
 * finding 7), through a real dsond. Each refusal is followed by a check
 * that the daemon is unharmed: /healthz answers and a known transform
 * query answers byte for byte what it answered before.
 *
 *   GET numbers        time and channel values are JSON numbers, no more
 *   NUL in the URL     raw or %00, in the path or a query argument
 *   percent-encoding   '%' without two hex digits in the URL path, in
 *                      channel keys and in request URIs
 *   long paths         content paths past 4,096 bytes
 *   scene cycles       conform_target loops and instance parent loops
 */
#include <arpa/inet.h>
#include <jansson.h>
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
#define KEYS_URL "/v1/files" KEYS_PATH
#define KEYS_FIG KEYS_PATH "#Fig"
/* The known query: the keys fixture with its hip turned. */
#define KNOWN_QUERY                                                                        \
    "/v1/transforms?figure=%2Fdata%2Fdsond%2FTest%2FKeys.dsf%23Fig&hip%3Frotation%2Fz=90"

static const char *fixture_dir(void)
{
    const char *dir = getenv("DSOND_FIXTURES");
    return dir != NULL && dir[0] != '\0' ? dir : "tests/fixtures";
}

static char *fixture(const char *name, size_t *len)
{
    char path[512];
    snprintf(path, sizeof path, "%s/%s", fixture_dir(), name);
    char *data = harness_read_file(path, len);
    if (data == NULL)
        harness_fail(__FILE__, __LINE__, "cannot read fixture %s", path);
    return data;
}

/* A server with the keys fixture, and the known query's answer (new). */
static bool start(struct api_server *s, char **known)
{
    *known = NULL;
    if (api_server_start(s, NULL) != 0) {
        api_server_cleanup(s);
        return false;
    }
    size_t len = 0;
    char *data = fixture("api_keys.dsf", &len);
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

/* A problem: status, problem+json, code, and `field` when not NULL. */
static void check_problem_at(const struct api_response *r, long status, const char *code,
                             const char *field, const char *what, const char *file, int line)
{
    if (r->status != status) {
        harness_fail(file, line, "%s: expected %ld %s, got %s", what, status, code,
                     api_describe(r));
        return;
    }
    if (strncmp(r->content_type, "application/problem+json", 24) != 0)
        harness_fail(file, line, "%s: Content-Type \"%s\"", what, r->content_type);
    const char *got = api_json_str(r->json, "code");
    if (got == NULL || strcmp(got, code) != 0)
        harness_fail(file, line, "%s: code \"%s\", expected \"%s\": %s", what,
                     got != NULL ? got : "(none)", code, r->body);
    json_t *st = json_object_get(r->json, "status");
    if (!json_is_integer(st) || json_integer_value(st) != status)
        harness_fail(file, line, "%s: the problem's status is not %ld: %s", what, status,
                     r->body);
    if (field != NULL) {
        const char *got_field = api_json_str(r->json, "field");
        if (got_field == NULL || strcmp(got_field, field) != 0)
            harness_fail(file, line, "%s: field \"%s\", expected \"%s\": %s", what,
                         got_field != NULL ? got_field : "(none)", field, r->body);
    }
}
#define CHECK_PROBLEM(r, status, code, field, what)                                        \
    check_problem_at(&(r), (status), (code), (field), (what), __FILE__, __LINE__)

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
    "0x10", "0X1p3", "inf", "-inf", "infinity", "nan", "+1", " 1", "1 ", "\t1", "1.",
    ".5", "01", "-01", "1e", "1e+", "--1", "-", "1e5x", "", "1,5", "0x", "1_000",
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
        CHECK_PROBLEM(r, 400, "invalid-channel-value", "hip?rotation/x", what);
        api_response_free(&r);
        free(path);
        CHECK_UNHARMED(&s, known, what);

        path = keys_query("time", value);
        api_get(&s, path, &r);
        snprintf(what, sizeof what, "time \"%s\"", value);
        CHECK_PROBLEM(r, 400, "invalid-parameter", "time", what);
        api_response_free(&r);
        free(path);
        CHECK_UNHARMED(&s, known, what);
    }
    /* A key or time given without '=' has no number either. */
    struct api_response r;
    api_get(&s, "/v1/transforms?figure=%2Fdata%2Fdsond%2FTest%2FKeys.dsf%23Fig&time", &r);
    CHECK_PROBLEM(r, 400, "invalid-parameter", "time", "time without a value");
    api_response_free(&r);

    /* JSON numbers of every shape answer as the same number in a POST does. */
    static const char *const numbers[] = {"0", "-0", "7", "-12.5", "1.5e1", "2E-1", "1e+2",
                                          "1e-400", "90.000000000000000000001"};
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
    CHECK_PROBLEM(r, 400, "invalid-request", "time", "time 1.5 without a pose");
    api_response_free(&r);
    free(path);
    CHECK_UNHARMED(&s, known, "the number checks");
    free(known);
    api_server_cleanup(&s);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "strict");
}
