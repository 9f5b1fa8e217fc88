"""Shared test setup: every Warp kernel runs on Warp's CPU device, so the suite runs without a GPU."""

import ctypes.util
import os

if ctypes.util.find_library("OSMesa"):  # headless rendering here; GPU machines without it leave GL alone
  os.environ.setdefault("MUJOCO_GL", "osmesa")

import warp as wp

wp.config.log_level = wp.LOG_WARNING  # no module-load chatter (wp.config.quiet is a no-op in Warp 1.19)
wp.init()
wp.set_device("cpu")

import mujoco
import pytest

import mjfloat


def box_xml(size=(0.5, 0.5, 0.2), density=500.0, pos=(0.0, 0.0, 0.0), timestep=0.002, shape="box", extra=""):
  """A single free body with one primitive geom; ``size`` in MuJoCo's convention for ``shape``."""
  s = " ".join(str(v) for v in size)
  p = " ".join(str(v) for v in pos)
  return f"""<mujoco><option timestep="{timestep}" density="0" viscosity="0"/>
  <worldbody><body name="float" pos="{p}"><freejoint/>
  <geom name="hull" type="{shape}" size="{s}" density="{density}"/></body>{extra}</worldbody></mujoco>"""


@pytest.fixture
def floating():
  """Factory: (model, data, hydro) for inline XML or a path, compiled by ``mjfloat.compile_model`` and
  attached on the CPU path, detached at teardown."""
  made = []

  def make(xml_or_path, **hydro_kwargs):
    model = mjfloat.compile_model(xml_or_path)  # as mjfloat.load compiles: couplings of added mass kept
    hydro_kwargs.setdefault("seed", 0)
    hydro = mjfloat.Hydro(model, **hydro_kwargs).attach()
    made.append(hydro)
    return model, mujoco.MjData(model), hydro

  yield make
  for hydro in made:
    hydro.detach()


@pytest.fixture
def computed_snapshots(monkeypatch):
  """A one-element list that counts the FFT snapshots host-driven refreshes compute from now on."""
  from mjfloat import ocean

  computed = [0]
  plan = ocean._FFTDeviceState.host_plan

  def counting(self, j, clock):
    pair, work = plan(self, j, clock)
    computed[0] += len(work)
    return pair, work

  monkeypatch.setattr(ocean._FFTDeviceState, "host_plan", counting)
  return computed


@pytest.fixture
def models_dir():
  from pathlib import Path

  return Path(__file__).resolve().parent.parent / "models"
