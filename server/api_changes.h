/*
 * api_changes: GET /v1/changes?since=SEQ&limit=N&wait=SECONDS, the change
 * feed (ingest, replace and delete of files, by sequence number), with an
 * optional long poll: when nothing is newer than `since`, the request is
 * parked (its connection suspended, no worker thread held) until a change
 * commits or `wait` seconds pass (at most --max-changes-wait; a longer wait
 * is cut to it), then answers what there is, possibly nothing.
 */
#ifndef DSOND_API_CHANGES_H
#define DSOND_API_CHANGES_H

#include "api.h"

void api_changes_get(const struct api_request *request, struct api_reply *reply);

#endif
