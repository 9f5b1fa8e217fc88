"""Wave-radiation damping: the waterplane it is built on and the water plane's turning it is relative to, the
Haskind relation against the Froude–Krylov force of a box integrated over its surface, free heave and roll
decays against the damping of a cylinder (analytic) and of a box (that integral), and a barge in waves that
would drive its resonance."""

import math

import mujoco
import numpy as np
import pytest
import warp as wp
from scipy.special import j1

import mjfloat
from mjfloat import cpu, forces

RHO = 1025.0
G = 9.81

WATERPLANE_RTOL = 1e-5
"""Waterplane area and principal second moments of a box against L·B, B·L³/12 and L·B³/12 (float32 sums)."""
WATER_SPIN_RTOL = 0.01
"""The water plane's turning rate against the change of its slopes between two states (both central
differences in time, 10 ms in the kernel, 2 ms here)."""
HASKIND_BOX_RTOL = 1e-3
"""The closed-form damping of a box against the Haskind integral of its Froude–Krylov force summed over a
400² panel grid of each face and 720 wave directions, kL up to 30 (measured 1.5e-4)."""
HEAVE_DAMPING_RTOL = 0.05
"""Damping ratio of a free heave decay against the analytic one of the cylinder (the code takes the disk as the
box of its second moments, and the entry term adds ζ ≈ 0.006; measured −0.07%)."""
ROLL_DAMPING_RTOL = 0.05
"""Damping ratio of a box barge's free roll decay against the Haskind integral of its Froude–Krylov moment
(measured 0.2%)."""
DAMPED_PERIOD_RTOL = 0.01
"""Damped heave period against the undamped one over √(1 − ζ²) (measured −0.08%)."""
RESONANT_HEAVE_FRACTION = 0.2
"""Heave amplitude, over the wave amplitude, of a free barge in head waves as long as itself, where the wave's
heave force on it vanishes: 0.50 without radiation damping (pitch–heave resonance), 0.054 with."""


def _box_xml(length, beam, height, density, z, timestep=0.002, yaw_deg=0.0):
  return f"""<mujoco><option timestep="{timestep}" density="0" viscosity="0"/><worldbody>
  <body pos="0.3 -0.2 {z}" euler="0 0 {yaw_deg}"><freejoint/>
  <geom type="box" size="{length / 2} {beam / 2} {height / 2}" density="{density}"/></body></worldbody></mujoco>"""


def test_waterplane_of_a_yawed_box_is_its_exact_section():
  """The waterline segments close the waterplane: its area, centroid (under the COM) and principal second
  moments are the rectangle's, at any yaw."""
  length, beam = 4.0, 2.0
  model = mjfloat.compile_model(_box_xml(length, beam, 1.0, 500.0, 0.1, yaw_deg=30.0))
  with mjfloat.Hydro(model, ocean=mjfloat.Ocean.calm()).attach():
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    wet = cpu.attached_hook(model).ws.wet.numpy()[0, 0]
  lid = wet[forces.LID_BASE:forces.LID_BASE + 6].astype(np.float64)
  area = lid[0]
  centroid = lid[1:3] / area
  second = np.array([[lid[3], lid[4]], [lid[4], lid[5]]]) - area * np.outer(centroid, centroid)
  assert area == pytest.approx(length * beam, rel=WATERPLANE_RTOL)
  np.testing.assert_allclose(centroid, 0.0, atol=WATERPLANE_RTOL * length)
  np.testing.assert_allclose(np.linalg.eigvalsh(second), [length * beam**3 / 12, beam * length**3 / 12],
                             rtol=WATERPLANE_RTOL)


def _spin_and_slopes_rate(model, data, t, step):
  """The water plane's turning rate the hook computed at time t, and (∂s_y/∂t, −∂s_x/∂t) of its slopes s from
  the planes of states ``step`` s either side (mj_forward at each time)."""
  ws = cpu.attached_hook(model).ws
  slopes = []
  for time in (t - step, t + step):
    data.time = time
    mujoco.mj_forward(model, data)
    slopes.append(ws.plane.numpy()[0, 0, 1:].astype(np.float64))
  data.time = t
  mujoco.mj_forward(model, data)
  rate = (slopes[1] - slopes[0]) / (2 * step)
  return ws.water_spin.numpy()[0, 0, :2].copy(), np.array([rate[1], -rate[0]])


@pytest.mark.parametrize("depth", [0.0, 3.0])
def test_the_water_plane_turns_as_fast_as_its_slopes_change(depth):
  """The rate the rotational radiation damping takes as the water's (a body riding the plane makes no
  waves): (∂s_y/∂t, −∂s_x/∂t) of the plane's slopes s, against their change between states a millisecond
  apart, for a body at the surface (its COM in and out of the water) and one 3 m down, in an oblique 30 m
  wave."""
  amplitude, wavelength = 0.4, 30.0
  model = mjfloat.compile_model(_box_xml(1.0, 0.6, 0.4, 500.0, -depth))
  ocean = mjfloat.Ocean.gerstner([mjfloat.GerstnerWave(amplitude, wavelength, direction=30.0, steepness=0.0)])
  k = 2 * math.pi / wavelength
  omega = math.sqrt(G * k)
  scale = amplitude * omega * k  # the turning rate's amplitude at the surface, rad/s
  step = 1e-3
  with mjfloat.Hydro(model, ocean=ocean).attach():
    data = mujoco.MjData(model)
    for t in (0.3, 1.1, 2.0):
      spin, rate = _spin_and_slopes_rate(model, data, t, step)
      np.testing.assert_allclose(spin, rate, rtol=WATER_SPIN_RTOL, atol=WATER_SPIN_RTOL * scale)


FFT_WATER_SPIN_RTOL = 0.05
"""The same on the FFT sea, whose snapshots' cubic interpolant bends over the 10 ms of the rate's difference
(against 0.2 ms for the check; measured 4% at one of three instants with 50 ms snapshots)."""


@pytest.mark.parametrize("ocean_dt", [1e-3, 0.05])
def test_the_water_plane_turns_on_an_fft_sea_refreshed_faster_than_its_difference_step(ocean_dt):
  """On the FFT sea the turning rate's difference in time stays within the snapshot pair of the query: with
  snapshots 1 ms apart, a ±10 ms step read NaN water, and every body took no force (flagged) and sank."""
  ocean = mjfloat.Ocean.fft(wind_speed=10.0, resolution=128, ocean_dt=ocean_dt)
  model = mjfloat.compile_model(_box_xml(1.0, 1.0, 0.5, 500.0, ocean.height(np.array([[0.3, -0.2]]), 0.0)[0],
                                         timestep=0.005))
  step = 2e-4
  with mjfloat.Hydro(model, ocean=ocean).attach() as hydro:
    data = mujoco.MjData(model)
    for _ in range(200):
      mujoco.mj_step(model, data)
      assert hydro.flags(data) == 0
    spins, rates = [], []
    for t in (0.3004, 1.1017, 2.0):
      spin, rate = _spin_and_slopes_rate(model, data, t, step)
      assert hydro.flags(data) == 0
      assert abs(hydro.wrench(data)[1, 2]) > 0.0
      spins.append(spin)
      rates.append(rate)
  rates = np.array(rates)
  np.testing.assert_allclose(spins, rates, rtol=FFT_WATER_SPIN_RTOL, atol=FFT_WATER_SPIN_RTOL * np.abs(rates).max())


def _froude_krylov_haskind(length, beam, draft, com_height, k, mode, panels=400, directions=720):
  """Haskind damping B = k²/(4πρgω)·∫|X(θ)|²dθ with X the Froude–Krylov force (heave) or moment about the COM
  (pitch about y, roll about x) of a unit wave, ρ·g·e^(kz)·e^(ik·x), summed over midpoint panels of the box's
  wet bottom and four sides (a face's sum over its grid factors into the phases along x and along y)."""
  theta = np.linspace(0.0, 2 * np.pi, directions, endpoint=False)
  mid = lambda n, lo, hi: lo + (np.arange(n) + 0.5) * (hi - lo) / n  # noqa: E731
  xs, ys, zs = mid(panels, -length / 2, length / 2), mid(panels, -beam / 2, beam / 2), mid(panels, -draft, 0.0)
  dx, dy, dz = length / panels, beam / panels, draft / panels
  phase_x = lambda x: np.exp(1j * k * np.outer(np.cos(theta), np.atleast_1d(x)))  # noqa: E731
  phase_y = lambda y: np.exp(1j * k * np.outer(np.sin(theta), np.atleast_1d(y)))  # noqa: E731

  def weight(x, y, z, normal):
    """e^(kz)·n_j on a face's grid (x, y, z broadcast), for the mode's generalized normal about the COM."""
    n = np.asarray(normal)
    rx, ry, rz = x, y, z - com_height
    generalized = {"heave": n[2] + 0 * rx,
                   "pitch": rz * n[0] - rx * n[2],   # (r × n)_y
                   "roll": ry * n[2] - rz * n[1]}[mode]  # (r × n)_x
    return np.broadcast_to(np.exp(k * z) * generalized, np.broadcast(x, y, z).shape)

  bottom = weight(xs[:, None], ys[None, :], -draft, (0, 0, -1)) * dx * dy
  force = np.einsum("dx,xy,dy->d", phase_x(xs), bottom, phase_y(ys), optimize=True)
  for side in (1.0, -1.0):
    wall_y = (weight(xs[:, None], side * beam / 2, zs[None, :], (0, side, 0)) * dx * dz).sum(axis=1)
    force = force + (phase_x(xs) @ wall_y) * phase_y(side * beam / 2)[:, 0]
    wall_x = (weight(side * length / 2, ys[:, None], zs[None, :], (side, 0, 0)) * dy * dz).sum(axis=1)
    force = force + phase_x(side * length / 2)[:, 0] * (phase_y(ys) @ wall_x)
  force = -RHO * G * force
  omega = math.sqrt(G * k)
  return k**2 / (4 * math.pi * RHO * G * omega) * (np.abs(force) ** 2).mean() * 2 * math.pi


@wp.kernel
def _haskind_kernel(mode: wp.array(dtype=int), stiffness: wp.array(dtype=float), inertia: wp.array(dtype=float),
                    box: wp.array(dtype=wp.vec4), com_height: wp.array(dtype=float), out: wp.array(dtype=float)):
  i = wp.tid()
  b = box[i]  # length, beam, draft, area
  out[i] = forces.haskind_damping(mode[i], stiffness[i], inertia[i], RHO, G, b[3], b[0], b[1], b[2], -0.5 * b[2],
                                  com_height[i])


@pytest.mark.parametrize("length, beam, height", [(4.0, 2.0, 1.0), (20.0, 6.0, 2.0)])
def test_box_damping_is_the_haskind_integral_of_its_froude_krylov_force(length, beam, height):
  """Heave, pitch and roll, from long to short waves (kL = 0.4 to 30), the COM above the waterline for one
  box and below it for the other."""
  draft = height * 500.0 / RHO
  com_height = height / 2 - draft
  cases = [(mode, k) for mode in range(3) for k in (0.1, 0.3, 0.8, 1.5) if k * length <= 30.0]
  inertia = [1.0 / (G * k) for _, k in cases]  # ω² = C/I = g·k with C = 1
  out = wp.zeros(len(cases), dtype=float, device="cpu")
  wp.launch(_haskind_kernel, dim=len(cases), device="cpu",
            inputs=[wp.array([m for m, _ in cases], dtype=int, device="cpu"),
                    wp.array(np.ones(len(cases)), dtype=float, device="cpu"),
                    wp.array(inertia, dtype=float, device="cpu"),
                    wp.array([(length, beam, draft, length * beam)] * len(cases), dtype=wp.vec4, device="cpu"),
                    wp.array([com_height] * len(cases), dtype=float, device="cpu")],
            outputs=[out])
  expected = [_froude_krylov_haskind(length, beam, draft, com_height, k, ("heave", "pitch", "roll")[m]) for m, k in cases]
  np.testing.assert_allclose(out.numpy(), expected, rtol=HASKIND_BOX_RTOL)


def test_a_waterplane_with_no_width_gets_finite_damping():
  """A thin plate's waterplane has no second moment across it (beam 0 in float32): the roll and pitch terms
  stay finite (a NaN there would zero the body's whole wrench)."""
  out = wp.zeros(3, dtype=float, device="cpu")
  wp.launch(_haskind_kernel, dim=3, device="cpu",
            inputs=[wp.array([0, 1, 2], dtype=int, device="cpu"), wp.array([1e4, 1e4, 1e4], dtype=float, device="cpu"),
                    wp.array([1e3, 1e3, 1e3], dtype=float, device="cpu"),
                    wp.array([(2.0, 0.0, 0.5, 0.01)] * 3, dtype=wp.vec4, device="cpu"),
                    wp.array([0.2] * 3, dtype=float, device="cpu")],
            outputs=[out])
  assert np.all(np.isfinite(out.numpy())) and np.all(out.numpy() >= 0.0)


def _heave_decay(radiation_damping, radius=1.0, half_height=0.4, density=500.0, lift=0.02, seconds=6.0):
  """Peaks of the heave of a free vertical cylinder released ``lift`` above its equilibrium in calm water,
  without drag (m), and the time step."""
  draft = 2 * half_height * density / RHO
  xml = f"""<mujoco><option timestep="0.002" density="0" viscosity="0"/><worldbody>
  <body pos="0 0 {half_height - draft + lift}"><freejoint/>
  <geom type="cylinder" size="{radius} {half_height}" density="{density}"/></body></worldbody></mujoco>"""
  model = mjfloat.compile_model(xml)
  with mjfloat.Hydro(model, ocean=mjfloat.Ocean.calm(), points=500, seed=0, drag=(0, 0, 0),
                     radiation_damping=radiation_damping).attach():
    data = mujoco.MjData(model)
    heave = np.empty(int(seconds / model.opt.timestep))
    for i in range(len(heave)):
      mujoco.mj_step(model, data)
      heave[i] = data.qpos[2] - (half_height - draft)
  peaks = [i for i in range(1, len(heave) - 1) if heave[i - 1] < heave[i] >= heave[i + 1] and heave[i] > 0]
  return heave[peaks], np.diff(peaks) * model.opt.timestep, draft


def heave_decay_against_haskind(radius=1.0):
  """(ζ from the log decrement, the analytic ζ, damped period s, undamped period over √(1 − ζ²) s) of the
  cylinder's free heave decay. The analytic damping at the natural frequency ω_n (timed without radiation
  damping) is the Haskind relation with the cylinder's Froude–Krylov heave force
  ρ·g·πa²·e^(−kd)·2J₁(ka)/(ka) (its sides take no vertical pressure): ζ = B·ω_n/(2·ρ·g·πa²)."""
  peaks, periods, draft = _heave_decay(True, radius=radius)
  decrement = math.log(peaks[0] / peaks[1])
  zeta = decrement / math.sqrt(4 * math.pi**2 + decrement**2)
  _, undamped_periods, _ = _heave_decay(False, radius=radius)
  omega_n = 2 * math.pi / undamped_periods[0]
  k = omega_n**2 / G
  area = math.pi * radius**2
  force = RHO * G * area * math.exp(-k * draft) * 2 * j1(k * radius) / (k * radius)
  damping = k**2 / (4 * math.pi * RHO * G * omega_n) * 2 * math.pi * force**2
  return zeta, damping * omega_n / (2 * RHO * G * area), periods[0], undamped_periods[0] / math.sqrt(1 - zeta**2)


def test_free_heave_decay_of_a_cylinder_has_its_haskind_damping():
  """A 2 m wide, 0.39 m draft cylinder, ka ≈ 1.1 at its natural frequency."""
  zeta, expected, period, expected_period = heave_decay_against_haskind()
  assert zeta == pytest.approx(expected, rel=HEAVE_DAMPING_RTOL)
  assert period == pytest.approx(expected_period, rel=DAMPED_PERIOD_RTOL)


def _roll_decay(radiation_damping, length, beam, height, density, roll_deg=2.0, seconds=10.0):
  """Peaks of the roll (rad) of a free box barge released at ``roll_deg`` in calm water, drag off, and the
  periods between them (s)."""
  draft = height * density / RHO
  model = mjfloat.compile_model(_box_xml(length, beam, height, density, height / 2 - draft))
  with mjfloat.Hydro(model, ocean=mjfloat.Ocean.calm(), points=500, seed=0, drag=(0, 0, 0),
                     radiation_damping=radiation_damping).attach():
    data = mujoco.MjData(model)
    half = math.radians(roll_deg) / 2
    data.qpos[3:7] = [math.cos(half), math.sin(half), 0, 0]
    roll = np.empty(int(seconds / model.opt.timestep))
    for i in range(len(roll)):
      mujoco.mj_step(model, data)
      roll[i] = math.atan2(data.xmat[1, 7], data.xmat[1, 8])
  peaks = [i for i in range(1, len(roll) - 1) if roll[i - 1] < roll[i] >= roll[i + 1] and roll[i] > 0]
  return roll[peaks], np.diff(peaks) * model.opt.timestep


def roll_decay_against_haskind(length=4.0, beam=2.0, height=1.0, density=500.0):
  """(ζ from the log decrement, ζ = B₄₄·ω_n/(2·C₄₄)) of a box barge's free roll decay, with B₄₄ the Haskind
  integral of its Froude–Krylov roll moment summed over its faces (``_froude_krylov_haskind``) at the natural
  frequency (timed without radiation damping) and C₄₄ = ρ·g·V·GM, GM = KB + BM − KG."""
  peaks, _ = _roll_decay(True, length, beam, height, density)
  decrement = math.log(peaks[0] / peaks[1])
  zeta = decrement / math.sqrt(4 * math.pi**2 + decrement**2)
  _, undamped_periods = _roll_decay(False, length, beam, height, density)
  omega_n = 2 * math.pi / undamped_periods[0]
  draft = height * density / RHO
  restoring = RHO * G * length * beam * draft * (draft / 2 + beam**2 / (12 * draft) - height / 2)
  damping = _froude_krylov_haskind(length, beam, draft, height / 2 - draft, omega_n**2 / G, "roll")
  return zeta, damping * omega_n / (2 * restoring)


def test_free_roll_decay_of_a_barge_has_its_haskind_damping():
  """The 4 × 2 × 1 m barge of the restoring tests (kB ≈ 1.4 at its roll frequency): the damping of its roll is
  the Haskind integral of the Froude–Krylov moment of the bottom and the sides together (the sides' moment
  takes back most of the bottom's: B₄₄ is about 2.7 times lower than the bottom's alone)."""
  zeta, expected = roll_decay_against_haskind()
  assert zeta == pytest.approx(expected, rel=ROLL_DAMPING_RTOL)


def resonant_barge_heave(radiation_damping=True):
  """Heave amplitude over the wave amplitude of a free 20 × 6 × 2 m barge (500 kg/m³) in 0.5 m head waves
  20 m long, over the last 40 of 60 s."""
  amplitude, wavelength = 0.5, 20.0
  height, density = 2.0, 500.0
  model = mjfloat.compile_model(_box_xml(20.0, 6.0, height, density, height / 2 - height * density / RHO,
                                         timestep=0.005))
  ocean = mjfloat.Ocean.gerstner([mjfloat.GerstnerWave(amplitude, wavelength, steepness=0.0)])
  with mjfloat.Hydro(model, ocean=ocean, points=500, seed=0, radiation_damping=radiation_damping).attach():
    data = mujoco.MjData(model)
    heave = np.empty(int(60.0 / model.opt.timestep))
    for i in range(len(heave)):
      mujoco.mj_step(model, data)
      heave[i] = data.qpos[2]
  tail = heave[len(heave) // 3:]
  return 0.5 * (tail.max() - tail.min()) / amplitude


def test_a_free_barge_in_waves_as_long_as_itself_barely_heaves():
  """The waves' heave force on the barge is zero (``test_a_held_hull_spanning_whole_waves_feels_no_heave_force``),
  yet without radiation damping its pitch drove heave at its natural period."""
  assert resonant_barge_heave() < RESONANT_HEAVE_FRACTION


def test_radiation_damping_switches_off_in_the_mjcf_and_from_python():
  xml = _box_xml(4.0, 2.0, 1.0, 500.0, 0.1).replace(
    "<worldbody>", '<custom><numeric name="mjfloat/radiation_damping" data="0"/></custom><worldbody>')
  model = mjfloat.compile_model(xml)
  assert not mjfloat.Hydro(model).option.radiation_damping
  assert mjfloat.Hydro(model, radiation_damping=True).option.radiation_damping
  assert mjfloat.Hydro(mjfloat.compile_model(_box_xml(4.0, 2.0, 1.0, 500.0, 0.1))).option.radiation_damping
