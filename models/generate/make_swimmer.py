#!/usr/bin/env python3
"""Write models/swimmer.xml (human in a lifejacket) and models/swimmer_nojacket.xml.

    python models/generate/make_swimmer.py

An articulated capsule human (in the spirit of the dm_control humanoid, own dimensions): 1.75 m tall,
segment masses from geom densities (MuJoCo computes mass and inertia from density=), limited and damped
hinge joints, motors on the main joints. Geometry is written in a standing design frame (feet at z = 0,
facing +x, left = +y) and the model starts lying face-down (prone) at the surface, at the height where
buoyancy equals weight (the jacket must then turn the wearer face-up).
"""

from __future__ import annotations

import math
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import hydro  # noqa: E402
from hydro import fmt  # noqa: E402

MODELS = os.path.dirname(HERE)
RHO = hydro.RHO_WATER
FOAM = 70.0  # lifejacket foam density, kg/m^3

# segment densities, kg/m^3 (chest lighter: air in the lungs)
DENS = dict(head=1050, neck=1040, chest=950, abdomen=1000, pelvis=1000, thigh=1030, shin=1050, foot=1080,
            upper_arm=1040, forearm=1060, hand=1080)

# ---------------------------------------------------------------------------------------------------
# body tree in the standing frame: name, parent, origin, joints [(name, axis, range, gear)], geoms
# geoms: (name, type, dict(size=..., fromto=... | pos=...), density)


def sym(v, s):
  return np.array([v[0], s * v[1], v[2]])


def build(jacket=True):
  B = []  # list of dicts
  dg = math.radians

  def body(name, parent, origin, joints=(), geoms=()):
    B.append(dict(name=name, parent=parent, origin=np.asarray(origin, float), joints=list(joints), geoms=list(geoms)))

  torso_geoms = [
      ("chest_upper", "capsule", dict(size=[0.105], fromto=[0, -0.075, 1.37, 0, 0.075, 1.37]), DENS["chest"]),
      ("chest_lower", "capsule", dict(size=[0.10], fromto=[0, -0.07, 1.23, 0, 0.07, 1.23]), DENS["chest"]),
      ("neck", "capsule", dict(size=[0.05], fromto=[0, 0, 1.47, 0.005, 0, 1.54]), DENS["neck"]),
      ("head", "sphere", dict(size=[0.102], pos=[0.01, 0, 1.645]), DENS["head"]),
  ]
  if jacket:
    # Most of the foam sits well in front of the chest (the pads' inner faces 1 cm off the chest): face-down
    # it is under the chest and makes that pose strongly unstable in roll. The collar is behind the head
    # only: face-up it is under the head and holds the mouth clear; face-down it is out of the water. No
    # foam beside the neck, where it would straddle the waterline face-down and steady that pose.
    torso_geoms += [
        ("jacket_front_right", "ellipsoid", dict(size=[0.09, 0.10, 0.21], pos=[0.205, -0.09, 1.31]), FOAM),
        ("jacket_front_left", "ellipsoid", dict(size=[0.09, 0.10, 0.21], pos=[0.205, 0.09, 1.31]), FOAM),
        ("jacket_bib", "capsule", dict(size=[0.06], fromto=[0.17, -0.08, 1.50, 0.17, 0.08, 1.50]), FOAM),
        ("jacket_collar_back", "capsule", dict(size=[0.075], fromto=[-0.14, -0.12, 1.58, -0.14, 0.12, 1.58]), FOAM),
    ]
  body("torso", None, [0, 0, 1.30], geoms=torso_geoms)
  body("abdomen", "torso", [0, 0, 1.15],
       joints=[("abdomen_z", [0, 0, 1], [-0.7, 0.7], 60), ("abdomen_y", [0, 1, 0], [-1.2, 0.5], 80)],
       geoms=[("abdomen", "capsule", dict(size=[0.10], fromto=[0, -0.06, 1.09, 0, 0.06, 1.09]), DENS["abdomen"])])
  body("pelvis", "abdomen", [0, 0, 1.02],
       joints=[("abdomen_x", [1, 0, 0], [-0.5, 0.5], 60)],
       geoms=[("pelvis", "capsule", dict(size=[0.11], fromto=[0, -0.065, 0.94, 0, 0.065, 0.94]), DENS["pelvis"])])
  for side, s in (("right", -1), ("left", 1)):
    hip = sym([0, 0.09, 0.90], s)
    knee = sym([0, 0.09, 0.49], s)
    ankle = sym([0, 0.09, 0.09], s)
    body(f"thigh_{side}", "pelvis", hip,
         joints=[(f"hip_x_{side}", [1, 0, 0], sorted([s * -0.6, s * 0.3]), 100),
                 (f"hip_z_{side}", [0, 0, 1], sorted([s * -0.8, s * 0.6]), 80),
                 (f"hip_y_{side}", [0, 1, 0], [-2.0, 0.4], 100)],
         geoms=[(f"thigh_{side}", "capsule", dict(size=[0.07], fromto=[*hip, *(knee + [0, 0, 0.0])]), DENS["thigh"])])
    body(f"shin_{side}", f"thigh_{side}", knee,
         joints=[(f"knee_{side}", [0, 1, 0], [-0.05, 2.6], 80)],
         geoms=[(f"shin_{side}", "capsule", dict(size=[0.05], fromto=[*knee, *ankle]), DENS["shin"])])
    body(f"foot_{side}", f"shin_{side}", ankle,
         joints=[(f"ankle_{side}", [0, 1, 0], [-0.8, 0.6], 50)],
         geoms=[(f"foot_{side}", "capsule", dict(size=[0.04], fromto=[*(ankle + [-0.05, 0, -0.045]), *(ankle + [0.17, 0, -0.045])]),
                 DENS["foot"])])
    shoulder = sym([0, 0.205, 1.42], s)
    elbow = sym([0, 0.235, 1.135], s)
    wrist = sym([0, 0.26, 0.875], s)
    hand = wrist + (wrist - elbow) / np.linalg.norm(wrist - elbow) * 0.055
    body(f"upper_arm_{side}", "torso", shoulder,
         joints=[(f"shoulder_y_{side}", [0, 1, 0], [-3.0, 1.0], 60),
                 (f"shoulder_x_{side}", [1, 0, 0], sorted([s * 2.8, s * -0.3]), 60)],
         geoms=[(f"upper_arm_{side}", "capsule", dict(size=[0.045], fromto=[*shoulder, *elbow]), DENS["upper_arm"])])
    body(f"forearm_{side}", f"upper_arm_{side}", elbow,
         joints=[(f"elbow_{side}", [0, 1, 0], [-2.5, 0.0], 50)],
         geoms=[(f"forearm_{side}", "capsule", dict(size=[0.035], fromto=[*elbow, *wrist]), DENS["forearm"]),
                (f"hand_{side}", "sphere", dict(size=[0.045], pos=hand), DENS["hand"])])
  return B


# ---------------------------------------------------------------------------------------------------
# hydrostatics of the design (standing frame geoms -> world meshes at the start pose)

PRONE = hydro.axis_angle_quat([0, 1, 0], math.pi / 2)  # body z (head) -> world +x, body x (front) -> world -z


def geom_volume_center(g):
  _, kind, a, _ = g
  if "fromto" in a:
    p0, p1 = np.array(a["fromto"][:3]), np.array(a["fromto"][3:])
    h = np.linalg.norm(p1 - p0) / 2
    size = [a["size"][0], h]
    return size, (p0 + p1) / 2, hydro.zaxis_to_quat(p1 - p0)
  return a["size"], np.array(a["pos"], float), np.array([1.0, 0, 0, 0])


def world_meshes(B, origin_world, quat):
  R = hydro.quat_to_mat(quat)
  torso0 = B[0]["origin"]
  out = []
  for b in B:
    for g in b["geoms"]:
      size, c, q = geom_volume_center(g)
      V, F = hydro.primitive_mesh(g[1], size, n=48)
      Vs = hydro.transform(V, c - torso0, q)  # relative to the torso origin, standing frame
      out.append((Vs @ R.T + origin_world, F))
  return out


def masses(B):
  m = 0.0
  vol = 0.0
  foam = 0.0
  for b in B:
    for g in b["geoms"]:
      size, _, _ = geom_volume_center(g)
      v = hydro.primitive_volume(g[1], size)
      m += g[3] * v
      vol += v
      if g[0].startswith("jacket"):
        foam += v
  return m, vol, foam


# ---------------------------------------------------------------------------------------------------
# XML


def body_xml(B, idx, start_pos, depth):
  b = B[idx]
  ind = "    " + "  " * depth
  parent_origin = B[[x["name"] for x in B].index(b["parent"])]["origin"] if b["parent"] else None
  if parent_origin is None:
    head = f'{ind}<body name="{b["name"]}" pos="{fmt(start_pos, 4)}" quat="{fmt(PRONE, 6)}">'
  else:
    head = f'{ind}<body name="{b["name"]}" pos="{fmt(b["origin"] - parent_origin, 4)}">'
  s = [head]
  if parent_origin is None:
    s.append(f"{ind}  <freejoint/>")
    s.append(f'{ind}  <camera name="track" mode="trackcom" pos="-3 -3 2.2" xyaxes="0.7071 -0.7071 0 0.3 0.3 0.9055"/>')
  for jn, axis, rng, _ in b["joints"]:
    s.append(f'{ind}  <joint name="{jn}" axis="{fmt(axis)}" range="{fmt(rng, 4)}"/>')
  o = b["origin"]
  for gn, kind, a, dens in b["geoms"]:
    attrs = f'name="{gn}" type="{kind}" size="{fmt(a["size"], 4)}" density="{dens:g}"'
    if "fromto" in a:
      ft = np.array(a["fromto"], float) - np.concatenate([o, o])
      attrs += f' fromto="{fmt(ft, 4)}"'
    else:
      attrs += f' pos="{fmt(np.array(a["pos"]) - o, 4)}"'
    cls = ' class="foam"' if gn.startswith("jacket") else ""
    s.append(f"{ind}  <geom {attrs}{cls}/>")
  if b["name"] == "torso":
    # mouth: front of the head, 4.5 cm below its centre
    s.append(f'{ind}  <site name="mouth" pos="{fmt(np.array([0.105, 0, 1.60]) - o, 4)}" size="0.015" rgba="1 0 0 1"/>')
  for k, c in enumerate(B):
    if c["parent"] == b["name"]:
      s.append(body_xml(B, k, start_pos, depth + 1))
  s.append(f"{ind}</body>")
  return "\n".join(s)


def write(jacket):
  B = build(jacket)
  m, vol, foam = masses(B)
  ms = world_meshes(B, np.zeros(3), PRONE)
  dz = hydro.equilibrium_shift(ms, m / RHO)
  start = np.array([0.0, 0.0, dz])
  vsub, cb = hydro.submerged_many([(V + [0, 0, dz], F) for V, F in ms])
  draft = -min((V[:, 2] + dz).min() for V, _ in ms)
  jm = foam * FOAM
  name = "swimmer" if jacket else "swimmer_nojacket"
  summary = (f"{name}: total mass {m:.3f} kg, displaced volume at equilibrium {vsub:.5f} m^3 (of {vol:.5f} m^3 total), "
             f"design draft {draft:.3f} m")
  header = [
      "Generated by models/generate/make_swimmer.py - edit the generator, not this file.",
      "Articulated capsule human, 1.75 m; segment masses and inertias from geom densities (MuJoCo computes them;",
      "this is the one model without explicit <inertial> elements). Densities kg/m^3: " + ", ".join(f"{k} {v}" for k, v in DENS.items()) + ".",
      f"Body without jacket: {m - jm:.2f} kg, volume {vol - foam:.5f} m^3, mean density {(m - jm) / (vol - foam):.1f} kg/m^3.",
  ]
  if jacket:
    header += [
        f"Lifejacket (geoms jacket_*): closed-cell foam {FOAM:g} kg/m^3, volume {foam:.5f} m^3, mass {jm:.2f} kg,",
        f"net buoyancy (1025-{FOAM:g})*g*V = {(RHO - FOAM) * 9.81 * foam:.0f} N; front chest pads + bib well in front of the chest, collar",
        "behind the head: the buoyancy in front of the chest turns the wearer face-up, the collar holds the mouth clear.",
    ]
  header += [
      "Hydrostatic convention: buoyant volume = sum over all geoms (all float) of each geom's submerged volume",
      "(mjfloat/overlap = sum): MuJoCo sums the geom masses the same way, so every segment keeps the density",
      "ratio to water its geom densities give, even where its capsules overlap.",
      "Start pose: lying face-down (prone), horizontal, at the height where buoyancy equals weight.",
      summary,
  ]
  nbody = sum(1 for _ in B)
  custom = [("numeric", "points", 120), ("numeric", "density", 1025), ("text", "ocean", "calm"),
            ("text", "overlap", "sum")]
  lines = [f'<mujoco model="{name}">', "  <!--"] + [f"    {h}" for h in header] + ["  -->"]
  lines += [
      '  <compiler angle="radian" meshdir="meshes" autolimits="true" inertiafromgeom="true"/>',
      '  <option timestep="0.005" density="0" viscosity="0"/>',
      "  <custom>",
      "    <!-- every geom floats (no mjfloat/geoms key); points per body -->",
  ]
  lines += [f'    <{k} name="mjfloat/{n}" data="{v}"/>' for k, n, v in custom]
  lines += [
      "  </custom>",
      "  <visual>",
      '    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5"/>',
      '    <map znear="0.01" zfar="500"/>',
      "  </visual>",
      "  <default>",
      '    <joint damping="3" stiffness="1" armature="0.02" limited="true"/>',
      '    <!-- conaffinity 0: no self-collisions between the overlapping capsules; still collides with the seabed -->',
      '    <geom contype="1" conaffinity="0" condim="3" friction="0.7 0.005 0.0001" rgba="0.85 0.65 0.5 1"/>',
      '    <motor ctrlrange="-1 1" ctrllimited="true"/>',
      '    <default class="foam">',
      '      <geom rgba="1 0.45 0.05 1"/>',
      "    </default>",
      "  </default>",
      "  <asset>",
      '    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.7 0.9" rgb2="0.1 0.2 0.35" width="256" height="256"/>',
      '    <texture name="sand" type="2d" builtin="checker" rgb1="0.76 0.7 0.5" rgb2="0.7 0.64 0.45" width="256" height="256"/>',
      '    <material name="seabed" texture="sand" texrepeat="20 20" reflectance="0"/>',
      "  </asset>",
      "  <worldbody>",
      '    <light name="sun" directional="true" pos="0 0 100" dir="0.3 0.2 -1" diffuse="0.8 0.8 0.75" castshadow="false"/>',
      '    <geom name="seabed" type="plane" pos="0 0 -30" size="50 50 1" material="seabed" conaffinity="1"/>',
      f'    <camera name="overview" pos="-1.5 -4 2" xyaxes="{_xy((-1.5, -4, 2), (-0.5, 0, 0))}"/>',
      body_xml(B, 0, start, 0),
      "  </worldbody>",
      "  <actuator>",
  ]
  for b in B:
    for jn, _, _, gear in b["joints"]:
      lines.append(f'    <motor name="{jn}" joint="{jn}" gear="{gear}"/>')
  lines += ["  </actuator>", "</mujoco>"]
  path = os.path.join(MODELS, name + ".xml")
  with open(path, "w") as f:
    f.write("\n".join(lines) + "\n")
  print("wrote", os.path.relpath(path, os.path.dirname(MODELS)), "|", summary, f"| foam {foam * 1000:.1f} L, bodies {nbody}")


def _xy(pos, target):
  f = np.asarray(target, float) - pos
  f /= np.linalg.norm(f)
  x = np.cross(f, [0, 0, 1])
  x /= np.linalg.norm(x)
  return fmt(np.concatenate([x, np.cross(x, f)]), 4)


if __name__ == "__main__":
  write(jacket=True)
  write(jacket=False)
