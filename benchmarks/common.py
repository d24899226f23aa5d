"""What the benchmark scripts share: this checkout's core on the import path, where the clips
are, the median of timed runs, and the demo script the Blender benchmarks build their scenes with.

Not a benchmark itself (running it measures nothing).  A script imports it before the core
(``from common import data_dir``; a script that times on one BLAS thread sets
``OPENBLAS_NUM_THREADS`` first, as importing it loads numpy).
"""

from __future__ import annotations

import importlib.util
import os
import statistics
import sys
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO_ROOT))

from motion_tensor.stopwatch import run_times  # noqa: E402  (this checkout's, put on the path above)


def data_dir() -> Path:
    """The shared clips: ``MOTION_TENSOR_DATA``, default ``../shared/mocap`` beside the repository."""
    return Path(os.environ.get("MOTION_TENSOR_DATA", REPO_ROOT.parent / "shared" / "mocap"))


def median_seconds(function, repeats: int) -> tuple[float, float, float]:
    """Median wall-clock, median process CPU and fastest wall-clock seconds of ``function()``,
    after a warm-up call (segment maps, imports).

    On a shared machine the wall clock includes waiting for a core; the CPU time
    and the fastest run are closer to what the call costs when it has one."""
    wall, cpu = run_times(function, repeats)
    return statistics.median(wall), statistics.median(cpu), min(wall)


def load_demo_module():
    """``scripts/demo.py`` as a module: its steps (the working tree as the extension, the clips
    imported) set up the Blender benchmarks' scenes."""
    spec = importlib.util.spec_from_file_location("motion_tensor_demo_script", REPO_ROOT / "scripts" / "demo.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
