/*
 * err: the one error convention of dsond.
 *
 * Every fallible function returns 0 on success and -1 on failure, and fills
 * the caller's `struct err` (when not NULL) with a kind, a stable machine code
 * and a human detail naming the offending field, key or byte offset. The kind
 * says what went wrong in domain terms; only server/ maps kinds to HTTP.
 *
 * One other form, "found": a lookup for which absence is an ordinary answer
 * and not an error returns 1 when found (its outputs set), 0 when not (err
 * untouched) and -1 on failure, so that a caller tells "not there" from
 * "could not look" without reading err. Only these use it, each saying so
 * in its header: cache_resolve, cache_resolve_ref and cache_has_instance (a
 * reference or an instance may name what is not ingested yet),
 * cache_ref_by_name (a node may have no such reference),
 * cache_get_root_file (a file may have been uploaded, not scanned),
 * cache_ingest_missing with the cache_ingest_fn it calls (scan_ingest,
 * server/workers.c's ingest_through_writer; the roots may not have the
 * file), roots_locate, and ingest_check_unchanged(_hash) (1: the cache has
 * these bytes at that path already). Callers test `< 0`, then `== 1`.
 *
 * What cannot fail returns its answer instead: a bool, a count, or an index
 * with -1 for "none" (never an error). Outputs go through pointer
 * parameters, never a failure flag: that is the return value's job.
 * Detail and field are always UTF-8, whatever was quoted into them (bytes
 * that are not become U+FFFD; a character cut by the buffer's end is
 * dropped), so that a problem body can always be built.
 */
#ifndef DSOND_ERR_H
#define DSOND_ERR_H

#include <jansson.h>
#include <stdarg.h>

enum err_kind {
    ERR_NONE = 0,
    ERR_INVALID,       /* malformed input: bad bytes, bad JSON, bad key */
    ERR_UNPROCESSABLE, /* well-formed input that breaks a DSON or API rule */
    ERR_TOO_LARGE,     /* a named limit was exceeded */
    ERR_TOO_LONG,      /* a content path a request names is past its length limit */
    ERR_NOT_FOUND,     /* the file, node or route does not exist */
    ERR_CONFLICT,      /* the answer depends on something not in the cache, or a cycle */
    ERR_GONE,          /* what was asked for existed and is no longer kept */
    ERR_UNAVAILABLE,   /* the cache is busy or shutting down; retrying may work */
    ERR_NO_SPACE,      /* the disk under the cache is full: nothing was written */
    ERR_INTERNAL       /* out of memory, I/O failure, a bug */
};

struct err {
    enum err_kind kind;
    char code[48];    /* stable, kebab-case: "invalid-json", "duplicate-node-id" */
    char detail[480]; /* one sentence for a person */
    char field[320];  /* offending field, key or JSON pointer; "" when none */
    long long offset; /* byte offset in the input; -1 when none */
    json_t *extra;    /* owned: extension members for the problem body, or NULL */
};

/* Sets uninitialised `e` to "no error". Accepts NULL. */
void err_init(struct err *e);

/* Resets an initialised `e` to "no error", dropping its extra members. Accepts NULL. */
void err_clear(struct err *e);

/* Releases what `e` owns (extra). Accepts NULL. */
void err_free(struct err *e);

/*
 * Records an error. Always returns -1 so that callers can write
 * `return err_set(...)`. A NULL `e` is allowed (the error is dropped).
 * An error already recorded is overwritten.
 */
int err_set(struct err *e, enum err_kind kind, const char *code, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

/* Sets the offending field (copied, truncated to fit). Accepts NULL `e`. */
void err_set_field(struct err *e, const char *field);

/* Sets the byte offset. Accepts NULL `e`. */
void err_set_offset(struct err *e, long long offset);

/* Adds an extension member; steals `value` (freed even when `e` is NULL). */
void err_add_extra(struct err *e, const char *key, json_t *value);

/* Shorthand for an out-of-memory error; returns -1. */
int err_nomem(struct err *e);

/*
 * clang-tidy's analyzer (`make lint`) reads one file at a time and cannot
 * see that these two always return -1, so it follows `return err_set(...)`
 * as if it could succeed, leaving outputs unset. Tell it; a build is
 * unchanged.
 */
#if defined(__clang_analyzer__) && !defined(ERR_DEFINING)
#define err_set(...) (err_set(__VA_ARGS__), -1)
#define err_nomem(e) (err_nomem(e), -1)
#endif

#endif
