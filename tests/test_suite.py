"""Contract tests of ``mjfloat.suite`` over every task, after dm_control's ``suite_test``: specs, reward and
discount ranges, determinism, rendering, time limits, bad input, and the Hydro's lifetime with the Physics."""

import math
import os

import dm_env
import numpy as np
import pytest
from dm_env import specs

import mjfloat
from mjfloat import suite
from mjfloat.cpu import _registry
from mjfloat.suite import base, common

FAST = {"points": 60, "resolution": 64}
"""Few hydro points and a small FFT grid keep the tests short."""
STEPS = 8
"""Control steps per contract check."""
SHORT_LIMIT = 0.5
"""A short time limit, s, for the time-limit test."""
RENDER_SIZE = 64
CAMERAS = ("overview", "track")
"""Every domain names these cameras."""

TASKS = pytest.mark.parametrize("domain,task", suite.ALL_TASKS)


def _load(domain, task, seed=0, **kwargs):
  return suite.load(domain, task, task_kwargs={"random": seed, **FAST, **kwargs})


def _random_actions(env, n, seed=0):
  spec = env.action_spec()
  rng = np.random.default_rng(seed)
  return [rng.uniform(spec.minimum, spec.maximum, spec.shape) for _ in range(n)]


def _check_observation(observation, observation_spec):
  assert set(observation) == set(observation_spec)
  for name, spec in observation_spec.items():
    value = observation[name]
    spec.validate(value)
    assert np.all(np.isfinite(value)), name


def test_all_tasks_listed():
  assert len(suite.ALL_TASKS) >= 5
  for pair in [("boat", "station_keeping"), ("boat", "waypoint"), ("buoy", "stabilise"), ("swimmer", "airway"),
               ("submarine", "depth_hold")]:
    assert pair in suite.ALL_TASKS
  assert set(suite.TASKS_BY_DOMAIN) == {d for d, _ in suite.ALL_TASKS}


@TASKS
def test_contract(domain, task):
  """Observations match their spec, rewards and discounts lie in [0, 1], and bodies float."""
  with _load(domain, task) as env:
    observation_spec = env.observation_spec()
    action_spec = env.action_spec()
    assert isinstance(action_spec, specs.BoundedArray)
    ts = env.reset()
    assert ts.step_type == dm_env.StepType.FIRST and ts.reward is None and ts.discount is None
    _check_observation(ts.observation, observation_spec)
    for action in _random_actions(env, STEPS):
      ts = env.step(action)
      _check_observation(ts.observation, observation_spec)
      assert 0.0 <= ts.reward <= 1.0
      assert 0.0 <= ts.discount <= 1.0
    physics = env.physics
    assert physics.hydro.model is physics.model.ptr
    assert physics.model.ptr._address in _registry
    wrench = physics.hydro.wrench(physics.data.ptr)
    assert np.abs(wrench[:, 2]).max() > 0.0  # the water carries something
  assert physics.model.ptr._address not in _registry  # close() detached the hook


@TASKS
def test_deterministic_under_seed(domain, task):
  """Two environments with one seed, stepped in turn in one process, give identical observations; another
  seed gives another episode (another sea and start)."""
  a, b, c = _load(domain, task, seed=3), _load(domain, task, seed=3), _load(domain, task, seed=4)
  try:
    ta, tb, tc = a.reset(), b.reset(), c.reset()
    assert a.task.ocean.option.seed == b.task.ocean.option.seed != c.task.ocean.option.seed
    for action in _random_actions(a, STEPS, seed=5):
      ta, tb, tc = a.step(action), b.step(action), c.step(action)
      for name in ta.observation:
        np.testing.assert_array_equal(ta.observation[name], tb.observation[name], err_msg=name)
      assert ta.reward == tb.reward
    assert any(not np.array_equal(ta.observation[k], tc.observation[k]) for k in ta.observation)
  finally:
    for env in (a, b, c):
      env.close()


@pytest.mark.skipif(not os.environ.get("MUJOCO_GL") and not os.environ.get("DISPLAY"),
                    reason="no headless GL backend (conftest sets MUJOCO_GL=osmesa where OSMesa is installed)")
@TASKS
def test_render_named_cameras(domain, task):
  with _load(domain, task) as env:
    env.reset()
    env.step(_random_actions(env, 1)[0])
    for camera in CAMERAS:
      pixels = env.physics.render(height=RENDER_SIZE, width=RENDER_SIZE, camera_id=camera)
      assert pixels.shape == (RENDER_SIZE, RENDER_SIZE, 3) and pixels.dtype == np.uint8
      assert pixels.std() > 0  # not a blank frame


@TASKS
def test_time_limit(domain, task):
  with suite.load(domain, task, task_kwargs={"random": 0, **FAST},
                  environment_kwargs={"time_limit": SHORT_LIMIT}) as env:
    expected = int(round(SHORT_LIMIT / env.control_timestep()))
    for _ in range(2):  # two episodes: the limit holds after an automatic reset too
      ts = env.reset()
      steps = 0
      while not ts.last():
        ts = env.step(np.zeros(env.action_spec().shape))
        steps += 1
        assert steps <= expected
      assert steps == expected
      assert ts.discount == 1.0
      assert math.isclose(env.physics.time(), SHORT_LIMIT, abs_tol=env.physics.timestep())


def test_visualize_reward():
  with suite.load("boat", "station_keeping", task_kwargs={"random": 0, **FAST}, visualize_reward=True) as env:
    env.reset()
    ts = env.step(np.zeros(2))
    rgba = env.physics.named.model.mat_rgba
    blend = ts.reward**4
    np.testing.assert_allclose(rgba["self"], blend * rgba["self_highlight"] + (1 - blend) * rgba["self_default"])


def test_flat_observation():
  with suite.load("buoy", "stabilise", task_kwargs={"random": 0, **FAST},
                 environment_kwargs={"flat_observation": True}) as env:
    ts = env.reset()
    assert list(ts.observation) == ["observations"] and ts.observation["observations"].ndim == 1


# -- sea state -----------------------------------------------------------------------------------------------


def test_sea_state_from_task_kwargs():
  with _load("boat", "station_keeping", hs=(0.4, 0.6), wind_direction=90.0) as env:
    seas = []
    for _ in range(3):
      env.reset()
      ocean = env.task.ocean
      assert ocean.kind == mjfloat.OceanKind.FFT and ocean.option.wind_direction == 90.0
      assert 0.3 < ocean.hs < 0.7
      seas.append((ocean.option.seed, ocean.wind_speed))
      assert env.physics.hydro.ocean is ocean  # the stepped model's Hydro sees this episode's sea
    assert len(set(seas)) == 3  # a new sea every episode


def test_calm_and_fixed_sea():
  with _load("buoy", "stabilise", calm=True) as env:
    env.reset()
    assert env.task.ocean.kind == mjfloat.OceanKind.CALM
    assert env.task.sea_observation().tolist() == [0.0, 0.0, 0.0]
  with _load("buoy", "stabilise", hs=1.0, random_sea=False, ocean_seed=7) as env:
    env.reset()
    first = env.task.ocean
    env.reset()
    assert env.task.ocean is first and first.option.seed == 7 and first.option.wind_direction == 0.0


def test_sea_state_changes_the_water():
  with _load("boat", "station_keeping", hs=1.0) as env:
    env.reset()
    xy = np.array([[0.0, 0.0], [5.0, 3.0], [-7.0, 2.0]])
    heights = env.physics.water_height(xy)
    assert np.abs(heights).max() > 0.01


def test_water_queries_and_body_frame():
  with _load("buoy", "stabilise", calm=True) as env:
    env.reset()
    physics = env.physics
    np.testing.assert_array_equal(physics.water_height([[0.0, 0.0], [3.0, -2.0]]), [0.0, 0.0])
    np.testing.assert_array_equal(physics.water_velocity([[0.0, 0.0, -1.0]]), [[0.0, 0.0, 0.0]])
    body = physics.model.id2name(1, "body")
    xmat = physics.named.data.xmat[body].reshape(3, 3)
    np.testing.assert_allclose(physics.to_body_frame(body, xmat[:, 0]), [1.0, 0.0, 0.0], atol=1e-12)


def test_detach_and_attach_hydro_switch_the_water_off_and_on():
  with _load("buoy", "stabilise", calm=True) as env:
    env.reset()
    physics = env.physics
    address = physics.model.ptr._address
    physics.forward()
    floating = physics.data.qfrc_passive.copy()
    physics.detach_hydro()
    assert address not in _registry
    physics.forward()
    assert not np.allclose(physics.data.qfrc_passive, floating)
    with pytest.raises(ValueError, match=r"not attached on the CPU path: call hydro.attach\(\) first"):
      physics.hydro.wrench(physics.data.ptr)
    physics.attach_hydro()
    assert address in _registry
    physics.forward()
    np.testing.assert_array_equal(physics.data.qfrc_passive, floating)  # same state: the same points


# -- bad input ------------------------------------------------------------------------------------------------


def test_unknown_domain():
  with pytest.raises(ValueError, match=r"unknown domain 'yacht'.*boat.*buoy.*submarine.*swimmer"):
    suite.load("yacht", "station_keeping")


def test_unknown_task():
  with pytest.raises(ValueError, match=r"unknown task 'sail' in domain 'boat'.*station_keeping.*waypoint"):
    suite.load("boat", "sail")


def test_unknown_keyword():
  with pytest.raises(ValueError, match=r"unknown keyword\(s\) \['wave_height'\].*valid:.*'hs'.*wind_speed"):
    suite.load("boat", "station_keeping", task_kwargs={"wave_height": 1.0})


@pytest.mark.parametrize("kwargs,match", [
  ({"hs": -1.0}, r"'hs' must lie in"),
  ({"hs": (2.0, 1.0)}, r"'hs' must be a number or a \(low, high\) pair"),
  ({"hs": "big"}, r"'hs' must be a number or a \(low, high\) pair"),
  ({"hs": 1.0, "wind_speed": 8.0}, r"either 'hs' or 'wind_speed'"),
  ({"calm": True, "hs": 1.0}, r"'calm' sea takes no"),
  ({"random_sea": False, "hs": (0.5, 1.0)}, r"random_sea=False needs fixed values"),
  ({"ocean_seed": -3}, r"'ocean_seed' must be an int"),
  ({"resolution": 100}, r"'resolution' must be a power of two in \[64, 1024\], got 100"),
  ({"resolution": 16}, r"'resolution' must be a power of two in \[64, 1024\], got 16"),  # it failed at reset
  ({"calm": "False"}, r"'calm' must be True or False \(or 1 or 0\), got 'False'"),  # read as True: a calm sea
  ({"random_sea": 0.0}, r"'random_sea' must be True or False \(or 1 or 0\), got 0.0"),  # as Hydro's flags
  ({"size": (10.0, 200.0)}, r"'size' must be a number, got \(10\.0, 200\.0\)"),  # took the low end
  ({"time_limit": float("nan")}, r"time_limit must be a positive number of seconds"),  # episodes never ended
])
def test_bad_sea_state(kwargs, match):
  with pytest.raises(ValueError, match=match):
    suite.load("buoy", "stabilise", task_kwargs=kwargs)


def test_sea_state_rejects_unknown_keys():
  with pytest.raises(ValueError, match=r"unknown sea-state keyword\(s\) \['swell'\]; valid: \[.*'calm'.*'hs'"):
    base.SeaState(swell=2.0)


# -- Hydro lifetime -------------------------------------------------------------------------------------------


def test_several_environments_and_close():
  envs = [_load(d, t) for d, t in suite.ALL_TASKS]
  try:
    addresses = {env.physics.model.ptr._address for env in envs}
    assert len(addresses) == len(envs) and addresses <= set(_registry)
    for env in envs:
      env.reset()
      env.step(np.zeros(env.action_spec().shape))
  finally:
    for env in envs:
      env.close()
  assert not addresses & set(_registry)
  # A closed environment may be reset: the episode attaches the Hydro again.
  env = envs[0]
  env.reset()
  assert env.physics.model.ptr._address in _registry
  env.close()
  with envs[1] as env:  # dm_env's context manager closes too
    env.reset()
  assert envs[1].physics.model.ptr._address not in _registry


def test_reload_rebinds_hydro_to_the_new_model():
  with _load("boat", "station_keeping", hs=0.5) as env:
    env.reset()
    physics = env.physics
    old_model = physics.model.ptr
    xml, assets = common.read_model("boat.xml"), common.ASSETS
    physics.reload_from_xml_string(xml, assets)
    new_model = physics.model.ptr
    assert new_model is not old_model
    assert old_model._address not in _registry and new_model._address in _registry
    assert physics.hydro.model is new_model
    env.reset()  # the environment keeps working on the reloaded model, with its sea
    assert physics.hydro.ocean is env.task.ocean
    for _ in range(20):
      env.step(np.zeros(2))
    z = physics.named.data.xipos["boat"][2]
    assert -1.0 < z < 0.5  # floats: without hydro it would have fallen ~2 m in 2 s


def test_a_shared_copy_keeps_floating_after_the_original_env_is_collected():
  """A planner's physics.copy(share_model=True) lost its water when the env it came from was collected: the
  env's finaliser detached the Hydro that the copy still stepped."""
  import gc  # noqa: PLC0415

  env = suite.load("buoy", "stabilise", task_kwargs={"random": 0, "calm": True, "points": 60})
  env.reset()
  planner = env.physics.copy(share_model=True)
  del env
  gc.collect()
  assert planner.model.ptr._address in _registry
  planner.detach_hydro()  # it does not own the Hydro: explicit detaching is the original's
  del planner
  gc.collect()


def test_copy_shares_or_owns_hydro():
  with _load("buoy", "stabilise") as env:
    env.reset()
    physics = env.physics
    shared = physics.copy(share_model=True)
    assert shared.hydro is physics.hydro
    shared.detach_hydro()  # does not own it: the original stays attached
    assert physics.model.ptr._address in _registry
    owned = physics.copy(share_model=False)
    try:
      assert owned.hydro is not physics.hydro and owned.hydro.model is owned.model.ptr
      assert owned.model.ptr._address in _registry
      assert owned.ocean is physics.ocean
      # The copy continues the same trajectory as the original.
      for _ in range(10):
        physics.step()
        owned.step()
      np.testing.assert_allclose(owned.data.qpos, physics.data.qpos, atol=1e-9)
    finally:
      owned.free()
    assert owned.hydro.model._address not in _registry


# -- task mechanics -------------------------------------------------------------------------------------------


def test_waypoints_advance_in_order():
  with _load("boat", "waypoint", n_waypoints=3, calm=True) as env:
    env.reset()
    task, physics = env.task, env.physics
    assert task.index == 0
    np.testing.assert_allclose(physics.named.data.mocap_pos["target"][:2], task.waypoints[0])
    rewards_seen = []
    for k in range(3):
      physics.named.data.qpos["root"][:2] = task.waypoints[task.index]  # put the boat on the current waypoint
      physics.named.data.qvel["root"][:] = 0.0
      physics.forward()
      ts = env.step(np.zeros(2))
      rewards_seen.append(ts.reward)
      assert task.index == min(k + 1, 2)
      assert ts.observation["progress"][0] == pytest.approx(task.index / 3)
    np.testing.assert_allclose(physics.named.data.mocap_pos["target"][:2], task.waypoints[2])
    assert rewards_seen[-1] == pytest.approx(1.0, abs=1e-3)  # at the last waypoint: (2 + 1)/3
    assert rewards_seen == sorted(rewards_seen)


def test_waypoint_count_is_checked():
  with pytest.raises(ValueError, match="n_waypoints must be an int >= 1"):
    _load("boat", "waypoint", n_waypoints=0)
  with pytest.raises(ValueError, match=r"unknown keyword\(s\) \['n_waypoints'\] for task boat/station_keeping"):
    _load("boat", "station_keeping", n_waypoints=3)


def test_buoy_mass_rights_a_heeled_spar():
  """Holding the moving mass on the high side of a heeled spar rights it faster than leaving it centred."""
  tilts = {}
  for policy in ("centre", "high_side"):
    with _load("buoy", "stabilise", calm=True, seed=1) as env:
      ts = env.reset()
      for _ in range(20):
        up = ts.observation["up"][:2]
        action = np.zeros(2) if policy == "centre" else np.clip(20 * up, -1, 1)
        ts = env.step(action)
      tilts[policy] = env.physics.tilt()
  assert tilts["high_side"] < tilts["centre"]


def test_swimmer_reward_follows_the_mouth():
  with _load("swimmer", "airway", calm=True) as env:
    env.reset()
    physics = env.physics
    for _ in range(40):
      ts = env.step(np.zeros(env.action_spec().shape))
    clearance = ts.observation["mouth_clearance"][0]
    assert clearance == pytest.approx(physics.named.data.site_xpos["mouth"][2])  # calm water: surface at z = 0
    physics.named.data.qpos["root"][2] -= 2.0  # push the whole body under
    physics.forward()
    assert env.task.get_reward(physics) < 0.1


def test_collected_environment_detaches_unless_its_physics_lives_on():
  import gc

  env = _load("buoy", "stabilise")
  env.reset()
  address = env.physics.model.ptr._address
  del env
  gc.collect()
  assert address not in _registry
  physics = _load("buoy", "stabilise").physics  # the environment is gone at once, its physics is not
  gc.collect()
  assert physics.model.ptr._address in _registry
  z0 = physics.named.data.xipos["buoy"][2]
  physics.step(50)
  assert abs(physics.named.data.xipos["buoy"][2] - z0) < 0.2  # still floats
  address = physics.model.ptr._address
  del physics
  gc.collect()
  assert address not in _registry
