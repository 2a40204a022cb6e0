/*
 * api_modifiers: one modifier definition, its channel, its formulas as
 * written and as resolved, and what they drive.
 */
#include "api_modifiers.h"

#include "catalog.h"

void api_modifiers_get(const struct api_request *request, struct api_reply *reply)
{
    struct err err;
    json_t *answer = NULL;
    err_init(&err);
    const char *uri = api_query_arg(request, "uri");
    if (uri == NULL || uri[0] == '\0') {
        err_set(&err, ERR_INVALID, "invalid-parameter", "give the modifier as ?uri=FILE%%23ID");
        err_set_field(&err, "uri");
        api_reply_error(reply, &err);
        return;
    }
    struct cache *reader = api_reader(request, &err);
    if (reader != NULL && catalog_modifier(reader, uri, &answer, &err) == 0)
        api_reply_json(reply, 200, answer);
    else
        api_reply_error(reply, &err);
    err_free(&err);
}
