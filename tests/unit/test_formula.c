/*
 * test_formula: formula URLs, parsing and its checks, the spline kinds,
 * evaluation, and the cache byte format, against core/formula.h.
 *
 * Formulas are written inline with single quotes, which parse_formula turns into
 * double quotes before jansson parses them (no URL here contains a quote).
 * Spline values are computed by hand in the comments next to them.
 */
#include "dson.h"
#include "fixture.h"
#include "formula.h"
#include "harness.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* The file the formulas of these tests are written in. */
#define FILE_PATH "/data/T/Morphs/JCM.dsf"
#define G8F       "/data/DAZ%203D/Genesis%208/Female/Genesis8Female.dsf"
#define G8F_PATH  "/data/DAZ 3D/Genesis 8/Female/Genesis8Female.dsf"
#define G8F_KEY   "/data/daz 3d/genesis 8/female/genesis8female.dsf"

static int parse_formula(const char *text, struct formula *out, struct err *err)
{
    json_t *root = fixture_json(text);
    if (root == NULL) {
        memset(out, 0, sizeof *out);
        return -2;
    }
    int rc = formula_parse(root, FILE_PATH, "/modifier_library/3/formulas/2", out, err);
    json_decref(root);
    return rc;
}

/* Parses `text`, which must succeed; the caller frees *out. */
static int parse_ok(const char *text, struct formula *out)
{
    struct err err;
    err_init(&err);
    int rc = parse_formula(text, out, &err);
    CHECK_MSG(rc == 0, "formula_parse(%s) failed: %s %s (field %s)", text, err.code, err.detail,
              err.field);
    err_free(&err);
    return rc;
}

/* Parses and evaluates `text` with `inputs`; the result or NAN. */
static double run(const char *text, const double *inputs)
{
    struct formula f;
    double result = NAN;
    if (parse_ok(text, &f) == 0) {
        int rc = formula_evaluate(f.ops, f.op_count, inputs, &result);
        CHECK_MSG(rc == 0, "formula_evaluate(%s) failed", text);
        if (rc != 0)
            result = NAN;
    }
    formula_free(&f);
    return result;
}

/* `text` must be refused with ERR_UNPROCESSABLE `code` at `field`. */
static void check_error(const char *text, const char *code, const char *field)
{
    struct formula f;
    struct err err;
    err_init(&err);
    int rc = parse_formula(text, &f, &err);
    CHECK_MSG(rc == -1, "formula_parse(%s) accepted it", text);
    CHECK_MSG(err.kind == ERR_UNPROCESSABLE, "%s: kind %d, expected ERR_UNPROCESSABLE", text,
              (int)err.kind);
    CHECK_MSG(strcmp(err.code, code) == 0, "%s: code \"%s\", expected \"%s\" (%s)", text, err.code,
              code, err.detail);
    CHECK_MSG(strcmp(err.field, field) == 0, "%s: field \"%s\", expected \"%s\"", text, err.field,
              field);
    formula_free(&f);
    err_free(&err);
}

#define PTR "/modifier_library/3/formulas/2"
#define OUT "'output':'#m?value'"
/* A formula whose single input is the first push, with `ops` following. */
#define F(ops) "{" OUT ",'operations':[" ops "]}"
#define PUSH_X "{'op':'push','url':'#x?rotation/x'}"

static int slot(enum dson_property p, int axis)
{
    return dson_slot(p, axis);
}

/* ---- operations ---------------------------------------------------------- */

TEST(push_val_number)
{
    CHECK_NEAR(run(F("{'op':'push','val':2.5}"), NULL), 2.5, 0);
    CHECK_NEAR(run(F("{'op':'push','val':-3}"), NULL), -3, 0);
}

TEST(push_val_zero_pushes_zero)
{
    double v = run(F("{'op':'push','val':0}"), NULL);
    CHECK(v == 0.0);
}

TEST(push_url_takes_the_input)
{
    double in[] = {17.5};
    CHECK_NEAR(run(F(PUSH_X), in), 17.5, 0);
}

TEST(add)
{
    CHECK_NEAR(run(F("{'op':'push','val':2},{'op':'push','val':3},{'op':'add'}"), NULL), 5, 0);
}

TEST(sub_pops_b_then_a)
{
    CHECK_NEAR(run(F("{'op':'push','val':2},{'op':'push','val':3},{'op':'sub'}"), NULL), -1, 0);
}

TEST(mult)
{
    CHECK_NEAR(run(F("{'op':'push','val':2},{'op':'push','val':3},{'op':'mult'}"), NULL), 6, 0);
}

TEST(div_pops_b_then_a)
{
    CHECK_NEAR(run(F("{'op':'push','val':3},{'op':'push','val':4},{'op':'div'}"), NULL), 0.75, 0);
}

TEST(inv)
{
    CHECK_NEAR(run(F("{'op':'push','val':4},{'op':'inv'}"), NULL), 0.25, 0);
}

TEST(neg)
{
    CHECK_NEAR(run(F("{'op':'push','val':4},{'op':'neg'}"), NULL), -4, 0);
    double in[] = {-2};
    CHECK_NEAR(run(F(PUSH_X ",{'op':'neg'}"), in), 2, 0);
}

TEST(inputs_in_operation_order)
{
    /* (x0 - x1) * x2 with x = 10, 4, 0.5 */
    struct formula f;
    if (parse_ok(F("{'op':'push','url':'#a?value'},{'op':'push','url':'#b?rotation/y'},"
                   "{'op':'sub'},{'op':'push','url':'#c?scale/general'},{'op':'mult'}"),
                 &f) == 0) {
        CHECK_INT(f.input_count, 3);
        CHECK_STR(f.inputs[0].asset, "a");
        CHECK_STR(f.inputs[1].asset, "b");
        CHECK_STR(f.inputs[2].asset, "c");
        CHECK_INT(f.inputs[0].slot, FORMULA_PROPERTY_VALUE);
        CHECK_INT(f.inputs[1].slot, slot(DSON_ROTATION, 1));
        CHECK_INT(f.inputs[2].slot, slot(DSON_GENERAL_SCALE, 0));
        CHECK_INT(f.op_count, 5);
        CHECK_INT(f.ops[0].code, FORMULA_OP_PUSH_INPUT);
        CHECK_INT(f.ops[0].input, 0);
        CHECK_INT(f.ops[1].input, 1);
        CHECK_INT(f.ops[3].input, 2);
        CHECK_INT(f.stack_depth, 2);
        double in[] = {10, 4, 0.5}, result = 0;
        CHECK_INT(formula_evaluate(f.ops, f.op_count, in, &result), 0);
        CHECK_NEAR(result, 3, 0);
    }
    formula_free(&f);
}

TEST(stack_depth_is_the_deepest_point)
{
    struct formula f;
    /* 1 2 3 4 add add add: four numbers at once */
    if (parse_ok(F("{'op':'push','val':1},{'op':'push','val':2},{'op':'push','val':3},"
                   "{'op':'push','val':4},{'op':'add'},{'op':'add'},{'op':'add'}"),
                 &f) == 0) {
        CHECK_INT(f.stack_depth, 4);
        CHECK_INT(f.op_count, 7);
    }
    formula_free(&f);
    /* A spline's knots and count are folded away: x, then x's result. */
    if (parse_ok(F(PUSH_X ",{'op':'push','val':[0,0]},{'op':'push','val':[1,1]},"
                          "{'op':'push','val':2},{'op':'spline_linear'}"),
                 &f) == 0) {
        CHECK_INT(f.stack_depth, 1);
        CHECK_INT(f.op_count, 2);
    }
    formula_free(&f);
}

TEST(stage)
{
    struct formula f;
    if (parse_ok(F("{'op':'push','val':1}"), &f) == 0)
        CHECK_INT(f.stage, FORMULA_STAGE_SUM);
    formula_free(&f);
    if (parse_ok("{" OUT ",'stage':'sum','operations':[{'op':'push','val':1}]}", &f) == 0)
        CHECK_INT(f.stage, FORMULA_STAGE_SUM);
    formula_free(&f);
    if (parse_ok("{" OUT ",'stage':'mult','operations':[{'op':'push','val':1}]}", &f) == 0)
        CHECK_INT(f.stage, FORMULA_STAGE_MULT);
    formula_free(&f);
    if (parse_ok("{" OUT ",'stage':'multiply','operations':[{'op':'push','val':1}]}", &f) == 0)
        CHECK_INT(f.stage, FORMULA_STAGE_MULT);
    formula_free(&f);
}

/* ---- evaluation failures ------------------------------------------------- */

static int eval_status(const char *text, const double *inputs)
{
    struct formula f;
    double result = 0;
    int rc = -2;
    if (parse_ok(text, &f) == 0)
        rc = formula_evaluate(f.ops, f.op_count, inputs, &result);
    formula_free(&f);
    return rc;
}

TEST(division_by_zero_fails)
{
    CHECK_INT(eval_status(F("{'op':'push','val':1},{'op':'push','val':0},{'op':'div'}"), NULL), -1);
    double in[] = {0};
    CHECK_INT(eval_status(F("{'op':'push','val':1}," PUSH_X ",{'op':'div'}"), in), -1);
}

TEST(inv_of_zero_fails_even_when_inverted_back)
{
    /* 1/(1/0) would be 0 again: the infinity on the way is what counts. */
    CHECK_INT(eval_status(F("{'op':'push','val':0},{'op':'inv'},{'op':'inv'}"), NULL), -1);
}

TEST(overflow_fails)
{
    CHECK_INT(
        eval_status(F("{'op':'push','val':1e308},{'op':'push','val':10},{'op':'mult'}"), NULL), -1);
}

TEST(non_finite_input_fails)
{
    double in[] = {NAN};
    CHECK_INT(eval_status(F(PUSH_X), in), -1);
    double inf[] = {INFINITY};
    /* even where a spline would have mapped it to an end value */
    CHECK_INT(eval_status(F(PUSH_X ",{'op':'push','val':[0,0]},{'op':'push','val':1},"
                                   "{'op':'spline_constant'}"),
                          inf),
              -1);
}

TEST(evaluate_refuses_bad_programs)
{
    double result = 0;
    struct formula_op add = {.code = FORMULA_OP_ADD};
    CHECK_INT(formula_evaluate(&add, 1, NULL, &result), -1);
    CHECK_INT(formula_evaluate(&add, 0, NULL, &result), -1);
    struct formula_op two[] = {{.code = FORMULA_OP_PUSH_NUMBER, .number = 1},
                               {.code = FORMULA_OP_PUSH_NUMBER, .number = 2}};
    CHECK_INT(formula_evaluate(two, 2, NULL, &result), -1);
}

/* ---- splines ------------------------------------------------------------- */

/* A JCM: rotation/x of abdomen2 from 0 to 40 degrees drives 0 to 1. */
#define JCM(kind)                                                                                  \
    "{'output':'Genesis8Female:#pJCMAbdomen2Fwd_40?value','operations':["                          \
    "{'op':'push','url':'abdomen2:" G8F "#abdomen2?rotation/x'},"                                  \
    "{'op':'push','val':[0,0]},{'op':'push','val':[40,1]},{'op':'push','val':2},"                  \
    "{'op':'" kind "'}]}"

static double jcm(const char *text, double x)
{
    double in[] = {x};
    return run(text, in);
}

TEST(spline_linear_jcm)
{
    CHECK_NEAR(jcm(JCM("spline_linear"), 20), 0.5, 1e-12);
    CHECK_NEAR(jcm(JCM("spline_linear"), 10), 0.25, 1e-12);
    CHECK_NEAR(jcm(JCM("spline_linear"), 0), 0, 0);
    CHECK_NEAR(jcm(JCM("spline_linear"), 40), 1, 0);
    /* beyond the end knots the end values hold */
    CHECK_NEAR(jcm(JCM("spline_linear"), -30), 0, 0);
    CHECK_NEAR(jcm(JCM("spline_linear"), 90), 1, 0);
}

TEST(spline_linear_folds_and_sorts_knots)
{
    struct formula f;
    /* Written out of order and with a literal x: 3 knots, x = 15. */
    if (parse_ok(F("{'op':'push','val':15},{'op':'push','val':[20,2]},{'op':'push','val':[0,0]},"
                   "{'op':'push','val':[10,-1]},{'op':'push','val':3},{'op':'spline_linear'}"),
                 &f) == 0) {
        CHECK_INT(f.op_count, 2);
        CHECK_INT(f.ops[0].code, FORMULA_OP_PUSH_NUMBER);
        CHECK_INT(f.ops[1].code, FORMULA_OP_SPLINE_LINEAR);
        CHECK_INT(f.ops[1].knot_count, 3);
        if (f.ops[1].knot_count == 3) {
            CHECK_NEAR(f.ops[1].knots[0], 0, 0);
            CHECK_NEAR(f.ops[1].knots[5], 10, 0);
            CHECK_NEAR(f.ops[1].knots[6], -1, 0);
            CHECK_NEAR(f.ops[1].knots[10], 20, 0);
        }
        double result = 0;
        /* between (10,-1) and (20,2): -1 + 3 * 0.5 */
        CHECK_INT(formula_evaluate(f.ops, f.op_count, NULL, &result), 0);
        CHECK_NEAR(result, 0.5, 1e-12);
    }
    formula_free(&f);
}

TEST(spline_under_arithmetic)
{
    /* 2 * linear(x) with knots (0,0) (40,1) at x = 30: 1.5 */
    double in[] = {30};
    CHECK_NEAR(run(F("{'op':'push','val':2}," PUSH_X ",{'op':'push','val':[0,0]},"
                     "{'op':'push','val':[40,1]},{'op':'push','val':2},{'op':'spline_linear'},"
                     "{'op':'mult'}"),
                   in),
               1.5, 1e-12);
}

static const double steps[] = {0, 0, 0, 0, 0, 10, 1, 0, 0, 0, 20, 2, 0, 0, 0};

TEST(spline_constant)
{
    CHECK_NEAR(formula_spline(FORMULA_OP_SPLINE_CONSTANT, steps, 3, -5), 0, 0);
    CHECK_NEAR(formula_spline(FORMULA_OP_SPLINE_CONSTANT, steps, 3, 0), 0, 0);
    CHECK_NEAR(formula_spline(FORMULA_OP_SPLINE_CONSTANT, steps, 3, 9.999), 0, 0);
    CHECK_NEAR(formula_spline(FORMULA_OP_SPLINE_CONSTANT, steps, 3, 10), 1, 0);
    CHECK_NEAR(formula_spline(FORMULA_OP_SPLINE_CONSTANT, steps, 3, 15), 1, 0);
    CHECK_NEAR(formula_spline(FORMULA_OP_SPLINE_CONSTANT, steps, 3, 20), 2, 0);
    CHECK_NEAR(formula_spline(FORMULA_OP_SPLINE_CONSTANT, steps, 3, 1e6), 2, 0);
    CHECK_NEAR(jcm(JCM("spline_constant"), 39), 0, 0);
    CHECK_NEAR(jcm(JCM("spline_constant"), 40), 1, 0);
}

TEST(spline_single_knot_is_constant)
{
    static const double one[] = {5, 7, 0, 0, 0};
    for (int kind = FORMULA_OP_SPLINE_LINEAR; kind <= FORMULA_OP_SPLINE_TCB; kind++) {
        CHECK_NEAR(formula_spline((enum formula_opcode)kind, one, 1, -100), 7, 0);
        CHECK_NEAR(formula_spline((enum formula_opcode)kind, one, 1, 5), 7, 0);
        CHECK_NEAR(formula_spline((enum formula_opcode)kind, one, 1, 100), 7, 0);
    }
}

TEST(spline_duplicate_x_takes_the_later_knot)
{
    /* (0,0) (10,1) (10,5) (20,5): a zero-width segment at 10. */
    static const double dup[] = {0, 0, 0, 0, 0, 10, 1, 0, 0, 0, 10, 5, 0, 0, 0, 20, 5, 0, 0, 0};
    CHECK_NEAR(formula_spline(FORMULA_OP_SPLINE_LINEAR, dup, 4, 5), 0.5, 1e-12);
    CHECK_NEAR(formula_spline(FORMULA_OP_SPLINE_LINEAR, dup, 4, 10), 5, 0);
    CHECK_NEAR(formula_spline(FORMULA_OP_SPLINE_LINEAR, dup, 4, 15), 5, 0);
    CHECK_NEAR(formula_spline(FORMULA_OP_SPLINE_CONSTANT, dup, 4, 10), 5, 0);
    CHECK_NEAR(formula_spline(FORMULA_OP_SPLINE_TCB, dup, 4, 10), 5, 0);
    for (double x = -1; x <= 21; x += 0.25)
        CHECK(isfinite(formula_spline(FORMULA_OP_SPLINE_TCB, dup, 4, x)));
    /* Both knots at one x only: below the first, at and above the later. */
    static const double pair[] = {3, 1, 0, 0, 0, 3, 2, 0, 0, 0};
    CHECK_NEAR(formula_spline(FORMULA_OP_SPLINE_TCB, pair, 2, 2), 1, 0);
    CHECK_NEAR(formula_spline(FORMULA_OP_SPLINE_TCB, pair, 2, 3), 2, 0);
    CHECK_NEAR(formula_spline(FORMULA_OP_SPLINE_LINEAR, pair, 2, 4), 2, 0);
}

TEST(spline_duplicate_x_keeps_written_order)
{
    struct formula f;
    /* Stable sort: (10,1) was written before (10,5), so 5 wins at 10. */
    if (parse_ok(F(PUSH_X ",{'op':'push','val':[10,1]},{'op':'push','val':[20,5]},"
                          "{'op':'push','val':[10,5]},{'op':'push','val':[0,0]},"
                          "{'op':'push','val':4},{'op':'spline_linear'}"),
                 &f) == 0 &&
        f.ops[1].knot_count == 4) {
        CHECK_NEAR(f.ops[1].knots[6], 1, 0);
        CHECK_NEAR(f.ops[1].knots[11], 5, 0);
        double in[] = {10}, result = 0;
        CHECK_INT(formula_evaluate(f.ops, f.op_count, in, &result), 0);
        CHECK_NEAR(result, 5, 0);
    }
    formula_free(&f);
}

/* DAZ Studio's numbers for knots (0,0) (70,1) (110,1) (155.5,0). */
#define DS_TCB                                                                                     \
    F(PUSH_X ",{'op':'push','val':[0,0]},{'op':'push','val':[70,1]},"                              \
             "{'op':'push','val':[110,1,0,0,0]},{'op':'push','val':[155.5,0]},"                    \
             "{'op':'push','val':4},{'op':'spline_tcb'}")

TEST(spline_tcb_reproduces_daz_studio)
{
    /* x = 30: u = 3/7, m0 = 0, m1 = (1 - 0) / 110 * 70;
     * h01 = -2u^3 + 3u^2 = 0.393586, h11 = u^3 - u^2 = -0.104956:
     * 0.393586 - 0.104956 * 0.636364 = 0.326796 */
    CHECK_NEAR(jcm(DS_TCB, 30), 0.3268, 1e-4);
    CHECK_NEAR(jcm(DS_TCB, 60), 0.8778, 1e-4);
    CHECK_NEAR(jcm(DS_TCB, 90), 1.1039, 1e-4);
    CHECK_NEAR(jcm(DS_TCB, 120), 0.8051, 1e-4);
    CHECK_NEAR(jcm(DS_TCB, 150), 0.0335, 1e-4);
    /* knots and beyond */
    CHECK_NEAR(jcm(DS_TCB, 70), 1, 1e-12);
    CHECK_NEAR(jcm(DS_TCB, 110), 1, 1e-12);
    CHECK_NEAR(jcm(DS_TCB, -10), 0, 0);
    CHECK_NEAR(jcm(DS_TCB, 200), 0, 0);
}

#define TWO_TCB                                                                                    \
    F(PUSH_X ",{'op':'push','val':[90,0]},{'op':'push','val':[155,1]},"                            \
             "{'op':'push','val':2},{'op':'spline_tcb'}")

TEST(spline_tcb_two_knots)
{
    /* Both tangents 0: h01(u) = 3u^2 - 2u^3; 106.25 is u = 0.25: 0.15625. */
    CHECK_NEAR(jcm(TWO_TCB, 80), 0, 0);
    CHECK_NEAR(jcm(TWO_TCB, 122.5), 0.5, 1e-12);
    CHECK_NEAR(jcm(TWO_TCB, 170), 1, 0);
    CHECK_NEAR(jcm(TWO_TCB, 106.25), 0.15625, 1e-12);
}

/*
 * Knots A(0,0) B(10,1; t=0.5, c=0.25, b=-0.5) C(20,4) D(30,4), every
 * segment 10 wide. At B: 1-t = 0.5, 1+c = 1.25, 1-c = 0.75, 1+b = 0.5,
 * 1-b = 1.5; y[B]-y[A] = 1, y[C]-y[B] = 3; x[C]-x[A] = 20.
 *   B outgoing (segment B-C): [0.5*1.25*0.5*1 + 0.5*0.75*1.5*3] / 20 * 10
 *                           = [0.3125 + 1.6875] / 2 = 1.0
 *   B incoming (segment A-B): [0.5*0.75*0.5*1 + 0.5*1.25*1.5*3] / 20 * 10
 *                           = [0.1875 + 2.8125] / 2 = 1.5
 *   C incoming (t=c=b=0): (y[D]-y[B]) / (x[D]-x[B]) * 10 = 3 / 20 * 10 = 1.5
 * At u = 0.5: h00 = h01 = 0.5, h10 = 0.125, h11 = -0.125.
 *   x = 15: 0.5*1 + 0.125*1.0 + 0.5*4 - 0.125*1.5 = 2.4375
 *   x = 5:  0.5*0 + 0.125*0   + 0.5*1 - 0.125*1.5 = 0.3125
 * (with t = c = b = 0 at B both tangents would be 4/20*10 = 2:
 *  2.5625 and 0.25)
 */
#define KB_TCB                                                                                     \
    F(PUSH_X ",{'op':'push','val':[0,0]},{'op':'push','val':[10,1,0.5,0.25,-0.5]},"                \
             "{'op':'push','val':[20,4]},{'op':'push','val':[30,4]},"                              \
             "{'op':'push','val':4},{'op':'spline_tcb'}")

TEST(spline_tcb_with_tension_continuity_bias)
{
    CHECK_NEAR(jcm(KB_TCB, 15), 2.4375, 1e-12);
    CHECK_NEAR(jcm(KB_TCB, 5), 0.3125, 1e-12);
    CHECK_NEAR(jcm(KB_TCB, 10), 1, 1e-12);
    CHECK_NEAR(jcm(KB_TCB, 35), 4, 0);
}

TEST(spline_nan_x_stays_nan)
{
    CHECK(isnan(formula_spline(FORMULA_OP_SPLINE_TCB, steps, 3, NAN)));
}

/* ---- URLs ---------------------------------------------------------------- */

static int url_ok(const char *text, struct formula_url *url)
{
    struct err err;
    err_init(&err);
    int rc = formula_url_parse(text, FILE_PATH, url, &err);
    CHECK_MSG(rc == 0, "formula_url_parse(\"%s\") failed: %s %s", text, err.code, err.detail);
    err_free(&err);
    return rc;
}

static void check_url(const char *text, const char *node, const char *path, const char *key,
                      const char *asset, int want_slot)
{
    struct formula_url u;
    if (url_ok(text, &u) == 0) {
        if (node == NULL)
            CHECK_MSG(u.node == NULL, "%s: node \"%s\", expected none", text, u.node);
        else
            CHECK_STR(u.node, node);
        CHECK_STR(u.path, path);
        CHECK_STR(u.key, key);
        CHECK_STR(u.asset, asset);
        CHECK_MSG(u.slot == want_slot, "%s: slot %d, expected %d", text, u.slot, want_slot);
        if (want_slot != FORMULA_PROPERTY_OTHER)
            CHECK(u.property == NULL);
    }
    formula_url_free(&u);
}

TEST(url_node_file_asset_channel)
{
    check_url("abdomen2:" G8F "#abdomen2?rotation/x", "abdomen2", G8F_PATH, G8F_KEY, "abdomen2",
              slot(DSON_ROTATION, 0));
}

TEST(url_figure_node_same_file_modifier)
{
    check_url("Genesis8Female:#pJCMAbdomen2Fwd_40?value", "Genesis8Female", FILE_PATH,
              "/data/t/morphs/jcm.dsf", "pJCMAbdomen2Fwd_40", FORMULA_PROPERTY_VALUE);
    check_url("lShldr:#CTRLMD_N_YRotate_n110?value", "lShldr", FILE_PATH, "/data/t/morphs/jcm.dsf",
              "CTRLMD_N_YRotate_n110", FORMULA_PROPERTY_VALUE);
}

TEST(url_encoded_asset_in_other_file)
{
    check_url(
        "Genesis8Female:/data/DAZ%203D/Genesis%208/Female/Morphs/DAZ%203D/Base%20Correctives/"
        "BaseJointCorrectives.dsf#JCMs%20On?value",
        "Genesis8Female",
        "/data/DAZ 3D/Genesis 8/Female/Morphs/DAZ 3D/Base Correctives/BaseJointCorrectives.dsf",
        "/data/daz 3d/genesis 8/female/morphs/daz 3d/base correctives/basejointcorrectives.dsf",
        "JCMs On", FORMULA_PROPERTY_VALUE);
}

TEST(url_general_scale)
{
    check_url("head:" G8F "#head?scale/general", "head", G8F_PATH, G8F_KEY, "head",
              slot(DSON_GENERAL_SCALE, 0));
    check_url("#head?general_scale", NULL, FILE_PATH, "/data/t/morphs/jcm.dsf", "head",
              slot(DSON_GENERAL_SCALE, 0));
}

TEST(url_without_node_same_file)
{
    check_url("#lThighTwist?rotation/y", NULL, FILE_PATH, "/data/t/morphs/jcm.dsf", "lThighTwist",
              slot(DSON_ROTATION, 1));
}

TEST(url_every_node_channel)
{
    static const char *const names[] = {"center_point", "end_point",   "orientation",
                                        "rotation",     "translation", "scale"};
    static const enum dson_property props[] = {DSON_CENTER_POINT, DSON_END_POINT,
                                               DSON_ORIENTATION,  DSON_ROTATION,
                                               DSON_TRANSLATION,  DSON_SCALE};
    for (int p = 0; p < 6; p++) {
        for (int axis = 0; axis < 3; axis++) {
            char text[80];
            snprintf(text, sizeof text, "#n?%s/%c", names[p], "xyz"[axis]);
            check_url(text, NULL, FILE_PATH, "/data/t/morphs/jcm.dsf", "n", slot(props[p], axis));
        }
    }
}

TEST(url_trailing_value)
{
    check_url("#n?rotation/z/value", NULL, FILE_PATH, "/data/t/morphs/jcm.dsf", "n",
              slot(DSON_ROTATION, 2));
    check_url("#n?scale/general/value", NULL, FILE_PATH, "/data/t/morphs/jcm.dsf", "n",
              slot(DSON_GENERAL_SCALE, 0));
    check_url("#m?value/value", NULL, FILE_PATH, "/data/t/morphs/jcm.dsf", "m",
              FORMULA_PROPERTY_VALUE);
}

TEST(url_other_property_is_kept)
{
    struct formula_url u;
    if (url_ok("lHand:#lHand?extra/studio_node_channels/channels/Visible", &u) == 0) {
        CHECK_INT(u.slot, FORMULA_PROPERTY_OTHER);
        CHECK_STR(u.property, "extra/studio_node_channels/channels/Visible");
        CHECK_STR(u.node, "lHand");
    }
    formula_url_free(&u);
    check_url("#n?rotation/w", NULL, FILE_PATH, "/data/t/morphs/jcm.dsf", "n",
              FORMULA_PROPERTY_OTHER);
}

TEST(url_relative_paths)
{
    check_url("Morphs2/x.dsf#a?value", NULL, "/data/T/Morphs/Morphs2/x.dsf",
              "/data/t/morphs/morphs2/x.dsf", "a", FORMULA_PROPERTY_VALUE);
    check_url("./Other%20One.DSF#a?value", NULL, "/data/T/Morphs/Other One.DSF",
              "/data/t/morphs/other one.dsf", "a", FORMULA_PROPERTY_VALUE);
    check_url("%5Cdata%5CT%5CFig.dsf#a?value", NULL, "/data/T/Fig.dsf", "/data/t/fig.dsf", "a",
              FORMULA_PROPERTY_VALUE);
    check_url("//data//T/./Fig.dsf#a?value", NULL, "/data/T/Fig.dsf", "/data/t/fig.dsf", "a",
              FORMULA_PROPERTY_VALUE);
}

TEST(url_encoded_specials_stay_in_their_part)
{
    check_url("my%3Anode:/data/a%23b.dsf#id%3F1?value", "my:node", "/data/a#b.dsf", "/data/a#b.dsf",
              "id?1", FORMULA_PROPERTY_VALUE);
}

TEST(url_explicit_id_scheme)
{
    check_url("id://Genesis8Female:#x?value", "Genesis8Female", FILE_PATH, "/data/t/morphs/jcm.dsf",
              "x", FORMULA_PROPERTY_VALUE);
}

static void check_bad_url(const char *text)
{
    struct formula_url u;
    struct err err;
    err_init(&err);
    int rc = formula_url_parse(text, FILE_PATH, &u, &err);
    CHECK_MSG(rc == -1, "formula_url_parse(\"%s\") accepted it", text);
    CHECK_MSG(err.kind == ERR_UNPROCESSABLE, "\"%s\": kind %d", text, (int)err.kind);
    CHECK_MSG(strcmp(err.code, "invalid-formula-url") == 0, "\"%s\": code %s", text, err.code);
    CHECK_MSG(strcmp(err.field, text) == 0, "\"%s\": field \"%s\"", text, err.field);
    CHECK(u.path == NULL && u.asset == NULL && u.node == NULL && u.key == NULL);
    formula_url_free(&u);
    err_free(&err);
}

TEST(url_errors)
{
    check_bad_url("");
    check_bad_url("Genesis8Female:" G8F "?value");    /* no '#' */
    check_bad_url("/data/x.dsf?rotation/x");          /* no '#' */
    check_bad_url("Genesis8Female:#?value");          /* empty asset */
    check_bad_url("#abc");                            /* no property */
    check_bad_url("#abc?");                           /* empty property */
    check_bad_url("#a%00b?value");                    /* %00 */
    check_bad_url("#a\tb?value");                     /* control character */
    check_bad_url("#a%01b?value");                    /* encoded control character */
    check_bad_url("n%0A:#a?value");                   /* in the node */
    check_bad_url("/data/x%01.dsf#a?value");          /* in the path */
    check_bad_url("/data/../x.dsf#a?value");          /* path-escape */
    check_bad_url("../x.dsf#a?value");                /* relative escape */
    check_bad_url("/C%3A/x.dsf#a?value");             /* host path */
    check_bad_url("name://@selection/lShldr:?value"); /* name scheme, no '#' */
    check_bad_url("name:/data/x.dsf#a?value");        /* name scheme */
}

TEST(url_text)
{
    struct formula_url u;
    char *text;
    if (url_ok("lShldr:/data/dsond/Demo/DemoFigure.dsf#l_upperarm?rotation/z", &u) == 0) {
        text = formula_url_text(&u);
        CHECK_STR(text, "lShldr:/data/dsond/Demo/DemoFigure.dsf#l_upperarm?rotation/z");
        free(text);
    }
    formula_url_free(&u);
    if (url_ok("Genesis8Female:#JCMs%20On?value/value", &u) == 0) {
        text = formula_url_text(&u);
        CHECK_STR(text, "Genesis8Female:/data/T/Morphs/JCM.dsf#JCMs%20On?value");
        free(text);
    }
    formula_url_free(&u);
    if (url_ok("head:" G8F "#head?general_scale/value", &u) == 0) {
        text = formula_url_text(&u);
        CHECK_STR(text, "head:" G8F "#head?scale/general");
        free(text);
    }
    formula_url_free(&u);
    if (url_ok("#lHand?extra/studio_node_channels/channels/Visible%20Now", &u) == 0) {
        text = formula_url_text(&u);
        CHECK_STR(text, "/data/T/Morphs/JCM.dsf#lHand?extra/studio_node_channels/channels/"
                        "Visible%20Now");
        free(text);
    }
    formula_url_free(&u);
}

TEST(url_text_parses_back_to_the_same_url)
{
    static const char *const texts[] = {
        "my%3Anode:/data/a%23b%20c.dsf#id%3F1%3A2?rotation/y",
        "#a?extra/x%3Fy%23z",
        "Genesis8Female:" G8F "#pJCM?value",
    };
    for (size_t i = 0; i < sizeof texts / sizeof texts[0]; i++) {
        struct formula_url a, b;
        if (url_ok(texts[i], &a) != 0)
            continue;
        char *text = formula_url_text(&a);
        CHECK(text != NULL);
        if (text != NULL && url_ok(text, &b) == 0) {
            CHECK((a.node == NULL) == (b.node == NULL));
            if (a.node != NULL)
                CHECK_STR(b.node, a.node);
            CHECK_STR(b.path, a.path);
            CHECK_STR(b.asset, a.asset);
            CHECK_INT(b.slot, a.slot);
            if (a.property != NULL)
                CHECK_STR(b.property, a.property);
            formula_url_free(&b);
        }
        free(text);
        formula_url_free(&a);
    }
}

TEST(url_free_accepts_null_and_zeroes)
{
    formula_url_free(NULL);
    struct formula_url u;
    if (url_ok("n:#a?extra/x", &u) == 0) {
        formula_url_free(&u);
        CHECK(u.node == NULL && u.path == NULL && u.key == NULL && u.asset == NULL &&
              u.property == NULL && u.slot == 0);
    }
}

TEST(output_url)
{
    struct formula f;
    if (parse_ok("{'output':'lShldr:/data/dsond/Demo/DemoFigure.dsf#l_upperarm?rotation/z',"
                 "'operations':[{'op':'push','val':1}]}",
                 &f) == 0) {
        CHECK_STR(f.output.node, "lShldr");
        CHECK_STR(f.output.path, "/data/dsond/Demo/DemoFigure.dsf");
        CHECK_STR(f.output.key, "/data/dsond/demo/demofigure.dsf");
        CHECK_STR(f.output.asset, "l_upperarm");
        CHECK_INT(f.output.slot, slot(DSON_ROTATION, 2));
        CHECK_INT(f.input_count, 0);
    }
    formula_free(&f);
}

/* ---- validation errors --------------------------------------------------- */

TEST(error_invalid_formula)
{
    check_error("[]", "invalid-formula", PTR);
    check_error("{'operations':[{'op':'push','val':1}]}", "invalid-formula", PTR "/output");
    check_error("{'output':3,'operations':[{'op':'push','val':1}]}", "invalid-formula",
                PTR "/output");
    check_error("{" OUT "}", "invalid-formula", PTR "/operations");
    check_error("{" OUT ",'operations':[]}", "invalid-formula", PTR "/operations");
    check_error("{" OUT ",'operations':{'op':'push'}}", "invalid-formula", PTR "/operations");
    check_error("{" OUT ",'stage':'add','operations':[{'op':'push','val':1}]}", "invalid-formula",
                PTR "/stage");
    check_error("{" OUT ",'stage':1,'operations':[{'op':'push','val':1}]}", "invalid-formula",
                PTR "/stage");
    check_error("{" OUT ",'stage':null,'operations':[{'op':'push','val':1}]}", "invalid-formula",
                PTR "/stage");
}

TEST(error_invalid_formula_url)
{
    check_error("{'output':'/data/x.dsf?value','operations':[{'op':'push','val':1}]}",
                "invalid-formula-url", PTR "/output");
    check_error(F("{'op':'push','val':1},{'op':'push','url':'#a?'},{'op':'add'}"),
                "invalid-formula-url", PTR "/operations/1");
    check_error(F("{'op':'push','url':'/data/../a.dsf#a?value'}"), "invalid-formula-url",
                PTR "/operations/0");
}

TEST(error_unknown_operation)
{
    check_error(F("{'op':'push','val':1},{'op':'pow'}"), "unknown-formula-operation",
                PTR "/operations/1");
    check_error(F("{'op':'push','val':1},{'val':1}"), "unknown-formula-operation",
                PTR "/operations/1");
    check_error(F("3"), "unknown-formula-operation", PTR "/operations/0");
    check_error(F("{'op':'ADD'}"), "unknown-formula-operation", PTR "/operations/0");
}

TEST(error_invalid_push)
{
    check_error(F("{'op':'push'}"), "invalid-formula-push", PTR "/operations/0");
    check_error(F("{'op':'push','val':'1'}"), "invalid-formula-push", PTR "/operations/0");
    check_error(F("{'op':'push','val':null}"), "invalid-formula-push", PTR "/operations/0");
    check_error(F("{'op':'push','val':[1]}"), "invalid-formula-push", PTR "/operations/0");
    check_error(F("{'op':'push','val':[1,2,3]}"), "invalid-formula-push", PTR "/operations/0");
    check_error(F("{'op':'push','val':[1,'2']}"), "invalid-formula-push", PTR "/operations/0");
    check_error(F("{'op':'push','url':5}"), "invalid-formula-push", PTR "/operations/0");
    check_error(F("{'op':'push','url':'#a?value','val':1}"), "invalid-formula-push",
                PTR "/operations/0");
}

TEST(error_stack_underflow)
{
    check_error(F("{'op':'add'}"), "formula-stack-underflow", PTR "/operations/0");
    check_error(F("{'op':'push','val':1},{'op':'sub'}"), "formula-stack-underflow",
                PTR "/operations/1");
    check_error(F("{'op':'neg'}"), "formula-stack-underflow", PTR "/operations/0");
    check_error(F("{'op':'inv'}"), "formula-stack-underflow", PTR "/operations/0");
    check_error(F("{'op':'spline_tcb'}"), "formula-stack-underflow", PTR "/operations/0");
    /* one knot and its count, but no input below them */
    check_error(F("{'op':'push','val':[0,0]},{'op':'push','val':1},{'op':'spline_linear'}"),
                "formula-stack-underflow", PTR "/operations/2");
}

TEST(error_stack_result)
{
    check_error(F("{'op':'push','val':1},{'op':'push','val':2}"), "formula-stack-result",
                PTR "/operations");
    check_error(F(PUSH_X "," PUSH_X "," PUSH_X ",{'op':'add'}"), "formula-stack-result",
                PTR "/operations");
}

TEST(error_invalid_spline)
{
    /* N not a literal whole number >= 1 */
    check_error(
        F(PUSH_X ",{'op':'push','val':[0,0]},{'op':'push','val':1.5},{'op':'spline_linear'}"),
        "invalid-formula-spline", PTR "/operations/3");
    check_error(F(PUSH_X ",{'op':'push','val':[0,0]},{'op':'push','val':0},{'op':'spline_linear'}"),
                "invalid-formula-spline", PTR "/operations/3");
    check_error(
        F(PUSH_X ",{'op':'push','val':[0,0]},{'op':'push','val':-1},{'op':'spline_linear'}"),
        "invalid-formula-spline", PTR "/operations/3");
    check_error(F(PUSH_X ",{'op':'push','val':[0,0]},{'op':'push','val':1},{'op':'push','val':0},"
                         "{'op':'add'},{'op':'spline_linear'}"),
                "invalid-formula-spline", PTR "/operations/5");
    check_error(F(PUSH_X ",{'op':'push','val':[0,0]}," PUSH_X ",{'op':'spline_constant'}"),
                "invalid-formula-spline", PTR "/operations/3");
    check_error(F(PUSH_X ",{'op':'push','val':[0,0]},{'op':'spline_linear'}"),
                "invalid-formula-spline", PTR "/operations/2");
    /* N not matching the knots: fewer, more, or a number among them */
    check_error(F(PUSH_X ",{'op':'push','val':[0,0]},{'op':'push','val':2},{'op':'spline_linear'}"),
                "invalid-formula-spline", PTR "/operations/3");
    check_error(F("{'op':'push','val':[0,0]},{'op':'push','val':2},{'op':'spline_linear'}"),
                "invalid-formula-spline", PTR "/operations/2");
    check_error(F(PUSH_X ",{'op':'push','val':[0,0]},{'op':'push','val':[1,1]},"
                         "{'op':'push','val':1},{'op':'spline_linear'}"),
                "invalid-formula-spline", PTR "/operations/4");
    check_error(F(PUSH_X ",{'op':'push','val':[0,0]},{'op':'push','val':3},"
                         "{'op':'push','val':[1,1]},{'op':'push','val':3},{'op':'spline_linear'}"),
                "invalid-formula-spline", PTR "/operations/5");
    check_error(
        F(PUSH_X ",{'op':'push','val':[0,0]},{'op':'push','val':1e300},{'op':'spline_tcb'}"),
        "invalid-formula-spline", PTR "/operations/3");
    /* [x, y, t, c, b] only under spline_tcb */
    check_error(F(PUSH_X ",{'op':'push','val':[0,0,0,0,0]},{'op':'push','val':1},"
                         "{'op':'spline_linear'}"),
                "invalid-formula-spline", PTR "/operations/3");
    /* a knot anywhere but under a spline */
    check_error(F("{'op':'push','val':[0,0]}"), "invalid-formula-spline", PTR "/operations/0");
    check_error(F(PUSH_X ",{'op':'push','val':[0,0]},{'op':'add'}"), "invalid-formula-spline",
                PTR "/operations/2");
    check_error(F("{'op':'push','val':[0,0]},{'op':'neg'}"), "invalid-formula-spline",
                PTR "/operations/1");
    check_error(F("{'op':'push','val':[0,0]},{'op':'push','val':1}"), "invalid-formula-spline",
                PTR "/operations/0");
    /* the input must be a number, not a knot */
    check_error(F("{'op':'push','val':[5,5]},{'op':'push','val':[0,0]},{'op':'push','val':1},"
                  "{'op':'spline_linear'}"),
                "invalid-formula-spline", PTR "/operations/3");
}

TEST(error_too_long)
{
    size_t n = FORMULA_MAX_OPERATIONS + 1;
    json_t *ops = json_array();
    json_array_append_new(ops, json_pack("{s:s,s:i}", "op", "push", "val", 1));
    for (size_t i = 1; i < n; i++)
        json_array_append_new(ops, json_pack("{s:s}", "op", "neg"));
    json_t *object = json_pack("{s:s,s:o}", "output", "#m?value", "operations", ops);
    struct formula f;
    struct err err;
    err_init(&err);
    CHECK_INT(formula_parse(object, FILE_PATH, PTR, &f, &err), -1);
    CHECK_STR(err.code, "formula-too-long");
    CHECK_INT(err.kind, ERR_UNPROCESSABLE);
    CHECK_STR(err.field, PTR "/operations");
    formula_free(&f);
    err_free(&err);
    /* exactly the limit is fine and runs */
    json_array_remove(ops, 0);
    json_array_set_new(ops, 0, json_pack("{s:s,s:i}", "op", "push", "val", 3));
    CHECK_INT(json_array_size(ops), FORMULA_MAX_OPERATIONS);
    err_init(&err);
    CHECK_INT(formula_parse(object, FILE_PATH, PTR, &f, &err), 0);
    double result = 0;
    CHECK_INT(formula_evaluate(f.ops, f.op_count, NULL, &result), 0);
    CHECK_NEAR(result, -3, 0); /* 1023 negations */
    formula_free(&f);
    err_free(&err);
    json_decref(object);
}

TEST(deepest_stack_allowed)
{
    /* 512 pushes then 511 adds: the stack reaches 512 numbers. */
    json_t *ops = json_array();
    for (int i = 0; i < 512; i++)
        json_array_append_new(ops, json_pack("{s:s,s:i}", "op", "push", "val", 1));
    for (int i = 0; i < 511; i++)
        json_array_append_new(ops, json_pack("{s:s}", "op", "add"));
    json_t *object = json_pack("{s:s,s:o}", "output", "#m?value", "operations", ops);
    struct formula f;
    struct err err;
    err_init(&err);
    CHECK_INT(formula_parse(object, FILE_PATH, NULL, &f, &err), 0);
    CHECK_INT(f.stack_depth, 512);
    double result = 0;
    CHECK_INT(formula_evaluate(f.ops, f.op_count, NULL, &result), 0);
    CHECK_NEAR(result, 512, 0);
    formula_free(&f);
    err_free(&err);
    json_decref(object);
}

TEST(formula_free_accepts_null_and_zeroes)
{
    formula_free(NULL);
    struct formula f;
    if (parse_ok(JCM("spline_tcb"), &f) == 0) {
        formula_free(&f);
        CHECK(f.ops == NULL && f.inputs == NULL && f.op_count == 0 && f.output.path == NULL);
    }
}

/* ---- the cache byte format ----------------------------------------------- */

static void check_same_url(const struct formula_url *a, const struct formula_url *b)
{
    CHECK((a->node == NULL) == (b->node == NULL));
    if (a->node != NULL && b->node != NULL)
        CHECK_STR(b->node, a->node);
    CHECK_STR(b->path, a->path);
    CHECK_STR(b->key, a->key);
    CHECK_STR(b->asset, a->asset);
    CHECK_INT(b->slot, a->slot);
    CHECK((a->property == NULL) == (b->property == NULL));
    if (a->property != NULL && b->property != NULL)
        CHECK_STR(b->property, a->property);
}

static void check_same(const struct formula *a, const struct formula *b)
{
    check_same_url(&a->output, &b->output);
    CHECK_INT(b->stage, a->stage);
    CHECK_INT(b->stack_depth, a->stack_depth);
    CHECK_INT(b->input_count, a->input_count);
    for (size_t i = 0; i < a->input_count && i < b->input_count; i++)
        check_same_url(&a->inputs[i], &b->inputs[i]);
    CHECK_INT(b->op_count, a->op_count);
    for (size_t i = 0; i < a->op_count && i < b->op_count; i++) {
        const struct formula_op *x = &a->ops[i], *y = &b->ops[i];
        CHECK_INT(y->code, x->code);
        if (x->code == FORMULA_OP_PUSH_NUMBER)
            CHECK(y->number == x->number);
        if (x->code == FORMULA_OP_PUSH_INPUT)
            CHECK_INT(y->input, x->input);
        if (x->code >= FORMULA_OP_SPLINE_LINEAR) {
            CHECK_INT(y->knot_count, x->knot_count);
            if (y->knot_count == x->knot_count)
                CHECK(memcmp(y->knots, x->knots, x->knot_count * 5 * sizeof(double)) == 0);
        }
    }
}

/* Everything at once: node, other property, stage, numbers, both knot forms. */
#define RICH                                                                                       \
    "{'output':'lShldr:/data/dsond/Demo/DemoFigure.dsf#l_upperarm?rotation/z','stage':'mult',"     \
    "'operations':["                                                                               \
    "{'op':'push','val':-0.125},"                                                                  \
    "{'op':'push','url':'abdomen2:" G8F "#abdomen2?rotation/x'},"                                  \
    "{'op':'push','val':[0,0]},{'op':'push','val':[10,1,0.5,0.25,-0.5]},"                          \
    "{'op':'push','val':[20,4]},{'op':'push','val':3},{'op':'spline_tcb'},"                        \
    "{'op':'mult'},"                                                                               \
    "{'op':'push','url':'#lHand?extra/studio_node_channels/channels/Visible'},"                    \
    "{'op':'push','val':[0,1]},{'op':'push','val':[1,2]},{'op':'push','val':2},"                   \
    "{'op':'spline_constant'},{'op':'add'},"                                                       \
    "{'op':'push','url':'Morphs2/x.dsf#JCMs%20On?value'},{'op':'inv'},{'op':'sub'}]}"

TEST(encode_decode_round_trip)
{
    static const char *const texts[] = {RICH, JCM("spline_linear"), DS_TCB,
                                        F("{'op':'push','val':0}")};
    for (size_t t = 0; t < sizeof texts / sizeof texts[0]; t++) {
        struct formula f, g;
        unsigned char *bytes = NULL;
        size_t size = 0;
        struct err err;
        err_init(&err);
        memset(&g, 0, sizeof g);
        if (parse_ok(texts[t], &f) == 0) {
            CHECK_INT(formula_encode(&f, &bytes, &size, &err), 0);
            CHECK(size > 0);
            CHECK_MSG(formula_decode(bytes, size, &g, &err) == 0, "decode: %s %s", err.code,
                      err.detail);
            check_same(&f, &g);
            double in[] = {3, 0.5, 7}, r1 = 0, r2 = 1;
            int rc1 = formula_evaluate(f.ops, f.op_count, in, &r1);
            int rc2 = formula_evaluate(g.ops, g.op_count, in, &r2);
            CHECK_INT(rc2, rc1);
            CHECK(r1 == r2);
        }
        free(bytes);
        formula_free(&f);
        formula_free(&g);
        err_free(&err);
    }
}

TEST(encoding_is_compact)
{
    struct formula f;
    unsigned char *bytes = NULL;
    size_t size = 0;
    if (parse_ok(JCM("spline_linear"), &f) == 0 && formula_encode(&f, &bytes, &size, NULL) == 0) {
        /* two urls of ~60 characters, two knots without t/c/b */
        CHECK_MSG(size < 200, "%zu bytes", size);
    }
    free(bytes);
    formula_free(&f);
}

static void check_corrupt(const unsigned char *bytes, size_t size, const char *what)
{
    struct formula g;
    struct err err;
    err_init(&err);
    int rc = formula_decode(bytes, size, &g, &err);
    CHECK_MSG(rc == -1, "%s: decoded", what);
    CHECK_MSG(err.kind == ERR_INTERNAL && strcmp(err.code, "cache-corrupt") == 0, "%s: %d %s", what,
              (int)err.kind, err.code);
    formula_free(&g);
    err_free(&err);
}

TEST(decode_refuses_corrupt_bytes)
{
    struct formula f;
    unsigned char *bytes = NULL;
    size_t size = 0;
    if (parse_ok(RICH, &f) != 0 || formula_encode(&f, &bytes, &size, NULL) != 0) {
        formula_free(&f);
        return;
    }
    check_corrupt(NULL, 0, "NULL");
    check_corrupt(bytes, 0, "empty");
    /* every truncation */
    for (size_t len = 0; len < size; len++) {
        char what[40];
        snprintf(what, sizeof what, "truncated to %zu", len);
        check_corrupt(bytes, len, what);
    }
    /* a trailing byte */
    unsigned char *longer = malloc(size + 1);
    memcpy(longer, bytes, size);
    longer[size] = 0;
    check_corrupt(longer, size + 1, "trailing byte");
    /* a wrong format byte */
    memcpy(longer, bytes, size);
    longer[0] ^= 0x01;
    check_corrupt(longer, size, "format byte");
    /* a stage that does not exist */
    memcpy(longer, bytes, size);
    longer[1] = 7;
    check_corrupt(longer, size, "stage");
    /* a stack depth that the program does not have */
    memcpy(longer, bytes, size);
    longer[2] = (unsigned char)(longer[2] + 1);
    check_corrupt(longer, size, "depth");
    free(longer);
    /* Every single-byte change either decodes into something that runs
     * within bounds or is refused; none may crash (the sanitizers watch). */
    unsigned char *copy = malloc(size);
    for (size_t i = 0; i < size; i++) {
        for (int flip = 1; flip < 256; flip <<= 1) {
            memcpy(copy, bytes, size);
            copy[i] ^= (unsigned char)flip;
            struct formula g;
            struct err err;
            err_init(&err);
            if (formula_decode(copy, size, &g, &err) == 0) {
                double in[8] = {1, 2, 3, 4, 5, 6, 7, 8}, result;
                if (g.input_count <= 8)
                    (void)formula_evaluate(g.ops, g.op_count, in, &result);
            } else {
                CHECK_STR(err.code, "cache-corrupt");
            }
            formula_free(&g);
            err_free(&err);
        }
    }
    free(copy);
    free(bytes);
    formula_free(&f);
}

TEST(decode_refuses_bad_input_index)
{
    /* Hand-written: format, sum, depth 1, output "#a?value" in /f, no
     * inputs, one op PUSH_INPUT 0: an input that is not there. */
    static const unsigned char bytes[] = {0xF1, 0, 1, 0, 1, 2, '/', 'f', 1, 'a', 0, 1, 1, 0};
    check_corrupt(bytes, sizeof bytes, "input index");
    /* the same with PUSH_NUMBER 0.0 is fine */
    static const unsigned char good[] = {0xF1, 0, 1, 0, 1, 2, '/', 'f', 1, 'a', 0,
                                         1,    0, 0, 0, 0, 0, 0,   0,   0, 0};
    struct formula g;
    struct err err;
    err_init(&err);
    CHECK_INT(formula_decode(good, sizeof good, &g, &err), 0);
    CHECK_STR(g.output.path, "/f");
    CHECK_STR(g.output.asset, "a");
    CHECK_INT(g.output.slot, FORMULA_PROPERTY_VALUE);
    formula_free(&g);
    err_free(&err);
}

TEST(decode_refuses_unsorted_knots_and_nan)
{
    struct formula f;
    unsigned char *bytes = NULL;
    size_t size = 0;
    if (parse_ok(F("{'op':'push','val':1},{'op':'push','val':[1,0]},{'op':'push','val':[2,0]},"
                   "{'op':'push','val':2},{'op':'spline_linear'}"),
                 &f) == 0 &&
        formula_encode(&f, &bytes, &size, NULL) == 0) {
        /* the last 32 bytes are the knots x1 y1 x2 y2: swap x1 and x2 */
        unsigned char *copy = malloc(size);
        memcpy(copy, bytes, size);
        memcpy(copy + size - 32, bytes + size - 16, 8);
        memcpy(copy + size - 16, bytes + size - 32, 8);
        check_corrupt(copy, size, "unsorted");
        /* y2 = NaN */
        double nan_value = NAN;
        memcpy(copy, bytes, size);
        memcpy(copy + size - 8, &nan_value, 8);
        check_corrupt(copy, size, "nan");
        free(copy);
    }
    free(bytes);
    formula_free(&f);
}

TEST(encode_refuses_what_parse_cannot_make)
{
    struct formula f;
    memset(&f, 0, sizeof f);
    unsigned char *bytes = NULL;
    size_t size = 0;
    struct err err;
    err_init(&err);
    CHECK_INT(formula_encode(&f, &bytes, &size, &err), -1);
    CHECK_INT(err.kind, ERR_INTERNAL);
    CHECK(bytes == NULL);
    err_free(&err);
}

/* Decoding many times gives the same formula each time, and frees all it
 * took (ASan tells): how fast is bench_core's business, not a test's. */
static void decode_many_times(const char *text)
{
    struct formula f;
    unsigned char *bytes = NULL, *again = NULL;
    size_t size = 0, again_size = 0;
    if (parse_ok(text, &f) != 0 || formula_encode(&f, &bytes, &size, NULL) != 0) {
        formula_free(&f);
        return;
    }
    for (int i = 0; i < 20000; i++) {
        struct formula g;
        if (formula_decode(bytes, size, &g, NULL) != 0) {
            CHECK(0);
            break;
        }
        if (i == 19999) {
            CHECK_INT(formula_encode(&g, &again, &again_size, NULL), 0);
            CHECK_INT(again_size, size);
            CHECK(again != NULL && memcmp(again, bytes, size) == 0);
        }
        formula_free(&g);
    }
    free(again);
    free(bytes);
    formula_free(&f);
}

TEST(decode_many_times_gives_the_same_formula)
{
    decode_many_times(JCM("spline_tcb"));
    decode_many_times(RICH);
}

TEST(evaluate_many_times_gives_the_same_values)
{
    struct formula f;
    if (parse_ok(DS_TCB, &f) != 0) {
        formula_free(&f);
        return;
    }
    /* The DAZ Studio numbers hold on every pass, not only the first. */
    static const double x[] = {30, 60, 90, 120, 150};
    static const double want[] = {0.3268, 0.8778, 1.1039, 0.8051, 0.0335};
    for (int i = 0; i < 100000; i++) {
        double in[] = {x[i % 5]}, result = 0;
        if (formula_evaluate(f.ops, f.op_count, in, &result) != 0 ||
            fabs(result - want[i % 5]) > 5e-5) {
            CHECK_MSG(0, "pass %d: f(%g) = %g, want %g", i, x[i % 5], result, want[i % 5]);
            break;
        }
    }
    formula_free(&f);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "formula");
}
