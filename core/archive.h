/*
 * archive: reading zip and tar archives held in memory, within bounds.
 *
 * What a bundle upload needs and no more: the index of a zip (its central
 * directory, zip64 included) or the headers of a tar (ustar, GNU long
 * names, pax path and size), then the bytes of one entry at a time, stored
 * or deflated (zlib), each checked against the size and CRC-32 the index
 * gives. A gzip-compressed tar is inflated first, within a byte limit.
 *
 * Nothing is trusted: every offset and size is checked against the buffer
 * before it is read, entries of a zip may not overlap (the way small zips
 * inflate to terabytes), an entry extracts to exactly its declared size or
 * fails, and the number of entries is bounded before any is read. Names are
 * handed over as stored (bytes, possibly not UTF-8, possibly with a NUL):
 * what is a safe path is the caller's to decide.
 */
#ifndef DSOND_ARCHIVE_H
#define DSOND_ARCHIVE_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "err.h"

enum archive_format { ARCHIVE_ZIP = 0, ARCHIVE_TAR, ARCHIVE_TAR_GZIP };

enum archive_entry_type {
    ARCHIVE_FILE = 0, /* a regular file */
    ARCHIVE_FOLDER,   /* a directory */
    ARCHIVE_OTHER     /* a link, a device, a fifo: never extracted */
};

struct archive_entry {
    char *name;      /* as stored, NUL-terminated (name_len bytes before it) */
    size_t name_len; /* a name with a NUL inside has name_len > strlen(name) */
    enum archive_entry_type type;
    uint64_t size;          /* extracted bytes, as the index says */
    uint64_t stored_size;   /* bytes in the archive */
    uint64_t data_offset;   /* where they start in the archive (inflated, for a .tar.gz) */
    unsigned method;        /* zip: 0 stored, 8 deflated, others unsupported; tar: 0 */
    uint32_t crc32;         /* zip only */
    bool encrypted;         /* zip: general purpose flag bit 0 */
    uint64_t header_offset; /* the entry's header, for problem offsets */
};

struct archive {
    enum archive_format format;
    struct archive_entry *entries;
    size_t count;
    const unsigned char *data; /* the archive (borrowed body, or `inflated`) */
    size_t data_len;
    unsigned char *inflated; /* owned: a .tar.gz's tar */
};

/* "zip", "tar" or "tar.gz". */
const char *archive_format_name(enum archive_format format);

/*
 * Reads the index of the archive in `body` (borrowed: it must outlive
 * *out). A zip is recognised by its first bytes (PK\3\4, or PK\5\6 for an
 * empty one), a gzip stream (1f 8b) is inflated and must hold a tar, and a
 * tar by a valid first header. *out is new (archive_free).
 * `max_entries` bounds the entries (folders and links count),
 * `max_inflated` the inflated size of a .tar.gz. Errors (nothing is kept):
 *   ERR_INVALID  "not-an-archive"    neither zip, tar nor gzip of a tar
 *   ERR_INVALID  "corrupt-archive"   an index, header or offset that does not
 *                                    hold (offset = where, in the archive)
 *   ERR_TOO_LARGE "too-many-entries" past max_entries (extra limit_entries)
 *   ERR_TOO_LARGE "inflated-too-large" a .tar.gz past max_inflated
 *   ERR_INTERNAL "out-of-memory"
 */
int archive_open(const unsigned char *body, size_t len, size_t max_entries, size_t max_inflated,
                 struct archive **out, struct err *err);

/* Releases the archive. Accepts NULL. */
void archive_free(struct archive *archive);

/*
 * The bytes of entry `index` (a file), into a new buffer *out (*out_len
 * bytes, NUL-terminated one byte past them; caller frees). The caller
 * checks the declared size against its own limits first. Errors:
 *   ERR_INVALID "unsupported-compression" a zip method other than 0 and 8
 *   ERR_INVALID "encrypted-entry"         an encrypted zip entry
 *   ERR_INVALID "corrupt-entry"           the data does not inflate, or not to
 *                                         the declared size, or fails its CRC
 *   ERR_INTERNAL "out-of-memory"
 */
int archive_extract(const struct archive *archive, size_t index, unsigned char **out,
                    size_t *out_len, struct err *err);

#endif
