/*
 * api_client: starting and stopping a real dsond, and libcurl requests.
 */
#include "api_client.h"

#include <curl/curl.h>
#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/prctl.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>
#include <zlib.h>

#include "../unit/harness.h"

#define START_TIMEOUT_SECONDS   10.0
#define STOP_TIMEOUT_SECONDS    15.0
#define REQUEST_TIMEOUT_SECONDS 30L

double api_now_seconds(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec / 1e9;
}

void api_sleep_ms(long ms)
{
    struct timespec ts = {ms / 1000, (ms % 1000) * 1000000L};
    while (nanosleep(&ts, &ts) != 0 && errno == EINTR)
        continue;
}

const char *api_dsond_bin(void)
{
    const char *bin = getenv("DSOND_BIN");
    return bin != NULL && bin[0] != '\0' ? bin : "build/dsond";
}

/* The last `max` bytes of a file, for failure messages (static buffer). */
static const char *file_tail(const char *path, size_t max)
{
    static char text[4096];
    size_t size = 0;
    char *data = harness_read_file(path, &size);
    text[0] = '\0';
    if (data == NULL)
        return "(unreadable)";
    if (max >= sizeof text)
        max = sizeof text - 1;
    size_t start = size > max ? size - max : 0;
    snprintf(text, sizeof text, "%s", data + start);
    free(data);
    return text;
}

void api_server_check_stderr(const struct api_server *server)
{
    static const char *const markers[] = {"AddressSanitizer", "LeakSanitizer",
                                          "UndefinedBehaviorSanitizer", "runtime error", NULL};
    if (server->err_log[0] == '\0')
        return;
    char *data = harness_read_file(server->err_log, NULL);
    if (data == NULL)
        return;
    for (int i = 0; markers[i] != NULL; i++) {
        const char *at = strstr(data, markers[i]);
        if (at != NULL) {
            size_t offset = (size_t)(at - data);
            size_t from = offset > 200 ? offset - 200 : 0;
            harness_fail(__FILE__, __LINE__, "dsond stderr (%s) has \"%s\":\n%.3000s",
                         server->err_log, markers[i], data + from);
            break;
        }
    }
    free(data);
}

/* Scans the stdout log for the "listening" line; 1 = found (port set), 0 = not yet. */
static int find_listening(struct api_server *server)
{
    char *data = harness_read_file(server->out_log, NULL);
    int found = 0;
    if (data == NULL)
        return 0;
    char *save = NULL;
    for (char *line = strtok_r(data, "\n", &save); line != NULL && !found;
         line = strtok_r(NULL, "\n", &save)) {
        json_t *event = json_loads(line, 0, NULL);
        if (event == NULL)
            continue;
        const char *msg = api_json_str(event, "msg");
        json_t *port = json_object_get(event, "port");
        if (msg != NULL && strcmp(msg, "listening") == 0 && json_is_integer(port) &&
            json_integer_value(port) > 0 && json_integer_value(port) < 65536) {
            server->port = (int)json_integer_value(port);
            found = 1;
        }
        json_decref(event);
    }
    free(data);
    return found;
}

static int launch(struct api_server *server)
{
    const char *bin = api_dsond_bin();
    char *argv[API_MAX_ARGS + 12];
    int argc = 0;
    server->starts++;
    snprintf(server->out_log, sizeof server->out_log, "%s/stdout.%d.log", server->dir,
             server->starts);
    snprintf(server->err_log, sizeof server->err_log, "%s/stderr.%d.log", server->dir,
             server->starts);
    argv[argc++] = (char *)bin;
    argv[argc++] = (char *)"serve";
    argv[argc++] = (char *)"--listen";
    argv[argc++] = (char *)"127.0.0.1:0";
    argv[argc++] = (char *)"--db";
    argv[argc++] = server->db;
    argv[argc++] = (char *)"--threads";
    argv[argc++] = (char *)"2";
    for (int i = 0; i < server->arg_count; i++)
        argv[argc++] = server->args[i];
    argv[argc] = NULL;

    int out = open(server->out_log, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
    int err = open(server->err_log, O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0600);
    if (out < 0 || err < 0) {
        harness_fail(__FILE__, __LINE__, "cannot create the log files in %s: %s", server->dir,
                     strerror(errno));
        if (out >= 0)
            close(out);
        if (err >= 0)
            close(err);
        return -1;
    }
    fflush(NULL);
    pid_t parent = getpid();
    pid_t pid = fork();
    if (pid < 0) {
        harness_fail(__FILE__, __LINE__, "fork: %s", strerror(errno));
        close(out);
        close(err);
        return -1;
    }
    if (pid == 0) {
        /* A test child that dies must not leave its server behind. */
        prctl(PR_SET_PDEATHSIG, SIGTERM);
        if (getppid() != parent)
            _exit(127);
        int devnull = open("/dev/null", O_RDONLY);
        if (devnull >= 0)
            dup2(devnull, STDIN_FILENO);
        dup2(out, STDOUT_FILENO);
        dup2(err, STDERR_FILENO);
        execvp(bin, argv);
        fprintf(stderr, "exec %s: %s\n", bin, strerror(errno));
        _exit(127);
    }
    close(out);
    close(err);
    server->pid = pid;
    server->port = 0;

    double deadline = api_now_seconds() + START_TIMEOUT_SECONDS;
    while (api_now_seconds() < deadline) {
        if (find_listening(server))
            return 0;
        int status = 0;
        pid_t done = waitpid(pid, &status, WNOHANG);
        if (done == pid) {
            server->pid = 0;
            harness_fail(__FILE__, __LINE__,
                         "%s exited (status 0x%x) before listening; stdout:\n%s\nstderr:\n%s", bin,
                         (unsigned)status, file_tail(server->out_log, 1500),
                         file_tail(server->err_log, 1500));
            return -1;
        }
        api_sleep_ms(5);
    }
    harness_fail(__FILE__, __LINE__, "%s did not log \"listening\" within %.0f s; stderr:\n%s", bin,
                 START_TIMEOUT_SECONDS, file_tail(server->err_log, 1500));
    api_server_stop(server);
    return -1;
}

int api_server_start(struct api_server *server, const char *const *extra_args)
{
    memset(server, 0, sizeof *server);
    const char *tmp = getenv("TMPDIR");
    snprintf(server->dir, sizeof server->dir, "%s/dsond-api-XXXXXX",
             tmp != NULL && tmp[0] != '\0' ? tmp : "/tmp");
    if (mkdtemp(server->dir) == NULL) {
        harness_fail(__FILE__, __LINE__, "mkdtemp %s: %s", server->dir, strerror(errno));
        server->dir[0] = '\0';
        return -1;
    }
    snprintf(server->db, sizeof server->db, "%s/db.sqlite", server->dir);
    for (int i = 0; extra_args != NULL && extra_args[i] != NULL && i < API_MAX_ARGS; i++)
        server->args[server->arg_count++] = strdup(extra_args[i]);
    return launch(server);
}

int api_server_restart(struct api_server *server)
{
    if (server->pid != 0) {
        harness_fail(__FILE__, __LINE__, "api_server_restart: the server still runs");
        return -1;
    }
    return launch(server);
}

int api_server_stop(struct api_server *server)
{
    if (server->pid == 0)
        return 0;
    int status = 0, result;
    pid_t done = waitpid(server->pid, &status, WNOHANG);
    if (done == server->pid) {
        /* It ended on its own (or something else signalled it) mid-test. */
        server->pid = 0;
        harness_fail(__FILE__, __LINE__,
                     "dsond was gone before the test stopped it (status 0x%x); last log "
                     "lines:\n%s\nstderr:\n%s",
                     (unsigned)status, file_tail(server->out_log, 600),
                     file_tail(server->err_log, 1500));
        api_server_check_stderr(server);
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
    }
    kill(server->pid, SIGTERM);
    result = api_wait_exit(server->pid, STOP_TIMEOUT_SECONDS);
    if (result < 0) {
        harness_fail(__FILE__, __LINE__, "dsond (pid %d) did not stop within %.0f s of SIGTERM",
                     (int)server->pid, STOP_TIMEOUT_SECONDS);
        result = 128 + SIGKILL;
    }
    server->pid = 0;
    if (result != 0)
        harness_fail(__FILE__, __LINE__, "dsond exited with status %d after SIGTERM; stderr:\n%s",
                     result, file_tail(server->err_log, 3000));
    api_server_check_stderr(server);
    return result;
}

int api_wait_exit(pid_t pid, double seconds)
{
    int status = 0;
    double deadline = api_now_seconds() + seconds;
    pid_t done;
    while ((done = waitpid(pid, &status, WNOHANG)) == 0 && api_now_seconds() < deadline)
        api_sleep_ms(5);
    if (done == 0) {
        kill(pid, SIGKILL);
        waitpid(pid, &status, 0);
        return -1;
    }
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

static void remove_tree(const char *path)
{
    DIR *dir = opendir(path);
    if (dir != NULL) {
        struct dirent *entry;
        while ((entry = readdir(dir)) != NULL) {
            if (strcmp(entry->d_name, ".") == 0 || strcmp(entry->d_name, "..") == 0)
                continue;
            char child[1024];
            struct stat info;
            snprintf(child, sizeof child, "%s/%s", path, entry->d_name);
            if (lstat(child, &info) == 0 && S_ISDIR(info.st_mode))
                remove_tree(child);
            else
                unlink(child);
        }
        closedir(dir);
    }
    rmdir(path);
}

void api_server_cleanup(struct api_server *server)
{
    api_server_stop(server);
    api_remove_dir(server->dir);
    for (int i = 0; i < server->arg_count; i++)
        free(server->args[i]);
    server->arg_count = 0;
    server->dir[0] = '\0';
}

void api_remove_dir(const char *dir)
{
    if (dir[0] != '\0' && getenv("DSOND_API_KEEP") == NULL)
        remove_tree(dir);
}

bool api_temp_dir(const char *name, char *dir, size_t size)
{
    const char *tmp = getenv("TMPDIR");
    snprintf(dir, size, "%s/dsond-%s-XXXXXX", tmp != NULL && tmp[0] != '\0' ? tmp : "/tmp", name);
    if (mkdtemp(dir) == NULL) {
        harness_fail(__FILE__, __LINE__, "mkdtemp %s: %s", dir, strerror(errno));
        dir[0] = '\0';
        return false;
    }
    return true;
}

void api_write_file(const char *path, const char *text)
{
    FILE *f = fopen(path, "wb");
    if (f == NULL) {
        harness_fail(__FILE__, __LINE__, "cannot write %s: %s", path, strerror(errno));
        return;
    }
    fputs(text, f);
    fclose(f);
}

int api_server_stop_with(struct api_server *server, int signal_number, double seconds)
{
    if (server->pid == 0)
        return -1;
    kill(server->pid, signal_number);
    int result = api_wait_exit(server->pid, seconds);
    if (result < 0)
        harness_fail(__FILE__, __LINE__, "dsond did not exit within %.1f s of the signal", seconds);
    server->pid = 0;
    api_server_check_stderr(server);
    return result;
}

long api_proc_status_kb(pid_t pid, const char *name)
{
    char path[64], line[256];
    long value = -1;
    snprintf(path, sizeof path, "/proc/%d/status", (int)pid);
    FILE *file = fopen(path, "r");
    if (file == NULL)
        return -1;
    size_t len = strlen(name);
    while (fgets(line, sizeof line, file) != NULL)
        if (strncmp(line, name, len) == 0 && line[len] == ':')
            value = strtol(line + len + 1, NULL, 10);
    fclose(file);
    return value;
}

bool api_runs_under_asan(pid_t pid)
{
    char path[64], line[1024];
    bool found = false;
    snprintf(path, sizeof path, "/proc/%d/maps", (int)pid);
    /* Read by lines: /proc files have no size for harness_read_file. */
    FILE *file = fopen(path, "r");
    while (file != NULL && !found && fgets(line, sizeof line, file) != NULL)
        found = strstr(line, "libasan") != NULL;
    if (file != NULL)
        fclose(file);
    return found;
}

/* ---- the log ---- */

json_t *api_log_lines(const struct api_server *server, const char *msg, const char *request_id)
{
    json_t *found = json_array();
    double deadline = api_now_seconds() + 2.0;
    do {
        json_array_clear(found);
        char *data = harness_read_file(server->out_log, NULL);
        char *save = NULL;
        for (char *line = data != NULL ? strtok_r(data, "\n", &save) : NULL; line != NULL;
             line = strtok_r(NULL, "\n", &save)) {
            json_t *event = json_loads(line, 0, NULL);
            const char *m = api_json_str(event, "msg");
            const char *id = api_json_str(event, "request_id");
            if (m != NULL && strcmp(m, msg) == 0 &&
                (request_id == NULL || (id != NULL && strcmp(id, request_id) == 0)))
                json_array_append(found, event);
            json_decref(event);
        }
        free(data);
        if (json_array_size(found) > 0)
            break;
        api_sleep_ms(20);
    } while (api_now_seconds() < deadline);
    return found;
}

void api_check_log_is_json(const struct api_server *server)
{
    char *data = harness_read_file(server->out_log, NULL);
    char *save = NULL;
    int lines = 0;
    for (char *line = data != NULL ? strtok_r(data, "\n", &save) : NULL; line != NULL;
         line = strtok_r(NULL, "\n", &save)) {
        json_t *event = json_loads(line, 0, NULL);
        CHECK_MSG(json_is_object(event) && api_json_str(event, "ts") != NULL &&
                      api_json_str(event, "level") != NULL && api_json_str(event, "msg") != NULL,
                  "log line is not {ts, level, msg, ...}: %.300s", line);
        json_decref(event);
        lines++;
    }
    CHECK(lines > 0);
    free(data);
}

/* ---- requests ---- */

struct buffer {
    char *data;
    size_t len, cap;
};

static size_t on_body(char *data, size_t size, size_t count, void *context)
{
    struct buffer *b = context;
    size_t n = size * count;
    if (b->len + n + 1 > b->cap) {
        size_t cap = b->cap == 0 ? 4096 : b->cap;
        while (cap < b->len + n + 1)
            cap *= 2;
        char *bigger = realloc(b->data, cap);
        if (bigger == NULL)
            return 0;
        b->data = bigger;
        b->cap = cap;
    }
    memcpy(b->data + b->len, data, n);
    b->len += n;
    b->data[b->len] = '\0';
    return n;
}

static void copy_header_value(char *out, size_t size, const char *value, size_t len)
{
    while (len > 0 && (value[0] == ' ' || value[0] == '\t')) {
        value++;
        len--;
    }
    while (len > 0 && (value[len - 1] == '\r' || value[len - 1] == '\n' || value[len - 1] == ' ' ||
                       value[len - 1] == '\t'))
        len--;
    if (len >= size)
        len = size - 1;
    memcpy(out, value, len);
    out[len] = '\0';
}

static size_t on_header(char *data, size_t size, size_t count, void *context)
{
    struct api_response *r = context;
    size_t n = size * count;
    const char *colon = memchr(data, ':', n);
    if (colon == NULL) {
        /* A new status line (after 100 Continue, say) starts a new header set. */
        if (n >= 5 && strncmp(data, "HTTP/", 5) == 0) {
            r->content_type[0] = r->request_id[0] = r->allow[0] = '\0';
            r->has_request_id = r->has_allow = false;
            free(r->headers);
            r->headers = NULL;
            r->headers_len = 0;
        }
        return n;
    }
    char *grown = realloc(r->headers, r->headers_len + n + 1);
    if (grown == NULL)
        return 0;
    memcpy(grown + r->headers_len, data, n);
    r->headers_len += n;
    grown[r->headers_len] = '\0';
    r->headers = grown;
    size_t name_len = (size_t)(colon - data);
    const char *value = colon + 1;
    size_t value_len = n - name_len - 1;
    if (name_len == 12 && strncasecmp(data, "Content-Type", 12) == 0) {
        copy_header_value(r->content_type, sizeof r->content_type, value, value_len);
    } else if (name_len == 12 && strncasecmp(data, "X-Request-ID", 12) == 0) {
        copy_header_value(r->request_id, sizeof r->request_id, value, value_len);
        r->has_request_id = true;
    } else if (name_len == 5 && strncasecmp(data, "Allow", 5) == 0) {
        copy_header_value(r->allow, sizeof r->allow, value, value_len);
        r->has_allow = true;
    }
    return n;
}

static int curl_ready(void)
{
    static int done;
    if (!done) {
        if (curl_global_init(CURL_GLOBAL_DEFAULT) != 0)
            return -1;
        done = 1;
    }
    return 0;
}

/* A slow body: at most `chunk` bytes a read, `delay_ms` before each after the first. */
static size_t on_read(char *buffer, size_t size, size_t count, void *context)
{
    struct api_slow_body *b = context;
    size_t sent = atomic_load(&b->sent);
    if (sent >= b->len)
        return 0;
    if (sent > 0 && b->delay_ms > 0)
        api_sleep_ms(b->delay_ms);
    size_t n = size * count;
    if (n > b->chunk)
        n = b->chunk;
    if (n > b->len - sent)
        n = b->len - sent;
    memcpy(buffer, b->data + sent, n);
    atomic_store(&b->sent, sent + n);
    return n;
}

/* One request; the body is `body` (may be NULL) or, when `slow` is not NULL, read from it. */
static int perform(const struct api_server *server, const char *method, const char *path,
                   const void *body, size_t body_len, struct api_slow_body *slow,
                   const char *const *headers, struct api_response *out)
{
    struct buffer received = {0};
    struct curl_slist *list = NULL;
    bool has_expect = false, has_type = false;
    char url[8192];
    memset(out, 0, sizeof *out);
    if (curl_ready() != 0) {
        snprintf(out->error, sizeof out->error, "curl_global_init failed");
        return -1;
    }
    CURL *curl = curl_easy_init();
    if (curl == NULL) {
        snprintf(out->error, sizeof out->error, "curl_easy_init failed");
        return -1;
    }
    snprintf(url, sizeof url, "http://127.0.0.1:%d%s", server->port, path);
    curl_easy_setopt(curl, CURLOPT_URL, url);
    curl_easy_setopt(curl, CURLOPT_NOSIGNAL, 1L);
    curl_easy_setopt(curl, CURLOPT_PATH_AS_IS, 1L);
    curl_easy_setopt(curl, CURLOPT_TIMEOUT, REQUEST_TIMEOUT_SECONDS);
    curl_easy_setopt(curl, CURLOPT_CONNECTTIMEOUT, 5L);
    curl_easy_setopt(curl, CURLOPT_PROXY, "");
    curl_easy_setopt(curl, CURLOPT_WRITEFUNCTION, on_body);
    curl_easy_setopt(curl, CURLOPT_WRITEDATA, &received);
    curl_easy_setopt(curl, CURLOPT_HEADERFUNCTION, on_header);
    curl_easy_setopt(curl, CURLOPT_HEADERDATA, out);
    curl_easy_setopt(curl, CURLOPT_ERRORBUFFER, out->error);

    for (int i = 0; headers != NULL && headers[i] != NULL; i++) {
        if (strncasecmp(headers[i], "Expect:", 7) == 0)
            has_expect = true;
        if (strncasecmp(headers[i], "Content-Type:", 13) == 0)
            has_type = true;
        list = curl_slist_append(list, headers[i]);
    }
    if (!has_expect)
        list = curl_slist_append(list, "Expect:");
    /* libcurl labels a body application/x-www-form-urlencoded, a type no
     * write takes (415): name one that every write does. */
    if ((body != NULL || slow != NULL) && !has_type)
        list = curl_slist_append(list, "Content-Type: application/json");
    curl_easy_setopt(curl, CURLOPT_HTTPHEADER, list);

    if (slow != NULL) {
        curl_easy_setopt(curl, CURLOPT_UPLOAD, 1L);
        if (strcmp(method, "PUT") != 0)
            curl_easy_setopt(curl, CURLOPT_CUSTOMREQUEST, method);
        curl_easy_setopt(curl, CURLOPT_READFUNCTION, on_read);
        curl_easy_setopt(curl, CURLOPT_READDATA, slow);
        curl_easy_setopt(curl, CURLOPT_INFILESIZE_LARGE, (curl_off_t)slow->len);
        curl_easy_setopt(curl, CURLOPT_UPLOAD_BUFFERSIZE, (long)slow->chunk);
    } else if (strcmp(method, "GET") == 0 && body == NULL) {
        curl_easy_setopt(curl, CURLOPT_HTTPGET, 1L);
    } else if (strcmp(method, "HEAD") == 0) {
        curl_easy_setopt(curl, CURLOPT_NOBODY, 1L);
    } else {
        curl_easy_setopt(curl, CURLOPT_CUSTOMREQUEST, method);
        if (body != NULL) {
            curl_easy_setopt(curl, CURLOPT_POSTFIELDS, body);
            curl_easy_setopt(curl, CURLOPT_POSTFIELDSIZE_LARGE, (curl_off_t)body_len);
        }
    }

    CURLcode rc = curl_easy_perform(curl);
    if (rc == CURLE_OK) {
        curl_easy_getinfo(curl, CURLINFO_RESPONSE_CODE, &out->status);
    } else {
        out->status = 0;
        if (out->error[0] == '\0')
            snprintf(out->error, sizeof out->error, "%s", curl_easy_strerror(rc));
    }
    curl_slist_free_all(list);
    curl_easy_cleanup(curl);

    out->body = received.data != NULL ? received.data : strdup("");
    out->body_len = received.len;
    if (out->body_len > 0)
        out->json = json_loadb(out->body, out->body_len, 0, NULL);
    return rc == CURLE_OK ? 0 : -1;
}

int api_request(const struct api_server *server, const char *method, const char *path,
                const void *body, size_t body_len, const char *const *headers,
                struct api_response *out)
{
    return perform(server, method, path, body, body_len, NULL, headers, out);
}

int api_request_slow(const struct api_server *server, const char *method, const char *path,
                     struct api_slow_body *body, const char *const *headers,
                     struct api_response *out)
{
    return perform(server, method, path, NULL, 0, body, headers, out);
}

bool api_response_header(const struct api_response *response, const char *name, char *out,
                         size_t size)
{
    size_t len = strlen(name);
    for (const char *line = response->headers; line != NULL && *line != '\0';) {
        const char *end = strchr(line, '\n');
        size_t line_len = end != NULL ? (size_t)(end - line) : strlen(line);
        if (line_len > len && strncasecmp(line, name, len) == 0 && line[len] == ':') {
            copy_header_value(out, size, line + len + 1, line_len - len - 1);
            return true;
        }
        line = end != NULL ? end + 1 : NULL;
    }
    return false;
}

void api_response_free(struct api_response *response)
{
    if (response == NULL)
        return;
    free(response->body);
    free(response->headers);
    json_decref(response->json);
    memset(response, 0, sizeof *response);
}

int api_get(const struct api_server *server, const char *path, struct api_response *out)
{
    return api_request(server, "GET", path, NULL, 0, NULL, out);
}

int api_put(const struct api_server *server, const char *path, const void *body, size_t len,
            struct api_response *out)
{
    return api_request(server, "PUT", path, body != NULL ? body : "", len, NULL, out);
}

int api_post(const struct api_server *server, const char *path, const void *body, size_t len,
             struct api_response *out)
{
    return api_request(server, "POST", path, body != NULL ? body : "", len, NULL, out);
}

int api_delete(const struct api_server *server, const char *path, struct api_response *out)
{
    return api_request(server, "DELETE", path, NULL, 0, NULL, out);
}

int api_post_text(const struct api_server *server, const char *path, const char *text,
                  struct api_response *out)
{
    return api_post(server, path, text, strlen(text), out);
}

int api_post_json(const struct api_server *server, const char *path, const json_t *value,
                  struct api_response *out)
{
    char *text = json_dumps(value, JSON_COMPACT | JSON_REAL_PRECISION(17));
    if (text == NULL) {
        memset(out, 0, sizeof *out);
        snprintf(out->error, sizeof out->error, "json_dumps failed");
        return -1;
    }
    int rc = api_post_text(server, path, text, out);
    free(text);
    return rc;
}

char *api_escape(const char *text)
{
    if (curl_ready() != 0)
        return NULL;
    char *escaped = curl_easy_escape(NULL, text, (int)strlen(text));
    if (escaped == NULL)
        return NULL;
    char *copy = strdup(escaped);
    curl_free(escaped);
    return copy;
}

unsigned char *api_deflate(const void *data, size_t len, int window_bits, size_t *out_len)
{
    z_stream zs;
    memset(&zs, 0, sizeof zs);
    if (deflateInit2(&zs, Z_DEFAULT_COMPRESSION, Z_DEFLATED, window_bits, 8, Z_DEFAULT_STRATEGY) !=
        Z_OK)
        return NULL;
    size_t cap = deflateBound(&zs, (uLong)len) + 64;
    unsigned char *out = malloc(cap);
    if (out == NULL) {
        deflateEnd(&zs);
        return NULL;
    }
    zs.next_in = (Bytef *)(uintptr_t)data;
    zs.avail_in = (uInt)len;
    zs.next_out = out;
    zs.avail_out = (uInt)cap;
    int rc = deflate(&zs, Z_FINISH);
    *out_len = cap - zs.avail_out;
    deflateEnd(&zs);
    if (rc != Z_STREAM_END) {
        free(out);
        return NULL;
    }
    return out;
}

const char *api_json_str(const json_t *object, const char *key)
{
    json_t *value = json_object_get(object, key);
    return json_is_string(value) ? json_string_value(value) : NULL;
}

double api_json_num(const json_t *object, const char *key)
{
    json_t *value = json_object_get(object, key);
    return json_is_number(value) ? json_number_value(value) : NAN;
}

double api_json_at(const json_t *array, size_t index)
{
    json_t *value = json_array_get(array, index);
    return json_is_number(value) ? json_number_value(value) : NAN;
}

json_t *api_json_path(const json_t *root, const char *path)
{
    char copy[512];
    snprintf(copy, sizeof copy, "%s", path);
    json_t *at = (json_t *)root;
    char *save = NULL;
    for (char *part = strtok_r(copy, ".", &save); part != NULL && at != NULL;
         part = strtok_r(NULL, ".", &save))
        at = json_object_get(at, part);
    return at;
}

const char *api_describe(const struct api_response *response)
{
    static char text[1200];
    if (response->status == 0)
        snprintf(text, sizeof text, "no answer (%s)", response->error);
    else
        snprintf(text, sizeof text, "status %ld, %s: %.900s", response->status,
                 response->content_type[0] ? response->content_type : "(no type)",
                 response->body != NULL ? response->body : "");
    return text;
}

/* ---- shared by the test programs ---- */

bool api_start(struct api_server *server, const char *const *args)
{
    if (api_server_start(server, args) == 0)
        return true;
    api_server_cleanup(server);
    return false;
}

static const char *fixture_dir(void)
{
    const char *dir = getenv("DSOND_FIXTURES");
    return dir != NULL && dir[0] != '\0' ? dir : "tests/fixtures";
}

char *api_fixture(const char *name, size_t *len)
{
    char path[512];
    snprintf(path, sizeof path, "%s/%s", fixture_dir(), name);
    char *data = harness_read_file(path, len);
    if (data == NULL)
        harness_fail(__FILE__, __LINE__, "cannot read fixture %s", path);
    return data;
}

json_t *api_fixture_json(const char *name)
{
    char path[512];
    json_error_t error;
    snprintf(path, sizeof path, "%s/%s", fixture_dir(), name);
    json_t *doc = json_load_file(path, 0, &error);
    if (doc == NULL)
        harness_fail(__FILE__, __LINE__, "cannot parse fixture %s: %s", path, error.text);
    return doc;
}

char *api_dump(const json_t *value)
{
    return json_dumps(value, JSON_COMPACT | JSON_SORT_KEYS | JSON_REAL_PRECISION(17));
}

static bool starts_with(const char *text, const char *prefix)
{
    return text != NULL && strncmp(text, prefix, strlen(prefix)) == 0;
}

void api_check_problem_answer_at(const struct api_problem_answer *got, long status,
                                 const char *code, const char *field, const char *what,
                                 const char *file, int line)
{
    const char *label = what != NULL ? what : code;
    const char *body = got->body != NULL ? got->body : "";
    if (got->status != status)
        harness_fail(file, line, "%s: expected a %ld %s problem, got status %ld: %.900s", label,
                     status, code, got->status, body);
    if (!starts_with(got->content_type, "application/problem+json"))
        harness_fail(file, line, "%s: problem Content-Type is \"%s\"", label,
                     got->content_type != NULL ? got->content_type : "");
    if (!json_is_object(got->json)) {
        harness_fail(file, line, "%s: problem body is not a JSON object: %.900s", label, body);
        return;
    }
    json_t *st = json_object_get(got->json, "status");
    if (!json_is_integer(st) || json_integer_value(st) != status)
        harness_fail(file, line, "%s: problem \"status\" member is not %ld: %s", label, status,
                     body);
    const char *got_code = api_json_str(got->json, "code");
    if (got_code == NULL || strcmp(got_code, code) != 0)
        harness_fail(file, line, "%s: problem code \"%s\", expected \"%s\": %s", label,
                     got_code ? got_code : "(none)", code, body);
    const char *detail = api_json_str(got->json, "detail");
    if (detail == NULL || detail[0] == '\0')
        harness_fail(file, line, "%s: problem without a detail: %s", label, body);
    const char *type = api_json_str(got->json, "type");
    if (type == NULL || strstr(type, code) == NULL)
        harness_fail(file, line, "%s: problem type \"%s\" does not name %s", label,
                     type ? type : "", code);
    if (field != NULL) {
        const char *got_field = api_json_str(got->json, "field");
        if (got_field == NULL || strcmp(got_field, field) != 0)
            harness_fail(file, line, "%s: problem field \"%s\", expected \"%s\": %s", label,
                         got_field != NULL ? got_field : "(none)", field, body);
    }
    if (got->request_id != NULL) {
        const char *rid = api_json_str(got->json, "request_id");
        if (rid == NULL || strcmp(rid, got->request_id) != 0)
            harness_fail(file, line, "%s: problem request_id \"%s\" != X-Request-ID \"%s\"", label,
                         rid ? rid : "(none)", got->request_id);
    }
}

void api_check_problem_at(const struct api_response *r, long status, const char *code,
                          const char *field, const char *what, const char *file, int line)
{
    if (r->status == 0)
        harness_fail(file, line, "%s: expected a %ld %s problem, got %s",
                     what != NULL ? what : code, status, code, api_describe(r));
    struct api_problem_answer got = {r->status, r->content_type, r->json, r->body, r->request_id};
    api_check_problem_answer_at(&got, status, code, field, what, file, line);
}

void api_check_ok_at(const struct api_response *r, long status, const char *file, int line)
{
    if (r->status != status)
        harness_fail(file, line, "expected %ld, got %s", status, api_describe(r));
    else if (!starts_with(r->content_type, "application/json"))
        harness_fail(file, line, "Content-Type \"%s\", expected application/json", r->content_type);
    if (!json_is_object(r->json))
        harness_fail(file, line, "answer is not a JSON object: %s", api_describe(r));
}

char *api_big_figure(const char *path, int bones, int salt, size_t *len)
{
    size_t cap = (size_t)bones * 1600 + 4096, used = 0;
    char *out = malloc(cap);
    char pad[1201];
    if (out == NULL)
        return NULL;
    memset(pad, 'a' + salt % 26, sizeof pad - 1);
    pad[sizeof pad - 1] = '\0';
    used += (size_t)snprintf(out + used, cap - used,
                             "{\"file_version\": \"0.6.0.0\", \"asset_info\": {\"id\": \"%s\", "
                             "\"type\": \"figure\"}, \"node_library\": [{\"id\": \"Big\", "
                             "\"name\": \"Big\", \"type\": \"figure\"}",
                             path);
    for (int i = 0; i < bones; i++) {
        char parent[32];
        if (i == 0)
            snprintf(parent, sizeof parent, "#Big");
        else
            snprintf(parent, sizeof parent, "#b%d", (i - 1) / 2);
        used += (size_t)snprintf(
            out + used, cap - used,
            ",\n{\"id\": \"b%d\", \"name\": \"b%d\", \"type\": \"bone\", \"parent\": \"%s\", "
            "\"center_point\": [{\"id\": \"x\", \"value\": %d.5}, {\"id\": \"y\", \"value\": "
            "%d}, {\"id\": \"z\", \"value\": 0}], \"rotation\": [{\"id\": \"x\", \"value\": 0, "
            "\"min\": -90, \"max\": 90, \"clamped\": true}], \"extra\": [{\"type\": \"big\", "
            "\"pad\": \"%s\"}]}",
            i, i, parent, i % 100, salt, pad);
    }
    used += (size_t)snprintf(out + used, cap - used, "\n]}\n");
    *len = used;
    return out;
}
