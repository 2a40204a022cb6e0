/*
 * prom_text: a strict reader of the Prometheus text exposition format
 * (0.0.4), for the tests of /metrics: HELP and TYPE before every family's
 * samples, one block per family, names and label escapes as the format
 * says, counters named _total, and histograms whose buckets are cumulative
 * and end in +Inf == _count. Every departure is counted and described.
 */
#ifndef DSOND_PROM_TEXT_H
#define DSOND_PROM_TEXT_H

#include <stdbool.h>

#include "api_client.h"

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

/* Parses `text` into *p (zeroed first); p->problems counts what is wrong
 * and p->report says it. */
void prom_parse(struct prom *p, const char *text);
/* The index of family `name` in p->families, or -1. */
int prom_find_family(const struct prom *p, const char *name);
/* The value of sample name{labels} (labels as written, unescaped), or NAN. */
double prom_get(const struct prom *p, const char *name, const char *labels);
/* The same with an absent sample as 0 (a series appears when first counted). */
double prom_get0(const struct prom *p, const char *name, const char *labels);
/* Scrapes /metrics into a new struct prom (free), recording a failure at
 * file:line unless the answer is 200, text/plain 0.0.4 and well-formed;
 * NULL when out of memory. */
struct prom *prom_scrape_at(const struct api_server *s, const char *file, int line);
#define SCRAPE(s) prom_scrape_at((s), __FILE__, __LINE__)

#endif
