"""A spar buoy moored to a sinker by a chain (a length-limited tendon): excursion and mooring tension.

The tendon ``mooring`` of models/buoy.xml is limited to 27.4 m, 1.5 m more than the still-water distance
from the fairlead to the anchor eye: the buoy drifts freely on that slack and the chain snaps taut when
waves carry it further. The tension is the force of the tendon's length-limit constraint.

    python examples/moored_buoy.py                    # 60 s on the model's sea (wind 8 m/s)
    python examples/moored_buoy.py --hs 3
    python examples/moored_buoy.py --quick            # a few seconds (smoke test)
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

MODEL = ROOT / "models" / "buoy.xml"


def tendon_tension(model: mujoco.MjModel, data: mujoco.MjData, tendon: int) -> float:
  """Tension of a tendon from its length-limit constraint, N (0 while slack)."""
  rows = (data.efc_type == mujoco.mjtConstraint.mjCNSTR_LIMIT_TENDON) & (data.efc_id == tendon)
  return float(np.sum(data.efc_force[rows])) if np.any(rows) else 0.0


def main(argv=None) -> int:
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("--hs", type=float, help="FFT ocean with this significant wave height, m (default: the model's)")
  p.add_argument("--seconds", type=float, default=60.0, help="simulated seconds (default 60)")
  p.add_argument("--quick", action="store_true", help="4 simulated seconds, for smoke tests")
  args = p.parse_args(argv)
  if args.seconds <= 0:
    p.error(f"--seconds must be > 0, got {args.seconds:g}")
  seconds = 4.0 if args.quick else args.seconds

  overrides = {"ocean": mjfloat.Ocean.fft(hs=args.hs)} if args.hs is not None else {}
  model, hydro = mjfloat.load(MODEL, **overrides)
  data = mujoco.MjData(model)
  mujoco.mj_forward(model, data)
  buoy = model.body("buoy").id
  tendon = model.tendon("mooring").id
  limit = float(model.tendon_range[tendon, 1])
  anchor = data.site("anchor_eye").xpos.copy()
  start = data.xipos[buoy].copy()
  dt = model.opt.timestep
  nsteps = max(1, round(seconds / dt))
  length, tension, offset, heave = [], [], [], []
  wall = time.perf_counter()
  try:
    for _ in range(nsteps):
      mujoco.mj_step(model, data)
      length.append(data.ten_length[tendon])
      tension.append(tendon_tension(model, data, tendon))
      offset.append(np.linalg.norm(data.xipos[buoy, :2] - anchor[:2]))
      heave.append(data.xipos[buoy, 2] - start[2])
  finally:
    hydro.detach()
  wall = time.perf_counter() - wall
  length, tension, offset, heave = map(np.array, (length, tension, offset, heave))
  taut = tension > 0
  print(f"moored buoy: {hydro.ocean!r}, {seconds:g} s simulated in {wall:.1f} s")
  print(f"  excursion from above the anchor: mean {offset.mean():.2f} m, max {offset.max():.2f} m")
  print(f"  heave (COM z - start): std {heave.std():.3f} m, range {heave.min():+.2f} .. {heave.max():+.2f} m")
  print(f"  mooring length: mean {length.mean():.2f} m, min {length.min():.2f}, max {length.max():.3f} m "
        f"(limit {limit:.2f} m)")
  print(f"  mooring tension: taut {100 * taut.mean():.1f}% of the time, mean {tension.mean():.0f} N, "
        f"max {tension.max():.0f} N" + (f", mean while taut {tension[taut].mean():.0f} N" if taut.any() else ""))
  return 0


if __name__ == "__main__":
  try:
    sys.exit(main())
  except ValueError as exc:  # bad input: mjfloat's errors name the parameter and what to do
    sys.exit(f"{Path(sys.argv[0]).name}: error: {exc}")
