/*
 * test_sha256: the FIPS 180-4 / NIST example vectors, the padding boundaries
 * (55/56/63/64 bytes, where the length does or does not fit the last block),
 * and incremental hashing in awkward chunk sizes against one-shot hashing.
 */
#include "harness.h"
#include "sha256.h"

#include <stdlib.h>

static void hex_of(const unsigned char digest[32], char hex[65])
{
    static const char digits[] = "0123456789abcdef";
    for (int i = 0; i < 32; i++) {
        hex[2 * i] = digits[digest[i] >> 4];
        hex[2 * i + 1] = digits[digest[i] & 0x0f];
    }
    hex[64] = '\0';
}

static void check_hex(const char *message, const char *expected)
{
    char hex[65];
    sha256_hex(message, strlen(message), hex);
    CHECK_STR(hex, expected);
}

TEST(empty_message)
{
    check_hex("", "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
    char hex[65];
    sha256_hex(NULL, 0, hex);
    CHECK_STR(hex, "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

TEST(abc)
{
    check_hex("abc", "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(message_448_bits)
{
    check_hex("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq",
              "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
}

TEST(message_896_bits)
{
    check_hex("abcdefghbcdefghicdefghijdefghijkefghijklfghijklmghijklmnhijklmnoijklmnopjklmnopqklm"
              "nopqrlmnopqrsmnopqrstnopqrstu",
              "cf5b16a778af8380036ce59e7b0492370b249b11e8f07a51afac45037afee9d1");
}

TEST(one_million_a)
{
    const size_t n = 1000000;
    char *a = malloc(n);
    CHECK(a != NULL);
    if (a == NULL)
        return;
    memset(a, 'a', n);
    char hex[65];
    sha256_hex(a, n, hex);
    CHECK_STR(hex, "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");

    /* The same million fed one byte at a time exercises the partial-block path. */
    struct sha256 ctx;
    unsigned char digest[32];
    sha256_init(&ctx);
    for (size_t i = 0; i < n; i++)
        sha256_update(&ctx, "a", 1);
    sha256_final(&ctx, digest);
    hex_of(digest, hex);
    CHECK_STR(hex, "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
    free(a);
}

TEST(padding_boundaries)
{
    static const struct {
        size_t n;
        const char *hex;
    } cases[] = {
        {55, "9f4390f8d30c2dd92ec9f095b65e2b9ae9b0a925a5258e241c9f1e910f734318"},
        {56, "b35439a4ac6f0948b6d6f9e3c6af0f5f590ce20f1bde7090ef7970686ec6738a"},
        {57, "f13b2d724659eb3bf47f2dd6af1accc87b81f09f59f2b75e5c0bed6589dfe8c6"},
        {63, "7d3e74a05d7db15bce4ad9ec0658ea98e3f06eeecf16b4c6fff2da457ddc2f34"},
        {64, "ffe054fe7ae0cb6dc65c3af9b61d5209f439851db43d0ba5997337df154668eb"},
        {65, "635361c48bb9eab14198e76ea8ab7f1a41685d6ad62aa9146d301d4f17eb0ae0"},
        {119, "31eba51c313a5c08226adf18d4a359cfdfd8d2e816b13f4af952f7ea6584dcfb"},
        {120, "2f3d335432c70b580af0e8e1b3674a7c020d683aa5f73aaaedfdc55af904c21c"},
        {128, "6836cf13bac400e9105071cd6af47084dfacad4e5e302c94bfed24e013afb73e"},
    };
    char a[128];
    memset(a, 'a', sizeof a);
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char hex[65];
        sha256_hex(a, cases[i].n, hex);
        CHECK_MSG(strcmp(hex, cases[i].hex) == 0, "%zu x 'a': %s, expected %s", cases[i].n, hex,
                  cases[i].hex);
    }
}

TEST(incremental_equals_one_shot)
{
    /* Odd sizes, so that chunks straddle block boundaries in every phase. */
    static const size_t chunk_sizes[] = {1, 2, 3, 5, 7, 13, 31, 55, 56, 63, 64, 65, 127, 129, 1000};
    const size_t n = 4099;
    unsigned char *data = malloc(n);
    CHECK(data != NULL);
    if (data == NULL)
        return;
    uint32_t x = 2463534242u; /* xorshift: deterministic bytes of every value */
    for (size_t i = 0; i < n; i++) {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        data[i] = (unsigned char)x;
    }

    for (size_t total = 0; total <= n; total += total < 200 ? 1 : 97) {
        char expected[65];
        sha256_hex(data, total, expected);
        for (size_t c = 0; c < sizeof chunk_sizes / sizeof chunk_sizes[0]; c++) {
            struct sha256 ctx;
            unsigned char digest[32];
            char hex[65];
            sha256_init(&ctx);
            size_t done = 0;
            while (done < total) {
                size_t step = chunk_sizes[c] < total - done ? chunk_sizes[c] : total - done;
                sha256_update(&ctx, data + done, step);
                sha256_update(&ctx, data + done, 0); /* empty updates change nothing */
                done += step;
            }
            CHECK_INT(ctx.length, total);
            sha256_final(&ctx, digest);
            hex_of(digest, hex);
            CHECK_MSG(strcmp(hex, expected) == 0, "%zu bytes in chunks of %zu: %s, expected %s",
                      total, chunk_sizes[c], hex, expected);
        }
    }

    /* Chunks of varying size in one run. */
    struct sha256 ctx;
    unsigned char digest[32];
    char hex[65], expected[65];
    sha256_init(&ctx);
    size_t done = 0;
    for (size_t k = 0; done < n; k++) {
        size_t step = chunk_sizes[k % (sizeof chunk_sizes / sizeof chunk_sizes[0])];
        if (step > n - done)
            step = n - done;
        sha256_update(&ctx, data + done, step);
        done += step;
    }
    sha256_final(&ctx, digest);
    hex_of(digest, hex);
    sha256_hex(data, n, expected);
    CHECK_STR(hex, expected);
    free(data);
}

TEST(context_reusable_after_init)
{
    struct sha256 ctx;
    unsigned char digest[32];
    char hex[65];
    sha256_init(&ctx);
    sha256_update(&ctx, "something else entirely", 23);
    sha256_final(&ctx, digest);
    sha256_init(&ctx);
    sha256_update(&ctx, "ab", 2);
    sha256_update(&ctx, "c", 1);
    sha256_final(&ctx, digest);
    hex_of(digest, hex);
    CHECK_STR(hex, "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

/* Parts say where they end: "ab" then "c" is not "a" then "bc", nor the
 * same bytes under another tag; the same parts hash alike. */
TEST(parts_hash_apart_where_plain_bytes_would_not)
{
    static const struct {
        char tags[2];
        const char *parts[2];
    } cases[] = {{{'s', 's'}, {"ab", "c"}}, {{'s', 's'}, {"a", "bc"}}, {{'k', 's'}, {"ab", "c"}}};
    char hex[3][65];
    for (int i = 0; i < 3; i++) {
        struct sha256 ctx;
        unsigned char digest[32];
        sha256_init(&ctx);
        for (int k = 0; k < 2; k++)
            sha256_update_part(&ctx, cases[i].tags[k], cases[i].parts[k],
                               strlen(cases[i].parts[k]));
        sha256_final(&ctx, digest);
        hex_of(digest, hex[i]);
    }
    CHECK(strcmp(hex[0], hex[1]) != 0);
    CHECK(strcmp(hex[0], hex[2]) != 0);
    struct sha256 again;
    unsigned char digest[32];
    char same[65];
    sha256_init(&again);
    sha256_update_part(&again, 's', "ab", 2);
    sha256_update_part(&again, 's', "c", 1);
    sha256_final(&again, digest);
    hex_of(digest, same);
    CHECK_STR(same, hex[0]);
}

TEST(hex_is_lowercase_and_terminated)
{
    char hex[66];
    memset(hex, 'X', sizeof hex);
    sha256_hex("abc", 3, hex);
    CHECK_INT(strlen(hex), 64);
    CHECK_INT(hex[65], 'X');
    for (int i = 0; i < 64; i++)
        CHECK((hex[i] >= '0' && hex[i] <= '9') || (hex[i] >= 'a' && hex[i] <= 'f'));
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "sha256");
}
