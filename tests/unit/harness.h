/*
 * harness: the small test runner shared by the unit and API test programs.
 *
 * Tests register themselves with TEST(name). Each runs in a forked child so
 * that a crash or a leaked global cannot leak into the next test; a test
 * passes when its child exits 0 with no failed CHECK. The program's last
 * line is "RESULT <suite> <passed> <failed>", which tests/run.sh adds up.
 */
#ifndef DSOND_HARNESS_H
#define DSOND_HARNESS_H

#include <math.h>
#include <stdio.h>
#include <string.h>

typedef void (*test_fn)(void);

void harness_register(const char *name, test_fn fn);
/* Records one failed check; the test goes on so that one run shows them all. */
void harness_fail(const char *file, int line, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
/* Directory of the real DSON files (tests/data/realdata, copied with their
 * licences), from DSOND_REALDATA or that default; tests run from the root. */
const char *harness_realdata_dir(void);
/* Reads a whole file into a new NUL-terminated buffer (caller frees); NULL on failure. */
char *harness_read_file(const char *path, size_t *size_out);
/* Suite name, set by each test program before harness_main. */
int harness_main(int argc, char **argv, const char *suite);

#define TEST(name)                                                                                 \
    static void name(void);                                                                        \
    __attribute__((constructor)) static void register_##name(void)                                 \
    {                                                                                              \
        harness_register(#name, name);                                                             \
    }                                                                                              \
    static void name(void)

#define CHECK(cond)                                                                                \
    do {                                                                                           \
        if (!(cond))                                                                               \
            harness_fail(__FILE__, __LINE__, "CHECK(%s)", #cond);                                  \
    } while (0)

#define CHECK_MSG(cond, ...)                                                                       \
    do {                                                                                           \
        if (!(cond))                                                                               \
            harness_fail(__FILE__, __LINE__, __VA_ARGS__);                                         \
    } while (0)

#define CHECK_INT(a, b)                                                                            \
    do {                                                                                           \
        long long check_a_ = (long long)(a), check_b_ = (long long)(b);                            \
        if (check_a_ != check_b_)                                                                  \
            harness_fail(__FILE__, __LINE__, "%s == %lld, expected %s == %lld", #a, check_a_, #b,  \
                         check_b_);                                                                \
    } while (0)

#define CHECK_STR(a, b)                                                                            \
    do {                                                                                           \
        const char *check_a_ = (a), *check_b_ = (b);                                               \
        if (check_a_ == NULL || check_b_ == NULL || strcmp(check_a_, check_b_) != 0)               \
            harness_fail(__FILE__, __LINE__, "%s == \"%s\", expected \"%s\"", #a,                  \
                         check_a_ ? check_a_ : "(null)", check_b_ ? check_b_ : "(null)");          \
    } while (0)

#define CHECK_NEAR(a, b, eps)                                                                      \
    do {                                                                                           \
        double check_a_ = (a), check_b_ = (b);                                                     \
        if (!(fabs(check_a_ - check_b_) <= (eps)))                                                 \
            harness_fail(__FILE__, __LINE__, "%s == %.12g, expected %.12g (eps %g)", #a, check_a_, \
                         check_b_, (double)(eps));                                                 \
    } while (0)

#endif
