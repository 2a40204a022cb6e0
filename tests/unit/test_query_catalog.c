/*
 * test_query_catalog: ingest paths (from asset_info.id, and refused ones),
 * deletes then queries, a node's round trip through the cache, the catalog
 * views, and the default inherits_scale rule.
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

/* ---- ingest paths, delete, catalog -------------------------------------- */

TEST(ingest_path_from_asset_id_and_errors)
{
    struct fixture t;
    if (fixture_open_at(&t, "sub/cache.db") != 0)
        return;
    json_t *answer = NULL;
    struct err err;
    err_init(&err);
    CHECK_INT(fixture_ingest_try(
                  t.cache, NULL,
                  "{'file_version':'0.6.0.0','asset_info':{'id':'/data/My%20Dir/Asset%23.dsf'},"
                  "'node_library':[{'id':'a b'}]}",
                  NULL, &answer, &err),
              0);
    if (answer != NULL) {
        CHECK_STR(fixture_text(answer, "path"), "/data/My Dir/Asset#.dsf");
        CHECK_STR(fixture_text(answer, "uri"), "/data/My%20Dir/Asset%23.dsf");
    }
    json_decref(answer);
    answer = NULL;
    json_t *a = QUERY_OK(t.cache, "{'figure':'/data/My%20Dir/Asset%23.dsf#a%20b'}");
    if (a != NULL)
        CHECK_STR(fixture_text(fixture_entry(a, "a b"), "uri"),
                  "/data/My%20Dir/Asset%23.dsf#a%20b");
    json_decref(a);
    err_clear(&err);
    CHECK_INT(fixture_ingest_try(t.cache, NULL,
                                 "{'file_version':'0.6.0.0','asset_info':{},'node_library':[]}",
                                 NULL, &answer, &err),
              -1);
    CHECK_INT(err.kind, ERR_INVALID);
    CHECK_STR(err.code, "missing-asset-id");
    err_clear(&err);
    CHECK_INT(fixture_ingest_try(t.cache, "/data/../x.dsf", FIG_DOC, NULL, &answer, &err), -1);
    CHECK_INT(err.kind, ERR_INVALID);
    CHECK_STR(err.code, "path-escape");
    err_clear(&err);
    CHECK_INT(fixture_ingest_try(t.cache, "C:/x.dsf", FIG_DOC, NULL, &answer, &err), -1);
    CHECK_STR(err.code, "path-escape");
    err_clear(&err);
    /* a host path in asset_info.id, as real files carry */
    CHECK_INT(fixture_ingest_try(t.cache, NULL,
                                 "{'file_version':'0.6.0.0','asset_info':{'id':'/C%3A/dev/x.duf'},"
                                 "'node_library':[]}",
                                 NULL, &answer, &err),
              -1);
    CHECK_INT(err.kind, ERR_INVALID);
    CHECK_STR(err.code, "path-escape");
    CHECK_STR(err.field, "/asset_info/id");
    err_clear(&err);
    CHECK_INT(fixture_ingest_try(t.cache, "/data/x.dsf", "", NULL, &answer, &err), -1);
    CHECK_STR(err.code, "empty-body");
    err_free(&err);
    fixture_close(&t);
}

TEST(delete_then_query)
{
    struct fixture t;
    if (fixture_open_at(&t, "sub/cache.db") != 0)
        return;
    INGEST_OK(t.cache, FIG_PATH, FIG_DOC);
    INGEST_OK(t.cache, EXTRA_PATH, EXTRA_DOC);
    json_t *answer = NULL;
    struct err err;
    err_init(&err);
    CHECK_INT(ingest_delete(t.cache, "/DATA/TEST/FIG.DSF", &answer, &err), 0);
    if (answer != NULL) {
        CHECK_STR(fixture_text(answer, "status"), "deleted");
        CHECK_STR(fixture_text(answer, "path"), FIG_PATH);
        CHECK_INT(json_integer_value(json_object_get(answer, "nodes")), 3);
    }
    json_decref(answer);
    answer = NULL;
    QUERY_ERROR(t.cache, NULL, FIG_REQUEST, ERR_NOT_FOUND, "file-not-found");
    /* Extra's parent is gone again */
    QUERY_ERROR(t.cache, NULL, "{'figure':'/data/test/Extra.dsf#X'}", ERR_CONFLICT,
                "unresolved-parent");
    err_clear(&err);
    CHECK_INT(ingest_delete(t.cache, FIG_PATH, &answer, &err), -1);
    CHECK_INT(err.kind, ERR_NOT_FOUND);
    CHECK_STR(err.code, "file-not-found");
    long long files = 0, nodes = 0;
    err_clear(&err);
    CHECK_INT(cache_totals(t.cache, &files, &nodes, &err), 0);
    CHECK_INT(files, 1);
    CHECK_INT(nodes, 2);
    /* re-ingesting creates it anew */
    enum cache_store_status status = CACHE_UNCHANGED;
    fixture_ingest_ok_at(__FILE__, __LINE__, t.cache, FIG_PATH, FIG_DOC, &status);
    CHECK_INT(status, CACHE_CREATED);
    err_free(&err);
    fixture_close(&t);
}

TEST(cache_node_round_trip)
{
    struct fixture t;
    if (fixture_open_at(&t, "sub/cache.db") != 0)
        return;
    const char *channel =
        "{'id':'x','type':'float','name':'XRotate','value':1.5,'current_value':-2,"
        "'min':-180,'max':180,'clamped':true,'locked':true,'step_size':0.5}";
    char doc[1024];
    snprintf(doc, sizeof doc,
             HEAD "'node_library':[{'id':'F','type':'figure'},"
                  "{'id':'A','name':'boneA','label':'Bone A','type':'bone','parent':'#F',"
                  "'source':'/data/base/G9.dsf#hip','rotation_order':'ZXY','inherits_scale':false,"
                  "'rotation':[%s],'presentation':{'type':'Actor'}}]}",
             channel);
    INGEST_OK(t.cache, FIG_PATH, doc);
    struct err err;
    err_init(&err);
    struct cache_file f;
    CHECK_INT(cache_get_file(t.cache, "/data/test/fig.dsf", &f, &err), 0);
    struct dson_node n;
    if (cache_get_node(t.cache, f.file_id, "A", &n, &err) == 0) {
        CHECK_STR(n.id, "A");
        CHECK_STR(n.name, "boneA");
        CHECK_STR(n.label, "Bone A");
        CHECK_STR(n.type, "bone");
        CHECK_STR(n.parent, "#F");
        CHECK_STR(n.source, "/data/base/G9.dsf#hip");
        CHECK_INT(n.order, XFORM_ZXY);
        CHECK_INT(n.inherits_scale, 0);
        CHECK_INT(n.ordinal, 1);
        CHECK_STR(n.parent_ref.key, "/data/test/fig.dsf");
        CHECK_STR(n.parent_ref.id, "F");
        CHECK_STR(n.source_ref.path, "/data/base/G9.dsf");
        CHECK_STR(n.source_ref.id, "hip");
        const struct dson_channel *c = &n.channels[dson_slot(DSON_ROTATION, 0)];
        CHECK(c->present && c->has_value && c->has_current_value && c->has_min && c->has_max);
        CHECK_NEAR(c->value, 1.5, 0);
        CHECK_NEAR(c->current_value, -2, 0);
        CHECK(c->clamped && c->locked);
        json_t *raw = c->raw ? json_loads(c->raw, 0, NULL) : NULL;
        json_t *want = fixture_json(channel);
        CHECK(raw != NULL && json_equal(raw, want));
        json_decref(raw);
        json_decref(want);
        CHECK(!n.channels[dson_slot(DSON_ROTATION, 1)].present);
        json_t *extra = n.extra ? json_loads(n.extra, 0, NULL) : NULL;
        json_t *want_extra = fixture_json("{'presentation':{'type':'Actor'}}");
        CHECK(extra != NULL && json_equal(extra, want_extra));
        json_decref(extra);
        json_decref(want_extra);
        dson_node_free(&n);
    } else {
        CHECK_MSG(0, "cache_get_node: %s", err.detail);
    }
    err_clear(&err);
    CHECK_INT(cache_get_node(t.cache, f.file_id, "nope", &n, &err), -1);
    CHECK_INT(err.kind, ERR_NOT_FOUND);
    CHECK_STR(err.code, "node-not-found");
    err_clear(&err);
    char *id = NULL;
    CHECK_INT(cache_resolve_name(t.cache, f.file_id, "boneA", &id, &err), 0);
    CHECK_STR(id, "A");
    free(id);
    err_clear(&err);
    CHECK_INT(cache_get_file(t.cache, "/data/test/nope.dsf", &f, &err) == -1 ? 1 : 0, 1);
    CHECK_STR(err.code, "file-not-found");
    cache_file_free(&f);
    err_free(&err);
    fixture_close(&t);
}

TEST(catalog_views)
{
    struct fixture t;
    if (fixture_open_at(&t, "sub/cache.db") != 0)
        return;
    INGEST_OK(t.cache, EXTRA_PATH, EXTRA_DOC);
    struct err err;
    err_init(&err);
    /* before Fig arrives: X's parent is unresolved */
    json_t *node = NULL;
    CHECK_INT(catalog_node(t.cache, "/data/test/Extra.dsf#X", &node, &err), 0);
    if (node != NULL) {
        CHECK(json_is_false(json_object_get(node, "parent_resolved")));
        CHECK(json_is_null(json_object_get(node, "effective_inherits_scale")));
    }
    json_decref(node);
    json_t *unresolved = NULL;
    CHECK_INT(catalog_unresolved(t.cache, NULL, NULL, &unresolved, &err), 0);
    CHECK_INT(json_array_size(json_object_get(unresolved, "unresolved")), 1);
    json_decref(unresolved);

    INGEST_OK(t.cache, FIG_PATH, FIG_DOC);
    INGEST_OK(t.cache, "/data/test/Aaa.dsf", HEAD "'node_library':[{'id':'z'}]}");
    json_t *files = NULL;
    CHECK_INT(catalog_files(t.cache, NULL, "2", &files, &err), 0);
    json_t *list = json_object_get(files, "files");
    CHECK_INT(json_array_size(list), 2);
    CHECK_STR(fixture_text(json_array_get(list, 0), "path"), "/data/test/Aaa.dsf");
    CHECK_STR(fixture_text(json_array_get(list, 1), "path"), EXTRA_PATH);
    const char *next = fixture_text(files, "next");
    CHECK(next != NULL);
    json_t *files2 = NULL;
    if (next != NULL) {
        CHECK_INT(catalog_files(t.cache, next, "2", &files2, &err), 0);
        CHECK_INT(json_array_size(json_object_get(files2, "files")), 1);
        CHECK_STR(fixture_text(json_array_get(json_object_get(files2, "files"), 0), "path"),
                  FIG_PATH);
        CHECK(json_is_null(json_object_get(files2, "next")));
    }
    json_decref(files);
    json_decref(files2);
    const char *bad_limits[] = {"0", "abc", "1001", "-1", "2x"};
    for (int i = 0; i < 5; i++) {
        err_clear(&err);
        CHECK_INT(catalog_files(t.cache, NULL, bad_limits[i], &files, &err), -1);
        CHECK_STR(err.code, "invalid-parameter");
        CHECK_STR(err.field, "limit");
    }
    err_clear(&err);

    json_t *file = NULL;
    CHECK_INT(catalog_file(t.cache, "/DATA/test/fig.dsf", &file, &err), 0);
    if (file != NULL) {
        CHECK_STR(fixture_text(file, "path"), FIG_PATH);
        CHECK_STR(fixture_text(file, "uri"), FIG_PATH);
        CHECK_INT(json_integer_value(json_object_get(file, "nodes")), 3);
        CHECK_INT(json_integer_value(json_object_get(file, "generation")), 1);
        CHECK_STR(fixture_text(file, "encoding"), "plain");
        CHECK_STR(fixture_text(file, "file_version"), "0.6.0.0");
        CHECK_INT(strlen(fixture_text(file, "sha256") ? fixture_text(file, "sha256") : ""), 64);
        CHECK_INT(json_array_size(json_object_get(file, "unresolved")), 0);
    }
    json_decref(file);
    CHECK_INT(catalog_file(t.cache, "/data/test/none.dsf", &file, &err), -1);
    CHECK_INT(err.kind, ERR_NOT_FOUND);
    CHECK_STR(err.code, "file-not-found");
    err_clear(&err);

    json_t *nodes = NULL;
    CHECK_INT(catalog_file_nodes(t.cache, FIG_PATH, NULL, "2", &nodes, &err), 0);
    list = json_object_get(nodes, "nodes");
    CHECK_INT(json_array_size(list), 2);
    CHECK_STR(fixture_text(json_array_get(list, 0), "id"), "F");
    CHECK_STR(fixture_text(json_array_get(list, 1), "id"), "A");
    CHECK_STR(fixture_text(json_array_get(list, 1), "uri"), "/data/test/Fig.dsf#A");
    CHECK_STR(fixture_text(json_array_get(list, 1), "parent"), "#F");
    next = fixture_text(nodes, "next");
    CHECK(next != NULL);
    if (next != NULL) {
        json_t *nodes2 = NULL;
        CHECK_INT(catalog_file_nodes(t.cache, FIG_PATH, next, "2", &nodes2, &err), 0);
        list = json_object_get(nodes2, "nodes");
        CHECK_INT(json_array_size(list), 1);
        CHECK_STR(fixture_text(json_array_get(list, 0), "id"), "B");
        CHECK(json_is_null(json_object_get(nodes2, "next")));
        json_decref(nodes2);
    }
    json_decref(nodes);

    json_t *ignored = NULL;
    CHECK_INT(catalog_file_nodes(t.cache, FIG_PATH, "abc", NULL, &ignored, &err), -1);
    CHECK_STR(err.code, "invalid-parameter");
    CHECK_STR(err.field, "cursor");
    err_clear(&err);

    CHECK_INT(catalog_node(t.cache, "/data/test/Fig.dsf#A", &node, &err), 0);
    if (node != NULL) {
        CHECK_STR(fixture_text(node, "id"), "A");
        CHECK_STR(fixture_text(node, "name"), "boneA");
        CHECK_STR(fixture_text(node, "type"), "bone");
        CHECK_STR(fixture_text(node, "rotation_order"), "YZX");
        CHECK_STR(fixture_text(node, "parent"), "/data/test/Fig.dsf#F");
        CHECK(json_is_null(json_object_get(node, "inherits_scale")));
        CHECK(json_is_true(json_object_get(node, "effective_inherits_scale")));
        json_t *channels = json_object_get(node, "channels");
        json_t *cy = json_object_get(json_object_get(channels, "center_point"), "y");
        CHECK_NEAR(json_number_value(json_object_get(cy, "base")), 100, 0);
        CHECK(json_is_true(json_object_get(cy, "present")));
        json_t *g = json_object_get(channels, "general_scale");
        CHECK_NEAR(json_number_value(json_object_get(g, "base")), 2, 0);
        json_t *sx = json_object_get(json_object_get(channels, "scale"), "x");
        CHECK(json_is_false(json_object_get(sx, "present")));
        CHECK_NEAR(json_number_value(json_object_get(sx, "base")), 1, 0);
    }
    json_decref(node);
    CHECK_INT(catalog_node(t.cache, "/data/test/Fig.dsf#B", &node, &err), 0);
    if (node != NULL)
        CHECK(json_is_false(json_object_get(node, "effective_inherits_scale")));
    json_decref(node);
    CHECK_INT(catalog_node(t.cache, "/data/test/Extra.dsf#X", &node, &err), 0);
    if (node != NULL) {
        CHECK(json_is_true(json_object_get(node, "parent_resolved")));
        CHECK_STR(fixture_text(node, "parent"), "/data/test/Fig.dsf#A");
        CHECK_STR(fixture_text(node, "parent_as_written"), "/DATA/Test/fig.DSF#A");
        CHECK(json_is_false(json_object_get(node, "effective_inherits_scale")));
    }
    json_decref(node);
    CHECK_INT(catalog_node(t.cache, "/data/test/Fig.dsf#nope", &node, &err), -1);
    CHECK_INT(err.kind, ERR_NOT_FOUND);
    err_clear(&err);
    CHECK_INT(catalog_unresolved(t.cache, NULL, NULL, &unresolved, &err), 0);
    CHECK_INT(json_array_size(json_object_get(unresolved, "unresolved")), 0);
    json_decref(unresolved);
    err_free(&err);
    fixture_close(&t);
}

TEST(default_inherits_rule)
{
    CHECK(!dson_default_inherits_scale("bone", "bone"));
    CHECK(dson_default_inherits_scale("bone", "figure"));
    CHECK(dson_default_inherits_scale("bone", "node"));
    CHECK(dson_default_inherits_scale("node", "bone"));
    CHECK(dson_default_inherits_scale("figure", "bone"));
    CHECK(dson_default_inherits_scale("bone", NULL));
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "query_catalog");
}
