"""Type stubs of ``griprace._core``, the Rust extension of GripRace (hand-written).

Numeric convention: every method taking ``s``, ``n``, ``x`` … accepts Python numbers, numpy
scalars or array-likes of any shape; the inputs of one call are broadcast together. When every
input is 0-d the results are Python floats, otherwise float64 arrays of the broadcast shape.
NaN or infinite inputs raise ``ValueError``. Errors from the core map to ``FileNotFoundError``
(missing file), ``OSError`` (other I/O failures) and ``ValueError`` (malformed files, naming the
file and the line, and invalid arguments).
"""

from collections.abc import Callable, Mapping, Sequence
from os import PathLike
from typing import Any, Literal, TypedDict, final, overload

import numpy as np
import numpy.typing as npt

__all__ = [
    "__version__",
    "Track",
    "GripMap",
    "RaceEnvCore",
    "RaceEnvBatchCore",
    "ScenarioCore",
    "SuiteCore",
    "suite_aggregate",
    "suite_compare",
    "builtin_suites",
    "builtin_drivers",
    "builtin_scenarios",
    "scenario_info",
    "tasks",
    "builtin_tracks",
    "render_png",
    "load_gg",
    "generate_gg",
    "optimize_raceline",
    "bench_planner",
    "feature_columns",
    "interrupt",
    "FEATURE_SCHEMA_VERSION",
    "THETA_MIN",
    "THETA_MAX",
]

__version__: str
THETA_MIN: float
"""Smallest valid θ (inclusive)."""
THETA_MAX: float
"""Largest valid θ (inclusive)."""

_F64 = npt.NDArray[np.float64]
_Num = float | int | np.floating | np.integer
_ArrayLike = npt.ArrayLike
_Path = str | PathLike[str]
TrackFormat = Literal["tum3d", "tum_bounds", "racetrack_db", "procedural"]

class Zone(TypedDict):
    """A rectangle of the Frenet plane with its own θ (see ``GripMap.with_zones``)."""

    s_start: float
    s_end: float
    n_min: float
    n_max: float
    value: float
    soft: float

class MemoryReport(TypedDict):
    """Memory of a GripMap against Cartesian friction maps of the same resolution."""

    cell_size_m: float
    frenet_cells: int
    frenet_bytes: int
    cartesian_bbox_cells: int
    cartesian_bbox_bytes: int
    cartesian_track_cells: int
    cartesian_track_bytes: int
    saving_vs_bbox: float
    saving_vs_track: float

def builtin_tracks() -> list[str]:
    """Names of the built-in tracks (at least ``"lvms_oval"`` and ``"road_course"``)."""

def load_gg(dir: _Path, *, repair: bool = False) -> dict[str, Any]:
    """Loads the eight velocity-frame g-g-g-v tables (``.npy``) of ``dir``: a dict with ``v``
    (nv,), ``g`` (ng,), ``alpha`` (na,), ``rho`` (nv, ng, na), ``ax_max``, ``ax_min``,
    ``ay_max``, ``p`` (nv, ng) and ``repairs`` (a list of ``(iv, ig, field, old, new, reason)``
    when ``repair`` is set: the known a_x,max outliers of the shipped AV21 tables, fixed)."""

def generate_gg(
    *,
    vehicle: _Path | None = None,
    out_dir: _Path | None = None,
    v: Sequence[float] | None = None,
    g: Sequence[float] | None = None,
    n_alpha: int = 250,
    theta: float = 1.0,
    threads: int | None = None,
    reference: _Path | None = None,
) -> dict[str, Any]:
    """Generates the g-g-g-v tables of a vehicle (TOML parameter file; default the embedded
    Dallara AV21) on the grid ``v`` × ``g`` × ``n_alpha`` (default: the shipped 20 × 20 × 250
    grid), in parallel. Returns the tables as :func:`load_gg` does, plus ``failed`` (rays that
    did not converge) and ``seconds``; writes them to ``out_dir`` as ``.npy`` when given;
    with ``reference`` (a table directory on the same grid) also ``rms_rel``, ``worst_rel`` and
    ``worst_cell`` of ρ."""

def optimize_raceline(
    track: Track,
    gg: _Path | None = None,
    gripmap: GripMap | None = None,
    *,
    vehicle: _Path | None = None,
    ds: float = 2.0,
    gg_margin: float = 0.1,
    safety_margin: float = 0.5,
    v_max: float | None = None,
    fixed_path: float | npt.ArrayLike | None = None,
    start: Mapping[str, npt.ArrayLike] | None = None,
    max_iter: int = 3000,
    tol: float = 1e-6,
    out: _Path | None = None,
    verbose: int = 0,
) -> dict[str, Any]:
    """The minimum-lap-time raceline of ``track`` under the g-g-g-v tables in directory ``gg``
    (``None``: the embedded AV21's generated tables, as scenarios use) and the belief
    ``gripmap`` (θ ≡ 1 without), on the grid ``s_k = k·L/N``, N = ⌈L/ds⌉.
    With ``fixed_path`` (a lateral offset, scalar or one per node) only the forward–backward
    speed profile along that path. Returns the columns ``s, v, n, chi, ax, ay, jx, jy, t``
    (numpy arrays) and ``lap_time_s``, ``status`` (``optimal``, ``acceptable``,
    ``fixed_path``), ``iterations``, ``solve_time_s``, ``max_violation``; writes the reference
    CSV to ``out`` when given. A failed or infeasible solve raises ``ValueError``. ``verbose``
    (0…12) prints the solver's iteration log. ``start`` (a mapping with arrays ``s`` and
    ``n``, e.g. an earlier result on the same track, any node spacing) starts the OCP from that
    lateral path instead of the band centre."""

def interrupt() -> None:
    """Asks every running long call (scenario runs, sessions, the raceline solve, the g-g-g-v
    generation, the planner benchmark) to stop at its next check, as Ctrl-C on the main thread
    does; they raise ``KeyboardInterrupt``. For thread pools whose workers run long calls."""

def bench_planner(
    track: Track,
    gg: _Path,
    *,
    raceline: _Path | None = None,
    rounds: int = 21,
    per_round: int = 10,
) -> dict[str, Any]:
    """Times one cycle of the sampling planner (1200 candidates × 30 points, one opponent) on
    ``track`` with the belief GripMap look-ups and without them, interleaved (``rounds``
    alternations of ``per_round`` cycles, medians; the overhead is the median ratio of paired
    rounds; on a worker thread, Ctrl-C stops it). The racing line is the
    reference CSV ``raceline`` or, without it, the fixed-path speed profile along the centre line
    under the tables in ``gg``. Returns ``cycle_ms_with_gripmap``, ``cycle_ms_without_gripmap``,
    ``overhead_ratio`` (with/without, median of the rounds), ``candidates``, ``points``,
    ``cycles``."""

def render_png(
    track: Track,
    gripmap: GripMap | None,
    path: _Path,
    width: int = 1200,
    height: int = 900,
    channel: int = 0,
    theta_range: tuple[float, float] | None = None,
) -> None:
    """Renders a top-down picture of ``track`` (coloured by ``gripmap``'s θ when given) to a
    PNG file of ``width`` × ``height`` pixels. ``theta_range`` fixes the colour scale (default:
    the map's own range)."""

@final
class Track:
    """A closed 3D ribbon track: reference line with yaw θ, pitch μ and banking φ, signed edges
    ``w_right < 0 < w_left`` and Frenet coordinates (s along the line, n to the left, h along
    the surface normal). Immutable; cheap to share."""

    @staticmethod
    def from_file(path: _Path, format: TrackFormat | None = None) -> Track:
        """Loads a track file. ``format`` is detected from the file when None.

        Raises FileNotFoundError for a missing file and ValueError (naming the file and the
        line) for a malformed one: missing column, non-finite value, non-closed ribbon,
        non-monotonic s, zero width…"""
    def smoothed(self, length_m: float) -> Track:
        """This track with its reference line smoothed over ``length_m`` metres (a periodic
        cubic smoothing spline; the edges stay where they are, within centimetres): for noisy
        surveyed centre lines whose tight corners make the Frenet frame degenerate. ValueError
        for a non-positive length or one that pulls the line off the road."""

    @staticmethod
    def builtin(name: str) -> Track:
        """A built-in track by name (see ``builtin_tracks()``); ValueError for an unknown name."""

    @property
    def name(self) -> str:
        """The track's name."""
    @property
    def length(self) -> float:
        """Lap length [m]."""
    @property
    def n_nodes(self) -> int:
        """Number of node rows, including the closing row (which repeats row 0)."""
    @property
    def n_segments(self) -> int:
        """Number of segments, ``n_nodes - 1``."""
    @property
    def max_half_width(self) -> float:
        """``max(w_left, -w_right)`` over all nodes [m]; the default GripMap ``w_max``."""

    @overload
    def sample(self, s: _Num) -> dict[str, float]:
        """Every interpolated quantity at ``s`` (wrapped into the lap): keys ``s, x, y, z,
        theta, mu, phi, dtheta, dmu, dphi, w_right, w_left, omega_x, omega_y, omega_z,
        domega_x, domega_y, domega_z`` plus ``width`` (= w_left − w_right), ``curvature``
        (= omega_z) and ``banking`` (= phi)."""
    @overload
    def sample(self, s: _ArrayLike) -> dict[str, _F64]: ...
    @overload
    def to_world(self, s: _Num, n: _Num, h: _Num | None = None) -> tuple[float, float, float]:
        """Frenet (s, n, h) → world (x, y, z) = p(s) + n·n̂(s) + h·b(s); inputs broadcast."""
    @overload
    def to_world(
        self, s: _ArrayLike, n: _ArrayLike, h: _ArrayLike | None = None
    ) -> tuple[_F64, _F64, _F64]: ...
    @overload
    def to_frenet(
        self, x: _Num, y: _Num, z: _Num, s_guess: _Num | None = None
    ) -> tuple[float, float, float]:
        """World (x, y, z) → Frenet (s, n, h). Without ``s_guess`` the first point is
        projected globally and each later point (C order) is warm-started from the previous
        point's s, so ordered trajectories are fast; with ``s_guess`` each point starts from
        its own guess. Far from the guess the search falls back to the global projection."""
    @overload
    def to_frenet(
        self, x: _ArrayLike, y: _ArrayLike, z: _ArrayLike, s_guess: _ArrayLike | None = None
    ) -> tuple[_F64, _F64, _F64]: ...
    @overload
    def edges(self, s: _Num, margin: float = 0.0) -> tuple[_F64, _F64]:
        """World points of the (left, right) edges at ``s``, moved inwards by ``margin`` [m]:
        two float64 arrays of shape ``s.shape + (3,)`` (shape ``(3,)`` for a scalar s)."""
    @overload
    def edges(self, s: _ArrayLike, margin: float = 0.0) -> tuple[_F64, _F64]: ...
    @overload
    def width(self, s: _Num) -> float:
        """Track width ``w_left − w_right`` at ``s`` [m]."""
    @overload
    def width(self, s: _ArrayLike) -> _F64: ...
    def nodes(self) -> dict[str, _F64]:
        """The node table: 15 float64 arrays of length ``n_nodes`` with keys ``s, x, y, z,
        theta, mu, phi, dtheta, dmu, dphi, w_right, w_left, omega_x, omega_y, omega_z`` (the
        TUM column order; s starts at 0, theta is unwrapped)."""

@final
class GripMap:
    """A dense Frenet grid of grip scaling factors θ over a track.

    The grid has ``s_dim`` cells along ``[0, s_max)`` (periodic, ``s_max`` = lap length) and
    ``2·n_dim`` across ``[-w_max, w_max)``: ``ds = s_max/s_dim``, ``dn = w_max/n_dim``. Cell
    ``(i, j)`` covers ``[i·ds, (i+1)·ds) × [-w_max + j·dn, -w_max + (j+1)·dn)``. Valid θ lie in
    ``[THETA_MIN, THETA_MAX]``. Immutable: builders and ``with_zones`` return new maps."""

    @staticmethod
    def uniform(
        track: Track, s_dim: int, n_dim: int, theta: float = 1.0, w_max: float | None = None
    ) -> GripMap:
        """θ ≡ ``theta``. ``w_max`` defaults to ``track.max_half_width``."""

    @staticmethod
    def from_array(
        track: Track,
        theta: _ArrayLike,
        w_max: float | None = None,
        channels: Sequence[str] | None = None,
    ) -> GripMap:
        """A map from θ values of shape ``(s_dim, 2·n_dim)`` or ``(C, s_dim, 2·n_dim)``;
        ``channels`` names the C channels (default ``["theta"]``, or ``theta_0 …``). Wrong
        shape, NaN or out-of-range values raise ValueError."""

    @staticmethod
    def from_function(
        track: Track,
        s_dim: int,
        n_dim: int,
        fn: Callable[[_F64, _F64], _ArrayLike],
        w_max: float | None = None,
    ) -> GripMap:
        """A map from ``fn(s, n)``, called once with the cell-centre coordinates as two arrays
        of shape ``(s_dim, 2·n_dim)``; it must return an array of that shape."""

    @staticmethod
    def plateau(
        track: Track,
        s_dim: int,
        n_dim: int,
        *,
        half_width: float,
        falloff: float,
        n_ref: float | tuple[_ArrayLike, _ArrayLike] | None = None,
        peak: float = 1.0,
        floor: float = 0.65,
        w_max: float | None = None,
    ) -> GripMap:
        """The paper's Las Vegas ground truth: at each cell centre, with
        ``d = |n − n_ref(s)|``, θ = ``peak`` for ``d ≤ half_width``, ``floor`` for
        ``d ≥ half_width + falloff`` and linear in between. ``n_ref`` is a constant (``None``:
        0, the reference line) or a periodic piecewise-linear line given by knots ``(s, n)``
        (s strictly increasing in ``[0, length)``)."""

    @staticmethod
    def random_field(
        track: Track,
        s_dim: int,
        n_dim: int,
        *,
        seed: int,
        corr_length: float,
        mean: float = 0.85,
        std: float = 0.08,
        min: float = 0.5,
        max: float = 1.0,
        w_max: float | None = None,
    ) -> GripMap:
        """A smooth Gaussian random field (Gaussian correlation of length ``corr_length`` [m],
        periodic in s), ``mean + std·f`` clipped to ``[min, max]``. The same seed gives a
        bit-identical map."""

    def with_zones(self, zones: Sequence[Zone]) -> GripMap:
        """A new map with rectangular zones blended in, in order. Each zone is a dict with
        exactly the keys ``s_start, s_end, n_min, n_max, value, soft`` (unknown or missing keys
        raise ValueError). ``s_start > s_end`` wraps over the seam; ``soft`` [m] is the width of
        the smoothstep edges (0: hard edges)."""

    @overload
    def lookup(self, s: _Num, n: _Num, channel: int = 0) -> float:
        """The paper's O(1) look-up: θ of the cell containing (s, n), with
        ``i = ⌊wrap(s)/ds⌋``, ``j = ⌊(n + w_max)/dn⌋``, both clipped to the grid (points
        beyond the band take the outermost cell)."""
    @overload
    def lookup(self, s: _ArrayLike, n: _ArrayLike, channel: int = 0) -> _F64: ...
    @overload
    def lookup_smooth(self, s: _Num, n: _Num) -> float:
        """Bilinear interpolation between cell centres (channel 0): continuous, periodic in s,
        held constant in n beyond the outermost centres."""
    @overload
    def lookup_smooth(self, s: _ArrayLike, n: _ArrayLike) -> _F64: ...
    @overload
    def lookup_smooth_grad(self, s: _Num, n: _Num) -> tuple[float, float, float]:
        """``(θ, ∂θ/∂s, ∂θ/∂n)`` of ``lookup_smooth``; ∂θ/∂n = 0 where n is clamped."""
    @overload
    def lookup_smooth_grad(self, s: _ArrayLike, n: _ArrayLike) -> tuple[_F64, _F64, _F64]: ...
    @property
    def theta(self) -> _F64:
        """A copy of θ: shape ``(s_dim, 2·n_dim)``, or ``(C, s_dim, 2·n_dim)`` when C > 1."""
    @property
    def s_dim(self) -> int:
        """Cells along s."""
    @property
    def n_dim(self) -> int:
        """Cells on each side of the reference line (``2·n_dim`` across)."""
    @property
    def ds(self) -> float:
        """Cell length along s, ``s_max / s_dim`` [m]."""
    @property
    def dn(self) -> float:
        """Cell width across, ``w_max / n_dim`` [m]."""
    @property
    def w_max(self) -> float:
        """Half-width of the lateral band [m]."""
    @property
    def s_max(self) -> float:
        """Length covered along s (the lap length of the track) [m]."""
    @property
    def channels(self) -> list[str]:
        """Channel names."""
    @property
    def n_channels(self) -> int:
        """Number of channels."""
    @property
    def track_name(self) -> str:
        """Name of the track the map was built for."""

    def save(self, path: _Path) -> None:
        """Writes the map as self-describing JSON (``load`` gives it back bit-exactly)."""

    @staticmethod
    def load(path: _Path, track: Track | None = None) -> GripMap:
        """Reads a map written by ``save``. With ``track``, checks that ``s_max`` matches the
        track length (ValueError otherwise)."""

    def memory_report(self, track: Track) -> MemoryReport:
        """Bytes of this map against Cartesian maps with square cells of side ``√(ds·dn)``:
        a dense bounding-box raster and covered-cells-only storage with a k-d tree;
        ``saving_* = 1 − frenet_bytes / cartesian_bytes``."""

    def render_png(
        self,
        track: Track,
        path: _Path,
        width: int = 1200,
        height: int = 900,
        channel: int = 0,
        theta_range: tuple[float, float] | None = None,
    ) -> None:
        """Renders ``track`` coloured by θ of ``channel`` to a PNG file (see ``render_png``)."""

@final
class RaceEnvCore:
    """One GripRace race: the first ``n_controlled`` cars driven by the caller, the others by
    the built-in planner agents (the engine of ``GripRaceEnv`` and ``GripRaceParallelEnv``).

    ``config_json`` is a JSON object of options (every key optional; see ``griprace.env`` for
    the list and the defaults). Unknown keys or bad values raise ``ValueError`` naming the key,
    a missing track or map file ``FileNotFoundError``. ``n_controlled`` lies in ``[1, n_cars]``."""

    def __new__(cls, config_json: str, n_controlled: int) -> RaceEnvCore: ...
    @property
    def obs_names(self) -> list[str]:
        """Names of one car's observation floats, in order (``ego.*``, ``look{k}.*``,
        ``opp{j}.*``, and ``truth.*`` when ``privileged``)."""
    @property
    def obs_dim(self) -> int:
        """Floats per car observation (``len(obs_names)``)."""
    @property
    def action_dim(self) -> int:
        """Floats per car action (2)."""
    @property
    def action_mode(self) -> str:
        """``"actuator"``, ``"accel"`` or ``"target"``."""
    @property
    def n_cars(self) -> int:
        """Cars in the race."""
    @property
    def n_controlled(self) -> int:
        """Cars driven by the caller (the first ``n_controlled``)."""
    @property
    def config_json(self) -> str:
        """The full resolved configuration (every key, defaults filled in) as JSON."""
    @property
    def obs_low(self) -> float:
        """Lower bound of every observation float (finite; values are clipped into it)."""
    @property
    def obs_high(self) -> float:
        """Upper bound of every observation float (finite: 10 with ``obs.normalize``, else 1e6)."""
    @property
    def obs_scales(self) -> list[float]:
        """The scale each observation float is divided by (all 1 without ``obs.normalize``)."""
    @property
    def truth_seed(self) -> int | None:
        """The seed of the current episode's ground truth (``truth_per_episode``; else
        ``None``)."""
    def reset(self, seed: int | None = None) -> npt.NDArray[np.float32]:
        """Restarts the race; ``seed`` None: the config's ``seed`` on the first reset, the
        core's random stream afterwards. Returns the observations ``(n_controlled, obs_dim)``."""
    def step(
        self, actions: npt.NDArray[np.float32] | npt.NDArray[np.float64]
    ) -> tuple[
        npt.NDArray[np.float32],
        npt.NDArray[np.float64],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
    ]:
        """One env step (``control_dt``) with ``actions`` of shape ``(n_controlled, 2)``, every
        value finite and in [-1, 1] (``ValueError`` otherwise; nothing changes). Returns
        ``(obs (n_controlled, obs_dim) float32, reward (n_controlled,) float64, terminated
        (n_controlled,) bool, truncated (n_controlled,) bool)``; a car already done gets
        reward 0 and False/False. Stepping after every controlled car is done raises
        (``RuntimeError``: call ``reset``)."""
    def step1(
        self, action: npt.ArrayLike
    ) -> tuple[npt.NDArray[np.float32], float, bool, bool, dict[str, Any]]:
        """One step of a one-car env (``n_controlled == 1``, else ``ValueError``), the whole
        Gymnasium tuple in one call: ``(obs (obs_dim,) float32, reward, terminated, truncated,
        info(0))``. ``action`` has shape ``(2,)`` (a float32/float64 array is read without a
        copy); the checks and errors are those of ``step``."""
    def info(self, car: int) -> dict[str, Any]:
        """Info of car ``car`` after the last step: ``time``, ``theta_true``, ``theta_belief``,
        ``utilisation_true``, ``utilisation_belief``, ``sliding``, ``spun``, ``off_track``,
        ``speed``, ``laps``, ``lap_times`` (list), ``progress`` [m], ``position`` (1-based),
        ``events`` (the last step's events: dicts with ``kind``, ``time``, ``s``, ``n`` and
        kind-specific keys) and ``reward_terms`` (``progress``, ``grip_overuse``, ``off_track``,
        ``contact``, ``spin``: the last step's weighted, signed reward parts)."""
    def set_belief(self, car: int, belief: GripMap | None) -> int:
        """Replaces car ``car``'s belief map while the env runs (``None``: it believes the truth;
        it stays across resets); returns its version. ``ValueError``: no such car, a map of
        another track's length (nothing changes)."""
    def belief(self, car: int) -> GripMap | None:
        """Car ``car``'s belief map (``None``: it believes the truth)."""
    def belief_version(self, car: int) -> int:
        """How often car ``car``'s belief map was replaced (0 at construction)."""
    def render(self, width: int = 600, height: int = 450) -> npt.NDArray[np.uint8]:
        """A ``(height, width, 3)`` uint8 top-down frame: track, GripMap overlay, cars, planned
        paths, HUD."""

@final
class RaceEnvBatchCore:
    """``num_envs`` independent copies of the single-agent race (``n_controlled = 1``),
    stepped in parallel with Gymnasium's ``NEXT_STEP`` autoreset (the engine of
    ``GripRaceVecEnv``), or with ``same_step=True`` the ``SAME_STEP`` one (an ended episode
    is reset in the step that ends it; its last observation in :meth:`final_obs`)."""

    def __new__(
        cls, config_json: str, num_envs: int, same_step: bool = False
    ) -> RaceEnvBatchCore: ...
    @property
    def same_step(self) -> bool:
        """Whether the autoreset is ``SAME_STEP`` (else ``NEXT_STEP``)."""
    def final_obs(self) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.float32]]:
        """Which envs' episodes ended in the last step ``(num_envs,)`` and, with ``SAME_STEP``,
        their last observations ``(num_envs, obs_dim)`` (the other rows are stale)."""
    @property
    def obs_names(self) -> list[str]:
        """Names of one env's observation floats, in order."""
    @property
    def obs_dim(self) -> int:
        """Floats per observation."""
    @property
    def action_dim(self) -> int:
        """Floats per action (2)."""
    @property
    def action_mode(self) -> str:
        """``"actuator"``, ``"accel"`` or ``"target"``."""
    @property
    def num_envs(self) -> int:
        """Number of envs."""
    @property
    def n_cars(self) -> int:
        """Cars per env (the agent and the planner opponents)."""
    @property
    def config_json(self) -> str:
        """The full resolved configuration as JSON."""
    @property
    def obs_low(self) -> float:
        """Lower bound of every observation float."""
    @property
    def obs_high(self) -> float:
        """Upper bound of every observation float."""
    @property
    def obs_scales(self) -> list[float]:
        """The scale each observation float is divided by (all 1 without ``obs.normalize``)."""
    def reset(self, seed: int | None = None) -> npt.NDArray[np.float32]:
        """Resets every env (env ``k`` with ``seed + k``; None: each env's own next seed).
        Returns ``(num_envs, obs_dim)`` float32."""
    def step(
        self, actions: npt.NDArray[np.float32] | npt.NDArray[np.float64]
    ) -> tuple[
        npt.NDArray[np.float32],
        npt.NDArray[np.float64],
        npt.NDArray[np.bool_],
        npt.NDArray[np.bool_],
    ]:
        """One step of every env (``actions`` ``(num_envs, 2)`` in [-1, 1]). An env that ended
        on the previous step is reset instead (its action ignored, reward 0, terminated =
        truncated = False). Returns obs ``(num_envs, obs_dim)`` float32, reward float64,
        terminated and truncated bool, each ``(num_envs,)``."""
    def info_arrays(self) -> dict[str, npt.NDArray[Any]]:
        """Per-env arrays ``(num_envs,)``: ``time``, ``theta_true``, ``utilisation_true``,
        ``laps``, ``progress`` (float64 each)."""
    def render(self, env: int = 0, width: int = 600, height: int = 450) -> npt.NDArray[np.uint8]:
        """A ``(height, width, 3)`` uint8 frame of env ``env``."""

@final
class SuiteCore:
    """A benchmark suite, loaded: its situations and episodes, ready to run."""

    @staticmethod
    def load(name_or_path: str, data_dir: _Path | None = None) -> SuiteCore:
        """A shipped suite by id (``"overtake-v0"``), or a suite file (``.toml``); ``data_dir``:
        where ``data:`` track paths point. Every situation's first episode is built: a bad
        scenario name, variant, path or value raises ``ValueError`` naming the situation."""
    @property
    def id(self) -> str:
        """The suite's id (``NAME-vVERSION``)."""
    @property
    def version(self) -> int:
        """Its version."""
    @property
    def description(self) -> str:
        """What it measures."""
    @property
    def seeds(self) -> int:
        """Episodes per situation by default."""
    @property
    def config_json(self) -> str:
        """The suite (every default filled in) as JSON."""
    @property
    def situations(self) -> list[dict[str, Any]]:
        """The situations: ``name``, ``description``, ``scenario``, ``variant``, ``track``,
        ``seeds``, ``vary``."""
    def episodes(
        self, seeds: int | None = None, situations: list[str] | None = None
    ) -> list[tuple[str, int, int]]:
        """The episodes as ``(situation, index, seed)``, in suite order."""
    def episode_scenario_json(self, situation: str, index: int) -> str:
        """The scenario of an episode as JSON (its variations drawn, its one run)."""
    def run_episode_json(
        self,
        situation: str,
        index: int,
        driver: Any | None = None,
        builtin: str | None = None,
        name: str | None = None,
        traces: bool = False,
        options_json: str | None = None,
    ) -> str:
        """Runs one episode with ``driver`` (a Python driver) or the built-in planner
        ``builtin`` (a baseline name or a JSON spec) and returns its record as JSON; a failing
        driver or scenario gives a record with ``ok = false``. Ctrl-C raises
        ``KeyboardInterrupt``."""

def suite_aggregate(
    results_json: str, resamples: int = 2000, level: float = 0.95, seed: int = 0
) -> str:
    """The aggregate of one driver's episode records (a JSON list), as JSON."""

def suite_compare(
    a_json: str, b_json: str, resamples: int = 2000, level: float = 0.95, seed: int = 0
) -> str:
    """Driver ``b`` against driver ``a`` on their common episodes, paired, as JSON."""

def builtin_suites() -> list[str]:
    """The ids of the shipped suites."""

def builtin_drivers() -> list[str]:
    """The names of the built-in baseline drivers (``builtin:NAME``)."""

def tasks() -> list[tuple[str, str, str]]:
    """The versioned tasks: ``(id, summary, options)`` each, the options as the JSON object the
    task sets."""

def builtin_scenarios() -> list[str]:
    """The names of the shipped scenarios (``tracks/scenarios/*.toml``)."""

def scenario_info(name: str, variant: str | None = None) -> dict[str, Any]:
    """What ``griprace scenario list`` shows of shipped scenario ``name`` (with ``variant``
    applied): ``name``, ``description``, ``track`` (as written), ``runs``, ``variants``; read
    from the file alone, without loading its track or solving a raceline."""

@final
class ScenarioCore:
    """A prepared scenario: its track, ground truth and cars built, ready to run."""

    @staticmethod
    def load(
        name_or_path: str, data_dir: _Path | None = None, variant: str | None = None
    ) -> ScenarioCore:
        """A shipped scenario by name, or a scenario file (``.toml``); ``data_dir``: where
        ``data:`` track paths point (default ``$GRIPRACE_DATA``); ``variant``: one of its
        ``[variant.NAME]`` overlays. Malformed files raise ``ValueError`` (file, line, field),
        missing ones ``FileNotFoundError``."""
    @staticmethod
    def from_toml(
        text: str,
        origin: str = "<text>",
        base_dir: _Path | None = None,
        data_dir: _Path | None = None,
        variant: str | None = None,
    ) -> ScenarioCore:
        """A scenario from TOML text; ``origin`` names it in errors."""
    @property
    def variants(self) -> list[str]:
        """The names of its variants."""
    @property
    def variant(self) -> str | None:
        """The variant it was made from (``None``: the file as written)."""
    @property
    def name(self) -> str:
        """The scenario's name."""
    @property
    def description(self) -> str:
        """What it shows."""
    @property
    def track_spec(self) -> str:
        """The track as written in the file."""
    @property
    def runs(self) -> list[str]:
        """The names of its runs."""
    @property
    def cars(self) -> list[str]:
        """The names of its cars."""
    @property
    def config_json(self) -> str:
        """The scenario, every default filled in, as JSON."""
    @property
    def track(self) -> Track:
        """The track."""
    @property
    def truth(self) -> GripMap:
        """The ground-truth GripMap."""
    def belief(self, run: str, car: str | None = None) -> GripMap:
        """The belief map of ``car`` (default: the measured car) in run ``run``."""
    @property
    def truth_line(self) -> dict[str, Any] | None:
        """The ego's offline raceline in the run ``truth_around`` names (the columns and
        figures of ``optimize_raceline``, plus ``run``), the truth's reference line; ``None``
        without it."""
    def run_json(
        self,
        run: str,
        progress: Callable[[float], object] | None = None,
        drivers: list[tuple[str, Any, str | None, float | None, bool]] | None = None,
    ) -> str:
        """Runs ``run`` and returns its result (metrics and per-car logs) as JSON;
        ``progress(t)`` gets the simulated time about once per simulated second. ``drivers``:
        ``(car, driver, action_mode, period, privileged)`` tuples, the driver an object with
        ``act(obs, info)`` or a callable (see ``griprace.scenario.Scenario.run``)."""
    def check_json(self, results_json: str) -> str:
        """The ``[[expect]]`` verdicts on a JSON list of run results, as JSON."""
    @property
    def n_expect(self) -> int:
        """The number of ``[[expect]]`` tables."""
    @property
    def kind(self) -> str:
        """``"race"``, ``"raceline"``, ``"planner_bench"`` or ``"learning"``."""
    def with_config(self, config_json: str) -> ScenarioCore:
        """The same scenario (paths, selected variant) with its configuration replaced by
        ``config_json`` (JSON in the shape of :attr:`config_json`, e.g. another seed or fewer
        laps), validated and prepared again. Bad configurations raise ``ValueError``."""
    @property
    def learning(self) -> dict[str, Any] | None:
        """The ``[learning]`` section (laps, max_spins, learn, estimator; defaults filled in),
        or ``None``."""
    def learn(
        self,
        run: str,
        estimator: Any | None = None,
        record_features: bool = False,
        progress: Callable[[float], object] | None = None,
    ) -> dict[str, Any]:
        """The learning session of run ``run`` with the ``[learning]`` options (the GIL is
        released while it runs; ``progress(t)`` gets the simulated time).

        ``estimator=None``: the scenario's learner for the run (the baseline estimator for the
        runs in ``learning.learn``, the run's belief fixed otherwise). Else an object with
        ``update(batch) -> theta`` and optionally ``reset(prior, grid)``: ``reset`` is called
        once before driving with the run's belief θ (s_dim, 2·n_dim) and the grid dict; the
        θ it returns is the first map (``None``: that belief); ``update`` after every line
        crossing and every spin with
        ``batch``: a dict name → float64 array of the steps since the last call (every column
        of :func:`feature_columns` but the target ``theta_true``); it must return θ of shape
        (s_dim, 2·n_dim), finite and in (0, 3] (else ``ValueError``). Exceptions raised by
        the estimator propagate.

        Returns ``{"result": dict (run, learner, laps: [{lap, time_s, spun, spin_at, slides,
        peak_true_utilisation, error: {rmse_visited, rmse_all, bias_visited, visited_cells},
        belief_version}], spins, completed_laps, best_lap_s, last_lap_s, initial_error,
        final_error, sim_time), "maps": float64 (k, s_dim, 2·n_dim) (every published map),
        "map_laps": int64 (k,) (the attempt each was published after), "visited": bool
        (s_dim, 2·n_dim), "truth": float64 (s_dim, 2·n_dim) (the ground truth at the cell
        centres), "grid": {s_max, s_dim, n_dim, w_max, ds, dn}, "features": dict name →
        float64 array (every column, the target included) or None}``. Errors: no
        ``[learning]`` section or an unknown run (``ValueError``), an estimator without
        ``update`` (``TypeError``)."""

def feature_columns() -> list[tuple[str, str, str]]:
    """The grip-learning dataset's per-step columns: (name, unit, meaning), in order; the
    last, ``theta_true``, is the target (the ground truth, never a learner's input)."""

FEATURE_SCHEMA_VERSION: int
"""Version of the dataset schema (:func:`feature_columns`)."""
