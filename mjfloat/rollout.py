"""Batched rollouts on mujoco-warp with hydro, sharded over every given Warp device.

Each device holds its own model, data, hydro hook and captured CUDA graph of ``record_every`` steps; the
worlds are split in contiguous shards, and each shard's hook is told the global index of its first world,
so random streams and sea offsets, and therefore the trajectories, do not depend on the number of devices.
Recorded fields are copied back between graph launches, which is the only host traffic.
"""

from __future__ import annotations

import copy
import dataclasses

import mujoco
import numpy as np
import warp as wp
from tqdm.auto import tqdm

from mjfloat.hydro import Hydro


@dataclasses.dataclass
class _Shard:
  device: wp.context.Device
  start: int
  nworld: int
  m: object
  d: object
  graph: object = None


def _devices(devices):
  if devices is None:
    return [wp.get_device()]
  if devices == "all":
    cuda = wp.get_cuda_devices()
    return cuda if cuda else [wp.get_device("cpu")]
  if isinstance(devices, (str, wp.Device)):  # one device, e.g. "cuda:1" or "cpu"
    devices = [devices]
  if not len(devices):
    raise ValueError('devices is empty: give None (the current device), "all", or a list of Warp devices')
  return [wp.get_device(d) for d in devices]


def rollout(model: mujoco.MjModel, hydro: Hydro | None, nworld: int, nstep: int, *, data: mujoco.MjData | None = None,
            ctrl: np.ndarray | None = None, record: tuple[str, ...] = ("qpos",), record_every: int = 1,
            devices=None, graph: bool = True, progress: bool = True) -> dict[str, np.ndarray]:
  """Steps ``nworld`` copies of ``model`` (starting from ``data``, or the model's reference state) for
  ``nstep`` steps with hydro forces, and returns the recorded Data fields.

  Args:
    model: the ``mujoco.MjModel``.
    hydro: the ``Hydro`` of that model (None: no water).
    nworld: number of worlds.
    nstep: number of steps.
    data: initial state for every world (not modified).
    ctrl: constant controls, (nu,) or (nworld, nu).
    record: mujoco_warp Data fields to record, e.g. ("qpos", "qvel", "time").
    record_every: steps between records (and the length of the captured graph).
    devices: Warp devices to shard the worlds over: None (the current device), "all" (every CUDA
      device), or a list.
    graph: capture and replay a CUDA graph on CUDA devices.
    progress: show a tqdm progress bar.

  Returns:
    {field: array of shape (nstep // record_every, nworld, ...)}, plus "flags" (nworld,), the OR of the
    hydro flags of each world over the run (see ``forces.FLAG_*``).
  """
  import mujoco_warp

  if hydro is not None and not isinstance(hydro, Hydro):
    raise ValueError(f"hydro must be a mjfloat.Hydro (or None for no water), got {type(hydro).__name__}")
  for name, value in (("nworld", nworld), ("nstep", nstep), ("record_every", record_every)):
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
      raise ValueError(f"{name} must be an int, got {value!r}")
  if data is not None and (data.qpos.shape != (model.nq,) or data.qvel.shape != (model.nv,)):
    raise ValueError(f"data is not an MjData of this model (nq={data.qpos.shape[0]}, nv={data.qvel.shape[0]}; the "
                     f"model has nq={model.nq}, nv={model.nv})")
  if nworld < 1 or nstep < 1 or record_every < 1:
    raise ValueError(f"nworld, nstep and record_every must be >= 1, got {nworld}, {nstep}, {record_every}")
  if nstep < record_every:
    raise ValueError(f"nstep ({nstep}) is less than record_every ({record_every}): nothing would be recorded; "
                     "take nstep >= record_every")
  if nstep % record_every:
    raise ValueError(f"nstep ({nstep}) is not a multiple of record_every ({record_every}): the last "
                     f"{nstep % record_every} steps would not run; take nstep = {nstep - nstep % record_every} or "
                     f"{nstep - nstep % record_every + record_every}")
  if isinstance(record, str):  # one field
    record = (record,)
  if len(set(record)) != len(record):
    raise ValueError(f"record names a field twice: {list(record)}")
  known = {f.name for f in dataclasses.fields(mujoco_warp.Data)}
  for field in record:
    if field not in known:
      raise ValueError(f"record names '{field}', which mujoco_warp Data does not have; e.g. qpos, qvel, time, "
                       "xpos, sensordata")
  if ctrl is not None:
    ctrl = np.asarray(ctrl, np.float32)
    if ctrl.shape not in ((model.nu,), (nworld, model.nu)):
      raise ValueError(f"ctrl must have shape (nu,) = ({model.nu},) or (nworld, nu) = ({nworld}, {model.nu}), "
                       f"got {ctrl.shape}")
  devs = _devices(devices)
  if len(devs) > nworld:
    devs = devs[:nworld]
  # The derived fields (xpos, ...) that put_data copies, of the start state, on a copy: the caller's MjData
  # stays as it was (mj_forward would also run an attached CPU hook on it).
  data = mujoco.MjData(model) if data is None else copy.copy(data)
  mujoco.mj_forward(model, data)
  bounds = np.linspace(0, nworld, len(devs) + 1).round().astype(int)
  shards: list[_Shard] = []
  try:
    return _run(model, hydro, data, ctrl, record, record_every, nworld, nstep, graph, progress, devs, bounds, shards)
  finally:
    if hydro is not None:  # every hook this call attached, also when it fails part way
      for sh in shards:
        if any(hook.m is sh.m for hook in hydro._warp_hooks):
          hydro.detach_model(sh.m)


def _run(model, hydro, data, ctrl, record, record_every, nworld, nstep, graph, progress, devs, bounds, shards):
  import mujoco_warp

  for dev, lo, hi in zip(devs, bounds[:-1], bounds[1:]):
    with wp.ScopedDevice(dev):
      m = mujoco_warp.put_model(model)
      d = mujoco_warp.put_data(model, data, nworld=int(hi - lo))
      if ctrl is not None:
        c = np.broadcast_to(ctrl, (nworld, model.nu))[lo:hi]
        d.ctrl.assign(np.ascontiguousarray(c))
      for f in record:
        value = getattr(d, f)
        if not isinstance(value, wp.array) or value.shape[0] != d.time.shape[0]:
          raise ValueError(f"record names '{f}', which is not an array with a row per world in mujoco_warp Data; "
                           "e.g. qpos, qvel, time, xpos, sensordata")
      shards.append(_Shard(dev, int(lo), int(hi - lo), m, d))
      if hydro is not None:
        hydro.attach(m, world=int(lo))
  for sh in shards:
    with wp.ScopedDevice(sh.device):
      if hydro is not None:
        hydro._hook_for_model(sh.m).prepare(sh.d)
      # Warm-up on a scratch copy: compiles every kernel without advancing the recorded worlds.
      mujoco_warp.step(sh.m, mujoco_warp.put_data(model, data, nworld=sh.nworld))
      if graph and sh.device.is_cuda:
        with wp.ScopedCapture(device=sh.device) as cap:
          for _ in range(record_every):
            mujoco_warp.step(sh.m, sh.d)
        sh.graph = cap.graph
  nrec = nstep // record_every
  out = {f: [] for f in record}
  flags = np.zeros(nworld, np.int32)
  bar = tqdm(total=nrec * record_every, disable=not progress, desc="rollout", unit="step")
  try:
    for _ in range(nrec):
      for sh in shards:
        with wp.ScopedDevice(sh.device):
          if sh.graph is not None:
            wp.capture_launch(sh.graph)
          else:
            for _ in range(record_every):
              mujoco_warp.step(sh.m, sh.d)
      for f in record:
        out[f].append(np.concatenate([getattr(sh.d, f).numpy() for sh in shards]))
      bar.update(record_every)
  finally:
    bar.close()
  if hydro is not None:  # every evaluation's, not only those at the records
    flags = np.concatenate([hydro._hook_for_model(sh.m).flags_seen(sh.d) for sh in shards]).astype(np.int32)
  result = {f: np.stack(v) for f, v in out.items()}
  result["flags"] = flags
  return result
