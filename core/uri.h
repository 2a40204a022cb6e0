/*
 * uri: DSON asset addresses.
 *
 * DSON URIs look like RFC 3986 but are not: the fragment (#asset_id) comes
 * before the query (?property_path), a node path may precede the file part
 * with a ':' (`head:/data/G9.dsf#head?center_point/y`), and the `name`
 * scheme searches by name (`name://@selection/lShldrBend:?rotation/x/value`).
 * Parsing splits at the structural characters first and percent-decodes each
 * part afterwards, so that an encoded '#' (%23) in a file name stays in the
 * file name.
 *
 * Content paths are kept decoded, '/'-separated, with a leading '/', relative
 * to a content root; their lookup key is the path lower-cased (ASCII only),
 * because DAZ content is authored on case-insensitive file systems.
 */
#ifndef DSOND_URI_H
#define DSOND_URI_H

#include <stdbool.h>
#include <stddef.h>

#include "err.h"

enum uri_scheme { URI_SCHEME_ID = 0, URI_SCHEME_NAME };

struct uri {
    enum uri_scheme scheme;
    bool explicit_scheme; /* "id:" or "name:" was written */
    char *node_path;      /* decoded text before ':' ("@selection/lShldrBend"), or NULL */
    char *node_selector;  /* decoded text after '#' inside the node path, or NULL */
    char *file_path;      /* decoded file part; "" for same-document (#id), NULL when absent */
    char *asset_id;       /* decoded text after '#', or NULL when there is no '#' */
    char *property;       /* decoded text after '?', or NULL */
};

/*
 * Parses `text` into `out` (all strings new, release with uri_free).
 * Errors: ERR_INVALID "invalid-uri" (empty text, %00, text with control
 * characters); ERR_INVALID "invalid-utf8" (the text, or a part once
 * decoded, is not UTF-8: every part of a parsed URI is); ERR_INTERNAL
 * "out-of-memory".
 */
int uri_parse(const char *text, struct uri *out, struct err *err);

/*
 * uri_parse for the URIs a request gives (channel keys, figure, nodes, pose,
 * ?uri=): a '%' must be followed by two hex digits there, as RFC 3986 and
 * uri_encode write it. Documents stay lenient (uri_parse, uri_decode), since
 * real files contain such text and a reference that is refused here would
 * make a whole file refused; a client can always write "%25".
 * Errors: uri_parse's, and ERR_INVALID "invalid-uri" for a '%' that is not
 * followed by two hex digits (offset = where, field = the text).
 */
int uri_parse_strict(const char *text, struct uri *out, struct err *err);

/* Releases the strings of `u` and zeroes it. Accepts NULL. */
void uri_free(struct uri *u);

/*
 * Percent-decodes `len` bytes of `text` into a new NUL-terminated string
 * (caller frees). A '%' not followed by two hex digits is kept literally, as
 * real files contain such text (uri_parse_strict refuses it in requests).
 * Errors: ERR_INVALID "invalid-uri" for %00; ERR_INVALID "invalid-utf8"
 * when the decoded text is not UTF-8 ("%ff", an overlong "%c0%af"), so that
 * nothing decoded can fail to be shown; ERR_INTERNAL.
 */
int uri_decode(const char *text, size_t len, char **out, struct err *err);

/*
 * Percent-encodes `text` the way DSON writes URIs: unreserved characters,
 * '/' and the sub-delimiters stay; space, '#', '?', '%', control and
 * non-ASCII bytes become %XX. Returns a new string (caller frees), or NULL
 * when out of memory.
 */
char *uri_encode(const char *text);

/*
 * Normalises a decoded content path: '\' becomes '/', repeated '/' collapse,
 * "." segments go, a leading '/' is ensured. A path without a leading '/' is
 * taken relative to `base_dir` (the referencing file's folder, itself a
 * normalised path) when `base_dir` is not NULL.
 * Errors (field = the path): ERR_INVALID "path-escape" for ".." segments
 * and absolute host paths (a first segment ending in ':', as in "C:/..." or
 * "/C:/..."), ERR_INVALID "invalid-path" for an empty path or a NUL or
 * control character; ERR_INVALID "invalid-utf8" with field "path" for a path
 * that is not UTF-8 (callers with a JSON pointer put theirs in its place);
 * ERR_TOO_LONG "path-too-long" for a result past uri_max_path_bytes();
 * ERR_INTERNAL. On success *out is new (caller frees).
 */
int uri_normalize_path(const char *path, const char *base_dir, char **out, struct err *err);

/* Sets the content path bound uri_normalize_path applies (bytes, at most
 * LIMIT_CONTENT_PATH_BYTES, which it is until set). Process-wide: set once
 * at startup, before any thread reads it. */
void uri_set_max_path_bytes(size_t bytes);

/* The bound uri_normalize_path applies now. */
size_t uri_max_path_bytes(void);

/* The lookup key of a normalised path (ASCII lower case); new, NULL on OOM. */
char *uri_path_key(const char *path);

/* The folder of a normalised path, "/" for a top-level file; new, NULL on OOM. */
char *uri_dirname(const char *path);

/*
 * The URI of a node as DSON writes it: encode(path) "#" encode(id).
 * New string (caller frees), NULL on OOM. `id` NULL gives the file URI.
 */
char *uri_for_node(const char *path, const char *id);

#endif
