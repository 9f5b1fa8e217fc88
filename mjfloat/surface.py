"""Triangle tables of the floating surfaces: mesh geoms from MuJoCo's own mesh data, primitives tessellated.

Every floating geom becomes a closed, outward-oriented triangle set in its body's frame. At load each set
is checked: manifold edges (each edge shared by exactly two triangles, with opposite orientation) and a
positive signed volume. Degenerate triangles are dropped and counted. A non-convex mesh whose mass MuJoCo took
from another volume than the one it encloses (its default 'legacy' mesh inertia) is named in a warning
(``mesh_inertia_warnings``). The per-body tables then give the geometric properties the force model needs:
area, volume, centroid, and the equivalent ellipsoid.

Geoms of one body may overlap (a capsule humanoid's torso, fins set into a hull). Each stays a closed
surface, so that the pressure integral keeps no horizontal residual on calm water, and the union is
recovered from two load-time tables: the overlap solid as small volume cells (their submerged volume is
taken off the buoyant volume at run time, so a volume inside k geoms counts once, not k times), and each
triangle's exposed area fraction (the part inside another geom is wetted by no flow, so it takes no drag).
"""

from __future__ import annotations

import collections
import dataclasses
import hashlib
import math

import mujoco
import numpy as np

SPHERE_SUBDIVISIONS = 2
"""Icosphere subdivisions for spheres, ellipsoids and capsule ends (320 triangles for a sphere)."""

CIRCLE_SEGMENTS = 32
"""Segments around a cylinder or capsule."""

OVERLAP_CELLS = 512
"""Cells of the grid laid over the box shared by two overlapping geoms of one body (see ``overlap_cells``)."""

UNION_RESOLUTION = 1e-3
"""A triangle that another geom's surface crosses is split in four until its edges are shorter than this
fraction of the body's size, for the covered area and the shared volume (see ``covered_surface``)."""

SEPARATION_MARGIN = 1e-9
"""Distance, as a fraction of the body's size, beyond which an edge with both ends on one side of a
triangle's plane is taken not to cross it without the crossing test: far above that test's round-off, so
skipping it changes no answer (see ``_triangles_meet``)."""

SHARED_VOLUME_FLOOR = 1e-5
"""Shared volume below this fraction of the geoms' volume is taken as none: geoms that only touch, moved
into general position (GENERIC_NUDGE), overlap by a sliver of that order."""

GENERIC_NUDGE = 1e-6
"""Offset between geoms of one body, as a fraction of its size, that puts aligned geoms in general position."""

GENERIC_DIRECTION = np.array([0.7548776662466927, 0.5698402909980532, 0.3183098861837907])
"""A direction with irrational components, along which grid-aligned points and geoms are moved off the
planes, edges and vertices of axis-aligned or symmetric meshes."""

INSIDE_GRID_FINENESS = 8.0
"""Cells of the horizontal grid of ``Solid.inside`` per typical triangle's projected size, along each axis: a
query then tests little more than the triangles right over it."""

INSIDE_GRID_MAX = 256
"""At most this many cells per axis of that grid."""

INSIDE_DENSE_PAIRS = 1 << 14
"""``Solid.inside`` tests every triangle for each point, without building its grid, while the pairs are at
most this many."""

INSIDE_CHUNK_PAIRS = 65536
"""(Point, triangle) pairs evaluated at once by ``Solid.inside``: arrays that stay in the CPU's cache."""

DEGENERATE_AREA = 1e-12
"""A triangle whose area is below this fraction of its geom's squared size is dropped as degenerate."""

CLUSTER_TRIANGLES = 8
"""Triangles per cluster of the water-plane integration (see ``triangle_clusters``)."""


@dataclasses.dataclass
class GeomSurface:
  """One floating geom's triangles.

  Attributes:
    geom_id: MuJoCo geom id.
    name: geom name (or "geom <id>").
    body_id: MuJoCo body id.
    triangles: (ntri, 3, 3) vertices in the body frame, m; counter-clockwise seen from outside.
    area: total area, m².
    volume: enclosed volume, m³.
    dropped: degenerate triangles removed.
    closed: whether the surface passed ``check_closed`` (False only for a geom accepted by ``allow_open``).
    caps: (ncap, 3, 3) triangles in the body frame, m, that close an open surface's holes (``hole_caps``);
      none for a closed one. Its volume, centroid and equivalent ellipsoid are those of the capped solid.
  """

  geom_id: int
  name: str
  body_id: int
  triangles: np.ndarray
  area: float
  volume: float
  dropped: int
  closed: bool = True
  caps: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 3, 3)))


def geom_label(model: mujoco.MjModel, geom_id: int) -> str:
  """How messages name a geom: its name, or for an unnamed one (as in most robot models) its id with its
  mesh and body, which name what to fix."""
  name = model.geom(geom_id).name
  if name:
    return f"'{name}'"
  parts = []
  if model.geom_type[geom_id] == mujoco.mjtGeom.mjGEOM_MESH:
    parts.append(f"mesh '{model.mesh(int(model.geom_dataid[geom_id])).name}'")
  body = int(model.geom_bodyid[geom_id])
  parts.append(f"body '{model.body(body).name or body}'")
  return f"#{geom_id} ({', '.join(parts)})"


def _quat_to_mat(q: np.ndarray) -> np.ndarray:
  mat = np.zeros(9)
  mujoco.mju_quat2Mat(mat, np.asarray(q, dtype=np.float64))
  return mat.reshape(3, 3)


def _icosphere(subdivisions: int) -> tuple[np.ndarray, np.ndarray]:
  """Unit icosphere: vertices (n, 3) and outward faces (m, 3)."""
  p = (1.0 + math.sqrt(5.0)) / 2.0
  verts = [(-1, p, 0), (1, p, 0), (-1, -p, 0), (1, -p, 0), (0, -1, p), (0, 1, p), (0, -1, -p), (0, 1, -p),
           (p, 0, -1), (p, 0, 1), (-p, 0, -1), (-p, 0, 1)]
  faces = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2),
           (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11),
           (6, 2, 10), (8, 6, 7), (9, 8, 1)]
  verts = [np.array(v, float) / np.linalg.norm(v) for v in verts]
  for _ in range(subdivisions):
    cache: dict[tuple[int, int], int] = {}

    def mid(a, b):
      key = (min(a, b), max(a, b))
      if key not in cache:
        m = verts[a] + verts[b]
        verts.append(m / np.linalg.norm(m))
        cache[key] = len(verts) - 1
      return cache[key]

    new = []
    for a, b, c in faces:
      ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
      new += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
    faces = new
  return np.array(verts), np.array(faces)


def _signed_volume(tris: np.ndarray) -> float:
  """Signed volume (m³) that triangles (n, 3, 3) enclose, by tetrahedra from the origin: the volume of a
  closed outward surface, negative for an inside-out one."""
  return float(np.einsum("ij,ij->i", tris[:, 0], np.cross(tris[:, 1], tris[:, 2])).sum() / 6.0)


def _mesh_volume(verts: np.ndarray, faces: np.ndarray) -> float:
  return _signed_volume(verts[faces])


def _scaled_to_volume(verts: np.ndarray, faces: np.ndarray, volume: float) -> np.ndarray:
  """Scales a tessellation about the origin so that it encloses exactly ``volume``: the polyhedron then
  displaces what the primitive does, which keeps Archimedes' draft of spheres exact (8e-4 at any draft)."""
  return verts * (volume / _mesh_volume(verts, faces)) ** (1.0 / 3.0)


def _box(size: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
  sx, sy, sz = size
  verts = np.array([[x, y, z] for x in (-sx, sx) for y in (-sy, sy) for z in (-sz, sz)], float)
  faces = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6],
                    [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
  return verts, faces


def _lathe(profile: np.ndarray, segments: int) -> tuple[np.ndarray, np.ndarray]:
  """Surface of revolution about z of a profile of (r, z) rings from the bottom pole to the top pole;
  rings of radius 0 at either end become single pole vertices."""
  ang = 2 * np.pi * np.arange(segments) / segments
  cs = np.stack([np.cos(ang), np.sin(ang)], 1)
  verts, rings = [], []
  for r, z in profile:
    if r == 0.0:
      rings.append([len(verts)])
      verts.append((0.0, 0.0, z))
    else:
      rings.append(list(range(len(verts), len(verts) + segments)))
      verts += [(r * c, r * s_, z) for c, s_ in cs]
  faces = []
  for lo, hi in zip(rings[:-1], rings[1:]):
    for i in range(segments):
      j = (i + 1) % segments
      if len(lo) == 1:
        faces.append((lo[0], hi[j], hi[i]))
      elif len(hi) == 1:
        faces.append((lo[i], lo[j], hi[0]))
      else:
        faces += [(lo[i], lo[j], hi[j]), (lo[i], hi[j], hi[i])]
  return np.array(verts, float), np.array(faces)


def _radially_scaled_to_volume(verts: np.ndarray, faces: np.ndarray, volume: float) -> np.ndarray:
  """Scales x and y so that the polyhedron encloses exactly ``volume`` (keeps lengths along the axis)."""
  out = verts.copy()
  out[:, :2] *= math.sqrt(volume / _mesh_volume(verts, faces))
  return out


def _cylinder(radius: float, half: float, segments: int) -> tuple[np.ndarray, np.ndarray]:
  v, f = _lathe(np.array([(0.0, -half), (radius, -half), (radius, half), (0.0, half)]), segments)
  return _radially_scaled_to_volume(v, f, np.pi * radius**2 * 2 * half), f


CAPSULE_BANDS = 8
"""Latitude bands of each hemispherical end of a capsule: with four, the ends held 3–14% too little volume
near their poles (their buoyancy while the waterline crossed them), the whole radius scaled up to make up."""


def _capsule(radius: float, half: float, segments: int) -> tuple[np.ndarray, np.ndarray]:
  """A capsule whose every ring's polygon has its circle's area (the straight part, its waterplane, exact) and
  whose ends, ``CAPSULE_BANDS`` latitude bands each, have their rings but the equator's scaled together to
  hold a hemisphere's volume exactly."""
  lat = np.linspace(0.0, np.pi / 2, CAPSULE_BANDS + 1)
  ring = radius * np.sin(lat)  # each ring's area as π·ring², whatever its polygon
  height = radius * (1.0 - np.cos(lat))  # from the pole

  def cap_volume(scale):  # frustums between rings; the last ring, the equator's, is not scaled
    r = np.append(ring[:-1] * scale, ring[-1])
    return float(np.sum(np.pi * np.diff(height) / 3.0 * (r[:-1] ** 2 + r[:-1] * r[1:] + r[1:] ** 2)))

  low, high = 1.0, 1.5  # cap_volume rises with the scale; rings on the sphere hold too little between them
  for _ in range(60):
    mid = 0.5 * (low + high)
    low, high = (mid, high) if cap_volume(mid) < 2.0 / 3.0 * np.pi * radius**3 else (low, mid)
  # A regular polygon of circumradius R has the area of a circle of radius R/area_factor.
  area_factor = math.sqrt(2.0 * np.pi / (segments * math.sin(2.0 * np.pi / segments)))
  r = np.append(ring[:-1] * 0.5 * (low + high), ring[-1]) * area_factor
  bottom = [(r[j], -half - radius * math.cos(lat[j])) for j in range(CAPSULE_BANDS + 1)]
  top = [(r[j], half + radius * math.cos(lat[j])) for j in range(CAPSULE_BANDS, -1, -1)]
  if half == 0.0:
    top = top[1:]  # the two equators coincide
  return _lathe(np.array(bottom + top), segments)


def primitive_mesh(geom_type: int, size: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
  """Vertices and outward faces of a primitive geom in its own frame (MuJoCo's size conventions)."""
  if geom_type == mujoco.mjtGeom.mjGEOM_BOX:
    return _box(size)
  if geom_type == mujoco.mjtGeom.mjGEOM_SPHERE:
    v, f = _icosphere(SPHERE_SUBDIVISIONS)
    return _scaled_to_volume(v * size[0], f, 4.0 / 3.0 * np.pi * size[0] ** 3), f
  if geom_type == mujoco.mjtGeom.mjGEOM_ELLIPSOID:
    v, f = _icosphere(SPHERE_SUBDIVISIONS)
    return _scaled_to_volume(v * size[:3], f, 4.0 / 3.0 * np.pi * np.prod(size[:3])), f
  if geom_type == mujoco.mjtGeom.mjGEOM_CYLINDER:
    return _cylinder(size[0], size[1], CIRCLE_SEGMENTS)
  if geom_type == mujoco.mjtGeom.mjGEOM_CAPSULE:
    return _capsule(size[0], size[1], CIRCLE_SEGMENTS)
  raise ValueError(f"geom type {mujoco.mjtGeom(geom_type).name} cannot float (no closed surface)")


def weld_vertices(verts: np.ndarray, faces: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
  """Merges vertices closer than ``tol`` (m): STL files repeat each vertex in every face."""
  key = np.round(verts / tol).astype(np.int64)
  _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
  return verts[first], inverse.reshape(-1)[faces]


ALLOW_OPEN_HINT = "pass allow_open=True to accept it with approximate buoyancy"
"""The way out that every closure error names."""


PRIMITIVE_SIZES = {mujoco.mjtGeom.mjGEOM_SPHERE: 1, mujoco.mjtGeom.mjGEOM_CAPSULE: 1,
                   mujoco.mjtGeom.mjGEOM_CYLINDER: 2, mujoco.mjtGeom.mjGEOM_ELLIPSOID: 3, mujoco.mjtGeom.mjGEOM_BOX: 3}
"""How many of a primitive's ``geom_size`` must be positive for it to enclose a volume (MuJoCo's XML reference,
geom/size; a capsule of half-length 0 is a sphere)."""


def check_closed(verts: np.ndarray, faces: np.ndarray, label: str) -> None:
  """Raises ValueError naming ``label`` unless every edge is shared by exactly two triangles in opposite
  directions and the signed volume is positive."""
  edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
  undirected = np.sort(edges, axis=1)
  _, ucounts = np.unique(undirected, axis=0, return_counts=True)
  if np.any(ucounts > 2):  # before the winding check, which such an edge also fails
    raise ValueError(f"geom {label}: {int(np.sum(ucounts > 2))} edges are shared by more than two triangles "
                     f"(non-manifold mesh); split it into closed parts, or {ALLOW_OPEN_HINT}")
  _, counts = np.unique(edges, axis=0, return_counts=True)
  if np.any(counts > 1):
    raise ValueError(
      f"geom {label}: {int(np.sum(counts > 1))} edges are used twice in the same direction, so its faces are "
      "inconsistently wound; fix the winding (all faces counter-clockwise seen from outside), or "
      f"{ALLOW_OPEN_HINT}"
    )
  open_edges = int(np.sum(ucounts == 1))
  if open_edges:
    raise ValueError(
      f"geom {label}: the mesh is open ({open_edges} boundary edges); hydrostatic pressure needs a closed "
      f"surface: close the mesh (e.g. add a deck or caps), or {ALLOW_OPEN_HINT}"
    )
  check_outward(_mesh_volume(verts, faces), label)


MESH_VOLUME_RTOL = 0.02
"""Relative difference between the volume MuJoCo gave a mesh's mass and the volume its closed surface encloses
over which ``mesh_inertia_warnings`` speaks up."""

INERTIA_SHAPE_RTOL = 1e-3
"""Relative match of a body's centre of mass and inertia per unit mass (m, m²), as MuJoCo compiled them, to those
of its geoms at one density under one mesh inertia mode, for that mode to count as the one MuJoCo used: the
modes of a non-convex mesh differ by far more."""

MESH_PROBE_FACES = 20000
"""Most faces of a mesh, and of a body's meshes together, that ``mesh_inertia_warnings`` recompiles (a body up to
once per mesh inertia mode): the check is advice, and a robot's fine visual meshes took seconds."""

_MESH_INERTIA_MODES = {"legacy": mujoco.mjtMeshInertia.mjMESH_INERTIA_LEGACY,
                       "convex": mujoco.mjtMeshInertia.mjMESH_INERTIA_CONVEX,
                       "exact": mujoco.mjtMeshInertia.mjMESH_INERTIA_EXACT,
                       "shell": mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL}

_SOLID_GEOMS = {int(t) for t in (mujoco.mjtGeom.mjGEOM_SPHERE, mujoco.mjtGeom.mjGEOM_CAPSULE,
                                  mujoco.mjtGeom.mjGEOM_ELLIPSOID, mujoco.mjtGeom.mjGEOM_CYLINDER,
                                  mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_MESH)}


def _add_probe_mesh(spec: mujoco.MjSpec, name: str, model: mujoco.MjModel, mesh: int, mode: str) -> None:
  """Adds compiled mesh ``mesh`` of ``model`` to ``spec`` as ``name``, under mesh inertia ``mode``."""
  verts, faces = mesh_arrays(model, mesh)
  spec.add_mesh(name=name, uservert=verts.ravel().tolist(), userface=faces.ravel().tolist(),
                inertia=_MESH_INERTIA_MODES[mode])


def _mesh_volumes_by_mode(model: mujoco.MjModel, mesh: int) -> dict:
  """The volumes (m³) that MuJoCo's 'legacy' and 'convex' mesh inertia give a closed mesh's mass at unit
  density, from one compile ('exact' takes the enclosed volume, 'shell' none)."""
  spec = mujoco.MjSpec()
  modes = ("legacy", "convex")
  for name in modes:
    _add_probe_mesh(spec, name, model, mesh, name)
    spec.worldbody.add_body(name=name).add_geom(type=mujoco.mjtGeom.mjGEOM_MESH, meshname=name, density=1.0)
  probe = spec.compile()
  return {name: float(probe.body_mass[b]) for b, name in enumerate(modes, start=1)}


def _inertia_per_mass(model: mujoco.MjModel, body: int) -> tuple[np.ndarray, np.ndarray]:
  """A body's centre of mass (m) and inertia tensor about it over its mass (m²), in the body's frame."""
  rot = np.zeros(9)
  mujoco.mju_quat2Mat(rot, model.body_iquat[body])
  rot = rot.reshape(3, 3)
  return np.array(model.body_ipos[body]), rot @ np.diag(model.body_inertia[body]) @ rot.T / model.body_mass[body]


def _body_geoms(model: mujoco.MjModel, body: int) -> range:
  return range(model.body_geomadr[body], model.body_geomadr[body] + model.body_geomnum[body])


def _body_at_one_density(model: mujoco.MjModel, body: int, mode: str):
  """The centre of mass and inertia per unit mass (``_inertia_per_mass``) that MuJoCo gives ``body`` with every
  geom at one density and every mesh under inertia ``mode``; None if a geom is not a solid that takes a mass."""
  spec = mujoco.MjSpec()
  probe_body = spec.worldbody.add_body()
  for g in _body_geoms(model, body):
    kind = int(model.geom_type[g])
    if kind not in _SOLID_GEOMS:
      return None
    geom = dict(type=mujoco.mjtGeom(kind), pos=model.geom_pos[g], quat=model.geom_quat[g], size=model.geom_size[g],
                density=1.0)
    if kind == mujoco.mjtGeom.mjGEOM_MESH:
      _add_probe_mesh(spec, f"m{g}", model, int(model.geom_dataid[g]), mode)
      geom["meshname"] = f"m{g}"
    probe_body.add_geom(**geom)
  return _inertia_per_mass(spec.compile(), 1)


def mesh_inertia_warnings(model: mujoco.MjModel, surfaces) -> list[str]:
  """For each body of the closed floating ``surfaces`` (``GeomSurface``) that holds a non-convex mesh: whether
  MuJoCo compiled its mass under a mesh inertia mode whose volume is not the one the closed mesh encloses.
  MuJoCo's default, 'legacy', sums the tetrahedra from the mesh's centre by their absolute volume, so those of
  faces that look back towards the centre add where they should subtract (a catamaran of two hulls in one
  mesh: 2.33 times its volume), and 'convex' takes the convex hull's; a mass from the geom's density is then
  that much too large, while hydro's buoyancy is the enclosed volume's. The mode is recognised by the body's
  centre of mass and inertia per unit mass, which are density-free, against those of its geoms at one density
  under each mode; a body whose geoms differ in density, or that has an explicit <inertial>, matches none and
  is left alone."""
  messages = []
  volumes: dict[int, dict] = {}  # per mesh: volume by mode
  candidates = collections.defaultdict(dict)  # body -> {geom: (mesh, enclosed volume)} of non-convex meshes
  for surf in surfaces:
    g = surf.geom_id
    if not surf.closed or model.geom_type[g] != mujoco.mjtGeom.mjGEOM_MESH or model.body_mass[surf.body_id] <= 0:
      continue
    mesh = int(model.geom_dataid[g])
    if model.mesh_facenum[mesh] > MESH_PROBE_FACES:
      continue
    if mesh not in volumes:
      try:  # advice only: a mesh that MuJoCo compiles under one mode may fail under another
        volumes[mesh] = _mesh_volumes_by_mode(model, mesh)
      except ValueError:
        volumes[mesh] = {}
    if any(abs(v / surf.volume - 1.0) > MESH_VOLUME_RTOL for v in volumes[mesh].values()):
      candidates[surf.body_id][g] = (mesh, surf.volume)
  for body, meshes in sorted(candidates.items()):  # bodies with no such mesh: every solid mode takes its volume
    body_faces = sum(int(model.mesh_facenum[model.geom_dataid[g]]) for g in _body_geoms(model, body)
                     if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH)
    if body_faces > MESH_PROBE_FACES:
      continue  # too costly to tell
    com, inertia = _inertia_per_mass(model, body)
    scale = math.sqrt(max(np.linalg.eigvalsh(inertia).max(), 1e-30))  # the radius of gyration, m
    mode = None
    for candidate in _MESH_INERTIA_MODES:
      try:
        probe = _body_at_one_density(model, body, candidate)
      except ValueError:  # another geom of the body, not floating, that this mode cannot compile
        probe = None
      if probe is None:
        break
      if (np.abs(probe[0] - com).max() <= INERTIA_SHAPE_RTOL * scale
          and np.abs(probe[1] - inertia).max() <= INERTIA_SHAPE_RTOL * scale**2):
        mode = candidate
        break
    if mode not in ("legacy", "convex"):
      continue  # exact, shell (a deliberate surface mass), masses or an inertia of the user's own
    default = " (MuJoCo's default)" if mode == "legacy" else ""
    for g, (mesh, enclosed) in sorted(meshes.items()):
      volume = volumes[mesh][mode]
      if abs(volume / enclosed - 1.0) <= MESH_VOLUME_RTOL:
        continue
      messages.append(
        f"geom {geom_label(model, g)}: MuJoCo compiled its mass and inertia under mesh inertia '{mode}'{default}, "
        f"from a volume of {volume:.4g} m³, where its closed mesh encloses {enclosed:.4g} m³, the volume hydro "
        f"floats: a mass from the geom's density is {volume / enclosed:.3g} times that density's (the body floats "
        f"{'deeper' if volume > enclosed else 'higher'} than it would), and its inertia is not the mesh's (its "
        "roll and pitch periods are off); give the mesh <mesh ... inertia=\"exact\"/>")
  return messages


def mesh_arrays(model: mujoco.MjModel, mesh: int) -> tuple[np.ndarray, np.ndarray]:
  """Vertices (m, float64, MuJoCo's mesh frame) and faces (vertex indices) of compiled mesh ``mesh``."""
  va, vn = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
  fa, fn = model.mesh_faceadr[mesh], model.mesh_facenum[mesh]
  return np.array(model.mesh_vert[va:va + vn], float), np.array(model.mesh_face[fa:fa + fn], int)


def check_outward(volume: float, label: str) -> None:
  """Raises ValueError naming ``label`` unless the signed volume (m³) is positive: an inside-out surface, open
  or closed, would take buoyancy pointing down."""
  if volume <= 0.0:
    raise ValueError(
      f"geom {label}: the mesh is inside-out (signed volume {volume:.4g} m³ <= 0); reverse the winding of "
      "its faces so normals point outward (allow_open does not accept it: its buoyancy would point down)"
    )


def geom_surface(model: mujoco.MjModel, geom_id: int, allow_open: bool = False) -> GeomSurface:
  """The closed triangle set of one geom, in its body's frame, checked."""
  label = geom_label(model, geom_id)
  gtype = int(model.geom_type[geom_id])
  size = np.array(model.geom_size[geom_id], float)
  if gtype == mujoco.mjtGeom.mjGEOM_MESH:
    verts, faces = mesh_arrays(model, int(model.geom_dataid[geom_id]))
    if len(faces) == 0:
      raise ValueError(f"geom {label}: mesh has no faces")
  elif gtype in (mujoco.mjtGeom.mjGEOM_PLANE, mujoco.mjtGeom.mjGEOM_HFIELD, mujoco.mjtGeom.mjGEOM_SDF):
    raise ValueError(
      f"geom {label}: a {mujoco.mjtGeom(gtype).name[7:].lower()} has no closed surface and cannot float; "
      "leave it out of mjfloat/geoms"
    )
  else:
    extent = size[:PRIMITIVE_SIZES.get(gtype, 0)]
    if not np.all(extent > 0.0):
      raise ValueError(f"geom {label}: a {mujoco.mjtGeom(gtype).name[7:].lower()} of size {extent.tolist()} m "
                       "encloses no volume; give it positive sizes")
    verts, faces = primitive_mesh(gtype, size)
  scale = float(np.ptp(verts, axis=0).max()) or 1.0
  verts, faces = weld_vertices(verts, faces, 1e-9 * scale)
  tri = verts[faces]
  area2 = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
  keep = area2 > 2.0 * DEGENERATE_AREA * scale**2
  dropped = int(np.sum(~keep))
  if dropped and dropped == len(faces):
    raise ValueError(f"geom {label}: every triangle has zero area")
  # Zero-area slivers still carry edges of the closed surface: check closure on all faces first.
  nondegen = faces[np.array([len(set(f)) == 3 for f in faces])]
  closed = True
  try:
    check_closed(verts, nondegen, label)
  except ValueError:
    if not allow_open:
      raise
    closed = False
  faces = faces[keep]
  rot = _quat_to_mat(model.geom_quat[geom_id])
  body_verts = verts @ rot.T + model.geom_pos[geom_id]
  tris = body_verts[faces]
  caps = np.zeros((0, 3, 3))
  if not closed:  # an open surface that ``allow_open`` let through: its holes capped, wherever its origin lies
    caps = hole_caps(body_verts, nondegen)
  volume = _signed_volume(np.concatenate([tris, caps]))
  if not closed:
    check_outward(volume, label)
  area = float(0.5 * np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]), axis=1).sum())
  name = model.geom(geom_id).name or f"geom {geom_id}"
  return GeomSurface(geom_id, name, int(model.geom_bodyid[geom_id]), tris, area, volume, dropped, closed, caps)


def hole_caps(verts: np.ndarray, faces: np.ndarray) -> np.ndarray:
  """(n, 3, 3) triangles, m, that close the holes of an open surface (``faces`` into ``verts``, welded): each
  hole, a connected set of boundary edges (used by one face, or by an unmatched number of each winding),
  gets a fan from the mean of its edges' midpoints weighted by length, winding against the faces' so that
  the capped surface is closed and outward. A flat hole (an open box's top) is capped exactly; the signed
  volume of tetrahedra from an origin over an open surface depends on where that origin is (an open box's
  heave added mass went from 736 kg to 0 and 898 kg with its geom's offset), that of the capped one does
  not."""
  count: dict[tuple[int, int], int] = {}
  for f in faces:
    for a, b in ((f[0], f[1]), (f[1], f[2]), (f[2], f[0])):
      count[(a, b)] = count.get((a, b), 0) + 1
  boundary = []  # directed edges a → b of the faces not cancelled by a b → a of another face
  for (a, b), n in count.items():
    boundary += [(a, b)] * max(n - count.get((b, a), 0), 0)
  if not boundary:
    return np.zeros((0, 3, 3))
  parent = list(range(len(verts)))  # holes: boundary edges connected through shared vertices

  def root(v):
    while parent[v] != v:
      parent[v] = parent[parent[v]]
      v = parent[v]
    return v

  for a, b in boundary:
    parent[root(a)] = root(b)
  holes: dict[int, list] = {}
  for a, b in boundary:
    holes.setdefault(root(a), []).append((a, b))
  caps = []
  for edges in holes.values():
    e = np.array(edges)
    length = np.linalg.norm(verts[e[:, 1]] - verts[e[:, 0]], axis=1)
    centre = ((verts[e[:, 0]] + verts[e[:, 1]]) * length[:, None]).sum(0) / (2.0 * length.sum())
    caps += [(verts[b], verts[a], centre) for a, b in edges]
  return np.array(caps, float)



def _triangle_set_key(tris: np.ndarray) -> bytes:
  """The triangle set of a surface, independent of triangle order and of where each triangle's vertex list
  starts (orientation kept), rounded to 1e-9 of its size: equal for two geoms with the same surface."""
  scale = float(np.ptp(tris.reshape(-1, 3), axis=0).max()) or 1.0
  q = np.round(tris / (1e-9 * scale)).astype(np.int64)

  def before(a, b):  # lexicographic a < b, per triangle
    return (a[:, 0] < b[:, 0]) | ((a[:, 0] == b[:, 0]) & ((a[:, 1] < b[:, 1]) | ((a[:, 1] == b[:, 1]) & (a[:, 2] < b[:, 2]))))

  v0, v1, v2 = q[:, 0], q[:, 1], q[:, 2]
  start = np.where(before(v0, v1) & before(v0, v2), 0, np.where(before(v1, v2) & before(v1, v0), 1, 2))
  # rotate each triangle's vertices so that the least comes first (a rotation keeps the winding)
  q = np.stack([q[np.arange(len(q)), (start + k) % 3] for k in range(3)], axis=1).reshape(len(q), 9)
  q = q[np.lexsort(q.T[::-1])]
  return q.tobytes()


def without_duplicates(surfaces: list[GeomSurface]) -> tuple[list[GeomSurface], list[tuple[GeomSurface, GeomSurface]]]:
  """``surfaces`` without the geoms whose triangles repeat those of an earlier geom of the same body (a
  visual mesh over its collision copy, common in robot models), and the (duplicate, kept) pairs. A union
  keeps one of two identical solids; this keeps it exactly, also for open surfaces, which a union cannot
  take."""
  seen: dict[tuple[int, bytes], GeomSurface] = {}
  kept, duplicates = [], []
  for s in surfaces:
    key = (s.body_id, _triangle_set_key(s.triangles))
    if key in seen:
      duplicates.append((s, seen[key]))
    else:
      seen[key] = s
      kept.append(s)
  return kept, duplicates


def solid_moments(tris: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
  """Volume (m³), centroid (m) and covariance (m²) of the solid bounded by closed triangles, by signed
  tetrahedra from the origin (e.g. Eberly, *Polyhedral Mass Properties*, 2002)."""
  a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
  vol6 = np.einsum("ij,ij->i", a, np.cross(b, c))
  volume = vol6.sum() / 6.0
  centroid = ((a + b + c) * vol6[:, None]).sum(0) / 24.0 / volume
  # ∫ x xᵀ dV over each tetrahedron (0, a, b, c) = vol/20 · (Σ v vᵀ + (Σ v)(Σ v)ᵀ)
  s = a + b + c
  second = (np.einsum("i,ij,ik->jk", vol6 / 6.0 / 20.0, s, s)
            + sum(np.einsum("i,ij,ik->jk", vol6 / 6.0 / 20.0, v, v) for v in (a, b, c)))
  cov = second / volume - np.outer(centroid, centroid)
  return float(volume), centroid, cov


def _union_moments(tris: np.ndarray, cells: np.ndarray | None) -> tuple[float, np.ndarray, np.ndarray]:
  """``solid_moments`` of closed triangles less ``cells`` (n, 4: centre m, volume m³), point volumes that
  they count twice (the shared volume of overlapping geoms, ``overlap_cells``)."""
  volume, centroid, cov = solid_moments(tris)
  if cells is None or not len(cells):
    return volume, centroid, cov
  shared = cells[:, 3].sum()
  first = volume * centroid - (cells[:, :3] * cells[:, 3:]).sum(axis=0)
  second = volume * (cov + np.outer(centroid, centroid)) - np.einsum("i,ij,ik->jk", cells[:, 3], cells[:, :3],
                                                                    cells[:, :3])
  volume -= shared
  centroid = first / volume
  return float(volume), centroid, second / volume - np.outer(centroid, centroid)


def equivalent_ellipsoid(tris: np.ndarray,
                         cells: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
  """Centre (m), semi-axes (m) and axes (columns, body frame) of the uniform ellipsoid with the same
  volume covariance as the solid (less ``cells``: see ``_union_moments``): a solid ellipsoid has covariance
  diag(a², b², c²)/5."""
  _, centroid, cov = _union_moments(tris, cells)
  eigval, eigvec = np.linalg.eigh(cov)
  return centroid, np.sqrt(5.0 * np.maximum(eigval, 1e-12)), eigvec


def ellipsoid_excess(tris: np.ndarray, cells: np.ndarray | None = None) -> tuple[float, float]:
  """(V, V_e/V − 1) of a closed solid (less ``cells``): its volume (m³) and how much larger the equivalent
  ellipsoid is. Of all solids with one covariance the ellipsoid has the largest volume, so the excess is ≥ 0:
  zero for an ellipsoid, 0.13 for any box, 0.08 for a cylinder, 2.0 for a lifebuoy's ring, 2.6 for two hulls
  0.6 m wide and 2 m apart."""
  volume, _, cov = _union_moments(tris, cells)
  ellipsoid = 4.0 / 3.0 * math.pi * math.sqrt(max(np.linalg.det(5.0 * cov), 0.0))
  return volume, ellipsoid / volume - 1.0 if volume > 0 else 0.0


def _bounds(tris: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
  return tris.min(axis=(0, 1)), tris.max(axis=(0, 1))


def triangle_clusters(tris: np.ndarray, size: int) -> list[np.ndarray]:
  """Indices of ``tris`` (n, 3, 3) in spatially compact groups of at most ``size``: recursive splits of the
  centroids at a multiple of ``size`` near the median of the widest axis (a bounding-volume hierarchy's
  leaves). A water plane then crosses few groups: the others lie wholly above it (nothing to add) or
  wholly below it (their sums are linear in the plane, so they are added in closed form)."""
  centroids = tris.mean(axis=1)
  out, stack = [], [np.arange(len(tris))]
  while stack:
    idx = stack.pop()
    if len(idx) <= size:
      out.append(idx)
      continue
    c = centroids[idx]
    order = idx[np.argsort(c[:, np.argmax(np.ptp(c, axis=0))], kind="stable")]
    cut = max(size, (len(idx) // 2 // size) * size)  # full groups on one side
    stack += [order[cut:], order[:cut]]
  return out


class Solid:
  """The solid bounded by the closed triangles ``tris`` (n, 3, 3), set up once for many inside tests."""

  def __init__(self, tris: np.ndarray):
    self.tris = tris
    self.lo, self.hi = tris.min(axis=(0, 1)), tris.max(axis=(0, 1))
    self.scale = float(np.max(self.hi - self.lo))
    a, b, c = tris[:, 0], tris[:, 1], tris[:, 2]
    area2 = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    keep = np.abs(area2) > 1e-18 * self.scale**2  # vertical triangles: a vertical ray never crosses them
    self.a, self.b, self.c, self.area2 = a[keep], b[keep], c[keep], area2[keep]
    self.tmin = np.minimum(np.minimum(self.a, self.b), self.c)[:, :2]
    self.tmax = np.maximum(np.maximum(self.a, self.b), self.c)[:, :2]
    self._grid = None

  def _bins(self):
    """The horizontal grid over the solid's box, built at the first query: (origin m, cell size m, cells per
    axis, CSR start of each cell's triangles, their indices, ``_terms``). A triangle is listed in the cells
    of each grid column that its part within the column's strip spans (a long sliver across the grid lists
    few cells of its box), with a margin far above round-off, so a query tests a superset of the triangles
    over it."""
    if self._grid is None:
      n = len(self.a)
      lo, extent = self.lo[:2], np.maximum(self.hi[:2] - self.lo[:2], 1e-30)
      typical = float(np.median(np.max(self.tmax - self.tmin, axis=1))) if n else 1.0
      count = np.ceil(INSIDE_GRID_FINENESS * np.max(extent) / max(typical, 1e-30))
      count = int(np.clip(count, 1, INSIDE_GRID_MAX))
      pad = 1e-9 * self.scale
      size = extent / count
      # (triangle, column) entries, and the span in y of the triangle's edges within the column's strip
      first = np.clip(np.floor((self.tmin[:, 0] - pad - lo[0]) / size[0]).astype(int), 0, count - 1)
      last = np.clip(np.floor((self.tmax[:, 0] + pad - lo[0]) / size[0]).astype(int), 0, count - 1)
      span = last - first + 1
      tri = np.repeat(np.arange(n), span)
      column = first[tri] + np.arange(len(tri)) - np.repeat(np.cumsum(span) - span, span)
      x0, x1 = lo[0] + column * size[0] - pad, lo[0] + (column + 1) * size[0] + pad
      ylo, yhi = np.full(len(tri), np.inf), np.full(len(tri), -np.inf)
      corners = (self.a[tri, :2], self.b[tri, :2], self.c[tri, :2])
      for e in range(3):
        p, q = corners[e], corners[(e + 1) % 3]
        dx = q[:, 0] - p[:, 0]
        flat = np.abs(dx) <= 1e-12 * self.scale  # a vertical edge: all of it or none in the strip
        inv = 1.0 / np.where(flat, 1.0, dx)
        t0, t1 = (x0 - p[:, 0]) * inv, (x1 - p[:, 0]) * inv
        in_strip = (p[:, 0] >= x0) & (p[:, 0] <= x1)
        tlo = np.where(flat, np.where(in_strip, 0.0, 2.0), np.maximum(np.minimum(t0, t1), 0.0))
        thi = np.where(flat, 1.0, np.minimum(np.maximum(t0, t1), 1.0))
        meets = tlo <= thi
        for t in (tlo, thi):
          y = p[:, 1] + np.clip(t, 0.0, 1.0) * (q[:, 1] - p[:, 1])
          ylo = np.where(meets, np.minimum(ylo, y), ylo)
          yhi = np.where(meets, np.maximum(yhi, y), yhi)
      keep = ylo <= yhi
      tri, column, ylo, yhi = tri[keep], column[keep], ylo[keep], yhi[keep]
      row0 = np.clip(np.floor((ylo - pad - lo[1]) / size[1]).astype(int), 0, count - 1)
      row1 = np.clip(np.floor((yhi + pad - lo[1]) / size[1]).astype(int), 0, count - 1)
      rows = row1 - row0 + 1
      cell = (np.repeat(column * count + row0, rows) + np.arange(rows.sum())
              - np.repeat(np.cumsum(rows) - rows, rows))
      tri = np.repeat(tri, rows)
      order = np.argsort(cell, kind="stable")
      start = np.searchsorted(cell[order], np.arange(count * count + 1))
      self._grid = (lo, size, count, start, tri[order], self._terms())
    return self._grid

  def _terms(self) -> list[np.ndarray]:
    """Per triangle the terms of the crossing test of ``inside``, each contiguous: a gather of each is
    several times faster than of the rows of one (n, 10) array."""
    a, b, c = self.a, self.b, self.c
    return [np.ascontiguousarray(x) for x in (a[:, 0], a[:, 1], a[:, 2], b[:, 2], c[:, 2], c[:, 1] - a[:, 1],
                                              c[:, 0] - a[:, 0], b[:, 0] - a[:, 0], b[:, 1] - a[:, 1], self.area2)]

  def inside(self, points: np.ndarray, chunk_pairs: int = INSIDE_CHUNK_PAIRS) -> np.ndarray:
    """Whether each of ``points`` (m, 3) lies inside: the parity of the crossings of the vertical ray up
    from the point (Jordan curve theorem). A point off the bounding box crosses nothing; the others test
    only the triangles listed in their cell of a horizontal grid (``_bins``), or all when they are few."""
    columns = np.ascontiguousarray(np.asarray(points, float).T)
    inside = np.zeros(columns.shape[1], bool)
    x, y, z = columns
    in_box = np.flatnonzero((x >= self.lo[0]) & (x <= self.hi[0]) & (y >= self.lo[1]) & (y <= self.hi[1])
                            & (z >= self.lo[2]) & (z <= self.hi[2]))
    if not len(in_box) or not len(self.a):
      return inside
    # Points on a grid (cell centres, split triangles) can put the ray exactly through edges of
    # axis-aligned or symmetric meshes, where the crossing would count twice: move them off by a tiny
    # irrational step, horizontal, as only the ray matters.
    nudge = GENERIC_DIRECTION * np.array([1.0, 1.0, 0.0]) * (1e-7 * self.scale)
    qx, qy, qz = x.take(in_box) + nudge[0], y.take(in_box) + nudge[1], z.take(in_box)
    n = len(in_box)
    if n * len(self.a) <= INSIDE_DENSE_PAIRS and self._grid is None:
      # few points: every triangle for each, as a grid would cost more to build than it saves
      terms, start, listed = self._terms(), np.zeros(1, int), np.arange(len(self.a))
      cell = np.zeros(n, int)
      per_point = np.full(n, len(self.a))
    else:
      origin, size, count, start, listed, terms = self._bins()
      cell = (np.clip(np.floor((qx - origin[0]) / size[0]).astype(int), 0, count - 1) * count
              + np.clip(np.floor((qy - origin[1]) / size[1]).astype(int), 0, count - 1))
      per_point = start.take(cell + 1) - start.take(cell)
    ends = np.cumsum(per_point)
    crossings = np.zeros(n, np.int64)
    ax, ay, az, bz, cz, cay, cax, bax, bay, area2 = terms
    s0 = 0
    while s0 < n:
      # the next points whose (point, triangle) pairs stay within chunk_pairs
      base = ends[s0 - 1] if s0 else 0
      s1 = max(s0 + 1, int(np.searchsorted(ends, base + chunk_pairs, side="right")))
      num = per_point[s0:s1]
      pt = np.repeat(np.arange(s0, s1), num)
      tri = listed.take(np.repeat(start.take(cell[s0:s1]) - (np.cumsum(num) - num), num) + np.arange(len(pt)))
      dx, dy = qx.take(pt) - ax.take(tri), qy.take(pt) - ay.take(tri)
      # barycentric coordinates of the point's projection in each projected triangle
      den = area2.take(tri)
      wb = (dx * cay.take(tri) - dy * cax.take(tri)) / den
      wc = (bax.take(tri) * dy - bay.take(tri) * dx) / den
      wa = 1.0 - wb - wc
      over = np.flatnonzero((wa >= 0) & (wb >= 0) & (wc >= 0))
      # the height of the triangle over the point, only where the point's projection is in it
      pt, tri = pt.take(over), tri.take(over)
      up = wa.take(over) * az.take(tri) + wb.take(over) * bz.take(tri) + wc.take(over) * cz.take(tri) > qz.take(pt)
      crossings += np.bincount(pt[up], minlength=n)
      s0 = s1
    inside[in_box] = crossings % 2 == 1
    return inside


def _grid_counts(extent: np.ndarray, cells: int) -> np.ndarray:
  """Cells per axis of a grid of about ``cells`` near-cubic cells over a box of ``extent`` (m); an axis
  thinner than a cell gets one, and the others share the count (no blow-up for flat boxes)."""
  counts = np.ones(3, int)
  free = np.ones(3, bool)
  for _ in range(3):
    side = (np.prod(extent[free]) / cells) ** (1.0 / free.sum())
    thin = free & (extent < side)
    if not thin.any():
      counts[free] = np.maximum(1, np.round(extent[free] / side)).astype(int)
      break
    free &= ~thin
    if not free.any():
      break
  return counts


def overlap_cells(geoms: list[GeomSurface], rng: np.random.Generator, cells: int = OVERLAP_CELLS,
                  solids: list[Solid] | None = None) -> np.ndarray:
  """Volume cells of the solid shared by geoms of one body: (k, 4) rows of a point (body frame, m) and the
  volume it stands for (m³). For every pair whose boxes meet, a grid of about ``cells`` cells is laid
  over the shared box with one jittered point per cell (stratified sampling); a point inside both geoms
  is kept. A point inside k geoms is counted k times by the closed surfaces and is drawn by all k(k−1)/2
  pairs, so it carries 2/k of its cell: the cells sum to the excess volume Σ V_geom − V_union in
  expectation. ``solids``: the geoms' ``Solid``, if the caller has them."""
  out = []
  boxes = [_bounds(g.triangles) for g in geoms]
  solids = solids or [Solid(g.triangles) for g in geoms]
  for i in range(len(geoms)):
    for j in range(i + 1, len(geoms)):
      lo, hi = np.maximum(boxes[i][0], boxes[j][0]), np.minimum(boxes[i][1], boxes[j][1])
      extent = hi - lo
      if np.any(extent <= 0.0):
        continue
      counts = _grid_counts(extent, cells)
      size = extent / counts
      grid = np.stack(np.meshgrid(*(np.arange(n) for n in counts), indexing="ij"), -1).reshape(-1, 3)
      points = lo + (grid + rng.random(grid.shape)) * size
      first, second = sorted((i, j), key=lambda g: len(geoms[g].triangles))  # the cheaper test first
      points = points[solids[first].inside(points)]
      points = points[solids[second].inside(points)]
      if not len(points):
        continue
      multiplicity = np.full(len(points), 2.0)
      for k, g in enumerate(geoms):
        if k not in (i, j):
          multiplicity += solids[k].inside(points)
      out.append(np.column_stack([points, np.prod(size) * 2.0 / multiplicity]))
  return np.concatenate(out) if out else np.zeros((0, 4))


def _cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
  """Row-wise cross products of (n, 3) arrays: ``np.cross``'s values, without its axis handling."""
  return np.stack([u[:, 1] * v[:, 2] - u[:, 2] * v[:, 1], u[:, 2] * v[:, 0] - u[:, 0] * v[:, 2],
                   u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]], axis=1)


def _segments_cross(a: np.ndarray, b: np.ndarray, tri: np.ndarray) -> np.ndarray:
  """Whether segment a[k]–b[k] crosses triangle tri[k] (Möller & Trumbore 1997, ray–triangle, clipped to
  the segment); segments parallel to the plane count as not crossing."""
  e1, e2, d = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0], b - a
  p = _cross(d, e2)
  det = np.einsum("ij,ij->i", e1, p)
  ok = np.abs(det) > 1e-30
  inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
  s = a - tri[:, 0]
  u = np.einsum("ij,ij->i", s, p) * inv
  q = _cross(s, e1)
  v = np.einsum("ij,ij->i", d, q) * inv
  w = np.einsum("ij,ij->i", e2, q) * inv
  return ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (w >= 0) & (w <= 1)


def _meeting_pairs(a: np.ndarray, b: np.ndarray, chunk_pairs: int = 4_000_000) -> tuple[np.ndarray, np.ndarray]:
  """Index pairs (i, j) of triangles a[i], b[j] whose bounding boxes meet."""
  if not len(a) or not len(b):
    return np.zeros(0, int), np.zeros(0, int)
  alo, ahi, blo, bhi = a.min(1), a.max(1), b.min(1), b.max(1)
  # Only triangles within the other set's box can meet any of it: the dense test runs on those.
  ia = np.flatnonzero(np.all((ahi >= blo.min(0)) & (alo <= bhi.max(0)), axis=1))
  ib = np.flatnonzero(np.all((bhi >= alo.min(0)) & (blo <= ahi.max(0)), axis=1))
  if not len(ia) or not len(ib):
    return np.zeros(0, int), np.zeros(0, int)
  alo, ahi, blo, bhi = alo[ia], ahi[ia], blo[ib].T, bhi[ib].T
  step = max(1, chunk_pairs // len(ib))
  out_i, out_j = [], []
  for start in range(0, len(ia), step):
    lo, hi = alo[start:start + step], ahi[start:start + step]
    meet = (hi[:, :1] >= blo[0]) & (lo[:, :1] <= bhi[0])
    for axis in (1, 2):
      meet &= (hi[:, axis:axis + 1] >= blo[axis]) & (lo[:, axis:axis + 1] <= bhi[axis])
    i, j = np.nonzero(meet)
    out_i.append(ia[i + start])
    out_j.append(ib[j])
  return np.concatenate(out_i), np.concatenate(out_j)


def _triangles_meet(a: np.ndarray, b: np.ndarray, na: np.ndarray, oa: np.ndarray, nb: np.ndarray, ob: np.ndarray,
                    margin: float) -> np.ndarray:
  """Whether triangles a[k] and b[k] intersect: iff an edge of one crosses the other. ``na``, ``nb``: unit
  normals, ``oa``, ``ob``: plane offsets (m), x·n = o on the plane. An edge whose ends both lie farther than
  ``margin`` (m) on one side of the other's plane cannot cross it, whatever the round-off of
  ``_segments_cross``, so only the edges that straddle the plane are tested, and only on pairs not yet found
  to meet: the same answer as testing all six edges."""
  hit = np.zeros(len(a), bool)
  for tri, other, n, o in ((a, b, nb, ob), (b, a, na, oa)):
    dist = np.einsum("ikj,ij->ik", tri, n) - o[:, None]
    above, below = dist > margin, dist < -margin
    for e in range(3):
      f = (e + 1) % 3
      sel = np.flatnonzero(~hit & ~(above[:, e] & above[:, f]) & ~(below[:, e] & below[:, f]))
      if len(sel):
        hit[sel] = _segments_cross(tri[sel, e], tri[sel, f], other.take(sel, axis=0))
  return hit


def _corner_min(tris: np.ndarray) -> np.ndarray:
  """Each triangle's lower box corner (n, 3): ``tris.min(axis=1)``, the same values several times faster."""
  return np.minimum(np.minimum(tris[:, 0], tris[:, 1]), tris[:, 2])


def _corner_max(tris: np.ndarray) -> np.ndarray:
  """Each triangle's upper box corner (n, 3)."""
  return np.maximum(np.maximum(tris[:, 0], tris[:, 1]), tris[:, 2])


def _longest_edge(tris: np.ndarray) -> np.ndarray:
  """Each triangle's longest edge (n,), m."""
  sides = np.empty_like(tris)
  np.subtract(tris[:, 1:], tris[:, :2], out=sides[:, :2])
  np.subtract(tris[:, 0], tris[:, 2], out=sides[:, 2])
  square = np.einsum("ikj,ikj->ik", sides, sides)
  return np.sqrt(np.maximum(np.maximum(square[:, 0], square[:, 1]), square[:, 2]))


def _covered(points: np.ndarray, others: list[Solid]) -> np.ndarray:
  """Whether each point is inside at least one of the solids ``others``."""
  inside = np.zeros(len(points), bool)
  for solid in others:
    rest = np.flatnonzero(~inside)
    if len(rest):
      inside[rest] = solid.inside(points[rest])
  return inside


def covered_surface(tris: np.ndarray, others: list[Solid], origin: np.ndarray, finest: float):
  """The part of the closed surface ``tris`` (n, 3, 3), outward, that lies inside any of the solids
  ``others``: per triangle its covered area (m²), and over all of it ∫(x − o)·n dA/3 (m³) and
  ∫(x − o)((x − o)·n) dA/4 (m⁴) about ``origin``. Summed over every geom of a body these are the volume
  the geoms share in excess of their union, Σ V_i − V_union, and its first moment (by the divergence
  theorem, applied to each geom and to the union, whose boundary is the uncovered surface). Triangles that
  another surface crosses are split in four until their edges are shorter than ``finest`` (m); every other
  piece is wholly in or out and is classified by its centroid, as are the finest pieces."""
  n_tri = len(tris)
  covered_area = np.zeros(n_tri)
  volume = 0.0
  moment = np.zeros(3)
  if not n_tri or not others:
    return covered_area, volume, moment
  normal = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
  normal /= np.linalg.norm(normal, axis=1, keepdims=True)
  all_others = np.concatenate([solid.tris for solid in others])
  lo, hi = all_others.min((0, 1)), all_others.max((0, 1))
  near = np.all((tris.max(1) >= lo) & (tris.min(1) <= hi), axis=1)  # the rest is uncovered
  piece, owner = tris[near], np.flatnonzero(near)
  # Candidate pairs (piece, other triangle) with meeting boxes; a piece's children can only meet the
  # triangles their parent met, so the pairs are inherited level by level and the search stays local.
  pair_piece, pair_other = _meeting_pairs(piece, all_others)
  other_normal = _cross(all_others[:, 1] - all_others[:, 0], all_others[:, 2] - all_others[:, 0])
  other_normal /= np.maximum(np.linalg.norm(other_normal, axis=1, keepdims=True), 1e-300)
  other_offset = np.einsum("ij,ij->i", all_others[:, 0], other_normal)
  offset = np.einsum("ij,ij->i", tris[:, 0], normal)  # the plane of every piece of a triangle
  other_lo, other_hi = _corner_min(all_others), _corner_max(all_others)
  margin = SEPARATION_MARGIN * finest / UNION_RESOLUTION  # of the body's size, as ``finest``
  coarse = np.flatnonzero(_longest_edge(piece).take(pair_piece) > finest)
  pair_piece, pair_other = pair_piece.take(coarse), pair_other.take(coarse)
  while len(piece):
    pair_owner = owner.take(pair_piece)
    hit = np.flatnonzero(_triangles_meet(piece.take(pair_piece, axis=0), all_others.take(pair_other, axis=0),
                                         normal.take(pair_owner, axis=0), offset.take(pair_owner),
                                         other_normal.take(pair_other, axis=0), other_offset.take(pair_other),
                                         margin))
    pair_piece, pair_other = pair_piece.take(hit), pair_other.take(hit)
    split = np.zeros(len(piece), bool)
    split[pair_piece] = True
    whole = np.flatnonzero(~split)
    if len(whole):
      p, o = piece.take(whole, axis=0), owner.take(whole)
      inside = np.flatnonzero(_covered((p[:, 0] + p[:, 1] + p[:, 2]) / 3, others))
      p, o = p.take(inside, axis=0), o.take(inside)
      cross = _cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
      area = 0.5 * np.sqrt(cross[:, 0] ** 2 + cross[:, 1] ** 2 + cross[:, 2] ** 2)
      covered_area += np.bincount(o, area, minlength=n_tri)
      v = p - origin
      nrm = normal.take(o, axis=0)
      total = v[:, 0] + v[:, 1] + v[:, 2]
      volume += float(np.sum(area * np.einsum("ij,ij->i", total / 3, nrm)) / 3.0)
      # ∫ x xᵀ dA over a triangle = area/12 · (Σ v vᵀ + (Σ v)(Σ v)ᵀ), then times n
      second_n = (np.einsum("ikj,ik->ij", v, np.einsum("ikj,ij->ik", v, nrm))
                  + total * np.einsum("ij,ij->i", total, nrm)[:, None])
      moment += (area[:, None] * second_n).sum(axis=0) / 12.0 / 4.0
    # split the crossed pieces in four; children inherit their parent's crossing pairs
    parents = np.flatnonzero(split)
    new_index = np.full(len(piece), -1)
    new_index[parents] = np.arange(len(parents))
    p = piece.take(parents, axis=0)
    m01, m12, m20 = (p[:, 0] + p[:, 1]) / 2, (p[:, 1] + p[:, 2]) / 2, (p[:, 2] + p[:, 0]) / 2
    piece = np.empty((4, len(parents), 3, 3))  # child c of every parent, then child c + 1
    for c, corners in enumerate(((p[:, 0], m01, m20), (m01, p[:, 1], m12), (m20, m12, p[:, 2]), (m01, m12, m20))):
      for k, corner in enumerate(corners):
        piece[c, :, k] = corner
    piece = piece.reshape(-1, 3, 3)
    owner = np.tile(owner.take(parents), 4)
    k = new_index.take(pair_piece)
    pair_piece = np.concatenate([k + c * len(parents) for c in range(4)])
    pair_other = np.tile(pair_other, 4)
    # pieces no longer than the resolution are not split again: their pairs go before the box test
    coarse = np.flatnonzero(_longest_edge(piece).take(pair_piece) > finest)
    pair_piece, pair_other = pair_piece.take(coarse), pair_other.take(coarse)
    lo, hi = _corner_min(piece), _corner_max(piece)
    meets = ((hi.take(pair_piece, axis=0) >= other_lo.take(pair_other, axis=0))
             & (lo.take(pair_piece, axis=0) <= other_hi.take(pair_other, axis=0)))
    keep = np.flatnonzero(meets[:, 0] & meets[:, 1] & meets[:, 2])
    pair_piece, pair_other = pair_piece.take(keep), pair_other.take(keep)
  return covered_area, volume, moment


UNION_CACHE_BYTES = 64 << 20
"""Memory for remembered union tables, bytes: building the same model again (an environment per worker, a
reset that reloads the MJCF) reuses them instead of seconds of geometry for a robot of many geoms. The
oldest go first."""

_union_cache: collections.OrderedDict = collections.OrderedDict()


def union_tables(geoms: list[GeomSurface], rng: np.random.Generator):
  """``_union_tables``, remembered per (triangles of the body's geoms, state of ``rng``, the settings above):
  a hit returns copies of the same tables and leaves ``rng`` where building them would have, so results
  never depend on whether the cache was used."""
  settings = (OVERLAP_CELLS, UNION_RESOLUTION, SHARED_VOLUME_FLOOR, GENERIC_NUDGE, GENERIC_DIRECTION.tolist())
  digest = hashlib.sha1(repr((rng.bit_generator.state, settings)).encode())
  for g in geoms:
    digest.update(np.ascontiguousarray(g.triangles, dtype=np.float64).tobytes())
    digest.update(b"|")
  key = digest.hexdigest()
  hit = _union_cache.get(key)
  if hit is None:
    cells, exposed = _union_tables(geoms, rng)
    hit = (cells, exposed, rng.bit_generator.state, cells.nbytes + sum(e.nbytes for e in exposed))
    _union_cache[key] = hit
    while sum(entry[3] for entry in _union_cache.values()) > UNION_CACHE_BYTES and len(_union_cache) > 1:
      _union_cache.popitem(last=False)
  _union_cache.move_to_end(key)
  cells, exposed, state, _ = hit
  rng.bit_generator.state = state
  return cells.copy(), [e.copy() for e in exposed]


def _union_tables(geoms: list[GeomSurface], rng: np.random.Generator):
  """Load-time tables that make the geoms of one body act as their union: (cells (k, 4), exposed): the
  volume cells of ``overlap_cells``, rescaled and shifted to the excess volume and centroid that
  ``covered_surface`` integrates over the covered surface, and per geom each triangle's exposed area
  fraction (the rest lies inside another geom of the body)."""
  # Aligned geoms (boxes side by side, flush faces) share planes, edges and vertices, where "inside" and
  # "crosses" are undecidable. Moved apart by ~1e-6 of the body's size along an irrational direction, each
  # geom by its own amount, they are in general position: of two coincident faces facing the same way one
  # then lies just inside the other geom (covered) and one just outside (kept), so the union keeps one.
  bounds = [_bounds(g.triangles) for g in geoms]
  lo, hi = np.min([b[0] for b in bounds], axis=0), np.max([b[1] for b in bounds], axis=0)
  nudge = GENERIC_NUDGE * float(np.max(hi - lo)) * GENERIC_DIRECTION
  sets = [g.triangles + (k + 1) * nudge for k, g in enumerate(geoms)]
  geoms = [dataclasses.replace(g, triangles=t) for g, t in zip(geoms, sets)]
  solids = [Solid(t) for t in sets]
  cells = overlap_cells(geoms, rng, solids=solids)
  origin = cells[:, :3].mean(axis=0) if len(cells) else np.mean([t.mean(axis=(0, 1)) for t in sets], axis=0)
  finest = UNION_RESOLUTION * float(np.max(hi - lo))
  exposed, excess, moment = [], 0.0, np.zeros(3)
  for i, tris in enumerate(sets):
    covered_area, vol, mom = covered_surface(tris, [sd for j, sd in enumerate(solids) if j != i], origin, finest)
    area = 0.5 * np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]), axis=1)
    exposed.append(np.clip(1.0 - covered_area / area, 0.0, 1.0))
    excess += vol
    moment += mom
  if excess <= SHARED_VOLUME_FLOOR * sum(g.volume for g in geoms):  # none, or geoms that only touch
    return np.zeros((0, 4)), exposed
  centre = origin + moment / excess
  if not len(cells):  # smaller than the grid: one cell at its centroid
    return np.array([[*centre, excess]]), exposed
  weight = cells[:, 3] / cells[:, 3].sum()
  cells[:, :3] += centre - weight @ cells[:, :3]
  cells[:, 3] = weight * excess
  return cells, exposed
