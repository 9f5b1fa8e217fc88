"""The ocean against its spectrum, linear wave theory and brute force; bad input; determinism."""

import contextlib
import functools
import math
import warnings

import numpy as np
import pytest
import warp as wp

import mjfloat
from mjfloat import fft as fft_mod
from mjfloat import ocean as ocean_mod
from mjfloat.types import OceanData, vec5

FFT_PARITY_RTOL = 1e-5
"""The inverse 2-D FFT against numpy's on random complex float32 data, relative max error."""
HS_RTOL = 0.05
"""Significant wave height 4·std(η) against the Pierson–Moskowitz Hs = 0.209·U²/g."""
TP_RTOL = 0.10
"""Peak period of the realised spectrum against Tp = 2π/ω_p."""
DISPERSION_RTOL = 0.01
"""Phase speed of a single FFT mode against √(g/k)."""
CHOPPY_SEARCH_TOL_HS = 0.005
"""Choppy height query against a brute-force dense search, as a fraction of Hs."""
RATE_RTOL = 0.02
"""∂η/∂t from the velocity field against a central difference in time."""
VARIANCE_FORM_RTOL = 1e-12
"""Each cell's variance from the closed wavenumber form against S(ω)·D(θ)·(dω/dk)/k, relative to the largest."""
CONTINUITY_GAIN = 20.0
"""|Δη| across a snapshot refresh over ε must stay below this times Hs/Tp·ε: no pops."""


def _grid_points(size, n):
  g = np.arange(n) * size / n
  xx, yy = np.meshgrid(g, g)
  return np.stack([xx.ravel(), yy.ravel()], axis=1)


@pytest.mark.parametrize("device,tile_fft", [
  ("cpu", False), ("cpu", True),
  pytest.param("cuda:0", True, marks=pytest.mark.skipif(not wp.get_cuda_device_count(), reason="needs a CUDA device")),
], ids=["cpu-vector_passes", "cpu-tile_fft", "cuda-tile_fft"])
@pytest.mark.parametrize("n", [8, 16, 64, 128, 256])
def test_inverse_fft_matches_numpy(n, device, tile_fft):
  """Both implementations (the tile FFT is CUDA's, run on the CPU device too); odd and even powers of two
  (a lone radix-2 stage or none), down to one 8×8 tile of the vector layout's transpose; blocks not flagged
  dirty are left alone."""
  blocks = 4
  rng = np.random.default_rng(n)
  data = (rng.standard_normal((blocks, n, n)) + 1j * rng.standard_normal((blocks, n, n))).astype(np.complex64)
  fft = fft_mod.InverseFFT2(blocks, n, device, tile_fft=tile_fft)
  rows = np.concatenate([b * n + fft.in_row.numpy() for b in range(blocks)])  # row of each (b, k_x)
  spec_re, spec_im = np.zeros((blocks * n, n), np.float32), np.zeros((blocks * n, n), np.float32)
  spec_re[rows], spec_im[rows] = data.real.reshape(-1, n), data.imag.reshape(-1, n)
  wp.copy(fft.in_re, wp.array(spec_re, device=device))  # a device-side copy: the views may be strided
  wp.copy(fft.in_im, wp.array(spec_im, device=device))
  before = (fft.out_re.numpy() + 1j * fft.out_im.numpy()).reshape(blocks, n, n)
  fft.launches(wp.array([1, 0], dtype=int, device=device), group=2)
  got = (fft.out_re.numpy() + 1j * fft.out_im.numpy()).reshape(blocks, n, n)
  for b in range(2):
    ref = np.fft.ifft2(data[b].astype(np.complex128)) * n * n  # unnormalised; rows of ref are x, ours are y
    assert np.abs(got[b] - ref.T).max() / np.abs(ref).max() < FFT_PARITY_RTOL
  np.testing.assert_array_equal(got[2:], before[2:])  # skipped


@pytest.mark.parametrize("tile_fft,cell_per_thread", [(True, False), (False, True), (True, True)],
                         ids=["tile_fft", "cell_per_thread", "cuda"])
def test_ocean_through_cuda_layouts_matches_the_cpu_layout(monkeypatch, tile_fft, cell_per_thread):
  """The spectrum and pack kernels through CUDA's layouts, run here on the CPU device: the tile FFT's (strided
  float views of complex cells, rows in natural order; the spectrum kernel then writes each depth layer's
  cells itself, where the CPU's vector layout fills the layers' inputs from the surface's with
  ``fft.InverseFFT2.low_pass_from``, and ``_spectrum_lanes_kernel`` its spectrum) and one cell per thread (of
  the pack kernel, and of the scalar spectrum kernel under the tile FFT): the same water as the CPU's own
  layout, at the surface and through the depth layers down to 40 m."""
  rng = np.random.default_rng(3)
  xyz = np.concatenate([rng.uniform(0, 128, (500, 2)), rng.uniform(-40.0, 0.0, (500, 1))], axis=1)
  kw = dict(wind_speed=9.0, resolution=64, size=128.0, seed=4)
  vector = mjfloat.Ocean.fft(**kw).query(xyz, 12.34)
  if tile_fft:
    monkeypatch.setattr(ocean_mod, "InverseFFT2", functools.partial(fft_mod.InverseFFT2, tile_fft=True))
  if cell_per_thread:
    monkeypatch.setattr(ocean_mod, "_chunk", lambda device, n: 1)
  ocean = mjfloat.Ocean.fft(**kw)
  other = ocean.query(xyz, 12.34)
  assert ocean._state("cpu").fft.tile_fft == tile_fft and len(ocean._layers) > 1
  scale = np.abs(vector).max(axis=0)
  assert np.abs(other - vector).max(axis=0) / scale == pytest.approx(0.0, abs=FFT_PARITY_RTOL)


@wp.func_native(f"""
#ifdef {fft_mod.SCALAR_SNIPPETS_MACRO}
out[0] = 1;
#else
out[0] = 0;
#endif
""")
def _scalar_snippets_probe(out: wp.array(dtype=int)):
  ...


@wp.kernel(module="unique")
def _scalar_snippets_probe_kernel(out: wp.array(dtype=int)):
  _scalar_snippets_probe(out)


@contextlib.contextmanager
def scalar_snippets():
  """Within the block, the fft and ocean modules (and the probe kernel's) are built on the CPU with
  ``fft.SCALAR_SNIPPETS_MACRO`` defined, so that their native snippets take the scalar branch that NVRTC
  compiles."""
  modules = [fft_mod, ocean_mod, _scalar_snippets_probe_kernel.module]
  saved = [wp.get_module_options(m).get("cpu_compiler_flags") for m in modules]
  try:
    for module, flags in zip(modules, saved):
      defined = f"{flags or wp.config.cpu_compiler_flags or ''} -D{fft_mod.SCALAR_SNIPPETS_MACRO}"
      wp.set_module_options({"cpu_compiler_flags": defined}, module)
    yield
  finally:
    for module, flags in zip(modules, saved):
      wp.set_module_options({"cpu_compiler_flags": flags}, module)


def test_native_snippets_scalar_branch_matches_the_vector_one():
  """The vector layout's transpose and row pack (clang's vector shuffles on the CPU) through their scalar
  branch, which a CUDA build of the same kernels compiles: the same inverse FFT as numpy's, and the same water,
  to the bit, as the vector branch's (both only move floats)."""
  kw = dict(wind_speed=9.0, resolution=64, size=128.0, seed=4)
  rng = np.random.default_rng(3)
  xyz = np.concatenate([rng.uniform(0, 128, (200, 2)), rng.uniform(-40.0, 0.0, (200, 1))], axis=1)
  vector = mjfloat.Ocean.fft(**kw).query(xyz, 12.34)
  probe = wp.zeros(1, dtype=int)
  with scalar_snippets():
    wp.launch(_scalar_snippets_probe_kernel, dim=1, outputs=[probe])
    test_inverse_fft_matches_numpy(16, "cpu", False)
    scalar = mjfloat.Ocean.fft(**kw).query(xyz, 12.34)
  assert probe.numpy()[0] == 1  # the macro reached the compiler
  np.testing.assert_array_equal(scalar, vector)


def test_low_pass_takes_the_coarse_grids_wavenumbers_from_the_fine_one():
  """``InverseFFT2.low_pass_from``: block (s·count + q)·fields + f of a 16² transform gets the cells of a 64²
  one's block s·fields + f at wavenumber indices −8…7 on both axes, times weight[q]; snapshot blocks not
  flagged dirty are left alone."""
  fields, count, n, fine_n = 3, 2, 16, 64
  rng = np.random.default_rng(5)
  fine = fft_mod.InverseFFT2(2 * fields, fine_n, "cpu")
  spec = rng.standard_normal((2, 2 * fields, fine_n, fine_n)).astype(np.float32)  # re/im, block, k_x, k_y
  rows = np.concatenate([b * fine_n + fine.in_row.numpy() for b in range(2 * fields)])
  for part, view in zip(spec, (fine.in_re, fine.in_im)):
    placed = np.zeros((2 * fields * fine_n, fine_n), np.float32)
    placed[rows] = part.reshape(-1, fine_n)
    wp.copy(view, wp.array(placed, device="cpu"))
  weight = rng.uniform(0.5, 1.0, (count, n, n)).astype(np.float32)
  coarse = fft_mod.InverseFFT2(2 * count * fields, n, "cpu")
  coarse.low_pass_from(fine, wp.array(weight, device="cpu"), fields, count, wp.array([1, 0], dtype=int))
  index = np.fft.fftfreq(n, 1.0 / n).astype(int) % fine_n  # the fine grid's index of each coarse wavenumber
  got = [view.numpy().reshape(2 * count * fields, n, n)[:, coarse.in_row.numpy()]  # rows by k_x
         for view in (coarse.in_re, coarse.in_im)]
  for q in range(count):
    for f in range(fields):
      for part in range(2):
        want = spec[part, f][np.ix_(index, index)] * weight[q]
        np.testing.assert_array_equal(got[part][q * fields + f], want)
        assert not np.any(got[part][(count + q) * fields + f])  # snapshot 1, not dirty: still zero


def test_inverse_fft_rejects_a_size_that_is_not_a_power_of_two():
  with pytest.raises(ValueError, match="FFT size must be a power of two ≥ 8, got 96"):
    fft_mod.InverseFFT2(1, 96, "cpu")


@pytest.mark.parametrize("wind_speed,size", [(8.0, 256.0), (12.0, 512.0)])
def test_significant_wave_height_matches_pierson_moskowitz(wind_speed, size):
  variances = []
  for seed in range(6):
    ocean = mjfloat.Ocean.fft(wind_speed=wind_speed, resolution=128, size=size, seed=seed)
    for t in (0.0, 37.0, 91.0):
      variances.append(ocean.height(_grid_points(size, 128), t).var())
  hs_pm = 0.2092 * wind_speed**2 / 9.81  # 2·√(α/β)·U²/g, Pierson & Moskowitz (1964)
  assert ocean.hs_spectrum == pytest.approx(hs_pm, rel=1e-3)
  assert 4.0 * math.sqrt(np.mean(variances)) == pytest.approx(hs_pm, rel=HS_RTOL)


@pytest.mark.parametrize("spectrum,wind_direction,spreading", [("pierson_moskowitz", 0.0, 10.0),
                                                               ("jonswap", 37.0, 2.5)])
def test_cell_variance_is_the_frequency_spectrum_spread_over_the_k_plane(spectrum, wind_direction, spreading):
  opt = mjfloat.types.FFTOption(resolution=64, size=200.0, spectrum=spectrum, wind_direction=wind_direction,
                                spreading=spreading)
  variance = ocean_mod.cell_variance(opt, opt.wind_speed, subsamples=1)
  dk = 2 * np.pi / opt.size
  kx, ky = np.meshgrid(np.fft.fftfreq(64, 1 / 64) * dk, np.fft.fftfreq(64, 1 / 64) * dk, indexing="ij")
  k = np.hypot(kx, ky)
  k[0, 0] = 1.0  # the mean's cell, which carries none
  omega = np.sqrt(9.81 * k)
  theta = np.arctan2(ky, kx) - math.radians(wind_direction)
  s = spreading  # Longuet-Higgins et al. (1963): D = N_s·|cos(θ/2)|^{2s}, normalised over [−π, π]
  spread = math.gamma(s + 1) / (2 * math.sqrt(math.pi) * math.gamma(s + 0.5)) * np.abs(np.cos(theta / 2)) ** (2 * s)
  expected = ocean_mod.frequency_spectrum(omega, opt.wind_speed, spectrum, opt.gamma) * 9.81 / (2 * omega) / k
  expected = expected * spread * dk * dk
  expected[0, 0] = expected[32, :] = expected[:, 32] = 0.0
  assert np.max(np.abs(variance - expected)) <= VARIANCE_FORM_RTOL * expected.max()


def test_peak_period_matches_spectrum():
  wind_speed, size, n = 10.0, 512.0, 128
  energy = None
  for seed in range(8):
    ocean = mjfloat.Ocean.fft(wind_speed=wind_speed, resolution=n, size=size, seed=seed, choppiness=0.0)
    eta = ocean.height(_grid_points(size, n), 5.0).reshape(n, n)
    power = np.abs(np.fft.fft2(eta)) ** 2
    energy = power if energy is None else energy + power
  k = 2 * np.pi * np.hypot(*np.meshgrid(np.fft.fftfreq(n, size / n), np.fft.fftfreq(n, size / n)))
  omega = np.sqrt(9.81 * k)
  bins = np.linspace(0.3, 2.0, 35)
  hist, edges = np.histogram(omega, bins=bins, weights=energy)
  omega_peak = 0.5 * (edges[:-1] + edges[1:])[np.argmax(hist / np.diff(edges))]
  assert 2 * np.pi / omega_peak == pytest.approx(ocean.peak_period, rel=TP_RTOL)
  assert ocean.peak_period == pytest.approx(2 * np.pi * wind_speed / (0.8774 * 9.81), rel=1e-3)


def _single_mode_ocean(mode, amplitude, size=256.0, n=64):
  ocean = mjfloat.Ocean.fft(wind_speed=10.0, resolution=n, size=size, choppiness=0.0)
  h0, omega, khat = ocean._h0
  h0 = np.zeros_like(h0)
  h0[mode[0], mode[1], 0] = amplitude / 2.0
  ocean._h0 = (h0, omega, khat)
  return ocean


def test_single_fft_mode_travels_at_deep_water_phase_speed():
  size, mode = 256.0, (4, 0)
  ocean = _single_mode_ocean(mode, amplitude=0.5, size=size)
  k = 2 * np.pi * mode[0] / size
  x = np.linspace(0, size, 512, endpoint=False)
  xy = np.stack([x, np.full_like(x, 3.0)], 1)

  def phase(t):
    eta = ocean.height(xy, t)
    return np.angle(np.sum(eta * np.exp(-1j * k * x)))

  t0, t1 = 1.0, 3.05
  shift = -np.angle(np.exp(1j * (phase(t1) - phase(t0))))  # crest moves +x: phase kx − ωt falls
  speed = shift / k / (t1 - t0)
  assert speed == pytest.approx(math.sqrt(9.81 / k), rel=DISPERSION_RTOL)


@pytest.mark.parametrize("t", [1e5, 1e7, 3e8, 1e9])
def test_fft_phase_stays_exact_at_late_times(t):
  """Snapshot phases from float64 ω (``ocean._phasor``): the single mode's height at t up to 30 years
  against float64 ω = √(g·k), to ``LATE_PHASE_ATOL`` (a float32 ω moves this wave 15 cm in 116 days)."""
  size, mode, amplitude = 256.0, (4, 0), 0.4
  ocean = _single_mode_ocean(mode, amplitude=amplitude, size=size)
  k = 2 * np.pi * mode[0] / size
  x = np.linspace(0.0, size, 9)
  expected = amplitude * np.cos(k * x - np.mod(math.sqrt(9.81 * k) * t, 2.0 * np.pi))
  np.testing.assert_allclose(ocean.height(np.stack([x, np.full_like(x, 3.0)], 1), t), expected,
                             atol=LATE_PHASE_ATOL)


@wp.kernel
def _user_query_kernel(ocean: OceanData, points: wp.array(dtype=wp.vec3), t: wp.float64, out: wp.array(dtype=wp.vec4)):
  i = wp.tid()
  out[i] = mjfloat.water_at(ocean, points[i], t)


def test_a_kernel_query_of_an_fft_sea_not_refreshed_at_its_time_is_nan():
  """``water_at`` in a user's kernel read flat water before any refresh, and the sea frozen at the last
  refreshed time for any other t: NaN now; after ``refresh(t)`` it is the Python query's water."""
  ocean = mjfloat.Ocean.fft(wind_speed=10.0, resolution=64, size=128.0)
  points = wp.array(np.array([[10.0, 20.0, -1.0], [50.0, 3.0, -1.0]], np.float32), dtype=wp.vec3, device="cpu")

  def kernel_water(t):
    out = wp.empty(2, dtype=wp.vec4, device="cpu")
    wp.launch(_user_query_kernel, dim=2, inputs=[ocean.data("cpu"), points, wp.float64(t)], outputs=[out], device="cpu")
    return out.numpy()

  assert np.all(np.isnan(kernel_water(5.0)))
  ocean.refresh(5.0, "cpu")
  np.testing.assert_array_equal(kernel_water(5.0), ocean.query(points.numpy(), 5.0))
  assert np.all(np.isnan(kernel_water(50.0)))


PHASOR_ATOL = 2e-7
"""``ocean._phasor`` against float64's cos and sin of the same float64 ω·t; measured 1.4e-7 (float32's rounding
of values near 1 is 6e-8)."""


@wp.kernel
def _phasor_kernel(omega: wp.array(dtype=wp.float64), t: wp.float64, out: wp.array(dtype=wp.vec2)):
  i = wp.tid()
  out[i] = ocean_mod._phasor(omega[i], t)


@pytest.mark.parametrize("t", [0.0, 3.3, 1e6, 1e9])
def test_the_spectrum_phasor_is_exp_minus_i_omega_t(t):
  """e^{−iωt} of the spectrum kernels, branch-free polynomials after a float64 reduction to a quadrant: within
  ``PHASOR_ATOL`` of float64 over the FFT sea's ω (0.01–40 rad/s), and on each side of the quadrant
  boundaries, where its swap and signs change."""
  rng = np.random.default_rng(7)
  omega = rng.uniform(0.01, 40.0, 4000)
  if t > 0.0:
    edges = np.pi / 4 * np.arange(1, 17)  # ω·t = m·π/4 ± a hair: the reduction's quadrant edges
    omega = np.concatenate([omega, edges / t * (1 + 1e-12), edges / t * (1 - 1e-12)])
  out = wp.zeros(len(omega), dtype=wp.vec2, device="cpu")
  wp.launch(_phasor_kernel, dim=len(omega), inputs=[wp.array(omega, dtype=wp.float64, device="cpu"), t],
            outputs=[out], device="cpu")
  phase = omega * t
  error = np.abs(out.numpy() - np.stack([np.cos(phase), -np.sin(phase)], 1)).max(axis=1)
  # Beyond float32's rounding, float64's π/2 (off by 2e-17 of itself) shifts the reduced angle by that much of
  # ω·t: 4e-6 rad at ω·t = 3e10 (a 4 cm wave after 30 years), as numpy reduces by the exact π.
  assert np.all(error <= PHASOR_ATOL + np.finfo(np.float64).eps * phase)


SNAPSHOT_ERROR_RTOL = 1e-3
"""``ocean.snapshot_error`` of one wave against the rms error of its height midway between snapshots (measured:
4e-6 of it)."""


def test_snapshot_error_predicts_the_interpolation_between_snapshots_and_a_long_ocean_dt_warns():
  """A single 64 m wave (ω·Δt = 0.98 rad at ocean_dt = 1 s): its height midway between snapshots is off the
  exact wave by what ``snapshot_error`` predicts for it; a 10 m/s sea on 4 m cells at that ocean_dt warns
  (3.3% rms velocity error), naming the ocean_dt that keeps within ``ocean.SNAPSHOT_VELOCITY_RTOL``."""
  with pytest.warns(UserWarning, match=r"at ocean_dt = 1\.0 s the water velocity between snapshots is 3\.3% rms "
                                       r"off .*; use ocean_dt <= 0\.88 s"):
    ocean = mjfloat.Ocean.fft(wind_speed=10.0, resolution=64, size=256.0, choppiness=0.0, ocean_dt=1.0)
  h0 = np.zeros_like(ocean._h0[0])
  h0[4, 0, 0] = 0.25
  ocean._h0 = (h0, *ocean._h0[1:])
  k = 2 * np.pi * 4 / 256.0
  x = np.linspace(0.0, 256.0, 64, endpoint=False)
  t = 7.5  # midway between the snapshots at 7 and 8 s
  exact = 0.5 * np.cos(k * x - math.sqrt(9.81 * k) * t)
  got = ocean.height(np.stack([x, np.zeros_like(x)], 1), t)
  one_wave = np.zeros((1, 1))
  predicted = ocean_mod.snapshot_error(one_wave + 1.0, one_wave + k, 1.0)
  assert np.sqrt(np.mean((got - exact) ** 2) / np.mean(exact**2)) == pytest.approx(predicted, rel=SNAPSHOT_ERROR_RTOL)


def test_gerstner_wave_is_analytic_and_travels_at_phase_speed():
  wave = mjfloat.GerstnerWave(amplitude=0.4, wavelength=30.0, direction=90.0, phase=0.3, steepness=0.0)
  ocean = mjfloat.Ocean.gerstner([wave])
  k, omega = 2 * np.pi / 30.0, math.sqrt(9.81 * 2 * np.pi / 30.0)
  y = np.linspace(0, 60, 50)
  xy = np.stack([np.zeros_like(y), y], 1)
  for t in (0.0, 2.5):
    np.testing.assert_allclose(ocean.height(xy, t), 0.4 * np.cos(k * y - omega * t + 0.3), atol=1e-5)
  assert omega / k == pytest.approx(math.sqrt(9.81 / k), rel=1e-12)


LATE_PHASE_ATOL = 2e-6
"""m: a 0.4 m Gerstner wave's height at t up to 1e9 s (30 years) against float64 ω = √(g·k): a phase reduced
modulo a float32 2π is off by 1.7e-7 rad per wave period, 3.4 mrad after a day, radians after years; a float32
ω, off by 3e-8 of itself, moved the wave 1.3 mm after a day and 15 cm after 116 days."""


@pytest.mark.parametrize("t", [1e5, 1e7, 3e8, 1e9])
def test_gerstner_phase_stays_exact_at_late_times(t):
  ocean = mjfloat.Ocean.gerstner([mjfloat.GerstnerWave(amplitude=0.4, wavelength=30.0, direction=0.0, phase=0.3,
                                                       steepness=0.0)])
  amplitude, k, _, phase = ocean._wave_table[0].astype(np.float64)  # the float32 values the kernels use
  omega = math.sqrt(9.81 * 2.0 * math.pi / 30.0)  # float64, the dispersion relation's
  x = np.linspace(0.0, 30.0, 7)
  expected = amplitude * np.cos(k * x - np.mod(omega * t, 2.0 * np.pi) + phase)
  np.testing.assert_allclose(ocean.height(np.stack([x, np.zeros_like(x)], 1), t), expected, atol=LATE_PHASE_ATOL)


GERSTNER_CHOPPY_ATOL = 5e-5
"""m: choppy Gerstner heights against the float64 root of x0 − Q·A·sin(k·x0 − ωt) = x, for queries up to
100 m out, where a float32 position resolves ~8e-6 m. The paper's fixed-point search, capped at eight
iterations, converges at rate Q·A·k: it was off by 8e-4 m at Q·A·k = 0.59 and by 6.6 cm at 0.9, the steepest
wave allowed."""


@pytest.mark.parametrize("amplitude,wavelength,steepness",
                         [(0.5, 40.0, 0.5), (1.0, 12.0, 0.9), (1.0, 8.0, 0.75), (0.9 * 10.0 / (2 * np.pi), 10.0, 1.0)])
def test_choppy_gerstner_height_matches_the_exact_root(amplitude, wavelength, steepness):
  ocean = mjfloat.Ocean.gerstner([mjfloat.GerstnerWave(amplitude, wavelength, 0.0, 0.0, steepness)])
  k, t = 2 * np.pi / wavelength, 1.0
  omega = math.sqrt(9.81 * k)
  x = np.random.default_rng(0).uniform(0, 100, 5000)
  label = x.copy()
  for _ in range(50):  # Newton in float64, to convergence
    theta = k * label - omega * t
    label -= (label - steepness * amplitude * np.sin(theta) - x) / (1 - steepness * amplitude * k * np.cos(theta))
  got = ocean.height(np.c_[x, np.zeros_like(x)], t)
  np.testing.assert_allclose(got, amplitude * np.cos(k * label - omega * t), rtol=0, atol=GERSTNER_CHOPPY_ATOL)


def _grid_field(ocean, t):
  """Snapshot fields (η, Dx, Dy) at a snapshot time, read back off the device."""
  ocean.refresh(t)
  st = ocean._state("cpu")
  return st.grid.numpy()[st.pair.numpy()[0]]  # the earlier of the pair: snapshot floor(t / ocean_dt)


def test_choppy_height_matches_brute_force_search():
  n, size = 128, 256.0
  ocean = mjfloat.Ocean.fft(wind_speed=10.0, resolution=n, size=size, choppiness=1.0, seed=3, ocean_dt=0.125)
  t = 4.0  # a snapshot time: the interpolant is the grid itself
  grid = _grid_field(ocean, t)

  def field(lx, ly):
    """(η, x + Dx, y + Dy) at labels, by the same periodic bilinear interpolation as the query."""
    u, v = lx * n / size, ly * n / size
    i0, j0 = np.floor(u).astype(int), np.floor(v).astype(int)
    fu, fv = (u - i0)[..., None], (v - j0)[..., None]
    i0, j0, i1, j1 = i0 % n, j0 % n, (i0 + 1) % n, (j0 + 1) % n
    g = (grid[j0, i0] * (1 - fu) + grid[j0, i1] * fu) * (1 - fv) + (grid[j1, i0] * (1 - fu) + grid[j1, i1] * fu) * fv
    return g[..., 0], lx + g[..., 1], ly + g[..., 2]

  # Dense search: every label on an 8× finer grid, then Newton on the nearest with the exact map.
  lab = np.arange(n * 8) * size / (n * 8)
  lx, ly = np.meshgrid(lab, lab)
  _, px, py = field(lx, ly)
  queries = np.random.default_rng(0).uniform(20.0, 230.0, (200, 2))
  brute = np.empty(len(queries))
  h = 1e-4
  for q, target in enumerate(queries):
    iy, ix = np.unravel_index(np.argmin((px - target[0]) ** 2 + (py - target[1]) ** 2), px.shape)
    label = np.array([lx[iy, ix], ly[iy, ix]])
    for _ in range(8):
      _, x, y = field(label[0], label[1])
      _, xa, ya = field(label[0] + h, label[1])
      _, xb, yb = field(label[0], label[1] + h)
      jac = np.array([[xa - x, xb - x], [ya - y, yb - y]]) / h
      label = label + np.linalg.solve(jac, target - [x, y])
    brute[q] = field(label[0], label[1])[0]
  got = ocean.height(queries, t)
  assert np.abs(got - brute).max() < CHOPPY_SEARCH_TOL_HS * ocean.hs


STEEP_SEA_WORST_HS = 0.05
"""Worst height error on a steep FFT sea (a 1024² grid at choppiness 2: displacements of 15 cells, where the
field nearly folds), as a fraction of Hs, at labels mapped forward to the query points (seen: 0.013; before the
step halving and the continuation in λ, 0.6)."""
STEEP_SEA_OFF_FRACTION = 5e-4
"""Share of those queries off by more than 1% of Hs (seen: 1e-4; before, 1.1e-3)."""


def test_steep_choppy_sea_heights_match_the_labels_they_come_from():
  with pytest.warns(UserWarning, match=r"at choppiness 2\.0 the displacement folds the surface over .*% of the "
                    r"patch at t = 0 .* choppiness <= 1\.6 keeps this sea single-valued"):
    ocean = mjfloat.Ocean.fft(wind_speed=10.0, resolution=1024, size=256.0, choppiness=2.0, seed=0, ocean_dt=0.1)
  t = 0.5  # a snapshot time: the interpolant is the grid itself
  grid = _grid_field(ocean, t)
  n, cell = 1024, 256.0 / 1024
  labels = np.random.default_rng(1).uniform(0.0, 256.0, (20000, 2))
  u = labels / cell
  i0 = np.floor(u).astype(int)
  f = u - i0
  i0, j0, i1, j1 = i0[:, 0] % n, i0[:, 1] % n, (i0[:, 0] + 1) % n, (i0[:, 1] + 1) % n
  fu, fv = f[:, :1], f[:, 1:]
  g = (grid[j0, i0] * (1 - fu) + grid[j0, i1] * fu) * (1 - fv) + (grid[j1, i0] * (1 - fu) + grid[j1, i1] * fu) * fv
  # Where the surface is steep, a nearby overturned patch may also lie over the point: keep labels whose
  # cell does not fold, as a query over a fold has several right answers.
  d = grid[..., 1:3] * 2.0 / cell
  jac = ((1 + np.roll(d[..., 0], -1, 1) - d[..., 0]) * (1 + np.roll(d[..., 1], -1, 0) - d[..., 1])
         - (np.roll(d[..., 0], -1, 0) - d[..., 0]) * (np.roll(d[..., 1], -1, 1) - d[..., 1]))
  unfolded = jac[j0, i0] > 0.2
  error = np.abs(ocean.height(labels + 2.0 * g[:, 1:3], t) - g[:, 0])[unfolded] / ocean.hs
  assert error.max() < STEEP_SEA_WORST_HS
  assert np.mean(error > 0.01) < STEEP_SEA_OFF_FRACTION


@pytest.mark.parametrize("wind_speed", [10.0, 25.0])
def test_the_default_choppiness_does_not_fold_the_sea(wind_speed):
  with warnings.catch_warnings():
    warnings.simplefilter("error")
    mjfloat.Ocean.fft(wind_speed=wind_speed, resolution=256, size=256.0 if wind_speed < 20 else 1024.0)


GERSTNER_NEAR_FOLD_ATOL_HS = 1e-4
"""Heights of two choppy Gerstner waves of Σ Q·A·k = 0.99 (the bound is 1) against the analytic trochoid at
forward-mapped labels, as a fraction of Hs (seen: 9e-6; plain Newton from the query point, before: 0.67)."""


def test_gerstner_heights_near_the_fold_bound_match_the_trochoid():
  k = 2 * np.pi / 50.0
  waves = [mjfloat.GerstnerWave(0.99 * 0.6 / k, 50.0, 0.0, 0.0, 1.0),
           mjfloat.GerstnerWave(0.99 * 0.4 / (5 * k), 10.0, 10.0, 0.0, 1.0)]
  ocean = mjfloat.Ocean.gerstner(waves)
  labels = np.random.default_rng(0).uniform(-200.0, 200.0, (20000, 2))
  t = 3.7
  xy, eta = labels.copy(), np.zeros(len(labels))
  for w in waves:
    kw, direction = 2 * np.pi / w.wavelength, np.radians(w.direction)
    d = np.array([np.cos(direction), np.sin(direction)])
    theta = kw * labels @ d - math.sqrt(9.81 * kw) * t + w.phase
    xy -= np.outer(np.sin(theta), d) * (w.steepness * w.amplitude)
    eta += w.amplitude * np.cos(theta)
  assert np.abs(ocean.height(xy, t) - eta).max() < GERSTNER_NEAR_FOLD_ATOL_HS * ocean.hs


EARLY_EXIT_ATOL = 2e-5
"""Heights (m) and velocities (m/s) of the search that may stop after two Newton steps, against the search
that always takes ``NEWTON_ITERS``: the step left out is quadratically small (seen: 6e-6 m, 3e-5 m/s over
2e5 queries; 2000 here)."""


@pytest.mark.parametrize("hs", [2.5, 8.5])
def test_newton_early_exit_changes_the_water_by_float_noise(hs, monkeypatch):
  ocean = mjfloat.Ocean.fft(hs=hs, resolution=128, size=256.0, seed=5)
  xyz = np.c_[np.random.default_rng(3).uniform(-200, 200, (2000, 2)), np.full(2000, -0.5)]
  early = ocean.query(xyz, 3.05)
  monkeypatch.setattr(ocean_mod, "NEWTON_EXIT_STEP", 0.0)  # every query takes all its steps
  ocean_mod._query_kernel.module.mark_modified()
  try:
    full = ocean.query(xyz, 3.05)
  finally:
    monkeypatch.undo()
    ocean_mod._query_kernel.module.mark_modified()
  assert not np.array_equal(early, full)  # the exit was taken, and changed something
  np.testing.assert_allclose(early, full, atol=EARLY_EXIT_ATOL)


WARM_START_ATOL = 5e-5
"""Heights (m) and velocities (m/s) of height searches started from the previous query's label offset, as a
body's random points are, against searches from the query point (seen: 7e-6 m and 2.4e-5 m/s at Hs 8.5 m,
over 20 000 queries)."""


@wp.kernel
def _walk_kernel(ocean: OceanData, points: wp.array(dtype=wp.vec3), t: wp.float64, warm_out: wp.array(dtype=vec5),
                 cold_out: wp.array(dtype=vec5)):
  blended, slots, value, rate = ocean_mod.query_clock(ocean, t)
  offset = wp.vec2(0.0)
  for i in range(points.shape[0]):
    water, offset = ocean_mod.water_and_head_from(ocean, points[i], t, blended, slots, value, rate, offset)
    warm_out[i] = water
    cold_out[i] = ocean_mod.water_and_head_at_clocked(ocean, points[i], t, blended, slots, value, rate)


@pytest.mark.parametrize("hs", [2.5, 8.5])
def test_a_search_started_from_the_last_label_gives_the_same_water(hs):
  """Queries along a walk of 5 cm steps with a jump of metres every 50 (a lane moving on to another
  triangle), each searching from the label offset of the one before."""
  ocean = mjfloat.Ocean.fft(hs=hs, resolution=128, size=256.0, seed=1)
  rng = np.random.default_rng(0)
  steps = rng.normal(0.0, 0.05, (4000, 2))
  steps[::50] = rng.uniform(-5.0, 5.0, (80, 2))
  xy = 30.0 + np.cumsum(steps, axis=0)
  t = 12.345
  z = ocean.height(xy, t) + rng.uniform(-1.0, 0.2, len(xy))
  warm, cold = wp.zeros(len(xy), dtype=vec5), wp.zeros(len(xy), dtype=vec5)
  wp.launch(_walk_kernel, dim=1, inputs=[ocean.data("cpu"), wp.array(np.c_[xy, z], dtype=wp.vec3), t, warm, cold])
  assert not np.array_equal(warm.numpy(), cold.numpy())  # the searches did differ
  np.testing.assert_allclose(warm.numpy(), cold.numpy(), atol=WARM_START_ATOL)


@wp.kernel
def _head_kernel(ocean: OceanData, points: wp.array(dtype=wp.vec3), t: wp.float64, out: wp.array(dtype=vec5)):
  i = wp.tid()
  out[i] = ocean_mod.water_and_head_at(ocean, points[i], t)


def _linear_theory(ocean, xy, t, depth, stretch):
  """Each component of the FFT sea's own spectrum decayed with its own wavenumber, summed at xy (n, 2) at
  time t, ``depth`` (n,) under the surface (Wheeler stretching): the head's wave part, and the velocity and
  its rate at the fixed point times ``stretch`` = (G, ∂G/∂η) of ``ocean._velocity_stretch`` (n, 2)."""
  h0, _, _ = ocean._h0
  n, size = h0.shape[0], ocean.option.size
  h0 = h0[..., 0].astype(np.float64) + 1j * h0[..., 1]
  mirror = (-np.arange(n)) % n
  wavenumber = np.fft.fftfreq(n, 1.0 / n) * 2 * np.pi / size
  kx, ky = (a.ravel() for a in np.meshgrid(wavenumber, wavenumber, indexing="ij"))
  k = np.hypot(kx, ky)
  omega = np.sqrt(9.81 * k)
  ahead, behind = h0.ravel() * np.exp(-1j * omega * t), np.conj(h0[mirror][:, mirror]).ravel() * np.exp(1j * omega * t)
  h, rate = ahead + behind, -1j * omega * (ahead - behind)  # Tessendorf (2001) eq. 26 and its time derivative
  with np.errstate(invalid="ignore", divide="ignore"):
    across = np.nan_to_num(np.stack([1j * kx / k, 1j * ky / k, np.ones_like(k)]))  # i·k̂ and 1: (u, v, w) of η
  phase = np.exp(1j * (xy[:, :1] * kx + xy[:, 1:] * ky))
  decayed = phase * np.exp(-k * depth[:, None])
  head = (decayed * h).sum(1).real
  eta_rate = (phase * rate).sum(1).real  # the depth η − z moves with the surface
  velocity = np.stack([(decayed * c * rate).sum(1).real for c in across], 1)
  d_velocity = np.stack([(decayed * c * (-k) * rate).sum(1).real for c in across], 1)  # ∂/∂depth
  d_time = np.stack([(decayed * c * (-omega**2) * h).sum(1).real for c in across], 1)
  acceleration = stretch[:, :1] * (d_time + d_velocity * eta_rate[:, None]) + velocity * (stretch[:, 1:] * eta_rate[:, None])
  return head, velocity * stretch[:, :1], acceleration


DEPTH_FIELD_RTOL = 0.08
"""Rms of the FFT sea's head, velocity and acceleration under the surface against linear theory's, each
component decayed with its own wavenumber (under Wheeler stretching, the velocity times the peak's profile
correction), over that of linear theory's, at grid nodes 1–60 m down: measured 0.6–6.3% (with the peak's
wavenumber for all components, as before the depth layers: 11–240%)."""


@pytest.mark.parametrize("size,resolution,depth", [(256.0, 64, 1.0), (256.0, 64, 5.0), (256.0, 64, 20.0),
                                                   (256.0, 64, 60.0), (1024.0, 256, 1.66), (1024.0, 256, 3.3)])
def test_the_water_under_the_fft_sea_decays_per_component_as_linear_theory(size, resolution, depth):
  """Also on a coarse grid (4 m cells, λ_p/19), whose first layers must keep the surface's N: at N/2 they
  dropped 3.6% of the velocity variance 1.66 m down, 24% rms (``ocean.LAYER_DROPPED_VARIANCE``)."""
  ocean = mjfloat.Ocean.fft(wind_speed=10.0, resolution=resolution, size=size, choppiness=0.0, seed=3)
  cell = size / resolution
  nodes = np.random.default_rng(0).integers(0, resolution, (300, 2)) * cell  # the surface's bilinear error nil
  errors, references = [[], [], []], [[], [], []]
  for t in (3.01, 17.33):
    eta = ocean.height(nodes, t)
    xyz = np.c_[nodes, np.full(len(nodes), -depth)]
    heads = wp.zeros(len(xyz), dtype=vec5)
    wp.launch(_head_kernel, dim=len(xyz), inputs=[ocean.data("cpu"), wp.array(xyz, dtype=wp.vec3), t, heads])
    wet = eta > -depth  # under the surface and the mean level: G = e^{k_p·(η − level)}, ∂G/∂η = k_p·G
    stretch = np.exp(ocean.peak_wavenumber * eta[wet])[:, None] * [1.0, ocean.peak_wavenumber]
    exact = _linear_theory(ocean, nodes[wet], t, eta[wet] + depth, stretch)
    model = (heads.numpy()[wet, 4] - depth, ocean.velocity(xyz, t)[wet], ocean.acceleration(xyz, t)[wet])
    for i in range(3):
      errors[i].append(model[i] - exact[i])
      references[i].append(exact[i])
  for name, error, reference in zip(("head", "velocity", "acceleration"), errors, references):
    rms = np.sqrt(np.mean(np.concatenate(error) ** 2) / np.mean(np.concatenate(reference) ** 2))
    assert rms < DEPTH_FIELD_RTOL, name


@pytest.mark.parametrize("t", [6.02, 6.05, 6.099])
def test_without_depth_layers_the_velocity_decays_as_the_peak_wave(t):
  """``depth_layers=False``: linear theory's kinematic surface condition, w = ∂η/∂t at the mean level, with w
  decaying as e^{k_p·z} below it for every component: queried 2 m down, under every crest and trough."""
  ocean = mjfloat.Ocean.fft(wind_speed=9.0, resolution=64, size=256.0, choppiness=0.0, seed=2, depth_layers=False)
  xy = np.random.default_rng(1).uniform(0, 256, (400, 2))
  h, depth = 1e-3, 2.0
  fd = (ocean.height(xy, t + h) - ocean.height(xy, t - h)) / (2 * h)
  w = ocean.velocity(np.concatenate([xy, np.full((len(xy), 1), -depth)], 1), t)[:, 2]
  w_level = w * np.exp(ocean.peak_wavenumber * depth)
  assert np.linalg.norm(w_level - fd) / np.linalg.norm(fd) < RATE_RTOL
  with pytest.raises(ValueError, match=r"depth_layers must be True or False \(or 1 or 0\), got 'no'"):
    mjfloat.Ocean.fft(depth_layers="no")


@pytest.mark.parametrize("make", [lambda: mjfloat.Ocean.calm(), lambda: mjfloat.Ocean.fft(resolution=64),
                                  lambda: mjfloat.Ocean.gerstner([mjfloat.GerstnerWave(0.5, 40.0)])],
                         ids=["calm", "fft", "gerstner"])
def test_a_nan_point_gives_nan_velocity_and_acceleration(make):
  ocean = make()
  point = np.array([[np.nan, 0.0, -1.0]])
  assert np.all(np.isnan(ocean.velocity(point, 1.0))) and np.all(np.isnan(ocean.acceleration(point, 1.0)))


def _moving_water(kind: str, choppy: bool):
  """A 9 m/s FFT sea or two Gerstner waves, at choppiness 1 and steepness 0.8 and 0.6 if ``choppy`` (else
  none), and 300 points 0.5–3 m down: the sea and points of the rate tests below."""
  if kind == "fft":
    ocean = mjfloat.Ocean.fft(wind_speed=9.0, resolution=64, size=256.0, choppiness=float(choppy), seed=5)
  else:
    ocean = mjfloat.Ocean.gerstner([mjfloat.GerstnerWave(0.5, 40.0, 20.0, 0.3, 0.8 if choppy else 0.0),
                                    mjfloat.GerstnerWave(0.2, 13.0, 110.0, 1.0, 0.6 if choppy else 0.0)])
  rng = np.random.default_rng(6)
  return ocean, np.concatenate([rng.uniform(0, 256, (300, 2)), rng.uniform(-3.0, -0.5, (300, 1))], 1)


@pytest.mark.parametrize("choppy", [False, True], ids=["linear", "choppy"])
@pytest.mark.parametrize("kind", ["fft", "gerstner"])
def test_water_acceleration_is_the_time_derivative_of_velocity(kind, choppy):
  """``acceleration`` is ∂u/∂t at the fixed point, also under choppy waves, where the surface over it, and so
  the velocity's depth profile there, moves at the height's rate at that point, not at its label's."""
  ocean, xyz = _moving_water(kind, choppy=choppy)
  assert _acceleration_error(ocean, xyz) < RATE_RTOL


def _acceleration_error(ocean, xyz, t: float = 4.33, h: float = 1e-3) -> float:
  """|a − Δu/Δt| / |Δu/Δt| over the points ``xyz``: ``acceleration`` against a central difference in time of
  ``velocity``, h s either side of t."""
  fd = (ocean.velocity(xyz, t + h) - ocean.velocity(xyz, t - h)) / (2 * h)
  return float(np.linalg.norm(ocean.acceleration(xyz, t) - fd) / np.linalg.norm(fd))


def _near_surface_acceleration_errors(ocean, size: float, t: float = 4.33) -> list[float]:
  """``_acceleration_error`` at 300 random points of a ``size`` m patch, 0.02–0.3 m and 0.3–1.5 m under the
  surface."""
  rng = np.random.default_rng(6)
  xy = rng.uniform(0, size, (300, 2))
  return [_acceleration_error(ocean, np.c_[xy, ocean.height(xy, t) - rng.uniform(*under, 300)], t)
          for under in ((0.02, 0.3), (0.3, 1.5))]


def test_water_acceleration_near_the_choppy_fft_surface_is_the_time_derivative_of_velocity():
  """Under the default sea's surface level the short waves' velocity is the surface label's
  (``VELOCITY_SPLIT_PHASE``), and the label moves over the fixed point, so ∂u/∂t there adds their velocity's
  gradient times the label's rate (seen: 1e-3 and 5e-4 of it, 0.02–0.3 m and 0.3–1.5 m under the surface;
  without that term 0.12 and 0.06)."""
  ocean = mjfloat.Ocean.fft(wind_speed=10.0, choppiness=1.0, seed=5)
  assert ocean._split is not None
  assert max(_near_surface_acceleration_errors(ocean, 256.0)) < RATE_RTOL


GERSTNER_MEAN_CURRENT_ATOL = 1e-4
"""m/s: the water's mean velocity over a wave period at fixed points under the troughs of a choppy Gerstner
wave, where linear theory's irrotational field has none (seen: 7e-8; the velocity of the surface label
above the point, as before, gave the trochoid's −(Q/2)·k·ω·A²·e^{kz}: −0.022 m/s 5 m down)."""


@pytest.mark.parametrize("depth", [1.2, 2.0, 5.0])
def test_choppy_gerstner_water_has_no_mean_current_at_fixed_points(depth):
  """Steepness Q shapes the surface, not the water's motion: at a fixed point the velocity is linear
  theory's, with its phase at that point, so its mean over a period is zero (the Stokes drift is the
  particles', not the field's: see ``test_a_small_neutral_sphere_drifts_with_the_stokes_drift``)."""
  amplitude, wavelength, steepness = 1.0, 40.0, 0.5
  ocean = mjfloat.Ocean.gerstner([mjfloat.GerstnerWave(amplitude, wavelength, 0.0, 0.0, steepness)])
  period = 2 * math.pi / math.sqrt(ocean_mod.GRAVITY * 2 * math.pi / wavelength)
  xyz = np.array([[3.0, 1.0, -depth], [17.0, -4.0, -depth]])
  mean = np.mean([ocean.velocity(xyz, t) for t in np.linspace(0.0, period, 200, endpoint=False)], axis=0)
  np.testing.assert_allclose(mean, 0.0, atol=GERSTNER_MEAN_CURRENT_ATOL)


def _swell_and_ripple(swell_steepness: float, ripple_direction: float = 25.0):
  """A 1 m, 60 m swell of the given steepness and a 5 cm, 3 m ripple (steepness 0.5 along the swell, else 0):
  the swell's displacement shifts the ripple's phase by k·σ = 1.3 rad at steepness 0.9, so the ripple's
  velocity rides the surface label (``ocean.gerstner_at_label``)."""
  ripple = 0.5 if ripple_direction == 0.0 else 0.0
  return mjfloat.Ocean.gerstner([mjfloat.GerstnerWave(1.0, 60.0, 0.0, 0.0, swell_steepness),
                                 mjfloat.GerstnerWave(0.05, 3.0, ripple_direction, 1.0, ripple)])


@pytest.mark.parametrize("depth", [1.2, 1.5])
def test_a_ripple_on_a_choppy_gerstner_swell_has_no_mean_current_at_fixed_points(depth):
  """A ripple's velocity taken at the surface label has the mean −(Q/2)·k·ω·A²·e^{kz} at fixed points, which
  the query takes out: the mean over the swell's wavelength (both waves along x, so it is exact) is zero
  (seen: 3e-7; 4.8e-4 m/s 1.2 m down without the correction)."""
  ocean = _swell_and_ripple(0.9, ripple_direction=0.0)
  assert list(ocean._wave_at_label) == [0, 1]
  x = np.arange(0.0, 60.0, 0.01)
  xyz = np.c_[x, np.full_like(x, 3.0), np.full_like(x, -depth)]
  mean = np.mean([ocean.velocity(xyz, t).mean(0) for t in (0.0, 1.3, 4.1)], axis=0)
  np.testing.assert_allclose(mean, 0.0, atol=GERSTNER_MEAN_CURRENT_ATOL)


def test_water_under_a_ripple_on_a_choppy_gerstner_swell_moves_with_its_surface():
  """The trochoid carries the ripple sideways on the swell's displacement; with the ripple's velocity at the
  label the water keeps to that surface at least as well as under the same waves without steepness (seen:
  0.244 against 0.318; the ripple's velocity at the point, as before, 0.334). The rest is linear
  extrapolation's, each component's profile over the mean level (``velocity_profile``)."""
  choppy = _kinematic_residual(_swell_and_ripple(0.9), 120.0)
  assert choppy <= _kinematic_residual(_swell_and_ripple(0.0), 120.0)


def test_water_acceleration_under_a_ripple_riding_its_label_is_the_time_derivative_of_velocity():
  """The ripple's phase at the moving label turns at ω − k·d̂·ẋ0 at a fixed point (seen: 1.3e-3 and 9e-4 of
  ∂u/∂t, 0.02–0.3 m and 0.3–1.5 m under the surface; 0.23 at ω)."""
  assert max(_near_surface_acceleration_errors(_swell_and_ripple(0.9), 120.0)) < RATE_RTOL


FFT_MEAN_CURRENT_ATOL = 1e-3
"""m/s: the FFT sea's mean velocity over its patch at a fixed depth under its troughs, where linear theory's
irrotational field has none (seen: 2e-5 to 5e-4 m/s 2–5 m under a 10 m/s sea; before the stretched velocity's
mean was taken out, −0.016 m/s 2 m down without choppiness, 0.4 of the Stokes drift there, and −0.048 with
it, where the velocity's phase was the surface label's)."""


@pytest.mark.parametrize("depth", [2.0, 5.0])
@pytest.mark.parametrize("choppiness", [0.0, 1.0])
def test_the_fft_sea_has_no_mean_current_at_fixed_points_under_its_troughs(choppiness, depth):
  """The patch's mean at a fixed depth takes each component's phase over a whole period, so only a
  second-order mean survives (``stretch_drift_correction``)."""
  grid = np.stack(np.meshgrid(np.arange(0.0, 256.0, 2.0), np.arange(0.0, 256.0, 2.0)), -1).reshape(-1, 2)
  xyz = np.c_[grid, np.full(len(grid), -depth)]
  ocean = mjfloat.Ocean.fft(wind_speed=10.0, choppiness=choppiness, seed=0)
  mean = np.mean([ocean.velocity(xyz, t).mean(0) for t in (3.0, 17.0, 40.0)], axis=0)
  np.testing.assert_allclose(mean, 0.0, atol=FFT_MEAN_CURRENT_ATOL)


FFT_STOKES_DRIFT_RTOL = 0.15
"""Mean drift of water particles 2 and 4 m under the default FFT sea, carried by ``ocean.velocity`` for 40 s,
against its Stokes drift Σ k̂·ω·k·a²·e^{2kz} (seen: +3% to +9% over three sets of starts; before the velocity
took its phase at the point, −0.07 and −0.31 of it: the particles drifted against the waves)."""


@pytest.mark.parametrize("depth, under_surface", [(0.3, True), (2.0, False), (4.0, False)],
                         ids=["0.3m-under-the-surface", "2m", "4m"])
def test_water_particles_under_the_choppy_fft_sea_drift_with_its_stokes_drift(depth, under_surface):
  """Particles carried by the irrotational field ride its orbits and drift at the Stokes drift (Stokes 1847;
  e.g. Dean & Dalrymple 1991, §12.3), summed over the patch's own components (variance 2|h0|² each). Near
  the surface (particles started 0.3 m under it) the short waves' velocity is taken at the surface label
  (``VELOCITY_SPLIT_PHASE``), with its mean at fixed points taken out (``split_drift_correction``): +1.6%
  (−7.1% without that correction, +6.5% with every wave's velocity at the point)."""
  ocean = mjfloat.Ocean.fft(wind_speed=10.0, choppiness=1.0, seed=0)
  h0, omega, direction = ocean._h0
  variance = 2.0 * (h0.astype(np.float64) ** 2).sum(-1)
  k = omega**2 / ocean_mod.GRAVITY
  stokes = np.einsum("ij,ijc->c", 2.0 * variance * omega * k * np.exp(-2.0 * k * depth), direction)
  start = np.c_[np.random.default_rng(0).uniform(0.0, 256.0, (200, 2)), np.full(200, -depth)]
  if under_surface:
    start[:, 2] += ocean.height(start[:, :2], 0.0)
  p, t, dt, duration = start.copy(), 0.0, 0.05, 40.0
  for _ in range(round(duration / dt)):  # the midpoint rule
    middle = p + 0.5 * dt * ocean.velocity(p, t)
    p = p + dt * ocean.velocity(middle, t + 0.5 * dt)
    t += dt
  drift = (p - start).mean(axis=0) / duration
  assert drift[0] == pytest.approx(stokes[0], rel=FFT_STOKES_DRIFT_RTOL)
  assert abs(drift[1]) < FFT_STOKES_DRIFT_RTOL * stokes[0]  # across the wind, as the sea's spreading is even


def _kinematic_residual(ocean, size: float, t: float = 30.0) -> float:
  """rms of w − (∂η/∂t + u·∇η) just under the surface (1 mm) over rms w, at 4000 random points of the patch:
  zero for water that moves with its surface (the kinematic condition). Differences of ``height`` 2 cm and
  10 ms apart."""
  xy = np.random.default_rng(1).uniform(0.0, size, (4000, 2))
  h, dt = 0.02, 0.01
  eta = ocean.height(xy, t)
  slope = [(ocean.height(xy + step, t) - ocean.height(xy - step, t)) / (2 * h) for step in ([h, 0.0], [0.0, h])]
  rate = (ocean.height(xy, t + dt) - ocean.height(xy, t - dt)) / (2 * dt)
  u = ocean.velocity(np.c_[xy, eta - 1e-3], t)
  residual = u[:, 2] - (rate + u[:, 0] * slope[0] + u[:, 1] * slope[1])
  return float(np.sqrt(np.mean(residual**2) / np.mean(u[:, 2] ** 2)))


@pytest.mark.parametrize("wind, choppiness, size", [(10.0, 1.0, 256.0), (20.0, 1.5, 512.0)])
def test_water_under_the_choppy_fft_sea_moves_with_its_surface(wind, choppiness, size):
  """The choppy surface carries its short waves sideways on the long waves' displacement; taking their
  velocity at the surface label (``VELOCITY_SPLIT_PHASE``) keeps the water on that surface at least as well
  as linear theory's field keeps it on the sea without choppiness, whose residual is that of evaluating the
  linear field at the moving surface. Seen: 0.087 and 0.105 against 0.133 and 0.137 without choppiness; with
  every wave's velocity at the point, as before, 0.18 and 0.32."""
  choppy = _kinematic_residual(mjfloat.Ocean.fft(wind_speed=wind, choppiness=choppiness, size=size), size)
  linear = _kinematic_residual(mjfloat.Ocean.fft(wind_speed=wind, choppiness=0.0, size=size), size)
  assert choppy <= linear


def test_heights_are_continuous_across_refreshes():
  ocean = mjfloat.Ocean.fft(wind_speed=12.0, resolution=64, size=256.0, ocean_dt=0.25)
  xy = np.random.default_rng(2).uniform(0, 256, (500, 2))
  eps = 1e-3
  for boundary in (2.0, 2.25, 7.5):
    jump = np.abs(ocean.height(xy, boundary + eps) - ocean.height(xy, boundary - eps)).max()
    assert jump < CONTINUITY_GAIN * ocean.hs / ocean.peak_period * 2 * eps


def test_clocks_at_interleaved_times_reuse_cached_snapshots(computed_snapshots):
  ocean = mjfloat.Ocean.fft(wind_speed=12.0, resolution=64, size=256.0, ocean_dt=0.25)
  fresh = mjfloat.Ocean.fft(wind_speed=12.0, resolution=64, size=256.0, ocean_dt=0.25)
  xy = np.random.default_rng(2).uniform(0, 256, (300, 2))
  clocks = {"a": 0.1, "b": 3.6, "c": 11.3, "d": 0.2}  # three snapshot pairs: (0, 1) twice, (14, 15), (45, 46)
  expected = {t: fresh.height(xy, t) for t in clocks.values()}
  computed_snapshots[0] = 0
  for _ in range(5):
    for clock, t in clocks.items():
      ocean.refresh(t, clock=clock)
      np.testing.assert_array_equal(ocean.height(xy, t), expected[t])
  assert computed_snapshots[0] == 6  # each of the six snapshots once


def test_one_clock_stepping_forward_keeps_two_snapshots():
  """Memory of the cache grows with the number of clocks, not with simulated time."""
  ocean = mjfloat.Ocean.fft(wind_speed=12.0, resolution=64, size=256.0, ocean_dt=0.25)
  for step in range(200):
    ocean.height(np.zeros((1, 2)), 0.05 * step)
  held = ocean._state("cpu").slot_index.numpy()
  assert sorted(held[held != ocean_mod._NO_SNAPSHOT]) == [39, 40]


OVER_CAPACITY_COMPUTED_PER_ROUND = 4
"""Five clocks taken in turn on a cache of four pairs: snapshots computed per round, at most (of 10)."""


def test_more_clocks_than_cached_snapshots_still_give_the_same_water_and_most_hit(monkeypatch, computed_snapshots):
  """Evicting the least recently used slot here would make every query recompute its pair."""
  ocean = mjfloat.Ocean.fft(wind_speed=12.0, resolution=64, size=256.0, ocean_dt=0.25)
  snapshot_nodes = 64 * 64 + sum(n * n for _, n, _ in ocean._grids)  # the surface's and its layers'
  monkeypatch.setattr(ocean_mod, "SNAPSHOT_CACHE_BYTES", 8 * 24 * snapshot_nodes)
  fresh = mjfloat.Ocean.fft(wind_speed=12.0, resolution=64, size=256.0, ocean_dt=0.25)
  xy = np.random.default_rng(2).uniform(0, 256, (300, 2))
  times = (0.1, 3.6, 11.3, 20.3, 7.9)
  expected = {t: fresh.height(xy, t) for t in times}
  assert ocean._state("cpu").grid.shape[0] == 8
  for _ in range(3):  # past the first rounds, which fill the cache
    for clock, t in enumerate(times):
      ocean.refresh(t, clock=clock)
  rounds = 6
  computed_snapshots[0] = 0
  for _ in range(rounds):
    for clock, t in enumerate(times):
      ocean.refresh(t, clock=clock)
      np.testing.assert_array_equal(ocean.height(xy, t), expected[t])
  assert computed_snapshots[0] <= OVER_CAPACITY_COMPUTED_PER_ROUND * rounds


INTERPOLATION_ATOL_HS = 1e-4
"""Between snapshots at the default ocean_dt, height against a snapshot taken at the query time, as a
fraction of Hs (seen: 7e-6 at wind 8 m/s; ocean_dt = 0.2 s gives 1.2e-4)."""
INTERPOLATION_VELOCITY_RTOL = 1e-3
"""The same for the water velocity, as a fraction of its largest value (seen: 1.7e-4; 0.2 s gives 1.4e-3)."""


@pytest.mark.parametrize("wind_speed", [8.0, 18.0])
def test_interpolation_between_snapshots_matches_a_snapshot_at_the_query_time(wind_speed):
  kw = dict(wind_speed=wind_speed, resolution=256, size=256.0, seed=1)
  ocean = mjfloat.Ocean.fft(**kw)
  rng = np.random.default_rng(0)
  xyz = np.c_[rng.uniform(0, 256, (2000, 2)), np.zeros(2000)]
  dt = ocean.option.ocean_dt
  for t in (10.0 + 0.5 * dt, 37.0 + 0.3 * dt):
    exact = mjfloat.Ocean.fft(**kw, ocean_dt=t / round(t / 0.05)).query(xyz, t)  # t is one of its snapshots
    got = ocean.query(xyz, t)
    assert np.abs(got[:, 0] - exact[:, 0]).max() < INTERPOLATION_ATOL_HS * ocean.hs
    assert np.abs(got[:, 1:] - exact[:, 1:]).max() < INTERPOLATION_VELOCITY_RTOL * np.abs(exact[:, 1:]).max()


def test_same_seed_same_field_other_seed_differs():
  xy = np.random.default_rng(3).uniform(-500, 500, (300, 2))
  a = mjfloat.Ocean.fft(wind_speed=10.0, resolution=64, seed=7).height(xy, 3.3)
  b = mjfloat.Ocean.fft(wind_speed=10.0, resolution=64, seed=7).height(xy, 3.3)
  c = mjfloat.Ocean.fft(wind_speed=10.0, resolution=64, seed=8).height(xy, 3.3)
  np.testing.assert_array_equal(a, b)
  assert np.abs(a - c).max() > 0.1


def test_field_is_periodic_over_the_patch():
  ocean = mjfloat.Ocean.fft(wind_speed=10.0, resolution=64, size=128.0, choppiness=0.0)
  xy = np.random.default_rng(4).uniform(0, 128, (100, 2))
  np.testing.assert_allclose(ocean.height(xy, 1.0), ocean.height(xy + [128.0 * 3, -128.0 * 7], 1.0), atol=1e-4)


def test_calm_water_is_flat_and_still():
  ocean = mjfloat.Ocean.calm(level=0.7)
  pts = np.random.default_rng(5).uniform(-1e4, 1e4, (100, 3))
  assert np.all(ocean.height(pts[:, :2], 12.0) == np.float32(0.7))
  assert np.all(ocean.velocity(pts, 12.0) == 0.0)


def test_hs_parameter_sets_the_wind():
  ocean = mjfloat.Ocean.fft(hs=2.5, resolution=64, size=512.0)
  assert ocean.hs_spectrum == pytest.approx(2.5, rel=1e-6)
  assert ocean.wind_speed == pytest.approx(math.sqrt(2.5 * 9.81 / 0.2092), rel=1e-3)


@pytest.mark.parametrize(
  "kwargs,match",
  [
    ({"resolution": 100}, r"resolution must be a power of two in \[64, 1024\], got 100"),
    ({"resolution": 2048}, r"resolution must be a power of two in \[64, 1024\], got 2048"),
    ({"resolution": 32}, r"resolution must be a power of two in \[64, 1024\], got 32"),
    ({"size": -5.0}, r"size must be in \[1.0, 100000.0\] m, got -5.0"),
    ({"size": 1e20}, r"size must be in \[1.0, 100000.0\] m, got 1e\+20"),
    ({"spectrum": np.array(["jonswap"])}, r"spectrum must be one of .*got array"),
    ({"depth_layers": 0.0}, r"depth_layers must be True or False \(or 1 or 0\), got 0.0"),
    ({"wind_speed": 0.0}, r"wind_speed must be in \[0\.1, 40\.0\] m/s"),
    ({"wind_speed": -3.0}, r"wind_speed must be in \[0\.1, 40\.0\] m/s"),
    ({"spectrum": "phillips"}, r"spectrum must be one of \('pierson_moskowitz', 'jonswap'\), got 'phillips'"),
    ({"choppiness": 5.0}, r"choppiness must be in \[0.0, 2.0\], got 5.0"),
    ({"wind_speed": 5.0, "hs": 1.0}, r"either wind_speed or hs"),
    ({"wind_speed": True}, r"wind_speed must be a number, got True"),
    ({"wind_speed": "10"}, r"wind_speed must be a number, got '10'"),
    ({"size": None}, r"size must be a number, got None"),
    ({"resolution": "256"}, r"resolution must be a power of two in \[64, 1024\], got '256'"),
    ({"seed": 1.5}, r"seed must be a non-negative int, got 1\.5"),
    ({"hs": 2.0, "spectrum": "jonswap", "gamma": float("nan")}, r"gamma must be a finite number, got nan"),
    ({"hs": 2.0, "spectrum": "jonswap", "gamma": -1.0}, r"gamma must be in \[1\.0, 10\.0\], got -1\.0"),
    ({"hs": 2.0, "spectrum": "jonswap", "gamma": "3.3"}, r"gamma must be a number, got '3\.3'"),  # hs went through it
    ({"gamma": 7.0}, r"gamma \(JONSWAP's peak enhancement\) applies to spectrum='jonswap' only, got gamma=7\.0 "
                    r"with spectrum='pierson_moskowitz'"),  # it was ignored
  ],
)
def test_bad_fft_parameters_raise(kwargs, match):
  with pytest.raises(ValueError, match=match):
    mjfloat.Ocean.fft(**kwargs)


def test_numpy_integers_are_taken_for_the_resolution_and_seed():
  ocean = mjfloat.Ocean.fft(resolution=np.int64(64), seed=np.int32(3), size=128.0)
  assert type(ocean.option.resolution) is int and type(ocean.option.seed) is int
  same = mjfloat.Ocean.fft(resolution=64, seed=3, size=128.0)
  xy = np.random.default_rng(0).uniform(0, 128, (50, 2))
  np.testing.assert_array_equal(ocean.height(xy, 1.0), same.height(xy, 1.0))


def test_a_patch_shorter_than_the_peak_wavelength_warns():
  """Hs 8 m on 256 m: 94% of the variance is there, in 256 m waves of 12.8 s, and none at the 14.1 s peak."""
  with pytest.warns(UserWarning, match=r"256.0 m patch is shorter than the peak wavelength 312 m.*no wave at the "
                                       r"peak period 14.1 s.*use size >= 624 m"):
    mjfloat.Ocean.fft(hs=8.0, resolution=64)


def test_nan_time_raises():
  ocean = mjfloat.Ocean.fft(wind_speed=10.0, resolution=64)
  with pytest.raises(ValueError, match=r"t must be a finite time in seconds, got nan"):
    ocean.height(np.zeros((1, 2)), float("nan"))
  for t in ("1.0", True):  # both were taken as 1 s
    with pytest.raises(ValueError, match=r"t must be a time in seconds \(a number\), got"):
      ocean.height(np.zeros((1, 2)), t)


@pytest.mark.parametrize("query", ["query", "velocity", "acceleration"])
def test_point_queries_name_xyz_when_given_horizontal_points(query):
  ocean = mjfloat.Ocean.fft(wind_speed=10.0, resolution=64)
  with pytest.raises(ValueError, match=r"xyz must have shape \(n, 3\) \(points in m\), got \(2, 2\)"):
    getattr(ocean, query)(np.zeros((2, 2)), 1.0)


def test_gerstner_bad_input_raises():
  with pytest.raises(ValueError, match=r"GerstnerWave.wavelength must be in \[0.001, 1000000.0\], got -1.0"):
    mjfloat.GerstnerWave(amplitude=0.5, wavelength=-1.0)
  with pytest.raises(ValueError, match=r"GerstnerWave.wavelength must be in .*, got 1e\+300"):  # k underflowed
    mjfloat.GerstnerWave(amplitude=1.0, wavelength=1e300)
  with pytest.raises(ValueError, match=r"fold over"):
    mjfloat.Ocean.gerstner([mjfloat.GerstnerWave(2.0, 20.0, steepness=1.0)] * 2)
  with pytest.raises(ValueError, match=r"Ocean.gerstner takes a list of GerstnerWave, got one: pass \[wave\]"):
    mjfloat.Ocean.gerstner(mjfloat.GerstnerWave(0.5, 40.0))


def test_gerstner_phase_is_taken_modulo_a_turn_before_the_float32_table():
  """A phase of 1 + 2π·1e9 rad is the phase 1: cast to float32 as given it had moved the crest (−0.32 m for
  +0.49 m), and 1e39 rad had given NaN water."""
  xy = np.array([[3.0, -2.0]])
  height = lambda phase: mjfloat.Ocean.gerstner([mjfloat.GerstnerWave(0.5, 40.0, phase=phase)]).height(xy, 1.5)  # noqa: E731
  np.testing.assert_allclose(height(1.0 + 2.0 * np.pi * 1e9), height(1.0), atol=1e-5)
  assert np.isfinite(height(1e39)).all()


FAR_QUERY_ATOL = 1e-5
"""Height 1000 km out against the same point of the periodic patch near the origin, m (float32 had 4 cm)."""


def test_fft_queries_far_from_the_origin_keep_their_precision():
  ocean = mjfloat.Ocean.fft(wind_speed=10.0, resolution=64, size=256.0)
  near = np.array([[3.7, -12.3], [100.1, 55.5]])
  far = near + 256.0 * np.array([[3906.0, -3906.0]])  # 1000 km away, whole patches
  np.testing.assert_allclose(ocean.height(far, 2.0), ocean.height(near, 2.0), atol=FAR_QUERY_ATOL)


def test_nan_position_gives_nan_not_a_crash():
  ocean = mjfloat.Ocean.fft(wind_speed=10.0, resolution=64)
  out = ocean.height(np.array([[np.nan, 0.0], [1e12, -1e12]]), 1.0)
  assert np.isnan(out[0]) and np.isfinite(out[1])


BLEND_ATOL = 1e-5
"""Queries through the pre-blended grid (device-driven path) against the two-snapshot path, m."""


@pytest.mark.parametrize("label_grid", [False, True])
@pytest.mark.parametrize("wind_speed", [11.0, 16.0])
def test_pre_blended_grid_gives_the_same_water(wind_speed, label_grid):
  ocean = mjfloat.Ocean.fft(wind_speed=wind_speed, resolution=64, size=128.0, seed=9)
  xyz = np.random.default_rng(7).uniform(-50, 50, (2000, 3))
  t = 7.37
  ocean.refresh(t)
  two_slot = ocean.query(xyz, t)
  clock = wp.array([t], dtype=wp.float64)
  ocean.refresh_from_clock(clock, label_grid=label_grid)
  st = ocean._state("cpu")
  assert st.now_time.numpy()[0] == t
  assert (st.now_label_time.numpy()[0] == t) == label_grid
  out = wp.empty(len(xyz), dtype=wp.vec4)
  wp.launch(ocean_mod._query_kernel, dim=len(xyz), inputs=[ocean.data("cpu"), wp.array(xyz.astype(np.float32), dtype=wp.vec3),
                                                            t], outputs=[out])
  np.testing.assert_allclose(out.numpy(), two_slot, atol=BLEND_ATOL)


NOT_FLAT_STD_HS = 0.05
"""The surface-grid test's sea must vary: std(η) over its grid above this fraction of Hs (Hs/4 expected)."""


def test_surface_grid_is_the_height_on_a_grid_rows_y():
  ocean = mjfloat.Ocean.fft(wind_speed=8.0, resolution=64, size=64.0, seed=3)
  grid = ocean.surface_grid(12.5, extent=20.0, n=9, center=(3.0, -4.0))
  x = np.linspace(-10.0, 10.0, 9) + 3.0
  y = np.linspace(-10.0, 10.0, 9) - 4.0
  row = ocean.height(np.stack([x, np.full(9, y[2])], axis=1), 12.5)  # row iy = 2, every ix
  np.testing.assert_array_equal(grid[2], row)
  assert grid.shape == (9, 9) and grid.std() > NOT_FLAT_STD_HS * ocean.hs


def test_a_patch_that_misses_the_spectrum_warns_with_the_fix():
  with pytest.warns(UserWarning, match=r"peak wavelength 0\.208 m\); its cells of 1 m miss the short waves: raise "
                                       r"resolution above 256"):
    mjfloat.Ocean.fft(wind_speed=0.5)
  with pytest.warns(UserWarning, match=r"peak wavelength 213 m\); use size >= 426 m"):
    mjfloat.Ocean.fft(wind_speed=16.0, resolution=64, size=128.0)
