"""``Hydro``: the floating-body model of one MuJoCo model, and the launch sequence both hooks share.

Build: configuration (MJCF ``<custom>`` fields, then Python overrides) → triangle tables per floating body
(``surface``) → point strata (``sampling``) → device tables. Evaluate, for every world at once:
``water_plane_kernel`` → ``submerged_volume_kernel`` and ``point_forces_kernel`` (each tile-reduced per
body) → ``body_wrench_kernel`` → ``generalized_force_kernel``.
The CPU hook (``cpu.py``) runs this on Warp's CPU device with one world, the Warp hook (``warp.py``)
on the model's device with all of them: the same kernels, so the two paths agree.
"""

from __future__ import annotations

import dataclasses
import dis
import sys
import warnings

import mujoco
import numpy as np
import warp as wp

from mjfloat import forces, mjcf, potential, sampling, surface
from mjfloat.ocean import Ocean
from mjfloat.types import PASSIVE_OFF, GerstnerWave, HydroOption, OceanKind, check_flag

CUDA_POINT_BLOCK_DIM = 32
"""Lanes per (world, body) block of the random-point kernel on CUDA: one warp (at 8192 worlds × 1000 points
on an H100, 64 lanes were within 2% of it and 128 were slower); on the CPU device one lane does the whole
body."""

CUDA_SURFACE_BLOCK_DIM = 32
"""Lanes per (world, body) block of the triangle (water-plane volume) kernel on CUDA (32, 64 and 128 were
within noise of each other; one warp shares the compiled module with the other kernels)."""

CUDA_WORLD_BLOCK_DIM = 32
"""Threads per block of the one-thread-per-(world, body) kernels on CUDA: small blocks, so that a few
thousand worlds still spread over every multiprocessor."""

WORLD_OFFSET_RANGE_GERSTNER = 1000.0
"""Per-world offsets of a Gerstner sea are drawn in [0, this) m on each axis."""


def launch_block_dims(device) -> tuple[int, int, int]:
  """Block sizes of the per-(world, body) kernels, the triangle kernel and the random-point kernel on
  ``device``. On the CPU device one lane does a whole body (a block of one thread); the tests also run the
  CUDA sizes there, on Warp's cooperative CPU fibers, to check the lane-parallel code without a GPU."""
  if device.is_cuda:
    return CUDA_WORLD_BLOCK_DIM, CUDA_SURFACE_BLOCK_DIM, CUDA_POINT_BLOCK_DIM
  return 256, 1, 1


@dataclasses.dataclass
class BodyInfo:
  """One floating body, as built.

  Attributes:
    body_id: MuJoCo body id.
    name: body name.
    geoms: MuJoCo geom ids of its floating surfaces.
    volume: enclosed volume of its floating surfaces, m³.
    area: their area, m².
    points: random surface points per step.
    triangles: triangles of its surface.
    added_mass: principal values of its added mass when fully submerged, kg (``potential.body_added_mass``).
    added_inertia: principal values of its added inertia about the centre that carries it, kg·m².
    overlap: volume shared by its geoms, counted once in ``volume``, m³ (0 for one geom).
    panels: panels of the source panel method that gave its added mass; 0 where Lamb's ellipsoid did (a body
      that is an ellipsoid, or whose surface is open).
  """

  body_id: int
  name: str
  geoms: list[int]
  volume: float
  area: float
  points: int
  triangles: int
  added_mass: np.ndarray
  added_inertia: np.ndarray
  overlap: float = 0.0
  panels: int = 0


def _covered_by_others(geoms: list):
  """For the panels of a union body of closed ``geoms``: whether points (body frame, m) on the body's
  triangles ``source`` (indices into the geoms' triangles, concatenated) lie inside one of its other geoms.
  A point on another geom's surface is judged by nudging it along its own normal both ways: inside for
  both, it is inside; inside only when nudged outward, it sits on a face the two share back to back, inside
  the union; inside only when nudged inward, on a face they share side by side, which only the geom of the
  higher index keeps (so the union has it once)."""
  solids = [surface.Solid(g.triangles) for g in geoms]
  owner = np.repeat(np.arange(len(geoms)), [len(g.triangles) for g in geoms])
  tris = np.concatenate([g.triangles for g in geoms])
  normal = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
  normal /= np.linalg.norm(normal, axis=1, keepdims=True)
  nudge = UNION_NUDGE * float(np.ptp(tris.reshape(-1, 3), axis=0).max())

  def covered(points: np.ndarray, source: np.ndarray) -> np.ndarray:
    geom, step = owner[source], normal[source] * nudge
    out = np.zeros(len(points), bool)
    for k, solid in enumerate(solids):
      rest = np.flatnonzero((geom != k) & ~out)
      if len(rest):
        inward, outward = solid.inside(points[rest] - step[rest]), solid.inside(points[rest] + step[rest])
        out[rest] = (inward & outward) | (outward & ~inward) | (inward & ~outward & (geom[rest] < k))
    return out

  return covered


UNION_NUDGE = 1e-6
"""Step along a panel's normal, as a fraction of its body's size, that tells which side of another geom's
surface a point on it lies."""


class _DeviceTables:
  """The model tables of one Hydro on one Warp device (names as in the kernels)."""

  def __init__(self, host: dict, device):
    types = {
      "hbody_tri": wp.vec2i, "hbody_slot": wp.vec2i, "slot_stratum": wp.vec2i, "slot_tris": wp.vec2i,
      "hbody_added_trans": wp.mat33, "hbody_added_rot": wp.mat33, "hbody_added_centre": wp.vec3, "hbody_added_spread": wp.vec4,
      "tri_vert": wp.mat33,
      "tri_normal": wp.vec3, "tri_cone": wp.vec4, "tri_cdf": wp.vec3, "stratum_share": wp.vec2,
      "hbody_rigid_com": wp.vec3, "hbody_rigid_inertia": wp.mat33,
      "hbody_cell": wp.vec2i, "cell": wp.vec4, "hbody_cluster": wp.vec2i, "cluster_span": wp.vec2i,
      "cluster_centre": wp.vec3, "cluster_half": wp.vec3, "cluster_cone": wp.vec4, "cluster_cone_moment": wp.vec3,
      "cluster_cone_cross": wp.mat33, "cluster_wet_n": wp.vec3, "cluster_wet_rn": wp.vec3,
    }
    for name, value in host.items():
      dtype = types.get(name, int if value.dtype.kind in "iu" else float)
      setattr(self, name, wp.array(value, dtype=dtype, device=device))


class Workspace:
  """Per-world scratch and outputs of one evaluation, on one device.

  Attributes:
    plane: (nworld, nhbody) plane fitted to the water pressure at each body (height m, ∂/∂x, ∂/∂y;
      ``forces.water_plane_kernel``).
    wet: (nworld, nhbody) ``forces.wet_sums_t`` of the surface under that plane (m³, m⁴, m², m³).
    point_sums: (nworld, nhbody) ``forces.acc_t`` sums of the random points (N, N·m; damping kg/s, kg·m/s, kg·m²/s).
    water_vel: (nworld, nhbody) water velocity at each COM, m/s (the added mass's where no point is wet).
    water_spin: (nworld, nhbody) rate at which that water plane turns, rad/s (its slopes' rates; left zero
      without radiation damping, its only reader).
    wrench: (nworld, nbody) hydro (force N, torque N·m) at each COM, world frame; zero for other bodies.
    submerged: (nworld, nhbody) submerged volume fraction.
    added_trans, added_rot: (nworld, nhbody) world-frame added mass (kg) and inertia (kg·m²), scaled.
    added_centre: (nworld, nhbody) world position of the centre that carries the added mass, m.
    added_m: (nworld, nC) added mass matrix Jᵀ·M_a·J in MuJoCo's sparse layout (``M_rowadr``, ``M_colind``).
    flags: (nworld,) bits of ``forces.FLAG_*``.
  """

  def __init__(self, nworld: int, nbody: int, nhbody: int, nc: int, device):
    z = lambda shape, dtype: wp.zeros(shape, dtype=dtype, device=device)  # noqa: E731
    self.plane = z((nworld, nhbody), wp.vec3)
    self.wet = z((nworld, nhbody), forces.wet_sums_t)
    self.point_sums = z((nworld, nhbody), forces.acc_t)
    self.water_vel = z((nworld, nhbody), wp.vec3)
    self.water_spin = z((nworld, nhbody), wp.vec3)
    self.wrench = z((nworld, nbody), wp.spatial_vector)
    self.submerged = z((nworld, nhbody), float)
    self.added_trans = z((nworld, nhbody), wp.mat33)
    self.added_rot = z((nworld, nhbody), wp.mat33)
    self.added_centre = z((nworld, nhbody), wp.vec3)
    self.added_m = z((nworld, max(nc, 1)), float)
    self.flags = z(nworld, int)


class UnusableGeomsError(ValueError):
  """Floating geoms without a usable closed surface: ``geom_ids``, each named in the message."""

  def __init__(self, message: str, geom_ids: list[int]):
    super().__init__(message)
    self.geom_ids = geom_ids


GAS_DENSITY_LIMIT = 10.0
"""MuJoCo fluid density above which it is taken as a liquid (water counted twice), kg/m³; air is 1.2."""

GAS_VISCOSITY_LIMIT = 1e-4
"""MuJoCo fluid viscosity above which it is taken as a liquid, Pa·s; air is 1.8e-5, water 1.0e-3."""

MAX_LISTED_ERRORS = 12
"""Unusable geoms listed by name in one load error; the rest are counted."""

DRAG_PARAMETER_KEYS = {"drag_a": "drag", "drag_b": "drag", "lift_c": "drag"}
"""The mjfloat/ key that sets each HydroOption whose name differs from it, for errors that name the field."""

UNCOUPLED_WARNING = "mjfloat: the added mass cannot be coupled across the dofs of"


def _drops_couplings(model: mujoco.MjModel, body: int, added_t: np.ndarray, added_r: np.ndarray,
                     centre: np.ndarray) -> bool:
  """Whether MuJoCo's sparse mass matrix has no room for the off-diagonal entries of this body's added
  mass: its dofs are 'simple' (stored as a diagonal), and the added mass is not diagonal in them (a free
  body's translation dofs are world axes, so any anisotropic M_t is, once it turns; its rotation dofs are
  body axes, where M_r must be diagonal; and a centre off the COM couples translation and rotation)."""
  dofs = range(model.body_dofadr[body], model.body_dofadr[body] + model.body_dofnum[body])
  if len(dofs) < 2 or not any(model.dof_simplenum[d] > 0 for d in dofs):  # one dof: nothing to couple
    return False
  scale = max(np.abs(added_t).max(), 1e-30)
  eig = np.linalg.eigvalsh(added_t)
  rot = np.abs(added_r - np.diag(np.diag(added_r))).max() / max(np.abs(added_r).max(), 1e-30)
  return bool(eig[-1] - eig[0] > 1e-6 * scale or rot > 1e-6 or np.linalg.norm(centre) > 1e-6 * model.stat.extent)


def _welded_groups(model: mujoco.MjModel, bodies: list[int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
  """For each of ``bodies``, the rigid body it belongs to: itself and every body welded to it (no joint in
  between), whose inertia its drag step and added-mass bound use. Geoms are often carried by a light child
  body welded to a heavy one; with the child's own inertia, its drag was scaled nearly away (a 0.1 kg child
  of a 256 kg hull kept 2% of it). Returns the group's mass (kg) and, in the body's inertial frame, its
  centre of mass relative to the body's (m) and its inertia about that centre (kg·m²), from qpos0."""
  data = mujoco.MjData(model)
  mujoco.mj_kinematics(model, data)  # xipos, ximat
  root = np.arange(model.nbody)
  for b in range(1, model.nbody):  # parents come first
    parent = model.body_parentid[b]
    if model.body_dofnum[b] == 0 and parent != 0:
      root[b] = root[parent]
  masses, coms, inertias = [], [], []
  for b in bodies:
    members = np.nonzero(root[1:] == root[b])[0] + 1
    mass = float(model.body_mass[members].sum())
    com = model.body_mass[members] @ data.xipos[members] / max(mass, 1e-30)
    inertia = np.zeros((3, 3))
    for k in members:
      rot = data.ximat[k].reshape(3, 3)
      d = data.xipos[k] - com
      inertia += rot @ np.diag(model.body_inertia[k]) @ rot.T
      inertia += model.body_mass[k] * (d @ d * np.eye(3) - np.outer(d, d))  # parallel axes
    frame = data.ximat[b].reshape(3, 3)
    masses.append(mass)
    coms.append(frame.T @ (com - data.xipos[b]))
    inertias.append(frame.T @ inertia @ frame)
  return np.array(masses), np.array(coms).reshape(-1, 3), np.array(inertias).reshape(-1, 3, 3)


MODEL_FIELDS = ("geom_size", "geom_pos", "geom_quat", "body_pos", "body_quat", "body_ipos", "body_iquat", "body_mass",
                "body_inertia")
"""MjModel fields the surfaces, volumes and inertias of a Hydro are built from; the CPU hook rebuilds them when
any of these changes (gravity and the time step are read at every step)."""
GEOMETRY_FIELDS = MODEL_FIELDS[:6]
"""Those that place the surfaces: per-world values on the batched path are refused."""
SHAPE_FIELDS = ("geom_type", "geom_dataid")
"""MjModel fields that choose each geom's shape (its primitive, its mesh): the CPU hook rebuilds when they change
too (a box edited into a sphere kept the box's buoyancy); mujoco_warp has no per-world values of them."""


class Hydro:
  """Hydrostatic pressure, drag, lift and added mass for the floating geoms of a MuJoCo model.

  Configuration comes from the model's ``mjfloat/`` custom fields; every keyword here overrides it.

  Args:
    model: the ``mujoco.MjModel``.
    ocean: the water surface; default: the one the MJCF describes, else calm water.
    points: random surface points per body per step (default 500).
    seed: seed of the random points.
    density: water density, kg/m³ (default 1025).
    drag: (a, b, c) of C_drag = a·cos α + b and C_lift = c·sin 2α (default (1, 0.1, 1)).
    geoms: floating geoms, by name or id (default: every geom of every body but the world).
    groups: floating geom groups, instead of names.
    points_per_area: points per m² of surface instead of ``points``.
    min_points_per_geom: points each geom gets at least, every step.
    added_mass: add the added mass, from the potential flow around each body (default True; ``potential``).
    implicit_drag: treat drag implicitly per body, stable at any time step (default True).
    radiation_damping: damp heave, pitch and roll by the waves the hull radiates (default True).
    world_offsets: on the batched path, a seeded per-world offset into the sea (default True).
    overlap: "union" (default): volume shared by geoms of one body displaces once, and a geom whose surface
      repeats another's of the same body (a visual mesh over its collision copy) is left out; "sum": each geom
      its own.
    pressure: "linear" (default): the wave's pressure decays with depth (Froude–Krylov); "hydrostatic": the
      seed paper's ρ·g·(η − z) at any depth.
    allow_open: accept open or non-manifold meshes instead of raising: such a geom's pressure integral,
      buoyancy and water-plane terms are approximate (a hole lets no water in, it leaves area out), and it
      counts in full, outside the union of its body's closed geoms, which keep their checks.

  Attributes:
    bodies: a ``BodyInfo`` per floating body.
    surfaces: the ``surface.GeomSurface`` of each geom that floats.
    duplicate_geoms: {geom id: id of the geom of the same body whose surface it repeats}, left out (union).
    uncoupled_bodies: ids of floating bodies that MuJoCo stores as 'simple' (a diagonal mass matrix), which
      drop the couplings of their added mass (a warning names them; ``mjfloat.compile_model`` avoids them).
  """

  def __init__(self, model: mujoco.MjModel, ocean: Ocean | None = None, points: int | None = None,
               seed: int | None = None, *, density: float | None = None, drag=None, geoms=None, groups=None,
               points_per_area: float | None = None, min_points_per_geom: int | None = None,
               added_mass: bool | None = None, implicit_drag: bool | None = None,
               radiation_damping: bool | None = None, world_offsets: bool | None = None,
               overlap: str | None = None, pressure: str | None = None, allow_open: bool = False):
    if not isinstance(model, mujoco.MjModel):
      raise ValueError(f"Hydro needs a mujoco.MjModel, got {type(model).__name__}")
    cfg = mjcf.read_custom(model)
    args = {"points": points, "seed": seed, "density": density, "points_per_area": points_per_area,
            "min_points_per_geom": min_points_per_geom, "added_mass": added_mass, "implicit_drag": implicit_drag,
            "radiation_damping": radiation_damping, "world_offsets": world_offsets, "overlap": overlap,
            "pressure": pressure}
    opt, from_file = {}, {}  # from_file: the custom fields that set options, for the error of a bad value
    for key in ("points", "seed", "density", "points_per_area", "min_points_per_geom", "overlap", "pressure"):
      if args[key] is not None:
        opt[key] = args[key]
      elif key in cfg:
        opt[key] = from_file[key] = cfg[key]
    for key in ("added_mass", "radiation_damping"):
      if args[key] is not None:
        opt[key] = args[key]
      elif key in cfg:
        opt[key] = from_file[key] = cfg[key]
    for key in ("implicit_drag", "world_offsets"):
      if args[key] is not None:
        opt[key] = args[key]
    if points is not None and points_per_area is not None:
      raise ValueError("give points or points_per_area, not both: points_per_area would replace points")
    for given, other in (("points", "points_per_area"), ("points_per_area", "points")):
      if args[given] is not None and other in from_file:  # a keyword overrides the file's count either way
        del opt[other], from_file[other]
    if geoms is not None and groups is not None:
      raise ValueError("give geoms or groups, not both: the geoms named would float and the groups be ignored")
    if drag is None and "drag" in cfg:
      drag = from_file["drag"] = cfg["drag"]
    if drag is not None:
      try:
        drag = np.asarray(drag, float).ravel()
      except (TypeError, ValueError):
        raise ValueError(f"drag must be 3 numbers (a, b, c), got {drag!r}") from None
      if drag.shape != (3,):
        raise ValueError(f"drag must be 3 numbers (a, b, c), got {drag.tolist()}")
      opt.update(drag_a=float(drag[0]), drag_b=float(drag[1]), lift_c=float(drag[2]))
    try:
      self.option = HydroOption(**opt)
    except ValueError as exc:
      raise ValueError(mjcf.field_error(str(exc), from_file, DRAG_PARAMETER_KEYS)) from None
    self.model = model
    self.ocean = ocean if ocean is not None else mjcf.ocean_from_config(cfg)
    fluid = f"MuJoCo's fluid model is on (opt.density={model.opt.density}, opt.viscosity={model.opt.viscosity})"
    if model.opt.density > GAS_DENSITY_LIMIT or model.opt.viscosity > GAS_VISCOSITY_LIMIT:
      warnings.warn(f"{fluid}: its forces add to mjfloat's and count the water twice; set "
                    "<option density=\"0\" viscosity=\"0\"/>", stacklevel=2)
    elif model.opt.density > 0 or model.opt.viscosity > 0:
      warnings.warn(f"{fluid}, a gas like air: it keeps acting under water too, beside mjfloat's water forces, "
                    f"at about {model.opt.density / self.option.density:.1e} of their drag; keep it for a body "
                    "that also moves through air (a drone, a seaplane), or set <option density=\"0\" "
                    "viscosity=\"0\"/>", stacklevel=2)
    if model.nflex:
      flexes = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_FLEX, i) or f"flex {i}" for i in range(model.nflex)]
      warnings.warn(f"mjfloat floats geoms only: the model's flex objects {flexes} (cables, cloth, mooring lines "
                    "from <flexcomp>) get no buoyancy or drag; a line that must float can be a chain of capsule "
                    "geoms on bodies", stacklevel=2)
    g = np.array(model.opt.gravity, float)
    g_norm = np.linalg.norm(g)
    if g_norm > 0 and abs(g[2] + g_norm) > 1e-6 * g_norm:
      raise ValueError(f"mjfloat needs gravity along -z (the water surface is horizontal), got opt.gravity={g.tolist()}")
    names = geoms if geoms is not None else (None if groups is not None else cfg.get("geoms"))
    groups = groups if groups is not None else cfg.get("groups")
    prefixes = cfg.get(mjcf.GEOM_PREFIXES) if geoms is None and groups is None else None
    self.geom_ids = mjcf.floating_geoms(model, names, groups, composed_from=prefixes)
    self.allow_open = check_flag("allow_open", allow_open)
    try:
      self._build()
    except ValueError as exc:
      if names is None and groups is None:
        unusable = getattr(exc, "geom_ids", [])  # none for another error: every surface was then built
        separator = "\n" if len(unusable) > 1 else "; "  # after a list of geoms, on a line of its own
        raise ValueError(f"{exc}{separator}{mjcf.default_selection_hint(model, unusable)}") from None
      raise
    mesh_inertia = surface.mesh_inertia_warnings(model, self.surfaces)
    if mesh_inertia:
      warnings.warn("\n".join(mesh_inertia), stacklevel=2)
    if self.uncoupled_bodies:
      names = [model.body(b).name or f"body {b}" for b in self.uncoupled_bodies]
      warnings.warn(
        f"{UNCOUPLED_WARNING} {names}: MuJoCo stores their mass matrix as a diagonal (a 'simple' body: one body "
        "whose inertia frame is its own frame), so the couplings of their added mass are lost as they turn, and "
        "the added mass does work (a box tumbling deep lost 34% of its kinetic energy in 10 s); load the model "
        "with mjfloat.load or compile it with mjfloat.compile_model, which add an empty child <body/> to each "
        "so that MuJoCo keeps them, or add one yourself", stacklevel=2)
    self._offsets: dict[tuple[str, int], wp.array] = {}
    self._cpu_hook = None
    self._warp_hooks = []
    self._evaluated_by: dict = {}  # id(mujoco_warp Data) -> the hook that evaluated it last
    self._attached_at = (None, None)  # (caller's frame and line, hook) of the last attach(), for __enter__
    self._with_hooks = []  # per open with statement: the hook it detaches on exit, or None

  # -- tables ----------------------------------------------------------------------------------------------

  def _build(self):
    """Surfaces and tables from the model's current geometry and inertia (``MODEL_FIELDS``)."""
    self.surfaces, errors = [], {}
    for gid in self.geom_ids:  # every unusable geom in one message: robot models often have many
      try:
        self.surfaces.append(surface.geom_surface(self.model, gid, self.allow_open))
      except ValueError as exc:
        errors[gid] = str(exc)
    messages = list(errors.values())
    if len(errors) == 1:
      raise UnusableGeomsError(messages[0], list(errors))
    if errors:
      listed = "\n  ".join(messages[:MAX_LISTED_ERRORS])
      more = f"\n  ... and {len(errors) - MAX_LISTED_ERRORS} more" if len(errors) > MAX_LISTED_ERRORS else ""
      raise UnusableGeomsError(f"{len(errors)} of {len(self.geom_ids)} floating geoms have no usable closed "
                               f"surface:\n  {listed}{more}", list(errors))
    if self.option.overlap == "union":
      self.surfaces, duplicates = surface.without_duplicates(self.surfaces)
      self.duplicate_geoms = {d.geom_id: kept.geom_id for d, kept in duplicates}
    else:
      self.duplicate_geoms = {}
    dropped = [f"geom {surface.geom_label(self.model, s.geom_id)}: dropped {s.dropped} degenerate (zero-area) "
               "triangles" for s in self.surfaces if s.dropped]
    if dropped:
      warnings.warn("; ".join(dropped), stacklevel=3)  # at the caller of Hydro() or rebuild()
    self._host = self._build_tables()
    self._devices: dict[str, _DeviceTables] = {}
    self.built_from = {f: getattr(self.model, f).copy() for f in MODEL_FIELDS + SHAPE_FIELDS}

  def rebuild(self):
    """Rebuilds surfaces and tables after the model's geometry or inertia changed (domain randomization).
    The CPU hook does this itself when it sees such a change. On the batched path: ``detach_model(m)``,
    ``put_model`` the changed MjModel and attach that."""
    self._build()

  def _build_tables(self) -> dict:
    model, opt = self.model, self.option
    by_body: dict[int, list[surface.GeomSurface]] = {}
    for s in self.surfaces:
      by_body.setdefault(s.body_id, []).append(s)
    tri_vert, tri_normal, tri_cdf, tri_exposed = [], [], [], []
    slot_stratum, slot_tris, stratum_share = [], [], []
    cells, cell_height = [], []
    clusters = {k: [] for k in _CLUSTER_FIELDS}
    hbody = {k: [] for k in ("body", "tri", "cluster", "slot", "cell", "volume", "reach", "added_trans",
                             "added_rot", "added_centre", "added_spread")}
    self.bodies: list[BodyInfo] = []
    self.uncoupled_bodies: list[int] = []
    ntri = nslot = ncell = 0
    rng = np.random.default_rng(0)  # load-time geometry only: the same tables whatever the hydro seed
    for body_id in sorted(by_body):
      geoms = by_body[body_id]
      # The union of the body's closed geoms; an open one (allow_open) has no inside and counts in full.
      closed = [k for k, s in enumerate(geoms) if s.closed]
      union = len(closed) > 1 and opt.overlap == "union"
      body_cells, exposed = np.zeros((0, 4)), [np.ones(len(s.triangles)) for s in geoms]
      if union:
        body_cells, closed_exposed = surface.union_tables([geoms[k] for k in closed], rng)
        for k, fraction in zip(closed, closed_exposed):
          exposed[k] = fraction
      areas = np.array([s.area for s in geoms])
      budget = opt.points if opt.points_per_area is None else max(1, round(opt.points_per_area * areas.sum()))
      counts = sampling.stratum_budgets(areas, budget, opt.min_points_per_geom)
      tri0, slot0 = ntri, nslot
      for s, count, fraction in zip(geoms, counts, exposed):
        tris = s.triangles - model.body_ipos[body_id]  # relative to the body's COM, in the body frame
        tri_exposed.append(fraction)
        cross = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
        tri_area = 0.5 * np.linalg.norm(cross, axis=1)
        cdf = np.cumsum(tri_area) / tri_area.sum()
        cdf[-1] = 1.0
        cdf = cdf.astype(np.float32)
        tri_vert.append(tris)
        tri_normal.append(cross / (2.0 * tri_area[:, None]))
        tri_cdf.append(sampling.cdf_intervals(cdf))
        stratum = len(stratum_share)
        stratum_share.append((1.0 / count, s.area / count))
        slot_stratum += [(stratum, j) for j in range(count)]
        slot_tris.append(sampling.slot_triangle_spans(cdf, ntri, int(count)))
        ntri += len(tris)
        nslot += int(count)
      all_tris = np.concatenate([s.triangles for s in geoms])
      cluster0 = len(clusters["cluster_span"])
      _add_clusters(clusters, np.concatenate(tri_vert[-len(geoms):]), np.concatenate(tri_normal[-len(geoms):]),
                    np.concatenate(tri_exposed[-len(geoms):]), tri0)
      hbody["cluster"].append((cluster0, len(clusters["cluster_span"])))
      overlap = float(body_cells[:, 3].sum())
      solid_tris = np.concatenate([all_tris] + [s.caps for s in geoms])  # open geoms' holes capped
      solid_volume, solid_centroid, _ = surface.solid_moments(solid_tris)
      volume = solid_volume - overlap
      cells.append(np.column_stack([body_cells[:, :3] - model.body_ipos[body_id], body_cells[:, 3]]))
      cell_height.append(np.cbrt(body_cells[:, 3]))
      hbody["cell"].append((ncell, ncell + len(body_cells)))
      ncell += len(body_cells)
      shared = body_cells if union and len(body_cells) else None  # counted twice by the geoms' triangles
      if opt.added_mass:
        all_closed = len(closed) == len(geoms)
        covered = _covered_by_others(geoms) if union and all_closed else None  # which panel pieces are inside
        centre, added_t, added_r, panels = potential.body_added_mass(
          all_tris if all_closed else solid_tris, opt.density, np.concatenate(exposed), shared, closed=all_closed,
          label=f"body '{model.body(body_id).name or body_id}'", covered=covered)
      else:
        centre, added_t, added_r, panels = solid_centroid, np.zeros((3, 3)), np.zeros((3, 3)), 0
      am, ai = np.linalg.eigvalsh(added_t), np.linalg.eigvalsh(added_r)
      hbody["added_centre"].append(centre - model.body_ipos[body_id])  # body frame, from the COM
      # Horizontal reach of the plane fit: the body's extent about its COM, in any orientation.
      reach = float(np.max(np.linalg.norm(all_tris.reshape(-1, 3) - model.body_ipos[body_id], axis=1)))
      hbody["body"].append(body_id)
      hbody["tri"].append((tri0, ntri))
      hbody["slot"].append((slot0, nslot))
      hbody["volume"].append(volume)
      hbody["reach"].append(max(reach, 1e-3))
      hbody["added_trans"].append(added_t)
      hbody["added_rot"].append(added_r)
      if opt.added_mass and _drops_couplings(model, body_id, added_t, added_r, centre - model.body_ipos[body_id]):
        self.uncoupled_bodies.append(body_id)
      hbody["added_spread"].append((am.min(), am.max(), ai.min(), ai.max()))  # eigenvalues, fully submerged
      self.bodies.append(BodyInfo(body_id, model.body(body_id).name, [s.geom_id for s in geoms], volume,
                                  float(areas.sum()), nslot - slot0, ntri - tri0, am, ai, overlap, panels))
    rigid = _welded_groups(model, hbody["body"])
    subtreenum = np.ones(model.nbody, np.int32)
    for b in range(model.nbody - 1, 0, -1):  # bodies are in depth-first order: children after parents
      subtreenum[model.body_parentid[b]] += subtreenum[b]
    body_hbody = -np.ones(model.nbody, np.int32)
    body_hbody[hbody["body"]] = np.arange(len(hbody["body"]))
    lastdof = np.full(model.nbody, -1, np.int32)  # the last dof on the path from the world to each body
    for b in range(1, model.nbody):
      dofnum = model.body_dofnum[b]
      lastdof[b] = model.body_dofadr[b] + dofnum - 1 if dofnum else lastdof[model.body_parentid[b]]
    f32 = lambda x: np.asarray(x, np.float32)  # noqa: E731
    i32 = lambda x: np.asarray(x, np.int32)  # noqa: E731
    dofs = lambda a: i32(a) if model.nv else np.zeros(1, np.int32)  # noqa: E731  (Warp arrays are never empty)
    return {
      "hbody_body": i32(hbody["body"]), "hbody_tri": i32(hbody["tri"]), "hbody_slot": i32(hbody["slot"]),
      "hbody_cluster": i32(hbody["cluster"]), "cluster_tri": i32(np.concatenate(clusters.pop("cluster_tri"))),
      **{k: (i32 if k == "cluster_span" else f32)(v) for k, v in clusters.items()},
      "hbody_cell": i32(hbody["cell"]),
      # one unused row where no body has overlaps: Warp arrays of these tables are never empty
      "cell": f32(np.concatenate(cells + [np.zeros((1, 4))])),
      "cell_height": f32(np.concatenate(cell_height + [np.ones(1)])),
      "tri_exposed": f32(np.concatenate(tri_exposed)),
      "hbody_volume": f32(hbody["volume"]), "hbody_reach": f32(hbody["reach"]),
      "hbody_added_trans": f32(hbody["added_trans"]), "hbody_added_rot": f32(hbody["added_rot"]),
      "hbody_added_centre": f32(hbody["added_centre"]), "hbody_added_spread": f32(hbody["added_spread"]),
      "body_hbody": body_hbody, "body_rootid": i32(model.body_rootid), "hbody_rigid_mass": f32(rigid[0]),
      "hbody_rigid_com": f32(rigid[1]), "hbody_rigid_inertia": f32(rigid[2]), "body_subtreenum": subtreenum,
      "dof_bodyid": dofs(model.dof_bodyid), "dof_parentid": dofs(model.dof_parentid), "body_lastdof": lastdof,
      "M_rowadr": dofs(model.M_rowadr), "M_rownnz": dofs(model.M_rownnz),
      "M_colind": i32(model.M_colind) if model.nC else np.zeros(1, np.int32),
      "tri_vert": f32(np.concatenate(tri_vert)), "tri_normal": f32(np.concatenate(tri_normal)),
      "tri_cone": f32(_cone_terms(np.concatenate(tri_vert))),
      "tri_cdf": f32(np.concatenate(tri_cdf)), "slot_stratum": i32(slot_stratum),
      "slot_tris": i32(np.concatenate(slot_tris)), "stratum_share": f32(stratum_share),
    }

  def tables(self, device=None) -> _DeviceTables:
    key = str(wp.get_device(device))
    if key not in self._devices:
      self._devices[key] = _DeviceTables(self._host, wp.get_device(device))
    return self._devices[key]

  @property
  def ocean(self) -> Ocean:
    """The water surface in use, the one the renderer draws. It may be replaced between steps (a sea-state
    curriculum): the next evaluation uses the new one, with the per-world offsets into it drawn again (they
    depend on its kind and patch size). Replace it outside graph capture; a graph captured before keeps
    replaying the old sea until it is captured again."""
    return self._ocean

  @ocean.setter
  def ocean(self, ocean: Ocean):
    if not isinstance(ocean, Ocean):
      raise ValueError(f"ocean must be a mjfloat.Ocean, got {type(ocean).__name__}")
    self._ocean = ocean
    self._offsets = {}
    for hook in getattr(self, "_warp_hooks", []):
      hook.ocean_changed()  # its buffers and offsets now: built inside a capture, they crashed its replay

  def world_offsets(self, nworld: int, device=None) -> wp.array:
    """Seeded horizontal offset of each world into the sea, m; world 0 sees the sea unshifted."""
    key = (str(wp.get_device(device)), nworld)
    if key not in self._offsets:
      offsets = np.zeros((nworld, 2), np.float32)
      if self.option.world_offsets and nworld > 1 and self.ocean.kind != OceanKind.CALM:
        span = self.ocean.option.size if self.ocean.kind == OceanKind.FFT else WORLD_OFFSET_RANGE_GERSTNER
        rng = np.random.default_rng([self.option.seed, 0x0FF5E7])
        offsets[1:] = rng.uniform(0.0, span, (nworld - 1, 2))
      self._offsets[key] = wp.array(offsets, dtype=wp.vec2, device=device)
    return self._offsets[key]

  @property
  def nhbody(self) -> int:
    return len(self.bodies)

  def workspace(self, nworld: int, device=None) -> Workspace:
    return Workspace(nworld, self.model.nbody, self.nhbody, self.model.nC, wp.get_device(device))

  # -- evaluation ------------------------------------------------------------------------------------------

  def launch(self, ws: Workspace, *, ocean_time, timestep, gravity, xmat, xipos, ximat, subtree_com, cvel,
             cdof, cdof_dot, qvel, qfrc, world_offset, world_base: int = 0, device=None, tables=None):
    """Launches the hydro kernels for every world of the state arrays, adding Jᵀ·wrench into ``qfrc``
    and writing the workspace (``ws.flags`` must be zero on entry). No host synchronisation: capturable in
    a graph (a CUDA graph, or on the CPU device the graph that the CPU hook replays every step).
    ``timestep`` (s) and ``gravity`` (m/s², vec3) are device arrays read per world, index modulo their length,
    like mujoco_warp's ``opt`` fields. ``tables``: the device tables to use (default: the current ones; a batched
    Model keeps those of the geometry it was attached with, which a later rebuild leaves unchanged)."""
    device = wp.get_device(device)
    tab = tables if tables is not None else self.tables(device)
    opt = self.option
    nworld = xipos.shape[0]
    ocean = self.ocean.data(device)
    world_block, surface_block, point_block = launch_block_dims(device)
    wp.launch(forces.water_plane_kernel, dim=(nworld, self.nhbody),
              inputs=[tab.hbody_body, tab.hbody_reach, world_offset, ocean, int(opt.pressure == "linear"),
                      int(opt.radiation_damping), ocean_time, xipos],
              outputs=[ws.plane, ws.water_vel, ws.water_spin], block_dim=world_block, device=device)
    wp.launch_tiled(
      forces.submerged_volume_kernel, dim=(nworld, self.nhbody),
      inputs=[tab.hbody_body, tab.hbody_reach, tab.hbody_cluster, tab.cluster_span, tab.cluster_tri,
              tab.cluster_centre, tab.cluster_half, tab.cluster_cone, tab.cluster_cone_moment, tab.cluster_cone_cross,
              tab.cluster_wet_n, tab.cluster_wet_rn, tab.tri_vert, tab.tri_normal, tab.tri_cone, tab.tri_exposed,
              tab.hbody_cell, tab.cell, tab.cell_height, xmat, xipos, ws.plane],
      outputs=[ws.wet], block_dim=surface_block, device=device)
    wp.launch_tiled(
      forces.point_forces_kernel, dim=(nworld, self.nhbody),
      inputs=[tab.hbody_body, tab.hbody_slot, tab.body_rootid, tab.tri_vert, tab.tri_normal, tab.tri_cdf,
              tab.tri_exposed, tab.slot_stratum, tab.slot_tris, tab.stratum_share, world_offset, ocean,
              opt.density, gravity, opt.drag_a, opt.drag_b, opt.lift_c, int(opt.pressure == "linear"), opt.seed,
              world_base, timestep,
              ocean_time, xmat, xipos, subtree_com, cvel, ws.plane, ws.water_vel],
      outputs=[ws.point_sums], block_dim=point_block, device=device)
    wp.launch(
      forces.body_wrench_kernel, dim=(nworld, self.nhbody),
      inputs=[tab.hbody_body, tab.hbody_volume, tab.hbody_added_trans, tab.hbody_added_rot, tab.hbody_added_centre,
              tab.hbody_added_spread, tab.body_rootid,
              tab.hbody_rigid_mass, tab.hbody_rigid_com, tab.hbody_rigid_inertia, tab.body_lastdof, tab.dof_parentid,
              opt.density, gravity, int(opt.implicit_drag), int(opt.radiation_damping), timestep, world_offset, ocean,
              ocean_time, xmat, xipos, ximat, subtree_com, cvel, qvel, cdof_dot, ws.plane, ws.wet, ws.point_sums,
              ws.water_vel, ws.water_spin],
      outputs=[ws.wrench, ws.submerged, ws.added_trans, ws.added_rot, ws.added_centre, ws.flags],
      block_dim=world_block,
      device=device)
    if self.model.nv:
      wp.launch(
        forces.generalized_force_kernel, dim=(nworld, self.model.nv),
        inputs=[tab.dof_bodyid, tab.body_rootid, tab.body_subtreenum, tab.body_hbody, tab.M_rowadr, tab.M_rownnz,
                tab.M_colind, xipos, subtree_com, cdof, ws.wrench, ws.added_trans, ws.added_rot, ws.added_centre],
        outputs=[qfrc, ws.added_m], device=device)

  # -- hooks -----------------------------------------------------------------------------------------------

  def attach(self, m_warp=None, *, world: int = 0):
    """Installs the hydro forces: on the CPU path (MuJoCo C, every MjData of this model) with no argument,
    or on a mujoco_warp Model. Returns self, so ``with hydro.attach(): ...`` detaches on exit.

    ``world`` is a global world index: on the CPU path, the batched world whose random stream and sea
    offset to reproduce; on the GPU path, the index of the model's first world when a batch is sharded
    over several devices."""
    _check_warp_model(m_warp, "attach")
    if isinstance(world, (bool, np.bool_)) or not isinstance(world, (int, np.integer)) or world < 0:
      raise ValueError(f"world must be a non-negative int (a global world index), got {world!r}")
    flags = (self.model.opt if m_warp is None else m_warp.opt).disableflags
    if flags & PASSIVE_OFF == PASSIVE_OFF:
      raise ValueError("the model disables both springs and dampers (<flag spring=\"disable\" damper=\"disable\"/>), "
                       "and MuJoCo then skips the passive stage with its callback, so hydro would add nothing; "
                       "enable either (zero stiffness and damping in the MJCF turn them off instead)")
    if m_warp is None:
      from mjfloat import cpu

      if self._cpu_hook is None:
        hook = cpu.CpuHook(self, world)
        hook.install()
        self._cpu_hook = hook
      hook = self._cpu_hook
    else:
      from mjfloat import warp as warp_hook

      hook = next((h for h in self._warp_hooks if h.m is m_warp), None)
      if hook is None:
        hook = warp_hook.WarpHook(self, m_warp, world)
        self._warp_hooks.append(hook)
      elif hook.world_base != world:  # attached already: a no-op, as on the CPU path, unless it moves the worlds
        raise ValueError(f"this hydro is attached to that mujoco_warp Model at world {hook.world_base}, not {world}; "
                         "detach_model(m) first to attach it at another")
    self._attached_at = (_caller_site(), hook)
    return self

  def _hook_for_model(self, m_warp):
    for hook in self._warp_hooks:
      if hook.m is m_warp:
        return hook
    raise ValueError("this hydro is not attached to that mujoco_warp Model")

  def detach_model(self, m_warp):
    """Removes the hook of one mujoco_warp Model and restores its earlier passive callback."""
    hook = self._hook_for_model(m_warp)
    hook.uninstall()
    self._warp_hooks.remove(hook)

  def detach(self):
    """Removes every hook of this Hydro and restores the callbacks that were there before."""
    if self._cpu_hook is not None:
      self._cpu_hook.uninstall()
      self._cpu_hook = None
    while self._warp_hooks:
      self._warp_hooks.pop().uninstall()

  def _detach_hook(self, hook):
    if hook is self._cpu_hook:
      hook.uninstall()
      self._cpu_hook = None
    elif hook in self._warp_hooks:
      self.detach_model(hook.m)

  def __enter__(self):
    """``with hydro.attach(...):`` detaches that attachment on exit; ``with hydro:`` attaches on the CPU path
    if nothing is attached, and detaches on exit only what it attached itself."""
    site, hook = self._attached_at
    self._attached_at = (None, None)
    if site is not None and _with_follows_call(site, _caller_site()):  # this with statement's own attach()
      self._with_hooks.append(hook)
    elif self._cpu_hook is None and not self._warp_hooks:
      self.attach()
      self._attached_at = (None, None)
      self._with_hooks.append(self._cpu_hook)
    else:
      self._with_hooks.append(None)
    return self

  def __exit__(self, *exc):
    hook = self._with_hooks.pop()
    if hook is not None:
      self._detach_hook(hook)

  def _hook_for(self, data):
    if isinstance(data, mujoco.MjData):
      if self._cpu_hook is None:
        raise ValueError("hydro is not attached on the CPU path: call hydro.attach() first")
      return self._cpu_hook
    last = self._evaluated_by.get(id(data))  # a Data stepped through two Models of this Hydro: the last one's
    if last in self._warp_hooks and last.owns(data):
      return last
    for hook in self._warp_hooks:
      if hook.owns(data):
        return hook
    if self._warp_hooks and hasattr(data, "qfrc_passive"):  # a mujoco_warp Data that no hook has evaluated yet
      raise ValueError("no hydro evaluation yet for this mujoco_warp Data: mujoco_warp.step or forward it, with "
                       "the Model this hydro is attached to, first")
    raise ValueError("this data is neither a mujoco.MjData nor a mujoco_warp Data this hydro is attached to")

  def wrench(self, data) -> np.ndarray:
    """Last hydro force (N) and torque (N·m) on each body at its COM, world frame, in the ``xfrc_applied``
    layout: (nbody, 6) for a MjData, (nworld, nbody, 6) for a mujoco_warp Data."""
    return self._hook_for(data).wrench(data)

  def submerged(self, data) -> np.ndarray:
    """Last submerged volume fraction of each floating body: (nhbody,) or (nworld, nhbody)."""
    return self._hook_for(data).submerged(data)

  def flags(self, data) -> np.ndarray | int:
    """Bits of ``forces.FLAG_*`` from the last evaluation: an int for a MjData, (nworld,) for Warp."""
    return self._hook_for(data).flags(data)

  def __getstate__(self):
    if self._cpu_hook is not None or self._warp_hooks:
      raise TypeError("an attached Hydro cannot be pickled (its hooks hold Warp arrays and MuJoCo's callback); "
                      "detach() it first, or pickle the model and build a Hydro from it")
    return self.__dict__

  def summary(self) -> str:
    lines = [f"{'body':<16}{'geoms':>6}{'tris':>7}{'points':>8}{'area m²':>10}{'volume m³':>11}{'shared m³':>11}"
             f"{'buoyancy/mass':>15}"]
    weld = self.model.body_weldid
    for b in self.bodies:  # against the mass of the rigid body it is part of (a welded child carrying a hull)
      group = weld == weld[b.body_id]
      mass = self.model.body_mass[group].sum() if weld[b.body_id] else self.model.body_subtreemass[b.body_id]
      ratio = self.option.density * b.volume / max(mass, 1e-12)
      lines.append(f"{b.name or b.body_id:<16}{len(b.geoms):>6}{b.triangles:>7}{b.points:>8}{b.area:>10.3f}"
                   f"{b.volume:>11.4f}{b.overlap:>11.4f}{ratio:>15.3f}")
    return "\n".join(lines)


_CLUSTER_FIELDS = ("cluster_tri", "cluster_span", "cluster_centre", "cluster_half", "cluster_cone",
                   "cluster_cone_moment", "cluster_cone_cross", "cluster_wet_n", "cluster_wet_rn")

CLUSTER_BOX_MARGIN = 1e-6
"""Relative growth of each cluster's bounding box, so that float32 rounding leaves every vertex inside."""


def _add_clusters(out: dict, tris: np.ndarray, normals: np.ndarray, exposed: np.ndarray, first: int):
  """Appends the triangle clusters of one body (``surface.triangle_clusters``; triangles in its frame about
  its COM, table indices from ``first``) to ``out``: each cluster's triangles, bounding box, and the sums that
  give its wet part in closed form when it lies wholly under the water plane, with apex o on the plane:
  V = Σc₃ − o·Σc (cones, ``_cone_terms``), moment 0.75·(Σ centre·c₃ − (Σ centre·cᵀ)·o − o·V), and the wet
  ∫n dA and ∫r × n dA, which do not depend on o (``forces.submerged_volume_kernel``)."""
  cone = _cone_terms(tris)
  centre = tris.mean(axis=1)
  area = 0.5 * np.einsum("ij,ij->i", normals, np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])) * exposed
  scale = float(np.ptp(tris.reshape(-1, 3), axis=0).max())
  groups = surface.triangle_clusters(tris, surface.CLUSTER_TRIANGLES)
  order = np.concatenate(groups)
  sizes = np.array([len(g) for g in groups])
  heads = np.cumsum(sizes) - sizes  # each cluster's first entry in ``order``: sums per cluster by reduceat
  per_cluster = lambda x: np.add.reduceat(x[order], heads, axis=0)  # noqa: E731
  lo = np.minimum.reduceat(surface._corner_min(tris[order]), heads, axis=0)
  hi = np.maximum.reduceat(surface._corner_max(tris[order]), heads, axis=0)
  start = out["cluster_span"][-1][1] if out["cluster_span"] else 0
  out["cluster_tri"] += [first + g for g in groups]
  out["cluster_span"] += list(zip(start + heads, start + heads + sizes))
  out["cluster_centre"].extend(0.5 * (lo + hi))
  out["cluster_half"].extend(0.5 * (hi - lo) + CLUSTER_BOX_MARGIN * scale)
  out["cluster_cone"].extend(per_cluster(cone))
  out["cluster_cone_moment"].extend(per_cluster(centre * cone[:, 3:4]))
  out["cluster_cone_cross"].extend(per_cluster(centre[:, :, None] * cone[:, None, :3]))
  out["cluster_wet_n"].extend(per_cluster(normals * area[:, None]))
  out["cluster_wet_rn"].extend(per_cluster(np.cross(centre, normals) * area[:, None]))


def _cone_terms(tris: np.ndarray) -> np.ndarray:
  """Per triangle (a×b + b×c + c×a)/6 and a·(b×c)/6: the cone from apex o over abc has volume
  a·(b×c)/6 − o·(a×b + b×c + c×a)/6 (``forces.submerged_volume_kernel``)."""
  a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
  n = (np.cross(a, b) + np.cross(b, c) + np.cross(c, a)) / 6.0
  v0 = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0
  return np.concatenate([n, v0[:, None]], axis=1)


def _caller_site() -> tuple[int, object, int]:
  """The frame, code and bytecode offset that called the public method calling this."""
  frame = sys._getframe(2)
  return id(frame), frame.f_code, frame.f_lasti


_WITH_ENTRY_OPS = {"NOP", "EXTENDED_ARG", "CACHE", "BEFORE_WITH", "SETUP_WITH", "COPY", "SWAP", "LOAD_SPECIAL",
                   "PUSH_NULL"}
"""Opcodes a with statement runs between its expression's last call and __enter__ (CPython 3.10–3.14)."""


def _with_follows_call(call_site, enter_site) -> bool:
  """Whether __enter__ at ``enter_site`` is the with statement whose expression ended in the call at
  ``call_site`` (``with hydro.attach(...):``, on one line or many): same frame, and nothing but the with
  statement's own entry between the two offsets."""
  if call_site[:2] != enter_site[:2] or not call_site[2] < enter_site[2]:
    return False
  between = (ins for ins in dis.get_instructions(call_site[1]) if call_site[2] < ins.offset < enter_site[2])
  return all(ins.opname in _WITH_ENTRY_OPS for ins in between)


def _is_warp_model(obj) -> bool:
  """Whether ``obj`` is a mujoco_warp Model (what carries a passive callback and options), by its fields."""
  return hasattr(obj, "callback") and hasattr(obj, "opt")


def _check_warp_model(m_warp, what: str):
  """A clear error for what is not a mujoco_warp Model where one is expected (None: the CPU path)."""
  if isinstance(m_warp, mujoco.MjModel):
    raise ValueError(f"{what}() takes a mujoco_warp Model (mujoco_warp.put_model(mjm)); for the CPU path of a "
                     "mujoco.MjModel, call it with no argument")
  if m_warp is not None and not _is_warp_model(m_warp):
    raise ValueError(f"{what}() takes a mujoco_warp Model (mujoco_warp.put_model(mjm)), or nothing for the CPU "
                     f"path; got {type(m_warp).__module__}.{type(m_warp).__name__}")


def detach(model) -> Hydro | None:
  """Detaches whatever Hydro is attached to ``model`` (a ``mujoco.MjModel``: its CPU hook; a mujoco_warp
  Model: its passive callback), for when that Hydro object is out of reach. Returns it, or None."""
  if not isinstance(model, mujoco.MjModel) and not _is_warp_model(model):
    raise ValueError("mjfloat.detach() takes a mujoco.MjModel or a mujoco_warp Model, got "
                     f"{type(model).__module__}.{type(model).__name__}")
  if isinstance(model, mujoco.MjModel):
    from mjfloat import cpu

    hook = cpu.attached_hook(model)
  else:
    from mjfloat import warp as warp_hook

    hook = warp_hook.attached_hook(model)
  if hook is None:
    return None
  hook.hydro._detach_hook(hook)
  return hook.hydro


def load(path: str, attach: bool = True, **overrides) -> tuple[mujoco.MjModel, Hydro]:
  """Loads an MJCF and its hydro configuration; Python keywords override the file's ``mjfloat/`` fields:
  ``Hydro``'s arguments, and the ocean's: ``ocean`` as a kind ("calm", "fft", "gerstner") or an ``Ocean``,
  ``level``, ``waves`` (``GerstnerWave``s, or 5 numbers each) and the FFT sea's (``mjcf.FFT_KEYS``:
  wind_speed or hs, resolution, …, with ``ocean_seed`` for its seed). A kind given drops the file's
  parameters of other kinds.
  With ``attach`` (default) the CPU hook is installed, so ``mujoco.mj_step`` floats the bodies at once.
  The model is compiled by ``mjcf.compile_model``, so that the couplings of every body's added mass have a
  place in MuJoCo's mass matrix."""
  model = mjcf.compile_model(path)
  sea = {k: overrides.pop(k) for k in list(overrides) if k in mjcf.FFT_KEYS + ("level", "waves")}
  kind = overrides.pop("ocean") if isinstance(overrides.get("ocean"), str) else None
  if sea or kind is not None:
    if overrides.get("ocean") is not None:
      raise ValueError(f"give ocean=mjfloat.Ocean(...) or the ocean's parameters {sorted(sea)}, not both")
    if kind is not None and kind not in mjcf.OCEAN_KINDS:
      raise ValueError(f"ocean must be an mjfloat.Ocean or one of {mjcf.OCEAN_KINDS}, got {kind!r}")
    cfg = mjcf.read_custom(model)
    if kind is not None:
      cfg["ocean"] = kind
      for key in {"calm": (*mjcf.FFT_KEYS, "waves"), "fft": ("waves",), "gerstner": mjcf.FFT_KEYS}[kind]:
        cfg.pop(key, None)  # the file's parameters of another kind of sea
    if "hs" in sea or "wind_speed" in sea:  # the sea state given replaces the file's, whichever it was
      cfg.pop("hs", None)
      cfg.pop("wind_speed", None)
    if sea.get("waves") is not None:
      sea["waves"] = [float(v) for w in sea["waves"]  # the file's 5 numbers a wave, GerstnerWave's field order
                      for v in (dataclasses.astuple(w) if isinstance(w, GerstnerWave) else [w])]
    cfg.update(sea)
    fft_given = sorted(k for k in sea if k in mjcf.FFT_KEYS)
    if fft_given and mjcf.ocean_kind(cfg) != "fft":
      raise ValueError(f"{fft_given} are FFT ocean parameters, but the file's ocean is '{mjcf.ocean_kind(cfg)}'; "
                       "add ocean=\"fft\" to replace it")
    if "waves" in sea and mjcf.ocean_kind(cfg) != "gerstner":
      raise ValueError(f"waves are Gerstner waves, but the file's ocean is '{mjcf.ocean_kind(cfg)}'; add "
                       "ocean=\"gerstner\" to replace it")
    overrides["ocean"] = mjcf.ocean_from_config(cfg)
  caught: list = []
  try:
    with warnings.catch_warnings(record=True) as caught:  # Hydro()'s warnings, raised again at load's caller
      warnings.simplefilter("always")
      hydro = Hydro(model, **overrides)
  finally:
    for w in caught:
      warnings.warn(w.message, w.category, stacklevel=2)
  if attach:
    hydro.attach()
  return model, hydro
