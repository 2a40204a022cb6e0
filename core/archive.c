/*
 * archive: a bounded zip central-directory reader and a tar header walker,
 * over a buffer in memory. Formats as PKWARE's APPNOTE 6.3 (zip, zip64) and
 * POSIX pax / ustar with the GNU long-name extension (tar) write them.
 */
#include "archive.h"

#include <stdlib.h>
#include <string.h>
#include <zlib.h>

/* Zip record signatures and fixed sizes. */
#define ZIP_LOCAL_SIG      0x04034b50u
#define ZIP_CENTRAL_SIG    0x02014b50u
#define ZIP_END_SIG        0x06054b50u
#define ZIP64_END_SIG      0x06064b50u
#define ZIP64_LOCATOR_SIG  0x07064b50u
#define ZIP_LOCAL_SIZE     30u
#define ZIP_CENTRAL_SIZE   46u
#define ZIP_END_SIZE       22u
#define ZIP64_END_SIZE     56u
#define ZIP64_LOCATOR_SIZE 20u
#define ZIP_MAX_COMMENT    0xffffu
#define TAR_BLOCK          512u
/* A pax header or GNU long name is a path, not data: bounded by what a
 * path can be. */
#define TAR_MAX_META 65536u

const char *archive_format_name(enum archive_format format)
{
    switch (format) {
    case ARCHIVE_ZIP:
        return "zip";
    case ARCHIVE_TAR:
        return "tar";
    default:
        return "tar.gz";
    }
}

static uint16_t le16(const unsigned char *p)
{
    return (uint16_t)(p[0] | (p[1] << 8));
}

static uint32_t le32(const unsigned char *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static uint64_t le64(const unsigned char *p)
{
    return (uint64_t)le32(p) | ((uint64_t)le32(p + 4) << 32);
}

/* Whether [offset, offset + size) lies inside a buffer of `len` bytes. */
static bool inside(uint64_t offset, uint64_t size, size_t len)
{
    return offset <= len && size <= len - offset;
}

static int corrupt(struct err *err, uint64_t offset, const char *what)
{
    err_set(err, ERR_INVALID, "corrupt-archive", "the archive is damaged at byte %llu: %s",
            (unsigned long long)offset, what);
    err_set_offset(err, (long long)offset);
    return -1;
}

static int too_many(struct err *err, size_t max_entries)
{
    err_set(err, ERR_TOO_LARGE, "too-many-entries",
            "the archive has more than %zu entries (max_bundle_entries)", max_entries);
    err_add_extra(err, "limit_entries", json_integer((json_int_t)max_entries));
    return -1;
}

void archive_free(struct archive *archive)
{
    if (archive == NULL)
        return;
    for (size_t i = 0; i < archive->count; i++)
        free(archive->entries[i].name);
    free(archive->entries);
    free(archive->inflated);
    free(archive);
}

/* Appends an entry (its name copied from `name`, `name_len` bytes). */
static struct archive_entry *add_entry(struct archive *archive, size_t *capacity, const void *name,
                                       size_t name_len, struct err *err)
{
    if (archive->count == *capacity) {
        size_t bigger = *capacity == 0 ? 64 : *capacity * 2;
        struct archive_entry *grown = realloc(archive->entries, bigger * sizeof *grown);
        if (grown == NULL) {
            err_nomem(err);
            return NULL;
        }
        archive->entries = grown;
        *capacity = bigger;
    }
    struct archive_entry *entry = &archive->entries[archive->count];
    memset(entry, 0, sizeof *entry);
    entry->name = malloc(name_len + 1);
    if (entry->name == NULL) {
        err_nomem(err);
        return NULL;
    }
    memcpy(entry->name, name, name_len);
    entry->name[name_len] = '\0';
    entry->name_len = name_len;
    archive->count++;
    return entry;
}

/* ---------------------------------------------------------------- zip */

/* The end of central directory record: its offset, or -1 when none. */
static long long find_zip_end(const unsigned char *data, size_t len)
{
    if (len < ZIP_END_SIZE)
        return -1;
    size_t last = len - ZIP_END_SIZE;
    size_t first = last > ZIP_MAX_COMMENT ? last - ZIP_MAX_COMMENT : 0;
    for (size_t at = last + 1; at-- > first;) {
        /* The comment must end within the buffer, as its length says. */
        if (le32(data + at) == ZIP_END_SIG && at + ZIP_END_SIZE + le16(data + at + 20) <= len)
            return (long long)at;
    }
    return -1;
}

struct zip_directory {
    uint64_t entries;
    uint64_t size;
    uint64_t offset;
};

static int read_zip_directory(const unsigned char *data, size_t len, size_t end,
                              struct zip_directory *dir, struct err *err)
{
    const unsigned char *e = data + end;
    if (le16(e + 4) != 0 || le16(e + 6) != 0 || le16(e + 8) != le16(e + 10))
        return corrupt(err, end, "an archive split across disks (not supported)");
    dir->entries = le16(e + 10);
    dir->size = le32(e + 12);
    dir->offset = le32(e + 16);
    bool zip64 = dir->entries == 0xffff || dir->size == 0xffffffffu || dir->offset == 0xffffffffu;
    if (!zip64)
        return 0;
    if (end < ZIP64_LOCATOR_SIZE || le32(data + end - ZIP64_LOCATOR_SIZE) != ZIP64_LOCATOR_SIG)
        return corrupt(err, end, "zip64 sizes without a zip64 end locator");
    uint64_t at = le64(data + end - ZIP64_LOCATOR_SIZE + 8);
    if (!inside(at, ZIP64_END_SIZE, len) || le32(data + at) != ZIP64_END_SIG)
        return corrupt(err, end - ZIP64_LOCATOR_SIZE,
                       "the zip64 end record is not where its "
                       "locator says");
    const unsigned char *e64 = data + at;
    if (le32(e64 + 16) != 0 || le32(e64 + 20) != 0 || le64(e64 + 24) != le64(e64 + 32))
        return corrupt(err, at, "an archive split across disks (not supported)");
    dir->entries = le64(e64 + 32);
    dir->size = le64(e64 + 40);
    dir->offset = le64(e64 + 48);
    return 0;
}

/* The zip64 extended information extra field fills what the record gave as 0xffffffff. */
static int zip64_extra(const unsigned char *extra, size_t extra_len, uint64_t *size,
                       uint64_t *stored_size, uint64_t *local_offset, uint64_t record,
                       struct err *err)
{
    bool want_size = *size == 0xffffffffu, want_stored = *stored_size == 0xffffffffu,
         want_offset = *local_offset == 0xffffffffu;
    if (!want_size && !want_stored && !want_offset)
        return 0;
    for (size_t at = 0; at + 4 <= extra_len;) {
        uint16_t id = le16(extra + at), field_len = le16(extra + at + 2);
        if (at + 4 + field_len > extra_len)
            break;
        if (id == 0x0001) {
            const unsigned char *p = extra + at + 4;
            size_t left = field_len;
            uint64_t *wanted[3] = {want_size ? size : NULL, want_stored ? stored_size : NULL,
                                   want_offset ? local_offset : NULL};
            for (int i = 0; i < 3; i++) {
                if (wanted[i] == NULL)
                    continue;
                if (left < 8)
                    return corrupt(err, record, "a zip64 extra field too short for its sizes");
                *wanted[i] = le64(p);
                p += 8;
                left -= 8;
            }
            return 0;
        }
        at += 4 + (size_t)field_len;
    }
    return corrupt(err, record, "zip64 sizes without a zip64 extra field");
}

static int compare_offsets(const void *a, const void *b)
{
    const struct archive_entry *const *x = a, *const *y = b;
    return (*x)->header_offset < (*y)->header_offset   ? -1
           : (*x)->header_offset > (*y)->header_offset ? 1
                                                       : 0;
}

/* Entries whose bytes overlap are how a few kilobytes inflate to terabytes
 * (every entry a view of one stream): refused. */
static int check_overlaps(struct archive *archive, struct err *err)
{
    if (archive->count < 2)
        return 0;
    struct archive_entry **order = malloc(archive->count * sizeof *order);
    if (order == NULL)
        return err_nomem(err);
    for (size_t i = 0; i < archive->count; i++)
        order[i] = &archive->entries[i];
    qsort(order, archive->count, sizeof *order, compare_offsets);
    int rc = 0;
    for (size_t i = 1; i < archive->count && rc == 0; i++) {
        const struct archive_entry *before = order[i - 1];
        if (before->data_offset + before->stored_size > order[i]->header_offset)
            rc = corrupt(err, order[i]->header_offset,
                         "two entries share bytes (an overlapping zip)");
    }
    free(order);
    return rc;
}

static int open_zip(struct archive *archive, size_t max_entries, struct err *err)
{
    const unsigned char *data = archive->data;
    size_t len = archive->data_len, capacity = 0;
    long long end = find_zip_end(data, len);
    struct zip_directory dir;
    if (end < 0)
        return corrupt(err, len, "no end of central directory record");
    if (read_zip_directory(data, len, (size_t)end, &dir, err) != 0)
        return -1;
    if (dir.entries > max_entries)
        return too_many(err, max_entries);
    if (!inside(dir.offset, dir.size, len) || dir.offset + dir.size > (uint64_t)end)
        return corrupt(err, (uint64_t)end, "the central directory is not inside the archive");
    uint64_t at = dir.offset, stop = dir.offset + dir.size;
    for (uint64_t i = 0; i < dir.entries; i++) {
        if (!inside(at, ZIP_CENTRAL_SIZE, len) || at + ZIP_CENTRAL_SIZE > stop ||
            le32(data + at) != ZIP_CENTRAL_SIG)
            return corrupt(err, at, "a central directory entry without its signature");
        const unsigned char *c = data + at;
        uint16_t name_len = le16(c + 28), extra_len = le16(c + 30), comment_len = le16(c + 32);
        uint64_t record_end = at + ZIP_CENTRAL_SIZE + name_len + extra_len + comment_len;
        if (record_end > stop)
            return corrupt(err, at, "a central directory entry runs past the directory");
        struct archive_entry *entry =
            add_entry(archive, &capacity, c + ZIP_CENTRAL_SIZE, name_len, err);
        if (entry == NULL)
            return -1;
        entry->method = le16(c + 10);
        entry->encrypted = (le16(c + 8) & 1) != 0;
        entry->crc32 = le32(c + 16);
        entry->stored_size = le32(c + 20);
        entry->size = le32(c + 24);
        entry->header_offset = le32(c + 42);
        if (zip64_extra(c + ZIP_CENTRAL_SIZE + name_len, extra_len, &entry->size,
                        &entry->stored_size, &entry->header_offset, at, err) != 0)
            return -1;
        /* A Unix symbolic link (made by 3, S_IFLNK in the high attribute bits). */
        uint32_t mode = le32(c + 38) >> 16;
        bool unix_made = (le16(c + 4) >> 8) == 3;
        if (name_len > 0 && c[ZIP_CENTRAL_SIZE + name_len - 1] == '/')
            entry->type = ARCHIVE_FOLDER;
        else if (unix_made && (mode & 0170000u) != 0 && (mode & 0170000u) != 0100000u &&
                 (mode & 0170000u) != 0040000u)
            entry->type = ARCHIVE_OTHER;
        else if (unix_made && (mode & 0170000u) == 0040000u)
            entry->type = ARCHIVE_FOLDER;
        else
            entry->type = ARCHIVE_FILE;
        /* The local header: its own name and extra lengths say where the
         * data starts; the data must end before the central directory. */
        uint64_t local = entry->header_offset;
        if (!inside(local, ZIP_LOCAL_SIZE, len) || le32(data + local) != ZIP_LOCAL_SIG)
            return corrupt(err, local,
                           "an entry's local header is not where the central "
                           "directory says");
        uint64_t data_start =
            local + ZIP_LOCAL_SIZE + le16(data + local + 26) + le16(data + local + 28);
        if (!inside(data_start, entry->stored_size, len) ||
            data_start + entry->stored_size > dir.offset)
            return corrupt(err, local, "an entry's data runs past the archive's entries");
        entry->data_offset = data_start;
        at = record_end;
    }
    return check_overlaps(archive, err);
}

/* ---------------------------------------------------------------- tar */

/* An octal field (NUL or space terminated), or GNU's base-256 (high bit
 * set). -1 when it is neither. */
static long long tar_number(const unsigned char *field, size_t size)
{
    if (field[0] & 0x80) {
        unsigned long long value = field[0] & 0x3f;
        if (field[0] & 0x40)
            return -1; /* negative */
        for (size_t i = 1; i < size; i++) {
            if (value >> 55)
                return -1;
            value = (value << 8) | field[i];
        }
        return (long long)value;
    }
    size_t i = 0;
    while (i < size && field[i] == ' ')
        i++;
    unsigned long long value = 0;
    size_t digits = 0;
    for (; i < size && field[i] >= '0' && field[i] <= '7'; i++, digits++) {
        if (value >> 60)
            return -1;
        value = value * 8 + (unsigned)(field[i] - '0');
    }
    for (; i < size; i++)
        if (field[i] != ' ' && field[i] != '\0')
            return -1;
    return digits > 0 ? (long long)value : -1;
}

static bool tar_block_is_zero(const unsigned char *block)
{
    for (size_t i = 0; i < TAR_BLOCK; i++)
        if (block[i] != 0)
            return false;
    return true;
}

static bool tar_checksum_ok(const unsigned char *block)
{
    long long stored = tar_number(block + 148, 8);
    unsigned long sum = 0;
    for (size_t i = 0; i < TAR_BLOCK; i++)
        sum += i >= 148 && i < 156 ? ' ' : block[i];
    return stored >= 0 && (unsigned long)stored == sum;
}

/* The length of a NUL-padded field. */
static size_t field_len(const unsigned char *field, size_t size)
{
    const unsigned char *nul = memchr(field, '\0', size);
    return nul != NULL ? (size_t)(nul - field) : size;
}

/* Reads a pax extended header's "path" and "size" records. */
static int pax_records(const unsigned char *text, size_t len, unsigned char **path,
                       size_t *path_len, long long *size, uint64_t header, struct err *err)
{
    size_t at = 0;
    while (at < len) {
        size_t record = 0, digits = 0;
        while (at + digits < len && text[at + digits] >= '0' && text[at + digits] <= '9' &&
               digits < 12)
            record = record * 10 + (size_t)(text[at + digits++] - '0');
        if (digits == 0 || at + digits >= len || text[at + digits] != ' ' || record <= digits + 1 ||
            record > len - at || text[at + record - 1] != '\n')
            return corrupt(err, header, "a pax extended header record that does not parse");
        const unsigned char *key = text + at + digits + 1;
        const unsigned char *end = text + at + record - 1;
        const unsigned char *equals = memchr(key, '=', (size_t)(end - key));
        if (equals == NULL)
            return corrupt(err, header, "a pax extended header record without '='");
        size_t key_len = (size_t)(equals - key);
        const unsigned char *value = equals + 1;
        size_t value_len = (size_t)(end - value);
        if (key_len == 4 && memcmp(key, "path", 4) == 0) {
            free(*path);
            *path = malloc(value_len + 1);
            if (*path == NULL)
                return err_nomem(err);
            memcpy(*path, value, value_len);
            (*path)[value_len] = '\0';
            *path_len = value_len;
        } else if (key_len == 4 && memcmp(key, "size", 4) == 0) {
            long long parsed = 0;
            for (size_t i = 0; i < value_len; i++) {
                if (value[i] < '0' || value[i] > '9' || parsed > (1LL << 56))
                    return corrupt(err, header, "a pax size that is not a number");
                parsed = parsed * 10 + (value[i] - '0');
            }
            if (value_len == 0)
                return corrupt(err, header, "a pax size that is not a number");
            *size = parsed;
        }
        at += record;
    }
    return 0;
}

static int open_tar(struct archive *archive, size_t max_entries, struct err *err)
{
    const unsigned char *data = archive->data;
    size_t len = archive->data_len, capacity = 0;
    unsigned char *long_name = NULL; /* from a GNU 'L' or a pax 'x' header, for the next entry */
    size_t long_name_len = 0;
    long long pax_size = -1;
    int rc = -1;
    uint64_t at = 0;
    for (;;) {
        if (at == len)
            break; /* no end-of-archive blocks: tolerated, as GNU tar does */
        if (!inside(at, TAR_BLOCK, len)) {
            corrupt(err, at, "a tar header cut short");
            goto out;
        }
        const unsigned char *h = data + at;
        if (tar_block_is_zero(h))
            break; /* the end-of-archive marker */
        if (!tar_checksum_ok(h)) {
            corrupt(err, at, "a tar header whose checksum does not match");
            goto out;
        }
        long long size = tar_number(h + 124, 12);
        if (size < 0) {
            corrupt(err, at, "a tar header whose size is not a number");
            goto out;
        }
        char type = (char)h[156];
        if ((type == '0' || type == '\0' || type == '7') && pax_size >= 0)
            size = pax_size;
        uint64_t data_start = at + TAR_BLOCK;
        uint64_t padded = ((uint64_t)size + TAR_BLOCK - 1) / TAR_BLOCK * TAR_BLOCK;
        if (!inside(data_start, (uint64_t)size, len)) {
            corrupt(err, at, "a tar entry runs past the end of the archive");
            goto out;
        }
        uint64_t next = data_start + padded > len ? len : data_start + padded;
        if (type == 'L' || type == 'x') {
            /* Metadata for the entry that follows, not an entry. */
            if ((uint64_t)size > TAR_MAX_META) {
                corrupt(err, at, "a long name or pax header past 64 KiB");
                goto out;
            }
            if (type == 'L') {
                free(long_name);
                long_name_len = field_len(data + data_start, (size_t)size);
                long_name = malloc(long_name_len + 1);
                if (long_name == NULL) {
                    err_nomem(err);
                    goto out;
                }
                memcpy(long_name, data + data_start, long_name_len);
                long_name[long_name_len] = '\0';
            } else if (pax_records(data + data_start, (size_t)size, &long_name, &long_name_len,
                                   &pax_size, at, err) != 0) {
                goto out;
            }
            at = next;
            continue;
        }
        if (type == 'g' || type == 'K') { /* pax globals, GNU long link names: not needed */
            at = next;
            continue;
        }
        if (archive->count >= max_entries) {
            too_many(err, max_entries);
            goto out;
        }
        struct archive_entry *entry;
        if (long_name != NULL) {
            entry = add_entry(archive, &capacity, long_name, long_name_len, err);
        } else {
            /* ustar: prefix "/" name. */
            char joined[256 + 1 + 100];
            size_t name_len = field_len(h, 100), prefix_len = 0;
            if (memcmp(h + 257, "ustar", 5) == 0 && h[345] != '\0')
                prefix_len = field_len(h + 345, 155);
            size_t used = 0;
            if (prefix_len > 0) {
                memcpy(joined, h + 345, prefix_len);
                joined[prefix_len] = '/';
                used = prefix_len + 1;
            }
            memcpy(joined + used, h, name_len);
            used += name_len;
            entry = add_entry(archive, &capacity, joined, used, err);
        }
        if (entry == NULL)
            goto out;
        free(long_name);
        long_name = NULL;
        pax_size = -1;
        entry->type = type == '0' || type == '\0' || type == '7' ? ARCHIVE_FILE
                      : type == '5'                              ? ARCHIVE_FOLDER
                                                                 : ARCHIVE_OTHER;
        if (entry->type == ARCHIVE_FILE && entry->name_len > 0 &&
            entry->name[entry->name_len - 1] == '/')
            entry->type = ARCHIVE_FOLDER; /* old tars mark folders by the slash */
        entry->size = entry->type == ARCHIVE_FILE ? (uint64_t)size : 0;
        entry->stored_size = entry->size;
        entry->data_offset = data_start;
        entry->header_offset = at;
        at = next;
    }
    rc = 0;
out:
    free(long_name);
    return rc;
}

/* A tar's first block: all zero (an empty tar) or a header with a valid checksum. */
static bool looks_like_tar(const unsigned char *data, size_t len)
{
    return len >= TAR_BLOCK && (tar_block_is_zero(data) || tar_checksum_ok(data));
}

/* Inflates a gzip stream (members one after the other) within `max` bytes. */
static int gunzip(const unsigned char *body, size_t len, size_t max, unsigned char **out,
                  size_t *out_len, struct err *err)
{
    z_stream z;
    memset(&z, 0, sizeof z);
    if (inflateInit2(&z, 15 + 32) != Z_OK)
        return err_nomem(err);
    size_t capacity = len * 4 < max ? (len * 4 > 4096 ? len * 4 : 4096) : max;
    unsigned char *buffer = malloc(capacity + 1);
    size_t used = 0;
    int rc = -1, status = Z_OK;
    if (buffer == NULL) {
        err_nomem(err);
        goto out;
    }
    z.next_in = (unsigned char *)body;
    size_t in_left = len;
    for (;;) {
        if (used == capacity) {
            if (capacity >= max) {
                err_set(err, ERR_TOO_LARGE, "inflated-too-large",
                        "the gzip-compressed tar inflates past %zu bytes (max_inflated_bytes)",
                        max);
                err_add_extra(err, "limit_bytes", json_integer((json_int_t)max));
                goto out;
            }
            size_t bigger = capacity * 2 < max ? capacity * 2 : max;
            unsigned char *grown = realloc(buffer, bigger + 1);
            if (grown == NULL) {
                err_nomem(err);
                goto out;
            }
            buffer = grown;
            capacity = bigger;
        }
        unsigned chunk_in = in_left > (1u << 30) ? (1u << 30) : (unsigned)in_left;
        size_t room = capacity - used;
        unsigned chunk_out = room > (1u << 30) ? (1u << 30) : (unsigned)room;
        z.avail_in = chunk_in;
        z.next_out = buffer + used;
        z.avail_out = chunk_out;
        status = inflate(&z, Z_NO_FLUSH);
        in_left -= chunk_in - z.avail_in;
        used += chunk_out - z.avail_out;
        if (status == Z_STREAM_END) {
            /* Another member may follow, as gzip -d reads them. */
            if (in_left >= 2 && z.next_in[0] == 0x1f && z.next_in[1] == 0x8b) {
                inflateReset(&z);
                continue;
            }
            break;
        }
        if (status == Z_BUF_ERROR && in_left == 0) {
            err_set(err, ERR_INVALID, "corrupt-archive", "the gzip stream ends early");
            err_set_offset(err, (long long)len);
            goto out;
        }
        if (status != Z_OK && status != Z_BUF_ERROR) {
            err_set(err, ERR_INVALID, "corrupt-archive", "the gzip stream is damaged (%s)",
                    z.msg != NULL ? z.msg : "inflate failed");
            err_set_offset(err, (long long)(len - in_left));
            goto out;
        }
    }
    buffer[used] = '\0';
    *out = buffer;
    *out_len = used;
    buffer = NULL;
    rc = 0;
out:
    inflateEnd(&z);
    free(buffer);
    return rc;
}

int archive_open(const unsigned char *body, size_t len, size_t max_entries, size_t max_inflated,
                 struct archive **out, struct err *err)
{
    struct archive *archive = calloc(1, sizeof *archive);
    if (archive == NULL)
        return err_nomem(err);
    archive->data = body;
    archive->data_len = len;
    int rc;
    if (len >= 4 && body[0] == 'P' && body[1] == 'K' &&
        ((body[2] == 3 && body[3] == 4) || (body[2] == 5 && body[3] == 6))) {
        archive->format = ARCHIVE_ZIP;
        rc = open_zip(archive, max_entries, err);
    } else if (len >= 2 && body[0] == 0x1f && body[1] == 0x8b) {
        archive->format = ARCHIVE_TAR_GZIP;
        rc = gunzip(body, len, max_inflated, &archive->inflated, &archive->data_len, err);
        archive->data = archive->inflated;
        if (rc == 0 && !looks_like_tar(archive->data, archive->data_len))
            rc = err_set(err, ERR_INVALID, "not-an-archive",
                         "the body is gzip, but what it inflates to is not a tar");
        if (rc == 0)
            rc = open_tar(archive, max_entries, err);
    } else if (looks_like_tar(body, len)) {
        archive->format = ARCHIVE_TAR;
        rc = open_tar(archive, max_entries, err);
    } else {
        rc = err_set(err, ERR_INVALID, "not-an-archive",
                     "the body is neither a zip, a tar nor a gzip-compressed tar (recognised "
                     "by their first bytes)");
    }
    if (rc != 0) {
        archive_free(archive);
        return -1;
    }
    *out = archive;
    return 0;
}

int archive_extract(const struct archive *archive, size_t index, unsigned char **out,
                    size_t *out_len, struct err *err)
{
    const struct archive_entry *entry = &archive->entries[index];
    if (entry->encrypted)
        return err_set(err, ERR_INVALID, "encrypted-entry", "the entry is encrypted");
    if (entry->method != 0 && entry->method != 8)
        return err_set(err, ERR_INVALID, "unsupported-compression",
                       "the entry is compressed with zip method %u; only stored (0) and "
                       "deflated (8) are read",
                       entry->method);
    if (entry->size > (uint64_t)SIZE_MAX - 1)
        return err_nomem(err);
    unsigned char *buffer = malloc((size_t)entry->size + 1);
    if (buffer == NULL)
        return err_nomem(err);
    const unsigned char *in = archive->data + entry->data_offset;
    int rc = -1;
    if (entry->method == 0) {
        if (entry->stored_size != entry->size) {
            err_set(err, ERR_INVALID, "corrupt-entry",
                    "a stored entry whose sizes differ (%llu stored, %llu declared)",
                    (unsigned long long)entry->stored_size, (unsigned long long)entry->size);
            goto out;
        }
        memcpy(buffer, in, (size_t)entry->size);
    } else {
        /* Raw deflate, into exactly the declared size: one byte more, or a
         * stream that ends early, is a damaged (or lying) entry. */
        z_stream z;
        memset(&z, 0, sizeof z);
        if (inflateInit2(&z, -15) != Z_OK) {
            err_nomem(err);
            goto out;
        }
        uint64_t in_left = entry->stored_size, produced = 0;
        int status = Z_OK;
        z.next_in = (unsigned char *)in;
        unsigned char spare;
        while (status == Z_OK) {
            unsigned chunk_in = in_left > (1u << 30) ? (1u << 30) : (unsigned)in_left;
            uint64_t room = entry->size - produced;
            unsigned chunk_out = room > (1u << 30) ? (1u << 30) : (unsigned)room;
            z.avail_in = chunk_in;
            z.next_out = chunk_out > 0 ? buffer + produced : &spare;
            z.avail_out = chunk_out > 0 ? chunk_out : 1;
            unsigned out_before = z.avail_out;
            status = inflate(&z, Z_NO_FLUSH);
            in_left -= chunk_in - z.avail_in;
            if (chunk_out == 0 && z.avail_out == 0) {
                status = Z_DATA_ERROR; /* a byte past the declared size */
                break;
            }
            produced += chunk_out > 0 ? out_before - z.avail_out : 0;
            if (status == Z_BUF_ERROR && in_left > 0 && z.avail_out > 0)
                status = Z_OK;
            if (status == Z_BUF_ERROR && in_left == 0)
                break;
        }
        inflateEnd(&z);
        if (status != Z_STREAM_END || produced != entry->size) {
            err_set(err, ERR_INVALID, "corrupt-entry",
                    "the entry does not inflate to its declared %llu bytes",
                    (unsigned long long)entry->size);
            goto out;
        }
    }
    if (archive->format == ARCHIVE_ZIP) {
        uLong crc = crc32(0L, Z_NULL, 0);
        size_t done = 0;
        while (done < (size_t)entry->size) {
            size_t chunk =
                (size_t)entry->size - done > (1u << 30) ? (1u << 30) : (size_t)entry->size - done;
            crc = crc32(crc, buffer + done, (uInt)chunk);
            done += chunk;
        }
        if ((uint32_t)crc != entry->crc32) {
            err_set(err, ERR_INVALID, "corrupt-entry",
                    "the entry's CRC-32 is %08x, the archive says %08x", (unsigned)crc,
                    (unsigned)entry->crc32);
            goto out;
        }
    }
    buffer[entry->size] = '\0';
    *out = buffer;
    *out_len = (size_t)entry->size;
    buffer = NULL;
    rc = 0;
out:
    free(buffer);
    return rc;
}
