"""The GPU path: hydro inside mujoco-warp through ``m.callback.passive``, for all worlds, on the device.

Every step runs, with no host synchronisation and no readback (so ``mujoco_warp.step`` captures in a CUDA
graph): the ocean clock from ``d.time``; the FFT refresh (kernels skip snapshots that are current); the
hydro kernels of ``Hydro.launch`` (the same kernels as the CPU path); the added mass into ``d.M`` and
``mujoco_warp.factor_m``. Times, seeds and parameters are read from device arrays, never baked in as Python
floats at capture.

The ocean clock: the FFT sea is one field shared by all worlds, each world seeing it through its seeded
offset. Its time starts at the largest ``d.time`` on the first call and then advances by the largest
per-world increase of ``d.time`` since the previous call, in whole time steps. Worlds that are reset (time
jumps back, or ahead by more than ``CLOCK_JUMP_STEPS``) do not move the sea for the others, and repeated
calls at one state (RK4 stages, extra forward calls) do not move it. Worlds with different time steps share
it too: it advances by the largest. Gerstner and calm water are analytic and need no clock: each world uses
the same clock too, so that all ocean kinds behave alike.
"""

from __future__ import annotations

import warnings
import weakref

import numpy as np
import warp as wp

from mjfloat.types import HOST_KERNEL_LOCK, PASSIVE_OFF, gravity_tilted

wp.set_module_options({"enable_backward": False})


CLOCK_JUMP_STEPS = 1000
"""A world whose time moves on by more than this many of its time steps between two calls was reset (e.g. to
a random start time): the shared sea does not follow it."""
WORLD_TIME_LIMIT = 1e9
"""s: a world's ``d.time`` beyond ±this (30 years) counts as not finite: no force and a flag, and it does not
move the clock (a finite 1e30 froze every world's sea, as the clock plus a step rounds back to itself)."""


@wp.func
def _usable_time(t: float) -> bool:
  return wp.abs(t) <= WORLD_TIME_LIMIT


@wp.kernel
def _clock_advance_kernel(
  time_in: wp.array(dtype=float),
  timestep_in: wp.array(dtype=float),
  started: wp.array(dtype=int),
  previous_out: wp.array(dtype=float),
  advance_out: wp.array(dtype=float),
  first_out: wp.array(dtype=float),
):
  """The shared clock's advance: the largest per-world increase of ``d.time``, in whole time steps of that
  world (mujoco_warp's float32 ``d.time`` moves by 0.00488 or 0.00513 s for a 5 ms step an hour in, which
  made the sea 2.3% slow there and 17% fast at 5.5 h); an increase of more than ``CLOCK_JUMP_STEPS`` steps is
  a reset and moves nothing."""
  world = wp.tid()
  t = time_in[world]
  if not _usable_time(t):
    return
  if started[0] == 0:
    wp.atomic_max(first_out, 0, t)
  elif t > previous_out[world]:
    dt = timestep_in[world % timestep_in.shape[0]]
    steps = wp.floor((t - previous_out[world]) / dt + 0.5)
    if steps >= 1.0 and steps <= float(CLOCK_JUMP_STEPS):
      wp.atomic_max(advance_out, 0, steps * dt)
  previous_out[world] = t


@wp.kernel
def _clock_commit_kernel(
  started: wp.array(dtype=int),
  advance: wp.array(dtype=float),
  first: wp.array(dtype=float),
  clock_out: wp.array(dtype=wp.float64),
):
  if started[0] == 0:
    if first[0] > -1e30:
      clock_out[0] = wp.float64(first[0])
      started[0] = 1
  else:
    clock_out[0] = clock_out[0] + wp.float64(advance[0])
  advance[0] = 0.0
  first[0] = -1e38


@wp.kernel
def _world_clock_kernel(time_in: wp.array(dtype=float), clock: wp.array(dtype=wp.float64),
                        world_clock_out: wp.array(dtype=wp.float64)):
  """Each world's ocean time: the shared clock, or NaN where the world's own time is not finite (or beyond
  ``WORLD_TIME_LIMIT``), so that the hydro kernels give that world no force and a flag, as the CPU path does
  (it had the full force)."""
  world = wp.tid()
  world_clock_out[world] = clock[0]
  if not _usable_time(time_in[world]):
    world_clock_out[world] = wp.float64(wp.nan)


@wp.kernel
def _or_flags_kernel(flags: wp.array(dtype=int), seen_out: wp.array(dtype=int)):
  world = wp.tid()
  seen_out[world] = seen_out[world] | flags[world]


@wp.kernel
def _add_mass_kernel(added_m: wp.array2d(dtype=float), m_out: wp.array2d(dtype=float)):
  """d.M += Jᵀ·M_a·J, both in MuJoCo's sparse layout."""
  world, entry = wp.tid()
  m_out[world, entry] += added_m[world, entry]


class _WorldState:
  """Device buffers of one hook for one nworld."""

  def __init__(self, hydro, nworld: int, world_base: int, device):
    self.ws = hydro.workspace(nworld, device)
    self.offsets = hydro.world_offsets(world_base + nworld, device)[world_base:world_base + nworld]
    self.started = wp.zeros(1, dtype=int, device=device)
    self.previous = wp.zeros(nworld, dtype=float, device=device)
    self.advance = wp.zeros(1, dtype=float, device=device)
    self.first = wp.full(1, -1e38, dtype=float, device=device)
    self.clock = wp.zeros(1, dtype=wp.float64, device=device)
    self.world_clock = wp.zeros(nworld, dtype=wp.float64, device=device)
    self.flags_seen = wp.zeros(nworld, dtype=int, device=device)  # the OR of every evaluation's flags


def _check_model_fields(hydro, m):
  """The mujoco_warp Model must hold the geometry the Hydro was built from (read back once, at attach):
  its surfaces and volumes are one table for all worlds. Per-world masses and inertias only change the
  inertia of the implicit drag step, which then uses the MjModel's: a warning."""
  from mjfloat.hydro import GEOMETRY_FIELDS, MODEL_FIELDS

  for field in MODEL_FIELDS:
    ours = np.asarray(hydro.built_from[field], np.float32)
    theirs = getattr(m, field).numpy().reshape((-1,) + ours.shape)
    differs = ~np.all(np.isclose(theirs, ours[None], rtol=1e-6, atol=1e-6).reshape(len(theirs), -1), axis=1)
    if not differs.any():
      continue
    where = f"in worlds {np.flatnonzero(differs)[:8].tolist()}" if len(theirs) > 1 else "there"
    if field in GEOMETRY_FIELDS:
      raise ValueError(f"m.{field} differs from the MjModel the Hydro was built from ({where}): hydro's surfaces "
                       "and volumes are built once for all worlds; change the MjModel, then rebuild the Hydro "
                       "(hydro.rebuild()) and put_model it again; per-world geometry is not supported")
    warnings.warn(f"m.{field} differs from the MjModel the Hydro was built from ({where}): buoyancy, drag and "
                  "added mass are unaffected, but the implicit drag step uses the inertia the Hydro was built from",
                  stacklevel=4)


def attached_hook(m) -> "WarpHook | None":
  """The hydro hook that is the passive callback of this mujoco_warp Model, if any."""
  hook = getattr(m.callback.passive, "__self__", None)
  return hook if isinstance(hook, WarpHook) else None


class WarpHook:
  """Hydro as the passive callback of one mujoco_warp Model (chained after any earlier one).

  Args:
    hydro: the ``Hydro``.
    m: the mujoco_warp ``Model`` (from ``mujoco_warp.put_model`` of the same MjModel).
    world_base: index of this model's first world in a larger batch sharded over devices: random
      streams and sea offsets follow the global world index, so results do not depend on the sharding.
  """

  def __init__(self, hydro, m, world_base: int = 0):
    self.hydro = hydro
    self.m = m
    self.world_base = int(world_base)
    self.device = m.opt.timestep.device
    if m.nv != hydro.model.nv or m.nbody != hydro.model.nbody:
      raise ValueError(f"the mujoco_warp Model (nv={m.nv}, nbody={m.nbody}) is not of this Hydro's MjModel "
                       f"(nv={hydro.model.nv}, nbody={hydro.model.nbody})")
    if attached_hook(m) is not None:
      raise ValueError("this mujoco_warp Model already has a Hydro attached; detach it first: "
                       "hydro.detach_model(m), or mjfloat.detach(m) where that Hydro is out of reach")
    _check_model_fields(hydro, m)
    gravity = m.opt.gravity.numpy().reshape(-1, 3)  # read back once, as the fields above
    tilted = gravity_tilted(gravity)
    if tilted.any():
      warnings.warn(f"m.opt.gravity is not along -z in worlds {np.flatnonzero(tilted)[:8].tolist()} (e.g. "
                    f"{gravity[np.flatnonzero(tilted)[0]].tolist()}): the water surface stays horizontal and hydro "
                    "uses the gravity's vertical part only (none for gravity pointing up)", stacklevel=3)
    self.tables = hydro.tables(self.device)  # the geometry m holds: a later rebuild of the Hydro leaves it
    self.states: dict[int, tuple] = {}  # id(Data) -> (weakref to it, _WorldState): own clock and outputs
    self._no_gravity = wp.zeros(1, dtype=wp.vec3, device=self.device)
    hydro.ocean.data(self.device)  # the ocean's buffers, now: built on first use inside a capture, they crashed it
    self.previous = m.callback.passive
    m.callback.passive = self._passive

  def uninstall(self):
    if self.m.callback.passive == self._passive:
      self.m.callback.passive = self.previous

  def owns(self, d) -> bool:
    entry = self.states.get(id(d))
    return entry is not None and entry[0]() is d

  def ocean_changed(self):
    """``hydro.ocean`` was replaced: its buffers and every Data's offsets into it, now, outside a capture."""
    if self.device.is_capturing:
      raise RuntimeError("mjfloat: hydro.ocean was replaced during graph capture; replace it before capturing")
    self.hydro.ocean.data(self.device)
    for _, st in self.states.values():
      st.offsets = self.hydro.world_offsets(self.world_base + len(st.offsets), self.device)[
        self.world_base:self.world_base + len(st.offsets)]

  def prepare(self, d) -> _WorldState:
    """Allocates this Data's buffers (done by the first step; must happen before capturing a graph)."""
    if self.owns(d):
      return self.states[id(d)][1]
    if self.device.is_capturing:  # on the CPU device too: a capture records the buffers' first fills and
      # replays them from host memory freed since (a segfault)
      raise RuntimeError("mjfloat: the hydro buffers for this Data do not exist yet and cannot be allocated "
                         "during graph capture; run mujoco_warp.step(m, d) once before capturing")
    for key in [k for k, (ref, _) in self.states.items() if ref() is None]:
      del self.states[key]  # Data objects that are gone
    st = _WorldState(self.hydro, d.time.shape[0], self.world_base, self.device)
    self.states[id(d)] = (weakref.ref(d), st)
    return st

  def _gravity(self, m):
    """m.opt.gravity (per world where batched), or zeros where the model disables gravity: its flags are
    fixed at capture, as mujoco_warp reads them."""
    import mujoco

    return self._no_gravity if m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_GRAVITY else m.opt.gravity

  def _passive(self, m, d):
    if self.previous is not None:
      self.previous(m, d)
    if self.device.is_cuda:
      self._evaluate(m, d)
      return
    with HOST_KERNEL_LOCK:  # Warp's CPU tile kernels share one buffer per module (``types.HOST_KERNEL_LOCK``)
      self._evaluate(m, d)

  def _evaluate(self, m, d):
    st = self.prepare(d)
    self.hydro._evaluated_by[id(d)] = self  # (at capture, for a graph: the hook it replays)
    nworld = d.time.shape[0]
    dev = self.device
    hydro = self.hydro
    wp.launch(_clock_advance_kernel, dim=nworld, inputs=[d.time, m.opt.timestep, st.started],
              outputs=[st.previous, st.advance, st.first], device=dev)
    wp.launch(_clock_commit_kernel, dim=1, inputs=[st.started, st.advance, st.first], outputs=[st.clock], device=dev)
    wp.launch(_world_clock_kernel, dim=nworld, inputs=[d.time, st.clock], outputs=[st.world_clock], device=dev)
    hydro.ocean.refresh_from_clock(st.clock, dev)
    st.ws.flags.zero_()
    hydro.launch(st.ws, ocean_time=st.world_clock, timestep=m.opt.timestep, gravity=self._gravity(m), xmat=d.xmat,
                 xipos=d.xipos,
                 ximat=d.ximat, subtree_com=d.subtree_com, cvel=d.cvel, cdof=d.cdof, cdof_dot=d.cdof_dot,
                 qvel=d.qvel, qfrc=d.qfrc_passive,
                 world_offset=st.offsets, world_base=self.world_base, device=dev, tables=self.tables)
    wp.launch(_or_flags_kernel, dim=nworld, inputs=[st.ws.flags], outputs=[st.flags_seen], device=dev)
    if hydro.option.added_mass and m.nv:
      import mujoco_warp

      wp.launch(_add_mass_kernel, dim=(nworld, d.M.shape[1]), inputs=[st.ws.added_m], outputs=[d.M], device=dev)
      mujoco_warp.factor_m(m, d)

  # -- results (these read back; not for use inside a captured graph) -------------------------------------

  def _state(self, d) -> _WorldState:
    if self.m.callback.passive != self._passive:
      raise ValueError("hydro's passive callback is no longer this mujoco_warp Model's (m.callback.passive was "
                       "replaced), so it adds no force; attach it again")
    if int(self.m.opt.disableflags) & PASSIVE_OFF == PASSIVE_OFF:
      raise ValueError("the model's opt.disableflags disable both springs and dampers, so mujoco_warp skips the "
                       "passive stage with hydro's callback: hydro adds no force; enable either")
    if not self.owns(d):
      raise ValueError("no hydro evaluation yet for this mujoco_warp Data: step or forward it first")
    return self.states[id(d)][1]

  def wrench(self, d):
    return self._state(d).ws.wrench.numpy().reshape(d.time.shape[0], -1, 6).astype("float64")

  def submerged(self, d):
    return self._state(d).ws.submerged.numpy().astype("float64")

  def flags(self, d):
    return self._state(d).ws.flags.numpy()

  def flags_seen(self, d):
    """The OR of the flags of every evaluation of this Data so far, per world (``mjfloat.rollout``'s)."""
    return self._state(d).flags_seen.numpy()

