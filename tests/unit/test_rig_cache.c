/*
 * test_rig_cache: compiled rigs kept in a rig cache (rig_cache_new,
 * query_transforms_text with a rig cache) and dropped by the cache's write
 * listener (cache_set_write_listener with rig_cache_file_written): a write
 * to a morph, a figure or a scene invalidates exactly the rigs built from
 * it; identical bytes invalidate nothing; a rig is built once however many
 * threads ask for it at once; a build that a write overtakes is used once;
 * failures are not kept; the memory bound evicts the least recently used.
 *
 * Files (documents written with ' for "):
 *   FigA.dsf   FigA > hipA (0,100,0) > tipA (0,150,0)
 *   FigB.dsf   FigB > hipB (0,90,0)  > tipB (0,140,0)
 *   MorphA.dsf DA on FigA: hipA rotation/z += 30 DA (version 2: 60 DA)
 *   SceneA.duf FigA-1 > hipA-1 > tipA-1, instances of FigA, with DA at 1
 * tipA with hipA turned by a about z is at (-50 sin a, 100 + 50 cos a, 0).
 */
#define _GNU_SOURCE
#include <jansson.h>
#include <math.h>
#include <pthread.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cache.h"
#include "fixture.h"
#include "harness.h"
#include "ingest.h"
#include "query.h"
#include "rig_cache.h"

#define PI  3.14159265358979323846
#define DEG (PI / 180.0)

#define FIG_A   "/data/rc/FigA.dsf"
#define FIG_B   "/data/rc/FigB.dsf"
#define MORPH_A "/data/rc/MorphA.dsf"
#define SCENE_A "/Scenes/rc/SceneA.duf"
#define PRESET  "/Presets/rc/Pose.duf"

#define BIG (64u << 20)

static const char fig_a[] =
    "{'file_version':'0.6.0.0','asset_info':{},'node_library':["
    "{'id':'FigA','type':'figure'},"
    "{'id':'hipA','type':'bone','parent':'#FigA','center_point':[{'id':'y','value':100}]},"
    "{'id':'tipA','type':'bone','parent':'#hipA','center_point':[{'id':'y','value':150}]}]}";

/* FigA with tipA 10 higher. */
static const char fig_a2[] =
    "{'file_version':'0.6.0.0','asset_info':{},'node_library':["
    "{'id':'FigA','type':'figure'},"
    "{'id':'hipA','type':'bone','parent':'#FigA','center_point':[{'id':'y','value':100}]},"
    "{'id':'tipA','type':'bone','parent':'#hipA','center_point':[{'id':'y','value':160}]}]}";

static const char fig_b[] =
    "{'file_version':'0.6.0.0','asset_info':{},'node_library':["
    "{'id':'FigB','type':'figure'},"
    "{'id':'hipB','type':'bone','parent':'#FigB','center_point':[{'id':'y','value':90}]},"
    "{'id':'tipB','type':'bone','parent':'#hipB','center_point':[{'id':'y','value':140}]}]}";

/* FigB with tipB at x = 5. */
static const char fig_b2[] =
    "{'file_version':'0.6.0.0','asset_info':{},'node_library':["
    "{'id':'FigB','type':'figure'},"
    "{'id':'hipB','type':'bone','parent':'#FigB','center_point':[{'id':'y','value':90}]},"
    "{'id':'tipB','type':'bone','parent':'#hipB',"
    " 'center_point':[{'id':'x','value':5},{'id':'y','value':140}]}]}";

#define MORPH_A_TEXT(factor)                                                                       \
    "{'file_version':'0.6.0.0','asset_info':{},'modifier_library':["                               \
    "{'id':'DA','parent':'" FIG_A "#FigA','channel':{'id':'value','type':'float','value':0},"      \
    " 'formulas':[{'output':'hipA:" FIG_A "#hipA?rotation/z','operations':["                       \
    "  {'op':'push','url':'FigA:#DA?value'},{'op':'push','val':" #factor "},"                      \
    "  {'op':'mult'}]}]}]}"

#define SCENE_A_TEXT(value)                                                                        \
    "{'file_version':'0.6.0.0','asset_info':{'type':'scene'},'scene':{'nodes':["                   \
    "{'id':'FigA-1','url':'" FIG_A "#FigA'},"                                                      \
    "{'id':'hipA-1','url':'" FIG_A "#hipA','parent':'#FigA-1'},"                                   \
    "{'id':'tipA-1','url':'" FIG_A "#tipA','parent':'#hipA-1'}],"                                  \
    "'modifiers':[{'id':'DA-1','url':'" MORPH_A "#DA','parent':'#FigA-1',"                         \
    " 'channel':{'id':'value','current_value':" #value "}}]}}"

#define QUERY_A "{'figure':'" FIG_A "#FigA','channels':{'DA?value':1}}"
#define QUERY_B "{'figure':'" FIG_B "#FigB'}"
#define QUERY_S "{'figure':'" SCENE_A "#FigA-1'}"

/* A query through `rigs` (may be NULL) on connection `cache`: the answer
 * (new) or NULL after recording the failure; *tag when tag is not NULL. */
static json_t *run_on(struct rig_cache *rigs, struct cache *cache, const struct limits *limits,
                      const char *request_text, char *tag, char **text_out)
{
    char *copy = fixture_quotes(request_text);
    json_t *request = json_loads(copy, 0, NULL);
    char *text = NULL, own_tag[65];
    size_t len = 0;
    struct err err;
    err_init(&err);
    json_t *answer = NULL;
    if (request == NULL) {
        harness_fail(__FILE__, __LINE__, "bad request %s", copy);
    } else if (query_transforms_text(rigs, cache, limits, request, &text, &len,
                                     tag != NULL ? tag : own_tag, &err) != 0) {
        harness_fail(__FILE__, __LINE__, "query %s: %s %s", copy, err.code, err.detail);
    } else {
        answer = json_loadb(text, len, 0, NULL);
        if (answer == NULL)
            harness_fail(__FILE__, __LINE__, "answer is not JSON: %s", text);
    }
    if (text_out != NULL)
        *text_out = text;
    else
        free(text);
    json_decref(request);
    free(copy);
    err_free(&err);
    return answer;
}

static json_t *run(struct rig_cache *rigs, struct fixture *f, const char *request_text)
{
    return run_on(rigs, f->cache, &f->limits, request_text, NULL, NULL);
}

static struct rig_cache_stats stats_of(struct rig_cache *rigs)
{
    struct rig_cache_stats s;
    rig_cache_stats(rigs, &s);
    return s;
}

#define CHECK_STATS(rigs, want_builds, want_hits, want_invalidations, want_entries)                \
    do {                                                                                           \
        struct rig_cache_stats s_ = stats_of(rigs);                                                \
        CHECK_MSG(s_.builds == (want_builds) && s_.hits == (want_hits) &&                          \
                      s_.invalidations == (want_invalidations) && s_.entries == (want_entries),    \
                  "builds %llu hits %llu invalidations %llu entries %zu, expected %d %d %d %d",    \
                  s_.builds, s_.hits, s_.invalidations, s_.entries, (want_builds), (want_hits),    \
                  (want_invalidations), (want_entries));                                           \
    } while (0)

static double pos(const json_t *answer, const char *id, int axis)
{
    return fixture_coordinate(answer, id, axis);
}

/* tipA (or tipA-1) with hipA turned by a about z and tipA `up` above hipA. */
static void check_tip(const json_t *answer, const char *id, double a, double up)
{
    CHECK_NEAR(pos(answer, id, 0), -up * sin(a * DEG), 1e-9);
    CHECK_NEAR(pos(answer, id, 1), 100 + up * cos(a * DEG), 1e-9);
}

/* A cache holding FigA, FigB, MorphA (factor 30) and SceneA, its writes told
 * to a new rig cache (*rigs). */
static void open_all(struct fixture *f, struct rig_cache **rigs, size_t max_bytes)
{
    struct err err;
    err_init(&err);
    fixture_open(f);
    *rigs = NULL;
    if (rig_cache_new(max_bytes, rigs, &err) != 0)
        harness_fail(__FILE__, __LINE__, "rig_cache_new: %s", err.detail);
    err_free(&err);
    fixture_ingest_quoted(f, FIG_A, fig_a);
    fixture_ingest_quoted(f, FIG_B, fig_b);
    fixture_ingest_quoted(f, MORPH_A, MORPH_A_TEXT(30));
    fixture_ingest_quoted(f, SCENE_A, SCENE_A_TEXT(1));
    cache_set_write_listener(f->cache, rig_cache_file_written, *rigs);
}

static void close_all(struct fixture *f, struct rig_cache *rigs)
{
    cache_set_write_listener(f->cache, NULL, NULL);
    fixture_close(f);
    rig_cache_free(rigs);
}

/* Runs QUERY_A, QUERY_B and QUERY_S and checks what they answer for a
 * morph factor of `factor` degrees per unit, tipA `up` above hipA and tipB
 * at x = `tip_b_x`. */
static void ask_all(struct rig_cache *rigs, struct fixture *f, double factor, double up,
                    double tip_b_x)
{
    json_t *a = run(rigs, f, QUERY_A), *b = run(rigs, f, QUERY_B), *s = run(rigs, f, QUERY_S);
    check_tip(a, "tipA", factor, up);
    check_tip(s, "tipA-1", factor, up);
    CHECK_NEAR(pos(b, "tipB", 0), tip_b_x, 0);
    CHECK_NEAR(pos(b, "tipB", 1), 140, 0);
    json_decref(a);
    json_decref(b);
    json_decref(s);
}

TEST(rigs_are_built_once_and_then_kept)
{
    struct fixture f;
    struct rig_cache *rigs;
    open_all(&f, &rigs, BIG);
    ask_all(rigs, &f, 30, 50, 0);
    CHECK_STATS(rigs, 3, 0, 0, 3);
    ask_all(rigs, &f, 30, 50, 0);
    CHECK_STATS(rigs, 3, 3, 0, 3);
    CHECK(stats_of(rigs).bytes > 0);
    close_all(&f, rigs);
}

TEST(a_morph_write_invalidates_its_figures_and_scenes_rigs_only)
{
    struct fixture f;
    struct rig_cache *rigs;
    open_all(&f, &rigs, BIG);
    ask_all(rigs, &f, 30, 50, 0);
    /* MorphA version 2: A's and the scene's rigs go, B's stays. */
    fixture_ingest_quoted(&f, MORPH_A, MORPH_A_TEXT(60));
    CHECK_STATS(rigs, 3, 0, 2, 1);
    ask_all(rigs, &f, 60, 50, 0);
    CHECK_STATS(rigs, 5, 1, 2, 3);
    /* The same bytes again: nothing goes. */
    fixture_ingest_quoted(&f, MORPH_A, MORPH_A_TEXT(60));
    CHECK_STATS(rigs, 5, 1, 2, 3);
    ask_all(rigs, &f, 60, 50, 0);
    CHECK_STATS(rigs, 5, 4, 2, 3);
    /* Deleted: A's and the scene's go again, and the dial does nothing. */
    struct err err;
    err_init(&err);
    json_t *deleted = NULL;
    CHECK_INT(ingest_delete(f.cache, MORPH_A, &deleted, &err), 0);
    json_decref(deleted);
    err_free(&err);
    CHECK_STATS(rigs, 5, 4, 4, 1);
    ask_all(rigs, &f, 0, 50, 0);
    CHECK_STATS(rigs, 7, 5, 4, 3);
    close_all(&f, rigs);
}

TEST(a_figure_write_invalidates_the_rigs_built_from_it)
{
    struct fixture f;
    struct rig_cache *rigs;
    open_all(&f, &rigs, BIG);
    ask_all(rigs, &f, 30, 50, 0);
    /* FigB version 2: only B's rig. */
    fixture_ingest_quoted(&f, FIG_B, fig_b2);
    CHECK_STATS(rigs, 3, 0, 1, 2);
    ask_all(rigs, &f, 30, 50, 5);
    CHECK_STATS(rigs, 4, 2, 1, 3);
    /* Identical bytes: nothing. */
    fixture_ingest_quoted(&f, FIG_B, fig_b2);
    CHECK_STATS(rigs, 4, 2, 1, 3);
    /* FigA version 2: A's and the scene's (its instances' definitions). */
    fixture_ingest_quoted(&f, FIG_A, fig_a2);
    CHECK_STATS(rigs, 4, 2, 3, 1);
    ask_all(rigs, &f, 30, 60, 5);
    CHECK_STATS(rigs, 6, 3, 3, 3);
    close_all(&f, rigs);
}

TEST(a_scene_write_invalidates_the_scenes_rig_only)
{
    struct fixture f;
    struct rig_cache *rigs;
    open_all(&f, &rigs, BIG);
    ask_all(rigs, &f, 30, 50, 0);
    /* The scene's DA at 0.5: only its rig goes. */
    fixture_ingest_quoted(&f, SCENE_A, SCENE_A_TEXT(0.5));
    CHECK_STATS(rigs, 3, 0, 1, 2);
    json_t *s = run(rigs, &f, QUERY_S), *a = run(rigs, &f, QUERY_A), *b = run(rigs, &f, QUERY_B);
    check_tip(s, "tipA-1", 15, 50);
    check_tip(a, "tipA", 30, 50);
    CHECK_NEAR(pos(b, "tipB", 1), 140, 0);
    json_decref(s);
    json_decref(a);
    json_decref(b);
    CHECK_STATS(rigs, 4, 2, 1, 3);
    close_all(&f, rigs);
}

TEST(a_new_morph_for_a_figure_invalidates_its_rig)
{
    struct fixture f;
    struct rig_cache *rigs;
    struct err err;
    err_init(&err);
    fixture_open(&f);
    rig_cache_new(BIG, &rigs, &err);
    fixture_ingest_quoted(&f, FIG_A, fig_a);
    fixture_ingest_quoted(&f, FIG_B, fig_b);
    cache_set_write_listener(f.cache, rig_cache_file_written, rigs);
    json_t *a = run(rigs, &f, QUERY_A), *b = run(rigs, &f, QUERY_B);
    /* No morph yet: DA is unmatched. */
    CHECK_INT(json_array_size(json_object_get(a, "unmatched")), 1);
    check_tip(a, "tipA", 0, 50);
    json_decref(a);
    json_decref(b);
    CHECK_STATS(rigs, 2, 0, 0, 2);
    /* The morph names FigA (its modifier's parent, its formula's output). */
    fixture_ingest_quoted(&f, MORPH_A, MORPH_A_TEXT(30));
    CHECK_STATS(rigs, 2, 0, 1, 1);
    a = run(rigs, &f, QUERY_A);
    CHECK_INT(json_array_size(json_object_get(a, "unmatched")), 0);
    check_tip(a, "tipA", 30, 50);
    json_decref(a);
    err_free(&err);
    close_all(&f, rigs);
}

TEST(a_file_a_formula_reads_arriving_rebuilds_the_rig)
{
    struct fixture f;
    struct rig_cache *rigs;
    struct err err;
    err_init(&err);
    fixture_open(&f);
    rig_cache_new(BIG, &rigs, &err);
    fixture_ingest_quoted(&f, FIG_A, fig_a);
    /* hipA rotation/z += 90 * Other#X, Other.dsf not in the cache yet. */
    fixture_ingest_quoted(
        &f, MORPH_A,
        "{'file_version':'0.6.0.0','asset_info':{},'modifier_library':["
        "{'id':'DA','parent':'" FIG_A "#FigA','formulas':["
        " {'output':'hipA:" FIG_A "#hipA?rotation/z','operations':["
        "  {'op':'push','url':'FigA:/data/rc/Other.dsf#X?value'},{'op':'push','val':90},"
        "  {'op':'mult'}]}]}]}");
    cache_set_write_listener(f.cache, rig_cache_file_written, rigs);
    json_t *a = run(rigs, &f, "{'figure':'" FIG_A "#FigA'}");
    CHECK_INT(json_array_size(json_object_get(a, "unresolved")), 1);
    check_tip(a, "tipA", 0, 50);
    json_decref(a);
    /* Other.dsf arrives with X at 1/3, parented to FigA: 30 degrees. */
    fixture_ingest_quoted(&f, "/data/rc/Other.dsf",
                          "{'file_version':'0.6.0.0','asset_info':{},'modifier_library':["
                          "{'id':'X','parent':'" FIG_A
                          "#FigA','channel':{'id':'value','type':'float',"
                          "'value':0.3333333333333333}}]}");
    CHECK_STATS(rigs, 1, 0, 1, 0);
    a = run(rigs, &f, "{'figure':'" FIG_A "#FigA'}");
    CHECK_INT(json_array_size(json_object_get(a, "unresolved")), 0);
    check_tip(a, "tipA", 30, 50);
    json_decref(a);
    err_free(&err);
    close_all(&f, rigs);
}

TEST(a_morph_a_scene_sets_arriving_rebuilds_the_scenes_rig)
{
    struct fixture f;
    struct rig_cache *rigs;
    struct err err;
    err_init(&err);
    fixture_open(&f);
    rig_cache_new(BIG, &rigs, &err);
    fixture_ingest_quoted(&f, FIG_A, fig_a);
    fixture_ingest_quoted(&f, SCENE_A, SCENE_A_TEXT(1));
    cache_set_write_listener(f.cache, rig_cache_file_written, rigs);
    /* The scene sets DA of MorphA, which is not there: unresolved. */
    json_t *s = run(rigs, &f, QUERY_S);
    CHECK_INT(json_array_size(json_object_get(s, "unresolved")), 1);
    check_tip(s, "tipA-1", 0, 50);
    json_decref(s);
    fixture_ingest_quoted(&f, MORPH_A, MORPH_A_TEXT(30));
    CHECK_STATS(rigs, 1, 0, 1, 0);
    s = run(rigs, &f, QUERY_S);
    CHECK_INT(json_array_size(json_object_get(s, "unresolved")), 0);
    check_tip(s, "tipA-1", 30, 50);
    json_decref(s);
    err_free(&err);
    close_all(&f, rigs);
}

TEST(a_new_morph_for_a_base_figure_invalidates_a_derived_figures_rig)
{
    struct fixture f;
    struct rig_cache *rigs;
    struct err err;
    err_init(&err);
    fixture_open(&f);
    rig_cache_new(BIG, &rigs, &err);
    fixture_ingest_quoted(&f, FIG_A, fig_a);
    /* Char is derived from FigA (source); morphs for FigA act on it. */
    fixture_ingest_quoted(&f, "/data/rc/Char.dsf",
                          "{'file_version':'0.6.0.0','asset_info':{},'node_library':["
                          "{'id':'Char','type':'figure','source':'" FIG_A "#FigA'},"
                          "{'id':'hipA','type':'bone','parent':'#Char','source':'" FIG_A "#hipA',"
                          " 'center_point':[{'id':'y','value':100}]},"
                          "{'id':'tipA','type':'bone','parent':'#hipA','source':'" FIG_A "#tipA',"
                          " 'center_point':[{'id':'y','value':150}]}]}");
    cache_set_write_listener(f.cache, rig_cache_file_written, rigs);
    const char *query = "{'figure':'/data/rc/Char.dsf#Char','channels':{'DA?value':1}}";
    /* Without the rig cache, once the morph is there, DA matches. */
    json_t *a = run(rigs, &f, query);
    CHECK_INT(json_array_size(json_object_get(a, "unmatched")), 1);
    json_decref(a);
    fixture_ingest_quoted(&f, MORPH_A, MORPH_A_TEXT(30));
    a = run(NULL, &f, query);
    CHECK_INT(json_array_size(json_object_get(a, "unmatched")), 0);
    json_decref(a);
    /* Through the rig cache: the morph's write (touching FigA's file, which
     * Char's rig was built from through `source`) must drop Char's rig. */
    a = run(rigs, &f, query);
    CHECK_MSG(json_array_size(json_object_get(a, "unmatched")) == 0,
              "Char's rig was kept after a morph for its base arrived: DA still unmatched "
              "(invalidations %llu)",
              stats_of(rigs).invalidations);
    json_decref(a);
    err_free(&err);
    close_all(&f, rigs);
}

TEST(pose_presets_are_kept_and_invalidated_too)
{
    struct fixture f;
    struct rig_cache *rigs;
    open_all(&f, &rigs, BIG);
    fixture_ingest_quoted(
        &f, PRESET,
        "{'file_version':'0.6.1.0','asset_info':{'type':'preset_pose'},'scene':{'animations':["
        "{'url':'name://@selection#DA:?value/value','keys':[[0,0.5]]}]}}");
    const char *query = "{'figure':'" FIG_A "#FigA','pose':'" PRESET "'}";
    const char *plain = "{'figure':'" FIG_A "#FigA'}";
    json_t *a = run(rigs, &f, query);
    check_tip(a, "tipA", 15, 50);
    json_decref(a);
    /* The rig and the preset (and whatever else the query keeps) are built
     * once: the same query again builds nothing, nor does a query of the
     * same figure without the pose. */
    struct rig_cache_stats first = stats_of(rigs);
    CHECK(first.builds >= 2);
    CHECK_INT(first.invalidations, 0);
    a = run(rigs, &f, query);
    json_decref(a);
    a = run(rigs, &f, plain);
    check_tip(a, "tipA", 0, 50);
    json_decref(a);
    CHECK_INT(stats_of(rigs).builds, first.builds);
    /* A new version of the preset: what was built from it goes, the rig
     * stays (the plain query still builds nothing), and the new values apply. */
    fixture_ingest_quoted(
        &f, PRESET,
        "{'file_version':'0.6.1.0','asset_info':{'type':'preset_pose'},'scene':{'animations':["
        "{'url':'name://@selection#DA:?value/value','keys':[[0,1]]}]}}");
    CHECK(stats_of(rigs).invalidations >= 1);
    a = run(rigs, &f, plain);
    json_decref(a);
    CHECK_INT(stats_of(rigs).builds, first.builds);
    a = run(rigs, &f, query);
    check_tip(a, "tipA", 30, 50);
    json_decref(a);
    CHECK(stats_of(rigs).builds > first.builds);
    close_all(&f, rigs);
}

TEST(answers_and_tags_are_those_of_a_query_without_the_cache)
{
    struct fixture f;
    struct rig_cache *rigs;
    open_all(&f, &rigs, BIG);
    const char *queries[] = {QUERY_A, QUERY_B, QUERY_S,
                             "{'nodes':['" FIG_A "#tipA'],'channels':{'DA?value':0.25},"
                             "'include':['values']}"};
    for (size_t i = 0; i < sizeof queries / sizeof queries[0]; i++) {
        for (int round = 0; round < 2; round++) {
            char tag_cached[65], tag_plain[65];
            char *cached = NULL, *plain = NULL;
            json_decref(run_on(rigs, f.cache, &f.limits, queries[i], tag_cached, &cached));
            json_decref(run_on(NULL, f.cache, &f.limits, queries[i], tag_plain, &plain));
            CHECK_MSG(cached != NULL && plain != NULL && strcmp(cached, plain) == 0,
                      "query %zu round %d: the cached rig answers otherwise", i, round);
            CHECK_STR(tag_cached, tag_plain);
            free(cached);
            free(plain);
        }
    }
    /* The tag follows the morph's version. */
    char before[65], after[65];
    json_decref(run_on(rigs, f.cache, &f.limits, QUERY_A, before, NULL));
    fixture_ingest_quoted(&f, MORPH_A, MORPH_A_TEXT(60));
    json_decref(run_on(rigs, f.cache, &f.limits, QUERY_A, after, NULL));
    CHECK(strcmp(before, after) != 0);
    close_all(&f, rigs);
}

/* ---- one build for many threads -------------------------------------------- */

#define THREADS 8

struct worker {
    struct rig_cache *rigs;
    const struct limits *limits;
    char db[128];
    pthread_barrier_t *barrier;
    char *text;
    char tag[65];
    int rc;
};

static void *work(void *context)
{
    struct worker *w = context;
    struct cache *cache = NULL;
    struct err err;
    err_init(&err);
    w->rc = -1;
    if (cache_open(w->db, &cache, &err) != 0) {
        pthread_barrier_wait(w->barrier);
        err_free(&err);
        return NULL;
    }
    char *copy = fixture_quotes(QUERY_A);
    json_t *request = json_loads(copy, 0, NULL);
    size_t len = 0;
    pthread_barrier_wait(w->barrier);
    w->rc = query_transforms_text(w->rigs, cache, w->limits, request, &w->text, &len, w->tag, &err);
    json_decref(request);
    free(copy);
    cache_close(cache);
    err_free(&err);
    return NULL;
}

TEST(a_rig_is_built_once_when_many_threads_ask_at_once)
{
    struct fixture f;
    struct rig_cache *rigs;
    open_all(&f, &rigs, BIG);
    pthread_barrier_t barrier;
    pthread_barrier_init(&barrier, NULL, THREADS);
    struct worker workers[THREADS];
    pthread_t threads[THREADS];
    for (int i = 0; i < THREADS; i++) {
        memset(&workers[i], 0, sizeof workers[i]);
        workers[i].rigs = rigs;
        workers[i].limits = &f.limits;
        workers[i].barrier = &barrier;
        snprintf(workers[i].db, sizeof workers[i].db, "%s", f.db);
        pthread_create(&threads[i], NULL, work, &workers[i]);
    }
    for (int i = 0; i < THREADS; i++)
        pthread_join(threads[i], NULL);
    pthread_barrier_destroy(&barrier);
    for (int i = 0; i < THREADS; i++) {
        CHECK_INT(workers[i].rc, 0);
        CHECK_MSG(workers[i].text != NULL && workers[0].text != NULL &&
                      strcmp(workers[i].text, workers[0].text) == 0,
                  "thread %d answered otherwise", i);
        CHECK_STR(workers[i].tag, workers[0].tag);
    }
    json_t *answer = workers[0].text != NULL ? json_loads(workers[0].text, 0, NULL) : NULL;
    check_tip(answer, "tipA", 30, 50);
    json_decref(answer);
    for (int i = 0; i < THREADS; i++)
        free(workers[i].text);
    CHECK_STATS(rigs, 1, THREADS - 1, 0, 1);
    close_all(&f, rigs);
}

/* ---- the rig cache's own rules, with a build function of the test's ----- */

struct build_plan {
    struct rig_cache *rigs;
    const char *written; /* a file written while building, or NULL */
    int fail;            /* build fails */
    int calls;
};

static char **one_key(const char *key, size_t *count)
{
    char **keys = calloc(2, sizeof *keys);
    keys[0] = strdup(key);
    *count = 1;
    return keys;
}

static int plan_build(void *context, struct cache *cache, void **value, size_t *bytes,
                      char ***depends, size_t *depend_count, struct err *err)
{
    struct build_plan *plan = context;
    (void)cache;
    plan->calls++;
    if (plan->written != NULL)
        rig_cache_file_written(plan->rigs, plan->written, NULL, 0);
    if (plan->fail)
        return err_set(err, ERR_NOT_FOUND, "file-not-found", "planned failure");
    int *number = malloc(sizeof *number);
    *number = 42;
    *value = number;
    *bytes = sizeof *number;
    *depends = one_key("/data/x.dsf", depend_count);
    return 0;
}

static int get(struct rig_cache *rigs, struct build_plan *plan, const char *key)
{
    struct rig_cache_entry *entry = NULL;
    const void *value = NULL;
    struct err err;
    err_init(&err);
    int rc = rig_cache_get(rigs, key, NULL, plan_build, free, plan, &entry, &value, &err);
    if (rc == 0) {
        CHECK(value != NULL && *(const int *)value == 42);
        rig_cache_release(rigs, entry);
    }
    err_free(&err);
    return rc;
}

TEST(a_build_that_a_write_overtakes_is_used_once)
{
    struct rig_cache *rigs = NULL;
    struct err err;
    err_init(&err);
    CHECK_INT(rig_cache_new(BIG, &rigs, &err), 0);
    /* The file the value depends on is written while it is built: the
     * value is answered but not kept. */
    struct build_plan plan = {rigs, "/data/x.dsf", 0, 0};
    CHECK_INT(get(rigs, &plan, "k"), 0);
    CHECK_STATS(rigs, 1, 0, 0, 0);
    CHECK_INT(get(rigs, &plan, "k"), 0);
    CHECK_INT(plan.calls, 2);
    /* Another file written meanwhile does not matter. */
    plan.written = "/data/unrelated.dsf";
    CHECK_INT(get(rigs, &plan, "k"), 0);
    CHECK_STATS(rigs, 3, 0, 0, 1);
    CHECK_INT(get(rigs, &plan, "k"), 0);
    CHECK_STATS(rigs, 3, 1, 0, 1);
    CHECK_INT(plan.calls, 3);
    /* Then a write of what it depends on drops it. */
    rig_cache_file_written(rigs, "/data/x.dsf", NULL, 0);
    CHECK_STATS(rigs, 3, 1, 1, 0);
    /* ... and so does a write of a file that refers to it. */
    plan.written = NULL;
    CHECK_INT(get(rigs, &plan, "k"), 0);
    const char *touched[] = {"/data/a.dsf", "/data/x.dsf"};
    rig_cache_file_written(rigs, "/data/morph.dsf", touched, 2);
    CHECK_STATS(rigs, 4, 1, 2, 0);
    rig_cache_free(rigs);
    err_free(&err);
}

TEST(a_failed_build_is_not_kept)
{
    struct rig_cache *rigs = NULL;
    struct err err;
    err_init(&err);
    CHECK_INT(rig_cache_new(BIG, &rigs, &err), 0);
    struct build_plan plan = {rigs, NULL, 1, 0};
    CHECK_INT(get(rigs, &plan, "k"), -1);
    CHECK_INT(get(rigs, &plan, "k"), -1);
    CHECK_INT(plan.calls, 2);
    CHECK_INT(stats_of(rigs).entries, 0);
    plan.fail = 0;
    CHECK_INT(get(rigs, &plan, "k"), 0);
    CHECK_INT(stats_of(rigs).entries, 1);
    rig_cache_free(rigs);
    err_free(&err);

    /* Through queries: a figure that is not there yet, then is. */
    struct fixture f;
    open_all(&f, &rigs, BIG);
    json_t *request = json_pack("{s:s}", "figure", "/data/rc/Later.dsf#Later");
    char *text = NULL, tag[65];
    size_t len = 0;
    err_init(&err);
    CHECK_INT(query_transforms_text(rigs, f.cache, &f.limits, request, &text, &len, tag, &err), -1);
    CHECK_STR(err.code, "file-not-found");
    err_free(&err);
    fixture_ingest_quoted(
        &f, "/data/rc/Later.dsf",
        "{'file_version':'0.6.0.0','asset_info':{},'node_library':[{'id':'Later'}]}");
    err_init(&err);
    CHECK_INT(query_transforms_text(rigs, f.cache, &f.limits, request, &text, &len, tag, &err), 0);
    free(text);
    json_decref(request);
    err_free(&err);
    close_all(&f, rigs);
}

TEST(memory_is_bounded_least_recently_used_first)
{
    struct fixture f;
    struct rig_cache *rigs;
    /* The size of one rig entry, from a cache that keeps everything. */
    open_all(&f, &rigs, BIG);
    json_decref(run(rigs, &f, QUERY_A));
    size_t one = stats_of(rigs).bytes;
    json_decref(run(rigs, &f, QUERY_B));
    size_t two = stats_of(rigs).bytes;
    close_all(&f, rigs);
    CHECK(one > 0 && two > one);
    size_t biggest = one > two - one ? one : two - one;

    /* Room for one: B pushes A out, A then B out. */
    open_all(&f, &rigs, biggest + biggest / 2);
    json_decref(run(rigs, &f, QUERY_A));
    json_decref(run(rigs, &f, QUERY_B));
    struct rig_cache_stats s = stats_of(rigs);
    CHECK_INT(s.entries, 1);
    CHECK_INT(s.evictions, 1);
    json_decref(run(rigs, &f, QUERY_B));
    CHECK_INT(stats_of(rigs).hits, 1);
    json_decref(run(rigs, &f, QUERY_A));
    s = stats_of(rigs);
    CHECK_INT(s.builds, 3);
    CHECK_INT(s.evictions, 2);
    CHECK(s.bytes <= biggest + biggest / 2);
    close_all(&f, rigs);

    /* Room for nothing: every query builds its own, and answers. */
    open_all(&f, &rigs, 0);
    for (int i = 0; i < 3; i++) {
        json_t *a = run(rigs, &f, QUERY_A);
        check_tip(a, "tipA", 30, 50);
        json_decref(a);
    }
    s = stats_of(rigs);
    CHECK_INT(s.builds, 3);
    CHECK_INT(s.entries, 0);
    CHECK_INT(s.bytes, 0);
    close_all(&f, rigs);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "rig_cache");
}
