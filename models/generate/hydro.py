"""Numpy helpers for the mjfloat model generators and checker.

Triangle meshes are (V, F): V float (n, 3) vertices, F int (m, 3) faces, counter-clockwise seen from
outside (outward normals, positive signed volume).

Hydrostatic convention: the buoyant volume of a body is the volume of the UNION of its floating geoms,
mjfloat's default (`mjfloat/overlap` = union). `overlap_solid` gives the volume that overlapping geoms
share, by a regular grid, independently of mjfloat's own estimate. The swimmers keep the sum convention
(each geom displaces its own volume) because MuJoCo computes their segment masses from geom densities,
summed over overlapping geoms in the same way; their MJCF says so with `mjfloat/overlap` = sum.
"""

from __future__ import annotations

import math

import numpy as np

RHO_WATER = 1025.0
G = 9.81

# ---------------------------------------------------------------------------------------------------
# mesh I/O


def write_obj(path, V, F, comment=""):
  V = np.asarray(V, float)
  F = np.asarray(F, int)
  with open(path, "w") as f:
    for line in comment.splitlines():
      f.write(f"# {line}\n")
    f.write(f"# {len(V)} vertices, {len(F)} triangles\n")
    for v in V:
      f.write(f"v {v[0]:.6f} {v[1]:.6f} {v[2]:.6f}\n")
    for t in F + 1:
      f.write(f"f {t[0]} {t[1]} {t[2]}\n")


def read_obj(path):
  V, F = [], []
  with open(path) as f:
    for line in f:
      p = line.split()
      if not p:
        continue
      if p[0] == "v":
        V.append([float(x) for x in p[1:4]])
      elif p[0] == "f":
        idx = [int(x.split("/")[0]) for x in p[1:]]
        idx = [i - 1 if i > 0 else len(V) + i for i in idx]
        for k in range(1, len(idx) - 1):  # fan-triangulate polygons
          F.append([idx[0], idx[k], idx[k + 1]])
  return np.array(V, float), np.array(F, int)


def read_stl(path):
  with open(path, "rb") as f:
    data = f.read()
  if data[:5] == b"solid" and b"facet" in data[:400]:
    pts = [list(map(float, l.split()[1:4])) for l in data.decode().splitlines() if l.strip().startswith("vertex")]
    P = np.array(pts, float)
  else:
    n = int(np.frombuffer(data[80:84], np.uint32)[0])
    rec = np.frombuffer(data[84:84 + 50 * n], dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
    P = rec["v"].reshape(-1, 3).astype(float)
  # STL stores triangle soups: weld identical vertices
  V, inv = np.unique(np.round(P, 7), axis=0, return_inverse=True)
  return V, inv.reshape(-1, 3)


def read_mesh(path):
  return read_stl(path) if str(path).lower().endswith(".stl") else read_obj(path)


# ---------------------------------------------------------------------------------------------------
# mesh checks and integrals


def triangle_areas(V, F):
  a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
  return 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)


def signed_volume(V, F):
  a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
  return float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)


def check_mesh(V, F, area_tol=1e-10):
  """Closed / manifold / consistently and outward oriented / no degenerate triangles."""
  F = np.asarray(F)
  out = {"triangles": len(F), "vertices": len(V)}
  directed = np.concatenate([F[:, [0, 1]], F[:, [1, 2]], F[:, [2, 0]]])
  und = np.sort(directed, axis=1)
  _, counts = np.unique(und, axis=0, return_counts=True)
  out["closed_manifold"] = bool(np.all(counts == 2))
  _, dcounts = np.unique(directed, axis=0, return_counts=True)
  # every directed edge once, and its reverse present: consistent orientation
  dset = set(map(tuple, directed))
  out["consistent"] = bool(np.all(dcounts == 1) and all((b, a) in dset for a, b in dset))
  areas = triangle_areas(V, F)
  out["min_area"] = float(areas.min())
  out["no_degenerate"] = bool(areas.min() > area_tol)
  out["used_all_vertices"] = bool(len(np.unique(F)) == len(V))
  out["volume"] = signed_volume(V, F)
  out["outward"] = out["volume"] > 0
  # also no duplicated vertex positions (these would hide non-manifold seams)
  out["unique_vertices"] = bool(len(np.unique(np.round(V, 9), axis=0)) == len(V))
  out["ok"] = all(out[k] for k in ("closed_manifold", "consistent", "no_degenerate", "outward", "unique_vertices"))
  return out


def mass_properties(V, F, density=1.0):
  """Volume, centroid and inertia tensor about the centroid of a closed solid of uniform density."""
  a, b, c = V[F[:, 0]], V[F[:, 1]], V[F[:, 2]]
  vol6 = np.einsum("ij,ij->i", a, np.cross(b, c))
  vol = vol6.sum() / 6.0
  cen = (vol6[:, None] * (a + b + c)).sum(0) / (24.0 * vol)
  # second moments  ∫ x_i x_j dV of tetrahedra (0, a, b, c)
  S = np.zeros((3, 3))
  for i in range(3):
    for j in range(3):
      s = (2 * (a[:, i] * a[:, j] + b[:, i] * b[:, j] + c[:, i] * c[:, j])
           + a[:, i] * b[:, j] + a[:, j] * b[:, i] + a[:, i] * c[:, j] + a[:, j] * c[:, i]
           + b[:, i] * c[:, j] + b[:, j] * c[:, i])
      S[i, j] = (vol6 * s).sum() / 120.0
  S = S - vol * np.outer(cen, cen)
  I = np.trace(S) * np.eye(3) - S
  return float(vol), cen, I * density


# ---------------------------------------------------------------------------------------------------
# clipping at a horizontal plane


def submerged(V, F, level=0.0):
  """Volume and centroid of the part of closed mesh (V, F) below the plane z = level.

  Tetrahedra are taken from a reference point on the plane, so the (unbuilt) cap lying in the plane
  contributes nothing and only the clipped triangles are needed.
  """
  V = np.asarray(V, float)
  p = np.array([V[:, 0].mean(), V[:, 1].mean(), level])
  T = V[F] - p  # (m, 3, 3)
  d = T[:, :, 2]
  below = d < 0.0
  nb = below.sum(1)
  tris = [T[nb == 3]]
  for case in (1, 2):
    sel = T[nb == case]
    if len(sel) == 0:
      continue
    bsel = below[nb == case]
    odd = bsel if case == 1 else ~bsel  # the single vertex on its own side
    k = np.argmax(odd, axis=1)
    idx = (k[:, None] + np.arange(3)[None, :]) % 3  # cyclic rotation keeps orientation
    R = np.take_along_axis(sel, idx[:, :, None], axis=1)
    A, B, C = R[:, 0], R[:, 1], R[:, 2]

    def cut(P, Q):
      t = P[:, 2] / (P[:, 2] - Q[:, 2])
      X = P + t[:, None] * (Q - P)
      X[:, 2] = 0.0
      return X

    AB, AC = cut(A, B), cut(A, C)
    if case == 1:  # A below
      tris.append(np.stack([A, AB, AC], 1))
    else:  # A above, B and C below: quad AB, B, C, AC
      tris.append(np.stack([AB, B, C], 1))
      tris.append(np.stack([AB, C, AC], 1))
  T = np.concatenate(tris) if tris else np.zeros((0, 3, 3))
  if len(T) == 0:
    return 0.0, np.array([p[0], p[1], level])
  a, b, c = T[:, 0], T[:, 1], T[:, 2]
  v6 = np.einsum("ij,ij->i", a, np.cross(b, c))
  vol = v6.sum() / 6.0
  if vol <= 1e-15:
    return 0.0, np.array([p[0], p[1], level])
  cen = (v6[:, None] * (a + b + c)).sum(0) / (24.0 * vol) + p
  return float(vol), cen


def submerged_many(meshes, level=0.0):
  """Sum of the submerged volumes of several closed meshes (list of (V, F)) and their joint centroid."""
  vt, m = 0.0, np.zeros(3)
  for V, F in meshes:
    v, c = submerged(V, F, level)
    vt += v
    m += v * c
  return vt, (m / vt if vt > 0 else m)


def inside_mesh(points, V, F):
  """Whether each point lies inside the closed mesh: parity of crossings of the ray towards +z."""
  P = np.asarray(points, float)
  T = np.asarray(V, float)[np.asarray(F, int)]
  lo, hi = P[:, :2].min(0), P[:, :2].max(0)
  T = T[np.all((T[:, :, :2].max(1) >= lo) & (T[:, :, :2].min(1) <= hi), axis=1)]
  a, b, c = T[:, 0], T[:, 1], T[:, 2]
  det = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (b[:, 1] - a[:, 1])
  ok = np.abs(det) > 1e-18
  a, b, c, det = a[ok], b[ok], c[ok], det[ok]
  out = np.zeros(len(P), bool)
  step = max(1, 1_000_000 // max(len(a), 1))
  for s in range(0, len(P), step):
    q = P[s:s + step, None]
    u = ((q[..., 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (c[:, 0] - a[:, 0]) * (q[..., 1] - a[:, 1])) / det
    v = ((b[:, 0] - a[:, 0]) * (q[..., 1] - a[:, 1]) - (q[..., 0] - a[:, 0]) * (b[:, 1] - a[:, 1])) / det
    hit = (u >= 0) & (v >= 0) & (u + v <= 1) & (a[:, 2] + u * (b[:, 2] - a[:, 2]) + v * (c[:, 2] - a[:, 2]) > q[..., 2])
    out[s:s + step] = hit.sum(1) % 2 == 1
  return out


def overlap_solid(meshes, spacing):
  """The volume shared by closed meshes (sum of their volumes minus the union's) as grid cells: returns
  (points (k, 3), volumes (k,)), cell centres of a regular grid of `spacing` over each pair's common box
  that lie inside both, each weighted 2/m for a point inside m of the meshes (drawn by m(m-1)/2 pairs,
  counted m - 1 times too many)."""
  boxes = [(np.asarray(V).min(0), np.asarray(V).max(0)) for V, _ in meshes]
  pts, vols = [], []
  for i in range(len(meshes)):
    for j in range(i + 1, len(meshes)):
      lo, hi = np.maximum(boxes[i][0], boxes[j][0]), np.minimum(boxes[i][1], boxes[j][1])
      if np.any(hi <= lo):
        continue
      axes = [np.arange(l + spacing / 2, h, spacing) for l, h in zip(lo, hi)]
      P = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
      P = P[inside_mesh(P, *meshes[i])]
      P = P[inside_mesh(P, *meshes[j])]
      m = 2 + sum(inside_mesh(P, *meshes[k]).astype(int) for k in range(len(meshes)) if k not in (i, j))
      pts.append(P)
      vols.append(spacing ** 3 * 2.0 / m)
  if not pts:
    return np.zeros((0, 3)), np.zeros(0)
  return np.concatenate(pts), np.concatenate(vols)


def equilibrium_shift(meshes, volume, lo=-50.0, hi=50.0, iters=80):
  """dz such that the meshes moved up by dz have `volume` below z = 0 (bisection)."""
  for _ in range(iters):
    mid = 0.5 * (lo + hi)
    v, _ = submerged_many([(V + [0, 0, mid], F) for V, F in meshes])
    if v > volume:
      lo = mid
    else:
      hi = mid
  return 0.5 * (lo + hi)


# ---------------------------------------------------------------------------------------------------
# tessellation of primitives (MuJoCo conventions: cylinder / capsule along local z, size = half sizes)


def revolution(profile_z, profile_r, n=48):
  """Closed surface of revolution about z; profile from a bottom pole (r=0) to a top pole (r=0)."""
  z = np.asarray(profile_z, float)
  r = np.asarray(profile_r, float)
  assert r[0] == 0 and r[-1] == 0
  th = 2 * np.pi * np.arange(n) / n
  rings = [np.stack([r[k] * np.cos(th), r[k] * np.sin(th), np.full(n, z[k])], 1) for k in range(1, len(z) - 1)]
  V = np.concatenate([[[0, 0, z[0]]]] + rings + [[[0, 0, z[-1]]]])
  nr = len(z) - 2
  top = 1 + nr * n
  F = []
  j = np.arange(n)
  j1 = (j + 1) % n
  F.append(np.stack([np.zeros(n, int), 1 + j1, 1 + j], 1))
  for k in range(nr - 1):
    a, b = 1 + k * n, 1 + (k + 1) * n
    F.append(np.stack([a + j, a + j1, b + j1], 1))
    F.append(np.stack([a + j, b + j1, b + j], 1))
  a = 1 + (nr - 1) * n
  F.append(np.stack([np.full(n, top), a + j, a + j1], 1))
  return V, np.concatenate(F)


def _radial_fix(V, F, exact):
  """Scale radially (x, y) so that the polyhedron has the exact volume of the smooth solid."""
  v = signed_volume(V, F)
  V = V.copy()
  V[:, :2] *= math.sqrt(exact / v)
  return V


def sphere_mesh(r, n=48):
  m = n // 2
  phi = np.linspace(-np.pi / 2, np.pi / 2, m + 1)
  z, rr = r * np.sin(phi), r * np.cos(phi)
  rr[0] = rr[-1] = 0.0
  V, F = revolution(z, rr, n)
  return _radial_fix(V, F, 4 / 3 * np.pi * r**3), F


def ellipsoid_mesh(a, b, c, n=48):
  V, F = sphere_mesh(1.0, n)
  return V * [a, b, c], F


def capsule_mesh(r, h, n=48):
  m = n // 4
  phi = np.linspace(0, np.pi / 2, m + 1)
  zb = -h - r * np.cos(phi)
  rb = r * np.sin(phi)
  z = np.concatenate([zb, -zb[::-1]])
  rr = np.concatenate([rb, rb[::-1]])
  V, F = revolution(z, rr, n)
  return _radial_fix(V, F, np.pi * r * r * 2 * h + 4 / 3 * np.pi * r**3), F


def cylinder_mesh(r, h, n=48):
  V, F = revolution([-h, -h, h, h], [0, r, r, 0], n)
  return _radial_fix(V, F, np.pi * r * r * 2 * h), F


def box_mesh(hx, hy, hz):
  V = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], float) * [hx, hy, hz]
  # vertex index = 4*ix + 2*iy + iz
  F = np.array([
      [0, 1, 3], [0, 3, 2],  # -x
      [4, 6, 7], [4, 7, 5],  # +x
      [0, 4, 5], [0, 5, 1],  # -y
      [2, 3, 7], [2, 7, 6],  # +y
      [0, 2, 6], [0, 6, 4],  # -z
      [1, 5, 7], [1, 7, 3],  # +z
  ])
  return V, F


def primitive_volume(kind, size):
  if kind == "sphere":
    return 4 / 3 * np.pi * size[0] ** 3
  if kind == "ellipsoid":
    return 4 / 3 * np.pi * size[0] * size[1] * size[2]
  if kind == "capsule":
    return np.pi * size[0] ** 2 * 2 * size[1] + 4 / 3 * np.pi * size[0] ** 3
  if kind == "cylinder":
    return np.pi * size[0] ** 2 * 2 * size[1]
  if kind == "box":
    return 8 * size[0] * size[1] * size[2]
  raise ValueError(kind)


def primitive_mesh(kind, size, n=48):
  if kind == "sphere":
    return sphere_mesh(size[0], n)
  if kind == "ellipsoid":
    return ellipsoid_mesh(size[0], size[1], size[2], n)
  if kind == "capsule":
    return capsule_mesh(size[0], size[1], n)
  if kind == "cylinder":
    return cylinder_mesh(size[0], size[1], n)
  if kind == "box":
    return box_mesh(*size[:3])
  raise ValueError(kind)


# ---------------------------------------------------------------------------------------------------
# small rotation helpers (MuJoCo quaternion order w x y z)


def quat_to_mat(q):
  w, x, y, z = np.asarray(q, float) / np.linalg.norm(q)
  return np.array([
      [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
  ])


def quat_mul(a, b):
  w1, x1, y1, z1 = a
  w2, x2, y2, z2 = b
  return np.array([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                   w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2])


def axis_angle_quat(axis, angle):
  axis = np.asarray(axis, float) / np.linalg.norm(axis)
  return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * axis])


def zaxis_to_quat(vec):
  """Quaternion rotating +z onto vec."""
  v = np.asarray(vec, float) / np.linalg.norm(vec)
  z = np.array([0, 0, 1.0])
  c = float(np.dot(z, v))
  if c > 1 - 1e-12:
    return np.array([1.0, 0, 0, 0])
  if c < -1 + 1e-12:
    return np.array([0.0, 1, 0, 0])
  ax = np.cross(z, v)
  return axis_angle_quat(ax, math.acos(c))


def transform(V, pos=(0, 0, 0), quat=(1, 0, 0, 0)):
  return np.asarray(V) @ quat_to_mat(quat).T + np.asarray(pos, float)


def fmt(x, p=6):
  """Compact number formatting for XML attributes."""
  arr = np.atleast_1d(np.asarray(x, float))
  out = []
  for v in arr:
    s = f"{v:.{p}f}".rstrip("0").rstrip(".")
    out.append("0" if s in ("-0", "") else s)
  return " ".join(out)
