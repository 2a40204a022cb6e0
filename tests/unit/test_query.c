/*
 * test_query: cache + ingest + catalog + query through the core API, on a
 * temporary SQLite file per test.
 *
 * Documents and requests are written inline with single quotes, which J()
 * turns into double quotes (no id here contains a quote). Expected numbers
 * come from the worked example of dson-spec §3.4 and from hand-derived
 * transforms (R_z(90) maps X to Y; "ABC" applies A first; Sl = O diag(s g) O^T;
 * non-inheriting: P.G_scale inverse(P.Sl) Sl; G_pos = P.G_mat (c - P.c + t)).
 */
#include "cache.h"
#include "catalog.h"
#include "harness.h"
#include "ingest.h"
#include "query.h"
#include "sha256.h"
#include "uri.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#define R2 (sqrt(2.0) / 2.0)
#define DEG (M_PI / 180.0)

/* ---- fixture: a temporary cache ---------------------------------------- */

struct tmp_cache {
    char dir[64];
    char path[128];
    struct cache *cache;
};

static int tc_reopen(struct tmp_cache *t)
{
    struct err err;
    err_init(&err);
    int rc = cache_open(t->path, &t->cache, &err);
    CHECK_MSG(rc == 0, "cache_open(%s): %s %s", t->path, err.code, err.detail);
    err_free(&err);
    return rc;
}

static int tc_open(struct tmp_cache *t)
{
    memset(t, 0, sizeof *t);
    snprintf(t->dir, sizeof t->dir, "/tmp/dsond-unit-query-XXXXXX");
    if (mkdtemp(t->dir) == NULL) {
        CHECK_MSG(0, "mkdtemp failed");
        return -1;
    }
    /* a folder that does not exist yet: cache_open creates it */
    snprintf(t->path, sizeof t->path, "%s/sub/cache.db", t->dir);
    return tc_reopen(t);
}

static void tc_close(struct tmp_cache *t)
{
    char name[200];
    cache_close(t->cache);
    t->cache = NULL;
    const char *suffixes[] = {"", "-wal", "-shm", "-journal"};
    for (int i = 0; i < 4; i++) {
        snprintf(name, sizeof name, "%s%s", t->path, suffixes[i]);
        unlink(name);
    }
    snprintf(name, sizeof name, "%s/sub", t->dir);
    rmdir(name);
    rmdir(t->dir);
}

/* ---- helpers ------------------------------------------------------------ */

static char *quotes(const char *text)
{
    char *copy = strdup(text);
    for (char *p = copy; *p; p++)
        if (*p == '\'')
            *p = '"';
    return copy;
}

static json_t *J(const char *text)
{
    char *copy = quotes(text);
    json_error_t jerr;
    json_t *v = json_loads(copy, JSON_DECODE_ANY, &jerr);
    if (v == NULL)
        harness_fail(__FILE__, __LINE__, "test JSON does not parse: %s (%s)", jerr.text, copy);
    free(copy);
    return v;
}

/* Ingests `text` (single quotes turned double) at `path`; returns rc, fills err. */
static int ingest_try(struct cache *c, const char *path, const char *text,
                      enum cache_store_status *status, json_t **answer, struct err *err)
{
    struct limits limits = LIMITS_DEFAULT;
    char *body = quotes(text);
    json_t *local = NULL;
    enum cache_store_status st = CACHE_UNCHANGED;
    int rc = ingest_upload(c, &limits, path, (const unsigned char *)body, strlen(body),
                           answer != NULL ? answer : &local, status != NULL ? status : &st, err);
    json_decref(local);
    free(body);
    return rc;
}

static int ingest_ok_at(const char *file, int line, struct cache *c, const char *path,
                        const char *text, enum cache_store_status *status)
{
    struct err err;
    err_init(&err);
    int rc = ingest_try(c, path, text, status, NULL, &err);
    if (rc != 0)
        harness_fail(file, line, "ingest %s failed: %s %s (field %s)", path ? path : "(null)",
                     err.code, err.detail, err.field);
    err_free(&err);
    return rc;
}

#define INGEST_OK(c, path, text) ingest_ok_at(__FILE__, __LINE__, (c), (path), (text), NULL)

static int query_try(struct cache *c, const struct limits *limits, const char *request_text,
                     json_t **answer, struct err *err)
{
    struct limits defaults = LIMITS_DEFAULT;
    json_t *request = J(request_text);
    *answer = NULL;
    if (request == NULL)
        return -2;
    int rc = query_transforms(c, limits != NULL ? limits : &defaults, request, answer, err);
    json_decref(request);
    return rc;
}

static json_t *query_ok_at(const char *file, int line, struct cache *c, const char *request_text)
{
    json_t *answer = NULL;
    struct err err;
    err_init(&err);
    int rc = query_try(c, NULL, request_text, &answer, &err);
    if (rc != 0)
        harness_fail(file, line, "query failed: %s %s (field %s) for %s", err.code, err.detail,
                     err.field, request_text);
    err_free(&err);
    return rc == 0 ? answer : NULL;
}

#define QUERY_OK(c, request) query_ok_at(__FILE__, __LINE__, (c), (request))

static void query_error_at(const char *file, int line, struct cache *c,
                           const struct limits *limits, const char *request_text,
                           enum err_kind kind, const char *code, struct err *out)
{
    json_t *answer = NULL;
    struct err err;
    err_init(&err);
    int rc = query_try(c, limits, request_text, &answer, &err);
    if (rc != -1)
        harness_fail(file, line, "query returned %d, expected -1 with %s", rc, code);
    if (err.kind != kind)
        harness_fail(file, line, "kind %d, expected %d (%s: %s)", (int)err.kind, (int)kind,
                     err.code, err.detail);
    if (strcmp(err.code, code) != 0)
        harness_fail(file, line, "code \"%s\", expected \"%s\" (%s)", err.code, code, err.detail);
    json_decref(answer);
    if (out != NULL)
        *out = err; /* the caller frees */
    else
        err_free(&err);
}

#define QUERY_ERROR(c, limits, request, kind, code)                                 \
    query_error_at(__FILE__, __LINE__, (c), (limits), (request), (kind), (code), NULL)

/* The answer entry for node `id` (first match), or NULL. */
static json_t *node_of(json_t *answer, const char *id)
{
    size_t i;
    json_t *entry;
    json_array_foreach(json_object_get(answer, "nodes"), i, entry)
    {
        if (strcmp(json_string_value(json_object_get(entry, "id")), id) == 0)
            return entry;
    }
    return NULL;
}

static long index_of(json_t *answer, const char *id)
{
    size_t i;
    json_t *entry;
    json_array_foreach(json_object_get(answer, "nodes"), i, entry)
    {
        if (strcmp(json_string_value(json_object_get(entry, "id")), id) == 0)
            return (long)i;
    }
    return -1;
}

static size_t node_count(json_t *answer)
{
    return json_array_size(json_object_get(answer, "nodes"));
}

static void check_array_at(const char *file, int line, json_t *answer, const char *id,
                           const char *member, const double *want, size_t n, double eps)
{
    json_t *node = node_of(answer, id);
    if (node == NULL) {
        harness_fail(file, line, "node %s is not in the answer", id);
        return;
    }
    json_t *array = json_object_get(node, member);
    if (!json_is_array(array) || json_array_size(array) != n) {
        harness_fail(file, line, "%s.%s is not an array of %zu", id, member, n);
        return;
    }
    for (size_t i = 0; i < n; i++) {
        double got = json_number_value(json_array_get(array, i));
        if (!(fabs(got - want[i]) <= eps))
            harness_fail(file, line, "%s.%s[%zu] == %.17g, expected %.17g", id, member, i, got,
                         want[i]);
    }
}

#define CHECK_POS(answer, id, x, y, z, eps)                                          \
    do {                                                                             \
        const double want_[3] = {(x), (y), (z)};                                     \
        check_array_at(__FILE__, __LINE__, (answer), (id), "position", want_, 3, (eps)); \
    } while (0)
#define CHECK_QUAT(answer, id, x, y, z, w, eps)                                      \
    do {                                                                             \
        const double want_[4] = {(x), (y), (z), (w)};                                \
        check_array_at(__FILE__, __LINE__, (answer), (id), "rotation", want_, 4, (eps)); \
    } while (0)
/* scale as a diagonal */
#define CHECK_SCALE_DIAG(answer, id, x, y, z, eps)                                   \
    do {                                                                             \
        const double want_[9] = {(x), 0, 0, 0, (y), 0, 0, 0, (z)};                   \
        check_array_at(__FILE__, __LINE__, (answer), (id), "scale", want_, 9, (eps)); \
    } while (0)
#define CHECK_MATRIX(answer, id, want16, eps)                                        \
    check_array_at(__FILE__, __LINE__, (answer), (id), "matrix", (want16), 16, (eps))

static const char *str_member(json_t *object, const char *key)
{
    return json_string_value(json_object_get(object, key));
}

/* ---- documents ---------------------------------------------------------- */

#define HEAD "{'file_version':'0.6.0.0','asset_info':{'id':'/data/test/Fig.dsf'},"

/* dson-spec §3.4's worked example (rotation z is supplied by requests). */
#define FIG_PATH "/data/test/Fig.dsf"
#define FIG_DOC                                                                       \
    HEAD "'node_library':["                                                           \
         "{'id':'F','name':'Fig','type':'figure'},"                                   \
         "{'id':'A','name':'boneA','type':'bone','parent':'#F','rotation_order':'YZX'," \
         " 'center_point':[{'id':'x','value':0},{'id':'y','value':100},{'id':'z','value':0}]," \
         " 'general_scale':{'id':'general_scale','value':2}},"                        \
         "{'id':'B','name':'boneB','type':'bone','parent':'#A',"                      \
         " 'center_point':[{'id':'y','value':150}]}]}"

#define FIG_REQUEST "{'figure':'/data/test/Fig.dsf#F','channels':{'A?rotation/z':90}}"

/* A second file whose root bone hangs under Fig's bone A (path in another case). */
#define EXTRA_PATH "/data/test/Extra.dsf"
#define EXTRA_DOC                                                                     \
    HEAD "'node_library':["                                                           \
         "{'id':'X','type':'bone','parent':'/DATA/Test/fig.DSF#A',"                   \
         " 'center_point':[{'id':'y','value':120}]},"                                 \
         "{'id':'Y','type':'bone','parent':'#X','center_point':[{'id':'y','value':130}]}]}"

static const double A_MATRIX[16] = {0, 2, 0, 0, -2, 0, 0, 0, 0, 0, 2, 0, 0, 100, 0, 1};
static const double B_MATRIX[16] = {0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 1, 0, -100, 100, 0, 1};
static const double I_MATRIX[16] = {1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};

/* ---- the worked example ------------------------------------------------- */

TEST(worked_example)
{
    struct tmp_cache t;
    if (tc_open(&t) != 0)
        return;
    enum cache_store_status status = CACHE_UNCHANGED;
    ingest_ok_at(__FILE__, __LINE__, t.cache, FIG_PATH, FIG_DOC, &status);
    CHECK_INT(status, CACHE_CREATED);
    json_t *a = QUERY_OK(t.cache, FIG_REQUEST);
    if (a != NULL) {
        CHECK_INT(node_count(a), 3);
        CHECK_POS(a, "F", 0, 0, 0, 0);
        CHECK_MATRIX(a, "F", I_MATRIX, 0);
        CHECK_QUAT(a, "F", 0, 0, 0, 1, 0);
        CHECK_POS(a, "A", 0, 100, 0, 0);
        CHECK_SCALE_DIAG(a, "A", 2, 2, 2, 0);
        CHECK_QUAT(a, "A", 0, 0, R2, R2, 1e-15);
        CHECK_MATRIX(a, "A", A_MATRIX, 0);
        CHECK_POS(a, "B", -100, 100, 0, 0);
        CHECK_SCALE_DIAG(a, "B", 1, 1, 1, 0);
        CHECK_QUAT(a, "B", 0, 0, R2, R2, 1e-15);
        CHECK_MATRIX(a, "B", B_MATRIX, 0);
        /* parents before children */
        CHECK(index_of(a, "F") < index_of(a, "A"));
        CHECK(index_of(a, "A") < index_of(a, "B"));
        json_t *na = node_of(a, "A");
        if (na != NULL) {
            CHECK_STR(str_member(na, "uri"), "/data/test/Fig.dsf#A");
            CHECK_STR(str_member(na, "name"), "boneA");
            CHECK_STR(str_member(na, "type"), "bone");
            CHECK_STR(str_member(na, "parent"), "/data/test/Fig.dsf#F");
        }
        json_t *nf = node_of(a, "F");
        if (nf != NULL)
            CHECK(json_is_null(json_object_get(nf, "parent")));
        CHECK(json_is_array(json_object_get(a, "clamped")));
        CHECK_INT(json_array_size(json_object_get(a, "clamped")), 0);
        CHECK(json_is_array(json_object_get(a, "unmatched")));
        CHECK_INT(json_array_size(json_object_get(a, "unmatched")), 0);
    }
    json_decref(a);
    /* unrotated: A's general_scale 2 doubles B's offset (0,50,0) */
    a = QUERY_OK(t.cache, "{'figure':'/data/test/Fig.dsf#F'}");
    if (a != NULL) {
        CHECK_POS(a, "A", 0, 100, 0, 0);
        CHECK_POS(a, "B", 0, 200, 0, 0);
        CHECK_QUAT(a, "B", 0, 0, 0, 1, 0);
    }
    json_decref(a);
    tc_close(&t);
}

TEST(requested_center_point_and_translation)
{
    struct tmp_cache t;
    if (tc_open(&t) != 0)
        return;
    INGEST_OK(t.cache, FIG_PATH, FIG_DOC);
    /* A's pivot moves to y 120: B sits 30 above it, doubled by A's scale */
    json_t *a = QUERY_OK(t.cache, "{'figure':'/data/test/Fig.dsf#F','channels':{"
                                  "'A?center_point/y':120}}");
    if (a != NULL) {
        CHECK_POS(a, "A", 0, 120, 0, 0);
        CHECK_POS(a, "B", 0, 180, 0, 0);
    }
    json_decref(a);
    /* translation is in the parent's frame: A rotated by 90 about z turns B's
     * translation x 5 (scaled by A's 2) into world +y 10 */
    a = QUERY_OK(t.cache, "{'figure':'/data/test/Fig.dsf#F','channels':{"
                          "'A?rotation/z':90,'B?translation/x':5,'F?translation/z':-1}}");
    if (a != NULL) {
        CHECK_POS(a, "A", 0, 100, -1, 0);
        CHECK_POS(a, "B", -100, 110, -1, 0);
    }
    json_decref(a);
    tc_close(&t);
}

TEST(inherits_scale_present_vs_absent)
{
    struct tmp_cache t;
    if (tc_open(&t) != 0)
        return;
    /* C (bone under bone B) shows that the grandparent's scale still flows. */
    const char *absent = HEAD "'node_library':["
                              "{'id':'F','type':'figure'},"
                              "{'id':'A','type':'bone','parent':'#F','rotation_order':'YZX',"
                              " 'center_point':[{'id':'y','value':100}],"
                              " 'general_scale':{'id':'general_scale','value':2}},"
                              "{'id':'B','type':'bone','parent':'#A',"
                              " 'center_point':[{'id':'y','value':150}]},"
                              "{'id':'C','type':'bone','parent':'#B',"
                              " 'center_point':[{'id':'y','value':200}]}]}";
    const char *present = HEAD "'node_library':["
                               "{'id':'F','type':'figure'},"
                               "{'id':'A','type':'bone','parent':'#F','rotation_order':'YZX',"
                               " 'center_point':[{'id':'y','value':100}],"
                               " 'general_scale':{'id':'general_scale','value':2}},"
                               "{'id':'B','type':'bone','parent':'#A','inherits_scale':true,"
                               " 'center_point':[{'id':'y','value':150}]},"
                               "{'id':'C','type':'bone','parent':'#B',"
                               " 'center_point':[{'id':'y','value':200}]}]}";
    INGEST_OK(t.cache, "/data/test/Absent.dsf", absent);
    INGEST_OK(t.cache, "/data/test/Present.dsf", present);
    json_t *a = QUERY_OK(t.cache, "{'figure':'/data/test/Absent.dsf#F','channels':{'A?rotation/z':90}}");
    if (a != NULL) {
        CHECK_SCALE_DIAG(a, "B", 1, 1, 1, 0);
        CHECK_POS(a, "B", -100, 100, 0, 0);
        CHECK_SCALE_DIAG(a, "C", 1, 1, 1, 0);
        CHECK_POS(a, "C", -150, 100, 0, 0);
    }
    json_decref(a);
    a = QUERY_OK(t.cache, "{'figure':'/data/test/Present.dsf#F','channels':{'A?rotation/z':90}}");
    if (a != NULL) {
        CHECK_SCALE_DIAG(a, "B", 2, 2, 2, 0);
        CHECK_POS(a, "B", -100, 100, 0, 0);
        const double b_matrix[16] = {0, 2, 0, 0, -2, 0, 0, 0, 0, 0, 2, 0, -100, 100, 0, 1};
        CHECK_MATRIX(a, "B", b_matrix, 0);
        /* C cancels B's own (unit) scale only: A's 2 still reaches it */
        CHECK_SCALE_DIAG(a, "C", 2, 2, 2, 0);
        CHECK_POS(a, "C", -200, 100, 0, 0);
    }
    json_decref(a);
    tc_close(&t);
}

TEST(explicit_false_cancels_parent_scale)
{
    struct tmp_cache t;
    if (tc_open(&t) != 0)
        return;
    const char *doc = HEAD "'node_library':["
                           "{'id':'F','type':'figure','general_scale':{'id':'general_scale','value':3}},"
                           "{'id':'A','type':'bone','parent':'#F','inherits_scale':false,"
                           " 'center_point':[{'id':'y','value':100}],"
                           " 'general_scale':{'id':'general_scale','value':2}},"
                           "{'id':'D','type':'bone','parent':'#F',"
                           " 'center_point':[{'id':'y','value':100}],"
                           " 'general_scale':{'id':'general_scale','value':2}}]}";
    INGEST_OK(t.cache, FIG_PATH, doc);
    json_t *a = QUERY_OK(t.cache, "{'figure':'/data/test/Fig.dsf#F'}");
    if (a != NULL) {
        CHECK_SCALE_DIAG(a, "F", 3, 3, 3, 0);
        CHECK_SCALE_DIAG(a, "A", 2, 2, 2, 1e-15);
        CHECK_POS(a, "A", 0, 300, 0, 0);
        /* bone under a figure inherits by default */
        CHECK_SCALE_DIAG(a, "D", 6, 6, 6, 0);
        CHECK_POS(a, "D", 0, 300, 0, 0);
    }
    json_decref(a);
    tc_close(&t);
}

TEST(non_bone_default_inherits)
{
    struct tmp_cache t;
    if (tc_open(&t) != 0)
        return;
    const char *doc = HEAD "'node_library':["
                           "{'id':'F','type':'figure'},"
                           "{'id':'A','type':'bone','parent':'#F',"
                           " 'center_point':[{'id':'y','value':100}],"
                           " 'general_scale':{'id':'general_scale','value':2}},"
                           "{'id':'N','parent':'#A',"
                           " 'center_point':[{'id':'x','value':10},{'id':'y','value':100}]},"
                           "{'id':'M','type':'bone','parent':'#N',"
                           " 'center_point':[{'id':'x','value':10},{'id':'y','value':110}]},"
                           "{'id':'B','type':'bone','parent':'#A',"
                           " 'center_point':[{'id':'y','value':110}]}]}";
    INGEST_OK(t.cache, FIG_PATH, doc);
    json_t *a = QUERY_OK(t.cache, "{'figure':'/data/test/Fig.dsf#F','channels':{'A?rotation/z':90}}");
    if (a != NULL) {
        /* N, type "node" under bone A: inherits */
        CHECK_SCALE_DIAG(a, "N", 2, 2, 2, 0);
        CHECK_POS(a, "N", 0, 120, 0, 0);
        /* M, bone under a node: inherits */
        CHECK_SCALE_DIAG(a, "M", 2, 2, 2, 0);
        CHECK_POS(a, "M", -20, 120, 0, 0);
        /* B, bone under bone: does not */
        CHECK_SCALE_DIAG(a, "B", 1, 1, 1, 0);
        CHECK_POS(a, "B", -20, 100, 0, 0);
    }
    json_decref(a);
    tc_close(&t);
}

TEST(orientation_frame)
{
    struct tmp_cache t;
    if (tc_open(&t) != 0)
        return;
    const char *doc = HEAD "'node_library':["
                           "{'id':'R','type':'figure'},"
                           "{'id':'O','type':'bone','parent':'#R',"
                           " 'orientation':[{'id':'z','value':90}]},"
                           "{'id':'K','parent':'#O','center_point':[{'id':'x','value':10}]}]}";
    INGEST_OK(t.cache, "/data/test/Orient.dsf", doc);
    json_t *a = QUERY_OK(t.cache,
                         "{'figure':'/data/test/Orient.dsf#R','channels':{'O?rotation/x':30}}");
    if (a != NULL) {
        /* O = R_z(90), rotation x = 30 about the local X axis = world +Y: R_y(30) */
        double c = cos(30 * DEG), s = sin(30 * DEG);
        CHECK_QUAT(a, "O", 0, sin(15 * DEG), 0, cos(15 * DEG), 1e-12);
        const double m[16] = {c, 0, -s, 0, 0, 1, 0, 0, s, 0, c, 0, 0, 0, 0, 1};
        CHECK_MATRIX(a, "O", m, 1e-12);
        CHECK_POS(a, "O", 0, 0, 0, 1e-12);
        CHECK_POS(a, "K", 10 * c, 0, -10 * s, 1e-12);
        CHECK_QUAT(a, "K", 0, sin(15 * DEG), 0, cos(15 * DEG), 1e-12);
    }
    json_decref(a);
    tc_close(&t);
}

TEST(non_uniform_scale_on_oriented_parent)
{
    struct tmp_cache t;
    if (tc_open(&t) != 0)
        return;
    /* P: orientation z 90 turns its local X (scaled by 2) onto world Y. */
    const char *doc = HEAD "'node_library':["
                           "{'id':'R','type':'figure'},"
                           "{'id':'P','type':'bone','parent':'#R',"
                           " 'orientation':[{'id':'z','value':90}],'scale':[{'id':'x','value':2}]},"
                           "{'id':'C1','type':'bone','parent':'#P','center_point':[{'id':'y','value':10}]},"
                           "{'id':'C2','parent':'#P','center_point':[{'id':'x','value':10}]}]}";
    INGEST_OK(t.cache, "/data/test/Aniso.dsf", doc);
    json_t *a = QUERY_OK(t.cache, "{'figure':'/data/test/Aniso.dsf#R'}");
    if (a != NULL) {
        CHECK_SCALE_DIAG(a, "P", 1, 2, 1, 1e-15);
        CHECK_QUAT(a, "P", 0, 0, 0, 1, 1e-15);
        /* non-inheriting child: the oriented inverse of P's local scale cancels it
         * exactly (the diagonal inverse would leave diag(0.5, 2, 1)) */
        CHECK_SCALE_DIAG(a, "C1", 1, 1, 1, 1e-15);
        CHECK_POS(a, "C1", 0, 20, 0, 1e-12);
        /* inheriting child keeps P's world-Y stretch */
        CHECK_SCALE_DIAG(a, "C2", 1, 2, 1, 1e-15);
        CHECK_POS(a, "C2", 10, 0, 0, 1e-12);
    }
    json_decref(a);
    tc_close(&t);
}

TEST(matrix_layout_with_sheared_scale)
{
    /* P: orientation z 45 and scale x 2 give Sl = [1.5 .5 0; .5 1.5 0; 0 0 1];
     * C (inherits) adds scale y 3: G_scale = [1.5 1.5 0; .5 4.5 0; 0 0 1], which
     * is not symmetric, so it shows whether "scale" is column-major. C's
     * rotation z 90 gives matrix = R_z(90) G_scale (not G_scale R_z(90)). */
    struct tmp_cache t;
    if (tc_open(&t) != 0)
        return;
    const char *doc = HEAD "'node_library':["
                           "{'id':'R','type':'figure'},"
                           "{'id':'P','parent':'#R','orientation':[{'id':'z','value':45}],"
                           " 'scale':[{'id':'x','value':2}]},"
                           "{'id':'C','parent':'#P','scale':[{'id':'y','value':3}]},"
                           "{'id':'D','parent':'#C','center_point':[{'id':'y','value':1}]}]}";
    INGEST_OK(t.cache, "/data/test/Shear.dsf", doc);
    json_t *a = QUERY_OK(t.cache, "{'figure':'/data/test/Shear.dsf#R'}");
    if (a != NULL) {
        const double p_scale[9] = {1.5, 0.5, 0, 0.5, 1.5, 0, 0, 0, 1};
        check_array_at(__FILE__, __LINE__, a, "P", "scale", p_scale, 9, 1e-12);
        const double c_scale[9] = {1.5, 0.5, 0, 1.5, 4.5, 0, 0, 0, 1};
        check_array_at(__FILE__, __LINE__, a, "C", "scale", c_scale, 9, 1e-12);
        const double c_matrix[16] = {1.5, 0.5, 0, 0, 1.5, 4.5, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
        CHECK_MATRIX(a, "C", c_matrix, 1e-12);
        CHECK_POS(a, "D", 1.5, 4.5, 0, 1e-12);
    }
    json_decref(a);
    a = QUERY_OK(t.cache, "{'figure':'/data/test/Shear.dsf#R','channels':{'C?rotation/z':90}}");
    if (a != NULL) {
        const double c_scale[9] = {1.5, 0.5, 0, 1.5, 4.5, 0, 0, 0, 1};
        check_array_at(__FILE__, __LINE__, a, "C", "scale", c_scale, 9, 1e-12);
        const double c_matrix[16] = {-0.5, 1.5, 0, 0, -4.5, 1.5, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
        CHECK_MATRIX(a, "C", c_matrix, 1e-12);
        CHECK_POS(a, "D", -4.5, 1.5, 0, 1e-12);
        CHECK_QUAT(a, "C", 0, 0, R2, R2, 1e-15);
    }
    json_decref(a);
    /* the quaternion keeps w >= 0: z = 270 is z = -90 */
    json_t *a1 = QUERY_OK(t.cache, "{'figure':'/data/test/Shear.dsf#R','channels':{'C?rotation/z':270}}");
    if (a1 != NULL)
        CHECK_QUAT(a1, "C", 0, 0, -R2, R2, 1e-12);
    json_decref(a1);
    tc_close(&t);
}

/* ---- clamping ----------------------------------------------------------- */

#define CLAMP_DOC                                                                     \
    HEAD "'node_library':["                                                           \
         "{'id':'R','type':'figure'},"                                                \
         "{'id':'Jx','type':'bone','parent':'#R','rotation':[{'id':'x','value':0,"    \
         "  'min':-45,'max':45,'clamped':true}]},"                                    \
         "{'id':'Jm','type':'bone','parent':'#R','rotation':[{'id':'x','value':0,"    \
         "  'min':-45,'max':45,'clamped':true}]},"                                    \
         "{'id':'Jy','type':'bone','parent':'#R','rotation':[{'id':'y','value':80,"   \
         "  'min':-10,'max':10,'clamped':true}]},"                                    \
         "{'id':'Jz','type':'bone','parent':'#R','rotation':[{'id':'z','value':0,"    \
         "  'min':-5,'max':5,'clamped':false}]},"                                     \
         "{'id':'Jn','type':'bone','parent':'#R','rotation':[{'id':'x','value':0,"    \
         "  'min':-10,'clamped':true}]},"                                             \
         "{'id':'Jw','type':'bone','parent':'#R','rotation':[{'id':'x','value':0,"    \
         "  'min':-45,'max':45,'clamped':true}]}]}"

/* Does the "clamped" list mention `key`? Entries may be strings or objects with "key". */
static bool clamped_lists(json_t *answer, const char *key)
{
    size_t i;
    json_t *entry;
    json_array_foreach(json_object_get(answer, "clamped"), i, entry)
    {
        const char *k = json_is_string(entry) ? json_string_value(entry)
                                              : str_member(entry, "key");
        if (k != NULL && strcmp(k, key) == 0)
            return true;
    }
    return false;
}

TEST(clamping)
{
    struct tmp_cache t;
    if (tc_open(&t) != 0)
        return;
    INGEST_OK(t.cache, "/data/test/Clamp.dsf", CLAMP_DOC);
    json_t *a = QUERY_OK(t.cache, "{'figure':'/data/test/Clamp.dsf#R','channels':{"
                                  "'Jx?rotation/x':90,'Jm?rotation/x':-90,'Jz?rotation/z':60,"
                                  "'Jn?rotation/x':-20,'Jw?rotation/x':30}}");
    if (a != NULL) {
        CHECK_QUAT(a, "Jx", sin(22.5 * DEG), 0, 0, cos(22.5 * DEG), 1e-12);
        CHECK_QUAT(a, "Jm", -sin(22.5 * DEG), 0, 0, cos(22.5 * DEG), 1e-12);
        /* base value outside the limits is held too */
        CHECK_QUAT(a, "Jy", 0, sin(5 * DEG), 0, cos(5 * DEG), 1e-12);
        /* not clamped: min/max do not apply */
        CHECK_QUAT(a, "Jz", 0, 0, 0.5, sqrt(3.0) / 2, 1e-12);
        /* only a min */
        CHECK_QUAT(a, "Jn", -sin(5 * DEG), 0, 0, cos(5 * DEG), 1e-12);
        /* inside the limits */
        CHECK_QUAT(a, "Jw", sin(15 * DEG), 0, 0, cos(15 * DEG), 1e-12);
        CHECK_INT(json_array_size(json_object_get(a, "clamped")), 3);
        CHECK(clamped_lists(a, "Jx?rotation/x"));
        CHECK(clamped_lists(a, "Jm?rotation/x"));
        CHECK(clamped_lists(a, "Jn?rotation/x"));
        CHECK(!clamped_lists(a, "Jz?rotation/z"));
        CHECK(!clamped_lists(a, "Jw?rotation/x"));
        json_t *first = json_array_get(json_object_get(a, "clamped"), 0);
        if (json_is_object(first) && strcmp(str_member(first, "key"), "Jx?rotation/x") == 0) {
            CHECK_NEAR(json_number_value(json_object_get(first, "requested")), 90, 0);
            CHECK_NEAR(json_number_value(json_object_get(first, "value")), 45, 0);
        }
    }
    json_decref(a);
    /* base value held without any request, and not listed */
    a = QUERY_OK(t.cache, "{'figure':'/data/test/Clamp.dsf#R'}");
    if (a != NULL) {
        CHECK_QUAT(a, "Jy", 0, sin(5 * DEG), 0, cos(5 * DEG), 1e-12);
        CHECK_INT(json_array_size(json_object_get(a, "clamped")), 0);
    }
    json_decref(a);
    /* "clamp": false holds nothing */
    a = QUERY_OK(t.cache, "{'figure':'/data/test/Clamp.dsf#R','clamp':false,'channels':{"
                          "'Jx?rotation/x':90,'Jm?rotation/x':-90,'Jz?rotation/z':60}}");
    if (a != NULL) {
        CHECK_QUAT(a, "Jx", R2, 0, 0, R2, 1e-12);
        CHECK_QUAT(a, "Jm", -R2, 0, 0, R2, 1e-12);
        CHECK_QUAT(a, "Jy", 0, sin(40 * DEG), 0, cos(40 * DEG), 1e-12);
        CHECK_QUAT(a, "Jz", 0, 0, 0.5, sqrt(3.0) / 2, 1e-12);
        CHECK_INT(json_array_size(json_object_get(a, "clamped")), 0);
    }
    json_decref(a);
    tc_close(&t);
}

/* ---- channel keys ------------------------------------------------------- */

#define KEYS_PATH "/data/test/Keys.dsf"
#define KEYS_DOC                                                                      \
    HEAD "'node_library':["                                                           \
         "{'id':'F','name':'FigName','type':'figure'},"                               \
         "{'id':'k1','name':'n1','type':'bone','parent':'#F'},"                       \
         "{'id':'k2','name':'nameTwo','type':'bone','parent':'#F'},"                  \
         "{'id':'k3','type':'bone','parent':'#F'},"                                   \
         "{'id':'k4','type':'bone','parent':'#F'},"                                   \
         "{'id':'k5','type':'bone','parent':'#F'},"                                   \
         "{'id':'k6','type':'bone','parent':'#F'},"                                   \
         "{'id':'k7','name':'seven','type':'bone','parent':'#F'},"                    \
         "{'id':'k8','name':'eight','type':'bone','parent':'#F'},"                    \
         "{'id':'k9 sp','type':'bone','parent':'#F'},"                                \
         "{'id':'k10','name':'ten','type':'bone','parent':'#k1'},"                    \
         "{'id':'k11','name':'eleven','type':'bone','parent':'#k10'},"                \
         "{'id':'k12','type':'bone','parent':'#F'},"                                  \
         "{'id':'k13','type':'bone','parent':'#F'},"                                  \
         "{'id':'k15','name':'k1','type':'bone','parent':'#F'},"                      \
         "{'id':'k16','name':'k2','type':'bone','parent':'#F'}]}"

TEST(every_channel_key_form)
{
    struct tmp_cache t;
    if (tc_open(&t) != 0)
        return;
    INGEST_OK(t.cache, KEYS_PATH, KEYS_DOC);
    json_t *a = QUERY_OK(t.cache,
                         "{'figure':'/data/test/Keys.dsf#F','strict':true,'channels':{"
                         "'k1?translation/x':1,"
                         "'nameTwo?translation/x':2,"
                         "'/data/test/Keys.dsf#k3?translation/x':3,"
                         "'/DATA/TEST/keys.DSF#k4?translation/x':4,"
                         "'#k5?translation/x':5,"
                         "'k6:#k6?translation/x':6,"
                         "'name://@selection/seven:?translation/x/value':7,"
                         "'id://@selection/k8:?translation/x':8,"
                         "'k9%20sp?translation/x':9,"
                         "'name://@selection/n1/ten:?translation/x':10,"
                         "'name://@selection/eleven:?translation/x/value':11,"
                         "'/data/test/Keys.dsf#k12?scale/general':2,"
                         "'k13?general_scale/value':3,"
                         "'name://@selection:?translation/z/value':100}}");
    if (a != NULL) {
        CHECK_INT(json_array_size(json_object_get(a, "unmatched")), 0);
        CHECK_POS(a, "F", 0, 0, 100, 0);
        char id[8];
        for (int i = 1; i <= 8; i++) {
            snprintf(id, sizeof id, "k%d", i);
            const double want[3] = {i, 0, 100};
            check_array_at(__FILE__, __LINE__, a, id, "position", want, 3, 0);
        }
        CHECK_POS(a, "k9 sp", 9, 0, 100, 0);
        CHECK_POS(a, "k10", 11, 0, 100, 0);  /* under k1 */
        CHECK_POS(a, "k11", 22, 0, 100, 0);  /* under k10: a descendant, not a child */
        CHECK_SCALE_DIAG(a, "k12", 2, 2, 2, 0);
        CHECK_SCALE_DIAG(a, "k13", 3, 3, 3, 0);
        /* "k1?" and "nameTwo?" picked ids before names: k15 (named k1) and k16 untouched */
        CHECK_POS(a, "k15", 0, 0, 100, 0);
        CHECK_POS(a, "k16", 0, 0, 100, 0);
        json_t *k9 = node_of(a, "k9 sp");
        if (k9 != NULL)
            CHECK_STR(str_member(k9, "uri"), "/data/test/Keys.dsf#k9%20sp");
    }
    json_decref(a);
    /* a NODE key names by name when no id matches; the id wins when both do */
    a = QUERY_OK(t.cache, "{'figure':'/data/test/Keys.dsf#F','channels':{"
                          "'k2?translation/y':5,'seven?translation/y':7}}");
    if (a != NULL) {
        CHECK_POS(a, "k2", 0, 5, 0, 0);
        CHECK_POS(a, "k16", 0, 0, 0, 0);
        CHECK_POS(a, "k7", 0, 7, 0, 0);
    }
    json_decref(a);
    tc_close(&t);
}

TEST(unmatched_keys_and_strict)
{
    struct tmp_cache t;
    if (tc_open(&t) != 0)
        return;
    INGEST_OK(t.cache, KEYS_PATH, KEYS_DOC);
    const char *keys = "'Nope?rotation/x':1,'/data/other.dsf#k1?rotation/x':1,"
                       "'name://@selection/nobody:?rotation/x':1,'#nobody?rotation/x':1,"
                       "'id://@selection/seven:?rotation/x':1,'k1?rotation/x':10";
    char request[1024];
    snprintf(request, sizeof request, "{'figure':'/data/test/Keys.dsf#F','channels':{%s}}", keys);
    json_t *a = QUERY_OK(t.cache, request);
    if (a != NULL) {
        json_t *unmatched = json_object_get(a, "unmatched");
        CHECK_INT(json_array_size(unmatched), 5);
        const char *want[] = {"Nope?rotation/x", "/data/other.dsf#k1?rotation/x",
                              "name://@selection/nobody:?rotation/x", "#nobody?rotation/x",
                              "id://@selection/seven:?rotation/x"};
        for (int w = 0; w < 5; w++) {
            bool found = false;
            size_t i;
            json_t *entry;
            json_array_foreach(unmatched, i, entry)
            {
                found = found || strcmp(json_string_value(entry), want[w]) == 0;
            }
            CHECK_MSG(found, "%s not listed as unmatched", want[w]);
        }
        CHECK_QUAT(a, "k1", sin(5 * DEG), 0, 0, cos(5 * DEG), 1e-12);
    }
    json_decref(a);
    snprintf(request, sizeof request,
             "{'figure':'/data/test/Keys.dsf#F','strict':true,'channels':{%s}}", keys);
    struct err err;
    query_error_at(__FILE__, __LINE__, t.cache, NULL, request, ERR_UNPROCESSABLE,
                   "unmatched-channel-keys", &err);
    json_t *listed = err.extra != NULL ? json_object_get(err.extra, "unmatched") : NULL;
    CHECK(json_is_array(listed));
    CHECK_INT(json_array_size(listed), 5);
    err_free(&err);
    /* strict with every key matched is fine */
    json_decref(QUERY_OK(t.cache, "{'figure':'/data/test/Keys.dsf#F','strict':true,"
                                  "'channels':{'k1?rotation/x':10}}"));
    tc_close(&t);
}

TEST(conflicting_keys)
{
    struct tmp_cache t;
    if (tc_open(&t) != 0)
        return;
    INGEST_OK(t.cache, FIG_PATH, FIG_DOC);
    QUERY_ERROR(t.cache, NULL,
                "{'figure':'/data/test/Fig.dsf#F','channels':{'A?rotation/z':90,'#A?rotation/z':45}}",
                ERR_INVALID, "conflicting-channel-keys");
    QUERY_ERROR(t.cache, NULL,
                "{'figure':'/data/test/Fig.dsf#F','channels':{'A?scale/general':2,"
                "'A?general_scale/value':3}}",
                ERR_INVALID, "conflicting-channel-keys");
    QUERY_ERROR(t.cache, NULL,
                "{'figure':'/data/test/Fig.dsf#F','channels':{'name://@selection:?rotation/x':1,"
                "'F?rotation/x/value':2}}",
                ERR_INVALID, "conflicting-channel-keys");
    QUERY_ERROR(t.cache, NULL,
                "{'figure':'/data/test/Fig.dsf#F','channels':{'boneB?rotation/y':1,"
                "'/DATA/test/FIG.dsf#B?rotation/y':2}}",
                ERR_INVALID, "conflicting-channel-keys");
    /* different axes of one node do not conflict */
    json_decref(QUERY_OK(t.cache, "{'figure':'/data/test/Fig.dsf#F','channels':{"
                                  "'A?rotation/z':90,'#A?rotation/x':1}}"));
    tc_close(&t);
}

TEST(nodes_only_requests)
{
    struct tmp_cache t;
    if (tc_open(&t) != 0)
        return;
    INGEST_OK(t.cache, FIG_PATH, FIG_DOC);
    json_t *a = QUERY_OK(t.cache, "{'nodes':['/data/test/Fig.dsf#B'],'channels':{'A?rotation/z':90}}");
    if (a != NULL) {
        CHECK_INT(node_count(a), 1);
        CHECK_POS(a, "B", -100, 100, 0, 0);
        CHECK_MATRIX(a, "B", B_MATRIX, 0);
    }
    json_decref(a);
    /* parents before children, whatever the request order */
    a = QUERY_OK(t.cache, "{'nodes':['/data/test/Fig.dsf#B','/data/test/Fig.dsf#A'],"
                          "'channels':{'#A?rotation/z':90}}");
    if (a != NULL) {
        CHECK_INT(node_count(a), 2);
        CHECK_INT(index_of(a, "A"), 0);
        CHECK_INT(index_of(a, "B"), 1);
        CHECK_POS(a, "A", 0, 100, 0, 0);
        CHECK_POS(a, "B", -100, 100, 0, 0);
    }
    json_decref(a);
    /* @selection is the root of the hierarchy */
    a = QUERY_OK(t.cache, "{'nodes':['/data/test/Fig.dsf#B'],'strict':true,"
                          "'channels':{'name://@selection:?translation/x':5}}");
    if (a != NULL)
        CHECK_POS(a, "B", 5, 200, 0, 0);
    json_decref(a);
    a = QUERY_OK(t.cache, "{'nodes':['/data/test/Fig.dsf#B'],'strict':true,"
                          "'channels':{'name://@selection/boneA:?rotation/z':90}}");
    if (a != NULL)
        CHECK_POS(a, "B", -100, 100, 0, 0);
    json_decref(a);
    /* figure + nodes: just those nodes, the figure as context */
    a = QUERY_OK(t.cache, "{'figure':'/data/test/Fig.dsf#F','nodes':['/data/test/Fig.dsf#B'],"
                          "'strict':true,'channels':{'#A?rotation/z':90}}");
    if (a != NULL) {
        CHECK_INT(node_count(a), 1);
        CHECK_POS(a, "B", -100, 100, 0, 0);
    }
    json_decref(a);
    /* "#ID" node URIs are read against the figure's file */
    a = QUERY_OK(t.cache, "{'figure':'/data/test/Fig.dsf#F','nodes':['#B']}");
    if (a != NULL) {
        CHECK_INT(node_count(a), 1);
        CHECK_POS(a, "B", 0, 200, 0, 0);
    }
    json_decref(a);
    /* a node given twice is answered once */
    a = QUERY_OK(t.cache, "{'nodes':['/data/test/Fig.dsf#B','/DATA/test/fig.dsf#B']}");
    if (a != NULL)
        CHECK_INT(node_count(a), 1);
    json_decref(a);
    tc_close(&t);
}

TEST(figure_by_name_and_subtree)
{
    struct tmp_cache t;
    if (tc_open(&t) != 0)
        return;
    INGEST_OK(t.cache, FIG_PATH, FIG_DOC);
    /* the name scheme finds a node by name; the figure may be any node */
    json_t *a = QUERY_OK(t.cache, "{'figure':'name:/data/test/Fig.dsf#boneA','strict':true,"
                                  "'channels':{'name://@selection:?rotation/z':90}}");
    if (a != NULL) {
        CHECK_INT(node_count(a), 2);
        CHECK(node_of(a, "F") == NULL);
        CHECK_POS(a, "A", 0, 100, 0, 0);
        CHECK_POS(a, "B", -100, 100, 0, 0);
    }
    json_decref(a);
    tc_close(&t);
}

TEST(request_errors)
{
    struct tmp_cache t;
    if (tc_open(&t) != 0)
        return;
    INGEST_OK(t.cache, FIG_PATH, FIG_DOC);
    QUERY_ERROR(t.cache, NULL, "[1]", ERR_INVALID, "invalid-request");
    QUERY_ERROR(t.cache, NULL, "{}", ERR_INVALID, "invalid-request");
    QUERY_ERROR(t.cache, NULL, "{'nodes':[]}", ERR_INVALID, "invalid-request");
    QUERY_ERROR(t.cache, NULL, "{'figure':'/data/test/Fig.dsf#F','extra':1}", ERR_INVALID,
                "invalid-request");
    QUERY_ERROR(t.cache, NULL, "{'figure':5}", ERR_INVALID, "invalid-request");
    QUERY_ERROR(t.cache, NULL, "{'nodes':'/data/test/Fig.dsf#F'}", ERR_INVALID, "invalid-request");
    QUERY_ERROR(t.cache, NULL, "{'nodes':[5]}", ERR_INVALID, "invalid-request");
    QUERY_ERROR(t.cache, NULL, "{'figure':'/data/test/Fig.dsf#F','channels':[]}", ERR_INVALID,
                "invalid-request");
    QUERY_ERROR(t.cache, NULL, "{'figure':'/data/test/Fig.dsf#F','clamp':1}", ERR_INVALID,
                "invalid-request");
    QUERY_ERROR(t.cache, NULL, "{'figure':'/data/test/Fig.dsf#F','strict':'yes'}", ERR_INVALID,
                "invalid-request");
    QUERY_ERROR(t.cache, NULL, "{'figure':'/data/test/Fig.dsf#F','channels':{'A?rotation/z':'90'}}",
                ERR_INVALID, "invalid-channel-value");
    QUERY_ERROR(t.cache, NULL, "{'figure':'/data/test/Fig.dsf#F','channels':{'A?rotation/z':null}}",
                ERR_INVALID, "invalid-channel-value");
    QUERY_ERROR(t.cache, NULL, "{'figure':'/data/test/Fig.dsf#F','channels':{'A':1}}", ERR_INVALID,
                "invalid-channel-key");
    QUERY_ERROR(t.cache, NULL, "{'figure':'/data/test/Fig.dsf#F','channels':{'A?rotation/w':1}}",
                ERR_INVALID, "unknown-property");
    QUERY_ERROR(t.cache, NULL, "{'figure':'#F'}", ERR_INVALID, "invalid-uri");
    QUERY_ERROR(t.cache, NULL, "{'figure':'/data/test/Fig.dsf'}", ERR_INVALID, "invalid-uri");
    QUERY_ERROR(t.cache, NULL, "{'figure':'/data/test/Nope.dsf#F'}", ERR_NOT_FOUND,
                "file-not-found");
    QUERY_ERROR(t.cache, NULL, "{'figure':'/data/test/Fig.dsf#Nope'}", ERR_NOT_FOUND,
                "node-not-found");
    QUERY_ERROR(t.cache, NULL, "{'nodes':['/data/test/Fig.dsf#f']}", ERR_NOT_FOUND,
                "node-not-found");
    tc_close(&t);
}

/* ---- cross-file hierarchies --------------------------------------------- */

TEST(cross_file_parent)
{
    struct tmp_cache t;
    if (tc_open(&t) != 0)
        return;
    /* the child file first: its parent is unresolved until Fig arrives */
    json_t *answer = NULL;
    struct err err;
    err_init(&err);
    CHECK_INT(ingest_try(t.cache, EXTRA_PATH, EXTRA_DOC, NULL, &answer, &err), 0);
    json_t *unresolved = json_object_get(answer, "unresolved");
    CHECK_INT(json_array_size(unresolved), 1);
    json_t *first = json_array_get(unresolved, 0);
    if (first != NULL) {
        CHECK_STR(str_member(first, "from"), "/data/test/Extra.dsf#X");
        CHECK_STR(str_member(first, "field"), "parent");
        CHECK_STR(str_member(first, "target"), "/DATA/Test/fig.DSF#A");
    }
    json_decref(answer);
    err_free(&err);
    INGEST_OK(t.cache, FIG_PATH, FIG_DOC);

    json_t *a = QUERY_OK(t.cache, FIG_REQUEST);
    if (a != NULL) {
        CHECK_INT(node_count(a), 5);
        CHECK_POS(a, "X", -40, 100, 0, 0);
        CHECK_SCALE_DIAG(a, "X", 1, 1, 1, 0);
        CHECK_POS(a, "Y", -50, 100, 0, 0);
        CHECK_QUAT(a, "Y", 0, 0, R2, R2, 1e-15);
        CHECK(index_of(a, "A") < index_of(a, "X"));
        CHECK(index_of(a, "X") < index_of(a, "Y"));
        json_t *x = node_of(a, "X");
        if (x != NULL) {
            CHECK_STR(str_member(x, "uri"), "/data/test/Extra.dsf#X");
            CHECK_STR(str_member(x, "parent"), "/data/test/Fig.dsf#A");
        }
    }
    json_decref(a);
    /* answers through the parent in the other file */
    a = QUERY_OK(t.cache, "{'figure':'/data/test/Extra.dsf#X','strict':true,"
                          "'channels':{'/data/test/Fig.dsf#A?rotation/z':90}}");
    if (a != NULL) {
        CHECK_INT(node_count(a), 2);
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
        CHECK_INT(node_count(a), 1);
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
    tc_close(&t);
}

TEST(missing_parent)
{
    struct tmp_cache t;
    if (tc_open(&t) != 0)
        return;
    INGEST_OK(t.cache, "/data/test/Orphan.dsf",
              HEAD "'node_library':[{'id':'O','type':'bone','parent':'/data/test/Missing%20One.dsf#hip'},"
                   "{'id':'O2','type':'bone','parent':'#O'}]}");
    struct err err;
    query_error_at(__FILE__, __LINE__, t.cache, NULL, "{'figure':'/data/test/Orphan.dsf#O'}",
                   ERR_CONFLICT, "unresolved-parent", &err);
    json_t *missing = err.extra != NULL ? json_object_get(err.extra, "missing") : NULL;
    CHECK(json_is_array(missing));
    CHECK_INT(json_array_size(missing), 1);
    CHECK_STR(json_string_value(json_array_get(missing, 0)), "/data/test/Missing%20One.dsf#hip");
    err_free(&err);
    query_error_at(__FILE__, __LINE__, t.cache, NULL, "{'nodes':['/data/test/Orphan.dsf#O2']}",
                   ERR_CONFLICT, "unresolved-parent", &err);
    missing = err.extra != NULL ? json_object_get(err.extra, "missing") : NULL;
    CHECK_INT(json_array_size(missing), 1);
    err_free(&err);
    /* a parent file that exists but lacks the node is missing too */
    INGEST_OK(t.cache, "/data/test/Half.dsf",
              HEAD "'node_library':[{'id':'H','type':'bone','parent':'/data/test/Orphan.dsf#Nope'}]}");
    query_error_at(__FILE__, __LINE__, t.cache, NULL, "{'figure':'/data/test/Half.dsf#H'}",
                   ERR_CONFLICT, "unresolved-parent", &err);
    missing = err.extra != NULL ? json_object_get(err.extra, "missing") : NULL;
    CHECK_STR(json_string_value(json_array_get(missing, 0)), "/data/test/Orphan.dsf#Nope");
    err_free(&err);
    /* the parent arrives: the same query answers */
    INGEST_OK(t.cache, "/data/test/Missing One.dsf",
              HEAD "'node_library':[{'id':'hip','type':'bone','center_point':[{'id':'y','value':90}],"
                   "'translation':[{'id':'x','value':3}]}]}");
    json_t *a = QUERY_OK(t.cache, "{'figure':'/data/test/Orphan.dsf#O'}");
    if (a != NULL) {
        CHECK_INT(node_count(a), 2);
        CHECK_POS(a, "O", 3, 0, 0, 0);
        CHECK_POS(a, "O2", 3, 0, 0, 0);
    }
    json_decref(a);
    tc_close(&t);
}

/* Expects ERR_CONFLICT "reference-cycle" whose extra "cycle" lists every URI of
 * `members` (in any order) and not `outsider`. */
static void check_cycle_at(const char *file, int line, struct cache *c, const char *request,
                           const char *const *members, const char *outsider)
{
    struct err err;
    query_error_at(file, line, c, NULL, request, ERR_CONFLICT, "reference-cycle", &err);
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

#define check_cycle(c, request, members, outsider)                                  \
    check_cycle_at(__FILE__, __LINE__, (c), (request), (members), (outsider))

TEST(cross_file_cycle)
{
    struct tmp_cache t;
    if (tc_open(&t) != 0)
        return;
    INGEST_OK(t.cache, "/data/cyc/P.dsf", HEAD "'node_library':[{'id':'p','parent':'/data/cyc/Q.dsf#q'}]}");
    INGEST_OK(t.cache, "/data/cyc/Q.dsf", HEAD "'node_library':[{'id':'q','parent':'/data/cyc/P.dsf#p'}]}");
    INGEST_OK(t.cache, "/data/cyc/R.dsf", HEAD "'node_library':[{'id':'r','parent':'/data/cyc/P.dsf#p'}]}");
    const char *pq[] = {"/data/cyc/P.dsf#p", "/data/cyc/Q.dsf#q", NULL};
    check_cycle(t.cache, "{'figure':'/data/cyc/P.dsf#p'}", pq, NULL);
    check_cycle(t.cache, "{'nodes':['/data/cyc/Q.dsf#q']}", pq, NULL);
    /* a node hanging off the cycle: the cycle is p and q, not r */
    check_cycle(t.cache, "{'figure':'/data/cyc/R.dsf#r'}", pq, "/data/cyc/R.dsf#r");
    check_cycle(t.cache, "{'nodes':['/data/cyc/R.dsf#r']}", pq, "/data/cyc/R.dsf#r");
    /* three files */
    INGEST_OK(t.cache, "/data/cyc3/A.dsf", HEAD "'node_library':[{'id':'a','parent':'/data/cyc3/B.dsf#b'}]}");
    INGEST_OK(t.cache, "/data/cyc3/B.dsf", HEAD "'node_library':[{'id':'b','parent':'/data/cyc3/C.dsf#c'}]}");
    INGEST_OK(t.cache, "/data/cyc3/C.dsf", HEAD "'node_library':[{'id':'c','parent':'/data/cyc3/A.dsf#a'}]}");
    const char *abc[] = {"/data/cyc3/A.dsf#a", "/data/cyc3/B.dsf#b", "/data/cyc3/C.dsf#c", NULL};
    check_cycle(t.cache, "{'figure':'/data/cyc3/B.dsf#b'}", abc, NULL);
    check_cycle(t.cache, "{'nodes':['/data/cyc3/C.dsf#c']}", abc, NULL);
    tc_close(&t);
}

/* ---- replace, unchanged, failed ingests, reopen ------------------------- */

TEST(replacing_a_file_changes_answers)
{
    struct tmp_cache t;
    if (tc_open(&t) != 0)
        return;
    INGEST_OK(t.cache, FIG_PATH, FIG_DOC);
    json_t *before = QUERY_OK(t.cache, "{'figure':'/data/test/Fig.dsf#F'}");
    if (before != NULL)
        CHECK_POS(before, "A", 0, 100, 0, 0);
    const char *moved = HEAD "'node_library':["
                             "{'id':'F','type':'figure'},"
                             "{'id':'A','type':'bone','parent':'#F','center_point':[{'id':'y','value':110}]}]}";
    enum cache_store_status status = CACHE_CREATED;
    /* the same file under another case of its path */
    ingest_ok_at(__FILE__, __LINE__, t.cache, "/DATA/test/fig.DSF", moved, &status);
    CHECK_INT(status, CACHE_REPLACED);
    json_t *after = QUERY_OK(t.cache, "{'figure':'/data/test/Fig.dsf#F'}");
    if (after != NULL) {
        CHECK_INT(node_count(after), 2);
        CHECK_POS(after, "A", 0, 110, 0, 0);
        CHECK(node_of(after, "B") == NULL);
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
    tc_close(&t);
}

TEST(identical_bytes_are_unchanged)
{
    struct tmp_cache t;
    if (tc_open(&t) != 0)
        return;
    enum cache_store_status status = CACHE_UNCHANGED;
    json_t *answer = NULL;
    struct err err;
    err_init(&err);
    CHECK_INT(ingest_try(t.cache, FIG_PATH, FIG_DOC, &status, &answer, &err), 0);
    CHECK_INT(status, CACHE_CREATED);
    if (answer != NULL) {
        CHECK_STR(str_member(answer, "status"), "created");
        CHECK_STR(str_member(answer, "path"), FIG_PATH);
        CHECK_STR(str_member(answer, "uri"), FIG_PATH);
        CHECK_INT(json_integer_value(json_object_get(answer, "nodes")), 3);
        char *body = quotes(FIG_DOC);
        char sha[65];
        sha256_hex(body, strlen(body), sha);
        CHECK_STR(str_member(answer, "sha256"), sha);
        CHECK_INT(json_integer_value(json_object_get(answer, "bytes")), (long long)strlen(body));
        free(body);
    }
    json_decref(answer);
    answer = NULL;
    CHECK_INT(ingest_try(t.cache, FIG_PATH, FIG_DOC, &status, &answer, &err), 0);
    CHECK_INT(status, CACHE_UNCHANGED);
    if (answer != NULL) {
        CHECK_STR(str_member(answer, "status"), "unchanged");
        CHECK_INT(json_integer_value(json_object_get(answer, "nodes")), 3);
    }
    json_decref(answer);
    answer = NULL;
    /* without a path (asset_info.id) too */
    CHECK_INT(ingest_try(t.cache, NULL, FIG_DOC, &status, &answer, &err), 0);
    CHECK_INT(status, CACHE_UNCHANGED);
    json_decref(answer);
    struct cache_file f;
    CHECK_INT(cache_get_file(t.cache, "/data/test/fig.dsf", &f, &err), 0);
    CHECK_INT(f.generation, 1);
    CHECK_STR(f.encoding, "plain");
    cache_file_free(&f);
    err_free(&err);
    tc_close(&t);
}

TEST(failing_ingest_keeps_stored_version)
{
    struct tmp_cache t;
    if (tc_open(&t) != 0)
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
        int rc = ingest_try(t.cache, FIG_PATH, bad[i].text, &status, NULL, &err);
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
        CHECK_INT(cache_load_node(t.cache, after.file_id, "B", &node, &err), 0);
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
    tc_close(&t);
}

TEST(reopened_cache_answers_the_same)
{
    struct tmp_cache t;
    if (tc_open(&t) != 0)
        return;
    INGEST_OK(t.cache, FIG_PATH, FIG_DOC);
    INGEST_OK(t.cache, EXTRA_PATH, EXTRA_DOC);
    json_t *before = QUERY_OK(t.cache, FIG_REQUEST);
    int version = cache_schema_version(t.cache);
    CHECK(version >= 1);
    cache_close(t.cache);
    t.cache = NULL;
    if (tc_reopen(&t) == 0) {
        CHECK_INT(cache_schema_version(t.cache), version);
        json_t *after = QUERY_OK(t.cache, FIG_REQUEST);
        CHECK(before != NULL && after != NULL && json_equal(before, after));
        json_decref(after);
        enum cache_store_status status = CACHE_CREATED;
        ingest_ok_at(__FILE__, __LINE__, t.cache, FIG_PATH, FIG_DOC, &status);
        CHECK_INT(status, CACHE_UNCHANGED);
    }
    json_decref(before);
    tc_close(&t);
}

TEST(limits)
{
    struct tmp_cache t;
    if (tc_open(&t) != 0)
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
    CHECK_INT(query_try(t.cache, &limits,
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
    CHECK_INT(query_try(t.cache, &limits, "{'figure':'/data/test/Fig.dsf#F'}", &a, &err), 0);
    json_decref(a);
    /* an upload over body_bytes */
    limits = LIMITS_DEFAULT;
    limits.body_bytes = 10;
    json_t *answer = NULL;
    enum cache_store_status status;
    char *body = quotes(FIG_DOC);
    CHECK_INT(ingest_upload(t.cache, &limits, "/data/test/Big.dsf", (const unsigned char *)body,
                            strlen(body), &answer, &status, &err),
              -1);
    CHECK_INT(err.kind, ERR_TOO_LARGE);
    CHECK_STR(err.code, "body-too-large");
    free(body);
    err_free(&err);
    tc_close(&t);
}

/* ---- ingest paths, delete, catalog -------------------------------------- */

TEST(ingest_path_from_asset_id_and_errors)
{
    struct tmp_cache t;
    if (tc_open(&t) != 0)
        return;
    json_t *answer = NULL;
    struct err err;
    err_init(&err);
    CHECK_INT(ingest_try(t.cache, NULL,
                         "{'file_version':'0.6.0.0','asset_info':{'id':'/data/My%20Dir/Asset%23.dsf'},"
                         "'node_library':[{'id':'a b'}]}",
                         NULL, &answer, &err),
              0);
    if (answer != NULL) {
        CHECK_STR(str_member(answer, "path"), "/data/My Dir/Asset#.dsf");
        CHECK_STR(str_member(answer, "uri"), "/data/My%20Dir/Asset%23.dsf");
    }
    json_decref(answer);
    answer = NULL;
    json_t *a = QUERY_OK(t.cache, "{'figure':'/data/My%20Dir/Asset%23.dsf#a%20b'}");
    if (a != NULL)
        CHECK_STR(str_member(node_of(a, "a b"), "uri"), "/data/My%20Dir/Asset%23.dsf#a%20b");
    json_decref(a);
    err_clear(&err);
    CHECK_INT(ingest_try(t.cache, NULL, "{'file_version':'0.6.0.0','asset_info':{},'node_library':[]}",
                         NULL, &answer, &err),
              -1);
    CHECK_INT(err.kind, ERR_INVALID);
    CHECK_STR(err.code, "missing-asset-id");
    err_clear(&err);
    CHECK_INT(ingest_try(t.cache, "/data/../x.dsf", FIG_DOC, NULL, &answer, &err), -1);
    CHECK_INT(err.kind, ERR_INVALID);
    CHECK_STR(err.code, "path-escape");
    err_clear(&err);
    CHECK_INT(ingest_try(t.cache, "C:/x.dsf", FIG_DOC, NULL, &answer, &err), -1);
    CHECK_STR(err.code, "path-escape");
    err_clear(&err);
    /* a host path in asset_info.id, as real files carry */
    CHECK_INT(ingest_try(t.cache, NULL,
                         "{'file_version':'0.6.0.0','asset_info':{'id':'/C%3A/dev/x.duf'},"
                         "'node_library':[]}",
                         NULL, &answer, &err),
              -1);
    CHECK_INT(err.kind, ERR_INVALID);
    CHECK_STR(err.code, "path-escape");
    CHECK_STR(err.field, "/asset_info/id");
    err_clear(&err);
    CHECK_INT(ingest_try(t.cache, "/data/x.dsf", "", NULL, &answer, &err), -1);
    CHECK_STR(err.code, "empty-body");
    err_free(&err);
    tc_close(&t);
}

TEST(delete_then_query)
{
    struct tmp_cache t;
    if (tc_open(&t) != 0)
        return;
    INGEST_OK(t.cache, FIG_PATH, FIG_DOC);
    INGEST_OK(t.cache, EXTRA_PATH, EXTRA_DOC);
    json_t *answer = NULL;
    struct err err;
    err_init(&err);
    CHECK_INT(ingest_delete(t.cache, "/DATA/TEST/FIG.DSF", &answer, &err), 0);
    if (answer != NULL) {
        CHECK_STR(str_member(answer, "status"), "deleted");
        CHECK_STR(str_member(answer, "path"), FIG_PATH);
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
    ingest_ok_at(__FILE__, __LINE__, t.cache, FIG_PATH, FIG_DOC, &status);
    CHECK_INT(status, CACHE_CREATED);
    err_free(&err);
    tc_close(&t);
}

TEST(cache_node_round_trip)
{
    struct tmp_cache t;
    if (tc_open(&t) != 0)
        return;
    const char *channel = "{'id':'x','type':'float','name':'XRotate','value':1.5,'current_value':-2,"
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
    if (cache_load_node(t.cache, f.file_id, "A", &n, &err) == 0) {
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
        json_t *want = J(channel);
        CHECK(raw != NULL && json_equal(raw, want));
        json_decref(raw);
        json_decref(want);
        CHECK(!n.channels[dson_slot(DSON_ROTATION, 1)].present);
        json_t *extra = n.extra ? json_loads(n.extra, 0, NULL) : NULL;
        json_t *want_extra = J("{'presentation':{'type':'Actor'}}");
        CHECK(extra != NULL && json_equal(extra, want_extra));
        json_decref(extra);
        json_decref(want_extra);
        dson_node_free(&n);
    } else {
        CHECK_MSG(0, "cache_load_node: %s", err.detail);
    }
    err_clear(&err);
    CHECK_INT(cache_load_node(t.cache, f.file_id, "nope", &n, &err), -1);
    CHECK_INT(err.kind, ERR_NOT_FOUND);
    CHECK_STR(err.code, "node-not-found");
    err_clear(&err);
    char *id = NULL;
    CHECK_INT(cache_find_node_by_name(t.cache, f.file_id, "boneA", &id, &err), 0);
    CHECK_STR(id, "A");
    free(id);
    err_clear(&err);
    CHECK_INT(cache_get_file(t.cache, "/data/test/nope.dsf", &f, &err) == -1 ? 1 : 0, 1);
    CHECK_STR(err.code, "file-not-found");
    cache_file_free(&f);
    err_free(&err);
    tc_close(&t);
}

TEST(catalog_views)
{
    struct tmp_cache t;
    if (tc_open(&t) != 0)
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
    CHECK_STR(str_member(json_array_get(list, 0), "path"), "/data/test/Aaa.dsf");
    CHECK_STR(str_member(json_array_get(list, 1), "path"), EXTRA_PATH);
    const char *next = str_member(files, "next");
    CHECK(next != NULL);
    json_t *files2 = NULL;
    if (next != NULL) {
        CHECK_INT(catalog_files(t.cache, next, "2", &files2, &err), 0);
        CHECK_INT(json_array_size(json_object_get(files2, "files")), 1);
        CHECK_STR(str_member(json_array_get(json_object_get(files2, "files"), 0), "path"),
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
        CHECK_STR(str_member(file, "path"), FIG_PATH);
        CHECK_STR(str_member(file, "uri"), FIG_PATH);
        CHECK_INT(json_integer_value(json_object_get(file, "nodes")), 3);
        CHECK_INT(json_integer_value(json_object_get(file, "generation")), 1);
        CHECK_STR(str_member(file, "encoding"), "plain");
        CHECK_STR(str_member(file, "file_version"), "0.6.0.0");
        CHECK_INT(strlen(str_member(file, "sha256") ? str_member(file, "sha256") : ""), 64);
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
    CHECK_STR(str_member(json_array_get(list, 0), "id"), "F");
    CHECK_STR(str_member(json_array_get(list, 1), "id"), "A");
    CHECK_STR(str_member(json_array_get(list, 1), "uri"), "/data/test/Fig.dsf#A");
    CHECK_STR(str_member(json_array_get(list, 1), "parent"), "#F");
    next = str_member(nodes, "next");
    CHECK(next != NULL);
    if (next != NULL) {
        json_t *nodes2 = NULL;
        CHECK_INT(catalog_file_nodes(t.cache, FIG_PATH, next, "2", &nodes2, &err), 0);
        list = json_object_get(nodes2, "nodes");
        CHECK_INT(json_array_size(list), 1);
        CHECK_STR(str_member(json_array_get(list, 0), "id"), "B");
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
        CHECK_STR(str_member(node, "id"), "A");
        CHECK_STR(str_member(node, "name"), "boneA");
        CHECK_STR(str_member(node, "type"), "bone");
        CHECK_STR(str_member(node, "rotation_order"), "YZX");
        CHECK_STR(str_member(node, "parent"), "/data/test/Fig.dsf#F");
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
        CHECK_STR(str_member(node, "parent"), "/data/test/Fig.dsf#A");
        CHECK_STR(str_member(node, "parent_as_written"), "/DATA/Test/fig.DSF#A");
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
    tc_close(&t);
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
    int rc = ingest_upload(c, &limits, path, (const unsigned char *)bytes, size, &answer, &status,
                           &err);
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
    struct tmp_cache t;
    if (tc_open(&t) != 0)
        return;
    char path[512];
    snprintf(path, sizeof path, "/realdata/%s", relative);
    long long file_id = ingest_real(t.cache, relative, path);
    size_t count = 0;
    char *figure = file_id >= 0 ? figure_of(t.cache, file_id, &count) : NULL;
    json_t *answer = figure != NULL ? figure_query(t.cache, path, figure, NULL) : NULL;
    if (answer != NULL) {
        /* every node of these files hangs under the figure */
        CHECK_INT(node_count(answer), count);
        CHECK_INT(index_of(answer, figure), 0);
        size_t i;
        json_t *entry;
        size_t checked = 0;
        json_array_foreach(json_object_get(answer, "nodes"), i, entry)
        {
            const char *id = str_member(entry, "id");
            struct dson_node n;
            struct err err;
            err_init(&err);
            if (cache_load_node(t.cache, file_id, id, &n, &err) != 0) {
                CHECK_MSG(0, "cannot load %s: %s", id, err.detail);
                err_free(&err);
                continue;
            }
            double want_pos[3];
            for (int axis = 0; axis < 3; axis++)
                want_pos[axis] = dson_channel_base(&n.channels[dson_slot(DSON_CENTER_POINT, axis)],
                                                   DSON_CENTER_POINT);
            check_array_at(__FILE__, __LINE__, answer, id, "position", want_pos, 3, 1e-9);
            const double q[4] = {0, 0, 0, 1};
            check_array_at(__FILE__, __LINE__, answer, id, "rotation", q, 4, 1e-9);
            const double s[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
            check_array_at(__FILE__, __LINE__, answer, id, "scale", s, 9, 1e-9);
            char *uri = uri_for_node(path, id);
            CHECK_STR(str_member(entry, "uri"), uri);
            free(uri);
            CHECK_STR(str_member(entry, "type"), n.type);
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
            json_t *fig = node_of(answer, figure);
            for (int axis = 0; axis < 3; axis++) {
                const char *axis_name = axis == 0 ? "x" : axis == 1 ? "y" : "z";
                CHECK_NEAR(json_number_value(json_object_get(json_object_get(cp, axis_name), "base")),
                           json_number_value(json_array_get(json_object_get(fig, "position"), (size_t)axis)),
                           1e-9);
            }
        }
        json_decref(node);
        free(uri);
        err_free(&err);
    }
    json_decref(answer);
    free(figure);
    tc_close(&t);
}

#define GODOT "danielbui78__DazToGodot/Test/"
#define ROBLOX "daz3d__DazToRoblox/"

TEST(realdata_g8f_arms_at_rest) { realdata_at_rest(GODOT "G8F geograft arms - no cap.duf"); }
TEST(realdata_g8m_arms_at_rest) { realdata_at_rest(GODOT "G8M geograft arms - no cap.duf"); }
TEST(realdata_g9_arms_no_cap_at_rest) { realdata_at_rest(GODOT "G9 geograft arms - no cap.duf"); }
TEST(realdata_g9_arms_at_rest) { realdata_at_rest(GODOT "G9 geograft arms.duf"); }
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
TEST(realdata_eyebrows_at_rest) { realdata_at_rest(ROBLOX "PluginData/game_engine_eyebrows.duf"); }
TEST(realdata_internal_mouth_geograft_at_rest)
{
    realdata_at_rest(ROBLOX "InternalAssets/game_engine_mouth_geograft.duf");
}

TEST(realdata_gzip_and_plain_mouth_agree)
{
    /* Two caches, one content path: the gzip and the plain copy of the same
     * figure (their node_library entries are identical) must answer alike. */
    struct tmp_cache gz, plain;
    if (tc_open(&gz) != 0)
        return;
    if (tc_open(&plain) != 0) {
        tc_close(&gz);
        return;
    }
    const char *path = "/realdata/game_engine_mouth_geograft.duf";
    long long id_gz = ingest_real(gz.cache, ROBLOX "PluginData/game_engine_mouth_geograft.duf", path);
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
        json_t *channels = J("{'name://@selection/head:?rotation/y/value':20,'#neck1?rotation/x':-15,"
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
                const char *id = str_member(entry, "id");
                const char *parent = str_member(entry, "parent");
                json_t *r = node_of(rest, id);
                double d_rest = 0, d_posed = 0, shift = 0;
                for (size_t k = 0; k < 3; k++) {
                    double p = json_number_value(json_array_get(json_object_get(entry, "position"), k));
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
                    if (strcmp(str_member(cand, "uri"), parent) == 0)
                        pe = cand;
                }
                json_array_foreach(json_object_get(rest, "nodes"), j, cand)
                {
                    if (strcmp(str_member(cand, "uri"), parent) == 0)
                        pr = cand;
                }
                if (pe == NULL || pr == NULL) {
                    CHECK_MSG(0, "parent %s of %s not in the answer", parent, id);
                    continue;
                }
                for (size_t k = 0; k < 3; k++) {
                    double a_ = json_number_value(json_array_get(json_object_get(entry, "position"), k)) -
                                json_number_value(json_array_get(json_object_get(pe, "position"), k));
                    double b_ = json_number_value(json_array_get(json_object_get(r, "position"), k)) -
                                json_number_value(json_array_get(json_object_get(pr, "position"), k));
                    d_posed += a_ * a_;
                    d_rest += b_ * b_;
                }
                CHECK_MSG(fabs(sqrt(d_posed) - sqrt(d_rest)) <= 1e-9,
                          "%s: distance to its parent %.12g posed, %.12g at rest", id, sqrt(d_posed),
                          sqrt(d_rest));
            }
            CHECK_MSG(moved == node_count(a1), "%zu of %zu joints moved (the root translation moves all)",
                      moved, node_count(a1));
        }
        json_decref(rest);
        json_decref(a1);
        json_decref(a2);
        json_decref(channels);
    }
    free(fig1);
    free(fig2);
    tc_close(&gz);
    tc_close(&plain);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "query");
}
