"""Splits the GPU hydro stage of the boat into its triangle (water-plane) part and its random-point part,
by timing the stage at 1 point per body against the full budget, at one world count.

  python benchmarks/split_gpu_stage.py [--nworld 8192]
"""

import argparse

import mujoco
import mujoco_warp as mjw
import warp as wp

import mjfloat
from bench_gpu import graph_time
from common import load, make_ocean, report
from scenes import GPU_SCENES


def main():
  ap = argparse.ArgumentParser(description=__doc__)
  ap.add_argument("--nworld", type=int, default=8192)
  args = ap.parse_args()
  wp.config.log_level = wp.LOG_WARNING  # no module-load chatter (wp.config.quiet is a no-op in Warp 1.19)
  spec = GPU_SCENES["boat"]
  mjm = load(spec["mjcf"])
  mjd = mujoco.MjData(mjm)
  mujoco.mj_forward(mjm, mjd)
  device = wp.get_device()
  for points in (1, 500, 1000):
    m = mjw.put_model(mjm)
    d = mjw.put_data(mjm, mjd, nworld=args.nworld)
    hydro = mjfloat.Hydro(mjm, ocean=make_ocean(spec["ocean"]), points=points).attach(m)
    mjw.step(m, d)
    hook = hydro._hook_for_model(m)
    report(f"split_n{args.nworld}_p{points}", "hydro_stage_ms", 1e3 * graph_time(lambda: hook._passive(m, d), device), "ms")
    hydro.detach()


if __name__ == "__main__":
  main()
