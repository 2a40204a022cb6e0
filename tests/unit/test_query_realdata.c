/*
 * test_query_realdata: real DAZ files (tests/data/realdata) through ingest
 * and query: each figure at rest (every node at its stored center, unrotated,
 * unscaled, under its file's parent; the catalog agrees), and the gzip and
 * plain copies of one figure answering alike, posed too (bone lengths kept).
 */
#include "cache.h"
#include "catalog.h"
#include "fixture.h"
#include "harness.h"
#include "ingest.h"
#include "query.h"
#include "query_docs.h"
#include "sha256.h"
#include "uri.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* ---- real data ---------------------------------------------------------- */

/* Ingests a real file into `c` at content path `path`; returns its file id or -1. */
static long long ingest_real(struct cache *c, const char *relative, const char *path)
{
    char full[1024];
    snprintf(full, sizeof full, "%s/%s", harness_realdata_dir(), relative);
    size_t size = 0;
    char *bytes = harness_read_file(full, &size);
    CHECK_MSG(bytes != NULL, "cannot read %s", full);
    if (bytes == NULL)
        return -1;
    struct limits limits = LIMITS_DEFAULT;
    json_t *answer = NULL;
    enum cache_store_status status;
    struct err err;
    err_init(&err);
    int rc =
        ingest_upload(c, &limits, path, (const unsigned char *)bytes, size, &answer, &status, &err);
    CHECK_MSG(rc == 0, "ingest %s: %s %s (field %s)", relative, err.code, err.detail, err.field);
    long long file_id = -1;
    if (rc == 0) {
        CHECK_INT(status, CACHE_CREATED);
        char *key = uri_path_key(path);
        struct cache_file f;
        err_clear(&err);
        if (cache_get_file(c, key, &f, &err) == 0) {
            file_id = f.file_id;
            CHECK_INT(f.bytes, (long long)size);
            CHECK_INT(json_integer_value(json_object_get(answer, "nodes")), f.node_count);
            cache_file_free(&f);
        }
        free(key);
    }
    json_decref(answer);
    free(bytes);
    err_free(&err);
    return file_id;
}

/* The id of the one node of type "figure" (new), or NULL. */
static char *figure_of(struct cache *c, long long file_id, size_t *count_out)
{
    struct dson_node *nodes = NULL;
    size_t count = 0;
    struct err err;
    err_init(&err);
    char *id = NULL;
    int figures = 0;
    if (cache_list_nodes(c, file_id, -1, 100000, &nodes, &count, &err) == 0) {
        for (size_t i = 0; i < count; i++)
            if (strcmp(nodes[i].type, "figure") == 0 && figures++ == 0)
                id = strdup(nodes[i].id);
        cache_node_array_free(nodes, count);
    }
    CHECK_MSG(figures == 1, "%d nodes of type figure", figures);
    *count_out = count;
    err_free(&err);
    return id;
}

static json_t *figure_query(struct cache *c, const char *path, const char *figure_id,
                            json_t *channels)
{
    char *uri = uri_for_node(path, figure_id);
    json_t *request = json_pack("{s:s}", "figure", uri);
    if (channels != NULL) {
        json_object_set(request, "channels", channels);
        json_object_set_new(request, "strict", json_true());
    }
    struct limits limits = LIMITS_DEFAULT;
    json_t *answer = NULL;
    struct err err;
    err_init(&err);
    int rc = query_transforms(c, &limits, request, &answer, &err);
    CHECK_MSG(rc == 0, "query %s: %s %s", uri, err.code, err.detail);
    json_decref(request);
    free(uri);
    err_free(&err);
    return rc == 0 ? answer : NULL;
}

static void realdata_at_rest(const char *relative)
{
    struct fixture t;
    if (fixture_open_at(&t, "sub/cache.db") != 0)
        return;
    char path[512];
    snprintf(path, sizeof path, "/realdata/%s", relative);
    long long file_id = ingest_real(t.cache, relative, path);
    size_t count = 0;
    char *figure = file_id >= 0 ? figure_of(t.cache, file_id, &count) : NULL;
    json_t *answer = figure != NULL ? figure_query(t.cache, path, figure, NULL) : NULL;
    if (answer != NULL) {
        /* every node of these files hangs under the figure */
        CHECK_INT(fixture_node_count(answer), count);
        CHECK_INT(fixture_index(answer, figure), 0);
        size_t i;
        json_t *entry;
        size_t checked = 0;
        json_array_foreach(json_object_get(answer, "nodes"), i, entry)
        {
            const char *id = fixture_text(entry, "id");
            struct dson_node n;
            struct err err;
            err_init(&err);
            if (cache_get_node(t.cache, file_id, id, &n, &err) != 0) {
                CHECK_MSG(0, "cannot get %s: %s", id, err.detail);
                err_free(&err);
                continue;
            }
            double want_pos[3];
            for (int axis = 0; axis < 3; axis++)
                want_pos[axis] = dson_channel_base(&n.channels[dson_slot(DSON_CENTER_POINT, axis)],
                                                   DSON_CENTER_POINT);
            fixture_check_array_at(__FILE__, __LINE__, answer, id, "position", want_pos, 3, 1e-9);
            const double q[4] = {0, 0, 0, 1};
            fixture_check_array_at(__FILE__, __LINE__, answer, id, "rotation", q, 4, 1e-9);
            const double s[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
            fixture_check_array_at(__FILE__, __LINE__, answer, id, "scale", s, 9, 1e-9);
            char *uri = uri_for_node(path, id);
            CHECK_STR(fixture_text(entry, "uri"), uri);
            free(uri);
            CHECK_STR(fixture_text(entry, "type"), n.type);
            CHECK_MSG(json_is_null(json_object_get(entry, "parent")) == (n.parent == NULL),
                      "%s: parent in the answer does not match the file", id);
            dson_node_free(&n);
            err_free(&err);
            checked++;
        }
        CHECK(checked == count && count > 10);
        /* the catalog's view of the figure agrees */
        char *uri = uri_for_node(path, figure);
        json_t *node = NULL;
        struct err err;
        err_init(&err);
        CHECK_INT(catalog_node(t.cache, uri, &node, &err), 0);
        if (node != NULL) {
            json_t *cp = json_object_get(json_object_get(node, "channels"), "center_point");
            const json_t *fig = fixture_entry(answer, figure);
            for (int axis = 0; axis < 3; axis++) {
                const char *axis_name = axis == 0 ? "x" : axis == 1 ? "y" : "z";
                CHECK_NEAR(
                    json_number_value(json_object_get(json_object_get(cp, axis_name), "base")),
                    json_number_value(
                        json_array_get(json_object_get(fig, "position"), (size_t)axis)),
                    1e-9);
            }
        }
        json_decref(node);
        free(uri);
        err_free(&err);
    }
    json_decref(answer);
    free(figure);
    fixture_close(&t);
}

#define GODOT  "danielbui78__DazToGodot/Test/"
#define ROBLOX "daz3d__DazToRoblox/"

TEST(realdata_g8f_arms_at_rest)
{
    realdata_at_rest(GODOT "G8F geograft arms - no cap.duf");
}
TEST(realdata_g8m_arms_at_rest)
{
    realdata_at_rest(GODOT "G8M geograft arms - no cap.duf");
}
TEST(realdata_g9_arms_no_cap_at_rest)
{
    realdata_at_rest(GODOT "G9 geograft arms - no cap.duf");
}
TEST(realdata_g9_arms_at_rest)
{
    realdata_at_rest(GODOT "G9 geograft arms.duf");
}
TEST(realdata_mouth_geograft_at_rest)
{
    realdata_at_rest(ROBLOX "PluginData/game_engine_mouth_geograft.duf");
}
TEST(realdata_eye_geograft_at_rest)
{
    realdata_at_rest(ROBLOX "PluginData/game_engine_eye_geograft.duf");
}
TEST(realdata_groin_geograft_at_rest)
{
    realdata_at_rest(ROBLOX "PluginData/game_engine_groin_geograft.duf");
}
TEST(realdata_eyebrows_at_rest)
{
    realdata_at_rest(ROBLOX "PluginData/game_engine_eyebrows.duf");
}
TEST(realdata_internal_mouth_geograft_at_rest)
{
    realdata_at_rest(ROBLOX "InternalAssets/game_engine_mouth_geograft.duf");
}

TEST(realdata_gzip_and_plain_mouth_agree)
{
    /* Two caches, one content path: the gzip and the plain copy of the same
     * figure (their node_library entries are identical) must answer alike. */
    struct fixture gz, plain;
    if (fixture_open_at(&gz, "sub/cache.db") != 0)
        return;
    if (fixture_open_at(&plain, "sub/cache.db") != 0) {
        fixture_close(&gz);
        return;
    }
    const char *path = "/realdata/game_engine_mouth_geograft.duf";
    long long id_gz =
        ingest_real(gz.cache, ROBLOX "PluginData/game_engine_mouth_geograft.duf", path);
    long long id_plain =
        ingest_real(plain.cache, ROBLOX "InternalAssets/game_engine_mouth_geograft.duf", path);
    struct err err;
    err_init(&err);
    struct cache_file f1, f2;
    char *key = uri_path_key(path);
    if (cache_get_file(gz.cache, key, &f1, &err) == 0) {
        CHECK_STR(f1.encoding, "gzip");
        cache_file_free(&f1);
    }
    if (cache_get_file(plain.cache, key, &f2, &err) == 0) {
        CHECK_STR(f2.encoding, "plain");
        cache_file_free(&f2);
    }
    free(key);
    err_free(&err);
    size_t n1 = 0, n2 = 0;
    char *fig1 = id_gz >= 0 ? figure_of(gz.cache, id_gz, &n1) : NULL;
    char *fig2 = id_plain >= 0 ? figure_of(plain.cache, id_plain, &n2) : NULL;
    CHECK_INT(n1, n2);
    if (fig1 != NULL && fig2 != NULL) {
        CHECK_STR(fig1, fig2);
        json_t *a1 = figure_query(gz.cache, path, fig1, NULL);
        json_t *a2 = figure_query(plain.cache, path, fig2, NULL);
        /* Only "files" may differ: it carries each input's own sha256. */
        json_object_del(a1, "files");
        json_object_del(a2, "files");
        CHECK_MSG(a1 != NULL && a2 != NULL && json_equal(a1, a2), "rest answers differ");
        json_decref(a1);
        json_decref(a2);
        /* posed, through several key forms */
        json_t *channels =
            fixture_json("{'name://@selection/head:?rotation/y/value':20,'#neck1?rotation/x':-15,"
                         "'spine2?rotation/z':7.5,'name://@selection:?translation/y':3}");
        json_t *rest = figure_query(gz.cache, path, fig1, NULL);
        a1 = figure_query(gz.cache, path, fig1, channels);
        a2 = figure_query(plain.cache, path, fig2, channels);
        json_object_del(a1, "files");
        json_object_del(a2, "files");
        CHECK_MSG(a1 != NULL && a2 != NULL && json_equal(a1, a2), "posed answers differ");
        /* rotations and a root translation are rigid (all scales are 1 here):
         * every joint keeps its distance to its parent's joint, and the pose
         * moved some joints */
        if (a1 != NULL && rest != NULL) {
            size_t i, moved = 0;
            json_t *entry;
            json_array_foreach(json_object_get(a1, "nodes"), i, entry)
            {
                const char *id = fixture_text(entry, "id");
                const char *parent = fixture_text(entry, "parent");
                const json_t *r = fixture_entry(rest, id);
                double d_rest = 0, d_posed = 0, shift = 0;
                for (size_t k = 0; k < 3; k++) {
                    double p =
                        json_number_value(json_array_get(json_object_get(entry, "position"), k));
                    double q = json_number_value(json_array_get(json_object_get(r, "position"), k));
                    shift += (p - q) * (p - q);
                }
                if (shift > 1e-6)
                    moved++;
                if (parent == NULL)
                    continue;
                json_t *pe = NULL, *pr = NULL;
                size_t j;
                json_t *cand;
                json_array_foreach(json_object_get(a1, "nodes"), j, cand)
                {
                    if (strcmp(fixture_text(cand, "uri"), parent) == 0)
                        pe = cand;
                }
                json_array_foreach(json_object_get(rest, "nodes"), j, cand)
                {
                    if (strcmp(fixture_text(cand, "uri"), parent) == 0)
                        pr = cand;
                }
                if (pe == NULL || pr == NULL) {
                    CHECK_MSG(0, "parent %s of %s not in the answer", parent, id);
                    continue;
                }
                for (size_t k = 0; k < 3; k++) {
                    double a_ =
                        json_number_value(json_array_get(json_object_get(entry, "position"), k)) -
                        json_number_value(json_array_get(json_object_get(pe, "position"), k));
                    double b_ =
                        json_number_value(json_array_get(json_object_get(r, "position"), k)) -
                        json_number_value(json_array_get(json_object_get(pr, "position"), k));
                    d_posed += a_ * a_;
                    d_rest += b_ * b_;
                }
                CHECK_MSG(fabs(sqrt(d_posed) - sqrt(d_rest)) <= 1e-9,
                          "%s: distance to its parent %.12g posed, %.12g at rest", id,
                          sqrt(d_posed), sqrt(d_rest));
            }
            CHECK_MSG(moved == fixture_node_count(a1),
                      "%zu of %zu joints moved (the root translation moves all)", moved,
                      fixture_node_count(a1));
        }
        json_decref(rest);
        json_decref(a1);
        json_decref(a2);
        json_decref(channels);
    }
    free(fig1);
    free(fig2);
    fixture_close(&gz);
    fixture_close(&plain);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "query_realdata");
}
