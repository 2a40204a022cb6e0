/*
 * test_scene: scene instances (scene.nodes) through the core API: the three
 * override shapes, instance ids apart from definition ids, a definition in
 * another file, stand-ins that become real when the definition arrives,
 * and the real scenes of tests/data/realdata.
 */
#define _GNU_SOURCE
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "cache.h"
#include "fixture.h"
#include "harness.h"
#include "ingest.h"
#include "query.h"

#define DEFS  "/data/t/Defs.dsf"
#define SCENE "/data/t/Scene.duf"

static const char *definitions =
    "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"node_library\":["
    "{\"id\":\"Fig\",\"type\":\"figure\"},"
    "{\"id\":\"lThigh\",\"name\":\"lThigh\",\"type\":\"bone\",\"parent\":\"#Fig\","
    "\"center_point\":[{\"id\":\"y\",\"value\":100}],"
    "\"rotation\":[{\"id\":\"z\",\"value\":0,\"current_value\":5,\"min\":-45,\"max\":45,"
    "\"clamped\":true}]},"
    "{\"id\":\"lShin\",\"type\":\"bone\",\"parent\":\"#lThigh\",\"center_point\":[{\"id\":\"y\","
    "\"value\":50}]}]}";

/* Three shapes of override, instance ids that are not definition ids, and a
 * name ("lShin") that is another node's definition id. */
static const char *scene =
    "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"type\":\"scene\"},\"scene\":{\"nodes\":["
    "{\"id\":\"Fig-1\",\"url\":\"" DEFS "#Fig\",\"translation\":[10,0,0]},"
    "{\"id\":\"lThighBend\",\"url\":\"" DEFS "#lThigh\",\"parent\":\"#Fig-1\","
    "\"rotation\":[{\"id\":\"z\",\"current_value\":90}]},"
    "{\"id\":\"lShinBend\",\"name\":\"lShin\",\"url\":\"" DEFS
    "#lShin\",\"parent\":\"#lThighBend\","
    "\"scale\":{\"value\":[2,2,2]},"
    "\"preview\":{\"type\":\"bone\",\"center_point\":[0,50,0],\"rotation_order\":\"XYZ\"}}"
    "]}}";

TEST(instances_overlay_their_definitions)
{
    struct fixture f;
    fixture_open(&f);
    fixture_ingest_text(&f, DEFS, definitions);
    fixture_ingest_text(&f, SCENE, scene);
    json_t *answer = fixture_query(&f, json_pack("{s:s}", "figure", SCENE "#Fig-1"));
    /* Fig-1 translated by [10,0,0] (a plain array); lThighBend at (10,100,0)
     * turned 90 about z (override, clamped to 45 by the definition's limits
     * merged field by field); lShinBend 50 below the thigh, turned with it:
     * (10,100,0) + Rz(45)(0,-50,0) = (10 + 50 sin45, 100 - 50 cos45, 0). */
    CHECK_NEAR(fixture_coordinate(answer, "Fig-1", 0), 10, 1e-12);
    CHECK_NEAR(fixture_coordinate(answer, "lThighBend", 0), 10, 1e-12);
    CHECK_NEAR(fixture_coordinate(answer, "lThighBend", 1), 100, 1e-12);
    CHECK_NEAR(fixture_coordinate(answer, "lShinBend", 0), 10 + 50 * sqrt(0.5), 1e-9);
    CHECK_NEAR(fixture_coordinate(answer, "lShinBend", 1), 100 - 50 * sqrt(0.5), 1e-9);
    const json_t *shin = fixture_entry(answer, "lShinBend");
    CHECK_STR(json_string_value(json_object_get(shin, "definition")), DEFS "#lShin");
    CHECK(json_is_false(json_object_get(shin, "stand_in")));
    CHECK_STR(json_string_value(json_object_get(shin, "name")), "lShin");
    /* {"value": [2,2,2]} on the shin: its scale is 2 (a bone under a bone
     * does not inherit the thigh's, which is 1 anyway). */
    CHECK_NEAR(json_number_value(json_array_get(json_object_get(shin, "scale"), 0)), 2, 1e-12);
    json_decref(answer);

    /* Keys by instance id, by definition id, and by name. */
    const char *keys[] = {"lThighBend?rotation/z", "lThigh?rotation/z",
                          "name://@selection/lThigh:?rotation/z/value", DEFS "#lThigh?rotation/z",
                          SCENE "#lThighBend?rotation/z"};
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++) {
        answer = fixture_query(
            &f, json_pack("{s:s, s:{s:f}}", "figure", SCENE "#Fig-1", "channels", keys[i], 0.0));
        CHECK_MSG(fabs(fixture_coordinate(answer, "lShinBend", 0) - 10) < 1e-9,
                  "key %s did not reach lThighBend", keys[i]);
        CHECK_INT(json_array_size(json_object_get(answer, "unmatched")), 0);
        json_decref(answer);
    }
    fixture_close(&f);
}

TEST(stand_ins_answer_until_the_definition_arrives)
{
    struct fixture f;
    json_t *ingested = NULL;
    fixture_open(&f);
    /* The scene first: its definitions are missing. */
    fixture_ingest(&f, SCENE, scene, strlen(scene), &ingested);
    CHECK_INT(json_array_size(json_object_get(ingested, "unresolved")), 3);
    json_decref(ingested);
    json_t *answer = fixture_query(&f, json_pack("{s:s}", "figure", SCENE "#Fig-1"));
    const json_t *shin = fixture_entry(answer, "lShinBend");
    CHECK(json_is_true(json_object_get(shin, "stand_in")));
    /* The thigh stands in with no preview (center at the origin, no limits
     * to hold its 90 degrees); the shin's preview center (0,50,0) is 50 above
     * it, turned 90 about z to -x: (10,0,0) + (-50,0,0). */
    CHECK_NEAR(fixture_coordinate(answer, "lThighBend", 0), 10, 1e-9);
    CHECK_NEAR(fixture_coordinate(answer, "lShinBend", 0), -40, 1e-9);
    CHECK_NEAR(fixture_coordinate(answer, "lShinBend", 1), 0, 1e-9);
    CHECK(json_array_size(json_object_get(answer, "unresolved")) == 3);
    json_decref(answer);

    /* The definitions arrive: the real values take over. */
    fixture_ingest_text(&f, DEFS, definitions);
    answer = fixture_query(&f, json_pack("{s:s}", "figure", SCENE "#Fig-1"));
    shin = fixture_entry(answer, "lShinBend");
    CHECK(json_is_false(json_object_get(shin, "stand_in")));
    CHECK_NEAR(fixture_coordinate(answer, "lShinBend", 0), 10 + 50 * sqrt(0.5), 1e-9);
    CHECK_INT(json_array_size(json_object_get(answer, "unresolved")), 0);
    json_decref(answer);
    fixture_close(&f);
}

TEST(bad_instances_refuse_the_scene)
{
    struct fixture f;
    struct err err;
    json_t *answer = NULL;
    enum cache_store_status status;
    fixture_open(&f);
    const char *bad[] = {
        "{\"file_version\":\"0\",\"asset_info\":{},\"scene\":{\"nodes\":[{\"url\":\"#a\"}]}}",
        "{\"file_version\":\"0\",\"asset_info\":{},\"scene\":{\"nodes\":[{\"id\":\"a\"}]}}",
        "{\"file_version\":\"0\",\"asset_info\":{},\"scene\":{\"nodes\":[{\"id\":\"a\",\"url\":\"#"
        "x\"},"
        "{\"id\":\"a\",\"url\":\"#y\"}]}}",
        "{\"file_version\":\"0\",\"asset_info\":{},\"scene\":{\"nodes\":[{\"id\":\"a\",\"url\":\"#"
        "x\","
        "\"rotation\":[{\"id\":\"w\",\"value\":1}]}]}}",
        "{\"file_version\":\"0\",\"asset_info\":{},\"scene\":{\"nodes\":[{\"id\":\"a\",\"url\":\"#"
        "x\","
        "\"translation\":{\"value\":3}}]}}",
        "{\"file_version\":\"0\",\"asset_info\":{},\"scene\":{\"nodes\":[{\"id\":\"a\",\"url\":\"#"
        "x\","
        "\"rotation_order\":\"ABC\"}]}}",
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        err_init(&err);
        CHECK_MSG(ingest_upload(f.cache, &f.limits, SCENE, (const unsigned char *)bad[i],
                                strlen(bad[i]), &answer, &status, &err) != 0,
                  "scene %zu accepted", i);
        CHECK_MSG(err.kind == ERR_UNPROCESSABLE, "scene %zu: %s", i, err.code);
        err_free(&err);
    }
    fixture_close(&f);
}

/* The id of the first node of `type` in file `key`, new. */
static char *first_of_type(struct fixture *f, const char *key, const char *type)
{
    struct cache_file file = {0};
    struct dson_node *nodes = NULL;
    size_t count = 0;
    char *id = NULL;
    struct err err;
    err_init(&err);
    if (cache_get_file(f->cache, key, &file, &err) == 0 &&
        cache_list_nodes(f->cache, file.file_id, -1, 1000, &nodes, &count, &err) == 0)
        for (size_t i = 0; i < count && id == NULL; i++)
            if (strcmp(nodes[i].type, type) == 0)
                id = strdup(nodes[i].id);
    cache_node_array_free(nodes, count);
    cache_file_free(&file);
    err_free(&err);
    return id;
}

static char *encode_spaces(const char *text)
{
    char *out = malloc(strlen(text) * 3 + 1), *p = out;
    for (; out != NULL && *text; text++) {
        if (*text == ' ') {
            memcpy(p, "%20", 3);
            p += 3;
        } else {
            *p++ = *text;
        }
    }
    if (out != NULL)
        *p = '\0';
    return out;
}

TEST(geograft_scenes_match_their_definitions)
{
    const char *files[] = {"danielbui78__DazToGodot/Test/G9 geograft arms.duf",
                           "danielbui78__DazToGodot/Test/G9 geograft arms - no cap.duf",
                           "danielbui78__DazToGodot/Test/G8F geograft arms - no cap.duf",
                           "danielbui78__DazToGodot/Test/G8M geograft arms - no cap.duf",
                           "daz3d__DazToRoblox/PluginData/game_engine_mouth_geograft.duf",
                           "daz3d__DazToRoblox/PluginData/game_engine_eye_geograft.duf",
                           "daz3d__DazToRoblox/PluginData/game_engine_groin_geograft.duf",
                           "daz3d__DazToRoblox/PluginData/game_engine_eyebrows.duf",
                           "daz3d__DazToRoblox/PluginData/game_engine_eyelashes.duf",
                           "daz3d__DazToRoblox/InternalAssets/game_engine_mouth_geograft.duf",
                           "daz3d__DazToRoblox/InternalAssets/game_engine_eye_geograft_2.duf",
                           "daz3d__DazToRoblox/InternalAssets/game_engine_groin_project_3.duf"};
    for (size_t k = 0; k < sizeof files / sizeof files[0]; k++) {
        struct fixture f;
        fixture_open(&f);
        if (fixture_ingest_realdata(&f, "/data/t/graft.duf", files[k]) != 0) {
            fixture_close(&f);
            continue;
        }
        char *figure = first_of_type(&f, "/data/t/graft.duf", "figure");
        char *encoded = figure != NULL ? encode_spaces(figure) : NULL;
        char uri[400];
        snprintf(uri, sizeof uri, "/data/t/graft.duf#%s", encoded != NULL ? encoded : "");
        json_t *by_definition = fixture_query(&f, json_pack("{s:s}", "figure", uri));
        /* The scene's root instance is the one whose url is the figure. */
        struct cache_file file = {0};
        struct dson_instance *instances = NULL;
        size_t count = 0;
        struct err err;
        err_init(&err);
        const char *root = NULL;
        if (cache_get_file(f.cache, "/data/t/graft.duf", &file, &err) == 0 &&
            cache_get_instances(f.cache, file.file_id, &instances, &count, &err) == 0)
            for (size_t i = 0; i < count && root == NULL; i++)
                if (instances[i].parent_id == NULL && instances[i].url_ref.id != NULL &&
                    figure != NULL && strcmp(instances[i].url_ref.id, figure) == 0)
                    root = instances[i].id;
        CHECK_MSG(root != NULL, "%s: no root instance of %s", files[k], figure);
        if (root != NULL && by_definition != NULL) {
            char *encoded_root = encode_spaces(root);
            snprintf(uri, sizeof uri, "/data/t/graft.duf#%s", encoded_root);
            free(encoded_root);
            json_t *by_instance = fixture_query(&f, json_pack("{s:s}", "figure", uri));
            size_t matched = 0, i;
            json_t *entry;
            json_array_foreach(json_object_get(by_instance, "nodes"), i, entry)
            {
                const char *definition = json_string_value(json_object_get(entry, "definition"));
                size_t j;
                json_t *d;
                json_array_foreach(json_object_get(by_definition, "nodes"), j, d)
                {
                    if (definition == NULL ||
                        strcmp(json_string_value(json_object_get(d, "uri")), definition) != 0)
                        continue;
                    CHECK_MSG(
                        json_equal(json_object_get(d, "matrix"), json_object_get(entry, "matrix")),
                        "%s: instance %s differs from %s", files[k],
                        json_string_value(json_object_get(entry, "id")), definition);
                    matched++;
                }
            }
            CHECK_MSG(matched == json_array_size(json_object_get(by_definition, "nodes")),
                      "%s: %zu of %zu definitions matched by instances", files[k], matched,
                      json_array_size(json_object_get(by_definition, "nodes")));
            json_decref(by_instance);
        }
        json_decref(by_definition);
        cache_instance_array_free(instances, count);
        cache_file_free(&file);
        err_free(&err);
        free(figure);
        free(encoded);
        fixture_close(&f);
    }
}

/* Collects `index` and its descendants (by parent URI) into `set`. */
static void descendants(const json_t *answer, const char *uri, json_t *set)
{
    json_object_set_new(set, uri, json_true());
    size_t i;
    json_t *entry;
    json_array_foreach(json_object_get(answer, "nodes"), i, entry)
    {
        const char *parent = json_string_value(json_object_get(entry, "parent"));
        if (parent != NULL && strcmp(parent, uri) == 0)
            descendants(answer, json_string_value(json_object_get(entry, "uri")), set);
    }
}

TEST(mouth_project_lowerjaw_override_moves_exactly_the_jaw_chain)
{
    struct fixture f;
    fixture_open(&f);
    if (fixture_ingest_realdata(
            &f, "/Scenes/mouth_project_2.duf",
            "daz3d__DazToRoblox/InternalAssets/game_engine_mouth_project_2.duf") != 0) {
        fixture_close(&f);
        return;
    }
    json_t *saved = fixture_query(
        &f, json_pack("{s:s}", "figure", "/Scenes/mouth_project_2.duf#Genesis9Mouth"));
    json_t *neutral = fixture_query(&f, json_pack("{s:s, s:{s:f}}", "figure",
                                                  "/Scenes/mouth_project_2.duf#Genesis9Mouth",
                                                  "channels", "lowerjaw-1?rotation/x", 0.0));
    CHECK(saved != NULL && neutral != NULL);
    /* Every node answers from a stand-in: Genesis9Mouth.dsf is not shipped. */
    CHECK(json_array_size(json_object_get(saved, "unresolved")) >= 1);
    CHECK(json_is_true(json_object_get(fixture_entry(saved, "lowerjaw-1"), "stand_in")));
    json_t *chain = json_object();
    descendants(saved, "/Scenes/mouth_project_2.duf#lowerjaw-1", chain);
    CHECK(json_object_size(chain) >= 5);
    size_t i, moved = 0;
    json_t *entry;
    json_array_foreach(json_object_get(saved, "nodes"), i, entry)
    {
        const char *uri = json_string_value(json_object_get(entry, "uri"));
        const json_t *other =
            fixture_entry(neutral, json_string_value(json_object_get(entry, "id")));
        bool changed =
            !json_equal(json_object_get(entry, "matrix"), json_object_get(other, "matrix"));
        bool in_chain = json_object_get(chain, uri) != NULL;
        CHECK_MSG(changed == in_chain, "%s %s", uri,
                  changed ? "moved but is not in the jaw chain"
                          : "is in the jaw chain but did not move");
        moved += changed;
    }
    CHECK_INT(moved, json_object_size(chain));
    json_decref(chain);
    json_decref(saved);
    json_decref(neutral);
    fixture_close(&f);
}

TEST(qa_scene_and_roblox_characters_answer_from_stand_ins)
{
    struct fixture f;
    fixture_open(&f);
    if (fixture_ingest_realdata(&f, "/Scenes/QA.duf",
                                "daz3d__DazToBlender/Test/QA-Test-Scene-01.duf") != 0 ||
        fixture_ingest_realdata(&f, "/People/Roblox 01.duf",
                                "daz3d__DazToRoblox/DazLibraryFiles/People/Genesis "
                                "9/Characters/Genesis 9 for Roblox 01.duf") != 0) {
        fixture_close(&f);
        return;
    }
    json_t *qa = fixture_query(&f, json_pack("{s:s}", "figure", "/Scenes/QA.duf#Genesis8_1Female"));
    CHECK(qa != NULL);
    CHECK(json_array_size(json_object_get(qa, "nodes")) > 100);
    CHECK(json_is_true(json_object_get(fixture_entry(qa, "lThighBend"), "stand_in")));
    bool lists_figure = false;
    size_t i;
    json_t *missing;
    json_array_foreach(json_object_get(qa, "unresolved"), i, missing)
    {
        if (strstr(json_string_value(missing), "Genesis8_1Female.dsf") != NULL)
            lists_figure = true;
    }
    CHECK(lists_figure);
    /* lThighBend is an instance of the definition lThigh; keys reach it both ways. */
    CHECK_STR(json_string_value(json_object_get(fixture_entry(qa, "lThighBend"), "definition")),
              "/data/Daz%203D/Genesis%208/Female%208_1/Genesis8_1Female.dsf#lThigh");
    json_decref(qa);

    for (int k = 1; k <= 6; k++) {
        char file[200], path[64], uri[96];
        snprintf(file, sizeof file,
                 "daz3d__DazToRoblox/DazLibraryFiles/People/Genesis 9/Characters/"
                 "Genesis 9 for Roblox 0%d.duf",
                 k);
        snprintf(path, sizeof path, "/People/Roblox 0%d.duf", k);
        snprintf(uri, sizeof uri, "/People/Roblox%%200%d.duf#Genesis9", k);
        if (k > 1 && fixture_ingest_realdata(&f, path, file) != 0)
            continue;
        json_t *roblox = fixture_query(&f, json_pack("{s:s}", "figure", uri));
        CHECK(roblox != NULL);
        CHECK(json_array_size(json_object_get(roblox, "nodes")) > 100);
        CHECK(json_is_true(json_object_get(fixture_entry(roblox, "hip"), "stand_in")));
        CHECK_STR(json_string_value(json_array_get(json_object_get(roblox, "unresolved"), 0)),
                  "/data/Daz%203D/Genesis%209/Base/Genesis9.dsf#Genesis9");
        json_decref(roblox);
    }
    fixture_close(&f);
}

#define BODY    "/data/t/Body.dsf"
#define SHIRT   "/data/t/Shirt.dsf"
#define PROP    "/data/t/Prop.dsf"
#define DRESSED "/data/t/Dressed.duf"

static const char *body_defs = "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"node_library\":["
                               "{\"id\":\"Fig\",\"type\":\"figure\"},"
                               "{\"id\":\"hip\",\"type\":\"bone\",\"parent\":\"#Fig\",\"center_"
                               "point\":[{\"id\":\"y\",\"value\":100}]},"
                               "{\"id\":\"arm\",\"type\":\"bone\",\"parent\":\"#hip\",\"center_"
                               "point\":[{\"id\":\"x\",\"value\":20},"
                               "{\"id\":\"y\",\"value\":140}]}]}";
static const char *shirt_defs = "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"node_library\":["
                                "{\"id\":\"Shirt\",\"type\":\"figure\"},"
                                "{\"id\":\"hip\",\"type\":\"bone\",\"parent\":\"#Shirt\",\"center_"
                                "point\":[{\"id\":\"y\",\"value\":100}]},"
                                "{\"id\":\"arm\",\"type\":\"bone\",\"parent\":\"#hip\",\"center_"
                                "point\":[{\"id\":\"x\",\"value\":20},"
                                "{\"id\":\"y\",\"value\":140}]},"
                                "{\"id\":\"sleeve\",\"type\":\"bone\",\"parent\":\"#arm\",\"center_"
                                "point\":[{\"id\":\"x\",\"value\":30},"
                                "{\"id\":\"y\",\"value\":140}]}]}";
static const char *prop_defs =
    "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"node_library\":["
    "{\"id\":\"Cup\",\"type\":\"node\",\"center_point\":[{\"id\":\"x\",\"value\":50}]}]}";

/* A figure whose arm the scene turns 90 about z, a shirt conformed to it,
 * and two cups: one parented in place to the hip, one parented plainly. */
static const char *dressed =
    "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"scene\":{\"nodes\":["
    "{\"id\":\"Fig-1\",\"url\":\"" BODY "#Fig\"},"
    "{\"id\":\"hip-1\",\"url\":\"" BODY "#hip\",\"parent\":\"#Fig-1\"},"
    "{\"id\":\"arm-1\",\"url\":\"" BODY "#arm\",\"parent\":\"#hip-1\","
    "\"rotation\":[{\"id\":\"z\",\"current_value\":90}]},"
    "{\"id\":\"Shirt-1\",\"url\":\"" SHIRT
    "#Shirt\",\"parent\":\"#Fig-1\",\"conform_target\":\"#Fig-1\"},"
    "{\"id\":\"shirt_hip\",\"url\":\"" SHIRT "#hip\",\"parent\":\"#Shirt-1\"},"
    "{\"id\":\"shirt_arm\",\"url\":\"" SHIRT "#arm\",\"parent\":\"#shirt_hip\"},"
    "{\"id\":\"shirt_sleeve\",\"url\":\"" SHIRT "#sleeve\",\"parent\":\"#shirt_arm\"},"
    "{\"id\":\"cup-1\",\"url\":\"" PROP "#Cup\",\"parent_in_place\":\"#arm-1\","
    "\"translation\":[{\"id\":\"y\",\"value\":10}]},"
    "{\"id\":\"cup-2\",\"url\":\"" PROP "#Cup\",\"parent\":\"#arm-1\","
    "\"translation\":[{\"id\":\"y\",\"value\":10}]}"
    "]}}";

TEST(followers_take_the_transforms_of_same_named_target_bones)
{
    struct fixture f;
    fixture_open(&f);
    fixture_ingest_text(&f, BODY, body_defs);
    fixture_ingest_text(&f, SHIRT, shirt_defs);
    fixture_ingest_text(&f, PROP, prop_defs);
    fixture_ingest_text(&f, DRESSED, dressed);
    json_t *answer = fixture_query(&f, json_pack("{s:s}", "figure", DRESSED "#Fig-1"));
    /* shirt_arm (name "arm") follows arm-1, turned 90: the same matrix. */
    CHECK(json_equal(json_object_get(fixture_entry(answer, "shirt_arm"), "matrix"),
                     json_object_get(fixture_entry(answer, "arm-1"), "matrix")));
    CHECK(json_equal(json_object_get(fixture_entry(answer, "shirt_hip"), "matrix"),
                     json_object_get(fixture_entry(answer, "hip-1"), "matrix")));
    /* The sleeve has no namesake on the body: it evaluates under the
     * followed arm, 10 along its +x, turned to +y: (20,150,0). */
    CHECK_NEAR(fixture_coordinate(answer, "shirt_sleeve", 0), 20, 1e-12);
    CHECK_NEAR(fixture_coordinate(answer, "shirt_sleeve", 1), 150, 1e-12);
    /* A pose of the body's arm carries the shirt's arm and sleeve along. */
    json_decref(answer);
    answer = fixture_query(&f, json_pack("{s:s, s:{s:f}}", "figure", DRESSED "#Fig-1", "channels",
                                         "arm-1?rotation/z", 0.0));
    CHECK_NEAR(fixture_coordinate(answer, "shirt_sleeve", 0), 30, 1e-12);
    CHECK_NEAR(fixture_coordinate(answer, "shirt_sleeve", 1), 140, 1e-12);
    json_decref(answer);
    fixture_close(&f);
}

TEST(parent_in_place_keeps_the_world_transform_of_the_scene)
{
    struct fixture f;
    fixture_open(&f);
    fixture_ingest_text(&f, BODY, body_defs);
    fixture_ingest_text(&f, SHIRT, shirt_defs);
    fixture_ingest_text(&f, PROP, prop_defs);
    fixture_ingest_text(&f, DRESSED, dressed);
    json_t *answer = fixture_query(&f, json_pack("{s:s}", "figure", DRESSED "#Fig-1"));
    /* At the scene's own values, cup-1 stays where it was on its own:
     * center (50,0,0) + translation (0,10,0). cup-2, parented plainly to the
     * turned arm (20,140,0), is turned with it: (50-20, 10-140, 0) rotated 90
     * about z is (130, 30, 0), so (150, 170, 0). */
    CHECK_NEAR(fixture_coordinate(answer, "cup-1", 0), 50, 1e-12);
    CHECK_NEAR(fixture_coordinate(answer, "cup-1", 1), 10, 1e-12);
    CHECK_NEAR(fixture_coordinate(answer, "cup-2", 0), 150, 1e-12);
    CHECK_NEAR(fixture_coordinate(answer, "cup-2", 1), 170, 1e-12);
    json_decref(answer);
    /* Undoing the arm's turn: cup-1 follows from where it was, turned by
     * -90 about the arm: (30, -130, 0) -> (-130, -30, 0), so (-110, 110, 0);
     * cup-2 goes back to (50, 10, 0). */
    answer = fixture_query(&f, json_pack("{s:s, s:{s:f}}", "figure", DRESSED "#Fig-1", "channels",
                                         "arm-1?rotation/z", 0.0));
    CHECK_NEAR(fixture_coordinate(answer, "cup-1", 0), -110, 1e-12);
    CHECK_NEAR(fixture_coordinate(answer, "cup-1", 1), 110, 1e-12);
    CHECK_NEAR(fixture_coordinate(answer, "cup-2", 0), 50, 1e-12);
    CHECK_NEAR(fixture_coordinate(answer, "cup-2", 1), 10, 1e-12);
    json_decref(answer);
    fixture_close(&f);
}

TEST(definitions_children_that_no_instance_names_are_instantiated)
{
    struct fixture f;
    fixture_open(&f);
    fixture_ingest_text(&f, DEFS, definitions);
    /* Only the figure is instantiated: its bones come with it, at their
     * definitions' values (lThigh's current_value turns it 5 about z). */
    fixture_ingest_text(&f, "/data/t/Only.duf",
                        "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"scene\":{\"nodes\":["
                        "{\"id\":\"Fig-1\",\"url\":\"" DEFS "#Fig\",\"translation\":[10,0,0]}]}}");
    json_t *answer = fixture_query(&f, json_pack("{s:s}", "figure", "/data/t/Only.duf#Fig-1"));
    CHECK_INT(json_array_size(json_object_get(answer, "nodes")), 3);
    CHECK_NEAR(fixture_coordinate(answer, "lThigh", 0), 10, 1e-12);
    CHECK_NEAR(fixture_coordinate(answer, "lThigh", 1), 100, 1e-12);
    CHECK_NEAR(fixture_coordinate(answer, "lShin", 0), 10 + 50 * sin(5 * M_PI / 180), 1e-9);
    CHECK_NEAR(fixture_coordinate(answer, "lShin", 1), 100 - 50 * cos(5 * M_PI / 180), 1e-9);
    CHECK_STR(json_string_value(json_object_get(fixture_entry(answer, "lShin"), "definition")),
              DEFS "#lShin");
    json_decref(answer);
    /* A key by definition id reaches the implied instance. */
    answer = fixture_query(&f, json_pack("{s:s, s:{s:f}}", "figure", "/data/t/Only.duf#Fig-1",
                                         "channels", "lThigh?rotation/z", 0.0));
    CHECK_NEAR(fixture_coordinate(answer, "lShin", 0), 10, 1e-12);
    json_decref(answer);

    /* An instance per bone (as DAZ Studio writes) leaves nothing to add, and
     * a listed bone's unlisted child hangs under the listed instance. */
    fixture_ingest_text(&f, "/data/t/Some.duf",
                        "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"scene\":{\"nodes\":["
                        "{\"id\":\"Fig-1\",\"url\":\"" DEFS "#Fig\"},"
                        "{\"id\":\"lThighBend\",\"url\":\"" DEFS "#lThigh\",\"parent\":\"#Fig-1\","
                        "\"rotation\":[{\"id\":\"z\",\"current_value\":90}]}]}}");
    answer = fixture_query(&f, json_pack("{s:s}", "figure", "/data/t/Some.duf#Fig-1"));
    CHECK_INT(json_array_size(json_object_get(answer, "nodes")), 3);
    CHECK(fixture_entry(answer, "lThigh") == NULL);
    CHECK_STR(json_string_value(json_object_get(fixture_entry(answer, "lShin"), "parent")),
              "/data/t/Some.duf#lThighBend");
    CHECK_NEAR(fixture_coordinate(answer, "lShin", 0), 50 * sqrt(0.5), 1e-9);
    json_decref(answer);
    fixture_close(&f);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "scene");
}
