/*
 * xform: the transform maths of the DSON node spec, with the readings fixed
 * by the transform contract (README "The transform contract").
 *
 * Units are cm and degrees; column vectors; double precision. 3x3 matrices
 * are row-major arrays of 9 doubles (m[row * 3 + col]); the 4x4 world matrix
 * and the scale matrix handed to clients are column-major (glTF order).
 * No I/O and no allocation: everything here is a pure function.
 */
#ifndef DSOND_XFORM_H
#define DSOND_XFORM_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

/* Rotation orders as written in DSON: "ABC" applies A first (R = R_C R_B R_A). */
enum xform_order { XFORM_XYZ = 0, XFORM_XZY, XFORM_YXZ, XFORM_YZX, XFORM_ZXY, XFORM_ZYX };

/* Parses "XYZ" ... "ZYX" (exact, upper case). Returns 0, or -1 when unknown. */
int xform_order_parse(const char *text, enum xform_order *out);
/* The three letters of `order`. Never NULL. */
const char *xform_order_name(enum xform_order order);

/* sin and cos of an angle in degrees, exact (0, +-1) at multiples of 90. */
void xform_sincos_degrees(double degrees, double *sine, double *cosine);

/*
 * Rotation matrix for Euler angles (degrees, indexed x, y, z) applied in
 * `order`: for "YZX", out = R_x * R_z * R_y. Right-handed rotations.
 */
void xform_euler(enum xform_order order, const double degrees[3], double out[9]);

/* 3x3 helpers (row-major). `out` may alias neither input. */
void xform_mat3_mul(const double a[9], const double b[9], double out[9]);
void xform_mat3_transpose(const double a[9], double out[9]);
void xform_mat3_apply(const double a[9], const double v[3], double out[3]);
/*
 * Inverse of `a` into `out`. Returns 0, or -1 when |det| < 1e-12, in which
 * case `out` is the identity (the contract: such an inverse counts as I).
 */
int xform_mat3_inverse(const double a[9], double out[9]);

/*
 * Unit quaternion (x, y, z, w) of a rotation matrix, with w >= 0 so that the
 * same rotation always gives the same four numbers.
 */
void xform_quaternion_from_matrix(const double rotation[9], double quaternion[4]);

struct xform_world;

/* Whether a[0..n) and b[0..n) hold the same bits: inline, without a
 * branch per number, for the short runs (4 to 12) a transform compares. */
static inline bool xform_same_bits(const double *a, const double *b, size_t n)
{
    uint64_t differ = 0;
    for (size_t i = 0; i < n; i++) {
        uint64_t x, y;
        memcpy(&x, &a[i], sizeof x);
        memcpy(&y, &b[i], sizeof y);
        differ |= x ^ y;
    }
    return differ == 0;
}

/* What one node contributes: its evaluated channel values and its parent. */
struct xform_input {
    double center[3]; /* center_point */
    double translation[3];
    double rotation[3];    /* degrees, x y z */
    double orientation[3]; /* degrees, always read in XYZ order */
    /* xform_euler(XFORM_XYZ, orientation) when the caller has it at hand
     * (a rig keeps its joints' own), so that it is not computed again;
     * NULL: computed from `orientation`. */
    const double *orientation_matrix;
    double scale[3];
    double general_scale;
    enum xform_order order;
    long parent;         /* index of the parent in the same array, or -1 for a root */
    bool inherits_scale; /* effective value (the default rule already applied) */
    /* A follower bone (conform_target) takes the world transform of the node
     * at index `follow` (< its own) instead of computing one. */
    bool follows;
    long follow;
    /* parent_in_place: the node was attached keeping its world transform
     * `self_then` while its parent's was `parent_then`, and follows the
     * parent from there. Only read when in_place is true. */
    bool in_place;
    const struct xform_world *parent_then;
    const struct xform_world *self_then;
};

/* The world transform of one node as far as its children read it: what
 * an ancestor that is not answered needs, half an xform_output's memory
 * touched per node of a deep chain. */
struct xform_world {
    double rotation[9];    /* G_rot, row-major */
    double scale[9];       /* G_scale, row-major */
    double position[3];    /* G_pos */
    double local_scale[9]; /* Sl = O diag(s g) O^T, row-major (children that do not
                              inherit scale cancel it) */
};

/* World transform of one node, as answers give it: its xform_world and
 * what is written out. */
struct xform_output {
    double rotation[9];    /* G_rot, row-major */
    double scale[9];       /* G_scale, row-major */
    double position[3];    /* G_pos */
    double local_scale[9]; /* Sl = O diag(s g) O^T, row-major (children that do not
                              inherit scale cancel it) */
    double matrix[16];     /* [G_rot G_scale | G_pos], column-major 4x4 */
    double quaternion[4];  /* of G_rot: x, y, z, w */
    /* For a node whose world is composed from its parent's (not a root, a
     * follower or parent_in_place): its own rotation Rl = O R O^T and its
     * offset c - P.c + t, what xform_local_matrix reads. */
    bool composed;
    double local_rotation[9];
    double offset[3];
};

/*
 * The local matrix of `self` relative to its parent (`parent` NULL for a
 * root): L, column-major 4x4 like xform_output.matrix, such that
 * parent->matrix * L = self->matrix, the matrix a scene graph that
 * multiplies parent by child (glTF, three.js) needs. Worked out from the
 * parts rather than by inverting the parent's 4x4, so that rotations stay
 * exact: L = [S_p^-1 R_p^T R S | S_p^-1 R_p^T (p - p_p)] with R, S, p of
 * `self` and R_p, S_p, p_p of the parent, which for a composed node
 * (R = R_p Rl, p = p_p + R_p S_p offset) is [S_p^-1 Rl S | offset]: that
 * is what is computed then, so that a bone at rest has exactly its
 * center_point offset. A parent scale whose determinant is below 1e-12
 * counts as identity, as everywhere in the contract; then (only then)
 * parent * L is not self's matrix.
 */
void xform_local_matrix(const struct xform_output *parent, const struct xform_output *self,
                        double out[16]);

/*
 * Evaluates world transforms of `count` nodes. Parents (and followed nodes)
 * must come before the nodes that use them (in[i].parent < i, in[i].follow
 * < i when follows); returns -1 and evaluates nothing when one does not, 0
 * otherwise.
 */
int xform_evaluate(const struct xform_input *in, struct xform_output *out, size_t count);

/* The same over every node a rig needs, with the full output only where
 * `answered[i]` (may be NULL: none): the others get their world alone, half
 * the memory. Same rules and returns; worlds and outputs are
 * bit for bit xform_evaluate's. */
int xform_evaluate_worlds(const struct xform_input *in, struct xform_world *worlds,
                          const bool *answered, struct xform_output *outputs, size_t count);

#endif
