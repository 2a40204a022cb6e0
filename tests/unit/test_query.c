/*
 * test_query: transforms of a query through the core API (cache, ingest,
 * query), on a temporary SQLite file per test (tests/unit/fixture.h): the
 * worked example, centers, scale inheritance, orientation, the matrix
 * layout, and clamping.
 *
 * Expected numbers come from the worked example of dson-spec §3.4 and from
 * hand-derived transforms (R_z(90) maps X to Y; "ABC" applies A first; Sl = O
 * diag(s g) O^T; non-inheriting: P.G_scale inverse(P.Sl) Sl; G_pos = P.G_mat
 * (c - P.c + t)). The documents shared with the other test_query_* files are
 * in query_docs.h.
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

/* ---- the worked example ------------------------------------------------- */

TEST(worked_example)
{
    struct fixture t;
    if (fixture_open_at(&t, "sub/cache.db") != 0)
        return;
    enum cache_store_status status = CACHE_UNCHANGED;
    fixture_ingest_ok_at(__FILE__, __LINE__, t.cache, FIG_PATH, FIG_DOC, &status);
    CHECK_INT(status, CACHE_CREATED);
    json_t *a = QUERY_OK(t.cache, FIG_REQUEST);
    if (a != NULL) {
        CHECK_INT(fixture_node_count(a), 3);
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
        CHECK(fixture_index(a, "F") < fixture_index(a, "A"));
        CHECK(fixture_index(a, "A") < fixture_index(a, "B"));
        const json_t *na = fixture_entry(a, "A");
        if (na != NULL) {
            CHECK_STR(fixture_text(na, "uri"), "/data/test/Fig.dsf#A");
            CHECK_STR(fixture_text(na, "name"), "boneA");
            CHECK_STR(fixture_text(na, "type"), "bone");
            CHECK_STR(fixture_text(na, "parent"), "/data/test/Fig.dsf#F");
        }
        const json_t *nf = fixture_entry(a, "F");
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
    fixture_close(&t);
}

TEST(requested_center_point_and_translation)
{
    struct fixture t;
    if (fixture_open_at(&t, "sub/cache.db") != 0)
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
    fixture_close(&t);
}

TEST(inherits_scale_present_vs_absent)
{
    struct fixture t;
    if (fixture_open_at(&t, "sub/cache.db") != 0)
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
    json_t *a =
        QUERY_OK(t.cache, "{'figure':'/data/test/Absent.dsf#F','channels':{'A?rotation/z':90}}");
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
    fixture_close(&t);
}

TEST(explicit_false_cancels_parent_scale)
{
    struct fixture t;
    if (fixture_open_at(&t, "sub/cache.db") != 0)
        return;
    const char *doc =
        HEAD "'node_library':["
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
    fixture_close(&t);
}

TEST(non_bone_default_inherits)
{
    struct fixture t;
    if (fixture_open_at(&t, "sub/cache.db") != 0)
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
    json_t *a =
        QUERY_OK(t.cache, "{'figure':'/data/test/Fig.dsf#F','channels':{'A?rotation/z':90}}");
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
    fixture_close(&t);
}

TEST(orientation_frame)
{
    struct fixture t;
    if (fixture_open_at(&t, "sub/cache.db") != 0)
        return;
    const char *doc = HEAD "'node_library':["
                           "{'id':'R','type':'figure'},"
                           "{'id':'O','type':'bone','parent':'#R',"
                           " 'orientation':[{'id':'z','value':90}]},"
                           "{'id':'K','parent':'#O','center_point':[{'id':'x','value':10}]}]}";
    INGEST_OK(t.cache, "/data/test/Orient.dsf", doc);
    json_t *a =
        QUERY_OK(t.cache, "{'figure':'/data/test/Orient.dsf#R','channels':{'O?rotation/x':30}}");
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
    fixture_close(&t);
}

TEST(non_uniform_scale_on_oriented_parent)
{
    struct fixture t;
    if (fixture_open_at(&t, "sub/cache.db") != 0)
        return;
    /* P: orientation z 90 turns its local X (scaled by 2) onto world Y. */
    const char *doc =
        HEAD "'node_library':["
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
    fixture_close(&t);
}

TEST(matrix_layout_with_sheared_scale)
{
    /* P: orientation z 45 and scale x 2 give Sl = [1.5 .5 0; .5 1.5 0; 0 0 1];
     * C (inherits) adds scale y 3: G_scale = [1.5 1.5 0; .5 4.5 0; 0 0 1], which
     * is not symmetric, so it shows whether "scale" is column-major. C's
     * rotation z 90 gives matrix = R_z(90) G_scale (not G_scale R_z(90)). */
    struct fixture t;
    if (fixture_open_at(&t, "sub/cache.db") != 0)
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
        fixture_check_array_at(__FILE__, __LINE__, a, "P", "scale", p_scale, 9, 1e-12);
        const double c_scale[9] = {1.5, 0.5, 0, 1.5, 4.5, 0, 0, 0, 1};
        fixture_check_array_at(__FILE__, __LINE__, a, "C", "scale", c_scale, 9, 1e-12);
        const double c_matrix[16] = {1.5, 0.5, 0, 0, 1.5, 4.5, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
        CHECK_MATRIX(a, "C", c_matrix, 1e-12);
        CHECK_POS(a, "D", 1.5, 4.5, 0, 1e-12);
    }
    json_decref(a);
    a = QUERY_OK(t.cache, "{'figure':'/data/test/Shear.dsf#R','channels':{'C?rotation/z':90}}");
    if (a != NULL) {
        const double c_scale[9] = {1.5, 0.5, 0, 1.5, 4.5, 0, 0, 0, 1};
        fixture_check_array_at(__FILE__, __LINE__, a, "C", "scale", c_scale, 9, 1e-12);
        const double c_matrix[16] = {-0.5, 1.5, 0, 0, -4.5, 1.5, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
        CHECK_MATRIX(a, "C", c_matrix, 1e-12);
        CHECK_POS(a, "D", -4.5, 1.5, 0, 1e-12);
        CHECK_QUAT(a, "C", 0, 0, R2, R2, 1e-15);
    }
    json_decref(a);
    /* the quaternion keeps w >= 0: z = 270 is z = -90 */
    json_t *a1 =
        QUERY_OK(t.cache, "{'figure':'/data/test/Shear.dsf#R','channels':{'C?rotation/z':270}}");
    if (a1 != NULL)
        CHECK_QUAT(a1, "C", 0, 0, -R2, R2, 1e-12);
    json_decref(a1);
    fixture_close(&t);
}

/* ---- clamping ----------------------------------------------------------- */

#define CLAMP_DOC                                                                                  \
    HEAD "'node_library':["                                                                        \
         "{'id':'R','type':'figure'},"                                                             \
         "{'id':'Jx','type':'bone','parent':'#R','rotation':[{'id':'x','value':0,"                 \
         "  'min':-45,'max':45,'clamped':true}]},"                                                 \
         "{'id':'Jm','type':'bone','parent':'#R','rotation':[{'id':'x','value':0,"                 \
         "  'min':-45,'max':45,'clamped':true}]},"                                                 \
         "{'id':'Jy','type':'bone','parent':'#R','rotation':[{'id':'y','value':80,"                \
         "  'min':-10,'max':10,'clamped':true}]},"                                                 \
         "{'id':'Jz','type':'bone','parent':'#R','rotation':[{'id':'z','value':0,"                 \
         "  'min':-5,'max':5,'clamped':false}]},"                                                  \
         "{'id':'Jn','type':'bone','parent':'#R','rotation':[{'id':'x','value':0,"                 \
         "  'min':-10,'clamped':true}]},"                                                          \
         "{'id':'Jw','type':'bone','parent':'#R','rotation':[{'id':'x','value':0,"                 \
         "  'min':-45,'max':45,'clamped':true}]}]}"

/* Does the "clamped" list mention `key`? Entries may be strings or objects with "key". */
static bool clamped_lists(json_t *answer, const char *key)
{
    size_t i;
    json_t *entry;
    json_array_foreach(json_object_get(answer, "clamped"), i, entry)
    {
        const char *k =
            json_is_string(entry) ? json_string_value(entry) : fixture_text(entry, "key");
        if (k != NULL && strcmp(k, key) == 0)
            return true;
    }
    return false;
}

TEST(clamping)
{
    struct fixture t;
    if (fixture_open_at(&t, "sub/cache.db") != 0)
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
        if (json_is_object(first) && strcmp(fixture_text(first, "key"), "Jx?rotation/x") == 0) {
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
    fixture_close(&t);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "query");
}
