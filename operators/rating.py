"""Rating reconstructions: single ratings of a comparison, blind A/B sessions, and the ratings CSV.

Each ``execute`` runs :mod:`.work.rating` (imported when it runs), which keeps the session.
"""

import bpy
from bpy.props import BoolProperty, EnumProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper

from .scene_change import MATCH_SCENE_TIMING, OpensFileBrowser, file_kind, run_change
from .state import RATING_ITEMS, SESSION_RATING_ITEMS, NeedsModel


class MOTION_TENSOR_OT_start_rating_session(NeedsModel, bpy.types.Operator):
    """Plan a rating session (every clip at every rank setting, in a seeded random order, the original
    shown as A or B at random) and show its first pair"""

    bl_idname = "motion_tensor.start_rating_session"
    bl_label = "Start Rating Session"
    bl_options = {'REGISTER', 'UNDO'}

    clips: StringProperty(name="Clips", description="Clip names separated by commas; empty: every clip of "
                                                    "the model")
    ranks: StringProperty(name="Ranks", default="frame=12 dof=16; frame=32 dof=60; actor=2",
                          description="Rank settings separated by ';' (modes not named keep full rank)")
    blind: BoolProperty(name="Blind", default=True, description="Show the original as A or B at random")
    rater: StringProperty(name="Rater", description="Who rates")
    seed: IntProperty(name="Seed", default=-1, min=-1, description="Seed of the order and sides; -1: random")
    match_scene_timing: BoolProperty(**MATCH_SCENE_TIMING)

    def execute(self, context):
        from .work import rating
        return run_change(self, context, "Cannot start the rating session", rating.start_session)


class MOTION_TENSOR_OT_show_rating_pair(bpy.types.Operator):
    """Show the session's next (or previous) pair"""

    bl_idname = "motion_tensor.show_rating_pair"
    bl_label = "Show Rating Pair"
    bl_options = {'REGISTER', 'UNDO'}

    step: IntProperty(name="Step", default=1, description="1: the next pair, -1: the previous one")
    match_scene_timing: BoolProperty(**MATCH_SCENE_TIMING)

    def execute(self, context):
        from .work import rating
        return run_change(self, context, "Cannot show the pair", rating.show_next_pair)


class MOTION_TENSOR_OT_rate_pair(bpy.types.Operator):
    """Rate the pair shown on the paper's scale (or "cannot tell") and show the next one"""

    bl_idname = "motion_tensor.rate_pair"
    bl_label = "Rate Pair"
    bl_options = {'REGISTER', 'UNDO'}

    rating: EnumProperty(name="Rating", items=SESSION_RATING_ITEMS, default='GOOD',
                         description="The paper's scale, from excellent to poor, or cannot tell")
    match_scene_timing: BoolProperty(**MATCH_SCENE_TIMING)

    def execute(self, context):
        from .work import rating
        return run_change(self, context, "Cannot rate the pair", rating.rate_pair)


class MOTION_TENSOR_OT_render_rating_session(NeedsModel, OpensFileBrowser, bpy.types.Operator):
    """Render the session for rating outside Blender: a folder for the rater with one video per pair
    (pair_01.mp4, ...) and a sheet of pair numbers to fill in; the key to the pairs goes beside the
    folder (<folder>.key.json), not in it"""

    bl_idname = "motion_tensor.render_rating_session"
    bl_label = "Render Rating Session"
    bl_options = {'REGISTER', 'UNDO'}  # it shows each pair in turn, the compare armatures change

    directory: StringProperty(name="Folder", subtype='DIR_PATH', description="The rater's folder to write into")
    resolution: IntProperty(name="Height", default=360, min=64, max=2160, description="Video height, pixels")
    match_scene_timing: BoolProperty(**MATCH_SCENE_TIMING)

    def execute(self, context):
        from .work import rating
        return run_change(self, context, "Cannot render the rating session", rating.render_session)


class MOTION_TENSOR_OT_import_ratings(file_kind(".csv"), bpy.types.Operator, ImportHelper):
    """Take the ratings of a filled sheet (or a ratings CSV) into the rating session, joined with its key"""

    bl_idname = "motion_tensor.import_ratings"
    bl_label = "Import Ratings"
    bl_options = {'REGISTER', 'UNDO'}

    key: StringProperty(name="Key", subtype='FILE_PATH',
                        description="The session's key file (<folder>.key.json, written by Render Rating "
                                    "Session); empty: the scene's rating session, else the key beside the "
                                    "sheet's folder")

    def execute(self, context):
        from .work import rating
        return run_change(self, context, "Cannot import the ratings", rating.import_sheet)


class MOTION_TENSOR_OT_rate_comparison(bpy.types.Operator):
    """Store a rating of the compared reconstruction, with its ranks and E_mot"""

    bl_idname = "motion_tensor.rate_comparison"
    bl_label = "Rate Comparison"
    bl_options = {'REGISTER', 'UNDO'}

    rating: EnumProperty(name="Rating", items=RATING_ITEMS, default='GOOD',
                         description="The paper's scale, from excellent to poor")
    rater: StringProperty(name="Rater", description="Who rates")

    @classmethod
    def poll(cls, context):
        if not context.scene.motion_tensor.compare_ranks:
            cls.poll_message_set("Compare a clip first")
            return False
        return True

    def execute(self, context):
        from .work import rating
        return run_change(self, context, "Cannot rate the comparison", rating.rate_comparison)


class MOTION_TENSOR_OT_export_ratings(file_kind(".csv"), bpy.types.Operator, ExportHelper):
    """Write the ratings to CSV (rater, clip, ranks, memory %, E_mot, original side, rating, seconds
    watched): the session's pairs, rated or not, and the single ratings"""

    bl_idname = "motion_tensor.export_ratings"
    bl_label = "Export Ratings"
    bl_options = {'REGISTER'}

    def execute(self, context):
        from .work import rating
        return run_change(self, context, "Cannot export the ratings", rating.export_ratings)


classes = (
    MOTION_TENSOR_OT_start_rating_session,
    MOTION_TENSOR_OT_show_rating_pair,
    MOTION_TENSOR_OT_rate_pair,
    MOTION_TENSOR_OT_render_rating_session,
    MOTION_TENSOR_OT_import_ratings,
    MOTION_TENSOR_OT_rate_comparison,
    MOTION_TENSOR_OT_export_ratings,
)
