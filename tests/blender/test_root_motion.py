"""Root motion on Retarget and Synthesize (issue 26 §3): a CMU walk onto Rigify's metarig kept, in
place and on the object, measured on the evaluated pose bones in the world."""

import bpy
import numpy as np
import pytest
from test_retarget import add_metarig

HIPS = ("thigh.L", "thigh.R")


@pytest.fixture
def walk_and_rig(clean_scene, mocap_dir):
    assert bpy.ops.motion_tensor.import_clips(directory=str(mocap_dir / "cmu_asfamc" / "02"),
                                              files=[{"name": "02_01.amc"}]) == {'FINISHED'}
    return clean_scene.motion_tensor.clips[0].armature, add_metarig()


def world_hips(obj, bones=HIPS):
    """``(hips (F, 3), object location (F, 3))`` in the world over the Action's frames, as Blender
    evaluates them: the midpoint of the thighs' heads, and the object's own place."""
    first, last = (int(round(x)) for x in obj.animation_data.action.frame_range)
    hips, places = [], []
    for frame in range(first, last + 1):
        bpy.context.scene.frame_set(frame)
        world = obj.matrix_world
        hips.append(np.mean([np.array(world @ obj.pose.bones[b].head) for b in bones], axis=0))
        places.append(np.array(world.translation))
    return np.array(hips), np.array(places)


def _retarget(walk, rig, mode):
    assert bpy.ops.motion_tensor.retarget(source=walk.name, target=rig.name, root_motion=mode) == {'FINISHED'}
    return world_hips(rig)


def test_in_place_and_on_the_object_against_kept_travel(walk_and_rig):
    walk, rig = walk_and_rig
    kept, kept_places = _retarget(walk, rig, 'KEEP')
    travel = np.linalg.norm(kept[-1, :2] - kept[0, :2])
    assert np.ptp(kept_places, axis=0).max() == 0.0        # KEEP: the object stays put
    in_place, _ = _retarget(walk, rig, 'IN_PLACE')
    drift = np.linalg.norm(in_place[:, :2] - in_place[:, :2].mean(axis=0), axis=1).max()
    assert np.allclose(in_place[:, 2], kept[:, 2], atol=1e-4)   # the height is kept
    on_object, places = _retarget(walk, rig, 'OBJECT')
    moved = np.linalg.norm(places[-1, :2] - places[0, :2])
    off = np.linalg.norm(on_object - kept, axis=1).max()
    print(f"KEEP: hips travel {travel:.3f} m; IN_PLACE: hips within {100 * drift:.2f} cm of their mean; "
          f"OBJECT: object travels {moved:.3f} m ({100 * moved / travel:.1f} %), hips off KEEP's path by "
          f"at most {1000 * off:.3f} mm")
    assert travel > 1.0                                      # a walk: the measure means something
    assert drift <= 0.05
    assert moved >= 0.8 * travel
    assert off <= 0.1 * travel
    # back to KEEP: the object returns to where it stood
    _, back = _retarget(walk, rig, 'KEEP')
    assert np.allclose(back, kept_places[:1], atol=1e-6)


def _curves(action):
    return action.layers[0].strips[0].channelbags[0].fcurves if bpy.app.version >= (4, 4, 0) else action.fcurves


def _synthesize(mode):
    assert bpy.ops.motion_tensor.synthesize(action_name="walked", root_motion=mode) == {'FINISHED'}
    target = bpy.context.scene.motion_tensor.target
    return world_hips(target, ("lfemur", "rfemur")), target


def test_synthesize_on_the_object_keeps_the_world_path_and_its_estimated_error(scene, names):
    (kept, kept_places), target = _synthesize('KEEP')
    travel = np.linalg.norm(kept[-1, :2] - kept[0, :2])
    (on_object, places), _ = _synthesize('OBJECT')
    moved = np.linalg.norm(places[-1, :2] - places[0, :2])
    off = np.linalg.norm(on_object - kept, axis=1).max()
    print(f"synthesis: hips travel {100 * travel:.1f} cm, object {100 * moved:.1f} cm, hips off by "
          f"{1000 * off:.4f} mm")
    assert off <= 0.1 * travel and moved >= 0.8 * travel
    action = target.animation_data.action
    assert action.name == "walked" and f'["{names.CONFIDENCE_PROPERTY}"]' in {
        fc.data_path for fc in _curves(action)}
    (in_place, _), _ = _synthesize('IN_PLACE')
    assert np.allclose(_synthesize('KEEP')[0][1], kept_places[:1], atol=1e-6)  # the object went back
    assert np.allclose(in_place[:, 2], kept[:, 2], atol=1e-4)
