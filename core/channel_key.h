/*
 * channel_key: the keys of a transform request's "channels" object.
 *
 * Three forms address one transform channel of one node:
 *   NODE?PROPERTY                    NODE = id (or, failing that, name) of a
 *                                    node in the request's hierarchy, percent-
 *                                    encoded as ids are in DSON URIs
 *   FILE#ID?PROPERTY                 a DSON URI; "#ID?..." is the context file
 *                                    (an optional "NODE:" prefix is allowed)
 *   name://@selection/NAME:?PROPERTY the pose-preset form; @selection is the
 *                                    request's figure, "name://@selection:?..."
 *                                    the figure itself; id:// searches by id
 * PROPERTY is translation|rotation|scale|center_point|end_point|orientation
 * followed by /x, /y or /z, or scale/general (also general_scale); a trailing
 * /value is allowed.
 *
 * PROPERTY "value" addresses a modifier's dial instead (slot
 * CHANNEL_KEY_VALUE): MODIFIER?value (an id, else a name, of the figure's
 * modifiers), FILE#MODIFIER?value, and the preset form
 * name://@selection#NAME:?value/value (a name, else an id).
 */
#ifndef DSOND_CHANNEL_KEY_H
#define DSOND_CHANNEL_KEY_H

#include "err.h"
#include "uri.h"

enum channel_key_form { CHANNEL_KEY_NODE = 0, CHANNEL_KEY_URI, CHANNEL_KEY_SELECTION };

/* channel_key.slot of a modifier's "value". */
#define CHANNEL_KEY_VALUE (-1)

struct channel_key {
    enum channel_key_form form;
    enum uri_scheme scheme; /* SELECTION: match path components by name or by id */
    char *node;             /* NODE: decoded id-or-name; SELECTION: path below
                               @selection ("" = the selection itself), '/'-separated */
    char *file_path;        /* URI: decoded file path, "" = the context file */
    char *node_id;          /* URI: decoded node id */
    char *modifier;         /* SELECTION with slot CHANNEL_KEY_VALUE: the decoded NAME after
                               '#' ("@selection#NAME:"), NULL otherwise */
    int slot;               /* channel slot (see dson_slot), or CHANNEL_KEY_VALUE */
};

/*
 * Parses `text` into `out` (new members; release with channel_key_free).
 * Errors (ERR_INVALID, field = the key): "invalid-channel-key" for a key of
 * none of the forms or one that is not a URI (a control character, %00, a
 * '%' not followed by two hex digits: keys are parsed with
 * uri_parse_strict; offset = where), "invalid-utf8" for a key that
 * decodes to text that is not UTF-8, "unknown-property" for a property
 * outside the list; ERR_INTERNAL.
 */
int channel_key_parse(const char *text, struct channel_key *out, struct err *err);

/* channel_key_parse for a key a document wrote (a pose preset's animation
 * url): a '%' not followed by two hex digits stays as written, as in every
 * other reference of a document (uri_decode). */
int channel_key_parse_document(const char *text, struct channel_key *out, struct err *err);

/* Parses a property path ("rotation/x", "scale/general/value") into a slot.
 * Returns 0, or -1 when it is not a transform channel. */
int channel_key_property(const char *property, int *slot);

/* Releases members and zeroes. Accepts NULL. */
void channel_key_free(struct channel_key *key);

#endif
