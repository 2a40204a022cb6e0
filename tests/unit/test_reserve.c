/*
 * test_reserve: the storage reserve file is made beside the cache file,
 * whatever the cache path looks like (a folder, a bare name, an empty one).
 */
#include "harness.h"
#include "reserve.h"

#include <stdlib.h>
#include <sys/stat.h>
#include <unistd.h>

/* Runs in a new temporary folder (each test is its own forked process). */
static void enter_temp_dir(char dir[64])
{
    snprintf(dir, 64, "/tmp/dsond-reserve-XXXXXX");
    CHECK(mkdtemp(dir) != NULL);
    CHECK_INT(chdir(dir), 0);
}

static long long file_size(const char *path)
{
    struct stat st;
    return stat(path, &st) == 0 ? (long long)st.st_size : -1;
}

static void open_and_check(const char *db_path, const char *reserve_path)
{
    struct reserve *reserve = NULL;
    struct err err;
    err_init(&err);
    CHECK_INT(reserve_open(db_path, 8192, &reserve, &err), 0);
    CHECK(reserve != NULL);
    CHECK_INT(reserve_bytes(reserve), 8192);
    CHECK_INT(file_size(reserve_path), 8192);
    reserve_free(reserve);
    err_free(&err);
    CHECK_INT(unlink(reserve_path), 0);
}

TEST(reserve_beside_a_path_in_a_folder)
{
    char dir[64];
    enter_temp_dir(dir);
    CHECK_INT(mkdir("var", 0700), 0);
    open_and_check("var/dsond.sqlite", "var/dsond.sqlite-reserve");
    CHECK_INT(rmdir("var"), 0);
    CHECK_INT(rmdir(dir), 0);
}

TEST(reserve_beside_a_bare_name)
{
    char dir[64];
    enter_temp_dir(dir);
    open_and_check("x", "x-reserve");
    CHECK_INT(rmdir(dir), 0);
}

/* An empty cache path (`--db ""`, which SQLite opens as a temporary
 * database) once wrote "." past the end of a one-byte copy of it: found by
 * `make lint` (clang-analyzer, strcpy), seen by AddressSanitizer. */
TEST(reserve_of_an_empty_path)
{
    char dir[64];
    enter_temp_dir(dir);
    open_and_check("", "-reserve");
    CHECK_INT(rmdir(dir), 0);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "reserve");
}
