"""What every domain of the water suite shares: a Physics that keeps a ``mjfloat.Hydro`` attached to the
model it steps, an Environment that detaches it on close, the sea state of ``task_kwargs`` drawn per episode,
and a Task base that installs that sea before each episode.

Hydro and the dm_control Physics:
  ``WaterPhysics._reload_from_data`` runs whenever dm_control (re)builds the physics: the constructor,
  ``reload_from_xml_string``/``reload_from_xml_path``, ``copy`` and unpickling. When the MjModel changes
  there, the old Hydro is detached and a new one is built and attached for the new model before the first
  ``mj_forward``, so the hook always belongs to the model actually stepped. ``copy(share_model=True)``
  shares the model, so it shares (and does not own) the original's Hydro: the CPU hook already serves
  every MjData of that model. An unpickled physics floats on calm water until ``set_ocean`` (the pickled
  state is dm_control's, the MjData only).
"""

from __future__ import annotations

import math
import numbers
import sys
import weakref

import mujoco as mj
import numpy as np
from dm_control import mujoco
from dm_control.rl import control
from dm_control.suite import base

import mjfloat
from mjfloat import ocean as ocean_lib
from mjfloat.types import PATCH_SIZE_RANGE, check_flag, check_resolution

# --------------------------------------------------------------------------------------------------------
# Sea state
# --------------------------------------------------------------------------------------------------------

SEA_KEYS = {
  "calm": "True for flat water (no waves)",
  "hs": "significant wave height, m: a number, or a (low, high) range drawn per episode",
  "wind_speed": "wind speed at 19.5 m, m/s (instead of hs): a number or a (low, high) range",
  "wind_direction": "direction the waves travel to, degrees: a number, a (low, high) range, or None (random)",
  "random_sea": "True (default): draw the sea of each episode from the task's random state",
  "ocean_seed": "seed of the wave field; default: drawn per episode (random_sea) or 0",
  "resolution": "FFT grid cells per edge, a power of two (default 64)",
  "size": "FFT patch edge, m (default: a power of two about 3 peak wavelengths)",
  "choppiness": "FFT horizontal displacement scale (default 1)",
}
"""Sea-state keywords every task accepts, with what they mean."""

HYDRO_KEYS = {
  "points": "hydro surface points per floating body per step (default: the model's mjfloat/points)",
  "hydro_seed": "seed of the hydro surface points (default 0)",
}
"""Hydro keywords every task accepts."""

COMMON_KEYS = {
  "time_limit": "episode length, s",
  "random": "seed or numpy RandomState of the task",
  "environment_kwargs": "keyword arguments of the control.Environment",
}

DEFAULT_RESOLUTION = 64
MIN_SIZE = 4.0
MAX_SIZE = 1024.0
WATER_DEVICE = "cpu"
"""Warp device of the tasks' water queries: the CPU hook's, so no GPU is touched."""
PATCH_WAVELENGTHS = 3.0
"""The default FFT patch spans about this many peak wavelengths (rounded up to a power of two)."""


def _is_number(x) -> bool:
  return isinstance(x, numbers.Real) and not isinstance(x, bool)


def _flag(name: str, value) -> bool:
  """A True/False sea-state keyword (``types.check_flag``)."""
  return check_flag(f"sea-state keyword {name!r}", value)


def _fixed(name: str, value, low: float, high: float) -> float:
  """A number in [low, high] (a (low, high) pair used its low end)."""
  if not _is_number(value):
    raise ValueError(f"sea-state keyword {name!r} must be a number, got {value!r}")
  return _range(name, value, low, high)[0]


def _range(name: str, value, low: float, high: float):
  """A number or a (low, high) pair, checked against [low, high]; returned as a (lo, hi) tuple."""
  if _is_number(value):
    pair = (float(value), float(value))
  else:
    try:
      if isinstance(value, (str, bytes)):
        raise TypeError
      pair = tuple(float(v) for v in value)
    except (TypeError, ValueError):
      raise ValueError(f"sea-state keyword {name!r} must be a number or a (low, high) pair, got {value!r}") from None
    if len(pair) != 2 or pair[0] > pair[1]:
      raise ValueError(f"sea-state keyword {name!r} must be a number or a (low, high) pair, got {value!r}")
  if not all(math.isfinite(v) and low <= v <= high for v in pair):
    raise ValueError(f"sea-state keyword {name!r} must lie in [{low}, {high}], got {value!r}")
  return pair


class SeaState:
  """The sea state of a task: validated keywords, and an ``Ocean`` for each episode.

  Args:
    hs_range: the domain's default (low, high) significant wave height, m.
    **kwargs: the keywords of ``SEA_KEYS``.
  """

  def __init__(self, hs_range=(0.5, 1.0), **kwargs):
    unknown = sorted(set(kwargs) - set(SEA_KEYS))
    if unknown:
      raise ValueError(f"unknown sea-state keyword(s) {unknown}; valid: {sorted(SEA_KEYS)}")
    self.calm = _flag("calm", kwargs.get("calm", False))
    self.random_sea = _flag("random_sea", kwargs.get("random_sea", True))
    if "hs" in kwargs and "wind_speed" in kwargs:
      raise ValueError("give either 'hs' or 'wind_speed' as the sea state, not both")
    if self.calm and ("hs" in kwargs or "wind_speed" in kwargs):
      raise ValueError("'calm' sea takes no 'hs' or 'wind_speed'")
    if "wind_speed" in kwargs:
      self.key, self.amount = "wind_speed", _range("wind_speed", kwargs["wind_speed"], 0.5, 30.0)
    else:
      self.key, self.amount = "hs", _range("hs", kwargs.get("hs", hs_range), 0.02, 15.0)
    direction = kwargs.get("wind_direction")
    self.direction = None if direction is None else _range("wind_direction", direction, -360.0, 720.0)
    seed = kwargs.get("ocean_seed")
    if seed is not None and (not isinstance(seed, numbers.Integral) or seed < 0):
      raise ValueError(f"sea-state keyword 'ocean_seed' must be an int >= 0, got {seed!r}")
    self.ocean_seed = None if seed is None else int(seed)
    if not self.random_sea and not self.calm:
      ranged = [k for k, v in ((self.key, self.amount), ("wind_direction", self.direction))
                if k in kwargs and v is not None and v[0] != v[1]]
      if ranged:
        raise ValueError(f"random_sea=False needs fixed values, but {ranged} are ranges")
    # Ocean.fft's range, checked at load (16 was taken, and failed at reset)
    self.resolution = check_resolution(kwargs.get("resolution", DEFAULT_RESOLUTION), "sea-state keyword 'resolution'")
    self.size = kwargs.get("size")
    if self.size is not None:
      self.size = _fixed("size", self.size, *PATCH_SIZE_RANGE)
    self.choppiness = _fixed("choppiness", kwargs.get("choppiness", 1.0), 0.0, 2.0)
    self._fixed: mjfloat.Ocean | None = None

  def __repr__(self):
    if self.calm:
      return "SeaState(calm)"
    return (f"SeaState({self.key}={self.amount}, wind_direction={self.direction or 'random'}, "
            f"random_sea={self.random_sea})")

  def sample(self, random: np.random.RandomState) -> mjfloat.Ocean:
    """The ocean of one episode, drawn from ``random`` when the sea is random (else the same every time)."""
    if self.calm:
      return mjfloat.Ocean.calm()
    if not self.random_sea:
      if self._fixed is None:
        amount = 0.5 * (self.amount[0] + self.amount[1])
        direction = 0.0 if self.direction is None else 0.5 * (self.direction[0] + self.direction[1])
        self._fixed = self._build(amount, direction, self.ocean_seed or 0)
      return self._fixed
    amount = random.uniform(*self.amount)
    direction = random.uniform(0.0, 360.0) if self.direction is None else random.uniform(*self.direction)
    seed = int(random.randint(0, 2**31 - 1))
    return self._build(amount, direction, self.ocean_seed if self.ocean_seed is not None else seed)

  def _build(self, amount: float, direction: float, seed: int) -> mjfloat.Ocean:
    kwargs = {self.key: float(amount)}
    if self.size is not None:
      size = self.size
    else:
      probe = ocean_lib.peak_frequency(amount if self.key == "wind_speed" else self._wind_for_hs(amount))
      wavelength = 2.0 * math.pi * ocean_lib.GRAVITY / probe**2
      size = float(np.clip(2.0 ** math.ceil(math.log2(PATCH_WAVELENGTHS * wavelength)), MIN_SIZE, MAX_SIZE))
    return mjfloat.Ocean.fft(wind_direction=float(direction), resolution=self.resolution, size=size,
                             choppiness=self.choppiness, seed=int(seed), **kwargs)

  @staticmethod
  def _wind_for_hs(hs: float) -> float:
    per_u2 = 4.0 * math.sqrt(ocean_lib.spectrum_m0(1.0, "pierson_moskowitz", 3.3))
    return math.sqrt(hs / per_u2)


def split_kwargs(kwargs: dict, task_keys: dict, domain: str, task: str):
  """Splits a task's keyword arguments into (task, sea, hydro) dicts; raises ValueError naming the valid
  keywords for any other."""
  valid = {**COMMON_KEYS, **task_keys, **SEA_KEYS, **HYDRO_KEYS}
  unknown = sorted(set(kwargs) - set(valid))
  if unknown:
    raise ValueError(f"unknown keyword(s) {unknown} for task {domain}/{task}; valid: {sorted(valid)} "
                     f"(sea-state keywords: {sorted(SEA_KEYS)})")
  pick = lambda keys: {k: v for k, v in kwargs.items() if k in keys}  # noqa: E731
  return pick(task_keys), pick(SEA_KEYS), pick(HYDRO_KEYS)


# --------------------------------------------------------------------------------------------------------
# Physics and environment
# --------------------------------------------------------------------------------------------------------


class WaterPhysics(mujoco.Physics):
  """A dm_control Physics whose model floats: it owns the ``mjfloat.Hydro`` of its MjModel.

  Build it with ``WaterPhysics.from_xml_string(xml, assets, points=..., hydro_seed=...)``.

  Attributes:
    hydro: the attached ``mjfloat.Hydro`` of ``self.model.ptr``.
  """

  hydro: mjfloat.Hydro | None = None
  _owns_hydro = False
  _shared_hydro: mjfloat.Hydro | None = None
  _hydro_options: dict = {}
  _ocean: mjfloat.Ocean | None = None

  def __init__(self, data, points: int | None = None, hydro_seed: int | None = None):
    self._hydro_options = {"points": points, "seed": hydro_seed}
    super().__init__(data)

  @classmethod
  def from_xml_string(cls, xml_string, assets=None, points: int | None = None, hydro_seed: int | None = None):
    model = mujoco.wrapper.MjModel.from_xml_string(xml_string, assets=assets)
    return cls(mujoco.wrapper.MjData(model), points=points, hydro_seed=hydro_seed)

  # -- hydro lifetime ----------------------------------------------------------------------------------------

  def _reload_from_data(self, data):
    self._bind_hydro(data.model.ptr)
    super()._reload_from_data(data)

  def _bind_hydro(self, model):
    if self.hydro is not None and self.hydro.model is model:
      if self._owns_hydro:
        self.hydro.attach()  # no-op if attached; re-attaches after detach_hydro()
      return
    self.detach_hydro()
    self.hydro, self._owns_hydro = None, False
    if self._shared_hydro is not None and self._shared_hydro.model is model:
      self.hydro = self._shared_hydro
      self._hydro_users().add(self)
      return
    opts = {k: v for k, v in self._hydro_options.items() if v is not None}
    self.hydro = mjfloat.Hydro(model, ocean=self._ocean or mjfloat.Ocean.calm(), **opts).attach()
    self._owns_hydro = True
    self._hydro_users().add(self)

  def _hydro_users(self) -> weakref.WeakSet:
    """The physics alive that step this Hydro's model: the one that made it, and copies sharing the model."""
    users = getattr(self.hydro, "_physics_users", None)
    if users is None:
      users = self.hydro._physics_users = weakref.WeakSet()  # pylint: disable=protected-access
    return users

  def _release_hydro(self):
    """On collection: detaches the Hydro unless another physics alive still steps its model (a copy made with
    ``share_model=True``, e.g. a planner's, kept stepping with no water once the original was collected)."""
    if self.hydro is not None and not any(user is not self for user in self._hydro_users()):
      self.hydro.detach()

  def detach_hydro(self):
    """Detaches this physics' own Hydro (a copy sharing the model leaves the original's alone)."""
    if self.hydro is not None and self._owns_hydro:
      self.hydro.detach()

  def attach_hydro(self):
    """Attaches the Hydro again after ``detach_hydro`` (``set_ocean`` does this too)."""
    self._bind_hydro(self.model.ptr)

  @property
  def ocean(self) -> mjfloat.Ocean:
    return self.hydro.ocean

  def set_ocean(self, ocean: mjfloat.Ocean):
    """Makes ``ocean`` the water of this physics (the CPU hook records its launches at attach time, so the
    Hydro is re-attached around the change)."""
    self._ocean = ocean
    if self.hydro is None:
      self._bind_hydro(self.model.ptr)
    if not self._owns_hydro:
      raise ValueError("this physics shares its model's Hydro with the physics it was copied from; "
                       "set the ocean there")
    self.hydro.detach()
    self.hydro.ocean = ocean
    self.hydro.attach()

  def copy(self, share_model=False):
    new_data = self.data._make_copy(share_model=share_model)  # pylint: disable=protected-access
    cls = self.__class__
    new = cls.__new__(cls)
    new._warnings_cause_exception = True  # pylint: disable=protected-access
    new._hydro_options = dict(self._hydro_options)  # pylint: disable=protected-access
    new._ocean = self._ocean  # pylint: disable=protected-access
    if share_model:
      new._shared_hydro = self.hydro  # pylint: disable=protected-access
    new._reload_from_data(new_data)  # pylint: disable=protected-access
    return new

  def free_rendering(self):
    """Frees the OpenGL and MuJoCo rendering contexts now (the next render makes new ones). Leaving them to
    interpreter exit makes dm_control's OSMesa/EGL clean-up fail noisily."""
    with self._contexts_lock:
      if self._contexts:
        self._free_rendering_contexts()

  def free(self):
    self.detach_hydro()
    super().free()

  def __del__(self):
    try:
      self._release_hydro()
    except Exception:  # noqa: BLE001  (interpreter shutdown)
      pass

  # -- water queries -----------------------------------------------------------------------------------------

  def water_height(self, xy) -> np.ndarray:
    """Height of the water surface above the horizontal points ``xy`` (n, 2) now, m."""
    return self.ocean.height(np.asarray(xy, float).reshape(-1, 2), self.data.time, device=WATER_DEVICE)

  def water_velocity(self, xyz) -> np.ndarray:
    """Water velocity at the points ``xyz`` (n, 3) now, m/s."""
    return self.ocean.velocity(np.asarray(xyz, float).reshape(-1, 3), self.data.time, device=WATER_DEVICE)

  def yaw(self, body: str) -> float:
    """Heading of a body's x axis in the horizontal plane, rad."""
    xmat = self.named.data.xmat[body].reshape(3, 3)
    return float(math.atan2(xmat[1, 0], xmat[0, 0]))

  def to_body_frame(self, body: str, vector_world) -> np.ndarray:
    """A world vector in a body's frame."""
    return self.named.data.xmat[body].reshape(3, 3).T @ np.asarray(vector_world, float)


class Environment(control.Environment):
  """``control.Environment`` that detaches its physics' Hydro on ``close()`` and frees its rendering
  contexts; when collected unclosed, it detaches the Hydro too, unless its physics lives on elsewhere
  (``physics = suite.load(...).physics`` keeps floating: the physics detaches when it is collected).

  A closed environment may still be reset: the next episode attaches the Hydro again."""

  def close(self):
    physics = getattr(self, "_physics", None)
    if isinstance(physics, WaterPhysics):
      physics.detach_hydro()
      physics.free_rendering()
    super().close()

  def __del__(self):
    try:
      physics = getattr(self, "_physics", None)
      # References: this attribute, the local name and getrefcount's argument; more means it is used elsewhere.
      if isinstance(physics, WaterPhysics) and sys.getrefcount(physics) <= 3:
        physics._release_hydro()  # pylint: disable=protected-access
    except Exception:  # noqa: BLE001  (interpreter shutdown)
      pass


def make_environment(physics: WaterPhysics, task, time_limit: float, control_timestep: float,
                     environment_kwargs: dict | None) -> Environment:
  kwargs = dict(environment_kwargs or {})
  if "n_sub_steps" not in kwargs:
    kwargs.setdefault("control_timestep", control_timestep)
  kwargs.setdefault("time_limit", time_limit)
  limit = kwargs["time_limit"]
  if isinstance(limit, (bool, np.bool_)) or not isinstance(limit, numbers.Real) or not limit > 0:
    raise ValueError(f"time_limit must be a positive number of seconds (math.inf for no limit), got {limit!r}")
  return Environment(physics, task, **kwargs)


# --------------------------------------------------------------------------------------------------------
# Task
# --------------------------------------------------------------------------------------------------------


class WaterTask(base.Task):
  """A task on the water: each episode draws its sea from ``self.random`` and installs it, then
  ``initialize_state`` sets the bodies' start."""

  def __init__(self, sea: SeaState, random=None):
    super().__init__(random=random)
    self.sea = sea
    self.ocean: mjfloat.Ocean | None = None

  def initialize_episode(self, physics: WaterPhysics):
    self.ocean = self.sea.sample(self.random)
    physics.set_ocean(self.ocean)
    self.initialize_state(physics)
    super().initialize_episode(physics)

  def initialize_state(self, physics: WaterPhysics):
    """Sets the start state of an episode (inside ``physics.reset_context()``)."""

  def sea_observation(self) -> np.ndarray:
    """(Hs m, cos, sin of the wave direction) of this episode's sea."""
    if self.ocean is None or self.ocean.option is None:
      return np.zeros(3)
    a = math.radians(self.ocean.option.wind_direction)
    return np.array([self.ocean.hs, math.cos(a), math.sin(a)])


def small_control(physics, value_at_margin: float = 0.0) -> float:
  """1 for zero control, falling quadratically to ``value_at_margin`` at full control (mean over actuators),
  mapped to [0.8, 1] as in dm_control's suite."""
  from dm_control.utils import rewards

  u = rewards.tolerance(physics.control(), margin=1.0, value_at_margin=value_at_margin, sigmoid="quadratic").mean()
  return float((4.0 + u) / 5.0)


def quat_yaw(yaw: float) -> np.ndarray:
  return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def quat_mul(a, b) -> np.ndarray:
  out = np.zeros(4)
  mj.mju_mulQuat(out, np.asarray(a, float), np.asarray(b, float))
  return out
