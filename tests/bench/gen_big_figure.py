#!/usr/bin/env python3
"""gen_big_figure: a Genesis-sized figure, to measure what big DSON costs.

    tests/bench/gen_big_figure.py OUT.dsf [--vertices N] [--seed N]

Writes one plain JSON file shaped and indented the way DAZ Studio writes a
figure: a geometry of N vertices (default 300,000) and as many quads
(polylist entries [group, material, a, b, c, d]), a UV set of 1.1 N UVs,
170 bones, and a skin binding that weighs every vertex by 4 bones
(node_weights [vertex, weight]). With the default it is 72 MB of text and
7.9 million JSON values; the numbers behind --max-json-values and
--max-parse-bytes (core/limits.h) were measured on it. Not used by the tests,
which never need a file this size. Python 3 standard library only.
"""
import argparse
import random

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


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("out")
    parser.add_argument("--vertices", type=int, default=300000)
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    r = random.Random(args.seed)
    v = args.vertices
    with open(args.out, "w") as out:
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
        for b in range(BONES):
            parent = "BigFigure" if b == 0 else "bone%d" % (b - 1)
            w(',\n\t\t{\n\t\t\t"id" : "bone%d",\n\t\t\t"type" : "bone",\n'
              '\t\t\t"parent" : "#%s"\n\t\t}' % (b, parent))
        w('\n\t],\n\t"modifier_library" : [\n\t\t{\n\t\t\t"id" : "SkinBinding",\n'
          '\t\t\t"parent" : "#BigFigure",\n\t\t\t"skin" : {\n\t\t\t\t"node" : "#BigFigure",\n'
          '\t\t\t\t"geometry" : "#geometry",\n\t\t\t\t"vertex_count" : %d,\n'
          '\t\t\t\t"joints" : [\n' % v)
        weighed = [[] for _ in range(BONES)]
        for vertex in range(v):
            for bone in r.sample(range(BONES), WEIGHTS_PER_VERTEX):
                weighed[bone].append(vertex)
        for b in range(BONES):
            w('\t\t\t\t\t{\n\t\t\t\t\t\t"id" : "bone%d",\n\t\t\t\t\t\t"node" : "#bone%d",\n'
              '\t\t\t\t\t\t"node_weights" : {\n' % (b, b))
            values_block(out, 7, len(weighed[b]), ([str(vertex), number(r.random(), 7)]
                                                   for vertex in weighed[b]))
            w('\t\t\t\t\t\t}\n\t\t\t\t\t}%s\n' % ("," if b < BONES - 1 else ""))
        w('\t\t\t\t]\n\t\t\t}\n\t\t}\n\t]\n}\n')


if __name__ == "__main__":
    main()
