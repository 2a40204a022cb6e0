/*
 * api_files: /v1/files (ingest, list, metadata, delete) and /v1/unresolved.
 */
#ifndef DSOND_API_FILES_H
#define DSOND_API_FILES_H

#include "api.h"

/* GET /v1/files?limit=&cursor= */
void api_files_list(const struct api_request *request, struct api_reply *reply);
/* POST /v1/files (content path from the body's asset_info.id) and PUT
 * /v1/files/{content path}: the body streamed into core's ingest. */
extern const struct api_stream api_files_upload;
/*
 * A PUT's If-Match and If-None-Match before its body arrives, on the
 * thread's read connection: -1 with a 412 in *reply when they fail
 * already; 0 when they hold, are not given, or cannot be told (the write
 * decides then, under the writer).
 */
int api_files_put_precheck(const struct api_request *request, struct api_reply *reply);
/* GET /v1/files/{content path} and GET /v1/files/{content path}/nodes */
void api_files_get(const struct api_request *request, struct api_reply *reply);
/* DELETE /v1/files/{content path} */
void api_files_delete(const struct api_request *request, struct api_reply *reply);
/* GET /v1/unresolved?limit=&cursor= */
void api_files_unresolved(const struct api_request *request, struct api_reply *reply);

#endif
