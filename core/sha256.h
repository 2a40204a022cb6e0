/*
 * sha256: FIPS 180-4 SHA-256, used to recognise identical uploads and as the
 * file's content identity in answers. Self-contained so that dsond needs no
 * crypto library for one hash.
 */
#ifndef DSOND_SHA256_H
#define DSOND_SHA256_H

#include <stddef.h>
#include <stdint.h>

struct sha256 {
    uint32_t state[8];
    uint64_t length;         /* bytes hashed so far */
    unsigned char block[64]; /* pending partial block */
    size_t block_used;
};

void sha256_init(struct sha256 *ctx);
void sha256_update(struct sha256 *ctx, const void *data, size_t len);
/* Hashes `tag`, then `len` as its bytes, then the `len` bytes: a part that
 * says where it ends, so that parts in a row hash alike only when they are
 * the same parts (validators built of several fields). */
void sha256_update_part(struct sha256 *ctx, char tag, const void *data, size_t len);
/* Writes the 32-byte digest; `ctx` must be re-initialised before reuse. */
void sha256_final(struct sha256 *ctx, unsigned char digest[32]);
/* One-shot: lowercase hex digest of `data` into `hex` (65 bytes, NUL-terminated). */
void sha256_hex(const void *data, size_t len, char hex[65]);

#endif
