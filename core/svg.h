/*
 * svg: a posed skeleton as an SVG picture, from a rig and its evaluation
 * (the same nodes a transform answer lists).
 *
 * Two views side by side, in one scale (pixels per cm, the largest that
 * fits both): on the left the front, seen from +Z (the way a DAZ figure
 * faces), world x to the right and y up; on the right the side, seen from
 * -X (the figure's right), world z to the right and y up. Each answered
 * node is a circle at its world position (class "joint", data-uri its URI,
 * a <title> with its name, id and position, which browsers show on hover);
 * each is joined by a line to its nearest answered ancestor: class "bone"
 * when that ancestor is a bone, "link" otherwise (a figure's origin to its
 * hip). A bone with no answered children gets a "tip" line from its joint
 * to its end_point, so a head or a hand shows which way it points.
 *
 * The scale fits the pose and the figure at its own values (`rest`), so
 * that pictures of one figure in poses that stay within its own extent
 * (bending, not reaching out) share one scale and offset: a page that
 * redraws while a slider moves shows the bone moving, not the frame.
 */
#ifndef DSOND_SVG_H
#define DSOND_SVG_H

#include <stddef.h>

#include "err.h"
#include "eval.h"
#include "rig.h"

/* The document's size in pixels, and each view's margin. */
#define SVG_VIEW_WIDTH 400
#define SVG_HEIGHT     640
#define SVG_MARGIN     24

/*
 * Writes the picture of `rig` evaluated as `result`, framed to fit `rest`
 * too (the same rig evaluated with no request values; may be NULL), *text
 * new, ending in a newline; free it. Text from the files (names, ids, URIs)
 * is escaped as XML. Errors: ERR_INTERNAL "out-of-memory".
 */
int svg_write_pose(const struct rig *rig, const struct eval_result *result,
                   const struct eval_result *rest, char **text, size_t *len, struct err *err);

#endif
