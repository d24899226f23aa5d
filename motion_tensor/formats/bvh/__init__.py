"""BVH (Biovision Hierarchy) motion files: reading and writing.

A BVH file holds a joint tree (``HIERARCHY``: per joint an ``OFFSET`` from
its parent and the ``CHANNELS`` animated on it, leaf tips as ``End Site``)
and one line of channel values per frame (``MOTION``).  The rotation order
of a joint is the order of its rotation channels, read as moving axes:
``Zrotation Xrotation Yrotation`` means ``R = Rz Rx Ry`` (scipy sequence
``"ZXY"``), and it may differ between joints of one file.  Position channels
give the joint's local position, replacing its ``OFFSET``; the root's become
the motion's root translation.  Units are not declared in the format: they
are inferred from the rest height of the skeleton unless ``scale`` is given.

:func:`read_bvh` returns a :class:`~motion_tensor.skeleton.Motion` in metres
with w-first local quaternions; :func:`save_bvh` writes one back, so that this
reader and Blender's ``io_anim_bvh`` importer reproduce its world joint
positions.

Examples
--------
>>> import os, tempfile
>>> import numpy as np
>>> from motion_tensor import Motion, Skeleton
>>> skeleton = Skeleton(names=["hips", "spine", "head"], parents=[-1, 0, 1],
...                     offsets=[[0, 0.9, 0], [0, 0.5, 0], [0, 0.3, 0]],
...                     end_sites={2: [0, 0.2, 0]})
>>> motion = Motion(skeleton, fps=30, root_translation=[[0, 0.9, 0]] * 2,
...                 rotations=np.tile([1.0, 0, 0, 0], (2, 3, 1)))
>>> path = os.path.join(tempfile.mkdtemp(), "stand.bvh")
>>> save_bvh(motion, path)
>>> again = read_bvh(path)
>>> again.skeleton.names, again.metadata["units"]
(('hips', 'spine', 'head'), 'm')
>>> bool(np.allclose(again.positions(), motion.positions(), atol=1e-9))
True
"""

from ..units import UNIT_SCALES
from .read import read_bvh
from .write import save_bvh

__all__ = ["read_bvh", "save_bvh", "UNIT_SCALES"]
