/*
 * replay: the main() of a fuzz harness when it is not built with libFuzzer.
 *
 * It feeds every file of tests/fuzz/corpus/<program name>/, and every path
 * given on the command line (file or directory), to LLVMFuzzerTestOneInput,
 * so that `make test` re-checks the seeds and any crash reproducer saved
 * there. A crash kills the program before its RESULT line, which is what
 * tests/run.sh counts as a failure; returning means every input passed.
 */
#include <dirent.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static int compare_names(const void *a, const void *b)
{
    return strcmp(*(char *const *)a, *(char *const *)b);
}

/* Replays one file; returns 1 when it was replayed, 0 when unreadable. */
static int replay_file(const char *path)
{
    FILE *f = fopen(path, "rb");
    unsigned char *data = NULL;
    long size;
    int replayed = 0;

    if (f == NULL) {
        fprintf(stderr, "replay: cannot open %s\n", path);
        return 0;
    }
    if (fseek(f, 0, SEEK_END) != 0 || (size = ftell(f)) < 0 || fseek(f, 0, SEEK_SET) != 0) {
        fprintf(stderr, "replay: cannot size %s\n", path);
        goto out;
    }
    /* Exactly `size` bytes (1 for an empty file), so that an over-read of the
     * input is a sanitizer report and not a silent read of slack. */
    data = malloc(size > 0 ? (size_t)size : 1);
    if (data == NULL || fread(data, 1, (size_t)size, f) != (size_t)size) {
        fprintf(stderr, "replay: cannot read %s\n", path);
        goto out;
    }
    fprintf(stderr, "replay %s (%ld bytes)\n", path, size);
    LLVMFuzzerTestOneInput(data, (size_t)size);
    replayed = 1;
out:
    free(data);
    fclose(f);
    return replayed;
}

/* Replays the regular files of `dir` in name order (for reproducible runs). */
static int replay_dir(const char *dir, int *failed)
{
    DIR *d = opendir(dir);
    char **names = NULL;
    size_t count = 0, cap = 0;
    int replayed = 0;
    struct dirent *entry;

    if (d == NULL) {
        fprintf(stderr, "replay: cannot open directory %s\n", dir);
        (*failed)++;
        return 0;
    }
    while ((entry = readdir(d)) != NULL) {
        if (entry->d_name[0] == '.')
            continue;
        if (count == cap) {
            size_t grown = cap == 0 ? 64 : cap * 2;
            char **bigger = realloc(names, grown * sizeof *bigger);
            if (bigger == NULL) {
                fprintf(stderr, "replay: out of memory\n");
                (*failed)++;
                goto out;
            }
            names = bigger;
            cap = grown;
        }
        names[count] = strdup(entry->d_name);
        if (names[count] == NULL) {
            fprintf(stderr, "replay: out of memory\n");
            (*failed)++;
            goto out;
        }
        count++;
    }
    if (count > 0)
        qsort(names, count, sizeof *names, compare_names);
    for (size_t i = 0; i < count; i++) {
        size_t len = strlen(dir) + strlen(names[i]) + 2;
        char *path = malloc(len);
        struct stat st;
        if (path == NULL) {
            (*failed)++;
            break;
        }
        snprintf(path, len, "%s/%s", dir, names[i]);
        if (stat(path, &st) == 0 && S_ISREG(st.st_mode)) {
            if (replay_file(path))
                replayed++;
            else
                (*failed)++;
        }
        free(path);
    }
out:
    for (size_t i = 0; i < count; i++)
        free(names[i]);
    free(names);
    closedir(d);
    return replayed;
}

static int replay_path(const char *path, int *failed)
{
    struct stat st;
    if (stat(path, &st) != 0) {
        fprintf(stderr, "replay: no such file or directory: %s\n", path);
        (*failed)++;
        return 0;
    }
    if (S_ISDIR(st.st_mode))
        return replay_dir(path, failed);
    if (replay_file(path))
        return 1;
    (*failed)++;
    return 0;
}

/*
 * tests/fuzz/corpus/<name> from the current directory (tests run from the
 * repository root), else from the binary's place in build/tests/. NULL when
 * neither exists; the caller frees the result.
 */
static char *find_corpus(const char *argv0, const char *name)
{
    const char *slash = strrchr(argv0, '/');
    size_t dir_len = slash != NULL ? (size_t)(slash - argv0) : 1;
    const char *bin_dir = slash != NULL ? argv0 : ".";
    size_t len = dir_len + strlen(name) + 64;
    char *path = malloc(len);
    struct stat st;

    if (path == NULL)
        return NULL;
    snprintf(path, len, "tests/fuzz/corpus/%s", name);
    if (stat(path, &st) == 0 && S_ISDIR(st.st_mode))
        return path;
    snprintf(path, len, "%.*s/../../tests/fuzz/corpus/%s", (int)dir_len, bin_dir, name);
    if (stat(path, &st) == 0 && S_ISDIR(st.st_mode))
        return path;
    free(path);
    return NULL;
}

int main(int argc, char **argv)
{
    const char *argv0 = argc > 0 ? argv[0] : "fuzz";
    const char *slash = strrchr(argv0, '/');
    const char *name = slash != NULL ? slash + 1 : argv0;
    int replayed = 0, failed = 0;

    char *corpus = find_corpus(argv0, name);
    if (corpus != NULL) {
        replayed += replay_dir(corpus, &failed);
        free(corpus);
    } else if (argc < 2) {
        /* Passing with nothing replayed would hide a broken checkout. */
        fprintf(stderr, "replay: no corpus directory tests/fuzz/corpus/%s\n", name);
        failed++;
    }
    for (int i = 1; i < argc; i++)
        replayed += replay_path(argv[i], &failed);

    printf("RESULT %s %d %d\n", name, replayed, failed);
    return failed == 0 ? 0 : 1;
}
