"""``GripRace-v0``: the single-agent Gymnasium environment.

Quick start
===========

::

    import gymnasium as gym
    import griprace  # registers GripRace-v0 (or: gym.make("griprace:GripRace-v0"))

    env = gym.make("GripRace-v0", track="lvms_oval", max_time=60.0, render_mode="rgb_array")
    obs, info = env.reset(seed=0)
    for _ in range(1000):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        if terminated or truncated:
            obs, info = env.reset()
    frame = env.render()  # (450, 600, 3) uint8

You drive car 0; the other ``n_cars - 1`` cars are the built-in opponents, each running the
GripMap-informed sampling planner and a tracking controller. Every car believes a GripMap (the
``belief``) that may differ from the one the tyres actually feel (the ``truth``): that gap is
what the environment is about. The same race is available with every car driven by the caller
as a PettingZoo ``ParallelEnv`` (:func:`griprace.parallel_env`) and batched in Rust as a
Gymnasium ``VectorEnv`` (``gym.make_vec("GripRace-v0", num_envs=64)``, see
:mod:`griprace.vector`).

One step
========

An env step covers ``control_dt`` seconds (0.05 s by default): ``control_dt / dt`` world steps
of ``dt`` (0.01 s) with your action held, while the opponents re-plan every
``opponent_period`` (0.1 s). ``metadata["render_fps"]`` is ``round(1 / control_dt)``.

Observations
============

A flat ``float32`` vector; ``env.unwrapped.obs_names`` names every entry, in order. It holds
the ego block (``ego.*``: Frenet pose ``s, n, heading``, velocities, accelerations, apparent
accelerations, distances to both edges, curvature and banking under the car, and the *believed*
θ and tyre utilisation, ``ego.theta_belief``, ``ego.utilisation_belief``), then ``lookahead``
look-ahead points spaced ``spacing`` metres ahead (``look{k}.ds``, ``.curvature``,
``.banking``, ``.left``, ``.right`` and the believed θ at each lateral offset,
``look{k}.theta@-4`` …), then ``opponents`` opponent slots, nearest first within
``opponent_range`` metres of arc length (``opp{j}.present``, ``.ds``, ``.dn``, ``.dv``,
``.dheading``). With ``privileged=True`` the ground truth follows (``truth.theta_true``,
``truth.utilisation_true`` …): the true θ is never in the observation otherwise. Every value is
clipped into the finite bounds of the observation space (±1e6). With ``obs={"normalize": True}``
every value is divided by its scale (:attr:`GripRaceEnv.obs_scales`: the track's length and
width, 100 m/s, 20 m/s², …; docs/env.md lists them) and clipped into ±10, typical values within
±1.

Actions
=======

Two floats in ``[-1, 1]`` (a NaN, a value outside the range or a wrong shape raises
``ValueError``), read according to ``action_mode``:

- ``"actuator"`` (needs ``car_model="single_track"``): ``[steer, drive]``, steering angle
  ``steer · δ_max`` (positive left), throttle ``max(drive, 0)``, brake ``max(-drive, 0)``.
- ``"accel"`` (either car): ``[a_x, a_y]`` times ``accel_scale`` m/s² (longitudinal, lateral);
  the single-track car gets them through an aid that steers and works the pedals every world
  step, knowing nothing of the grip (docs/env.md).
- ``"target"`` (either car): ``[offset, speed]``, a goal for the car's own planner and
  tracker: ``offset`` spans the track at the car (-1 right edge, +1 left edge), ``speed`` maps
  linearly onto ``target_speed`` m/s; the planner picks the feasible candidate nearest to it.

Reward and episode end
======================

::

    r = reward.progress · Δdistance                      # metres along the track this step
        − reward.grip_overuse · Σ max(0, u_true − 1)·dt  # tyre utilisation above the true limit
        − reward.off_track · (seconds off the track)
        − reward.contact · (collisions)
        − reward.spin                                    # once, on a spin

``info["reward_terms"]`` holds the five weighted, signed parts of the last step. ``terminated``
comes on a spin (``terminate_on_spin``, on by default), a collision (``terminate_on_contact``)
or leaving the track (``terminate_off_track``); ``truncated`` once ``max_time`` simulated
seconds have passed or car 0 completed ``max_laps`` laps. No ``TimeLimit`` wrapper is needed
(``gym.make(..., max_episode_steps=N)`` still adds one if you want it).

Info
====

``reset`` and ``step`` return the info of car 0: ``time``, ``theta_true``, ``theta_belief``,
``utilisation_true``, ``utilisation_belief``, ``sliding``, ``spun``, ``off_track``, ``laps``,
``lap_times`` (list), ``progress`` (metres driven along the track), ``position`` (1-based race
position), ``events`` (the last step's events, dicts with ``kind``, ``time``, ``s``, ``n`` and
kind-specific keys: sliding, spins, collisions, leaving and rejoining the track, laps, sectors)
and ``reward_terms``.

Seeding
=======

``reset(seed=k)`` restarts the race deterministically: the same seed and the same actions give
bit-identical observations, rewards and infos. The first ``reset()`` without a seed uses the
config's ``seed`` (so an unseeded script is reproducible too); later unseeded resets continue
the core's random stream. Randomness lives in the Rust core (the start, the random-field maps
only through their own ``seed``); ``env.np_random`` is seeded alongside for wrappers.

Rendering
=========

``render_mode="rgb_array"``: ``render()`` returns an ``(render_height, render_width, 3)`` uint8
top-down view (track, GripMap overlay, cars, planned paths, HUD), drawn in Rust.
``render_mode="human"`` shows the same frames in a pygame window at ``render_fps``, after every
``reset`` and ``step``; it needs ``pip install griprace[human]`` (pygame-ce). With
``render_mode=None`` (the default) nothing is ever drawn and rendering costs nothing.

Configuration
=============

Every keyword of ``gym.make("GripRace-v0", **config)`` (and of :class:`GripRaceEnv`,
:func:`griprace.parallel_env`, ``gym.make_vec``) is an option of the Rust core; an unknown key or
a bad value raises ``ValueError`` naming it, a missing file ``FileNotFoundError``.
``env.unwrapped.config`` shows the full resolved configuration.

The race. ``track`` is a built-in track (``"lvms_oval"``, the default, or any name of
``griprace.builtin_tracks()``) or the path of a track file. ``n_cars`` (3) cars take part: car 0
is yours, the others are opponents of model ``opponent_model`` (``"point_mass"``). Your car is
``car_model``: ``"single_track"`` (the default, a dynamic single-track car with Pacejka tyres
and the AV21's parameters) or ``"point_mass"``. ``start`` is ``"rolling"`` (the default: the
cars in a staggered line already at ``start_speed``, 40 m/s) or ``"grid"`` (standing start);
the reset seed moves each car's slot a little (``start_jitter``).
The opponents plan every ``opponent_period`` seconds (0.1) with the sampling planner, whose
options ``opponent_planner`` (a dict) can override. ``gg`` is a directory of g-g-g-v tables
(``.npy``, as ``griprace gg --out`` writes them) used by the planners and the racing line;
``None`` (the default) uses the embedded AV21 tables (a 9 × 8 × 72 grid from our generator).

The grip. ``truth`` is the GripMap the tyres feel, ``belief`` the one every car believes
(``None``, the default: the cars know the truth). Both are map specs, dicts with a ``kind``:

- ``{"kind": "plateau", "peak": 1.0, "floor": 0.65, "half_width": 3.0, "falloff": 4.0}``, the
  default truth: θ = ``peak`` within ``half_width`` metres of the racing line, ``floor`` (the
  dusty outside) beyond ``half_width + falloff``, linear in between;
- ``{"kind": "uniform", "theta": x}``;
- ``{"kind": "random_field", "mean", "std", "corr_length", "seed", "clip": [lo, hi]}``: a smooth
  Gaussian random field (correlation length in metres), clipped;
- ``{"kind": "file", "path": "..."}``: a map written by ``GripMap.save``.

Any spec but ``file`` may add ``"zones"``, a list of rectangles ``{"s_start", "s_end",
"n_min", "n_max", "value", "soft"}`` painted over it (see ``GripMap.with_zones``), and every
spec ``"cell_s"`` / ``"cell_n"``, the cell size along and across the track (2 m, 0.25 m).

Time. ``dt`` (0.01 s) is the world step, ``control_dt`` (0.05 s, a multiple of ``dt``) the env
step. An episode is truncated after ``max_time`` simulated seconds (120) or ``max_laps`` laps
(2; 0 for no limit).

Actions. ``action_mode`` is ``"actuator"`` (default), ``"accel"`` or ``"target"`` (see
*Actions*); ``accel_scale`` ([15.0, 15.0] m/s²) scales the ``accel`` actions and
``target_speed`` ([20.0, 95.0] m/s) is the speed range of the ``target`` actions.

Reward and termination. ``reward`` is a dict of the weights ``progress`` (0.01 per metre),
``grip_overuse`` (1.0 per second and unit of utilisation above 1), ``off_track`` (1.0 per
second), ``contact`` (10.0 per collision) and ``spin`` (100.0, once); missing keys keep their
defaults. ``terminate_on_spin`` (true), ``terminate_on_contact`` (false) and
``terminate_off_track`` (false) choose what ends an episode.

Observation. ``obs`` is a dict: ``lookahead`` points (10) spaced ``spacing`` metres (10.0)
with the believed θ at each of ``lateral_offsets`` ([-4, 0, 4] m), and ``opponents`` slots (2)
for cars within ``opponent_range`` metres (100.0); ``normalize`` (false) divides every float by
its scale (see Observations). ``privileged`` (false) appends the ground truth (true θ, true
utilisation, …), for teachers, critics and baselines.

``seed`` (0) is the seed of the first unseeded reset; with ``truth_per_episode`` (false) and a
``random_field`` truth it also draws each episode's ground truth (its seed is
``info["truth_seed"]`` at reset).

Tasks. ``task`` (none) starts the options from a versioned preset made to be learned as it
is, e.g. ``"GripRace-TimeTrial-Oval-v0"``; the other keywords override it. Each task id is also
registered: ``gym.make("GripRace-GripAware-v0")``. See docs/tasks.md.

Two keywords are not core options: ``render_mode`` and the frame size ``render_width`` ×
``render_height`` (600 × 450).

Version History
===============

* v0: the environment as first released. Later additions leave its default behaviour as it
  was: the normalised observation (``obs={"normalize": True}``, off by default); ``accel``
  actions for the single-track car; the ``task`` presets; ``truth_per_episode``.
"""

from __future__ import annotations

import importlib.util
import json
import os
import sys
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any, SupportsFloat

import gymnasium
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from ._core import GripMap, RaceEnvCore
from .exceptions import InvalidInputError

if TYPE_CHECKING:
    # typing.Unpack is 3.11+; type checkers know typing_extensions (never imported at run time).
    if sys.version_info >= (3, 11):
        from typing import Unpack
    else:
        from typing_extensions import Unpack

    from ._config import EnvOptions

ObsArray = npt.NDArray[np.float32]
ActArray = npt.NDArray[np.float32]
Frame = npt.NDArray[np.uint8]

#: Render modes of every GripRace env: ``human`` only where pygame (the ``human`` extra) can be
#: imported, so that Gymnasium's ``check_env``, which makes the env in every listed mode, passes
#: on a plain ``pip install``.
RENDER_MODES: list[str] = ["rgb_array"] + (
    ["human"] if importlib.util.find_spec("pygame") is not None else []
)
#: Default frame size of ``render()`` [px].
RENDER_WIDTH, RENDER_HEIGHT = 600, 450

_HUMAN_HINT = "render_mode='human' needs pygame: pip install 'griprace[human]' (pygame-ce)"


def _json_default(obj: Any) -> Any:
    """JSON for the values users naturally pass: numpy scalars and arrays, paths, tuples."""
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    raise TypeError(f"config value {obj!r} of type {type(obj).__name__} is not JSON-serialisable")


def config_to_json(config: Mapping[str, Any]) -> str:
    """The JSON text of a config dict as the Rust core reads it (numpy values and paths are
    converted; anything else unserialisable raises ``TypeError``, a NaN or infinity
    ``ValueError``, both naming the key)."""
    try:
        return json.dumps(config, default=_json_default, allow_nan=False)
    except (TypeError, ValueError) as e:
        for key, value in config.items():
            try:
                json.dumps(value, default=_json_default, allow_nan=False)
            except (TypeError, ValueError) as inner:
                raise type(e)(f"{key}: {inner}") from None
        raise


def check_render_mode(render_mode: str | None, modes: list[str]) -> None:
    if render_mode is not None and render_mode not in modes:
        raise ValueError(f"render_mode = {render_mode!r}: expected None or one of {modes}")


def check_frame_size(width: int, height: int) -> tuple[int, int]:
    w, h = int(width), int(height)
    if w < 1 or h < 1 or w != width or h != height:
        raise ValueError(
            f"render_width × render_height = {width!r} × {height!r} must be positive integers"
        )
    return w, h


def in_use_error(e: RuntimeError, what: str) -> Exception:
    """PyO3's bare "Already borrowed" (a second thread calling into an env that is stepping)
    as an error that says so; any other RuntimeError unchanged."""
    if "borrow" not in str(e):
        return e
    return InvalidInputError(
        f"{what} is in use by another thread: an env is not thread-safe (give each thread its "
        "own env, or a vector env)"
    )


def as_actions(
    action: Any, shape: tuple[int, ...], what: str = "action"
) -> npt.NDArray[np.float64]:
    """``action`` as a float64 array of exactly ``shape`` (the core's own dtype: no copy when it
    already is one, so the core reads it without a conversion); a wrong shape raises
    ``ValueError``. Range and NaN checks are the core's."""
    raw = np.asarray(action)
    if raw.dtype.kind not in "biuf":  # complex, strings, objects: no silent cast
        raise InvalidInputError(f"{what} must be real numbers, got dtype {raw.dtype}")
    a = np.asarray(raw, dtype=np.float64)
    if a.shape != shape:
        raise ValueError(f"{what} must have shape {shape}, got {a.shape}")
    return a


def fps_of(control_dt: float) -> int:
    return max(1, round(1.0 / control_dt))


class PygameWindow:
    """A window that shows rendered frames (``render_mode="human"``); pygame is imported only
    here, when the first env with that render mode is built."""

    def __init__(self, title: str, fps: int) -> None:
        try:
            import pygame
        except ImportError as e:
            raise ImportError(_HUMAN_HINT) from e
        self._pygame = pygame
        self._title = title
        self._fps = fps
        self._screen: Any = None
        self._clock: Any = None

    def show(self, frame: Frame) -> None:
        pg = self._pygame
        h, w = frame.shape[:2]
        if self._screen is None or self._screen.get_size() != (w, h):
            pg.display.init()
            pg.display.set_caption(self._title)
            self._screen = pg.display.set_mode((w, h))
            self._clock = pg.time.Clock()
        pg.event.pump()
        pg.surfarray.blit_array(self._screen, np.ascontiguousarray(frame.swapaxes(0, 1)))
        pg.display.flip()
        self._clock.tick(self._fps)

    def close(self) -> None:
        if self._screen is not None:
            self._pygame.display.quit()
            self._screen = None


class GripRaceEnv(gymnasium.Env[ObsArray, ActArray]):
    """GripRace, single agent: you drive car 0 of a race against ``n_cars - 1`` planner cars.

    See the module documentation (:mod:`griprace.env`) for the observation, the actions, the
    reward and the episode's end. ``render_mode``: ``None``, ``"rgb_array"`` or ``"human"``
    (needs ``griprace[human]``); ``render_width`` × ``render_height``: frame size [px]. Every
    other keyword is a core option (unknown keys or bad values raise ``ValueError`` naming the
    key); defaults in brackets:

    - ``track`` (``"lvms_oval"``): a built-in track name or a track file path.
    - ``truth`` (``{"kind": "plateau", "peak": 1.0, "floor": 0.65, "half_width": 3.0,
      "falloff": 4.0}``): the ground-truth GripMap spec. Kinds: ``plateau`` (grippy along the
      racing line, dusty outside), ``{"kind": "uniform", "theta": x}``, ``{"kind":
      "random_field", "mean", "std", "corr_length", "seed", "clip": [lo, hi]}``, ``{"kind":
      "file", "path": ...}``; any spec may carry ``"zones": [{"s_start", "s_end", "n_min",
      "n_max", "value", "soft"}, ...]`` (not ``file``) and the cell sizes ``"cell_s"`` (2 m),
      ``"cell_n"`` (0.25 m).
    - ``belief`` (``None``): the map spec every car believes; ``None``: the truth.
    - ``n_cars`` (3): cars in the race, 1…64; car 0 is the agent.
    - ``car_model`` (``"single_track"``): the agent's car, ``"single_track"`` (Pacejka tyres)
      or ``"point_mass"``.
    - ``opponent_model`` (``"point_mass"``): the opponents' cars.
    - ``action_mode`` (``"actuator"``): ``"actuator"`` ``[steer, drive]`` (single-track car),
      ``"accel"`` ``[a_x, a_y]`` (point mass) or ``"target"`` ``[offset, speed]`` (either).
    - ``dt`` (0.01): world step [s].
    - ``control_dt`` (0.05): env step [s], a multiple of ``dt``.
    - ``max_time`` (120.0): truncate after this simulated time [s].
    - ``max_laps`` (2): truncate once car 0 completed this many laps (0: no limit).
    - ``start`` (``"rolling"``): ``"rolling"`` or ``"grid"``.
    - ``start_speed`` (40.0): speed of a rolling start [m/s].
    - ``start_jitter`` (``[2.5, 0.5, 2.0]``): half-ranges of the seeded start perturbation along
      s [m], across [m] and of the speed [m/s]; zeros: the plain start whatever the seed.
    - ``opponent_period`` (0.1): planning period of the opponents [s].
    - ``opponent_planner`` (``{}``): options of the opponents' sampling planner.
    - ``reward`` (``{"progress": 0.01, "grip_overuse": 1.0, "off_track": 1.0, "contact": 10.0,
      "spin": 100.0}``): weights per metre, per second × utilisation above 1, per second off
      track, per collision, per spin.
    - ``terminate_on_spin`` (True), ``terminate_on_contact`` (False), ``terminate_off_track``
      (False): what terminates the episode.
    - ``privileged`` (False): append the true θ and true utilisation to the observation.
    - ``obs`` (``{"lookahead": 10, "spacing": 10.0, "lateral_offsets": [-4, 0, 4],
      "opponents": 2, "opponent_range": 100.0}``): observation contents.
    - ``accel_scale`` ([15.0, 15.0]): m/s² of the ``accel`` actions.
    - ``target_speed`` ([20.0, 95.0]): m/s range of the ``target`` speed action.
    - ``gg`` (``None``): a directory of g-g-g-v tables (.npy); ``None``: generated AV21 tables.
    - ``seed`` (0): seed of the first reset without a seed.
    """

    metadata: dict[str, Any] = {"render_modes": RENDER_MODES, "render_fps": 20}

    def __init__(
        self,
        render_mode: str | None = None,
        *,
        render_width: int = RENDER_WIDTH,
        render_height: int = RENDER_HEIGHT,
        **config: Unpack[EnvOptions],
    ) -> None:
        check_render_mode(render_mode, RENDER_MODES)
        self._size = check_frame_size(render_width, render_height)
        self.core = RaceEnvCore(config_to_json(config), 1)
        self._config: dict[str, Any] = json.loads(self.core.config_json)
        self.render_mode = render_mode
        # An instance attribute: the class-level dict is never mutated.
        self.metadata = {
            **type(self).metadata,
            "render_fps": fps_of(float(self._config["control_dt"])),
        }
        self._obs_names: list[str] = list(self.core.obs_names)
        self.observation_space = spaces.Box(
            low=np.float32(self.core.obs_low),
            high=np.float32(self.core.obs_high),
            shape=(self.core.obs_dim,),
            dtype=np.float32,
        )
        self.action_space = spaces.Box(
            low=-1.0, high=1.0, shape=(self.core.action_dim,), dtype=np.float32
        )
        self._first_reset = True
        self._window: PygameWindow | None = None
        if render_mode == "human":
            self._window = PygameWindow("GripRace", self.metadata["render_fps"])

    @property
    def obs_names(self) -> list[str]:
        """Names of the observation's floats, in order."""
        return list(self._obs_names)

    @property
    def obs_scales(self) -> list[float]:
        """The scale each observation float is divided by, in :attr:`obs_names`' order (all 1
        in raw units; see ``obs.normalize`` in docs/env.md)."""
        return list(self.core.obs_scales)

    @property
    def config(self) -> dict[str, Any]:
        """The full resolved configuration (every key, defaults filled in)."""
        cfg: dict[str, Any] = json.loads(self.core.config_json)
        return cfg

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[ObsArray, dict[str, Any]]:
        """Starts a new race (see *Seeding* in the module docs). ``options`` takes no keys yet:
        a non-empty dict raises ``ValueError``."""
        if options:
            raise ValueError(
                f"unknown reset option(s) {sorted(options)}: GripRaceEnv.reset takes none"
            )
        if seed is None and self._first_reset:
            seed = int(self._config["seed"])
        super().reset(seed=seed)
        try:
            obs = self.core.reset(seed)
        except RuntimeError as e:
            raise in_use_error(e, "GripRaceEnv") from None
        self._first_reset = False
        if self._window is not None:
            self._window.show(self.core.render(*self._size))
        info = self.core.info(0)
        truth_seed = self.core.truth_seed
        if truth_seed is not None:
            info["truth_seed"] = truth_seed
        return obs[0], info

    def step(self, action: ActArray) -> tuple[ObsArray, SupportsFloat, bool, bool, dict[str, Any]]:
        if isinstance(action, np.ndarray) and action.dtype.kind not in "biuf":
            raise InvalidInputError(f"action must be real numbers, got dtype {action.dtype}")
        try:
            out = self.core.step1(action)  # shape, NaN and range checks are the core's
        except RuntimeError as e:
            raise in_use_error(e, "GripRaceEnv") from None
        if self._window is not None:
            self._window.show(self.core.render(*self._size))
        return out

    def set_belief(self, belief: GripMap | None, car: int = 0) -> int:
        """Replaces the belief GripMap of car ``car`` (default: the controlled car) while the env
        runs, e.g. with an online grip estimate: its planner and the observations' belief θ use
        it from the next step on, and it stays across resets. ``None``: the car believes the
        truth. Returns the belief's version (bumped by every call). A map of another track's
        length, or no such car, raises ``ValueError`` and changes nothing."""
        return int(self.core.set_belief(car, belief))

    def belief(self, car: int = 0) -> GripMap | None:
        """The belief GripMap of car ``car`` (``None``: it believes the truth)."""
        return self.core.belief(car)

    def belief_version(self, car: int = 0) -> int:
        """How often car ``car``'s belief map was replaced (0 at construction)."""
        return int(self.core.belief_version(car))

    # Gymnasium 1.2's Env.render returns a type variable (RenderFrame); 1.4's does not.
    def render(self) -> Frame | None:  # type: ignore[override, unused-ignore]
        """The current frame for ``"rgb_array"`` (``(render_height, render_width, 3)`` uint8);
        ``"human"`` draws it into the window and returns None; ``None``: nothing, returns None."""
        if self.render_mode is None:
            gymnasium.logger.warn(
                "render() called with render_mode=None: pass render_mode='rgb_array' or 'human'"
            )
            return None
        frame = self.core.render(*self._size)
        if self.render_mode == "human":
            if self._window is None:  # closed earlier: open a new window
                self._window = PygameWindow("GripRace", self.metadata["render_fps"])
            self._window.show(frame)
            return None
        return frame

    def close(self) -> None:
        if self._window is not None:
            self._window.close()
            self._window = None


__all__ = ["GripRaceEnv", "RENDER_MODES", "config_to_json"]
