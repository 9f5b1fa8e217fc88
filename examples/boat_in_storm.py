"""A 6 m boat in a storm: Hs 4 m on a Pierson–Moskowitz FFT ocean; heave, roll and pitch statistics.

    python examples/boat_in_storm.py                  # 30 s in Hs 4 m
    python examples/boat_in_storm.py --hs 6 --render out/storm.gif
    python examples/boat_in_storm.py --quick          # a few seconds (smoke test)
"""

from __future__ import annotations

import argparse
import math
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

MODEL = ROOT / "models" / "boat.xml"
FPS = 15.0
"""Frames per simulated second of ``--render``."""


def roll_pitch(xmat) -> tuple[float, float]:
  """Roll and pitch of a body frame, degrees (x forward, z up)."""
  r = np.asarray(xmat).reshape(3, 3)
  return math.degrees(math.atan2(r[2, 1], r[2, 2])), math.degrees(math.asin(np.clip(-r[2, 0], -1.0, 1.0)))


def main(argv=None) -> int:
  p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
  p.add_argument("--hs", type=float, default=4.0, help="significant wave height, m (default 4)")
  p.add_argument("--seconds", type=float, default=30.0, help="simulated seconds (default 30)")
  p.add_argument("--seed", type=int, default=1, help="ocean seed")
  p.add_argument("--points", type=int, default=None, help="surface points per step (default: the model's)")
  p.add_argument("--render", metavar="FILE", help="also write an animation (.gif, .mp4) or picture (.png)")
  p.add_argument("--quick", action="store_true", help="4 simulated seconds, for smoke tests")
  args = p.parse_args(argv)
  if args.seconds <= 0:
    p.error(f"--seconds must be > 0, got {args.seconds:g}")
  seconds = 4.0 if args.quick else args.seconds
  if args.render:
    from mjfloat import render

    render.check_output(args.render)  # fail before simulating

  ocean = mjfloat.Ocean.fft(hs=args.hs, seed=args.seed)
  model, hydro = mjfloat.load(MODEL, ocean=ocean, points=args.points)
  data = mujoco.MjData(model)
  boat = model.body("boat").id
  dt = model.opt.timestep
  nsteps = max(1, round(seconds / dt))
  every = max(1, round(0.05 / dt))  # samples at 20 Hz
  renderer, frames, frame_every = None, [], 1
  if args.render:
    renderer = render.WaterRenderer(model, hydro, 480, 320, camera="track")
    frame_every = render.frame_every(FPS, dt)
  t_, z_, eta_, roll_, pitch_, sub_ = [], [], [], [], [], []
  wall = time.perf_counter()
  try:
    for i in range(nsteps):
      if renderer is not None and i % frame_every == 0:
        frames.append(renderer.render(data))
      mujoco.mj_step(model, data)
      if i % every == 0:
        t_.append(data.time)
        z_.append(data.xipos[boat, 2])
        eta_.append(ocean.height(data.xipos[boat, :2][None], data.time)[0])
        r, pch = roll_pitch(data.xmat[boat])
        roll_.append(r)
        pitch_.append(pch)
        sub_.append(hydro.submerged(data)[0])
  finally:
    if renderer is not None:
      renderer.close()
    hydro.detach()
  wall = time.perf_counter() - wall
  z, eta = np.array(z_), np.array(eta_)
  roll = np.unwrap(np.array(roll_), period=360.0)
  pitch = np.array(pitch_)
  capsized = bool(np.any(np.abs(roll) > 90.0))
  print(f"boat in a storm: {ocean!r}, Tp {ocean.peak_period:.1f} s, {seconds:g} s simulated in {wall:.1f} s")
  print(f"  wave elevation at the boat: std {eta.std():.2f} m (4·std = {4 * eta.std():.2f} m; ocean Hs {ocean.hs:.2f} m),"
        f" range {eta.min():+.2f} .. {eta.max():+.2f} m")
  print(f"  heave (COM z):   std {z.std():.3f} m, range {z.min():+.2f} .. {z.max():+.2f} m")
  print(f"  roll:            std {roll.std():.2f}°, max |roll| {np.abs(roll).max():.1f}°")
  print(f"  pitch:           std {pitch.std():.2f}°, max |pitch| {np.abs(pitch).max():.1f}°")
  print(f"  submerged volume fraction: mean {np.mean(sub_):.3f}, max {np.max(sub_):.3f}")
  print(f"  {'CAPSIZED (|roll| > 90°)' if capsized else 'stayed upright'}")
  if args.render:
    out = render.save(args.render, frames, fps=render.recorded_fps(FPS, dt))
    print(f"  wrote {out} ({len(frames)} frames)")
  return 0


if __name__ == "__main__":
  try:
    sys.exit(main())
  except ValueError as exc:  # bad input: mjfloat's errors name the parameter and what to do
    sys.exit(f"{Path(sys.argv[0]).name}: error: {exc}")
