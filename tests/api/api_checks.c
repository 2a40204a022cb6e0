/*
 * api_checks: the checks and shorthands the api_*_test programs share.
 */
#include "api_checks.h"

#include <math.h>
#include <stdio.h>

void checks_vec_at(const json_t *array, const double *expected, size_t n, double eps,
                   const char *what, const char *file, int line)
{
    if (!json_is_array(array) || json_array_size(array) != n) {
        char *text = array != NULL ? api_dump(array) : NULL;
        harness_fail(file, line, "%s: expected an array of %zu numbers, got %s", what, n,
                     text ? text : "(nothing)");
        free(text);
        return;
    }
    for (size_t i = 0; i < n; i++) {
        double got = api_json_at(array, i);
        if (!(fabs(got - expected[i]) <= eps)) {
            char *text = api_dump(array);
            harness_fail(file, line, "%s[%zu] == %.17g, expected %.17g (eps %g); all: %s", what, i,
                         got, expected[i], eps, text ? text : "");
            free(text);
            return;
        }
    }
}

/* The answer entry with `id` in answer.nodes, or NULL. */
json_t *checks_answer_node(const json_t *answer, const char *id)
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

void checks_quat_at(const json_t *entry, int axis, double degrees, const char *file, int line)
{
    double q[4];
    axis_quaternion(axis, degrees, q);
    char what[160];
    snprintf(what, sizeof what, "rotation of %s", api_json_str(entry, "id"));
    checks_vec_at(json_object_get(entry, "rotation"), q, 4, 1e-12, what, file, line);
}

void checks_scale_at(const json_t *entry, double s, const char *file, int line)
{
    const double m[9] = {s, 0, 0, 0, s, 0, 0, 0, s};
    char what[160];
    snprintf(what, sizeof what, "scale of %s", api_json_str(entry, "id"));
    checks_vec_at(json_object_get(entry, "scale"), m, 9, 1e-12, what, file, line);
}

void checks_position_at(const json_t *entry, double x, double y, double z, const char *file,
                        int line)
{
    const double p[3] = {x, y, z};
    char what[160];
    snprintf(what, sizeof what, "position of %s", entry ? api_json_str(entry, "id") : "(none)");
    checks_vec_at(json_object_get(entry, "position"), p, 3, 1e-9, what, file, line);
}

/* Structural checks every transform answer must pass. */
static void check_shape_at(const json_t *answer, const char *file, int line)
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
                harness_fail(file, line, "node %zu comes before its parent %s (at %ld)", i, parent,
                             at);
        }
    }
}

/* POSTs a transform request; returns the answer (new) on 200, else NULL after a failure. */
json_t *checks_transform_at(const struct api_server *s, const char *request_text, const char *file,
                            int line)
{
    struct api_response r;
    api_post_text(s, "/v1/transforms", request_text, &r);
    json_t *answer = NULL;
    if (r.status != 200 || !json_is_object(r.json)) {
        harness_fail(file, line, "POST /v1/transforms %s: %s", request_text, api_describe(&r));
    } else {
        answer = json_incref(r.json);
        check_shape_at(answer, file, line);
    }
    api_response_free(&r);
    return answer;
}

/* PUTs a fixture and checks the answer status. */
void checks_put_fixture_at(const struct api_server *s, const char *url, const char *name,
                           long status, const char *file, int line)
{
    size_t len = 0;
    char *data = api_fixture(name, &len);
    if (data == NULL)
        return;
    struct api_response r;
    api_put(s, url, data, len, &r);
    if (r.status != status)
        harness_fail(file, line, "PUT %s (%s): expected %ld, got %s", url, name, status,
                     api_describe(&r));
    api_response_free(&r);
    free(data);
}

json_t *checks_get_json_at(const struct api_server *s, const char *path, const char *file, int line)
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

/* Everything a failed write must leave as it was: the file list, the file's
 * metadata, its nodes, and the unresolved references. */
char *checks_snapshot(const struct api_server *s, const char *file_url)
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
        char *text = r.json != NULL ? api_dump(r.json) : strdup(r.body ? r.body : "");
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

/* Builds "/v1/transforms?" from key/value pairs (NULL-terminated), escaped. */
char *checks_transforms_query(const char *const *pairs)
{
    size_t cap = 8192, used = 0;
    char *out = malloc(cap);
    if (out == NULL)
        return NULL;
    used = (size_t)snprintf(out, cap, "/v1/transforms");
    for (int i = 0; pairs[i] != NULL; i += 2) {
        char *k = api_escape(pairs[i]);
        char *v = pairs[i + 1] != NULL ? api_escape(pairs[i + 1]) : NULL;
        used += (size_t)snprintf(out + used, cap - used, "%c%s%s%s", i == 0 ? '?' : '&', k ? k : "",
                                 v ? "=" : "", v ? v : "");
        free(k);
        free(v);
    }
    return out;
}

/* Compares two answers' nodes on id, matrix, position, rotation, scale (exact). */
void checks_same_transforms_at(const json_t *a, const json_t *b, const char *what, const char *file,
                               int line)
{
    json_t *na = json_object_get(a, "nodes"), *nb = json_object_get(b, "nodes");
    if (json_array_size(na) != json_array_size(nb) || json_array_size(na) == 0) {
        harness_fail(file, line, "%s: %zu nodes vs %zu", what, json_array_size(na),
                     json_array_size(nb));
        return;
    }
    static const char *const members[] = {"id",       "name",     "type",  "matrix",
                                          "position", "rotation", "scale", NULL};
    for (size_t i = 0; i < json_array_size(na); i++) {
        for (int m = 0; members[m] != NULL; m++) {
            json_t *x = json_object_get(json_array_get(na, i), members[m]);
            json_t *y = json_object_get(json_array_get(nb, i), members[m]);
            if (x == NULL || !json_equal(x, y)) {
                char *tx = x ? api_dump(x) : NULL, *ty = y ? api_dump(y) : NULL;
                harness_fail(file, line, "%s: node %zu %s differs: %s vs %s", what, i, members[m],
                             tx ? tx : "(none)", ty ? ty : "(none)");
                free(tx);
                free(ty);
                return;
            }
        }
    }
}
