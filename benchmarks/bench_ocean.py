"""Ocean benchmark: FFT refresh time per snapshot (with the depth layers, and of the surface alone:
``depth_layers=False``) and height+velocity query throughput.

  python benchmarks/bench_ocean.py [--device cpu|cuda] [--quick]
On CUDA the refresh and the queries are captured in a CUDA graph and replayed. On the CPU it also splits the
256² refresh by stage, times numpy's FFT (pocketfft) on the same three complex transforms as a reference
for what a tuned FFT library costs on this core, and times queries without the choppy height search.
"""

import argparse

import numpy as np
import warp as wp

import mjfloat
from mjfloat import ocean as ocean_mod
from common import median_time, numpy_ifft2_time, report
from scenes import OCEAN_SIZES, QUERY_POINTS


SNAPSHOT_TIME = 3600.0
"""Time of the timed snapshot, s: an hour in, where its phases are those of any late time (at t = 0 every
phase is 0, and libm's sine and cosine return at once: a spectrum timed there took 0.7 against 1.2 ms)."""


def _one_slot_refresh(n: int, device, depth_layers: bool = True):
  """An N² FFT ocean on ``device`` whose refresh recomputes exactly one of its two snapshots (the one at
  ``SNAPSHOT_TIME``), run once."""
  ocean = mjfloat.Ocean.fft(wind_speed=10.0, resolution=n, size=float(n), depth_layers=depth_layers)
  st = ocean._state(device)
  st.work_index.assign(np.array([round(SNAPSHOT_TIME / ocean.option.ocean_dt), 0], np.int64))
  st.dirty.assign(np.array([1, 0], np.int32))
  ocean._launch_refresh(st)
  return ocean, st


def refresh_time(n: int, device, depth_layers: bool = True) -> float:
  """Seconds to recompute one FFT snapshot (spectrum, inverse FFT, packing; and the depth layers) on ``device``."""
  ocean, st = _one_slot_refresh(n, device, depth_layers)
  run = lambda: ocean._launch_refresh(st, replay=not device.is_cuda)  # noqa: E731 -- as Ocean.refresh runs it
  if device.is_cuda:
    with wp.ScopedCapture(device=device) as cap:
      for _ in range(20):
        run()
    wp.synchronize_device(device)
    return median_time(lambda: (wp.capture_launch(cap.graph), wp.synchronize_device(device))) / 20
  return median_time(lambda: (run(), wp.synchronize_device(device)), repeats=5, inner=3)


def refresh_stage_times(n: int, device) -> dict:
  """Seconds per stage of one snapshot's refresh on ``device`` (not graph-captured: CPU use) of the surface
  alone, by the recorded launches of ``Ocean._launch_refresh``: the spectrum, the FFT's stages, the packing;
  and, under choppy waves, the split grid's low-pass input, transform and packing, summed."""
  ocean, st = _one_slot_refresh(n, device, depth_layers=False)
  groups = len(st.layer_groups) if st.vector_layout else 0  # then their inputs follow the spectrum
  names = ("spectrum", *["split_grid"] * groups, *(stage.replace(" ", "_") for stage in st.fft.stages), "pack")
  names += ("split_grid",) * (len(st.commands) - len(names))
  assert len(st.layer_groups) == (ocean._split is not None), "the surface alone has no layer but the split grid"
  times: dict = {}
  for name, cmd in zip(names, st.commands):
    times[name] = times.get(name, 0.0) + median_time(lambda: (cmd.launch(), wp.synchronize_device(device)),
                                                     repeats=5, inner=5)
  return times


QUERY_TIME = 3.05
"""Simulated time of the queries, s: between two FFT snapshots."""


def query_rate(kind: str, n_points: int, device, choppiness: float = 1.0) -> float:
  """Height+velocity queries (``water_at``) per second. ``fft`` reads the two snapshots around the query
  time; ``fft_blended`` reads them pre-blended to that time (the batched path's per-step grid), and
  ``fft_label`` starts each choppy search from the blended grid's label grid (the default on CUDA)."""
  if kind.startswith("fft"):
    ocean = mjfloat.Ocean.fft(wind_speed=10.0, resolution=256, size=256.0, choppiness=choppiness)
    if kind == "fft":
      ocean.refresh(3.0, device)
    else:
      clock = wp.array([QUERY_TIME], dtype=wp.float64, device=device)
      ocean.refresh_from_clock(clock, device, label_grid=kind == "fft_label")
  else:
    ocean = mjfloat.Ocean.gerstner([mjfloat.GerstnerWave(0.5, 40.0, 0.0), mjfloat.GerstnerWave(0.2, 15.0, 50.0, 1.0)])
  rng = np.random.default_rng(0)
  pts = wp.array(rng.uniform(-300, 300, (n_points, 3)).astype(np.float32), dtype=wp.vec3, device=device)
  out = wp.empty(n_points, dtype=wp.vec4, device=device)
  data = ocean.data(device)
  run = lambda: wp.launch(ocean_mod._query_kernel, dim=n_points, inputs=[data, pts, QUERY_TIME], outputs=[out], device=device)  # noqa: E731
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
    report(f"ocean_{tag}", f"refresh_{n}_surface_only_ms", 1e3 * refresh_time(n, device, depth_layers=False), "ms")
  npts = QUERY_POINTS[tag] // (20 if args.quick else 1)
  for kind in ("fft", "fft_blended", "fft_label", "gerstner"):
    report(f"ocean_{tag}", f"query_{kind}_points_per_s", query_rate(kind, npts, device), "points/s")
  if not device.is_cuda:
    report(f"ocean_{tag}", "query_fft_no_choppy_search_points_per_s", query_rate("fft", npts, device, 0.0),
           "points/s")
    for name, seconds in refresh_stage_times(256, device).items():
      report(f"ocean_{tag}", f"refresh_256_{name}_ms", 1e3 * seconds, "ms")
    report(f"ocean_{tag}", "numpy_ifft2_3x256_reference_ms", 1e3 * numpy_ifft2_time(256), "ms")


if __name__ == "__main__":
  main()
