/*
 * prom_text: the Prometheus text format reader of the /metrics tests.
 */
#include "prom_text.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../unit/harness.h"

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

int prom_find_family(const struct prom *p, const char *name)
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
void prom_parse(struct prom *p, const char *text)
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
double prom_get(const struct prom *p, const char *name, const char *labels)
{
    for (int i = 0; i < p->sample_count; i++)
        if (strcmp(p->samples[i].name, name) == 0 && strcmp(p->samples[i].labels, labels) == 0)
            return p->samples[i].value;
    return NAN;
}

/* Absent samples count as 0 (a series appears when first counted). */
double prom_get0(const struct prom *p, const char *name, const char *labels)
{
    double v = prom_get(p, name, labels);
    return isnan(v) ? 0 : v;
}

/* Scrapes /metrics into *p (new; free), checking the answer and the format. */
struct prom *prom_scrape_at(const struct api_server *s, const char *file, int line)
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
