"""GPU path benchmark: a bare mujoco-warp step against the step with hydro, the hydro stage alone, the ocean
refresh, all captured in CUDA graphs and timed in one run, and the batched rollout helper (``mjfloat.rollout``)
on the same boat, recording its trajectories.

  python benchmarks/bench_gpu.py [--quick] [--device cuda:0] [--nworld 8192 ...] [--points 1000 ...] [--no-rollout]
"""

import argparse

import mujoco
import mujoco_warp as mjw
import numpy as np
import warp as wp

import mjfloat
from common import load, make_ocean, median_time, report
from scenes import GPU_SCENES

GRAPH_STEPS = 20
"""Steps captured per graph launch."""


def graph_time(fn, device) -> float:
  """Seconds per call of ``fn``, replayed GRAPH_STEPS times from one CUDA graph (or eagerly on the CPU)."""
  fn()
  if not device.is_cuda:
    return median_time(lambda: (fn(), wp.synchronize_device(device)), repeats=3)
  with wp.ScopedCapture(device=device) as cap:
    for _ in range(GRAPH_STEPS):
      fn()
  wp.capture_launch(cap.graph)
  wp.synchronize_device(device)
  return median_time(lambda: (wp.capture_launch(cap.graph), wp.synchronize_device(device)), repeats=9) / GRAPH_STEPS


def bench(name: str, spec: dict, nworld: int, points: int, device):
  mjm = load(spec["mjcf"])
  mjd = mujoco.MjData(mjm)
  mujoco.mj_forward(mjm, mjd)
  with wp.ScopedDevice(device):
    m = mjw.put_model(mjm)
    d = mjw.put_data(mjm, mjd, nworld=nworld)
    bare = graph_time(lambda: mjw.step(m, d), device)
    hydro = mjfloat.Hydro(mjm, ocean=make_ocean(spec["ocean"]), points=points)
    hydro.attach(m)
    d = mjw.put_data(mjm, mjd, nworld=nworld)
    with_hydro = graph_time(lambda: mjw.step(m, d), device)
    hook = hydro._hook_for_model(m)
    stage = graph_time(lambda: hook._passive(m, d), device)
    flags = hook.flags(d)
    hydro.detach()
  tag = f"{name}_n{nworld}_p{points}"
  npts = nworld * sum(b.points for b in hydro.bodies)
  report(tag, "bare_step_ms", 1e3 * bare, "ms")
  report(tag, "hydro_step_ms", 1e3 * with_hydro, "ms")
  report(tag, "hydro_overhead_ratio", (with_hydro - bare) / bare)
  report(tag, "hydro_stage_ms", 1e3 * stage, "ms")
  report(tag, "hydro_points_per_s", npts / stage, "points/s")
  report(tag, "world_steps_per_s", nworld / with_hydro, "world-steps/s")
  report(tag, "nan_worlds", int(np.count_nonzero(flags)))


def refresh(device):
  for n in (256, 512):
    ocean = mjfloat.Ocean.fft(wind_speed=12.0, resolution=n, size=float(n))
    st = ocean._state(device)
    st.dirty.assign(np.array([1, 0], np.int32))
    report(f"ocean_refresh_{n}", "ms", 1e3 * graph_time(lambda: ocean._launch_refresh(st), device), "ms")


ROLLOUT_STEPS = 400
"""Steps of the timed rollout (recorded every ``ROLLOUT_RECORD_EVERY``, each stretch one graph launch)."""
ROLLOUT_RECORD_EVERY = 20


def rollout_bench(name: str, spec: dict, nworld: int, points: int, device):
  """World-steps/s of ``mjfloat.rollout`` (with its progress bar), recording qpos: the trajectories that users
  take from it, at the cost of a copy per record. The first, shorter call compiles and captures; the shape
  and flags reported are those of the last timed run."""
  model = load(spec["mjcf"])
  hydro = mjfloat.Hydro(model, ocean=make_ocean(spec["ocean"]), points=points)
  kwargs = dict(record=("qpos",), record_every=ROLLOUT_RECORD_EVERY, devices=[device])
  mjfloat.rollout(model, hydro, nworld=nworld, nstep=ROLLOUT_RECORD_EVERY, **kwargs)
  nstep = ROLLOUT_RECORD_EVERY * 2 if not device.is_cuda else ROLLOUT_STEPS
  runs = []
  seconds = median_time(lambda: runs.append(mjfloat.rollout(model, hydro, nworld=nworld, nstep=nstep, **kwargs)),
                        repeats=3)
  out = runs[-1]
  tag = f"{name}_rollout_n{nworld}_p{points}"
  report(tag, "world_steps_per_s", nworld * nstep / seconds, "world-steps/s")
  print(f"{tag}.trajectory_shape {'x'.join(map(str, out['qpos'].shape))} (records, worlds, nq)", flush=True)
  report(tag, "nan_worlds", int(np.count_nonzero(out["flags"])))


def main():
  ap = argparse.ArgumentParser(description=__doc__)
  ap.add_argument("--quick", action="store_true")
  ap.add_argument("--device", default="cuda:0" if wp.get_cuda_device_count() else "cpu")
  ap.add_argument("--nworld", type=int, nargs="+", help="world counts instead of the scene's (e.g. 8192)")
  ap.add_argument("--points", type=int, nargs="+", help="points per body instead of the scene's (e.g. 1000)")
  ap.add_argument("--no-rollout", action="store_true", help="skip the rollout helper's timing")
  args = ap.parse_args()
  wp.config.log_level = wp.LOG_WARNING  # no module-load chatter (wp.config.quiet is a no-op in Warp 1.19)
  device = wp.get_device(args.device)
  print(f"# GPU path benchmark on {device.name} ({device}); graphs of {GRAPH_STEPS} steps")
  refresh(device)
  for name, spec in GPU_SCENES.items():
    sizes = args.nworld or ((64,) if args.quick or not device.is_cuda else spec["nworld"])
    for nworld in sizes:
      for points in args.points or (spec["points"][:1] if args.quick else spec["points"]):
        bench(name, spec, nworld, points, device)
    if not args.no_rollout:
      rollout_bench(name, spec, 64 if args.quick or not device.is_cuda else 8192, spec["points"][0], device)


if __name__ == "__main__":
  main()
