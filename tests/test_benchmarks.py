"""The benchmarks' own helpers run on small inputs (their figures are not checked: speed is measured in
benchmarks/, never in a test). A benchmark that no longer matches the code it times fails here, not on the
day someone runs it."""

import sys
from pathlib import Path

import numpy as np
import pytest
import warp as wp

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
bench_cpu = pytest.importorskip("bench_cpu")
bench_ocean = pytest.importorskip("bench_ocean")
profile_cpu = pytest.importorskip("profile_cpu")
scenes = pytest.importorskip("scenes")

SMALL_RESOLUTION = 64
"""FFT resolution of the benchmark smoke runs: the smallest allowed."""


def test_refresh_stage_times_names_every_launch_of_the_surface_refresh():
  """The 256² breakdown in README: the surface's stages and, under choppy waves, the split grid's launches."""
  times = bench_ocean.refresh_stage_times(SMALL_RESOLUTION, wp.get_device("cpu"))
  assert set(times) == {"spectrum", "split_grid", "columns_over_k_x", "transpose", "columns_over_k_y", "pack"}
  assert all(t > 0.0 for t in times.values())


@pytest.mark.parametrize("depth_layers", [True, False])
def test_refresh_time_runs(depth_layers):
  assert bench_ocean.refresh_time(SMALL_RESOLUTION, wp.get_device("cpu"), depth_layers=depth_layers) > 0.0


def test_cpu_benchmark_helpers_run(monkeypatch):
  """``bench_cpu``'s three measurements, one round of a few steps each: each returns finite figures."""
  monkeypatch.setattr(bench_cpu, "ROUNDS", 1)
  body_us, fixed_us = bench_cpu.per_body(50, {"kind": "calm"}, 2)
  assert np.isfinite(body_us) and np.isfinite(fixed_us)
  rtf, nbody = bench_cpu.fleet_rtf(scenes.CPU_SCENES["fleet"], 0.01)
  assert rtf > 0.0 and nbody == 25
  spec = dict(scenes.CPU_SCENES["envs"], ocean={"kind": "fft", "wind_speed": 10.0, "resolution": SMALL_RESOLUTION})
  times = bench_cpu.staggered_envs(spec, 1)
  assert set(times) == {"1_env", f"{spec['envs']}_staggered", f"{spec['envs']}_staggered_two_slots"}
  assert all(t > 0.0 for t in times.values())


def test_line_profile_builds_with_the_forces_modules_own_flags():
  """``profile_cpu.py --lines`` profiles the build that is timed: the forces module's flags (its inlining
  thresholds) plus the line table, not Warp's defaults (whose build ran a calm point kernel 2.1× slower)."""
  from mjfloat import forces

  class Module:  # a stand-in: changing the real module's options would rebuild it for the rest of the session
    options = {"cpu_compiler_flags": forces.CPU_COMPILER_FLAGS}

  profile_cpu.add_line_table(Module)
  assert Module.options["cpu_compiler_flags"] == f"{forces.CPU_COMPILER_FLAGS} {profile_cpu.LINE_TABLE_FLAG}"
