/*
 * compress: zlib's deflate in one pass into a buffer of deflateBound's size,
 * which the whole output always fits.
 */
#include "compress.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <zlib.h>

int compress_body(bool gzip, const void *data, size_t len, char **out, size_t *out_len)
{
    z_stream stream;
    memset(&stream, 0, sizeof stream);
    /* 15 + 16 writes a gzip header (mtime 0, no name) instead of zlib's. */
    if (deflateInit2(&stream, COMPRESS_LEVEL, Z_DEFLATED, gzip ? 15 + 16 : 15, 8,
                     Z_DEFAULT_STRATEGY) != Z_OK)
        return -1;
    char *buffer = NULL;
    int rc = -1;
    /* deflate takes uInt lengths; answers past 4 GiB are not compressed. */
    if (len > UINT32_MAX / 2)
        goto out;
    size_t capacity = deflateBound(&stream, (uLong)len);
    buffer = malloc(capacity > 0 ? capacity : 1);
    if (buffer == NULL)
        goto out;
    stream.next_in = (Bytef *)(uintptr_t)data;
    stream.avail_in = (uInt)len;
    stream.next_out = (Bytef *)buffer;
    stream.avail_out = (uInt)capacity;
    if (deflate(&stream, Z_FINISH) != Z_STREAM_END)
        goto out;
    *out_len = capacity - stream.avail_out;
    *out = buffer;
    buffer = NULL;
    rc = 0;
out:
    deflateEnd(&stream);
    free(buffer);
    return rc;
}
