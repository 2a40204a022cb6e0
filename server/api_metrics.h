/*
 * api_metrics: GET /metrics, the Prometheus text format of the request
 * counters and of the gauges other modules own (cache totals, the scan,
 * compiled rigs, the change feed, the follower, connections).
 */
#ifndef DSOND_API_METRICS_H
#define DSOND_API_METRICS_H

#include "api.h"

/* Answers 200 with the exposition text; 500 "out-of-memory" when it cannot
 * be rendered. */
void api_metrics_get(const struct api_request *request, struct api_reply *reply);

#endif
