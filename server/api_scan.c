/*
 * api_scan: the scan endpoints; the scan itself runs in scan_job.c's thread.
 */
#include "api_scan.h"

#include <stdlib.h>
#include <string.h>

#include "scan_job.h"

void api_scan_start(const struct api_request *request, struct api_reply *reply)
{
    struct err err;
    json_t *status = NULL;
    err_init(&err);
    if (scan_job_start(api_scan_job(request), &status, &err) == 0) {
        /* Accepted: the job's status is GET /v1/scan (RFC 9110 15.3.3). */
        reply->location = strdup("/v1/scan");
        api_reply_json(reply, 202, status);
    } else
        api_reply_error(reply, &err);
    err_free(&err);
}

void api_scan_status(const struct api_request *request, struct api_reply *reply)
{
    api_reply_json(reply, 200, scan_job_status(api_scan_job(request)));
}
