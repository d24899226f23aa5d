"""Add Actions: any armature's Actions as clips (its active one, a list, or every one made for it).

Each Action becomes a Motion of the armature's rest pose in the world (:mod:`..bridge.action_clips`)
and is keyed like an imported clip, every frame at its time on the scene's timeline
(:func:`..bridge.timing.clip_key_frames`), on the MotionTensor armature of that
skeleton (made once, shared by the armature's clips), so Build, Compare, Analyse and Retarget read
it as any clip, mixed with clips from files.  The clip remembers the armature and Action it came
from (the Clips panel says so); adding an Action again refreshes its clip, labels kept.  Labels
come from the Action's name when it follows the HDM05/CMU patterns (Blender's BVH importer names
the Action after the file, its FBX importer ``<object>|<action>``), else the name is the style and
the actor and repetition are left to the user (the Labels button).
"""

from __future__ import annotations

import time

from ...motion_tensor.formats.naming import action_labels
from ..bridge.action_clips import action_motion, armature_actions, rotated_bones, world_skeleton
from ..bridge.armature import create_armature, find_armature, is_motion_tensor_armature
from ..bridge.clip_actions import write_action
from ..bridge.timing import clip_key_frames
from ..names import NATURAL_MODES
from ..retarget.keying import shortened_name
from ..retarget.targets import armature
from ..scene_change import scene_rate


def add_actions(operator, context) -> None:
    """Add Actions: the operator's Actions of its armature (default the active object) as clips."""
    scene = context.scene
    started = time.perf_counter()
    active = context.view_layer.objects.active
    source = armature(operator.armature or (active.name if active is not None else ""), "source")
    if is_motion_tensor_armature(source):
        raise ValueError(f"{source.name!r} is an armature MotionTensor made: its Actions are clips already "
                         "(Import adds files; add the Actions of your own armature)")
    actions = armature_actions(source, operator.actions)
    # Bones none of the Actions keys a rotation of get no rotation channels, as a file's static joints.
    skeleton = world_skeleton(source, scene, rotated_bones(source, actions))
    motions = [action_motion(source, action, scene, skeleton) for action in actions]
    clips = scene.motion_tensor.clips
    listed = {(c.source_armature, c.source_action): c for c in clips if c.source_action}
    new = [a.name for a in actions if (source.name, a.name) not in listed]
    labels = dict(zip(new, action_labels(new, known=[c.name for c in clips])))
    holder = find_armature(skeleton, scene.objects)
    made = holder is None
    if made:
        holder = create_armature(context, skeleton, shortened_name(f"{source.name} clips"))
    refreshed, own_rates = 0, set()
    for action, motion in zip(actions, motions):
        clip = listed.get((source.name, action.name))
        if clip is None:
            clip = clips.add()
            clip.name = action.name
            for mode in NATURAL_MODES:
                setattr(clip, mode, str(labels[action.name].get(mode, "")))
        else:
            refreshed += 1
        frames = clip_key_frames(motion, scene)
        if frames is not None:
            own_rates.add(f"{motion.fps:.4g}")
        clip.action = write_action(holder, motion, action=clip.action, name=shortened_name(f"{action.name} clip"),
                                   frames=frames)
        clip.armature = holder
        clip.source_armature, clip.source_action = source.name, action.name
        clip.source_path = ""
        clip.fps, clip.frames = motion.fps, motion.n_frames
    scene.motion_tensor.active_clip_index = len(clips) - 1
    unlabelled = [n for n in new if not all(labels[n].get(m) for m in NATURAL_MODES)]
    operator.report({'INFO'}, f"Added {len(actions) - refreshed} Action(s) of {source.name} as clips on "
                              f"{'new armature ' if made else ''}{holder.name!r} in "
                              f"{time.perf_counter() - started:.2f} s"
                              + (f", refreshed {refreshed} already listed" if refreshed else "")
                              + (f", keyed at their own {'/'.join(sorted(own_rates))} fps on the scene's "
                                 f"{scene_rate(scene):.4g} fps timeline" if own_rates else ""))
    if unlabelled:
        operator.report({'WARNING'}, f"{len(unlabelled)} clip(s) have only a style label (their Action's "
                                     f"name): {', '.join(unlabelled)}; set their actor and repetition with "
                                     "Labels before Build")
