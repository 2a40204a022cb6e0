/*
 * api_realdata_test: real DAZ files (tests/data/realdata) over HTTP: geografts
 * at rest on their center points, and the gzip and plain twins of one figure
 * agreeing, posed too.
 *
 * One of the topics of the HTTP API's black-box tests (api_checks.h has what
 * they share): every test starts its own server on its own temporary
 * database (the harness runs each test in a forked child), talks to it with
 * libcurl and stops it with SIGTERM, which must end it with status 0 and a
 * clean stderr. Fixtures are tests/fixtures/api_* (or $DSOND_FIXTURES).
 */
#include <jansson.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/wait.h>
#include <unistd.h>

#include "../unit/harness.h"
#include "api_checks.h"
#include "api_client.h"
#include "sha256.h"

struct real_file {
    const char *relative; /* under the realdata directory */
    const char *url;      /* where it is PUT */
};

static const struct real_file real_files[] = {
    {"danielbui78__DazToGodot/Test/G9 geograft arms.duf",
     "/v1/files/data/realdata/Godot/G9%20geograft%20arms.duf"},
    {"danielbui78__DazToGodot/Test/G8F geograft arms - no cap.duf",
     "/v1/files/data/realdata/Godot/G8F%20geograft%20arms%20-%20no%20cap.duf"},
    {"daz3d__DazToRoblox/PluginData/game_engine_mouth_geograft.duf",
     "/v1/files/data/realdata/Roblox/PluginData/game_engine_mouth_geograft.duf"},
    {"daz3d__DazToRoblox/InternalAssets/game_engine_mouth_geograft.duf",
     "/v1/files/data/realdata/Roblox/InternalAssets/game_engine_mouth_geograft.duf"},
};

/* PUTs a real file; returns the figure's URI (new) or NULL. */
static char *put_real(const struct api_server *s, const struct real_file *real)
{
    char path[1024];
    size_t len = 0;
    snprintf(path, sizeof path, "%s/%s", harness_realdata_dir(), real->relative);
    char *data = harness_read_file(path, &len);
    if (data == NULL) {
        harness_fail(__FILE__, __LINE__, "cannot read real file %s (set DSOND_REALDATA)", path);
        return NULL;
    }
    struct api_response r;
    api_put(s, real->url, data, len, &r);
    free(data);
    CHECK_MSG(r.status == 201, "PUT %s: %s", real->relative, api_describe(&r));
    long nodes = r.json != NULL ? (long)api_json_num(r.json, "nodes") : 0;
    CHECK_MSG(nodes > 1, "%s: %ld nodes", real->relative, nodes);
    api_response_free(&r);

    char url[1200];
    snprintf(url, sizeof url, "%s/nodes?limit=1000", real->url);
    json_t *list = GET_JSON(s, url);
    char *figure = NULL;
    size_t i;
    json_t *entry;
    /* The listing has the file's definitions, then its scene instances. */
    long definitions = 0;
    json_array_foreach(json_object_get(list, "nodes"), i, entry)
    {
        const char *kind = api_json_str(entry, "kind");
        definitions += kind != NULL && strcmp(kind, "definition") == 0;
    }
    CHECK_INT(definitions, nodes);
    json_array_foreach(json_object_get(list, "nodes"), i, entry)
    {
        const char *type = api_json_str(entry, "type");
        if (figure == NULL && type != NULL && strcmp(type, "figure") == 0)
            figure = strdup(api_json_str(entry, "uri"));
    }
    CHECK_MSG(figure != NULL, "%s has no figure node", real->relative);
    json_decref(list);
    return figure;
}

static json_t *figure_at_rest(const struct api_server *s, const char *figure)
{
    json_t *request = json_pack("{s:s}", "figure", figure);
    char *text = api_dump(request);
    json_decref(request);
    json_t *answer = TRANSFORM(s, text);
    free(text);
    return answer;
}

TEST(realdata_geografts_at_rest_sit_on_their_center_points)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    for (size_t f = 0; f < sizeof real_files / sizeof real_files[0]; f++) {
        char *figure = put_real(&s, &real_files[f]);
        if (figure == NULL)
            continue;
        json_t *answer = figure_at_rest(&s, figure);
        json_t *nodes = json_object_get(answer, "nodes");
        CHECK_MSG(json_array_size(nodes) > 10, "%s: %zu nodes answered", real_files[f].relative,
                  json_array_size(nodes));
        CHECK_STR(api_json_str(json_array_get(nodes, 0), "uri"), figure);
        size_t i;
        json_t *entry;
        size_t compared = 0;
        json_array_foreach(nodes, i, entry)
        {
            const char *uri = api_json_str(entry, "uri");
            char *q = api_escape(uri != NULL ? uri : "");
            char url[2048];
            snprintf(url, sizeof url, "/v1/nodes?uri=%s", q);
            free(q);
            json_t *node = GET_JSON(&s, url);
            if (node == NULL)
                continue;
            double center[3];
            static const char *const axes[] = {"channels.center_point.x.base",
                                               "channels.center_point.y.base",
                                               "channels.center_point.z.base"};
            for (int k = 0; k < 3; k++) {
                json_t *value = api_json_path(node, axes[k]);
                center[k] = json_is_number(value) ? json_number_value(value) : NAN;
            }
            char what[512];
            snprintf(what, sizeof what, "%s position of %s", real_files[f].relative, uri);
            checks_vec_at(json_object_get(entry, "position"), center, 3, 1e-9, what, __FILE__,
                          __LINE__);
            compared++;
            json_decref(node);
        }
        CHECK_INT(compared, json_array_size(nodes));
        json_decref(answer);
        free(figure);
    }
    api_server_cleanup(&s);
}

TEST(realdata_mouth_geograft_gzip_and_plain_twins_agree)
{
    struct api_server s;
    if (!api_start(&s, NULL))
        return;
    char *gz_figure = put_real(&s, &real_files[2]);
    char *plain_figure = put_real(&s, &real_files[3]);
    if (gz_figure != NULL && plain_figure != NULL) {
        json_t *meta = GET_JSON(&s, real_files[2].url);
        CHECK_STR(api_json_str(meta, "encoding"), "gzip");
        json_decref(meta);
        meta = GET_JSON(&s, real_files[3].url);
        CHECK_STR(api_json_str(meta, "encoding"), "plain");
        json_decref(meta);
        json_t *a = figure_at_rest(&s, gz_figure);
        json_t *b = figure_at_rest(&s, plain_figure);
        CHECK_SAME_TRANSFORMS(a, b, "mouth geograft at rest, gzip vs plain");
        json_decref(a);
        json_decref(b);
        /* Posed alike too. */
#define POSE_FORMAT                                                                                \
    "{\"figure\": \"%s\", \"channels\": {\"head?rotation/x\": 20, "                                \
    "\"lowerjaw?rotation/x\": 12.5, \"neck1?rotation/y\": -15, "                                   \
    "\"hip?translation/y\": 3, \"l_eye?rotation/z\": 7}}"
        char request[1024];
        snprintf(request, sizeof request, POSE_FORMAT, gz_figure);
        a = TRANSFORM(&s, request);
        snprintf(request, sizeof request, POSE_FORMAT, plain_figure);
        b = TRANSFORM(&s, request);
        CHECK_INT(json_array_size(json_object_get(a, "unmatched")), 0);
        CHECK_SAME_TRANSFORMS(a, b, "mouth geograft posed, gzip vs plain");
        json_decref(a);
        json_decref(b);
    }
    free(gz_figure);
    free(plain_figure);
    api_server_cleanup(&s);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "api_realdata");
}
