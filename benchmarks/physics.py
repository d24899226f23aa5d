"""Speed of the physics features on a 3000-frame, 31-joint clip.

Target (issue 3): all features of such a clip in at most 30 ms (median).
"All features" is every feature ``motion_features`` offers, in one call — COM
acceleration and velocity, the angular momenta of all 14 segments and of the
whole body — which is what the warping step asks for.  ``flight_phases`` (a
detection, with its own forward kinematics pass) is timed beside it.  Measured
in the same run, for scale:

- the floor: ``Motion.positions()`` (forward kinematics) alone;
- a per-frame peer: segment COMs point by point in a Python loop over frames,
  derivatives by ``numpy.gradient`` — the straightforward way to write it;
- the body-point tracks (segment COMs and rotation points from the joint
  positions) through the sparse weight matrix the features use, and through
  the same weights as a dense matrix.

The clip is an HDM05 jog (31 joints) from ``MOTION_TENSOR_DATA`` repeated to
3000 frames, or, without the data, a synthetic 31-joint walk-like motion.
Timed on one BLAS thread (``OPENBLAS_NUM_THREADS=1`` unless set).

Usage::

    python benchmarks/physics.py [--repeats 7]
"""

from __future__ import annotations

import argparse
import os
import sys

# One BLAS thread before numpy loads: the machine's cores are shared, and a second
# thread would show as wall time saved at twice the CPU time.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from common import REPO_ROOT, data_dir, median_seconds  # noqa: E402  (this checkout's core on the path)
from scipy.sparse import csr_array  # noqa: E402

import motion_tensor as mt  # noqa: E402
from motion_tensor.physics import FEATURE_PRESETS  # noqa: E402

TARGET_MS = 30.0
N_FRAMES = 3000
ALL_FEATURES = ["com_vel", "L:body"] + list(FEATURE_PRESETS["full"])
PEER = "peer: per-frame loop + np.gradient (COM acc, momenta)"


def benchmark_clip() -> mt.Motion:
    clip = data_dir() / "hdm05/cut_amc/jogLeftCircle4StepsRstart/HDM_bd_jogLeftCircle4StepsRstart_001_120.amc"
    if clip.is_file():
        motion = mt.load(clip)
    else:
        sys.path.insert(0, str(REPO_ROOT / "tests"))
        from test_physics import asf_skeleton  # the 31-joint HDM05-like test skeleton
        skel = asf_skeleton()
        t = np.arange(N_FRAMES) / 120.0
        angles = 0.4 * np.sin(2 * np.pi * 1.0 * t[:, None] + np.arange(skel.n_joints))
        half = angles[..., None] / 2
        rotations = np.concatenate([np.cos(half), np.sin(half), np.zeros_like(half),
                                    np.zeros_like(half)], axis=-1)
        root = np.c_[np.zeros_like(t), 0.96 + 0.02 * np.sin(4 * np.pi * t), 1.2 * t]
        motion = mt.Motion(skel, 120.0, root, rotations, name="synthetic")
    index = np.resize(np.arange(motion.n_frames), N_FRAMES)
    return motion.copy(root_translation=motion.root_translation[index],
                       rotations=motion.rotations[index])


def per_frame_peer(motion: mt.Motion, smap) -> np.ndarray:
    """COM acceleration and segment momenta with a loop over frames and np.gradient."""
    positions = motion.positions()
    sites = motion.end_site_positions()
    names = {n: j for j, n in enumerate(motion.skeleton.names)}

    def point(frame, body_point):
        total = np.zeros(3)
        for ref, weight in body_point.terms:
            if ref in names:
                total += weight * positions[frame, names[ref]]
            else:
                total += weight * sites[names[ref[:-4]]][frame]
        return total

    masses = smap.mass_fractions * 75.0
    coms = np.zeros((motion.n_frames, len(smap.segments), 3))
    proximal = np.zeros_like(coms)
    for f in range(motion.n_frames):
        for s, segment in enumerate(smap.segments):
            coms[f, s] = point(f, segment.com)
            proximal[f, s] = point(f, segment.proximal)
    dt = 1.0 / motion.fps
    body = np.einsum("s,fsc->fc", smap.mass_fractions, coms)
    acc = np.gradient(np.gradient(body, dt, axis=0), dt, axis=0)
    velocity = np.gradient(coms, dt, axis=0)
    momenta = masses[:, None] * np.cross(coms - proximal, velocity)
    return np.concatenate([acc, momenta.reshape(motion.n_frames, -1)], axis=1)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=7)
    args = parser.parse_args()
    motion = benchmark_clip()
    smap = mt.segment_map(motion)
    print(f"clip: {motion.name}, {motion.n_frames} frames x {motion.skeleton.n_joints} joints, "
          f"{motion.fps:g} fps; {len(smap.segments)} segments")

    def with_flights():
        mt.motion_features(motion, ALL_FEATURES)
        mt.flight_phases(motion)

    # the (3, points, frames) layout the features multiply, as motion_tensor.physics.features does
    positions = motion.positions(end_sites=smap.end_site_joints()).transpose(2, 1, 0)
    dense = smap.point_weights([s.com for s in smap.segments] + [s.proximal for s in smap.segments])
    sparse = csr_array(dense)
    rows = [
        ("all features: motion_features(every feature)",
         lambda: mt.motion_features(motion, ALL_FEATURES)),
        ("  all features + flight_phases", with_flights),
        ("  flight_phases", lambda: mt.flight_phases(motion)),
        ("  center_of_mass", lambda: mt.center_of_mass(motion)),
        ("  com_acceleration", lambda: mt.com_acceleration(motion)),
        ("  segment_angular_momenta", lambda: mt.segment_angular_momenta(motion)),
        ("  segment_map (uncached)", lambda: mt.segment_map(motion.skeleton)),
        ("  body point tracks, sparse weights (as used)",
         lambda: [sparse @ positions[c] for c in range(3)]),
        ("  body point tracks, dense weights", lambda: [dense @ positions[c] for c in range(3)]),
        ("floor: Motion.positions()", motion.positions),
    ]
    times = {label: median_seconds(fn, args.repeats) for label, fn in rows}
    times[PEER] = median_seconds(lambda: per_frame_peer(motion, smap), max(1, args.repeats // 3))
    print(f"{str(args.repeats) + ' runs':<56} {'wall':>9} {'cpu':>9} {'fastest':>9}")
    for label, (wall, cpu, fastest) in times.items():
        print(f"{label:<56} {1e3 * wall:6.2f} ms {1e3 * cpu:6.2f} ms {1e3 * fastest:6.2f} ms")
    total = times[rows[0][0]][0]
    # The machine is shared: the ratio to forward kinematics is the steadier number.
    print(f"speed-up over the per-frame peer: {times[PEER][0] / total:.0f}x; "
          f"all features / positions(): {total / times['floor: Motion.positions()'][0]:.1f}x")
    ok = 1e3 * total <= TARGET_MS
    print(f"target all features <= {TARGET_MS:g} ms: {'met' if ok else 'MISSED'} "
          f"({1e3 * total:.1f} ms)")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
