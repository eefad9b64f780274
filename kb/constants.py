"""Every threshold and constant of graspkb, in one place, each with its source.

Sections belong to the subpackage that uses them; add new constants to your section
with a comment naming the equation or paper they come from. Units are SI (metres,
kilograms, seconds, radians, newtons).

Papers (``shared/papers/``): core = 003 (knowledge-based grasp synthesis),
priors = 001 (superquadric priors, hand pose), multi = 000 (multi-superquadric),
handover = 002 (bimanual handover, tactile stabilisation, cloud filtering).
"""

from __future__ import annotations

# ----------------------------------------------------------------- vocabulary
# "Alike" scales for the primitive naming rules (DESIGN.md, the 13 primitives).
SCALE_ALIKE_RATIO = 1.2

# ----------------------------------------------------------------- decomposition
# Core Eq. 6: the 7 cm and 5 cm size thresholds of major-axis segmentation.
SEGMENT_THREE_PARTS_MIN_LENGTH = 0.07  # m; length >= this: top/bottom quarters, middle half
SEGMENT_TWO_PARTS_MIN_LENGTH = 0.05  # m; 0.05 <= length < 0.07: two halves; below: `whole`
# Core Section 3.1.2: k_max = 3 clusters for GMM segmentation.
GMM_K_MAX = 3
# Convex exponent range (core Section 3.2: convex when e1, e2 < 2) and concave range.
EPS_CONVEX_BOUNDS = (0.1, 1.9)
EPS_CONCAVE_BOUNDS = (0.1, 4.0)
# Units check: an object cloud larger than this is probably in millimetres.
UNIT_WARNING_EXTENT = 3.0  # m

# ----------------------------------------------------------------- learning

# ----------------------------------------------------------------- knowledge base
# Core Eq. 29, rule of succession: chi = number of possible grasp types.
SUCCESSION_CHI_GRASPS = 33

# ----------------------------------------------------------------- synthesis

# ----------------------------------------------------------------- hand and simulation
# Core Eq. 35: Delta W_H, the distance from the wrist to the centre of the palm, along the
# hand frame's +z. Set for the Shadow-hand-sized model of synthesis/hand.py.
HAND_WRIST_TO_PALM = 0.08  # m

# ----------------------------------------------------------------- datasets
