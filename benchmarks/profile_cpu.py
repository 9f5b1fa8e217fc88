"""Where the CPU hook's time goes: each hydro kernel's time per step on one scene, one core, in one run.

  python benchmarks/profile_cpu.py [--scene fleet|boxes|envs] [--steps 200]
  python benchmarks/profile_cpu.py --lines point_forces_kernel [--seconds 8]

Each kernel is captured alone into a Warp CPU graph, as the hook captures all five, and replayed; the
kernels it skips read the workspace that a full evaluation left, so each one sees a real step's inputs. The
FFT refresh is timed apart, per snapshot and per step at the ocean's rate.

``--lines KERNEL`` profiles one kernel by source line instead: the forces module is built with a line table
(clang's ``-debug-info-kind=line-tables-only`` added to the module's own compiler flags, so the same code),
its graph replayed under ``perf record -e cpu-clock``, each sample's address mapped by ``addr2line -i`` to the
generated C++ and from there, through the ``<L n>`` comment that Warp writes above each statement, to the
Python line. It prints the kernel's time per replay, to compare with the timed build's. A sample in an inlined
Warp builtin counts for the statement that calls it, and so may code of an inlined ``wp.func``: a large share
at a call's line is not by itself the call's cost. (Until session 16 the line-table build replaced the forces
module's flags with Warp's defaults: its ocean query went out of line and copied the 1072-byte ``OceanData``
per point, which the timed build does not; a calm-water point kernel ran 461 against 218 µs.) Needs ``perf``
(linux-perf) and ``addr2line`` (binutils).
"""

import argparse
import collections
import contextlib
import ctypes
import os
import re
import shutil
import signal
import subprocess
import time

import mujoco
import warp as wp

import mjfloat
from mjfloat import forces
from common import load, make_ocean, numpy_ifft2_time, report
from scenes import CPU_SCENES

WARMUP_STEPS = 50
"""Steps before timing: the hook records its graph, and the bodies settle into the sea."""

LINE_TABLE_FLAG = "-debug-info-kind=line-tables-only"
"""Clang frontend flag that adds a line table to Warp's CPU build without changing its code."""

PERF_HZ = 4000
"""perf's sampling rate, samples per second."""

TOP_LINES = 40
"""Source lines listed by ``--lines``."""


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


REPLAY_BLOCK = 20
"""Replays timed together; a kernel's time is its fastest block's mean (on this noisy VM, noise only adds)."""


def replay_time(graph, steps: int) -> float:
  best = float("inf")
  for _ in range(max(steps // REPLAY_BLOCK, 1)):
    t0 = time.perf_counter()
    for _ in range(REPLAY_BLOCK):
      wp.capture_launch(graph)
    best = min(best, (time.perf_counter() - t0) / REPLAY_BLOCK)
  return best


def _python_line(cpp_lines: list[str], line: int) -> tuple[str, int, str]:
  """The Python function, line number and text of the statement that generated C++ line ``line`` (1-based):
  the nearest ``// … <L n>`` comment above it, and the nearest ``// def name(`` above that."""
  for k in range(line - 1, max(line - 400, 0), -1):
    m = re.search(r"//\s*(.*?)\s*<L (\d+)>", cpp_lines[k])
    if m:
      function = next((d.group(1) for j in range(k, -1, -1)
                       for d in [re.search(r"//\s*def (\w+)\(", cpp_lines[j])] if d), "?")
      return function, int(m.group(2)), m.group(1)
  return "?", 0, "?"


def add_line_table(module):
  """Adds the line-table flag to ``module``'s own CPU compiler flags (Warp's defaults where it sets none), so
  that the profiled build is the timed one."""
  flags = module.options.get("cpu_compiler_flags") or wp.config.cpu_compiler_flags or ""
  module.options["cpu_compiler_flags"] = f"{flags} {LINE_TABLE_FLAG}"


def line_profile(hook, launch, key: str, seconds: float):
  """Prints the share of ``key``'s CPU time per Python source line (see the module docstring)."""
  missing = [tool for tool in ("perf", "addr2line", "nm") if shutil.which(tool) is None]
  if missing:
    raise SystemExit(f"--lines needs {', '.join(missing)}: apt-get install linux-perf binutils")
  with only_kernel(key), wp.ScopedCapture(device=hook.device) as capture:
    launch()
  kernel = getattr(forces, key)
  module_exec = next(e for (context, _), e in kernel.module.execs.items() if context is None)  # the CPU build
  symbol = module_exec.get_kernel_mangled_name(kernel) + "_cpu_forward"
  address = ctypes.cast(module_exec.get_kernel_hooks(kernel).forward, ctypes.c_void_p).value
  record = subprocess.Popen(["perf", "record", "-e", "cpu-clock", "-F", str(PERF_HZ), "-o", "perf.lines.data",
                             "-p", str(os.getpid())], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
  time.sleep(1.0)  # perf attaches
  t0, replays = time.perf_counter(), 0
  while time.perf_counter() - t0 < seconds:
    wp.capture_launch(capture.graph)
    replays += 1
  record.send_signal(signal.SIGINT)
  record.wait()
  print(f"# {key}: {replays} replays, {1e6 * (time.perf_counter() - t0) / replays:.1f} us each (with perf)")
  obj = module_exec.binary_path  # the object file, beside its generated .cpp
  cpp_path = obj.split(".cpu")[0] + ".cpp"
  cpp_lines = open(cpp_path).read().splitlines()
  offset = int(next(line.split()[0] for line in subprocess.run(["nm", obj], capture_output=True, text=True)
                    .stdout.splitlines() if line.endswith(" " + symbol)), 16)
  ips = subprocess.run(["perf", "script", "-i", "perf.lines.data", "-F", "ip"], capture_output=True, text=True).stdout
  os.remove("perf.lines.data")
  base = address - offset  # the module's code section as loaded
  inside = [hex(int(ip, 16) - base) for ip in ips.split() if 0 <= int(ip, 16) - base < (1 << 24)]
  frames = subprocess.run(["addr2line", "-a", "-i", "-e", obj] + inside, capture_output=True, text=True).stdout
  cpp = os.path.basename(cpp_path)
  counts = collections.Counter()
  for sample in frames.split("0x")[1:]:
    lines = [int(m.group(1)) for m in re.finditer(re.escape(cpp) + r":(\d+)", sample)]
    counts[_python_line(cpp_lines, lines[0]) if lines else ("?", 0, "?")] += 1
  functions = collections.Counter()
  for (function, _, _), n in counts.items():
    functions[function] += n
  print(f"# {len(inside)} samples in the kernel's module; share by the innermost Python function")
  for function, n in functions.most_common(TOP_LINES // 2):
    print(f"{100 * n / len(inside):5.1f}%  {function}")
  print("# share by the innermost Python statement")
  for (function, line, text), n in counts.most_common(TOP_LINES):
    print(f"{100 * n / len(inside):5.1f}%  {function}:{line:<5d} {text[:90]}")


def main():
  ap = argparse.ArgumentParser(description=__doc__)
  ap.add_argument("--scene", default="fleet", choices=sorted(CPU_SCENES))
  ap.add_argument("--steps", type=int, default=200)
  ap.add_argument("--lines", metavar="KERNEL", help="profile this forces kernel by source line instead")
  ap.add_argument("--seconds", type=float, default=8.0, help="replay time of --lines, s")
  args = ap.parse_args()
  wp.config.log_level = wp.LOG_WARNING
  if args.lines:
    add_line_table(wp.get_module(forces.__name__))
  spec = CPU_SCENES[args.scene]
  model = load(spec["mjcf"])
  model.opt.timestep = spec.get("timestep", model.opt.timestep)
  data = mujoco.MjData(model)
  with mjfloat.Hydro(model, ocean=make_ocean(spec["ocean"])).attach() as hydro:
    for _ in range(WARMUP_STEPS):
      mujoco.mj_step(model, data)
    hook = hydro._cpu_hook
    launch = hook.launcher()
    if args.lines:
      line_profile(hook, launch, args.lines, args.seconds)
      return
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
