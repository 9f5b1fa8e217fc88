"""The CPU path: a C-level passive-force trampoline that runs the hydro kernels on Warp's CPU device.

``mjcb_passive`` is process-global, and MuJoCo also calls it while compiling models, on internal structs
that have no Python wrapper. A Python function installed there breaks every later compile, so the hook is a
``ctypes`` function pointer that receives raw ``mjModel*``/``mjData*``, looks the model up by address and
returns at once for models without hydro (after chaining any earlier C callback). Arrays of a raw mjData
are read through the offsets of their pointers inside the struct, found once by matching the pointers of a
known ``MjData``. Every MjData of an attached model gets hydro, including ones made after ``attach()``:
the viewer's, dm_control's and ``mujoco.rollout``'s.

The callback keeps no state that changes the physics: its random points are a function of the simulation
time, and the added mass goes into the mass matrix, which the callback first rebuilds from the position
stage's outputs with ``mj_makeM`` and refactors after with ``mj_factorM``: whether a matrix already holds it
cannot be told from the matrix (the velocity stage rerun without the position stage, a copied MjData, a
tree asleep).
Threads: evaluations of every hook take turns under ``types.HOST_KERNEL_LOCK``, so ``mujoco.rollout`` with
several threads is correct but runs the hydro part one data at a time. Staging and workspace could be had
per thread, but Warp 1.19's CPU tile kernels share one static buffer per module for their "shared" memory,
so two running at once corrupt each other (see ``HOST_KERNEL_LOCK``).
"""

from __future__ import annotations

import collections
import ctypes
import functools
import math
import os
import threading
import warnings

import mujoco
import numpy as np
import warp as wp

from mjfloat.forces import FLAG_CALLBACK_FAILED
from mjfloat.types import HOST_KERNEL_LOCK, PASSIVE_OFF, POSITION_LIMIT, gravity_tilted


_PASSIVE = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_void_p)
_GRAVITY_OFF = int(mujoco.mjtDisableBit.mjDSBL_GRAVITY)

# mjData fields the hooks read (name: (width per row, rows by model size)).
_FIELDS = {
  "xmat": (9, "nbody"), "xipos": (3, "nbody"), "ximat": (9, "nbody"),
  "subtree_com": (3, "nbody"), "cvel": (6, "nbody"), "cdof": (6, "nv"), "cdof_dot": (6, "nv"), "qvel": (1, "nv"),
  "qfrc_passive": (1, "nv"), "M": (1, "nC"),
}
_VIEW_CACHE = 1024
"""Raw mjData views kept per hook (one per live MjData, about 2 kB; older ones are rebuilt on demand, which
took 15–30 µs a call here with 200 MjData stepped in turn against a cap of 64)."""
_RESULT_CACHE = 4096
"""Last results kept per hook, one per MjData, for ``wrench``/``submerged``/``flags`` (a few hundred bytes
each): vectorised environments of thousands of MjData keep theirs. Freed MjData cannot be told apart from
live ones here, so the oldest results go beyond this count."""


def _libmujoco() -> ctypes.CDLL:
  folder = os.path.dirname(mujoco.__file__)
  name = next(f for f in os.listdir(folder) if f.startswith("libmujoco.so") or (f.startswith("libmujoco") and f.endswith(".dylib")))
  lib = ctypes.CDLL(os.path.join(folder, name))
  for function in (lib.mj_makeM, lib.mj_factorM, lib.mj_projectConstraint):
    function.argtypes = [ctypes.c_void_p, ctypes.c_void_p]
    function.restype = None
  return lib


class _Layout:
  """Byte offsets, inside mjData, of the time and of the array pointers the hook reads.

  mjData ends with one pointer per array, declared in the order ``mujoco.introspect`` lists. Arrays of
  size zero alias their neighbours, so a pointer value alone is ambiguous: the offset of ``qpos`` is taken
  as the candidate for which every other field's pointer sits where the declaration order puts it."""

  def __init__(self):
    from mujoco.introspect import structs

    names = [f.name for f in structs.STRUCTS["mjData"].fields]
    first = names.index("qpos")
    model = mujoco.MjModel.from_xml_string(
      "<mujoco><worldbody><body><freejoint/><geom size='.1'/></body></worldbody></mujoco>")
    data = mujoco.MjData(model)
    data.time = 1234.5678910111213  # a sentinel
    base = data._address
    span = 8 * (len(names) - first)
    limit = 1 << 22
    offset = 0
    while offset < limit:
      chunk = np.frombuffer(ctypes.string_at(base + offset, 512), np.uint64)  # < the pointer table: no overread
      for hit in np.nonzero(chunk == np.uint64(data.qpos.ctypes.data))[0]:
        qpos_at = offset + 8 * int(hit)
        offsets = {n: qpos_at + 8 * (names.index(n) - first) for n in _FIELDS}
        table = np.frombuffer(ctypes.string_at(base + qpos_at, span), np.uint64)
        if all(table[(offsets[n] - qpos_at) // 8] == getattr(data, n).ctypes.data for n in _FIELDS):
          time_at = qpos_at - 8 * (names.index("qpos") - names.index("time")) - 8  # energy is mjtNum[2]
          if ctypes.c_double.from_address(base + time_at).value != data.time:
            raise RuntimeError(f"mjfloat could not locate mjData.time in mujoco {mujoco.__version__}")
          offsets["time"] = time_at
          self.offsets = offsets
          pointers = [offsets[n] for n in _FIELDS]
          # The span of mjData's pointer table that holds the fields' pointers: read as one string, it is an
          # MjData's identity (11 ctypes reads took 3.6 µs a call, more than this whole read). It must hold
          # no pointer into the arena, which moves with the number of contacts and constraints.
          first_pointer = min(pointers)
          self.pointer_span = (first_pointer, max(pointers) + 8 - first_pointer)
          self.pointer_index = [(o - first_pointer) // 8 for o in pointers]
          self._check_span_is_fixed()
          return
      offset += 512
    raise RuntimeError(f"mjfloat could not locate the mjData arrays in mujoco {mujoco.__version__}")

  def _check_span_is_fixed(self):
    model = mujoco.MjModel.from_xml_string(
      "<mujoco><worldbody><geom type='plane' size='5 5 .1'/><body pos='0 0 .05'><freejoint/>"
      "<geom type='box' size='.1 .1 .1'/></body></worldbody></mujoco>")
    data = mujoco.MjData(model)
    start, length = self.pointer_span
    spans = []
    for height in (0.05, 1.0):  # resting on the plane (4 contacts), then in the air (none)
      data.qpos[2] = height
      mujoco.mj_forward(model, data)
      spans.append(ctypes.string_at(data._address + start, length))
    if spans[0] != spans[1]:
      raise RuntimeError(f"mjfloat: in mujoco {mujoco.__version__} the mjData pointers it reads move with the "
                         "contacts; this version of mjfloat does not support it")


_layout: _Layout | None = None
_registry: dict[int, "CpuHook"] = {}
_registry_lock = threading.Lock()
_previous = None
_c_previous = None


def _trampoline(m_ptr, d_ptr):
  if _c_previous is not None:
    _c_previous(m_ptr, d_ptr)
  hook = _registry.get(m_ptr)
  if hook is not None:
    hook(m_ptr, d_ptr)


_c_trampoline = _PASSIVE(_trampoline)


def attached_hook(model: mujoco.MjModel) -> "CpuHook | None":
  """The hook attached to this MjModel on the CPU path, if any."""
  return _registry.get(model._address)


class CpuHook:
  """Hydro on every MjData of one MjModel, through the shared trampoline."""

  def __init__(self, hydro, world: int = 0):
    global _layout
    if _layout is None:
      _layout = _Layout()
    self.hydro = hydro
    self.model = hydro.model
    self.opt = hydro.model.opt  # a view of the model's options, read every call
    self.address = hydro.model._address
    self.lib = _libmujoco()
    m = self.model
    self.sizes = {"nbody": m.nbody, "nv": m.nv, "nC": m.nC}
    self.device = wp.get_device("cpu")
    self.ws = hydro.workspace(1, self.device)
    self.world = int(world)
    stage = lambda shape, dtype: wp.zeros(shape, dtype=dtype, device=self.device)  # noqa: E731
    self.stage = {
      "xmat": stage((1, m.nbody), wp.mat33),
      "xipos": stage((1, m.nbody), wp.vec3), "ximat": stage((1, m.nbody), wp.mat33),
      "subtree_com": stage((1, m.nbody), wp.vec3), "cvel": stage((1, m.nbody), wp.spatial_vector),
      "cdof": stage((1, max(m.nv, 1)), wp.spatial_vector), "cdof_dot": stage((1, max(m.nv, 1)), wp.spatial_vector),
      "qvel": stage((1, max(m.nv, 1)), float),
    }
    # On the CPU device .numpy() is a view of the same memory: the copies below land in the kernels' inputs.
    self.stage_np = {k: v.numpy().reshape(v.shape[1], -1) for k, v in self.stage.items()}
    self.time64 = wp.zeros(1, dtype=wp.float64, device=self.device)
    self.timestep = wp.array([m.opt.timestep], dtype=float, device=self.device)
    self.gravity = wp.zeros(1, dtype=wp.vec3, device=self.device)
    self.qfrc = wp.zeros((1, max(m.nv, 1)), dtype=float, device=self.device)
    self.views: collections.OrderedDict = collections.OrderedDict()
    self.results: collections.OrderedDict = collections.OrderedDict()
    self.errors = 0
    self.sleep_policy: dict[int, int] = {}  # of the trees kept awake (``_keep_awake``), restored on uninstall
    self.broken: BaseException | None = None  # the error of a rebuild for the model as it is now
    self.nan_steps = 0
    self.warned_gravity = set()  # the kinds of gravity off −z warned of: 'tilted', 'up'
    self.gravity_checked = b""  # the bytes of the last opt.gravity checked by gravity_tilted
    self.last_error: BaseException | None = None
    self._watch_model()
    self._record()
    self.np = {"time64": self.time64.numpy(), "timestep": self.timestep.numpy(), "gravity": self.gravity.numpy(),
               "qfrc": self.qfrc.numpy()[0, :m.nv],
               "flags": self.ws.flags.numpy(), "added_m": self.ws.added_m.numpy()[0, :m.nC],
               "wrench": self.ws.wrench.numpy()[0], "submerged": self.ws.submerged.numpy()[0]}

  def _watch_model(self):
    """Views of the model fields the tables come from, and their bytes when the tables were built (comparing
    them costs ~1 µs a step)."""
    from mjfloat.hydro import MODEL_FIELDS, SHAPE_FIELDS

    watched = MODEL_FIELDS + SHAPE_FIELDS
    self.model_views = [getattr(self.model, f) for f in watched]
    self.model_bytes = [self.hydro.built_from[f].tobytes() for f in watched]

  def launcher(self):
    """One evaluation's kernel launches on the staging arrays, as a call with no arguments (what ``_record``
    captures; ``benchmarks/profile_cpu.py`` captures it kernel by kernel)."""
    return functools.partial(self.hydro.launch, self.ws, ocean_time=self.time64, timestep=self.timestep,
                             gravity=self.gravity, qfrc=self.qfrc, world_offset=self.offset, world_base=self.world,
                             device=self.device, **self.stage)

  def _record(self):
    """Captures the kernel launches on the staging arrays into a CPU graph, replayed every call, for the
    ocean and tables in use; ``hydro.ocean`` may be replaced between steps, and the model's geometry and
    inertia changed (the tables are then rebuilt), which captures them again. A replay is one
    native call (3 µs here for the five kernels), where launching them from Python packs every argument of
    each one anew (30 µs, more than the kernels of a 500-point body)."""
    self.ocean = self.hydro.ocean
    self.offset = self.hydro.world_offsets(self.world + 1, self.device)[self.world:]  # they depend on the sea
    launch = self.launcher()
    # Run once first: on the CPU device a capture records launches and copies without running them, so
    # whatever is built on first use (tables, ocean state) must not be built inside it. Each call starts
    # from zeroed qfrc and flags, so this run leaves nothing behind.
    with HOST_KERNEL_LOCK:
      launch()
      with wp.ScopedCapture(device=self.device) as capture:
        launch()
    self.graph = capture.graph

  # -- installation ----------------------------------------------------------------------------------------

  def install(self):
    global _previous, _c_previous
    with _registry_lock:
      if self.address in _registry:
        raise ValueError("this MjModel already has a Hydro attached on the CPU path; detach it first: "
                         "hydro.detach(), or mjfloat.detach(model) where that Hydro is out of reach")
      current = mujoco.get_mjcb_passive()
      if _registry and current is not _c_trampoline:
        # Another library replaced the trampoline since the first attach: chain its callback from now on,
        # and restore it, not the one before, on the last detach.
        warnings.warn("another passive callback replaced mjfloat's since its first attach(); mjfloat now calls "
                      "it before its own for every model (a Python one is not called: it cannot run inside "
                      "model compilation)", stacklevel=3)
        _previous = None
      if current is not _c_trampoline:
        if _previous is None:
          _previous = current
        if current is not None and not isinstance(current, ctypes._CFuncPtr):
          warnings.warn("an earlier Python passive callback is set; it is restored on detach() but not called "
                        "while hydro is attached (a Python callback cannot run inside model compilation)",
                        stacklevel=3)
        _c_previous = current if isinstance(current, ctypes._CFuncPtr) else None
        mujoco.set_mjcb_passive(_c_trampoline)
      _registry[self.address] = self
    self._keep_awake()

  def _keep_awake(self):
    """Trees that carry floating bodies never sleep while hydro is attached (``tree_sleep_policy``, restored
    on detach): MuJoCo's island sleeping froze a box on calm water before it reached its draft, and, asleep,
    its tree skipped ``mj_makeM``, so the added mass piled up in its mass matrix step after step."""
    tree = self.model.body_treeid[[b.body_id for b in self.hydro.bodies]]
    self.sleep_policy = {int(t): int(self.model.tree_sleep_policy[t]) for t in np.unique(tree[tree >= 0])}
    for t in self.sleep_policy:
      self.model.tree_sleep_policy[t] = mujoco.mjtSleepPolicy.mjSLEEP_NEVER

  def uninstall(self):
    global _previous, _c_previous
    for t, policy in self.sleep_policy.items():
      self.model.tree_sleep_policy[t] = policy
    with _registry_lock:
      if _registry.get(self.address) is self:
        del _registry[self.address]
      if not _registry:
        if mujoco.get_mjcb_passive() is _c_trampoline:  # else another library's callback replaced it: keep that
          mujoco.set_mjcb_passive(_previous)
        _previous = _c_previous = None

  # -- evaluation ------------------------------------------------------------------------------------------

  def _key(self, d_ptr: int) -> tuple:
    """Identity of a live mjData: its address and the bytes of its array pointers. A new MjData that reuses
    both the address and the buffer of a freed one is indistinguishable here: until its first evaluation,
    ``wrench`` returns its predecessor's last result."""
    start, length = _layout.pointer_span
    return d_ptr, ctypes.string_at(d_ptr + start, length)

  def _views(self, key: tuple) -> dict:
    views = self.views.get(key)
    if views is None:
      table = np.frombuffer(key[1], np.uint64)
      ptrs = [int(table[i]) for i in _layout.pointer_index]
      views = {}
      for (name, (width, rows)), ptr in zip(_FIELDS.items(), ptrs):
        n = self.sizes[rows] * width
        buf = (ctypes.c_double * max(n, 1)).from_address(ptr) if ptr else (ctypes.c_double * 1)()
        views[name] = np.frombuffer(buf, np.float64, count=n).reshape(-1, width) if n else np.zeros((0, width))
      views["qfrc_passive"], views["M"] = views["qfrc_passive"][:, 0], views["M"][:, 0]  # 1-D: added into
      views["staged"] = [(arr, views[name]) for name, arr in self.stage_np.items() if len(views[name])]
      self.views[key] = views
      while len(self.views) > _VIEW_CACHE:
        self.views.popitem(last=False)
    return views

  def __call__(self, m_ptr: int, d_ptr: int):
    try:
      with HOST_KERNEL_LOCK:
        self._evaluate(m_ptr, d_ptr)
    except Exception as exc:  # never raise through C
      self.errors += 1
      if repr(exc) != repr(self.last_error):  # each new failure warns once, not every step
        warnings.warn(f"mjfloat hydro callback failed and adds no force: {exc!r}", RuntimeWarning)
      self.last_error = exc
      try:  # what wrench() and flags() then read for this MjData: no force, and why
        self._keep_result(self._key(d_ptr), np.zeros_like(self.np["wrench"]), np.zeros_like(self.np["submerged"]),
                          FLAG_CALLBACK_FAILED)
      except Exception:  # noqa: BLE001 -- an unreadable mjData: nothing to record
        pass

  def _keep_result(self, key: tuple, wrench: np.ndarray, submerged: np.ndarray, flags: int):
    self.results[key] = (wrench, submerged, flags)
    self.results.move_to_end(key)
    while len(self.results) > _RESULT_CACHE:
      self.results.popitem(last=False)

  def _evaluate(self, m_ptr: int, d_ptr: int):
    key = self._key(d_ptr)
    views = self._views(key)
    t = ctypes.c_double.from_address(d_ptr + _layout.offsets["time"]).value
    for staged, field in views["staged"]:
      np.copyto(staged, field)
    a = self.np
    a["time64"][0] = t
    opt = self.opt  # the user may change these after attach()
    a["timestep"][0] = opt.timestep
    gravity = opt.gravity
    gravity_off = opt.disableflags & _GRAVITY_OFF
    a["gravity"][0] = 0.0 if gravity_off else gravity
    if not gravity_off and gravity.tobytes() != self.gravity_checked:
      self.gravity_checked = gravity.tobytes()  # once per value: the check took a third of a calm body's call
      kind = "up" if gravity[2] > 0.0 else "tilted"
      if gravity_tilted(gravity) and kind not in self.warned_gravity:
        self.warned_gravity.add(kind)  # Hydro() refuses such gravity; this one came after attach(): once a kind
        warnings.warn(f"mjfloat: opt.gravity is {gravity.tolist()}, not along -z: the water surface stays "
                      "horizontal and hydro uses the gravity's vertical part only"
                      + (", none for gravity pointing up: no buoyancy, drag only" if kind == "up" else ""),
                      RuntimeWarning)
    hydro = self.hydro
    if [v.tobytes() for v in self.model_views] != self.model_bytes:  # domain randomization
      try:
        hydro.rebuild()
      except Exception as exc:
        self.broken = exc  # until the model changes again: a rebuild can take seconds, so it is not retried
        self.model_bytes = [v.tobytes() for v in self.model_views]
        raise
      self.broken = None
      self._watch_model()
      self._record()
    elif self.broken is not None:
      raise self.broken
    elif hydro.ocean is not self.ocean:
      self._record()
    if math.isfinite(t):
      hydro.ocean.refresh(t, self.device, clock=key)
    a["qfrc"][:] = 0.0
    a["flags"][0] = 0
    wp.capture_launch(self.graph)
    flags = int(a["flags"][0])
    if flags:
      self.nan_steps += 1
      if self.nan_steps == 1:
        warnings.warn(f"mjfloat: non-finite state or force at t={t} (flags {flags}; a centre of mass beyond "
                      f"±{float(POSITION_LIMIT):.0e} m counts as not finite); hydro adds no force for the affected "
                      "bodies this step", RuntimeWarning)
    if self.model.nv:
      views["qfrc_passive"] += a["qfrc"]
      if hydro.option.added_mass:
        self.lib.mj_makeM(m_ptr, d_ptr)  # the rigid matrix afresh (its crb from cinert), then the added mass
        views["M"] += a["added_m"]
        self.lib.mj_factorM(m_ptr, d_ptr)
        if mujoco.mj_isDual(self.model):  # PGS and noslip use efc_AR = J·M⁻¹·Jᵀ, computed before this stage
          self.lib.mj_projectConstraint(m_ptr, d_ptr)
    self._keep_result(key, a["wrench"].copy(), a["submerged"].copy(), flags)

  # -- results ---------------------------------------------------------------------------------------------

  def _result(self, data: mujoco.MjData):
    if mujoco.get_mjcb_passive() is not _c_trampoline:
      raise ValueError("mjfloat's passive callback is no longer installed: another library replaced it with "
                       "mujoco.set_mjcb_passive, so hydro adds no force; hydro.detach() then hydro.attach() "
                       "installs it again, calling that library's callback first")
    if self.opt.disableflags & PASSIVE_OFF == PASSIVE_OFF:
      raise ValueError("the model's opt.disableflags now disable both springs and dampers, so MuJoCo skips the "
                       "passive stage with hydro's callback: hydro adds no force; enable either")
    if data.model._address != self.address:
      raise ValueError("this MjData is of another MjModel than the one hydro is attached to (a copy of it has "
                       "no hydro: attach a Hydro to the copy)")
    try:
      return self.results[self._key(data._address)]
    except KeyError:
      raise ValueError("no hydro evaluation yet for this MjData: call mujoco.mj_forward or mj_step first (results "
                       f"are kept for the last {_RESULT_CACHE} MjData evaluated; and MuJoCo skips the passive "
                       "callback where opt.disableflags disables both springs and dampers)") from None

  def wrench(self, data) -> np.ndarray:
    return self._result(data)[0].astype(np.float64)

  def submerged(self, data) -> np.ndarray:
    return self._result(data)[1].astype(np.float64)

  def flags(self, data) -> int:
    return self._result(data)[2]
