/*
 * test_dson: dson_parse (document -> structs, defaults, validation) and
 * dson_resolve_refs (parents and sources, cycles, modifier parents, alias
 * targets, formulas), against core/dson.h.
 *
 * Documents are written inline with single quotes, which load_doc turns into
 * double quotes before jansson parses them (no id here contains a quote).
 */
#include "dson.h"
#include "fixture.h"
#include "harness.h"

#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define HEAD       "{'file_version':'0.6.0.0','asset_info':{'id':'/data/T/Fig.dsf','type':'figure'},"
#define DOC(nodes) HEAD "'node_library':[" nodes "]}"

static int parse_with(const char *text, const struct limits *limits, struct dson_file *out,
                      struct err *err)
{
    json_t *root = fixture_json(text);
    if (root == NULL) {
        memset(out, 0, sizeof *out);
        return -2;
    }
    int rc = dson_parse(root, limits, out, err);
    json_decref(root);
    return rc;
}

static int parse_text(const char *text, struct dson_file *out, struct err *err)
{
    struct limits limits = LIMITS_DEFAULT;
    return parse_with(text, &limits, out, err);
}

/* Parses `text`, which must succeed. */
static int parse_ok(const char *text, struct dson_file *out)
{
    struct err err;
    err_init(&err);
    int rc = parse_text(text, out, &err);
    CHECK_MSG(rc == 0, "dson_parse failed: %s %s (field %s)", err.code, err.detail, err.field);
    err_free(&err);
    return rc;
}

static void check_parse_error_at(const char *file, int line, const char *text, enum err_kind kind,
                                 const char *code, const char *field)
{
    struct dson_file doc;
    struct err err;
    err_init(&err);
    int rc = parse_text(text, &doc, &err);
    if (rc != -1)
        harness_fail(file, line, "dson_parse returned %d, expected -1 (%s)", rc, code);
    if (err.kind != kind)
        harness_fail(file, line, "kind %d, expected %d (%s: %s)", (int)err.kind, (int)kind,
                     err.code, err.detail);
    if (strcmp(err.code, code) != 0)
        harness_fail(file, line, "code \"%s\", expected \"%s\" (%s)", err.code, code, err.detail);
    if (field != NULL && strcmp(err.field, field) != 0)
        harness_fail(file, line, "field \"%s\", expected \"%s\"", err.field, field);
    dson_file_free(&doc);
    err_free(&err);
}

#define CHECK_PARSE_ERROR(text, kind, code, field)                                                 \
    check_parse_error_at(__FILE__, __LINE__, (text), (kind), (code), (field))

/* Parses and resolves against `path`; returns dson_resolve_refs' result. */
static int resolve_text(const char *text, const char *path, struct dson_file *doc, struct err *err)
{
    int rc = parse_text(text, doc, err);
    CHECK_MSG(rc == 0, "dson_parse failed: %s %s", err->code, err->detail);
    if (rc != 0)
        return -2;
    return dson_resolve_refs(doc, path, err);
}

static void check_resolve_error_at(const char *file, int line, const char *text, const char *path,
                                   enum err_kind kind, const char *code, const char *field)
{
    struct dson_file doc;
    struct err err;
    err_init(&err);
    int rc = resolve_text(text, path, &doc, &err);
    if (rc != -1)
        harness_fail(file, line, "dson_resolve_refs returned %d, expected -1 (%s)", rc, code);
    if (err.kind != kind)
        harness_fail(file, line, "kind %d, expected %d (%s: %s)", (int)err.kind, (int)kind,
                     err.code, err.detail);
    if (strcmp(err.code, code) != 0)
        harness_fail(file, line, "code \"%s\", expected \"%s\" (%s)", err.code, code, err.detail);
    if (field != NULL && strcmp(err.field, field) != 0)
        harness_fail(file, line, "field \"%s\", expected \"%s\"", err.field, field);
    dson_file_free(&doc);
    err_free(&err);
}

#define CHECK_RESOLVE_ERROR(text, path, kind, code, field)                                         \
    check_resolve_error_at(__FILE__, __LINE__, (text), (path), (kind), (code), (field))

/* ---- slots and property names ------------------------------------------ */

TEST(slots_and_names)
{
    CHECK_INT(DSON_SLOT_COUNT, 19);
    int seen[DSON_SLOT_COUNT] = {0};
    for (int p = 0; p < DSON_GENERAL_SCALE; p++)
        for (int a = 0; a < 3; a++) {
            int s = dson_slot((enum dson_property)p, a);
            CHECK(s >= 0 && s < DSON_SLOT_COUNT);
            if (s >= 0 && s < DSON_SLOT_COUNT)
                seen[s]++;
            CHECK_INT(dson_slot_property(s), p);
            CHECK_INT(dson_slot_axis(s), a);
            CHECK_STR(dson_slot_axis_name(s), a == 0 ? "x" : a == 1 ? "y" : "z");
        }
    int g = dson_slot(DSON_GENERAL_SCALE, 0);
    CHECK(g >= 0 && g < DSON_SLOT_COUNT);
    CHECK_INT(dson_slot(DSON_GENERAL_SCALE, 2), g);
    if (g >= 0 && g < DSON_SLOT_COUNT)
        seen[g]++;
    CHECK_INT(dson_slot_property(g), DSON_GENERAL_SCALE);
    CHECK_STR(dson_slot_axis_name(g), "general");
    for (int s = 0; s < DSON_SLOT_COUNT; s++)
        CHECK_MSG(seen[s] == 1, "slot %d used %d times", s, seen[s]);

    const char *names[] = {"center_point", "end_point", "orientation",  "rotation",
                           "translation",  "scale",     "general_scale"};
    for (int p = 0; p < DSON_PROPERTY_COUNT; p++) {
        CHECK_STR(dson_property_name((enum dson_property)p), names[p]);
        enum dson_property parsed;
        CHECK_INT(dson_property_parse(names[p], &parsed), 0);
        CHECK_INT(parsed, p);
    }
    enum dson_property parsed;
    CHECK_INT(dson_property_parse("Rotation", &parsed), -1);
    CHECK_INT(dson_property_parse("color", &parsed), -1);
    CHECK(dson_property_name(DSON_PROPERTY_COUNT) != NULL);
}

TEST(property_defaults)
{
    CHECK_NEAR(dson_property_default(DSON_SCALE), 1.0, 0);
    CHECK_NEAR(dson_property_default(DSON_GENERAL_SCALE), 1.0, 0);
    CHECK_NEAR(dson_property_default(DSON_ROTATION), 0.0, 0);
    CHECK_NEAR(dson_property_default(DSON_TRANSLATION), 0.0, 0);
    CHECK_NEAR(dson_property_default(DSON_CENTER_POINT), 0.0, 0);
    CHECK_NEAR(dson_property_default(DSON_END_POINT), 0.0, 0);
    CHECK_NEAR(dson_property_default(DSON_ORIENTATION), 0.0, 0);
}

TEST(channel_base_precedence)
{
    struct dson_channel c;
    memset(&c, 0, sizeof c);
    CHECK_NEAR(dson_channel_base(&c, DSON_ROTATION), 0.0, 0);
    CHECK_NEAR(dson_channel_base(&c, DSON_SCALE), 1.0, 0);
    CHECK_NEAR(dson_channel_base(&c, DSON_GENERAL_SCALE), 1.0, 0);
    c.has_value = true;
    c.value = 7.5;
    CHECK_NEAR(dson_channel_base(&c, DSON_ROTATION), 7.5, 0);
    CHECK_NEAR(dson_channel_base(&c, DSON_SCALE), 7.5, 0);
    c.value = 0.0; /* a value of 0 is a value, not "absent" */
    CHECK_NEAR(dson_channel_base(&c, DSON_SCALE), 0.0, 0);
    c.has_current_value = true;
    c.current_value = -3.25;
    CHECK_NEAR(dson_channel_base(&c, DSON_ROTATION), -3.25, 0);
    c.has_value = false;
    CHECK_NEAR(dson_channel_base(&c, DSON_GENERAL_SCALE), -3.25, 0);
}

/* ---- dson_parse: a minimal figure and its defaults ---------------------- */

TEST(minimal_figure_defaults)
{
    struct dson_file doc;
    if (parse_ok(DOC("{'id':'F','type':'figure'},"
                     "{'id':'A','name':'boneA','type':'bone','label':'Bone A','parent':'#F'},"
                     "{'id':'N'}"),
                 &doc) != 0)
        return;
    CHECK_STR(doc.file_version, "0.6.0.0");
    CHECK_STR(doc.asset_id, "/data/T/Fig.dsf");
    CHECK_STR(doc.asset_type, "figure");
    CHECK_INT(doc.node_count, 3);
    if (doc.node_count == 3) {
        const struct dson_node *f = &doc.nodes[0], *a = &doc.nodes[1], *n = &doc.nodes[2];
        CHECK_STR(f->id, "F");
        CHECK_STR(f->name, "F"); /* falls back to id */
        CHECK_STR(f->type, "figure");
        CHECK(f->label == NULL);
        CHECK(f->parent == NULL);
        CHECK(f->source == NULL);
        CHECK(f->extra == NULL);
        CHECK_INT(f->order, XFORM_XYZ);
        CHECK_INT(f->inherits_scale, -1);
        CHECK_INT(f->ordinal, 0);
        for (int s = 0; s < DSON_SLOT_COUNT; s++) {
            CHECK_MSG(!f->channels[s].present, "slot %d present", s);
            CHECK(f->channels[s].raw == NULL);
            CHECK_NEAR(dson_channel_base(&f->channels[s], dson_slot_property(s)),
                       dson_property_default(dson_slot_property(s)), 0);
        }
        CHECK(f->parent_ref.path == NULL && f->parent_ref.key == NULL && f->parent_ref.id == NULL);
        CHECK_STR(a->name, "boneA");
        CHECK_STR(a->label, "Bone A");
        CHECK_STR(a->parent, "#F");
        CHECK_INT(a->ordinal, 1);
        CHECK(a->parent_ref.key == NULL); /* only dson_resolve_refs fills it */
        CHECK_STR(n->name, "N");
        CHECK_STR(n->type, "node"); /* default type */
        CHECK_INT(n->ordinal, 2);
    }
    CHECK_INT(dson_find_node(&doc, "A"), 1);
    CHECK_INT(dson_find_node(&doc, "N"), 2);
    CHECK_INT(dson_find_node(&doc, "a"), -1); /* ids are case-sensitive */
    CHECK_INT(dson_find_node(&doc, "nope"), -1);
    dson_file_free(&doc);
    CHECK(doc.nodes == NULL && doc.node_count == 0);
}

TEST(empty_source_and_parent_mean_none)
{
    struct dson_file doc;
    if (parse_ok(DOC("{'id':'F','name':'','source':'','parent':''}"), &doc) != 0)
        return;
    CHECK(doc.nodes[0].source == NULL);
    CHECK(doc.nodes[0].parent == NULL);
    CHECK_STR(doc.nodes[0].name, "F");
    dson_file_free(&doc);
}

TEST(scene_or_other_library_is_enough)
{
    struct dson_file doc;
    if (parse_ok(HEAD "'scene':{'nodes':[]}}", &doc) == 0) {
        CHECK_INT(doc.node_count, 0);
        dson_file_free(&doc);
    }
    if (parse_ok(HEAD "'geometry_library':[]}", &doc) == 0) {
        CHECK_INT(doc.node_count, 0);
        dson_file_free(&doc);
    }
    if (parse_ok(HEAD "'node_library':[]}", &doc) == 0) {
        CHECK_INT(doc.node_count, 0);
        dson_file_free(&doc);
    }
    if (parse_ok("{'file_version':'0.6.1.0','asset_info':{},'modifier_library':[]}", &doc) == 0) {
        CHECK(doc.asset_id == NULL);
        CHECK(doc.asset_type == NULL);
        dson_file_free(&doc);
    }
}

TEST(rotation_orders_and_inherits_scale)
{
    const char *orders[] = {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"};
    const enum xform_order want[] = {XFORM_XYZ, XFORM_XZY, XFORM_YXZ,
                                     XFORM_YZX, XFORM_ZXY, XFORM_ZYX};
    for (int i = 0; i < 6; i++) {
        char text[512];
        snprintf(text, sizeof text, DOC("{'id':'A','rotation_order':'%s'}"), orders[i]);
        struct dson_file doc;
        if (parse_ok(text, &doc) == 0) {
            CHECK_INT(doc.nodes[0].order, want[i]);
            dson_file_free(&doc);
        }
    }
    struct dson_file doc;
    if (parse_ok(DOC("{'id':'T','inherits_scale':true},{'id':'U','inherits_scale':false},"
                     "{'id':'V'}"),
                 &doc) == 0) {
        CHECK_INT(doc.nodes[0].inherits_scale, 1);
        CHECK_INT(doc.nodes[1].inherits_scale, 0);
        CHECK_INT(doc.nodes[2].inherits_scale, -1);
        dson_file_free(&doc);
    }
}

TEST(channels_in_any_order)
{
    struct dson_file doc;
    if (parse_ok(DOC("{'id':'A',"
                     "'rotation':[{'id':'z','value':3},{'id':'x','value':1},{'id':'y','value':2}],"
                     "'translation':[{'id':'y','value':-5,'current_value':12}],"
                     "'center_point':[{'id':'y','value':100},{'id':'x','value':0.5}],"
                     "'end_point':[{'id':'z','value':9}],"
                     "'orientation':[{'id':'z','value':90}],"
                     "'scale':[{'id':'x','value':2},{'id':'z','value':4}]}"),
                 &doc) != 0)
        return;
    const struct dson_node *n = &doc.nodes[0];
    const struct dson_channel *ch = n->channels;
    CHECK_NEAR(ch[dson_slot(DSON_ROTATION, 0)].value, 1, 0);
    CHECK_NEAR(ch[dson_slot(DSON_ROTATION, 1)].value, 2, 0);
    CHECK_NEAR(ch[dson_slot(DSON_ROTATION, 2)].value, 3, 0);
    CHECK(ch[dson_slot(DSON_ROTATION, 0)].present && ch[dson_slot(DSON_ROTATION, 0)].has_value);
    CHECK(!ch[dson_slot(DSON_ROTATION, 0)].has_current_value);
    const struct dson_channel *ty = &ch[dson_slot(DSON_TRANSLATION, 1)];
    CHECK(ty->present && ty->has_value && ty->has_current_value);
    CHECK_NEAR(ty->value, -5, 0);
    CHECK_NEAR(ty->current_value, 12, 0);
    CHECK_NEAR(dson_channel_base(ty, DSON_TRANSLATION), 12, 0);
    CHECK(!ch[dson_slot(DSON_TRANSLATION, 0)].present);
    CHECK(!ch[dson_slot(DSON_TRANSLATION, 2)].present);
    CHECK_NEAR(ch[dson_slot(DSON_CENTER_POINT, 0)].value, 0.5, 0);
    CHECK_NEAR(ch[dson_slot(DSON_CENTER_POINT, 1)].value, 100, 0);
    CHECK(!ch[dson_slot(DSON_CENTER_POINT, 2)].present);
    CHECK_NEAR(ch[dson_slot(DSON_END_POINT, 2)].value, 9, 0);
    CHECK_NEAR(ch[dson_slot(DSON_ORIENTATION, 2)].value, 90, 0);
    CHECK_NEAR(ch[dson_slot(DSON_SCALE, 0)].value, 2, 0);
    CHECK(!ch[dson_slot(DSON_SCALE, 1)].present);
    CHECK_NEAR(dson_channel_base(&ch[dson_slot(DSON_SCALE, 1)], DSON_SCALE), 1, 0);
    CHECK_NEAR(ch[dson_slot(DSON_SCALE, 2)].value, 4, 0);
    CHECK(!ch[dson_slot(DSON_GENERAL_SCALE, 0)].present);
    dson_file_free(&doc);
}

TEST(general_scale_as_object)
{
    struct dson_file doc;
    if (parse_ok(DOC("{'id':'A','general_scale':{'id':'general_scale','type':'float',"
                     "'name':'scale','value':2,'min':-10000,'max':10000}}"),
                 &doc) != 0)
        return;
    const struct dson_channel *g = &doc.nodes[0].channels[dson_slot(DSON_GENERAL_SCALE, 0)];
    CHECK(g->present);
    CHECK(g->has_value);
    CHECK_NEAR(g->value, 2, 0);
    CHECK(g->has_min && g->has_max);
    CHECK_NEAR(g->min, -10000, 0);
    CHECK_NEAR(g->max, 10000, 0);
    CHECK_NEAR(dson_channel_base(g, DSON_GENERAL_SCALE), 2, 0);
    dson_file_free(&doc);
}

TEST(channel_limits_flags_and_raw_json)
{
    const char *channel = "{'id':'x','type':'float','name':'XRotate','label':'Bend',"
                          "'value':1.5,'current_value':-2,'min':-180,'max':180,"
                          "'clamped':true,'locked':true,'display_as_percent':false,"
                          "'step_size':0.5,'extra':{'k':[1,2,{'z':null}]}}";
    char text[1024];
    snprintf(text, sizeof text, DOC("{'id':'A','rotation':[%s]}"), channel);
    struct dson_file doc;
    if (parse_ok(text, &doc) != 0)
        return;
    const struct dson_channel *c = &doc.nodes[0].channels[dson_slot(DSON_ROTATION, 0)];
    CHECK(c->present);
    CHECK(c->has_value && c->has_current_value && c->has_min && c->has_max);
    CHECK_NEAR(c->value, 1.5, 0);
    CHECK_NEAR(c->current_value, -2, 0);
    CHECK_NEAR(c->min, -180, 0);
    CHECK_NEAR(c->max, 180, 0);
    CHECK(c->clamped);
    CHECK(c->locked);
    CHECK(c->raw != NULL);
    if (c->raw != NULL) {
        json_t *raw = json_loads(c->raw, 0, NULL);
        json_t *want = fixture_json(channel);
        CHECK_MSG(raw != NULL && want != NULL && json_equal(raw, want),
                  "raw channel JSON is not the channel verbatim: %s", c->raw);
        json_decref(raw);
        json_decref(want);
    }
    /* flags default to false */
    const struct dson_channel *plain = NULL;
    struct dson_file doc2;
    if (parse_ok(DOC("{'id':'A','rotation':[{'id':'y','value':0}]}"), &doc2) == 0) {
        plain = &doc2.nodes[0].channels[dson_slot(DSON_ROTATION, 1)];
        CHECK(!plain->clamped && !plain->locked && !plain->has_min && !plain->has_max);
        CHECK(plain->has_value && !plain->has_current_value);
        dson_file_free(&doc2);
    }
    dson_file_free(&doc);
}

TEST(extra_members_kept)
{
    struct dson_file doc;
    if (parse_ok(DOC("{'id':'A','name':'a','presentation':{'type':'Actor'},"
                     "'formulas':[{'output':'#A?rotation/x','operations':[{'op':'push','val':1}]}],"
                     "'extra':[{'type':'studio_node_channels','channels':[]}],"
                     "'rotation':[{'id':'x','value':0}],'unknown_member':42}"),
                 &doc) != 0)
        return;
    const char *extra = doc.nodes[0].extra;
    CHECK(extra != NULL);
    if (extra != NULL) {
        json_t *e = json_loads(extra, 0, NULL);
        json_t *want = fixture_json(
            "{'presentation':{'type':'Actor'},"
            "'formulas':[{'output':'#A?rotation/x','operations':[{'op':'push','val':1}]}],"
            "'extra':[{'type':'studio_node_channels','channels':[]}],'unknown_member':42}");
        CHECK_MSG(e != NULL && json_equal(e, want), "node->extra is %s", extra);
        json_decref(e);
        json_decref(want);
    }
    dson_file_free(&doc);
}

/* ---- dson_parse: errors ------------------------------------------------- */

TEST(not_dson)
{
    CHECK_PARSE_ERROR("[1,2]", ERR_UNPROCESSABLE, "not-dson", NULL);
    CHECK_PARSE_ERROR("'just a string'", ERR_UNPROCESSABLE, "not-dson", NULL);
    CHECK_PARSE_ERROR("{'asset_info':{},'node_library':[]}", ERR_UNPROCESSABLE, "not-dson", NULL);
    CHECK_PARSE_ERROR("{'file_version':'0.6.0.0','node_library':[]}", ERR_UNPROCESSABLE, "not-dson",
                      NULL);
    CHECK_PARSE_ERROR("{'file_version':'0.6.0.0','asset_info':{}}", ERR_UNPROCESSABLE, "not-dson",
                      NULL);
    CHECK_PARSE_ERROR("{'file_version':'0.6.0.0','asset_info':{},'library':[],'nodes':[]}",
                      ERR_UNPROCESSABLE, "not-dson", NULL);
}

TEST(node_missing_id)
{
    CHECK_PARSE_ERROR(DOC("{'id':'A'},{'name':'noid'}"), ERR_UNPROCESSABLE, "node-missing-id",
                      "/node_library/1");
    CHECK_PARSE_ERROR(DOC("{'id':''}"), ERR_UNPROCESSABLE, "node-missing-id", "/node_library/0");
    CHECK_PARSE_ERROR(DOC("{'id':'A'},{'id':'B'},{'id':7}"), ERR_UNPROCESSABLE, "node-missing-id",
                      "/node_library/2");
    CHECK_PARSE_ERROR(DOC("{'id':null}"), ERR_UNPROCESSABLE, "node-missing-id", "/node_library/0");
}

TEST(duplicate_ids_point_at_the_second)
{
    CHECK_PARSE_ERROR(DOC("{'id':'A'},{'id':'B'},{'id':'A'}"), ERR_UNPROCESSABLE,
                      "duplicate-node-id", "/node_library/2/id");
    /* the duplicate met first in file order is reported */
    CHECK_PARSE_ERROR(DOC("{'id':'Z'},{'id':'B'},{'id':'B'},{'id':'Z'}"), ERR_UNPROCESSABLE,
                      "duplicate-node-id", "/node_library/2/id");
    CHECK_PARSE_ERROR(DOC("{'id':'A'},{'id':'A'},{'id':'A'}"), ERR_UNPROCESSABLE,
                      "duplicate-node-id", "/node_library/1/id");
    /* ids are case-sensitive: no duplicate */
    struct dson_file doc;
    if (parse_ok(DOC("{'id':'A'},{'id':'a'}"), &doc) == 0)
        dson_file_free(&doc);
}

TEST(wrong_field_types)
{
    struct {
        const char *text;
        const char *field;
    } cases[] = {
        {"{'file_version':6,'asset_info':{},'node_library':[]}", "/file_version"},
        {"{'file_version':'0.6','asset_info':'x','node_library':[]}", "/asset_info"},
        {"{'file_version':'0.6','asset_info':{'id':5},'node_library':[]}", "/asset_info/id"},
        {"{'file_version':'0.6','asset_info':{'type':[]},'node_library':[]}", "/asset_info/type"},
        {HEAD "'node_library':{'id':'A'}}", "/node_library"},
        {DOC("{'id':'A'},'B'"), "/node_library/1"},
        {DOC("{'id':'A','name':5}"), "/node_library/0/name"},
        {DOC("{'id':'A','type':true}"), "/node_library/0/type"},
        {DOC("{'id':'A','label':{}}"), "/node_library/0/label"},
        {DOC("{'id':'A','source':1}"), "/node_library/0/source"},
        {DOC("{'id':'A','parent':['#F']}"), "/node_library/0/parent"},
        {DOC("{'id':'A','rotation_order':1}"), "/node_library/0/rotation_order"},
        {DOC("{'id':'A','inherits_scale':'true'}"), "/node_library/0/inherits_scale"},
        {DOC("{'id':'A','inherits_scale':1}"), "/node_library/0/inherits_scale"},
        {DOC("{'id':'A','rotation':{'id':'x','value':1}}"), "/node_library/0/rotation"},
        {DOC("{'id':'A','translation':'0 0 0'}"), "/node_library/0/translation"},
        {DOC("{'id':'A','center_point':[1,2,3]}"), "/node_library/0/center_point/0"},
        {DOC("{'id':'A','scale':[{'id':'x'},5]}"), "/node_library/0/scale/1"},
        {DOC("{'id':'A','orientation':[{'id':1}]}"), "/node_library/0/orientation/0/id"},
        {DOC("{'id':'A','end_point':[{'id':'x','value':'1'}]}"),
         "/node_library/0/end_point/0/value"},
        {DOC("{'id':'A','rotation':[{'id':'y','current_value':true}]}"),
         "/node_library/0/rotation/0/current_value"},
        {DOC("{'id':'A','rotation':[{'id':'x'},{'id':'z','min':'-180'}]}"),
         "/node_library/0/rotation/1/min"},
        {DOC("{'id':'A','rotation':[{'id':'z','max':[180]}]}"), "/node_library/0/rotation/0/max"},
        {DOC("{'id':'A','rotation':[{'id':'z','clamped':1}]}"),
         "/node_library/0/rotation/0/clamped"},
        {DOC("{'id':'A','rotation':[{'id':'z','locked':'no'}]}"),
         "/node_library/0/rotation/0/locked"},
        {DOC("{'id':'A','general_scale':2}"), "/node_library/0/general_scale"},
        {DOC("{'id':'A','general_scale':{'id':'general_scale','value':'2'}}"),
         "/node_library/0/general_scale/value"},
        {DOC("{'id':'A'},{'id':'B','general_scale':{'clamped':'yes'}}"),
         "/node_library/1/general_scale/clamped"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        struct dson_file doc;
        struct err err;
        err_init(&err);
        int rc = parse_text(cases[i].text, &doc, &err);
        CHECK_MSG(rc == -1, "case %zu (%s): accepted", i, cases[i].field);
        CHECK_MSG(err.kind == ERR_UNPROCESSABLE, "case %zu: kind %d", i, (int)err.kind);
        CHECK_MSG(strcmp(err.code, "invalid-field-type") == 0, "case %zu (%s): code %s (%s)", i,
                  cases[i].field, err.code, err.detail);
        CHECK_MSG(strcmp(err.field, cases[i].field) == 0, "case %zu: field \"%s\", expected \"%s\"",
                  i, err.field, cases[i].field);
        dson_file_free(&doc);
        err_free(&err);
    }
}

TEST(unknown_rotation_order)
{
    CHECK_PARSE_ERROR(DOC("{'id':'A','rotation_order':'xyz'}"), ERR_UNPROCESSABLE,
                      "unknown-rotation-order", "/node_library/0/rotation_order");
    CHECK_PARSE_ERROR(DOC("{'id':'A'},{'id':'B','rotation_order':'XYX'}"), ERR_UNPROCESSABLE,
                      "unknown-rotation-order", "/node_library/1/rotation_order");
    CHECK_PARSE_ERROR(DOC("{'id':'A','rotation_order':''}"), ERR_UNPROCESSABLE,
                      "unknown-rotation-order", "/node_library/0/rotation_order");
}

TEST(invalid_channels)
{
    CHECK_PARSE_ERROR(DOC("{'id':'A','rotation':[{'id':'w','value':1}]}"), ERR_UNPROCESSABLE,
                      "invalid-channel", "/node_library/0/rotation/0/id");
    CHECK_PARSE_ERROR(DOC("{'id':'A','translation':[{'id':'y'},{'id':'X'}]}"), ERR_UNPROCESSABLE,
                      "invalid-channel", "/node_library/0/translation/1/id");
    CHECK_PARSE_ERROR(DOC("{'id':'A','center_point':[{'id':'general_scale'}]}"), ERR_UNPROCESSABLE,
                      "invalid-channel", "/node_library/0/center_point/0/id");
    /* repeated: the field names the second entry */
    struct dson_file doc;
    struct err err;
    err_init(&err);
    int rc = parse_text(DOC("{'id':'A','rotation':[{'id':'x','value':1},{'id':'y'},"
                            "{'id':'x','value':2}]}"),
                        &doc, &err);
    CHECK_INT(rc, -1);
    CHECK_INT(err.kind, ERR_UNPROCESSABLE);
    CHECK_STR(err.code, "invalid-channel");
    CHECK_MSG(strncmp(err.field, "/node_library/0/rotation/2", 26) == 0,
              "field \"%s\", expected /node_library/0/rotation/2[/id]", err.field);
    dson_file_free(&doc);
    err_free(&err);
}

TEST(too_many_nodes)
{
    struct limits limits = LIMITS_DEFAULT;
    limits.nodes_per_file = 2;
    struct dson_file doc;
    struct err err;
    err_init(&err);
    CHECK_INT(parse_with(DOC("{'id':'A'},{'id':'B'},{'id':'C'}"), &limits, &doc, &err), -1);
    CHECK_INT(err.kind, ERR_TOO_LARGE);
    CHECK_STR(err.code, "too-many-nodes");
    dson_file_free(&doc);
    err_clear(&err);
    /* exactly at the limit is fine */
    CHECK_INT(parse_with(DOC("{'id':'A'},{'id':'B'}"), &limits, &doc, &err), 0);
    CHECK_INT(doc.node_count, 2);
    dson_file_free(&doc);
    err_free(&err);
}

TEST(failed_parse_can_be_freed)
{
    /* dson_file_free is safe after every failure (checked under ASan). */
    const char *texts[] = {DOC("{'id':'A','rotation':[{'id':'x'}]},{'id':'B','name':1}"),
                           DOC("{'id':'A'},{'id':'A'}"), "[]",
                           DOC("{'id':'A','general_scale':{'value':1},'scale':[{'id':'q'}]}")};
    for (size_t i = 0; i < 4; i++) {
        struct dson_file doc;
        struct err err;
        err_init(&err);
        CHECK_INT(parse_text(texts[i], &doc, &err), -1);
        dson_file_free(&doc);
        dson_file_free(&doc);
        err_free(&err);
    }
    dson_file_free(NULL);
    dson_node_free(NULL);
    dson_ref_free(NULL);
}

/* ---- dson_resolve_refs -------------------------------------------------- */

#define FIG_PATH "/data/T/Fig.dsf"

TEST(resolve_same_file_parents)
{
    struct dson_file doc;
    struct err err;
    err_init(&err);
    int rc = resolve_text(DOC("{'id':'F','type':'figure'},{'id':'hip','parent':'#F'},"
                              "{'id':'G8F arm geografts 1_140','parent':'#hip'},"
                              "{'id':'arm','parent':'#G8F%20arm%20geografts%201_140'}"),
                          FIG_PATH, &doc, &err);
    CHECK_MSG(rc == 0, "resolve failed: %s %s", err.code, err.detail);
    if (rc == 0) {
        CHECK(doc.nodes[0].parent_ref.key == NULL);
        CHECK(doc.nodes[0].parent_ref.path == NULL);
        CHECK_STR(doc.nodes[1].parent_ref.path, FIG_PATH);
        CHECK_STR(doc.nodes[1].parent_ref.key, "/data/t/fig.dsf");
        CHECK_STR(doc.nodes[1].parent_ref.id, "F");
        CHECK_STR(doc.nodes[2].parent_ref.id, "hip");
        CHECK_STR(doc.nodes[3].parent_ref.id, "G8F arm geografts 1_140");
        CHECK_STR(doc.nodes[3].parent, "#G8F%20arm%20geografts%201_140"); /* as written */
    }
    dson_file_free(&doc);
    err_free(&err);
}

/* What dson_each_ref_key hands over: the keys of the fields asked, node by
 * node parent then source; a true answer stops the walk. */
struct ref_keys {
    const char *keys[8];
    size_t count, stop_after;
};

static bool collect_ref_key(void *context, const char *key)
{
    struct ref_keys *k = context;
    if (k->count < 8)
        k->keys[k->count] = key;
    return ++k->count == k->stop_after;
}

TEST(each_ref_key_walks_the_fields_asked)
{
    struct dson_file doc;
    struct err err;
    err_init(&err);
    int rc = resolve_text(DOC("{'id':'F'},{'id':'A','parent':'/data/Other/X.dsf#x'},"
                              "{'id':'B','parent':'#F','source':'/data/Base/Y.dsf#y'}"),
                          FIG_PATH, &doc, &err);
    CHECK_MSG(rc == 0, "resolve failed: %s %s", err.code, err.detail);
    if (rc == 0) {
        struct ref_keys all = {0};
        CHECK(!dson_each_ref_key(&doc, DSON_REF_NODE_PARENT | DSON_REF_NODE_SOURCE, collect_ref_key,
                                 &all));
        CHECK_INT(all.count, 3);
        if (all.count == 3) {
            CHECK_STR(all.keys[0], "/data/other/x.dsf");
            CHECK_STR(all.keys[1], "/data/t/fig.dsf");
            CHECK_STR(all.keys[2], "/data/base/y.dsf");
        }
        struct ref_keys sources = {0};
        CHECK(!dson_each_ref_key(
            &doc, DSON_REF_NODE_SOURCE | DSON_REF_MODIFIER_PARENT | DSON_REF_INSTANCE_URL,
            collect_ref_key, &sources));
        CHECK_INT(sources.count, 1);
        struct ref_keys first = {.stop_after = 2};
        CHECK(dson_each_ref_key(&doc, DSON_REF_NODE_PARENT | DSON_REF_NODE_SOURCE, collect_ref_key,
                                &first));
        CHECK_INT(first.count, 2);
    }
    dson_file_free(&doc);
    err_free(&err);
}

TEST(resolve_same_file_absolute_parent_case_insensitive)
{
    struct dson_file doc;
    struct err err;
    err_init(&err);
    int rc = resolve_text(DOC("{'id':'F'},{'id':'A','parent':'/DATA/t/fig.DSF#F'},"
                              "{'id':'B','parent':'/data/T/Fig.dsf#A'}"),
                          FIG_PATH, &doc, &err);
    CHECK_MSG(rc == 0, "resolve failed: %s %s", err.code, err.detail);
    if (rc == 0) {
        CHECK_STR(doc.nodes[1].parent_ref.key, "/data/t/fig.dsf");
        CHECK_STR(doc.nodes[1].parent_ref.id, "F");
        CHECK_STR(doc.nodes[2].parent_ref.key, "/data/t/fig.dsf");
        CHECK_STR(doc.nodes[2].parent_ref.id, "A");
    }
    dson_file_free(&doc);
    err_free(&err);
    /* and such a parent is checked in-file: unknown, and cycles */
    CHECK_RESOLVE_ERROR(DOC("{'id':'F'},{'id':'A','parent':'/DATA/t/fig.DSF#Nope'}"), FIG_PATH,
                        ERR_UNPROCESSABLE, "unknown-parent", "/node_library/1/parent");
    CHECK_RESOLVE_ERROR(DOC("{'id':'A','parent':'/data/t/FIG.dsf#B'},"
                            "{'id':'B','parent':'/Data/T/Fig.dsf#A'}"),
                        FIG_PATH, ERR_UNPROCESSABLE, "parent-cycle", NULL);
}

TEST(resolve_other_file_parent_kept)
{
    struct dson_file doc;
    struct err err;
    err_init(&err);
    int rc = resolve_text(
        DOC("{'id':'A','parent':'/data/DAZ%203D/Genesis%209/Base/Genesis9.dsf#l%20hip'},"
            "{'id':'B','parent':'\\\\data\\\\Other\\\\X.dsf#b'}"),
        FIG_PATH, &doc, &err);
    CHECK_MSG(rc == 0, "resolve failed: %s %s", err.code, err.detail);
    if (rc == 0) {
        CHECK_STR(doc.nodes[0].parent_ref.path, "/data/DAZ 3D/Genesis 9/Base/Genesis9.dsf");
        CHECK_STR(doc.nodes[0].parent_ref.key, "/data/daz 3d/genesis 9/base/genesis9.dsf");
        CHECK_STR(doc.nodes[0].parent_ref.id, "l hip");
        CHECK_STR(doc.nodes[1].parent_ref.path, "/data/Other/X.dsf");
        CHECK_STR(doc.nodes[1].parent_ref.key, "/data/other/x.dsf");
        CHECK_STR(doc.nodes[1].parent_ref.id, "b");
    }
    dson_file_free(&doc);
    err_free(&err);
}

TEST(resolve_relative_paths_against_folder)
{
    struct dson_file doc;
    struct err err;
    err_init(&err);
    int rc = resolve_text(DOC("{'id':'F'},{'id':'A','parent':'sub/Other%20File.dsf#x'},"
                              "{'id':'B','parent':'./Y.dsf#y'},{'id':'C','parent':'Fig.dsf#F'}"),
                          FIG_PATH, &doc, &err);
    CHECK_MSG(rc == 0, "resolve failed: %s %s", err.code, err.detail);
    if (rc == 0) {
        CHECK_STR(doc.nodes[1].parent_ref.path, "/data/T/sub/Other File.dsf");
        CHECK_STR(doc.nodes[1].parent_ref.key, "/data/t/sub/other file.dsf");
        CHECK_STR(doc.nodes[2].parent_ref.path, "/data/T/Y.dsf");
        CHECK_STR(doc.nodes[3].parent_ref.key, "/data/t/fig.dsf");
        CHECK_STR(doc.nodes[3].parent_ref.id, "F");
    }
    dson_file_free(&doc);
    err_free(&err);
    /* a relative same-file parent is checked in-file */
    CHECK_RESOLVE_ERROR(DOC("{'id':'F'},{'id':'C','parent':'fig.dsf#G'}"), FIG_PATH,
                        ERR_UNPROCESSABLE, "unknown-parent", "/node_library/1/parent");
    /* top-level file: relative paths land at the root */
    err_init(&err);
    rc = resolve_text(DOC("{'id':'A','parent':'x.dsf#y'}"), "/Top.dsf", &doc, &err);
    CHECK_INT(rc, 0);
    if (rc == 0)
        CHECK_STR(doc.nodes[0].parent_ref.path, "/x.dsf");
    dson_file_free(&doc);
    err_free(&err);
}

TEST(resolve_unknown_parent)
{
    CHECK_RESOLVE_ERROR(DOC("{'id':'F'},{'id':'A','parent':'#F'},{'id':'B','parent':'#Nope'}"),
                        FIG_PATH, ERR_UNPROCESSABLE, "unknown-parent", "/node_library/2/parent");
    /* ids are case-sensitive */
    CHECK_RESOLVE_ERROR(DOC("{'id':'F'},{'id':'A','parent':'#f'}"), FIG_PATH, ERR_UNPROCESSABLE,
                        "unknown-parent", "/node_library/1/parent");
}

TEST(resolve_parent_cycle)
{
    struct dson_file doc;
    struct err err;
    err_init(&err);
    int rc = resolve_text(DOC("{'id':'hangerD','parent':'#cycA'},{'id':'cycA','parent':'#cycB'},"
                              "{'id':'cycB','parent':'#cycC'},{'id':'cycC','parent':'#cycA'},"
                              "{'id':'rootE'}"),
                          FIG_PATH, &doc, &err);
    CHECK_INT(rc, -1);
    CHECK_INT(err.kind, ERR_UNPROCESSABLE);
    CHECK_STR(err.code, "parent-cycle");
    CHECK_MSG(strstr(err.detail, "cycA") && strstr(err.detail, "cycB") &&
                  strstr(err.detail, "cycC"),
              "detail does not list the cycle: %s", err.detail);
    CHECK_MSG(strstr(err.detail, "hangerD") == NULL,
              "detail lists a node that hangs off the cycle: %s", err.detail);
    CHECK_MSG(strncmp(err.field, "/node_library/", 14) == 0 && strstr(err.field, "/parent"),
              "field \"%s\"", err.field);
    dson_file_free(&doc);
    err_free(&err);
}

TEST(resolve_self_parent)
{
    CHECK_RESOLVE_ERROR(DOC("{'id':'F'},{'id':'A','parent':'#A'}"), FIG_PATH, ERR_UNPROCESSABLE,
                        "parent-cycle", "/node_library/1/parent");
}

TEST(resolve_invalid_references)
{
    CHECK_RESOLVE_ERROR(DOC("{'id':'F'},{'id':'A','parent':'name://@selection:'}"), FIG_PATH,
                        ERR_UNPROCESSABLE, "invalid-reference", "/node_library/1/parent");
    CHECK_RESOLVE_ERROR(DOC("{'id':'F'},{'id':'A','parent':'name://@selection/head:'}"), FIG_PATH,
                        ERR_UNPROCESSABLE, "invalid-reference", "/node_library/1/parent");
    CHECK_RESOLVE_ERROR(DOC("{'id':'F'},{'id':'A','parent':'/data/x.dsf'}"), FIG_PATH,
                        ERR_UNPROCESSABLE, "invalid-reference", "/node_library/1/parent");
    CHECK_RESOLVE_ERROR(DOC("{'id':'F'},{'id':'A','parent':'#'}"), FIG_PATH, ERR_UNPROCESSABLE,
                        "invalid-reference", "/node_library/1/parent");
}

TEST(resolve_name_scheme_parents)
{
    /* dson.h: "name:/path#Name" names a node by name, then by id */
    struct dson_file doc;
    struct err err;
    err_init(&err);
    int rc = resolve_text(
        DOC("{'id':'F','name':'Figure'},{'id':'A','name':'boneA','parent':'name:#Figure'},"
            "{'id':'B','parent':'name:/data/t/FIG.dsf#boneA'},"
            "{'id':'C','parent':'name:/data/T/Fig.dsf#B'},"
            "{'id':'D','parent':'name:/data/Other.dsf#Some%20Name'},"
            "{'id':'E','parent':'#A'}"),
        FIG_PATH, &doc, &err);
    CHECK_MSG(rc == 0, "resolve failed: %s %s", err.code, err.detail);
    if (rc == 0) {
        CHECK(doc.nodes[1].parent_ref.by_name);
        CHECK_STR(doc.nodes[1].parent_ref.key, "/data/t/fig.dsf");
        CHECK_STR(doc.nodes[1].parent_ref.id, "Figure");
        CHECK(doc.nodes[2].parent_ref.by_name);
        CHECK_STR(doc.nodes[2].parent_ref.id, "boneA");
        CHECK_STR(doc.nodes[3].parent_ref.id, "B"); /* no node named B: its id */
        CHECK_STR(doc.nodes[4].parent_ref.path, "/data/Other.dsf");
        CHECK_STR(doc.nodes[4].parent_ref.id, "Some Name");
        CHECK(doc.nodes[4].parent_ref.by_name);
        CHECK(!doc.nodes[5].parent_ref.by_name);
    }
    dson_file_free(&doc);
    err_free(&err);
    CHECK_RESOLVE_ERROR(DOC("{'id':'F','name':'Figure'},{'id':'A','parent':'name:#Nobody'}"),
                        FIG_PATH, ERR_UNPROCESSABLE, "unknown-parent", "/node_library/1/parent");
    /* a loop through names is a loop */
    CHECK_RESOLVE_ERROR(DOC("{'id':'A','name':'a','parent':'name:#b'},"
                            "{'id':'B','name':'b','parent':'name:#a'}"),
                        FIG_PATH, ERR_UNPROCESSABLE, "parent-cycle", NULL);
}

TEST(resolve_path_errors)
{
    CHECK_RESOLVE_ERROR(DOC("{'id':'A','parent':'/data/../x.dsf#a'}"), FIG_PATH, ERR_INVALID,
                        "path-escape", "/node_library/0/parent");
    CHECK_RESOLVE_ERROR(DOC("{'id':'A','parent':'../x.dsf#a'}"), FIG_PATH, ERR_INVALID,
                        "path-escape", "/node_library/0/parent");
    /* a decoded control character */
    CHECK_RESOLVE_ERROR(DOC("{'id':'A','parent':'/data/a%01.dsf#a'}"), FIG_PATH, ERR_INVALID,
                        "invalid-path", "/node_library/0/parent");
    /* "C:/x.dsf#a" reads as node path "C" + file "/x.dsf": not a node reference */
    CHECK_RESOLVE_ERROR(DOC("{'id':'A','parent':'C:/x.dsf#a'}"), FIG_PATH, ERR_UNPROCESSABLE,
                        "invalid-reference", "/node_library/0/parent");
    /* %00 in a reference */
    CHECK_RESOLVE_ERROR(DOC("{'id':'A','parent':'/data/a%00.dsf#a'}"), FIG_PATH, ERR_INVALID,
                        "invalid-uri", "/node_library/0/parent");
}

TEST(resolve_refuses_references_that_decode_to_bytes_that_are_not_utf8)
{
    /* Issue 10: these decoded into the cache, which then could not answer. */
    CHECK_RESOLVE_ERROR(DOC("{'id':'A'},{'id':'B','parent':'#A%ff'}"), FIG_PATH, ERR_INVALID,
                        "invalid-utf8", "/node_library/1/parent");
    CHECK_RESOLVE_ERROR(DOC("{'id':'A','parent':'/data/x%ff.dsf#a'}"), FIG_PATH, ERR_INVALID,
                        "invalid-utf8", "/node_library/0/parent");
    CHECK_RESOLVE_ERROR(DOC("{'id':'A','parent':'name:/data/x.dsf#%c0%af'}"), FIG_PATH, ERR_INVALID,
                        "invalid-utf8", "/node_library/0/parent");
    CHECK_RESOLVE_ERROR(DOC("{'id':'A','source':'/data/x%ed%a0%80.dsf#a'}"), FIG_PATH, ERR_INVALID,
                        "invalid-utf8", "/node_library/0/source");
    /* Even a source that names no node is parsed, and refused. */
    CHECK_RESOLVE_ERROR(DOC("{'id':'A','source':'/data/x%ff.dsf'}"), FIG_PATH, ERR_INVALID,
                        "invalid-utf8", "/node_library/0/source");
    CHECK_RESOLVE_ERROR(HEAD "'modifier_library':[{'id':'m','parent':'#geo%ff'}]}", FIG_PATH,
                        ERR_INVALID, "invalid-utf8", "/modifier_library/0/parent");
    CHECK_RESOLVE_ERROR(HEAD "'modifier_library':[{'id':'m','channel':{'id':'v','type':'alias',"
                             "'target_channel':'A:#A%ff?rotation/x'}}]}",
                        FIG_PATH, ERR_INVALID, "invalid-utf8",
                        "/modifier_library/0/channel/target_channel");
    CHECK_RESOLVE_ERROR(HEAD "'modifier_library':[{'id':'m','channel':{'id':'value'},"
                             "'formulas':[{'output':'A:#A?rotation/x','operations':["
                             "{'op':'push','url':'#m%e2%82?value'}]}]}]}",
                        FIG_PATH, ERR_INVALID, "invalid-utf8",
                        "/modifier_library/0/formulas/0/operations/0");
    CHECK_RESOLVE_ERROR(HEAD "'scene':{'nodes':[{'id':'i','url':'/data/x%ff.dsf#F'}]}}", FIG_PATH,
                        ERR_INVALID, "invalid-utf8", "/scene/nodes/0/url");
    CHECK_RESOLVE_ERROR(HEAD "'scene':{'nodes':[{'id':'i','url':'/data/F.dsf#F'},"
                             "{'id':'j','url':'/data/F.dsf#A','parent':'#i%ff'}]}}",
                        FIG_PATH, ERR_INVALID, "invalid-utf8", "/scene/nodes/1/parent");
    /* Ids are not decoded: "a%ffb" is five characters, and "#a%25ffb" names it. */
    struct dson_file doc;
    struct err err;
    err_init(&err);
    CHECK_INT(
        resolve_text(DOC("{'id':'a%ffb'},{'id':'c','parent':'#a%25ffb'}"), FIG_PATH, &doc, &err),
        0);
    CHECK_STR(doc.nodes[0].id, "a%ffb");
    CHECK_STR(doc.nodes[1].parent_ref.id, "a%ffb");
    dson_file_free(&doc);
    err_free(&err);
}

TEST(resolve_references_past_4096_bytes_are_422)
{
    /* A request naming such a path is told 414; a document is unprocessable. */
    size_t len = 4200;
    char *path = malloc(len + 1);
    for (size_t i = 0; i < len; i++)
        path[i] = i % 100 == 0 ? '/' : 'p';
    path[len] = '\0';
    static const struct {
        const char *before, *after, *field;
    } cases[] = {
        {HEAD "'node_library':[{'id':'A'},{'id':'B','parent':'", "#a'}]}",
         "/node_library/1/parent"},
        {HEAD "'node_library':[{'id':'A','source':'", "#a'}]}", "/node_library/0/source"},
        {HEAD "'scene':{'nodes':[{'id':'i','url':'", "#a'}]}}", "/scene/nodes/0/url"},
        {HEAD "'modifier_library':[{'id':'m','parent':'", "#a'}]}", "/modifier_library/0/parent"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        size_t size = strlen(cases[i].before) + len + strlen(cases[i].after) + 1;
        char *text = malloc(size);
        snprintf(text, size, "%s%s%s", cases[i].before, path, cases[i].after);
        CHECK_RESOLVE_ERROR(text, FIG_PATH, ERR_UNPROCESSABLE, "path-too-long", cases[i].field);
        free(text);
    }
    free(path);
}

TEST(resolve_sources)
{
    struct dson_file doc;
    struct err err;
    err_init(&err);
    int rc = resolve_text(DOC("{'id':'A','source':'/data/DAZ%203D/G9.dsf#hip'},"
                              "{'id':'B','source':'name://@selection:'},"
                              "{'id':'C','source':'/data/DAZ%203D/G9.dsf'},"
                              "{'id':'D','source':'#A'}"),
                          FIG_PATH, &doc, &err);
    CHECK_MSG(rc == 0, "resolve failed: %s %s", err.code, err.detail);
    if (rc == 0) {
        CHECK_STR(doc.nodes[0].source_ref.path, "/data/DAZ 3D/G9.dsf");
        CHECK_STR(doc.nodes[0].source_ref.key, "/data/daz 3d/g9.dsf");
        CHECK_STR(doc.nodes[0].source_ref.id, "hip");
        CHECK(doc.nodes[0].parent_ref.key == NULL);
        CHECK(doc.nodes[1].source_ref.key == NULL);
        CHECK_STR(doc.nodes[1].source, "name://@selection:");
        CHECK(doc.nodes[2].source_ref.key == NULL);
        CHECK_STR(doc.nodes[2].source, "/data/DAZ%203D/G9.dsf");
        CHECK_STR(doc.nodes[3].source_ref.path, FIG_PATH);
        CHECK_STR(doc.nodes[3].source_ref.id, "A");
    }
    dson_file_free(&doc);
    err_free(&err);
}

TEST(resolve_long_chain_in_any_order)
{
    /* 2000 nodes, each the child of the next one: parents after children. */
    size_t n = 2000;
    size_t cap = n * 48 + 256;
    char *text = malloc(cap);
    size_t used = (size_t)snprintf(text, cap, "%s", HEAD "'node_library':[");
    for (size_t i = 0; i < n; i++) {
        if (i + 1 < n)
            used += (size_t)snprintf(text + used, cap - used, "%s{'id':'n%zu','parent':'#n%zu'}",
                                     i ? "," : "", i, i + 1);
        else
            used += (size_t)snprintf(text + used, cap - used, ",{'id':'n%zu'}", i);
    }
    snprintf(text + used, cap - used, "]}");
    struct dson_file doc;
    struct err err;
    err_init(&err);
    int rc = resolve_text(text, FIG_PATH, &doc, &err);
    CHECK_MSG(rc == 0, "resolve failed: %s %s", err.code, err.detail);
    if (rc == 0)
        CHECK_STR(doc.nodes[0].parent_ref.id, "n1");
    dson_file_free(&doc);
    err_free(&err);
    free(text);
}

TEST(resolve_nodes_per_file_is_not_quadratic)
{
    /* A file at the default nodes_per_file limit (100000 nodes, each the
     * child of the one before, as figures are written) must resolve in a
     * few seconds, not in O(n^2) id lookups. The alarm kills the test (and
     * fails it) after 10 s so that the suite stays fast. */
    size_t n = LIMIT_DEFAULT_NODES_PER_FILE;
    json_t *library = json_array();
    for (size_t i = 0; i < n; i++) {
        char id[32], parent[40];
        snprintf(id, sizeof id, "node%zu", i);
        json_t *node = json_pack("{s:s}", "id", id);
        if (i > 0) {
            snprintf(parent, sizeof parent, "#node%zu", i - 1);
            json_object_set_new(node, "parent", json_string(parent));
        }
        json_array_append_new(library, node);
    }
    json_t *root = json_pack("{s:s, s:{}, s:o}", "file_version", "0.6.0.0", "asset_info",
                             "node_library", library);
    struct limits limits = LIMITS_DEFAULT;
    struct dson_file doc;
    struct err err;
    err_init(&err);
    CHECK_INT(dson_parse(root, &limits, &doc, &err), 0);
    CHECK_INT(dson_resolve_refs(&doc, FIG_PATH, &err), 0);
    CHECK_STR(doc.nodes[n - 1].parent_ref.id, "node99998");
    dson_file_free(&doc);
    json_decref(root);
    err_free(&err);
}

/* ---- scene instances: parent and conform_target loops ------------------ */

#define SCENE_PATH "/Scenes/T/Scene.duf"
#define SCENE(instances)                                                                           \
    "{'file_version':'0.6.0.0','asset_info':{'id':'/Scenes/T/Scene.duf'},"                         \
    "'scene':{'nodes':[" instances "]}}"
#define INST(id, extra) "{'id':'" id "','url':'/data/T/Fig.dsf#F'" extra "}"

static void check_scene_ok_at(const char *file, int line, const char *text)
{
    struct dson_file doc;
    struct err err;
    err_init(&err);
    int rc = resolve_text(text, SCENE_PATH, &doc, &err);
    if (rc != 0)
        harness_fail(file, line, "refused: %s %s (field %s)", err.code, err.detail, err.field);
    dson_file_free(&doc);
    err_free(&err);
}
#define CHECK_SCENE_OK(text) check_scene_ok_at(__FILE__, __LINE__, (text))

TEST(scene_parent_loops_are_parent_cycle)
{
    CHECK_RESOLVE_ERROR(SCENE(INST("A", ",'parent':'#A'")), SCENE_PATH, ERR_UNPROCESSABLE,
                        "parent-cycle", "/scene/nodes/0/parent");
    CHECK_RESOLVE_ERROR(
        SCENE(INST("Root", "") "," INST("A", ",'parent':'#B'") "," INST(
            "B", ",'parent':'#C'") "," INST("C", ",'parent':'#A'") "," INST("Hanger",
                                                                            ",'parent':'#A'")),
        SCENE_PATH, ERR_UNPROCESSABLE, "parent-cycle", "/scene/nodes/1/parent");
    /* parent_in_place loops as well, and is named as written. */
    CHECK_RESOLVE_ERROR(
        SCENE(INST("A", ",'parent_in_place':'#B'") "," INST("B", ",'parent_in_place':'#A'")),
        SCENE_PATH, ERR_UNPROCESSABLE, "parent-cycle", "/scene/nodes/0/parent_in_place");
    /* The file part of the reference does not matter: "#id" is an instance. */
    CHECK_RESOLVE_ERROR(
        SCENE(INST("A", ",'parent':'/Scenes/T/Scene.duf#B'") "," INST("B", ",'parent':'#A'")),
        SCENE_PATH, ERR_UNPROCESSABLE, "parent-cycle", NULL);

    struct dson_file doc;
    struct err err;
    err_init(&err);
    CHECK_INT(resolve_text(SCENE(INST("A", ",'parent':'#B'") "," INST("B", ",'parent':'#A'")),
                           SCENE_PATH, &doc, &err),
              -1);
    CHECK_MSG(strstr(err.detail, "A -> B -> A") != NULL, "detail: %s", err.detail);
    dson_file_free(&doc);
    err_free(&err);
}

TEST(scene_conform_loops_are_conform_cycle)
{
    /* Itself. */
    CHECK_RESOLVE_ERROR(SCENE(INST("Fig", "") "," INST("Shirt", ",'conform_target':'#Shirt'")),
                        SCENE_PATH, ERR_UNPROCESSABLE, "conform-cycle",
                        "/scene/nodes/1/conform_target");
    /* One of its own descendants, near or far. */
    CHECK_RESOLVE_ERROR(SCENE(INST("Shirt", ",'conform_target':'#Sleeve'") "," INST(
                            "Sleeve", ",'parent':'#Shirt'")),
                        SCENE_PATH, ERR_UNPROCESSABLE, "conform-cycle",
                        "/scene/nodes/0/conform_target");
    CHECK_RESOLVE_ERROR(
        SCENE(INST("Cuff", ",'parent':'#Sleeve'") "," INST(
            "Shirt", ",'conform_target':'#Cuff'") "," INST("Sleeve",
                                                           ",'parent_in_place':'#Shirt'")),
        SCENE_PATH, ERR_UNPROCESSABLE, "conform-cycle", "/scene/nodes/1/conform_target");
    /* Followers that follow each other round. */
    CHECK_RESOLVE_ERROR(
        SCENE(INST("Fig", "") "," INST("A", ",'parent':'#Fig','conform_target':'#B'") "," INST(
            "B", ",'parent':'#Fig','conform_target':'#A'")),
        SCENE_PATH, ERR_UNPROCESSABLE, "conform-cycle", "/scene/nodes/1/conform_target");
    CHECK_RESOLVE_ERROR(SCENE(INST("A", ",'conform_target':'#B'") "," INST(
                            "B", ",'conform_target':'#C'") "," INST("C", ",'conform_target':'#B'")),
                        SCENE_PATH, ERR_UNPROCESSABLE, "conform-cycle",
                        "/scene/nodes/1/conform_target");

    struct dson_file doc;
    struct err err;
    err_init(&err);
    CHECK_INT(
        resolve_text(SCENE(INST("A", ",'conform_target':'#B'") "," INST(
                         "B", ",'conform_target':'#C'") "," INST("C", ",'conform_target':'#A'")),
                     SCENE_PATH, &doc, &err),
        -1);
    CHECK_MSG(strstr(err.detail, "A -> B -> C -> A") != NULL, "detail: %s", err.detail);
    dson_file_free(&doc);
    err_free(&err);
}

TEST(scene_followers_as_daz_studio_writes_them_are_accepted)
{
    /* Clothing parented to the figure and conformed to it; two garments on
     * one figure; a chain of followers; a target that is not an instance of
     * this scene (a query leaves such a follower alone); a parent outside
     * the scene (the instance is a root here). */
    /* clang-format 14 breaks these macro-built literals differently at each
     * pass (it never settles), so this part is kept as written. */
    // clang-format off
    CHECK_SCENE_OK(SCENE(INST("Fig", "") ","
                         INST("Shirt", ",'parent':'#Fig','conform_target':'#Fig'") ","
                         INST("Pants", ",'parent':'#Fig','conform_target':'#Fig'") ","
                         INST("Belt", ",'parent':'#Pants','conform_target':'#Pants'") ","
                         INST("Hat", ",'conform_target':'#Fig'") ","
                         INST("Scarf", ",'conform_target':'#Nobody'") ","
                         INST("Prop", ",'parent':'#Elsewhere'")));
    /* A follower's sibling subtree may hold its target. */
    CHECK_SCENE_OK(SCENE(INST("Root", "") "," INST("A", ",'parent':'#Root','conform_target':'#C'") ","
                         INST("B", ",'parent':'#Root'") "," INST("C", ",'parent':'#B'")));
    // clang-format on
}

TEST(scene_cycle_checks_are_linear)
{
    /* 100000 instances, each the child of the one before and conformed to
     * the first: found in linear time, as the node parents are. */
    size_t n = LIMIT_DEFAULT_NODES_PER_FILE;
    json_t *nodes = json_array();
    for (size_t i = 0; i < n; i++) {
        char id[32], parent[40];
        snprintf(id, sizeof id, "i%zu", i);
        json_t *node = json_pack("{s:s, s:s}", "id", id, "url", "/data/T/Fig.dsf#F");
        if (i > 0) {
            snprintf(parent, sizeof parent, "#i%zu", i - 1);
            json_object_set_new(node, "parent", json_string(parent));
            json_object_set_new(node, "conform_target", json_string("#i0"));
        }
        json_array_append_new(nodes, node);
    }
    json_t *root = json_pack("{s:s, s:{}, s:{s:o}}", "file_version", "0.6.0.0", "asset_info",
                             "scene", "nodes", nodes);
    struct limits limits = LIMITS_DEFAULT;
    struct dson_file doc;
    struct err err;
    err_init(&err);
    CHECK_INT(dson_parse(root, &limits, &doc, &err), 0);
    CHECK_INT(dson_resolve_refs(&doc, SCENE_PATH, &err), 0);
    /* Closing the chain into a loop is found as fast. */
    dson_file_free(&doc);
    json_object_set_new(json_array_get(nodes, 0), "parent", json_string("#i99999"));
    err_clear(&err);
    CHECK_INT(dson_parse(root, &limits, &doc, &err), 0);
    CHECK_INT(dson_resolve_refs(&doc, SCENE_PATH, &err), -1);
    CHECK_STR(err.code, "parent-cycle");
    dson_file_free(&doc);
    json_decref(root);
    err_free(&err);
}

/* ---- modifier_library ------------------------------------------------------ */

#define MORPH_PATH      "/data/T/Morphs/Morph.dsf"
#define MHEAD           "{'file_version':'0.6.0.0','asset_info':{'id':'/data/T/Morphs/Morph.dsf'},"
#define MDOC(modifiers) MHEAD "'modifier_library':[" modifiers "]}"

/* Parses and resolves against MORPH_PATH, which must succeed. */
static int morph_ok(const char *text, struct dson_file *doc)
{
    struct err err;
    err_init(&err);
    int rc = resolve_text(text, MORPH_PATH, doc, &err);
    CHECK_MSG(rc == 0, "resolve failed: %s %s (field %s)", err.code, err.detail, err.field);
    err_free(&err);
    return rc;
}

TEST(modifier_defaults_and_channel)
{
    struct dson_file doc;
    if (morph_ok(MDOC("{'id':'Bare'},"
                      "{'id':'Dial','name':'','label':'A Dial','region':'Head','group':'/Shapes',"
                      " 'channel':{'id':'value','type':'float','value':0.5,'current_value':0.75,"
                      "  'min':-1,'max':2,'clamped':true,'locked':true,'visible':false}},"
                      "{'id':'Counted','channel':{'id':'value','value':1}}"),
                 &doc) != 0)
        return;
    CHECK_INT(doc.node_count, 0); /* a morph file: a modifier_library alone is DSON */
    CHECK_INT(doc.modifier_def_count, 3);
    if (doc.modifier_def_count == 3) {
        const struct dson_modifier_def *bare = &doc.modifier_defs[0], *dial = &doc.modifier_defs[1],
                                       *counted = &doc.modifier_defs[2];
        CHECK_STR(bare->id, "Bare");
        CHECK_STR(bare->name, "Bare");
        CHECK(bare->label == NULL && bare->parent == NULL && bare->region == NULL &&
              bare->group == NULL && bare->channel_id == NULL && bare->target_channel == NULL);
        CHECK_STR(bare->type, "float");
        CHECK(!bare->has_value && !bare->has_current_value && !bare->has_min && !bare->has_max);
        CHECK(!bare->clamped && !bare->locked);
        CHECK_INT(bare->delta_count, 0);
        CHECK_INT(bare->skin_count, 0);
        CHECK_INT(bare->formula_count, 0);
        CHECK_INT(bare->ordinal, 0);
        /* No parent: the modifier's own file, no id. */
        CHECK_STR(bare->parent_ref.path, MORPH_PATH);
        CHECK_STR(bare->parent_ref.key, "/data/t/morphs/morph.dsf");
        CHECK(bare->parent_ref.id == NULL);

        CHECK_STR(dial->name, "Dial"); /* an empty name falls back to the id */
        CHECK_STR(dial->label, "A Dial");
        CHECK_STR(dial->region, "Head");
        CHECK_STR(dial->group, "/Shapes");
        CHECK_STR(dial->channel_id, "value");
        CHECK_STR(dial->type, "float");
        CHECK(dial->has_value && dial->has_current_value && dial->has_min && dial->has_max);
        CHECK_NEAR(dial->value, 0.5, 0);
        CHECK_NEAR(dial->current_value, 0.75, 0);
        CHECK_NEAR(dial->min, -1, 0);
        CHECK_NEAR(dial->max, 2, 0);
        CHECK(dial->clamped && dial->locked);
        CHECK_INT(dial->ordinal, 1);

        CHECK_STR(counted->type, "float"); /* a channel without a type is a float */
        CHECK(counted->has_value && !counted->has_current_value);
    }
    CHECK_INT(dson_find_modifier_def(&doc, "Counted"), 2);
    CHECK_INT(dson_find_modifier_def(&doc, "counted"), -1);
    dson_file_free(&doc);
    CHECK(doc.modifier_defs == NULL && doc.modifier_def_count == 0);
}

TEST(modifier_bool_values)
{
    struct dson_file doc;
    if (morph_ok(MDOC("{'id':'On','channel':{'id':'value','type':'bool','value':true,"
                      " 'current_value':false}},"
                      "{'id':'Num','channel':{'id':'value','type':'bool','value':1}}"),
                 &doc) != 0)
        return;
    CHECK_STR(doc.modifier_defs[0].type, "bool");
    CHECK(doc.modifier_defs[0].has_value && doc.modifier_defs[0].has_current_value);
    CHECK_NEAR(doc.modifier_defs[0].value, 1, 0);
    CHECK_NEAR(doc.modifier_defs[0].current_value, 0, 0);
    CHECK_NEAR(doc.modifier_defs[1].value, 1, 0);
    dson_file_free(&doc);
    /* true is 1 only where the channel is a bool. */
    CHECK_PARSE_ERROR(MDOC("{'id':'F','channel':{'id':'value','type':'float','value':true}}"),
                      ERR_UNPROCESSABLE, "invalid-field-type", "/modifier_library/0/channel/value");
    CHECK_PARSE_ERROR(MDOC("{'id':'B','channel':{'id':'value','type':'bool',"
                           "'current_value':'yes'}}"),
                      ERR_UNPROCESSABLE, "invalid-field-type",
                      "/modifier_library/0/channel/current_value");
}

TEST(modifier_alias_target)
{
    struct dson_file doc;
    if (morph_ok(MDOC("{'id':'XRotate2','channel':{'id':'value','type':'alias',"
                      " 'target_channel':'lShldrTwist:/data/T/Fig.dsf#lShldrTwist?rotation/x'}},"
                      "{'id':'Own','channel':{'id':'value','type':'alias',"
                      " 'target_channel':'Fig:#Dial?value'}},"
                      "{'id':'NotAlias','channel':{'id':'value','type':'float',"
                      " 'target_channel':'ignored'}}"),
                 &doc) != 0)
        return;
    const struct dson_modifier_def *alias = &doc.modifier_defs[0], *own = &doc.modifier_defs[1];
    CHECK_STR(alias->type, "alias");
    CHECK_STR(alias->target_channel, "lShldrTwist:/data/T/Fig.dsf#lShldrTwist?rotation/x");
    CHECK_STR(alias->target.node, "lShldrTwist");
    CHECK_STR(alias->target.path, "/data/T/Fig.dsf");
    CHECK_STR(alias->target.key, "/data/t/fig.dsf");
    CHECK_STR(alias->target.asset, "lShldrTwist");
    CHECK_INT(alias->target.slot, dson_slot(DSON_ROTATION, 0));
    /* An empty FILE is the alias's own file. */
    CHECK_STR(own->target.path, MORPH_PATH);
    CHECK_STR(own->target.asset, "Dial");
    CHECK_INT(own->target.slot, FORMULA_PROPERTY_VALUE);
    /* target_channel means something only for aliases. */
    CHECK(doc.modifier_defs[2].target_channel == NULL);
    CHECK(doc.modifier_defs[2].target.path == NULL);
    dson_file_free(&doc);
    CHECK_RESOLVE_ERROR(MDOC("{'id':'A','channel':{'id':'value','type':'alias',"
                             " 'target_channel':'lShldrTwist:/data/T/Fig.dsf'}}"),
                        MORPH_PATH, ERR_UNPROCESSABLE, "invalid-formula-url",
                        "/modifier_library/0/channel/target_channel");
}

TEST(modifier_counts_deltas_and_joints_not_data)
{
    struct dson_file doc;
    if (morph_ok(MDOC("{'id':'Counted','morph':{'vertex_count':9,'deltas':{'count':3,"
                      " 'values':[[0,1,2,3],[4,1,2,3],[8,1,2,3]]}}},"
                      "{'id':'Listed','morph':{'deltas':{'values':[[0,1,2,3],[5,0,0,1]]}}},"
                      "{'id':'Skin','skin':{'node':'#Fig','vertex_count':9,'joints':["
                      " {'id':'hip','node':'#hip',"
                      "  'node_weights':{'count':2,'values':[[0,1],[1,1]]}},"
                      " {'id':'pelvis','node':'#pelvis'},{'id':'head','node':'#head'}]}},"
                      "{'id':'Odd','morph':'not an object','skin':{'joints':{}}}"),
                 &doc) != 0)
        return;
    CHECK_INT(doc.modifier_defs[0].delta_count, 3);
    CHECK_INT(doc.modifier_defs[0].skin_count, 0);
    CHECK_INT(doc.modifier_defs[1].delta_count, 2); /* no count: the values' length */
    CHECK_INT(doc.modifier_defs[2].skin_count, 3);
    CHECK_INT(doc.modifier_defs[2].delta_count, 0);
    /* Shapes not read are counted as nothing, not refused. */
    CHECK_INT(doc.modifier_defs[3].delta_count, 0);
    CHECK_INT(doc.modifier_defs[3].skin_count, 0);
    dson_file_free(&doc);
}

TEST(modifier_parents_resolve)
{
    struct dson_file doc;
    if (morph_ok(MDOC("{'id':'Geo','parent':'#geometry'},"
                      "{'id':'Other','parent':'/data/T/Fig.dsf#Fig'},"
                      "{'id':'Encoded','parent':'/data/T/My%20Fig.dsf#Fig%20Root'},"
                      "{'id':'Relative','parent':'Sub/Fig.dsf#Fig'},"
                      "{'id':'Named','parent':'name:/data/T/Fig.dsf#Figure'},"
                      "{'id':'None','parent':''}"),
                 &doc) != 0)
        return;
    const struct dson_modifier_def *m = doc.modifier_defs;
    /* "#geometry" is this file, and need not be a node. */
    CHECK_STR(m[0].parent, "#geometry");
    CHECK_STR(m[0].parent_ref.path, MORPH_PATH);
    CHECK_STR(m[0].parent_ref.id, "geometry");
    CHECK(!m[0].parent_ref.by_name);
    CHECK_STR(m[1].parent_ref.path, "/data/T/Fig.dsf");
    CHECK_STR(m[1].parent_ref.key, "/data/t/fig.dsf");
    CHECK_STR(m[1].parent_ref.id, "Fig");
    CHECK_STR(m[2].parent_ref.path, "/data/T/My Fig.dsf");
    CHECK_STR(m[2].parent_ref.id, "Fig Root");
    CHECK_STR(m[3].parent_ref.path, "/data/T/Morphs/Sub/Fig.dsf");
    CHECK_STR(m[4].parent_ref.id, "Figure");
    CHECK(m[4].parent_ref.by_name);
    CHECK(m[5].parent == NULL); /* an empty parent is none */
    CHECK_STR(m[5].parent_ref.path, MORPH_PATH);
    CHECK(m[5].parent_ref.id == NULL);
    dson_file_free(&doc);
    CHECK_RESOLVE_ERROR(MDOC("{'id':'M','parent':'/data/T/Fig.dsf'}"), MORPH_PATH,
                        ERR_UNPROCESSABLE, "invalid-reference", "/modifier_library/0/parent");
    CHECK_RESOLVE_ERROR(MDOC("{'id':'M','parent':'/data/../Fig.dsf#Fig'}"), MORPH_PATH, ERR_INVALID,
                        "path-escape", "/modifier_library/0/parent");
}

TEST(modifier_library_errors)
{
    CHECK_PARSE_ERROR(MHEAD "'modifier_library':{}}", ERR_UNPROCESSABLE, "invalid-field-type",
                      "/modifier_library");
    CHECK_PARSE_ERROR(MDOC("{'id':'A'},7"), ERR_UNPROCESSABLE, "invalid-field-type",
                      "/modifier_library/1");
    CHECK_PARSE_ERROR(MDOC("{'id':'A'},{'parent':'#A'}"), ERR_UNPROCESSABLE, "modifier-missing-id",
                      "/modifier_library/1");
    CHECK_PARSE_ERROR(MDOC("{'id':''}"), ERR_UNPROCESSABLE, "modifier-missing-id",
                      "/modifier_library/0");
    CHECK_PARSE_ERROR(MDOC("{'id':'A'},{'id':'B'},{'id':'A'},{'id':'B'}"), ERR_UNPROCESSABLE,
                      "duplicate-modifier-id", "/modifier_library/2/id");
    CHECK_PARSE_ERROR(MDOC("{'id':'A','channel':[]}"), ERR_UNPROCESSABLE, "invalid-field-type",
                      "/modifier_library/0/channel");
    CHECK_PARSE_ERROR(MDOC("{'id':'A','channel':{'clamped':1}}"), ERR_UNPROCESSABLE,
                      "invalid-field-type", "/modifier_library/0/channel/clamped");
    CHECK_PARSE_ERROR(MDOC("{'id':'A','label':5}"), ERR_UNPROCESSABLE, "invalid-field-type",
                      "/modifier_library/0/label");
    CHECK_PARSE_ERROR(MDOC("{'id':'A','formulas':{}}"), ERR_UNPROCESSABLE, "invalid-field-type",
                      "/modifier_library/0/formulas");
    /* A modifier and a node may share an id: two namespaces. */
    struct dson_file doc;
    if (morph_ok(HEAD "'node_library':[{'id':'X'}],'modifier_library':[{'id':'X'}]}", &doc) == 0)
        dson_file_free(&doc);
}

TEST(modifier_library_counts_against_nodes_per_file)
{
    struct limits limits = LIMITS_DEFAULT;
    limits.nodes_per_file = 2;
    struct dson_file doc;
    struct err err;
    err_init(&err);
    CHECK_INT(parse_with(MDOC("{'id':'A'},{'id':'B'}"), &limits, &doc, &err), 0);
    dson_file_free(&doc);
    CHECK_INT(parse_with(MDOC("{'id':'A'},{'id':'B'},{'id':'C'}"), &limits, &doc, &err), -1);
    CHECK_STR(err.code, "too-many-nodes");
    CHECK_INT(err.kind, ERR_TOO_LARGE);
    CHECK_STR(err.field, "/modifier_library");
    dson_file_free(&doc);
    err_free(&err);
}

/* ---- formulas ---------------------------------------------------------------- */

#define PUSH_DIAL "{'op':'push','url':'Fig:#Dial?value'}"

TEST(formulas_of_nodes_then_modifiers)
{
    struct dson_file doc;
    if (morph_ok(MHEAD "'modifier_library':["
                       "{'id':'Dial','parent':'/data/T/Fig.dsf#Fig','formulas':["
                       " {'output':'hip:/data/T/Fig.dsf#hip?rotation/x','operations':[" PUSH_DIAL
                       ",{'op':'push','val':0.025},{'op':'mult'}]},"
                       " {'output':'Fig:#Other?value','stage':'mult','operations':[" PUSH_DIAL
                       "]}]},"
                       "{'id':'Other'}],"
                       "'node_library':[{'id':'a'},{'id':'twist','formulas':["
                       " {'output':'#twist?rotation/y','operations':["
                       "  {'op':'push','url':'bend:/data/T/Fig.dsf#bend?rotation/y'},"
                       "  {'op':'push','val':0.5},{'op':'mult'}]}]}]}",
                 &doc) != 0)
        return;
    CHECK_INT(doc.formula_count, 3);
    if (doc.formula_count == 3) {
        const struct dson_formula *twist = &doc.formulas[0], *hip = &doc.formulas[1],
                                  *gate = &doc.formulas[2];
        /* node_library first, whatever the order of the members. */
        CHECK_INT(twist->owner_kind, DSON_OWNER_NODE);
        CHECK_STR(twist->owner_id, "twist");
        CHECK_INT(twist->owner_index, 1);
        CHECK_INT(twist->index, 0);
        CHECK_STR(twist->output, "#twist?rotation/y");
        CHECK_STR(twist->formula.output.path, MORPH_PATH);
        CHECK_INT(twist->formula.output.slot, dson_slot(DSON_ROTATION, 1));
        CHECK_INT(twist->formula.input_count, 1);
        CHECK_STR(twist->formula.inputs[0].key, "/data/t/fig.dsf");
        CHECK(twist->object == NULL); /* parsed, the JSON is let go */

        CHECK_INT(hip->owner_kind, DSON_OWNER_MODIFIER);
        CHECK_STR(hip->owner_id, "Dial");
        CHECK_INT(hip->owner_index, 0);
        CHECK_STR(hip->output, "hip:/data/T/Fig.dsf#hip?rotation/x");
        CHECK_STR(hip->formula.output.key, "/data/t/fig.dsf");
        CHECK_STR(hip->formula.output.node, "hip");
        CHECK_INT(hip->formula.stage, FORMULA_STAGE_SUM);
        json_t *ops = json_loads(hip->operations, 0, NULL);
        CHECK_INT(json_array_size(ops), 3);
        CHECK_STR(json_string_value(json_object_get(json_array_get(ops, 2), "op")), "mult");
        CHECK_NEAR(json_number_value(json_object_get(json_array_get(ops, 1), "val")), 0.025, 0);
        json_decref(ops);

        CHECK_INT(gate->index, 1);
        CHECK_INT(gate->formula.stage, FORMULA_STAGE_MULT);
        CHECK_STR(gate->formula.output.asset, "Other");
    }
    CHECK_INT(doc.modifier_defs[0].formula_count, 2);
    CHECK_INT(doc.modifier_defs[1].formula_count, 0);
    /* The node keeps its formulas verbatim among its other members too. */
    CHECK(doc.nodes[1].extra != NULL && strstr(doc.nodes[1].extra, "\"formulas\"") != NULL);
    dson_file_free(&doc);
}

/* A modifier file whose one formula has `operations`, refused at resolve. */
#define BAD_FORMULA(operations)                                                                    \
    MDOC("{'id':'Dial'},{'id':'M','formulas':[{'output':'Fig:#Dial?value',"                        \
         "'operations':[" PUSH_DIAL "]},{'output':'Fig:#Dial?value','operations':[" operations     \
         "]}]}")
#define POINTER "/modifier_library/1/formulas/1"

TEST(bad_formulas_are_refused_with_their_pointer)
{
    CHECK_RESOLVE_ERROR(BAD_FORMULA(PUSH_DIAL ",{'op':'pow'}"), MORPH_PATH, ERR_UNPROCESSABLE,
                        "unknown-formula-operation", POINTER "/operations/1");
    CHECK_RESOLVE_ERROR(BAD_FORMULA("{'op':'push'}"), MORPH_PATH, ERR_UNPROCESSABLE,
                        "invalid-formula-push", POINTER "/operations/0");
    CHECK_RESOLVE_ERROR(BAD_FORMULA("{'op':'push','val':2},{'op':'mult'}"), MORPH_PATH,
                        ERR_UNPROCESSABLE, "formula-stack-underflow", POINTER "/operations/1");
    CHECK_RESOLVE_ERROR(BAD_FORMULA(PUSH_DIAL ",{'op':'push','val':2}"), MORPH_PATH,
                        ERR_UNPROCESSABLE, "formula-stack-result", POINTER "/operations");
    CHECK_RESOLVE_ERROR(BAD_FORMULA(PUSH_DIAL ",{'op':'push','val':[0,0]},{'op':'push','val':2},"
                                              "{'op':'spline_linear'}"),
                        MORPH_PATH, ERR_UNPROCESSABLE, "invalid-formula-spline",
                        POINTER "/operations/3");
    CHECK_RESOLVE_ERROR(BAD_FORMULA("{'op':'push','url':'Fig:Dial?value'}"), MORPH_PATH,
                        ERR_UNPROCESSABLE, "invalid-formula-url", POINTER "/operations/0");
    CHECK_RESOLVE_ERROR(
        MDOC("{'id':'M','formulas':[{'output':'no asset','operations':[" PUSH_DIAL "]}]}"),
        MORPH_PATH, ERR_UNPROCESSABLE, "invalid-formula-url",
        "/modifier_library/0/formulas/0/output");
    CHECK_RESOLVE_ERROR(MDOC("{'id':'M','formulas':[7]}"), MORPH_PATH, ERR_UNPROCESSABLE,
                        "invalid-formula", "/modifier_library/0/formulas/0");
    CHECK_RESOLVE_ERROR(HEAD "'node_library':[{'id':'a'},{'id':'b','formulas':[{'output':"
                             "'#b?rotation/x','operations':[{'op':'neg'}]}]}]}",
                        "/data/T/Fig.dsf", ERR_UNPROCESSABLE, "formula-stack-underflow",
                        "/node_library/1/formulas/0/operations/0");
    CHECK_PARSE_ERROR(HEAD "'node_library':[{'id':'a','formulas':'none'}]}", ERR_UNPROCESSABLE,
                      "invalid-field-type", "/node_library/0/formulas");
}

TEST(formulas_per_file_limit)
{
    struct limits limits = LIMITS_DEFAULT;
    limits.formulas_per_file = 3;
    const char *formula = "{'output':'#a?rotation/x','operations':[{'op':'push','val':1}]}";
    char text[2048];
    struct dson_file doc;
    struct err err;
    err_init(&err);
    /* Three in all, nodes and modifiers together: within the limit. */
    snprintf(text, sizeof text,
             HEAD "'node_library':[{'id':'a','formulas':[%s,%s]}],"
                  "'modifier_library':[{'id':'m','formulas':[%s]}]}",
             formula, formula, formula);
    CHECK_INT(parse_with(text, &limits, &doc, &err), 0);
    CHECK_INT(doc.formula_count, 3);
    dson_file_free(&doc);
    /* A fourth, in the modifiers, goes past it there. */
    snprintf(text, sizeof text,
             HEAD "'node_library':[{'id':'a','formulas':[%s,%s]}],"
                  "'modifier_library':[{'id':'m'},{'id':'n','formulas':[%s,%s]}]}",
             formula, formula, formula, formula);
    CHECK_INT(parse_with(text, &limits, &doc, &err), -1);
    CHECK_INT(err.kind, ERR_TOO_LARGE);
    CHECK_STR(err.code, "too-many-formulas");
    CHECK_STR(err.field, "/modifier_library/1/formulas");
    dson_file_free(&doc);
    err_clear(&err);
    limits.formulas_per_file = 1;
    snprintf(text, sizeof text, HEAD "'node_library':[{'id':'a','formulas':[%s,%s]}]}", formula,
             formula);
    CHECK_INT(parse_with(text, &limits, &doc, &err), -1);
    CHECK_STR(err.code, "too-many-formulas");
    CHECK_STR(err.field, "/node_library/0/formulas");
    dson_file_free(&doc);
    err_free(&err);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "dson");
}
