/*
 * fetch: one GET per connection (Connection: close), read with poll so
 * that a stop or a silent peer ends it within a quarter of a second past
 * its bounds.
 */
#include "fetch.h"

#include <assert.h>
#include <errno.h>
#include <fcntl.h>
#include <netdb.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "config.h"

/* A status line and headers, at most. */
#define FETCH_HEAD_MAX (64 * 1024)
#define FETCH_POLL_MS  250

static double now_seconds(void)
{
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)now.tv_sec + (double)now.tv_nsec / 1e9;
}

void fetch_answer_free(struct fetch_answer *answer)
{
    if (answer == NULL)
        return;
    free(answer->body);
    memset(answer, 0, sizeof *answer);
}

/* Where a body goes. */
struct sink {
    int fd;
    char *data;
    size_t len, capacity;
    unsigned long long bytes, max_bytes;
};

static int sink_put(struct sink *sink, const char *data, size_t len, struct err *err)
{
    if (sink->bytes + len > sink->max_bytes)
        return err_set(err, ERR_TOO_LARGE, "fetch-too-large",
                       "the answer's body is past %llu bytes (--max-snapshot-bytes)",
                       sink->max_bytes);
    sink->bytes += len;
    if (sink->fd >= 0) {
        while (len > 0) {
            ssize_t wrote = write(sink->fd, data, len);
            if (wrote < 0 && errno == EINTR)
                continue;
            if (wrote <= 0)
                return err_set(err, ERR_INTERNAL, "fetch-failed", "cannot write the file: %s",
                               strerror(errno));
            data += wrote;
            len -= (size_t)wrote;
        }
        return 0;
    }
    if (sink->len + len + 1 > sink->capacity) {
        size_t capacity = sink->capacity == 0 ? 4096 : sink->capacity;
        while (capacity < sink->len + len + 1)
            capacity *= 2;
        char *bigger = realloc(sink->data, capacity);
        if (bigger == NULL)
            return err_nomem(err);
        sink->data = bigger;
        sink->capacity = capacity;
    }
    assert(sink->data != NULL); /* grown above to hold len more bytes and a NUL */
    memcpy(sink->data + sink->len, data, len);
    sink->len += len;
    sink->data[sink->len] = '\0';
    return 0;
}

/* A connected socket to host:port, or -1 with err. */
static int connect_to(const char *host, unsigned port, double deadline, struct err *err)
{
    char service[8];
    struct addrinfo hints = {0}, *result = NULL;
    (void)snprintf(service, sizeof service, "%u", port);
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_STREAM;
    hints.ai_flags = AI_NUMERICSERV;
    int rc = getaddrinfo(host, service, &hints, &result);
    if (rc != 0 || result == NULL) {
        err_set(err, ERR_UNAVAILABLE, "fetch-failed", "cannot resolve %s: %s", host,
                gai_strerror(rc));
        return -1;
    }
    int fd = -1;
    for (struct addrinfo *ai = result; ai != NULL && fd < 0; ai = ai->ai_next) {
        fd = socket(ai->ai_family, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
        if (fd < 0)
            continue;
        if (connect(fd, ai->ai_addr, ai->ai_addrlen) != 0 && errno != EINPROGRESS) {
            close(fd);
            fd = -1;
            continue;
        }
        struct pollfd p = {fd, POLLOUT, 0};
        int left = (int)((deadline - now_seconds()) * 1000);
        int error = 0;
        socklen_t error_len = sizeof error;
        if (poll(&p, 1, left > 0 ? left : 0) != 1 ||
            getsockopt(fd, SOL_SOCKET, SO_ERROR, &error, &error_len) != 0 || error != 0) {
            close(fd);
            fd = -1;
        }
    }
    freeaddrinfo(result);
    if (fd < 0)
        err_set(err, ERR_UNAVAILABLE, "fetch-failed", "cannot connect to %s:%u", host, port);
    return fd;
}

/* The value of header `name` in `head` (the lines after the status line), copied. */
static bool header_value(const char *head, const char *name, char *out, size_t size)
{
    size_t name_len = strlen(name);
    for (const char *line = strstr(head, "\r\n"); line != NULL; line = strstr(line + 2, "\r\n")) {
        const char *at = line + 2;
        if (strncasecmp(at, name, name_len) != 0 || at[name_len] != ':')
            continue;
        at += name_len + 1;
        while (*at == ' ' || *at == '\t')
            at++;
        size_t len = strcspn(at, "\r\n");
        while (len > 0 && (at[len - 1] == ' ' || at[len - 1] == '\t'))
            len--;
        (void)snprintf(out, size, "%.*s", (int)len, at);
        return true;
    }
    return false;
}

/* Chunked transfer coding, decoded as bytes arrive. */
struct chunks {
    enum { CHUNK_SIZE, CHUNK_DATA, CHUNK_DATA_END, CHUNK_TRAILER, CHUNK_DONE } state;
    unsigned long long left;
    char line[128];
    size_t line_len;
};

static int chunks_feed(struct chunks *c, const char *data, size_t len, struct sink *sink,
                       struct err *err)
{
    for (size_t i = 0; i < len && c->state != CHUNK_DONE;) {
        if (c->state == CHUNK_DATA) {
            size_t take = len - i < c->left ? len - i : (size_t)c->left;
            if (sink_put(sink, data + i, take, err) != 0)
                return -1;
            i += take;
            c->left -= take;
            if (c->left == 0)
                c->state = CHUNK_DATA_END;
            continue;
        }
        char ch = data[i++];
        if (c->line_len + 1 >= sizeof c->line)
            return err_set(err, ERR_UNAVAILABLE, "fetch-failed", "a chunk line is too long");
        c->line[c->line_len++] = ch;
        if (ch != '\n')
            continue;
        c->line[c->line_len] = '\0';
        c->line_len = 0;
        if (c->state == CHUNK_SIZE) {
            char *end = NULL;
            errno = 0;
            c->left = strtoull(c->line, &end, 16);
            if (errno != 0 || end == c->line)
                return err_set(err, ERR_UNAVAILABLE, "fetch-failed",
                               "a chunk size that is not hex");
            c->state = c->left == 0 ? CHUNK_TRAILER : CHUNK_DATA;
        } else if (c->state == CHUNK_DATA_END) {
            c->state = CHUNK_SIZE;
        } else if (c->state == CHUNK_TRAILER && (c->line[0] == '\r' || c->line[0] == '\n')) {
            c->state = CHUNK_DONE;
        }
    }
    return 0;
}

int fetch_get(const char *base_url, const char *target, int out_fd, unsigned long long max_bytes,
              double idle_seconds, bool (*cancelled)(void *), void *context,
              struct fetch_answer *out, struct err *err)
{
    char host[256];
    unsigned port = 0;
    char *head = NULL;
    struct sink sink = {.fd = out_fd, .max_bytes = max_bytes};
    struct chunks chunks = {0};
    int fd = -1, rc = -1;
    memset(out, 0, sizeof *out);
    if (config_parse_http_url(base_url, host, sizeof host, &port) != 0)
        return err_set(err, ERR_INVALID, "fetch-failed", "\"%s\" is not http://HOST:PORT",
                       base_url);
    double deadline = now_seconds() + idle_seconds;
    fd = connect_to(host, port, deadline, err);
    if (fd < 0)
        return -1;
    char request[1024];
    bool v6 = strchr(host, ':') != NULL;
    int request_len = snprintf(request, sizeof request,
                               "GET %s HTTP/1.1\r\nHost: %s%s%s:%u\r\nUser-Agent: dsond/%s\r\n"
                               "Accept: */*\r\nConnection: close\r\n\r\n",
                               target, v6 ? "[" : "", host, v6 ? "]" : "", port, DSOND_VERSION);
    if (request_len <= 0 || (size_t)request_len >= sizeof request ||
        send(fd, request, (size_t)request_len, MSG_NOSIGNAL) != request_len) {
        err_set(err, ERR_UNAVAILABLE, "fetch-failed", "cannot send the request to %s", base_url);
        goto out;
    }
    head = malloc(FETCH_HEAD_MAX + 1);
    if (head == NULL) {
        err_nomem(err);
        goto out;
    }
    size_t head_len = 0;
    bool in_body = false, is_chunked = false, has_length = false, ended = false;
    unsigned long long length = 0;
    char buffer[64 * 1024];
    while (!ended) {
        if (cancelled != NULL && cancelled(context)) {
            err_set(err, ERR_UNAVAILABLE, "fetch-cancelled", "the fetch was cancelled");
            goto out;
        }
        struct pollfd p = {fd, POLLIN, 0};
        int ready = poll(&p, 1, FETCH_POLL_MS);
        if (ready < 0 && errno != EINTR) {
            err_set(err, ERR_UNAVAILABLE, "fetch-failed", "poll: %s", strerror(errno));
            goto out;
        }
        if (ready <= 0) {
            if (now_seconds() > deadline) {
                err_set(err, ERR_UNAVAILABLE, "fetch-failed", "%s sent nothing for %.0f s",
                        base_url, idle_seconds);
                goto out;
            }
            continue;
        }
        ssize_t got = recv(fd, buffer, sizeof buffer, 0);
        if (got < 0 && (errno == EINTR || errno == EAGAIN))
            continue;
        if (got < 0) {
            err_set(err, ERR_UNAVAILABLE, "fetch-failed", "reading from %s: %s", base_url,
                    strerror(errno));
            goto out;
        }
        deadline = now_seconds() + idle_seconds;
        if (got == 0) {
            /* The end: complete only for a body that runs until the close. */
            if (!in_body || is_chunked || (has_length && sink.bytes != length)) {
                err_set(err, ERR_UNAVAILABLE, "fetch-failed",
                        "%s closed the connection before the answer was complete", base_url);
                goto out;
            }
            break;
        }
        const char *data = buffer;
        size_t len = (size_t)got;
        if (!in_body) {
            size_t take = len < FETCH_HEAD_MAX - head_len ? len : FETCH_HEAD_MAX - head_len;
            memcpy(head + head_len, data, take);
            head_len += take;
            head[head_len] = '\0';
            char *end = strstr(head, "\r\n\r\n");
            if (end == NULL) {
                if (head_len >= FETCH_HEAD_MAX) {
                    err_set(err, ERR_UNAVAILABLE, "fetch-failed", "headers past 64 KiB");
                    goto out;
                }
                continue;
            }
            size_t body_start = (size_t)(end - head) + 4;
            unsigned status = 0;
            if (sscanf(head, "HTTP/1.%*1[01] %3u", &status) != 1 || status < 100) {
                err_set(err, ERR_UNAVAILABLE, "fetch-failed", "%s did not answer HTTP/1.x",
                        base_url);
                goto out;
            }
            out->status = status;
            end[2] = '\0'; /* the header lines end here */
            char value[64];
            if (header_value(head, "Transfer-Encoding", value, sizeof value))
                is_chunked = strcasecmp(value, "chunked") == 0;
            if (!is_chunked && header_value(head, "Content-Length", value, sizeof value)) {
                has_length = true;
                length = strtoull(value, NULL, 10);
                if (length > max_bytes) {
                    err_set(err, ERR_TOO_LARGE, "fetch-too-large",
                            "the answer's body has %llu bytes, past %llu (--max-snapshot-bytes)",
                            length, max_bytes);
                    goto out;
                }
            }
            header_value(head, "X-Change-Seq", out->change_seq, sizeof out->change_seq);
            in_body = true;
            /* The terminator ends in this read (it was not in the earlier
             * ones): the body starts there, and runs to the read's end. */
            size_t offset_in_read = body_start - (head_len - take);
            data = buffer + offset_in_read;
            len -= offset_in_read;
        }
        if (is_chunked) {
            if (chunks_feed(&chunks, data, len, &sink, err) != 0)
                goto out;
            ended = chunks.state == CHUNK_DONE;
        } else {
            if (has_length && sink.bytes + len > length)
                len = (size_t)(length - sink.bytes);
            if (sink_put(&sink, data, len, err) != 0)
                goto out;
            ended = has_length && sink.bytes == length;
        }
    }
    if (out_fd < 0) {
        if (sink.data == NULL && sink_put(&sink, "", 0, err) != 0)
            goto out;
        out->body = sink.data;
        out->body_len = sink.len;
        sink.data = NULL;
    }
    out->bytes = sink.bytes;
    rc = 0;
out:
    if (fd >= 0)
        close(fd);
    free(head);
    free(sink.data);
    return rc;
}
