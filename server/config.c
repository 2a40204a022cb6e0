/*
 * config: parsing flags and environment variables from one option table.
 * The environment is applied first and the flags after it, so that a flag
 * replaces what the environment said; files named by options (the token
 * file) are read once, after both.
 */
#include "config.h"

#include <arpa/inet.h>
#include <errno.h>
#include <jansson.h>
#include <netinet/in.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

/* A token longer than this is not a token but the wrong file. */
#define CONFIG_TOKEN_MAX 4096

enum option_kind {
    OPT_LISTEN,
    OPT_STRING,
    OPT_ROOTS,
    OPT_UINT,
    OPT_SIZE,
    OPT_SIZE_OR_ZERO,    /* a size, or 0 for "off" */
    OPT_SECONDS,         /* 1-86400 */
    OPT_DURATION,        /* 0-3600: a wait that may be skipped */
    OPT_DECIMAL_SECONDS, /* 0.001-86400, with a fraction: a budget finer than a second */
    OPT_PATH,            /* a file name, read later */
    OPT_BOOL,            /* a flag alone means true */
    OPT_ORIGINS,         /* repeatable (environment: comma-separated) web origins */
    OPT_HOSTS,           /* repeatable (environment: comma-separated) Host names */
    OPT_URL              /* http://HOST[:PORT] */
};

struct option_spec {
    const char *flag;
    const char *env;
    enum option_kind kind;
    const char *default_text;
    const char *help;
    bool serve_only;
};

static const struct option_spec options[] = {
    {"--listen", "DSOND_LISTEN", OPT_LISTEN, "127.0.0.1:8080",
     "HOST:PORT to serve on ([::1]:8080 for IPv6; port 0 picks a free one)", true},
    {"--db", "DSOND_DB", OPT_STRING, "./var/dsond.sqlite",
     "SQLite cache file; created with its folder", false},
    {"--content-root", "DSOND_CONTENT_ROOTS", OPT_ROOTS, "(none)",
     "DAZ content directory; repeatable, ordered (environment: colon-separated)", false},
    {"--threads", "DSOND_THREADS", OPT_UINT, "0", "HTTP worker threads; 0 = one per CPU", true},
    {"--max-connections", "DSOND_MAX_CONNECTIONS", OPT_UINT, "1024",
     "connections served at once (1-65536); up to an eighth more (at least 16) are accepted to "
     "be answered 503 too-many-connections, GET /healthz 200",
     true},
    {"--max-connections-per-ip", "DSOND_MAX_CONNECTIONS_PER_IP", OPT_UINT, "0",
     "open connections from one client address at most, more are closed unanswered "
     "(0-65536, 0 = no cap: behind a proxy every client is the proxy)",
     true},
    {"--max-body-bytes", "DSOND_MAX_BODY_BYTES", OPT_SIZE, "256M",
     "request body as received (K/M/G suffixes)", false},
    {"--max-inflated-bytes", "DSOND_MAX_INFLATED_BYTES", OPT_SIZE, "1G",
     "body after gzip/zlib inflation", false},
    {"--max-json-depth", "DSOND_MAX_JSON_DEPTH", OPT_UINT, "128",
     "nesting of JSON arrays and objects", false},
    {"--max-json-values", "DSOND_MAX_JSON_VALUES", OPT_SIZE, "16000000",
     "JSON values in one document (objects, arrays, strings, numbers, true, false, null; "
     "keys do not count)",
     false},
    {"--max-parse-bytes", "DSOND_MAX_PARSE_BYTES", OPT_SIZE, "1G",
     "memory the JSON parser may allocate for one document (its tree takes 7-13x the text)", false},
    {"--max-nodes-per-file", "DSOND_MAX_NODES_PER_FILE", OPT_SIZE, "100000",
     "node_library entries in one file", false},
    {"--max-channels-per-request", "DSOND_MAX_CHANNELS_PER_REQUEST", OPT_SIZE, "10000",
     "channel keys in one transform request", false},
    {"--max-nodes-per-query", "DSOND_MAX_NODES_PER_QUERY", OPT_SIZE, "100000",
     "nodes evaluated for one transform request", false},
    {"--max-formulas-per-file", "DSOND_MAX_FORMULAS_PER_FILE", OPT_SIZE, "1000000",
     "formulas of nodes and modifiers in one file", false},
    {"--max-formula-operations", "DSOND_MAX_FORMULA_OPERATIONS", OPT_SIZE, "1024",
     "operations of one formula; more: 422 formula-too-long (1-1024: the evaluator is sized "
     "for the most)",
     false},
    {"--max-path-bytes", "DSOND_MAX_PATH_BYTES", OPT_SIZE, "4096",
     "bytes of a content path, decoded and normalised; longer: 414 path-too-long (16-4096: "
     "no file under a content root has a longer one)",
     false},
    {"--max-target-bytes", "DSOND_MAX_TARGET_BYTES", OPT_SIZE, "16K",
     "bytes of a request target (path and query, as sent); more: 414 uri-too-long "
     "(256-96K, at most --max-head-bytes)",
     true},
    {"--max-head-bytes", "DSOND_MAX_HEAD_BYTES", OPT_SIZE, "32K",
     "bytes of a request line and its headers together; more: 431 headers-too-large (1K-96K)",
     true},
    {"--rig-cache-bytes", "DSOND_RIG_CACHE_BYTES", OPT_SIZE, "256M",
     "memory for compiled rigs (figures ready to evaluate); least recently used go first", true},
    {"--heap-keep-bytes", "DSOND_HEAP_KEEP_BYTES", OPT_SIZE_OR_ZERO, "64M",
     "freed memory each of the C library's heaps keeps for the next query rather than handing "
     "back to the system, and the size below which allocations come from those heaps (at most "
     "32M); 0 leaves the C library's own settings (glibc's M_TRIM_THRESHOLD, M_MMAP_THRESHOLD); "
     "else 128K to 1G",
     true},
    {"--request-timeout", "DSOND_REQUEST_TIMEOUT", OPT_SECONDS, "60",
     "seconds a connection may stay idle: nothing received or sent (1-86400)", true},
    {"--header-timeout", "DSOND_HEADER_TIMEOUT", OPT_SECONDS, "10",
     "seconds a request line and its headers may take to arrive, from the connection's accept "
     "or its previous answer; later: 408 header-timeout (1-86400)",
     true},
    {"--min-body-rate", "DSOND_MIN_BODY_RATE", OPT_SIZE, "8K",
     "bytes per second a request body must average after its first --header-timeout seconds; "
     "slower: 408 body-timeout (K/M/G suffixes)",
     true},
    {"--query-timeout", "DSOND_QUERY_TIMEOUT", OPT_DECIMAL_SECONDS, "10",
     "seconds a transform query may spend walking, compiling and evaluating (0.001-86400, "
     "decimal); past it 503 query-timeout",
     true},
    {"--drain-seconds", "DSOND_DRAIN_SECONDS", OPT_DURATION, "10",
     "on SIGTERM/SIGINT, seconds at most to let in-flight requests finish (0-3600)", true},
    {"--drain-delay", "DSOND_DRAIN_DELAY", OPT_DURATION, "0",
     "on SIGTERM/SIGINT, seconds /readyz answers 503 before new connections are refused "
     "(0-3600)",
     true},
    {"--storage-reserve", "DSOND_STORAGE_RESERVE", OPT_SIZE, "16M",
     "disk space kept allocated in <db>-reserve for deletes on a full disk; after a write "
     "finds the disk full, /readyz answers 503 insufficient-storage until the reserve is "
     "whole again and a 1 MiB write fits (K/M/G suffixes)",
     true},
    {"--token-file", "DSOND_TOKEN_FILE", OPT_PATH, "(none)",
     "file holding the bearer token that writes need (PUT/POST/DELETE of files, POST "
     "/v1/scan); trailing newline stripped",
     true},
    {"--allow-anonymous-writes", "DSOND_ALLOW_ANONYMOUS_WRITES", OPT_BOOL, "false",
     "allow a non-loopback --listen without --token-file (true/false)", true},
    {"--cors-origin", "DSOND_CORS_ORIGINS", OPT_ORIGINS, "(none)",
     "web origin (scheme://host[:port], or *) whose pages may call the API: CORS headers, "
     "preflights, and writes carrying that Origin; repeatable (environment: comma-separated)",
     true},
    {"--allowed-host", "DSOND_ALLOWED_HOSTS", OPT_HOSTS, "(none)",
     "Host name accepted besides the listen address (and localhost and loopback addresses on a "
     "loopback --listen), others 421; .example.com for a domain and its subdomains, * for any; "
     "given, the check also applies on a non-loopback --listen; repeatable (environment: "
     "comma-separated)",
     true},
    {"--max-change-log", "DSOND_MAX_CHANGE_LOG", OPT_SIZE, "100000",
     "change-feed entries the cache keeps (GET /v1/changes); the oldest are pruned", false},
    {"--max-changes-wait", "DSOND_MAX_CHANGES_WAIT", OPT_DURATION, "30",
     "seconds a GET /v1/changes?wait= long poll waits at most; a longer wait is cut to it "
     "(0-3600)",
     true},
    {"--max-change-waiters", "DSOND_MAX_CHANGE_WAITERS", OPT_UINT, "256",
     "long polls of GET /v1/changes waiting at once; more: 503 too-many-waiters (1-65536)", true},
    {"--max-bundle-entries", "DSOND_MAX_BUNDLE_ENTRIES", OPT_SIZE, "100000",
     "entries of one bundle upload (POST /v1/bundles, a zip or tar)", true},
    {"--max-bundle-entry-bytes", "DSOND_MAX_BUNDLE_ENTRY_BYTES", OPT_SIZE, "256M",
     "bytes one DSON file of a bundle may have once extracted (K/M/G suffixes)", true},
    {"--max-bundle-inflated-bytes", "DSOND_MAX_BUNDLE_INFLATED_BYTES", OPT_SIZE, "4G",
     "bytes the DSON files of one bundle may have together once extracted", true},
    {"--read-only", "DSOND_READ_ONLY", OPT_BOOL, "false",
     "serve a cache that is never written: writes 405 read-only, no scans, no on-demand "
     "ingests (true/false)",
     true},
    {"--follow", "DSOND_FOLLOW", OPT_URL, "(none)",
     "http://HOST:PORT of a writing dsond whose snapshot this one serves, fetching a new one "
     "when its change feed moves (implies --read-only)",
     true},
    {"--follow-interval", "DSOND_FOLLOW_INTERVAL", OPT_DURATION, "5",
     "with --follow, seconds at least between two snapshots fetched, however often the "
     "writer changes (0-3600)",
     true},
    {"--max-snapshots", "DSOND_MAX_SNAPSHOTS", OPT_UINT, "2",
     "GET /v1/snapshot copies made at once, each a temporary file the size of the cache in "
     "its folder; more: 503 snapshot-busy (1-64)",
     true},
    {"--max-snapshot-bytes", "DSOND_MAX_SNAPSHOT_BYTES", OPT_SIZE, "64G",
     "bytes a snapshot fetched by --follow or dsond snapshot may have (K/M/G suffixes)", false},
};

#define OPTION_COUNT (sizeof options / sizeof options[0])

static int bad_value(const struct option_spec *spec, const char *value, bool from_env,
                     const char *why)
{
    (void)fprintf(stderr, "dsond: %s %s=\"%s\": %s\n", from_env ? "environment" : "flag",
                  from_env ? spec->env : spec->flag, value, why);
    return CONFIG_EXIT_CONFIG;
}

static int parse_unsigned(const char *text, unsigned long long max, bool allow_suffix,
                          unsigned long long *out)
{
    char *end = NULL;
    if (text[0] == '\0' || text[0] == '-' || text[0] == '+')
        return -1;
    errno = 0;
    unsigned long long value = strtoull(text, &end, 10);
    if (errno != 0 || end == text)
        return -1;
    unsigned long long multiplier = 1;
    if (allow_suffix && *end != '\0') {
        switch (*end) {
        case 'k':
        case 'K':
            multiplier = 1ull << 10;
            break;
        case 'm':
        case 'M':
            multiplier = 1ull << 20;
            break;
        case 'g':
        case 'G':
            multiplier = 1ull << 30;
            break;
        default:
            return -1;
        }
        end++;
        if (*end == 'i' || *end == 'I')
            end++;
        if (*end == 'b' || *end == 'B')
            end++;
    }
    if (*end != '\0' || value > max / multiplier)
        return -1;
    *out = value * multiplier;
    return 0;
}

/* Decimal seconds: digits, optionally a '.' and more digits (no sign, no
 * exponent, no hex, no inf or nan: what a person writes in a unit file). */
static int parse_decimal_seconds(const char *text, double *out)
{
    const char *p = text;
    size_t digits = 0;
    while (*p >= '0' && *p <= '9') {
        p++;
        digits++;
    }
    if (*p == '.') {
        p++;
        while (*p >= '0' && *p <= '9') {
            p++;
            digits++;
        }
    }
    if (digits == 0 || *p != '\0' || strlen(text) > 32)
        return -1;
    double value = strtod(text, NULL);
    if (!(value >= 0.001) || value > 86400.0)
        return -1;
    *out = value;
    return 0;
}

static int parse_listen(struct config *config, const char *text)
{
    const char *colon;
    size_t host_len;
    if (text[0] == '[') {
        const char *close = strchr(text, ']');
        if (close == NULL || close[1] != ':')
            return -1;
        host_len = (size_t)(close - text - 1);
        memcpy(config->listen_host, text + 1, host_len < 255 ? host_len : 255);
        colon = close + 1;
    } else {
        colon = strrchr(text, ':');
        if (colon == NULL)
            return -1;
        host_len = (size_t)(colon - text);
        if (host_len >= sizeof config->listen_host)
            return -1;
        memcpy(config->listen_host, text, host_len);
    }
    if (host_len == 0 || host_len >= sizeof config->listen_host)
        return -1;
    config->listen_host[host_len] = '\0';
    unsigned long long port;
    if (parse_unsigned(colon + 1, 65535, false, &port) != 0)
        return -1;
    config->listen_port = (unsigned)port;
    return 0;
}

static int add_root(struct config *config, const char *root)
{
    char **bigger =
        realloc(config->content_roots, (config->content_root_count + 1) * sizeof *bigger);
    if (bigger == NULL)
        return -1;
    config->content_roots = bigger;
    config->content_roots[config->content_root_count] = strdup(root);
    if (config->content_roots[config->content_root_count] == NULL)
        return -1;
    config->content_root_count++;
    return 0;
}

int config_parse_http_url(const char *text, char *host, size_t host_size, unsigned *port)
{
    if (strncmp(text, "http://", 7) != 0)
        return -1;
    const char *at = text + 7, *end;
    size_t len;
    if (*at == '[') {
        end = strchr(at, ']');
        if (end == NULL)
            return -1;
        at++;
        len = (size_t)(end - at);
        end++;
    } else {
        end = at + strcspn(at, ":/");
        len = (size_t)(end - at);
    }
    if (len == 0 || len >= 256)
        return -1;
    for (size_t i = 0; i < len; i++) {
        unsigned char c = (unsigned char)at[i];
        if (!(c == '.' || c == '-' || c == ':' || c == '_' || (c >= '0' && c <= '9') ||
              (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z')))
            return -1;
    }
    unsigned long long number = 80;
    if (*end == ':') {
        char digits[8];
        size_t digits_len = strcspn(end + 1, "/");
        if (digits_len == 0 || digits_len >= sizeof digits)
            return -1;
        memcpy(digits, end + 1, digits_len);
        digits[digits_len] = '\0';
        if (parse_unsigned(digits, 65535, false, &number) != 0 || number == 0)
            return -1;
        end += 1 + digits_len;
    }
    if (!(*end == '\0' || (end[0] == '/' && end[1] == '\0')))
        return -1;
    if (host != NULL) {
        if (len >= host_size)
            return -1;
        memcpy(host, at, len);
        host[len] = '\0';
    }
    if (port != NULL)
        *port = (unsigned)number;
    return 0;
}

static int parse_bool(const char *text, bool *out)
{
    static const char *const yes[] = {"1", "true", "yes", "on"};
    static const char *const no[] = {"0", "false", "no", "off"};
    for (size_t i = 0; i < sizeof yes / sizeof yes[0]; i++) {
        if (strcasecmp(text, yes[i]) == 0) {
            *out = true;
            return 0;
        }
        if (strcasecmp(text, no[i]) == 0) {
            *out = false;
            return 0;
        }
    }
    return -1;
}

static int add_item(char ***items, size_t *count, const char *item)
{
    char **bigger = realloc(*items, (*count + 1) * sizeof *bigger);
    if (bigger == NULL)
        return -1;
    *items = bigger;
    bigger[*count] = strdup(item);
    if (bigger[*count] == NULL)
        return -1;
    (*count)++;
    return 0;
}

static void free_items(char ***items, size_t *count)
{
    for (size_t i = 0; i < *count; i++)
        free((*items)[i]);
    free(*items);
    *items = NULL;
    *count = 0;
}

static bool is_name_char(char c)
{
    return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-' || c == '.' || c == '_' ||
           c == '~';
}

/* `len` bytes of `text` as a host (lower case already): a name of
 * [a-z0-9-._~] (what a URL parser leaves of one), a dotted IPv4 address,
 * or an IPv6 address in brackets. */
static bool is_host(const char *text, size_t len)
{
    char address[64];
    if (len == 0)
        return false;
    if (text[0] == '[') {
        if (len < 3 || text[len - 1] != ']' || len - 2 >= sizeof address)
            return false;
        memcpy(address, text + 1, len - 2);
        address[len - 2] = '\0';
        struct in6_addr ignored;
        return inet_pton(AF_INET6, address, &ignored) == 1;
    }
    for (size_t i = 0; i < len; i++)
        if (!is_name_char(text[i]))
            return false;
    return true;
}

/*
 * A web origin as browsers send it in Origin: scheme "://" host [":" port],
 * with no path and no trailing slash; or "*". Lower-cased in place, since
 * schemes and hosts are compared without case. "null" (what sandboxed
 * frames and file: pages send) is refused: any site can make a page whose
 * origin is null.
 */
static const char *check_origin(char *text)
{
    for (char *p = text; *p != '\0'; p++)
        *p = (char)(*p >= 'A' && *p <= 'Z' ? *p - 'A' + 'a' : *p);
    if (strcmp(text, "*") == 0)
        return NULL;
    if (strcmp(text, "null") == 0)
        return "\"null\" is the origin of sandboxed and file: pages, which any site can make; "
               "list real origins (or *)";
    const char *p = text;
    if (!(*p >= 'a' && *p <= 'z'))
        return "expected scheme://host[:port] (https://app.example.com, http://localhost:3000)";
    while ((*p >= 'a' && *p <= 'z') || (*p >= '0' && *p <= '9') || *p == '+' || *p == '-' ||
           *p == '.')
        p++;
    if (strncmp(p, "://", 3) != 0)
        return "expected scheme://host[:port] (https://app.example.com, http://localhost:3000)";
    const char *host = p + 3;
    const char *end = host[0] == '[' ? strchr(host, ']') : host + strcspn(host, ":/");
    if (end == NULL)
        return "an IPv6 address in an origin is written in brackets: http://[::1]:8080";
    if (host[0] == '[')
        end++;
    if (!is_host(host, (size_t)(end - host)))
        return "the host is not a host name or IP address";
    if (*end == ':') {
        unsigned long long port;
        if (parse_unsigned(end + 1, 65535, false, &port) != 0)
            return "the port is not a number from 0 to 65535";
    } else if (*end != '\0') {
        return "an origin has no path, not even a trailing /: https://app.example.com";
    }
    return NULL;
}

/* A Host name to accept: a name, ".domain" (it and its subdomains), an IP
 * address, or "*"; no port, since ports are not compared. Lower-cased in
 * place. */
static const char *check_allowed_host(char *text)
{
    for (char *p = text; *p != '\0'; p++)
        *p = (char)(*p >= 'A' && *p <= 'Z' ? *p - 'A' + 'a' : *p);
    if (strcmp(text, "*") == 0)
        return NULL;
    const char *name = text[0] == '.' ? text + 1 : text;
    size_t len = strlen(name);
    if (len > 0 && name[0] != '[' && strchr(name, ':') != NULL)
        return "a host name without a port (ports are not compared): dsond.example.com; an IPv6 "
               "address goes in brackets";
    if (!is_host(name, len) || (name != text && name[0] == '['))
        return "expected a host name (dsond.internal), .domain for it and its subdomains, an IP "
               "address, or *";
    return NULL;
}

/* One origin or host (a flag) or a comma-separated list of them (the
 * environment), each checked and added. */
static int set_list_option(struct config *config, const struct option_spec *spec, const char *value,
                           bool from_env)
{
    bool origins = spec->kind == OPT_ORIGINS;
    char *copy = strdup(value), *save = NULL;
    int rc = copy != NULL ? 0 : CONFIG_EXIT_CONFIG;
    size_t added = 0;
    for (char *part = copy != NULL ? strtok_r(copy, from_env ? "," : "", &save) : NULL;
         part != NULL && rc == 0; part = strtok_r(NULL, ",", &save)) {
        while (*part == ' ' || *part == '\t')
            part++;
        size_t len = strlen(part);
        while (len > 0 && (part[len - 1] == ' ' || part[len - 1] == '\t'))
            part[--len] = '\0';
        if (len == 0 && from_env)
            continue;
        const char *why = len == 0  ? "must not be empty"
                          : origins ? check_origin(part)
                                    : check_allowed_host(part);
        if (why != NULL) {
            rc = bad_value(spec, value, from_env, why);
            break;
        }
        rc = add_item(origins ? &config->cors_origins : &config->allowed_hosts,
                      origins ? &config->cors_origin_count : &config->allowed_host_count, part) == 0
                 ? 0
                 : CONFIG_EXIT_CONFIG;
        added++;
    }
    if (rc == 0 && added == 0)
        rc = bad_value(spec, value, from_env, "must not be empty");
    free(copy);
    return rc;
}

static int set_option(struct config *config, const struct option_spec *spec, const char *value,
                      bool from_env)
{
    unsigned long long number;
    switch (spec->kind) {
    case OPT_ORIGINS:
    case OPT_HOSTS:
        return set_list_option(config, spec, value, from_env);
    case OPT_PATH:
        if (value[0] == '\0')
            return bad_value(spec, value, from_env, "must not be empty");
        free(config->token_file);
        config->token_file = strdup(value);
        return config->token_file != NULL ? 0 : CONFIG_EXIT_CONFIG;
    case OPT_BOOL:
        if (parse_bool(value, strcmp(spec->flag, "--read-only") == 0
                                  ? &config->read_only
                                  : &config->allow_anonymous_writes) != 0)
            return bad_value(spec, value, from_env, "expected true or false (1/0, yes/no, on/off)");
        return 0;
    case OPT_URL:
        if (config_parse_http_url(value, NULL, 0, NULL) != 0)
            return bad_value(spec, value, from_env,
                             "expected http://HOST:PORT (HOST a name, an IPv4 address or an "
                             "IPv6 one in brackets; no path, no https)");
        free(config->follow_url);
        config->follow_url = strdup(value);
        return config->follow_url != NULL ? 0 : CONFIG_EXIT_CONFIG;
    case OPT_DECIMAL_SECONDS:
        if (parse_decimal_seconds(value, &config->limits.query_seconds) != 0)
            return bad_value(spec, value, from_env,
                             "expected seconds from 0.001 to 86400 (a fraction is fine: 0.5)");
        return 0;
    case OPT_DURATION:
        if (parse_unsigned(value, 3600, false, &number) != 0)
            return bad_value(spec, value, from_env, "expected whole seconds from 0 to 3600");
        if (strcmp(spec->flag, "--drain-seconds") == 0)
            config->drain_seconds = (unsigned)number;
        else if (strcmp(spec->flag, "--max-changes-wait") == 0)
            config->max_changes_wait = (unsigned)number;
        else if (strcmp(spec->flag, "--follow-interval") == 0)
            config->follow_interval = (unsigned)number;
        else
            config->drain_delay_seconds = (unsigned)number;
        return 0;
    case OPT_LISTEN:
        if (parse_listen(config, value) != 0)
            return bad_value(spec, value, from_env, "expected HOST:PORT with a port 0-65535");
        return 0;
    case OPT_STRING:
        if (value[0] == '\0')
            return bad_value(spec, value, from_env, "must not be empty");
        free(config->db_path);
        config->db_path = strdup(value);
        return config->db_path != NULL ? 0 : CONFIG_EXIT_CONFIG;
    case OPT_ROOTS: {
        if (value[0] == '\0')
            return bad_value(spec, value, from_env, "must not be empty");
        if (!from_env)
            return add_root(config, value) == 0 ? 0 : CONFIG_EXIT_CONFIG;
        char *copy = strdup(value), *save = NULL;
        int rc = copy != NULL ? 0 : CONFIG_EXIT_CONFIG;
        for (char *part = copy ? strtok_r(copy, ":", &save) : NULL; part != NULL && rc == 0;
             part = strtok_r(NULL, ":", &save))
            rc = add_root(config, part) == 0 ? 0 : CONFIG_EXIT_CONFIG;
        free(copy);
        return rc;
    }
    case OPT_UINT:
    case OPT_SECONDS:
        if (parse_unsigned(value, spec->kind == OPT_SECONDS ? 86400 : 1000000, false, &number) != 0)
            return bad_value(spec, value, from_env,
                             spec->kind == OPT_SECONDS ? "expected seconds from 1 to 86400"
                                                       : "expected a whole number");
        if (spec->kind == OPT_SECONDS && number == 0)
            return bad_value(spec, value, from_env, "expected seconds from 1 to 86400");
        break;
    case OPT_SIZE:
        if (parse_unsigned(value, (unsigned long long)SIZE_MAX / 2, true, &number) != 0 ||
            number == 0)
            return bad_value(spec, value, from_env,
                             "expected a positive whole number, optionally with K, M or G");
        break;
    case OPT_SIZE_OR_ZERO:
        if (parse_unsigned(value, (unsigned long long)SIZE_MAX / 2, true, &number) != 0)
            return bad_value(spec, value, from_env,
                             "expected a whole number, optionally with K, M or G (0: off)");
        break;
    }
    if (strcmp(spec->flag, "--threads") == 0) {
        if (number > 256)
            return bad_value(spec, value, from_env, "at most 256");
        config->threads = (unsigned)number;
    } else if (strcmp(spec->flag, "--max-connections") == 0) {
        if (number < 1 || number > 65536)
            return bad_value(spec, value, from_env, "expected 1 to 65536");
        config->max_connections = (unsigned)number;
    } else if (strcmp(spec->flag, "--max-connections-per-ip") == 0) {
        if (number > 65536)
            return bad_value(spec, value, from_env, "expected 0 to 65536");
        config->max_connections_per_ip = (unsigned)number;
    } else if (strcmp(spec->flag, "--max-body-bytes") == 0) {
        config->limits.body_bytes = (size_t)number;
    } else if (strcmp(spec->flag, "--max-inflated-bytes") == 0) {
        config->limits.inflated_bytes = (size_t)number;
    } else if (strcmp(spec->flag, "--max-json-depth") == 0) {
        /* jansson refuses more than 2048 levels itself. */
        if (number < 2 || number > 2048)
            return bad_value(spec, value, from_env, "expected 2 to 2048");
        config->limits.json_depth = (unsigned)number;
    } else if (strcmp(spec->flag, "--max-json-values") == 0) {
        config->limits.json_values = (size_t)number;
    } else if (strcmp(spec->flag, "--max-parse-bytes") == 0) {
        config->limits.parse_bytes = (size_t)number;
    } else if (strcmp(spec->flag, "--max-nodes-per-file") == 0) {
        config->limits.nodes_per_file = (size_t)number;
    } else if (strcmp(spec->flag, "--max-channels-per-request") == 0) {
        config->limits.channels_per_request = (size_t)number;
    } else if (strcmp(spec->flag, "--max-nodes-per-query") == 0) {
        config->limits.nodes_per_query = (size_t)number;
    } else if (strcmp(spec->flag, "--max-formulas-per-file") == 0) {
        config->limits.formulas_per_file = (size_t)number;
    } else if (strcmp(spec->flag, "--max-formula-operations") == 0) {
        if (number > LIMIT_DEFAULT_FORMULA_OPERATIONS)
            return bad_value(spec, value, from_env, "expected 1 to 1024");
        config->limits.formula_operations = (size_t)number;
    } else if (strcmp(spec->flag, "--max-path-bytes") == 0) {
        if (number < 16 || number > LIMIT_CONTENT_PATH_BYTES)
            return bad_value(spec, value, from_env, "expected 16 to 4096");
        config->limits.path_bytes = (size_t)number;
    } else if (strcmp(spec->flag, "--max-target-bytes") == 0) {
        if (number < 256 || number > CONFIG_HEAD_BYTES_MAX)
            return bad_value(spec, value, from_env, "expected 256 to 96K");
        config->max_target_bytes = (size_t)number;
    } else if (strcmp(spec->flag, "--max-head-bytes") == 0) {
        if (number < 1024 || number > CONFIG_HEAD_BYTES_MAX)
            return bad_value(spec, value, from_env, "expected 1K to 96K");
        config->max_head_bytes = (size_t)number;
    } else if (strcmp(spec->flag, "--rig-cache-bytes") == 0) {
        config->limits.rig_cache_bytes = (size_t)number;
    } else if (strcmp(spec->flag, "--heap-keep-bytes") == 0) {
        /* Below glibc's own 128 KiB, freed memory would go back on nearly
         * every free and most allocations would be mappings: far slower. */
        if (number != 0 && (number < CONFIG_HEAP_KEEP_MIN || number > CONFIG_HEAP_KEEP_MAX))
            return bad_value(spec, value, from_env, "expected 0, or 128K to 1G");
        config->heap_keep_bytes = (size_t)number;
    } else if (strcmp(spec->flag, "--request-timeout") == 0) {
        config->limits.request_seconds = (unsigned)number;
    } else if (strcmp(spec->flag, "--header-timeout") == 0) {
        config->header_timeout = (unsigned)number;
    } else if (strcmp(spec->flag, "--min-body-rate") == 0) {
        config->min_body_rate = (size_t)number;
    } else if (strcmp(spec->flag, "--storage-reserve") == 0) {
        config->storage_reserve = (size_t)number;
    } else if (strcmp(spec->flag, "--max-change-log") == 0) {
        config->limits.change_log = (size_t)number;
    } else if (strcmp(spec->flag, "--max-change-waiters") == 0) {
        if (number < 1 || number > 65536)
            return bad_value(spec, value, from_env, "expected 1 to 65536");
        config->max_change_waiters = (unsigned)number;
    } else if (strcmp(spec->flag, "--max-bundle-entries") == 0) {
        config->limits.bundle_entries = (size_t)number;
    } else if (strcmp(spec->flag, "--max-bundle-entry-bytes") == 0) {
        config->limits.bundle_entry_bytes = (size_t)number;
    } else if (strcmp(spec->flag, "--max-bundle-inflated-bytes") == 0) {
        config->limits.bundle_inflated_bytes = (size_t)number;
    } else if (strcmp(spec->flag, "--max-snapshots") == 0) {
        if (number < 1 || number > 64)
            return bad_value(spec, value, from_env, "expected 1 to 64");
        config->max_snapshots = (unsigned)number;
    } else if (strcmp(spec->flag, "--max-snapshot-bytes") == 0) {
        config->max_snapshot_bytes = (size_t)number;
    }
    return 0;
}

static const struct option_spec *find_option(const char *flag, size_t len)
{
    for (size_t i = 0; i < OPTION_COUNT; i++)
        if (strlen(options[i].flag) == len && strncmp(options[i].flag, flag, len) == 0)
            return &options[i];
    return NULL;
}

static void set_defaults(struct config *config)
{
    memset(config, 0, sizeof *config);
    config->limits = LIMITS_DEFAULT;
    config->max_connections = 1024;
    config->header_timeout = 10;
    config->min_body_rate = 8 * 1024;
    config->max_target_bytes = 16 * 1024;
    config->max_head_bytes = 32 * 1024;
    strcpy(config->listen_host, "127.0.0.1");
    config->listen_port = 8080;
    config->db_path = strdup("./var/dsond.sqlite");
    config->drain_seconds = 10;
    config->storage_reserve = CONFIG_DEFAULT_STORAGE_RESERVE;
    config->heap_keep_bytes = CONFIG_DEFAULT_HEAP_KEEP;
    config->max_changes_wait = 30;
    config->max_change_waiters = 256;
    config->max_snapshots = 2;
    config->follow_interval = 5;
    config->max_snapshot_bytes = (size_t)64 << 30;
}

/*
 * Reads the token: the file's bytes with trailing CR/LF removed, which must
 * be visible ASCII (no spaces), since that is what fits in an Authorization
 * header unchanged. Returns 0 or CONFIG_EXIT_CONFIG after saying why.
 */
static int read_token(struct config *config, bool from_env)
{
    const char *name = from_env ? "environment DSOND_TOKEN_FILE" : "flag --token-file";
    char *data = NULL;
    int rc = CONFIG_EXIT_CONFIG;
    FILE *file = fopen(config->token_file, "rb");
    if (file == NULL) {
        (void)fprintf(stderr, "dsond: %s=\"%s\": cannot read the token file: %s\n", name,
                      config->token_file, strerror(errno));
        return CONFIG_EXIT_CONFIG;
    }
    data = malloc(CONFIG_TOKEN_MAX + 2);
    if (data == NULL)
        goto out;
    size_t len = fread(data, 1, CONFIG_TOKEN_MAX + 1, file);
    if (ferror(file)) {
        (void)fprintf(stderr, "dsond: %s=\"%s\": cannot read the token file: %s\n", name,
                      config->token_file, strerror(errno));
        goto out;
    }
    if (len > CONFIG_TOKEN_MAX) {
        (void)fprintf(stderr, "dsond: %s=\"%s\": the token file has more than %d bytes\n", name,
                      config->token_file, CONFIG_TOKEN_MAX);
        goto out;
    }
    while (len > 0 && (data[len - 1] == '\n' || data[len - 1] == '\r'))
        len--;
    data[len] = '\0';
    if (len == 0) {
        (void)fprintf(stderr, "dsond: %s=\"%s\": the token file is empty\n", name,
                      config->token_file);
        goto out;
    }
    for (size_t i = 0; i < len; i++) {
        unsigned char c = (unsigned char)data[i];
        if (c < 0x21 || c > 0x7e) {
            (void)fprintf(stderr,
                          "dsond: %s=\"%s\": the token must be one line of visible ASCII "
                          "characters (byte %zu is 0x%02x)\n",
                          name, config->token_file, i, c);
            goto out;
        }
    }
    config->token = data;
    data = NULL;
    rc = 0;
out:
    free(data);
    (void)fclose(file);
    return rc;
}

static int add_file(struct config *config, const char *file)
{
    char **bigger = realloc(config->files, (config->file_count + 1) * sizeof *bigger);
    if (bigger == NULL)
        return -1;
    config->files = bigger;
    config->files[config->file_count++] = strdup(file);
    return config->files[config->file_count - 1] != NULL ? 0 : -1;
}

int config_parse(struct config *config, int argc, char **argv)
{
    set_defaults(config);
    int first = 1;
    if (argc < 2) {
        config->command = CONFIG_HELP;
        return 0;
    }
    if (strcmp(argv[1], "serve") == 0) {
        config->command = CONFIG_SERVE;
        first = 2;
    } else if (strcmp(argv[1], "ingest") == 0) {
        config->command = CONFIG_INGEST;
        first = 2;
    } else if (strcmp(argv[1], "snapshot") == 0) {
        config->command = CONFIG_SNAPSHOT;
        first = 2;
    } else if (strcmp(argv[1], "healthcheck") == 0) {
        /* Only the listen address matters; nothing else (the token file
         * above all) is read, so the probe works in any sandbox. */
        config->command = CONFIG_HEALTHCHECK;
        const char *listen = getenv("DSOND_LISTEN");
        for (int i = 2; i < argc; i++) {
            if (strcmp(argv[i], "--listen") == 0 && i + 1 < argc)
                listen = argv[++i];
            else if (strncmp(argv[i], "--listen=", 9) == 0)
                listen = argv[i] + 9;
            else {
                (void)fprintf(stderr, "dsond healthcheck: unexpected argument \"%s\"\n", argv[i]);
                return CONFIG_EXIT_USAGE;
            }
        }
        if (listen != NULL && parse_listen(config, listen) != 0) {
            (void)fprintf(stderr, "dsond healthcheck: --listen \"%s\" is not HOST:PORT\n", listen);
            return CONFIG_EXIT_CONFIG;
        }
        return 0;
    } else if (strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0 ||
               strcmp(argv[1], "help") == 0) {
        config->command = CONFIG_HELP;
        return 0;
    } else if (strcmp(argv[1], "--version") == 0 || strcmp(argv[1], "version") == 0) {
        config->command = CONFIG_VERSION;
        return 0;
    } else {
        (void)fprintf(stderr, "dsond: unknown command \"%s\" (try dsond --help)\n", argv[1]);
        return CONFIG_EXIT_USAGE;
    }

    /* Environment first, so that flags given afterwards replace it. */
    bool roots_from_flags = false, origins_from_flags = false, hosts_from_flags = false;
    bool token_from_env = getenv("DSOND_TOKEN_FILE") != NULL;
    for (size_t i = 0; i < OPTION_COUNT; i++) {
        const char *value = getenv(options[i].env);
        if (value == NULL || (options[i].serve_only && config->command != CONFIG_SERVE))
            continue;
        int rc = set_option(config, &options[i], value, true);
        if (rc != 0)
            return rc;
    }
    for (int i = first; i < argc; i++) {
        const char *arg = argv[i];
        if (strcmp(arg, "--help") == 0 || strcmp(arg, "-h") == 0) {
            config->command = CONFIG_HELP;
            return 0;
        }
        if (config->command == CONFIG_INGEST && strcmp(arg, "--prune") == 0) {
            config->prune = true;
            continue;
        }
        if (config->command == CONFIG_SNAPSHOT &&
            (strcmp(arg, "--from") == 0 || strncmp(arg, "--from=", 7) == 0)) {
            const char *value = arg[6] == '=' ? arg + 7 : i + 1 < argc ? argv[++i] : NULL;
            if (value == NULL) {
                (void)fprintf(stderr, "dsond: --from needs http://HOST:PORT\n");
                return CONFIG_EXIT_USAGE;
            }
            if (config_parse_http_url(value, NULL, 0, NULL) != 0) {
                (void)fprintf(stderr, "dsond snapshot: --from \"%s\" is not http://HOST:PORT\n",
                              value);
                return CONFIG_EXIT_CONFIG;
            }
            free(config->follow_url);
            config->follow_url = strdup(value);
            continue;
        }
        if (config->command == CONFIG_INGEST && strcmp(arg, "--as") == 0) {
            if (i + 1 >= argc) {
                (void)fprintf(stderr, "dsond: --as needs a content path\n");
                return CONFIG_EXIT_USAGE;
            }
            free(config->ingest_as);
            config->ingest_as = strdup(argv[++i]);
            continue;
        }
        if (strncmp(arg, "--", 2) != 0) {
            if (config->command == CONFIG_INGEST) {
                if (add_file(config, arg) != 0)
                    return CONFIG_EXIT_CONFIG;
                continue;
            }
            (void)fprintf(stderr, "dsond: unexpected argument \"%s\" (try dsond --help)\n", arg);
            return CONFIG_EXIT_USAGE;
        }
        const char *equals = strchr(arg, '=');
        size_t name_len = equals != NULL ? (size_t)(equals - arg) : strlen(arg);
        const struct option_spec *spec = find_option(arg, name_len);
        /* `ingest --root DIR` is --content-root under the name a batch job
         * reads best. */
        if (spec == NULL && config->command == CONFIG_INGEST && name_len == 6 &&
            strncmp(arg, "--root", 6) == 0)
            spec = find_option("--content-root", strlen("--content-root"));
        if (spec == NULL || (spec->serve_only && config->command != CONFIG_SERVE)) {
            (void)fprintf(stderr, "dsond: unknown option \"%.*s\" for %s (try dsond --help)\n",
                          (int)name_len, arg, argv[1]);
            return CONFIG_EXIT_USAGE;
        }
        const char *value = equals != NULL ? equals + 1 : NULL;
        if (value == NULL && spec->kind == OPT_BOOL)
            value = "true"; /* a switch: given means on */
        if (value == NULL) {
            if (i + 1 >= argc) {
                (void)fprintf(stderr, "dsond: %s needs a value\n", spec->flag);
                return CONFIG_EXIT_USAGE;
            }
            value = argv[++i];
        }
        if (spec->kind == OPT_PATH)
            token_from_env = false;
        if (spec->kind == OPT_ROOTS && !roots_from_flags) {
            /* Flags replace the environment's list rather than extend it. */
            for (size_t r = 0; r < config->content_root_count; r++)
                free(config->content_roots[r]);
            config->content_root_count = 0;
            roots_from_flags = true;
        }
        if (spec->kind == OPT_ORIGINS && !origins_from_flags) {
            free_items(&config->cors_origins, &config->cors_origin_count);
            origins_from_flags = true;
        }
        if (spec->kind == OPT_HOSTS && !hosts_from_flags) {
            free_items(&config->allowed_hosts, &config->allowed_host_count);
            hosts_from_flags = true;
        }
        int rc = set_option(config, spec, value, false);
        if (rc != 0)
            return rc;
    }
    if (config->max_target_bytes > config->max_head_bytes) {
        (void)fprintf(stderr,
                      "dsond: --max-target-bytes (DSOND_MAX_TARGET_BYTES) %zu is more than "
                      "--max-head-bytes (DSOND_MAX_HEAD_BYTES) %zu: a target is part of the head\n",
                      config->max_target_bytes, config->max_head_bytes);
        return CONFIG_EXIT_CONFIG;
    }
    if (config->command == CONFIG_SERVE && config->follow_url != NULL)
        config->read_only = true;
    /* A read-only server takes no write, so it has no use for a token: a
     * replica started from an image that names a token file need not have
     * one mounted. */
    if (config->command == CONFIG_SERVE && config->token_file != NULL && !config->read_only) {
        int rc = read_token(config, token_from_env);
        if (rc != 0)
            return rc;
    }
    if (config->command == CONFIG_SNAPSHOT && config->follow_url == NULL) {
        const char *from = getenv("DSOND_FOLLOW");
        if (from == NULL || from[0] == '\0') {
            (void)fprintf(stderr,
                          "dsond snapshot: give --from http://HOST:PORT (or DSOND_FOLLOW)\n");
            return CONFIG_EXIT_USAGE;
        }
        if (config_parse_http_url(from, NULL, 0, NULL) != 0) {
            (void)fprintf(stderr,
                          "dsond snapshot: environment DSOND_FOLLOW=\"%s\" is not "
                          "http://HOST:PORT\n",
                          from);
            return CONFIG_EXIT_CONFIG;
        }
        config->follow_url = strdup(from);
    }
    if (config->command == CONFIG_SNAPSHOT && config->file_count > 0) {
        (void)fprintf(stderr, "dsond snapshot: unexpected argument \"%s\"\n", config->files[0]);
        return CONFIG_EXIT_USAGE;
    }
    if (config->command == CONFIG_INGEST && config->prune && config->content_root_count == 0) {
        (void)fprintf(stderr, "dsond ingest: --prune needs --root DIR\n");
        return CONFIG_EXIT_USAGE;
    }
    if (config->command == CONFIG_INGEST) {
        if (config->file_count == 0 && config->content_root_count == 0) {
            (void)fprintf(stderr, "dsond ingest: give at least one FILE, or --root DIR\n");
            return CONFIG_EXIT_USAGE;
        }
        if (config->ingest_as != NULL && config->file_count != 1) {
            (void)fprintf(stderr,
                          "dsond ingest: --as names the content path of exactly one FILE\n");
            return CONFIG_EXIT_USAGE;
        }
    }
    return 0;
}

void config_free(struct config *config)
{
    if (config == NULL)
        return;
    free(config->db_path);
    free(config->token_file);
    if (config->token != NULL) {
        /* Not left in freed memory for a core dump to show. */
        volatile char *p = config->token;
        while (*p != '\0')
            *p++ = '\0';
        free(config->token);
    }
    for (size_t i = 0; i < config->content_root_count; i++)
        free(config->content_roots[i]);
    free(config->content_roots);
    free_items(&config->cors_origins, &config->cors_origin_count);
    free_items(&config->allowed_hosts, &config->allowed_host_count);
    free(config->ingest_as);
    free(config->follow_url);
    for (size_t i = 0; i < config->file_count; i++)
        free(config->files[i]);
    free(config->files);
    memset(config, 0, sizeof *config);
}

void config_print_help(FILE *out)
{
    /* Unchecked here: main() fails --help when stdout had an error. */
    (void)fprintf(
        out,
        "dsond %s - world transforms of DAZ DSON figures over HTTP\n"
        "\n"
        "usage:\n"
        "  dsond serve [OPTION]...            serve the REST API\n"
        "  dsond ingest [OPTION]... [--as CONTENT_PATH] FILE...\n"
        "                                     ingest files into the cache offline; the\n"
        "                                     content path is --as or the file's asset_info.id\n"
        "  dsond ingest [OPTION]... --root DIR...\n"
        "                                     scan content roots into the cache (incremental;\n"
        "                                     a progress bar on a terminal)\n"
        "  dsond ingest [OPTION]... --root DIR... --prune\n"
        "                                     the same, and drop the files of roots not named\n"
        "  dsond snapshot --from http://HOST:PORT [--db PATH]\n"
        "                                     fetch a serving dsond's GET /v1/snapshot into the\n"
        "                                     cache file (atomically), to serve it --read-only\n"
        "  dsond healthcheck [--listen HOST:PORT]\n"
        "                                     GET /healthz on the listen address; exit 0 when\n"
        "                                     it answers 200 (for container health checks)\n"
        "  dsond --help | --version\n"
        "\n"
        "options (flag, environment variable, default); a flag wins over the environment:\n",
        DSOND_VERSION);
    for (size_t i = 0; i < OPTION_COUNT; i++) {
        (void)fprintf(out, "  %-28s %-32s %s\n      %s%s\n", options[i].flag, options[i].env,
                      options[i].default_text, options[i].help,
                      options[i].serve_only ? " (serve only)" : "");
    }
    (void)fprintf(out,
                  "\nSIGTERM/SIGINT: /readyz answers 503 draining (for --drain-delay), then new\n"
                  "connections are refused, in-flight requests get --drain-seconds to finish;\n"
                  "what still runs half a second before that gives up (a write rolls back) and\n"
                  "is answered 503 draining, the cache is closed and dsond exits 0; a second\n"
                  "signal ends the wait.\n"
                  "\nexit status: 0 ok, 1 failure, 64 usage error, 78 bad configuration value\n");
}

char *config_describe(const struct config *config)
{
    json_t *roots = json_array();
    for (size_t i = 0; i < config->content_root_count; i++)
        json_array_append_new(roots, json_string(config->content_roots[i]));
    json_t *object = json_pack(
        "{s:s, s:i, s:s, s:o, s:i, s:i, s:I, s:I, s:i, s:I, s:I, s:I, s:i}", "listen_host",
        config->listen_host, "listen_port", (int)config->listen_port, "db", config->db_path,
        "content_roots", roots, "threads", (int)config->threads, "max_connections",
        (int)config->max_connections, "max_body_bytes", (json_int_t)config->limits.body_bytes,
        "max_inflated_bytes", (json_int_t)config->limits.inflated_bytes, "max_json_depth",
        (int)config->limits.json_depth, "max_nodes_per_file",
        (json_int_t)config->limits.nodes_per_file, "max_channels_per_request",
        (json_int_t)config->limits.channels_per_request, "max_nodes_per_query",
        (json_int_t)config->limits.nodes_per_query, "request_timeout",
        (int)config->limits.request_seconds);
    if (object != NULL) {
        json_object_set_new(object, "max_formulas_per_file",
                            json_integer((json_int_t)config->limits.formulas_per_file));
        json_object_set_new(object, "max_json_values",
                            json_integer((json_int_t)config->limits.json_values));
        json_object_set_new(object, "max_formula_operations",
                            json_integer((json_int_t)config->limits.formula_operations));
        json_object_set_new(object, "max_path_bytes",
                            json_integer((json_int_t)config->limits.path_bytes));
        json_object_set_new(object, "max_target_bytes",
                            json_integer((json_int_t)config->max_target_bytes));
        json_object_set_new(object, "max_head_bytes",
                            json_integer((json_int_t)config->max_head_bytes));
        json_object_set_new(object, "max_parse_bytes",
                            json_integer((json_int_t)config->limits.parse_bytes));
        json_object_set_new(object, "rig_cache_bytes",
                            json_integer((json_int_t)config->limits.rig_cache_bytes));
        json_object_set_new(object, "heap_keep_bytes",
                            json_integer((json_int_t)config->heap_keep_bytes));
        json_object_set_new(object, "max_connections_per_ip",
                            json_integer(config->max_connections_per_ip));
        json_object_set_new(object, "header_timeout", json_integer(config->header_timeout));
        json_object_set_new(object, "min_body_rate",
                            json_integer((json_int_t)config->min_body_rate));
        json_object_set_new(object, "query_timeout", json_real(config->limits.query_seconds));
        json_object_set_new(object, "drain_seconds", json_integer(config->drain_seconds));
        json_object_set_new(object, "drain_delay", json_integer(config->drain_delay_seconds));
        json_object_set_new(object, "storage_reserve",
                            json_integer((json_int_t)config->storage_reserve));
        json_object_set_new(object, "token_file",
                            config->token_file != NULL ? json_string(config->token_file)
                                                       : json_null());
        json_object_set_new(object, "writes_need_token", json_boolean(config->token != NULL));
        json_object_set_new(object, "allow_anonymous_writes",
                            json_boolean(config->allow_anonymous_writes));
        json_t *origins = json_array(), *hosts = json_array();
        for (size_t i = 0; i < config->cors_origin_count; i++)
            json_array_append_new(origins, json_string(config->cors_origins[i]));
        for (size_t i = 0; i < config->allowed_host_count; i++)
            json_array_append_new(hosts, json_string(config->allowed_hosts[i]));
        json_object_set_new(object, "cors_origins", origins);
        json_object_set_new(object, "allowed_hosts", hosts);
        json_object_set_new(object, "read_only", json_boolean(config->read_only));
        json_object_set_new(object, "follow",
                            config->follow_url != NULL ? json_string(config->follow_url)
                                                       : json_null());
        json_object_set_new(object, "max_change_log",
                            json_integer((json_int_t)config->limits.change_log));
        json_object_set_new(object, "max_changes_wait", json_integer(config->max_changes_wait));
        json_object_set_new(object, "max_change_waiters", json_integer(config->max_change_waiters));
        json_object_set_new(object, "max_bundle_entries",
                            json_integer((json_int_t)config->limits.bundle_entries));
        json_object_set_new(object, "max_bundle_entry_bytes",
                            json_integer((json_int_t)config->limits.bundle_entry_bytes));
        json_object_set_new(object, "max_bundle_inflated_bytes",
                            json_integer((json_int_t)config->limits.bundle_inflated_bytes));
        json_object_set_new(object, "max_snapshots", json_integer(config->max_snapshots));
        json_object_set_new(object, "follow_interval", json_integer(config->follow_interval));
        json_object_set_new(object, "max_snapshot_bytes",
                            json_integer((json_int_t)config->max_snapshot_bytes));
    }
    char *text = object != NULL ? json_dumps(object, JSON_COMPACT) : NULL;
    json_decref(object);
    return text;
}
