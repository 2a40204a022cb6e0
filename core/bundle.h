/*
 * bundle: a content tree uploaded as one zip or tar (a DAZ package), each
 * DSON file of it ingested in its own transaction.
 *
 * The archive's index is read and checked whole before anything is stored
 * (its format, entry count, the declared sizes of its DSON files), so that
 * a bundle refused as a whole changes nothing. Then each entry has a result
 * of its own: a file whose name is not a safe content path, that fails to
 * extract or that is not good DSON fails alone, with its code, and the
 * others go on. An entry name maps to a content path by dropping a first
 * folder named "Content" (how DAZ packages are laid out: Content/data/...,
 * Content/People/...); what remains is the path under a content root.
 */
#ifndef DSOND_BUNDLE_H
#define DSOND_BUNDLE_H

#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>

#include "cache.h"
#include "err.h"
#include "limits.h"

/* How a bundle reaches the writer. acquire is required; the rest may be NULL. */
struct bundle_hooks {
    struct cache *(*acquire)(void *context); /* the writer connection, locked */
    void (*release)(void *context);
    bool (*cancelled)(void *context); /* asked between files: stop (draining) */
    void *context;
};

/*
 * Ingests the bundle in `body` (borrowed). On success (the archive could be
 * read, whatever happened to its files) *answer is new:
 *   {"format": "zip"|"tar"|"tar.gz", "entries": N,
 *    "created", "replaced", "unchanged", "failed", "skipped": counts,
 *    "files": [{"name", "status", "path"?, "uri"?, "sha256"?, "bytes"?, "nodes"?,
 *               "modifiers"?, "formulas"?, "unresolved"? (a count),
 *               "code"?, "detail"?, "field"?, "offset"?}]}
 * with one item per entry that is not a folder, in archive order. status is
 * created | replaced | unchanged (ingested), failed (with code and detail:
 * invalid-utf8, invalid-path, path-escape, path-too-long, entry-too-large,
 * unsupported-compression, encrypted-entry, corrupt-entry, draining, or any
 * code an upload of the file alone would get) or skipped (code not-dson-extension
 * for a file that is not .dsf/.duf, unsupported-entry for a link or a
 * device, duplicate-path for a second entry of a content path already in
 * the bundle: the first one wins). `name` is the entry's name as stored,
 * with U+FFFD for bytes that are not UTF-8.
 * Of `limits` it reads bundle_entries, bundle_entry_bytes,
 * bundle_inflated_bytes, inflated_bytes (a .tar.gz) and what an upload
 * reads. Errors, where nothing is stored: archive_open's (not-an-archive,
 * corrupt-archive, too-many-entries, inflated-too-large); ERR_TOO_LARGE
 * "bundle-too-large" (extra limit_bytes) when the DSON files declare more
 * than bundle_inflated_bytes together; ERR_INTERNAL "out-of-memory".
 */
int bundle_ingest(const struct limits *limits, const unsigned char *body, size_t len,
                  const struct bundle_hooks *hooks, json_t **answer, struct err *err);

/*
 * The content path of archive entry `name` (`len` bytes): 0 with a new
 * string in *out, or -1 when it is not a safe content path. Errors (field
 * "name"): ERR_INVALID "invalid-utf8",
 * "invalid-path" (empty, a NUL or another control character), "path-escape"
 * (an absolute path, a drive letter, a ".." segment); ERR_TOO_LONG
 * "path-too-long".
 */
int bundle_content_path(const char *name, size_t len, char **out, struct err *err);

#endif
