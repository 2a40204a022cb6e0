/*
 * api_snapshot: GET /v1/snapshot, a consistent copy of the whole cache as
 * an SQLite file (application/vnd.sqlite3), for read replicas to start
 * from. The copy is made by SQLite's backup API in one read transaction
 * (so it is the cache at one moment, and writers are not held up) into a
 * temporary file beside the cache, on a thread of its own while the
 * request is parked; the file is then unlinked and streamed from its
 * descriptor, so nothing is left behind however the download ends.
 */
#ifndef DSOND_API_SNAPSHOT_H
#define DSOND_API_SNAPSHOT_H

#include "api.h"

void api_snapshot_get(const struct api_request *request, struct api_reply *reply);

#endif
