/*
 * anim: channel animation keys (scene.animations) and their interpolation.
 *
 * A key is [time, value] or [time, value, [INTERPOLATION, params...]]; the
 * interpolation of a key shapes the segment that starts at it:
 *   CONST / CONSTANT       the key's value until the next key
 *   LINEAR                 straight line to the next key
 *   HERMITE in out         cubic Hermite with this key's outgoing tangent
 *                          `out` and the next key's incoming tangent (its
 *                          `in` when it is a Hermite key), per second
 *   TCB t c b              Kochanek-Bartels with tension, continuity, bias
 * A key without one is TCB 0 0 0 (Catmull-Rom), the spec's default for
 * float channels. Keys are sorted by time; outside the keys' range the end
 * values hold. Tangents at the ends use the end key as its own neighbour.
 */
#ifndef DSOND_ANIM_H
#define DSOND_ANIM_H

#include <jansson.h>
#include <stddef.h>

#include "err.h"

enum anim_interpolation { ANIM_TCB = 0, ANIM_CONSTANT, ANIM_LINEAR, ANIM_HERMITE };

struct anim_key {
    double time;
    double value;
    enum anim_interpolation interpolation;
    double params[3]; /* TCB: tension, continuity, bias; HERMITE: in, out */
};

/*
 * Reads a `keys` array (borrowed) into a new array of keys sorted by time
 * (*keys, free with free()). Errors: ERR_UNPROCESSABLE "invalid-animation"
 * naming `pointer`: not an array, an empty array, a key that is not
 * [number, number(, [name, numbers...])], an unknown interpolation name.
 */
int anim_parse_keys(json_t *array, const char *pointer, struct anim_key **keys, size_t *count,
                    struct err *err);

/* The value at `time`. `count` must be at least 1. */
double anim_evaluate(const struct anim_key *keys, size_t count, double time);

#endif
