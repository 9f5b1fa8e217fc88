"""CPU soak: the fleet (25 floating bodies) in a storm for a long simulated time on the CPU path (MuJoCo C
with the hydro callback on Warp's CPU device). Reports NaN steps, MuJoCo's resets, the largest speed, the
mechanical energy proxy and the hydro flags seen.

  python benchmarks/soak_cpu.py [--seconds 3600] [--quick] [--energy-every 20]

Energy proxy, every ``--energy-every`` steps after ``mj_forward``: kinetic ½·qvel·M·qvel by ``mj_mulM``
(M as the callback leaves it, i.e. with mjfloat's added-mass diagonal) plus the gravitational potential
Σ m_b·g·z_b of every body; the hydrostatic potential is not in it, so it is a proxy, not a conserved sum.
"""

import argparse
import time

import mujoco
import numpy as np
import warp as wp

wp.config.log_level = wp.LOG_WARNING  # before mjfloat initialises Warp: no banner in the report

from tqdm import tqdm  # noqa: E402

import mjfloat  # noqa: E402
from common import report  # noqa: E402
from scenes import MODELS  # noqa: E402

QUICK_SECONDS = 30.0
"""Simulated duration of ``--quick``, s."""

HS = 4.0
"""Significant wave height of the storm, m."""

OCEAN_SIZE = 512.0
"""FFT patch edge, m (more than twice the peak wavelength at Hs 4 m)."""

OCEAN_RESOLUTION = 256
"""FFT cells per patch edge."""

BAR_EVERY = 200
"""Steps between progress-bar updates."""

RESET_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                  mujoco.mjtWarning.mjWARN_BADQACC)
"""MuJoCo warnings after which it resets the data: a NaN or a divergence it hid."""


def energy(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[float, float]:
  """(kinetic, gravitational potential) in J at the current state; runs mj_forward (and so the callback)."""
  mujoco.mj_forward(model, data)
  mv = np.zeros(model.nv)
  mujoco.mj_mulM(model, data, mv, data.qvel)
  kinetic = 0.5 * float(data.qvel @ mv)
  g = -float(model.opt.gravity[2])
  potential = float(np.sum(model.body_mass * g * data.xipos[:, 2]))
  return kinetic, potential


def main():
  ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
  ap.add_argument("--seconds", type=float, default=3600.0, help="simulated duration, s")
  ap.add_argument("--quick", action="store_true", help=f"{QUICK_SECONDS:g} s of simulated time")
  ap.add_argument("--energy-every", type=int, default=20, help="steps between energy samples")
  args = ap.parse_args()
  if args.quick:
    args.seconds = QUICK_SECONDS
  wp.init()
  wp.set_device("cpu")
  model = mjfloat.compile_model(MODELS / "fleet.xml")
  ocean = mjfloat.Ocean.fft(hs=HS, size=OCEAN_SIZE, resolution=OCEAN_RESOLUTION)
  hydro = mjfloat.Hydro(model, ocean=ocean).attach()
  data = mujoco.MjData(model)
  steps = int(round(args.seconds / model.opt.timestep))
  print(f"# fleet ({len(hydro.bodies)} floating bodies, nv {model.nv}) in {ocean!r}, Tp {ocean.peak_period:.2f} s, "
        f"dt {model.opt.timestep} s, {args.seconds:g} s simulated, CPU path (Warp {wp.get_device()})")
  kinetic0, potential0 = energy(model, data)
  e_first = e_max = kinetic0 + potential0
  ke_max = kinetic0
  nan_steps = 0
  max_qvel = 0.0
  flags_seen = 0
  flagged_steps = 0
  t0 = time.perf_counter()
  with tqdm(total=steps, unit="step", mininterval=2.0, smoothing=0.05) as bar:
    for i in range(steps):
      mujoco.mj_step(model, data)
      if not (np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))):
        nan_steps += 1
      else:
        max_qvel = max(max_qvel, float(np.abs(data.qvel).max()))
      flags = hydro.flags(data)
      flags_seen |= flags
      flagged_steps += bool(flags)
      if (i + 1) % args.energy_every == 0:
        kinetic, potential = energy(model, data)
        e_max = max(e_max, kinetic + potential)
        ke_max = max(ke_max, kinetic)
      if (i + 1) % BAR_EVERY == 0:
        bar.update(BAR_EVERY)
    bar.update(steps - bar.n)
  wall = time.perf_counter() - t0
  kinetic, potential = energy(model, data)
  hook = hydro._cpu_hook
  resets = sum(int(data.warning[w].number) for w in RESET_WARNINGS)
  report("soak_cpu", "simulated_s", data.time, "s")
  report("soak_cpu", "steps", steps)
  report("soak_cpu", "wall_s", wall, "s")
  report("soak_cpu", "realtime_factor", data.time / wall)
  report("soak_cpu", "nan_steps", nan_steps)
  report("soak_cpu", "mujoco_resets", resets)
  report("soak_cpu", "max_abs_qvel", max_qvel)
  report("soak_cpu", "initial_energy_J", e_first, "J")
  report("soak_cpu", "max_energy_J", e_max, "J")
  report("soak_cpu", "final_energy_J", kinetic + potential, "J")
  report("soak_cpu", "max_kinetic_J", ke_max, "J")
  report("soak_cpu", "final_kinetic_J", kinetic, "J")
  report("soak_cpu", "hydro_flags_or", flags_seen)
  report("soak_cpu", "hydro_flagged_steps", flagged_steps)
  report("soak_cpu", "hydro_callback_errors", hook.errors)
  com = data.xipos[[b.body_id for b in hydro.bodies]]  # at the end of the run: every body still near the surface
  report("soak_cpu", "max_abs_com_z_m", float(np.abs(com[:, 2]).max()), "m")
  hydro.detach()


if __name__ == "__main__":
  main()
