/*
 * conns: connection deadlines and the sweeper that enforces them (see
 * conns.h for why libmicrohttpd needs one).
 */
#include "conns.h"

#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>

/* How often the sweeper looks: the precision of every deadline. */
#define CONNS_SWEEP_NS 100000000L
/* Seconds between the cut's answer (and the shut write side) and shutting
 * the read side too: time for the client to read the answer and close,
 * since closing on unread input sends a reset that can destroy it. */
#define CONNS_LINGER_SECONDS 1.0

enum conn_phase { CONN_WAITING, CONN_BODY, CONN_BUSY, CONN_CUT };

struct conn {
    struct conn *prev, *next;
    int fd;
    bool overflow;
    bool hard_shut; /* both directions shut after the linger */
    bool begun;     /* a request has begun on it (conn_begin) */
    double opened;  /* monotonic seconds */
    enum conn_phase phase;
    double phase_start; /* monotonic seconds */
    double deadline;    /* of CONN_WAITING and CONN_BODY; the linger's end when CONN_CUT */
    size_t body_bytes;
    const char *route; /* static route templates */
    char method[16];
    char request_id[65];
};

struct conns {
    struct conns_options options;
    pthread_mutex_t lock;
    pthread_cond_t wake;
    pthread_t sweeper;
    bool stopping;
    struct conn *head;
    long count;
};

static double now_seconds(void)
{
    struct timespec now;
    clock_gettime(CLOCK_MONOTONIC, &now);
    return (double)now.tv_sec + (double)now.tv_nsec / 1e9;
}

static void start_waiting(const struct conns *conns, struct conn *conn, double now)
{
    conn->phase = CONN_WAITING;
    conn->phase_start = now;
    conn->deadline =
        now + (conn->overflow ? conns->options.overflow_seconds : conns->options.header_seconds);
    conn->body_bytes = 0;
    conn->route = NULL;
    conn->method[0] = '\0';
    conn->request_id[0] = '\0';
}

static void body_deadline(const struct conns *conns, struct conn *conn)
{
    conn->deadline = conn->phase_start + (double)conns->options.header_seconds +
                     (double)conn->body_bytes / (double)conns->options.min_body_rate;
}

/* Called with the lock held. */
static void sweep_one(struct conns *conns, struct conn *conn, double now)
{
    if (conn->phase == CONN_CUT) {
        if (!conn->hard_shut && now >= conn->deadline) {
            /* The client has had its answer and did not close: libmicrohttpd
             * sees the end of input at its next read and closes. */
            shutdown(conn->fd, SHUT_RDWR);
            conn->hard_shut = true;
        }
        return;
    }
    if ((conn->phase != CONN_WAITING && conn->phase != CONN_BODY) || now < conn->deadline)
        return;
    struct conn_cut cut = {
        .fd = conn->fd,
        .code = conn->phase == CONN_WAITING ? "header-timeout" : "body-timeout",
        .overflow = conn->overflow,
        .route = conn->route,
        .method = conn->method,
        .request_id = conn->request_id,
        .seconds = now - conn->phase_start,
        .bytes_in = conn->body_bytes,
    };
    conn->phase = CONN_CUT;
    conn->deadline = now + CONNS_LINGER_SECONDS;
    if (conns->options.cut != NULL)
        conns->options.cut(conns->options.context, &cut);
    shutdown(conn->fd, SHUT_WR);
}

static void *sweeper_main(void *argument)
{
    struct conns *conns = argument;
    pthread_mutex_lock(&conns->lock);
    while (!conns->stopping) {
        double now = now_seconds();
        for (struct conn *conn = conns->head; conn != NULL; conn = conn->next)
            sweep_one(conns, conn, now);
        struct timespec wake;
        clock_gettime(CLOCK_MONOTONIC, &wake);
        wake.tv_nsec += CONNS_SWEEP_NS;
        if (wake.tv_nsec >= 1000000000L) {
            wake.tv_sec++;
            wake.tv_nsec -= 1000000000L;
        }
        pthread_cond_timedwait(&conns->wake, &conns->lock, &wake);
    }
    pthread_mutex_unlock(&conns->lock);
    return NULL;
}

int conns_start(const struct conns_options *options, struct conns **out, struct err *err)
{
    struct conns *conns = calloc(1, sizeof *conns);
    pthread_condattr_t attributes;
    if (conns == NULL)
        return err_nomem(err);
    conns->options = *options;
    if (conns->options.min_body_rate == 0)
        conns->options.min_body_rate = 1;
    pthread_mutex_init(&conns->lock, NULL);
    /* Deadlines are monotonic; so is the sweeper's sleep. */
    pthread_condattr_init(&attributes);
    pthread_condattr_setclock(&attributes, CLOCK_MONOTONIC);
    pthread_cond_init(&conns->wake, &attributes);
    pthread_condattr_destroy(&attributes);
    if (pthread_create(&conns->sweeper, NULL, sweeper_main, conns) != 0) {
        pthread_cond_destroy(&conns->wake);
        pthread_mutex_destroy(&conns->lock);
        free(conns);
        return err_set(err, ERR_INTERNAL, "internal", "cannot start the connection sweeper");
    }
    *out = conns;
    return 0;
}

void conns_stop(struct conns *conns)
{
    if (conns == NULL)
        return;
    pthread_mutex_lock(&conns->lock);
    conns->stopping = true;
    pthread_cond_signal(&conns->wake);
    pthread_mutex_unlock(&conns->lock);
    pthread_join(conns->sweeper, NULL);
    /* Nothing should be left; whatever is goes with the rest. */
    while (conns->head != NULL) {
        struct conn *next = conns->head->next;
        free(conns->head);
        conns->head = next;
    }
    pthread_cond_destroy(&conns->wake);
    pthread_mutex_destroy(&conns->lock);
    free(conns);
}

struct conn *conns_open(struct conns *conns, int fd)
{
    struct conn *conn = calloc(1, sizeof *conn);
    if (conn == NULL)
        return NULL;
    conn->fd = fd;
    pthread_mutex_lock(&conns->lock);
    conns->count++;
    conn->overflow = conns->count > (long)conns->options.max_connections;
    conn->opened = now_seconds();
    start_waiting(conns, conn, conn->opened);
    conn->next = conns->head;
    if (conns->head != NULL)
        conns->head->prev = conn;
    conns->head = conn;
    pthread_mutex_unlock(&conns->lock);
    return conn;
}

void conns_close(struct conns *conns, struct conn *conn)
{
    if (conn == NULL)
        return;
    pthread_mutex_lock(&conns->lock);
    if (conn->prev != NULL)
        conn->prev->next = conn->next;
    else
        conns->head = conn->next;
    if (conn->next != NULL)
        conn->next->prev = conn->prev;
    conns->count--;
    pthread_mutex_unlock(&conns->lock);
    free(conn);
}

long conns_fresh(struct conns *conns, double seconds)
{
    long fresh = 0;
    pthread_mutex_lock(&conns->lock);
    double since = now_seconds() - seconds;
    for (struct conn *conn = conns->head; conn != NULL; conn = conn->next)
        if (!conn->begun && conn->phase == CONN_WAITING && conn->opened >= since)
            fresh++;
    pthread_mutex_unlock(&conns->lock);
    return fresh;
}

bool conn_is_overflow(const struct conn *conn)
{
    return conn->overflow;
}

bool conn_begin(struct conns *conns, struct conn *conn)
{
    pthread_mutex_lock(&conns->lock);
    bool cut = conn->phase == CONN_CUT;
    conn->begun = true;
    if (!cut) {
        conn->phase = CONN_BUSY;
        conn->phase_start = now_seconds();
    }
    pthread_mutex_unlock(&conns->lock);
    return !cut;
}

void conn_expect_body(struct conns *conns, struct conn *conn, const char *route, const char *method,
                      const char *request_id)
{
    pthread_mutex_lock(&conns->lock);
    if (conn->phase == CONN_BUSY) {
        conn->phase = CONN_BODY;
        conn->phase_start = now_seconds();
        conn->body_bytes = 0;
        conn->route = route;
        (void)snprintf(conn->method, sizeof conn->method, "%s", method);
        (void)snprintf(conn->request_id, sizeof conn->request_id, "%s", request_id);
        body_deadline(conns, conn);
    }
    pthread_mutex_unlock(&conns->lock);
}

bool conn_body(struct conns *conns, struct conn *conn, size_t bytes)
{
    pthread_mutex_lock(&conns->lock);
    bool cut = conn->phase == CONN_CUT;
    if (conn->phase == CONN_BODY) {
        conn->body_bytes += bytes;
        body_deadline(conns, conn);
    }
    pthread_mutex_unlock(&conns->lock);
    return !cut;
}

bool conn_body_done(struct conns *conns, struct conn *conn)
{
    pthread_mutex_lock(&conns->lock);
    bool cut = conn->phase == CONN_CUT;
    if (!cut)
        conn->phase = CONN_BUSY;
    pthread_mutex_unlock(&conns->lock);
    return !cut;
}

bool conn_refuse(struct conns *conns, struct conn *conn)
{
    pthread_mutex_lock(&conns->lock);
    bool cut = conn->phase == CONN_CUT;
    if (!cut) {
        double now = now_seconds();
        conn->phase = CONN_CUT;
        conn->phase_start = now;
        conn->deadline = now + CONNS_LINGER_SECONDS;
    }
    pthread_mutex_unlock(&conns->lock);
    return !cut;
}

bool conn_end(struct conns *conns, struct conn *conn)
{
    pthread_mutex_lock(&conns->lock);
    bool cut = conn->phase == CONN_CUT;
    if (!cut)
        start_waiting(conns, conn, now_seconds());
    pthread_mutex_unlock(&conns->lock);
    return cut;
}
