/*
 * test_xform: the transform maths against hand-computed values.
 *
 * Every expected number below was derived on paper from the transform
 * contract (R_x, R_y, R_z right-handed; "ABC" applies A first, R = R_C R_B R_A;
 * orientation always XYZ; Rl = O R O^T; Sl = O diag(s g) O^T; G_pos =
 * P.G_pos + P.G_rot P.G_scale (c - P.c + t)) and is written as a literal or
 * as an exact closed form (sqrt(2)/4 ...). Nothing here calls a second
 * implementation of the same formulas; the only matrix maths in this file is
 * the textbook quaternion-to-matrix formula used to check the round trip.
 *
 * Notation in the comments: c = cos, s = sin, r = sqrt(2)/2.
 * R_x(90) = [1 0 0; 0 0 -1; 0 1 0], R_y(90) = [0 0 1; 0 1 0; -1 0 0],
 * R_z(90) = [0 -1 0; 1 0 0; 0 0 1].
 */
#include "harness.h"
#include "xform.h"

#include <math.h>
#include <stdbool.h>
#include <string.h>

#define EPS 1e-9

#define SQ2 sqrt(2.0)
#define SQ3 sqrt(3.0)
#define SQ6 sqrt(6.0)

/* ---- helpers ----------------------------------------------------------- */

static void check_vec_at(const char *file, int line, const char *what, const double *got,
                         const double *want, int n, double eps)
{
    for (int i = 0; i < n; i++) {
        if (!(fabs(got[i] - want[i]) <= eps))
            harness_fail(file, line, "%s[%d] == %.17g, expected %.17g (eps %g)", what, i, got[i],
                         want[i], eps);
    }
}

#define CHECK_MAT3(got, want, eps) check_vec_at(__FILE__, __LINE__, #got, (got), (want), 9, (eps))
#define CHECK_VEC3(got, want, eps) check_vec_at(__FILE__, __LINE__, #got, (got), (want), 3, (eps))
#define CHECK_VEC4(got, want, eps) check_vec_at(__FILE__, __LINE__, #got, (got), (want), 4, (eps))
#define CHECK_MAT4(got, want, eps) check_vec_at(__FILE__, __LINE__, #got, (got), (want), 16, (eps))

static const double IDENTITY[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};

/* A node at rest: scale 1, general_scale 1, order XYZ, inherits scale. */
static struct xform_input node_at(long parent, double x, double y, double z)
{
    struct xform_input n;
    memset(&n, 0, sizeof n);
    n.center[0] = x;
    n.center[1] = y;
    n.center[2] = z;
    n.scale[0] = n.scale[1] = n.scale[2] = 1.0;
    n.general_scale = 1.0;
    n.order = XFORM_XYZ;
    n.parent = parent;
    n.inherits_scale = true;
    return n;
}

static bool all_finite(const struct xform_output *o)
{
    for (int i = 0; i < 9; i++)
        if (!isfinite(o->rotation[i]) || !isfinite(o->scale[i]) || !isfinite(o->local_scale[i]))
            return false;
    for (int i = 0; i < 3; i++)
        if (!isfinite(o->position[i]))
            return false;
    for (int i = 0; i < 16; i++)
        if (!isfinite(o->matrix[i]))
            return false;
    for (int i = 0; i < 4; i++)
        if (!isfinite(o->quaternion[i]))
            return false;
    return true;
}

static void euler_xyz(enum xform_order order, double x, double y, double z, double out[9])
{
    double d[3] = {x, y, z};
    xform_euler(order, d, out);
}

/* ---- rotation orders at 90/90/90 (exact) ------------------------------- */

/*
 * XYZ: R_z R_y R_x. R_y R_x = [0 1 0; 0 0 -1; -1 0 0]; R_z * that =
 * [0 0 1; 0 1 0; -1 0 0].
 */
TEST(euler_xyz_90)
{
    double m[9], want[9] = {0, 0, 1, 0, 1, 0, -1, 0, 0};
    euler_xyz(XFORM_XYZ, 90, 90, 90, m);
    CHECK_MAT3(m, want, 0.0);
}

/* XZY: R_y R_z R_x. R_z R_x = [0 0 1; 1 0 0; 0 1 0]; R_y * that = [0 1 0; 1 0 0; 0 0 -1]. */
TEST(euler_xzy_90)
{
    double m[9], want[9] = {0, 1, 0, 1, 0, 0, 0, 0, -1};
    euler_xyz(XFORM_XZY, 90, 90, 90, m);
    CHECK_MAT3(m, want, 0.0);
}

/* YXZ: R_z R_x R_y. R_x R_y = [0 0 1; 1 0 0; 0 1 0]; R_z * that = [-1 0 0; 0 0 1; 0 1 0]. */
TEST(euler_yxz_90)
{
    double m[9], want[9] = {-1, 0, 0, 0, 0, 1, 0, 1, 0};
    euler_xyz(XFORM_YXZ, 90, 90, 90, m);
    CHECK_MAT3(m, want, 0.0);
}

/* YZX: R_x R_z R_y. R_z R_y = [0 -1 0; 0 0 1; -1 0 0]; R_x * that = [0 -1 0; 1 0 0; 0 0 1]. */
TEST(euler_yzx_90)
{
    double m[9], want[9] = {0, -1, 0, 1, 0, 0, 0, 0, 1};
    euler_xyz(XFORM_YZX, 90, 90, 90, m);
    CHECK_MAT3(m, want, 0.0);
}

/* ZXY: R_y R_x R_z. R_x R_z = [0 -1 0; 0 0 -1; 1 0 0]; R_y * that = [1 0 0; 0 0 -1; 0 1 0]. */
TEST(euler_zxy_90)
{
    double m[9], want[9] = {1, 0, 0, 0, 0, -1, 0, 1, 0};
    euler_xyz(XFORM_ZXY, 90, 90, 90, m);
    CHECK_MAT3(m, want, 0.0);
}

/* ZYX: R_x R_y R_z. R_y R_z = [0 0 1; 1 0 0; 0 1 0]; R_x * that = [0 0 1; 0 -1 0; 1 0 0]. */
TEST(euler_zyx_90)
{
    double m[9], want[9] = {0, 0, 1, 0, -1, 0, 1, 0, 0};
    euler_xyz(XFORM_ZYX, 90, 90, 90, m);
    CHECK_MAT3(m, want, 0.0);
}

/* Single-axis rotations are right-handed: R_z(90) maps +X to +Y, etc. */
TEST(euler_single_axis_right_handed)
{
    double m[9], v[3], got[3];
    double rx[9] = {1, 0, 0, 0, 0, -1, 0, 1, 0};
    double ry[9] = {0, 0, 1, 0, 1, 0, -1, 0, 0};
    double rz[9] = {0, -1, 0, 1, 0, 0, 0, 0, 1};
    for (int o = XFORM_XYZ; o <= XFORM_ZYX; o++) {
        /* with one non-zero angle the order must not matter */
        euler_xyz((enum xform_order)o, 90, 0, 0, m);
        CHECK_MAT3(m, rx, 0.0);
        euler_xyz((enum xform_order)o, 0, 90, 0, m);
        CHECK_MAT3(m, ry, 0.0);
        euler_xyz((enum xform_order)o, 0, 0, 90, m);
        CHECK_MAT3(m, rz, 0.0);
        euler_xyz((enum xform_order)o, 0, 0, 0, m);
        CHECK_MAT3(m, IDENTITY, 0.0);
    }
    /* R_z(90) +X -> +Y; R_x(90) +Y -> +Z; R_y(90) +Z -> +X */
    euler_xyz(XFORM_XYZ, 0, 0, 90, m);
    v[0] = 1, v[1] = 0, v[2] = 0;
    xform_mat3_apply(m, v, got);
    CHECK_VEC3(got, ((double[3]){0, 1, 0}), 0.0);
    euler_xyz(XFORM_XYZ, 90, 0, 0, m);
    v[0] = 0, v[1] = 1, v[2] = 0;
    xform_mat3_apply(m, v, got);
    CHECK_VEC3(got, ((double[3]){0, 0, 1}), 0.0);
    euler_xyz(XFORM_XYZ, 0, 90, 0, m);
    v[0] = 0, v[1] = 0, v[2] = 1;
    xform_mat3_apply(m, v, got);
    CHECK_VEC3(got, ((double[3]){1, 0, 0}), 0.0);
    /* R_x(30): (0,1,0) -> (0, cos30, sin30) */
    euler_xyz(XFORM_XYZ, 30, 0, 0, m);
    v[0] = 0, v[1] = 1, v[2] = 0;
    xform_mat3_apply(m, v, got);
    CHECK_VEC3(got, ((double[3]){0, SQ3 / 2, 0.5}), EPS);
}

/* ---- rotation orders at x=30, y=45, z=60 -------------------------------- */
/* cx = sqrt3/2, sx = 1/2, cy = sy = sqrt2/2, cz = 1/2, sz = sqrt3/2. */

/*
 * XYZ = R_z R_y R_x =
 * [cz cy, cz sy sx - sz cx, cz sy cx + sz sx;
 *  sz cy, sz sy sx + cz cx, sz sy cx - cz sx;
 *  -sy,   cy sx,            cy cx]
 */
TEST(euler_xyz_30_45_60)
{
    double m[9];
    double want[9] = {SQ2 / 4,  SQ2 / 8 - 0.75,    SQ6 / 8 + SQ3 / 4,
                      SQ6 / 4,  SQ6 / 8 + SQ3 / 4, 3 * SQ2 / 8 - 0.25,
                      -SQ2 / 2, SQ2 / 4,           SQ6 / 4};
    euler_xyz(XFORM_XYZ, 30, 45, 60, m);
    CHECK_MAT3(m, want, EPS);
}

/*
 * XZY = R_y R_z R_x =
 * [cy cz, -cy sz cx + sy sx, cy sz sx + sy cx;
 *  sz,    cz cx,             -cz sx;
 *  -sy cz, sy sz cx + cy sx, -sy sz sx + cy cx]
 */
TEST(euler_xzy_30_45_60)
{
    double m[9];
    double want[9] = {SQ2 / 4, -SQ2 / 8, 3 * SQ6 / 8, SQ3 / 2, SQ3 / 4,
                      -0.25,   -SQ2 / 4, 5 * SQ2 / 8, SQ6 / 8};
    euler_xyz(XFORM_XZY, 30, 45, 60, m);
    CHECK_MAT3(m, want, EPS);
}

/*
 * YXZ = R_z R_x R_y =
 * [cz cy - sz sx sy, -sz cx, cz sy + sz sx cy;
 *  sz cy + cz sx sy, cz cx,  sz sy - cz sx cy;
 *  -cx sy,           sx,     cx cy]
 */
TEST(euler_yxz_30_45_60)
{
    double m[9];
    double want[9] = {SQ2 / 4 - SQ6 / 8, -0.75,   SQ2 / 4 + SQ6 / 8,
                      SQ6 / 4 + SQ2 / 8, SQ3 / 4, SQ6 / 4 - SQ2 / 8,
                      -SQ6 / 4,          0.5,     SQ6 / 4};
    euler_xyz(XFORM_YXZ, 30, 45, 60, m);
    CHECK_MAT3(m, want, EPS);
}

/*
 * YZX = R_x R_z R_y =
 * [cz cy,               -sz,   cz sy;
 *  cx sz cy + sx sy,    cx cz, cx sz sy - sx cy;
 *  sx sz cy - cx sy,    sx cz, sx sz sy + cx cy]
 */
TEST(euler_yzx_30_45_60)
{
    double m[9];
    double want[9] = {SQ2 / 4, -SQ3 / 2, SQ2 / 4, 5 * SQ2 / 8, SQ3 / 4,
                      SQ2 / 8, -SQ6 / 8, 0.25,    3 * SQ6 / 8};
    euler_xyz(XFORM_YZX, 30, 45, 60, m);
    CHECK_MAT3(m, want, EPS);
}

/*
 * ZXY = R_y R_x R_z =
 * [cy cz + sy sx sz,  -cy sz + sy sx cz, sy cx;
 *  cx sz,             cx cz,             -sx;
 *  -sy cz + cy sx sz, sy sz + cy sx cz,  cy cx]
 */
TEST(euler_zxy_30_45_60)
{
    double m[9];
    double want[9] = {SQ2 / 4 + SQ6 / 8,  -SQ6 / 4 + SQ2 / 8, SQ6 / 4, 0.75, SQ3 / 4, -0.5,
                      -SQ2 / 4 + SQ6 / 8, SQ6 / 4 + SQ2 / 8,  SQ6 / 4};
    euler_xyz(XFORM_ZXY, 30, 45, 60, m);
    CHECK_MAT3(m, want, EPS);
}

/*
 * ZYX = R_x R_y R_z =
 * [cy cz,                -cy sz,               sy;
 *  cx sz + sx sy cz,     cx cz - sx sy sz,     -sx cy;
 *  sx sz - cx sy cz,     sx cz + cx sy sz,     cx cy]
 */
TEST(euler_zyx_30_45_60)
{
    double m[9];
    double want[9] = {SQ2 / 4,           -SQ6 / 4,           SQ2 / 2,
                      0.75 + SQ2 / 8,    SQ3 / 4 - SQ6 / 8,  -SQ2 / 4,
                      SQ3 / 4 - SQ6 / 8, 0.25 + 3 * SQ2 / 8, SQ6 / 4};
    euler_xyz(XFORM_ZYX, 30, 45, 60, m);
    CHECK_MAT3(m, want, EPS);
}

/* The six orders give six different matrices (90/90/90 and 30/45/60). */
TEST(euler_order_matters)
{
    double m[6][9];
    for (int o = 0; o < 6; o++)
        euler_xyz((enum xform_order)o, 90, 90, 90, m[o]);
    for (int a = 0; a < 6; a++)
        for (int b = a + 1; b < 6; b++) {
            double diff = 0;
            for (int i = 0; i < 9; i++)
                diff += fabs(m[a][i] - m[b][i]);
            CHECK_MSG(diff > 1.0, "orders %s and %s give the same 90/90/90 matrix",
                      xform_order_name((enum xform_order)a), xform_order_name((enum xform_order)b));
        }
    for (int o = 0; o < 6; o++)
        euler_xyz((enum xform_order)o, 30, 45, 60, m[o]);
    for (int a = 0; a < 6; a++)
        for (int b = a + 1; b < 6; b++) {
            double diff = 0;
            for (int i = 0; i < 9; i++)
                diff += fabs(m[a][i] - m[b][i]);
            CHECK_MSG(diff > 0.1, "orders %s and %s give the same 30/45/60 matrix",
                      xform_order_name((enum xform_order)a), xform_order_name((enum xform_order)b));
        }
}

/*
 * Application order with a vector. "XYZ" with x = 90, z = 90 on (0,1,0):
 * X first: R_x(90)(0,1,0) = (0,0,1); then Z: R_z(90)(0,0,1) = (0,0,1).
 * (Z first would give R_z(90)(0,1,0) = (-1,0,0), then R_x: (-1,0,0).)
 * "ZYX" with the same angles applies Z first: (-1,0,0).
 * "XZY" with x = 90, y = 90 on (0,0,1): X first: (0,-1,0); Y: (0,-1,0).
 * "YXZ": Y first: (1,0,0); X: (1,0,0).
 */
TEST(euler_application_order_vector)
{
    double m[9], got[3];
    const double ey[3] = {0, 1, 0}, ez[3] = {0, 0, 1};
    euler_xyz(XFORM_XYZ, 90, 0, 90, m);
    xform_mat3_apply(m, ey, got);
    CHECK_VEC3(got, ((double[3]){0, 0, 1}), 0.0);
    euler_xyz(XFORM_ZYX, 90, 0, 90, m);
    xform_mat3_apply(m, ey, got);
    CHECK_VEC3(got, ((double[3]){-1, 0, 0}), 0.0);
    euler_xyz(XFORM_XZY, 90, 90, 0, m);
    xform_mat3_apply(m, ez, got);
    CHECK_VEC3(got, ((double[3]){0, -1, 0}), 0.0);
    euler_xyz(XFORM_YXZ, 90, 90, 0, m);
    xform_mat3_apply(m, ez, got);
    CHECK_VEC3(got, ((double[3]){1, 0, 0}), 0.0);
    /* "YZX" with y = 90, z = 90 on (1,0,0): Y first: (0,0,-1); Z leaves it. */
    euler_xyz(XFORM_YZX, 0, 90, 90, m);
    xform_mat3_apply(m, (double[3]){1, 0, 0}, got);
    CHECK_VEC3(got, ((double[3]){0, 0, -1}), 0.0);
    /* "ZXY" with y = 90, z = 90 on (1,0,0): Z first: (0,1,0); Y leaves it. */
    euler_xyz(XFORM_ZXY, 0, 90, 90, m);
    xform_mat3_apply(m, (double[3]){1, 0, 0}, got);
    CHECK_VEC3(got, ((double[3]){0, 1, 0}), 0.0);
}

/* ---- order names ------------------------------------------------------- */

TEST(order_parse_and_name)
{
    static const char *names[6] = {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"};
    static const enum xform_order values[6] = {XFORM_XYZ, XFORM_XZY, XFORM_YXZ,
                                               XFORM_YZX, XFORM_ZXY, XFORM_ZYX};
    for (int i = 0; i < 6; i++) {
        enum xform_order o = XFORM_XYZ;
        if (values[i] == XFORM_XYZ)
            o = XFORM_ZYX;
        CHECK_INT(xform_order_parse(names[i], &o), 0);
        CHECK_INT(o, values[i]);
        CHECK_STR(xform_order_name(values[i]), names[i]);
        /* round trip name -> parse -> name */
        enum xform_order back;
        CHECK_INT(xform_order_parse(xform_order_name(values[i]), &back), 0);
        CHECK_INT(back, values[i]);
    }
}

TEST(order_parse_rejects_unknown)
{
    static const char *bad[] = {"xyz",  "XY",  "XYZW", "XXY", "",  "Xyz", "XYZ ",
                                " XYZ", "ABC", "XYY",  "ZZZ", "X", "YZXX"};
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        enum xform_order o = XFORM_YZX;
        CHECK_MSG(xform_order_parse(bad[i], &o) == -1, "xform_order_parse(\"%s\") accepted",
                  bad[i]);
    }
}

/* ---- sincos ------------------------------------------------------------ */

TEST(sincos_exact_at_multiples_of_90)
{
    static const struct {
        double deg, s, c;
    } cases[] = {
        {0, 0, 1},   {90, 1, 0},   {180, 0, -1},  {270, -1, 0}, {-90, -1, 0},  {360, 0, 1},
        {450, 1, 0}, {-720, 0, 1}, {-180, 0, -1}, {-270, 1, 0}, {540, 0, -1},  {630, -1, 0},
        {720, 0, 1}, {-360, 0, 1}, {900, 0, -1},  {3600, 0, 1}, {-450, -1, 0}, {36090, 1, 0},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        double s = 99, c = 99;
        xform_sincos_degrees(cases[i].deg, &s, &c);
        CHECK_MSG(s == cases[i].s && c == cases[i].c,
                  "sincos(%g) = (%.17g, %.17g), expected exactly (%g, %g)", cases[i].deg, s, c,
                  cases[i].s, cases[i].c);
    }
}

TEST(sincos_close_elsewhere)
{
    static const struct {
        double deg, s, c;
    } cases[] = {
        {30, 0.5, 0.86602540378443864676},
        {45, 0.70710678118654752440, 0.70710678118654752440},
        {60, 0.86602540378443864676, 0.5},
        {120, 0.86602540378443864676, -0.5},
        {-30, -0.5, 0.86602540378443864676},
        {135, 0.70710678118654752440, -0.70710678118654752440},
        {210, -0.5, -0.86602540378443864676},
        {390, 0.5, 0.86602540378443864676},
        {-315, 0.70710678118654752440, 0.70710678118654752440},
        {1, 0.017452406437283512819, 0.99984769515639123916},
        {89.999, 0.99999999984769129, 1.7453292519057202e-05},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        double s = 99, c = 99;
        xform_sincos_degrees(cases[i].deg, &s, &c);
        CHECK_MSG(fabs(s - cases[i].s) <= EPS && fabs(c - cases[i].c) <= EPS,
                  "sincos(%g) = (%.17g, %.17g), expected (%.17g, %.17g)", cases[i].deg, s, c,
                  cases[i].s, cases[i].c);
    }
}

/* ---- 3x3 helpers ------------------------------------------------------- */

TEST(mat3_mul_transpose_apply)
{
    const double a[9] = {1, 2, 3, 4, 5, 6, 7, 8, 9};
    const double b[9] = {0, 1, 0, 0, 0, 1, 1, 0, 0};
    double out[9], v[3];
    /* a*b: column j of b picks a column of a: b col0 = e2, col1 = e0, col2 = e1 */
    xform_mat3_mul(a, b, out);
    CHECK_MAT3(out, ((double[9]){3, 1, 2, 6, 4, 5, 9, 7, 8}), 0.0);
    /* b*a: row i of b picks a row of a: rows 1, 2, 0 */
    xform_mat3_mul(b, a, out);
    CHECK_MAT3(out, ((double[9]){4, 5, 6, 7, 8, 9, 1, 2, 3}), 0.0);
    xform_mat3_transpose(a, out);
    CHECK_MAT3(out, ((double[9]){1, 4, 7, 2, 5, 8, 3, 6, 9}), 0.0);
    xform_mat3_apply(a, (double[3]){1, -1, 2}, v);
    CHECK_VEC3(v, ((double[3]){5, 11, 17}), 0.0);
}

/* ---- inverse ----------------------------------------------------------- */

/*
 * [1 2 3; 0 1 4; 5 6 0] has det 1 and inverse [-24 18 5; 20 -15 -4; -5 4 1]
 * (checked by multiplying back by hand).
 */
TEST(mat3_inverse_known)
{
    const double a[9] = {1, 2, 3, 0, 1, 4, 5, 6, 0};
    double inv[9];
    CHECK_INT(xform_mat3_inverse(a, inv), 0);
    CHECK_MAT3(inv, ((double[9]){-24, 18, 5, 20, -15, -4, -5, 4, 1}), EPS);

    /* [2 1 0; 1 1 0; 0 0 4]: det 4, inverse [1 -1 0; -1 2 0; 0 0 1/4] */
    const double b[9] = {2, 1, 0, 1, 1, 0, 0, 0, 4};
    CHECK_INT(xform_mat3_inverse(b, inv), 0);
    CHECK_MAT3(inv, ((double[9]){1, -1, 0, -1, 2, 0, 0, 0, 0.25}), EPS);

    /* det 1e-9 (>= 1e-12): a real inverse, 1000 I */
    const double c[9] = {1e-3, 0, 0, 0, 1e-3, 0, 0, 0, 1e-3};
    CHECK_INT(xform_mat3_inverse(c, inv), 0);
    CHECK_MAT3(inv, ((double[9]){1000, 0, 0, 0, 1000, 0, 0, 0, 1000}), 1e-6);

    /* negative determinant: diag(-2, 1, 1) -> diag(-1/2, 1, 1) */
    const double d[9] = {-2, 0, 0, 0, 1, 0, 0, 0, 1};
    CHECK_INT(xform_mat3_inverse(d, inv), 0);
    CHECK_MAT3(inv, ((double[9]){-0.5, 0, 0, 0, 1, 0, 0, 0, 1}), EPS);
}

TEST(mat3_inverse_singular_is_identity)
{
    double inv[9];
    /* row 1 = 2 * row 0: det 0 */
    const double a[9] = {1, 2, 3, 2, 4, 6, 0, 0, 1};
    for (int i = 0; i < 9; i++)
        inv[i] = 7.0;
    CHECK_INT(xform_mat3_inverse(a, inv), -1);
    CHECK_MAT3(inv, IDENTITY, 0.0);

    /* all zero */
    const double z[9] = {0};
    for (int i = 0; i < 9; i++)
        inv[i] = -3.0;
    CHECK_INT(xform_mat3_inverse(z, inv), -1);
    CHECK_MAT3(inv, IDENTITY, 0.0);

    /* |det| = 1e-15 < 1e-12 */
    const double t[9] = {1e-5, 0, 0, 0, 1e-5, 0, 0, 0, 1e-5};
    for (int i = 0; i < 9; i++)
        inv[i] = 7.0;
    CHECK_INT(xform_mat3_inverse(t, inv), -1);
    CHECK_MAT3(inv, IDENTITY, 0.0);

    /* negative tiny det: diag(-1e-5, 1e-5, 1e-5) */
    const double n[9] = {-1e-5, 0, 0, 0, 1e-5, 0, 0, 0, 1e-5};
    CHECK_INT(xform_mat3_inverse(n, inv), -1);
    CHECK_MAT3(inv, IDENTITY, 0.0);
}

/* ---- orientation ------------------------------------------------------- */

/*
 * O = R_z(90), rotation x = 30: Rl = O R_x(30) O^T is a 30 degree turn about
 * O e_x = +Y, i.e. R_y(30) = [c 0 s; 0 1 0; -s 0 c] with c = sqrt3/2, s = 1/2.
 * (By hand: O R_x = [0 -c s; 1 0 0; 0 s c]; times O^T maps each row
 * (r0,r1,r2) to (-r1, r0, r2).) Root: G_pos = c + t.
 */
TEST(orientation_z90_rotation_x30)
{
    struct xform_input in = node_at(-1, 1, 2, 3);
    struct xform_output out;
    in.orientation[2] = 90;
    in.rotation[0] = 30;
    in.translation[0] = 0.5;
    in.translation[2] = -4;
    CHECK_INT(xform_evaluate(&in, &out, 1), 0);
    CHECK_MAT3(out.rotation, ((double[9]){SQ3 / 2, 0, 0.5, 0, 1, 0, -0.5, 0, SQ3 / 2}), EPS);
    CHECK_MAT3(out.scale, IDENTITY, EPS);
    CHECK_MAT3(out.local_scale, IDENTITY, EPS);
    CHECK_VEC3(out.position, ((double[3]){1.5, 2, -1}), EPS);
    /* quaternion of R_y(30): (0, sin15, 0, cos15) */
    CHECK_VEC4(out.quaternion, ((double[4]){0, (SQ6 - SQ2) / 4, 0, (SQ6 + SQ2) / 4}), EPS);
}

/*
 * Orientation (30, 0, 0), rotation y = 45: a 45 degree turn about
 * R_x(30) e_y = (0, a, b), a = sqrt3/2, b = 1/2. Rodrigues with r = cos45 = sin45:
 * R = r I + r [k]x + (1 - r) k k^T =
 * [r,        -r b,                r a;
 *  r b,      r + (1-r) 3/4,       (1-r) sqrt3/4;
 *  -r a,     (1-r) sqrt3/4,       r + (1-r)/4]
 * (also checked as R_x(30) R_y(45) R_x(-30) multiplied out by hand).
 */
TEST(orientation_x30_rotation_y45)
{
    struct xform_input in = node_at(-1, 0, 0, 0);
    struct xform_output out;
    in.orientation[0] = 30;
    in.rotation[1] = 45;
    CHECK_INT(xform_evaluate(&in, &out, 1), 0);
    double want[9] = {SQ2 / 2,  -SQ2 / 4,          SQ6 / 4,
                      SQ2 / 4,  0.75 + SQ2 / 8,    SQ3 / 4 - SQ6 / 8,
                      -SQ6 / 4, SQ3 / 4 - SQ6 / 8, 0.25 + 3 * SQ2 / 8};
    CHECK_MAT3(out.rotation, want, EPS);
}

/*
 * Orientation is read in XYZ order whatever rotation_order says.
 * Orientation (90, 90, 0): O = R_y(90) R_x(90) = [0 1 0; 0 0 -1; -1 0 0]
 * (read as ZYX it would be R_x R_y = [0 0 1; 1 0 0; 0 1 0]).
 * Rotation z = 30 (only z, so the node order does not change R): Rl is a 30
 * degree turn about O e_z = (0,-1,0), i.e. R_y(-30) = [c 0 -s; 0 1 0; s 0 c].
 * (Read as ZYX it would be about +X: R_x(30).)
 */
TEST(orientation_always_xyz)
{
    double want[9] = {SQ3 / 2, 0, -0.5, 0, 1, 0, 0.5, 0, SQ3 / 2};
    for (int o = 0; o < 6; o++) {
        struct xform_input in = node_at(-1, 0, 0, 0);
        struct xform_output out;
        in.order = (enum xform_order)o;
        in.orientation[0] = 90;
        in.orientation[1] = 90;
        in.rotation[2] = 30;
        CHECK_INT(xform_evaluate(&in, &out, 1), 0);
        CHECK_MAT3(out.rotation, want, EPS);
    }
}

/*
 * Orientation (90, 90, 0) again, with a non-uniform scale (2, 1, 1):
 * O e_x = column 0 of O = (0, 0, -1), so Sl = diag(1, 1, 2) whatever the
 * node's rotation order (read as ZYX, O e_x = (0,1,0) and Sl would be diag(1,2,1)).
 */
TEST(orientation_always_xyz_for_scale)
{
    for (int o = 0; o < 6; o++) {
        struct xform_input in = node_at(-1, 0, 0, 0);
        struct xform_output out;
        in.order = (enum xform_order)o;
        in.orientation[0] = 90;
        in.orientation[1] = 90;
        in.scale[0] = 2;
        CHECK_INT(xform_evaluate(&in, &out, 1), 0);
        CHECK_MAT3(out.local_scale, ((double[9]){1, 0, 0, 0, 1, 0, 0, 0, 2}), EPS);
        CHECK_MAT3(out.scale, ((double[9]){1, 0, 0, 0, 1, 0, 0, 0, 2}), EPS);
        CHECK_MAT3(out.rotation, IDENTITY, EPS);
    }
}

/* The node's rotation order is used in evaluation: 30/45/60 ZYX on a root. */
TEST(evaluate_uses_rotation_order)
{
    struct xform_input in[2];
    struct xform_output out[2];
    in[0] = node_at(-1, 0, 0, 0);
    in[0].order = XFORM_ZYX;
    in[0].rotation[0] = 30, in[0].rotation[1] = 45, in[0].rotation[2] = 60;
    in[1] = node_at(-1, 0, 0, 0);
    in[1].order = XFORM_YZX;
    in[1].rotation[0] = 90, in[1].rotation[1] = 90, in[1].rotation[2] = 90;
    CHECK_INT(xform_evaluate(in, out, 2), 0);
    double want0[9] = {SQ2 / 4,           -SQ6 / 4,           SQ2 / 2,
                       0.75 + SQ2 / 8,    SQ3 / 4 - SQ6 / 8,  -SQ2 / 4,
                       SQ3 / 4 - SQ6 / 8, 0.25 + 3 * SQ2 / 8, SQ6 / 4};
    CHECK_MAT3(out[0].rotation, want0, EPS);
    /* YZX at 90/90/90 is R_z(90) */
    CHECK_MAT3(out[1].rotation, ((double[9]){0, -1, 0, 1, 0, 0, 0, 0, 1}), EPS);
    CHECK_VEC4(out[1].quaternion, ((double[4]){0, 0, SQ2 / 2, SQ2 / 2}), EPS);
}

/* ---- inherits_scale ---------------------------------------------------- */

/*
 * P root, general_scale 2, at the origin. C1 (inherits) and C2 (does not)
 * at (0,10,0), general_scale 3:
 * C1: G_scale = 2I * 3I = 6I; C2: G_scale = 2I * (2I)^-1 * 3I = 3I.
 * Both: G_pos = 0 + I * 2I * (0,10,0) = (0,20,0).
 */
TEST(inherits_scale_true_vs_false)
{
    struct xform_input in[3];
    struct xform_output out[3];
    in[0] = node_at(-1, 0, 0, 0);
    in[0].general_scale = 2;
    in[1] = node_at(0, 0, 10, 0);
    in[1].general_scale = 3;
    in[2] = node_at(0, 0, 10, 0);
    in[2].general_scale = 3;
    in[2].inherits_scale = false;
    CHECK_INT(xform_evaluate(in, out, 3), 0);
    CHECK_MAT3(out[0].scale, ((double[9]){2, 0, 0, 0, 2, 0, 0, 0, 2}), EPS);
    CHECK_MAT3(out[0].local_scale, ((double[9]){2, 0, 0, 0, 2, 0, 0, 0, 2}), EPS);
    CHECK_MAT3(out[1].scale, ((double[9]){6, 0, 0, 0, 6, 0, 0, 0, 6}), EPS);
    CHECK_MAT3(out[2].scale, ((double[9]){3, 0, 0, 0, 3, 0, 0, 0, 3}), EPS);
    CHECK_MAT3(out[1].local_scale, ((double[9]){3, 0, 0, 0, 3, 0, 0, 0, 3}), EPS);
    CHECK_MAT3(out[2].local_scale, ((double[9]){3, 0, 0, 0, 3, 0, 0, 0, 3}), EPS);
    CHECK_VEC3(out[0].position, ((double[3]){0, 0, 0}), EPS);
    CHECK_VEC3(out[1].position, ((double[3]){0, 20, 0}), EPS);
    CHECK_VEC3(out[2].position, ((double[3]){0, 20, 0}), EPS);
    /* a root ignores inherits_scale */
    in[0].inherits_scale = false;
    CHECK_INT(xform_evaluate(in, out, 1), 0);
    CHECK_MAT3(out[0].scale, ((double[9]){2, 0, 0, 0, 2, 0, 0, 0, 2}), EPS);
}

/*
 * Grandparent scale still flows through a non-inheriting child:
 * G root gs 2 at 0; P (child of G, inherits) gs 3 at (0,10,0);
 * C (child of P, does not inherit) at (0,15,0); D (child of C, inherits) at (0,16,0).
 * G_scale: G 2I, P 6I, C 6I (3I)^-1 I = 2I, D 2I.
 * G_pos: G 0; P 0 + 2I (0,10,0) = (0,20,0); C (0,20,0) + 6I (0,5,0) = (0,50,0);
 * D (0,50,0) + 2I (0,1,0) = (0,52,0).
 */
TEST(inherits_scale_grandparent_flows)
{
    struct xform_input in[4];
    struct xform_output out[4];
    in[0] = node_at(-1, 0, 0, 0);
    in[0].general_scale = 2;
    in[1] = node_at(0, 0, 10, 0);
    in[1].general_scale = 3;
    in[2] = node_at(1, 0, 15, 0);
    in[2].inherits_scale = false;
    in[3] = node_at(2, 0, 16, 0);
    CHECK_INT(xform_evaluate(in, out, 4), 0);
    CHECK_MAT3(out[1].scale, ((double[9]){6, 0, 0, 0, 6, 0, 0, 0, 6}), EPS);
    CHECK_MAT3(out[2].scale, ((double[9]){2, 0, 0, 0, 2, 0, 0, 0, 2}), EPS);
    CHECK_MAT3(out[3].scale, ((double[9]){2, 0, 0, 0, 2, 0, 0, 0, 2}), EPS);
    CHECK_VEC3(out[1].position, ((double[3]){0, 20, 0}), EPS);
    CHECK_VEC3(out[2].position, ((double[3]){0, 50, 0}), EPS);
    CHECK_VEC3(out[3].position, ((double[3]){0, 52, 0}), EPS);
    /* the matrix of C: G_rot = I, G_scale = 2I, position (0,50,0) */
    CHECK_MAT4(out[2].matrix, ((double[16]){2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 2, 0, 0, 50, 0, 1}), EPS);
}

/*
 * Multiplication order of the scale chain with non-commuting matrices.
 * G root scale (3,1,1) at 0: G_scale = diag(3,1,1).
 * P child of G (inherits) at (1,0,0), orientation z = 45, scale (2,1,1):
 *   u = O e_x = (r, r, 0); Sl = I + u u^T = [3/2 1/2 0; 1/2 3/2 0; 0 0 1].
 *   P.G_scale = diag(3,1,1) Sl = [9/2 3/2 0; 1/2 3/2 0; 0 0 1]
 *   P.G_pos = 0 + diag(3,1,1) (1,0,0) = (3,0,0).
 * C1 child of P (inherits) at (2,0,0): G_scale = P.G_scale; G_pos = (3,0,0) +
 *   P.G_scale (1,0,0) = (3 + 9/2, 1/2, 0) = (7.5, 0.5, 0).
 * C2 child of P (does not inherit) at (2,0,0): G_scale = P.G_scale Sl^-1 = diag(3,1,1);
 *   same position.
 */
TEST(scale_chain_multiplication_order)
{
    struct xform_input in[4];
    struct xform_output out[4];
    in[0] = node_at(-1, 0, 0, 0);
    in[0].scale[0] = 3;
    in[1] = node_at(0, 1, 0, 0);
    in[1].orientation[2] = 45;
    in[1].scale[0] = 2;
    in[2] = node_at(1, 2, 0, 0);
    in[3] = node_at(1, 2, 0, 0);
    in[3].inherits_scale = false;
    CHECK_INT(xform_evaluate(in, out, 4), 0);
    CHECK_MAT3(out[1].local_scale, ((double[9]){1.5, 0.5, 0, 0.5, 1.5, 0, 0, 0, 1}), EPS);
    CHECK_MAT3(out[1].scale, ((double[9]){4.5, 1.5, 0, 0.5, 1.5, 0, 0, 0, 1}), EPS);
    CHECK_MAT3(out[1].rotation, IDENTITY, EPS);
    CHECK_VEC3(out[1].position, ((double[3]){3, 0, 0}), EPS);
    CHECK_MAT3(out[2].scale, ((double[9]){4.5, 1.5, 0, 0.5, 1.5, 0, 0, 0, 1}), EPS);
    CHECK_VEC3(out[2].position, ((double[3]){7.5, 0.5, 0}), EPS);
    CHECK_MAT3(out[3].scale, ((double[9]){3, 0, 0, 0, 1, 0, 0, 0, 1}), EPS);
    CHECK_VEC3(out[3].position, ((double[3]){7.5, 0.5, 0}), EPS);
    /* column-major matrix of P: columns of G_scale, then position */
    CHECK_MAT4(out[1].matrix,
               ((double[16]){4.5, 0.5, 0, 0, 1.5, 1.5, 0, 0, 0, 0, 1, 0, 3, 0, 0, 1}), EPS);
}

/* ---- non-uniform scale on an oriented parent -------------------------- */

/*
 * P root at (5,0,0), orientation z = 90, scale (2,1,1), rotation z = 90:
 *   Sl = O diag(2,1,1) O^T = diag(1,2,1) (O e_x = +Y); Rl = O R_z(90) O^T = R_z(90).
 *   P.G_rot = R_z(90), P.G_scale = diag(1,2,1), P.G_pos = (5,0,0).
 * C1 (inherits) at (6,1,1), scale (1,1,3): Sl = diag(1,1,3);
 *   G_scale = diag(1,2,1) diag(1,1,3) = diag(1,2,3);
 *   G_pos = (5,0,0) + R_z(90) diag(1,2,1) (1,1,1) = (5,0,0) + R_z(90)(1,2,1)
 *         = (5,0,0) + (-2,1,1) = (3,1,1); G_rot = R_z(90).
 *   M = R_z(90) diag(1,2,3) = [0 -2 0; 1 0 0; 0 0 3].
 * C2 (does not inherit), same: G_scale = diag(1,2,1) diag(1,1/2,1) diag(1,1,3)
 *   = diag(1,1,3); same position; M = [0 -1 0; 1 0 0; 0 0 3].
 */
TEST(nonuniform_scale_oriented_parent)
{
    struct xform_input in[3];
    struct xform_output out[3];
    in[0] = node_at(-1, 5, 0, 0);
    in[0].orientation[2] = 90;
    in[0].scale[0] = 2;
    in[0].rotation[2] = 90;
    in[1] = node_at(0, 6, 1, 1);
    in[1].scale[2] = 3;
    in[2] = in[1];
    in[2].inherits_scale = false;
    CHECK_INT(xform_evaluate(in, out, 3), 0);
    const double rz90[9] = {0, -1, 0, 1, 0, 0, 0, 0, 1};
    CHECK_MAT3(out[0].local_scale, ((double[9]){1, 0, 0, 0, 2, 0, 0, 0, 1}), EPS);
    CHECK_MAT3(out[0].scale, ((double[9]){1, 0, 0, 0, 2, 0, 0, 0, 1}), EPS);
    CHECK_MAT3(out[0].rotation, rz90, EPS);
    CHECK_VEC3(out[0].position, ((double[3]){5, 0, 0}), EPS);

    CHECK_MAT3(out[1].local_scale, ((double[9]){1, 0, 0, 0, 1, 0, 0, 0, 3}), EPS);
    CHECK_MAT3(out[1].scale, ((double[9]){1, 0, 0, 0, 2, 0, 0, 0, 3}), EPS);
    CHECK_MAT3(out[1].rotation, rz90, EPS);
    CHECK_VEC3(out[1].position, ((double[3]){3, 1, 1}), EPS);
    CHECK_MAT4(out[1].matrix, ((double[16]){0, 1, 0, 0, -2, 0, 0, 0, 0, 0, 3, 0, 3, 1, 1, 1}), EPS);

    CHECK_MAT3(out[2].scale, ((double[9]){1, 0, 0, 0, 1, 0, 0, 0, 3}), EPS);
    CHECK_MAT3(out[2].rotation, rz90, EPS);
    CHECK_VEC3(out[2].position, ((double[3]){3, 1, 1}), EPS);
    CHECK_MAT4(out[2].matrix, ((double[16]){0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 3, 0, 3, 1, 1, 1}), EPS);
}

/* ---- the worked example ------------------------------------------------ */

/*
 * F at the origin; A (parent F) at (0,100,0), order YZX, rotation z = 90,
 * general_scale 2; B (parent A, does not inherit scale) at (0,150,0).
 * A: G_rot = R_z(90), G_scale = 2I, G_pos = (0,100,0);
 *    M = [2 R_z(90) | (0,100,0)], column-major {0,2,0,0, -2,0,0,0, 0,0,2,0, 0,100,0,1}.
 * B: G_rot = R_z(90), G_scale = 2I (2I)^-1 I = I,
 *    G_pos = (0,100,0) + R_z(90) 2I (0,50,0) = (0,100,0) + (-100,0,0) = (-100,100,0);
 *    M = {0,1,0,0, -1,0,0,0, 0,0,1,0, -100,100,0,1}.
 */
TEST(worked_example)
{
    struct xform_input in[3];
    struct xform_output out[3];
    in[0] = node_at(-1, 0, 0, 0);
    in[1] = node_at(0, 0, 100, 0);
    in[1].order = XFORM_YZX;
    in[1].rotation[2] = 90;
    in[1].general_scale = 2;
    in[2] = node_at(1, 0, 150, 0);
    in[2].inherits_scale = false;
    CHECK_INT(xform_evaluate(in, out, 3), 0);
    const double rz90[9] = {0, -1, 0, 1, 0, 0, 0, 0, 1};

    CHECK_MAT3(out[0].rotation, IDENTITY, EPS);
    CHECK_MAT3(out[0].scale, IDENTITY, EPS);
    CHECK_VEC3(out[0].position, ((double[3]){0, 0, 0}), EPS);
    CHECK_MAT4(out[0].matrix, ((double[16]){1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1}), EPS);
    CHECK_VEC4(out[0].quaternion, ((double[4]){0, 0, 0, 1}), EPS);

    CHECK_MAT3(out[1].rotation, rz90, EPS);
    CHECK_MAT3(out[1].scale, ((double[9]){2, 0, 0, 0, 2, 0, 0, 0, 2}), EPS);
    CHECK_MAT3(out[1].local_scale, ((double[9]){2, 0, 0, 0, 2, 0, 0, 0, 2}), EPS);
    CHECK_VEC3(out[1].position, ((double[3]){0, 100, 0}), EPS);
    CHECK_MAT4(out[1].matrix, ((double[16]){0, 2, 0, 0, -2, 0, 0, 0, 0, 0, 2, 0, 0, 100, 0, 1}),
               EPS);
    CHECK_VEC4(out[1].quaternion, ((double[4]){0, 0, SQ2 / 2, SQ2 / 2}), EPS);

    CHECK_MAT3(out[2].rotation, rz90, EPS);
    CHECK_MAT3(out[2].scale, IDENTITY, EPS);
    CHECK_MAT3(out[2].local_scale, IDENTITY, EPS);
    CHECK_VEC3(out[2].position, ((double[3]){-100, 100, 0}), EPS);
    CHECK_MAT4(out[2].matrix, ((double[16]){0, 1, 0, 0, -1, 0, 0, 0, 0, 0, 1, 0, -100, 100, 0, 1}),
               EPS);
    CHECK_VEC4(out[2].quaternion, ((double[4]){0, 0, SQ2 / 2, SQ2 / 2}), EPS);

    /* if B inherited scale: G_scale 2I, same position */
    in[2].inherits_scale = true;
    CHECK_INT(xform_evaluate(in, out, 3), 0);
    CHECK_MAT3(out[2].scale, ((double[9]){2, 0, 0, 0, 2, 0, 0, 0, 2}), EPS);
    CHECK_VEC3(out[2].position, ((double[3]){-100, 100, 0}), EPS);
}

/* ---- rest pose --------------------------------------------------------- */

/*
 * A chain with orientations at multiples of 90 and integer centres: every
 * number involved is exact, so positions equal centres exactly and
 * G_rot = G_scale = I exactly.
 */
TEST(rest_pose_chain_exact)
{
    struct xform_input in[5];
    struct xform_output out[5];
    static const double centers[5][3] = {
        {0, 0, 0}, {0, 100, 0}, {12, 130, -4}, {-30, 150, 8}, {-31, 151, 7.5}};
    static const double orient[5][3] = {
        {0, 0, 0}, {90, 0, 0}, {0, -90, 180}, {90, 90, 90}, {270, 0, -90}};
    static const enum xform_order orders[5] = {XFORM_XYZ, XFORM_YZX, XFORM_ZXY, XFORM_XZY,
                                               XFORM_ZYX};
    for (int i = 0; i < 5; i++) {
        in[i] = node_at(i - 1, centers[i][0], centers[i][1], centers[i][2]);
        memcpy(in[i].orientation, orient[i], sizeof orient[i]);
        in[i].order = orders[i];
        in[i].inherits_scale = (i % 2) == 0;
    }
    CHECK_INT(xform_evaluate(in, out, 5), 0);
    for (int i = 0; i < 5; i++) {
        CHECK_VEC3(out[i].position, centers[i], 0.0);
        CHECK_MAT3(out[i].rotation, IDENTITY, 0.0);
        CHECK_MAT3(out[i].scale, IDENTITY, 0.0);
        CHECK_VEC4(out[i].quaternion, ((double[4]){0, 0, 0, 1}), 0.0);
        CHECK_MAT4(out[i].matrix,
                   ((double[16]){1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, centers[i][0], centers[i][1],
                                 centers[i][2], 1}),
                   0.0);
    }
}

/*
 * A chain with assorted (non-90) orientations and all six rotation orders,
 * branching (node 3's parent is node 1). Mathematically every position is the
 * centre and G_rot = G_scale = I; O O^T is only I up to rounding for such O,
 * so these are checked to 1e-9.
 */
TEST(rest_pose_chain_assorted)
{
    struct xform_input in[6];
    struct xform_output out[6];
    static const double centers[6][3] = {{1.5, -2, 3},    {0, 100.25, 0},  {12, 130, -4},
                                         {-30.5, 150, 8}, {-31, 151, 7.5}, {3, 3, 3}};
    static const double orient[6][3] = {{10, 20, 30},  {-45, 0, 60}, {0, 33, 0},
                                        {120, -15, 5}, {1, 2, 3},    {89, 91, -179}};
    static const long parents[6] = {-1, 0, 1, 1, 3, 4};
    for (int i = 0; i < 6; i++) {
        in[i] = node_at(parents[i], centers[i][0], centers[i][1], centers[i][2]);
        memcpy(in[i].orientation, orient[i], sizeof orient[i]);
        in[i].order = (enum xform_order)i;
        in[i].inherits_scale = (i % 3) != 2;
    }
    CHECK_INT(xform_evaluate(in, out, 6), 0);
    for (int i = 0; i < 6; i++) {
        CHECK_VEC3(out[i].position, centers[i], EPS);
        CHECK_MAT3(out[i].rotation, IDENTITY, EPS);
        CHECK_MAT3(out[i].scale, IDENTITY, EPS);
        CHECK_MAT3(out[i].local_scale, IDENTITY, EPS);
        CHECK_VEC4(out[i].quaternion, ((double[4]){0, 0, 0, 1}), EPS);
    }
}

/* ---- translation ------------------------------------------------------- */

/*
 * P root at (1,0,0), translation (0,0,5), rotation z = 90, general_scale 2:
 *   P.G_pos = c + t = (1,0,5) (a root's own rotation does not turn its translation).
 * C child at (1,3,0), translation (1,0,0), rotation x = 90:
 *   G_pos = (1,0,5) + R_z(90) 2I ((0,3,0) + (1,0,0)) = (1,0,5) + R_z(90)(2,6,0)
 *         = (1,0,5) + (-6,2,0) = (-5,2,5).
 *   G_rot = R_z(90) R_x(90) = [0 0 1; 1 0 0; 0 1 0]; G_scale = 2I.
 * D child of C at (1,3,1): G_pos = (-5,2,5) + C.G_rot 2I (0,0,1) = (-5,2,5) + (2,0,0)
 *   = (-3,2,5)  (R_x(90) (0,0,1) = (0,-1,0); R_z(90)(0,-1,0) = (1,0,0)).
 */
TEST(translation_in_parent_frame)
{
    struct xform_input in[3];
    struct xform_output out[3];
    in[0] = node_at(-1, 1, 0, 0);
    in[0].translation[2] = 5;
    in[0].rotation[2] = 90;
    in[0].general_scale = 2;
    in[1] = node_at(0, 1, 3, 0);
    in[1].translation[0] = 1;
    in[1].rotation[0] = 90;
    in[2] = node_at(1, 1, 3, 1);
    CHECK_INT(xform_evaluate(in, out, 3), 0);
    CHECK_VEC3(out[0].position, ((double[3]){1, 0, 5}), EPS);
    CHECK_VEC3(out[1].position, ((double[3]){-5, 2, 5}), EPS);
    CHECK_MAT3(out[1].rotation, ((double[9]){0, 0, 1, 1, 0, 0, 0, 1, 0}), EPS);
    CHECK_MAT3(out[1].scale, ((double[9]){2, 0, 0, 0, 2, 0, 0, 0, 2}), EPS);
    CHECK_VEC3(out[2].position, ((double[3]){-3, 2, 5}), EPS);
    CHECK_MAT3(out[2].rotation, ((double[9]){0, 0, 1, 1, 0, 0, 0, 1, 0}), EPS);
    /* quaternion of [0 0 1; 1 0 0; 0 1 0] (120 degrees about (1,1,1)) is (1/2,1/2,1/2,1/2) */
    CHECK_VEC4(out[1].quaternion, ((double[4]){0.5, 0.5, 0.5, 0.5}), EPS);
    /* matrix of C: 2 G_rot, column-major, position last */
    CHECK_MAT4(out[1].matrix, ((double[16]){0, 2, 0, 0, 0, 0, 2, 0, 2, 0, 0, 0, -5, 2, 5, 1}), EPS);
}

/*
 * Translation is in the parent's frame including non-uniform parent scale:
 * P root at 0, scale (1,3,1), rotation x = 90: P.G_rot = R_x(90), P.G_scale = diag(1,3,1).
 * C at (0,0,0) with translation (0,2,0): G_pos = R_x(90) diag(1,3,1) (0,2,0)
 *   = R_x(90) (0,6,0) = (0,0,6).
 */
TEST(translation_scaled_parent)
{
    struct xform_input in[2];
    struct xform_output out[2];
    in[0] = node_at(-1, 0, 0, 0);
    in[0].scale[1] = 3;
    in[0].rotation[0] = 90;
    in[1] = node_at(0, 0, 0, 0);
    in[1].translation[1] = 2;
    CHECK_INT(xform_evaluate(in, out, 2), 0);
    CHECK_VEC3(out[1].position, ((double[3]){0, 0, 6}), EPS);
    /* non-inheriting child: position is the same (uses P.G_scale) */
    in[1].inherits_scale = false;
    CHECK_INT(xform_evaluate(in, out, 2), 0);
    CHECK_VEC3(out[1].position, ((double[3]){0, 0, 6}), EPS);
    CHECK_MAT3(out[1].scale, IDENTITY, EPS);
}

/* ---- singular parent scale -------------------------------------------- */

/*
 * P root, scale (0,1,1): Sl = diag(0,1,1) is singular, so for a non-inheriting
 * child P.Sl^-1 counts as I: C.G_scale = diag(0,1,1) I I = diag(0,1,1).
 * C at (0,10,0): G_pos = 0 + diag(0,1,1)(0,10,0) = (0,10,0). No NaN anywhere.
 * With general_scale 0 on P: everything of P's scale is 0, C.G_scale = 0,
 * C.G_pos = P.G_pos = (0,0,0).
 */
TEST(singular_parent_scale_no_nan)
{
    struct xform_input in[3];
    struct xform_output out[3];
    in[0] = node_at(-1, 0, 0, 0);
    in[0].scale[0] = 0;
    in[1] = node_at(0, 0, 10, 0);
    in[1].inherits_scale = false;
    in[2] = node_at(1, 0, 12, 0);
    in[2].inherits_scale = false;
    CHECK_INT(xform_evaluate(in, out, 3), 0);
    for (int i = 0; i < 3; i++)
        CHECK_MSG(all_finite(&out[i]), "node %d has a non-finite output", i);
    CHECK_MAT3(out[1].scale, ((double[9]){0, 0, 0, 0, 1, 0, 0, 0, 1}), EPS);
    CHECK_VEC3(out[1].position, ((double[3]){0, 10, 0}), EPS);
    /* C's own Sl = I is invertible: D.G_scale = diag(0,1,1) I^-1 I */
    CHECK_MAT3(out[2].scale, ((double[9]){0, 0, 0, 0, 1, 0, 0, 0, 1}), EPS);
    CHECK_VEC3(out[2].position, ((double[3]){0, 12, 0}), EPS);
    CHECK_MAT3(out[1].rotation, IDENTITY, EPS);

    in[0].scale[0] = 1;
    in[0].general_scale = 0;
    CHECK_INT(xform_evaluate(in, out, 3), 0);
    for (int i = 0; i < 3; i++)
        CHECK_MSG(all_finite(&out[i]), "node %d has a non-finite output (general_scale 0)", i);
    CHECK_MAT3(out[1].scale, ((double[9]){0, 0, 0, 0, 0, 0, 0, 0, 0}), EPS);
    CHECK_VEC3(out[1].position, ((double[3]){0, 0, 0}), EPS);
    CHECK_VEC3(out[2].position, ((double[3]){0, 0, 0}), EPS);
    CHECK_VEC4(out[1].quaternion, ((double[4]){0, 0, 0, 1}), EPS);
}

/* ---- quaternions ------------------------------------------------------- */

TEST(quaternion_known)
{
    double q[4];
    xform_quaternion_from_matrix(IDENTITY, q);
    CHECK_VEC4(q, ((double[4]){0, 0, 0, 1}), EPS);

    /* R_z(90): half angle 45 about +Z */
    xform_quaternion_from_matrix((double[9]){0, -1, 0, 1, 0, 0, 0, 0, 1}, q);
    CHECK_VEC4(q, ((double[4]){0, 0, SQ2 / 2, SQ2 / 2}), EPS);

    /* R_x(180) = diag(1,-1,-1) */
    xform_quaternion_from_matrix((double[9]){1, 0, 0, 0, -1, 0, 0, 0, -1}, q);
    CHECK_VEC4(q, ((double[4]){1, 0, 0, 0}), EPS);

    /* R_z(270) = R_z(-90) = [0 1 0; -1 0 0; 0 0 1]: (0,0,sin135,cos135) = (0,0,r,-r)
     * canonicalised to w >= 0: (0,0,-r,r) */
    double m[9];
    euler_xyz(XFORM_XYZ, 0, 0, 270, m);
    CHECK_MAT3(m, ((double[9]){0, 1, 0, -1, 0, 0, 0, 0, 1}), 0.0);
    xform_quaternion_from_matrix(m, q);
    CHECK(q[3] >= 0);
    CHECK_VEC4(q, ((double[4]){0, 0, -SQ2 / 2, SQ2 / 2}), EPS);

    /* R_x(-120) (half angle -60): (-sin60, 0, 0, cos60); R_x(240) is the same
     * rotation, naive (sin120, 0, 0, cos120) = (s, 0, 0, -1/2) -> (-s, 0, 0, 1/2) */
    euler_xyz(XFORM_XYZ, 240, 0, 0, m);
    xform_quaternion_from_matrix(m, q);
    CHECK_VEC4(q, ((double[4]){-SQ3 / 2, 0, 0, 0.5}), EPS);

    /* permutation [0 0 1; 1 0 0; 0 1 0] is 120 degrees about (1,1,1)/sqrt3 */
    xform_quaternion_from_matrix((double[9]){0, 0, 1, 1, 0, 0, 0, 1, 0}, q);
    CHECK_VEC4(q, ((double[4]){0.5, 0.5, 0.5, 0.5}), EPS);
    /* its inverse [0 1 0; 0 0 1; 1 0 0]: (-1/2,-1/2,-1/2,1/2) */
    xform_quaternion_from_matrix((double[9]){0, 1, 0, 0, 0, 1, 1, 0, 0}, q);
    CHECK_VEC4(q, ((double[4]){-0.5, -0.5, -0.5, 0.5}), EPS);

    /* R_y(30): (0, sin15, 0, cos15), sin15 = (sqrt6 - sqrt2)/4 */
    xform_quaternion_from_matrix((double[9]){SQ3 / 2, 0, 0.5, 0, 1, 0, -0.5, 0, SQ3 / 2}, q);
    CHECK_VEC4(q, ((double[4]){0, (SQ6 - SQ2) / 4, 0, (SQ6 + SQ2) / 4}), EPS);
}

/*
 * 180-degree turns (w = 0). The header's w >= 0 rule does not fix the overall
 * sign when w = 0, so these are compared up to sign (except R_x(180) above).
 */
TEST(quaternion_half_turns)
{
    static const struct {
        double m[9], q[4];
    } cases[] = {
        {{-1, 0, 0, 0, 1, 0, 0, 0, -1}, {0, 1, 0, 0}}, /* R_y(180) */
        {{-1, 0, 0, 0, -1, 0, 0, 0, 1}, {0, 0, 1, 0}}, /* R_z(180) */
        /* 180 about (1,1,0)/sqrt2: 2 k k^T - I = [0 1 0; 1 0 0; 0 0 -1] */
        {{0, 1, 0, 1, 0, 0, 0, 0, -1}, {0.70710678118654752440, 0.70710678118654752440, 0, 0}},
        /* 180 about (0,1,-1)/sqrt2: [-1 0 0; 0 0 -1; 0 -1 0] */
        {{-1, 0, 0, 0, 0, -1, 0, -1, 0}, {0, 0.70710678118654752440, -0.70710678118654752440, 0}},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        double q[4];
        xform_quaternion_from_matrix(cases[i].m, q);
        double dplus = 0, dminus = 0;
        for (int k = 0; k < 4; k++) {
            dplus = fmax(dplus, fabs(q[k] - cases[i].q[k]));
            dminus = fmax(dminus, fabs(q[k] + cases[i].q[k]));
        }
        CHECK_MSG(fmin(dplus, dminus) <= EPS, "case %zu: q = (%.17g, %.17g, %.17g, %.17g)", i, q[0],
                  q[1], q[2], q[3]);
        CHECK(q[3] >= 0);
    }
}

/*
 * Round trip: for assorted rotations, the quaternion has unit length, w >= 0,
 * and the standard quaternion-to-matrix formula gives the matrix back.
 */
TEST(quaternion_round_trip)
{
    static const double angles[][3] = {
        {10, 20, 30},   {-170, 80, 5}, {179, 179, 179}, {33, -66, 99},   {0, 180, 0.5},
        {270, 45, -30}, {1e-4, 0, 0},  {90, 180, 270},  {-45, -45, -45}, {160, 10, 170},
    };
    for (size_t i = 0; i < sizeof angles / sizeof angles[0]; i++) {
        for (int o = 0; o < 6; o++) {
            double m[9], q[4];
            xform_euler((enum xform_order)o, angles[i], m);
            xform_quaternion_from_matrix(m, q);
            double x = q[0], y = q[1], z = q[2], w = q[3];
            CHECK_NEAR(x * x + y * y + z * z + w * w, 1.0, EPS);
            CHECK(w >= 0);
            double back[9] = {
                1 - 2 * (y * y + z * z), 2 * (x * y - z * w),     2 * (x * z + y * w),
                2 * (x * y + z * w),     1 - 2 * (x * x + z * z), 2 * (y * z - x * w),
                2 * (x * z - y * w),     2 * (y * z + x * w),     1 - 2 * (x * x + y * y)};
            CHECK_MAT3(back, m, EPS);
        }
    }
}

/* ---- parent order ------------------------------------------------------ */

TEST(evaluate_rejects_bad_parent_index)
{
    struct xform_input in[3];
    struct xform_output out[3];
    in[0] = node_at(-1, 0, 0, 0);
    in[1] = node_at(0, 0, 1, 0);
    in[2] = node_at(2, 0, 2, 0); /* parent == own index */
    memset(out, 0x5a, sizeof out);
    struct xform_output before[3];
    memcpy(before, out, sizeof out);
    CHECK_INT(xform_evaluate(in, out, 3), -1);
    CHECK_MSG(memcmp(before, out, sizeof out) == 0,
              "outputs were written although -1 was returned");

    in[2].parent = 0;
    in[1].parent = 2; /* parent after own index */
    CHECK_INT(xform_evaluate(in, out, 3), -1);
    CHECK_MSG(memcmp(before, out, sizeof out) == 0,
              "outputs were written although -1 was returned");

    in[1].parent = 0;
    in[0].parent = 0; /* a first node whose parent is itself */
    CHECK_INT(xform_evaluate(in, out, 3), -1);

    in[0].parent = 5; /* beyond the array */
    CHECK_INT(xform_evaluate(in, out, 3), -1);

    in[0].parent = -1;
    CHECK_INT(xform_evaluate(in, out, 3), 0);
    CHECK_INT(xform_evaluate(in, out, 0), 0);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "xform");
}
