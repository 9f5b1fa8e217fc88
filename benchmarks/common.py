"""Shared helpers of the benchmark runners."""

import time

import mujoco
import numpy as np

import mjfloat


def make_ocean(spec: dict) -> mjfloat.Ocean:
  spec = dict(spec)
  kind = spec.pop("kind")
  if kind == "calm":
    return mjfloat.Ocean.calm()
  return mjfloat.Ocean.fft(**spec)


def boxes_xml(n: int) -> str:
  bodies = "".join(
    f'<body pos="{3 * (i % 5)} {3 * (i // 5)} 0.05"><freejoint/><geom type="box" size=".5 .4 .2" density="500"/></body>'
    for i in range(n))
  return f'<mujoco><option timestep="0.005" density="0"/><worldbody>{bodies}</worldbody></mujoco>'


def load(mjcf) -> mujoco.MjModel:
  if isinstance(mjcf, str) and mjcf.startswith("boxes"):
    return mjfloat.compile_model(boxes_xml(10))
  return mjfloat.compile_model(mjcf)


def median_time(fn, repeats: int = 7, inner: int = 1) -> float:
  """Median wall time of ``inner`` calls of fn, over ``repeats`` runs, s per call."""
  times = []
  for _ in range(repeats):
    t0 = time.perf_counter()
    for _ in range(inner):
      fn()
    times.append((time.perf_counter() - t0) / inner)
  return float(np.median(times))


def report(name: str, metric: str, value: float, unit: str = ""):
  print(f"{name}.{metric} {value:.6g}{(' ' + unit) if unit else ''}", flush=True)
