/*
 * formula: DSON formulas checked once at ingest so that the query side can
 * run them in a tight loop without any check of its own.
 *
 * Parsing simulates the stack with the kind of every entry (a computed
 * number, a literal number, a knot), which is what lets spline knots and
 * their count be folded into the spline operation: at evaluation the stack
 * holds numbers only and its depth is known. The cache byte format repeats
 * the same checks on decode, because a corrupt row must not become an
 * out-of-bounds stack access at query time.
 */
#include "formula.h"

#include <assert.h>
#include <math.h>
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "channel_key.h"
#include "dson.h"
#include "uri.h"

/* ---- URLs --------------------------------------------------------------- */

void formula_url_free(struct formula_url *url)
{
    if (url == NULL)
        return;
    free(url->node);
    free(url->path);
    free(url->key);
    free(url->asset);
    free(url->property);
    memset(url, 0, sizeof *url);
}

static int invalid_formula_url(const char *text, struct err *err, const char *why)
{
    err_set(err, ERR_UNPROCESSABLE, "invalid-formula-url", "formula url \"%.200s\": %s", text, why);
    err_set_field(err, text);
    return -1;
}

/* A url that decodes to text that is not UTF-8: invalid-utf8, as anywhere else. */
static int not_utf8(const char *text, struct err *err, const char *why)
{
    err_set(err, ERR_INVALID, "invalid-utf8", "formula url \"%.200s\": %s", text, why);
    err_set_field(err, text);
    return -1;
}

/* uri_parse checks the raw text only; a decoded %01 would slip through. */
static bool has_control(const char *text)
{
    for (const unsigned char *p = (const unsigned char *)text; *p; p++)
        if (*p < 0x20 || *p == 0x7f)
            return true;
    return false;
}

static int parse_property(const char *property, int *slot)
{
    if (strcmp(property, "value") == 0 || strcmp(property, "value/value") == 0) {
        *slot = FORMULA_PROPERTY_VALUE;
        return 0;
    }
    if (channel_key_property(property, slot) == 0)
        return 0;
    *slot = FORMULA_PROPERTY_OTHER;
    return -1;
}

int formula_url_parse(const char *text, const char *file_path, struct formula_url *out,
                      struct err *err)
{
    struct uri parsed;
    struct err inner;
    char *base = NULL;
    int rc = -1;
    memset(out, 0, sizeof *out);
    memset(&parsed, 0, sizeof parsed);
    err_init(&inner);
    if (text == NULL)
        return invalid_formula_url("", err, "not a string");
    if (uri_parse(text, &parsed, &inner) != 0) {
        if (inner.kind == ERR_INTERNAL)
            err_nomem(err);
        else if (strcmp(inner.code, "invalid-utf8") == 0)
            not_utf8(text, err, inner.detail); /* the client's own 400, not a DSON rule */
        else
            invalid_formula_url(text, err, inner.detail);
        goto out;
    }
    if (parsed.explicit_scheme && parsed.scheme == URI_SCHEME_NAME) {
        invalid_formula_url(text, err,
                            "formulas address assets by id; the name scheme is not allowed");
        goto out;
    }
    if (parsed.node_selector != NULL) {
        invalid_formula_url(text, err, "a '#' comes before the ':' that ends the node");
        goto out;
    }
    if (parsed.asset_id == NULL) {
        invalid_formula_url(text, err, "there is no '#ASSET' part");
        goto out;
    }
    if (parsed.asset_id[0] == '\0') {
        invalid_formula_url(text, err, "the asset id after '#' is empty");
        goto out;
    }
    if (parsed.property == NULL || parsed.property[0] == '\0') {
        invalid_formula_url(text, err, "there is no '?PROPERTY' part");
        goto out;
    }
    if (has_control(parsed.asset_id) || has_control(parsed.property) ||
        (parsed.node_path != NULL && has_control(parsed.node_path))) {
        invalid_formula_url(text, err, "a control character is encoded in it");
        goto out;
    }

    if (parsed.file_path == NULL || parsed.file_path[0] == '\0') {
        if (file_path == NULL || file_path[0] == '\0') {
            invalid_formula_url(text, err, "it names the formula's own file, which is not known");
            goto out;
        }
        out->path = strdup(file_path);
        if (out->path == NULL)
            goto nomem;
    } else {
        bool absolute = parsed.file_path[0] == '/' || parsed.file_path[0] == '\\';
        if (!absolute && file_path != NULL) {
            base = uri_dirname(file_path);
            if (base == NULL)
                goto nomem;
        }
        if (uri_normalize_path(parsed.file_path, base, &out->path, &inner) != 0) {
            if (inner.kind == ERR_INTERNAL)
                err_nomem(err);
            else
                invalid_formula_url(text, err, inner.detail);
            goto out;
        }
    }
    out->key = uri_path_key(out->path);
    out->asset = strdup(parsed.asset_id);
    if (out->key == NULL || out->asset == NULL)
        goto nomem;
    /* "Figure:#id" is the usual same-file form; an empty NODE says nothing. */
    if (parsed.node_path != NULL && parsed.node_path[0] != '\0') {
        out->node = strdup(parsed.node_path);
        if (out->node == NULL)
            goto nomem;
    }
    if (parse_property(parsed.property, &out->slot) != 0) {
        out->property = strdup(parsed.property);
        if (out->property == NULL)
            goto nomem;
    }
    rc = 0;
    goto out;
nomem:
    err_nomem(err);
out:
    if (rc != 0)
        formula_url_free(out);
    free(base);
    uri_free(&parsed);
    err_free(&inner);
    return rc;
}

char *formula_url_text(const struct formula_url *url)
{
    char *node = NULL, *path = NULL, *asset = NULL, *property = NULL, *result = NULL;
    char slot_text[40];
    const char *property_text = slot_text;
    if (url == NULL || url->path == NULL || url->asset == NULL)
        return NULL;
    if (url->slot == FORMULA_PROPERTY_VALUE) {
        property_text = "value";
    } else if (url->slot >= 0 && url->slot < DSON_SLOT_COUNT) {
        enum dson_property p = dson_slot_property(url->slot);
        if (p == DSON_GENERAL_SCALE)
            (void)snprintf(slot_text, sizeof slot_text, "scale/general");
        else
            (void)snprintf(slot_text, sizeof slot_text, "%s/%s", dson_property_name(p),
                           dson_slot_axis_name(url->slot));
    } else {
        property = uri_encode(url->property != NULL ? url->property : "");
        if (property == NULL)
            goto out;
        property_text = property;
    }
    if (url->node != NULL && (node = uri_encode(url->node)) == NULL)
        goto out;
    path = uri_encode(url->path);
    asset = uri_encode(url->asset);
    if (path == NULL || asset == NULL)
        goto out;
    size_t len = (node != NULL ? strlen(node) + 1 : 0) + strlen(path) + 1 + strlen(asset) + 1 +
                 strlen(property_text) + 1;
    result = malloc(len);
    if (result == NULL)
        goto out;
    (void)snprintf(result, len, "%s%s%s#%s?%s", node != NULL ? node : "", node != NULL ? ":" : "",
                   path, asset, property_text);
out:
    free(node);
    free(path);
    free(asset);
    free(property);
    return result;
}

/* ---- Splines and evaluation --------------------------------------------- */

#define KNOT_X(k, i) ((k)[(i)*5])
#define KNOT_Y(k, i) ((k)[(i)*5 + 1])

/* The tangent of segment i's end at knot `at`, in units of segment i's
 * parameter (hence the width factor); `outgoing` picks the formula. */
static double tcb_tangent(const double *k, size_t n, size_t at, bool outgoing, double width)
{
    if (at == 0 || at + 1 >= n)
        return 0.0;
    double t = k[at * 5 + 2], c = k[at * 5 + 3], b = k[at * 5 + 4];
    double before = KNOT_Y(k, at) - KNOT_Y(k, at - 1);
    double after = KNOT_Y(k, at + 1) - KNOT_Y(k, at);
    double span = KNOT_X(k, at + 1) - KNOT_X(k, at - 1);
    double w_before, w_after;
    if (outgoing) {
        w_before = (1 - t) * (1 + c) * (1 + b);
        w_after = (1 - t) * (1 - c) * (1 - b);
    } else {
        w_before = (1 - t) * (1 - c) * (1 + b);
        w_after = (1 - t) * (1 + c) * (1 - b);
    }
    /* span > 0: the segment using this knot has a positive width. */
    return (w_before * before + w_after * after) / span * width;
}

double formula_spline(enum formula_opcode kind, const double *knots, size_t knot_count, double x)
{
    if (knot_count == 0)
        return 0.0;
    if (isnan(x))
        return x;
    if (x < KNOT_X(knots, 0))
        return KNOT_Y(knots, 0);
    /* The last knot at or below x: a duplicate x resolves to the later knot. */
    size_t lo = 0, hi = knot_count;
    while (hi - lo > 1) {
        size_t mid = lo + (hi - lo) / 2;
        if (KNOT_X(knots, mid) <= x)
            lo = mid;
        else
            hi = mid;
    }
    size_t i = lo;
    if (i + 1 >= knot_count || kind == FORMULA_OP_SPLINE_CONSTANT)
        return KNOT_Y(knots, i);
    /* x[i] <= x < x[i+1], so the width is never 0 here. */
    double x0 = KNOT_X(knots, i), y0 = KNOT_Y(knots, i);
    double width = KNOT_X(knots, i + 1) - x0, y1 = KNOT_Y(knots, i + 1);
    double u = (x - x0) / width;
    if (kind == FORMULA_OP_SPLINE_LINEAR)
        return y0 + (y1 - y0) * u;
    double m0 = tcb_tangent(knots, knot_count, i, true, width);
    double m1 = tcb_tangent(knots, knot_count, i + 1, false, width);
    double u2 = u * u, u3 = u2 * u;
    return (2 * u3 - 3 * u2 + 1) * y0 + (u3 - 2 * u2 + u) * m0 + (-2 * u3 + 3 * u2) * y1 +
           (u3 - u2) * m1;
}

int formula_evaluate(const struct formula_op *ops, size_t op_count, const double *inputs,
                     double *result)
{
    double stack[FORMULA_MAX_OPERATIONS];
    size_t top = 0;
    if (op_count == 0 || op_count > FORMULA_MAX_OPERATIONS)
        return -1;
    /* The underflow checks cost a predictable branch; they keep a caller's
     * hand-built program from writing outside the array. */
    for (size_t i = 0; i < op_count; i++) {
        const struct formula_op *op = &ops[i];
        double v;
        assert(top <= i); /* one push per operation at most: the stack cannot overflow */
        switch (op->code) {
        case FORMULA_OP_PUSH_NUMBER:
            stack[top++] = op->number;
            continue;
        case FORMULA_OP_PUSH_INPUT:
            v = inputs[op->input];
            if (!isfinite(v))
                return -1;
            stack[top++] = v;
            continue;
        case FORMULA_OP_ADD:
        case FORMULA_OP_SUB:
        case FORMULA_OP_MULT:
        case FORMULA_OP_DIV: {
            if (top < 2)
                return -1;
            double b = stack[--top], a = stack[top - 1];
            v = op->code == FORMULA_OP_ADD    ? a + b
                : op->code == FORMULA_OP_SUB  ? a - b
                : op->code == FORMULA_OP_MULT ? a * b
                                              : a / b;
            break;
        }
        case FORMULA_OP_INV:
            if (top < 1)
                return -1;
            v = 1.0 / stack[top - 1];
            break;
        case FORMULA_OP_NEG:
            if (top < 1)
                return -1;
            v = -stack[top - 1];
            break;
        case FORMULA_OP_SPLINE_LINEAR:
        case FORMULA_OP_SPLINE_CONSTANT:
        case FORMULA_OP_SPLINE_TCB:
            if (top < 1)
                return -1;
            v = formula_spline(op->code, op->knots, op->knot_count, stack[top - 1]);
            break;
        default:
            return -1;
        }
        if (!isfinite(v))
            return -1;
        stack[top - 1] = v;
    }
    if (top != 1)
        return -1;
    *result = stack[0];
    return 0;
}

/* The stack a program needs, or -1 when it under-runs, does not end with
 * one number, or reads an input that is not there. */
static int program_depth(const struct formula_op *ops, size_t op_count, size_t input_count,
                         size_t *depth)
{
    size_t top = 0, most = 0;
    for (size_t i = 0; i < op_count; i++) {
        switch (ops[i].code) {
        case FORMULA_OP_PUSH_INPUT:
            if (ops[i].input >= input_count)
                return -1;
            /* fall through */
        case FORMULA_OP_PUSH_NUMBER:
            top++;
            break;
        case FORMULA_OP_ADD:
        case FORMULA_OP_SUB:
        case FORMULA_OP_MULT:
        case FORMULA_OP_DIV:
            if (top < 2)
                return -1;
            top--;
            break;
        case FORMULA_OP_INV:
        case FORMULA_OP_NEG:
        case FORMULA_OP_SPLINE_LINEAR:
        case FORMULA_OP_SPLINE_CONSTANT:
        case FORMULA_OP_SPLINE_TCB:
            if (top < 1)
                return -1;
            break;
        default:
            return -1;
        }
        if (top > most)
            most = top;
    }
    if (top != 1)
        return -1;
    *depth = most;
    return 0;
}

/* ---- Parsing ------------------------------------------------------------ */

void formula_free(struct formula *formula)
{
    if (formula == NULL)
        return;
    formula_url_free(&formula->output);
    if (formula->ops != NULL)
        for (size_t i = 0; i < formula->op_count; i++)
            free(formula->ops[i].knots);
    free(formula->ops);
    if (formula->inputs != NULL)
        for (size_t i = 0; i < formula->input_count; i++)
            formula_url_free(&formula->inputs[i]);
    free(formula->inputs);
    memset(formula, 0, sizeof *formula);
}

/* What the parse-time stack knows of an entry. */
enum entry_kind { ENTRY_NUMBER = 0, ENTRY_LITERAL, ENTRY_KNOT };

struct entry {
    enum entry_kind kind;
    int knot_len; /* KNOT: 2 or 5 as written */
    size_t op;    /* index of the operation that pushed it */
    double v[5];  /* LITERAL: v[0]; KNOT: x, y, t, c, b */
};

static int fail(struct err *err, const char *pointer, const char *suffix, long op_index,
                const char *code, const char *fmt, ...) __attribute__((format(printf, 6, 7)));

/* Records a validation error at pointer + suffix (+ "/N" when op_index >= 0). */
static int fail(struct err *err, const char *pointer, const char *suffix, long op_index,
                const char *code, const char *fmt, ...)
{
    char detail[sizeof err->detail];
    char field[sizeof err->field];
    va_list ap;
    va_start(ap, fmt);
    (void)vsnprintf(detail, sizeof detail, fmt, ap);
    va_end(ap);
    if (op_index >= 0)
        (void)snprintf(field, sizeof field, "%s%s/%ld", pointer, suffix, op_index);
    else
        (void)snprintf(field, sizeof field, "%s%s", pointer, suffix);
    err_set(err, ERR_UNPROCESSABLE, code, "%s: %s", field, detail);
    err_set_field(err, field);
    return -1;
}

/* A url error keeps formula_url_parse's code and detail, with our field. */
static int url_failed(struct err *err, const char *pointer, const char *suffix, long op_index)
{
    if (err == NULL || err->kind == ERR_INTERNAL)
        return -1;
    char field[sizeof err->field];
    if (op_index >= 0)
        (void)snprintf(field, sizeof field, "%s%s/%ld", pointer, suffix, op_index);
    else
        (void)snprintf(field, sizeof field, "%s%s", pointer, suffix);
    err_set_field(err, field);
    return -1;
}

/* val: a finite number, or a knot [x, y] / [x, y, t, c, b] of finite numbers. */
static int read_val(json_t *val, struct entry *entry)
{
    if (json_is_number(val)) {
        entry->kind = ENTRY_LITERAL;
        entry->v[0] = json_number_value(val);
        return isfinite(entry->v[0]) ? 0 : -1;
    }
    if (!json_is_array(val))
        return -1;
    size_t len = json_array_size(val);
    if (len != 2 && len != 5)
        return -1;
    entry->kind = ENTRY_KNOT;
    entry->knot_len = (int)len;
    memset(entry->v, 0, sizeof entry->v);
    for (size_t i = 0; i < len; i++) {
        json_t *item = json_array_get(val, i);
        if (!json_is_number(item))
            return -1;
        entry->v[i] = json_number_value(item);
        if (!isfinite(entry->v[i]))
            return -1;
    }
    return 0;
}

static int op_code_of(const char *name, enum formula_opcode *code)
{
    static const struct {
        const char *name;
        enum formula_opcode code;
    } names[] = {
        {"push", FORMULA_OP_PUSH_NUMBER},
        {"add", FORMULA_OP_ADD},
        {"sub", FORMULA_OP_SUB},
        {"mult", FORMULA_OP_MULT},
        {"div", FORMULA_OP_DIV},
        {"inv", FORMULA_OP_INV},
        {"neg", FORMULA_OP_NEG},
        {"spline_linear", FORMULA_OP_SPLINE_LINEAR},
        {"spline_constant", FORMULA_OP_SPLINE_CONSTANT},
        {"spline_tcb", FORMULA_OP_SPLINE_TCB},
    };
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++) {
        if (strcmp(name, names[i].name) == 0) {
            *code = names[i].code;
            return 0;
        }
    }
    return -1;
}

/* Stable by x, so that knots written with one x keep their written order. */
static void sort_knots(double *knots, size_t count)
{
    for (size_t i = 1; i < count; i++) {
        double knot[5];
        memcpy(knot, knots + i * 5, sizeof knot);
        size_t j = i;
        while (j > 0 && knots[(j - 1) * 5] > knot[0]) {
            memcpy(knots + j * 5, knots + (j - 1) * 5, sizeof knot);
            j--;
        }
        memcpy(knots + j * 5, knot, sizeof knot);
    }
}

static const char *spline_name(enum formula_opcode code)
{
    return code == FORMULA_OP_SPLINE_LINEAR     ? "spline_linear"
           : code == FORMULA_OP_SPLINE_CONSTANT ? "spline_constant"
                                                : "spline_tcb";
}

/*
 * Folds the spline at JSON index `index` into ops[*emitted]: pops N, the
 * knots and x from `stack`. N sits on top only if the operation just
 * before was its push (every operation pushes exactly one entry and none
 * uncovers an older one), so its PUSH_NUMBER is the last emitted op; the
 * knots emitted nothing.
 */
static int fold_spline(enum formula_opcode code, size_t index, struct entry *stack, size_t *top,
                       struct formula *out, const char *pointer, struct err *err)
{
    const char *name = spline_name(code);
    long at = (long)index;
    if (*top == 0)
        return fail(err, pointer, "/operations", at, "formula-stack-underflow",
                    "%s on an empty stack", name);
    const struct entry *n_entry = &stack[*top - 1];
    double n = n_entry->v[0];
    if (n_entry->kind != ENTRY_LITERAL || !(n >= 1) || n != floor(n))
        return fail(err, pointer, "/operations", at, "invalid-formula-spline",
                    "%s needs the knot count, a whole number >= 1 pushed by val, on top", name);
    size_t below = *top - 1;
    if (n > (double)below)
        return fail(err, pointer, "/operations", at, "invalid-formula-spline",
                    "%s: %.0f knots are announced but the stack holds %zu entries below", name, n,
                    below);
    size_t count = (size_t)n;
    size_t first = below - count;
    for (size_t i = first; i < below; i++) {
        if (stack[i].kind != ENTRY_KNOT)
            return fail(err, pointer, "/operations", at, "invalid-formula-spline",
                        "%s: %zu knots are announced but operation %zu pushed no knot", name, count,
                        stack[i].op);
        if (stack[i].knot_len == 5 && code != FORMULA_OP_SPLINE_TCB)
            return fail(err, pointer, "/operations", at, "invalid-formula-spline",
                        "%s takes [x, y] knots; operation %zu pushed [x, y, t, c, b]", name,
                        stack[i].op);
    }
    if (first == 0)
        return fail(err, pointer, "/operations", at, "formula-stack-underflow",
                    "%s has no input below its knots", name);
    if (stack[first - 1].kind == ENTRY_KNOT)
        return fail(err, pointer, "/operations", at, "invalid-formula-spline",
                    "%s: %zu knots are announced but there are more", name, count);
    double *knots = malloc(count * 5 * sizeof *knots);
    if (knots == NULL)
        return err_nomem(err);
    for (size_t i = 0; i < count; i++)
        memcpy(knots + i * 5, stack[first + i].v, 5 * sizeof *knots);
    sort_knots(knots, count);
    struct formula_op *op = &out->ops[out->op_count - 1];
    op->code = code;
    op->number = 0;
    op->knot_count = count;
    op->knots = knots;
    /* x's entry becomes the spline's result. */
    stack[first - 1].kind = ENTRY_NUMBER;
    stack[first - 1].op = index;
    *top = first;
    return 0;
}

static int parse_push(json_t *item, size_t index, struct entry *stack, size_t *top,
                      struct formula *out, const char *file_path, const char *pointer,
                      struct err *err)
{
    long at = (long)index;
    json_t *url = json_object_get(item, "url");
    json_t *val = json_object_get(item, "val");
    struct entry *entry = &stack[*top];
    memset(entry, 0, sizeof *entry);
    entry->op = index;
    if (url != NULL && val != NULL)
        return fail(err, pointer, "/operations", at, "invalid-formula-push",
                    "a push has either a url or a val, not both");
    if (url != NULL) {
        if (!json_is_string(url))
            return fail(err, pointer, "/operations", at, "invalid-formula-push",
                        "a push url must be a string");
        struct formula_url *input = &out->inputs[out->input_count];
        if (formula_url_parse(json_string_value(url), file_path, input, err) != 0)
            return url_failed(err, pointer, "/operations", at);
        struct formula_op *op = &out->ops[out->op_count++];
        op->code = FORMULA_OP_PUSH_INPUT;
        op->input = out->input_count++;
        entry->kind = ENTRY_NUMBER;
    } else if (val != NULL) {
        if (read_val(val, entry) != 0)
            return fail(err, pointer, "/operations", at, "invalid-formula-push",
                        "a push val must be a number or a knot [x, y] or [x, y, t, c, b]");
        if (entry->kind == ENTRY_LITERAL) {
            struct formula_op *op = &out->ops[out->op_count++];
            op->code = FORMULA_OP_PUSH_NUMBER;
            op->number = entry->v[0];
        }
    } else {
        return fail(err, pointer, "/operations", at, "invalid-formula-push",
                    "a push needs a url or a val");
    }
    (*top)++;
    return 0;
}

static int parse_operations(json_t *operations, const char *file_path, const char *pointer,
                            struct formula *out, struct err *err)
{
    size_t count = json_array_size(operations);
    struct entry *stack = malloc(count * sizeof *stack);
    size_t top = 0;
    int rc = -1;
    out->ops = calloc(count, sizeof *out->ops);
    out->inputs = calloc(count, sizeof *out->inputs);
    if (stack == NULL || out->ops == NULL || out->inputs == NULL) {
        err_nomem(err);
        goto out;
    }
    for (size_t i = 0; i < count; i++) {
        long at = (long)i;
        json_t *item = json_array_get(operations, i);
        json_t *name = json_is_object(item) ? json_object_get(item, "op") : NULL;
        enum formula_opcode code;
        if (!json_is_string(name) || op_code_of(json_string_value(name), &code) != 0) {
            fail(err, pointer, "/operations", at, "unknown-formula-operation",
                 "operation %.60s is not push, add, sub, mult, div, inv, neg or spline_*",
                 json_is_string(name) ? json_string_value(name) : "(without a string op)");
            goto out;
        }
        if (code == FORMULA_OP_PUSH_NUMBER) {
            if (parse_push(item, i, stack, &top, out, file_path, pointer, err) != 0)
                goto out;
            continue;
        }
        if (code == FORMULA_OP_SPLINE_LINEAR || code == FORMULA_OP_SPLINE_CONSTANT ||
            code == FORMULA_OP_SPLINE_TCB) {
            if (fold_spline(code, i, stack, &top, out, pointer, err) != 0)
                goto out;
            continue;
        }
        size_t pops = (code == FORMULA_OP_INV || code == FORMULA_OP_NEG) ? 1 : 2;
        if (top < pops) {
            fail(err, pointer, "/operations", at, "formula-stack-underflow",
                 "%s pops %zu numbers but the stack holds %zu", json_string_value(name), pops, top);
            goto out;
        }
        for (size_t k = top - pops; k < top; k++) {
            if (stack[k].kind == ENTRY_KNOT) {
                fail(err, pointer, "/operations", at, "invalid-formula-spline",
                     "%s pops the knot of operation %zu; knots belong under a spline",
                     json_string_value(name), stack[k].op);
                goto out;
            }
        }
        top -= pops;
        stack[top].kind = ENTRY_NUMBER;
        stack[top].op = i;
        top++;
        out->ops[out->op_count].code = code;
        out->op_count++;
    }
    for (size_t k = 0; k < top; k++) {
        if (stack[k].kind == ENTRY_KNOT) {
            fail(err, pointer, "/operations", (long)stack[k].op, "invalid-formula-spline",
                 "a knot that no spline takes");
            goto out;
        }
    }
    if (top != 1) {
        fail(err, pointer, "/operations", -1, "formula-stack-result",
             "the operations leave %zu numbers on the stack, not 1", top);
        goto out;
    }
    /* The folding dropped pushes, so the depth is that of the program. */
    if (program_depth(out->ops, out->op_count, out->input_count, &out->stack_depth) != 0) {
        err_set(err, ERR_INTERNAL, "internal", "%s: the checked formula does not run", pointer);
        goto out;
    }
    /* Formulas live in caches by the ten thousand: give back the slack. */
    struct formula_op *ops = realloc(out->ops, out->op_count * sizeof *ops);
    if (ops != NULL)
        out->ops = ops;
    if (out->input_count == 0) {
        free(out->inputs);
        out->inputs = NULL;
    } else {
        struct formula_url *inputs = realloc(out->inputs, out->input_count * sizeof *inputs);
        if (inputs != NULL)
            out->inputs = inputs;
    }
    rc = 0;
out:
    free(stack);
    return rc;
}

/* Written once at startup (formula_set_max_operations), read by every thread after. */
static size_t max_operations = FORMULA_MAX_OPERATIONS;

void formula_set_max_operations(size_t count)
{
    max_operations = count > 0 && count <= FORMULA_MAX_OPERATIONS ? count : FORMULA_MAX_OPERATIONS;
}

size_t formula_max_operations(void)
{
    return max_operations;
}

int formula_parse(json_t *object, const char *file_path, const char *pointer, struct formula *out,
                  struct err *err)
{
    memset(out, 0, sizeof *out);
    if (pointer == NULL)
        pointer = "";
    if (!json_is_object(object))
        return fail(err, pointer, "", -1, "invalid-formula", "a formula must be an object");
    json_t *output = json_object_get(object, "output");
    if (!json_is_string(output))
        return fail(err, pointer, "/output", -1, "invalid-formula",
                    "a formula needs an output url string");
    if (formula_url_parse(json_string_value(output), file_path, &out->output, err) != 0)
        return url_failed(err, pointer, "/output", -1);
    json_t *stage = json_object_get(object, "stage");
    if (stage != NULL) {
        const char *word = json_is_string(stage) ? json_string_value(stage) : "";
        if (strcmp(word, "sum") == 0)
            out->stage = FORMULA_STAGE_SUM;
        else if (strcmp(word, "mult") == 0 || strcmp(word, "multiply") == 0)
            out->stage = FORMULA_STAGE_MULT;
        else
            return fail(err, pointer, "/stage", -1, "invalid-formula",
                        "stage must be \"sum\" or \"mult\"");
    }
    json_t *operations = json_object_get(object, "operations");
    if (!json_is_array(operations) || json_array_size(operations) == 0)
        return fail(err, pointer, "/operations", -1, "invalid-formula",
                    "operations must be a non-empty array");
    if (json_array_size(operations) > max_operations)
        return fail(err, pointer, "/operations", -1, "formula-too-long",
                    "%zu operations, more than the %zu allowed (max_formula_operations)",
                    json_array_size(operations), max_operations);
    return parse_operations(operations, file_path, pointer, out, err);
}

/* ---- The cache byte format ------------------------------------------------
 *
 *   byte    0xF1 (format 1)
 *   byte    stage
 *   varint  stack_depth
 *   url     output
 *   varint  input count, then the input urls
 *   varint  op count, then per op: byte opcode and
 *             PUSH_NUMBER  f64
 *             PUSH_INPUT   varint index
 *             SPLINE_*     byte 1 when t/c/b are stored, varint knot count,
 *                          per knot f64 x, f64 y [, f64 t, c, b]
 *   url:    byte flags (1 node, 2 property), varint slot + 2, then strings
 *           [node] path asset [property]; a string is a varint length and bytes
 *
 * Varints are LEB128, f64 are IEEE little-endian. The key is not stored: it
 * is the path's, and recomputing it is cheaper than reading it.
 */

#define FORMAT_MAGIC 0xF1u

struct writer {
    unsigned char *data;
    size_t len, cap;
    bool failed;  /* out of memory */
    bool invalid; /* a formula that formula_parse cannot have made */
};

static void put_bytes(struct writer *w, const void *bytes, size_t n)
{
    if (w->failed)
        return;
    if (w->cap - w->len < n) {
        size_t cap = w->cap != 0 ? w->cap : 128;
        while (cap - w->len < n)
            cap *= 2;
        unsigned char *data = realloc(w->data, cap);
        if (data == NULL) {
            w->failed = true;
            return;
        }
        w->data = data;
        w->cap = cap;
    }
    memcpy(w->data + w->len, bytes, n);
    w->len += n;
}

static void put_byte(struct writer *w, unsigned value)
{
    unsigned char b = (unsigned char)value;
    put_bytes(w, &b, 1);
}

static void put_varint(struct writer *w, uint64_t value)
{
    unsigned char buffer[10];
    size_t n = 0;
    do {
        buffer[n] = (unsigned char)(value & 0x7f);
        value >>= 7;
        if (value != 0)
            buffer[n] |= 0x80;
        n++;
    } while (value != 0);
    put_bytes(w, buffer, n);
}

static void put_double(struct writer *w, double value)
{
    uint64_t bits;
    unsigned char buffer[8];
    memcpy(&bits, &value, sizeof bits);
    for (int i = 0; i < 8; i++)
        buffer[i] = (unsigned char)(bits >> (8 * i));
    put_bytes(w, buffer, 8);
}

static void put_string(struct writer *w, const char *text)
{
    size_t len = strlen(text);
    put_varint(w, len);
    put_bytes(w, text, len);
}

static void put_url(struct writer *w, const struct formula_url *url)
{
    if (url->path == NULL || url->asset == NULL || url->path[0] == '\0' || url->asset[0] == '\0' ||
        url->slot < FORMULA_PROPERTY_OTHER || url->slot >= DSON_SLOT_COUNT ||
        (url->property != NULL) != (url->slot == FORMULA_PROPERTY_OTHER) ||
        (url->property != NULL && url->property[0] == '\0') ||
        (url->node != NULL && url->node[0] == '\0')) {
        w->invalid = true;
        return;
    }
    put_byte(w, (url->node != NULL ? 1u : 0u) | (url->property != NULL ? 2u : 0u));
    put_varint(w, (uint64_t)url->slot + 2);
    if (url->node != NULL)
        put_string(w, url->node);
    put_string(w, url->path);
    put_string(w, url->asset);
    if (url->property != NULL)
        put_string(w, url->property);
}

int formula_encode(const struct formula *formula, unsigned char **out, size_t *size,
                   struct err *err)
{
    struct writer w = {0};
    *out = NULL;
    *size = 0;
    put_byte(&w, FORMAT_MAGIC);
    put_byte(&w, (unsigned)formula->stage);
    put_varint(&w, formula->stack_depth);
    put_url(&w, &formula->output);
    put_varint(&w, formula->input_count);
    for (size_t i = 0; i < formula->input_count; i++)
        put_url(&w, &formula->inputs[i]);
    put_varint(&w, formula->op_count);
    for (size_t i = 0; i < formula->op_count; i++) {
        const struct formula_op *op = &formula->ops[i];
        put_byte(&w, (unsigned)op->code);
        switch (op->code) {
        case FORMULA_OP_PUSH_NUMBER:
            put_double(&w, op->number);
            break;
        case FORMULA_OP_PUSH_INPUT:
            put_varint(&w, op->input);
            break;
        case FORMULA_OP_SPLINE_LINEAR:
        case FORMULA_OP_SPLINE_CONSTANT:
        case FORMULA_OP_SPLINE_TCB: {
            bool tcb = false;
            if (op->knot_count == 0 || op->knots == NULL)
                w.invalid = true;
            for (size_t k = 0; k < op->knot_count && op->knots != NULL; k++)
                if (op->knots[k * 5 + 2] != 0 || op->knots[k * 5 + 3] != 0 ||
                    op->knots[k * 5 + 4] != 0)
                    tcb = true;
            put_byte(&w, tcb ? 1u : 0u);
            put_varint(&w, op->knot_count);
            for (size_t k = 0; k < op->knot_count && op->knots != NULL; k++)
                for (int j = 0; j < (tcb ? 5 : 2); j++)
                    put_double(&w, op->knots[k * 5 + (size_t)j]);
            break;
        }
        case FORMULA_OP_ADD:
        case FORMULA_OP_SUB:
        case FORMULA_OP_MULT:
        case FORMULA_OP_DIV:
        case FORMULA_OP_INV:
        case FORMULA_OP_NEG:
            break;
        default:
            w.invalid = true;
            break;
        }
    }
    /* Refused here rather than on decode, where it would look like corruption. */
    size_t depth;
    if ((unsigned)formula->stage > FORMULA_STAGE_MULT ||
        program_depth(formula->ops, formula->op_count, formula->input_count, &depth) != 0 ||
        depth != formula->stack_depth)
        w.invalid = true;
    if (w.invalid || w.failed) {
        free(w.data);
        if (w.failed)
            return err_nomem(err);
        return err_set(err, ERR_INTERNAL, "internal",
                       "formula_encode: the formula is not one formula_parse made");
    }
    *out = w.data;
    *size = w.len;
    return 0;
}

struct reader {
    const unsigned char *p, *end;
    bool bad;
};

static unsigned get_byte(struct reader *r)
{
    if (r->bad || r->p >= r->end) {
        r->bad = true;
        return 0;
    }
    return *r->p++;
}

static uint64_t get_varint(struct reader *r)
{
    uint64_t value = 0;
    for (int shift = 0; shift < 64; shift += 7) {
        if (r->bad || r->p >= r->end)
            break;
        unsigned char b = *r->p++;
        value |= (uint64_t)(b & 0x7f) << shift;
        if ((b & 0x80) == 0)
            return value;
    }
    r->bad = true;
    return 0;
}

static double get_double(struct reader *r)
{
    if (r->bad || r->end - r->p < 8) {
        r->bad = true;
        return 0;
    }
    uint64_t bits = 0;
    for (int i = 0; i < 8; i++)
        bits |= (uint64_t)r->p[i] << (8 * i);
    r->p += 8;
    double value;
    memcpy(&value, &bits, sizeof value);
    if (!isfinite(value))
        r->bad = true;
    return value;
}

/* A non-empty string without NUL, or NULL (bad or out of memory: *nomem). */
static char *get_string(struct reader *r, bool *nomem)
{
    uint64_t len = get_varint(r);
    if (r->bad || len == 0 || len > (uint64_t)(r->end - r->p) ||
        memchr(r->p, '\0', (size_t)len) != NULL) {
        r->bad = true;
        return NULL;
    }
    char *text = malloc((size_t)len + 1);
    if (text == NULL) {
        *nomem = true;
        return NULL;
    }
    memcpy(text, r->p, (size_t)len);
    text[len] = '\0';
    r->p += len;
    return text;
}

static int get_url(struct reader *r, struct formula_url *url, bool *nomem)
{
    unsigned flags = get_byte(r);
    uint64_t slot = get_varint(r);
    if (r->bad || (flags & ~3u) != 0 || slot >= (uint64_t)DSON_SLOT_COUNT + 2)
        return -1;
    url->slot = (int)slot - 2;
    /* A property is kept exactly when the slot cannot say it. */
    if (((flags & 2u) != 0) != (url->slot == FORMULA_PROPERTY_OTHER))
        return -1;
    if ((flags & 1u) != 0 && (url->node = get_string(r, nomem)) == NULL)
        return -1;
    if ((url->path = get_string(r, nomem)) == NULL || (url->asset = get_string(r, nomem)) == NULL)
        return -1;
    if ((flags & 2u) != 0 && (url->property = get_string(r, nomem)) == NULL)
        return -1;
    if ((url->key = uri_path_key(url->path)) == NULL) {
        *nomem = true;
        return -1;
    }
    return 0;
}

static int get_op(struct reader *r, struct formula_op *op, bool *nomem)
{
    unsigned code = get_byte(r);
    if (r->bad || code > FORMULA_OP_SPLINE_TCB)
        return -1;
    op->code = (enum formula_opcode)code;
    switch (op->code) {
    case FORMULA_OP_PUSH_NUMBER:
        op->number = get_double(r);
        break;
    case FORMULA_OP_PUSH_INPUT:
        op->input = (size_t)get_varint(r);
        break;
    case FORMULA_OP_SPLINE_LINEAR:
    case FORMULA_OP_SPLINE_CONSTANT:
    case FORMULA_OP_SPLINE_TCB: {
        unsigned tcb = get_byte(r);
        uint64_t count = get_varint(r);
        size_t stored = tcb ? 5 : 2;
        if (r->bad || tcb > 1 || count == 0 || count > (uint64_t)(r->end - r->p) / (stored * 8))
            return -1;
        op->knots = calloc((size_t)count * 5, sizeof *op->knots);
        if (op->knots == NULL) {
            *nomem = true;
            return -1;
        }
        op->knot_count = (size_t)count;
        for (size_t k = 0; k < op->knot_count; k++) {
            for (size_t j = 0; j < stored; j++)
                op->knots[k * 5 + j] = get_double(r);
            if (k > 0 && !(op->knots[k * 5] >= op->knots[(k - 1) * 5]))
                r->bad = true;
        }
        break;
    }
    default:
        break;
    }
    return r->bad ? -1 : 0;
}

int formula_decode(const void *data, size_t size, struct formula *out, struct err *err)
{
    struct reader r = {data, (const unsigned char *)data + size, false};
    bool nomem = false;
    memset(out, 0, sizeof *out);
    if (data == NULL)
        goto corrupt;
    if (get_byte(&r) != FORMAT_MAGIC)
        goto corrupt;
    unsigned stage = get_byte(&r);
    uint64_t depth = get_varint(&r);
    if (r.bad || stage > FORMULA_STAGE_MULT || depth == 0 || depth > FORMULA_MAX_OPERATIONS)
        goto corrupt;
    out->stage = (enum formula_stage)stage;
    if (get_url(&r, &out->output, &nomem) != 0)
        goto fail;
    /* Counts are bounded before allocating, so a corrupt count cannot ask
     * for gigabytes: every url and op takes at least one byte. */
    uint64_t inputs = get_varint(&r);
    if (r.bad || inputs > FORMULA_MAX_OPERATIONS || inputs > (uint64_t)(r.end - r.p))
        goto corrupt;
    if (inputs > 0) {
        out->inputs = calloc((size_t)inputs, sizeof *out->inputs);
        if (out->inputs == NULL)
            goto nomem;
    }
    for (size_t i = 0; i < inputs; i++) {
        out->input_count = i + 1;
        if (get_url(&r, &out->inputs[i], &nomem) != 0)
            goto fail;
    }
    uint64_t ops = get_varint(&r);
    if (r.bad || ops == 0 || ops > FORMULA_MAX_OPERATIONS || ops > (uint64_t)(r.end - r.p))
        goto corrupt;
    out->ops = calloc((size_t)ops, sizeof *out->ops);
    if (out->ops == NULL)
        goto nomem;
    for (size_t i = 0; i < ops; i++) {
        out->op_count = i + 1;
        if (get_op(&r, &out->ops[i], &nomem) != 0)
            goto fail;
    }
    if (r.p != r.end)
        goto corrupt;
    size_t simulated;
    if (program_depth(out->ops, out->op_count, out->input_count, &simulated) != 0 ||
        simulated != depth)
        goto corrupt;
    out->stack_depth = simulated;
    return 0;
fail:
    if (nomem)
        goto nomem;
corrupt:
    err_set(err, ERR_INTERNAL, "cache-corrupt",
            "a stored formula's %zu bytes are not ones formula_encode wrote", size);
    return -1;
nomem:
    return err_nomem(err);
}
