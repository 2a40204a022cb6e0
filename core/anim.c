/*
 * anim: parsing and evaluating animation keys.
 */
#include "anim.h"

#include <stdlib.h>
#include <string.h>
#include <strings.h>

static int invalid_animation(struct err *err, const char *pointer, const char *why)
{
    err_set(err, ERR_UNPROCESSABLE, "invalid-animation", "%s: %s", pointer, why);
    err_set_field(err, pointer);
    return -1;
}

static int compare_keys(const void *a, const void *b)
{
    const struct anim_key *x = a, *y = b;
    return x->time < y->time ? -1 : x->time > y->time;
}

int anim_parse_keys(json_t *array, const char *pointer, struct anim_key **keys, size_t *count,
                    struct err *err)
{
    if (!json_is_array(array) || json_array_size(array) == 0)
        return invalid_animation(err, pointer, "keys must be a non-empty array of [time, value]");
    size_t n = json_array_size(array);
    struct anim_key *out = calloc(n, sizeof *out);
    if (out == NULL)
        return err_nomem(err);
    for (size_t i = 0; i < n; i++) {
        json_t *key = json_array_get(array, i);
        char where[320];
        (void)snprintf(where, sizeof where, "%s/%zu", pointer, i);
        if (!json_is_array(key) || json_array_size(key) < 2 || json_array_size(key) > 3 ||
            !json_is_number(json_array_get(key, 0)) || !json_is_number(json_array_get(key, 1))) {
            free(out);
            return invalid_animation(err, where,
                                     "a key is [time, value] or [time, value, [kind, ...]]");
        }
        out[i].time = json_number_value(json_array_get(key, 0));
        out[i].value = json_number_value(json_array_get(key, 1));
        out[i].interpolation = ANIM_TCB;
        json_t *shape = json_array_get(key, 2);
        if (shape == NULL)
            continue;
        /* A bare "LINEAR" (without the brackets) is read as ["LINEAR"]. */
        const char *name = json_is_array(shape) ? json_string_value(json_array_get(shape, 0))
                                                : json_string_value(shape);
        if (name == NULL) {
            free(out);
            return invalid_animation(err, where,
                                     "the interpolation must be [\"NAME\", numbers...]");
        }
        size_t params = json_is_array(shape) ? json_array_size(shape) - 1 : 0;
        if (params > 3) {
            free(out);
            return invalid_animation(err, where, "too many interpolation parameters");
        }
        for (size_t p = 0; p < params; p++) {
            json_t *v = json_array_get(shape, p + 1);
            if (!json_is_number(v)) {
                free(out);
                return invalid_animation(err, where, "interpolation parameters must be numbers");
            }
            out[i].params[p] = json_number_value(v);
        }
        if (strcasecmp(name, "CONST") == 0 || strcasecmp(name, "CONSTANT") == 0 ||
            strcasecmp(name, "STEP") == 0)
            out[i].interpolation = ANIM_CONSTANT;
        else if (strcasecmp(name, "LINEAR") == 0)
            out[i].interpolation = ANIM_LINEAR;
        else if (strcasecmp(name, "HERMITE") == 0)
            out[i].interpolation = ANIM_HERMITE;
        else if (strcasecmp(name, "TCB") == 0)
            out[i].interpolation = ANIM_TCB;
        else {
            free(out);
            char why[160];
            (void)snprintf(why, sizeof why, "unknown interpolation \"%.40s\"", name);
            return invalid_animation(err, where, why);
        }
    }
    /* Sorting keeps equal times in file order only by chance; a stable order
     * does not matter, since equal times make a zero-length segment. */
    qsort(out, n, sizeof *out, compare_keys);
    *keys = out;
    *count = n;
    return 0;
}

/*
 * Kochanek-Bartels tangents of key i, in value per unit of the segment
 * parameter, for the segment leaving i (outgoing) or arriving at i.
 */
static double tcb_tangent(const struct anim_key *keys, size_t count, size_t i, int outgoing)
{
    const struct anim_key *k = &keys[i];
    double t = 0, c = 0, b = 0;
    if (k->interpolation == ANIM_TCB) {
        t = k->params[0];
        c = k->params[1];
        b = k->params[2];
    }
    double previous = i > 0 ? keys[i - 1].value : k->value;
    double next = i + 1 < count ? keys[i + 1].value : k->value;
    double incoming_delta = k->value - previous, outgoing_delta = next - k->value;
    double a, d;
    if (outgoing) {
        a = (1 - t) * (1 + b) * (1 - c) / 2;
        d = (1 - t) * (1 - b) * (1 + c) / 2;
    } else {
        a = (1 - t) * (1 + b) * (1 + c) / 2;
        d = (1 - t) * (1 - b) * (1 - c) / 2;
    }
    double tangent = a * incoming_delta + d * outgoing_delta;
    /* Keys unevenly spaced in time: scale the tangent to the segment it
     * shapes (Kochanek and Bartels, section 5), so that the curve does not
     * overshoot on the short side. */
    if (i > 0 && i + 1 < count) {
        double before = k->time - keys[i - 1].time, after = keys[i + 1].time - k->time;
        if (before + after > 0)
            tangent *= 2 * (outgoing ? after : before) / (before + after);
    }
    return tangent;
}

double anim_evaluate(const struct anim_key *keys, size_t count, double time)
{
    if (time <= keys[0].time)
        return keys[0].value;
    if (time >= keys[count - 1].time)
        return keys[count - 1].value;
    size_t i = 0;
    while (i + 1 < count && keys[i + 1].time <= time)
        i++;
    const struct anim_key *a = &keys[i], *b = &keys[i + 1];
    double span = b->time - a->time;
    if (span <= 0)
        return b->value;
    double s = (time - a->time) / span;
    switch (a->interpolation) {
    case ANIM_CONSTANT:
        return a->value;
    case ANIM_LINEAR:
        return a->value + (b->value - a->value) * s;
    default:
        break;
    }
    /* Cubic Hermite on the unit parameter: tangents m0, m1 per unit of s. */
    double m0, m1;
    if (a->interpolation == ANIM_HERMITE)
        m0 = a->params[1] * span; /* out tangent, per second */
    else
        m0 = tcb_tangent(keys, count, i, 1);
    if (b->interpolation == ANIM_HERMITE)
        m1 = b->params[0] * span; /* in tangent, per second */
    else
        m1 = tcb_tangent(keys, count, i + 1, 0);
    double s2 = s * s, s3 = s2 * s;
    double h00 = 2 * s3 - 3 * s2 + 1, h10 = s3 - 2 * s2 + s, h01 = -2 * s3 + 3 * s2, h11 = s3 - s2;
    return h00 * a->value + h10 * m0 + h01 * b->value + h11 * m1;
}
