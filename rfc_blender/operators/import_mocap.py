"""File > Import > Motion Capture for RFC (.bvh) and (.asf/.amc): a file -> an armature."""
import json
import os

import bpy
from bpy.props import BoolProperty, EnumProperty, FloatProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ImportHelper

from .. import armature_build, mannequin, prefs
from ..engine import MocapFormatError, mocap
from ..props import MAXFRAME

_UP_AXES = (
    ("auto", "Auto", "Detect the up axis from the skeleton"),
    ("y", "Y Up", "The file is Y up (most BVH and all ASF/AMC)"),
    ("z", "Z Up", "The file is Z up"),
)
_UNITS = (("auto", "Auto", "BVH: from the skeleton's height; ASF: its declared units"),) + tuple(
    (key, key, f"{metres:g} metres per file unit") for key, metres in mocap.UNITS_M.items())


def add_mannequin(context, obj, clip=None):
    """The humanoid's shapes on an imported armature (its clip re-read from the source file)."""
    if clip is None:
        from .. import export

        clip = export.armature_to_clip(obj)
    python = None
    try:
        import mujoco  # noqa: F401  (in Blender's own Python only if the user put it there)
    except ImportError:
        python = prefs.interpreter(context)[0]
    return mannequin.build_mannequin(context, obj, mannequin.humanoid_geoms(clip, python))


class _ImportMocap(ImportHelper):
    """Shared properties and execute() of both importers."""

    bl_options = {"REGISTER", "UNDO"}

    up_axis: EnumProperty(name="Up Axis", items=_UP_AXES, default="auto")
    units: EnumProperty(name="Units", items=_UNITS, default="auto",
                        description="Length unit of the file; the armature is built in metres")
    frame_start: IntProperty(name="Start Frame", default=1, min=-MAXFRAME, max=MAXFRAME,
                             description="Scene frame of the clip's first frame")
    set_scene: BoolProperty(name="Set Scene Frame Rate and Range", default=True,
                            description="Make the scene's fps and frame range those of the clip "
                                        "(off: one key per clip frame whatever the scene's rate)")
    mannequin: BoolProperty(name="Mannequin", default=True,
                            description="Add the simulated humanoid's collision shapes as meshes on the bones")
    # As Blender's own BVH importer's Scale: for files not to scale (a figure 3.9 m tall)
    scale: FloatProperty(name="Scale", default=1.0, min=0.001, max=1000.0,
                         description="Make the figure this many times larger than its units give")
    target_height: FloatProperty(name="Target Height", default=0.0, min=0.0, max=100.0, unit="LENGTH",
                                 description="Scale the figure to this height (0: off; wins over Scale)")

    def execute(self, context):
        kwargs = self.as_keywords(ignore=("filter_glob", "filepath", "mannequin"))
        try:
            obj, clip = armature_build.import_mocap(context, self.filepath, **kwargs)
        except (MocapFormatError, ValueError) as err:
            self.report({"ERROR"}, str(err))
            return {"CANCELLED"}
        start, end = obj.animation_data.action.frame_range
        asf = kwargs.get("asf") or (mocap.find_asf(self.filepath) if self.filepath.lower().endswith(".amc") else "")
        rescaled = self.scale != 1.0 or self.target_height > 0
        obj[armature_build.IMPORT_PROP] = json.dumps({
            "asf": os.path.abspath(asf) if asf else "", "up_axis": self.up_axis,
            "units": clip.scale if rescaled else self.units,  # metres per file unit: training reads it the same
            "fps": kwargs.get("fps"), "frame_start": self.frame_start, "action": obj.animation_data.action.name})
        note = mocap.scale_note(clip)
        if note:  # imported as the file says, and said so
            self.report({"WARNING"}, note)
        extra = ""
        if self.mannequin:
            try:
                extra = f", mannequin of {len(add_mannequin(context, obj, clip))} bodies"
            except (RuntimeError, ValueError, OSError) as err:  # the armature stays; say why there is no body
                self.report({"WARNING"}, f"No mannequin: {err}")
        self.report({"INFO"}, f"Imported {os.path.basename(self.filepath)}: {len(obj.data.bones)} bones, "
                    f"frames {int(start)}-{int(end)}{extra}")
        return {"FINISHED"}


class RFC_OT_import_bvh(bpy.types.Operator, _ImportMocap):
    """Import a BVH file as an armature with its animation, ready for RFC training"""

    bl_idname = "rfc.import_bvh"
    bl_label = "Import BVH for RFC"

    filename_ext = ".bvh"
    filter_glob: StringProperty(default="*.bvh", options={"HIDDEN"})


class RFC_OT_import_amc(bpy.types.Operator, _ImportMocap):
    """Import an ASF/AMC motion (with its ASF skeleton) as an armature, ready for RFC training"""

    bl_idname = "rfc.import_amc"
    bl_label = "Import ASF/AMC for RFC"

    filename_ext = ".amc"
    filter_glob: StringProperty(default="*.amc", options={"HIDDEN"})
    asf: StringProperty(name="ASF Skeleton", subtype="FILE_PATH", default="",
                        description="The .asf skeleton; empty: the CMU-named one beside the AMC or in ../asf")
    fps: FloatProperty(name="Frame Rate", default=mocap.CMU_FPS, min=1.0, max=1000.0,
                       description="AMC files do not store their rate (CMU's are 120 Hz)")

    def draw(self, context):
        """File browser sidebar: the ASF field says which skeleton an empty field will use."""
        layout = self.layout
        layout.use_property_split = True
        layout.prop(self, "asf")
        if not self.asf:
            found = mocap.find_asf(self.filepath) if self.filepath.lower().endswith(".amc") else None
            text = f"Will use {os.path.basename(found)}" if found else "No ASF found beside the AMC"
            layout.label(text=text, icon="INFO")
        for name in ("fps", "up_axis", "units", "scale", "target_height", "frame_start", "set_scene", "mannequin"):
            layout.prop(self, name)


CLASSES = (RFC_OT_import_bvh, RFC_OT_import_amc)
