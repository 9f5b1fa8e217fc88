"""Options and device-side structures shared by every stage of the pipeline.

Options are plain dataclasses, validated once when built (see ``validate``) and then copied to the device
as the ``wp.struct`` types below. Units are SI throughout: metres, seconds, kilograms, newtons.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import numbers
import threading

import mujoco
import numpy as np
import warp as wp

vec5 = wp.types.vector(length=5, dtype=float)
"""(η m, u_x, u_y, u_z m/s, pressure head m) of a water query with its pressure."""
vec6 = wp.types.vector(length=6, dtype=float)
"""(η, Dx, Dy, ∂η/∂t, ∂Dx/∂t, ∂Dy/∂t) of one FFT grid cell: metres and metres per second."""

FLOAT32_MAX = wp.constant(wp.float32(np.finfo(np.float32).max))
FLOAT64_MAX = wp.constant(wp.float64(np.finfo(np.float64).max))


@wp.func
def finite(x: wp.float32) -> bool:
  """Whether x is neither NaN nor ±inf: |x| ≤ the largest float, false for NaN by IEEE 754 comparison.
  ``wp.isfinite`` on Warp's CPU device is a call into Warp's runtime library (``_wp_isfinite`` in
  ``crt.h``): the call, and the spill of every live float register around it, cost a point kernel ~15 ns a
  point for four checks. This one compiles to a compare."""
  return wp.abs(x) <= FLOAT32_MAX


@wp.func
def finite_time(t: wp.float64) -> bool:
  """``finite`` for a float64 time."""
  return wp.abs(t) <= FLOAT64_MAX


@wp.func
def finite3(v: wp.vec3) -> bool:
  """``finite`` for each component of v."""
  return finite(v[0]) and finite(v[1]) and finite(v[2])


POSITION_LIMIT = wp.constant(wp.float32(1e7))
"""m: a floating body whose centre of mass lies beyond ±this on an axis counts as not finite (no force and a
flag). The kernels work in float32, which spaces positions 1 m apart there, and a Gerstner wave's phase k·x
loses its precision: a 0.4 m box on the surface at x = 1e8 m was taken for fully submerged, 2.6 times its
buoyancy, without a flag. Recentre a world that travels farther."""


@wp.func
def position_ok(v: wp.vec3) -> bool:
  """Whether each component of a position (m) is within ±``POSITION_LIMIT``: false for NaN and ±inf too."""
  return wp.abs(v[0]) <= POSITION_LIMIT and wp.abs(v[1]) <= POSITION_LIMIT and wp.abs(v[2]) <= POSITION_LIMIT


PASSIVE_OFF = int(mujoco.mjtDisableBit.mjDSBL_SPRING) | int(mujoco.mjtDisableBit.mjDSBL_DAMPER)
"""opt.disableflags with both bits set: MuJoCo skips the passive stage, and with it the hydro callback."""

HOST_KERNEL_LOCK = threading.RLock()
"""Held by every host-driven run of mjfloat's kernels (the CPU hook, ocean refreshes, Python queries), so
that threads take turns. Warp 1.19 gives CPU tile kernels their "shared" memory from one static buffer
per module (``tile_shared_storage_t`` in ``tile.h``): two models with hydro stepped in two threads ran tile
kernels at once and aborted the process ("tile shared-memory allocation exceeds the 256 KiB arena"). The
ocean's snapshot cache and its refresh buffers are shared between threads too."""


class OceanKind(enum.IntEnum):
  CALM = 0
  GERSTNER = 1
  FFT = 2


SPECTRA = ("pierson_moskowitz", "jonswap")
"""Spectrum names accepted by ``Ocean.fft``."""

JONSWAP_GAMMA = 3.3
"""JONSWAP's mean peak enhancement factor (Hasselmann et al. 1973), ``Ocean.fft``'s default."""

OVERLAP_RULES = ("union", "sum")
"""How the buoyant volume of a body treats geoms that overlap (``HydroOption.overlap``)."""

PRESSURE_MODELS = ("linear", "hydrostatic")
"""The water pressure under waves (``HydroOption.pressure``)."""


def _check_finite(name: str, value: float) -> float:
  # float(True) is 1.0: a flag passed where a quantity belongs; float("10") is 10.0: a string
  if isinstance(value, (bool, np.bool_)) or not isinstance(value, (numbers.Real, np.floating, np.integer)):
    raise ValueError(f"{name} must be a number, got {value!r}")
  value = float(value)
  if not math.isfinite(value):
    raise ValueError(f"{name} must be a finite number, got {value}")
  return value


def check_range(name: str, value: float, lo: float, hi: float, unit: str = "") -> float:
  value = _check_finite(name, value)
  if not lo <= value <= hi:
    raise ValueError(f"{name} must be in [{lo}, {hi}]{' ' + unit if unit else ''}, got {value}")
  return value


def check_resolution(value, name: str = "resolution") -> int:
  """An FFT grid's cells per edge as an int, a power of two in [64, 1024] (numpy integers too), or a ValueError
  naming ``name``."""
  if (isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or not 64 <= value <= 1024
      or value & (value - 1)):
    raise ValueError(f"{name} must be a power of two in [64, 1024], got {value!r}")
  return int(value)


def gravity_tilted(gravity) -> np.ndarray:
  """Whether each gravity vector (…, 3) (m/s²) points off −z, sideways or up (zero gravity does not): the
  water surface stays horizontal, and hydro takes its vertical part only."""
  g = np.asarray(gravity, float)
  return (np.abs(g[..., :2]).sum(axis=-1) > 1e-6 * np.linalg.norm(g, axis=-1)) | (g[..., 2] > 0.0)


MAX_SEED = 2**31 - 1
"""Largest hydro seed: the random streams hash 32-bit seeds (2**32 gave seed 0's points)."""


def check_flag(name: str, value) -> bool:
  """A True/False setting as a bool: bools, and the ints 1 and 0 (MJCF and YAML give those); anything else,
  a string such as "False" that Python would read as True or a float, raises a ValueError naming it."""
  if isinstance(value, (bool, np.bool_)) or (isinstance(value, (int, np.integer)) and value in (0, 1)):
    return bool(value)
  raise ValueError(f"{name} must be True or False (or 1 or 0), got {value!r}")


def _check_int(name: str, value, low: int, high: int) -> int:
  """``value`` as an int in [low, high] (numpy integers too), or a ValueError naming ``name``."""
  if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)) or not low <= value <= high:
    raise ValueError(f"{name} must be an int in [{low}, {high}], got {value!r}")
  return int(value)


WIND_SPEED_RANGE = (0.1, 40.0)
"""Wind speeds of an FFT sea, m/s at 19.5 m: up to a significant wave height of 34 m (Pierson–Moskowitz),
as ``hs`` goes to 30 m."""

PATCH_SIZE_RANGE = (1.0, 1e5)
"""Edges of an FFT sea's periodic patch, m: a 1e20 m patch had held no wave (cells far longer than any
sea's), and 1e300 m failed inside LAPACK."""

MIN_WAVELENGTH = 1e-3
MAX_WAVELENGTH = 1e6
"""Gerstner wavelengths allowed, m: the kernels' float32 wavenumber of a longer wave underflows to zero."""


@dataclasses.dataclass(frozen=True)
class GerstnerWave:
  """One trochoidal (Gerstner) wave component.

  Attributes:
    amplitude: crest height above the mean level, m.
    wavelength: crest-to-crest distance, m; deep-water dispersion gives its frequency.
    direction: direction of travel, degrees counter-clockwise from +x.
    phase: phase offset, rad.
    steepness: Q in [0, 1], the fraction of the full trochoidal horizontal displacement (1 = circular
      particle orbits, Gerstner 1802; 0 = a sinusoid).
  """

  amplitude: float
  wavelength: float
  direction: float = 0.0
  phase: float = 0.0
  steepness: float = 0.5

  def __post_init__(self):
    check_range("GerstnerWave.amplitude", self.amplitude, 0.0, 1e3)
    check_range("GerstnerWave.wavelength", self.wavelength, MIN_WAVELENGTH, MAX_WAVELENGTH)
    _check_finite("GerstnerWave.direction", self.direction)
    _check_finite("GerstnerWave.phase", self.phase)
    check_range("GerstnerWave.steepness", self.steepness, 0.0, 1.0)
    if self.amplitude * 2.0 * math.pi / self.wavelength > 0.9:
      raise ValueError(
        f"GerstnerWave amplitude {self.amplitude} m is too steep for wavelength {self.wavelength} m "
        f"(k·A = {self.amplitude * 2 * math.pi / self.wavelength:.2f}); keep k·A <= 0.9, where the trochoid "
        "still has one height over each point (real waves break near k·A = 0.44, the Stokes limit)"
      )


@dataclasses.dataclass(frozen=True)
class FFTOption:
  """Parameters of a Tessendorf FFT ocean.

  Attributes:
    wind_speed: wind speed at 19.5 m above the sea, m/s (Pierson & Moskowitz 1964).
    wind_direction: direction the waves travel, degrees counter-clockwise from +x.
    resolution: grid cells per patch edge N, a power of two in [64, 1024].
    size: periodic patch edge L, m.
    choppiness: λ, the scale of the horizontal displacement (0 = heights only, 1 = linear theory).
    seed: seed of the random spectral amplitudes.
    spectrum: "pierson_moskowitz" or "jonswap" (peak enhancement ``gamma``).
    spreading: exponent s of the Longuet-Higgins spreading D(θ) ∝ cos^{2s}((θ − θ_w)/2).
    gamma: JONSWAP peak enhancement factor (1 reduces JONSWAP to Pierson–Moskowitz).
    ocean_dt: interval between FFT refreshes, s; queries interpolate in time between them.
  """

  wind_speed: float = 10.0
  wind_direction: float = 0.0
  resolution: int = 256
  size: float = 256.0
  choppiness: float = 1.0
  seed: int = 0
  spectrum: str = "pierson_moskowitz"
  spreading: float = 10.0
  gamma: float = JONSWAP_GAMMA
  ocean_dt: float = 0.1

  def __post_init__(self):
    check_range("wind_speed", self.wind_speed, *WIND_SPEED_RANGE, "m/s")
    _check_finite("wind_direction", self.wind_direction)
    n = check_resolution(self.resolution)
    check_range("size", self.size, *PATCH_SIZE_RANGE, "m")
    check_range("choppiness", self.choppiness, 0.0, 2.0)
    if isinstance(self.seed, (bool, np.bool_)) or not isinstance(self.seed, (int, np.integer)) or self.seed < 0:
      raise ValueError(f"seed must be a non-negative int, got {self.seed!r}")
    object.__setattr__(self, "resolution", n)  # numpy integers as Python ints (frozen dataclass)
    object.__setattr__(self, "seed", int(self.seed))
    if self.spectrum not in SPECTRA:
      raise ValueError(f"spectrum must be one of {SPECTRA}, got {self.spectrum!r}")
    check_range("spreading", self.spreading, 0.0, 100.0)
    check_range("gamma", self.gamma, 1.0, 10.0)
    check_range("ocean_dt", self.ocean_dt, 1e-4, 10.0)


@dataclasses.dataclass(frozen=True)
class HydroOption:
  """Hydrodynamic model of the floating bodies.

  Attributes:
    density: water density ρ, kg/m³.
    drag_a: a in C_drag = a·cos α + b (front faces), dimensionless.
    drag_b: b, the skin-friction part, dimensionless; the only drag on lee faces.
    lift_c: c in C_lift = c·sin 2α, dimensionless.
    points: surface points per body and step (before ``points_per_area``).
    points_per_area: if set (> 0), points per m² of surface instead of ``points``.
    min_points_per_geom: each floating geom gets at least this many points every step.
    added_mass: add the added mass (potential flow around each body, ``potential``) into the mass matrix.
    implicit_drag: pass drag and lift through one backward-Euler step of the body's drag damping, so
      that explicit steps stay stable (see ``forces``).
    radiation_damping: damp heave, pitch and roll by the waves the hull radiates (Haskind relation at each
      mode's natural frequency, ``forces.haskind_damping``).
    pressure: "linear": linear wave theory's pressure, whose wave part decays with depth like the water's
      velocity (Froude–Krylov); "hydrostatic": the seed paper's ρ·g·(η − z), the wave's full pressure at any
      depth (``ocean.water_and_head_at_clocked``).
    world_offsets: on the batched path, give each world a seeded offset in the sea.
    seed: seed of the per-step random surface points.
    overlap: "union": volume shared by geoms of one body displaces water once, and surface inside another
      geom takes no drag (the solid's real displacement); "sum": each geom displaces its own volume, which
      matches MuJoCo's masses from geom densities (summed over geoms, so overlaps count twice there too).
  """

  density: float = 1025.0
  drag_a: float = 1.0
  drag_b: float = 0.1
  lift_c: float = 1.0
  points: int = 500
  points_per_area: float | None = None
  min_points_per_geom: int = 8
  added_mass: bool = True
  implicit_drag: bool = True
  radiation_damping: bool = True
  pressure: str = "linear"
  world_offsets: bool = True
  seed: int = 0
  overlap: str = "union"

  def __post_init__(self):
    check_range("density", self.density, 1.0, 2e4)
    for name in ("drag_a", "drag_b", "lift_c"):
      check_range(name, getattr(self, name), 0.0, 100.0)
    object.__setattr__(self, "points", _check_int("points", self.points, 1, 1_000_000))  # a frozen dataclass
    if self.points_per_area is not None:
      if not _check_finite("points_per_area", self.points_per_area) > 0.0:
        raise ValueError(f"points_per_area must be > 0 (points per m² of surface), got {self.points_per_area}; "
                         "leave it unset to use points")
      check_range("points_per_area", self.points_per_area, 0.0, 1e6)
    object.__setattr__(self, "min_points_per_geom", _check_int("min_points_per_geom", self.min_points_per_geom, 1,
                                                               10_000))
    object.__setattr__(self, "seed", _check_int("seed", self.seed, 0, MAX_SEED))
    for name in ("added_mass", "implicit_drag", "radiation_damping", "world_offsets"):
      object.__setattr__(self, name, check_flag(name, getattr(self, name)))
    if self.overlap not in OVERLAP_RULES:
      raise ValueError(f"overlap must be one of {OVERLAP_RULES}, got {self.overlap!r}")
    if self.pressure not in PRESSURE_MODELS:
      raise ValueError(f"pressure must be one of {PRESSURE_MODELS}, got {self.pressure!r}")


@wp.struct
class OceanData:
  """The water surface as the kernels see it.

  Attributes:
    kind: an ``OceanKind``.
    level: mean water level, m.
    nwave: number of Gerstner components.
    wave: per component (amplitude m, wavenumber rad/m, angular frequency rad/s, phase rad).
    wave_dir: per component (unit direction x, y, steepness Q).
    wave_at_label: per component 1 if its velocity takes the surface label's phase, a short wave riding
      longer ones (``ocean.gerstner_at_label``), else 0.
    wave_omega: per component angular frequency ω in float64, rad/s, for the phase ω·t (in float32, ω's
      relative error of 3e-8 moves a wave 1.3 mm from its analytic height in a day).
    grid: FFT snapshots, shape (S, N, N), ``vec6`` per cell; slot s holds snapshot ``slot_index[s]``. S is 2
      on CUDA, more on the CPU, where host-driven refreshes keep a cache (``ocean.SNAPSHOT_CACHE_BYTES``).
    slot_index: which snapshot j (time j·dt) each slot holds.
    pair: the slots of the earlier and the later snapshot that bracket the current query time.
    resolution: N.
    cells_per_metre: N / L, 1/m.
    ocean_dt: time between snapshots, s.
    choppiness: λ, scale of the horizontal displacement.
    decay: the FFT sea's peak wavenumber k_p, rad/m: the velocity's profile (``ocean._velocity_stretch``), and
      without depth layers every component's decay.
    layers: number of the FFT sea's depth layers (0 otherwise, or with ``Ocean.fft(depth_layers=False)``).
    split_layer: under choppy waves, the index in the layer arrays of the FFT sea's long-wave velocity grid (a
      layer at depth 0 that holds the wavenumbers taken at the query point: ``ocean.VELOCITY_SPLIT_PHASE``),
      after the depth layers; −1 if none.
    layer_grid: the depth layers' snapshots, flat, ``vec6`` per node as ``grid``: layer j's block of
      S·n_j² nodes starts at ``layer_shape[j][0]``, slot s's n_j² nodes at that plus s·n_j², [iy, ix].
    layer_shape: per layer (offset of its block in ``layer_grid``, n_j), n_j a power of two ≤ N.
    layer_depth: per layer (depth d_j under the surface m, n_j / L 1/m), deepening.
    layer_weights: per interval between depth levels, the interpolation weights at evenly spaced depths
      (``ocean.layer_weights``), (L, M).
    deep_decay: wavenumber of the decay under the deepest layer, that of the patch's longest wave, rad/m.
    search_iters: most Newton iterations of the choppy Gerstner height search.
    setdown: the second-order mean correction of the wave head, m (``ocean.setdown_correction``), at depths
      d_j = ``setdown_depth``·(j/(M − 1))² under the surface; zero at d = 0 and for calm water.
    setdown_depth: the table's deepest depth, m; deeper, its last entry holds.
    stretch_drift: the mean current of the FFT sea's stretched velocity, m/s, which its queries subtract
      (``ocean.stretch_drift_correction``), at the depths of ``setdown`` under the mean level; zero otherwise.
    now: the two snapshots blended to time ``now_time[0]`` (same layout as one grid slot): one read per
      node instead of two, for the device-driven path whose queries all share one clock.
    now_d: the horizontal displacement of ``now`` alone, for the height search.
    now_label: at each node x of ``now``, the offset a − x of the label a whose displaced position is x, m:
      where the height searches of that path start.
    now_time: time of ``now``, s (NaN when not current).
    now_label_time: time of ``now_label``, s (NaN when not current).
  """

  kind: int
  level: float
  nwave: int
  wave: wp.array(dtype=wp.vec4)
  wave_dir: wp.array(dtype=wp.vec3)
  wave_at_label: wp.array(dtype=int)
  wave_omega: wp.array(dtype=wp.float64)
  grid: wp.array3d(dtype=vec6)
  slot_index: wp.array(dtype=wp.int64)
  pair: wp.array(dtype=int)
  resolution: int
  cells_per_metre: float
  ocean_dt: wp.float64
  choppiness: float
  decay: float
  layers: int
  split_layer: int
  layer_grid: wp.array(dtype=vec6)
  layer_shape: wp.array(dtype=wp.vec2i)
  layer_depth: wp.array(dtype=wp.vec2)
  layer_weights: wp.array2d(dtype=wp.vec2)
  deep_decay: float
  search_iters: int
  setdown: wp.array(dtype=float)
  setdown_depth: float
  stretch_drift: wp.array(dtype=wp.vec2)
  now: wp.array2d(dtype=vec6)
  now_d: wp.array2d(dtype=wp.vec2)
  now_label: wp.array2d(dtype=wp.vec2)
  now_time: wp.array(dtype=wp.float64)
  now_label_time: wp.array(dtype=wp.float64)
