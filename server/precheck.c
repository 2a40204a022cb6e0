/*
 * precheck: the framing tracker that checks each request head before
 * libmicrohttpd parses it, and the recv(2) through which libmicrohttpd
 * reads (see precheck.h).
 */
#define _GNU_SOURCE
#include "precheck.h"

#include <errno.h>
#include <stdatomic.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/resource.h>
#include <sys/socket.h>

#include "hex.h"

/* A chunk-size line (size and extensions) at most: libmicrohttpd's own
 * bound is its connection memory; a real client writes a few bytes. */
#define PRECHECK_CHUNK_LINE_MAX 4096u
/* Descriptors the table holds at most, whatever RLIMIT_NOFILE says. */
#define PRECHECK_FD_MAX (1u << 20)

enum state {
    ST_HEAD,       /* a request line and headers */
    ST_BODY,       /* `remaining` bytes of a Content-Length body */
    ST_CHUNK_SIZE, /* a chunk-size line */
    ST_CHUNK_DATA, /* `remaining` bytes of a chunk */
    ST_CHUNK_END,  /* the line end after a chunk's data */
    ST_TRAILER,    /* trailer lines up to an empty one */
    ST_OPAQUE,     /* not looked at any more (see precheck.h) */
    ST_REFUSED
};

struct precheck_stream {
    struct precheck_options options;
    enum state state;
    char *line; /* the line being read, without its LF */
    size_t line_len, line_capacity;
    bool seen_cr;        /* ST_CHUNK_END: its CR */
    size_t head_bytes;   /* of the head being read, its lines so far included */
    unsigned head_lines; /* lines of it read (0: the request line is to come) */
    unsigned lengths;    /* Content-Length fields */
    uint64_t length;     /* the first one's value */
    bool lengths_differ;
    unsigned encodings; /* Transfer-Encoding fields */
    bool chunked;       /* the only one says exactly chunked */
    bool unframable;    /* the head holds what dsond refuses and closes on */
    uint64_t remaining;
    size_t finished; /* requests whose last byte the last feed held */
    int status;      /* ST_REFUSED: the answer */
    const char *code;
    char detail[200];
};

struct precheck_stream *precheck_stream_new(const struct precheck_options *options)
{
    struct precheck_stream *s = calloc(1, sizeof *s);
    if (s == NULL)
        return NULL;
    s->options = *options;
    s->state = ST_HEAD;
    return s;
}

void precheck_stream_free(struct precheck_stream *stream)
{
    if (stream == NULL)
        return;
    free(stream->line);
    free(stream);
}

bool precheck_stream_opaque(const struct precheck_stream *stream)
{
    return stream->state == ST_OPAQUE;
}

static enum precheck_verdict refuse(struct precheck_stream *s, struct precheck_refusal *r,
                                    int status, const char *code)
{
    s->state = ST_REFUSED;
    s->status = status;
    s->code = code;
    r->status = status;
    r->code = code;
    r->detail = s->detail;
    return PRECHECK_REFUSE;
}

static bool is_blank(char c)
{
    return c == ' ' || c == '\t';
}

/* RFC 9110's tchar. */
static bool is_token_char(unsigned char c)
{
    return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') ||
           (c != '\0' && strchr("!#$%&'*+-.^_`|~", c) != NULL);
}

/* Trims blanks off [*start, *end). */
static void trim(const char **start, const char **end)
{
    while (*start < *end && is_blank(**start))
        (*start)++;
    while (*end > *start && is_blank((*end)[-1]))
        (*end)--;
}

/* The request line: METHOD SP TARGET SP HTTP/1.x. A version that is not
 * HTTP/1.x libmicrohttpd answers itself; 1.2 to 1.9 dsond does. */
static enum precheck_verdict request_line(struct precheck_stream *s, const char *line, size_t len,
                                          struct precheck_refusal *r)
{
    const char *end = line + len;
    const char *first = memchr(line, ' ', len);
    const char *last = first;
    for (const char *p = first; p != NULL && p < end; p = memchr(p + 1, ' ', (size_t)(end - p - 1)))
        last = p;
    if (memchr(line, '\0', len) != NULL) {
        s->unframable = true; /* dsond's to judge: a NUL in the target is invalid-path */
        return PRECHECK_PASS;
    }
    if (first == NULL) {
        (void)snprintf(s->detail, sizeof s->detail,
                       "the request line has no space: a request line is METHOD TARGET HTTP/1.1");
        return refuse(s, r, 400, "invalid-path");
    }
    if (last == first) {
        (void)snprintf(s->detail, sizeof s->detail,
                       "the request line has no HTTP version (HTTP/0.9); dsond speaks HTTP/1.1 and "
                       "HTTP/1.0");
        return refuse(s, r, 505, "http-version-not-supported");
    }
    size_t target_len = (size_t)(last - first - 1);
    if (target_len > s->options.max_target_bytes) {
        (void)snprintf(
            s->detail, sizeof s->detail,
            "the request target has %zu bytes, past the limit of %zu (max_target_bytes; many "
            "channel keys fit in the body of POST /v1/transforms)",
            target_len, s->options.max_target_bytes);
        return refuse(s, r, 414, "uri-too-long");
    }
    const char *version = last + 1;
    size_t version_len = (size_t)(end - version);
    if (version_len == 0) {
        (void)snprintf(s->detail, sizeof s->detail,
                       "the request line ends in a space: its target would hold a space");
        return refuse(s, r, 400, "invalid-path");
    }
    if (version_len != 8 || strncmp(version, "HTTP/1.", 7) != 0 || version[7] < '0' ||
        version[7] > '9') {
        (void)snprintf(s->detail, sizeof s->detail,
                       "the request line names %.20s%s; dsond speaks HTTP/1.1 and HTTP/1.0",
                       version_len > 0 ? version : "no version", version_len > 20 ? "..." : "");
        for (char *p = s->detail; *p != '\0'; p++)
            if ((unsigned char)*p < 0x20 || (unsigned char)*p >= 0x7f)
                *p = '?';
        return refuse(s, r, 505, "http-version-not-supported");
    }
    return PRECHECK_PASS;
}

/* The decimal digits of a Content-Length: its value, or why not. */
static enum precheck_verdict content_length(struct precheck_stream *s, const char *value,
                                            const char *end, struct precheck_refusal *r)
{
    /* Blanks before the digits only: libmicrohttpd refuses any after. */
    while (value < end && is_blank(*value))
        value++;
    uint64_t n = 0;
    bool overflow = false;
    const char *p = value;
    for (; p < end && *p >= '0' && *p <= '9'; p++) {
        unsigned digit = (unsigned)(*p - '0');
        overflow = overflow || n > (UINT64_MAX - digit) / 10;
        n = n * 10 + digit;
    }
    if (p == value || p != end) {
        (void)snprintf(s->detail, sizeof s->detail,
                       "Content-Length \"%.40s\" is not a number of bytes (decimal digits alone)",
                       value);
        for (char *c = s->detail; *c != '\0'; c++)
            if ((unsigned char)*c < 0x20 || (unsigned char)*c >= 0x7f)
                *c = '?';
        return refuse(s, r, 400, "invalid-content-length");
    }
    if (overflow) {
        (void)snprintf(s->detail, sizeof s->detail,
                       "Content-Length %.40s is past 2^64 bytes, past any body limit", value);
        return refuse(s, r, 413, "body-too-large");
    }
    if (s->lengths > 0 && n != s->length)
        s->lengths_differ = true;
    if (s->lengths == 0)
        s->length = n;
    s->lengths++;
    return PRECHECK_PASS;
}

static enum precheck_verdict header_line(struct precheck_stream *s, const char *line, size_t len,
                                         struct precheck_refusal *r)
{
    if (is_blank(line[0]) || memchr(line, '\0', len) != NULL) {
        s->unframable = true; /* a folded line or a NUL: dsond refuses it */
        return PRECHECK_PASS;
    }
    const char *colon = memchr(line, ':', len);
    if (colon == NULL) {
        (void)snprintf(s->detail, sizeof s->detail,
                       "header line %u has no colon: a header is NAME: VALUE", s->head_lines);
        return refuse(s, r, 400, "invalid-header");
    }
    for (const char *p = line; p < colon; p++)
        if (!is_token_char((unsigned char)*p)) {
            s->unframable = true; /* a name that is not a token: dsond refuses it */
            return PRECHECK_PASS;
        }
    size_t name_len = (size_t)(colon - line);
    const char *value = colon + 1, *end = line + len;
    if (name_len == 14 && strncasecmp(line, "Content-Length", 14) == 0)
        return content_length(s, value, end, r);
    if (name_len == 17 && strncasecmp(line, "Transfer-Encoding", 17) == 0) {
        trim(&value, &end);
        s->encodings++;
        s->chunked = s->encodings == 1 && end - value == 7 && strncasecmp(value, "chunked", 7) == 0;
    }
    return PRECHECK_PASS;
}

/* The head is whole: how its body is framed, as libmicrohttpd frames it. */
static void head_done(struct precheck_stream *s)
{
    if (s->unframable || s->lengths_differ || (s->encodings > 0 && !s->chunked) ||
        (s->encodings > 0 && s->lengths > 0))
        s->state = ST_OPAQUE;
    else if (s->chunked)
        s->state = ST_CHUNK_SIZE;
    else if (s->lengths > 0 && s->length > 0) {
        s->state = ST_BODY;
        s->remaining = s->length;
    } else {
        s->state = ST_HEAD;
        s->finished++;
    }
    s->head_bytes = 0;
    s->head_lines = 0;
    s->lengths = s->encodings = 0;
    s->length = 0;
    s->lengths_differ = s->chunked = s->unframable = false;
}

static enum precheck_verdict chunk_size_line(struct precheck_stream *s, const char *line,
                                             size_t len, struct precheck_refusal *r)
{
    const char *p = line, *end = line + len;
    uint64_t n = 0;
    bool overflow = false;
    for (; p < end && hex_value(*p) >= 0; p++) {
        overflow = overflow || n > (UINT64_MAX >> 4);
        n = (n << 4) | (uint64_t)hex_value(*p);
    }
    /* Digits, then the line's end or an extension: libmicrohttpd takes no
     * blank before the ';' nor after the digits. */
    if (p == line || (p < end && *p != ';')) {
        (void)snprintf(s->detail, sizeof s->detail,
                       "a chunk size \"%.40s\" that is not hexadecimal digits", line);
        for (char *c = s->detail; *c != '\0'; c++)
            if ((unsigned char)*c < 0x20 || (unsigned char)*c >= 0x7f)
                *c = '?';
        return refuse(s, r, 400, "invalid-transfer-encoding");
    }
    if (overflow) {
        (void)snprintf(s->detail, sizeof s->detail,
                       "a chunk of 2^64 bytes or more, past any body limit");
        return refuse(s, r, 413, "body-too-large");
    }
    s->state = n == 0 ? ST_TRAILER : ST_CHUNK_DATA;
    s->remaining = n;
    s->head_bytes = 0; /* trailers are bounded as a head is */
    return PRECHECK_PASS;
}

/* One whole line (its LF and any CR before it taken off). */
static enum precheck_verdict line_done(struct precheck_stream *s, const char *line, size_t len,
                                       struct precheck_refusal *r)
{
    /* A CR inside a line ends nothing: libmicrohttpd refuses it. */
    if (len > 0 && memchr(line, '\r', len) != NULL) {
        bool request_line = s->state == ST_HEAD && s->head_lines == 0;
        (void)snprintf(s->detail, sizeof s->detail, "a CR inside a %s, not before its LF",
                       request_line                ? "request line"
                       : s->state == ST_CHUNK_SIZE ? "chunk-size line"
                                                   : "header line");
        return refuse(s, r, 400,
                      request_line                ? "invalid-path"
                      : s->state == ST_CHUNK_SIZE ? "invalid-transfer-encoding"
                                                  : "invalid-header");
    }
    switch (s->state) {
    case ST_HEAD:
        if (len == 0 && s->head_lines == 0) {
            s->head_bytes = 0; /* line ends before a request line are skipped */
            return PRECHECK_PASS;
        }
        if (len == 0) {
            head_done(s);
            return PRECHECK_PASS;
        }
        s->head_lines++;
        return s->head_lines == 1 ? request_line(s, line, len, r) : header_line(s, line, len, r);
    case ST_CHUNK_SIZE:
        return chunk_size_line(s, line, len, r);
    case ST_TRAILER:
        if (len == 0) {
            s->state = ST_HEAD;
            s->head_bytes = 0;
            s->finished++;
            return PRECHECK_PASS;
        }
        /* Trailer fields are header fields: libmicrohttpd takes them so. */
        if (is_blank(line[0]) || memchr(line, '\0', len) != NULL) {
            s->state = ST_OPAQUE;
            return PRECHECK_PASS;
        }
        if (memchr(line, ':', len) == NULL) {
            (void)snprintf(
                s->detail, sizeof s->detail,
                "a trailer line of the chunked body has no colon: a trailer is NAME: VALUE");
            return refuse(s, r, 400, "invalid-header");
        }
        return PRECHECK_PASS;
    default:
        return PRECHECK_PASS;
    }
}

/* The line being read is past its bound: the refusal. */
static enum precheck_verdict line_too_long(struct precheck_stream *s, struct precheck_refusal *r)
{
    if (s->state == ST_CHUNK_SIZE) {
        (void)snprintf(s->detail, sizeof s->detail, "a chunk-size line past %u bytes",
                       PRECHECK_CHUNK_LINE_MAX);
        return refuse(s, r, 400, "invalid-transfer-encoding");
    }
    if (s->state == ST_HEAD && s->head_lines == 0) {
        /* Still the request line: its target, when that is what is long. */
        const char *space = s->line_len > 0 ? memchr(s->line, ' ', s->line_len) : NULL;
        size_t target = space != NULL ? s->line_len - (size_t)(space + 1 - s->line) : 0;
        if (target > s->options.max_target_bytes) {
            (void)snprintf(s->detail, sizeof s->detail,
                           "the request target has more than %zu bytes (max_target_bytes; many "
                           "channel keys fit in the body of POST /v1/transforms)",
                           s->options.max_target_bytes);
            return refuse(s, r, 414, "uri-too-long");
        }
    }
    (void)snprintf(s->detail, sizeof s->detail,
                   "the request line and headers have more than %zu bytes (max_head_bytes)",
                   s->options.max_head_bytes);
    return refuse(s, r, 431, "headers-too-large");
}

/* Appends `n` bytes to the line; false when out of memory. */
static bool line_append(struct precheck_stream *s, const char *bytes, size_t n)
{
    if (n == 0)
        return true;
    if (s->line_len + n > s->line_capacity) {
        size_t capacity = s->line_capacity == 0 ? 256 : s->line_capacity;
        while (capacity < s->line_len + n)
            capacity *= 2;
        char *bigger = realloc(s->line, capacity);
        if (bigger == NULL)
            return false;
        s->line = bigger;
        s->line_capacity = capacity;
    }
    memcpy(s->line + s->line_len, bytes, n);
    s->line_len += n;
    return true;
}

enum precheck_verdict precheck_stream_feed(struct precheck_stream *s, const char *bytes, size_t len,
                                           size_t *keep, struct precheck_refusal *refusal)
{
    size_t at = 0;
    /* Where the request being read began in these bytes; 0 when before them. */
    size_t request_start = 0;
    *keep = 0;
    s->finished = 0;
    while (at < len) {
        switch (s->state) {
        case ST_OPAQUE:
            return PRECHECK_PASS;
        case ST_REFUSED:
            return refuse(s, refusal, s->status, s->code);
        case ST_BODY:
        case ST_CHUNK_DATA: {
            size_t take = s->remaining < (uint64_t)(len - at) ? (size_t)s->remaining : len - at;
            at += take;
            s->remaining -= take;
            if (s->remaining == 0) {
                s->finished += s->state == ST_BODY;
                s->state = s->state == ST_BODY ? ST_HEAD : ST_CHUNK_END;
                s->seen_cr = false;
            }
            continue;
        }
        case ST_CHUNK_END: {
            char c = bytes[at++];
            if (c == '\r' && !s->seen_cr)
                s->seen_cr = true;
            else if (c == '\n')
                s->state = ST_CHUNK_SIZE;
            else {
                (void)snprintf(
                    s->detail, sizeof s->detail,
                    "a chunk's data is not followed by its line end (its size is wrong)");
                *keep = request_start;
                return refuse(s, refusal, 400, "invalid-transfer-encoding");
            }
            continue;
        }
        default:
            break;
        }
        /* A line state: up to the next LF (taken too), or all there is. */
        if (s->state == ST_HEAD && s->head_bytes == 0 && s->line_len == 0)
            request_start = at; /* a request begins here */
        const char *lf = memchr(bytes + at, '\n', len - at);
        size_t piece = lf != NULL ? (size_t)(lf - (bytes + at)) + 1 : len - at;
        bool chunk_line = s->state == ST_CHUNK_SIZE;
        size_t bound = chunk_line ? PRECHECK_CHUNK_LINE_MAX : s->options.max_head_bytes;
        size_t used = (chunk_line ? 0 : s->head_bytes) + s->line_len;
        if (used + piece > bound) {
            /* What fits is kept, so that a long request line tells its target. */
            line_append(s, bytes + at, bound > used ? bound - used : 0);
            *keep = request_start;
            return line_too_long(s, refusal);
        }
        if (!line_append(s, bytes + at, lf != NULL ? piece - 1 : piece)) {
            (void)snprintf(s->detail, sizeof s->detail, "out of memory reading the request head");
            *keep = request_start;
            return refuse(s, refusal, 431, "headers-too-large");
        }
        at += piece;
        if (lf == NULL)
            break;
        if (!chunk_line)
            s->head_bytes += s->line_len + 1;
        size_t line_len = s->line_len;
        if (line_len > 0 && s->line[line_len - 1] == '\r')
            line_len--;
        s->line_len = 0;
        if (line_done(s, s->line != NULL ? s->line : "", line_len, refusal) == PRECHECK_REFUSE) {
            *keep = request_start;
            return PRECHECK_REFUSE;
        }
    }
    return PRECHECK_PASS;
}

/* ---- the sockets ---------------------------------------------------- */

/* A registered socket's tracker, and what its refusal needs. */
struct socket_stream {
    struct precheck_stream *stream;
    void *owner;
    /* Refused behind complete requests: answered once libmicrohttpd has
     * answered these many (precheck_answered). */
    size_t pending;
    struct precheck_refusal refusal;
};

/* Descriptor → its socket_stream. A slot is set and cleared by the thread
 * that owns the connection (libmicrohttpd's, which also reads it); the
 * table is made once and kept for the process, since a read on another
 * thread (not a connection's) may look at it at any time. */
static _Atomic(struct socket_stream *) *table;
static size_t table_size;
static struct precheck_options current;
static atomic_bool running;

static void socket_stream_free(struct socket_stream *s)
{
    if (s == NULL)
        return;
    precheck_stream_free(s->stream);
    free(s);
}

int precheck_start(const struct precheck_options *options, struct err *err)
{
    if (table == NULL) {
        struct rlimit limit;
        size_t size = 65536;
        if (getrlimit(RLIMIT_NOFILE, &limit) == 0) {
            rlim_t most = limit.rlim_max != RLIM_INFINITY && limit.rlim_max > limit.rlim_cur
                              ? limit.rlim_max
                              : limit.rlim_cur;
            size = most == RLIM_INFINITY || most > PRECHECK_FD_MAX ? PRECHECK_FD_MAX : (size_t)most;
        }
        table = calloc(size, sizeof *table);
        if (table == NULL)
            return err_nomem(err);
        table_size = size;
    }
    current = *options;
    atomic_store(&running, true);
    return 0;
}

void precheck_stop(void)
{
    atomic_store(&running, false);
    /* libmicrohttpd has stopped: what it did not say it closed goes now,
     * so that no later socket of that number is read as a connection. */
    for (size_t fd = 0; table != NULL && fd < table_size; fd++)
        socket_stream_free(atomic_exchange(&table[fd], NULL));
}

int precheck_open(int fd, void *owner)
{
    if (!atomic_load(&running) || fd < 0 || (size_t)fd >= table_size)
        return -1;
    struct socket_stream *s = calloc(1, sizeof *s);
    if (s == NULL || (s->stream = precheck_stream_new(&current)) == NULL) {
        free(s);
        return -1;
    }
    s->owner = owner;
    socket_stream_free(atomic_exchange(&table[fd], s));
    return 0;
}

static void refuse_socket(int fd, struct socket_stream *s)
{
    s->refusal.fd = fd;
    s->refusal.owner = s->owner;
    if (current.refuse != NULL && atomic_load(&running))
        current.refuse(current.context, &s->refusal);
}

void precheck_answered(int fd)
{
    struct socket_stream *s = fd >= 0 && (size_t)fd < table_size
                                  ? atomic_load_explicit(&table[fd], memory_order_acquire)
                                  : NULL;
    if (s == NULL || s->pending == 0)
        return;
    if (--s->pending == 0)
        refuse_socket(fd, s);
}

void precheck_close(int fd)
{
    if (fd < 0 || (size_t)fd >= table_size)
        return;
    socket_stream_free(atomic_exchange(&table[fd], NULL));
}

/*
 * What a refused connection reads: nothing, while the client has a moment
 * to read the answer. Its bytes are dropped (closing on unread input would
 * reset the connection, and the answer with it); the sweeper shuts the
 * socket a second after the refusal (CONNS_LINGER_SECONDS), or the client
 * closes, and libmicrohttpd reads that end and closes.
 */
static ssize_t refused_read(int fd, void *buffer, size_t len, int flags)
{
    ssize_t n = recvfrom(fd, buffer, len, flags, NULL, NULL);
    if (n > 0) {
        errno = EAGAIN;
        return -1;
    }
    return n;
}

/*
 * libmicrohttpd's reads. Its calls of recv bind to this definition; the
 * bytes come from recvfrom, which it does not call (so no loop), and a
 * socket that is not registered is read as it would have been.
 */
ssize_t recv(int fd, void *buffer, size_t len, int flags)
{
    struct socket_stream *s = fd >= 0 && (size_t)fd < table_size
                                  ? atomic_load_explicit(&table[fd], memory_order_acquire)
                                  : NULL;
    if (s == NULL || (flags & MSG_PEEK) != 0 || precheck_stream_opaque(s->stream) ||
        !atomic_load_explicit(&running, memory_order_relaxed))
        return recvfrom(fd, buffer, len, flags, NULL, NULL);
    if (s->stream->state == ST_REFUSED)
        return refused_read(fd, buffer, len, flags);
    ssize_t n = recvfrom(fd, buffer, len, flags, NULL, NULL);
    if (n <= 0)
        return n;
    size_t keep = 0;
    if (precheck_stream_feed(s->stream, buffer, (size_t)n, &keep, &s->refusal) == PRECHECK_PASS)
        return n;
    if (keep > 0 && s->stream->finished > 0) {
        s->pending = s->stream->finished;
        return (ssize_t)keep;
    }
    refuse_socket(fd, s);
    errno = EAGAIN;
    return -1;
}
