/*
 * roots: content roots, case-insensitive lookup, escape checks.
 */
#include "roots.h"

#include <dirent.h>
#include <errno.h>
#include <limits.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

struct roots {
    char **dirs; /* real paths, no trailing '/' */
    size_t count;
};

void roots_free(struct roots *roots)
{
    if (roots == NULL)
        return;
    for (size_t i = 0; i < roots->count; i++)
        free(roots->dirs[i]);
    free(roots->dirs);
    free(roots);
}

int roots_open(char *const *dirs, size_t count, struct roots **out, struct err *err)
{
    struct roots *roots = calloc(1, sizeof *roots);
    if (roots == NULL)
        return err_nomem(err);
    if (count > 0 && (roots->dirs = calloc(count, sizeof *roots->dirs)) == NULL) {
        free(roots);
        return err_nomem(err);
    }
    for (size_t i = 0; i < count; i++) {
        struct stat info;
        char *real = realpath(dirs[i], NULL);
        if (real == NULL || stat(real, &info) != 0 || !S_ISDIR(info.st_mode)) {
            err_set(err, ERR_INVALID, "invalid-content-root",
                    "content root %s is not a readable directory (%s)", dirs[i],
                    real == NULL ? strerror(errno) : "not a directory");
            err_set_field(err, dirs[i]);
            free(real);
            roots_free(roots);
            return -1;
        }
        roots->dirs[roots->count++] = real;
    }
    *out = roots;
    return 0;
}

size_t roots_count(const struct roots *roots)
{
    return roots != NULL ? roots->count : 0;
}

const char *roots_dir(const struct roots *roots, size_t index)
{
    return index < roots->count ? roots->dirs[index] : NULL;
}

bool roots_is_dson_name(const char *name)
{
    size_t len = strlen(name);
    return len > 4 &&
           (strcasecmp(name + len - 4, ".dsf") == 0 || strcasecmp(name + len - 4, ".duf") == 0);
}

/* The entry of `dir` named `name`, matched exactly first, then ignoring
 * ASCII case. Returns a new full path, or NULL when there is none. */
static char *find_entry(const char *dir, const char *name)
{
    size_t dir_len = strlen(dir), name_len = strlen(name);
    char *path = malloc(dir_len + name_len + 2);
    struct stat info;
    if (path == NULL)
        return NULL;
    memcpy(path, dir, dir_len);
    path[dir_len] = '/';
    memcpy(path + dir_len + 1, name, name_len + 1);
    if (lstat(path, &info) == 0)
        return path;
    DIR *d = opendir(dir);
    struct dirent *entry;
    bool found = false;
    if (d != NULL) {
        while ((entry = readdir(d)) != NULL) {
            if (strcasecmp(entry->d_name, name) == 0 && strcmp(entry->d_name, ".") != 0 &&
                strcmp(entry->d_name, "..") != 0) {
                memcpy(path + dir_len + 1, entry->d_name, name_len + 1);
                found = true;
                break;
            }
        }
        closedir(d);
    }
    if (!found) {
        free(path);
        return NULL;
    }
    return path;
}

static bool inside(const char *root, const char *path)
{
    size_t len = strlen(root);
    return strncmp(path, root, len) == 0 && (path[len] == '/' || path[len] == '\0');
}

/* 1 found, 0 absent, -1 escape. */
static int locate_in(const char *root, const char *content_path, char **host_path, char **real_path,
                     struct err *err)
{
    char *copy = strdup(content_path), *save = NULL;
    char *current = strdup(root);
    int rc = 0;
    if (copy == NULL || current == NULL) {
        rc = err_nomem(err);
        goto out;
    }
    for (char *part = strtok_r(copy, "/", &save); part != NULL; part = strtok_r(NULL, "/", &save)) {
        char *next = find_entry(current, part);
        free(current);
        current = next;
        if (current == NULL)
            goto out;
    }
    struct stat info;
    if (stat(current, &info) != 0 || !S_ISREG(info.st_mode))
        goto out;
    /* Symbolic links may point anywhere; what is served must stay inside. */
    char *real = realpath(current, NULL);
    if (real == NULL)
        goto out;
    if (!inside(root, real)) {
        free(real);
        err_set(err, ERR_INVALID, "path-escape",
                "content path %.300s is a symbolic link out of its content root", content_path);
        err_set_field(err, content_path);
        rc = -1;
        goto out;
    }
    free(real);
    if (real_path != NULL) {
        /* The folder names as found, which may differ in case from the request. */
        *real_path = strdup(current + strlen(root));
        if (*real_path == NULL) {
            rc = err_nomem(err);
            goto out;
        }
    }
    *host_path = current;
    current = NULL;
    rc = 1;
out:
    free(copy);
    free(current);
    return rc;
}

int roots_locate(const struct roots *roots, const char *content_path, char **host_path,
                 char **real_path, size_t *root_index, struct err *err)
{
    if (roots == NULL)
        return 0;
    for (size_t i = 0; i < roots->count; i++) {
        int rc = locate_in(roots->dirs[i], content_path, host_path, real_path, err);
        if (rc != 0) {
            if (rc == 1 && root_index != NULL)
                *root_index = i;
            return rc;
        }
    }
    return 0;
}
