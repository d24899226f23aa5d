"""Quaternion algebra on arrays — the one place that knows the conventions.

The core stores quaternions as ``(..., 4)`` arrays **w-first** ``(w, x, y, z)``,
Blender's convention.  :mod:`scipy.spatial.transform` uses ``(x, y, z, w)``;
:func:`to_scipy` and :func:`from_scipy` are the only conversions between the
two, and every other function here works on w-first arrays of any leading
shape, vectorised.  :func:`quat_to_spinor` views them as complex pairs for
the forward kinematics.

Examples
--------
>>> import numpy as np
>>> q = euler_to_quat(np.array([90.0, 0.0, 0.0]), "xyz", degrees=True)
>>> np.round(q, 6)
array([0.707107, 0.707107, 0.      , 0.      ])
>>> np.round(quat_apply(q, np.array([0.0, 1.0, 0.0])), 6)
array([0., 0., 1.])
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

__all__ = [
    "IDENTITY", "to_scipy", "from_scipy", "quat_normalize", "quat_conjugate",
    "quat_multiply", "quat_apply", "quat_to_matrix", "matrix_to_quat",
    "quat_log", "quat_exp", "quat_slerp", "quat_mean", "align_signs",
    "make_continuous", "quat_angle", "euler_to_quat", "quat_to_euler",
    "quat_to_spinor", "spinor_to_quat", "axis_angle_quat", "up_axis_turn", "swing_twist", "twist_angle",
    "swing_between", "nearest_rotation",
]

IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])

_WXYZ_TO_XYZW = [1, 2, 3, 0]
_XYZW_TO_WXYZ = [3, 0, 1, 2]


def to_scipy(q: np.ndarray) -> Rotation:
    """A flat :class:`~scipy.spatial.transform.Rotation` from w-first quaternions ``(..., 4)``."""
    q = np.asarray(q, dtype=float)
    return Rotation.from_quat(q.reshape(-1, 4)[:, _WXYZ_TO_XYZW])


def from_scipy(rotation: Rotation, shape: tuple[int, ...] | None = None) -> np.ndarray:
    """W-first quaternions ``shape + (4,)`` from a scipy Rotation (flat if ``shape`` is None)."""
    q = np.atleast_2d(rotation.as_quat())[:, _XYZW_TO_WXYZ]
    return q.reshape(tuple(shape) + (4,)) if shape is not None else q


def quat_to_spinor(q: np.ndarray) -> np.ndarray:
    """W-first quaternions ``(..., 4)`` as complex pairs ``(..., 2)``: ``q = a + b j``.

    ``a = w + x i`` and ``b = y + z i`` (the Cayley-Dickson form), so that
    ``(a1 + b1 j)(a2 + b2 j) = (a1 a2 - b1 conj(b2)) + (a1 b2 + b1 conj(a2)) j``.
    A view, without a copy, when ``q`` is a C-contiguous float array.
    """
    return np.ascontiguousarray(q, dtype=float).view(np.complex128)


def spinor_to_quat(s: np.ndarray) -> np.ndarray:
    """Complex pairs ``(..., 2)`` back to w-first quaternions ``(..., 4)`` (inverse of :func:`quat_to_spinor`)."""
    return np.ascontiguousarray(s, dtype=np.complex128).view(np.float64)


def quat_normalize(q: np.ndarray) -> np.ndarray:
    """Unit quaternions; zero quaternions become the identity."""
    q = np.asarray(q, dtype=float)
    norm = np.sqrt(np.einsum("...i,...i->...", q, q))[..., None]
    zero = norm == 0.0
    if zero.any():
        q = np.where(zero, IDENTITY, q)
        norm = np.where(zero, 1.0, norm)
    return q / norm


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    """The conjugate (the inverse of a unit quaternion)."""
    q = np.asarray(q, dtype=float)
    return np.concatenate([q[..., :1], -q[..., 1:]], axis=-1)


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` (apply ``b`` first, then ``a``), broadcasting."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ], axis=-1)


def quat_apply(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rotate vectors ``v (..., 3)`` by unit quaternions ``q (..., 4)``, broadcasting."""
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    w = q[..., :1]
    u = q[..., 1:]
    t = 2.0 * _cross(u, v)
    return v + w * t + _cross(u, t)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross(a, b)`` of 3-vectors on the last axis, the same products and differences without
    its axis handling, which costs more than the arithmetic on the few frames of a trial."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(..., 3, 3)`` (column-vector convention) of unit quaternions."""
    # Closed form: far cheaper than a round trip through scipy's Rotation.
    w, x, y, z = np.moveaxis(np.asarray(q, dtype=float), -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
        np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
        np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def matrix_to_quat(m: np.ndarray) -> np.ndarray:
    """W-first unit quaternions of rotation matrices ``(..., 3, 3)``."""
    m = np.asarray(m, dtype=float)
    return from_scipy(Rotation.from_matrix(m.reshape(-1, 3, 3)), m.shape[:-2])


def quat_log(q: np.ndarray) -> np.ndarray:
    """Quaternion logarithm ``(..., 3)``: half the rotation angle times the axis.

    This is the convention of Lee & Shin (2002), ``exp(log(q)) == ±q``; the
    shorter of the two rotations ``q`` and ``-q`` describe is taken.
    """
    q = quat_normalize(q)
    q = np.where(q[..., :1] < 0, -q, q)
    sin_half = np.linalg.norm(q[..., 1:], axis=-1)
    half = np.arctan2(sin_half, q[..., 0])
    # half / sin(half) -> 1 as the angle vanishes
    scale = np.divide(half, sin_half, out=np.ones_like(half), where=sin_half > 1e-12)
    return q[..., 1:] * scale[..., None]


def quat_exp(v: np.ndarray) -> np.ndarray:
    """Quaternion exponential of half-angle vectors ``(..., 3)`` (inverse of :func:`quat_log`)."""
    v = np.asarray(v, dtype=float)
    half = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.concatenate([np.cos(half), v * np.sinc(half / np.pi)], axis=-1)


def quat_slerp(a: np.ndarray, b: np.ndarray, t) -> np.ndarray:
    """Spherical interpolation from ``a`` (t=0) to ``b`` (t=1) along the shorter arc, broadcasting."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    t = np.asarray(t, dtype=float)[..., None]
    delta = quat_log(quat_multiply(quat_conjugate(a), b))
    return quat_multiply(a, quat_exp(t * delta))


def align_signs(q: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """``q`` with each quaternion's sign flipped where it points away from ``reference``."""
    q = np.asarray(q, dtype=float)
    dot = np.sum(q * reference, axis=-1, keepdims=True)
    return np.where(dot < 0, -q, q)


def make_continuous(q: np.ndarray, axis: int = 0) -> np.ndarray:
    """Flip signs along ``axis`` (time) so that neighbouring quaternions have a non-negative dot product."""
    q = np.moveaxis(np.asarray(q, dtype=float), axis, 0)
    dots = np.einsum("...i,...i->...", q[1:], q[:-1])
    flips = np.concatenate([np.ones((1,) + dots.shape[1:]), np.where(dots < 0, -1.0, 1.0)])
    return np.moveaxis(q * np.cumprod(flips, axis=0)[..., None], 0, axis)


def quat_mean(q: np.ndarray, axis: int = 0, weights: np.ndarray | None = None) -> np.ndarray:
    """Sign-consistent weighted mean of quaternions along ``axis``, renormalised.

    Signs are aligned to the first quaternion along ``axis`` before summing,
    which is accurate for the nearby rotations it is used on (neighbouring
    frames, aligned clips).
    """
    q = np.moveaxis(np.asarray(q, dtype=float), axis, 0)
    q = align_signs(q, q[:1])
    w = np.ones(q.shape[0]) if weights is None else np.asarray(weights, dtype=float)
    return quat_normalize(np.tensordot(w, q, axes=(0, 0)))


def quat_angle(a: np.ndarray, b: np.ndarray, degrees: bool = False) -> np.ndarray:
    """Rotation angle between ``a`` and ``b``: ``2 arccos |<a, b>|`` on normalised inputs."""
    dot = np.abs(np.sum(quat_normalize(a) * quat_normalize(b), axis=-1))
    angle = 2.0 * np.arccos(np.clip(dot, 0.0, 1.0))
    return np.degrees(angle) if degrees else angle


def axis_angle_quat(axis: np.ndarray, angle: np.ndarray) -> np.ndarray:
    """Quaternions turning by ``angle`` (radians, ``(...)``) about unit ``axis`` ``(..., 3)``, broadcasting."""
    axis, half = np.broadcast_arrays(np.asarray(axis, dtype=float),
                                     0.5 * np.asarray(angle, dtype=float)[..., None])
    return np.concatenate([np.cos(half[..., :1]), np.sin(half) * axis], axis=-1)


def up_axis_turn(source_up: str, target_up: str) -> np.ndarray:
    """The rotation taking world coordinates with ``source_up`` (``"y"`` or ``"z"``) up to
    world coordinates with ``target_up`` up."""
    if source_up == target_up:
        return IDENTITY.copy()
    half = np.sqrt(0.5)
    # +90 degrees about x takes y-up to z-up (y -> z, z -> -y); its inverse the other way.
    return np.array([half, half if target_up == "z" else -half, 0.0, 0.0])


def twist_angle(q: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """The signed angle (radians, in (-pi, pi]) that ``q`` turns about the unit ``axis``.

    The angle of the twist of :func:`swing_twist`; the same for ``q`` and ``-q``.
    """
    q = np.asarray(q, dtype=float)
    along = np.einsum("...i,...i->...", q[..., 1:], np.asarray(axis, dtype=float))
    angle = 2.0 * np.arctan2(along, q[..., 0])
    return np.where(angle > np.pi, angle - 2 * np.pi, np.where(angle <= -np.pi, angle + 2 * np.pi, angle))


def swing_twist(q: np.ndarray, axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(swing, twist)`` with ``q = swing * twist``: ``twist`` turns about ``axis``, ``swing`` about an axis
    perpendicular to it.

    ``axis`` is a unit vector in the frame ``q`` acts on (for a joint's local
    rotation, its bone direction in the joint's own frame), so the twist is
    applied first and leaves the bone where it is.  A half turn about a
    perpendicular axis has no defined twist; it gets the identity.
    """
    twist = axis_angle_quat(np.broadcast_to(axis, np.shape(q)[:-1] + (3,)), twist_angle(q, axis))
    return quat_multiply(q, quat_conjugate(twist)), twist


def swing_between(a: np.ndarray, b: np.ndarray, fallback_axis: np.ndarray | None = None) -> np.ndarray:
    """The shortest rotations (w-first quaternions ``(..., 4)``) taking the directions of ``a`` onto
    those of ``b`` (``(..., 3)``, any length), broadcasting; a zero vector gives the identity.

    Opposite directions have no shortest rotation: they turn half a turn about ``fallback_axis``
    made perpendicular to ``a`` (default, and where it is parallel to ``a``: some axis
    perpendicular to ``a``).
    """
    a, b = np.broadcast_arrays(np.asarray(a, dtype=float), np.asarray(b, dtype=float))
    a = a / np.maximum(np.linalg.norm(a, axis=-1, keepdims=True), np.finfo(float).tiny)
    b = b / np.maximum(np.linalg.norm(b, axis=-1, keepdims=True), np.finfo(float).tiny)
    q = np.concatenate([1.0 + np.sum(a * b, axis=-1, keepdims=True), np.cross(a, b)], axis=-1)
    opposite = q[..., 0] < 1e-9
    if np.any(opposite):
        # Any vector not parallel to a: a's components rotated, nudged off the diagonal (1, 1, 1).
        other = np.roll(a, 1, axis=-1) + [0.0, 0.0, 1e-3]
        axis = np.cross(a, other) if fallback_axis is None else \
            fallback_axis - np.sum(fallback_axis * a, axis=-1, keepdims=True) * a
        tiny = np.linalg.norm(axis, axis=-1) < 1e-6
        axis = np.where(tiny[..., None], np.cross(a, other), axis)
        half_turn = np.concatenate([np.zeros(axis.shape[:-1] + (1,)), axis], axis=-1)
        q = np.where(opposite[..., None], half_turn, q)
    return quat_normalize(q)


def nearest_rotation(matrices: np.ndarray) -> np.ndarray:
    """The rotation matrices nearest (in the Frobenius norm) to ``matrices (..., 3, 3)``.

    The rotation part of a matrix that also scales or shears (a stretched bone, a Kabsch fit's
    correlation matrix): ``U Vᵀ`` of its SVD, with the determinant correction (Kabsch) so that a
    matrix with a negative determinant (a mirrored bone) gives a rotation, never a reflection.
    """
    u, _, vt = np.linalg.svd(np.asarray(matrices, dtype=float))
    u[..., :, 2] *= np.sign(np.linalg.det(u @ vt))[..., None]
    return u @ vt


def _levi_civita(i: int, j: int) -> float:
    """The sign of ``e_i x e_j`` along the third axis (``i != j``): +1 for x, y and cyclic orders."""
    return 1.0 if j == (i + 1) % 3 else -1.0


def _three_axis_quat(cos_half: np.ndarray, sin_half: np.ndarray, axes: list[int],
                     intrinsic: bool) -> np.ndarray:
    """The product of three elementary rotations (neighbouring axes differ), in closed form.

    The same products and sums, in the same order, as the Hamilton products of
    :func:`quat_multiply` with the elementary quaternions' zero components left out:
    ``(e0 e1) e2`` for moving axes, ``e2 (e1 e0)`` for fixed ones.
    """
    first, second = (0, 1) if intrinsic else (1, 0)
    i, j, last = axes[first], axes[second], axes[2]
    ca, sa, cb, sb = cos_half[..., first], sin_half[..., first], cos_half[..., second], sin_half[..., second]
    pair = [None] * 4  # (w, x, y, z) of e_first e_second
    pair[0] = ca * cb
    pair[1 + i] = sa * cb
    pair[1 + j] = ca * sb
    pair[4 - i - j] = _levi_civita(i, j) * (sa * sb)
    c, s = cos_half[..., 2], sin_half[..., 2]
    q = np.empty(cos_half.shape[:-1] + (4,))
    q[..., 0] = pair[0] * c - pair[1 + last] * s
    q[..., 1 + last] = pair[0] * s + pair[1 + last] * c
    for m in {0, 1, 2} - {last}:
        n = 3 - m - last
        # (pair x e_last)_m for pair * e_last, (e_last x pair)_m for e_last * pair
        sign = _levi_civita(m, n) if intrinsic else -_levi_civita(m, n)
        q[..., 1 + m] = pair[1 + m] * c + sign * (pair[1 + n] * s)
    return q


def euler_to_quat(angles: np.ndarray, seq: str, degrees: bool = False) -> np.ndarray:
    """W-first quaternions of Euler angles ``(..., len(seq))``.

    ``seq`` follows scipy: lower case for fixed (extrinsic) axes, upper case
    for moving (intrinsic) axes.  A BVH channel order ``Zrotation Xrotation
    Yrotation`` is ``"ZXY"``; ASF ``dof rx ry rz`` is ``"xyz"``.
    """
    angles = np.asarray(angles, dtype=float)
    if len(seq) != angles.shape[-1] or not (seq.isupper() or seq.islower()) \
            or not set(seq.lower()) <= set("xyz"):
        raise ValueError(f"Euler sequence {seq!r} does not fit angles of shape {angles.shape}")
    half = 0.5 * (np.radians(angles) if degrees else angles)
    cos_half, sin_half = np.cos(half), np.sin(half)
    axes = ["xyz".index(axis) for axis in seq.lower()]
    if len(axes) == 3 and axes[0] != axes[1] != axes[2]:
        # Tait-Bryan and proper Euler orders: exact, and far cheaper than scipy's per-element path.
        return _three_axis_quat(cos_half, sin_half, axes, seq.isupper())
    # Other sequences: the product of the elementary rotations, one at a time.
    result = None
    for k, axis in enumerate(axes):
        elementary = np.zeros(angles.shape[:-1] + (4,))
        elementary[..., 0] = cos_half[..., k]
        elementary[..., 1 + axis] = sin_half[..., k]
        if result is None:
            result = elementary
        elif seq.isupper():
            result = quat_multiply(result, elementary)
        else:
            result = quat_multiply(elementary, result)
    return result


def quat_to_euler(q: np.ndarray, seq: str, degrees: bool = False) -> np.ndarray:
    """Euler angles ``(..., 3)`` in ``seq`` (see :func:`euler_to_quat`) of w-first quaternions."""
    q = np.asarray(q, dtype=float)
    return to_scipy(q).as_euler(seq, degrees=degrees).reshape(q.shape[:-1] + (3,))
