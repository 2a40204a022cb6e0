/*
 * test_pose: animation keys and their interpolation against hand-computed
 * values, and pose presets applied to figures through the core API: the
 * real roblox_hand_grip.duf on a Genesis 9 hand skeleton written for the
 * test, and on a figure without hands (its hand entries are unmatched).
 */
#define _GNU_SOURCE
#include <jansson.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "anim.h"
#include "cache.h"
#include "fixture.h"
#include "harness.h"
#include "ingest.h"
#include "query.h"

static double at(const char *keys_json, double time)
{
    json_error_t error;
    json_t *keys = json_loads(keys_json, 0, &error);
    struct anim_key *parsed = NULL;
    size_t count = 0;
    struct err err;
    err_init(&err);
    double value = NAN;
    if (keys != NULL && anim_parse_keys(keys, "/keys", &parsed, &count, &err) == 0)
        value = anim_evaluate(parsed, count, time);
    else
        harness_fail(__FILE__, __LINE__, "keys %s refused: %s", keys_json, err.detail);
    free(parsed);
    json_decref(keys);
    err_free(&err);
    return value;
}

TEST(constant_holds_until_the_next_key)
{
    CHECK_NEAR(at("[[0, 3, [\"CONST\"]], [1, 7]]", 0.0), 3, 0);
    CHECK_NEAR(at("[[0, 3, [\"CONST\"]], [1, 7]]", 0.99), 3, 0);
    CHECK_NEAR(at("[[0, 3, [\"CONSTANT\"]], [1, 7]]", 1.0), 7, 0);
}

TEST(linear_is_a_straight_line)
{
    CHECK_NEAR(at("[[0, 0, [\"LINEAR\"]], [2, 10]]", 0.5), 2.5, 1e-12);
    CHECK_NEAR(at("[[0, 0, [\"LINEAR\"]], [2, 10]]", 1.5), 7.5, 1e-12);
    /* Keys out of order are sorted by time. */
    CHECK_NEAR(at("[[2, 10], [0, 0, [\"LINEAR\"]]]", 1.0), 5, 1e-12);
}

TEST(default_is_catmull_rom)
{
    /* [0,0] [1,10] [2,0]: at t=0.5 the segment's tangents are m0 = 5 (the
     * end key is its own neighbour: (10-0)/2) and m1 = 0 ((0-0)/2), so
     * h00*0 + h10*5 + h01*10 + h11*0 = 0.125*5 + 0.5*10 = 5.625. */
    CHECK_NEAR(at("[[0, 0], [1, 10], [2, 0]]", 0.5), 5.625, 1e-12);
    /* Symmetric on the other side. */
    CHECK_NEAR(at("[[0, 0], [1, 10], [2, 0]]", 1.5), 5.625, 1e-12);
    CHECK_NEAR(at("[[0, 0], [1, 10], [2, 0]]", 1.0), 10, 0);
    /* TCB 0 0 0 written out is the same curve. */
    CHECK_NEAR(at("[[0, 0, [\"TCB\", 0, 0, 0]], [1, 10, [\"TCB\", 0, 0, 0]], [2, 0]]", 0.5), 5.625,
               1e-12);
}

TEST(tcb_tension_one_flattens_the_tangents)
{
    /* Tension 1 zeroes both tangents: h01 * 10 with h01(0.5) = 0.5 and
     * h01(0.25) = -2/64 + 3/16 = 0.15625. */
    CHECK_NEAR(at("[[0, 0, [\"TCB\", 1, 0, 0]], [1, 10, [\"TCB\", 1, 0, 0]]]", 0.5), 5, 1e-12);
    CHECK_NEAR(at("[[0, 0, [\"TCB\", 1, 0, 0]], [1, 10, [\"TCB\", 1, 0, 0]]]", 0.25), 1.5625,
               1e-12);
}

TEST(tcb_bias_and_continuity)
{
    /* Keys [0,0] [1,10,TCB(0,0,1)] [2,10]: key 1's incoming tangent with
     * bias 1 is (1+1)(1+0)/2 * (10-0) + (1-1)... = 10, so on segment 0-1
     * (m0 = 5 from the end key) at 0.5: 0.125*5 + 0.5*10 - 0.125*10 = 4.375. */
    CHECK_NEAR(at("[[0, 0], [1, 10, [\"TCB\", 0, 0, 1]], [2, 10]]", 0.5), 4.375, 1e-12);
    /* Continuity 1 on key 1, incoming: (1+0)(1+1)/2*10 + (1-0)(1-1)/2*0 = 10. */
    CHECK_NEAR(at("[[0, 0], [1, 10, [\"TCB\", 0, 1, 0]], [2, 10]]", 0.5), 4.375, 1e-12);
}

TEST(hermite_uses_the_written_tangents)
{
    /* m0 = 4 (out of key 0, per second, span 1), m1 = 0 (in of key 1):
     * 0.125*4 + 0.5*1 = 1. */
    CHECK_NEAR(at("[[0, 0, [\"HERMITE\", 0, 4]], [1, 1, [\"HERMITE\", 0, 0]]]", 0.5), 1, 1e-12);
    /* Tangents are per second: over a 2 s span they count double. */
    CHECK_NEAR(at("[[0, 0, [\"HERMITE\", 0, 4]], [2, 1, [\"HERMITE\", 0, 0]]]", 1.0), 1.5, 1e-12);
}

TEST(uneven_spacing_scales_inner_tangents)
{
    /* [0,0] [1,10] [3,0]: key 1's raw incoming tangent is 0.5*10 + 0.5*(-10)
     * = 0, so spacing changes nothing here; use [0,0] [1,10] [3,30]: raw
     * tangent 0.5*10 + 0.5*20 = 15, incoming scale 2*1/3, so m1 = 10; at 0.5
     * on segment 0-1 (m0 = 5): 0.125*5 + 0.5*10 - 0.125*10 = 4.375. */
    CHECK_NEAR(at("[[0, 0], [1, 10], [3, 30]]", 0.5), 4.375, 1e-12);
}

TEST(outside_the_keys_the_end_values_hold)
{
    CHECK_NEAR(at("[[1, 4], [2, 8]]", -5), 4, 0);
    CHECK_NEAR(at("[[1, 4], [2, 8]]", 50), 8, 0);
    CHECK_NEAR(at("[[0, -38.2]]", 0), -38.2, 0);
    CHECK_NEAR(at("[[0, -38.2]]", 7), -38.2, 0);
}

TEST(bad_keys_are_refused)
{
    const char *bad[] = {"[]",
                         "{}",
                         "[[0]]",
                         "[[0, \"x\"]]",
                         "[[0, 1, [\"WOBBLE\"]]]",
                         "[[0, 1, [3]]]",
                         "[[0, 1, [\"TCB\", \"a\"]]]",
                         "[1, 2]"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        json_t *keys = json_loads(bad[i], JSON_DECODE_ANY, NULL);
        struct anim_key *parsed = NULL;
        size_t count = 0;
        struct err err;
        err_init(&err);
        CHECK_MSG(anim_parse_keys(keys, "/scene/animations/0/keys", &parsed, &count, &err) != 0,
                  "keys %s accepted", bad[i]);
        CHECK_STR(err.code, "invalid-animation");
        free(parsed);
        json_decref(keys);
        err_free(&err);
    }
}

/* ---- presets through the cache ---- */

static json_t *query(struct fixture *f, const char *request_text, struct err *err)
{
    json_t *request = json_loads(request_text, 0, NULL);
    json_t *answer = NULL;
    if (request == NULL) {
        harness_fail(__FILE__, __LINE__, "bad request text %s", request_text);
        return NULL;
    }
    if (query_transforms(f->cache, &f->limits, request, &answer, err) != 0)
        answer = NULL;
    json_decref(request);
    return answer;
}

static bool listed(const json_t *list, const char *text)
{
    size_t i;
    json_t *entry;
    json_array_foreach(list, i, entry)
    {
        if (strcmp(json_string_value(entry), text) == 0)
            return true;
    }
    return false;
}

#define PRESET "/data/dsond/Test/Presets/Fist.duf"

TEST(pose_values_apply_and_request_channels_win)
{
    struct fixture f;
    struct err err;
    fixture_open(&f);
    err_init(&err);
    fixture_ingest_text(
        &f, "/data/t/F.dsf",
        "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"node_library\":["
        "{\"id\":\"F\",\"type\":\"figure\"},"
        "{\"id\":\"A\",\"type\":\"bone\",\"parent\":\"#F\",\"center_point\":[{\"id\":\"y\","
        "\"value\":100}]},"
        "{\"id\":\"B\",\"type\":\"bone\",\"parent\":\"#A\",\"center_point\":[{\"id\":\"y\","
        "\"value\":150}]}]}");
    /* translation/x of A: linear 0 -> 10 over 2 s; rotation/z of A: 90 from t=1. */
    fixture_ingest_text(
        &f, PRESET,
        "{\"file_version\":\"0.6.1.0\",\"asset_info\":{\"type\":\"preset_pose\"},\"scene\":"
        "{\"animations\":["
        "{\"url\":\"name://@selection/A:?translation/x/value\",\"keys\":[[0,0,[\"LINEAR\"]],"
        "[2,10]]},"
        "{\"url\":\"name://@selection/A:?rotation/z/value\",\"keys\":[[0,0,[\"CONST\"]],[1,90]]},"
        "{\"url\":\"name://@selection/Missing:?rotation/x/value\",\"keys\":[[0,5]]},"
        "{\"url\":\"name://@selection#body_ctrl_Fist:?value/value\",\"keys\":[[0,1]]}]}}");

    /* t = 0.5: A moved 2.5 along x, not yet rotated; B follows 50 above. */
    json_t *answer =
        query(&f, "{\"figure\":\"/data/t/F.dsf#F\",\"pose\":\"" PRESET "\",\"time\":0.5}", &err);
    CHECK(answer != NULL);
    CHECK_NEAR(fixture_coordinate(answer, "A", 0), 2.5, 1e-12);
    CHECK_NEAR(fixture_coordinate(answer, "B", 0), 2.5, 1e-12);
    CHECK_NEAR(fixture_coordinate(answer, "B", 1), 150, 1e-12);
    json_t *unmatched = json_object_get(answer, "unmatched");
    CHECK(listed(unmatched, "name://@selection/Missing:?rotation/x/value"));
    CHECK(listed(unmatched, "name://@selection#body_ctrl_Fist:?value/value"));
    CHECK_INT(json_array_size(unmatched), 2);
    json_decref(answer);

    /* t = 1: A at x 5, rotated 90 about z, so B (50 above A) swings to -x. */
    answer = query(&f, "{\"figure\":\"/data/t/F.dsf#F\",\"pose\":\"" PRESET "\",\"time\":1}", &err);
    CHECK_NEAR(fixture_coordinate(answer, "A", 0), 5, 1e-12);
    CHECK_NEAR(fixture_coordinate(answer, "B", 0), -45, 1e-12);
    CHECK_NEAR(fixture_coordinate(answer, "B", 1), 100, 1e-12);
    json_decref(answer);

    /* The request's own channel wins over the pose (no conflict). */
    answer = query(&f,
                   "{\"figure\":\"/data/t/F.dsf#F\",\"pose\":\"" PRESET
                   "\",\"time\":1,\"channels\":{\"A?rotation/z\":0}}",
                   &err);
    CHECK(answer != NULL);
    CHECK_NEAR(fixture_coordinate(answer, "B", 0), 5, 1e-12);
    CHECK_NEAR(fixture_coordinate(answer, "B", 1), 150, 1e-12);
    json_decref(answer);

    /* time defaults to 0. */
    answer = query(&f, "{\"figure\":\"/data/t/F.dsf#F\",\"pose\":\"" PRESET "\"}", &err);
    CHECK_NEAR(fixture_coordinate(answer, "A", 0), 0, 0);
    json_decref(answer);

    /* A pose that is not in the cache, and bad members. */
    CHECK(query(&f, "{\"figure\":\"/data/t/F.dsf#F\",\"pose\":\"/data/none.duf\"}", &err) == NULL);
    CHECK_STR(err.code, "file-not-found");
    CHECK_STR(err.field, "pose");
    err_clear(&err);
    CHECK(query(&f, "{\"figure\":\"/data/t/F.dsf#F\",\"pose\":\"" PRESET "\",\"time\":\"x\"}",
                &err) == NULL);
    CHECK_STR(err.code, "invalid-request");
    CHECK_STR(err.field, "time");
    err_clear(&err);
    CHECK(query(&f, "{\"figure\":\"/data/t/F.dsf#F\",\"pose\":7}", &err) == NULL);
    CHECK_STR(err.field, "pose");
    err_free(&err);
    fixture_close(&f);
}

/* A channel set by the pose and again by the request is listed as held once,
 * under the request's key, whose value counted. */
TEST(a_channel_held_once_when_pose_and_request_set_it)
{
    struct fixture f;
    struct err err;
    fixture_open(&f);
    err_init(&err);
    fixture_ingest_text(
        &f, "/data/t/H.dsf",
        "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"node_library\":["
        "{\"id\":\"H\",\"type\":\"figure\"},"
        "{\"id\":\"A\",\"type\":\"bone\",\"parent\":\"#H\",\"rotation\":[{\"id\":\"z\","
        "\"value\":0,\"min\":-30,\"max\":30,\"clamped\":true}]},"
        "{\"id\":\"B\",\"type\":\"bone\",\"parent\":\"#H\",\"rotation\":[{\"id\":\"x\","
        "\"value\":0,\"min\":-10,\"max\":10,\"clamped\":true}]}]}");
    fixture_ingest_text(
        &f, "/data/t/Hold.duf",
        "{\"file_version\":\"0.6.1.0\",\"asset_info\":{\"type\":\"preset_pose\"},\"scene\":"
        "{\"animations\":["
        "{\"url\":\"name://@selection/A:?rotation/z/value\",\"keys\":[[0,90]]},"
        "{\"url\":\"name://@selection/B:?rotation/x/value\",\"keys\":[[0,50]]}]}}");
    json_t *answer = query(&f,
                           "{\"figure\":\"/data/t/H.dsf#H\",\"pose\":\"/data/t/Hold.duf\","
                           "\"channels\":{\"A?rotation/z\":45}}",
                           &err);
    CHECK(answer != NULL);
    json_t *held = json_object_get(answer, "clamped");
    CHECK_INT(json_array_size(held), 2);
    /* In the order of the keys that counted: the pose's B, then the request's A. */
    CHECK_STR(json_string_value(json_object_get(json_array_get(held, 0), "key")),
              "name://@selection/B:?rotation/x/value");
    CHECK_NEAR(json_number_value(json_object_get(json_array_get(held, 0), "value")), 10, 0);
    CHECK_STR(json_string_value(json_object_get(json_array_get(held, 1), "key")), "A?rotation/z");
    CHECK_NEAR(json_number_value(json_object_get(json_array_get(held, 1), "value")), 30, 0);
    json_decref(answer);
    err_free(&err);
    fixture_close(&f);
}

TEST(bad_animations_refuse_the_preset)
{
    struct fixture f;
    struct err err;
    json_t *answer = NULL;
    enum cache_store_status status;
    fixture_open(&f);
    err_init(&err);
    const char *doc = "{\"file_version\":\"0.6.1.0\",\"asset_info\":{},\"scene\":{\"animations\":"
                      "[{\"url\":\"name://@selection/A:?rotation/x/value\",\"keys\":[[0,1]]},"
                      "{\"url\":\"name://@selection/A:?rotation/y/value\",\"keys\":[[0]]}]}}";
    CHECK(ingest_upload(f.cache, &f.limits, PRESET, (const unsigned char *)doc, strlen(doc),
                        &answer, &status, &err) != 0);
    CHECK_STR(err.code, "invalid-animation");
    CHECK_STR(err.field, "/scene/animations/1/keys/0");
    err_free(&err);
    fixture_close(&f);
}

static char realdata(char *out, size_t size, const char *path)
{
    snprintf(out, size, "%s/%s", harness_realdata_dir(), path);
    return 0;
}

#define HAND_GRIP "daz3d__DazToRoblox/PluginData/roblox_hand_grip.duf"
#define GRIP_PATH "/data/Presets/roblox_hand_grip.duf"

TEST(roblox_hand_grip_moves_a_genesis9_hand_as_its_keys_say)
{
    struct fixture f;
    struct err err;
    char grip[600];
    fixture_open(&f);
    err_init(&err);
    realdata(grip, sizeof grip, HAND_GRIP);
    if (fixture_ingest_file(&f, "/data/dsond/Test/HandRig.dsf",
                            "tests/fixtures/unit_g9_hand_skeleton.dsf") != 0 ||
        fixture_ingest_file(&f, GRIP_PATH, grip) != 0) {
        fixture_close(&f);
        return;
    }
    /* Without the preset, the fixture's fingers are curled (current_value
     * rotation z = -30 on the left); the preset keys every finger bone's
     * rotation to 0 and the anchor's translation to 0: the hand opens. */
    json_t *rest = query(&f, "{\"figure\":\"/data/dsond/Test/HandRig.dsf#HandRig\"}", &err);
    json_t *posed = query(
        &f, "{\"figure\":\"/data/dsond/Test/HandRig.dsf#HandRig\",\"pose\":\"" GRIP_PATH "\"}",
        &err);
    CHECK(rest != NULL && posed != NULL);
    /* l_index2 sits 2.5 along +x from l_index1 at rest, 140 - 1 high. */
    CHECK_MSG(fabs(fixture_coordinate(rest, "l_index2", 1) - (140 - 1.0)) > 0.5,
              "the fixture's finger is not curled to begin with");
    CHECK_NEAR(fixture_coordinate(posed, "l_index2", 0), 68 + 8 + 2.5, 1e-9);
    CHECK_NEAR(fixture_coordinate(posed, "l_index2", 1), 140 - 1.0, 1e-9);
    CHECK_NEAR(fixture_coordinate(posed, "l_index3", 1), 140 - 1.5, 1e-9);
    CHECK_NEAR(fixture_coordinate(posed, "r_pinky3", 0), -(68 + 7 + 5.0), 1e-9);
    /* The anchor's translation 1.5 is keyed to 0. */
    CHECK_NEAR(fixture_coordinate(rest, "l_hand_anchor", 0) -
                   fixture_coordinate(posed, "l_hand_anchor", 0),
               1.5, 1e-9);
    /* Every bone entry matched; only the 32 controller dials (not transform
     * channels) are left. */
    json_t *unmatched = json_object_get(posed, "unmatched");
    size_t i;
    json_t *entry;
    json_array_foreach(unmatched, i, entry)
    {
        CHECK_MSG(strstr(json_string_value(entry), "#body_ctrl_") != NULL,
                  "unexpected unmatched %s", json_string_value(entry));
    }
    CHECK_INT(json_array_size(unmatched), 32);
    json_decref(rest);
    json_decref(posed);
    err_free(&err);
    fixture_close(&f);
}

TEST(roblox_hand_grip_on_the_geograft_arms_lists_the_hand_entries_as_unmatched)
{
    struct fixture f;
    struct err err;
    char grip[600], arms[600];
    fixture_open(&f);
    err_init(&err);
    realdata(grip, sizeof grip, HAND_GRIP);
    realdata(arms, sizeof arms, "danielbui78__DazToGodot/Test/G9 geograft arms.duf");
    if (fixture_ingest_file(&f, GRIP_PATH, grip) != 0 ||
        fixture_ingest_file(&f, "/data/Test/G9 geograft arms.duf", arms) != 0) {
        fixture_close(&f);
        return;
    }
    /* The figure node of the geograft file. */
    struct dson_node *nodes = NULL;
    size_t count = 0;
    struct cache_file file = {0};
    const char *figure_id = NULL;
    if (cache_get_file(f.cache, "/data/test/g9 geograft arms.duf", &file, &err) == 0 &&
        cache_list_nodes(f.cache, file.file_id, -1, 1000, &nodes, &count, &err) == 0)
        for (size_t i = 0; i < count && figure_id == NULL; i++)
            if (strcmp(nodes[i].type, "figure") == 0)
                figure_id = nodes[i].id;
    CHECK(figure_id != NULL);
    if (figure_id != NULL) {
        json_t *request = json_pack("{s:s}", "pose", GRIP_PATH);
        json_t *answer = NULL;
        /* The id has spaces: write it percent-encoded as DSON does. */
        char encoded[256] = "";
        for (const char *p = figure_id; *p && strlen(encoded) < sizeof encoded - 4; p++) {
            if (*p == ' ')
                strcat(encoded, "%20");
            else
                strncat(encoded, p, 1);
        }
        char figure[400];
        snprintf(figure, sizeof figure, "/data/Test/G9%%20geograft%%20arms.duf#%s", encoded);
        json_object_set_new(request, "figure", json_string(figure));
        CHECK(query_transforms(f.cache, &f.limits, request, &answer, &err) == 0);
        json_t *unmatched = json_object_get(answer, "unmatched");
        /* Finger bones are not in an arms graft: all their entries are unmatched. */
        const char *fingers[] = {"l_index1", "l_thumb2", "r_pinky3", "l_midmetacarpal",
                                 "r_hand_anchor"};
        for (size_t k = 0; k < sizeof fingers / sizeof fingers[0]; k++) {
            char url[128];
            snprintf(url, sizeof url, "name://@selection/%s:?rotation/x/value", fingers[k]);
            if (strcmp(fingers[k], "r_hand_anchor") == 0)
                snprintf(url, sizeof url, "name://@selection/%s:?translation/x/value", fingers[k]);
            CHECK_MSG(listed(unmatched, url), "%s is not listed as unmatched", url);
        }
        CHECK(json_array_size(unmatched) > 32);
        json_decref(answer);
        json_decref(request);
    }
    cache_node_array_free(nodes, count);
    cache_file_free(&file);
    err_free(&err);
    fixture_close(&f);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "pose");
}
