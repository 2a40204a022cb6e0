/*
 * api_nodes: GET /v1/nodes?uri=URI, one node in full.
 */
#ifndef DSOND_API_NODES_H
#define DSOND_API_NODES_H

#include "api.h"

void api_nodes_get(const struct api_request *request, struct api_reply *reply);

#endif
