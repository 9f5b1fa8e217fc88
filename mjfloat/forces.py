"""Forces on the floating bodies: hydrostatic pressure, drag and lift per surface element, added mass.

Hydrostatics (unbiased control-variate estimator). The buoyant wrench is −∫ p·n dA over the closed
surface with p = ρ·g·(η(x, y) − z)⁺. Let η_p be the plane fitted to the water at the body (height and
slopes at its centre of mass). The integral is split as

    ∫ p·n dA = ∫ p_plane·n dA  +  ∫ (p − p_plane)·n dA,

where the first term is integrated exactly and only the second is estimated from the random points. By
the divergence theorem the plane's pressure gives ρ·g·V·(ẑ − ∇η_p) acting at the centre of buoyancy, with
V and its centroid summed over the triangles clipped at the plane (cones from a point on the plane, see
``submerged_cone``): on calm water the horizontal force and the yaw moment are zero by construction, not
only to round-off. The estimate stays unbiased, and it is exact on calm water, where
p = p_plane: no random drift of a body at rest. (Control variates: e.g. Glasserman 2003, *Monte Carlo
Methods in Financial Engineering*, §4.1.)

Overlapping geoms of one body (``surface.union_tables``): each geom's closed surface is integrated as
above, and the volume the geoms share, held as small cells, is taken off by each cell's wet part, a cell of
height l at depth h below the plane being wet by clamp(h/l + ½, 0, 1); the body then displaces its union.
Covered surface (inside another geom of the body) takes no drag or lift: each element's area is scaled by
its triangle's exposed fraction.

Drag and lift per submerged element (the seed paper's model): with w = v_point − u_water the element's
velocity through the water and α the angle between its outward normal n and w,

    F_drag = −½·ρ·C_drag·dA·|w|²·ŵ,   C_drag = a·cos α + b on faces moving into the water (cos α > 0),
                                      C_drag = b (skin friction only) on lee faces,
    F_lift = ½·ρ·C_lift·dA·|w|²·l̂,    C_lift = c·sin 2α on front faces, l̂ = −(n − cos α·ŵ)/|…|.

Each element's drag opposes its own w and lift is normal to it, so their power is ≤ 0: drag never adds
energy. Forces act at the element, so they give torque about the centre of mass.

Implicit drag: callback forces get no implicit treatment from MuJoCo's integrators, so a stiff drag
written explicitly diverges (a light foam block at 10 ms) where the same joint damping stays stable. Each
body's velocity-dependent wrench W (drag and lift) is therefore passed through one backward-Euler step of
its own damping: with D = Σ_i 2·k_i·|w_i|·J_iᵀJ_i (J_i the point's Jacobian) and M the body's rigid plus
added inertia,

    W_applied = M·(M + h·D)⁻¹·W,

the force that implicit damping would apply (as MuJoCo treats joint damping), h the time step. The tangent
damping of a point's F_i = −k_i·|w_i|·w_i is k_i·|w_i|·(I + ŵ_i·ŵ_iᵀ); D takes 2·k_i·|w_i|·I instead, exact
along the flow and twice the tangent across it (an upper bound: D_tangent ≤ D ≤ 2·D_tangent), so that the
points sum ten moments of k·|w| over their lever arms rather than the 21 entries of a 6×6 matrix. It equals W
as h·D/M → 0 and, for any h, can slow the body relative to the water but never reverse it. M is the inertia of
the rigid body the floating body belongs to (itself and the bodies welded to it); for a segment of an
articulated body it is that segment's, which takes away more of a light segment's drag than the whole tree's
inertia would.

Added mass: that of the body in unbounded fluid, from its potential flow at load (``potential``: Lamb's
for a body that is an ellipsoid, a source panel method otherwise). It is scaled by the submerged volume
fraction (at a rigid free surface a half-submerged body keeps half its deep added mass: the high-frequency
limit). The body carries it as extra inertia at the point where its couplings are least
(``potential.carried_added_mass``; 1.4 m above the COM of the ballasted spar buoy): Jᵀ·M_a·J, couplings
between dofs included, goes into the mass matrix inside the callback, which also refactors it, so it acts
implicitly; and the velocity-product terms of that inertia
(Kirchhoff's equations: the Munk moment v×M_t·v, the gyroscopic ω×M_r·ω, the centripetal accelerations of
a chain's links) are applied as a force (``added_mass_bias``). Without them a mass matrix that turns with the
body is not conservative: a tumbling ellipsoid gained 77% of its kinetic energy in 4 s, and a floating
three-link chain kept swinging.
In waves the water accelerates too: the Morison inertia term M_a·a_water (Morison et al. 1950) is added as a
force, so that added mass resists the acceleration relative to the water. The water's motion that the added
mass answers is the hull's average, not the COM's, as a hull as long as the wave spans crests and troughs that
cancel: a_water is the average over the volume under the water surface, which linear theory gives from the
wave part of the pressure force (F_wave/(ρ·V_η), so the term is the Froude–Krylov force scaled by the
added-mass coefficients), plus, at the centre of buoyancy, the part of the water's acceleration that its
pressure field does not give (second order, and what the FFT sea's interpolation between depth layers
leaves); and the water velocity in v_rel is the average over the wet surface. As the
body enters the water its added mass grows; the momentum that mass takes, −ḟ·M_a·v_rel (von Kármán 1929,
water entry), is applied too, so a growing mass matrix never adds kinetic energy; ḟ is the rate at which the
wet surface sweeps through the water. It is a damping, ḟ·M_a, and goes through the same backward-Euler step as
the drag, so it can slow an entry but not reverse it.

Wave-radiation damping: a hull that heaves, pitches or rolls makes waves, which carry its energy away. Each of
those three modes is damped, on its velocity relative to the water (the relative-motion hypothesis of strip
theory, Gerritsma & Beukelman 1967), by the Haskind relation at the mode's natural frequency (Newman 1977,
*Marine Hydrodynamics*, §6.18: B = k/(8πρg·c_g)·∫|X(θ)|² dθ), X the Froude–Krylov exciting force of the
equivalent wall-sided box of the current waterplane (``haskind_damping``). The waterplane is the plane's exact
section of the hull, summed by Green's theorem over the waterline segments of the clipped triangles
(``submerged_cone``, ``waterline_moments``). The damping goes through the backward-Euler step with the drag.
It is that of the natural frequency at every frequency: a time-domain model would convolve the motion's history with a
retardation function (Cummins 1962), which a stateless step cannot.
"""

from __future__ import annotations

import warp as wp

from mjfloat.ocean import (query_clock, snapshot_span, water_acceleration_at, water_and_head_at,
                           water_and_head_finite, water_and_wave_head)
from mjfloat.sampling import step_key, stratum_uniforms, stream_seed, surface_point
from mjfloat.types import OceanData, finite, finite3, finite_time, position_ok

CPU_COMPILER_FLAGS = ("-march=native -mllvm=-inline-threshold=30000 -mllvm=-inline-cold-callsite-threshold=10000"
                      " -mllvm=-slp-recursion-max-depth=4 -ffp-contract=fast -freciprocal-math -fno-signed-zeros")
"""Clang flags of this module's CPU kernels: Warp's defaults with the inlining thresholds raised 3×. Under
Warp's (9000), the point kernel's ocean query stopped being inlined once the head's second-order correction
was added: 89 against 53 µs for a calm-water body at 1000 points, 244 against 208 µs on the FFT sea.
Fused multiply-adds (as NVCC emits by default) and reciprocals in place of divisions: the fleet's triangle
kernel 201 → 173 µs, its point kernel 1501 → 1459 µs (fastest of four alternating runs each). NaN and
infinity keep their IEEE meaning (no finite-math), which the state checks need; reassociation, a further 5%,
is left out, since the triangle and head sums are ordered to keep float32's cancellation small."""

# unrolled 6×6 loops stay in registers
wp.set_module_options({"enable_backward": False, "max_unroll": 64, "cpu_compiler_flags": CPU_COMPILER_FLAGS})

acc_t = wp.types.vector(length=29, dtype=float)
"""Per-lane sums of the random points: pressure force (0:3) and torque (3:6), drag and lift force (6:9) and
torque (9:12), the moments of the drag damping rates s = k·|w| (kg/s) over the lever arms r: Σs (12),
Σs·r (13:16) and the upper triangle of Σs·r·rᵀ, xx xy xz yy yz zz (16:22); the water velocity over the wet
exposed area, Σu·dA (22:25, m³/s) and Σ dA (25, m²); the wave-minus-plane part of the volume under the water
surface, Σ −n_z·((η − z)⁺ − (η_p − z)⁺)·dA (26, m³; summed in a form of equal sum, see the kernel); and the rate
at which the wet exposed surface sweeps through the water, Σ w·n·dA (27, m³/s; w the point's velocity relative
to the water) less its control variate, the same with the water at the COM over the surface under the plane;
and the vertical water velocity over the wet exposed surface weighted by its normal's z, Σ u_z·n_z·dA (28, m³/s:
the water's heave as the hull's bottom feels it)."""

DAMPING_BASE = 12
damping_t = wp.types.vector(length=10, dtype=float)
"""One point's damping moments, the ``acc_t`` entries DAMPING_BASE to DAMPING_BASE + 10 (``damping_moments``)."""
WATER_FLUX_BASE = 22
WET_AREA = 25
VOLUME_CORRECTION = 26
SWEPT_RATE = 27
HEAVE_WATER_FLUX = 28

POINT_KERNEL_MAX_REGISTERS = 128
"""Register cap of the random-point kernel on CUDA. Uncapped it takes 164 per lane, so fewer warps hide its
grid-read latency; capped at 128 (144 B spilled) the hydro stage at 8192 worlds × 1000 points ran 8% faster
on an H100, and caps of 96 and 80 were slower again (``benchmarks/profile_gpu.py --sweep caps``)."""

wet_sums_t = wp.types.vector(length=16, dtype=float)
"""Of the body's surface under the water plane (world frame, about the COM): submerged volume (0), its first
moment from the apex (1:4), ∫n dA of the wet surface (4:7) and ∫r × n dA (7:10); and of its waterplane (the
plane's section of the body) seen from above, relative to the apex in world x and y: area (10, m²), first
moments ∫x dA, ∫y dA (11:13, m³) and second moments ∫x² dA, ∫xy dA, ∫y² dA (13:16, m⁴)."""

LID_BASE = 10

lid_t = wp.types.vector(length=6, dtype=float)
"""Waterplane moments (``wet_sums_t`` 10:16) of one waterline segment."""

FD_STEP = 0.05
"""Half-step of the central differences of the pressure head (``pressure_acceleration``), m: short against the
FFT sea's 1 m cells and any Gerstner wave, long enough for float32 heads at 100 m depth."""

FLAG_NAN_STATE = 1
"""World flag bit: a floating body's state was not finite, or its centre of mass beyond ±``POSITION_LIMIT``;
its hydro wrench was set to zero."""
FLAG_NAN_FORCE = 2
"""World flag bit: the hydro wrench came out non-finite (e.g. absurd speeds); it was set to zero."""
FLAG_CALLBACK_FAILED = 4
"""Flag bit of the CPU hook: its evaluation raised (the callback warns with the error, once per new one), so it
added no force, and its wrench and submerged fractions read zero."""


# ----------------------------------------------------------------------------------------------------------
# Device: per-element forces
# ----------------------------------------------------------------------------------------------------------


wet_t = wp.types.vector(length=8, dtype=float)
"""Of a wet part of a triangle, relative to an apex: cone volume, its first moment (3), wet area, its first
moment (3)."""


@wp.func
def _cone_moments(a: wp.vec3, b: wp.vec3, c: wp.vec3) -> wet_t:
  """The tetrahedron from the origin to triangle abc, V = a·(b × c)/6 and V·(a+b+c)/4, and the triangle's
  area A and A·(a+b+c)/3."""
  v = wp.dot(a, wp.cross(b, c)) / 6.0
  m = (a + b + c) * (v / 4.0)
  area = 0.5 * wp.length(wp.cross(b - a, c - a))
  ma = (a + b + c) * (area / 3.0)
  return wet_t(v, m[0], m[1], m[2], area, ma[0], ma[1], ma[2])


@wp.func
def _edge_zero(pa: wp.vec3, pb: wp.vec3, ha: float, hb: float) -> wp.vec3:
  return pa + (pb - pa) * (ha / (ha - hb))


@wp.func
def waterline_moments(start: wp.vec3, end: wp.vec3, ex: wp.vec3, ey: wp.vec3) -> lid_t:
  """``lid_t`` of a waterline segment start → end, taken in the waterplane's own sense (counter-clockwise seen
  from above the water), so that the segments of a closed outward surface close the waterplane and Green's
  theorem sums its moments exactly: A = ½∮(u dv − v du), ∫u dA = ⅙∮…, ∫u² dA = ¹⁄₁₂∮… (the polygon-moment
  formulas, e.g. Steger 1996, *On the calculation of arbitrary moments of polygons*). (u, v) = (ex·p, ey·p):
  world x and y of the points, relative to the apex."""
  u0 = wp.dot(ex, start)
  v0 = wp.dot(ey, start)
  u1 = wp.dot(ex, end)
  v1 = wp.dot(ey, end)
  cross = u0 * v1 - u1 * v0
  return lid_t(cross / 2.0, cross * (u0 + u1) / 6.0, cross * (v0 + v1) / 6.0,
               cross * (u0 * u0 + u0 * u1 + u1 * u1) / 12.0,
               cross * (2.0 * u0 * v0 + u0 * v1 + u1 * v0 + 2.0 * u1 * v1) / 24.0,
               cross * (v0 * v0 + v0 * v1 + v1 * v1) / 12.0)


@wp.func
def submerged_cone(p0: wp.vec3, p1: wp.vec3, p2: wp.vec3, h0: float, h1: float, h2: float, ex: wp.vec3,
                   ey: wp.vec3):
  """``wet_t`` of the part of triangle p0p1p2 where the linear depth h is positive, with the cone from the
  origin, and the ``lid_t`` (``waterline_moments``) of the waterline where h = 0 crosses it (zero if it does
  not). With the origin on the water plane, the cones of a closed surface sum to the submerged volume and
  its moment: the waterplane cap lies in a plane through the apex and adds nothing. The waterline segment is
  the edge the wet part shares with the waterplane, run the other way round."""
  n_wet = int(h0 > 0.0) + int(h1 > 0.0) + int(h2 > 0.0)
  if n_wet == 0:
    return wet_t(), lid_t()
  if n_wet == 3:
    return _cone_moments(p0, p1, p2), lid_t()
  # Rotate (keeping orientation) so that vertex a is the odd one out.
  a, b, c = p0, p1, p2
  ha, hb, hc = h0, h1, h2
  odd_wet = n_wet == 1
  if (h1 > 0.0) == odd_wet and (h0 > 0.0) != odd_wet:
    a, b, c = p1, p2, p0
    ha, hb, hc = h1, h2, h0
  elif (h2 > 0.0) == odd_wet and (h0 > 0.0) != odd_wet:
    a, b, c = p2, p0, p1
    ha, hb, hc = h2, h0, h1
  qb = _edge_zero(a, b, ha, hb)
  qc = _edge_zero(a, c, ha, hc)
  if odd_wet:  # the wet part a→qb→qc runs qb→qc along the waterline
    return _cone_moments(a, qb, qc), waterline_moments(qc, qb, ex, ey)
  return _cone_moments(b, c, qc) + _cone_moments(b, qc, qb), waterline_moments(qb, qc, ex, ey)


@wp.func
def drag_lift(n: wp.vec3, w: wp.vec3, area: float, rho: float, drag_a: float, drag_b: float, lift_c: float):
  """Drag plus lift on one submerged element (N); its drag coefficient k (kg/m) in F_drag = −k·|w|·w; the
  speed |w| (m/s) and direction ŵ of w. See the module docstring for the model. The lift direction
  −(n − cos α·ŵ) has length sin α (n and ŵ are unit vectors), so ½ρ·A·|w|²·c·sin 2α along it is
  −(n − cos α·ŵ)·ρ·A·|w|²·c·cos α, with no square root or division."""
  speed2 = wp.dot(w, w)
  if speed2 <= 1e-20:
    return wp.vec3(0.0), 0.0, 0.0, wp.vec3(0.0)
  speed = wp.sqrt(speed2)
  what = w * (1.0 / speed)
  cos_a = wp.dot(n, what)
  half_rho_area = 0.5 * rho * area
  if cos_a <= 0.0:
    k_lee = half_rho_area * drag_b
    return w * (-k_lee * speed), k_lee, speed, what
  k = half_rho_area * (drag_a * cos_a + drag_b)
  force = w * (-k * speed) - (n - what * cos_a) * (half_rho_area * speed2 * lift_c * 2.0 * cos_a)
  return force, k, speed, what


@wp.func
def damping_moments(r: wp.vec3, s: float) -> damping_t:
  """A point's share of the damping moments Σs, Σs·r, Σs·r·rᵀ (upper triangle), for its damping rate
  s = k·|w| (kg/s) at lever r (m). Returned apart, and added into the running sums by the caller: a function
  taking and returning the whole ``acc_t`` copied its 29 sums twice a point on the CPU (that statement held 6%
  of the point kernel's samples by ``profile_cpu.py --lines``; returned apart, the kernel ran 1–5% faster)."""
  sr = r * s
  return damping_t(s, sr[0], sr[1], sr[2], sr[0] * r[0], sr[0] * r[1], sr[0] * r[2], sr[1] * r[1], sr[1] * r[2],
                   sr[2] * r[2])


@wp.func
def damping_matrix(total: acc_t) -> wp.spatial_matrix:
  """D = 2·Σ s·JᵀJ (kg/s, kg·m/s, kg·m²/s) from the moments of ``damping_moments``. J maps the twist
  (v, ω) to the point velocity v + ω × r, so JᵀJ = [[I, −[r]×], [[r]×, |r|²I − r·rᵀ]]."""
  b = DAMPING_BASE
  s = total[b]
  x = total[b + 1]
  y = total[b + 2]
  z = total[b + 3]
  xx = total[b + 4]
  xy = total[b + 5]
  xz = total[b + 6]
  yy = total[b + 7]
  yz = total[b + 8]
  zz = total[b + 9]
  return wp.spatial_matrix(
    s, 0.0, 0.0, 0.0, z, -y,
    0.0, s, 0.0, -z, 0.0, x,
    0.0, 0.0, s, y, -x, 0.0,
    0.0, -z, y, yy + zz, -xy, -xz,
    z, 0.0, -x, -xy, xx + zz, -yz,
    -y, x, 0.0, -xz, -yz, xx + yy) * 2.0


@wp.func
def implicit_drag_wrench(total: acc_t, w: wp.spatial_vector, mass: wp.mat33, coupling: wp.mat33, inertia: wp.mat33,
                         dt: float, use_drag: int, extra_t: wp.mat33, extra_r: wp.mat33):
  """M·(M + h·D)⁻¹·W by a 6×6 Cholesky solve; M = [[mass, coupling], [couplingᵀ, inertia]] about the COM
  (twist order (v, ω)), D the points' drag damping (if ``use_drag``) plus the damping blocks
  diag(extra_t, extra_r)."""
  a = wp.spatial_matrix()
  if use_drag != 0:
    a = damping_matrix(total) * dt
  for i in range(3):
    for j in range(3):
      a[i, j] += mass[i, j] + dt * extra_t[i, j]
      a[i + 3, j + 3] += inertia[i, j] + dt * extra_r[i, j]
      a[i, j + 3] += coupling[i, j]
      a[i + 3, j] += coupling[j, i]
  # Cholesky A = L·Lᵀ in place (lower triangle), then two triangular solves.
  for j in range(6):
    d = a[j, j]
    for k in range(j):
      d -= a[j, k] * a[j, k]
    if d <= 0.0:
      return w  # not positive definite (no inertia): leave the wrench explicit
    a[j, j] = wp.sqrt(d)
    for i in range(j + 1, 6):
      v = a[i, j]
      for k in range(j):
        v -= a[i, k] * a[j, k]
      a[i, j] = v / a[j, j]
  x = w
  for i in range(6):
    v = x[i]
    for k in range(i):
      v -= a[i, k] * x[k]
    x[i] = v / a[i, i]
  for ii in range(6):
    i = 5 - ii
    v = x[i]
    for k in range(i + 1, 6):
      v -= a[k, i] * x[k]
    x[i] = v / a[i, i]
  top = wp.spatial_top(x)
  bottom = wp.spatial_bottom(x)
  return wp.spatial_vector(mass * top + coupling * bottom, wp.transpose(coupling) * top + inertia * bottom)


# ----------------------------------------------------------------------------------------------------------
# Device: kernels
# ----------------------------------------------------------------------------------------------------------


@wp.func
def vertical_gravity(gravity_in: wp.array(dtype=wp.vec3), world: int) -> float:
  """The model's gravity along -z for this world, m/s² (MuJoCo's opt.gravity, read every step so that a
  changed or per-world gravity holds; zero where gravity is disabled or points up)."""
  return wp.max(-gravity_in[world % gravity_in.shape[0]][2], 0.0)


@wp.func
def _wave_head(ocean: OceanData, p: wp.vec3, t: wp.float64) -> float:
  """The wave part of the pressure head at p, m (``water_and_wave_head``); NaN for a non-finite p or t."""
  if not (finite3(p) and finite_time(t)):
    return wp.nan
  blended, slots, value, rate = query_clock(ocean, t)
  water, _ = water_and_wave_head(ocean, p, t, blended, slots, value, rate, wp.vec2(0.0), False)
  return water[4]


@wp.func
def pressure_acceleration(ocean: OceanData, p: wp.vec3, t: wp.float64, g: float) -> wp.vec3:
  """The water acceleration at p (m/s²) that the pressure field gives, −∇p/ρ − g·ẑ = −g·(∇h + ẑ) = −g·∇h_w,
  h = h_w + level − z the pressure head and h_w its wave part (``water_and_wave_head``), by central
  differences over ``FD_STEP``. Of h_w alone: differences of h, a depth long, carried float32's round-off of
  the depth over the step, which the added mass of a neutrally buoyant box turned into 0.16% of its
  buoyancy at 2 km and 0.6% at 5 km (it sank or rose 2–5 m in 30 s)."""
  dx = wp.vec3(FD_STEP, 0.0, 0.0)
  dy = wp.vec3(0.0, FD_STEP, 0.0)
  dz = wp.vec3(0.0, 0.0, FD_STEP)
  gradient = wp.vec3(_wave_head(ocean, p + dx, t) - _wave_head(ocean, p - dx, t),
                     _wave_head(ocean, p + dy, t) - _wave_head(ocean, p - dy, t),
                     _wave_head(ocean, p + dz, t) - _wave_head(ocean, p - dz, t))
  return -gradient * (g / (2.0 * FD_STEP))


PLANE_TURN_STEP = 0.01
"""Half-step δ of the central difference in time that gives the water plane's turning rate, s: short against
any wave period (an error of (ω·δ)²/6, 6e-4 at 1 s). On the FFT sea the difference is cut to the snapshot
pair of the query (``ocean.snapshot_span``): a step past it had read NaN water for an ``ocean_dt`` under
0.01 s, and every body took no force."""


@wp.func
def _plane_slopes(ocean: OceanData, p: wp.vec3, r: float, t: wp.float64, linear_pressure: int) -> wp.vec2:
  """∂/∂x, ∂/∂y of the water plane at p (``water_plane_kernel``), by central differences over r (m)."""
  east = water_and_head_at(ocean, p + wp.vec3(r, 0.0, 0.0), t)
  west = water_and_head_at(ocean, p - wp.vec3(r, 0.0, 0.0), t)
  north = water_and_head_at(ocean, p + wp.vec3(0.0, r, 0.0), t)
  south = water_and_head_at(ocean, p - wp.vec3(0.0, r, 0.0), t)
  if linear_pressure != 0:  # the heads at one depth: their differences are the pressure surface's
    return wp.vec2(east[4] - west[4], north[4] - south[4]) / (2.0 * r)
  return wp.vec2(east[0] - west[0], north[0] - south[0]) / (2.0 * r)


@wp.kernel
def water_plane_kernel(
  # Model:
  hbody_body: wp.array(dtype=int),
  hbody_reach: wp.array(dtype=float),
  world_offset: wp.array(dtype=wp.vec2),
  ocean: OceanData,
  linear_pressure: int,
  plane_turn: int,
  # Data in:
  ocean_time_in: wp.array(dtype=wp.float64),
  xipos_in: wp.array2d(dtype=wp.vec3),
  # Data out:
  plane_out: wp.array2d(dtype=wp.vec3),
  water_vel_out: wp.array2d(dtype=wp.vec3),
  water_spin_out: wp.array2d(dtype=wp.vec3),
):
  """The plane fitted to the water's pressure at each body: (height at the COM, ∂/∂x, ∂/∂y by central
  differences over the body's horizontal reach), of the surface whose hydrostatic pressure at the COM's
  depth is the water's there, z_c + h(x, z_c) (``linear_pressure``; the water surface itself if the COM is
  above it, and for the seed paper's hydrostatic pressure); the water's velocity at the COM; and the rate at
  which that plane turns, rad/s, ω = (∂s_y/∂t, −∂s_x/∂t, 0) of its slopes s (by central differences over
  ``PLANE_TURN_STEP``; only if ``plane_turn``, as the radiation damping alone reads it), so that a body riding
  the plane turns with the water. A deep body's plane is thus the mean level, tilted and raised by what its
  waves still press there."""
  world, hb = wp.tid()
  com = xipos_in[world, hbody_body[hb]]
  off = world_offset[world % world_offset.shape[0]]
  t = ocean_time_in[world % ocean_time_in.shape[0]]
  p = wp.vec3(com[0] + off[0], com[1] + off[1], com[2])
  r = hbody_reach[hb]
  centre = water_and_head_at(ocean, p, t)
  slopes = _plane_slopes(ocean, p, r, t, linear_pressure)
  height = centre[0]
  if linear_pressure != 0:
    height = p[2] + centre[4]
  plane_out[world, hb] = wp.vec3(height, slopes[0], slopes[1])
  water_vel_out[world, hb] = wp.vec3(centre[1], centre[2], centre[3])
  if plane_turn == 0:
    return
  span = snapshot_span(ocean)  # the FFT sea's differences stay within its snapshot pair (ocean_dt < 2δ)
  t_later = wp.min(t + wp.float64(PLANE_TURN_STEP), span[1])
  t_earlier = wp.max(t - wp.float64(PLANE_TURN_STEP), span[0])
  if t_later <= t_earlier:  # a query past its pair (stale): its water is NaN or clamped, as at t itself
    t_later = t + wp.float64(PLANE_TURN_STEP)
    t_earlier = t - wp.float64(PLANE_TURN_STEP)
  later = _plane_slopes(ocean, p, r, t_later, linear_pressure)
  earlier = _plane_slopes(ocean, p, r, t_earlier, linear_pressure)
  rate = (later - earlier) / float(t_later - t_earlier)
  water_spin_out[world, hb] = wp.vec3(rate[1], -rate[0], 0.0)


@wp.func
def _body_state_ok(rot: wp.mat33, com: wp.vec3, plane: wp.vec3) -> bool:
  ok = position_ok(com) and finite3(plane)
  for i in range(3):
    ok = ok and finite3(rot[i])
  return ok


@wp.func
def _body_state(world: int, hb: int, hbody_body: wp.array(dtype=int), body_rootid: wp.array(dtype=int),
                xmat_in: wp.array2d(dtype=wp.mat33), xipos_in: wp.array2d(dtype=wp.vec3),
                subtree_com_in: wp.array2d(dtype=wp.vec3), cvel_in: wp.array2d(dtype=wp.spatial_vector),
                plane_in: wp.array2d(dtype=wp.vec3)):
  """A floating body's state: (body, orientation, COM m, angular rad/s and linear m/s velocity, its root's
  subtree COM m, fitted water plane, whether all of it is finite)."""
  body = hbody_body[hb]
  rot = xmat_in[world, body]
  com = xipos_in[world, body]
  vel = cvel_in[world, body]
  ang = wp.spatial_top(vel)
  lin = wp.spatial_bottom(vel)
  root_com = subtree_com_in[world, body_rootid[body]]
  plane = plane_in[world, hb]
  ok = _body_state_ok(rot, com, plane) and finite3(ang) and finite3(lin) and position_ok(root_com)
  return body, rot, com, ang, lin, root_com, plane, ok


CROSSED_STACK = wp.constant(256)
"""Capacity of the block's stack of clusters that the water plane crosses: at most 2·lanes are held at once
(a round pushes one per lane, and a full round of lanes is popped whenever one is there)."""


@wp.func
def _wet_sums(vol: float, moment: wp.vec3, n_area: wp.vec3, rn_area: wp.vec3) -> wet_sums_t:
  return wet_sums_t(vol, moment[0], moment[1], moment[2], n_area[0], n_area[1], n_area[2], rn_area[0],
                    rn_area[1], rn_area[2], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@wp.func
def _lid_sums(lid: lid_t) -> wet_sums_t:
  out = wet_sums_t()
  for k in range(6):
    out[LID_BASE + k] = lid[k]
  return out


@wp.func
def _crossed_cluster(span: wp.vec2i, cluster_tri: wp.array(dtype=int), tri_vert: wp.array(dtype=wp.mat33),
                     tri_normal: wp.array(dtype=wp.vec3), tri_cone: wp.array(dtype=wp.vec4),
                     tri_exposed: wp.array(dtype=float), apex_z: float, alpha: wp.vec3,
                     apex_body: wp.vec3, ex: wp.vec3, ey: wp.vec3) -> wet_sums_t:
  """``wet_sums_t`` (body frame, but the waterplane's in world x and y along ``ex``, ``ey``) of the cluster's
  triangles under the plane of depth h(v) = apex_z − α·v, triangle by triangle: whole cones for wholly wet
  ones, clipped ones and their waterline for those the plane crosses."""
  out = wet_sums_t()
  for k in range(span[0], span[1]):
    tri = cluster_tri[k]
    v = tri_vert[tri]
    h0 = apex_z - wp.dot(alpha, v[0])
    h1 = apex_z - wp.dot(alpha, v[1])
    h2 = apex_z - wp.dot(alpha, v[2])
    if h0 <= 0.0 and h1 <= 0.0 and h2 <= 0.0:
      continue
    n_body = tri_normal[tri]
    exposed = tri_exposed[tri]
    if h0 > 0.0 and h1 > 0.0 and h2 > 0.0:
      cone = tri_cone[tri]
      vol = cone[3] - wp.dot(apex_body, wp.vec3(cone[0], cone[1], cone[2]))
      centre = (v[0] + v[1] + v[2]) / 3.0
      area = 0.5 * wp.dot(n_body, wp.cross(v[1] - v[0], v[2] - v[0])) * exposed
      out += _wet_sums(vol, (centre - apex_body) * (0.75 * vol), n_body * area, wp.cross(centre, n_body) * area)
    else:
      part, lid = submerged_cone(v[0] - apex_body, v[1] - apex_body, v[2] - apex_body, h0, h1, h2, ex, ey)
      out += _wet_sums(part[0], wp.vec3(part[1], part[2], part[3]), n_body * (part[4] * exposed),
                       wp.cross(wp.vec3(part[5], part[6], part[7]) + apex_body * part[4], n_body) * exposed)
      out += _lid_sums(lid * exposed)
  return out


@wp.kernel
def submerged_volume_kernel(
  # Model:
  hbody_body: wp.array(dtype=int),
  hbody_reach: wp.array(dtype=float),
  hbody_cluster: wp.array(dtype=wp.vec2i),
  cluster_span: wp.array(dtype=wp.vec2i),
  cluster_tri: wp.array(dtype=int),
  cluster_centre: wp.array(dtype=wp.vec3),
  cluster_half: wp.array(dtype=wp.vec3),
  cluster_cone: wp.array(dtype=wp.vec4),
  cluster_cone_moment: wp.array(dtype=wp.vec3),
  cluster_cone_cross: wp.array(dtype=wp.mat33),
  cluster_wet_n: wp.array(dtype=wp.vec3),
  cluster_wet_rn: wp.array(dtype=wp.vec3),
  tri_vert: wp.array(dtype=wp.mat33),
  tri_normal: wp.array(dtype=wp.vec3),
  tri_cone: wp.array(dtype=wp.vec4),
  tri_exposed: wp.array(dtype=float),
  hbody_cell: wp.array(dtype=wp.vec2i),
  cell: wp.array(dtype=wp.vec4),
  cell_height: wp.array(dtype=float),
  # Data in:
  xmat_in: wp.array2d(dtype=wp.mat33),
  xipos_in: wp.array2d(dtype=wp.vec3),
  plane_in: wp.array2d(dtype=wp.vec3),
  # Data out:
  wet_out: wp.array2d(dtype=wet_sums_t),
):
  """One block per (world, floating body): the exact volume under the water plane and its moment, and the
  wet surface's ∫n dA and ∫r × n dA, over all triangles (a kernel of its own: the point kernel then holds
  fewer registers), reduced over the block's lanes with a tile sum."""
  world, hb, lane = wp.tid()
  lanes = wp.block_dim()
  body = hbody_body[hb]
  rot = xmat_in[world, body]
  com = xipos_in[world, body]
  plane = plane_in[world, hb]
  sums = wet_sums_t()
  crossed_clusters = wp.tile_stack(capacity=CROSSED_STACK, dtype=int)
  if _body_state_ok(rot, com, plane):  # the same in every lane of the block, as the stack needs
    # Submerged volume under the water plane and its moment, from the apex o on the plane above the COM.
    # Done in the body frame, with positions relative to the COM (the tables are stored so): the plane's
    # depth h(v) = apex_z − α·v is three dot products per triangle, and a fully wet triangle's cone,
    # V = (a·(b×c) − o·(a×b + b×c + c×a))/6, comes from its precomputed terms. A body wholly under the plane
    # has no lid, so its cones start from the COM instead: from a plane 10 km up, the o terms, each a depth
    # long, cancelled to float32's round-off only (volume 6e-5 off, and torques of 5.7 kN·m on a 4 kN box).
    plane_depth = plane[0] - com[2]
    rot_t = wp.transpose(rot)
    alpha = rot_t * wp.vec3(-plane[1], -plane[2], 1.0)
    apex = wp.vec3(0.0, 0.0, plane_depth)
    if plane_depth > 2.0 * wp.length(alpha) * hbody_reach[hb]:  # twice the reach: the COM may have moved
      apex = wp.vec3(0.0)
    apex_body = rot_t * apex
    # Also the wet surface's ∫n dA and ∫r × n dA, which give the rate of change of the submerged volume.
    wet_body = wet_sums_t()  # as wet_sums_t, in the body frame
    # Triangles in clusters (``hydro._add_clusters``): a cluster wholly above the plane adds nothing, one
    # wholly below adds its closed-form sums, and those the plane crosses go on a block-wide stack, so that
    # every lane then takes one of them (a lane would otherwise walk its crossed clusters while the warp's
    # other lanes idle).
    abs_alpha = wp.vec3(wp.abs(alpha[0]), wp.abs(alpha[1]), wp.abs(alpha[2]))
    cluster_range = hbody_cluster[hb]
    for base in range(cluster_range[0], cluster_range[1], lanes):  # the same trip count in every lane
      cl = base + lane
      crossed = False
      if cl < cluster_range[1]:
        depth_mid = plane_depth - wp.dot(alpha, cluster_centre[cl])
        depth_spread = wp.dot(abs_alpha, cluster_half[cl])
        if depth_mid - depth_spread > 0.0:
          cone = cluster_cone[cl]
          vol = cone[3] - wp.dot(apex_body, wp.vec3(cone[0], cone[1], cone[2]))
          moment = (cluster_cone_moment[cl] - cluster_cone_cross[cl] * apex_body - apex_body * vol) * 0.75
          wet_body += _wet_sums(vol, moment, cluster_wet_n[cl], cluster_wet_rn[cl])
        elif depth_mid + depth_spread > 0.0:
          crossed = True
      wp.tile_stack_push(crossed_clusters, cl, crossed)
      while wp.tile_stack_count(crossed_clusters) >= lanes:
        cl_crossed, slot = wp.tile_stack_pop(crossed_clusters)
        wet_body += _crossed_cluster(cluster_span[cl_crossed], cluster_tri, tri_vert, tri_normal, tri_cone,
                                     tri_exposed, plane_depth, alpha, apex_body, rot[0], rot[1])
    while wp.tile_stack_count(crossed_clusters) > 0:
      cl_crossed, slot = wp.tile_stack_pop(crossed_clusters)
      if slot >= 0:
        wet_body += _crossed_cluster(cluster_span[cl_crossed], cluster_tri, tri_vert, tri_normal, tri_cone,
                                     tri_exposed, plane_depth, alpha, apex_body, rot[0], rot[1])
    # Volume shared by geoms of the body was counted by each of their surfaces: take off the cells' wet
    # part, as a cell of height l whose centre lies at depth h is wet by clamp(h/l + ½, 0, 1).
    # Summed apart, then taken off once: many small terms off a large float32 sum would lose their low bits.
    cell_range = hbody_cell[hb]
    shared_volume = float(0.0)
    shared_moment = wp.vec3(0.0)
    for q in range(cell_range[0] + lane, cell_range[1], lanes):
      c = cell[q]
      r_cell = wp.vec3(c[0], c[1], c[2])
      wet = c[3] * wp.clamp((plane_depth - wp.dot(alpha, r_cell)) / cell_height[q] + 0.5, 0.0, 1.0)
      shared_volume += wet
      shared_moment += (r_cell - apex_body) * wet
    sums[0] = wet_body[0] - shared_volume
    # The moment about the apex on the plane, as ``body_wrench_kernel`` takes it, whichever apex the cones had.
    moment_world = rot * (wp.vec3(wet_body[1], wet_body[2], wet_body[3]) - shared_moment) + (
      apex - wp.vec3(0.0, 0.0, plane_depth)) * sums[0]
    wet_n = rot * wp.vec3(wet_body[4], wet_body[5], wet_body[6])
    wet_rn = rot * wp.vec3(wet_body[7], wet_body[8], wet_body[9])
    for k in range(3):
      sums[1 + k] = moment_world[k]
      sums[4 + k] = wet_n[k]
      sums[7 + k] = wet_rn[k]
    for k in range(6):
      sums[LID_BASE + k] = wet_body[LID_BASE + k]
  total = wp.tile_sum(wp.tile(sums, preserve_type=True))[0]
  if lane == 0:
    wet_out[world, hb] = total


@wp.kernel(cuda_max_registers=POINT_KERNEL_MAX_REGISTERS)
def point_forces_kernel(
  # Model:
  hbody_body: wp.array(dtype=int),
  hbody_slot: wp.array(dtype=wp.vec2i),
  body_rootid: wp.array(dtype=int),
  tri_vert: wp.array(dtype=wp.mat33),
  tri_normal: wp.array(dtype=wp.vec3),
  tri_cdf: wp.array(dtype=wp.vec3),
  tri_exposed: wp.array(dtype=float),
  slot_stratum: wp.array(dtype=wp.vec2i),
  slot_tris: wp.array(dtype=wp.vec2i),
  stratum_share: wp.array(dtype=wp.vec2),
  world_offset: wp.array(dtype=wp.vec2),
  ocean: OceanData,
  rho: float,
  gravity_in: wp.array(dtype=wp.vec3),
  drag_a: float,
  drag_b: float,
  lift_c: float,
  linear_pressure: int,
  seed: int,
  world_base: int,
  timestep_in: wp.array(dtype=float),
  # Data in:
  ocean_time_in: wp.array(dtype=wp.float64),
  xmat_in: wp.array2d(dtype=wp.mat33),
  xipos_in: wp.array2d(dtype=wp.vec3),
  subtree_com_in: wp.array2d(dtype=wp.vec3),
  cvel_in: wp.array2d(dtype=wp.spatial_vector),
  plane_in: wp.array2d(dtype=wp.vec3),
  water_vel_in: wp.array2d(dtype=wp.vec3),
  # Data out:
  point_out: wp.array2d(dtype=acc_t),
):
  """One block per (world, floating body): the random-point estimate of the wave-minus-plane pressure, drag
  and lift, and the drag damping, reduced over the block's lanes with a tile sum (``acc_t``)."""
  world, hb, lane = wp.tid()
  lanes = wp.block_dim()
  body, rot, com, ang, lin, root_com, plane, ok = _body_state(world, hb, hbody_body, body_rootid, xmat_in,
                                                              xipos_in, subtree_com_in, cvel_in, plane_in)
  off = world_offset[world % world_offset.shape[0]]
  t_ocean = ocean_time_in[world % ocean_time_in.shape[0]]
  dt = timestep_in[world % timestep_in.shape[0]]
  rho_g = rho * vertical_gravity(gravity_in, world)
  water_com = water_vel_in[world, hb]
  com_under_plane = plane[0] > com[2]
  acc = acc_t()  # stays zero for a world whose state is not finite: body_wrench_kernel flags it

  if ok and not finite_time(t_ocean):
    acc[0] = wp.nan  # checked here for all points (``water_and_head_finite``): body_wrench_kernel flags the force
  elif ok:
    # Random points: the wave-minus-plane pressure, drag and lift.
    slot_range = hbody_slot[hb]
    stream = stream_seed(seed, world + world_base, step_key(t_ocean, dt))
    blended, slots, value, rate = query_clock(ocean, t_ocean)  # one clock for all points of the world
    label_offset = wp.vec2(0.0)  # a lane's points come in strata of one triangle: each search starts from the last
    stratum = int(-1)  # and stratum by stratum: each stratum's uniforms are drawn once
    uniforms = wp.vec2(0.0)
    for slot in range(slot_range[0] + lane, slot_range[1], lanes):
      stratum_rank = slot_stratum[slot]
      if stratum_rank[0] != stratum:
        stratum = stratum_rank[0]
        uniforms = stratum_uniforms(stream, stratum)
      tri, r_body, area = surface_point(tri_vert, tri_cdf, slot_tris, stratum_share, slot, stratum_rank, uniforms)
      r = rot * r_body
      n = rot * tri_normal[tri]
      p = com + r
      water, label_offset = water_and_head_finite(ocean, wp.vec3(p[0] + off[0], p[1] + off[1], p[2]), t_ocean,
                                                  blended, slots, value, rate, label_offset, False)
      depth = water[0] - p[2]
      head = depth
      if linear_pressure != 0:
        head = water[4]
      depth_plane = plane[0] + plane[1] * r[0] + plane[2] * r[1] - p[2]
      dp = wp.max(head, 0.0) - wp.max(depth_plane, 0.0)
      f = n * (-rho_g * dp * area)
      tq = wp.cross(r, f)
      for k in range(3):
        acc[k] += f[k]
        acc[3 + k] += tq[k]
      # Of the two forms equal in sum, −n_z·((η − z)⁺ − (η_p − z)⁺) and −n_z·((z − η)⁺ − (z − η_p)⁺) (they differ
      # by −n_z·(η − η_p), which integrates to zero over a closed surface), the one that is zero where most of
      # the body is: under both surfaces for a body whose COM is under the plane, above both otherwise.
      if com_under_plane:
        acc[VOLUME_CORRECTION] -= n[2] * (wp.max(-depth, 0.0) - wp.max(-depth_plane, 0.0)) * area
      else:
        acc[VOLUME_CORRECTION] -= n[2] * (wp.max(depth, 0.0) - wp.max(depth_plane, 0.0)) * area
      exposed_area = area * tri_exposed[tri]  # none inside another geom
      v_point = lin + wp.cross(ang, p - root_com)
      if depth_plane > 0.0:  # the swept rate's control variate: the COM's water under the plane, exact there
        acc[SWEPT_RATE] -= wp.dot(v_point - water_com, n) * exposed_area
      if depth > 0.0:
        u_water = wp.vec3(water[1], water[2], water[3])
        w = v_point - u_water
        fd, k_drag, speed, what = drag_lift(n, w, exposed_area, rho, drag_a, drag_b, lift_c)
        td = wp.cross(r, fd)
        for k in range(3):
          acc[6 + k] += fd[k]
          acc[9 + k] += td[k]
          acc[WATER_FLUX_BASE + k] += u_water[k] * exposed_area
        acc[WET_AREA] += exposed_area
        acc[HEAVE_WATER_FLUX] += u_water[2] * n[2] * exposed_area
        acc[SWEPT_RATE] += wp.dot(w, n) * exposed_area
        damping = damping_moments(r, k_drag * speed)
        for k in range(10):
          acc[DAMPING_BASE + k] += damping[k]

  total = wp.tile_sum(wp.tile(acc, preserve_type=True))[0]
  if lane == 0:
    point_out[world, hb] = total


@wp.func
def _bias_acceleration(world: int, last_dof: int, dof_parentid: wp.array(dtype=int),
                       qvel_in: wp.array2d(dtype=float), cdof_dot_in: wp.array2d(dtype=wp.spatial_vector)):
  """The body's spatial acceleration at zero joint acceleration, Σ ċdof·q̇ over the dofs from its root
  (Featherstone 2008, *Rigid Body Dynamics Algorithms*, §5.3; MuJoCo's RNE), in the com-based frame
  (rad/s², m/s²); no gravity."""
  acc = wp.spatial_vector()
  dof = last_dof
  while dof >= 0:
    acc += cdof_dot_in[world, dof] * qvel_in[world, dof]
    dof = dof_parentid[dof]
  return acc


HASKIND_MIN_DIRECTIONS = 8
HASKIND_MAX_DIRECTIONS = 64
HASKIND_DIRECTIONS_PER_KL = 0.7
"""Wave directions over a quarter turn in the Haskind integral (midpoint rule; the equivalent box is
symmetric, so the integrand is smooth and periodic and the rule converges fast): the beam-sea lobe of a hull
kL long is 4π/(kL) wide, and 0.7·kL directions (8 to 64) keep ≥ 5 on it, up to kL ≈ 90."""


@wp.func
def _sinc(s: float) -> float:
  if wp.abs(s) < 1e-4:
    return 1.0 - s * s / 6.0
  return wp.sin(s) / s


@wp.func
def haskind_damping(mode: int, stiffness: float, inertia: float, rho: float, g: float, area: float, length: float,
                    beam: float, draft: float, buoyancy_height: float, com_height: float) -> float:
  """Wave-radiation damping (kg/s in heave, kg·m²/s in a rotation) of one mode at its natural frequency
  ω = √(C/I) (C N/m or N·m/rad, I kg or kg·m², added mass included), by the Haskind relation in deep water
  (Newman 1977, *Marine Hydrodynamics*, §6.18; c_g = g/(2ω)):

      B = k/(8π·ρ·g·c_g) · ∫₀^2π |X(θ)|² dθ = k²/(4π·ρ·g·ω) · ∫ |X(θ)|² dθ,   k = ω²/g,

  X(θ) the exciting force (moment) of a unit wave from θ, taken as its Froude–Krylov part on the equivalent
  wall-sided box: the waterplane's area A (m²) over a rectangle ``length`` × ``beam`` (m) of its principal
  second moments (L = √(12·I₁/A)), the draft d = V/A (m), the centre of buoyancy and the COM at
  ``buoyancy_height`` and ``com_height`` (m, relative to the waterplane). The wave pressure ρ·g·e^(kz)·e^(ik·x)
  integrated over that box's bottom and sides, in closed form per direction:

      heave:  X = ρ·g·A·e^(−kd)·S(q_x L/2)·S(q_y B/2),                        S(s) = sin s / s
      roll:   X = ρ·g·A·S(q_x L/2)·[−(B/2)·e^(−kd)·S′(s) + 2·Z·sin(s)/B],    s = q_y B/2,
              Z = ∫_−d^0 e^(kz)·(z·2z_B/(−d) − z_G) dz  (sides; pitch the same with x and y, L and B swapped).

  For a box this is its exact Froude–Krylov force; for any hull the low-frequency limits are the exact
  ones, X → ρ·g·A in heave and X → i·q·C in a rotation (q the wavenumber along the lever, C = ρ·g·(I + V·(z_B −
  z_G)) its hydrostatic stiffness), so that a small body's heave damping is ρ·ω³·A²/(2g). ``mode`` 0: heave;
  1: pitch (the rotation about the waterplane's minor axis, lever along its length); 2: roll. Zero where C ≤ 0 (no waterplane, or unstable)."""
  if stiffness <= 0.0 or inertia <= 0.0 or area <= 0.0 or g <= 0.0:
    return 0.0
  omega = wp.sqrt(stiffness / inertia)
  k = omega * omega / g
  decay = wp.exp(-k * draft)
  lever = beam  # the dimension a rotation's lever runs along, and the other one
  across = length
  if mode == 1:
    lever = length
    across = beam
  # Z of the sides, its z-moment scaled so that Z·A → V·(z_B − z_G) as k → 0 for any hull.
  kd = k * draft
  z0 = draft * (1.0 - kd * (0.5 - kd / 6.0))  # ∫ e^(kz) dz and ∫ z·e^(kz) dz over [−d, 0], by series where
  zz = draft * draft * (-0.5 + kd * (1.0 / 3.0 - kd / 8.0))  # the closed forms would cancel in float32
  if kd > 0.05:
    z0 = (1.0 - decay) / k
    zz = (draft * decay - z0) / k
  side = zz * (2.0 * buoyancy_height / (-draft)) - com_height * z0
  directions = wp.clamp(int(HASKIND_DIRECTIONS_PER_KL * k * length) + 1, HASKIND_MIN_DIRECTIONS,
                        HASKIND_MAX_DIRECTIONS)
  step = 0.5 * wp.pi / float(directions)
  # cos θ and sin θ at the midpoints by rotation, one complex product per direction.
  turn_cos = wp.cos(step)
  turn_sin = wp.sin(step)
  cos_t = wp.cos(0.5 * step)
  sin_t = wp.sin(0.5 * step)
  total = float(0.0)
  for j in range(directions):
    qx = k * cos_t
    qy = k * sin_t
    next_cos = cos_t * turn_cos - sin_t * turn_sin
    sin_t = sin_t * turn_cos + cos_t * turn_sin
    cos_t = next_cos
    x = float(0.0)
    if mode == 0:
      x = decay * _sinc(0.5 * qx * length) * _sinc(0.5 * qy * beam)
    else:
      q_lever = qy
      q_across = qx
      if mode == 1:
        q_lever = qx
        q_across = qy
      s = 0.5 * q_lever * lever
      slope = -s / 3.0 + s * s * s / 30.0  # d/ds (sin s / s), by series where the closed form cancels
      if wp.abs(s) >= 1e-2:
        slope = (wp.cos(s) - wp.sin(s) / s) / s
      # 2·Z·sin(s)/lever written as Z·q·S(s): finite for a waterplane with no width (a thin plate).
      x = _sinc(0.5 * q_across * across) * (-0.5 * lever * decay * slope + side * q_lever * _sinc(s))
    total += x * x
  # ∫₀^2π = 4·∫₀^(π/2) by the box's symmetry; |X|² = (ρ·g·A)²·x².
  integral = 4.0 * total * step * (rho * g * area) * (rho * g * area)
  return k * k / (4.0 * wp.pi * rho * g * omega) * integral


@wp.func
def radiation_damping(wet: wet_sums_t, volume: float, buoyancy_height: float, com_height: float, mass: float,
                      inertia: wp.mat33, rho: float, g: float):
  """The body's wave-radiation damping in heave, pitch and roll (``haskind_damping``), as world-frame blocks
  (translation kg/s, rotation kg·m²/s) about its COM: heave along z, the rotations about the principal axes of
  its waterplane (``wet_sums_t`` 10:16), each at its own natural frequency. Stiffness from the hydrostatics of
  the current waterplane: heave ρ·g·A, rotation ρ·g·(I_axis + V·(z_B − z_G)), I_axis the waterplane's second
  moment about that axis through its centroid; ``mass`` and ``inertia`` (kg, kg·m² about the COM) include the
  added mass; heights (m) relative to the waterplane. Surge, sway and yaw, which have no restoring, are left
  to drag."""
  area = wet[LID_BASE]
  if area <= 0.0 or volume <= 0.0:
    return wp.mat33(), wp.mat33()
  cx = wet[LID_BASE + 1] / area
  cy = wet[LID_BASE + 2] / area
  jxx = wp.max(wet[LID_BASE + 3] - area * cx * cx, 0.0)
  jxy = wet[LID_BASE + 4] - area * cx * cy
  jyy = wp.max(wet[LID_BASE + 5] - area * cy * cy, 0.0)
  mean = 0.5 * (jxx + jyy)
  half_diff = wp.sqrt(0.25 * (jxx - jyy) * (jxx - jyy) + jxy * jxy)
  moment_major = mean + half_diff
  moment_minor = wp.max(mean - half_diff, 0.0)
  phi = 0.5 * wp.atan2(2.0 * jxy, jxx - jyy)
  major = wp.vec3(wp.cos(phi), wp.sin(phi), 0.0)
  minor = wp.vec3(-wp.sin(phi), wp.cos(phi), 0.0)
  length = wp.sqrt(12.0 * moment_major / area)
  beam = wp.sqrt(12.0 * moment_minor / area)
  draft = volume / area
  rho_g = rho * g
  restoring = volume * (buoyancy_height - com_height)
  heave = haskind_damping(0, rho_g * area, mass, rho, g, area, length, beam, draft, buoyancy_height, com_height)
  pitch = haskind_damping(1, rho_g * (moment_major + restoring), wp.dot(minor, inertia * minor), rho, g, area,
                          length, beam, draft, buoyancy_height, com_height)
  roll = haskind_damping(2, rho_g * (moment_minor + restoring), wp.dot(major, inertia * major), rho, g, area,
                         length, beam, draft, buoyancy_height, com_height)
  z = wp.vec3(0.0, 0.0, 1.0)
  return wp.outer(z, z) * heave, wp.outer(minor, minor) * pitch + wp.outer(major, major) * roll


@wp.func
def _eigenvalues(m: wp.mat33):
  """Eigenvalues of a symmetric 3×3 matrix, smallest to largest."""
  _, e = wp.eig3(m)
  lo = wp.min(wp.min(e[0], e[1]), e[2])
  hi = wp.max(wp.max(e[0], e[1]), e[2])
  return lo, e[0] + e[1] + e[2] - lo - hi, hi


@wp.func
def added_mass_bias(am_t: wp.mat33, am_r: wp.mat33, spread: wp.vec4, mass: float, inertia: wp.mat33, dt: float,
                    ang: wp.vec3, v_centre: wp.vec3, arm: wp.vec3, v_water: wp.vec3, bias_acc: wp.spatial_vector):
  """Force (N) and torque (N·m) at the centre that carries the added mass, world frame, that move it at
  zero joint acceleration: the velocity-product terms of P = M_t·v_r and L = M_r·ω, with v_r the centre's
  velocity relative to the water (Kirchhoff's equations, Lamb 1932, *Hydrodynamics*, §124–126):

      F = M_t·a₀ + ω×P − M_t·(ω×v_r),    τ = M_r·α₀ + ω×L + v_r×P,

  with (α₀, a₀) the body's angular acceleration and the centre's acceleration at zero joint acceleration
  (a₀ = a′ + α₀×arm + ω×v, from the spatial acceleration a′ at the com-frame origin, ``arm`` the centre's
  offset from it). ``spread`` = (min, max) eigenvalues of M_t and of M_r scaled by the submerged fraction
  (kg, kg·m²), constant per body up to that fraction. The M_t·a and
  M_r·α terms of the joint accelerations go into the mass matrix as Jᵀ·M_a·J. Together they make the added
  mass an inertia the body carries, so it does no work of its own: its kinetic energy is conserved, where a
  mass matrix alone, without these terms, pumps energy into a tumbling body or a swinging chain.

  These terms exchange momentum between directions at rates set by how unequal the added mass is: the Munk
  moment turns an elongated body broadside at |v_r|·√(ΔM_t/I_min), ω×P − M_t·(ω×v_r) drives the light
  direction of a flat body at ΔM_t·|ω|/(m + M_t,min), and ω×M_r·ω tumbles it at ΔM_r·|ω|/√(I_min·I_mid), as
  Euler's equations do about the intermediate axis (ΔM the spread of the eigenvalues, m the body's mass kg,
  I its inertia with its added inertia kg·m²). Where an explicit step h cannot follow the fastest, λ
  (λ·h > ½: a box at 1e4 m/s, a 30 kg/m³ foam plate thrown in at 10 m/s and 8 rad/s), the terms are scaled
  by 1/(2λh), so that they stay stable where MuJoCo integrates them explicitly; at ordinary speeds they act
  in full (the boat model at 10 m/s and h = 5 ms: λ·h ≤ 0.04)."""
  alpha0 = wp.spatial_top(bias_acc)
  a0 = wp.spatial_bottom(bias_acc) + wp.cross(alpha0, arm) + wp.cross(ang, v_centre)
  v_rel = v_centre - v_water
  momentum = am_t * v_rel
  force = am_t * a0 + wp.cross(ang, momentum) - am_t * wp.cross(ang, v_rel)
  torque = am_r * alpha0 + wp.cross(ang, am_r * ang) + wp.cross(v_rel, momentum)
  mt_min = spread[0]
  mt_max = spread[1]
  mr_min = spread[2]
  mr_max = spread[3]
  i_min, i_mid, _ = _eigenvalues(inertia)
  i_min = wp.max(i_min, 1e-12)
  spin = wp.length(ang)
  rate = wp.max(wp.length(v_rel) * wp.sqrt(wp.max(mt_max - mt_min, 0.0) / i_min)
                + (mr_max - mr_min) * spin / wp.sqrt(i_min * wp.max(i_mid, i_min)),
                (mt_max - mt_min) * spin / wp.max(mass + mt_min, 1e-12))
  scale = wp.min(1.0, 0.5 / wp.max(rate * dt, 1e-12))
  return force * scale, torque * scale


@wp.kernel
def body_wrench_kernel(
  # Model:
  hbody_body: wp.array(dtype=int),
  hbody_volume: wp.array(dtype=float),
  hbody_added_trans: wp.array(dtype=wp.mat33),
  hbody_added_rot: wp.array(dtype=wp.mat33),
  hbody_added_centre: wp.array(dtype=wp.vec3),
  hbody_added_spread: wp.array(dtype=wp.vec4),
  body_rootid: wp.array(dtype=int),
  hbody_rigid_mass: wp.array(dtype=float),
  hbody_rigid_com: wp.array(dtype=wp.vec3),
  hbody_rigid_inertia: wp.array(dtype=wp.mat33),
  body_lastdof: wp.array(dtype=int),
  dof_parentid: wp.array(dtype=int),
  rho: float,
  gravity_in: wp.array(dtype=wp.vec3),
  implicit_drag: int,
  radiation: int,
  timestep_in: wp.array(dtype=float),
  world_offset: wp.array(dtype=wp.vec2),
  ocean: OceanData,
  # Data in:
  ocean_time_in: wp.array(dtype=wp.float64),
  xmat_in: wp.array2d(dtype=wp.mat33),
  xipos_in: wp.array2d(dtype=wp.vec3),
  ximat_in: wp.array2d(dtype=wp.mat33),
  subtree_com_in: wp.array2d(dtype=wp.vec3),
  cvel_in: wp.array2d(dtype=wp.spatial_vector),
  qvel_in: wp.array2d(dtype=float),
  cdof_dot_in: wp.array2d(dtype=wp.spatial_vector),
  plane_in: wp.array2d(dtype=wp.vec3),
  wet_in: wp.array2d(dtype=wet_sums_t),
  point_in: wp.array2d(dtype=acc_t),
  water_vel_in: wp.array2d(dtype=wp.vec3),
  water_spin_in: wp.array2d(dtype=wp.vec3),
  # Data out:
  wrench_out: wp.array2d(dtype=wp.spatial_vector),
  submerged_out: wp.array2d(dtype=float),
  added_trans_out: wp.array2d(dtype=wp.mat33),
  added_rot_out: wp.array2d(dtype=wp.mat33),
  added_centre_out: wp.array2d(dtype=wp.vec3),
  flag_out: wp.array(dtype=int),
):
  """One thread per (world, floating body): the wrench at the COM from the exact plane pressure
  (``submerged_volume_kernel``), the random points' sums (``point_forces_kernel``) through the implicit drag
  step, and the added-mass terms (a kernel of its own: one busy lane would hold a whole block)."""
  world, hb = wp.tid()
  body, rot, com, ang, lin, root_com, plane, ok = _body_state(world, hb, hbody_body, body_rootid, xmat_in,
                                                              xipos_in, subtree_com_in, cvel_in, plane_in)
  dt = timestep_in[world % timestep_in.shape[0]]
  g = vertical_gravity(gravity_in, world)
  rho_g = rho * g
  total = point_in[world, hb]

  if not ok:
    wrench_out[world, body] = wp.spatial_vector()
    submerged_out[world, hb] = 0.0
    added_trans_out[world, hb] = wp.mat33()
    added_rot_out[world, hb] = wp.mat33()
    added_centre_out[world, hb] = wp.vec3()
    wp.atomic_or(flag_out, world, FLAG_NAN_STATE)
    return

  wet = wet_in[world, hb]
  volume = wet[0]
  plane_force = wp.vec3(-plane[1], -plane[2], 1.0) * (rho_g * volume)
  buoyancy_centre = wp.vec3(0.0, 0.0, plane[0] - com[2])  # the apex
  if volume > 0.0:
    buoyancy_centre += wp.vec3(wet[1], wet[2], wet[3]) / volume
  frac = wp.clamp(volume / hbody_volume[hb], 0.0, 1.0)
  deep_t = rot * hbody_added_trans[hb] * wp.transpose(rot)  # fully submerged added mass, world frame
  deep_r = rot * hbody_added_rot[hb] * wp.transpose(rot)
  am_t = deep_t * frac
  am_r = deep_r * frac

  # The water's motion that the added mass answers is the hull's average, not the COM's: a hull as long as
  # the wave spans crests and troughs that cancel. The velocity is the average over the wet exposed surface.
  water_vel = water_vel_in[world, hb]
  if total[WET_AREA] > 0.0:
    flux = wp.vec3(total[WATER_FLUX_BASE], total[WATER_FLUX_BASE + 1], total[WATER_FLUX_BASE + 2])
    water_vel = flux / total[WET_AREA]
  # Water entry: the submerged volume grows at the rate the wet surface sweeps through the water,
  # V̇ = ∮ w·n dA over it (Reynolds transport: the water and a rigid motion are both divergence-free, so their
  # fluxes through the waterplane equal those through the wet hull; integrated exactly with the COM's water
  # under the plane, the points adding the rest), and the added mass it gains must be brought up to speed:
  # −ḟ·M_a·v_rel (von Kármán 1929), ḟ = V̇/V_body. Keeping the velocity while the mass matrix grows would
  # otherwise add energy every wave. It is a damping, ḟ·M_a, so it is taken implicitly with the drag: it slows
  # the entry, never reverses it. On exit the water keeps that momentum (the wake), so ḟ < 0 adds nothing.
  v_com = lin + wp.cross(ang, com - root_com)
  v_rel = v_com - water_vel
  swept = (wp.dot(v_com - water_vel_in[world, hb], wp.vec3(wet[4], wet[5], wet[6]))
           + wp.dot(ang, wp.vec3(wet[7], wet[8], wet[9])) + total[SWEPT_RATE])
  entry = wp.max(swept / hbody_volume[hb], 0.0)
  slam_t = deep_t * entry
  slam_r = deep_r * entry
  w_vel = wp.spatial_vector(wp.vec3(total[6], total[7], total[8]) - slam_t * v_rel,
                            wp.vec3(total[9], total[10], total[11]) - slam_r * ang)
  # The added mass sits at its own centre (``potential.carried_added_mass``), which a ballasted body has off its COM.
  added_arm = rot * hbody_added_centre[hb]
  arm_x = wp.skew(added_arm)
  # The inertia of the drag step, about this body's COM: the rigid body it is part of (itself and what is
  # welded to it, with its COM offset) and the added mass at its centre (parallel axes: a twist (v, ω) moves
  # that centre at v + ω × arm).
  ri = ximat_in[world, body]
  rigid_mass = hbody_rigid_mass[hb]
  offset = wp.skew(ri * hbody_rigid_com[hb])
  inertia = ri * hbody_rigid_inertia[hb] * wp.transpose(ri) - rigid_mass * offset * offset + am_r
  inertia_com = inertia - arm_x * am_t * arm_x
  damp_t = slam_t
  damp_r = slam_r
  if radiation != 0:
    # The waves a moving hull makes carry energy away: linear damping of heave, pitch and roll, on the
    # velocity relative to the water (the relative-motion hypothesis of strip theory, Gerritsma & Beukelman
    # 1967), taken implicitly with the drag: heave relative to the water's vertical velocity as the wet
    # surface's normals weight it (for a hull spanning whole waves it cancels, as their heave force does),
    # pitch and roll relative to the turning of the water plane (a body riding the slope makes no waves).
    waterline = plane[0] - com[2]  # heights relative to the waterplane above the COM
    radiation_t, radiation_r = radiation_damping(wet, volume, buoyancy_centre[2] - waterline, -waterline,
                                                 rigid_mass + am_t[2, 2], inertia_com, rho, g)
    water_heave = water_vel[2]
    if wet[6] < 0.0:
      water_heave = total[HEAVE_WATER_FLUX] / wet[6]
    w_vel -= wp.spatial_vector(radiation_t * wp.vec3(0.0, 0.0, v_com[2] - water_heave),
                               radiation_r * (ang - water_spin_in[world, hb]))
    damp_t += radiation_t
    damp_r += radiation_r
  w_vel = implicit_drag_wrench(total, w_vel, wp.identity(3, dtype=float) * rigid_mass + am_t,
                               -rigid_mass * offset - am_t * arm_x, inertia_com, dt, implicit_drag, damp_t, damp_r)
  centre = com + added_arm
  # The water's acceleration averaged over the volume V_η under its surface is the wave part of the pressure
  # force over ρ·V_η (linear theory: −∇p = ρ·g·ẑ + ρ·∂u/∂t, integrated over V_η by the divergence theorem),
  # so the Morison inertia term is M_a·F_wave/(ρ·V_η): the Froude–Krylov force scaled by the added-mass
  # coefficients (the FK-scaling approximation of diffraction, e.g. Journée & Massie 2001, *Offshore
  # Hydromechanics*, §6.3.2). With M_a = frac·M_deep and frac = V/V_body, that is M_deep·F_wave/(ρ·V_body).
  pressure_force = plane_force + wp.vec3(total[0], total[1], total[2])
  volume_under_surface = volume + total[VOLUME_CORRECTION]
  wave_force = pressure_force - wp.vec3(0.0, 0.0, rho_g * volume_under_surface)
  morison = deep_t * wave_force * (1.0 / (rho * hbody_volume[hb]))
  if frac > 0.0 and hbody_added_spread[hb][1] > 0.0:  # twelve ocean queries, for a body with added mass only
    off = world_offset[world % world_offset.shape[0]]
    t_ocean = ocean_time_in[world % ocean_time_in.shape[0]]
    cb = com + buoyancy_centre
    # Evaluated at the centre of buoyancy, or 2·FD_STEP under the surface where it is higher: the differences
    # below then stay in the water, not across the surface, where the fields' slopes change.
    at = cb + wp.vec3(off[0], off[1], 0.0)
    at_eta = water_and_head_at(ocean, at, t_ocean)[0]
    at = wp.vec3(at[0], at[1], wp.min(at[2], at_eta - 2.0 * FD_STEP))
    # Plus the part of the water's acceleration that its pressure field misses (second order, and on the FFT
    # sea what the interpolation between its depth layers leaves; with one decay wavenumber for all its
    # components it was most of a small body's Morison force).
    unpushed = water_acceleration_at(ocean, at, t_ocean) - pressure_acceleration(ocean, at, t_ocean, g)
    # The added mass answers the water's acceleration as the body meets it, d/dt u(x_b(t), t) = ∂u/∂t +
    # (v·∇)u with v the body's velocity at its centre of buoyancy (the relative-motion form of Morison's
    # equation, e.g. Journée & Massie 2001, §12.3): the force of a total time derivative of the bounded water
    # velocity averages to zero along any path. ∂u/∂t alone does not (a body riding a 50 m Airy wave 1 m
    # high met a mean of −g·k²·A²/2 = −0.08 m/s²), which a thin plate's added mass, 10³ times its
    # displacement, made ten times its buoyancy: it sank metres.
    v_cb = lin + wp.cross(ang, cb - root_com)
    speed = wp.length(v_cb)
    convective = wp.vec3(0.0)
    if speed > 0.0:
      reach = v_cb * (FD_STEP / speed)
      ahead = water_and_head_at(ocean, at + reach, t_ocean)
      behind = water_and_head_at(ocean, at - reach, t_ocean)
      convective = wp.vec3(ahead[1] - behind[1], ahead[2] - behind[2], ahead[3] - behind[3]) * (speed / (2.0 * FD_STEP))
    morison += am_t * (unpushed + convective)
  carried_force, carried_torque = added_mass_bias(am_t, am_r, hbody_added_spread[hb] * frac, rigid_mass,
                                                  inertia, dt, ang,
                                                  lin + wp.cross(ang, centre - root_com),
                                                  centre - root_com, water_vel,
                                                  _bias_acceleration(world, body_lastdof[body], dof_parentid,
                                                                     qvel_in, cdof_dot_in))
  added_force = morison - carried_force
  force = plane_force + added_force + wp.vec3(total[0], total[1], total[2]) + wp.spatial_top(w_vel)
  torque = (wp.cross(buoyancy_centre, plane_force) + wp.cross(added_arm, added_force) - carried_torque
            + wp.vec3(total[3], total[4], total[5]) + wp.spatial_bottom(w_vel))
  if not (finite3(force) and finite3(torque)):
    force = wp.vec3(0.0)
    torque = wp.vec3(0.0)
    wp.atomic_or(flag_out, world, FLAG_NAN_FORCE)
  wrench_out[world, body] = wp.spatial_vector(force, torque)
  submerged_out[world, hb] = frac
  added_trans_out[world, hb] = am_t
  added_rot_out[world, hb] = am_r
  added_centre_out[world, hb] = centre


@wp.kernel
def generalized_force_kernel(
  # Model:
  dof_bodyid: wp.array(dtype=int),
  body_rootid: wp.array(dtype=int),
  body_subtreenum: wp.array(dtype=int),
  body_hbody: wp.array(dtype=int),
  M_rowadr: wp.array(dtype=int),
  M_rownnz: wp.array(dtype=int),
  M_colind: wp.array(dtype=int),
  # Data in:
  xipos_in: wp.array2d(dtype=wp.vec3),
  subtree_com_in: wp.array2d(dtype=wp.vec3),
  cdof_in: wp.array2d(dtype=wp.spatial_vector),
  wrench_in: wp.array2d(dtype=wp.spatial_vector),
  added_trans_in: wp.array2d(dtype=wp.mat33),
  added_rot_in: wp.array2d(dtype=wp.mat33),
  added_centre_in: wp.array2d(dtype=wp.vec3),
  # Data out:
  qfrc_out: wp.array2d(dtype=float),
  added_m_out: wp.array2d(dtype=float),
):
  """qfrc += Jᵀ·wrench at each body's COM, exactly as xfrc_applied acts, and the added mass Jᵀ·M_a·J (J at
  the centre that carries it) in MuJoCo's sparse mass-matrix layout (row ``dof``: the dof and its ancestors,
  ``M_colind``), off-diagonal couplings included: the bodies that move with dof i are its subtree, and every
  dof of the row moves them. A term that is not finite (a body whose state is not, with its wrench zeroed and
  flagged by ``body_wrench_kernel``) adds zero: no NaN goes into MuJoCo's arrays."""
  world, dof = wp.tid()
  body = dof_bodyid[dof]
  cdof = cdof_in[world, dof]
  ang = wp.spatial_top(cdof)
  lin = wp.spatial_bottom(cdof)
  root_com = subtree_com_in[world, body_rootid[body]]
  force = float(0.0)
  # Bodies of a subtree are contiguous in MuJoCo's depth-first order.
  for k in range(body, body + body_subtreenum[body]):
    hb = body_hbody[k]
    if hb < 0:
      continue
    wr = wrench_in[world, k]
    v = lin + wp.cross(ang, xipos_in[world, k] - root_com)
    force += wp.dot(v, wp.spatial_top(wr)) + wp.dot(ang, wp.spatial_bottom(wr))
  if not finite(force):  # a dof of a body whose state is not finite: its zeroed wrench times a NaN Jacobian
    force = 0.0
  qfrc_out[world, dof] += force
  adr = M_rowadr[dof]
  for entry in range(adr, adr + M_rownnz[dof]):
    other = cdof_in[world, M_colind[entry]]
    ang_j = wp.spatial_top(other)
    lin_j = wp.spatial_bottom(other)
    added = float(0.0)
    for k in range(body, body + body_subtreenum[body]):
      hb = body_hbody[k]
      if hb < 0:
        continue
      arm = added_centre_in[world, hb] - root_com
      added += (wp.dot(lin + wp.cross(ang, arm), added_trans_in[world, hb] * (lin_j + wp.cross(ang_j, arm)))
                + wp.dot(ang, added_rot_in[world, hb] * ang_j))
    if not finite(added):
      added = 0.0
    added_m_out[world, entry] = added
