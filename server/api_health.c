/*
 * api_health: the routes an operator or a load balancer asks first.
 * Liveness touches nothing; readiness asks the cache and the server.
 */
#include "api_health.h"

#include "log.h"
#include "reserve.h"
#include "schema_sql.h"

void api_health_index(const struct api_request *request, struct api_reply *reply)
{
    (void)request;
    api_reply_json(reply, 200,
                   json_pack("{s:s, s:s, s:[s,s,s,s,s,s,s,s,s,s,s,s,s,s,s,s,s,s,s,s,s]}", "service",
                             "dsond", "version", DSOND_VERSION, "routes",
                             "GET / (the pose page to browsers)", "GET /healthz", "GET /readyz",
                             "GET /metrics", "GET /v1/files?type=&since=", "POST /v1/files",
                             "PUT /v1/files/{path}", "GET /v1/files/{path}",
                             "GET /v1/files/{path}/nodes", "GET /v1/files/{path}/modifiers",
                             "DELETE /v1/files/{path}",
                             "GET /v1/nodes?uri=", "GET /v1/nodes?name=&label=&type=&file=&kind=",
                             "GET /v1/modifiers?uri=", "GET /v1/unresolved", "GET|POST /v1/scan",
                             "GET|POST /v1/transforms", "GET /v1/transforms.svg", "GET /v1/changes",
                             "GET /v1/snapshot", "POST /v1/bundles"));
}

void api_health_live(const struct api_request *request, struct api_reply *reply)
{
    (void)request;
    api_reply_json(reply, 200, json_pack("{s:s}", "status", "ok"));
}

void api_health_ready(const struct api_request *request, struct api_reply *reply)
{
    struct err err;
    err_init(&err);
    /* Draining first: a load balancer must move off before the cache goes. */
    if (api_draining(request->services)) {
        err_set(&err, ERR_UNAVAILABLE, "draining",
                "dsond is shutting down: it finishes the requests in flight and takes no new "
                "connections");
        api_reply_error(reply, &err);
        err_free(&err);
        return;
    }
    struct cache *reader = api_reader(request, &err);
    int version = reader != NULL ? cache_schema_version(reader) : -1;
    bool recovered = false;
    if (version < schema_migration_count) {
        if (err.kind == ERR_NONE && version < 0)
            err_set(&err, ERR_UNAVAILABLE, "not-ready",
                    "the cache did not answer (PRAGMA user_version failed)");
        else if (err.kind == ERR_NONE)
            err_set(&err, ERR_UNAVAILABLE, "not-ready",
                    "the cache schema is at version %d, this dsond needs %d", version,
                    schema_migration_count);
        else
            err.kind = ERR_UNAVAILABLE;
        api_reply_error(reply, &err);
    } else if (reserve_check(api_reserve(request), reader, &recovered, &err) != 0) {
        /* Not ready while the disk is full: a load balancer moves writes
         * (and readers who want them) to a server that can take them. */
        err.kind = ERR_UNAVAILABLE;
        api_reply_error(reply, &err);
    } else {
        if (recovered)
            log_event("info", "storage space is back",
                      json_pack("{s:I}", "storage_reserve",
                                (json_int_t)reserve_bytes(api_reserve(request))));
        api_reply_json(reply, 200, json_pack("{s:s, s:i}", "status", "ready", "schema", version));
    }
    err_free(&err);
}
