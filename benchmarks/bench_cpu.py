"""CPU path benchmark (one core): hydro callback cost per body, and the fleet's real-time factor.

  python benchmarks/bench_cpu.py [--quick]
"""

import argparse
import time

import mujoco
import warp as wp

import mjfloat
from common import boxes_xml, load, make_ocean, median_time, report
from scenes import CPU_SCENES


def step_time(model, steps: int) -> float:
  data = mujoco.MjData(model)
  for _ in range(20):
    mujoco.mj_step(model, data)

  def run():
    for _ in range(steps):
      mujoco.mj_step(model, data)

  return median_time(run, repeats=5) / steps


def per_body(points: int, ocean, steps: int):
  """(per-body µs, fixed per-call µs): from 1 and 10 bodies, with the bare MuJoCo step subtracted."""
  times = {}
  for n in (1, 10):
    model = mujoco.MjModel.from_xml_string(boxes_xml(n))
    bare = step_time(model, steps)
    with mjfloat.Hydro(model, ocean=ocean, points=points).attach():
      times[n] = step_time(model, steps) - bare
  body = (times[10] - times[1]) / 9
  return 1e6 * body, 1e6 * (times[1] - body)


def fleet_rtf(spec: dict, seconds: float) -> tuple[float, int]:
  model = load(spec["mjcf"])
  model.opt.timestep = spec["timestep"]
  ocean = make_ocean(spec["ocean"])
  with mjfloat.Hydro(model, ocean=ocean).attach() as hydro:
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data)
    t0 = time.perf_counter()
    for _ in range(int(seconds / model.opt.timestep)):
      mujoco.mj_step(model, data)
    return seconds / (time.perf_counter() - t0), len(hydro.bodies)


def main():
  ap = argparse.ArgumentParser(description=__doc__)
  ap.add_argument("--quick", action="store_true")
  args = ap.parse_args()
  wp.config.log_level = wp.LOG_WARNING  # no module-load chatter (wp.config.quiet is a no-op in Warp 1.19)
  print("# CPU path benchmark (Warp CPU device, one core)")
  spec = CPU_SCENES["boxes"]
  for kind in ("calm", "fft"):
    ocean = make_ocean(spec["ocean"]) if kind == "fft" else mjfloat.Ocean.calm()
    for points in spec["points"]:
      body_us, fixed_us = per_body(points, ocean, 50 if args.quick else 400)
      report(f"boxes_{kind}", f"hydro_us_per_body_{points}pts", body_us, "us")
      report(f"boxes_{kind}", f"hydro_fixed_us_per_call_{points}pts", fixed_us, "us")
  rtf, nbody = fleet_rtf(CPU_SCENES["fleet"], 2.0 if args.quick else 20.0)
  report("fleet", f"realtime_factor_{nbody}_bodies_dt5ms", rtf)


if __name__ == "__main__":
  main()
