"""Every name MotionTensor gives Blender data: custom (ID) properties, the action slot, F-curve groups.

One place, importing nothing, so that any module (an operator at registration, a panel, the
bridge) reads the names without pulling in the work behind them, and two modules can never spell
one property two ways.  Values are stored in .blend files: renaming one orphans what users saved.
"""

# --- armatures and Actions (operators/bridge) ---
#: Name of the one action slot every clip uses (its identifier is ``"OB" + SLOT_NAME``).
SLOT_NAME = "MotionTensor"
#: Armature-data custom property holding the skeleton as JSON.
SKELETON_PROPERTY = "motion_tensor_skeleton"
#: Armature-data and Action custom property holding the skeleton's fingerprint.
SKELETON_ID_PROPERTY = "motion_tensor_skeleton_id"
#: Action custom property holding the frames per second its keys are at.
FPS_PROPERTY = "motion_tensor_fps"
#: Action custom property holding a retimed motion's ``metadata["timing"]`` (which source frame each key plays).
TIMING_PROPERTY = "motion_tensor_timing"
#: Action custom property holding a synthesis' weights as JSON, ``{mode: {label: weight}}``.
WEIGHTS_PROPERTY = "motion_tensor_weights"

# --- the scene's model and clips ---
#: Natural modes a model is built over, in axis order: the clip-list items' label properties.
NATURAL_MODES = ("actor", "style", "repetition")
#: Scene custom property holding the packed model (the bytes of its .npz file).
MODEL_PROPERTY = "motion_tensor_model"
#: Clip-list item ID property: why the clip's file was not read whole ("truncated, kept 529 of 1247
#: frames"), set by Import and repeated by Build for the clips it uses.
IMPORT_WARNING = "import_warning"

# --- synthesis ---
#: Action custom property marking the Action the live sliders rewrite (its value: the target's name).
LIVE_PROPERTY = "motion_tensor_live"
#: Action custom property marking the Action Build and Load Model show on a target (rewritten by the next).
RESULT_PROPERTY = "motion_tensor_result"
#: Custom property of the synthesis target keyed with the estimated error per frame (degrees).
CONFIDENCE_PROPERTY = "motion_tensor_confidence"
#: F-curve group of the curves MotionTensor keys beside a motion's bones (the estimated error).
CURVE_GROUP = "MotionTensor"

# --- retargeting ---
#: Action custom property marking the Action the live sliders rewrite on a retarget target.
LIVE_RETARGET_PROPERTY = "motion_tensor_live_retarget"

# --- display and comparison ---
#: Object custom property naming the part a display armature plays (original, reconstruction, synthesis).
ROLE_PROPERTY = "motion_tensor_role"
#: Object custom property of the caption text objects under the compared figures (the role captioned).
CAPTION_PROPERTY = "motion_tensor_caption"
#: Custom properties the feature Empty carries, animated: COM acceleration per Blender axis (m/s^2).
COM_ACCELERATION_PROPERTIES = ("com_acceleration_x", "com_acceleration_y", "com_acceleration_z")

# --- root motion and clips from any armature ---
#: Action custom property holding the armature object's transform (16 numbers, row by row) before
#: the Action's root motion ('OBJECT') keyed the object: where the object goes back to without it.
OBJECT_BASE_PROPERTY = "motion_tensor_object_base"
#: Blender's F-curve group of an object's own transform keys.
OBJECT_TRANSFORMS_GROUP = "Object Transforms"
