"""The retargeted motion keyed on the target: a plain rig on its mapped bones, a generated Rigify rig
on its controls, FK or IK (:mod:`.rigify`, solved in closed form by :mod:`.rigify_solve`); pushed to
the NLA on request.  Only mapped bones (and the root)
are keyed, so the rig's other bones (face, twist, props) keep whatever the user gave them."""

from __future__ import annotations

import re

from ..bridge.armature import from_rest_pose
from ..bridge.keys import action_channels
from ..bridge.rig_actions import write_rig_action
from . import rigify, rigify_solve

#: Blender keeps a name to 63 bytes (its 64-byte buffers end in a terminator) and cuts what is longer.
NAME_BYTES = 63


def key_retarget(view_layer, target, result, pairs: dict, name: str, action=None, rigify_ik: bool = False):
    """Key the retargeted ``result`` (mapped joints and the root) on ``target``: ``(Action, what took the
    keys)`` (:func:`keyed_summary` says it in a line).  A generated Rigify rig's legs and arms are keyed
    in IK with ``rigify_ik``; ``view_layer`` evaluates it once to find how its controls set its bones."""
    keyed = set(pairs.values()) | {result.skeleton.names[0]}  # the mapped joints and the root take keys
    joints = {n: n for n in result.skeleton.names if n in keyed}
    if rigify.is_generated_rig(target):  # rig_id and ORG names, not the rest pose: asked directly
        skeleton = result.skeleton
        plan = from_rest_pose(target, rigify.plan, skeleton, tuple(joints), rigify_ik)
        relation = rigify_solve.relation(view_layer, target, plan, skeleton.rest_positions())
        keys = rigify_solve.solve(relation, result)
        return rigify.key_controls(target, keys, result.fps, action, name), keys
    return write_rig_action(target, result, joints, action=action, name=name), joints


def keyed_summary(keyed) -> str:
    """One line saying which bones took the keys :func:`key_retarget` wrote (``keyed``, what it returned)
    and why."""
    if isinstance(keyed, rigify_solve.Keys):
        return rigify.summary(keyed)
    return f"keys on its {len(keyed)} mapped bones"


def shortened_name(text: str, limit: int = NAME_BYTES) -> str:
    """``text`` within ``limit`` bytes of UTF-8: whole if it fits, else cut after a word with "…"
    (spaces, underscores, hyphens and dots end words), not mid-word as Blender would."""
    if len(text.encode()) <= limit:
        return text
    room = text.encode()[:limit - len("…".encode())].decode(errors="ignore")
    # where a word ends: before a separator, up to the one just past the room
    ends = [match.start() for match in re.finditer(r"[\s_.-]", text[:len(room) + 1]) if match.start() > 0]
    cut = room[:ends[-1]] if ends and ends[-1] >= len(room) // 2 else room  # a long word: cut inside it
    return cut.rstrip(" _.-") + "…"


def _add_strip(animation, action, slot, name: str):
    """A new top NLA track named ``name`` playing ``action`` through ``slot`` (4.4+; None: legacy)."""
    track = animation.nla_tracks.new()
    track.name = shortened_name(name)
    strip = track.strips.new(track.name, int(action.frame_range[0]), action)
    if slot is not None:
        strip.action_slot = slot
    return track


def push_to_nla(target, action, name: str, previous, previous_slot) -> str:
    """Make ``action`` the strip that plays on ``target``: the user's ``previous`` Action (with the slot
    it played through) goes into a track of its own below it, and no active Action overrides the
    strips.  Returns a clause for the report."""
    animation = target.animation_data
    below = ""
    if previous is not None and previous != action:
        kept = _add_strip(animation, previous, previous_slot, previous.name)
        below = f", above {previous.name!r} in track {kept.name!r}"
    track = _add_strip(animation, action, action_channels(action)[1], name)
    animation.action = None
    return f"; pushed to NLA track {track.name!r}{below}"
