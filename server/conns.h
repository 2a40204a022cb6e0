/*
 * conns: every open connection's deadline, and the thread that enforces it.
 *
 * libmicrohttpd 0.9.75 times a connection out only when it stays idle (no
 * byte for --request-timeout seconds), so a client that sends one header
 * byte a second keeps its connection forever, and enough of them keep
 * everyone else out. Here each connection has a deadline for the phase it
 * is in:
 *
 *   waiting  the request line and headers must be in within header_seconds
 *            of the connection's accept or of its previous answer
 *            (overflow_seconds for a connection beyond max_connections);
 *   body     once the headers are in, the body must average min_body_rate
 *            bytes/s beyond a first header_seconds;
 *   busy     dsond is answering: no deadline here (a client that stops
 *            reading its answer meets libmicrohttpd's idle timeout).
 *
 * A sweeper thread looks ten times a second. A connection past its
 * deadline is cut: the owner's callback writes an answer straight to the
 * socket (libmicrohttpd can only answer from inside the request handler,
 * which is exactly what a slow client never reaches), the socket is shut
 * for writing, and a second later for reading too, so that
 * libmicrohttpd's next read sees the end and closes the connection itself.
 * The descriptor is never closed here: it is libmicrohttpd's, which says
 * so (conns_close) before closing it, under the lock the sweeper holds
 * while it writes, so the sweeper never touches a reused descriptor.
 *
 * Whoever answers through libmicrohttpd asks first (conn_begin, conn_body,
 * conn_body_done): once a connection is cut they are told so, and drop it,
 * so the sweeper and the handler never both answer. What the sweeper
 * cannot see coming is libmicrohttpd answering a malformed request by
 * itself: one that falls in the same tenth of a second as the deadline may
 * follow the 408 on the wire, on a connection that is closing anyway.
 * Thread-safe.
 */
#ifndef DSOND_CONNS_H
#define DSOND_CONNS_H

#include <stdbool.h>
#include <stddef.h>

#include "err.h"

struct conns;
struct conn;

/* What the cut callback is told. Strings are borrowed for the call. */
struct conn_cut {
    int fd;                 /* the socket: write the answer, nothing else */
    const char *code;       /* "header-timeout" or "body-timeout" */
    bool overflow;          /* the connection is beyond max_connections */
    const char *route;      /* the route template, or NULL before the headers */
    const char *method;     /* the request's method, or "" before the headers */
    const char *request_id; /* the request's id, or "" before the headers */
    double seconds;         /* since the phase began */
    size_t bytes_in;        /* body bytes received */
};

struct conns_options {
    unsigned header_seconds;   /* the waiting deadline, and the body's grace */
    unsigned overflow_seconds; /* the waiting deadline of overflow connections */
    size_t min_body_rate;      /* bytes per second, at least 1 */
    unsigned max_connections;  /* connections beyond it are overflow */
    /* Called by the sweeper, with the lock held, for every connection it
     * cuts; must not block (the socket is non-blocking) nor call conns_*. */
    void (*cut)(void *context, const struct conn_cut *cut);
    void *context;
};

/* Starts the sweeper. *out is new (conns_stop). Errors: ERR_INTERNAL
 * "internal" (no thread), out of memory. */
int conns_start(const struct conns_options *options, struct conns **out, struct err *err);

/* Stops and joins the sweeper and frees `conns`; every connection must be
 * closed by then (after MHD_stop_daemon). Accepts NULL. */
void conns_stop(struct conns *conns);

/* A connection was accepted on `fd` (borrowed). New, or NULL when out of
 * memory. It is overflow when more than max_connections are open with it. */
struct conn *conns_open(struct conns *conns, int fd);

/* The connection is going away (its descriptor is about to be closed). */
void conns_close(struct conns *conns, struct conn *conn);

/* Connections opened less than `seconds` ago whose first request has not
 * begun: a client's request is on its way on each (a graceful stop waits
 * for them to arrive). */
long conns_fresh(struct conns *conns, double seconds);

/* Whether `conn` was opened beyond max_connections (fixed at open). */
bool conn_is_overflow(const struct conn *conn);

/* The request's headers are in and dsond starts on it: true, or false when
 * the sweeper already cut the connection (drop it: return MHD_NO). */
bool conn_begin(struct conns *conns, struct conn *conn);

/* After conn_begin, when the request has a body to read: its deadline
 * starts now. `route`, `method` and `request_id` are copied (for the cut
 * callback). */
void conn_expect_body(struct conns *conns, struct conn *conn, const char *route, const char *method,
                      const char *request_id);

/* `bytes` more of the body arrived: true, or false when cut. */
bool conn_body(struct conns *conns, struct conn *conn, size_t bytes);

/* The whole body is in and dsond answers: true, or false when cut. */
bool conn_body_done(struct conns *conns, struct conn *conn);

/* dsond answers the connection itself, outside libmicrohttpd (a head
 * refused before libmicrohttpd parses it): true, and the sweeper treats it
 * as cut from now on; false when the sweeper cut it already (it answered). */
bool conn_refuse(struct conns *conns, struct conn *conn);

/* The request is over (answered, refused or aborted): the connection waits
 * for its next request from now. Returns true when the sweeper had cut it
 * (it answered and accounted for the request itself). */
bool conn_end(struct conns *conns, struct conn *conn);

#endif
