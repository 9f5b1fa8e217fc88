"""A hand-written controller for ``boat``/``station_keeping``, against the random policy.

The boat is underactuated: ``thrust`` pushes along its axis and ``rudder`` is a side force at the stern,
which both sways the boat and turns it. Steering the bow toward the target fails close in (the side force
pushes the boat away while it turns, and it circles the target). Instead the controller steers a *point*
``LEVER`` m behind the centre of mass, whose sideways motion the stern force drives directly (sway and
yaw add there), so that point is fully actuated:

  - e = target − point, in the boat frame (observation ``target``, x forward, y to port);
  - desired point velocity  w = K_POS·e, limited to V_MAX;
  - point velocity  (u, v − LEVER·r)  from the observed surge u, sway v and yaw rate r;
  - thrust = K_SURGE·(w_x − u),  rudder = K_SWAY·(w_y − (v − LEVER·r)), both clipped to [−1, 1].

The heading is left free; it settles, and the centre of mass ends about LEVER m from the target, inside
the task's 1 m radius.

    python examples/suite_station_keeping.py            # 5 episodes of 30 s each policy
    python examples/suite_station_keeping.py --quick    # 2 episodes of 20 s each policy
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402
import warp as wp  # noqa: E402

LEVER = 0.5
"""The controlled point is this far behind the centre of mass, m."""
K_POS = 0.3
"""Desired point speed per metre of error, 1/s."""
V_MAX = 0.8
"""Desired point speed limit, m/s."""
K_SURGE = 2.0
"""Thrust per m/s of surge velocity error."""
K_SWAY = 3.0
"""Rudder per m/s of sideways velocity error of the point."""


def controller(observation) -> np.ndarray:
  """(thrust, rudder) in [−1, 1] from a station_keeping observation."""
  x, y = observation["target"]
  u, v, _, _, _, r = observation["velocity"]
  ex, ey = x + LEVER, y              # the target seen from the point behind the centre of mass
  px, py = u, v - LEVER * r          # that point's velocity in the boat frame
  scale = min(1.0, V_MAX / max(K_POS * math.hypot(ex, ey), 1e-9))
  wx, wy = K_POS * scale * ex, K_POS * scale * ey
  return np.clip([K_SURGE * (wx - px), K_SWAY * (wy - py)], -1.0, 1.0)


def run(policy, seeds, task_kwargs):
  from mjfloat import suite

  returns = []
  for seed in seeds:
    env = suite.load("boat", "station_keeping", task_kwargs={"random": seed, **task_kwargs})
    spec = env.action_spec()
    rng = np.random.default_rng(seed)
    ts = env.reset()
    total = 0.0
    while not ts.last():
      action = controller(ts.observation) if policy == "controller" else rng.uniform(spec.minimum, spec.maximum)
      ts = env.step(action)
      total += ts.reward
    returns.append(total)
    print(f"  {policy:<10} seed {seed}: Hs {env.task.ocean.hs:.2f} m, return {total:7.2f}, "
          f"final distance {env.physics.target_distance():.2f} m")
    env.close()
  return np.array(returns)


def main(argv=None):
  parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
  parser.add_argument("--quick", action="store_true", help="2 episodes of 20 s, 100 hydro points")
  parser.add_argument("--episodes", type=int, default=5)
  parser.add_argument("--seed", type=int, default=0)
  args = parser.parse_args(argv)
  if args.episodes < 1:
    parser.error(f"--episodes must be at least 1, got {args.episodes}")
  wp.config.log_level = wp.LOG_WARNING  # no module-load chatter (wp.config.quiet is a no-op in Warp 1.19)
  wp.init()
  wp.set_device("cpu")
  episodes, task_kwargs = args.episodes, {}
  if args.quick:
    episodes, task_kwargs = 2, {"time_limit": 20.0, "points": 100}
  seeds = list(range(args.seed, args.seed + episodes))
  steps = round(task_kwargs.get("time_limit", 30.0) / 0.1)
  print(f"boat/station_keeping: {episodes} episodes per policy, {steps} steps each (max return {steps})")
  t0 = time.time()
  ctrl = run("controller", seeds, task_kwargs)
  rand = run("random", seeds, task_kwargs)
  print(f"controller: mean return {ctrl.mean():.2f} ± {ctrl.std():.2f}")
  print(f"random:     mean return {rand.mean():.2f} ± {rand.std():.2f}")
  print(f"controller beats random by {ctrl.mean() - rand.mean():.2f} ({time.time() - t0:.1f} s)")
  if ctrl.mean() <= rand.mean():
    sys.exit("the controller did not beat the random policy")


if __name__ == "__main__":
  try:
    sys.exit(main())
  except ValueError as exc:  # bad input: mjfloat's errors name the parameter and what to do
    sys.exit(f"{Path(sys.argv[0]).name}: error: {exc}")
