/*
 * api_modifiers: GET /v1/modifiers?uri=URI, one modifier with its formulas.
 */
#ifndef DSOND_API_MODIFIERS_H
#define DSOND_API_MODIFIERS_H

#include "api.h"

void api_modifiers_get(const struct api_request *request, struct api_reply *reply);

#endif
