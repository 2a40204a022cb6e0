#!/usr/bin/env python3
"""gen_rig_figure: the generated figures of the HTTP benchmark (tests/bench/http_bench.sh).

    tests/bench/gen_rig_figure.py OUTDIR [--seed N]

Writes, under OUTDIR, each file at its own content path (so OUTDIR is also a
content root), all plain compact JSON, deterministic for a seed:

  A  data/dsond/Bench/RigFigure/RigFigure.dsf
       figure RigFigure: 170 bones in a Genesis-8-like tree (hip, spine chain,
       neck, head, collars and arms with bend and twist bones, hands with
       carpals and 5 fingers of 3 joints, legs with feet and toes, eyes, jaw,
       tongue and face bones); every bone with center_point, end_point,
       orientation, rotation (limits, clamped), translation, scale and
       general_scale, written the way DAZ Studio writes them. No formulas.
  B  data/dsond/Bench/RigFigureERC/RigFigureERC.dsf
       the same bones under figure RigFigureERC, plus node formulas: twist
       bones following bend bones, upper spine and neck bones following lower
       ones, eyelids following the eyes.
     data/dsond/Bench/RigFigureERC/Morphs/Shapes.dsf
       shape dials (FBM*: center_point shifts) and pose controls (CTRL*, named
       body_ctrl_*: rotations of several bones each), parent figure B.
     data/dsond/Bench/RigFigureERC/Morphs/Correctives.dsf
       the bool gate JCMsOn and joint correctives (pJCM*) whose values follow
       bone rotations (linear or spline_tcb, some with a mult-stage second
       bone, all gated by JCMsOn in the mult stage); they reach no bone.
     data/dsond/Bench/RigFigureERC/Morphs/Morphs.dsf
       morphs whose values are driven by other modifiers' values (chains
       across the three files), with a few morph deltas each; they reach no
       bone. Together: 3,000 modifiers and 20,000 formulas, of which 200
       (node formulas included) drive bone channels.
     Presets/dsond/Bench/RigPose.duf
       a preset_pose with 500 scene.animations entries
       name://@selection/BONE:?rotation/AXIS/value, keys [[0, value]].

and OUTDIR/manifest.json: the files with their content paths, the figure URIs,
10 bone channel keys (figure A), 10 dial keys (figure B), the cold-rig file
and the counts. Python 3 standard library only.
"""
import argparse
import json
import os
import random
import sys

BONES_WANTED = 170
MODIFIERS_WANTED = 3000
FORMULAS_WANTED = 20000
BONE_FORMULAS_WANTED = 200
POSE_ENTRIES = 500

PATH_A = "/data/dsond/Bench/RigFigure/RigFigure.dsf"
PATH_B = "/data/dsond/Bench/RigFigureERC/RigFigureERC.dsf"
PATH_SHAPES = "/data/dsond/Bench/RigFigureERC/Morphs/Shapes.dsf"
PATH_JCM = "/data/dsond/Bench/RigFigureERC/Morphs/Correctives.dsf"
PATH_MORPHS = "/data/dsond/Bench/RigFigureERC/Morphs/Morphs.dsf"
PATH_POSE = "/Presets/dsond/Bench/RigPose.duf"
FIGURE_A = "RigFigure"
FIGURE_B = "RigFigureERC"


# ---------------------------------------------------------------- skeleton
class Bone:
    def __init__(self, bid, parent, center, end, order="XYZ", orient=(0, 0, 0), limits=None):
        self.id = bid
        self.parent = parent
        self.center = tuple(round(v, 3) for v in center)
        self.end = tuple(round(v, 3) for v in end)
        self.order = order
        self.orient = orient
        # (min, max) per axis x, y, z; None = free (±180, not clamped)
        self.limits = limits or {"x": (-180, 180), "y": (-180, 180), "z": (-180, 180)}


def lim(x, y, z):
    return {"x": x, "y": y, "z": z}


def skeleton():
    bones = []

    def add(*args, **kw):
        b = Bone(*args, **kw)
        bones.append(b)
        return b

    # Spine chain, neck, head.
    add("hip", None, (0, 105, 0), (0, 110, 0), "YZX")
    add("pelvis", "hip", (0, 105, 0), (0, 95, 0), "YZX", limits=lim((-40, 40), (-30, 30), (-20, 20)))
    add("abdomenLower", "hip", (0, 108, -1), (0, 116, -1), "YZX", limits=lim((-35, 45), (-25, 25), (-20, 20)))
    add("abdomenUpper", "abdomenLower", (0, 116, -1), (0, 124, -1), "YZX", limits=lim((-35, 45), (-25, 25), (-20, 20)))
    add("chestLower", "abdomenUpper", (0, 124, -1), (0, 136, -2), "YZX", limits=lim((-20, 30), (-20, 20), (-15, 15)))
    add("chestUpper", "chestLower", (0, 136, -2), (0, 147, -3), "YZX", limits=lim((-15, 20), (-15, 15), (-10, 10)))
    add("neckLower", "chestUpper", (0, 147, -3), (0, 154, -2), "YZX", limits=lim((-30, 35), (-30, 30), (-25, 25)))
    add("neckUpper", "neckLower", (0, 154, -2), (0, 160, -1), "YZX", limits=lim((-25, 30), (-30, 30), (-20, 20)))
    add("head", "neckUpper", (0, 160, -1), (0, 182, 0), "YZX", limits=lim((-35, 30), (-40, 40), (-25, 25)))

    for side, s in (("l", 1), ("r", -1)):
        # Chest, collar, arm.
        add(f"{side}Pectoral", "chestLower", (s * 8, 134, 8), (s * 8, 134, 12), "YZX", limits=lim((-15, 15), (-15, 15), (-10, 10)))
        add(f"{side}Collar", "chestUpper", (s * 3, 146, -3), (s * 15, 145, -4), "XYZ", (0, 0, -s * 4),
            lim((-30, 30), (-25, 40) if s > 0 else (-40, 25), (-20, 45) if s > 0 else (-45, 20)))
        add(f"{side}ShldrBend", f"{side}Collar", (s * 15, 145, -4), (s * 29, 143, -4), "XYZ", (0, 0, -s * 6),
            lim((-110, 40) if s > 0 else (-40, 110), (-60, 90) if s > 0 else (-90, 60), (-90, 45) if s > 0 else (-45, 90)))
        add(f"{side}ShldrTwist", f"{side}ShldrBend", (s * 29, 143, -4), (s * 42, 142, -4), "YZX", (0, 0, -s * 6),
            lim((-95, 80) if s > 0 else (-80, 95), (-10, 10), (-10, 10)))
        add(f"{side}ForearmBend", f"{side}ShldrTwist", (s * 42, 142, -4), (s * 54, 141, -4), "XZY", (0, 0, -s * 3),
            lim((-10, 10), (-140, 10) if s > 0 else (-10, 140), (-10, 10)))
        add(f"{side}ForearmTwist", f"{side}ForearmBend", (s * 54, 141, -4), (s * 66, 140, -3), "YZX", (0, 0, -s * 3),
            lim((-90, 90), (-10, 10), (-10, 10)))
        add(f"{side}Hand", f"{side}ForearmTwist", (s * 66, 140, -3), (s * 74, 140, -2), "XYZ", (0, 0, 0),
            lim((-70, 80) if s > 0 else (-80, 70), (-30, 30), (-40, 40)))
        for c in range(1, 5):
            add(f"{side}Carpal{c}", f"{side}Hand", (s * 67, 140, -3 + (2.5 - c) * 1.6), (s * 73, 140, -3 + (2.5 - c) * 2.0),
                "XYZ", limits=lim((-10, 10), (-10, 10), (-10, 10)))
        fingers = (("Thumb", 1, 0.0, 3.5), ("Index", 1, 1.0, 2.5), ("Mid", 2, 1.6, 0.8), ("Ring", 3, 1.2, -0.9), ("Pinky", 4, 0.2, -2.5))
        for name, carpal, reach, zoff in fingers:
            x0 = s * (73 + reach)
            lengths = (4.0, 2.6, 2.0) if name != "Thumb" else (3.5, 3.0, 2.5)
            parent = f"{side}Carpal{carpal}"
            x = x0
            for j in range(3):
                nx = x + s * lengths[j]
                bid = f"{side}{name}{j + 1}"
                add(bid, parent, (x, 140 - (1.2 if name == "Thumb" else 0.2 * j), -3 + zoff), (nx, 140 - 0.2 * (j + 1), -3 + zoff),
                    "XYZ" if name != "Thumb" else "YZX", (0, 0, -s * 2),
                    lim((-20, 20), (-15, 15), (-95, 10) if s > 0 else (-10, 95)))
                parent, x = bid, nx
        # Leg, foot, toes.
        add(f"{side}ThighBend", "pelvis", (s * 9, 97, 0), (s * 9, 78, 0), "YZX",
            limits=lim((-115, 35), (-45, 45), (-20, 85) if s > 0 else (-85, 20)))
        add(f"{side}ThighTwist", f"{side}ThighBend", (s * 9, 78, 0), (s * 9, 52, 1), "XZY",
            limits=lim((-10, 10), (-75, 75), (-10, 10)))
        add(f"{side}Shin", f"{side}ThighTwist", (s * 9, 52, 1), (s * 9, 9, -2), "YZX",
            limits=lim((-10, 155), (-10, 10), (-10, 10)))
        add(f"{side}Foot", f"{side}Shin", (s * 9, 9, -2), (s * 9, 4, 5), "YZX",
            limits=lim((-40, 75), (-30, 30), (-20, 20)))
        add(f"{side}Metatarsals", f"{side}Foot", (s * 9, 4, 5), (s * 9, 2, 12), "YZX",
            limits=lim((-25, 25), (-10, 10), (-10, 10)))
        add(f"{side}Toe", f"{side}Metatarsals", (s * 9, 2, 12), (s * 9, 1.5, 17), "YZX",
            limits=lim((-40, 60), (-10, 10), (-10, 10)))
        add(f"{side}BigToe", f"{side}Toe", (s * 7, 2, 14), (s * 7, 1.5, 17), "YZX", limits=lim((-40, 60), (-10, 10), (-10, 10)))
        add(f"{side}BigToe_2", f"{side}BigToe", (s * 7, 1.5, 17), (s * 7, 1.2, 19), "YZX", limits=lim((-40, 60), (-10, 10), (-10, 10)))
        for t in range(1, 5):
            x = s * (8 + t)
            add(f"{side}SmallToe{t}", f"{side}Toe", (x, 1.8, 14 - 0.5 * t), (x, 1.5, 15.5 - 0.5 * t), "YZX",
                limits=lim((-40, 60), (-10, 10), (-10, 10)))
            add(f"{side}SmallToe{t}_2", f"{side}SmallToe{t}", (x, 1.5, 15.5 - 0.5 * t), (x, 1.2, 16.5 - 0.5 * t), "YZX",
                limits=lim((-40, 60), (-10, 10), (-10, 10)))

    # Face: jaw, teeth, tongue, eyes and the face rig.
    add("upperFaceRig", "head", (0, 166, 4), (0, 172, 4), "YZX")
    add("lowerJaw", "head", (0, 163, 2), (0, 157, 9), "YZX", limits=lim((-5, 25), (-10, 10), (-10, 10)))
    add("lowerFaceRig", "lowerJaw", (0, 160, 6), (0, 157, 9), "YZX")
    add("upperTeeth", "head", (0, 162, 7), (0, 162, 9), "YZX", limits=lim((0, 0), (0, 0), (0, 0)))
    add("lowerTeeth", "lowerJaw", (0, 160, 7), (0, 160, 9), "YZX", limits=lim((0, 0), (0, 0), (0, 0)))
    parent = "lowerJaw"
    for t in range(1, 6):
        bid = f"tongue{t:02d}"
        add(bid, parent, (0, 160.5, 2 + 1.4 * t), (0, 160.5, 3.4 + 1.4 * t), "YZX", limits=lim((-30, 30), (-30, 30), (-30, 30)))
        parent = bid
    for side, s in (("l", 1), ("r", -1)):
        add(f"{side}Eye", "head", (s * 3.2, 168, 6), (s * 3.2, 168, 8), "XYZ", limits=lim((-30, 30), (-35, 35), (-5, 5)))
    centre = (("CenterBrow", "upperFaceRig", (0, 170, 9)), ("MidNoseBridge", "upperFaceRig", (0, 168, 9.5)),
              ("Nose", "upperFaceRig", (0, 165, 10.5)), ("LipUpperMiddle", "upperFaceRig", (0, 162, 10)),
              ("LipLowerMiddle", "lowerFaceRig", (0, 160.5, 9.8)), ("LipBelow", "lowerFaceRig", (0, 159, 9.6)),
              ("Chin", "lowerFaceRig", (0, 157, 9)))
    for bid, parent, c in centre:
        add(bid, parent, c, (c[0], c[1], c[2] + 1), "YZX", limits=lim((-20, 20), (-20, 20), (-20, 20)))
    upper = ("BrowInner", "BrowMid", "BrowOuter", "EyelidInner", "EyelidUpperInner", "EyelidUpper",
             "EyelidUpperOuter", "EyelidOuter", "EyelidLowerOuter", "EyelidLower", "EyelidLowerInner",
             "SquintInner", "SquintOuter", "CheekUpper", "Nostril", "LipBelowNose", "NasolabialUpper",
             "Ear", "Temple")
    lower = ("CheekLower", "LipUpperOuter", "LipUpperInner", "LipCorner", "LipLowerOuter", "LipLowerInner",
             "NasolabialMiddle", "NasolabialLower", "NasolabialMouthCorner", "Jaw")
    for side, s in (("l", 1), ("r", -1)):
        for i, name in enumerate(upper):
            c = (s * (1.5 + (i % 7) * 0.9), 171 - (i // 7) * 2.5, 8.5 - (i % 7) * 0.6)
            add(f"{side}{name}", "upperFaceRig", c, (c[0], c[1], c[2] + 0.8), "YZX", limits=lim((-20, 20), (-20, 20), (-20, 20)))
        for i, name in enumerate(lower):
            c = (s * (1.2 + (i % 5) * 0.8), 161 - (i // 5) * 2.0, 9.5 - (i % 5) * 0.5)
            add(f"{side}{name}", "lowerFaceRig", c, (c[0], c[1], c[2] + 0.8), "YZX", limits=lim((-20, 20), (-20, 20), (-20, 20)))
    ids = [b.id for b in bones]
    assert len(ids) == len(set(ids)), "duplicate bone id"
    assert len(bones) == BONES_WANTED, f"{len(bones)} bones, want {BONES_WANTED}"
    return bones


# ---------------------------------------------------------------- DSON writing
def num(v):
    """Whole numbers as ints, the way DAZ Studio writes them."""
    v = round(v, 6)
    return int(v) if v == int(v) else v


def xyz(prop, label, values, **extra):
    out = []
    for axis, v in zip("xyz", values):
        ch = {"id": axis, "type": "float", "name": axis, "label": f"{label} {axis.upper()}", "visible": False,
              "value": num(v), "min": -10000, "max": 10000, "display_as_percent": False, "step_size": 1}
        ch.update(extra)
        out.append(ch)
    return out


def bone_node(b, figure):
    rotation = []
    for axis in "xyz":
        lo, hi = b.limits[axis]
        free = (lo, hi) == (-180, 180)
        rotation.append({"id": axis, "type": "float", "name": axis, "label": f"{axis.upper()}Rotate",
                         "value": 0, "min": lo, "max": hi, "clamped": not free,
                         "display_as_percent": False, "step_size": 0.5})
    node = {
        "id": b.id, "name": b.id, "type": "bone", "label": b.id,
        "parent": f"#{b.parent or figure}",
        "rotation_order": b.order,
        "inherits_scale": b.parent is not None,
        "center_point": xyz("center_point", "Center Point", b.center),
        "end_point": xyz("end_point", "End Point", b.end),
        "orientation": xyz("orientation", "Orientation", b.orient),
        "rotation": rotation,
        "translation": [{"id": a, "type": "float", "name": a, "label": f"{a.upper()}Translate", "value": 0,
                         "min": -10000, "max": 10000, "clamped": False, "display_as_percent": False,
                         "step_size": 0.1} for a in "xyz"],
        "scale": [{"id": a, "type": "float", "name": a, "label": f"{a.upper()}Scale", "value": 1,
                   "min": -10000, "max": 10000, "clamped": False, "display_as_percent": True,
                   "step_size": 0.005} for a in "xyz"],
        "general_scale": {"id": "general_scale", "type": "float", "name": "general_scale", "label": "Scale",
                          "value": 1, "min": -10000, "max": 10000, "clamped": False,
                          "display_as_percent": True, "step_size": 0.005},
        "presentation": {"type": "Actor/Bone"},
    }
    return node


def figure_doc(path, figure, bones, node_formulas):
    root = {
        "id": figure, "name": figure, "type": "figure", "label": figure,
        "rotation_order": "YZX",
        "center_point": xyz("center_point", "Origin", (0, 0, 0)),
        "end_point": xyz("end_point", "End", (0, 182, 0)),
        "orientation": xyz("orientation", "Orientation", (0, 0, 0)),
        "rotation": [{"id": a, "type": "float", "name": a, "label": f"{a.upper()}Rotate", "value": 0,
                      "min": -180, "max": 180, "clamped": False} for a in "xyz"],
        "translation": [{"id": a, "type": "float", "name": a, "label": f"{a.upper()}Translate", "value": 0,
                         "min": -10000, "max": 10000, "clamped": False} for a in "xyz"],
        "presentation": {"type": "Actor/Character"},
    }
    nodes = [root]
    for b in bones:
        n = bone_node(b, figure)
        if b.id in node_formulas:
            n["formulas"] = node_formulas[b.id]
        nodes.append(n)
    return {
        "file_version": "0.6.0.0",
        "asset_info": {"id": path, "type": "figure", "contributor": {"author": "dsond bench"},
                       "revision": "1.0", "modified": "2026-12-15T00:00:00Z"},
        "node_library": nodes,
    }


class Rig:
    """Formula URLs of figure B and the count of what drives bones."""

    def __init__(self, figure_path, figure):
        self.path = figure_path
        self.figure = figure
        self.bone_formulas = 0
        self.formulas = 0

    def bone(self, bid, prop, here=None):
        # NODE:FILE#ASSET?PROPERTY; FILE empty when the formula is in the figure's own file.
        file = "" if here == self.path else self.path
        return f"{bid}:{file}#{bid}?{prop}"

    def dial(self, mid, mfile, here):
        file = "" if mfile == here else mfile
        return f"{self.figure}:{file}#{mid}?value"

    def formula(self, output, ops, stage=None, drives_bone=False):
        self.formulas += 1
        if drives_bone:
            self.bone_formulas += 1
        f = {"output": output, "operations": ops}
        if stage:
            f["stage"] = stage
        return f


def push_url(u):
    return {"op": "push", "url": u}


def push_val(v):
    return {"op": "push", "val": v}


def op(name):
    return {"op": name}


def channel(label, lo=0, hi=1, clamped=True, kind="float", value=0, visible=True):
    c = {"id": "value", "type": kind, "name": "Value", "label": label, "auto_follow": False,
         "value": value, "visible": visible}
    if kind != "bool":
        c.update({"min": lo, "max": hi, "clamped": clamped, "display_as_percent": True, "step_size": 0.01})
    return c


def modifier(mid, name, label, parent, kind, region, group, chan, formulas=None, morph=None):
    m = {"id": mid, "name": name, "label": label, "parent": parent,
         "presentation": {"type": kind, "label": "", "description": "", "icon_large": "",
                          "colors": [[0.3529412, 0.3529412, 0.3529412], [1, 1, 1]]},
         "channel": chan, "region": region, "group": group}
    if formulas:
        m["formulas"] = formulas
    if morph:
        m["morph"] = morph
    return m


def morph_deltas(rng, count):
    verts = sorted(rng.sample(range(16556), count))
    return {"vertex_count": 16556,
            "deltas": {"count": count,
                       "values": [[v, round(rng.uniform(-0.3, 0.3), 4), round(rng.uniform(-0.3, 0.3), 4),
                                   round(rng.uniform(-0.3, 0.3), 4)] for v in verts]}}


def module_doc(path, modifiers):
    return {"file_version": "0.6.0.0",
            "asset_info": {"id": path, "type": "modifier", "contributor": {"author": "dsond bench"},
                           "revision": "1.0", "modified": "2026-12-15T00:00:00Z"},
            "modifier_library": modifiers}


def generate(outdir, seed):
    rng = random.Random(seed)
    bones = skeleton()
    by_id = {b.id: b for b in bones}
    children = {}
    for b in bones:
        children.setdefault(b.parent, []).append(b.id)
    rig = Rig(PATH_B, FIGURE_B)
    parent_uri = f"{PATH_B}#{FIGURE_B}"

    # Node formulas in figure B: followers (twist <- bend, upper <- lower, eyelids <- eyes).
    node_formulas = {}

    def follow(out_bone, axis, in_bone, in_axis, k):
        node_formulas.setdefault(out_bone, []).append(rig.formula(
            rig.bone(out_bone, f"rotation/{axis}", PATH_B),
            [push_url(rig.bone(in_bone, f"rotation/{in_axis}", PATH_B)), push_val(k), op("mult")],
            drives_bone=True))

    for side in "lr":
        follow(f"{side}ShldrTwist", "x", f"{side}ShldrBend", "x", 0.5)
        follow(f"{side}ForearmTwist", "x", f"{side}ForearmBend", "x", 0.5)
        follow(f"{side}ThighTwist", "y", f"{side}ThighBend", "y", 0.5)
        follow(f"{side}EyelidUpper", "x", f"{side}Eye", "x", 0.4)
        follow(f"{side}EyelidLower", "x", f"{side}Eye", "x", 0.25)
        follow(f"{side}Metatarsals", "x", f"{side}Foot", "x", 0.2)
    for axis in "xyz":
        follow("abdomenUpper", axis, "abdomenLower", axis, 0.6)
        follow("neckUpper", axis, "neckLower", axis, 0.5)
    follow("chestUpper", "x", "chestLower", "x", 0.4)
    follow("chestUpper", "y", "chestLower", "y", 0.4)
    n_node = rig.bone_formulas  # 12 + 6 + 2 = 20

    # Shapes.dsf: shape dials (center_point) and pose controls (rotations).
    shapes, poses = [], []
    n_pose = 12
    n_pose_outputs = 5
    n_shape = 30
    shape_outputs = BONE_FORMULAS_WANTED - n_node - n_pose * n_pose_outputs
    assert shape_outputs % n_shape == 0
    per_shape = shape_outputs // n_shape
    regions = (("Arms", ["lCollar", "lShldrBend", "rCollar", "rShldrBend"]),
               ("Legs", ["lThighBend", "rThighBend"]),
               ("Torso", ["abdomenLower", "chestLower"]),
               ("Head", ["head", "lowerJaw", "upperFaceRig"]),
               ("Hands", ["lHand", "rHand"]),
               ("Feet", ["lFoot", "rFoot"]))

    def subtree(root):
        out, stack = [], [root]
        while stack:
            b = stack.pop()
            out.append(b)
            stack.extend(reversed(children.get(b, [])))
        return out

    for i in range(n_shape):
        region, roots = regions[i % len(regions)]
        pool = []
        for r in roots:
            pool.extend(subtree(r))
        targets = rng.sample(pool, per_shape) if len(pool) >= per_shape else [rng.choice(pool) for _ in range(per_shape)]
        mid = f"FBMShape{i:02d}"
        formulas = []
        used = set()
        for t in targets:
            axis = rng.choice("xyz")
            while (t, axis) in used:
                axis = "xyz"[("xyz".index(axis) + 1) % 3]
            used.add((t, axis))
            k = round(rng.uniform(-3, 3), 2) or 0.5
            formulas.append(rig.formula(rig.bone(t, f"center_point/{axis}"),
                                        [push_url(rig.dial(mid, PATH_SHAPES, PATH_SHAPES)), push_val(k), op("mult")],
                                        drives_bone=True))
        shapes.append(modifier(mid, mid, f"Shape {i:02d} ({region})", parent_uri, "Modifier/Shape", region,
                               "/Actor/People/Body Shapes", channel(f"Shape {i:02d}", -1, 1), formulas,
                               morph_deltas(rng, 6)))
    posable = [b.id for b in bones if b.limits["x"] != (0, 0)]
    for i in range(n_pose):
        mid = f"CTRLPose{i:02d}"
        formulas = []
        picked = rng.sample(posable, n_pose_outputs)
        for t in picked:
            axis = rng.choice("xyz")
            lo, hi = by_id[t].limits[axis]
            k = round(rng.uniform(0.2, 0.8) * (hi if rng.random() < 0.5 else lo), 2) or 5
            formulas.append(rig.formula(rig.bone(t, f"rotation/{axis}"),
                                        [push_url(rig.dial(mid, PATH_SHAPES, PATH_SHAPES)), push_val(k), op("mult")],
                                        drives_bone=True))
        poses.append(modifier(mid, f"body_ctrl_Pose{i:02d}", f"Pose Control {i:02d}", parent_uri, "Modifier/Pose",
                              "Actor", "/Pose Controls/Generated", channel(f"Pose Control {i:02d}", -1, 1), formulas))
    assert rig.bone_formulas == BONE_FORMULAS_WANTED

    # Correctives.dsf: JCMsOn and the pJCMs (values only; no bone outputs).
    jcms = [modifier("JCMsOn", "JCMs On", "JCMs On", parent_uri, "Modifier/Pose", "Actor", "/General/Hidden",
                     channel("JCMs On", kind="bool", value=True, visible=False))]
    n_jcm = 400
    rotating = [b for b in bones if b.limits["x"] != (0, 0) and not b.id.startswith(("upper", "lower"))]
    for i in range(n_jcm):
        b = rng.choice(rotating)
        axis = rng.choice("xyz")
        lo, hi = b.limits[axis]
        end = hi if rng.random() < 0.5 else lo
        if end == 0:
            end = hi or lo or 30
        deg = int(round(end * rng.uniform(0.5, 1.0))) or (1 if end > 0 else -1)
        mid = f"pJCM{b.id}{axis.upper()}_{'n' if deg < 0 else ''}{abs(deg)}_{i:03d}"
        own = rig.dial(mid, PATH_JCM, PATH_JCM)
        rot = push_url(rig.bone(b.id, f"rotation/{axis}"))
        if rng.random() < 0.5:
            ops = [rot, push_val(round(1.0 / deg, 9)), op("mult")]
        else:
            ops = [rot, push_val([0, 0, 0, 0, 0]), push_val([deg / 2, 0.35, 0, 0, 0]), push_val([deg, 1, 0, 0, 0]),
                   push_val(3), op("spline_tcb")]
            if deg < 0:  # knots sorted by key
                ops[1:4] = [push_val([deg, 1, 0, 0, 0]), push_val([deg / 2, 0.35, 0, 0, 0]), push_val([0, 0, 0, 0, 0])]
        formulas = [rig.formula(own, ops)]
        if rng.random() < 0.4:
            b2 = rng.choice(rotating)
            a2 = rng.choice("xyz")
            lo2, hi2 = b2.limits[a2]
            d2 = (hi2 or lo2 or 30)
            formulas.append(rig.formula(own, [push_url(rig.bone(b2.id, f"rotation/{a2}")), push_val(round(1.0 / d2, 9)),
                                              op("mult")], stage="mult"))
        formulas.append(rig.formula(own, [push_url(rig.dial("JCMsOn", PATH_JCM, PATH_JCM))], stage="mult"))
        jcms.append(modifier(mid, mid, mid, parent_uri, "Modifier/Corrective", "Actor", "/Joint Corrective",
                             channel(mid, -0.5 if rng.random() < 0.3 else 0, 1, visible=False), formulas,
                             morph_deltas(rng, 4)))

    # Morphs.dsf: the rest of the modifiers and formulas, driven by other modifiers' values.
    n_morph = MODIFIERS_WANTED - len(shapes) - len(poses) - len(jcms)
    budget = FORMULAS_WANTED - rig.formulas
    n_root = 100  # FHM/FBM-like dials that nothing drives
    driven = n_morph - n_root
    base, extra = divmod(budget, driven)
    # Every driver earlier in this order: acyclic by construction.
    pool = [(m["id"], PATH_SHAPES) for m in shapes + poses] + [(m["id"], PATH_JCM) for m in jcms[1:]]
    # Driven morphs come in LEVELS blocks; a morph's drivers are of lower
    # levels only (the roots are level 0), so chains are at most LEVELS
    # morphs deep (plus a corrective, a bone, a pose control), as in real
    # content, where a chain is a handful of links.
    levels = 6
    morphs = []
    morph_ids = []
    by_level = [[]]
    pending = {}  # formulas written in a driver's entry: driver index -> [formula]
    for i in range(n_morph):
        kind = "FHM" if i < 40 else "FBM" if i < n_root else rng.choice(("PBM", "PHM", "MCM", "CTRLMD"))
        mid = f"{kind}Morph{i:04d}"
        level = 0 if i < n_root else 1 + (i - n_root) * levels // driven
        while len(by_level) <= level:
            by_level.append([])
        formulas = []
        if i >= n_root:
            count = base + (1 if (i - n_root) < extra else 0)
            own = rig.dial(mid, PATH_MORPHS, PATH_MORPHS)
            lower = [m for lv in by_level[:level] for m in lv]
            for f in range(count):
                # Mostly the level just below (the chain), else anything below.
                if rng.random() < 0.6:
                    did, dfile = rng.choice(by_level[level - 1]), PATH_MORPHS
                elif rng.random() < 0.5:
                    did, dfile = rng.choice(lower), PATH_MORPHS
                else:
                    did, dfile = rng.choice(pool)
                r = rng.random()
                stage = None
                if r < 0.7:
                    ops = [push_url(rig.dial(did, dfile, PATH_MORPHS)), push_val(round(rng.uniform(-1, 1), 3)), op("mult")]
                elif r < 0.8:
                    ops = [push_url(rig.dial(did, dfile, PATH_MORPHS))]
                    stage = "mult" if f > 0 else None
                elif r < 0.9:
                    did2, dfile2 = rng.choice(pool)
                    ops = [push_url(rig.dial(did, dfile, PATH_MORPHS)), push_url(rig.dial(did2, dfile2, PATH_MORPHS)),
                           op("mult"), push_val(round(rng.uniform(0.2, 2), 3)), op("mult")]
                else:
                    ops = [push_url(rig.dial(did, dfile, PATH_MORPHS)), push_val([0, 0]), push_val([0.5, 0.2]),
                           push_val([1, 1]), push_val(3), op("spline_linear")]
                formula = rig.formula(own, ops, stage)
                # A fifth of the formulas live in their driver's entry (when the driver is in this file).
                if dfile == PATH_MORPHS and rng.random() < 0.2:
                    pending.setdefault(morph_ids.index(did), []).append(formula)
                else:
                    formulas.append(formula)
        group = "/Actor/People/Hidden" if kind in ("MCM", "CTRLMD") else "/Actor/People/Morphs"
        morphs.append(modifier(mid, mid, f"{kind} {i:04d}", parent_uri, "Modifier/Shape", "Actor", group,
                               channel(mid, -1 if kind != "CTRLMD" else 0, 1, visible=kind not in ("MCM", "CTRLMD")),
                               formulas, morph_deltas(rng, 3) if kind != "CTRLMD" else None))
        morph_ids.append(mid)
        by_level[level].append(mid)
    for index, extra_formulas in pending.items():
        morphs[index].setdefault("formulas", []).extend(extra_formulas)
    # JSON objects keep insertion order: put "formulas" where DAZ Studio writes it, after group.
    for m in morphs:
        if "formulas" in m and "morph" in m:
            m["morph"] = m.pop("morph")

    total_modifiers = len(shapes) + len(poses) + len(jcms) + len(morphs)
    assert total_modifiers == MODIFIERS_WANTED, total_modifiers
    assert rig.formulas == FORMULAS_WANTED, rig.formulas

    # The pose preset: 500 rotations of figure A's bones.
    entries = []
    for b in bones:
        for axis in "xyz":
            if len(entries) == POSE_ENTRIES:
                break
            lo, hi = b.limits[axis]
            v = round(rng.uniform(lo, hi) * 0.4, 2) if (lo, hi) != (0, 0) else 0
            entries.append({"url": f"name://@selection/{b.id}:?rotation/{axis}/value", "keys": [[0, num(v)]]})
    pose = {"file_version": "0.6.0.0",
            "asset_info": {"id": PATH_POSE, "type": "preset_pose", "contributor": {"author": "dsond bench"}},
            "scene": {"animations": entries}}
    assert len(entries) == POSE_ENTRIES

    files = [
        ("figure-a", PATH_A, figure_doc(PATH_A, FIGURE_A, bones, {})),
        ("figure-b", PATH_B, figure_doc(PATH_B, FIGURE_B, bones, node_formulas)),
        ("shapes", PATH_SHAPES, module_doc(PATH_SHAPES, shapes + poses)),
        ("correctives", PATH_JCM, module_doc(PATH_JCM, jcms)),
        ("morphs", PATH_MORPHS, module_doc(PATH_MORPHS, morphs)),
        ("pose", PATH_POSE, pose),
    ]
    manifest_files = []
    for kind, path, doc in files:
        target = os.path.join(outdir, path.lstrip("/"))
        os.makedirs(os.path.dirname(target), exist_ok=True)
        with open(target, "w") as f:
            json.dump(doc, f, separators=(",", ":"))
        manifest_files.append({"kind": kind, "content_path": path, "file": os.path.relpath(target, outdir),
                               "bytes": os.path.getsize(target)})

    bone_keys = {"hip?rotation/y": 10, "abdomenLower?rotation/x": 15, "chestLower?rotation/z": -5,
                 "neckLower?rotation/y": 20, "lShldrBend?rotation/z": -40, "rShldrBend?rotation/z": 40,
                 "lForearmBend?rotation/y": -60, "rThighBend?rotation/x": -30, "lShin?rotation/x": 45,
                 "head?rotation/x": -10}
    dial_keys = {"FBMShape00?value": 0.5, "FBMShape01?value": 0.5, "FBMShape03?value": 0.5,
                 "FBMShape07?value": 0.5, "CTRLPose00?value": 0.5, "CTRLPose01?value": 0.5,
                 "CTRLPose02?value": 0.5, "FHMMorph0000?value": 0.5, "FBMMorph0040?value": 0.5,
                 "FBMMorph0041?value": 0.5}
    manifest = {
        "seed": seed,
        "files": manifest_files,
        "figure_a": f"{PATH_A}#{FIGURE_A}",
        "figure_b": f"{PATH_B}#{FIGURE_B}",
        "pose": PATH_POSE,
        "cold_file": PATH_MORPHS,
        "bone_keys": bone_keys,
        "dial_keys": dial_keys,
        "counts": {"bones": len(bones), "modifiers": total_modifiers, "formulas": rig.formulas,
                   "bone_formulas": rig.bone_formulas, "node_formulas": n_node,
                   "shape_dials": len(shapes), "pose_controls": len(poses), "correctives": n_jcm,
                   "morphs": len(morphs), "pose_entries": len(entries)},
    }
    with open(os.path.join(outdir, "manifest.json"), "w") as f:
        json.dump(manifest, f, indent=1)
    return manifest


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("outdir")
    parser.add_argument("--seed", type=int, default=20261215)
    args = parser.parse_args()
    manifest = generate(args.outdir, args.seed)
    c = manifest["counts"]
    size = sum(f["bytes"] for f in manifest["files"])
    print(f"gen_rig_figure: {c['bones']} bones, {c['modifiers']} modifiers, {c['formulas']} formulas "
          f"({c['bone_formulas']} drive bones), {c['pose_entries']}-entry pose, "
          f"{len(manifest['files'])} files, {size / 1e6:.1f} MB under {args.outdir}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
