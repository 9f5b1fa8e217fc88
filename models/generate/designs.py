"""Designs of the floating bodies, shared by make_models.py and make_fleet.py (numpy only).

Every design places its body in its still-water equilibrium (design) pose for water of density
RHO = 1025 kg/m^3 at z = 0, with the mass from Archimedes, m = RHO * V_submerged, where the submerged
volume is computed numerically by clipping the meshes (real mesh files, or fine tessellations of the
primitive geoms) at z = 0 (hydro.submerged), summed over the floating geoms.
"""

from __future__ import annotations

import math
import os

import numpy as np

import hydro
from hydro import RHO_WATER as RHO, fmt

HERE = os.path.dirname(os.path.abspath(__file__))
MESHDIR = os.path.join(os.path.dirname(HERE), "meshes")

_mesh_cache = {}


def load_mesh(file, scale=1.0):
  key = (file, scale)
  if key not in _mesh_cache:
    V, F = hydro.read_obj(os.path.join(MESHDIR, file))
    _mesh_cache[key] = (V * scale, F)
  return _mesh_cache[key]


class Body:
  """A free floating body: geoms in the body frame, its hydrostatics, and its XML."""

  def __init__(self, name):
    self.name = name
    self.geoms = []  # dicts: name, type, size, pos, quat, mesh, float, extra
    self.sites = []
    self.cameras = []
    self.pos = np.zeros(3)
    self.quat = np.array([1.0, 0, 0, 0])
    self.mass = None
    self.com = np.zeros(3)
    self.inertia = None  # diag (3,)
    self.notes = []
    self.children_xml = ""
    self.shared_volume = 0.0  # volume its floating geoms share, m^3 (the union displaces it once)

  def geom(self, name, type, size=None, pos=(0, 0, 0), quat=(1, 0, 0, 0), mesh=None, float_=True, **extra):
    self.geoms.append(dict(name=name, type=type, size=size, pos=np.asarray(pos, float),
                           quat=np.asarray(quat, float), mesh=mesh, float=float_, extra=extra))

  def float_names(self):
    return [g["name"] for g in self.geoms if g["float"]]

  def meshes(self, pos=(0, 0, 0), quat=(1, 0, 0, 0)):
    """World meshes of the floating geoms for the body at (pos, quat)."""
    out = []
    R = hydro.quat_to_mat(quat)
    for g in self.geoms:
      if not g["float"]:
        continue
      if g["type"] == "mesh":
        V, F = load_mesh(g["mesh"][0], g["mesh"][1])
      else:
        V, F = hydro.primitive_mesh(g["type"], g["size"], n=64)
      Vb = hydro.transform(V, g["pos"], g["quat"])
      out.append((Vb @ R.T + np.asarray(pos, float), F))
    return out

  def total_volume(self):
    return sum(hydro.signed_volume(V, F) for V, F in self.meshes())

  def submerged(self, pos=None, quat=None):
    return hydro.submerged_many(self.meshes(self.pos if pos is None else pos, self.quat if quat is None else quat))

  # ---- hydrostatic design steps
  def settle(self):
    """Move the body vertically (keeping x, y, orientation) to its equilibrium for self.mass."""
    vol = self.mass / RHO
    dz = hydro.equilibrium_shift(self.meshes([0, 0, 0], self.quat), vol)
    self.pos[2] = dz
    return dz

  def draft(self):
    return -min(V[:, 2].min() for V, _ in self.meshes(self.pos, self.quat))

  def metacentric_heights(self, angle=math.radians(2.0)):
    """(GM_roll, GM_pitch) from the righting arm at a small heel / trim angle, body in its frame."""
    out = []
    vol = self.mass / RHO
    G = self.com
    for axis in ((1, 0, 0), (0, 1, 0)):
      q = hydro.quat_mul(hydro.axis_angle_quat(axis, angle), self.quat)
      R = hydro.quat_to_mat(q)
      Gw = R @ G
      ms = self.meshes([0, 0, 0], q)
      dz = hydro.equilibrium_shift(ms, vol)
      _, cb = hydro.submerged_many([(V + [0, 0, dz], F) for V, F in ms])
      if axis[0]:
        out.append(-(cb[1] - Gw[1]) / math.sin(angle))
      else:
        out.append((cb[0] - Gw[0]) / math.sin(angle))
    return out

  # ---- XML
  def xml(self, indent="    "):
    i1, i2 = indent, indent + "  "
    s = []
    for line in self.notes:
      s.append(f"{i1}<!-- {line} -->")
    s.append(f'{i1}<body name="{self.name}" pos="{fmt(self.pos, 4)}" quat="{fmt(self.quat, 6)}">')
    s.append(f"{i2}<freejoint/>")
    s.append(f'{i2}<inertial pos="{fmt(self.com, 4)}" mass="{fmt(self.mass, 3)}" diaginertia="{fmt(self.inertia, 4)}"/>')
    for g in self.geoms:
      a = [f'name="{g["name"]}" type="{g["type"]}"']
      if g["type"] == "mesh":
        a.append(f'mesh="{g["mesh"][2]}"')
      else:
        a.append(f'size="{fmt(g["size"], 4)}"')
      if np.any(g["pos"] != 0):
        a.append(f'pos="{fmt(g["pos"], 4)}"')
      if np.any(g["quat"] != [1, 0, 0, 0]):
        a.append(f'quat="{fmt(g["quat"], 6)}"')
      if not g["float"]:
        a.append('group="1" contype="0" conaffinity="0"')
      for k, v in g["extra"].items():
        a.append(f'{k}="{v}"')
      s.append(f"{i2}<geom {' '.join(a)}/>")
    for st in self.sites:
      s.append(f"{i2}{st}")
    for c in self.cameras:
      s.append(f"{i2}{c}")
    if self.children_xml:
      s.append(self.children_xml)
    s.append(f"{i1}</body>")
    return "\n".join(s)

  def summary(self):
    v, _ = self.submerged()
    v -= self.shared_volume  # set only where geoms overlap, all of it under water (the submarine)
    return dict(name=self.name, mass=self.mass, volume=v, total_volume=self.total_volume(), draft=self.draft())


def yaw_quat(yaw):
  return hydro.axis_angle_quat([0, 0, 1], yaw)


def lookat_xyaxes(pos, target, up=(0, 0, 1)):
  f = np.asarray(target, float) - np.asarray(pos, float)
  f /= np.linalg.norm(f)
  x = np.cross(f, up)
  x /= np.linalg.norm(x)
  y = np.cross(x, f)
  return fmt(np.concatenate([x, y]), 4)


def track_camera(offset=(-8, -8, 5)):
  return f'<camera name="track" mode="trackcom" pos="{fmt(offset, 3)}" xyaxes="{lookat_xyaxes(offset, (0, 0, 0))}"/>'


# ====================================================================================================
# boat: Wigley hull


BOAT = dict(L=6.0, B=1.2, T=0.35, freeboard=0.5, KG=0.30)


def boat(name="boat", xy=(0, 0), yaw=0.0, scale=1.0, prefix="", actuators=True, track=True):
  """Displacement boat on the Wigley hull mesh; body origin on the design waterline, amidships."""
  b = Body(name)
  L, B, T, KG = (BOAT[k] * scale for k in ("L", "B", "T", "KG"))
  meshname = "boat" if scale == 1.0 else f"boat_{int(round(scale * 100))}"
  b.geom(prefix + "hull", "mesh", mesh=("boat.obj", scale, meshname), rgba="0.85 0.85 0.8 1")
  # visual cabin and mast (no collision, no buoyancy; their mass is inside the stated design mass)
  b.geom(prefix + "cabin", "box", size=[0.7 * scale, 0.35 * scale, 0.25 * scale],
         pos=[-0.4 * scale, 0, (BOAT["freeboard"] + 0.25) * scale], float_=False, rgba="0.3 0.4 0.6 1")
  vol, cb = hydro.submerged_many(b.meshes())
  b.mass = RHO * vol
  b.com = np.array([cb[0], 0.0, -T + KG])
  b.inertia = b.mass * np.array([(0.25 * B) ** 2, (0.25 * L) ** 2, (0.25 * L) ** 2])
  b.pos = np.array([xy[0], xy[1], 0.0])
  b.quat = yaw_quat(yaw)
  # waterplane second moment from the waterline vertices of the mesh: I_wp = ∫ (2/3) y(x)^3 dx
  V, _ = load_mesh("boat.obj", scale)
  wl = V[(np.abs(V[:, 2]) < 1e-9) & (V[:, 1] >= 0)]
  wl = wl[np.argsort(wl[:, 0])]
  Iwp = np.trapezoid(2.0 / 3.0 * wl[:, 1] ** 3, wl[:, 0])
  KB = cb[2] + T
  BM = Iwp / vol
  GM = KB + BM - KG
  bq = b.quat
  b.quat = np.array([1.0, 0, 0, 0])
  gm_roll, gm_pitch = b.metacentric_heights()
  b.quat = bq
  assert GM >= 0.1 and gm_roll >= 0.1, (GM, gm_roll)
  b.figures = dict(KB=KB, BM=BM, KG=KG, GM=GM, GM_num=gm_roll, GML_num=gm_pitch, Iwp=Iwp)
  b.notes = [
      f"{name}: Wigley hull L={L:g} B={B:g} m, design draft T={T:g} m, freeboard {BOAT['freeboard'] * scale:g} m (mesh {meshname}).",
      f"Displaced volume at design draft (mesh clipped at z=0): {vol:.4f} m^3 -> mass = 1025*V = {b.mass:.1f} kg.",
      f"Mass distribution: ballast keel + engine low; centre of mass x = LCB = {cb[0]:+.4f} m, KG = {KG:.3f} m (z = {b.com[2]:+.3f}).",
      f"Radii of gyration 0.25 B (roll), 0.25 L (pitch, yaw).",
      f"Hydrostatics: KB = {KB:.3f} m, I_wp = {Iwp:.4f} m^4, BM = I_wp/V = {BM:.3f} m, KG = {KG:.3f} m, GM = KB+BM-KG = {GM:.3f} m",
      f"(numerical righting arm at 2 deg heel: GM = {gm_roll:.3f} m; longitudinal GM_L = {gm_pitch:.2f} m).",
  ]
  stern = -L / 2
  b.sites.append(f'<site name="{prefix}propeller" pos="{fmt([stern + 0.15 * scale, 0, -0.2 * scale], 4)}" size="{fmt(0.05 * scale)}" rgba="1 0.5 0 1"/>')
  b.sites.append(f'<site name="{prefix}rudder" pos="{fmt([stern + 0.05 * scale, 0, -0.1 * scale], 4)}" size="{fmt(0.05 * scale)}" rgba="0 0.5 1 1"/>')
  if track:
    b.cameras.append(track_camera((-10 * scale, -7 * scale, 4 * scale)))
  b.actuator_xml = ""
  if actuators:
    gain_t, gain_r = 400 * scale**3, 150 * scale**3
    b.actuator_xml = (
        f'    <!-- {prefix}thrust: propeller force along body +x, up to {gain_t:.0f} N; {prefix}rudder: lateral force at the stern, up to {gain_r:.0f} N -->\n'
        f'    <general name="{prefix}thrust" site="{prefix}propeller" gear="1 0 0 0 0 0" ctrlrange="-1 1" gainprm="{gain_t:.0f}"/>\n'
        f'    <general name="{prefix}rudder" site="{prefix}rudder" gear="0 1 0 0 0 0" ctrlrange="-1 1" gainprm="{gain_r:.0f}"/>')
  b.asset_xml = f'    <mesh name="{meshname}" file="boat.obj"' + (f' scale="{fmt([scale] * 3)}"' if scale != 1.0 else "") + "/>"
  return b


# ====================================================================================================
# spar buoy

SPAR = dict(r=0.3, length=4.0, top=0.7, ballast_r=0.25, ballast_h=0.4, structure=300.0)


def buoy(name="buoy", xy=(0, 0), prefix="", mooring=True, seabed=-30.0, track=True):
  """Spar navigation buoy: spar cylinder r=0.3 m, length 4 m (0.7 m above water), lead ballast below."""
  b = Body(name)
  r, Ls, top, rb, hb = (SPAR[k] for k in ("r", "length", "top", "ballast_r", "ballast_h"))
  zc = top - Ls / 2  # spar centre
  zbot = top - Ls
  zb = zbot - hb / 2
  b.geom(prefix + "spar", "cylinder", size=[r, Ls / 2], pos=[0, 0, zc], rgba="0.9 0.15 0.1 1")
  b.geom(prefix + "ballast", "cylinder", size=[rb, hb / 2], pos=[0, 0, zb], rgba="0.3 0.3 0.3 1")
  # top mark (visual): cone-ish stack of two small cylinders and a sphere
  b.geom(prefix + "topmark_pole", "cylinder", size=[0.04, 0.3], pos=[0, 0, top + 0.3], float_=False, rgba="0.2 0.2 0.2 1")
  b.geom(prefix + "topmark", "sphere", size=[0.18], pos=[0, 0, top + 0.75], float_=False, rgba="0.9 0.15 0.1 1")
  b.sites.append(f'<site name="{prefix}fairlead" pos="{fmt([0, 0, zbot - hb], 4)}" size="0.05"/>')
  vol, cb = hydro.submerged_many(b.meshes())
  b.mass = RHO * vol
  ms = SPAR["structure"]  # steel spar + top mark, spread uniformly over the spar
  mb = b.mass - ms  # lead ballast in the bottom cylinder
  com = (ms * zc + mb * zb) / b.mass
  b.com = np.array([0, 0, com])
  Ixx = ms * ((3 * r * r + Ls**2) / 12 + (zc - com) ** 2) + mb * ((3 * rb * rb + hb**2) / 12 + (zb - com) ** 2)
  Izz = ms * r * r + mb * rb * rb / 2  # spar as a thin tube, ballast as a solid cylinder
  b.inertia = np.array([Ixx, Ixx, Izz])
  b.pos = np.array([xy[0], xy[1], 0.0])
  gm, _ = b.metacentric_heights()
  KB, KG = cb[2] - (zbot - hb), com - (zbot - hb)
  b.figures = dict(KB=KB, KG=KG, GM_num=gm)
  b.notes = [
      f"{name}: spar r={r} m, length {Ls} m ({top} m above the waterline), lead ballast cylinder r={rb} m h={hb} m below it.",
      f"Design draft {-(zbot - hb):.2f} m (waterline at z=0); displaced volume {vol:.4f} m^3 -> mass = 1025*V = {b.mass:.1f} kg",
      f"(steel spar + top mark {ms:.0f} kg spread along the spar, lead ballast {mb:.1f} kg = {mb / (np.pi * rb * rb * hb):.0f} kg/m^3 of the ballast volume).",
      f"KB = {KB:.3f} m, KG = {KG:.3f} m above the bottom; GM (numerical, 2 deg) = {gm:.3f} m.",
  ]
  b.asset_xml = ""
  b.static_xml = ""
  b.tendon_xml = ""
  if mooring:
    zfair = zbot - hb
    length = (zfair - (seabed + 0.4)) + 1.5
    b.static_xml = (
        f'    <!-- {prefix}anchor: concrete sinker fixed on the seabed (static body welded to the world) -->\n'
        f'    <body name="{prefix}anchor" pos="{fmt([xy[0], xy[1], seabed], 4)}">\n'
        f'      <inertial pos="0 0 0.2" mass="2000" diaginertia="50 50 50"/>\n'
        f'      <geom name="{prefix}anchor_block" type="box" size="0.4 0.4 0.2" pos="0 0 0.2" group="1" contype="0" conaffinity="0" rgba="0.5 0.5 0.45 1"/>\n'
        f'      <site name="{prefix}anchor_eye" pos="0 0 0.4" size="0.06"/>\n'
        f'    </body>')
    b.tendon_xml = (
        f'    <!-- {prefix}mooring: chain from the buoy bottom to the sinker, taut at {length:.2f} m (slack {1.5:.1f} m at rest) -->\n'
        f'    <spatial name="{prefix}mooring" limited="true" range="0 {length:.3f}" width="0.02" rgba="0.2 0.2 0.2 1">\n'
        f'      <site site="{prefix}fairlead"/>\n'
        f'      <site site="{prefix}anchor_eye"/>\n'
        f'    </spatial>')
    b.notes.append(f"Mooring tendon length limit {length:.2f} m (depth {-seabed:g} m).")
  if track:
    b.cameras.append(track_camera((-7, -5, 2)))
  return b


# ====================================================================================================
# naval mine

MINE = dict(r=0.5, density=600.0, horn_r=0.03, horn_half=0.05, com_drop=0.05)


def mine(name="mine", xy=(0, 0), yaw=0.0, prefix="", track=True):
  b = Body(name)
  r = MINE["r"]
  b.geom(prefix + "mine_shell", "sphere", size=[r], rgba="0.15 0.15 0.15 1")
  dirs = [(0, 0, 1)]
  el = math.radians(40)
  for k in range(4):
    az = k * math.pi / 2
    dirs.append((math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)))
  hr, hh = MINE["horn_r"], MINE["horn_half"]
  for k, d in enumerate(dirs):
    d = np.array(d)
    c = (r - hr + hh + hr) * d  # capsule inner cap sits just inside the shell
    b.geom(f"{prefix}horn_{k}", "capsule", size=[hr, hh], pos=c, quat=hydro.zaxis_to_quat(d), rgba="0.6 0.5 0.2 1")
  V = b.total_volume()
  b.mass = MINE["density"] * V
  b.com = np.array([0, 0, -MINE["com_drop"]])  # explosive charge and mooring gear in the lower half
  I = 0.4 * b.mass * r * r - b.mass * MINE["com_drop"] ** 2
  b.inertia = np.array([I, I, 0.4 * b.mass * r * r])
  b.pos = np.array([xy[0], xy[1], 0.0])
  b.quat = yaw_quat(yaw)
  b.settle()
  vol, _ = b.submerged()
  b.notes = [
      f"{name}: spherical mine r={r} m with {len(dirs)} contact horns (capsules r={hr} m), overall density {MINE['density']:g} kg/m^3.",
      f"Total volume {V:.4f} m^3 -> mass {b.mass:.2f} kg; floats with {vol:.4f} m^3 displaced (design draft {b.draft():.3f} m),",
      f"centre of mass {MINE['com_drop']} m below the sphere centre (charge low), inertia ~ 0.4 m r^2.",
  ]
  b.asset_xml = ""
  if track:
    b.cameras.append(track_camera((-4, -3, 2)))
  return b


# ====================================================================================================
# lifebuoy

RING = dict(R=0.35, r=0.07, density=100.0)


def lifebuoy(name="lifebuoy", xy=(0, 0), yaw=0.0, prefix="", track=True):
  b = Body(name)
  b.geom(prefix + "ring", "mesh", mesh=("lifebuoy.obj", 1.0, "lifebuoy"), rgba="1 0.35 0.05 1")
  V = b.total_volume()
  b.mass = RING["density"] * V
  R, r = RING["R"], RING["r"]
  b.com = np.zeros(3)
  b.inertia = b.mass * np.array([R * R / 2 + 5 / 8 * r * r, R * R / 2 + 5 / 8 * r * r, R * R + 3 / 4 * r * r])
  b.pos = np.array([xy[0], xy[1], 0.0])
  b.quat = yaw_quat(yaw)
  b.settle()
  vol, _ = b.submerged()
  b.notes = [
      f"{name}: foam torus R={R} m, r={r} m, density {RING['density']:g} kg/m^3: mesh volume {V:.5f} m^3 -> mass {b.mass:.3f} kg,",
      f"displaced volume {vol:.5f} m^3, design draft {b.draft():.4f} m (ring centre {b.pos[2]:+.4f} m); solid-torus inertia.",
  ]
  b.asset_xml = '    <mesh name="lifebuoy" file="lifebuoy.obj"/>'
  if track:
    b.cameras.append(track_camera((-3, -2, 1.5)))
  return b


# ====================================================================================================
# generic floating primitives (fleet)


def primitive(name, kind, size, density, xy=(0, 0), yaw=0.0, tilt=None, rgba="0.6 0.5 0.3 1", track=False):
  """Uniform solid box / sphere / cylinder of given density; tilt: quat applied before yaw (e.g. a log)."""
  b = Body(name)
  q = np.array([1.0, 0, 0, 0]) if tilt is None else np.asarray(tilt, float)
  b.geom(name + "_geom", kind, size=list(size), quat=q, rgba=rgba)
  V = b.total_volume()
  b.mass = density * V
  m = b.mass
  if kind == "box":
    a, bb, c = size
    Il = m / 3 * np.array([bb * bb + c * c, a * a + c * c, a * a + bb * bb])
  elif kind == "sphere":
    Il = np.full(3, 0.4 * m * size[0] ** 2)
  elif kind == "cylinder":
    r, h = size
    Il = np.array([m * (3 * r * r + 4 * h * h) / 12] * 2 + [m * r * r / 2])
  else:
    raise ValueError(kind)
  # inertia of the geom expressed in the body frame (only permutations are used here)
  Rm = hydro.quat_to_mat(q)
  Ib = Rm @ np.diag(Il) @ Rm.T
  b.inertia = np.abs(np.diag(Ib))
  assert np.allclose(Ib, np.diag(np.diag(Ib)), atol=1e-6 * m)
  b.com = np.zeros(3)
  b.pos = np.array([xy[0], xy[1], 0.0])
  b.quat = yaw_quat(yaw)
  b.settle()
  vol, _ = b.submerged()
  qs = b.quat
  b.quat = np.array([1.0, 0, 0, 0])
  gm = b.metacentric_heights()
  b.quat = qs
  b.figures = dict(GM=gm)
  b.notes = [f"{name}: {kind} size {fmt(size, 3)}, density {density:g} kg/m^3, volume {V:.4f} m^3, mass {m:.2f} kg, "
             f"displaced {vol:.4f} m^3, draft {b.draft():.3f} m, GM roll/pitch {gm[0]:.3f}/{gm[1]:.3f} m."]
  b.asset_xml = ""
  if track:
    b.cameras.append(track_camera())
  return b


# ====================================================================================================
# submarine

SUB = dict(L=8.0, D=1.0, com_drop=0.05, depth=5.0, overlap_grid=0.01)  # grid of the shared volume, m


def submarine(name="submarine", depth=SUB["depth"], track=True):
  """Neutrally buoyant submarine: hull of revolution + sail + 4 stern fins + sonar dome, axis at -depth."""
  b = Body(name)
  b.geom("hull", "mesh", mesh=("submarine_hull.obj", 1.0, "submarine_hull"), rgba="0.25 0.27 0.3 1")
  b.geom("sail", "box", size=[0.5, 0.1, 0.35], pos=[1.0, 0, 0.8], rgba="0.25 0.27 0.3 1")
  xf = -3.3
  b.geom("fin_port", "box", size=[0.2, 0.25, 0.02], pos=[xf, 0.40, 0], rgba="0.3 0.3 0.35 1")
  b.geom("fin_starboard", "box", size=[0.2, 0.25, 0.02], pos=[xf, -0.40, 0], rgba="0.3 0.3 0.35 1")
  b.geom("fin_top", "box", size=[0.2, 0.02, 0.25], pos=[xf, 0, 0.40], rgba="0.3 0.3 0.35 1")
  b.geom("fin_bottom", "box", size=[0.2, 0.02, 0.25], pos=[xf, 0, -0.40], rgba="0.3 0.3 0.35 1")
  b.geom("sonar", "ellipsoid", size=[0.3, 0.18, 0.14], pos=[3.2, 0, -0.45], rgba="0.2 0.2 0.2 1")
  ms = b.meshes()
  props = [hydro.mass_properties(V, F) for V, F in ms]
  # the union displaces: sail, fins and dome are set into the hull, so take the shared volume off once
  ov_p, ov_v = hydro.overlap_solid(ms, SUB["overlap_grid"])
  b.shared_volume = float(ov_v.sum())
  V_sum = sum(p[0] for p in props)
  V = V_sum - ov_v.sum()
  cb = (sum(p[0] * p[1] for p in props) - ov_v @ ov_p) / V
  b.mass = RHO * V
  b.com = cb - [0, 0, SUB["com_drop"]]
  # inertia: the displaced shape at uniform density (ballast ~ the hull shell), about the centre of mass
  I = np.zeros((3, 3))
  for v, c, Ic in props:
    d = c - b.com
    I += RHO * (Ic + v * (np.dot(d, d) * np.eye(3) - np.outer(d, d)))
  d = ov_p - b.com
  I -= RHO * (np.einsum("k,kj,kj->", ov_v, d, d) * np.eye(3) - np.einsum("k,ki,kj->ij", ov_v, d, d))
  b.full_inertia = I
  b.inertia = np.diag(I)
  b.pos = np.array([0, 0, -depth])
  b.sites.append('<site name="propeller" pos="-3.9 0 0" size="0.06" rgba="1 0.5 0 1"/>')
  b.sites.append(f'<site name="stern" pos="{xf} 0 0" size="0.06" rgba="0 0.5 1 1"/>')
  if track:
    b.cameras.append(track_camera((-12, -8, 3)))
  b.notes = [
      f"{name}: hull of revolution L={SUB['L']:g} m D={SUB['D']:g} m (ellipsoidal nose, cylinder, conical tail), sail, 4 stern fins, sonar dome.",
      f"Displaced volume (fully submerged), the union of the floating geoms: {V_sum:.4f} m^3 summed less "
      f"{ov_v.sum():.4f} m^3 shared (1 cm grid) = {V:.4f} m^3,",
      f"-> neutral buoyancy mass = 1025*V = {b.mass:.1f} kg.",
      f"Centre of buoyancy {fmt(cb, 4)}; centre of mass {SUB['com_drop']} m below it (keel ballast): {fmt(b.com, 4)}.",
      f"Inertia: the displaced shape at uniform density about the centre of mass. Start pose: hull axis {depth:g} m below the surface.",
  ]
  b.actuator_xml = (
      '    <!-- thrust: propeller force along +x up to 1000 N; dive_planes: vertical force at the stern planes up to 500 N\n'
      '         (pitch moment ~ 1.6 kN m); rudder: lateral force at the stern up to 500 N -->\n'
      '    <general name="thrust" site="propeller" gear="1 0 0 0 0 0" ctrlrange="-1 1" gainprm="1000"/>\n'
      '    <general name="dive_planes" site="stern" gear="0 0 1 0 0 0" ctrlrange="-1 1" gainprm="500"/>\n'
      '    <general name="rudder" site="stern" gear="0 1 0 0 0 0" ctrlrange="-1 1" gainprm="500"/>')
  b.asset_xml = '    <mesh name="submarine_hull" file="submarine_hull.obj"/>'
  return b


def sub_xml_fix(b):
  """Use fullinertia for the submarine (products of inertia from the sail / sonar asymmetry)."""
  I = b.full_inertia
  s = b.xml()
  old = f'diaginertia="{fmt(b.inertia, 4)}"'
  new = f'fullinertia="{fmt([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]], 4)}"'
  return s.replace(old, new)


# ====================================================================================================
# MJCF document


def document(model, header, body_xml, custom, overview, assets="", static="", tendons="", actuators="",
             compiler_extra='inertiafromgeom="false"', timestep=0.005, seabed=-30.0, seabed_size=100.0,
             extra_default=""):
  """Assemble one self-contained MJCF file (meshdir relative to models/)."""
  cpos, ctarget = overview
  lines = [f'<mujoco model="{model}">', "  <!--"]
  lines += [f"    {h}" for h in header]
  lines += ["  -->",
            f'  <compiler angle="radian" meshdir="meshes" autolimits="true" {compiler_extra}/>',
            f'  <option timestep="{timestep}" density="0" viscosity="0"/>',
            "  <custom>"]
  for kind, key, val in custom:
    lines.append(f'    <{kind} name="mjfloat/{key}" data="{val}"/>')
  lines += ["  </custom>",
            '  <visual>',
            '    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5"/>',
            '    <map znear="0.01" zfar="2000"/>',
            '    <quality shadowsize="4096"/>',
            '  </visual>']
  if extra_default:
    lines += ["  <default>", extra_default, "  </default>"]
  lines += ['  <asset>',
            '    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.55 0.7 0.9" rgb2="0.1 0.2 0.35" width="256" height="256"/>',
            '    <texture name="sand" type="2d" builtin="checker" rgb1="0.76 0.7 0.5" rgb2="0.7 0.64 0.45" width="256" height="256"/>',
            '    <material name="seabed" texture="sand" texrepeat="20 20" reflectance="0"/>']
  if assets:
    lines.append(assets)
  lines += ['  </asset>',
            '  <worldbody>',
            '    <light name="sun" directional="true" pos="0 0 100" dir="0.3 0.2 -1" diffuse="0.8 0.8 0.75" castshadow="false"/>',
            f'    <geom name="seabed" type="plane" pos="0 0 {fmt(seabed)}" size="{fmt(seabed_size)} {fmt(seabed_size)} 1" material="seabed"/>',
            f'    <camera name="overview" pos="{fmt(cpos, 3)}" xyaxes="{lookat_xyaxes(cpos, ctarget)}"/>']
  if static:
    lines.append(static)
  lines.append(body_xml)
  lines.append("  </worldbody>")
  if tendons:
    lines += ["  <tendon>", tendons, "  </tendon>"]
  if actuators:
    lines += ["  <actuator>", actuators, "  </actuator>"]
  lines.append("</mujoco>")
  return "\n".join(lines) + "\n"


def unique_assets(bodies):
  seen, out = set(), []
  for b in bodies:
    for line in b.asset_xml.splitlines():
      if line and line not in seen:
        seen.add(line)
        out.append(line)
  return "\n".join(out)


def ballast_to_mjfloat(b, path):
  """Sets a fully submerged body's mass to rho times the union volume mjfloat computes for the model at
  `path` (inertia scaled with it). Neutral buoyancy is an unstable balance: this generator's and mjfloat's
  tessellations of the primitives and estimates of the shared volume differ by ~1e-5 of the volume, which
  a neutral submarine would feel as a slow sink or rise. Returns that relative difference."""
  import mujoco

  import mjfloat

  union = mjfloat.Hydro(mujoco.MjModel.from_xml_path(path)).bodies[0].volume
  ratio = RHO * union / b.mass
  b.mass *= ratio
  b.inertia = b.inertia * ratio
  b.full_inertia = b.full_inertia * ratio
  b.shared_volume = b.total_volume() - union  # summary: the union mjfloat displaces
  b.notes[2] = (f"-> neutral buoyancy mass = 1025 * {union:.5f} m^3 (mjfloat's union volume, {100 * (ratio - 1):+.4f}% from "
                f"the grid) = {b.mass:.1f} kg.")
  return ratio - 1.0
