"""Fuzzing the loaders in CI: mutated real files load (their complete frames, with a warning
when damaged at the end) or raise a MotionTensorError; a MocapFormatError names the file and
the line.

The harness (mutations, base files, outcome counts) lives in
``benchmarks/fuzz.py``, which runs 10,000 variants; CI runs 2,100.
"""

from __future__ import annotations

import importlib.util
import sys

from conftest import REPO_ROOT

N_VARIANTS = 2_100


def _harness():
    spec = importlib.util.spec_from_file_location("motion_tensor_fuzz",
                                                  REPO_ROOT / "benchmarks" / "fuzz.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def test_nothing_but_motion_tensor_errors_escape_load(mocap_dir, tmp_path):
    fuzz = _harness()
    bases = fuzz.base_files(mocap_dir)
    assert {base.kind for base in bases} == {"ASF", "AMC", "BVH"}
    counts, crashes = fuzz.fuzz(bases, N_VARIANTS, seed=2, workdir=tmp_path)
    assert crashes == [], crashes[0]
    assert sum(counts.values()) == N_VARIANTS
    assert {outcome for _, _, outcome in counts} <= set(fuzz.OUTCOMES)
    # Every format meets every mutation, and every mutation breaks some files.
    kinds_and_mutations = {(kind, mutation) for kind, mutation, _ in counts}
    assert len(kinds_and_mutations) == 3 * len(fuzz.MUTATIONS)
    unlocated = {key: n for key, n in counts.items() if key[2] == "refused without a line"}
    assert unlocated == {}
    broken = {mutation for _, mutation, outcome in counts if outcome == "refused"}
    assert broken == set(fuzz.MUTATIONS)
    # Truncated clips give their complete frames (with a warning) rather than nothing.
    lenient = {kind for kind, mutation, outcome in counts
               if mutation == "truncate" and outcome == "loaded with a warning"}
    assert lenient >= {"BVH"}
