/*
 * harness: registration, forked execution and the RESULT line.
 */
#define _GNU_SOURCE
#include "harness.h"

#include <stdarg.h>
#include <stdlib.h>
#include <sys/wait.h>
#include <unistd.h>

#define HARNESS_MAX_TESTS 512

static struct {
    const char *name;
    test_fn fn;
} tests[HARNESS_MAX_TESTS];
static int test_count;
static int failures_in_test;

void harness_register(const char *name, test_fn fn)
{
    if (test_count == HARNESS_MAX_TESTS) {
        fprintf(stderr, "harness: more than %d tests\n", HARNESS_MAX_TESTS);
        exit(2);
    }
    tests[test_count].name = name;
    tests[test_count].fn = fn;
    test_count++;
}

void harness_fail(const char *file, int line, const char *fmt, ...)
{
    va_list ap;
    failures_in_test++;
    fprintf(stderr, "    %s:%d: ", file, line);
    va_start(ap, fmt);
    vfprintf(stderr, fmt, ap);
    va_end(ap);
    fputc('\n', stderr);
}

const char *harness_realdata_dir(void)
{
    const char *dir = getenv("DSOND_REALDATA");
    return dir != NULL && dir[0] != '\0' ? dir : "tests/data/realdata";
}

char *harness_read_file(const char *path, size_t *size_out)
{
    FILE *f = fopen(path, "rb");
    char *data = NULL;
    long size;
    if (f == NULL)
        return NULL;
    if (fseek(f, 0, SEEK_END) != 0 || (size = ftell(f)) < 0 || fseek(f, 0, SEEK_SET) != 0)
        goto out;
    data = malloc((size_t)size + 1);
    if (data == NULL)
        goto out;
    if (fread(data, 1, (size_t)size, f) != (size_t)size) {
        free(data);
        data = NULL;
        goto out;
    }
    data[size] = '\0';
    if (size_out != NULL)
        *size_out = (size_t)size;
out:
    fclose(f);
    return data;
}

static int run_one(int index)
{
    fflush(NULL);
    pid_t pid = fork();
    if (pid < 0) {
        perror("fork");
        return 0;
    }
    if (pid == 0) {
        failures_in_test = 0;
        tests[index].fn();
        fflush(NULL);
        /* exit, not _exit: LeakSanitizer checks at exit in sanitized builds. */
        exit(failures_in_test == 0 ? 0 : 1);
    }
    int status = 0;
    if (waitpid(pid, &status, 0) < 0)
        return 0;
    if (WIFSIGNALED(status)) {
        fprintf(stderr, "    killed by signal %d\n", WTERMSIG(status));
        return 0;
    }
    return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

int harness_main(int argc, char **argv, const char *suite)
{
    int passed = 0, failed = 0;
    const char *only = argc > 1 ? argv[1] : NULL;
    for (int i = 0; i < test_count; i++) {
        if (only != NULL && strstr(tests[i].name, only) == NULL)
            continue;
        int ok = run_one(i);
        printf("%s %s/%s\n", ok ? "ok  " : "FAIL", suite, tests[i].name);
        fflush(stdout);
        if (ok)
            passed++;
        else
            failed++;
    }
    printf("RESULT %s %d %d\n", suite, passed, failed);
    return failed == 0 ? 0 : 1;
}
