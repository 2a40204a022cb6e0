/*
 * test_rig: modifiers and formulas through real transform queries (the
 * core API: ingest, then query_transforms, which compiles a rig per
 * query), against numbers computed by hand in the comments.
 *
 * The figure used by most tests, /data/rig/Fig.dsf (FIG below):
 *
 *   Fig (figure, origin)
 *   +- A  bone, center (0,100,0)
 *   |  +- B  bone, center (0,150,0)
 *   |     +- C  bone, center (0,200,0)
 *   +- K  bone, center (50,100,0), own rotation/z 10 and rotation/x 10
 *      |      (rotation/x clamped to [-30, 30])
 *      +- L  bone, center (50,150,0)
 *
 * A child's world position is parent.position + parent.rotation *
 * (child.center - parent.center) (all scales are 1), so with A turned by
 * a about z, B is at (-50 sin a, 100 + 50 cos a, 0), and C (B turned by b
 * about z too) at B + (-50 sin(a+b), 50 cos(a+b), 0).
 *
 * Documents are written with ' for " (dq turns them back); no id has a quote.
 */
#define _GNU_SOURCE
#include <jansson.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cache.h"
#include "fixture.h"
#include "harness.h"
#include "ingest.h"
#include "query.h"

#define PI  3.14159265358979323846
#define DEG (PI / 180.0)

#define FIG       "/data/rig/Fig.dsf"
#define FIGURE    FIG "#Fig"
#define MORPH     "/data/rig/Morphs/Dials.dsf"
#define MORPH_KEY "/data/rig/morphs/dials.dsf"

/* ---- documents --------------------------------------------------------- */

static const char fig_text[] =
    "{'file_version':'0.6.0.0','asset_info':{'id':'" FIG "','type':'figure'},'node_library':["
    "{'id':'Fig','type':'figure'},"
    "{'id':'A','type':'bone','parent':'#Fig','center_point':[{'id':'y','value':100}]},"
    "{'id':'B','type':'bone','parent':'#A','center_point':[{'id':'y','value':150}]},"
    "{'id':'C','type':'bone','parent':'#B','center_point':[{'id':'y','value':200}]},"
    "{'id':'K','type':'bone','parent':'#Fig',"
    " 'center_point':[{'id':'x','value':50},{'id':'y','value':100}],"
    " 'rotation':[{'id':'x','value':10,'min':-30,'max':30,'clamped':true},"
    "  {'id':'z','value':10}]},"
    "{'id':'L','type':'bone','parent':'#K',"
    " 'center_point':[{'id':'x','value':50},{'id':'y','value':150}]}]}";

#define MORPH_HEAD "{'file_version':'0.6.0.0','asset_info':{'type':'modifier'},'modifier_library':["
#define MORPH_TAIL "]}"
#define ON_FIG     "'parent':'" FIGURE "'"
/* A float dial on the figure, not clamped (its range is wide anyway). */
#define DIAL(id, formulas)                                                                         \
    "{'id':'" id "'," ON_FIG ",'channel':{'id':'value','type':'float','value':0,"                  \
    "'min':-1000,'max':1000},'formulas':[" formulas "]}"
#define FORMULA(output, ops) "{'output':'" output "','operations':[" ops "]}"
#define MULT(output, ops)    "{'output':'" output "','stage':'mult','operations':[" ops "]}"
#define PUSH(url)            "{'op':'push','url':'" url "'}"
#define VAL(v)               "{'op':'push','val':" #v "}"
#define KNOT(x, y)           "{'op':'push','val':[" #x "," #y "]}"
#define OP(name)             "{'op':'" name "'}"
/* Formula URLs: a bone channel of the figure, a dial of the same file. */
#define BONE(id, property) id ":" FIG "#" id "?" property
#define DIAL_URL(id)       "Fig:#" id "?value"

/* An ingest that must fail: its error in *err (the caller frees). */
static int ingest_refused(struct fixture *f, const char *path, const char *text, struct err *err)
{
    char *doc = fixture_quotes(text);
    json_t *answer = NULL;
    enum cache_store_status status;
    int rc = ingest_upload(f->cache, &f->limits, path, (const unsigned char *)doc, strlen(doc),
                           &answer, &status, err);
    if (rc == 0)
        harness_fail(__FILE__, __LINE__, "ingest of %s accepted: %s", path, doc);
    json_decref(answer);
    free(doc);
    return rc;
}

static json_t *request(const char *text)
{
    char *copy = fixture_quotes(text);
    json_error_t error;
    json_t *value = json_loads(copy, 0, &error);
    if (value == NULL)
        harness_fail(__FILE__, __LINE__, "bad request text %s: %s", copy, error.text);
    free(copy);
    return value;
}

static json_t *ask(struct fixture *f, const char *text)
{
    json_t *r = request(text);
    return r != NULL ? fixture_query(f, r) : NULL;
}

/* A query that must fail: its error in *err. */
static void ask_refused(struct fixture *f, const char *text, struct err *err)
{
    json_t *r = request(text), *answer = NULL;
    if (r != NULL && query_transforms(f->cache, &f->limits, r, &answer, err) == 0)
        harness_fail(__FILE__, __LINE__, "query %s answered", text);
    json_decref(answer);
    json_decref(r);
}

/* The figure with `channels` (text of an object's members) and include values. */
static json_t *ask_values(struct fixture *f, const char *channels)
{
    char *text = NULL;
    if (asprintf(&text, "{'figure':'" FIGURE "','channels':{%s},'include':['values']}", channels) <
        0)
        return NULL;
    json_t *answer = ask(f, text);
    free(text);
    return answer;
}

/* values.PROPERTY[axis] of node `id` (axis ignored for general_scale). */
static double value_of(const json_t *answer, const char *id, const char *property, int axis)
{
    const json_t *entry = fixture_entry(answer, id);
    json_t *values = json_object_get(entry, "values");
    json_t *v = json_object_get(values, property);
    if (json_is_array(v))
        v = json_array_get(v, (size_t)axis);
    if (!json_is_number(v)) {
        harness_fail(__FILE__, __LINE__, "no values.%s of %s", property, id);
        return NAN;
    }
    return json_number_value(v);
}

static double pos(const json_t *answer, const char *id, int axis)
{
    return fixture_coordinate(answer, id, axis);
}

/* The answer's "modifiers" entry of `uri` for figure `figure` (any when NULL). */
static const json_t *dial_entry(const json_t *answer, const char *uri, const char *figure)
{
    size_t i;
    json_t *entry;
    json_array_foreach(json_object_get(answer, "modifiers"), i, entry)
    {
        const char *u = json_string_value(json_object_get(entry, "uri"));
        const char *fig = json_string_value(json_object_get(entry, "figure"));
        if (u != NULL && strcmp(u, uri) == 0 &&
            (figure == NULL || (fig != NULL && strcmp(fig, figure) == 0)))
            return entry;
    }
    return NULL;
}

/* A dial's final value as the answer lists it: 0 when it is not listed
 * (dials at 0 are not), NAN when the answer has no "modifiers" at all. */
static double dial(const json_t *answer, const char *uri)
{
    if (!json_is_array(json_object_get(answer, "modifiers"))) {
        harness_fail(__FILE__, __LINE__, "the answer has no modifiers list");
        return NAN;
    }
    const json_t *entry = dial_entry(answer, uri, NULL);
    return entry != NULL ? json_number_value(json_object_get(entry, "value")) : 0.0;
}

static bool listed(const json_t *list, const char *text)
{
    size_t i;
    json_t *entry;
    json_array_foreach(list, i, entry)
    {
        if (json_is_string(entry) && strcmp(json_string_value(entry), text) == 0)
            return true;
    }
    return false;
}

/* Whether warning output `text` names FILE#ASSET?PROPERTY (`target`),
 * with or without a NODE: prefix. */
static bool names_output(const char *text, const char *target)
{
    if (text == NULL)
        return false;
    size_t n = strlen(text), m = strlen(target);
    return n >= m && strcmp(text + n - m, target) == 0 && (n == m || text[n - m - 1] == ':');
}

static size_t count_of(const json_t *answer, const char *member)
{
    return json_array_size(json_object_get(answer, member));
}

/* A fresh cache with the figure and MORPH holding `modifiers` (entries of
 * a modifier_library, with '). */
static void open_with(struct fixture *f, const char *modifiers)
{
    fixture_open(f);
    fixture_ingest_quoted(f, FIG, fig_text);
    char *text = NULL;
    if (asprintf(&text, MORPH_HEAD "%s" MORPH_TAIL, modifiers) >= 0) {
        fixture_ingest_quoted(f, MORPH, text);
        free(text);
    }
}

/* ---- each operation through a query ----------------------------------- */

/*
 * Dial D drives A?rotation/z with `operations`; D is set to `d` by the
 * request. Returns A's final rotation/z as `values` reports it, and checks
 * that the transform agrees: B at (-50 sin a, 100 + 50 cos a, 0), and that
 * D is listed with its value.
 */
static double through_a(const char *operations, double d)
{
    struct fixture f;
    char modifier[2048], channels[64];
    snprintf(modifier, sizeof modifier,
             DIAL("D", "{'output':'" BONE("A", "rotation/z") "','operations':[%s]}"), operations);
    open_with(&f, modifier);
    snprintf(channels, sizeof channels, "'D?value':%.17g", d);
    json_t *answer = ask_values(&f, channels);
    double a = value_of(answer, "A", "rotation", 2);
    CHECK_NEAR(pos(answer, "B", 0), -50 * sin(a * DEG), 1e-9);
    CHECK_NEAR(pos(answer, "B", 1), 100 + 50 * cos(a * DEG), 1e-9);
    CHECK_NEAR(dial(answer, MORPH "#D"), d, 0);
    const json_t *entry = dial_entry(answer, MORPH "#D", NULL);
    if (d != 0) {
        CHECK_STR(json_string_value(json_object_get(entry, "name")), "D");
        CHECK_STR(json_string_value(json_object_get(entry, "figure")), FIGURE);
    } else {
        CHECK(entry == NULL); /* dials at 0 are not listed */
    }
    CHECK_INT(count_of(answer, "warnings"), 0);
    CHECK_INT(count_of(answer, "unmatched"), 0);
    json_decref(answer);
    fixture_close(&f);
    return a;
}

TEST(operation_add)
{
    /* D + 5 with D = 2. */
    CHECK_NEAR(through_a(PUSH(DIAL_URL("D")) "," VAL(5) "," OP("add"), 2), 7, 0);
}

TEST(operation_sub_takes_the_top_from_the_one_below)
{
    /* push D, push 5, sub: D - 5 = -3 with D = 2 (5 - D would be 3). */
    CHECK_NEAR(through_a(PUSH(DIAL_URL("D")) "," VAL(5) "," OP("sub"), 2), -3, 0);
    CHECK_NEAR(through_a(VAL(5) "," PUSH(DIAL_URL("D")) "," OP("sub"), 2), 3, 0);
}

TEST(operation_mult)
{
    /* D * 5 with D = 2; a dial of 0 gives 0. */
    CHECK_NEAR(through_a(PUSH(DIAL_URL("D")) "," VAL(5) "," OP("mult"), 2), 10, 0);
    CHECK_NEAR(through_a(PUSH(DIAL_URL("D")) "," VAL(5) "," OP("mult"), 0), 0, 0);
}

TEST(operation_div_divides_the_one_below_by_the_top)
{
    /* push D, push 4, div: D / 4 = 0.5 with D = 2 (4 / D would be 2). */
    CHECK_NEAR(through_a(PUSH(DIAL_URL("D")) "," VAL(4) "," OP("div"), 2), 0.5, 0);
    CHECK_NEAR(through_a(VAL(4) "," PUSH(DIAL_URL("D")) "," OP("div"), 2), 2, 0);
}

TEST(operation_inv)
{
    /* 1 / D with D = 4. */
    CHECK_NEAR(through_a(PUSH(DIAL_URL("D")) "," OP("inv"), 4), 0.25, 0);
}

TEST(operation_neg)
{
    /* -D with D = 2, and -(D * 45) = -90: B at (50, 100, 0). */
    CHECK_NEAR(through_a(PUSH(DIAL_URL("D")) "," OP("neg"), 2), -2, 0);
    CHECK_NEAR(through_a(PUSH(DIAL_URL("D")) "," VAL(45) "," OP("mult") "," OP("neg"), 2), -90, 0);
}

TEST(push_val_zero_and_a_formula_of_literals)
{
    /* [2, 3, sub] = -1 (formulas.md 7.12), [0, D, add] = D. */
    CHECK_NEAR(through_a(VAL(2) "," VAL(3) "," OP("sub"), 1), -1, 0);
    CHECK_NEAR(through_a(VAL(0) "," PUSH(DIAL_URL("D")) "," OP("add"), 7), 7, 0);
}

/* ---- stages, own values, clamping -------------------------------------- */

/*
 * K's rotation/z has its own value 10. D adds 5 per unit (sum); E, whose
 * own value is 1, multiplies (mult); F adds 2 per unit and multiplies by
 * F + 1; G multiplies A's rotation/z, whose own value is 0. So
 * K = (10 + 5 D + 2 F) * E * (F + 1).
 */
static const char stages[] = DIAL(
    "D",
    FORMULA(
        BONE("K", "rotation/z"),
        PUSH(DIAL_URL("D")) "," VAL(5) "," OP(
            "mult"))) ",{'id':'E'," ON_FIG
                      ",'channel':{'id':'value','type':'float','value':1,'min':-10,'max':10},"
                      " 'formulas':[" MULT(
                          BONE("K", "rotation/z"),
                          PUSH(DIAL_URL(
                              "E"))) "]}"
                                     "," DIAL(
                                         "F",
                                         FORMULA(
                                             BONE("K", "rotation/z"),
                                             PUSH(DIAL_URL("F")) "," VAL(2) "," OP(
                                                 "mult")) "," MULT(BONE("K", "rotation/z"),
                                                                   PUSH(DIAL_URL("F")) "," VAL(1) "," OP(
                                                                       "add"))) "," DIAL("G",
                                                                                         MULT(
                                                                                             BONE(
                                                                                                 "A",
                                                                                                 "r"
                                                                                                 "o"
                                                                                                 "t"
                                                                                                 "a"
                                                                                                 "t"
                                                                                                 "i"
                                                                                                 "o"
                                                                                                 "n"
                                                                                                 "/"
                                                                                                 "z"),
                                                                                             PUSH(DIAL_URL(
                                                                                                 "G"))));

/* L, 50 above K, with K turned by its own 10 about x and then by k about
 * z (rotation order XYZ: R = Rz Ry Rx): K + Rz(k) (0, 50 cos 10, 50 sin 10). */
static void check_l(const json_t *answer, double k)
{
    double c10 = cos(10 * DEG), s10 = sin(10 * DEG);
    CHECK_NEAR(pos(answer, "L", 0), 50 - 50 * c10 * sin(k * DEG), 1e-9);
    CHECK_NEAR(pos(answer, "L", 1), 100 + 50 * c10 * cos(k * DEG), 1e-9);
    CHECK_NEAR(pos(answer, "L", 2), 50 * s10, 1e-9);
}

TEST(sum_stage_adds_to_the_own_value)
{
    struct fixture f;
    open_with(&f, stages);
    /* (10 + 5*2) * 1 * 1 = 20 */
    json_t *answer = ask_values(&f, "'D?value':2");
    CHECK_NEAR(value_of(answer, "K", "rotation", 2), 20, 1e-12);
    check_l(answer, 20);
    json_decref(answer);
    /* Nothing set: the own value, 10. */
    answer = ask_values(&f, "");
    CHECK_NEAR(value_of(answer, "K", "rotation", 2), 10, 1e-12);
    check_l(answer, 10);
    json_decref(answer);
    fixture_close(&f);
}

TEST(mult_stage_multiplies_own_plus_sums)
{
    struct fixture f;
    open_with(&f, stages);
    /* 10 * 3 = 30 */
    json_t *answer = ask_values(&f, "'E?value':3");
    CHECK_NEAR(value_of(answer, "K", "rotation", 2), 30, 1e-12);
    check_l(answer, 30);
    json_decref(answer);
    /* Sum and mult on one output: (10 + 10) * 3 = 60. */
    answer = ask_values(&f, "'D?value':2,'E?value':3");
    CHECK_NEAR(value_of(answer, "K", "rotation", 2), 60, 1e-12);
    check_l(answer, 60);
    json_decref(answer);
    /* Two of each: (10 + 10 + 2) * 3 * 2 = 132. */
    answer = ask_values(&f, "'D?value':2,'E?value':3,'F?value':1");
    CHECK_NEAR(value_of(answer, "K", "rotation", 2), 132, 1e-12);
    check_l(answer, 132);
    json_decref(answer);
    /* E = 0: the product is 0, whatever the sums. */
    answer = ask_values(&f, "'D?value':2,'E?value':0");
    CHECK_NEAR(value_of(answer, "K", "rotation", 2), 0, 0);
    check_l(answer, 0);
    json_decref(answer);
    /* A mult formula alone on a channel whose own value is 0: 0 * 5 = 0. */
    answer = ask_values(&f, "'G?value':5");
    CHECK_NEAR(value_of(answer, "A", "rotation", 2), 0, 0);
    json_decref(answer);
    /* ... and with a request value as its own: 4 * 5 = 20. */
    answer = ask_values(&f, "'G?value':5,'A?rotation/z':4");
    CHECK_NEAR(value_of(answer, "A", "rotation", 2), 20, 0);
    json_decref(answer);
    fixture_close(&f);
}

TEST(a_request_value_replaces_the_own_value_and_formulas_add_to_it)
{
    struct fixture f;
    open_with(&f, stages);
    /* K?rotation/z = 4 in place of 10: (4 + 5*2) * 1 = 14; times E = 2: 28. */
    json_t *answer = ask_values(&f, "'K?rotation/z':4,'D?value':2");
    CHECK_NEAR(value_of(answer, "K", "rotation", 2), 14, 1e-12);
    check_l(answer, 14);
    CHECK_INT(count_of(answer, "clamped"), 0);
    json_decref(answer);
    answer = ask_values(&f, "'K?rotation/z':4,'D?value':2,'E?value':2");
    CHECK_NEAR(value_of(answer, "K", "rotation", 2), 28, 1e-12);
    json_decref(answer);
    fixture_close(&f);
}

TEST(own_value_plus_a_formula)
{
    struct fixture f;
    open_with(&f, DIAL("D", FORMULA(BONE("K", "rotation/z"),
                                    PUSH(DIAL_URL("D")) "," VAL(20) "," OP("mult"))));
    /* K's own 10 + 20 * 0.5 = 20; at D = 0 the own 10 alone. */
    json_t *answer = ask_values(&f, "'D?value':0.5");
    CHECK_NEAR(value_of(answer, "K", "rotation", 2), 20, 1e-12);
    check_l(answer, 20);
    json_decref(answer);
    answer = ask_values(&f, "");
    CHECK_NEAR(value_of(answer, "K", "rotation", 2), 10, 0);
    check_l(answer, 10);
    /* Nothing is set: no dial is listed. */
    CHECK_INT(count_of(answer, "modifiers"), 0);
    json_decref(answer);
    fixture_close(&f);
}

/* K's rotation/x (own 10, clamped to [-30, 30]) driven by D * 50; dial CD
 * (clamped to its default [0, 1]) drives A's rotation/z by 10 per unit. */
static const char clamps[] = DIAL(
    "D", FORMULA(BONE("K", "rotation/x"),
                 PUSH(DIAL_URL("D")) "," VAL(50) "," OP(
                     "mult"))) ",{'id':'CD'," ON_FIG
                               ",'channel':{'id':'value','type':'float','value':0,'clamped':true},"
                               " 'formulas':[" FORMULA(
                                   BONE("A", "rotation/z"),
                                   PUSH(DIAL_URL("CD")) "," VAL(10) "," OP("mult")) "]}";

TEST(the_final_value_is_clamped)
{
    struct fixture f;
    open_with(&f, clamps);
    /* 10 + 50 = 60, held to 30; 10 - 50 = -40, held to -30. */
    json_t *answer = ask_values(&f, "'D?value':1");
    CHECK_NEAR(value_of(answer, "K", "rotation", 0), 30, 0);
    /* Only supplied keys are listed as held; D itself was not. */
    CHECK_INT(count_of(answer, "clamped"), 0);
    json_decref(answer);
    answer = ask_values(&f, "'D?value':-1");
    CHECK_NEAR(value_of(answer, "K", "rotation", 0), -30, 0);
    json_decref(answer);
    /* Within the limits nothing is held: 10 + 50 * 0.2 = 20. */
    answer = ask_values(&f, "'D?value':0.2");
    CHECK_NEAR(value_of(answer, "K", "rotation", 0), 20, 1e-12);
    json_decref(answer);
    /* "clamp": false lifts it: 60. */
    answer = ask(&f, "{'figure':'" FIGURE "','channels':{'D?value':1},'clamp':false,"
                     "'include':['values']}");
    CHECK_NEAR(value_of(answer, "K", "rotation", 0), 60, 0);
    CHECK_INT(count_of(answer, "clamped"), 0);
    json_decref(answer);
    /* A supplied value on the driven channel: 25 + 50 = 75, held to 30 and listed. */
    answer = ask_values(&f, "'K?rotation/x':25,'D?value':1");
    CHECK_NEAR(value_of(answer, "K", "rotation", 0), 30, 0);
    CHECK_INT(count_of(answer, "clamped"), 1);
    json_t *held = json_array_get(json_object_get(answer, "clamped"), 0);
    CHECK_STR(json_string_value(json_object_get(held, "key")), "K?rotation/x");
    CHECK_STR(json_string_value(json_object_get(held, "uri")), FIG "#K");
    CHECK_STR(json_string_value(json_object_get(held, "property")), "rotation/x");
    CHECK_NEAR(json_number_value(json_object_get(held, "value")), 30, 0);
    CHECK_NEAR(json_number_value(json_object_get(held, "min")), -30, 0);
    CHECK_NEAR(json_number_value(json_object_get(held, "max")), 30, 0);
    json_decref(answer);
    fixture_close(&f);
}

TEST(a_clamped_dial_is_held_before_formulas_read_it)
{
    struct fixture f;
    open_with(&f, clamps);
    /* CD = 2 is held to 1 (its default max): A turns 10, and the key is listed. */
    json_t *answer = ask_values(&f, "'CD?value':2");
    CHECK_NEAR(value_of(answer, "A", "rotation", 2), 10, 0);
    CHECK_NEAR(dial(answer, MORPH "#CD"), 1, 0);
    CHECK_INT(count_of(answer, "clamped"), 1);
    json_t *held = json_array_get(json_object_get(answer, "clamped"), 0);
    CHECK_STR(json_string_value(json_object_get(held, "key")), "CD?value");
    CHECK_STR(json_string_value(json_object_get(held, "uri")), MORPH "#CD");
    CHECK_STR(json_string_value(json_object_get(held, "property")), "value");
    CHECK_NEAR(json_number_value(json_object_get(held, "requested")), 2, 0);
    CHECK_NEAR(json_number_value(json_object_get(held, "value")), 1, 0);
    CHECK_NEAR(json_number_value(json_object_get(held, "min")), 0, 0);
    CHECK_NEAR(json_number_value(json_object_get(held, "max")), 1, 0);
    json_decref(answer);
    /* -0.5 is held to 0. */
    answer = ask_values(&f, "'CD?value':-0.5");
    CHECK_NEAR(value_of(answer, "A", "rotation", 2), 0, 0);
    CHECK_INT(count_of(answer, "clamped"), 1);
    json_decref(answer);
    /* Without clamping: 20, nothing listed. */
    answer = ask(&f, "{'figure':'" FIGURE "','channels':{'CD?value':2},'clamp':false,"
                     "'include':['values']}");
    CHECK_NEAR(value_of(answer, "A", "rotation", 2), 20, 0);
    CHECK_NEAR(dial(answer, MORPH "#CD"), 2, 0);
    CHECK_INT(count_of(answer, "clamped"), 0);
    json_decref(answer);
    fixture_close(&f);
}

/* ---- splines ------------------------------------------------------------ */

/*
 * Corrective S follows A's rotation/z through `spline` (the push of x is
 * first, then knots, N and the operation) and turns C by 10 * S about x.
 * Returns S at A?rotation/z = x, checking C's rotation/x = 10 S.
 */
static double spline_at(const char *spline, double x)
{
    struct fixture f;
    char modifiers[4096], channels[64];
    snprintf(modifiers, sizeof modifiers,
             "{'id':'S'," ON_FIG ",'channel':{'id':'value','type':'float','value':0},"
             " 'formulas':[{'output':'" DIAL_URL("S") "','operations':[" PUSH(
                 BONE("A", "rotation/z")) ",%s]}," FORMULA(BONE("C", "rotation/x"),
                                                           PUSH(DIAL_URL("S")) "," VAL(10) "," OP(
                                                               "mult")) "]}",
             spline);
    open_with(&f, modifiers);
    snprintf(channels, sizeof channels, "'A?rotation/z':%.17g", x);
    json_t *answer = ask_values(&f, channels);
    double s = dial(answer, MORPH "#S");
    CHECK_NEAR(value_of(answer, "C", "rotation", 0), 10 * s, 1e-12);
    CHECK_INT(count_of(answer, "warnings"), 0);
    json_decref(answer);
    fixture_close(&f);
    return s;
}

TEST(spline_linear)
{
    /* Knots (0,0) (90,1) (180,0.5): straight lines between, the end values
     * outside. 45 -> 0.5; 135 -> 1 - 0.5/2 = 0.75. */
    const char *spline =
        KNOT(0, 0) "," KNOT(90, 1) "," KNOT(180, 0.5) "," VAL(3) "," OP("spline_linear");
    CHECK_NEAR(spline_at(spline, -10), 0, 0);
    CHECK_NEAR(spline_at(spline, 45), 0.5, 1e-12);
    CHECK_NEAR(spline_at(spline, 90), 1, 1e-12);
    CHECK_NEAR(spline_at(spline, 135), 0.75, 1e-12);
    CHECK_NEAR(spline_at(spline, 200), 0.5, 0);
}

TEST(spline_constant)
{
    /* Knots (0,0) (30,1) (60,2): the y of the last knot at or below x. */
    const char *spline =
        KNOT(0, 0) "," KNOT(30, 1) "," KNOT(60, 2) "," VAL(3) "," OP("spline_constant");
    CHECK_NEAR(spline_at(spline, -5), 0, 0);
    CHECK_NEAR(spline_at(spline, 29), 0, 0);
    CHECK_NEAR(spline_at(spline, 30), 1, 0);
    CHECK_NEAR(spline_at(spline, 45), 1, 0);
    CHECK_NEAR(spline_at(spline, 60), 2, 0);
    CHECK_NEAR(spline_at(spline, 100), 2, 0);
}

TEST(spline_tcb_matches_daz_studio)
{
    /*
     * formulas.md 7.5: knots (0,0) (70,1) (110,1) (155.5,0) written as DS
     * writes them, [x, y, t, c, b]. Per segment a cubic Hermite; the slope at
     * an inner knot is (y[i+1] - y[i-1]) / (x[i+1] - x[i-1]), 0 at the ends:
     * m1 = 1/110, m2 = -1/85.5. At x = 30 (segment 0-70, t = 3/7):
     * h01 = -2t^3 + 3t^2 = 135/343, h11 = t^3 - t^2 = -36/343, so
     * S = 135/343 - (36/343)(70/110) = 135/343 - 252/3773 = 0.32680.
     */
    const char *spline =
        "{'op':'push','val':[0,0,0,0,0]},{'op':'push','val':[70,1,0,0,0]},"
        "{'op':'push','val':[110,1,0,0,0]},{'op':'push','val':[155.5,0,0,0,0]}," VAL(4) "," OP(
            "spline_tcb");
    CHECK_NEAR(spline_at(spline, 30), 135.0 / 343 - 252.0 / 3773, 1e-12);
    /* The Daz Studio numbers, to their 4 decimals. */
    CHECK_NEAR(spline_at(spline, 30), 0.3268, 5e-5);
    CHECK_NEAR(spline_at(spline, 60), 0.8778, 5e-5);
    CHECK_NEAR(spline_at(spline, 90), 1.1039, 5e-5);
    CHECK_NEAR(spline_at(spline, 120), 0.8051, 5e-5);
    CHECK_NEAR(spline_at(spline, 150), 0.0335, 5e-5);
    /* At the knots, and past the ends. */
    CHECK_NEAR(spline_at(spline, 0), 0, 1e-12);
    CHECK_NEAR(spline_at(spline, 70), 1, 1e-12);
    CHECK_NEAR(spline_at(spline, 110), 1, 1e-12);
    CHECK_NEAR(spline_at(spline, 200), 0, 0);
    CHECK_NEAR(spline_at(spline, -40), 0, 0);
}

TEST(spline_tcb_two_knots)
{
    /* formulas.md 7.4: (90,0) (155,1), both slopes 0 (end knots): at
     * 106.25, t = 0.25, h01 = -2/64 + 3/16 = 0.15625; 122.5 is the middle. */
    const char *spline = KNOT(90, 0) "," KNOT(155, 1) "," VAL(2) "," OP("spline_tcb");
    CHECK_NEAR(spline_at(spline, 80), 0, 0);
    CHECK_NEAR(spline_at(spline, 106.25), 0.15625, 1e-12);
    CHECK_NEAR(spline_at(spline, 122.5), 0.5, 1e-12);
    CHECK_NEAR(spline_at(spline, 170), 1, 0);
}

/* ---- what formulas do to a figure --------------------------------------- */

TEST(a_shape_dial_moves_centers_and_the_joints_below)
{
    struct fixture f;
    /* formulas.md 7.9, and C below B moved by the same dial: M moves B's
     * center 10 and C's 20 up per unit, and B's end point (which moves
     * nothing). */
    open_with(
        &f,
        DIAL("M",
             FORMULA(BONE("B", "center_point/y"),
                     PUSH(DIAL_URL("M")) "," VAL(10) "," OP(
                         "mult")) "," FORMULA(BONE("C", "center_point/y"),
                                              PUSH(DIAL_URL("M")) "," VAL(20) "," OP(
                                                  "mult")) "," FORMULA(BONE("B", "end_point/x"),
                                                                       PUSH(DIAL_URL("M")) "," VAL(
                                                                           7) "," OP("mult"))));
    /* A turned 90 about z maps +y to -x. M = 0: B at (0,100,0) + (-50,0,0);
     * C 50 further. */
    json_t *answer = ask_values(&f, "'A?rotation/z':90,'M?value':0");
    CHECK_NEAR(pos(answer, "B", 0), -50, 1e-12);
    CHECK_NEAR(pos(answer, "B", 1), 100, 1e-12);
    CHECK_NEAR(pos(answer, "C", 0), -100, 1e-12);
    CHECK_NEAR(pos(answer, "C", 1), 100, 1e-12);
    json_decref(answer);
    /* M = 0.5: B's center 155, 55 from A: (-55,100,0); C's 210, 55 from B:
     * (-110,100,0). */
    answer = ask_values(&f, "'A?rotation/z':90,'M?value':0.5");
    CHECK_NEAR(pos(answer, "B", 0), -55, 1e-12);
    CHECK_NEAR(pos(answer, "B", 1), 100, 1e-12);
    CHECK_NEAR(pos(answer, "B", 2), 0, 1e-12);
    CHECK_NEAR(pos(answer, "C", 0), -110, 1e-12);
    CHECK_NEAR(pos(answer, "C", 1), 100, 1e-12);
    CHECK_NEAR(value_of(answer, "B", "center_point", 1), 155, 0);
    CHECK_NEAR(value_of(answer, "C", "center_point", 1), 210, 0);
    CHECK_NEAR(value_of(answer, "B", "end_point", 0), 3.5, 0);
    json_decref(answer);
    /* At rest the joints sit at their new centers. */
    answer = ask_values(&f, "'M?value':0.5");
    CHECK_NEAR(pos(answer, "B", 1), 155, 0);
    CHECK_NEAR(pos(answer, "C", 1), 210, 0);
    CHECK_NEAR(pos(answer, "B", 0), 0, 0);
    json_decref(answer);
    /* Without include values the transforms still see the dial. */
    answer = ask(&f, "{'figure':'" FIGURE "','channels':{'M?value':0.5}}");
    CHECK_NEAR(pos(answer, "C", 1), 210, 0);
    CHECK(json_object_get(answer, "modifiers") == NULL);
    CHECK(json_object_get(fixture_entry(answer, "C"), "values") == NULL);
    json_decref(answer);
    fixture_close(&f);
}

/* A pose control: 30 on A, 20 on B about z, -10 on C about x per unit. */
#define BEND_CONTROL                                                                               \
    "{'id':'CTRLBend','name':'body_ctrl_Bend'," ON_FIG ","                                         \
    " 'channel':{'id':'value','type':'float','value':0,'min':-1,'max':1,'clamped':true},"          \
    " 'formulas':[" FORMULA(                                                                       \
        BONE("A", "rotation/z"),                                                                   \
        PUSH(DIAL_URL("CTRLBend")) "," VAL(30) "," OP(                                             \
            "mult")) "," FORMULA(BONE("B", "rotation/z"),                                          \
                                 PUSH(DIAL_URL("CTRLBend")) "," VAL(20) "," OP(                    \
                                     "mult")) "," FORMULA(BONE("C", "rotation/x"),                 \
                                                          PUSH(DIAL_URL("CTRLBend")) "," VAL(      \
                                                              -10) "," OP("mult")) "]}"

/* B and C of a figure whose A is turned by a and B by b about z, with the
 * figure at (x0, 0, 0). */
static void check_bent(const json_t *answer, const char *b_id, const char *c_id, double x0,
                       double a, double b)
{
    double bx = x0 - 50 * sin(a * DEG), by = 100 + 50 * cos(a * DEG);
    CHECK_NEAR(pos(answer, b_id, 0), bx, 1e-9);
    CHECK_NEAR(pos(answer, b_id, 1), by, 1e-9);
    CHECK_NEAR(pos(answer, c_id, 0), bx - 50 * sin((a + b) * DEG), 1e-9);
    CHECK_NEAR(pos(answer, c_id, 1), by + 50 * cos((a + b) * DEG), 1e-9);
}

TEST(a_pose_control_turns_several_bones)
{
    struct fixture f;
    open_with(&f, BEND_CONTROL);
    /* 0.5: A 15, B 10 about z, C -5 about x. */
    json_t *answer = ask_values(&f, "'CTRLBend?value':0.5");
    CHECK_NEAR(value_of(answer, "A", "rotation", 2), 15, 1e-12);
    CHECK_NEAR(value_of(answer, "B", "rotation", 2), 10, 1e-12);
    CHECK_NEAR(value_of(answer, "C", "rotation", 0), -5, 1e-12);
    check_bent(answer, "B", "C", 0, 15, 10);
    /* C's world rotation: Rz(25) Rx(-5), as a quaternion qz(25) qx(-5):
     * (cos12.5 sin-2.5, sin12.5 sin-2.5, sin12.5 cos2.5, cos12.5 cos2.5). */
    json_t *q = json_object_get(fixture_entry(answer, "C"), "rotation");
    double cz = cos(12.5 * DEG), sz = sin(12.5 * DEG), cx = cos(-2.5 * DEG), sx = sin(-2.5 * DEG);
    CHECK_NEAR(json_number_value(json_array_get(q, 0)), cz * sx, 1e-12);
    CHECK_NEAR(json_number_value(json_array_get(q, 1)), sz * sx, 1e-12);
    CHECK_NEAR(json_number_value(json_array_get(q, 2)), sz * cx, 1e-12);
    CHECK_NEAR(json_number_value(json_array_get(q, 3)), cz * cx, 1e-12);
    json_decref(answer);
    /* 2 is held to 1 (the control is clamped): 30 and 20. */
    answer = ask_values(&f, "'CTRLBend?value':2");
    check_bent(answer, "B", "C", 0, 30, 20);
    CHECK_INT(count_of(answer, "clamped"), 1);
    json_decref(answer);
    fixture_close(&f);
}

TEST(a_twist_bone_follows_its_bend_bone)
{
    struct fixture f;
    fixture_open(&f);
    /* A node formula in the figure file: Twist turns half as much as Bend
     * about x (the bones lie along x). Hand's world rotation is then
     * Rx(bend) Rx(bend/2) Rx(own): with bend 40 and Hand's own 0, 60 about
     * x, the quaternion (sin 30, 0, 0, cos 30); Hand stays on the x axis. */
    fixture_ingest_quoted(
        &f, "/data/rig/Arm.dsf",
        "{'file_version':'0.6.0.0','asset_info':{},'node_library':["
        "{'id':'Arm','type':'figure'},"
        "{'id':'Bend','type':'bone','parent':'#Arm','center_point':[{'id':'y','value':100}]},"
        "{'id':'Twist','type':'bone','parent':'#Bend',"
        " 'center_point':[{'id':'x','value':30},{'id':'y','value':100}],"
        " 'formulas':[{'output':'Twist:#Twist?rotation/x','operations':["
        "  {'op':'push','url':'Bend:#Bend?rotation/x'},{'op':'push','val':0.5},"
        "  {'op':'mult'}]}]},"
        "{'id':'Hand','type':'bone','parent':'#Twist',"
        " 'center_point':[{'id':'x','value':60},{'id':'y','value':100}]}]}");
    json_t *answer = ask(&f, "{'figure':'/data/rig/Arm.dsf#Arm','channels':"
                             "{'Bend?rotation/x':40},'include':['values']}");
    CHECK_NEAR(value_of(answer, "Twist", "rotation", 0), 20, 1e-12);
    json_t *q = json_object_get(fixture_entry(answer, "Hand"), "rotation");
    CHECK_NEAR(json_number_value(json_array_get(q, 0)), 0.5, 1e-12);
    CHECK_NEAR(json_number_value(json_array_get(q, 1)), 0, 1e-12);
    CHECK_NEAR(json_number_value(json_array_get(q, 3)), sqrt(0.75), 1e-12);
    CHECK_NEAR(pos(answer, "Hand", 0), 60, 1e-12);
    CHECK_NEAR(pos(answer, "Hand", 1), 100, 1e-12);
    json_decref(answer);
    /* A value set on the twist itself adds to what the bend gives: 20 + 5. */
    answer = ask(&f, "{'figure':'/data/rig/Arm.dsf#Arm','channels':"
                     "{'Bend?rotation/x':40,'Twist?rotation/x':5},'include':['values']}");
    CHECK_NEAR(value_of(answer, "Twist", "rotation", 0), 25, 1e-12);
    json_decref(answer);
    fixture_close(&f);
}

TEST(a_bone_drives_a_corrective_that_drives_another_bone)
{
    struct fixture f;
    /* A?rotation/z -> P (spline_linear (0,0) (90,1)) -> C?rotation/x = 20 P. */
    open_with(
        &f,
        "{'id':'P'," ON_FIG ",'channel':{'id':'value','type':'float','value':0,"
        "'min':0,'max':1,'clamped':true},'formulas':["
        "{'output':'" DIAL_URL("P") "','operations':[" PUSH(BONE("A", "rotation/z")) "," KNOT(0, 0) "," KNOT(
            90, 1) "," VAL(2) "," OP("spline_linear") "]}," FORMULA(BONE("C", "rotation/x"),
                                                                    PUSH(DIAL_URL("P")) "," VAL(
                                                                        20) "," OP("mult")) "]}");
    /* 45 -> P 0.5 -> C 10 about x. */
    json_t *answer = ask_values(&f, "'A?rotation/z':45");
    CHECK_NEAR(dial(answer, MORPH "#P"), 0.5, 1e-12);
    CHECK_NEAR(value_of(answer, "C", "rotation", 0), 10, 1e-12);
    json_decref(answer);
    /* The same chain without include values, seen in C's world rotation
     * Rz(45) Rx(10) = qz(45) qx(10): (cos22.5 sin5, sin22.5 sin5,
     * sin22.5 cos5, cos22.5 cos5). */
    answer = ask(&f, "{'nodes':['" FIG "#C'],'channels':{'A?rotation/z':45}}");
    CHECK_INT(count_of(answer, "nodes"), 1);
    json_t *q = json_object_get(fixture_entry(answer, "C"), "rotation");
    double cz = cos(22.5 * DEG), sz = sin(22.5 * DEG), cx = cos(5 * DEG), sx = sin(5 * DEG);
    CHECK_NEAR(json_number_value(json_array_get(q, 0)), cz * sx, 1e-12);
    CHECK_NEAR(json_number_value(json_array_get(q, 1)), sz * sx, 1e-12);
    CHECK_NEAR(json_number_value(json_array_get(q, 2)), sz * cx, 1e-12);
    CHECK_NEAR(json_number_value(json_array_get(q, 3)), cz * cx, 1e-12);
    json_decref(answer);
    /* 180 -> P 1 (the spline's end value; P is clamped to 1 anyway) -> 20. */
    answer = ask_values(&f, "'A?rotation/z':180");
    CHECK_NEAR(value_of(answer, "C", "rotation", 0), 20, 1e-12);
    json_decref(answer);
    fixture_close(&f);
}

TEST(a_bool_gates_the_mult_stage)
{
    struct fixture f;
    /* A?rotation/z = (30 D) * Gate, Gate a bool that is on. */
    open_with(
        &f,
        DIAL("D",
             FORMULA(BONE("A", "rotation/z"),
                     PUSH(DIAL_URL("D")) "," VAL(30) "," OP(
                         "mult")) "," MULT(BONE("A", "rotation/z"),
                                           PUSH(DIAL_URL("Gate")))) ",{'id':'Gate'," ON_FIG
                                                                    ",'channel':{'id':'value','"
                                                                    "type':'bool','value':true}}");
    json_t *answer = ask_values(&f, "'D?value':1");
    CHECK_NEAR(value_of(answer, "A", "rotation", 2), 30, 0);
    CHECK_NEAR(dial(answer, MORPH "#Gate"), 1, 0);
    json_decref(answer);
    /* Off: nothing; and the gate is not listed, being 0. */
    answer = ask_values(&f, "'D?value':1,'Gate?value':0");
    CHECK_NEAR(value_of(answer, "A", "rotation", 2), 0, 0);
    CHECK(dial_entry(answer, MORPH "#Gate", NULL) == NULL);
    json_decref(answer);
    /* A bool is 0 or 1: 0.3 is on, so 30, not 9. */
    answer = ask_values(&f, "'D?value':1,'Gate?value':0.3");
    CHECK_NEAR(value_of(answer, "A", "rotation", 2), 30, 0);
    CHECK_NEAR(dial(answer, MORPH "#Gate"), 1, 0);
    json_decref(answer);
    fixture_close(&f);
}

/* ---- where modifiers come from ------------------------------------------ */

static const char dials[] = MORPH_HEAD DIAL(
    "D", FORMULA(BONE("A", "rotation/z"), PUSH(DIAL_URL("D")) "," VAL(30) "," OP("mult")))
    MORPH_TAIL;

static void check_dial_turns_a(struct fixture *f)
{
    /* D = 1: A 30, B at (-25, 100 + 50 cos 30). */
    json_t *answer = ask_values(f, "'D?value':1");
    CHECK_NEAR(value_of(answer, "A", "rotation", 2), 30, 0);
    CHECK_NEAR(pos(answer, "B", 0), -25, 1e-9);
    CHECK_INT(count_of(answer, "unmatched"), 0);
    /* The answer was computed from both files. */
    bool figure = false, morph = false;
    size_t i;
    json_t *file;
    json_array_foreach(json_object_get(answer, "files"), i, file)
    {
        const char *uri = json_string_value(json_object_get(file, "uri"));
        figure = figure || (uri != NULL && strcmp(uri, FIG) == 0);
        morph = morph || (uri != NULL && strcmp(uri, MORPH) == 0);
    }
    CHECK(figure && morph);
    json_decref(answer);
}

TEST(a_morph_in_another_file_before_or_after_the_figure_then_deleted)
{
    struct fixture f;
    /* The morph first: its parent is not there yet. */
    fixture_open(&f);
    fixture_ingest_quoted(&f, MORPH, dials);
    fixture_ingest_quoted(&f, FIG, fig_text);
    check_dial_turns_a(&f);
    fixture_close(&f);

    /* The figure first. */
    fixture_open(&f);
    fixture_ingest_quoted(&f, FIG, fig_text);
    fixture_ingest_quoted(&f, MORPH, dials);
    check_dial_turns_a(&f);

    /* Deleted: the dial is unmatched and A is at rest. */
    struct err err;
    err_init(&err);
    json_t *deleted = NULL;
    CHECK_INT(ingest_delete(f.cache, MORPH, &deleted, &err), 0);
    json_decref(deleted);
    err_free(&err);
    json_t *answer = ask_values(&f, "'D?value':1");
    CHECK(listed(json_object_get(answer, "unmatched"), "D?value"));
    CHECK_NEAR(value_of(answer, "A", "rotation", 2), 0, 0);
    CHECK_NEAR(pos(answer, "B", 0), 0, 0);
    CHECK_NEAR(pos(answer, "B", 1), 150, 0);
    CHECK_INT(count_of(answer, "files"), 1);
    CHECK_INT(count_of(answer, "modifiers"), 0);
    json_decref(answer);
    fixture_close(&f);
}

TEST(a_modifier_on_a_geometry_attaches_to_the_files_root_figure)
{
    struct fixture f;
    fixture_open(&f);
    fixture_ingest_quoted(&f, FIG, fig_text);
    /* Parent FIG#FigGeometry is no node of FIG: the dial acts on Fig. */
    fixture_ingest_quoted(&f, MORPH,
                          MORPH_HEAD
                          "{'id':'Geo','parent':'" FIG "#FigGeometry','channel':{'id':'value',"
                          "'type':'float','value':0},'formulas':[" FORMULA(
                              BONE("A", "rotation/z"),
                              PUSH(DIAL_URL("Geo")) "," VAL(90) "," OP("mult")) "]}" MORPH_TAIL);
    json_t *answer = ask_values(&f, "'Geo?value':1");
    CHECK_INT(count_of(answer, "unmatched"), 0);
    CHECK_NEAR(value_of(answer, "A", "rotation", 2), 90, 0);
    CHECK_NEAR(pos(answer, "B", 0), -50, 1e-12);
    CHECK_STR(json_string_value(json_object_get(dial_entry(answer, MORPH "#Geo", NULL), "figure")),
              FIGURE);
    json_decref(answer);

    /* In the figure's own file, "#ArmGeometry": the same. */
    fixture_ingest_quoted(
        &f, "/data/rig/Arm.dsf",
        "{'file_version':'0.6.0.0','asset_info':{},'node_library':["
        "{'id':'Arm','type':'figure'},"
        "{'id':'Bend','type':'bone','parent':'#Arm','center_point':[{'id':'y','value':100}]},"
        "{'id':'Hand','type':'bone','parent':'#Bend',"
        " 'center_point':[{'id':'x','value':60},{'id':'y','value':100}]}],"
        "'modifier_library':[{'id':'Own','parent':'#ArmGeometry',"
        " 'channel':{'id':'value','type':'float','value':0},'formulas':["
        "  {'output':'Bend:#Bend?rotation/z','operations':[{'op':'push','url':'Arm:#Own?value'},"
        "   {'op':'push','val':90},{'op':'mult'}]}]}]}");
    answer = ask(&f, "{'figure':'/data/rig/Arm.dsf#Arm','channels':{'Own?value':1}}");
    CHECK_INT(count_of(answer, "unmatched"), 0);
    /* Bend turned 90 about z: Hand from (60,0,0) off to (0,60,0) off. */
    CHECK_NEAR(pos(answer, "Hand", 0), 0, 1e-12);
    CHECK_NEAR(pos(answer, "Hand", 1), 160, 1e-12);
    json_decref(answer);
    fixture_close(&f);
}

/* ---- aliases -------------------------------------------------------------- */

/*
 * XRot2 is an alias of B?rotation/x, AliasD of dial D. D turns A by 30 per
 * unit and adds 10 per unit to B?rotation/x; ReadX reads the alias XRot2
 * and puts it on C?rotation/y.
 */
static const char aliases[] = DIAL(
    "D",
    FORMULA(BONE("A", "rotation/z"), PUSH(DIAL_URL("D")) "," VAL(30) "," OP("mult")) "," FORMULA(
        BONE("B", "rotation/x"),
        PUSH(DIAL_URL("D")) "," VAL(10) "," OP(
            "mult"))) ",{'id':'XRot2'," ON_FIG ",'channel':{'id':'value','type':'alias',"
                      " 'target_channel':'" BONE(
                          "B", "rotation/x") "'}}"
                                             ",{'id':'AliasD'," ON_FIG
                                             ",'channel':{'id':'value','type':'alias',"
                                             " 'target_channel':'" DIAL_URL(
                                                 "D") "'}}"
                                                      "," DIAL("ReadX",
                                                               FORMULA(BONE("C", "rotation/y"),
                                                                       PUSH(DIAL_URL("XRot2"))));

TEST(setting_an_alias_sets_its_target)
{
    struct fixture f;
    open_with(&f, aliases);
    /* formulas.md 7.11: XRot2 = 25 -> B?rotation/x = 25 (and C, reading
     * it through the alias, 25). */
    json_t *answer = ask_values(&f, "'XRot2?value':25");
    CHECK_NEAR(value_of(answer, "B", "rotation", 0), 25, 0);
    CHECK_NEAR(value_of(answer, "C", "rotation", 1), 25, 0);
    CHECK_INT(count_of(answer, "unmatched"), 0);
    /* The alias is listed with what it stands for. */
    CHECK_NEAR(dial(answer, MORPH "#XRot2"), 25, 0);
    json_decref(answer);
    /* AliasD = 0.5 sets D: A turns 15. */
    answer = ask_values(&f, "'AliasD?value':0.5");
    CHECK_NEAR(dial(answer, MORPH "#D"), 0.5, 0);
    CHECK_NEAR(value_of(answer, "A", "rotation", 2), 15, 1e-12);
    json_decref(answer);
    /* An alias and its target in one request address one channel. */
    struct err err;
    err_init(&err);
    ask_refused(&f, "{'figure':'" FIGURE "','channels':{'XRot2?value':1,'B?rotation/x':2}}", &err);
    CHECK_STR(err.code, "conflicting-channel-keys");
    err_free(&err);
    fixture_close(&f);
}

TEST(reading_an_alias_reads_its_targets_final_value)
{
    struct fixture f;
    open_with(&f, aliases);
    /* B?rotation/x = own 2 + 10 D = 12 with D = 1; C reads it through XRot2. */
    json_t *answer = ask_values(&f, "'B?rotation/x':2,'D?value':1");
    CHECK_NEAR(value_of(answer, "B", "rotation", 0), 12, 0);
    CHECK_NEAR(value_of(answer, "C", "rotation", 1), 12, 0);
    json_decref(answer);
    /* Without include values too (C's rotation comes from the transform
     * steps): C's world rotation is Rz(30) Rx(12) Ry(12) (A's z, B's x, C's y;
     * rotation order XYZ: R = Rz Ry Rx per node). Compare C's y axis image
     * with the hand-made product's via the matrix column 1. */
    answer = ask(&f, "{'nodes':['" FIG "#C'],'channels':{'B?rotation/x':2,'D?value':1}}");
    json_t *m = json_object_get(fixture_entry(answer, "C"), "matrix");
    /* Column 1 of Rz(30) Rx(12) Ry(12) = Rz(30) Rx(12) (0,1,0) (Ry keeps y):
     * Rx(12)(0,1,0) = (0, cos12, sin12); Rz(30): (-sin30 cos12, cos30 cos12, sin12). */
    CHECK_NEAR(json_number_value(json_array_get(m, 4)), -0.5 * cos(12 * DEG), 1e-12);
    CHECK_NEAR(json_number_value(json_array_get(m, 5)), cos(30 * DEG) * cos(12 * DEG), 1e-12);
    CHECK_NEAR(json_number_value(json_array_get(m, 6)), sin(12 * DEG), 1e-12);
    /* Column 0: Rz(30) Rx(12) Ry(12) (1,0,0) = Rz(30) Rx(12) (cos12, 0, -sin12)
     * = Rz(30) (cos12, sin12 sin12, -sin12 cos12). */
    double x0 = cos(12 * DEG), y0 = sin(12 * DEG) * sin(12 * DEG);
    CHECK_NEAR(json_number_value(json_array_get(m, 0)), cos(30 * DEG) * x0 - 0.5 * y0, 1e-12);
    CHECK_NEAR(json_number_value(json_array_get(m, 1)), 0.5 * x0 + cos(30 * DEG) * y0, 1e-12);
    CHECK_NEAR(json_number_value(json_array_get(m, 2)), -sin(12 * DEG) * cos(12 * DEG), 1e-12);
    json_decref(answer);
    fixture_close(&f);
}

/* ---- what goes wrong -------------------------------------------------------- */

TEST(a_cycle_is_reported_and_contributes_nothing)
{
    struct fixture f;
    /* P and Q drive each other; R reads P. P's own value is 0.3. */
    open_with(
        &f,
        "{'id':'P'," ON_FIG ",'channel':{'id':'value','type':'float','value':0.3},"
        " 'formulas':[" FORMULA(
            DIAL_URL("P"),
            PUSH(DIAL_URL("Q")) "," VAL(1) "," OP(
                "add")) "]},"
                        "{'id':'Q'," ON_FIG ",'channel':{'id':'value','type':'float','value':0},"
                        " 'formulas':[" FORMULA(
                            DIAL_URL("Q"),
                            PUSH(DIAL_URL("P")) "," VAL(2) "," OP(
                                "mult")) "]}," DIAL("R",
                                                    FORMULA(
                                                        DIAL_URL("R"),
                                                        PUSH(DIAL_URL("P")) "," VAL(2) "," OP(
                                                            "mult")) "," FORMULA(BONE("A",
                                                                                      "rotation/z"),
                                                                                 PUSH(DIAL_URL("P")) "," VAL(
                                                                                     100) "," OP("m"
                                                                                                 "u"
                                                                                                 "l"
                                                                                                 "t"))));
    json_t *answer = ask_values(&f, "");
    /* Both cycle formulas contribute nothing: P = 0.3, Q = 0; R = 2 P = 0.6;
     * A = 100 P = 30. */
    CHECK_NEAR(dial(answer, MORPH "#P"), 0.3, 1e-15);
    CHECK_NEAR(dial(answer, MORPH "#Q"), 0, 0);
    CHECK_NEAR(dial(answer, MORPH "#R"), 0.6, 1e-15);
    CHECK_NEAR(value_of(answer, "A", "rotation", 2), 30, 1e-12);
    json_t *warnings = json_object_get(answer, "warnings");
    CHECK_INT(json_array_size(warnings), 2);
    bool p = false, q = false;
    size_t i;
    json_t *w;
    json_array_foreach(warnings, i, w)
    {
        CHECK_STR(json_string_value(json_object_get(w, "code")), "formula-cycle");
        const char *output = json_string_value(json_object_get(w, "output"));
        p = p || names_output(output, MORPH "#P?value");
        q = q || names_output(output, MORPH "#Q?value");
    }
    CHECK_MSG(p && q, "warnings: %s", json_dumps(warnings, JSON_COMPACT));
    json_decref(answer);
    /* Without include values, too. */
    answer = ask(&f, "{'figure':'" FIGURE "'}");
    CHECK_INT(count_of(answer, "warnings"), 2);
    CHECK_NEAR(pos(answer, "B", 0), -25, 1e-9);
    json_decref(answer);
    /* Strict: 422 formula-cycle naming the outputs. */
    struct err err;
    err_init(&err);
    ask_refused(&f, "{'figure':'" FIGURE "','strict':true}", &err);
    CHECK_INT(err.kind, ERR_UNPROCESSABLE);
    CHECK_STR(err.code, "formula-cycle");
    err_free(&err);
    fixture_close(&f);
}

TEST(a_self_referencing_formula_is_a_cycle)
{
    struct fixture f;
    /* S = S + 1: a cycle of one. */
    open_with(&f, "{'id':'S'," ON_FIG ",'channel':{'id':'value','type':'float','value':0.25},"
                  " 'formulas':[" FORMULA(DIAL_URL("S"),
                                          PUSH(DIAL_URL("S")) "," VAL(1) "," OP("add")) "]}");
    json_t *answer = ask_values(&f, "");
    CHECK_NEAR(dial(answer, MORPH "#S"), 0.25, 0);
    CHECK_INT(count_of(answer, "warnings"), 1);
    CHECK_STR(json_string_value(
                  json_object_get(json_array_get(json_object_get(answer, "warnings"), 0), "code")),
              "formula-cycle");
    json_decref(answer);
    fixture_close(&f);
}

TEST(a_missing_input_contributes_nothing_and_is_unresolved)
{
    struct fixture f;
    /* Two sums on A?rotation/z: 30 D, and (Absent X) + 5, whose input is in
     * a file not in the cache. */
    open_with(
        &f,
        DIAL("D", FORMULA(BONE("A", "rotation/z"),
                          PUSH(DIAL_URL("D")) "," VAL(30) "," OP(
                              "mult")) "," FORMULA(BONE("A", "rotation/z"),
                                                   PUSH("Fig:/data/rig/Absent.dsf#X?value") "," VAL(
                                                       5) "," OP("add"))));
    json_t *answer = ask_values(&f, "'D?value':1");
    /* 30, not 35: the whole formula goes, it does not read a 0. */
    CHECK_NEAR(value_of(answer, "A", "rotation", 2), 30, 0);
    CHECK_MSG(listed(json_object_get(answer, "unresolved"), "Fig:/data/rig/Absent.dsf#X?value"),
              "unresolved: %s", json_dumps(json_object_get(answer, "unresolved"), 0));
    json_decref(answer);
    fixture_close(&f);
}

TEST(division_by_zero_warns_and_contributes_nothing)
{
    struct fixture f;
    /* A?rotation/z = 10 + 1 / D (and 10 from a second formula). */
    open_with(&f, DIAL("D", FORMULA(BONE("A", "rotation/z"),
                                    VAL(1) "," PUSH(DIAL_URL("D")) "," OP(
                                        "div")) "," FORMULA(BONE("A", "rotation/z"), VAL(10))));
    json_t *answer = ask_values(&f, "'D?value':0");
    CHECK_NEAR(value_of(answer, "A", "rotation", 2), 10, 0);
    json_t *warnings = json_object_get(answer, "warnings");
    CHECK_INT(json_array_size(warnings), 1);
    json_t *w = json_array_get(warnings, 0);
    CHECK_STR(json_string_value(json_object_get(w, "code")), "formula-not-finite");
    CHECK_MSG(names_output(json_string_value(json_object_get(w, "output")), FIG "#A?rotation/z"),
              "output %s", json_string_value(json_object_get(w, "output")));
    json_decref(answer);
    /* With D = 4: 10 + 0.25, no warning. */
    answer = ask_values(&f, "'D?value':4");
    CHECK_NEAR(value_of(answer, "A", "rotation", 2), 10.25, 0);
    CHECK_INT(count_of(answer, "warnings"), 0);
    json_decref(answer);
    /* Strict does not refuse a warning that is not a cycle. */
    answer = ask(&f, "{'figure':'" FIGURE "','strict':true,'channels':{'D?value':0}}");
    CHECK_INT(count_of(answer, "warnings"), 1);
    json_decref(answer);
    fixture_close(&f);
}

/* ---- scenes and presets ------------------------------------------------- */

#define BEND_MORPH     "/data/rig/Morphs/Pose Controls.dsf"
#define BEND_MORPH_URI "/data/rig/Morphs/Pose%20Controls.dsf"
#define SCENE          "/Scenes/rig/Two.duf"

static const char two_instances[] =
    "{'file_version':'0.6.0.0','asset_info':{'type':'scene'},'scene':{'nodes':["
    "{'id':'Fig-1','url':'" FIGURE "'},"
    "{'id':'A-1','url':'" FIG "#A','parent':'#Fig-1'},"
    "{'id':'B-1','url':'" FIG "#B','parent':'#A-1'},"
    "{'id':'C-1','url':'" FIG "#C','parent':'#B-1'},"
    "{'id':'Fig-2','url':'" FIGURE "','translation':[100,0,0]},"
    "{'id':'A-2','url':'" FIG "#A','parent':'#Fig-2'},"
    "{'id':'B-2','url':'" FIG "#B','parent':'#A-2'},"
    "{'id':'C-2','url':'" FIG "#C','parent':'#B-2'}],"
    "'modifiers':["
    "{'id':'CTRLBend-1','url':'" BEND_MORPH_URI "#CTRLBend','parent':'#Fig-1',"
    " 'channel':{'id':'value','current_value':1}},"
    "{'id':'CTRLBend-2','url':'" BEND_MORPH_URI "#CTRLBend','parent':'#Fig-2',"
    " 'channel':{'id':'value','current_value':0.5}}]}}";

TEST(two_instances_of_one_figure_have_dials_of_their_own)
{
    struct fixture f;
    fixture_open(&f);
    fixture_ingest_quoted(&f, FIG, fig_text);
    fixture_ingest_quoted(&f, BEND_MORPH, MORPH_HEAD BEND_CONTROL MORPH_TAIL);
    fixture_ingest_quoted(&f, SCENE, two_instances);
    /* Fig-1's dial is 1 (A 30, B 20); Fig-2's 0.5 (A 15, B 10) and it is
     * 100 along x. */
    json_t *answer = ask(&f, "{'nodes':['" SCENE "#B-1','" SCENE "#C-1','" SCENE "#B-2','" SCENE
                             "#C-2'],'include':['values']}");
    CHECK_INT(count_of(answer, "nodes"), 4);
    check_bent(answer, "B-1", "C-1", 0, 30, 20);
    check_bent(answer, "B-2", "C-2", 100, 15, 10);
    CHECK_NEAR(json_number_value(json_object_get(
                   dial_entry(answer, BEND_MORPH_URI "#CTRLBend", SCENE "#Fig-1"), "value")),
               1, 0);
    CHECK_NEAR(json_number_value(json_object_get(
                   dial_entry(answer, BEND_MORPH_URI "#CTRLBend", SCENE "#Fig-2"), "value")),
               0.5, 0);
    json_decref(answer);
    /* Each instance as the figure of its own query. */
    answer = ask(&f, "{'figure':'" SCENE "#Fig-2'}");
    check_bent(answer, "B-2", "C-2", 100, 15, 10);
    CHECK(fixture_entry(answer, "B-1") == NULL);
    json_decref(answer);
    answer = ask(&f, "{'figure':'" SCENE "#Fig-1'}");
    check_bent(answer, "B-1", "C-1", 0, 30, 20);
    json_decref(answer);
    /* A request's dial key sets the copy of the request's figure only. */
    answer = ask(&f, "{'figure':'" SCENE "#Fig-2','nodes':['" SCENE "#C-1','" SCENE "#C-2','" SCENE
                     "#B-1','" SCENE "#B-2'],'channels':{'CTRLBend?value':0}}");
    CHECK_INT(count_of(answer, "unmatched"), 0);
    check_bent(answer, "B-1", "C-1", 0, 30, 20);
    check_bent(answer, "B-2", "C-2", 100, 0, 0);
    json_decref(answer);
    /* The figure file alone knows nothing of the scene's values. */
    answer = ask(&f, "{'figure':'" FIGURE "'}");
    check_bent(answer, "B", "C", 0, 0, 0);
    json_decref(answer);
    fixture_close(&f);
}

#define PRESET "/Presets/rig/Half Bend.duf"

TEST(a_pose_preset_sets_dials_by_name)
{
    struct fixture f;
    fixture_open(&f);
    fixture_ingest_quoted(&f, FIG, fig_text);
    fixture_ingest_quoted(&f, BEND_MORPH, MORPH_HEAD BEND_CONTROL MORPH_TAIL);
    /* The preset writes the modifier's name (body_ctrl_Bend), not its id
     * (CTRLBend); linear from 0 at 0 s to 1 at 1 s. */
    fixture_ingest_quoted(
        &f, PRESET,
        "{'file_version':'0.6.1.0','asset_info':{'type':'preset_pose'},'scene':{'animations':["
        "{'url':'name://@selection#body_ctrl_Bend:?value/value','keys':[[0,0,['LINEAR']],[1,1]]},"
        "{'url':'name://@selection/K:?rotation/z/value','keys':[[0,-5]]},"
        "{'url':'name://@selection#body_ctrl_Nothing:?value/value','keys':[[0,1]]}]}}");
    /* At 0.5 s the control is 0.5: A 15, B 10. */
    json_t *answer = ask(&f, "{'figure':'" FIGURE "','pose':'" PRESET "','time':0.5,"
                             "'include':['values']}");
    check_bent(answer, "B", "C", 0, 15, 10);
    CHECK_NEAR(dial(answer, BEND_MORPH_URI "#CTRLBend"), 0.5, 1e-12);
    CHECK_NEAR(value_of(answer, "K", "rotation", 2), -5, 0);
    /* Applied, so not unmatched; only the dial the figure does not have is. */
    json_t *unmatched = json_object_get(answer, "unmatched");
    CHECK_INT(json_array_size(unmatched), 1);
    CHECK(listed(unmatched, "name://@selection#body_ctrl_Nothing:?value/value"));
    json_decref(answer);
    /* The request's own value wins over the pose's. */
    answer = ask(&f, "{'figure':'" FIGURE "','pose':'" PRESET "','time':0.5,"
                     "'channels':{'CTRLBend?value':1}}");
    check_bent(answer, "B", "C", 0, 30, 20);
    json_decref(answer);
    fixture_close(&f);
}

TEST(the_three_dial_key_forms)
{
    struct fixture f;
    fixture_open(&f);
    fixture_ingest_quoted(&f, FIG, fig_text);
    fixture_ingest_quoted(&f, BEND_MORPH, MORPH_HEAD BEND_CONTROL MORPH_TAIL);
    /* Every key below sets CTRLBend to 0.5: A 15, B 10. */
    const char *keys[] = {
        "CTRLBend?value",                 /* id */
        "body_ctrl_Bend?value",           /* name */
        BEND_MORPH_URI "#CTRLBend?value", /* FILE#MODIFIER */
        BEND_MORPH_URI "#CTRLBend?value/value",
        "name://@selection#body_ctrl_Bend:?value/value", /* the preset form, by name */
        "name://@selection#CTRLBend:?value/value",       /* ... else by id */
    };
    for (size_t i = 0; i < sizeof keys / sizeof keys[0]; i++) {
        json_t *answer =
            fixture_query(&f, json_pack("{s:s, s:{s:f}, s:[s]}", "figure", FIGURE, "channels",
                                        keys[i], 0.5, "include", "values"));
        CHECK_MSG(count_of(answer, "unmatched") == 0, "key %s unmatched", keys[i]);
        CHECK_MSG(fabs(dial(answer, BEND_MORPH_URI "#CTRLBend") - 0.5) < 1e-15,
                  "key %s did not set the dial", keys[i]);
        check_bent(answer, "B", "C", 0, 15, 10);
        json_decref(answer);
    }
    /* Keys that name no dial of the figure are unmatched. */
    const char *misses[] = {"ctrlbend?value", BEND_MORPH_URI "#body_ctrl_Bend?value",
                            "/data/rig/Morphs/Other.dsf#CTRLBend?value", "Nothing?value"};
    for (size_t i = 0; i < sizeof misses / sizeof misses[0]; i++) {
        json_t *answer = fixture_query(
            &f, json_pack("{s:s, s:{s:f}}", "figure", FIGURE, "channels", misses[i], 0.5));
        CHECK_MSG(listed(json_object_get(answer, "unmatched"), misses[i]), "key %s matched",
                  misses[i]);
        check_bent(answer, "B", "C", 0, 0, 0);
        json_decref(answer);
    }
    /* Two forms of one dial in one request. */
    struct err err;
    err_init(&err);
    ask_refused(&f,
                "{'figure':'" FIGURE "','channels':{'CTRLBend?value':1,"
                "'body_ctrl_Bend?value':1}}",
                &err);
    CHECK_STR(err.code, "conflicting-channel-keys");
    err_free(&err);
    fixture_close(&f);
}

/* ---- the other test cases of formulas.md 7 ------------------------------ */

TEST(an_erc_chain_of_dials_reads_final_values)
{
    struct fixture f;
    /* formulas.md 7.6: A = 10; B has own 5 and [A, 1, mult] -> 15; C has own
     * 2 and [B, 2, mult, 1, add] -> 33. (DA, DB, DC: dials, not the bones.) */
    open_with(&f, "{'id':'DA'," ON_FIG ",'channel':{'id':'value','type':'float','value':10,"
                  "'min':0,'max':100}},"
                  "{'id':'DB'," ON_FIG ",'channel':{'id':'value','type':'float','value':5,"
                  "'min':0,'max':100},'formulas':[" FORMULA(
                      DIAL_URL("DB"),
                      PUSH(DIAL_URL("DA")) "," VAL(1) "," OP(
                          "mult")) "]},"
                                   "{'id':'DC'," ON_FIG
                                   ",'channel':{'id':'value','type':'float','value':2,"
                                   "'min':0,'max':100},'formulas':[" FORMULA(
                                       DIAL_URL("DC"), PUSH(DIAL_URL("DB")) "," VAL(2) "," OP(
                                                           "mult") "," VAL(1) "," OP("add")) "]}");
    json_t *answer = ask_values(&f, "");
    CHECK_NEAR(dial(answer, MORPH "#DA"), 10, 0);
    CHECK_NEAR(dial(answer, MORPH "#DB"), 15, 0);
    CHECK_NEAR(dial(answer, MORPH "#DC"), 33, 0);
    json_decref(answer);
    /* DA = 1: DB 6, DC 2 + 13 = 15. */
    answer = ask_values(&f, "'DA?value':1");
    CHECK_NEAR(dial(answer, MORPH "#DB"), 6, 0);
    CHECK_NEAR(dial(answer, MORPH "#DC"), 15, 0);
    json_decref(answer);
    fixture_close(&f);
}

TEST(two_clamped_controls_multiply_into_a_corrective)
{
    struct fixture f;
    /* formulas.md 7.2: Y = clamp01(B rot y * -0.009090909), Z = clamp01(B rot
     * z * -0.025), JCM = Y (sum) * Z (mult); JCM turns C by 100 * JCM about x. */
    open_with(
        &f,
        "{'id':'Y'," ON_FIG ",'channel':{'id':'value','type':'float','value':0,"
        "'clamped':true},'formulas':[" FORMULA(
            DIAL_URL("Y"),
            PUSH(BONE("B", "rotation/y")) "," VAL(-0.009090909) "," OP(
                "mult")) "]},"
                         "{'id':'Z'," ON_FIG ",'channel':{'id':'value','type':'float','value':0,"
                         "'clamped':true},'formulas':[" FORMULA(
                             DIAL_URL("Z"),
                             PUSH(BONE("B", "rotation/z")) "," VAL(-0.025) "," OP(
                                 "mult")) "]},"
                                          "{'id':'JCM'," ON_FIG
                                          ",'channel':{'id':'value','type':'float','value':0,"
                                          "'clamped':true},'formulas':[" FORMULA(DIAL_URL("JCM"), PUSH(DIAL_URL("Y"))) "," MULT(
                                              DIAL_URL("JCM"),
                                              PUSH(DIAL_URL(
                                                  "Z"))) "," FORMULA(BONE("C", "rotation/x"),
                                                                     PUSH(DIAL_URL("JCM")) "," VAL(
                                                                         100) "," OP("mult")) "]}");
    /* rot y -55: Y = 0.499999995; rot z -20: Z = 0.5; JCM = 0.2499999975. */
    json_t *answer = ask_values(&f, "'B?rotation/y':-55,'B?rotation/z':-20");
    CHECK_NEAR(dial(answer, MORPH "#JCM"), 0.25, 1e-8);
    CHECK_NEAR(value_of(answer, "C", "rotation", 0), 25, 1e-6);
    json_decref(answer);
    /* rot y +30: Y held to 0, so JCM 0. */
    answer = ask_values(&f, "'B?rotation/y':30,'B?rotation/z':-20");
    CHECK_NEAR(dial(answer, MORPH "#JCM"), 0, 0);
    CHECK_NEAR(value_of(answer, "C", "rotation", 0), 0, 0);
    json_decref(answer);
    /* rot y -200, z -80: both held to 1, JCM 1. */
    answer = ask_values(&f, "'B?rotation/y':-200,'B?rotation/z':-80");
    CHECK_NEAR(dial(answer, MORPH "#JCM"), 1, 0);
    json_decref(answer);
    fixture_close(&f);
}

TEST(a_gate_in_another_file_drives_a_corrective_of_a_morph_file)
{
    struct fixture f;
    /* formulas.md 1 and 7.3: BaseJointCorrectives-like file holding the bool
     * "JCMs On" (true) and a mult-stage formula whose output is pJCM, a
     * modifier of another file. pJCM = A rot z * -0.025 (rot z -20: 0.5) and
     * turns C by 10 per unit about x. */
    fixture_open(&f);
    fixture_ingest_quoted(&f, FIG, fig_text);
    fixture_ingest_quoted(
        &f, "/data/rig/Morphs/JCM.dsf",
        MORPH_HEAD
        "{'id':'pJCM'," ON_FIG ",'channel':{'id':'value','type':'float','value':0,"
        "'min':-0.5,'max':1,'clamped':true},'formulas':[" FORMULA(
            DIAL_URL("pJCM"), PUSH(BONE("A", "rotation/z")) "," VAL(-0.025) "," OP(
                                  "mult")) "," FORMULA(BONE("C", "rotation/x"),
                                                       PUSH(DIAL_URL("pJCM")) "," VAL(10) "," OP(
                                                           "mult")) "]}" MORPH_TAIL);
    fixture_ingest_quoted(
        &f, "/data/rig/Base/Joint Correctives.dsf",
        MORPH_HEAD "{'id':'JCMs On'," ON_FIG ",'channel':{'id':'value','type':'bool',"
                   "'value':true},'formulas':[" MULT("Fig:/data/rig/Morphs/JCM.dsf#pJCM?value",
                                                     PUSH("Fig:#JCMs%20On?value")) "]}" MORPH_TAIL);
    json_t *answer = ask_values(&f, "'A?rotation/z':-20");
    CHECK_NEAR(dial(answer, "/data/rig/Morphs/JCM.dsf#pJCM"), 0.5, 1e-12);
    CHECK_NEAR(value_of(answer, "C", "rotation", 0), 5, 1e-12);
    json_decref(answer);
    /* Off: 0, by the key of an id with a space (percent-encoded). */
    answer = ask_values(&f, "'A?rotation/z':-20,'JCMs%20On?value':0");
    CHECK_INT(count_of(answer, "unmatched"), 0);
    CHECK_NEAR(dial(answer, "/data/rig/Morphs/JCM.dsf#pJCM"), 0, 0);
    CHECK_NEAR(value_of(answer, "C", "rotation", 0), 0, 0);
    json_decref(answer);
    /* The same without include values: C's world rotation is Rz(-20) Rx(5). */
    answer = ask(&f, "{'nodes':['" FIG "#C'],'channels':{'A?rotation/z':-20}}");
    json_t *q = json_object_get(fixture_entry(answer, "C"), "rotation");
    CHECK_NEAR(json_number_value(json_array_get(q, 0)), cos(-10 * DEG) * sin(2.5 * DEG), 1e-12);
    CHECK_NEAR(json_number_value(json_array_get(q, 3)), cos(-10 * DEG) * cos(2.5 * DEG), 1e-12);
    json_decref(answer);
    fixture_close(&f);
}

TEST(a_dial_scales_a_bone)
{
    struct fixture f;
    /* formulas.md 7.8: SCL 0.5 -> A's general_scale 1 + 0.5 = 1.5. B (a bone
     * under a bone) does not inherit it, but its offset from A is scaled:
     * B at (0, 100 + 1.5 * 50, 0), with scale 1. */
    open_with(&f, DIAL("SCL", FORMULA(BONE("A", "scale/general"), PUSH(DIAL_URL("SCL")))));
    json_t *answer = ask_values(&f, "'SCL?value':0.5");
    CHECK_NEAR(value_of(answer, "A", "general_scale", 0), 1.5, 0);
    CHECK_NEAR(pos(answer, "B", 1), 175, 1e-12);
    json_t *scale = json_object_get(fixture_entry(answer, "A"), "scale");
    CHECK_NEAR(json_number_value(json_array_get(scale, 0)), 1.5, 1e-12);
    scale = json_object_get(fixture_entry(answer, "B"), "scale");
    CHECK_NEAR(json_number_value(json_array_get(scale, 0)), 1, 1e-12);
    json_decref(answer);
    fixture_close(&f);
}

TEST(a_dial_turns_a_bones_orientation)
{
    struct fixture f;
    fixture_open(&f);
    /* formulas.md 7.10: N's orientation/z = 90 M, rotation/x = 30. N's local
     * rotation is O R O^T with O = Rz(90 M): M = 0 turns about world +X, M = 1
     * about world +Y. Tip is 100 along +z of N: M = 0, Rx(30)(0,0,100) =
     * (0, -50, 86.60); M = 1, Rz(90) Rx(30) (0,0,100) = (50, 0, 86.60). */
    fixture_ingest_quoted(
        &f, "/data/rig/Orient.dsf",
        "{'file_version':'0.6.0.0','asset_info':{},'node_library':["
        "{'id':'O','type':'figure'},"
        "{'id':'N','type':'bone','parent':'#O','center_point':[{'id':'y','value':100}],"
        " 'rotation':[{'id':'x','value':30}]},"
        "{'id':'Tip','type':'bone','parent':'#N',"
        " 'center_point':[{'id':'y','value':100},{'id':'z','value':100}]}],"
        "'modifier_library':[{'id':'M','parent':'#O','channel':{'id':'value','type':'float',"
        " 'value':0},'formulas':[{'output':'N:#N?orientation/z','operations':["
        "  {'op':'push','url':'O:#M?value'},{'op':'push','val':90},{'op':'mult'}]}]}]}");
    json_t *answer = ask(&f, "{'figure':'/data/rig/Orient.dsf#O','channels':{'M?value':0}}");
    CHECK_NEAR(pos(answer, "Tip", 0), 0, 1e-9);
    CHECK_NEAR(pos(answer, "Tip", 1), 50, 1e-9);
    CHECK_NEAR(pos(answer, "Tip", 2), 50 * sqrt(3), 1e-9);
    json_decref(answer);
    answer = ask(&f, "{'figure':'/data/rig/Orient.dsf#O','channels':{'M?value':1}}");
    CHECK_NEAR(pos(answer, "Tip", 0), 50, 1e-9);
    CHECK_NEAR(pos(answer, "Tip", 1), 100, 1e-9);
    CHECK_NEAR(pos(answer, "Tip", 2), 50 * sqrt(3), 1e-9);
    json_decref(answer);
    fixture_close(&f);
}

/* A joint's own orientation is kept in the rig as a matrix: a query at
 * those angles uses it, and one that sets other angles (a key, or a dial
 * through a formula) turns by its own. N oriented Rz(90), rotation/x 30:
 * Tip at (50, 100, 86.60); at orientation/z 0 it turns about world +X:
 * (0, 50, 86.60). */
TEST(a_joints_own_orientation_and_another_asked_for)
{
    struct fixture f;
    fixture_open(&f);
    fixture_ingest_quoted(
        &f, "/data/rig/Oriented.dsf",
        "{'file_version':'0.6.0.0','asset_info':{},'node_library':["
        "{'id':'O','type':'figure'},"
        "{'id':'N','type':'bone','parent':'#O','center_point':[{'id':'y','value':100}],"
        " 'orientation':[{'id':'z','value':90}],'rotation':[{'id':'x','value':30}]},"
        "{'id':'Tip','type':'bone','parent':'#N',"
        " 'center_point':[{'id':'y','value':100},{'id':'z','value':100}]}],"
        "'modifier_library':[{'id':'M','parent':'#O','channel':{'id':'value','type':'float',"
        " 'value':0},'formulas':[{'output':'N:#N?orientation/z','operations':["
        "  {'op':'push','url':'O:#M?value'},{'op':'push','val':-90},{'op':'mult'}]}]}]}");
    static const char *const asks[] = {
        "{'figure':'/data/rig/Oriented.dsf#O'}",
        "{'figure':'/data/rig/Oriented.dsf#O','channels':{'N?orientation/z':0}}",
        "{'figure':'/data/rig/Oriented.dsf#O','channels':{'M?value':1}}",
        "{'figure':'/data/rig/Oriented.dsf#O','channels':{'N?orientation/z':90}}",
    };
    static const double tips[][3] = {{50, 100, 0}, {0, 50, 0}, {0, 50, 0}, {50, 100, 0}};
    for (size_t i = 0; i < sizeof asks / sizeof asks[0]; i++) {
        json_t *answer = ask(&f, asks[i]);
        CHECK_NEAR(pos(answer, "Tip", 0), tips[i][0], 1e-9);
        CHECK_NEAR(pos(answer, "Tip", 1), tips[i][1], 1e-9);
        CHECK_NEAR(pos(answer, "Tip", 2), 50 * sqrt(3), 1e-9);
        json_decref(answer);
    }
    fixture_close(&f);
}

TEST(an_int_dial_is_a_whole_number)
{
    struct fixture f;
    /* Steps (int) turns A by 10 per step; 2.6 is 3 steps, -1.4 is -1. */
    open_with(
        &f, "{'id':'Steps'," ON_FIG ",'channel':{'id':'value','type':'int','value':0,"
            "'min':-10,'max':10},'formulas':[" FORMULA(
                BONE("A", "rotation/z"), PUSH(DIAL_URL("Steps")) "," VAL(10) "," OP("mult")) "]}");
    json_t *answer = ask_values(&f, "'Steps?value':2.6");
    CHECK_NEAR(value_of(answer, "A", "rotation", 2), 30, 0);
    CHECK_NEAR(dial(answer, MORPH "#Steps"), 3, 0);
    json_decref(answer);
    answer = ask_values(&f, "'Steps?value':-1.4");
    CHECK_NEAR(value_of(answer, "A", "rotation", 2), -10, 0);
    json_decref(answer);
    fixture_close(&f);
}

/* ---- how formula URLs and modifier parents resolve ----------------------- */

TEST(a_modifier_parented_to_a_bone_belongs_to_its_figure)
{
    struct fixture f;
    /* CTRLMD's parent is bone B (as DAZ's CTRLMD_N_* are); formulas name it
     * B:#CTRLMD?value. It turns C by 40 per unit about z. */
    open_with(
        &f, "{'id':'CTRLMD','parent':'" FIG "#B','channel':{'id':'value','type':'float',"
            "'value':0},'formulas':[" FORMULA(
                BONE("C", "rotation/z"), PUSH("B:#CTRLMD?value") "," VAL(40) "," OP("mult")) "]}");
    json_t *answer = ask_values(&f, "'CTRLMD?value':0.5");
    CHECK_INT(count_of(answer, "unmatched"), 0);
    CHECK_NEAR(value_of(answer, "C", "rotation", 2), 20, 1e-12);
    CHECK_STR(
        json_string_value(json_object_get(dial_entry(answer, MORPH "#CTRLMD", NULL), "figure")),
        FIGURE);
    json_decref(answer);
    /* A query of B's subtree alone still has it. */
    answer = ask(&f, "{'figure':'" FIG "#B','channels':{'CTRLMD?value':0.5},"
                     "'include':['values']}");
    CHECK_INT(count_of(answer, "unmatched"), 0);
    CHECK_NEAR(value_of(answer, "C", "rotation", 2), 20, 1e-12);
    json_decref(answer);
    fixture_close(&f);
}

TEST(formula_urls_match_paths_in_any_case_and_decode_ids)
{
    struct fixture f;
    /* The output's path in other case, the dial's id with a space. */
    open_with(&f, "{'id':'Dial One'," ON_FIG ",'channel':{'id':'value','type':'float',"
                  "'value':0},'formulas':[" FORMULA(
                      "A:/DATA/Rig/fig.DSF#A?rotation/z",
                      PUSH("Fig:#Dial%20One?value") "," VAL(30) "," OP("mult")) "]}");
    json_t *answer = ask_values(&f, "'Dial%20One?value':1");
    CHECK_INT(count_of(answer, "unmatched"), 0);
    CHECK_NEAR(value_of(answer, "A", "rotation", 2), 30, 0);
    CHECK_NEAR(dial(answer, MORPH "#Dial%20One"), 1, 0);
    json_decref(answer);
    fixture_close(&f);
}

TEST(an_alias_as_a_formula_output_drives_its_target)
{
    struct fixture f;
    /* D * 5 is written to XRot2, an alias of B?rotation/x. */
    open_with(&f,
              "{'id':'XRot2'," ON_FIG ",'channel':{'id':'value','type':'alias',"
              " 'target_channel':'" BONE("B", "rotation/x") "'}}," DIAL(
                  "D", FORMULA(DIAL_URL("XRot2"), PUSH(DIAL_URL("D")) "," VAL(5) "," OP("mult"))));
    json_t *answer = ask_values(&f, "'D?value':3");
    CHECK_NEAR(value_of(answer, "B", "rotation", 0), 15, 0);
    json_decref(answer);
    fixture_close(&f);
}

TEST(a_morph_for_the_base_figure_acts_on_a_derived_figure)
{
    struct fixture f;
    /* Character.dsf is derived from FIG (its nodes' `source`); the morph
     * was written for FIG. Keys and formulas written against the base
     * address the derived nodes (README: source is provenance). */
    fixture_open(&f);
    fixture_ingest_quoted(&f, FIG, fig_text);
    fixture_ingest_quoted(&f, MORPH, dials);
    fixture_ingest_quoted(&f, "/data/rig/Character.dsf",
                          "{'file_version':'0.6.0.0','asset_info':{},'node_library':["
                          "{'id':'Char','type':'figure','source':'" FIGURE "'},"
                          "{'id':'A','type':'bone','parent':'#Char','source':'" FIG "#A',"
                          " 'center_point':[{'id':'y','value':100}]},"
                          "{'id':'B','type':'bone','parent':'#A','source':'" FIG "#B',"
                          " 'center_point':[{'id':'y','value':150}]}]}");
    /* A key written against the base turns the derived A: B at (-25, ...). */
    json_t *answer = ask(&f, "{'figure':'/data/rig/Character.dsf#Char','channels':"
                             "{'" FIG "#A?rotation/z':30}}");
    CHECK_INT(count_of(answer, "unmatched"), 0);
    CHECK_NEAR(pos(answer, "B", 0), -25, 1e-9);
    json_decref(answer);
    /* The base's dial is the derived figure's, and so are its formulas:
     * D = 1 turns the derived A by 30 as it turns the base's. */
    answer = ask(&f, "{'figure':'/data/rig/Character.dsf#Char','channels':"
                     "{'D?value':1},'include':['values']}");
    CHECK_MSG(count_of(answer, "unmatched") == 0, "D is unmatched on the derived figure");
    CHECK_NEAR(dial(answer, MORPH "#D"), 1, 0);
    CHECK_MSG(fabs(value_of(answer, "A", "rotation", 2) - 30) < 1e-12,
              "the morph's formula (output " FIG "#A?rotation/z) did not act on the derived A: "
              "rotation/z %g",
              value_of(answer, "A", "rotation", 2));
    CHECK_NEAR(pos(answer, "B", 0), -25, 1e-9);
    json_decref(answer);
    fixture_close(&f);
}

TEST(a_twist_formula_acts_in_each_scene_instance)
{
    struct fixture f;
    fixture_open(&f);
    /* The figure's node formula (Twist = Bend / 2 about x) in two
     * instances, bent differently by the scene. */
    fixture_ingest_quoted(
        &f, "/data/rig/Arm.dsf",
        "{'file_version':'0.6.0.0','asset_info':{},'node_library':["
        "{'id':'Arm','type':'figure'},"
        "{'id':'Bend','type':'bone','parent':'#Arm','center_point':[{'id':'y','value':100}]},"
        "{'id':'Twist','type':'bone','parent':'#Bend',"
        " 'center_point':[{'id':'x','value':30},{'id':'y','value':100}],"
        " 'formulas':[{'output':'Twist:#Twist?rotation/x','operations':["
        "  {'op':'push','url':'Bend:#Bend?rotation/x'},{'op':'push','val':0.5},"
        "  {'op':'mult'}]}]}]}");
    fixture_ingest_quoted(
        &f, "/Scenes/rig/Arms.duf",
        "{'file_version':'0.6.0.0','asset_info':{'type':'scene'},'scene':{'nodes':["
        "{'id':'Arm-1','url':'/data/rig/Arm.dsf#Arm'},"
        "{'id':'Bend-1','url':'/data/rig/Arm.dsf#Bend','parent':'#Arm-1',"
        " 'rotation':[{'id':'x','current_value':40}]},"
        "{'id':'Twist-1','url':'/data/rig/Arm.dsf#Twist','parent':'#Bend-1'},"
        "{'id':'Arm-2','url':'/data/rig/Arm.dsf#Arm'},"
        "{'id':'Bend-2','url':'/data/rig/Arm.dsf#Bend','parent':'#Arm-2',"
        " 'rotation':[{'id':'x','current_value':-20}]},"
        "{'id':'Twist-2','url':'/data/rig/Arm.dsf#Twist','parent':'#Bend-2'}]}}");
    json_t *answer = ask(&f, "{'nodes':['/Scenes/rig/Arms.duf#Twist-1',"
                             "'/Scenes/rig/Arms.duf#Twist-2'],'include':['values']}");
    CHECK_NEAR(value_of(answer, "Twist-1", "rotation", 0), 20, 1e-12);
    CHECK_NEAR(value_of(answer, "Twist-2", "rotation", 0), -10, 1e-12);
    /* Twist-1's world rotation: Rx(60); Twist-2's: Rx(-30). */
    json_t *q = json_object_get(fixture_entry(answer, "Twist-1"), "rotation");
    CHECK_NEAR(json_number_value(json_array_get(q, 0)), 0.5, 1e-12);
    q = json_object_get(fixture_entry(answer, "Twist-2"), "rotation");
    CHECK_NEAR(json_number_value(json_array_get(q, 0)), -sin(15 * DEG), 1e-12);
    json_decref(answer);
    fixture_close(&f);
}

TEST(an_alias_loop_reads_nothing_and_answers)
{
    struct fixture f;
    /* L1 stands for L2 and L2 for L1; D reads L1 onto A (30 per unit). */
    open_with(&f, "{'id':'L1'," ON_FIG ",'channel':{'id':'value','type':'alias',"
                  " 'target_channel':'" DIAL_URL(
                      "L2") "'}},"
                            "{'id':'L2'," ON_FIG ",'channel':{'id':'value','type':'alias',"
                            " 'target_channel':'" DIAL_URL("L1") "'}}," DIAL(
                                "D", FORMULA(BONE("A", "rotation/z"),
                                             PUSH(DIAL_URL("L1")) "," VAL(30) "," OP("mult"))));
    json_t *answer = ask_values(&f, "'L1?value':1");
    CHECK(answer != NULL);
    CHECK_INT(count_of(answer, "nodes"), 6);
    json_decref(answer);
    fixture_close(&f);
}

TEST(a_dials_own_value_is_its_current_value)
{
    struct fixture f;
    /* value 0.2, current_value 0.7: 0.7 * 30 = 21 degrees on A; "multiply"
     * is the spec's spelling of the mult stage (times 2 here). */
    open_with(
        &f, "{'id':'Cur'," ON_FIG ",'channel':{'id':'value','type':'float','value':0.2,"
            "'current_value':0.7},'formulas':[" FORMULA(
                BONE("A", "rotation/z"),
                PUSH(DIAL_URL("Cur")) "," VAL(30) "," OP(
                    "mult")) ","
                             "{'output':'" BONE(
                                 "A",
                                 "rotation/z") "','stage':'multiply','operations':[" VAL(2) "]}]}");
    json_t *answer = ask_values(&f, "");
    CHECK_NEAR(dial(answer, MORPH "#Cur"), 0.7, 0);
    CHECK_NEAR(value_of(answer, "A", "rotation", 2), 42, 1e-12);
    json_decref(answer);
    fixture_close(&f);
}

TEST(a_dial_translates_a_bone)
{
    struct fixture f;
    /* T moves C 10 along x per unit, in B's frame: with A at 90 about z,
     * +x is +y, so C at B + (-50, 0, 0) + (0, 10 T, 0). */
    open_with(&f, DIAL("T", FORMULA(BONE("C", "translation/x"),
                                    PUSH(DIAL_URL("T")) "," VAL(10) "," OP("mult"))));
    json_t *answer = ask_values(&f, "'T?value':0.5,'A?rotation/z':90");
    CHECK_NEAR(value_of(answer, "C", "translation", 0), 5, 0);
    CHECK_NEAR(pos(answer, "C", 0), -100, 1e-12);
    CHECK_NEAR(pos(answer, "C", 1), 105, 1e-12);
    json_decref(answer);
    fixture_close(&f);
}

TEST(a_same_file_dial_key)
{
    struct fixture f;
    fixture_open(&f);
    fixture_ingest_quoted(&f, FIG, fig_text);
    fixture_ingest_quoted(&f, MORPH, dials);
    /* "#ID?value" is the figure's own file: FIG has no D, so unmatched. */
    json_t *answer = ask(&f, "{'figure':'" FIGURE "','channels':{'#D?value':1}}");
    CHECK(listed(json_object_get(answer, "unmatched"), "#D?value"));
    json_decref(answer);
    /* A modifier of the figure's own file is found by it. */
    fixture_ingest_quoted(
        &f, "/data/rig/Arm.dsf",
        "{'file_version':'0.6.0.0','asset_info':{},'node_library':["
        "{'id':'Arm','type':'figure'},"
        "{'id':'Bend','type':'bone','parent':'#Arm','center_point':[{'id':'y','value':100}]},"
        "{'id':'Hand','type':'bone','parent':'#Bend',"
        " 'center_point':[{'id':'x','value':60},{'id':'y','value':100}]}],"
        "'modifier_library':[{'id':'Own','parent':'#Arm',"
        " 'channel':{'id':'value','type':'float','value':0},'formulas':["
        "  {'output':'Bend:#Bend?rotation/z','operations':[{'op':'push','url':'Arm:#Own?value'},"
        "   {'op':'push','val':90},{'op':'mult'}]}]}]}");
    answer = ask(&f, "{'figure':'/data/rig/Arm.dsf#Arm','channels':{'#Own?value':1}}");
    CHECK_INT(count_of(answer, "unmatched"), 0);
    CHECK_NEAR(pos(answer, "Hand", 1), 160, 1e-12);
    json_decref(answer);
    fixture_close(&f);
}

TEST(sums_that_overflow_together_warn_and_contribute_nothing)
{
    struct fixture f;
    /* Each formula is finite: 1e308 D (sum) and 10 (mult); their
     * combination is not, so A keeps its own value (0). */
    open_with(&f, DIAL("D", FORMULA(BONE("A", "rotation/z"),
                                    PUSH(DIAL_URL("D")) "," VAL(1e308) "," OP(
                                        "mult")) "," MULT(BONE("A", "rotation/z"), VAL(10))));
    json_t *answer = ask_values(&f, "'D?value':1");
    CHECK_NEAR(value_of(answer, "A", "rotation", 2), 0, 0);
    json_t *w = json_array_get(json_object_get(answer, "warnings"), 0);
    CHECK_STR(json_string_value(json_object_get(w, "code")), "formula-not-finite");
    CHECK(names_output(json_string_value(json_object_get(w, "output")), FIG "#A?rotation/z"));
    json_decref(answer);
    fixture_close(&f);
}

TEST(a_scene_dial_of_a_missing_morph_is_unresolved)
{
    struct fixture f;
    fixture_open(&f);
    fixture_ingest_quoted(&f, FIG, fig_text);
    /* The scene sets a dial of a morph file that is not in the cache. */
    fixture_ingest_quoted(
        &f, SCENE,
        "{'file_version':'0.6.0.0','asset_info':{'type':'scene'},'scene':{'nodes':["
        "{'id':'Fig-1','url':'" FIGURE "'}],"
        "'modifiers':[{'id':'CTRLBend-1','url':'" BEND_MORPH_URI "#CTRLBend',"
        " 'parent':'#Fig-1','channel':{'id':'value','current_value':1}}]}}");
    json_t *answer = ask(&f, "{'figure':'" SCENE "#Fig-1'}");
    CHECK_MSG(listed(json_object_get(answer, "unresolved"), BEND_MORPH_URI "#CTRLBend"),
              "unresolved: %s", json_dumps(json_object_get(answer, "unresolved"), 0));
    check_bent(answer, "B", "C", 0, 0, 0);
    json_decref(answer);
    /* It arrives: the scene's value applies. */
    fixture_ingest_quoted(&f, BEND_MORPH, MORPH_HEAD BEND_CONTROL MORPH_TAIL);
    answer = ask(&f, "{'figure':'" SCENE "#Fig-1'}");
    CHECK_INT(count_of(answer, "unresolved"), 0);
    check_bent(answer, "B", "C", 0, 30, 20);
    json_decref(answer);
    fixture_close(&f);
}

/* ---- bad formulas at ingest: the cache unchanged ------------------------- */

TEST(a_bad_formula_changes_nothing_in_the_cache)
{
    struct fixture f;
    struct err err;
    err_init(&err);
    fixture_open(&f);
    fixture_ingest_quoted(&f, FIG, fig_text);
    fixture_ingest_quoted(&f, MORPH, dials);
    struct cache_file before = {0};
    CHECK_INT(cache_get_file(f.cache, MORPH_KEY, &before, &err), 0);
    json_t *answer_before = ask_values(&f, "'D?value':1");
    /* 1024 pushes of 1 and 1023 adds: 2047 operations, past 1024. */
    char *long_ops = malloc(40 * 2048);
    size_t at = 0;
    for (int i = 0; i < 1024; i++)
        at += (size_t)sprintf(long_ops + at, "%s{'op':'push','val':1}", i ? "," : "");
    for (int i = 0; i < 1023; i++)
        at += (size_t)sprintf(long_ops + at, ",{'op':'add'}");
    struct {
        const char *operations; /* NULL: `whole` is the formula */
        const char *whole;
        const char *code;
        const char *field;
    } cases[] = {
        {VAL(2) "," OP("pow"), NULL, "unknown-formula-operation", "/operations/1"},
        {"{'op':'push'}", NULL, "invalid-formula-push", "/operations/0"},
        {"{'op':'push','val':'two'}", NULL, "invalid-formula-push", "/operations/0"},
        {VAL(2) "," OP("mult"), NULL, "formula-stack-underflow", "/operations/1"},
        {VAL(2) "," VAL(3), NULL, "formula-stack-result", "/operations"},
        {PUSH(DIAL_URL("D")) "," KNOT(0, 0) "," VAL(2) "," OP("spline_linear"), NULL,
         "invalid-formula-spline", "/operations/3"},
        {KNOT(0, 0), NULL, "invalid-formula-spline", "/operations/0"},
        {PUSH("Fig:D?value"), NULL, "invalid-formula-url", "/operations/0"},
        {long_ops, NULL, "formula-too-long", "/operations"},
        {NULL,
         "{'output':'" BONE("A", "rotation/z") "','stage':'product','operations':[" VAL(1) "]}",
         "invalid-formula", "/stage"},
        {NULL, "{'operations':[" VAL(1) "]}", "invalid-formula", "/output"},
        {NULL, "{'output':'" BONE("A", "rotation/z") "','operations':[]}", "invalid-formula",
         "/operations"},
        {NULL, "{'output':'A?rotation/z','operations':[" VAL(1) "]}", "invalid-formula-url",
         "/output"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char *formula = NULL, *text = NULL;
        if (cases[i].whole != NULL)
            formula = strdup(cases[i].whole);
        else if (asprintf(&formula, "{'output':'" BONE("A", "rotation/z") "','operations':[%s]}",
                          cases[i].operations) < 0)
            formula = NULL;
        /* The bad formula second, after a good one. */
        if (formula == NULL || asprintf(&text,
                                        MORPH_HEAD "{'id':'D'," ON_FIG ",'formulas':[" FORMULA(
                                            BONE("A", "rotation/z"), VAL(3)) ",%s]}" MORPH_TAIL,
                                        formula) < 0) {
            free(formula);
            harness_fail(__FILE__, __LINE__, "out of memory");
            continue;
        }
        char field[128];
        snprintf(field, sizeof field, "/modifier_library/0/formulas/1%s", cases[i].field);
        /* Over the stored version, and as a new file. */
        const char *paths[] = {MORPH, "/data/rig/Morphs/New.dsf"};
        for (int p = 0; p < 2; p++) {
            err_clear(&err);
            ingest_refused(&f, paths[p], text, &err);
            CHECK_INT(err.kind, ERR_UNPROCESSABLE);
            CHECK_MSG(err.code != NULL && strcmp(err.code, cases[i].code) == 0,
                      "case %zu: code %s, expected %s", i, err.code, cases[i].code);
            CHECK_MSG(err.field != NULL && strcmp(err.field, field) == 0,
                      "case %zu: field %s, expected %s", i, err.field, field);
        }
        err_clear(&err);
        struct cache_file after = {0};
        CHECK_INT(cache_get_file(f.cache, MORPH_KEY, &after, &err), 0);
        CHECK_STR(after.sha256, before.sha256);
        CHECK_INT(after.generation, before.generation);
        cache_file_free(&after);
        err_clear(&err);
        CHECK_INT(cache_get_file(f.cache, "/data/rig/morphs/new.dsf", &after, &err), -1);
        CHECK_STR(err.code, "file-not-found");
        cache_file_free(&after);
        json_t *answer_after = ask_values(&f, "'D?value':1");
        CHECK_MSG(answer_before != NULL && answer_after != NULL &&
                      json_equal(answer_before, answer_after),
                  "case %zu (%s) changed the answer", i, cases[i].code);
        json_decref(answer_after);
        free(text);
        free(formula);
    }
    free(long_ops);
    cache_file_free(&before);
    json_decref(answer_before);
    err_free(&err);
    fixture_close(&f);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "rig");
}
