/*
 * raw_http: HTTP over a plain socket to 127.0.0.1, for what libcurl will
 * not send (bad framing, heads past a bound, bytes that are no request):
 * building a request byte for byte, connecting, sending, reading what
 * comes back, and reading a header out of an answer's head. It needs
 * neither libcurl nor the test harness, so that the HTTP fuzzer (a
 * libFuzzer target) shares it with the black-box tests.
 */
#ifndef DSOND_RAW_HTTP_H
#define DSOND_RAW_HTTP_H

#include <stdbool.h>
#include <stddef.h>

/* A TCP connection to 127.0.0.1:port, from `source` (an address of the
 * loopback network) when not NULL. Returns the socket or -1. */
int raw_connect(int port, const char *source);

/* Sends all of `data`; false when the server closed (or reset) first. */
bool raw_send_all(int fd, const void *data, size_t len);

/* The value of header `name` (case-insensitive, the first) in the head
 * `head` (head_len bytes, lines ending in CRLF or LF), trimmed, into `out`
 * (`size` bytes, cut to fit); "" when the head has none. */
void raw_head_value(const char *head, size_t head_len, const char *name, char *out, size_t size);

/*
 * "METHOD TARGET HTTP/1.1", "Host: localhost", the header blocks of
 * `headers` in order (NULL-terminated, may be NULL; each block one or more
 * lines ending in CRLF), "Content-Length: BODY_LEN" when `content_length`,
 * the blank line, then the `body_len` bytes of `body` (may be NULL when 0).
 * `target` is `target_len` bytes (NULs allowed). A new buffer (free), or
 * NULL when out of memory; *len gets its length.
 */
char *raw_request(const char *method, const char *target, size_t target_len,
                  const char *const *headers, const void *body, size_t body_len,
                  bool content_length, size_t *len);

/* What came back on one connection. */
struct raw_exchange {
    char *text;  /* every byte received, NUL-terminated (new; free); NULL: no connection */
    size_t len;  /* bytes in text */
    bool closed; /* the server closed the connection (end or reset) */
};

enum {
    RAW_SHUT_WRITE = 1, /* shut the connection for writing once the request is sent */
    RAW_ONE_ANSWER = 2, /* stop reading once one answer's head and Content-Length body are
                         * in, then wait 200 ms at most for the server to close */
};

/*
 * Sends the `len` bytes of `request` on a new connection to 127.0.0.1:port
 * and reads for at most `seconds`, until the server closes (or, with
 * RAW_ONE_ANSWER, one answer is in). A server that stops reading (an early
 * refusal) may cut the sending short; what it answered is read all the
 * same. Returns 0, or -1 when it cannot connect or is out of memory (out
 * then holds what was read, text NULL when nothing).
 */
int raw_exchange(int port, const void *request, size_t len, double seconds, unsigned flags,
                 struct raw_exchange *out);

/* The reading half of raw_exchange, on a connection the caller made and
 * keeps (it is not closed): for at most `seconds`, until the server closes
 * or, with RAW_ONE_ANSWER, one answer is in. Returns 0, or -1 when out of
 * memory (out then holds what was read, text NULL when nothing). */
int raw_read(int fd, double seconds, unsigned flags, struct raw_exchange *out);

#endif
