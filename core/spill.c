/*
 * spill: an append-only temporary file of records, written through one
 * buffer and read back with pread (see spill.h).
 */
#define _GNU_SOURCE
#include "spill.h"

#include <errno.h>
#include <fcntl.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

/* Appends are gathered into writes of this size: a node's record is a few
 * kilobytes, and one write per record would be 20,000 system calls. */
#define SPILL_BUFFER_BYTES (256 * 1024)

struct spill {
    int fd;            /* -1 until the first append */
    bool broken;       /* making or writing the file failed: no more appends */
    long long written; /* bytes in the file */
    size_t pending;    /* bytes in buffer, which follow `written` */
    unsigned char *buffer;
};

struct spill *spill_new(void)
{
    struct spill *spill = calloc(1, sizeof *spill);
    if (spill != NULL)
        spill->fd = -1;
    return spill;
}

static int failed(struct spill *spill, struct err *err, const char *doing)
{
    spill->broken = true;
    return err_set(err, ERR_INTERNAL, "spill-failed", "cannot %s the ingest's temporary file: %s",
                   doing, strerror(errno));
}

static int open_file(struct spill *spill, struct err *err)
{
    const char *dir = getenv("TMPDIR");
    if (dir == NULL || dir[0] == '\0')
        dir = "/tmp";
    char path[4200];
    if ((size_t)snprintf(path, sizeof path, "%s/dsond-spill-XXXXXX", dir) >= sizeof path) {
        errno = ENAMETOOLONG;
        return failed(spill, err, "make");
    }
    spill->buffer = malloc(SPILL_BUFFER_BYTES);
    if (spill->buffer == NULL)
        return err_nomem(err);
    spill->fd = mkostemp(path, O_CLOEXEC);
    if (spill->fd < 0)
        return failed(spill, err, "make");
    /* Nobody opens it by name: it goes with the descriptor. */
    unlink(path);
    return 0;
}

static int flush(struct spill *spill, struct err *err)
{
    size_t done = 0;
    while (done < spill->pending) {
        ssize_t n = write(spill->fd, spill->buffer + done, spill->pending - done);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0)
            return failed(spill, err, "write");
        done += (size_t)n;
    }
    spill->written += (long long)spill->pending;
    spill->pending = 0;
    return 0;
}

int spill_append(struct spill *spill, const void *data, size_t len, long long *at, struct err *err)
{
    if (spill->broken)
        return err_set(err, ERR_INTERNAL, "spill-failed",
                       "the ingest's temporary file failed before");
    if (spill->fd < 0 && open_file(spill, err) != 0)
        return -1;
    *at = spill->written + (long long)spill->pending;
    const unsigned char *from = data;
    while (len > 0) {
        if (spill->pending == SPILL_BUFFER_BYTES && flush(spill, err) != 0)
            return -1;
        size_t room = SPILL_BUFFER_BYTES - spill->pending;
        size_t take = len < room ? len : room;
        memcpy(spill->buffer + spill->pending, from, take);
        spill->pending += take;
        from += take;
        len -= take;
    }
    return 0;
}

int spill_read(struct spill *spill, long long at, void *out, size_t len, struct err *err)
{
    unsigned char *to = out;
    long long end = at + (long long)len;
    if (at < 0 || end > spill->written + (long long)spill->pending)
        return err_set(err, ERR_INTERNAL, "spill-failed",
                       "a record past the end of the ingest's temporary file");
    /* What is in the file, then what is still in the buffer. */
    while (at < spill->written && at < end) {
        size_t want = (size_t)((end < spill->written ? end : spill->written) - at);
        ssize_t n = pread(spill->fd, to, want, (off_t)at);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0)
            return err_set(err, ERR_INTERNAL, "spill-failed",
                           "cannot read the ingest's temporary file: %s",
                           n < 0 ? strerror(errno) : "it is shorter than written");
        to += n;
        at += n;
    }
    if (at < end)
        memcpy(to, spill->buffer + (at - spill->written), (size_t)(end - at));
    return 0;
}

void spill_free(struct spill *spill)
{
    if (spill == NULL)
        return;
    if (spill->fd >= 0)
        close(spill->fd);
    free(spill->buffer);
    free(spill);
}
