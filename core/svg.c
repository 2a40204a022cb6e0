/*
 * svg: projecting world positions into two views and writing them as SVG
 * elements. One pass finds each answered node's nearest answered ancestor
 * and the extent of the drawing; a second writes lines under circles, so
 * that every joint stays visible and hoverable.
 */
#include "svg.h"

#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dson.h"

struct svg_text {
    char *data;
    size_t len, capacity;
    bool failed;
};

static bool reserve(struct svg_text *t, size_t more)
{
    if (t->failed)
        return false;
    if (t->len + more + 1 <= t->capacity)
        return true;
    size_t capacity = t->capacity == 0 ? 8192 : t->capacity;
    while (capacity < t->len + more + 1)
        capacity *= 2;
    char *bigger = realloc(t->data, capacity);
    if (bigger == NULL) {
        t->failed = true;
        return false;
    }
    t->data = bigger;
    t->capacity = capacity;
    return true;
}

static void put(struct svg_text *t, const char *s)
{
    size_t n = strlen(s);
    if (!reserve(t, n))
        return;
    memcpy(t->data + t->len, s, n + 1);
    t->len += n;
}

static void putf(struct svg_text *t, const char *format, ...) __attribute__((format(printf, 2, 3)));

static void putf(struct svg_text *t, const char *format, ...)
{
    va_list ap;
    va_start(ap, format);
    int n = vsnprintf(NULL, 0, format, ap);
    va_end(ap);
    if (n < 0 || !reserve(t, (size_t)n)) {
        t->failed = true;
        return;
    }
    va_start(ap, format);
    (void)vsnprintf(t->data + t->len, (size_t)n + 1, format, ap);
    va_end(ap);
    t->len += (size_t)n;
}

/* Text from a file, safe in an attribute or an element. */
static void put_escaped(struct svg_text *t, const char *s)
{
    static const char special[] = "&<>\"'";
    static const char *const entities[] = {"&amp;", "&lt;", "&gt;", "&quot;", "&apos;"};
    while (s != NULL && *s != '\0') {
        size_t plain = strcspn(s, special);
        if (plain > 0 && reserve(t, plain)) {
            memcpy(t->data + t->len, s, plain);
            t->len += plain;
            t->data[t->len] = '\0';
        }
        s += plain;
        if (*s != '\0')
            put(t, entities[strchr(special, *s++) - special]);
    }
}

/* Where the drawing is, and how it maps to each view. */
struct frame {
    double low[3], high[3]; /* extent in world cm */
    double scale;           /* pixels per cm */
};

static void extend(struct frame *f, const double p[3])
{
    for (int k = 0; k < 3; k++) {
        if (p[k] < f->low[k])
            f->low[k] = p[k];
        if (p[k] > f->high[k])
            f->high[k] = p[k];
    }
}

/* The pixel of world point `p` in view `view` (0 front: x, y; 1 side: z, y). */
static void project(const struct frame *f, int view, const double p[3], double *x, double *y)
{
    const double inner_w = SVG_VIEW_WIDTH - 2 * SVG_MARGIN, inner_h = SVG_HEIGHT - 3 * SVG_MARGIN;
    int across = view == 0 ? 0 : 2;
    double width = (f->high[across] - f->low[across]) * f->scale;
    double height = (f->high[1] - f->low[1]) * f->scale;
    *x = view * SVG_VIEW_WIDTH + SVG_MARGIN + (inner_w - width) / 2 +
         (p[across] - f->low[across]) * f->scale;
    *y = SVG_MARGIN + (inner_h - height) / 2 + (f->high[1] - p[1]) * f->scale;
}

/* Where a leaf bone ends: its joint plus its world matrix applied to
 * end_point - center_point. */
static void tip_of(const struct eval_result *result, long node, const struct xform_output *r,
                   double tip[3])
{
    const double *v = &result->values[rig_node_slot(node, 0)];
    double offset[3];
    for (int k = 0; k < 3; k++)
        offset[k] = v[dson_slot(DSON_END_POINT, k)] - v[dson_slot(DSON_CENTER_POINT, k)];
    for (int row = 0; row < 3; row++) {
        tip[row] = r->position[row];
        for (int c = 0; c < 3; c++)
            tip[row] += r->matrix[c * 4 + row] * offset[c];
    }
}

static void put_line(struct svg_text *t, const struct frame *f, int view, const char *class_name,
                     const double from[3], const double to[3])
{
    double x1, y1, x2, y2;
    project(f, view, from, &x1, &y1);
    project(f, view, to, &x2, &y2);
    putf(t, "<line class=\"%s\" x1=\"%.3f\" y1=\"%.3f\" x2=\"%.3f\" y2=\"%.3f\"/>\n", class_name,
         x1, y1, x2, y2);
}

int svg_write_pose(const struct rig *rig, const struct eval_result *result,
                   const struct eval_result *rest, char **text, size_t *len, struct err *err)
{
    struct svg_text t = {0};
    size_t count = rig->evaluated_count;
    long *above = malloc((rig->node_count + 1) * sizeof *above); /* nearest answered ancestor */
    bool *has_child = calloc(rig->node_count + 1, sizeof *has_child);
    struct frame f;
    size_t shown = 0;
    int rc = -1;
    if (above == NULL || has_child == NULL) {
        err_nomem(err);
        goto out;
    }
    for (int k = 0; k < 3; k++) {
        f.low[k] = INFINITY;
        f.high[k] = -INFINITY;
    }
    for (size_t k = 0; k < count; k++) {
        long node = rig->evaluated[k];
        if (!rig->nodes[node].output)
            continue;
        long up = rig->nodes[node].parent;
        while (up >= 0 && !rig->nodes[up].output)
            up = rig->nodes[up].parent;
        above[node] = up;
        if (up >= 0)
            has_child[up] = true;
        extend(&f, result->transforms[result->position[node]].position);
        shown++;
    }
    for (size_t k = 0; k < count; k++) {
        long node = rig->evaluated[k];
        const struct rig_node *n = &rig->nodes[node];
        if (!n->output)
            continue;
        if (rest != NULL)
            extend(&f, rest->transforms[rest->position[node]].position);
        if (!has_child[node] && strcmp(n->type, "bone") == 0) {
            double tip[3];
            tip_of(result, node, &result->transforms[result->position[node]], tip);
            extend(&f, tip);
            if (rest != NULL) {
                tip_of(rest, node, &rest->transforms[rest->position[node]], tip);
                extend(&f, tip);
            }
        }
    }
    if (shown == 0) {
        for (int k = 0; k < 3; k++)
            f.low[k] = f.high[k] = 0;
    }
    /* One scale for both views, so that lengths compare across them; a
     * single point (or a flat figure) is drawn at 1 px per cm. */
    const double inner_w = SVG_VIEW_WIDTH - 2 * SVG_MARGIN, inner_h = SVG_HEIGHT - 3 * SVG_MARGIN;
    double spans[3] = {(f.high[0] - f.low[0]) / inner_w, (f.high[1] - f.low[1]) / inner_h,
                       (f.high[2] - f.low[2]) / inner_w};
    double widest = fmax(spans[0], fmax(spans[1], spans[2]));
    f.scale = widest > 0 ? 1.0 / widest : 1.0;

    putf(&t,
         "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"%d\" height=\"%d\" "
         "viewBox=\"0 0 %d %d\" font-family=\"sans-serif\" font-size=\"12\" "
         "data-scale=\"%.9g\">\n",
         2 * SVG_VIEW_WIDTH, SVG_HEIGHT, 2 * SVG_VIEW_WIDTH, SVG_HEIGHT, f.scale);
    putf(&t, "<title>dsond pose: %zu nodes</title>\n", shown);
    put(&t, "<style>"
            "rect.view{fill:#fafafa;stroke:#ddd}"
            "line{stroke-linecap:round}"
            "line.bone{stroke:#246;stroke-width:2.5}"
            "line.link{stroke:#999;stroke-width:1;stroke-dasharray:4 3}"
            "line.tip{stroke:#246;stroke-width:2.5;stroke-opacity:.45}"
            "circle.joint{fill:#c33;stroke:#fff;stroke-width:1}"
            "circle.joint:hover,circle.joint.selected{fill:#f80;r:6px}"
            "text{fill:#666}"
            "</style>\n");
    static const char *const view_names[2] = {"front", "side"};
    static const char *const view_labels[2] = {"front (from +z): x right, y up",
                                               "side (from -x): z right, y up"};
    for (int view = 0; view < 2; view++) {
        putf(&t, "<g class=\"view\" data-view=\"%s\">\n", view_names[view]);
        putf(&t, "<rect class=\"view\" x=\"%d\" y=\"0.5\" width=\"%d\" height=\"%d\"/>\n",
             view * SVG_VIEW_WIDTH + 1, SVG_VIEW_WIDTH - 2, SVG_HEIGHT - 1);
        putf(&t, "<text x=\"%d\" y=\"%d\">%s</text>\n", view * SVG_VIEW_WIDTH + SVG_MARGIN,
             SVG_HEIGHT - SVG_MARGIN / 2, view_labels[view]);
        for (size_t k = 0; k < count; k++) {
            long node = rig->evaluated[k];
            const struct rig_node *n = &rig->nodes[node];
            if (!n->output)
                continue;
            const struct xform_output *r = &result->transforms[result->position[node]];
            if (above[node] >= 0) {
                const struct rig_node *up = &rig->nodes[above[node]];
                put_line(&t, &f, view, strcmp(up->type, "bone") == 0 ? "bone" : "link",
                         result->transforms[result->position[above[node]]].position, r->position);
            }
            if (!has_child[node] && strcmp(n->type, "bone") == 0) {
                double tip[3];
                tip_of(result, node, r, tip);
                put_line(&t, &f, view, "tip", r->position, tip);
            }
        }
        for (size_t k = 0; k < count; k++) {
            long node = rig->evaluated[k];
            const struct rig_node *n = &rig->nodes[node];
            if (!n->output)
                continue;
            const double *p = result->transforms[result->position[node]].position;
            double x, y;
            project(&f, view, p, &x, &y);
            putf(&t, "<circle class=\"joint\" cx=\"%.3f\" cy=\"%.3f\" r=\"4\" data-uri=\"", x, y);
            put_escaped(&t, n->uri);
            put(&t, "\" data-name=\"");
            put_escaped(&t, n->name);
            put(&t, "\"><title>");
            put_escaped(&t, n->name);
            if (strcmp(n->name, n->id) != 0) {
                put(&t, " (");
                put_escaped(&t, n->id);
                put(&t, ")");
            }
            put(&t, ", ");
            put_escaped(&t, n->type);
            putf(&t, " at %.2f, %.2f, %.2f cm</title></circle>\n", p[0], p[1], p[2]);
        }
        put(&t, "</g>\n");
    }
    put(&t, "</svg>\n");
    if (t.failed) {
        err_nomem(err);
        goto out;
    }
    *text = t.data;
    *len = t.len;
    t.data = NULL;
    rc = 0;
out:
    free(t.data);
    free(above);
    free(has_child);
    return rc;
}
