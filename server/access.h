/*
 * access: what a browser may do with dsond. Two checks made on every
 * request before it is routed, and what answers say to browsers (CORS):
 *
 * - Host. A web page can reach a server on loopback through a name of its
 *   own that it re-points at 127.0.0.1 (DNS rebinding): its requests are
 *   then same-origin and carry that name in Host. So on a loopback
 *   --listen, Host must be localhost, a loopback address, the --listen
 *   host or an --allowed-host. A non-loopback --listen is reached under
 *   names dsond cannot know (Service names, ingress hosts, published
 *   ports) and needs a token for writes, which no such page has: there
 *   Host is checked only when --allowed-host is given, and then any IP
 *   address is accepted too (probes use the pod's), since a rebinding
 *   always has a name. Ports are not compared: rebinding is a matter of
 *   the name, and port forwards (ssh -L, docker -p) change the port.
 * - Origin. Browsers send it with every cross-origin request and every
 *   POST; a write carrying one must come from a --cors-origin, or from
 *   dsond's own origin where Host is checked (a page dsond serves).
 */
#ifndef DSOND_ACCESS_H
#define DSOND_ACCESS_H

#include <stdbool.h>

#include "config.h"
#include "err.h"

/* Request headers a preflight may ask for, and response headers a page may read. */
#define ACCESS_ALLOW_HEADERS                                                                       \
    "Authorization, Content-Type, Content-Encoding, If-Match, If-None-Match, X-Request-ID"
#define ACCESS_EXPOSE_HEADERS "ETag, Location, X-Request-ID, Allow, Retry-After, WWW-Authenticate"
/* Seconds a browser may keep a preflight's answer (Chromium keeps at most 7200). */
#define ACCESS_MAX_AGE "600"

struct access;

/*
 * The policy of `config` (borrowed: its lists must outlive the policy) on a
 * listen address that is loopback or not. *out is new (access_free).
 * Errors: ERR_INTERNAL "out-of-memory".
 */
int access_new(const struct config *config, bool loopback, struct access **out, struct err *err);

/* Accepts NULL. */
void access_free(struct access *access);

enum access_host {
    ACCESS_HOST_OK,
    ACCESS_HOST_INVALID, /* not a Host value: 400 */
    ACCESS_HOST_UNKNOWN  /* a name dsond does not answer to: 421 */
};

/* The verdict on a request's Host field (NULL when it has none, as
 * HTTP/1.0 may; libmicrohttpd refuses HTTP/1.1 without one). */
enum access_host access_check_host(const struct access *access, const char *host);

/* Whether Host is checked at all (a loopback --listen, or --allowed-host given). */
bool access_checks_host(const struct access *access);

/* Whether any --cors-origin is given: answers then carry Vary: Origin. */
bool access_has_cors(const struct access *access);

enum access_origin {
    ACCESS_NO_ORIGIN,     /* no Origin field: not a browser's cross-origin request */
    ACCESS_ORIGIN_LISTED, /* a --cors-origin (or "*" is one; never "null"): CORS headers,
                           * writes allowed */
    ACCESS_ORIGIN_SAME,   /* dsond's own origin, where Host is checked: writes allowed */
    ACCESS_ORIGIN_FOREIGN /* any other: no CORS headers, writes refused */
};

/* The verdict on a request's Origin (NULL when absent), given its Host
 * (NULL when absent), which access_check_host passed. */
enum access_origin access_check_origin(const struct access *access, const char *origin,
                                       const char *host);

#endif
