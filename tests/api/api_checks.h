/*
 * api_checks: what the api_*_test programs (the topics of the HTTP API's
 * black-box tests) share: the fixture documents they name, checks of
 * problem and transform answers (positions, rotations, scales, and the
 * shape every transform answer has), requests that must succeed, and a
 * snapshot of what a failed write must leave unchanged. Each records a
 * failure at the caller's file and line (the macros) and goes on.
 */
#ifndef DSOND_API_CHECKS_H
#define DSOND_API_CHECKS_H

#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include "../unit/harness.h"
#include "api_client.h"

/* The figure of tests/fixtures/api_figure.dsf, and the keys figure. */
#define FIGURE_PATH "/data/dsond/Test/F.dsf"
#define FIGURE_URL  "/v1/files" FIGURE_PATH
#define FIGURE_URI  FIGURE_PATH "#F"
#define KEYS_PATH   "/data/dsond/Test/Keys.dsf"
#define KEYS_FIG    KEYS_PATH "#Fig"

static const double SQRT_HALF = 0.70710678118654752440;

#define CHECK_FIELD(r, expected)                                                                   \
    do {                                                                                           \
        const char *field_ = api_json_str((r).json, "field");                                      \
        CHECK_MSG(field_ != NULL && strcmp(field_, (expected)) == 0,                               \
                  "problem field \"%s\", expected \"%s\": %s", field_ ? field_ : "(none)",         \
                  (expected), (r).body);                                                           \
    } while (0)

/* `array` holds the `n` numbers of `expected`, each within `eps`. */
void checks_vec_at(const json_t *array, const double *expected, size_t n, double eps,
                   const char *what, const char *file, int line);
/* The answer entry with `id` in answer.nodes, or NULL (borrowed). */
json_t *checks_answer_node(const json_t *answer, const char *id);
/* The entry's rotation is `degrees` about `axis` (0..2). */
void checks_quat_at(const json_t *entry, int axis, double degrees, const char *file, int line);
/* The entry's scale is uniform `s`. */
void checks_scale_at(const json_t *entry, double s, const char *file, int line);
/* The entry's position is (x, y, z), within 1e-9. */
void checks_position_at(const json_t *entry, double x, double y, double z, const char *file,
                        int line);
/* POSTs a transform request; the answer (new) on 200, its shape checked, else
 * NULL after a failure. */
json_t *checks_transform_at(const struct api_server *s, const char *request_text, const char *file,
                            int line);
/* PUTs tests/fixtures/`name` at `url` and checks the answer's status. */
void checks_put_fixture_at(const struct api_server *s, const char *url, const char *name,
                           long status, const char *file, int line);
/* GET `path`: the JSON object answered with 200 (new), else NULL after a failure. */
json_t *checks_get_json_at(const struct api_server *s, const char *path, const char *file,
                           int line);
/* Everything a failed write must leave as it was (new text): the file list,
 * the file's metadata, its nodes, and the unresolved references. */
char *checks_snapshot(const struct api_server *s, const char *file_url);
/* "/v1/transforms?" from key/value pairs (NULL-terminated), escaped (new). */
char *checks_transforms_query(const char *const *pairs);
/* Two answers' nodes agree exactly on id, name, type and the transforms. */
void checks_same_transforms_at(const json_t *a, const json_t *b, const char *what, const char *file,
                               int line);

#define CHECK_VEC(array, eps, what, ...)                                                           \
    do {                                                                                           \
        const double expected_[] = {__VA_ARGS__};                                                  \
        checks_vec_at((array), expected_, sizeof expected_ / sizeof expected_[0], (eps), (what),   \
                      __FILE__, __LINE__);                                                         \
    } while (0)

#define CHECK_QUAT(entry, axis, degrees)                                                           \
    checks_quat_at((entry), (axis), (degrees), __FILE__, __LINE__)

#define CHECK_SCALE(entry, s) checks_scale_at((entry), (s), __FILE__, __LINE__)

#define CHECK_POS(entry, x, y, z) checks_position_at((entry), (x), (y), (z), __FILE__, __LINE__)

#define TRANSFORM(s, text) checks_transform_at((s), (text), __FILE__, __LINE__)

#define PUT_FIXTURE(s, url, name, status)                                                          \
    checks_put_fixture_at((s), (url), (name), (status), __FILE__, __LINE__)

#define GET_JSON(s, path) checks_get_json_at((s), (path), __FILE__, __LINE__)

#define CHECK_SNAPSHOT(s, url, before, what)                                                       \
    do {                                                                                           \
        char *after_ = checks_snapshot((s), (url));                                                \
        CHECK_MSG(after_ != NULL && (before) != NULL && strcmp(after_, (before)) == 0,             \
                  "%s changed the cache:\nbefore: %s\nafter:  %s", (what),                         \
                  (before) ? (before) : "", after_ ? after_ : "");                                 \
        free(after_);                                                                              \
    } while (0)

#define CHECK_SAME_TRANSFORMS(a, b, what)                                                          \
    checks_same_transforms_at((a), (b), (what), __FILE__, __LINE__)

#endif
