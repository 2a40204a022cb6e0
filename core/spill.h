/*
 * spill: records that an ingest holds between its parse and its store,
 * moved out of memory into an unlinked temporary file.
 *
 * A figure of 20,000 bones keeps about 90 MB of channel text between the
 * moment it is read and the moment the writer stores it. Past a budget,
 * the parse appends such records here and the store reads them back, one
 * at a time, so that what an ingest holds in memory is bounded by the
 * budget and not by the file. The file is made on the first append, in
 * $TMPDIR (else /tmp), and unlinked at once: it goes when the spill is
 * freed or the process ends, whatever happens.
 */
#ifndef DSOND_SPILL_H
#define DSOND_SPILL_H

#include <stddef.h>

#include "err.h"

struct spill;

/* A new, empty spill (no file yet); NULL when out of memory. */
struct spill *spill_new(void);

/*
 * Appends `len` bytes (borrowed) as one record; *at is where it starts, to
 * give spill_read. Returns 0, or -1 with ERR_INTERNAL "spill-failed" when
 * the temporary file cannot be made or written (full or read-only
 * folder): the caller keeps the record in memory instead, and later
 * appends fail the same way.
 */
int spill_append(struct spill *spill, const void *data, size_t len, long long *at, struct err *err);

/*
 * Reads back the record of `len` bytes that starts at `at` into `out`
 * (at least `len` bytes, owned by the caller). Any thread may read while
 * no append runs. Returns 0, or -1 with ERR_INTERNAL "spill-failed".
 */
int spill_read(struct spill *spill, long long at, void *out, size_t len, struct err *err);

/* Accepts NULL; closes (and so removes) the temporary file. */
void spill_free(struct spill *spill);

#endif
