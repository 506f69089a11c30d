"""Acclaim skeleton (ASF) parser.

Each bone becomes a joint at the bone's head. The bone's `axis` frame C (Euler angles with
their order) and its `dof` list give the local rotation L = C R_dofs C^-1, which is the
product of rotations about C's columns: the DoF axes are stored already turned by C, in
composition order (the reverse of the listed order: `dof rx ry rz` means R_z R_y R_x).
A bone's tail (direction * length) is the offset of its children and, for a leaf, an end site.
"""
from dataclasses import dataclass, field

import numpy as np

from ..errors import MocapFormatError
from ..rotations import AXES, chain_matrix
from .clip import Joint, Skeleton
from .tokens import parse_float, read_text

INCH_M = 0.0254


@dataclass
class AsfSkeleton:
    """A parsed ASF: the joint tree plus what the AMC reader needs to map its columns."""

    skeleton: Skeleton
    amc_columns: dict
    """bone name -> list of (kind 't'|'r', axis 0..2 or dof index in composition order) per AMC value."""
    angle_unit: str
    """'deg' or 'rad' from :units."""
    metres_per_unit: float
    path: str
    bone_lines: dict = field(default_factory=dict)


def _axis_frame(path, line, values, order):
    """C = product of rotations in `order` applied first-to-last (XYZ -> R_z R_y R_x)."""
    order = order.lower()
    if sorted(order) != ["x", "y", "z"]:
        raise MocapFormatError(path, f"axis order {order.upper()!r} is not a permutation of XYZ", line)
    ang = dict(zip("xyz", values))
    comp = order[::-1]
    return chain_matrix([AXES[c] for c in comp], [ang[c] for c in comp])


def _sections(path, text):
    """{':keyword': [(line number, stripped line), ...]} for the file's sections."""
    sections, current = {}, None
    for n, raw in enumerate(text.splitlines(), 1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        if line.startswith(":"):
            key, *rest = line.split(None, 1)
            rest = rest[0] if rest else ""
            current = key.lower()
            if current in sections:
                raise MocapFormatError(path, f"section {key} appears twice", n)
            sections[current] = []
            if rest.strip():
                sections[current].append((n, rest.strip()))
        elif current is None:
            raise MocapFormatError(path, f"text before the first ':' section: {line[:40]!r}", n)
        else:
            sections[current].append((n, line))
    return sections


def parse_asf(path):
    """Parse an ASF file -> AsfSkeleton (file units and axes). Raises MocapFormatError."""
    text = read_text(path)
    sec = _sections(path, text)
    for required in (":root", ":bonedata", ":hierarchy"):
        if required not in sec:
            raise MocapFormatError(path, f"no {required} section: this is not a complete ASF skeleton")
    angle_unit, length_scale = "deg", 1.0
    for n, line in sec.get(":units", []):
        key, *vals = line.split()
        if key.lower() == "angle" and vals:
            if vals[0].lower() not in ("deg", "rad"):
                raise MocapFormatError(path, f"angle unit {vals[0]!r} is neither deg nor rad", n)
            angle_unit = vals[0].lower()
        elif key.lower() == "length" and vals:
            length_scale = parse_float(path, n, vals[0], "length unit")
            if length_scale <= 0:
                raise MocapFormatError(path, "length unit must be positive", n)
    to_rad = np.pi / 180.0 if angle_unit == "deg" else 1.0

    root_joint, root_cols = _parse_root(path, sec[":root"], to_rad)
    bones = _parse_bones(path, sec[":bonedata"], to_rad)
    children, order = _parse_hierarchy(path, sec[":hierarchy"], bones)

    joints, columns = [root_joint], {"root": root_cols}
    index = {"root": 0}
    for name in order:
        bone = bones[name]
        parent = bone["parent"]
        offset = np.zeros(3) if parent == "root" else bones[parent]["tail"]
        joint = Joint(name=name, parent=index[parent], offset=offset.copy(), dof_axes=bone["axes"],
                      dof_names=bone["dof_names"], limits=bone["limits"])
        if not children.get(name):
            joint.end_sites.append(bone["tail"].copy())
        index[name] = len(joints)
        joints.append(joint)
        columns[name] = bone["columns"]
    # Without ASF units ("length 1") assume inches, as Acclaim/CMU files are.
    return AsfSkeleton(Skeleton(joints), columns, angle_unit, INCH_M / length_scale, str(path),
                       {n: b["line"] for n, b in bones.items()})


def _parse_root(path, lines, to_rad):
    order, axis_order, position, orientation = None, "XYZ", np.zeros(3), np.zeros(3)
    axis_line = lines[0][0] if lines else None
    for n, line in lines:
        key, *vals = line.split()
        key = key.lower()
        if key == "order":
            order = [v.lower() for v in vals]
            bad = [v for v in order if v not in ("tx", "ty", "tz", "rx", "ry", "rz")]
            if bad:
                raise MocapFormatError(path, f"root order has unknown channel {bad[0]!r}", n)
            if len(set(order)) != len(order):
                raise MocapFormatError(path, "root order lists a channel twice", n)
        elif key == "axis":
            axis_order, axis_line = (vals[0] if vals else "XYZ"), n
        elif key in ("position", "orientation"):
            if len(vals) != 3:
                raise MocapFormatError(path, f"root {key} needs 3 values, found {len(vals)}", n)
            v = np.array([parse_float(path, n, x, f"root {key}") for x in vals])
            if key == "position":
                position = v
            else:
                orientation = v * to_rad
    if order is None:
        order = ["tx", "ty", "tz", "rx", "ry", "rz"]
    c = _axis_frame(path, axis_line, orientation, axis_order)
    rot_listed = [v for v in order if v[0] == "r"]
    comp = rot_listed[::-1]
    axes = np.array([c @ AXES[v[1]] for v in comp]).reshape(-1, 3)
    cols = [("t", "xyz".index(v[1])) if v[0] == "t" else ("r", comp.index(v)) for v in order]
    joint = Joint(name="root", parent=-1, offset=position, dof_axes=axes, dof_names=tuple(comp),
                  has_translation=any(v[0] == "t" for v in order))
    return joint, cols


def _parse_bones(path, lines, to_rad):
    bones, current, pending_limits = {}, None, 0
    for n, line in lines:
        key, *vals = line.replace("(", " ( ").replace(")", " ) ").split()
        low = key.lower()
        if low == "begin":
            if current is not None:
                raise MocapFormatError(path, f"bone block begun at line {current['line']} has no 'end' before this 'begin'", n)
            current = {"line": n, "direction": None, "length": None, "axis": np.zeros(3), "axis_order": "XYZ",
                       "dof": [], "limits": []}
            continue
        if current is None:
            raise MocapFormatError(path, f"{key!r} outside a begin/end bone block", n)
        if low == "end":
            _finish_bone(path, current, bones, to_rad)
            current = None
            continue
        if low == "(" or (pending_limits and low != "limits"):
            vals = [key] + vals
            low = "limits-cont"
        if low == "name":
            current["name"] = vals[0] if vals else None
        elif low == "direction":
            if len(vals) != 3:
                raise MocapFormatError(path, f"direction needs 3 values, found {len(vals)}", n)
            current["direction"] = np.array([parse_float(path, n, v, "direction") for v in vals])
        elif low == "length":
            current["length"] = parse_float(path, n, vals[0] if vals else "", "length")
            if current["length"] < 0:
                raise MocapFormatError(path, f"bone length {vals[0]} is negative", n)
        elif low == "axis":
            if len(vals) < 3:
                raise MocapFormatError(path, f"axis needs 3 angles and an order, found {len(vals)} values", n)
            current["axis"] = np.array([parse_float(path, n, v, "axis angle") for v in vals[:3]]) * to_rad
            current["axis_order"] = vals[3] if len(vals) > 3 else "XYZ"
            current["axis_line"] = n
        elif low == "dof":
            bad = [v for v in vals if v.lower() not in ("rx", "ry", "rz", "tx", "ty", "tz", "l")]
            if bad:
                raise MocapFormatError(path, f"unknown dof {bad[0]!r}", n)
            if len(set(v.lower() for v in vals)) != len(vals):
                raise MocapFormatError(path, "a dof is listed twice", n)
            current["dof"] = [v.lower() for v in vals]
            current["dof_line"] = n
        elif low in ("limits", "limits-cont"):
            nums = [v for v in vals if v not in ("(", ")")]
            if len(nums) % 2:
                raise MocapFormatError(path, "a limit needs two values (min max)", n)
            for a, b in zip(nums[::2], nums[1::2]):
                lo, hi = (float(v) if v.lower() in ("-inf", "inf") else parse_float(path, n, v, "limit") for v in (a, b))
                if lo > hi:
                    raise MocapFormatError(path, f"limit ({a} {b}): the minimum exceeds the maximum", n)
                current["limits"].append((lo, hi))
            pending_limits = max(0, len(current["dof"]) - len(current["limits"]))
            continue
        pending_limits = 0
    if current is not None:
        raise MocapFormatError(path, f"bone block begun at line {current['line']} has no 'end'", current["line"])
    if not bones:
        raise MocapFormatError(path, "the :bonedata section has no bones")
    return bones


def _finish_bone(path, b, bones, to_rad):
    n = b["line"]
    name = b.get("name")
    if not name:
        raise MocapFormatError(path, "bone block without a name", n)
    if name in bones or name == "root":
        raise MocapFormatError(path, f"bone {name!r} is defined twice", n)
    if b["direction"] is None or b["length"] is None:
        raise MocapFormatError(path, f"bone {name!r} lacks a direction or a length", n)
    norm = np.linalg.norm(b["direction"])
    if norm == 0 and b["length"] > 0:
        raise MocapFormatError(path, f"bone {name!r} has length {b['length']:g} but no direction (0 0 0)", n)
    direction = b["direction"] / norm if norm > 0 else b["direction"]
    c = _axis_frame(path, b.get("axis_line", n), b["axis"], b["axis_order"])
    rot = [d for d in b["dof"] if d[0] == "r"]
    if any(d[0] in "tl" for d in b["dof"]):
        raise MocapFormatError(path, f"bone {name!r}: translation/length dofs are not supported", b.get("dof_line", n))
    limits = b["limits"]
    if limits and len(limits) != len(b["dof"]):
        raise MocapFormatError(path, f"bone {name!r} has {len(b['dof'])} dofs but {len(limits)} limits", n)
    comp = rot[::-1]
    bones[name] = {
        "line": n,
        "tail": direction * b["length"],
        "axes": np.array([c @ AXES[d[1]] for d in comp]).reshape(-1, 3),
        "dof_names": tuple(comp),
        "limits": (np.array(limits[::-1], dtype=float) * to_rad) if limits else None,
        "columns": [("r", comp.index(d)) for d in rot],
        "parent": None,
    }


def _parse_hierarchy(path, lines, bones):
    """Children lists and a parents-first order of bone names; every bone must be placed."""
    children = {}
    for n, line in lines:
        words = line.split()
        if words[0].lower() in ("begin", "end"):
            continue
        parent, kids = words[0], words[1:]
        if parent != "root" and parent not in bones:
            raise MocapFormatError(path, f"hierarchy names unknown bone {parent!r}", n)
        for kid in kids:
            if kid not in bones:
                raise MocapFormatError(path, f"hierarchy names unknown bone {kid!r}", n)
            if bones[kid]["parent"] is not None:
                raise MocapFormatError(path, f"bone {kid!r} has two parents in the hierarchy", n)
            bones[kid]["parent"] = parent
        children.setdefault(parent, []).extend(kids)
    order, stack = [], list(reversed(children.get("root", [])))
    while stack:
        name = stack.pop()
        order.append(name)
        stack.extend(reversed(children.get(name, [])))
    missing = [b for b in bones if b not in order]
    if missing:
        raise MocapFormatError(path, f"bone {missing[0]!r} is not connected to the root in :hierarchy", bones[missing[0]]["line"])
    return children, order
