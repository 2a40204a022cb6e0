/*
 * config: dsond's command line and environment, one table for both.
 *
 * Every option has a flag and an environment variable; a flag wins over the
 * environment, which wins over the default. Bad values are reported with
 * the option's name and make dsond exit with EX_CONFIG (78).
 */
#ifndef DSOND_CONFIG_H
#define DSOND_CONFIG_H

#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>

#include "limits.h"

#define CONFIG_EXIT_USAGE  64 /* EX_USAGE: unknown flag, missing argument */
#define CONFIG_EXIT_CONFIG 78 /* EX_CONFIG: a value that does not parse or is out of range */
/* --storage-reserve: room for the WAL of deletes well past the largest real
 * file's, next to caches that are gigabytes. */
#define CONFIG_DEFAULT_STORAGE_RESERVE ((size_t)16 << 20)

enum config_command {
    CONFIG_SERVE = 0,
    CONFIG_INGEST,
    CONFIG_SNAPSHOT,
    CONFIG_HEALTHCHECK,
    CONFIG_HELP,
    CONFIG_VERSION
};

/* --heap-keep-bytes: the default, and the least and most it may be (0
 * aside): glibc's own trim threshold, and a bound on what RSS keeps. */
#define CONFIG_DEFAULT_HEAP_KEEP ((size_t)64 << 20)
#define CONFIG_HEAP_KEEP_MIN     ((size_t)128 << 10)
#define CONFIG_HEAP_KEEP_MAX     ((size_t)1 << 30)

/* What --max-head-bytes (and so --max-target-bytes) may be at most: the
 * head must fit the connection memory libmicrohttpd parses it in (its first
 * half, growing into the rest; see server/http.c). */
#define CONFIG_HEAD_BYTES_MAX ((size_t)96 * 1024)

struct config {
    enum config_command command;
    char listen_host[256];
    unsigned listen_port;
    char *db_path;
    char **content_roots; /* ordered; first hit wins */
    size_t content_root_count;
    unsigned threads;                /* 0 = one per CPU */
    unsigned max_connections;        /* served at once; an overflow beyond is answered 503 */
    unsigned max_connections_per_ip; /* 0 = no cap */
    /* slow clients: a request's line and headers must arrive within
     * header_timeout seconds; its body must then average min_body_rate
     * bytes/s after a first header_timeout seconds */
    unsigned header_timeout;
    size_t min_body_rate;
    /* the request head: its target (path and query) and its whole line and
     * headers, at most (414 uri-too-long, 431 headers-too-large) */
    size_t max_target_bytes;
    size_t max_head_bytes;
    struct limits limits;
    /* shutdown: readiness turns 503 for drain_delay_seconds, then new
     * connections are refused and in-flight requests get drain_seconds */
    unsigned drain_seconds;
    unsigned drain_delay_seconds;
    /* disk space kept back in <db>-reserve for deletes on a full disk */
    size_t storage_reserve;
    /* freed memory the C library's heaps keep for the next query (0: its
     * own settings); see main.c */
    size_t heap_keep_bytes;
    /* writes need "Authorization: Bearer <token>" when token is set */
    char *token_file;            /* as given, or NULL */
    char *token;                 /* the file's first line; NULL when no token_file */
    bool allow_anonymous_writes; /* serve on a non-loopback address without a token */
    /* replicas: serve without ever writing the cache; follow_url (serve)
     * is the writer whose snapshots are fetched (implies read_only), and the
     * writer `dsond snapshot --from` fetches from */
    bool read_only;
    char *follow_url;
    size_t max_snapshot_bytes; /* a fetched snapshot, at most */
    unsigned max_snapshots;    /* GET /v1/snapshot copies at once */
    unsigned follow_interval;  /* seconds at least between two snapshots fetched */
    /* the change feed's long polls: the longest wait, and how many at once */
    unsigned max_changes_wait;
    unsigned max_change_waiters;
    /* browsers: origins whose pages may call the API (lower case
     * "scheme://host[:port]", or "*"), and Host names accepted besides the
     * listen address (lower case; ".domain" for it and its subdomains, "*") */
    char **cors_origins;
    size_t cors_origin_count;
    char **allowed_hosts;
    size_t allowed_host_count;
    /* ingest only */
    char *ingest_as; /* content path for the single FILE, or NULL */
    bool prune;      /* --root scans drop the files of roots not named */
    char **files;
    size_t file_count;
};

/*
 * Fills `config` from argv and the environment, and for `serve` reads the
 * token file. Returns 0, or an exit status (CONFIG_EXIT_USAGE /
 * CONFIG_EXIT_CONFIG) after printing the reason, naming the option, to
 * stderr. Release with config_free in both cases.
 */
int config_parse(struct config *config, int argc, char **argv);

/* Releases what config_parse allocated. Accepts NULL. */
void config_free(struct config *config);

/* Whether `text` is http://HOST[:PORT][/] (HOST a name, IPv4, or [IPv6]);
 * 0 with *host (host_size bytes, may be NULL) and *port (80 by default, may
 * be NULL) filled, or -1. */
int config_parse_http_url(const char *text, char *host, size_t host_size, unsigned *port);

/* The help text: commands, then every option with its variable and default. */
void config_print_help(FILE *out);

/* The effective configuration as one JSON object text (new; caller frees;
 * NULL when out of memory). The token itself is never in it. */
char *config_describe(const struct config *config);

#endif
