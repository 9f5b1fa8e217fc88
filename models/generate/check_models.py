#!/usr/bin/env python3
"""Check every model in models/ (numpy + mujoco only, independent of mjfloat).

    python models/generate/check_models.py

1. every mesh file in models/meshes: closed, manifold (each edge in exactly two triangles), consistently
   and outward oriented (positive signed volume), no zero-area triangles, <= 4000 triangles; the same
   checks on the mesh as MuJoCo stores it (model.mesh_vert / mesh_face) for every model using it;
2. every models/*.xml loads with mujoco.MjModel.from_xml_path; fluid model off; mjfloat/ custom keys
   known; seabed plane at z <= -30, light, cameras "overview" and "track" (trackcom);
3. Archimedes balance: for each free floating body in its initial (design) pose, density * V_submerged
   (sum over its floating geoms, meshes as MuJoCo stores them in the geom frame, primitives finely
   tessellated, clipped at z = 0) equals its subtree mass within 1 %.
Exit status 1 on any failure.
"""

from __future__ import annotations

import glob
import os
import re
import sys

import mujoco
import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import hydro  # noqa: E402

MODELS = os.path.dirname(HERE)
KNOWN_KEYS = {"geoms": "text", "points": "numeric", "density": "numeric", "ocean": "text", "wind_speed": "numeric",
              "waves": "numeric", "overlap": "text"}
OCEANS = {"calm", "fft", "gerstner"}
MAX_TRIS = 4000
OVERLAP_GRID = 0.01  # m, grid of the volume that a body's geoms share (hydro.overlap_solid)

failures = []


def fail(msg):
  failures.append(msg)
  print("  FAIL:", msg)


def custom(model):
  out = {}
  for i in range(model.ntext):
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_TEXT, i)
    a, n = model.text_adr[i], model.text_size[i]
    out[name] = ("text", bytes(model.text_data[a:a + n]).split(b"\0")[0].decode())
  for i in range(model.nnumeric):
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_NUMERIC, i)
    a, n = model.numeric_adr[i], model.numeric_size[i]
    out[name] = ("numeric", np.array(model.numeric_data[a:a + n]))
  return out


def geom_mesh_world(model, data, g):
  t = model.geom_type[g]
  if t == mujoco.mjtGeom.mjGEOM_MESH:
    mid = model.geom_dataid[g]
    va, vn = model.mesh_vertadr[mid], model.mesh_vertnum[mid]
    fa, fn = model.mesh_faceadr[mid], model.mesh_facenum[mid]
    V = np.array(model.mesh_vert[va:va + vn], float)
    F = np.array(model.mesh_face[fa:fa + fn], int)
  else:
    kind = {int(mujoco.mjtGeom.mjGEOM_SPHERE): "sphere", int(mujoco.mjtGeom.mjGEOM_CAPSULE): "capsule",
            int(mujoco.mjtGeom.mjGEOM_CYLINDER): "cylinder", int(mujoco.mjtGeom.mjGEOM_BOX): "box",
            int(mujoco.mjtGeom.mjGEOM_ELLIPSOID): "ellipsoid"}.get(int(t))
    if kind is None:
      raise ValueError(f"geom {g} of type {t} cannot float")
    V, F = hydro.primitive_mesh(kind, model.geom_size[g], n=96)
  R = data.geom_xmat[g].reshape(3, 3)
  return V @ R.T + data.geom_xpos[g], F


def check_mesh_files():
  print("== mesh files (models/meshes)")
  results = {}
  for path in sorted(glob.glob(os.path.join(MODELS, "meshes", "*"))):
    if not path.lower().endswith((".obj", ".stl")):
      continue
    V, F = hydro.read_mesh(path)
    c = hydro.check_mesh(V, F)
    ok = c["ok"] and c["triangles"] <= MAX_TRIS
    results[os.path.basename(path)] = c
    print(f"  {os.path.basename(path):22s} {c['triangles']:5d} tris {c['vertices']:5d} verts  closed/manifold={c['closed_manifold']} "
          f"oriented={c['consistent']} outward={c['outward']} min_area={c['min_area']:.2e} volume={c['volume']:.5f} m^3"
          + ("" if ok else "   <-- FAIL"))
    if not ok:
      fail(f"mesh {path}: {c}")
  return results


def xml_structure_checks(path, text, model):
  name = os.path.basename(path)
  # every body has an explicit <inertial> (the swimmer models take theirs from geom densities, by design)
  if not name.startswith("swimmer"):
    bodies = re.findall(r"<body\b", text)
    inertials = re.findall(r"<inertial\b", text)
    if len(bodies) != len(inertials):
      fail(f"{name}: {len(bodies)} bodies but {len(inertials)} <inertial> elements")
  if model.opt.density != 0 or model.opt.viscosity != 0:
    fail(f"{name}: MuJoCo fluid model not off")
  gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "seabed")
  if gid < 0 or model.geom_type[gid] != mujoco.mjtGeom.mjGEOM_PLANE or model.geom_pos[gid][2] > -30 + 1e-9:
    fail(f"{name}: no plane 'seabed' at z <= -30")
  if model.nlight < 1:
    fail(f"{name}: no light")
  if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "overview") < 0:
    fail(f"{name}: no camera 'overview'")
  tid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "track")
  if tid < 0 or model.cam_mode[tid] != mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM:
    fail(f"{name}: no trackcom camera 'track'")
  for g in range(model.ngeom):
    if model.geom_group[g] == 1 and (model.geom_contype[g] or model.geom_conaffinity[g]):
      fail(f"{name}: visual geom {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g)} collides")


def check_model(path):
  name = os.path.basename(path)
  print(f"== {name}")
  with open(path) as f:
    text = f.read()
  try:
    model = mujoco.MjModel.from_xml_path(path)
  except Exception as e:  # noqa: BLE001
    fail(f"{name}: does not load: {e}")
    return None
  data = mujoco.MjData(model)
  mujoco.mj_forward(model, data)
  xml_structure_checks(path, text, model)
  cu = custom(model)
  for key, (kind, val) in cu.items():
    short = key.split("/", 1)[1] if key.startswith("mjfloat/") else None
    if short not in KNOWN_KEYS or KNOWN_KEYS[short] != kind:
      fail(f"{name}: unknown custom key {key} ({kind})")
  if "mjfloat/ocean" in cu and cu["mjfloat/ocean"][1] not in OCEANS:
    fail(f"{name}: bad ocean {cu['mjfloat/ocean'][1]}")
  rho = float(cu["mjfloat/density"][1][0]) if "mjfloat/density" in cu else 1025.0
  if "mjfloat/geoms" in cu:
    names = cu["mjfloat/geoms"][1].split()
    floating = set()
    for n in names:
      g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n)
      if g < 0:
        fail(f"{name}: mjfloat/geoms names unknown geom {n}")
      else:
        floating.add(g)
  else:
    floating = {g for g in range(model.ngeom) if model.geom_bodyid[g] != 0}
  for g in floating:
    if model.geom_group[g] == 1:
      fail(f"{name}: visual geom {g} listed as floating")
  # meshes as MuJoCo stores them
  for mid in range(model.nmesh):
    va, vn = model.mesh_vertadr[mid], model.mesh_vertnum[mid]
    fa, fn = model.mesh_faceadr[mid], model.mesh_facenum[mid]
    c = hydro.check_mesh(np.array(model.mesh_vert[va:va + vn], float), np.array(model.mesh_face[fa:fa + fn], int))
    if not c["ok"]:
      fail(f"{name}: compiled mesh {mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_MESH, mid)} fails: {c}")
  total = mujoco.mj_getTotalmass(model)
  print(f"  loads OK: {model.nbody - 1} bodies, {model.ngeom} geoms, {model.nmesh} meshes, {model.nu} actuators, "
        f"{model.ntendon} tendons; total mass (mj_getTotalmass) {total:.3f} kg; timestep {model.opt.timestep}")
  print("  custom: " + ", ".join(f"{k}={v[1] if v[0] == 'text' else v[1].tolist()}"[:80] for k, v in cu.items()))
  rows = []
  for j in range(model.njnt):
    if model.jnt_type[j] != mujoco.mjtJoint.mjJNT_FREE:
      continue
    b = model.jnt_bodyid[j]
    sub = {k for k in range(model.nbody) if model.body_rootid[k] == model.body_rootid[b] and
           (k == b or _is_descendant(model, k, b))}
    geoms = [g for g in floating if model.geom_bodyid[g] in sub]
    meshes = [geom_mesh_world(model, data, g) for g in geoms]
    vol, cb = hydro.submerged_many(meshes)
    if len(meshes) > 1 and cu.get("mjfloat/overlap", ("text", "union"))[1] != "sum":  # the union displaces
      ov_p, ov_v = hydro.overlap_solid(meshes, OVERLAP_GRID)
      wet = ov_p[:, 2] < 0.0
      cb = (cb * vol - ov_v[wet] @ ov_p[wet]) / (vol - ov_v[wet].sum())
      vol -= ov_v[wet].sum()
    tot_vol = sum(hydro.signed_volume(V, F) for V, F in meshes)
    mass = model.body_subtreemass[b]
    err = (rho * vol - mass) / mass
    draft = -min(V[:, 2].min() for V, _ in meshes)
    com = data.subtree_com[b]
    dxy = np.hypot(*(cb[:2] - com[:2]))
    bname = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, b)
    rows.append((bname, mass, vol, tot_vol, draft, err, dxy))
    flag = "" if abs(err) <= 0.01 else "   <-- FAIL"
    print(f"  {bname:14s} mass {mass:10.3f} kg  V_sub {vol:9.5f} m^3 (total {tot_vol:9.5f})  draft {draft:6.3f} m  "
          f"rho*V_sub/m - 1 = {err * 100:+.3f}%  |CB-CG|_xy {dxy:.4f} m{flag}")
    if abs(err) > 0.01:
      fail(f"{name}: body {bname}: Archimedes mismatch {err * 100:.2f}%")
  return dict(name=name, mass=total, rows=rows, custom=cu)


def _is_descendant(model, k, b):
  while k != 0:
    if k == b:
      return True
    k = model.body_parentid[k]
  return False


def main():
  check_mesh_files()
  summary = []
  for path in sorted(glob.glob(os.path.join(MODELS, "*.xml"))):
    r = check_model(path)
    if r:
      summary.append(r)
  print("\n== summary")
  print(f"  {'model':22s} {'free bodies':>11s} {'floating mass kg':>17s} {'V_sub m^3':>10s} {'draft m':>8s} "
        f"{'mj_getTotalmass':>15s} {'max |Archimedes err|':>21s}")
  for r in summary:
    e = max((abs(x[5]) for x in r["rows"]), default=0.0)
    fm = sum(x[1] for x in r["rows"])
    fv = sum(x[2] for x in r["rows"])
    dr = max((x[4] for x in r["rows"]), default=0.0)
    print(f"  {r['name']:22s} {len(r['rows']):11d} {fm:17.3f} {fv:10.5f} {dr:8.3f} {r['mass']:15.3f} {e * 100:20.3f}%")
  print("  (mj_getTotalmass includes static mooring sinkers; draft = deepest point of the floating geoms, max over bodies)")
  if failures:
    print(f"\n{len(failures)} FAILURE(S)")
    sys.exit(1)
  print("\nall checks passed")


if __name__ == "__main__":
  main()
