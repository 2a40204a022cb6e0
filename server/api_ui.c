/*
 * api_ui: the pose page. Its one inline script is allowed by its hash in
 * the Content-Security-Policy and nothing else is: no other script, no
 * inline handlers, no connections but to dsond itself, so that text from a
 * DSON file that reached the page could not run even if it were not
 * escaped.
 */
#define _GNU_SOURCE
#include "api_ui.h"

#include <ctype.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "api_health.h"
#include "sha256.h"
#include "ui_page.h"

static char policy[512];
static pthread_once_t policy_once = PTHREAD_ONCE_INIT;

static void base64(const unsigned char *data, size_t len, char *out)
{
    static const char alphabet[] =
        "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    size_t at = 0;
    for (size_t i = 0; i < len; i += 3) {
        unsigned value = (unsigned)data[i] << 16;
        if (i + 1 < len)
            value |= (unsigned)data[i + 1] << 8;
        if (i + 2 < len)
            value |= data[i + 2];
        out[at++] = alphabet[(value >> 18) & 63];
        out[at++] = alphabet[(value >> 12) & 63];
        out[at++] = i + 1 < len ? alphabet[(value >> 6) & 63] : '=';
        out[at++] = i + 2 < len ? alphabet[value & 63] : '=';
    }
    out[at] = '\0';
}

/* The policy names the SHA-256 of the text between <script> and </script>. */
static void make_policy(void)
{
    const char *page = (const char *)ui_page;
    const char *open = memmem(page, ui_page_len, "<script>", 8);
    const char *close =
        open != NULL ? memmem(open, ui_page_len - (size_t)(open - page), "</script>", 9) : NULL;
    char hash[64] = "none";
    if (open != NULL && close != NULL) {
        struct sha256 h;
        unsigned char digest[32];
        sha256_init(&h);
        sha256_update(&h, open + 8, (size_t)(close - open - 8));
        sha256_final(&h, digest);
        base64(digest, sizeof digest, hash);
    }
    (void)snprintf(policy, sizeof policy,
                   "default-src 'none'; script-src 'sha256-%s'; style-src 'unsafe-inline'; "
                   "connect-src 'self'; img-src 'self' data:; base-uri 'none'; form-action 'none'; "
                   "frame-ancestors 'none'",
                   hash);
}

/* Whether an Accept header asks for HTML: a media range text/html whose q is not 0. */
static bool wants_html(const char *accept)
{
    while (accept != NULL && *accept != '\0') {
        size_t len = strcspn(accept, ",");
        const char *range = accept;
        while (range < accept + len && isspace((unsigned char)*range))
            range++;
        size_t type_len = strcspn(range, ";, \t");
        if (type_len == 9 && strncasecmp(range, "text/html", 9) == 0) {
            const char *q = range + type_len;
            bool zero = false;
            for (; q < accept + len; q++) {
                if (*q == ';') {
                    const char *p = q + 1;
                    while (isspace((unsigned char)*p))
                        p++;
                    if ((p[0] == 'q' || p[0] == 'Q') && p[1] == '=')
                        zero = strtod(p + 2, NULL) <= 0.0;
                }
            }
            if (!zero)
                return true;
        }
        accept += len;
        if (*accept == ',')
            accept++;
    }
    return false;
}

void api_ui_index(const struct api_request *request, struct api_reply *reply)
{
    /* The answer depends on Accept too: http.c's Vary says so for this
     * route (one Vary header, with Accept-Encoding). */
    char *accept = api_header(request, "Accept");
    bool html = wants_html(accept);
    free(accept);
    if (!html) {
        api_health_index(request, reply);
        return;
    }
    char *page = malloc(ui_page_len + 1);
    if (page == NULL) {
        struct err err;
        err_init(&err);
        err_nomem(&err);
        api_reply_error(reply, &err);
        return;
    }
    memcpy(page, ui_page, ui_page_len);
    page[ui_page_len] = '\0';
    pthread_once(&policy_once, make_policy);
    api_reply_document(reply, 200, page, ui_page_len, "text/html; charset=utf-8");
    reply->headers[0] = (struct api_header){"Content-Security-Policy", policy};
    reply->headers[1] = (struct api_header){"X-Content-Type-Options", "nosniff"};
}
