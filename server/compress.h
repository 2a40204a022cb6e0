/*
 * compress: an answer's body as gzip or zlib ("deflate" in HTTP), in one
 * call. The output depends on the input only (no time or name in the gzip
 * header), so that equal answers compress to equal bytes and a tag derived
 * from the uncompressed answer names the compressed one too.
 */
#ifndef DSOND_COMPRESS_H
#define DSOND_COMPRESS_H

#include <stdbool.h>
#include <stddef.h>

/* zlib's level for answers: 1 (the fastest) gives most of what 6 gives
 * on dsond's JSON for a third of the time (README, "Compression"). */
#define COMPRESS_LEVEL 1

/*
 * Compresses `len` bytes at `data` (borrowed) as gzip (`gzip` true) or
 * zlib. *out is new (free) with *out_len bytes. Returns 0, or -1 when
 * memory runs out (*out untouched), which a caller answers uncompressed.
 */
int compress_body(bool gzip, const void *data, size_t len, char **out, size_t *out_len);

#endif
