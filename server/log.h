/*
 * log: one JSON object per line on stdout, for journald and container
 * runtimes. Each line is written with a single write(2) so that lines from
 * different threads never interleave.
 */
#ifndef DSOND_LOG_H
#define DSOND_LOG_H

#include <jansson.h>

/*
 * Writes {"ts", "level", "msg", ...fields}. `fields` is stolen (may be NULL).
 * Never fails visibly: a line that cannot be built is dropped.
 */
void log_event(const char *level, const char *msg, json_t *fields);

#endif
