/*
 * fuzz_headers: arbitrary text as the request headers dsond reads itself
 * (Accept, Accept-Encoding, Content-Type, Content-Encoding, If-Match and
 * If-None-Match lists, Host, Origin). server/ is not in the core library,
 * so its two modules are compiled in here whole.
 */
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "../../server/access.c"
#include "../../server/negotiate.c"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    char *text = malloc(size + 1);
    if (text == NULL)
        return 0;
    memcpy(text, data, size);
    text[size] = '\0';

    negotiate_accepts_type(text, "application/json");
    negotiate_accepts_type(text, "text/plain");
    enum negotiate_coding small = negotiate_coding(text, false);
    enum negotiate_coding big = negotiate_coding(text, true);
    /* Size changes the choice only between identity and a coding: what is
     * refused is refused at any size, and a coding for a small answer is
     * one for a big answer too. */
    if ((small == NEGOTIATE_NONE) != (big == NEGOTIATE_NONE))
        abort();
    if (small != NEGOTIATE_IDENTITY && small != big)
        abort();
    if (big > NEGOTIATE_NONE)
        abort();
    negotiate_upload_type(text);
    negotiate_request_coding(text);
    negotiate_etag_is_any(text);
    negotiate_etag_listed(text, "ba37d7889c95fe8b58d7fb148266ead918a67db436c2ea916c0991830d036720",
                          true);
    negotiate_etag_listed(text, "x", false);

    static char *hosts[] = {(char *)".example.com", (char *)"dsond.internal"};
    static char *origins[] = {(char *)"http://app.example"};
    struct config config;
    memset(&config, 0, sizeof config);
    strcpy(config.listen_host, "127.0.0.1");
    config.allowed_hosts = hosts;
    config.allowed_host_count = 2;
    config.cors_origins = origins;
    config.cors_origin_count = 1;
    for (int loopback = 0; loopback < 2; loopback++) {
        struct access *access = NULL;
        if (access_new(&config, loopback != 0, &access, NULL) != 0)
            break;
        enum access_host verdict = access_check_host(access, text);
        if (verdict == ACCESS_HOST_OK)
            access_check_origin(access, "http://app.example", text);
        access_check_origin(access, text, "localhost:8080");
        access_free(access);
    }
    free(text);
    return 0;
}
