/*
 * reserve: disk space kept back for the day the disk under the cache is
 * full, and whether it is.
 *
 * SQLite needs room to delete: a delete's pages go to the write-ahead log
 * before they reach the database, and on a full disk that write fails like
 * the ingest that filled it, so space could not be freed through the API.
 * The reserve is a file next to the database (`<db>-reserve`) that holds
 * `bytes` of allocated space (posix_fallocate: real blocks, not a sparse
 * file). Only a delete may give it back, and only once the storage is
 * full; the delete then runs in the room it made, the log is checkpointed
 * and cut back, and the reserve is taken again as soon as the disk has it.
 *
 * Full is what a write that failed for want of space (ERR_NO_SPACE) says,
 * and it stays so until space is back: the reserve is whole again and a
 * 1 MiB write fits beside it. A write goes to the write-ahead log first
 * (which SQLite reuses from its start once checkpointed) and then into the
 * database (its free pages first, which deletes make); what neither has
 * comes from the filesystem's free space, within the process's file-size
 * limit (RLIMIT_FSIZE) when one is set.
 *
 * Thread-safe: one reserve is shared by the writer and every reader.
 */
#ifndef DSOND_RESERVE_H
#define DSOND_RESERVE_H

#include <stdbool.h>
#include <stddef.h>

#include "cache.h"
#include "err.h"

struct reserve;

/*
 * Opens (creating it) the reserve of the database at `db_path` (borrowed;
 * its folder must exist) and allocates it to `bytes` (more than 0). A disk
 * with no room for it is not an error: the storage starts out full, and
 * reserve_check says so until it has room. *out is new (reserve_free).
 * Errors: ERR_INTERNAL "cache-open" when the file cannot be created or
 * allocated for another reason than space; out of memory.
 */
int reserve_open(const char *db_path, size_t bytes, struct reserve **out, struct err *err);

/* At start-up: the storage is full from now on when the reserve cannot be
 * whole or a 1 MiB write does not fit beside it (the free pages of `cache`,
 * borrowed, may be NULL, counted), so that readiness says so before any
 * write fails. Accepts a NULL reserve. */
void reserve_probe(struct reserve *reserve, struct cache *cache);

/* Closes the reserve; its file stays for the next start. Accepts NULL. */
void reserve_free(struct reserve *reserve);

/* The reserve's size as configured. */
size_t reserve_bytes(const struct reserve *reserve);

/* A write failed for want of space: `why` (borrowed) says which. From now
 * on the storage is full until space is back. Accepts a NULL reserve. */
void reserve_note_full(struct reserve *reserve, const char *why);

/* Whether the storage was found full and space is not known to be back
 * (no probe: what the last write or check found). False for NULL. */
bool reserve_is_full(struct reserve *reserve);

/* Gives the reserve's space back to the filesystem, for a delete on a full
 * disk. Returns whether it held any. False for NULL. */
bool reserve_release(struct reserve *reserve);

/* Takes the reserve's space again when the disk has it (after a delete
 * made room); nothing changes when it does not. Returns whether the
 * reserve is whole now (true for NULL). */
bool reserve_refill(struct reserve *reserve);

/*
 * Before a write commits: 0 when the disk can take the database growing to
 * `db_bytes` (its size once the write is in) beside the reserve, counting
 * the WAL frames that growth needs beyond what the WAL can reuse. A reserve
 * given back and not yet whole is taken again first; while the disk has no
 * room for it (ENOSPC, a quota), the write is refused, since even a write
 * into free pages grows the WAL into the room the next delete needs. Else
 * -1 with ERR_NO_SPACE "insufficient-storage" (extra reserve_bytes), and
 * the storage is full from now on (the write is to be rolled back). 0 for a
 * NULL reserve.
 */
int reserve_check_growth(struct reserve *reserve, long long db_bytes, struct err *err);

/*
 * 0 while the storage is not full. While it is, looks whether space is
 * back (refilling the reserve, then measuring the room beside it, the free
 * pages of `cache`'s database included): 0 when it is, the full state then
 * cleared and *recovered (may be NULL) set true; else -1 with ERR_NO_SPACE
 * "insufficient-storage" saying what room there is. 0 for a NULL reserve.
 */
int reserve_check(struct reserve *reserve, struct cache *cache, bool *recovered, struct err *err);

#endif
