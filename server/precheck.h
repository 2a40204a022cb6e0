/*
 * precheck: every request head of every connection checked before
 * libmicrohttpd parses it, so that what libmicrohttpd 0.9.75 refuses by
 * itself, in HTML or by closing the connection, is refused as
 * problem+json instead: a version that is not HTTP/1.x (505), a head or a
 * target past its bound, however far past (431, 414), a header line
 * without a colon (400 invalid-header), a Content-Length that is not a
 * number or is past 2^64 (400 invalid-content-length, 413), a chunk size
 * that is not hex or is past 2^64 (400 invalid-transfer-encoding, 413).
 *
 * libmicrohttpd 0.9.75 has no hook before it parses a head (its URI-log
 * callback comes after the request line, the handler after the headers,
 * and neither can stop its own refusals), but it reads every connection
 * with recv(2) of the C library. dsond defines recv itself (the dynamic
 * linker binds libmicrohttpd's calls to the executable's definition), and
 * the bytes of each registered socket go through a framing tracker as they
 * are read: heads are checked as they arrive, bodies skipped by their
 * Content-Length or their chunks, so that each request of a keep-alive
 * connection is checked, not only the first, and nothing is read twice (no
 * MSG_PEEK, no copy, no thread). Other sockets are read untouched.
 *
 * A request refused: the bytes of complete requests before it are handed
 * over first, and once libmicrohttpd has answered them (precheck_answered)
 * or at once when there are none, the refusal callback writes the answer
 * straight to the socket and shuts its write side. The connection's reads
 * then drop what comes and find nothing, until the client closes or the
 * sweeper shuts the socket a second later (server/conns.h), and
 * libmicrohttpd closes it without an answer of its own.
 *
 * What the tracker cannot frame as libmicrohttpd would (two Content-Length
 * values, Transfer-Encoding other than chunked alone or with
 * Content-Length, a NUL, a header name that is not a token, a folded
 * line, a request line of other than three parts) it leaves alone for the
 * rest of the connection: dsond refuses each of those itself and closes the
 * connection after its answer, so nothing after it is read as a head.
 *
 * Process-wide (recv is): one server at a time.
 */
#ifndef DSOND_PRECHECK_H
#define DSOND_PRECHECK_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#include "err.h"

/* A refusal, as the callback is told it. Strings are borrowed for the call. */
struct precheck_refusal {
    int fd;             /* the socket: write the answer, nothing else */
    void *owner;        /* what precheck_open was given for it */
    int status;         /* 400, 413, 414, 431 or 505 */
    const char *code;   /* the problem code */
    const char *detail; /* what was wrong, for the problem's detail */
};

struct precheck_options {
    size_t max_head_bytes;   /* a request line and headers together */
    size_t max_target_bytes; /* a request target as sent */
    /* Called on the reading thread, inside libmicrohttpd's read; must not
     * block (the socket is non-blocking) nor call precheck_*. */
    void (*refuse)(void *context, const struct precheck_refusal *refusal);
    void *context;
};

/* Starts checking with `options` (copied). Errors: out of memory. */
int precheck_start(const struct precheck_options *options, struct err *err);

/* Stops checking: every socket is read untouched from now on. */
void precheck_stop(void);

/* Checks socket `fd` from its next read on, a connection whose first
 * request is to come; `owner` is handed to the refusal callback. Returns
 * 0, or -1 when out of memory or `fd` is past the descriptors it can hold
 * (the socket is then read unchecked). */
int precheck_open(int fd, void *owner);

/* libmicrohttpd has answered a request of socket `fd` (its completion
 * callback, on the connection's thread): a refusal waiting behind it is
 * written now, in order. */
void precheck_answered(int fd);

/* The socket is about to be closed. */
void precheck_close(int fd);

/* ---- the tracker itself, without sockets (tests) ---- */

enum precheck_verdict { PRECHECK_PASS, PRECHECK_REFUSE };

struct precheck_stream;

/* A tracker at the start of a connection. NULL when out of memory. */
struct precheck_stream *precheck_stream_new(const struct precheck_options *options);
void precheck_stream_free(struct precheck_stream *stream);

/*
 * Feeds `len` bytes read from the connection. PRECHECK_PASS: all of them
 * may go on. PRECHECK_REFUSE: *keep bytes may (the complete requests before
 * the refused one, 0 when it began in an earlier read), and *refusal says
 * why (its texts live as long as the stream; fd and owner unset).
 */
enum precheck_verdict precheck_stream_feed(struct precheck_stream *stream, const char *bytes,
                                           size_t len, size_t *keep,
                                           struct precheck_refusal *refusal);

/* Whether the tracker has stopped looking at this connection (see above). */
bool precheck_stream_opaque(const struct precheck_stream *stream);

#endif
