"""Steps the boat a few times on the GPU, for Nsight Compute to read the hydro kernels' hardware counters:

  LINEINFO=1 ncu --clock-control none -k regex:"point_forces|submerged_volume" -c 2 \
      --section SpeedOfLight --section Occupancy --section WarpStateStats --section LaunchStats \
      --section ComputeWorkloadAnalysis --section MemoryWorkloadAnalysis --section SourceCounters \
      python3 benchmarks/ncu_step.py

Environment: NWORLD (8192), POINTS (1000), STEPS (4), LINEINFO (set: kernels built with line info).
"""

import os

import mujoco
import mujoco_warp as mjw
import warp as wp

from common import load, make_ocean
from profile_gpu import stage_setup
from scenes import GPU_SCENES


def main():
  wp.config.log_level = wp.LOG_WARNING
  if os.environ.get("LINEINFO"):
    wp.config.lineinfo = True
  spec = GPU_SCENES["boat"]
  mjm = load(spec["mjcf"])
  mjd = mujoco.MjData(mjm)
  mujoco.mj_forward(mjm, mjd)
  m, d, _, _ = stage_setup(mjm, mjd, make_ocean(spec["ocean"]), int(os.environ.get("NWORLD", 8192)),
                           int(os.environ.get("POINTS", 1000)))
  for _ in range(int(os.environ.get("STEPS", 4)) - 1):  # stage_setup took the first
    mjw.step(m, d)
  wp.synchronize()


if __name__ == "__main__":
  main()
