"""The one place that knows how actions store F-Curves in each Blender version.

- 4.2 / 4.3: an action owns a flat `Action.fcurves` list.
- 4.4+ (slotted actions): action -> slot (what it animates) + layer -> keyframe strip ->
  channelbag (per slot) -> fcurves. 4.4/4.5 keep `Action.fcurves` as a legacy proxy;
  5.0 removed it. An object plays a slot through `animation_data.action_slot`.
  `channelbag.fcurves.new` takes a `group_name` from 5.0 on; on 4.4/4.5 the F-Curve is
  put into a `channelbag.groups` entry afterwards.
- 5.1-5.3 (Python 3.13, numpy 2): nothing the add-on uses changed. Checked by comparing the
  RNA of bpy 5.0.1 and 5.3.1 (properties and function signatures of Action, its slots,
  layers, strips, channelbags, F-Curves and keyframes, AnimData, Object, PoseBone, Scene,
  Image, UILayout, AddonPreferences, WindowManager; `bpy.app`, `bpy.app.timers`): the action
  API is identical, the rest only gained members (`deep_hash`, `UILayout.prop` options,
  `bpy.app.handlers.exit_pre`); `bpy.app.online_access` and the timers are unchanged. The
  extension manifest schema 1.0.0 is the same for add-ons (5.3 adds the `asset-library`
  type). The add-on draws no GPU overlays (the force arrows are keyed objects). The bpy
  module of 5.3 ends normally at exit, as 5.0 does.

One more version difference lives here because it has no better home: `exit_process`
(the end of a process that runs Blender as the `bpy` module).

Keys are written in bulk with `keyframe_points.add(n)` + `foreach_set('co', ...)`,
hundreds of times faster than per-frame `keyframe_insert`.
"""
import os
import sys

import bpy
import numpy as np

SLOTTED = bpy.app.version >= (4, 4, 0)
"""True when actions have slots, layers, strips and channelbags."""


def _fcurves_new_takes_group():
    """True when `channelbag.fcurves.new` has a `group_name` parameter (5.0+; not 4.4/4.5)."""
    rna = getattr(bpy.types, "ActionChannelbagFCurves", None)
    if rna is None:
        return False
    new = rna.bl_rna.functions.get("new")
    return new is not None and "group_name" in new.parameters.keys()


_NEW_TAKES_GROUP = SLOTTED and _fcurves_new_takes_group()

_LINEAR = 1
"""Enum value of 'LINEAR' in Keyframe.interpolation (CONSTANT=0, LINEAR=1, BEZIER=2)."""


def new_action(obj, name):
    """Create an action, assign it to `obj` and return (action, fcurves collection).

    The collection has `.new(data_path, index)` and iterates over the F-Curves; on 4.4+ it
    is the channelbag of a new slot for `obj`, on 4.2 the action's own list.
    """
    action = bpy.data.actions.new(name)
    adt = obj.animation_data or obj.animation_data_create()
    if not SLOTTED:
        adt.action = action
        return action, action.fcurves
    slot = action.slots.new(id_type="OBJECT", name=obj.name)
    strip = action.layers.new("Layer").strips.new(type="KEYFRAME")
    channelbag = strip.channelbag(slot, ensure=True)
    adt.action = action
    adt.action_slot = slot
    return action, channelbag.fcurves


def new_fcurve(fcurves, data_path, index, group):
    """A new F-Curve in `fcurves` (from `new_action`), filed under the channel group `group`."""
    if _NEW_TAKES_GROUP:
        return fcurves.new(data_path, index=index, group_name=group)
    if not SLOTTED:
        return fcurves.new(data_path, index=index, action_group=group)
    fcurve = fcurves.new(data_path, index=index)  # 4.4/4.5: group it afterwards
    groups = fcurves.data.groups  # the channelbag's
    fcurve.group = groups.get(group) or groups.new(group)
    return fcurve


def object_fcurves(obj):
    """The F-Curves that animate `obj` (its action, and on 4.4+ its slot), or [] if none."""
    adt = obj.animation_data
    if adt is None or adt.action is None:
        return []
    if not SLOTTED:
        return list(adt.action.fcurves)
    slot = adt.action_slot
    if slot is None:
        return []
    out = []
    for layer in adt.action.layers:
        for strip in layer.strips:
            if strip.type == "KEYFRAME":
                bag = strip.channelbag(slot)
                if bag is not None:
                    out.extend(bag.fcurves)
    return out


def assign_action(obj, action, slot=None):
    """Make `obj` play `action` (on 4.4+ with `slot`, default: a slot for objects in it).

    Returns the previous (action, slot) so that a caller can restore it.
    """
    adt = obj.animation_data or obj.animation_data_create()
    previous = (adt.action, adt.action_slot if SLOTTED else None)
    adt.action = action
    if SLOTTED and action is not None:
        if slot is None:
            slot = next((s for s in action.slots if s.target_id_type in {"OBJECT", "UNSPECIFIED"}), None)
        if slot is not None:
            adt.action_slot = slot
    return previous


def write_keys(fcurve, frames, values, linear=True):
    """Key `fcurve` at `frames` (n,) with `values` (n,) in bulk; linear interpolation by default."""
    n = len(frames)
    points = fcurve.keyframe_points
    points.add(n)
    co = np.empty(2 * n, dtype=np.float32)
    co[0::2] = frames
    co[1::2] = values
    points.foreach_set("co", co)
    if linear:
        try:
            points.foreach_set("interpolation", np.full(n, _LINEAR, dtype=np.int32))
        except (TypeError, ValueError, RuntimeError, AttributeError):  # no bulk enum access: keep Bezier, exact on the keys
            pass
    fcurve.update()


def exit_process(status=0):
    """End a script that runs Blender as the `bpy` module with exit status `status`.

    The `bpy` module builds of 4.2 and 4.5 (bpy==4.2.23, 4.5.15) crash (4.2: SIGSEGV in
    `bpy_class_free` from a C++ static destructor) or hang (4.5: a destructor waits on a
    thread) after Python has finalized, once a property with a Python `update` or `poll`
    callback was registered, as this add-on's settings are. There the process leaves with
    `os._exit` after flushing; 5.0+ and Blender itself (`blender -b -P`) exit normally.
    Does not return.
    """
    if bpy.app.binary_path == "" and bpy.app.version < (5, 0, 0):
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(int(status or 0))
    sys.exit(status)
