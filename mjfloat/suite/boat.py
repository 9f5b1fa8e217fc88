"""Boat domain: a 6 m displacement boat with a propeller (``thrust``) and a stern side force (``rudder``).

Tasks:
  station_keeping: hold position over a target while the waves push the boat about.
  waypoint: visit a sequence of waypoints in order, then hold position at the last one.
"""

from __future__ import annotations

import collections
import math

import numpy as np
from dm_control.utils import containers, rewards

from mjfloat.suite import base, common

SUITE = containers.TaggedTasks()

DEFAULT_TIME_LIMIT = 30.0
WAYPOINT_TIME_LIMIT = 60.0
CONTROL_TIMESTEP = 0.1
HS_RANGE = (0.25, 1.0)
"""Default range of the significant wave height, m."""

TARGET_RADIUS = 1.0
"""Inside this distance of the target (m) the station-keeping reward is full."""
TARGET_MARGIN = 5.0
"""Beyond the radius the reward falls (Gaussian) to 0.1 over this distance, m."""
START_DISTANCE = (2.0, 6.0)
"""Distance of the target from the boat's start, m."""

WAYPOINT_RADIUS = 2.0
"""A waypoint counts as reached inside this distance, m."""
WAYPOINT_MARGIN = 15.0
WAYPOINT_LEG = (8.0, 15.0)
"""Length of each leg, m."""
WAYPOINT_TURN = math.radians(75.0)
"""Largest change of course between legs."""
N_WAYPOINTS = 4

TASK_KEYS = {"n_waypoints": "waypoints per episode (waypoint task)"}


def get_model_and_assets():
  """The model's XML string and its assets."""
  return common.read_model("boat.xml"), common.ASSETS


def _make(task_cls, task_name, time_limit, kwargs):
  task_kwargs, sea_kwargs, hydro_kwargs = base.split_kwargs(kwargs, TASK_KEYS if task_cls is Waypoint else {},
                                                            "boat", task_name)
  sea = base.SeaState(hs_range=HS_RANGE, **sea_kwargs)
  physics = Physics.from_xml_string(*get_model_and_assets(), **hydro_kwargs)
  task = task_cls(sea=sea, random=kwargs.get("random"), **task_kwargs)
  return base.make_environment(physics, task, kwargs.get("time_limit", time_limit), CONTROL_TIMESTEP,
                               kwargs.get("environment_kwargs"))


@SUITE.add("benchmarking")
def station_keeping(**kwargs):
  """Keep the boat within a metre of a target in waves (keywords: ``time_limit``, ``random``,
  ``environment_kwargs``, the sea-state keywords of ``base.SEA_KEYS`` and ``points``/``hydro_seed``)."""
  return _make(StationKeeping, "station_keeping", DEFAULT_TIME_LIMIT, kwargs)


@SUITE.add("benchmarking")
def waypoint(**kwargs):
  """Visit ``n_waypoints`` waypoints in order, then hold station at the last one."""
  return _make(Waypoint, "waypoint", WAYPOINT_TIME_LIMIT, kwargs)


class Physics(base.WaterPhysics):
  """The boat's physics, with the quantities its tasks use."""

  def boat_xy(self) -> np.ndarray:
    return self.named.data.xipos["boat"][:2].copy()

  def target_xy(self, name: str = "target") -> np.ndarray:
    return self.named.data.mocap_pos[name][:2].copy()

  def in_boat_frame(self, xy_world) -> np.ndarray:
    """A horizontal world point, relative to the boat, in the boat's heading frame (x forward, y port), m."""
    d = np.asarray(xy_world, float) - self.boat_xy()
    c, s = math.cos(self.yaw("boat")), math.sin(self.yaw("boat"))
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])

  def target_distance(self, name: str = "target") -> float:
    return float(np.linalg.norm(self.target_xy(name) - self.boat_xy()))

  def heading(self) -> np.ndarray:
    yaw = self.yaw("boat")
    return np.array([math.cos(yaw), math.sin(yaw)])

  def tilt(self) -> np.ndarray:
    """x and y world components of the boat's up axis (zero when level)."""
    return self.named.data.xmat["boat"].reshape(3, 3)[:2, 2].copy()

  def body_velocity(self) -> np.ndarray:
    """Linear (m/s, boat frame) and angular (rad/s) velocity from the sensors."""
    return np.concatenate([self.named.data.sensordata["velocity"], self.named.data.sensordata["gyro"]])

  def place_boat(self, xy, yaw: float):
    """Puts the boat level at its design draft on the water under ``xy``, heading ``yaw``, at rest."""
    qpos = self.named.data.qpos["root"]
    qpos[:2] = xy
    qpos[2] = float(self.water_height(xy)[0])
    qpos[3:] = base.quat_yaw(yaw)
    self.named.data.qvel["root"][:] = 0.0


class _BoatTask(base.WaterTask):

  def _common_observations(self, physics: Physics, obs: dict):
    obs["heading"] = physics.heading()
    obs["tilt"] = physics.tilt()
    obs["velocity"] = physics.body_velocity()
    obs["sea"] = self.sea_observation()
    return obs


class StationKeeping(_BoatTask):
  """Hold the boat over a target: reward 1 within ``TARGET_RADIUS``, falling with the distance, times a
  small effort term."""

  def initialize_state(self, physics: Physics):
    yaw = self.random.uniform(-math.pi, math.pi)
    physics.place_boat([0.0, 0.0], yaw)
    r = self.random.uniform(*START_DISTANCE)
    a = self.random.uniform(-math.pi, math.pi)
    physics.named.data.mocap_pos["target"] = [r * math.cos(a), r * math.sin(a), 0.0]

  def get_observation(self, physics: Physics):
    obs = collections.OrderedDict()
    obs["target"] = physics.in_boat_frame(physics.target_xy())
    return self._common_observations(physics, obs)

  def get_reward(self, physics: Physics):
    near = rewards.tolerance(physics.target_distance(), bounds=(0.0, TARGET_RADIUS), margin=TARGET_MARGIN,
                             value_at_margin=0.1, sigmoid="gaussian")
    return float(near * base.small_control(physics))


class Waypoint(_BoatTask):
  """Visit waypoints in order. Reward (k + near)/N with k waypoints reached and ``near`` the closeness to
  the current one; after the last is reached, the boat must stay there."""

  def __init__(self, sea, random=None, n_waypoints: int = N_WAYPOINTS):
    super().__init__(sea, random=random)
    if isinstance(n_waypoints, (bool, np.bool_)) or not isinstance(n_waypoints, (int, np.integer)) or n_waypoints < 1:
      raise ValueError(f"n_waypoints must be an int >= 1, got {n_waypoints!r}")
    self.n_waypoints = int(n_waypoints)
    self.waypoints = np.zeros((n_waypoints, 2))
    self.index = 0

  def initialize_state(self, physics: Physics):
    yaw = self.random.uniform(-math.pi, math.pi)
    physics.place_boat([0.0, 0.0], yaw)
    p, course = np.zeros(2), yaw + self.random.uniform(-WAYPOINT_TURN, WAYPOINT_TURN)
    for i in range(self.n_waypoints):
      leg = self.random.uniform(*WAYPOINT_LEG)
      p = p + leg * np.array([math.cos(course), math.sin(course)])
      self.waypoints[i] = p
      course += self.random.uniform(-WAYPOINT_TURN, WAYPOINT_TURN)
    self.index = 0
    self._show(physics)

  def _show(self, physics: Physics):
    physics.named.data.mocap_pos["target"] = [*self.waypoints[self.index], 0.0]
    nxt = min(self.index + 1, self.n_waypoints - 1)
    z = 0.0 if nxt != self.index else -50.0  # hide the next marker at the last waypoint
    physics.named.data.mocap_pos["next_target"] = [*self.waypoints[nxt], z]

  def after_step(self, physics: Physics):
    if self.index < self.n_waypoints - 1 and physics.target_distance() < WAYPOINT_RADIUS:
      self.index += 1
      self._show(physics)
    super().after_step(physics)

  def get_observation(self, physics: Physics):
    obs = collections.OrderedDict()
    obs["target"] = physics.in_boat_frame(self.waypoints[self.index])
    obs["next_target"] = physics.in_boat_frame(self.waypoints[min(self.index + 1, self.n_waypoints - 1)])
    obs["progress"] = np.array([self.index / self.n_waypoints])
    return self._common_observations(physics, obs)

  def get_reward(self, physics: Physics):
    near = rewards.tolerance(physics.target_distance(), bounds=(0.0, WAYPOINT_RADIUS), margin=WAYPOINT_MARGIN,
                             value_at_margin=0.1, sigmoid="gaussian")
    return float((self.index + near) / self.n_waypoints)
