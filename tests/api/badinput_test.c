/*
 * badinput_test: the hardening suite of issue 10, black box. One table of
 * bad inputs, one line each (method, target, headers, body or a body
 * generator, the status and problem `code` a correct dsond answers), sent
 * over plain sockets to a real dsond, since many of them are what libcurl
 * would never send. After every line /healthz must answer 200 with its
 * one body, a known transform query must answer byte for byte what it
 * answered before the suite, and the file list must be unchanged (every
 * line is a refusal, and a refusal changes nothing).
 *
 * The server runs with a bearer token and lowered limits (body 2 MiB,
 * inflated 8 MiB, 200,000 JSON values, 4 MiB of parse memory, 500 nodes and
 * 100 formulas per file, 50 channels per request), so that each limit is
 * reached by a small input; every write of the table carries the token
 * unless its headers are ANON or name their own Authorization.
 *
 * A line marked KNOWN_MHD would be one that libmicrohttpd 0.9.75 answers
 * itself, before dsond sees the request, in HTML. None is: what that
 * version refuses (a version that is not HTTP/1.x, a Content-Length that is
 * not a number, a header line without a colon, a head past its memory, a
 * bad chunk size) server/precheck.c refuses first, as problem+json (README,
 * "HTTP-level refusals and slow clients"). A marked line checks the status
 * and that the connection is closed, and fails when the answer is
 * problem+json, so that the mark is removed.
 */
#define _GNU_SOURCE /* asprintf */
#include <arpa/inet.h>
#include <errno.h>
#include <jansson.h>
#include <netinet/in.h>
#include <poll.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/socket.h>
#include <unistd.h>

#include "../unit/harness.h"
#include "api_client.h"

#define TOKEN          "badinput-token-7f3a9c"
#define AUTH           "Authorization: Bearer " TOKEN "\r\n"
#define HEALTHZ_ANSWER "{\"status\":\"ok\"}\n"

#define KEYS_PATH   "/data/dsond/Test/Keys.dsf"
#define KEYS_URL    "/v1/files" KEYS_PATH
#define FIG_ARG     "figure=%2Fdata%2Fdsond%2FTest%2FKeys.dsf%23Fig"
#define TX          "/v1/transforms?" FIG_ARG
#define KNOWN_QUERY TX "&hip%3Frotation%2Fz=90&l%20Shldr%3Frotation%2Fx=30"
#define KEYS_FIG    "\"figure\":\"" KEYS_PATH "#Fig\""

/* The file every bad upload is aimed at; it is never stored. */
#define BAD_PATH   "/data/dsond/Bad/Bad.dsf"
#define BAD_URL    "/v1/files" BAD_PATH
#define DOC_OPEN   "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"" BAD_PATH "\"},"
#define DOC(nodes) DOC_OPEN "\"node_library\":" nodes "}"
#define DOCM(nodes, modifiers)                                                                     \
    DOC_OPEN "\"node_library\":" nodes ",\"modifier_library\":" modifiers "}"
#define GOOD_DOC DOC("[{\"id\":\"a\",\"type\":\"bone\"}]")
/* A document whose one modifier has one formula of these operations. */
#define FORMULA(ops)                                                                               \
    DOCM("[{\"id\":\"a\"}]",                                                                       \
         "[{\"id\":\"m\",\"channel\":{\"id\":\"value\",\"type\":\"float\"},"                       \
         "\"formulas\":[{\"output\":\"#a?rotation/x\",\"operations\":[" ops "]}]}]")
#define PUSH_M  "{\"op\":\"push\",\"url\":\"#m?value\"}"
#define PUSH(v) "{\"op\":\"push\",\"val\":" v "}"

#define SCENE_URL "/v1/files/Scenes/dsond/Bad.duf"
#define SCENE(nodes)                                                                               \
    "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"/Scenes/dsond/Bad.duf\"},"             \
    "\"scene\":{\"nodes\":[" nodes "]}}"
#define SCENE_ANIM(animations)                                                                     \
    "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"/Scenes/dsond/Bad.duf\"},"             \
    "\"scene\":{\"nodes\":[" INST("Fig", "") "],\"animations\":[" animations "]}}"
#define INST(id, more) "{\"id\":\"" id "\",\"url\":\"" KEYS_PATH "#Fig\"" more "}"

/* ---- the table ---- */

typedef char *(*generator)(size_t *len);

struct line {
    const char *what;
    /* NULL: `target` (or what `make` makes) is the whole request, sent as
     * it is; otherwise "METHOD TARGET HTTP/1.1", Host, Connection: close,
     * the token, `headers`, a Content-Length of the body (unless `headers`
     * frame the body themselves), the body. */
    const char *method;
    const char *target;
    size_t target_len;
    const char *headers; /* header lines, each ending in \r\n; NULL: none; ANON: no token */
    const char *body;
    size_t body_len;
    generator make; /* makes the body (or the whole request), instead of `body` */
    int status;
    const char *code;
    bool known_mhd;
};

static const char anon[] = "";
#define ANON      anon
#define T(s)      s, sizeof(s) - 1
#define NOBODY    NULL, 0, NULL
#define BODY(s)   s, sizeof(s) - 1, NULL
#define GEN(f)    NULL, 0, f
#define RAW(s)    NULL, s, sizeof(s) - 1, NULL, NULL, 0, NULL
#define RAWGEN(f) NULL, NULL, 0, NULL, NULL, 0, f
/* The whole request: a GET of `target` (bytes as they are), or a PUT of
 * BAD_URL with the token and then `rest`, its remaining heads and body. */
#define RAW_GET(target)                                                                            \
    RAW("GET " target " HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n")
#define RAW_PUT(rest)                                                                              \
    RAW("PUT " BAD_URL " HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n" AUTH rest)
#define KNOWN_MHD true

/* Bodies and requests too big to write out. */
static char *gen_deep_objects(size_t *len);
static char *gen_many_values(size_t *len);
static char *gen_gzip_bomb(size_t *len);
static char *gen_gzip_bomb_of_values(size_t *len);
static char *gen_truncated_gzip(size_t *len);
static char *gen_truncated_zlib(size_t *len);
static char *gen_corrupt_gzip(size_t *len);
static char *gen_parse_too_large(size_t *len);
static char *gen_too_many_nodes(size_t *len);
static char *gen_too_many_formulas(size_t *len);
static char *gen_formula_too_long(size_t *len);
static char *gen_too_many_channels(size_t *len);
static char *gen_long_asset_id(size_t *len);
static char *gen_long_parent(size_t *len);
static char *gen_long_figure(size_t *len);
static char *gen_transforms_truncated_gzip(size_t *len);
static char *gen_put_long_path(size_t *len);
static char *gen_get_long_path(size_t *len);
static char *gen_delete_long_path(size_t *len);
static char *gen_long_target(size_t *len);
static char *gen_long_chunk_line(size_t *len);
static char *gen_long_query(size_t *len);
static char *gen_big_header(size_t *len);
static char *gen_many_headers(size_t *len);
static char *gen_huge_header(size_t *len);
static char *gen_huge_target(size_t *len);
static char *gen_chunked_too_large(size_t *len);
static char *gen_deep_transform_request(size_t *len);

/* One input a line, however long: clang-format would fold them. */
/* clang-format off */
static const struct line lines[] = {
    /* ---- paths and routes ---- */
    {"no such route", "GET", T("/v1/nope"), NULL, NOBODY, 404, "route-not-found"},
    {"the file prefix alone", "GET", T("/v1/files/"), NULL, NOBODY, 404, "route-not-found"},
    {"a slash after /healthz", "GET", T("/healthz/"), NULL, NOBODY, 404, "route-not-found"},
    {"routes are case-sensitive", "GET", T("/HEALTHZ"), NULL, NOBODY, 404, "route-not-found"},
    {"PATCH of the file list", "PATCH", T("/v1/files"), NULL, NOBODY, 405, "method-not-allowed"},
    {"DELETE of /healthz", "DELETE", T("/healthz"), NULL, NOBODY, 405, "method-not-allowed"},
    {"PUT of /v1/transforms", "PUT", T("/v1/transforms"), NULL, BODY("{}"), 405, "method-not-allowed"},
    {"POST of /v1/nodes", "POST", T("/v1/nodes"), NULL, BODY("{}"), 405, "method-not-allowed"},
    {"an unknown method", "FOO", T("/healthz"), NULL, NOBODY, 405, "method-not-allowed"},
    {"a lower-case method", "get", T("/healthz"), NULL, NOBODY, 405, "method-not-allowed"},
    {"a target without its leading slash", "GET", T("healthz"), NULL, NOBODY, 400, "invalid-path"},
    {"a file path with ..", "GET", T("/v1/files/data/../../etc/passwd"), NULL, NOBODY, 400, "path-escape"},
    {"a file path with %2e%2e", "GET", T("/v1/files/%2e%2e/x.dsf"), NULL, NOBODY, 400, "path-escape"},
    {"a PUT path with %2F..", "PUT", T("/v1/files/data/x%2F..%2F..%2F..%2Fy.dsf"), NULL, BODY(GOOD_DOC), 400, "path-escape"},
    {"a DELETE path with ..", "DELETE", T("/v1/files/data/../x.dsf"), NULL, NOBODY, 400, "path-escape"},
    {"backslashes with ..", "GET", T("/v1/files/data\\..\\..\\x.dsf"), NULL, NOBODY, 400, "path-escape"},
    {"a space in the target", RAW_GET("/heal thz"), 400, "invalid-path"},
    {"a CR in the target", RAW_GET("/heal\rthz"), 400, "invalid-path"},
    {"a control byte in the target", RAW_GET("/v1/files/data/\x01.dsf"), 400, "invalid-path"},
    {"a DEL byte in the query", RAW_GET("/healthz?a=\x7f"), 400, "invalid-path"},

    /* ---- NUL bytes ---- */
    {"a raw NUL in the path", RAW_GET("/healthz\0/x"), 400, "invalid-path"},
    {"a raw NUL before a file path", RAW_GET("/v1/files\0/data/dsond/Test/Keys.dsf"), 400, "invalid-path"},
    {"a raw NUL in a query value", RAW_GET("/healthz?a=\0b"), 400, "invalid-path"},
    {"%00 in the path", "GET", T("/healthz%00/x"), NULL, NOBODY, 400, "invalid-path"},
    {"%00 in a query value", "GET", T("/healthz?x=%00"), NULL, NOBODY, 400, "invalid-path"},
    {"%00 in a query name", "GET", T("/healthz?a%00b=1"), NULL, NOBODY, 400, "invalid-path"},
    {"%00 in a PUT path", "PUT", T(BAD_URL "%00.txt"), NULL, BODY(GOOD_DOC), 400, "invalid-path"},
    {"%00 after a channel value", "GET", T(TX "&hip%3Frotation%2Fz=90%00"), NULL, NOBODY, 400, "invalid-path"},
    {"%00 in a node URI", "GET", T("/v1/nodes?uri=%2Fdata%2Fdsond%2FTest%2FKeys.dsf%23hip%00"), NULL, NOBODY, 400, "invalid-path"},
    {"a NUL in a header value", RAW("GET /healthz HTTP/1.1\r\nHost: localhost\r\nX-Note: a\0b\r\nConnection: close\r\n\r\n"), 400, "invalid-header"},
    {"a NUL after the bearer token", RAW("DELETE " BAD_URL " HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n" "Authorization: Bearer " TOKEN "\0junk\r\n\r\n"), 400, "invalid-header"},
    {"a NUL in a plain body", "PUT", T(BAD_URL), NULL, BODY("{\"file_version\":\0\"0.6.0.0\"}"), 400, "unsupported-encoding"},
    {"\\u0000 in a node id", "PUT", T(BAD_URL), NULL, BODY(DOC("[{\"id\":\"a\\u0000b\"}]")), 400, "invalid-json"},
    {"\\u0000 in a transform figure", "POST", T("/v1/transforms"), NULL, BODY("{\"figure\":\"" KEYS_PATH "#Fig\\u0000\"}"), 400, "invalid-json"},

    /* ---- percent-encoding ---- */
    {"a lone % at the end of the path", "GET", T("/v1/files/data/x%"), NULL, NOBODY, 400, "invalid-path"},
    {"%zz in the path", "GET", T("/v1/files/data/a%zz.dsf"), NULL, NOBODY, 400, "invalid-path"},
    {"% and one hex digit", "GET", T("/v1/files/data/a%1"), NULL, NOBODY, 400, "invalid-path"},
    {"%% in the path", "GET", T("/v1/files/data/a%%41.dsf"), NULL, NOBODY, 400, "invalid-path"},
    {"%g0 in a DELETE path", "DELETE", T("/v1/files/data/%g0.dsf"), NULL, NOBODY, 400, "invalid-path"},
    {"a lone % in a PUT path", "PUT", T("/v1/files/data/50%.dsf"), NULL, BODY(GOOD_DOC), 400, "invalid-path"},
    {"%zz in a channel key", "GET", T(TX "&hip%zz%3Frotation%2Fx=5"), NULL, NOBODY, 400, "invalid-channel-key"},
    {"an encoded %zz in a channel key", "GET", T(TX "&hip%25zz%3Frotation%2Fx=5"), NULL, NOBODY, 400, "invalid-channel-key"},
    {"an encoded %4 in a channel key", "GET", T(TX "&hip%254%3Frotation%2Fx=5"), NULL, NOBODY, 400, "invalid-channel-key"},
    {"%zz in a GET figure", "GET", T("/v1/transforms?figure=%2Fdata%2Fdsond%2FTest%2FKeys.dsf%25zz%23Fig"), NULL, NOBODY, 400, "invalid-uri"},
    {"a lone % in a node URI", "GET", T("/v1/nodes?uri=%2Fdata%2Fdsond%2FTest%2FKeys.dsf%23hip%25"), NULL, NOBODY, 400, "invalid-uri"},
    {"%g0 in a modifier URI", "GET", T("/v1/modifiers?uri=%2Fdata%2Fdsond%2FTest%2FKeys.dsf%23m%25g0"), NULL, NOBODY, 400, "invalid-uri"},
    {"%zz in a POST figure", "POST", T("/v1/transforms"), NULL, BODY("{\"figure\":\"" KEYS_PATH "%zz#Fig\"}"), 400, "invalid-uri"},
    {"%zz in a POST channel key", "POST", T("/v1/transforms"), NULL, BODY("{" KEYS_FIG ",\"channels\":{\"hip%zz?rotation/x\":1}}"), 400, "invalid-channel-key"},
    {"a lone % in POST nodes", "POST", T("/v1/transforms"), NULL, BODY("{\"nodes\":[\"" KEYS_PATH "#hip%\"]}"), 400, "invalid-uri"},
    {"%4 in a pose URI", "POST", T("/v1/transforms"), NULL, BODY("{" KEYS_FIG ",\"pose\":\"/Presets/W%4.duf\"}"), 400, "invalid-uri"},

    /* ---- text that is not UTF-8 ---- */
    {"GET of a path with %ff", "GET", T("/v1/files/d/%ff.dsf"), NULL, NOBODY, 400, "invalid-utf8"},
    {"PUT of a path with %ff (finding 2)", "PUT", T("/v1/files/d/%ff.dsf"), NULL, BODY(GOOD_DOC), 400, "invalid-utf8"},
    {"an overlong encoding in a path", "PUT", T("/v1/files/d/%c0%af.dsf"), NULL, BODY(GOOD_DOC), 400, "invalid-utf8"},
    {"a surrogate in a path", "PUT", T("/v1/files/d/%ed%a0%80.dsf"), NULL, BODY(GOOD_DOC), 400, "invalid-utf8"},
    {"a code point past U+10FFFF", "PUT", T("/v1/files/d/%f4%90%80%80.dsf"), NULL, BODY(GOOD_DOC), 400, "invalid-utf8"},
    {"a sequence cut short", "PUT", T("/v1/files/d/%e2%82.dsf"), NULL, BODY(GOOD_DOC), 400, "invalid-utf8"},
    {"a stray continuation byte", "PUT", T("/v1/files/d/%80.dsf"), NULL, BODY(GOOD_DOC), 400, "invalid-utf8"},
    {"DELETE of a path with %ff", "DELETE", T("/v1/files/d/%ff.dsf"), NULL, NOBODY, 400, "invalid-utf8"},
    {"a raw 0xff byte in a path", RAW_GET("/v1/files/d/\xff.dsf"), 400, "invalid-utf8"},
    {"the nodes of a path with %ff", "GET", T("/v1/files/d/%ff.dsf/nodes"), NULL, NOBODY, 400, "invalid-utf8"},
    {"a query name with %ff", "GET", T(TX "&%ff=5"), NULL, NOBODY, 400, "invalid-utf8"},
    {"a channel value with %ff", "GET", T(TX "&hip%3Frotation%2Fx=%ff"), NULL, NOBODY, 400, "invalid-utf8"},
    {"a figure with %ff", "GET", T("/v1/transforms?figure=%ff"), NULL, NOBODY, 400, "invalid-utf8"},
    {"a node URI with %ff", "GET", T("/v1/nodes?uri=%2Fdata%2F%ff.dsf%23a"), NULL, NOBODY, 400, "invalid-utf8"},
    {"a file-list cursor with %ff", "GET", T("/v1/files?cursor=%ff"), NULL, NOBODY, 400, "invalid-utf8"},
    {"a POST figure with an encoded %ff", "POST", T("/v1/transforms"), NULL, BODY("{\"figure\":\"/data/%ff.dsf#Fig\"}"), 400, "invalid-utf8"},
    {"a parent with an encoded %ff", "PUT", T(BAD_URL), NULL, BODY(DOC("[{\"id\":\"a\",\"parent\":\"/data/%ff.dsf#b\"}]")), 400, "invalid-utf8"},
    {"an asset id with an encoded %ff", "POST", T("/v1/files"), NULL, BODY("{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"/data/%ff.dsf\"},\"node_library\":[]}"), 400, "invalid-utf8"},
    {"a Latin-1 byte in the JSON text", "PUT", T(BAD_URL), NULL, BODY(DOC("[{\"id\":\"caf\xe9\"}]")), 400, "invalid-json"},
    {"an overlong encoding in the JSON text", "PUT", T(BAD_URL), NULL, BODY(DOC("[{\"id\":\"\xc0\xaf\"}]")), 400, "invalid-json"},
    {"a lone surrogate escape", "PUT", T(BAD_URL), NULL, BODY(DOC("[{\"id\":\"\\ud800\"}]")), 400, "invalid-json"},

    /* ---- numbers in hex, and other numbers JSON does not write ---- */
    {"time=0x10", "GET", T(TX "&time=0x10"), NULL, NOBODY, 400, "invalid-parameter"},
    {"a channel value 0x10", "GET", T(TX "&hip%3Frotation%2Fx=0x10"), NULL, NOBODY, 400, "invalid-channel-value"},
    {"a channel value 0X1p3", "GET", T(TX "&hip%3Frotation%2Fx=0X1p3"), NULL, NOBODY, 400, "invalid-channel-value"},
    {"limit=0x5", "GET", T("/v1/files?limit=0x5"), NULL, NOBODY, 400, "invalid-parameter"},
    {"a node cursor 0x1", "GET", T(KEYS_URL "/nodes?cursor=0x1"), NULL, NOBODY, 400, "invalid-parameter"},
    {"a hex number in a document", "PUT", T(BAD_URL), NULL, BODY(DOC("[{\"id\":\"a\",\"translation\":[{\"id\":\"x\",\"value\":0x10}]}]")), 400, "invalid-json"},
    {"a hex number in a POST query", "POST", T("/v1/transforms"), NULL, BODY("{" KEYS_FIG ",\"channels\":{\"hip?rotation/x\":0x10}}"), 400, "invalid-json"},
    {"Content-Length: 0x10", RAW_PUT("Content-Length: 0x10\r\n\r\n0123456789abcdef"), 400, "invalid-content-length"},
    {"a chunk size 0x5", RAW_PUT("Transfer-Encoding: chunked\r\n\r\n0x5\r\nhello\r\n0\r\n\r\n"), 400, "invalid-transfer-encoding"},
    {"a channel value +1", "GET", T(TX "&hip%3Frotation%2Fx=%2B1"), NULL, NOBODY, 400, "invalid-channel-value"},
    {"a channel value .5", "GET", T(TX "&hip%3Frotation%2Fx=.5"), NULL, NOBODY, 400, "invalid-channel-value"},
    {"a channel value inf", "GET", T(TX "&hip%3Frotation%2Fx=inf"), NULL, NOBODY, 400, "invalid-channel-value"},

    /* ---- over-long paths, URLs and headers ---- */
    {"PUT of a 4,097-byte content path", RAWGEN(gen_put_long_path), 414, "path-too-long"},
    {"GET of a 5,000-byte content path", RAWGEN(gen_get_long_path), 414, "path-too-long"},
    {"DELETE of a 5,000-byte content path", RAWGEN(gen_delete_long_path), 414, "path-too-long"},
    {"a 20 KiB target", RAWGEN(gen_long_target), 414, "uri-too-long"},
    {"a 20 KiB query string", RAWGEN(gen_long_query), 414, "uri-too-long"},
    {"a 40 KiB header", RAWGEN(gen_big_header), 431, "headers-too-large"},
    {"400 headers of 100 bytes", RAWGEN(gen_many_headers), 431, "headers-too-large"},
    {"a 200 KiB header", RAWGEN(gen_huge_header), 431, "headers-too-large"},
    {"a 200 KiB target", RAWGEN(gen_huge_target), 414, "uri-too-long"},
    {"an asset id of 5,000 bytes", "POST", T("/v1/files"), NULL, GEN(gen_long_asset_id), 414, "path-too-long"},
    {"a parent reference of 5,000 bytes", "PUT", T(BAD_URL), NULL, GEN(gen_long_parent), 422, "path-too-long"},
    {"a POST figure of 5,000 bytes", "POST", T("/v1/transforms"), NULL, GEN(gen_long_figure), 414, "path-too-long"},

    /* ---- Content-Length ---- */
    {"two different Content-Length values", RAW_PUT("Content-Length: 5\r\nContent-Length: 6\r\n\r\nhello!"), 400, "invalid-content-length"},
    {"Content-Length 5 and 05", RAW_PUT("Content-Length: 5\r\nContent-Length: 05\r\n\r\nhello"), 400, "invalid-content-length"},
    {"Content-Length with chunked", RAW_PUT("Content-Length: 5\r\nTransfer-Encoding: chunked\r\n\r\n5\r\nhello\r\n0\r\n\r\n"), 400, "invalid-content-length"},
    {"Content-Length past --max-body-bytes", RAW_PUT("Content-Length: 5000000\r\n\r\n{}"), 413, "body-too-large"},
    {"a chunked body past --max-body-bytes", RAWGEN(gen_chunked_too_large), 413, "body-too-large"},
    {"Content-Length: abc", RAW_PUT("Content-Length: abc\r\n\r\n"), 400, "invalid-content-length"},
    {"Content-Length: -1", RAW_PUT("Content-Length: -1\r\n\r\n"), 400, "invalid-content-length"},
    {"Content-Length: +5", RAW_PUT("Content-Length: +5\r\n\r\nhello"), 400, "invalid-content-length"},
    {"Content-Length: 5, 6", RAW_PUT("Content-Length: 5, 6\r\n\r\nhello!"), 400, "invalid-content-length"},
    {"an empty Content-Length", RAW_PUT("Content-Length: \r\n\r\nhello"), 400, "invalid-content-length"},
    {"Content-Length past 2^64", RAW_PUT("Content-Length: 99999999999999999999\r\n\r\n"), 413, "body-too-large"},
    {"a space before Content-Length's colon", RAW_PUT("Content-Length : 5\r\n\r\nhello"), 400, "invalid-header"},
    {"PUT without a length", RAW_PUT("\r\n"), 411, "length-required"},
    {"POST /v1/files without a length", RAW("POST /v1/files HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n" AUTH "\r\n"), 411, "length-required"},

    /* ---- transfer codings ---- */
    {"Transfer-Encoding: gzip", "PUT", T(BAD_URL), "Transfer-Encoding: gzip\r\n", BODY("abc"), 400, "invalid-transfer-encoding"},
    {"Transfer-Encoding: deflate", "PUT", T(BAD_URL), "Transfer-Encoding: deflate\r\n", BODY("abc"), 400, "invalid-transfer-encoding"},
    {"Transfer-Encoding: identity", "PUT", T(BAD_URL), "Transfer-Encoding: identity\r\n", BODY("abc"), 400, "invalid-transfer-encoding"},
    {"an empty Transfer-Encoding", "PUT", T(BAD_URL), "Transfer-Encoding: \r\n", BODY("abc"), 400, "invalid-transfer-encoding"},
    {"chunked, gzip", "PUT", T(BAD_URL), "Transfer-Encoding: chunked, gzip\r\n", BODY("3\r\nabc\r\n0\r\n\r\n"), 400, "invalid-transfer-encoding"},
    {"chunked with an empty coding after it", "PUT", T(BAD_URL), "Transfer-Encoding: chunked,\r\n", BODY("3\r\nabc\r\n0\r\n\r\n"), 400, "invalid-transfer-encoding"},
    {"chunked, chunked", "PUT", T(BAD_URL), "Transfer-Encoding: chunked, chunked\r\n", BODY("3\r\nabc\r\n0\r\n\r\n"), 400, "invalid-transfer-encoding"},
    {"chunked in two headers", "PUT", T(BAD_URL), "Transfer-Encoding: chunked\r\nTransfer-Encoding: chunked\r\n", BODY("3\r\nabc\r\n0\r\n\r\n"), 400, "invalid-transfer-encoding"},
    {"gzip, chunked", "PUT", T(BAD_URL), "Transfer-Encoding: gzip, chunked\r\n", BODY("3\r\nabc\r\n0\r\n\r\n"), 501, "unsupported-transfer-encoding"},
    {"a chunk size that is not hex", RAW_PUT("Transfer-Encoding: chunked\r\n\r\nzz\r\nab\r\n0\r\n\r\n"), 400, "invalid-transfer-encoding"},
    {"a negative chunk size", RAW_PUT("Transfer-Encoding: chunked\r\n\r\n-5\r\nhello\r\n0\r\n\r\n"), 400, "invalid-transfer-encoding"},
    {"a chunk size past 2^64", RAW_PUT("Transfer-Encoding: chunked\r\n\r\n10000000000000000\r\nab\r\n"), 413, "body-too-large"},

    /* ---- HTTP versions and heads ---- */
    {"HTTP/1.2", RAW("GET /healthz HTTP/1.2\r\nHost: localhost\r\n\r\n"), 505, "http-version-not-supported"},
    {"HTTP/1.9", RAW("GET /v1/files HTTP/1.9\r\nHost: localhost\r\n\r\n"), 505, "http-version-not-supported"},
    {"HTTP/2.0", RAW("GET /healthz HTTP/2.0\r\nHost: localhost\r\n\r\n"), 505, "http-version-not-supported"},
    {"HTTP/0.9 named", RAW("GET /healthz HTTP/0.9\r\nHost: localhost\r\n\r\n"), 505, "http-version-not-supported"},
    {"the HTTP/2 preface", RAW("PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n"), 505, "http-version-not-supported"},
    {"a request line without a version (HTTP/0.9)", RAW("GET /healthz\r\n\r\n"), 505, "http-version-not-supported"},
    {"a request line without a space", RAW("GETnospace\r\n\r\n"), 400, "invalid-path"},
    {"a version in lower case", RAW("GET /healthz http/1.1\r\nHost: localhost\r\n\r\n"), 505, "http-version-not-supported"},
    {"a chunk-size line past 4 KiB", RAWGEN(gen_long_chunk_line), 400, "invalid-transfer-encoding"},
    {"a Content-Length with a blank after its digits", RAW_PUT("Content-Length: 2 \r\n\r\n{}"), 400, "invalid-content-length"},
    {"a Content-Length with a tab after its digits", RAW_PUT("Content-Length: 2\t\r\n\r\n{}"), 400, "invalid-content-length"},
    {"a blank between a chunk size and its extension", RAW_PUT("Transfer-Encoding: chunked\r\n\r\n2 ;x\r\n{}\r\n0\r\n\r\n"), 400, "invalid-transfer-encoding"},
    {"a tab after a chunk size", RAW_PUT("Transfer-Encoding: chunked\r\n\r\n2\t\r\n{}\r\n0\r\n\r\n"), 400, "invalid-transfer-encoding"},
    {"an empty line before the first chunk", RAW_PUT("Transfer-Encoding: chunked\r\n\r\n\r\n2\r\n{}\r\n0\r\n\r\n"), 400, "invalid-transfer-encoding"},
    {"a chunk longer than its size", RAW_PUT("Transfer-Encoding: chunked\r\n\r\n2\r\n{}X\r\n0\r\n\r\n"), 400, "invalid-transfer-encoding"},
    {"a trailer line without a colon", RAW_PUT("Transfer-Encoding: chunked\r\n\r\n2\r\n{}\r\n0\r\nnonsense\r\n\r\n"), 400, "invalid-header"},
    {"a request line ending in a space", RAW("GET /healthz HTTP/1.1 \r\nHost: localhost\r\nConnection: close\r\n\r\n"), 400, "invalid-path"},
    {"a CR inside the request line", RAW("GET /healthz HTTP/1.1\rHost: localhost\r\nConnection: close\r\n\r\n"), 400, "invalid-path"},
    {"a CR inside a header line", RAW("GET /healthz HTTP/1.1\r\nHost: localhost\rX: y\r\nConnection: close\r\n\r\n"), 400, "invalid-header"},
    {"HTTP/1.1 without Host", RAW("GET /healthz HTTP/1.1\r\nConnection: close\r\n\r\n"), 400, "invalid-host"},
    {"HTTP/1.1 with two Host headers", RAW("GET /healthz HTTP/1.1\r\nHost: localhost\r\nHost: localhost\r\nConnection: close\r\n\r\n"), 400, "invalid-host"},
    {"HTTP/1.0 with two Host headers", RAW("GET /healthz HTTP/1.0\r\nHost: localhost\r\nHost: 127.0.0.1\r\n\r\n"), 400, "invalid-host"},
    {"a space before Host's colon", RAW("GET /healthz HTTP/1.1\r\nHost : t\r\nConnection: close\r\n\r\n"), 400, "invalid-header"},
    {"a space inside a header name", RAW("GET /healthz HTTP/1.1\r\nHost: localhost\r\nX Note: a\r\nConnection: close\r\n\r\n"), 400, "invalid-header"},
    {"a header name with a slash", RAW("GET /healthz HTTP/1.1\r\nHost: localhost\r\nX/Note: a\r\nConnection: close\r\n\r\n"), 400, "invalid-header"},
    {"a header line without a colon", RAW("GET /healthz HTTP/1.1\r\nHost: localhost\r\nnonsense\r\nConnection: close\r\n\r\n"), 400, "invalid-header"},
    {"a folded header (obs-fold)", RAW("GET /healthz HTTP/1.1\r\nHost: localhost\r\nX-Note: a\r\n  folded\r\nConnection: close\r\n\r\n"), 400, "invalid-header"},
    {"a header folded with a tab", RAW("GET /healthz HTTP/1.1\r\nHost: localhost\r\nX-Note: a\r\n\tfolded\r\nConnection: close\r\n\r\n"), 400, "invalid-header"},
    {"a NUL in the last header", RAW("GET /healthz HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\nX-Last: v\0j\r\n\r\n"), 400, "invalid-header"},
    {"a NUL in Transfer-Encoding", RAW_PUT("Transfer-Encoding: chunked\0, gzip\r\n\r\n3\r\nabc\r\n0\r\n\r\n"), 400, "invalid-header"},
    {"two Authorization headers", RAW("DELETE " BAD_URL " HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n" AUTH "Authorization: Bearer other\r\n\r\n"), 400, "invalid-header"},

    /* ---- JSON bodies ---- */
    {"an empty body", "PUT", T(BAD_URL), NULL, BODY(""), 400, "empty-body"},
    {"a body of whitespace", "PUT", T(BAD_URL), NULL, BODY("  \n\t "), 400, "empty-body"},
    {"a byte order mark alone", "PUT", T(BAD_URL), NULL, BODY("\xef\xbb\xbf"), 400, "empty-body"},
    {"two commas in an array", "PUT", T(BAD_URL), NULL, BODY(DOC("[{\"id\":\"a\"},,{\"id\":\"b\"}]")), 400, "invalid-json"},
    {"a comma before the first element", "PUT", T(BAD_URL), NULL, BODY(DOC("[,{\"id\":\"a\"}]")), 400, "invalid-json"},
    {"two commas in an object", "PUT", T(BAD_URL), NULL, BODY("{\"file_version\":\"0.6.0.0\",,\"asset_info\":{}}"), 400, "invalid-json"},
    {"a comma alone in an array", "PUT", T(BAD_URL), NULL, BODY(DOC("[,]")), 400, "invalid-json"},
    {"a duplicate key at the top", "PUT", T(BAD_URL), NULL, BODY("{\"file_version\":\"0.6.0.0\",\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"/x.dsf\"}}"), 400, "invalid-json"},
    {"a duplicate key in a node", "PUT", T(BAD_URL), NULL, BODY(DOC("[{\"id\":\"a\",\"id\":\"b\"}]")), 400, "invalid-json"},
    {"a duplicate key in a POST query", "POST", T("/v1/transforms"), NULL, BODY("{" KEYS_FIG ",\"channels\":{\"hip?rotation/x\":1,\"hip?rotation/x\":2}}"), 400, "invalid-json"},
    {"arrays 129 deep", "PUT", T(BAD_URL), NULL, BODY("[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[[]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]]"), 400, "json-too-deep"},
    {"objects 300 deep", "PUT", T(BAD_URL), NULL, GEN(gen_deep_objects), 400, "json-too-deep"},
    {"a POST query 300 deep", "POST", T("/v1/transforms"), NULL, GEN(gen_deep_transform_request), 400, "json-too-deep"},
    {"more values than --max-json-values", "PUT", T(BAD_URL), NULL, GEN(gen_many_values), 413, "too-many-json-values"},
    {"a gzip body cut short", "PUT", T(BAD_URL), NULL, GEN(gen_truncated_gzip), 400, "truncated-body"},
    {"a zlib body cut short", "PUT", T(BAD_URL), NULL, GEN(gen_truncated_zlib), 400, "truncated-body"},
    {"half a gzip magic", "PUT", T(BAD_URL), NULL, BODY("\x1f"), 400, "truncated-body"},
    {"a corrupt gzip body", "PUT", T(BAD_URL), NULL, GEN(gen_corrupt_gzip), 400, "corrupt-body"},
    {"a gzip bomb", "PUT", T(BAD_URL), NULL, GEN(gen_gzip_bomb), 413, "inflated-too-large"},
    {"a gzip bomb of empty arrays (finding 4)", "PUT", T(BAD_URL), NULL, GEN(gen_gzip_bomb_of_values), 413, "too-many-json-values"},
    {"a parse past --max-parse-bytes", "PUT", T(BAD_URL), NULL, GEN(gen_parse_too_large), 413, "parse-too-large"},
    {"a gzip transform query cut short", "POST", T("/v1/transforms"), NULL, GEN(gen_transforms_truncated_gzip), 400, "truncated-body"},
    {"a UTF-16LE body", "PUT", T(BAD_URL), NULL, BODY("\xff\xfe{\0}\0"), 400, "unsupported-encoding"},
    {"a UTF-32LE body", "PUT", T(BAD_URL), NULL, BODY("\xff\xfe\0\0{\0\0\0}\0\0\0"), 400, "unsupported-encoding"},
    {"a UTF-16BE body", "PUT", T(BAD_URL), NULL, BODY("\xfe\xff\0{\0}"), 400, "unsupported-encoding"},
    {"text after the document", "PUT", T(BAD_URL), NULL, BODY(GOOD_DOC " x"), 400, "invalid-json"},
    {"two documents", "PUT", T(BAD_URL), NULL, BODY(GOOD_DOC GOOD_DOC), 400, "invalid-json"},
    {"an unterminated string", "PUT", T(BAD_URL), NULL, BODY("{\"file_version\":\"0.6"), 400, "invalid-json"},
    {"a control byte in a string", "PUT", T(BAD_URL), NULL, BODY("{\"file_version\":\"0.6\x01\"}"), 400, "invalid-json"},
    {"an invalid escape", "PUT", T(BAD_URL), NULL, BODY("{\"file_version\":\"\\x41\"}"), 400, "invalid-json"},
    {"a number past a double", "PUT", T(BAD_URL), NULL, BODY(DOC("[{\"id\":\"a\",\"translation\":[{\"id\":\"x\",\"value\":1e400}]}]")), 400, "invalid-json"},
    {"NaN in a document", "PUT", T(BAD_URL), NULL, BODY(DOC("[{\"id\":\"a\",\"translation\":[{\"id\":\"x\",\"value\":NaN}]}]")), 400, "invalid-json"},
    {"single quotes", "PUT", T(BAD_URL), NULL, BODY("{'file_version':'0.6.0.0'}"), 400, "invalid-json"},
    {"a comment", "PUT", T(BAD_URL), NULL, BODY("{/* c */\"file_version\":\"0.6.0.0\"}"), 400, "invalid-json"},
    {"an empty POST query", "POST", T("/v1/transforms"), NULL, BODY(""), 400, "invalid-request"},
    {"POST /v1/files of a document without an id", "POST", T("/v1/files"), NULL, BODY("{\"file_version\":\"0.6.0.0\",\"asset_info\":{},\"node_library\":[]}"), 400, "missing-asset-id"},

    /* ---- documents that are not good DSON ---- */
    {"a top-level array", "PUT", T(BAD_URL), NULL, BODY("[1,2]"), 422, "not-dson"},
    {"a top-level string", "PUT", T(BAD_URL), NULL, BODY("\"x\""), 422, "not-dson"},
    {"no file_version", "PUT", T(BAD_URL), NULL, BODY("{\"hello\":1}"), 422, "not-dson"},
    {"a node without an id", "PUT", T(BAD_URL), NULL, BODY(DOC("[{\"type\":\"bone\"}]")), 422, "node-missing-id"},
    {"a node whose id is a number", "PUT", T(BAD_URL), NULL, BODY(DOC("[{\"id\":5}]")), 422, "node-missing-id"},
    {"two nodes with one id", "PUT", T(BAD_URL), NULL, BODY(DOC("[{\"id\":\"a\"},{\"id\":\"a\"}]")), 422, "duplicate-node-id"},
    {"parents round two nodes", "PUT", T(BAD_URL), NULL, BODY(DOC("[{\"id\":\"a\",\"parent\":\"#b\"},{\"id\":\"b\",\"parent\":\"#a\"}]")), 422, "parent-cycle"},
    {"a node its own parent", "PUT", T(BAD_URL), NULL, BODY(DOC("[{\"id\":\"a\",\"parent\":\"#a\"}]")), 422, "parent-cycle"},
    {"a parent the file lacks", "PUT", T(BAD_URL), NULL, BODY(DOC("[{\"id\":\"a\",\"parent\":\"#zz\"}]")), 422, "unknown-parent"},
    {"node_library an object", "PUT", T(BAD_URL), NULL, BODY(DOC("{\"id\":\"a\"}")), 422, "invalid-field-type"},
    {"a channel value that is a string", "PUT", T(BAD_URL), NULL, BODY(DOC("[{\"id\":\"a\",\"translation\":[{\"id\":\"x\",\"value\":\"one\"}]}]")), 422, "invalid-field-type"},
    {"a parent that is a number", "PUT", T(BAD_URL), NULL, BODY(DOC("[{\"id\":\"a\",\"parent\":7}]")), 422, "invalid-field-type"},
    {"a transform channel q", "PUT", T(BAD_URL), NULL, BODY(DOC("[{\"id\":\"a\",\"translation\":[{\"id\":\"q\",\"value\":1}]}]")), 422, "invalid-channel"},
    {"a transform channel twice", "PUT", T(BAD_URL), NULL, BODY(DOC("[{\"id\":\"a\",\"rotation\":[{\"id\":\"x\",\"value\":1},{\"id\":\"x\",\"value\":2}]}]")), 422, "invalid-channel"},
    {"rotation order XXX", "PUT", T(BAD_URL), NULL, BODY(DOC("[{\"id\":\"a\",\"rotation_order\":\"XXX\"}]")), 422, "unknown-rotation-order"},
    {"a parent that is not a URI", "PUT", T(BAD_URL), NULL, BODY(DOC("[{\"id\":\"a\",\"parent\":\"nohash\"}]")), 422, "invalid-reference"},
    {"a modifier without an id", "PUT", T(BAD_URL), NULL, BODY(DOCM("[]", "[{\"channel\":{\"id\":\"value\",\"type\":\"float\"}}]")), 422, "modifier-missing-id"},
    {"two modifiers with one id", "PUT", T(BAD_URL), NULL, BODY(DOCM("[]", "[{\"id\":\"m\"},{\"id\":\"m\"}]")), 422, "duplicate-modifier-id"},
    {"more nodes than --max-nodes-per-file", "PUT", T(BAD_URL), NULL, GEN(gen_too_many_nodes), 413, "too-many-nodes"},

    /* ---- formulas ---- */
    {"a formula operation pow", "PUT", T(BAD_URL), NULL, BODY(FORMULA(PUSH_M ",{\"op\":\"pow\"}")), 422, "unknown-formula-operation"},
    {"a push of nothing", "PUT", T(BAD_URL), NULL, BODY(FORMULA("{\"op\":\"push\"}")), 422, "invalid-formula-push"},
    {"a push of a string", "PUT", T(BAD_URL), NULL, BODY(FORMULA(PUSH("\"one\""))), 422, "invalid-formula-push"},
    {"a formula stack underflow", "PUT", T(BAD_URL), NULL, BODY(FORMULA(PUSH("1") ",{\"op\":\"mult\"}")), 422, "formula-stack-underflow"},
    {"two numbers left on the stack", "PUT", T(BAD_URL), NULL, BODY(FORMULA(PUSH("1") "," PUSH("2"))), 422, "formula-stack-result"},
    {"a push url without #", "PUT", T(BAD_URL), NULL, BODY(FORMULA("{\"op\":\"push\",\"url\":\"::::\"}")), 422, "invalid-formula-url"},
    {"a spline count of 1.5", "PUT", T(BAD_URL), NULL, BODY(FORMULA(PUSH_M "," PUSH("[0,0]") "," PUSH("1.5") ",{\"op\":\"spline_linear\"}")), 422, "invalid-formula-spline"},
    {"a knot outside a spline", "PUT", T(BAD_URL), NULL, BODY(FORMULA(PUSH("[0,0]"))), 422, "invalid-formula-spline"},
    {"a formula without an output", "PUT", T(BAD_URL), NULL, BODY(DOCM("[{\"id\":\"a\"}]", "[{\"id\":\"m\",\"formulas\":[{\"operations\":[{\"op\":\"push\",\"val\":1}]}]}]")), 422, "invalid-formula"},
    {"operations that are not an array", "PUT", T(BAD_URL), NULL, BODY(DOCM("[{\"id\":\"a\"}]", "[{\"id\":\"m\",\"formulas\":[{\"output\":\"#a?rotation/x\",\"operations\":5}]}]")), 422, "invalid-formula"},
    {"a formula of 1,025 operations", "PUT", T(BAD_URL), NULL, GEN(gen_formula_too_long), 422, "formula-too-long"},
    {"more formulas than --max-formulas-per-file", "PUT", T(BAD_URL), NULL, GEN(gen_too_many_formulas), 413, "too-many-formulas"},

    /* ---- scenes ---- */
    {"an instance conformed to itself", "PUT", T(SCENE_URL), NULL, BODY(SCENE(INST("Fig", "") "," INST("Shirt", ",\"conform_target\":\"#Shirt\""))), 422, "conform-cycle"},
    {"an instance conformed to its child", "PUT", T(SCENE_URL), NULL, BODY(SCENE(INST("Shirt", ",\"conform_target\":\"#Sleeve\"") "," INST("Sleeve", ",\"parent\":\"#Shirt\""))), 422, "conform-cycle"},
    {"instances conformed to each other", "PUT", T(SCENE_URL), NULL, BODY(SCENE(INST("Fig", "") "," INST("A", ",\"parent\":\"#Fig\",\"conform_target\":\"#B\"") "," INST("B", ",\"parent\":\"#Fig\",\"conform_target\":\"#A\""))), 422, "conform-cycle"},
    {"an instance its own parent", "PUT", T(SCENE_URL), NULL, BODY(SCENE(INST("A", ",\"parent\":\"#A\""))), 422, "parent-cycle"},
    {"instance parents round three", "PUT", T(SCENE_URL), NULL, BODY(SCENE(INST("A", ",\"parent\":\"#C\"") "," INST("B", ",\"parent\":\"#A\"") "," INST("C", ",\"parent\":\"#B\""))), 422, "parent-cycle"},
    {"parent_in_place round two", "PUT", T(SCENE_URL), NULL, BODY(SCENE(INST("A", ",\"parent_in_place\":\"#B\"") "," INST("B", ",\"parent\":\"#A\""))), 422, "parent-cycle"},
    {"an instance without a url", "PUT", T(SCENE_URL), NULL, BODY(SCENE("{\"id\":\"A\"}")), 422, "invalid-instance"},
    {"an instance without an id", "PUT", T(SCENE_URL), NULL, BODY(SCENE("{\"url\":\"" KEYS_PATH "#Fig\"}")), 422, "invalid-instance"},
    {"an animation without a url", "PUT", T(SCENE_URL), NULL, BODY(SCENE_ANIM("{\"keys\":[[0,1]]}")), 422, "invalid-animation"},
    {"an animation with bad keys", "PUT", T(SCENE_URL), NULL, BODY(SCENE_ANIM("{\"url\":\"Fig:" KEYS_PATH "#Fig?rotation/x/value\",\"keys\":[[0,\"x\"]]}")), 422, "invalid-animation"},

    /* ---- channel keys and query parameters ---- */
    {"a channel key without ?", "GET", T(TX "&hip=5"), NULL, NOBODY, 400, "invalid-channel-key"},
    {"a channel key with an empty property", "GET", T(TX "&hip%3F=5"), NULL, NOBODY, 400, "invalid-channel-key"},
    {"a channel key with an empty node", "GET", T(TX "&%3Frotation%2Fx=5"), NULL, NOBODY, 400, "invalid-channel-key"},
    {"an axis w", "GET", T(TX "&hip%3Frotation%2Fw=5"), NULL, NOBODY, 400, "unknown-property"},
    {"a property wobble", "GET", T(TX "&hip%3Fwobble%2Fx=5"), NULL, NOBODY, 400, "unknown-property"},
    {"an upper-case axis", "GET", T(TX "&hip%3Frotation%2FX=5"), NULL, NOBODY, 400, "unknown-property"},
    {"one channel key twice", "GET", T(TX "&hip%3Frotation%2Fx=5&hip%3Frotation%2Fx=6"), NULL, NOBODY, 400, "conflicting-channel-keys"},
    {"two spellings of one channel", "POST", T("/v1/transforms"), NULL, BODY("{" KEYS_FIG ",\"channels\":{\"hip?rotation/x\":1,\"#hip?rotation/x\":2}}"), 400, "conflicting-channel-keys"},
    {"an empty channel value", "GET", T(TX "&hip%3Frotation%2Fx="), NULL, NOBODY, 400, "invalid-channel-value"},
    {"a channel key without =", "GET", T(TX "&hip%3Frotation%2Fx"), NULL, NOBODY, 400, "invalid-channel-value"},
    {"a channel value nan", "GET", T(TX "&hip%3Frotation%2Fx=nan"), NULL, NOBODY, 400, "invalid-channel-value"},
    {"a channel value 1e999", "GET", T(TX "&hip%3Frotation%2Fx=1e999"), NULL, NOBODY, 400, "invalid-channel-value"},
    {"time=abc", "GET", T(TX "&time=abc"), NULL, NOBODY, 400, "invalid-parameter"},
    {"time twice", "GET", T(TX "&time=1&time=2"), NULL, NOBODY, 400, "invalid-request"},
    {"figure twice", "GET", T(TX "&" FIG_ARG), NULL, NOBODY, 400, "invalid-request"},
    {"clamp=maybe", "GET", T(TX "&clamp=maybe"), NULL, NOBODY, 400, "invalid-request"},
    {"strict=2", "GET", T(TX "&strict=2"), NULL, NOBODY, 400, "invalid-request"},
    {"include=bogus", "GET", T(TX "&include=bogus"), NULL, NOBODY, 400, "invalid-request"},
    {"an empty figure", "GET", T("/v1/transforms?figure="), NULL, NOBODY, 400, "invalid-uri"},
    {"a figure without #", "GET", T("/v1/transforms?figure=%2Fdata%2Fdsond%2FTest%2FKeys.dsf"), NULL, NOBODY, 400, "invalid-uri"},
    {"a bare word for figure", "GET", T("/v1/transforms?figure=Keys"), NULL, NOBODY, 400, "invalid-uri"},
    {"a query of nothing", "GET", T("/v1/transforms"), NULL, NOBODY, 400, "invalid-request"},
    {"a figure in no file", "GET", T("/v1/transforms?figure=%2Fdata%2Fnope.dsf%23Fig"), NULL, NOBODY, 404, "file-not-found"},
    {"a figure the file lacks", "GET", T("/v1/transforms?figure=%2Fdata%2Fdsond%2FTest%2FKeys.dsf%23Nope"), NULL, NOBODY, 404, "node-not-found"},
    {"a pose not in the cache", "GET", T(TX "&pose=%2FPresets%2Fnope.duf"), NULL, NOBODY, 404, "file-not-found"},
    {"time without a pose", "GET", T(TX "&time=1"), NULL, NOBODY, 400, "invalid-request"},
    {"a node without a file", "GET", T("/v1/transforms?node=%23hip"), NULL, NOBODY, 400, "invalid-uri"},
    {"more channels than --max-channels-per-request", "POST", T("/v1/transforms"), NULL, GEN(gen_too_many_channels), 413, "too-many-channels"},
    {"strict with a key that matches nothing", "POST", T("/v1/transforms"), NULL, BODY("{" KEYS_FIG ",\"strict\":true,\"channels\":{\"nobody?rotation/x\":1}}"), 422, "unmatched-channel-keys"},
    {"values that overflow a transform", "POST", T("/v1/transforms"), NULL, BODY("{" KEYS_FIG ",\"channels\":{\"hip?rotation/x\":1e308,\"hip?scale/x\":1e308,\"hip?translation/x\":1e308}}"), 422, "non-finite-result"},
    {"/v1/nodes without uri", "GET", T("/v1/nodes"), NULL, NOBODY, 400, "invalid-parameter"},
    {"/v1/nodes with an empty uri", "GET", T("/v1/nodes?uri="), NULL, NOBODY, 400, "invalid-parameter"},
    {"/v1/nodes of a bare word", "GET", T("/v1/nodes?uri=hip"), NULL, NOBODY, 400, "invalid-uri"},
    {"/v1/nodes of a file, no node", "GET", T("/v1/nodes?uri=%2Fdata%2Fdsond%2FTest%2FKeys.dsf"), NULL, NOBODY, 400, "invalid-uri"},
    {"/v1/nodes of a node the file lacks", "GET", T("/v1/nodes?uri=%2Fdata%2Fdsond%2FTest%2FKeys.dsf%23nope"), NULL, NOBODY, 404, "node-not-found"},
    {"/v1/modifiers without uri", "GET", T("/v1/modifiers"), NULL, NOBODY, 400, "invalid-parameter"},
    {"/v1/modifiers of one the file lacks", "GET", T("/v1/modifiers?uri=%2Fdata%2Fdsond%2FTest%2FKeys.dsf%23m"), NULL, NOBODY, 404, "modifier-not-found"},
    {"limit=0", "GET", T("/v1/files?limit=0"), NULL, NOBODY, 400, "invalid-parameter"},
    {"limit=1001", "GET", T("/v1/files?limit=1001"), NULL, NOBODY, 400, "invalid-parameter"},
    {"limit=abc", "GET", T("/v1/files?limit=abc"), NULL, NOBODY, 400, "invalid-parameter"},
    {"limit=+5", "GET", T("/v1/files?limit=%2B5"), NULL, NOBODY, 400, "invalid-parameter"},
    {"limit past 2^64", "GET", T("/v1/files?limit=99999999999999999999"), NULL, NOBODY, 400, "invalid-parameter"},
    {"a node cursor never handed out", "GET", T(KEYS_URL "/nodes?cursor=abc"), NULL, NOBODY, 400, "invalid-parameter"},
    {"an unresolved limit of -1", "GET", T("/v1/unresolved?limit=-1"), NULL, NOBODY, 400, "invalid-parameter"},
    {"a modifiers limit of 1.5", "GET", T(KEYS_URL "/modifiers?limit=1.5"), NULL, NOBODY, 400, "invalid-parameter"},
    {"a POST query that is an array", "POST", T("/v1/transforms"), NULL, BODY("[]"), 400, "invalid-request"},
    {"a POST query of nothing", "POST", T("/v1/transforms"), NULL, BODY("{}"), 400, "invalid-request"},
    {"a figure that is a number", "POST", T("/v1/transforms"), NULL, BODY("{\"figure\":5}"), 400, "invalid-request"},
    {"channels that are an array", "POST", T("/v1/transforms"), NULL, BODY("{" KEYS_FIG ",\"channels\":[]}"), 400, "invalid-request"},
    {"a channel value that is a string", "POST", T("/v1/transforms"), NULL, BODY("{" KEYS_FIG ",\"channels\":{\"hip?rotation/x\":\"5\"}}"), 400, "invalid-channel-value"},
    {"a channel value null", "POST", T("/v1/transforms"), NULL, BODY("{" KEYS_FIG ",\"channels\":{\"hip?rotation/x\":null}}"), 400, "invalid-channel-value"},
    {"an unknown member", "POST", T("/v1/transforms"), NULL, BODY("{" KEYS_FIG ",\"bogus\":1}"), 400, "invalid-request"},
    {"nodes that are a string", "POST", T("/v1/transforms"), NULL, BODY("{" KEYS_FIG ",\"nodes\":\"x\"}"), 400, "invalid-request"},
    {"a node that is a number", "POST", T("/v1/transforms"), NULL, BODY("{\"nodes\":[5]}"), 400, "invalid-request"},
    {"clamp that is a string", "POST", T("/v1/transforms"), NULL, BODY("{" KEYS_FIG ",\"clamp\":\"yes\"}"), 400, "invalid-request"},
    {"time that is a string", "POST", T("/v1/transforms"), NULL, BODY("{" KEYS_FIG ",\"time\":\"1\"}"), 400, "invalid-request"},
    {"a pose that is a number", "POST", T("/v1/transforms"), NULL, BODY("{" KEYS_FIG ",\"pose\":5}"), 400, "invalid-request"},
    {"a file not in the cache", "GET", T("/v1/files/data/dsond/Test/Nope.dsf"), NULL, NOBODY, 404, "file-not-found"},
    {"a file's unknown list", "GET", T(KEYS_URL "/bogus"), NULL, NOBODY, 404, "file-not-found"},

    /* ---- negotiation, Host and Origin, conditional writes ---- */
    {"an Accept that excludes JSON", "GET", T("/v1/files"), "Accept: image/png\r\n", NOBODY, 406, "not-acceptable"},
    {"Accept with JSON at q=0", "GET", T("/v1/files"), "Accept: application/json;q=0\r\n", NOBODY, 406, "not-acceptable"},
    {"an Accept-Encoding that refuses every coding", "GET", T("/v1/files"), "Accept-Encoding: identity;q=0, *;q=0\r\n", NOBODY, 406, "not-acceptable"},
    {"an upload labelled text/html", "PUT", T(BAD_URL), "Content-Type: text/html\r\n", BODY(GOOD_DOC), 415, "unsupported-media-type"},
    {"an upload in Content-Encoding br", "PUT", T(BAD_URL), "Content-Encoding: br\r\n", BODY(GOOD_DOC), 415, "unsupported-content-encoding"},
    {"a Host dsond does not answer to", RAW("GET /v1/files HTTP/1.1\r\nHost: rebind.example\r\nConnection: close\r\n\r\n"), 421, "misdirected-host"},
    {"a Host that is not a host", RAW("GET /v1/files HTTP/1.1\r\nHost: a b\r\nConnection: close\r\n\r\n"), 400, "invalid-host"},
    {"a write from another site's page", "PUT", T(BAD_URL), "Origin: http://evil.example\r\n", BODY(GOOD_DOC), 403, "origin-not-allowed"},
    {"a write from Origin null", "DELETE", T(KEYS_URL), "Origin: null\r\n", NOBODY, 403, "origin-not-allowed"},
    {"If-Match for a file that is not there", "PUT", T(BAD_URL), "If-Match: \"nope\"\r\n", BODY(GOOD_DOC), 412, "precondition-failed"},
    {"If-Match with a stale tag", "DELETE", T(KEYS_URL), "If-Match: \"0000\"\r\n", NOBODY, 412, "precondition-failed"},

    /* ---- the bearer token ---- */
    {"PUT without a token", "PUT", T(BAD_URL), ANON, BODY(GOOD_DOC), 401, "unauthorized"},
    {"PUT with a wrong token", "PUT", T(BAD_URL), "Authorization: Bearer wrong\r\n", BODY(GOOD_DOC), 403, "forbidden"},
    {"PUT with Basic credentials", "PUT", T(BAD_URL), "Authorization: Basic YmFkaW5wdXQ6dG9rZW4=\r\n", BODY(GOOD_DOC), 401, "unauthorized"},
    {"Bearer with no token", "PUT", T(BAD_URL), "Authorization: Bearer\r\n", BODY(GOOD_DOC), 401, "unauthorized"},
    {"the token without its scheme", "PUT", T(BAD_URL), "Authorization: " TOKEN "\r\n", BODY(GOOD_DOC), 401, "unauthorized"},
    {"the token cut short", "PUT", T(BAD_URL), "Authorization: Bearer badinput-token-7f3a9\r\n", BODY(GOOD_DOC), 403, "forbidden"},
    {"the token and one more byte", "PUT", T(BAD_URL), "Authorization: Bearer " TOKEN "x\r\n", BODY(GOOD_DOC), 403, "forbidden"},
    {"the token in upper case", "PUT", T(BAD_URL), "Authorization: Bearer BADINPUT-TOKEN-7F3A9C\r\n", BODY(GOOD_DOC), 403, "forbidden"},
    {"POST /v1/files without a token", "POST", T("/v1/files"), ANON, BODY(GOOD_DOC), 401, "unauthorized"},
    {"DELETE without a token", "DELETE", T(KEYS_URL), ANON, NOBODY, 401, "unauthorized"},
    {"DELETE with a wrong token", "DELETE", T(KEYS_URL), "Authorization: Bearer wrong\r\n", NOBODY, 403, "forbidden"},
    {"a scan without a token", "POST", T("/v1/scan"), ANON, NOBODY, 401, "unauthorized"},
    {"a scan with no content roots", "POST", T("/v1/scan"), NULL, NOBODY, 409, "no-content-roots"},
    {"DELETE of a file not in the cache", "DELETE", T(BAD_URL), NULL, NOBODY, 404, "file-not-found"},
};
/* clang-format on */

#define LINE_COUNT (sizeof lines / sizeof lines[0])

/* ---- generators ---- */

static char *text_copy(const char *text, size_t len, size_t *out_len)
{
    char *copy = malloc(len + 1);
    if (copy != NULL) {
        memcpy(copy, text, len);
        copy[len] = '\0';
        *out_len = len;
    }
    return copy;
}

/* `count` copies of `unit` between `open` and `close` (new). */
static char *repeat(const char *open, const char *unit, size_t count, const char *close,
                    size_t *len)
{
    size_t open_len = strlen(open), unit_len = strlen(unit), close_len = strlen(close);
    size_t total = open_len + unit_len * count + close_len;
    char *text = malloc(total + 1), *p = text;
    if (text == NULL)
        return NULL;
    memcpy(p, open, open_len);
    p += open_len;
    for (size_t i = 0; i < count; i++, p += unit_len)
        memcpy(p, unit, unit_len);
    memcpy(p, close, close_len);
    p += close_len;
    *p = '\0';
    *len = total;
    return text;
}

static char *gzipped(char *text, size_t text_len, int window_bits, size_t *len)
{
    if (text == NULL)
        return NULL;
    unsigned char *packed = api_deflate(text, text_len, window_bits, len);
    free(text);
    return (char *)packed;
}

/* `text` compressed (new): windowBits 31 = gzip, 15 = zlib. */
static char *packed_text(const char *text, int window_bits, size_t *len)
{
    size_t text_len = 0;
    char *copy = text_copy(text, strlen(text), &text_len);
    return gzipped(copy, text_len, window_bits, len);
}

/* `value` as compact JSON (new; `value` is stolen). */
static char *dumped(json_t *value, size_t *len)
{
    char *text = json_dumps(value, JSON_COMPACT);
    json_decref(value);
    if (text != NULL)
        *len = strlen(text);
    return text;
}

static char *gen_deep_objects(size_t *len)
{
    char *open = NULL, *close = NULL;
    size_t open_len, close_len;
    open = repeat("", "{\"a\":", 300, "", &open_len);
    close = repeat("1", "}", 300, "", &close_len);
    char *text = NULL;
    if (open != NULL && close != NULL && (text = malloc(open_len + close_len + 1)) != NULL) {
        memcpy(text, open, open_len);
        memcpy(text + open_len, close, close_len + 1);
        *len = open_len + close_len;
    }
    free(open);
    free(close);
    return text;
}

static char *gen_deep_transform_request(size_t *len)
{
    size_t inner_len;
    char *inner = gen_deep_objects(&inner_len);
    if (inner == NULL)
        return NULL;
    char *text = NULL;
    int n = asprintf(&text, "{" KEYS_FIG ",\"channels\":%s}", inner);
    free(inner);
    if (n < 0)
        return NULL;
    *len = (size_t)n;
    return text;
}

/* 200,001 values: one past the suite's --max-json-values. */
static char *gen_many_values(size_t *len)
{
    return repeat(DOC_OPEN "\"node_library\":[0", ",0", 200000, "]}", len);
}

/* 9 MiB of spaces and then a document: past --max-inflated-bytes (8M). */
static char *gen_gzip_bomb(size_t *len)
{
    size_t text_len;
    char *text = repeat("", "        ", 9 * 1024 * 1024 / 8, GOOD_DOC, &text_len);
    return gzipped(text, text_len, 31, len);
}

/* Finding 4: "[" then "[]," a million times, 3 MB inflated, 10 KB sent. */
static char *gen_gzip_bomb_of_values(size_t *len)
{
    size_t text_len;
    char *text = repeat("[", "[],", 1000000, "[]]", &text_len);
    return gzipped(text, text_len, 31, len);
}

static char *gen_truncated(int window_bits, size_t *len)
{
    char *packed = packed_text(GOOD_DOC, window_bits, len);
    if (packed != NULL)
        *len /= 2;
    return packed;
}

static char *gen_truncated_gzip(size_t *len)
{
    return gen_truncated(31, len);
}

static char *gen_truncated_zlib(size_t *len)
{
    return gen_truncated(15, len);
}

static char *gen_corrupt_gzip(size_t *len)
{
    char *packed = packed_text(GOOD_DOC, 31, len);
    /* The header stays; the deflate data after it is replaced. */
    if (packed != NULL)
        for (size_t i = 10; i < *len; i++)
            packed[i] = (char)0xff;
    return packed;
}

/* 150,000 strings of 40 bytes: under the value limit, but each costs
 * jansson about 100 bytes, far past 4 MiB; gzipped under the body limit. */
static char *gen_parse_too_large(size_t *len)
{
    size_t text_len;
    /* One node that is big once parsed: the limit bounds each kept object. */
    char *text = repeat(DOC_OPEN "\"node_library\":[{\"id\":\"n\",\"label\":\"n\",\"x\":[\"\"",
                        ",\"0123456789012345678901234567890123456789\"", 150000, "]}]}", &text_len);
    return gzipped(text, text_len, 31, len);
}

/* 501 nodes, one past --max-nodes-per-file. */
static char *gen_too_many_nodes(size_t *len)
{
    json_t *nodes = json_array();
    for (int i = 0; i < 501; i++) {
        char id[16];
        snprintf(id, sizeof id, "n%d", i);
        json_array_append_new(nodes, json_pack("{s:s}", "id", id));
    }
    return dumped(json_pack("{s:s, s:{s:s}, s:o}", "file_version", "0.6.0.0", "asset_info", "id",
                            BAD_PATH, "node_library", nodes),
                  len);
}

/* A modifier with `count` formulas of `ops` operations each (new). */
static char *formulas_doc(int count, int ops, size_t *len)
{
    json_t *formulas = json_array();
    for (int f = 0; f < count; f++) {
        json_t *operations = json_array();
        json_array_append_new(operations, json_pack("{s:s, s:i}", "op", "push", "val", 1));
        for (int o = 1; o < ops; o++)
            json_array_append_new(operations, json_pack("{s:s}", "op", "neg"));
        json_array_append_new(
            formulas, json_pack("{s:s, s:o}", "output", "#a?rotation/x", "operations", operations));
    }
    json_t *doc = json_pack("{s:s, s:{s:s}, s:[{s:s}], s:[{s:s, s:{s:s, s:s}, s:o}]}",
                            "file_version", "0.6.0.0", "asset_info", "id", BAD_PATH, "node_library",
                            "id", "a", "modifier_library", "id", "m", "channel", "id", "value",
                            "type", "float", "formulas", formulas);
    return dumped(doc, len);
}

static char *gen_too_many_formulas(size_t *len)
{
    return formulas_doc(101, 1, len);
}

static char *gen_formula_too_long(size_t *len)
{
    return formulas_doc(1, 1025, len);
}

/* 51 channel keys, one past --max-channels-per-request. */
static char *gen_too_many_channels(size_t *len)
{
    json_t *channels = json_object();
    for (int i = 0; i < 51; i++) {
        char key[32];
        snprintf(key, sizeof key, "n%d?rotation/x", i);
        json_object_set_new(channels, key, json_integer(1));
    }
    return dumped(json_pack("{s:s, s:o}", "figure", KEYS_PATH "#Fig", "channels", channels), len);
}

/* "/data/" and 'p's, a '/' every 100 bytes, `len` bytes in all (new). */
static char *long_path(size_t len)
{
    char *path = malloc(len + 1);
    if (path == NULL)
        return NULL;
    memcpy(path, "/data/", 6);
    for (size_t i = 6; i < len; i++)
        path[i] = i % 100 == 0 ? '/' : 'p';
    path[len] = '\0';
    return path;
}

/* `before`, a 5,000-byte content path, `after` (new). */
static char *around_long_path(const char *before, const char *after, size_t *len)
{
    char *path = long_path(5000), *text = NULL;
    int n = path != NULL ? asprintf(&text, "%s%s%s", before, path, after) : -1;
    free(path);
    if (n < 0)
        return NULL;
    *len = (size_t)n;
    return text;
}

static char *gen_long_asset_id(size_t *len)
{
    return around_long_path("{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"",
                            "\"},\"node_library\":[]}", len);
}

static char *gen_long_parent(size_t *len)
{
    return around_long_path(DOC_OPEN "\"node_library\":[{\"id\":\"a\",\"parent\":\"", "#b\"}]}",
                            len);
}

static char *gen_long_figure(size_t *len)
{
    return around_long_path("{\"figure\":\"", "#Fig\"}", len);
}

static char *gen_transforms_truncated_gzip(size_t *len)
{
    char *packed = packed_text("{" KEYS_FIG "}", 31, len);
    if (packed != NULL)
        *len -= 6;
    return packed;
}

/* A whole request: `method` of `target`, `extra` header bytes, a body. */
static char *request_text(const char *method, const char *target, const char *extra,
                          const char *body, size_t *len)
{
    const char *const blocks[] = {"Connection: close\r\n" AUTH, extra, NULL};
    return raw_request(method, target, strlen(target), blocks, body, strlen(body), true, len);
}

static char *long_path_request(const char *method, size_t path_len, const char *body, size_t *len)
{
    char *path = long_path(path_len), *target = NULL;
    if (path == NULL || asprintf(&target, "/v1/files%s", path) < 0) {
        free(path);
        return NULL;
    }
    char *text = request_text(method, target, "", body, len);
    free(path);
    free(target);
    return text;
}

static char *gen_put_long_path(size_t *len)
{
    return long_path_request("PUT", 4097, GOOD_DOC, len);
}

static char *gen_get_long_path(size_t *len)
{
    return long_path_request("GET", 5000, "", len);
}

static char *gen_delete_long_path(size_t *len)
{
    return long_path_request("DELETE", 5000, "", len);
}

/* `prefix` and `pad` 'a's as the target. */
static char *padded_target(const char *prefix, size_t pad, size_t *len)
{
    size_t target_len;
    char *target = repeat(prefix, "a", pad, "", &target_len);
    char *text = target != NULL ? request_text("GET", target, "", "", len) : NULL;
    free(target);
    return text;
}

/* A chunked upload whose chunk-size line goes on past 4 KiB (zeros, which
 * are hex: only the line's length is wrong). */
static char *gen_long_chunk_line(size_t *len)
{
    static const char head[] =
        "PUT " BAD_URL " HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n" AUTH
        "Transfer-Encoding: chunked\r\n\r\n";
    size_t zeros = 5000;
    char *r = malloc(sizeof head + zeros + 16);
    if (r == NULL)
        return NULL;
    memcpy(r, head, sizeof head - 1);
    memset(r + sizeof head - 1, '0', zeros);
    memcpy(r + sizeof head - 1 + zeros, "5\r\nhello\r\n", 11);
    *len = sizeof head - 1 + zeros + 11;
    return r;
}

static char *gen_long_target(size_t *len)
{
    return padded_target("/v1/files/", 20 * 1024, len);
}

static char *gen_long_query(size_t *len)
{
    return padded_target("/v1/transforms?figure=", 20 * 1024, len);
}

static char *gen_huge_target(size_t *len)
{
    return padded_target("/v1/files/", 200 * 1024, len);
}

/* `count` headers of `size` bytes each. */
static char *padded_headers(size_t count, size_t size, size_t *len)
{
    char *extra = malloc(count * (size + 32) + 1), *p = extra;
    if (extra == NULL)
        return NULL;
    for (size_t i = 0; i < count; i++) {
        p += sprintf(p, "X-Pad-%zu: ", i);
        memset(p, 'b', size);
        p += size;
        p += sprintf(p, "\r\n");
    }
    *p = '\0';
    char *text = request_text("GET", "/healthz", extra, "", len);
    free(extra);
    return text;
}

static char *gen_big_header(size_t *len)
{
    return padded_headers(1, 40 * 1024, len);
}

static char *gen_many_headers(size_t *len)
{
    return padded_headers(400, 100, len);
}

static char *gen_huge_header(size_t *len)
{
    return padded_headers(1, 200 * 1024, len);
}

/* Chunks of 64 KiB, 2 MiB and a little more in all: past the limit only
 * once they are in. */
static char *gen_chunked_too_large(size_t *len)
{
    size_t chunk = 64 * 1024, chunks = 33;
    size_t cap = chunks * (chunk + 16) + 512;
    char *text = malloc(cap), *p = text;
    if (text == NULL)
        return NULL;
    p += sprintf(p, "PUT " BAD_URL " HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n" AUTH
                    "Transfer-Encoding: chunked\r\n\r\n");
    for (size_t c = 0; c < chunks; c++) {
        p += sprintf(p, "%zx\r\n", chunk);
        memset(p, ' ', chunk);
        p += chunk;
        p += sprintf(p, "\r\n");
    }
    p += sprintf(p, "0\r\n\r\n");
    *len = (size_t)(p - text);
    return text;
}

/* ---- sending and reading ---- */

struct reply {
    int status; /* of the status line; 0 when none arrived */
    char content_type[128];
    char *text; /* every byte received, NUL-terminated */
    size_t len;
    const char *body; /* into text, after the head */
    size_t body_len;
    json_t *json; /* the body parsed, or NULL */
    bool closed;  /* the server closed the connection */
};

static void reply_free(struct reply *r)
{
    free(r->text);
    json_decref(r->json);
    memset(r, 0, sizeof *r);
}

static const char *describe(const struct reply *r)
{
    static char text[700];
    snprintf(text, sizeof text, "status %d (%s): %.600s", r->status,
             r->closed ? "closed" : "left open", r->text != NULL ? r->text : "(nothing)");
    return text;
}

/*
 * Sends `len` bytes on a new connection and reads the first answer: until
 * its head and Content-Length bytes of body are in, the server closes, or
 * 10 s pass; then whether the server closes after it.
 */
static void exchange(int port, const char *request, size_t len, struct reply *out)
{
    struct raw_exchange e;
    memset(out, 0, sizeof *out);
    raw_exchange(port, request, len, 10, RAW_ONE_ANSWER, &e);
    if (e.text == NULL)
        return;
    out->text = e.text;
    out->len = e.len;
    out->closed = e.closed;
    if (strncmp(out->text, "HTTP/1.", 7) == 0 && out->len >= 12)
        out->status = atoi(out->text + 9);
    const char *end = strstr(out->text, "\r\n\r\n");
    if (end != NULL) {
        raw_head_value(out->text, (size_t)(end - out->text), "Content-Type", out->content_type,
                       sizeof out->content_type);
        out->body = end + 4;
        out->body_len = out->len - (size_t)(out->body - out->text);
        out->json = json_loadb(out->body, out->body_len, 0, NULL);
    }
}

/* The request of a line (new): as written, made, or built from its columns. */
static char *build_request(const struct line *l, size_t *len)
{
    if (l->method == NULL) {
        if (l->make != NULL)
            return l->make(len);
        return text_copy(l->target, l->target_len, len);
    }
    size_t body_len = l->body_len;
    char *made = NULL;
    const char *body = l->body;
    if (l->make != NULL) {
        made = l->make(&body_len);
        if (made == NULL)
            return NULL;
        body = made;
    }
    const char *headers = l->headers != NULL ? l->headers : "";
    bool token = l->headers != ANON && strstr(headers, "Authorization:") == NULL;
    bool framed =
        strstr(headers, "Content-Length:") != NULL || strstr(headers, "Transfer-Encoding:") != NULL;
    const char *const blocks[] = {"Connection: close\r\n", token ? AUTH : "", headers, NULL};
    bool length = !framed &&
                  (body != NULL || strcmp(l->method, "PUT") == 0 || strcmp(l->method, "POST") == 0);
    char *text =
        raw_request(l->method, l->target, l->target_len, blocks, body, body_len, length, len);
    free(made);
    return text;
}

/* ---- what must hold after every line ---- */

struct baseline {
    char *known; /* the known query's answer */
    char *files; /* GET /v1/files */
};

static char *get_body(int port, const char *target, int *status)
{
    static const char *const close_it[] = {"Connection: close\r\n", NULL};
    size_t len = 0;
    char *request = raw_request("GET", target, strlen(target), close_it, NULL, 0, false, &len);
    struct reply r = {0};
    if (request != NULL)
        exchange(port, request, len, &r);
    free(request);
    *status = r.status;
    char *body = r.body != NULL ? text_copy(r.body, r.body_len, &(size_t){0}) : NULL;
    reply_free(&r);
    return body;
}

static void check_unharmed(int port, const struct baseline *base, const char *after)
{
    int status;
    char *body = get_body(port, "/healthz", &status);
    CHECK_MSG(status == 200 && body != NULL && strcmp(body, HEALTHZ_ANSWER) == 0,
              "after \"%s\": /healthz answers %d %s", after, status, body ? body : "");
    free(body);
    body = get_body(port, KNOWN_QUERY, &status);
    CHECK_MSG(status == 200 && body != NULL && strcmp(body, base->known) == 0,
              "after \"%s\": the known query answers %d and %zu bytes, not its %zu bytes", after,
              status, body ? strlen(body) : 0, strlen(base->known));
    free(body);
    body = get_body(port, "/v1/files", &status);
    CHECK_MSG(status == 200 && body != NULL && strcmp(body, base->files) == 0,
              "after \"%s\": the file list changed: %s", after, body ? body : "");
    free(body);
}

/* ---- the suite ---- */

static bool start(struct api_server *s, char *token_file, size_t size)
{
    char dir[] = "/tmp/dsond-badinput-XXXXXX";
    if (mkdtemp(dir) == NULL) {
        harness_fail(__FILE__, __LINE__, "mkdtemp: %s", strerror(errno));
        return false;
    }
    snprintf(token_file, size, "%s/token", dir);
    FILE *f = fopen(token_file, "w");
    if (f == NULL || fputs(TOKEN "\n", f) < 0 || fclose(f) != 0) {
        harness_fail(__FILE__, __LINE__, "cannot write %s", token_file);
        return false;
    }
    char token_arg[400];
    snprintf(token_arg, sizeof token_arg, "--token-file=%s", token_file);
    const char *const args[] = {token_arg,
                                "--max-body-bytes=2M",
                                "--max-inflated-bytes=8M",
                                "--max-json-values=200000",
                                "--max-parse-bytes=4M",
                                "--max-nodes-per-file=500",
                                "--max-formulas-per-file=100",
                                "--max-channels-per-request=50",
                                NULL};
    return api_start(s, args);
}

static void remove_token(const char *token_file)
{
    unlink(token_file);
    char dir[400];
    snprintf(dir, sizeof dir, "%s", token_file);
    char *slash = strrchr(dir, '/');
    if (slash != NULL) {
        *slash = '\0';
        rmdir(dir);
    }
}

/* One line: its answer, then the daemon unharmed. Returns whether the line
 * met a known deviation of libmicrohttpd's. */
static bool run_line(int port, const struct line *l, const struct baseline *base)
{
    size_t len = 0;
    char *request = build_request(l, &len);
    if (request == NULL) {
        harness_fail(__FILE__, __LINE__, "%s: cannot build the request", l->what);
        return false;
    }
    struct reply r;
    exchange(port, request, len, &r);
    free(request);
    bool known = false;
    const char *code = api_json_str(r.json, "code");
    bool is_problem = strncmp(r.content_type, "application/problem+json", 24) == 0;
    if (r.status != l->status) {
        harness_fail(__FILE__, __LINE__, "%s: expected %d %s, got %s", l->what, l->status, l->code,
                     describe(&r));
    } else if (l->known_mhd) {
        /* libmicrohttpd's own answer: the status is right, the body HTML. */
        if (is_problem && code != NULL && strcmp(code, l->code) == 0)
            harness_fail(__FILE__, __LINE__,
                         "%s: now answered as problem+json %s; drop its KNOWN_MHD mark", l->what,
                         code);
        else if (!r.closed)
            harness_fail(__FILE__, __LINE__,
                         "%s: libmicrohttpd's refusal left the "
                         "connection open: %s",
                         l->what, describe(&r));
        known = true;
    } else {
        CHECK_MSG(is_problem, "%s: Content-Type \"%s\", not problem+json: %s", l->what,
                  r.content_type, describe(&r));
        CHECK_MSG(code != NULL && strcmp(code, l->code) == 0, "%s: code %s, expected %s: %s",
                  l->what, code != NULL ? code : "(none)", l->code, describe(&r));
        json_t *status = json_object_get(r.json, "status");
        CHECK_MSG(json_is_integer(status) && json_integer_value(status) == l->status,
                  "%s: the problem's status is not %d: %s", l->what, l->status, describe(&r));
        CHECK_MSG(api_json_str(r.json, "detail") != NULL, "%s: the problem has no detail", l->what);
    }
    reply_free(&r);
    check_unharmed(port, base, l->what);
    return known;
}

TEST(every_bad_input_is_refused_and_changes_nothing)
{
    struct api_server s;
    char token_file[400];
    if (!start(&s, token_file, sizeof token_file))
        return;
    /* The known file and its known answer. */
    size_t len = 0;
    const char *dir = getenv("DSOND_FIXTURES");
    char path[512];
    snprintf(path, sizeof path, "%s/api_keys.dsf", dir != NULL && dir[0] ? dir : "tests/fixtures");
    char *data = harness_read_file(path, &len);
    CHECK_MSG(data != NULL, "cannot read %s", path);
    static const char *const put_headers[] = {"Connection: close\r\n" AUTH, NULL};
    size_t put_len = 0;
    char *put = data != NULL ? raw_request("PUT", KEYS_URL, strlen(KEYS_URL), put_headers, data,
                                           len, true, &put_len)
                             : NULL;
    struct reply r = {0};
    if (put != NULL)
        exchange(s.port, put, put_len, &r);
    CHECK_MSG(r.status == 201, "PUT " KEYS_URL ": %s", describe(&r));
    reply_free(&r);
    free(put);
    free(data);
    struct baseline base = {0};
    int status = 0;
    base.known = get_body(s.port, KNOWN_QUERY, &status);
    CHECK_INT(status, 200);
    base.files = get_body(s.port, "/v1/files", &status);
    CHECK_INT(status, 200);
    size_t known = 0;
    if (base.known != NULL && base.files != NULL) {
        for (size_t i = 0; i < LINE_COUNT; i++)
            known += run_line(s.port, &lines[i], &base);
    }
    printf("# %zu bad inputs, %zu of them refused by libmicrohttpd itself in HTML (KNOWN_MHD)\n",
           LINE_COUNT, known);
    CHECK_MSG(LINE_COUNT >= 150, "only %zu lines", LINE_COUNT);
    free(base.known);
    free(base.files);
    CHECK_INT(api_server_stop(&s), 0);
    api_server_cleanup(&s);
    remove_token(token_file);
}

/* What the suite's target checks must not refuse: the three forms of a
 * request target, trailing blanks of a value, an empty value. */
TEST(targets_in_every_form_and_plain_heads_are_served)
{
    struct api_server s;
    char token_file[400];
    if (!start(&s, token_file, sizeof token_file))
        return;
    static const struct {
        const char *request;
        int status;
    } cases[] = {
        {"GET http://t:8080/healthz HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n", 200},
        {"GET HTTP://t/v1/files?limit=1 HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n",
         200},
        {"GET https://t HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n", 200},
        {"OPTIONS * HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n", 204},
        {"GET /healthz HTTP/1.1\r\nHost: localhost\r\nX-Note:   spaced   \r\nConnection: "
         "close\r\n\r\n",
         200},
        {"GET /healthz HTTP/1.1\r\nHost: localhost\r\nCookie: a=b; c=d\r\nX-Empty:\r\n"
         "Connection: close\r\n\r\n",
         200},
        {"GET /healthz HTTP/1.1\nHost: localhost\nConnection: close\n\n", 200},
        {"GET /healthz HTTP/1.0\r\n\r\n", 200},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        struct reply r;
        exchange(s.port, cases[i].request, strlen(cases[i].request), &r);
        CHECK_MSG(r.status == cases[i].status, "%s: %s", cases[i].request, describe(&r));
        reply_free(&r);
    }
    CHECK_INT(api_server_stop(&s), 0);
    api_server_cleanup(&s);
    remove_token(token_file);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "badinput");
}
