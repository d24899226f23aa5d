"""The multilinear motion model: tensor construction, N-mode SVD, model, metrics, forward timing.

Krüger, Tautges, Müller & Weber, "Multi-Mode Tensor Representation of Motion
Data", JVRB 5(5), 2008, §2 and §4.3-4.6.
"""

from .build import build_report, build_tensor
from .motion_tensor import MotionTensor, Preparation
from .decomposition import fold, hooi, hosvd, mode_dot, multi_mode_dot, unfold
from .imputation import impute_missing
from .metrics import (e_mot, e_total, euler_error, memory_percent, pca_baseline, per_frame_error,
                      per_joint_error)
from .model import MotionModel, load_model
from .takes import TAKE_CHOICES, TakeSelection, choose_takes
from .timing import TIMING_STRETCH, blended_timing, retime, source_frames, source_times

__all__ = [
    "MotionTensor", "Preparation", "build_tensor", "build_report", "fold", "hooi", "hosvd", "impute_missing", "mode_dot",
    "multi_mode_dot", "unfold", "e_mot", "e_total", "euler_error", "memory_percent",
    "pca_baseline", "per_frame_error", "per_joint_error", "MotionModel", "load_model",
    "TAKE_CHOICES", "TakeSelection", "choose_takes",
    "TIMING_STRETCH", "blended_timing", "retime", "source_frames", "source_times",
]
