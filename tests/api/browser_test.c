/*
 * browser_test: what a web page can and cannot do with a real dsond.
 * OPTIONS on every route of server/http.c's table (parsed from its source,
 * as openapi_test does) with its Allow; CORS preflights and headers for a
 * --cors-origin; writes carrying another Origin refused (403); Host names
 * that are not dsond's refused (421), so that DNS rebinding cannot reach a
 * loopback cache; --allowed-host and its environment variable.
 */
#define _GNU_SOURCE
#include <arpa/inet.h>
#include <jansson.h>
#include <netinet/in.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <sys/time.h>
#include <unistd.h>

#include "../unit/harness.h"
#include "api_client.h"

#define ROUTE_SOURCE "server/http.c"
#define DEMO_FILE    "deploy/demo/DemoFigure.dsf"
#define DEMO_URL     "/v1/files/data/dsond/Demo/DemoFigure.dsf"
#define APP          "http://app.example"
#define OTHER_APP    "https://other.example:8443"
#define EVIL         "http://evil.example"

#define CHECK_CODE(r, expected)                                                                    \
    CHECK_MSG((r).json != NULL && api_json_str((r).json, "code") != NULL &&                        \
                  strcmp(api_json_str((r).json, "code"), (expected)) == 0,                         \
              "%s: expected code %s, got %s", #r, (expected), api_describe(&(r)))

static char *demo(size_t *len)
{
    char *figure = harness_read_file(DEMO_FILE, len);
    if (figure == NULL)
        harness_fail(__FILE__, __LINE__, "cannot read %s", DEMO_FILE);
    return figure;
}

/* A request with up to four extra header lines (NULL ends them). */
static void ask(const struct api_server *server, const char *method, const char *path,
                const void *body, size_t len, const char *h1, const char *h2, const char *h3,
                struct api_response *out)
{
    const char *headers[4] = {h1, h1 != NULL ? h2 : NULL, h1 != NULL && h2 != NULL ? h3 : NULL,
                              NULL};
    api_request(server, method, path, body, len, headers, out);
}

static void header_of(const struct api_response *r, const char *name, char *out, size_t size)
{
    if (!api_response_header(r, name, out, size))
        snprintf(out, size, "(none)");
}

static bool has_header(const struct api_response *r, const char *name)
{
    char ignored[8];
    return api_response_header(r, name, ignored, sizeof ignored);
}

/* Whether the cache has a file at content path `path` (a URL under /v1/files). */
static bool stored(const struct api_server *server, const char *url)
{
    struct api_response r;
    api_get(server, url, &r);
    bool found = r.status == 200;
    api_response_free(&r);
    return found;
}

/* ---- the route table ---- */

struct route {
    char pattern[128];
    char method[16];
    bool prefix;
};

/* The entries of `static const struct route routes[]` in server/http.c. */
static size_t parse_routes(struct route *out, size_t max)
{
    char *text = harness_read_file(ROUTE_SOURCE, NULL);
    size_t count = 0;
    if (text == NULL) {
        harness_fail(__FILE__, __LINE__, "cannot read %s", ROUTE_SOURCE);
        return 0;
    }
    const char *at = strstr(text, "static const struct route routes[]");
    const char *end = at != NULL ? strstr(at, "\n};") : NULL;
    for (const char *p = at; p != NULL && p < end && count < max;) {
        p = strstr(p, "\n    {\"");
        if (p == NULL || p > end)
            break;
        p += 6;
        const char *close = strchr(p + 1, '"');
        const char *kind = close != NULL ? strstr(close, "ROUTE_") : NULL;
        const char *method = kind != NULL ? strchr(kind, '"') : NULL;
        const char *method_end = method != NULL ? strchr(method + 1, '"') : NULL;
        if (method_end == NULL)
            break;
        snprintf(out[count].pattern, sizeof out[count].pattern, "%.*s", (int)(close - p - 1),
                 p + 1);
        snprintf(out[count].method, sizeof out[count].method, "%.*s",
                 (int)(method_end - method - 1), method + 1);
        out[count].prefix = strncmp(kind, "ROUTE_PREFIX", 12) == 0;
        count++;
        p = method_end;
    }
    free(text);
    CHECK_MSG(count > 5, "%zu routes found in %s", count, ROUTE_SOURCE);
    return count;
}

TEST(options_answers_every_route_with_its_methods)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    struct route routes[128];
    size_t count = parse_routes(routes, 128);
    size_t checked = 0;
    for (size_t i = 0; i < count; i++) {
        bool seen = false;
        for (size_t j = 0; j < i; j++)
            seen |= strcmp(routes[j].pattern, routes[i].pattern) == 0;
        if (seen)
            continue;
        /* What the table says the path takes, in its order, HEAD after GET. */
        char expected[160] = "";
        for (size_t j = i; j < count; j++) {
            if (strcmp(routes[j].pattern, routes[i].pattern) != 0)
                continue;
            size_t used = strlen(expected);
            snprintf(expected + used, sizeof expected - used, "%s%s%s", used > 0 ? ", " : "",
                     routes[j].method, strcmp(routes[j].method, "GET") == 0 ? ", HEAD" : "");
        }
        strcat(expected, ", OPTIONS");
        char path[200];
        snprintf(path, sizeof path, "%s%s", routes[i].pattern,
                 routes[i].prefix ? "data/dsond/Demo/DemoFigure.dsf" : "");
        struct api_response r;
        api_request(&s, "OPTIONS", path, NULL, 0, NULL, &r);
        char allow[200];
        header_of(&r, "Allow", allow, sizeof allow);
        CHECK_MSG(r.status == 204 && r.body_len == 0, "OPTIONS %s: %s", path, api_describe(&r));
        CHECK_MSG(strcmp(allow, expected) == 0,
                  "OPTIONS %s: Allow \"%s\", the route table says "
                  "\"%s\"",
                  path, allow, expected);
        CHECK_MSG(!has_header(&r, "Access-Control-Allow-Origin"),
                  "OPTIONS %s without Origin has "
                  "CORS headers",
                  path);
        api_response_free(&r);
        /* And a method the path does not take names the same list. */
        api_request(&s, "PATCH", path, NULL, 0, NULL, &r);
        header_of(&r, "Allow", allow, sizeof allow);
        CHECK_MSG(r.status == 405 && strcmp(allow, expected) == 0, "PATCH %s: Allow \"%s\", %s",
                  path, allow, api_describe(&r));
        api_response_free(&r);
        checked++;
    }
    printf("# %zu route paths answered OPTIONS\n", checked);
    struct api_response r;
    api_request(&s, "OPTIONS", "/no/such/route", NULL, 0, NULL, &r);
    CHECK_STATUS(r, 404);
    CHECK_CODE(r, "route-not-found");
    api_response_free(&r);
    api_server_cleanup(&s);
}

/* OPTIONS *, the server as a whole, over a raw socket (curl sends a path). */
TEST(options_star_lists_every_method)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    struct sockaddr_in address = {.sin_family = AF_INET, .sin_port = htons((uint16_t)s.port)};
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    struct timeval timeout = {5, 0};
    setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
    char answer[2048] = "";
    if (connect(fd, (struct sockaddr *)&address, sizeof address) == 0) {
        static const char request[] = "OPTIONS * HTTP/1.1\r\nHost: localhost\r\nConnection: "
                                      "close\r\n\r\n";
        CHECK(write(fd, request, sizeof request - 1) == (ssize_t)(sizeof request - 1));
        size_t got = 0;
        ssize_t n;
        while (got + 1 < sizeof answer && (n = read(fd, answer + got, sizeof answer - 1 - got)) > 0)
            got += (size_t)n;
        answer[got] = '\0';
    }
    close(fd);
    CHECK_MSG(strncmp(answer, "HTTP/1.1 204", 12) == 0 &&
                  strcasestr(answer, "\r\nAllow: GET, HEAD, POST, PUT, DELETE, OPTIONS\r\n") !=
                      NULL,
              "OPTIONS *: %s", answer);
    api_server_cleanup(&s);
}

/* ---- CORS ---- */

TEST(a_cors_origin_gets_preflights_and_headers)
{
    struct api_server s;
    static const char *const args[] = {"--cors-origin", APP, "--cors-origin", OTHER_APP, NULL};
    if (!api_start(&s, args))
        return;
    struct api_response r;
    char value[300];
    /* The preflight of a conditional PUT with a token, from the app. */
    ask(&s, "OPTIONS", DEMO_URL, NULL, 0, "Origin: " APP, "Access-Control-Request-Method: PUT",
        "Access-Control-Request-Headers: authorization, content-type, if-match", &r);
    CHECK_STATUS(r, 204);
    header_of(&r, "Access-Control-Allow-Origin", value, sizeof value);
    CHECK_STR(value, APP);
    header_of(&r, "Access-Control-Allow-Methods", value, sizeof value);
    CHECK_MSG(strstr(value, "PUT") != NULL && strstr(value, "DELETE") != NULL, "Allow-Methods %s",
              value);
    header_of(&r, "Access-Control-Allow-Headers", value, sizeof value);
    static const char *const asked[] = {
        "Authorization",    "Content-Type", "If-Match", "If-None-Match",
        "Content-Encoding", "X-Request-ID", NULL};
    for (int i = 0; asked[i] != NULL; i++)
        CHECK_MSG(strcasestr(value, asked[i]) != NULL, "Allow-Headers %s lacks %s", value,
                  asked[i]);
    header_of(&r, "Access-Control-Max-Age", value, sizeof value);
    CHECK_MSG(atoi(value) > 0, "Max-Age %s", value);
    header_of(&r, "Vary", value, sizeof value);
    CHECK_MSG(strstr(value, "Origin") != NULL, "Vary %s", value);
    CHECK(!has_header(&r, "Access-Control-Allow-Credentials"));
    api_response_free(&r);
    /* Origins compare without case, and exactly otherwise. */
    ask(&s, "OPTIONS", "/v1/transforms", NULL, 0, "Origin: HTTPS://OTHER.example:8443",
        "Access-Control-Request-Method: POST", NULL, &r);
    CHECK_STATUS(r, 204);
    header_of(&r, "Access-Control-Allow-Origin", value, sizeof value);
    CHECK_STR(value, "HTTPS://OTHER.example:8443");
    api_response_free(&r);
    static const char *const strangers[] = {"Origin: " EVIL,
                                            "Origin: http://app.example:8080",
                                            "Origin: https://app.example",
                                            "Origin: http://app.example.evil.example",
                                            "Origin: null",
                                            NULL};
    for (int i = 0; strangers[i] != NULL; i++) {
        ask(&s, "OPTIONS", DEMO_URL, NULL, 0, strangers[i], "Access-Control-Request-Method: PUT",
            NULL, &r);
        CHECK_MSG(r.status == 403, "preflight with %s: %s", strangers[i], api_describe(&r));
        CHECK_CODE(r, "origin-not-allowed");
        CHECK(!has_header(&r, "Access-Control-Allow-Origin"));
        api_response_free(&r);
    }
    /* The app's requests: CORS headers, the headers it needs exposed. */
    size_t len = 0;
    char *figure = demo(&len);
    ask(&s, "PUT", DEMO_URL, figure, len, "Origin: " APP, NULL, NULL, &r);
    CHECK_STATUS(r, 201);
    header_of(&r, "Access-Control-Allow-Origin", value, sizeof value);
    CHECK_STR(value, APP);
    header_of(&r, "Access-Control-Expose-Headers", value, sizeof value);
    static const char *const exposed[] = {"ETag", "Location", "X-Request-ID", NULL};
    for (int i = 0; exposed[i] != NULL; i++)
        CHECK_MSG(strstr(value, exposed[i]) != NULL, "Expose-Headers %s lacks %s", value,
                  exposed[i]);
    header_of(&r, "Vary", value, sizeof value);
    CHECK_MSG(strstr(value, "Origin") != NULL && strstr(value, "Accept-Encoding") != NULL,
              "Vary %s", value);
    api_response_free(&r);
    /* Errors too, so that the page can read them. */
    ask(&s, "GET", "/v1/files/data/none.dsf", NULL, 0, "Origin: " APP, NULL, NULL, &r);
    CHECK_STATUS(r, 404);
    header_of(&r, "Access-Control-Allow-Origin", value, sizeof value);
    CHECK_STR(value, APP);
    api_response_free(&r);
    /* Other origins read what any client may (no CORS headers: the browser
     * keeps the answer from the page), and may not write. */
    ask(&s, "GET", "/v1/files", NULL, 0, "Origin: " EVIL, NULL, NULL, &r);
    CHECK_STATUS(r, 200);
    CHECK(!has_header(&r, "Access-Control-Allow-Origin"));
    header_of(&r, "Vary", value, sizeof value);
    CHECK_MSG(strstr(value, "Origin") != NULL, "Vary %s", value);
    api_response_free(&r);
    ask(&s, "PUT", "/v1/files/data/dsond/Demo/Evil.dsf", figure, len, "Origin: " EVIL, NULL, NULL,
        &r);
    CHECK_STATUS(r, 403);
    CHECK_CODE(r, "origin-not-allowed");
    api_response_free(&r);
    CHECK(!stored(&s, "/v1/files/data/dsond/Demo/Evil.dsf"));
    ask(&s, "DELETE", DEMO_URL, NULL, 0, "Origin: " EVIL, NULL, NULL, &r);
    CHECK_STATUS(r, 403);
    api_response_free(&r);
    CHECK(stored(&s, DEMO_URL));
    ask(&s, "DELETE", DEMO_URL, NULL, 0, "Origin: " OTHER_APP, NULL, NULL, &r);
    CHECK_STATUS(r, 200);
    api_response_free(&r);
    free(figure);
    api_server_cleanup(&s);
}

TEST(without_cors_a_page_cannot_write)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    size_t len = 0;
    char *figure = demo(&len);
    struct api_response r;
    char value[200], own[100];
    snprintf(own, sizeof own, "Origin: http://127.0.0.1:%d", s.port);
    /* What any page could send a loopback cache: a form's POST, a fetch
     * without preflight, a write with the page's Origin. */
    static const struct {
        const char *method, *path, *type;
    } writes[] = {
        {"POST", "/v1/files", "Content-Type: text/plain"},
        {"POST", "/v1/files", "Content-Type: application/x-www-form-urlencoded"},
        {"POST", "/v1/files", "Content-Type: application/json"},
        {"PUT", DEMO_URL, "Content-Type: application/octet-stream"},
        {"DELETE", DEMO_URL, "Content-Type: application/octet-stream"},
        {"POST", "/v1/scan", "Content-Type: text/plain"},
        {"POST", "/v1/bundles", "Content-Type: application/zip"},
    };
    static const char *const origins[] = {"Origin: " EVIL, "Origin: null",
                                          "Origin: http://localhost:1", NULL};
    for (size_t i = 0; i < sizeof writes / sizeof writes[0]; i++) {
        for (int o = 0; origins[o] != NULL; o++) {
            ask(&s, writes[i].method, writes[i].path, figure, len, origins[o], writes[i].type, NULL,
                &r);
            CHECK_MSG(r.status == 403, "%s %s with %s: %s", writes[i].method, writes[i].path,
                      origins[o], api_describe(&r));
            CHECK_CODE(r, "origin-not-allowed");
            CHECK(!has_header(&r, "Access-Control-Allow-Origin"));
            api_response_free(&r);
        }
    }
    CHECK(!stored(&s, DEMO_URL));
    /* A page dsond itself serves is of dsond's origin, which may write. */
    ask(&s, "PUT", DEMO_URL, figure, len, own, NULL, NULL, &r);
    CHECK_STATUS(r, 201);
    CHECK(!has_header(&r, "Access-Control-Allow-Origin"));
    header_of(&r, "Vary", value, sizeof value);
    CHECK_STR(value, "Accept-Encoding");
    api_response_free(&r);
    /* Reads are open to any page, which only its browser keeps it from reading. */
    ask(&s, "GET", DEMO_URL, NULL, 0, "Origin: " EVIL, NULL, NULL, &r);
    CHECK_STATUS(r, 200);
    api_response_free(&r);
    /* A query is no write, whatever Origin it has. */
    static const char query[] = "{\"nodes\": [\"/data/dsond/Demo/DemoFigure.dsf#head\"]}";
    ask(&s, "POST", "/v1/transforms", query, strlen(query), "Origin: " EVIL,
        "Content-Type: text/plain", NULL, &r);
    CHECK_STATUS(r, 200);
    api_response_free(&r);
    ask(&s, "DELETE", DEMO_URL, NULL, 0, "Origin: " EVIL, NULL, NULL, &r);
    CHECK_STATUS(r, 403);
    api_response_free(&r);
    CHECK(stored(&s, DEMO_URL));
    api_server_cleanup(&s);
    free(figure);

    /* --cors-origin '*' lets every origin in, writes too (the token still applies). */
    static const char *const any[] = {"--cors-origin", "*", NULL};
    if (!api_start(&s, any))
        return;
    figure = demo(&len);
    ask(&s, "PUT", DEMO_URL, figure, len, "Origin: " EVIL, NULL, NULL, &r);
    CHECK_STATUS(r, 201);
    header_of(&r, "Access-Control-Allow-Origin", value, sizeof value);
    CHECK_STR(value, EVIL);
    api_response_free(&r);
    /* Not even "*" lets in the origin any site can give a frame of its own. */
    ask(&s, "DELETE", DEMO_URL, NULL, 0, "Origin: null", NULL, NULL, &r);
    CHECK_STATUS(r, 403);
    CHECK(!has_header(&r, "Access-Control-Allow-Origin"));
    api_response_free(&r);
    free(figure);
    api_server_cleanup(&s);
}

/* ---- Host ---- */

/* One GET /healthz with the raw `host_lines` ("Host: x\r\n"...), over a socket; the status. */
static int raw_status(const struct api_server *server, const char *host_lines)
{
    int fd = socket(AF_INET, SOCK_STREAM, 0);
    struct sockaddr_in address = {.sin_family = AF_INET, .sin_port = htons((uint16_t)server->port)};
    address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    struct timeval timeout = {5, 0};
    setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &timeout, sizeof timeout);
    int status = 0;
    if (connect(fd, (struct sockaddr *)&address, sizeof address) == 0) {
        char request[512], answer[64] = "";
        int n = snprintf(request, sizeof request,
                         "GET /healthz HTTP/1.1\r\n%sConnection: close\r\n\r\n", host_lines);
        if (write(fd, request, (size_t)n) == n && read(fd, answer, sizeof answer - 1) > 12)
            status = atoi(answer + 9);
    }
    close(fd);
    return status;
}

TEST(a_loopback_cache_answers_only_its_own_names)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    char own[64], own_v6[64], own_upper[64];
    snprintf(own, sizeof own, "127.0.0.1:%d", s.port);
    snprintf(own_v6, sizeof own_v6, "[::1]:%d", s.port);
    snprintf(own_upper, sizeof own_upper, "LOCALHOST:%d", s.port);
    const struct {
        const char *host;
        long status;
    } cases[] = {
        {own, 200},
        {own_v6, 200},
        {own_upper, 200},
        {"localhost", 200},
        {"localhost.", 200},
        {"localhost:1", 200}, /* ports are not compared (ssh -L, docker -p) */
        {"127.1.2.3", 200},
        {"[::ffff:127.0.0.1]", 200},
        {"evil.example", 421},
        {"evil.example:8080", 421},
        {"localhost.evil.example", 421},
        {"127.0.0.1.nip.io", 421},
        {"10.0.0.1", 421}, /* not an address this listener has */
        {"[2001:db8::1]:80", 421},
        {"a b", 400},
        {"a/b", 400},
        {"[::1", 400},
        {"[not-v6]", 400},
        {"localhost:80x", 400},
        {"user@localhost", 400},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char line[200];
        snprintf(line, sizeof line, "Host: %s", cases[i].host);
        struct api_response r;
        ask(&s, "GET", "/v1/files", NULL, 0, line, NULL, NULL, &r);
        CHECK_MSG(r.status == cases[i].status, "Host %s: %s", cases[i].host, api_describe(&r));
        if (cases[i].status == 421)
            CHECK_CODE(r, "misdirected-host");
        if (cases[i].status == 400)
            CHECK_CODE(r, "invalid-host");
        api_response_free(&r);
    }
    /* A rebinding page: its own name in Host and Origin, same-origin to the
     * browser; refused before anything else, probes and writes alike. */
    size_t len = 0;
    char *figure = demo(&len);
    struct api_response r;
    ask(&s, "PUT", DEMO_URL, figure, len, "Host: rebind.evil.example",
        "Origin: "
        "http://rebind.evil.example",
        NULL, &r);
    CHECK_STATUS(r, 421);
    api_response_free(&r);
    ask(&s, "OPTIONS", DEMO_URL, NULL, 0, "Host: rebind.evil.example", NULL, NULL, &r);
    CHECK_STATUS(r, 421);
    api_response_free(&r);
    ask(&s, "GET", "/healthz", NULL, 0, "Host: rebind.evil.example", NULL, NULL, &r);
    CHECK_STATUS(r, 421);
    api_response_free(&r);
    CHECK(!stored(&s, DEMO_URL));
    /* One Host, as RFC 9112 wants; HTTP/1.0 may have none. */
    CHECK_INT(raw_status(&s, "Host: localhost\r\nHost: localhost\r\n"), 400);
    CHECK_INT(raw_status(&s, "Host: localhost\r\n"), 200);
    free(figure);
    api_server_cleanup(&s);
}

TEST(allowed_hosts_add_names_and_check_beyond_loopback)
{
    struct api_server s;
    static const char *const args[] = {"--allowed-host", "dsond.internal", "--allowed-host",
                                       ".svc.cluster.local", NULL};
    if (!api_start(&s, args))
        return;
    static const struct {
        const char *host;
        long status;
    } named[] = {
        {"dsond.internal", 200},
        {"DSOND.Internal:80", 200},
        {"x.dsond.internal", 421},
        {"svc.cluster.local", 200},
        {"dsond.ns.svc.cluster.local", 200},
        {"evilsvc.cluster.local", 421},
        {"localhost", 200},
        {"evil.example", 421},
    };
    for (size_t i = 0; i < sizeof named / sizeof named[0]; i++) {
        char line[200];
        snprintf(line, sizeof line, "Host: %s", named[i].host);
        struct api_response r;
        ask(&s, "GET", "/healthz", NULL, 0, line, NULL, NULL, &r);
        CHECK_MSG(r.status == named[i].status, "Host %s: %s", named[i].host, api_describe(&r));
        api_response_free(&r);
    }
    api_server_cleanup(&s);

    /* Beyond loopback (a container's 0.0.0.0) no name is checked unless
     * --allowed-host is given: Service and ingress names are not dsond's to know. */
    static const char *const wide[] = {"--listen", "0.0.0.0:0", "--allow-anonymous-writes", NULL};
    if (!api_start(&s, wide))
        return;
    struct api_response r;
    ask(&s, "GET", "/healthz", NULL, 0, "Host: dsond.default.svc.cluster.local", NULL, NULL, &r);
    CHECK_STATUS(r, 200);
    api_response_free(&r);
    ask(&s, "GET", "/healthz", NULL, 0, "Host: anything.example:80", NULL, NULL, &r);
    CHECK_STATUS(r, 200);
    api_response_free(&r);
    /* Not checked, Host cannot vouch for an Origin: a page of any name
     * writes only as a --cors-origin. */
    size_t len = 0;
    char *figure = demo(&len);
    ask(&s, "PUT", DEMO_URL, figure, len, "Host: rebind.evil.example",
        "Origin: http://rebind.evil.example", NULL, &r);
    CHECK_STATUS(r, 403);
    CHECK_CODE(r, "origin-not-allowed");
    api_response_free(&r);
    api_server_cleanup(&s);

    /* Given, from the environment (comma-separated), it applies there too;
     * IP addresses pass (a pod's probes use its IP), names must be listed. */
    setenv("DSOND_ALLOWED_HOSTS", "dsond.example, .corp.example", 1);
    setenv("DSOND_CORS_ORIGINS", "https://app.corp.example , " APP, 1);
    bool started = api_start(&s, wide);
    unsetenv("DSOND_ALLOWED_HOSTS");
    unsetenv("DSOND_CORS_ORIGINS");
    if (!started) {
        free(figure);
        return;
    }
    static const struct {
        const char *host;
        long status;
    } listed[] = {
        {"dsond.example", 200},   {"api.corp.example:443", 200},
        {"10.244.1.7:8080", 200}, {"[fd00::7]:8080", 200},
        {"localhost", 200},       {"other.example", 421},
    };
    for (size_t i = 0; i < sizeof listed / sizeof listed[0]; i++) {
        char line[200];
        snprintf(line, sizeof line, "Host: %s", listed[i].host);
        ask(&s, "GET", "/healthz", NULL, 0, line, NULL, NULL, &r);
        CHECK_MSG(r.status == listed[i].status, "Host %s: %s", listed[i].host, api_describe(&r));
        api_response_free(&r);
    }
    char value[200];
    ask(&s, "GET", "/healthz", NULL, 0, "Origin: " APP, NULL, NULL, &r);
    header_of(&r, "Access-Control-Allow-Origin", value, sizeof value);
    CHECK_STR(value, APP);
    api_response_free(&r);
    ask(&s, "GET", "/healthz", NULL, 0, "Origin: https://app.corp.example", NULL, NULL, &r);
    header_of(&r, "Access-Control-Allow-Origin", value, sizeof value);
    CHECK_STR(value, "https://app.corp.example");
    api_response_free(&r);
    api_server_cleanup(&s);

    /* "*" accepts any name, on loopback too. */
    static const char *const any[] = {"--allowed-host", "*", NULL};
    if (api_start(&s, any)) {
        ask(&s, "GET", "/healthz", NULL, 0, "Host: whatever.example", NULL, NULL, &r);
        CHECK_STATUS(r, 200);
        api_response_free(&r);
        api_server_cleanup(&s);
    }
    free(figure);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "browser");
}
