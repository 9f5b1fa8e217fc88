"""Geoms of one body that overlap act as their union: the shared volume against exact geometry, wetted area,
the union's draft on calm water (and the sum rule's), no drift, and the option's bad input."""

import dataclasses
import math

import mujoco
import numpy as np
import pytest

import mjfloat
from mjfloat import surface
from mjfloat.surface import GeomSurface

RHO = 1025.0
SHARED_VOLUME_RTOL = 1e-3
"""Shared (excess) volume from the covered surface against the exact value, relative."""
SHARED_CENTROID_ATOL = 1e-3
"""Its centroid against the exact one, m (bodies of about 1 m)."""
EXPOSED_ATOL = 1e-9
"""Exposed area fraction of a triangle that is wholly inside or wholly outside another geom."""
EXPOSED_SHARE_ATOL = 0.002
"""Exposed share of a partly covered face: pieces finer than surface.UNION_RESOLUTION of the body are
classified whole, so the share is known to about (boundary length × that size) / face area."""
DRAFT_RTOL = 0.005
"""Time-averaged draft against the analytic one (the Archimedes bound of the single-geom tests)."""
DRIFT_M_PER_MIN = 0.05
"""Horizontal drift on calm water from rest (the single-geom still-water bound)."""


def _geom(tris: np.ndarray) -> GeomSurface:
  return GeomSurface(0, "g", 1, tris, 0.0, float(surface.solid_moments(tris)[0]), 0)


def _box(centre, half) -> GeomSurface:
  verts, faces = surface.primitive_mesh(mujoco.mjtGeom.mjGEOM_BOX, np.array(half, float))
  return _geom((verts + centre)[faces])


def _sphere(centre, radius) -> GeomSurface:
  verts, faces = surface.primitive_mesh(mujoco.mjtGeom.mjGEOM_SPHERE, np.array([radius, 0.0, 0.0]))
  return _geom((verts + centre)[faces])


def _aabb_overlap(*boxes) -> tuple[float, np.ndarray]:
  lo = np.max([c - h for c, h in boxes], axis=0)
  hi = np.min([c + h for c, h in boxes], axis=0)
  size = np.clip(hi - lo, 0.0, None)
  return float(np.prod(size)), (lo + hi) / 2


def _two_boxes():
  a, b = (np.zeros(3), np.array([0.5, 0.3, 0.2])), (np.array([0.6, 0.1, 0.05]), np.array([0.5, 0.3, 0.2]))
  volume, centre = _aabb_overlap(a, b)
  return [_box(*a), _box(*b)], volume, centre


def _three_boxes():
  boxes = [(np.zeros(3), np.array([0.5, 0.3, 0.2])), (np.array([0.6, 0.1, 0.05]), np.array([0.5, 0.3, 0.2])),
           (np.array([0.3, -0.1, 0.0]), np.array([0.3, 0.3, 0.3]))]
  # Σ V_i − V_union by inclusion–exclusion (V_union = Σ V_i − Σ pairs + triple)
  pairs = [_aabb_overlap(boxes[i], boxes[j]) for i, j in ((0, 1), (0, 2), (1, 2))]
  triple = _aabb_overlap(*boxes)
  volume = sum(v for v, _ in pairs) - triple[0]
  centre = (sum(v * c for v, c in pairs) - triple[0] * triple[1]) / volume
  return [_box(*b) for b in boxes], volume, centre


def _two_spheres():
  radius, gap = 0.5, 0.4
  lens = math.pi * (4 * radius + gap) * (2 * radius - gap) ** 2 / 12  # two equal spheres, centres `gap` apart
  return [_sphere(np.zeros(3), radius), _sphere(np.array([gap, 0.0, 0.0]), radius)], lens, np.array([gap / 2, 0, 0])


@pytest.mark.parametrize("case", [_two_boxes, _three_boxes, _two_spheres], ids=["two_boxes", "three_boxes", "lens"])
def test_shared_volume_and_centroid_match_the_geometry(case):
  geoms, volume, centre = case()
  cells, _ = surface.union_tables(geoms, np.random.default_rng(0))
  assert cells[:, 3].sum() == pytest.approx(volume, rel=SHARED_VOLUME_RTOL)
  np.testing.assert_allclose(cells[:, 3] @ cells[:, :3] / cells[:, 3].sum(), centre, atol=SHARED_CENTROID_ATOL)


def test_remembered_union_tables_equal_a_fresh_build_and_advance_the_random_state_alike(monkeypatch):
  """A second build of the same body (another environment of the same model) reuses its union tables: the
  same tables, the random state left where a fresh build leaves it, and a caller's edit reaches no later build."""
  geoms, _, _ = _three_boxes()
  monkeypatch.setattr(surface, "_union_cache", type(surface._union_cache)())
  fresh_rng, again_rng = np.random.default_rng(0), np.random.default_rng(0)
  cells, exposed = surface.union_tables(geoms, fresh_rng)
  assert len(surface._union_cache) == 1
  cells_again, exposed_again = surface.union_tables(geoms, again_rng)
  np.testing.assert_array_equal(cells_again, cells)
  for a, b in zip(exposed_again, exposed):
    np.testing.assert_array_equal(a, b)
  assert again_rng.random() == fresh_rng.random()
  cells_again[:] = 0.0
  np.testing.assert_array_equal(surface.union_tables(geoms, np.random.default_rng(0))[0], cells)
  moved = [dataclasses.replace(g, triangles=g.triangles + 0.01) for g in geoms]
  surface.union_tables(moved, np.random.default_rng(0))
  assert len(surface._union_cache) == 2  # other geometry, other entry


def test_a_geom_inside_another_is_not_wetted_and_adds_no_volume():
  outer, inner = _box(np.zeros(3), [0.5, 0.4, 0.3]), _box(np.array([0.1, 0.0, -0.05]), [0.2, 0.2, 0.1])
  cells, exposed = surface.union_tables([outer, inner], np.random.default_rng(0))
  np.testing.assert_allclose(exposed[0], 1.0, atol=EXPOSED_ATOL)
  np.testing.assert_allclose(exposed[1], 0.0, atol=EXPOSED_ATOL)
  assert cells[:, 3].sum() == pytest.approx(inner.volume, rel=SHARED_VOLUME_RTOL)


def test_geoms_that_only_touch_share_no_volume():
  """A spar on its ballast, face to face: no shared volume and no cells (a flat box must not blow up)."""
  spar, ballast = _box(np.array([0, 0, 1.0]), [0.3, 0.3, 1.0]), _box(np.array([0, 0, -0.2]), [0.25, 0.25, 0.2])
  cells, exposed = surface.union_tables([spar, ballast], np.random.default_rng(0))
  assert len(cells) == 0
  assert all(np.all((e >= 0) & (e <= 1)) for e in exposed)


def test_partly_covered_triangles_keep_their_outside_share():
  """Two boxes side by side, overlapping by 0.2 m of 1 m along x: the covered end faces are inside, and
  the long faces are exposed over the part outside the other box."""
  geoms, _, _ = _two_boxes()
  _, exposed = surface.union_tables(geoms, np.random.default_rng(0))
  tris = geoms[0].triangles
  area = 0.5 * np.linalg.norm(np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0]), axis=1)
  # box a: [-0.5, 0.5]×[-0.3, 0.3]×[-0.2, 0.2]; b covers x ≥ 0.1, y ≥ −0.2, z ≥ −0.15 of it
  covered = {"+x": 0.5 * 0.35 / (0.6 * 0.4), "+y": 0.4 * 0.35 / (1.0 * 0.4), "+z": 0.4 * 0.5 / (1.0 * 0.6)}
  normals = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
  for axis, name in enumerate("xyz"):
    face = normals[:, axis] > 0.5 * np.abs(normals).max(axis=1)
    exposed_share = (exposed[0][face] * area[face]).sum() / area[face].sum()
    assert exposed_share == pytest.approx(1.0 - covered["+" + name], abs=EXPOSED_SHARE_ATOL), name


def _overlapping_boxes_xml(z: float) -> str:
  """Two 1 m × 0.8 m × 0.4 m boxes overlapping by half along x: a 1.5 m × 0.8 m × 0.4 m solid of density
  500 kg/m³ (explicit mass and inertia, so MuJoCo does not count the overlap twice in the mass)."""
  mass = 500.0 * 1.5 * 0.8 * 0.4
  inertia = [mass / 12 * (b * b + c * c) for b, c in ((0.8, 0.4), (1.5, 0.4), (1.5, 0.8))]
  return f"""<mujoco><option timestep="0.005" density="0" viscosity="0"/><worldbody>
  <body name="barge" pos="0 0 {z}"><freejoint/>
    <inertial pos="0 0 0" mass="{mass}" diaginertia="{inertia[0]} {inertia[1]} {inertia[2]}"/>
    <geom name="fore" type="box" size="0.5 0.4 0.2" pos="0.25 0 0"/>
    <geom name="aft" type="box" size="0.5 0.4 0.2" pos="-0.25 0 0"/>
  </body></worldbody></mujoco>"""


@pytest.mark.parametrize("rule,waterplane", [("union", 1.5 * 0.8), ("sum", 2 * 1.0 * 0.8)])
def test_overlapping_boxes_float_at_the_draft_of_their_rule(floating, rule, waterplane):
  """Union: the 1.5 m solid's waterplane; sum: each box's own, the overlap counted twice."""
  mass = 500.0 * 1.5 * 0.8 * 0.4
  draft = mass / (RHO * waterplane)
  model, data, hydro = floating(_overlapping_boxes_xml(0.2 - draft + 0.01), points=500, overlap=rule,
                                ocean=mjfloat.Ocean.calm())
  assert hydro.bodies[0].volume == pytest.approx(1.5 * 0.8 * 0.4 if rule == "union" else 0.64, rel=SHARED_VOLUME_RTOL)
  z = []
  for i in range(4000):
    mujoco.mj_step(model, data)
    if i >= 2000:
      z.append(data.qpos[2])
  assert 0.2 - np.mean(z) == pytest.approx(draft, rel=DRAFT_RTOL)


def test_overlapping_boxes_do_not_drift_on_calm_water(floating):
  draft = 500.0 * 1.5 * 0.8 * 0.4 / (RHO * 1.5 * 0.8)
  model, data, _ = floating(_overlapping_boxes_xml(0.2 - draft), points=500, ocean=mjfloat.Ocean.calm())
  minutes = 1.0
  for _ in range(int(minutes * 60 / model.opt.timestep)):
    mujoco.mj_step(model, data)
  assert np.linalg.norm(data.qpos[:2]) / minutes <= DRIFT_M_PER_MIN


def test_unknown_overlap_rule_is_refused():
  model = mujoco.MjModel.from_xml_string(_overlapping_boxes_xml(0.0))
  with pytest.raises(ValueError, match=r"overlap must be one of \('union', 'sum'\), got 'merge'"):
    mjfloat.Hydro(model, overlap="merge")
