"""The batched mujoco-warp path: CPU–GPU parity on Warp's CPU device (and on CUDA where there is one),
per-world isolation, resets, determinism, graph replay and the rollout helper."""

import contextlib
from pathlib import Path

import mujoco
import mujoco_warp as mjw
import numpy as np
import pytest
import warp as wp
from conftest import box_xml

import mjfloat
from mjfloat import forces
from mjfloat import hydro as hydro_mod

PARITY_RTOL = 1e-4
"""Batched wrench and passive generalized force against the CPU path's, relative to the largest component:
float32 kinematics of mujoco-warp against MuJoCo's float64 (seen: 2.3e-6 for the two-body model, 5.5e-7 for
dm_control's humanoid)."""
NWORLD = 4

TWO_BODIES = """<mujoco><option timestep="0.005" density="0" viscosity="0"/><worldbody>
  <body name="barge" pos="0 0 0.05"><freejoint/><geom name="hull" type="box" size=".6 .4 .2" density="500"/></body>
  <body name="buoy" pos="3 1 0.1"><freejoint/><geom name="float" type="capsule" size=".15 .3" density="400"/>
    <body pos="0 0 -.6"><joint type="hinge" axis="1 0 0" damping="2"/><geom name="keel" type="box" size=".05 .05 .2" density="2000"/></body>
  </body></worldbody></mujoco>"""

requires_cuda = pytest.mark.skipif(not wp.get_cuda_device_count(), reason="needs a CUDA device")


def _ocean():
  return mjfloat.Ocean.fft(wind_speed=8.0, resolution=64, size=128.0, seed=2)


def _moving_state(model, ocean, seconds=0.52):
  """A state with the bodies wet and moving: stepped on the CPU path first. Its time lies between two FFT
  snapshots: at a snapshot time the water acceleration (second derivative of a C¹ interpolant) jumps, and
  float32 and float64 clocks may fall on either side."""
  data = mujoco.MjData(model)
  with mjfloat.Hydro(model, ocean=ocean, points=200).attach():
    for _ in range(int(seconds / model.opt.timestep)):
      mujoco.mj_step(model, data)
  return data


def _cpu_wrench(model, data, ocean, world):
  """The CPU path's wrench of ``world`` at ``data``'s state, the passive generalized force with it, and the
  mass matrix with the added mass."""
  with mjfloat.Hydro(model, ocean=ocean, points=200).attach(world=world) as hydro:
    mujoco.mj_forward(model, data)
    return hydro.wrench(data), data.qfrc_passive.copy(), data.M.copy()


def _parity(device, model=None, ocean=None, batched_context=contextlib.nullcontext):
  model = model if model is not None else mjfloat.compile_model(TWO_BODIES)
  ocean = ocean if ocean is not None else _ocean()
  data = _moving_state(model, ocean)
  with wp.ScopedDevice(device), batched_context():
    m = mjw.put_model(model)
    d = mjw.put_data(model, data, nworld=NWORLD)
    hydro = mjfloat.Hydro(model, ocean=ocean, points=200).attach(m)
    mjw.forward(m, d)
    batched = hydro.wrench(d)
    batched_qfrc = d.qfrc_passive.numpy()
    batched_mass = d.M.numpy()
    assert np.all(hydro.flags(d) == 0)
  for world in range(NWORLD):
    cpu, cpu_qfrc, cpu_mass = _cpu_wrench(model, data, ocean, world)
    np.testing.assert_allclose(batched[world], cpu, rtol=0, atol=PARITY_RTOL * np.abs(cpu).max())
    np.testing.assert_allclose(batched_qfrc[world], cpu_qfrc, rtol=0, atol=PARITY_RTOL * np.abs(cpu_qfrc).max())
    np.testing.assert_allclose(batched_mass[world], cpu_mass, rtol=0, atol=PARITY_RTOL * np.abs(cpu_mass).max())
  assert np.abs(batched[1] - batched[0]).max() > 1e-3 * np.abs(batched[0]).max()  # worlds see other seas


@pytest.mark.parametrize("label_grid", [False, True], ids=["cpu_default", "label_grid_as_on_cuda"])
def test_batched_wrench_matches_cpu_path_on_warp_cpu_device(label_grid, monkeypatch):
  """Also with the label grid on, as it is by default on CUDA, so that CI covers that configuration."""
  refresh = mjfloat.Ocean.refresh_from_clock
  if label_grid:
    monkeypatch.setattr(mjfloat.Ocean, "refresh_from_clock",
                        lambda self, clock, device=None, label_grid=None: refresh(self, clock, device, True))
  _parity("cpu")


@requires_cuda
def test_batched_wrench_matches_cpu_path_on_cuda():
  _parity("cuda:0")


def test_batched_wrench_matches_cpu_path_on_a_dm_control_humanoid():
  """A model written without mjfloat in mind: dm_control's humanoid, 16 bodies of capsules and spheres in one
  kinematic tree, standing in water 1.3 m deep (14 bodies wet), so that the batched path's per-body indexing
  and Jacobians are checked on a deep tree."""
  suite = pytest.importorskip("dm_control.suite")
  model = suite.load("humanoid", "stand").physics.model.ptr
  _parity("cpu", model, mjfloat.Ocean.fft(wind_speed=8.0, resolution=64, size=64.0, level=1.3, seed=1))


def test_batched_wrench_matches_cpu_path_on_the_default_scene():
  """The demo's scene on a sea of 2 m: a mesh boat, a ballasted spar buoy whose added mass sits off its COM,
  and two lifebuoys whose added mass comes from pieces of their rings, with linear-theory wave pressure."""
  model = mjfloat.compile_model(Path(__file__).resolve().parent.parent / "models" / "scene.xml")
  _parity("cpu", model, mjfloat.Ocean.fft(hs=2.0, resolution=64, size=128.0, seed=3))


@contextlib.contextmanager
def _cuda_blocks_on_cpu_fibers():
  """The CUDA block sizes on the CPU device: Warp runs a block's lanes as cooperative fibers there."""
  saved_dims, saved_flag = hydro_mod.launch_block_dims, wp.config.enable_cpu_blocks
  hydro_mod.launch_block_dims = lambda device: (hydro_mod.CUDA_WORLD_BLOCK_DIM, hydro_mod.CUDA_SURFACE_BLOCK_DIM,
                                                hydro_mod.CUDA_POINT_BLOCK_DIM)
  wp.config.enable_cpu_blocks = True
  try:
    yield
  finally:
    hydro_mod.launch_block_dims, wp.config.enable_cpu_blocks = saved_dims, saved_flag


def test_cuda_block_layout_matches_the_cpu_path_on_cpu_fibers():
  """The lane-parallel code that only CUDA runs by default (32 lanes per body: points and triangles shared
  out over lanes, tile sums, the block's shared stack of clusters the water plane crosses), run on Warp's
  CPU fibers on the demo's scene (a mesh hull of 2086 triangles), against the CPU path's one lane per body."""
  model = mjfloat.compile_model(Path(__file__).resolve().parent.parent / "models" / "scene.xml")
  _parity("cpu", model, mjfloat.Ocean.fft(hs=2.0, resolution=64, size=128.0, seed=3),
          batched_context=_cuda_blocks_on_cpu_fibers)


def _batched(device, nworld=NWORLD, seed=0, poison=None, steps=20, poison_time=None):
  model = mujoco.MjModel.from_xml_string(TWO_BODIES)
  with wp.ScopedDevice(device):
    m = mjw.put_model(model)
    d = mjw.put_data(model, mujoco.MjData(model), nworld=nworld)
    hydro = mjfloat.Hydro(model, ocean=_ocean(), points=100, seed=seed).attach(m)
    if poison is not None:
      qvel = d.qvel.numpy()
      qvel[poison, 0] = np.nan
      d.qvel.assign(qvel)
    if poison_time is not None:
      time = d.time.numpy()
      time[poison_time] = np.nan
      d.time.assign(time)
    for _ in range(steps):
      mjw.step(m, d)
    return hydro, d, d.qpos.numpy()


@pytest.mark.parametrize("blocks", [contextlib.nullcontext, _cuda_blocks_on_cpu_fibers],
                         ids=["cpu_blocks", "cuda_blocks_on_cpu_fibers"])
def test_a_nan_world_gets_zero_force_and_a_flag_and_leaves_the_others_alone(blocks):
  """Also with CUDA's blocks, whose lanes must all leave a NaN body's block together."""
  with blocks():
    _, _, clean = _batched("cpu")
    hydro, d, poisoned = _batched("cpu", poison=2)
  flags = hydro.flags(d)
  assert flags[2] & forces.FLAG_NAN_STATE and np.all(flags[[0, 1, 3]] == 0)
  assert np.all(hydro.wrench(d)[2] == 0.0)
  np.testing.assert_array_equal(poisoned[[0, 1, 3]], clean[[0, 1, 3]])


def test_a_world_whose_time_is_nan_gets_zero_force_and_a_flag_and_leaves_the_others_alone():
  """As the CPU path does for a NaN d.time (the batched path gave it the full force of the shared clock)."""
  _, _, clean = _batched("cpu")
  hydro, d, poisoned = _batched("cpu", poison_time=1)
  flags = hydro.flags(d)
  assert flags[1] != 0 and np.all(flags[[0, 2, 3]] == 0)
  assert np.all(hydro.wrench(d)[1] == 0.0)
  np.testing.assert_array_equal(poisoned[[0, 2, 3]], clean[[0, 2, 3]])


def test_a_world_with_an_absurd_time_is_flagged_and_does_not_freeze_the_others_sea():
  """A finite d.time of 1e30 in one world moved the shared clock there, where a step no longer changes it: the
  sea and the random points of every world stopped, with no flag. Now that world gets no force and a flag."""
  _, _, clean = _batched("cpu")
  model = mujoco.MjModel.from_xml_string(TWO_BODIES)
  with wp.ScopedDevice("cpu"):
    m = mjw.put_model(model)
    d = mjw.put_data(model, mujoco.MjData(model), nworld=NWORLD)
    hydro = mjfloat.Hydro(model, ocean=_ocean(), points=100, seed=0).attach(m)
    time = d.time.numpy()
    time[1] = 1e30
    d.time.assign(time)
    for _ in range(20):
      mjw.step(m, d)
  assert hydro.flags(d)[1] & forces.FLAG_NAN_STATE and np.all(hydro.flags(d)[[0, 2, 3]] == 0)
  np.testing.assert_array_equal(d.qpos.numpy()[[0, 2, 3]], clean[[0, 2, 3]])


SEA_CLOCK_RTOL = 1e-6
"""The shared sea clock's advance over 200 steps against 200 time steps."""


@pytest.mark.parametrize("start", [0.5, 3600.5, 20000.5])
def test_the_sea_clock_advances_by_whole_time_steps_at_late_start_times(start):
  """mujoco_warp's d.time is float32: a 5 ms step moves it by 4.88 or 5.13 ms an hour in, and the sea, which
  followed those increments, ran 2.3% slow there and 17% fast at 5.5 h."""
  model = mujoco.MjModel.from_xml_string(TWO_BODIES)
  with wp.ScopedDevice("cpu"):
    m = mjw.put_model(model)
    d = mjw.put_data(model, mujoco.MjData(model), nworld=2)
    d.time.fill_(start)
    hydro = mjfloat.Hydro(model, ocean=_ocean(), points=50).attach(m)
    mjw.step(m, d)
    state = hydro._hook_for(d)._state(d)
    before = state.clock.numpy()[0]
    for _ in range(200):
      mjw.step(m, d)
    assert state.clock.numpy()[0] - before == pytest.approx(200 * model.opt.timestep, rel=SEA_CLOCK_RTOL)


def test_capturing_before_the_first_step_is_refused_on_the_cpu_device_too():
  """On Warp's CPU device a capture records the first fills of the hydro buffers and replays them from freed
  memory: the replay crashed the process. As on CUDA, it is refused; after one step it works."""
  model = mujoco.MjModel.from_xml_string(TWO_BODIES)
  with wp.ScopedDevice("cpu"):
    m = mjw.put_model(model)
    d = mjw.put_data(model, mujoco.MjData(model), nworld=2)
    mjw.step(m, mjw.put_data(model, mujoco.MjData(model), nworld=2))  # mujoco_warp's kernels, outside
    hydro = mjfloat.Hydro(model, ocean=_ocean(), points=50).attach(m)
    with pytest.raises(RuntimeError, match=r"cannot be allocated during graph capture; run mujoco_warp.step\(m, d\) "
                                           r"once before capturing"):
      with wp.ScopedCapture(device="cpu"):
        mjw.step(m, d)
    mjw.step(m, d)
    with wp.ScopedCapture(device="cpu") as capture:
      mjw.step(m, d)
    wp.capture_launch(capture.graph)
    assert np.all(np.isfinite(d.qpos.numpy())) and np.all(hydro.wrench(d)[:, :, 2].sum(axis=1) != 0)


def test_replacing_the_ocean_draws_the_world_offsets_again_and_captures_safely(models_dir):
  """A sea-state curriculum: hydro.ocean replaced after a first run. The per-world offsets into the sea,
  cached for the calm water first run (zero), had stayed zero, so every world rode the same waves; and a
  graph captured right after the swap built the new sea's buffers inside the capture, whose replay crashed
  the process. Both the batched path and the CPU path's world 2 now match a Hydro built with that sea."""
  sea = lambda: mjfloat.Ocean.fft(hs=1.0, resolution=64, size=64.0, seed=1)  # noqa: E731
  model, hydro = mjfloat.load(models_dir / "boat.xml", points=100, attach=False, ocean=mjfloat.Ocean.calm())
  mjfloat.rollout(model, hydro, nworld=4, nstep=2, progress=False)
  hydro.ocean = sea()
  _, fresh = mjfloat.load(models_dir / "boat.xml", points=100, attach=False, ocean=sea())
  np.testing.assert_array_equal(hydro.world_offsets(4, "cpu").numpy(), fresh.world_offsets(4, "cpu").numpy())
  swapped = mjfloat.rollout(model, hydro, nworld=4, nstep=20, progress=False)["qpos"]
  np.testing.assert_array_equal(swapped, mjfloat.rollout(model, fresh, nworld=4, nstep=20, progress=False)["qpos"])

  def world_two(h, swap):
    if swap:
      h.ocean = mjfloat.Ocean.calm()
    with h.attach(world=2):
      if swap:
        h.ocean = sea()
      data = mujoco.MjData(h.model)
      for _ in range(20):
        mujoco.mj_step(h.model, data)
      return data.qpos.copy()

  np.testing.assert_array_equal(world_two(hydro, True), world_two(fresh, False))
  with wp.ScopedDevice("cpu"):
    m = mjw.put_model(model)
    d = mjw.make_data(model, nworld=2)
    hydro.attach(m)
    mjw.step(m, d)
    hydro.ocean = sea()
    with wp.ScopedCapture(device="cpu") as capture:
      mjw.step(m, d)
    wp.capture_launch(capture.graph)
    assert np.all(np.isfinite(d.qpos.numpy()))
    hydro.detach()


def test_batched_wrench_says_when_the_passive_stage_no_longer_runs():
  model = mujoco.MjModel.from_xml_string(TWO_BODIES)
  with wp.ScopedDevice("cpu"):
    m = mjw.put_model(model)
    d = mjw.put_data(model, mujoco.MjData(model), nworld=2)
    hydro = mjfloat.Hydro(model, ocean=mjfloat.Ocean.calm(), points=50).attach(m)
    with pytest.raises(ValueError, match=r"no hydro evaluation yet for this mujoco_warp Data"):
      hydro.wrench(d)
    mjw.step(m, d)
    m.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_SPRING | mujoco.mjtDisableBit.mjDSBL_DAMPER
    with pytest.raises(ValueError, match=r"mujoco_warp skips the passive stage with hydro's callback"):
      hydro.wrench(d)


def test_rollout_flags_are_those_of_every_step_not_only_of_the_records():
  """A NaN world's flag, raised between records, was lost with record_every > 1."""
  model = mujoco.MjModel.from_xml_string(TWO_BODIES)
  data = mujoco.MjData(model)
  data.qvel[0] = np.nan
  hydro = mjfloat.Hydro(model, ocean=_ocean(), points=50)
  flags = mjfloat.rollout(model, hydro, nworld=2, nstep=10, data=data, record_every=5, devices="cpu",
                          progress=False)["flags"]
  assert np.all(flags & forces.FLAG_NAN_STATE)


def test_a_data_stepped_through_two_models_reads_the_last_ones_wrench():
  """One Hydro on two mujoco_warp Models of one MjModel (here with twice the gravity): the wrench of a Data is
  that of the Model that stepped it last (it was the first hook's, stale)."""
  model = mujoco.MjModel.from_xml_string(TWO_BODIES)
  with wp.ScopedDevice("cpu"):
    hydro = mjfloat.Hydro(model, ocean=mjfloat.Ocean.calm(), points=50)
    m1, m2 = mjw.put_model(model), mjw.put_model(model)
    m2.opt.gravity = wp.array([2.0 * np.array(model.opt.gravity)], dtype=wp.vec3)
    hydro.attach(m1)
    hydro.attach(m2)
    d = mjw.put_data(model, mujoco.MjData(model), nworld=1)
    mjw.forward(m1, d)
    first = hydro.wrench(d)[0, 1, 2]
    mjw.forward(m2, d)
    assert hydro.wrench(d)[0, 1, 2] == pytest.approx(2.0 * first, rel=1e-5)
    hydro.detach()


def test_attach_warns_for_a_world_whose_gravity_is_not_along_minus_z():
  """The CPU path warns; the batched path gave such a world zero buoyancy (gravity up), with no word."""
  model = mujoco.MjModel.from_xml_string(TWO_BODIES)
  with wp.ScopedDevice("cpu"):
    m = mjw.put_model(model)
    m.opt.gravity = wp.array(np.array([[0.0, 0.0, -9.81], [0.0, 0.0, 9.81]], np.float32), dtype=wp.vec3)
    with pytest.warns(UserWarning, match=r"m.opt.gravity is not along -z in worlds \[1\]"):
      mjfloat.Hydro(model, ocean=mjfloat.Ocean.calm(), points=50).attach(m)


GRAVITY_RTOL = 1e-5
"""Buoyancy of a fully submerged box on calm water against ρ·g·V for each world's gravity (float32)."""


def test_each_world_floats_in_its_own_gravity():
  """Batched gravity (one per world, as domain randomization sets it in m.opt.gravity): buoyancy ρ·g·V per
  world; with gravity disabled, none."""
  model = mjfloat.compile_model(box_xml(size=(0.5, 0.5, 0.25), pos=(0.0, 0.0, -3.0)))
  gravity = np.array([9.81, 1.62, 3.71, 24.79])
  with wp.ScopedDevice("cpu"):
    m = mjw.put_model(model)
    d = mjw.make_data(model, nworld=len(gravity))
    m.opt.gravity = wp.array([(0.0, 0.0, -g) for g in gravity], dtype=wp.vec3)
    hydro = mjfloat.Hydro(model, points=50).attach(m)
    mjw.forward(m, d)
    np.testing.assert_allclose(hydro.wrench(d)[:, 1, 2], 1025.0 * gravity * 0.5, rtol=GRAVITY_RTOL)
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_GRAVITY)
    mjw.forward(m, d)
    assert np.all(np.abs(hydro.wrench(d)[:, 1, 2]) < GRAVITY_RTOL * 1025.0 * 9.81 * 0.5)


def test_a_second_hydro_on_one_mujoco_warp_model_is_refused_and_detach_by_model_works():
  model = mjfloat.compile_model(box_xml())
  with wp.ScopedDevice("cpu"):
    m = mjw.put_model(model)
    hydro = mjfloat.Hydro(model, points=50).attach(m)
    with pytest.raises(ValueError, match=r"already has a Hydro attached.*mjfloat\.detach\(m\)"):
      mjfloat.Hydro(model, points=50).attach(m)  # the same hydro again is a no-op (the test below)
    assert mjfloat.detach(m) is hydro and m.callback.passive is None and not hydro._warp_hooks


def test_attach_and_detach_name_what_they_take():
  model = mjfloat.compile_model(box_xml())
  hydro = mjfloat.Hydro(model, points=50)
  with pytest.raises(ValueError, match=r"attach\(\) takes a mujoco_warp Model .*for the CPU path of a mujoco\.MjModel, "
                     r"call it with no argument"):
    hydro.attach(model)
  with pytest.raises(ValueError, match=r"attach\(\) takes a mujoco_warp Model .*got mujoco\._structs\.MjData"):
    hydro.attach(mujoco.MjData(model))
  with pytest.raises(ValueError, match=r"world must be a non-negative int \(a global world index\), got -1"):
    hydro.attach(world=-1)
  with pytest.raises(ValueError, match=r"mjfloat\.detach\(\) takes a mujoco\.MjModel or a mujoco_warp Model"):
    mjfloat.detach(mujoco.MjData(model))
  assert hydro._cpu_hook is None and not hydro._warp_hooks


def test_attaching_twice_to_one_batched_model_is_a_no_op_as_on_the_cpu_path():
  """A second hydro.attach(m) raised 'already has a Hydro attached', where hydro.attach() twice on the CPU
  path does nothing; at another world index it says how to move it."""
  model = mjfloat.compile_model(box_xml())
  hydro = mjfloat.Hydro(model, points=50)
  with wp.ScopedDevice("cpu"):
    m = mjw.put_model(model)
    hydro.attach(m)
    hook = hydro._warp_hooks[0]
    assert hydro.attach(m) is hydro and hydro._warp_hooks == [hook]
    with pytest.raises(ValueError, match=r"attached to that mujoco_warp Model at world 0, not 4; "
                       r"detach_model\(m\) first"):
      hydro.attach(m, world=4)
    hydro.detach_model(m)
    assert not hydro._warp_hooks


@pytest.mark.parametrize("kwargs, match", [
  ({"nstep": 3, "record_every": 5}, r"nstep \(3\) is less than record_every \(5\)"),
  ({"record": ("nosuch",)}, r"record names 'nosuch', which mujoco_warp Data does not have"),
  ({"ctrl": np.zeros((3, 2))}, r"ctrl must have shape \(nu,\) = \(0,\) or \(nworld, nu\) = \(2, 0\), got \(3, 2\)"),
  ({"nstep": 25, "record_every": 10}, r"nstep \(25\) is not a multiple of record_every \(10\): the last 5 steps"),
  ({"record": ("qpos", "qpos")}, r"record names a field twice: \['qpos', 'qpos'\]"),
  ({"devices": []}, r"devices is empty"),
  ({"record": ("contact",)}, r"record names 'contact', which is not an array with a row per world"),
  ({"nstep": "10"}, r"nstep must be an int, got '10'"),
  ({"data": mujoco.MjData(mujoco.MjModel.from_xml_string(TWO_BODIES))}, r"data is not an MjData of this model"),
], ids=["nstep_below_record_every", "unknown_field", "ctrl_shape", "nstep_not_a_multiple", "field_twice",
        "no_devices", "not_per_world", "nstep_string", "other_models_data"])
def test_rollout_bad_arguments_raise_before_anything_is_attached(kwargs, match):
  model = mjfloat.compile_model(box_xml())
  hydro = mjfloat.Hydro(model, points=50)
  args = {"nworld": 2, "nstep": 10, "devices": ["cpu"], "progress": False, **kwargs}
  with pytest.raises(ValueError, match=match):
    mjfloat.rollout(model, hydro, **args)
  assert not hydro._warp_hooks


def test_a_mujoco_warp_model_whose_geometry_differs_from_the_hydros_is_refused():
  """Surfaces are one table for all worlds: per-world geometry raises at attach, naming the field; per-world
  masses only warn (they change no more than the implicit drag step's inertia)."""
  model = mjfloat.compile_model(box_xml())
  hydro = mjfloat.Hydro(model, points=50)
  with wp.ScopedDevice("cpu"):
    m = mjw.put_model(model)
    m.geom_size = wp.array(np.array([[[0.5, 0.5, 0.2]], [[0.4, 0.5, 0.2]]]).reshape(2, 1, 3), dtype=wp.vec3)
    with pytest.raises(ValueError, match=r"m\.geom_size differs from the MjModel .*in worlds \[1\].*per-world geometry"):
      hydro.attach(m)
    m = mjw.put_model(model)
    m.body_mass = wp.array(np.outer([1.0, 2.0], model.body_mass), dtype=float)
    with pytest.warns(UserWarning, match=r"m\.body_mass differs .*in worlds \[1\].*implicit drag step"):
      hydro.attach(m)


def test_a_rebuild_on_the_cpu_path_leaves_an_attached_batched_model_its_geometry():
  """One Hydro on both paths: the CPU hook rebuilds when the MjModel's geometry changes, while the batched
  Model keeps the geometry it was put with (its buoyancy fell from 1448 to 121 N)."""
  model = mjfloat.compile_model(TWO_BODIES)
  with wp.ScopedDevice("cpu"):
    hydro = mjfloat.Hydro(model, ocean=mjfloat.Ocean.calm(), points=100)
    m = mjw.put_model(model)
    d = mjw.put_data(model, mujoco.MjData(model), nworld=1)
    hydro.attach(m)
    with hydro.attach():
      mjw.forward(m, d)
      before = hydro.wrench(d).copy()
      model.geom_size[0] = [0.3, 0.2, 0.1]
      data = mujoco.MjData(model)
      mujoco.mj_step(model, data)  # the CPU hook sees the change and rebuilds
      assert hydro.bodies[0].volume == pytest.approx(0.048, rel=1e-3)
      mjw.forward(m, d)
      np.testing.assert_array_equal(hydro.wrench(d), before)


def test_two_threads_stepping_batched_models_on_the_cpu_device_match_serial(models_dir):
  """Warp's CPU tile kernels share one buffer per module: the batched hook on the CPU device takes the lock
  the CPU path takes (without it, two threads aborted the process in 2 of 5 runs on this scene)."""
  import threading

  model = mjfloat.compile_model(models_dir / "scene.xml")

  def run(seed, out):
    with wp.ScopedDevice("cpu"):
      m = mjw.put_model(model)
      d = mjw.put_data(model, mujoco.MjData(model), nworld=2)
      mjfloat.Hydro(model, ocean=_ocean(), points=100, seed=seed).attach(m)
      for _ in range(6):
        mjw.step(m, d)
      out[seed] = d.qpos.numpy().copy()

  serial, threaded = {}, {}
  for seed in (0, 1):
    run(seed, serial)
  threads = [threading.Thread(target=run, args=(seed, threaded)) for seed in (0, 1)]
  for thread in threads:
    thread.start()
  for thread in threads:
    thread.join()
  for seed in (0, 1):
    np.testing.assert_array_equal(threaded[seed], serial[seed])


def _determinism(device):
  _, _, a = _batched(device, seed=3)
  _, _, b = _batched(device, seed=3)
  _, _, c = _batched(device, seed=4)
  np.testing.assert_array_equal(a, b)
  assert np.abs(a - c).max() > 1e-7


def test_batched_path_is_deterministic_under_a_seed():
  _determinism("cpu")


@requires_cuda
def test_batched_path_is_deterministic_under_a_seed_on_cuda():
  """The hydro kernels use no float atomics and a fixed-order block sum, so CUDA is bit-reproducible too."""
  _determinism("cuda:0")


def test_reset_worlds_keep_working_and_do_not_move_the_sea_for_others():
  model = mujoco.MjModel.from_xml_string(TWO_BODIES)
  with wp.ScopedDevice("cpu"):
    m = mjw.put_model(model)
    d = mjw.put_data(model, mujoco.MjData(model), nworld=2)
    hydro = mjfloat.Hydro(model, ocean=_ocean(), points=100).attach(m)
    for _ in range(10):
      mjw.step(m, d)
    state = hydro._hook_for(d)._state(d)
    clock = state.clock.numpy()[0]
    t = d.time.numpy()
    t[1] = 0.0  # world 1 is reset
    d.time.assign(t)
    mjw.step(m, d)
    assert state.clock.numpy()[0] == pytest.approx(clock + model.opt.timestep, abs=1e-6)
    assert np.all(hydro.flags(d) == 0)
    assert np.all(np.abs(hydro.wrench(d)[:, :, 2]).sum(axis=1) > 0)  # both worlds still float


def _sharding(device):
  model = mujoco.MjModel.from_xml_string(box_xml(pos=(0, 0, 0.1), timestep=0.005))
  hydro = mjfloat.Hydro(model, ocean=_ocean(), points=100)
  one = mjfloat.rollout(model, hydro, nworld=4, nstep=20, record=("qpos",), record_every=5, devices=[device],
                        progress=False)
  two = mjfloat.rollout(model, hydro, nworld=4, nstep=20, record=("qpos",), record_every=5,
                        devices=[device, device], progress=False)
  assert one["qpos"].shape == (4, 4, 7)
  np.testing.assert_array_equal(one["qpos"], two["qpos"])
  assert np.all(one["flags"] == 0) and not hydro._warp_hooks


def test_rollout_helper_gives_the_same_worlds_however_sharded():
  """Shards carry their global world index: one device or two, each world's trajectory is the same."""
  _sharding("cpu")


def test_rollout_starts_from_the_callers_data_and_leaves_it_untouched():
  """The worlds start from ``data``'s state; its derived fields are computed on a copy (the caller's MjData was
  forwarded in place, running an attached CPU hook on it)."""
  model = mujoco.MjModel.from_xml_string(box_xml(pos=(0, 0, 0.1), timestep=0.005))
  hydro = mjfloat.Hydro(model, ocean=_ocean(), points=100)
  data = mujoco.MjData(model)
  data.qpos[:3] = (3.0, -2.0, 0.05)
  qpos, xpos = data.qpos.copy(), data.xpos.copy()
  out = mjfloat.rollout(model, hydro, nworld=2, nstep=2, data=data, record=("qpos",), devices=["cpu"],
                        progress=False)
  np.testing.assert_array_equal(data.qpos, qpos)
  np.testing.assert_array_equal(data.xpos, xpos)  # never forwarded: still zero
  assert not np.any(xpos)
  np.testing.assert_allclose(out["qpos"][0, :, :2], np.tile(qpos[:2], (2, 1)), atol=1e-3)


@requires_cuda
def test_rollout_sharding_with_graphs_on_cuda():
  _sharding("cuda:0")


@requires_cuda
def test_graph_replay_equals_eager_steps():
  model = mujoco.MjModel.from_xml_string(TWO_BODIES)
  results = []
  for use_graph in (False, True):
    with wp.ScopedDevice("cuda:0"):
      m = mjw.put_model(model)
      d = mjw.put_data(model, mujoco.MjData(model), nworld=64)
      hydro = mjfloat.Hydro(model, ocean=_ocean(), points=200).attach(m)
      mjw.step(m, d)
      if use_graph:
        with wp.ScopedCapture() as cap:
          mjw.step(m, d)
        for _ in range(30):
          wp.capture_launch(cap.graph)
      else:
        for _ in range(30):
          mjw.step(m, d)
      results.append(d.qpos.numpy())
      hydro.detach()
  np.testing.assert_array_equal(results[0], results[1])
