/*
 * openapi_test: schema/openapi.yaml against a real dsond.
 *
 * The document is JSON (the JSON subset of YAML 1.2, see its x-format-note),
 * read with jansson. Nothing about the API is written here: routes come from
 * server/http.c's route table (parsed from its source text), problem codes
 * from the README's Errors table and the sources, and every request, status
 * and answer from the document itself.
 *
 *   route_table_is_documented       every {pattern, method, name} of `routes[]`
 *                                   is a path+method of the document
 *   documented_operations_exist     every path+method of the document reaches a
 *                                   route (not 404 route-not-found, not 405)
 *   problem_codes_are_documented    README Errors codes, core header codes and the
 *                                   server's own codes are in ProblemCode, and
 *                                   every ProblemCode is in the sources
 *   examples_are_consistent         every operation has examples; every request
 *                                   example has a response example of its name;
 *                                   examples validate against their own schemas
 *   examples_succeed                each response example is a request (the
 *                                   parameters and body examples of its name, path
 *                                   templates filled in) sent to a dsond holding
 *                                   the demo figure, its morphs and scene: the status,
 *                                   content type, problem code and documented
 *                                   headers are as documented and the body
 *                                   validates against the response schema
 *   writes_need_the_documented_token  operations with bearer security answer the
 *                                   documented 401 without it and 403 with a wrong one
 *   etags_answer_304                operations documenting 304 answer it to
 *                                   If-None-Match with their own ETag
 *   options_allow_the_documented_methods  OPTIONS on every documented path answers
 *                                   204 with an Allow that has its documented methods
 *                                   (exactly them, HEAD and OPTIONS added, for a path
 *                                   without templates)
 *   compressed_answers_are_documented_answers  every 200 example of a GET, asked
 *                                   for gzip: Vary, gzip past 1 KiB, and the inflated
 *                                   body fits the schema
 *
 * The servers run with an (empty) content root and a token file, as deployed.
 */
#define _GNU_SOURCE
#include <ctype.h>
#include <curl/curl.h>
#include <dirent.h>
#include <errno.h>
#include <jansson.h>
#include <math.h>
#include <regex.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <unistd.h>

#include "../unit/harness.h"
#include "api_client.h"

/* $DSOND_OPENAPI, or schema/openapi.yaml; externalValue paths are relative to its folder. */
#define DOCUMENT     document_path()
#define ROUTE_SOURCE "server/http.c"
#define DEMO_FILE    "deploy/demo/DemoFigure.dsf"
#define DEMO_URL     "/v1/files/data/dsond/Demo/DemoFigure.dsf"
#define MORPHS_FILE  "deploy/demo/DemoMorphs.dsf"
#define MORPHS_URL   "/v1/files/data/dsond/Demo/Morphs/DemoMorphs.dsf"
#define SCENE_FILE   "deploy/demo/DemoScene.duf"
#define SCENE_URL    "/v1/files/Scenes/dsond/DemoScene.duf"
#define SERVER_FILES 3 /* what start_server puts */
#define TOKEN        "openapi-test-token-8c1f"

static const char *const methods[] = {"get",  "put",     "post",  "delete", "patch",
                                      "head", "options", "trace", NULL};

/* ------------------------------------------------------------------ small helpers */

static const char *document_path(void)
{
    const char *path = getenv("DSOND_OPENAPI");
    return path != NULL && path[0] != '\0' ? path : "schema/openapi.yaml";
}

struct strings {
    char **items;
    size_t count;
};

static void strings_add(struct strings *list, const char *text, size_t len)
{
    for (size_t i = 0; i < list->count; i++)
        if (strlen(list->items[i]) == len && strncmp(list->items[i], text, len) == 0)
            return;
    list->items = realloc(list->items, (list->count + 1) * sizeof *list->items);
    list->items[list->count++] = strndup(text, len);
}

static bool strings_has(const struct strings *list, const char *text)
{
    for (size_t i = 0; i < list->count; i++)
        if (strcmp(list->items[i], text) == 0)
            return true;
    return false;
}

static void strings_free(struct strings *list)
{
    for (size_t i = 0; i < list->count; i++)
        free(list->items[i]);
    free(list->items);
    memset(list, 0, sizeof *list);
}

static json_t *load_document(void)
{
    json_error_t error;
    json_t *doc = json_load_file(DOCUMENT, JSON_REJECT_DUPLICATES, &error);
    CHECK_MSG(doc != NULL, "%s is not JSON (line %d, column %d): %s", DOCUMENT, error.line,
              error.column, error.text);
    return doc;
}

/* Follows a local "$ref" ("#/components/schemas/X") until the node is not a reference. */
static json_t *deref(json_t *doc, json_t *node)
{
    for (int hops = 0; node != NULL && hops < 32; hops++) {
        const char *ref = json_string_value(json_object_get(node, "$ref"));
        if (ref == NULL)
            return node;
        if (strncmp(ref, "#/", 2) != 0) {
            harness_fail(__FILE__, __LINE__, "only local references are used: %s", ref);
            return NULL;
        }
        json_t *at = doc;
        char *copy = strdup(ref + 2), *save = NULL;
        for (char *part = strtok_r(copy, "/", &save); part != NULL && at != NULL;
             part = strtok_r(NULL, "/", &save)) {
            char key[256];
            size_t k = 0;
            for (const char *p = part; *p && k + 1 < sizeof key; p++) {
                if (p[0] == '~' && p[1] == '1') {
                    key[k++] = '/';
                    p++;
                } else if (p[0] == '~' && p[1] == '0') {
                    key[k++] = '~';
                    p++;
                } else {
                    key[k++] = *p;
                }
            }
            key[k] = '\0';
            at = json_object_get(at, key);
        }
        free(copy);
        if (at == NULL) {
            harness_fail(__FILE__, __LINE__, "dangling reference %s", ref);
            return NULL;
        }
        node = at;
    }
    return node;
}

static char *read_text(const char *path)
{
    char *text = harness_read_file(path, NULL);
    if (text == NULL)
        harness_fail(__FILE__, __LINE__, "cannot read %s", path);
    return text;
}

/* ------------------------------------------------------------------ a JSON Schema subset */

/*
 * Validates `value` against `schema` (2020-12 keywords the document uses:
 * $ref, type, const, enum, properties, required, additionalProperties,
 * items, minItems, maxItems, minimum, maximum, pattern, allOf, anyOf,
 * oneOf). Returns 0, or -1 with the first mismatch in `why` at `where`.
 */
static int validate(json_t *doc, json_t *schema, json_t *value, const char *where, char *why,
                    size_t size);

static bool has_type(json_t *value, const char *type)
{
    if (strcmp(type, "null") == 0)
        return json_is_null(value);
    if (strcmp(type, "boolean") == 0)
        return json_is_boolean(value);
    if (strcmp(type, "object") == 0)
        return json_is_object(value);
    if (strcmp(type, "array") == 0)
        return json_is_array(value);
    if (strcmp(type, "string") == 0)
        return json_is_string(value);
    if (strcmp(type, "number") == 0)
        return json_is_number(value);
    if (strcmp(type, "integer") == 0)
        return json_is_integer(value) ||
               (json_is_real(value) && json_real_value(value) == floor(json_real_value(value)));
    return false;
}

static int mismatch(char *why, size_t size, const char *where, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

static int mismatch(char *why, size_t size, const char *where, const char *fmt, ...)
{
    char text[400];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(text, sizeof text, fmt, ap);
    va_end(ap);
    snprintf(why, size, "at %s: %s", where[0] != '\0' ? where : "/", text);
    return -1;
}

static int validate(json_t *doc, json_t *schema, json_t *value, const char *where, char *why,
                    size_t size)
{
    schema = deref(doc, schema);
    if (schema == NULL)
        return mismatch(why, size, where, "no schema");
    if (json_is_true(schema))
        return 0;
    if (json_is_false(schema))
        return mismatch(why, size, where, "nothing is allowed here");
    json_t *type = json_object_get(schema, "type");
    if (json_is_string(type) && !has_type(value, json_string_value(type)))
        return mismatch(why, size, where, "expected %s", json_string_value(type));
    if (json_is_array(type)) {
        bool any = false;
        size_t i;
        json_t *t;
        json_array_foreach(type, i, t) any = any || has_type(value, json_string_value(t));
        if (!any)
            return mismatch(why, size, where, "not of any of the types listed");
    }
    json_t *constant = json_object_get(schema, "const");
    if (constant != NULL && !json_equal(constant, value))
        return mismatch(why, size, where, "not the constant the schema gives");
    json_t *choices = json_object_get(schema, "enum");
    if (choices != NULL) {
        bool found = false;
        size_t i;
        json_t *c;
        json_array_foreach(choices, i, c) found = found || json_equal(c, value);
        if (!found) {
            char *text = json_dumps(value, JSON_ENCODE_ANY);
            int rc = mismatch(why, size, where, "%.100s is not in the enum", text);
            free(text);
            return rc;
        }
    }
    if (json_is_number(value)) {
        json_t *min = json_object_get(schema, "minimum"), *max = json_object_get(schema, "maximum");
        if (min != NULL && json_number_value(value) < json_number_value(min))
            return mismatch(why, size, where, "below the minimum");
        if (max != NULL && json_number_value(value) > json_number_value(max))
            return mismatch(why, size, where, "above the maximum");
    }
    const char *pattern = json_string_value(json_object_get(schema, "pattern"));
    if (pattern != NULL && json_is_string(value)) {
        regex_t re;
        if (regcomp(&re, pattern, REG_EXTENDED | REG_NOSUB) != 0)
            return mismatch(why, size, where, "pattern %s does not compile", pattern);
        int rc = regexec(&re, json_string_value(value), 0, NULL, 0);
        regfree(&re);
        if (rc != 0)
            return mismatch(why, size, where, "\"%.100s\" does not match %s",
                            json_string_value(value), pattern);
    }
    if (json_is_object(value)) {
        json_t *required = json_object_get(schema, "required");
        size_t i;
        json_t *name;
        json_array_foreach(required, i, name)
        {
            if (json_object_get(value, json_string_value(name)) == NULL)
                return mismatch(why, size, where, "member \"%s\" is missing",
                                json_string_value(name));
        }
        json_t *properties = json_object_get(schema, "properties");
        json_t *additional = json_object_get(schema, "additionalProperties");
        const char *key;
        json_t *member;
        json_object_foreach(value, key, member)
        {
            char at[512];
            snprintf(at, sizeof at, "%s/%s", where, key);
            json_t *sub = json_object_get(properties, key);
            if (sub == NULL)
                sub = additional;
            if (sub != NULL && validate(doc, sub, member, at, why, size) != 0)
                return -1;
        }
    }
    if (json_is_array(value)) {
        json_t *min = json_object_get(schema, "minItems"),
               *max = json_object_get(schema, "maxItems");
        if (min != NULL && json_array_size(value) < (size_t)json_integer_value(min))
            return mismatch(why, size, where, "fewer than %lld items",
                            (long long)json_integer_value(min));
        if (max != NULL && json_array_size(value) > (size_t)json_integer_value(max))
            return mismatch(why, size, where, "more than %lld items",
                            (long long)json_integer_value(max));
        json_t *items = json_object_get(schema, "items");
        size_t i;
        json_t *item;
        json_array_foreach(value, i, item)
        {
            char at[512];
            snprintf(at, sizeof at, "%s/%zu", where, i);
            if (items != NULL && validate(doc, items, item, at, why, size) != 0)
                return -1;
        }
    }
    json_t *all = json_object_get(schema, "allOf");
    size_t i;
    json_t *sub;
    json_array_foreach(all, i, sub)
    {
        if (validate(doc, sub, value, where, why, size) != 0)
            return -1;
    }
    json_t *any = json_object_get(schema, "anyOf"), *one = json_object_get(schema, "oneOf");
    if (any != NULL || one != NULL) {
        json_t *list = any != NULL ? any : one;
        size_t matched = 0;
        char ignored[512];
        json_array_foreach(list, i, sub) matched +=
            validate(doc, sub, value, where, ignored, sizeof ignored) == 0;
        if (matched == 0 || (one != NULL && matched != 1))
            return mismatch(why, size, where, "%zu of the %s alternatives match", matched,
                            any != NULL ? "anyOf" : "oneOf");
    }
    return 0;
}

/* ------------------------------------------------------------------ the route table */

struct route {
    char pattern[128], method[16], name[128];
};

/* The entries of `static const struct route routes[] = {...};` in server/http.c. */
static size_t parse_routes(struct route *out, size_t max)
{
    char *text = read_text(ROUTE_SOURCE);
    if (text == NULL)
        return 0;
    size_t count = 0;
    const char *at = strstr(text, "static const struct route routes[]");
    CHECK_MSG(at != NULL, "%s has no `static const struct route routes[]`", ROUTE_SOURCE);
    if (at != NULL)
        at = strchr(at, '=');
    if (at != NULL)
        at = strchr(at, '{');
    int depth = 0;
    char strings[3][128];
    int string_count = 0;
    for (const char *p = at; p != NULL && *p != '\0'; p++) {
        if (p[0] == '/' && p[1] == '*') {
            const char *end = strstr(p + 2, "*/");
            if (end == NULL)
                break;
            p = end + 1;
        } else if (p[0] == '/' && p[1] == '/') {
            while (*p != '\0' && *p != '\n')
                p++;
        } else if (*p == '"') {
            const char *start = ++p;
            while (*p != '\0' && *p != '"')
                p += p[0] == '\\' && p[1] != '\0' ? 2 : 1;
            if (depth == 2 && string_count < 3)
                snprintf(strings[string_count++], sizeof strings[0], "%.*s", (int)(p - start),
                         start);
        } else if (*p == '{') {
            if (++depth == 2)
                string_count = 0;
        } else if (*p == '}') {
            if (depth == 2) {
                CHECK_MSG(string_count == 3, "a route entry without pattern, method and name");
                if (string_count == 3 && count < max) {
                    snprintf(out[count].pattern, sizeof out[count].pattern, "%s", strings[0]);
                    snprintf(out[count].method, sizeof out[count].method, "%s", strings[1]);
                    snprintf(out[count].name, sizeof out[count].name, "%s", strings[2]);
                    count++;
                }
            }
            if (--depth == 0)
                break;
        }
    }
    free(text);
    CHECK_MSG(count > 0, "no route found in %s", ROUTE_SOURCE);
    return count;
}

static void lower(char *out, const char *in, size_t size)
{
    size_t i = 0;
    for (; in[i] != '\0' && i + 1 < size; i++)
        out[i] = (char)tolower((unsigned char)in[i]);
    out[i] = '\0';
}

/* ------------------------------------------------------------------ requests from the document */

struct request {
    char method[16];
    char target[4096]; /* path and query, percent-encoded */
    struct strings headers;
    char *body;
    size_t body_len;
};

static void request_free(struct request *r)
{
    strings_free(&r->headers);
    free(r->body);
    memset(r, 0, sizeof *r);
}

/* Percent-encodes all but RFC 3986's unreserved characters (and '/' when `keep_slash`). */
static void encode(char *out, size_t size, const char *in, bool keep_slash)
{
    size_t o = 0;
    for (const unsigned char *p = (const unsigned char *)in; *p != '\0' && o + 4 < size; p++) {
        if (isalnum(*p) || *p == '-' || *p == '.' || *p == '_' || *p == '~' ||
            (keep_slash && *p == '/'))
            out[o++] = (char)*p;
        else
            o += (size_t)snprintf(out + o, size - o, "%%%02X", *p);
    }
    out[o] = '\0';
}

/* A parameter value as text: strings as they are, numbers shortest, booleans true/false. */
static void scalar_text(json_t *value, char *out, size_t size)
{
    if (json_is_string(value))
        snprintf(out, size, "%s", json_string_value(value));
    else if (json_is_integer(value))
        snprintf(out, size, "%lld", (long long)json_integer_value(value));
    else if (json_is_real(value))
        snprintf(out, size, "%.17g", json_real_value(value));
    else if (json_is_true(value))
        snprintf(out, size, "true");
    else if (json_is_false(value))
        snprintf(out, size, "false");
    else
        snprintf(out, size, "null");
}

static void append_query(char *target, size_t size, const char *name, const char *value)
{
    char name_enc[1024], value_enc[2048];
    encode(name_enc, sizeof name_enc, name, false);
    encode(value_enc, sizeof value_enc, value, false);
    size_t len = strlen(target);
    snprintf(target + len, size - len, "%s%s=%s", strchr(target, '?') ? "&" : "?", name_enc,
             value_enc);
}

/* The named example's value of a parameter, or NULL. */
static json_t *parameter_example(json_t *parameter, const char *name)
{
    json_t *example = json_object_get(json_object_get(parameter, "examples"), name);
    return json_object_get(example, "value");
}

/*
 * The request of example `name` of operation (path, method): the path
 * templates, query and header parameters from the parameter examples of
 * that name (form style, exploded), the body from the request body example
 * of that name. Returns 0, or -1 after recording why.
 */
static int build_request(json_t *doc, const char *path, const char *method, json_t *operation,
                         const char *name, struct request *out)
{
    memset(out, 0, sizeof *out);
    snprintf(out->method, sizeof out->method, "%s", method);
    for (char *c = out->method; *c; c++)
        *c = (char)toupper((unsigned char)*c);
    /* Path: templates replaced by their example of this name (or the first one). */
    json_t *parameters = json_object_get(operation, "parameters");
    char built[4096] = "";
    size_t b = 0;
    for (const char *p = path; *p != '\0' && b + 1 < sizeof built;) {
        if (*p != '{') {
            built[b++] = *p++;
            continue;
        }
        const char *close = strchr(p, '}');
        if (close == NULL)
            break;
        char template[128];
        snprintf(template, sizeof template, "%.*s", (int)(close - p - 1), p + 1);
        json_t *value = NULL;
        size_t i;
        json_t *parameter;
        json_array_foreach(parameters, i, parameter)
        {
            parameter = deref(doc, parameter);
            const char *in = json_string_value(json_object_get(parameter, "in"));
            const char *pname = json_string_value(json_object_get(parameter, "name"));
            if (in == NULL || pname == NULL || strcmp(in, "path") != 0 || strcmp(pname, template))
                continue;
            value = parameter_example(parameter, name);
            if (value == NULL) { /* any example will do to reach the route */
                const char *key;
                json_t *example;
                json_object_foreach(json_object_get(parameter, "examples"), key, example)
                {
                    value = json_object_get(example, "value");
                    break;
                }
            }
        }
        if (value == NULL) {
            harness_fail(__FILE__, __LINE__, "%s %s: no example for the path parameter {%s}",
                         method, path, template);
            return -1;
        }
        char text[1024], encoded[3072];
        scalar_text(value, text, sizeof text);
        encode(encoded, sizeof encoded, text, true);
        b += (size_t)snprintf(built + b, sizeof built - b, "%s", encoded);
        p = close + 1;
    }
    built[b < sizeof built ? b : sizeof built - 1] = '\0';
    snprintf(out->target, sizeof out->target, "%s", built);

    size_t i;
    json_t *parameter;
    json_array_foreach(parameters, i, parameter)
    {
        parameter = deref(doc, parameter);
        const char *in = json_string_value(json_object_get(parameter, "in"));
        const char *pname = json_string_value(json_object_get(parameter, "name"));
        json_t *value = parameter_example(parameter, name);
        if (in == NULL || pname == NULL || value == NULL || strcmp(in, "path") == 0)
            continue;
        const char *style = json_string_value(json_object_get(parameter, "style"));
        json_t *explode = json_object_get(parameter, "explode");
        if ((style != NULL && strcmp(style, "form") != 0 && strcmp(in, "query") == 0) ||
            json_is_false(explode)) {
            harness_fail(__FILE__, __LINE__, "%s: only exploded form parameters are used", pname);
            return -1;
        }
        char text[2048];
        if (strcmp(in, "header") == 0) {
            char line[2300];
            scalar_text(value, text, sizeof text);
            snprintf(line, sizeof line, "%s: %s", pname, text);
            strings_add(&out->headers, line, strlen(line));
        } else if (strcmp(in, "query") == 0 && json_is_object(value)) {
            const char *key;
            json_t *member;
            json_object_foreach(value, key, member)
            {
                scalar_text(member, text, sizeof text);
                append_query(out->target, sizeof out->target, key, text);
            }
        } else if (strcmp(in, "query") == 0 && json_is_array(value)) {
            size_t j;
            json_t *item;
            json_array_foreach(value, j, item)
            {
                scalar_text(item, text, sizeof text);
                append_query(out->target, sizeof out->target, pname, text);
            }
        } else if (strcmp(in, "query") == 0) {
            scalar_text(value, text, sizeof text);
            append_query(out->target, sizeof out->target, pname, text);
        }
    }

    json_t *body = deref(doc, json_object_get(operation, "requestBody"));
    const char *type;
    json_t *media;
    json_object_foreach(json_object_get(body, "content"), type, media)
    {
        json_t *example = json_object_get(json_object_get(media, "examples"), name);
        if (example == NULL)
            continue;
        json_t *value = json_object_get(example, "value");
        const char *external = json_string_value(json_object_get(example, "externalValue"));
        char line[300];
        snprintf(line, sizeof line, "Content-Type: %s", type);
        strings_add(&out->headers, line, strlen(line));
        if (external != NULL) {
            char file[1024];
            const char *slash = strrchr(DOCUMENT, '/');
            snprintf(file, sizeof file, "%.*s%s", slash != NULL ? (int)(slash - DOCUMENT + 1) : 0,
                     DOCUMENT, external);
            out->body = harness_read_file(file, &out->body_len);
            if (out->body == NULL) {
                harness_fail(__FILE__, __LINE__, "example %s: cannot read externalValue %s", name,
                             file);
                return -1;
            }
        } else if (json_is_string(value) && strncmp(type, "application/json", 16) != 0) {
            out->body = strdup(json_string_value(value));
            out->body_len = strlen(out->body);
        } else {
            out->body = json_dumps(value, JSON_COMPACT | JSON_ENCODE_ANY);
            out->body_len = out->body != NULL ? strlen(out->body) : 0;
        }
        break;
    }
    return 0;
}

/* Whether the operation (or the document) asks for the bearer token. */
static bool needs_token(json_t *doc, json_t *operation)
{
    json_t *security = json_object_get(operation, "security");
    if (security == NULL)
        security = json_object_get(doc, "security");
    size_t i;
    json_t *requirement;
    json_array_foreach(security, i, requirement)
    {
        if (json_object_size(requirement) == 0)
            return false; /* {} : anonymous allowed */
    }
    const char *scheme;
    json_t *ignored;
    json_array_foreach(security, i, requirement)
    {
        json_object_foreach(requirement, scheme, ignored)
        {
            json_t *definition = json_object_get(
                json_object_get(json_object_get(doc, "components"), "securitySchemes"), scheme);
            const char *kind = json_string_value(json_object_get(definition, "scheme"));
            if (kind != NULL && strcasecmp(kind, "bearer") == 0)
                return true;
        }
    }
    return false;
}

/* ------------------------------------------------------------------ HTTP */

struct answer {
    long status;
    char *headers; /* raw header lines */
    size_t headers_len;
    char *body;
    size_t body_len;
    json_t *json;
    char error[CURL_ERROR_SIZE];
};

static size_t collect(char *data, size_t size, size_t count, void *context)
{
    char **buffer = context;
    size_t len = *buffer != NULL ? strlen(*buffer) : 0, add = size * count;
    char *bigger = realloc(*buffer, len + add + 1);
    if (bigger == NULL)
        return 0;
    memcpy(bigger + len, data, add);
    bigger[len + add] = '\0';
    *buffer = bigger;
    return add;
}

struct body_buffer {
    char *data;
    size_t len;
};

static size_t collect_body(char *data, size_t size, size_t count, void *context)
{
    struct body_buffer *buffer = context;
    size_t add = size * count;
    char *bigger = realloc(buffer->data, buffer->len + add + 1);
    if (bigger == NULL)
        return 0;
    memcpy(bigger + buffer->len, data, add);
    buffer->len += add;
    bigger[buffer->len] = '\0';
    buffer->data = bigger;
    return add;
}

/* The value of response header `name` (case-insensitive) into `out`; false when absent. */
static bool header_value(const struct answer *a, const char *name, char *out, size_t size)
{
    size_t len = strlen(name);
    for (const char *line = a->headers; line != NULL && *line != '\0';) {
        const char *end = strchr(line, '\n');
        if (strncasecmp(line, name, len) == 0 && line[len] == ':') {
            const char *v = line + len + 1;
            while (*v == ' ' || *v == '\t')
                v++;
            size_t n = (size_t)((end != NULL ? end : v + strlen(v)) - v);
            while (n > 0 && (v[n - 1] == '\r' || v[n - 1] == ' '))
                n--;
            snprintf(out, size, "%.*s", (int)n, v);
            return true;
        }
        line = end != NULL ? end + 1 : NULL;
    }
    return false;
}

/* When set, send_request asks for gzip and libcurl inflates what comes. */
static bool accept_gzip;

static int send_request(const struct api_server *server, const struct request *r,
                        const char *extra_header, struct answer *out)
{
    memset(out, 0, sizeof *out);
    CURL *curl = curl_easy_init();
    if (curl == NULL)
        return -1;
    char url[4200];
    snprintf(url, sizeof url, "http://127.0.0.1:%d%s", server->port, r->target);
    struct curl_slist *list = curl_slist_append(NULL, "Expect:");
    for (size_t i = 0; i < r->headers.count; i++)
        list = curl_slist_append(list, r->headers.items[i]);
    if (extra_header != NULL)
        list = curl_slist_append(list, extra_header);
    struct body_buffer body = {NULL, 0};
    curl_easy_setopt(curl, CURLOPT_URL, url);
    curl_easy_setopt(curl, CURLOPT_NOSIGNAL, 1L);
    curl_easy_setopt(curl, CURLOPT_PATH_AS_IS, 1L);
    curl_easy_setopt(curl, CURLOPT_PROXY, "");
    curl_easy_setopt(curl, CURLOPT_TIMEOUT, 30L);
    curl_easy_setopt(curl, CURLOPT_HTTPHEADER, list);
    curl_easy_setopt(curl, CURLOPT_HEADERFUNCTION, collect);
    curl_easy_setopt(curl, CURLOPT_HEADERDATA, &out->headers);
    curl_easy_setopt(curl, CURLOPT_WRITEFUNCTION, collect_body);
    curl_easy_setopt(curl, CURLOPT_WRITEDATA, &body);
    curl_easy_setopt(curl, CURLOPT_ERRORBUFFER, out->error);
    if (accept_gzip)
        curl_easy_setopt(curl, CURLOPT_ACCEPT_ENCODING, "gzip");
    if (strcmp(r->method, "HEAD") == 0)
        curl_easy_setopt(curl, CURLOPT_NOBODY, 1L);
    else
        curl_easy_setopt(curl, CURLOPT_CUSTOMREQUEST, r->method);
    if (r->body != NULL) {
        curl_easy_setopt(curl, CURLOPT_POSTFIELDS, r->body);
        curl_easy_setopt(curl, CURLOPT_POSTFIELDSIZE_LARGE, (curl_off_t)r->body_len);
    }
    CURLcode rc = curl_easy_perform(curl);
    if (rc == CURLE_OK)
        curl_easy_getinfo(curl, CURLINFO_RESPONSE_CODE, &out->status);
    curl_slist_free_all(list);
    curl_easy_cleanup(curl);
    out->body = body.data != NULL ? body.data : strdup("");
    out->body_len = body.len;
    if (out->body_len > 0)
        out->json = json_loadb(out->body, out->body_len, 0, NULL);
    return rc == CURLE_OK ? 0 : -1;
}

static void answer_free(struct answer *a)
{
    free(a->headers);
    free(a->body);
    json_decref(a->json);
    memset(a, 0, sizeof *a);
}

static const char *answer_code(const struct answer *a)
{
    const char *code = json_string_value(json_object_get(a->json, "code"));
    return code != NULL ? code : "";
}

/* ------------------------------------------------------------------ servers */

struct setup {
    char dir[256];
    char root[320];
    char token_file[320];
};

/* A temporary content root (empty) and token file, shared by the servers of one test. */
static int setup_make(struct setup *s)
{
    const char *tmp = getenv("TMPDIR");
    snprintf(s->dir, sizeof s->dir, "%s/dsond-openapi-XXXXXX",
             tmp != NULL && tmp[0] != '\0' ? tmp : "/tmp");
    if (mkdtemp(s->dir) == NULL) {
        harness_fail(__FILE__, __LINE__, "mkdtemp: %s", strerror(errno));
        return -1;
    }
    snprintf(s->root, sizeof s->root, "%s/content", s->dir);
    snprintf(s->token_file, sizeof s->token_file, "%s/token", s->dir);
    mkdir(s->root, 0700);
    FILE *f = fopen(s->token_file, "w");
    if (f == NULL)
        return -1;
    fprintf(f, "%s\n", TOKEN);
    fclose(f);
    return 0;
}

static void setup_remove(struct setup *s)
{
    unlink(s->token_file);
    rmdir(s->root);
    rmdir(s->dir);
}

/* PUTs the repository file `file` at `url`; 0 when it was created. */
static int put_file(const struct api_server *server, const char *file, const char *url)
{
    size_t len = 0;
    char *data = harness_read_file(file, &len);
    if (data == NULL) {
        harness_fail(__FILE__, __LINE__, "cannot read %s", file);
        return -1;
    }
    struct request put = {.method = "PUT", .body = data, .body_len = len};
    snprintf(put.target, sizeof put.target, "%s", url);
    struct answer a;
    /* Named, since libcurl would label the body a form, which writes refuse. */
    strings_add(&put.headers, "Content-Type: application/octet-stream",
                strlen("Content-Type: application/octet-stream"));
    send_request(server, &put, "Authorization: Bearer " TOKEN, &a);
    CHECK_MSG(a.status == 201, "PUT %s: %ld %s", file, a.status, a.body);
    int rc = a.status == 201 ? 0 : -1;
    answer_free(&a);
    request_free(&put);
    return rc;
}

/* A dsond with the demo figure, its morphs and its scene, as the document's examples expect. */
static int start_server(const struct setup *s, struct api_server *server)
{
    const char *args[] = {"--content-root", s->root, "--token-file", s->token_file, NULL};
    if (api_server_start(server, args) != 0)
        return -1;
    if (put_file(server, DEMO_FILE, DEMO_URL) != 0 ||
        put_file(server, MORPHS_FILE, MORPHS_URL) != 0 ||
        put_file(server, SCENE_FILE, SCENE_URL) != 0)
        return -1;
    return 0;
}

static void stop_server(struct api_server *server)
{
    api_server_stop(server);
    api_server_cleanup(server);
}

/* ------------------------------------------------------------------ walking the document */

typedef void (*operation_fn)(json_t *doc, const char *path, const char *method, json_t *operation,
                             void *context);

static size_t for_each_operation(json_t *doc, operation_fn fn, void *context)
{
    size_t count = 0;
    const char *path;
    json_t *item;
    json_object_foreach(json_object_get(doc, "paths"), path, item)
    {
        item = deref(doc, item);
        for (int m = 0; methods[m] != NULL; m++) {
            json_t *operation = json_object_get(item, methods[m]);
            if (operation == NULL)
                continue;
            count++;
            fn(doc, path, methods[m], operation, context);
        }
    }
    return count;
}

/* One example case: a named response example, its status and media type. */
struct example_case {
    const char *name;
    long status;
    const char *media_type;
    json_t *response; /* the response object (dereferenced) */
    json_t *example;  /* its example object */
};

static size_t cases_of(json_t *doc, json_t *operation, struct example_case *out, size_t max)
{
    size_t count = 0;
    const char *status;
    json_t *response;
    json_object_foreach(json_object_get(operation, "responses"), status, response)
    {
        response = deref(doc, response);
        const char *type;
        json_t *media;
        json_object_foreach(json_object_get(response, "content"), type, media)
        {
            const char *name;
            json_t *example;
            json_object_foreach(json_object_get(media, "examples"), name, example)
            {
                if (count < max)
                    out[count++] = (struct example_case){name, strtol(status, NULL, 10), type,
                                                         response, example};
            }
        }
    }
    return count;
}

#define MAX_CASES 64

/* ------------------------------------------------------------------ tests */

TEST(document_is_openapi_3_1_json)
{
    json_t *doc = load_document();
    if (doc == NULL)
        return;
    const char *version = json_string_value(json_object_get(doc, "openapi"));
    CHECK_MSG(version != NULL && strncmp(version, "3.1.", 4) == 0, "openapi is %s, not 3.1.x",
              version ? version : "(none)");
    CHECK_MSG(json_is_string(json_object_get(doc, "x-format-note")),
              "the document says nowhere that it is JSON-compatible YAML (x-format-note)");
    CHECK(json_is_object(json_object_get(doc, "info")));
    CHECK(json_object_size(json_object_get(doc, "paths")) > 0);
    json_decref(doc);
}

struct operation_index {
    struct strings keys; /* "METHOD path" */
};

static void index_operation(json_t *doc, const char *path, const char *method, json_t *operation,
                            void *context)
{
    (void)doc;
    (void)operation;
    struct operation_index *index = context;
    char key[512];
    snprintf(key, sizeof key, "%s %s", method, path);
    strings_add(&index->keys, key, strlen(key));
}

TEST(route_table_is_documented)
{
    json_t *doc = load_document();
    if (doc == NULL)
        return;
    struct route routes[128];
    size_t count = parse_routes(routes, 128);
    struct operation_index index = {0};
    for_each_operation(doc, index_operation, &index);
    for (size_t i = 0; i < count; i++) {
        char method[16], key[512];
        lower(method, routes[i].method, sizeof method);
        snprintf(key, sizeof key, "%s %s", method, routes[i].name);
        CHECK_MSG(strings_has(&index.keys, key),
                  "route {\"%s\", %s, \"%s\"} of %s is not in %s (paths[\"%s\"].%s)",
                  routes[i].pattern, routes[i].method, routes[i].name, ROUTE_SOURCE, DOCUMENT,
                  routes[i].name, method);
    }
    printf("# %zu routes in %s, %zu operations in %s\n", count, ROUTE_SOURCE, index.keys.count,
           DOCUMENT);
    strings_free(&index.keys);
    json_decref(doc);
}

struct reach_context {
    struct api_server *server;
    size_t reached;
};

static void reach_operation(json_t *doc, const char *path, const char *method, json_t *operation,
                            void *context)
{
    struct reach_context *rc = context;
    struct request r;
    /* A name no example has: just the path templates, no parameters, no body. */
    if (build_request(doc, path, method, operation, "\x01", &r) != 0)
        return;
    struct answer a;
    send_request(rc->server, &r, "Authorization: Bearer " TOKEN, &a);
    CHECK_MSG(a.status != 0, "%s %s: no answer (%s)", r.method, r.target, a.error);
    CHECK_MSG(!(a.status == 404 && strcmp(answer_code(&a), "route-not-found") == 0),
              "%s %s (documented as %s): the server has no such route", r.method, r.target, path);
    CHECK_MSG(a.status != 405, "%s %s (documented as %s %s): 405 %s", r.method, r.target, method,
              path, a.body);
    rc->reached += a.status != 0 && a.status != 405 &&
                   !(a.status == 404 && strcmp(answer_code(&a), "route-not-found") == 0);
    answer_free(&a);
    request_free(&r);
}

TEST(documented_operations_exist)
{
    json_t *doc = load_document();
    struct setup s;
    struct api_server server;
    if (doc == NULL || setup_make(&s) != 0)
        return;
    if (start_server(&s, &server) == 0) {
        struct reach_context rc = {&server, 0};
        size_t count = for_each_operation(doc, reach_operation, &rc);
        printf("# %zu of %zu documented operations reach a route\n", rc.reached, count);
        stop_server(&server);
    }
    setup_remove(&s);
    json_decref(doc);
}

/* Codes listed in the second column of the README's Errors table (not the
 * backticked member names in parentheses). */
static void readme_codes(struct strings *out)
{
    char *text = read_text("README.md");
    if (text == NULL)
        return;
    const char *section = strstr(text, "\n### Errors");
    CHECK_MSG(section != NULL, "README.md has no ### Errors section");
    for (const char *line = section; line != NULL && *line != '\0';) {
        const char *end = strchr(line + 1, '\n');
        if (line != section && line[1] == '#')
            break;
        if (strncmp(line + 1, "| ", 2) == 0 && isdigit((unsigned char)line[3])) {
            const char *cell = strchr(line + 2, '|');
            int paren = 0;
            for (const char *p = cell != NULL ? cell + 1 : end; p != NULL && p < end && *p != '|';
                 p++) {
                if (*p == '(')
                    paren++;
                else if (*p == ')')
                    paren--;
                else if (*p == '`' && paren == 0) {
                    const char *close = strchr(p + 1, '`');
                    if (close == NULL || close > end)
                        break;
                    strings_add(out, p + 1, (size_t)(close - p - 1));
                    p = close;
                }
            }
        }
        line = end;
    }
    free(text);
}

/* `ERR_KIND "code"` and `ERR_KIND, "code"` (then ` / "code"`...) in a source file. */
static void kind_codes(const char *file, struct strings *out)
{
    char *text = read_text(file);
    if (text == NULL)
        return;
    for (const char *p = strstr(text, "ERR_"); p != NULL; p = strstr(p + 4, "ERR_")) {
        const char *q = p + 4;
        while (isupper((unsigned char)*q) || *q == '_')
            q++;
        if (q == p + 4 || strncmp(p, "ERR_NONE", 8) == 0)
            continue;
        for (;;) {
            while (*q == ' ' || *q == ',' || *q == '\t')
                q++;
            if (*q != '"')
                break;
            const char *close = strchr(q + 1, '"');
            if (close == NULL)
                break;
            bool code = close > q + 1;
            for (const char *c = q + 1; c < close; c++)
                code =
                    code && (islower((unsigned char)*c) || isdigit((unsigned char)*c) || *c == '-');
            if (code)
                strings_add(out, q + 1, (size_t)(close - q - 1));
            q = close + 1;
            while (*q == ' ')
                q++;
            if (*q != '/')
                break;
            q++;
        }
    }
    free(text);
}

/* `send_error(..., NNN, "code"` in server/http.c: the codes the HTTP layer answers itself. */
static void send_error_codes(struct strings *out)
{
    char *text = read_text(ROUTE_SOURCE);
    if (text == NULL)
        return;
    for (const char *p = strstr(text, "send_error("); p != NULL; p = strstr(p + 1, "send_error(")) {
        const char *paren = strchr(p, ')');
        const char *q = strchr(p, '"');
        if (q == NULL || paren == NULL || q > paren)
            continue;
        const char *digit = q - 1;
        while (digit > p && (*digit == ' ' || *digit == ','))
            digit--;
        if (!isdigit((unsigned char)*digit))
            continue; /* the declaration, not a call with a status */
        const char *close = strchr(q + 1, '"');
        if (close != NULL)
            strings_add(out, q + 1, (size_t)(close - q - 1));
    }
    free(text);
}

static void for_each_source(const char *dir, const char *suffix, const char *prefix,
                            void (*fn)(const char *, void *), void *context)
{
    DIR *d = opendir(dir);
    if (d == NULL) {
        harness_fail(__FILE__, __LINE__, "cannot list %s", dir);
        return;
    }
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        size_t len = strlen(e->d_name), slen = strlen(suffix);
        if (len <= slen || strcmp(e->d_name + len - slen, suffix) != 0)
            continue;
        if (prefix != NULL && strncmp(e->d_name, prefix, strlen(prefix)) != 0)
            continue;
        char path[512];
        snprintf(path, sizeof path, "%s/%s", dir, e->d_name);
        fn(path, context);
    }
    closedir(d);
}

static void kind_codes_of(const char *path, void *context)
{
    kind_codes(path, context);
}

struct literal_search {
    const char *needle;
    bool found;
};

static void search_literal(const char *path, void *context)
{
    struct literal_search *s = context;
    if (s->found)
        return;
    char *text = harness_read_file(path, NULL);
    s->found = text != NULL && strstr(text, s->needle) != NULL;
    free(text);
}

TEST(problem_codes_are_documented)
{
    json_t *doc = load_document();
    if (doc == NULL)
        return;
    json_t *code_schema = json_object_get(
        json_object_get(json_object_get(doc, "components"), "schemas"), "ProblemCode");
    json_t *documented = json_object_get(code_schema, "enum");
    CHECK_MSG(json_array_size(documented) > 0, "components.schemas.ProblemCode has no enum");
    struct strings known = {0};
    size_t i;
    json_t *code;
    json_array_foreach(documented, i, code)
        strings_add(&known, json_string_value(code), strlen(json_string_value(code)));

    struct strings from_readme = {0}, from_headers = {0}, from_server = {0};
    readme_codes(&from_readme);
    for_each_source("core", ".h", NULL, kind_codes_of, &from_headers);
    send_error_codes(&from_server);
    for_each_source("server", ".c", "api", kind_codes_of, &from_server);
    struct {
        const char *where;
        struct strings *list;
    } sources[] = {{"README.md Errors", &from_readme},
                   {"core/*.h", &from_headers},
                   {"server/http.c send_error and server/api*.c", &from_server}};
    for (size_t s = 0; s < sizeof sources / sizeof sources[0]; s++) {
        CHECK_MSG(sources[s].list->count > 0, "no problem code found in %s", sources[s].where);
        for (size_t j = 0; j < sources[s].list->count; j++)
            CHECK_MSG(strings_has(&known, sources[s].list->items[j]),
                      "problem code \"%s\" (%s) is not in ProblemCode", sources[s].list->items[j],
                      sources[s].where);
    }
    /* Every documented code has its row in the README's Errors table, where
     * a reader looks a code up (issue 11 found six missing). */
    for (size_t j = 0; j < known.count; j++)
        CHECK_MSG(strings_has(&from_readme, known.items[j]),
                  "ProblemCode \"%s\" is not in README.md's Errors table", known.items[j]);
    /* And no documented code that the sources no longer have. */
    for (size_t j = 0; j < known.count; j++) {
        char needle[80];
        snprintf(needle, sizeof needle, "\"%s\"", known.items[j]);
        struct literal_search search = {needle, false};
        for_each_source("core", ".c", NULL, search_literal, &search);
        for_each_source("core", ".h", NULL, search_literal, &search);
        for_each_source("server", ".c", NULL, search_literal, &search);
        CHECK_MSG(search.found, "ProblemCode \"%s\" appears nowhere in core/ or server/",
                  known.items[j]);
    }
    printf("# %zu documented codes; %zu from the README, %zu from core headers, %zu from the "
           "server\n",
           known.count, from_readme.count, from_headers.count, from_server.count);
    strings_free(&known);
    strings_free(&from_readme);
    strings_free(&from_headers);
    strings_free(&from_server);
    json_decref(doc);
}

struct query_arguments {
    json_t *doc;
    size_t checked;
};

/* Whether an operation of a path starting with `prefix` documents the query
 * parameter `name`. */
static bool documents_query(json_t *doc, const char *prefix, const char *name)
{
    const char *path;
    json_t *item;
    json_object_foreach(json_object_get(doc, "paths"), path, item)
    {
        if (strncmp(path, prefix, strlen(prefix)) != 0)
            continue;
        item = deref(doc, item);
        for (int m = 0; methods[m] != NULL; m++) {
            size_t i;
            json_t *parameter;
            json_array_foreach(json_object_get(json_object_get(item, methods[m]), "parameters"), i,
                               parameter)
            {
                parameter = deref(doc, parameter);
                const char *in = json_string_value(json_object_get(parameter, "in"));
                const char *named = json_string_value(json_object_get(parameter, "name"));
                if (in != NULL && named != NULL && strcmp(in, "query") == 0 &&
                    strcmp(named, name) == 0)
                    return true;
            }
        }
    }
    return false;
}

/* Each api_query_arg(request, "NAME") of server/api_X.c: NAME is documented
 * on a path under /v1/X. */
static void query_arguments_of(const char *file, void *context)
{
    struct query_arguments *q = context;
    char *text = read_text(file);
    if (text == NULL)
        return;
    const char *base = strrchr(file, '/');
    char prefix[64];
    snprintf(prefix, sizeof prefix, "/v1/%.*s", (int)(strlen(base + 5) - 2), base + 5);
    static const char call[] = "api_query_arg(request, \"";
    for (const char *p = strstr(text, call); p != NULL; p = strstr(p + 1, call)) {
        const char *name = p + sizeof call - 1, *end = strchr(name, '"');
        if (end == NULL)
            break;
        char argument[64];
        snprintf(argument, sizeof argument, "%.*s", (int)(end - name), name);
        CHECK_MSG(documents_query(q->doc, prefix, argument),
                  "%s reads the query argument \"%s\", which no operation under %s documents", file,
                  argument, prefix);
        q->checked++;
    }
    free(text);
}

TEST(query_arguments_are_documented)
{
    json_t *doc = load_document();
    if (doc == NULL)
        return;
    struct query_arguments q = {doc, 0};
    for_each_source("server", ".c", "api_", query_arguments_of, &q);
    printf("# %zu query arguments read by server/api_*.c, each documented\n", q.checked);
    CHECK(q.checked >= 10);
    json_decref(doc);
}

struct consistency {
    size_t operations_without_examples;
    size_t checked;
};

static void check_request_example_names(json_t *doc, const char *path, const char *method,
                                        json_t *examples, const char *what,
                                        const struct strings *case_names)
{
    (void)doc;
    const char *name;
    json_t *example;
    json_object_foreach(examples, name, example)
    {
        CHECK_MSG(strings_has(case_names, name),
                  "%s %s: %s example \"%s\" has no response example of that name", method, path,
                  what, name);
    }
}

/* Whether example `name` is answered 2xx: a request the server takes must fit the
 * request schemas; one it refuses may break them on purpose. */
static bool accepted(const struct example_case *cases, size_t count, const char *name)
{
    for (size_t k = 0; k < count; k++)
        if (strcmp(cases[k].name, name) == 0)
            return cases[k].status >= 200 && cases[k].status < 300;
    return false;
}

static void consistency_operation(json_t *doc, const char *path, const char *method,
                                  json_t *operation, void *context)
{
    struct consistency *c = context;
    struct example_case cases[MAX_CASES];
    size_t count = cases_of(doc, operation, cases, MAX_CASES);
    CHECK_MSG(count > 0, "%s %s has no response example", method, path);
    CHECK_MSG(json_is_string(json_object_get(operation, "operationId")), "%s %s has no operationId",
              method, path);
    struct strings names = {0};
    for (size_t i = 0; i < count; i++) {
        CHECK_MSG(!strings_has(&names, cases[i].name),
                  "%s %s: example name \"%s\" is used by two responses", method, path,
                  cases[i].name);
        strings_add(&names, cases[i].name, strlen(cases[i].name));
        json_t *schema = json_object_get(
            json_object_get(json_object_get(cases[i].response, "content"), cases[i].media_type),
            "schema");
        json_t *value = json_object_get(cases[i].example, "value");
        char why[600];
        if (schema != NULL && value != NULL && strstr(cases[i].media_type, "json") != NULL) {
            CHECK_MSG(validate(doc, schema, value, "", why, sizeof why) == 0,
                      "%s %s: response example \"%s\" (%ld) does not fit its schema: %s", method,
                      path, cases[i].name, cases[i].status, why);
            c->checked++;
        }
    }
    json_t *parameters = json_object_get(operation, "parameters");
    size_t i;
    json_t *parameter;
    json_array_foreach(parameters, i, parameter)
    {
        parameter = deref(doc, parameter);
        json_t *examples = json_object_get(parameter, "examples");
        check_request_example_names(doc, path, method, examples, "parameter", &names);
        const char *name;
        json_t *example;
        json_object_foreach(examples, name, example)
        {
            char why[600];
            if (!accepted(cases, count, name))
                continue; /* a refused request may break the schema on purpose */
            CHECK_MSG(validate(doc, json_object_get(parameter, "schema"),
                               json_object_get(example, "value"), "", why, sizeof why) == 0,
                      "%s %s: parameter %s example \"%s\" does not fit its schema: %s", method,
                      path, json_string_value(json_object_get(parameter, "name")), name, why);
            c->checked++;
        }
    }
    json_t *body = deref(doc, json_object_get(operation, "requestBody"));
    const char *type;
    json_t *media;
    json_object_foreach(json_object_get(body, "content"), type, media)
    {
        json_t *examples = json_object_get(media, "examples");
        check_request_example_names(doc, path, method, examples, "request body", &names);
        if (strncmp(type, "application/json", 16) != 0)
            continue;
        const char *name;
        json_t *example;
        json_object_foreach(examples, name, example)
        {
            json_t *schema = json_object_get(media, "schema");
            char why[600];
            if (accepted(cases, count, name))
                CHECK_MSG(validate(doc, schema, json_object_get(example, "value"), "", why,
                                   sizeof why) == 0,
                          "%s %s: request example \"%s\" does not fit the body schema: %s", method,
                          path, name, why);
            c->checked++;
        }
    }
    c->operations_without_examples += count == 0;
    strings_free(&names);
}

TEST(examples_are_consistent)
{
    json_t *doc = load_document();
    if (doc == NULL)
        return;
    struct consistency c = {0, 0};
    size_t count = for_each_operation(doc, consistency_operation, &c);
    printf("# %zu operations, %zu examples validated against their schemas\n", count, c.checked);
    json_decref(doc);
}

struct run_context {
    const struct setup *setup;
    struct api_server *shared; /* for GET and HEAD, which change nothing */
    size_t sent, passed;
};

static void check_answer(json_t *doc, const char *path, const char *method,
                         const struct example_case *c, const struct request *r,
                         const struct answer *a, struct run_context *rc)
{
    char label[600];
    snprintf(label, sizeof label, "%s %s example \"%s\" (%s %s)", method, path, c->name, r->method,
             r->target);
    bool ok = true;
    if (a->status != c->status) {
        harness_fail(__FILE__, __LINE__, "%s: status %ld, documented %ld; body %.600s", label,
                     a->status, c->status, a->body);
        return;
    }
    char value[512];
    bool has_type = header_value(a, "Content-Type", value, sizeof value);
    size_t documented_len = strcspn(c->media_type, ";");
    if (!has_type || strncasecmp(value, c->media_type, documented_len) != 0 ||
        (value[documented_len] != '\0' && value[documented_len] != ';')) {
        harness_fail(__FILE__, __LINE__, "%s: Content-Type \"%s\", documented \"%s\"", label,
                     has_type ? value : "(none)", c->media_type);
        ok = false;
    }
    json_t *expected = json_object_get(c->example, "value");
    const char *code = json_string_value(json_object_get(expected, "code"));
    if (code != NULL && strcmp(code, answer_code(a)) != 0) {
        harness_fail(__FILE__, __LINE__, "%s: problem code \"%s\", documented \"%s\"", label,
                     answer_code(a), code);
        ok = false;
    }
    /* Documented response headers that are required, and X-Request-ID always. */
    const char *name;
    json_t *header;
    json_object_foreach(json_object_get(c->response, "headers"), name, header)
    {
        header = deref(doc, header);
        bool required = json_is_true(json_object_get(header, "required")) ||
                        strcasecmp(name, "ETag") == 0 || strcasecmp(name, "WWW-Authenticate") == 0;
        if (required && !header_value(a, name, value, sizeof value)) {
            harness_fail(__FILE__, __LINE__, "%s: no %s header", label, name);
            ok = false;
        }
    }
    for (size_t i = 0; i < r->headers.count; i++) {
        if (strncasecmp(r->headers.items[i], "X-Request-ID:", 13) != 0)
            continue;
        const char *sent = r->headers.items[i] + 13;
        while (*sent == ' ')
            sent++;
        if (!header_value(a, "X-Request-ID", value, sizeof value) || strcmp(value, sent) != 0) {
            harness_fail(__FILE__, __LINE__, "%s: X-Request-ID \"%s\" was not echoed", label, sent);
            ok = false;
        }
    }
    json_t *schema = json_object_get(
        json_object_get(json_object_get(c->response, "content"), c->media_type), "schema");
    if (strstr(c->media_type, "json") != NULL) {
        char why[600];
        if (a->json == NULL) {
            harness_fail(__FILE__, __LINE__, "%s: the body is not JSON: %.300s", label, a->body);
            ok = false;
        } else if (schema != NULL && validate(doc, schema, a->json, "", why, sizeof why) != 0) {
            harness_fail(__FILE__, __LINE__, "%s: the answer does not fit the schema: %s\n%.800s",
                         label, why, a->body);
            ok = false;
        }
    } else if (schema != NULL && json_is_string(expected)) {
        /* A text answer: the example's first line is in it. */
        char first[256];
        snprintf(first, sizeof first, "%.*s", (int)strcspn(json_string_value(expected), "\n"),
                 json_string_value(expected));
        if (strstr(a->body, first) == NULL) {
            harness_fail(__FILE__, __LINE__, "%s: the answer lacks \"%s\"", label, first);
            ok = false;
        }
    }
    rc->passed += ok;
}

static void run_operation(json_t *doc, const char *path, const char *method, json_t *operation,
                          void *context)
{
    struct run_context *rc = context;
    struct example_case cases[MAX_CASES];
    size_t count = cases_of(doc, operation, cases, MAX_CASES);
    bool safe = strcmp(method, "get") == 0 || strcmp(method, "head") == 0;
    for (size_t i = 0; i < count; i++) {
        struct request r;
        if (build_request(doc, path, method, operation, cases[i].name, &r) != 0)
            continue;
        struct api_server fresh, *server = rc->shared;
        if (!safe) {
            if (start_server(rc->setup, &fresh) != 0) {
                request_free(&r);
                continue;
            }
            server = &fresh;
        }
        struct answer a;
        send_request(server, &r,
                     needs_token(doc, operation) ? "Authorization: Bearer " TOKEN : NULL, &a);
        rc->sent++;
        check_answer(doc, path, method, &cases[i], &r, &a, rc);
        answer_free(&a);
        request_free(&r);
        if (!safe)
            stop_server(&fresh);
    }
}

TEST(examples_succeed)
{
    json_t *doc = load_document();
    struct setup s;
    struct api_server shared;
    if (doc == NULL || setup_make(&s) != 0)
        return;
    if (start_server(&s, &shared) == 0) {
        struct run_context rc = {&s, &shared, 0, 0};
        for_each_operation(doc, run_operation, &rc);
        printf("# %zu example requests sent, %zu answered as documented\n", rc.sent, rc.passed);
        CHECK(rc.sent > 0);
        stop_server(&shared);
    }
    setup_remove(&s);
    json_decref(doc);
}

/* The first example case with a 2xx status, or NULL. */
static const struct example_case *success_case(const struct example_case *cases, size_t count,
                                               long status)
{
    for (size_t i = 0; i < count; i++)
        if ((status == 0 && cases[i].status >= 200 && cases[i].status < 300) ||
            cases[i].status == status)
            return &cases[i];
    return NULL;
}

struct auth_context {
    const struct setup *setup;
    size_t checked;
};

static void auth_operation(json_t *doc, const char *path, const char *method, json_t *operation,
                           void *context)
{
    struct auth_context *ac = context;
    if (!needs_token(doc, operation))
        return;
    json_t *responses = json_object_get(operation, "responses");
    json_t *unauthorized = deref(doc, json_object_get(responses, "401"));
    json_t *forbidden = deref(doc, json_object_get(responses, "403"));
    CHECK_MSG(unauthorized != NULL && forbidden != NULL,
              "%s %s asks for the bearer token but documents no 401 or no 403", method, path);
    struct example_case cases[MAX_CASES];
    size_t count = cases_of(doc, operation, cases, MAX_CASES);
    const struct example_case *c = success_case(cases, count, 0);
    if (c == NULL || unauthorized == NULL || forbidden == NULL)
        return;
    struct {
        const char *header;
        long status;
        const char *code;
        json_t *response;
    } attempts[] = {{NULL, 401, "unauthorized", unauthorized},
                    {"Authorization: Bearer not-" TOKEN, 403, "forbidden", forbidden}};
    for (size_t k = 0; k < 2; k++) {
        struct request r;
        struct api_server server;
        if (build_request(doc, path, method, operation, c->name, &r) != 0)
            continue;
        if (start_server(ac->setup, &server) == 0) {
            struct answer a;
            send_request(&server, &r, attempts[k].header, &a);
            CHECK_MSG(a.status == attempts[k].status,
                      "%s %s (example %s) with %s: %ld, documented %ld", method, path, c->name,
                      attempts[k].header ? "a wrong token" : "no token", a.status,
                      attempts[k].status);
            json_t *schema =
                json_object_get(json_object_get(json_object_get(attempts[k].response, "content"),
                                                "application/problem+json"),
                                "schema");
            char why[600];
            CHECK_MSG(a.json != NULL && validate(doc, schema, a.json, "", why, sizeof why) == 0,
                      "%s %s %ld: the problem does not fit the schema: %s", method, path,
                      attempts[k].status, a.json != NULL ? why : a.body);
            char value[256];
            json_t *headers = json_object_get(attempts[k].response, "headers");
            if (json_object_get(headers, "WWW-Authenticate") != NULL)
                CHECK_MSG(header_value(&a, "WWW-Authenticate", value, sizeof value),
                          "%s %s 401 without WWW-Authenticate", method, path);
            /* Refused before the body is read: the cache is as it was. */
            answer_free(&a);
            struct request list = {.method = "GET"};
            snprintf(list.target, sizeof list.target, "/v1/files?limit=1000");
            send_request(&server, &list, NULL, &a);
            json_t *files = json_object_get(a.json, "files");
            CHECK_MSG(json_array_size(files) == SERVER_FILES,
                      "%s %s refused with %ld changed the cache: %s", method, path,
                      attempts[k].status, a.body);
            answer_free(&a);
            request_free(&list);
            ac->checked++;
            stop_server(&server);
        }
        request_free(&r);
    }
}

TEST(writes_need_the_documented_token)
{
    json_t *doc = load_document();
    struct setup s;
    if (doc == NULL || setup_make(&s) != 0)
        return;
    struct auth_context ac = {&s, 0};
    for_each_operation(doc, auth_operation, &ac);
    printf("# %zu refused writes checked\n", ac.checked);
    CHECK(ac.checked > 0);
    setup_remove(&s);
    json_decref(doc);
}

struct etag_context {
    struct api_server *server;
    size_t checked;
};

static void etag_operation(json_t *doc, const char *path, const char *method, json_t *operation,
                           void *context)
{
    struct etag_context *ec = context;
    json_t *responses = json_object_get(operation, "responses");
    if (json_object_get(responses, "304") == NULL)
        return;
    struct example_case cases[MAX_CASES];
    size_t count = cases_of(doc, operation, cases, MAX_CASES);
    const struct example_case *c = success_case(cases, count, 200);
    CHECK_MSG(c != NULL, "%s %s documents 304 but has no 200 example", method, path);
    if (c == NULL)
        return;
    struct request r;
    if (build_request(doc, path, method, operation, c->name, &r) != 0)
        return;
    struct answer a;
    char etag[256] = "", header[300];
    send_request(ec->server, &r, NULL, &a);
    CHECK_MSG(a.status == 200 && header_value(&a, "ETag", etag, sizeof etag),
              "%s %s: %ld without an ETag", r.method, r.target, a.status);
    answer_free(&a);
    snprintf(header, sizeof header, "If-None-Match: %s", etag);
    send_request(ec->server, &r, header, &a);
    CHECK_MSG(a.status == 304 && a.body_len == 0, "%s %s with If-None-Match %s: %ld %s", r.method,
              r.target, etag, a.status, a.body);
    answer_free(&a);
    send_request(ec->server, &r, "If-None-Match: \"not-the-tag\"", &a);
    CHECK_MSG(a.status == 200, "%s %s with another tag: %ld", r.method, r.target, a.status);
    answer_free(&a);
    request_free(&r);
    ec->checked++;
}

TEST(etags_answer_304)
{
    json_t *doc = load_document();
    struct setup s;
    struct api_server server;
    if (doc == NULL || setup_make(&s) != 0)
        return;
    if (start_server(&s, &server) == 0) {
        struct etag_context ec = {&server, 0};
        for_each_operation(doc, etag_operation, &ec);
        printf("# %zu ETag round trips\n", ec.checked);
        stop_server(&server);
    }
    setup_remove(&s);
    json_decref(doc);
}

/* Whether the comma-separated `list` has `item` (case-insensitive). */
static bool list_has(const char *list, const char *item)
{
    size_t len = strlen(item);
    for (const char *p = list; *p != '\0';) {
        while (*p == ' ' || *p == ',')
            p++;
        size_t n = strcspn(p, ",");
        while (n > 0 && p[n - 1] == ' ')
            n--;
        if (n == len && strncasecmp(p, item, len) == 0)
            return true;
        p += strcspn(p, ",");
    }
    return false;
}

TEST(options_allow_the_documented_methods)
{
    json_t *doc = load_document();
    struct setup s;
    struct api_server server;
    if (doc == NULL || setup_make(&s) != 0)
        return;
    size_t checked = 0;
    if (start_server(&s, &server) == 0) {
        const char *path;
        json_t *item;
        json_object_foreach(json_object_get(doc, "paths"), path, item)
        {
            item = deref(doc, item);
            json_t *any = NULL;
            char documented[16][8];
            size_t count = 0;
            for (int m = 0; methods[m] != NULL; m++) {
                json_t *operation = json_object_get(item, methods[m]);
                if (operation == NULL)
                    continue;
                any = any != NULL ? any : operation;
                if (strcmp(methods[m], "options") != 0 && count < 16)
                    snprintf(documented[count++], sizeof documented[0], "%s", methods[m]);
            }
            struct request r;
            if (any == NULL || build_request(doc, path, "options", any, "\x01", &r) != 0)
                continue;
            struct answer a;
            send_request(&server, &r, NULL, &a);
            char allow[256] = "";
            CHECK_MSG(a.status == 204 && header_value(&a, "Allow", allow, sizeof allow),
                      "OPTIONS %s: %ld without Allow", r.target, a.status);
            size_t expected = 1; /* OPTIONS */
            for (size_t i = 0; i < count; i++) {
                char upper[8];
                for (size_t k = 0; k < sizeof upper; k++)
                    upper[k] = (char)toupper((unsigned char)documented[i][k]);
                CHECK_MSG(list_has(allow, upper), "OPTIONS %s: Allow \"%s\" lacks documented %s",
                          r.target, allow, upper);
                expected += 1 + (strcmp(upper, "GET") == 0);
            }
            CHECK_MSG(list_has(allow, "OPTIONS"), "OPTIONS %s: Allow \"%s\"", r.target, allow);
            size_t listed = 1;
            for (const char *c = allow; *c != '\0'; c++)
                listed += *c == ',';
            /* A templated path shares its route with others (/v1/files/{path}/nodes
             * is a /v1/files/{path}); an exact one is its route. */
            if (strchr(path, '{') == NULL)
                CHECK_MSG(listed == expected, "OPTIONS %s: Allow \"%s\", documented %zu methods",
                          r.target, allow, count);
            checked++;
            answer_free(&a);
            request_free(&r);
        }
        printf("# %zu documented paths answered OPTIONS\n", checked);
        CHECK(checked > 0);
        stop_server(&server);
    }
    setup_remove(&s);
    json_decref(doc);
}

struct gzip_context {
    struct api_server *server;
    size_t checked, compressed;
};

/* Whether the operation (or its path) documents the request header `name`. */
static bool documents_header(json_t *doc, const char *path, json_t *operation, const char *name)
{
    json_t *lists[2] = {
        json_object_get(operation, "parameters"),
        json_object_get(deref(doc, json_object_get(json_object_get(doc, "paths"), path)),
                        "parameters")};
    for (int l = 0; l < 2; l++) {
        size_t i;
        json_t *parameter;
        json_array_foreach(lists[l], i, parameter)
        {
            parameter = deref(doc, parameter);
            const char *in = json_string_value(json_object_get(parameter, "in"));
            const char *named = json_string_value(json_object_get(parameter, "name"));
            if (in != NULL && named != NULL && strcmp(in, "header") == 0 &&
                strcasecmp(named, name) == 0)
                return true;
        }
    }
    return false;
}

static void gzip_operation(json_t *doc, const char *path, const char *method, json_t *operation,
                           void *context)
{
    struct gzip_context *gc = context;
    /* GETs, and the POSTs that answer 200 (queries, bundles, unchanged uploads). */
    if (strcmp(method, "get") != 0 && strcmp(method, "post") != 0)
        return;
    struct example_case cases[MAX_CASES];
    size_t count = cases_of(doc, operation, cases, MAX_CASES);
    for (size_t i = 0; i < count; i++) {
        bool svg = strcmp(cases[i].media_type, "image/svg+xml") == 0;
        if (cases[i].status != 200 || (strstr(cases[i].media_type, "json") == NULL && !svg))
            continue;
        struct request r;
        if (build_request(doc, path, method, operation, cases[i].name, &r) != 0)
            continue;
        struct answer plain, a;
        const char *token = needs_token(doc, operation) ? "Authorization: Bearer " TOKEN : NULL;
        accept_gzip = false;
        send_request(gc->server, &r, token, &plain);
        accept_gzip = true;
        send_request(gc->server, &r, token, &a);
        accept_gzip = false;
        char value[256] = "";
        CHECK_MSG(a.status == 200, "%s %s (gzip): %ld", r.method, r.target, a.status);
        CHECK_MSG(header_value(&a, "Vary", value, sizeof value) &&
                      list_has(value, "Accept-Encoding"),
                  "%s %s: Vary \"%s\"", r.method, r.target, value);
        bool gzipped = header_value(&a, "Content-Encoding", value, sizeof value);
        CHECK_MSG(gzipped == (plain.body_len >= 1024) && (!gzipped || strcmp(value, "gzip") == 0),
                  "%s %s: %zu bytes, Content-Encoding %s", r.method, r.target, plain.body_len,
                  gzipped ? value : "(none)");
        /* What it does, the document says: the request header, the answer's. */
        if (gzipped) {
            CHECK_MSG(documents_header(doc, path, operation, "Accept-Encoding"),
                      "%s %s answers gzip, but its Accept-Encoding parameter is not documented",
                      method, path);
            CHECK_MSG(json_object_get(json_object_get(cases[i].response, "headers"),
                                      "Content-Encoding") != NULL,
                      "%s %s answers gzip, but its %ld response has no Content-Encoding header",
                      method, path, cases[i].status);
        }
        json_t *schema = json_object_get(
            json_object_get(json_object_get(cases[i].response, "content"), cases[i].media_type),
            "schema");
        char why[600];
        if (!svg)
            CHECK_MSG(a.json != NULL && (schema == NULL ||
                                         validate(doc, schema, a.json, "", why, sizeof why) == 0),
                      "%s %s (gzip): the answer does not fit the schema: %.300s", r.method,
                      r.target, a.json != NULL ? why : a.body);
        else
            CHECK_MSG(a.body_len == plain.body_len && memcmp(a.body, plain.body, a.body_len) == 0,
                      "%s %s (gzip): the picture inflates to other bytes", r.method, r.target);
        gc->checked++;
        gc->compressed += gzipped;
        answer_free(&plain);
        answer_free(&a);
        request_free(&r);
    }
}

TEST(compressed_answers_are_documented_answers)
{
    json_t *doc = load_document();
    struct setup s;
    struct api_server server;
    if (doc == NULL || setup_make(&s) != 0)
        return;
    if (start_server(&s, &server) == 0) {
        struct gzip_context gc = {&server, 0, 0};
        for_each_operation(doc, gzip_operation, &gc);
        printf("# %zu answers asked for gzip, %zu of them compressed\n", gc.checked, gc.compressed);
        CHECK(gc.checked > 0 && gc.compressed > 0);
        stop_server(&server);
    }
    setup_remove(&s);
    json_decref(doc);
}

int main(int argc, char **argv)
{
    curl_global_init(CURL_GLOBAL_DEFAULT);
    return harness_main(argc, argv, "openapi");
}
