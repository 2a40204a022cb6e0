/*
 * negotiation_test: what a request accepts and what it sends, against a
 * real dsond: compressed answers (Accept-Encoding with q-values, a tag per
 * coding, 304s per coding, HEAD, /metrics), Accept that excludes JSON
 * (406), the Content-Type a write needs (415), and request bodies that are
 * compressed (Content-Encoding, and gzip bodies of POST /v1/transforms
 * within --max-inflated-bytes).
 */
#include <jansson.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <zlib.h>

#include "../unit/harness.h"
#include "api_client.h"

#define DEMO_FILE "deploy/demo/DemoFigure.dsf"
#define DEMO_URL  "/v1/files/data/dsond/Demo/DemoFigure.dsf"
#define NODES_URL DEMO_URL "/nodes"
#define FIGURE_QUERY                                                                               \
    "/v1/transforms?figure=%2Fdata%2Fdsond%2FDemo%2FDemoFigure.dsf%23DemoFigure"                   \
    "&l_upperarm%3Frotation%2Fz=45"
#define TRANSFORM_BODY                                                                             \
    "{\"figure\": \"/data/dsond/Demo/DemoFigure.dsf#DemoFigure\", \"channels\": "                  \
    "{\"l_upperarm?rotation/z\": 45}}"

#define CHECK_CODE(r, expected)                                                                    \
    CHECK_MSG((r).json != NULL && api_json_str((r).json, "code") != NULL &&                        \
                  strcmp(api_json_str((r).json, "code"), (expected)) == 0,                         \
              "%s: expected code %s, got %s", #r, (expected), api_describe(&(r)))

/* Starts a server and PUTs the demo figure into it. */
static bool start_with_demo(struct api_server *server, const char *const *args)
{
    if (!api_start(server, args))
        return false;
    size_t len = 0;
    char *figure = harness_read_file(DEMO_FILE, &len);
    struct api_response r;
    api_put(server, DEMO_URL, figure, len, &r);
    CHECK_STATUS(r, 201);
    api_response_free(&r);
    free(figure);
    return figure != NULL;
}

/* One GET (or HEAD) with `accept_encoding` (NULL: none) and an optional extra header. */
static void get_coded(const struct api_server *server, const char *method, const char *path,
                      const char *accept_encoding, const char *extra, struct api_response *out)
{
    char line[300];
    const char *headers[3] = {NULL, NULL, NULL};
    int n = 0;
    if (accept_encoding != NULL) {
        snprintf(line, sizeof line, "Accept-Encoding: %s", accept_encoding);
        headers[n++] = line;
    }
    if (extra != NULL)
        headers[n++] = extra;
    api_request(server, method, path, NULL, 0, headers, out);
}

/* The body of `r` inflated (gzip or zlib, told by zlib from the header); new, or NULL. */
static char *inflated(const struct api_response *r, size_t *len)
{
    z_stream zs;
    memset(&zs, 0, sizeof zs);
    if (inflateInit2(&zs, 15 + 32) != Z_OK)
        return NULL;
    size_t cap = r->body_len * 20 + 4096;
    char *out = malloc(cap + 1);
    zs.next_in = (Bytef *)(uintptr_t)r->body;
    zs.avail_in = (uInt)r->body_len;
    zs.next_out = (Bytef *)out;
    zs.avail_out = (uInt)cap;
    int rc = inflate(&zs, Z_FINISH);
    *len = cap - zs.avail_out;
    inflateEnd(&zs);
    if (rc != Z_STREAM_END) {
        free(out);
        return NULL;
    }
    out[*len] = '\0';
    return out;
}

static void header_of(const struct api_response *r, const char *name, char *out, size_t size)
{
    if (!api_response_header(r, name, out, size))
        snprintf(out, size, "(none)");
}

/* Whether the body of `r` starts like a gzip (1f 8b) or a zlib (78 xx) stream. */
static bool looks_gzip(const struct api_response *r)
{
    return r->body_len > 2 && (unsigned char)r->body[0] == 0x1f &&
           (unsigned char)r->body[1] == 0x8b;
}

static bool looks_zlib(const struct api_response *r)
{
    return r->body_len > 2 && (unsigned char)r->body[0] == 0x78 &&
           (((unsigned char)r->body[0] << 8) | (unsigned char)r->body[1]) % 31 == 0;
}

/* ---- compressed answers ---- */

TEST(answers_past_a_kilobyte_are_compressed_to_the_same_bytes)
{
    struct api_server s;
    if (!start_with_demo(&s, NULL))
        return;
    static const char *const paths[] = {NODES_URL, FIGURE_QUERY, DEMO_URL, NULL};
    for (int i = 0; paths[i] != NULL; i++) {
        struct api_response plain, gz, zl;
        char etag_plain[200], etag_gz[200], etag_zl[200], coding[100], vary[200];
        get_coded(&s, "GET", paths[i], NULL, NULL, &plain);
        CHECK_STATUS(plain, 200);
        header_of(&plain, "ETag", etag_plain, sizeof etag_plain);
        header_of(&plain, "Vary", vary, sizeof vary);
        CHECK_MSG(strstr(vary, "Accept-Encoding") != NULL, "%s: Vary %s", paths[i], vary);
        CHECK_MSG(!api_response_header(&plain, "Content-Encoding", coding, sizeof coding),
                  "%s without Accept-Encoding: Content-Encoding %s", paths[i], coding);
        bool big = plain.body_len >= 1024;

        get_coded(&s, "GET", paths[i], "gzip", NULL, &gz);
        CHECK_STATUS(gz, 200);
        header_of(&gz, "ETag", etag_gz, sizeof etag_gz);
        header_of(&gz, "Vary", vary, sizeof vary);
        CHECK_MSG(strstr(vary, "Accept-Encoding") != NULL, "%s gzip: Vary %s", paths[i], vary);
        get_coded(&s, "GET", paths[i], "deflate", NULL, &zl);
        CHECK_STATUS(zl, 200);
        header_of(&zl, "ETag", etag_zl, sizeof etag_zl);
        if (big) {
            header_of(&gz, "Content-Encoding", coding, sizeof coding);
            CHECK_MSG(strcmp(coding, "gzip") == 0 && looks_gzip(&gz),
                      "%s (%zu bytes): Content-Encoding %s", paths[i], plain.body_len, coding);
            CHECK_MSG(gz.body_len < plain.body_len / 2, "%s: %zu bytes gzipped from %zu", paths[i],
                      gz.body_len, plain.body_len);
            header_of(&zl, "Content-Encoding", coding, sizeof coding);
            CHECK_MSG(strcmp(coding, "deflate") == 0 && looks_zlib(&zl),
                      "%s deflate: Content-Encoding %s", paths[i], coding);
            size_t len = 0;
            char *text = inflated(&gz, &len);
            CHECK_MSG(text != NULL && len == plain.body_len && memcmp(text, plain.body, len) == 0,
                      "%s: the gzip answer does not inflate to the plain one", paths[i]);
            free(text);
            text = inflated(&zl, &len);
            CHECK_MSG(text != NULL && len == plain.body_len && memcmp(text, plain.body, len) == 0,
                      "%s: the deflate answer does not inflate to the plain one", paths[i]);
            free(text);
            /* Each coding its own tag: the plain tag's hash, then the coding. */
            char expected[220];
            snprintf(expected, sizeof expected, "%.*s-gzip\"", (int)strlen(etag_plain) - 1,
                     etag_plain);
            CHECK_STR(etag_gz, expected);
            snprintf(expected, sizeof expected, "%.*s-deflate\"", (int)strlen(etag_plain) - 1,
                     etag_plain);
            CHECK_STR(etag_zl, expected);
        } else {
            CHECK_MSG(gz.body_len == plain.body_len && !looks_gzip(&gz),
                      "%s: a %zu-byte answer "
                      "was compressed",
                      paths[i], plain.body_len);
            CHECK_STR(etag_gz, etag_plain);
        }
        /* Compression is deterministic: the same answer, the same bytes. */
        struct api_response again;
        get_coded(&s, "GET", paths[i], "gzip", NULL, &again);
        CHECK_MSG(again.body_len == gz.body_len && memcmp(again.body, gz.body, gz.body_len) == 0,
                  "%s: two gzip answers differ", paths[i]);
        api_response_free(&again);
        api_response_free(&plain);
        api_response_free(&gz);
        api_response_free(&zl);
    }
    /* What is small stays plain whatever is accepted; Vary says it could differ. */
    struct api_response r;
    get_coded(&s, "GET", "/healthz", "gzip, deflate", NULL, &r);
    char coding[100], vary[100];
    CHECK_STATUS(r, 200);
    CHECK(!api_response_header(&r, "Content-Encoding", coding, sizeof coding));
    CHECK(r.json != NULL);
    header_of(&r, "Vary", vary, sizeof vary);
    CHECK_MSG(strstr(vary, "Accept-Encoding") != NULL, "/healthz: Vary %s", vary);
    api_response_free(&r);
    api_server_cleanup(&s);
}

TEST(q_values_choose_the_coding)
{
    struct api_server s;
    if (!start_with_demo(&s, NULL))
        return;
    static const struct {
        const char *accept;
        const char *coding; /* NULL: identity */
    } cases[] = {
        {"gzip", "gzip"},
        {"GZIP", "gzip"},
        {"x-gzip", "gzip"},
        {"deflate", "deflate"},
        {"gzip, deflate, br", "gzip"},
        {"deflate, gzip", "gzip"},
        {"gzip;q=0.5, deflate;q=0.8", "deflate"},
        {"gzip;q=0, deflate", "deflate"},
        {"gzip;q=0.000, deflate;q=0.001", "deflate"},
        {"gzip;q=0.5, identity", NULL},
        {"gzip;q=1.0, identity;q=0.9", "gzip"},
        {"*", "gzip"},
        {"*;q=0.3, gzip;q=0", "deflate"},
        {"*;q=0, identity", NULL},
        {"br", NULL},
        {"br, *;q=0.1", "gzip"},
        {"", NULL},
        {"gzip;q=abc", NULL},
        {"identity", NULL},
        {"identity;q=0, deflate", "deflate"},
        {" gzip ; q=0.9 , , deflate;q=0.1", "gzip"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        struct api_response r;
        char coding[100];
        get_coded(&s, "GET", NODES_URL, cases[i].accept, NULL, &r);
        CHECK_MSG(r.status == 200, "Accept-Encoding \"%s\": %s", cases[i].accept, api_describe(&r));
        bool has = api_response_header(&r, "Content-Encoding", coding, sizeof coding);
        if (cases[i].coding == NULL)
            CHECK_MSG(!has && r.json != NULL, "Accept-Encoding \"%s\": Content-Encoding %s",
                      cases[i].accept, has ? coding : "(none)");
        else
            CHECK_MSG(has && strcmp(coding, cases[i].coding) == 0 &&
                          (strcmp(coding, "gzip") == 0 ? looks_gzip(&r) : looks_zlib(&r)),
                      "Accept-Encoding \"%s\": Content-Encoding %s, expected %s", cases[i].accept,
                      has ? coding : "(none)", cases[i].coding);
        api_response_free(&r);
    }
    /* identity refused: even a small answer is compressed, or 406 when
     * nothing dsond has is acceptable. */
    struct api_response r;
    char coding[100];
    get_coded(&s, "GET", "/healthz", "identity;q=0, gzip", NULL, &r);
    CHECK_STATUS(r, 200);
    CHECK(api_response_header(&r, "Content-Encoding", coding, sizeof coding) &&
          strcmp(coding, "gzip") == 0 && looks_gzip(&r));
    api_response_free(&r);
    static const char *const refused[] = {"identity;q=0", "*;q=0", "br, identity;q=0",
                                          "gzip;q=0, deflate;q=0, identity;q=0", NULL};
    for (int i = 0; refused[i] != NULL; i++) {
        get_coded(&s, "GET", NODES_URL, refused[i], NULL, &r);
        CHECK_MSG(r.status == 406, "Accept-Encoding \"%s\": %s", refused[i], api_describe(&r));
        CHECK_CODE(r, "not-acceptable");
        api_response_free(&r);
    }
    api_server_cleanup(&s);
}

TEST(not_modified_holds_per_coding)
{
    struct api_server s;
    if (!start_with_demo(&s, NULL))
        return;
    static const char *const paths[] = {NODES_URL, FIGURE_QUERY, NULL};
    for (int i = 0; paths[i] != NULL; i++) {
        struct api_response plain, gz, r;
        char tag_plain[200], tag_gz[200], line[300], value[200];
        get_coded(&s, "GET", paths[i], NULL, NULL, &plain);
        get_coded(&s, "GET", paths[i], "gzip", NULL, &gz);
        header_of(&plain, "ETag", tag_plain, sizeof tag_plain);
        header_of(&gz, "ETag", tag_gz, sizeof tag_gz);
        CHECK_MSG(strcmp(tag_plain, tag_gz) != 0 && tag_plain[0] == '"',
                  "%s: one tag for both codings: %s", paths[i], tag_plain);
        /* Its own tag: 304, with that tag and Vary. */
        snprintf(line, sizeof line, "If-None-Match: %s", tag_gz);
        get_coded(&s, "GET", paths[i], "gzip", line, &r);
        CHECK_MSG(r.status == 304 && r.body_len == 0, "%s gzip, its tag: %s", paths[i],
                  api_describe(&r));
        header_of(&r, "ETag", value, sizeof value);
        CHECK_STR(value, tag_gz);
        header_of(&r, "Vary", value, sizeof value);
        CHECK_MSG(strstr(value, "Accept-Encoding") != NULL, "304 Vary %s", value);
        api_response_free(&r);
        /* The other coding's tag names another representation: the answer. */
        get_coded(&s, "GET", paths[i], NULL, line, &r);
        CHECK_MSG(r.status == 200 && r.body_len == plain.body_len, "%s plain, the gzip tag: %s",
                  paths[i], api_describe(&r));
        api_response_free(&r);
        snprintf(line, sizeof line, "If-None-Match: %s", tag_plain);
        get_coded(&s, "GET", paths[i], NULL, line, &r);
        CHECK_MSG(r.status == 304, "%s plain, its tag: %s", paths[i], api_describe(&r));
        api_response_free(&r);
        get_coded(&s, "GET", paths[i], "gzip", line, &r);
        CHECK_MSG(r.status == 200 && looks_gzip(&r), "%s gzip, the plain tag: %s", paths[i],
                  api_describe(&r));
        api_response_free(&r);
        /* Weakly compared, and in a list, as before. */
        snprintf(line, sizeof line, "If-None-Match: \"x\", W/%s", tag_gz);
        get_coded(&s, "GET", paths[i], "gzip", line, &r);
        CHECK_MSG(r.status == 304, "%s gzip, W/ in a list: %s", paths[i], api_describe(&r));
        api_response_free(&r);
        /* HEAD answers as GET does: the gzip length, its tag. */
        get_coded(&s, "HEAD", paths[i], "gzip", NULL, &r);
        CHECK_STATUS(r, 200);
        header_of(&r, "Content-Length", value, sizeof value);
        CHECK_MSG(strtoul(value, NULL, 10) == gz.body_len,
                  "HEAD %s gzip: Content-Length %s, GET "
                  "sent %zu",
                  paths[i], value, gz.body_len);
        header_of(&r, "ETag", value, sizeof value);
        CHECK_STR(value, tag_gz);
        header_of(&r, "Content-Encoding", value, sizeof value);
        CHECK_STR(value, "gzip");
        api_response_free(&r);
        api_response_free(&plain);
        api_response_free(&gz);
    }
    api_server_cleanup(&s);
}

TEST(metrics_are_compressed_for_prometheus)
{
    struct api_server s;
    if (!start_with_demo(&s, NULL))
        return;
    struct api_response r;
    const char *headers[] = {"Accept: application/openmetrics-text;version=1.0.0,"
                             "text/plain;version=0.0.4;q=0.5,*/*;q=0.1",
                             "Accept-Encoding: gzip", NULL};
    api_request(&s, "GET", "/metrics", NULL, 0, headers, &r);
    CHECK_STATUS(r, 200);
    char value[200];
    header_of(&r, "Content-Encoding", value, sizeof value);
    CHECK_STR(value, "gzip");
    size_t len = 0;
    char *text = inflated(&r, &len);
    CHECK_MSG(text != NULL && strstr(text, "dsond_http_requests_total") != NULL,
              "the gzip metrics do not inflate to the metrics");
    free(text);
    api_response_free(&r);
    api_server_cleanup(&s);
}

/* ---- Accept ---- */

TEST(accept_that_excludes_json_is_406)
{
    struct api_server s;
    if (!start_with_demo(&s, NULL))
        return;
    static const struct {
        const char *path;
        const char *accept;
        long status;
    } cases[] = {
        {NODES_URL, "text/html", 406},
        {NODES_URL, "text/html, application/xhtml+xml, image/*", 406},
        {NODES_URL, "application/json;q=0", 406},
        {NODES_URL, "*/*, application/json;q=0", 406},
        {NODES_URL, "application/*;q=0, text/*", 406},
        {NODES_URL, "application/problem+json", 406},
        {FIGURE_QUERY, "image/svg+xml", 406},
        {"/metrics", "application/json", 406},
        {NODES_URL, "application/json", 200},
        {NODES_URL, "Application/JSON; charset=utf-8", 200},
        {NODES_URL, "application/*", 200},
        {NODES_URL, "*/*", 200},
        {NODES_URL, "text/html, application/json;q=0.1", 200},
        {NODES_URL, "*/*;q=0.1, application/json;q=0", 406},
        {NODES_URL, "application/*, application/json;q=0", 406},
        {NODES_URL, "application/json;q=0, application/*", 406},
        {NODES_URL, "nonsense", 200},
        {NODES_URL, "", 200},
        {"/metrics", "text/plain", 200},
        {"/metrics", "text/*;q=0.5", 200},
        {"/healthz", "text/html", 406},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char line[300];
        snprintf(line, sizeof line, "Accept: %s", cases[i].accept);
        const char *headers[] = {line, NULL};
        struct api_response r;
        api_request(&s, "GET", cases[i].path, NULL, 0, headers, &r);
        CHECK_MSG(r.status == cases[i].status, "GET %s with Accept \"%s\": %s", cases[i].path,
                  cases[i].accept, api_describe(&r));
        if (cases[i].status == 406) {
            CHECK_CODE(r, "not-acceptable");
            CHECK_MSG(strncmp(r.content_type, "application/problem+json", 24) == 0, "%s",
                      r.content_type);
        }
        api_response_free(&r);
    }
    /* A write refused for its Accept stores nothing. */
    size_t len = 0;
    char *figure = harness_read_file(DEMO_FILE, &len);
    const char *headers[] = {"Accept: text/html", NULL};
    struct api_response r;
    api_request(&s, "PUT", "/v1/files/data/dsond/Demo/Other.dsf", figure, len, headers, &r);
    CHECK_STATUS(r, 406);
    api_response_free(&r);
    api_get(&s, "/v1/files/data/dsond/Demo/Other.dsf", &r);
    CHECK_STATUS(r, 404);
    api_response_free(&r);
    free(figure);
    api_server_cleanup(&s);
}

/* ---- what writes send ---- */

TEST(writes_need_an_upload_content_type)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    size_t len = 0;
    char *figure = harness_read_file(DEMO_FILE, &len);
    size_t gz_len = 0;
    unsigned char *gz = api_deflate(figure, len, 31, &gz_len);
    static const char *const refused[] = {"Content-Type: text/plain",
                                          "Content-Type: text/plain;charset=UTF-8",
                                          "Content-Type: application/x-www-form-urlencoded",
                                          "Content-Type: multipart/form-data; boundary=x",
                                          "Content-Type: text/html",
                                          "Content-Type: application/jsonx",
                                          NULL};
    for (int i = 0; refused[i] != NULL; i++) {
        const char *headers[] = {refused[i], NULL};
        struct api_response r;
        api_request(&s, "PUT", DEMO_URL, figure, len, headers, &r);
        CHECK_MSG(r.status == 415, "PUT with %s: %s", refused[i], api_describe(&r));
        CHECK_CODE(r, "unsupported-media-type");
        api_response_free(&r);
        api_request(&s, "POST", "/v1/files", figure, len, headers, &r);
        CHECK_MSG(r.status == 415, "POST with %s: %s", refused[i], api_describe(&r));
        api_response_free(&r);
    }
    struct api_response r;
    /* A form's empty POST cannot start a scan either. */
    const char *form[] = {"Content-Type: application/x-www-form-urlencoded", NULL};
    api_request(&s, "POST", "/v1/scan", "", 0, form, &r);
    CHECK_STATUS(r, 415);
    api_response_free(&r);
    api_get(&s, "/v1/files", &r);
    CHECK_MSG(json_array_size(json_object_get(r.json, "files")) == 0,
              "a refused write stored something: %s", api_describe(&r));
    api_response_free(&r);

    static const struct {
        const char *header;
        bool gzip;
        long status;
    } taken[] = {
        {"Content-Type: application/json", false, 201},
        {"Content-Type: Application/JSON; charset=utf-8", false, 200},
        {"Content-Type: application/octet-stream", false, 200},
        {"Content-Type: application/gzip", true, 200},
        {"Content-Type: application/x-gzip", true, 200},
        {"Content-Type: application/zlib", false, 200},
        /* No type at all, as curl -T sends: the bytes say what it is. */
        {"Content-Type:", true, 200},
        /* The type does not decide the decoding: JSON labelled gzip is JSON. */
        {"Content-Type: application/gzip", false, 200},
    };
    for (size_t i = 0; i < sizeof taken / sizeof taken[0]; i++) {
        const char *headers[] = {taken[i].header, NULL};
        api_request(&s, "PUT", DEMO_URL, taken[i].gzip ? (const void *)gz : figure,
                    taken[i].gzip ? gz_len : len, headers, &r);
        CHECK_MSG(r.status == taken[i].status, "PUT with %s: %s", taken[i].header,
                  api_describe(&r));
        api_response_free(&r);
    }
    /* Queries are no writes: POST /v1/transforms takes what curl -d labels it. */
    const char *text_plain[] = {"Content-Type: application/x-www-form-urlencoded", NULL};
    api_request(&s, "POST", "/v1/transforms", TRANSFORM_BODY, strlen(TRANSFORM_BODY), text_plain,
                &r);
    CHECK_STATUS(r, 200);
    api_response_free(&r);
    const char *plain[] = {"Content-Type: text/plain", NULL};
    api_request(&s, "DELETE", DEMO_URL, NULL, 0, plain, &r);
    CHECK_STATUS(r, 415);
    api_response_free(&r);
    api_request(&s, "DELETE", DEMO_URL, NULL, 0, NULL, &r);
    CHECK_STATUS(r, 200);
    api_response_free(&r);
    free(gz);
    free(figure);
    api_server_cleanup(&s);
}

TEST(compressed_request_bodies)
{
    struct api_server s;
    static const char *const args[] = {"--max-inflated-bytes", "64K", NULL};
    if (!start_with_demo(&s, args))
        return;
    size_t body_len = strlen(TRANSFORM_BODY), gz_len = 0, zl_len = 0;
    unsigned char *gz = api_deflate(TRANSFORM_BODY, body_len, 31, &gz_len);
    unsigned char *zl = api_deflate(TRANSFORM_BODY, body_len, 15, &zl_len);
    struct api_response plain;
    api_post(&s, "/v1/transforms", TRANSFORM_BODY, body_len, &plain);
    CHECK_STATUS(plain, 200);
    static const struct {
        const char *encoding; /* NULL: no header */
        bool gzip;
    } variants[] = {{"Content-Encoding: gzip", true},
                    {"Content-Encoding: x-gzip", true},
                    {"Content-Encoding: deflate", false},
                    {NULL, true},
                    {NULL, false},
                    {"Content-Encoding: identity, gzip", true}};
    for (size_t i = 0; i < sizeof variants / sizeof variants[0]; i++) {
        const char *headers[] = {variants[i].encoding, NULL};
        struct api_response r;
        api_request(&s, "POST", "/v1/transforms", variants[i].gzip ? gz : zl,
                    variants[i].gzip ? gz_len : zl_len, headers, &r);
        CHECK_MSG(r.status == 200 && r.body_len == plain.body_len &&
                      memcmp(r.body, plain.body, r.body_len) == 0,
                  "POST /v1/transforms, %s body with %s: %s", variants[i].gzip ? "gzip" : "zlib",
                  variants[i].encoding != NULL ? variants[i].encoding : "no Content-Encoding",
                  api_describe(&r));
        api_response_free(&r);
    }
    /* Codings dsond does not read are 415 before the body is looked at. */
    static const char *const unknown[] = {"Content-Encoding: br", "Content-Encoding: gzip, gzip",
                                          "Content-Encoding: compress",
                                          "Content-Encoding: gzip, deflate", NULL};
    for (int i = 0; unknown[i] != NULL; i++) {
        const char *headers[] = {unknown[i], NULL};
        struct api_response r;
        api_request(&s, "POST", "/v1/transforms", gz, gz_len, headers, &r);
        CHECK_MSG(r.status == 415, "%s: %s", unknown[i], api_describe(&r));
        CHECK_CODE(r, "unsupported-content-encoding");
        api_response_free(&r);
        size_t len = 0;
        char *figure = harness_read_file(DEMO_FILE, &len);
        api_request(&s, "PUT", "/v1/files/data/dsond/Demo/Copy.dsf", figure, len, headers, &r);
        CHECK_MSG(r.status == 415, "PUT with %s: %s", unknown[i], api_describe(&r));
        api_response_free(&r);
        free(figure);
    }
    /* An upload with Content-Encoding: gzip is an upload like any other. */
    size_t len = 0, figure_gz_len = 0;
    char *figure = harness_read_file(DEMO_FILE, &len);
    unsigned char *figure_gz = api_deflate(figure, len, 31, &figure_gz_len);
    const char *gzip_header[] = {"Content-Encoding: gzip", "Content-Type: application/json", NULL};
    struct api_response r;
    api_request(&s, "PUT", "/v1/files/data/dsond/Demo/Zipped.dsf", figure_gz, figure_gz_len,
                gzip_header, &r);
    CHECK_MSG(r.status == 201, "PUT gzip with Content-Encoding: %s", api_describe(&r));
    api_response_free(&r);
    /* The transform body inflates within --max-inflated-bytes, as uploads do:
     * 100 KB of spaces gzip to a few hundred bytes. */
    size_t bomb_len = 100 * 1024;
    char *bomb = malloc(bomb_len + 1);
    memset(bomb, ' ', bomb_len);
    memcpy(bomb + bomb_len - body_len, TRANSFORM_BODY, body_len);
    size_t bomb_gz_len = 0;
    unsigned char *bomb_gz = api_deflate(bomb, bomb_len, 31, &bomb_gz_len);
    CHECK(bomb_gz_len < 2000);
    api_request(&s, "POST", "/v1/transforms", bomb_gz, bomb_gz_len, gzip_header, &r);
    CHECK_MSG(r.status == 413, "a body inflating past 64K: %s", api_describe(&r));
    CHECK_CODE(r, "inflated-too-large");
    api_response_free(&r);
    /* A gzip stream cut short is a refused body, with its code. */
    api_request(&s, "POST", "/v1/transforms", gz, gz_len / 2, gzip_header, &r);
    CHECK_STATUS(r, 400);
    CHECK_CODE(r, "truncated-body");
    api_response_free(&r);
    free(bomb);
    free(bomb_gz);
    free(figure);
    free(figure_gz);
    api_response_free(&plain);
    free(gz);
    free(zl);
    api_server_cleanup(&s);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "negotiation");
}
