"""Triangle tables of the floating surfaces: mesh geoms from MuJoCo's own mesh data, primitives tessellated.

Every floating geom becomes a closed, outward-oriented triangle set in its body's frame. At load each set
is checked: manifold edges (each edge shared by exactly two triangles, with opposite orientation) and a
positive signed volume. Degenerate triangles are dropped and counted. The per-body tables then give the
geometric properties the force model needs: area, volume, centroid, and the equivalent ellipsoid.
"""

from __future__ import annotations

import dataclasses
import math
import warnings

import mujoco
import numpy as np

SPHERE_SUBDIVISIONS = 2
"""Icosphere subdivisions for spheres, ellipsoids and capsule ends (320 triangles for a sphere)."""

CIRCLE_SEGMENTS = 32
"""Segments around a cylinder or capsule."""

DEGENERATE_AREA = 1e-12
"""A triangle whose area is below this fraction of its geom's squared size is dropped as degenerate."""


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
  """

  geom_id: int
  name: str
  body_id: int
  triangles: np.ndarray
  area: float
  volume: float
  dropped: int


def geom_label(model: mujoco.MjModel, geom_id: int) -> str:
  name = model.geom(geom_id).name
  return f"'{name}'" if name else f"#{geom_id}"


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


def _mesh_volume(verts: np.ndarray, faces: np.ndarray) -> float:
  a, b, c = verts[faces[:, 0]], verts[faces[:, 1]], verts[faces[:, 2]]
  return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def _scaled_to_volume(verts: np.ndarray, faces: np.ndarray, volume: float) -> np.ndarray:
  """Scales a tessellation about the origin so that it encloses exactly ``volume``: the polyhedron then
  displaces what the primitive does, which keeps Archimedes' draft of spheres and capsules exact."""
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


def _capsule(radius: float, half: float, segments: int) -> tuple[np.ndarray, np.ndarray]:
  lat = np.linspace(0.0, np.pi / 2, segments // 8 + 1)
  bottom = [(radius * np.sin(a), -half - radius * np.cos(a)) for a in lat]
  top = [(radius * np.sin(a), half + radius * np.cos(a)) for a in lat[::-1]]
  v, f = _lathe(np.array(bottom + top), segments)
  return _radially_scaled_to_volume(v, f, np.pi * radius**2 * (2 * half + 4.0 * radius / 3.0)), f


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


def check_closed(verts: np.ndarray, faces: np.ndarray, label: str) -> None:
  """Raises ValueError naming ``label`` unless every edge is shared by exactly two triangles in opposite
  directions and the signed volume is positive."""
  edges = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
  directed, counts = np.unique(edges, axis=0, return_counts=True)
  if np.any(counts > 1):
    raise ValueError(
      f"geom {label}: {int(np.sum(counts > 1))} edges are used twice in the same direction, so the mesh is "
      "non-manifold or its faces are inconsistently wound; fix the winding (all faces counter-clockwise seen "
      "from outside)"
    )
  undirected = np.sort(edges, axis=1)
  _, ucounts = np.unique(undirected, axis=0, return_counts=True)
  open_edges = int(np.sum(ucounts == 1))
  if open_edges:
    raise ValueError(
      f"geom {label}: the mesh is open ({open_edges} boundary edges); hydrostatic pressure needs a closed "
      "surface: close the mesh (e.g. add a deck or caps), or pass allow_open=True to accept wrong buoyancy"
    )
  if np.any(ucounts > 2):
    raise ValueError(f"geom {label}: {int(np.sum(ucounts > 2))} edges are shared by more than two triangles "
                     "(non-manifold mesh); split it into closed parts")
  volume = _mesh_volume(verts, faces)
  if volume <= 0.0:
    raise ValueError(
      f"geom {label}: the mesh is inside-out (signed volume {volume:.4g} m³ <= 0); reverse the winding of "
      "its faces so normals point outward"
    )


def geom_surface(model: mujoco.MjModel, geom_id: int, allow_open: bool = False) -> GeomSurface:
  """The closed triangle set of one geom, in its body's frame, checked."""
  label = geom_label(model, geom_id)
  gtype = int(model.geom_type[geom_id])
  size = np.array(model.geom_size[geom_id], float)
  if gtype == mujoco.mjtGeom.mjGEOM_MESH:
    mesh = int(model.geom_dataid[geom_id])
    va, vn = model.mesh_vertadr[mesh], model.mesh_vertnum[mesh]
    fa, fn = model.mesh_faceadr[mesh], model.mesh_facenum[mesh]
    verts = np.array(model.mesh_vert[va:va + vn], float)
    faces = np.array(model.mesh_face[fa:fa + fn], int)
    if fn == 0:
      raise ValueError(f"geom {label}: mesh has no faces")
  elif gtype in (mujoco.mjtGeom.mjGEOM_PLANE, mujoco.mjtGeom.mjGEOM_HFIELD, mujoco.mjtGeom.mjGEOM_SDF):
    raise ValueError(
      f"geom {label}: a {mujoco.mjtGeom(gtype).name[7:].lower()} has no closed surface and cannot float; "
      "leave it out of mjfloat/geoms"
    )
  else:
    verts, faces = primitive_mesh(gtype, size)
  scale = float(np.ptp(verts, axis=0).max()) or 1.0
  verts, faces = weld_vertices(verts, faces, 1e-9 * scale)
  tri = verts[faces]
  area2 = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
  keep = area2 > 2.0 * DEGENERATE_AREA * scale**2
  dropped = int(np.sum(~keep))
  if dropped and dropped == len(faces):
    raise ValueError(f"geom {label}: every triangle has zero area")
  if not allow_open:
    # Zero-area slivers still carry edges of the closed surface: check closure on all faces first.
    nondegen = faces[np.array([len(set(f)) == 3 for f in faces])]
    check_closed(verts, nondegen, label)
  faces = faces[keep]
  if dropped:
    warnings.warn(f"geom {label}: dropped {dropped} degenerate (zero-area) triangles", stacklevel=3)
  rot = _quat_to_mat(model.geom_quat[geom_id])
  body_verts = verts @ rot.T + model.geom_pos[geom_id]
  tris = body_verts[faces]
  area = float(0.5 * np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]), axis=1).sum())
  volume = float(np.einsum("ij,ij->i", tris[:, 0], np.cross(tris[:, 1], tris[:, 2])).sum() / 6.0)
  name = model.geom(geom_id).name or f"geom {geom_id}"
  return GeomSurface(geom_id, name, int(model.geom_bodyid[geom_id]), tris, area, volume, dropped)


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


def equivalent_ellipsoid(tris: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
  """Centre (m), semi-axes (m) and axes (columns, body frame) of the uniform ellipsoid with the same
  volume covariance: a solid ellipsoid has covariance diag(a², b², c²)/5."""
  _, centroid, cov = solid_moments(tris)
  eigval, eigvec = np.linalg.eigh(cov)
  return centroid, np.sqrt(5.0 * np.maximum(eigval, 1e-12)), eigvec
