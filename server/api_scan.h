/*
 * api_scan: POST /v1/scan starts a background scan of the content roots;
 * GET /v1/scan reports its progress (state, counts, bytes, rate, ETA, and
 * the failures with their reasons).
 */
#ifndef DSOND_API_SCAN_H
#define DSOND_API_SCAN_H

#include "api.h"

void api_scan_start(const struct api_request *request, struct api_reply *reply);
void api_scan_status(const struct api_request *request, struct api_reply *reply);

#endif
