"""Ocean benchmark: FFT refresh time per snapshot and height+velocity query throughput.

  python benchmarks/bench_ocean.py [--device cpu|cuda] [--quick]
On CUDA the refresh and the queries are captured in a CUDA graph and replayed.
"""

import argparse

import numpy as np
import warp as wp

import mjfloat
from mjfloat import ocean as ocean_mod
from common import median_time, report
from scenes import OCEAN_SIZES, QUERY_POINTS


def refresh_time(n: int, device) -> float:
  """Seconds to recompute one FFT snapshot (spectrum, two tile-FFT passes, packing) on ``device``."""
  ocean = mjfloat.Ocean.fft(wind_speed=10.0, resolution=n, size=float(n))
  st = ocean._state(device)
  st.dirty.assign(np.array([1, 0], np.int32))  # exactly one of the two slots
  run = lambda: ocean._launch_refresh(st)  # noqa: E731
  run()
  if device.is_cuda:
    with wp.ScopedCapture(device=device) as cap:
      for _ in range(20):
        run()
    wp.synchronize_device(device)
    return median_time(lambda: (wp.capture_launch(cap.graph), wp.synchronize_device(device))) / 20
  return median_time(lambda: (run(), wp.synchronize_device(device)), repeats=5, inner=3)


def query_rate(kind: str, n_points: int, device) -> float:
  """Height+velocity queries (``water_at``) per second."""
  if kind == "fft":
    ocean = mjfloat.Ocean.fft(wind_speed=10.0, resolution=256, size=256.0)
    ocean.refresh(3.0, device)
  else:
    ocean = mjfloat.Ocean.gerstner([mjfloat.GerstnerWave(0.5, 40.0, 0.0), mjfloat.GerstnerWave(0.2, 15.0, 50.0, 1.0)])
  rng = np.random.default_rng(0)
  pts = wp.array(rng.uniform(-300, 300, (n_points, 3)).astype(np.float32), dtype=wp.vec3, device=device)
  out = wp.empty(n_points, dtype=wp.vec4, device=device)
  data = ocean.data(device)
  run = lambda: wp.launch(ocean_mod._query_kernel, dim=n_points, inputs=[data, pts, 3.05], outputs=[out], device=device)  # noqa: E731
  run()
  if device.is_cuda:
    with wp.ScopedCapture(device=device) as cap:
      for _ in range(10):
        run()
    t = median_time(lambda: (wp.capture_launch(cap.graph), wp.synchronize_device(device))) / 10
  else:
    t = median_time(lambda: (run(), wp.synchronize_device(device)), repeats=3)
  return n_points / t


def main():
  ap = argparse.ArgumentParser(description=__doc__)
  ap.add_argument("--device", default="cpu")
  ap.add_argument("--quick", action="store_true")
  args = ap.parse_args()
  wp.config.log_level = wp.LOG_WARNING  # no module-load chatter (wp.config.quiet is a no-op in Warp 1.19)
  device = wp.get_device(args.device)
  tag = "cuda" if device.is_cuda else "cpu"
  print(f"# ocean benchmark on {device.name} ({device})")
  for n in OCEAN_SIZES[:2] if args.quick else OCEAN_SIZES:
    report(f"ocean_{tag}", f"refresh_{n}_ms", 1e3 * refresh_time(n, device), "ms")
  npts = QUERY_POINTS[tag] // (20 if args.quick else 1)
  for kind in ("fft", "gerstner"):
    report(f"ocean_{tag}", f"query_{kind}_points_per_s", query_rate(kind, npts, device), "points/s")


if __name__ == "__main__":
  main()
