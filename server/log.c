/*
 * log: structured log lines.
 */
#include "log.h"

#include <stdlib.h>
#include <string.h>
#include <sys/time.h>
#include <time.h>
#include <unistd.h>

static void timestamp(char out[32])
{
    struct timeval now;
    struct tm utc;
    gettimeofday(&now, NULL);
    gmtime_r(&now.tv_sec, &utc);
    size_t len = strftime(out, 32, "%Y-%m-%dT%H:%M:%S", &utc);
    (void)snprintf(out + len, 32 - len, ".%03ldZ", (long)(now.tv_usec / 1000));
}

void log_event(const char *level, const char *msg, json_t *fields)
{
    char ts[32];
    timestamp(ts);
    json_t *line = json_pack("{s:s, s:s, s:s}", "ts", ts, "level", level, "msg", msg);
    if (line == NULL) {
        json_decref(fields);
        return;
    }
    if (fields != NULL)
        json_object_update(line, fields);
    json_decref(fields);
    char *text = json_dumps(line, JSON_COMPACT | JSON_REAL_PRECISION(6));
    json_decref(line);
    if (text == NULL)
        return;
    size_t len = strlen(text);
    text[len] = '\n';
    /* json_dumps leaves room only for the NUL; reuse it for the newline. */
    ssize_t written = write(STDOUT_FILENO, text, len + 1);
    (void)written;
    free(text);
}
