/*
 * ops_test: black-box tests of what operators rely on, against a real
 * dsond: liveness and readiness (also while draining), /metrics read by a
 * strict parser of the Prometheus text format, request ids and log lines,
 * the bearer token of writes, ETags and If-None-Match, a graceful stop
 * during an ingest (complete or absent, never half-written), and
 * configuration errors (78 naming the option, 64 for usage).
 *
 * Like api_test, every test starts its own server on its own temporary
 * database; requests go through api_client (a slow body too).
 */
#include <curl/curl.h>
#include <errno.h>
#include <fcntl.h>
#include <jansson.h>
#include <math.h>
#include <pthread.h>
#include <signal.h>
#include <stdatomic.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include "../unit/harness.h"
#include "api_client.h"
#include "sha256.h"

#define FIGURE_PATH "/data/dsond/Test/F.dsf"
#define FIGURE_URL  "/v1/files" FIGURE_PATH
#define BIG_PATH    "/data/dsond/Ops/Big.dsf"
#define BIG_URL     "/v1/files" BIG_PATH
/* The generated figure: a root and this many bones, ~1.4 KB each. */
#define BIG_BONES 2500

/* ---- small helpers ---- */

/* A temporary directory of the test's own (token files, config runs). */
static bool make_temp_dir(char *dir, size_t size)
{
    const char *tmp = getenv("TMPDIR");
    snprintf(dir, size, "%s/dsond-ops-XXXXXX", tmp != NULL && tmp[0] != '\0' ? tmp : "/tmp");
    if (mkdtemp(dir) == NULL) {
        harness_fail(__FILE__, __LINE__, "mkdtemp: %s", strerror(errno));
        return false;
    }
    return true;
}

static void write_file(const char *path, const char *text)
{
    FILE *f = fopen(path, "wb");
    if (f == NULL) {
        harness_fail(__FILE__, __LINE__, "cannot write %s: %s", path, strerror(errno));
        return;
    }
    fputs(text, f);
    fclose(f);
}

static void remove_dir(const char *dir)
{
    char command[600];
    if (getenv("DSOND_API_KEEP") != NULL || dir[0] == '\0')
        return;
    snprintf(command, sizeof command, "rm -rf '%s'", dir);
    if (system(command) != 0)
        fprintf(stderr, "    (could not remove %s)\n", dir);
}

/*
 * Sends SIGTERM (or `signal_number`) and waits at most `seconds` for the
 * exit, as api_server_stop does, but leaves the server stopped so that the
 * test decides what to check. Returns the exit status (128 + signal when
 * killed), or -1 after a failure when it did not exit in time.
 */
static int stop_with(struct api_server *server, int signal_number, double seconds)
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

/* ---- the log ---- */

/*
 * The log lines (JSON objects) of the current run that have msg == `msg`
 * and, when `request_id` is not NULL, that request id; new array. The log
 * is read a few times for up to 2 s when nothing matches yet, because the
 * server writes a request's line after the answer has left.
 */
static json_t *log_lines(const struct api_server *s, const char *msg, const char *request_id)
{
    json_t *found = json_array();
    double deadline = api_now_seconds() + 2.0;
    do {
        json_array_clear(found);
        char *data = harness_read_file(s->out_log, NULL);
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

/* Whether every line of the stdout log is a JSON object with ts, level, msg. */
static void check_log_is_json(const struct api_server *s)
{
    char *data = harness_read_file(s->out_log, NULL);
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

/* ---- a strict reader of the Prometheus text format (0.0.4) ---- */

#define PROM_MAX_FAMILIES 64
#define PROM_MAX_SAMPLES  2048
#define PROM_NAME_MAX     128
#define PROM_LABELS_MAX   512

struct prom_family {
    char name[PROM_NAME_MAX];
    char type[16];
    bool has_help, has_type, has_samples, closed;
};

struct prom_sample {
    char name[PROM_NAME_MAX];
    char labels[PROM_LABELS_MAX]; /* unescaped, as name="value",... in written order */
    char le[32];                  /* histogram buckets: the le label, else "" */
    char rest[PROM_LABELS_MAX];   /* the labels without le */
    double value;
    int family;
};

struct prom {
    struct prom_family families[PROM_MAX_FAMILIES];
    int family_count;
    struct prom_sample samples[PROM_MAX_SAMPLES];
    int sample_count;
    int problems;
    char report[4096];
};

static void prom_problem(struct prom *p, int line, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

static void prom_problem(struct prom *p, int line, const char *fmt, ...)
{
    size_t used = strlen(p->report);
    p->problems++;
    if (used + 200 >= sizeof p->report)
        return;
    used += (size_t)snprintf(p->report + used, sizeof p->report - used, "line %d: ", line);
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(p->report + used, sizeof p->report - used, fmt, ap);
    va_end(ap);
    strncat(p->report, "\n", sizeof p->report - strlen(p->report) - 1);
}

static bool prom_name_ok(const char *name, bool label)
{
    if (name[0] == '\0')
        return false;
    for (const char *c = name; *c != '\0'; c++) {
        bool letter = (*c >= 'a' && *c <= 'z') || (*c >= 'A' && *c <= 'Z') || *c == '_' ||
                      (!label && *c == ':');
        bool digit = *c >= '0' && *c <= '9';
        if (!letter && !(digit && c != name))
            return false;
    }
    return true;
}

static int prom_find_family(const struct prom *p, const char *name)
{
    for (int i = 0; i < p->family_count; i++)
        if (strcmp(p->families[i].name, name) == 0)
            return i;
    return -1;
}

static bool ends_with(const char *text, const char *suffix)
{
    size_t a = strlen(text), b = strlen(suffix);
    return a >= b && strcmp(text + a - b, suffix) == 0;
}

/* The family a sample name belongs to (histograms: _bucket, _sum, _count). */
static int prom_family_of(const struct prom *p, const char *name)
{
    int f = prom_find_family(p, name);
    if (f >= 0)
        return f;
    static const char *const suffixes[] = {"_bucket", "_sum", "_count"};
    for (int i = 0; i < 3; i++) {
        if (!ends_with(name, suffixes[i]))
            continue;
        char base[PROM_NAME_MAX];
        snprintf(base, sizeof base, "%.*s", (int)(strlen(name) - strlen(suffixes[i])), name);
        f = prom_find_family(p, base);
        if (f >= 0 && strcmp(p->families[f].type, "histogram") == 0)
            return f;
    }
    return -1;
}

static bool prom_value(const char *text, double *out)
{
    if (strcmp(text, "+Inf") == 0) {
        *out = INFINITY;
        return true;
    }
    if (strcmp(text, "-Inf") == 0) {
        *out = -INFINITY;
        return true;
    }
    if (strcmp(text, "NaN") == 0) {
        *out = NAN;
        return true;
    }
    char *end = NULL;
    errno = 0;
    *out = strtod(text, &end);
    return end != text && *end == '\0' && errno == 0 && isfinite(*out);
}

/* Parses the {...} of a sample at *at; fills labels, le, rest. */
static bool prom_labels(struct prom *p, int line, const char **at, struct prom_sample *s)
{
    const char *c = *at + 1; /* past '{' */
    char names[16][PROM_NAME_MAX];
    int count = 0;
    size_t used = 0, rest_used = 0;
    while (*c != '}') {
        char name[PROM_NAME_MAX], value[256];
        size_t n = 0, v = 0;
        while (*c != '\0' && *c != '=' && n + 1 < sizeof name)
            name[n++] = *c++;
        name[n] = '\0';
        if (*c != '=' || !prom_name_ok(name, true)) {
            prom_problem(p, line, "bad label name \"%s\"", name);
            return false;
        }
        c++;
        if (*c != '"') {
            prom_problem(p, line, "label %s: value is not quoted", name);
            return false;
        }
        c++;
        while (*c != '"') {
            if (*c == '\0' || *c == '\n') {
                prom_problem(p, line, "label %s: unterminated value", name);
                return false;
            }
            char ch = *c++;
            if (ch == '\\') {
                if (*c == '\\' || *c == '"')
                    ch = *c++;
                else if (*c == 'n') {
                    ch = '\n';
                    c++;
                } else {
                    prom_problem(p, line, "label %s: bad escape \\%c", name, *c);
                    return false;
                }
            }
            if (v + 1 < sizeof value)
                value[v++] = ch;
        }
        value[v] = '\0';
        c++; /* closing quote */
        for (int i = 0; i < count; i++)
            if (strcmp(names[i], name) == 0) {
                prom_problem(p, line, "label %s given twice", name);
                return false;
            }
        if (count < 16)
            snprintf(names[count++], PROM_NAME_MAX, "%s", name);
        used += (size_t)snprintf(s->labels + used, sizeof s->labels - used, "%s%s=\"%s\"",
                                 used > 0 ? "," : "", name, value);
        if (strcmp(name, "le") == 0)
            snprintf(s->le, sizeof s->le, "%s", value);
        else
            rest_used += (size_t)snprintf(s->rest + rest_used, sizeof s->rest - rest_used,
                                          "%s%s=\"%s\"", rest_used > 0 ? "," : "", name, value);
        if (used >= sizeof s->labels || rest_used >= sizeof s->rest) {
            prom_problem(p, line, "labels too long for the checker");
            return false;
        }
        if (*c == ',') {
            c++;
            if (*c == '}') {
                prom_problem(p, line, "trailing comma in labels");
                return false;
            }
        } else if (*c != '}') {
            prom_problem(p, line, "expected , or } after label %s", name);
            return false;
        }
    }
    *at = c + 1;
    return true;
}

static void prom_sample_line(struct prom *p, int line, const char *text)
{
    struct prom_sample s;
    memset(&s, 0, sizeof s);
    const char *c = text;
    size_t n = 0;
    while (*c != '\0' && *c != '{' && *c != ' ' && n + 1 < sizeof s.name)
        s.name[n++] = *c++;
    s.name[n] = '\0';
    if (!prom_name_ok(s.name, false)) {
        prom_problem(p, line, "bad metric name \"%s\"", s.name);
        return;
    }
    if (*c == '{' && !prom_labels(p, line, &c, &s))
        return;
    if (*c != ' ') {
        prom_problem(p, line, "expected one space before the value");
        return;
    }
    c++;
    char value[64];
    n = 0;
    while (*c != '\0' && *c != ' ' && n + 1 < sizeof value)
        value[n++] = *c++;
    value[n] = '\0';
    if (!prom_value(value, &s.value)) {
        prom_problem(p, line, "bad value \"%s\"", value);
        return;
    }
    if (*c == ' ') { /* an optional integer timestamp */
        c++;
        char *end = NULL;
        strtoll(c, &end, 10);
        if (end == c || *end != '\0') {
            prom_problem(p, line, "bad timestamp \"%s\"", c);
            return;
        }
    }
    s.family = prom_family_of(p, s.name);
    if (s.family < 0) {
        prom_problem(p, line, "sample %s has no # HELP and # TYPE before it", s.name);
        return;
    }
    struct prom_family *f = &p->families[s.family];
    if (!f->has_help || !f->has_type)
        prom_problem(p, line, "family %s lacks # %s before its samples", f->name,
                     f->has_help ? "TYPE" : "HELP");
    if (f->closed)
        prom_problem(p, line, "family %s is not contiguous", f->name);
    for (int i = 0; i < p->family_count; i++)
        if (i != s.family && p->families[i].has_samples)
            p->families[i].closed = true;
    f->has_samples = true;
    if (strcmp(f->type, "counter") == 0) {
        if (strcmp(s.name, f->name) != 0)
            prom_problem(p, line, "counter sample %s is not named as its family", s.name);
        if (!(s.value >= 0))
            prom_problem(p, line, "counter %s is negative or NaN", s.name);
    } else if (strcmp(f->type, "gauge") == 0) {
        if (strcmp(s.name, f->name) != 0)
            prom_problem(p, line, "gauge sample %s is not named as its family", s.name);
    } else if (strcmp(f->type, "histogram") == 0) {
        bool bucket = ends_with(s.name, "_bucket") && strcmp(s.name, f->name) != 0;
        if (bucket && s.le[0] == '\0')
            prom_problem(p, line, "bucket without le");
        if (!bucket && s.le[0] != '\0')
            prom_problem(p, line, "le on %s", s.name);
        if (strcmp(s.name, f->name) == 0)
            prom_problem(p, line, "histogram sample named as the family itself");
    }
    for (int i = 0; i < p->sample_count; i++)
        if (strcmp(p->samples[i].name, s.name) == 0 && strcmp(p->samples[i].labels, s.labels) == 0)
            prom_problem(p, line, "sample %s{%s} given twice", s.name, s.labels);
    if (p->sample_count < PROM_MAX_SAMPLES)
        p->samples[p->sample_count++] = s;
    else
        prom_problem(p, line, "more samples than the checker holds");
}

static void prom_comment_line(struct prom *p, int line, const char *text)
{
    bool help = strncmp(text, "# HELP ", 7) == 0, type = strncmp(text, "# TYPE ", 7) == 0;
    if (!help && !type) {
        prom_problem(p, line, "a comment that is neither # HELP nor # TYPE: %.80s", text);
        return;
    }
    const char *c = text + 7;
    char name[PROM_NAME_MAX];
    size_t n = 0;
    while (*c != '\0' && *c != ' ' && n + 1 < sizeof name)
        name[n++] = *c++;
    name[n] = '\0';
    if (!prom_name_ok(name, false)) {
        prom_problem(p, line, "bad family name \"%s\"", name);
        return;
    }
    if (*c != ' ' || c[1] == '\0') {
        prom_problem(p, line, "# %s %s has no text", help ? "HELP" : "TYPE", name);
        return;
    }
    c++;
    int f = prom_find_family(p, name);
    if (f < 0) {
        if (p->family_count == PROM_MAX_FAMILIES) {
            prom_problem(p, line, "more families than the checker holds");
            return;
        }
        f = p->family_count++;
        snprintf(p->families[f].name, sizeof p->families[f].name, "%s", name);
    }
    struct prom_family *family = &p->families[f];
    if (family->has_samples)
        prom_problem(p, line, "# %s of %s after its samples", help ? "HELP" : "TYPE", name);
    if (help) {
        if (family->has_help)
            prom_problem(p, line, "second # HELP for %s", name);
        family->has_help = true;
        for (const char *e = c; *e != '\0'; e++)
            if (*e == '\\' && e[1] != '\\' && e[1] != 'n')
                prom_problem(p, line, "bad escape in HELP of %s", name);
            else if (*e == '\\')
                e++;
        return;
    }
    if (family->has_type)
        prom_problem(p, line, "second # TYPE for %s", name);
    family->has_type = true;
    if (strcmp(c, "counter") != 0 && strcmp(c, "gauge") != 0 && strcmp(c, "histogram") != 0) {
        prom_problem(p, line, "type \"%s\" of %s is not counter, gauge or histogram", c, name);
        return;
    }
    snprintf(family->type, sizeof family->type, "%s", c);
    if (strcmp(c, "counter") == 0 && !ends_with(name, "_total"))
        prom_problem(p, line, "counter %s does not end in _total", name);
}

/* Buckets ascending by le, cumulative, ending in +Inf == _count, with _sum. */
static void prom_check_histograms(struct prom *p)
{
    for (int f = 0; f < p->family_count; f++) {
        if (strcmp(p->families[f].type, "histogram") != 0)
            continue;
        const char *base = p->families[f].name;
        char bucket_name[PROM_NAME_MAX + 8], sum_name[PROM_NAME_MAX + 8],
            count_name[PROM_NAME_MAX + 8];
        snprintf(bucket_name, sizeof bucket_name, "%s_bucket", base);
        snprintf(sum_name, sizeof sum_name, "%s_sum", base);
        snprintf(count_name, sizeof count_name, "%s_count", base);
        for (int i = 0; i < p->sample_count; i++) {
            const struct prom_sample *first = &p->samples[i];
            if (first->family != f)
                continue;
            /* Handle each label set once, at its first sample. */
            bool seen = false;
            for (int j = 0; j < i && !seen; j++)
                seen = p->samples[j].family == f && strcmp(p->samples[j].rest, first->rest) == 0;
            if (seen)
                continue;
            double last_le = -INFINITY, last_count = 0, inf_count = NAN, count = NAN;
            bool has_sum = false, has_buckets = false;
            for (int j = i; j < p->sample_count; j++) {
                const struct prom_sample *s = &p->samples[j];
                if (s->family != f || strcmp(s->rest, first->rest) != 0)
                    continue;
                if (strcmp(s->name, bucket_name) == 0) {
                    double le;
                    has_buckets = true;
                    if (!prom_value(s->le, &le) || isnan(le)) {
                        prom_problem(p, 0, "%s{%s}: bad le \"%s\"", base, s->rest, s->le);
                        continue;
                    }
                    if (!isnan(inf_count))
                        prom_problem(p, 0, "%s{%s}: a bucket after le=\"+Inf\"", base, s->rest);
                    if (!(le > last_le))
                        prom_problem(p, 0, "%s{%s}: le %s not ascending", base, s->rest, s->le);
                    if (s->value < last_count)
                        prom_problem(p, 0, "%s{%s}: bucket le=%s is not cumulative", base, s->rest,
                                     s->le);
                    last_le = le;
                    last_count = s->value;
                    if (isinf(le) && strcmp(s->le, "+Inf") == 0)
                        inf_count = s->value;
                } else if (strcmp(s->name, sum_name) == 0) {
                    has_sum = true;
                } else if (strcmp(s->name, count_name) == 0) {
                    count = s->value;
                }
            }
            if (!has_buckets || isnan(inf_count))
                prom_problem(p, 0, "%s{%s}: buckets do not end with le=\"+Inf\"", base,
                             first->rest);
            if (!has_sum)
                prom_problem(p, 0, "%s{%s}: no _sum", base, first->rest);
            if (isnan(count))
                prom_problem(p, 0, "%s{%s}: no _count", base, first->rest);
            else if (!isnan(inf_count) && inf_count != count)
                prom_problem(p, 0, "%s{%s}: +Inf bucket %g != _count %g", base, first->rest,
                             inf_count, count);
        }
    }
}

/* Parses `text` into *p (zeroed first); p->problems counts what is wrong. */
static void prom_parse(struct prom *p, const char *text)
{
    memset(p, 0, sizeof *p);
    size_t len = strlen(text);
    if (len == 0) {
        prom_problem(p, 0, "empty exposition");
        return;
    }
    if (text[len - 1] != '\n')
        prom_problem(p, 0, "the last line does not end in a newline");
    char *copy = strdup(text);
    int line = 0;
    char *save = copy;
    for (char *start = copy; start != NULL && *start != '\0';) {
        char *end = strchr(start, '\n');
        if (end != NULL)
            *end = '\0';
        line++;
        if (start[0] == '\0')
            prom_problem(p, line, "empty line");
        else if (start[0] == '#')
            prom_comment_line(p, line, start);
        else
            prom_sample_line(p, line, start);
        start = end != NULL ? end + 1 : NULL;
    }
    free(save);
    for (int f = 0; f < p->family_count; f++)
        if (!p->families[f].has_help || !p->families[f].has_type)
            prom_problem(p, 0, "family %s lacks # %s", p->families[f].name,
                         p->families[f].has_help ? "TYPE" : "HELP");
    prom_check_histograms(p);
}

/* The value of sample name{labels} (labels as written, unescaped), or NAN. */
static double prom_get(const struct prom *p, const char *name, const char *labels)
{
    for (int i = 0; i < p->sample_count; i++)
        if (strcmp(p->samples[i].name, name) == 0 && strcmp(p->samples[i].labels, labels) == 0)
            return p->samples[i].value;
    return NAN;
}

/* Absent samples count as 0 (a series appears when first counted). */
static double prom_get0(const struct prom *p, const char *name, const char *labels)
{
    double v = prom_get(p, name, labels);
    return isnan(v) ? 0 : v;
}

/* Scrapes /metrics into *p (new; free), checking the answer and the format. */
static struct prom *scrape_at(const struct api_server *s, const char *file, int line)
{
    struct api_response r;
    char type[128];
    struct prom *p = calloc(1, sizeof *p);
    api_get(s, "/metrics", &r);
    if (r.status != 200)
        harness_fail(file, line, "GET /metrics: %s", api_describe(&r));
    api_response_header(&r, "Content-Type", type, sizeof type);
    if (strcmp(type, "text/plain; version=0.0.4; charset=utf-8") != 0)
        harness_fail(file, line, "GET /metrics Content-Type \"%s\"", type);
    if (p != NULL) {
        prom_parse(p, r.body);
        if (p->problems != 0)
            harness_fail(file, line, "/metrics breaks the text format:\n%s\n--- text:\n%.3000s",
                         p->report, r.body);
    }
    api_response_free(&r);
    return p;
}
#define SCRAPE(s) scrape_at((s), __FILE__, __LINE__)

#define REQUESTS "dsond_http_requests_total"

/* ---- a big generated figure ---- */

/* A figure of BIG_BONES bones in a binary tree, each with ~1.4 KB of
 * extra data: several MB that take the server a while to ingest. `salt`
 * changes the bytes. New text (free). */
static char *big_figure(int salt, size_t *len)
{
    size_t cap = (size_t)BIG_BONES * 1600 + 4096, used = 0;
    char *out = malloc(cap);
    char pad[1201];
    memset(pad, 'a' + salt % 26, sizeof pad - 1);
    pad[sizeof pad - 1] = '\0';
    used += (size_t)snprintf(out + used, cap - used,
                             "{\"file_version\": \"0.6.0.0\", \"asset_info\": {\"id\": \"%s\", "
                             "\"type\": \"figure\"}, \"node_library\": [{\"id\": \"Big\", "
                             "\"name\": \"Big\", \"type\": \"figure\"}",
                             BIG_PATH);
    for (int i = 0; i < BIG_BONES; i++) {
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
            "\"min\": -90, \"max\": 90, \"clamped\": true}], \"extra\": [{\"type\": \"ops\", "
            "\"pad\": \"%s\"}]}",
            i, i, parent, i % 100, salt, pad);
    }
    used += (size_t)snprintf(out + used, cap - used, "\n]}\n");
    *len = used;
    return out;
}

/* Whether the big file is in the cache whole: its bytes' hash, every node
 * in the node list. Returns 1 complete, 0 absent; records a failure and
 * returns -1 for anything else. */
static int big_file_state(const struct api_server *s, const char *data, size_t len)
{
    struct api_response r;
    char sha[65];
    sha256_hex(data, len, sha);
    api_get(s, BIG_URL, &r);
    if (r.status == 404) {
        api_response_free(&r);
        return 0;
    }
    int state = 1;
    CHECK_MSG(r.status == 200, "GET the big file: %s", api_describe(&r));
    if (r.status != 200)
        state = -1;
    CHECK_STR(api_json_str(r.json, "sha256"), sha);
    CHECK_INT(api_json_num(r.json, "nodes"), BIG_BONES + 1);
    api_response_free(&r);
    /* The node rows themselves, page by page. */
    long listed = 0;
    char url[512], cursor[64] = "";
    for (int page = 0; page < 20; page++) {
        snprintf(url, sizeof url, "%s/nodes?limit=1000%s%s", BIG_URL, cursor[0] ? "&cursor=" : "",
                 cursor);
        api_get(s, url, &r);
        if (r.status != 200) {
            harness_fail(__FILE__, __LINE__, "GET %s: %s", url, api_describe(&r));
            api_response_free(&r);
            return -1;
        }
        listed += (long)json_array_size(json_object_get(r.json, "nodes"));
        const char *next = api_json_str(r.json, "next");
        snprintf(cursor, sizeof cursor, "%s", next != NULL ? next : "");
        api_response_free(&r);
        if (next == NULL)
            break;
    }
    CHECK_MSG(listed == BIG_BONES + 1, "the big file lists %ld nodes, not %d", listed,
              BIG_BONES + 1);
    return listed == BIG_BONES + 1 ? state : -1;
}

struct upload_thread {
    pthread_t thread;
    const struct api_server *server;
    struct api_slow_body body;
    struct api_response response;
    _Atomic bool done;
};

static void *upload_main(void *argument)
{
    struct upload_thread *u = argument;
    api_request_slow(u->server, "PUT", BIG_URL, &u->body, NULL, &u->response);
    atomic_store(&u->done, true);
    return NULL;
}

/* Waits at most `seconds` until the upload has sent `bytes` (or ended). */
static bool wait_sent(struct upload_thread *u, size_t bytes, double seconds)
{
    double deadline = api_now_seconds() + seconds;
    while (atomic_load(&u->body.sent) < bytes && !atomic_load(&u->done) &&
           api_now_seconds() < deadline)
        api_sleep_ms(2);
    return atomic_load(&u->body.sent) >= bytes;
}

/* ---- tests: health and readiness ---- */

TEST(health_and_readiness)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    struct api_response r;
    api_get(&s, "/healthz", &r);
    CHECK_STATUS(r, 200);
    CHECK_STR(api_json_str(r.json, "status"), "ok");
    api_response_free(&r);
    api_get(&s, "/readyz", &r);
    CHECK_STATUS(r, 200);
    CHECK_STR(api_json_str(r.json, "status"), "ready");
    CHECK(api_json_num(r.json, "schema") >= 1);
    api_response_free(&r);
    api_get(&s, "/", &r);
    bool listed = false;
    json_t *route;
    size_t i;
    json_array_foreach(json_object_get(r.json, "routes"), i, route) listed =
        listed || strcmp(json_string_value(route), "GET /metrics") == 0;
    CHECK_MSG(listed, "GET / does not list GET /metrics: %s", r.body);
    api_response_free(&r);
    api_server_cleanup(&s);
}

TEST(healthcheck_command_probes_healthz)
{
    struct api_server s;
    char command[700];
    if (!api_start(&s, NULL))
        return;
    /* What the container HEALTHCHECK runs: 0 while the server answers. */
    snprintf(command, sizeof command, "'%s' healthcheck --listen 127.0.0.1:%d 2>/dev/null",
             api_dsond_bin(), s.port);
    CHECK_INT(system(command), 0);
    snprintf(command, sizeof command,
             "DSOND_LISTEN=0.0.0.0:%d DSOND_TOKEN_FILE=/nonexistent '%s' healthcheck 2>/dev/null",
             s.port, api_dsond_bin());
    CHECK_INT(system(command), 0);
    api_server_stop(&s);
    /* Nothing listening: exit 1. */
    snprintf(command, sizeof command, "'%s' healthcheck --listen 127.0.0.1:%d 2>/dev/null",
             api_dsond_bin(), s.port);
    int status = system(command);
    CHECK(WIFEXITED(status) && WEXITSTATUS(status) == 1);
    api_server_cleanup(&s);
}

TEST(readiness_is_503_draining_after_sigterm)
{
    struct api_server s;
    static const char *const args[] = {"--drain-delay", "2", NULL};
    if (!api_start(&s, args))
        return;
    struct api_response r;
    api_get(&s, "/readyz", &r);
    CHECK_STATUS(r, 200);
    api_response_free(&r);
    double signalled = api_now_seconds();
    kill(s.pid, SIGTERM);
    /* The delay keeps the listener open: the 503 can be seen. */
    bool seen = false;
    while (!seen && api_now_seconds() < signalled + 1.5) {
        api_get(&s, "/readyz", &r);
        if (r.status == 503) {
            seen = true;
            CHECK_PROBLEM(r, 503, "draining");
            char connection[64];
            CHECK(api_response_header(&r, "Connection", connection, sizeof connection));
            CHECK_STR(connection, "close");
        } else {
            CHECK_STATUS(r, 200);
        }
        api_response_free(&r);
        if (!seen)
            api_sleep_ms(10);
    }
    CHECK_MSG(seen, "/readyz never answered 503 after SIGTERM");
    api_get(&s, "/healthz", &r);
    CHECK_STATUS(r, 200); /* alive all the same */
    api_response_free(&r);
    struct prom *p = SCRAPE(&s);
    if (p != NULL)
        CHECK_INT(prom_get(p, "dsond_draining", ""), 1);
    free(p);
    CHECK_INT(stop_with(&s, 0, 10.0), 0); /* signal 0: just wait */
    CHECK_MSG(api_now_seconds() - signalled >= 1.9, "exited %.2f s after SIGTERM, before the delay",
              api_now_seconds() - signalled);
    /* The shutdown, in order, in the log. */
    static const char *const steps[] = {"shutting down", "draining", "drained", "cache closed",
                                        "stopped"};
    char *log = harness_read_file(s.out_log, NULL);
    const char *at = log;
    for (size_t k = 0; k < sizeof steps / sizeof steps[0] && at != NULL; k++) {
        char needle[64];
        snprintf(needle, sizeof needle, "\"msg\":\"%s\"", steps[k]);
        const char *found = strstr(at, needle);
        CHECK_MSG(found != NULL, "no %s log line after the previous step", steps[k]);
        at = found;
    }
    free(log);
    check_log_is_json(&s);
    api_server_cleanup(&s);
}

TEST(a_second_signal_ends_the_drain_wait)
{
    struct api_server s;
    static const char *const args[] = {"--drain-delay", "30", NULL};
    if (!api_start(&s, args))
        return;
    double t0 = api_now_seconds();
    kill(s.pid, SIGTERM);
    api_sleep_ms(200);
    CHECK_INT(stop_with(&s, SIGINT, 5.0), 0);
    CHECK_MSG(api_now_seconds() - t0 < 5.0, "took %.1f s", api_now_seconds() - t0);
    json_t *lines = log_lines(&s, "drained", NULL);
    CHECK_INT(json_integer_value(json_object_get(json_array_get(lines, 0), "second_signal")),
              SIGINT);
    json_decref(lines);
    api_server_cleanup(&s);
}

/* ---- tests: metrics ---- */

TEST(the_checker_rejects_broken_expositions)
{
    static const struct {
        const char *what, *text;
    } bad[] = {
        {"no newline at the end", "# HELP a_total x\n# TYPE a_total counter\na_total 1"},
        {"no TYPE", "# HELP a_total x\na_total 1\n"},
        {"no HELP", "# TYPE a gauge\na 1\n"},
        {"counter without _total", "# HELP a x\n# TYPE a counter\na 1\n"},
        {"bad name", "# HELP 1a x\n# TYPE 1a gauge\n1a 1\n"},
        {"bad escape", "# HELP a x\n# TYPE a gauge\na{l=\"\\t\"} 1\n"},
        {"unquoted label", "# HELP a x\n# TYPE a gauge\na{l=1} 1\n"},
        {"other comment", "# a comment\n# HELP a x\n# TYPE a gauge\na 1\n"},
        {"not cumulative",
         "# HELP h x\n# TYPE h histogram\nh_bucket{le=\"1\"} 2\nh_bucket{le=\"+Inf\"} 1\n"
         "h_sum 1\nh_count 1\n"},
        {"+Inf != count",
         "# HELP h x\n# TYPE h histogram\nh_bucket{le=\"1\"} 1\nh_bucket{le=\"+Inf\"} 2\n"
         "h_sum 1\nh_count 3\n"},
        {"no +Inf", "# HELP h x\n# TYPE h histogram\nh_bucket{le=\"1\"} 1\nh_sum 1\nh_count 1\n"},
        {"bad value", "# HELP a x\n# TYPE a gauge\na one\n"},
        {"split family",
         "# HELP a x\n# TYPE a gauge\n# HELP b x\n# TYPE b gauge\na 1\nb 1\na{x=\"y\"} 2\n"},
        {"empty line", "# HELP a x\n# TYPE a gauge\n\na 1\n"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        struct prom *p = calloc(1, sizeof *p);
        prom_parse(p, bad[i].text);
        CHECK_MSG(p->problems > 0, "the checker accepted: %s", bad[i].what);
        free(p);
    }
    struct prom *p = calloc(1, sizeof *p);
    prom_parse(p, "# HELP h x\n# TYPE h histogram\nh_bucket{r=\"a\\\"b\\\\c\\n\",le=\"0.5\"} 1\n"
                  "h_bucket{r=\"a\\\"b\\\\c\\n\",le=\"+Inf\"} 2\nh_sum{r=\"a\\\"b\\\\c\\n\"} 1.5\n"
                  "h_count{r=\"a\\\"b\\\\c\\n\"} 2\n# HELP c_total y\n# TYPE c_total counter\n"
                  "c_total 3\n");
    CHECK_MSG(p->problems == 0, "the checker refused a good text:\n%s", p->report);
    CHECK_INT(prom_get(p, "h_count", "r=\"a\"b\\c\n\""), 2);
    free(p);
}

TEST(metrics_are_well_formed_and_move)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    struct api_response r;
    struct prom *before = SCRAPE(&s);
    CHECK(before != NULL && before->family_count >= 15);
    size_t figure_len = 0, missing_len = 0;
    char *figure = api_fixture("api_figure.dsf", &figure_len);
    char *missing = api_fixture("api_child.dsf", &missing_len);
    for (int i = 0; i < 3; i++) {
        api_get(&s, "/healthz", &r);
        api_response_free(&r);
    }
    api_get(&s, "/no/such/route", &r);
    CHECK_STATUS(r, 404);
    api_response_free(&r);
    api_request(&s, "PUT", "/healthz", NULL, 0, NULL, &r);
    CHECK_STATUS(r, 405);
    api_response_free(&r);
    api_request(&s, "BREW", "/healthz", NULL, 0, NULL, &r);
    api_response_free(&r);
    api_request(&s, "PUT", FIGURE_URL, figure, figure_len, NULL, &r);
    CHECK_STATUS(r, 201);
    api_response_free(&r);
    api_request(&s, "PUT", "/v1/files/data/dsond/Test/Child.dsf", missing, missing_len, NULL, &r);
    CHECK_STATUS(r, 201);
    api_response_free(&r);
    api_request(&s, "PUT", "/v1/files/data/dsond/Test/Bad.dsf", "{not json", 9, NULL, &r);
    CHECK_STATUS(r, 400);
    api_response_free(&r);
    const char *no_id = "{\"file_version\": \"0.6.0.0\", \"asset_info\": {}, \"node_library\": []}";
    api_request(&s, "POST", "/v1/files", no_id, strlen(no_id), NULL, &r);
    CHECK_STATUS(r, 400); /* missing-asset-id */
    api_response_free(&r);
    struct api_response unresolved;
    api_get(&s, "/v1/unresolved", &unresolved);
    size_t unresolved_count = json_array_size(json_object_get(unresolved.json, "unresolved"));
    api_response_free(&unresolved);
    CHECK(unresolved_count >= 1);

    /* A request is counted when it ends, a moment after its answer left. */
    api_sleep_ms(50);
    struct prom *after = SCRAPE(&s);
    if (before == NULL || after == NULL)
        goto out;
#define DELTA(name, labels) (prom_get0(after, name, labels) - prom_get0(before, name, labels))
    CHECK_INT(DELTA(REQUESTS, "route=\"/healthz\",method=\"GET\",status=\"200\""), 3);
    CHECK_INT(DELTA(REQUESTS, "route=\"unmatched\",method=\"GET\",status=\"404\""), 1);
    CHECK_INT(DELTA(REQUESTS, "route=\"/healthz\",method=\"PUT\",status=\"405\""), 1);
    CHECK_INT(DELTA(REQUESTS, "route=\"/healthz\",method=\"other\",status=\"405\""), 1);
    CHECK_INT(DELTA(REQUESTS, "route=\"/v1/files/{path}\",method=\"PUT\",status=\"201\""), 2);
    CHECK_INT(DELTA(REQUESTS, "route=\"/v1/files/{path}\",method=\"PUT\",status=\"400\""), 1);
    CHECK_INT(DELTA(REQUESTS, "route=\"/v1/files\",method=\"POST\",status=\"400\""), 1);
    /* The first scrape is counted once it has ended, so the second sees it. */
    CHECK_INT(prom_get(after, REQUESTS, "route=\"/metrics\",method=\"GET\",status=\"200\""), 1);
    /* Durations are by route, whatever the method: 3 GET, a PUT and a BREW. */
    CHECK_INT(DELTA("dsond_http_request_duration_seconds_count", "route=\"/healthz\""), 5);
    CHECK_INT(prom_get(after, "dsond_http_request_duration_seconds_bucket",
                       "route=\"/healthz\",le=\"+Inf\""),
              prom_get(after, "dsond_http_request_duration_seconds_count", "route=\"/healthz\""));
    CHECK(prom_get(after, "dsond_http_request_duration_seconds_sum", "route=\"/healthz\"") > 0);
    CHECK(!isnan(prom_get(after, "dsond_http_request_duration_seconds_bucket",
                          "route=\"/healthz\",le=\"0.0005\"")));
    CHECK(!isnan(prom_get(after, "dsond_http_request_duration_seconds_bucket",
                          "route=\"/healthz\",le=\"10\"")));
    CHECK_INT(DELTA("dsond_ingest_files_total", ""), 2);
    CHECK_INT(DELTA("dsond_ingest_bytes_total", ""), figure_len + missing_len);
    CHECK_INT(DELTA("dsond_ingest_failures_total", ""), 2);
    CHECK(DELTA("dsond_http_request_body_bytes_total", "") >= (double)(figure_len + missing_len));
    CHECK(DELTA("dsond_http_response_body_bytes_total", "") > 0);
    CHECK_INT(prom_get(after, "dsond_cache_files", ""), 2);
    CHECK_INT(prom_get(after, "dsond_cache_nodes", ""), 5);
    CHECK_INT(prom_get(after, "dsond_cache_unresolved_references", ""), unresolved_count);
    CHECK_INT(prom_get(before, "dsond_cache_files", ""), 0);
    CHECK(prom_get(after, "dsond_http_open_connections", "") >= 1);
    CHECK(prom_get(after, "dsond_http_requests_in_flight", "") >= 1); /* the scrape */
    CHECK_INT(prom_get(after, "dsond_scan_running", ""), 0);
    CHECK_INT(prom_get(after, "dsond_draining", ""), 0);
    CHECK(prom_get(after, "dsond_start_time_seconds", "") > 1.5e9);
    /* build info: the version this test was built with, some commit */
    bool build_info = false;
    for (int i = 0; i < after->sample_count; i++) {
        const struct prom_sample *sample = &after->samples[i];
        if (strcmp(sample->name, "dsond_build_info") != 0)
            continue;
        char expected[64];
        snprintf(expected, sizeof expected, "version=\"%s\",commit=\"", DSOND_VERSION);
        build_info = strncmp(sample->labels, expected, strlen(expected)) == 0 &&
                     strlen(sample->labels) > strlen(expected) + 1 && sample->value == 1;
    }
    CHECK_MSG(build_info, "no dsond_build_info{version=\"%s\",commit=\"...\"} 1", DSOND_VERSION);
    /* every family this dsond documents */
    static const char *const families[] = {"dsond_build_info",
                                           "dsond_start_time_seconds",
                                           "dsond_draining",
                                           REQUESTS,
                                           "dsond_http_request_duration_seconds",
                                           "dsond_http_requests_in_flight",
                                           "dsond_http_open_connections",
                                           "dsond_http_request_body_bytes_total",
                                           "dsond_http_response_body_bytes_total",
                                           "dsond_ingest_files_total",
                                           "dsond_ingest_bytes_total",
                                           "dsond_ingest_failures_total",
                                           "dsond_scan_running",
                                           "dsond_scan_files_found",
                                           "dsond_scan_files_seen",
                                           "dsond_scan_files_ingested",
                                           "dsond_scan_files_failed",
                                           "dsond_cache_files",
                                           "dsond_cache_nodes",
                                           "dsond_cache_unresolved_references",
                                           "dsond_rig_cache_entries",
                                           "dsond_rig_cache_bytes",
                                           "dsond_rig_cache_hits_total",
                                           "dsond_rig_cache_builds_total",
                                           "dsond_rig_cache_invalidations_total",
                                           "dsond_rig_cache_evictions_total",
                                           "dsond_changes_latest_seq",
                                           "dsond_changes_waiters",
                                           "dsond_snapshots_in_progress"};
    for (size_t i = 0; i < sizeof families / sizeof families[0]; i++)
        CHECK_MSG(prom_find_family(after, families[i]) >= 0, "no family %s", families[i]);
    /* A delete changes the cache gauges at once. */
    api_request(&s, "DELETE", "/v1/files/data/dsond/Test/Child.dsf", NULL, 0, NULL, &r);
    CHECK_STATUS(r, 200);
    api_response_free(&r);
    free(after);
    after = SCRAPE(&s);
    if (after != NULL) {
        CHECK_INT(prom_get(after, "dsond_cache_files", ""), 1);
        CHECK_INT(prom_get(after, "dsond_cache_nodes", ""), 3);
        CHECK_INT(prom_get(after, "dsond_cache_unresolved_references", ""), 0);
    }
#undef DELTA
out:
    free(before);
    free(after);
    free(figure);
    free(missing);
    api_server_cleanup(&s);
}

/* One transform query that must answer 200: GET `path`, or POST `body` when given. */
static void transform_at(const struct api_server *s, const char *path, const char *body,
                         const char *file, int line)
{
    struct api_response r;
    if (body != NULL)
        api_request(s, "POST", "/v1/transforms", body, strlen(body), NULL, &r);
    else
        api_get(s, path, &r);
    if (r.status != 200)
        harness_fail(file, line, "transform query: %s", api_describe(&r));
    api_response_free(&r);
}
#define TRANSFORM(s, path, body) transform_at((s), (path), (body), __FILE__, __LINE__)

#define RIG_QUERY_FIGURE "/v1/transforms?figure=%2Fdata%2Fdsond%2FTest%2FF.dsf%23F"
#define RIG_QUERY_NODES  "{\"nodes\": [\"" FIGURE_PATH "#B\"], \"channels\": {\"A?rotation/z\": 9}}"

/* The rig cache's series, read from one scrape. */
struct rig_counts {
    double entries, bytes, hits, builds, invalidations, evictions;
};

static struct rig_counts rig_counts_at(const struct api_server *s, const char *file, int line)
{
    struct rig_counts c = {NAN, NAN, NAN, NAN, NAN, NAN};
    struct prom *p = scrape_at(s, file, line);
    if (p == NULL)
        return c;
    c.entries = prom_get(p, "dsond_rig_cache_entries", "");
    c.bytes = prom_get(p, "dsond_rig_cache_bytes", "");
    c.hits = prom_get(p, "dsond_rig_cache_hits_total", "");
    c.builds = prom_get(p, "dsond_rig_cache_builds_total", "");
    c.invalidations = prom_get(p, "dsond_rig_cache_invalidations_total", "");
    c.evictions = prom_get(p, "dsond_rig_cache_evictions_total", "");
    free(p);
    return c;
}
#define RIG_COUNTS(s) rig_counts_at((s), __FILE__, __LINE__)

TEST(rig_cache_is_in_metrics)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    size_t len = 0;
    char *figure = api_fixture("api_figure.dsf", &len);
    struct api_response r;
    api_request(&s, "PUT", FIGURE_URL, figure, len, NULL, &r);
    CHECK_STATUS(r, 201);
    api_response_free(&r);

    struct rig_counts c = RIG_COUNTS(&s);
    CHECK_INT(c.entries, 0);
    CHECK_INT(c.bytes, 0);
    CHECK_INT(c.hits, 0);
    CHECK_INT(c.builds, 0);
    CHECK_INT(c.invalidations, 0);
    CHECK_INT(c.evictions, 0);

    /* The first query builds the figure's rig, the second finds it. */
    TRANSFORM(&s, RIG_QUERY_FIGURE, NULL);
    c = RIG_COUNTS(&s);
    CHECK_INT(c.entries, 1);
    CHECK_INT(c.builds, 1);
    CHECK_INT(c.hits, 0);
    CHECK(c.bytes > 0);
    double figure_bytes = c.bytes;
    TRANSFORM(&s, RIG_QUERY_FIGURE, NULL);
    c = RIG_COUNTS(&s);
    CHECK_INT(c.builds, 1);
    CHECK_INT(c.hits, 1);
    CHECK_INT(c.bytes, figure_bytes);
    /* Another node set is another rig; its channel values are not part of the key. */
    TRANSFORM(&s, NULL, RIG_QUERY_NODES);
    TRANSFORM(&s, NULL,
              "{\"nodes\": [\"" FIGURE_PATH "#B\"], \"channels\": {\"A?rotation/z\": 30}}");
    c = RIG_COUNTS(&s);
    CHECK_INT(c.entries, 2);
    CHECK_INT(c.builds, 2);
    CHECK_INT(c.hits, 2);
    CHECK(c.bytes > figure_bytes);
    double both_bytes = c.bytes;
    CHECK_INT(c.invalidations, 0);
    CHECK_INT(c.evictions, 0);

    /* New bytes for the figure drop both rigs; the next query builds again. */
    char *changed = malloc(len + 2);
    memcpy(changed, figure, len);
    changed[len] = '\n';
    api_request(&s, "PUT", FIGURE_URL, changed, len + 1, NULL, &r);
    CHECK_STATUS(r, 200);
    api_response_free(&r);
    c = RIG_COUNTS(&s);
    CHECK_INT(c.entries, 0);
    CHECK_INT(c.bytes, 0);
    CHECK_INT(c.invalidations, 2);
    TRANSFORM(&s, RIG_QUERY_FIGURE, NULL);
    c = RIG_COUNTS(&s);
    CHECK_INT(c.entries, 1);
    CHECK_INT(c.builds, 3);
    CHECK_INT(c.hits, 2);
    CHECK_INT(c.evictions, 0);
    api_server_cleanup(&s);

    /* Room for one of the two rigs only: the second pushes the first out. */
    char limit[32];
    snprintf(limit, sizeof limit, "%.0f", both_bytes - 1);
    const char *small[] = {"--rig-cache-bytes", limit, NULL};
    if (api_start(&s, small)) {
        api_request(&s, "PUT", FIGURE_URL, figure, len, NULL, &r);
        CHECK_STATUS(r, 201);
        api_response_free(&r);
        TRANSFORM(&s, RIG_QUERY_FIGURE, NULL);
        TRANSFORM(&s, NULL, RIG_QUERY_NODES);
        c = RIG_COUNTS(&s);
        CHECK_INT(c.builds, 2);
        CHECK_INT(c.evictions, 1);
        CHECK_INT(c.entries, 1);
        CHECK(c.bytes > 0 && c.bytes <= both_bytes - 1);
        TRANSFORM(&s, NULL, RIG_QUERY_NODES);  /* the one kept */
        TRANSFORM(&s, RIG_QUERY_FIGURE, NULL); /* built again */
        c = RIG_COUNTS(&s);
        CHECK_INT(c.hits, 1);
        CHECK_INT(c.builds, 3);
        CHECK_INT(c.evictions, 2);
        CHECK_INT(c.invalidations, 0);
        api_server_cleanup(&s);
    }

    /* A budget below any rig keeps nothing: each query builds a rig and uses it once. */
    const char *none[] = {"--rig-cache-bytes", "1", NULL};
    if (api_start(&s, none)) {
        api_request(&s, "PUT", FIGURE_URL, figure, len, NULL, &r);
        CHECK_STATUS(r, 201);
        api_response_free(&r);
        TRANSFORM(&s, RIG_QUERY_FIGURE, NULL);
        TRANSFORM(&s, RIG_QUERY_FIGURE, NULL);
        c = RIG_COUNTS(&s);
        CHECK_INT(c.builds, 2);
        CHECK_INT(c.hits, 0);
        CHECK_INT(c.entries, 0);
        CHECK_INT(c.bytes, 0);
        CHECK_INT(c.evictions, 0);
        api_server_cleanup(&s);
    }
    free(changed);
    free(figure);
}

TEST(scan_progress_is_in_metrics)
{
    struct api_server s;
    const char *dir = getenv("DSOND_FIXTURES");
    char root[600];
    snprintf(root, sizeof root, "%s/library",
             dir != NULL && dir[0] != '\0' ? dir : "tests/fixtures");
    const char *const args[] = {"--content-root", root, NULL};
    if (!api_start(&s, args))
        return;
    struct api_response r;
    api_request(&s, "POST", "/v1/scan", "", 0, NULL, &r);
    CHECK_STATUS(r, 202);
    api_response_free(&r);
    json_t *status = NULL;
    for (double deadline = api_now_seconds() + 10; api_now_seconds() < deadline; api_sleep_ms(20)) {
        api_get(&s, "/v1/scan", &r);
        json_decref(status);
        status = json_incref(r.json);
        api_response_free(&r);
        if (!json_is_true(json_object_get(status, "running")))
            break;
    }
    CHECK_STR(api_json_str(status, "state"), "done");
    struct prom *p = SCRAPE(&s);
    if (p != NULL) {
        CHECK_INT(prom_get(p, "dsond_scan_running", ""), 0);
        CHECK_INT(prom_get(p, "dsond_scan_files_found", ""), api_json_num(status, "files_total"));
        CHECK_INT(prom_get(p, "dsond_scan_files_seen", ""), api_json_num(status, "files_seen"));
        CHECK_INT(prom_get(p, "dsond_scan_files_ingested", ""),
                  api_json_num(status, "files_ingested"));
        CHECK_INT(prom_get(p, "dsond_scan_files_failed", ""), api_json_num(status, "files_failed"));
        CHECK(prom_get(p, "dsond_scan_files_seen", "") >= 5);
        CHECK(prom_get(p, "dsond_cache_files", "") >= 1);
    }
    free(p);
    json_decref(status);
    json_t *lines = log_lines(&s, "scan finished", NULL);
    CHECK_INT(json_array_size(lines), 1);
    json_decref(lines);
    api_server_cleanup(&s);
}

/* ---- tests: request ids and log lines ---- */

TEST(request_ids_and_log_lines)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    struct api_response r;
    char rid[128];
    static const char *const mine[] = {"X-Request-ID: ops-42.a_B", NULL};
    api_request(&s, "GET", "/v1/files/data/none.dsf", NULL, 0, mine, &r);
    CHECK_PROBLEM(r, 404, "file-not-found");
    CHECK(api_response_header(&r, "X-Request-ID", rid, sizeof rid));
    CHECK_STR(rid, "ops-42.a_B");
    size_t problem_len = r.body_len;
    api_response_free(&r);
    static const char *const insane[] = {"X-Request-ID: no spaces please", NULL};
    api_request(&s, "GET", "/healthz", NULL, 0, insane, &r);
    CHECK(api_response_header(&r, "X-Request-ID", rid, sizeof rid));
    CHECK_MSG(strlen(rid) == 32 && strspn(rid, "0123456789abcdef") == 32,
              "insane id replaced by \"%s\"", rid);
    api_response_free(&r);

    /* The request's log line has everything an operator greps for. */
    json_t *lines = log_lines(&s, "request", "ops-42.a_B");
    CHECK_INT(json_array_size(lines), 1);
    json_t *line = json_array_get(lines, 0);
    const char *ts = api_json_str(line, "ts");
    CHECK_MSG(ts != NULL && strlen(ts) == 24 && ts[10] == 'T' && ts[23] == 'Z', "ts \"%s\"",
              ts ? ts : "");
    CHECK_STR(api_json_str(line, "level"), "info");
    CHECK_STR(api_json_str(line, "method"), "GET");
    CHECK_STR(api_json_str(line, "route"), "/v1/files/{path}");
    CHECK_STR(api_json_str(line, "path"), "/v1/files/data/none.dsf");
    CHECK_INT(api_json_num(line, "status"), 404);
    CHECK(api_json_num(line, "duration_ms") >= 0);
    CHECK_INT(api_json_num(line, "bytes_in"), 0);
    CHECK_INT(api_json_num(line, "bytes_out"), problem_len);
    json_decref(lines);

    /* An ingest logs what it stored, under the request's id. */
    size_t len = 0;
    char *figure = api_fixture("api_figure.dsf", &len);
    static const char *const ingest_id[] = {"X-Request-ID: ops-ingest", NULL};
    api_request(&s, "PUT", FIGURE_URL, figure, len, ingest_id, &r);
    CHECK_STATUS(r, 201);
    api_response_free(&r);
    lines = log_lines(&s, "file ingested", "ops-ingest");
    CHECK_INT(json_array_size(lines), 1);
    CHECK_STR(api_json_str(json_array_get(lines, 0), "path"), FIGURE_PATH);
    CHECK_INT(api_json_num(json_array_get(lines, 0), "nodes"), 3);
    CHECK_STR(api_json_str(json_array_get(lines, 0), "status"), "created");
    json_decref(lines);
    lines = log_lines(&s, "request", "ops-ingest");
    CHECK_INT(api_json_num(json_array_get(lines, 0), "bytes_in"), len);
    json_decref(lines);
    static const char *const bad_id[] = {"X-Request-ID: ops-bad", NULL};
    api_request(&s, "PUT", FIGURE_URL, "[1,", 3, bad_id, &r);
    CHECK_PROBLEM(r, 400, "invalid-json");
    api_response_free(&r);
    lines = log_lines(&s, "ingest failed", "ops-bad");
    CHECK_INT(json_array_size(lines), 1);
    CHECK_STR(api_json_str(json_array_get(lines, 0), "code"), "invalid-json");
    json_decref(lines);
    free(figure);

    /* Start-up: the configuration once, then listening. */
    lines = log_lines(&s, "configuration", NULL);
    CHECK_INT(json_array_size(lines), 1);
    json_t *config = json_object_get(json_array_get(lines, 0), "config");
    CHECK_INT(json_integer_value(json_object_get(config, "drain_seconds")), 10);
    CHECK_INT(json_integer_value(json_object_get(config, "drain_delay")), 0);
    CHECK(json_is_false(json_object_get(config, "writes_need_token")));
    json_decref(lines);
    lines = log_lines(&s, "listening", NULL);
    CHECK_INT(json_array_size(lines), 1);
    json_decref(lines);
    CHECK_INT(api_server_stop(&s), 0);
    lines = log_lines(&s, "stopped", NULL);
    CHECK_INT(json_array_size(lines), 1);
    json_decref(lines);
    check_log_is_json(&s);
    api_server_cleanup(&s);
}

/* ---- tests: the bearer token ---- */

TEST(writes_need_the_token_reads_do_not)
{
    char dir[256], token_file[320];
    if (!make_temp_dir(dir, sizeof dir))
        return;
    snprintf(token_file, sizeof token_file, "%s/token", dir);
    write_file(token_file, "s3cret-Token_value\n");
    struct api_server s;
    const char *const args[] = {"--token-file", token_file, NULL};
    if (!api_start(&s, args)) {
        remove_dir(dir);
        return;
    }
    struct api_response r;
    char value[256];
    size_t len = 0;
    char *figure = api_fixture("api_figure.dsf", &len);
    static const char *const none[] = {NULL};
    static const char *const wrong[] = {"Authorization: Bearer s3cret-Token_valuX", NULL};
    static const char *const shorter[] = {"Authorization: Bearer s3cret", NULL};
    static const char *const basic[] = {"Authorization: Basic czNjcmV0", NULL};
    static const char *const empty[] = {"Authorization: Bearer ", NULL};
    static const char *const right[] = {"Authorization: Bearer s3cret-Token_value", NULL};
    static const char *const lower[] = {"Authorization: bearer   s3cret-Token_value", NULL};

    api_request(&s, "PUT", FIGURE_URL, figure, len, none, &r);
    CHECK_PROBLEM(r, 401, "unauthorized");
    CHECK_MSG(api_response_header(&r, "WWW-Authenticate", value, sizeof value) &&
                  strncmp(value, "Bearer", 6) == 0,
              "WWW-Authenticate \"%s\"", value);
    api_response_free(&r);
    const char *const *unauthorized[] = {basic, empty};
    for (size_t i = 0; i < 2; i++) {
        api_request(&s, "PUT", FIGURE_URL, figure, len, unauthorized[i], &r);
        CHECK_PROBLEM(r, 401, "unauthorized");
        CHECK(api_response_header(&r, "WWW-Authenticate", value, sizeof value));
        api_response_free(&r);
    }
    const char *const *forbidden[] = {wrong, shorter};
    for (size_t i = 0; i < 2; i++) {
        api_request(&s, "PUT", FIGURE_URL, figure, len, forbidden[i], &r);
        CHECK_PROBLEM(r, 403, "forbidden");
        api_response_free(&r);
    }
    /* Nothing was written by the refused requests. */
    api_get(&s, FIGURE_URL, &r);
    CHECK_STATUS(r, 404);
    api_response_free(&r);
    api_request(&s, "POST", "/v1/files", figure, len, none, &r);
    CHECK_PROBLEM(r, 401, "unauthorized");
    api_response_free(&r);
    api_request(&s, "POST", "/v1/scan", "", 0, wrong, &r);
    CHECK_PROBLEM(r, 403, "forbidden");
    api_response_free(&r);

    api_request(&s, "PUT", FIGURE_URL, figure, len, right, &r);
    CHECK_STATUS(r, 201);
    api_response_free(&r);
    api_request(&s, "PUT", FIGURE_URL, figure, len, lower, &r);
    CHECK_STATUS(r, 200); /* the scheme is case-insensitive; same bytes: unchanged */
    api_response_free(&r);
    api_request(&s, "DELETE", FIGURE_URL, NULL, 0, none, &r);
    CHECK_PROBLEM(r, 401, "unauthorized");
    api_response_free(&r);

    /* Reads stay open, POST /v1/transforms included. */
    static const char *const reads[] = {"/healthz", "/readyz",        "/metrics", "/v1/files",
                                        FIGURE_URL, "/v1/unresolved", "/v1/scan", NULL};
    for (int i = 0; reads[i] != NULL; i++) {
        api_get(&s, reads[i], &r);
        CHECK_MSG(r.status == 200, "GET %s without a token: %s", reads[i], api_describe(&r));
        api_response_free(&r);
    }
    const char *query = "{\"figure\": \"" FIGURE_PATH "#F\"}";
    api_request(&s, "POST", "/v1/transforms", query, strlen(query), none, &r);
    CHECK_STATUS(r, 200);
    api_response_free(&r);
    api_request(&s, "DELETE", FIGURE_URL, NULL, 0, right, &r);
    CHECK_STATUS(r, 200);
    api_response_free(&r);

    /* The token is never logged. */
    CHECK_INT(api_server_stop(&s), 0);
    char *log = harness_read_file(s.out_log, NULL);
    CHECK_MSG(log != NULL && strstr(log, "s3cret") == NULL, "the token is in the log");
    CHECK(log != NULL && strstr(log, "\"writes_need_token\":true") != NULL);
    free(log);
    free(figure);
    api_server_cleanup(&s);
    remove_dir(dir);
}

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
    if (!make_temp_dir(dir, sizeof dir))
        return;
    snprintf(db, sizeof db, "%s/db.sqlite", dir);
    snprintf(empty_file, sizeof empty_file, "%s/empty-token", dir);
    snprintf(spaced_file, sizeof spaced_file, "%s/spaced-token", dir);
    snprintf(missing_file, sizeof missing_file, "%s/no-such-token", dir);
    write_file(empty_file, "\n");
    write_file(spaced_file, "two words\n");
    char no_root[340], no_db[340];
    snprintf(no_root, sizeof no_root, "%s/no-such-root", dir);
    /* A file where the bad --db wants a folder (an empty file is a good --db). */
    snprintf(no_db, sizeof no_db, "%s/db.sqlite/under-a-file.sqlite", dir);
    write_file(db, "");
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
    remove_dir(dir);
}

TEST(usage_errors_exit_64)
{
    char dir[256], db[320];
    if (!make_temp_dir(dir, sizeof dir))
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
    remove_dir(dir);
}

TEST(help_lists_every_option_with_its_variable)
{
    char dir[256];
    if (!make_temp_dir(dir, sizeof dir))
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
                                        NULL};
    for (int i = 0; flags[i] != NULL; i++) {
        CHECK_MSG(help != NULL && strstr(help, flags[i]) != NULL, "--help lacks %s", flags[i]);
        CHECK_MSG(help != NULL && strstr(help, option_envs[i]) != NULL, "--help lacks %s",
                  option_envs[i]);
    }
    free(help);
    remove_dir(dir);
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
    json_t *lines = log_lines(&s, "configuration", NULL);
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
    lines = log_lines(&s, "configuration", NULL);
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
    if (!make_temp_dir(dir, sizeof dir))
        return;
    snprintf(db, sizeof db, "%s/db.sqlite", dir);
    snprintf(token_file, sizeof token_file, "%s/token", dir);
    write_file(token_file, "tok\n");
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
    remove_dir(dir);
}

/* ---- tests: ETags ---- */

/* GET (or POST) and return the ETag, checking it is the body's quoted
 * SHA-256; a transform answer's is the SHA-256 of its inputs instead (the
 * build, the request, every input file's hash), so only its form is checked. */
static void etag_of_at(const struct api_server *s, const char *method, const char *path,
                       const char *body, char *etag, size_t size, const char *file, int line)
{
    struct api_response r;
    char hex[65], expected[70];
    api_request(s, method, path, body, body != NULL ? strlen(body) : 0, NULL, &r);
    if (r.status != 200)
        harness_fail(file, line, "%s %s: %s", method, path, api_describe(&r));
    if (!api_response_header(&r, "ETag", etag, size))
        harness_fail(file, line, "%s %s: no ETag", method, path);
    sha256_hex(r.body, r.body_len, hex);
    snprintf(expected, sizeof expected, "\"%s\"", hex);
    bool of_inputs = strncmp(path, "/v1/transforms", 14) == 0;
    if (of_inputs && (strlen(etag) != 66 || strspn(etag + 1, "0123456789abcdef") != 64))
        harness_fail(file, line, "%s %s: ETag %s is not a quoted SHA-256", method, path, etag);
    else if (!of_inputs && strcmp(etag, expected) != 0)
        harness_fail(file, line, "%s %s: ETag %s is not the body's SHA-256 %s", method, path, etag,
                     expected);
    api_response_free(&r);
}
#define ETAG_OF(s, method, path, body, etag)                                                       \
    etag_of_at((s), (method), (path), (body), (etag), sizeof(etag), __FILE__, __LINE__)

/* A conditional request: the status, and with 304 no body but the ETag. */
static long conditional_at(const struct api_server *s, const char *method, const char *path,
                           const char *body, const char *if_none_match, const char *etag,
                           const char *file, int line)
{
    struct api_response r;
    char header[400], got[128];
    snprintf(header, sizeof header, "If-None-Match: %s", if_none_match);
    const char *const headers[] = {header, NULL};
    api_request(s, method, path, body, body != NULL ? strlen(body) : 0, headers, &r);
    long status = r.status;
    if (status == 304) {
        if (r.body_len != 0)
            harness_fail(file, line, "304 with a body: %s", r.body);
        if (!api_response_header(&r, "ETag", got, sizeof got) || strcmp(got, etag) != 0)
            harness_fail(file, line, "304 ETag \"%s\", expected %s", got, etag);
        if (!api_response_header(&r, "X-Request-ID", got, sizeof got))
            harness_fail(file, line, "304 without X-Request-ID");
    }
    api_response_free(&r);
    return status;
}
#define CONDITIONAL(s, method, path, body, inm, etag)                                              \
    conditional_at((s), (method), (path), (body), (inm), (etag), __FILE__, __LINE__)

TEST(etags_and_if_none_match)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    size_t len = 0;
    char *figure = api_fixture("api_figure.dsf", &len);
    struct api_response r;
    api_request(&s, "PUT", FIGURE_URL, figure, len, NULL, &r);
    CHECK_STATUS(r, 201);
    api_response_free(&r);

    char file_etag[128], node_etag[128], get_etag[128], post_etag[128], list_etag[128];
    char *uri = api_escape(FIGURE_PATH "#A");
    char node_url[512], transform_url[512];
    snprintf(node_url, sizeof node_url, "/v1/nodes?uri=%s", uri);
    free(uri);
    char *figure_uri = api_escape(FIGURE_PATH "#F");
    snprintf(transform_url, sizeof transform_url, "/v1/transforms?figure=%s&A%%3Frotation%%2Fz=45",
             figure_uri);
    free(figure_uri);
    const char *query = "{\"figure\": \"" FIGURE_PATH "#F\", \"channels\": {\"A?rotation/z\": 45}}";
    ETAG_OF(&s, "GET", FIGURE_URL, NULL, file_etag);
    ETAG_OF(&s, "GET", node_url, NULL, node_etag);
    ETAG_OF(&s, "GET", transform_url, NULL, get_etag);
    ETAG_OF(&s, "POST", "/v1/transforms", query, post_etag);
    ETAG_OF(&s, "GET", FIGURE_URL "/nodes", NULL, list_etag);

    /* Matching: exact, weak, in a list, "*"; not matching: another tag. */
    char weak[140], list[300];
    snprintf(weak, sizeof weak, "W/%s", file_etag);
    snprintf(list, sizeof list, "\"0000\", W/\"1111\" ,%s", file_etag);
    CHECK_INT(CONDITIONAL(&s, "GET", FIGURE_URL, NULL, file_etag, file_etag), 304);
    CHECK_INT(CONDITIONAL(&s, "GET", FIGURE_URL, NULL, weak, file_etag), 304);
    CHECK_INT(CONDITIONAL(&s, "GET", FIGURE_URL, NULL, list, file_etag), 304);
    CHECK_INT(CONDITIONAL(&s, "GET", FIGURE_URL, NULL, "*", file_etag), 304);
    CHECK_INT(CONDITIONAL(&s, "GET", FIGURE_URL, NULL, "\"0000\", W/\"1111\"", file_etag), 200);
    CHECK_INT(CONDITIONAL(&s, "GET", FIGURE_URL, NULL, node_etag, file_etag), 200);
    CHECK_INT(CONDITIONAL(&s, "GET", node_url, NULL, node_etag, node_etag), 304);
    CHECK_INT(CONDITIONAL(&s, "GET", transform_url, NULL, get_etag, get_etag), 304);
    CHECK_INT(CONDITIONAL(&s, "POST", "/v1/transforms", query, post_etag, post_etag), 304);
    CHECK_INT(CONDITIONAL(&s, "HEAD", FIGURE_URL, NULL, file_etag, file_etag), 304);
    /* Errors and unlisted routes carry none, and "*" does not turn a 404 into 304. */
    CHECK_INT(CONDITIONAL(&s, "GET", "/v1/files/data/none.dsf", NULL, "*", ""), 404);
    api_get(&s, "/v1/files/data/none.dsf", &r);
    char tag[128];
    CHECK(!api_response_header(&r, "ETag", tag, sizeof tag));
    api_response_free(&r);
    api_get(&s, "/v1/files", &r);
    CHECK(!api_response_header(&r, "ETag", tag, sizeof tag));
    api_response_free(&r);

    /* The transform answer lists its input files; new bytes, new tags. */
    api_request(&s, "POST", "/v1/transforms", query, strlen(query), NULL, &r);
    json_t *files = json_object_get(r.json, "files");
    CHECK_MSG(json_array_size(files) == 1, "transform \"files\": %s", r.body);
    json_t *input = json_array_get(files, 0);
    char sha[65];
    sha256_hex(figure, len, sha);
    CHECK_STR(api_json_str(input, "sha256"), sha);
    CHECK_INT(api_json_num(input, "generation"), 1);
    api_response_free(&r);
    char *changed = malloc(len + 2);
    memcpy(changed, figure, len);
    changed[len] = '\n'; /* same document, other bytes */
    api_request(&s, "PUT", FIGURE_URL, changed, len + 1, NULL, &r);
    CHECK_STATUS(r, 200);
    CHECK_STR(api_json_str(r.json, "status"), "replaced");
    api_response_free(&r);
    char new_post[128], new_get[128], new_file[128];
    ETAG_OF(&s, "POST", "/v1/transforms", query, new_post);
    ETAG_OF(&s, "GET", transform_url, NULL, new_get);
    ETAG_OF(&s, "GET", FIGURE_URL, NULL, new_file);
    CHECK_MSG(strcmp(new_post, post_etag) != 0, "POST transform ETag unchanged after re-upload");
    CHECK_MSG(strcmp(new_get, get_etag) != 0, "GET transform ETag unchanged after re-upload");
    CHECK_MSG(strcmp(new_file, file_etag) != 0, "file ETag unchanged after re-upload");
    CHECK_INT(CONDITIONAL(&s, "POST", "/v1/transforms", query, post_etag, new_post), 200);
    CHECK_INT(CONDITIONAL(&s, "POST", "/v1/transforms", query, new_post, new_post), 304);
    free(changed);
    free(figure);
    api_server_cleanup(&s);
}

/* ---- tests: stopping during an ingest ---- */

TEST(sigterm_during_a_slow_upload_lets_it_finish)
{
    struct api_server s;
    static const char *const args[] = {"--drain-seconds", "30", NULL};
    if (!api_start(&s, args))
        return;
    struct upload_thread u;
    memset(&u, 0, sizeof u);
    u.server = &s;
    u.body.data = big_figure(1, &u.body.len);
    u.body.chunk = 256 * 1024;
    u.body.delay_ms = 40;
    pthread_create(&u.thread, NULL, upload_main, &u);
    CHECK(wait_sent(&u, 2 * u.body.chunk, 10));
    kill(s.pid, SIGTERM);
    pthread_join(u.thread, NULL);
    CHECK_MSG(u.response.status == 201, "the upload in flight at SIGTERM: %s",
              api_describe(&u.response));
    CHECK_INT(stop_with(&s, 0, 30.0), 0);
    json_t *lines = log_lines(&s, "drained", NULL);
    CHECK_INT(json_array_size(lines), 1);
    json_decref(lines);
    if (api_server_restart(&s) == 0)
        CHECK_INT(big_file_state(&s, u.body.data, u.body.len), 1);
    api_response_free(&u.response);
    free((void *)u.body.data);
    api_server_cleanup(&s);
}

TEST(sigterm_with_a_short_drain_leaves_no_half_file)
{
    struct api_server s;
    static const char *const args[] = {"--drain-seconds", "1", NULL};
    if (!api_start(&s, args))
        return;
    struct upload_thread u;
    memset(&u, 0, sizeof u);
    u.server = &s;
    u.body.data = big_figure(2, &u.body.len);
    u.body.chunk = 128 * 1024;
    u.body.delay_ms = 150; /* ~4 s for the body: longer than the drain */
    pthread_create(&u.thread, NULL, upload_main, &u);
    CHECK(wait_sent(&u, 2 * u.body.chunk, 10));
    kill(s.pid, SIGTERM);
    CHECK_INT(stop_with(&s, 0, 10.0), 0);
    pthread_join(u.thread, NULL);
    CHECK_MSG(u.response.status == 0, "an upload cut off by the stop got %s",
              api_describe(&u.response));
    json_t *lines = log_lines(&s, "drain cut short", NULL);
    CHECK_INT(json_array_size(lines), 1);
    CHECK_INT(api_json_num(json_array_get(lines, 0), "in_flight"), 1);
    json_decref(lines);
    if (api_server_restart(&s) == 0)
        CHECK_INT(big_file_state(&s, u.body.data, u.body.len), 0);
    api_response_free(&u.response);
    free((void *)u.body.data);
    api_server_cleanup(&s);
}

TEST(sigterm_while_the_ingest_runs_is_all_or_nothing)
{
    struct api_server s;
    /* No drain at all: the stop cuts in while the handler works. */
    static const char *const args[] = {"--drain-seconds", "0", NULL};
    if (!api_start(&s, args))
        return;
    struct upload_thread u;
    memset(&u, 0, sizeof u);
    u.server = &s;
    u.body.data = big_figure(3, &u.body.len);
    u.body.chunk = 1024 * 1024;
    u.body.delay_ms = 0;
    pthread_create(&u.thread, NULL, upload_main, &u);
    CHECK(wait_sent(&u, u.body.len, 10));
    api_sleep_ms(30);
    kill(s.pid, SIGTERM);
    CHECK_INT(stop_with(&s, 0, 30.0), 0);
    pthread_join(u.thread, NULL);
    if (api_server_restart(&s) == 0) {
        int state = big_file_state(&s, u.body.data, u.body.len);
        CHECK_MSG(state == 0 || state == 1, "the file is neither absent nor complete");
        if (u.response.status == 201)
            CHECK_INT(state, 1); /* acknowledged means stored */
    }
    api_response_free(&u.response);
    free((void *)u.body.data);
    api_server_cleanup(&s);
}

/* ---- tests: the query deadline ---- */

#define CHAIN_PATH "/data/dsond/Ops/Chain.dsf"
/* Long enough that no machine walks and compiles it within a millisecond,
 * short enough to upload in a moment. */
#define CHAIN_NODES 20000

/* n0 .. n{CHAIN_NODES-1}, each the parent of the next, each 1 along x. */
static char *chain_document(size_t *len)
{
    size_t capacity = 256 + CHAIN_NODES * 96, used = 0;
    char *text = malloc(capacity);
    if (text == NULL)
        return NULL;
    used += (size_t)snprintf(text + used, capacity - used,
                             "{\"file_version\":\"0.6.0.0\",\"asset_info\":{\"id\":\"%s\"},"
                             "\"node_library\":[",
                             CHAIN_PATH);
    for (int i = 0; i < CHAIN_NODES; i++) {
        char parent[40] = "";
        if (i > 0)
            snprintf(parent, sizeof parent, ",\"parent\":\"#n%d\"", i - 1);
        used += (size_t)snprintf(text + used, capacity - used,
                                 "%s{\"id\":\"n%d\",\"type\":\"bone\"%s,"
                                 "\"translation\":[{\"id\":\"x\",\"value\":1}]}",
                                 i > 0 ? "," : "", i, parent);
    }
    used += (size_t)snprintf(text + used, capacity - used, "]}");
    *len = used;
    return text;
}

struct deep_reader {
    const struct api_server *server;
    const char *request;
    int queries;
    int timeouts;    /* 503 query-timeout */
    char other[200]; /* the first other answer */
};

static void *deep_reader_main(void *argument)
{
    struct deep_reader *reader = argument;
    for (int i = 0; i < reader->queries; i++) {
        struct api_response r;
        api_post_text(reader->server, "/v1/transforms", reader->request, &r);
        const char *code = api_json_str(r.json, "code");
        if (r.status == 503 && code != NULL && strcmp(code, "query-timeout") == 0)
            reader->timeouts++;
        else if (reader->other[0] == '\0')
            snprintf(reader->other, sizeof reader->other, "%s", api_describe(&r));
        api_response_free(&r);
    }
    return NULL;
}

/*
 * A query that cannot finish within --query-timeout answers 503
 * query-timeout (problem+json), every time (a failed rig is not kept), and
 * /healthz answers all the while several of them run. The same query
 * answers 200 under the default timeout. Fails before the deadline
 * existed: dsond did not know --query-timeout (exit 64), and a deep walk
 * held its worker for as long as it took.
 */
TEST(a_query_past_query_timeout_is_503_and_healthz_answers_meanwhile)
{
    struct api_server s;
    size_t len = 0;
    char *chain = chain_document(&len);
    char request[160];
    snprintf(request, sizeof request, "{\"nodes\":[\"%s#n%d\"]}", CHAIN_PATH, CHAIN_NODES - 1);

    /* The default deadline: the chain answers, its leaf at the sum. */
    if (chain == NULL || !api_start(&s, NULL)) {
        free(chain);
        return;
    }
    struct api_response r;
    api_put(&s, "/v1/files" CHAIN_PATH, chain, len, &r);
    CHECK_MSG(r.status == 201, "PUT chain: %s", api_describe(&r));
    api_response_free(&r);
    api_post_text(&s, "/v1/transforms", request, &r);
    CHECK_MSG(r.status == 200, "default timeout: %s", api_describe(&r));
    json_t *leaf = json_array_get(json_object_get(r.json, "nodes"), 0);
    CHECK_NEAR(api_json_at(json_object_get(leaf, "position"), 0), CHAIN_NODES, 0);
    api_response_free(&r);
    api_server_cleanup(&s);

    /* A millisecond: walking 20,000 nodes out of SQLite takes longer. */
    static const char *const args[] = {"--query-timeout", "0.001", NULL};
    if (!api_start(&s, args)) {
        free(chain);
        return;
    }
    api_put(&s, "/v1/files" CHAIN_PATH, chain, len, &r);
    CHECK_MSG(r.status == 201, "PUT chain: %s", api_describe(&r));
    api_response_free(&r);
    char path[200];
    snprintf(path, sizeof path, "/v1/transforms?node=%%2Fdata%%2Fdsond%%2FOps%%2FChain.dsf%%23n%d",
             CHAIN_NODES - 1);
    for (int attempt = 0; attempt < 2; attempt++) {
        struct api_response o;
        api_get(&s, path, &o);
        CHECK_PROBLEM(o, 503, "query-timeout");
        const char *detail = api_json_str(o.json, "detail");
        CHECK(detail != NULL && strstr(detail, "query_timeout") != NULL);
        api_response_free(&o);
    }

    enum { READERS = 3 };
    struct deep_reader readers[READERS];
    pthread_t threads[READERS];
    for (int i = 0; i < READERS; i++) {
        readers[i] = (struct deep_reader){.server = &s, .request = request, .queries = 10};
        pthread_create(&threads[i], NULL, deep_reader_main, &readers[i]);
    }
    int healthy = 0;
    for (int i = 0; i < 20; i++) {
        api_get(&s, "/healthz", &r);
        if (r.status == 200)
            healthy++;
        else
            harness_fail(__FILE__, __LINE__, "/healthz during deep queries: %s", api_describe(&r));
        api_response_free(&r);
    }
    for (int i = 0; i < READERS; i++) {
        pthread_join(threads[i], NULL);
        CHECK_MSG(readers[i].timeouts == readers[i].queries, "reader %d: %d of %d timed out; %s", i,
                  readers[i].timeouts, readers[i].queries, readers[i].other);
    }
    CHECK_INT(healthy, 20);
    /* Small work still fits: a request refused before any walk is not late. */
    api_post_text(&s, "/v1/transforms", "{\"nodes\":[\"#x\"]}", &r);
    CHECK_STR(api_json_str(r.json, "code"), "invalid-uri");
    api_response_free(&r);
    free(chain);
    api_server_cleanup(&s);
}

int main(int argc, char **argv)
{
    curl_global_init(CURL_GLOBAL_DEFAULT);
    int rc = harness_main(argc, argv, "ops");
    curl_global_cleanup();
    return rc;
}
