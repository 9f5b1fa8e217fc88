"""Submarine domain: a neutrally buoyant 8 m submarine with ``thrust``, ``dive_planes`` and ``rudder``.

Tasks:
  depth_hold: reach and hold a target depth, level, under the waves.
"""

from __future__ import annotations

import collections
import math

import numpy as np
from dm_control.utils import containers, rewards

from mjfloat.suite import base, common

SUITE = containers.TaggedTasks()

DEFAULT_TIME_LIMIT = 40.0
CONTROL_TIMESTEP = 0.1
HS_RANGE = (0.5, 2.0)
"""Default range of the significant wave height, m."""
START_DEPTH = (4.0, 8.0)
"""Depth of the hull axis at the start, m."""
TARGET_OFFSET = (1.5, 4.0)
"""The target is this much deeper or shallower than the start, m ..."""
TARGET_DEPTH = (3.0, 12.0)
"""... and within this range of depths, m."""
DEPTH_TOLERANCE = 0.3
"""Within this depth error (m) the depth term is full."""
DEPTH_MARGIN = 3.0
LEVEL_ANGLE = math.radians(10.0)
"""Pitch below this counts as level."""
LEVEL_MARGIN = math.radians(30.0)


def get_model_and_assets():
  return common.read_model("submarine.xml"), common.ASSETS


@SUITE.add("benchmarking")
def depth_hold(**kwargs):
  """Hold a target depth (keywords: ``time_limit``, ``random``, ``environment_kwargs``, the sea-state
  keywords of ``base.SEA_KEYS`` and ``points``/``hydro_seed``)."""
  _, sea_kwargs, hydro_kwargs = base.split_kwargs(kwargs, {}, "submarine", "depth_hold")
  physics = Physics.from_xml_string(*get_model_and_assets(), **hydro_kwargs)
  task = DepthHold(sea=base.SeaState(hs_range=HS_RANGE, **sea_kwargs), random=kwargs.get("random"))
  return base.make_environment(physics, task, kwargs.get("time_limit", DEFAULT_TIME_LIMIT), CONTROL_TIMESTEP,
                               kwargs.get("environment_kwargs"))


class Physics(base.WaterPhysics):

  def depth(self) -> float:
    """Depth of the centre of mass below the mean water level, m."""
    return float(-self.named.data.xipos["submarine"][2])

  def target_depth(self) -> float:
    return float(-self.named.data.mocap_pos["target"][2])

  def pitch(self) -> float:
    """Nose-up angle of the hull axis, rad."""
    x = self.named.data.xmat["submarine"].reshape(3, 3)[:, 0]
    return float(math.asin(np.clip(x[2], -1.0, 1.0)))

  def orientation(self) -> np.ndarray:
    """World components of the hull's x (forward) and z (up) axes."""
    m = self.named.data.xmat["submarine"].reshape(3, 3)
    return np.concatenate([m[:, 0], m[:, 2]])

  def body_velocity(self) -> np.ndarray:
    return np.concatenate([self.named.data.sensordata["velocity"], self.named.data.sensordata["gyro"]])


class DepthHold(base.WaterTask):
  """Reward: closeness to the target depth, times (1 + level)/2, times a small effort term."""

  def initialize_state(self, physics: Physics):
    qpos = physics.named.data.qpos["root"]
    start = self.random.uniform(*START_DEPTH)
    qpos[:3] = [0.0, 0.0, -start]
    qpos[3:] = base.quat_yaw(self.random.uniform(-math.pi, math.pi))
    physics.named.data.qvel["root"][:] = 0.0
    offset = self.random.uniform(*TARGET_OFFSET) * self.random.choice([-1.0, 1.0])
    target = start + offset
    if not TARGET_DEPTH[0] <= target <= TARGET_DEPTH[1]:
      target = start - offset
    physics.named.data.mocap_pos["target"] = [0.0, 0.0, -target]

  def after_step(self, physics: Physics):
    # The depth marker follows the submarine horizontally.
    physics.named.data.mocap_pos["target"][:2] = physics.named.data.xipos["submarine"][:2]
    super().after_step(physics)

  def get_observation(self, physics: Physics):
    obs = collections.OrderedDict()
    obs["depth_error"] = np.array([physics.depth() - physics.target_depth()])
    obs["depth"] = np.array([physics.depth()])
    obs["orientation"] = physics.orientation()
    obs["velocity"] = physics.body_velocity()
    obs["sea"] = self.sea_observation()
    return obs

  def get_reward(self, physics: Physics):
    depth = rewards.tolerance(physics.depth() - physics.target_depth(), bounds=(-DEPTH_TOLERANCE, DEPTH_TOLERANCE),
                              margin=DEPTH_MARGIN, value_at_margin=0.1, sigmoid="gaussian")
    level = rewards.tolerance(physics.pitch(), bounds=(-LEVEL_ANGLE, LEVEL_ANGLE), margin=LEVEL_MARGIN,
                              value_at_margin=0.1, sigmoid="gaussian")
    return float(depth * (1.0 + level) / 2.0 * base.small_control(physics))
