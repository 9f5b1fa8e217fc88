"""CPU path benchmark (one core): hydro callback cost per body, and the fleet's real-time factor.

  python benchmarks/bench_cpu.py [--quick]
"""

import argparse
import time

import mujoco
import numpy as np
import warp as wp

import mjfloat
from mjfloat import ocean as ocean_mod
from common import boxes_xml, load, make_ocean, numpy_ifft2_time, report
from scenes import CPU_SCENES


ROUNDS = 5
"""Times each configuration is timed, in turn with the others; each keeps its fastest (noise only adds)."""


def step_time(model, steps: int) -> float:
  """Seconds per mj_step over ``steps`` steps, from the model's initial state after 20 warm-up steps (the first
  call with hydro records its CPU graph)."""
  data = mujoco.MjData(model)
  for _ in range(20):
    mujoco.mj_step(model, data)
  t0 = time.perf_counter()
  for _ in range(steps):
    mujoco.mj_step(model, data)
  return (time.perf_counter() - t0) / steps


def per_body(points: int, ocean_spec: dict, steps: int):
  """(per-body µs, fixed per-call µs): the hydro time of 1 and of 10 bodies (the bare MuJoCo step
  subtracted), from the four configurations timed in turn, ``ROUNDS`` times, each taking its fastest round:
  on this noisy VM, timing them one after the other let a slow spell land on one configuration only. Each
  timed run gets a fresh ocean, so that none reuses the FFT snapshots of an earlier run over the same times."""
  setups = []
  for n in (1, 10):
    model = mjfloat.compile_model(boxes_xml(n))
    setups.append((n, model, mjfloat.Hydro(model, ocean=make_ocean(ocean_spec), points=points)))
  best: dict = {}
  for _ in range(ROUNDS):
    for n, model, hydro in setups:
      for with_hydro in (False, True):
        if with_hydro:
          hydro.ocean = make_ocean(ocean_spec)
          hydro.attach()
        t = step_time(model, steps)
        if with_hydro:
          hydro.detach()
        best[n, with_hydro] = min(best.get((n, with_hydro), np.inf), t)
  cost = {n: best[n, True] - best[n, False] for n in (1, 10)}
  body = (cost[10] - cost[1]) / 9
  return 1e6 * body, 1e6 * (cost[1] - body)


def fleet_rtf(spec: dict, seconds: float) -> tuple[float, int]:
  """The fleet's real-time factor over ``seconds`` simulated from its initial state: the best of ``ROUNDS``
  runs (noise only slows a run), each on a fresh ocean, and the number of floating bodies."""
  model = load(spec["mjcf"])
  model.opt.timestep = spec["timestep"]
  with mjfloat.Hydro(model, ocean=make_ocean(spec["ocean"])).attach() as hydro:
    best = 0.0
    for _ in range(ROUNDS):
      hydro.ocean = make_ocean(spec["ocean"])
      data = mujoco.MjData(model)
      mujoco.mj_step(model, data)
      t0 = time.perf_counter()
      for _ in range(int(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)
      best = max(best, seconds / (time.perf_counter() - t0))
    return best, len(hydro.bodies)


def staggered_envs(spec: dict, steps: int) -> dict:
  """ms per environment step of ``spec["envs"]`` MjData whose clocks are ``stagger`` s apart, stepped in turn,
  against one MjData alone; with the snapshot cache and with two slots only (each FFT ocean built afresh)."""
  model = load(spec["mjcf"])
  envs, cache = spec["envs"], ocean_mod.SNAPSHOT_CACHE_BYTES
  configs = {"1_env": (1, cache), f"{envs}_staggered": (envs, cache),
             f"{envs}_staggered_two_slots": (envs, 2 * 24 * spec["ocean"]["resolution"] ** 2)}
  best: dict = {}
  try:
    for _ in range(ROUNDS):
      for name, (count, cache_bytes) in configs.items():
        ocean_mod.SNAPSHOT_CACHE_BYTES = cache_bytes
        with mjfloat.Hydro(model, ocean=make_ocean(spec["ocean"])).attach():
          datas = [mujoco.MjData(model) for _ in range(count)]
          for i, d in enumerate(datas):
            d.time = i * spec["stagger"]
            mujoco.mj_step(model, d)  # records the CPU graph, computes the first snapshots
          t0 = time.perf_counter()
          for _ in range(steps):
            for d in datas:
              mujoco.mj_step(model, d)
          best[name] = min(best.get(name, np.inf), (time.perf_counter() - t0) / (steps * count))
  finally:
    ocean_mod.SNAPSHOT_CACHE_BYTES = cache
  return {name: 1e3 * t for name, t in best.items()}


def main():
  ap = argparse.ArgumentParser(description=__doc__)
  ap.add_argument("--quick", action="store_true")
  args = ap.parse_args()
  wp.config.log_level = wp.LOG_WARNING  # no module-load chatter (wp.config.quiet is a no-op in Warp 1.19)
  print("# CPU path benchmark (Warp CPU device, one core)")
  report("machine", "numpy_ifft2_3x256_reference_ms", 1e3 * numpy_ifft2_time(256), "ms")
  for name, label in (("boxes_calm", "boxes_calm"), ("boxes", "boxes_fft")):
    spec = CPU_SCENES[name]
    for points in spec["points"]:
      body_us, fixed_us = per_body(points, spec["ocean"], 50 if args.quick else 400)
      report(label, f"hydro_us_per_body_{points}pts", body_us, "us")
      report(label, f"hydro_fixed_us_per_call_{points}pts", fixed_us, "us")
  rtf, nbody = fleet_rtf(CPU_SCENES["fleet"], 1.0 if args.quick else 5.0)
  report("fleet", f"realtime_factor_{nbody}_bodies_dt5ms", rtf)
  spec = CPU_SCENES["envs"]
  for name, ms in staggered_envs(spec, 25 if args.quick else 200).items():
    report("boat_envs", f"ms_per_env_step_{name}", ms, "ms")


if __name__ == "__main__":
  main()
