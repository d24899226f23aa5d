"""Running a motion model backwards: projecting new clips, classifying them, style transfer, reliability.

A :class:`~motion_tensor.tensor.MotionModel` synthesises a motion from one
weight vector per natural mode.  Here a new clip is prepared exactly as the
tensor's clips were (:mod:`.preparation`: orientation filter, time warp onto
the model's reference, root normalisation, the tensor's rate and frame
count) and the weights that synthesise it best are estimated
(:func:`project`, :mod:`.projection`); the nearest label per mode classifies
it (:func:`classify`, checked on the model's own takes by
:func:`classification_checks`, :mod:`.classification`); replacing some
modes' weights and undoing the clip's time warp transfers it to another
style or actor (:func:`transfer`, :mod:`.transfer`).  :func:`confidence`
estimates a synthesis' error per frame from leave-one-out errors
(:func:`leave_one_out_errors`, :mod:`.reliability`), and :func:`add` folds a
new clip into a model without warping the others again (:mod:`.incremental`).

Every function takes the model (or its tensor) as its first argument: this
package sits above :mod:`motion_tensor.tensor`, which imports nothing from
it.  Forward timing (:func:`blended_timing`, :func:`retime`,
:func:`source_frames`) is the model's own (:mod:`motion_tensor.tensor.timing`)
and stays importable from here.

Examples
--------
>>> from motion_tensor.synthetic import synthetic_motions
>>> from motion_tensor.tensor import MotionModel, build_tensor
>>> clips = synthetic_motions(n_actors=3, n_styles=2, n_repetitions=2)
>>> model = MotionModel(build_tensor(clips, align=None))
>>> clip = model.tensor.motion({"actor": "A2", "style": "deposit", "repetition": 1})
>>> weights = project(model, clip)
>>> round(weights["actor"]["A2"], 6), round(weights["style"]["deposit"], 6)
(1.0, 1.0)
>>> dict(classify(model, clip))
{'actor': 'A2', 'style': 'deposit', 'repetition': 1}
"""

from ..tensor.timing import TIMING_STRETCH, blended_timing, retime, source_frames, source_times
from .classification import CLASSIFY_BY, Classification, ClassificationChecks, classification_checks, classify
from .incremental import add
from .preparation import prepare_clip
from .projection import PROJECTION_METHODS, project, projected_weights
from .reliability import confidence, leave_one_out_errors
from .transfer import transfer

__all__ = ["source_times", "prepare_clip", "projected_weights", "project", "classify",
           "Classification", "ClassificationChecks", "classification_checks", "transfer", "blended_timing",
           "retime", "source_frames", "TIMING_STRETCH", "leave_one_out_errors", "confidence", "add",
           "PROJECTION_METHODS", "CLASSIFY_BY"]
