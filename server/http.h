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

#include <jansson.h>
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

/* Whether http_drain_begin was called. */
bool http_draining(struct http_server *server);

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

/*
 * Starts a scan of the content roots in the background; *status (new) is
 * its first report. Errors: ERR_CONFLICT "scan-running" while one runs,
 * ERR_CONFLICT "no-content-roots" when none is configured.
 */
int http_scan_start(struct http_server *server, json_t **status, struct err *err);

/* The latest scan report (new): state "idle" before the first scan. */
json_t *http_scan_status(struct http_server *server);

/* Whether the server was started --read-only (or --follow). */
bool http_read_only(struct http_server *server);

/* Whether http_stop began: long work (a snapshot copy) gives up. */
bool http_stopping(struct http_server *server);

/*
 * Slots of bounded waiting work: long polls of the change feed (at most
 * --max-change-waiters) and snapshot copies (--max-snapshots). take
 * returns false when all are in use; give returns one that was taken.
 */
bool http_change_waiter_take(struct http_server *server);
void http_change_waiter_give(struct http_server *server);
bool http_snapshot_take(struct http_server *server);
void http_snapshot_give(struct http_server *server);

/*
 * A follower's swap: `new_path` (a complete cache file, checked) is renamed
 * over the served cache file; connections are reopened on it (each
 * thread's at its next request), compiled rigs are dropped, and long polls
 * are woken. Requests already running finish on the file they opened,
 * which stays readable until they let go of it. Errors: ERR_INTERNAL
 * "snapshot-failed" (the rename or the reopen failed; the old file is
 * still served).
 */
int http_swap_cache(struct http_server *server, const char *new_path, struct err *err);

/* The change feed's position of the served cache: its latest sequence and
 * cache id. Errors: the cache's. */
int http_cache_position(struct http_server *server, long long *latest, char cache_id[64],
                        struct err *err);

#endif
