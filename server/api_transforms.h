/*
 * api_transforms: world transforms, POST with a JSON body or GET with the
 * request spelled as query parameters (for curl).
 */
#ifndef DSOND_API_TRANSFORMS_H
#define DSOND_API_TRANSFORMS_H

#include "api.h"

/* POST /v1/transforms {"figure", "nodes", "channels", "clamp", "strict"} */
void api_transforms_post(const struct api_request *request, struct api_reply *reply);

/* GET /v1/transforms?figure=&node=&clamp=&strict=&KEY=VALUE... : every other
 * parameter is a channel key, `node` may repeat. */
void api_transforms_get(const struct api_request *request, struct api_reply *reply);

/* GET /v1/transforms.svg?...: the same parameters, answered as a picture
 * of the pose (image/svg+xml, core/svg.h). */
void api_transforms_svg(const struct api_request *request, struct api_reply *reply);

#endif
