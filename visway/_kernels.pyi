"""Signatures of the Numba kernels in ``_kernels.py``, for mypy (it cannot see through ``njit``).

Shapes and units are in the NamedTuples' and the kernels' docstrings in ``_kernels.py``;
``n`` joints, ``N`` samples, ``B`` trajectories, ``P`` vertices, ``S`` seeds.
"""

from typing import Final, NamedTuple, TypeAlias

from visway.typing import BoolArray, FloatArray, IntArray

#: The fields of a :class:`Chain` as a plain tuple (``Chain.astuple()``).
ChainTuple: TypeAlias = tuple[FloatArray, FloatArray, IntArray, FloatArray]
#: The fields of an :class:`Intrinsics` as a plain tuple (``Intrinsics.astuple()``).
IntrinsicsTuple: TypeAlias = tuple[float, float, float, float, float, float, float, float]
#: The fields of a :class:`DlsParams` as a plain tuple (``DlsParams.astuple()``).
DlsParamsTuple: TypeAlias = tuple[FloatArray, FloatArray, FloatArray, float, int, float, float]

class Chain(NamedTuple):
    placements: FloatArray
    axes: FloatArray
    types: IntArray
    tip: FloatArray
    def astuple(self) -> ChainTuple: ...

class Intrinsics(NamedTuple):
    fx: float
    fy: float
    cx: float
    cy: float
    width: float
    height: float
    margin: float
    near: float
    def astuple(self) -> IntrinsicsTuple: ...

class IbvsParams(NamedTuple):
    lower: FloatArray
    upper: FloatArray
    gain: float
    dt: float
    max_iterations: int
    epsilon: float
    damping_max: float
    use_dls: bool
    tol_px: float
    tol_position: float
    tol_rotation: float
    stall_window: int
    stall_ratio: float
    diverge_ratio: float

class IbvsGoal(NamedTuple):
    points: FloatArray
    target_xy: FloatArray
    desired_rotation: FloatArray
    desired_position: FloatArray

class DlsParams(NamedTuple):
    lower: FloatArray
    upper: FloatArray
    window: FloatArray
    tolerance: float
    max_iterations: int
    damping: float
    max_step: float
    def astuple(self) -> DlsParamsTuple: ...

MARGIN_BLOCK: Final[int]
#: Path-parameter intervals shorter than this are not refined (advance_margin).
PATH_SHORTEST: Final[float]
#: Bisections of one advancement step (advance_margin).
PATH_BISECTIONS: Final[int]
#: A valley probe splits its step's interval at least this share of the step from either end.
PROBE_SPLIT: Final[float]
#: The Taylor step is taken this much short of the bound's root (advance_margin).
TAYLOR_SAFETY: Final[float]
#: Rounds of the Taylor step (advance_margin).
TAYLOR_ROUNDS: Final[int]
#: Newton steps for the third-order bound's first root.
CUBIC_NEWTON: Final[int]
#: The series bound's order K (Taylor coefficients below it exact, the remainder bounded).
SERIES_ORDER: Final[int]
#: Grid intervals of the series' valley search (the resolving walks' probe).
SERIES_GRID: Final[int]
#: Slots of the path kernel's cache of the points' series.
SERIES_SLOTS: Final[int]

IBVS_RUNNING: Final[int]
IBVS_CONVERGED: Final[int]
IBVS_LOCAL_MINIMUM: Final[int]
IBVS_JOINT_LIMIT: Final[int]
IBVS_TARGET_LOST: Final[int]
IBVS_DIVERGED: Final[int]
IBVS_ITERATION_CAP: Final[int]

A465_IK_NO_CANDIDATE: Final[int]
A465_IK_UNREACHABLE: Final[int]
A465_IK_NOT_CLEAN: Final[int]

# The kernels that VisibilityChecker and NumericIkSolver call also take the plain tuples.

def camera_poses(chain: Chain | ChainTuple, q: FloatArray) -> FloatArray:
    """Camera poses (N, 4, 4) in the base frame at joints ``q`` (N, n)."""

def margins_along(
    chain: Chain | ChainTuple, q: FloatArray, points: FloatArray, cam: Intrinsics | IntrinsicsTuple
) -> FloatArray:
    """Margins (N,) [px] of the vertices ``points`` (P, 3) at joints ``q`` (N, n)."""

def margins_batch(
    chain: Chain | ChainTuple, q: FloatArray, points: FloatArray, cam: Intrinsics | IntrinsicsTuple
) -> FloatArray:
    """Margins (B, N) [px] of trajectories ``q`` (B, N, n), in parallel."""

def project_along(
    chain: Chain | ChainTuple, q: FloatArray, points: FloatArray, cam: Intrinsics | IntrinsicsTuple
) -> tuple[FloatArray, FloatArray]:
    """Pixels (N, P, 2) and depths (N, P) [m] of ``points`` (P, 3) at joints ``q`` (N, n)."""

def camera_jacobian(chain: Chain, q: FloatArray) -> FloatArray:
    """Camera-frame Jacobian (6, n) at joints ``q`` (n,)."""

def dls_inverse(
    J: FloatArray, epsilon: float, damping_max: float, use_dls: bool
) -> tuple[FloatArray, float]:
    """Damped least-squares inverse (n, 6) of ``J`` (6, n) and its smallest singular value."""

def ibvs_run(
    chain: Chain, cam: Intrinsics, params: IbvsParams, goal: IbvsGoal, q0: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, int, int]:
    """Path (K, n), RMS pixel error (K,), sigma_min (K,), status and last iteration."""

def a465_ik_kernel(pose: FloatArray, out: FloatArray, params: FloatArray, check: bool) -> int:
    """A465 IK solutions of ``pose`` (4, 4) into ``out`` (8, 6): their count, or a status."""

def transform_is_clean(pose: FloatArray, ortho: float) -> bool:
    """Whether ``pose`` (4, 4) is an exact transform (see ``_a465_is_clean``)."""

def scene_points(
    chain: Chain | ChainTuple, q: FloatArray, joint: IntArray, local: FloatArray
) -> FloatArray:
    """The camera position (row 0) and joint-fixed points (rows 1..) in the base (1 + L, 3)."""

def occlusion_candidates(
    chain: Chain | ChainTuple,
    q: FloatArray,
    joint: IntArray,
    local: FloatArray,
    points: FloatArray,
    point_box: IntArray,
    static_centres: FloatArray,
    radii: FloatArray,
    occluder_box: IntArray,
    floor_z: float,
) -> tuple[FloatArray, IntArray, bool]:
    """``scene_points`` then ``sight_candidates`` for one sample: camera, pairs, floor hit."""

def sight_candidates(
    camera: FloatArray,
    points: FloatArray,
    point_box: IntArray,
    centres: FloatArray,
    radii: FloatArray,
    occluder_box: IntArray,
) -> IntArray:
    """Pairs (M, 2) of (vertex, occluder) whose sight line comes near the occluder."""

def ik_dls_runs(
    chain: Chain | ChainTuple,
    params: DlsParams | DlsParamsTuple,
    target: FloatArray,
    seeds: FloatArray,
    held: IntArray,
) -> tuple[FloatArray, FloatArray, IntArray]:
    """Final joints (S, n), pose errors (S,) and iterations (S,) of one DLS run per seed."""

def ik_distinct_rows(q: FloatArray, revolute: BoolArray, tol: float) -> IntArray:
    """Indices of the rows of ``q`` (S, n) unlike every earlier kept row."""

def taylor_step(
    chain: Chain | ChainTuple,
    points: FloatArray,
    cam: Intrinsics | IntrinsicsTuple,
    coupling: FloatArray,
    waypoints: FloatArray,
    x: float,
    floor: float,
    rest: float,
) -> float:
    """The Taylor step (second, third order) from the fraction ``x`` of ``waypoints`` (2, n)."""

def series_step(
    chain: Chain | ChainTuple,
    points: FloatArray,
    cam: Intrinsics | IntrinsicsTuple,
    coupling: FloatArray,
    waypoints: FloatArray,
    x: float,
    floor: float,
    rest: float,
) -> float:
    """The series step (exact Taylor terms, bounded remainder) from the fraction ``x``."""

def series_coefficients(
    chain: Chain | ChainTuple,
    points: FloatArray,
    cam: Intrinsics | IntrinsicsTuple,
    waypoints: FloatArray,
    x: float,
) -> FloatArray:
    """The camera-frame Taylor coefficients (P, K, 3) [m] from the fraction ``x``."""

def joint_frames(chain: Chain | ChainTuple, q: FloatArray) -> FloatArray:
    """Per sample (K, 12 + 6n): camera rotation, position; joint axes, origins (base)."""

def margin_geometry(
    chain: Chain | ChainTuple,
    q: FloatArray,
    points: FloatArray,
    cam: Intrinsics | IntrinsicsTuple,
) -> FloatArray: ...
def margin_lower(
    geometry: FloatArray,
    q: FloatArray,
    order: IntArray,
    types: IntArray,
    coupling: FloatArray,
    near: float,
) -> FloatArray: ...
def cartesian_lower(
    geometry: FloatArray,
    order: IntArray,
    trans: FloatArray,
    rot: FloatArray,
    mount: float,
    n: int,
    cam: Intrinsics | IntrinsicsTuple,
) -> FloatArray: ...
def advance_margin(
    chain: Chain | ChainTuple,
    points: FloatArray,
    cam: Intrinsics | IntrinsicsTuple,
    coupling: FloatArray,
    waypoints: FloatArray,
    move_start: FloatArray,
    move_end: FloatArray,
    spans: FloatArray,
    tolerance: float,
    resolve_minimum: bool,
    max_instants: int,
) -> tuple[FloatArray, IntArray, BoolArray, float, float, int, float, int, bool]:
    """Per segment min bound, steps, complete; checked min, established, worst, points, complete."""

def joint_linear_durations(waypoints: FloatArray, velocity: FloatArray) -> FloatArray: ...
def edge_min_margin(
    chain: Chain | ChainTuple,
    qa: FloatArray,
    qb: FloatArray,
    count: int,
    points: FloatArray,
    cam: Intrinsics | IntrinsicsTuple,
) -> float: ...
def sequential_edge_min_margin(
    chain: Chain | ChainTuple,
    qa: FloatArray,
    qb: FloatArray,
    order: IntArray,
    step: float,
    lower: FloatArray,
    upper: FloatArray,
    floor: float,
    points: FloatArray,
    cam: Intrinsics | IntrinsicsTuple,
) -> float: ...
def joint_window(
    chain: Chain | ChainTuple,
    q: FloatArray,
    joint: int,
    step: float,
    lower: float,
    upper: float,
    floor: float,
    points: FloatArray,
    cam: Intrinsics | IntrinsicsTuple,
) -> tuple[float, float]: ...
def servo_measure(
    chain: Chain | ChainTuple,
    q: FloatArray,
    points: FloatArray,
    target: FloatArray,
    cam: Intrinsics | IntrinsicsTuple,
    L: FloatArray,
    e: FloatArray,
    m: FloatArray,
    J: FloatArray,
    pose: FloatArray,
) -> tuple[float, float, bool]: ...
def path_penalty(
    chain: Chain | ChainTuple,
    waypoints: FloatArray,
    order: IntArray,
    per_leg: int,
    points: FloatArray,
    cam: Intrinsics | IntrinsicsTuple,
    want: float,
    tau: float,
    depth_safe: float,
) -> tuple[float, FloatArray]: ...
def servo_qp_terms(
    L: FloatArray,
    J: FloatArray,
    e: FloatArray,
    m: FloatArray,
    q: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    safety: FloatArray,
    sign_f: FloatArray,
    settings: tuple[float, float, float, float, float, float, float],
) -> tuple[
    FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray
]: ...

# ----------------------------------------------------------------- Cartesian lines
CARTESIAN_TRACKED: Final[int]
CARTESIAN_UNREACHABLE: Final[int]
CARTESIAN_BRANCH_CHANGE: Final[int]
CARTESIAN_JOINT_LIMITS: Final[int]
CARTESIAN_NOT_CLEAN: Final[int]

def cartesian_track(
    line: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
    fractions: FloatArray,
    start: FloatArray,
    start_f: float,
    fine_f: FloatArray,
    fine_q: FloatArray,
    lower: FloatArray,
    upper: FloatArray,
    ik_params: FloatArray,
    settings: FloatArray,
    out: FloatArray,
) -> tuple[int, int]:
    """Track a flange line with the A465 IK: ``(rows tracked, CARTESIAN_* status)``."""

CARTESIAN_EDGE_FAILS: Final[int]
CARTESIAN_EDGE_PYTHON: Final[int]

def cartesian_edge_margin(
    line: tuple[FloatArray, ...],
    qa: FloatArray,
    qb: FloatArray,
    grid: FloatArray,
    limits: tuple[FloatArray, ...],
    fps: float,
    ik: FloatArray,
    st: FloatArray,
    chain: Chain | ChainTuple,
    points: FloatArray,
    cam: Intrinsics | IntrinsicsTuple,
    floor: float,
) -> tuple[int, float]:
    """The edge check of a Cartesian motion: ``(0 | CARTESIAN_EDGE_*, smallest margin [px])``."""
