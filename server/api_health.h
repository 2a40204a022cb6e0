/*
 * api_health: GET / (what this service is), /healthz (liveness) and
 * /readyz (readiness: the cache answers).
 */
#ifndef DSOND_API_HEALTH_H
#define DSOND_API_HEALTH_H

#include "api.h"

void api_health_index(const struct api_request *request, struct api_reply *reply);
void api_health_live(const struct api_request *request, struct api_reply *reply);
void api_health_ready(const struct api_request *request, struct api_reply *reply);

#endif
