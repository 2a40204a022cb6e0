/*
 * test_catalog: finding nodes through core/catalog.h (and the cache's
 * search statements under it) on a generated library: searches by name,
 * label, type and file, exact and by prefix, each served by an index
 * (EXPLAIN QUERY PLAN shows which; a dropped index shows as a scan);
 * paging every result through small pages, across definitions and
 * instances, against what a brute-force filter of the library says; scene
 * files listing their instances; instances answered by catalog_node; files
 * filtered by type and since; a cache of schema 5 migrated, its instances
 * typed from their previews.
 */
#include "cache.h"
#include "catalog.h"
#include "fixture.h"
#include "harness.h"
#include "schema_sql.h"

#include <sqlite3.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#define FIGURES 12
#define BONES   9

static const char *const bone_ids[BONES] = {"hip",        "abdomen",     "lShldr",
                                            "lShldrBend", "lShldrTwist", "lForearm",
                                            "rShldr",     "rShldrBend",  "head"};
static const char *const bone_labels[BONES] = {"Hip",
                                               "Abdomen",
                                               "Left Shoulder",
                                               "Left Shoulder Bend",
                                               "Left Shoulder Twist",
                                               "left forearm",
                                               "Right Shoulder",
                                               "Right Shoulder Bend",
                                               "Head"};

/* Figure i: /data/Gen/Fig NN.dsf (NN = i), its figure node FigNN and the bones. */
static void ingest_library(struct fixture *f)
{
    for (int i = 0; i < FIGURES; i++) {
        char path[64], text[4096];
        snprintf(path, sizeof path, "/data/Gen/%s/Fig %02d.dsf", i % 2 ? "Odd" : "Even", i);
        int n = snprintf(text, sizeof text,
                         "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"type\":\"figure\"},"
                         "\"node_library\":[{\"id\":\"Fig%02d\",\"type\":\"figure\","
                         "\"label\":\"Generated %02d\"}",
                         i, i);
        for (int b = 0; b < BONES; b++)
            n += snprintf(text + n, sizeof text - (size_t)n,
                          ",{\"id\":\"%s\",\"type\":\"bone\",\"label\":\"%s\",\"parent\":\"#%s\"}",
                          bone_ids[b], bone_labels[b], b == 0 ? "" : "hip");
        snprintf(text + n, sizeof text - (size_t)n, "]}");
        /* the hip's parent is the figure */
        char *hip = strstr(text, "\"parent\":\"#\"");
        char fixed[4200];
        snprintf(fixed, sizeof fixed, "%.*s\"parent\":\"#Fig%02d\"%s", (int)(hip - text), text, i,
                 hip + strlen("\"parent\":\"#\""));
        fixture_ingest_text(f, path, fixed);
    }
    /* A scene of two figures: one present, one whose definition is missing. */
    fixture_ingest_text(
        f, "/Scenes/Gen/Two.duf",
        "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"type\":\"scene\"},"
        "\"node_library\":[{\"id\":\"Lamp\",\"type\":\"light\",\"label\":\"Lamp\"}],"
        "\"scene\":{\"nodes\":["
        "{\"id\":\"Fig00-1\",\"url\":\"/data/Gen/Even/Fig%2000.dsf#Fig00\","
        " \"name\":\"Fig00\",\"label\":\"Generated 00\",\"preview\":{\"type\":\"figure\"}},"
        "{\"id\":\"lShldr-1\",\"url\":\"/data/Gen/Even/Fig%2000.dsf#lShldr\","
        " \"name\":\"lShldr\",\"label\":\"Left Shoulder\",\"parent\":\"#Fig00-1\","
        " \"preview\":{\"type\":\"bone\"},"
        " \"rotation\":[{\"id\":\"z\",\"current_value\":30}]},"
        "{\"id\":\"Ghost-1\",\"url\":\"/data/Missing/Ghost.dsf#Ghost\","
        " \"name\":\"Ghost\",\"label\":\"Left Ghost\",\"preview\":{\"type\":\"figure\"}}"
        "]}}");
}

/* Every entry of every page of a search, with pages of `limit`. */
static json_t *search_all(struct fixture *f, struct catalog_search_params params, int limit,
                          int *pages)
{
    json_t *all = json_array();
    char limit_text[16], *cursor = NULL;
    snprintf(limit_text, sizeof limit_text, "%d", limit);
    params.limit = limit_text;
    *pages = 0;
    for (;;) {
        struct err err;
        json_t *answer = NULL;
        err_init(&err);
        params.cursor = cursor;
        if (catalog_search(f->cache, &params, &answer, &err) != 0) {
            harness_fail(__FILE__, __LINE__, "catalog_search: %s %s (%s)", err.code, err.detail,
                         err.field);
            err_free(&err);
            break;
        }
        (*pages)++;
        json_t *nodes = json_object_get(answer, "nodes");
        CHECK_MSG(json_array_size(nodes) <= (size_t)limit, "a page of %zu, limit %d",
                  json_array_size(nodes), limit);
        json_array_extend(all, nodes);
        free(cursor);
        cursor = json_is_string(json_object_get(answer, "next"))
                     ? strdup(json_string_value(json_object_get(answer, "next")))
                     : NULL;
        json_decref(answer);
        err_free(&err);
        if (cursor == NULL || *pages > 500)
            break;
    }
    free(cursor);
    return all;
}

static bool has_uri(json_t *list, const char *uri)
{
    size_t i;
    json_t *entry;
    json_array_foreach(list, i, entry) if (strcmp(json_string_value(json_object_get(entry, "uri")),
                                                  uri) == 0) return true;
    return false;
}

/* The search gives exactly `expected` (URIs), whatever the page size, each once. */
static void check_search(struct fixture *f, struct catalog_search_params params,
                         const char *const *expected, size_t count)
{
    static const int limits[] = {1, 2, 5, 1000};
    for (size_t l = 0; l < sizeof limits / sizeof limits[0]; l++) {
        int pages = 0;
        json_t *all = search_all(f, params, limits[l], &pages);
        CHECK_MSG(json_array_size(all) == count,
                  "name=%s label=%s type=%s file=%s kind=%s "
                  "limit %d: %zu hits, expected %zu",
                  params.name ? params.name : "", params.label ? params.label : "",
                  params.type ? params.type : "", params.file ? params.file : "",
                  params.kind ? params.kind : "", limits[l], json_array_size(all), count);
        for (size_t i = 0; i < count; i++)
            CHECK_MSG(has_uri(all, expected[i]), "limit %d: %s is missing", limits[l], expected[i]);
        /* no duplicates: each hit once */
        for (size_t i = 0; i < json_array_size(all); i++)
            for (size_t j = i + 1; j < json_array_size(all); j++)
                CHECK_MSG(!json_equal(json_object_get(json_array_get(all, i), "uri"),
                                      json_object_get(json_array_get(all, j), "uri")),
                          "limit %d: %s twice", limits[l],
                          json_string_value(json_object_get(json_array_get(all, i), "uri")));
        if (limits[l] == 1)
            CHECK_MSG(pages >= (int)count, "limit 1: %d pages for %zu hits", pages, count);
        json_decref(all);
    }
}

TEST(search_matches_exact_and_prefix_filters)
{
    struct fixture f;
    fixture_open(&f);
    ingest_library(&f);
    char uris[FIGURES * 3][96];
    const char *expected[FIGURES * 3 + 2];
    size_t n = 0;

    /* Exact name: every figure's lShldr, then the scene's instance. */
    for (int i = 0; i < FIGURES; i++) {
        snprintf(uris[n], sizeof uris[n], "/data/Gen/%s/Fig%%20%02d.dsf#lShldr",
                 i % 2 ? "Odd" : "Even", i);
        expected[n] = uris[n];
        n++;
    }
    expected[n++] = "/Scenes/Gen/Two.duf#lShldr-1";
    check_search(&f, (struct catalog_search_params){.name = "lShldr"}, expected, n);
    /* Prefix: lShldr, lShldrBend, lShldrTwist of each figure, and the instance. */
    int pages;
    json_t *all = search_all(&f, (struct catalog_search_params){.name = "lShldr*"}, 3, &pages);
    CHECK_INT(json_array_size(all), FIGURES * 3 + 1);
    /* Definitions come before instances, each part in the index's order. */
    CHECK_STR(json_string_value(json_object_get(json_array_get(all, FIGURES * 3), "kind")),
              "instance");
    for (size_t i = 1; i < FIGURES * 3; i++) {
        const char *a = json_string_value(json_object_get(json_array_get(all, i - 1), "name"));
        const char *b = json_string_value(json_object_get(json_array_get(all, i), "name"));
        CHECK_MSG(strcmp(a, b) <= 0, "names out of order: %s before %s", a, b);
    }
    json_decref(all);
    /* Names are case-sensitive; a prefix is not a substring. */
    check_search(&f, (struct catalog_search_params){.name = "lshldr*"}, expected, 0);
    check_search(&f, (struct catalog_search_params){.name = "Shldr*"}, expected, 0);

    /* Labels ignore ASCII case: "left forearm" is written lower-case in the files. */
    n = 0;
    for (int i = 0; i < FIGURES; i++) {
        snprintf(uris[n], sizeof uris[n], "/data/Gen/%s/Fig%%20%02d.dsf#lForearm",
                 i % 2 ? "Odd" : "Even", i);
        expected[n] = uris[n];
        n++;
    }
    check_search(&f, (struct catalog_search_params){.label = "LEFT FOREARM"}, expected, n);
    all = search_all(&f, (struct catalog_search_params){.label = "left*"}, 4, &pages);
    /* Left Shoulder, Left Shoulder Bend, Left Shoulder Twist, left forearm per figure, and
     * the instances "Left Shoulder" and "Left Ghost". */
    CHECK_INT(json_array_size(all), FIGURES * 4 + 2);
    json_decref(all);

    /* Type: figures are the definitions and two instances (one a stand-in). */
    n = 0;
    for (int i = 0; i < FIGURES; i++) {
        snprintf(uris[n], sizeof uris[n], "/data/Gen/%s/Fig%%20%02d.dsf#Fig%02d",
                 i % 2 ? "Odd" : "Even", i, i);
        expected[n] = uris[n];
        n++;
    }
    expected[n++] = "/Scenes/Gen/Two.duf#Fig00-1";
    expected[n++] = "/Scenes/Gen/Two.duf#Ghost-1";
    check_search(&f, (struct catalog_search_params){.type = "figure"}, expected, n);
    check_search(&f, (struct catalog_search_params){.type = "figure", .kind = "instance"},
                 expected + FIGURES, 2);
    check_search(&f, (struct catalog_search_params){.type = "fig*", .kind = "definition"}, expected,
                 FIGURES);
    all = search_all(&f, (struct catalog_search_params){.type = "figure", .kind = "instance"}, 10,
                     &pages);
    json_t *ghost = json_array_get(all, 1);
    CHECK_STR(json_string_value(json_object_get(ghost, "definition")),
              "/data/Missing/Ghost.dsf#Ghost");
    CHECK(json_is_true(json_object_get(ghost, "stand_in")));
    CHECK(json_is_false(json_object_get(json_array_get(all, 0), "stand_in")));
    CHECK_STR(json_string_value(json_object_get(ghost, "file")), "/Scenes/Gen/Two.duf");
    json_decref(all);

    /* File: exact (case-insensitive, written as URIs write it), a folder, a prefix. */
    const char *odd_heads[FIGURES];
    size_t odd = 0;
    for (int i = 1; i < FIGURES; i += 2) {
        snprintf(uris[odd], sizeof uris[odd], "/data/Gen/Odd/Fig%%20%02d.dsf#head", i);
        odd_heads[odd] = uris[odd];
        odd++;
    }
    check_search(&f, (struct catalog_search_params){.name = "head", .file = "/data/gen/odd/*"},
                 odd_heads, odd);
    check_search(&f, (struct catalog_search_params){.name = "head", .file = "/data/Gen/Odd*"},
                 odd_heads, odd);
    check_search(&f, (struct catalog_search_params){.name = "head", .file = "/data/Gen/O*"},
                 odd_heads, odd);
    check_search(
        &f, (struct catalog_search_params){.name = "head", .file = "/DATA/Gen/Odd/Fig%2001.dsf"},
        odd_heads, 1);
    all = search_all(&f, (struct catalog_search_params){.file = "/data/Gen/Odd/Fig 01.dsf"}, 3,
                     &pages);
    CHECK_INT(json_array_size(all), BONES + 1);
    json_decref(all);
    check_search(&f, (struct catalog_search_params){.file = "/Scenes/*", .kind = "instance"},
                 (const char *[]){"/Scenes/Gen/Two.duf#Fig00-1", "/Scenes/Gen/Two.duf#lShldr-1",
                                  "/Scenes/Gen/Two.duf#Ghost-1"},
                 3);
    /* All filters at once: the one left shoulder of figure 3. */
    check_search(&f,
                 (struct catalog_search_params){.name = "lShldr*",
                                                .label = "left shoulder",
                                                .type = "bone",
                                                .file = "/data/Gen/Odd/Fig%2003.dsf"},
                 (const char *[]){"/data/Gen/Odd/Fig%2003.dsf#lShldr"}, 1);
    fixture_close(&f);
}

TEST(search_refuses_what_it_cannot_read)
{
    struct fixture f;
    fixture_open(&f);
    ingest_library(&f);
    struct {
        struct catalog_search_params params;
        const char *code, *field;
    } bad[] = {
        {{0}, "invalid-parameter", "uri"},
        {{.name = ""}, "invalid-parameter", "name"},
        {{.name = "*"}, "invalid-parameter", "name"},
        {{.label = "\xff"}, "invalid-utf8", "label"},
        {{.type = "bone", .kind = "both"}, "invalid-parameter", "kind"},
        {{.file = "/data/../x*"}, "path-escape", "file"},
        {{.file = "/data/x.dsf#node"}, "invalid-parameter", "file"},
        {{.file = "/data/50%off.dsf"}, "invalid-uri", "file"},
        {{.name = "hip", .cursor = "garbage"}, "invalid-parameter", "cursor"},
        {{.name = "hip", .cursor = "dl"}, "invalid-parameter", "cursor"},
        {{.name = "hip", .cursor = "dn.zz.1.2"}, "invalid-parameter", "cursor"},
        {{.name = "hip", .cursor = "dn.6869.1"}, "invalid-parameter", "cursor"},
        {{.name = "hip", .kind = "definition", .cursor = "in"}, "invalid-parameter", "cursor"},
        {{.name = "hip", .limit = "0"}, "invalid-parameter", "limit"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        struct err err;
        json_t *answer = NULL;
        err_init(&err);
        CHECK_MSG(catalog_search(f.cache, &bad[i].params, &answer, &err) == -1, "case %zu passed",
                  i);
        CHECK_MSG(strcmp(err.code, bad[i].code) == 0 && strcmp(err.field, bad[i].field) == 0,
                  "case %zu: %s (%s), expected %s (%s): %s", i, err.code, err.field, bad[i].code,
                  bad[i].field, err.detail);
        CHECK(answer == NULL);
        err_free(&err);
    }
    fixture_close(&f);
}

/* The plan of a search by `by` on definitions or instances, the other filters set too. */
static char *plan_of(struct fixture *f, bool instances, enum cache_search_by by)
{
    struct cache_search search = {
        .instances = instances,
        .by = by,
        .name = {"lShldr", "lShldr\xff"},
        .label = {"left", "left\xff"},
        .type = {"bone", "bone"},
        .file = {"/data/gen/", "/data/gen/\xff"},
        .limit = 10,
    };
    struct err err;
    char *plan = NULL;
    err_init(&err);
    if (cache_search_plan(f->cache, &search, &plan, &err) != 0)
        harness_fail(__FILE__, __LINE__, "cache_search_plan: %s", err.detail);
    err_free(&err);
    return plan;
}

TEST(every_search_is_served_by_an_index)
{
    struct fixture f;
    fixture_open(&f);
    ingest_library(&f);
    static const struct {
        bool instances;
        enum cache_search_by by;
        const char *index;
    } expected[] = {
        {false, CACHE_BY_NAME, "nodes_search_name"},
        {false, CACHE_BY_LABEL, "nodes_search_label"},
        {false, CACHE_BY_TYPE, "nodes_search_type"},
        {false, CACHE_BY_FILE, "nodes_by_ordinal"},
        {true, CACHE_BY_NAME, "instances_search_name"},
        {true, CACHE_BY_LABEL, "instances_search_label"},
        {true, CACHE_BY_TYPE, "instances_search_type"},
        {true, CACHE_BY_FILE, "instances_by_ordinal"},
    };
    for (size_t i = 0; i < sizeof expected / sizeof expected[0]; i++) {
        char *plan = plan_of(&f, expected[i].instances, expected[i].by);
        if (plan == NULL)
            continue;
        printf("# %s by %d:\n%s", expected[i].instances ? "instances" : "definitions",
               (int)expected[i].by, plan);
        CHECK_MSG(strstr(plan, expected[i].index) != NULL, "%s is not used:\n%s", expected[i].index,
                  plan);
        /* Walked, not scanned; and in the index's order, not sorted afterwards. */
        CHECK_MSG(strstr(plan, "SCAN") == NULL, "a scan:\n%s", plan);
        CHECK_MSG(strstr(plan, "TEMP B-TREE") == NULL, "a sort:\n%s", plan);
        if (expected[i].by == CACHE_BY_FILE)
            CHECK_MSG(strstr(plan, "sqlite_autoindex_files_1") != NULL &&
                          strstr(plan, "path_key>? AND path_key<?") != NULL,
                      "the files are not walked by path key:\n%s", plan);
        free(plan);
    }
    /* Files by type walk the type's index; since alone, the time index. */
    struct err err;
    char *plan = NULL;
    err_init(&err);
    CHECK_INT(cache_files_plan(f.cache, "figure", NULL, &plan, &err), 0);
    CHECK_MSG(plan != NULL && strstr(plan, "files_by_type") != NULL && strstr(plan, "SCAN") == NULL,
              "%s", plan);
    free(plan);
    plan = NULL;
    CHECK_INT(cache_files_plan(f.cache, NULL, "2024-01-01T00:00:00.000Z", &plan, &err), 0);
    CHECK_MSG(plan != NULL && strstr(plan, "files_by_ingested") != NULL &&
                  strstr(plan, "SCAN") == NULL,
              "%s", plan);
    free(plan);
    err_free(&err);
    fixture_close(&f);
}

TEST(the_plan_check_sees_a_missing_index)
{
    /* The same check fails when the index is not there: it is not true of any plan. */
    struct fixture f;
    fixture_open(&f);
    ingest_library(&f);
    char db[128];
    sqlite3 *raw = NULL;
    snprintf(db, sizeof db, "%s", f.db);
    CHECK_INT(sqlite3_open(db, &raw), SQLITE_OK);
    CHECK_INT(sqlite3_exec(raw, "DROP INDEX nodes_search_name", NULL, NULL, NULL), SQLITE_OK);
    sqlite3_close(raw);
    /* A new connection reads the schema as it is now. */
    struct err err;
    err_init(&err);
    cache_close(f.cache);
    f.cache = NULL;
    CHECK_INT(cache_open(db, &f.cache, &err), 0);
    err_free(&err);
    char *plan = plan_of(&f, false, CACHE_BY_NAME);
    CHECK_MSG(plan != NULL && strstr(plan, "nodes_search_name") == NULL &&
                  (strstr(plan, "SCAN") != NULL || strstr(plan, "TEMP B-TREE") != NULL),
              "without its index the name search still looks indexed:\n%s", plan);
    free(plan);
    fixture_close(&f);
}

TEST(scene_files_list_definitions_then_instances)
{
    struct fixture f;
    fixture_open(&f);
    ingest_library(&f);
    static const char *const order[] = {"/Scenes/Gen/Two.duf#Lamp", "/Scenes/Gen/Two.duf#Fig00-1",
                                        "/Scenes/Gen/Two.duf#lShldr-1",
                                        "/Scenes/Gen/Two.duf#Ghost-1"};
    for (int limit = 1; limit <= 5; limit++) {
        char limit_text[8], *cursor = NULL;
        snprintf(limit_text, sizeof limit_text, "%d", limit);
        size_t seen = 0;
        for (int page = 0; page < 10; page++) {
            struct err err;
            json_t *answer = NULL;
            err_init(&err);
            CHECK_INT(catalog_file_nodes(f.cache, "/scenes/gen/two.duf", cursor, limit_text,
                                         &answer, &err),
                      0);
            json_t *entry;
            size_t i;
            json_array_foreach(json_object_get(answer, "nodes"), i, entry)
            {
                CHECK_MSG(seen < 4 && strcmp(json_string_value(json_object_get(entry, "uri")),
                                             order[seen]) == 0,
                          "limit %d: entry %zu is %s", limit, seen,
                          json_string_value(json_object_get(entry, "uri")));
                CHECK_STR(json_string_value(json_object_get(entry, "kind")),
                          seen == 0 ? "definition" : "instance");
                seen++;
            }
            free(cursor);
            cursor = json_is_string(json_object_get(answer, "next"))
                         ? strdup(json_string_value(json_object_get(answer, "next")))
                         : NULL;
            json_decref(answer);
            err_free(&err);
            if (cursor == NULL)
                break;
        }
        CHECK_MSG(seen == 4, "limit %d: %zu entries", limit, seen);
    }
    struct err err;
    json_t *answer = NULL;
    err_init(&err);
    CHECK_INT(catalog_file_nodes(f.cache, "/Scenes/Gen/Two.duf", NULL, NULL, &answer, &err), 0);
    json_t *shoulder = json_array_get(json_object_get(answer, "nodes"), 2);
    CHECK_STR(json_string_value(json_object_get(shoulder, "parent")), "#Fig00-1");
    CHECK_STR(json_string_value(json_object_get(shoulder, "definition")),
              "/data/Gen/Even/Fig%2000.dsf#lShldr");
    CHECK_STR(json_string_value(json_object_get(shoulder, "type")), "bone");
    CHECK(json_is_false(json_object_get(shoulder, "stand_in")));
    CHECK(json_is_true(
        json_object_get(json_array_get(json_object_get(answer, "nodes"), 3), "stand_in")));
    json_decref(answer);
    const char *bad[] = {"i", "ix", "x1", "-1", "i-1"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        err_clear(&err);
        CHECK_INT(catalog_file_nodes(f.cache, "/Scenes/Gen/Two.duf", bad[i], NULL, &answer, &err),
                  -1);
        CHECK_STR(err.field, "cursor");
    }
    err_free(&err);
    fixture_close(&f);
}

TEST(instances_answer_as_instances)
{
    struct fixture f;
    fixture_open(&f);
    ingest_library(&f);
    struct err err;
    json_t *node = NULL;
    err_init(&err);
    CHECK_INT(catalog_node(f.cache, "/Scenes/Gen/Two.duf#lShldr-1", &node, &err), 0);
    CHECK_STR(json_string_value(json_object_get(node, "kind")), "instance");
    CHECK_STR(json_string_value(json_object_get(node, "parent")), "/Scenes/Gen/Two.duf#Fig00-1");
    CHECK_STR(json_string_value(json_object_get(node, "definition")),
              "/data/Gen/Even/Fig%2000.dsf#lShldr");
    CHECK(json_is_false(json_object_get(node, "stand_in")));
    CHECK(json_real_value(json_object_get(
              json_object_get(json_object_get(json_object_get(node, "overrides"), "rotation"), "z"),
              "current_value")) == 30 ||
          json_integer_value(json_object_get(
              json_object_get(json_object_get(json_object_get(node, "overrides"), "rotation"), "z"),
              "current_value")) == 30);
    json_decref(node);
    node = NULL;
    CHECK_INT(catalog_node(f.cache, "/Scenes/Gen/Two.duf#Fig00-1", &node, &err), 0);
    json_t *children = json_object_get(node, "children");
    CHECK_INT(json_array_size(children), 1);
    CHECK_STR(json_string_value(json_array_get(children, 0)), "/Scenes/Gen/Two.duf#lShldr-1");
    json_decref(node);
    node = NULL;
    CHECK_INT(catalog_node(f.cache, "/Scenes/Gen/Two.duf#Ghost-1", &node, &err), 0);
    CHECK(json_is_true(json_object_get(node, "stand_in")));
    CHECK(json_is_null(json_object_get(node, "parent")));
    json_decref(node);
    node = NULL;
    /* The scene's own definitions still answer as definitions. */
    CHECK_INT(catalog_node(f.cache, "/Scenes/Gen/Two.duf#Lamp", &node, &err), 0);
    CHECK_STR(json_string_value(json_object_get(node, "kind")), "definition");
    CHECK_STR(json_string_value(json_object_get(node, "type")), "light");
    json_decref(node);
    node = NULL;
    CHECK_INT(catalog_node(f.cache, "/Scenes/Gen/Two.duf#Nobody", &node, &err), -1);
    CHECK_STR(err.code, "node-not-found");
    err_free(&err);
    fixture_close(&f);
}

TEST(files_filter_by_type_and_since)
{
    struct fixture f;
    fixture_open(&f);
    ingest_library(&f);
    struct err err;
    json_t *answer = NULL;
    err_init(&err);
    CHECK_INT(catalog_files_filtered(f.cache, NULL, "1000", "scene", NULL, &answer, &err), 0);
    CHECK_INT(json_array_size(json_object_get(answer, "files")), 1);
    json_decref(answer);
    /* Pages of the figures, by path. */
    char *cursor = NULL;
    size_t total = 0;
    for (int page = 0; page < 20; page++) {
        CHECK_INT(catalog_files_filtered(f.cache, cursor, "5", "figure", NULL, &answer, &err), 0);
        total += json_array_size(json_object_get(answer, "files"));
        free(cursor);
        cursor = json_is_string(json_object_get(answer, "next"))
                     ? strdup(json_string_value(json_object_get(answer, "next")))
                     : NULL;
        json_decref(answer);
        if (cursor == NULL)
            break;
    }
    CHECK_INT(total, FIGURES);
    /* since: every written form of one instant in the past lists everything... */
    static const char *const past[] = {"2000-01-01T00:00:00Z",
                                       "2000-01-01t00:00:00z",
                                       "2000-01-01T01:00:00+01:00",
                                       "2000-01-01T01:00:00 01:00",
                                       "1999-12-31T23:00:00.123456-01:00",
                                       "2000-02-29T00:00:00Z",
                                       "1999-12-31T23:59:60Z"};
    for (size_t i = 0; i < sizeof past / sizeof past[0]; i++) {
        CHECK_MSG(catalog_files_filtered(f.cache, NULL, "1000", NULL, past[i], &answer, &err) == 0,
                  "%s: %s", past[i], err.detail);
        CHECK_MSG(json_array_size(json_object_get(answer, "files")) == FIGURES + 1, "%s: %zu",
                  past[i], json_array_size(json_object_get(answer, "files")));
        json_decref(answer);
    }
    /* ...one in the future nothing, with a type or not. */
    CHECK_INT(
        catalog_files_filtered(f.cache, NULL, NULL, NULL, "2999-01-01T00:00:00Z", &answer, &err),
        0);
    CHECK_INT(json_array_size(json_object_get(answer, "files")), 0);
    json_decref(answer);
    CHECK_INT(catalog_files_filtered(f.cache, NULL, NULL, "figure", "2999-01-01T00:00:00Z", &answer,
                                     &err),
              0);
    CHECK_INT(json_array_size(json_object_get(answer, "files")), 0);
    json_decref(answer);
    /* The time of the newest file itself is included (at or after). */
    CHECK_INT(catalog_files_filtered(f.cache, NULL, NULL, "scene", NULL, &answer, &err), 0);
    char newest[40];
    snprintf(newest, sizeof newest, "%s",
             json_string_value(json_object_get(json_array_get(json_object_get(answer, "files"), 0),
                                               "ingested_at")));
    json_decref(answer);
    CHECK_INT(catalog_files_filtered(f.cache, NULL, NULL, "scene", newest, &answer, &err), 0);
    CHECK_INT(json_array_size(json_object_get(answer, "files")), 1);
    json_decref(answer);
    static const char *const bad[] = {"yesterday",
                                      "2024-01-01",
                                      "2024-02-30T00:00:00Z",
                                      "2024-13-01T00:00:00Z",
                                      "2024-01-01T24:00:00Z",
                                      "2024-01-01T00:00:00",
                                      "2024-01-01T00:00:00+0100",
                                      "2024-01-01T00:00:00.Z",
                                      "2024-01-01T00:00:00Zjunk",
                                      "2024-01-01 00:00:00Z"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        err_clear(&err);
        CHECK_MSG(catalog_files_filtered(f.cache, NULL, NULL, NULL, bad[i], &answer, &err) == -1,
                  "%s was taken", bad[i]);
        CHECK_STR(err.field, "since");
    }
    err_clear(&err);
    CHECK_INT(catalog_files_filtered(f.cache, NULL, NULL, "\xff", NULL, &answer, &err), -1);
    CHECK_STR(err.code, "invalid-utf8");
    err_free(&err);
    fixture_close(&f);
}

TEST(a_schema_5_cache_is_migrated_and_searchable)
{
    /* A cache as a dsond of schema 5 left it: migrations 1 to 5, a scene row. */
    struct fixture f;
    CHECK(schema_migration_count >= 6);
    if (fixture_create_at_schema(&f, 5) != 0) {
        fixture_close(&f);
        return;
    }
    sqlite3 *raw = NULL;
    CHECK_INT(sqlite3_open(f.db, &raw), SQLITE_OK);
    static const char rows[] =
        "INSERT INTO files (file_id, path, path_key, sha256, bytes, inflated_bytes, encoding,"
        " node_count, generation, ingested_at, asset_type) VALUES (1, '/Scenes/Old.duf',"
        " '/scenes/old.duf', 'x', 1, 1, 'plain', 0, 1, '2020-01-01T00:00:00.000Z', 'scene');"
        "INSERT INTO instances (file_id, instance_id, ordinal, name, url, parent_in_place, preview)"
        " VALUES (1, 'Fig-1', 0, 'Fig', '/data/F.dsf#Fig', 0, '{\"type\":\"figure\"}'),"
        " (1, 'Odd-1', 1, 'Odd', '/data/F.dsf#Odd', 0, '{\"type\":7}'),"
        " (1, 'None-1', 2, 'None', '/data/F.dsf#None', 0, NULL);";
    CHECK_MSG(sqlite3_exec(raw, rows, NULL, NULL, NULL) == SQLITE_OK, "%s", sqlite3_errmsg(raw));
    sqlite3_close(raw);
    struct err err;
    err_init(&err);
    CHECK_INT(fixture_reopen(&f), 0);
    CHECK_INT(cache_schema_version(f.cache), schema_migration_count);
    int pages;
    json_t *figures = search_all(&f, (struct catalog_search_params){.type = "figure"}, 10, &pages);
    CHECK_INT(json_array_size(figures), 1);
    CHECK_STR(json_string_value(json_object_get(json_array_get(figures, 0), "uri")),
              "/Scenes/Old.duf#Fig-1");
    json_decref(figures);
    /* A preview type that is not text, or no preview: no type, found by name. */
    json_t *named = search_all(&f, (struct catalog_search_params){.name = "Odd"}, 10, &pages);
    CHECK_INT(json_array_size(named), 1);
    CHECK(json_is_null(json_object_get(json_array_get(named, 0), "type")));
    json_decref(named);
    json_t *files = NULL;
    CHECK_INT(
        catalog_files_filtered(f.cache, NULL, NULL, "scene", "2019-12-31T23:59:59Z", &files, &err),
        0);
    CHECK_INT(json_array_size(json_object_get(files, "files")), 1);
    json_decref(files);
    err_free(&err);
    fixture_close(&f);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "catalog");
}
