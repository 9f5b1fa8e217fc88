"""The CPU hook lives well with the rest of MuJoCo: compiling, other models, new and copied MjData,
rollouts, threads, chaining and restoring callbacks, exceptions and NaN states."""

import copy
import importlib
import ctypes
import math
import threading

import mujoco
import mujoco.rollout
import numpy as np
import pytest
from conftest import box_xml

import mjfloat
from mjfloat import forces

QFRC_RTOL = 1e-5
"""Jᵀ·wrench from the Warp kernel against mujoco.mj_applyFT (float32 kernels, float64 MuJoCo)."""

PLAIN_XML = """<mujoco><worldbody><body pos="0 0 1"><freejoint/><geom type="capsule" size=".1 .3"/>
<body pos="0 0 .5"><joint type="hinge" axis="1 0 0" damping="1"/><geom size=".1"/></body></body></worldbody></mujoco>"""


def _step(model, data, n):
  for _ in range(n):
    mujoco.mj_step(model, data)


def test_compiling_other_models_still_works_after_attach(floating):
  floating(box_xml())
  mujoco.MjModel.from_xml_string(PLAIN_XML)
  spec = mujoco.MjSpec.from_string(PLAIN_XML)
  spec.compile()
  from dm_control import mujoco as dm_mujoco

  physics = dm_mujoco.Physics.from_xml_string(PLAIN_XML)
  physics.step()
  importlib.import_module("mujoco.batch")


def test_models_without_hydro_pass_through_untouched(floating):
  plain = mujoco.MjModel.from_xml_string(PLAIN_XML)
  before = mujoco.MjData(plain)
  _step(plain, before, 50)
  floating(box_xml())
  after = mujoco.MjData(plain)
  _step(plain, after, 50)
  np.testing.assert_array_equal(before.qpos, after.qpos)
  np.testing.assert_array_equal(before.qfrc_passive, after.qfrc_passive)


def test_wrench_acts_exactly_as_xfrc_applied(floating):
  model, data, hydro = floating(box_xml((0.5, 0.3, 0.2), 600.0, pos=(0, 0, 0.05)), added_mass=False)
  data.qpos[3:7] = [0.96, 0.2, 0.15, 0.1]
  data.qpos[3:7] /= np.linalg.norm(data.qpos[3:7])
  data.qvel[:] = [0.3, -0.2, 0.1, 0.5, 0.4, -0.3]
  mujoco.mj_forward(model, data)
  wrench = hydro.wrench(data)
  expected = np.zeros(model.nv)
  for b in range(model.nbody):
    mujoco.mj_applyFT(model, data, wrench[b, :3].copy(), wrench[b, 3:].copy(), data.xipos[b].copy(), b, expected)
  np.testing.assert_allclose(data.qfrc_passive, expected, rtol=QFRC_RTOL, atol=QFRC_RTOL * np.abs(expected).max())
  data.xfrc_applied[1] = [1, 2, 3, 4, 5, 6]
  mujoco.mj_step(model, data)
  np.testing.assert_array_equal(data.xfrc_applied[1], [1, 2, 3, 4, 5, 6])


def test_every_mjdata_of_the_model_gets_hydro(floating):
  model, data, hydro = floating(box_xml(pos=(0, 0, 0.05)))
  mujoco.mj_forward(model, data)
  made_later = mujoco.MjData(model)
  mujoco.mj_forward(model, made_later)
  copied = copy.copy(made_later)
  mujoco.mj_forward(model, copied)
  for other in (made_later, copied):
    np.testing.assert_array_equal(hydro.wrench(other), hydro.wrench(data))
  assert hydro.wrench(data)[1, 2] > 0


def test_rollout_copies_get_hydro_in_one_and_two_threads(floating):
  model, data, _ = floating(box_xml(pos=(0, 0, 0.3)), points=200)
  state = np.zeros(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
  mujoco.mj_getState(model, data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
  manual = mujoco.MjData(model)
  z = []
  for _ in range(200):
    mujoco.mj_step(model, manual)
    z.append(manual.qpos[2])
  states, _ = mujoco.rollout.rollout(model, data, np.tile(state, (3, 1)), nstep=200)
  np.testing.assert_array_equal(states[0, :, 3], z)  # FULLPHYSICS: time, then qpos
  with mujoco.rollout.Rollout(nthread=2) as pool:
    states2, _ = pool.rollout([model] * 3, [mujoco.MjData(model) for _ in range(2)], np.tile(state, (3, 1)), nstep=200)
  np.testing.assert_array_equal(states2[:, :, 3], states[:, :, 3])
  assert z[-1] < 0.25  # it fell into the water and floats, not through it


def test_data_stepped_in_turn_at_different_times_match_solo_runs_and_share_snapshots(floating, computed_snapshots):
  """Environments reset at different moments, stepped in turn: each trajectory is the one it has alone, and
  each FFT snapshot is computed once (not two per step, as when only the current time's two were kept)."""
  dt = 0.1
  ocean = mjfloat.Ocean.fft(wind_speed=12.0, resolution=64, size=128.0, ocean_dt=dt)
  model, _, _ = floating(box_xml((0.5, 0.4, 0.3), 500.0), ocean=ocean, points=200)
  starts, steps = (0.0, 0.73, 5.41), 100
  datas = [mujoco.MjData(model) for _ in starts]
  for d, start in zip(datas, starts):
    d.time = start
  needed = set()  # snapshots j and j+1 around each time the callback sees
  for _ in range(steps):
    for d in datas:
      needed |= {math.floor(d.time / dt), math.floor(d.time / dt) + 1}
      mujoco.mj_step(model, d)
  assert computed_snapshots[0] == len(needed)
  for d, start in zip(datas, starts):
    alone = mujoco.MjData(model)
    alone.time = start
    _step(model, alone, steps)
    np.testing.assert_array_equal(d.qpos, alone.qpos)


def test_every_data_of_a_large_vectorised_environment_keeps_its_wrench(floating):
  """300 MjData evaluated in turn (more than the 64 whose results the hook once kept): each still reports
  its own last wrench."""
  model, _, hydro = floating(box_xml(pos=(0.0, 0.0, 0.05)), points=50)
  datas = [mujoco.MjData(model) for _ in range(300)]
  for i, d in enumerate(datas):
    d.qpos[2] = 0.05 - 0.0005 * i  # each a different draft within the 0.4 m hull, so a different wrench
    mujoco.mj_forward(model, d)
  heave = [hydro.wrench(d)[1, 2] for d in datas]
  assert np.all(np.diff(heave) > 0)  # deeper, more buoyancy


def test_an_mjdata_keeps_its_identity_while_its_contacts_come_and_go(floating):
  """A box dropped into water too shallow for its draft, its contacts with the seabed made once it lands:
  the hook knows it as one MjData throughout (one set of views, a wrench every step)."""
  model, data, hydro = floating(box_xml(pos=(0.0, 0.0, 0.3), extra="<geom type='plane' size='5 5 .1' pos='0 0 -.15'/>"),
                                points=50)
  contacts = set()
  for _ in range(300):
    mujoco.mj_step(model, data)
    contacts.add(data.ncon > 0)
    assert np.isfinite(hydro.wrench(data)).all()
  hook = mjfloat.cpu.attached_hook(model)
  assert contacts == {True, False} and len(hook.views) == 1


def test_python_threads_stepping_in_parallel_match_serial(floating):
  model, _, _ = floating(box_xml(pos=(0, 0, 0.3)), points=200)
  serial = mujoco.MjData(model)
  _step(model, serial, 100)
  datas = [mujoco.MjData(model) for _ in range(3)]
  threads = [threading.Thread(target=_step, args=(model, d, 100)) for d in datas]
  for t in threads:
    t.start()
  for t in threads:
    t.join()
  for d in datas:
    np.testing.assert_array_equal(d.qpos, serial.qpos)


def test_two_models_stepped_in_two_threads_match_serial(floating):
  """Both hooks run Warp CPU tile kernels, which share one static buffer per module: unserialised, this
  aborted the process. Their clocks also differ, on one shared ocean."""
  ocean = mjfloat.Ocean.fft(wind_speed=12.0, resolution=64, size=128.0)
  runs = []
  for xml, start in ((box_xml((0.5, 0.4, 0.3), 500.0, pos=(0, 0, 0.3)), 0.0),
                     (box_xml((0.3, 0.6, 0.2), 400.0, pos=(1, 0, 0.3)), 3.3)):
    model, serial, _ = floating(xml, ocean=ocean, points=400)
    serial.time = start
    _step(model, serial, 300)
    threaded = mujoco.MjData(model)
    threaded.time = start
    runs.append((model, serial, threaded))
  threads = [threading.Thread(target=_step, args=(model, threaded, 300)) for model, _, threaded in runs]
  for t in threads:
    t.start()
  for t in threads:
    t.join()
  for _, serial, threaded in runs:
    np.testing.assert_array_equal(threaded.qpos, serial.qpos)


def test_callback_keeps_no_state_between_calls(floating):
  model, data, _ = floating(box_xml(pos=(0, 0, 0.1), timestep=0.005).replace('<option', '<option integrator="RK4"'))
  _step(model, data, 20)
  mujoco.mj_forward(model, data)
  first = data.qacc.copy()
  mujoco.mj_forward(model, data)
  np.testing.assert_array_equal(data.qacc, first)


TRANSITION_FD_ATOL = 1e-3
"""mjd_transitionFD's ∂qvel'/∂qvel against central differences of whole mj_step calls (each rebuilds M)."""


def test_rerunning_the_velocity_stage_adds_the_added_mass_once(floating):
  """mj_forwardSkip and mj_inverseSkip from mjSTAGE_POS run the passive stage again on a mass matrix that the
  position stage did not rebuild; mjd_transitionFD perturbs velocities so. The added mass went in again on
  every such call (M[0] 76 -> 89 -> 102), and the derivatives came out at -20 to 47 for ~1."""
  model, data, _ = floating(box_xml(pos=(0, 0, -0.05), timestep=0.005), ocean=mjfloat.Ocean.calm())
  data.qvel[:] = [0.3, 0.1, -0.2, 0.5, 0.2, 0.1]
  mujoco.mj_forward(model, data)
  mass, qacc = data.M.copy(), data.qacc.copy()
  for _ in range(3):
    mujoco.mj_forwardSkip(model, data, mujoco.mjtStage.mjSTAGE_POS, 0)
    np.testing.assert_array_equal(data.M, mass)
    np.testing.assert_array_equal(data.qacc, qacc)
  mujoco.mj_inverse(model, data)
  inverse = data.qfrc_inverse.copy()
  mujoco.mj_inverseSkip(model, data, mujoco.mjtStage.mjSTAGE_POS, 0)
  np.testing.assert_allclose(data.qfrc_inverse, inverse, atol=1e-9)
  a = np.zeros((2 * model.nv, 2 * model.nv))
  mujoco.mjd_transitionFD(model, data, 1e-6, 1, a, None, None, None)
  by_step = np.zeros((model.nv, model.nv))
  for i in range(model.nv):
    ends = []
    for sign in (1.0, -1.0):
      probe = copy.copy(data)
      probe.qvel[i] += sign * 1e-6
      mujoco.mj_step(model, probe)
      ends.append(probe.qvel.copy())
    by_step[:, i] = (ends[0] - ends[1]) / 2e-6
  np.testing.assert_allclose(a[model.nv:, model.nv:], by_step, atol=TRANSITION_FD_ATOL)


def test_a_copied_data_rerun_from_the_velocity_stage_takes_the_added_mass_once(floating):
  """A copy of an MjData carries its mass matrix with the added mass in; rerun from mjSTAGE_POS, the hook had
  no record of that copy and added it again (heave M 292 -> 464, qacc 37% off), as after mj_copyData into
  an MjData stepped before. It now rebuilds the rigid matrix before adding the added mass."""
  model, data, _ = floating(box_xml(pos=(0, 0, -2.0), timestep=0.002), ocean=mjfloat.Ocean.calm())
  for _ in range(20):
    mujoco.mj_step(model, data)
  mujoco.mj_forward(model, data)
  mass, qacc = data.M.copy(), data.qacc.copy()
  probe = copy.copy(data)
  mujoco.mj_forwardSkip(model, probe, mujoco.mjtStage.mjSTAGE_POS, 0)
  np.testing.assert_array_equal(probe.M, mass)
  np.testing.assert_array_equal(probe.qacc, qacc)
  used = mujoco.MjData(model)
  for _ in range(5):
    mujoco.mj_step(model, used)
  mujoco.mj_copyData(used, model, data)
  mujoco.mj_forwardSkip(model, used, mujoco.mjtStage.mjSTAGE_POS, 0)
  np.testing.assert_array_equal(used.qacc, qacc)


def test_floating_trees_do_not_sleep_while_hydro_is_attached():
  """With island sleeping on, a box on calm water fell asleep 4 mm above its draft, frozen there, and its
  sleeping tree's mass matrix, which MuJoCo no longer rebuilt, took the added mass again on every step
  (heave 197 -> 6e5 kg). Floating trees are kept awake while attached; detach restores their policy."""
  xml = box_xml(pos=(0, 0, 0.1), timestep=0.002).replace('viscosity="0"/>', 'viscosity="0"><flag sleep="enable"/></option>')
  model = mjfloat.compile_model(xml)
  policy = model.tree_sleep_policy.copy()
  with mjfloat.Hydro(model, ocean=mjfloat.Ocean.calm()).attach():
    data = mujoco.MjData(model)
    for _ in range(int(6.0 / model.opt.timestep)):
      mujoco.mj_step(model, data)
    assert np.all(data.tree_asleep < 0)
    fresh = copy.copy(data)
    mujoco.mj_forward(model, fresh)
    np.testing.assert_allclose(data.M, fresh.M, rtol=1e-4, atol=1e-4 * np.abs(fresh.M).max())
  np.testing.assert_array_equal(model.tree_sleep_policy, policy)


def test_two_models_with_hydro_in_one_process(floating):
  ma, da, _ = floating(box_xml((0.5, 0.5, 0.2), 300.0, pos=(0, 0, 0.2)))
  mb, db, _ = floating(box_xml((0.3,), 700.0, pos=(0, 0, 0.3), shape="sphere"))
  for _ in range(300):
    mujoco.mj_step(ma, da)
    mujoco.mj_step(mb, db)
  alone = {}
  for xml, key in ((box_xml((0.5, 0.5, 0.2), 300.0, pos=(0, 0, 0.2)), "a"),
                   (box_xml((0.3,), 700.0, pos=(0, 0, 0.3), shape="sphere"), "b")):
    m = mjfloat.compile_model(xml)
    with mjfloat.Hydro(m, seed=0).attach():
      d = mujoco.MjData(m)
      _step(m, d, 300)
      alone[key] = d.qpos.copy()
  np.testing.assert_array_equal(da.qpos, alone["a"])
  np.testing.assert_array_equal(db.qpos, alone["b"])


def test_detach_restores_and_chains_the_previous_c_callback():
  calls = []
  previous = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)(lambda m, d: calls.append(m))
  mujoco.set_mjcb_passive(previous)
  try:
    model = mujoco.MjModel.from_xml_string(box_xml(pos=(0, 0, 0.1)))
    hydro = mjfloat.Hydro(model).attach()
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data)
    assert calls and hydro.wrench(data)[1, 2] > 0
    hydro.detach()
    assert mujoco.get_mjcb_passive() is previous
  finally:
    mujoco.set_mjcb_passive(None)
  assert mujoco.get_mjcb_passive() is None


def test_a_c_callback_set_after_attach_is_chained_by_the_next_attach_and_kept_on_detach():
  """Another library's C callback, set after the first attach, replaced the trampoline: the next model's
  attach() then added no force, and the last detach() put back the callback from before the first attach,
  erasing that library's."""
  calls = []
  other = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)(lambda m, d: calls.append(m))
  first = mujoco.MjModel.from_xml_string(box_xml(pos=(0, 0, 0.1)))
  second = mujoco.MjModel.from_xml_string(box_xml(pos=(0, 0, 0.1)))
  hydro_first = mjfloat.Hydro(first).attach()
  try:
    mujoco.set_mjcb_passive(other)
    data_first = mujoco.MjData(first)
    mujoco.mj_forward(first, data_first)
    with pytest.raises(ValueError, match=r"mjfloat's passive callback is no longer installed: another library "
                                         r"replaced it"):
      hydro_first.wrench(data_first)
    with pytest.warns(UserWarning, match=r"another passive callback replaced mjfloat's since its first attach"):
      hydro_second = mjfloat.Hydro(second).attach()
    data = mujoco.MjData(second)
    mujoco.mj_forward(second, data)
    assert calls and hydro_second.wrench(data)[1, 2] > 0 and data.qfrc_passive[2] > 0
    hydro_second.detach()
    hydro_first.detach()
    assert mujoco.get_mjcb_passive() is other
  finally:
    hydro_first.detach()
    mujoco.set_mjcb_passive(None)


def test_a_failed_evaluation_reads_as_no_force_and_is_not_retried_until_the_model_changes(floating):
  """A rebuild that fails (here a box edited to zero size) adds no force; ``wrench`` and ``flags`` say so,
  where ``wrench`` showed the last good step's buoyancy. The rebuild, seconds for a large model, is tried
  again only once the model changes again."""
  model, data, hydro = floating(box_xml(pos=(0, 0, 0.1)))
  mujoco.mj_forward(model, data)
  size = model.geom_size[0].copy()
  model.geom_size[0, 0] = 0.0
  with pytest.warns(RuntimeWarning, match=r"hydro callback failed and adds no force: .*geom 'hull': a box of size "
                                          r"\[0\.0, 0\.5, 0\.2\] m encloses no volume"):
    mujoco.mj_forward(model, data)
  assert hydro.flags(data) == forces.FLAG_CALLBACK_FAILED and np.all(hydro.wrench(data) == 0.0)
  assert data.qfrc_passive[2] == 0.0
  rebuilds = []
  original = hydro.rebuild
  hydro.rebuild = lambda: (rebuilds.append(1), original())
  _step(model, data, 5)
  assert not rebuilds and hydro.flags(data) == forces.FLAG_CALLBACK_FAILED
  model.geom_size[0] = size
  mujoco.mj_forward(model, data)
  assert rebuilds == [1] and hydro.flags(data) == 0 and hydro.wrench(data)[1, 2] > 0


def test_wrench_of_a_copied_model_or_with_the_passive_stage_disabled_says_why_there_is_no_force(floating):
  """A copy of an attached MjModel has no hydro, and a model whose springs and dampers are both disabled after
  attach() skips the callback: ``wrench`` says so, where it told the user to call mj_forward."""
  model, data, hydro = floating(box_xml(pos=(0, 0, 0.1)))
  copied = copy.copy(model)
  data_copy = mujoco.MjData(copied)
  mujoco.mj_forward(copied, data_copy)
  with pytest.raises(ValueError, match=r"this MjData is of another MjModel than the one hydro is attached to"):
    hydro.wrench(data_copy)
  model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_SPRING | mujoco.mjtDisableBit.mjDSBL_DAMPER
  mujoco.mj_forward(model, data)
  with pytest.raises(ValueError, match=r"disable both springs and dampers, so MuJoCo skips the passive stage"):
    hydro.wrench(data)


def test_an_attached_hydro_refuses_pickling_with_a_reason(floating):
  import pickle  # noqa: PLC0415

  model, _, hydro = floating(box_xml(pos=(0, 0, 0.1)))
  with pytest.raises(TypeError, match=r"an attached Hydro cannot be pickled .*detach\(\) it first"):
    pickle.dumps(hydro)


def test_with_hydro_attaches_on_the_cpu_path_and_detaches_on_exit():
  model = mujoco.MjModel.from_xml_string(box_xml(pos=(0, 0, 0.1)))
  with mjfloat.Hydro(model) as hydro:
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data)
    assert hydro.wrench(data)[1, 2] > 0
  assert mujoco.get_mjcb_passive() is None
  with pytest.raises(ValueError, match="not attached on the CPU path"):
    hydro.wrench(data)


def test_attaching_twice_to_one_model_raises(floating):
  model, _, _ = floating(box_xml())
  with pytest.raises(ValueError, match=r"already has a Hydro attached.*mjfloat\.detach\(model\)"):
    mjfloat.Hydro(model).attach()


def test_a_with_block_leaves_an_earlier_attachment_attached():
  """``with hydro:`` inside an attachment made earlier detaches nothing on exit; ``with hydro.attach():``
  detaches its own attachment, also written over several lines (the attachment leaked before)."""
  model = mjfloat.compile_model(box_xml(pos=(0, 0, 0.1)))
  data = mujoco.MjData(model)
  hydro = mjfloat.Hydro(model).attach()
  try:
    with hydro:
      mujoco.mj_forward(model, data)
    mujoco.mj_forward(model, data)
    assert data.qfrc_passive[2] > 0
  finally:
    hydro.detach()
  with hydro.attach():
    mujoco.mj_forward(model, data)
  mujoco.mj_forward(model, data)
  assert data.qfrc_passive[2] == 0 and mujoco.get_mjcb_passive() is None
  with mjfloat.Hydro(model, points=50,
                     seed=1).attach():  # a with statement over several lines detaches its own attachment too
    mujoco.mj_forward(model, data)
  assert mujoco.get_mjcb_passive() is None


def test_a_hydro_dropped_while_attached_can_be_detached_by_model():
  """A notebook rebuilds its Hydro with new settings and loses the old object: mjfloat.detach(model)."""
  model = mjfloat.compile_model(box_xml(pos=(0, 0, 0.1)))
  mjfloat.Hydro(model, points=50).attach()
  with pytest.raises(ValueError, match="already has a Hydro attached"):
    mjfloat.Hydro(model).attach()
  assert mjfloat.detach(model).option.points == 50
  assert mjfloat.detach(model) is None
  with mjfloat.Hydro(model).attach():
    pass


def test_disabling_springs_and_dampers_which_skips_the_passive_callback_is_refused():
  model = mjfloat.compile_model(box_xml().replace("<option ", '<option><flag spring="disable" damper="disable"/>'
                                                  '</option><option '))
  with pytest.raises(ValueError, match=r"disables both springs and dampers.*skips the passive stage"):
    mjfloat.Hydro(model).attach()


def test_gravity_tilted_after_attach_warns(floating):
  """Once for gravity tilted, and once more for gravity pointing up, which leaves no buoyancy at all (it had
  gone silent after a tilted gravity's warning)."""
  model, data, hydro = floating(box_xml(), ocean=mjfloat.Ocean.calm())
  model.opt.gravity[:] = [1.0, 0.0, -9.8]
  with pytest.warns(RuntimeWarning, match=r"opt\.gravity is \[1\.0, 0\.0, -9\.8\], not along -z"):
    mujoco.mj_step(model, data)
  model.opt.gravity[:] = [0.0, 0.0, 9.8]
  with pytest.warns(RuntimeWarning, match=r"\[0\.0, 0\.0, 9\.8\], not along -z.*pointing up: no buoyancy"):
    mujoco.mj_step(model, data)
  assert hydro.wrench(data)[1, 2] == pytest.approx(0.0, abs=1.0)  # the box at rest: drag only


def test_exception_inside_the_callback_is_reported_not_fatal(floating, monkeypatch):
  model, data, hydro = floating(box_xml(pos=(0, 0, 0.1)))
  hook = hydro._cpu_hook

  def broken(*args):
    raise RuntimeError("boom")

  monkeypatch.setattr(hook, "_evaluate", broken)
  with pytest.warns(RuntimeWarning, match="hydro callback failed.*boom"):
    mujoco.mj_step(model, data)
  mujoco.mj_step(model, data)
  assert hook.errors == 2 and isinstance(hook.last_error, RuntimeError)


def test_nan_state_adds_no_force_and_raises_a_flag(floating):
  model, data, hydro = floating(box_xml(pos=(0, 0, 0.1)))
  data.qvel[0] = np.nan
  with pytest.warns(RuntimeWarning, match="non-finite state"):
    mujoco.mj_forward(model, data)
  assert hydro.flags(data) & forces.FLAG_NAN_STATE
  assert np.all(hydro.wrench(data) == 0.0)
  assert np.all(np.isfinite(data.qfrc_passive))  # the zero wrench times the NaN Jacobian put NaN there
  data.qvel[:] = 0.0
  mujoco.mj_forward(model, data)
  assert hydro.flags(data) == 0 and hydro.wrench(data)[1, 2] > 0


@pytest.mark.parametrize("added_mass", [True, False])
def test_light_foam_block_is_stable_at_10ms(floating, added_mass):
  """20 kg/m³ foam thrown into the water at 14 m/s, dt = 10 ms. Explicit drag would overshoot and fling
  it away faster than it came (seen: 60 m/s); the implicit drag keeps it stable, with or without added mass."""
  model, data, hydro = floating(box_xml((0.5, 0.5, 0.5), 20.0, pos=(0, 0, 0.3), timestep=0.01), points=500,
                                added_mass=added_mass)
  data.qvel[:3] = [8.0, 0.0, -12.0]
  entry_speed = np.linalg.norm(data.qvel)
  speeds = []
  for _ in range(1000):
    mujoco.mj_step(model, data)
    speeds.append(np.linalg.norm(data.qvel))
  assert np.all(np.isfinite(data.qpos)) and hydro.flags(data) == 0
  assert max(speeds) < entry_speed and np.mean(speeds[-100:]) < 0.5
  assert data.qpos[2] == pytest.approx(0.5 - 1.0 * 20.0 / 1025.0, abs=0.01)  # floats at its Archimedes draft


def test_lifejacket_wearer_is_stable_at_10ms(models_dir):
  model = mujoco.MjModel.from_xml_path(str(models_dir / "swimmer.xml"))
  model.opt.timestep = 0.01
  with mjfloat.Hydro(model, ocean=mjfloat.Ocean.fft(wind_speed=8.0, resolution=64, size=128.0)).attach():
    data = mujoco.MjData(model)
    data.qvel[:3] = [0.0, 0.0, -3.0]  # jumps in
    for _ in range(1000):
      mujoco.mj_step(model, data)
    assert np.all(np.isfinite(data.qpos)) and np.abs(data.qvel).max() < 20.0
    assert abs(data.xipos[1, 2]) < 1.0


def test_replacing_the_ocean_takes_effect_at_the_next_step(floating):
  model, data, hydro = floating(box_xml((0.5, 0.5, 0.2), 500.0, pos=(0, 0, 0.0)))
  mujoco.mj_forward(model, data)
  calm = hydro.wrench(data)[1, 2]
  hydro.ocean = mjfloat.Ocean.calm(level=0.1)
  mujoco.mj_forward(model, data)
  raised = hydro.wrench(data)[1, 2]
  assert raised == pytest.approx(calm + 1025.0 * 9.81 * 1.0 * 1.0 * 0.1, rel=1e-4)  # 0.1 m more of a 1×1 m box


SOLVER_AGREEMENT_M = 1e-3
"""Position of a box pushed into a wall after 1.5 s, PGS against Newton (m): without added mass they agree
to 1e-4; with the inverse constraint inertia from before the hook added its mass, PGS was centimetres off."""


def test_pgs_sees_the_added_mass_as_newton_does(floating):
  wall = '<geom type="box" size="0.1 5 5" pos="1.0 0 0"/>'
  final = {}
  for solver in ("Newton", "PGS"):
    xml = box_xml((0.5, 0.5, 0.2), 410.0, extra=wall).replace('viscosity="0"', f'viscosity="0" solver="{solver}"')
    model, data, hydro = floating(xml, points=300)
    data.qvel[0] = 1.0
    _step(model, data, 750)
    final[solver] = data.qpos[0]
    hydro.detach()
  assert final["PGS"] == pytest.approx(final["Newton"], abs=SOLVER_AGREEMENT_M)
