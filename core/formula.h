/*
 * formula: DSON formulas (ERC): parsed and checked at ingest, stored as a
 * compact program, evaluated at query time.
 *
 * A formula is {"output": URL, "operations": [...], "stage": "sum"|"mult"}.
 * URLs are [NODE:][FILE]#ASSET?PROPERTY: FILE empty is the formula's own
 * file; ASSET is a node or modifier id of FILE; NODE, when present, is the
 * definition id of the node the asset sits on. PROPERTY is "value" (a
 * modifier's channel) or a node transform channel (rotation/x ...,
 * scale/general, general_scale), with an optional trailing "/value".
 *
 * Operations are RPN; the top of the stack is the result. Spline knots are
 * literals, so they are folded into the spline operation at parse time and
 * the stack at evaluation holds numbers only.
 */
#ifndef DSOND_FORMULA_H
#define DSOND_FORMULA_H

#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>

#include "err.h"

/* Operations in one formula at most, whatever --max-formula-operations
 * says: the evaluator's stack is sized for it, and formulas stored under
 * a higher setting still decode. Past the setting: 422 formula-too-long. */
#define FORMULA_MAX_OPERATIONS 1024

/* formula_url.slot for what is not a node transform channel. */
enum {
    FORMULA_PROPERTY_VALUE = -1, /* a modifier's "value" channel */
    FORMULA_PROPERTY_OTHER = -2  /* a property transforms never read (Visible, ...) */
};

/* A property URL, split and normalised. */
struct formula_url {
    char *node;     /* decoded NODE (a definition id), NULL when absent */
    char *path;     /* normalised decoded file path; the formula's own file when FILE is empty */
    char *key;      /* uri_path_key(path) */
    char *asset;    /* decoded ASSET id */
    int slot;       /* dson_slot of a node channel, or FORMULA_PROPERTY_* */
    char *property; /* decoded PROPERTY as written when slot is FORMULA_PROPERTY_OTHER
                       (formula_url_text needs it back); NULL otherwise, as the slot
                       says all there is */
};

/*
 * Parses `text` against the file `file_path` (normalised) into *out (new
 * members; formula_url_free, also after a failure). Errors:
 * ERR_UNPROCESSABLE "invalid-formula-url" (field = `text`: no '#ASSET', an
 * empty asset, no '?PROPERTY', a path that uri_normalize_path refuses, bad
 * encoding such as %00, control characters, the name:// scheme);
 * ERR_INVALID "invalid-utf8" (field = `text`) when it, or a part of it once
 * percent-decoded, is not UTF-8; ERR_INTERNAL. A property outside the list is not an error: slot is
 * FORMULA_PROPERTY_OTHER. "value" and "value/value" are FORMULA_PROPERTY_VALUE.
 */
int formula_url_parse(const char *text, const char *file_path, struct formula_url *out,
                      struct err *err);
/* Releases members and zeroes. Accepts NULL. */
void formula_url_free(struct formula_url *url);
/* The URL as DSON writes it, encoded: [NODE:]PATH#ASSET?PROPERTY (new; NULL on OOM). */
char *formula_url_text(const struct formula_url *url);

enum formula_opcode {
    FORMULA_OP_PUSH_NUMBER = 0,
    FORMULA_OP_PUSH_INPUT,
    FORMULA_OP_ADD,
    FORMULA_OP_SUB,
    FORMULA_OP_MULT,
    FORMULA_OP_DIV,
    FORMULA_OP_INV,
    FORMULA_OP_NEG,
    FORMULA_OP_SPLINE_LINEAR,
    FORMULA_OP_SPLINE_CONSTANT,
    FORMULA_OP_SPLINE_TCB
};

struct formula_op {
    enum formula_opcode code;
    double number;     /* PUSH_NUMBER */
    size_t input;      /* PUSH_INPUT: index into formula.inputs */
    size_t knot_count; /* SPLINE_*: at least 1 */
    double *knots;     /* SPLINE_*: 5 doubles per knot (x, y, t, c, b), sorted by x;
                          t = c = b = 0 for knots written as [x, y]. Owned. */
};

enum formula_stage { FORMULA_STAGE_SUM = 0, FORMULA_STAGE_MULT };

struct formula {
    struct formula_url output;
    enum formula_stage stage;
    struct formula_op *ops;
    size_t op_count;
    struct formula_url *inputs; /* one per push of a url, in operation order */
    size_t input_count;
    size_t stack_depth; /* the most numbers on the stack at once */
};

/* Sets the operations bound formula_parse applies (1 to FORMULA_MAX_OPERATIONS,
 * which it is until set). Process-wide: set once at startup, before any
 * thread parses. */
void formula_set_max_operations(size_t count);

/* The bound formula_parse applies now. */
size_t formula_max_operations(void);

/*
 * Parses and checks one formula object `object` (borrowed) of the file at
 * `file_path` (normalised). `pointer` is the formula's JSON pointer, used as
 * the error's field (with "/operations/N" appended where one operation is at
 * fault). *out is new (formula_free, also after a failure).
 * Errors, all ERR_UNPROCESSABLE:
 *   "invalid-formula"            not an object; output missing or not a string;
 *                                operations not a non-empty array; unknown stage
 *   "invalid-formula-url"        an output or push url that does not parse
 *   "unknown-formula-operation"  an op that is not push/add/sub/mult/div/inv/neg/spline_*
 *   "invalid-formula-push"       a push with neither url nor val, or a val that is neither
 *                                a number nor a knot ([x, y] or [x, y, t, c, b])
 *   "formula-stack-underflow"    an operation that pops more than the stack holds
 *   "formula-stack-result"       a stack that does not end with exactly one number
 *   "invalid-formula-spline"     N not a literal whole number, N not matching the knots
 *                                before it, a knot anywhere but under a spline
 *   "formula-too-long"           more than formula_max_operations() operations
 * and ERR_INVALID "invalid-utf8" for a url that decodes to text that is not
 * UTF-8 (field as for "invalid-formula-url").
 */
int formula_parse(json_t *object, const char *file_path, const char *pointer, struct formula *out,
                  struct err *err);

/* Releases everything of `formula` and zeroes it. Accepts NULL. */
void formula_free(struct formula *formula);

/*
 * A parsed formula as a compact byte string for the cache, and back:
 * decoding is much cheaper than parsing JSON again. *out is new (free).
 * formula_decode errors: ERR_INTERNAL "cache-corrupt" for bytes that
 * formula_encode did not write; *out is new (formula_free).
 * formula_encode errors: ERR_INTERNAL "internal" for a formula that
 * formula_parse cannot have made (so that decode never calls it corrupt);
 * "out-of-memory".
 */
int formula_encode(const struct formula *formula, unsigned char **out, size_t *size,
                   struct err *err);
int formula_decode(const void *data, size_t size, struct formula *out, struct err *err);

/*
 * Runs `op_count` operations with input i taking the value inputs[i].
 * Returns 0 with *result, or -1 when a value on the way is not finite
 * (a division by zero, an overflow). The operations must be a parsed
 * formula's (the stack is never under- or over-run).
 */
int formula_evaluate(const struct formula_op *ops, size_t op_count, const double *inputs,
                     double *result);

/*
 * One spline at x: knots as in formula_op (sorted, 5 doubles each). Outside
 * the first and last knot the end values hold. Linear interpolates;
 * constant takes the y of the last knot at or below x; TCB is the cubic
 * Hermite whose tangents are the Kochanek-Bartels ones scaled to the
 * segment width, 0 at the end knots (t = c = b = 0 reproduces DAZ Studio).
 */
double formula_spline(enum formula_opcode kind, const double *knots, size_t knot_count, double x);

#endif
