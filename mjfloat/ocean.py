"""The water surface: calm water, Gerstner waves and a Tessendorf FFT ocean, with surface queries.

Pipeline of the FFT ocean (Tessendorf 2001, *Simulating Ocean Water*, §3–4):
  1. spectrum: Pierson–Moskowitz (or JONSWAP) frequency spectrum S(ω) with Longuet-Higgins spreading D(θ),
     turned into a wavenumber variance density F(k) and integrated over each grid cell (``cell_variance``);
  2. h0: seeded Gaussian amplitudes with E|h0(k)|² = ½·F(k)·Δk² (``Ocean.fft``);
  3. per snapshot time t: h(k,t), the choppy displacement and their time derivatives (``_spectrum_kernel``),
     then an unnormalised inverse 2-D FFT on the Warp device (``fft.InverseFFT2``);
  4. queries: ``@wp.func`` functions (``water_at``) that the hydro kernels call directly, and thin array
     wrappers (``Ocean.height``, ``Ocean.velocity``) for Python.

Snapshots are taken every ``ocean_dt`` seconds and blended by cubic Hermite interpolation, using the exact
time derivatives from the FFT, so every query is C¹ in position and C⁰ in velocity across refreshes.
"""

from __future__ import annotations

import math
import numbers
import warnings
from typing import Any, Sequence

import numpy as np
import warp as wp

from mjfloat.fft import (LANES, TRANSPOSE_8X8_CPP, VECTOR_BRANCH_CPP, VECTOR_TYPE_CPP, InverseFFT2, lane_vector,
                         storage_floats, typed_view)
from mjfloat.types import (FLOAT32_MAX, HOST_KERNEL_LOCK, JONSWAP_GAMMA, SPECTRA, WIND_SPEED_RANGE, FFTOption,
                           GerstnerWave, OceanData, OceanKind, check_flag, check_range, finite3, finite_time, vec5,
                           vec6)

GRAVITY = 9.81
"""Gravity used by the dispersion relation, m/s²."""

PM_ALPHA = 8.1e-3
"""Phillips constant of the Pierson–Moskowitz spectrum (Pierson & Moskowitz 1964)."""

PM_BETA = 0.74
"""Shape constant β of the Pierson–Moskowitz spectrum, for wind measured at 19.5 m."""

SEARCH_ITERS = 16
"""Most evaluations of the Gerstner height search (stopped once a step is under 0.1 mm): near the fold bound
(Σ Q·A·k → 1) some queries need halved steps (``_gerstner_label``), where 8 plain Newton steps left heights
9 m off."""

NEWTON_ITERS = 12
"""Most evaluations of the FFT height search. Newton on the bilinear field converges quadratically once the
label stays in one cell, and from the query point the first step lands within λ·|∇D|·|D| of it (cm): most
searches stop after one or two (``NEWTON_EXIT_STEP``). Where the displacement spans many cells of a steep
field (choppiness 2 on a 1024² grid: 15 cells), Newton steps overshoot across cells and are halved
(``_label_search``); three plain steps left 0.1% of the heights there 1% of Hs or more off, 0.6 Hs at worst."""

NEWTON_EXIT_STEP = 1e-2
"""m: a Newton step this short that stays in its cell ends the search. From the query point the first step is
about the displacement (m), so this ends it after two or more; from the label offset of a query nearby (a
body's random points), often after one. Within a cell the
bilinear field is smooth and Newton converges quadratically: the step left out is about κ·δ² for a step δ,
with κ ~ λ·|∂²D|/|I + λ∇D| of the cell (Newton's error bound, e.g. Kelley 1995, *Iterative Methods for
Linear and Nonlinear Equations*, thm 5.1.2). Over 2e5 near-surface queries on seas of Hs 1
to 8.5 m, against the search that always takes ``NEWTON_ITERS``, heights moved by at most 6e-6 m and
velocities by 3e-5 m/s, as with a 1 mm threshold: the float32 resolution of a position 100 m from the
origin. At wind 10 m/s, 73% of searches stop after two steps (34% at 1 mm). Near-surface queries on the CPU
ran 1.05–1.19× faster than with three steps always (1.00–1.14× at 1 mm), and the fleet's point kernel 6%
faster than at 1 mm (alternating runs). Starting each of a body's points from the last one's label made an FFT
point on the CPU 11–19% cheaper (three alternating runs)."""

CELL_INDEX_LIMIT = wp.constant(float(2**30))
"""Largest |position| in grid cells that a query resolves (2^30: 1e9 m at 1 m cells); beyond it the cell
saturates, and float32 positions there are 128 cells apart anyway."""

LABEL_POLISH_ITERS = 2
"""Newton iterations of a height search that starts from the pre-blended label grid (device-driven path).
The interpolated label is within a few cm of the root, in the root's cell almost always, so these steps
reuse the four grid nodes that the sample then reads: one read of the label grid and one of the fields."""

LAYER_TOP_DEPTH = 0.125
"""Depth of the first depth layer of the FFT sea times its peak wavenumber, d₁·k_p. Under the surface each
wave component decays as e^{−k·d} (linear theory, e.g. Dean & Dalrymple 1991, §4.4); one wavenumber for all
(k_p) overstated the head, velocity and acceleration 1–60 m down by 11–240% rms, so the FFT sea carries its
fields to depths d₁·2^j on grids of their own (``layer_depths``), and a query between two of them weights the
two by least squares over the sea's own spectrum (``layer_weights``). Against each component's own decay that
leaves 0.6–6.3% rms from 1 to 60 m down at 64², and 2.5/4.4/11% (head, velocity, acceleration) 1 m down at
256², 1–6% from 5 m (``test_the_water_under_the_fft_sea_decays_per_component_as_linear_theory``)."""

LAYER_RATIO = 2.0
"""Depth of each layer over that of the one above."""

LAYER_CUTOFF = 8.0
"""A layer at depth d holds the wavenumbers up to ``LAYER_CUTOFF``/d (its grid's π·n/L, for n the smallest power
of two so): those it drops weigh less than e^{−8} there, and the ones it keeps have 16 or more nodes per
wavelength where they weigh e^{−1} or more, so that bilinear interpolation between nodes errs little. (At a
cutoff of 2, the layers' bilinear error left 14–17% rms in the acceleration 10–20 m down.)"""

LAYER_MIN_RESOLUTION = 16
"""Coarsest grid of a layer (n; at most the surface's N)."""

LAYER_COARSENING = 2
"""A layer whose cutoff asks for the surface's N takes N/2 instead where that drops at most
``LAYER_DROPPED_VARIANCE`` of the water's velocity variance at its depth (N up to ``LAYER_FULL_RESOLUTION``: N
always): at N = 256, the two shallowest layers at N doubled the CPU refresh of the default sea, for a velocity
error 2 m down of 0.7% instead of 2.6% (1 m: 3.8% against 4.7%)."""

LAYER_DROPPED_VARIANCE = 1e-4
"""Largest share of the water's velocity variance at a layer's depth, Σ var·ω²·e^{−2kd} over the sea's
spectrum, that ``LAYER_COARSENING``'s coarser grid may leave out (1% rms): 7e-5 at the default sea's first
layer (256 m, 256²). On coarse grids the band it drops carries much of the short waves that still reach the
first layers' depths: a 1024 m, 256² sea lost 3.6% of it 1.7 m down, and the vertical velocity there was 24%
rms off linear theory's (62% for a 40 m/s, 100 km, 512² sea)."""

LAYER_FULL_RESOLUTION = 128
"""Surface grids up to this N give their layers N (cheap there; at N = 64, N/2 left 12% rms in the velocity
5 m down)."""

LAYER_REACH = 4.0
"""The deepest layer lies at least ``LAYER_REACH``/k_min down, k_min = 2π/L the patch's longest wave, which
keeps e^{−4} of itself there; under it the fields decay as that wave does."""

LAYER_MAX = 12
"""Most depth layers (only a patch of thousands of peak wavelengths needs more)."""

VELOCITY_SPLIT_PHASE = 0.5
"""Under choppy waves, the largest rms phase shift k·λ·σ_η (rad; λ the choppiness, σ_η the sea's rms height,
so λ·σ_η the surface's rms horizontal displacement) at which the FFT sea takes a wave component's velocity at
the query point, as linear theory's field has it; the shorter ones take theirs at the surface label, where
the choppy surface has them: it carries short waves sideways on the long waves' displacement, which the
point's own phase does not (``velocity_split_resolution``; for Gerstner waves each component against the
others' displacement, ``gerstner_at_label``). With every component at the point, the water at
the surface crossed it at 0.18 of its vertical velocity rms on the default sea (0.13 without choppiness); with
every one at the label, whose kinematics carry no mass, the water 2 m down streamed against the waves at
−0.048 m/s, more than the Stokes drift there. At 0.5 the default sea's residual is 0.087 (split grid 64²); at
0.125, 0.25, 1 and 2 it is 0.044, 0.053, 0.129 and 0.182 (16², 32², 128², none): more of the sea rides the
label, whose mean at fixed points only the surface level takes out (``split_drift_correction``)."""

STALE_SNAPSHOTS = wp.constant(1.0)
"""Snapshot intervals past the current pair beyond which a query's time is not the refreshed one: NaN water."""
_NO_SNAPSHOT = -(2**62)
MAX_SNAPSHOT = 2**52
"""Largest snapshot index |t/ocean_dt| (int64 on the device, and exact in float64 arithmetic)."""

SNAPSHOT_CACHE_BYTES = 72 * 2**20
"""Memory for FFT snapshots of one ocean on the CPU device, bytes (24 bytes a node of the surface's N² and of its
depth layers; at least two are kept).
Host-driven refreshes (the CPU path, Python queries) keep the snapshots of every clock in use, so that
MjData stepped in turn at different times (environments reset at different moments, rollout threads)
reuse them: with only the two of the current time, eight boats 0.37 s apart took 13.8 ms per step
instead of 0.49 ms, recomputing two snapshots each time. 72 MiB holds 26 snapshots of the default sea (256²
and its depth layers, 2.9 MB each), i.e. 13 clocks; a clock stepping on reuses the slot it left, and pages of
slots never used are not touched. CUDA devices keep two: their path follows one clock."""

CLOCK_EXPIRY_ROUNDS = 2
"""A clock (an MjData, or Python queries) whose last refresh is more than this many rounds of plans old, a
round being one plan per clock known, no longer holds its snapshots: it was freed or has stopped. (A clock
that was reset or stepped on holds only its new pair.)"""

wp.set_module_options({"enable_backward": False})

lane_f64 = wp.types.vector(length=LANES, dtype=wp.float64)
"""``LANES`` float64s: ω of a vector of cells in ``_spectrum_lanes_kernel``."""


# ----------------------------------------------------------------------------------------------------------
# 1. Spectrum (host, once per ocean)
# ----------------------------------------------------------------------------------------------------------


def peak_frequency(wind_speed: float) -> float:
  """Peak angular frequency ω_p = (4β/5)^{1/4}·g/U of the Pierson–Moskowitz spectrum, rad/s."""
  return (4.0 * PM_BETA / 5.0) ** 0.25 * GRAVITY / wind_speed


def jonswap_peak_factor(omega: np.ndarray, wind_speed: float, gamma: float) -> np.ndarray:
  """JONSWAP's peak enhancement γ^r, r = exp(−(ω − ω_p)²/(2σ²ω_p²)), σ = 0.07 below the peak and 0.09 above
  (Hasselmann et al. 1973); dimensionless."""
  wp_ = peak_frequency(wind_speed)
  sigma = np.where(omega <= wp_, 0.07, 0.09)
  return gamma ** np.exp(-((omega - wp_) ** 2) / (2.0 * sigma**2 * wp_**2))


def frequency_spectrum(omega: np.ndarray, wind_speed: float, spectrum: str, gamma: float) -> np.ndarray:
  """One-sided frequency spectrum S(ω), m²·s/rad.

  Pierson–Moskowitz (Pierson & Moskowitz 1964): S = α·g²·ω⁻⁵·exp(−β·(g/(U·ω))⁴), α = 8.1e-3, β = 0.74,
  U the wind speed at 19.5 m. JONSWAP multiplies it by ``jonswap_peak_factor``.
  """
  omega = np.asarray(omega, dtype=np.float64)
  out = np.zeros_like(omega)
  pos = omega > 1e-9
  w = omega[pos]
  w0 = GRAVITY / wind_speed
  s = PM_ALPHA * GRAVITY**2 * w**-5 * np.exp(-PM_BETA * (w0 / w) ** 4)
  if spectrum == "jonswap":
    s = s * jonswap_peak_factor(w, wind_speed, gamma)
  out[pos] = s
  return out


def spectrum_m0(wind_speed: float, spectrum: str, gamma: float) -> float:
  """Zeroth moment m0 = ∫S(ω)dω, m². Pierson–Moskowitz has m0 = α·U⁴/(4β·g²), so Hs = 4√m0 ≈ 0.209·U²/g."""
  if spectrum == "pierson_moskowitz":
    return PM_ALPHA * wind_speed**4 / (4.0 * PM_BETA * GRAVITY**2)
  wp_ = peak_frequency(wind_speed)
  w = np.linspace(0.2 * wp_, 40.0 * wp_, 200_001)
  return float(np.trapezoid(frequency_spectrum(w, wind_speed, spectrum, gamma), w))


def cell_variance(opt: FFTOption, wind_speed: float, subsamples: int = 4) -> np.ndarray:
  """Variance of the surface carried by each wavenumber cell, m², shape (N, N), index [m_x, m_y].

  F(k) = S(ω)·D(θ − θ_w)·(dω/dk)/k with ω = √(g·k) (deep water) is the variance density over the k-plane;
  for Pierson–Moskowitz it is α/(2k⁴)·exp(−β·g²/(U⁴k²)) (the same S in k; Tessendorf 2001, §3.3, writes
  spectra so), and D = N_s·(cos²(θ/2))^s with cos θ = k̂·(wind direction), which saves each point an arctan2
  and a cosine (3× faster at 1024²). Each cell's share is F averaged over ``subsamples``² points of the cell
  times Δk². The mean and the Nyquist row and column carry none.
  """
  n, size = opt.resolution, opt.size
  dk = 2.0 * math.pi / size
  m = np.fft.fftfreq(n, d=1.0 / n)  # 0, 1, …, N/2−1, −N/2, …, −1
  offsets = (np.arange(subsamples) + 0.5) / subsamples - 0.5
  wind = math.radians(opt.wind_direction)
  wind_x, wind_y = math.cos(wind), math.sin(wind)
  cutoff = PM_BETA * (GRAVITY / wind_speed**2) ** 2  # β·g²/U⁴, 1/m²
  s = opt.spreading
  spreading_norm = math.gamma(s + 1.0) / (2.0 * math.sqrt(math.pi) * math.gamma(s + 0.5))
  total = np.zeros((n, n))
  with np.errstate(divide="ignore", invalid="ignore"):  # k = 0 only in the mean's cell (odd subsamples), zeroed below
    for ox in offsets:
      kx = ((m + ox) * dk)[:, None]
      for oy in offsets:
        ky = ((m + oy) * dk)[None, :]
        k2 = kx * kx + ky * ky
        inv_k2 = 1.0 / k2
        density = (0.5 * PM_ALPHA) * inv_k2 * inv_k2 * np.exp(-cutoff * inv_k2)
        if opt.spectrum == "jonswap":
          density *= jonswap_peak_factor(np.sqrt(GRAVITY * np.sqrt(k2)), wind_speed, opt.gamma)
        cos2_half = np.maximum(0.5 + 0.5 * (kx * wind_x + ky * wind_y) * np.sqrt(inv_k2), 0.0)  # cos²(θ/2)
        total += density * cos2_half**s
  total *= spreading_norm * dk * dk / subsamples**2
  total[0, 0] = 0.0
  total[n // 2, :] = 0.0
  total[:, n // 2] = 0.0
  return total


def _held_by(n_surface: int, n: int) -> np.ndarray:
  """(N, N) bool: the cells of the surface's N grid (FFT order) that an n² grid of the same patch holds."""
  m = np.abs(np.fft.fftfreq(n_surface, d=1.0 / n_surface))
  return (m[:, None] < n // 2) & (m[None, :] < n // 2)


SETDOWN_SAMPLES = 129
"""Depths of the ``setdown_correction`` table, spaced as j² so that they crowd near the surface."""
SETDOWN_REACH = 12.0
"""Deepest depth of that table, in units of 1/κ_min (the slowest decay): e^{−12} of the shallowest value."""


def correction_depths(reach: float, samples: int) -> np.ndarray:
  """Depths (m) of the correction tables (``setdown_correction``, ``stretch_drift_correction``,
  ``split_drift_correction``): reach·(j/(M − 1))², M = ``samples``, which ``_correction_place`` inverts."""
  return reach * (np.arange(samples) / (samples - 1)) ** 2


def setdown_correction(variance: np.ndarray, k: np.ndarray, decay: np.ndarray, label_ratio: np.ndarray):
  """The table of C(d), m, that turns the stretched wave head's second-order mean into linear theory's:
  (C at d_j = D·(j/(M − 1))² m under the mean level, D m), for components of variance var = a²/2 (m²),
  wavenumber k (rad/m), head decay κ (rad/m: k, or the peak's for the FFT sea without depth layers) and
  horizontal label displacement λ·a (λ: the FFT sea's choppiness, a Gerstner wave's Q).

  The head h = (level − z) + Σ a·cos θ(x0)·e^{κ(z − η)} (Wheeler stretching, at the surface label x0) has, at a
  fixed depth, the mean −Σ (κ + λ·k)·var·e^{κz} (the stretch's η·∂h/∂z and the label's D·∇h, both second
  order). Its vertical gradient, averaged along the water's orbits (displacements a·e^{κz}), is then
  −1 + Σ var·((k + κ)·κ·e^{2κz} − (κ + λk)·κ·e^{κz}), where potential flow has exactly −1 (a water particle has
  no mean acceleration; the Bernoulli term −|u|²/2g gives the e^{2κz} part, e.g. Dean & Dalrymple 1991,
  *Water Wave Mechanics*, §3.6): a neutrally buoyant body riding the orbits rose at 0.1 m/s 20 m under a sea of
  Hs 8 m, and one held still felt the e^{κz} excess where second-order theory has e^{2κz}. Adding

      C(d) = Σ var·((κ + λk)·(e^{−κd} − 1) − (k + κ)/2·(e^{−2κd} − 1)),   d = level − z > 0,

  makes the orbit average exactly −1 and the fixed-point mean gradient −1 − Σ (k + κ)·κ·var·e^{2κz}, linear
  theory's second order. Taken at the depth under the surface, C(η − z), as the head is stretched (the
  shift changes it at third order only), it is zero at the surface with the head (``setdown``)."""
  keep = variance > 0.0
  variance, k, decay, label_ratio = (np.asarray(a, np.float64).ravel()[keep.ravel()]
                                     for a in (variance, k, decay, label_ratio))
  if not variance.size:
    return np.zeros(2, np.float32), 1.0
  reach = SETDOWN_REACH / float(decay.min())
  depths = correction_depths(reach, SETDOWN_SAMPLES)
  first = variance * (decay + label_ratio * k)
  second = variance * 0.5 * (k + decay)
  table = [float(np.dot(first, np.expm1(-decay * d)) - np.dot(second, np.expm1(-2.0 * decay * d))) for d in depths]
  return np.array(table, np.float32), reach


def stretch_drift_correction(variance: np.ndarray, k: np.ndarray, khat: np.ndarray, decay: np.ndarray,
                             peak_wavenumber: float, reach: float, samples: int) -> np.ndarray:
  """The mean horizontal current that the FFT sea's stretched velocity carries at a fixed depth d (m) under
  the mean level, (M, 2) float32 m/s at the ``setdown_correction`` table's M = ``samples`` depths
  reach·(j/(M − 1))² (reach m), for components of variance var (m²) along k̂ at wavenumber k (rad/m) whose
  fields decay as e^{−κ·d} (``decay``, rad/m), k_p (rad/m) the peak's: the queries subtract it
  (``stretch_drift``).

  A component's velocity u·e^{−κ(η − z)}, times the peak wave's stretch e^{k_p(η − level)} under the mean
  level (``_velocity_stretch``), is linear theory's u·e^{κ(z − level)}·(1 + (k_p − κ)·(η − level)) to
  second order, and η is in phase with u, so its mean at a fixed point is

      C(d) = Σ k̂·ω·var·(k_p − κ)·e^{−κ·d},   d = level − z ≥ 0,

  where linear theory's irrotational field has none (its particles' mean motion is the Stokes drift, which
  the field keeps: ``velocity_profile``): −0.016 m/s 2 m under the default sea, 0.4 of the Stokes drift
  there (tested, with C the patch's own components). Zero for one decay wavenumber (k_p for all)."""
  keep = variance > 0.0
  weight = (variance * np.sqrt(GRAVITY * k) * (peak_wavenumber - decay))[keep]
  direction = khat.reshape(-1, 2)[keep.ravel()]
  depths = correction_depths(reach, samples)
  return np.array([(weight * np.exp(-decay[keep] * d)) @ direction for d in depths], np.float32)


def split_drift_correction(variance: np.ndarray, k: np.ndarray, khat: np.ndarray, choppiness: float, split: int,
                           surface_weight: np.ndarray) -> np.ndarray:
  """The mean horizontal current, (M, 2) float32 m/s at the ``setdown_correction`` table's depths, that the
  short waves' velocity taken at the surface label carries at fixed points (``VELOCITY_SPLIT_PHASE``): over a
  patch at a fixed depth a field f sampled at the label a(x), x = a + λ·D(a), averages to
  ⟨f·(1 + λ·∇·D)⟩ over the labels, and for a component of variance var (m², along k̂ at wavenumber k in
  rad/m) of velocity k̂·ω·A·cos θ and displacement −k̂·A·sin θ that is −λ·k̂·ω·k·var. The surface level carries
  them with ``surface_weight`` (M,) at those depths (the queries' weight of level 0), so

      C(d) = −λ·w₀(d)·Σ_{k not held by the split grid} k̂·ω·k·var,

  which the queries subtract with the stretch's (``stretch_drift_correction``): the patch's mean 1.2 m under
  the default sea −0.0024 m/s before, −0.0007 with it; particles 0.3 m under its surface drift at +1.6% of the
  Stokes drift, −7.1% before (tested). ``variance``, k and ``khat`` are the surface grid's (N, N); ``split``
  is n of the split grid."""
  short = (~_held_by(k.shape[0], split)) & (variance > 0.0)
  weight = (variance * np.sqrt(GRAVITY * k) * k)[short]
  mean = weight @ khat.reshape(-1, 2)[short.ravel()]
  return (-choppiness * np.outer(surface_weight, mean)).astype(np.float32)


def layer_depths(opt: FFTOption, peak_wavenumber: float, variance: np.ndarray, k: np.ndarray) -> list[tuple[float, int]]:
  """(depth d_j under the surface in m, grid resolution n_j) of each depth layer of an FFT sea (see
  ``LAYER_TOP_DEPTH``): d_j = d₁·2^{j−1} down to ``LAYER_REACH``/k_min, n_j the coarsest power of two ≥
  ``LAYER_MIN_RESOLUTION`` that holds the wavenumbers up to ``LAYER_CUTOFF``/d_j, at most N, and N/2 where
  that drops little (``LAYER_COARSENING``). ``variance`` and k (rad/m) are the surface grid's (N, N)."""
  k_min = 2.0 * math.pi / opt.size
  n_surface = opt.resolution
  coarse = n_surface // LAYER_COARSENING
  dropped = ~_held_by(n_surface, coarse)
  velocity_variance = variance * GRAVITY * k  # var·ω²
  depth = LAYER_TOP_DEPTH / peak_wavenumber
  layers = []
  while True:
    n = 2 ** math.ceil(math.log2(max(opt.size * LAYER_CUTOFF / (math.pi * depth), 1.0)))
    n = min(n_surface, max(LAYER_MIN_RESOLUTION, n))
    if n > coarse >= LAYER_MIN_RESOLUTION and n_surface > LAYER_FULL_RESOLUTION:
      at_depth = velocity_variance * np.exp(-2.0 * k * depth)
      if at_depth[dropped].sum() <= LAYER_DROPPED_VARIANCE * at_depth.sum():
        n = coarse
    layers.append((depth, n))
    if depth * k_min >= LAYER_REACH or len(layers) == LAYER_MAX:
      return layers
    depth *= LAYER_RATIO


def velocity_split_resolution(opt: FFTOption, rms_height: float) -> int:
  """n of the grid that holds the FFT sea's long-wave velocity, whose wavenumbers |k_x|, |k_y| < π·n/L the
  queries take at the point and the rest at the surface label (``VELOCITY_SPLIT_PHASE``): the largest power of
  two with π·n/L·λ·σ_η within that phase, at least ``LAYER_MIN_RESOLUTION``; 0 where that is the whole surface
  grid (every component at the point) or the sea is not choppy. ``rms_height`` σ_η in m."""
  shift = opt.choppiness * rms_height
  if shift <= 0.0:
    return 0
  n = 2 ** math.floor(math.log2(max(VELOCITY_SPLIT_PHASE * opt.size / (math.pi * shift), 1.0)))
  n = max(n, LAYER_MIN_RESOLUTION)
  return n if n < opt.resolution else 0


def gerstner_at_label(waves) -> np.ndarray:
  """(n,) int32: 1 for each Gerstner component whose velocity takes the surface label's phase, 0 for the point's
  (``VELOCITY_SPLIT_PHASE``): those whose phase k·σ the other components' rms horizontal displacement
  σ = (Σ_j (Q_j·A_j)²/2)^½ would shift by more than that. A component's own displacement shifts only the
  shape of its trochoid, so a single wave keeps the point's phase, whatever its steepness. Such a component's
  mean at fixed points, −(Q/2)·k·ω·A²·d̂ times its depth profile (``split_drift_correction`` for one
  component, whose own displacement alone correlates with it), is taken out in the query."""
  shift2 = np.array([(w.steepness * w.amplitude) ** 2 / 2.0 for w in waves])
  k = np.array([2.0 * math.pi / w.wavelength for w in waves])
  return (k * np.sqrt(np.maximum(shift2.sum() - shift2, 0.0)) > VELOCITY_SPLIT_PHASE).astype(np.int32)


def layer_attenuation(k: np.ndarray, depth: float, n: int) -> np.ndarray:
  """e^{−k·d} (n, n) at the wavenumbers of an n² layer ``depth`` m down, whose rows and columns are the
  surface grid's wavenumber indices −n/2…n/2 − 1 (in FFT order) and whose wavenumbers k (N, N, rad/m) it
  takes. The layer's Nyquist row and column carry none, as the surface's do: there a cell would mirror onto
  itself."""
  index = np.fft.fftfreq(n, d=1.0 / n).astype(np.int64) % k.shape[0]
  attenuation = np.exp(-k[np.ix_(index, index)] * depth)
  attenuation[n // 2, :] = 0.0
  attenuation[:, n // 2] = 0.0
  return attenuation


SNAPSHOT_VELOCITY_RTOL = 0.02
"""Largest rms error, relative, of the water velocity midway between two FFT snapshots (``snapshot_error``)
that ``Ocean.fft`` takes without a warning: 3e-5 for the default sea at its ``ocean_dt`` of 0.1 s, 2% at
0.5 s; at 2 s the sea's Hs midway between snapshots was 8% under its value at them, at 10 s twice it."""


def snapshot_error(variance: np.ndarray, k: np.ndarray, ocean_dt: float) -> float:
  """Relative rms error of the water velocity midway between snapshots ``ocean_dt`` s apart, over the sea's
  velocity variance var·ω² (``variance`` and k, rad/m, of its grid): per component, the cubic Hermite
  interpolant of e^{iωt} from its values and rates at the two snapshots, (1 + e^{iθ})/2 + iθ·(1 − e^{iθ})/8 at
  the middle, against e^{iθ/2}, θ = ω·Δt."""
  omega = np.sqrt(GRAVITY * k)
  turn = np.exp(1j * omega * ocean_dt)
  middle = (1.0 + turn) / 2.0 + 1j * omega * ocean_dt * (1.0 - turn) / 8.0
  error2 = np.abs(middle * np.exp(-0.5j * omega * ocean_dt) - 1.0) ** 2
  weight = variance * omega**2
  total = weight.sum()
  return float(math.sqrt((weight * error2).sum() / total)) if total > 0.0 else 0.0


LAYER_WEIGHT_SAMPLES = 17
"""Depths per interval between two levels at which ``layer_weights`` tabulates the weights (linear between)."""


def layer_weights(variance: np.ndarray, k: np.ndarray, layers: list[tuple[float, int]]) -> np.ndarray:
  """Interpolation weights between depth levels, (L, ``LAYER_WEIGHT_SAMPLES``, 2) float32: for interval i
  (between level i, the surface for i = 0, and layer i) and depth d at fraction m/(M − 1) of it, the (α, β)
  that minimise the expected squared velocity error E|α·u_i + β·u_{i+1} − u(d)|² over the sea's random phases,
  Σ_k var_k·ω_k²·(α·e^{−k·d_i}·[k ∈ i] + β·e^{−k·d_{i+1}}·[k ∈ i + 1] − e^{−k·d})² (a 2×2 normal equation;
  [k ∈ j]: the wavenumbers level j's grid holds). ``variance`` and k are the surface grid's (N, N)."""
  n = variance.shape[0]
  held = [np.ones((n, n), bool)] + [_held_by(n, nl) for _, nl in layers]
  depths = [0.0] + [d for d, _ in layers]
  weight = (variance * GRAVITY * k).ravel()  # var·ω²
  kk = k.ravel()
  out = np.zeros((len(layers), LAYER_WEIGHT_SAMPLES, 2))
  for i in range(len(layers)):
    upper = np.exp(-kk * depths[i]) * held[i].ravel()
    lower = np.exp(-kk * depths[i + 1]) * held[i + 1].ravel()
    normal = np.array([[np.dot(weight, upper * upper), np.dot(weight, upper * lower)],
                       [np.dot(weight, upper * lower), np.dot(weight, lower * lower)]])
    for j, f in enumerate(np.linspace(0.0, 1.0, LAYER_WEIGHT_SAMPLES)):
      target = np.exp(-kk * (depths[i] + f * (depths[i + 1] - depths[i])))
      rhs = [np.dot(weight, upper * target), np.dot(weight, lower * target)]
      out[i, j] = np.linalg.lstsq(normal, rhs, rcond=None)[0]  # singular where a level carries nothing there
    out[i, 0], out[i, -1] = (1.0, 0.0), (0.0, 1.0)  # the levels themselves (the solve gives them to round-off)
  return out.astype(np.float32)


# ----------------------------------------------------------------------------------------------------------
# 3. Snapshots on the device
# ----------------------------------------------------------------------------------------------------------


@wp.func
def _cmul(a: wp.vec2, b: wp.vec2) -> wp.vec2:
  return wp.vec2(a[0] * b[0] - a[1] * b[1], a[0] * b[1] + a[1] * b[0])


@wp.func
def _conj(a: wp.vec2) -> wp.vec2:
  return wp.vec2(a[0], -a[1])


@wp.func
def _times_i(a: wp.vec2) -> wp.vec2:
  return wp.vec2(-a[1], a[0])


TWO_PI_F64 = wp.constant(wp.float64(2.0 * math.pi))
INV_TWO_PI_F64 = wp.constant(wp.float64(1.0 / (2.0 * math.pi)))
"""2π and 1/(2π) as float64 constants: written in a kernel, ``wp.float64(2.0 * wp.pi)`` is float32's 2π
(off by 1.7e-7 rad), which would shift a phase by that much per period of ω·t."""


@wp.func
def _phase(omega: wp.float64, t: wp.float64) -> float:
  """ω·t reduced modulo 2π in float64, rad: phases stay exact to float32 round-off (1e-7 rad) after 30 years
  of simulated time. The quotient is a product with 1/(2π): where it rounds across an integer the result
  is off by a whole 2π, the same angle; a float64 division in its place made a 12-component Gerstner query
  6% slower on one CPU core."""
  phase = omega * t
  return float(phase - TWO_PI_F64 * wp.floor(phase * INV_TWO_PI_F64))


HALF_PI_F64 = wp.constant(wp.float64(0.5 * math.pi))
INV_HALF_PI_F64 = wp.constant(wp.float64(2.0 / math.pi))


@wp.func
def _phasor(omega: wp.float64, t: wp.float64) -> wp.vec2:
  """e^{−iωt} as (cos ωt, −sin ωt), within 1e-7 of float64's (ω in rad/s, t in s). ω·t is reduced to
  r ∈ [−π/4, π/4] and a quadrant q (mod 4) in float64, so it stays exact at late times as ``_phase`` does; sin r
  and cos r are the minimax polynomials of Cephes' sinf and cosf (Moshier 1989, *Methods and Programs for
  Mathematical Functions*, §6.6); the quadrant's swap and signs are arithmetic. With no branch or call, LLVM
  vectorises it across the lanes of ``_spectrum_lanes_kernel``; libm's cosf and sinf, one call each, took
  1.2 ms of a 256² snapshot's spectrum on one CPU core at t > 0."""
  x = omega * t
  turns = wp.floor(x * INV_HALF_PI_F64 + wp.float64(0.5))
  r = float(x - turns * HALF_PI_F64)
  q = float(turns - wp.float64(4.0) * wp.floor(turns * wp.float64(0.25)))  # 0, 1, 2 or 3
  r2 = r * r
  sin_r = r + r * r2 * (-1.6666654611e-1 + r2 * (8.3321608736e-3 + r2 * (-1.9515295891e-4)))
  cos_r = 1.0 - 0.5 * r2 + r2 * r2 * (4.166664568298827e-2 + r2 * (-1.388731625493765e-3 + r2 * 2.443315711809948e-5))
  half_q = wp.floor(q * 0.5)
  odd = q - 2.0 * half_q  # cos(r + qπ/2) and sin(r + qπ/2) swap sin r and cos r for odd q
  q_next = q + 1.0
  cos_sign = 1.0 - 2.0 * wp.floor((q_next - 4.0 * wp.floor(q_next * 0.25)) * 0.5)  # −1 for q = 1, 2
  sin_sign = 1.0 - 2.0 * half_q  # −1 for q = 2, 3
  return wp.vec2((cos_r + odd * (sin_r - cos_r)) * cos_sign, -(sin_r + odd * (cos_r - sin_r)) * sin_sign)


@wp.kernel
def _plan_kernel(
  # In:
  clock: wp.array(dtype=wp.float64),
  ocean_dt: wp.float64,
  # Out:
  slot_index_out: wp.array(dtype=wp.int64),
  work_index_out: wp.array(dtype=wp.int64),
  target_out: wp.array(dtype=int),
  dirty_out: wp.array(dtype=int),
  pair_out: wp.array(dtype=int),
):
  """Chooses the snapshots j and j+1 that bracket the clock, in slots 0 and 1 by parity (snapshot j in slot
  j mod 2, so one of them carries over as the clock advances); marks the slots that must be recomputed."""
  s = wp.tid()
  t = clock[0]
  jf = wp.floor(t / ocean_dt)
  if not finite_time(t) or wp.abs(jf) > wp.float64(MAX_SNAPSHOT):  # out of range: keep the last snapshots
    dirty_out[s] = 0
    return
  j = wp.int64(jf)
  parity = int(((j % wp.int64(2)) + wp.int64(2)) % wp.int64(2))
  need = j
  if parity != s:
    need = j + wp.int64(1)
  dirty_out[s] = int(slot_index_out[s] != need)
  slot_index_out[s] = need
  work_index_out[s] = need
  target_out[s] = s
  if s == 0:
    pair_out[0] = parity
    pair_out[1] = 1 - parity


layer_cell_vec = wp.types.vector(length=8, dtype=int)
"""Where the spectrum kernel writes a depth layer's cells (``_FFTDeviceState``): (n, float offsets of the real
and imaginary parts of input cell 0 and the stride of a cell in ``fft.InverseFFT2.in_cell``, offset of the
layer's rows in the row table and of its e^{−k·d} table, its first block, the blocks per snapshot of its
transform)."""


@wp.func
def _signed_index(m: int, n: int) -> int:
  """Wavenumber index m of an N grid as −N/2…N/2 (N/2 for the Nyquist cell)."""
  if m > n / 2:
    return m - n
  return m


@wp.func
def _put_cell(re_out: wp.array2d(dtype=float), im_out: wp.array2d(dtype=float), row: int, n: int, column: int,
              z0: wp.vec2, z1: wp.vec2, z2: wp.vec2):
  """The three packed fields of a cell, in blocks N rows apart (``fft.InverseFFT2``'s input)."""
  re_out[row, column] = z0[0]
  im_out[row, column] = z0[1]
  re_out[row + n, column] = z1[0]
  im_out[row + n, column] = z1[1]
  re_out[row + 2 * n, column] = z2[0]
  im_out[row + 2 * n, column] = z2[1]


@wp.func
def _put_layer_cells(layers: int, layer_cell: wp.array(dtype=layer_cell_vec), layer_row_of: wp.array(dtype=int),
                     layer_attenuation: wp.array(dtype=float), layer_in: wp.array(dtype=float), s: int, sx: int,
                     sy: int, z0: wp.vec2, z1: wp.vec2, z2: wp.vec2):
  """Cell (sx, sy) (signed indices) of snapshot block s in each depth layer that holds it: the surface's packed
  fields times the layer's e^{−k·d}, which is real, so it carries through the packing. (The split grid, last,
  may be finer than the deepest layers, so a layer that lacks the cell does not end the loop.)"""
  ax = wp.abs(sx)
  ay = wp.abs(sy)
  for l in range(layers):
    cell = layer_cell[l]
    n = cell[0]
    half = n >> 1
    if ax > half or ay > half:
      continue
    lx = sx
    if sx < 0:
      lx = sx + n
    ly = sy
    if sy < 0:
      ly = sy + n
    a = layer_attenuation[cell[5] + lx * n + ly]
    row = (cell[6] + s * cell[7]) * n + layer_row_of[cell[4] + lx]
    e = (row * n + ly) * cell[3]
    block = n * n * cell[3]  # the next field's block: N rows on
    layer_in[cell[1] + e] = z0[0] * a
    layer_in[cell[2] + e] = z0[1] * a
    layer_in[cell[1] + e + block] = z1[0] * a
    layer_in[cell[2] + e + block] = z1[1] * a
    layer_in[cell[1] + e + 2 * block] = z2[0] * a
    layer_in[cell[2] + e + 2 * block] = z2[1] * a


@wp.func
def _packed_fields(h: wp.vec2, hdot: wp.vec2, kh: wp.vec2):
  """(η + i·∂η/∂t, Dx + i·Dy, ∂Dx/∂t + i·∂Dy/∂t) of one cell, each the spectrum of a complex field whose
  real and imaginary parts are real fields."""
  return (h + _times_i(hdot), _times_i(h) * kh[0] - h * kh[1], _times_i(hdot) * kh[0] - hdot * kh[1])


@wp.kernel
def _spectrum_kernel(
  # Ocean:
  h0: wp.array2d(dtype=wp.vec2),
  omega: wp.array2d(dtype=wp.float64),
  khat: wp.array2d(dtype=wp.vec2),
  work_index: wp.array(dtype=wp.int64),
  dirty: wp.array(dtype=int),
  ocean_dt: wp.float64,
  n: int,
  chunk: int,
  row_of: wp.array(dtype=int),
  # Depth layers:
  layers: int,
  layer_cell: wp.array(dtype=layer_cell_vec),
  layer_row_of: wp.array(dtype=int),
  layer_attenuation: wp.array(dtype=float),
  # Out:
  spec_re_out: wp.array2d(dtype=float),
  spec_im_out: wp.array2d(dtype=float),
  layer_in_out: wp.array(dtype=float),
):
  """The spectra of a snapshot in the tile FFT's layout (CUDA's; ``_spectrum_lanes_kernel`` fills the CPU's
  vector layout): h(k,t) = h0(k)·e^{−iωt} + h0*(−k)·e^{iωt} (Tessendorf 2001, eq. 26, waves travelling along
  +k; ``_spectrum_cell``), the choppy displacement D(k) = i·k̂·h (eq. 29) and their time derivatives, packed in
  pairs of real fields (``_packed_fields``), for the surface and, attenuated, for each of ``layers`` depth
  layers (``_put_layer_cells``). Each thread does a cell k and its mirror −k, as the fields are real:
  h(−k,t) = h(k,t)*, the same sums in the other order, so half the phases are evaluated. Threads run over rows
  k_x = 0…N/2 (of rows 0 and N/2, which mirror onto themselves, the cells k_y ≤ N/2), each doing ``chunk``
  consecutive cells of its row (the whole row on the CPU device, where per-thread overhead dominates; one cell
  on CUDA). ω is float64, so that a phase stays exact at late times (``_phasor``; a float32 ω, off by 3e-8 of
  itself, moves a wave 15 cm in 116 days)."""
  s, mx, c = wp.tid()
  if dirty[s] == 0:
    return
  t = wp.float64(work_index[s]) * ocean_dt
  base = s * 3 * n
  half = n / 2
  mirror_x = (n - mx) % n
  sx = _signed_index(mx, n)
  row, mirror_row = base + row_of[mx], base + row_of[mirror_x]  # loaded once: the stores might alias them
  for my in range(c * chunk, (c + 1) * chunk):
    if (mx == 0 or mx == half) and my > half:
      continue
    mirror_y = (n - my) % n
    sy = _signed_index(my, n)
    w = omega[mx, my]
    e = _phasor(w, t)
    a = _cmul(h0[mx, my], e)
    b = _cmul(_conj(h0[mirror_x, mirror_y]), _conj(e))
    h = a + b
    hdot = _times_i(a - b) * (-float(w))
    z0, z1, z2 = _packed_fields(h, hdot, khat[mx, my])
    _put_cell(spec_re_out, spec_im_out, row, n, my, z0, z1, z2)
    m0, m1, m2 = _packed_fields(_conj(h), _conj(hdot), khat[mirror_x, mirror_y])
    _put_cell(spec_re_out, spec_im_out, mirror_row, n, mirror_y, m0, m1, m2)
    _put_layer_cells(layers, layer_cell, layer_row_of, layer_attenuation, layer_in_out, s, sx, sy, z0, z1, z2)
    _put_layer_cells(layers, layer_cell, layer_row_of, layer_attenuation, layer_in_out, s, -sx, -sy, m0, m1, m2)


SPECTRUM_LANES_CPU_FLAGS = "-march=native"
"""Clang flags of ``_spectrum_lanes_kernel``: LLVM's default inlining and SLP depth, under which its lanes are
vectorised (Warp's default flags, SLP depth 4, left them scalar: 1.14 against 0.23 ms at 256²)."""


@wp.func
def _spectrum_cell(omega: wp.float64, t: wp.float64, h0: wp.vec2, h0_minus: wp.vec2, kh: wp.vec2):
  """``_packed_fields`` of cell k at time t (s): h = h0(k)·e^{−iωt} + h0*(−k)·e^{iωt} and ∂h/∂t, from
  ``h0_minus`` = h0*(−k) (Tessendorf 2001, eq. 26). ``_spectrum_kernel`` writes the same sums out, as it also
  packs the mirror cell's fields from h and ∂h/∂t: split into a function returning those two (as a pair or
  one vector), the lanes kernel was 1.4–7 times slower, its lanes no longer vectorised together."""
  e = _phasor(omega, t)
  a = _cmul(h0, e)
  b = _cmul(h0_minus, _conj(e))
  return _packed_fields(a + b, _times_i(a - b) * (-float(omega)), kh)


@wp.kernel(module="unique", module_options={"enable_backward": False, "cpu_compiler_flags": SPECTRUM_LANES_CPU_FLAGS})
def _spectrum_lanes_kernel(
  # Ocean, by rows k_x of vectors along k_y:
  omega: wp.array2d(dtype=lane_f64),
  h0_re: wp.array2d(dtype=lane_vector),
  h0_im: wp.array2d(dtype=lane_vector),
  h0_minus_re: wp.array2d(dtype=lane_vector),
  h0_minus_im: wp.array2d(dtype=lane_vector),
  khat_x: wp.array2d(dtype=lane_vector),
  khat_y: wp.array2d(dtype=lane_vector),
  work_index: wp.array(dtype=wp.int64),
  dirty: wp.array(dtype=int),
  ocean_dt: wp.float64,
  n: int,
  row_of: wp.array(dtype=int),
  # Out:
  spec_re_out: wp.array2d(dtype=lane_vector),
  spec_im_out: wp.array2d(dtype=lane_vector),
):
  """``_spectrum_kernel`` for ``fft.InverseFFT2``'s vector layout (the CPU's): row k_x of work block s,
  ``LANES`` cells k_y at a time, each lane by ``_spectrum_cell``, which LLVM vectorises across the lanes (AVX2).
  Every cell evaluates its own phase, from tables laid out by lanes (h0*(−k) among them), where the scalar
  kernel pairs each cell with its mirror: on one CPU core, 0.23 against 1.2 ms for a 256² snapshot."""
  s, mx = wp.tid()
  if dirty[s] == 0:
    return
  t = wp.float64(work_index[s]) * ocean_dt
  row = s * 3 * n + row_of[mx]
  for v in range(n / LANES):
    w = omega[mx, v]
    ar = h0_re[mx, v]
    ai = h0_im[mx, v]
    br = h0_minus_re[mx, v]
    bi = h0_minus_im[mx, v]
    kx = khat_x[mx, v]
    ky = khat_y[mx, v]
    z0r, z0i, z1r, z1i = lane_vector(), lane_vector(), lane_vector(), lane_vector()
    z2r, z2i = lane_vector(), lane_vector()
    for lane in range(LANES):
      z0, z1, z2 = _spectrum_cell(w[lane], t, wp.vec2(ar[lane], ai[lane]), wp.vec2(br[lane], bi[lane]),
                                  wp.vec2(kx[lane], ky[lane]))
      z0r[lane] = z0[0]
      z0i[lane] = z0[1]
      z1r[lane] = z1[0]
      z1i[lane] = z1[1]
      z2r[lane] = z2[0]
      z2i[lane] = z2[1]
    spec_re_out[row, v] = z0r
    spec_im_out[row, v] = z0i
    spec_re_out[row + n, v] = z1r
    spec_im_out[row + n, v] = z1i
    spec_re_out[row + 2 * n, v] = z2r
    spec_im_out[row + 2 * n, v] = z2i


@wp.kernel
def _pack_kernel(
  field_re: wp.array2d(dtype=float), field_im: wp.array2d(dtype=float), dirty: wp.array(dtype=int),
  target: wp.array(dtype=int), n: int, count: int, first: int, chunk: int, grid_shape: wp.array(dtype=wp.vec2i),
  grid_out: wp.array(dtype=vec6)
):
  """Grid ``first`` + q (``grid_shape``: its offset in ``grid_out`` and n) gets at slot target[s], node
  (iy, ix), (η, Dx, Dy, ∂η/∂t, ∂Dx/∂t, ∂Dy/∂t) of work block s from the three packed fields of its transform's
  blocks s·3·count + 3q…, which the inverse FFT left as [iy, ix]. (The surface: one grid, count 1.) For the
  tile FFT's layout (CUDA's) and cells per thread; the CPU's vector layout takes ``_pack_rows_kernel``."""
  sq, iy, c = wp.tid()
  s = sq / count
  if dirty[s] == 0:
    return
  r = sq * 3 * n + iy  # block s·3·count + 3q
  out = grid_shape[first + sq - s * count][0] + target[s] * n * n + iy * n
  for ix in range(c * chunk, (c + 1) * chunk):
    grid_out[out + ix] = vec6(field_re[r, ix], field_re[r + n, ix], field_im[r + n, ix], field_im[r, ix],
                              field_re[r + 2 * n, ix], field_im[r + 2 * n, ix])


_PACK_ROW_CPP = f"""
{VECTOR_BRANCH_CPP}
{VECTOR_TYPE_CPP}
mjf_v8 v[8];
v[6] = v[7] = mjf_v8{{0, 0, 0, 0, 0, 0, 0, 0}};  // two spare rows: each w[j] is a node and two unused floats
for (int ix = 0; ix < n; ix += 8) {{
  __builtin_memcpy(&v[0], &wp::index(field_re, r, ix), 32);  // the node order of vec6
  __builtin_memcpy(&v[1], &wp::index(field_re, r + n, ix), 32);
  __builtin_memcpy(&v[2], &wp::index(field_im, r + n, ix), 32);
  __builtin_memcpy(&v[3], &wp::index(field_im, r, ix), 32);
  __builtin_memcpy(&v[4], &wp::index(field_re, r + 2 * n, ix), 32);
  __builtin_memcpy(&v[5], &wp::index(field_im, r + 2 * n, ix), 32);
  {TRANSPOSE_8X8_CPP}
  for (int j = 0; j < 8; ++j) __builtin_memcpy(&wp::index(grid_out, out + ix + j), &w[j], 24);
}}
#else
for (int ix = 0; ix < n; ++ix) {{
  wp::vec_t<6, wp::float32>& node = wp::index(grid_out, out + ix);
  node.c[0] = wp::index(field_re, r, ix);
  node.c[1] = wp::index(field_re, r + n, ix);
  node.c[2] = wp::index(field_im, r + n, ix);
  node.c[3] = wp::index(field_im, r, ix);
  node.c[4] = wp::index(field_re, r + 2 * n, ix);
  node.c[5] = wp::index(field_im, r + 2 * n, ix);
}}
#endif
"""


@wp.func_native(_PACK_ROW_CPP)
def _pack_row(field_re: wp.array2d(dtype=float), field_im: wp.array2d(dtype=float), r: int, n: int, out: int,
              grid_out: wp.array(dtype=vec6)):
  """``_pack_kernel``'s row: grid_out[out + ix] for ix < n from row r of the three packed fields, 8 nodes at a
  time, their 6 fields loaded as vectors and transposed in registers (``fft.TRANSPOSE_8X8_CPP``). The rows
  must be contiguous floats (the CPU's vector layout) and n a multiple of 8."""
  ...


@wp.kernel
def _pack_rows_kernel(
  field_re: wp.array2d(dtype=float), field_im: wp.array2d(dtype=float), dirty: wp.array(dtype=int),
  target: wp.array(dtype=int), n: int, count: int, first: int, grid_shape: wp.array(dtype=wp.vec2i),
  grid_out: wp.array(dtype=vec6)
):
  """``_pack_kernel`` a row per thread through ``_pack_row``, for the CPU's vector layout: on one core 0.09
  against 0.21 ms for a 256² snapshot (which gathered and stored each node's six floats one at a time)."""
  sq, iy = wp.tid()
  s = sq / count
  if dirty[s] == 0:
    return
  out = grid_shape[first + sq - s * count][0] + target[s] * n * n + iy * n
  _pack_row(field_re, field_im, sq * 3 * n + iy, n, out, grid_out)


def _chunk(device, n: int) -> int:
  """Cells per thread of the elementwise FFT kernels: a whole row on the CPU, one on CUDA."""
  return n if not device.is_cuda else 1


# ----------------------------------------------------------------------------------------------------------
# 4. Queries (the single source of truth for every consumer)
# ----------------------------------------------------------------------------------------------------------


@wp.func
def _time_weights(ocean: OceanData, t: wp.float64):
  """The slots of the earlier and the later snapshot, and the cubic Hermite weights of (p0, ṗ0, p1, ṗ1) for
  the value and for its time derivative at time t. The snapshots' exact derivatives are the end slopes, and
  the rate is the derivative of the same interpolant, so height and velocity stay consistent and continuous."""
  slots = wp.vec2i(ocean.pair[0], ocean.pair[1])
  ja = ocean.slot_index[slots[0]]
  tau = float(t / ocean.ocean_dt - wp.float64(ja))  # float64: exact at any time
  if tau < -STALE_SNAPSHOTS or tau > 1.0 + STALE_SNAPSHOTS:
    # Snapshots of another time, or none yet: a kernel that queries without ``Ocean.refresh`` (or
    # ``refresh_from_clock``) at its time gets NaN water, not the sea frozen at the last refresh.
    nan = wp.vec4(wp.nan)
    return slots, nan, nan, nan
  tau = wp.clamp(tau, 0.0, 1.0)  # a query just past the pair (a finite difference in time) takes its end
  dt = float(ocean.ocean_dt)
  t2 = tau * tau
  t3 = t2 * tau
  value = wp.vec4(2.0 * t3 - 3.0 * t2 + 1.0, (t3 - 2.0 * t2 + tau) * dt, -2.0 * t3 + 3.0 * t2, (t3 - t2) * dt)
  d00 = (6.0 * t2 - 6.0 * tau) / dt
  rate = wp.vec4(d00, 3.0 * t2 - 4.0 * tau + 1.0, -d00, 3.0 * t2 - 2.0 * tau)
  a00 = (12.0 * tau - 6.0) / (dt * dt)
  accel = wp.vec4(a00, (6.0 * tau - 4.0) / dt, -a00, (6.0 * tau - 2.0) / dt)
  return slots, value, rate, accel


@wp.func
def _cell(ocean: OceanData, xy: wp.vec2):
  """Periodic bilinear cell of label xy: corner indices and fractions (in cells). N is a power of two, so the
  wrap of the cell index is a mask of its two's complement, negative indices included: one floor per axis,
  and no division or remainder. The fraction u − ⌊u⌋ is exact in float32, as is the float wrap it replaces
  (u − N·⌊u/N⌋), so both give the same fraction. In the CPU point kernel on the FFT sea the cell took 14%
  before, 10% now (line profile, ``benchmarks/profile_cpu.py --lines``)."""
  return _cell_at(ocean.cells_per_metre, ocean.resolution - 1, xy)


@wp.func
def _cell_at(cells_per_metre: float, mask: int, xy: wp.vec2):
  """``_cell`` on a grid of ``cells_per_metre`` (1/m) and mask N − 1."""
  u = wp.clamp(xy[0] * cells_per_metre, -CELL_INDEX_LIMIT, CELL_INDEX_LIMIT)  # the int conversion stays defined
  v = wp.clamp(xy[1] * cells_per_metre, -CELL_INDEX_LIMIT, CELL_INDEX_LIMIT)
  cu = wp.floor(u)
  cv = wp.floor(v)
  i0 = int(cu) & mask
  j0 = int(cv) & mask
  return i0, j0, (i0 + 1) & mask, (j0 + 1) & mask, u - cu, v - cv


@wp.func
def _fft_sample(ocean: OceanData, blended: bool, slots: wp.vec2i, value: wp.vec4, rate: wp.vec4, xy: wp.vec2) -> vec6:
  """(η, Dx, Dy, ∂η/∂t, ∂Dx/∂t, ∂Dy/∂t) at label xy: bilinear in space (periodic), Hermite in time: from
  the pre-blended grid ``now`` if ``blended`` (the weights are then unused), else from the two snapshots.
  Both are linear in the node values, so they agree to round-off."""
  i0, j0, i1, j1, fu, fv = _cell(ocean, xy)
  w00 = (1.0 - fu) * (1.0 - fv)
  w10 = fu * (1.0 - fv)
  w01 = (1.0 - fu) * fv
  w11 = fu * fv
  if blended:
    g = ocean.now
    return g[j0, i0] * w00 + g[j0, i1] * w10 + g[j1, i0] * w01 + g[j1, i1] * w11
  g = ocean.grid
  sa = slots[0]
  sb = slots[1]
  a = g[sa, j0, i0] * w00 + g[sa, j0, i1] * w10 + g[sa, j1, i0] * w01 + g[sa, j1, i1] * w11
  b = g[sb, j0, i0] * w00 + g[sb, j0, i1] * w10 + g[sb, j1, i0] * w01 + g[sb, j1, i1] * w11
  return _hermite(a, b, value, rate)


@wp.func
def _layer_sample(ocean: OceanData, layer: int, slots: wp.vec2i, value: wp.vec4, rate: wp.vec4, xy: wp.vec2) -> vec6:
  """``_fft_sample`` of depth layer ``layer`` (0-based, ``OceanData.layer_grid``) at xy, from its two
  snapshots: (ζ, ξx, ξy, ∂ζ/∂t, ∂ξx/∂t, ∂ξy/∂t), the particle displacement (m) and velocity (m/s) of linear
  theory there, ζ also the wave part of the pressure head (m)."""
  shape = ocean.layer_shape[layer]
  n = shape[1]
  i0, j0, i1, j1, fu, fv = _cell_at(ocean.layer_depth[layer][1], n - 1, xy)
  w00 = (1.0 - fu) * (1.0 - fv)
  w10 = fu * (1.0 - fv)
  w01 = (1.0 - fu) * fv
  w11 = fu * fv
  g = ocean.layer_grid
  r0 = j0 * n
  r1 = j1 * n
  a0 = shape[0] + slots[0] * n * n
  b0 = shape[0] + slots[1] * n * n
  a = g[a0 + r0 + i0] * w00 + g[a0 + r0 + i1] * w10 + g[a0 + r1 + i0] * w01 + g[a0 + r1 + i1] * w11
  b = g[b0 + r0 + i0] * w00 + g[b0 + r0 + i1] * w10 + g[b0 + r1 + i0] * w01 + g[b0 + r1 + i1] * w11
  return _hermite(a, b, value, rate)


@wp.func
def _layer_interval(ocean: OceanData, depth: float):
  """Where ``depth`` (m) lies among the depth levels, the surface (0) and the layers (j + 1 for layer j): the
  level above it and the weights of that level and the next, ``OceanData.layer_weights`` interpolated
  linearly (at depth ≤ 0: the surface, weights (1, 0)). Under the deepest layer: that layer, decayed as the
  patch's longest wave."""
  if ocean.layers == 0:  # ``Ocean.fft(depth_layers=False)``: every component decays as the peak does
    return 0, wp.exp(-ocean.decay * wp.max(depth, 0.0)), 0.0
  above, samples, fraction, _ = _layer_place(ocean, depth)
  if above == ocean.layers:
    return above, wp.exp(-ocean.deep_decay * (depth - ocean.layer_depth[above - 1][0])), 0.0
  w = ocean.layer_weights[above, samples] * (1.0 - fraction) + ocean.layer_weights[above, samples + 1] * fraction
  return above, w[0], w[1]


@wp.func
def _layer_place(ocean: OceanData, depth: float):
  """The level above ``depth`` (m), the weight table's sample below it, the fraction past it, and the table's
  samples per metre in that interval (1/m)."""
  above = int(0)
  upper = float(0.0)
  while above < ocean.layers and depth >= ocean.layer_depth[above][0]:
    upper = ocean.layer_depth[above][0]
    above += 1
  if above == ocean.layers:
    return above, int(0), 0.0, 0.0
  intervals = float(ocean.layer_weights.shape[1] - 1)
  length = ocean.layer_depth[above][0] - upper
  u = wp.clamp((depth - upper) / length, 0.0, 1.0) * intervals
  samples = wp.min(int(u), ocean.layer_weights.shape[1] - 2)
  return above, samples, u - float(samples), intervals / length


@wp.func
def _layer_interval_slope(ocean: OceanData, depth: float):
  """∂/∂depth (1/m) of ``_layer_interval``'s two weights at ``depth``."""
  if ocean.layers == 0:
    return -ocean.decay * wp.exp(-ocean.decay * wp.max(depth, 0.0)), 0.0
  above, samples, _, per_metre = _layer_place(ocean, depth)
  if above == ocean.layers:
    return -ocean.deep_decay * wp.exp(-ocean.deep_decay * (depth - ocean.layer_depth[above - 1][0])), 0.0
  step = (ocean.layer_weights[above, samples + 1] - ocean.layer_weights[above, samples]) * per_metre
  return step[0], step[1]


@wp.func
def _level_sample(ocean: OceanData, level: int, slots: wp.vec2i, value: wp.vec4, rate: wp.vec4, x0: wp.vec2,
                  surface: vec6) -> vec6:
  """The fields of depth level ``level`` (``_layer_interval``) at label x0; ``surface`` is level 0's."""
  if level == 0:
    return surface
  return _layer_sample(ocean, level - 1, slots, value, rate, x0)


@wp.func
def _level_weight(level: int, above: int, upper_weight: float, lower_weight: float) -> float:
  """The weight of depth level ``level`` in the interval below level ``above`` (``_layer_interval``)."""
  if level == above:
    return upper_weight
  if level == above + 1:
    return lower_weight
  return 0.0


@wp.func
def _fields_at_depth(ocean: OceanData, slots: wp.vec2i, value: wp.vec4, rate: wp.vec4, x0: wp.vec2,
                     surface: vec6, above: int, upper_weight: float, lower_weight: float) -> vec6:
  """The fields of ``_fft_sample`` at a depth between levels ``above`` and ``above`` + 1, with their weights
  (``_layer_interval``), for the label x0 whose sample at the surface is ``surface`` (same time weights). The
  loop's bound is not a constant, so that its one layer read is compiled once, not once per level."""
  out = vec6()
  for level in range(above, above + 1 + int(lower_weight != 0.0)):
    out += _level_sample(ocean, level, slots, value, rate, x0, surface) * _level_weight(level, above, upper_weight,
                                                                                      lower_weight)
  return out


@wp.func
def _split_surface(ocean: OceanData, blended: bool, slots: wp.vec2i, value: wp.vec4, rate: wp.vec4, xy: wp.vec2,
                   x0: wp.vec2, at_label: vec6) -> vec6:
  """The surface level's fields for the velocity at xy under choppy waves, whose label is x0 and whose sample
  there is ``at_label``: the long waves' (the split grid's, ``OceanData.split_layer``) at xy itself, the short
  waves' at x0 (``VELOCITY_SPLIT_PHASE``), u_long(xy) + u(x0) − u_long(x0). Without a split grid, the fields
  at xy (from the pre-blended grid if ``blended``)."""
  if ocean.split_layer < 0:
    return _fft_sample(ocean, blended, slots, value, rate, xy)
  return at_label + (_layer_sample(ocean, ocean.split_layer, slots, value, rate, xy)
                     - _layer_sample(ocean, ocean.split_layer, slots, value, rate, x0))


@wp.func
def _node(ocean: OceanData, layer: int, slots: wp.vec2i, value: wp.vec4, rate: wp.vec4, j: int, i: int) -> vec6:
  """Node (i, j) of the surface grid (``layer`` −1) or of layer ``layer``, Hermite in time (``_hermite``)."""
  if layer < 0:
    return _hermite(ocean.grid[slots[0], j, i], ocean.grid[slots[1], j, i], value, rate)
  shape = ocean.layer_shape[layer]
  n = shape[1]
  node = shape[0] + j * n + i
  return _hermite(ocean.layer_grid[node + slots[0] * n * n], ocean.layer_grid[node + slots[1] * n * n], value, rate)


@wp.func
def _sample_slopes(ocean: OceanData, layer: int, slots: wp.vec2i, value: wp.vec4, rate: wp.vec4, xy: wp.vec2):
  """(∂/∂x, ∂/∂y), per m, of the bilinear fields of the surface grid (``layer`` −1) or of layer ``layer`` at
  xy, with the time weights of ``_fft_sample``."""
  cells_per_metre = ocean.cells_per_metre
  mask = ocean.resolution - 1
  if layer >= 0:
    cells_per_metre = ocean.layer_depth[layer][1]
    mask = ocean.layer_shape[layer][1] - 1
  i0, j0, i1, j1, fu, fv = _cell_at(cells_per_metre, mask, xy)
  du, dv = _bilinear_steps(_node(ocean, layer, slots, value, rate, j0, i0),
                           _node(ocean, layer, slots, value, rate, j0, i1),
                           _node(ocean, layer, slots, value, rate, j1, i0),
                           _node(ocean, layer, slots, value, rate, j1, i1), fu, fv)
  return du * cells_per_metre, dv * cells_per_metre


@wp.func
def _split_surface_rate(ocean: OceanData, slots: wp.vec2i, value: wp.vec4, rate: wp.vec4, accel: wp.vec4,
                        xy: wp.vec2, x0: wp.vec2, label_rate: wp.vec2, du: vec6, dv: vec6) -> vec6:
  """∂/∂t at fixed xy of ``_split_surface``'s velocity, in rows 0–2 as the accel-weighted ``_fft_sample``
  has it (∂²(η, Dx, Dy)/∂t²): the short waves' part also moves with its label x0, at ``label_rate`` (m/s;
  ``_fft_label_rate``), so it adds their velocity's gradient at x0 times that rate; du, dv are the surface
  grid's slopes there (``_sample_slopes``)."""
  if ocean.split_layer < 0:
    return _fft_sample(ocean, False, slots, accel, accel, xy)
  split = ocean.split_layer
  out = (_fft_sample(ocean, False, slots, accel, accel, x0) + _layer_sample(ocean, split, slots, accel, accel, xy)
         - _layer_sample(ocean, split, slots, accel, accel, x0))
  du_long, dv_long = _sample_slopes(ocean, split, slots, value, rate, x0)
  for c in range(3):
    out[c] += (du[3 + c] - du_long[3 + c]) * label_rate[0] + (dv[3 + c] - dv_long[3 + c]) * label_rate[1]
  return out


@wp.func
def _velocity_stretch(ocean: OceanData, z: float, eta: float) -> float:
  """G = ``velocity_profile``(k_p)/e^{−k_p·(η − z)⁺}: the factor on the depth-stretched FFT velocity that gives
  its peak wave linear theory's profile by depth under the mean level, e^{k_p·(z − level)}, linearly
  extrapolated over it, and so the Stokes drift (``velocity_profile``); e^{k_p·(η − level)} under the mean
  level. With the velocity by depth under the mean level for every component, short waves in the trough of a
  long one lost their velocity but kept their height: a 1 cm plate was left 30 cm under the surface. Written
  with one exponent under the mean level: the quotient's two factors overflowed float32 once k_p·(η − z) > 88
  (300 m down in a 5 m/s sea), giving an infinite velocity."""
  k = ocean.decay
  stretched = wp.max(eta - z, 0.0)
  above_level = wp.min(z, eta) - ocean.level
  if above_level <= 0.0:
    return wp.exp(k * (above_level + stretched))
  return (1.0 + k * above_level) * wp.exp(k * stretched)


@wp.func
def _hermite(a: vec6, b: vec6, value: wp.vec4, rate: wp.vec4) -> vec6:
  out = vec6()
  for c in range(3):
    out[c] = value[0] * a[c] + value[1] * a[c + 3] + value[2] * b[c] + value[3] * b[c + 3]
    out[c + 3] = rate[0] * a[c] + rate[1] * a[c + 3] + rate[2] * b[c] + rate[3] * b[c + 3]
  return out


@wp.func
def _corner_surface(ocean: OceanData, slots: wp.vec2i, value: wp.vec4, j: int, i: int) -> wp.vec3:
  """(η, Dx, Dy) of grid node (i, j) at the query time, m (two snapshots)."""
  a = ocean.grid[slots[0], j, i]
  b = ocean.grid[slots[1], j, i]
  return wp.vec3(value[0] * a[0] + value[1] * a[3] + value[2] * b[0] + value[3] * b[3],
                 value[0] * a[1] + value[1] * a[4] + value[2] * b[1] + value[3] * b[4],
                 value[0] * a[2] + value[1] * a[5] + value[2] * b[2] + value[3] * b[5])


@wp.func
def _corner_displacement(ocean: OceanData, blended: bool, slots: wp.vec2i, value: wp.vec4, j: int, i: int) -> wp.vec2:
  """Horizontal displacement D of grid node (i, j) at the query time."""
  if blended:
    return ocean.now_d[j, i]
  c = _corner_surface(ocean, slots, value, j, i)
  return wp.vec2(c[1], c[2])


@wp.func
def _bilinear(c00: Any, c10: Any, c01: Any, c11: Any, fu: float, fv: float):
  """Bilinear interpolation of a cell's four node values (scalars or vectors) at fractions fu, fv."""
  return (c00 * (1.0 - fu) + c10 * fu) * (1.0 - fv) + (c01 * (1.0 - fu) + c11 * fu) * fv


@wp.func
def _bilinear_steps(c00: Any, c10: Any, c01: Any, c11: Any, fu: float, fv: float):
  """The changes of ``_bilinear`` across its cell in u and in v at fractions fu, fv: its slopes times the
  cell size."""
  return (c10 - c00) * (1.0 - fv) + (c11 - c01) * fv, (c01 - c00) * (1.0 - fu) + (c11 - c10) * fu


@wp.func
def _newton_terms(ocean: OceanData, xy: wp.vec2, x0: wp.vec2, d00: wp.vec2, d10: wp.vec2, d01: wp.vec2,
                  d11: wp.vec2, fu: float, fv: float, lam: float):
  """(residual R = x0 + λ·D(x0) − xy, Newton step −(I + λ·∇D)⁻¹·R), m, towards the label whose displaced
  position is xy at choppiness λ = ``lam``, on the bilinear displacement of x0's cell (nodes d00…d11 at
  fractions fu, fv); the Jacobian comes from the same four nodes. Where it is nearly singular (the surface
  folds there), the fixed-point step −R."""
  scale = ocean.cells_per_metre
  d = _bilinear(d00, d10, d01, d11, fu, fv)
  du, dv = _bilinear_steps(d00, d10, d01, d11, fu, fv)
  ddu = du * (scale * lam)  # ∂(λD)/∂x
  ddv = dv * (scale * lam)  # ∂(λD)/∂y
  residual = x0 + d * lam - xy
  jac = wp.mat22(1.0 + ddu[0], ddv[0], ddu[1], 1.0 + ddv[1])
  step = -residual
  if wp.abs(wp.determinant(jac)) > 1e-3:
    step = -(wp.inverse(jac) * residual)
  return residual, step


@wp.func
def _newton_step(ocean: OceanData, xy: wp.vec2, x0: wp.vec2, d00: wp.vec2, d10: wp.vec2, d01: wp.vec2,
                 d11: wp.vec2, fu: float, fv: float) -> wp.vec2:
  """x0 plus its Newton step at the ocean's choppiness (``_newton_terms``)."""
  residual, step = _newton_terms(ocean, xy, x0, d00, d10, d01, d11, fu, fv, ocean.choppiness)
  return x0 + step


@wp.func
def _backtrack(x0: wp.vec2, residual: wp.vec2, step: wp.vec2, base: wp.vec2, base_r2: float, trial: wp.vec2):
  """One step of a Newton search with backtracking (Dennis & Schnabel 1996, *Numerical Methods for
  Unconstrained Optimization and Nonlinear Equations*, §6.3), m: x0 was tried from ``base``, the point of
  least |R|² so far (``base_r2``), by ``trial``, and there has ``residual`` and Newton ``step``. If |R| fell,
  x0 becomes the base and its full step the trial; else the trial is halved. Returns (next point, base,
  base_r2, trial, whether x0 was accepted)."""
  r2 = wp.dot(residual, residual)
  accepted = r2 < base_r2
  if accepted:
    return x0 + step, x0, r2, step, accepted
  half = trial * 0.5
  return base + half, base, base_r2, half, accepted


@wp.func
def _label_search(ocean: OceanData, blended: bool, slots: wp.vec2i, value: wp.vec4, xy: wp.vec2, start: wp.vec2,
                  lam: float):
  """(label x0, whether the search converged) of ``_choppy_label`` at choppiness ``lam``, from xy + start: at
  most ``NEWTON_ITERS`` evaluations, fewer once a step is short (``NEWTON_EXIT_STEP``). A step after which the
  residual |R| has not fallen is halved and tried again (``_backtrack``: for an invertible Jacobian, Newton's
  direction lowers |R|² over a short enough step), so that steps across cells of a steep field do not run
  away; a short step that stays in its cell is taken unchecked, as within one cell the field is
  smooth."""
  base = xy + start  # the point of least residual so far, and the step tried from it
  base_r2 = float(FLOAT32_MAX)
  trial = wp.vec2(0.0)
  x0 = base
  converged = bool(False)
  i0, j0, i1, j1, fu, fv = _cell(ocean, x0)
  for _ in range(NEWTON_ITERS):
    residual, step = _newton_terms(ocean, xy, x0, _corner_displacement(ocean, blended, slots, value, j0, i0),
                                   _corner_displacement(ocean, blended, slots, value, j0, i1),
                                   _corner_displacement(ocean, blended, slots, value, j1, i0),
                                   _corner_displacement(ocean, blended, slots, value, j1, i1), fu, fv, lam)
    x0, base, base_r2, trial, accepted = _backtrack(x0, residual, step, base, base_r2, trial)
    k0, l0, k1, l1, fu, fv = _cell(ocean, x0)
    if accepted and k0 == i0 and l0 == j0 and wp.dot(trial, trial) < NEWTON_EXIT_STEP * NEWTON_EXIT_STEP:
      converged = True
      break
    i0 = k0
    j0 = l0
    i1 = k1
    j1 = l1
  return x0, converged


@wp.func
def _choppy_label(ocean: OceanData, blended: bool, slots: wp.vec2i, value: wp.vec4, xy: wp.vec2,
                  start: wp.vec2) -> wp.vec2:
  """The surface label x0 whose displaced position x0 + λ·D(x0) is xy, by Newton's method on the bilinear
  displacement from x0 = xy + start (``start`` = 0, or the label offset of a nearby query; ``_label_search``).
  Where that search stalls (its start lies in a cell where a steep sea folds, and |R| has a false minimum
  between it and the root), it is continued from the root at half the choppiness, which a field that
  steep still leaves single-valued (a homotopy in λ, e.g. Allgower & Georg 1990, *Numerical Continuation
  Methods*, ch. 1): on a 1024² grid at choppiness 2, 1e-4 of the queries, 0.17 Hs off before."""
  label = xy + start
  lam = ocean.choppiness
  result = label
  for attempt in range(3):  # one search in a loop, not three inlined: the GPU kernels' registers
    if attempt == 1:  # it stalled: from the query point at half the choppiness, then (2) on from that root
      label = xy
      lam = 0.5 * ocean.choppiness
    if attempt == 2:
      lam = ocean.choppiness
    found, converged = _label_search(ocean, blended, slots, value, xy, label - xy, lam)
    label = found
    if attempt == 0:
      result = found
    if converged and attempt != 1:
      result = found
      break
  return result


@wp.func
def _horizontal(g: vec6) -> wp.vec2:
  """The horizontal displacement (Dx, Dy) of a grid node's fields, m."""
  return wp.vec2(g[1], g[2])


@wp.func
def _blended_choppy_sample(ocean: OceanData, xy: wp.vec2):
  """``_fft_sample`` of the pre-blended grid at the label under xy: the label grid ``now_label`` gives the
  start, bilinearly, and ``LABEL_POLISH_ITERS`` Newton steps on the four nodes of its cell converge it to the
  root that ``_choppy_label`` finds (quadratically: from cm to µm), which the sample then reads at the same
  nodes. The nodes are read again only if a step leaves the cell. Returns the sample and the label."""
  i0, j0, i1, j1, fu, fv = _cell(ocean, xy)
  lab = ocean.now_label
  # Written out rather than through _bilinear: that form rounds differently here (queries move by ~3e-5).
  x0 = xy + (lab[j0, i0] * (1.0 - fu) + lab[j0, i1] * fu) * (1.0 - fv) + (lab[j1, i0] * (1.0 - fu)
                                                                          + lab[j1, i1] * fu) * fv
  i0, j0, i1, j1, fu, fv = _cell(ocean, x0)
  g = ocean.now
  c00 = g[j0, i0]
  c10 = g[j0, i1]
  c01 = g[j1, i0]
  c11 = g[j1, i1]
  for _ in range(LABEL_POLISH_ITERS):
    x0 = _newton_step(ocean, xy, x0, _horizontal(c00), _horizontal(c10), _horizontal(c01), _horizontal(c11), fu,
                      fv)
    k0, l0, k1, l1, fu_new, fv_new = _cell(ocean, x0)
    fu = fu_new
    fv = fv_new
    if k0 != i0 or l0 != j0:
      i0 = k0
      j0 = l0
      c00 = g[l0, k0]
      c10 = g[l0, k1]
      c01 = g[l1, k0]
      c11 = g[l1, k1]
  return (c00 * (1.0 - fu) + c10 * fu) * (1.0 - fv) + (c01 * (1.0 - fu) + c11 * fu) * fv, x0


@wp.func
def _gerstner_theta(wave: wp.vec4, wave_dir: wp.vec3, omega: wp.float64, x0: wp.vec2, t: wp.float64) -> float:
  """Phase θ = k·(d·x0) − ω·t + φ (rad) of one Gerstner component, ``OceanData.wave`` / ``wave_dir`` entries
  ``wave`` = (A, k, ω, φ) and ``wave_dir`` = (d, Q), at surface label x0 (m) and time t (s) (Tessendorf 2001,
  *Simulating Ocean Water*, §3.1)."""
  return wave[1] * (wave_dir[0] * x0[0] + wave_dir[1] * x0[1]) - _phase(omega, t) + wave[3]


@wp.func
def _gerstner_terms(ocean: OceanData, xy: wp.vec2, x0: wp.vec2, t: wp.float64):
  """(residual R = x0 + D(x0) − xy, Newton step −J⁻¹·R), m, of the Gerstner height search at label x0."""
  d = wp.vec2(0.0)
  jac = wp.identity(2, dtype=float)
  for i in range(ocean.nwave):
    w = ocean.wave[i]
    dq = ocean.wave_dir[i]
    theta = _gerstner_theta(w, dq, ocean.wave_omega[i], x0, t)
    direction = wp.vec2(dq[0], dq[1])
    qa = dq[2] * w[0]
    d -= direction * (qa * wp.sin(theta))
    jac -= wp.outer(direction, direction) * (qa * w[1] * wp.cos(theta))
  residual = x0 + d - xy
  step = -residual
  if wp.determinant(jac) > 1e-3:
    step = -(wp.inverse(jac) * residual)
  return residual, step


@wp.func
def _gerstner_label(ocean: OceanData, xy: wp.vec2, t: wp.float64) -> wp.vec2:
  """The surface label x0 whose displaced position x0 + D(x0) is xy, by Newton's method on the analytic
  displacement D = −Σ d·Q·A·sin θ, whose Jacobian I − Σ d·dᵀ·Q·A·k·cos θ stays positive definite as
  Σ Q·A·k < 1 (checked at construction); at most ``search_iters`` evaluations, stopping once a step is under
  0.1 mm. R = x0 + D − xy is then the gradient of a strongly convex function, and Newton's method with a
  step halved whenever |R| does not fall converges from any start (Dennis & Schnabel 1996, §6.3); plain
  Newton from the query point can overshoot near the fold bound. The fixed-point iteration x0 ← xy − D(x0)
  of the paper converges only linearly, at rate up to Σ Q·A·k."""
  base = xy
  base_r2 = float(FLOAT32_MAX)
  trial = wp.vec2(0.0)
  x0 = base
  for _ in range(ocean.search_iters):
    residual, step = _gerstner_terms(ocean, xy, x0, t)
    x0, base, base_r2, trial, accepted = _backtrack(x0, residual, step, base, base_r2, trial)
    if accepted and wp.dot(trial, trial) < 1e-8:
      break
  return x0


@wp.func
def snapshot_span(ocean: OceanData) -> wp.vec2d:
  """Times (s) of the two snapshots that the FFT sea's queries interpolate between: a difference in time
  taken within them differentiates the interpolant itself; outside them the water is clamped, or NaN. The
  whole line for the analytic seas."""
  if ocean.kind != 2:
    return wp.vec2d(wp.float64(-1e300), wp.float64(1e300))
  start = wp.float64(ocean.slot_index[ocean.pair[0]]) * ocean.ocean_dt
  return wp.vec2d(start, start + ocean.ocean_dt)


@wp.func
def query_clock(ocean: OceanData, t: wp.float64):
  """The part of a query at time t (s) that all points share: what the pre-blended grids offer at t (0:
  nothing, 1: the blended fields, 2: also the label grid), the slots of the two snapshots, and the Hermite
  weights of value and rate. A kernel whose points share one instant computes it once and calls
  ``water_at_clocked`` per point (FFT ocean; unused otherwise)."""
  if ocean.kind != 2 or not finite_time(t):
    return int(0), wp.vec2i(0, 1), wp.vec4(0.0), wp.vec4(0.0)
  slots, value, rate, accel = _time_weights(ocean, t)
  blended = int(0)
  if t == ocean.now_time[0]:
    blended = 1 + int(t == ocean.now_label_time[0])
  return blended, slots, value, rate


@wp.func
def velocity_profile(k: float, z: float, eta: float, level: float) -> float:
  """The factor that carries linear theory's surface velocity (at the mean level) to height z under a surface
  at η, for a component of wavenumber k (rad/m): e^{k·(z − level)} below the mean level, and its linear
  extrapolation 1 + k·(z − level) above it, up to the surface (a point above takes the surface's).
  DNV-RP-C205 (2010), §3.2.3, 'linear extrapolation'. Unlike Wheeler stretching, e^{k·(z − η)}, it keeps the
  second-order mass transport: a particle's mean velocity is the Stokes drift k·ω·a²·e^{2kz} (Wheeler's
  field carries a mean return flow against the waves and leaves half of it at the surface, none 3 m down
  in a 30 m wave)."""
  above_level = wp.min(z, eta) - level
  return wp.exp(k * wp.min(above_level, 0.0)) + k * wp.max(above_level, 0.0)


@wp.func
def velocity_profile_slope(k: float, z: float, eta: float, level: float) -> float:
  """∂/∂η of ``velocity_profile``: nonzero only above the surface, whose height then sets the factor."""
  if z < eta:
    return 0.0
  above_level = eta - level
  if above_level <= 0.0:
    return k * wp.exp(k * above_level)
  return k


@wp.func
def setdown(ocean: OceanData, d: float) -> float:
  """``setdown_correction``'s C at depth d (m) under the surface, stretched as the head is (C(η − z), whose
  second-order mean gradient is that of C(level − z), and which is zero at the surface, as the head must be:
  taken under the mean level instead, its few millimetres at a trough's surface, scaled by the added mass of
  a thin plate, 150 times its own, sank it 4 cm); zero over the surface, linear between the samples."""
  if not (d > 0.0):
    return 0.0
  j, f = _correction_place(ocean, d)
  return ocean.setdown[j] * (1.0 - f) + ocean.setdown[j + 1] * f


@wp.func
def _correction_place(ocean: OceanData, d: float):
  """The sample of the correction tables (``setdown``, ``stretch_drift``) at or above depth d ≥ 0 (m), and
  the fraction past it."""
  last = ocean.setdown.shape[0] - 1
  u = wp.sqrt(wp.min(d / ocean.setdown_depth, 1.0)) * float(last)
  j = wp.min(int(u), last - 1)
  return j, u - float(j)


@wp.func
def stretch_drift(ocean: OceanData, z: float) -> wp.vec2:
  """``stretch_drift_correction``'s C at height z (m), m/s: at the mean level's over it."""
  j, f = _correction_place(ocean, wp.max(ocean.level - z, 0.0))
  return ocean.stretch_drift[j] * (1.0 - f) + ocean.stretch_drift[j + 1] * f


@wp.func
def water_at(ocean: OceanData, p: wp.vec3, t: wp.float64) -> wp.vec4:
  """``water_at_clocked`` with its clock computed here: the query of one point."""
  blended, slots, value, rate = query_clock(ocean, t)
  return water_at_clocked(ocean, p, t, blended, slots, value, rate)


@wp.func
def water_at_clocked(ocean: OceanData, p: wp.vec3, t: wp.float64, blended: int, slots: wp.vec2i, value: wp.vec4,
                     rate: wp.vec4) -> wp.vec4:
  """Water-surface height above horizontal position (p.x, p.y) and water velocity at depth p.z.

  ``t`` is float64 seconds, so the sea keeps moving step by step after days of simulated time.
  Returns (η, u_x, u_y, u_z): η in m, u in m/s. Under choppy displacement the surface point whose displaced
  position lies over the query is found by iterative search, as the paper does for Gerstner waves (there by
  the fixed point x0 ← x − D(x0)): Newton's method here, on the analytic displacement of Gerstner waves and on
  the bilinear field of the FFT ocean; both converge while the surface does not fold (λ·|∇D| < 1). The
  velocity is linear theory's at the mean level, with its phase at p itself (choppiness shapes the surface
  and the pressure alone: the surface label's velocity is the kinematics of Gerstner's trochoid, which has a
  mean current against the waves at fixed points), carried to depth by ``velocity_profile``
  (e^{k·(z − level)}, linearly extrapolated up to the surface) per component for Gerstner waves; on the FFT
  ocean each component decays by depth under the surface through the depth layers, times
  ``_velocity_stretch`` (the peak wave's profile), less that field's second-order mean (``stretch_drift``).
  Non-finite input gives NaN.
  (blended, slots, value, rate) are ``query_clock(ocean, t)``.
  """
  w = water_and_head_at_clocked(ocean, p, t, blended, slots, value, rate)
  return wp.vec4(w[0], w[1], w[2], w[3])


@wp.func
def water_and_head_at_clocked(ocean: OceanData, p: wp.vec3, t: wp.float64, blended: int, slots: wp.vec2i,
                              value: wp.vec4, rate: wp.vec4) -> vec5:
  """``water_and_head_from`` with its height search from the query point itself."""
  water, _ = water_and_head_from(ocean, p, t, blended, slots, value, rate, wp.vec2(0.0))
  return water


@wp.func
def water_and_head_from(ocean: OceanData, p: wp.vec3, t: wp.float64, blended: int, slots: wp.vec2i,
                        value: wp.vec4, rate: wp.vec4, start: wp.vec2):
  """``water_at_clocked``'s (η, u) and the pressure head h (m) at p, p = ρ·g·h where h > 0: linear wave
  theory's pressure, hydrostatic under the mean level plus the wave's part decayed with depth (Froude–Krylov;
  e.g. Dean & Dalrymple 1991, *Water Wave Mechanics*, §4.4), with Wheeler (1970) stretching, so that h = 0 at
  the surface:

      h = (η − level)·e^{k·(z − η)} + (level − z)   (per component: for Gerstner waves analytic, for the FFT
                                                  ocean through its depth layers),

  where the paper's hydrostatic p = ρ·g·(η − z) keeps the wave's full pressure at any depth (a body 60 m
  under a 50 m wave swayed as much as one at 20 m).

  Also returns the label offset found by the FFT ocean's height search (the surface label minus (p.x, p.y),
  m): a query next to this one, started from ``start`` = that offset, begins next to its root and can stop
  after its first step. Elsewhere ``start`` is returned as it came."""
  nan = wp.nan
  if not (finite3(p) and finite_time(t)):
    return vec5(nan, nan, nan, nan, nan), start
  return water_and_head_finite(ocean, p, t, blended, slots, value, rate, start, True)


@wp.func
def water_and_head_finite(ocean: OceanData, p: wp.vec3, t: wp.float64, blended: int, slots: wp.vec2i,
                          value: wp.vec4, rate: wp.vec4, start: wp.vec2, velocity_over_surface: bool):
  """``water_and_head_from`` for a caller that has checked t, and p's parts, to be finite: the point kernel
  checks its body and clock once, not each point (the checks were 7% of a calm-water point on the CPU). An
  infinite p still gives grid reads inside the grid (``_cell`` clamps) and a non-finite result. Without
  ``velocity_over_surface`` the velocity of a point over the surface is not the water's (under choppy
  waves, where it takes a sample of its own, that sample is skipped: the point kernel's dry points)."""
  water, offset = water_and_wave_head(ocean, p, t, blended, slots, value, rate, start, velocity_over_surface)
  water[4] += ocean.level - p[2]
  return water, offset


@wp.func
def water_and_wave_head(ocean: OceanData, p: wp.vec3, t: wp.float64, blended: int, slots: wp.vec2i,
                        value: wp.vec4, rate: wp.vec4, start: wp.vec2, velocity_over_surface: bool):
  """``water_and_head_finite`` with the head's wave part alone, h − (level − z) (m), summed apart from the
  hydrostatic part: a difference of two heads 2 km down lost all but float32's last digits of it. Under choppy
  waves the head, zero at the surface, is taken at the surface label over p, and the velocity at p itself."""
  xy = wp.vec2(p[0], p[1])
  if ocean.kind == 0:
    return vec5(ocean.level, 0.0, 0.0, 0.0, 0.0), start
  if ocean.kind == 1:
    x0 = _gerstner_label(ocean, xy, t)
    eta = ocean.level
    for i in range(ocean.nwave):
      w = ocean.wave[i]
      dq = ocean.wave_dir[i]
      theta = _gerstner_theta(w, dq, ocean.wave_omega[i], x0, t)
      eta += w[0] * wp.cos(theta)
    u = wp.vec3(0.0)
    head = float(0.0)
    for i in range(ocean.nwave):
      w = ocean.wave[i]
      head += w[0] * wp.cos(_gerstner_theta(w, ocean.wave_dir[i], ocean.wave_omega[i], x0, t)) * wp.exp(
        w[1] * wp.min(p[2] - eta, 0.0))
    if p[2] < eta or velocity_over_surface:
      for i in range(ocean.nwave):
        w = ocean.wave[i]
        dq = ocean.wave_dir[i]
        amp = w[0] * w[2] * velocity_profile(w[1], p[2], eta, ocean.level)
        phase_at = xy  # the velocity's phase at the point itself, or a short wave's at the label
        if ocean.wave_at_label[i] != 0:
          phase_at = x0
          u += wp.vec3(dq[0], dq[1], 0.0) * (0.5 * dq[2] * w[1] * w[0] * amp)  # its mean at fixed points, out
        theta = _gerstner_theta(w, dq, ocean.wave_omega[i], phase_at, t)
        u += wp.vec3(dq[0] * wp.cos(theta), dq[1] * wp.cos(theta), wp.sin(theta)) * amp
    return vec5(eta, u[0], u[1], u[2], head + setdown(ocean, eta - p[2])), start
  s = vec6()
  offset = start
  x0 = xy
  if ocean.choppiness > 0.0 and blended == 2:
    s, x0 = _blended_choppy_sample(ocean, xy)
  else:
    if ocean.choppiness > 0.0:
      x0 = _choppy_label(ocean, blended != 0, slots, value, xy, start)
      offset = x0 - xy
    s = _fft_sample(ocean, blended != 0, slots, value, rate, x0)
  eta = ocean.level + s[0]
  # Each wave component decays with its own wavenumber (``LAYER_TOP_DEPTH``), by depth under the surface
  # (Wheeler 1970 stretching, so that the head is zero at η and short waves ride the long ones' crests and
  # troughs); the velocity times ``_velocity_stretch``, which gives the peak wave linear theory's profile under
  # the mean level and its linear extrapolation over it.
  depth = eta - p[2]
  above, upper_weight, lower_weight = _layer_interval(ocean, depth)
  u = wp.vec3(0.0)
  wave_head = float(0.0)
  if ocean.choppiness > 0.0:
    # The head at the label, so that it is zero at the surface; the velocity's phase at the point itself for
    # the long waves and for every wave under the surface level, at the label for the surface level's short
    # waves (``_split_surface``): samples of their own, which a caller that needs no velocity over the surface
    # skips there.
    wave_head = _fields_at_depth(ocean, slots, value, rate, x0, s, above, upper_weight, lower_weight)[0]
    if depth > 0.0 or velocity_over_surface:
      surface = vec6()  # level 0, read only in its interval
      if above == 0:
        surface = _split_surface(ocean, blended != 0, slots, value, rate, xy, x0, s)
      f = _fields_at_depth(ocean, slots, value, rate, xy, surface, above, upper_weight, lower_weight)
      u = wp.vec3(f[4], f[5], f[3])
  else:
    f = _fields_at_depth(ocean, slots, value, rate, x0, s, above, upper_weight, lower_weight)
    wave_head = f[0]
    u = wp.vec3(f[4], f[5], f[3])
  drift = stretch_drift(ocean, p[2])
  u = u * _velocity_stretch(ocean, p[2], eta) - wp.vec3(drift[0], drift[1], 0.0)
  return vec5(eta, u[0], u[1], u[2], wave_head + setdown(ocean, depth)), offset


@wp.func
def water_and_head_at(ocean: OceanData, p: wp.vec3, t: wp.float64) -> vec5:
  """``water_and_head_at_clocked`` with its clock computed here."""
  blended, slots, value, rate = query_clock(ocean, t)
  return water_and_head_at_clocked(ocean, p, t, blended, slots, value, rate)


@wp.func
def _gerstner_label_rate(ocean: OceanData, x0: wp.vec2, t: wp.float64):
  """∂η/∂t (m/s) of Gerstner waves at the fixed horizontal point over label x0: the label's own rate plus
  what the labels streaming past bring, η_t + ∇η·ẋ0; and that rate ẋ0 = −J⁻¹·D_t of the label (m/s;
  x0 + D(x0, t) = xy held fixed, J = I + ∇D)."""
  eta_t = float(0.0)
  grad = wp.vec2(0.0)
  d_t = wp.vec2(0.0)
  jac = wp.identity(2, dtype=float)
  for i in range(ocean.nwave):
    w = ocean.wave[i]
    dq = ocean.wave_dir[i]
    theta = _gerstner_theta(w, dq, ocean.wave_omega[i], x0, t)
    direction = wp.vec2(dq[0], dq[1])
    eta_t += w[0] * w[2] * wp.sin(theta)
    grad -= direction * (w[0] * w[1] * wp.sin(theta))
    d_t += direction * (dq[2] * w[0] * w[2] * wp.cos(theta))
    jac -= wp.outer(direction, direction) * (dq[2] * w[0] * w[1] * wp.cos(theta))
  label_rate = -(wp.inverse(jac) * d_t)
  return eta_t + wp.dot(grad, label_rate), label_rate


@wp.func
def _fft_label_rate(ocean: OceanData, at_label: vec6, du: vec6, dv: vec6):
  """``_gerstner_label_rate`` of the choppy FFT sea, m/s, on the bilinear fields of the label's cell, whose
  sample there is ``at_label`` and whose slopes are du, dv (``_sample_slopes``; rows 0–2 ∂/∂x and ∂/∂y of
  (η, Dx, Dy)): η_t + ∇η·ẋ0, and the rate ẋ0 = −(I + λ∇D)⁻¹·λD_t (m/s) of the label over the fixed point
  (zero where the surface folds)."""
  lam = ocean.choppiness
  jac = wp.mat22(1.0 + lam * du[1], lam * dv[1], lam * du[2], 1.0 + lam * dv[2])
  if wp.abs(wp.determinant(jac)) <= 1e-3:  # the surface folds here: the label's own rate
    return at_label[3], wp.vec2(0.0)
  label_rate = -(wp.inverse(jac) * wp.vec2(at_label[4], at_label[5]) * lam)
  return at_label[3] + wp.dot(wp.vec2(du[0], dv[0]), label_rate), label_rate


@wp.func
def water_acceleration_at(ocean: OceanData, p: wp.vec3, t: wp.float64) -> wp.vec3:
  """∂u/∂t, m/s², the rate of the water velocity (``water_at``) at the fixed point p: the second time derivative
  of the same Hermite interpolant for the FFT ocean, analytic for Gerstner waves, plus the change of the
  velocity's depth profile as the surface over p rises and falls (at its rate at fixed xy, the label's own
  less what the labels streaming past bring under choppy waves). A particle also moves, and its acceleration
  Du/Dt adds (u·∇)u, second order in the wave slope (13–22% rms in the top metre of a 10 m/s sea, 7% 5 m
  down; the hydro kernels add the body's own (v·∇)u). Between FFT snapshots it is linear in time; at a
  snapshot it may jump by O((ω·ocean_dt)²) of itself, as the interpolant is C¹. A point query
  (``Ocean.acceleration``): the hydro kernels take the hull's average from the pressure force instead.
  Non-finite input gives NaN, as ``water_at`` does."""
  if not (finite3(p) and finite_time(t)):
    return wp.vec3(wp.nan)
  if ocean.kind == 0:
    return wp.vec3(0.0)
  xy = wp.vec2(p[0], p[1])
  if ocean.kind == 1:
    x0 = _gerstner_label(ocean, xy, t)
    eta = ocean.level
    for i in range(ocean.nwave):
      eta += ocean.wave[i][0] * wp.cos(_gerstner_theta(ocean.wave[i], ocean.wave_dir[i], ocean.wave_omega[i], x0, t))
    eta_rate, label_rate = _gerstner_label_rate(ocean, x0, t)
    a = wp.vec3(0.0)
    for i in range(ocean.nwave):
      w = ocean.wave[i]
      dq = ocean.wave_dir[i]
      phase_at = xy
      phase_rate = w[2]  # −∂θ/∂t: ω at the point; at the moving label, ω − k·d̂·ẋ0
      orbit = wp.vec3(0.0)
      if ocean.wave_at_label[i] != 0:
        phase_at = x0
        phase_rate -= w[1] * (dq[0] * label_rate[0] + dq[1] * label_rate[1])
        orbit = wp.vec3(dq[0], dq[1], 0.0) * (0.5 * dq[2] * w[1] * w[0])  # the mean taken out
      theta = _gerstner_theta(w, dq, ocean.wave_omega[i], phase_at, t)
      orbit += wp.vec3(dq[0] * wp.cos(theta), dq[1] * wp.cos(theta), wp.sin(theta))
      turn = wp.vec3(dq[0] * wp.sin(theta), dq[1] * wp.sin(theta), -wp.cos(theta))
      a += (turn * (phase_rate * velocity_profile(w[1], p[2], eta, ocean.level))
            + orbit * (velocity_profile_slope(w[1], p[2], eta, ocean.level) * eta_rate)) * (w[0] * w[2])
    return a
  slots, value, rate, accel = _time_weights(ocean, t)
  x0 = xy
  if ocean.choppiness > 0.0:
    x0 = _choppy_label(ocean, False, slots, value, xy, wp.vec2(0.0))
  at_label = _fft_sample(ocean, False, slots, value, rate, x0)
  eta = ocean.level + at_label[0]
  eta_rate = at_label[3]
  label_rate = wp.vec2(0.0)
  du = vec6()  # the surface grid's slopes at the label, under choppy waves
  dv = vec6()
  if ocean.choppiness > 0.0:
    du, dv = _sample_slopes(ocean, -1, slots, value, rate, x0)
    eta_rate, label_rate = _fft_label_rate(ocean, at_label, du, dv)
  # u = F(xy, η − z, t)·G(z, η) (``water_and_head_finite``), so ∂u/∂t = G·(∂F/∂t + ∂F/∂d·η̇) + F·∂G/∂η·η̇.
  depth = eta - p[2]
  above, upper_weight, lower_weight = _layer_interval(ocean, depth)
  first = vec6()  # the surface level, read only in its interval
  second = vec6()  # rows 0–2: the Hermite second derivatives
  if above == 0:
    if ocean.choppiness > 0.0:
      first = _split_surface(ocean, False, slots, value, rate, xy, x0, at_label)
      second = _split_surface_rate(ocean, slots, value, rate, accel, xy, x0, label_rate, du, dv)
    else:
      first = at_label
      second = _fft_sample(ocean, False, slots, accel, accel, xy)
  f_tt = _fields_at_depth(ocean, slots, accel, accel, xy, second, above, upper_weight, lower_weight)
  f = _fields_at_depth(ocean, slots, value, rate, xy, first, above, upper_weight, lower_weight)
  stretch = _velocity_stretch(ocean, p[2], eta)
  out = wp.vec3(f_tt[1], f_tt[2], f_tt[0]) * stretch
  stretch_slope = velocity_profile_slope(ocean.decay, p[2], eta, ocean.level)  # above the surface
  if depth > 0.0:  # under it the depth, and so the layers' weights, move with the surface
    d_upper, d_lower = _layer_interval_slope(ocean, depth)
    f_d = _fields_at_depth(ocean, slots, value, rate, xy, first, above, d_upper, d_lower)
    out += wp.vec3(f_d[4], f_d[5], f_d[3]) * (stretch * eta_rate)
    stretch_slope = ocean.decay * stretch
  return out + wp.vec3(f[4], f[5], f[3]) * (stretch_slope * eta_rate)


@wp.kernel
def _blend_kernel(ocean: OceanData, clock: wp.array(dtype=wp.float64), chunk: int,
                  now_out: wp.array2d(dtype=vec6), now_d_out: wp.array2d(dtype=wp.vec2),
                  now_time_out: wp.array(dtype=wp.float64), now_label_time_out: wp.array(dtype=wp.float64)):
  """Blends the two snapshots to the clock's time, once per step for every query of that step."""
  j, c = wp.tid()
  t = clock[0]
  slots, value, rate, accel = _time_weights(ocean, t)
  for i in range(c * chunk, (c + 1) * chunk):
    v = _hermite(ocean.grid[slots[0], j, i], ocean.grid[slots[1], j, i], value, rate)
    now_out[j, i] = v
    now_d_out[j, i] = _horizontal(v)
  if j == 0 and c == 0:
    now_time_out[0] = t
    now_label_time_out[0] = wp.float64(wp.nan)  # of other fields now, until _label_kernel runs


@wp.kernel
def _label_kernel(ocean: OceanData, clock: wp.array(dtype=wp.float64), chunk: int,
                  now_label_out: wp.array2d(dtype=wp.vec2), now_label_time_out: wp.array(dtype=wp.float64)):
  """The label grid of the blended surface: at each grid node x, a(x) − x with a + λ·D(a) = x, found by
  ``_choppy_label`` on ``now_d``. Queries start their height search from it (``_blended_choppy_sample``)."""
  j, c = wp.tid()
  metres_per_cell = 1.0 / ocean.cells_per_metre
  for i in range(c * chunk, (c + 1) * chunk):
    node = wp.vec2(float(i) * metres_per_cell, float(j) * metres_per_cell)
    now_label_out[j, i] = _choppy_label(ocean, True, wp.vec2i(0, 1), wp.vec4(0.0), node, wp.vec2(0.0)) - node
  if j == 0 and c == 0:
    now_label_time_out[0] = clock[0]


@wp.kernel
def _query_kernel(ocean: OceanData, points: wp.array(dtype=wp.vec3), t: wp.float64, out: wp.array(dtype=wp.vec4)):
  i = wp.tid()
  out[i] = water_at(ocean, points[i], t)


@wp.kernel
def _accel_kernel(ocean: OceanData, points: wp.array(dtype=wp.vec3), t: wp.float64, out: wp.array(dtype=wp.vec3)):
  i = wp.tid()
  out[i] = water_acceleration_at(ocean, points[i], t)


# ----------------------------------------------------------------------------------------------------------
# The Ocean object
# ----------------------------------------------------------------------------------------------------------


class _FFTDeviceState:
  """Buffers of one FFT ocean on one Warp device."""

  def __init__(self, h0: np.ndarray, omega: np.ndarray, khat: np.ndarray, n: int, device, layers: list,
               depth_layers: int):
    """``layers``: ``Ocean._grids``, per grid under the surface's (depth m, n_j, e^{−k·d} (n_j, n_j)): the
    first ``depth_layers`` the depth layers, then the split grid if any (``OceanData.split_layer``)."""
    self.device = device
    sizes = [nl for _, nl, _ in layers[:depth_layers]]
    if sizes != sorted(sizes, reverse=True):
      raise AssertionError(f"depth layers must not refine with depth, got grids {sizes}")
    layer_nodes = sum(nl * nl for _, nl, _ in layers)
    slots = 2 if device.is_cuda else max(2, SNAPSHOT_CACHE_BYTES // (24 * (n * n + layer_nodes)))
    self.h0 = wp.array(h0, dtype=wp.vec2, device=device)
    self.omega = wp.array(omega, dtype=wp.float64, device=device)
    self.khat = wp.array(khat, dtype=wp.vec2, device=device)
    self.fft = InverseFFT2(6, n, device)  # two snapshots of three packed fields
    if not self.fft.tile_fft:  # ``_spectrum_lanes_kernel``'s tables: by rows k_x, LANES cells k_y a vector
      mirror = (-np.arange(n)) % n
      h0_minus = h0[mirror][:, mirror] * np.array([1.0, -1.0], np.float32)  # h0*(−k)
      lanes = lambda a, dtype=lane_vector: wp.array(np.ascontiguousarray(a).reshape(n, n // LANES, LANES),  # noqa: E731
                                                    dtype=dtype, device=device)
      self.lane_tables = (lanes(omega.astype(np.float64), lane_f64), lanes(h0[..., 0]), lanes(h0[..., 1]),
                          lanes(h0_minus[..., 0]), lanes(h0_minus[..., 1]), lanes(khat[..., 0]), lanes(khat[..., 1]))
    self.grid = wp.empty((slots, n, n), dtype=vec6, device=device)
    self.grid[:2].zero_()
    self.grid_nodes = typed_view(self.grid, 0, vec6, (slots * n * n,))  # what the pack kernel writes
    self.grid_shape = wp.array([(0, n)], dtype=wp.vec2i, device=device)
    # The depth layers: their grids one flat array, layer by layer, each a block of slots like ``grid``.
    self.layer_grid = wp.zeros(max(slots * layer_nodes, 1), dtype=vec6, device=device)
    shapes, offset = [], 0
    for _, nl, _ in layers:
      shapes.append((offset, nl))
      offset += slots * nl * nl
    self.layer_shape = wp.array(np.array(shapes or [(0, 1)], dtype=np.int32).reshape(-1, 2), dtype=wp.vec2i,
                                device=device)
    # Their transforms: one per grid size, 6 blocks (3 fields × 2 snapshots) per layer of that size, block
    # s·3·count + 3q + field for layer q of the size; the inputs of all in one flat array (``layer_in``), which
    # ``low_pass_from`` fills in the vector layout and the spectrum kernel in the tile FFT's. Grouped, the
    # default sea's 8 layers take 4 transforms, not 8. The split grid takes one of its own.
    groups = [(nl, sizes.index(nl), sizes.count(nl)) for nl in sorted(set(sizes), reverse=True)]
    groups += [(nl, depth_layers, 1) for _, nl, _ in layers[depth_layers:]]
    self.layer_in = wp.zeros(max(sum(storage_floats(6 * count, nl) for nl, _, count in groups), 1), dtype=float,
                             device=device)
    self.layer_attenuation = wp.array(
      np.concatenate([a.astype(np.float32).ravel() for _, _, a in layers] or [np.zeros(1, np.float32)]), dtype=float,
      device=device)  # layer by layer, as the groups take them
    self.layer_groups, cells, row_of, attenuation, offset = [], [], [], [], 0
    for nl, first, count in groups:
      transform = InverseFFT2(6 * count, nl, device, storage=self.layer_in, offset=offset)
      offset += storage_floats(6 * count, nl)
      weight = typed_view(self.layer_attenuation, 4 * sum(map(len, attenuation)), float, (count, nl, nl))
      self.layer_groups.append((nl, first, count, transform, weight))
      re, im, stride = transform.in_cell
      for q in range(count):
        cells.append((nl, re, im, stride, sum(map(len, row_of)), sum(map(len, attenuation)), 3 * q, 3 * count))
        row_of.append(transform.in_row.numpy())
        attenuation.append(layers[first + q][2].ravel())
    self.layer_cell = wp.array(np.array(cells or [(1,) + (0,) * 7], dtype=np.int32), dtype=layer_cell_vec,
                               device=device)
    self.layer_row_of = wp.array(np.concatenate(row_of or [np.zeros(1, np.int32)]), dtype=int, device=device)
    self.now = wp.zeros((n, n), dtype=vec6, device=device)
    self.now_d = wp.zeros((n, n), dtype=wp.vec2, device=device)
    self.now_label = wp.zeros((n, n), dtype=wp.vec2, device=device)
    self.now_time = wp.full(1, float("nan"), dtype=wp.float64, device=device)
    self.now_label_time = wp.full(1, float("nan"), dtype=wp.float64, device=device)
    self.slot_index = wp.full(slots, _NO_SNAPSHOT, dtype=wp.int64, device=device)
    self.pair = wp.array([0, 1], dtype=int, device=device)
    # The two work blocks of a refresh: which snapshot each computes, whether it runs, the slot it fills.
    self.work_index = wp.zeros(2, dtype=wp.int64, device=device)
    self.dirty = wp.zeros(2, dtype=int, device=device)
    self.target = wp.array([0, 1], dtype=int, device=device)
    self.clock = wp.zeros(1, dtype=wp.float64, device=device)
    self.commands = None  # recorded refresh launches
    self.graph = None  # a Warp graph of them, for host-driven refreshes on the CPU device
    self.invalidate_host_mirror()

  @property
  def vector_layout(self) -> bool:
    """Whether the refresh runs in the CPU's vector layout (no tile FFT): the layers' inputs are then low-passed
    from the surface's spectrum, launched right after it, instead of written by the spectrum kernel."""
    return not self.fft.tile_fft and not any(g[3].tile_fft for g in self.layer_groups)

  def invalidate_host_mirror(self):
    """Forgets what the host knows of the slots (after a device-driven refresh changed them)."""
    self.host_snap = [_NO_SNAPSHOT] * self.grid.shape[0]  # the snapshot each slot holds, as ``slot_index``
    self.host_used = [0] * self.grid.shape[0]  # last use of each slot, in calls of host_plan
    self.host_pair: int | None = None  # the j whose (j, j+1) ``pair`` points at now
    self.host_clocks: dict = {}  # clock -> (its j, tick of its last plan)
    self.host_tick = 0

  def host_plan(self, j: int, clock) -> tuple[list[int], list[tuple[int, int]]]:
    """Slots of snapshots j and j+1 for ``clock`` (any hashable: who steps at this time), and the (snapshot,
    slot) pairs that must be computed for them. A slot already holding one is reused. A missing one goes,
    in this order:
    1. into the least recently used slot that no live clock needs (left behind by a clock that stepped on
       or was reset): one clock stepping on keeps using two slots;
    2. into a slot never used;
    3. into the most recently used slot: for more clocks than the cache holds, taken in turn, the least
       recently used slot holds the pair needed next, and evicting it would make every call recompute;
       this way a few clocks per round do."""
    self.host_tick += 1
    self.host_clocks[clock] = (j, self.host_tick)
    need = (j, j + 1)
    slots = [self.host_snap.index(snap) if snap in self.host_snap else None for snap in need]
    work = []
    if None in slots:
      live = self._live_slots()
      for i, snap in enumerate(need):
        if slots[i] is None:
          victim = self._victim([s for s in range(len(self.host_snap)) if s not in slots], live)
          self.host_snap[victim] = snap
          slots[i] = victim
          work.append((snap, victim))
    for s in slots:
      self.host_used[s] = self.host_tick
    return slots, work

  def _live_slots(self) -> set[int]:
    """Slots holding a snapshot of a clock still in use; forgets clocks past ``CLOCK_EXPIRY_ROUNDS``."""
    horizon = self.host_tick - CLOCK_EXPIRY_ROUNDS * len(self.host_clocks)
    for clock in [c for c, (_, tick) in self.host_clocks.items() if tick < horizon]:
      del self.host_clocks[clock]
    needed = {snap for cj, _ in self.host_clocks.values() for snap in (cj, cj + 1)}
    return {s for s, snap in enumerate(self.host_snap) if snap in needed}

  def _victim(self, free: list[int], live: set[int]) -> int:
    """The slot, of ``free``, that a missing snapshot overwrites (the order of ``host_plan``)."""
    left = [s for s in free if s not in live and self.host_used[s] > 0]
    if left:
      return min(left, key=self.host_used.__getitem__)
    unused = [s for s in free if self.host_used[s] == 0]
    if unused:
      return unused[0]
    return max(free, key=self.host_used.__getitem__)


FOLD_SCAN_STEPS = 40
"""Choppiness values scanned by ``fold_extent`` for the largest that leaves the surface single-valued."""


def fold_extent(h0: np.ndarray, khat: np.ndarray, choppiness: float, cell: float) -> tuple[float, float]:
  """(share of grid cells where x + λ·D folds, the largest λ ≤ ``choppiness`` at which none does, to
  λ/``FOLD_SCAN_STEPS``) at t = 0, from the initial spectrum ``h0`` (N, N, 2) and unit wave vectors ``khat``,
  by numpy's FFT at construction: the displacement D(k) = i·k̂·h(k) with h(k) = h0(k) + h0*(−k) (Tessendorf 2001,
  eqs. 26 and 29), and per cell the Jacobian of its four nodes' bilinear map at the first node,
  (1 + λ·∂xDx)(1 + λ·∂yDy) − λ²·∂yDx·∂xDy, as the height search takes it."""
  n = h0.shape[0]
  spectrum = h0[..., 0] + 1j * h0[..., 1]
  height = spectrum + np.conj(np.roll(np.flip(spectrum, (0, 1)), 1, (0, 1)))
  packed = (np.fft.ifft2(1j * (khat[..., 0] + 1j * khat[..., 1]) * height) * (n * n)).T  # Dx + i·Dy, [y, x]
  dx, dy = packed.real, packed.imag
  a, b = (np.roll(dx, -1, 1) - dx) / cell, (np.roll(dx, -1, 0) - dx) / cell
  c, d = (np.roll(dy, -1, 0) - dy) / cell, (np.roll(dy, -1, 1) - dy) / cell
  jacobian = lambda lam: (1 + lam * a) * (1 + lam * c) - lam * lam * b * d  # noqa: E731
  folded = float(np.mean(jacobian(choppiness) <= 0.0))
  single_valued = 0.0
  if folded == 0.0:
    return 0.0, choppiness
  for lam in np.linspace(0.0, choppiness, FOLD_SCAN_STEPS + 1)[1:]:
    if jacobian(lam).min() <= 0.0:
      break
    single_valued = float(lam)
  return folded, single_valued


class Ocean:
  """A water surface: calm, a sum of Gerstner waves, or a Tessendorf FFT ocean.

  Build one with ``Ocean.calm``, ``Ocean.gerstner`` or ``Ocean.fft``. Query it from Python with
  ``height``/``velocity``, or from a Warp kernel with ``water_at(ocean.data(device), p, t)``, after
  ``refresh(t, device)`` on the FFT sea (``data``).

  Attributes:
    kind: an ``OceanKind``.
    level: mean water level, m.
    option: the ``FFTOption`` of an FFT ocean, else None.
    waves: the Gerstner components, else ().
    hs: significant wave height 4·√m0 that this surface carries in expectation, m.
    hs_spectrum: Hs of the continuous spectrum (FFT only; else equal to ``hs``), m.
    peak_period: spectral peak period Tp, s (FFT), or the longest component's period (Gerstner).
    peak_wavenumber: k_p = ω_p²/g, rad/m, the velocity decay rate of the FFT ocean.
  """

  def __init__(self, kind: OceanKind, level: float = 0.0):
    self.kind = OceanKind(kind)
    self.level = check_range("level", level, -1e4, 1e4)
    self.option: FFTOption | None = None
    self.waves: tuple[GerstnerWave, ...] = ()
    self.wind_speed = 0.0
    self.hs = 0.0
    self.hs_spectrum = 0.0
    self.peak_period = math.inf
    self.peak_wavenumber = 0.0
    self._wave_table = np.zeros((1, 4), np.float32)
    self._dir_table = np.zeros((1, 3), np.float32)
    self._wave_at_label = np.zeros(1, np.int32)  # Gerstner components whose velocity rides the label
    self._omega_table = np.zeros(1, np.float64)
    self._h0 = None
    self._layers = []  # the FFT sea's depth layers: (depth, n, e^{−k·d} (n, n))
    self._split = None  # the FFT sea's long-wave velocity grid, as a layer at depth 0 (``velocity_split_resolution``)
    self._layer_weights = np.zeros((1, 2, 2), np.float32)
    self._setdown = (np.zeros(2, np.float32), 1.0)  # ``setdown_correction``: none for calm water
    self._stretch_drift = np.zeros((2, 2), np.float32)  # ``stretch_drift_correction``: the FFT sea's only
    self._states: dict[str, _FFTDeviceState] = {}
    self._data: dict[str, OceanData] = {}

  def __repr__(self):
    if self.kind == OceanKind.FFT:
      o = self.option
      return (f"Ocean.fft(wind_speed={self.wind_speed:.3g}, hs={self.hs:.3g}, resolution={o.resolution}, "
              f"size={o.size}, choppiness={o.choppiness}, seed={o.seed})")
    if self.kind == OceanKind.GERSTNER:
      return f"Ocean.gerstner({len(self.waves)} waves, hs={self.hs:.3g})"
    return f"Ocean.calm(level={self.level})"

  # -- constructors ----------------------------------------------------------------------------------------

  @classmethod
  def calm(cls, level: float = 0.0) -> "Ocean":
    """Flat water at height ``level`` (m) with zero velocity."""
    return cls(OceanKind.CALM, level)

  @classmethod
  def gerstner(cls, waves: Sequence[GerstnerWave], level: float = 0.0) -> "Ocean":
    """A sum of trochoidal waves (Gerstner 1802; Tessendorf 2001, §3.1) with deep-water dispersion ω² = g·k.

    Each component moves the surface label x0 to x0 − Q·A·d̂·sin θ, z = A·cos θ, θ = k·d̂·x0 − ω·t + φ.
    """
    if isinstance(waves, GerstnerWave):
      raise ValueError("Ocean.gerstner takes a list of GerstnerWave, got one: pass [wave]")
    waves = tuple(waves)
    if not waves:
      raise ValueError("Ocean.gerstner needs at least one GerstnerWave; use Ocean.calm() for flat water")
    for w in waves:
      if not isinstance(w, GerstnerWave):
        raise ValueError(f"Ocean.gerstner takes GerstnerWave items, got {type(w).__name__}")
    fold = sum(w.steepness * w.amplitude * 2 * math.pi / w.wavelength for w in waves)
    if fold >= 1.0:
      raise ValueError(
        f"Gerstner waves fold over: sum of steepness·k·amplitude is {fold:.3f}, must be < 1; "
        "lower the steepness or the amplitudes"
      )
    ocean = cls(OceanKind.GERSTNER, level)
    ocean.waves = waves
    table, dirs = [], []
    for w in waves:
      k = 2.0 * math.pi / w.wavelength
      a = math.radians(w.direction)
      table.append((w.amplitude, k, math.sqrt(GRAVITY * k), math.remainder(w.phase, 2.0 * math.pi)))  # float32 next
      dirs.append((math.cos(a), math.sin(a), w.steepness))
    ocean._wave_table = np.array(table, np.float32)
    ocean._dir_table = np.array(dirs, np.float32)
    ocean._wave_at_label = gerstner_at_label(waves)
    ocean._omega_table = np.array([row[2] for row in table], np.float64)  # float32 ω drifts: 15 cm in 116 days
    ocean.hs = ocean.hs_spectrum = 4.0 * math.sqrt(sum(0.5 * w.amplitude**2 for w in waves))
    k = ocean._wave_table[:, 1].astype(np.float64)
    ocean._setdown = setdown_correction(0.5 * ocean._wave_table[:, 0].astype(np.float64) ** 2, k, k,
                                        ocean._dir_table[:, 2])
    longest = max(waves, key=lambda w: w.wavelength)
    ocean.peak_period = 2.0 * math.pi / math.sqrt(GRAVITY * 2.0 * math.pi / longest.wavelength)
    return ocean

  @classmethod
  def fft(
    cls,
    wind_speed: float | None = None,
    wind_direction: float = 0.0,
    resolution: int = 256,
    size: float = 256.0,
    choppiness: float = 1.0,
    seed: int = 0,
    *,
    hs: float | None = None,
    spectrum: str = "pierson_moskowitz",
    spreading: float = 10.0,
    gamma: float | None = None,
    ocean_dt: float = 0.1,
    level: float = 0.0,
    depth_layers: bool = True,
  ) -> "Ocean":
    """A Tessendorf (2001) FFT ocean on a periodic ``size``×``size`` m patch of ``resolution``² cells.

    Give either ``wind_speed`` (m/s at 19.5 m) or ``hs`` (significant wave height, m); with neither, the
    wind is 10 m/s. ``ocean_dt`` (s) is the refresh interval of the FFT fields. ``depth_layers``: each wave
    component decays under the surface with its own wavenumber (``LAYER_TOP_DEPTH``); off, all decay with
    the peak's, which overstates the fields at depth (2–3× at 5–50 m) but keeps the refresh to the surface's.
    """
    depth_layers = check_flag("depth_layers", depth_layers)
    if wind_speed is not None and hs is not None:
      raise ValueError("give either wind_speed or hs, not both")
    if not isinstance(spectrum, str) or spectrum not in SPECTRA:
      raise ValueError(f"spectrum must be one of {SPECTRA}, got {spectrum!r}")
    if gamma is not None and spectrum != "jonswap":
      raise ValueError(f"gamma (JONSWAP's peak enhancement) applies to spectrum='jonswap' only, got gamma={gamma!r} "
                       f"with spectrum={spectrum!r}; give spectrum='jonswap' or leave gamma out")
    gamma = check_range("gamma", JONSWAP_GAMMA if gamma is None else gamma, 1.0, 10.0)  # before hs uses it
    if hs is not None:
      hs = check_range("hs", hs, 0.01, 30.0)
      hs_per_u2 = 4.0 * math.sqrt(spectrum_m0(1.0, spectrum, gamma))
      wind_speed = math.sqrt(hs / hs_per_u2)
    elif wind_speed is None:
      wind_speed = 10.0
    wind_speed = check_range("wind_speed", wind_speed, *WIND_SPEED_RANGE, "m/s")
    opt = FFTOption(
      wind_speed=wind_speed, wind_direction=wind_direction, resolution=resolution, size=size,
      choppiness=choppiness, seed=seed, spectrum=spectrum, spreading=spreading, gamma=gamma, ocean_dt=ocean_dt,
    )
    ocean = cls(OceanKind.FFT, level)
    ocean.option = opt
    ocean.wind_speed = opt.wind_speed
    variance = cell_variance(opt, opt.wind_speed)
    m0 = spectrum_m0(opt.wind_speed, spectrum, gamma)
    ocean.hs = 4.0 * math.sqrt(variance.sum())
    ocean.hs_spectrum = 4.0 * math.sqrt(m0)
    omega_p = peak_frequency(opt.wind_speed)
    ocean.peak_period = 2.0 * math.pi / omega_p
    ocean.peak_wavenumber = omega_p**2 / GRAVITY
    captured = variance.sum() / m0
    wavelength = 2.0 * math.pi / ocean.peak_wavenumber
    if captured < 0.9:
      nyquist = math.sqrt(GRAVITY * math.pi * opt.resolution / opt.size)
      above = PM_ALPHA * GRAVITY**2 / (4.0 * nyquist**4) / m0  # tail ∫ α·g²·ω⁻⁵ dω above the grid
      fix = (f"its cells of {opt.size / opt.resolution:.3g} m miss the short waves: raise resolution above "
             f"{opt.resolution} or shrink size towards a few peak wavelengths"
             if above > 1.0 - captured - above else f"use size >= {2 * wavelength:.3g} m")
      warnings.warn(
        f"Ocean.fft: the {opt.size} m patch at resolution {opt.resolution} carries only {100 * captured:.0f}% "
        f"of the spectrum's variance (peak wavelength {wavelength:.3g} m); {fix}",
        stacklevel=2,
      )
    elif opt.size < wavelength:  # the variance lands in the longest cells, but at shorter periods
      longest = 2.0 * math.pi / math.sqrt(GRAVITY * 2.0 * math.pi / opt.size)
      warnings.warn(
        f"Ocean.fft: the {opt.size} m patch is shorter than the peak wavelength {wavelength:.3g} m, so the sea "
        f"holds no wave at the peak period {ocean.peak_period:.3g} s (its longest, {opt.size} m, has a period of "
        f"{longest:.3g} s); use size >= {2 * wavelength:.3g} m", stacklevel=2)
    rng = np.random.default_rng(opt.seed)
    xi = rng.standard_normal((2, opt.resolution, opt.resolution))
    # Tessendorf eq. 25 with E|h0|² = ½·F·Δk², so that Σ_k E|h(k,t)|² = Σ F·Δk² = m0.
    amplitude = np.sqrt(0.5 * variance) / math.sqrt(2.0)
    h0 = np.stack([xi[0] * amplitude, xi[1] * amplitude], axis=-1)
    n = opt.resolution
    m = np.fft.fftfreq(n, d=1.0 / n)
    kx = (2.0 * math.pi / opt.size) * m[:, None] * np.ones((1, n))
    ky = (2.0 * math.pi / opt.size) * m[None, :] * np.ones((n, 1))
    k = np.hypot(kx, ky)
    with np.errstate(divide="ignore", invalid="ignore"):
      khat = np.nan_to_num(np.stack([kx / k, ky / k], axis=-1))
    ocean._h0 = (h0.astype(np.float32), np.sqrt(GRAVITY * k), khat.astype(np.float32))  # ω float64: ``_phase``
    interpolation = snapshot_error(variance, k, opt.ocean_dt)
    if interpolation > SNAPSHOT_VELOCITY_RTOL:
      fine, coarse = 1e-4, opt.ocean_dt  # the largest ocean_dt within the bound, by bisection (error grows with it)
      for _ in range(20):
        middle = math.sqrt(fine * coarse)
        fine, coarse = (middle, coarse) if snapshot_error(variance, k, middle) <= SNAPSHOT_VELOCITY_RTOL else (fine, middle)
      warnings.warn(
        f"Ocean.fft: at ocean_dt = {opt.ocean_dt} s the water velocity between snapshots is {100 * interpolation:.2g}% "
        f"rms off (cubic interpolation in time across waves of periods down to "
        f"{2 * math.pi / math.sqrt(GRAVITY * math.pi * n / opt.size):.3g} s); use ocean_dt <= {fine:.2g} s",
        stacklevel=2)
    if depth_layers:
      layers = layer_depths(opt, ocean.peak_wavenumber, variance, k)
      ocean._layer_weights = layer_weights(variance, k, layers)
      ocean._layers = [(depth, nl, layer_attenuation(k, depth, nl)) for depth, nl in layers]
    split = velocity_split_resolution(opt, math.sqrt(float(variance.sum())))
    if split:
      ocean._split = (0.0, split, layer_attenuation(k, 0.0, split))
    # This patch's own components: 2|h0(k)|² is the variance of the wave along +k̂ that cell k carries.
    decay = k if depth_layers else np.full_like(k, ocean.peak_wavenumber)
    ocean._setdown = setdown_correction(2.0 * (h0**2).sum(axis=-1), k, decay, np.full_like(k, opt.choppiness))
    ocean._stretch_drift = stretch_drift_correction(2.0 * (h0**2).sum(axis=-1), k, khat, decay, ocean.peak_wavenumber,
                                                    ocean._setdown[1], len(ocean._setdown[0]))
    if ocean._split is not None:
      depths = correction_depths(ocean._setdown[1], len(ocean._setdown[0]))
      if ocean._layers:  # level 0's weight in its interval (``_layer_interval``), none under the first layer
        top = ocean._layers[0][0]
        samples = np.linspace(0.0, top, ocean._layer_weights.shape[1])
        surface_weight = np.where(depths < top, np.interp(depths, samples, ocean._layer_weights[0, :, 0]), 0.0)
      else:
        surface_weight = np.exp(-ocean.peak_wavenumber * depths)
      ocean._stretch_drift += split_drift_correction(2.0 * (h0**2).sum(axis=-1), k, khat, opt.choppiness,
                                                     ocean._split[1], surface_weight)
    if opt.choppiness > 0.0:
      folded, single_valued = fold_extent(h0, khat, opt.choppiness, opt.size / n)
      if folded > 0.0:
        warnings.warn(
          f"Ocean.fft: at choppiness {opt.choppiness} the displacement folds the surface over {100 * folded:.2g}% "
          f"of the patch at t = 0 (the Jacobian of x + λ·D is not positive there): the surface overhangs, so a "
          f"point under a fold has several heights and a query returns one of them, which may jump as the fold "
          f"moves; choppiness <= {single_valued:.2g} keeps this sea single-valued at t = 0", stacklevel=2)
    return ocean

  @property
  def _grids(self) -> list:
    """The grids under the FFT sea's surface grid, as ``_FFTDeviceState`` stores them: the depth layers, then
    the split grid if any."""
    return self._layers + ([self._split] if self._split is not None else [])

  # -- device data -----------------------------------------------------------------------------------------

  def _state(self, device) -> _FFTDeviceState:
    key = str(wp.get_device(device))
    if key not in self._states:
      self._states[key] = _FFTDeviceState(*self._h0, self.option.resolution, wp.get_device(device), self._grids,
                                          len(self._layers))
    return self._states[key]

  def data(self, device=None) -> OceanData:
    """The ``OceanData`` struct that kernels on ``device`` pass to ``water_at``. On the FFT sea its snapshots are
    those of the last ``refresh`` (or ``refresh_from_clock``) on that device: a kernel's query at a time more
    than one snapshot interval away from them gets NaN water."""
    device = wp.get_device(device)
    key = str(device)
    if key in self._data:
      return self._data[key]
    d = OceanData()
    d.kind = int(self.kind)
    d.level = self.level
    d.nwave = len(self.waves)
    d.wave = wp.array(self._wave_table, dtype=wp.vec4, device=device)
    d.wave_dir = wp.array(self._dir_table, dtype=wp.vec3, device=device)
    d.wave_at_label = wp.array(self._wave_at_label, dtype=int, device=device)
    d.wave_omega = wp.array(self._omega_table, dtype=wp.float64, device=device)
    d.search_iters = SEARCH_ITERS
    d.setdown = wp.array(self._setdown[0], dtype=float, device=device)
    d.setdown_depth = self._setdown[1]
    d.stretch_drift = wp.array(self._stretch_drift, dtype=wp.vec2, device=device)
    if self.kind == OceanKind.FFT:
      st = self._state(device)
      d.grid = st.grid
      d.slot_index = st.slot_index
      d.pair = st.pair
      d.resolution = self.option.resolution
      d.cells_per_metre = self.option.resolution / self.option.size
      d.ocean_dt = self.option.ocean_dt
      d.choppiness = self.option.choppiness
      d.decay = self.peak_wavenumber
      d.layers = len(self._layers)
      d.split_layer = len(self._layers) if self._split is not None else -1
      d.layer_grid, d.layer_shape = st.layer_grid, st.layer_shape
      d.layer_depth = wp.array(np.array([(depth, nl / self.option.size) for depth, nl, *_ in self._grids] or [(0, 1)],
                                        dtype=np.float32), dtype=wp.vec2, device=device)
      d.layer_weights = wp.array(self._layer_weights, dtype=wp.vec2, device=device)
      d.deep_decay = 2.0 * math.pi / self.option.size
      d.now, d.now_d, d.now_label = st.now, st.now_d, st.now_label
      d.now_time, d.now_label_time = st.now_time, st.now_label_time
    else:
      d.grid = wp.zeros((2, 1, 1), dtype=vec6, device=device)
      d.slot_index = wp.zeros(2, dtype=wp.int64, device=device)
      d.pair = wp.array([0, 1], dtype=int, device=device)
      d.resolution = 1
      d.cells_per_metre = 1.0
      d.ocean_dt = 1.0
      d.choppiness = 0.0
      d.decay = 0.0
      d.layers = 0
      d.split_layer = -1
      d.layer_grid = wp.zeros(1, dtype=vec6, device=device)
      d.layer_shape = wp.zeros(1, dtype=wp.vec2i, device=device)
      d.layer_depth = wp.zeros(1, dtype=wp.vec2, device=device)
      d.layer_weights = wp.zeros((1, 2), dtype=wp.vec2, device=device)
      d.deep_decay = 0.0
      d.now = wp.zeros((1, 1), dtype=vec6, device=device)
      d.now_d = wp.zeros((1, 1), dtype=wp.vec2, device=device)
      d.now_label = wp.zeros((1, 1), dtype=wp.vec2, device=device)
      d.now_time = wp.full(1, float("nan"), dtype=wp.float64, device=device)
      d.now_label_time = d.now_time
    self._data[key] = d
    return d

  def _launch_refresh(self, st: _FFTDeviceState, replay: bool = False):
    """Runs one refresh's launches (``st.dirty`` says which of its two work blocks run). With ``replay``, from a
    Warp graph of them recorded on first use, for a host-driven refresh on the CPU device: its 25 launches
    took 0.24 ms from Python at 256², the graph 0.07 ms. (Not inside a caller's own capture.)"""
    if st.commands is None:
      n = self.option.resolution
      dev = st.device
      fft = st.fft
      # The layers' inputs: 8 lanes at a time from the surface's in the CPU's vector layout, else cell by cell
      # from the spectrum kernel; either way before the surface's transform overwrites its input.
      vector_layout = st.vector_layout
      if fft.tile_fft:
        spectrum = wp.launch(
          _spectrum_kernel, dim=(2, n // 2 + 1, n // _chunk(dev, n)),
          inputs=[st.h0, st.omega, st.khat, st.work_index, st.dirty, self.option.ocean_dt, n, _chunk(dev, n),
                  fft.in_row, 0 if vector_layout else len(self._grids), st.layer_cell, st.layer_row_of,
                  st.layer_attenuation],
          outputs=[fft.in_re, fft.in_im, st.layer_in], device=dev, record_cmd=True)
      else:
        spectrum = wp.launch(_spectrum_lanes_kernel, dim=(2, n),
                             inputs=[*st.lane_tables, st.work_index, st.dirty, self.option.ocean_dt, n, fft.in_row],
                             outputs=list(fft.in_lanes), device=dev, record_cmd=True)

      def pack(transform, blocks: int, size: int, count: int, first: int, shape: wp.array, grid: wp.array):
        fields = [transform.out_re, transform.out_im, st.dirty, st.target, size, count, first]
        chunk = _chunk(dev, size)
        if vector_layout and chunk == size:  # whole rows of contiguous floats: 8 nodes at a time
          return wp.launch(_pack_rows_kernel, dim=(blocks, size), inputs=[*fields, shape, grid], device=dev,
                           record_cmd=True)
        return wp.launch(_pack_kernel, dim=(blocks, size, size // chunk), inputs=[*fields, chunk, shape, grid],
                         device=dev, record_cmd=True)

      st.commands = [
        spectrum,
        *[transform.low_pass_from(fft, weight, 3, count, st.dirty, record_cmd=True)
          for _, _, count, transform, weight in st.layer_groups if vector_layout],
        *fft.launches(st.dirty, group=3, record_cmd=True),
        pack(fft, 2, n, 1, 0, st.grid_shape, st.grid_nodes),
      ]
      for nl, first, count, transform, _ in st.layer_groups:  # the fields at depth
        st.commands += [*transform.launches(st.dirty, group=3 * count, record_cmd=True),
                        pack(transform, 2 * count, nl, count, first, st.layer_shape, st.layer_grid)]
    if replay and st.graph is not None:
      wp.capture_launch(st.graph)
      return
    def launch_all():
      for cmd in st.commands:
        cmd.launch()

    launch_all()
    if replay:  # recorded after this run: a CPU capture records launches without running them
      with wp.ScopedCapture(device=st.device) as capture:
        launch_all()
      st.graph = capture.graph

  def refresh(self, t: float, device=None, clock=None):
    """Makes the snapshots that bracket time ``t`` (s) current on ``device``; host-driven. Snapshots still
    held from earlier calls are reused (see ``SNAPSHOT_CACHE_BYTES``), so only missing ones are computed.
    ``clock`` names who steps at ``t`` (any hashable, e.g. an MjData's identity), so that the cache keeps
    the snapshots of every clock in use; Python queries count as one clock."""
    if self.kind != OceanKind.FFT:
      return
    t = float(t)
    if not math.isfinite(t):
      raise ValueError(f"t must be a finite time in seconds, got {t}")
    st = self._state(device)
    j = math.floor(t / self.option.ocean_dt)
    if abs(j) > MAX_SNAPSHOT:
      raise ValueError(f"t = {t} s is beyond this FFT ocean's time range, ±ocean_dt·{MAX_SNAPSHOT} = "
                       f"±{self.option.ocean_dt * MAX_SNAPSHOT:.3g} s; use a larger ocean_dt or restart the clock")
    with HOST_KERNEL_LOCK:
      if st.host_pair == j:
        return
      pair, work = st.host_plan(j, clock)
      if work:
        blocks = work + work[:1] * (2 - len(work))  # an idle second block repeats the first, not dirty
        st.work_index.assign(np.array([snap for snap, _ in blocks], dtype=np.int64))
        st.target.assign(np.array([slot for _, slot in blocks], dtype=np.int32))
        st.dirty.assign(np.array([1, int(len(work) == 2)], dtype=np.int32))
        self._launch_refresh(st, replay=not st.device.is_cuda)
        st.slot_index.assign(np.array(st.host_snap, dtype=np.int64))
      st.pair.assign(np.array(pair, dtype=np.int32))
      st.now_time.fill_(float("nan"))  # the blended grid is of other snapshots now
      st.host_pair = j

  def refresh_from_clock(self, clock: wp.array, device=None, label_grid: bool | None = None):
    """Device-driven refresh from ``clock`` (a one-element float64 array, s): no host sync, graph-capturable.
    Slots already current are skipped inside the kernels; then both are blended to the clock's time, so
    queries at that time read one grid instead of two. With ``label_grid`` (default: on CUDA devices) the
    label grid of that surface is found too, so that their height searches start next to the root: it
    costs a search per grid node (6 ms at 256² on one CPU core, microseconds on a GPU) and saves most of
    the search of every query; the water agrees with the search from scratch to ~1e-5 m."""
    if self.kind != OceanKind.FFT:
      return
    st = self._state(device)
    st.invalidate_host_mirror()
    wp.launch(_plan_kernel, dim=2, inputs=[clock, self.option.ocean_dt],
              outputs=[st.slot_index, st.work_index, st.target, st.dirty, st.pair], device=st.device)
    self._launch_refresh(st)
    n, chunk = self.option.resolution, _chunk(st.device, self.option.resolution)
    data = self.data(st.device)
    wp.launch(_blend_kernel, dim=(n, n // chunk), inputs=[data, clock, chunk],
              outputs=[st.now, st.now_d, st.now_time, st.now_label_time], device=st.device)
    if label_grid is None:
      label_grid = st.device.is_cuda
    if label_grid and self.option.choppiness > 0.0:
      wp.launch(_label_kernel, dim=(n, n // chunk), inputs=[data, clock, chunk],
                outputs=[st.now_label, st.now_label_time], device=st.device)

  # -- Python queries --------------------------------------------------------------------------------------

  def _launch_points(self, kernel, dtype, xyz, t: float, device) -> np.ndarray:
    number = isinstance(t, numbers.Real) or (isinstance(t, np.ndarray) and t.ndim == 0)
    if isinstance(t, (bool, np.bool_)) or not number:
      raise ValueError(f"t must be a time in seconds (a number), got {t!r}")  # '1.0' and True were taken as 1 s
    t = float(t)
    if not math.isfinite(t):
      raise ValueError(f"t must be a finite time in seconds, got {t}")
    pts = np.array(xyz, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
      raise ValueError(f"xyz must have shape (n, 3) (points in m), got {pts.shape}")
    if self.kind == OceanKind.FFT:  # the periodic patch's position in float64: float32 lost 4 cm at 1000 km
      with np.errstate(invalid="ignore"):
        pts[:, :2] = np.mod(pts[:, :2], self.option.size)
    pts = np.ascontiguousarray(pts, dtype=np.float32)
    device = wp.get_device(device)
    with HOST_KERNEL_LOCK:  # the refresh and the query read the same pair of snapshots
      self.refresh(t, device)
      out = wp.empty(len(pts), dtype=dtype, device=device)
      wp.launch(kernel, dim=len(pts), inputs=[self.data(device), wp.array(pts, dtype=wp.vec3, device=device), t],
                outputs=[out], device=device)
      return out.numpy()

  def query(self, xyz, t: float, device=None) -> np.ndarray:
    """(η, u_x, u_y, u_z) of ``water_at`` for points ``xyz`` of shape (n, 3) in m at time ``t`` in s."""
    return self._launch_points(_query_kernel, wp.vec4, xyz, t, device)

  def acceleration(self, xyz, t: float, device=None) -> np.ndarray:
    """Water acceleration at points ``xyz`` (n, 3) in m, at time ``t`` in s: (n, 3) in m/s², ∂u/∂t of the
    velocity at each fixed point (``water_acceleration_at``); a particle's adds (u·∇)u."""
    return self._launch_points(_accel_kernel, wp.vec3, xyz, t, device)

  def height(self, xy, t: float, device=None) -> np.ndarray:
    """Water-surface height above each horizontal point ``xy`` (n, 2) in m, at time ``t`` in s: (n,) in m."""
    xy = np.asarray(xy, dtype=np.float64)
    if xy.ndim != 2 or xy.shape[1] != 2:
      raise ValueError(f"xy must have shape (n, 2), got {xy.shape}")
    pts = np.concatenate([xy, np.full((len(xy), 1), -1e6)], axis=1)
    return self.query(pts, t, device)[:, 0]

  def velocity(self, xyz, t: float, device=None) -> np.ndarray:
    """Water velocity at points ``xyz`` (n, 3) in m, at time ``t`` in s: (n, 3) in m/s."""
    return self.query(xyz, t, device)[:, 1:]

  def surface_grid(self, t: float, extent: float, n: int, center=(0.0, 0.0), device=None) -> np.ndarray:
    """Heights on an n×n grid of ``extent`` m around ``center``, for drawing: (n, n), [iy, ix], in m."""
    x = np.linspace(-extent / 2, extent / 2, n) + center[0]
    y = np.linspace(-extent / 2, extent / 2, n) + center[1]
    xx, yy = np.meshgrid(x, y)
    return self.height(np.stack([xx.ravel(), yy.ravel()], axis=1), t, device).reshape(n, n)
