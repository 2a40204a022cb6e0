/*
 * api_ui: GET /, the pose page (server/ui.html) for browsers and the JSON
 * index (api_health_index) for everything else.
 */
#ifndef DSOND_API_UI_H
#define DSOND_API_UI_H

#include "api.h"

/* Answers the page when the request's Accept names text/html (with a q
 * above 0), the JSON index otherwise; both carry Vary: Accept. */
void api_ui_index(const struct api_request *request, struct api_reply *reply);

#endif
