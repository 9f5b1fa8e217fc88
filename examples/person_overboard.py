"""Person overboard: does a lifejacket keep the mouth out of the water?

The 13-body swimmer starts face-down, limp (no motor commands), with and without its lifejacket, in calm
water and in a moderate sea. For each run: the fraction of time the site ``mouth`` is above the local
water surface (``hydro.ocean.height`` under it, the surface the forces use), the lowest clearance, and the
face-up measure: the z-component of the torso's forward axis (+1 face-up, −1 face-down).

    python examples/person_overboard.py               # 20 s per run
    python examples/person_overboard.py --hs 2.5
    python examples/person_overboard.py --quick       # a few seconds per run (smoke test)
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
try:
  import mjfloat
except ImportError:  # run from a checkout without installing
  sys.path.insert(0, str(ROOT))
  import mjfloat

import mujoco
import numpy as np

MODELS = {"with jacket": ROOT / "models" / "swimmer.xml", "no jacket": ROOT / "models" / "swimmer_nojacket.xml"}


def face_up(data: mujoco.MjData, torso: int) -> float:
  """z-component of the torso's forward (local +x, the chest's front) axis in the world: +1 face-up."""
  return float(data.xmat[torso].reshape(3, 3)[2, 0])


def run(path: Path, ocean: mjfloat.Ocean, seconds: float) -> dict:
  model, hydro = mjfloat.load(path, ocean=ocean)
  data = mujoco.MjData(model)
  torso = model.body("torso").id
  mouth = model.site("mouth").id
  dt = model.opt.timestep
  every = max(1, round(0.05 / dt))  # 20 Hz
  clearance, up = [], []
  try:
    for i in range(round(seconds / dt)):
      mujoco.mj_step(model, data)
      if i % every == 0:
        p = data.site_xpos[mouth]
        clearance.append(p[2] - ocean.height(p[None, :2], data.time)[0])
        up.append(face_up(data, torso))
  finally:
    hydro.detach()
  clearance, up = np.array(clearance), np.array(up)
  half = len(up) // 2
  return {"above": float(np.mean(clearance > 0)), "min_clear": float(clearance.min()),
          "mean_clear": float(clearance.mean()), "face_up_end": float(up[-1]), "face_up_late": float(up[half:].mean())}


def main(argv=None) -> int:
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("--hs", type=float, default=1.5, help="significant wave height of the moderate sea, m (default 1.5)")
  p.add_argument("--seconds", type=float, default=20.0, help="simulated seconds per run (default 20)")
  p.add_argument("--seed", type=int, default=2, help="ocean seed")
  p.add_argument("--quick", action="store_true", help="3 simulated seconds per run, for smoke tests")
  args = p.parse_args(argv)
  if args.seconds <= 0:
    p.error(f"--seconds must be > 0, got {args.seconds:g}")
  seconds = 3.0 if args.quick else args.seconds
  seas = {"calm": mjfloat.Ocean.calm(), f"Hs {args.hs:g} m": mjfloat.Ocean.fft(hs=args.hs, seed=args.seed)}
  print(f"person overboard: {seconds:g} s per run, starting face-down; mouth clearance = mouth z − water height")
  print(f"{'swimmer':<13}{'sea':<11}{'mouth above':>12}{'min clear m':>13}{'mean clear m':>14}{'face-up end':>13}"
        f"{'face-up 2nd half':>18}")
  wall = time.perf_counter()
  for who, path in MODELS.items():
    for sea, ocean in seas.items():
      r = run(path, ocean, seconds)
      print(f"{who:<13}{sea:<11}{100 * r['above']:>11.0f}%{r['min_clear']:>13.3f}{r['mean_clear']:>14.3f}"
            f"{r['face_up_end']:>13.2f}{r['face_up_late']:>18.2f}")
  print(f"(face-up: z of the chest's forward axis, +1 on the back, −1 face-down; {time.perf_counter() - wall:.1f} s)")
  return 0


if __name__ == "__main__":
  try:
    sys.exit(main())
  except ValueError as exc:  # bad input: mjfloat's errors name the parameter and what to do
    sys.exit(f"{Path(sys.argv[0]).name}: error: {exc}")
