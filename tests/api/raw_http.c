/*
 * raw_http: requests written and answers read over a plain socket.
 */
#include "raw_http.h"

#include <arpa/inet.h>
#include <errno.h>
#include <netinet/in.h>
#include <poll.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

int raw_connect(int port, const char *source)
{
    int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0)
        return -1;
    if (source != NULL) {
        struct sockaddr_in from = {.sin_family = AF_INET};
        inet_pton(AF_INET, source, &from.sin_addr);
        if (bind(fd, (struct sockaddr *)&from, sizeof from) != 0) {
            close(fd);
            return -1;
        }
    }
    struct sockaddr_in to = {.sin_family = AF_INET, .sin_port = htons((uint16_t)port)};
    inet_pton(AF_INET, "127.0.0.1", &to.sin_addr);
    if (connect(fd, (struct sockaddr *)&to, sizeof to) != 0) {
        close(fd);
        return -1;
    }
    return fd;
}

bool raw_send_all(int fd, const void *data, size_t len)
{
    const char *p = data;
    while (len > 0) {
        ssize_t n = send(fd, p, len, MSG_NOSIGNAL);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0)
            return false;
        p += n;
        len -= (size_t)n;
    }
    return true;
}

void raw_head_value(const char *head, size_t head_len, const char *name, char *out, size_t size)
{
    size_t name_len = strlen(name);
    out[0] = '\0';
    for (const char *line = head; line < head + head_len;) {
        const char *end = memchr(line, '\n', (size_t)(head + head_len - line));
        if (end == NULL)
            end = head + head_len;
        if ((size_t)(end - line) > name_len && strncasecmp(line, name, name_len) == 0 &&
            line[name_len] == ':') {
            const char *v = line + name_len + 1;
            while (v < end && (*v == ' ' || *v == '\t'))
                v++;
            size_t n = (size_t)(end - v);
            while (n > 0 && (v[n - 1] == '\r' || v[n - 1] == ' '))
                n--;
            if (n >= size)
                n = size - 1;
            memcpy(out, v, n);
            out[n] = '\0';
            return;
        }
        line = end + 1;
    }
}

char *raw_request(const char *method, const char *target, size_t target_len,
                  const char *const *headers, const void *body, size_t body_len,
                  bool content_length, size_t *len)
{
    size_t cap = strlen(method) + target_len + body_len + 96;
    for (size_t i = 0; headers != NULL && headers[i] != NULL; i++)
        cap += strlen(headers[i]);
    char *text = malloc(cap), *p = text;
    if (text == NULL)
        return NULL;
    p += sprintf(p, "%s ", method);
    memcpy(p, target, target_len);
    p += target_len;
    p += sprintf(p, " HTTP/1.1\r\nHost: localhost\r\n");
    for (size_t i = 0; headers != NULL && headers[i] != NULL; i++) {
        size_t n = strlen(headers[i]);
        memcpy(p, headers[i], n);
        p += n;
    }
    if (content_length)
        p += sprintf(p, "Content-Length: %zu\r\n", body_len);
    p += sprintf(p, "\r\n");
    if (body_len > 0)
        memcpy(p, body, body_len);
    p += body_len;
    *len = (size_t)(p - text);
    return text;
}

static double now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec / 1e9;
}

int raw_read(int fd, double seconds, unsigned flags, struct raw_exchange *out)
{
    memset(out, 0, sizeof *out);
    size_t cap = 1 << 16;
    out->text = malloc(cap);
    if (out->text == NULL)
        return -1;
    out->text[0] = '\0';
    double deadline = now_seconds() + seconds;
    size_t want = SIZE_MAX; /* with RAW_ONE_ANSWER: bytes in all, once the head is in */
    int rc = 0;
    while (out->len < want) {
        double left = deadline - now_seconds();
        if (left <= 0)
            break;
        struct pollfd p = {.fd = fd, .events = POLLIN};
        int ready = poll(&p, 1, (int)(left * 1000) + 1);
        if (ready < 0 && errno == EINTR)
            continue;
        if (ready <= 0)
            break;
        if (out->len + 4096 + 1 > cap) {
            char *bigger = realloc(out->text, cap * 2);
            if (bigger == NULL) {
                rc = -1;
                break;
            }
            out->text = bigger;
            cap *= 2;
        }
        ssize_t n = recv(fd, out->text + out->len, cap - out->len - 1, 0);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0) {
            out->closed = true;
            break;
        }
        out->len += (size_t)n;
        out->text[out->len] = '\0';
        const char *end = strstr(out->text, "\r\n\r\n");
        if ((flags & RAW_ONE_ANSWER) && end != NULL && want == SIZE_MAX) {
            char length[32];
            raw_head_value(out->text, (size_t)(end - out->text), "Content-Length", length,
                           sizeof length);
            if (length[0] != '\0')
                want = (size_t)(end + 4 - out->text) + (size_t)strtoull(length, NULL, 10);
        }
    }
    /* Whether the server closes after the answer (a refusal of framing). */
    if ((flags & RAW_ONE_ANSWER) && !out->closed) {
        struct pollfd p = {.fd = fd, .events = POLLIN};
        char byte;
        if (poll(&p, 1, 200) == 1 && recv(fd, &byte, 1, MSG_PEEK) <= 0)
            out->closed = true;
    }
    return rc;
}

int raw_exchange(int port, const void *request, size_t len, double seconds, unsigned flags,
                 struct raw_exchange *out)
{
    memset(out, 0, sizeof *out);
    int fd = raw_connect(port, NULL);
    if (fd < 0)
        return -1;
    /* A refusal may stop reading: what was answered is read all the same. */
    (void)raw_send_all(fd, request, len);
    if (flags & RAW_SHUT_WRITE)
        shutdown(fd, SHUT_WR);
    int rc = raw_read(fd, seconds, flags & RAW_ONE_ANSWER, out);
    close(fd);
    return rc;
}
