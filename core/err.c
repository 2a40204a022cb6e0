/*
 * err: recording errors with a stable code, a detail, and the offending place.
 */
#define ERR_DEFINING /* the functions themselves, not err.h's analyzer macros */
#include "err.h"

#include <stdbool.h>
#include <stdio.h>
#include <string.h>

#include "utf8.h"

/*
 * Makes a detail or field that was just written UTF-8, in place: problem
 * bodies and log lines are built with jansson, which refuses anything else,
 * and a refused body is an answer without one. Details quote what the
 * client sent (a key, a path, an id), which may not be UTF-8, and a
 * "%.200s" or the buffer's end may cut a character in two.
 */
static void make_utf8(char *text, size_t size, bool cut_short)
{
    size_t len = strlen(text);
    if (cut_short)
        text[utf8_cut(text, len)] = '\0';
    if (utf8_valid(text, strlen(text), NULL))
        return;
    char copy[sizeof((struct err *)0)->detail];
    (void)snprintf(copy, sizeof copy, "%s", text);
    utf8_scrub(copy, text, size);
}

void err_init(struct err *e)
{
    if (e == NULL)
        return;
    memset(e, 0, sizeof *e);
    e->offset = -1;
}

void err_clear(struct err *e)
{
    if (e == NULL)
        return;
    json_decref(e->extra);
    memset(e, 0, sizeof *e);
    e->offset = -1;
}

void err_free(struct err *e)
{
    if (e == NULL)
        return;
    json_decref(e->extra);
    e->extra = NULL;
}

int err_set(struct err *e, enum err_kind kind, const char *code, const char *fmt, ...)
{
    if (e == NULL)
        return -1;
    json_t *keep_extra = e->extra;
    memset(e, 0, sizeof *e);
    e->extra = keep_extra;
    e->kind = kind;
    e->offset = -1;
    (void)snprintf(e->code, sizeof e->code, "%s", code);
    va_list ap;
    va_start(ap, fmt);
    int written = vsnprintf(e->detail, sizeof e->detail, fmt, ap);
    va_end(ap);
    make_utf8(e->detail, sizeof e->detail, written >= (int)sizeof e->detail);
    return -1;
}

void err_set_field(struct err *e, const char *field)
{
    if (e == NULL || field == NULL)
        return;
    bool cut_short = strlen(field) >= sizeof e->field;
    (void)snprintf(e->field, sizeof e->field, "%s", field);
    make_utf8(e->field, sizeof e->field, cut_short);
}

void err_set_offset(struct err *e, long long offset)
{
    if (e != NULL)
        e->offset = offset;
}

void err_add_extra(struct err *e, const char *key, json_t *value)
{
    if (e == NULL || value == NULL) {
        json_decref(value);
        return;
    }
    if (e->extra == NULL)
        e->extra = json_object();
    if (e->extra == NULL) {
        json_decref(value);
        return;
    }
    json_object_set_new(e->extra, key, value);
}

int err_nomem(struct err *e)
{
    return err_set(e, ERR_INTERNAL, "out-of-memory", "out of memory");
}
