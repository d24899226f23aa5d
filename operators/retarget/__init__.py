"""Retargeting onto the user's own armature, one module per job: :mod:`.targets` (the source and
target armatures, the target's skeleton and units), :mod:`.bone_maps` (the map the panel keeps),
:mod:`.transfer` (contacts, the core's retarget and foot fix, the live rewrite), :mod:`.keying`
(keys on a plain rig or a generated Rigify rig's controls, NLA), :mod:`.rigify` (a generated rig's
body and the controls it is keyed on, FK or IK), :mod:`.rigify_solve` (those keys in closed form, the
rig's relation of controls to bones found once) and :mod:`.rigify_names` (Rigify's naming).  The Retarget panel's operators are
:mod:`..retargeting`, their work :mod:`..work.retarget`.
"""
