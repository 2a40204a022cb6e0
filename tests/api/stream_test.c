/*
 * stream_test: uploads are streamed into the ingest as they arrive.
 *
 * A body cut off mid-upload changes nothing and leaves the daemon serving;
 * a chunked body past --max-body-bytes is 413 however it is cut; a body
 * sent in small pieces with pauses between them is stored as the same
 * bytes sent at once; a gzip upload past the inflated limit is 413; and
 * the daemon's memory stays far below the body's size (VmHWM), since the
 * body is never held whole.
 */
#define _GNU_SOURCE
#include <arpa/inet.h>
#include <netinet/in.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>
#include <zlib.h>

#include "../unit/harness.h"
#include "api_client.h"

/* The answer's status line (e.g. 201), or 0 when the connection closed first. */
static int read_status(int fd)
{
    char buf[4096];
    size_t used = 0;
    while (used < sizeof buf - 1) {
        ssize_t n = recv(fd, buf + used, sizeof buf - 1 - used, 0);
        if (n <= 0)
            break;
        used += (size_t)n;
        buf[used] = '\0';
        if (strstr(buf, "\r\n") != NULL)
            break;
    }
    buf[used] = '\0';
    int status = 0;
    if (sscanf(buf, "HTTP/1.1 %d", &status) != 1)
        status = 0;
    return status;
}

/* A figure whose geometry makes it `vertices` vertices big. */
static char *big_figure(int vertices, size_t *len)
{
    size_t cap = (size_t)vertices * 40 + 1024;
    char *text = malloc(cap);
    size_t n = (size_t)snprintf(text, cap,
                                "{\"file_version\": \"0.6.0.0\", \"asset_info\": {\"id\": "
                                "\"/data/stream/Big.dsf\"}, \"geometry_library\": [{\"id\": \"g\", "
                                "\"vertices\": {\"count\": %d, \"values\": [",
                                vertices);
    for (int v = 0; v < vertices; v++)
        n += (size_t)snprintf(text + n, cap - n, "%s[%d.125, %d.5, -%d.25]", v ? ", " : "", v,
                              v % 97, v % 13);
    n += (size_t)snprintf(text + n, cap - n,
                          "]}}], \"node_library\": [{\"id\": \"Big\", \"type\": \"figure\"}, "
                          "{\"id\": \"hip\", \"type\": \"bone\", \"parent\": \"#Big\"}]}");
    *len = n;
    return text;
}

static size_t file_count(const struct api_server *s)
{
    struct api_response r;
    api_request(s, "GET", "/v1/files", NULL, 0, NULL, &r);
    size_t count = r.status == 200 ? json_array_size(json_object_get(r.json, "files")) : 999;
    api_response_free(&r);
    return count;
}

TEST(a_body_cut_off_mid_upload_changes_nothing)
{
    struct api_server s;
    if (api_server_start(&s, NULL) != 0)
        return;
    size_t len = 0;
    char *text = big_figure(100000, &len);
    size_t gz_len = 0;
    unsigned char *gz = api_deflate(text, len, 31, &gz_len);
    /* Plain and gzip, cut at a quarter, half and nearly all of the body. */
    for (int kind = 0; kind < 2; kind++) {
        const unsigned char *body = kind == 0 ? (const unsigned char *)text : gz;
        size_t body_len = kind == 0 ? len : gz_len;
        for (int part = 1; part <= 3; part++) {
            size_t cut = part == 3 ? body_len - 1 : body_len * (size_t)part / 4;
            int fd = raw_connect(s.port, NULL);
            CHECK(fd >= 0);
            if (fd < 0)
                continue;
            char head[512];
            int head_len =
                snprintf(head, sizeof head,
                         "PUT /v1/files/data/stream/Big.dsf HTTP/1.1\r\nHost: localhost\r\n"
                         "Content-Length: %zu\r\n\r\n",
                         body_len);
            CHECK(raw_send_all(fd, head, (size_t)head_len));
            CHECK(raw_send_all(fd, body, cut));
            usleep(100000);
            close(fd);
        }
    }
    usleep(200000);
    CHECK_INT(file_count(&s), 0);
    struct api_response r;
    api_request(&s, "GET", "/healthz", NULL, 0, NULL, &r);
    CHECK_INT(r.status, 200);
    api_response_free(&r);
    /* The whole body, then, is stored; the same bytes again change nothing. */
    api_request(&s, "PUT", "/v1/files/data/stream/Big.dsf", gz, gz_len, NULL, &r);
    CHECK_MSG(r.status == 201, "the whole body: %ld %s", r.status, r.body);
    api_response_free(&r);
    api_request(&s, "PUT", "/v1/files/data/stream/Big.dsf", text, len, NULL, &r);
    CHECK_MSG(r.status == 200, "plain after gzip: %ld %s", r.status, r.body);
    api_response_free(&r);
    api_request(&s, "PUT", "/v1/files/data/stream/Big.dsf", text, len, NULL, &r);
    CHECK_MSG(r.status == 200 && strcmp(api_json_str(r.json, "status"), "unchanged") == 0,
              "the same bytes again: %ld %s", r.status, r.body);
    api_response_free(&r);
    CHECK_INT(file_count(&s), 1);
    free(gz);
    free(text);
    api_server_cleanup(&s);
}

TEST(a_body_in_pieces_with_pauses_is_stored_as_sent_whole)
{
    struct api_server s;
    if (api_server_start(&s, NULL) != 0)
        return;
    size_t len = 0;
    char *text = big_figure(3000, &len);
    int fd = raw_connect(s.port, NULL);
    CHECK(fd >= 0);
    char head[512];
    int head_len = snprintf(head, sizeof head,
                            "PUT /v1/files/data/stream/Big.dsf HTTP/1.1\r\nHost: localhost\r\n"
                            "Content-Length: %zu\r\nConnection: close\r\n\r\n",
                            len);
    CHECK(raw_send_all(fd, head, (size_t)head_len));
    /* Pieces of 997 bytes: tokens are cut everywhere. */
    for (size_t at = 0; at < len; at += 997) {
        CHECK(raw_send_all(fd, text + at, len - at < 997 ? len - at : 997));
        if (at % (997 * 20) == 0)
            usleep(2000);
    }
    CHECK_INT(read_status(fd), 201);
    close(fd);
    struct api_response r;
    api_request(&s, "PUT", "/v1/files/data/stream/Big.dsf", text, len, NULL, &r);
    CHECK_MSG(r.status == 200 && strcmp(api_json_str(r.json, "status"), "unchanged") == 0,
              "the same bytes sent whole: %ld %s", r.status, r.body);
    api_response_free(&r);
    free(text);
    api_server_cleanup(&s);
}

TEST(limits_still_answer_413_for_a_streamed_body)
{
    static const char *const args[] = {"--max-body-bytes", "1M", "--max-inflated-bytes", "2M",
                                       NULL};
    struct api_server s;
    if (api_server_start(&s, args) != 0)
        return;
    size_t len = 0;
    char *text = big_figure(60000, &len); /* about 1.6 MB */
    CHECK(len > (1 << 20) && len < (2 << 20));
    struct api_response r;
    api_request(&s, "PUT", "/v1/files/data/stream/Big.dsf", text, len, NULL, &r);
    CHECK_MSG(r.status == 413 && strcmp(api_json_str(r.json, "code"), "body-too-large") == 0,
              "%ld %s", r.status, r.body);
    api_response_free(&r);
    /* Chunked, so that the limit is only found while the body streams. */
    static const char *const chunked[] = {"Transfer-Encoding: chunked", NULL};
    api_request(&s, "PUT", "/v1/files/data/stream/Big.dsf", text, len, chunked, &r);
    CHECK_MSG(r.status == 413 && strcmp(api_json_str(r.json, "code"), "body-too-large") == 0,
              "chunked: %ld %s", r.status, r.body);
    api_response_free(&r);
    /* Past the inflated limit: 413 as it inflates. */
    size_t big_len = 0;
    char *big = big_figure(100000, &big_len);
    size_t gz_len = 0;
    unsigned char *gz = api_deflate(big, big_len, 31, &gz_len);
    CHECK(gz_len < (1 << 20) && big_len > (2 << 20));
    api_request(&s, "PUT", "/v1/files/data/stream/Big.dsf", gz, gz_len, NULL, &r);
    CHECK_MSG(r.status == 413 && strcmp(api_json_str(r.json, "code"), "inflated-too-large") == 0,
              "%ld %s", r.status, r.body);
    api_response_free(&r);
    CHECK_INT(file_count(&s), 0);
    free(gz);
    free(big);
    free(text);
    api_server_cleanup(&s);
}

TEST(the_daemon_never_holds_an_upload_whole)
{
    /* 38 MB of plain JSON (1.4 million vertices): before, the body alone
     * was 38 MB of the daemon's memory, and its jansson tree ten times
     * that. Now the peak stays within a fraction of the body. */
    struct api_server s;
    if (api_server_start(&s, NULL) != 0)
        return;
    size_t len = 0;
    char *text = big_figure(1400000, &len);
    CHECK(len > 35000000);
    struct api_response r;
    api_request(&s, "PUT", "/v1/files/data/stream/Big.dsf", text, len, NULL, &r);
    CHECK_MSG(r.status == 201, "%ld %.300s", r.status, r.body);
    api_response_free(&r);
    long hwm = api_proc_status_kb(s.pid, "VmHWM");
    printf("# dsond VmHWM %ld kB after a %zu-byte upload\n", hwm, len);
    /* AddressSanitizer keeps freed blocks in quarantine (256 MB): under it
     * only the old tree's size is ruled out. */
    long bound = api_runs_under_asan(s.pid) ? (long)(len / 1024) * 4 : (long)(len / 1024) / 2;
    CHECK_MSG(hwm > 0 && hwm < bound, "VmHWM %ld kB for a %zu-byte body (bound %ld kB)", hwm, len,
              bound);
    free(text);
    api_server_cleanup(&s);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "stream");
}
