/*
 * test_channel_key: every key form and property of core/channel_key.h.
 */
#include "channel_key.h"
#include "dson.h"
#include "harness.h"

#include <stdlib.h>
#include <string.h>

static int slot_of(enum dson_property p, int axis)
{
    return dson_slot(p, axis);
}

/* Parses `text`, which must succeed; the caller frees *key. */
static int parse_ok(const char *text, struct channel_key *key)
{
    struct err err;
    err_init(&err);
    int rc = channel_key_parse(text, key, &err);
    CHECK_MSG(rc == 0, "channel_key_parse(\"%s\") failed: %s %s", text, err.code, err.detail);
    err_free(&err);
    return rc;
}

static void check_error(const char *text, const char *code)
{
    struct channel_key key;
    struct err err;
    err_init(&err);
    int rc = channel_key_parse(text, &key, &err);
    CHECK_MSG(rc == -1, "channel_key_parse(\"%s\") accepted it", text);
    CHECK_MSG(err.kind == ERR_INVALID, "\"%s\": kind %d, expected ERR_INVALID", text,
              (int)err.kind);
    CHECK_MSG(strcmp(err.code, code) == 0, "\"%s\": code \"%s\", expected \"%s\"", text, err.code,
              code);
    CHECK_MSG(strcmp(err.field, text) == 0, "\"%s\": field \"%s\", expected the key", text,
              err.field);
    if (rc == 0)
        channel_key_free(&key);
    err_free(&err);
}

/* ---- the NODE form ------------------------------------------------------ */

TEST(node_form)
{
    struct channel_key k;
    if (parse_ok("A?rotation/z", &k) == 0) {
        CHECK_INT(k.form, CHANNEL_KEY_NODE);
        CHECK_STR(k.node, "A");
        CHECK_INT(k.slot, slot_of(DSON_ROTATION, 2));
        channel_key_free(&k);
    }
}

TEST(node_form_percent_encoded)
{
    struct channel_key k;
    if (parse_ok("my%20node%3Aa%23b?translation/y", &k) == 0) {
        CHECK_INT(k.form, CHANNEL_KEY_NODE);
        CHECK_STR(k.node, "my node:a#b");
        CHECK_INT(k.slot, slot_of(DSON_TRANSLATION, 1));
        channel_key_free(&k);
    }
}

/* ---- the URI form ------------------------------------------------------- */

TEST(uri_form_with_file)
{
    struct channel_key k;
    if (parse_ok("/data/DAZ%203D/My%20Fig.dsf#my%20bone?scale/z", &k) == 0) {
        CHECK_INT(k.form, CHANNEL_KEY_URI);
        CHECK_STR(k.file_path, "/data/DAZ 3D/My Fig.dsf");
        CHECK_STR(k.node_id, "my bone");
        CHECK_INT(k.slot, slot_of(DSON_SCALE, 2));
        channel_key_free(&k);
    }
}

TEST(uri_form_context_file)
{
    struct channel_key k;
    if (parse_ok("#A?rotation/z", &k) == 0) {
        CHECK_INT(k.form, CHANNEL_KEY_URI);
        CHECK_STR(k.file_path, "");
        CHECK_STR(k.node_id, "A");
        CHECK_INT(k.slot, slot_of(DSON_ROTATION, 2));
        channel_key_free(&k);
    }
}

TEST(uri_form_with_node_prefix)
{
    struct channel_key k;
    if (parse_ok("lShin:#lShin?translation/x", &k) == 0) {
        CHECK_INT(k.form, CHANNEL_KEY_URI);
        CHECK_STR(k.file_path, "");
        CHECK_STR(k.node_id, "lShin");
        CHECK_INT(k.slot, slot_of(DSON_TRANSLATION, 0));
        channel_key_free(&k);
    }
    if (parse_ok("head:/data/Daz%203D/Genesis%209/Base/Genesis9.dsf#head?center_point/y", &k) ==
        0) {
        CHECK_INT(k.form, CHANNEL_KEY_URI);
        CHECK_STR(k.file_path, "/data/Daz 3D/Genesis 9/Base/Genesis9.dsf");
        CHECK_STR(k.node_id, "head");
        CHECK_INT(k.slot, slot_of(DSON_CENTER_POINT, 1));
        channel_key_free(&k);
    }
}

TEST(uri_form_encoded_hash_in_file)
{
    struct channel_key k;
    if (parse_ok("/foo/my%20file%23G.dsf#G8F%20arm%20geografts%201_140?rotation/x", &k) == 0) {
        CHECK_INT(k.form, CHANNEL_KEY_URI);
        CHECK_STR(k.file_path, "/foo/my file#G.dsf");
        CHECK_STR(k.node_id, "G8F arm geografts 1_140");
        channel_key_free(&k);
    }
}

/* ---- the @selection form ------------------------------------------------ */

TEST(selection_by_name)
{
    struct channel_key k;
    if (parse_ok("name://@selection/lShldrBend:?rotation/x/value", &k) == 0) {
        CHECK_INT(k.form, CHANNEL_KEY_SELECTION);
        CHECK_INT(k.scheme, URI_SCHEME_NAME);
        CHECK_STR(k.node, "lShldrBend");
        CHECK_INT(k.slot, slot_of(DSON_ROTATION, 0));
        channel_key_free(&k);
    }
}

TEST(selection_itself)
{
    struct channel_key k;
    if (parse_ok("name://@selection:?translation/x/value", &k) == 0) {
        CHECK_INT(k.form, CHANNEL_KEY_SELECTION);
        CHECK_INT(k.scheme, URI_SCHEME_NAME);
        CHECK_STR(k.node, "");
        CHECK_INT(k.slot, slot_of(DSON_TRANSLATION, 0));
        channel_key_free(&k);
    }
}

TEST(selection_by_id)
{
    struct channel_key k;
    if (parse_ok("id://@selection/l_thigh:?rotation/y", &k) == 0) {
        CHECK_INT(k.form, CHANNEL_KEY_SELECTION);
        CHECK_INT(k.scheme, URI_SCHEME_ID);
        CHECK_STR(k.node, "l_thigh");
        CHECK_INT(k.slot, slot_of(DSON_ROTATION, 1));
        channel_key_free(&k);
    }
}

TEST(selection_nested_path)
{
    struct channel_key k;
    if (parse_ok("name://@selection/hip/l%20thigh/l_shin:?rotation/z", &k) == 0) {
        CHECK_INT(k.form, CHANNEL_KEY_SELECTION);
        CHECK_STR(k.node, "hip/l thigh/l_shin");
        CHECK_INT(k.slot, slot_of(DSON_ROTATION, 2));
        channel_key_free(&k);
    }
}

/* ---- properties --------------------------------------------------------- */

TEST(every_axis_property)
{
    static const char *const names[] = {"center_point", "end_point",   "orientation",
                                        "rotation",     "translation", "scale"};
    static const enum dson_property props[] = {DSON_CENTER_POINT, DSON_END_POINT,
                                               DSON_ORIENTATION,  DSON_ROTATION,
                                               DSON_TRANSLATION,  DSON_SCALE};
    static const char axes[] = "xyz";
    int seen[DSON_SLOT_COUNT] = {0};
    for (int p = 0; p < 6; p++) {
        for (int a = 0; a < 3; a++) {
            for (int with_value = 0; with_value < 2; with_value++) {
                char prop[64], key[80];
                snprintf(prop, sizeof prop, "%s/%c%s", names[p], axes[a],
                         with_value ? "/value" : "");
                int slot = -1;
                CHECK_MSG(channel_key_property(prop, &slot) == 0, "property %s refused", prop);
                CHECK_MSG(slot == slot_of(props[p], a), "property %s -> slot %d", prop, slot);
                snprintf(key, sizeof key, "N?%s", prop);
                struct channel_key k;
                if (parse_ok(key, &k) == 0) {
                    CHECK_INT(k.slot, slot_of(props[p], a));
                    channel_key_free(&k);
                }
                if (slot >= 0 && slot < DSON_SLOT_COUNT)
                    seen[slot]++;
            }
        }
    }
    for (int s = 0; s < 18; s++)
        CHECK_MSG(seen[s] == 2, "slot %d seen %d times", s, seen[s]);
}

TEST(general_scale_spellings)
{
    const char *props[] = {"scale/general", "general_scale", "scale/general/value",
                           "general_scale/value"};
    int want = slot_of(DSON_GENERAL_SCALE, 0);
    for (size_t i = 0; i < 4; i++) {
        int slot = -1;
        CHECK_MSG(channel_key_property(props[i], &slot) == 0, "%s refused", props[i]);
        CHECK_MSG(slot == want, "%s -> slot %d, expected %d", props[i], slot, want);
        char key[64];
        snprintf(key, sizeof key, "#A?%s", props[i]);
        struct channel_key k;
        if (parse_ok(key, &k) == 0) {
            CHECK_INT(k.slot, want);
            channel_key_free(&k);
        }
    }
    struct channel_key k;
    if (parse_ok("tongue01:/data/G9ToonMouth.dsf#tongue01?scale/general", &k) == 0) {
        CHECK_INT(k.form, CHANNEL_KEY_URI);
        CHECK_STR(k.node_id, "tongue01");
        CHECK_INT(k.slot, want);
        channel_key_free(&k);
    }
}

TEST(property_function_refuses_others)
{
    const char *bad[] = {"",
                         "rotation",
                         "rotation/w",
                         "rotation/x/y",
                         "color/x",
                         "value",
                         "value/value",
                         "rotation/",
                         "/x",
                         "rotation/xx",
                         "general_scale/x",
                         "scale/general/x",
                         "Rotation/x",
                         "rotation/X",
                         "rotation/x/value/value",
                         "scale/value",
                         "/value"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        int slot = -7;
        CHECK_MSG(channel_key_property(bad[i], &slot) == -1, "property \"%s\" accepted (slot %d)",
                  bad[i], slot);
    }
}

/* ---- errors ------------------------------------------------------------- */

TEST(error_no_question_mark)
{
    check_error("A", "invalid-channel-key");
    check_error("A:rotation/x", "invalid-channel-key");
    check_error("/data/x.dsf#A", "invalid-channel-key");
    check_error("name://@selection/lShldrBend:", "invalid-channel-key");
}

TEST(error_empty_property)
{
    check_error("A?", "invalid-channel-key");
    check_error("#A?", "invalid-channel-key");
    check_error("name://@selection:?", "invalid-channel-key");
}

TEST(error_unknown_property)
{
    check_error("A?rotation/w", "unknown-property");
    check_error("A?color/x", "unknown-property");
    check_error("A?rotation", "unknown-property");
    check_error("A?rotation/x/y", "unknown-property");
    check_error("A?value/x", "unknown-property");
}

TEST(modifier_value_keys)
{
    struct channel_key k;
    CHECK_INT(channel_key_parse("CTRLHipBend?value", &k, NULL), 0);
    CHECK_INT(k.form, CHANNEL_KEY_NODE);
    CHECK_INT(k.slot, CHANNEL_KEY_VALUE);
    CHECK_STR(k.node, "CTRLHipBend");
    channel_key_free(&k);
    CHECK_INT(channel_key_parse("/data/x/Morphs.dsf#Long%20Arms?value/value", &k, NULL), 0);
    CHECK_INT(k.form, CHANNEL_KEY_URI);
    CHECK_INT(k.slot, CHANNEL_KEY_VALUE);
    CHECK_STR(k.file_path, "/data/x/Morphs.dsf");
    CHECK_STR(k.node_id, "Long Arms");
    channel_key_free(&k);
    CHECK_INT(channel_key_parse("name://@selection#body_ctrl_HipBend:?value/value", &k, NULL), 0);
    CHECK_INT(k.form, CHANNEL_KEY_SELECTION);
    CHECK_INT(k.slot, CHANNEL_KEY_VALUE);
    CHECK_STR(k.node, "");
    CHECK_STR(k.modifier, "body_ctrl_HipBend");
    channel_key_free(&k);
    /* A modifier selector needs the value property, and names one modifier. */
    check_error("name://@selection#body_ctrl_HipBend:?rotation/x", "invalid-channel-key");
    check_error("name://@selection#a/b:?value", "invalid-channel-key");
}

TEST(error_empty_node)
{
    check_error("?rotation/x", "invalid-channel-key");
    check_error(":?rotation/x", "invalid-channel-key");
    check_error("#?rotation/x", "invalid-channel-key");
    check_error("/data/x.dsf#?rotation/x", "invalid-channel-key");
}

TEST(error_other_shapes)
{
    /* The name/id schemes start at @selection; a node selector is not a node. */
    check_error("name://A?rotation/x", "invalid-channel-key");
    check_error("name://@selection#materials/Torso:?rotation/x", "invalid-channel-key");
}

TEST(error_percent_00)
{
    struct channel_key k;
    struct err err;
    err_init(&err);
    int rc = channel_key_parse("A%00?rotation/x", &k, &err);
    CHECK_INT(rc, -1);
    CHECK_INT(err.kind, ERR_INVALID);
    if (rc == 0)
        channel_key_free(&k);
    err_free(&err);
}

TEST(error_bad_percent_encoding)
{
    /* Keys are a request's: a '%' without two hex digits is refused, not
     * kept in the id (where the key would then match nothing). */
    static const char *const bad[] = {
        "hip%zz?rotation/x",
        "h%4?rotation/x",
        "hip%?rotation/x",
        "#a%?rotation/x",
        "/data/x%zz.dsf#a?rotation/x",
        "hip?rotation/x%",
        "name://@selection/h%g0:?rotation/x",
        "A%00?rotation/x",
        "/data/x.dsf#100%?value",
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++)
        check_error(bad[i], "invalid-channel-key");
    struct channel_key k;
    struct err err;
    err_init(&err);
    CHECK_INT(channel_key_parse("hip%zz?rotation/x", &k, &err), -1);
    CHECK_INT(err.offset, 3);
    err_free(&err);
    /* %25 is a '%' of the id. */
    if (parse_ok("hip%25zz?rotation/x", &k) == 0) {
        CHECK_STR(k.node, "hip%zz");
        channel_key_free(&k);
    }
}

TEST(document_keys_keep_a_lone_percent)
{
    /* A pose preset's animation urls are a document's text, kept as written. */
    struct channel_key k;
    struct err err;
    err_init(&err);
    CHECK_INT(channel_key_parse_document("/data/50%zz.dsf#a%2?rotation/x", &k, &err), 0);
    CHECK_INT(k.form, CHANNEL_KEY_URI);
    CHECK_STR(k.file_path, "/data/50%zz.dsf");
    CHECK_STR(k.node_id, "a%2");
    channel_key_free(&k);
    CHECK_INT(channel_key_parse_document("name://@selection/l%zz:?rotation/x/value", &k, &err), 0);
    CHECK_STR(k.node, "l%zz");
    channel_key_free(&k);
    /* Everything else is refused as in a request. */
    CHECK_INT(channel_key_parse_document("A%00?rotation/x", &k, &err), -1);
    CHECK_STR(err.code, "invalid-channel-key");
    err_clear(&err);
    CHECK_INT(channel_key_parse_document("A?rotation/w", &k, &err), -1);
    CHECK_STR(err.code, "unknown-property");
    err_free(&err);
}

TEST(free_accepts_null_and_zeroes)
{
    channel_key_free(NULL);
    struct channel_key k;
    if (parse_ok("/data/x.dsf#a?rotation/x", &k) == 0) {
        channel_key_free(&k);
        CHECK(k.node == NULL && k.file_path == NULL && k.node_id == NULL);
    }
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "channel_key");
}
