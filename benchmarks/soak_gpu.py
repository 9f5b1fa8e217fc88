"""GPU soak: 1e5 steps of the boat at 8192 worlds in a storm, with NaN injected into a few worlds; reports
NaN worlds (expected: exactly the injected ones) and the largest speed and height seen.

  python benchmarks/soak_gpu.py [--steps 100000] [--nworld 8192] [--quick]
"""

import argparse
import time

import mujoco
import mujoco_warp as mjw
import numpy as np
import warp as wp

import mjfloat
from common import report
from scenes import MODELS

POISONED = (7, 1000, 4321)
"""Worlds whose velocity is set to NaN at the start."""


def main():
  ap = argparse.ArgumentParser(description=__doc__)
  ap.add_argument("--steps", type=int, default=100_000)
  ap.add_argument("--nworld", type=int, default=8192)
  ap.add_argument("--hs", type=float, default=4.0)
  ap.add_argument("--quick", action="store_true")
  args = ap.parse_args()
  if args.quick:
    args.steps, args.nworld = 200, 16
  wp.config.log_level = wp.LOG_WARNING  # no module-load chatter (wp.config.quiet is a no-op in Warp 1.19)
  mjm = mjfloat.compile_model(MODELS / "boat.xml")
  mjd = mujoco.MjData(mjm)
  mujoco.mj_forward(mjm, mjd)
  poisoned = [w for w in POISONED if w < args.nworld]
  chunk = min(1000, args.steps)
  m = mjw.put_model(mjm)
  d = mjw.put_data(mjm, mjd, nworld=args.nworld)
  hydro = mjfloat.Hydro(mjm, ocean=mjfloat.Ocean.fft(hs=args.hs, resolution=256, size=512.0), points=500).attach(m)
  qvel = d.qvel.numpy()
  qvel[poisoned, 0] = np.nan
  d.qvel.assign(qvel)
  mjw.step(m, d)
  graph = None
  if wp.get_device().is_cuda:
    with wp.ScopedCapture() as cap:
      for _ in range(chunk):
        mjw.step(m, d)
    graph = cap.graph
  t0 = time.perf_counter()
  max_speed, max_z, flagged = 0.0, -np.inf, np.zeros(args.nworld, bool)
  healthy = np.setdiff1d(np.arange(args.nworld), poisoned)
  for _ in range(args.steps // chunk):
    if graph is not None:
      wp.capture_launch(graph)
    else:
      for _ in range(chunk):
        mjw.step(m, d)
    qv, qp = d.qvel.numpy(), d.qpos.numpy()
    flagged |= hydro.flags(d) != 0
    max_speed = max(max_speed, float(np.abs(qv[healthy]).max()))
    max_z = max(max_z, float(qp[healthy, 2].max()))
  wall = time.perf_counter() - t0
  nan_worlds = np.nonzero(~np.all(np.isfinite(d.qpos.numpy()), axis=1))[0]
  print(f"# boat x {args.nworld} worlds, Hs {args.hs} m, {args.steps} steps on {wp.get_device()}")
  report("soak_gpu", "steps", args.steps)
  report("soak_gpu", "wall_s", wall, "s")
  report("soak_gpu", "nan_worlds", len(nan_worlds))
  report("soak_gpu", "nan_worlds_not_injected", len(np.setdiff1d(nan_worlds, poisoned)))
  report("soak_gpu", "flagged_worlds_not_injected", int(np.count_nonzero(flagged[healthy])))
  report("soak_gpu", "max_abs_qvel_healthy", max_speed)
  report("soak_gpu", "max_com_height_healthy_m", max_z, "m")


if __name__ == "__main__":
  main()
