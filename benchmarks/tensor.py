"""Speed of the tensor model: HOSVD alone, next to other numpy work, against tensorly; synthesis.

Targets:

- issue 12: HOSVD of the 95 x 119 x 4 x 3 x 2 tensor (b) right after a numpy
  300 x 300 matmul at most 1.3x as slow as (a) alone, and (c) interleaved
  call by call with tensorly's ``tucker(init="svd", n_iter_max=0)`` (the same
  truncation-free N-mode SVD) at least 8x faster than it;
- issue 5: HOSVD alone in at most 10 ms; reconstructing one motion
  (``MotionModel.reconstruct``, a Motion out) in at most 0.5 ms; synthesising
  one motion (two modes blended, the third at its mean) in at most 1 ms.

The tensor is the synthetic clip set (``motion_tensor.synthetic``): 95 frames,
119 quaternion DOFs, 4 actors x 3 styles x 2 takes.  BLAS runs with the
libraries' own thread count unless ``--threads`` sets one (before numpy
loads): the point of (b) and (c) is how the model behaves in a process where
other numpy code, with its own BLAS threads, runs before and between its
calls.  Medians of wall-clock time are printed (and of CPU time, which is
what a call costs when it has its cores).

Usage::

    python benchmarks/tensor.py [--repeats 60] [--threads N]
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeats", type=int, default=60)
    parser.add_argument("--threads", type=int, default=None,
                        help="BLAS threads for every library (default: the libraries' own)")
    args = parser.parse_args()
    if args.threads is not None:
        for variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
            os.environ[variable] = str(args.threads)

    import numpy as np
    sys.path.insert(0, str(REPO_ROOT))
    from motion_tensor import MotionModel, build_tensor, hosvd, synthetic_motions
    from motion_tensor.stopwatch import interleaved_times, median_times, run_times
    from motion_tensor.tensor.decomposition import multi_mode_dot
    try:
        import tensorly
        from tensorly.decomposition import tucker
    except ImportError:
        print("tensorly is missing: pip install -r benchmarks/requirements.txt")
        return 2

    tensor = build_tensor(synthetic_motions(n_actors=4, n_styles=3, n_repetitions=2, n_frames=95),
                          align=None)
    data = tensor.data
    assert data.shape == (95, 119, 4, 3, 2), data.shape
    full_rank = list(data.shape)
    square = np.random.default_rng(0).standard_normal((300, 300))

    def ours():
        hosvd(data)

    def peer():
        tucker(data, rank=full_rank, init="svd", n_iter_max=0)

    def numpy_matmul():
        square @ square

    alone_wall, alone_cpu = run_times(ours, args.repeats)
    _, after_matmul = interleaved_times([numpy_matmul, ours], args.repeats)
    ours_interleaved, peer_interleaved = interleaved_times([ours, peer], args.repeats)
    alone = statistics.median(alone_wall)
    after = statistics.median(after_matmul)
    ours_with_peer = statistics.median(ours_interleaved)
    peer_with_ours = statistics.median(peer_interleaved)

    core, factors = hosvd(data)
    peer_core, peer_factors = tucker(data, rank=full_rank, init="svd", n_iter_max=0)
    ours_error = np.max(np.abs(multi_mode_dot(core, factors) - data))
    peer_error = np.max(np.abs(tensorly.tucker_to_tensor((peer_core, peer_factors)) - data))

    model = MotionModel(tensor).truncate({"frame": 40, "dof": 60})
    cell = {"actor": "A2", "style": "grab", "repetition": 1}
    weights = {"style": {"grab": 0.5, "deposit": 0.5}, "actor": {"A1": 0.3, "A4": 0.7}}
    rec_wall, rec_cpu = median_times(lambda: model.reconstruct(cell), args.repeats * 10)
    syn_wall, syn_cpu = median_times(lambda: model.synthesize(weights), args.repeats * 10)
    full_model = MotionModel(tensor)
    full_rec_wall, full_rec_cpu = median_times(lambda: full_model.reconstruct(cell), args.repeats * 10)
    full_syn_wall, full_syn_cpu = median_times(lambda: full_model.synthesize(weights),
                                                 args.repeats * 10)

    ms = 1e3
    threads = "libraries' default" if args.threads is None else str(args.threads)
    print(f"tensor {data.shape} float64, BLAS threads {threads}, numpy {np.__version__}, "
          f"tensorly {tensorly.__version__}, {args.repeats} repeats")
    print(f"{'kernel':56s} {'wall ms':>9s} {'cpu ms':>9s}")
    rows = [
        ("(a) HOSVD (ours), alone", alone, statistics.median(alone_cpu)),
        ("(b) HOSVD (ours), right after a numpy 300x300 matmul", after, float("nan")),
        ("(c) HOSVD (ours), interleaved with tensorly", ours_with_peer, float("nan")),
        ('(c) tensorly tucker(init="svd", n_iter_max=0), interleaved', peer_with_ours, float("nan")),
        ("reconstruct one motion (ranks frame 40, dof 60)", rec_wall, rec_cpu),
        ("synthesize one motion (ranks frame 40, dof 60)", syn_wall, syn_cpu),
        ("reconstruct one motion (full rank)", full_rec_wall, full_rec_cpu),
        ("synthesize one motion (full rank)", full_syn_wall, full_syn_cpu),
    ]
    for name, wall, cpu in rows:
        print(f"{name:56s} {wall * ms:9.3f} {cpu * ms:9.3f}")
    print(f"max reconstruction error at full rank: ours {ours_error:.1e}, tensorly {peer_error:.1e}")
    checks = [
        (f"(b) after a numpy matmul <= 1.3x alone ({after / alone:.2f}x: {after * ms:.2f} vs "
         f"{alone * ms:.2f} ms)", after <= 1.3 * alone),
        (f"(c) >= 8x faster than tensorly, interleaved ({peer_with_ours / ours_with_peer:.1f}x: "
         f"{ours_with_peer * ms:.2f} vs {peer_with_ours * ms:.2f} ms)", peer_with_ours >= 8 * ours_with_peer),
        (f"(a) HOSVD alone <= 10 ms (median wall {alone * ms:.2f} ms)", alone <= 0.010),
        (f"reconstruct <= 0.5 ms (median wall {full_rec_wall * ms:.3f} ms at full rank)",
         max(rec_wall, full_rec_wall) <= 0.0005),
        (f"synthesize <= 1 ms (median wall {full_syn_wall * ms:.3f} ms at full rank)",
         max(syn_wall, full_syn_wall) <= 0.001),
    ]
    for text, ok in checks:
        print(f"{'PASS' if ok else 'MISS'}  {text}")
    return 0 if all(ok for _, ok in checks) else 1


if __name__ == "__main__":
    sys.exit(main())
