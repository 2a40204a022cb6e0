/*
 * xform: DSON world transforms, literally as the node spec computes them,
 * with rotation and scale accumulated in two separate chains (world is not
 * parent.world * local; that is how DAZ Studio behaves and what the contract
 * fixes).
 */
#include "xform.h"

#include <assert.h>
#include <math.h>
#include <string.h>

static const char *const order_names[] = {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"};

int xform_order_parse(const char *text, enum xform_order *out)
{
    if (text == NULL)
        return -1;
    for (int i = 0; i < 6; i++) {
        if (strcmp(text, order_names[i]) == 0) {
            *out = (enum xform_order)i;
            return 0;
        }
    }
    return -1;
}

const char *xform_order_name(enum xform_order order)
{
    if ((int)order < 0 || (int)order > 5)
        return "XYZ";
    return order_names[order];
}

void xform_sincos_degrees(double degrees, double *sine, double *cosine)
{
    /* Most channels of a pose are 0: no reduction, no sine. */
    if (degrees == 0.0) {
        *sine = 0.0;
        *cosine = 1.0;
        return;
    }
    /* Reduce first so that 90-degree multiples come out exactly: sin(pi/2)
     * is exact in binary but cos(pi/2) is 6e-17, which would leave noise in
     * every answer of a pose made of right angles. fmod gives an angle in
     * [0, 360) back unchanged, so it is called only outside. */
    double reduced = degrees;
    if (!(reduced > 0.0 && reduced < 360.0)) {
        reduced = fmod(degrees, 360.0);
        if (reduced < 0)
            reduced += 360.0;
    }
    if (reduced == 0.0) {
        *sine = 0.0;
        *cosine = 1.0;
    } else if (reduced == 90.0) {
        *sine = 1.0;
        *cosine = 0.0;
    } else if (reduced == 180.0) {
        *sine = 0.0;
        *cosine = -1.0;
    } else if (reduced == 270.0) {
        *sine = -1.0;
        *cosine = 0.0;
    } else {
        double radians = reduced * (M_PI / 180.0);
        *sine = sin(radians);
        *cosine = cos(radians);
    }
}

static void identity(double out[9])
{
    static const double id[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    memcpy(out, id, sizeof id);
}

/* Whether `m` is the identity exactly (a zero of either sign counts). */
static bool is_identity(const double m[9])
{
    return m[0] == 1 && m[4] == 1 && m[8] == 1 && m[1] == 0 && m[2] == 0 && m[3] == 0 &&
           m[5] == 0 && m[6] == 0 && m[7] == 0;
}

/* out = a * b, where multiplying by an identity is a copy: the same
 * numbers but for the sign of a zero, which no answer shows (every number
 * written gets + 0.0) and no later step divides by. */
static void multiply(const double a[9], bool a_identity, const double b[9], bool b_identity,
                     double out[9])
{
    if (a_identity)
        memcpy(out, b, 9 * sizeof *b);
    else if (b_identity)
        memcpy(out, a, 9 * sizeof *a);
    else
        xform_mat3_mul(a, b, out);
}

void xform_mat3_mul(const double a[9], const double b[9], double out[9])
{
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            out[r * 3 + c] = a[r * 3] * b[c] + a[r * 3 + 1] * b[3 + c] + a[r * 3 + 2] * b[6 + c];
}

void xform_mat3_transpose(const double a[9], double out[9])
{
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            out[c * 3 + r] = a[r * 3 + c];
}

void xform_mat3_apply(const double a[9], const double v[3], double out[3])
{
    for (int r = 0; r < 3; r++)
        out[r] = a[r * 3] * v[0] + a[r * 3 + 1] * v[1] + a[r * 3 + 2] * v[2];
}

int xform_mat3_inverse(const double a[9], double out[9])
{
    double c00 = a[4] * a[8] - a[5] * a[7];
    double c01 = a[5] * a[6] - a[3] * a[8];
    double c02 = a[3] * a[7] - a[4] * a[6];
    double det = a[0] * c00 + a[1] * c01 + a[2] * c02;
    if (!(fabs(det) >= 1e-12)) {
        identity(out);
        return -1;
    }
    double inv = 1.0 / det;
    out[0] = c00 * inv;
    out[1] = (a[2] * a[7] - a[1] * a[8]) * inv;
    out[2] = (a[1] * a[5] - a[2] * a[4]) * inv;
    out[3] = c01 * inv;
    out[4] = (a[0] * a[8] - a[2] * a[6]) * inv;
    out[5] = (a[2] * a[3] - a[0] * a[5]) * inv;
    out[6] = c02 * inv;
    out[7] = (a[1] * a[6] - a[0] * a[7]) * inv;
    out[8] = (a[0] * a[4] - a[1] * a[3]) * inv;
    return 0;
}

/* xform_euler's matrix into `out`; false when it is the identity (every
 * angle a multiple of 360 degrees). */
static bool euler(enum xform_order order, const double degrees[3], double out[9])
{
    /* A joint at rest, and nearly every orientation. */
    if (degrees[0] == 0.0 && degrees[1] == 0.0 && degrees[2] == 0.0) {
        identity(out);
        return false;
    }
    const char *letters = xform_order_name(order);
    identity(out);
    bool rotated = false;
    for (int i = 0; i < 3; i++) {
        int axis = letters[i] - 'X';
        double s, c;
        xform_sincos_degrees(degrees[axis], &s, &c);
        /* Most channels of a pose are 0: multiplying by the identity gives
         * back the same numbers (but for the sign of a zero), so skip it. */
        if (s == 0.0 && c == 1.0)
            continue;
        /* Each later letter multiplies from the left (it is applied after):
         * R_axis * M mixes M's rows a and b and keeps row axis, the same
         * sums as the full product without its terms in 0. */
        int a = (axis + 1) % 3, b = (axis + 2) % 3;
        for (int column = 0; column < 3; column++) {
            double row_a = out[a * 3 + column], row_b = out[b * 3 + column];
            out[a * 3 + column] = c * row_a - s * row_b;
            out[b * 3 + column] = s * row_a + c * row_b;
        }
        rotated = true;
    }
    return rotated;
}

void xform_euler(enum xform_order order, const double degrees[3], double out[9])
{
    euler(order, degrees, out);
}

void xform_quaternion_from_matrix(const double m[9], double q[4])
{
    /* Shepperd's method: divide by the largest of the four candidates so
     * that no branch loses precision near 180-degree rotations. */
    double trace = m[0] + m[4] + m[8];
    double x, y, z, w;
    if (trace > m[0] && trace > m[4] && trace > m[8]) {
        double s = 2.0 * sqrt(1.0 + trace);
        w = 0.25 * s;
        x = (m[7] - m[5]) / s;
        y = (m[2] - m[6]) / s;
        z = (m[3] - m[1]) / s;
    } else if (m[0] >= m[4] && m[0] >= m[8]) {
        double s = 2.0 * sqrt(1.0 + m[0] - m[4] - m[8]);
        w = (m[7] - m[5]) / s;
        x = 0.25 * s;
        y = (m[1] + m[3]) / s;
        z = (m[2] + m[6]) / s;
    } else if (m[4] >= m[8]) {
        double s = 2.0 * sqrt(1.0 + m[4] - m[0] - m[8]);
        w = (m[2] - m[6]) / s;
        x = (m[1] + m[3]) / s;
        y = 0.25 * s;
        z = (m[5] + m[7]) / s;
    } else {
        double s = 2.0 * sqrt(1.0 + m[8] - m[0] - m[4]);
        w = (m[3] - m[1]) / s;
        x = (m[2] + m[6]) / s;
        y = (m[5] + m[7]) / s;
        z = 0.25 * s;
    }
    double norm = sqrt(x * x + y * y + z * z + w * w);
    if (norm > 0) {
        x /= norm;
        y /= norm;
        z /= norm;
        w /= norm;
    }
    if (w < 0) {
        x = -x;
        y = -y;
        z = -z;
        w = -w;
    }
    /* -0.0 would print as "-0"; it is the same rotation. */
    q[0] = x + 0.0;
    q[1] = y + 0.0;
    q[2] = z + 0.0;
    q[3] = w + 0.0;
}

/* O * M * O^T. When M is k*I the answer is k*I whatever O is; computing it
 * would leave 1e-17 noise from O * O^T, and a resting joint must sit exactly
 * on its center_point. */
static void conjugate(const double o[9], const double m[9], double out[9])
{
    if (m[1] == 0 && m[2] == 0 && m[3] == 0 && m[5] == 0 && m[6] == 0 && m[7] == 0 &&
        m[0] == m[4] && m[4] == m[8]) {
        memcpy(out, m, 9 * sizeof *m);
        return;
    }
    /* An unrotated joint (no orientation) gives M back exactly. */
    if (is_identity(o)) {
        memcpy(out, m, 9 * sizeof *m);
        return;
    }
    double ot[9], tmp[9];
    xform_mat3_transpose(o, ot);
    xform_mat3_mul(o, m, tmp);
    xform_mat3_mul(tmp, ot, out);
}

/* The matrix and quaternion of `result`. `parent` (may be NULL) is its
 * parent's finished output: a child that turns and scales as its parent
 * (every unposed bone below a posed one) takes them from there, the same
 * numbers for less than the price of a square root. */
static void finish_matrix(struct xform_output *result, const struct xform_output *parent)
{
    bool same_turn = parent != NULL && xform_same_bits(parent->rotation, result->rotation, 9);
    if (same_turn && xform_same_bits(parent->scale, result->scale, 9)) {
        memcpy(result->matrix, parent->matrix, 12 * sizeof *result->matrix);
    } else {
        double world[9];
        multiply(result->rotation, false, result->scale, is_identity(result->scale), world);
        for (int c = 0; c < 3; c++) {
            for (int r = 0; r < 3; r++)
                result->matrix[c * 4 + r] = world[r * 3 + c] + 0.0;
            result->matrix[c * 4 + 3] = 0.0;
        }
    }
    for (int k = 0; k < 3; k++)
        result->matrix[12 + k] = result->position[k] + 0.0;
    result->matrix[15] = 1.0;
    if (same_turn)
        memcpy(result->quaternion, parent->quaternion, sizeof result->quaternion);
    else
        xform_quaternion_from_matrix(result->rotation, result->quaternion);
}

void xform_local_matrix(const struct xform_output *parent, const struct xform_output *self,
                        double out[16])
{
    if (parent == NULL) {
        memcpy(out, self->matrix, 16 * sizeof *out);
        return;
    }
    double rotation_t[9], unrotated[9], scale_inverse[9], linear[9];
    double offset[3], turned[3], moved[3];
    xform_mat3_inverse(parent->scale, scale_inverse);
    if (self->composed) {
        xform_mat3_mul(self->local_rotation, self->scale, unrotated);
        memcpy(moved, self->offset, sizeof moved);
    } else {
        double world[9];
        xform_mat3_mul(self->rotation, self->scale, world);
        xform_mat3_transpose(parent->rotation, rotation_t);
        xform_mat3_mul(rotation_t, world, unrotated);
        for (int k = 0; k < 3; k++)
            offset[k] = self->position[k] - parent->position[k];
        xform_mat3_apply(rotation_t, offset, turned);
        xform_mat3_apply(scale_inverse, turned, moved);
    }
    xform_mat3_mul(scale_inverse, unrotated, linear);
    for (int c = 0; c < 3; c++) {
        for (int r = 0; r < 3; r++)
            out[c * 4 + r] = linear[r * 3 + c] + 0.0;
        out[c * 4 + 3] = 0.0;
    }
    for (int k = 0; k < 3; k++)
        out[12 + k] = moved[k] + 0.0;
    out[15] = 1.0;
}

/*
 * parent_in_place: world = P_now * P_then^-1 * self_then. The rotation is
 * composed from rotations alone (P_now.rot P_then.rot^T self.rot), so it
 * stays a rotation; the scale takes whatever else the product holds, so
 * that rotation * scale is the product exactly.
 */
static void rebase(const struct xform_world *parent_now, const struct xform_world *parent_then,
                   const struct xform_world *self_then, struct xform_world *result)
{
    double then_transposed[9], tmp[9], a_now[9], a_then[9], a_then_inverse[9], world[9];
    double relative[9], offset[3], moved[3];
    xform_mat3_transpose(parent_then->rotation, then_transposed);
    xform_mat3_mul(parent_now->rotation, then_transposed, tmp);
    xform_mat3_mul(tmp, self_then->rotation, result->rotation);
    xform_mat3_mul(parent_now->rotation, parent_now->scale, a_now);
    xform_mat3_mul(parent_then->rotation, parent_then->scale, a_then);
    xform_mat3_inverse(a_then, a_then_inverse);
    xform_mat3_mul(a_now, a_then_inverse, relative);
    double self_world[9];
    xform_mat3_mul(self_then->rotation, self_then->scale, self_world);
    xform_mat3_mul(relative, self_world, world);
    double rotation_transposed[9];
    xform_mat3_transpose(result->rotation, rotation_transposed);
    xform_mat3_mul(rotation_transposed, world, result->scale);
    for (int k = 0; k < 3; k++)
        offset[k] = self_then->position[k] - parent_then->position[k];
    xform_mat3_apply(relative, offset, moved);
    for (int k = 0; k < 3; k++)
        result->position[k] = parent_now->position[k] + moved[k];
    memcpy(result->local_scale, self_then->local_scale, sizeof result->local_scale);
}

/* Node `i` of `in`: `parent` and `followed` are the worlds of its parent
 * and of the bone it follows (NULL when it has none); `output` (may be
 * NULL) gets what an answer prints of it too, and `parent_output` (may be
 * NULL) is the parent's, when it was written. */
static void node_step(const struct xform_input *in, size_t i, const struct xform_world *parent,
                      const struct xform_world *followed, struct xform_world *result,
                      struct xform_output *output, const struct xform_output *parent_output)
{
    const struct xform_input *node = &in[i];
    double o[9], r[9], rl[9], s[9], offset[3] = {0, 0, 0};
    if (node->orientation_matrix != NULL)
        memcpy(o, node->orientation_matrix, sizeof o);
    else
        euler(XFORM_XYZ, node->orientation, o);
    /* An unturned joint's local rotation is the identity, whatever its
     * orientation (conjugate's rule). */
    bool turned = euler(node->order, node->rotation, r);
    if (turned)
        conjugate(o, r, rl);
    else
        identity(rl);
    memset(s, 0, sizeof s);
    s[0] = node->scale[0] * node->general_scale;
    s[4] = node->scale[1] * node->general_scale;
    s[8] = node->scale[2] * node->general_scale;
    /* conjugate's first rule, before it compares O: k * I stays k * I. */
    if (s[0] == s[4] && s[4] == s[8])
        memcpy(result->local_scale, s, sizeof s);
    else
        conjugate(o, s, result->local_scale);
    /* Composed from its parent's world: not a root, a follower or
     * parent_in_place. Its own rotation and offset are what
     * xform_local_matrix reads. */
    bool composed = false;

    /* inputs_in_order holds: a follower has its bone, a node that is not
     * a root its parent. */
    if (node->follows) {
        assert(followed != NULL);
        /* Keep our own local scale: our children cancel it, not the
         * followed bone's. */
        double own_local_scale[9];
        memcpy(own_local_scale, result->local_scale, sizeof own_local_scale);
        *result = *followed;
        memcpy(result->local_scale, own_local_scale, sizeof own_local_scale);
    } else if (node->in_place) {
        assert(parent != NULL);
        rebase(parent, node->parent_then, node->self_then, result);
    } else if (node->parent < 0) {
        memcpy(result->rotation, rl, sizeof rl);
        memcpy(result->scale, result->local_scale, sizeof result->scale);
        for (int k = 0; k < 3; k++)
            result->position[k] = node->center[k] + node->translation[k];
    } else {
        assert(parent != NULL);
        const struct xform_input *pin = &in[node->parent];
        multiply(parent->rotation, false, rl, !turned, result->rotation);
        bool parent_unscaled = is_identity(parent->scale);
        if (node->inherits_scale) {
            multiply(parent->scale, parent_unscaled, result->local_scale,
                     is_identity(result->local_scale), result->scale);
        } else {
            double inverse[9], tmp[9];
            xform_mat3_inverse(parent->local_scale, inverse);
            xform_mat3_mul(parent->scale, inverse, tmp);
            xform_mat3_mul(tmp, result->local_scale, result->scale);
        }
        /* G_pos = P.G_pos + A (c - P.c + t) with A = P.G_rot P.G_scale,
         * regrouped as c + (P.G_pos - P.c) + (A - I)(c - P.c) + A t: the
         * same value, but every term but c is exactly 0 at rest, so a
         * resting joint sits exactly on its center_point. */
        double a[9], bent[3], moved[3];
        multiply(parent->rotation, false, parent->scale, parent_unscaled, a);
        for (int k = 0; k < 3; k++)
            offset[k] = node->center[k] - pin->center[k];
        double a_minus_identity[9];
        memcpy(a_minus_identity, a, sizeof a);
        a_minus_identity[0] -= 1.0;
        a_minus_identity[4] -= 1.0;
        a_minus_identity[8] -= 1.0;
        xform_mat3_apply(a_minus_identity, offset, bent);
        xform_mat3_apply(a, node->translation, moved);
        for (int k = 0; k < 3; k++)
            result->position[k] =
                node->center[k] + (parent->position[k] - pin->center[k]) + bent[k] + moved[k];
        composed = true;
    }
    if (output == NULL)
        return;
    memcpy(output->rotation, result->rotation, sizeof output->rotation);
    memcpy(output->scale, result->scale, sizeof output->scale);
    memcpy(output->position, result->position, sizeof output->position);
    memcpy(output->local_scale, result->local_scale, sizeof output->local_scale);
    finish_matrix(output, parent_output);
    output->composed = composed;
    if (composed) {
        memcpy(output->local_rotation, rl, sizeof rl);
        for (int k = 0; k < 3; k++)
            output->offset[k] = offset[k] + node->translation[k];
    } else {
        memset(output->local_rotation, 0, sizeof output->local_rotation);
        memset(output->offset, 0, sizeof output->offset);
    }
}

static bool inputs_in_order(const struct xform_input *in, size_t count)
{
    for (size_t i = 0; i < count; i++)
        if (in[i].parent >= (long)i || in[i].parent < -1 ||
            (in[i].follows && (in[i].follow >= (long)i || in[i].follow < 0)) ||
            (in[i].in_place && (in[i].parent < 0 || !in[i].parent_then || !in[i].self_then)))
            return false;
    return true;
}

int xform_evaluate_worlds(const struct xform_input *in, struct xform_world *worlds,
                          const bool *answered, struct xform_output *outputs, size_t count)
{
    if (!inputs_in_order(in, count))
        return -1;
    assert(worlds != NULL || count == 0);
    for (size_t i = 0; i < count; i++) {
        long parent = in[i].parent;
        bool written = answered != NULL && answered[i];
        bool parent_written = written && parent >= 0 && answered[parent];
        node_step(in, i, parent >= 0 ? &worlds[parent] : NULL,
                  in[i].follows ? &worlds[in[i].follow] : NULL, &worlds[i],
                  written ? &outputs[i] : NULL, parent_written ? &outputs[parent] : NULL);
    }
    return 0;
}

/* The world part of an output, as node_step reads a parent's. */
static void world_in(const struct xform_output *output, struct xform_world *world)
{
    memcpy(world->rotation, output->rotation, sizeof world->rotation);
    memcpy(world->scale, output->scale, sizeof world->scale);
    memcpy(world->position, output->position, sizeof world->position);
    memcpy(world->local_scale, output->local_scale, sizeof world->local_scale);
}

int xform_evaluate(const struct xform_input *in, struct xform_output *out, size_t count)
{
    if (!inputs_in_order(in, count))
        return -1;
    assert(out != NULL || count == 0);
    for (size_t i = 0; i < count; i++) {
        struct xform_world parent, followed, world;
        if (in[i].parent >= 0)
            world_in(&out[in[i].parent], &parent);
        if (in[i].follows)
            world_in(&out[in[i].follow], &followed);
        node_step(in, i, in[i].parent >= 0 ? &parent : NULL, in[i].follows ? &followed : NULL,
                  &world, &out[i], in[i].parent >= 0 ? &out[in[i].parent] : NULL);
    }
    return 0;
}
