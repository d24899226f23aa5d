"""MotionTensor: multilinear (tensor) models of motion-capture data.

An implementation of Krüger, Tautges, Müller & Weber, "Multi-Mode Tensor
Representation of Motion Data", Journal of Virtual Reality and Broadcasting
5(5), 2008.  Pure numpy + scipy; the Blender layer lives outside this package.
"""

from .errors import (
    FileWriteError, MocapFormatError, MocapFormatWarning, ModelFileError, MotionTensorError,
)
from .files import atomic_write
from .skeleton import Motion, Skeleton
from .formats.bvh import read_bvh, save_bvh
from .formats import (
    FORMATS, FileFormat, SkeletonCache, clip_file_filter, format_of, load, load_many, read_amc,
    read_asf, skeleton_file_filter,
)
from .warping import align_motions, cost_matrix, dtw_path, multiscale_dtw_path, warp_to_reference
from .preprocess import (Glitch, Timing, find_glitches, normalize_root, orientation_filter, preprocess, repair_glitches,
                         resample)
from .glitches import repair_report
from .physics import (
    Floor, blended_contacts, cell_contacts, center_of_mass, com_acceleration, find_floor, find_landmarks,
    fix_foot_skate, flight_phases, foot_contacts, foot_skate, motion_features, segment_angular_momenta,
    segment_map, whole_body_angular_momentum,
)
from .retarget import BoneMap, bone_map, find_bone_map, floor_on_target, load_bone_map, retarget, save_bone_map
from .root_motion import ROOT_MOTION_MODES, RootMotion, root_motion
from .batch import BatchItem, retarget_files
from .tensor import (
    MotionModel, MotionTensor, TakeSelection, blended_timing, build_report, build_tensor, choose_takes, e_mot,
    e_total, hosvd, load_model, memory_percent, pca_baseline, retime, source_frames,
)
from .synthetic import synthetic_motions
from .quality import MotionQuality, motion_quality, toe_contacts
from .ratings import (
    RATING_SCALE, RatingSession, analyse_ratings, import_ratings, load_session, model_clips,
    parse_rank_settings, rating_session, read_rating_sheet, read_ratings_csv, session_rows, key_path,
    write_rating_sheet, write_ratings_analysis, write_ratings_csv,
)

from .analysis import (Classification, ClassificationChecks, classification_checks, classify, confidence,
                       leave_one_out_errors, project, transfer)

__version__ = "0.1.0"

__all__ = [
    "MocapFormatError", "ModelFileError", "MotionTensorError", "FileWriteError", "MocapFormatWarning",
    "atomic_write",
    "Motion", "Skeleton",
    "read_bvh", "save_bvh",
    "load", "load_many", "read_asf", "read_amc",
    "FORMATS", "FileFormat", "format_of", "clip_file_filter", "skeleton_file_filter", "SkeletonCache",
    "cost_matrix", "dtw_path", "multiscale_dtw_path", "warp_to_reference", "align_motions",
    "orientation_filter", "normalize_root", "resample", "preprocess", "Timing", "Glitch", "find_glitches",
    "repair_glitches", "repair_report",
    "segment_map", "center_of_mass", "com_acceleration", "segment_angular_momenta",
    "whole_body_angular_momentum", "motion_features", "flight_phases",
    "find_landmarks", "foot_contacts", "foot_skate", "fix_foot_skate", "cell_contacts", "blended_contacts",
    "Floor", "find_floor", "toe_contacts",
    "BoneMap", "find_bone_map", "bone_map", "save_bone_map", "load_bone_map", "retarget", "floor_on_target",
    "root_motion", "RootMotion", "ROOT_MOTION_MODES", "retarget_files", "BatchItem",
    "build_tensor", "build_report", "choose_takes", "TakeSelection", "MotionTensor", "hosvd", "MotionModel",
    "load_model", "memory_percent",
    "e_mot", "e_total", "pca_baseline", "synthetic_motions", "motion_quality", "MotionQuality",
    "RATING_SCALE", "parse_rank_settings", "rating_session", "model_clips", "RatingSession", "load_session",
    "session_rows", "write_ratings_csv", "read_ratings_csv", "key_path", "write_rating_sheet",
    "read_rating_sheet", "import_ratings", "analyse_ratings",
    "write_ratings_analysis",
    "project", "classify", "Classification", "ClassificationChecks", "classification_checks", "transfer",
    "blended_timing", "retime", "source_frames",
    "confidence", "leave_one_out_errors",
]
