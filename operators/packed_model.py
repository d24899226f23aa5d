"""The motion model packed in the .blend, and the caches of what is derived from it.

A built model is packed **inside the .blend**: ``scene["motion_tensor_model"]``
holds the bytes :meth:`MotionModel.save` writes, and
``scene.motion_tensor.model_hash`` their SHA-1.  Python keeps decoded models
in a cache keyed by that hash.  Undo and redo restore the bytes and the hash
together with the sliders, so the cache never hands a slider a model that
does not belong to the scene state it sees.  Opening a .blend decodes its
model and computes its leave-one-out errors (the synthesis' estimated error)
at once (a ``load_post`` handler), so the first slider drag does not wait for
them, and a model whose bytes cannot be read is known before anyone
asks: the panel says so and every model operator reports it.

This module sits below the operators' work; it reads ``scene.motion_tensor``
and imports only :mod:`.names`.  Filling the panels from a
model is :mod:`.work.model`'s.
"""

from __future__ import annotations

import hashlib
import io

import bpy

from .names import MODEL_PROPERTY

_models: dict[str, object] = {}
_working: dict[tuple, object] = {}
#: (content hash, ranks) -> the model's leave-one-out errors (the estimated error's basis).
_leave_one_out: dict[tuple, object] = {}
#: (content hash, ranks) -> the model's classification checks (how far Analyse Clip's calls are right).
_checks: dict[tuple, object] = {}
#: Content hash -> why the packed bytes cannot be decoded.
_unreadable: dict[str, str] = {}


def model_to_bytes(model) -> bytes:
    """The bytes of the ``.npz`` file :meth:`MotionModel.save` writes."""
    buffer = io.BytesIO()
    model.save(buffer)
    return buffer.getvalue()


def model_from_bytes(data: bytes):
    """Inverse of :func:`model_to_bytes` (raises ModelFileError on foreign or damaged bytes)."""
    from ..motion_tensor.tensor.model import load_model
    return load_model(io.BytesIO(data))


def set_model_bytes(scene, data: bytes | None) -> None:
    """Pack ``data`` into ``scene`` (``None`` removes the packed model)."""
    # Measured on bpy 4.5: assigning bytes over an existing bytes ID property leaves it empty;
    # removing the old value first stores them whole.
    scene.pop(MODEL_PROPERTY, None)
    if data is not None:
        scene[MODEL_PROPERTY] = data


def store_model(scene, model) -> str:
    """Pack ``model`` into ``scene`` and cache it; returns its content hash."""
    data = model_to_bytes(model)
    digest = hashlib.sha1(data).hexdigest()
    set_model_bytes(scene, data)
    scene.motion_tensor.model_hash = digest
    _models[digest] = model
    _working.clear()  # its full-rank entry is the model itself: this one from now on
    _unreadable.pop(digest, None)
    return digest


def packed_bytes(scene) -> bytes:
    """The bytes of the model file packed in ``scene``."""
    return bytes(scene[MODEL_PROPERTY])


def has_model(scene) -> bool:
    """Whether ``scene`` holds a packed model."""
    return MODEL_PROPERTY in scene and bool(scene.motion_tensor.model_hash)


def unreadable_reason(scene) -> str:
    """Why the scene's packed model cannot be decoded ('' when it can, or was not tried yet)."""
    return _unreadable.get(scene.motion_tensor.model_hash, "") if has_model(scene) else ""


def scene_model(scene):
    """The full-rank model packed in ``scene`` (decoded once per content hash).

    Raises LookupError without a model, MotionTensorError (a ValueError) when
    its bytes cannot be read.
    """
    from ..motion_tensor.errors import ModelFileError, MotionTensorError
    digest = scene.motion_tensor.model_hash
    if digest in _models:
        return _models[digest]
    if not has_model(scene):
        raise LookupError(f"scene {scene.name!r} has no motion model: build or load one first")
    if digest not in _unreadable:
        try:
            _models[digest] = model_from_bytes(packed_bytes(scene))
            return _models[digest]
        except ModelFileError as error:
            _unreadable[digest] = error.message
    raise MotionTensorError(f"the model packed in this .blend cannot be read ({_unreadable[digest]}); "
                            "build the model again")


def scene_ranks(scene, compare: bool = False) -> dict:
    """Mode -> rank from the Model panel (or the Compare panel's ranks)."""
    return {r.name: (r.compare_rank if compare else r.rank) for r in scene.motion_tensor.mode_ranks}


def working_model(scene, ranks: dict | None = None):
    """The scene's model truncated to ``ranks`` (default: the Model panel's), cached per content hash and
    ranks (the full-rank model itself at the full ranks), so that a slider's move looks it up by the ranks."""
    ranks = scene_ranks(scene) if ranks is None else ranks
    key = (scene.motion_tensor.model_hash, tuple(sorted((m, int(r)) for m, r in ranks.items())))
    if key not in _working:
        model = scene_model(scene)
        full = model.ranks
        wanted = {m: r for m, r in key[1] if r != full.get(m)}
        if len(_working) > 32:  # ranks change with every slider drag: keep the cache small
            _working.clear()
        _working[key] = model.truncate(wanted) if wanted else model
    return _working[key]


def _per_ranks(cache: dict, scene, model, compute):
    """``compute(model)`` of the scene's ``model`` (a :func:`working_model`), kept per model and ranks."""
    key = (scene.motion_tensor.model_hash, tuple(sorted(model.ranks.items())))
    if key not in cache:
        if len(cache) > 32:  # as the working models: ranks change while dragging
            cache.clear()
        cache[key] = compute(model)
    return cache[key]


def leave_one_out_errors(scene, model):
    """:func:`motion_tensor.analysis.leave_one_out_errors` of the scene's ``model`` (a :func:`working_model`), cached.

    Computed once per model and ranks: by Build and Load Model (their first
    synthesis), on opening the .blend, on a rank change with Live on, and
    kept for every slider move after.  Raises MotionTensorError when the
    model has no mode with several entries to leave out.
    """
    from ..motion_tensor.analysis import leave_one_out_errors as computed
    return _per_ranks(_leave_one_out, scene, model, computed)


def classification_checks(scene, model):
    """:func:`motion_tensor.analysis.classification_checks` of the scene's ``model``, cached: made by the
    first Analyse Clip of a model and ranks."""
    from ..motion_tensor.analysis import classification_checks as computed
    return _per_ranks(_checks, scene, model, computed)


@bpy.app.handlers.persistent
def decode_on_load(_filepath) -> None:
    """``load_post`` handler: decode the packed models of the opened file now, not on first use."""
    from ..motion_tensor.errors import MotionTensorError
    _unreadable.clear()  # another file: its bytes may differ under the same hash
    for scene in bpy.data.scenes:
        if has_model(scene):
            try:
                leave_one_out_errors(scene, working_model(scene))
            except MotionTensorError as error:
                print(f"MotionTensor: scene {scene.name!r}: {error}")


def register():
    bpy.app.handlers.load_post.append(decode_on_load)


def unregister():
    bpy.app.handlers.load_post.remove(decode_on_load)
