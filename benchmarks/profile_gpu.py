"""Where the GPU hydro stage spends its time: per-kernel times of one step, the registers and local
(spilled) memory of each hydro kernel, and the stage at several block sizes, sea kinds and register caps,
in one run.

  python benchmarks/profile_gpu.py [--nworld 8192] [--points 1000] [--sweep [blocks clusters caps]]
"""

import argparse
import collections

import mujoco
import mujoco_warp as mjw
import warp as wp

import mjfloat
from mjfloat import forces, hydro as hydro_module, surface
from bench_gpu import graph_time
from common import load, make_ocean, report
from scenes import GPU_SCENES

PROFILED_STEPS = 10
"""Eager steps whose kernel times are averaged."""

CLUSTER_SIZES = (1, 4, 8, 16, 32)
"""Triangles per water-plane cluster tried."""

REGISTER_CAPS = (None, 160, 144, 128, 112, 96)
"""Register limits tried on the point kernel (None: uncapped)."""

TRIANGLE_REGISTER_CAPS = (None, 128, 96)
"""Register limits tried on the triangle kernel (149 registers uncapped at sm_90, ``cuda_build_sm90.txt``)."""

SWEEPS = ("blocks", "clusters", "caps")


def stage_setup(mjm, mjd, ocean, nworld: int, points: int):
  m = mjw.put_model(mjm)
  d = mjw.put_data(mjm, mjd, nworld=nworld)
  hydro = mjfloat.Hydro(mjm, ocean=ocean, points=points).attach(m)
  mjw.step(m, d)
  return m, d, hydro, hydro._hook_for_model(m)


def kernel_times(m, d):
  """Mean GPU ms per step of each kernel of a full mujoco_warp step (hydro included)."""
  mjw.step(m, d)
  wp.timing_begin(cuda_filter=wp.TIMING_KERNEL)
  for _ in range(PROFILED_STEPS):
    mjw.step(m, d)
  results = wp.timing_end()
  per_kernel = collections.defaultdict(float)
  for r in results:
    per_kernel[r.name] += r.elapsed / PROFILED_STEPS
  return per_kernel


def main():
  ap = argparse.ArgumentParser(description=__doc__)
  ap.add_argument("--nworld", type=int, default=8192)
  ap.add_argument("--points", type=int, default=1000)
  ap.add_argument("--sweep", nargs="*", choices=SWEEPS, help="also time these choices (all if none named)")
  args = ap.parse_args()
  wp.config.log_level = wp.LOG_WARNING
  device = wp.get_device()
  spec = GPU_SCENES["boat"]
  mjm = load(spec["mjcf"])
  mjd = mujoco.MjData(mjm)
  mujoco.mj_forward(mjm, mjd)
  tag = f"boat_n{args.nworld}_p{args.points}"

  m, d, hydro, hook = stage_setup(mjm, mjd, make_ocean(spec["ocean"]), args.nworld, args.points)
  times = kernel_times(m, d)
  hydro_names = ("water_plane", "submerged_volume", "point_forces", "body_wrench", "generalized_force", "add_mass", "clock", "spectrum", "rows",
                 "blend", "label", "pack", "plan", "refresh")
  total = sum(times.values())
  ours = 0.0
  for name, ms in sorted(times.items(), key=lambda kv: -kv[1]):
    mine = any(h in name for h in hydro_names)
    ours += ms if mine else 0.0
    if ms > 0.01 * total or mine:
      report(f"{tag}.kernel", name[:60], ms, "ms" + (" (hydro)" if mine else ""))
  report(tag, "step_kernels_ms", total, "ms")
  report(tag, "hydro_kernels_ms", ours, "ms")
  hydro.detach()

  kernels = (forces.water_plane_kernel, forces.submerged_volume_kernel, forces.point_forces_kernel,
             forces.body_wrench_kernel, forces.generalized_force_kernel)
  blocks = {forces.submerged_volume_kernel: hydro_module.CUDA_SURFACE_BLOCK_DIM,
            forces.point_forces_kernel: hydro_module.CUDA_POINT_BLOCK_DIM,
            forces.water_plane_kernel: hydro_module.CUDA_WORLD_BLOCK_DIM,
            forces.body_wrench_kernel: hydro_module.CUDA_WORLD_BLOCK_DIM}
  for kernel in kernels:
    print(f"kernel_props.{kernel.key} {props_text(kernel, device, blocks.get(kernel))}")
  if args.sweep is not None:
    sweep(args, set(args.sweep or SWEEPS), mjm, mjd, spec, device)


def sweep(args, which, mjm, mjd, spec, device):
  """Block sizes, cluster sizes and register caps of the hydro stage."""

  def stage(ocean_name, points):
    ocean = make_ocean(spec["ocean"]) if ocean_name == "fft" else mjfloat.Ocean.calm()
    m, d, hydro, hook = stage_setup(mjm, mjd, ocean, args.nworld, points)
    ms = 1e3 * graph_time(lambda: hook._passive(m, d), device)
    hydro.detach()
    return ms

  point_block, surface_block = hydro_module.CUDA_POINT_BLOCK_DIM, hydro_module.CUDA_SURFACE_BLOCK_DIM
  for ocean_name in ("fft", "calm") if "blocks" in which else ():
    for block in (32, 64, 128):  # the triangle kernel's lanes, at one point per body
      hydro_module.CUDA_SURFACE_BLOCK_DIM = block
      report(f"stage_{ocean_name}_n{args.nworld}_p1_surface_b{block}", "ms", stage(ocean_name, 1), "ms")
    hydro_module.CUDA_SURFACE_BLOCK_DIM = surface_block
    for block in (32, 64, 128):  # the point kernel's lanes, at the full budget
      hydro_module.CUDA_POINT_BLOCK_DIM = block
      report(f"stage_{ocean_name}_n{args.nworld}_p{args.points}_point_b{block}", "ms", stage(ocean_name, args.points), "ms")
    hydro_module.CUDA_POINT_BLOCK_DIM = point_block

  # Triangle clusters of several sizes (1: every triangle tested on its own), at one point per body.
  cluster_size = surface.CLUSTER_TRIANGLES
  for size in CLUSTER_SIZES if "clusters" in which else ():
    surface.CLUSTER_TRIANGLES = size
    report(f"stage_fft_n{args.nworld}_p1_cluster{size}", "ms", stage("fft", 1), "ms")
  surface.CLUSTER_TRIANGLES = cluster_size

  # Register caps on the point kernel (at the full budget) and on the triangle kernel (at one point per body,
  # where it dominates): fewer registers, more resident blocks, some spilling.
  caps = ((forces.point_forces_kernel, REGISTER_CAPS, args.points, point_block),
          (forces.submerged_volume_kernel, TRIANGLE_REGISTER_CAPS, 1, surface_block))
  for kernel, kernel_caps, points, block in caps if "caps" in which else ():
    default_cap = kernel.options.get("cuda_max_registers")
    for cap in kernel_caps:
      set_register_cap(kernel, cap)
      ms = stage("fft", points)
      label = f"maxreg{cap}" if cap else "uncapped"
      report(f"stage_fft_n{args.nworld}_p{points}_{kernel.key}_{label}", "ms", ms, "ms")
      print(f"{kernel.key}_{label}.props {props_text(kernel, device, block)}")
    set_register_cap(kernel, default_cap)


def set_register_cap(kernel, cap):
  """Caps the CUDA registers of ``kernel`` (None: uncapped; Warp takes no None as the option's value)."""
  if cap is None:
    kernel.options.pop("cuda_max_registers", None)
  else:
    kernel.options["cuda_max_registers"] = cap
  kernel.module.mark_modified()


def props_text(kernel, device, block) -> str:
  props = wp.get_cuda_kernel_properties(kernel, device, block_dim=block)
  return f"{props['register_count']} registers, {props['local_memory_size']} B local"


if __name__ == "__main__":
  main()
