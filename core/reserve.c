/*
 * reserve: the space kept back for deletes on a full disk (see reserve.h).
 */
#include "reserve.h"

#include <errno.h>
#include <fcntl.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

/* The write that must fit again before the storage is no longer full. */
#define RESERVE_READY_BYTES ((long long)1 << 20)
/* The room of a filesystem that does not tell: more than any write. */
#define RESERVE_UNKNOWN_ROOM ((long long)1 << 60)

struct reserve;
static bool write_fits(const struct reserve *reserve, long long free_pages, char *detail,
                       size_t size);

struct reserve {
    pthread_mutex_t lock;
    int fd;
    char *path;     /* <db>-reserve */
    char *db_path;  /* its database */
    char *wal_path; /* and its write-ahead log, <db>-wal */
    char *folder;   /* where both are: the filesystem that fills */
    size_t bytes;
    bool whole;     /* the file holds `bytes` of allocated space */
    int fill_error; /* why the last fill failed (ENOSPC, EDQUOT, EFBIG...), 0 when whole */
    bool full;      /* a write failed for want of space, and space is not back */
    char why[240];  /* that write's error, for the readiness answer */
};

static bool is_space_errno(int code)
{
    return code == ENOSPC || code == EDQUOT || code == EFBIG;
}

/* Allocates the whole reserve, or none of it: a part of one would take
 * space the database needs without being the room a delete needs. Returns
 * 0, ENOSPC (or EDQUOT, EFBIG) when the disk has no room, another errno
 * for anything else. Called with the lock held (or before sharing). */
static int fill(struct reserve *reserve)
{
    int rc = posix_fallocate(reserve->fd, 0, (off_t)reserve->bytes);
    if (rc == 0) {
        struct stat info;
        /* A reserve that was larger (the option went down) shrinks to size. */
        if (fstat(reserve->fd, &info) == 0 && (size_t)info.st_size > reserve->bytes &&
            ftruncate(reserve->fd, (off_t)reserve->bytes) != 0)
            rc = errno;
    }
    if (rc != 0 && ftruncate(reserve->fd, 0) != 0)
        rc = errno;
    reserve->whole = rc == 0;
    reserve->fill_error = rc;
    return rc;
}

int reserve_open(const char *db_path, size_t bytes, struct reserve **out, struct err *err)
{
    struct reserve *reserve = calloc(1, sizeof *reserve);
    if (reserve == NULL)
        return err_nomem(err);
    reserve->fd = -1;
    reserve->bytes = bytes;
    pthread_mutex_init(&reserve->lock, NULL);
    size_t len = strlen(db_path);
    reserve->path = malloc(len + sizeof "-reserve");
    reserve->wal_path = malloc(len + sizeof "-wal");
    reserve->db_path = strdup(db_path);
    reserve->folder = malloc(len + 2); /* "." fits when db_path has no '/', even "" */
    if (reserve->path == NULL || reserve->wal_path == NULL || reserve->db_path == NULL ||
        reserve->folder == NULL) {
        reserve_free(reserve);
        return err_nomem(err);
    }
    (void)snprintf(reserve->path, len + sizeof "-reserve", "%s-reserve", db_path);
    (void)snprintf(reserve->wal_path, len + sizeof "-wal", "%s-wal", db_path);
    memcpy(reserve->folder, db_path, len + 1);
    char *slash = strrchr(reserve->folder, '/');
    if (slash == NULL)
        memcpy(reserve->folder, ".", 2);
    else if (slash == reserve->folder)
        slash[1] = '\0';
    else
        *slash = '\0';
    reserve->fd = open(reserve->path, O_RDWR | O_CREAT | O_CLOEXEC, 0600);
    if (reserve->fd < 0) {
        err_set(err, ERR_INTERNAL, "cache-open", "cannot create the storage reserve %s: %s",
                reserve->path, strerror(errno));
        reserve_free(reserve);
        return -1;
    }
    int rc = fill(reserve);
    if (rc != 0 && !is_space_errno(rc)) {
        err_set(err, ERR_INTERNAL, "cache-open", "cannot allocate the storage reserve %s: %s",
                reserve->path, strerror(rc));
        reserve_free(reserve);
        return -1;
    }
    if (rc != 0) {
        reserve->full = true;
        (void)snprintf(reserve->why, sizeof reserve->why,
                       "the disk had no room for the %zu-byte storage reserve at start-up", bytes);
    }
    *out = reserve;
    return 0;
}

void reserve_probe(struct reserve *reserve, struct cache *cache)
{
    long long free_pages = 0;
    char found[240];
    if (reserve == NULL)
        return;
    pthread_mutex_lock(&reserve->lock);
    if (!reserve->whole)
        fill(reserve);
    if (cache != NULL && cache_free_bytes(cache, &free_pages, NULL) != 0)
        free_pages = 0;
    if (!reserve->full &&
        (!reserve->whole || !write_fits(reserve, free_pages, found, sizeof found))) {
        reserve->full = true;
        (void)snprintf(reserve->why, sizeof reserve->why, "found so before anything was written");
    }
    pthread_mutex_unlock(&reserve->lock);
}

void reserve_free(struct reserve *reserve)
{
    if (reserve == NULL)
        return;
    if (reserve->fd >= 0)
        close(reserve->fd);
    pthread_mutex_destroy(&reserve->lock);
    free(reserve->path);
    free(reserve->wal_path);
    free(reserve->db_path);
    free(reserve->folder);
    free(reserve);
}

size_t reserve_bytes(const struct reserve *reserve)
{
    return reserve->bytes;
}

void reserve_note_full(struct reserve *reserve, const char *why)
{
    if (reserve == NULL)
        return;
    pthread_mutex_lock(&reserve->lock);
    reserve->full = true;
    (void)snprintf(reserve->why, sizeof reserve->why, "%s", why != NULL ? why : "");
    pthread_mutex_unlock(&reserve->lock);
}

bool reserve_is_full(struct reserve *reserve)
{
    if (reserve == NULL)
        return false;
    pthread_mutex_lock(&reserve->lock);
    bool full = reserve->full;
    pthread_mutex_unlock(&reserve->lock);
    return full;
}

bool reserve_release(struct reserve *reserve)
{
    if (reserve == NULL)
        return false;
    pthread_mutex_lock(&reserve->lock);
    struct stat info;
    bool held = fstat(reserve->fd, &info) == 0 && info.st_blocks > 0;
    if (held && ftruncate(reserve->fd, 0) != 0)
        held = false;
    reserve->whole = false;
    pthread_mutex_unlock(&reserve->lock);
    return held;
}

bool reserve_refill(struct reserve *reserve)
{
    if (reserve == NULL)
        return true;
    pthread_mutex_lock(&reserve->lock);
    if (!reserve->whole)
        fill(reserve);
    bool whole = reserve->whole;
    pthread_mutex_unlock(&reserve->lock);
    return whole;
}

static long long file_size(const char *path)
{
    struct stat info;
    return stat(path, &info) == 0 ? (long long)info.st_size : 0;
}

static long long at_least_zero(long long value)
{
    return value > 0 ? value : 0;
}

/* What the database and its WAL can still grow by: the filesystem's free
 * space, within the file-size limit when one is set. */
struct room {
    long long disk, wal, db;
    long long wal_size, db_size;
};

static void measure(const struct reserve *reserve, struct room *room)
{
    struct statvfs fs;
    /* A filesystem that does not say its size (statvfs fails, or reports no
     * blocks at all) is not taken to be full: only a failed write says so. */
    if (statvfs(reserve->folder, &fs) == 0 && fs.f_blocks > 0)
        room->disk = (long long)fs.f_bavail * (long long)fs.f_frsize;
    else
        room->disk = RESERVE_UNKNOWN_ROOM;
    room->wal_size = file_size(reserve->wal_path);
    room->db_size = file_size(reserve->db_path);
    room->wal = room->db = room->disk;
    struct rlimit limit;
    if (getrlimit(RLIMIT_FSIZE, &limit) == 0 && limit.rlim_cur != RLIM_INFINITY) {
        long long below_wal = at_least_zero((long long)limit.rlim_cur - room->wal_size);
        long long below_db = at_least_zero((long long)limit.rlim_cur - room->db_size);
        if (below_wal < room->wal)
            room->wal = below_wal;
        if (below_db < room->db)
            room->db = below_db;
    }
}

int reserve_check_growth(struct reserve *reserve, long long db_bytes, struct err *err)
{
    if (reserve == NULL)
        return 0;
    struct room room;
    pthread_mutex_lock(&reserve->lock);
    /* A reserve given back (for a checkpoint, a delete, or opening the
     * cache on a full disk) that cannot be taken again means its room is
     * the disk's last: a write refused here leaves it to the next delete.
     * Let through, a write that reuses free pages still grows the
     * write-ahead log, and small ones did until a delete found nothing. */
    if (!reserve->whole)
        fill(reserve);
    /* Only a disk without the room is a reason: a reserve larger than the
     * file-size limit (EFBIG) can never be whole, and refusing every write
     * for it would be worse than having no reserve. */
    bool owed = !reserve->whole && (reserve->fill_error == ENOSPC || reserve->fill_error == EDQUOT);
    measure(reserve, &room);
    long long growth = at_least_zero(db_bytes - room.db_size);
    long long frames = at_least_zero(growth - room.wal_size);
    bool fits = !owed && growth <= room.db && frames <= room.wal && growth + frames <= room.disk;
    if (!fits) {
        reserve->full = true;
        if (!owed)
            (void)snprintf(reserve->why, sizeof reserve->why,
                           "a write would have grown the database by %lld bytes", growth);
        else
            (void)snprintf(reserve->why, sizeof reserve->why,
                           "the storage reserve, given back, cannot be taken again");
    }
    pthread_mutex_unlock(&reserve->lock);
    if (fits)
        return 0;
    if (owed) {
        err_set(err, ERR_NO_SPACE, "insufficient-storage",
                "the disk under the cache is full: the %zu-byte storage reserve was given back "
                "and the disk has no room to take it again, so it is kept for deletes; nothing "
                "of this write was stored: DELETE files or free space on the disk, then retry",
                reserve->bytes);
        err_add_extra(err, "reserve_bytes", json_integer((json_int_t)reserve->bytes));
        return -1;
    }
    return err_set(err, ERR_NO_SPACE, "insufficient-storage",
                   "the disk under the cache is full: this write adds %lld bytes to the "
                   "database and the disk has %lld free beside the storage reserve; nothing "
                   "of it was stored: DELETE files or free space on the disk, then retry",
                   growth, room.disk);
}

/*
 * Whether a write of RESERVE_READY_BYTES fits: its pages go to the WAL
 * first (which starts over from its beginning once checkpointed, so its
 * whole file is reusable) and then into the database (its free pages
 * first); what neither has comes from the filesystem. Called with the lock
 * held; *detail says what was found.
 */
static bool write_fits(const struct reserve *reserve, long long free_pages, char *detail,
                       size_t size)
{
    struct room room;
    measure(reserve, &room);
    long long need_wal = at_least_zero(RESERVE_READY_BYTES - room.wal_size);
    long long need_db = at_least_zero(RESERVE_READY_BYTES - free_pages);
    (void)snprintf(
        detail, size,
        "%lld bytes free on the disk%s, a %lld-byte write-ahead log to reuse, %lld bytes "
        "of free database pages",
        room.disk,
        room.wal < room.disk || room.db < room.disk ? " (less under the file-size limit)" : "",
        room.wal_size, free_pages);
    return need_wal <= room.wal && need_db <= room.db && need_wal + need_db <= room.disk;
}

int reserve_check(struct reserve *reserve, struct cache *cache, bool *recovered, struct err *err)
{
    if (recovered != NULL)
        *recovered = false;
    if (reserve == NULL)
        return 0;
    pthread_mutex_lock(&reserve->lock);
    if (!reserve->full) {
        pthread_mutex_unlock(&reserve->lock);
        return 0;
    }
    if (!reserve->whole)
        fill(reserve);
    long long free_pages = 0;
    if (cache != NULL && cache_free_bytes(cache, &free_pages, NULL) != 0)
        free_pages = 0;
    char found[240];
    bool fits = write_fits(reserve, free_pages, found, sizeof found);
    if (reserve->whole && fits) {
        reserve->full = false;
        pthread_mutex_unlock(&reserve->lock);
        if (recovered != NULL)
            *recovered = true;
        return 0;
    }
    err_set(err, ERR_NO_SPACE, "insufficient-storage",
            "the disk under the cache is full (%s): %s; %s; DELETE files or free space on the "
            "disk",
            reserve->why, found,
            !reserve->whole ? "the storage reserve cannot be taken back"
                            : "a 1 MiB write would not fit");
    err_add_extra(err, "reserve_bytes", json_integer((json_int_t)reserve->bytes));
    pthread_mutex_unlock(&reserve->lock);
    return -1;
}
