"""The live path, one owner: a slider, rank or Live change -> the synthesis on the target -> the user's rig.

With Live on, the update callbacks of :mod:`..state` call :func:`settings_changed` (a rank change
:func:`ranks_changed` first), which rewrites the target's live Action in place
(:func:`.synthesis.keyed_synthesis`, its estimated error and quality included) and hands the one
:class:`.synthesis.Synthesis` it made to the Retarget panel's rig
(:func:`..retarget.transfer.follow`).  Property updates cannot report to the user, so a failure
leaves the Actions as they were and is stored in ``scene.motion_tensor.live_note`` for the
Synthesis panel (and printed for the console).
"""

from __future__ import annotations

from ..names import LIVE_PROPERTY
from ..packed_model import has_model, working_model
from ..retarget.transfer import follow
from .model_state import update_statistics
from .synthesis import LIVE_ACTION_NAME, keyed_synthesis, live_action


def _failed(scene, what: str, error: Exception) -> None:
    scene.motion_tensor.live_note = f"{what}: {error}"
    print(f"MotionTensor: {what}: {error}")


def settings_changed(scene) -> None:
    """Update callback of the weights, ranks, Live and Blend Timing: rewrite the live target's Action,
    then the rig that follows it."""
    settings = scene.motion_tensor
    if not settings.live or settings.target is None or not has_model(scene):
        if settings.live_note:
            settings.live_note = ""  # nothing live to fail
        return
    target = settings.target
    action = live_action(target)
    try:
        synthesis = keyed_synthesis(scene, target, action=action, name=LIVE_ACTION_NAME)
    except (ValueError, LookupError) as error:
        _failed(scene, "live synthesis failed", error)
        return
    synthesis.action[LIVE_PROPERTY] = target.name
    try:
        follow(scene, synthesis)
    except (ValueError, LookupError) as error:
        _failed(scene, f"live retarget onto {settings.retarget.target.name} failed", error)
        return
    settings.live_note = ""


def ranks_changed(scene) -> None:
    """Update callback of the Model panel's ranks: statistics at the new ranks, then the live target."""
    if not has_model(scene):
        return
    for item in scene.motion_tensor.mode_ranks:
        if item.rank > item.maximum:  # IntProperty limits are static: clamp to the mode's size here
            item["rank"] = item.maximum
    try:
        update_statistics(scene, working_model(scene))
    except (ValueError, LookupError) as error:
        _failed(scene, "cannot truncate the model", error)
        return
    settings_changed(scene)
