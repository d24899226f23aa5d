"""Scene state of MotionTensor: ``scene.motion_tensor`` (a :class:`MotionTensorSceneProperties`).

``clips`` lists the imported clips with their natural-mode labels (actor,
style, repetition); the model settings say how Build turns them into a
model; the packed model itself lives in :mod:`.packed_model`.  The update
callbacks of the sliders, ranks and live toggle hand over to the live path
(:mod:`.work.live`), each importing the module that does the work when it
runs, as the operators' polls import what they ask.  Panels and every operator
module import this module; it imports only ``bpy`` (nothing below imports it).
"""

import bpy
from bpy.props import (
    BoolProperty, CollectionProperty, EnumProperty, FloatProperty, IntProperty, PointerProperty,
    StringProperty,
)


class NeedsModel:
    """Operator mixin: available once the scene holds a model."""

    @classmethod
    def poll(cls, context):
        from .packed_model import has_model
        if not has_model(context.scene):
            cls.poll_message_set("Build or load a model first")
            return False
        return True


class NeedsClipArmature:
    """Operator mixin: available when the active object is a MotionTensor armature with an Action."""

    @classmethod
    def poll(cls, context):
        from .bridge.armature import active_clip_armature
        if active_clip_armature(context) is None:
            cls.poll_message_set("Make an armature imported by MotionTensor, with an Action, active")
            return False
        return True


def _is_armature(_self, obj):
    return obj.type == 'ARMATURE'


class MotionTensorClip(bpy.types.PropertyGroup):
    """One imported clip: its Action on an armature, where it came from, and its labels.

    ``name`` (inherited) is the clip's name, the Action's name when imported.
    """

    action: PointerProperty(name="Action", type=bpy.types.Action,
                            description="The clip's keys (one Action per clip)")
    armature: PointerProperty(name="Armature", type=bpy.types.Object, poll=_is_armature,
                              description="Armature of the clip's skeleton (shared by its clips)")
    actor: StringProperty(name="Actor", description="Actor label (natural mode 'actor')")
    style: StringProperty(name="Style", description="Style or motion class label (natural mode 'style')")
    repetition: StringProperty(name="Repetition",
                               description="Repetition label (natural mode 'repetition'), e.g. 1, 2, 3")
    source_path: StringProperty(name="Source", subtype='FILE_PATH',
                                description="File the clip was imported from")
    source_armature: StringProperty(name="Source Armature",
                                    description="Armature whose Action the clip was added from (Add Actions)")
    source_action: StringProperty(name="Source Action",
                                  description="Action the clip was added from (Add Actions)")
    fps: FloatProperty(name="FPS", min=0.0, description="Frames per second of the clip")
    frames: IntProperty(name="Frames", min=0, description="Number of frames of the clip")
    select: BoolProperty(name="Select", description="Selected for label editing")
    include: BoolProperty(name="Include", default=True, description="Build the model from this clip")


def _synthesis_changed(self, context):
    from .work import live
    live.settings_changed(self.id_data)


def _captions_changed(self, context):
    from . import render
    render.show_captions(self.id_data, self.compare_captions)


def _ranks_changed(self, context):
    from .work import live
    live.ranks_changed(self.id_data)


class MotionTensorWeight(bpy.types.PropertyGroup):
    """One slider of the synthesis panel: the weight of one entry of a natural mode.

    ``name`` (inherited) is ``"<mode>:<label>"``.  Weights over a mode's entries
    are any real numbers: the soft range goes beyond [0, 1] for extrapolation.
    """

    mode: StringProperty(name="Mode", description="Natural mode, e.g. style, actor, repetition")
    label: StringProperty(name="Label", description="The mode's entry, e.g. grabHighR, bd, 1")
    weight: FloatProperty(name="Weight", default=0.0, soft_min=-1.0, soft_max=2.0, step=5,
                          precision=3, update=_synthesis_changed,
                          description="Weight of this entry in the synthesized motion (1 = this entry "
                                      "only; values outside [0, 1] extrapolate)")


class MotionTensorProjection(bpy.types.PropertyGroup):
    """One bar of Analyse Clip: how much of one entry of a natural mode the analysed clip is.

    ``name`` (inherited) is ``"<mode>:<label>"``; a mode's weights sum to 1.
    """

    mode: StringProperty(name="Mode", description="Natural mode, e.g. style, actor, repetition")
    label: StringProperty(name="Label", description="The mode's entry, e.g. grabHighR, bd, 1")
    weight: FloatProperty(name="Weight", precision=3, soft_min=0.0, soft_max=1.0,
                          description="The clip's projected weight of this entry")


class MotionTensorModeRank(bpy.types.PropertyGroup):
    """Rank of one tensor mode: ``name`` is the mode, ``maximum`` its size."""

    rank: IntProperty(name="Rank", min=1, default=1, update=_ranks_changed,
                      description="Rank of the model for synthesis (at most the mode's size)")
    compare_rank: IntProperty(name="Compare Rank", min=1, default=1,
                              description="Rank of the reconstruction shown by Compare")
    maximum: IntProperty(name="Maximum", min=1, default=1, description="Size of the mode")


#: The paper's six grades as enum items: motion_tensor.ratings.RATING_SCALE with "(grade n)", spelt
#: out because registering must not import the core (tests/blender/test_rating.py checks they agree).
RATING_ITEMS = [
    ('EXCELLENT', "Excellent", "No visible difference (grade 1)"),
    ('VERY_GOOD', "Very Good", "Hardly visible differences (grade 2)"),
    ('GOOD', "Good", "Small differences (grade 3)"),
    ('SATISFYING', "Satisfying", "Visible differences, motion intact (grade 4)"),
    ('SUFFICIENT', "Sufficient", "Clear differences, motion still recognisable (grade 5)"),
    ('POOR', "Poor", "The motion is lost (grade 6)"),
]
#: Session answers: the grades and motion_tensor.ratings.CANNOT_TELL.
SESSION_RATING_ITEMS = RATING_ITEMS + [('CANNOT_TELL', "Cannot tell", "The rater could not judge this pair")]


class MotionTensorRating(bpy.types.PropertyGroup):
    """A rater's judgement of one compared reconstruction (``name`` is the clip)."""

    actor: StringProperty(name="Actor")
    style: StringProperty(name="Style")
    repetition: StringProperty(name="Repetition")
    ranks: StringProperty(name="Ranks", description="Ranks of the rated reconstruction, mode=rank")
    memory_percent: FloatProperty(name="Memory %", description="Memory of the model at those ranks")
    e_mot: FloatProperty(name="E_mot", description="The paper's error of the reconstruction, degrees")
    rating: EnumProperty(name="Rating", items=SESSION_RATING_ITEMS, default='GOOD')
    rater: StringProperty(name="Rater", description="Who rated")
    original_side: StringProperty(name="Original Side", default="A",
                                  description="Where the original was shown: A (left) or B (right)")
    seconds_watched: FloatProperty(name="Seconds Watched", min=0.0,
                                   description="How long the comparison was watched before rating")


# --- retargeting onto the user's rig (operators/retarget/) ---

class MotionTensorBonePair(bpy.types.PropertyGroup):
    """One row of the bone map: ``name`` (inherited) is the source joint, ``target_bone`` its bone."""

    target_bone: StringProperty(name="Target Bone", description="Bone of the target armature animated like "
                                                                "this source joint (empty: unmapped)")
    how: StringProperty(name="How", description="How the pair was found: landmark, root, chain, digit, "
                                                "name or preset")


class MotionTensorRetargetSettings(bpy.types.PropertyGroup):
    """The Retarget panel: the user's armature, the bone map and the last result's foot skate."""

    target: PointerProperty(name="Target", type=bpy.types.Object, poll=_is_armature,
                            description="Your armature: Retarget keys the motion on it")
    fix_feet: BoolProperty(name="Fix Feet", default=True,
                           description="Hold each foot where it lands while in contact")
    rigify_ik: BoolProperty(name="Rigify IK", default=False,
                            description="On a generated Rigify rig, key the legs and arms in IK (foot and hand "
                                        "IK controls, pole targets, IK/FK switch to IK); off: FK")
    bone_map: CollectionProperty(type=MotionTensorBonePair, name="Bone Map")
    active_pair_index: IntProperty(name="Active Pair", min=0)
    map_source: StringProperty(name="Map Source", options={'HIDDEN'},
                               description="Skeleton fingerprint of the source the bone map was made for")
    map_target: StringProperty(name="Map Target", options={'HIDDEN'},
                               description="Target armature the bone map was made for")
    skate_before: FloatProperty(name="Foot Skate Before", precision=3,
                                description="Mean horizontal speed of the lowest toe point while it is "
                                            "within 3 cm of the floor, before the fix, m/s (0: never)")
    skate_after: FloatProperty(name="Foot Skate After", precision=3,
                               description="Mean horizontal speed of the lowest toe point while it is "
                                           "within 3 cm of the floor, after the fix, m/s (0: never)")
    feet_summary: StringProperty(name="Feet", description="The last retarget's toe speed near the floor "
                                                          "and lowest toe, before -> after the fix")


class MotionTensorSceneProperties(bpy.types.PropertyGroup):
    """Everything MotionTensor keeps per scene (``scene.motion_tensor``)."""

    clips: CollectionProperty(type=MotionTensorClip, name="Clips")
    active_clip_index: IntProperty(name="Active Clip", min=0)

    # model settings (what Build uses)
    representation: EnumProperty(name="Representation", default='quaternion', items=[
        ('quaternion', "Quaternion", "4 numbers per rotating joint + root translation (HDM05: 119)"),
        ('euler', "Euler", "The file's DOFs in radians (HDM05: 62)")])
    layout: EnumProperty(name="Layout", default='frame_dof', items=[
        ('frame_dof', "Frame x DOF", "Technical modes frame and DOF"),
        ('data', "Data", "One technical mode: frame x DOF flattened")])
    features: EnumProperty(name="Warping Features", default='auto', items=[
        ('auto', "Auto", "The paper's choice for the clips' motion class (their Style labels): feet for "
                         "walk/jog/sneak/hop/kick, the hand used for grab/deposit, hands and feet for "
                         "cartwheel, else Full"),
        ('full', "Full", "COM acceleration and the angular momenta of all twelve limb segments"),
        ('grabbing', "Grabbing", "COM acceleration and the right hand's angular momentum"),
        ('grabbing_left', "Grabbing (Left)", "COM acceleration and the left hand's angular momentum"),
        ('walking', "Walking", "COM acceleration and the feet's angular momenta"),
        ('cartwheel', "Cartwheel", "Angular momenta of hands and feet")],
        description="Physics features the clips are time-warped on (motion_tensor.physics presets)")
    reference_clip: StringProperty(name="Reference Clip",
                                   description="Clip the others are aligned to (empty: the first)")
    n_frames: IntProperty(name="Frames", min=0, default=0,
                          description="Frames of the aligned clips (0: the reference's, resampled to "
                                      "30 Hz)")
    repetitions: EnumProperty(name="Repetitions", default='common', items=[
        ('common', "Common", "Keep the first k takes of every actor and style, k the smallest count "
                             "(uneven take counts are the normal case)"),
        ('impute', "All, Imputed", "Keep every take; grid cells without one are imputed"),
        ('strict', "Strict", "Keep every take; grid cells without one stop the build and are listed")],
        description="Which takes Build uses when actors recorded a style a different number of times")
    fill: EnumProperty(name="Missing Cells", default='none', items=[
        ('none', "Report", "Missing grid cells stop the build and are listed"),
        ('impute', "Impute", "Fill missing cells by low-rank imputation")],
        description="With Common repetitions: what happens to actor/style pairs without any take")
    mode_ranks: CollectionProperty(type=MotionTensorModeRank, name="Ranks")

    # the built model (its bytes live in scene["motion_tensor_model"], see operators/packed_model.py)
    model_hash: StringProperty(name="Model Hash", options={'HIDDEN'},
                               description="Content hash of the model packed in this scene")
    tensor_shape: StringProperty(name="Tensor Shape")
    memory_percent: FloatProperty(name="Memory %", precision=2)
    e_total: FloatProperty(name="E_total", precision=3, description="Mean E_mot over the tensor's "
                                                                   "motions at the ranks, degrees")

    # synthesis
    weights: CollectionProperty(type=MotionTensorWeight, name="Weights")
    target: PointerProperty(name="Target", type=bpy.types.Object, poll=_is_armature,
                            description="Armature the synthesized motion is keyed on")
    live: BoolProperty(name="Live", default=False, update=_synthesis_changed,
                       description="Rewrite the target's Action whenever a weight or rank changes")
    blend_timing: BoolProperty(name="Blend Timing", default=True, update=_synthesis_changed,
                               description="Blend the clips' timing with the same weights (a blend of a "
                                           "slow and a fast style takes the time in between); off: the "
                                           "reference clip's timing")
    live_note: StringProperty(name="Live Note",
                              description="Why the last slider, rank or Live change left the live target (or its "
                                          "rig) as it was ('' when it was rewritten)")
    # the target's estimated error, written with every synthesis on it (operators/work/synthesis.py)
    reliability_frames: IntProperty(name="Estimated Error Frames", min=0,
                                    description="Frames of the target's estimated error curve (0: none yet)")
    reliability_mean: FloatProperty(name="Estimated Error", precision=2,
                                    description="Mean over the frames of the target synthesis' estimated "
                                                "error (leave-one-out reconstruction error of the cells "
                                                "nearest to the weights), degrees")
    reliability_max: FloatProperty(name="Estimated Error Max", precision=2,
                                   description="Largest estimated error of a frame of the target synthesis, "
                                               "degrees")
    reliability_note: StringProperty(name="Estimated Error Note",
                                     description="Why the target synthesis has no estimated error")
    # what the animator sees: motion_quality of the target synthesis as keyed, and the roughest of the
    # model's clips as the target would show them, written with every synthesis (NaN: "n/a" on this rig)
    quality_frames: IntProperty(name="Quality Frames", min=0,
                                description="Frames of the measured target synthesis (0: none yet)")
    quality_max_pop: FloatProperty(name="Max Pop", precision=1,
                                   description="Largest turn of a joint between two frames, degrees per frame")
    quality_p99_pop: FloatProperty(name="P99 Pop", precision=1,
                                   description="99th percentile over frames of the largest turn of a joint "
                                               "to the next frame, degrees per frame")
    quality_jerk: FloatProperty(name="Jerk", precision=0,
                                description="Mean |third time derivative| of the joint positions, m/s³")
    quality_toe_speed: FloatProperty(name="Toe Speed Near the Floor", precision=2,
                                     description="Mean horizontal speed of the lowest toe point while it is "
                                                 "less than 3 cm above the floor, m/s")
    quality_lowest_toe: FloatProperty(name="Lowest Toe", precision=3,
                                      description="Lowest height of a toe point above the floor, m")
    clips_max_pop: FloatProperty(name="Clips' Max Pop", precision=1,
                                 description="Largest max pop of the model's clips, degrees per frame")
    clips_p99_pop: FloatProperty(name="Clips' P99 Pop", precision=1,
                                 description="Largest p99 pop of the model's clips, degrees per frame")
    clips_jerk: FloatProperty(name="Clips' Jerk", precision=0,
                              description="Largest mean jerk of the model's clips, m/s³")
    clips_quality_of: StringProperty(name="Clips' Quality Of", options={'HIDDEN'},
                                     description="The model, scene rate and Blend Timing the clips' "
                                                 "figures were measured for")

    # analysis of a clip (operators/analysis.py)
    analysis: CollectionProperty(type=MotionTensorProjection, name="Projection")
    analysis_clip: StringProperty(name="Analysed Clip", description="The clip Analyse Clip projected")
    analysis_labels: StringProperty(name="Classification",
                                    description="Nearest entry per mode, with how often the model's own "
                                                "left-out takes with as close a call were named right")

    # comparison and rating
    compare_clip: StringProperty(name="Compare Clip", description="Clip to compare with its reconstruction")
    compare_display: EnumProperty(name="Display", default='SIDE_BY_SIDE', items=[
        ('SIDE_BY_SIDE', "Side by Side", "Reconstruction offset beside the original"),
        ('OVERLAY', "Overlay", "Reconstruction on top of the original, in another colour")])
    compare_offset: FloatProperty(name="Offset", default=1.5, subtype='DISTANCE', unit='LENGTH')
    compare_ranks: StringProperty(name="Compared Ranks", description="Ranks of the last comparison")
    compare_e_mot: FloatProperty(name="E_mot", precision=3, description="E_mot of the last "
                                                                       "comparison, degrees")
    compare_memory_percent: FloatProperty(name="Memory %", precision=2)
    ratings: CollectionProperty(type=MotionTensorRating, name="Ratings")
    active_rating_index: IntProperty(name="Active Rating", min=0)

    # blind rating session (operators/rating.py): the core's RatingSession as JSON, and the pair shown
    compare_captions: BoolProperty(name="Captions", default=True, update=_captions_changed,
                                   description="Show the captions under the compared figures")
    rating_session: StringProperty(name="Rating Session", options={'HIDDEN'},
                                   description="The rating session (motion_tensor.ratings.RatingSession as JSON)")
    rating_index: IntProperty(name="Pair", min=0, description="The session's pair shown (0-based)")

    # retargeting onto the user's rig
    retarget: PointerProperty(type=MotionTensorRetargetSettings, name="Retarget")


classes = (MotionTensorClip, MotionTensorWeight, MotionTensorProjection, MotionTensorModeRank, MotionTensorRating,
           MotionTensorBonePair, MotionTensorRetargetSettings, MotionTensorSceneProperties)


def register():
    bpy.types.Scene.motion_tensor = PointerProperty(type=MotionTensorSceneProperties)


def unregister():
    del bpy.types.Scene.motion_tensor
