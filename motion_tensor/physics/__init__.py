"""Physics of a motion: anthropometric segments, centres of mass, angular momenta.

:mod:`.landmarks` recognises hips, knees, ankles, shoulders, elbows, wrists, the
neck and the head on any rig; :mod:`.anthropometry` maps de Leva's (1996) body
segments between them; :mod:`.features` computes centres of mass, their
smoothed derivatives, segment angular momenta, flight phases and the feature
matrices used for time warping; :mod:`.contacts` finds foot contacts, measures
foot skate and removes it.
"""

from .anthropometry import DE_LEVA_1996, BodyPoint, Segment, SegmentMap, segment_map
from .landmarks import BODY_SIDES, LANDMARK_NAMES, Landmarks, find_landmarks
from .contacts import (Floor, blended_contacts, cell_contacts, find_floor, fix_foot_skate, foot_contacts,
                       foot_skate)
from .features import (
    DEFAULT_BODY_MASS, DEFAULT_WINDOW, FEATURE_PRESETS, STANDARD_GRAVITY, CenterOfMass,
    center_of_mass, com_acceleration, com_velocity, feature_labels, flight_phases, foot_heights,
    motion_features, segment_angular_momenta, smooth_derivative, whole_body_angular_momentum,
)

__all__ = [
    "DE_LEVA_1996", "BodyPoint", "Segment", "SegmentMap", "segment_map",
    "BODY_SIDES", "LANDMARK_NAMES", "Landmarks", "find_landmarks",
    "DEFAULT_BODY_MASS", "DEFAULT_WINDOW", "FEATURE_PRESETS", "STANDARD_GRAVITY", "CenterOfMass",
    "center_of_mass", "com_acceleration", "com_velocity", "feature_labels", "flight_phases",
    "foot_heights", "motion_features", "segment_angular_momenta", "smooth_derivative",
    "whole_body_angular_momentum",
    "foot_contacts", "foot_skate", "fix_foot_skate", "cell_contacts", "blended_contacts",
    "Floor", "find_floor",
]
