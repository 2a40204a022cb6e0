/*
 * ingest: one upload, from its bytes to the cache, all or nothing.
 *
 * The bytes are decoded, parsed, validated and their references resolved
 * before the cache is touched; the store is one transaction. Whatever goes
 * wrong, the cache is left as it was.
 */
#ifndef DSOND_INGEST_H
#define DSOND_INGEST_H

#include <jansson.h>
#include <stdbool.h>
#include <stddef.h>

#include "cache.h"
#include "dson.h"
#include "err.h"
#include "limits.h"

/*
 * Ingests `body` (borrowed) as the file at content path `path` (decoded, as
 * it arrives in a URL; NULL = take the document's asset_info.id). On success
 * *answer is new: {"uri", "path", "sha256", "bytes", "status", "nodes",
 * "modifiers", "formulas", "unresolved": [{from, field, target}]} and
 * *status says what happened.
 * Files that references name and the cache lacks are ingested on demand
 * (cache_ingest_missing), so that files under a content root arrive
 * with the file that needs them; what stays missing is listed.
 * Errors: those of decode_body, decode_json, dson_parse, dson_resolve_refs,
 * uri_normalize_path (ERR_TOO_LONG "path-too-long" for `path` or an
 * asset_info.id past LIMIT_CONTENT_PATH_BYTES, which is the request's own
 * path) and cache_store; ERR_TOO_LARGE "body-too-large" past
 * limits->body_bytes; ERR_INVALID "missing-asset-id" when `path` is NULL
 * and the document has no asset_info.id; ERR_UNAVAILABLE "draining" once the
 * process is stopping (stop.h), before the store commits; ERR_NO_SPACE
 * "insufficient-storage" when the disk is full (nothing is stored).
 */
int ingest_upload(struct cache *cache, const struct limits *limits, const char *path,
                  const unsigned char *body, size_t len, json_t **answer,
                  enum cache_store_status *status, struct err *err);

/*
 * ingest_upload in three steps, so that a server can do the expensive part
 * (decoding and parsing) without holding its single writer:
 *   ingest_check_unchanged  1 (with *answer, status "unchanged") when the
 *                           file at `path` already has these bytes, 0 when
 *                           not, -1 on error (body-too-large, a bad path);
 *                           needs only a read connection, unless `origin`
 *                           is given (it is then recorded)
 *   ingest_prepare          decodes, parses, validates and resolves; no
 *                           cache involved; *out is new (ingest_prepared_free)
 *   ingest_commit           stores, ingests missing targets, answers (`answer`
 *                           NULL: no answer is made, as a scan needs none)
 * Errors as for ingest_upload.
 */
struct ingest_prepared;
/* ingest_check_unchanged for a body whose SHA-256 (hex) and length are known:
 * 1 unchanged, 0 not, -1 on error, as it. */
int ingest_check_unchanged_hash(struct cache *cache, const struct limits *limits, const char *path,
                                const struct cache_origin *origin, const char *sha, size_t len,
                                json_t **answer, struct err *err);
int ingest_check_unchanged(struct cache *cache, const struct limits *limits, const char *path,
                           const struct cache_origin *origin, const unsigned char *body, size_t len,
                           json_t **answer, struct err *err);
int ingest_prepare(const struct limits *limits, const char *path, const unsigned char *body,
                   size_t len, struct ingest_prepared **out, struct err *err);
int ingest_commit(struct cache *cache, const struct ingest_prepared *prepared,
                  const struct cache_origin *origin, json_t **answer,
                  enum cache_store_status *status, struct err *err);
/* Accepts NULL. */
void ingest_prepared_free(struct ingest_prepared *prepared);
/* What was read of the document (borrowed from `prepared`), and its
 * normalised content path; for tests that compare ways of reading. */
const struct dson_file *ingest_prepared_doc(const struct ingest_prepared *prepared);
const char *ingest_prepared_path(const struct ingest_prepared *prepared);

/*
 * ingest_prepare for a body that arrives in pieces, in memory bounded by
 * the largest object the cache keeps rather than by the body: the body is
 * hashed and inflated as it comes, its JSON checked by jstream, and only
 * node and modifier definitions, the scene's lists and asset_info become
 * jansson values, one library entry at a time (see dson_stream_*).
 *   ingest_stream_new     `path` as for ingest_prepare (checked first);
 *                         *out is new (ingest_stream_free)
 *   ingest_stream_feed    the next bytes; -1 stops the stream (free it)
 *   ingest_stream_finish  the body has ended: *out as ingest_prepare's
 * Errors as for ingest_prepare, and in its order: a body error (size,
 * encoding, truncation) before a JSON one, a JSON one before a DSON one,
 * whichever byte each is at. Feed errors are body-too-large (past
 * limits->body_bytes), the compressed stream's, unsupported-encoding for a
 * UTF-16/32 byte order mark, and out-of-memory; JSON and DSON errors are
 * reported by finish, as they are in that order. Only body-too-large
 * fails a feed (-1): the caller stops sending; any other refusal is kept
 * and answered by finish, the rest of the body being hashed only.
 */
struct ingest_stream;
int ingest_stream_new(const struct limits *limits, const char *path, struct ingest_stream **out,
                      struct err *err);
int ingest_stream_feed(struct ingest_stream *stream, const unsigned char *data, size_t len,
                       struct err *err);
int ingest_stream_finish(struct ingest_stream *stream, struct ingest_prepared **out,
                         struct err *err);
/* The SHA-256 (lowercase hex, owned by the stream) of the bytes fed so far,
 * which ends the hashing: call it once the body has ended. A feed that was
 * refused for its content still hashes what follows, so that a body the
 * cache has already is recognised; NULL after body-too-large. */
const char *ingest_stream_sha(struct ingest_stream *stream);
/* Body bytes fed so far. */
size_t ingest_stream_bytes(const struct ingest_stream *stream);
/* The body's SHA-256 (lowercase hex) when the caller has it already: the
 * stream then does not hash again. */
void ingest_stream_set_sha(struct ingest_stream *stream, const char sha[65]);
/* Accepts NULL. */
void ingest_stream_free(struct ingest_stream *stream);

/*
 * ingest_upload for the bytes readable from `fd` (a file; read to its end
 * in pieces, never held whole): hashed once while it streams; when `path`
 * is given and the cache has these bytes there, the answer is "unchanged"
 * (as ingest_upload's, even when the bytes would be refused today).
 * Errors: ingest_upload's; ERR_INTERNAL "unreadable-file" when read fails.
 */
int ingest_fd(struct cache *cache, const struct limits *limits, const char *path, int fd,
              json_t **answer, enum cache_store_status *status, struct err *err);
/* ingest_prepare for what `fd` reads (streamed the same way); no cache
 * involved, so it may run on any thread. Errors as for ingest_fd. */
int ingest_prepare_fd(const struct limits *limits, const char *path, int fd,
                      struct ingest_prepared **out, struct err *err);

/*
 * ingest_prepare as it was before the stream: the whole text inflated, one
 * jansson tree of the whole document (decode_body, decode_json, dson_parse).
 * Kept for the tests that compare the two paths and for the benchmark;
 * same contract as ingest_prepare.
 */
int ingest_prepare_dom(const struct limits *limits, const char *path, const unsigned char *body,
                       size_t len, struct ingest_prepared **out, struct err *err);

/*
 * Deletes the file at content path `path` (decoded). *answer is new:
 * {"uri", "path", "status": "deleted", "nodes"}. Errors: uri_normalize_path's;
 * ERR_NOT_FOUND "file-not-found"; cache_delete_file's (ERR_NO_SPACE
 * "insufficient-storage" when even the reserve cannot make room).
 */
int ingest_delete(struct cache *cache, const char *path, json_t **answer, struct err *err);

/*
 * What is stored at content path `path` (decoded): *exists, and in `sha256`
 * the hex SHA-256 of its bytes ("" when none), the tag a conditional write
 * compares. Use the connection that will write, with nothing writing in
 * between, for the answer to still hold at the write. Errors:
 * uri_normalize_path's; the cache's.
 */
int ingest_stored_sha256(struct cache *cache, const char *path, bool *exists, char sha256[65],
                         struct err *err);

/* One unresolved reference as {from, field, target, target_uri} (new; NULL
 * when out of memory). */
json_t *ingest_ref_json(const struct cache_ref *ref);

/* Bound on the unresolved references listed inline in one answer. */
#define INGEST_UNRESOLVED_LISTED 1000

/*
 * The unresolved references of one file as a JSON array (new), at most
 * INGEST_UNRESOLVED_LISTED; `*truncated` (may be NULL) says whether more exist.
 */
int ingest_unresolved_json(struct cache *cache, long long file_id, json_t **out, int *truncated,
                           struct err *err);

#endif
