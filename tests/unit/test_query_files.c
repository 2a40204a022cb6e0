/*
 * test_query_files: queries over more than one file (a parent in another
 * file, a missing parent, a cycle across files) and what a file's versions do
 * to answers: replaced, sent again unchanged, a failing ingest, a reopened
 * cache, and the query limits.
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

/* ---- cross-file hierarchies --------------------------------------------- */

TEST(cross_file_parent)
{
    struct fixture t;
    if (fixture_open_at(&t, "sub/cache.db") != 0)
        return;
    /* the child file first: its parent is unresolved until Fig arrives */
    json_t *answer = NULL;
    struct err err;
    err_init(&err);
    CHECK_INT(fixture_ingest_try(t.cache, EXTRA_PATH, EXTRA_DOC, NULL, &answer, &err), 0);
    json_t *unresolved = json_object_get(answer, "unresolved");
    CHECK_INT(json_array_size(unresolved), 1);
    json_t *first = json_array_get(unresolved, 0);
    if (first != NULL) {
        CHECK_STR(fixture_text(first, "from"), "/data/test/Extra.dsf#X");
        CHECK_STR(fixture_text(first, "field"), "parent");
        CHECK_STR(fixture_text(first, "target"), "/DATA/Test/fig.DSF#A");
    }
    json_decref(answer);
    err_free(&err);
    INGEST_OK(t.cache, FIG_PATH, FIG_DOC);

    json_t *a = QUERY_OK(t.cache, FIG_REQUEST);
    if (a != NULL) {
        CHECK_INT(fixture_node_count(a), 5);
        CHECK_POS(a, "X", -40, 100, 0, 0);
        CHECK_SCALE_DIAG(a, "X", 1, 1, 1, 0);
        CHECK_POS(a, "Y", -50, 100, 0, 0);
        CHECK_QUAT(a, "Y", 0, 0, R2, R2, 1e-15);
        CHECK(fixture_index(a, "A") < fixture_index(a, "X"));
        CHECK(fixture_index(a, "X") < fixture_index(a, "Y"));
        const json_t *x = fixture_entry(a, "X");
        if (x != NULL) {
            CHECK_STR(fixture_text(x, "uri"), "/data/test/Extra.dsf#X");
            CHECK_STR(fixture_text(x, "parent"), "/data/test/Fig.dsf#A");
        }
    }
    json_decref(a);
    /* answers through the parent in the other file */
    a = QUERY_OK(t.cache, "{'figure':'/data/test/Extra.dsf#X','strict':true,"
                          "'channels':{'/data/test/Fig.dsf#A?rotation/z':90}}");
    if (a != NULL) {
        CHECK_INT(fixture_node_count(a), 2);
        CHECK_POS(a, "X", -40, 100, 0, 0);
        CHECK_POS(a, "Y", -50, 100, 0, 0);
    }
    json_decref(a);
    /* B is in the cache but not in X's hierarchy */
    a = QUERY_OK(t.cache, "{'figure':'/data/test/Extra.dsf#X',"
                          "'channels':{'/data/test/Fig.dsf#B?rotation/z':90}}");
    if (a != NULL) {
        CHECK_INT(json_array_size(json_object_get(a, "unmatched")), 1);
        CHECK_POS(a, "X", 0, 140, 0, 0);
        CHECK_POS(a, "Y", 0, 150, 0, 0);
    }
    json_decref(a);
    a = QUERY_OK(t.cache, "{'nodes':['/data/test/Extra.dsf#Y'],'strict':true,"
                          "'channels':{'/data/test/fig.dsf#A?rotation/z':90}}");
    if (a != NULL) {
        CHECK_INT(fixture_node_count(a), 1);
        CHECK_POS(a, "Y", -50, 100, 0, 0);
    }
    json_decref(a);
    /* the catalog agrees: resolved now, and A lists X as a child */
    json_t *file = NULL;
    err_init(&err);
    CHECK_INT(catalog_file(t.cache, EXTRA_PATH, &file, &err), 0);
    CHECK_INT(json_array_size(json_object_get(file, "unresolved")), 0);
    json_decref(file);
    json_t *node = NULL;
    CHECK_INT(catalog_node(t.cache, "/data/test/Fig.dsf#A", &node, &err), 0);
    json_t *children = json_object_get(node, "children");
    bool has_x = false, has_b = false;
    size_t i;
    json_t *child;
    json_array_foreach(children, i, child)
    {
        has_x = has_x || strcmp(json_string_value(child), "/data/test/Extra.dsf#X") == 0;
        has_b = has_b || strcmp(json_string_value(child), "/data/test/Fig.dsf#B") == 0;
    }
    CHECK(has_x && has_b);
    json_decref(node);
    err_free(&err);
    fixture_close(&t);
}

TEST(missing_parent)
{
    struct fixture t;
    if (fixture_open_at(&t, "sub/cache.db") != 0)
        return;
    INGEST_OK(
        t.cache, "/data/test/Orphan.dsf",
        HEAD "'node_library':[{'id':'O','type':'bone','parent':'/data/test/Missing%20One.dsf#hip'},"
             "{'id':'O2','type':'bone','parent':'#O'}]}");
    struct err err;
    fixture_query_error_at(__FILE__, __LINE__, t.cache, NULL,
                           "{'figure':'/data/test/Orphan.dsf#O'}", ERR_CONFLICT,
                           "unresolved-parent", &err);
    json_t *missing = err.extra != NULL ? json_object_get(err.extra, "missing") : NULL;
    CHECK(json_is_array(missing));
    CHECK_INT(json_array_size(missing), 1);
    CHECK_STR(json_string_value(json_array_get(missing, 0)), "/data/test/Missing%20One.dsf#hip");
    err_free(&err);
    fixture_query_error_at(__FILE__, __LINE__, t.cache, NULL,
                           "{'nodes':['/data/test/Orphan.dsf#O2']}", ERR_CONFLICT,
                           "unresolved-parent", &err);
    missing = err.extra != NULL ? json_object_get(err.extra, "missing") : NULL;
    CHECK_INT(json_array_size(missing), 1);
    err_free(&err);
    /* a parent file that exists but lacks the node is missing too */
    INGEST_OK(t.cache, "/data/test/Half.dsf",
              HEAD
              "'node_library':[{'id':'H','type':'bone','parent':'/data/test/Orphan.dsf#Nope'}]}");
    fixture_query_error_at(__FILE__, __LINE__, t.cache, NULL, "{'figure':'/data/test/Half.dsf#H'}",
                           ERR_CONFLICT, "unresolved-parent", &err);
    missing = err.extra != NULL ? json_object_get(err.extra, "missing") : NULL;
    CHECK_STR(json_string_value(json_array_get(missing, 0)), "/data/test/Orphan.dsf#Nope");
    err_free(&err);
    /* the parent arrives: the same query answers */
    INGEST_OK(t.cache, "/data/test/Missing One.dsf",
              HEAD
              "'node_library':[{'id':'hip','type':'bone','center_point':[{'id':'y','value':90}],"
              "'translation':[{'id':'x','value':3}]}]}");
    json_t *a = QUERY_OK(t.cache, "{'figure':'/data/test/Orphan.dsf#O'}");
    if (a != NULL) {
        CHECK_INT(fixture_node_count(a), 2);
        CHECK_POS(a, "O", 3, 0, 0, 0);
        CHECK_POS(a, "O2", 3, 0, 0, 0);
    }
    json_decref(a);
    fixture_close(&t);
}

/* Expects ERR_CONFLICT "reference-cycle" whose extra "cycle" lists every URI of
 * `members` (in any order) and not `outsider`. */
static void check_cycle_at(const char *file, int line, struct cache *c, const char *request,
                           const char *const *members, const char *outsider)
{
    struct err err;
    fixture_query_error_at(file, line, c, NULL, request, ERR_CONFLICT, "reference-cycle", &err);
    json_t *cycle = err.extra != NULL ? json_object_get(err.extra, "cycle") : NULL;
    if (!json_is_array(cycle)) {
        harness_fail(file, line, "no \"cycle\" array in the error");
        err_free(&err);
        return;
    }
    char *text = json_dumps(cycle, JSON_COMPACT);
    for (size_t m = 0; members[m] != NULL; m++) {
        bool found = false;
        size_t i;
        json_t *entry;
        json_array_foreach(cycle, i, entry)
        {
            found = found ||
                    (json_is_string(entry) && strcmp(json_string_value(entry), members[m]) == 0);
        }
        if (!found)
            harness_fail(file, line, "cycle %s does not list %s (request %s)", text, members[m],
                         request);
    }
    if (outsider != NULL) {
        size_t i;
        json_t *entry;
        json_array_foreach(cycle, i, entry)
        {
            if (json_is_string(entry) && strcmp(json_string_value(entry), outsider) == 0)
                harness_fail(file, line, "cycle %s lists %s, which is not on the loop", text,
                             outsider);
        }
    }
    free(text);
    err_free(&err);
}

#define check_cycle(c, request, members, outsider)                                                 \
    check_cycle_at(__FILE__, __LINE__, (c), (request), (members), (outsider))

TEST(cross_file_cycle)
{
    struct fixture t;
    if (fixture_open_at(&t, "sub/cache.db") != 0)
        return;
    INGEST_OK(t.cache, "/data/cyc/P.dsf",
              HEAD "'node_library':[{'id':'p','parent':'/data/cyc/Q.dsf#q'}]}");
    INGEST_OK(t.cache, "/data/cyc/Q.dsf",
              HEAD "'node_library':[{'id':'q','parent':'/data/cyc/P.dsf#p'}]}");
    INGEST_OK(t.cache, "/data/cyc/R.dsf",
              HEAD "'node_library':[{'id':'r','parent':'/data/cyc/P.dsf#p'}]}");
    const char *pq[] = {"/data/cyc/P.dsf#p", "/data/cyc/Q.dsf#q", NULL};
    check_cycle(t.cache, "{'figure':'/data/cyc/P.dsf#p'}", pq, NULL);
    check_cycle(t.cache, "{'nodes':['/data/cyc/Q.dsf#q']}", pq, NULL);
    /* a node hanging off the cycle: the cycle is p and q, not r */
    check_cycle(t.cache, "{'figure':'/data/cyc/R.dsf#r'}", pq, "/data/cyc/R.dsf#r");
    check_cycle(t.cache, "{'nodes':['/data/cyc/R.dsf#r']}", pq, "/data/cyc/R.dsf#r");
    /* three files */
    INGEST_OK(t.cache, "/data/cyc3/A.dsf",
              HEAD "'node_library':[{'id':'a','parent':'/data/cyc3/B.dsf#b'}]}");
    INGEST_OK(t.cache, "/data/cyc3/B.dsf",
              HEAD "'node_library':[{'id':'b','parent':'/data/cyc3/C.dsf#c'}]}");
    INGEST_OK(t.cache, "/data/cyc3/C.dsf",
              HEAD "'node_library':[{'id':'c','parent':'/data/cyc3/A.dsf#a'}]}");
    const char *abc[] = {"/data/cyc3/A.dsf#a", "/data/cyc3/B.dsf#b", "/data/cyc3/C.dsf#c", NULL};
    check_cycle(t.cache, "{'figure':'/data/cyc3/B.dsf#b'}", abc, NULL);
    check_cycle(t.cache, "{'nodes':['/data/cyc3/C.dsf#c']}", abc, NULL);
    fixture_close(&t);
}

/* ---- replace, unchanged, failed ingests, reopen ------------------------- */

TEST(replacing_a_file_changes_answers)
{
    struct fixture t;
    if (fixture_open_at(&t, "sub/cache.db") != 0)
        return;
    INGEST_OK(t.cache, FIG_PATH, FIG_DOC);
    json_t *before = QUERY_OK(t.cache, "{'figure':'/data/test/Fig.dsf#F'}");
    if (before != NULL)
        CHECK_POS(before, "A", 0, 100, 0, 0);
    const char *moved =
        HEAD "'node_library':["
             "{'id':'F','type':'figure'},"
             "{'id':'A','type':'bone','parent':'#F','center_point':[{'id':'y','value':110}]}]}";
    enum cache_store_status status = CACHE_CREATED;
    /* the same file under another case of its path */
    fixture_ingest_ok_at(__FILE__, __LINE__, t.cache, "/DATA/test/fig.DSF", moved, &status);
    CHECK_INT(status, CACHE_REPLACED);
    json_t *after = QUERY_OK(t.cache, "{'figure':'/data/test/Fig.dsf#F'}");
    if (after != NULL) {
        CHECK_INT(fixture_node_count(after), 2);
        CHECK_POS(after, "A", 0, 110, 0, 0);
        CHECK(fixture_entry(after, "B") == NULL);
    }
    long long files = 0, nodes = 0;
    struct err err;
    err_init(&err);
    CHECK_INT(cache_totals(t.cache, &files, &nodes, &err), 0);
    CHECK_INT(files, 1);
    CHECK_INT(nodes, 2);
    struct cache_file f;
    CHECK_INT(cache_get_file(t.cache, "/data/test/fig.dsf", &f, &err), 0);
    CHECK_INT(f.generation, 2);
    CHECK_INT(f.node_count, 2);
    CHECK_STR(f.path, "/DATA/test/fig.DSF");
    cache_file_free(&f);
    err_free(&err);
    json_decref(before);
    json_decref(after);
    fixture_close(&t);
}

TEST(identical_bytes_are_unchanged)
{
    struct fixture t;
    if (fixture_open_at(&t, "sub/cache.db") != 0)
        return;
    enum cache_store_status status = CACHE_UNCHANGED;
    json_t *answer = NULL;
    struct err err;
    err_init(&err);
    CHECK_INT(fixture_ingest_try(t.cache, FIG_PATH, FIG_DOC, &status, &answer, &err), 0);
    CHECK_INT(status, CACHE_CREATED);
    if (answer != NULL) {
        CHECK_STR(fixture_text(answer, "status"), "created");
        CHECK_STR(fixture_text(answer, "path"), FIG_PATH);
        CHECK_STR(fixture_text(answer, "uri"), FIG_PATH);
        CHECK_INT(json_integer_value(json_object_get(answer, "nodes")), 3);
        char *body = fixture_quotes(FIG_DOC);
        char sha[65];
        sha256_hex(body, strlen(body), sha);
        CHECK_STR(fixture_text(answer, "sha256"), sha);
        CHECK_INT(json_integer_value(json_object_get(answer, "bytes")), (long long)strlen(body));
        free(body);
    }
    json_decref(answer);
    answer = NULL;
    CHECK_INT(fixture_ingest_try(t.cache, FIG_PATH, FIG_DOC, &status, &answer, &err), 0);
    CHECK_INT(status, CACHE_UNCHANGED);
    if (answer != NULL) {
        CHECK_STR(fixture_text(answer, "status"), "unchanged");
        CHECK_INT(json_integer_value(json_object_get(answer, "nodes")), 3);
    }
    json_decref(answer);
    answer = NULL;
    /* without a path (asset_info.id) too */
    CHECK_INT(fixture_ingest_try(t.cache, NULL, FIG_DOC, &status, &answer, &err), 0);
    CHECK_INT(status, CACHE_UNCHANGED);
    json_decref(answer);
    struct cache_file f;
    CHECK_INT(cache_get_file(t.cache, "/data/test/fig.dsf", &f, &err), 0);
    CHECK_INT(f.generation, 1);
    CHECK_STR(f.encoding, "plain");
    cache_file_free(&f);
    err_free(&err);
    fixture_close(&t);
}

TEST(failing_ingest_keeps_stored_version)
{
    struct fixture t;
    if (fixture_open_at(&t, "sub/cache.db") != 0)
        return;
    INGEST_OK(t.cache, FIG_PATH, FIG_DOC);
    struct err err;
    err_init(&err);
    struct cache_file before;
    CHECK_INT(cache_get_file(t.cache, "/data/test/fig.dsf", &before, &err), 0);
    json_t *answer_before = QUERY_OK(t.cache, FIG_REQUEST);
    struct {
        const char *text;
        const char *code;
    } bad[] = {
        {HEAD "'node_library':[{'id':'F'},{'id':'A','parent':'#F'},{'id':'A'}]}",
         "duplicate-node-id"},
        {HEAD "'node_library':[{'id':'F','parent':'#A'},{'id':'A','parent':'#F'}]}",
         "parent-cycle"},
        {HEAD "'node_library':[{'id':'F'},{'id':'A','parent':'#Nope'}]}", "unknown-parent"},
        {HEAD "'node_library':[{'id':'F','rotation_order':'ABC'}]}", "unknown-rotation-order"},
        {HEAD "'node_library':[{'id':'F','rotation':[{'id':'w'}]}]}", "invalid-channel"},
        {HEAD "'node_library':[{'id':'F'}", "invalid-json"},
        {"{'asset_info':{}}", "not-dson"},
        {HEAD "'node_library':[{'id':'F','parent':'../up.dsf#x'}]}", "path-escape"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        err_clear(&err);
        enum cache_store_status status = CACHE_CREATED;
        int rc = fixture_ingest_try(t.cache, FIG_PATH, bad[i].text, &status, NULL, &err);
        CHECK_MSG(rc == -1, "bad ingest %zu accepted", i);
        CHECK_MSG(strcmp(err.code, bad[i].code) == 0, "bad ingest %zu: code %s, expected %s", i,
                  err.code, bad[i].code);
        struct cache_file after;
        err_clear(&err);
        CHECK_INT(cache_get_file(t.cache, "/data/test/fig.dsf", &after, &err), 0);
        CHECK_STR(after.sha256, before.sha256);
        CHECK_INT(after.node_count, 3);
        CHECK_INT(after.generation, before.generation);
        struct dson_node node;
        CHECK_INT(cache_get_node(t.cache, after.file_id, "B", &node, &err), 0);
        CHECK_STR(node.parent, "#A");
        dson_node_free(&node);
        cache_file_free(&after);
        json_t *answer_after = QUERY_OK(t.cache, FIG_REQUEST);
        CHECK_MSG(answer_after != NULL && answer_before != NULL &&
                      json_equal(answer_after, answer_before),
                  "answers changed after bad ingest %zu", i);
        json_decref(answer_after);
    }
    long long files = 0, nodes = 0;
    CHECK_INT(cache_totals(t.cache, &files, &nodes, &err), 0);
    CHECK_INT(files, 1);
    CHECK_INT(nodes, 3);
    cache_file_free(&before);
    json_decref(answer_before);
    err_free(&err);
    fixture_close(&t);
}

TEST(reopened_cache_answers_the_same)
{
    struct fixture t;
    if (fixture_open_at(&t, "sub/cache.db") != 0)
        return;
    INGEST_OK(t.cache, FIG_PATH, FIG_DOC);
    INGEST_OK(t.cache, EXTRA_PATH, EXTRA_DOC);
    json_t *before = QUERY_OK(t.cache, FIG_REQUEST);
    int version = cache_schema_version(t.cache);
    CHECK(version >= 1);
    cache_close(t.cache);
    t.cache = NULL;
    if (fixture_reopen(&t) == 0) {
        CHECK_INT(cache_schema_version(t.cache), version);
        json_t *after = QUERY_OK(t.cache, FIG_REQUEST);
        CHECK(before != NULL && after != NULL && json_equal(before, after));
        json_decref(after);
        enum cache_store_status status = CACHE_CREATED;
        fixture_ingest_ok_at(__FILE__, __LINE__, t.cache, FIG_PATH, FIG_DOC, &status);
        CHECK_INT(status, CACHE_UNCHANGED);
    }
    json_decref(before);
    fixture_close(&t);
}

TEST(limits)
{
    struct fixture t;
    if (fixture_open_at(&t, "sub/cache.db") != 0)
        return;
    INGEST_OK(t.cache, FIG_PATH, FIG_DOC);
    struct limits limits = LIMITS_DEFAULT;
    limits.channels_per_request = 2;
    QUERY_ERROR(t.cache, &limits,
                "{'figure':'/data/test/Fig.dsf#F','channels':{'A?rotation/x':1,'A?rotation/y':1,"
                "'A?rotation/z':1}}",
                ERR_TOO_LARGE, "too-many-channels");
    json_t *a = NULL;
    struct err err;
    err_init(&err);
    CHECK_INT(fixture_query_try(t.cache, &limits,
                                "{'figure':'/data/test/Fig.dsf#F','channels':{'A?rotation/x':1,"
                                "'A?rotation/y':1}}",
                                &a, &err),
              0);
    json_decref(a);
    limits = LIMITS_DEFAULT;
    limits.nodes_per_query = 2;
    QUERY_ERROR(t.cache, &limits, "{'figure':'/data/test/Fig.dsf#F'}", ERR_TOO_LARGE,
                "too-many-nodes");
    /* ancestors count: B needs A and F */
    QUERY_ERROR(t.cache, &limits, "{'nodes':['/data/test/Fig.dsf#B']}", ERR_TOO_LARGE,
                "too-many-nodes");
    limits.nodes_per_query = 3;
    CHECK_INT(fixture_query_try(t.cache, &limits, "{'figure':'/data/test/Fig.dsf#F'}", &a, &err),
              0);
    json_decref(a);
    /* an upload over body_bytes */
    limits = LIMITS_DEFAULT;
    limits.body_bytes = 10;
    json_t *answer = NULL;
    enum cache_store_status status;
    char *body = fixture_quotes(FIG_DOC);
    CHECK_INT(ingest_upload(t.cache, &limits, "/data/test/Big.dsf", (const unsigned char *)body,
                            strlen(body), &answer, &status, &err),
              -1);
    CHECK_INT(err.kind, ERR_TOO_LARGE);
    CHECK_STR(err.code, "body-too-large");
    free(body);
    err_free(&err);
    fixture_close(&t);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "query_files");
}
