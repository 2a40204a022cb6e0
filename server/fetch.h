/*
 * fetch: the little HTTP/1.1 client a replica needs to ask its writer for
 * the change feed and for snapshots: GET over plain TCP (replicas talk to
 * the writer inside the cluster; TLS, redirects and proxies are not
 * spoken), Content-Length, chunked or read-until-close bodies, into memory
 * or a file. libcurl is a test dependency only; two GETs do not justify it
 * at run time.
 */
#ifndef DSOND_FETCH_H
#define DSOND_FETCH_H

#include <stdbool.h>
#include <stddef.h>

#include "err.h"

struct fetch_answer {
    unsigned status;
    char *body; /* into memory: NUL-terminated (owned), else NULL */
    size_t body_len;
    unsigned long long bytes; /* body bytes received */
    char change_seq[24];      /* the X-Change-Seq header, or "" */
};

/*
 * GET `target` (path and query, already encoded) of `base_url`
 * (http://HOST[:PORT]). The body goes to `out_fd` (written from its
 * current offset) when it is >= 0, else into out->body. Gives up when
 * nothing arrives for `idle_seconds`, when `cancelled` (may be NULL; asked
 * four times a second) says so, or past `max_bytes` of body. Any status is
 * an answer (out->status). Errors: ERR_UNAVAILABLE "fetch-failed" (cannot
 * resolve, connect or read; the answer is not HTTP; cut short),
 * "fetch-cancelled"; ERR_TOO_LARGE "fetch-too-large"; ERR_INTERNAL
 * (writing the file, out of memory).
 */
int fetch_get(const char *base_url, const char *target, int out_fd, unsigned long long max_bytes,
              double idle_seconds, bool (*cancelled)(void *), void *context,
              struct fetch_answer *out, struct err *err);

/* Releases what fetch_get gave. Accepts NULL. */
void fetch_answer_free(struct fetch_answer *answer);

#endif
