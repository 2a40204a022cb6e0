/*
 * roots: DAZ content directories on the host, and the mapping between
 * content paths (/data/Daz 3D/...) and files under them.
 *
 * Roots are searched in order and the first hit wins. Lookups are
 * case-insensitive per path component, as DAZ content is authored on
 * case-insensitive file systems. A content path can never name a file
 * outside its root: ".." segments are refused by uri_normalize_path, and
 * a symbolic link whose target leaves the root is refused here.
 */
#ifndef DSOND_ROOTS_H
#define DSOND_ROOTS_H

#include <stdbool.h>
#include <stddef.h>

#include "err.h"

struct roots;

/*
 * Opens `count` root directories (borrowed strings). Each must exist and be
 * a directory; they are resolved to their real paths. *out is new
 * (roots_free). Errors: ERR_INVALID "invalid-content-root" naming the root.
 * `count` 0 gives an empty set (every lookup misses).
 */
int roots_open(char *const *dirs, size_t count, struct roots **out, struct err *err);

/* Releases the set. Accepts NULL. */
void roots_free(struct roots *roots);

/* Number of roots and the real path of root `index`. */
size_t roots_count(const struct roots *roots);
const char *roots_dir(const struct roots *roots, size_t index);

/*
 * Finds the host file for a normalised content path. Returns 1 with
 * *host_path (new) and *root_index set when found, 0 when no root has it,
 * `real_path` (may be NULL) gets the content path as spelled on disk (new),
 * -1 on error: ERR_INVALID "path-escape" when the file found resolves
 * (through symbolic links) outside its root, with field = the content path.
 */
int roots_locate(const struct roots *roots, const char *content_path, char **host_path,
                 char **real_path, size_t *root_index, struct err *err);

/* True when `name` ends in .dsf or .duf, in any case. */
bool roots_is_dson_name(const char *name);

#endif
