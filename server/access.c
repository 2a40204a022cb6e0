/*
 * access: Host values are split into a name and a port, the name compared
 * without case and without one trailing dot ("localhost." is localhost).
 */
#include "access.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

/* The longest name a Host may have: DNS's 253, or a bracketed IPv6 address. */
#define ACCESS_NAME_MAX 255

struct access {
    const struct config *config;
    bool loopback;   /* the listen address is */
    bool check_host; /* Host is checked */
    bool any_host;   /* "*" is an --allowed-host */
    bool any_origin; /* "*" is a --cors-origin */
};

int access_new(const struct config *config, bool loopback, struct access **out, struct err *err)
{
    struct access *access = calloc(1, sizeof *access);
    if (access == NULL)
        return err_nomem(err);
    access->config = config;
    access->loopback = loopback;
    for (size_t i = 0; i < config->allowed_host_count; i++)
        access->any_host |= strcmp(config->allowed_hosts[i], "*") == 0;
    for (size_t i = 0; i < config->cors_origin_count; i++)
        access->any_origin |= strcmp(config->cors_origins[i], "*") == 0;
    access->check_host = !access->any_host && (loopback || config->allowed_host_count > 0);
    *out = access;
    return 0;
}

void access_free(struct access *access)
{
    free(access);
}

bool access_checks_host(const struct access *access)
{
    return access->check_host;
}

bool access_has_cors(const struct access *access)
{
    return access->config->cors_origin_count > 0;
}

static bool is_name_char(char c)
{
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '-' ||
           c == '.' || c == '_' || c == '~';
}

enum literal { NOT_LITERAL, LITERAL_LOOPBACK, LITERAL_OTHER };

/* Whether `name` (a Host's name part, IPv6 in brackets) is an IP address, and a loopback one. */
static enum literal literal_kind(const char *name)
{
    struct in_addr v4;
    struct in6_addr v6;
    char inner[ACCESS_NAME_MAX + 1];
    size_t len = strlen(name);
    if (name[0] == '[' && len >= 2) {
        memcpy(inner, name + 1, len - 2);
        inner[len - 2] = '\0';
        if (inet_pton(AF_INET6, inner, &v6) != 1)
            return NOT_LITERAL;
        bool loop =
            IN6_IS_ADDR_LOOPBACK(&v6) || (IN6_IS_ADDR_V4MAPPED(&v6) && v6.s6_addr[12] == 127);
        return loop ? LITERAL_LOOPBACK : LITERAL_OTHER;
    }
    if (inet_pton(AF_INET, name, &v4) != 1)
        return NOT_LITERAL;
    return (ntohl(v4.s_addr) >> 24) == 127 ? LITERAL_LOOPBACK : LITERAL_OTHER;
}

/*
 * Splits a Host value into its name (lower case, one trailing dot off) and
 * checks its syntax: uri-host [ ":" port ], the host a name of URL
 * characters, a dotted IPv4 address or an IPv6 address in brackets.
 * Returns false when it is not one.
 */
static bool host_name(const char *host, char name[ACCESS_NAME_MAX + 1])
{
    const char *end;
    if (host[0] == '[') {
        end = strchr(host, ']');
        if (end == NULL)
            return false;
        end++;
    } else {
        end = host;
        while (is_name_char(*end))
            end++;
    }
    size_t len = (size_t)(end - host);
    if (len == 0 || len > ACCESS_NAME_MAX)
        return false;
    if (*end == ':') {
        const char *port = end + 1;
        size_t digits = strspn(port, "0123456789");
        if (port[digits] != '\0' || digits > 5)
            return false;
    } else if (*end != '\0') {
        return false;
    }
    for (size_t i = 0; i < len; i++)
        name[i] = (char)(host[i] >= 'A' && host[i] <= 'Z' ? host[i] - 'A' + 'a' : host[i]);
    if (len > 1 && name[len - 1] == '.')
        len--;
    name[len] = '\0';
    if (name[0] == '[' && literal_kind(name) == NOT_LITERAL)
        return false;
    return true;
}

/* Whether `name` is the --listen host, which is stored without brackets. */
static bool is_listen_host(const struct access *access, const char *name)
{
    const char *listen = access->config->listen_host;
    if (name[0] == '[') {
        struct in6_addr a, b;
        char inner[ACCESS_NAME_MAX + 1];
        size_t len = strlen(name);
        memcpy(inner, name + 1, len - 2);
        inner[len - 2] = '\0';
        return inet_pton(AF_INET6, inner, &a) == 1 && inet_pton(AF_INET6, listen, &b) == 1 &&
               memcmp(&a, &b, sizeof a) == 0;
    }
    size_t len = strlen(listen);
    if (len > 1 && listen[len - 1] == '.')
        len--;
    return strlen(name) == len && strncasecmp(name, listen, len) == 0;
}

/* Whether `name` is an --allowed-host: equal, or under a ".domain" entry. */
static bool is_allowed(const struct access *access, const char *name)
{
    size_t len = strlen(name);
    for (size_t i = 0; i < access->config->allowed_host_count; i++) {
        const char *entry = access->config->allowed_hosts[i];
        if (strcmp(entry, name) == 0)
            return true;
        size_t entry_len = strlen(entry);
        if (entry[0] == '.' &&
            ((len == entry_len - 1 && memcmp(name, entry + 1, len) == 0) ||
             (len > entry_len && memcmp(name + len - entry_len, entry, entry_len) == 0)))
            return true;
    }
    return false;
}

enum access_host access_check_host(const struct access *access, const char *host)
{
    char name[ACCESS_NAME_MAX + 1];
    if (host == NULL)
        return ACCESS_HOST_OK;
    if (!host_name(host, name))
        return ACCESS_HOST_INVALID;
    if (!access->check_host)
        return ACCESS_HOST_OK;
    enum literal kind = literal_kind(name);
    if (strcmp(name, "localhost") == 0 || kind == LITERAL_LOOPBACK ||
        (kind == LITERAL_OTHER && !access->loopback) || is_listen_host(access, name) ||
        is_allowed(access, name))
        return ACCESS_HOST_OK;
    return ACCESS_HOST_UNKNOWN;
}

enum access_origin access_check_origin(const struct access *access, const char *origin,
                                       const char *host)
{
    if (origin == NULL)
        return ACCESS_NO_ORIGIN;
    size_t len = strlen(origin);
    while (len > 0 && (origin[len - 1] == ' ' || origin[len - 1] == '\t'))
        len--;
    /* Sandboxed frames and file: pages, which any site can make, even under "*". */
    if (len == 4 && strncasecmp(origin, "null", 4) == 0)
        return ACCESS_ORIGIN_FOREIGN;
    if (access->any_origin)
        return ACCESS_ORIGIN_LISTED;
    for (size_t i = 0; i < access->config->cors_origin_count; i++) {
        const char *listed = access->config->cors_origins[i];
        if (strlen(listed) == len && strncasecmp(origin, listed, len) == 0)
            return ACCESS_ORIGIN_LISTED;
    }
    /* Browsers leave a default port out of both Origin and Host, so a page
     * of dsond's own has Origin "scheme://" followed by Host exactly. */
    const char *authority = strstr(origin, "://");
    if (access->check_host && host != NULL && authority != NULL &&
        strlen(authority + 3) == strlen(host) && strcasecmp(authority + 3, host) == 0)
        return ACCESS_ORIGIN_SAME;
    return ACCESS_ORIGIN_FOREIGN;
}
