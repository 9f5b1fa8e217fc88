"""Prints the measured value behind each physics validation in tests/ (README's validation table):

  python benchmarks/validation_report.py [--quick]
"""

import argparse
import math
import sys
from pathlib import Path

import mujoco
import numpy as np
import warp as wp

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
import conftest  # noqa: E402
import test_hydrostatics as hs  # noqa: E402
import test_radiation as radiation  # noqa: E402

import mjfloat  # noqa: E402
from common import report  # noqa: E402


def floating(xml, **kw):
  model = mjfloat.compile_model(xml)
  kw.setdefault("seed", 0)
  hydro = mjfloat.Hydro(model, **kw).attach()
  return model, mujoco.MjData(model), hydro


def main():
  ap = argparse.ArgumentParser(description=__doc__)
  ap.add_argument("--quick", action="store_true")
  args = ap.parse_args()
  wp.config.log_level = wp.LOG_WARNING  # no module-load chatter (wp.config.quiet is a no-op in Warp 1.19)
  worst = 0.0
  for shape, (size, bottom, draft_of) in hs.SHAPES.items():
    for rho in (250.0, 500.0, 750.0):
      d = draft_of(rho)
      model, data, h = floating(conftest.box_xml(size, rho, pos=(0, 0, bottom - d - 0.01), timestep=0.005, shape=shape),
                                points=500)
      q = hs._run(model, data, 20.0)
      worst = max(worst, abs((bottom - q[-2000:, 2].mean()) / d - 1))
      h.detach()
  report("archimedes", "worst_draft_error_pct", 100 * worst, "%")
  model, data, h = hs._barge(floating, 0.002, heave=0.01)[:3]
  a33 = hs._added(h, data, "trans", 2)
  expected = 2 * math.pi * math.sqrt((model.body_mass[1] + a33) / (hs.RHO * hs.G * 8.0))
  heave = hs._periods(hs._run(model, data, 8.0)[:, 2], 0.002)
  h.detach()
  report("heave_period", "error_pct", 100 * (heave / expected - 1), "%")
  periods = {dt: hs._roll_period(floating, dt) for dt in (0.001, 0.002, 0.005, 0.01)}
  report("roll_period", "error_pct", 100 * (periods[0.002][0] / periods[0.002][1] - 1), "%")
  vals = [p[0] for p in periods.values()]
  report("roll_period", "spread_over_dt_pct", 100 * (max(vals) / min(vals) - 1), "%")
  zeta, expected, period, expected_period = radiation.heave_decay_against_haskind()
  report("heave_decay", "zeta", zeta)
  report("heave_decay", "zeta_error_pct", 100 * (zeta / expected - 1), "%")
  report("heave_decay", "damped_period_error_pct", 100 * (period / expected_period - 1), "%")
  zeta, expected = radiation.roll_decay_against_haskind()
  report("roll_decay", "zeta", zeta)
  report("roll_decay", "zeta_error_pct", 100 * (zeta / expected - 1), "%")
  for on in (True, False):
    report("resonant_barge", f"heave_over_amplitude_radiation_{'on' if on else 'off'}",
           radiation.resonant_barge_heave(on))
  ocean = mjfloat.Ocean.gerstner([mjfloat.GerstnerWave(0.3, 50.0, steepness=0.0)])
  draft = hs._sphere_draft(0.25, 300.0)
  model, data, h = floating(conftest.box_xml((0.25,), 300.0, pos=(0, 0, 0.3 + 0.25 - draft), timestep=0.005,
                                             shape="sphere"), points=500, ocean=ocean)
  z = hs._run(model, data, 40.0)[:, 2][4000:]
  h.detach()
  report("wave_following", "heave_amplitude_error_pct", 100 * (0.5 * (z.max() - z.min()) / 0.3 - 1), "%")
  drops = [hs._drop(floating, seed) for seed in range(3)]
  report("drift_after_drop", "worst_m_per_min", max(d[0] for d in drops), "m/min")
  report("drift_after_drop", "worst_settled_tilt_deg", max(d[1] for d in drops), "deg")
  minutes = 1.0 if args.quick else 10.0
  for what in ("box", "boat"):
    if what == "box":
      model, data, h = floating(conftest.box_xml((0.6, 0.6, 0.3), 500.0, pos=(0, 0, 0.02), timestep=0.002),
                                points=500, ocean=mjfloat.Ocean.calm())
    else:
      model = mjfloat.compile_model(Path(__file__).resolve().parent.parent / "models" / "boat.xml")
      model.opt.timestep = 0.002
      h = mjfloat.Hydro(model, ocean=mjfloat.Ocean.calm(), points=500).attach()
      data = mujoco.MjData(model)
    start = data.xipos[1, :2].copy()
    for _ in range(int(minutes * 60 / 0.002)):
      mujoco.mj_step(model, data)
    report(f"drift_{what}", "m_per_min", np.linalg.norm(data.xipos[1, :2] - start) / minutes, "m/min")
    report(f"drift_{what}", "yaw_deg_per_min", abs(math.degrees(math.atan2(data.xmat[1, 3], data.xmat[1, 0]))) / minutes,
           "deg/min")
    h.detach()


if __name__ == "__main__":
  main()
