"""Stratified random surface points, fresh on every step.

Each floating geom is a stratum with its own point budget (its area share of the body's points, but at
least ``min_points_per_geom``), so small parts such as fins are sampled on every step. Within a stratum,
point j of P takes u = (j + U)/P on the area CDF of the stratum's triangles, with one uniform U per stratum
and step (systematic sampling, e.g. Cochran 1977, *Sampling Techniques*, ch. 8): every triangle receives its
area share of points, ⌊P·A_i/A⌋ or one more, on every step.

Within its triangle the point is placed from two coordinates in [0, 1): r1, where u falls in the triangle's
CDF interval, and r2 = frac(V + j·φ), a Weyl sequence (φ the golden ratio) with one more uniform V per stratum
and step; (r1, r2) map to the triangle by √r1 barycentric coordinates (Turk 1990, *Graphics Gems*). The
points of one triangle thus form a randomly shifted lattice, as in randomised quasi-Monte Carlo (a
Cranley–Patterson rotation; Owen 2013, *Monte Carlo theory, methods and examples*, ch. 17), rather than
independent draws: each point is still uniform on its triangle, so each stands for A_stratum/P of surface and
the estimate of any surface integral stays unbiased, but a smooth integrand such as the torque of a uniform
drag over a face has a far smaller error.

The random stream is a pure function of (seed, world, step key, stratum): the callback may run several
times per step (RK4 stages, extra forward calls) and gives the same points for the same state.
"""

from __future__ import annotations

import numpy as np
import warp as wp

wp.set_module_options({"enable_backward": False})


WEYL_STEP = wp.constant(wp.uint32(2654435769))
"""⌊2³²/φ⌋: j·WEYL_STEP mod 2³², over 2³², is frac(j/φ) exactly in integers, for any point count."""


@wp.func
def lower_bound(cdf: wp.array(dtype=wp.vec3), lo: int, hi: int, u: float) -> int:
  """First index i in [lo, hi) whose CDF interval ends at or above u (hi − 1 if none): the triangle that u
  falls in."""
  left = lo
  right = hi - 1
  while left < right:
    mid = (left + right) // 2
    if cdf[mid][1] < u:
      left = mid + 1
    else:
      right = mid
  return left


@wp.func
def point_in_triangle(a: wp.vec3, b: wp.vec3, c: wp.vec3, r1: float, r2: float) -> wp.vec3:
  """Uniform point in triangle abc from two uniforms in [0, 1) (Turk 1990)."""
  s = wp.sqrt(r1)
  return a * (1.0 - s) + b * (s * (1.0 - r2)) + c * (s * r2)


@wp.func
def stratum_uniforms(stream: int, stratum: int) -> wp.vec2:
  """The stratum's two uniforms of this step in stream ``stream``, (U, V): the same for all of its points, so
  a caller that takes a stratum's points in turn draws them once (two hashes a point were 17% of a calm-water
  point on the CPU)."""
  rng = wp.rand_init(stream, -1 - stratum)
  u = wp.randf(rng)
  return wp.vec2(u, wp.randf(rng))


@wp.func
def surface_point(
  tri_vert: wp.array(dtype=wp.mat33),
  tri_cdf: wp.array(dtype=wp.vec3),
  slot_tris: wp.array(dtype=wp.vec2i),
  stratum_share: wp.array(dtype=wp.vec2),
  slot: int,
  stratum_rank: wp.vec2i,
  uniforms: wp.vec2,
):
  """The random surface point of ``slot``: (triangle index, point in the body frame m, area it stands for m²).
  ``stratum_rank`` = ``slot_stratum[slot]`` = (stratum, rank j); ``uniforms`` = that stratum's
  ``stratum_uniforms`` of this step. ``tri_cdf[i]`` = the area-CDF interval of triangle i in its stratum (start,
  end, 1/width: ``cdf_intervals``); ``slot_tris[slot]`` = the triangles whose CDF interval meets
  [j/P, (j+1)/P), so the search is short; ``stratum_share`` = (1/P, A/P)."""
  share = stratum_share[stratum_rank[0]]
  u = (float(stratum_rank[1]) + uniforms[0]) * share[0]
  span = slot_tris[slot]
  tri = lower_bound(tri_cdf, span[0], span[1], u)
  interval = tri_cdf[tri]
  r1 = wp.clamp((u - interval[0]) * interval[2], 0.0, 1.0)
  r2 = uniforms[1] + float(wp.uint32(stratum_rank[1]) * WEYL_STEP) * 2.3283064365386963e-10  # V + j/φ, mod 1 below
  r2 = r2 - wp.floor(r2)
  v = tri_vert[tri]
  return tri, point_in_triangle(v[0], v[1], v[2], r1, r2), share[1]


@wp.func
def stream_seed(seed: int, world: int, step_key: int) -> int:
  """One 32-bit seed per (seed, world, step), mixed so that nearby keys give unrelated streams."""
  h = wp.uint32(seed) * wp.uint32(747796405) + wp.uint32(1)
  h = (h ^ wp.uint32(world)) * wp.uint32(374761393)
  h = (h ^ wp.uint32(step_key)) * wp.uint32(668265261)
  h = h ^ (h >> wp.uint32(15))
  h = h * wp.uint32(1274126177)
  h = h ^ (h >> wp.uint32(16))
  return int(h & wp.uint32(0x7FFFFFFF))


@wp.func
def step_key(time: wp.float64, timestep: float) -> int:
  """Integer key of a simulation instant, in quarter time steps: distinct for every step and RK4 stage
  (computed in float64, wrapping after 2³¹ quarter steps)."""
  key = wp.floor(time / wp.float64(timestep) * wp.float64(4.0) + wp.float64(0.5))
  return int(key - wp.float64(2147483648.0) * wp.floor(key / wp.float64(2147483648.0)))


def cdf_intervals(cdf: np.ndarray) -> np.ndarray:
  """(start, end, 1/(end − start)) of each triangle's interval on its stratum's area CDF ``cdf`` (float32,
  last entry 1); the inverse width is 0 for a triangle too small to have an interval in float32."""
  lo = np.concatenate([[0.0], cdf[:-1]]).astype(np.float32)
  width = cdf.astype(np.float64) - lo
  return np.stack([lo, cdf, np.where(width > 0, 1.0 / np.maximum(width, 1e-30), 0.0)], axis=1).astype(np.float32)


def slot_triangle_spans(cdf: np.ndarray, first: int, count: int) -> np.ndarray:
  """For each of ``count`` strata points of a stratum whose triangles start at ``first`` with area CDF
  ``cdf`` (float32, last entry 1): the [lo, hi) triangle range that u ∈ [j/P, (j+1)/P) can fall in."""
  edges = np.arange(count + 1, dtype=np.float32) / np.float32(count)  # u of slot j lies in [edges_j, edges_j+1)
  idx = np.minimum(np.searchsorted(cdf, edges, side="left"), len(cdf) - 1)
  lo = np.maximum(idx[:-1] - 1, 0)  # one triangle of slack each side for float32 rounding of u
  hi = np.minimum(idx[1:] + 2, len(cdf))
  return np.stack([first + lo, first + hi], axis=1)


def stratum_budgets(areas: np.ndarray, points: int, min_points: int) -> np.ndarray:
  """Points per stratum: the area share of ``points``, rounded, at least ``min_points``."""
  share = areas / areas.sum() * points
  return np.maximum(np.round(share).astype(np.int64), min_points)
