"""Runs a uniform random policy on every task of ``mjfloat.suite`` (or one) and prints the returns.

    python examples/suite_random_policy.py                       # every task, 2 episodes each
    python examples/suite_random_policy.py --quick               # every task, 1 short episode
    python examples/suite_random_policy.py --domain boat --task waypoint --episodes 3 --hs 0.5 1.5
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

import numpy as np  # noqa: E402
import warp as wp  # noqa: E402


def run_episode(env, rng) -> tuple[float, int]:
  spec = env.action_spec()
  ts = env.reset()
  total, steps = 0.0, 0
  while not ts.last():
    ts = env.step(rng.uniform(spec.minimum, spec.maximum, spec.shape))
    total += ts.reward
    steps += 1
  return total, steps


def main(argv=None):
  parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
  parser.add_argument("--domain", help="one domain (default: all)")
  parser.add_argument("--task", help="one task of --domain (default: all)")
  parser.add_argument("--episodes", type=int, default=2)
  parser.add_argument("--seed", type=int, default=0)
  parser.add_argument("--hs", type=float, nargs="+", help="significant wave height, m: one value or a range")
  parser.add_argument("--calm", action="store_true", help="flat water")
  parser.add_argument("--quick", action="store_true", help="1 episode of 5 s per task, 100 hydro points")
  args = parser.parse_args(argv)
  if args.episodes < 1:
    parser.error(f"--episodes must be at least 1, got {args.episodes}")
  wp.config.log_level = wp.LOG_WARNING  # no module-load chatter (wp.config.quiet is a no-op in Warp 1.19)
  wp.init()
  wp.set_device("cpu")
  from mjfloat import suite

  tasks = [(d, t) for d, t in suite.ALL_TASKS
           if (args.domain is None or d == args.domain) and (args.task is None or t == args.task)]
  if not tasks:
    raise SystemExit(f"no task matches domain={args.domain!r} task={args.task!r}; tasks: {suite.ALL_TASKS}")
  task_kwargs = {}
  if args.hs:
    task_kwargs["hs"] = args.hs[0] if len(args.hs) == 1 else tuple(args.hs[:2])
  if args.calm:
    task_kwargs["calm"] = True
  episodes = args.episodes
  if args.quick:
    episodes = 1
    task_kwargs.update(time_limit=5.0, points=100)
  for domain, task in tasks:
    env = suite.load(domain, task, task_kwargs={"random": args.seed, **task_kwargs})
    rng = np.random.default_rng(args.seed)
    t0 = time.time()
    returns = []
    for _ in range(episodes):
      total, steps = run_episode(env, rng)
      returns.append(total)
    wall = time.time() - t0
    print(f"{domain + '/' + task:<28} returns {np.round(returns, 2).tolist()} "
          f"(max return {steps}: {steps} steps of {env.control_timestep():.3g} s; {wall:.1f} s wall)")
    env.close()


if __name__ == "__main__":
  try:
    sys.exit(main())
  except ValueError as exc:  # bad input: mjfloat's errors name the parameter and what to do
    sys.exit(f"{Path(sys.argv[0]).name}: error: {exc}")
