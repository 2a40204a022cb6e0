/*
 * http: the libmicrohttpd daemon, request lifecycle and route table.
 *
 * A graceful stop is three calls: http_drain_begin (readiness turns 503),
 * http_quiesce (no new connections), then, once http_pending is 0 or the
 * caller stops waiting, http_stop; a caller that stops waiting first calls
 * http_cut, and waits a moment more for the answers it brings.
 */
#ifndef DSOND_HTTP_H
#define DSOND_HTTP_H

#include <stdbool.h>

#include "config.h"
#include "err.h"

struct http_server;

/*
 * Opens the cache, binds, and starts serving with `config` (borrowed; must
 * outlive the server). *out is new (http_stop). *bound_port is the port
 * actually bound (useful with port 0). Errors, where nothing is left
 * running: ERR_INVALID "invalid-listen" (the host does not resolve),
 * "insecure-listen" (a non-loopback address without a token or
 * allow_anonymous_writes), "invalid-content-root"; the cache's
 * ("cache-open", ...); ERR_INTERNAL "listen-failed".
 */
int http_start(const struct config *config, struct http_server **out, unsigned *bound_port,
               struct err *err);

/*
 * Stops at once: cancels a running scan and joins it, closes every
 * connection (handlers that are running finish first, so a transaction in
 * progress commits or rolls back whole), closes the cache, frees `server`.
 * Accepts NULL.
 */
void http_stop(struct http_server *server);

/* From now on /readyz answers 503 "draining" and every answer carries
 * Connection: close. Connections are still accepted. Cannot fail. */
void http_drain_begin(struct http_server *server);

/*
 * Stops accepting connections (open ones go on being served) and tells a
 * running scan to stop after its current file; implies http_drain_begin.
 * Calling it again does nothing. Errors: ERR_INTERNAL "quiesce-failed".
 */
int http_quiesce(struct http_server *server, struct err *err);

/* Requests that have begun to arrive (request line read) and not yet ended. */
long http_in_flight(struct http_server *server);

/* What a graceful stop waits for: the requests in flight, and the
 * connections accepted in the last second whose request has not begun to
 * arrive yet (their clients are sending it). */
long http_pending(struct http_server *server);

/*
 * The drain time is running out: from now on work in progress gives up
 * (stop.h: a write not yet committed rolls back, a query stops) and is
 * answered 503 draining, and so is every request that arrives, but
 * GET /healthz. Implies http_drain_begin. Cannot fail; never undone.
 */
void http_cut(struct http_server *server);

#endif
