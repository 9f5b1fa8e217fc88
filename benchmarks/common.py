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


def numpy_ifft2_time(n: int = 256) -> float:
  """Seconds for numpy's inverse 2-D FFT of three complex64 N×N fields, the transforms of one refresh: a
  yardstick of the machine's speed on the day, printed with the CPU figures (this VM's varies up to 2×)."""
  rng = np.random.default_rng(0)
  fields = (rng.standard_normal((3, n, n)) + 1j * rng.standard_normal((3, n, n))).astype(np.complex64)
  return median_time(lambda: np.fft.ifft2(fields), repeats=5, inner=3)


def report(name: str, metric: str, value: float, unit: str = ""):
  print(f"{name}.{metric} {value:.6g}{(' ' + unit) if unit else ''}", flush=True)
