/*
 * api_test: black-box tests of the HTTP API against a real dsond.
 *
 * Every test starts its own server on its own temporary database (the
 * harness runs each test in a forked child), talks to it with libcurl and
 * stops it with SIGTERM, which must end it with status 0 and a clean stderr.
 * Fixtures are tests/fixtures/api_* (or $DSOND_FIXTURES); the real DAZ files
 * are read from harness_realdata_dir() and never copied.
 */
#include <jansson.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/wait.h>
#include <unistd.h>

#include "../unit/harness.h"
#include "api_client.h"
#include "sha256.h"

#define FIGURE_PATH "/data/dsond/Test/F.dsf"
#define FIGURE_URL "/v1/files" FIGURE_PATH
#define FIGURE_URI FIGURE_PATH "#F"
#define KEYS_PATH "/data/dsond/Test/Keys.dsf"
#define KEYS_FIG KEYS_PATH "#Fig"

static const double SQRT_HALF = 0.70710678118654752440;

/* ---- small helpers ---- */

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

static json_t *fixture_json(const char *name)
{
    char path[512];
    json_error_t error;
    snprintf(path, sizeof path, "%s/%s", fixture_dir(), name);
    json_t *doc = json_load_file(path, 0, &error);
    if (doc == NULL)
        harness_fail(__FILE__, __LINE__, "cannot parse fixture %s: %s", path, error.text);
    return doc;
}

static char *dump(const json_t *value)
{
    return json_dumps(value, JSON_COMPACT | JSON_SORT_KEYS | JSON_REAL_PRECISION(17));
}

static bool start(struct api_server *server, const char *const *args)
{
    if (api_server_start(server, args) == 0)
        return true;
    api_server_cleanup(server);
    return false;
}

#define CHECK_STATUS(r, expected)                                                          \
    CHECK_MSG((r).status == (expected), "%s: expected status %d, got %s", #r,             \
              (int)(expected), api_describe(&(r)))

static bool starts_with(const char *text, const char *prefix)
{
    return text != NULL && strncmp(text, prefix, strlen(prefix)) == 0;
}

/* A problem answer: status, problem+json, stable code, detail, request id. */
static void check_problem_at(const struct api_response *r, long status, const char *code,
                             const char *file, int line)
{
    if (r->status != status)
        harness_fail(file, line, "expected a %ld %s problem, got %s", status, code,
                     api_describe(r));
    if (!starts_with(r->content_type, "application/problem+json"))
        harness_fail(file, line, "problem Content-Type is \"%s\" (%s)", r->content_type, code);
    if (!json_is_object(r->json)) {
        harness_fail(file, line, "problem body is not a JSON object: %s", api_describe(r));
        return;
    }
    json_t *st = json_object_get(r->json, "status");
    if (!json_is_integer(st) || json_integer_value(st) != status)
        harness_fail(file, line, "problem \"status\" member is not %ld: %s", status, r->body);
    const char *got_code = api_json_str(r->json, "code");
    if (got_code == NULL || strcmp(got_code, code) != 0)
        harness_fail(file, line, "problem code \"%s\", expected \"%s\": %s",
                     got_code ? got_code : "(none)", code, r->body);
    const char *detail = api_json_str(r->json, "detail");
    if (detail == NULL || detail[0] == '\0')
        harness_fail(file, line, "problem without a detail: %s", r->body);
    const char *type = api_json_str(r->json, "type");
    if (type == NULL || strstr(type, code) == NULL)
        harness_fail(file, line, "problem type \"%s\" does not name %s", type ? type : "", code);
    const char *rid = api_json_str(r->json, "request_id");
    if (rid == NULL || strcmp(rid, r->request_id) != 0)
        harness_fail(file, line, "problem request_id \"%s\" != X-Request-ID \"%s\"",
                     rid ? rid : "(none)", r->request_id);
}
#define CHECK_PROBLEM(r, status, code) check_problem_at(&(r), status, code, __FILE__, __LINE__)

#define CHECK_FIELD(r, expected)                                                           \
    do {                                                                                   \
        const char *field_ = api_json_str((r).json, "field");                              \
        CHECK_MSG(field_ != NULL && strcmp(field_, (expected)) == 0,                       \
                  "problem field \"%s\", expected \"%s\": %s", field_ ? field_ : "(none)",  \
                  (expected), (r).body);                                                   \
    } while (0)

static void check_json_ok_at(const struct api_response *r, long status, const char *file,
                             int line)
{
    if (r->status != status)
        harness_fail(file, line, "expected %ld, got %s", status, api_describe(r));
    else if (!starts_with(r->content_type, "application/json"))
        harness_fail(file, line, "Content-Type \"%s\", expected application/json",
                     r->content_type);
    if (!json_is_object(r->json))
        harness_fail(file, line, "answer is not a JSON object: %s", api_describe(r));
}
#define CHECK_OK(r, status) check_json_ok_at(&(r), status, __FILE__, __LINE__)

static void check_vec_at(const json_t *array, const double *expected, size_t n, double eps,
                         const char *what, const char *file, int line)
{
    if (!json_is_array(array) || json_array_size(array) != n) {
        char *text = array != NULL ? dump(array) : NULL;
        harness_fail(file, line, "%s: expected an array of %zu numbers, got %s", what, n,
                     text ? text : "(nothing)");
        free(text);
        return;
    }
    for (size_t i = 0; i < n; i++) {
        double got = api_json_at(array, i);
        if (!(fabs(got - expected[i]) <= eps)) {
            char *text = dump(array);
            harness_fail(file, line, "%s[%zu] == %.17g, expected %.17g (eps %g); all: %s", what,
                         i, got, expected[i], eps, text ? text : "");
            free(text);
            return;
        }
    }
}
#define CHECK_VEC(array, eps, what, ...)                                                   \
    do {                                                                                   \
        const double expected_[] = {__VA_ARGS__};                                          \
        check_vec_at((array), expected_, sizeof expected_ / sizeof expected_[0], (eps),    \
                     (what), __FILE__, __LINE__);                                          \
    } while (0)

/* The answer entry with `id` in answer.nodes, or NULL. */
static json_t *answer_node(const json_t *answer, const char *id)
{
    size_t i;
    json_t *entry;
    json_array_foreach(json_object_get(answer, "nodes"), i, entry)
    {
        const char *got = api_json_str(entry, "id");
        if (got != NULL && strcmp(got, id) == 0)
            return entry;
    }
    return NULL;
}

static long answer_index(const json_t *answer, const char *uri)
{
    size_t i;
    json_t *entry;
    json_array_foreach(json_object_get(answer, "nodes"), i, entry)
    {
        const char *got = api_json_str(entry, "uri");
        if (got != NULL && strcmp(got, uri) == 0)
            return (long)i;
    }
    return -1;
}

/* Rotation quaternion (x y z w) about one axis (0..2) by `degrees`. */
static void axis_quaternion(int axis, double degrees, double q[4])
{
    double half = degrees * M_PI / 360.0;
    q[0] = q[1] = q[2] = 0.0;
    q[axis] = sin(half);
    q[3] = cos(half);
}

static void check_quat_at(const json_t *entry, int axis, double degrees, const char *file,
                          int line)
{
    double q[4];
    axis_quaternion(axis, degrees, q);
    char what[160];
    snprintf(what, sizeof what, "rotation of %s", api_json_str(entry, "id"));
    check_vec_at(json_object_get(entry, "rotation"), q, 4, 1e-12, what, file, line);
}
#define CHECK_QUAT(entry, axis, degrees) check_quat_at((entry), (axis), (degrees), __FILE__, __LINE__)

static void check_uniform_scale_at(const json_t *entry, double s, const char *file, int line)
{
    const double m[9] = {s, 0, 0, 0, s, 0, 0, 0, s};
    char what[160];
    snprintf(what, sizeof what, "scale of %s", api_json_str(entry, "id"));
    check_vec_at(json_object_get(entry, "scale"), m, 9, 1e-12, what, file, line);
}
#define CHECK_SCALE(entry, s) check_uniform_scale_at((entry), (s), __FILE__, __LINE__)

static void check_position_at(const json_t *entry, double x, double y, double z,
                              const char *file, int line)
{
    const double p[3] = {x, y, z};
    char what[160];
    snprintf(what, sizeof what, "position of %s", entry ? api_json_str(entry, "id") : "(none)");
    check_vec_at(json_object_get(entry, "position"), p, 3, 1e-9, what, file, line);
}
#define CHECK_POS(entry, x, y, z) check_position_at((entry), (x), (y), (z), __FILE__, __LINE__)

/* Structural checks every transform answer must pass. */
static void check_answer_shape_at(const json_t *answer, const char *file, int line)
{
    json_t *nodes = json_object_get(answer, "nodes");
    if (!json_is_array(nodes)) {
        harness_fail(file, line, "answer without a nodes array");
        return;
    }
    if (!json_is_array(json_object_get(answer, "clamped")) ||
        !json_is_array(json_object_get(answer, "unmatched")))
        harness_fail(file, line, "answer without clamped/unmatched arrays");
    size_t i;
    json_t *entry;
    json_array_foreach(nodes, i, entry)
    {
        json_t *matrix = json_object_get(entry, "matrix");
        json_t *position = json_object_get(entry, "position");
        if (json_array_size(matrix) != 16 || json_array_size(position) != 3 ||
            json_array_size(json_object_get(entry, "rotation")) != 4 ||
            json_array_size(json_object_get(entry, "scale")) != 9) {
            harness_fail(file, line, "node %zu: matrix/position/rotation/scale sizes wrong", i);
            continue;
        }
        for (int k = 0; k < 3; k++)
            if (api_json_at(matrix, (size_t)(12 + k)) != api_json_at(position, (size_t)k))
                harness_fail(file, line, "node %zu: matrix[%d] != position[%d]", i, 12 + k, k);
        if (api_json_at(matrix, 3) != 0 || api_json_at(matrix, 7) != 0 ||
            api_json_at(matrix, 11) != 0 || api_json_at(matrix, 15) != 1)
            harness_fail(file, line, "node %zu: bottom row of matrix is not 0 0 0 1", i);
        if (api_json_str(entry, "uri") == NULL || api_json_str(entry, "id") == NULL ||
            api_json_str(entry, "name") == NULL || api_json_str(entry, "type") == NULL)
            harness_fail(file, line, "node %zu: uri/id/name/type missing", i);
        /* Parents before children. */
        const char *parent = api_json_str(entry, "parent");
        if (parent != NULL) {
            long at = answer_index(answer, parent);
            if (at >= (long)i)
                harness_fail(file, line, "node %zu comes before its parent %s (at %ld)", i,
                             parent, at);
        }
    }
}
#define CHECK_SHAPE(answer) check_answer_shape_at((answer), __FILE__, __LINE__)

/* POSTs a transform request; returns the answer (new) on 200, else NULL after a failure. */
static json_t *transform_at(const struct api_server *s, const char *request_text,
                            const char *file, int line)
{
    struct api_response r;
    api_post_text(s, "/v1/transforms", request_text, &r);
    json_t *answer = NULL;
    if (r.status != 200 || !json_is_object(r.json)) {
        harness_fail(file, line, "POST /v1/transforms %s: %s", request_text, api_describe(&r));
    } else {
        answer = json_incref(r.json);
        check_answer_shape_at(answer, file, line);
    }
    api_response_free(&r);
    return answer;
}
#define TRANSFORM(s, text) transform_at((s), (text), __FILE__, __LINE__)

static int put_bytes(const struct api_server *s, const char *url, const void *data, size_t len,
                     struct api_response *r)
{
    return api_put(s, url, data, len, r);
}

/* PUTs a fixture and checks the answer status. */
static void put_fixture_at(const struct api_server *s, const char *url, const char *name,
                           long status, const char *file, int line)
{
    size_t len = 0;
    char *data = fixture(name, &len);
    if (data == NULL)
        return;
    struct api_response r;
    put_bytes(s, url, data, len, &r);
    if (r.status != status)
        harness_fail(file, line, "PUT %s (%s): expected %ld, got %s", url, name, status,
                     api_describe(&r));
    api_response_free(&r);
    free(data);
}
#define PUT_FIXTURE(s, url, name, status) put_fixture_at((s), (url), (name), (status), __FILE__, __LINE__)

static json_t *get_json_at(const struct api_server *s, const char *path, const char *file,
                           int line)
{
    struct api_response r;
    api_get(s, path, &r);
    json_t *out = NULL;
    if (r.status != 200 || !json_is_object(r.json))
        harness_fail(file, line, "GET %s: %s", path, api_describe(&r));
    else
        out = json_incref(r.json);
    api_response_free(&r);
    return out;
}
#define GET_JSON(s, path) get_json_at((s), (path), __FILE__, __LINE__)

/* Everything a failed write must leave as it was: the file list, the file's
 * metadata, its nodes, and the unresolved references. */
static char *snapshot(const struct api_server *s, const char *file_url)
{
    const char *paths[4];
    char nodes_url[1024];
    snprintf(nodes_url, sizeof nodes_url, "%s/nodes", file_url);
    paths[0] = "/v1/files";
    paths[1] = file_url;
    paths[2] = nodes_url;
    paths[3] = "/v1/unresolved";
    size_t cap = 1 << 16, used = 0;
    char *out = malloc(cap);
    if (out == NULL)
        return NULL;
    out[0] = '\0';
    for (int i = 0; i < 4; i++) {
        struct api_response r;
        api_get(s, paths[i], &r);
        char *text = r.json != NULL ? dump(r.json) : strdup(r.body ? r.body : "");
        size_t need = strlen(paths[i]) + strlen(text) + 32;
        if (used + need >= cap) {
            while (used + need >= cap)
                cap *= 2;
            char *bigger = realloc(out, cap);
            if (bigger == NULL) {
                free(text);
                api_response_free(&r);
                break;
            }
            out = bigger;
        }
        used += (size_t)snprintf(out + used, cap - used, "%s %ld %s\n", paths[i], r.status, text);
        free(text);
        api_response_free(&r);
    }
    return out;
}

#define CHECK_SNAPSHOT(s, url, before, what)                                               \
    do {                                                                                   \
        char *after_ = snapshot((s), (url));                                               \
        CHECK_MSG(after_ != NULL && (before) != NULL && strcmp(after_, (before)) == 0,     \
                  "%s changed the cache:\nbefore: %s\nafter:  %s", (what),                  \
                  (before) ? (before) : "", after_ ? after_ : "");                         \
        free(after_);                                                                      \
    } while (0)

/* The figure fixture with node_library[index][key] set to `value` (stolen). */
static char *figure_with(size_t index, const char *key, json_t *value)
{
    json_t *doc = fixture_json("api_figure.dsf");
    if (doc == NULL) {
        json_decref(value);
        return NULL;
    }
    json_t *node = json_array_get(json_object_get(doc, "node_library"), index);
    if (value == NULL)
        json_object_del(node, key);
    else
        json_object_set_new(node, key, value);
    char *text = dump(doc);
    json_decref(doc);
    return text;
}

/* Builds "/v1/transforms?" from key/value pairs (NULL-terminated), escaped. */
static char *transforms_query(const char *const *pairs)
{
    size_t cap = 8192, used = 0;
    char *out = malloc(cap);
    if (out == NULL)
        return NULL;
    used = (size_t)snprintf(out, cap, "/v1/transforms");
    for (int i = 0; pairs[i] != NULL; i += 2) {
        char *k = api_escape(pairs[i]);
        char *v = pairs[i + 1] != NULL ? api_escape(pairs[i + 1]) : NULL;
        used += (size_t)snprintf(out + used, cap - used, "%c%s%s%s", i == 0 ? '?' : '&',
                                 k ? k : "", v ? "=" : "", v ? v : "");
        free(k);
        free(v);
    }
    return out;
}

/* Compares two answers' nodes on id, matrix, position, rotation, scale (exact). */
static void check_same_transforms_at(const json_t *a, const json_t *b, const char *what,
                                     const char *file, int line)
{
    json_t *na = json_object_get(a, "nodes"), *nb = json_object_get(b, "nodes");
    if (json_array_size(na) != json_array_size(nb) || json_array_size(na) == 0) {
        harness_fail(file, line, "%s: %zu nodes vs %zu", what, json_array_size(na),
                     json_array_size(nb));
        return;
    }
    static const char *const members[] = {"id", "name", "type", "matrix", "position",
                                          "rotation", "scale", NULL};
    for (size_t i = 0; i < json_array_size(na); i++) {
        for (int m = 0; members[m] != NULL; m++) {
            json_t *x = json_object_get(json_array_get(na, i), members[m]);
            json_t *y = json_object_get(json_array_get(nb, i), members[m]);
            if (x == NULL || !json_equal(x, y)) {
                char *tx = x ? dump(x) : NULL, *ty = y ? dump(y) : NULL;
                harness_fail(file, line, "%s: node %zu %s differs: %s vs %s", what, i,
                             members[m], tx ? tx : "(none)", ty ? ty : "(none)");
                free(tx);
                free(ty);
                return;
            }
        }
    }
}
#define CHECK_SAME_TRANSFORMS(a, b, what) check_same_transforms_at((a), (b), (what), __FILE__, __LINE__)

/* ==== ingest ==== */

TEST(put_created_unchanged_replaced)
{
    struct api_server s;
    if (!start(&s, NULL))
        return;
    size_t len = 0;
    char *v1 = fixture("api_figure.dsf", &len);
    char sha1[65], sha2[65];
    sha256_hex(v1, len, sha1);

    struct api_response r;
    put_bytes(&s, FIGURE_URL, v1, len, &r);
    CHECK_OK(r, 201);
    CHECK_STR(api_json_str(r.json, "uri"), FIGURE_PATH);
    CHECK_STR(api_json_str(r.json, "path"), FIGURE_PATH);
    CHECK_STR(api_json_str(r.json, "sha256"), sha1);
    CHECK_INT(api_json_num(r.json, "bytes"), len);
    CHECK_STR(api_json_str(r.json, "status"), "created");
    CHECK_INT(api_json_num(r.json, "nodes"), 3);
    CHECK(json_is_array(json_object_get(r.json, "unresolved")));
    CHECK_INT(json_array_size(json_object_get(r.json, "unresolved")), 0);
    CHECK(r.has_request_id);
    api_response_free(&r);

    put_bytes(&s, FIGURE_URL, v1, len, &r);
    CHECK_OK(r, 200);
    CHECK_STR(api_json_str(r.json, "status"), "unchanged");
    CHECK_STR(api_json_str(r.json, "sha256"), sha1);
    CHECK_INT(api_json_num(r.json, "nodes"), 3);
    api_response_free(&r);

    /* Version 2: B goes, C arrives, A moves up. */
    json_t *doc = fixture_json("api_figure.dsf");
    json_t *library = json_object_get(doc, "node_library");
    json_t *c = json_deep_copy(json_array_get(library, 2));
    json_object_set_new(c, "id", json_string("C"));
    json_object_set_new(c, "name", json_string("C"));
    json_array_remove(library, 2);
    json_array_append_new(library, c);
    json_t *a_center_y = json_array_get(json_object_get(json_array_get(library, 1), "center_point"), 1);
    json_object_set_new(a_center_y, "value", json_integer(110));
    char *v2 = dump(doc);
    json_decref(doc);
    sha256_hex(v2, strlen(v2), sha2);
    put_bytes(&s, FIGURE_URL, v2, strlen(v2), &r);
    CHECK_OK(r, 200);
    CHECK_STR(api_json_str(r.json, "status"), "replaced");
    CHECK_STR(api_json_str(r.json, "sha256"), sha2);
    CHECK_INT(api_json_num(r.json, "bytes"), strlen(v2));
    CHECK_INT(api_json_num(r.json, "nodes"), 3);
    api_response_free(&r);

    json_t *nodes = GET_JSON(&s, FIGURE_URL "/nodes");
    json_t *list = json_object_get(nodes, "nodes");
    CHECK_INT(json_array_size(list), 3);
    CHECK_STR(api_json_str(json_array_get(list, 0), "id"), "F");
    CHECK_STR(api_json_str(json_array_get(list, 1), "id"), "A");
    CHECK_STR(api_json_str(json_array_get(list, 2), "id"), "C");
    CHECK_STR(api_json_str(json_array_get(list, 2), "uri"), FIGURE_PATH "#C");
    CHECK_STR(api_json_str(json_array_get(list, 0), "type"), "figure");
    CHECK_STR(api_json_str(json_array_get(list, 0), "label"), "Figure F");
    CHECK_STR(api_json_str(json_array_get(list, 1), "parent"), "#F");
    CHECK(json_is_null(json_object_get(nodes, "next")));
    json_decref(nodes);

    json_t *meta = GET_JSON(&s, FIGURE_URL);
    CHECK_STR(api_json_str(meta, "sha256"), sha2);
    CHECK_INT(api_json_num(meta, "nodes"), 3);
    CHECK_STR(api_json_str(meta, "encoding"), "plain");
    json_decref(meta);

    char *q = api_escape(FIGURE_PATH "#B");
    char url[512];
    snprintf(url, sizeof url, "/v1/nodes?uri=%s", q);
    free(q);
    api_get(&s, url, &r);
    CHECK_PROBLEM(r, 404, "node-not-found");
    api_response_free(&r);

    json_t *answer = TRANSFORM(&s, "{\"figure\": \"" FIGURE_URI "\"}");
    CHECK_INT(json_array_size(json_object_get(answer, "nodes")), 3);
    CHECK(answer_node(answer, "B") == NULL);
    CHECK(answer_node(answer, "C") != NULL);
    CHECK_POS(answer_node(answer, "A"), 0, 110, 0);
    json_decref(answer);

    json_t *files = GET_JSON(&s, "/v1/files");
    CHECK_INT(json_array_size(json_object_get(files, "files")), 1);
    json_decref(files);

    /* And back to version 1. */
    put_bytes(&s, FIGURE_URL, v1, len, &r);
    CHECK_OK(r, 200);
    CHECK_STR(api_json_str(r.json, "status"), "replaced");
    api_response_free(&r);
    nodes = GET_JSON(&s, FIGURE_URL "/nodes");
    CHECK_STR(api_json_str(json_array_get(json_object_get(nodes, "nodes"), 2), "id"), "B");
    json_decref(nodes);

    free(v1);
    free(v2);
    api_server_cleanup(&s);
}

TEST(put_percent_encoded_and_case_insensitive_paths)
{
    struct api_server s;
    if (!start(&s, NULL))
        return;
    size_t len = 0;
    char *data = fixture("api_figure.dsf", &len);
    struct api_response r;

    put_bytes(&s, "/v1/files/data/Daz%203D/Genesis%209/Base/Test.dsf", data, len, &r);
    CHECK_OK(r, 201);
    CHECK_STR(api_json_str(r.json, "uri"), "/data/Daz%203D/Genesis%209/Base/Test.dsf");
    CHECK_STR(api_json_str(r.json, "path"), "/data/Daz 3D/Genesis 9/Base/Test.dsf");
    api_response_free(&r);

    /* Other case, same file. */
    api_get(&s, "/v1/files/data/daz%203d/GENESIS%209/base/TEST.DSF", &r);
    CHECK_OK(r, 200);
    CHECK_STR(api_json_str(r.json, "path"), "/data/Daz 3D/Genesis 9/Base/Test.dsf");
    CHECK_STR(api_json_str(r.json, "uri"), "/data/Daz%203D/Genesis%209/Base/Test.dsf");
    api_response_free(&r);

    json_t *nodes = GET_JSON(&s, "/v1/files/DATA/daz%203D/genesis%209/Base/test.dsf/nodes");
    CHECK_STR(api_json_str(json_array_get(json_object_get(nodes, "nodes"), 1), "uri"),
              "/data/Daz%203D/Genesis%209/Base/Test.dsf#A");
    json_decref(nodes);

    /* The same bytes under another case are the same file, unchanged. */
    put_bytes(&s, "/v1/files/data/daz%203d/genesis%209/base/test.dsf", data, len, &r);
    CHECK_OK(r, 200);
    CHECK_STR(api_json_str(r.json, "status"), "unchanged");
    CHECK_STR(api_json_str(r.json, "path"), "/data/Daz 3D/Genesis 9/Base/Test.dsf");
    api_response_free(&r);

    json_t *answer = TRANSFORM(&s, "{\"figure\": \"/data/daz%203d/genesis%209/base/test.dsf#F\","
                                   " \"channels\": {\"A?rotation/z\": 90}}");
    CHECK_STR(api_json_str(answer_node(answer, "F"), "uri"),
              "/data/Daz%203D/Genesis%209/Base/Test.dsf#F");
    CHECK_STR(api_json_str(answer_node(answer, "B"), "parent"),
              "/data/Daz%203D/Genesis%209/Base/Test.dsf#A");
    CHECK_POS(answer_node(answer, "B"), -100, 100, 0);
    json_decref(answer);

    char *q = api_escape("/data/Daz%203D/Genesis%209/Base/Test.dsf#A");
    char url[1024];
    snprintf(url, sizeof url, "/v1/nodes?uri=%s", q);
    free(q);
    json_t *node = GET_JSON(&s, url);
    CHECK_STR(api_json_str(node, "uri"), "/data/Daz%203D/Genesis%209/Base/Test.dsf#A");
    CHECK_STR(api_json_str(node, "file"), "/data/Daz 3D/Genesis 9/Base/Test.dsf");
    CHECK_STR(api_json_str(node, "parent"), "/data/Daz%203D/Genesis%209/Base/Test.dsf#F");
    json_decref(node);

    /* A '#' in a file name travels as %23 and stays in the name. */
    put_bytes(&s, "/v1/files/data/x/a%23b.dsf", data, len, &r);
    CHECK_OK(r, 201);
    CHECK_STR(api_json_str(r.json, "path"), "/data/x/a#b.dsf");
    CHECK_STR(api_json_str(r.json, "uri"), "/data/x/a%23b.dsf");
    api_response_free(&r);
    api_get(&s, "/v1/files/data/X/A%23B.DSF", &r);
    CHECK_OK(r, 200);
    CHECK_STR(api_json_str(r.json, "path"), "/data/x/a#b.dsf");
    api_response_free(&r);
    nodes = GET_JSON(&s, "/v1/files/data/x/a%23b.dsf/nodes");
    CHECK_STR(api_json_str(json_array_get(json_object_get(nodes, "nodes"), 2), "uri"),
              "/data/x/a%23b.dsf#B");
    json_decref(nodes);
    q = api_escape("/data/x/a%23b.dsf#B");
    snprintf(url, sizeof url, "/v1/nodes?uri=%s", q);
    free(q);
    node = GET_JSON(&s, url);
    CHECK_STR(api_json_str(node, "id"), "B");
    CHECK_STR(api_json_str(node, "file"), "/data/x/a#b.dsf");
    json_decref(node);
    answer = TRANSFORM(&s, "{\"figure\": \"/data/x/a%23b.dsf#F\"}");
    CHECK_STR(api_json_str(answer_node(answer, "F"), "uri"), "/data/x/a%23b.dsf#F");
    CHECK_INT(json_array_size(json_object_get(answer, "nodes")), 3);
    json_decref(answer);

    json_t *files = GET_JSON(&s, "/v1/files");
    CHECK_INT(json_array_size(json_object_get(files, "files")), 2);
    json_decref(files);
    free(data);
    api_server_cleanup(&s);
}

TEST(post_takes_path_from_asset_id)
{
    struct api_server s;
    if (!start(&s, NULL))
        return;
    json_t *doc = fixture_json("api_figure.dsf");
    json_object_set_new(json_object_get(doc, "asset_info"), "id",
                        json_string("/data/Daz%203D/Posted/Posted%20Figure%23x.dsf"));
    char *text = dump(doc);
    struct api_response r;
    api_post_text(&s, "/v1/files", text, &r);
    CHECK_OK(r, 201);
    CHECK_STR(api_json_str(r.json, "path"), "/data/Daz 3D/Posted/Posted Figure#x.dsf");
    CHECK_STR(api_json_str(r.json, "uri"), "/data/Daz%203D/Posted/Posted%20Figure%23x.dsf");
    CHECK_STR(api_json_str(r.json, "status"), "created");
    CHECK_INT(api_json_num(r.json, "nodes"), 3);
    api_response_free(&r);

    json_t *meta = GET_JSON(&s, "/v1/files/data/daz%203d/posted/posted%20figure%23X.dsf");
    CHECK_STR(api_json_str(meta, "asset_id"), "/data/Daz%203D/Posted/Posted%20Figure%23x.dsf");
    CHECK_STR(api_json_str(meta, "asset_type"), "figure");
    CHECK_STR(api_json_str(meta, "file_version"), "0.6.0.0");
    json_decref(meta);

    api_post_text(&s, "/v1/files", text, &r);
    CHECK_OK(r, 200);
    CHECK_STR(api_json_str(r.json, "status"), "unchanged");
    api_response_free(&r);

    /* Without asset_info.id there is no path: 400, and nothing changes. */
    const char *url = "/v1/files/data/Daz%203D/Posted/Posted%20Figure%23x.dsf";
    char *before = snapshot(&s, url);
    json_object_del(json_object_get(doc, "asset_info"), "id");
    char *no_id = dump(doc);
    api_post_text(&s, "/v1/files", no_id, &r);
    CHECK_PROBLEM(r, 400, "missing-asset-id");
    CHECK_FIELD(r, "/asset_info/id");
    api_response_free(&r);
    json_object_set_new(json_object_get(doc, "asset_info"), "id", json_string(""));
    char *empty_id = dump(doc);
    api_post_text(&s, "/v1/files", empty_id, &r);
    CHECK_PROBLEM(r, 400, "missing-asset-id");
    api_response_free(&r);
    CHECK_SNAPSHOT(&s, url, before, "POST without asset_info.id");

    free(before);
    free(no_id);
    free(empty_id);
    free(text);
    json_decref(doc);
    api_server_cleanup(&s);
}

TEST(gzip_zlib_and_bom_twins_answer_alike)
{
    struct api_server s;
    if (!start(&s, NULL))
        return;
    size_t len = 0, gz_len = 0, zl_len = 0, gzbom_len = 0;
    char *plain = fixture("api_figure.dsf", &len);
    unsigned char *gz = api_deflate(plain, len, 31, &gz_len);
    unsigned char *zl = api_deflate(plain, len, 15, &zl_len);
    char *bom = malloc(len + 3);
    memcpy(bom, "\xEF\xBB\xBF", 3);
    memcpy(bom + 3, plain, len);
    unsigned char *gzbom = api_deflate(bom, len + 3, 31, &gzbom_len);
    CHECK(gz != NULL && zl != NULL && gzbom != NULL);
    CHECK(gz[0] == 0x1f && gz[1] == 0x8b);
    CHECK(zl[0] == 0x78);

    struct {
        const char *name;
        const void *data;
        size_t len;
        const char *encoding;
    } twins[] = {
        {"plain", plain, len, "plain"},
        {"gzip", gz, gz_len, "gzip"},
        {"zlib", zl, zl_len, "zlib"},
        {"bom", bom, len + 3, "plain"},
        {"gzbom", gzbom, gzbom_len, "gzip"},
    };
    json_t *first = NULL;
    for (size_t i = 0; i < sizeof twins / sizeof twins[0]; i++) {
        char url[256], request[512], what[64];
        snprintf(url, sizeof url, "/v1/files/data/twins/%s.dsf", twins[i].name);
        struct api_response r;
        put_bytes(&s, url, twins[i].data, twins[i].len, &r);
        CHECK_OK(r, 201);
        CHECK_INT(api_json_num(r.json, "nodes"), 3);
        CHECK_INT(api_json_num(r.json, "bytes"), twins[i].len);
        api_response_free(&r);
        json_t *meta = GET_JSON(&s, url);
        CHECK_STR(api_json_str(meta, "encoding"), twins[i].encoding);
        CHECK_INT(api_json_num(meta, "inflated_bytes"), len);
        CHECK_INT(api_json_num(meta, "bytes"), twins[i].len);
        json_decref(meta);
        snprintf(request, sizeof request,
                 "{\"figure\": \"/data/twins/%s.dsf#F\", \"channels\": {\"A?rotation/z\": 90, "
                 "\"B?rotation/x\": 30, \"A?translation/x\": 1.25}}",
                 twins[i].name);
        json_t *answer = TRANSFORM(&s, request);
        if (answer == NULL)
            continue;
        snprintf(what, sizeof what, "%s vs plain", twins[i].name);
        if (first == NULL)
            first = answer;
        else {
            CHECK_SAME_TRANSFORMS(first, answer, what);
            json_decref(answer);
        }
    }
    json_decref(first);
    free(plain);
    free(gz);
    free(zl);
    free(bom);
    free(gzbom);
    api_server_cleanup(&s);
}

/* ==== errors ==== */

struct bad_body {
    const char *what;
    const void *data;
    size_t len;
    long status;
    const char *code;
    const char *field; /* or NULL */
};

static void send_bad_bodies(const struct api_server *s, const struct bad_body *cases,
                            size_t count, const char *before)
{
    for (size_t i = 0; i < count; i++) {
        struct api_response r;
        put_bytes(s, FIGURE_URL, cases[i].data, cases[i].len, &r);
        CHECK_MSG(r.status == cases[i].status, "%s: expected %ld, got %s", cases[i].what,
                  cases[i].status, api_describe(&r));
        CHECK_PROBLEM(r, cases[i].status, cases[i].code);
        if (cases[i].field != NULL)
            CHECK_FIELD(r, cases[i].field);
        api_response_free(&r);
        CHECK_SNAPSHOT(s, FIGURE_URL, before, cases[i].what);
    }
}

TEST(bad_bodies_are_problems_and_change_nothing)
{
    struct api_server s;
    if (!start(&s, NULL))
        return;
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    char *before = snapshot(&s, FIGURE_URL);

    size_t len = 0, gz_len = 0, zl_len = 0;
    char *plain = fixture("api_figure.dsf", &len);
    unsigned char *gz = api_deflate(plain, len, 31, &gz_len);
    unsigned char *zl = api_deflate(plain, len, 15, &zl_len);
    unsigned char *corrupt = malloc(gz_len);
    memcpy(corrupt, gz, gz_len);
    for (size_t i = 12; i < gz_len - 8 && i < 40; i++)
        corrupt[i] ^= 0x5a;

    json_t *missing_id = fixture_json("api_figure.dsf");
    json_object_del(json_array_get(json_object_get(missing_id, "node_library"), 1), "id");
    char *missing_id_text = dump(missing_id);
    json_decref(missing_id);
    char *empty_id = figure_with(1, "id", json_string(""));
    char *duplicate = figure_with(2, "id", json_string("A"));
    json_t *cycle = fixture_json("api_figure.dsf");
    json_object_set_new(json_array_get(json_object_get(cycle, "node_library"), 1), "parent",
                        json_string("#B"));
    char *cycle_text = dump(cycle);
    json_decref(cycle);
    char *self_parent = figure_with(2, "parent", json_string("#B"));
    char *bad_order = figure_with(1, "rotation_order", json_string("QQQ"));
    char *lower_order = figure_with(1, "rotation_order", json_string("yzx"));
    char *unknown_parent = figure_with(2, "parent", json_string("#Nope"));
    const char *not_json = "{\"file_version\": \"0.6.0.0\", \"asset_info\": oops}";
    const char *no_library = "{\"file_version\": \"0.6.0.0\", \"asset_info\": {\"id\": \"/x.dsf\"}}";
    const char *version_only = "{\"file_version\": \"0.6.0.0\", \"node_library\": []}";

    const struct bad_body cases[] = {
        {"not JSON", not_json, strlen(not_json), 400, "invalid-json", NULL},
        {"truncated gzip", gz, gz_len / 2, 400, "truncated-body", NULL},
        {"truncated zlib", zl, zl_len / 2, 400, "truncated-body", NULL},
        {"gzip without its trailer", gz, gz_len - 4, 400, "truncated-body", NULL},
        {"corrupt gzip", corrupt, gz_len, 400, "corrupt-body", NULL},
        {"empty body", "", 0, 400, "empty-body", NULL},
        {"not DSON: plain object", "{\"hello\": \"world\"}", 18, 422, "not-dson", NULL},
        {"not DSON: array", "[1, 2, 3]", 9, 422, "not-dson", NULL},
        {"not DSON: no library", no_library, strlen(no_library), 422, "not-dson", NULL},
        {"not DSON: file_version only", version_only, strlen(version_only), 422, "not-dson",
         NULL},
        {"not DSON: a JSON string", "\"text\"", 6, 422, "not-dson", NULL},
        {"node without id", missing_id_text, strlen(missing_id_text), 422, "node-missing-id",
         "/node_library/1"},
        {"node with empty id", empty_id, strlen(empty_id), 422, "node-missing-id",
         "/node_library/1"},
        {"duplicate node id", duplicate, strlen(duplicate), 422, "duplicate-node-id",
         "/node_library/2/id"},
        {"parent cycle", cycle_text, strlen(cycle_text), 422, "parent-cycle", NULL},
        {"own parent", self_parent, strlen(self_parent), 422, "parent-cycle", NULL},
        {"unknown rotation order", bad_order, strlen(bad_order), 422, "unknown-rotation-order",
         "/node_library/1/rotation_order"},
        {"lower-case rotation order", lower_order, strlen(lower_order), 422,
         "unknown-rotation-order", "/node_library/1/rotation_order"},
        {"unknown same-file parent", unknown_parent, strlen(unknown_parent), 422,
         "unknown-parent", "/node_library/2/parent"},
    };
    send_bad_bodies(&s, cases, sizeof cases / sizeof cases[0], before);

    /* invalid-json carries the byte offset (and line/column). */
    struct api_response r;
    put_bytes(&s, FIGURE_URL, not_json, strlen(not_json), &r);
    json_t *offset = json_object_get(r.json, "offset");
    CHECK_MSG(json_is_integer(offset) && json_integer_value(offset) >= 40 &&
                  json_integer_value(offset) <= (json_int_t)strlen(not_json),
              "invalid-json offset: %s", r.body);
    CHECK(json_is_integer(json_object_get(r.json, "line")));
    CHECK(json_is_integer(json_object_get(r.json, "column")));
    api_response_free(&r);

    /* The same documents POSTed (their asset_info.id is the same file). */
    api_post_text(&s, "/v1/files", duplicate, &r);
    CHECK_PROBLEM(r, 422, "duplicate-node-id");
    api_response_free(&r);
    api_post_text(&s, "/v1/files", cycle_text, &r);
    CHECK_PROBLEM(r, 422, "parent-cycle");
    api_response_free(&r);
    api_post(&s, "/v1/files", gz, gz_len / 2, &r);
    CHECK_PROBLEM(r, 400, "truncated-body");
    api_response_free(&r);
    CHECK_SNAPSHOT(&s, FIGURE_URL, before, "POSTed bad documents");

    free(before);
    free(plain);
    free(gz);
    free(zl);
    free(corrupt);
    free(missing_id_text);
    free(empty_id);
    free(duplicate);
    free(cycle_text);
    free(self_parent);
    free(bad_order);
    free(lower_order);
    free(unknown_parent);
    api_server_cleanup(&s);
}

TEST(wrong_field_types_are_422_with_the_pointer)
{
    struct api_server s;
    if (!start(&s, NULL))
        return;
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    char *before = snapshot(&s, FIGURE_URL);

    char *texts[9];
    texts[0] = figure_with(1, "rotation_order", json_integer(5));
    texts[1] = figure_with(1, "inherits_scale", json_string("yes"));
    texts[2] = figure_with(1, "center_point", json_object());
    texts[3] = figure_with(1, "center_point",
                           json_pack("[{s:s, s:s}]", "id", "x", "value", "x"));
    texts[4] = figure_with(1, "name", json_integer(3));
    texts[5] = figure_with(1, "label", json_array());
    texts[6] = figure_with(1, "parent", json_integer(7));
    texts[7] = figure_with(1, "general_scale", json_string("big"));
    texts[8] = figure_with(1, "rotation",
                           json_pack("[{s:s, s:i, s:s}]", "id", "x", "value", 1, "clamped", "no"));
    const struct bad_body cases[] = {
        {"rotation_order 5", texts[0], strlen(texts[0]), 422, "invalid-field-type",
         "/node_library/1/rotation_order"},
        {"inherits_scale \"yes\"", texts[1], strlen(texts[1]), 422, "invalid-field-type",
         "/node_library/1/inherits_scale"},
        {"center_point {}", texts[2], strlen(texts[2]), 422, "invalid-field-type",
         "/node_library/1/center_point"},
        {"channel value \"x\"", texts[3], strlen(texts[3]), 422, "invalid-field-type",
         "/node_library/1/center_point/0/value"},
        {"name 3", texts[4], strlen(texts[4]), 422, "invalid-field-type",
         "/node_library/1/name"},
        {"label []", texts[5], strlen(texts[5]), 422, "invalid-field-type",
         "/node_library/1/label"},
        {"parent 7", texts[6], strlen(texts[6]), 422, "invalid-field-type",
         "/node_library/1/parent"},
        {"general_scale \"big\"", texts[7], strlen(texts[7]), 422, "invalid-field-type",
         "/node_library/1/general_scale"},
        {"clamped \"no\"", texts[8], strlen(texts[8]), 422, "invalid-field-type",
         "/node_library/1/rotation/0/clamped"},
    };
    send_bad_bodies(&s, cases, sizeof cases / sizeof cases[0], before);
    for (int i = 0; i < 9; i++)
        free(texts[i]);
    free(before);
    api_server_cleanup(&s);
}

/* A document that inflates to `pad` spaces plus a little. */
static char *padded_document(size_t pad, size_t *len)
{
    const char *head = "{\"file_version\": \"0.6.0.0\", \"asset_info\": {\"id\": "
                       "\"/data/dsond/Test/F.dsf\"}, \"node_library\": [{\"id\": \"F\", "
                       "\"type\": \"figure\"}], \"pad\": \"";
    const char *tail = "\"}";
    size_t h = strlen(head), t = strlen(tail);
    char *doc = malloc(h + pad + t + 1);
    memcpy(doc, head, h);
    memset(doc + h, ' ', pad);
    memcpy(doc + h + pad, tail, t + 1);
    *len = h + pad + t;
    return doc;
}

TEST(size_limits_are_413_and_change_nothing)
{
    static const char *const args[] = {"--max-inflated-bytes", "1M", "--max-body-bytes", "256K",
                                       NULL};
    struct api_server s;
    if (!start(&s, args))
        return;
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    char *before = snapshot(&s, FIGURE_URL);

    size_t big_len = 0, gz_len = 0, zl_len = 0;
    char *big = padded_document((size_t)2 << 20, &big_len);
    unsigned char *gz = api_deflate(big, big_len, 31, &gz_len);
    unsigned char *zl = api_deflate(big, big_len, 15, &zl_len);
    CHECK(gz_len < 64 * 1024);

    struct api_response r;
    put_bytes(&s, FIGURE_URL, gz, gz_len, &r);
    CHECK_PROBLEM(r, 413, "inflated-too-large");
    api_response_free(&r);
    CHECK_SNAPSHOT(&s, FIGURE_URL, before, "gzip past max_inflated_bytes");
    put_bytes(&s, FIGURE_URL, zl, zl_len, &r);
    CHECK_PROBLEM(r, 413, "inflated-too-large");
    api_response_free(&r);
    api_post(&s, "/v1/files", gz, gz_len, &r);
    CHECK_PROBLEM(r, 413, "inflated-too-large");
    api_response_free(&r);
    CHECK_SNAPSHOT(&s, FIGURE_URL, before, "zlib past max_inflated_bytes");

    /* 300 KiB as received is past 256K: with a Content-Length, with
     * Expect: 100-continue, and chunked. */
    size_t plain_len = 0;
    char *plain = padded_document(300 * 1024, &plain_len);
    put_bytes(&s, FIGURE_URL, plain, plain_len, &r);
    CHECK_PROBLEM(r, 413, "body-too-large");
    api_response_free(&r);
    static const char *const expect[] = {"Expect: 100-continue", NULL};
    api_request(&s, "PUT", FIGURE_URL, plain, plain_len, expect, &r);
    CHECK_PROBLEM(r, 413, "body-too-large");
    api_response_free(&r);
    static const char *const chunked[] = {"Transfer-Encoding: chunked", NULL};
    api_request(&s, "PUT", FIGURE_URL, plain, plain_len, chunked, &r);
    CHECK_PROBLEM(r, 413, "body-too-large");
    api_response_free(&r);
    api_request(&s, "POST", "/v1/files", plain, plain_len, chunked, &r);
    CHECK_PROBLEM(r, 413, "body-too-large");
    api_response_free(&r);
    CHECK_SNAPSHOT(&s, FIGURE_URL, before, "bodies past max_body_bytes");

    /* Under both limits it is accepted: 900 KiB inflated, sent chunked. */
    size_t ok_len = 0, ok_gz_len = 0;
    char *ok = padded_document(900 * 1024, &ok_len);
    unsigned char *ok_gz = api_deflate(ok, ok_len, 31, &ok_gz_len);
    api_request(&s, "PUT", "/v1/files/data/dsond/Test/Padded.dsf", ok_gz, ok_gz_len, chunked, &r);
    CHECK_OK(r, 201);
    CHECK_INT(api_json_num(r.json, "nodes"), 1);
    api_response_free(&r);
    /* A body just under 256K, plain. */
    size_t near_len = 0;
    char *near = padded_document(250 * 1024, &near_len);
    put_bytes(&s, "/v1/files/data/dsond/Test/Near.dsf", near, near_len, &r);
    CHECK_OK(r, 201);
    api_response_free(&r);

    free(near);
    free(ok);
    free(ok_gz);
    free(plain);
    free(big);
    free(gz);
    free(zl);
    free(before);
    api_server_cleanup(&s);
}

TEST(unknown_routes_and_wrong_methods)
{
    struct api_server s;
    if (!start(&s, NULL))
        return;
    struct api_response r;
    static const char *const unknown[] = {"/nope", "/v1", "/v1/files/", "/v1/filesx",
                                          "/v1/transforms/x", "/v2/files", NULL};
    for (int i = 0; unknown[i] != NULL; i++) {
        api_get(&s, unknown[i], &r);
        CHECK_MSG(r.status == 404, "GET %s: %s", unknown[i], api_describe(&r));
        CHECK_PROBLEM(r, 404, "route-not-found");
        CHECK(!r.has_allow);
        api_response_free(&r);
    }
    static const struct {
        const char *method, *path, *allow;
    } wrong[] = {
        {"DELETE", "/v1/files", "GET, HEAD, POST, OPTIONS"},
        {"PUT", "/v1/files", "GET, HEAD, POST, OPTIONS"},
        {"PATCH", "/v1/transforms", "GET, HEAD, POST, OPTIONS"},
        {"DELETE", "/v1/transforms", "GET, HEAD, POST, OPTIONS"},
        {"POST", "/v1/nodes", "GET, HEAD, OPTIONS"},
        {"POST", "/v1/unresolved", "GET, HEAD, OPTIONS"},
        {"PUT", "/healthz", "GET, HEAD, OPTIONS"},
        {"POST", "/v1/files/data/x.dsf", "GET, HEAD, PUT, DELETE, OPTIONS"},
        {"PATCH", "/v1/files/data/x.dsf", "GET, HEAD, PUT, DELETE, OPTIONS"},
    };
    for (size_t i = 0; i < sizeof wrong / sizeof wrong[0]; i++) {
        api_request(&s, wrong[i].method, wrong[i].path, NULL, 0, NULL, &r);
        CHECK_MSG(r.status == 405, "%s %s: %s", wrong[i].method, wrong[i].path,
                  api_describe(&r));
        CHECK_PROBLEM(r, 405, "method-not-allowed");
        CHECK_MSG(r.has_allow && strcmp(r.allow, wrong[i].allow) == 0,
                  "%s %s: Allow \"%s\", expected \"%s\"", wrong[i].method, wrong[i].path,
                  r.allow, wrong[i].allow);
        api_response_free(&r);
    }

    json_t *index = GET_JSON(&s, "/");
    CHECK_STR(api_json_str(index, "service"), "dsond");
    CHECK(json_array_size(json_object_get(index, "routes")) > 5);
    json_decref(index);
    json_t *health = GET_JSON(&s, "/healthz");
    CHECK_STR(api_json_str(health, "status"), "ok");
    json_decref(health);
    json_t *ready = GET_JSON(&s, "/readyz");
    CHECK_STR(api_json_str(ready, "status"), "ready");
    json_decref(ready);
    api_request(&s, "HEAD", "/healthz", NULL, 0, NULL, &r);
    CHECK_STATUS(r, 200);
    api_response_free(&r);
    api_server_cleanup(&s);
}

TEST(unknown_file_and_node_are_404)
{
    struct api_server s;
    if (!start(&s, NULL))
        return;
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    struct api_response r;
    char url[1024];

    char *q = api_escape("/data/none/Nope.dsf#A");
    snprintf(url, sizeof url, "/v1/nodes?uri=%s", q);
    free(q);
    api_get(&s, url, &r);
    CHECK_PROBLEM(r, 404, "file-not-found");
    api_response_free(&r);
    q = api_escape(FIGURE_PATH "#Nope");
    snprintf(url, sizeof url, "/v1/nodes?uri=%s", q);
    free(q);
    api_get(&s, url, &r);
    CHECK_PROBLEM(r, 404, "node-not-found");
    api_response_free(&r);
    api_get(&s, "/v1/nodes", &r);
    CHECK_PROBLEM(r, 400, "invalid-parameter");
    CHECK_FIELD(r, "uri");
    api_response_free(&r);

    static const struct {
        const char *request, *code;
    } posts[] = {
        {"{\"figure\": \"/data/none/Nope.dsf#F\"}", "file-not-found"},
        {"{\"figure\": \"" FIGURE_PATH "#Nope\"}", "node-not-found"},
        {"{\"nodes\": [\"" FIGURE_PATH "#Nope\"]}", "node-not-found"},
        {"{\"nodes\": [\"/data/none/Nope.dsf#B\"]}", "file-not-found"},
        {"{\"figure\": \"" FIGURE_URI "\", \"nodes\": [\"#Nope\"]}", "node-not-found"},
    };
    for (size_t i = 0; i < sizeof posts / sizeof posts[0]; i++) {
        api_post_text(&s, "/v1/transforms", posts[i].request, &r);
        CHECK_MSG(r.status == 404, "%s: %s", posts[i].request, api_describe(&r));
        CHECK_PROBLEM(r, 404, posts[i].code);
        api_response_free(&r);
    }
    const char *get_file[] = {"figure", "/data/none/Nope.dsf#F", NULL};
    char *path = transforms_query(get_file);
    api_get(&s, path, &r);
    CHECK_PROBLEM(r, 404, "file-not-found");
    api_response_free(&r);
    free(path);
    const char *get_node[] = {"node", FIGURE_PATH "#Nope", NULL};
    path = transforms_query(get_node);
    api_get(&s, path, &r);
    CHECK_PROBLEM(r, 404, "node-not-found");
    api_response_free(&r);
    free(path);

    api_get(&s, "/v1/files/data/none/Nope.dsf", &r);
    CHECK_PROBLEM(r, 404, "file-not-found");
    api_response_free(&r);
    api_get(&s, "/v1/files/data/none/Nope.dsf/nodes", &r);
    CHECK_PROBLEM(r, 404, "file-not-found");
    api_response_free(&r);
    api_delete(&s, "/v1/files/data/none/Nope.dsf", &r);
    CHECK_PROBLEM(r, 404, "file-not-found");
    api_response_free(&r);
    api_server_cleanup(&s);
}

static bool unresolved_lists(const json_t *list, const char *from, const char *target)
{
    size_t i;
    json_t *entry;
    json_array_foreach(list, i, entry)
    {
        const char *f = api_json_str(entry, "from"), *t = api_json_str(entry, "target"),
                   *field = api_json_str(entry, "field");
        if (f && t && field && strcmp(f, from) == 0 && strcmp(t, target) == 0 &&
            strcmp(field, "parent") == 0)
            return true;
    }
    return false;
}

TEST(unresolved_parent_is_409_until_the_file_arrives)
{
    struct api_server s;
    if (!start(&s, NULL))
        return;
    const char *from = "/data/dsond/Test/Child.dsf#root";
    const char *target = "/data/other/Missing.dsf#hip";
    size_t len = 0;
    char *child = fixture("api_child.dsf", &len);
    struct api_response r;
    put_bytes(&s, "/v1/files/data/dsond/Test/Child.dsf", child, len, &r);
    CHECK_OK(r, 201);
    json_t *unresolved = json_object_get(r.json, "unresolved");
    CHECK_INT(json_array_size(unresolved), 1);
    CHECK_MSG(unresolved_lists(unresolved, from, target), "ingest answer: %s", r.body);
    api_response_free(&r);

    json_t *meta = GET_JSON(&s, "/v1/files/data/dsond/Test/Child.dsf");
    CHECK_MSG(unresolved_lists(json_object_get(meta, "unresolved"), from, target),
              "file metadata lacks the unresolved parent");
    CHECK_INT(json_array_size(json_object_get(meta, "unresolved")), 1);
    json_decref(meta);
    json_t *all = GET_JSON(&s, "/v1/unresolved");
    CHECK_MSG(unresolved_lists(json_object_get(all, "unresolved"), from, target),
              "GET /v1/unresolved lacks it");
    CHECK_INT(json_array_size(json_object_get(all, "unresolved")), 1);
    json_decref(all);

    static const char *const queries[] = {
        "{\"figure\": \"/data/dsond/Test/Child.dsf#root\"}",
        "{\"nodes\": [\"/data/dsond/Test/Child.dsf#kid\"]}",
        "{\"figure\": \"/data/dsond/Test/Child.dsf#root\", \"nodes\": [\"#kid\"]}",
    };
    const char *get_pairs[] = {"figure", "/data/dsond/Test/Child.dsf#root", NULL};
    char *get_path = transforms_query(get_pairs);
    for (size_t i = 0; i < 3; i++) {
        api_post_text(&s, "/v1/transforms", queries[i], &r);
        CHECK_PROBLEM(r, 409, "unresolved-parent");
        json_t *missing = json_object_get(r.json, "missing");
        CHECK_MSG(json_array_size(missing) == 1 &&
                      strcmp(json_string_value(json_array_get(missing, 0)), target) == 0,
                  "%s: missing: %s", queries[i], r.body);
        api_response_free(&r);
    }
    api_get(&s, get_path, &r);
    CHECK_PROBLEM(r, 409, "unresolved-parent");
    api_response_free(&r);

    /* The missing file arrives: the same query answers. */
    PUT_FIXTURE(&s, "/v1/files/data/other/Missing.dsf", "api_missing.dsf", 201);
    all = GET_JSON(&s, "/v1/unresolved");
    CHECK_INT(json_array_size(json_object_get(all, "unresolved")), 0);
    json_decref(all);
    meta = GET_JSON(&s, "/v1/files/data/dsond/Test/Child.dsf");
    CHECK_INT(json_array_size(json_object_get(meta, "unresolved")), 0);
    json_decref(meta);
    json_t *answer = TRANSFORM(&s, queries[0]);
    CHECK_INT(json_array_size(json_object_get(answer, "nodes")), 2);
    CHECK_POS(answer_node(answer, "root"), 3, 10, 0);
    CHECK_POS(answer_node(answer, "kid"), 3, 20, 0);
    CHECK_STR(api_json_str(answer_node(answer, "root"), "parent"), target);
    json_decref(answer);
    answer = TRANSFORM(&s, queries[1]);
    CHECK_INT(json_array_size(json_object_get(answer, "nodes")), 1);
    CHECK_POS(answer_node(answer, "kid"), 3, 20, 0);
    json_decref(answer);
    /* A channel key of the other file's node, through the child's query. */
    answer = TRANSFORM(&s, "{\"nodes\": [\"/data/dsond/Test/Child.dsf#kid\"], \"channels\": "
                           "{\"/data/other/Missing.dsf#hip?translation/x\": 7}}");
    CHECK_POS(answer_node(answer, "kid"), 7, 20, 0);
    CHECK_INT(json_array_size(json_object_get(answer, "unmatched")), 0);
    json_decref(answer);
    api_get(&s, get_path, &r);
    CHECK_OK(r, 200);
    api_response_free(&r);

    /* It goes again: 409 again. */
    api_delete(&s, "/v1/files/data/other/Missing.dsf", &r);
    CHECK_OK(r, 200);
    CHECK_STR(api_json_str(r.json, "status"), "deleted");
    CHECK_STR(api_json_str(r.json, "path"), "/data/other/Missing.dsf");
    CHECK_INT(api_json_num(r.json, "nodes"), 2);
    api_response_free(&r);
    api_get(&s, "/v1/files/data/other/Missing.dsf", &r);
    CHECK_PROBLEM(r, 404, "file-not-found");
    api_response_free(&r);
    api_post_text(&s, "/v1/transforms", queries[0], &r);
    CHECK_PROBLEM(r, 409, "unresolved-parent");
    CHECK_STR(json_string_value(json_array_get(json_object_get(r.json, "missing"), 0)), target);
    api_response_free(&r);
    all = GET_JSON(&s, "/v1/unresolved");
    CHECK_MSG(unresolved_lists(json_object_get(all, "unresolved"), from, target),
              "unresolved again after the delete");
    json_decref(all);

    free(get_path);
    free(child);
    api_server_cleanup(&s);
}

/* ==== transforms ==== */

TEST(transforms_worked_example)
{
    struct api_server s;
    if (!start(&s, NULL))
        return;
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    json_t *answer = TRANSFORM(&s, "{\"figure\": \"" FIGURE_URI "\", "
                                   "\"channels\": {\"A?rotation/z\": 90}}");
    json_t *nodes = json_object_get(answer, "nodes");
    CHECK_INT(json_array_size(nodes), 3);
    CHECK_STR(api_json_str(json_array_get(nodes, 0), "id"), "F");
    CHECK_STR(api_json_str(json_array_get(nodes, 1), "id"), "A");
    CHECK_STR(api_json_str(json_array_get(nodes, 2), "id"), "B");
    json_t *f = answer_node(answer, "F"), *a = answer_node(answer, "A"),
           *b = answer_node(answer, "B");
    CHECK(json_is_null(json_object_get(f, "parent")));
    CHECK_STR(api_json_str(f, "uri"), FIGURE_URI);
    CHECK_STR(api_json_str(f, "type"), "figure");
    CHECK_STR(api_json_str(a, "parent"), FIGURE_URI);
    CHECK_STR(api_json_str(b, "parent"), FIGURE_PATH "#A");
    CHECK_STR(api_json_str(b, "type"), "bone");
    CHECK_VEC(json_object_get(f, "matrix"), 1e-12, "F matrix", 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1,
              0, 0, 0, 0, 1);
    CHECK_POS(f, 0, 0, 0);
    CHECK_QUAT(f, 0, 0);
    CHECK_SCALE(f, 1);
    CHECK_POS(a, 0, 100, 0);
    CHECK_SCALE(a, 2);
    CHECK_VEC(json_object_get(a, "rotation"), 1e-12, "A rotation", 0, 0, SQRT_HALF, SQRT_HALF);
    CHECK_VEC(json_object_get(a, "matrix"), 1e-12, "A matrix", 0, 2, 0, 0, -2, 0, 0, 0, 0, 0, 2,
              0, 0, 100, 0, 1);
    CHECK_POS(b, -100, 100, 0);
    CHECK_SCALE(b, 1);
    CHECK_VEC(json_object_get(b, "rotation"), 1e-12, "B rotation", 0, 0, SQRT_HALF, SQRT_HALF);
    CHECK_VEC(json_object_get(b, "matrix"), 1e-12, "B matrix", 0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 1,
              0, -100, 100, 0, 1);
    CHECK_INT(json_array_size(json_object_get(answer, "clamped")), 0);
    CHECK_INT(json_array_size(json_object_get(answer, "unmatched")), 0);
    json_decref(answer);

    /* At rest: B sits 50 above A, doubled by A's scale. */
    answer = TRANSFORM(&s, "{\"figure\": \"" FIGURE_URI "\"}");
    CHECK_POS(answer_node(answer, "A"), 0, 100, 0);
    CHECK_QUAT(answer_node(answer, "A"), 2, 0);
    CHECK_POS(answer_node(answer, "B"), 0, 200, 0);
    CHECK_SCALE(answer_node(answer, "B"), 1);
    json_decref(answer);

    /* "channels": {} and clamp/strict flags are accepted. */
    answer = TRANSFORM(&s, "{\"figure\": \"" FIGURE_URI "\", \"channels\": {}, \"clamp\": true, "
                           "\"strict\": true}");
    CHECK_INT(json_array_size(json_object_get(answer, "nodes")), 3);
    json_decref(answer);

    /* A figure below the top: its subtree only. */
    answer = TRANSFORM(&s, "{\"figure\": \"" FIGURE_PATH "#A\", \"channels\": "
                           "{\"A?rotation/z\": 90}}");
    CHECK_INT(json_array_size(json_object_get(answer, "nodes")), 2);
    CHECK(answer_node(answer, "F") == NULL);
    CHECK_POS(answer_node(answer, "B"), -100, 100, 0);
    json_decref(answer);
    api_server_cleanup(&s);
}

TEST(transforms_nodes_and_figure_plus_nodes)
{
    struct api_server s;
    if (!start(&s, NULL))
        return;
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    json_t *answer = TRANSFORM(&s, "{\"nodes\": [\"" FIGURE_PATH "#B\"], "
                                   "\"channels\": {\"A?rotation/z\": 90}}");
    CHECK_INT(json_array_size(json_object_get(answer, "nodes")), 1);
    CHECK_POS(answer_node(answer, "B"), -100, 100, 0);
    CHECK_SCALE(answer_node(answer, "B"), 1);
    CHECK_INT(json_array_size(json_object_get(answer, "unmatched")), 0);
    json_decref(answer);

    answer = TRANSFORM(&s, "{\"figure\": \"" FIGURE_URI "\", \"nodes\": [\"#B\", \"" FIGURE_PATH
                           "#A\"], \"channels\": {\"A?rotation/z\": 90}}");
    json_t *nodes = json_object_get(answer, "nodes");
    CHECK_INT(json_array_size(nodes), 2);
    CHECK_STR(api_json_str(json_array_get(nodes, 0), "id"), "A");
    CHECK_STR(api_json_str(json_array_get(nodes, 1), "id"), "B");
    CHECK_POS(answer_node(answer, "A"), 0, 100, 0);
    CHECK_POS(answer_node(answer, "B"), -100, 100, 0);
    json_decref(answer);

    /* nodes alone, children listed first: answered parents first. */
    answer = TRANSFORM(&s, "{\"nodes\": [\"" FIGURE_PATH "#B\", \"" FIGURE_PATH "#F\"]}");
    nodes = json_object_get(answer, "nodes");
    CHECK_INT(json_array_size(nodes), 2);
    CHECK_STR(api_json_str(json_array_get(nodes, 0), "id"), "F");
    CHECK_STR(api_json_str(json_array_get(nodes, 1), "id"), "B");
    CHECK_POS(answer_node(answer, "B"), 0, 200, 0);
    json_decref(answer);

    /* Malformed requests. */
    static const struct {
        const char *body, *code, *field;
    } bad[] = {
        {"[]", "invalid-request", NULL},
        {"{}", "invalid-request", "figure"},
        {"{\"nodes\": []}", "invalid-request", "figure"},
        {"{\"figure\": 5}", "invalid-request", "figure"},
        {"{\"nodes\": \"" FIGURE_PATH "#B\"}", "invalid-request", "nodes"},
        {"{\"nodes\": [5]}", "invalid-request", "nodes"},
        {"{\"figure\": \"" FIGURE_URI "\", \"channels\": []}", "invalid-request", "channels"},
        {"{\"figure\": \"" FIGURE_URI "\", \"clamp\": \"no\"}", "invalid-request", "clamp"},
        {"{\"figure\": \"" FIGURE_URI "\", \"strict\": 1}", "invalid-request", "strict"},
        {"{\"figure\": \"" FIGURE_URI "\", \"bogus\": 1}", "invalid-request", "bogus"},
        {"{\"figure\": \"" FIGURE_PATH "\"}", "invalid-uri", "figure"},
        {"{\"figure\": \"#F\"}", "invalid-uri", "figure"},
        {"{\"figure\": \"" FIGURE_URI "\"", "invalid-json", NULL},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        struct api_response r;
        api_post_text(&s, "/v1/transforms", bad[i].body, &r);
        CHECK_MSG(r.status == 400, "%s: %s", bad[i].body, api_describe(&r));
        CHECK_PROBLEM(r, 400, bad[i].code);
        if (bad[i].field != NULL)
            CHECK_FIELD(r, bad[i].field);
        api_response_free(&r);
    }
    struct api_response r;
    api_request(&s, "POST", "/v1/transforms", NULL, 0, NULL, &r);
    CHECK_PROBLEM(r, 400, "invalid-request");
    api_response_free(&r);
    api_server_cleanup(&s);
}

TEST(transforms_get_matches_post)
{
    struct api_server s;
    if (!start(&s, NULL))
        return;
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    static const struct {
        const char *post;
        const char *pairs[12];
    } cases[] = {
        {"{\"figure\": \"" FIGURE_URI "\", \"channels\": {\"A?rotation/z\": 90}}",
         {"figure", FIGURE_URI, "A?rotation/z", "90", NULL}},
        {"{\"nodes\": [\"" FIGURE_PATH "#B\"], \"channels\": {\"A?rotation/z\": 90}}",
         {"node", FIGURE_PATH "#B", "A?rotation/z", "90", NULL}},
        {"{\"figure\": \"" FIGURE_URI "\", \"nodes\": [\"#B\", \"#A\"], \"channels\": "
         "{\"A?rotation/z\": 90, \"B?translation/x\": -2.5}}",
         {"figure", FIGURE_URI, "node", "#B", "nodes", "#A", "A?rotation/z", "90",
          "B?translation/x", "-2.5", NULL}},
        {"{\"figure\": \"" FIGURE_URI "\", \"channels\": {\"A?rotation/z\": 45.5}, \"clamp\": "
         "false}",
         {"figure", FIGURE_URI, "A?rotation/z", "45.5", "clamp", "false", NULL}},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        json_t *post = TRANSFORM(&s, cases[i].post);
        char *path = transforms_query(cases[i].pairs);
        struct api_response r;
        api_get(&s, path, &r);
        CHECK_OK(r, 200);
        CHECK_MSG(post != NULL && r.json != NULL && json_equal(post, r.json),
                  "GET %s differs from POST %s: %s", path, cases[i].post, r.body);
        api_response_free(&r);
        free(path);
        json_decref(post);
    }
    api_server_cleanup(&s);
}

/* One key by POST and by GET; the answers must agree. Returns the POST answer. */
static json_t *one_key_at(const struct api_server *s, const char *key, double value,
                          const char *file, int line)
{
    json_t *request = json_pack("{s:s, s:{s:f}}", "figure", KEYS_FIG, "channels", key, value);
    char *text = dump(request);
    json_decref(request);
    json_t *answer = transform_at(s, text, file, line);
    free(text);
    if (answer == NULL)
        return NULL;
    if (json_array_size(json_object_get(answer, "unmatched")) != 0)
        harness_fail(file, line, "key \"%s\" unmatched", key);
    char number[64];
    snprintf(number, sizeof number, "%.17g", value);
    const char *pairs[] = {"figure", KEYS_FIG, key, number, NULL};
    char *path = transforms_query(pairs);
    struct api_response r;
    api_get(s, path, &r);
    if (r.status != 200 || !json_equal(r.json, answer))
        harness_fail(file, line, "GET %s does not agree with POST: %s", path, api_describe(&r));
    api_response_free(&r);
    free(path);
    return answer;
}
#define ONE_KEY(s, key, value) one_key_at((s), (key), (value), __FILE__, __LINE__)

TEST(channel_key_forms)
{
    struct api_server s;
    if (!start(&s, NULL))
        return;
    PUT_FIXTURE(&s, "/v1/files" KEYS_PATH, "api_keys.dsf", 201);

    static const struct {
        const char *key;
        const char *node;
        int axis;
        double degrees;
    } rotations[] = {
        {"hip?rotation/z", "hip", 2, 90},
        {"hip?rotation/z/value", "hip", 2, 90},
        {"b2?rotation/z", "b2", 2, 90},
        {"Forearm?rotation/z", "b2", 2, 90},
        {"l%20Shldr?rotation/x", "l Shldr", 0, 30},
        {KEYS_PATH "#hip?rotation/z", "hip", 2, 90},
        {KEYS_PATH "#l%20Shldr?rotation/x", "l Shldr", 0, 30},
        {"/data/dsond/test/KEYS.dsf#b2?rotation/y", "b2", 1, -20},
        {"#hip?rotation/z", "hip", 2, 90},
        {"#b2?rotation/z/value", "b2", 2, 45},
        {"name://@selection/hip:?rotation/z/value", "hip", 2, 90},
        {"name://@selection/hip:?rotation/z", "hip", 2, 90},
        {"name://@selection/Forearm:?rotation/x", "b2", 0, 15},
        {"name://@selection/hip/l%20Shldr:?rotation/x", "l Shldr", 0, 30},
        {"id://@selection/b2:?rotation/x", "b2", 0, 15},
    };
    for (size_t i = 0; i < sizeof rotations / sizeof rotations[0]; i++) {
        json_t *answer = ONE_KEY(&s, rotations[i].key, rotations[i].degrees);
        json_t *node = answer_node(answer, rotations[i].node);
        CHECK_MSG(node != NULL, "%s: no node %s", rotations[i].key, rotations[i].node);
        if (node != NULL)
            check_quat_at(node, rotations[i].axis, rotations[i].degrees, __FILE__, __LINE__);
        /* Nothing else turned: the figure stays at rest. */
        CHECK_QUAT(answer_node(answer, "Fig"), 0, 0);
        json_decref(answer);
    }

    /* The figure itself through @selection. */
    json_t *answer = ONE_KEY(&s, "name://@selection:?translation/x", 7);
    CHECK_POS(answer_node(answer, "Fig"), 7, 0, 0);
    CHECK_POS(answer_node(answer, "hip"), 7, 100, 0);
    json_decref(answer);
    answer = ONE_KEY(&s, "Fig?translation/x", 7);
    CHECK_POS(answer_node(answer, "hip"), 7, 100, 0);
    json_decref(answer);

    /* General scale in both spellings; a bone child of a bone does not inherit it. */
    static const char *const scales[] = {"hip?scale/general", "hip?general_scale",
                                         "hip?scale/general/value", "#hip?general_scale/value",
                                         NULL};
    for (int i = 0; scales[i] != NULL; i++) {
        answer = ONE_KEY(&s, scales[i], 2);
        CHECK_SCALE(answer_node(answer, "hip"), 2);
        CHECK_SCALE(answer_node(answer, "l Shldr"), 1);
        CHECK_POS(answer_node(answer, "l Shldr"), 20, 200, 0);
        json_decref(answer);
    }
    answer = ONE_KEY(&s, "hip?scale/x", 3);
    CHECK_VEC(json_object_get(answer_node(answer, "hip"), "scale"), 1e-12, "hip scale/x", 3, 0,
              0, 0, 1, 0, 0, 0, 1);
    json_decref(answer);
    answer = ONE_KEY(&s, "hip?translation/y", 5);
    CHECK_POS(answer_node(answer, "hip"), 0, 105, 0);
    CHECK_POS(answer_node(answer, "l Shldr"), 10, 155, 0);
    json_decref(answer);

    /* Several forms together, each to its own channel. */
    answer = TRANSFORM(&s, "{\"figure\": \"" KEYS_FIG "\", \"channels\": {"
                           "\"hip?rotation/z\": 90, \"Forearm?translation/x\": 1, "
                           "\"#b2?translation/y\": 2, \"name://@selection/Forearm:?translation/z\": 3, "
                           "\"" KEYS_PATH "#clampy?rotation/y\": 5}}");
    CHECK_INT(json_array_size(json_object_get(answer, "unmatched")), 0);
    CHECK_QUAT(answer_node(answer, "hip"), 2, 90);
    json_decref(answer);
    api_server_cleanup(&s);
}

TEST(channel_keys_unmatched_and_strict)
{
    struct api_server s;
    if (!start(&s, NULL))
        return;
    PUT_FIXTURE(&s, "/v1/files" KEYS_PATH, "api_keys.dsf", 201);
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    const char *request =
        "{\"figure\": \"" KEYS_FIG "\", \"channels\": {\"nobody?rotation/x\": 5, "
        "\"hip?rotation/z\": 90, \"" FIGURE_PATH "#A?rotation/z\": 10, "
        "\"name://@selection/nobody:?rotation/x\": 1, \"#nobody?rotation/y\": 2}}";
    json_t *answer = TRANSFORM(&s, request);
    json_t *unmatched = json_object_get(answer, "unmatched");
    CHECK_INT(json_array_size(unmatched), 4);
    static const char *const expected[] = {"nobody?rotation/x", FIGURE_PATH "#A?rotation/z",
                                           "name://@selection/nobody:?rotation/x",
                                           "#nobody?rotation/y", NULL};
    for (int i = 0; expected[i] != NULL; i++) {
        bool found = false;
        for (size_t k = 0; k < json_array_size(unmatched); k++)
            found = found || strcmp(json_string_value(json_array_get(unmatched, k)),
                                    expected[i]) == 0;
        CHECK_MSG(found, "\"%s\" not listed as unmatched", expected[i]);
    }
    CHECK_QUAT(answer_node(answer, "hip"), 2, 90);
    json_decref(answer);

    json_t *strict = json_pack("{s:s, s:{s:i, s:i}, s:b}", "figure", KEYS_FIG, "channels",
                               "nobody?rotation/x", 5, "hip?rotation/z", 90, "strict", 1);
    struct api_response r;
    api_post_json(&s, "/v1/transforms", strict, &r);
    CHECK_PROBLEM(r, 422, "unmatched-channel-keys");
    CHECK_FIELD(r, "nobody?rotation/x");
    json_t *listed = json_object_get(r.json, "unmatched");
    CHECK_INT(json_array_size(listed), 1);
    CHECK_STR(json_string_value(json_array_get(listed, 0)), "nobody?rotation/x");
    api_response_free(&r);
    json_decref(strict);

    const char *pairs[] = {"figure", KEYS_FIG, "nobody?rotation/x", "5", "strict", "true", NULL};
    char *path = transforms_query(pairs);
    api_get(&s, path, &r);
    CHECK_PROBLEM(r, 422, "unmatched-channel-keys");
    api_response_free(&r);
    free(path);
    const char *lenient[] = {"figure", KEYS_FIG, "nobody?rotation/x", "5", "strict", "false",
                             NULL};
    path = transforms_query(lenient);
    api_get(&s, path, &r);
    CHECK_OK(r, 200);
    CHECK_INT(json_array_size(json_object_get(r.json, "unmatched")), 1);
    api_response_free(&r);
    free(path);

    /* strict with every key matched is fine. */
    answer = TRANSFORM(&s, "{\"figure\": \"" KEYS_FIG "\", \"strict\": true, \"channels\": "
                           "{\"hip?rotation/z\": 90}}");
    CHECK_QUAT(answer_node(answer, "hip"), 2, 90);
    json_decref(answer);
    api_server_cleanup(&s);
}

TEST(channel_keys_malformed_are_400_naming_the_key)
{
    struct api_server s;
    if (!start(&s, NULL))
        return;
    PUT_FIXTURE(&s, "/v1/files" KEYS_PATH, "api_keys.dsf", 201);
    static const struct {
        const char *key;
        const char *code;
    } keys[] = {
        {"hip", "invalid-channel-key"},
        {"hip/rotation/x", "invalid-channel-key"},
        {"hip?", "invalid-channel-key"},
        {"?rotation/x", "invalid-channel-key"},
        {"hip?rotation/w", "unknown-property"},
        {"hip?color/x", "unknown-property"},
        {"hip?rotation", "unknown-property"},
        {"hip?rotation/x/y", "unknown-property"},
        {"hip?general_scale/x", "unknown-property"},
    };
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++) {
        json_t *request = json_pack("{s:s, s:{s:i}}", "figure", KEYS_FIG, "channels",
                                    keys[i].key, 5);
        struct api_response r;
        api_post_json(&s, "/v1/transforms", request, &r);
        CHECK_MSG(r.status == 400, "POST key \"%s\": %s", keys[i].key, api_describe(&r));
        CHECK_PROBLEM(r, 400, keys[i].code);
        CHECK_FIELD(r, keys[i].key);
        api_response_free(&r);
        json_decref(request);
        const char *pairs[] = {"figure", KEYS_FIG, keys[i].key, "5", NULL};
        char *path = transforms_query(pairs);
        api_get(&s, path, &r);
        CHECK_MSG(r.status == 400, "GET key \"%s\": %s", keys[i].key, api_describe(&r));
        CHECK_PROBLEM(r, 400, keys[i].code);
        CHECK_FIELD(r, keys[i].key);
        api_response_free(&r);
        free(path);
    }

    /* Values that are not numbers. */
    static const char *const get_values[] = {"abc", "", "1e999", "nan", "12px", NULL};
    for (int i = 0; get_values[i] != NULL; i++) {
        const char *pairs[] = {"figure", KEYS_FIG, "hip?rotation/x", get_values[i], NULL};
        char *path = transforms_query(pairs);
        struct api_response r;
        api_get(&s, path, &r);
        CHECK_MSG(r.status == 400, "GET value \"%s\": %s", get_values[i], api_describe(&r));
        CHECK_PROBLEM(r, 400, "invalid-channel-value");
        CHECK_FIELD(r, "hip?rotation/x");
        api_response_free(&r);
        free(path);
    }
    static const char *const post_values[] = {"\"x\"", "\"5\"", "null", "true", "[1]", "{}",
                                              NULL};
    for (int i = 0; post_values[i] != NULL; i++) {
        char body[512];
        snprintf(body, sizeof body,
                 "{\"figure\": \"%s\", \"channels\": {\"hip?rotation/x\": %s}}", KEYS_FIG,
                 post_values[i]);
        struct api_response r;
        api_post_text(&s, "/v1/transforms", body, &r);
        CHECK_MSG(r.status == 400, "POST value %s: %s", post_values[i], api_describe(&r));
        CHECK_PROBLEM(r, 400, "invalid-channel-value");
        CHECK_FIELD(r, "hip?rotation/x");
        api_response_free(&r);
    }

    /* Two keys for one channel. */
    struct api_response r;
    api_post_text(&s, "/v1/transforms", "{\"figure\": \"" KEYS_FIG "\", \"channels\": "
                                        "{\"hip?rotation/x\": 1, \"#hip?rotation/x/value\": 2}}",
                  &r);
    CHECK_PROBLEM(r, 400, "conflicting-channel-keys");
    api_response_free(&r);
    api_get(&s, "/v1/transforms?figure=%2Fdata%2Fdsond%2FTest%2FKeys.dsf%23Fig"
                "&hip%3Frotation%2Fx=1&hip%3Frotation%2Fx=2",
            &r);
    CHECK_PROBLEM(r, 400, "conflicting-channel-keys");
    api_response_free(&r);
    api_server_cleanup(&s);
}

TEST(clamping_holds_clamped_channels_only)
{
    struct api_server s;
    if (!start(&s, NULL))
        return;
    PUT_FIXTURE(&s, "/v1/files" KEYS_PATH, "api_keys.dsf", 201);

    json_t *answer = ONE_KEY(&s, "clampy?rotation/x", 45);
    CHECK_QUAT(answer_node(answer, "clampy"), 0, 10);
    json_t *clamped = json_object_get(answer, "clamped");
    CHECK_INT(json_array_size(clamped), 1);
    json_t *entry = json_array_get(clamped, 0);
    CHECK_STR(api_json_str(entry, "key"), "clampy?rotation/x");
    CHECK_STR(api_json_str(entry, "uri"), KEYS_PATH "#clampy");
    CHECK_STR(api_json_str(entry, "property"), "rotation/x");
    CHECK_NEAR(api_json_num(entry, "requested"), 45, 0);
    CHECK_NEAR(api_json_num(entry, "value"), 10, 0);
    CHECK_NEAR(api_json_num(entry, "min"), -10, 0);
    CHECK_NEAR(api_json_num(entry, "max"), 10, 0);
    json_decref(answer);

    answer = ONE_KEY(&s, "clampy?rotation/x", -45);
    CHECK_QUAT(answer_node(answer, "clampy"), 0, -10);
    CHECK_NEAR(api_json_num(json_array_get(json_object_get(answer, "clamped"), 0), "value"),
               -10, 0);
    json_decref(answer);

    answer = ONE_KEY(&s, "clampy?rotation/x", 5);
    CHECK_QUAT(answer_node(answer, "clampy"), 0, 5);
    CHECK_INT(json_array_size(json_object_get(answer, "clamped")), 0);
    json_decref(answer);

    /* "clamp": false lets the value through. */
    answer = TRANSFORM(&s, "{\"figure\": \"" KEYS_FIG "\", \"clamp\": false, \"channels\": "
                           "{\"clampy?rotation/x\": 45}}");
    CHECK_QUAT(answer_node(answer, "clampy"), 0, 45);
    CHECK_INT(json_array_size(json_object_get(answer, "clamped")), 0);
    json_decref(answer);
    const char *pairs[] = {"figure", KEYS_FIG, "clampy?rotation/x", "45", "clamp", "false", NULL};
    char *path = transforms_query(pairs);
    struct api_response r;
    api_get(&s, path, &r);
    CHECK_OK(r, 200);
    CHECK_QUAT(answer_node(r.json, "clampy"), 0, 45);
    api_response_free(&r);
    free(path);

    /* Channels with limits but not clamped are never held. */
    answer = ONE_KEY(&s, "clampy?rotation/y", 45);
    CHECK_QUAT(answer_node(answer, "clampy"), 1, 45);
    CHECK_INT(json_array_size(json_object_get(answer, "clamped")), 0);
    json_decref(answer);
    answer = ONE_KEY(&s, "clampy?rotation/z", -45);
    CHECK_QUAT(answer_node(answer, "clampy"), 2, -45);
    CHECK_INT(json_array_size(json_object_get(answer, "clamped")), 0);
    json_decref(answer);

    /* The node view agrees on the limits. */
    char *q = api_escape(KEYS_PATH "#clampy");
    char url[512];
    snprintf(url, sizeof url, "/v1/nodes?uri=%s", q);
    free(q);
    json_t *node = GET_JSON(&s, url);
    CHECK(json_is_true(api_json_path(node, "channels.rotation.x.clamped")));
    CHECK(json_is_false(api_json_path(node, "channels.rotation.y.clamped")));
    CHECK_NEAR(json_number_value(api_json_path(node, "channels.rotation.x.min")), -10, 0);
    CHECK_NEAR(json_number_value(api_json_path(node, "channels.rotation.x.max")), 10, 0);
    json_decref(node);
    api_server_cleanup(&s);
}

TEST(base_values_current_value_then_value_then_default)
{
    struct api_server s;
    if (!start(&s, NULL))
        return;
    PUT_FIXTURE(&s, "/v1/files" KEYS_PATH, "api_keys.dsf", 201);
    json_t *answer = TRANSFORM(&s, "{\"figure\": \"" KEYS_FIG "\"}");
    CHECK_INT(json_array_size(json_object_get(answer, "nodes")), 6);
    json_t *based = answer_node(answer, "based");
    CHECK_POS(based, 5, 3, 0);
    CHECK_VEC(json_object_get(based, "scale"), 1e-12, "based scale", 4, 0, 0, 0, 3, 0, 0, 0, 1);
    json_decref(answer);

    char *q = api_escape(KEYS_PATH "#based");
    char url[512];
    snprintf(url, sizeof url, "/v1/nodes?uri=%s", q);
    free(q);
    json_t *node = GET_JSON(&s, url);
    CHECK_NEAR(json_number_value(api_json_path(node, "channels.translation.x.base")), 5, 0);
    CHECK_NEAR(json_number_value(api_json_path(node, "channels.translation.y.base")), 3, 0);
    CHECK_NEAR(json_number_value(api_json_path(node, "channels.translation.z.base")), 0, 0);
    CHECK_NEAR(json_number_value(api_json_path(node, "channels.scale.x.base")), 4, 0);
    CHECK_NEAR(json_number_value(api_json_path(node, "channels.scale.y.base")), 3, 0);
    CHECK_NEAR(json_number_value(api_json_path(node, "channels.scale.z.base")), 1, 0);
    CHECK_NEAR(json_number_value(api_json_path(node, "channels.general_scale.base")), 1, 0);
    CHECK(json_is_true(api_json_path(node, "channels.translation.z.present")));
    CHECK(json_is_false(api_json_path(node, "channels.rotation.x.present")));
    CHECK_STR(api_json_str(node, "type"), "node");
    CHECK(json_is_true(json_object_get(node, "effective_inherits_scale")));
    json_decref(node);

    /* A requested value replaces the base. */
    answer = ONE_KEY(&s, "based?translation/x", 9);
    CHECK_POS(answer_node(answer, "based"), 9, 3, 0);
    json_decref(answer);
    answer = ONE_KEY(&s, "based?scale/z", 2);
    CHECK_VEC(json_object_get(answer_node(answer, "based"), "scale"), 1e-12, "based scale",
              4, 0, 0, 0, 3, 0, 0, 0, 2);
    json_decref(answer);
    api_server_cleanup(&s);
}

static bool is_generated_id(const char *id)
{
    if (strlen(id) != 32)
        return false;
    for (const char *p = id; *p; p++)
        if (!((*p >= '0' && *p <= '9') || (*p >= 'a' && *p <= 'f')))
            return false;
    return true;
}

TEST(request_ids_are_echoed_or_generated)
{
    struct api_server s;
    if (!start(&s, NULL))
        return;
    struct api_response r;
    static const char *const sane[] = {"X-Request-ID: abc-123_DEF.9", NULL};
    api_request(&s, "GET", "/healthz", NULL, 0, sane, &r);
    CHECK_STATUS(r, 200);
    CHECK_STR(r.request_id, "abc-123_DEF.9");
    api_response_free(&r);
    api_request(&s, "GET", "/v1/files/data/none.dsf", NULL, 0, sane, &r);
    CHECK_PROBLEM(r, 404, "file-not-found");
    CHECK_STR(r.request_id, "abc-123_DEF.9");
    CHECK_STR(api_json_str(r.json, "request_id"), "abc-123_DEF.9");
    api_response_free(&r);
    api_request(&s, "DELETE", "/v1/transforms", NULL, 0, sane, &r);
    CHECK_PROBLEM(r, 405, "method-not-allowed");
    CHECK_STR(api_json_str(r.json, "request_id"), "abc-123_DEF.9");
    api_response_free(&r);

    char longest[100] = "X-Request-ID: ";
    memset(longest + strlen(longest), 'a', 64);
    const char *const at_limit[] = {longest, NULL};
    api_request(&s, "GET", "/healthz", NULL, 0, at_limit, &r);
    CHECK_INT(strlen(r.request_id), 64);
    api_response_free(&r);

    char too_long[100] = "X-Request-ID: ";
    memset(too_long + strlen(too_long), 'b', 65);
    static const char *const insane[] = {"X-Request-ID: bad id!", "X-Request-ID: a/b",
                                         "X-Request-ID: <script>", "X-Request-ID: ",
                                         NULL};
    for (int i = 0; insane[i] != NULL; i++) {
        const char *const headers[] = {insane[i], NULL};
        api_request(&s, "GET", "/nope", NULL, 0, headers, &r);
        CHECK_PROBLEM(r, 404, "route-not-found");
        CHECK_MSG(is_generated_id(r.request_id), "%s: got id \"%s\"", insane[i], r.request_id);
        api_response_free(&r);
    }
    const char *const long_header[] = {too_long, NULL};
    api_request(&s, "GET", "/healthz", NULL, 0, long_header, &r);
    CHECK_MSG(is_generated_id(r.request_id), "65 chars: got id \"%s\"", r.request_id);
    api_response_free(&r);

    char first[128];
    api_get(&s, "/healthz", &r);
    CHECK(r.has_request_id && is_generated_id(r.request_id));
    snprintf(first, sizeof first, "%s", r.request_id);
    api_response_free(&r);
    api_get(&s, "/healthz", &r);
    CHECK(is_generated_id(r.request_id));
    CHECK_MSG(strcmp(first, r.request_id) != 0, "two requests got the same id %s", first);
    api_response_free(&r);
    api_server_cleanup(&s);
}

TEST(cache_survives_a_restart)
{
    struct api_server s;
    if (!start(&s, NULL))
        return;
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    PUT_FIXTURE(&s, "/v1/files/data/dsond/Test/Child.dsf", "api_child.dsf", 201);
    const char *request = "{\"figure\": \"" FIGURE_URI "\", \"channels\": {\"A?rotation/z\": 90}}";
    json_t *before = TRANSFORM(&s, request);
    json_t *meta_before = GET_JSON(&s, FIGURE_URL);
    json_t *files_before = GET_JSON(&s, "/v1/files");
    json_t *unresolved_before = GET_JSON(&s, "/v1/unresolved");
    CHECK_INT(api_server_stop(&s), 0);
    if (api_server_restart(&s) != 0) {
        api_server_cleanup(&s);
        return;
    }
    json_t *files = GET_JSON(&s, "/v1/files");
    CHECK_INT(json_array_size(json_object_get(files, "files")), 2);
    CHECK_MSG(json_equal(files, files_before), "file list differs after restart");
    json_t *meta = GET_JSON(&s, FIGURE_URL);
    CHECK_MSG(json_equal(meta, meta_before), "metadata differs after restart");
    json_t *unresolved = GET_JSON(&s, "/v1/unresolved");
    CHECK_MSG(json_equal(unresolved, unresolved_before), "unresolved differs after restart");
    json_t *after = TRANSFORM(&s, request);
    CHECK_MSG(before != NULL && after != NULL && json_equal(before, after),
              "transform differs after restart");
    CHECK_POS(answer_node(after, "B"), -100, 100, 0);
    /* Same bytes after the restart: still unchanged. */
    size_t len = 0;
    char *data = fixture("api_figure.dsf", &len);
    struct api_response r;
    put_bytes(&s, FIGURE_URL, data, len, &r);
    CHECK_OK(r, 200);
    CHECK_STR(api_json_str(r.json, "status"), "unchanged");
    api_response_free(&r);
    free(data);
    json_decref(before);
    json_decref(after);
    json_decref(meta);
    json_decref(meta_before);
    json_decref(files);
    json_decref(files_before);
    json_decref(unresolved);
    json_decref(unresolved_before);
    CHECK_INT(api_server_stop(&s), 0);
    api_server_cleanup(&s);
}

/* ==== real data ==== */

struct real_file {
    const char *relative; /* under the realdata directory */
    const char *url;      /* where it is PUT */
};

static const struct real_file real_files[] = {
    {"danielbui78__DazToGodot/Test/G9 geograft arms.duf",
     "/v1/files/data/realdata/Godot/G9%20geograft%20arms.duf"},
    {"danielbui78__DazToGodot/Test/G8F geograft arms - no cap.duf",
     "/v1/files/data/realdata/Godot/G8F%20geograft%20arms%20-%20no%20cap.duf"},
    {"daz3d__DazToRoblox/PluginData/game_engine_mouth_geograft.duf",
     "/v1/files/data/realdata/Roblox/PluginData/game_engine_mouth_geograft.duf"},
    {"daz3d__DazToRoblox/InternalAssets/game_engine_mouth_geograft.duf",
     "/v1/files/data/realdata/Roblox/InternalAssets/game_engine_mouth_geograft.duf"},
};

/* PUTs a real file; returns the figure's URI (new) or NULL. */
static char *put_real(const struct api_server *s, const struct real_file *real)
{
    char path[1024];
    size_t len = 0;
    snprintf(path, sizeof path, "%s/%s", harness_realdata_dir(), real->relative);
    char *data = harness_read_file(path, &len);
    if (data == NULL) {
        harness_fail(__FILE__, __LINE__, "cannot read real file %s (set DSOND_REALDATA)", path);
        return NULL;
    }
    struct api_response r;
    put_bytes(s, real->url, data, len, &r);
    free(data);
    CHECK_MSG(r.status == 201, "PUT %s: %s", real->relative, api_describe(&r));
    long nodes = r.json != NULL ? (long)api_json_num(r.json, "nodes") : 0;
    CHECK_MSG(nodes > 1, "%s: %ld nodes", real->relative, nodes);
    api_response_free(&r);

    char url[1200];
    snprintf(url, sizeof url, "%s/nodes?limit=1000", real->url);
    json_t *list = GET_JSON(s, url);
    char *figure = NULL;
    size_t i;
    json_t *entry;
    /* The listing has the file's definitions, then its scene instances. */
    long definitions = 0;
    json_array_foreach(json_object_get(list, "nodes"), i, entry)
    {
        const char *kind = api_json_str(entry, "kind");
        definitions += kind != NULL && strcmp(kind, "definition") == 0;
    }
    CHECK_INT(definitions, nodes);
    json_array_foreach(json_object_get(list, "nodes"), i, entry)
    {
        const char *type = api_json_str(entry, "type");
        if (figure == NULL && type != NULL && strcmp(type, "figure") == 0)
            figure = strdup(api_json_str(entry, "uri"));
    }
    CHECK_MSG(figure != NULL, "%s has no figure node", real->relative);
    json_decref(list);
    return figure;
}

static json_t *figure_at_rest(const struct api_server *s, const char *figure)
{
    json_t *request = json_pack("{s:s}", "figure", figure);
    char *text = dump(request);
    json_decref(request);
    json_t *answer = TRANSFORM(s, text);
    free(text);
    return answer;
}

TEST(realdata_geografts_at_rest_sit_on_their_center_points)
{
    struct api_server s;
    if (!start(&s, NULL))
        return;
    for (size_t f = 0; f < sizeof real_files / sizeof real_files[0]; f++) {
        char *figure = put_real(&s, &real_files[f]);
        if (figure == NULL)
            continue;
        json_t *answer = figure_at_rest(&s, figure);
        json_t *nodes = json_object_get(answer, "nodes");
        CHECK_MSG(json_array_size(nodes) > 10, "%s: %zu nodes answered", real_files[f].relative,
                  json_array_size(nodes));
        CHECK_STR(api_json_str(json_array_get(nodes, 0), "uri"), figure);
        size_t i;
        json_t *entry;
        size_t compared = 0;
        json_array_foreach(nodes, i, entry)
        {
            const char *uri = api_json_str(entry, "uri");
            char *q = api_escape(uri != NULL ? uri : "");
            char url[2048];
            snprintf(url, sizeof url, "/v1/nodes?uri=%s", q);
            free(q);
            json_t *node = GET_JSON(&s, url);
            if (node == NULL)
                continue;
            double center[3];
            static const char *const axes[] = {"channels.center_point.x.base",
                                               "channels.center_point.y.base",
                                               "channels.center_point.z.base"};
            for (int k = 0; k < 3; k++) {
                json_t *value = api_json_path(node, axes[k]);
                center[k] = json_is_number(value) ? json_number_value(value) : NAN;
            }
            char what[512];
            snprintf(what, sizeof what, "%s position of %s", real_files[f].relative, uri);
            check_vec_at(json_object_get(entry, "position"), center, 3, 1e-9, what, __FILE__,
                         __LINE__);
            compared++;
            json_decref(node);
        }
        CHECK_INT(compared, json_array_size(nodes));
        json_decref(answer);
        free(figure);
    }
    api_server_cleanup(&s);
}

TEST(realdata_mouth_geograft_gzip_and_plain_twins_agree)
{
    struct api_server s;
    if (!start(&s, NULL))
        return;
    char *gz_figure = put_real(&s, &real_files[2]);
    char *plain_figure = put_real(&s, &real_files[3]);
    if (gz_figure != NULL && plain_figure != NULL) {
        json_t *meta = GET_JSON(&s, real_files[2].url);
        CHECK_STR(api_json_str(meta, "encoding"), "gzip");
        json_decref(meta);
        meta = GET_JSON(&s, real_files[3].url);
        CHECK_STR(api_json_str(meta, "encoding"), "plain");
        json_decref(meta);
        json_t *a = figure_at_rest(&s, gz_figure);
        json_t *b = figure_at_rest(&s, plain_figure);
        CHECK_SAME_TRANSFORMS(a, b, "mouth geograft at rest, gzip vs plain");
        json_decref(a);
        json_decref(b);
        /* Posed alike too. */
#define POSE_FORMAT                                                                        \
    "{\"figure\": \"%s\", \"channels\": {\"head?rotation/x\": 20, "                           \
    "\"lowerjaw?rotation/x\": 12.5, \"neck1?rotation/y\": -15, "                                \
    "\"hip?translation/y\": 3, \"l_eye?rotation/z\": 7}}"
        char request[1024];
        snprintf(request, sizeof request, POSE_FORMAT, gz_figure);
        a = TRANSFORM(&s, request);
        snprintf(request, sizeof request, POSE_FORMAT, plain_figure);
        b = TRANSFORM(&s, request);
        CHECK_INT(json_array_size(json_object_get(a, "unmatched")), 0);
        CHECK_SAME_TRANSFORMS(a, b, "mouth geograft posed, gzip vs plain");
        json_decref(a);
        json_decref(b);
    }
    free(gz_figure);
    free(plain_figure);
    api_server_cleanup(&s);
}

/* ==== more edges ==== */

TEST(paging_walks_files_nodes_and_unresolved)
{
    struct api_server s;
    if (!start(&s, NULL))
        return;
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    PUT_FIXTURE(&s, "/v1/files/data/Daz%203D/Paged%20%23One.dsf", "api_figure.dsf", 201);
    PUT_FIXTURE(&s, "/v1/files/data/dsond/Test/Child.dsf", "api_child.dsf", 201);
    /* A second unresolved reference. */
    char *twice = NULL;
    {
        json_t *doc = fixture_json("api_child.dsf");
        json_object_set_new(json_array_get(json_object_get(doc, "node_library"), 1), "parent",
                            json_string("/data/other/Gone.dsf#x"));
        twice = dump(doc);
        json_decref(doc);
    }
    struct api_response r;
    put_bytes(&s, "/v1/files/data/dsond/Test/Child2.dsf", twice, strlen(twice), &r);
    CHECK_OK(r, 201);
    CHECK_INT(json_array_size(json_object_get(r.json, "unresolved")), 2);
    api_response_free(&r);
    free(twice);

    /* Files, one per page. */
    char seen[8][256];
    int pages = 0;
    char cursor[512] = "";
    for (;;) {
        char url[1024];
        char *q = api_escape(cursor);
        snprintf(url, sizeof url, "/v1/files?limit=1%s%s", cursor[0] ? "&cursor=" : "",
                 cursor[0] ? q : "");
        free(q);
        json_t *page = GET_JSON(&s, url);
        if (page == NULL || pages == 8)
            break;
        json_t *files = json_object_get(page, "files");
        CHECK_INT(json_array_size(files), 1);
        snprintf(seen[pages++], sizeof seen[0], "%s",
                 api_json_str(json_array_get(files, 0), "path")
                     ? api_json_str(json_array_get(files, 0), "path")
                     : "");
        json_t *next = json_object_get(page, "next");
        if (!json_is_string(next)) {
            CHECK(json_is_null(next));
            json_decref(page);
            break;
        }
        snprintf(cursor, sizeof cursor, "%s", json_string_value(next));
        json_decref(page);
    }
    CHECK_INT(pages, 4);
    for (int i = 1; i < pages; i++)
        CHECK_MSG(strcasecmp(seen[i - 1], seen[i]) < 0, "files out of order: %s, %s",
                  seen[i - 1], seen[i]);
    json_t *all = GET_JSON(&s, "/v1/files?limit=1000");
    CHECK_INT(json_array_size(json_object_get(all, "files")), 4);
    CHECK(json_is_null(json_object_get(all, "next")));
    json_decref(all);

    /* Nodes, two per page: F A | B. */
    json_t *page = GET_JSON(&s, FIGURE_URL "/nodes?limit=2");
    CHECK_INT(json_array_size(json_object_get(page, "nodes")), 2);
    const char *next = api_json_str(page, "next");
    CHECK(next != NULL);
    char url[512];
    snprintf(url, sizeof url, FIGURE_URL "/nodes?limit=2&cursor=%s", next ? next : "");
    json_decref(page);
    page = GET_JSON(&s, url);
    CHECK_INT(json_array_size(json_object_get(page, "nodes")), 1);
    CHECK_STR(api_json_str(json_array_get(json_object_get(page, "nodes"), 0), "id"), "B");
    CHECK(json_is_null(json_object_get(page, "next")));
    json_decref(page);

    /* Unresolved, one per page: three in all. */
    int refs = 0;
    cursor[0] = '\0';
    for (int guard = 0; guard < 6; guard++) {
        snprintf(url, sizeof url, "/v1/unresolved?limit=1%s%s", cursor[0] ? "&cursor=" : "",
                 cursor);
        page = GET_JSON(&s, url);
        if (page == NULL)
            break;
        refs += (int)json_array_size(json_object_get(page, "unresolved"));
        json_t *n = json_object_get(page, "next");
        if (!json_is_string(n)) {
            json_decref(page);
            break;
        }
        snprintf(cursor, sizeof cursor, "%s", json_string_value(n));
        json_decref(page);
    }
    CHECK_INT(refs, 3);

    static const char *const bad[] = {
        "/v1/files?limit=0",          "/v1/files?limit=1001",
        "/v1/files?limit=abc",        FIGURE_URL "/nodes?cursor=-1",
        FIGURE_URL "/nodes?limit=-5", "/v1/unresolved?cursor=abc",
        NULL,
    };
    for (int i = 0; bad[i] != NULL; i++) {
        api_get(&s, bad[i], &r);
        CHECK_MSG(r.status == 400, "GET %s: %s", bad[i], api_describe(&r));
        CHECK_PROBLEM(r, 400, "invalid-parameter");
        const char *field = api_json_str(r.json, "field");
        CHECK_MSG(field != NULL && (strcmp(field, "limit") == 0 || strcmp(field, "cursor") == 0),
                  "GET %s: field %s", bad[i], field ? field : "(none)");
        api_response_free(&r);
    }
    api_server_cleanup(&s);
}

TEST(configurable_limits_have_their_own_codes)
{
    static const char *const ingest_args[] = {"--max-nodes-per-file", "2", "--max-json-depth",
                                              "8", NULL};
    struct api_server s;
    if (!start(&s, ingest_args))
        return;
    struct api_response r;
    size_t len = 0;
    char *figure = fixture("api_figure.dsf", &len);
    put_bytes(&s, FIGURE_URL, figure, len, &r);
    CHECK_PROBLEM(r, 413, "too-many-nodes");
    api_response_free(&r);
    const char *deep = "{\"file_version\": \"0.6.0.0\", \"asset_info\": {}, \"node_library\": "
                       "[{\"id\": \"a\", \"x\": [[[[[[[[1]]]]]]]]}]}";
    put_bytes(&s, "/v1/files/data/deep.dsf", deep, strlen(deep), &r);
    CHECK_PROBLEM(r, 400, "json-too-deep");
    CHECK(json_is_integer(json_object_get(r.json, "offset")));
    api_response_free(&r);
    api_post_text(&s, "/v1/transforms", "{\"figure\": \"/x.dsf#a\", \"channels\": "
                                        "{\"a?rotation/x\": [[[[[[[[1]]]]]]]]}}", &r);
    CHECK_PROBLEM(r, 400, "json-too-deep");
    api_response_free(&r);
    json_t *files = GET_JSON(&s, "/v1/files");
    CHECK_INT(json_array_size(json_object_get(files, "files")), 0);
    json_decref(files);
    api_server_cleanup(&s);

    static const char *const query_args[] = {"--max-nodes-per-query", "2",
                                             "--max-channels-per-request", "1", NULL};
    if (!start(&s, query_args)) {
        free(figure);
        return;
    }
    put_bytes(&s, FIGURE_URL, figure, len, &r);
    CHECK_OK(r, 201);
    api_response_free(&r);
    api_post_text(&s, "/v1/transforms", "{\"figure\": \"" FIGURE_URI "\"}", &r);
    CHECK_PROBLEM(r, 413, "too-many-nodes");
    api_response_free(&r);
    api_post_text(&s, "/v1/transforms", "{\"figure\": \"" FIGURE_PATH "#B\", \"channels\": "
                                        "{\"B?rotation/x\": 1, \"B?rotation/y\": 2}}", &r);
    CHECK_PROBLEM(r, 413, "too-many-channels");
    CHECK_FIELD(r, "channels");
    api_response_free(&r);
    /* Ancestors count as well: B's subtree is B alone, but F and A come with it. */
    api_post_text(&s, "/v1/transforms", "{\"figure\": \"" FIGURE_PATH "#B\", \"channels\": "
                                        "{\"B?rotation/x\": 1}}", &r);
    CHECK_PROBLEM(r, 413, "too-many-nodes");
    api_response_free(&r);
    free(figure);
    api_server_cleanup(&s);
}

TEST(content_paths_are_normalised)
{
    struct api_server s;
    if (!start(&s, NULL))
        return;
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    size_t len = 0;
    char *data = fixture("api_figure.dsf", &len);
    struct api_response r;
    static const char *const same[] = {"/v1/files/data//dsond/./Test/F.dsf",
                                       "/v1/files/data%5Cdsond%5CTest%5CF.dsf",
                                       "/v1/files//data/dsond/Test/f.DSF", NULL};
    for (int i = 0; same[i] != NULL; i++) {
        put_bytes(&s, same[i], data, len, &r);
        CHECK_MSG(r.status == 200, "PUT %s: %s", same[i], api_describe(&r));
        CHECK_STR(api_json_str(r.json, "status"), "unchanged");
        CHECK_STR(api_json_str(r.json, "path"), FIGURE_PATH);
        api_response_free(&r);
    }
    char *before = snapshot(&s, FIGURE_URL);
    static const struct {
        const char *url, *code;
    } bad[] = {
        {"/v1/files/data/../x.dsf", "path-escape"},
        {"/v1/files/data/dsond/Test/../../../F.dsf", "path-escape"},
        {"/v1/files/data/x%01y.dsf", "invalid-path"},
        {"/v1/files/C:/dev/x.dsf", "path-escape"},
        {"/v1/files/C%3A/dev/x.dsf", "path-escape"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        put_bytes(&s, bad[i].url, data, len, &r);
        CHECK_MSG(r.status == 400, "PUT %s: %s", bad[i].url, api_describe(&r));
        CHECK_PROBLEM(r, 400, bad[i].code);
        api_response_free(&r);
    }
    /* asset_info.id that is a host path (as real Windows exports write it). */
    static const char *const host_ids[] = {"C:/dev/x.dsf", "/C%3A/dev/x.dsf", NULL};
    for (int i = 0; host_ids[i] != NULL; i++) {
        json_t *doc = fixture_json("api_figure.dsf");
        json_object_set_new(json_object_get(doc, "asset_info"), "id", json_string(host_ids[i]));
        char *drive = dump(doc);
        json_decref(doc);
        api_post_text(&s, "/v1/files", drive, &r);
        CHECK_MSG(r.status == 400, "POST asset_info.id %s: %s", host_ids[i], api_describe(&r));
        CHECK_PROBLEM(r, 400, "path-escape");
        CHECK_FIELD(r, "/asset_info/id");
        api_response_free(&r);
        free(drive);
    }
    api_delete(&s, "/v1/files/data/../x.dsf", &r);
    CHECK_PROBLEM(r, 400, "path-escape");
    api_response_free(&r);
    api_get(&s, "/v1/files/data/../x.dsf", &r);
    CHECK_PROBLEM(r, 400, "path-escape");
    api_response_free(&r);
    CHECK_SNAPSHOT(&s, FIGURE_URL, before, "bad content paths");
    free(before);
    free(data);
    api_server_cleanup(&s);
}

TEST(nul_in_content_path_is_rejected)
{
    /* MHD percent-decodes the URL in place, so "%00" ends the C string. */
    struct api_server s;
    if (!start(&s, NULL))
        return;
    size_t len = 0;
    char *data = fixture("api_figure.dsf", &len);
    struct api_response r;
    put_bytes(&s, "/v1/files/data/x.dsf%00.txt", data, len, &r);
    CHECK_MSG(r.status == 400, "PUT /v1/files/data/x.dsf%%00.txt: expected 400, got %s",
              api_describe(&r));
    CHECK_PROBLEM(r, 400, "invalid-path");
    api_response_free(&r);
    api_get(&s, "/v1/files/data/x.dsf%00.txt", &r);
    CHECK_PROBLEM(r, 400, "invalid-path");
    api_response_free(&r);
    char *q = api_escape("/data/x.dsf%00.txt#A");
    char url[512];
    snprintf(url, sizeof url, "/v1/nodes?uri=%s", q);
    free(q);
    api_get(&s, url, &r);
    CHECK_MSG(r.status == 400, "GET %s: %s", url, api_describe(&r));
    api_response_free(&r);
    api_get(&s, "/v1/files/data/x.dsf", &r);
    CHECK_MSG(r.status == 404, "the %%00 upload landed at /data/x.dsf: %s", api_describe(&r));
    api_response_free(&r);
    free(data);
    api_server_cleanup(&s);
}

/* ==== text that is not UTF-8 (issue 10, finding 2) ==== */

/* The figure answers a transform query (every node) with 200. */
#define CHECK_FIGURE_ANSWERS(s) check_figure_answers_at((s), __FILE__, __LINE__)
static void check_figure_answers_at(const struct api_server *s, const char *file, int line)
{
    json_t *answer = transform_at(s, "{\"figure\": \"" FIGURE_URI "\"}", file, line);
    if (answer != NULL && json_array_size(json_object_get(answer, "nodes")) != 3)
        harness_fail(file, line, "the figure answers with %zu nodes, expected 3",
                     json_array_size(json_object_get(answer, "nodes")));
    json_decref(answer);
}

/* A 400 invalid-utf8 problem (a JSON body, so UTF-8) naming `field`, when
 * not NULL; `what` says which request in a failure. */
static void check_invalid_utf8_at(const struct api_response *r, const char *field,
                                  const char *what, const char *file, int line)
{
    if (r->status != 400)
        harness_fail(file, line, "%s: %s, expected 400 invalid-utf8", what, api_describe(r));
    check_problem_at(r, 400, "invalid-utf8", file, line);
    const char *got = api_json_str(r->json, "field");
    if (field != NULL && (got == NULL || strcmp(got, field) != 0))
        harness_fail(file, line, "%s: problem field \"%s\", expected \"%s\"", what,
                     got != NULL ? got : "(none)", field);
}
#define CHECK_INVALID_UTF8(r, field, what)                                                 \
    check_invalid_utf8_at(&(r), (field), (what), __FILE__, __LINE__)

TEST(non_utf8_content_path_is_400_and_stores_nothing)
{
    /* The finding: PUT /v1/files/d/%ff.dsf was committed, then answered 500
     * out-of-memory, and every listing, the file's routes and transform
     * queries answered 500 from then on. */
    struct api_server s;
    if (!start(&s, NULL))
        return;
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    size_t len = 0;
    char *data = fixture("api_figure.dsf", &len);
    char *before = snapshot(&s, FIGURE_URL);
    struct api_response r;
    put_bytes(&s, "/v1/files/d/%ff.dsf", data, len, &r);
    CHECK_INVALID_UTF8(r, "path", "PUT /v1/files/d/%ff.dsf");
    api_response_free(&r);
    api_get(&s, "/v1/files", &r);
    CHECK_OK(r, 200);
    CHECK_INT(json_array_size(json_object_get(r.json, "files")), 1);
    api_response_free(&r);
    CHECK_FIGURE_ANSWERS(&s);
    CHECK_SNAPSHOT(&s, FIGURE_URL, before, "PUT /v1/files/d/%ff.dsf");

    /* Every way a path can fail to be UTF-8 once decoded, through each route
     * that takes a path. */
    static const char *const bad[] = {
        "/v1/files/d/%ff.dsf",           /* a byte UTF-8 never uses */
        "/v1/files/d/%c3%28.dsf",        /* a lead byte without its continuation */
        "/v1/files/d/%e2%82.dsf",        /* a sequence cut short */
        "/v1/files/d/..%c0%af..%c0%afx.dsf", /* overlong '/' */
        "/v1/files/d/%ed%a0%80.dsf",     /* a surrogate */
        "/v1/files/d/%f4%90%80%80.dsf",  /* past U+10FFFF */
        "/v1/files/d%ff/x.dsf",          /* in a folder name */
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        put_bytes(&s, bad[i], data, len, &r);
        CHECK_INVALID_UTF8(r, "path", bad[i]);
        api_response_free(&r);
        api_get(&s, bad[i], &r);
        CHECK_INVALID_UTF8(r, "path", bad[i]);
        api_response_free(&r);
        char nodes[256];
        snprintf(nodes, sizeof nodes, "%s/nodes", bad[i]);
        api_get(&s, nodes, &r);
        CHECK_INVALID_UTF8(r, "path", nodes);
        api_response_free(&r);
        api_delete(&s, bad[i], &r);
        CHECK_INVALID_UTF8(r, "path", bad[i]);
        api_response_free(&r);
    }
    CHECK_SNAPSHOT(&s, FIGURE_URL, before, "paths that are not UTF-8");
    CHECK_FIGURE_ANSWERS(&s);

    /* UTF-8 of every length is a content path like any other. */
    put_bytes(&s, "/v1/files/d/caf%C3%A9%20%E2%82%AC%20%F0%9F%98%80.dsf", data, len, &r);
    CHECK_OK(r, 201);
    CHECK_STR(api_json_str(r.json, "path"), "/d/caf\xC3\xA9 \xE2\x82\xAC \xF0\x9F\x98\x80.dsf");
    CHECK_STR(api_json_str(r.json, "uri"), "/d/caf%C3%A9%20%E2%82%AC%20%F0%9F%98%80.dsf");
    api_response_free(&r);
    api_get(&s, "/v1/files", &r);
    CHECK_OK(r, 200);
    CHECK_INT(json_array_size(json_object_get(r.json, "files")), 2);
    api_response_free(&r);
    api_get(&s, "/v1/files/d/caf%C3%A9%20%E2%82%AC%20%F0%9F%98%80.dsf/nodes", &r);
    CHECK_OK(r, 200);
    CHECK_INT(json_array_size(json_object_get(r.json, "nodes")), 3);
    api_response_free(&r);
    free(before);
    free(data);
    api_server_cleanup(&s);
}

#define BAD_DOC_URL "/v1/files/data/dsond/Test/Bad.dsf"
#define DOC_HEAD "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"/data/dsond/Test/Bad.dsf\"},"

TEST(non_utf8_references_and_asset_ids_are_400_naming_the_pointer)
{
    /* Ids are kept as written, but every reference is percent-decoded: a %ff
     * in one decodes to a byte that is not UTF-8. Before the fix, a path in
     * a reference was committed and listed as unresolved, which no answer
     * could then hold (500 out-of-memory for the file, /v1/unresolved and
     * the upload itself); a same-file id was a 422 unknown-parent. */
    struct api_server s;
    if (!start(&s, NULL))
        return;
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    char *before = snapshot(&s, FIGURE_URL);
    static const struct {
        const char *doc, *field;
    } cases[] = {
        {DOC_HEAD "\"node_library\":[{\"id\":\"a\"},{\"id\":\"b\",\"parent\":\"/data/x%ff.dsf#a\"}]}",
         "/node_library/1/parent"},
        {DOC_HEAD "\"node_library\":[{\"id\":\"a\"},{\"id\":\"b\",\"parent\":\"#bone%ff\"}]}",
         "/node_library/1/parent"},
        {DOC_HEAD "\"node_library\":[{\"id\":\"a\"},{\"id\":\"b\",\"parent\":\"#a%c0%af\"}]}",
         "/node_library/1/parent"},
        {DOC_HEAD "\"node_library\":[{\"id\":\"a\",\"source\":\"/data/y%ff.dsf#a\"}]}",
         "/node_library/0/source"},
        {DOC_HEAD "\"node_library\":[{\"id\":\"a\",\"source\":\"#a%ed%a0%80\"}]}",
         "/node_library/0/source"},
        {DOC_HEAD "\"modifier_library\":[{\"id\":\"m\",\"parent\":\"/data/x%ff.dsf#geo\"}]}",
         "/modifier_library/0/parent"},
        {DOC_HEAD "\"modifier_library\":[{\"id\":\"m\",\"channel\":{\"id\":\"v\",\"type\":"
                  "\"alias\",\"target_channel\":\"F:/data/dsond/Test/F.dsf#F%ff?rotation/x\"}}]}",
         "/modifier_library/0/channel/target_channel"},
        {DOC_HEAD "\"modifier_library\":[{\"id\":\"m\",\"channel\":{\"id\":\"value\"},"
                  "\"formulas\":[{\"output\":\"A:/data/dsond/Test/F%ff.dsf#A?rotation/x\","
                  "\"operations\":[{\"op\":\"push\",\"url\":\"#m?value\"}]}]}]}",
         "/modifier_library/0/formulas/0/output"},
        {DOC_HEAD "\"modifier_library\":[{\"id\":\"m\",\"channel\":{\"id\":\"value\"},"
                  "\"formulas\":[{\"output\":\"A:/data/dsond/Test/F.dsf#A?rotation/x\","
                  "\"operations\":[{\"op\":\"push\",\"url\":\"#m%ff?value\"}]}]}]}",
         "/modifier_library/0/formulas/0/operations/0"},
        {DOC_HEAD "\"scene\":{\"nodes\":[{\"id\":\"i\",\"url\":\"/data/x%ff.dsf#F\"}]}}",
         "/scene/nodes/0/url"},
        {DOC_HEAD "\"scene\":{\"nodes\":[{\"id\":\"i\",\"url\":\"" FIGURE_URI "\"},"
                  "{\"id\":\"j\",\"url\":\"" FIGURE_PATH "#A\",\"parent\":\"#i%ff\"}]}}",
         "/scene/nodes/1/parent"},
        {DOC_HEAD "\"scene\":{\"nodes\":[{\"id\":\"i\",\"url\":\"" FIGURE_URI "\"},"
                  "{\"id\":\"j\",\"url\":\"" FIGURE_PATH "#A\",\"parent_in_place\":\"#i%ff\"}]}}",
         "/scene/nodes/1/parent_in_place"},
    };
    struct api_response r;
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        api_put(&s, BAD_DOC_URL, cases[i].doc, strlen(cases[i].doc), &r);
        CHECK_INVALID_UTF8(r, cases[i].field, cases[i].doc);
        api_response_free(&r);
        /* POST takes the path from asset_info.id, then fails the same way. */
        api_post_text(&s, "/v1/files", cases[i].doc, &r);
        CHECK_INVALID_UTF8(r, cases[i].field, cases[i].doc);
        api_response_free(&r);
    }
    /* asset_info.id is percent-decoded into the content path. */
    static const char *const ids[] = {"/data/x%ff.dsf", "/data/x%e2%82.dsf", "/data%ff/x.dsf"};
    for (size_t i = 0; i < sizeof ids / sizeof ids[0]; i++) {
        char doc[512];
        snprintf(doc, sizeof doc,
                 "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"%s\"},"
                 "\"node_library\":[{\"id\":\"a\"}]}",
                 ids[i]);
        api_post_text(&s, "/v1/files", doc, &r);
        CHECK_INVALID_UTF8(r, "/asset_info/id", doc);
        api_response_free(&r);
    }
    CHECK_SNAPSHOT(&s, FIGURE_URL, before, "documents with references that are not UTF-8");
    api_get(&s, BAD_DOC_URL, &r);
    CHECK_PROBLEM(r, 404, "file-not-found");
    api_response_free(&r);
    CHECK_FIGURE_ANSWERS(&s);

    /* A node id is not decoded: "a%ffb" is those five characters, and a
     * reference to it encodes its '%' as %25. */
    const char *doc = DOC_HEAD "\"node_library\":[{\"id\":\"a%ffb\",\"type\":\"figure\"},"
                               "{\"id\":\"c\",\"type\":\"bone\",\"parent\":\"#a%25ffb\"}]}";
    api_put(&s, BAD_DOC_URL, doc, strlen(doc), &r);
    CHECK_OK(r, 201);
    api_response_free(&r);
    json_t *nodes = GET_JSON(&s, BAD_DOC_URL "/nodes");
    json_t *first = json_array_get(json_object_get(nodes, "nodes"), 0);
    CHECK_STR(api_json_str(first, "id"), "a%ffb");
    CHECK_STR(api_json_str(first, "uri"), "/data/dsond/Test/Bad.dsf#a%25ffb");
    json_decref(nodes);
    json_t *answer = TRANSFORM(&s, "{\"figure\": \"/data/dsond/Test/Bad.dsf#a%25ffb\"}");
    CHECK_INT(json_array_size(json_object_get(answer, "nodes")), 2);
    json_decref(answer);
    api_get(&s, "/v1/files", &r);
    CHECK_OK(r, 200);
    api_response_free(&r);
    free(before);
    api_server_cleanup(&s);
}

TEST(non_utf8_query_parameters_and_channel_keys_are_400)
{
    /* Nothing is stored here, but each of these was echoed into an answer
     * that jansson could not build: an empty 404 body, or a 500. */
    struct api_server s;
    if (!start(&s, NULL))
        return;
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    struct api_response r;
    static const char *const urls[] = {
        "/v1/nodes?uri=%2Fdata%2Fx%ff.dsf%23A",
        "/v1/nodes?uri=%2Fdata%2Fdsond%2FTest%2FF.dsf%23A%ff",
        "/v1/modifiers?uri=%2Fdata%2Fx%ff.dsf%23m",
        "/v1/transforms?figure=%2Fdata%2Fx%ff.dsf%23F",
        "/v1/transforms?node=%2Fdata%2Fdsond%2FTest%2FF.dsf%23B%ff",
        "/v1/transforms?figure=%2Fdata%2Fdsond%2FTest%2FF.dsf%23F&A%ff%3Frotation%2Fx=10",
        "/v1/transforms?figure=%2Fdata%2Fdsond%2FTest%2FF.dsf%23F&A%253F%ff%3Frotation%2Fx=10",
        "/v1/transforms?figure=%2Fdata%2Fdsond%2FTest%2FF.dsf%23F&%23A%ff%3Frotation%2Fx=10",
    };
    for (size_t i = 0; i < sizeof urls / sizeof urls[0]; i++) {
        api_get(&s, urls[i], &r);
        CHECK_INVALID_UTF8(r, NULL, urls[i]);
        api_response_free(&r);
    }
    /* A channel key with %ff inside a JSON request decodes to the same. */
    api_post_text(&s, "/v1/transforms",
                  "{\"figure\": \"" FIGURE_URI "\", \"channels\": {\"#A%ff?rotation/x\": 10}}",
                  &r);
    CHECK_INVALID_UTF8(r, "#A%ff?rotation/x", "a channel key with %ff");
    api_response_free(&r);
    CHECK_FIGURE_ANSWERS(&s);
    api_server_cleanup(&s);
}

TEST(cross_file_parent_cycle_is_409_listing_the_cycle)
{
    struct api_server s;
    if (!start(&s, NULL))
        return;
    const char *x = "{\"file_version\": \"0.6.0.0\", \"asset_info\": {\"id\": \"/data/cyc/X.dsf\"},"
                    " \"node_library\": [{\"id\": \"a\", \"type\": \"bone\", \"parent\": "
                    "\"/data/cyc/Y.dsf#b\"}]}";
    const char *y = "{\"file_version\": \"0.6.0.0\", \"asset_info\": {\"id\": \"/data/cyc/Y.dsf\"},"
                    " \"node_library\": [{\"id\": \"b\", \"type\": \"bone\", \"parent\": "
                    "\"/data/cyc/X.dsf#a\"}]}";
    struct api_response r;
    api_post_text(&s, "/v1/files", x, &r);
    CHECK_OK(r, 201);
    api_response_free(&r);
    api_post_text(&s, "/v1/files", y, &r);
    CHECK_OK(r, 201);
    api_response_free(&r);
    static const char *const queries[] = {"{\"figure\": \"/data/cyc/X.dsf#a\"}",
                                          "{\"nodes\": [\"/data/cyc/X.dsf#a\"]}",
                                          "{\"nodes\": [\"/data/cyc/Y.dsf#b\"]}", NULL};
    for (int i = 0; queries[i] != NULL; i++) {
        api_post_text(&s, "/v1/transforms", queries[i], &r);
        CHECK_PROBLEM(r, 409, "reference-cycle");
        json_t *cycle = json_object_get(r.json, "cycle");
        bool has_a = false, has_b = false;
        size_t k;
        json_t *entry;
        json_array_foreach(cycle, k, entry)
        {
            has_a = has_a || strcmp(json_string_value(entry), "/data/cyc/X.dsf#a") == 0;
            has_b = has_b || strcmp(json_string_value(entry), "/data/cyc/Y.dsf#b") == 0;
        }
        CHECK_MSG(has_a && has_b, "%s: \"cycle\" should list both a and b: %s", queries[i],
                  r.body);
        api_response_free(&r);
    }
    /* The node view still answers. */
    json_t *node = GET_JSON(&s, "/v1/nodes?uri=%2Fdata%2Fcyc%2FX.dsf%23a");
    CHECK_STR(api_json_str(node, "parent"), "/data/cyc/Y.dsf#b");
    json_decref(node);
    api_server_cleanup(&s);
}

TEST(non_finite_results_never_yield_short_arrays)
{
    struct api_server s;
    if (!start(&s, NULL))
        return;
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    static const char *const requests[] = {
        "{\"figure\": \"" FIGURE_URI "\", \"channels\": {\"A?general_scale\": 1e308}}",
        "{\"figure\": \"" FIGURE_URI "\", \"channels\": {\"F?translation/x\": 1e308, "
        "\"A?translation/x\": 1e308}}",
        NULL,
    };
    for (int i = 0; requests[i] != NULL; i++) {
        struct api_response r;
        api_post_text(&s, "/v1/transforms", requests[i], &r);
        if (r.status == 200) {
            /* A 200 must still be well formed: 16/3/4/9 numbers per node. */
            size_t k;
            json_t *entry;
            json_array_foreach(json_object_get(r.json, "nodes"), k, entry)
            {
                CHECK_MSG(json_array_size(json_object_get(entry, "matrix")) == 16 &&
                              json_array_size(json_object_get(entry, "position")) == 3 &&
                              json_array_size(json_object_get(entry, "scale")) == 9,
                          "%s: node %s has matrix/position/scale of %zu/%zu/%zu numbers "
                          "(a non-finite value was dropped)",
                          requests[i], api_json_str(entry, "id"),
                          json_array_size(json_object_get(entry, "matrix")),
                          json_array_size(json_object_get(entry, "position")),
                          json_array_size(json_object_get(entry, "scale")));
            }
        }
        /* query.h: ERR_UNPROCESSABLE "non-finite-result". */
        CHECK_PROBLEM(r, 422, "non-finite-result");
        api_response_free(&r);
    }
    api_server_cleanup(&s);
}

/* One worker process: its own files, queries on them, and on the shared figure. */
static int concurrent_worker(const struct api_server *s, int worker, const char *figure,
                             size_t len)
{
    int failures = 0;
    for (int i = 0; i < 6; i++) {
        char url[256], request[512];
        snprintf(url, sizeof url, "/v1/files/data/par/w%d/f%d.dsf", worker, i);
        struct api_response r;
        api_put(s, url, figure, len, &r);
        if (r.status != 201) {
            fprintf(stderr, "    worker %d PUT %s: %s\n", worker, url, api_describe(&r));
            failures++;
        }
        api_response_free(&r);
        snprintf(request, sizeof request,
                 "{\"figure\": \"/data/par/w%d/f%d.dsf#F\", \"channels\": {\"A?rotation/z\": 90}}",
                 worker, i);
        api_post_text(s, "/v1/transforms", request, &r);
        json_t *b = answer_node(r.json, "B");
        if (r.status != 200 || b == NULL ||
            fabs(api_json_at(json_object_get(b, "position"), 0) + 100) > 1e-9) {
            fprintf(stderr, "    worker %d transform: %s\n", worker, api_describe(&r));
            failures++;
        }
        api_response_free(&r);
        api_post_text(s, "/v1/transforms", "{\"figure\": \"" FIGURE_URI "\"}", &r);
        if (r.status != 200) {
            fprintf(stderr, "    worker %d shared transform: %s\n", worker, api_describe(&r));
            failures++;
        }
        api_response_free(&r);
        api_get(s, "/v1/files?limit=5", &r);
        if (r.status != 200) {
            fprintf(stderr, "    worker %d list: %s\n", worker, api_describe(&r));
            failures++;
        }
        api_response_free(&r);
    }
    return failures;
}

TEST(concurrent_ingests_and_queries)
{
    enum { WORKERS = 8 };
    struct api_server s;
    if (!start(&s, NULL))
        return;
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    size_t len = 0;
    char *figure = fixture("api_figure.dsf", &len);
    pid_t pids[WORKERS];
    fflush(NULL);
    for (int w = 0; w < WORKERS; w++) {
        pids[w] = fork();
        if (pids[w] == 0)
            _exit(concurrent_worker(&s, w, figure, len) == 0 ? 0 : 1);
    }
    for (int w = 0; w < WORKERS; w++) {
        int status = 0;
        if (pids[w] < 0) {
            CHECK_MSG(0, "fork failed for worker %d", w);
            continue;
        }
        waitpid(pids[w], &status, 0);
        CHECK_MSG(WIFEXITED(status) && WEXITSTATUS(status) == 0, "worker %d failed", w);
    }
    json_t *files = GET_JSON(&s, "/v1/files?limit=1000");
    CHECK_INT(json_array_size(json_object_get(files, "files")), 1 + WORKERS * 6);
    json_decref(files);
    free(figure);
    api_server_cleanup(&s);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "api");
}
