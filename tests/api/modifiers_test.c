/*
 * modifiers_test: modifier_library and formulas through a real dsond: a
 * figure and a separate morph file whose modifiers are parented to it, the
 * file's modifiers paged, one modifier in full, and every kind of bad
 * formula refused with its code and JSON pointer while the stored version
 * stays exactly as it was.
 */
#include <jansson.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "../unit/harness.h"
#include "api_client.h"

#define FIGURE_PATH "/data/dsond/Test/Rig Figure.dsf"
#define FIGURE_URI  "/data/dsond/Test/Rig%20Figure.dsf"
#define FIGURE_URL  "/v1/files" FIGURE_URI
#define MORPH_PATH  "/data/dsond/Test/Morphs/Rig Morphs.dsf"
#define MORPH_URI   "/data/dsond/Test/Morphs/Rig%20Morphs.dsf"
#define MORPH_URL   "/v1/files" MORPH_URI

static json_t *parse(const char *text)
{
    json_error_t error;
    json_t *value = json_loads(text, 0, &error);
    if (value == NULL)
        harness_fail(__FILE__, __LINE__, "test JSON does not parse: %s", error.text);
    return value;
}

static const char figure_text[] =
    "{\"file_version\": \"0.6.0.0\", \"asset_info\": {\"id\": \"" FIGURE_URI "\"},"
    " \"node_library\": ["
    "  {\"id\": \"Fig\", \"type\": \"figure\"},"
    "  {\"id\": \"hip\", \"type\": \"bone\", \"parent\": \"#Fig\"},"
    "  {\"id\": \"l_hand\", \"type\": \"bone\", \"parent\": \"#hip\"}]}";

/* Five modifiers in file order: a shape dial driving two bones (one output
 * twice), a corrective with a spline, a bool gate, an alias, a bare dial on
 * the figure's geometry. */
static const char morph_text[] =
    "{\"file_version\": \"0.6.0.0\", \"asset_info\": {\"id\": \"" MORPH_URI "\"},"
    " \"modifier_library\": ["
    "  {\"id\": \"Shape\", \"name\": \"body_bs_Shape\", \"label\": \"Shape\","
    "   \"parent\": \"" FIGURE_URI "#Fig\","
    "   \"channel\": {\"id\": \"value\", \"type\": \"float\", \"value\": 0, \"current_value\": 0.5,"
    "    \"min\": 0, \"max\": 1, \"clamped\": true},"
    "   \"region\": \"Legs\", \"group\": \"/Actor/Shapes\","
    "   \"morph\": {\"vertex_count\": 4, \"deltas\": {\"count\": 2,"
    "    \"values\": [[0, 0.5, 0, 0], [3, 0, 0.25, 0]]}},"
    "   \"formulas\": ["
    "    {\"output\": \"hip:" FIGURE_URI "#hip?center_point/y\", \"operations\": ["
    "     {\"op\": \"push\", \"url\": \"Fig:#Shape?value\"}, {\"op\": \"push\", \"val\": 2},"
    "     {\"op\": \"mult\"}]},"
    "    {\"output\": \"l_hand:" FIGURE_URI "#l_hand?rotation/x\", \"operations\": ["
    "     {\"op\": \"push\", \"url\": \"Fig:#Shape?value\"}, {\"op\": \"push\", \"val\": 10},"
    "     {\"op\": \"mult\"}]},"
    "    {\"output\": \"l_hand:" FIGURE_URI "#l_hand?rotation/x\", \"stage\": \"mult\","
    "     \"operations\": [{\"op\": \"push\", \"url\": \"Fig:#Gate?value\"}]}]},"
    "  {\"id\": \"Corrective\", \"parent\": \"" FIGURE_URI "#Fig\","
    "   \"channel\": {\"id\": \"value\", \"type\": \"float\", \"value\": 0},"
    "   \"formulas\": ["
    "    {\"output\": \"Fig:#Corrective?value\", \"operations\": ["
    "     {\"op\": \"push\", \"url\": \"l_hand:" FIGURE_URI "#l_hand?rotation/x\"},"
    "     {\"op\": \"push\", \"val\": [0, 0]}, {\"op\": \"push\", \"val\": [90, 1]},"
    "     {\"op\": \"push\", \"val\": 2}, {\"op\": \"spline_linear\"}]}]},"
    "  {\"id\": \"Gate\", \"channel\": {\"id\": \"value\", \"type\": \"bool\", \"value\": true}},"
    "  {\"id\": \"Twist Alias\", \"parent\": \"" FIGURE_URI "#Fig\","
    "   \"channel\": {\"id\": \"value\", \"type\": \"alias\","
    "    \"target_channel\": \"l_hand:" FIGURE_URI "#l_hand?rotation/y\"}},"
    "  {\"id\": \"Geo\", \"parent\": \"#geometry\"}]}";

static void put_json(const struct api_server *s, const char *url, const json_t *doc,
                     struct api_response *r)
{
    char *text = json_dumps(doc, JSON_COMPACT);
    api_put(s, url, text, text != NULL ? strlen(text) : 0, r);
    free(text);
}

/* Starts a server holding the figure and the morph file. */
static bool start_with_rig(struct api_server *s, const char *const *args)
{
    struct api_response r;
    if (!api_start(s, args))
        return false;
    api_put(s, FIGURE_URL, figure_text, strlen(figure_text), &r);
    CHECK_STATUS(r, 201);
    CHECK_INT(api_json_num(r.json, "modifiers"), 0);
    CHECK_INT(api_json_num(r.json, "formulas"), 0);
    api_response_free(&r);
    api_put(s, MORPH_URL, morph_text, strlen(morph_text), &r);
    CHECK_STATUS(r, 201);
    CHECK_INT(api_json_num(r.json, "nodes"), 0);
    CHECK_INT(api_json_num(r.json, "modifiers"), 5);
    CHECK_INT(api_json_num(r.json, "formulas"), 4);
    bool ok = r.status == 201;
    api_response_free(&r);
    return ok;
}

static json_t *get_modifier(const struct api_server *s, const char *uri, long *status)
{
    char *escaped = api_escape(uri);
    char target[1024];
    snprintf(target, sizeof target, "/v1/modifiers?uri=%s", escaped);
    free(escaped);
    struct api_response r;
    api_get(s, target, &r);
    *status = r.status;
    json_t *body = json_incref(r.json);
    api_response_free(&r);
    return body;
}

TEST(a_morph_files_modifiers_page_in_file_order)
{
    struct api_server s;
    if (!start_with_rig(&s, NULL))
        return;
    const char *expected[] = {"Shape", "Corrective", "Gate", "Twist Alias", "Geo"};
    const char *pages[][2] = {{"", "2"}, {"2", "4"}, {"4", NULL}};
    size_t seen = 0;
    for (size_t p = 0; p < 3; p++) {
        char target[512];
        snprintf(target, sizeof target, "%s/modifiers?limit=2&cursor=%s", MORPH_URL, pages[p][0]);
        struct api_response r;
        api_get(&s, target, &r);
        CHECK_STATUS(r, 200);
        CHECK_STR(api_json_str(r.json, "path"), MORPH_PATH);
        CHECK_STR(api_json_str(r.json, "uri"), MORPH_URI);
        json_t *next = json_object_get(r.json, "next");
        if (pages[p][1] == NULL)
            CHECK(json_is_null(next));
        else
            CHECK_STR(json_string_value(next), pages[p][1]);
        size_t i;
        json_t *entry;
        json_array_foreach(json_object_get(r.json, "modifiers"), i, entry)
        {
            CHECK(seen < 5);
            if (seen < 5)
                CHECK_STR(api_json_str(entry, "id"), expected[seen]);
            seen++;
        }
        if (p == 0) {
            json_t *shape = json_array_get(json_object_get(r.json, "modifiers"), 0);
            CHECK_STR(api_json_str(shape, "uri"), MORPH_URI "#Shape");
            CHECK_STR(api_json_str(shape, "name"), "body_bs_Shape");
            CHECK_STR(api_json_str(shape, "parent"), FIGURE_URI "#Fig");
            CHECK_STR(api_json_str(shape, "parent_uri"), FIGURE_URI "#Fig");
            CHECK_STR(api_json_str(shape, "type"), "float");
            CHECK_STR(api_json_str(shape, "region"), "Legs");
            CHECK_STR(api_json_str(shape, "group"), "/Actor/Shapes");
            CHECK_INT(api_json_num(shape, "formula_count"), 3);
        }
        if (p == 2) {
            json_t *geo = json_array_get(json_object_get(r.json, "modifiers"), 0);
            CHECK_STR(api_json_str(geo, "parent_uri"), MORPH_URI "#geometry");
        }
        api_response_free(&r);
    }
    CHECK_INT(seen, 5);

    /* The whole list in one page; the metadata counts the same. */
    struct api_response r;
    api_get(&s, MORPH_URL "/modifiers", &r);
    CHECK_INT(json_array_size(json_object_get(r.json, "modifiers")), 5);
    CHECK(json_is_null(json_object_get(r.json, "next")));
    api_response_free(&r);
    api_get(&s, MORPH_URL, &r);
    CHECK_STATUS(r, 200);
    CHECK_INT(api_json_num(r.json, "modifiers"), 5);
    CHECK_INT(api_json_num(r.json, "formulas"), 4);
    api_response_free(&r);
    /* The figure has none. */
    api_get(&s, FIGURE_URL "/modifiers", &r);
    CHECK_STATUS(r, 200);
    CHECK_INT(json_array_size(json_object_get(r.json, "modifiers")), 0);
    api_response_free(&r);

    api_get(&s, MORPH_URL "/modifiers?limit=0", &r);
    CHECK_PROBLEM_FIELD(r, 400, "invalid-parameter", "limit");
    api_response_free(&r);
    api_get(&s, MORPH_URL "/modifiers?cursor=two", &r);
    CHECK_PROBLEM_FIELD(r, 400, "invalid-parameter", "cursor");
    api_response_free(&r);
    api_get(&s, "/v1/files/data/dsond/Test/Nothing.dsf/modifiers", &r);
    CHECK_STATUS(r, 404);
    CHECK_STR(api_json_str(r.json, "code"), "file-not-found");
    api_response_free(&r);
    api_server_stop(&s);
    api_server_cleanup(&s);
}

TEST(one_modifier_in_full)
{
    struct api_server s;
    long status = 0;
    if (!start_with_rig(&s, NULL))
        return;
    json_t *m = get_modifier(&s, MORPH_PATH "#Shape", &status);
    CHECK_INT(status, 200);
    CHECK_STR(api_json_str(m, "uri"), MORPH_URI "#Shape");
    CHECK_STR(api_json_str(m, "file"), MORPH_PATH);
    CHECK_STR(api_json_str(m, "id"), "Shape");
    CHECK_STR(api_json_str(m, "name"), "body_bs_Shape");
    CHECK_STR(api_json_str(m, "label"), "Shape");
    CHECK_STR(api_json_str(m, "parent"), FIGURE_URI "#Fig");
    CHECK_STR(api_json_str(m, "parent_uri"), FIGURE_URI "#Fig");
    CHECK_STR(api_json_str(m, "region"), "Legs");
    CHECK_STR(api_json_str(m, "group"), "/Actor/Shapes");
    CHECK_INT(api_json_num(m, "delta_count"), 2);
    CHECK_INT(api_json_num(m, "skin_count"), 0);
    json_t *channel = json_object_get(m, "channel");
    CHECK_STR(api_json_str(channel, "id"), "value");
    CHECK_STR(api_json_str(channel, "type"), "float");
    CHECK_NEAR(api_json_num(channel, "value"), 0, 0);
    CHECK_NEAR(api_json_num(channel, "current_value"), 0.5, 0);
    CHECK_NEAR(api_json_num(channel, "min"), 0, 0);
    CHECK_NEAR(api_json_num(channel, "max"), 1, 0);
    CHECK(json_is_true(json_object_get(channel, "clamped")));
    CHECK(json_is_false(json_object_get(channel, "locked")));
    CHECK(json_is_null(json_object_get(channel, "target_channel")));
    /* Deltas are counted, not kept. */
    char *text = json_dumps(m, JSON_COMPACT);
    CHECK(text != NULL && strstr(text, "0.25") == NULL);
    free(text);

    /* Formulas as written (operations verbatim) and as resolved. */
    json_t *written = parse(morph_text);
    json_t *written_formulas = json_object_get(
        json_array_get(json_object_get(written, "modifier_library"), 0), "formulas");
    json_t *formulas = json_object_get(m, "formulas");
    CHECK_INT(json_array_size(formulas), 3);
    for (size_t i = 0; i < json_array_size(formulas) && i < 3; i++) {
        json_t *f = json_array_get(formulas, i), *w = json_array_get(written_formulas, i);
        CHECK_STR(api_json_str(f, "output"), api_json_str(w, "output"));
        CHECK_MSG(json_equal(json_object_get(f, "operations"), json_object_get(w, "operations")),
                  "formula %zu: operations are not as written", i);
        CHECK_STR(api_json_str(f, "stage"), i == 2 ? "mult" : "sum");
    }
    json_t *first = json_array_get(formulas, 0);
    CHECK_STR(api_json_str(first, "output_uri"), "hip:" FIGURE_URI "#hip?center_point/y");
    CHECK_INT(json_array_size(json_object_get(first, "inputs")), 1);
    /* An empty FILE is normalised to the modifier's own file. */
    CHECK_STR(json_string_value(json_array_get(json_object_get(first, "inputs"), 0)),
              "Fig:" MORPH_URI "#Shape?value");
    CHECK_STR(json_string_value(
                  json_array_get(json_object_get(json_array_get(formulas, 2), "inputs"), 0)),
              "Fig:" MORPH_URI "#Gate?value");
    /* Two formulas on l_hand's rotation/x: it is driven once. */
    json_t *drives = json_object_get(m, "drives");
    CHECK_INT(json_array_size(drives), 2);
    CHECK_STR(json_string_value(json_array_get(drives, 0)),
              "hip:" FIGURE_URI "#hip?center_point/y");
    CHECK_STR(json_string_value(json_array_get(drives, 1)),
              "l_hand:" FIGURE_URI "#l_hand?rotation/x");
    json_decref(written);
    json_decref(m);

    m = get_modifier(&s, MORPH_PATH "#Corrective", &status);
    CHECK_INT(status, 200);
    CHECK_STR(json_string_value(json_array_get(json_object_get(m, "drives"), 0)),
              "Fig:" MORPH_URI "#Corrective?value");
    json_decref(m);

    m = get_modifier(&s, MORPH_PATH "#Gate", &status);
    CHECK_INT(status, 200);
    CHECK(json_is_null(json_object_get(m, "parent")));
    CHECK(json_is_null(json_object_get(m, "parent_uri")));
    CHECK_STR(api_json_str(json_object_get(m, "channel"), "type"), "bool");
    CHECK_NEAR(api_json_num(json_object_get(m, "channel"), "value"), 1, 0);
    CHECK_INT(json_array_size(json_object_get(m, "formulas")), 0);
    CHECK_INT(json_array_size(json_object_get(m, "drives")), 0);
    json_decref(m);

    /* An id with a space, percent-encoded in the URI. */
    m = get_modifier(&s, MORPH_URI "#Twist%20Alias", &status);
    CHECK_INT(status, 200);
    channel = json_object_get(m, "channel");
    CHECK_STR(api_json_str(channel, "type"), "alias");
    CHECK_STR(api_json_str(channel, "target_channel"), "l_hand:" FIGURE_URI "#l_hand?rotation/y");
    CHECK_STR(api_json_str(channel, "target_uri"), "l_hand:" FIGURE_URI "#l_hand?rotation/y");
    json_decref(m);

    /* What is not there, and what is not a modifier's URI. */
    struct {
        const char *uri;
        long status;
        const char *code;
    } refused[] = {
        {MORPH_PATH "#shape", 404, "modifier-not-found"}, /* ids match exactly */
        {MORPH_PATH "#hip", 404, "modifier-not-found"},
        {"/data/dsond/Test/Nothing.dsf#Shape", 404, "file-not-found"},
        {MORPH_PATH, 400, "invalid-uri"},
        {"#Shape", 400, "invalid-uri"},
        {MORPH_PATH "#Shape?value", 400, "invalid-uri"},
        {"/data/../x.dsf#Shape", 400, "path-escape"},
    };
    for (size_t i = 0; i < sizeof refused / sizeof refused[0]; i++) {
        json_t *problem = get_modifier(&s, refused[i].uri, &status);
        CHECK_MSG(status == refused[i].status, "%s: %ld", refused[i].uri, status);
        CHECK_STR(api_json_str(problem, "code"), refused[i].code);
        CHECK_STR(api_json_str(problem, "field"), "uri");
        json_decref(problem);
    }
    struct api_response r;
    api_get(&s, "/v1/modifiers", &r);
    CHECK_PROBLEM_FIELD(r, 400, "invalid-parameter", "uri");
    api_response_free(&r);
    api_server_stop(&s);
    api_server_cleanup(&s);
}

TEST(a_morph_may_arrive_before_its_figure_and_go_with_its_file)
{
    struct api_server s;
    long status = 0;
    if (!api_start(&s, NULL))
        return;
    struct api_response r;
    api_put(&s, MORPH_URL, morph_text, strlen(morph_text), &r);
    CHECK_STATUS(r, 201);
    CHECK_INT(api_json_num(r.json, "modifiers"), 5);
    api_response_free(&r);
    json_t *m = get_modifier(&s, MORPH_PATH "#Shape", &status);
    CHECK_INT(status, 200);
    CHECK_STR(api_json_str(m, "parent_uri"), FIGURE_URI "#Fig");
    json_decref(m);
    api_delete(&s, MORPH_URL, &r);
    CHECK_STATUS(r, 200);
    api_response_free(&r);
    m = get_modifier(&s, MORPH_PATH "#Shape", &status);
    CHECK_INT(status, 404);
    CHECK_STR(api_json_str(m, "code"), "file-not-found");
    json_decref(m);
    api_server_stop(&s);
    api_server_cleanup(&s);
}

/* The file's identity and its modifiers as the server has them. */
static char *snapshot(const struct api_server *s)
{
    struct api_response meta, list;
    api_get(s, MORPH_URL, &meta);
    api_get(s, MORPH_URL "/modifiers", &list);
    json_t *both =
        json_pack("{s:O?, s:O?, s:O?, s:O?}", "sha256", json_object_get(meta.json, "sha256"),
                  "generation", json_object_get(meta.json, "generation"), "formulas",
                  json_object_get(meta.json, "formulas"), "modifiers",
                  json_object_get(list.json, "modifiers"));
    char *text = json_dumps(both, JSON_COMPACT | JSON_SORT_KEYS);
    json_decref(both);
    api_response_free(&meta);
    api_response_free(&list);
    return text;
}

/* modifier_library entry `index` of `doc` (borrowed). */
static json_t *modifier_at(json_t *doc, size_t index)
{
    return json_array_get(json_object_get(doc, "modifier_library"), index);
}

/* Formula `index` of that entry (borrowed). */
static json_t *formula_at(json_t *doc, size_t modifier, size_t index)
{
    return json_array_get(json_object_get(modifier_at(doc, modifier), "formulas"), index);
}

/* The morph with its Corrective's one formula's operations replaced. */
static json_t *with_operations(const char *operations)
{
    json_t *doc = parse(morph_text);
    json_object_set_new(formula_at(doc, 1, 0), "operations", parse(operations));
    return doc;
}

TEST(bad_formulas_are_refused_and_change_nothing)
{
    struct api_server s;
    if (!start_with_rig(&s, NULL))
        return;
    char *before = snapshot(&s);
    CHECK(before != NULL && strstr(before, "\"generation\":1") != NULL);
#define CORRECTIVE "/modifier_library/1/formulas/0"
    struct {
        const char *what;
        const char *operations;
        const char *code;
        const char *field;
    } cases[] = {
        {"an unknown operation", "[{\"op\": \"push\", \"val\": 2}, {\"op\": \"pow\"}]",
         "unknown-formula-operation", CORRECTIVE "/operations/1"},
        {"a push without url or val", "[{\"op\": \"push\"}]", "invalid-formula-push",
         CORRECTIVE "/operations/0"},
        {"a stack that underflows",
         "[{\"op\": \"push\", \"val\": 2}, {\"op\": \"push\", \"val\": 3}, {\"op\": \"add\"},"
         " {\"op\": \"mult\"}]",
         "formula-stack-underflow", CORRECTIVE "/operations/3"},
        {"two values left", "[{\"op\": \"push\", \"val\": 2}, {\"op\": \"push\", \"val\": 3}]",
         "formula-stack-result", CORRECTIVE "/operations"},
        {"a spline whose count does not match its knots",
         "[{\"op\": \"push\", \"url\": \"Fig:#Shape?value\"}, {\"op\": \"push\", \"val\": [0, 0]},"
         " {\"op\": \"push\", \"val\": [1, 1]}, {\"op\": \"push\", \"val\": 3},"
         " {\"op\": \"spline_linear\"}]",
         "invalid-formula-spline", CORRECTIVE "/operations/4"},
        {"an unparseable URL", "[{\"op\": \"push\", \"url\": \"Fig:Shape?value\"}]",
         "invalid-formula-url", CORRECTIVE "/operations/0"},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        json_t *bad = with_operations(cases[i].operations);
        struct api_response r;
        put_json(&s, MORPH_URL, bad, &r);
        CHECK_MSG(r.status == 422, "%s: %s", cases[i].what, api_describe(&r));
        CHECK_PROBLEM_FIELD(r, 422, cases[i].code, cases[i].field);
        api_response_free(&r);
        json_decref(bad);
        char *after = snapshot(&s);
        CHECK_MSG(before != NULL && after != NULL && strcmp(before, after) == 0,
                  "%s changed the file:\n%s\n%s", cases[i].what, before, after);
        free(after);
    }

    /* A bad output, a bad alias target, modifier ids: refused just the same. */
    json_t *variants[4];
    for (size_t i = 0; i < 4; i++)
        variants[i] = parse(morph_text);
    json_object_set_new(formula_at(variants[0], 0, 2), "output", json_string("no asset here"));
    json_object_set_new(json_object_get(modifier_at(variants[1], 3), "channel"), "target_channel",
                        json_string("l_hand:" FIGURE_URI));
    json_object_del(modifier_at(variants[2], 4), "id");
    json_object_set_new(modifier_at(variants[3], 4), "id", json_string("Gate"));
    const char *codes[][2] = {{"invalid-formula-url", "/modifier_library/0/formulas/2/output"},
                              {"invalid-formula-url", "/modifier_library/3/channel/target_channel"},
                              {"modifier-missing-id", "/modifier_library/4"},
                              {"duplicate-modifier-id", "/modifier_library/4/id"}};
    for (size_t i = 0; i < 4; i++) {
        struct api_response r;
        put_json(&s, MORPH_URL, variants[i], &r);
        CHECK_PROBLEM_FIELD(r, 422, codes[i][0], codes[i][1]);
        api_response_free(&r);
        json_decref(variants[i]);
        char *after = snapshot(&s);
        CHECK_MSG(before != NULL && after != NULL && strcmp(before, after) == 0,
                  "%s changed the file", codes[i][0]);
        free(after);
    }
    free(before);
    api_server_stop(&s);
    api_server_cleanup(&s);
}

TEST(formulas_per_file_is_a_limit)
{
    const char *args[] = {"--max-formulas-per-file", "3", NULL};
    struct api_server s;
    if (!api_start(&s, args))
        return;
    struct api_response r;
    api_put(&s, FIGURE_URL, figure_text, strlen(figure_text), &r);
    CHECK_STATUS(r, 201);
    api_response_free(&r);
    api_put(&s, MORPH_URL, morph_text, strlen(morph_text), &r);
    CHECK_PROBLEM_FIELD(r, 413, "too-many-formulas", "/modifier_library/1/formulas");
    api_response_free(&r);
    api_get(&s, MORPH_URL, &r);
    CHECK_STATUS(r, 404);
    api_response_free(&r);
    api_server_stop(&s);
    api_server_cleanup(&s);
}

int main(int argc, char **argv)
{
    return harness_main(argc, argv, "modifiers");
}
