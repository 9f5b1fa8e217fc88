#!/usr/bin/env python3
"""Write the closed, manifold, outward-oriented triangle meshes of the mjfloat models (numpy only).

    python models/generate/make_meshes.py          # writes models/meshes/*.obj

Meshes (units m, frame = the geom frame the models use):
  boat.obj            Wigley hull, L = 6, B = 1.2, T = 0.35 (design waterline at z = 0, keel at z = -T),
                      vertical sides above the waterline up to a freeboard of 0.5 m, flat deck at z = +0.5.
  lifebuoy.obj        torus, major radius R = 0.35, tube radius r = 0.07, axis z.
  submarine_hull.obj  body of revolution about x, L = 8, D = 1: ellipsoidal nose (x in [2.8, 4]),
                      cylinder (x in [-2, 2.8]), conical tail to a point (x in [-4, -2]).
"""

from __future__ import annotations

import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import hydro  # noqa: E402

MESHDIR = os.path.join(os.path.dirname(HERE), "meshes")

# ----- boat (Wigley hull) -----------------------------------------------------------------------------
BOAT_L, BOAT_B, BOAT_T, BOAT_FREEBOARD = 6.0, 1.2, 0.35, 0.5


def wigley_hull(L=BOAT_L, B=BOAT_B, T=BOAT_T, freeboard=BOAT_FREEBOARD, nx=36, nz_below=12, nz_above=2):
  """y = ±(B/2)(1-(2x/L)^2)(1-(z/T)^2) for -T <= z <= 0, vertical sides to z = freeboard, flat deck.

  Port (y > 0) and starboard sheets share the vertices where the half-breadth is zero: the stem and
  stern lines (x = ±L/2) and the keel line (z = -T). Deck strips join the two top rows.
  """
  # cosine spacing along x (finer at the ends) and z (finer near the keel and the waterline)
  x = -L / 2 * np.cos(np.linspace(0, np.pi, nx + 1))
  zb = -T * np.cos(np.linspace(0, np.pi / 2, nz_below + 1))  # -T .. 0
  za = np.linspace(0, freeboard, nz_above + 1)[1:]
  z = np.concatenate([zb, za])
  nz = len(z) - 1

  def half_breadth(xx, zz):
    zc = np.minimum(zz, 0.0)
    return B / 2 * (1 - (2 * xx / L) ** 2) * (1 - (zc / T) ** 2)

  verts = []
  index = {}

  def vid(side, i, j):
    shared = i == 0 or i == nx or j == 0
    key = ("s", i, j) if shared else (side, i, j)
    if key not in index:
      y = 0.0 if shared else side * half_breadth(x[i], z[j])
      index[key] = len(verts)
      verts.append([x[i], y, z[j]])
    return index[key]

  F = []
  for side in (+1, -1):
    for i in range(nx):
      for j in range(nz):
        a, b, c, d = vid(side, i, j), vid(side, i + 1, j), vid(side, i + 1, j + 1), vid(side, i, j + 1)
        # diagonal choice avoids a triangle with three zero-breadth vertices at the keel corners
        if i == 0 and j == 0:
          tris = [(a, b, c), (a, c, d)]
        elif i == nx - 1 and j == 0:
          tris = [(a, b, d), (b, c, d)]
        else:
          tris = [(a, b, c), (a, c, d)]
        for t in tris:
          # port sheet: (x, z) quad seen from +y is clockwise -> reverse; starboard keeps it
          F.append(t[::-1] if side > 0 else t)
  # deck: strips between port and starboard top rows
  j = nz
  for i in range(nx):
    p0, p1 = vid(+1, i, j), vid(+1, i + 1, j)
    s0, s1 = vid(-1, i, j), vid(-1, i + 1, j)
    tri = []
    if p0 == s0:
      tri.append((s0, s1, p1))
    elif p1 == s1:
      tri.append((s0, s1, p0))
    else:
      tri += [(s0, s1, p1), (s0, p1, p0)]
    F += tri
  V = np.array(verts, float)
  F = np.array(F, int)
  if hydro.signed_volume(V, F) < 0:
    F = F[:, ::-1]
  return V, F


# ----- lifebuoy (torus) ---------------------------------------------------------------------------------
RING_R, RING_r = 0.35, 0.07


def torus(R=RING_R, r=RING_r, n_major=48, n_minor=16):
  u = 2 * np.pi * np.arange(n_major) / n_major
  v = 2 * np.pi * np.arange(n_minor) / n_minor
  U, W = np.meshgrid(u, v, indexing="ij")
  # radius of the tube polygon chosen so the polygonal cross-section has the area pi r^2
  rr = r * np.sqrt(np.pi / (n_minor / 2 * np.sin(2 * np.pi / n_minor)))
  V = np.stack([(R + rr * np.cos(W)) * np.cos(U), (R + rr * np.cos(W)) * np.sin(U), rr * np.sin(W)], -1).reshape(-1, 3)
  idx = np.arange(n_major * n_minor).reshape(n_major, n_minor)
  a = idx
  b = np.roll(idx, -1, 0)
  c = np.roll(np.roll(idx, -1, 0), -1, 1)
  d = np.roll(idx, -1, 1)
  F = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
  if hydro.signed_volume(V, F) < 0:
    F = F[:, ::-1]
  return V, F


# ----- submarine hull ---------------------------------------------------------------------------------
SUB_L, SUB_D = 8.0, 1.0
SUB_NOSE, SUB_TAIL = 1.2, 2.0  # lengths of the ellipsoidal nose and of the conical tail


def submarine_profile(L=SUB_L, D=SUB_D, nose=SUB_NOSE, tail=SUB_TAIL, n_nose=12, n_tail=8, n_mid=4):
  R = D / 2
  x_tail0, x_nose0 = -L / 2 + tail, L / 2 - nose
  xt = np.linspace(-L / 2, x_tail0, n_tail + 1)
  rt = R * (xt + L / 2) / tail
  xm = np.linspace(x_tail0, x_nose0, n_mid + 1)[1:-1]
  rm = np.full_like(xm, R)
  ang = np.linspace(0, np.pi / 2, n_nose + 1)
  xn = x_nose0 + nose * np.sin(ang)
  rn = R * np.cos(ang)
  x = np.concatenate([xt, xm, xn])
  r = np.concatenate([rt, rm, rn])
  r[0] = r[-1] = 0.0
  return x, r


def submarine_hull(n_theta=32):
  x, r = submarine_profile()
  V, F = hydro.revolution(x, r, n_theta)  # axis along z
  V = V[:, [2, 0, 1]]  # cyclic permutation (proper rotation): revolution axis -> x
  if hydro.signed_volume(V, F) < 0:
    F = F[:, ::-1]
  return V, F


MESHES = {
    "boat.obj": (wigley_hull, "Wigley hull L=6 B=1.2 T=0.35, freeboard 0.5, design waterline z=0"),
    "lifebuoy.obj": (torus, "lifebuoy torus R=0.35 r=0.07, axis z"),
    "submarine_hull.obj": (submarine_hull, "submarine hull of revolution about x, L=8 D=1"),
}


def main():
  os.makedirs(MESHDIR, exist_ok=True)
  for name, (fn, desc) in MESHES.items():
    V, F = fn()
    chk = hydro.check_mesh(V, F)
    if not chk["ok"]:
      raise SystemExit(f"{name}: mesh check failed: {chk}")
    hydro.write_obj(os.path.join(MESHDIR, name), V, F, f"{desc}\nwritten by models/generate/make_meshes.py")
    print(f"{name:20s} {chk['triangles']:5d} tris  volume {chk['volume']:.5f} m^3  min area {chk['min_area']:.2e}")


if __name__ == "__main__":
  main()
