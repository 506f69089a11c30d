"""Scene settings of the RFC sidebar (`scene.rfc`): what to train and how to bake."""
import math

import bpy
from bpy.props import (BoolProperty, CollectionProperty, EnumProperty, FloatProperty, FloatVectorProperty, IntProperty,
                       PointerProperty, StringProperty)

# Every number a user can type has hard limits (tests/blender/check_faults.py sets each
# to NaN, inf and 1e300 and expects a finite value within them back).
MAXFRAME = 1048574
"""Blender's own frame limit (MAXFRAME)."""
MAX_MINUTES = 100000.0
"""A training budget of ~70 days: beyond it a number is a typing slip."""

def _finite(self, context):
    """Blender keeps a NaN typed into (or set from Python on) a float property, past its
    min/max: put such a value back to the property's default."""
    for prop in self.bl_rna.properties:
        if prop.type != "FLOAT" or prop.is_readonly:
            continue
        value = getattr(self, prop.identifier)
        if not all(math.isfinite(v) for v in (value if prop.array_length else [value])):
            setattr(self, prop.identifier, prop.default_array if prop.array_length else prop.default)


MODES = (
    ("implicit", "RFC-Implicit", "A 6-D residual wrench on the root (the paper's default for long motions)"),
    ("explicit", "RFC-Explicit", "Residual forces at contact points on chosen bodies"),
    ("off", "Off", "No residual forces (the DeepMimic baseline)"),
)
MOTION_KINDS = (
    ("auto", "Auto", "Running for a clip whose root runs (faster than 2.2 m/s) most of the time, else General"),
    ("general", "General", "Any motion: dance, kicks, acrobatics"),
    ("run", "Running", "Runs: the residual force pushes the body at most a tenth of its weight forward or "
     "sideways and the feet are kept from sliding, so a run leans on a third less of it (walks, dance and kicks "
     "track worse this way)"),
)
PRESETS = (
    ("fast", "Fast", "Small batches and nets for a budget of minutes on a few cores"),
    ("paper", "Paper", "The paper's PPO settings (50,000 samples per iteration; days of training)"),
)
SOURCES = (
    ("ARMATURE", "Armature Motion", "Export what the armature plays (any armature, action and frame range)"),
    ("FILE", "Original File", "Train on the file the armature was imported from, whole, with its own joint "
                              "layout and limits (e.g. the paper's 38-DoF CMU humanoid)"),
)
TARGETS = (
    ("COPY", "New Armature", "Bake onto a new object named after the armature (the original keeps its action)"),
    ("SELF", "This Armature", "Give the armature itself a new action"),
)


SYNTH_SOURCES = (
    ("ACTIONS", "Actions", "Export the listed actions of the armature (one skeleton) as the training clips"),
    ("FOLDER", "Folder of Files", "Every .bvh in a folder (or its .amc files with the folder's one .asf)"),
)
LAYOUTS = (
    ("grid", "Grid", "Rows and columns Spacing apart, centred on the 3D cursor"),
    ("scatter", "Scatter", "Random places in an area around the 3D cursor, at least Spacing apart"),
)
FACINGS = (
    ("random", "Random", "Each character starts facing a random direction"),
    ("FIXED", "Direction", "Every character starts facing the same direction"),
)
ON_FAILURE = (
    ("bake-others", "Bake the Others", "A character that fails (its synthesis worker killed, an error) is left out; "
                                       "the others are baked"),
    ("bake-none", "Bake None", "If any character fails, nothing is added to the scene"),
)


class RFCActionItem(bpy.types.PropertyGroup):
    action: PointerProperty(name="Action", type=bpy.types.Action)


def _is_armature(_self, obj):
    return obj.type == "ARMATURE"


def _show_forces(self, _context):
    from . import bake

    bake.show_forces(self.show_forces)


class RFCSettings(bpy.types.PropertyGroup):
    armature: PointerProperty(name="Armature", type=bpy.types.Object, poll=_is_armature,
                              description="Armature to train on (empty: the active object)")
    action: PointerProperty(name="Action", type=bpy.types.Action,
                            description="Motion to imitate (empty: the armature's current action)")
    motion_source: EnumProperty(name="Motion", items=SOURCES, default="ARMATURE")
    use_custom_range: BoolProperty(name="Custom Frame Range", default=False,
                                   description="Train on a part of the action (off: all its keys)")
    frame_start: IntProperty(name="Start", default=1, min=-MAXFRAME, max=MAXFRAME)
    frame_end: IntProperty(name="End", default=250, min=-MAXFRAME, max=MAXFRAME)
    mode: EnumProperty(name="Residual Forces", items=MODES, default="implicit")
    explicit_bodies: StringProperty(name="Bodies", default="",
                                    description="Comma-separated bone names that get explicit forces "
                                                "(empty: the pelvis and both feet)")
    motion_kind: EnumProperty(name="Motion Kind", items=MOTION_KINDS, default="auto")
    preset: EnumProperty(name="Quality", items=PRESETS, default="fast")
    minutes: FloatProperty(update=_finite, name="Budget (min)", default=10.0, min=0.1, max=MAX_MINUTES, soft_max=600.0,
                           description="Minutes of training (across resumes)")
    active_job: StringProperty(name="Job", default="", description="The job the panel shows in detail")
    bake_target: EnumProperty(name="Bake Onto", items=TARGETS, default="COPY")
    bake_arrows: BoolProperty(name="Force Arrows", default=True,
                              description="Add one keyed arrow per residual force")
    newtons_per_metre: FloatProperty(update=_finite, name="Newtons per Metre", default=200.0, min=1.0, max=1e6,
                                     description="Arrow length: this many newtons make a 1 m arrow")
    # Motion synthesis (dual policy)
    synth_source: EnumProperty(name="Learn From", items=SYNTH_SOURCES, default="ACTIONS")
    synth_actions: CollectionProperty(type=RFCActionItem, name="Actions")
    synth_folder: StringProperty(name="Folder", subtype="DIR_PATH", default="",
                                 description="Folder of motion files of one skeleton")
    synth_minutes: FloatProperty(update=_finite, name="Budget (min)", default=60.0, min=0.1, max=MAX_MINUTES, soft_max=1440.0,
                                 description="Minutes of training, both stages together (a fifth for the kinematic "
                                             "policy)")
    synth_seconds: FloatProperty(update=_finite, name="Length (s)", default=20.0, min=0.1, max=86400.0, soft_max=600.0,
                                 description="Seconds of new motion to synthesize and bake")
    synth_seed: IntProperty(name="Seed", default=0, min=0, max=2**31 - 1, description="Different seeds give different motion")
    crowd_count: IntProperty(name="Characters", default=10, min=1, max=10000, soft_max=200)
    crowd_layout: EnumProperty(name="Layout", items=LAYOUTS, default="grid")
    crowd_spacing: FloatProperty(update=_finite, name="Spacing (m)", default=2.0, min=0.1, max=1000.0, description="Distance between characters "
                                 "(the minimum, for Scatter)")
    crowd_area: FloatVectorProperty(update=_finite, name="Area (m)", size=2, default=(20.0, 20.0), min=0.1, max=10000.0,
                                    description="Width and depth of the scatter area")
    crowd_facing: EnumProperty(name="Facing", items=FACINGS, default="random")
    crowd_facing_deg: FloatProperty(update=_finite, name="Direction (deg)", default=0.0, min=-360.0, max=360.0,
                                    description="Start direction about Z (0 = the rig's own facing)")
    crowd_on_failure: EnumProperty(name="On Failure", items=ON_FAILURE, default="bake-others",
                                   description="What Bake Crowd does when some characters fail")
    crowd_arrows: BoolProperty(name="Force Arrows", default=False,
                               description="Residual-force arrows for every character")
    synth_progress: StringProperty(name="Synthesis Progress", default="", options={"SKIP_SAVE"})
    show_forces: BoolProperty(name="Show Forces", default=True, update=_show_forces,
                              description="Show or hide the residual-force arrows")


def register():
    bpy.utils.register_class(RFCActionItem)
    bpy.utils.register_class(RFCSettings)
    bpy.types.Scene.rfc = PointerProperty(type=RFCSettings)


def unregister():
    del bpy.types.Scene.rfc
    bpy.utils.unregister_class(RFCSettings)
    bpy.utils.unregister_class(RFCActionItem)
