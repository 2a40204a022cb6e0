/*
 * api_transforms_test: transform queries: the worked example, nodes and a
 * figure with nodes, GET matching POST, every channel key form, unmatched and
 * malformed keys, clamping, base values, a parent cycle across files (409)
 * and non-finite results.
 *
 * One of the topics of the HTTP API's black-box tests (api_checks.h has what
 * they share): every test starts its own server on its own temporary
 * database (the harness runs each test in a forked child), talks to it with
 * libcurl and stops it with SIGTERM, which must end it with status 0 and a
 * clean stderr. Fixtures are tests/fixtures/api_* (or $DSOND_FIXTURES).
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
#include "api_checks.h"
#include "api_client.h"
#include "sha256.h"

TEST(transforms_worked_example)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    json_t *answer = TRANSFORM(&s, "{\"figure\": \"" FIGURE_URI "\", "
                                   "\"channels\": {\"A?rotation/z\": 90}}");
    json_t *nodes = json_object_get(answer, "nodes");
    CHECK_INT(json_array_size(nodes), 3);
    CHECK_STR(api_json_str(json_array_get(nodes, 0), "id"), "F");
    CHECK_STR(api_json_str(json_array_get(nodes, 1), "id"), "A");
    CHECK_STR(api_json_str(json_array_get(nodes, 2), "id"), "B");
    json_t *f = checks_answer_node(answer, "F"), *a = checks_answer_node(answer, "A"),
           *b = checks_answer_node(answer, "B");
    CHECK(json_is_null(json_object_get(f, "parent")));
    CHECK_STR(api_json_str(f, "uri"), FIGURE_URI);
    CHECK_STR(api_json_str(f, "type"), "figure");
    CHECK_STR(api_json_str(a, "parent"), FIGURE_URI);
    CHECK_STR(api_json_str(b, "parent"), FIGURE_PATH "#A");
    CHECK_STR(api_json_str(b, "type"), "bone");
    CHECK_VEC(json_object_get(f, "matrix"), 1e-12, "F matrix", 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0,
              0, 0, 0, 1);
    CHECK_POS(f, 0, 0, 0);
    CHECK_QUAT(f, 0, 0);
    CHECK_SCALE(f, 1);
    CHECK_POS(a, 0, 100, 0);
    CHECK_SCALE(a, 2);
    CHECK_VEC(json_object_get(a, "rotation"), 1e-12, "A rotation", 0, 0, SQRT_HALF, SQRT_HALF);
    CHECK_VEC(json_object_get(a, "matrix"), 1e-12, "A matrix", 0, 2, 0, 0, -2, 0, 0, 0, 0, 0, 2, 0,
              0, 100, 0, 1);
    CHECK_POS(b, -100, 100, 0);
    CHECK_SCALE(b, 1);
    CHECK_VEC(json_object_get(b, "rotation"), 1e-12, "B rotation", 0, 0, SQRT_HALF, SQRT_HALF);
    CHECK_VEC(json_object_get(b, "matrix"), 1e-12, "B matrix", 0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 1, 0,
              -100, 100, 0, 1);
    CHECK_INT(json_array_size(json_object_get(answer, "clamped")), 0);
    CHECK_INT(json_array_size(json_object_get(answer, "unmatched")), 0);
    json_decref(answer);

    /* At rest: B sits 50 above A, doubled by A's scale. */
    answer = TRANSFORM(&s, "{\"figure\": \"" FIGURE_URI "\"}");
    CHECK_POS(checks_answer_node(answer, "A"), 0, 100, 0);
    CHECK_QUAT(checks_answer_node(answer, "A"), 2, 0);
    CHECK_POS(checks_answer_node(answer, "B"), 0, 200, 0);
    CHECK_SCALE(checks_answer_node(answer, "B"), 1);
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
    CHECK(checks_answer_node(answer, "F") == NULL);
    CHECK_POS(checks_answer_node(answer, "B"), -100, 100, 0);
    json_decref(answer);
    api_server_cleanup(&s);
}

TEST(transforms_nodes_and_figure_plus_nodes)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    PUT_FIXTURE(&s, FIGURE_URL, "api_figure.dsf", 201);
    json_t *answer = TRANSFORM(&s, "{\"nodes\": [\"" FIGURE_PATH "#B\"], "
                                   "\"channels\": {\"A?rotation/z\": 90}}");
    CHECK_INT(json_array_size(json_object_get(answer, "nodes")), 1);
    CHECK_POS(checks_answer_node(answer, "B"), -100, 100, 0);
    CHECK_SCALE(checks_answer_node(answer, "B"), 1);
    CHECK_INT(json_array_size(json_object_get(answer, "unmatched")), 0);
    json_decref(answer);

    answer = TRANSFORM(&s, "{\"figure\": \"" FIGURE_URI "\", \"nodes\": [\"#B\", \"" FIGURE_PATH
                           "#A\"], \"channels\": {\"A?rotation/z\": 90}}");
    json_t *nodes = json_object_get(answer, "nodes");
    CHECK_INT(json_array_size(nodes), 2);
    CHECK_STR(api_json_str(json_array_get(nodes, 0), "id"), "A");
    CHECK_STR(api_json_str(json_array_get(nodes, 1), "id"), "B");
    CHECK_POS(checks_answer_node(answer, "A"), 0, 100, 0);
    CHECK_POS(checks_answer_node(answer, "B"), -100, 100, 0);
    json_decref(answer);

    /* nodes alone, children listed first: answered parents first. */
    answer = TRANSFORM(&s, "{\"nodes\": [\"" FIGURE_PATH "#B\", \"" FIGURE_PATH "#F\"]}");
    nodes = json_object_get(answer, "nodes");
    CHECK_INT(json_array_size(nodes), 2);
    CHECK_STR(api_json_str(json_array_get(nodes, 0), "id"), "F");
    CHECK_STR(api_json_str(json_array_get(nodes, 1), "id"), "B");
    CHECK_POS(checks_answer_node(answer, "B"), 0, 200, 0);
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
    if (!api_start(&s, NULL))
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
        char *path = checks_transforms_query(cases[i].pairs);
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
    char *text = api_dump(request);
    json_decref(request);
    json_t *answer = checks_transform_at(s, text, file, line);
    free(text);
    if (answer == NULL)
        return NULL;
    if (json_array_size(json_object_get(answer, "unmatched")) != 0)
        harness_fail(file, line, "key \"%s\" unmatched", key);
    char number[64];
    snprintf(number, sizeof number, "%.17g", value);
    const char *pairs[] = {"figure", KEYS_FIG, key, number, NULL};
    char *path = checks_transforms_query(pairs);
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
    if (!api_start(&s, NULL))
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
        json_t *node = checks_answer_node(answer, rotations[i].node);
        CHECK_MSG(node != NULL, "%s: no node %s", rotations[i].key, rotations[i].node);
        if (node != NULL)
            checks_quat_at(node, rotations[i].axis, rotations[i].degrees, __FILE__, __LINE__);
        /* Nothing else turned: the figure stays at rest. */
        CHECK_QUAT(checks_answer_node(answer, "Fig"), 0, 0);
        json_decref(answer);
    }

    /* The figure itself through @selection. */
    json_t *answer = ONE_KEY(&s, "name://@selection:?translation/x", 7);
    CHECK_POS(checks_answer_node(answer, "Fig"), 7, 0, 0);
    CHECK_POS(checks_answer_node(answer, "hip"), 7, 100, 0);
    json_decref(answer);
    answer = ONE_KEY(&s, "Fig?translation/x", 7);
    CHECK_POS(checks_answer_node(answer, "hip"), 7, 100, 0);
    json_decref(answer);

    /* General scale in both spellings; a bone child of a bone does not inherit it. */
    static const char *const scales[] = {"hip?scale/general", "hip?general_scale",
                                         "hip?scale/general/value", "#hip?general_scale/value",
                                         NULL};
    for (int i = 0; scales[i] != NULL; i++) {
        answer = ONE_KEY(&s, scales[i], 2);
        CHECK_SCALE(checks_answer_node(answer, "hip"), 2);
        CHECK_SCALE(checks_answer_node(answer, "l Shldr"), 1);
        CHECK_POS(checks_answer_node(answer, "l Shldr"), 20, 200, 0);
        json_decref(answer);
    }
    answer = ONE_KEY(&s, "hip?scale/x", 3);
    CHECK_VEC(json_object_get(checks_answer_node(answer, "hip"), "scale"), 1e-12, "hip scale/x", 3,
              0, 0, 0, 1, 0, 0, 0, 1);
    json_decref(answer);
    answer = ONE_KEY(&s, "hip?translation/y", 5);
    CHECK_POS(checks_answer_node(answer, "hip"), 0, 105, 0);
    CHECK_POS(checks_answer_node(answer, "l Shldr"), 10, 155, 0);
    json_decref(answer);

    /* Several forms together, each to its own channel. */
    answer =
        TRANSFORM(&s, "{\"figure\": \"" KEYS_FIG "\", \"channels\": {"
                      "\"hip?rotation/z\": 90, \"Forearm?translation/x\": 1, "
                      "\"#b2?translation/y\": 2, \"name://@selection/Forearm:?translation/z\": 3, "
                      "\"" KEYS_PATH "#clampy?rotation/y\": 5}}");
    CHECK_INT(json_array_size(json_object_get(answer, "unmatched")), 0);
    CHECK_QUAT(checks_answer_node(answer, "hip"), 2, 90);
    json_decref(answer);
    api_server_cleanup(&s);
}

TEST(channel_keys_unmatched_and_strict)
{
    struct api_server s;
    if (!api_start(&s, NULL))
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
            found =
                found || strcmp(json_string_value(json_array_get(unmatched, k)), expected[i]) == 0;
        CHECK_MSG(found, "\"%s\" not listed as unmatched", expected[i]);
    }
    CHECK_QUAT(checks_answer_node(answer, "hip"), 2, 90);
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
    char *path = checks_transforms_query(pairs);
    api_get(&s, path, &r);
    CHECK_PROBLEM(r, 422, "unmatched-channel-keys");
    api_response_free(&r);
    free(path);
    const char *lenient[] = {"figure", KEYS_FIG, "nobody?rotation/x", "5", "strict", "false", NULL};
    path = checks_transforms_query(lenient);
    api_get(&s, path, &r);
    CHECK_OK(r, 200);
    CHECK_INT(json_array_size(json_object_get(r.json, "unmatched")), 1);
    api_response_free(&r);
    free(path);

    /* strict with every key matched is fine. */
    answer = TRANSFORM(&s, "{\"figure\": \"" KEYS_FIG "\", \"strict\": true, \"channels\": "
                           "{\"hip?rotation/z\": 90}}");
    CHECK_QUAT(checks_answer_node(answer, "hip"), 2, 90);
    json_decref(answer);
    api_server_cleanup(&s);
}

TEST(channel_keys_malformed_are_400_naming_the_key)
{
    struct api_server s;
    if (!api_start(&s, NULL))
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
        json_t *request =
            json_pack("{s:s, s:{s:i}}", "figure", KEYS_FIG, "channels", keys[i].key, 5);
        struct api_response r;
        api_post_json(&s, "/v1/transforms", request, &r);
        CHECK_MSG(r.status == 400, "POST key \"%s\": %s", keys[i].key, api_describe(&r));
        CHECK_PROBLEM(r, 400, keys[i].code);
        CHECK_FIELD(r, keys[i].key);
        api_response_free(&r);
        json_decref(request);
        const char *pairs[] = {"figure", KEYS_FIG, keys[i].key, "5", NULL};
        char *path = checks_transforms_query(pairs);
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
        char *path = checks_transforms_query(pairs);
        struct api_response r;
        api_get(&s, path, &r);
        CHECK_MSG(r.status == 400, "GET value \"%s\": %s", get_values[i], api_describe(&r));
        CHECK_PROBLEM(r, 400, "invalid-channel-value");
        CHECK_FIELD(r, "hip?rotation/x");
        api_response_free(&r);
        free(path);
    }
    static const char *const post_values[] = {"\"x\"", "\"5\"", "null", "true", "[1]", "{}", NULL};
    for (int i = 0; post_values[i] != NULL; i++) {
        char body[512];
        snprintf(body, sizeof body, "{\"figure\": \"%s\", \"channels\": {\"hip?rotation/x\": %s}}",
                 KEYS_FIG, post_values[i]);
        struct api_response r;
        api_post_text(&s, "/v1/transforms", body, &r);
        CHECK_MSG(r.status == 400, "POST value %s: %s", post_values[i], api_describe(&r));
        CHECK_PROBLEM(r, 400, "invalid-channel-value");
        CHECK_FIELD(r, "hip?rotation/x");
        api_response_free(&r);
    }

    /* Two keys for one channel. */
    struct api_response r;
    api_post_text(&s, "/v1/transforms",
                  "{\"figure\": \"" KEYS_FIG "\", \"channels\": "
                  "{\"hip?rotation/x\": 1, \"#hip?rotation/x/value\": 2}}",
                  &r);
    CHECK_PROBLEM(r, 400, "conflicting-channel-keys");
    api_response_free(&r);
    api_get(&s,
            "/v1/transforms?figure=%2Fdata%2Fdsond%2FTest%2FKeys.dsf%23Fig"
            "&hip%3Frotation%2Fx=1&hip%3Frotation%2Fx=2",
            &r);
    CHECK_PROBLEM(r, 400, "conflicting-channel-keys");
    api_response_free(&r);
    api_server_cleanup(&s);
}

TEST(clamping_holds_clamped_channels_only)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    PUT_FIXTURE(&s, "/v1/files" KEYS_PATH, "api_keys.dsf", 201);

    json_t *answer = ONE_KEY(&s, "clampy?rotation/x", 45);
    CHECK_QUAT(checks_answer_node(answer, "clampy"), 0, 10);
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
    CHECK_QUAT(checks_answer_node(answer, "clampy"), 0, -10);
    CHECK_NEAR(api_json_num(json_array_get(json_object_get(answer, "clamped"), 0), "value"), -10,
               0);
    json_decref(answer);

    answer = ONE_KEY(&s, "clampy?rotation/x", 5);
    CHECK_QUAT(checks_answer_node(answer, "clampy"), 0, 5);
    CHECK_INT(json_array_size(json_object_get(answer, "clamped")), 0);
    json_decref(answer);

    /* "clamp": false lets the value through. */
    answer = TRANSFORM(&s, "{\"figure\": \"" KEYS_FIG "\", \"clamp\": false, \"channels\": "
                           "{\"clampy?rotation/x\": 45}}");
    CHECK_QUAT(checks_answer_node(answer, "clampy"), 0, 45);
    CHECK_INT(json_array_size(json_object_get(answer, "clamped")), 0);
    json_decref(answer);
    const char *pairs[] = {"figure", KEYS_FIG, "clampy?rotation/x", "45", "clamp", "false", NULL};
    char *path = checks_transforms_query(pairs);
    struct api_response r;
    api_get(&s, path, &r);
    CHECK_OK(r, 200);
    CHECK_QUAT(checks_answer_node(r.json, "clampy"), 0, 45);
    api_response_free(&r);
    free(path);

    /* Channels with limits but not clamped are never held. */
    answer = ONE_KEY(&s, "clampy?rotation/y", 45);
    CHECK_QUAT(checks_answer_node(answer, "clampy"), 1, 45);
    CHECK_INT(json_array_size(json_object_get(answer, "clamped")), 0);
    json_decref(answer);
    answer = ONE_KEY(&s, "clampy?rotation/z", -45);
    CHECK_QUAT(checks_answer_node(answer, "clampy"), 2, -45);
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
    if (!api_start(&s, NULL))
        return;
    PUT_FIXTURE(&s, "/v1/files" KEYS_PATH, "api_keys.dsf", 201);
    json_t *answer = TRANSFORM(&s, "{\"figure\": \"" KEYS_FIG "\"}");
    CHECK_INT(json_array_size(json_object_get(answer, "nodes")), 6);
    json_t *based = checks_answer_node(answer, "based");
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
    CHECK_POS(checks_answer_node(answer, "based"), 9, 3, 0);
    json_decref(answer);
    answer = ONE_KEY(&s, "based?scale/z", 2);
    CHECK_VEC(json_object_get(checks_answer_node(answer, "based"), "scale"), 1e-12, "based scale",
              4, 0, 0, 0, 3, 0, 0, 0, 2);
    json_decref(answer);
    api_server_cleanup(&s);
}

TEST(cross_file_parent_cycle_is_409_listing_the_cycle)
{
    struct api_server s;
    if (!api_start(&s, NULL))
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
        CHECK_MSG(has_a && has_b, "%s: \"cycle\" should list both a and b: %s", queries[i], r.body);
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
    if (!api_start(&s, NULL))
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

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "api_transforms");
}
