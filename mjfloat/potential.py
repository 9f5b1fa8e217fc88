"""Added mass at load: the potential flow of unbounded, still, ideal fluid around each floating body.

A body moving with velocities U (three translations, m/s, and three rotations, rad/s, about a reference point)
sets up a flow of kinetic energy ½·Uᵀ·M_a·U; M_a (6×6) is its added mass (Newman 1977, *Marine
Hydrodynamics*, §4.13–4.15). Each column comes from one boundary-value problem per rigid mode k: a potential
φ_k, harmonic outside the body and decaying at infinity, with ∂φ_k/∂n = n_k on the surface (n_k = n for a
translation, r × n for a rotation, n the outward normal), and then M_a,jk = −ρ∮ φ_k·n_j dS.

The problems are solved by the source panel method of Hess & Smith (1964, *Calculation of non-lifting
potential flow about arbitrary three-dimensional bodies*, Douglas Report E.S. 40622): φ is the potential of a
source sheet, φ(x) = ∮ σ(y)·G(x, y) dS_y with G = 1/(4π|x − y|), whose density σ is constant over each panel.
Its normal derivative on the fluid side is −σ/2 plus the principal value of ∮ σ·∂G/∂n_x dS, so the boundary
condition, averaged over each panel's test points, is one row of a dense linear system. A panel's influence
on a nearby point is integrated exactly over its flat triangles (``triangle_integrals``), on a distant one as
that of a point source. This holds for any closed surface, so flat plates, cubes, rings and catamarans get their
own added mass, their parts interacting (the ellipsoid of equal volume covariance, used before, was exact
for ellipsoids only: a disc +38%, a square plate +56%, a cube −16%).
"""

from __future__ import annotations

import contextlib
import hashlib
import math
import os
import tempfile
import warnings

import numpy as np
import warp as wp

from mjfloat import surface

PANEL_TARGET = 1200
"""Panels per body, about (``added_mass_matrix``, ``_coarse_panels``): far fewer triangles are bisected to
this many, far more grouped into panels of neighbouring, like-facing ones. A body then takes 0.1–0.4 s here,
once: solutions are kept on disk (``cache_dir``)."""

NEAR_FIELD = 4.0
"""Distance from a panel's centroid, in its radii, within which its influence is integrated exactly over its
triangles; beyond, a point source of its area stands for it (relative error about (radius/distance)²/10)."""

ELLIPSOID_EXCESS = 1e-3
"""A body whose equivalent ellipsoid (same volume covariance) is within this share of its volume is taken
for that ellipsoid, whose added mass Lamb gives exactly: a sphere or ellipsoid geom of 320 triangles is
within 1e-4 of it; a capsule whose cylinder is as long as its radius, 0.8%, had taken Lamb's at 1% with a
rotational added inertia 24% over its panels'; a box is 13% over, a cylinder 8%."""

GROUP_FLATNESS = 0.95
"""Least |Σ a·n|/Σ a of the triangles grouped into one panel (two alike triangles 36° apart): a panel takes
one normal and one source density, which a bent group would bias."""

PANEL_LIMIT = 2.0
"""Most panels per ``PANEL_TARGET`` (the dense solve's memory and time grow as its square and cube): a
rough surface (a scan, its vertices jittered by a quarter of an edge) whose flat groups would be more is
grouped regardless of flatness; it had made 105 000 panels of 200 000 triangles, 178 GB."""

BISECTION_SLACK = 1.3
"""Panels of a body may miss their target by this factor before the panel area is set again."""

BISECTION_TRIES = 12

SOLVED_CACHE = 64
"""Solutions kept in this process, by their triangles, weights and density: a model loaded again, or many
bodies of one hull, solve once; and on disk, in ``cache_dir()``, for the next process."""

SOLVER_VERSION = "panels-2"
"""Part of each solution's key, with the settings above: change it with the solver's code, so that solutions
kept on disk are solved again."""

_SOLVED: dict[bytes, tuple[np.ndarray, int]] = {}


def cache_dir() -> str:
  """Where solved added masses are kept across processes: ``$MJFLOAT_CACHE_DIR``, else
  ``~/.cache/mjfloat/added_mass`` (``$XDG_CACHE_HOME`` if set). Removing it costs only time."""
  if os.environ.get("MJFLOAT_CACHE_DIR"):
    return os.environ["MJFLOAT_CACHE_DIR"]
  base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
  return os.path.join(base, "mjfloat", "added_mass")


def _load_solved(key: bytes):
  """A solution kept on disk, or None: none yet, or one unreadable or not a 6×6 finite symmetric matrix
  (a file cut short, or written by another version), which is removed and solved again."""
  path = os.path.join(cache_dir(), key.hex() + ".npz")
  try:
    with np.load(path) as stored:
      matrix, panels = np.array(stored["matrix"], np.float64), int(stored["panels"])
  except FileNotFoundError:
    return None
  except Exception:  # noqa: BLE001 -- zipfile.BadZipFile, EOFError, a pickle refused, ...: solve again
    matrix, panels = None, 0
  if matrix is not None and matrix.shape == (6, 6) and np.isfinite(matrix).all() and np.allclose(matrix, matrix.T):
    return matrix, panels
  with contextlib.suppress(OSError):
    os.remove(path)
  return None


def _store_solved(key: bytes, result: tuple[np.ndarray, int]):
  path = None
  try:
    os.makedirs(cache_dir(), exist_ok=True)
    handle, path = tempfile.mkstemp(dir=cache_dir(), suffix=".npz")
    with os.fdopen(handle, "wb") as f:
      np.savez(f, matrix=result[0], panels=result[1])
    os.replace(path, os.path.join(cache_dir(), key.hex() + ".npz"))  # atomic: a reader never sees half a file
  except OSError:  # a read-only home: the solution stays in this process only
    if path is not None:
      with contextlib.suppress(OSError):
        os.remove(path)


IN_PLANE = 1e-9
"""Height over a triangle's plane, as a fraction of its size, below which a point counts as in that plane:
there the solid angle is taken as its principal value, zero."""


def carlson_rd(x: float, y: float, z: float) -> float:
  """Carlson's symmetric elliptic integral R_D(x, y, z) = (3/2)∫₀^∞ dt / ((t + z)·√((t + x)(t + y)(t + z))),
  by the duplication theorem (Carlson 1995, *Numerical computation of real or complex elliptic integrals*,
  Numer. Algorithms 10, algorithm for R_D), to float64 round-off for any x, y ≥ 0 (not both zero), z > 0."""
  total, power = 0.0, 1.0
  for _ in range(200):
    sx, sy, sz = math.sqrt(x), math.sqrt(y), math.sqrt(z)
    lam = sx * sy + sx * sz + sy * sz
    total += power / (sz * (z + lam))
    power *= 0.25
    x, y, z = 0.25 * (x + lam), 0.25 * (y + lam), 0.25 * (z + lam)
    mean = 0.2 * (x + y + 3.0 * z)
    if max(abs(x - mean), abs(y - mean), abs(z - mean)) < 1e-4 * mean:
      break
  dx, dy, dz = (mean - x) / mean, (mean - y) / mean, (mean - z) / mean
  ea, eb = dx * dy, dz * dz
  ec, ed, ee = ea - eb, ea - 6.0 * eb, ea - 6.0 * eb + 2.0 * (ea - eb)
  series = (1.0 + ed * (-3.0 / 14.0 + 9.0 / 88.0 * ed - 4.5 / 26.0 * dz * ee)
            + dz * (ee / 6.0 + dz * (-9.0 / 22.0 * ec + 3.0 / 26.0 * dz * ea)))
  return 3.0 * total + power * series / (mean * math.sqrt(mean))


def lamb_integrals(axes: np.ndarray) -> np.ndarray:
  """α_i = a1·a2·a3 ∫₀^∞ dλ / ((a_i² + λ)·Δ(λ)), Δ = √Π(a_j² + λ) (Lamb 1932, §373); Σα_i = 2. As Carlson's
  α_i = (2/3)·a1·a2·a3·R_D(a_j², a_k², a_i²), exact for plates and needles too (a fixed 400-node quadrature
  had lost 77% of a 1000:1 disc's heave)."""
  a2 = np.asarray(axes, float) ** 2
  scale = a2.max()  # R_D is homogeneous of degree −3/2: work on O(1) numbers
  product = math.sqrt(float(np.prod(a2 / scale)))
  return np.array([2.0 / 3.0 * product * carlson_rd(a2[(i + 1) % 3] / scale, a2[(i + 2) % 3] / scale, a2[i] / scale)
                   for i in range(3)])


def ellipsoid_added_mass(axes: np.ndarray, density: float) -> tuple[np.ndarray, np.ndarray]:
  """Added mass (kg) along and added inertia (kg·m²) about the principal axes of a fully submerged
  ellipsoid with semi-axes ``axes`` (m): m_i = ρV·α_i/(2 − α_i) and, for rotation about axis 1,
  I_1 = ρV/5·(a2² − a3²)²·(α3 − α2) / (2(a2² − a3²) + (a2² + a3²)(α2 − α3)), cyclically (Lamb 1932, §373)."""
  axes = np.asarray(axes, float)
  volume = 4.0 / 3.0 * np.pi * np.prod(axes)
  alpha = lamb_integrals(axes)
  mass = density * volume * alpha / (2.0 - alpha)
  inertia = np.zeros(3)
  for i in range(3):
    j, k = (i + 1) % 3, (i + 2) % 3
    d2 = axes[j] ** 2 - axes[k] ** 2
    if abs(d2) < 1e-9 * axes.max() ** 2:
      continue
    denom = 2.0 * d2 + (axes[j] ** 2 + axes[k] ** 2) * (alpha[j] - alpha[k])
    inertia[i] = density * volume / 5.0 * d2**2 * (alpha[k] - alpha[j]) / denom
  return mass, inertia


@wp.func
def triangle_integrals(x: wp.vec3d, a: wp.vec3d, b: wp.vec3d, c: wp.vec3d, n_x: wp.vec3d) -> wp.vec2d:
  """(∫_T dS/|x − y|, n_x·∇_x of it) over the flat triangle T = (a, b, c) at the point x (m, float64), in
  closed form (e.g. Newman 1986, *Distributions of sources and normal dipoles over a quadrilateral panel*,
  J. Eng. Math. 20):
    ∫ dS/r = Σ_e d_e·L_e − |z|·Ω,   ∇ = −Σ_e m_e·L_e − sign(z)·Ω·ν,
  over the edges e, with ν the triangle's normal, z = (x − a)·ν, m_e an edge's outward normal in the plane,
  d_e = (v_e − x)·m_e, L_e = ln((R₁ + R₂ + l)/(R₁ + R₂ − l)) = ∫_e dl/R, and Ω the solid angle of T seen from
  x (van Oosterom & Strackee 1983). At a point in the triangle's plane Ω is its principal value, zero."""
  normal = wp.cross(b - a, c - a)
  twice_area = wp.length(normal)
  nu = normal / twice_area
  z = wp.dot(x - a, nu)
  ra = a - x
  rb = b - x
  rc = c - x
  la = wp.length(ra)
  lb = wp.length(rb)
  lc = wp.length(rc)
  value = wp.float64(0.0)
  grad = wp.vec3d()
  for k in range(3):
    v1 = a
    v2 = b
    span = la + lb
    if k == 1:
      v1 = b
      v2 = c
      span = lb + lc
    elif k == 2:
      v1 = c
      v2 = a
      span = lc + la
    edge = v2 - v1
    length = wp.length(edge)
    m = wp.cross(edge, nu) / length
    log = wp.log((span + length) / wp.max(span - length, wp.float64(1e-300)))
    value += wp.dot(v1 - x, m) * log
    grad -= m * log
  angle = wp.float64(0.0)  # −sign(z)·Ω
  if wp.abs(z) > wp.float64(IN_PLANE) * wp.sqrt(twice_area):
    numerator = wp.dot(ra, wp.cross(rb, rc))
    denominator = la * lb * lc + wp.dot(ra, rb) * lc + wp.dot(ra, rc) * lb + wp.dot(rb, rc) * la
    angle = wp.float64(2.0) * wp.atan2(numerator, denominator)
  return wp.vec2d(value + z * angle, wp.dot(n_x, grad + nu * angle))


@wp.kernel
def influence_kernel(
  # Panels:
  middle: wp.array(dtype=wp.vec3d),
  nu: wp.array(dtype=wp.vec3d),
  area: wp.array(dtype=wp.float64),
  radius: wp.array(dtype=wp.float64),
  tri_first: wp.array(dtype=int),
  test_first: wp.array(dtype=int),
  # Triangles and test points:
  tri_a: wp.array(dtype=wp.vec3d),
  tri_b: wp.array(dtype=wp.vec3d),
  tri_c: wp.array(dtype=wp.vec3d),
  tri_weight: wp.array(dtype=wp.float64),
  test_point: wp.array(dtype=wp.vec3d),
  test_normal: wp.array(dtype=wp.vec3d),
  test_share: wp.array(dtype=wp.float64),
  # Out:
  single_out: wp.array2d(dtype=wp.float64),
  flow_out: wp.array2d(dtype=wp.float64),
):
  """Panel j's potential at panel i per unit source density, S_ij (m), and its normal derivative there,
  K_ij: a point source of j's area at its centroid seen from i's beyond ``NEAR_FIELD`` radii, else exactly
  over j's triangles averaged over i's test points (``triangle_integrals``)."""
  i = wp.tid()  # a row per thread: the far field's loop over j stays in registers
  four_pi = wp.float64(4.0 * math.pi)
  for j in range(area.shape[0]):
    offset = middle[i] - middle[j]
    distance = wp.length(offset)
    if i != j and distance >= wp.float64(NEAR_FIELD) * radius[j] + radius[i]:
      single_out[i, j] = area[j] / (four_pi * distance)
      flow_out[i, j] = -area[j] * wp.dot(offset, nu[i]) / (four_pi * distance * distance * distance)
    else:
      total = wp.vec2d()
      for s in range(test_first[i], test_first[i + 1]):
        for t in range(tri_first[j], tri_first[j + 1]):
          total += triangle_integrals(test_point[s], tri_a[t], tri_b[t], tri_c[t], test_normal[s]) * (
            test_share[s] * tri_weight[t])
      single_out[i, j] = total[0] / four_pi
      flow_out[i, j] = total[1] / four_pi


def _bisected(tris: np.ndarray, piece_area: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
  """``tris`` split at the midpoint of their longest edge until no piece is larger than ``piece_area`` (m²),
  the index of the triangle each piece came from, and each piece's area (m²). Each split halves a piece's area whatever its shape,
  so a long sliver (a cylinder's or capsule's side facet) is cut along its length into pieces about as wide
  as it is: the facets around the body stay apart. Cut until no edge was longer than a square panel's, as
  before, a slender capsule's 64 side facets had made 140 000 thinner slivers, grouped into panels up to a
  45° arc wide; its sideways added mass came out 9% under strip theory at L/D = 100, 30% at 500, and took
  15–20 s (a vertex of one piece on a neighbour's edge is no matter to panels, which need only cover the
  surface)."""
  source = np.arange(len(tris))
  while True:
    area = 0.5 * np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]), axis=1)
    split = np.nonzero(area > piece_area)[0]
    if not len(split):
      return tris, source, area
    edges = np.linalg.norm(tris[split] - np.roll(tris[split], -1, axis=1), axis=2)  # edge k: vertex k to k + 1
    k = np.argmax(edges, axis=1)
    v0, v1, v2 = (tris[split, (k + i) % 3] for i in range(3))
    mid = 0.5 * (v0 + v1)
    keep = np.ones(len(tris), bool)
    keep[split] = False
    tris = np.concatenate([tris[keep], np.stack([v0, mid, v2], axis=1), np.stack([mid, v1, v2], axis=1)])
    source = np.concatenate([source[keep], source[split], source[split]])


def _flat(normal: np.ndarray) -> bool:
  return np.linalg.norm(normal.sum(axis=0)) >= GROUP_FLATNESS * np.linalg.norm(normal, axis=1).sum()


def _halves(key: np.ndarray, area: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
  """Indices of two or more triangles in two parts of about equal ``area``, cut along ``key`` (one value
  each); neither part is empty."""
  order = np.argsort(key, kind="stable")
  cut = int(np.clip(np.searchsorted(np.cumsum(area[order]), 0.5 * area.sum()), 1, len(order) - 1))
  return order[:cut], order[cut:]


def _area_halves(tris: np.ndarray, area: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
  """``_halves`` of ``tris`` cut across the widest axis of their centroids."""
  c = tris.mean(axis=1)
  return _halves(c[:, np.argmax(np.ptp(c, axis=0))], area)


def _normal_halves(normal: np.ndarray, area: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
  """``_halves`` of triangles (``normal`` along their normals) cut across the direction along which their
  unit normals spread most."""
  unit = normal / np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-300)
  mean = (unit * area[:, None]).sum(axis=0) / area.sum()
  spread = np.einsum("t,ti,tj->ij", area, unit - mean, unit - mean)
  return _halves(unit @ np.linalg.eigh(spread)[1][:, -1], area)


def _groups(tris: np.ndarray, area: np.ndarray, panel_area: float, flat_only: bool = True) -> list[np.ndarray]:
  """Indices of ``tris`` in panels of neighbouring triangles that face alike, each of at most ``panel_area``
  (m², ``area`` per triangle) or of one triangle: split first by the axis and sign of each normal's largest
  component (the two faces of a thin plate never share a panel); then, in halves of equal area, by the
  direction of their normals while a group is not flat (``GROUP_FLATNESS``, with ``flat_only``), and
  spatially while it is larger than a panel. Grouped by area, small facets (a capsule's ends) merge, while
  pieces over half a panel's area stay panels of their own. Halved spatially first, the groups of a curved
  side had been cut along it until they were short enough to be halved across it: panels a 45° arc wide."""
  normal = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
  axis = np.argmax(np.abs(normal), axis=1)
  facing = 2 * axis + (normal[np.arange(len(tris)), axis] < 0)
  large = area > 0.5 * panel_area  # a panel each: two of them would not fit in one
  groups = [g[None] for g in np.flatnonzero(large)]
  stack = [g for g in (np.flatnonzero((facing == side) & ~large) for side in range(6)) if len(g)]
  while stack:
    g = stack.pop()
    if len(g) == 1:
      groups.append(g)
    elif flat_only and not _flat(normal[g]):
      stack += [g[h] for h in _normal_halves(normal[g], area[g])]
    elif area[g].sum() > panel_area:
      stack += [g[h] for h in _area_halves(tris[g], area[g])]
    else:
      groups.append(g)
  return groups


def _coarse_panels(tris: np.ndarray, weight: np.ndarray, count: int, covered=None):
  """About ``count`` panels of the triangles: (triangles, weights, panel of each), sorted by panel.
  Triangles larger than a panel (the wetted area over ``count``) are bisected to its size (``_bisected``);
  where ``covered(centroids, source triangles)`` is given (a union of geoms), each piece takes weight 0 inside
  another geom of the body, else 1, in place of its triangle's share; smaller ones are grouped up to a
  panel's area (``_groups``), flat groups only unless that leaves more than ``PANEL_LIMIT`` panels per
  ``count``. The panel area is set again until the count is within ``BISECTION_SLACK`` of ``count``."""
  tri_area = 0.5 * np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]), axis=1)
  panel_area = (tri_area * weight).sum() / count
  smaller, larger = 0.0, math.inf  # panel areas known to give too many panels, too few
  best = None
  for _ in range(BISECTION_TRIES):
    split, source, piece_area = _bisected(tris, panel_area)
    split_weight = weight[source]
    if covered is not None:  # every piece, by where it lies: shares of whole triangles miss faces two geoms share
      split_weight = np.where(covered(split.mean(axis=1), source), 0.0, 1.0)
    keep = split_weight > 0.0
    split, split_weight = split[keep], split_weight[keep]
    wet_area = piece_area[keep] * split_weight
    groups = _groups(split, wet_area, panel_area)
    if len(groups) > PANEL_LIMIT * count:  # a rough surface: flat groups would be as many as its triangles
      groups = _groups(split, wet_area, panel_area, flat_only=False)
    miss = abs(math.log(len(groups) / count))
    if best is None or miss < best[0]:
      best = miss, split, split_weight, groups
    if miss <= math.log(BISECTION_SLACK):
      break
    if len(groups) > count:
      smaller = panel_area
    else:
      larger = panel_area
    bracketed = 0.0 < smaller and larger < math.inf
    panel_area = math.sqrt(smaller * larger) if bracketed else panel_area * len(groups) / count
  _, split, split_weight, groups = best
  order = np.concatenate(groups)
  return split[order], split_weight[order], np.repeat(np.arange(len(groups)), [len(g) for g in groups])


TEST_POINTS = np.array([[4.0, 1.0, 1.0], [1.0, 4.0, 1.0], [1.0, 1.0, 4.0]]) / 6.0
"""Barycentric points at which each triangle of a panel takes the boundary condition and the potential,
averaged over the panel by area (the three-point rule exact for quadratics, Strang & Fix 1973): inside the
triangle, so that its own part is the principal value there. Averaged so rather than taken at the
centroid, a sphere's added mass came out with half the error at every panel size."""

TEST_POINTS_MAX = 8
"""Triangles of a panel that carry its test points, at most (every k-th): the near field's work grows with
the product of two panels' test points and triangles (a 200 000-triangle torus took 235 s with all)."""

CENTROID = np.full((1, 3), 1.0 / 3.0)
"""The test point of each triangle in panels of more than two: their centroids already spread over the
panel (for pairs, the centroids left a capsule's heave added mass 6% off, the three-point rule 1%)."""


def _panel_geometry(tris: np.ndarray, weight: np.ndarray, panel_of: np.ndarray):
  """Of panels of triangles ``tris`` sorted by ``panel_of``, whose area counts with ``weight``: per panel its
  normal, mode flux F = ∫(n, r × n) dS (m², m³), area (m²), centroid (m) and radius (m); per test point
  (``TEST_POINTS``, or ``CENTROID`` in panels of more than two triangles, of up to ``TEST_POINTS_MAX`` of its
  triangles, sorted by panel) its position (m), normal and share of its panel, and each panel's first."""
  count = panel_of[-1] + 1
  normal2 = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])  # twice the area, along n
  centroid = tris.mean(axis=1)
  area_n = 0.5 * normal2 * weight[:, None]
  flux = np.zeros((count, 6))
  np.add.at(flux, panel_of, np.hstack([area_n, np.cross(centroid, area_n)]))
  tri_area = 0.5 * np.linalg.norm(normal2, axis=1) * weight
  area = np.bincount(panel_of, tri_area)
  middle = np.stack([np.bincount(panel_of, centroid[:, k] * tri_area) for k in range(3)], axis=1) / area[:, None]
  nu = flux[:, :3] / np.linalg.norm(flux[:, :3], axis=1, keepdims=True)
  radius = np.zeros(count)
  np.maximum.at(radius, panel_of, np.linalg.norm(tris - middle[panel_of][:, None], axis=2).max(axis=1))
  first = np.searchsorted(panel_of, np.arange(count + 1))
  members = np.diff(first)
  stride = np.maximum(1, np.ceil(members / TEST_POINTS_MAX).astype(int))[panel_of]
  chosen = np.flatnonzero((np.arange(len(tris)) - first[panel_of]) % stride == 0)  # every stride-th of a panel
  chosen_area = np.bincount(panel_of[chosen], tri_area[chosen], count)
  spread = members[panel_of[chosen]] > 2  # larger groups' triangles spread their centroids over the panel
  rule = np.where(spread[:, None, None], CENTROID[None].repeat(len(TEST_POINTS), 1), TEST_POINTS[None])
  points = np.where(spread, len(CENTROID), len(TEST_POINTS))
  test_point = np.einsum("tpk,tkd->tpd", rule, tris[chosen])[np.arange(len(TEST_POINTS)) < points[:, None]]
  unit = normal2[chosen] / np.linalg.norm(normal2[chosen], axis=1, keepdims=True)
  test_normal = np.repeat(unit, points, axis=0)
  test_share = np.repeat(tri_area[chosen] / chosen_area[panel_of[chosen]] / points, points)
  test_first = np.searchsorted(np.repeat(panel_of[chosen], points), np.arange(count + 1))
  return nu, flux, area, middle, radius, test_point, test_normal, test_share, test_first


def _panel_solution(tris: np.ndarray, weight: np.ndarray, panel_of: np.ndarray, density: float) -> np.ndarray:
  """The 6×6 added mass of ``added_mass_matrix`` on the panels of triangles ``tris`` sorted by ``panel_of``."""
  nu, flux, area, middle, radius, test_point, test_normal, test_share, test_first = _panel_geometry(
    tris, weight, panel_of)
  n = len(area)
  tri_first = np.searchsorted(panel_of, np.arange(n + 1)).astype(np.int32)
  device = "cpu"
  f64 = lambda a, dtype=wp.float64: wp.array(np.ascontiguousarray(a), dtype=dtype, device=device)  # noqa: E731
  single, flow = (wp.zeros((n, n), dtype=wp.float64, device=device) for _ in range(2))
  wp.launch(influence_kernel, dim=n, device=device,
            inputs=[f64(middle, wp.vec3d), f64(nu, wp.vec3d), f64(area), f64(radius),
                    wp.array(tri_first, dtype=int, device=device),
                    wp.array(test_first.astype(np.int32), dtype=int, device=device),
                    *(f64(tris[:, k], wp.vec3d) for k in range(3)), f64(weight),
                    f64(test_point, wp.vec3d), f64(test_normal, wp.vec3d), f64(test_share)],
            outputs=[single, flow])
  # −σ_i/2 + Σ_j K_ij·σ_j = F_i/A_i (the mean normal velocity of each mode over the panel); φ = S·σ.
  system = flow.numpy() - 0.5 * np.eye(n)
  sigma = np.linalg.solve(system, flux / area[:, None])
  matrix = -density * flux.T @ (single.numpy() @ sigma)
  return 0.5 * (matrix + matrix.T)


def added_mass_matrix(tris: np.ndarray, density: float, weight: np.ndarray | None = None,
                      covered=None) -> tuple[np.ndarray, int]:
  """The 6×6 added mass (kg, kg·m, kg·m²) of the closed, outward triangles ``tris`` (n, 3, 3, m) in unbounded
  fluid of ``density`` (kg/m³), for (translation, rotation) about the frame's origin, by Hess & Smith's
  panels (module docstring), and the number of panels. ``weight`` (n,) is the share of each triangle's area
  that is wetted, the part outside the body's other geoms (0 for a triangle inside one, which is dropped);
  ``covered`` tells pieces of the partly wetted ones apart (``_coarse_panels``).

  Measured at this panel count against analytic values: spheres and ellipsoids of 320 to 5120 triangles
  within 2.5% of Lamb's (translation and rotation; the error falls with the panel size, halving as it halves,
  and the body's own facets are what is solved); square and 2:1 plates of t/a = 0.01 3% under the
  zero-thickness tables, a disc of t/R = 0.02 3% under (8/3)·ρR³ (panels larger than the thickness); a
  cube at 0.644·ρa³.
  """
  tris = np.asarray(tris, float)
  weight = np.ones(len(tris)) if weight is None else np.asarray(weight, float)
  # The solution is linear in the density: solved for water of 1 kg/m³, kept under the geometry and settings.
  settings = repr((SOLVER_VERSION, wp.config.version, PANEL_TARGET, PANEL_LIMIT, NEAR_FIELD, GROUP_FLATNESS,
                   BISECTION_SLACK, BISECTION_TRIES, IN_PLANE, TEST_POINTS.tolist(), TEST_POINTS_MAX,
                   covered is not None))
  key = hashlib.sha1(settings.encode() + tris.tobytes() + weight.tobytes()).digest()
  if key not in _SOLVED:
    stored = _load_solved(key)
    if stored is None:
      level = _coarse_panels(tris, weight, PANEL_TARGET, covered)
      stored = _panel_solution(*level, 1.0), int(level[2][-1]) + 1
      _store_solved(key, stored)
    if len(_SOLVED) >= SOLVED_CACHE:
      _SOLVED.pop(next(iter(_SOLVED)))
    _SOLVED[key] = stored
  matrix, panels = _SOLVED[key]
  return matrix * density, panels


def _cross_matrix(v: np.ndarray) -> np.ndarray:
  return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def carried_added_mass(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
  """(centre m, M_t kg, M_r kg·m²) of a 6×6 added mass about the origin: the point about which the coupling
  between translation and rotation is least (least squares; zero for a body with two planes of symmetry) and
  the translational and rotational blocks about it, the coupling left there dropped. About a point d from
  the origin, velocities (v_d, ω) give the origin's v = v_d + d × ω, so the coupling block becomes
  B + M_t·[d]× and the rotational one C + [d]×ᵀ·B + Bᵀ·[d]× + [d]×ᵀ·M_t·[d]×."""
  trans, coupling, rot = matrix[:3, :3], matrix[:3, 3:], matrix[3:, 3:]
  basis = np.stack([(trans @ _cross_matrix(e)).ravel() for e in np.eye(3)], axis=1)
  centre = np.linalg.lstsq(basis, -coupling.ravel(), rcond=None)[0] if np.any(trans) else np.zeros(3)
  d = _cross_matrix(centre)
  rot = rot + d.T @ coupling + coupling.T @ d + d.T @ trans @ d
  return centre, 0.5 * (trans + trans.T), 0.5 * (rot + rot.T)


def added_mass(tris: np.ndarray, density: float, weight: np.ndarray | None = None, covered=None):
  """(centre m, M_t kg, M_r kg·m², panels) of the closed triangles ``tris`` (see ``added_mass_matrix``,
  ``carried_added_mass``), in their frame; solved about their area centroid, for round-off."""
  tris = np.asarray(tris, float)
  a = np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]), axis=1)
  origin = (tris.mean(axis=1) * a[:, None]).sum(axis=0) / a.sum()
  shifted = None if covered is None else (lambda points, source: covered(points + origin, source))
  matrix, panels = added_mass_matrix(tris - origin, density, weight, shifted)
  centre, trans, rot = carried_added_mass(matrix)
  return centre + origin, trans, rot, panels


def body_added_mass(tris: np.ndarray, density: float, weight: np.ndarray | None = None,
                    cells: np.ndarray | None = None, closed: bool = True, label: str = "the body",
                    covered=None):
  """(centre m, M_t kg, M_r kg·m², panels) of a body's triangles ``tris`` (body frame) in unbounded fluid of
  ``density`` (kg/m³): Lamb's, of its equivalent ellipsoid (``surface.equivalent_ellipsoid``, less the
  twice-counted ``cells`` of overlapping geoms) for a body that is one (``ELLIPSOID_EXCESS``) or whose surface
  is not closed (no inside for a panel method), with 0 panels; otherwise ``added_mass`` of the triangles
  wetted by ``weight`` (and ``covered``, ``_coarse_panels``), and its number of panels. A panel system that cannot be solved (a surface whose
  panels cancel) falls back to the ellipsoid, with a warning naming ``label``."""
  if closed and surface.ellipsoid_excess(tris, cells)[1] >= ELLIPSOID_EXCESS:
    try:
      with np.errstate(all="ignore"):
        result = added_mass(tris, density, weight, covered)
      if all(np.all(np.isfinite(part)) for part in result[:3]):
        return result
    except np.linalg.LinAlgError:
      pass
    warnings.warn(f"mjfloat: the panel method found no added mass for {label} (its surface's panels cancel or "
                  "the system is singular); it takes that of its equivalent ellipsoid", RuntimeWarning,
                  stacklevel=3)
  centre, semi, axes = surface.equivalent_ellipsoid(tris, cells)
  trans, rot = ellipsoid_added_mass(semi, density)
  return centre, axes @ np.diag(trans) @ axes.T, axes @ np.diag(rot) @ axes.T, 0
