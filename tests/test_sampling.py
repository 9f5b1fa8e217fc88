"""Surface sampling: stratification, uniformity, fresh points every step, and the unbiased estimator."""

import mujoco
import numpy as np
import pytest
import warp as wp

import mjfloat
from mjfloat import sampling

UNIFORM_TOL = 0.02
"""Mean barycentric coordinate of the points in their triangles against 1/3."""
SURFACE_MOMENT_TOL = 0.002
"""RMS error of the points' first moment of area, ∮ r dA, in units of A·√A (independent points within each
triangle give about 0.004 on these shapes, a lattice per triangle 0.001)."""
UNBIASED_SIGMA = 4.0
"""Mean random-point wrench over seeds against a 200 000-point reference, in standard errors."""

FINNED = """<mujoco><option density="0"/><worldbody><body name="hull" pos="0 0 0"><freejoint/>
  <geom name="hull" type="capsule" size=".3 1" euler="0 90 0" density="500"/>
  <geom name="fin" type="box" size=".05 .005 .08" pos="-1.2 0 -.3" density="500"/>
  <geom name="dome" type="sphere" size=".06" pos="1.1 0 -.3" density="500"/></body></worldbody></mujoco>"""

BARGE = """<mujoco><worldbody><body name="barge"><freejoint/><geom type="box" size=".5 .4 .15"/></body></worldbody>
  </mujoco>"""


@wp.kernel
def _sample_kernel(
  tri_vert: wp.array(dtype=wp.mat33), tri_cdf: wp.array(dtype=wp.vec3), slot_stratum: wp.array(dtype=wp.vec2i),
  slot_tris: wp.array(dtype=wp.vec2i), stratum_share: wp.array(dtype=wp.vec2), stream: int,
  tri_out: wp.array(dtype=int), point_out: wp.array(dtype=wp.vec3),
):
  slot = wp.tid()
  stratum_rank = slot_stratum[slot]
  uniforms = sampling.stratum_uniforms(stream, stratum_rank[0])
  tri, p, _ = sampling.surface_point(tri_vert, tri_cdf, slot_tris, stratum_share, slot, stratum_rank, uniforms)
  tri_out[slot] = tri
  point_out[slot] = p


def _draw(hydro, stream):
  tab = hydro.tables("cpu")
  n = hydro._host["slot_stratum"].shape[0]
  tri = wp.zeros(n, dtype=int)
  pts = wp.zeros(n, dtype=wp.vec3)
  wp.launch(_sample_kernel, dim=n, inputs=[tab.tri_vert, tab.tri_cdf, tab.slot_stratum, tab.slot_tris,
                                           tab.stratum_share, stream], outputs=[tri, pts])
  return tri.numpy(), pts.numpy()


@pytest.fixture
def finned():
  model = mujoco.MjModel.from_xml_string(FINNED)
  return mjfloat.Hydro(model, points=400, min_points_per_geom=12)


def test_every_triangle_gets_its_area_share_every_step(finned):
  host = finned._host
  verts = host["tri_vert"]
  areas = 0.5 * np.linalg.norm(np.cross(verts[:, 1] - verts[:, 0], verts[:, 2] - verts[:, 0]), axis=1)
  strata = host["slot_stratum"][:, 0]
  for step in range(5):
    tri, _ = _draw(finned, sampling_stream(step))
    counts = np.bincount(tri, minlength=len(areas))
    for stratum in np.unique(strata):
      budget = np.count_nonzero(strata == stratum)
      members = np.unique(tri[strata == stratum])
      lo, hi = members.min(), members.max()
      # the stratum's triangles are contiguous; each gets ⌊share⌋ or ⌈share⌉ points
      span = np.arange(lo, hi + 1)
      share = budget * areas[span] / areas[span].sum()
      assert np.all(counts[span] >= np.floor(share - 1e-4)) and np.all(counts[span] <= np.ceil(share + 1e-4))


def sampling_stream(step, world=0, seed=0):
  @wp.kernel
  def k(out: wp.array(dtype=int)):
    out[0] = sampling.stream_seed(seed, world, step)

  out = wp.zeros(1, dtype=int)
  wp.launch(k, dim=1, outputs=[out])
  return int(out.numpy()[0])


def test_small_parts_get_points_on_every_step(finned):
  names = [finned.model.geom(g).name for g in finned.geom_ids]
  strata = finned._host["slot_stratum"][:, 0]
  for name in ("fin", "dome"):
    assert np.count_nonzero(strata == names.index(name)) >= 12


def test_points_are_uniform_in_their_triangles_and_fresh_each_step(finned):
  verts = finned._host["tri_vert"]
  tri0, p0 = _draw(finned, sampling_stream(1))
  tri1, p1 = _draw(finned, sampling_stream(2))
  other_world = _draw(finned, sampling_stream(1, world=1))[1]
  assert np.abs(p0 - p1).max() > 1e-3 and np.abs(p0 - other_world).max() > 1e-3
  bary = []
  for tri, pts in ((tri0, p0), (tri1, p1)):
    a, b, c = verts[tri, 0], verts[tri, 1], verts[tri, 2]
    m = np.stack([b - a, c - a], axis=2)
    uv = np.array([np.linalg.lstsq(m[i], pts[i] - a[i], rcond=None)[0] for i in range(len(tri))])
    assert np.all(uv > -1e-4) and np.all(uv.sum(1) < 1 + 1e-4)  # inside the triangle
    bary.append(uv)
  bary = np.concatenate(bary)
  np.testing.assert_allclose(bary.mean(0), [1 / 3, 1 / 3], atol=UNIFORM_TOL)
  # distinct points within one step: no shared random state between slots
  assert len(np.unique(np.round(p0, 6), axis=0)) == len(p0)


@pytest.mark.parametrize("xml", [FINNED, BARGE], ids=["finned", "barge"])
def test_points_of_a_triangle_integrate_smooth_fields_closely(xml):
  """The points of a triangle form a randomly shifted lattice: the surface's first moment of area, exact
  from the triangles, comes out within SURFACE_MOMENT_TOL on every step."""
  hydro = mjfloat.Hydro(mujoco.MjModel.from_xml_string(xml), points=500)
  host = hydro._host
  verts = host["tri_vert"]
  areas = 0.5 * np.linalg.norm(np.cross(verts[:, 1] - verts[:, 0], verts[:, 2] - verts[:, 0]), axis=1)
  exact = (verts.mean(axis=1) * areas[:, None]).sum(axis=0)
  point_area = host["stratum_share"][host["slot_stratum"][:, 0], 1]
  errors = [(_draw(hydro, sampling_stream(step))[1] * point_area[:, None]).sum(axis=0) - exact for step in range(40)]
  area = areas.sum()
  assert np.sqrt(np.mean(np.square(errors))) < SURFACE_MOMENT_TOL * area**1.5


def test_random_point_estimate_is_unbiased_on_waves():
  """The wave-minus-plane part is the only random part of buoyancy: its mean over seeds must match a
  200 000-point evaluation of the same state."""
  model = mujoco.MjModel.from_xml_string(FINNED)
  data = mujoco.MjData(model)
  data.qpos[:3] = [3.0, -2.0, -0.1]
  data.qpos[3:7] = [0.97, 0.1, 0.2, 0.05]
  data.qpos[3:7] /= np.linalg.norm(data.qpos[3:7])
  ocean = mjfloat.Ocean.gerstner([mjfloat.GerstnerWave(0.3, 6.0, 30.0, 0.0, 0.5),
                                  mjfloat.GerstnerWave(0.15, 3.5, 120.0, 1.0, 0.3)])

  def wrench(points, seed):
    with mjfloat.Hydro(model, ocean=ocean, points=points, seed=seed, drag=(0, 0, 0), added_mass=False).attach() as h:
      mujoco.mj_forward(model, data)
      return h.wrench(data)[1]

  reference = wrench(200_000, 0)
  samples = np.array([wrench(300, s) for s in range(40)])
  mean, err = samples.mean(0), samples.std(0) / np.sqrt(len(samples))
  assert np.all(np.abs(mean - reference) < UNBIASED_SIGMA * err + 1e-3 * np.abs(reference).max())
  assert samples.std(0)[2] > 0  # it is random on waves
