"""Hydro on the CPU path against analytic hydrostatics: Archimedes, restoring periods, drift, passivity."""

import math
import warnings

import mujoco
import numpy as np
import pytest
from conftest import box_xml

import mjfloat

RHO = 1025.0
G = 9.81

DRAFT_RTOL = 0.005
"""Time-averaged draft against Archimedes (issue: 0.5% at 500 points)."""
NEUTRAL_ACC_G = 0.01
"""Mean acceleration of a neutrally buoyant, fully submerged body, in g."""
DRIFT_M_PER_MIN = 0.05
"""Horizontal still-water drift (the seed paper reports 1–2 m/min)."""
YAW_DEG_PER_MIN = 1.0
"""Yaw still-water drift."""
SETTLED_TILT_DEG = 0.05
"""Largest tilt of a stable, symmetric box once the splash of its drop has died down (10 s on)."""
PERIOD_RTOL = 0.03
"""Heave and roll natural periods against hydrostatic theory."""
WAVE_FOLLOW_RTOL = 0.05
"""Heave amplitude of a small buoy on a long wave against the wave amplitude."""
DT_RTOL = 0.02
"""Draft and roll period across time steps of 1, 2, 5 and 10 ms."""
ENERGY_RISE_TOL = 1e-9
"""Relative rise of mechanical energy allowed per step (round-off only)."""
MUNK_RTOL = 1e-3
"""Angular acceleration of a spheroid gliding at an angle of attack against its Munk moment (float32 sums)."""
ADDED_INERTIA_RTOL = 1e-4
"""Kinetic energy of the added mass in the mass matrix against ½v_cᵀM_t·v_c + ½ωᵀM_r·ω at its centre c."""
CARRIED_ENERGY_RTOL = 1e-4
"""Kinetic energy change (with added mass) of a body or chain coasting deep in still water, drag off, over
10 s of RK4 steps (a mass matrix without the velocity-product terms: 50–77%)."""


def _sphere_draft(radius, density):
  """Draft of a floating sphere: π·d²(3R − d)/3 = (ρ_b/ρ_w)·(4/3)πR³, by bisection."""
  target = density / RHO * 4.0 / 3.0 * math.pi * radius**3
  lo, hi = 0.0, 2 * radius
  for _ in range(80):
    mid = 0.5 * (lo + hi)
    lo, hi = (mid, hi) if math.pi * mid**2 * (3 * radius - mid) / 3 < target else (lo, mid)
  return 0.5 * (lo + hi)


SHAPES = {
  # shape: (size, bottom below the centre (m), analytic draft as a function of density)
  "box": ((0.5, 0.5, 0.2), 0.2, lambda rho: 0.4 * rho / RHO),
  "cylinder": ((0.5, 0.2), 0.2, lambda rho: 0.4 * rho / RHO),
  "sphere": ((0.3,), 0.3, lambda rho: _sphere_draft(0.3, rho)),
}


def _run(model, data, seconds):
  n = int(round(seconds / model.opt.timestep))
  out = np.empty((n, model.nq))
  for i in range(n):
    mujoco.mj_step(model, data)
    out[i] = data.qpos
  return out


@pytest.mark.parametrize("shape", sorted(SHAPES))
@pytest.mark.parametrize("density", [250.0, 500.0, 750.0])
def test_archimedes_draft(floating, shape, density):
  size, bottom, draft_of = SHAPES[shape]
  draft = draft_of(density)
  model, data, _ = floating(box_xml(size, density, pos=(0, 0, bottom - draft - 0.01), timestep=0.005, shape=shape),
                            points=500)
  qpos = _run(model, data, 20.0)
  measured = bottom - qpos[-2000:, 2].mean()
  assert measured == pytest.approx(draft, rel=DRAFT_RTOL)


CAPSULE_CAP_RTOL = 0.03
"""Buoyancy of a vertical capsule against its exact submerged volume, waterline within its lower end (at 20%,
50% and 80% of the radius; measured −2.1%, −0.4%, +0.03%: the pole's flat cone); four latitude bands per end,
with the whole radius scaled up for the total volume, gave −14%, −5.8% and −3.8%."""
CAPSULE_STRAIGHT_RTOL = 1e-4
"""… and along its straight part (measured 3e-8; +0.55% in the waterplane stiffness before)."""


def test_a_capsule_floats_at_its_exact_volume_through_its_ends_and_its_straight_part(floating):
  radius, half = 0.1, 0.4
  model, data, hydro = floating(box_xml((radius, half), 500.0, shape="capsule"), ocean=mjfloat.Ocean.calm())

  def volume(d):  # under a draft d of the capsule standing on its lower pole
    if d <= radius:
      return math.pi * d * d * (3 * radius - d) / 3
    return 2 / 3 * math.pi * radius**3 + math.pi * radius**2 * (d - radius)

  for draft, rtol in ((0.02, CAPSULE_CAP_RTOL), (0.05, CAPSULE_CAP_RTOL), (0.08, CAPSULE_CAP_RTOL),
                      (0.3, CAPSULE_STRAIGHT_RTOL), (0.7, CAPSULE_STRAIGHT_RTOL)):
    data.qpos[:] = [0, 0, half + radius - draft, 1, 0, 0, 0]
    mujoco.mj_forward(model, data)
    assert hydro.wrench(data)[1, 2] == pytest.approx(RHO * G * volume(draft), rel=rtol)


def test_neutral_buoyancy_fully_submerged(floating):
  model, data, _ = floating(box_xml((0.4, 0.3, 0.2), RHO, pos=(0, 0, -3.0), timestep=0.002), points=500)
  acc = []
  for _ in range(1000):
    mujoco.mj_step(model, data)
    acc.append(data.qacc[:3].copy())
  assert np.linalg.norm(np.mean(acc, axis=0)) < NEUTRAL_ACC_G * G


SECOND_ORDER_MEAN_RTOL = 0.03
"""The mean vertical force on a sphere held under an Airy wave (kA = 0.1), beyond ρ·g·V, against second-order
theory; measured +1.2% and +0.6% at 5 and 15 m (+2.5% and +1.9% at kA = 0.16: higher orders). The stretched
head's own mean gave 0.84 and 2.4 times it."""
SECOND_ORDER_MEAN_ATOL = 2e-6
"""Of ρ·g·V: the floor under which the 30 m case's excess (2e-5) is resolved, the rounding of float32 heads and
of the correction's table; measured −8.7e-7 there (−4.2%), against 2.2e-4 for the stretched head alone."""


@pytest.mark.parametrize("depth", [5.0, 15.0, 30.0])
def test_a_held_sphere_feels_the_second_order_mean_force_of_linear_theory(floating, depth):
  """A 1 m sphere held under a 1 m, 60 m Airy wave, added mass and drag off: its mean vertical force over
  eight periods is ρ·g·V·(1 + 2k²·var·e^{−2kd}), the gradient of the Bernoulli term −ρ·⟨|u|²⟩/2 of linear
  theory's second order (e.g. Dean & Dalrymple 1991, §3.6; var = A²/2), not the stretched head's e^{−kd}."""
  amplitude, wavelength = 1.0, 60.0
  k = 2 * math.pi / wavelength
  period = 2 * math.pi / math.sqrt(G * k)
  ocean = mjfloat.Ocean.gerstner([mjfloat.GerstnerWave(amplitude, wavelength, 0.0, 0.0, 0.0)])
  xml = box_xml((1.0,), RHO, pos=(0, 0, -depth), timestep=0.01, shape="sphere")
  model, data, hydro = floating(xml, ocean=ocean, points=500, added_mass=False, drag=(0, 0, 0))
  force = []
  for t in np.arange(0.0, 8 * period, 0.05):
    data.time, data.qpos[:], data.qvel[:] = t, [0, 0, -depth, 1, 0, 0, 0], 0.0
    mujoco.mj_forward(model, data)
    force.append(hydro.wrench(data)[1, 2])
  excess = np.mean(force) / (RHO * G * hydro.bodies[0].volume) - 1.0
  assert excess == pytest.approx(2 * k**2 * 0.5 * amplitude**2 * math.exp(-2 * k * depth), rel=SECOND_ORDER_MEAN_RTOL,
                                 abs=SECOND_ORDER_MEAN_ATOL)


NEUTRAL_RISE_RATE = 0.02
"""m/s: the steady vertical drift of neutrally buoyant spheres released 20 m under an irregular sea, fitted
over 60–150 s; measured −0.005 m/s (after a rise of 1–2 m in the first minute, from being released at rest).
The stretched head's second-order mean lifted them at +0.15 m/s (a sea of Hs 8 m: 18 m in 3 minutes)."""


def test_neutrally_buoyant_spheres_under_an_irregular_sea_do_not_rise(floating):
  """Two 1 m spheres of the water's density, 20 m under five Airy components of 45–120 m, released at rest:
  water particles have no mean vertical velocity, and neither do bodies that ride their orbits."""
  rng = np.random.default_rng(2)
  waves = [mjfloat.GerstnerWave(a, length, d, p, 0.0) for a, length, d, p in
           zip([1.2, 0.9, 0.8, 0.6, 0.5], [120, 90, 70, 55, 45], rng.uniform(-30, 30, 5), rng.uniform(0, 6, 5))]
  bodies = "".join(f'<body pos="{x} 0 -20"><freejoint/><geom type="sphere" size="0.5" density="{RHO}"/></body>'
                   for x in (0.0, 250.0))
  xml = f'<mujoco><option timestep="0.01" density="0" viscosity="0"/><worldbody>{bodies}</worldbody></mujoco>'
  model, data, hydro = floating(xml, ocean=mjfloat.Ocean.gerstner(waves))
  ids = [b.body_id for b in hydro.bodies]
  times, heights = [], []
  for i in range(15000):
    mujoco.mj_step(model, data)
    if i % 10 == 0 and data.time >= 60.0:
      times.append(data.time)
      heights.append(data.xipos[ids, 2].mean())
  assert abs(np.polyfit(times, heights, 1)[0]) < NEUTRAL_RISE_RATE


@pytest.mark.slow
@pytest.mark.parametrize("what", ["box", "boat"])
def test_still_water_drift(floating, what, models_dir):
  if what == "box":
    xml = box_xml((0.6, 0.6, 0.3), 500.0, pos=(0, 0, 0.02), timestep=0.002)
    model, data, hydro = floating(xml, points=500, ocean=mjfloat.Ocean.calm())
  else:
    model = mujoco.MjModel.from_xml_path(str(models_dir / "boat.xml"))
    model.opt.timestep = 0.002
    hydro = mjfloat.Hydro(model, ocean=mjfloat.Ocean.calm(), points=500).attach()
    data = mujoco.MjData(model)  # at rest at its design draft and trim
  try:
    body = hydro.bodies[0].body_id
    start = data.qpos[:2].copy()
    minutes = 10.0
    steps = int(minutes * 60 / model.opt.timestep)
    for _ in range(steps):
      mujoco.mj_step(model, data)
    drift = np.linalg.norm(data.xipos[body, :2] - start) / minutes
    yaw = math.degrees(math.atan2(data.xmat[body, 3], data.xmat[body, 0])) / minutes
    assert drift <= DRIFT_M_PER_MIN
    assert abs(yaw) <= YAW_DEG_PER_MIN
  finally:
    hydro.detach()


def _drop(floating, seed):
  """A 1 × 0.8 × 0.3 m barge of 500 kg/m³ released flat 0.35 m above calm water at 500 points, dt = 5 ms:
  (its drift from 20 s to 60 s in m/min, its largest tilt from 10 s on in degrees)."""
  xml = box_xml((0.5, 0.4, 0.15), 500.0, pos=(0, 0, 0.5), timestep=0.005)
  model, data, hydro = floating(xml, points=500, ocean=mjfloat.Ocean.calm(), seed=seed)
  xy, tilt = [], []
  for step in range(int(60.0 / model.opt.timestep)):
    mujoco.mj_step(model, data)
    if step % 200 == 199:  # once a second
      xy.append(data.qpos[:2].copy())
      tilt.append(math.degrees(math.acos(min(1.0, data.xmat[1, 8]))))
  hydro.detach()
  return np.linalg.norm(xy[-1] - xy[19]) / (40.0 / 60.0), max(tilt[10:])


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_still_water_drift_after_a_drop(floating, seed):
  """A symmetric barge dropped flat onto calm water must come to rest level and stay put: the splash's drag
  and lift are random-point estimates, and their noise (in the torque, mostly) must not leave it rolling and
  gliding. With independent points inside each triangle it drifted 0.05 to 0.24 m/min here."""
  drift, tilt = _drop(floating, seed)
  assert drift <= DRIFT_M_PER_MIN
  assert tilt <= SETTLED_TILT_DEG


def _periods(signal, dt):
  """Mean period from upward zero crossings of a signal about its mean."""
  s = signal - signal.mean()
  up = np.nonzero((s[:-1] < 0) & (s[1:] >= 0))[0]
  t = up * dt + dt * (-s[up] / (s[up + 1] - s[up]))  # interpolated crossing times
  return np.diff(t).mean()


BARGE = dict(length=4.0, beam=2.0, height=1.0, density=500.0)


def _barge(floating, timestep, heave=0.0, roll_deg=0.0):
  """The barge of the restoring tests, undamped: no drag, and no radiation damping, which at ζ ≈ 0.4 in heave
  would leave a single swing to time (``test_radiation`` checks the damped motion)."""
  L, B, H, rho_b = BARGE["length"], BARGE["beam"], BARGE["height"], BARGE["density"]
  draft = H * rho_b / RHO
  xml = box_xml((L / 2, B / 2, H / 2), rho_b, pos=(0, 0, H / 2 - draft + heave), timestep=timestep)
  model, data, hydro = floating(xml, points=500, drag=(0.0, 0.0, 0.0), ocean=mjfloat.Ocean.calm(),
                                radiation_damping=False)
  if roll_deg:
    a = math.radians(roll_deg) / 2
    data.qpos[3:7] = [math.cos(a), math.sin(a), 0, 0]
  return model, data, hydro, draft


def _added(hydro, data, which, axis):
  """The model's added mass (kg) or inertia (kg·m²) along a world axis at the current submergence."""
  key = "hbody_added_trans" if which == "trans" else "hbody_added_rot"
  mujoco.mj_forward(hydro.model, data)
  frac = hydro.submerged(data)[0]
  rot = data.xmat[hydro.bodies[0].body_id].reshape(3, 3)
  return frac * (rot @ hydro._host[key][0] @ rot.T)[axis, axis]


def test_heave_period_matches_waterplane_stiffness(floating):
  model, data, hydro, draft = _barge(floating, 0.002, heave=0.01)
  L, B = BARGE["length"], BARGE["beam"]
  mass = model.body_mass[1]
  a33 = _added(hydro, data, "trans", 2)
  expected = 2 * math.pi * math.sqrt((mass + a33) / (RHO * G * L * B))
  z = _run(model, data, 8.0)[:, 2]
  assert _periods(z, model.opt.timestep) == pytest.approx(expected, rel=PERIOD_RTOL)


def _roll_theory(model, hydro, data, draft):
  L, B, H = BARGE["length"], BARGE["beam"], BARGE["height"]
  volume = L * B * draft
  gm = draft / 2 + B**2 / (12 * draft) - H / 2  # KB + BM − KG
  ixx = model.body_inertia[1][0]
  a44 = _added(hydro, data, "rot", 0)
  return 2 * math.pi * math.sqrt((ixx + a44) / (RHO * G * volume * gm))


def _roll_period(floating, dt):
  model, data, hydro, draft = _barge(floating, dt, roll_deg=2.0)
  expected = _roll_theory(model, hydro, data, draft)
  n = int(12.0 / dt)
  roll = np.empty(n)
  for i in range(n):
    mujoco.mj_step(model, data)
    roll[i] = math.atan2(data.xmat[1, 7], data.xmat[1, 8])
  hydro.detach()
  return _periods(roll, dt), expected


def test_roll_period_matches_metacentric_height(floating):
  measured, expected = _roll_period(floating, 0.002)
  assert measured == pytest.approx(expected, rel=PERIOD_RTOL)


def test_small_buoy_follows_a_long_wave(floating):
  amplitude, wavelength = 0.3, 50.0
  ocean = mjfloat.Ocean.gerstner([mjfloat.GerstnerWave(amplitude, wavelength, steepness=0.0)])
  radius, rho_b = 0.25, 300.0
  draft = _sphere_draft(radius, rho_b)
  xml = box_xml((radius,), rho_b, pos=(0, 0, amplitude + radius - draft), timestep=0.005, shape="sphere")
  model, data, _ = floating(xml, points=500, ocean=ocean)
  z = _run(model, data, 40.0)[:, 2]
  tail = z[len(z) // 2:]
  heave = 0.5 * (tail.max() - tail.min())
  assert heave == pytest.approx(amplitude, rel=WAVE_FOLLOW_RTOL)


THIN_PLATE_MEAN_DEPTH = 0.04
"""m: the mean height of a thin floating plate's centre over the surface under it, from 10 s to 30 s, either
way: riding a 50 m Airy wave (seen: +5.5 mm and −5.0 mm) and the choppy 10 m/s FFT sea, there averaged over
``THIN_PLATE_SEEDS`` random-point seeds (seen: −5.6 mm, −23 mm before the water velocity took its phase at the
point under choppy waves; one seed's was −4 to −45 mm, and seed 0's moved from
−23 to −32 mm with float round-off in the water velocity: so the bound, 3 cm on one seed, is now 4 cm on
eight; the plate's added mass, 150 times its own, answers the short waves, which move
the water near the surface as linear theory has them). Before the added mass took the water's acceleration
as the plate meets it: −0.83 m, −0.16 m and −29 mm; the plate sank under its added mass, 100 to 1000 times
its own."""

THIN_PLATE_SEEDS = 8
"""Random-point seeds over which the plate's mean height on the FFT sea is averaged."""


@pytest.mark.parametrize("thickness, amplitude", [(0.001, 0.3), (0.01, 1.0), (0.01, None)])
def test_a_thin_plate_rides_a_wave_without_sinking(floating, thickness, amplitude):
  """A 1 m² plate of 500 kg/m³; ``amplitude`` None: the 10 m/s FFT sea at choppiness 1."""
  ocean = (mjfloat.Ocean.fft(wind_speed=10.0) if amplitude is None
           else mjfloat.Ocean.gerstner([mjfloat.GerstnerWave(amplitude, 50.0, steepness=0.0)]))
  xml = box_xml((0.5, 0.5, thickness / 2), 500.0, timestep=0.005)
  above = []
  for seed in range(THIN_PLATE_SEEDS if amplitude is None else 1):
    model, data, _ = floating(xml, points=500, ocean=ocean, seed=seed)
    for i in range(int(30.0 / model.opt.timestep)):
      mujoco.mj_step(model, data)
      if data.time > 10.0 and i % 10 == 0:
        above.append(data.qpos[2] - ocean.height(data.qpos[None, :2], data.time)[0])
  assert abs(np.mean(above)) < THIN_PLATE_MEAN_DEPTH


def _mechanical_energy(model, data):
  """Kinetic energy with the mass matrix the hook built (rigid plus added mass). The body is fully
  submerged and neutrally buoyant, so gravity's and buoyancy's potentials cancel at every height."""
  mujoco.mj_forward(model, data)
  mv = np.zeros(model.nv)
  mujoco.mj_mulM(model, data, mv, data.qvel)
  return 0.5 * data.qvel @ mv


def test_drag_never_adds_energy(floating):
  model, data, _ = floating(box_xml((0.5, 0.3, 0.2), RHO, pos=(0, 0, -4.0), timestep=0.002), points=500)
  data.qvel[:] = [1.5, -0.7, 0.4, 2.0, -1.0, 3.0]
  energy = [_mechanical_energy(model, data)]
  for _ in range(int(60.0 / model.opt.timestep)):
    mujoco.mj_step(model, data)
    energy.append(_mechanical_energy(model, data))
  energy = np.array(energy)
  assert np.all(np.diff(energy) <= ENERGY_RISE_TOL * energy[0])
  assert energy[-1] < 0.01 * energy[0]


ELLIPSOID_CHAIN = """<mujoco><option timestep="0.002" integrator="RK4" gravity="0 0 0" density="0">
  <flag contact="disable"/></option><worldbody>
  <body name="head" pos="0 0 -30"><freejoint/><geom type="ellipsoid" size=".3 .1 .06" pos=".3 0 0" density="1000"/>
  {extra}</body></worldbody></mujoco>"""
CHAIN_LINKS = """<body name="mid" pos=".6 0 0"><joint type="hinge" axis="0 0 1"/>
    <geom type="ellipsoid" size=".3 .08 .05" pos=".3 0 0" density="1000"/>
    <body name="tail" pos=".6 0 0"><joint type="hinge" axis="0 1 0"/>
      <geom type="ellipsoid" size=".3 .06 .04" pos=".3 0 0" density="1000"/></body></body>"""


def test_a_gliding_spheroid_feels_its_munk_moment(floating):
  """A 2:1 prolate spheroid gliding deep in still water at 10° to its axis turns broadside under the Munk
  moment τ = −v×(M_t·v) of its added mass (Lamb 1932, §124): here (M₂₂ − M₁₁)·U²·sin θ·cos θ about z, so
  that the angle of attack grows (the unstable yaw of an unfinned hull). With ω = 0 there is no force."""
  xml = """<mujoco><option timestep="0.002" gravity="0 0 0" density="0"/><worldbody><body pos="0 0 -30">
    <freejoint/><geom type="ellipsoid" size=".4 .2 .2" density="1000"/></body></worldbody></mujoco>"""
  model, data, hydro = floating(xml, drag=(0, 0, 0))
  angle, speed = math.radians(10.0), 1.0
  data.qpos[3:7] = [math.cos(angle / 2), 0.0, 0.0, math.sin(angle / 2)]
  data.qvel[:3] = [speed, 0.0, 0.0]
  mujoco.mj_forward(model, data)
  v_body = np.array([speed * math.cos(angle), -speed * math.sin(angle), 0.0])
  added = hydro._host["hbody_added_trans"][0].astype(float)
  inertia = np.diag(model.body_inertia[1]) + hydro._host["hbody_added_rot"][0]
  expected = np.linalg.solve(inertia, -np.cross(v_body, added @ v_body))
  assert expected[2] > 0  # the angle of attack grows
  np.testing.assert_allclose(data.qacc[3:], expected, rtol=0, atol=MUNK_RTOL * abs(expected[2]))
  assert np.abs(data.qacc[:3]).max() < MUNK_RTOL * speed**2 / 0.4  # against U²/a, a the semi-major axis


def test_added_mass_sits_at_the_ellipsoid_centre_of_a_ballasted_body(floating):
  """A body whose COM lies 0.25 m below its hull's centre (ballast, as in a spar buoy) carries its added
  mass at the centre of its equivalent ellipsoid: the mass-matrix part the hook adds holds the kinetic
  energy of M_t moving with that centre, which a rotation about the COM moves too (parallel axes)."""
  xml = """<mujoco><option gravity="0 0 0" density="0"/><worldbody><body pos="0 0 -30" euler="20 -10 35">
    <freejoint/><inertial pos=".3 0 -.25" mass="40" diaginertia="1 2 2"/>
    <geom type="ellipsoid" size=".6 .3 .2" pos=".3 0 0" euler="0 0 15"/><site name="centre" pos=".3 0 0"/>
    </body></worldbody></mujoco>"""
  model, data, hydro = floating(xml, drag=(0, 0, 0))
  dry = mujoco.MjModel.from_xml_string(xml)  # another model: no hydro, MuJoCo's own mass matrix
  bare = mujoco.MjData(dry)
  rng = np.random.default_rng(0)
  for _ in range(3):
    data.qvel[:] = bare.qvel[:] = rng.normal(size=6)
    mujoco.mj_forward(model, data)
    mujoco.mj_forward(dry, bare)
    with_hydro, without = np.zeros(model.nv), np.zeros(model.nv)
    mujoco.mj_mulM(model, data, with_hydro, data.qvel)
    mujoco.mj_mulM(dry, bare, without, bare.qvel)
    added = 0.5 * data.qvel @ (with_hydro - without)
    site_vel = np.zeros(6)
    mujoco.mj_objectVelocity(model, data, mujoco.mjtObj.mjOBJ_SITE, 0, site_vel, 0)  # (ω, v) in world
    rot = data.xmat[1].reshape(3, 3)
    trans = rot @ hydro._host["hbody_added_trans"][0] @ rot.T
    spin = rot @ hydro._host["hbody_added_rot"][0] @ rot.T
    expected = 0.5 * site_vel[3:] @ trans @ site_vel[3:] + 0.5 * site_vel[:3] @ spin @ site_vel[:3]
    assert added == pytest.approx(expected, rel=ADDED_INERTIA_RTOL)


@pytest.mark.parametrize("extra", ["", '<inertial pos=".3 0 -.1" mass="60" diaginertia=".3 .8 .8"/>', CHAIN_LINKS],
                         ids=["ellipsoid", "ballasted", "chain"])
def test_added_mass_does_no_work_on_a_coasting_body(floating, extra):
  """Deep in still water with drag off and no gravity, a tumbling ellipsoid (anisotropic added mass: a
  Munk moment), the same with its COM off its centre, and a swinging three-link chain keep their kinetic
  energy, added mass included: the added mass is an inertia the bodies carry (Kirchhoff), not a mass matrix
  that turns under them."""
  model, data, _ = floating(ELLIPSOID_CHAIN.format(extra=extra), drag=(0, 0, 0))
  data.qvel[:] = [0.3, 0.0, 0.05, 0.3, -0.2, 0.5, 1.5, -1.0][:model.nv]
  start = _mechanical_energy(model, data)
  for _ in range(int(10.0 / model.opt.timestep)):
    mujoco.mj_step(model, data)
  assert _mechanical_energy(model, data) == pytest.approx(start, rel=CARRIED_ENERGY_RTOL)


SIMPLE_BOX_XML = """<mujoco><option timestep="0.002" gravity="0 0 0" integrator="RK4" density="0"/><worldbody>
  <body name="box" pos="0 0 -30"><freejoint/><geom type="box" size="0.6 0.3 0.1" density="1025"/></body>
  </worldbody></mujoco>"""


def test_a_simple_box_keeps_its_added_mass_couplings():
  """A free box whose inertia frame is its own is 'simple' in MuJoCo, which stores its mass matrix as a
  diagonal: the world-frame couplings of its turning added mass had no place, and tumbling deep it lost
  34% of its kinetic energy in 10 s. ``mjfloat.compile_model`` gives it an empty child body, so MuJoCo
  keeps the couplings; a plain compile warns, naming the body."""
  plain = mujoco.MjModel.from_xml_string(SIMPLE_BOX_XML)
  with pytest.warns(UserWarning, match=r"added mass cannot be coupled across the dofs of \['box'\].*mjfloat.load"):
    mjfloat.Hydro(plain, ocean=mjfloat.Ocean.calm())
  model = mjfloat.compile_model(SIMPLE_BOX_XML)
  assert model.nv == 6 and model.M_rownnz.tolist() == [1, 2, 3, 4, 5, 6]
  with warnings.catch_warnings():
    warnings.simplefilter("error")
    hydro = mjfloat.Hydro(model, ocean=mjfloat.Ocean.calm(), drag=(0, 0, 0)).attach()
  try:
    data = mujoco.MjData(model)
    data.qvel[:] = [1.0, 0.5, 0.3, 0.4, 0.7, -0.5]
    start = _mechanical_energy(model, data)
    for _ in range(int(10.0 / model.opt.timestep)):
      mujoco.mj_step(model, data)
    assert _mechanical_energy(model, data) == pytest.approx(start, rel=CARRIED_ENERGY_RTOL)
  finally:
    hydro.detach()


def test_a_body_on_one_slide_joint_has_no_couplings_to_lose_and_no_warning():
  xml = SIMPLE_BOX_XML.replace("<freejoint/>", '<joint type="slide" axis="0 0 1"/>')
  with warnings.catch_warnings():
    warnings.simplefilter("error")
    assert mjfloat.Hydro(mjfloat.compile_model(xml), ocean=mjfloat.Ocean.calm()).uncoupled_bodies == []


WELDED_RTOL = 1e-3
"""Speed after 2 s of a hull coasting on calm water as a geom of its heavy body against the same hull as the
only geom of a light child welded to it (measured 2.5e-4)."""


@pytest.mark.parametrize("added_mass", [True, False])
def test_a_hull_on_a_light_welded_child_keeps_its_drag(added_mass):
  """A 2 × 1 × 0.5 m hull coasting at 2 m/s, carried by its 256 kg body or by a 0.1 kg child body welded
  to it: the same rigid body. The drag step had used the child's own inertia, which scaled its drag nearly
  away (it kept 2%, and coasted on at 1.9 m/s where the hull on the body slowed to 0.4)."""
  hull = '<geom type="box" size="1 0.5 0.25" mass="{mass}"/>'
  speeds = []
  for carried in (hull.format(mass=0), f"<body>{hull.format(mass=0.1)}</body>"):
    model = mjfloat.compile_model(f"""<mujoco><option timestep="0.005" density="0"/><worldbody><body><freejoint/>
      <inertial pos="0 0 0" mass="256" diaginertia="30 90 100"/>{carried}</body></worldbody></mujoco>""")
    hydro = mjfloat.Hydro(model, ocean=mjfloat.Ocean.calm(), points=2000, added_mass=added_mass).attach()
    try:
      data = mujoco.MjData(model)
      data.qvel[0] = 2.0
      for _ in range(400):
        mujoco.mj_step(model, data)
      speeds.append(data.qvel[0])
    finally:
      hydro.detach()
  assert speeds[1] == pytest.approx(speeds[0], rel=WELDED_RTOL)
  assert speeds[0] < 0.5


FROUDE_KRYLOV_RTOL = 0.03
"""Horizontal wave force amplitude on a small sphere held deep under a long wave against linear theory."""


@pytest.mark.parametrize("depth", [5.0, 20.0, 60.0])
def test_wave_force_on_a_deep_sphere_decays_as_linear_theory(floating, depth):
  """A 0.5 m sphere held at rest under a 1 m, 50 m Gerstner wave (drag off): Froude–Krylov plus added
  mass give (ρV + M_a)·A·ω²·e^{−k·d} (M_a = ρV/2; e.g. Newman 1977, *Marine Hydrodynamics*, §4.17). The
  seed paper's p = ρg(η − z) (``pressure="hydrostatic"``) gives 840, 690 and 660 N: 1.6, 8.6 and 1250 times
  that (measured 1.006 times it here)."""
  radius, amplitude, wavelength = 0.5, 1.0, 50.0
  volume = 4.0 / 3.0 * np.pi * radius**3
  ocean = mjfloat.Ocean.gerstner([mjfloat.GerstnerWave(amplitude, wavelength, 0.0, 0.0, 0.0)])
  model, data, hydro = floating(box_xml((radius,), RHO, pos=(0, 0, -depth), shape="sphere"), ocean=ocean,
                                drag=(0, 0, 0), points=500)
  k = 2 * np.pi / wavelength
  omega = np.sqrt(9.81 * k)
  fx = []
  for t in np.linspace(0.0, 2 * np.pi / omega, 24, endpoint=False):
    data.time = t
    mujoco.mj_forward(model, data)
    fx.append(hydro.wrench(data)[1, 0])
  fx = np.array(fx)
  phase = np.exp(-1j * omega * np.linspace(0.0, 2 * np.pi / omega, 24, endpoint=False))
  measured = 2 * abs(np.mean(fx * phase))  # the first harmonic
  expected = 1.5 * RHO * volume * amplitude * omega**2 * np.exp(-k * depth)
  assert measured == pytest.approx(expected, rel=FROUDE_KRYLOV_RTOL)


FFT_DEEP_FORCE_RTOL = 0.10
"""Rms horizontal and vertical wave force on a 1 m sphere held deep in the 10 m/s FFT sea against
(ρV + M_a)·a of linear theory, each wave component decayed with its own wavenumber, at its centre; measured
0.93–1.01 over 5, 20 and 50 m (with one decay wavenumber for all components, before the depth layers:
1.3–3.6)."""
FFT_DEEP_FORCE_CORRELATION = 0.98
"""Correlation of the same two series of the horizontal force; measured 0.996–0.998 (before: 0.18–0.64)."""


@pytest.mark.parametrize("depth", [5.0, 20.0])
def test_wave_force_on_a_sphere_held_deep_in_the_fft_sea_is_linear_theorys(floating, depth):
  """A 0.5 m sphere held at rest under the FFT sea (drag off): Froude–Krylov plus added mass, (ρV + M_a)·a
  with M_a = ρV/2 for a sphere small against the waves, the water's acceleration a summed over the sea's own
  components, each decayed as e^{−k·d} (Newman 1977, §4.17)."""
  from test_ocean import _linear_theory

  radius = 0.5
  volume = 4.0 / 3.0 * np.pi * radius**3
  ocean = mjfloat.Ocean.fft(wind_speed=10.0, choppiness=0.0, seed=1)
  model, data, hydro = floating(box_xml((radius,), RHO, pos=(0, 0, -depth), shape="sphere"), ocean=ocean,
                                drag=(0, 0, 0), points=500)
  rest = data.qpos.copy()
  times = np.arange(0.0, 60.0, 0.25)
  force = []
  for t in times:
    data.time, data.qpos[:], data.qvel[:] = t, rest, 0.0
    mujoco.mj_forward(model, data)
    force.append(hydro.wrench(data)[1, :3].copy())
  force = np.array(force) - np.mean(force, axis=0)
  expected = []
  for t in times:
    eta = ocean.height(np.zeros((1, 2)), t)  # the depth under the surface, and the velocity's stretch there
    stretch = np.exp(ocean.peak_wavenumber * eta)[:, None] * [1.0, ocean.peak_wavenumber]
    expected.append(1.5 * RHO * volume * _linear_theory(ocean, np.zeros((1, 2)), t, eta + depth, stretch)[2][0])
  expected = np.array(expected)
  np.testing.assert_allclose(force.std(axis=0), expected.std(axis=0), rtol=FFT_DEEP_FORCE_RTOL)
  assert np.corrcoef(force[:, 0], expected[:, 0])[0, 1] > FFT_DEEP_FORCE_CORRELATION


STOKES_DRIFT_RTOL = 0.05
"""Mean drift of a small neutrally buoyant sphere under a regular wave against the Stokes drift at its mean
depth; measured +3.1% (added mass off), +3.4% (on; −4.1% before the added mass took the water's
acceleration as the body meets it) and +4.0% under a choppy wave (−57% at steepness 0.8 when the velocity
was the surface label's). Wheeler-stretched water velocity gave 3% of it."""


@pytest.mark.parametrize("added_mass, steepness", [(True, 0.0), (False, 0.0), (True, 0.5)],
                         ids=["added_mass", "no_added_mass", "choppy_added_mass"])
def test_a_small_neutral_sphere_drifts_with_the_stokes_drift(floating, added_mass, steepness):
  """A 0.25 m sphere of the water's density, 2 m under a 0.5 m, 30 m wave, free to move along the wave and
  held at its depth by a soft spring (20 s period), drag on: it rides the water's orbits, and its mean speed
  is the water particles' mean speed, the Stokes drift k·ω·a²·e^{2kz} (Stokes 1847; e.g. Dean & Dalrymple
  1991, §12.3). A water velocity carried below the surface by Wheeler stretching, e^{k(z − η)}, has a mean
  return flow that left 3% of it. Also under a choppy wave (Q = 0.5), whose steepness shapes the surface alone:
  with the velocity of the surface label above the point (Gerstner's kinematics, which carry no mass) the
  sphere drifted backwards."""
  radius, depth, amplitude, wavelength, timestep = 0.25, 2.0, 0.5, 30.0, 0.01
  k = 2 * math.pi / wavelength
  omega = math.sqrt(G * k)
  mass = RHO * 4.0 / 3.0 * math.pi * radius**3
  stiffness = 1.5 * mass * (2 * math.pi / 20.0) ** 2  # with its added mass: a 20 s heave period
  joints = f'<joint type="slide" axis="1 0 0"/><joint type="slide" axis="0 0 1" stiffness="{stiffness}"/>'
  xml = box_xml((radius,), RHO, pos=(0, 0, -depth), timestep=timestep, shape="sphere").replace("<freejoint/>", joints)
  ocean = mjfloat.Ocean.gerstner([mjfloat.GerstnerWave(amplitude, wavelength, 0.0, 0.0, steepness)])
  model, data, _ = floating(xml, ocean=ocean, points=500, added_mass=added_mass)
  steps = int(100.0 / timestep)
  times, along, heave = np.empty(steps), np.empty(steps), np.empty(steps)
  for i in range(steps):
    mujoco.mj_step(model, data)
    times[i], along[i], heave[i] = data.time, data.qpos[0], data.qpos[1]
  settled = times > 30.0
  drift = np.polyfit(times[settled], along[settled], 1)[0]
  mean_z = -depth + heave[settled].mean()
  assert drift == pytest.approx(k * omega * amplitude**2 * math.exp(2 * k * mean_z), rel=STOKES_DRIFT_RTOL)


SMALL_BODY_MORISON_RTOL = 0.05
"""Rms of the added mass's heave force on a 1 m box held 3 m deep in the FFT sea against M_a·a_z of the water
at its centre; measured −0.8% (+0.2% when the FFT's pressure decayed with one wavenumber, and the
Froude–Krylov-scaled term alone gave 0.28 of it)."""
SMALL_BODY_MORISON_ERR = 0.25
"""Rms difference of the same two series over the rms of the second (random points); measured 0.033 (0.13
with one decay wavenumber)."""


def test_a_small_body_in_the_fft_sea_gets_the_water_acceleration_in_full(floating):
  """A 1 × 1 × 0.4 m box held 3 m under a 15 m/s FFT sea, drag off: the added mass's heave force (with
  against without it) is M_a·a_z of the water at the box (Morison)."""
  ocean = mjfloat.Ocean.fft(wind_speed=15.0, choppiness=0.0, seed=1)
  xml = box_xml((0.5, 0.5, 0.2), RHO, pos=(0, 0, -3.0), timestep=0.01).replace(
    "<freejoint/>", '<joint type="slide" axis="0 0 1"/>')
  times = np.arange(0.0, 30.0, 0.1)
  heave = {}
  for added_mass in (True, False):
    model, data, hydro = floating(xml, ocean=ocean, points=500, added_mass=added_mass, drag=(0, 0, 0))
    series = []
    for t in times:
      data.time, data.qpos[:], data.qvel[:] = t, 0.0, 0.0
      mujoco.mj_forward(model, data)
      series.append(hydro.wrench(data)[1, 2])
    heave[added_mass] = np.array(series)
    if added_mass:
      added_heave_mass = hydro._host["hbody_added_trans"][0][2, 2] * hydro.submerged(data)[0]
  accel = np.array([ocean.acceleration(np.array([[0.0, 0.0, -3.0]]), t)[0, 2] for t in times])
  added, expected = heave[True] - heave[False], added_heave_mass * accel
  assert added.std() == pytest.approx(expected.std(), rel=SMALL_BODY_MORISON_RTOL)
  assert np.sqrt(np.mean((added - expected) ** 2)) < SMALL_BODY_MORISON_ERR * expected.std()


SHORT_WAVE_HEAVE_FRACTION = 0.01
"""First-harmonic heave force on a held 20 m barge in waves of 10 and 20 m (its length spans two and one of
them, so Froude–Krylov integrates to zero), against ρ·g·A·B·L, the force of a wave longer than the barge;
added mass on, 500 points. With the water's acceleration at the COM it was 1.8 and 0.91; measured 7e-3 and
3e-3, most of it from the acceleration the pressure field misses at the centre of buoyancy (second order in a
Gerstner wave), added to the Froude–Krylov-scaled term."""
SHORT_WAVE_MEAN_RTOL = 0.015
"""Mean heave force on the same held barge against ρ·g·V; measured −1.1% and −0.6%: second-order means of the
wave pressure (linear theory's set-down under Wheeler stretching), which the Froude–Krylov-scaled added-mass
term multiplies, and of the water's acceleration against its pressure gradient. A water-entry rate taken from
the COM's rise, rectified, gave +7.6% at 10 m."""


@pytest.mark.parametrize("wavelength", [10.0, 20.0])
def test_a_held_hull_spanning_whole_waves_feels_no_heave_force(floating, wavelength):
  """A 20 × 6 × 2 m barge held at its draft in head waves whose crests and troughs its length spans in
  equal parts: the Froude–Krylov heave force, ρ·g·A·B·e^{−kd}·sin(kL/2)/(k/2), is zero, and so is the
  added mass's share, which answers the water's motion averaged over the hull, not at its COM."""
  length, beam, height, density, amplitude = 20.0, 6.0, 2.0, 500.0, 0.1
  draft = height * density / RHO
  xml = box_xml((length / 2, beam / 2, height / 2), density, pos=(0, 0, height / 2 - draft), timestep=0.01)
  xml = xml.replace("<freejoint/>", '<joint type="slide" axis="0 0 1"/>')
  ocean = mjfloat.Ocean.gerstner([mjfloat.GerstnerWave(amplitude, wavelength, 0.0, 0.0, 0.0)])
  model, data, hydro = floating(xml, ocean=ocean, drag=(0, 0, 0), points=500)
  omega = math.sqrt(G * 2 * math.pi / wavelength)
  times = np.linspace(0.0, 2 * math.pi / omega, 32, endpoint=False)
  heave = []
  for t in times:
    data.time, data.qpos[:], data.qvel[:] = t, 0.0, 0.0
    mujoco.mj_forward(model, data)
    heave.append(hydro.wrench(data)[1, 2])
  heave = np.array(heave)
  first_harmonic = 2 * abs(np.mean(heave * np.exp(-1j * omega * times)))
  assert first_harmonic < SHORT_WAVE_HEAVE_FRACTION * RHO * G * amplitude * beam * length
  assert heave.mean() == pytest.approx(RHO * G * length * beam * draft, rel=SHORT_WAVE_MEAN_RTOL)


OFFSET_HULL_RTOL = 1e-3
"""Generalized hydro force of a hull 4 m off its body's COM, on the body against on a 1 g welded child."""


def test_the_drag_step_carries_the_added_mass_at_its_centre():
  """A 2 × 0.8 × 0.5 m hull 4 m off the COM of a 300 kg body (roll inertia 60 kg·m²), deep and moving, as a
  geom of the body or of a 1 g child welded there: the same rigid body with the same added mass, so the same
  force. The drag step had put the added mass at the COM, without its parallel-axis terms, and with the hull
  on the body it kept about a third of the drag's roll moment."""
  hull = '<geom type="box" size="1 0.4 0.25" pos="{p}" mass="0"/>'
  inertial = '<inertial pos="0 0 0" mass="{m}" diaginertia="60 80 100"/>'
  builds = [f'<body><freejoint/>{inertial.format(m=300)}{hull.format(p="0 4 0")}</body>',
            f'<body><freejoint/>{inertial.format(m=299.999)}<body pos="0 4 0"><inertial pos="0 0 0" mass="0.001" '
            f'diaginertia="1e-6 1e-6 1e-6"/>{hull.format(p="0 0 0")}</body></body>']
  forces_ = []
  for body in builds:
    model = mjfloat.compile_model(f'<mujoco><option timestep="0.005" density="0" gravity="0 0 0"/><worldbody>'
                                  f'{body}</worldbody></mujoco>')
    hydro = mjfloat.Hydro(model, ocean=mjfloat.Ocean.calm(), points=2000).attach()
    try:
      data = mujoco.MjData(model)
      data.qpos[:] = [0, 0, -5, 1, 0, 0, 0]
      data.qvel[:] = [1.0, 0.3, 0.2, 0.1, 0.05, 0.4]
      mujoco.mj_forward(model, data)
      forces_.append(data.qfrc_passive[:6].copy())
    finally:
      hydro.detach()
  np.testing.assert_allclose(forces_[0], forces_[1], rtol=0, atol=OFFSET_HULL_RTOL * np.abs(forces_[1]).max())


def test_draft_and_roll_period_independent_of_timestep(floating):
  drafts, periods = [], []
  for dt in (0.001, 0.002, 0.005, 0.01):
    model, data, hydro, draft = _barge(floating, dt, heave=0.01)
    z = _run(model, data, 6.0)[:, 2]
    drafts.append(BARGE["height"] / 2 - z[len(z) // 2:].mean())
    hydro.detach()
    periods.append(_roll_period(floating, dt)[0])
  assert max(drafts) / min(drafts) - 1 < DT_RTOL
  assert max(periods) / min(periods) - 1 < DT_RTOL


def test_same_seed_gives_bit_identical_trajectory(floating):
  ocean = mjfloat.Ocean.fft(wind_speed=9.0, resolution=64, size=128.0, seed=1)
  runs = []
  for _ in range(2):
    model, data, hydro = floating(box_xml((0.5, 0.5, 0.2), 500.0, timestep=0.005), points=300, seed=4, ocean=ocean)
    runs.append(_run(model, data, 2.0))
    hydro.detach()
  np.testing.assert_array_equal(runs[0], runs[1])
  model, data, hydro = floating(box_xml((0.5, 0.5, 0.2), 500.0, timestep=0.005), points=300, seed=5, ocean=ocean)
  other = _run(model, data, 2.0)
  assert np.abs(other - runs[0]).max() > 1e-6


LAMB_RTOL = 1e-3
"""Added-mass coefficients against Lamb's (1932, §373) tabulated values."""


def test_added_mass_coefficients_match_lamb():
  from mjfloat import potential

  sphere, spin = potential.ellipsoid_added_mass(np.array([1.0, 1.0, 1.0]), 1000.0)
  np.testing.assert_allclose(sphere / (1000.0 * 4 / 3 * np.pi), 0.5, rtol=LAMB_RTOL)  # k = 1/2
  assert np.all(spin == 0.0)
  prolate, _ = potential.ellipsoid_added_mass(np.array([2.0, 1.0, 1.0]), 1000.0)
  # 2:1 prolate spheroid: k1 = 0.210 along, k2 = 0.704 across (Lamb's table)
  np.testing.assert_allclose(prolate / (1000.0 * 4 / 3 * np.pi * 2), [0.2100, 0.7042, 0.7042], rtol=LAMB_RTOL)


def _torus_tris(major: float, minor: float, around: int = 48, tube: int = 24) -> np.ndarray:
  u, w = np.meshgrid(np.arange(around) * 2 * np.pi / around, np.arange(tube) * 2 * np.pi / tube, indexing="ij")
  verts = np.stack([(major + minor * np.cos(w)) * np.cos(u), (major + minor * np.cos(w)) * np.sin(u),
                    minor * np.sin(w)], -1).reshape(-1, 3)
  i, j = np.meshgrid(np.arange(around), np.arange(tube), indexing="ij")
  at = lambda a, b: (a % around) * tube + b % tube  # noqa: E731
  faces = np.concatenate([np.stack([at(i, j), at(i + 1, j), at(i + 1, j + 1)], -1).reshape(-1, 3),
                          np.stack([at(i, j), at(i + 1, j + 1), at(i, j + 1)], -1).reshape(-1, 3)])
  return verts[faces]


PANEL_LAMB_RTOL = 0.03
"""Panel-method added mass of spheres and ellipsoids of 320 and 5120 triangles against Lamb's for the
ellipsoid of their volume, translation and rotation (measured +0.3% to +2.4%: the panels' first-order error,
and the facets)."""

PLATE_TABLE_RTOL = 0.05
"""Panel-method heave added mass of thin rectangular plates (t/a = 0.01) and a thin disc (t/R = 0.02)
against the zero-thickness values, K·ρπa²b/4 (Brennen 1982, *A review of added mass and fluid inertial
forces*, table for rectangular plates: K = 0.579 at b/a = 1, 0.757 at 2) and (8/3)·ρR³ (Lamb 1932, §373):
measured 3% under them (panels larger than the thickness). The ellipsoid of equal volume covariance had
given the square plate +56% and the disc +38%."""


@pytest.mark.parametrize("subdivisions", [2, 4], ids=["320", "5120"])
@pytest.mark.parametrize("axes", [(1.0, 1.0, 1.0), (3.0, 1.0, 0.5), (1.0, 1.0, 0.2)], ids=["sphere", "triaxial", "oblate"])
def test_panel_added_mass_of_ellipsoids_matches_lamb(axes, subdivisions):
  from mjfloat import potential, surface

  verts, faces = surface._icosphere(subdivisions)
  tris = (verts / np.linalg.norm(verts, axis=1, keepdims=True) * np.array(axes))[faces]
  volume = surface.solid_moments(tris)[0]
  semi = np.array(axes) * (volume / (4.0 / 3.0 * np.pi * np.prod(axes))) ** (1.0 / 3.0)
  trans, rot = potential.ellipsoid_added_mass(semi, RHO)
  matrix, panels = potential.added_mass_matrix(tris, RHO)
  assert panels > 1000
  np.testing.assert_allclose(np.diag(matrix)[:3], trans, rtol=PANEL_LAMB_RTOL)
  np.testing.assert_allclose(np.diag(matrix)[3:], rot, rtol=PANEL_LAMB_RTOL, atol=PANEL_LAMB_RTOL * trans.max())
  np.testing.assert_allclose(matrix - np.diag(np.diag(matrix)), 0.0, atol=PANEL_LAMB_RTOL * trans.max())


SLENDER_STRIP_RTOL = 0.02
"""Panel-method sideways added mass of slender capsules and cylinders (L/D = 100 and 500) against strip
theory, ρπr²·L (the 2-D added mass of a circle is its displaced mass; the ends' share, under 1% at these
lengths, is left out): measured within 0.5%. Before, a capsule's side was cut into 140 000 slivers and
grouped into panels a 45° arc wide: 9% under at L/D = 100, 30% at 500."""

SLENDER_PIECES = 2
"""Most pieces a slender capsule's triangles are bisected into, per panel aimed at, over its own triangles
(its 64 side facets had made 140 000; measured under 1)."""


@pytest.mark.parametrize("slenderness", [100, 500])
@pytest.mark.parametrize("geom", [mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER],
                         ids=["capsule", "cylinder"])
def test_panel_added_mass_of_slender_bodies_matches_strip_theory(geom, slenderness):
  from mjfloat import potential, surface

  radius = 0.05
  length = 2 * radius * slenderness
  verts, faces = surface.primitive_mesh(geom, np.array([radius, length / 2, 0.0]))
  tris = verts[faces]
  pieces = potential._coarse_panels(tris, np.ones(len(tris)), potential.PANEL_TARGET)[0]
  assert len(pieces) <= len(tris) + SLENDER_PIECES * potential.PANEL_TARGET
  _, trans, _, _ = potential.added_mass(tris, RHO)
  strip = RHO * np.pi * radius**2 * length
  np.testing.assert_allclose(np.diag(trans)[:2], strip, rtol=SLENDER_STRIP_RTOL)  # the axis is z


@pytest.mark.parametrize("rings", [6, 16])
def test_panel_added_mass_of_a_slender_faceted_spheroid_matches_lamb(rings):
  """A 100:1 spheroid turned on a lathe of 32 sides and few rings, its facets long slivers: translation and
  rotation against Lamb's for its equivalent ellipsoid. At 16 rings the panels had been 17% and 21% under."""
  from mjfloat import potential, surface

  polar = np.linspace(0.0, np.pi, rings + 1)
  profile = np.stack([0.01 * np.sin(polar), -np.cos(polar)], axis=1)
  profile[[0, -1], 0] = 0.0
  verts, faces = surface._lathe(profile, surface.CIRCLE_SEGMENTS)
  tris = verts[faces]
  _, semi, _ = surface.equivalent_ellipsoid(tris)
  lamb_trans, lamb_rot = potential.ellipsoid_added_mass(semi, RHO)
  _, trans, rot, _ = potential.added_mass(tris, RHO)
  np.testing.assert_allclose(np.linalg.eigvalsh(trans)[1:], np.sort(lamb_trans)[1:], rtol=PANEL_LAMB_RTOL)
  np.testing.assert_allclose(np.linalg.eigvalsh(rot)[1:], np.sort(lamb_rot)[1:], rtol=PANEL_LAMB_RTOL)


@pytest.mark.parametrize("size, expected", [((0.5, 0.5, 0.005), 0.579 * np.pi / 4), ((1.0, 0.5, 0.005), 0.757 * np.pi / 4 * 2),
                                            ((1.0, 0.01), 8.0 / 3.0)], ids=["square", "2:1", "disc"])
def test_panel_added_mass_of_thin_plates_matches_the_tables(size, expected):
  from mjfloat import potential, surface

  geom = mujoco.mjtGeom.mjGEOM_BOX if len(size) == 3 else mujoco.mjtGeom.mjGEOM_CYLINDER
  verts, faces = surface.primitive_mesh(geom, np.array([*size, 0.0][:3]))
  matrix, _ = potential.added_mass_matrix(verts[faces], RHO)
  assert matrix[2, 2] == pytest.approx(expected * RHO, rel=PLATE_TABLE_RTOL)


PANEL_CENTRE_ATOL = 1e-3
"""Centre of a sphere's added mass off its centre, m (a 1 m sphere placed 2 m from the origin)."""


def test_added_mass_is_carried_at_the_centre_of_symmetry():
  """About the origin an off-centre sphere couples translation and rotation (−M_t·[c]×); the carried
  centre is the sphere's, where the coupling and the rotational part vanish."""
  from mjfloat import potential, surface

  verts, faces = surface._icosphere(2)
  centre = np.array([1.2, -0.8, 1.4])
  tris = (verts / np.linalg.norm(verts, axis=1, keepdims=True) + centre)[faces]
  matrix, _ = potential.added_mass_matrix(tris, RHO)
  carried, trans, rot = potential.carried_added_mass(matrix)
  np.testing.assert_allclose(carried, centre, atol=PANEL_CENTRE_ATOL)
  assert np.abs(rot).max() < PANEL_LAMB_RTOL * trans.max()


def test_ellipsoid_geoms_take_lambs_added_mass_and_other_shapes_the_panels():
  """Spheres and ellipsoids are their equivalent ellipsoids, whose added mass Lamb gives exactly; a box,
  cylinder or capsule is not (``potential.ELLIPSOID_EXCESS``)."""
  for geom, size, panels in [("sphere", "0.5", False), ("ellipsoid", "0.6 0.1 0.03", False), ("box", "1 .5 .25", True),
                             ("cylinder", "0.3 1", True), ("capsule", "0.3 1", True)]:
    xml = f'<mujoco><worldbody><body><freejoint/><geom type="{geom}" size="{size}" density="300"/></body></worldbody></mujoco>'
    with warnings.catch_warnings():
      warnings.simplefilter("ignore")  # simple bodies: the tables are what is checked here
      body = mjfloat.Hydro(mujoco.MjModel.from_xml_string(xml)).bodies[0]
    assert (body.panels > 0) == panels, geom


def test_an_unsolvable_panel_system_falls_back_to_the_ellipsoid_with_a_warning(monkeypatch):
  from mjfloat import potential

  def singular(*args, **kwargs):
    raise np.linalg.LinAlgError("Singular matrix")

  monkeypatch.setattr(potential, "added_mass", singular)
  xml = '<mujoco><worldbody><body name="raft"><freejoint/><geom type="box" size="1 .5 .2"/></body></worldbody></mujoco>'
  with pytest.warns(RuntimeWarning, match=r"no added mass for body 'raft' .* equivalent ellipsoid"):
    hydro = mjfloat.Hydro(mjfloat.compile_model(xml))
  assert hydro.bodies[0].panels == 0 and np.all(hydro.bodies[0].added_mass > 0)


UNION_PANEL_RTOL = 0.01
"""Added mass of two box geoms overlapping by half, whose union is a 3 × 1 × 1 m box, against that box as one
geom, translation (measured 0.5%): each panel piece is kept or dropped by whether it lies inside the other
geom. Shares of whole triangles had kept pieces inside the other box (sway +16%, roll +43%)."""

UNION_PANEL_ROT_RTOL = 0.02
"""The same, rotation (measured 1.2% in roll: the two sets of panels, 0.7% under and 0.5% over the roll of
the box on four times as many panels, differ by the panel method's first-order error)."""


def test_overlapping_geoms_take_the_added_mass_of_their_union():
  def body(boxes):
    spec = mujoco.MjSpec()
    b = spec.worldbody.add_body(name="b", pos=[0, 0, -5])
    b.add_freejoint()
    for pos, size in boxes:
      b.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, pos=pos, size=size, density=500)
    with warnings.catch_warnings():
      warnings.simplefilter("ignore")  # simple bodies: the tables are what is checked here
      host = mjfloat.Hydro(spec.compile())._host
    return np.diag(host["hbody_added_trans"][0]), np.diag(host["hbody_added_rot"][0])

  one = body([([0, 0, 0], [1.5, 0.5, 0.5])])
  two = body([([-0.5, 0, 0], [1.0, 0.5, 0.5]), ([0.5, 0, 0], [1.0, 0.5, 0.5])])
  for a, b, rtol in zip(one, two, (UNION_PANEL_RTOL, UNION_PANEL_ROT_RTOL)):
    np.testing.assert_allclose(b, a, rtol=rtol)


PANEL_MESH_RTOL = 0.03
"""A cube meshed 8 × 8 on five faces and by two triangles on the sixth (a hull's coarse deck on a fine hull)
against the cube meshed 10 × 10 on all six, translation and rotation: measured 0.9% and 2.4%, the panel
method's first-order error between two sets of panels. Its centre, as a share of the edge."""

ROUGH_PANEL_RTOL = 0.03
"""A cube whose vertices are jittered by a quarter of an edge (a scan), grouped regardless of flatness,
against the uniform cube's translation (the roughness is real geometry)."""


def _cube_mesh(n, coarse_top=False, jitter=0.0):
  grid = np.linspace(-0.5, 0.5, n + 1)
  faces = []
  for axis in range(3):
    for sign in (-1.0, 1.0):
      m = 1 if coarse_top and axis == 2 and sign > 0 else n
      g = np.linspace(-0.5, 0.5, m + 1)
      u, v = np.meshgrid(g, g, indexing="ij")
      pts = np.zeros((m + 1, m + 1, 3))
      pts[..., axis] = sign * 0.5
      pts[..., (axis + 1) % 3], pts[..., (axis + 2) % 3] = u, v
      a, b, c, d = pts[:-1, :-1], pts[1:, :-1], pts[1:, 1:], pts[:-1, 1:]
      quads = [np.stack([a, b, c], -2), np.stack([a, c, d], -2)]
      tris = np.concatenate([q.reshape(-1, 3, 3) for q in quads])
      if sign < 0:
        tris = tris[:, ::-1]
      faces.append(tris)
  tris = np.concatenate(faces)
  if jitter:
    verts, inverse = np.unique(tris.reshape(-1, 3).round(12), axis=0, return_inverse=True)
    verts = verts + jitter / n * np.random.default_rng(0).standard_normal(verts.shape)
    tris = verts[inverse.reshape(-1, 3)]
  return tris


def test_panels_follow_the_body_not_its_mesh():
  """Panels are bisected to one size whatever the mesh (a coarse face's two triangles had kept their size:
  roll −15%, the centre 3.4 cm off a symmetric cube), and a rough surface's panels stay within
  ``potential.PANEL_LIMIT`` of the target (flat groups only had made 105 000 panels of 200 000 triangles)."""
  from mjfloat import potential, surface

  assert surface.solid_moments(_cube_mesh(4))[0] == pytest.approx(1.0)
  uniform, _ = potential.added_mass_matrix(_cube_mesh(10), RHO)
  coarse_top, _ = potential.added_mass_matrix(_cube_mesh(8, coarse_top=True), RHO)
  np.testing.assert_allclose(np.diag(coarse_top), np.diag(uniform), rtol=PANEL_MESH_RTOL)
  np.testing.assert_allclose(potential.carried_added_mass(coarse_top)[0], 0.0, atol=PANEL_MESH_RTOL * 1e-1)
  rough = _cube_mesh(60, jitter=0.25)
  panels = potential._coarse_panels(rough, np.ones(len(rough)), potential.PANEL_TARGET)[2][-1] + 1
  assert panels <= potential.PANEL_LIMIT * potential.PANEL_TARGET
  rough_matrix, _ = potential.added_mass_matrix(rough, RHO)
  np.testing.assert_allclose(np.diag(rough_matrix)[:3], np.diag(uniform)[:3], rtol=ROUGH_PANEL_RTOL)


def test_the_added_mass_cache_survives_damaged_files_and_scales_with_density(tmp_path, monkeypatch):
  """A file cut short or emptied raised from Hydro(); one holding NaN was taken. Each is now removed and
  solved again; and one solution serves every density, the added mass being linear in it."""
  from mjfloat import potential

  monkeypatch.setenv("MJFLOAT_CACHE_DIR", str(tmp_path))
  monkeypatch.setattr(potential, "_SOLVED", {})
  tris = _cube_mesh(4)
  good, _ = potential.added_mass_matrix(tris, 1000.0)
  (stored,) = list(tmp_path.iterdir())
  for damage in (stored.read_bytes()[:100], b"", None):
    if damage is None:
      np.savez(stored, matrix=np.full((6, 6), np.nan), panels=3)
      stored = stored.with_suffix(".npz")
    else:
      stored.write_bytes(damage)
    potential._SOLVED.clear()
    again, _ = potential.added_mass_matrix(tris, 1000.0)
    np.testing.assert_array_equal(again, good)
  np.testing.assert_allclose(potential.added_mass_matrix(tris, 1025.0)[0], good * 1.025, rtol=1e-12)


CATAMARAN_RTOL = 0.03
"""Added mass of capsule hulls in one body, 30 hull diameters apart, against the sum of one hull's: their
interaction, which the panels keep, falls off as the cube of the distance; the hulls together are solved
on panels of two triangles, one hull alone on its triangles bisected (the panel method's first-order error
differs by about 1% between the two). The centre where they carry it, against the middle hull's, as a share
of their span."""


@pytest.mark.parametrize("offsets", [(-9.0, 9.0), (-18.0, 0.0, 18.0)], ids=["catamaran", "trimaran"])
def test_hulls_side_by_side_add_their_own_added_mass(offsets):
  """Capsule hulls far apart in one body: each carries its own added mass and, rolling, moves it with
  it (the parallel-axis term). The equivalent ellipsoid of all of them had been a flat disc with 17–33
  times their heave added mass."""
  hull = '<geom type="capsule" size="0.3 1.5" euler="0 90 0" pos="0 {y} 0" density="300"/>'
  one = mujoco.MjModel.from_xml_string(f"<mujoco><worldbody><body><freejoint/>{hull.format(y=0)}</body></worldbody></mujoco>")
  many = mujoco.MjModel.from_xml_string(
    f"<mujoco><worldbody><body><freejoint/>{''.join(hull.format(y=y) for y in offsets)}</body></worldbody></mujoco>")
  with warnings.catch_warnings():
    warnings.simplefilter("ignore")  # simple bodies: the tables are what is checked here
    single, hulls = mjfloat.Hydro(one)._host, mjfloat.Hydro(many)._host
  trans = single["hbody_added_trans"][0].astype(float)
  np.testing.assert_allclose(hulls["hbody_added_trans"][0], len(offsets) * trans, rtol=CATAMARAN_RTOL,
                             atol=CATAMARAN_RTOL * trans.max())
  roll = np.zeros((3, 3))
  for y in offsets:
    cross = np.array([[0, 0, y], [0, 0, 0], [-y, 0, 0]])
    roll += single["hbody_added_rot"][0].astype(float) - cross @ trans @ cross
  np.testing.assert_allclose(hulls["hbody_added_rot"][0], roll, rtol=CATAMARAN_RTOL, atol=CATAMARAN_RTOL * roll.max())
  np.testing.assert_allclose(hulls["hbody_added_centre"][0], 0.0, atol=CATAMARAN_RTOL * np.ptp(offsets))


UNION_ADDED_MASS_RTOL = 0.03
"""Added mass of a sphere with a smaller sphere inside it (overlap union) against the sphere's alone: the
union's panels are the outer sphere's (measured +1.3%, the panel method's first-order error on a sphere of
320 triangles; the shared volume's cells left the union 1e-3 off its ellipsoid, so Lamb's is not taken)."""


def test_a_geom_inside_another_leaves_the_added_mass_alone():
  """The outer surface is the sphere's, so is the added mass: ρV/2 in every direction. Counting the inner
  sphere's volume twice, as the two geoms' triangles do, made it 15% low and anisotropic."""
  xml = """<mujoco><worldbody><body><freejoint/><geom type="sphere" size="0.5" density="300"/>
    <geom type="sphere" size="0.3" pos="0.1 0 0" density="300"/></body></worldbody></mujoco>"""
  with warnings.catch_warnings():
    warnings.simplefilter("ignore")
    hydro = mjfloat.Hydro(mujoco.MjModel.from_xml_string(xml))
  sphere = RHO * 4.0 / 3.0 * np.pi * 0.5**3 / 2.0
  np.testing.assert_allclose(np.diag(hydro._host["hbody_added_trans"][0]), sphere, rtol=UNION_ADDED_MASS_RTOL)


RING_ADDED_MASS_RTOL = 0.1
"""A slender ring's added mass along its axis against strip theory, ρ·πr²·2πR (each section moves across
its own axis; the 2-D added mass of a circle is its displaced mass), which neglects the flow around the
tube's ends and between opposite sides: the panels give 6% under it. Ellipsoid pieces without interaction
gave −24%, the single equivalent ellipsoid, a disc, 13 times the strip value."""


def test_ring_axial_added_mass_against_strip_theory():
  from mjfloat import potential

  major, minor = 0.35, 0.071
  _, trans, _, _ = potential.added_mass(_torus_tris(major, minor), RHO)
  strip = RHO * np.pi * minor**2 * 2 * np.pi * major
  assert trans[2, 2] == pytest.approx(strip, rel=RING_ADDED_MASS_RTOL)
  assert abs(trans[0, 0] - trans[1, 1]) < 1e-3 * trans[2, 2]  # the ring is round in its plane


PLATE_RTOL = 1e-3
"""A 1000:1 disc and needle against the thin limits of Lamb's added mass."""


def test_added_mass_of_plates_and_needles_reaches_the_thin_limits():
  """Lamb's integrals by Carlson's R_D: a disc of radius a has heave added mass (8/3)·ρ·a³ and rotational
  (16/45)·ρ·a⁵ about a diameter, a needle its displaced mass across (e.g. Newman 1977, §4.15). A fixed
  quadrature had given a 1000:1 disc 0.3% of its heave added mass, and a 3 × 3 m, 2 mm plate 18 kg."""
  from mjfloat import potential

  rho = 1000.0
  disc, disc_spin = potential.ellipsoid_added_mass(np.array([1.0, 1.0, 1e-3]), rho)
  assert disc[2] == pytest.approx(8.0 / 3.0 * rho, rel=PLATE_RTOL)
  np.testing.assert_allclose(disc_spin[:2], 16.0 / 45.0 * rho, rtol=PLATE_RTOL)
  needle, _ = potential.ellipsoid_added_mass(np.array([1.0, 1e-3, 1e-3]), rho)
  np.testing.assert_allclose(needle[1:], rho * 4.0 / 3.0 * np.pi * 1e-6, rtol=PLATE_RTOL)


HULL_VOLUME_RTOL = 2e-5
"""Submerged volume of a 2086-triangle hull, float32 kernel sums against float64 clipping."""


def _volume_below(tris, level):
  """Volume of the closed triangles (n, 3, 3) below z = level: each triangle clipped to z < level
  (Sutherland–Hodgman), fanned, and summed as cones from a point on the plane (divergence theorem)."""
  apex = np.array([0.0, 0.0, level])
  total = 0.0
  for tri in tris:
    poly = []
    for a, b in zip(tri, np.roll(tri, -1, axis=0)):
      if a[2] < level:
        poly.append(a)
      if (a[2] < level) != (b[2] < level):
        poly.append(a + (b - a) * (level - a[2]) / (b[2] - a[2]))
    for k in range(1, len(poly) - 1):
      total += np.dot(poly[0] - apex, np.cross(poly[k] - apex, poly[k + 1] - apex)) / 6.0
  return total


def test_clustered_water_plane_volume_matches_clipping(floating, models_dir):
  """The kernel skips dry clusters of triangles and sums wet ones in closed form; an independent
  triangle-by-triangle clipping of the same hull must give the same volume, for tilted and sunk poses."""
  model, data, hydro = floating(str(models_dir / "boat.xml"), points=10, ocean=mjfloat.Ocean.calm())
  body = hydro.bodies[0]
  tab = hydro._host
  first, last = tab["hbody_tri"][0]
  tris_body = tab["tri_vert"][first:last].astype(np.float64)
  rng = np.random.default_rng(7)
  for _ in range(8):
    mujoco.mj_resetData(model, data)
    adr = model.jnt_qposadr[0]
    data.qpos[adr + 2] = rng.uniform(-1.0, 0.5)
    quat = np.array([1.0, *rng.normal(0.0, 0.3, 3)])
    data.qpos[adr + 3:adr + 7] = quat / np.linalg.norm(quat)
    mujoco.mj_forward(model, data)
    rot = data.xmat[body.body_id].reshape(3, 3)
    world = tris_body @ rot.T + data.xipos[body.body_id]
    expected = _volume_below(world, 0.0)
    measured = hydro.submerged(data)[0] * body.volume
    assert measured == pytest.approx(expected, abs=HULL_VOLUME_RTOL * body.volume)


def test_triangle_clusters_partition_the_surface(models_dir):
  from mjfloat import surface

  model = mujoco.MjModel.from_xml_path(str(models_dir / "boat.xml"))
  tris = mjfloat.Hydro(model)._host["tri_vert"]
  clusters = surface.triangle_clusters(tris, 8)
  assert np.array_equal(np.sort(np.concatenate(clusters)), np.arange(len(tris)))
  assert max(len(c) for c in clusters) <= 8
  # compact: a cluster's box is a small part of the hull's
  extent = np.ptp(tris.reshape(-1, 3), axis=0)
  widest = [np.ptp(tris[c].reshape(-1, 3), axis=0).max() for c in clusters]
  assert np.median(widest) < 0.1 * extent.max()


ELEMENT_FORCE_RTOL = 1e-5
"""Drag and lift of one element against the seed paper's coefficient laws, relative to the force (float32;
seen: 1.6e-6 over 2e4 random elements, where the form with sin α = √(1 − cos²α) reached 2.3e-5 near α = 0)."""


def test_element_drag_and_lift_follow_the_coefficient_laws():
  """F = ½ρ·C·A·|w|² per element: drag C = a·cos α + b against w, lift C = c·sin 2α normal to w in the plane
  of n and w (away from n), lee faces (cos α ≤ 0) b only; and no element's force does positive work on w."""
  import warp as wp

  from mjfloat import forces

  area, (a, b, c) = 0.01, (1.0, 0.1, 1.0)

  @wp.kernel
  def element(n: wp.array(dtype=wp.vec3), w: wp.array(dtype=wp.vec3), out: wp.array(dtype=wp.vec3)):
    i = wp.tid()
    force, k, speed, what = forces.drag_lift(n[i], w[i], area, RHO, a, b, c)
    out[i] = force

  rng = np.random.default_rng(0)
  count = 20000
  n = rng.normal(size=(count, 3))
  n /= np.linalg.norm(n, axis=1, keepdims=True)
  w = rng.normal(size=(count, 3)) * rng.uniform(0.01, 5.0, (count, 1))
  out = wp.zeros(count, dtype=wp.vec3, device="cpu")
  wp.launch(element, dim=count, inputs=[wp.array(n, dtype=wp.vec3, device="cpu"),
                                        wp.array(w, dtype=wp.vec3, device="cpu"), out], device="cpu")
  got = out.numpy().astype(np.float64)
  speed = np.linalg.norm(w, axis=1)
  what = w / speed[:, None]
  cos = np.einsum("ij,ij->i", n, what)
  dynamic = 0.5 * RHO * area * speed**2
  front = cos > 0
  drag = -what * (dynamic * np.where(front, a * cos + b, b))[:, None]
  side = n - what * cos[:, None]
  lift_dir = -side / np.linalg.norm(side, axis=1, keepdims=True)
  lift = lift_dir * (dynamic * np.where(front, c * np.sin(2 * np.arccos(np.clip(cos, -1, 1))), 0.0))[:, None]
  expected = drag + lift
  scale = np.linalg.norm(expected, axis=1)
  assert np.all(np.linalg.norm(got - expected, axis=1) <= ELEMENT_FORCE_RTOL * scale)
  assert np.all(np.einsum("ij,ij->i", got, w) <= 0.0)  # each element's force resists its own motion
