/*
 * json_text: compact JSON text of a jansson value, for what the cache keeps
 * as written (a channel object, a node's other members).
 *
 * json_dumps writes every real with "%.17g" through snprintf: a figure of
 * 20,000 bones spent a third of its ingest there. Reals from DSON are
 * mostly short decimals (-29.3571, 0.5); those are written from integer
 * digits, the shortest text that reads back as the same double, and any
 * other real as "%.17g". The text is not json_dumps's byte for byte, but
 * json_loads reads both into equal values: the same types (a real keeps a
 * '.' or an exponent), the same doubles, strings, and member order.
 */
#ifndef DSOND_JSON_TEXT_H
#define DSOND_JSON_TEXT_H

#include <jansson.h>

/* The text (new, NUL-terminated; free it), or NULL when out of memory, or
 * for a value deeper than JSON_TEXT_MAX_DEPTH or a real that is not finite
 * (which jansson never builds from JSON text). */
char *json_text_compact(const json_t *value);

#define JSON_TEXT_MAX_DEPTH 256

/* Room json_text_integer needs: a sign, 19 digits and the NUL. */
#define JSON_TEXT_INTEGER_MAX 24

/* Writes `value` in decimal, as JSON (and "%lld") writes it, into `out`,
 * NUL-terminated; returns its length. Cannot fail. */
size_t json_text_integer(long long value, char out[JSON_TEXT_INTEGER_MAX]);

#endif
