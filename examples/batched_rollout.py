"""Batched rollouts on the GPU path: many boats on one sea, each world at its own seeded offset, through
mujoco-warp with the hydro stage inside the captured step graph; prints heave and roll statistics over worlds.

  python examples/batched_rollout.py [--nworld 4096] [--seconds 10] [--devices all] [--quick]
Without a GPU it runs on Warp's CPU device (slowly; use --quick).
"""

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import warp as wp

import mjfloat

MODELS = Path(__file__).resolve().parent.parent / "models"


def main(argv=None) -> int:
  ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
  ap.add_argument("--nworld", type=int, default=4096)
  ap.add_argument("--seconds", type=float, default=10.0)
  ap.add_argument("--hs", type=float, default=2.0)
  ap.add_argument("--points", type=int, default=500)
  ap.add_argument("--devices", default=None, help="'all' for every GPU; default: the current Warp device")
  ap.add_argument("--quick", action="store_true", help="4 worlds for 0.5 s")
  args = ap.parse_args(argv)
  if args.seconds <= 0 or args.nworld < 1:
    ap.error(f"--seconds must be > 0 and --nworld >= 1, got {args.seconds:g} and {args.nworld}")
  if args.quick:
    args.nworld, args.seconds, args.points = 4, 0.5, 100
  model = mjfloat.compile_model(MODELS / "boat.xml")
  hydro = mjfloat.Hydro(model, ocean=mjfloat.Ocean.fft(hs=args.hs, resolution=256, size=256.0), points=args.points)
  nstep = max(1, int(args.seconds / model.opt.timestep))
  every = max(1, nstep // 50)
  t0 = time.perf_counter()
  out = mjfloat.rollout(model, hydro, nworld=args.nworld, nstep=nstep, record=("qpos",), record_every=every,
                        devices=args.devices)
  wall = time.perf_counter() - t0
  qpos = out["qpos"]  # (records, nworld, nq)
  heave = qpos[:, :, 2]
  roll = np.degrees(2 * np.arctan2(qpos[:, :, 4], qpos[:, :, 3]))
  print(f"{args.nworld} boats x {nstep} steps on {wp.get_device() if args.devices is None else args.devices}, "
        f"Hs {args.hs} m: {wall:.1f} s wall ({args.nworld * nstep / wall:.3g} world-steps/s incl. compile)")
  print(f"heave std over worlds and time: {heave.std():.3f} m; roll std: {roll.std():.2f} deg")
  print(f"worlds with hydro flags: {int(np.count_nonzero(out['flags']))}; finite: {bool(np.all(np.isfinite(qpos)))}")
  return 0


if __name__ == "__main__":
  try:
    sys.exit(main())
  except ValueError as exc:  # bad input: mjfloat's errors name the parameter and what to do
    sys.exit(f"{Path(sys.argv[0]).name}: error: {exc}")
