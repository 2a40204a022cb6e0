/*
 * query: a transform request from its JSON to its answer's text: check the
 * request and parse its keys, take the rig (and the pose) from the rig
 * cache, turn keys into slots, evaluate, write.
 */
#define _GNU_SOURCE
#include "query.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "anim.h"
#include "answer.h"
#include "channel_key.h"
#include "deadline.h"
#include "eval.h"
#include "keys.h"
#include "resolve.h"
#include "rig.h"
#include "sha256.h"
#include "svg.h"
#include "uri.h"

static const char *const request_members[] = {"figure", "pose", "nodes",   "channels", "clamp",
                                              "strict", "time", "include", NULL};

static int invalid_request(struct err *err, const char *field, const char *detail)
{
    err_set(err, ERR_INVALID, "invalid-request", "%s", detail);
    err_set_field(err, field);
    return -1;
}

enum { FIELD_TEXT_MAX = 32 };

/* The request's field `name`, or its entry `index` ("nodes/3") when index
 * is not -1, into `out`: written only when an error names it. */
static const char *field_text(const char *name, long index, char out[FIELD_TEXT_MAX])
{
    if (index < 0)
        return name;
    (void)snprintf(out, FIELD_TEXT_MAX, "%s/%ld", name, index);
    return out;
}

/* A URI member of the request (figure, nodes/N, pose) parses, strictly:
 * checked before anything is loaded. */
static int check_uri(json_t *value, const char *name, long index, struct err *err)
{
    struct uri parsed;
    if (uri_parse_strict(json_string_value(value), &parsed, err) != 0) {
        char field[FIELD_TEXT_MAX];
        err_set_field(err, field_text(name, index, field));
        return -1;
    }
    uri_free(&parsed);
    return 0;
}

static int check_request(json_t *request, struct err *err)
{
    if (!json_is_object(request))
        return invalid_request(err, "", "the request must be a JSON object");
    const char *member;
    json_t *value;
    json_object_foreach(request, member, value)
    {
        bool known = false;
        for (int i = 0; request_members[i] != NULL; i++)
            known = known || strcmp(member, request_members[i]) == 0;
        if (!known) {
            err_set(err, ERR_INVALID, "invalid-request",
                    "unknown member \"%.100s\"; expected figure, nodes, channels, clamp, strict, "
                    "pose, time, include",
                    member);
            err_set_field(err, member);
            return -1;
        }
    }
    json_t *figure = json_object_get(request, "figure");
    json_t *nodes = json_object_get(request, "nodes");
    json_t *channels = json_object_get(request, "channels");
    json_t *clamp = json_object_get(request, "clamp");
    json_t *strict = json_object_get(request, "strict");
    json_t *include = json_object_get(request, "include");
    if (figure != NULL && !json_is_string(figure))
        return invalid_request(err, "figure", "figure must be a node URI string");
    if (nodes != NULL) {
        if (!json_is_array(nodes))
            return invalid_request(err, "nodes", "nodes must be an array of node URIs");
        size_t i;
        json_t *entry;
        json_array_foreach(nodes, i, entry)
        {
            if (!json_is_string(entry))
                return invalid_request(err, "nodes", "every entry of nodes must be a URI string");
            if (check_uri(entry, "nodes", (long)i, err) != 0)
                return -1;
        }
    }
    if (figure != NULL && check_uri(figure, "figure", -1, err) != 0)
        return -1;
    if (figure == NULL && (nodes == NULL || json_array_size(nodes) == 0))
        return invalid_request(err, "figure", "give a figure, nodes, or both");
    if (channels != NULL && !json_is_object(channels))
        return invalid_request(err, "channels", "channels must be an object of KEY: number");
    if (clamp != NULL && !json_is_boolean(clamp))
        return invalid_request(err, "clamp", "clamp must be true or false");
    if (strict != NULL && !json_is_boolean(strict))
        return invalid_request(err, "strict", "strict must be true or false");
    if (include != NULL) {
        if (!json_is_array(include))
            return invalid_request(err, "include",
                                   "include must be an array of \"values\", \"local\"");
        size_t i;
        json_t *entry;
        json_array_foreach(include, i, entry)
        {
            const char *what = json_string_value(entry);
            if (what == NULL || (strcmp(what, "values") != 0 && strcmp(what, "local") != 0))
                return invalid_request(err, "include",
                                       "include knows only \"values\" and \"local\"");
        }
    }
    json_t *pose = json_object_get(request, "pose");
    json_t *time = json_object_get(request, "time");
    if (pose != NULL && !json_is_string(pose))
        return invalid_request(err, "pose", "pose must be the URI of an ingested preset file");
    if (pose != NULL && check_uri(pose, "pose", -1, err) != 0)
        return -1;
    if (time != NULL && (!json_is_number(time) || !isfinite(json_number_value(time))))
        return invalid_request(err, "time", "time must be a number of seconds");
    if (time != NULL && pose == NULL)
        return invalid_request(err, "time", "time needs a pose");
    return 0;
}

/* ---- the request's URIs, checked before anything is read -------------- */

/* What locating `uri` would refuse without reading the cache: a URI that
 * does not parse, is not FILE#ID, has a file path that leaves the content,
 * or is "#id" with no file before it to read it against (`has_context`).
 * Checked up front so that a bad request costs no walk and loads nothing. */
static int check_node_uri(const char *uri, const char *name, long index, bool has_context,
                          struct err *err)
{
    struct uri parsed;
    char *path = NULL;
    char buffer[FIELD_TEXT_MAX];
    int rc = -1;
    if (uri_parse(uri, &parsed, err) != 0) {
        err_set_field(err, field_text(name, index, buffer));
        return -1;
    }
    if (parsed.asset_id == NULL || parsed.asset_id[0] == '\0' || parsed.file_path == NULL ||
        parsed.node_path != NULL) {
        const char *field = field_text(name, index, buffer);
        err_set(err, ERR_INVALID, "invalid-uri",
                "%s \"%.200s\" is not a node URI (expected /path/file.dsf#node_id)", field, uri);
        err_set_field(err, field);
        goto out;
    }
    if (parsed.file_path[0] == '\0' && !has_context) {
        const char *field = field_text(name, index, buffer);
        err_set(err, ERR_INVALID, "invalid-uri",
                "%s \"%.200s\" names no file, and there is no file to read it against", field, uri);
        err_set_field(err, field);
        goto out;
    }
    if (parsed.file_path[0] != '\0' &&
        uri_normalize_path(parsed.file_path, NULL, &path, err) != 0) {
        err_set_field(err, field_text(name, index, buffer));
        goto out;
    }
    rc = 0;
out:
    free(path);
    uri_free(&parsed);
    return rc;
}

static int check_uris(json_t *request, struct err *err)
{
    json_t *figure = json_object_get(request, "figure");
    json_t *pose = json_object_get(request, "pose");
    if (figure != NULL && check_node_uri(json_string_value(figure), "figure", -1, false, err) != 0)
        return -1;
    size_t i;
    json_t *entry;
    json_array_foreach(json_object_get(request, "nodes"), i, entry)
    {
        if (check_node_uri(json_string_value(entry), "nodes", (long)i, figure != NULL || i > 0,
                           err) != 0)
            return -1;
    }
    if (pose == NULL)
        return 0;
    struct uri parsed;
    char *path = NULL;
    int rc = -1;
    if (uri_parse(json_string_value(pose), &parsed, err) != 0) {
        err_set_field(err, "pose");
        return -1;
    }
    if (parsed.file_path == NULL || parsed.file_path[0] == '\0') {
        err_set(err, ERR_INVALID, "invalid-uri", "pose \"%.200s\" names no preset file",
                json_string_value(pose));
        err_set_field(err, "pose");
    } else if (uri_normalize_path(parsed.file_path, NULL, &path, err) != 0) {
        err_set_field(err, "pose");
    } else {
        rc = 0;
    }
    free(path);
    uri_free(&parsed);
    return rc;
}

/* ---- the request's channel keys, parsed before anything is read ------- */

struct request_key {
    const char *text; /* borrowed from the request */
    struct channel_key key;
    double value;
};

static void request_keys_free(struct request_key *keys, size_t count)
{
    for (size_t i = 0; i < count; i++)
        channel_key_free(&keys[i].key);
    free(keys);
}

static int parse_channels(json_t *channels, struct request_key **out, size_t *count,
                          struct err *err)
{
    size_t n = json_object_size(channels);
    struct request_key *keys = calloc(n + 1, sizeof *keys);
    const char *text;
    json_t *value;
    size_t i = 0;
    *out = NULL;
    *count = 0;
    if (keys == NULL)
        return err_nomem(err);
    json_object_foreach(channels, text, value)
    {
        if (!json_is_number(value) || !isfinite(json_number_value(value))) {
            request_keys_free(keys, i);
            err_set(err, ERR_INVALID, "invalid-channel-value",
                    "the value of channel key \"%.200s\" is not a finite number", text);
            err_set_field(err, text);
            return -1;
        }
        if (channel_key_parse(text, &keys[i].key, err) != 0) {
            request_keys_free(keys, i);
            return -1;
        }
        keys[i].text = text;
        keys[i].value = json_number_value(value);
        i++;
    }
    *out = keys;
    *count = i;
    return 0;
}

/* ---- rigs and poses through the rig cache ---------------------------- */

struct rig_request {
    const struct limits *limits;
    struct rig_spec spec;
    const struct deadline *deadline;
};

static int copy_depends(char *const *depends, size_t count, char ***out, size_t *out_count,
                        struct err *err)
{
    char **copy = calloc(count + 1, sizeof *copy);
    if (copy == NULL)
        return err_nomem(err);
    for (size_t i = 0; i < count; i++) {
        copy[i] = strdup(depends[i]);
        if (copy[i] == NULL) {
            for (size_t j = 0; j < i; j++)
                free(copy[j]);
            free(copy);
            return err_nomem(err);
        }
    }
    *out = copy;
    *out_count = count;
    return 0;
}

static int build_rig(void *context, struct cache *cache, void **value, size_t *bytes,
                     char ***depends, size_t *depend_count, struct err *err)
{
    const struct rig_request *request = context;
    struct rig *rig = NULL;
    if (rig_compile(cache, request->limits, request->deadline, &request->spec, &rig, err) != 0)
        return -1;
    if (copy_depends(rig->depends, rig->depend_count, depends, depend_count, err) != 0) {
        rig_free(rig);
        return -1;
    }
    *value = rig;
    *bytes = rig->bytes;
    return 0;
}

static void free_rig(void *value)
{
    rig_free(value);
}

/* A pose preset's animations, parsed once. */
struct pose_entry {
    char *url;
    bool parsed; /* the url is a channel key */
    struct channel_key key;
    struct anim_key *keys;
    size_t key_count;
};

struct pose {
    struct pose_entry *entries;
    size_t count;
    char sha256[65]; /* of the preset file, for the answer's tag */
    long long generation;
    char *key; /* the preset file's path key */
};

static void pose_free(void *value)
{
    struct pose *pose = value;
    if (pose == NULL)
        return;
    for (size_t i = 0; i < pose->count; i++) {
        free(pose->entries[i].url);
        channel_key_free(&pose->entries[i].key);
        free(pose->entries[i].keys);
    }
    free(pose->entries);
    free(pose->key);
    free(pose);
}

struct pose_request {
    const char *uri;
};

static int build_pose(void *context, struct cache *cache, void **value, size_t *bytes,
                      char ***depends, size_t *depend_count, struct err *err)
{
    const struct pose_request *request = context;
    struct uri parsed;
    struct cache_file file = {0};
    struct dson_animation *animations = NULL;
    size_t count = 0;
    struct pose *pose = NULL;
    char *key = NULL;
    int rc = -1;
    if (uri_parse_strict(request->uri, &parsed, err) != 0) {
        err_set_field(err, "pose");
        return -1;
    }
    if (parsed.file_path == NULL || parsed.file_path[0] == '\0') {
        err_set(err, ERR_INVALID, "invalid-uri", "pose \"%.200s\" names no preset file",
                request->uri);
        err_set_field(err, "pose");
        goto out;
    }
    if (resolve_file(cache, parsed.file_path, true, "pose", &file, err) != 0 ||
        cache_get_animations(cache, file.file_id, &animations, &count, err) != 0)
        goto out;
    pose = calloc(1, sizeof *pose);
    if (pose == NULL || (pose->entries = calloc(count + 1, sizeof *pose->entries)) == NULL)
        goto nomem;
    *bytes = sizeof *pose;
    for (size_t i = 0; i < count; i++) {
        struct pose_entry *entry = &pose->entries[i];
        pose->count = i + 1;
        entry->url = strdup(animations[i].url);
        if (entry->url == NULL)
            goto nomem;
        struct err key_err;
        err_init(&key_err);
        entry->parsed = channel_key_parse_document(entry->url, &entry->key, &key_err) == 0;
        err_free(&key_err);
        json_t *keys_json = json_loads(animations[i].keys, 0, NULL);
        int parsed_keys =
            anim_parse_keys(keys_json, entry->url, &entry->keys, &entry->key_count, err);
        json_decref(keys_json);
        if (parsed_keys != 0)
            goto out;
        *bytes += sizeof *entry + strlen(entry->url) * 2 + entry->key_count * 64;
    }
    memcpy(pose->sha256, file.sha256, sizeof pose->sha256);
    pose->generation = file.generation;
    key = uri_path_key(file.path);
    if (key == NULL || copy_depends(&key, 1, depends, depend_count, err) != 0)
        goto nomem;
    pose->key = key;
    key = NULL;
    *value = pose;
    pose = NULL;
    rc = 0;
    goto out;
nomem:
    err_nomem(err);
out:
    free(key);
    pose_free(pose);
    cache_animation_array_free(animations, count);
    cache_file_free(&file);
    uri_free(&parsed);
    return rc;
}

/* Which slot each pose entry sets in one rig: matching 500 keys costs more
 * than evaluating the figure, and the answer is the same for every query
 * of that rig with that pose, so it is kept beside them. */
struct binding {
    const struct rig *rig; /* the rig it was made for */
    long *slots;           /* per pose entry; -1 unmatched */
    size_t count;
};

struct binding_request {
    const struct rig *rig;
    const struct pose *pose;
};

static void binding_free(void *value)
{
    struct binding *binding = value;
    if (binding != NULL)
        free(binding->slots);
    free(binding);
}

static int build_binding(void *context, struct cache *cache, void **value, size_t *bytes,
                         char ***depends, size_t *depend_count, struct err *err)
{
    const struct binding_request *request = context;
    const struct pose *pose = request->pose;
    (void)cache;
    struct binding *binding = calloc(1, sizeof *binding);
    if (binding == NULL ||
        (binding->slots = calloc(pose->count + 1, sizeof *binding->slots)) == NULL) {
        binding_free(binding);
        return err_nomem(err);
    }
    binding->rig = request->rig;
    binding->count = pose->count;
    for (size_t i = 0; i < pose->count; i++) {
        binding->slots[i] = -1;
        if (pose->entries[i].parsed &&
            keys_match(request->rig, &pose->entries[i].key, &binding->slots[i], err) != 0) {
            binding_free(binding);
            return -1;
        }
    }
    /* Stale when the rig or the preset is. */
    size_t count = request->rig->depend_count + 1;
    char **all = calloc(count + 1, sizeof *all);
    if (all == NULL) {
        binding_free(binding);
        return err_nomem(err);
    }
    memcpy(all, request->rig->depends, request->rig->depend_count * sizeof *all);
    all[count - 1] = pose->key;
    int rc = copy_depends(all, count, depends, depend_count, err);
    free(all);
    if (rc != 0) {
        binding_free(binding);
        return -1;
    }
    *value = binding;
    *bytes = sizeof *binding + pose->count * sizeof *binding->slots;
    return 0;
}

/* Takes the value at `key` from the rig cache, or builds it for this
 * request alone when there is none. */
static int get_cached(struct rig_cache *rig_cache, const char *key, struct cache *cache,
                      rig_cache_build_fn build, rig_cache_free_fn free_value, void *context,
                      struct rig_cache_entry **entry, void **owned, const void **value,
                      struct err *err)
{
    *entry = NULL;
    *owned = NULL;
    if (rig_cache != NULL)
        return rig_cache_get(rig_cache, key, cache, build, free_value, context, entry, value, err);
    size_t bytes = 0;
    char **depends = NULL;
    size_t depend_count = 0;
    if (build(context, cache, owned, &bytes, &depends, &depend_count, err) != 0)
        return -1;
    for (size_t i = 0; i < depend_count; i++)
        free(depends[i]);
    free(depends);
    *value = *owned;
    return 0;
}

/* The rig cache's key of a request's hierarchy. */
static char *rig_key(json_t *figure, json_t *nodes)
{
    size_t size = 8 + (figure != NULL ? json_string_length(figure) : 0);
    size_t i;
    json_t *entry;
    json_array_foreach(nodes, i, entry)
    {
        size += json_string_length(entry) + 1;
    }
    char *key = malloc(size);
    if (key == NULL)
        return NULL;
    /* \x1e (and \0) cannot be in a URI: check_uri refused control
     * characters, so each string's length is its C string's. */
    memcpy(key, "rig\x1e", 4);
    size_t at = 4;
    if (figure != NULL) {
        memcpy(key + at, json_string_value(figure), json_string_length(figure));
        at += json_string_length(figure);
    }
    json_array_foreach(nodes, i, entry)
    {
        key[at++] = '\x1e';
        memcpy(key + at, json_string_value(entry), json_string_length(entry));
        at += json_string_length(entry);
    }
    key[at] = '\0';
    return key;
}

/* ---- keys to slots --------------------------------------------------- */

static int add_input(struct eval_input **inputs, size_t *count, size_t *capacity, long slot,
                     double value, const char *key, struct err *err)
{
    if (*count == *capacity) {
        size_t bigger = *capacity == 0 ? 32 : *capacity * 2;
        struct eval_input *grown = realloc(*inputs, bigger * sizeof *grown);
        if (grown == NULL)
            return err_nomem(err);
        *inputs = grown;
        *capacity = bigger;
    }
    (*inputs)[(*count)++] = (struct eval_input){slot, value, key};
    return 0;
}

struct slot_owner {
    long slot;
    size_t key;
};

static int compare_owners(const void *a, const void *b)
{
    const struct slot_owner *x = a, *y = b;
    if (x->slot != y->slot)
        return (x->slot > y->slot) - (x->slot < y->slot);
    return (x->key > y->key) - (x->key < y->key);
}

/*
 * The pose's entries (at `time`), then the request's keys, as inputs; what
 * addresses nothing is listed in `unmatched`. Later pose entries for one
 * channel win, as they would when DAZ Studio applies the preset in order;
 * the request's own value wins over the pose; two request keys for one
 * channel are an error.
 */
static int bind_inputs(const struct rig *rig, const struct pose *pose,
                       const struct binding *binding, double time, const struct request_key *keys,
                       size_t key_count, json_t *unmatched, struct eval_input **inputs,
                       size_t *input_count, struct err *err)
{
    size_t capacity = 0;
    struct slot_owner *owners = NULL;
    size_t owner_count = 0;
    int rc = -1;
    *inputs = NULL;
    *input_count = 0;
    for (size_t i = 0; pose != NULL && i < pose->count; i++) {
        const struct pose_entry *entry = &pose->entries[i];
        long slot = binding->slots[i];
        if (slot < 0) {
            if (json_array_append_new(unmatched, json_string(entry->url)) != 0)
                goto nomem;
            continue;
        }
        if (add_input(inputs, input_count, &capacity, slot,
                      anim_evaluate(entry->keys, entry->key_count, time), entry->url, err) != 0)
            goto out;
    }
    owners = malloc((key_count + 1) * sizeof *owners);
    if (owners == NULL)
        goto nomem;
    for (size_t i = 0; i < key_count; i++) {
        long slot = -1;
        if (keys_match(rig, &keys[i].key, &slot, err) != 0) {
            err_set_field(err, keys[i].text);
            goto out;
        }
        if (slot < 0) {
            if (json_array_append_new(unmatched, json_string(keys[i].text)) != 0)
                goto nomem;
            continue;
        }
        owners[owner_count++] = (struct slot_owner){slot, i};
        if (add_input(inputs, input_count, &capacity, slot, keys[i].value, keys[i].text, err) != 0)
            goto out;
    }
    qsort(owners, owner_count, sizeof *owners, compare_owners);
    for (size_t i = 1; i < owner_count; i++)
        if (owners[i].slot == owners[i - 1].slot) {
            const char *first = keys[owners[i - 1].key].text, *second = keys[owners[i].key].text;
            err_set(err, ERR_INVALID, "conflicting-channel-keys",
                    "channel keys \"%.150s\" and \"%.150s\" address the same channel", first,
                    second);
            err_set_field(err, second);
            goto out;
        }
    rc = 0;
    goto out;
nomem:
    err_nomem(err);
out:
    free(owners);
    if (rc != 0) {
        free(*inputs);
        *inputs = NULL;
        *input_count = 0;
    }
    return rc;
}

/* What a query's answer is written as. */
enum answer_form { FORM_JSON, FORM_SVG };

/* Feeds `value` to the hash as tagged parts (two requests hash alike only
 * if they are the same JSON, members in the same order), without writing
 * it out as text first: for a small query json_dumps cost more than the
 * rest of the validator. Numbers go in as their bits. The request was
 * checked, so its depth is bounded. */
static void hash_json(struct sha256 *hash, const json_t *value)
{
    switch (json_typeof(value)) {
    case JSON_OBJECT: {
        const char *key;
        json_t *member;
        sha256_update(hash, "{", 1);
        json_object_foreach((json_t *)value, key, member)
        {
            sha256_update_part(hash, 'k', key, strlen(key));
            hash_json(hash, member);
        }
        sha256_update(hash, "}", 1);
        break;
    }
    case JSON_ARRAY: {
        size_t i;
        json_t *item;
        sha256_update(hash, "[", 1);
        json_array_foreach(value, i, item)
        {
            hash_json(hash, item);
        }
        sha256_update(hash, "]", 1);
        break;
    }
    case JSON_STRING:
        sha256_update_part(hash, 's', json_string_value(value), json_string_length(value));
        break;
    case JSON_INTEGER: {
        json_int_t integer = json_integer_value(value);
        sha256_update_part(hash, 'i', &integer, sizeof integer);
        break;
    }
    case JSON_REAL: {
        double real = json_real_value(value);
        sha256_update_part(hash, 'r', &real, sizeof real);
        break;
    }
    case JSON_TRUE:
        sha256_update(hash, "t", 1);
        break;
    case JSON_FALSE:
        sha256_update(hash, "f", 1);
        break;
    case JSON_NULL:
        sha256_update(hash, "n", 1);
        break;
    }
}

/* The answer's validator: a hash of what the answer is a function of. */
static void answer_tag(const struct rig *rig, const struct pose *pose, const json_t *request,
                       enum answer_form form, char tag[65])
{
    struct sha256 hash;
    sha256_init(&hash);
    static const char build[] = "dsond " DSOND_VERSION " " DSOND_COMMIT "\n";
    sha256_update(&hash, build, sizeof build - 1);
    /* The picture of a pose is another answer than its JSON. */
    if (form == FORM_SVG)
        sha256_update(&hash, "svg\n", 4);
    hash_json(&hash, request);
    /* The files, hashed when the rig was compiled. */
    sha256_update(&hash, rig->files_digest, sizeof rig->files_digest);
    /* The pose preset applied: its content hash and generation. */
    if (pose != NULL) {
        sha256_update_part(&hash, 'p', pose->sha256, strlen(pose->sha256));
        sha256_update_part(&hash, 'g', &pose->generation, sizeof pose->generation);
    }
    unsigned char digest[32];
    sha256_final(&hash, digest);
    static const char hex[] = "0123456789abcdef";
    for (int i = 0; i < 32; i++) {
        tag[i * 2] = hex[digest[i] >> 4];
        tag[i * 2 + 1] = hex[digest[i] & 15];
    }
    tag[64] = '\0';
}

/* ---- the query ------------------------------------------------------- */

static int run_query(struct rig_cache *rig_cache, struct cache *cache, const struct limits *limits,
                     json_t *request, enum answer_form form, char **text, size_t *len, char tag[65],
                     struct err *err)
{
    struct request_key *keys = NULL;
    size_t key_count = 0;
    struct eval_input *inputs = NULL;
    size_t input_count = 0;
    struct eval_result result = {0};
    struct rig_cache_entry *rig_entry = NULL, *pose_entry = NULL, *binding_entry = NULL;
    void *own_rig = NULL, *own_pose = NULL, *own_binding = NULL;
    const void *rig_value = NULL, *pose_value = NULL, *binding_value = NULL;
    const char **node_uris = NULL;
    json_t *unmatched = NULL;
    char *key = NULL, *pose_key = NULL;
    struct deadline deadline;
    int rc = -1;

    /* From here the query has limits->query_seconds; nothing is read
     * before the whole request is checked and its keys parsed. */
    deadline_start(&deadline, limits->query_seconds);
    if (check_request(request, err) != 0 || check_uris(request, err) != 0)
        return -1;
    json_t *figure = json_object_get(request, "figure");
    json_t *nodes = json_object_get(request, "nodes");
    json_t *channels = json_object_get(request, "channels");
    json_t *pose_uri = json_object_get(request, "pose");
    bool clamp = !json_is_false(json_object_get(request, "clamp"));
    bool strict = json_is_true(json_object_get(request, "strict"));
    struct answer_include include = {false, false};
    size_t included;
    json_t *what;
    json_array_foreach(json_object_get(request, "include"), included, what)
    {
        include.values = include.values || strcmp(json_string_value(what), "values") == 0;
        include.local = include.local || strcmp(json_string_value(what), "local") == 0;
    }
    if (channels != NULL && json_object_size(channels) > limits->channels_per_request) {
        err_set(err, ERR_TOO_LARGE, "too-many-channels",
                "the request has %zu channel keys; the limit is %zu (channels_per_request)",
                json_object_size(channels), limits->channels_per_request);
        err_set_field(err, "channels");
        return -1;
    }
    if (channels != NULL && parse_channels(channels, &keys, &key_count, err) != 0)
        return -1;
    unmatched = json_array();
    node_uris = calloc(json_array_size(nodes) + 1, sizeof *node_uris);
    key = rig_key(figure, nodes);
    if (unmatched == NULL || node_uris == NULL || key == NULL) {
        err_nomem(err);
        goto out;
    }
    size_t i;
    json_t *entry;
    json_array_foreach(nodes, i, entry)
    {
        node_uris[i] = json_string_value(entry);
    }
    struct rig_request rig_request = {
        limits,
        {figure != NULL ? json_string_value(figure) : NULL, node_uris, json_array_size(nodes)},
        &deadline};
    if (get_cached(rig_cache, key, cache, build_rig, free_rig, &rig_request, &rig_entry, &own_rig,
                   &rig_value, err) != 0)
        goto out;
    const struct rig *rig = rig_value;
    const struct pose *pose = NULL;
    if (pose_uri != NULL) {
        struct pose_request pose_request = {json_string_value(pose_uri)};
        if (asprintf(&pose_key, "pose\x1e%s", pose_request.uri) < 0) {
            pose_key = NULL;
            err_nomem(err);
            goto out;
        }
        if (get_cached(rig_cache, pose_key, cache, build_pose, pose_free, &pose_request,
                       &pose_entry, &own_pose, &pose_value, err) != 0)
            goto out;
        pose = pose_value;
    }
    const struct binding *binding = NULL;
    if (pose != NULL) {
        struct binding_request binding_request = {rig, pose};
        char *binding_key = NULL;
        if (asprintf(&binding_key, "bind\x1e%s\x1e%s", key, pose_key) < 0) {
            err_nomem(err);
            goto out;
        }
        int got = get_cached(rig_cache, binding_key, cache, build_binding, binding_free,
                             &binding_request, &binding_entry, &own_binding, &binding_value, err);
        free(binding_key);
        if (got != 0)
            goto out;
        binding = binding_value;
        if (binding->rig != rig) {
            /* Made for a rig since replaced by an identical one: make our own. */
            size_t bytes;
            char **depends = NULL;
            size_t depend_count = 0;
            if (build_binding(&binding_request, cache, &own_binding, &bytes, &depends,
                              &depend_count, err) != 0)
                goto out;
            for (size_t d = 0; d < depend_count; d++)
                free(depends[d]);
            free(depends);
            binding = own_binding;
        }
    }
    double time = json_number_value(json_object_get(request, "time"));
    if (bind_inputs(rig, pose, binding, time, keys, key_count, unmatched, &inputs, &input_count,
                    err) != 0)
        goto out;
    if (strict && json_array_size(unmatched) > 0) {
        err_set(err, ERR_UNPROCESSABLE, "unmatched-channel-keys",
                "%zu channel key(s) address no node of the hierarchy, first \"%.200s\"",
                json_array_size(unmatched), json_string_value(json_array_get(unmatched, 0)));
        err_set_field(err, json_string_value(json_array_get(unmatched, 0)));
        err_add_extra(err, "unmatched", json_incref(unmatched));
        goto out;
    }
    if (strict && rig->cycle_count > 0) {
        json_t *outputs = json_array();
        for (size_t c = 0; outputs != NULL && c < rig->cycle_count; c++)
            json_array_append_new(outputs, json_string(rig->cycle_outputs[c]));
        err_set(err, ERR_UNPROCESSABLE, "formula-cycle",
                "%zu formula(s) of the rig are on a cycle, first driving %.200s", rig->cycle_count,
                rig->cycle_outputs[0]);
        err_set_field(err, rig->cycle_outputs[0]);
        err_add_extra(err, "outputs", outputs);
        goto out;
    }
    /* A rig built by another request that this one waited for may have
     * used up its time. */
    if (deadline_check(&deadline, err) != 0 ||
        eval_run(rig, inputs, input_count, clamp, include.values, &result, err) != 0)
        goto out;
    if (form == FORM_SVG) {
        /* The picture's frame also fits the figure at its own values. */
        struct eval_result rest = {0};
        int drawn = eval_run(rig, NULL, 0, clamp, false, &rest, err) == 0 &&
                            svg_write_pose(rig, &result, &rest, text, len, err) == 0
                        ? 0
                        : -1;
        eval_result_free(&rest);
        if (drawn != 0)
            goto out;
    } else if (answer_write(rig, &result, unmatched, include, text, len, err) != 0) {
        goto out;
    }
    if (tag != NULL)
        answer_tag(rig, pose, request, form, tag);
    rc = 0;
out:
    eval_result_free(&result);
    free(inputs);
    request_keys_free(keys, key_count);
    json_decref(unmatched);
    free(node_uris);
    free(key);
    free(pose_key);
    rig_cache_release(rig_cache, rig_entry);
    rig_cache_release(rig_cache, pose_entry);
    rig_cache_release(rig_cache, binding_entry);
    binding_free(own_binding);
    rig_free(own_rig);
    pose_free(own_pose);
    return rc;
}

int query_transforms_text(struct rig_cache *rig_cache, struct cache *cache,
                          const struct limits *limits, json_t *request, char **text, size_t *len,
                          char tag[65], struct err *err)
{
    return run_query(rig_cache, cache, limits, request, FORM_JSON, text, len, tag, err);
}

int query_transforms_svg(struct rig_cache *rig_cache, struct cache *cache,
                         const struct limits *limits, json_t *request, char **text, size_t *len,
                         char tag[65], struct err *err)
{
    return run_query(rig_cache, cache, limits, request, FORM_SVG, text, len, tag, err);
}

int query_transforms(struct cache *cache, const struct limits *limits, json_t *request,
                     json_t **answer, struct err *err)
{
    char *text = NULL;
    size_t len = 0;
    if (query_transforms_text(NULL, cache, limits, request, &text, &len, NULL, err) != 0)
        return -1;
    json_error_t parse_error;
    *answer = json_loadb(text, len, 0, &parse_error);
    free(text);
    if (*answer == NULL)
        return err_set(err, ERR_INTERNAL, "internal", "the answer is not JSON: %s",
                       parse_error.text);
    return 0;
}
