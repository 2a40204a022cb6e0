#!/usr/bin/env python3
"""pose_figure: a dsond client in Python with nothing but the standard library.

It finds the demo figure and its scene instance through the search, poses
the figure (raises the left arm, bends the forearm, sets a dial) with one
POST /v1/transforms, prints where the left arm's bones end up, checks that
each bone's local matrix times its parent's world matrix is its world
matrix (the layout is column-major, glTF order), asks again with the ETag
to show that an unchanged answer costs a 304, and can save the picture of
the pose (GET /v1/transforms.svg).

    python3 deploy/examples/pose_figure.py [--url http://127.0.0.1:8080] [--svg pose.svg] [--json]

With `make run` going it needs no arguments. --json prints one JSON object
(what tests/examples_check.sh compares) instead of the table.
"""
import argparse
import json
import sys
import urllib.error
import urllib.parse
import urllib.request

# The pose: channel keys as DSON URIs (FILE#ID?PROPERTY) or NODE?PROPERTY;
# angles in degrees, lengths in cm; a dial's key ends in ?value.
POSE = {
    "l_upperarm?rotation/z": 50,
    "l_forearm?rotation/y": -60,
    "/data/dsond/Demo/Morphs/DemoMorphs.dsf#LongArms?value": 0.5,
}
ARM = ["l_shoulder", "l_upperarm", "l_forearm", "l_hand"]


class Problem(Exception):
    """A problem+json answer: its status, code and detail."""


def request(base, path, body=None, headers=None):
    data = json.dumps(body).encode() if body is not None else None
    req = urllib.request.Request(base + path, data=data, headers=dict(headers or {}))
    if data is not None:
        req.add_header("Content-Type", "application/json")
    try:
        with urllib.request.urlopen(req, timeout=30) as answer:
            return answer.status, dict(answer.headers), answer.read()
    except urllib.error.HTTPError as error:
        if error.code == 304:
            return 304, dict(error.headers), b""
        text = error.read()
        try:
            problem = json.loads(text)
        except ValueError:
            raise Problem("%d %s" % (error.code, text[:200]))
        raise Problem("%d %s: %s" % (error.code, problem.get("code"), problem.get("detail")))


def get_json(base, path):
    return json.loads(request(base, path)[2])


def multiply(a, b):
    """4x4 column-major product a . b (element [column * 4 + row])."""
    return [sum(a[k * 4 + row] * b[column * 4 + k] for k in range(4))
            for column in range(4) for row in range(4)]


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--url", default="http://127.0.0.1:8080", help="where dsond listens")
    parser.add_argument("--svg", help="save the picture of the pose to this file")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    args = parser.parse_args()
    base = args.url.rstrip("/")

    # Discovery: every figure in the cache, definitions and scene instances.
    found = get_json(base, "/v1/nodes?" + urllib.parse.urlencode({"type": "figure"}))["nodes"]
    figure = next(n for n in found if n["kind"] == "definition" and n["name"] == "DemoFigure")
    instances = [n for n in found if n["kind"] == "instance" and n["definition"] == figure["uri"]]

    # One query for the posed figure, with local matrices.
    query = {"figure": figure["uri"], "channels": POSE, "include": ["local"]}
    status, headers, body = request(base, "/v1/transforms", query)
    answer = json.loads(body)
    nodes = {n["id"]: n for n in answer["nodes"]}
    by_uri = {n["uri"]: n for n in answer["nodes"]}

    # parent world x local = world, for every node (column-major 4x4).
    worst = 0.0
    for node in answer["nodes"]:
        parent = by_uri.get(node["parent"])
        world = multiply(parent["matrix"], node["local_matrix"]) if parent else node["local_matrix"]
        worst = max(worst, max(abs(a - b) for a, b in zip(world, node["matrix"])))

    # The same request again with the ETag: nothing changed, so 304 and no body.
    again, _, _ = request(base, "/v1/transforms", query, {"If-None-Match": headers["ETag"]})

    if args.svg:
        params = [("figure", figure["uri"])] + [(k, str(v)) for k, v in POSE.items()]
        _, _, picture = request(base, "/v1/transforms.svg?" + urllib.parse.urlencode(params))
        with open(args.svg, "wb") as out:
            out.write(picture)

    result = {
        "figure": figure["uri"],
        "pose": POSE,
        "instances": [n["uri"] for n in instances],
        "positions": {bone: nodes[bone]["position"] for bone in ARM},
        "local_hand": nodes["l_hand"]["local_matrix"],
        "worst_local_error": worst,
        "etag_revalidation": again,
        "unmatched": answer["unmatched"],
    }
    if args.json:
        print(json.dumps(result))
        return 0
    print("figure %s (instances: %s)" % (figure["uri"], ", ".join(result["instances"]) or "none"))
    print("posed with %s" % ", ".join("%s = %g" % kv for kv in POSE.items()))
    for bone in ARM:
        x, y, z = nodes[bone]["position"]
        print("  %-11s at (%8.3f, %8.3f, %8.3f) cm" % (bone, x, y, z))
    print("parent x local = world to within %.1e for all %d nodes" % (worst, len(nodes)))
    print("asking again with If-None-Match: %d" % again)
    if args.svg:
        print("picture saved to %s" % args.svg)
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except (Problem, urllib.error.URLError) as error:
        print("pose_figure: %s" % error, file=sys.stderr)
        sys.exit(1)
