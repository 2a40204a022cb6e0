/*
 * test_cache: what core/cache.h stores and reads of modifiers and formulas
 * (schema 5), through the core API on a temporary cache: reads by file, by
 * parent key, by output key and by owner; replacement and deletion; files
 * stored by an older dsond read again; the write listener's keys; the write
 * check (run inside each write until one commits); read snapshots while
 * another connection commits; channel packs of either version.
 */
#include "cache.h"
#include "catalog.h"
#include "fixture.h"
#include "harness.h"
#include "ingest.h"

#include <math.h>
#include <sqlite3.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define FIG_PATH   "/data/T/Fig.dsf"
#define FIG_KEY    "/data/t/fig.dsf"
#define MORPH_PATH "/data/T/Morphs/B Morph.dsf"
#define MORPH_KEY  "/data/t/morphs/b morph.dsf"
#define OTHER_KEY  "/data/t/other.dsf"

static const char figure[] =
    "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"/data/T/Fig.dsf\"},"
    "\"node_library\":[{\"id\":\"Fig\",\"type\":\"figure\"},"
    "{\"id\":\"hip\",\"type\":\"bone\",\"parent\":\"#Fig\"},"
    "{\"id\":\"twist\",\"type\":\"bone\",\"parent\":\"#hip\",\"formulas\":["
    " {\"output\":\"twist:#twist?rotation/y\",\"operations\":["
    "  {\"op\":\"push\",\"url\":\"hip:#hip?rotation/y\"},{\"op\":\"push\",\"val\":0.5},"
    "  {\"op\":\"mult\"}]}]}]}";

/* A morph file: a dial driving the figure's hip, a corrective reading the
 * hip, a bool gate and an alias into a third file. */
static const char morph[] =
    "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"/data/T/Morphs/B Morph.dsf\"},"
    "\"modifier_library\":["
    "{\"id\":\"Dial\",\"label\":\"A Dial\",\"parent\":\"/data/T/Fig.dsf#Fig\","
    " \"channel\":{\"id\":\"value\",\"type\":\"float\",\"value\":0,\"min\":-1,\"max\":1,"
    "  \"clamped\":true},\"region\":\"Legs\",\"group\":\"/Shapes\","
    " \"morph\":{\"deltas\":{\"count\":2,\"values\":[[0,1,2,3],[1,1,2,3]]}},"
    " \"formulas\":[{\"output\":\"hip:/data/T/Fig.dsf#hip?rotation/x\",\"operations\":["
    "  {\"op\":\"push\",\"url\":\"Fig:#Dial?value\"},{\"op\":\"push\",\"val\":30},"
    "  {\"op\":\"mult\"}]}]},"
    "{\"id\":\"Corrective\",\"parent\":\"#geometry\",\"formulas\":["
    " {\"output\":\"Fig:#Corrective?value\",\"operations\":["
    "  {\"op\":\"push\",\"url\":\"hip:/data/T/Fig.dsf#hip?rotation/x\"},"
    "  {\"op\":\"push\",\"val\":[0,0]},{\"op\":\"push\",\"val\":[90,1]},"
    "  {\"op\":\"push\",\"val\":2},"
    "  {\"op\":\"spline_linear\"}]},"
    " {\"output\":\"Fig:#Corrective?value\",\"stage\":\"mult\",\"operations\":["
    "  {\"op\":\"push\",\"url\":\"Fig:#Gate?value\"}]}]},"
    "{\"id\":\"Gate\",\"channel\":{\"id\":\"value\",\"type\":\"bool\",\"value\":true}},"
    "{\"id\":\"Alias\",\"parent\":\"/data/T/Fig.dsf#Fig\",\"channel\":{\"id\":\"value\","
    " \"type\":\"alias\",\"target_channel\":\"thing:/data/T/Other.dsf#thing?rotation/z\"}}]}";

/* A second morph file for the same figure, earlier by path. */
static const char morph_a[] =
    "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"/data/T/Morphs/A Morph.dsf\"},"
    "\"modifier_library\":[{\"id\":\"First\",\"parent\":\"/data/T/Fig.dsf#hip\","
    " \"formulas\":[{\"output\":\"hip:/data/T/Fig.dsf#hip?rotation/z\",\"operations\":["
    "  {\"op\":\"push\",\"url\":\"Fig:#First?value\"}]}]}]}";

static int ingest_as(struct fixture *f, struct cache *cache, const char *path, const char *text,
                     enum cache_store_status *status)
{
    struct err err;
    json_t *answer = NULL;
    enum cache_store_status ignored;
    err_init(&err);
    int rc = ingest_upload(cache, &f->limits, path, (const unsigned char *)text, strlen(text),
                           &answer, status != NULL ? status : &ignored, &err);
    CHECK_MSG(rc == 0, "ingest %s: %s %s (%s)", path, err.code, err.detail, err.field);
    json_decref(answer);
    err_free(&err);
    return rc;
}

static struct cache_file get_file(struct cache *cache, const char *key)
{
    struct cache_file file = {0};
    struct err err;
    err_init(&err);
    CHECK_MSG(cache_get_file(cache, key, &file, &err) == 0, "%s: %s", key, err.detail);
    err_free(&err);
    return file;
}

TEST(modifiers_are_stored_and_read_back)
{
    struct fixture f;
    struct err err;
    err_init(&err);
    fixture_open(&f);
    if (ingest_as(&f, f.cache, FIG_PATH, figure, NULL) != 0 ||
        ingest_as(&f, f.cache, MORPH_PATH, morph, NULL) != 0)
        goto out;
    struct cache_file file = get_file(f.cache, MORPH_KEY);
    CHECK_INT(file.modifier_count, 4);
    CHECK_INT(file.formula_count, 3);
    CHECK_INT(file.node_count, 0);
    CHECK(!file.stale);
    struct cache_file fig = get_file(f.cache, FIG_KEY);
    CHECK_INT(fig.modifier_count, 0);
    CHECK_INT(fig.formula_count, 1);
    cache_file_free(&fig);

    struct cache_modifier m;
    CHECK_INT(cache_get_modifier(f.cache, file.file_id, "Dial", &m, &err), 0);
    CHECK_INT(m.file_id, file.file_id);
    CHECK_STR(m.path, MORPH_PATH);
    CHECK_STR(m.id, "Dial");
    CHECK_STR(m.name, "Dial");
    CHECK_STR(m.label, "A Dial");
    CHECK_STR(m.parent, "/data/T/Fig.dsf#Fig");
    CHECK_STR(m.parent_path, FIG_PATH);
    CHECK_STR(m.parent_key, FIG_KEY);
    CHECK_STR(m.parent_id, "Fig");
    CHECK(!m.parent_by_name);
    CHECK_STR(m.channel_id, "value");
    CHECK_STR(m.type, "float");
    CHECK(m.has_value && !m.has_current_value && m.has_min && m.has_max);
    CHECK_NEAR(m.min, -1, 0);
    CHECK_NEAR(m.max, 1, 0);
    CHECK(m.clamped && !m.locked);
    CHECK(m.target_channel == NULL && m.target.path == NULL && m.target.key == NULL);
    CHECK_INT(m.target.slot, FORMULA_PROPERTY_OTHER);
    CHECK_STR(m.region, "Legs");
    CHECK_STR(m.group, "/Shapes");
    CHECK_INT(m.delta_count, 2);
    CHECK_INT(m.skin_count, 0);
    CHECK_INT(m.formula_count, 1);
    CHECK_INT(m.ordinal, 0);
    cache_modifier_free(&m);

    CHECK_INT(cache_get_modifier(f.cache, file.file_id, "Corrective", &m, &err), 0);
    CHECK(m.parent_path != NULL && strcmp(m.parent_path, MORPH_PATH) == 0); /* "#geometry" */
    CHECK_STR(m.parent_id, "geometry");
    CHECK(m.channel_id == NULL);
    CHECK_STR(m.type, "float");
    cache_modifier_free(&m);

    CHECK_INT(cache_get_modifier(f.cache, file.file_id, "Gate", &m, &err), 0);
    CHECK_STR(m.type, "bool");
    CHECK_NEAR(m.value, 1, 0);
    CHECK(m.parent == NULL && m.parent_id == NULL);
    CHECK_STR(m.parent_key, MORPH_KEY);
    cache_modifier_free(&m);

    CHECK_INT(cache_get_modifier(f.cache, file.file_id, "Alias", &m, &err), 0);
    CHECK_STR(m.type, "alias");
    CHECK_STR(m.target_channel, "thing:/data/T/Other.dsf#thing?rotation/z");
    CHECK_STR(m.target.node, "thing");
    CHECK_STR(m.target.path, "/data/T/Other.dsf");
    CHECK_STR(m.target.key, OTHER_KEY);
    CHECK_STR(m.target.asset, "thing");
    CHECK_INT(m.target.slot, dson_slot(DSON_ROTATION, 2));
    cache_modifier_free(&m);

    CHECK_INT(cache_get_modifier(f.cache, file.file_id, "dial", &m, &err), -1);
    CHECK_INT(err.kind, ERR_NOT_FOUND);
    CHECK_STR(err.code, "modifier-not-found");
    err_clear(&err);

    /* Pages in file order, as the nodes are listed. */
    struct cache_modifier *list = NULL;
    size_t count = 0;
    CHECK_INT(cache_list_modifiers(f.cache, file.file_id, -1, 3, &list, &count, &err), 0);
    CHECK_INT(count, 3);
    if (count == 3) {
        CHECK_STR(list[0].id, "Dial");
        CHECK_STR(list[2].id, "Gate");
    }
    cache_modifier_array_free(list, count);
    CHECK_INT(cache_list_modifiers(f.cache, file.file_id, 2, 3, &list, &count, &err), 0);
    CHECK_INT(count, 1);
    if (count == 1)
        CHECK_STR(list[0].id, "Alias");
    cache_modifier_array_free(list, count);
    cache_file_free(&file);
out:
    err_free(&err);
    fixture_close(&f);
}

TEST(modifiers_by_parent_and_formulas_by_output)
{
    struct fixture f;
    struct err err;
    err_init(&err);
    fixture_open(&f);
    if (ingest_as(&f, f.cache, FIG_PATH, figure, NULL) != 0 ||
        ingest_as(&f, f.cache, MORPH_PATH, morph, NULL) != 0 ||
        ingest_as(&f, f.cache, "/data/T/Morphs/A Morph.dsf", morph_a, NULL) != 0)
        goto out;

    /* By the parent's file, whichever node or id: file path, then file order. */
    struct cache_modifier *mods = NULL;
    size_t count = 0;
    CHECK_INT(cache_modifiers_by_parent_key(f.cache, FIG_KEY, &mods, &count, &err), 0);
    CHECK_INT(count, 3);
    if (count == 3) {
        CHECK_STR(mods[0].id, "First");
        CHECK_STR(mods[0].parent_id, "hip");
        CHECK_STR(mods[1].id, "Dial");
        CHECK_STR(mods[2].id, "Alias");
    }
    cache_modifier_array_free(mods, count);
    CHECK_INT(cache_modifiers_by_parent_key(f.cache, MORPH_KEY, &mods, &count, &err), 0);
    CHECK_INT(count, 2); /* "#geometry" and no parent: the file itself */
    cache_modifier_array_free(mods, count);
    CHECK_INT(cache_modifiers_by_parent_key(f.cache, "/nothing.dsf", &mods, &count, &err), 0);
    CHECK_INT(count, 0);
    cache_modifier_array_free(mods, count);

    /* Every formula that drives the figure's file, decoded. */
    struct cache_formula *formulas = NULL;
    CHECK_INT(cache_formulas_by_output_key(f.cache, FIG_KEY, &formulas, &count, &err), 0);
    CHECK_INT(count, 3);
    if (count == 3) {
        CHECK_STR(formulas[0].path, FIG_PATH); /* "/data/t/fig.dsf" sorts first */
        CHECK_STR(formulas[0].owner_kind, "node");
        CHECK_STR(formulas[0].owner_id, "twist");
        /* A rig needs the program, not the text it was written as. */
        CHECK(formulas[0].output_text == NULL && formulas[0].operations == NULL);
        CHECK_STR(formulas[0].formula.output.asset, "twist");
        CHECK_STR(formulas[1].path, "/data/T/Morphs/A Morph.dsf");
        CHECK_STR(formulas[2].owner_id, "Dial");
        CHECK_STR(formulas[2].owner_kind, "modifier");
        CHECK_INT(formulas[2].ordinal, 0);
        const struct formula *dial = &formulas[2].formula;
        CHECK_STR(dial->output.asset, "hip");
        CHECK_INT(dial->output.slot, dson_slot(DSON_ROTATION, 0));
        CHECK_INT(dial->input_count, 1);
        CHECK_STR(dial->inputs[0].key, MORPH_KEY);
        CHECK_STR(dial->inputs[0].asset, "Dial");
        CHECK_INT(dial->op_count, 3);
        double inputs[1] = {0.5}, result = 0;
        CHECK_INT(formula_evaluate(dial->ops, dial->op_count, inputs, &result), 0);
        CHECK_NEAR(result, 15, 1e-12);
    }
    cache_formula_array_free(formulas, count);

    /* A modifier's own formulas, in order. */
    struct cache_file file = get_file(f.cache, MORPH_KEY);
    CHECK_INT(cache_formulas_of_owner(f.cache, file.file_id, "modifier", "Corrective", &formulas,
                                      &count, &err),
              0);
    CHECK_INT(count, 2);
    if (count == 2) {
        CHECK_INT(formulas[0].ordinal, 1);
        CHECK_INT(formulas[0].formula.stage, FORMULA_STAGE_SUM);
        CHECK_INT(formulas[0].formula.op_count, 2); /* the knots folded into the spline */
        CHECK_INT(formulas[1].formula.stage, FORMULA_STAGE_MULT);
    }
    cache_formula_array_free(formulas, count);
    CHECK_INT(cache_formulas_of_owner(f.cache, file.file_id, "node", "Corrective", &formulas,
                                      &count, &err),
              0);
    CHECK_INT(count, 0);
    cache_formula_array_free(formulas, count);
    cache_file_free(&file);
out:
    err_free(&err);
    fixture_close(&f);
}

TEST(replace_and_delete_take_modifiers_and_formulas_along)
{
    struct fixture f;
    struct err err;
    err_init(&err);
    fixture_open(&f);
    const char *smaller =
        "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"modifier_library\":["
        "{\"id\":\"Gate\",\"channel\":{\"id\":\"value\",\"type\":\"bool\",\"value\":false}}]}";
    enum cache_store_status status;
    if (ingest_as(&f, f.cache, MORPH_PATH, morph, NULL) != 0 ||
        ingest_as(&f, f.cache, MORPH_PATH, smaller, &status) != 0)
        goto out;
    CHECK_INT(status, CACHE_REPLACED);
    struct cache_file file = get_file(f.cache, MORPH_KEY);
    CHECK_INT(file.modifier_count, 1);
    CHECK_INT(file.formula_count, 0);
    struct cache_modifier *mods = NULL;
    struct cache_formula *formulas = NULL;
    size_t count = 0;
    CHECK_INT(cache_list_modifiers(f.cache, file.file_id, -1, 100, &mods, &count, &err), 0);
    CHECK_INT(count, 1);
    if (count == 1)
        CHECK_NEAR(mods[0].value, 0, 0);
    cache_modifier_array_free(mods, count);
    CHECK_INT(cache_formulas_by_output_key(f.cache, FIG_KEY, &formulas, &count, &err), 0);
    CHECK_INT(count, 0);
    cache_formula_array_free(formulas, count);

    if (ingest_as(&f, f.cache, MORPH_PATH, morph, NULL) != 0)
        goto out;
    CHECK_INT(cache_delete_file(f.cache, MORPH_KEY, NULL, &err), 0);
    CHECK_INT(cache_list_modifiers(f.cache, file.file_id, -1, 100, &mods, &count, &err), 0);
    CHECK_INT(count, 0);
    cache_modifier_array_free(mods, count);
    CHECK_INT(cache_modifiers_by_parent_key(f.cache, FIG_KEY, &mods, &count, &err), 0);
    CHECK_INT(count, 0);
    cache_modifier_array_free(mods, count);
    CHECK_INT(cache_formulas_by_output_key(f.cache, FIG_KEY, &formulas, &count, &err), 0);
    CHECK_INT(count, 0);
    cache_formula_array_free(formulas, count);
    cache_file_free(&file);
out:
    err_free(&err);
    fixture_close(&f);
}

TEST(modifier_instances_of_a_scene)
{
    struct fixture f;
    struct err err;
    err_init(&err);
    fixture_open(&f);
    const char *scene =
        "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"scene\":{\"modifiers\":["
        "{\"id\":\"Dial-1\",\"url\":\"/data/T/Morphs/B%20Morph.dsf#Dial\",\"parent\":\"#Fig\","
        " \"channel\":{\"id\":\"value\",\"current_value\":0.25}},"
        "{\"id\":\"Bare\"}]}}";
    if (ingest_as(&f, f.cache, "/Scenes/S.duf", scene, NULL) != 0)
        goto out;
    struct cache_file file = get_file(f.cache, "/scenes/s.duf");
    struct dson_modifier *instances = NULL;
    size_t count = 0;
    CHECK_INT(cache_get_modifier_instances(f.cache, file.file_id, &instances, &count, &err), 0);
    CHECK_INT(count, 2);
    if (count == 2) {
        CHECK_STR(instances[0].id, "Dial-1");
        CHECK_STR(instances[0].url, "/data/T/Morphs/B%20Morph.dsf#Dial");
        CHECK_STR(instances[0].parent, "#Fig");
        CHECK(instances[0].has_value);
        CHECK_NEAR(instances[0].value, 0.25, 0);
        CHECK(instances[0].raw != NULL && strstr(instances[0].raw, "Dial-1") != NULL);
        CHECK_STR(instances[1].id, "Bare");
        CHECK(instances[1].url == NULL && !instances[1].has_value);
    }
    cache_modifier_instance_array_free(instances, count);
    cache_file_free(&file);
out:
    err_free(&err);
    fixture_close(&f);
}

/* Runs `sql` on the fixture's database through a connection of its own. */
static void run_sql(const struct fixture *f, const char *sql, char *first_value, size_t size)
{
    char path[128];
    sqlite3 *db = NULL;
    sqlite3_stmt *st = NULL;
    snprintf(path, sizeof path, "%s", f->db);
    CHECK_INT(sqlite3_open(path, &db), SQLITE_OK);
    sqlite3_busy_timeout(db, 5000);
    CHECK_MSG(sqlite3_prepare_v2(db, sql, -1, &st, NULL) == SQLITE_OK, "%s: %s", sql,
              sqlite3_errmsg(db));
    int rc = sqlite3_step(st);
    CHECK_MSG(rc == SQLITE_ROW || rc == SQLITE_DONE, "%s: %s", sql, sqlite3_errmsg(db));
    if (first_value != NULL)
        snprintf(first_value, size, "%s",
                 rc == SQLITE_ROW && sqlite3_column_text(st, 0) != NULL
                     ? (const char *)sqlite3_column_text(st, 0)
                     : "");
    sqlite3_finalize(st);
    sqlite3_close(db);
}

/* Sets node `node_id`'s channel pack to `len` bytes (NULL: none), as an
 * older dsond, or another pack version, left it. */
static void set_pack(const struct fixture *f, const char *node_id, const void *pack, size_t len)
{
    char path[128];
    sqlite3 *db = NULL;
    sqlite3_stmt *st = NULL;
    snprintf(path, sizeof path, "%s/db.sqlite", f->dir);
    CHECK_INT(sqlite3_open(path, &db), SQLITE_OK);
    sqlite3_busy_timeout(db, 5000);
    CHECK_INT(sqlite3_prepare_v2(db, "UPDATE nodes SET channel_pack = ?1 WHERE node_id = ?2", -1,
                                 &st, NULL),
              SQLITE_OK);
    if (pack != NULL)
        sqlite3_bind_blob(st, 1, pack, (int)len, SQLITE_TRANSIENT);
    sqlite3_bind_text(st, 2, node_id, -1, SQLITE_STATIC);
    CHECK_INT(sqlite3_step(st), SQLITE_DONE);
    CHECK_INT(sqlite3_changes(db), 1);
    sqlite3_finalize(st);
    sqlite3_close(db);
}

/* Makes `node_id`'s row one that a dsond before schema 9 wrote: its
 * channels as rows of the channels table (values and texts), none in the
 * row, as cache.c stored them then. */
static void set_channel_rows(const struct fixture *f, const char *node_id,
                             const struct dson_node *node)
{
    char path[128];
    sqlite3 *db = NULL;
    sqlite3_stmt *st = NULL;
    snprintf(path, sizeof path, "%s/db.sqlite", f->dir);
    CHECK_INT(sqlite3_open(path, &db), SQLITE_OK);
    sqlite3_busy_timeout(db, 5000);
    CHECK_INT(sqlite3_prepare_v2(db,
                                 "INSERT INTO channels (file_id, node_id, property, axis, value, "
                                 "current_value, min, max, clamped, locked, raw) SELECT file_id, "
                                 "?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, '{}' FROM nodes "
                                 "WHERE node_id = ?1",
                                 -1, &st, NULL),
              SQLITE_OK);
    for (int slot = 0; slot < DSON_SLOT_COUNT; slot++) {
        const struct dson_channel *c = &node->channels[slot];
        if (!c->present)
            continue;
        sqlite3_reset(st);
        sqlite3_clear_bindings(st);
        sqlite3_bind_text(st, 1, node_id, -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 2, dson_property_name(dson_slot_property(slot)), -1, SQLITE_STATIC);
        sqlite3_bind_text(st, 3, dson_slot_axis_name(slot), -1, SQLITE_STATIC);
        if (c->has_value)
            sqlite3_bind_double(st, 4, c->value);
        if (c->has_current_value)
            sqlite3_bind_double(st, 5, c->current_value);
        if (c->has_min)
            sqlite3_bind_double(st, 6, c->min);
        if (c->has_max)
            sqlite3_bind_double(st, 7, c->max);
        sqlite3_bind_int(st, 8, c->clamped);
        sqlite3_bind_int(st, 9, c->locked);
        CHECK_INT(sqlite3_step(st), SQLITE_DONE);
    }
    sqlite3_finalize(st);
    CHECK_INT(sqlite3_exec(db, "UPDATE nodes SET channel_texts = NULL", NULL, NULL, NULL),
              SQLITE_OK);
    sqlite3_close(db);
}

/* `bits`: the doubles bit for bit (a pack keeps -0); else as numbers (the
 * channels table is SQLite's REAL, which stores -0 as 0). */
static bool same_value(double x, double y, bool bits)
{
    return bits ? memcmp(&x, &y, sizeof x) == 0 : x == y;
}

static bool same_channels(const struct dson_node *a, const struct dson_node *b, bool bits)
{
    for (int s = 0; s < DSON_SLOT_COUNT; s++) {
        const struct dson_channel *x = &a->channels[s], *y = &b->channels[s];
        if (x->present != y->present || x->has_value != y->has_value ||
            x->has_current_value != y->has_current_value || x->has_min != y->has_min ||
            x->has_max != y->has_max || x->clamped != y->clamped || x->locked != y->locked ||
            !same_value(x->value, y->value, bits) ||
            !same_value(x->current_value, y->current_value, bits) ||
            !same_value(x->min, y->min, bits) || !same_value(x->max, y->max, bits))
            return false;
    }
    return true;
}

/* A node's channels read the same from the pack this dsond writes (only
 * the channels that are not all zeros), from the full pack of every slot
 * that older versions wrote, and from the channels table when the pack is
 * missing or not one of those. */
TEST(channel_packs_of_either_version_read_the_same)
{
    struct fixture f;
    struct err err;
    struct dson_node written, read;
    struct cache_file file = {0};
    err_init(&err);
    fixture_open(&f);
    memset(&written, 0, sizeof written);
    memset(&read, 0, sizeof read);
    static const char doc[] =
        "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"/data/T/Packs.dsf\"},"
        "\"node_library\":[{\"id\":\"b\",\"type\":\"bone\","
        "\"translation\":[{\"id\":\"x\",\"value\":-0.0},{\"id\":\"y\",\"value\":2.5,"
        "\"current_value\":3,\"min\":-10,\"max\":10,\"clamped\":true}],"
        "\"rotation\":[{\"id\":\"z\",\"value\":0,\"locked\":true}],"
        "\"scale\":[{\"id\":\"x\",\"value\":1.25}]}]}";
    if (fixture_ingest_text(&f, "/data/T/Packs.dsf", doc) != 0 ||
        cache_get_file(f.cache, "/data/t/packs.dsf", &file, &err) != 0 ||
        cache_get_node_values(f.cache, file.file_id, "b", &written, &err) != 0) {
        CHECK_MSG(false, "setup: %s %s", err.code, err.detail);
        goto out;
    }
    CHECK(written.channels[dson_slot(DSON_TRANSLATION, 1)].clamped);
    CHECK(written.channels[dson_slot(DSON_ROTATION, 2)].locked);
    CHECK(signbit(written.channels[dson_slot(DSON_TRANSLATION, 0)].value));
    /* The full pack: a version byte 1, then per slot flags and four doubles. */
    unsigned char full[1 + DSON_SLOT_COUNT * (1 + 4 * sizeof(double))], *at = full;
    *at++ = 1;
    for (int s = 0; s < DSON_SLOT_COUNT; s++) {
        const struct dson_channel *c = &written.channels[s];
        *at++ =
            (unsigned char)((c->present ? 1 : 0) | (c->has_value ? 2 : 0) |
                            (c->has_current_value ? 4 : 0) | (c->has_min ? 8 : 0) |
                            (c->has_max ? 16 : 0) | (c->clamped ? 32 : 0) | (c->locked ? 64 : 0));
        double values[4] = {c->value, c->current_value, c->min, c->max};
        memcpy(at, values, sizeof values);
        at += sizeof values;
    }
    /* The row as schema 8 left it, so that the channels table is there to
     * fall back on (this dsond writes no channel rows). */
    set_channel_rows(&f, "b", &written);
    static const unsigned char unknown[] = {9, 1, 2, 3};
    const struct {
        const char *what;
        const void *pack;
        size_t len;
    } packs[] = {{"the full pack", full, sizeof full},
                 {"no pack", NULL, 0},
                 {"a pack of an unknown version", unknown, sizeof unknown}};
    for (size_t i = 0; i < sizeof packs / sizeof packs[0]; i++) {
        set_pack(&f, "b", packs[i].pack, packs[i].len);
        dson_node_free(&read);
        CHECK_MSG(cache_get_node_values(f.cache, file.file_id, "b", &read, &err) == 0, "%s: %s",
                  packs[i].what, err.detail);
        CHECK_MSG(same_channels(&written, &read, packs[i].pack == full), "%s: other channels",
                  packs[i].what);
    }
out:
    dson_node_free(&written);
    dson_node_free(&read);
    cache_file_free(&file);
    err_free(&err);
    fixture_close(&f);
}

TEST(files_stored_by_an_older_dsond_are_stored_again)
{
    struct fixture f;
    struct err err;
    json_t *answer = NULL;
    err_init(&err);
    fixture_open(&f);
    enum cache_store_status status;
    if (ingest_as(&f, f.cache, MORPH_PATH, morph, NULL) != 0)
        goto out;
    /* What migration 5 leaves of a file stored before it. */
    run_sql(&f, "UPDATE files SET stale = 1, modifier_count = 0, formula_count = 0", NULL, 0);
    run_sql(&f, "DELETE FROM modifiers", NULL, 0);
    struct cache_file file = get_file(f.cache, MORPH_KEY);
    CHECK(file.stale);
    cache_file_free(&file);
    CHECK_INT(ingest_check_unchanged(f.cache, &f.limits, MORPH_PATH, NULL,
                                     (const unsigned char *)morph, strlen(morph), &answer, &err),
              0);
    if (ingest_as(&f, f.cache, MORPH_PATH, morph, &status) != 0)
        goto out;
    CHECK_INT(status, CACHE_REPLACED);
    file = get_file(f.cache, MORPH_KEY);
    CHECK(!file.stale);
    CHECK_INT(file.modifier_count, 4);
    CHECK_INT(file.generation, 2);
    cache_file_free(&file);
    if (ingest_as(&f, f.cache, MORPH_PATH, morph, &status) != 0)
        goto out;
    CHECK_INT(status, CACHE_UNCHANGED);
out:
    json_decref(answer);
    err_free(&err);
    fixture_close(&f);
}

/* Nodes stored before schema 9 keep their channels as written in the
 * channels table, one row each (and before schema 4 their values too):
 * a node read back answers the same from there as from its own row. */
TEST(channels_stored_by_an_older_dsond_are_read_from_the_channels_table)
{
    static const char doc[] =
        "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"/data/T/Old.dsf\"},"
        "\"node_library\":[{\"id\":\"Old\",\"type\":\"figure\"},"
        "{\"id\":\"hip\",\"type\":\"bone\",\"parent\":\"#Old\",\"rotation\":["
        "{\"id\":\"x\",\"value\":5.5,\"label\":\"Bend\"},{\"id\":\"z\",\"min\":-9}],"
        "\"general_scale\":{\"id\":\"general_scale\",\"value\":1.25}}]}";
    struct fixture f;
    struct err err;
    json_t *now = NULL, *old = NULL, *older = NULL;
    err_init(&err);
    fixture_open(&f);
    if (ingest_as(&f, f.cache, "/data/T/Old.dsf", doc, NULL) != 0)
        goto out;
    CHECK_INT(catalog_node(f.cache, "/data/T/Old.dsf#hip", &now, &err), 0);
    char count[32] = "";
    run_sql(&f, "SELECT count(*) FROM channels", count, sizeof count);
    CHECK_STR(count, "0");
    /* What schema 8 wrote: the texts as rows, none in the node row. */
    run_sql(&f,
            "INSERT INTO channels (file_id, node_id, property, axis, value, current_value, min, "
            "max, clamped, locked, raw) SELECT file_id, 'hip', 'rotation', 'x', 5.5, NULL, NULL, "
            "NULL, 0, 0, '{\"id\":\"x\",\"value\":5.5,\"label\":\"Bend\"}' FROM files",
            NULL, 0);
    run_sql(&f,
            "INSERT INTO channels (file_id, node_id, property, axis, value, current_value, min, "
            "max, clamped, locked, raw) SELECT file_id, 'hip', 'rotation', 'z', NULL, NULL, -9, "
            "NULL, 0, 0, '{\"id\":\"z\",\"min\":-9}' FROM files",
            NULL, 0);
    run_sql(&f,
            "INSERT INTO channels (file_id, node_id, property, axis, value, current_value, min, "
            "max, clamped, locked, raw) SELECT file_id, 'hip', 'general_scale', 'general', 1.25, "
            "NULL, NULL, NULL, 0, 0, '{\"id\":\"general_scale\",\"value\":1.25}' FROM files",
            NULL, 0);
    run_sql(&f, "UPDATE nodes SET channel_texts = NULL", NULL, 0);
    CHECK_INT(catalog_node(f.cache, "/data/T/Old.dsf#hip", &old, &err), 0);
    /* And what schema 3 wrote: no pack either. */
    run_sql(&f, "UPDATE nodes SET channel_pack = NULL", NULL, 0);
    CHECK_INT(catalog_node(f.cache, "/data/T/Old.dsf#hip", &older, &err), 0);
    json_t *channels = json_object_get(now, "channels");
    CHECK(json_is_object(channels) && json_object_size(channels) > 0);
    CHECK(json_real_value(json_object_get(
              json_object_get(json_object_get(channels, "rotation"), "x"), "value")) == 5.5);
    CHECK_STR(json_string_value(json_object_get(
                  json_object_get(json_object_get(channels, "rotation"), "x"), "label")),
              "Bend");
    CHECK(now != NULL && old != NULL && json_equal(now, old));
    CHECK(now != NULL && older != NULL && json_equal(now, older));
out:
    json_decref(now);
    json_decref(old);
    json_decref(older);
    err_free(&err);
    fixture_close(&f);
}

TEST(a_path_that_is_not_utf8_from_an_older_dsond_is_not_out_of_memory)
{
    /* Before ingest checked, PUT /v1/files/d/%ff.dsf stored "/d/\xff.dsf"; a
     * listing of such a cache cannot be built, and says why. */
    struct fixture f;
    struct err err;
    json_t *answer = NULL;
    err_init(&err);
    fixture_open(&f);
    if (ingest_as(&f, f.cache, FIG_PATH, figure, NULL) != 0)
        goto out;
    run_sql(&f, "UPDATE files SET path = CAST(X'2F642FFF2E647366' AS TEXT)", NULL, 0);
    CHECK_INT(catalog_files(f.cache, NULL, NULL, &answer, &err), -1);
    CHECK_INT(err.kind, ERR_INTERNAL);
    CHECK_STR(err.code, "cache-corrupt");
    CHECK_MSG(strstr(err.detail, "UTF-8") != NULL, "detail: %s", err.detail);
out:
    json_decref(answer);
    err_free(&err);
    fixture_close(&f);
}

/* ---- the write listener ------------------------------------------------------ */

struct notice {
    char path_key[128];
    char keys[512]; /* touched keys joined by '|' */
    size_t count;
};

struct notices {
    struct notice items[8];
    size_t count;
};

static void record_write(void *context, const char *path_key, const char *const *touched_keys,
                         size_t touched_count)
{
    struct notices *notices = context;
    if (notices->count == sizeof notices->items / sizeof notices->items[0])
        return;
    struct notice *n = &notices->items[notices->count++];
    snprintf(n->path_key, sizeof n->path_key, "%s", path_key);
    n->count = touched_count;
    n->keys[0] = '\0';
    for (size_t i = 0; i < touched_count; i++) {
        size_t used = strlen(n->keys);
        snprintf(n->keys + used, sizeof n->keys - used, "%s%s", i ? "|" : "", touched_keys[i]);
    }
}

TEST(write_listener_tells_the_keys_of_each_write)
{
    struct fixture f;
    struct notices notices = {0};
    struct err err;
    err_init(&err);
    fixture_open(&f);
    cache_set_write_listener(f.cache, record_write, &notices);
    enum cache_store_status status;

    /* A figure whose references are all its own: nothing else touched. */
    if (ingest_as(&f, f.cache, FIG_PATH, figure, NULL) != 0)
        goto out;
    CHECK_INT(notices.count, 1);
    CHECK_STR(notices.items[0].path_key, FIG_KEY);
    CHECK_INT(notices.items[0].count, 0);

    /* Modifier parents and formula outputs: each file once, sorted, the
     * morph's own key left out; what it only reads (formula inputs, the
     * alias target) joins nobody's rig. */
    if (ingest_as(&f, f.cache, MORPH_PATH, morph, NULL) != 0)
        goto out;
    CHECK_INT(notices.count, 2);
    CHECK_STR(notices.items[1].path_key, MORPH_KEY);
    CHECK_STR(notices.items[1].keys, FIG_KEY);
    CHECK_INT(notices.items[1].count, 1);

    /* The same bytes again change nothing: no notice. */
    if (ingest_as(&f, f.cache, MORPH_PATH, morph, &status) != 0)
        goto out;
    CHECK_INT(status, CACHE_UNCHANGED);
    CHECK_INT(notices.count, 2);

    /* A replacement: the keys of the new version only. */
    if (ingest_as(&f, f.cache, MORPH_PATH, morph_a, &status) != 0)
        goto out;
    CHECK_INT(status, CACHE_REPLACED);
    CHECK_INT(notices.count, 3);
    CHECK_STR(notices.items[2].path_key, MORPH_KEY);
    CHECK_STR(notices.items[2].keys, FIG_KEY);

    /* Node parents and sources in other files; not the scene's instance
     * definitions (a scene joins no figure's rig). */
    const char *scene = "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},"
                        "\"node_library\":[{\"id\":\"hat\",\"parent\":\"/data/T/Fig.dsf#hip\","
                        " \"source\":\"/data/T/Base%20Hat.dsf#hat\"}],"
                        "\"scene\":{\"nodes\":[{\"id\":\"Fig-1\",\"url\":\"/data/T/Fig.dsf#Fig\"},"
                        " {\"id\":\"Prop-1\",\"url\":\"/data/T/Props/Prop.dsf#prop\"},"
                        " {\"id\":\"Hat-1\",\"url\":\"#hat\"}]}}";
    if (ingest_as(&f, f.cache, "/Scenes/S.duf", scene, NULL) != 0)
        goto out;
    CHECK_INT(notices.count, 4);
    CHECK_STR(notices.items[3].path_key, "/scenes/s.duf");
    CHECK_STR(notices.items[3].keys, "/data/t/base hat.dsf|" FIG_KEY);

    /* A delete: the file's key, no touched keys. */
    CHECK_INT(cache_delete_file(f.cache, MORPH_KEY, NULL, &err), 0);
    CHECK_INT(notices.count, 5);
    CHECK_STR(notices.items[4].path_key, MORPH_KEY);
    CHECK_INT(notices.items[4].count, 0);

    /* A failed write tells nothing; with no listener nothing is told. */
    CHECK_INT(cache_delete_file(f.cache, MORPH_KEY, NULL, &err), -1);
    err_clear(&err);
    CHECK_INT(notices.count, 5);
    cache_set_write_listener(f.cache, NULL, NULL);
    if (ingest_as(&f, f.cache, MORPH_PATH, morph, NULL) != 0)
        goto out;
    CHECK_INT(notices.count, 5);
out:
    err_free(&err);
    fixture_close(&f);
}

/* ---- read snapshots ------------------------------------------------------- */

/* A write check that counts its calls and refuses while `refuse` is set. */
struct counted_check {
    int calls;
    bool refuse;
};

static int counted_check(void *context, struct cache *cache, struct err *err)
{
    struct counted_check *c = context;
    (void)cache;
    c->calls++;
    if (!c->refuse)
        return 0;
    return err_set(err, ERR_CONFLICT, "precondition-failed", "the test's check refuses");
}

TEST(a_write_check_runs_inside_each_write_until_one_commits)
{
    struct fixture f;
    fixture_open(&f);
    struct counted_check check = {0, true};
    struct err err;
    json_t *answer = NULL;
    enum cache_store_status status;
    err_init(&err);
    /* Refused: the store fails with the check's error, nothing is stored, the
     * check stays set (a retried write is checked again). */
    cache_set_write_check(f.cache, counted_check, &check);
    for (int i = 0; i < 2; i++) {
        CHECK_INT(ingest_upload(f.cache, &f.limits, FIG_PATH, (const unsigned char *)figure,
                                strlen(figure), &answer, &status, &err),
                  -1);
        CHECK_STR(err.code, "precondition-failed");
        err_clear(&err);
    }
    CHECK_INT(check.calls, 2);
    struct cache_file none = {0};
    CHECK_INT(cache_get_file(f.cache, FIG_KEY, &none, &err), -1);
    CHECK(err.kind == ERR_NOT_FOUND);
    err_clear(&err);
    /* Let through: one call, then cleared by the commit. */
    check.refuse = false;
    CHECK_INT(ingest_upload(f.cache, &f.limits, FIG_PATH, (const unsigned char *)figure,
                            strlen(figure), &answer, &status, &err),
              0);
    json_decref(answer);
    answer = NULL;
    CHECK_INT(check.calls, 3);
    check.refuse = true;
    ingest_as(&f, f.cache, MORPH_PATH, morph, NULL);
    CHECK_INT(check.calls, 3);
    /* A delete is checked the same way, and refused keeps the file. */
    cache_set_write_check(f.cache, counted_check, &check);
    CHECK_INT(ingest_delete(f.cache, FIG_PATH, &answer, &err), -1);
    CHECK_STR(err.code, "precondition-failed");
    err_clear(&err);
    CHECK_INT(check.calls, 4);
    struct cache_file kept = get_file(f.cache, FIG_KEY);
    CHECK(kept.file_id > 0);
    cache_file_free(&kept);
    /* Cleared by hand, the next write is not checked. */
    cache_set_write_check(f.cache, NULL, NULL);
    CHECK_INT(ingest_delete(f.cache, FIG_PATH, &answer, &err), 0);
    json_decref(answer);
    CHECK_INT(check.calls, 4);
    err_free(&err);
    fixture_close(&f);
}

TEST(read_transaction_sees_one_snapshot)
{
    struct fixture f;
    struct cache *writer = NULL;
    struct err err;
    char db[128], mode[32];
    long long files = 0, nodes = 0;
    err_init(&err);
    fixture_open(&f);
    snprintf(db, sizeof db, "%s", f.db);
    /* Readers do not hold the writer up only in WAL mode. */
    run_sql(&f, "PRAGMA journal_mode", mode, sizeof mode);
    CHECK_STR(mode, "wal");
    if (cache_open(db, &writer, &err) != 0 || ingest_as(&f, f.cache, FIG_PATH, figure, NULL) != 0)
        goto out;

    CHECK_INT(cache_read_begin(f.cache, &err), 0);
    CHECK_INT(cache_read_begin(f.cache, &err), -1); /* not nested */
    err_clear(&err);
    CHECK_INT(cache_totals(f.cache, &files, &nodes, &err), 0);
    CHECK_INT(files, 1);
    /* Another connection commits a file and replaces the figure meanwhile. */
    if (ingest_as(&f, writer, MORPH_PATH, morph, NULL) != 0 ||
        ingest_as(&f, writer, FIG_PATH, morph_a, NULL) != 0)
        goto end;
    CHECK_INT(cache_totals(f.cache, &files, &nodes, &err), 0);
    CHECK_INT(files, 1);
    CHECK_INT(nodes, 3);
    struct cache_file file = {0};
    CHECK_INT(cache_get_file(f.cache, MORPH_KEY, &file, &err), -1);
    CHECK_STR(err.code, "file-not-found");
    err_clear(&err);
    file = get_file(f.cache, FIG_KEY);
    CHECK_INT(file.generation, 1);
    CHECK_INT(file.node_count, 3);
    cache_file_free(&file);
    struct cache_modifier *mods = NULL;
    size_t count = 0;
    CHECK_INT(cache_modifiers_by_parent_key(f.cache, FIG_KEY, &mods, &count, &err), 0);
    CHECK_INT(count, 0);
    cache_modifier_array_free(mods, count);
end:
    cache_read_end(f.cache);
    cache_read_end(f.cache); /* a no-op once ended */
    CHECK_INT(cache_totals(f.cache, &files, &nodes, &err), 0);
    CHECK_INT(files, 2);
    struct cache_file after = get_file(f.cache, FIG_KEY);
    CHECK_INT(after.generation, 2);
    cache_file_free(&after);
    /* The connection writes again once the read is over. */
    ingest_as(&f, f.cache, "/data/T/Third.dsf", figure, NULL);
out:
    cache_close(writer);
    err_free(&err);
    fixture_close(&f);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "cache");
}
