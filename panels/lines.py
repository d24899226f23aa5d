"""The lines the panels show, read from the scene state: a clip's timing, the synthesis' quality against
its clips', the rating session's progress.  Only reading, as the panels only draw."""

from __future__ import annotations

import math
import os

import bpy

from ..operators.names import FPS_PROPERTY

#: A blend is rougher than its clips when it turns a joint faster than this times the fastest clip
#: (issue 21's bound for blends) ...
POP_MARGIN = 1.2
#: ... its 99th-percentile pop is above the roughest clip's, or its jerk above this times the
#: roughest clip's (the bound for smooth warping).
JERK_MARGIN = 2.0


def clip_timing(clip, scene) -> str:
    """One line for the Clips panel: the capture's rate and length, and how its keys play in ``scene``:
    frame for frame (the scene at the clip's rate), at its own rate on the scene's timeline (keys between
    the scene's frames), resampled to another rate (Add Actions, older files), or, when the scene's rate
    changed since the keys were made, how much faster or slower than captured the clip plays."""
    from ..motion_tensor.rates import same_rate  # the core's one rate rule, read when a clip is shown
    captured = f"Captured at {clip.fps:.4g} fps, {clip.frames} frames"
    action = clip.action
    keyed = float(action.get(FPS_PROPERTY, 0.0)) if action is not None else 0.0
    if not keyed:
        return captured
    if not same_rate(keyed, clip.fps):
        return captured + f", keyed at {keyed:.4g} fps"
    # every captured frame is keyed, from the Action's first frame to its last
    start, end = action.frame_range
    spacing = (end - start) / (clip.frames - 1) if clip.frames > 1 else 1.0
    rate = scene.render.fps / scene.render.fps_base
    keys_played = rate / spacing  # captured frames a second at the scene's rate
    whole = same_rate(spacing, 1.0)
    if same_rate(keys_played, keyed):
        if whole:
            return captured + ", keyed frame for frame"
        return captured + f", keyed at its {keyed:.4g} fps on the scene's {rate:.4g} fps timeline"
    how = "frame for frame" if whole else f"at its {keyed:.4g} fps"
    return captured + f", keyed {how}: plays {keys_played / keyed:.3g}x its speed at the scene's {rate:.4g} fps"


def clip_origin(clip) -> str:
    """One line for the Clips panel: where the clip came from, a file or an armature's Action."""
    if clip.source_action:
        return f"From Action {clip.source_action!r} of {clip.source_armature!r}"
    return f"From {os.path.basename(clip.source_path)}" if clip.source_path else "From no file"


def scene_length(scene, metres: float, per: str = "") -> str:
    """A length (``per=""``), speed (``"/s"``) or jerk (``"/s³"``) of the core's metres as the scene
    shows lengths: cm and m/s in a metric scene at scale 1, else in Blender's display of the scene's
    unit system (Blender units where it has none); "n/a" for NaN."""
    if math.isnan(metres):
        return "n/a"
    units = scene.unit_settings
    if units.system == 'METRIC' and units.scale_length == 1.0:
        return f"{100 * metres:.1f} cm" if not per else f"{metres:.{2 if per == '/s' else 0}f} m{per}"
    if units.system == 'NONE':
        return f"{metres:.3g} BU{per}"
    return bpy.utils.units.to_string(units.system, 'LENGTH', metres * units.scale_length,
                                     precision=3).strip() + per


def quality_line(scene) -> str:
    """The target's quality in one line: "Max pop 4.9°/frame, toe speed near floor 0.23 m/s,
    lowest toe -0.2 cm" ('' before the first synthesis)."""
    settings = scene.motion_tensor
    if not settings.quality_frames:
        return ""
    pop = "n/a" if math.isnan(settings.quality_max_pop) else f"{settings.quality_max_pop:.1f}°/frame"
    return (f"Max pop {pop}, toe speed near floor {scene_length(scene, settings.quality_toe_speed, '/s')}, "
            f"lowest toe {scene_length(scene, settings.quality_lowest_toe)}")


def rougher_than_clips(scene) -> list[str]:
    """How the target is rougher than the model's roughest clip, in words (empty: it is not): a joint
    turning more than :data:`POP_MARGIN` times faster than in any clip, a 99th-percentile pop above
    every clip's, or a jerk above :data:`JERK_MARGIN` times every clip's."""
    settings = scene.motion_tensor
    if not settings.quality_frames:
        return []
    rougher = []
    if settings.quality_max_pop > POP_MARGIN * settings.clips_max_pop:
        rougher.append(f"max pop {settings.quality_max_pop:.1f}°/frame (clips ≤ {settings.clips_max_pop:.1f})")
    if settings.quality_p99_pop > settings.clips_p99_pop:
        rougher.append(f"p99 pop {settings.quality_p99_pop:.1f}°/frame (clips ≤ {settings.clips_p99_pop:.1f})")
    if settings.quality_jerk > JERK_MARGIN * settings.clips_jerk:
        rougher.append(f"jerk {scene_length(scene, settings.quality_jerk, '/s³')} "
                       f"(clips ≤ {scene_length(scene, settings.clips_jerk, '/s³')})")
    return rougher


def session_status(scene) -> tuple[str, int, str] | None:
    """The Compare panel's ("7 / 24", pairs rated, the shown pair's rating or ""); None: no session."""
    if not scene.motion_tensor.rating_session:
        return None
    from ..operators.work.rating import scene_session  # the session is the core's: read when there is one
    session = scene_session(scene)
    index = min(scene.motion_tensor.rating_index, len(session.entries) - 1)
    return session.progress(index), session.n_rated, session.entries[index].rating or ""
