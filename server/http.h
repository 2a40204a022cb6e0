/*
 * http: the libmicrohttpd daemon, request lifecycle and route table.
 */
#ifndef DSOND_HTTP_H
#define DSOND_HTTP_H

#include <jansson.h>

#include "config.h"
#include "err.h"

struct http_server;

/*
 * Opens the cache, binds, and starts serving with `config` (borrowed; must
 * outlive the server). *bound_port is the port actually bound (useful with
 * port 0). Errors: the cache's, or ERR_INTERNAL "listen-failed".
 */
int http_start(const struct config *config, struct http_server **out, unsigned *bound_port,
               struct err *err);

/* Stops accepting, finishes in-flight requests, closes the cache. Accepts NULL. */
void http_stop(struct http_server *server);

/*
 * Starts a scan of the content roots in the background; *status (new) is
 * its first report. Errors: ERR_CONFLICT "scan-running" while one runs,
 * ERR_CONFLICT "no-content-roots" when none is configured.
 */
int http_scan_start(struct http_server *server, json_t **status, struct err *err);

/* The latest scan report (new): state "idle" before the first scan. */
json_t *http_scan_status(struct http_server *server);

#endif
