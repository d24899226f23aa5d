"""Fuzz the loaders with mutated variants of real ASF, AMC and BVH files.

Every variant is written to a temporary file and loaded with
:func:`motion_tensor.load`.  Acceptable outcomes: a motion with finite joint
positions (``loaded``), the same with a
:class:`~motion_tensor.MocapFormatWarning` (``loaded with a warning``: a
file cut off or with garbage after its last complete frame gives its
complete frames), or a :class:`~motion_tensor.MotionTensorError` (``refused``;
a :class:`~motion_tensor.MocapFormatError` must name the file and the line).
A crash is any other exception, or a load taking longer than ``--timeout``
seconds (a hang).  ASF variants that still read are also used as the
skeleton of a real AMC clip, which exercises the skeleton/motion mismatch
checks.

Mutations: truncation at a random byte, byte flips (any byte value, NUL
included), dropped and duplicated lines, mangled numbers (empty, ``nan``,
``1e999``, ``1.2.3``, 40-digit integers, letters, ...), dropped and inserted
tokens, and whitespace changes (tabs, CR, CRLF).

Usage::

    python benchmarks/fuzz.py [COUNT] [--seed 0] [--timeout 10]

(COUNT default 10 000) prints the counts per format, mutation and outcome,
then the totals: variants, refusals, lenient loads, crashes; it exits
non-zero when anything crashed.  ``tests/scenarios/test_fuzz.py`` runs the same
harness with fewer variants in CI.
"""

from __future__ import annotations

import argparse
import os
import random
import re
import signal
import sys
import tempfile
import time
import traceback
import warnings
from collections import Counter
from dataclasses import dataclass
from pathlib import Path

import numpy as np

REPO_ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO_ROOT))

import motion_tensor as mt  # noqa: E402  (the repository root is put on the path first)
from motion_tensor import MocapFormatError, MocapFormatWarning, MotionTensorError  # noqa: E402

_MANGLED_NUMBERS = [b"", b"nan", b"inf", b"-inf", b"1e999", b"1.2.3", b"--1", b"+", b"e5",
                    b"9" * 40, b"0x1F", b"1,5", b"1_0", b"abc", b"\xfc", b"-0", b"1e-999",
                    b"123456789012345678901234567890", b"-.", b"1e", b"\xa01", b"7" * 5000]
_NUMBER = re.compile(rb"[-+]?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?")


@dataclass
class Base:
    """A real file to mutate: its format, bytes, and the skeleton/clip it pairs with."""

    name: str
    kind: str  # "ASF", "AMC" or "BVH"
    data: bytes
    skeleton: object = None  # AMC: the skeleton to read it with
    clip: Path | None = None  # ASF: a real AMC clip of this skeleton


def _first_amc_frames(data: bytes, n_frames: int) -> bytes:
    """The header and first ``n_frames`` frames of an AMC file (cut at a frame boundary)."""
    cut = re.search(rb"(?m)^%d\r?$" % (n_frames + 1), data)
    return data[:cut.start()] if cut else data


def _first_bvh_frames(data: bytes, n_frames: int) -> bytes:
    """A BVH file shortened to ``n_frames`` frames (the ``Frames:`` count updated)."""
    head, motion = data.split(b"MOTION", 1)
    lines = motion.split(b"\n")
    index = next(i for i, line in enumerate(lines) if line.strip().lower().startswith(b"frame time"))
    count = min(n_frames, len(lines) - index - 1)
    frames_at = next(i for i, line in enumerate(lines) if line.strip().lower().startswith(b"frames"))
    lines[frames_at] = b"Frames: %d" % count
    return head + b"MOTION" + b"\n".join(lines[:index + 1 + count]) + b"\n"


def base_files(mocap_dir: Path, amc_frames: int = 40, bvh_frames: int = 40) -> list[Base]:
    """Real files of each format, AMC and BVH clips shortened so one load stays in milliseconds."""
    mocap_dir = Path(mocap_dir)
    hdm_asf = mocap_dir / "hdm05/cut_amc/asf/HDM_bd.asf"
    cmu_asf = mocap_dir / "cmu_asfamc/02/02.asf"
    hdm_clip = mocap_dir / "hdm05/cut_amc/squat1Reps/HDM_bd_squat1Reps_001_120.amc"
    cmu_clip = mocap_dir / "cmu_asfamc/02/02_03.amc"
    hdm_skeleton, cmu_skeleton = mt.read_asf(hdm_asf), mt.read_asf(cmu_asf)
    bases = [Base(hdm_asf.name, "ASF", hdm_asf.read_bytes(), clip=hdm_clip),
             Base(cmu_asf.name, "ASF", cmu_asf.read_bytes(), clip=cmu_clip)]
    for clip, skeleton in ((hdm_clip, hdm_skeleton), (cmu_clip, cmu_skeleton)):
        bases.append(Base(clip.name, "AMC", _first_amc_frames(clip.read_bytes(), amc_frames),
                          skeleton=skeleton))
    for relative in ("bvh_fixtures/bvhio/example.bvh", "bvh_fixtures/bvh-toolbox/walk01.bvh",
                     "bvh_fixtures/bvh-python/test_freebvh.bvh", "cmu_bvh_iclone/002_01.bvh",
                     "bvh_fixtures/pymo/AV_8Walk_Meredith_HVHA_Rep1.bvh"):
        path = mocap_dir / relative
        bases.append(Base(path.name, "BVH", _first_bvh_frames(path.read_bytes(), bvh_frames)))
    return bases


# --------------------------------------------------------------------------- mutations


def _truncate(data: bytes, rng: random.Random) -> bytes:
    return data[:rng.randrange(len(data))]


def _flip_bytes(data: bytes, rng: random.Random) -> bytes:
    out = bytearray(data)
    for _ in range(rng.randint(1, 8)):
        out[rng.randrange(len(out))] = rng.randrange(256)
    return bytes(out)


def _lines(data: bytes) -> list[bytes]:
    return data.split(b"\n")


def _drop_lines(data: bytes, rng: random.Random) -> bytes:
    lines = _lines(data)
    for _ in range(rng.randint(1, 3)):
        if len(lines) > 1:
            del lines[rng.randrange(len(lines))]
    return b"\n".join(lines)


def _duplicate_lines(data: bytes, rng: random.Random) -> bytes:
    lines = _lines(data)
    for _ in range(rng.randint(1, 3)):
        index = rng.randrange(len(lines))
        lines.insert(index, lines[index])
    return b"\n".join(lines)


def _mangle_numbers(data: bytes, rng: random.Random) -> bytes:
    for _ in range(rng.randint(1, 3)):
        match = _NUMBER.search(data, rng.randrange(len(data)))
        if match is None:
            match = _NUMBER.search(data)
        if match is None:
            break
        data = data[:match.start()] + rng.choice(_MANGLED_NUMBERS) + data[match.end():]
    return data


def _drop_or_insert_tokens(data: bytes, rng: random.Random) -> bytes:
    lines = _lines(data)
    for _ in range(rng.randint(1, 3)):
        index = rng.randrange(len(lines))
        tokens = lines[index].split()
        if tokens and rng.random() < 0.5:
            del tokens[rng.randrange(len(tokens))]
        else:
            tokens.insert(rng.randint(0, len(tokens)), rng.choice([b"0", b"1.5", b"x", b"{", b"}"]))
        lines[index] = b" ".join(tokens)
    return b"\n".join(lines)


def _whitespace(data: bytes, rng: random.Random) -> bytes:
    out = bytearray(data)
    for _ in range(rng.randint(1, 8)):
        spaces = [m.start() for m in re.finditer(rb"[ \n]", bytes(out[:20000]))] or [0]
        at = rng.choice(spaces)
        out[at:at + 1] = rng.choice([b"\t", b"\r", b"\r\n", b"  "])
    return bytes(out)


MUTATIONS = {
    "truncate": _truncate, "flip_bytes": _flip_bytes, "drop_lines": _drop_lines,
    "duplicate_lines": _duplicate_lines, "mangle_numbers": _mangle_numbers,
    "tokens": _drop_or_insert_tokens, "whitespace": _whitespace,
}


# --------------------------------------------------------------------------- harness


OUTCOMES = ("loaded", "loaded with a warning", "refused", "refused without a line")
"""Outcomes that are not crashes; a crash is ``"CRASH <exception type>"`` or ``"HANG"``."""


class _Hang(Exception):
    """Raised by the alarm when one load takes longer than the time limit."""


def load_variant(base: Base, path: Path) -> bool:
    """Load one mutated file as its format's user would; whether it warned.  Raises what the
    loader raises."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", MocapFormatWarning)
        if base.kind == "AMC":
            motion = mt.load(path, skeleton=base.skeleton)
        else:
            motion = mt.load(path)
        if not np.isfinite(motion.positions()).all():
            raise AssertionError(f"{base.name}: loaded with non-finite positions")
        if base.kind == "ASF":
            clip = mt.load(base.clip, skeleton=motion.skeleton)
            if not np.isfinite(clip.positions()).all():
                raise AssertionError(f"{base.clip.name} with a mutated skeleton: non-finite positions")
    lenient = [w for w in caught if issubclass(w.category, MocapFormatWarning)]
    if lenient and motion.metadata.get("warnings") is None and base.kind != "ASF":
        raise AssertionError(f"{base.name}: warned without metadata['warnings']")
    return bool(lenient)


def fuzz(bases: list[Base], n_variants: int, seed: int = 0, workdir: Path | None = None,
         timeout: float = 10.0):
    """Load ``n_variants`` mutated variants (round-robin over bases and mutations).

    Returns
    -------
    counts : Counter
        ``(format, mutation, outcome)`` → count, outcome one of
        :data:`OUTCOMES`, ``"CRASH <exception type>"`` or ``"HANG"`` (a load
        over ``timeout`` seconds; POSIX only).
    crashes : list of str
        One traceback per crash; with ``workdir`` given, the mutated file is
        kept there for reproduction.
    """
    rng = random.Random(seed)
    counts, crashes = Counter(), []
    names = list(MUTATIONS)
    alarm = hasattr(signal, "setitimer")
    if alarm:
        previous = signal.signal(signal.SIGALRM, _raise_hang)
    try:
        with tempfile.TemporaryDirectory() as scratch:
            folder = Path(workdir or scratch)
            folder.mkdir(parents=True, exist_ok=True)
            for index in range(n_variants):
                base = bases[index % len(bases)]
                mutation = names[(index // len(bases)) % len(names)]
                data = MUTATIONS[mutation](base.data, rng)
                path = folder / f"variant{index % 10}{Path(base.name).suffix}"
                path.write_bytes(data)
                try:
                    if alarm:
                        signal.setitimer(signal.ITIMER_REAL, timeout)
                    try:
                        outcome = "loaded with a warning" if load_variant(base, path) else "loaded"
                    finally:
                        if alarm:
                            signal.setitimer(signal.ITIMER_REAL, 0)
                except MotionTensorError as err:
                    # A file error must say where: the file and the line.
                    located = not isinstance(err, MocapFormatError) or (
                        err.path is not None and err.line is not None)
                    outcome = "refused" if located else "refused without a line"
                except Exception as err:  # the fuzzer's purpose: record whatever else escapes
                    outcome = "HANG" if isinstance(err, _Hang) else f"CRASH {type(err).__name__}"
                    where = ""
                    if workdir is not None:
                        kept = folder / f"crash{len(crashes)}_{base.name}"
                        kept.write_bytes(data)
                        where = f" (kept as {kept})"
                    crashes.append(f"{base.name} / {mutation}{where}:\n"
                                   + "".join(traceback.format_exception(err)))
                counts[(base.kind, mutation, outcome)] += 1
    finally:
        if alarm:
            signal.signal(signal.SIGALRM, previous)
    return counts, crashes


def _raise_hang(signum, frame):
    raise _Hang("the load took longer than the time limit")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("count", type=int, nargs="?", default=10_000,
                        help="number of mutated files (default 10000)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--timeout", type=float, default=10.0,
                        help="seconds one load may take before it counts as a hang")
    parser.add_argument("--data", default=os.environ.get("MOTION_TENSOR_DATA",
                                                         REPO_ROOT.parent / "shared" / "mocap"))
    parser.add_argument("--keep", default=None, help="folder to keep crashing variants in")
    args = parser.parse_args(argv)
    bases = base_files(Path(args.data))
    start = time.perf_counter()
    counts, crashes = fuzz(bases, args.count, args.seed, Path(args.keep) if args.keep else None,
                           args.timeout)
    elapsed = time.perf_counter() - start
    print(f"{args.count} variants of {len(bases)} real files in {elapsed:.1f} s "
          f"({1e3 * elapsed / args.count:.2f} ms each), seed {args.seed}")
    print(f"{'format':6s}  {'mutation':16s}  {'outcome':32s}  count")
    for (kind, mutation, outcome), count in sorted(counts.items()):
        print(f"{kind:6s}  {mutation:16s}  {outcome:32s}  {count:5d}")
    totals = Counter()
    for (_, _, outcome), count in counts.items():
        totals[outcome] += count
    n_crashes = sum(n for outcome, n in totals.items() if outcome not in OUTCOMES)
    print(f"variants {sum(totals.values())}: refused {totals['refused']} (without a line "
          f"{totals['refused without a line']}), loaded {totals['loaded']}, lenient loads "
          f"{totals['loaded with a warning']}, crashes {n_crashes}")
    for crash in crashes[:5]:
        print("\n" + crash)
    return 1 if crashes or totals["refused without a line"] else 0


if __name__ == "__main__":
    sys.exit(main())
