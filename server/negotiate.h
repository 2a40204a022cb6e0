/*
 * negotiate: what a request says it accepts and what it sends, read by
 * RFC 9110's rules: Accept, Accept-Encoding, Content-Type and
 * Content-Encoding of bodies, and the entity-tag lists of If-Match and
 * If-None-Match. Pure functions of header text; a field given on several
 * lines is passed as one list (the lines joined with ", ").
 */
#ifndef DSOND_NEGOTIATE_H
#define DSOND_NEGOTIATE_H

#include <stdbool.h>
#include <stddef.h>

/*
 * Whether media type `type` ("application/json") is acceptable under
 * `accept`, an Accept field (NULL or empty: anything is). The most specific
 * range that matches decides (type/subtype over type/ * over * / *), and a
 * q of 0 refuses: "* / *, application/json;q=0" refuses JSON. Media type
 * parameters other than q are not compared. An element that does not parse
 * is skipped.
 */
bool negotiate_accepts_type(const char *accept, const char *type);

enum negotiate_coding {
    NEGOTIATE_IDENTITY = 0,
    NEGOTIATE_GZIP,    /* RFC 1952 */
    NEGOTIATE_DEFLATE, /* HTTP's "deflate": the zlib format, RFC 1950 */
    NEGOTIATE_NONE     /* nothing dsond can send is acceptable */
};

/*
 * The content coding of an answer under `accept_encoding`, an
 * Accept-Encoding field (NULL: identity; empty: identity only, as RFC 9110
 * says). `worth_it`: the answer is large enough to compress. Among the
 * acceptable codings, the highest q wins; gzip over deflate, and a coding
 * over identity, at equal q (identity not named counts least: "gzip;q=0.5"
 * still asks for gzip); when the answer is not worth compressing,
 * identity unless it is refused ("identity;q=0", or "*;q=0" without an
 * identity element). NEGOTIATE_NONE when identity is refused and neither
 * gzip (or x-gzip) nor deflate is acceptable.
 */
enum negotiate_coding negotiate_coding(const char *accept_encoding, bool worth_it);

/* "gzip" or "deflate" for what Content-Encoding says; NULL for identity and NONE. */
const char *negotiate_coding_name(enum negotiate_coding coding);

/* The media types a write's body may be labelled with, for messages. */
#define NEGOTIATE_UPLOAD_TYPES                                                                     \
    "application/json, application/gzip, application/x-gzip, application/zlib or "                 \
    "application/octet-stream"

/*
 * Whether a Content-Type field names one of the upload kinds above (case
 * aside, parameters such as charset ignored). Not the three types that a
 * web form or a cross-origin request without a preflight may send
 * (application/x-www-form-urlencoded, multipart/form-data, text/plain).
 */
bool negotiate_upload_type(const char *content_type);

/* The media types a bundle's body (POST /v1/bundles) may be labelled with. */
#define NEGOTIATE_BUNDLE_TYPES                                                                     \
    "application/zip, application/x-zip-compressed, application/x-tar, application/gzip, "         \
    "application/x-gzip or application/octet-stream"

/* Whether a Content-Type field names an archive kind above (as
 * negotiate_upload_type reads it). */
bool negotiate_bundle_type(const char *content_type);

/*
 * Whether a request's Content-Encoding field is one dsond decodes:
 * "identity", "gzip", "x-gzip" or "deflate", at most one coding besides
 * identity. (The body's bytes then say which it is, as for every upload.)
 */
bool negotiate_request_coding(const char *content_encoding);

/* Whether an entity-tag list is "*". */
bool negotiate_etag_is_any(const char *list);

/*
 * Whether an entity-tag list (If-Match, If-None-Match; "*" aside) names the
 * tag whose opaque part (unquoted) is `tag`. Weak comparison ignores "W/";
 * strong comparison (If-Match) never matches a weak tag. Unquoted tags,
 * which some clients send, are compared as they are; a tag whose closing
 * quote is missing ends the list.
 */
bool negotiate_etag_listed(const char *list, const char *tag, bool weak);

#endif
