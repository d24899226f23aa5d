"""Dynamic time warping: cosine cost, exact DTW and iterative multiscale DTW.

The local cost between feature vectors is the cosine distance
``c(v, w) = 1 - <v, w> / (|v| |w|)``, defined as 0 when either vector is zero
(a frame without features matches anything for free).  A warping path uses the
steps (1, 0), (0, 1) and (1, 1) from (0, 0) to (n-1, m-1); its cost is the sum
of the local costs on it.

How the accumulated cost is computed without a per-cell Python loop
-------------------------------------------------------------------
Row ``i`` of the accumulated cost ``D`` obeys

    D[i, j] = min(e[j], D[i, j-1] + c[i, j]),  e[j] = c[i, j] + min(D[i-1, j-1], D[i-1, j]).

With the row's prefix sums ``P[j] = c[i, lo] + ... + c[i, j]`` this unrolls to
``D[i, j] = P[j] + min_{k <= j} (e[k] - P[k])``, a running minimum that
``numpy.minimum.accumulate`` computes in C.  So each row costs four ufunc
calls, rows are processed in order, and the cosine costs come from one BLAS
product per block of rows.  Every computation works on a *band*: per row a
contiguous column interval ``[lo_i, hi_i)`` (the whole row for exact DTW, a
Sakoe-Chiba band, a mask, or the neighbourhood of a projected coarse path),
stored row after row in one flat array, so memory grows with the band's area.

Narrow bands (the multiscale levels) are solved by anti-diagonals instead:
there a cell needs only the two diagonals before it, so one diagonal is three
elementwise ufunc calls with no running minimum.  The diagonals are cut into
segments that all advance together, each started from a guess of its inputs
and corrected in rounds until the hand-overs agree; accumulated costs are
min-plus linear in a segment's inputs, so the result is exact (see
:func:`_accumulate_diagonals`).  A step then covers every segment at once,
and the Python-level loop runs a few hundred steps instead of one per row.

References
----------
.. [1] H. Sakoe and S. Chiba, "Dynamic programming algorithm optimization for
   spoken word recognition", IEEE Trans. ASSP 26(1), 1978.
.. [2] D. S. Hirschberg, "A linear space algorithm for computing maximal common
   subsequences", Comm. ACM 18(6), 1975 (the split used by ``memory="linear"``).
.. [3] A. Zinke and D. Mayer, "Iterative multi scale dynamic time warping",
   Computer Graphics Tech. Report CG-2006/1, Universität Bonn, 2006.
.. [4] B. Krüger, J. Tautges, M. Müller and A. Weber, "Multi-Mode Tensor
   Representation of Motion Data", JVRB 5(5), 2008, §3.2.
.. [5] S. Salvador and P. Chan, "FastDTW: Toward accurate dynamic time warping
   in linear time and space", Intelligent Data Analysis 11(5), 2007 (the
   method whose failure on smooth inputs the adaptive band here avoids).

Examples
--------
>>> import numpy as np
>>> t = np.linspace(0, 2 * np.pi, 50)
>>> V = np.stack([np.cos(t), np.sin(t)], axis=1)
>>> W = V[np.r_[0:25, 24, 24, 25:50]]          # W repeats frame 24 twice
>>> path, cost = dtw_path(V, W)
>>> path[0].tolist(), path[-1].tolist(), round(cost, 12)
([0, 0], [49, 51], 0.0)
"""

from __future__ import annotations

import math
import threading

import numpy as np
from scipy.ndimage import maximum_filter1d, minimum_filter1d

from ..errors import MotionTensorError

__all__ = ["cost_matrix", "dtw_path", "multiscale_dtw_path"]

# Cells per block of cosine costs: big enough for BLAS, small enough for the cache.
_BLOCK_CELLS = 1 << 18
# Largest dense rectangle per band cell a block of a narrow band may compute.
_BLOCK_WASTE = 1.5
# Largest sub-problem ``memory="linear"`` solves directly (~64 MB of float64).
_LINEAR_DIRECT_CELLS = 1 << 23
# ``memory="auto"`` switches to the linear mode above this many cells (~2 GB at 8 B/cell).
_AUTO_LINEAR_CELLS = 1 << 28


# ---------------------------------------------------------------------------
# Local cost

def _as_features(X, name: str) -> np.ndarray:
    X = np.asarray(X, dtype=float)
    if X.ndim == 1:
        X = X[:, None]
    if X.ndim != 2 or X.shape[0] == 0:
        raise MotionTensorError(f"DTW input {name}: expected a (frames, dims) array with at least "
                                f"one frame, got shape {X.shape}")
    if not np.all(np.isfinite(X)):
        raise MotionTensorError(f"DTW input {name}: features contain NaN or infinity")
    return X


def _augmented(V: np.ndarray, W: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Arrays ``A (n, d+1)``, ``B (m, d+1)`` with ``A @ B.T`` the cosine cost matrix.

    With unit rows ``v̂, ŵ`` (zero rows stay zero) and indicators ``a, b`` of
    non-zero rows, ``c = a b - <v̂, ŵ>``: this is ``1 - cos`` between non-zero
    vectors and 0 as soon as either is zero, and it is a single dot product.
    """
    def unit_rows_and_indicator(X, sign):
        norm = np.sqrt(np.einsum("ij,ij->i", X, X))
        nonzero = norm > 0
        out = np.empty((len(X), X.shape[1] + 1))
        np.multiply(X, (sign / np.where(nonzero, norm, 1.0))[:, None], out=out[:, :-1])
        out[:, -1] = nonzero
        return out

    return unit_rows_and_indicator(V, 1.0), unit_rows_and_indicator(W, -1.0)


def cost_matrix(V, W) -> np.ndarray:
    """Cosine cost matrix ``C[i, j] = 1 - <V_i, W_j> / (|V_i| |W_j|)``.

    Parameters
    ----------
    V : array_like, shape (n, d)
    W : array_like, shape (m, d)
        Feature sequences (frames along axis 0).  1-D inputs are one feature.

    Returns
    -------
    ndarray, shape (n, m)
        Costs in [0, 2]; 0 where either vector is zero.

    Examples
    --------
    >>> cost_matrix([[1.0, 0.0], [0.0, 0.0]], [[1.0, 0.0], [0.0, 2.0], [-3.0, 0.0]])
    array([[0., 1., 2.],
           [0., 0., 0.]])
    """
    V = _as_features(V, "V")
    W = _as_features(W, "W")
    if V.shape[1] != W.shape[1]:
        raise MotionTensorError(f"cost_matrix: V has {V.shape[1]} feature dimensions, "
                                f"W has {W.shape[1]}; they must agree")
    A, B = _augmented(V, W)
    return _clip_rounding(A @ B.T)


def _clip_rounding(cost: np.ndarray) -> np.ndarray:
    # 1 - cos of (nearly) parallel vectors rounds to about -1e-16: costs are never negative
    return np.maximum(cost, 0.0, out=cost)


# ---------------------------------------------------------------------------
# Bands: per-row column intervals, stored row after row

def _starts(sizes: np.ndarray) -> np.ndarray:
    """Offsets of consecutive pieces of the given sizes (an exclusive cumulative sum)."""
    out = np.zeros(len(sizes), dtype=np.int64)
    np.cumsum(sizes[:-1], out=out[1:])
    return out


def _shift_down(x: np.ndarray) -> np.ndarray:
    """``x`` moved one place towards the end, 0 first."""
    out = np.zeros_like(x)
    out[1:] = x[:-1]
    return out


class _Band:
    """Per-row column intervals ``[lo_i, hi_i)`` and the flat layout of their cells.

    Row ``i`` occupies ``start[i] : start[i] + extent[i]`` of a flat array:
    one leading guard cell (always infinite), then columns ``lo_i .. hi_i-1``,
    then infinite padding up to column ``max(hi_i, hi_{i+1}) - 1``.  That
    layout lets row ``i+1`` read its upper and upper-left neighbours as one
    contiguous slice of row ``i``.  ``lo`` and ``hi`` are made non-decreasing
    first, which removes only cells no warping path can use.
    """

    def __init__(self, lo: np.ndarray, hi: np.ndarray, m: int):
        lo = np.maximum.accumulate(np.clip(np.asarray(lo, dtype=np.int64), 0, m))
        hi = np.minimum.accumulate(np.clip(np.asarray(hi, dtype=np.int64), 0, m)[::-1])[::-1]
        n = len(lo)
        if lo[0] != 0 or hi[-1] != m or np.any(hi <= lo) or np.any(lo[1:] > hi[:-1]):
            raise MotionTensorError(
                f"DTW window admits no warping path from (0, 0) to ({n - 1}, {m - 1}): every row "
                "needs a non-empty column interval that starts at or before the previous row's end")
        self.n, self.m = n, m
        self.lo, self.hi = lo, hi
        self.width = hi - lo
        self.extent = 1 + np.maximum(hi, np.append(hi[1:], hi[-1])) - lo
        self.start = _starts(self.extent)
        self.size = int(self.extent.sum())

    @classmethod
    def full(cls, n: int, m: int) -> "_Band":
        return cls(np.zeros(n, dtype=np.int64), np.full(n, m, dtype=np.int64), m)

    def cells(self) -> int:
        return int(self.width.sum())

    def reversed(self) -> "_Band":
        """The band of both sequences reversed: cell ``(i, j)`` becomes ``(n-1-i, m-1-j)``."""
        return _Band((self.m - self.hi)[::-1], (self.m - self.lo)[::-1], self.m)


def _row_blocks(band: _Band):
    """Row ranges ``[a, b)`` whose dense column span is worth one BLAS product.

    A block grows while its dense rectangle stays within ``_BLOCK_CELLS`` and
    (for narrow bands) within 1.5 times the band cells it holds, so that a
    diagonal band does not pay for the empty corners of a square (on the
    multiscale bands 1.5 was 7 % faster overall than 3 and no slower than 1.25).
    """
    cells = np.append(0, np.cumsum(band.width))
    lo, hi = band.lo, band.hi
    a = 0
    while a < band.n:
        size = 1
        while a + size < band.n:
            b = min(band.n, a + 2 * size)
            dense = int(hi[b - 1] - lo[a]) * (b - a)
            if dense > _BLOCK_CELLS or dense > _BLOCK_WASTE * int(cells[b] - cells[a]) + 4096:
                break
            size = b - a
        yield a, a + size
        a += size


def _block_prefix_sums(A, B, band: _Band, a: int, b: int) -> tuple[np.ndarray, int]:
    """Row prefix sums of the costs in rows ``[a, b)``, flattened, and their first column.

    Row ``r`` of the dense ``(b - a, span + 1)`` array holds 0 and then the
    running sums of the costs over columns ``[lo_a, hi_{b-1})``.  Sums start
    at the block's first column rather than at each row's ``lo_i``: the row
    recurrence only uses differences of one row's sums, so a per-row offset
    cancels (cells right of ``hi_i`` are never read).
    """
    c0, c1 = int(band.lo[a]), int(band.hi[b - 1])
    prefix = np.empty((b - a, c1 - c0 + 1))
    prefix[:, 0] = 0.0
    cost = _clip_rounding(A[a:b] @ B[c0:c1].T)
    np.cumsum(cost, axis=1, out=prefix[:, 1:])
    return prefix.reshape(-1), c0


def _empty_with_guards(band: _Band) -> np.ndarray:
    """The flat array of a band with only its guard and padding cells set (to infinity)."""
    D = np.empty(band.size)
    D[band.start] = np.inf
    pad = band.extent - 1 - band.width
    if pad.any():
        first_pad = np.repeat(band.start + 1 + band.width - _starts(pad), pad)
        D[first_pad + np.arange(int(pad.sum()))] = np.inf
    return D


def _accumulate(A, B, band: _Band, keep_all: bool = True) -> np.ndarray:
    """Accumulated costs of the band (flat layout of :class:`_Band`).

    With ``keep_all=False`` only two rows are kept (linear memory) and the
    returned array holds the last row's columns ``lo .. hi-1``.
    """
    if keep_all:
        D = _empty_with_guards(band)
        start = band.start
    else:
        row_len = int(band.extent.max())
        D = np.full(2 * row_len, np.inf)
        start = (np.arange(band.n) % 2) * row_len
    # per row: width, where it is written, where row i-1 holds its columns lo_i - 1 .. hi_i - 1,
    # and the end of its padding
    widths, writes = band.width.tolist(), (start + 1).tolist()
    reads = (_shift_down(start) + band.lo - _shift_down(band.lo)).tolist()
    ends = (start + band.extent).tolist()
    minimum, subtract, add, running_min = np.minimum, np.subtract, np.add, np.minimum.accumulate
    inf = np.inf
    for a, b in _row_blocks(band):
        prefix, c0 = _block_prefix_sums(A, B, band, a, b)
        # where row i's sums before column lo_i start in the flattened block
        sums_at = ((np.arange(b - a) * (int(band.hi[b - 1]) - c0 + 1)) + band.lo[a:b] - c0).tolist()
        first = a
        if a == 0:
            w, s = widths[0], writes[0]
            D[s: s + w] = prefix[1: 1 + w]
            first = 1
        for i in range(first, b):
            w, s, ps, p = widths[i], writes[i], reads[i], sums_at[i - a]
            if not keep_all:
                # the slot last held row i-2: restore its guard and padding
                D[s - 1] = inf
                D[s + w: ends[i]] = inf
            # D[i, j] = P[j] + min over k <= j of (min(D[i-1, k-1], D[i-1, k]) + c[i, k] - P[k])
            out = D[s: s + w]
            minimum(D[ps: ps + w], D[ps + 1: ps + 1 + w], out=out)
            subtract(out, prefix[p: p + w], out)
            running_min(out, 0, None, out)
            add(out, prefix[p + 1: p + 1 + w], out)
    if keep_all:
        return D
    return D[writes[-1]: writes[-1] + widths[-1]].copy()


def _backtrack(D: np.ndarray, band: _Band) -> np.ndarray:
    """The optimal path ``(K, 2)`` read back from accumulated costs, ties preferring (1, 1)."""
    # flat position of (i-1, j) is up_base[i] + j, of (i, j-1) is left_base[i] + j
    up_base = np.append(0, band.start[:-1] + 1 - band.lo[:-1]).tolist()
    left_base = (band.start - band.lo).tolist()
    value = memoryview(D)
    i, j = band.n - 1, band.m - 1
    rows, cols = [i], [j]
    append_row, append_col = rows.append, cols.append
    while i > 0 and j > 0:
        u = up_base[i] + j
        diag, up, left = value[u - 1], value[u], value[left_base[i] + j]
        if diag <= up and diag <= left:
            i -= 1
            j -= 1
        elif up <= left:
            i -= 1
        else:
            j -= 1
        append_row(i)
        append_col(j)
    # then straight along the first row or column to (0, 0)
    tail_rows = np.concatenate([np.arange(i - 1, -1, -1), np.zeros(j, dtype=np.int64)])
    tail_cols = np.concatenate([np.zeros(i, dtype=np.int64), np.arange(j - 1, -1, -1)])
    rows = np.concatenate([np.array(rows, dtype=np.int64), tail_rows])[::-1]
    cols = np.concatenate([np.array(cols, dtype=np.int64), tail_cols])[::-1]
    return np.stack([rows, cols], axis=1)


def _path_cost(A, B, path: np.ndarray) -> float:
    # in pieces: gathering the rows of a long path at once pages in megabytes of fresh memory
    total = 0.0
    for start in range(0, len(path), 4096):
        piece = path[start:start + 4096]
        total += float(_clip_rounding(np.einsum("kd,kd->k", A[piece[:, 0]], B[piece[:, 1]])).sum())
    return total


def _solve_band(A, B, band: _Band) -> np.ndarray:
    if _by_diagonals(band):
        return _solve_diagonals(A, B, band)
    D = _accumulate(A, B, band)
    if not np.isfinite(D[band.start[-1] + band.width[-1]]):
        raise MotionTensorError("DTW window admits no warping path: the end cell is unreachable")
    return _backtrack(D, band)


def _reversed(X: np.ndarray) -> np.ndarray:
    # contiguous, so that BLAS takes the products (a negative stride makes numpy fall back to loops)
    return np.ascontiguousarray(X[::-1])


def _solve_linear(A, B, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Optimal path in the band ``[lo, hi)`` with memory linear in its size (Hirschberg split).

    The path crosses from row ``mid`` to ``mid + 1`` exactly once; the best
    crossing minimises (forward cost to ``(mid, j)``) + (backward cost from
    ``(mid+1, j)`` or ``(mid+1, j+1)``).  Both halves are then solved the same
    way, directly once they fit ``_LINEAR_DIRECT_CELLS``.
    """
    n = len(lo)
    m = int(hi[-1])
    band = _Band(lo, hi, m)
    if band.cells() <= _LINEAR_DIRECT_CELLS or n < 2:
        return _solve_band(A, B, band)
    lo, hi = band.lo, band.hi
    mid = n // 2 - 1
    top = _Band(lo[:mid + 1], np.minimum(hi[:mid + 1], hi[mid]), int(hi[mid]))
    forward = _accumulate(A[:mid + 1], B[:int(hi[mid])], top, keep_all=False)
    # The bottom half reversed: row r is row n-1-r, column k is column m-1-k.
    b_lo, b_hi = np.maximum(lo[mid + 1:], lo[mid + 1]), hi[mid + 1:]
    rev = _Band((m - b_hi)[::-1], (m - b_lo)[::-1], m - int(b_lo[0]))
    backward = _accumulate(_reversed(A[mid + 1:]), _reversed(B[int(b_lo[0]):]), rev, keep_all=False)
    # entry k of the reversed last row is column rev.lo + k there, column m-1-(rev.lo + k) here
    back_cols = m - 1 - (rev.lo[-1] + np.arange(rev.width[-1]))
    back = np.full(m + 1, np.inf)
    back[back_cols] = backward
    fwd_cols = top.lo[-1] + np.arange(top.width[-1])
    via_up = back[fwd_cols]
    via_diag = back[fwd_cols + 1]
    total = forward + np.minimum(via_up, via_diag)
    k = int(np.argmin(total))
    j = int(fwd_cols[k])
    j_next = j if via_up[k] <= via_diag[k] else j + 1
    upper = _solve_linear(A[:mid + 1], B[:j + 1], lo[:mid + 1], np.minimum(hi[:mid + 1], j + 1))
    lower = _solve_linear(A[mid + 1:], B[j_next:], np.maximum(lo[mid + 1:], j_next) - j_next,
                          hi[mid + 1:] - j_next)
    lower = lower + np.array([mid + 1, j_next])
    return np.concatenate([upper, lower])


# ---------------------------------------------------------------------------
# Narrow bands by anti-diagonal, all segments in lockstep

# Below this mean row width (as a fraction of the rows) a band is solved by anti-diagonals.
_DIAGONAL_MAX_WIDTH = 1 / 8
# Rows below which the row recurrence is always the faster one.
_DIAGONAL_MIN_ROWS = 256
# Lockstep segments: twice the band's widest anti-diagonal, at least 128 diagonals (measured
# on the benchmark bands: rounds then settle at 2-4; longer segments only add steps).
_DIAGONAL_SEGMENT = 2
_DIAGONAL_MIN_SEGMENT = 128
# Rows per BLAS product when costs are computed for a narrow band (per-call overhead against
# the product's empty corners; 16 and 32 measured fastest on the multiscale bands).
_COST_BLOCK_ROWS = 16
# Largest array (floats) the solver keeps between calls (16 MB).
_SCRATCH_MAX = 1 << 21
# Band cells per chunk of index arrays (0.5 MB of int64 each).
_CHUNK_CELLS = 1 << 16
# Two rounds agree when their segment inputs differ by a constant within this (relative) spread.
_ROUNDS_AGREE = 1e-10


def _cell_chunks(band: _Band):
    """The band's cells a few row blocks at a time, row after row.

    Yields ``(a, b, c, i, k)``: rows ``[a, b)`` (a multiple of
    ``_COST_BLOCK_ROWS`` of them), the index ``c`` of their first cell and,
    per cell, its row ``i`` and anti-diagonal ``k = i + j``.  The arrays stay
    at about ``_CHUNK_CELLS`` entries, which the allocator reuses; index arrays
    over a whole band page in fresh memory at every level instead.
    """
    row_starts = _starts(band.width)
    # anti-diagonal of each cell minus the cell's index: constant along a row
    offset = band.lo - row_starts + np.arange(band.n)
    blocks = max(1, _CHUNK_CELLS // (_COST_BLOCK_ROWS * int(band.width.max())))
    step = blocks * _COST_BLOCK_ROWS
    for a in range(0, band.n, step):
        b = min(a + step, band.n)
        c, end = int(row_starts[a]), int(row_starts[b - 1] + band.width[b - 1])
        cells = np.arange(c, end)
        i = np.repeat(np.arange(a, b), band.width[a:b])
        k = np.repeat(offset[a:b], band.width[a:b])
        k += cells
        yield a, b, c, i, k


def _diagonal_costs(A, B, band: _Band, layout: "_Diagonals") -> np.ndarray:
    """The cosine costs of the band's cells, laid out as ``layout`` lays out values.

    A layout with the reversed band gets them there too, where cell ``(i, j)``
    is ``(n-1-i, m-1-j)``.  One BLAS product per block of
    ``_COST_BLOCK_ROWS`` rows; a chunk's products share one buffer, which is
    then gathered from at once.
    """
    rows = np.arange(band.n)
    first = np.arange(0, band.n, _COST_BLOCK_ROWS)
    end = np.minimum(first + _COST_BLOCK_ROWS, band.n)
    c0 = band.lo[first]
    span = band.hi[end - 1] - c0
    size = (end - first) * span
    row_starts = _starts(band.width)
    block = rows // _COST_BLOCK_ROWS
    # a cell's place in its block's product, minus the block's place and plus the cell's index
    base = (rows - first[block]) * span[block] - c0[block] + band.lo - row_starts
    cost = layout.blank("cost")
    products = None
    for a, b, c, i, k in _cell_chunks(band):
        blocks = slice(a // _COST_BLOCK_ROWS, -(-b // _COST_BLOCK_ROWS))
        # the chunk's blocks one after another in one buffer
        offsets = _starts(size[blocks])
        total = int(offsets[-1] + size[blocks][-1])
        if products is None or len(products) < total:
            products = np.empty(total)
        for x, y, s0, s, o in zip(first[blocks].tolist(), end[blocks].tolist(), c0[blocks].tolist(),
                                  span[blocks].tolist(), offsets.tolist()):
            np.matmul(A[x:y], B[s0:s0 + s].T, out=products[o: o + (y - x) * s].reshape(y - x, s))
        within = np.repeat(base[a:b] + offsets[block[a:b] - blocks.start], band.width[a:b])
        within += np.arange(c, c + len(i))
        at = layout.cell_positions(i, k)
        cost[at] = products[within]
        if layout.mirror_corner is not None:
            cost[layout.mirror_positions(i, k)] = cost[at]
    return _clip_rounding(cost)


class _Scratch(threading.local):
    """Float arrays kept between calls, one per purpose (and thread).

    Fresh memory costs a page fault per 4 KB on first touch, 2-3 us each on
    the machines measured; reusing the solver's layout arrays (its costs and
    its accumulated costs) made a 10,000-frame multiscale alignment 6-9 %
    faster.  Arrays above ``_SCRATCH_MAX`` floats are allocated for the call
    alone, so a thread keeps at most twice that.
    """

    def __init__(self):
        self.buffers = {}

    def infinite(self, purpose: str, size: int) -> np.ndarray:
        if size > _SCRATCH_MAX:
            return np.full(size, np.inf)
        buffer = self.buffers.get(purpose)
        if buffer is None or len(buffer) < size:
            buffer = self.buffers[purpose] = np.empty(size)
        out = buffer[:size]
        out.fill(np.inf)
        return out


_scratch = _Scratch()


class _Diagonals:
    """Layout of a band by anti-diagonal ``k = i + j`` and offset ``u = i - j``.

    On an anti-diagonal a cell needs only cells of the two diagonals before it:
    (i-1, j) and (i, j-1) on ``k-1``, (i-1, j-1) on ``k-2``.  The diagonals are
    cut into ``G`` segments of ``S``; array ``(S + 2, G, R)`` holds segment
    ``g``'s diagonals ``gS-2 .. gS+S-1`` in slots ``0 .. S+1`` (slots 0 and 1,
    its inputs, repeat the last two of segment ``g-1``).  Cell ``(k, u)`` sits
    in column ``1 + v`` with ``u = 2v + k % 2 + base_g`` (``u`` has the parity
    of ``k``), so its predecessors lie at offsets that are the same for every
    segment: columns ``v-1, v`` (even ``k``) or ``v, v+1`` (odd ``k``) of the
    slot before and column ``v`` two slots before.  Columns 0 and ``R-1`` and
    cells outside the band stay infinite.  The arrays are flat with one spare
    cell at each end, so that a step reads whole slots shifted by one.  A
    band's anti-diagonals stay about as wide as the band is across, where its
    rows widen wherever the path runs flat; so a step of all segments is three
    ufunc calls on ``G R`` cells.

    ``with_mirror`` adds the segments of the reversed band (cell ``(i, j)`` at
    ``(n-1-i, m-1-j)``, positions from ``mirror_corner``) after the band's, so
    that one pass computes forward and backward costs; ``starts`` lists each
    band's first segment, which takes no hand-over.
    """

    def __init__(self, band: _Band, with_mirror: bool = False):
        n, m = band.n, band.m
        self.n, self.m, self.K = n, m, n + m - 1
        bands = [band]
        if with_mirror:
            bands.append(band.reversed())
        k = np.arange(self.K)
        # rows of diagonal k: the first whose last column reaches it, the last whose first does
        extents = [(np.searchsorted(b.hi - 1 + np.arange(n), k, side="left"),
                    np.searchsorted(b.lo + np.arange(n), k, side="right") - 1) for b in bands]
        widest = max(int((bottom - top).max()) + 1 for top, bottom in extents)
        S = 2 * (max(_DIAGONAL_MIN_SEGMENT, _DIAGONAL_SEGMENT * widest) // 2)
        per_band = -(-self.K // S)
        window = np.arange(per_band)[:, None] * S + np.arange(S + 2)
        none = np.iinfo(np.int64).max // 4
        bases, widths = [], []
        for top, bottom in extents:
            # lowest and highest 2v + base of each diagonal, at index k + 2
            low, high = np.full(per_band * S + 2, none), np.full(per_band * S + 2, -none)
            low[2:self.K + 2] = np.where(bottom >= top, 2 * top - k - k % 2, none)
            high[2:self.K + 2] = np.where(bottom >= top, 2 * bottom - k - k % 2, -none)
            base = low[window].min(axis=1)
            base -= base % 2
            bases.append(base)
            widths.append(int(((high[window].max(axis=1) - base) // 2).max()))
        G, R = per_band * len(bands), max(widths) + 3
        self.S, self.G, self.R, self.base = S, G, R, np.concatenate(bases)
        # the first segment of each band, which starts at the band's (0, 0) and takes no hand-over
        self.starts = np.arange(len(bands)) * per_band
        # column c of segment g is column c - shift[g-1] of segment g-1
        self.shift = (self.base[:-1] - self.base[1:]) // 2
        # flat position of (i, k) is corner[k] + i (mirror_corner for the reversed band)
        corners = []
        for start in self.starts:
            g = start + k // S
            first_row = (k + k % 2 + self.base[g]) // 2
            corners.append(((k % S + 2) * G + g) * R + 2 - first_row)
        self.corner = corners[0]
        self.mirror_corner = corners[1] if with_mirror else None
        self.origins = [int(corner[0]) for corner in corners]

    def position(self, i, j):
        return self.corner[i + j] + i

    def cell_positions(self, i: np.ndarray, k: np.ndarray) -> np.ndarray:
        positions = self.corner[k]
        positions += i
        return positions

    def mirror_positions(self, i: np.ndarray, k: np.ndarray) -> np.ndarray:
        """Positions of cells ``(i, k - i)`` where the reversed band holds them."""
        positions = self.mirror_corner[self.K - 1 - k]
        positions += self.n - 1 - i
        return positions

    def cells(self, positions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Rows and columns of flat positions in slots 2 .. S+1."""
        GR = self.G * self.R
        slot, g, column = (positions - 1) // GR, (positions - 1) % GR // self.R, (positions - 1) % self.R
        k = g * self.S + slot - 2
        i = column - 1 + (k + k % 2 + self.base[g]) // 2
        return i, k - i

    def blank(self, purpose: str) -> np.ndarray:
        return _scratch.infinite(purpose, (self.S + 2) * self.G * self.R + 2)

    def slots(self, flat: np.ndarray) -> np.ndarray:
        """The ``(S + 2, G, R)`` view of a flat array."""
        return flat[1:-1].reshape(self.S + 2, self.G, self.R)

    def hand_over(self) -> np.ndarray:
        """Per segment ``g >= 1``: flat positions of segment ``g-1``'s last two slots in ``g``'s
        columns (a guard cell where ``g-1`` has none or ``g`` starts a band), ``(2, G-1, R)``."""
        column = np.arange(self.R)[None, :] - self.shift[:, None]
        column = np.where((column >= 1) & (column <= self.R - 2), column, 0)
        column[self.starts[1:] - 1] = 0
        segment = np.arange(self.G - 1)[:, None]
        return np.stack([1 + ((self.S + r) * self.G + segment) * self.R + column for r in (0, 1)])


def _differ_by_constants(new: np.ndarray, old: np.ndarray) -> tuple[bool, np.ndarray]:
    """Whether, per segment (axis 1), ``new - old`` is one constant on the finite cells; the constants.

    Arrays ``(slots, G, R)``; the pattern of infinite cells is the band's, the same in both.
    """
    finite = np.isfinite(new)
    change = np.subtract(new, old, out=np.zeros_like(new), where=finite)
    spread = (np.where(finite, change, -np.inf).max(axis=(0, 2))
              + np.where(finite, -change, -np.inf).max(axis=(0, 2)))
    scale = np.where(finite, np.abs(new), 0.0).max(axis=(0, 2))
    constant = change.sum(axis=(0, 2)) / np.maximum(finite.sum(axis=(0, 2)), 1)
    return bool(np.all(spread <= _ROUNDS_AGREE * (1.0 + scale))), constant


def _accumulate_diagonals(layout: _Diagonals, cost: np.ndarray) -> np.ndarray:
    """Accumulated costs in the layout of :class:`_Diagonals` (flat), exact.

    All segments advance one diagonal per step, each from its two input
    diagonals; a round of ``S`` steps then hands every segment's last two
    diagonals to the next.  The first round starts every segment from zeros.
    Accumulated costs are min-plus linear in a segment's inputs, so once a
    round leaves every segment's inputs unchanged up to a constant, every
    segment holds the true costs plus a constant, recovered from the
    hand-over.  The optimal paths from different starts merge within a few
    dozen frames, so this takes 2 rounds on the coarser multiscale levels and
    4 on the full-rate one instead of one per segment (at most ``G + 1``:
    round ``r`` makes segment ``r - 1`` exact).  The result lives in a
    :class:`_Scratch` array: valid until the next call on this thread.
    """
    S, G, R = layout.S, layout.G, layout.R
    GR = G * R
    values = layout.blank("values")
    slots = layout.slots(values)
    hand_over = layout.hand_over()
    slots[S:] = np.where(np.isfinite(layout.slots(cost)[S:]), 0.0, np.inf)
    # per step: the slot written, the two reads of the slot before, the slot two before, the costs
    steps = []
    for s in range(S):
        at = (s + 2) * GR + 1
        before = at - GR + s % 2 - 1
        steps.append((values[at: at + GR], values[before: before + GR],
                      values[before + 1: before + 1 + GR], values[at - 2 * GR: at - GR],
                      cost[at: at + GR]))
    minimum, add = np.minimum, np.add
    for round_ in range(1, G + 2):
        inputs = values[hand_over]
        if round_ > 1:
            if G == 1:
                return values
            agree, _ = _differ_by_constants(inputs, slots[:2, 1:])
            if agree or round_ == G + 1:
                break
        slots[:2, 1:] = inputs
        for s, (out, vertical, horizontal, diagonal, own) in enumerate(steps):
            minimum(vertical, horizontal, out=out)
            minimum(out, diagonal, out=out)
            add(out, own, out=out)
            if s == 0:
                # (0, 0) has no predecessor: its accumulated cost is its cost
                for origin in layout.origins:
                    values[origin] = cost[origin]
    # segment g is off by offset_g, and inputs - used = offset_{g-1} - offset_g
    _, step = _differ_by_constants(inputs, slots[:2, 1:])
    offset = np.append(0.0, -np.cumsum(step))
    # every band starts exact at its own (0, 0)
    offset -= np.repeat(offset[layout.starts], layout.G // len(layout.starts))
    slots -= offset[None, :, None]
    return values


def _backtrack_diagonals(layout: _Diagonals, values: np.ndarray) -> np.ndarray:
    """The optimal path ``(K, 2)`` read back from :func:`_accumulate_diagonals`, as :func:`_backtrack`."""
    S, GR, R = layout.S, layout.G * layout.R, layout.R
    position = int(layout.position(layout.n - 1, layout.m - 1))
    origin = int(layout.position(0, 0))
    slot, g = (position - 1) // GR, (position - 1) % GR // R
    # from input slot r of segment g to slot S + r of segment g-1, which owns it
    jump = [0] + (S * GR - R - layout.shift).tolist()
    value = memoryview(values)
    path = [position]
    append = path.append
    two_slots = 2 * GR
    while position != origin:
        # (i-1, j) and (i, j-1) are columns v-1, v of the slot before on even diagonals, v, v+1 on odd
        up = position - GR - 1 + (slot & 1)
        diag = position - two_slots
        at_diag = value[diag]
        at_up = value[up]
        at_left = value[up + 1]
        if at_diag <= at_up and at_diag <= at_left:
            position = diag
            slot -= 2
        elif at_up <= at_left:
            position = up
            slot -= 1
        else:
            position = up + 1
            slot -= 1
        if slot < 2:
            position += jump[g]
            slot += S
            g -= 1
        append(position)
    return np.stack(layout.cells(np.array(path[::-1], dtype=np.int64)), axis=1)


def _by_diagonals(band: _Band) -> bool:
    """Whether the band is narrow enough for the anti-diagonal lockstep to be the faster solver."""
    return band.n >= _DIAGONAL_MIN_ROWS and band.cells() <= _DIAGONAL_MAX_WIDTH * band.n ** 2


def _solve_diagonals(A, B, band: _Band) -> np.ndarray:
    layout = _Diagonals(band)
    values = _accumulate_diagonals(layout, _diagonal_costs(A, B, band, layout))
    if not np.isfinite(values[layout.position(band.n - 1, band.m - 1)]):
        raise MotionTensorError("DTW window admits no warping path: the end cell is unreachable")
    return _backtrack_diagonals(layout, values)


# ---------------------------------------------------------------------------
# Windows

def _window_band(window, n: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-row column intervals of a window (None, a band radius, a mask or ``(lo, hi)``)."""
    if window is None:
        return np.zeros(n, dtype=np.int64), np.full(n, m, dtype=np.int64)
    if isinstance(window, tuple) and len(window) == 2:
        lo, hi = (np.asarray(x, dtype=np.int64).reshape(-1) for x in window)
        if len(lo) != n or len(hi) != n:
            raise MotionTensorError(f"DTW window (lo, hi): expected {n} row intervals, "
                                    f"got {len(lo)} and {len(hi)}")
        return lo, hi
    window = np.asarray(window)
    if window.ndim == 0:
        radius = float(window)
        if radius < 0:
            raise MotionTensorError(f"DTW band radius must be >= 0, got {radius}")
        # Sakoe-Chiba band around the straight line from (0, 0) to (n-1, m-1)
        centre = np.arange(n) * ((m - 1) / max(n - 1, 1))
        lo = np.floor(centre - radius).astype(np.int64)
        hi = np.ceil(centre + radius).astype(np.int64) + 1
        slope = (m - 1) / max(n - 1, 1)
        # keep the band connected when the sequences differ a lot in length
        hi = np.maximum(hi, np.floor(centre + slope).astype(np.int64) + 1)
        return np.clip(lo, 0, m), np.clip(hi, 0, m)
    if window.shape != (n, m) or window.dtype != bool:
        raise MotionTensorError(f"DTW window mask: expected a boolean array of shape ({n}, {m}), "
                                f"got {window.dtype} {window.shape}")
    if not window.any(axis=1).all():
        row = int(np.flatnonzero(~window.any(axis=1))[0])
        raise MotionTensorError(f"DTW window mask: row {row} allows no column")
    lo = np.argmax(window, axis=1)
    hi = m - np.argmax(window[:, ::-1], axis=1)
    runs = window.sum(axis=1)
    if np.any(runs != hi - lo):
        row = int(np.flatnonzero(runs != hi - lo)[0])
        raise MotionTensorError(f"DTW window mask: row {row} allows columns that are not one "
                                "contiguous run (bands, parallelograms and path neighbourhoods are)")
    return lo.astype(np.int64), hi.astype(np.int64)


# ---------------------------------------------------------------------------
# Public: exact DTW

def dtw_path(V, W, window=None, memory: str = "auto") -> tuple[np.ndarray, float]:
    """Optimal warping path between two feature sequences under the cosine cost.

    Parameters
    ----------
    V : array_like, shape (n, d)
    W : array_like, shape (m, d)
        Feature sequences, frames along axis 0.
    window : None, float, bool array (n, m) or tuple (lo, hi), optional
        Cells the path may use.  None: all.  A number ``r``: the Sakoe-Chiba
        band of half-width ``r`` cells around the diagonal from (0, 0) to
        (n-1, m-1) [1]_.  A boolean mask whose allowed cells form one
        contiguous run per row.  Or per-row column intervals ``[lo_i, hi_i)``.
    memory : {"auto", "full", "linear"}
        ``"full"`` keeps the accumulated cost of every allowed cell (8 bytes
        each; fastest).  ``"linear"`` keeps O(n + m) plus bounded blocks and
        recovers the path by Hirschberg's split [2]_, about twice the time.
        ``"auto"`` chooses ``"linear"`` above 2**28 cells.

    Returns
    -------
    path : ndarray of int, shape (K, 2)
        Index pairs ``(i, j)`` from ``(0, 0)`` to ``(n-1, m-1)`` with steps
        (1, 0), (0, 1), (1, 1).  Ties prefer the diagonal step.
    cost : float
        Sum of the local costs on the path.

    See Also
    --------
    cost_matrix : the local cost.
    multiscale_dtw_path : the same path at a fraction of the time for long sequences.

    Examples
    --------
    >>> path, cost = dtw_path([[1, 0], [0, 1], [0, 1]], [[1, 0], [0, 1]])
    >>> path.tolist(), cost
    ([[0, 0], [1, 1], [2, 1]], 0.0)
    """
    V = _as_features(V, "V")
    W = _as_features(W, "W")
    if V.shape[1] != W.shape[1]:
        raise MotionTensorError(f"dtw_path: V has {V.shape[1]} feature dimensions, "
                                f"W has {W.shape[1]}; they must agree")
    if memory not in ("auto", "full", "linear"):
        raise MotionTensorError(f"dtw_path: memory must be 'auto', 'full' or 'linear', got {memory!r}")
    n, m = len(V), len(W)
    A, B = _augmented(V, W)
    lo, hi = _window_band(window, n, m)
    band = _Band(lo, hi, m)
    if memory == "linear" or (memory == "auto" and band.cells() > _AUTO_LINEAR_CELLS):
        path = _solve_linear(A, B, band.lo, band.hi)
    else:
        path = _solve_band(A, B, band)
    return path, _path_cost(A, B, path)


# ---------------------------------------------------------------------------
# Public: iterative multiscale DTW

def _halving_sums(X: np.ndarray, n_levels: int) -> list[np.ndarray]:
    """Sums of ``X`` over consecutive windows of 2, 4, ..., 2**(n_levels-1) frames.

    The last window of a level may be shorter.  The cosine cost does not see a
    row's scale, so these align as the window means would.  Each level adds
    pairs of the previous level's sums, so all levels together cost about one
    pass over ``X``.
    """
    sums = []
    for _ in range(1, n_levels):
        # each even window plus the odd one after it (with an odd number the last stays alone)
        pairs = len(X) // 2
        merged = np.empty(((len(X) + 1) // 2, X.shape[1]))
        np.add(X[0:2 * pairs:2], X[1::2], out=merged[:pairs])
        merged[pairs:] = X[2 * pairs:]
        sums.append(merged)
        X = merged
    return sums


def _row_spans(path: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """First and last column of a monotone path in each of its ``n`` rows."""
    rows = path[:, 0]
    first = np.searchsorted(rows, np.arange(n), side="left")
    last = np.searchsorted(rows, np.arange(n), side="right") - 1
    return path[first, 1], path[last, 1]


def _neighbourhood(first: np.ndarray, last: np.ndarray, radius: int,
                   m: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-row intervals of the cells within ``radius`` (rows and columns) of a path."""
    size = 2 * radius + 1
    lo = minimum_filter1d(first, size, mode="nearest") - radius
    hi = maximum_filter1d(last, size, mode="nearest") + radius + 1
    return np.clip(lo, 0, m), np.clip(hi, 0, m)


def _band_positions(band: _Band) -> np.ndarray:
    """Flat position (layout of :class:`_Band`) of every band cell, row after row."""
    return np.repeat(band.start + 1 - _starts(band.width), band.width) + np.arange(band.cells())


def _through_costs(A, B, band: _Band) -> tuple[np.ndarray, float]:
    """Per band cell (row after row) the cheapest path via it, and the optimum.

    Forward plus backward accumulated cost minus the cell's own cost.
    """
    if _by_diagonals(band):
        # forward and backward in one pass: the reversed band's segments beside the band's
        layout = _Diagonals(band, with_mirror=True)
        cost = _diagonal_costs(A, B, band, layout)
        values = _accumulate_diagonals(layout, cost)
        through = np.empty(band.cells())
        for _, _, c, i, k in _cell_chunks(band):
            at = layout.cell_positions(i, k)
            out = through[c: c + len(i)]
            np.add(values[at], values[layout.mirror_positions(i, k)], out=out)
            out -= cost[at]
        return through, float(values[layout.mirror_positions(np.int64(0), np.int64(0))])
    reversed_band = band.reversed()
    forward = _accumulate(A, B, band)
    backward = _accumulate(_reversed(A), _reversed(B), reversed_band)
    # read backwards, the reversed band's cells are this band's cells in order
    backward = backward[_band_positions(reversed_band)[::-1]]
    flat = _band_positions(band)
    # a cell's own cost is its accumulated cost minus its best predecessor's (0 at the start);
    # (i-1, j) lies a per-row distance before (i, j), and row 0 has only left neighbours
    first_row = int(band.width[0])
    up = flat[first_row:] - np.repeat(np.diff(band.start - band.lo), band.width[1:])
    best_before = forward[flat - 1]
    best_before[0] = 0.0
    np.minimum(best_before[first_row:], np.minimum(forward[up - 1], forward[up]),
               out=best_before[first_row:])
    return backward + best_before, float(forward[band.start[-1] + band.width[-1]])


def _near_optimal_spans(A, B, band: _Band, tolerance: float) -> tuple[np.ndarray, np.ndarray]:
    """Per row, the first and last column of band cells on a near-optimal path.

    A cell's through cost, the cheapest path from (0, 0) to (n-1, m-1) via it,
    is forward + backward accumulated cost minus its own cost.  Cells within
    ``(1 + tolerance)`` of the optimum cover every competing alignment at this
    resolution, not just the winner: projecting only the optimal path (as
    FastDTW does) loses the alignment whenever a rival that is slightly worse
    at the coarse level is the better one at the finer level.
    """
    through, optimum = _through_costs(A, B, band)
    # every row holds cells of the optimal path, so each row has a first and a last near cell
    near = np.flatnonzero(through <= optimum * (1.0 + tolerance) + 1e-9)
    row_starts = _starts(band.width)
    first = near[np.searchsorted(near, row_starts)]
    last = near[np.searchsorted(near, row_starts + band.width) - 1]
    return band.lo + first - row_starts, band.lo + last - row_starts


def _touches_edge(path: np.ndarray, band: _Band) -> bool:
    """Whether the path runs along a band edge that is not the matrix border.

    There the optimum may lie just outside the band, so the band is widened.
    """
    i, j = path[:, 0], path[:, 1]
    lo, hi = band.lo[i], band.hi[i]
    return bool(np.any(((j == lo) & (lo > 0)) | ((j == hi - 1) & (hi < band.m))))


def multiscale_dtw_path(V, W, fps: float, levels: int = 6, coarsest_hz: float = 4.0,
                        radius: int = 8, tolerance: float = 0.05,
                        max_widenings: int = 4) -> tuple[np.ndarray, float]:
    """Warping path by iterative multiscale DTW (Zinke & Mayer 2006, paper §3.2).

    The features are averaged over windows of 2, 4, 8, ... frames, giving
    rates that halve from ``fps`` down to about ``coarsest_hz``.  Exact DTW
    aligns the coarsest level; each finer level is solved inside a band
    projected from the level above (each coarse cell covers 2 x 2 finer
    cells), dilated by ``radius`` cells [3]_ [4]_.

    What the band follows matters.  FastDTW [5]_ projects only the coarse
    optimal path (radius 1) and loses the alignment whenever a rival that is
    slightly worse at the coarse rate wins at the finer one; on HDM05
    same-class pairs projecting the optimal path with radius 8 still left 5 %
    of the pairs more than 1 % above the optimum (worst 1.21x).  Here, on the
    coarse levels, the band covers every cell whose through cost (cheapest
    path via the cell, from a forward and a backward pass) is within
    ``1 + tolerance`` of that level's optimum at 1/4 of the full rate, and
    a margin doubling with each coarser level above it (heavier averaging
    says less about the fine costs), i.e. all competing alignments;
    only the step from half rate to full rate, where the cost landscapes
    agree, follows the optimal path.  At full rate the band is widened
    (doubling the radius, up to ``max_widenings`` times) wherever the path
    runs along its edge.  Bands are stored per row (offset and width), so
    memory is linear in the length for alignments of bounded ambiguity;
    unrelated sequences, where many alignments cost nearly the same, get wide
    bands and approach exact DTW in time.

    Parameters
    ----------
    V : array_like, shape (n, d)
    W : array_like, shape (m, d)
        Feature sequences sampled at ``fps``.
    fps : float
        Their frame rate.
    levels : int
        Largest number of resolution levels, the original one included.
    coarsest_hz : float
        Levels stop once the rate would fall well below this (the first level
        whose rate is within a factor sqrt(2) of it is the last): 120 Hz with
        the defaults gives 120, 60, 30, 15, 7.5 and 3.75 Hz.
    radius : int
        Half-width, in cells of each level, of the neighbourhood searched
        around the projected band (a quarter of it around the near-optimal
        cells handed to the half-rate level).
    tolerance : float
        Relative cost margin of the alignments the quarter-rate level passes
        on; each coarser level uses twice the margin of the one below.
    max_widenings : int
        How often a level may be re-solved in a wider neighbourhood.

    Returns
    -------
    path : ndarray of int, shape (K, 2)
    cost : float
        As :func:`dtw_path` returns them; the cost is the cosine cost of the
        full-resolution path.

    Examples
    --------
    >>> t = np.linspace(0, 4 * np.pi, 1200)
    >>> V = np.stack([np.cos(t), np.sin(t), np.cos(3 * t)], axis=1)
    >>> W = V[(np.linspace(0, 1, 1000) ** 1.3 * 1199).round().astype(int)]
    >>> path, cost = multiscale_dtw_path(V, W, fps=120)
    >>> exact = dtw_path(V, W)[1]
    >>> bool(cost <= 1.01 * exact + 1e-9)
    True
    """
    V = _as_features(V, "V")
    W = _as_features(W, "W")
    if V.shape[1] != W.shape[1]:
        raise MotionTensorError(f"multiscale_dtw_path: V has {V.shape[1]} feature dimensions, "
                                f"W has {W.shape[1]}; they must agree")
    if not (fps > 0 and coarsest_hz > 0 and levels >= 1 and radius >= 1):
        raise MotionTensorError(
            f"multiscale_dtw_path: need fps > 0, coarsest_hz > 0, levels >= 1 and radius >= 1; "
            f"got fps={fps}, coarsest_hz={coarsest_hz}, levels={levels}, radius={radius}")
    n_levels = int(min(levels, 1 + max(0, round(math.log2(fps / coarsest_hz)))))
    # no point in levels shorter than a few cells
    while n_levels > 1 and min(len(V), len(W)) < 4 * 2 ** (n_levels - 1):
        n_levels -= 1
    A, B = _augmented(V, W)
    pyramid = [(A, B)] + [_augmented(V_level, W_level) for V_level, W_level in
                          zip(_halving_sums(V, n_levels), _halving_sums(W, n_levels))]

    band = _Band.full(len(pyramid[-1][0]), len(pyramid[-1][1]))
    for level in range(n_levels - 1, 0, -1):
        if level > 1:
            # the coarser the level, the less its costs say about the fine ones: double the margin
            first, last = _near_optimal_spans(*pyramid[level], band, tolerance * 2.0 ** (level - 2))
        else:
            # at half the full rate the landscapes agree: the optimal path's neighbourhood suffices
            first, last = _row_spans(_solve_band(*pyramid[level], band), band.n)
        n, m = len(pyramid[level - 1][0]), len(pyramid[level - 1][1])
        coarse_row = np.arange(n) // 2
        # the half-rate level only looks for its optimal path, and the near-optimal cells handed to
        # it already span the competing alignments: a quarter of the radius around them suffices
        # (0, 1, 2, 4 and 8 gave the same costs on every HDM05 pair and benchmark input)
        dilation = radius // 4 if level == 2 else radius
        band = _Band(*_neighbourhood(2 * first[coarse_row], 2 * last[coarse_row] + 1, dilation, m), m)
    path = _solve_band(*pyramid[0], band)
    grow = radius
    for _ in range(max_widenings):
        if not _touches_edge(path, band):
            break
        grow *= 2
        wide_lo, wide_hi = _neighbourhood(*_row_spans(path, len(A)), grow, len(B))
        band = _Band(np.minimum(band.lo, wide_lo), np.maximum(band.hi, wide_hi), len(B))
        path = _solve_band(*pyramid[0], band)
    return path, _path_cost(A, B, path)
