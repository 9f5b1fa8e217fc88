"""Where the CPU hook's time goes: each hydro kernel's time per step on one scene, one core, in one run.

  python benchmarks/profile_cpu.py [--scene fleet|boxes|envs] [--steps 200]

Each kernel is captured alone into a Warp CPU graph, as the hook captures all five, and replayed; the
kernels it skips read the workspace that a full evaluation left, so each one sees a real step's inputs. The
FFT refresh is timed apart, per snapshot and per step at the ocean's rate.
"""

import argparse
import contextlib
import time

import mujoco
import warp as wp

import mjfloat
from common import load, make_ocean, numpy_ifft2_time, report
from scenes import CPU_SCENES

WARMUP_STEPS = 50
"""Steps before timing: the hook records its graph, and the bodies settle into the sea."""


@contextlib.contextmanager
def launches_through(wrap):
  """Within the block, ``wp.launch`` and ``wp.launch_tiled`` are ``wrap(original)``."""
  originals = wp.launch, wp.launch_tiled
  wp.launch, wp.launch_tiled = wrap(originals[0]), wrap(originals[1])
  try:
    yield
  finally:
    wp.launch, wp.launch_tiled = originals


def only_kernel(key: str):
  """Within the block, only the kernel named ``key`` is launched."""
  return launches_through(lambda launch: lambda kernel, *args, **kwargs: (
    launch(kernel, *args, **kwargs) if kernel.key == key else None))


def kernel_keys(launch) -> list[str]:
  """The kernels one hydro evaluation launches, in order."""
  keys = []

  def spy(launcher):
    def run(kernel, *args, **kwargs):
      keys.append(kernel.key)
      return launcher(kernel, *args, **kwargs)
    return run

  with launches_through(spy):
    launch()
  return keys


def replay_time(graph, steps: int) -> float:
  t0 = time.perf_counter()
  for _ in range(steps):
    wp.capture_launch(graph)
  return (time.perf_counter() - t0) / steps


def main():
  ap = argparse.ArgumentParser(description=__doc__)
  ap.add_argument("--scene", default="fleet", choices=sorted(CPU_SCENES))
  ap.add_argument("--steps", type=int, default=200)
  args = ap.parse_args()
  wp.config.log_level = wp.LOG_WARNING
  spec = CPU_SCENES[args.scene]
  model = load(spec["mjcf"])
  model.opt.timestep = spec.get("timestep", model.opt.timestep)
  data = mujoco.MjData(model)
  with mjfloat.Hydro(model, ocean=make_ocean(spec["ocean"])).attach() as hydro:
    for _ in range(WARMUP_STEPS):
      mujoco.mj_step(model, data)
    hook = hydro._cpu_hook
    launch = hook.launcher()
    print(f"# CPU hook by kernel: {args.scene}, {len(hydro.bodies)} bodies, {sum(b.points for b in hydro.bodies)} points, "
          f"{sum(b.triangles for b in hydro.bodies)} triangles, {args.steps} replays each, one core")
    report("machine", "numpy_ifft2_3x256_reference_ms", 1e3 * numpy_ifft2_time(256), "ms")
    total = 0.0
    for key in kernel_keys(launch):
      with only_kernel(key), wp.ScopedCapture(device=hook.device) as capture:
        launch()
      seconds = replay_time(capture.graph, args.steps)
      total += seconds
      report(args.scene, f"{key}_us", 1e6 * seconds, "us")
    report(args.scene, "kernels_us", 1e6 * total, "us")
    ocean = hydro.ocean
    if ocean.kind == mjfloat.ocean.OceanKind.FFT:
      t = [float(data.time)]

      def fresh_snapshot():
        t[0] += ocean.option.ocean_dt
        ocean.refresh(t[0], hook.device, clock="profile")

      t0 = time.perf_counter()
      for _ in range(20):
        fresh_snapshot()
      snapshot = (time.perf_counter() - t0) / 20
      report(args.scene, "fft_snapshot_us", 1e6 * snapshot, "us")
      report(args.scene, "fft_refresh_us_per_step", 1e6 * snapshot * model.opt.timestep / ocean.option.ocean_dt, "us")
    steps = args.steps
    t0 = time.perf_counter()
    for _ in range(steps):
      mujoco.mj_step(model, data)
    report(args.scene, "step_with_hydro_us", 1e6 * (time.perf_counter() - t0) / steps, "us")
  t0 = time.perf_counter()
  for _ in range(steps):
    mujoco.mj_step(model, data)
  report(args.scene, "bare_step_us", 1e6 * (time.perf_counter() - t0) / steps, "us")


if __name__ == "__main__":
  main()
