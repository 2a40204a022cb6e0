/*
 * api_nodes: one node with every field, its channels, parent and children;
 * or, without ?uri=, a search of the whole cache by name, label, type and
 * file.
 */
#include "api_nodes.h"

#include "catalog.h"

void api_nodes_get(const struct api_request *request, struct api_reply *reply)
{
    struct err err;
    json_t *answer = NULL;
    err_init(&err);
    const char *uri = api_query_arg(request, "uri");
    struct catalog_search_params search = {
        api_query_arg(request, "name"),  api_query_arg(request, "label"),
        api_query_arg(request, "type"),  api_query_arg(request, "file"),
        api_query_arg(request, "kind"),  api_query_arg(request, "cursor"),
        api_query_arg(request, "limit"),
    };
    bool searching = search.name != NULL || search.label != NULL || search.type != NULL ||
                     search.file != NULL || search.kind != NULL;
    if (uri != NULL && searching) {
        err_set(&err, ERR_INVALID, "invalid-parameter",
                "uri names one node; name, label, type, file and kind search for many: give "
                "one or the other");
        err_set_field(&err, "uri");
        api_reply_error(reply, &err);
        err_free(&err);
        return;
    }
    if (uri != NULL && uri[0] == '\0') {
        err_set(&err, ERR_INVALID, "invalid-parameter", "give the node as ?uri=FILE%%23ID");
        err_set_field(&err, "uri");
        api_reply_error(reply, &err);
        err_free(&err);
        return;
    }
    struct cache *reader = api_reader(request, &err);
    int rc = -1;
    if (reader != NULL)
        rc = uri != NULL ? catalog_node(reader, uri, &answer, &err)
                         : catalog_search(reader, &search, &answer, &err);
    if (rc == 0)
        api_reply_json(reply, 200, answer);
    else
        api_reply_error(reply, &err);
    err_free(&err);
}
