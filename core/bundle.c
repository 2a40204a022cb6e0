/*
 * bundle: an archive's entries -> content paths -> one ingest each. Two
 * passes: the first classifies every entry from the index alone (and can
 * still refuse the whole bundle), the second extracts and stores.
 */
#include "bundle.h"

#include <stdlib.h>
#include <string.h>
#include <strings.h>

#include "archive.h"
#include "ingest.h"
#include "roots.h"
#include "uri.h"
#include "utf8.h"

enum entry_outcome {
    OUTCOME_FOLDER = 0, /* not listed */
    OUTCOME_INGEST,     /* pass 2 extracts and stores it */
    OUTCOME_FAILED,
    OUTCOME_SKIPPED
};

/* What the first pass decided about one entry. */
struct plan {
    enum entry_outcome outcome;
    char *path; /* content path, for OUTCOME_INGEST (and known failures) */
    char *key;
    struct err err; /* why, for OUTCOME_FAILED and OUTCOME_SKIPPED */
};

int bundle_content_path(const char *name, size_t len, char **out, struct err *err)
{
    char *text = NULL, *normalized = NULL;
    int rc = -1;
    if (memchr(name, '\0', len) != NULL) {
        err_set(err, ERR_INVALID, "invalid-path", "the entry's name has a NUL byte");
        goto out;
    }
    if (utf8_check(name, len, "the entry's name", NULL, err) != 0)
        goto out;
    text = malloc(len + 1);
    if (text == NULL) {
        err_nomem(err);
        goto out;
    }
    for (size_t i = 0; i < len; i++)
        text[i] = name[i] == '\\' ? '/' : name[i];
    text[len] = '\0';
    /* An archive that names "/etc/x" or "C:/x" means a place outside the
     * tree it unpacks to; uri_normalize_path refuses the drive letters and
     * "..", and a leading '/' is refused here, where it is not a content
     * path's usual spelling but an archive's absolute name. */
    if (text[0] == '/') {
        err_set(err, ERR_INVALID, "path-escape",
                "the entry's name is an absolute path; names in a bundle are relative to its "
                "content tree");
        goto out;
    }
    const char *rest = text;
    while (rest[0] == '.' && rest[1] == '/')
        rest += 2;
    /* DAZ packages: Content/data/..., Content/People/... */
    if (strlen(rest) > 8 && strncasecmp(rest, "Content/", 8) == 0)
        rest += 8;
    if (uri_normalize_path(rest, NULL, &normalized, err) != 0)
        goto out;
    *out = normalized;
    normalized = NULL;
    rc = 0;
out:
    if (rc != 0)
        err_set_field(err, "name");
    free(text);
    free(normalized);
    return rc;
}

static int compare_plan_keys(const void *a, const void *b)
{
    const struct plan *const *x = a, *const *y = b;
    int c = strcmp((*x)->key, (*y)->key);
    return c != 0 ? c : (*x < *y ? -1 : *x > *y);
}

/* Marks every second entry of one content path: the first in archive order stays. */
static int mark_duplicates(struct plan *plans, size_t count, struct err *err)
{
    size_t listed = 0;
    for (size_t i = 0; i < count; i++)
        listed += plans[i].outcome == OUTCOME_INGEST;
    if (listed < 2)
        return 0;
    struct plan **order = malloc(listed * sizeof *order);
    if (order == NULL)
        return err_nomem(err);
    size_t n = 0;
    for (size_t i = 0; i < count; i++)
        if (plans[i].outcome == OUTCOME_INGEST)
            order[n++] = &plans[i];
    /* Pointers into one array compare in archive order. */
    qsort(order, n, sizeof *order, compare_plan_keys);
    for (size_t i = 1; i < n; i++) {
        if (strcmp(order[i]->key, order[i - 1]->key) != 0)
            continue;
        order[i]->outcome = OUTCOME_SKIPPED;
        err_set(&order[i]->err, ERR_INVALID, "duplicate-path",
                "another entry of the bundle has the content path %.300s (matched "
                "case-insensitively); the first one is used",
                order[i]->path);
    }
    free(order);
    return 0;
}

static void plans_free(struct plan *plans, size_t count)
{
    if (plans == NULL)
        return;
    for (size_t i = 0; i < count; i++) {
        free(plans[i].path);
        free(plans[i].key);
        err_free(&plans[i].err);
    }
    free(plans);
}

/* First pass: what each entry is, from the index alone. */
static int plan_entries(const struct archive *archive, const struct limits *limits,
                        struct plan **out, struct err *err)
{
    struct plan *plans = calloc(archive->count > 0 ? archive->count : 1, sizeof *plans);
    unsigned long long declared = 0;
    if (plans == NULL)
        return err_nomem(err);
    for (size_t i = 0; i < archive->count; i++)
        err_init(&plans[i].err);
    for (size_t i = 0; i < archive->count; i++) {
        const struct archive_entry *entry = &archive->entries[i];
        struct plan *plan = &plans[i];
        if (entry->type == ARCHIVE_FOLDER) {
            plan->outcome = OUTCOME_FOLDER;
            continue;
        }
        plan->outcome = OUTCOME_SKIPPED;
        if (entry->type == ARCHIVE_OTHER) {
            err_set(&plan->err, ERR_INVALID, "unsupported-entry",
                    "a link, device or fifo: only regular files are read");
            continue;
        }
        if (!roots_is_dson_name(entry->name)) {
            err_set(&plan->err, ERR_INVALID, "not-dson-extension",
                    "not a .dsf or .duf file: a bundle stores only DSON files");
            continue;
        }
        plan->outcome = OUTCOME_FAILED;
        if (bundle_content_path(entry->name, entry->name_len, &plan->path, &plan->err) != 0)
            continue;
        plan->key = uri_path_key(plan->path);
        if (plan->key == NULL) {
            plans_free(plans, archive->count);
            return err_nomem(err);
        }
        if (entry->size > limits->bundle_entry_bytes) {
            err_set(&plan->err, ERR_TOO_LARGE, "entry-too-large",
                    "the entry extracts to %llu bytes, past the limit of %zu "
                    "(max_bundle_entry_bytes)",
                    (unsigned long long)entry->size, limits->bundle_entry_bytes);
            err_add_extra(&plan->err, "limit_bytes",
                          json_integer((json_int_t)limits->bundle_entry_bytes));
            continue;
        }
        plan->outcome = OUTCOME_INGEST;
    }
    if (mark_duplicates(plans, archive->count, err) != 0) {
        plans_free(plans, archive->count);
        return -1;
    }
    for (size_t i = 0; i < archive->count; i++)
        if (plans[i].outcome == OUTCOME_INGEST)
            declared += archive->entries[i].size;
    if (declared > limits->bundle_inflated_bytes) {
        err_set(err, ERR_TOO_LARGE, "bundle-too-large",
                "the bundle's DSON files extract to %llu bytes together, past the limit of %zu "
                "(max_bundle_inflated_bytes); nothing was stored",
                declared, limits->bundle_inflated_bytes);
        err_add_extra(err, "limit_bytes", json_integer((json_int_t)limits->bundle_inflated_bytes));
        plans_free(plans, archive->count);
        return -1;
    }
    *out = plans;
    return 0;
}

/* One entry's result item, from an error. */
static json_t *problem_item(const char *name, const char *path, const char *status,
                            const struct err *e)
{
    json_t *item = json_pack("{s:s, s:s, s:s, s:s}", "name", name, "status", status, "code",
                             e->code[0] != '\0' ? e->code : "internal", "detail", e->detail);
    if (item == NULL)
        return NULL;
    if (path != NULL)
        json_object_set_new(item, "path", json_string(path));
    if (e->field[0] != '\0')
        json_object_set_new(item, "field", json_string(e->field));
    if (e->offset >= 0)
        json_object_set_new(item, "offset", json_integer(e->offset));
    return item;
}

/* One entry's result item, from an ingest answer (borrowed). */
static json_t *ingested_item(const char *name, const json_t *answer)
{
    static const char *const copied[] = {"status", "path",  "uri",       "sha256",
                                         "bytes",  "nodes", "modifiers", "formulas"};
    json_t *item = json_pack("{s:s}", "name", name);
    if (item == NULL)
        return NULL;
    for (size_t i = 0; i < sizeof copied / sizeof copied[0]; i++) {
        json_t *value = json_object_get(answer, copied[i]);
        if (value != NULL)
            json_object_set(item, copied[i], value);
    }
    json_object_set_new(
        item, "unresolved",
        json_integer((json_int_t)json_array_size(json_object_get(answer, "unresolved"))));
    return item;
}

/* Extracts and ingests one entry: its result item (new), or NULL when out of memory. */
static json_t *ingest_entry(const struct archive *archive, size_t index, const struct plan *plan,
                            const struct limits *limits, const struct bundle_hooks *hooks,
                            const char *name, const char **status_out)
{
    struct err e;
    unsigned char *data = NULL;
    size_t len = 0;
    json_t *answer = NULL, *item = NULL;
    struct ingest_prepared *prepared = NULL;
    enum cache_store_status status = CACHE_UNCHANGED;
    int rc = -1;
    err_init(&e);
    if (archive_extract(archive, index, &data, &len, &e) != 0)
        goto out;
    /* The same bytes again are answered without parsing them. */
    struct cache *cache = hooks->acquire(hooks->context);
    int unchanged = ingest_check_unchanged(cache, limits, plan->path, NULL, data, len, &answer, &e);
    if (hooks->release != NULL)
        hooks->release(hooks->context);
    if (unchanged != 0) {
        rc = unchanged < 0 ? -1 : 0;
        goto out;
    }
    if (ingest_prepare(limits, plan->path, data, len, &prepared, &e) != 0)
        goto out;
    free(data);
    data = NULL;
    cache = hooks->acquire(hooks->context);
    rc = ingest_commit(cache, prepared, NULL, &answer, &status, &e);
    if (hooks->release != NULL)
        hooks->release(hooks->context);
out:
    if (rc == 0) {
        item = ingested_item(name, answer);
        /* A name of our own: the answer's string goes with the answer. */
        const char *said = json_string_value(json_object_get(answer, "status"));
        *status_out = said != NULL && strcmp(said, "created") == 0    ? "created"
                      : said != NULL && strcmp(said, "replaced") == 0 ? "replaced"
                                                                      : "unchanged";
    } else {
        item = problem_item(name, plan->path, "failed", &e);
        *status_out = "failed";
    }
    json_decref(answer);
    ingest_prepared_free(prepared);
    free(data);
    err_free(&e);
    return item;
}

static int recount_unresolved(json_t *files, const struct bundle_hooks *hooks, struct err *err)
{
    size_t i;
    json_t *item;
    json_array_foreach(files, i, item)
    {
        json_t *count = json_object_get(item, "unresolved");
        const char *path = json_string_value(json_object_get(item, "path"));
        if (!json_is_integer(count) || json_integer_value(count) == 0 || path == NULL)
            continue;
        char *key = uri_path_key(path);
        if (key == NULL)
            return err_nomem(err);
        struct cache_file file = {0};
        json_t *list = NULL;
        struct cache *cache = hooks->acquire(hooks->context);
        int rc = cache_get_file(cache, key, &file, NULL) == 0
                     ? ingest_unresolved_json(cache, file.file_id, &list, NULL, NULL)
                     : -1;
        if (hooks->release != NULL)
            hooks->release(hooks->context);
        if (rc == 0)
            json_object_set_new(item, "unresolved",
                                json_integer((json_int_t)json_array_size(list)));
        json_decref(list);
        cache_file_free(&file);
        free(key);
    }
    return 0;
}

int bundle_ingest(const struct limits *limits, const unsigned char *body, size_t len,
                  const struct bundle_hooks *hooks, json_t **answer, struct err *err)
{
    struct archive *archive = NULL;
    struct plan *plans = NULL;
    json_t *files = NULL;
    size_t counts[5] = {0}; /* created, replaced, unchanged, failed, skipped */
    static const char *const count_names[5] = {"created", "replaced", "unchanged", "failed",
                                               "skipped"};
    int rc = -1;
    if (archive_open(body, len, limits->bundle_entries, limits->inflated_bytes, &archive, err) != 0)
        return -1;
    if (plan_entries(archive, limits, &plans, err) != 0)
        goto out;
    files = json_array();
    if (files == NULL)
        goto nomem;
    bool cancelled = false;
    for (size_t i = 0; i < archive->count; i++) {
        const struct plan *plan = &plans[i];
        if (plan->outcome == OUTCOME_FOLDER)
            continue;
        char *name = utf8_scrub_dup(archive->entries[i].name);
        if (name == NULL)
            goto nomem;
        json_t *item = NULL;
        const char *status = "failed";
        if (plan->outcome == OUTCOME_INGEST && !cancelled && hooks->cancelled != NULL &&
            hooks->cancelled(hooks->context))
            cancelled = true;
        if (plan->outcome == OUTCOME_INGEST && cancelled) {
            struct err stop;
            err_init(&stop);
            err_set(&stop, ERR_UNAVAILABLE, "draining",
                    "not stored: dsond began to stop; upload the bundle again (what was "
                    "stored answers unchanged)");
            item = problem_item(name, plan->path, "failed", &stop);
            err_free(&stop);
        } else if (plan->outcome == OUTCOME_INGEST) {
            item = ingest_entry(archive, i, plan, limits, hooks, name, &status);
        } else {
            status = plan->outcome == OUTCOME_SKIPPED ? "skipped" : "failed";
            item = problem_item(name, plan->path, status, &plan->err);
        }
        free(name);
        if (item == NULL || json_array_append_new(files, item) != 0)
            goto nomem;
        for (size_t k = 0; k < 5; k++)
            if (strcmp(status, count_names[k]) == 0)
                counts[k]++;
    }
    /* A file stored before the one it refers to was unresolved when it was
     * stored: the counts are taken again once the whole bundle is in. */
    if (recount_unresolved(files, hooks, err) != 0)
        goto out;
    *answer = json_pack("{s:s, s:I, s:I, s:I, s:I, s:I, s:I, s:o}", "format",
                        archive_format_name(archive->format), "entries", (json_int_t)archive->count,
                        "created", (json_int_t)counts[0], "replaced", (json_int_t)counts[1],
                        "unchanged", (json_int_t)counts[2], "failed", (json_int_t)counts[3],
                        "skipped", (json_int_t)counts[4], "files", files);
    files = NULL;
    if (*answer == NULL)
        goto nomem;
    rc = 0;
    goto out;
nomem:
    err_nomem(err);
out:
    json_decref(files);
    if (archive != NULL)
        plans_free(plans, archive->count);
    archive_free(archive);
    return rc;
}
