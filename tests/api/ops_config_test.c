/*
 * ops_config_test: dsond's configuration as operators meet it: a bad value
 * of any option exits 78 naming it, usage errors exit 64, --help lists
 * every option with its environment variable, a flag beats the
 * environment which beats the default, and a non-loopback listen address
 * needs a token.
 */
#include <curl/curl.h>
#include <errno.h>
#include <fcntl.h>
#include <jansson.h>
#include <signal.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include "../unit/harness.h"
#include "api_client.h"

/* ---- running dsond for its exit status ---- */

static const char *const option_envs[] = {"DSOND_LISTEN",
                                          "DSOND_DB",
                                          "DSOND_CONTENT_ROOTS",
                                          "DSOND_THREADS",
                                          "DSOND_MAX_CONNECTIONS",
                                          "DSOND_MAX_BODY_BYTES",
                                          "DSOND_MAX_INFLATED_BYTES",
                                          "DSOND_MAX_JSON_DEPTH",
                                          "DSOND_MAX_NODES_PER_FILE",
                                          "DSOND_MAX_CHANNELS_PER_REQUEST",
                                          "DSOND_MAX_NODES_PER_QUERY",
                                          "DSOND_MAX_FORMULAS_PER_FILE",
                                          "DSOND_RIG_CACHE_BYTES",
                                          "DSOND_REQUEST_TIMEOUT",
                                          "DSOND_DRAIN_SECONDS",
                                          "DSOND_DRAIN_DELAY",
                                          "DSOND_TOKEN_FILE",
                                          "DSOND_ALLOW_ANONYMOUS_WRITES",
                                          "DSOND_MAX_JSON_VALUES",
                                          "DSOND_MAX_PARSE_BYTES",
                                          "DSOND_MAX_CONNECTIONS_PER_IP",
                                          "DSOND_HEADER_TIMEOUT",
                                          "DSOND_MIN_BODY_RATE",
                                          "DSOND_QUERY_TIMEOUT",
                                          "DSOND_CORS_ORIGINS",
                                          "DSOND_ALLOWED_HOSTS",
                                          "DSOND_STORAGE_RESERVE",
                                          "DSOND_MAX_CHANGE_LOG",
                                          "DSOND_MAX_CHANGES_WAIT",
                                          "DSOND_MAX_CHANGE_WAITERS",
                                          "DSOND_MAX_BUNDLE_ENTRIES",
                                          "DSOND_MAX_BUNDLE_ENTRY_BYTES",
                                          "DSOND_MAX_BUNDLE_INFLATED_BYTES",
                                          "DSOND_READ_ONLY",
                                          "DSOND_FOLLOW",
                                          "DSOND_FOLLOW_INTERVAL",
                                          "DSOND_MAX_SNAPSHOTS",
                                          "DSOND_MAX_SNAPSHOT_BYTES",
                                          "DSOND_MAX_FORMULA_OPERATIONS",
                                          "DSOND_MAX_PATH_BYTES",
                                          "DSOND_MAX_TARGET_BYTES",
                                          "DSOND_MAX_HEAD_BYTES",
                                          "DSOND_HEAP_KEEP_BYTES",
                                          NULL};

/*
 * Runs dsond with `args` (after argv[0]; NULL-terminated) and, when
 * `env_name` is set, that one option variable (every other one unset).
 * Its stderr goes to `err_text`. Returns the exit status; a dsond that is
 * still running after 5 s (it accepted what it should have refused) is
 * killed, and -1 returned.
 */
static int run_dsond(const char *dir, const char *const *args, const char *env_name,
                     const char *env_value, char *err_text, size_t err_size)
{
    char err_path[320];
    const char *argv[40];
    int argc = 0, status = 0;
    snprintf(err_path, sizeof err_path, "%s/stderr.txt", dir);
    argv[argc++] = api_dsond_bin();
    for (int i = 0; args[i] != NULL && argc < 39; i++)
        argv[argc++] = args[i];
    argv[argc] = NULL;
    fflush(NULL);
    pid_t pid = fork();
    if (pid == 0) {
        int err = open(err_path, O_WRONLY | O_CREAT | O_TRUNC, 0600);
        int null = open("/dev/null", O_RDWR);
        if (err < 0 || null < 0)
            _exit(126);
        dup2(null, STDIN_FILENO);
        dup2(null, STDOUT_FILENO);
        dup2(err, STDERR_FILENO);
        for (int i = 0; option_envs[i] != NULL; i++)
            unsetenv(option_envs[i]);
        if (env_name != NULL)
            setenv(env_name, env_value, 1);
        execv(argv[0], (char *const *)argv);
        _exit(127);
    }
    if (pid < 0) {
        harness_fail(__FILE__, __LINE__, "fork: %s", strerror(errno));
        return -1;
    }
    double deadline = api_now_seconds() + 5.0;
    pid_t done;
    while ((done = waitpid(pid, &status, WNOHANG)) == 0 && api_now_seconds() < deadline)
        api_sleep_ms(2);
    if (done == 0) {
        kill(pid, SIGKILL);
        waitpid(pid, &status, 0);
    }
    char *text = harness_read_file(err_path, NULL);
    snprintf(err_text, err_size, "%s", text != NULL ? text : "");
    free(text);
    if (done == 0)
        return -1;
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

/* ---- tests: configuration ---- */

TEST(a_bad_value_of_any_option_exits_78_naming_it)
{
    char dir[256], db[320], empty_file[320], spaced_file[320], missing_file[320];
    if (!api_temp_dir("ops", dir, sizeof dir))
        return;
    snprintf(db, sizeof db, "%s/db.sqlite", dir);
    snprintf(empty_file, sizeof empty_file, "%s/empty-token", dir);
    snprintf(spaced_file, sizeof spaced_file, "%s/spaced-token", dir);
    snprintf(missing_file, sizeof missing_file, "%s/no-such-token", dir);
    api_write_file(empty_file, "\n");
    api_write_file(spaced_file, "two words\n");
    char no_root[340], no_db[340];
    snprintf(no_root, sizeof no_root, "%s/no-such-root", dir);
    /* A file where the bad --db wants a folder (an empty file is a good --db). */
    snprintf(no_db, sizeof no_db, "%s/db.sqlite/under-a-file.sqlite", dir);
    api_write_file(db, "");
    static const struct {
        const char *flag, *env;
    } names[] = {
        {"--listen", "DSOND_LISTEN"},
        {"--db", "DSOND_DB"},
        {"--content-root", "DSOND_CONTENT_ROOTS"},
        {"--threads", "DSOND_THREADS"},
        {"--max-connections", "DSOND_MAX_CONNECTIONS"},
        {"--max-body-bytes", "DSOND_MAX_BODY_BYTES"},
        {"--max-inflated-bytes", "DSOND_MAX_INFLATED_BYTES"},
        {"--max-json-depth", "DSOND_MAX_JSON_DEPTH"},
        {"--max-nodes-per-file", "DSOND_MAX_NODES_PER_FILE"},
        {"--max-channels-per-request", "DSOND_MAX_CHANNELS_PER_REQUEST"},
        {"--max-nodes-per-query", "DSOND_MAX_NODES_PER_QUERY"},
        {"--max-formulas-per-file", "DSOND_MAX_FORMULAS_PER_FILE"},
        {"--rig-cache-bytes", "DSOND_RIG_CACHE_BYTES"},
        {"--request-timeout", "DSOND_REQUEST_TIMEOUT"},
        {"--drain-seconds", "DSOND_DRAIN_SECONDS"},
        {"--drain-delay", "DSOND_DRAIN_DELAY"},
        {"--token-file", "DSOND_TOKEN_FILE"},
        {"--allow-anonymous-writes", "DSOND_ALLOW_ANONYMOUS_WRITES"},
        {"--max-json-values", "DSOND_MAX_JSON_VALUES"},
        {"--max-parse-bytes", "DSOND_MAX_PARSE_BYTES"},
        {"--max-connections-per-ip", "DSOND_MAX_CONNECTIONS_PER_IP"},
        {"--header-timeout", "DSOND_HEADER_TIMEOUT"},
        {"--min-body-rate", "DSOND_MIN_BODY_RATE"},
        {"--query-timeout", "DSOND_QUERY_TIMEOUT"},
        {"--cors-origin", "DSOND_CORS_ORIGINS"},
        {"--allowed-host", "DSOND_ALLOWED_HOSTS"},
        {"--storage-reserve", "DSOND_STORAGE_RESERVE"},
        {"--max-change-log", "DSOND_MAX_CHANGE_LOG"},
        {"--max-changes-wait", "DSOND_MAX_CHANGES_WAIT"},
        {"--max-change-waiters", "DSOND_MAX_CHANGE_WAITERS"},
        {"--max-bundle-entries", "DSOND_MAX_BUNDLE_ENTRIES"},
        {"--max-bundle-entry-bytes", "DSOND_MAX_BUNDLE_ENTRY_BYTES"},
        {"--max-bundle-inflated-bytes", "DSOND_MAX_BUNDLE_INFLATED_BYTES"},
        {"--read-only", "DSOND_READ_ONLY"},
        {"--follow", "DSOND_FOLLOW"},
        {"--follow-interval", "DSOND_FOLLOW_INTERVAL"},
        {"--max-snapshots", "DSOND_MAX_SNAPSHOTS"},
        {"--max-snapshot-bytes", "DSOND_MAX_SNAPSHOT_BYTES"},
        {"--max-formula-operations", "DSOND_MAX_FORMULA_OPERATIONS"},
        {"--max-path-bytes", "DSOND_MAX_PATH_BYTES"},
        {"--max-target-bytes", "DSOND_MAX_TARGET_BYTES"},
        {"--max-head-bytes", "DSOND_MAX_HEAD_BYTES"},
        {"--heap-keep-bytes", "DSOND_HEAP_KEEP_BYTES"},
    };
    const struct {
        int option; /* index into names */
        const char *value;
    } bad[] = {
        {0, "nocolon"},
        {0, "127.0.0.1:65536"},
        {0, ":8080"},
        {0, "[::1]8080"},
        {1, ""},
        {1, no_db},
        {2, ""},
        {2, no_root},
        {3, "many"},
        {3, "257"},
        {3, "-1"},
        {4, "0"},
        {4, "65537"},
        {5, "0"},
        {5, "12X"},
        {6, "-5"},
        {6, "1T"},
        {7, "1"},
        {7, "2049"},
        {8, "0"},
        {8, "ten"},
        {9, "0"},
        {10, "1.5"},
        {11, "0"},
        {12, "lots"},
        {13, "0"},
        {13, "86401"},
        {14, "3601"},
        {14, "-1"},
        {14, "soon"},
        {15, "x"},
        {15, "10s"},
        {16, ""},
        {16, missing_file},
        {16, empty_file},
        {16, spaced_file},
        {17, "maybe"},
        {17, "2"},
        {18, "0"},
        {18, "many"},
        {18, "-3"},
        {18, "1.5M"},
        {19, "0"},
        {19, "1T"},
        {19, "lots"},
        {19, "-1G"},
        {20, "many"},
        {20, "-1"},
        {20, "65537"},
        {21, "0"},
        {21, "86401"},
        {21, "soon"},
        {22, "0"},
        {22, "fast"},
        {22, "-1"},
        {22, "8T"},
        {23, "0"},
        {23, "-1"},
        {23, "0.0001"},
        {23, "86400.5"},
        {23, "1e3"},
        {23, "0x10"},
        {23, "inf"},
        {23, "nan"},
        {23, "."},
        {23, ""},
        {23, "10s"},
        {23, "1,5"},
        {24, ""},
        {24, "app.example"},
        {24, "http://app.example/"},
        {24, "null"},
        {24, "http://a b"},
        {24, "http://app.example:99999"},
        {24, "http://[::1"},
        {24, "ftp//x"},
        {24, "https://app.example/path"},
        {25, ""},
        {25, "dsond.example:8080"},
        {25, "a/b"},
        {25, ".[::1]"},
        {25, "[::1"},
        {25, "two words"},
        {26, "0"},
        {26, "lots"},
        {26, "-1"},
        {26, "1T"},
        {27, "0"},
        {27, "lots"},
        {27, "-1"},
        {28, "3601"},
        {28, "-1"},
        {28, "soon"},
        {29, "0"},
        {29, "65537"},
        {29, "many"},
        {30, "0"},
        {30, "1T"},
        {31, "0"},
        {31, "big"},
        {32, "0"},
        {32, "-4G"},
        {33, "maybe"},
        {33, "2"},
        {34, "https://writer:8080"},
        {34, "writer:8080"},
        {34, "http://"},
        {34, "http://writer:0"},
        {34, "http://writer:65536"},
        {34, "http://writer/v1"},
        {34, "http://wri ter"},
        {34, ""},
        {35, "3601"},
        {35, "-1"},
        {36, "0"},
        {36, "65"},
        {36, "x"},
        {37, "0"},
        {37, "1T"},
        {38, "0"},
        {38, "1025"},
        {38, "many"},
        {39, "15"},
        {39, "4097"},
        {39, "-1"},
        {40, "255"},
        {40, "97K"},
        {40, "33K"},
        {41, "1023"},
        {41, "97K"},
        {41, "8K"},
        {42, "2G"},
        {42, "-1"},
        {42, "lots"},
        {42, "127K"},
    };
    char err[4096];
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        const char *flag = names[bad[i].option].flag, *env = names[bad[i].option].env;
        const char *value = bad[i].value;
        /* As a flag, after good values that would otherwise serve. */
        char flag_arg[600];
        snprintf(flag_arg, sizeof flag_arg, "%s=%s", flag, value);
        const char *args[] = {"serve", "--listen", "127.0.0.1:0", "--db", db, flag_arg, NULL};
        int rc = run_dsond(dir, args, NULL, NULL, err, sizeof err);
        CHECK_MSG(rc == 78, "%s: exit %d, expected 78; stderr: %s", flag_arg, rc, err);
        CHECK_MSG(strstr(err, flag) != NULL, "%s: stderr does not name %s: %s", flag_arg, flag,
                  err);
        /* As the environment variable, with no flag for that option. */
        const char *env_args[6] = {"serve"};
        int n = 1;
        if (bad[i].option != 0) {
            env_args[n++] = "--listen";
            env_args[n++] = "127.0.0.1:0";
        }
        if (bad[i].option != 1) {
            env_args[n++] = "--db";
            env_args[n++] = db;
        }
        env_args[n] = NULL;
        rc = run_dsond(dir, env_args, env, value, err, sizeof err);
        CHECK_MSG(rc == 78, "%s=%s: exit %d, expected 78; stderr: %s", env, value, rc, err);
        /* What parses but cannot be used (a folder that cannot be made, a
         * root that is not there) is found at start-up, which names the
         * option by its flag whichever way it was given. */
        bool found_at_start = value[0] != '\0' && (bad[i].option == 1 || bad[i].option == 2);
        const char *named = found_at_start ? flag : env;
        CHECK_MSG(strstr(err, named) != NULL, "%s=%s: stderr does not name %s: %s", env, value,
                  named, err);
    }
    api_remove_dir(dir);
}

TEST(usage_errors_exit_64)
{
    char dir[256], db[320];
    if (!api_temp_dir("ops", dir, sizeof dir))
        return;
    snprintf(db, sizeof db, "%s/db.sqlite", dir);
    char err[4096];
    const char *const cases[][6] = {
        {"serve", "--db", db, "--no-such-flag", NULL},
        {"serve", "--db", db, "--drain-seconds", NULL},
        {"serve", "--db", db, "stray-argument", NULL},
        {"serve", "--db", db, "--as", "x", NULL},
        {"ingest", "--db", db, "--drain-seconds=3", "x.dsf", NULL},
        {"ingest", "--db", db, "--token-file=x", "x.dsf", NULL},
        {"frobnicate", NULL},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        int rc = run_dsond(dir, cases[i], NULL, NULL, err, sizeof err);
        CHECK_MSG(rc == 64, "case %zu (%s %s): exit %d, expected 64; stderr: %s", i, cases[i][0],
                  cases[i][1] ? cases[i][1] : "", rc, err);
        CHECK_MSG(err[0] != '\0', "case %zu: no message", i);
    }
    api_remove_dir(dir);
}

TEST(help_lists_every_option_with_its_variable)
{
    char dir[256];
    if (!api_temp_dir("ops", dir, sizeof dir))
        return;
    char out_path[320];
    snprintf(out_path, sizeof out_path, "%s/help.txt", dir);
    char command[900];
    snprintf(command, sizeof command, "'%s' --help > '%s'", api_dsond_bin(), out_path);
    CHECK_INT(system(command), 0);
    char *help = harness_read_file(out_path, NULL);
    static const char *const flags[] = {"--listen",
                                        "--db",
                                        "--content-root",
                                        "--threads",
                                        "--max-connections",
                                        "--max-body-bytes",
                                        "--max-inflated-bytes",
                                        "--max-json-depth",
                                        "--max-nodes-per-file",
                                        "--max-channels-per-request",
                                        "--max-nodes-per-query",
                                        "--max-formulas-per-file",
                                        "--rig-cache-bytes",
                                        "--request-timeout",
                                        "--drain-seconds",
                                        "--drain-delay",
                                        "--token-file",
                                        "--allow-anonymous-writes",
                                        "--max-json-values",
                                        "--max-parse-bytes",
                                        "--max-connections-per-ip",
                                        "--header-timeout",
                                        "--min-body-rate",
                                        "--query-timeout",
                                        "--cors-origin",
                                        "--allowed-host",
                                        "--storage-reserve",
                                        "--max-change-log",
                                        "--max-changes-wait",
                                        "--max-change-waiters",
                                        "--max-bundle-entries",
                                        "--max-bundle-entry-bytes",
                                        "--max-bundle-inflated-bytes",
                                        "--read-only",
                                        "--follow",
                                        "--follow-interval",
                                        "--max-snapshots",
                                        "--max-snapshot-bytes",
                                        "--max-formula-operations",
                                        "--max-path-bytes",
                                        "--max-target-bytes",
                                        "--max-head-bytes",
                                        "--heap-keep-bytes",
                                        NULL};
    for (int i = 0; flags[i] != NULL; i++) {
        CHECK_MSG(help != NULL && strstr(help, flags[i]) != NULL, "--help lacks %s", flags[i]);
        CHECK_MSG(help != NULL && strstr(help, option_envs[i]) != NULL, "--help lacks %s",
                  option_envs[i]);
    }
    free(help);
    api_remove_dir(dir);
}

TEST(flag_beats_environment_beats_default)
{
    struct api_server s;
    setenv("DSOND_DRAIN_SECONDS", "5", 1);
    setenv("DSOND_DRAIN_DELAY", "0", 1);
    setenv("DSOND_MAX_JSON_VALUES", "5000", 1);
    setenv("DSOND_MAX_PARSE_BYTES", "1M", 1);
    static const char *const args[] = {"--drain-seconds", "7", "--max-parse-bytes", "2G", NULL};
    if (!api_start(&s, args))
        return;
    json_t *lines = api_log_lines(&s, "configuration", NULL);
    json_t *config = json_object_get(json_array_get(lines, 0), "config");
    CHECK_INT(json_integer_value(json_object_get(config, "drain_seconds")), 7);
    CHECK_INT(json_integer_value(json_object_get(config, "drain_delay")), 0);
    CHECK_INT(json_integer_value(json_object_get(config, "request_timeout")), 60);
    CHECK_INT(json_integer_value(json_object_get(config, "max_json_values")), 5000);
    CHECK_INT(json_integer_value(json_object_get(config, "max_parse_bytes")), 2LL << 30);
    /* The slow-client bounds' defaults (README, Configuration). */
    CHECK_INT(json_integer_value(json_object_get(config, "header_timeout")), 10);
    CHECK_INT(json_integer_value(json_object_get(config, "min_body_rate")), 8192);
    CHECK_INT(json_integer_value(json_object_get(config, "max_connections_per_ip")), 0);
    CHECK_NEAR(json_number_value(json_object_get(config, "query_timeout")), 10.0, 0);
    CHECK_INT(json_integer_value(json_object_get(config, "storage_reserve")), 16 << 20);
    /* The change feed's, bundles' and replicas' defaults (README, Configuration). */
    CHECK_INT(json_integer_value(json_object_get(config, "max_change_log")), 100000);
    CHECK_INT(json_integer_value(json_object_get(config, "max_changes_wait")), 30);
    CHECK_INT(json_integer_value(json_object_get(config, "max_change_waiters")), 256);
    CHECK_INT(json_integer_value(json_object_get(config, "max_bundle_entries")), 100000);
    CHECK_INT(json_integer_value(json_object_get(config, "max_bundle_entry_bytes")), 256LL << 20);
    CHECK_INT(json_integer_value(json_object_get(config, "max_bundle_inflated_bytes")), 4LL << 30);
    CHECK_INT(json_integer_value(json_object_get(config, "max_snapshots")), 2);
    CHECK_INT(json_integer_value(json_object_get(config, "max_snapshot_bytes")), 64LL << 30);
    CHECK_INT(json_integer_value(json_object_get(config, "follow_interval")), 5);
    /* The head's, paths' and formulas' bounds' defaults (README, Limits). */
    CHECK_INT(json_integer_value(json_object_get(config, "max_target_bytes")), 16384);
    CHECK_INT(json_integer_value(json_object_get(config, "max_head_bytes")), 32768);
    CHECK_INT(json_integer_value(json_object_get(config, "max_path_bytes")), 4096);
    CHECK_INT(json_integer_value(json_object_get(config, "max_formula_operations")), 1024);
    CHECK(json_is_false(json_object_get(config, "read_only")));
    CHECK(json_is_null(json_object_get(config, "follow")));
    json_decref(lines);
    unsetenv("DSOND_MAX_JSON_VALUES");
    unsetenv("DSOND_MAX_PARSE_BYTES");
    CHECK_INT(api_server_stop(&s), 0);
    unsetenv("DSOND_DRAIN_SECONDS");
    setenv("DSOND_ALLOW_ANONYMOUS_WRITES", "yes", 1);
    setenv("DSOND_QUERY_TIMEOUT", "0.25", 1);
    if (api_server_restart(&s) != 0) {
        api_server_cleanup(&s);
        return;
    }
    lines = api_log_lines(&s, "configuration", NULL);
    config = json_object_get(json_array_get(lines, 0), "config");
    CHECK_INT(json_integer_value(json_object_get(config, "drain_seconds")), 7);
    CHECK(json_is_true(json_object_get(config, "allow_anonymous_writes")));
    CHECK_INT(json_integer_value(json_object_get(config, "max_json_values")), 16000000);
    CHECK_NEAR(json_number_value(json_object_get(config, "query_timeout")), 0.25, 0);
    json_decref(lines);
    api_server_cleanup(&s);
    unsetenv("DSOND_ALLOW_ANONYMOUS_WRITES");
    unsetenv("DSOND_QUERY_TIMEOUT");
    unsetenv("DSOND_DRAIN_DELAY");
}

TEST(non_loopback_without_a_token_is_refused)
{
    char dir[256], db[320], token_file[320];
    if (!api_temp_dir("ops", dir, sizeof dir))
        return;
    snprintf(db, sizeof db, "%s/db.sqlite", dir);
    snprintf(token_file, sizeof token_file, "%s/token", dir);
    api_write_file(token_file, "tok\n");
    char err[4096];
    static const char *const hosts[] = {"0.0.0.0:0", "[::]:0", NULL};
    for (int i = 0; hosts[i] != NULL; i++) {
        const char *args[] = {"serve", "--listen", hosts[i], "--db", db, NULL};
        int rc = run_dsond(dir, args, NULL, NULL, err, sizeof err);
        CHECK_MSG(rc == 78, "--listen %s without a token: exit %d; stderr: %s", hosts[i], rc, err);
        CHECK_MSG(strstr(err, "--listen") != NULL && strstr(err, "--token-file") != NULL &&
                      strstr(err, "--allow-anonymous-writes") != NULL,
                  "the refusal does not say what to do: %s", err);
    }
    struct stat info;
    CHECK_MSG(stat(db, &info) != 0, "the refused start created the database");
    /* With a token, or with the explicit opt-out, it serves. */
    const char *const with_token[] = {"--listen", "0.0.0.0:0", "--token-file", token_file, NULL};
    const char *const anonymous[] = {"--listen", "0.0.0.0:0", "--allow-anonymous-writes", NULL};
    const char *const *variants[] = {with_token, anonymous};
    for (int i = 0; i < 2; i++) {
        struct api_server s;
        if (!api_start(&s, variants[i]))
            continue;
        struct api_response r;
        api_get(&s, "/healthz", &r);
        CHECK_STATUS(r, 200);
        api_response_free(&r);
        api_server_cleanup(&s);
    }
    api_remove_dir(dir);
}

int main(int argc, char **argv)
{
    curl_global_init(CURL_GLOBAL_DEFAULT);
    int rc = harness_main(argc, argv, "ops_config");
    curl_global_cleanup();
    return rc;
}
