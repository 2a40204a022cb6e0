/*
 * test_hierarchy: hierarchy walks through the core API on shapes that made
 * them quadratic or recursive: a 100,000-node chain (its leaf, its root's
 * whole subtree, keys on it), a child claimed by two parents that loop,
 * requests refused before anything is read, and the orders and parents
 * that reading a file whole must keep.
 */
#define _GNU_SOURCE
#include <jansson.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cache.h"
#include "fixture.h"
#include "harness.h"
#include "ingest.h"
#include "query.h"

#define CHAIN        "/data/deep/Chain.dsf"
#define CHAIN_LENGTH 100000

/* Node i's own offset: the translation that the chain adds up. */
static double offset_x(size_t i)
{
    return (double)(i % 7 + 1);
}

static double offset_y(size_t i)
{
    return (double)(i % 3) - 1.0;
}

/* n0 (a figure) .. n{count-1}, each the parent of the next, each translated
 * by its offsets. Written by hand, as a generator would: a jansson tree of
 * it would cost more than the test. New text (free). */
static char *chain_text(size_t count, size_t *len)
{
    size_t capacity = 256 + count * 128, used = 0;
    char *text = malloc(capacity);
    if (text == NULL)
        return NULL;
    used += (size_t)snprintf(text + used, capacity - used,
                             "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"%s\"},"
                             "\"node_library\":[",
                             CHAIN);
    for (size_t i = 0; i < count; i++) {
        char parent[48] = "";
        if (i > 0)
            snprintf(parent, sizeof parent, ",\"parent\":\"#n%zu\"", i - 1);
        used += (size_t)snprintf(text + used, capacity - used,
                                 "%s{\"id\":\"n%zu\",\"type\":\"%s\"%s,\"translation\":"
                                 "[{\"id\":\"x\",\"value\":%g},{\"id\":\"y\",\"value\":%g}]}",
                                 i > 0 ? "," : "", i, i == 0 ? "figure" : "bone", parent,
                                 offset_x(i), offset_y(i));
    }
    used += (size_t)snprintf(text + used, capacity - used, "]}");
    *len = used;
    return text;
}

/* The chain in a fresh fixture whose limits fit it. The query deadline
 * stays on, at 15 s (90 under sanitizers): the linear walk takes a few
 * seconds on a busy two-core machine, the quadratic one took 19 on an idle
 * one, so a walk that is quadratic again fails here with query-timeout
 * rather than passing slowly. */
static int open_chain(struct fixture *f)
{
    size_t len = 0;
    fixture_open(f);
    f->limits.nodes_per_file = CHAIN_LENGTH;
    f->limits.nodes_per_query = CHAIN_LENGTH;
    f->limits.query_seconds = 15;
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_UNDEFINED__)
    f->limits.query_seconds = 90;
#endif
    char *text = chain_text(CHAIN_LENGTH, &len);
    if (text == NULL) {
        harness_fail(__FILE__, __LINE__, "out of memory");
        return -1;
    }
    int rc = fixture_ingest(f, CHAIN, text, len, NULL);
    free(text);
    return rc;
}

/* Runs `request` (stolen) into the answer's text (new), or NULL after
 * recording the failure. The text rather than a jansson tree: the whole
 * chain is 30 MB of answer. */
static char *query_text(struct fixture *f, json_t *request, size_t *len)
{
    struct err err;
    char *text = NULL;
    err_init(&err);
    if (query_transforms_text(NULL, f->cache, &f->limits, request, &text, len, NULL, &err) != 0) {
        harness_fail(__FILE__, __LINE__, "query: %s %s", err.code, err.detail);
        text = NULL;
    }
    json_decref(request);
    err_free(&err);
    return text;
}

/* The first `needle` in `text` at or after `at`, just past it; NULL when
 * none. By hand rather than strstr: sanitizers measure the whole rest of a
 * 30 MB text on every call, which made the scan quadratic. */
static const char *past(const char *at, const char *needle)
{
    size_t n = strlen(needle);
    for (; *at != '\0'; at++) {
        size_t k = 0;
        while (k < n && at[k] == needle[k])
            k++;
        if (k == n)
            return at + n;
    }
    return NULL;
}

/* Each answered node of the chain: its index (from "id":"nK") and
 * position, in answer order. Returns how many were read. */
static size_t read_positions(const char *text, long *index, double (*position)[3], size_t max)
{
    size_t count = 0;
    for (const char *at = past(text, "\"id\":\"n"); at != NULL && count < max;
         at = past(at, "\"id\":\"n")) {
        index[count] = strtol(at, NULL, 10);
        const char *p = past(at, "\"position\":[");
        if (p == NULL)
            break;
        for (int axis = 0; axis < 3; axis++) {
            char *end = NULL;
            position[count][axis] = strtod(p, &end);
            p = end + 1; /* past the comma or the bracket */
        }
        count++;
    }
    return count;
}

TEST(a_100000_node_chain_answers_its_leaf_and_its_root_subtree)
{
    struct fixture f;
    if (open_chain(&f) != 0) {
        fixture_close(&f);
        return;
    }
    double sum_x = 0, sum_y = 0;
    for (size_t i = 0; i < CHAIN_LENGTH; i++) {
        sum_x += offset_x(i);
        sum_y += offset_y(i);
    }
    char leaf[64];
    snprintf(leaf, sizeof leaf, CHAIN "#n%d", CHAIN_LENGTH - 1);
    size_t len = 0;
    char *text = query_text(&f, json_pack("{s:[s]}", "nodes", leaf), &len);
    long index[2];
    double position[2][3];
    size_t count = text != NULL ? read_positions(text, index, position, 2) : 0;
    CHECK_INT(count, 1);
    if (count == 1) {
        CHECK_INT(index[0], CHAIN_LENGTH - 1);
        /* Whole numbers all the way: the sum is exact. */
        CHECK_NEAR(position[0][0], sum_x, 0);
        CHECK_NEAR(position[0][1], sum_y, 0);
        CHECK_NEAR(position[0][2], 0, 0);
    }
    free(text);

    /* Keys on the chain: by id at the top, by a breadth-first @selection
     * search halfway down (the search must not walk the chain for each
     * candidate), and the leaf moves by both. */
    text =
        query_text(&f,
                   json_pack("{s:[s], s:{s:f, s:f}}", "nodes", leaf, "channels", "n0?translation/x",
                             101.0, "name://@selection/n50000:?translation/z/value", 5.0),
                   &len);
    count = text != NULL ? read_positions(text, index, position, 2) : 0;
    CHECK_INT(count, 1);
    if (count == 1) {
        CHECK_NEAR(position[0][0], sum_x + 100, 0);
        CHECK_NEAR(position[0][1], sum_y, 0);
        CHECK_NEAR(position[0][2], 5, 0);
    }
    CHECK(text != NULL && strstr(text, "\"unmatched\":[]") != NULL);
    free(text);

    /* The root's whole subtree: every node of the chain (one ingest for
     * both halves of the test: it is most of its time). */
    text = query_text(&f, json_pack("{s:s}", "figure", CHAIN "#n0"), &len);
    long *all_index = calloc(CHAIN_LENGTH + 1, sizeof *all_index);
    double(*all_position)[3] = calloc(CHAIN_LENGTH + 1, sizeof *all_position);
    count = text != NULL && all_index != NULL && all_position != NULL
                ? read_positions(text, all_index, all_position, CHAIN_LENGTH + 1)
                : 0;
    CHECK_INT(count, CHAIN_LENGTH);
    /* Parents first, so the chain in order; each node at the running sum. */
    double x = 0, y = 0;
    size_t wrong = 0;
    for (size_t k = 0; k < count; k++) {
        x += offset_x(k);
        y += offset_y(k);
        if (all_index[k] != (long)k || all_position[k][0] != x || all_position[k][1] != y ||
            all_position[k][2] != 0) {
            if (wrong++ < 5)
                harness_fail(__FILE__, __LINE__,
                             "entry %zu: n%ld at (%g, %g, %g), expected n%zu at (%g, %g, 0)", k,
                             all_index[k], all_position[k][0], all_position[k][1],
                             all_position[k][2], k, x, y);
        }
    }
    CHECK_INT(wrong, 0);
    free(all_index);
    free(all_position);
    free(text);
    fixture_close(&f);
}

/*
 * A child claimed by two parents: Wear.dsf#c names Base.dsf#s as its
 * parent, and hangs under the character derived from it (Char.dsf#d, whose
 * source is s); s itself hangs under c's child c2. The claim closes a
 * loop (s -> c2 -> c -> s), found once the trees are whole.
 */
TEST(a_child_claimed_by_a_parent_below_it_is_a_reference_cycle)
{
    struct fixture f;
    struct err err;
    json_t *answer = NULL;
    fixture_open(&f);
    err_init(&err);
    fixture_ingest_text(&f, "/data/t/Base.dsf",
                        "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"node_library\":["
                        "{\"id\":\"s\",\"type\":\"figure\",\"parent\":\"/data/t/Wear.dsf#c2\"}]}");
    fixture_ingest_text(&f, "/data/t/Char.dsf",
                        "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"node_library\":["
                        "{\"id\":\"d\",\"type\":\"figure\",\"source\":\"/data/t/Base.dsf#s\"}]}");
    fixture_ingest_text(&f, "/data/t/Wear.dsf",
                        "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"node_library\":["
                        "{\"id\":\"c\",\"type\":\"bone\",\"parent\":\"/data/t/Base.dsf#s\"},"
                        "{\"id\":\"c2\",\"type\":\"bone\",\"parent\":\"#c\"}]}");
    json_t *request = json_pack("{s:s}", "figure", "/data/t/Char.dsf#d");
    CHECK(query_transforms(f.cache, &f.limits, request, &answer, &err) != 0);
    CHECK_STR(err.code, "reference-cycle");
    json_t *cycle = json_object_get(err.extra, "cycle");
    CHECK_INT(json_array_size(cycle), 3);
    CHECK_STR(json_string_value(json_array_get(cycle, 0)), "/data/t/Base.dsf#s");
    CHECK_STR(json_string_value(json_array_get(cycle, 2)), "/data/t/Wear.dsf#c");
    json_decref(answer);
    json_decref(request);
    err_free(&err);
    fixture_close(&f);
}

/* The answer's nodes as "uri<parent" (or "uri<" for a root), in order,
 * one line each: what a walk added, in the order it added it. */
static void answer_shape(const json_t *answer, char *out, size_t size)
{
    size_t i, used = 0;
    const json_t *entry;
    out[0] = '\0';
    json_array_foreach(json_object_get(answer, "nodes"), i, entry)
    {
        const char *parent = json_string_value(json_object_get(entry, "parent"));
        used += (size_t)snprintf(out + used, size - used, "%s<%s\n",
                                 json_string_value(json_object_get(entry, "uri")),
                                 parent != NULL ? parent : "");
        if (used >= size)
            break;
    }
}

/* A file is read whole (its nodes in one statement, the parent references
 * into it in another) and joined in memory; the walk must answer what it
 * answered reading node by node: children from other files in the order
 * of file key then position (not id), a name-scheme parent among
 * namesakes taking the first by position, a child that two namesakes
 * claim hanging under the first, a derived figure taking the base's
 * children from other files but not the base's own skeleton, a reference
 * by id to an id that is only a name (w4) the child of nothing, and a
 * parent id that a file already read does not have reported missing. */
TEST(files_read_whole_answer_what_node_by_node_reads_answered)
{
    struct fixture f;
    char shape[2048];
    fixture_open(&f);
    fixture_ingest_text(&f, "/data/t/Base.dsf",
                        "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"node_library\":["
                        "{\"id\":\"fig\",\"type\":\"figure\"},"
                        "{\"id\":\"zz\",\"type\":\"bone\",\"parent\":\"#fig\"},"
                        "{\"id\":\"hip\",\"type\":\"bone\",\"parent\":\"#fig\"},"
                        "{\"id\":\"b\",\"name\":\"twin\",\"type\":\"bone\",\"parent\":\"#hip\"},"
                        "{\"id\":\"a\",\"name\":\"twin\",\"type\":\"bone\",\"parent\":\"#hip\"}]}");
    fixture_ingest_text(
        &f, "/data/t/Wear.dsf",
        "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"node_library\":["
        "{\"id\":\"w\",\"type\":\"figure\",\"parent\":\"/data/t/Base.dsf#hip\"},"
        "{\"id\":\"w2\",\"type\":\"bone\",\"parent\":\"name:/data/t/Base.dsf#twin\"},"
        "{\"id\":\"w3\",\"type\":\"bone\",\"parent\":\"#w\"},"
        "{\"id\":\"w4\",\"type\":\"bone\",\"parent\":\"/data/t/Base.dsf#twin\"}]}");
    fixture_ingest_text(&f, "/data/t/Acc.dsf",
                        "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"node_library\":["
                        "{\"id\":\"c\",\"type\":\"node\",\"parent\":\"/data/t/Base.dsf#hip\"}]}");
    fixture_ingest_text(&f, "/data/t/Char.dsf",
                        "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"node_library\":["
                        "{\"id\":\"d\",\"type\":\"figure\",\"source\":\"/data/t/Base.dsf#fig\"},"
                        "{\"id\":\"dh\",\"type\":\"bone\",\"parent\":\"#d\","
                        "\"source\":\"/data/t/Base.dsf#hip\"}]}");
    fixture_ingest_text(&f, "/data/t/Broken.dsf",
                        "{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"node_library\":["
                        "{\"id\":\"x\",\"type\":\"bone\",\"parent\":\"/data/t/Base.dsf#gone\"}]}");

    json_t *answer = fixture_query(&f, json_pack("{s:s}", "figure", "/data/t/Base.dsf#fig"));
    answer_shape(answer, shape, sizeof shape);
    CHECK_STR(shape, "/data/t/Base.dsf#fig<\n"
                     "/data/t/Base.dsf#zz</data/t/Base.dsf#fig\n"
                     "/data/t/Base.dsf#hip</data/t/Base.dsf#fig\n"
                     "/data/t/Acc.dsf#c</data/t/Base.dsf#hip\n"
                     "/data/t/Base.dsf#b</data/t/Base.dsf#hip\n"
                     "/data/t/Base.dsf#a</data/t/Base.dsf#hip\n"
                     "/data/t/Wear.dsf#w</data/t/Base.dsf#hip\n"
                     "/data/t/Wear.dsf#w2</data/t/Base.dsf#b\n"
                     "/data/t/Wear.dsf#w3</data/t/Wear.dsf#w\n");
    json_decref(answer);

    answer = fixture_query(&f, json_pack("{s:s}", "figure", "/data/t/Char.dsf#d"));
    answer_shape(answer, shape, sizeof shape);
    CHECK_STR(shape, "/data/t/Char.dsf#d<\n"
                     "/data/t/Char.dsf#dh</data/t/Char.dsf#d\n"
                     "/data/t/Acc.dsf#c</data/t/Char.dsf#dh\n"
                     "/data/t/Wear.dsf#w</data/t/Char.dsf#dh\n"
                     "/data/t/Wear.dsf#w3</data/t/Wear.dsf#w\n");
    json_decref(answer);

    answer = fixture_query(&f, json_pack("{s:[s]}", "nodes", "/data/t/Wear.dsf#w2"));
    answer_shape(answer, shape, sizeof shape);
    CHECK_STR(shape, "/data/t/Wear.dsf#w2</data/t/Base.dsf#b\n");
    json_decref(answer);

    struct err err;
    err_init(&err);
    answer = NULL;
    json_t *request = json_pack("{s:[s,s]}", "nodes", "/data/t/Base.dsf#a", "/data/t/Broken.dsf#x");
    CHECK(query_transforms(f.cache, &f.limits, request, &answer, &err) != 0);
    CHECK_STR(err.code, "unresolved-parent");
    CHECK_STR(json_string_value(json_array_get(json_object_get(err.extra, "missing"), 0)),
              "/data/t/Base.dsf#gone");
    json_decref(answer);
    json_decref(request);
    err_free(&err);
    fixture_close(&f);
}

/* What can be refused without the cache is refused before anything is
 * read: a bad key, node URI or pose beside a figure that is not there
 * answers its own error, not file-not-found. */
TEST(bad_requests_are_refused_before_any_loading)
{
    struct fixture f;
    fixture_open(&f);
    static const struct {
        const char *request, *code, *field;
    } cases[] = {
        {"{\"figure\":\"/data/none/Missing.dsf#x\",\"channels\":{\"x?rotation/q\":1}}",
         "unknown-property", "x?rotation/q"},
        {"{\"figure\":\"/data/none/Missing.dsf#x\",\"channels\":{\"?\":1}}", "invalid-channel-key",
         "?"},
        {"{\"nodes\":[\"/data/none/Missing.dsf#x\",\"/data/none/Other.dsf\"]}", "invalid-uri",
         "nodes/1"},
        {"{\"nodes\":[\"#x\"]}", "invalid-uri", "nodes/0"},
        {"{\"nodes\":[\"/data/none/Missing.dsf#x\",\"/data/../etc/File.dsf#y\"]}", "path-escape",
         "nodes/1"},
        {"{\"figure\":\"/data/none/Missing.dsf#x\",\"pose\":\"#p\"}", "invalid-uri", "pose"},
        {"{\"figure\":\"/data/none/Missing.dsf#x\",\"pose\":\"/data/../p.duf\"}", "path-escape",
         "pose"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        struct err err;
        json_t *answer = NULL;
        err_init(&err);
        json_t *request = json_loads(cases[i].request, 0, NULL);
        CHECK_MSG(request != NULL, "case %zu does not parse", i);
        int rc = query_transforms(f.cache, &f.limits, request, &answer, &err);
        CHECK_MSG(rc != 0 && strcmp(err.code, cases[i].code) == 0 &&
                      strcmp(err.field, cases[i].field) == 0,
                  "case %zu: %s at \"%s\" (%s), expected %s at \"%s\"", i, err.code, err.field,
                  err.detail, cases[i].code, cases[i].field);
        json_decref(answer);
        json_decref(request);
        err_free(&err);
    }
    fixture_close(&f);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "hierarchy");
}
