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
# Frame check of a query (DESIGN.md: world frame, z up, the table top at z = 0): an object
# cloud whose lowest point is this far above the table, or this far below it, is probably
# in another frame (a camera's: z along the view), where the table rules and the top / side
# approaches are wrong. The bundled sensor's partial views start within 1.5 cm of it.
FRAME_WARNING_HEIGHT = 0.10  # m above z = 0
FRAME_WARNING_DEPTH = 0.02  # m below z = 0 (sensor noise on the table is millimetres)
# ... and a cloud that still holds its table: more than this share of its points within
# PLANE_DISTANCE_THRESHOLD of z = 0, spread wider than TABLE_WARNING_WIDTH (an object's bottom
# rim is a few per cent of a partial view; a coin is centimetres wide).
TABLE_WARNING_FRACTION = 0.5
TABLE_WARNING_WIDTH = 0.2  # m
# Core Section 3.1.1 (Algorithm 1): a single `whole` part marks "the points around the
# centroid" as its graspable region; we take the central band of the major axis whose width
# is the middle boundary B_m of Eq. 7 (half the length), i.e. |P^a - c^a| <= length / 4.
WHOLE_GRASPABLE_FRACTION = 0.5  # of the major-axis length, centred on the centroid
# Which end of a lying object is `top` (segmentation.wider_end): the paper names the slabs
# along the major axis by the world's up, which a lying object's horizontal axis does not
# have, so its top would be whichever end its yaw puts on the axis' positive side. An
# object counts as lying when its height is at most this fraction of its length; its
# wider end (the lateral spread of the end quarter along its long horizontal axis) is
# then `bottom`, like a standing object's base, when it is at least END_WIDTH_RATIO times
# the other end's (on the bundled clouds: hammer 3.1-3.7, screwdriver 3.0-4.3, ladle
# 5.6-8.3; banana and nunchuck 1.2-1.5 stay undecided, named as before).
LYING_MAX_HEIGHT_RATIO = 0.5
END_WIDTH_RATIO = 2.0
END_WIDTH_MAX_POINTS = 2048  # an even subset is enough for two spreads
# Eq. 2 leaves ties between axis magnitudes open; magnitudes within this are equal and the
# tie goes to z (the vertical), then x, then y.
MAJOR_AXIS_TIE_TOL = 1e-9  # m
# A PCA major axis within this angle of world z counts as vertical (ObjectModel.vertical).
VERTICAL_MAX_ANGLE = 0.5235987755982988  # rad (30 deg)
# Core Section 3.1.2 / Algorithm 2: EM convergence threshold delta on the mean
# log-likelihood (scikit-learn's `tol`, its default), and the seeded subsample size the
# mixture is fitted on for large clouds (all points are then labelled).
GMM_TOL = 1e-3
GMM_MAX_FIT_POINTS = 4000
GMM_MAX_ITER = 100
# Superquadric fit (core Eq. 19): at most this many points (seeded subsample), 300 as in the
# priors paper's ref. [2]; with a shape prior 50 are enough (priors paper Section VI).
SQ_MAX_POINTS = 300
SQ_MAX_POINTS_PRIOR = 50
# The final radial refinement uses up to this many points (noise-limited accuracy).
SQ_REFINE_POINTS = 1000
SQ_REFINE_NFEV = 15  # its iteration cap (it starts at the multi-start search's leader)
# ... and the search's two runners-up too, in the same batch (3 = leader + two): the lower
# radial cost wins (the can's middle slice in benchmarks/query.py: rounded_box -> cylinder).
SQ_RADIAL_CANDIDATES = 3
# ... raced for this many iterations, then only the lowest radial cost goes on (the big
# differences show by then; query benchmark: decompose -10 ms, same superquadric_fit IoUs).
SQ_RADIAL_RACE_NFEV = 5
# The solver's per-point work (logs, exps, Jacobian entries) in float32, about twice as
# fast; residuals, costs and the 11 x 11 normal equations stay float64 (superquadric_fit
# benchmark: the same IoUs to 1e-4; fits resolve radial distances to ~1e-6 of the size).
SQ_FLOAT32 = True
# Fewer points than this and a part is kept but not fitted (11 parameters need > 11).
SQ_MIN_POINTS = 20
# Priors paper Eq. 4: prototype exponents (e1, e2) per shape class and the lower/upper
# deltas around them. Delta_l = 0 and Delta_u = 0.4 are the values of its Fig. 3(b) for the
# box; the sphere gets a symmetric band (it may soften or sharpen under noise).
SQ_PRIOR_EPS = {"cylinder": (0.1, 1.0), "box": (0.1, 0.1), "sphere": (1.0, 1.0)}
SQ_PRIOR_DELTA_LOWER = {"cylinder": (0.0, 0.2), "box": (0.0, 0.0), "sphere": (0.2, 0.2)}
SQ_PRIOR_DELTA_UPPER = {"cylinder": (0.4, 0.2), "box": (0.4, 0.4), "sphere": (0.2, 0.2)}
# Numerical floor for |x| / a in the inside-outside function (avoids 0 ** negative).
SQ_COORD_FLOOR = 1e-9
# Fit schedule (batched iterations of all starts): after PROBE iterations the REFINE_STARTS
# lowest go on (7 = all: dropping two at the probe lost the right basin on some clean
# clouds), after CHALLENGER more only the lowest (fewer = faster, more = safer).
SQ_PROBE_NFEV = 6
SQ_REFINE_STARTS = 7
SQ_CHALLENGER_NFEV = 10
# The multi-start search runs on a seeded subsample of this many of the fit points (the
# leader then continues on all of them); 300 = all by default: 100 lost partial views in
# the benchmark (p10 IoU 0.99 -> 0.96) for ~25 % less time.
SQ_SEARCH_POINTS = 300
# ... the search stops early once a fit's RMS radial distance is below this fraction of its
# mean scale (an exact fit of clean points).
SQ_EXACT_RMS = 1e-3
# Iteration cap of the Eq. 19 fit (a sampled superquadric converges in < 30; real parts
# that no superquadric fits exactly otherwise spend hundreds on sub-millimetre gains).
SQ_MAX_NFEV = 40
# Batched Levenberg-Marquardt of the fit (decomposition.superquadric): initial Marquardt
# damping (relative to diag JtJ; 1e-3 took first steps into wrong basins on partial
# views), the damping at which a start counts as stuck, and the stopping tolerances:
# relative cost decrease of an accepted step (1e-3: real parts otherwise creep on for
# tens of iterations at < 0.1 % each), relative step size.
SQ_LM_LAMBDA0 = 0.1
SQ_LM_LAMBDA_MAX = 1e10
SQ_LM_LAMBDA_CONVERGED = 1.0  # a small cost change ends a start only below this damping
SQ_LM_FTOL = 1e-3
SQ_LM_XTOL = 1e-8
# The radial refinement stops once the points lie on the surface to this fraction of its size.
SQ_REFINE_EXACT_RMS = 1e-6
# Extent bound (priors paper IV-A: dimension bounds from the cloud's occupancy): weight of
# the one-sided penalty a_k > (1 + margin) * reach_k, in units of sqrt(n) / extent.
SQ_EXTENT_WEIGHT = 3.0
SQ_EXTENT_MARGIN = 0.1
# ... that margin shrinks to 0 along an axis where the points within this fraction of their
# reach are as wide as the shape (a flat face, the open cut of a segmented slice).
SQ_REACH_BAND = 0.05
# ... and the centre may lie at most this fraction of a scale beyond the points along its
# axis (all points on one side: an open slice fitted as the end of a longer shape). A view
# of a symmetric shape never trips it: its silhouette crosses every central plane.
SQ_EXTENT_ONE_SIDED = 0.05
# Support plane (decompose: the table top under an object standing on it): weight of the
# one-sided penalty on the solid's depth below the plane, in units of sqrt(n) / extent like
# the extent rows' (benchmarks/table_support.py, the deepest of the evaluation's 134 parts:
# 3.6 mm below the table at weight 3, 1.0 mm at 10, 0.1 mm at 30, 40.8 mm without), and
# the exponent at which its support function is taken for concave shapes
# (superquadric._support).
SQ_SUPPORT_WEIGHT = 30.0
SQ_SUPPORT_EPS_MAX = 1.9
# Outlier trimming after the fit: radial distance > median + 3 * max(MAD sigma,
# MIN_SPREAD * mean scale) is an outlier; refit while more than MIN_FRACTION are flagged.
SQ_TRIM_ROUNDS = 3
SQ_TRIM_MIN_SPREAD = 0.01
SQ_TRIM_MIN_FRACTION = 0.02
# Robust fits (loss != "linear") first drop sparse clutter with the k-NN rule of
# cleaning.remove_statistical_outliers, tighter than the cleaning defaults: a surface
# cloud's k-NN distances are narrow, so 0.5 standard deviations keeps every surface point.
SQ_OUTLIER_K = 8
SQ_OUTLIER_STD_RATIO = 0.5

# Point-cloud cleaning defaults (decomposition/cleaning.py, table.py and io/).
# Mesh files are sampled to this many surface points (area-weighted) when loaded as clouds.
MESH_SAMPLE_POINTS = 20000
# Statistical outlier removal (the PCL StatisticalOutlierRemoval form): mean distance to the
# k nearest neighbours, points beyond mean + std_ratio * std of that distance are dropped.
# k = 20 and std_ratio = 2.0 are the defaults of PCL / Open3D tutorials.
OUTLIER_K = 20
OUTLIER_STD_RATIO = 2.0
# Radius outlier removal: fewer than min_neighbors other points within radius -> dropped.
RADIUS_OUTLIER_RADIUS = 0.01  # m; about 3 voxels of a Kinect-class object cloud
RADIUS_OUTLIER_MIN_NEIGHBORS = 5
# RANSAC plane (Fischler & Bolles, core paper ref. [51], the table removal of core §5.1):
# inlier band half-width, hypotheses, and the number of points hypotheses are scored on.
PLANE_DISTANCE_THRESHOLD = 0.005  # m; Kinect-class depth noise at 1 m is ~2-4 mm
PLANE_RANSAC_ITERATIONS = 256
PLANE_RANSAC_SCORE_POINTS = 4096
PLANE_MIN_POINTS = 3  # a plane needs three non-collinear points
# Table check of `graspkb clean --remove-table / --level` (cleaning.clean_cloud): the plane
# RANSAC finds is the table under the object only if (1) in a world-frame cloud (no --level)
# its normal is within TABLE_MAX_TILT of +z (DESIGN.md: the table top is z = 0; 10 deg
# allows a roughly calibrated sensor-to-world transform); (2) of the points off the plane
# within the object's height of it (the highest point above it; a floor or legs lie farther
# down) more lie above it than below it, and at most TABLE_MAX_BELOW_FRACTION below it
# (nothing stands under a table top; counted under the object's footprint: the box, in the
# plane, of the points above it between the TABLE_FOOTPRINT_QUANTILE quantiles, so that a
# big table's sensor noise past the band does not stretch it, grown by
# TABLE_FOOTPRINT_MARGIN); (3) its inliers reach beyond that footprint on at least
# TABLE_MIN_SIDES of its four sides, each side with at least TABLE_SIDE_MIN_FRACTION of the
# inliers (a table surrounds what stands on it; an object at the table's very edge is not
# recognised: scan or crop the table around it).
# "Above" and "below" in (2) and the footprint mean clearly off the plane: farther than
# TABLE_NOISE_SIGMAS sigma of the plane's own Gaussian noise when that is wider than the band
# (cleaning._noise_margin). A 3 or 4 mm noise table puts 10 or 21 % of its points just outside
# the +-5 mm band, on both sides and all over the table, which counted as "below, under the
# object" and stretched the footprint over the table; 4 sigma leaves 3e-5 of them per side
# (about 1 of 40 000 table points). sigma comes from the points below the plane (a table's
# are its noise only): how many lie between the band and TABLE_NOISE_SIGMAS * TABLE_MAX_NOISE
# below it, per point in the band's lower half. More than noise of TABLE_MAX_NOISE (the top of
# the Kinect-class 2-4 mm above, plus room for the estimate's spread and the sensor's own
# noise) puts there is material under the plane, not noise; and a margin that leaves less
# than TABLE_CLEAR_MIN_FRACTION of the points above the band (less the noise, as much above
# as below) above it holds the object (a slice near the top of a lying one, a curved face):
# both keep the band. A plane rejected with a margin leaves its margin out of the next search
# (the noise of a large face would make the next planes).
# Measured on the bundled sensor's partial views of the 16 objects (2 instances each): with
# their table (the whole view, and cropped to 2 or 3 cm around the object; world and camera
# frame) 0 points below it and 4 sides, each with >= 1.8 % of the inliers; without a table,
# every plane found (a face, the top, a horizontal slice of a lying object) fails (1), (2)
# or (3) (with 3 sides enough, one banana's face passed (3)). With 3 mm of Gaussian noise
# added to those views, all 192 tables are found, with 4 mm 190 (the other two: RANSAC's plane
# tilted by the noise); no plane of a view without a table passes at 0, 2, 3, 4 or 5 mm.
# Without the fraction rule 6 of those planes passed, each with at most 37 % of its points
# above the margin; the tables have at least 44 % (the rule does not refuse a plane: below
# the fraction, the plain band is the margin, and a table with less noise passes on it).
TABLE_MAX_TILT = 0.17453292519943295  # rad (10 deg)
TABLE_MAX_BELOW_FRACTION = 0.05  # of the points above the plane
TABLE_FOOTPRINT_MARGIN = 0.01  # m, twice PLANE_DISTANCE_THRESHOLD
TABLE_FOOTPRINT_QUANTILE = 0.01
TABLE_MIN_SIDES = 4
TABLE_SIDE_MIN_FRACTION = 0.01  # of the plane's inliers
TABLE_NOISE_SIGMAS = 4.0
TABLE_MAX_NOISE = 0.005  # m (sigma)
TABLE_CLEAR_MIN_FRACTION = 0.5
# A noisy table's removal keeps, outside the object's footprint, only points beyond this
# multiple of its noise margin (8 sigma: a Gaussian puts 6e-16 of the table's points there,
# where 4 sigma still leaves 3e-5, a few strays metres apart on a 100 000-point table).
TABLE_STRAY_FACTOR = 2.0
# ... and when the dominant plane fails, the next ones are tried, the earlier planes' inliers
# (and noise margin) left out (a face or the top of the object can outnumber a tightly
# cropped table: on those views the table came second or third).
TABLE_PLANE_ATTEMPTS = 3
# A point set is collinear (no plane) when its 2nd principal spread (sqrt of the covariance
# eigenvalue) is below this fraction of its 1st: unit-free; 1e-6 is well above the ~1e-8
# round-off of eigenvalues computed from the covariance (1e-16 relative), and a 1 m line
# 1 um wide is a line for any sensor.
COLLINEAR_RTOL = 1e-6
# Voxel down-sampling edge for `graspkb clean` (issue 2 benchmark: 3 mm).
VOXEL_SIZE = 0.003  # m
# A voxel step that leaves fewer points than this is refused: a query needs at least 30
# (synthesis.planning.query.MIN_POINTS), and a voxel that coarse is near the object's size
# (a 10 cm mug in 3 cm voxels keeps ~60 surface points).
VOXEL_MIN_POINTS = 30
# Handover paper 002, Eq. 6.2 (saturation "hand filter"): neighbourhood radius r and threshold
# mu on RGB 0-255, the values of its Section 6.2 experiments.
SATURATION_RADIUS = 0.001  # m
SATURATION_THRESHOLD = 25.0  # RGB units, 0-255

# ----------------------------------------------------------------- learning
# Stable-grasp detection (core Section 4.4: contact points are "acquired when the tactile
# sensors are active"). The paper gives no numbers: a fingertip is in contact above 0.5 N
# (well above the noise floor of a Tekscan-class sensor), a grasp is stable when at least
# two fingers, the thumb among them, stay in contact for 0.2 s.
STABLE_FORCE_THRESHOLD = 0.5  # N
STABLE_MIN_FINGERS = 2
STABLE_MIN_DURATION = 0.2  # s, from the first to the last frame of the run
# Contacts -> parts (core Section 4.4): edge of the object occupancy grid, and the largest
# distance from a contact point to the nearest occupied voxel that still counts as touching.
CONTACT_VOXEL_SIZE = 0.005  # m
CONTACT_MAX_DISTANCE = 0.03  # m (fingertip tracker sits ~1 cm off the skin, plus noise)
# Stronger grasp-type classifier (per-class Gaussian on the Eq. 25 distances and the
# wrist-frame fingertip positions): each class covariance is shrunk towards the pooled one
# by this weight, then `GRASP_GAUSSIAN_REG` (m^2) is added to its diagonal, so a grasp type
# seen once still has a proper covariance (regularised QDA, Friedman 1989).
GRASP_GAUSSIAN_SHRINKAGE = 0.3
GRASP_GAUSSIAN_REG = 1e-5  # m^2, i.e. a 3 mm standard-deviation floor
# Fraction of subjects held out when reporting the detectors' accuracies.
HELD_OUT_SUBJECT_FRACTION = 0.3

# ----------------------------------------------------------------- knowledge base
# Core Eq. 29, rule of succession: chi = number of possible grasp types.
SUCCESSION_CHI_GRASPS = 33
# Core Section 4.3: "a heuristic rule ... biasing the ... bottom part of the object if its
# pose is in a vertical position, which decreases its probability". No value is given; the
# bottom part's prior is multiplied by this factor before the pair-table update (Eq. 23).
VERTICAL_BOTTOM_FACTOR = 0.5
# SQLite busy timeout: how long a learn/feedback waits for another writer before failing.
KB_BUSY_TIMEOUT = 5.0  # s

# ----------------------------------------------------------------- synthesis
# Core Section 5.2.1: the pre-grasp is the open hand backed off from the grasp pose along the
# approach direction (the paper gives no number; 10 cm clears the fingers of an open hand).
PREGRASP_DISTANCE = 0.10  # m
# Core Section 5.2.1 "behind the object (robotic platform point of view)": the robot stands at
# -x of the world looking along +x (DESIGN.md frames: x forward, y left, z up).
ROBOT_VIEW_DIRECTION = (1.0, 0.0, 0.0)  # world frame, unit
# Core Section 5.2.1: grasps "limited to the side position, such as adducted thumb or medium wrap".
SIDE_ONLY_GRASPS = ("g3", "g4")
# Approach term of the score: core Section 5.2.1 says the top approach is "usually the chosen one
# for simple tasks like pick-up and place"; the paper gives no numbers, these are graspkb's.
APPROACH_PRIOR = {"top": 0.5, "side": 0.5}
APPROACH_PRIOR_BY_TASK = {
    "pick_place": {"top": 0.6, "side": 0.4},
    "pick_lift": {"top": 0.5, "side": 0.5},
    "pick_pour": {"top": 0.3, "side": 0.7},  # pouring needs the opening free: side grasps
}
# Core Section 6.1 aperture rule, per grasp class, used until synthesis/hand/'s
# HandModel.max_aperture(grasp_id) is available: the widest part (m) each class can span
# (Shadow-hand-sized: power wraps up to the hand span, precision grips smaller).
MAX_APERTURE_BY_CLASS = {"power": 0.11, "intermediate": 0.07, "precision": 0.09}
# "Pinches need thin parts": two-digit grasps (one finger against the thumb, pad or side
# opposition: palmar pinch, tip pinch, inferior pincer, lateral, …) hold at most this width.
MAX_APERTURE_PINCH = 0.05  # m
# Hand volume used for the table and obstacle tests (multi paper Section 8.2, Fig. 8.9: points
# representing the hand and fingers occupancy), Shadow-hand-sized, hand frame of DESIGN.md.
# Sizes of the Shadow Dexterous Hand E (Shadow Robot Company, hand E technical
# specification): the one source of the hand's sizes; synthesis/hand builds its kinematic
# model and URDF from these entries.
HAND_PALM_WIDTH = 0.088  # m, across the palm (hand x)
HAND_PALM_LENGTH = 0.095  # m, along the hand z, centred on the palm centre (0, 0, Delta W_H)
HAND_THICKNESS = 0.022  # m, from the palm surface (y = 0) to the back of the hand (+y)
# Phalanx lengths (proximal, middle, distal) of the index, middle, ring and little fingers,
# knuckle to fingertip, and the radii of their capsules (the distal one: the fingertip pad).
HAND_PHALANX_LENGTHS = (0.045, 0.025, 0.026)  # m
HAND_PHALANX_RADII = (0.0100, 0.0095, 0.0090)  # m
HAND_FINGER_LENGTH = sum(HAND_PHALANX_LENGTHS)  # m, 0.096: straight fingers beyond the palm
# A hand point collides with another part when it lies inside that part's superquadric shrunk
# by this radial factor (F^(e1/2) < factor): parts of one object touch along their cut planes,
# so a palm on one part's surface grazes its neighbours' surfaces.
OBSTACLE_SHRINK = 0.9
# A hand point below the table plane z = 0 by more than this collides with the table.
TABLE_CLEARANCE = 0.005  # m
# Core Section 6.2 "offsets for hand pose to avoid some restrictions (table limit …)": a side
# grasp whose hand would touch the table is raised, by at most this fraction of the part's
# half-height, so the palm centre stays on the part.
TABLE_LIFT_MAX_FRACTION = 0.8
# Object identity (core Eq. 32): the most probable known object is reported, and its own task
# table used (Eq. 28), when its posterior is at least this.
OBJECT_IDENTITY_MIN_POSTERIOR = 0.5
# A part symmetric about its up axis is "round" (its fitted lateral axes are arbitrary, so the
# side approaches are taken exactly from the robot's side and front) when its cross-section
# exponent e2 is near the circle's 1 (DESIGN.md prototypes: cylinder / sphere e2 = 1, box 0.1,
# rounded box 0.5).
ROUND_SECTION_E2 = (0.75, 1.5)
# Rank pool (core Section 5.2.1): Beta(1, 1) prior on the success rate of a (primitive, grasp,
# approach, task) context; the weight is the posterior mean relative to the prior mean 0.5.
RANK_POOL_PRIOR = (1.0, 1.0)
# The rank pool's executed trials (core Section 5.2.1: "simulations were done a priori to test
# specific grasps in different hand poses and different contexts"; the paper's pool is a
# partner's Gaussian-process regressor): each trial of the same grasp type and approach adds
# its outcome with the weight k = exp(-1/2 sum ((x - x_i) / l)^2) of a squared-exponential
# kernel over these context features (m; all read off the cloud's decomposition) —
# the part's width across the grasp, its centre's height above the table, its vertical
# extent, the object's largest extent (Eq. 1) and the grasp's horizontal lever about the
# object's centroid — times the factors below for another primitive or another task.
# Length scales (m): about the variation between instances of one kind. Broader ones,
# (4, 6, 6, 20, 3) cm, predict the practice's 288 outcomes better (cross-validated
# log-likelihood per trial -0.522 leaving the trial out, -0.589 leaving its object out,
# against -0.551 / -0.663 here and -0.648 for one success rate for all) but ranked worse in
# `graspkb evaluate` (success@1 / top-5 88 / 94 % against 91 / 97 %, 16 objects x 2): the
# ranking needs the sharper memory of which contexts failed.
RANK_POOL_FEATURES = ("width", "height", "part_height", "length", "lever")
RANK_POOL_LENGTH_SCALES = (0.01, 0.015, 0.02, 0.03, 0.02)
RANK_POOL_OTHER_PRIMITIVE = 0.5
RANK_POOL_OTHER_TASK = 0.5
# ... and for a trial of the other hand: a mirror-symmetric object behaves alike for both,
# a chiral one (the bundled hammer: which instances lift differs between hands) does not.
RANK_POOL_OTHER_HAND = 0.5
# Candidates executed per practice instance (datasets.practice).
PRACTICE_TOP_K = 6
# Practice instances per object kind in the bundled default KB (datasets.default_kb).
PRACTICE_INSTANCES = 3
# Approach/fit term of the score (synthesis.ranking.aperture_fit; core Section 5.2.1: the
# approach depends on the object size and the hand kinematics): side approaches of pad and
# side opposition keep full weight on parts up to the first width and fall linearly to
# FIT_MIN at the second (m). graspkb's numbers for its Shadow-sized hand, from simulated
# outcomes by approach, opposition and width (side pad grasps of 4-8 cm parts lifted ~1 in 7).
FIT_SIDE_PAD_WIDTH = (0.035, 0.065)
FIT_MIN = 0.3
# ... and the lever term (synthesis.ranking.lever_term): 1 at the object's centroid, FIT_MIN at
# this horizontal distance of the grasped part's centre from it (m; a 20 cm lever of the weight
# is what a fingertip grip of a ladle's end could not hold in simulation).
FIT_LEVER_LENGTH = 0.2

# ----------------------------------------------------------------- hand and simulation
# Core Eq. 35: Delta W_H, the distance from the wrist to the centre of the palm, along the
# hand frame's +z. Set for the Shadow-hand-sized model of synthesis/hand/.
HAND_WRIST_TO_PALM = 0.08  # m
# Fingertip pad radius (m) of that hand, for feasibility rule 6 when synthesis.hand is absent.
FINGERTIP_RADIUS = HAND_PHALANX_RADII[2]
# pybullet contact and joint parameters of the hand (synthesis/urdf.py): rubber-like pads.
SIM_HAND_FRICTION = 1.0
SIM_SPINNING_FRICTION = 0.002
SIM_ROLLING_FRICTION = 0.0001
SIM_JOINT_DAMPING = 0.05  # N m s/rad
SIM_OBJECT_FRICTION = 0.8  # objects built from meshes / superquadrics
SIM_TABLE_FRICTION = 0.5
# The executed hand (open pre-shape) keeps this far above the table plane at the pre-grasp
# and grasp poses (m): a hand pressed on the table can neither reach nor close.
SIM_TABLE_CLEARANCE = 0.003
# Bulk density for objects built from a cloud's superquadrics or a bare mesh: household
# objects are hollow, so a quarter of water's density gives plausible masses (a mug ~ 0.35 kg).
SIM_OBJECT_DENSITY = 250.0  # kg/m^3
SIM_OBJECT_MASS_RANGE = (0.03, 1.5)  # kg, clamp for the density-based mass
# Execution (issue 7): fixed step, phases and the success rule.
SIM_TIME_STEP = 1.0 / 240.0  # s
SIM_SOLVER_ITERATIONS = 60  # contacts converge: success@1 21/23/25/24/26 of 32 at 40/50/60/70/80
SIM_APPROACH_TIME = 0.4  # s, pre-grasp -> grasp along the approach axis
SIM_CLOSE_TIME = 0.8  # s, budget for the tactile closing phase
SIM_SYNERGY_TIME = 0.5  # s, a free finger runs its whole closing synergy in this time
SIM_SETTLE_TIME = 0.15  # s of force control once every finger touches, before the lift
# ... and longer, up to SIM_SETTLE_MAX, until the grip has converged: every finger in
# contact presses at least GRIP_CONVERGED of its set-point (lifting on a half-built grip
# slid the part out of the fingers).
SIM_SETTLE_MAX = 0.5  # s
GRIP_CONVERGED = 0.9
SIM_DROP_DISTANCE = 0.02  # m below its start: the object fell, the hold is cut short
SIM_BASE_MAX_FORCE = 150.0  # N, the constraint that drives the hand's free base
SIM_POSITION_GAIN = 0.15  # pybullet joint position-control gain of the fingers
FINGER_LEVER = 0.08  # m, knuckle to fingertip contact: torque <-> fingertip force
SIM_LIFT_HEIGHT = 0.10  # m
SIM_LIFT_TIME = 0.5  # s
SIM_HOLD_TIME = 2.0  # s
SIM_SUCCESS_LIFT = 0.05  # m: the object must rise at least this much with the hand
SIM_SUCCESS_MIN_FINGERS = 2  # fingers still touching the object at the end
# Failure reasons (issue 17): the approach pushed the object farther than this (m) or tipped
# it more than this (degrees) before the fingers closed.
SIM_PUSHED_DISTANCE = 0.01
SIM_TIPPED_ANGLE = 15.0
# Criterion B (issue 17, as DexGraspNet and BODex), after criterion A's hold: an external
# force of SIM_DISTURBANCE_FORCE times the object's weight along world +x, -x, +y, -y, +z,
# -z in turn, each for SIM_DISTURBANCE_TIME; it passes if the object moves less than
# SIM_DISTURBANCE_MAX_MOVE relative to the hand during every push.
SIM_DISTURBANCE_FORCE = 1.0  # x the weight
SIM_DISTURBANCE_TIME = 1.0  # s per direction
SIM_DISTURBANCE_MAX_MOVE = 0.02  # m
# How far (m) execution may move a grasp onto its part, and a pre-grasp may lie from its
# grasp: 3x the largest alignment shift of the evaluation's candidates (0.097 m over the
# 3 561 feasible candidates of the 16 bundled objects x 3 instances) and 3x the synthesis'
# PREGRASP_DISTANCE (0.10 m). A pose farther away is of another object or frame.
SIM_MAX_POSE_OFFSET = 0.30
# Median distance (m) of a cloud's points to the superquadrics of a grasp list beyond which
# the cloud is not the one the list was computed on: 5x the largest median of the
# evaluation's partial clouds to their own fits (2.2 mm, the hammer), below the 1.9 cm of
# the bundled bottle's sample to the mug's.
SIM_CLOUD_MISMATCH = 0.01
# Tactile closing (handover paper Section 6.1.1): a finger stops closing when its normal
# force passes the contact threshold; a per-finger force controller then holds the grip at
# its set-point. Grip strength g = 2/3 f_thumb + 1/3 (f_index + f_middle) (Eq. 6.1).
TACTILE_CONTACT_THRESHOLD = 0.5  # N
GRIP_FORCE_MIN = 5.0  # N, per-finger set-point floor
GRIP_FORCE_MAX = 15.0  # N
GRIP_SAFETY = 2.5  # set-points carry this multiple of the weight over the friction cone
SIM_GUARDED_TORQUE = 0.12  # N m per joint while closing before contact (a compliant close)
FORCE_KI = 0.4  # N m / (N s), integral gain of the per-finger force loop on motor torque
FORCE_KP = 0.004  # N m / N, its proportional gain
# Slip reflex of the high-level stabiliser: every SLIP_CHECK_STEPS during lift and hold, a
# part that moved more than SLIP_REFLEX_DISTANCE in the hand multiplies the set-points.
SLIP_CHECK_STEPS = 12  # 20 Hz at the 240 Hz step
SLIP_REFLEX_DISTANCE = 0.002  # m per check (4 cm/s)
SLIP_REFLEX_GAIN = 1.3

# ----------------------------------------------------------------- datasets
# Virtual depth sensor (datasets/sensor.py). Structured-light noise after Khoshelham &
# Elberink, Sensors 12(2):1437-1454, 2012: depth Z = 1 / (c0 + c1 d) with c1 = m / (f b)
# = 2.85e-3 1/m (their calibration); disparity noise 1/2 unit gives sigma_Z = 1.425e-3 Z^2
# (their Eq. 11), and the depth resolution is one disparity unit, c1 Z^2.
KINECT_DISPARITY_COEF = 2.85e-3  # 1/m
KINECT_DISPARITY_SIGMA = 0.5  # normalised disparity units
KINECT_MAX_INCIDENCE = 1.396  # rad (80 deg): no return at more grazing incidence
SENSOR_DEFAULT_OFFSET = (-0.6, 0.0, 0.4)  # m: default camera, in front (-x) and above
SENSOR_ROI_FILL = 0.9  # the default field of view frames the object's bounding sphere
