/*
 * utf8: text that dsond stores or echoes is UTF-8, checked at the door.
 *
 * jansson refuses to build a string that is not UTF-8 (json_string and
 * json_pack return NULL), so one such string in the cache would break every
 * answer that includes it, for every client, long after the write that put
 * it there succeeded. Text jansson parsed is UTF-8 already; text that does
 * not come through its parser (URL paths, percent-decoded URIs and ids,
 * file names read from a content root) is checked here before anything is
 * stored, and text that must be shown whatever it holds (error details, a
 * scan's report of a file on disk) is scrubbed.
 *
 * Valid is RFC 3629: shortest forms only (no overlong C0 AF for '/'), no
 * surrogates (U+D800..U+DFFF), nothing past U+10FFFF, no sequence cut short.
 * U+0000 is valid here; callers that refuse NUL do so themselves.
 */
#ifndef DSOND_UTF8_H
#define DSOND_UTF8_H

#include <stdbool.h>
#include <stddef.h>

#include "err.h"

/* Whether `len` bytes of `text` are UTF-8. When not, *bad_offset (may be
 * NULL) gets the offset of the first byte of the first bad sequence. */
bool utf8_valid(const char *text, size_t len, size_t *bad_offset);

/*
 * Returns 0 when `len` bytes of `text` are UTF-8. Otherwise -1 with
 * ERR_INVALID "invalid-utf8", the detail naming `what` ("the content path")
 * with the bad byte and its offset (never the text itself), and field =
 * `field` (none when NULL: the caller names it, as err_set starts afresh).
 */
int utf8_check(const char *text, size_t len, const char *what, const char *field, struct err *err);

/*
 * Copies the NUL-terminated `text` into `out` (`out_size` > 0 bytes, always
 * NUL-terminated) with each byte that does not begin a valid sequence
 * replaced by U+FFFD; what does not fit is cut at a character boundary.
 * Returns the bytes written, NUL excluded. `text` and `out` must not overlap.
 */
size_t utf8_scrub(const char *text, char *out, size_t out_size);

/* utf8_scrub into a new string that holds all of it (caller frees); NULL
 * when out of memory. */
char *utf8_scrub_dup(const char *text);

/* The length of the longest prefix of the `len` bytes of `text` that does
 * not end inside a multi-byte sequence: where to cut text that was cut short
 * (by snprintf, say) so that the cut itself leaves no broken character. */
size_t utf8_cut(const char *text, size_t len);

#endif
