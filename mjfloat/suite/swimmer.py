"""Swimmer domain: an articulated human (19 hinge motors) wearing a foam lifejacket, in waves.

Tasks:
  airway: keep the mouth above the water, from a random roll (often face-down) and a random posture.
"""

from __future__ import annotations

import collections
import math

import numpy as np
from dm_control.utils import containers, rewards

from mjfloat.suite import base, common

SUITE = containers.TaggedTasks()

DEFAULT_TIME_LIMIT = 20.0
CONTROL_TIMESTEP = 0.025
HS_RANGE = (0.2, 0.6)
"""Default range of the significant wave height, m."""
CLEARANCE = 0.05
"""Mouth height above the local water surface (m) from which the reward is full."""
CLEARANCE_MARGIN = 0.1
"""Below it the reward falls (Gaussian) to 0.1 over this depth, m."""
POSTURE_SPREAD = 0.25
"""The start posture draws each hinge within this fraction of its range around zero."""
DESIGN_HEIGHT = -0.0300
"""Height of the torso frame in the model's floating pose, m."""


def get_model_and_assets():
  return common.read_model("swimmer.xml"), common.ASSETS


@SUITE.add("benchmarking")
def airway(**kwargs):
  """Keep the mouth above the water (keywords: ``time_limit``, ``random``, ``environment_kwargs``, the
  sea-state keywords of ``base.SEA_KEYS`` and ``points``/``hydro_seed``)."""
  _, sea_kwargs, hydro_kwargs = base.split_kwargs(kwargs, {}, "swimmer", "airway")
  physics = Physics.from_xml_string(*get_model_and_assets(), **hydro_kwargs)
  task = Airway(sea=base.SeaState(hs_range=HS_RANGE, **sea_kwargs), random=kwargs.get("random"))
  return base.make_environment(physics, task, kwargs.get("time_limit", DEFAULT_TIME_LIMIT), CONTROL_TIMESTEP,
                               kwargs.get("environment_kwargs"))


class Physics(base.WaterPhysics):

  def mouth_clearance(self) -> float:
    """Height of the mouth above the water surface over it, m (negative: under water)."""
    mouth = self.named.data.site_xpos["mouth"]
    return float(mouth[2] - self.water_height(mouth[:2])[0])

  def torso_orientation(self) -> np.ndarray:
    return self.named.data.xmat["torso"].copy()

  def body_velocity(self) -> np.ndarray:
    return np.concatenate([self.named.data.sensordata["velocity"], self.named.data.sensordata["gyro"]])


class Airway(base.WaterTask):
  """Reward 1 while the mouth clears the water by ``CLEARANCE``, falling as it sinks, times a small effort
  term."""

  def initialize_state(self, physics: Physics):
    d = physics.named.data
    prone = np.array([math.sqrt(0.5), 0.0, math.sqrt(0.5), 0.0])  # the model's pose: lying face-down
    roll = self.random.uniform(-math.pi, math.pi)  # about the body's long axis (torso z)
    q_roll = np.array([math.cos(roll / 2), 0.0, 0.0, math.sin(roll / 2)])
    quat = base.quat_mul(base.quat_yaw(self.random.uniform(-math.pi, math.pi)), base.quat_mul(prone, q_roll))
    d.qpos["root"][:3] = [0.0, 0.0, DESIGN_HEIGHT + float(physics.water_height([[0.0, 0.0]])[0])]
    d.qpos["root"][3:] = quat
    d.qvel["root"][:] = 0.0
    model = physics.model
    for j in range(model.njnt):
      if model.jnt_type[j] != 3:
        continue
      lo, hi = model.jnt_range[j]
      value = self.random.uniform(POSTURE_SPREAD * lo, POSTURE_SPREAD * hi)
      d.qpos[model.jnt_qposadr[j]] = np.clip(value, lo, hi)

  def get_observation(self, physics: Physics):
    obs = collections.OrderedDict()
    hinge = physics.model.jnt_type == 3
    obs["joint_angles"] = physics.data.qpos[physics.model.jnt_qposadr[hinge]].copy()
    obs["joint_velocities"] = physics.data.qvel[physics.model.jnt_dofadr[hinge]].copy()
    obs["torso_orientation"] = physics.torso_orientation()
    obs["mouth_clearance"] = np.array([physics.mouth_clearance()])
    obs["velocity"] = physics.body_velocity()
    obs["sea"] = self.sea_observation()
    return obs

  def get_reward(self, physics: Physics):
    airway = rewards.tolerance(physics.mouth_clearance(), bounds=(CLEARANCE, float("inf")),
                               margin=CLEARANCE_MARGIN, value_at_margin=0.1, sigmoid="gaussian")
    return float(airway * base.small_control(physics))
