"""The scenes in models/: they load, their floating meshes are closed, and the mass, displaced volume and
design draft written in them hold in mjfloat; the lifejacket turns its wearer face-up with the mouth clear;
the fleet stays finite on its own sea."""

import functools
from pathlib import Path

import mujoco
import numpy as np
import pytest

import mjfloat
from mjfloat import surface

RHO = 1025.0
MODELS = Path(__file__).resolve().parent.parent / "models"
XMLS = sorted(p.name for p in MODELS.glob("*.xml"))

MASS_RTOL = 1e-4
"""Subtree mass against the mass written in the model (written to 6–7 significant digits)."""
VOLUME_RTOL = 0.005
"""mjfloat's displaced volume in the design pose against the written one (primitives are tessellated)."""
ARCHIMEDES_RTOL = 0.01
"""ρ·V_sub against the subtree mass in the design pose (the tolerance of models/generate/check_models.py)."""
DRAFT_PROBE_RTOL = 0.02
"""Lifted by (1 ± this)·draft, a body is just clear of the water / still touches it."""
SETTLE_DRAFT_RTOL = 0.02
"""Time-averaged draft in calm water, after settling, against the design draft."""
SETTLE_LIFT = 0.05
"""Bodies start this fraction of their draft above the design pose, and must settle back."""
SETTLE_SECONDS = 15.0
"""Length of the settling run."""
SETTLE_AVERAGE_SECONDS = 10.0
"""The draft is averaged over the last this many seconds of it (the spar buoy's heave is lightly damped:
this spans several of its periods)."""
SUB_SECONDS = 20.0
"""Length of the submarine's run."""
SUB_DRIFT_M = 0.01
"""Largest vertical excursion of the neutrally buoyant submarine in calm water over SUB_SECONDS."""

SWIMMER_POINTS = 150
"""Surface points per swimmer body (13 bodies) in the lifejacket runs."""
SWIM_SECONDS = {"calm": 30.0, "moderate": 50.0}
"""Length of each swimmer run from the face-down start (the sea varies more: a longer record)."""
SWIM_SETTLE_SECONDS = 20.0
"""Statistics are taken from this time on, after the turn from the face-down start."""
MOUTH_ABOVE_MIN = {"calm": 0.95, "moderate": 0.75}
"""With the jacket: fraction of time the mouth is above the local water surface (measured 1.00 and 0.92; in
the sea 10 s windows range from 0.76 to 1.00). The jacket was revised for this: models/README.md."""
FACE_UP_MIN = 0.9
"""With the jacket: fraction of time the chest normal (torso +x) points up (measured 1.00 in both)."""
NO_JACKET_MOUTH_ABOVE_MAX = 0.1
"""Without the jacket: fraction of time the mouth is above water (measured 0.00 in both)."""
SUBMERGED_GAP = 0.1
"""Without the jacket the mean submerged fraction is higher by at least this (measured 0.99 against 0.76)."""
SEAS = {"calm": mjfloat.Ocean.calm, "moderate": lambda: mjfloat.Ocean.fft(hs=1.0, size=256.0, resolution=128)}
"""Calm water, and a moderate sea (Hs 1 m, ocean seed 0)."""

FLEET_MIN_BODIES = 20
FLEET_SECONDS = 10.0
FLEET_MAX_HEIGHT_M = 10.0
"""After FLEET_SECONDS on its sea every body of the fleet is within this of the mean surface."""

# Written claims per design: (mass kg, displaced volume at equilibrium m³, design draft m). The draft is the
# depth of the deepest point of the floating geoms in the design pose (the submarine's: its keel, hull axis at
# 5 m). Sources: models/README.md, the XML comments and the fleet's header.
DESIGNS = {
  "boat": (1143.277, 1.11539, 0.350),
  "dinghy": (246.948, 0.24092, 0.210),
  "buoy": (1036.883, 1.01159, 3.700),
  "submarine": (5190.231, 5.06364, 5.650),
  "mine": (315.347, 0.30766, 0.559),
  "lifebuoy": (3.376, 0.00329, 0.0224),
  "swimmer": (78.228, 0.07632, 0.325),
  "swimmer_nojacket": (76.509, 0.07464, 0.297),
  "crate": (192.000, 0.18732, 0.195),
  "raft": (630.000, 0.61463, 0.205),
  "pallet": (96.000, 0.09366, 0.078),
  "float_ball": (53.617, 0.05231, 0.227),
  "heavy_ball": (101.788, 0.09930, 0.469),
  "drum_light": (117.810, 0.11494, 0.146),
  "drum_heavy": (314.159, 0.30650, 0.390),
  "log": (226.195, 0.22068, 0.227),
}
_FLEET = {f"boat_{i}": "boat" for i in (1, 2, 3)} | {f"dinghy_{i}": "dinghy" for i in (1, 2)}
_FLEET |= {f"buoy_{i}": "buoy" for i in (1, 2, 3)} | {f"mine_{i}": "mine" for i in (1, 2, 3, 4)}
_FLEET |= {f"lifebuoy_{i}": "lifebuoy" for i in (1, 2, 3, 4, 5)}
_FLEET |= {k: k for k in ("crate", "raft", "pallet", "float_ball", "heavy_ball", "drum_light", "drum_heavy", "log")}
FREE_BODIES = {  # model: {free body: design}
  "boat.xml": {"boat": "boat"},
  "buoy.xml": {"buoy": "buoy"},
  "submarine.xml": {"submarine": "submarine"},
  "mine.xml": {"mine": "mine"},
  "lifebuoy.xml": {"lifebuoy": "lifebuoy"},
  "swimmer.xml": {"torso": "swimmer"},
  "swimmer_nojacket.xml": {"torso": "swimmer_nojacket"},
  "fleet.xml": _FLEET,
  "scene.xml": {"boat": "boat", "buoy": "buoy", "lifebuoy_1": "lifebuoy", "lifebuoy_2": "lifebuoy"},
}
TOTALS = {"fleet.xml": (10044.2, 9.79906), "scene.xml": (2186.91, 2.13357)}
"""Whole-model (floating mass kg, displaced volume m³) in models/README.md."""
ARTICULATED = {"swimmer.xml", "swimmer_nojacket.xml"}
"""Leave their prone design pose (they are tested below); the other free bodies keep theirs in calm water."""
SUBMERGED = {"submarine.xml"}


def _free_bodies(model):
  """{name: (body id, qpos address)} of every free-jointed body."""
  return {model.body(model.jnt_bodyid[j]).name: (int(model.jnt_bodyid[j]), int(model.jnt_qposadr[j]))
          for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE}


def _subtree(model, hydro, body):
  return np.array([i for i, b in enumerate(hydro.bodies) if model.body_rootid[b.body_id] == body], int)


def _displaced(hydro, data, index):
  volumes = np.array([b.volume for b in hydro.bodies])
  return float((hydro.submerged(data)[index] * volumes[index]).sum())


@pytest.mark.parametrize("name", XMLS)
def test_model_loads_and_its_written_claims_hold(name):
  path = MODELS / name
  assert name in FREE_BODIES, f"{name}: no claims for this model in the test's table"
  mujoco.MjModel.from_xml_path(str(path))
  model, hydro = mjfloat.load(path, ocean=mjfloat.Ocean.calm(), seed=0)  # raises on an open floating mesh
  try:
    for gid in hydro.geom_ids:
      if model.geom_type[gid] == mujoco.mjtGeom.mjGEOM_MESH:
        assert surface.geom_surface(model, gid).volume > 0  # closed and outward (raises if open)
    free = _free_bodies(model)
    assert set(free) == set(FREE_BODIES[name])
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    mass_total = volume_total = 0.0
    for body, (bid, qadr) in free.items():
      mass, volume, draft = DESIGNS[FREE_BODIES[name][body]]
      index = _subtree(model, hydro, bid)
      assert len(index), f"{body}: nothing floats"
      displaced = _displaced(hydro, data, index)
      assert model.body_subtreemass[bid] == pytest.approx(mass, rel=MASS_RTOL), body
      assert displaced == pytest.approx(volume, rel=VOLUME_RTOL), body
      assert RHO * displaced == pytest.approx(model.body_subtreemass[bid], rel=ARCHIMEDES_RTOL), body
      mass_total += model.body_subtreemass[bid]
      volume_total += displaced
      # Design draft: lifted by a little more than it, the body is clear of the water; by a little less, not.
      probe = mujoco.MjData(model)
      for lift, wet in ((1 + DRAFT_PROBE_RTOL, False), (1 - DRAFT_PROBE_RTOL, True)):
        probe.qpos[:] = data.qpos
        probe.qpos[qadr + 2] += lift * draft
        mujoco.mj_forward(model, probe)
        assert (_displaced(hydro, probe, index) > 0) == wet, f"{body}: lifted by {lift:.2f}·draft"
    if name in TOTALS:
      assert mass_total == pytest.approx(TOTALS[name][0], rel=MASS_RTOL)
      assert volume_total == pytest.approx(TOTALS[name][1], rel=VOLUME_RTOL)
  finally:
    hydro.detach()


@pytest.mark.parametrize("name", [n for n in XMLS if n not in ARTICULATED | SUBMERGED])
def test_free_bodies_settle_at_their_design_draft_in_calm_water(name):
  model, hydro = mjfloat.load(MODELS / name, ocean=mjfloat.Ocean.calm(), seed=0)
  try:
    data = mujoco.MjData(model)
    free = _free_bodies(model)
    z0 = {body: data.qpos[qadr + 2] for body, (_, qadr) in free.items()}
    drafts = {body: DESIGNS[FREE_BODIES[name][body]][2] for body in free}
    for body, (_, qadr) in free.items():
      data.qpos[qadr + 2] += SETTLE_LIFT * drafts[body]
    steps = int(round(SETTLE_SECONDS / model.opt.timestep))
    average = int(round(SETTLE_AVERAGE_SECONDS / model.opt.timestep))
    heave = {body: 0.0 for body in free}
    for i in range(steps):
      mujoco.mj_step(model, data)
      if i >= steps - average:
        for body, (_, qadr) in free.items():
          heave[body] += (data.qpos[qadr + 2] - z0[body]) / average
    for body in free:
      assert drafts[body] - heave[body] == pytest.approx(drafts[body], rel=SETTLE_DRAFT_RTOL), body
  finally:
    hydro.detach()


def test_submarine_stays_at_depth_in_calm_water():
  model, hydro = mjfloat.load(MODELS / "submarine.xml", ocean=mjfloat.Ocean.calm(), seed=0)
  try:
    data = mujoco.MjData(model)
    body = model.body("submarine").id
    mujoco.mj_forward(model, data)
    z0 = data.xipos[body, 2]
    excursion = 0.0
    for _ in range(int(round(SUB_SECONDS / model.opt.timestep))):
      mujoco.mj_step(model, data)
      excursion = max(excursion, abs(data.xipos[body, 2] - z0))
    assert excursion < SUB_DRIFT_M
  finally:
    hydro.detach()


@functools.lru_cache(maxsize=None)
def _swim(name, sea):
  """From the model's face-down start: (mouth above water, chest normal up, submerged fraction) over time,
  from SWIM_SETTLE_SECONDS on. The chest normal is the torso's +x (the front in the standing design frame)."""
  model, hydro = mjfloat.load(MODELS / name, ocean=SEAS[sea](), points=SWIMMER_POINTS, seed=0)
  try:
    data = mujoco.MjData(model)
    mouth, torso = model.site("mouth").id, model.body("torso").id
    volumes = np.array([b.volume for b in hydro.bodies])
    above, up, submerged = [], [], []
    settle = int(round(SWIM_SETTLE_SECONDS / model.opt.timestep))
    for i in range(int(round(SWIM_SECONDS[sea] / model.opt.timestep))):
      mujoco.mj_step(model, data)
      if i >= settle:
        p = data.site_xpos[mouth]
        above.append(p[2] > hydro.ocean.height(p[None, :2], data.time)[0])
        up.append(data.xmat[torso][6] > 0)  # z component of the torso's x axis
        submerged.append((hydro.submerged(data) * volumes).sum() / volumes.sum())
    return float(np.mean(above)), float(np.mean(up)), float(np.mean(submerged))
  finally:
    hydro.detach()


@pytest.mark.parametrize("sea", sorted(SEAS))
def test_lifejacket_floats_wearer_face_up_with_mouth_clear(sea):
  above, up, _ = _swim("swimmer.xml", sea)
  assert above >= MOUTH_ABOVE_MIN[sea]
  assert up >= FACE_UP_MIN


@pytest.mark.parametrize("sea", sorted(SEAS))
def test_without_lifejacket_the_body_floats_low(sea):
  above, _, submerged = _swim("swimmer_nojacket.xml", sea)
  _, _, submerged_jacket = _swim("swimmer.xml", sea)
  assert above <= NO_JACKET_MOUTH_ABOVE_MAX
  assert submerged >= submerged_jacket + SUBMERGED_GAP


def test_fleet_stays_finite_on_its_sea():
  model, hydro = mjfloat.load(MODELS / "fleet.xml", seed=0)
  try:
    free = _free_bodies(model)
    assert len(free) >= FLEET_MIN_BODIES
    assert hydro.ocean.kind == mjfloat.OceanKind.FFT
    data = mujoco.MjData(model)
    for _ in range(int(round(FLEET_SECONDS / model.opt.timestep))):
      mujoco.mj_step(model, data)
      assert hydro.flags(data) == 0
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    heights = np.array([data.xipos[bid, 2] for bid, _ in free.values()])
    assert np.all(np.abs(heights) < FLEET_MAX_HEIGHT_M)
  finally:
    hydro.detach()


COMPILE_XML = """<mujoco><worldbody>
  <body name="box" pos="0 0 1"><freejoint/><geom type="box" size=".5 .3 .2"/><site name="tip" pos=".5 0 0"/></body>
  <body name="arm" pos="2 0 1"><joint name="hinge" type="hinge" axis="0 1 0"/><geom type="capsule" size=".1 .4"/></body>
  <body name="ball" pos="4 0 1"><freejoint/><geom type="sphere" size=".3"/></body>
</worldbody>
<actuator><motor joint="hinge"/></actuator>
<sensor><framepos objtype="site" objname="tip"/><subtreecom body="box"/></sensor>
<keyframe><key name="up" qpos="0 0 2 1 0 0 0 0.3 4 0 3 1 0 0 0"/></keyframe></mujoco>"""


def test_compile_model_keeps_the_model_and_makes_room_for_added_mass_couplings():
  """``compile_model`` adds an empty child body to 'simple' bodies with several dofs (the free box and the
  ball), and to nothing else: the same dofs, actuators, sensors and keyframes, bodies found by name, and
  MuJoCo's own trajectory."""
  plain = mujoco.MjModel.from_xml_string(COMPILE_XML)
  model = mjfloat.compile_model(COMPILE_XML)
  assert (model.nq, model.nv, model.nu, model.nsensordata, model.nkey) == (plain.nq, plain.nv, plain.nu,
                                                                         plain.nsensordata, plain.nkey)
  assert model.nbody == plain.nbody + 2
  for name in ("box", "arm", "ball"):
    body = model.body(name).id
    assert model.body_dofnum[body] == plain.body_dofnum[plain.body(name).id]
    assert not model.body_simple[body] or model.body_dofnum[body] == 1
  np.testing.assert_array_equal(model.key_qpos, plain.key_qpos)
  runs = []
  for m in (plain, model):
    data = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, data, 0)
    data.ctrl[:] = 0.5
    for _ in range(200):
      mujoco.mj_step(m, data)
    runs.append((data.qpos.copy(), data.sensordata.copy()))
  np.testing.assert_allclose(runs[1][0], runs[0][0], atol=1e-9)
  np.testing.assert_allclose(runs[1][1], runs[0][1], atol=1e-9)
