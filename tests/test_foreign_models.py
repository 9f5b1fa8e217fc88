"""Models written without mjfloat in mind (dm_control's suite) float as they are, or fail with an error that
says what to do."""

import mujoco
import numpy as np
import pytest

import mjfloat

STEPS = 100
"""Steps of each model on calm water: enough to move every body off its initial state."""


def _physics(domain: str):
  suite = pytest.importorskip("dm_control.suite")
  task = next(t for d, t in suite.ALL_TASKS if d == domain)
  return suite.load(domain, task).physics


@pytest.mark.parametrize("domain", ["humanoid", "humanoid_CMU", "cheetah", "fish", "walker", "quadruped", "swimmer"])
def test_dm_control_models_float_with_every_geom_by_default(domain):
  model = _physics(domain).model.ptr
  model.opt.density = model.opt.viscosity = 0.0  # the fish has MuJoCo's fluid model on
  # Water 0.5 m over the floor, so that the models standing on it have bodies in the sea.
  ocean = mjfloat.Ocean.fft(wind_speed=8.0, resolution=64, size=64.0, level=0.5)
  with mjfloat.Hydro(model, ocean=ocean).attach() as hydro:
    data = mujoco.MjData(model)
    wettest = 0.0
    for _ in range(STEPS):
      mujoco.mj_step(model, data)
      wettest = max(wettest, float(hydro.submerged(data).max()))
    assert np.all(np.isfinite(data.qpos)) and hydro.flags(data) == 0
    assert wettest > 0.0  # some body was in the water


def test_dm_control_dog_names_its_colliding_groups_when_a_visual_mesh_is_not_closed():
  """The dog's visual meshes (contype = conaffinity = 0) are not closed; its colliding geoms float."""
  model = _physics("dog").model.ptr
  colliding = sorted({int(model.geom_group[g]) for g in range(model.ngeom)
                      if model.geom_bodyid[g] != 0 and (model.geom_contype[g] or model.geom_conaffinity[g])})
  listed = " ".join(map(str, colliding))
  in_python = ", ".join(map(str, colliding))
  with pytest.raises(ValueError, match=rf"geom '\w+': .*this geom floats because the model names no floating "
                                       rf"geoms.*mjfloat/groups\" data=\"{listed}\".*groups=\[{in_python}\]"):
    mjfloat.Hydro(model)
  assert len(mjfloat.Hydro(model, groups=colliding).bodies) > 1  # and doing what it says works
