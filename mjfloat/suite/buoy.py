"""Buoy domain: a moored spar buoy with an actuated moving mass (two slide joints, ``mass_x``/``mass_y``)
in the top of the spar.

Tasks:
  stabilise: keep the spar upright in waves, starting from a random heel, by moving the mass.
"""

from __future__ import annotations

import collections
import math

import numpy as np
from dm_control.utils import containers, rewards

from mjfloat.suite import base, common

SUITE = containers.TaggedTasks()

DEFAULT_TIME_LIMIT = 20.0
CONTROL_TIMESTEP = 0.05
HS_RANGE = (1.0, 2.5)
"""Default range of the significant wave height, m."""
UPRIGHT_ANGLE = math.radians(2.0)
"""Below this tilt the reward is full."""
TILT_MARGIN = math.radians(15.0)
"""Beyond it the reward falls (Gaussian) to 0.1 over this angle."""
START_TILT = math.radians(8.0)
"""Largest initial heel."""


def get_model_and_assets():
  return common.read_model("buoy.xml"), common.ASSETS


@SUITE.add("benchmarking")
def stabilise(**kwargs):
  """Keep the spar buoy upright (keywords: ``time_limit``, ``random``, ``environment_kwargs``, the
  sea-state keywords of ``base.SEA_KEYS`` and ``points``/``hydro_seed``)."""
  _, sea_kwargs, hydro_kwargs = base.split_kwargs(kwargs, {}, "buoy", "stabilise")
  physics = Physics.from_xml_string(*get_model_and_assets(), **hydro_kwargs)
  task = Stabilise(sea=base.SeaState(hs_range=HS_RANGE, **sea_kwargs), random=kwargs.get("random"))
  return base.make_environment(physics, task, kwargs.get("time_limit", DEFAULT_TIME_LIMIT), CONTROL_TIMESTEP,
                               kwargs.get("environment_kwargs"))


class Physics(base.WaterPhysics):

  def up(self) -> np.ndarray:
    """The spar's axis in world coordinates."""
    return self.named.data.xmat["buoy"].reshape(3, 3)[:, 2].copy()

  def gravity_up(self) -> np.ndarray:
    """The world's up direction in the buoy frame (what an inclinometer on the spar reads)."""
    return self.named.data.xmat["buoy"].reshape(3, 3)[2, :].copy()

  def tilt(self) -> float:
    """Angle of the spar from the vertical, rad."""
    return float(math.acos(np.clip(self.up()[2], -1.0, 1.0)))

  def mass_state(self) -> tuple[np.ndarray, np.ndarray]:
    q = self.named.data.qpos[["mass_x", "mass_y"]].copy()
    v = self.named.data.qvel[["mass_x", "mass_y"]].copy()
    return q, v

  def heave(self) -> float:
    """Height of the design waterline of the spar above the water surface under it, m."""
    xy = self.named.data.xpos["buoy"][:2]
    return float(self.named.data.xpos["buoy"][2] - self.water_height(xy)[0])


class Stabilise(base.WaterTask):
  """Reward 1 for a tilt below ``UPRIGHT_ANGLE``, falling with the tilt, times a small effort term."""

  def initialize_state(self, physics: Physics):
    tilt = self.random.uniform(0.0, START_TILT)
    azimuth = self.random.uniform(-math.pi, math.pi)
    axis = np.array([-math.sin(azimuth), math.cos(azimuth), 0.0])
    quat = np.concatenate([[math.cos(tilt / 2)], math.sin(tilt / 2) * axis])
    qpos = physics.named.data.qpos["root"]
    qpos[:3] = [0.0, 0.0, float(physics.water_height([[0.0, 0.0]])[0])]
    qpos[3:] = base.quat_mul(quat, base.quat_yaw(self.random.uniform(-math.pi, math.pi)))
    physics.named.data.qvel["root"][:] = 0.0

  def get_observation(self, physics: Physics):
    obs = collections.OrderedDict()
    q, v = physics.mass_state()
    obs["up"] = physics.gravity_up()
    obs["angular_velocity"] = physics.named.data.sensordata["gyro"].copy()
    obs["mass_position"] = q
    obs["mass_velocity"] = v
    obs["heave"] = np.array([physics.heave()])
    obs["sea"] = self.sea_observation()
    return obs

  def get_reward(self, physics: Physics):
    upright = rewards.tolerance(physics.tilt(), bounds=(0.0, UPRIGHT_ANGLE), margin=TILT_MARGIN,
                                value_at_margin=0.1, sigmoid="gaussian")
    return float(upright * base.small_control(physics))
