/*
 * channel_key: parsing request channel keys into (which node, which slot).
 */
#include "channel_key.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dson.h"

int channel_key_property(const char *property, int *slot)
{
    char buffer[64];
    size_t len = strlen(property);
    if (len == 0 || len >= sizeof buffer)
        return -1;
    memcpy(buffer, property, len + 1);
    /* Animations append the channel attribute: rotation/x/value. */
    if (len > 6 && strcmp(buffer + len - 6, "/value") == 0)
        buffer[len - 6] = '\0';
    if (strcmp(buffer, "general_scale") == 0 || strcmp(buffer, "scale/general") == 0) {
        *slot = dson_slot(DSON_GENERAL_SCALE, 0);
        return 0;
    }
    char *slash = strchr(buffer, '/');
    if (slash == NULL || slash[1] == '\0' || slash[2] != '\0')
        return -1;
    *slash = '\0';
    enum dson_property parsed;
    if (dson_property_parse(buffer, &parsed) != 0 || parsed == DSON_GENERAL_SCALE)
        return -1;
    int axis = slash[1] == 'x' ? 0 : slash[1] == 'y' ? 1 : slash[1] == 'z' ? 2 : -1;
    if (axis < 0)
        return -1;
    *slot = dson_slot(parsed, axis);
    return 0;
}

void channel_key_free(struct channel_key *key)
{
    if (key == NULL)
        return;
    free(key->node);
    free(key->file_path);
    free(key->node_id);
    free(key->modifier);
    memset(key, 0, sizeof *key);
}

static int invalid_channel_key(const char *text, struct err *err, const char *why)
{
    err_set(err, ERR_INVALID, "invalid-channel-key", "channel key \"%.200s\": %s", text, why);
    err_set_field(err, text);
    return -1;
}

static int parse_key(const char *text, bool strict, struct channel_key *out, struct err *err)
{
    struct uri parsed;
    int rc = -1;
    memset(out, 0, sizeof *out);
    if (strchr(text, '?') == NULL)
        return invalid_channel_key(text, err, "there is no '?PROPERTY' part");
    /* A request's key is parsed strictly: "%zz" and "%4" would otherwise stay
     * in the id as written, and the key be listed as unmatched. */
    if ((strict ? uri_parse_strict : uri_parse)(text, &parsed, err) != 0) {
        /* Text that is not UTF-8 keeps its own code: it says what to fix. */
        if (err != NULL && err->kind == ERR_INVALID && strcmp(err->code, "invalid-utf8") == 0) {
            err_set_field(err, text);
        } else if (err != NULL && err->kind == ERR_INVALID) {
            char why[sizeof err->detail];
            (void)snprintf(why, sizeof why, "%s", err->detail);
            long long offset = err->offset;
            invalid_channel_key(text, err, why);
            err_set_offset(err, offset);
        }
        return -1;
    }
    if (parsed.property == NULL || parsed.property[0] == '\0') {
        invalid_channel_key(text, err, "the property after '?' is empty");
        goto out;
    }
    bool is_value =
        strcmp(parsed.property, "value") == 0 || strcmp(parsed.property, "value/value") == 0;
    if (is_value) {
        out->slot = CHANNEL_KEY_VALUE;
    } else if (channel_key_property(parsed.property, &out->slot) != 0) {
        err_set(err, ERR_INVALID, "unknown-property",
                "channel key \"%.200s\": property \"%.60s\" is not one of "
                "translation|rotation|scale|center_point|end_point|orientation + /x|/y|/z, "
                "scale/general or general_scale",
                text, parsed.property);
        err_set_field(err, text);
        goto out;
    }
    out->scheme = parsed.scheme;
    const char *node_path = parsed.node_path;
    if (node_path != NULL && strncmp(node_path, "@selection", 10) == 0 &&
        (node_path[10] == '\0' || node_path[10] == '/')) {
        bool modifier_ok = is_value && parsed.node_selector != NULL &&
                           parsed.node_selector[0] != '\0' &&
                           strchr(parsed.node_selector, '/') == NULL;
        if ((parsed.node_selector != NULL && !modifier_ok) ||
            (parsed.file_path != NULL && parsed.file_path[0] != '\0') || parsed.asset_id != NULL) {
            invalid_channel_key(text, err,
                                "an @selection key addresses a node's own channels only");
            goto out;
        }
        out->form = CHANNEL_KEY_SELECTION;
        out->node = strdup(node_path[10] == '/' ? node_path + 11 : "");
        if (out->node == NULL)
            goto nomem;
        if (modifier_ok && (out->modifier = strdup(parsed.node_selector)) == NULL)
            goto nomem;
    } else if (parsed.asset_id != NULL) {
        if (parsed.asset_id[0] == '\0') {
            invalid_channel_key(text, err, "the node id after '#' is empty");
            goto out;
        }
        out->form = CHANNEL_KEY_URI;
        out->file_path = strdup(parsed.file_path != NULL ? parsed.file_path : "");
        out->node_id = strdup(parsed.asset_id);
        if (out->file_path == NULL || out->node_id == NULL)
            goto nomem;
    } else {
        /* "NODE?PROP", or "NODE:?PROP" with the node written as a node path. */
        const char *node = parsed.node_path != NULL ? parsed.node_path : parsed.file_path;
        if (parsed.node_path != NULL && parsed.file_path != NULL && parsed.file_path[0] != '\0') {
            invalid_channel_key(text, err, "a file path needs '#ID' after it");
            goto out;
        }
        if (parsed.explicit_scheme) {
            invalid_channel_key(text, err, "name:// and id:// keys must start at @selection");
            goto out;
        }
        if (node == NULL || node[0] == '\0') {
            invalid_channel_key(text, err, "the node before '?' is empty");
            goto out;
        }
        out->form = CHANNEL_KEY_NODE;
        out->node = strdup(node);
        if (out->node == NULL)
            goto nomem;
    }
    rc = 0;
    goto out;
nomem:
    err_nomem(err);
out:
    if (rc != 0)
        channel_key_free(out);
    uri_free(&parsed);
    return rc;
}

int channel_key_parse(const char *text, struct channel_key *out, struct err *err)
{
    return parse_key(text, true, out, err);
}

int channel_key_parse_document(const char *text, struct channel_key *out, struct err *err)
{
    return parse_key(text, false, out, err);
}
