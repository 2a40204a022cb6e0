/*
 * api_bundles: POST /v1/bundles, a content tree as one zip or tar body (a
 * DAZ package), each DSON file of it ingested in its own transaction; the
 * answer lists every file's result (core/bundle.h).
 */
#ifndef DSOND_API_BUNDLES_H
#define DSOND_API_BUNDLES_H

#include "api.h"

void api_bundles_post(const struct api_request *request, struct api_reply *reply);

#endif
