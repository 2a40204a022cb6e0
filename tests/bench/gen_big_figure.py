#!/usr/bin/env python3
"""gen_big_figure: a Genesis-sized figure, to measure what big DSON costs.

    tests/bench/gen_big_figure.py OUT.dsf [--vertices N] [--bones N] [--daz-bones] [--seed N]

Writes one plain JSON file shaped and indented the way DAZ Studio writes a
figure: a geometry of N vertices (default 300,000) and as many quads
(polylist entries [group, material, a, b, c, d]), a UV set of 1.1 N UVs,
170 bones, and a skin binding that weighs every vertex by 4 bones
(node_weights [vertex, weight]). With the default it is 72 MB of text and
7.9 million JSON values; the numbers behind --max-json-values and
--max-parse-bytes (core/limits.h) were measured on it. --bones sets the number
of bones (170); --daz-bones writes each bone the way DAZ Studio does, with
its 19 transform channels (center_point, end_point, orientation, rotation,
translation, scale: x, y, z; general_scale) and their labels and limits,
about 3.5 kB of JSON a bone, which is what the cache keeps of a figure
(the 20,000-bone figure of `make bench`). OUT "-" writes to stdout, for a
pipe into gzip. Not used by the tests, which never need a file this size.
Python 3 standard library only.
"""
import argparse
import random
import sys

BONES = 170
WEIGHTS_PER_VERTEX = 4


def number(x, digits):
    return ("%.*f" % (digits, x)).rstrip("0").rstrip(".")


def values_block(out, indent, count, rows):
    """"count" and "values" of a DSON array block, one row a line."""
    tabs = "\t" * indent
    out.write('%s"count" : %d,\n%s"values" : [\n' % (tabs, count, tabs))
    for i, row in enumerate(rows):
        out.write("%s\t[ %s ]%s\n" % (tabs, ", ".join(row), "," if i < count - 1 else ""))
    out.write("%s]\n" % tabs)


def daz_channels(r):
    """The transform channels of one bone, as DAZ Studio writes them."""
    parts = []
    for prop, label, lo, hi, value in (("center_point", "Center Point", -10000, 10000, None),
                                       ("end_point", "End Point", -10000, 10000, None),
                                       ("orientation", "Orientation", -10000, 10000, 0),
                                       ("rotation", "Rotate", -180, 180, 0),
                                       ("translation", "Translate", -10000, 10000, 0),
                                       ("scale", "Scale", -10000, 10000, 1)):
        channels = []
        for axis in "xyz":
            x = number(r.uniform(-50, 50), 4) if value is None else str(value)
            channels.append('\t\t\t\t{\n\t\t\t\t\t"id" : "%s",\n\t\t\t\t\t"type" : "float",\n'
                            '\t\t\t\t\t"name" : "%s",\n\t\t\t\t\t"label" : "%s %s",\n'
                            '\t\t\t\t\t"visible" : false,\n\t\t\t\t\t"value" : %s,\n'
                            '\t\t\t\t\t"min" : %d,\n\t\t\t\t\t"max" : %d,\n'
                            '\t\t\t\t\t"clamped" : %s,\n\t\t\t\t\t"display_as_percent" : false,\n'
                            '\t\t\t\t\t"step_size" : 0.5\n\t\t\t\t}'
                            % (axis, axis, axis.upper(), label, x, lo, hi,
                               "true" if prop == "rotation" else "false"))
        parts.append(',\n\t\t\t"%s" : [\n%s\n\t\t\t]' % (prop, ",\n".join(channels)))
    parts.append(',\n\t\t\t"general_scale" : {\n\t\t\t\t"id" : "general_scale",\n'
                 '\t\t\t\t"type" : "float",\n\t\t\t\t"name" : "general_scale",\n'
                 '\t\t\t\t"label" : "Scale",\n\t\t\t\t"value" : 1,\n\t\t\t\t"min" : -10000,\n'
                 '\t\t\t\t"max" : 10000,\n\t\t\t\t"clamped" : false,\n'
                 '\t\t\t\t"display_as_percent" : true,\n\t\t\t\t"step_size" : 0.005\n\t\t\t}')
    parts.append(',\n\t\t\t"presentation" : {\n\t\t\t\t"type" : "Actor/Bone"\n\t\t\t}')
    return "".join(parts)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("out")
    parser.add_argument("--vertices", type=int, default=300000)
    parser.add_argument("--bones", type=int, default=BONES)
    parser.add_argument("--daz-bones", action="store_true")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    r = random.Random(args.seed)
    v = args.vertices
    bones = args.bones
    out = sys.stdout if args.out == "-" else open(args.out, "w")
    with out:
        w = out.write
        w('{\n\t"file_version" : "0.6.0.0",\n\t"asset_info" : {\n'
          '\t\t"id" : "/data/dsond/Bench/BigFigure/BigFigure.dsf",\n\t\t"type" : "figure"\n\t},\n')
        w('\t"geometry_library" : [\n\t\t{\n\t\t\t"id" : "geometry",\n'
          '\t\t\t"type" : "polygon_mesh",\n\t\t\t"vertices" : {\n')
        values_block(out, 4, v, ([number(r.uniform(-30, 30), 4), number(r.uniform(0, 180), 4),
                                  number(r.uniform(-20, 20), 4)] for _ in range(v)))
        w('\t\t\t},\n\t\t\t"polylist" : {\n')

        def quad():
            a = r.randrange(v)
            return [str(r.randrange(60)), str(r.randrange(20)),
                    str(a), str((a + 1) % v), str((a + 2) % v), str((a + 3) % v)]
        values_block(out, 4, v, (quad() for _ in range(v)))
        w('\t\t\t}\n\t\t}\n\t],\n')
        uvs = v * 11 // 10
        w('\t"uv_set_library" : [\n\t\t{\n\t\t\t"id" : "uv",\n\t\t\t"vertex_count" : %d,\n'
          '\t\t\t"uvs" : {\n' % v)
        values_block(out, 4, uvs, ([number(r.random(), 7), number(r.random(), 7)]
                                   for _ in range(uvs)))
        w('\t\t\t}\n\t\t}\n\t],\n')
        w('\t"node_library" : [\n\t\t{\n\t\t\t"id" : "BigFigure",\n\t\t\t"type" : "figure"\n\t\t}')
        for b in range(bones):
            # Chains of 170 under the figure (one chain by default).
            parent = "BigFigure" if b % BONES == 0 else "bone%d" % (b - 1)
            w(',\n\t\t{\n\t\t\t"id" : "bone%d",\n\t\t\t"type" : "bone",\n'
              '\t\t\t"parent" : "#%s"' % (b, parent))
            if args.daz_bones:
                w(daz_channels(r))
            w('\n\t\t}')
        w('\n\t],\n\t"modifier_library" : [\n\t\t{\n\t\t\t"id" : "SkinBinding",\n'
          '\t\t\t"parent" : "#BigFigure",\n\t\t\t"skin" : {\n\t\t\t\t"node" : "#BigFigure",\n'
          '\t\t\t\t"geometry" : "#geometry",\n\t\t\t\t"vertex_count" : %d,\n'
          '\t\t\t\t"joints" : [\n' % v)
        weighed = [[] for _ in range(bones)]
        for vertex in range(v):
            for bone in r.sample(range(bones), min(WEIGHTS_PER_VERTEX, bones)):
                weighed[bone].append(vertex)
        for b in range(bones):
            w('\t\t\t\t\t{\n\t\t\t\t\t\t"id" : "bone%d",\n\t\t\t\t\t\t"node" : "#bone%d",\n'
              '\t\t\t\t\t\t"node_weights" : {\n' % (b, b))
            values_block(out, 7, len(weighed[b]), ([str(vertex), number(r.random(), 7)]
                                                   for vertex in weighed[b]))
            w('\t\t\t\t\t\t}\n\t\t\t\t\t}%s\n' % ("," if b < bones - 1 else ""))
        w('\t\t\t\t]\n\t\t\t}\n\t\t}\n\t]\n}\n')


if __name__ == "__main__":
    main()
