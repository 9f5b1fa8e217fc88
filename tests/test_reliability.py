"""Reliability: an abuse table of bad input, extreme states, sea states, bodies and time steps, plus callback
hygiene (memory, caches, attach cycles) and seed statistics.

Every row of a table is a ``Case`` (id, what, expected) and ends in a clear error (a ValueError whose message
names the field, geom or parameter) or in stable physics (qpos/qvel finite, no MuJoCo reset, no hydro flag,
no callback error, no hang). Rows that mjfloat gets wrong today carry the bug and run as strict xfails: they
count as tried, not passed, and start failing (XPASS) once the bug is fixed."""

import dataclasses
import gc
import math
import os
import re
import struct
import warnings

import mujoco
import numpy as np
import pytest
from conftest import box_xml

import mjfloat
from mjfloat import forces

RHO = 1025.0
G = 9.81

ARCHIMEDES_RTOL = 0.03
"""Mean draft of a floating mesh box (1 m and 1 mm) against Archimedes."""
DRAFT_ATOL = 2e-3
"""Mean floating height of a 1 m box (sliver mesh, foam, far from the origin) against Archimedes, m."""
FAR_DRAFT_ATOL = 1e-3
"""Floating height 1e6 m from the origin against the same box at the origin, m (float32 positions there: 6 cm)."""
DEEP_BUOYANCY_RTOL = 1e-3
"""Vertical hydro force 1000 m down against ρ·g·V."""
DEEP_NEUTRAL_RTOL = 1e-5
"""Vertical hydro force on a tilted, neutrally buoyant box 5 m to 10 km down in calm water against ρ·g·V (float32:
1e-7 seen; the water-plane cones' apex and the pressure's finite differences were 2 and 10 km long before)."""
DEEP_NEUTRAL_DRIFT = 1e-3
"""Its largest displacement released at rest, over 10 s, m (at 2 km it sank 1.8 m in 30 s before)."""
DEEP_HORIZONTAL_CALM = 1e-6
"""Horizontal force 1000 m down in calm water, as a fraction of ρ·g·V."""
SURFACE_BAND = 2.0
"""A floating body's COM stays within this of the local water surface, m."""
SEABED_Z = -10.0
"""Height of the seabed plane that the steel box sinks to, m."""
SEABED = f'<geom name="seabed" type="plane" size="50 50 1" pos="0 0 {SEABED_Z}"/>'
SEABED_REST_ATOL = 0.02
"""Resting height of the steel box on the seabed against its half height, m (contact penetration)."""
FOAM_REST_SPEED = 0.1
"""Mean speed of a foam box over the last second after its drop, m/s."""
SPEED_OVERSHOOT = 1.01
"""A body thrown into the water never moves faster than this times its entry speed."""
HUGE_SPEED = 1e4
"""The absurd speed of the velocity abuse cases, m/s."""
OVERFLOW_SPEED = 1e20
"""A speed whose drag (ρ·v²·A) overflows float32 in the kernels, m/s."""
HUGE_SPEED_SETTLED = 10.0
"""Speed of the box shot into the water at HUGE_SPEED after 1 s, m/s."""
LATE_TIME_DEPTH = -3.0
"""Depth of the moving box of the late-time cases, m: fully under Hs 2 m waves, so every point is wet."""
LATE_TIME_DISTINCT = 0.9
"""At a late simulation time, the fraction of consecutive steps whose ocean surface or random points differ."""
MEMORY_WARMUP_STEPS = 20_000
MEMORY_STEPS = 100_000
MEMORY_GROWTH_MB = 20.0
"""Resident memory growth allowed over MEMORY_STEPS after the warm-up (mujoco's memory_leak_test spirit)."""
CHURN_DATAS = 2000
"""Short-lived MjData made, stepped once and dropped."""
CHURN_GROWTH_MB = 20.0
ATTACH_CYCLES = 8
"""Model + Hydro + attach + step + detach cycles."""
ATTACH_GROWTH_MB = 20.0
SEED_SECONDS = 20.0
"""Simulated time of each seed run on the FFT sea, s."""
SEED_DRAFT_ATOL = 1e-3
"""Mean draft over SEED_SECONDS across hydro seeds 0..3 (same sea), m; seen: 6e-5 m."""
OCEAN_SEED_DRAFT_ATOL = 1e-2
"""Mean draft over SEED_SECONDS across ocean seeds 0..3 (different seas of the same Hs), m; seen: 3.5e-3 m."""
SEEDS = (0, 1, 2, 3)
SEED_SAMPLE_EVERY = 5
"""Steps between samples of the seed runs."""

SLAM_BUG = ("the water-entry force −ḟ·M_a·v_rel (b2934c8) is explicit and unbounded: once "
            "h·ḟ·M_a > m + f·M_a it reverses the entry velocity and amplifies it (energy grows)")

RESET_WARNINGS = (mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                  mujoco.mjtWarning.mjWARN_BADQACC)
"""MuJoCo warnings after which mj_step resets the data: a NaN or divergence that would otherwise be hidden."""


@dataclasses.dataclass(frozen=True)
class Case:
  """One row of an abuse table: ``data`` is the input, ``bug`` a known mjfloat bug (then a strict xfail)."""

  id: str
  what: str
  expected: str
  data: object = None
  bug: str | None = None


def rows(cases):
  return [pytest.param(c, id=c.id, marks=[pytest.mark.xfail(strict=True, reason=c.bug)] if c.bug else [])
          for c in cases]


def mujoco_resets(data) -> int:
  return sum(int(data.warning[w].number) for w in RESET_WARNINGS)


def assert_healthy(data, hydro):
  """No NaN in MuJoCo's state, no reset that hid one, and the hydro callback neither failed nor flagged."""
  assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
  assert mujoco_resets(data) == 0
  hook = hydro._cpu_hook
  assert hook.errors == 0, hook.last_error
  assert hook.nan_steps == 0


def steps_for(model, seconds) -> int:
  return int(round(seconds / model.opt.timestep))


def run(model, data, seconds, every=None, sample=None):
  """Steps for ``seconds``; calls ``sample(i)`` every ``every`` steps."""
  for i in range(steps_for(model, seconds)):
    mujoco.mj_step(model, data)
    if every and i % every == 0:
      sample(i)


def surface_at(ocean, data, body=1) -> float:
  return float(ocean.height(data.xipos[body:body + 1, :2], data.time)[0])


def sea(hs, resolution=128, seed=0):
  """An FFT sea of significant height ``hs`` on a patch of at least twice its peak wavelength."""
  with warnings.catch_warnings():
    warnings.simplefilter("ignore")  # the probe's default patch may be too small: it only gives Tp
    tp = mjfloat.Ocean.fft(hs=hs, resolution=64).peak_period
  size = max(256.0, 2.0 * G * tp**2 / (2.0 * math.pi))
  return mjfloat.Ocean.fft(hs=hs, size=size, resolution=resolution, seed=seed)


# ------------------------------------------------------------------------------------------------------------
# Configuration: mjfloat/ custom fields in inline MJCF
# ------------------------------------------------------------------------------------------------------------


def custom_xml(custom: str) -> str:
  return box_xml().replace("<worldbody>", f"<custom>{custom}</custom><worldbody>")


FFT = '<text name="mjfloat/ocean" data="fft"/>'
GERSTNER = '<text name="mjfloat/ocean" data="gerstner"/>'

CONFIG_CASES = [
  Case("points_negative", "points -5", "ValueError naming points", '<numeric name="mjfloat/points" data="-5"/>',),
  Case("points_zero", "points 0", "ValueError naming points", '<numeric name="mjfloat/points" data="0"/>'),
  Case("points_fractional", "points 2.5", "ValueError naming mjfloat/points",
       '<numeric name="mjfloat/points" data="2.5"/>'),
  Case("points_huge", "points 1e7", "ValueError naming points", '<numeric name="mjfloat/points" data="1e7"/>'),
  Case("points_three_numbers", "points of size 3", "ValueError naming mjfloat/points",
       '<numeric name="mjfloat/points" size="3"/>'),
  Case("points_not_a_number", "points 'abc'", "MuJoCo's XML ValueError", '<numeric name="mjfloat/points" data="abc"/>'),
  Case("unknown_numeric_key", "<numeric mjfloat/foo>", "ValueError naming mjfloat/foo",
       '<numeric name="mjfloat/foo" data="1"/>'),
  Case("unknown_text_key", "<text mjfloat/foo>", "ValueError naming mjfloat/foo",
       '<text name="mjfloat/foo" data="1"/>'),
  Case("ocean_lava", "ocean 'lava'", "ValueError naming mjfloat/ocean", '<text name="mjfloat/ocean" data="lava"/>'),
  Case("ocean_upper_case", "ocean 'FFT'", "ValueError naming mjfloat/ocean", '<text name="mjfloat/ocean" data="FFT"/>'),
  Case("numeric_given_as_text", "<text mjfloat/points>", "ValueError: must be <numeric>",
       '<text name="mjfloat/points" data="500"/>'),
  Case("text_given_as_numeric", "<numeric mjfloat/ocean>", "ValueError: must be <text>",
       '<numeric name="mjfloat/ocean" data="1"/>'),
  Case("drag_two_numbers", "drag '1 0.1'", "ValueError naming mjfloat/drag",
       '<numeric name="mjfloat/drag" data="1 0.1"/>'),
  Case("drag_four_numbers", "drag of size 4", "ValueError naming mjfloat/drag",
       '<numeric name="mjfloat/drag" data="1 0.1 1" size="4"/>'),
  Case("drag_negative", "drag b -0.1", "ValueError naming drag_b", '<numeric name="mjfloat/drag" data="1 -0.1 1"/>'),
  Case("density_zero", "density 0", "ValueError naming density", '<numeric name="mjfloat/density" data="0"/>'),
  Case("density_negative", "density -1025", "ValueError naming density",
       '<numeric name="mjfloat/density" data="-1025"/>'),
  Case("geoms_missing", "geoms 'hull keel', no keel", "ValueError naming geom 'keel'",
       '<text name="mjfloat/geoms" data="hull keel"/>'),
  Case("geoms_empty", "geoms ''", "MuJoCo's XML ValueError", '<text name="mjfloat/geoms" data=""/>'),
  Case("groups_without_geoms", "groups 4, no geom in it", "ValueError naming the groups and those present",
       '<numeric name="mjfloat/groups" data="4"/>'),
  Case("fft_resolution_100", "fft at resolution 100", "ValueError naming resolution",
       FFT + '<numeric name="mjfloat/resolution" data="100"/>'),
  Case("hs_50", "hs 50 m", "ValueError naming hs", '<numeric name="mjfloat/hs" data="50"/>'),
  Case("wind_zero", "wind_speed 0", "ValueError naming wind_speed", '<numeric name="mjfloat/wind_speed" data="0"/>'),
  Case("seed_negative", "seed -1", "ValueError naming seed", '<numeric name="mjfloat/seed" data="-1"/>'),
  Case("ocean_seed_negative", "ocean_seed -1", "ValueError naming seed",
       FFT + '<numeric name="mjfloat/ocean_seed" data="-1"/>'),
  Case("fft_size_zero", "size 0", "ValueError naming size", FFT + '<numeric name="mjfloat/size" data="0"/>'),
  Case("ocean_dt_zero", "ocean_dt 0", "ValueError naming ocean_dt",
       FFT + '<numeric name="mjfloat/ocean_dt" data="0"/>'),
  Case("gamma_20", "JONSWAP gamma 20", "ValueError naming mjfloat/gamma",
       FFT + '<text name="mjfloat/spectrum" data="jonswap"/><numeric name="mjfloat/gamma" data="20"/>'),
  Case("spreading_negative", "spreading -1", "ValueError naming mjfloat/spreading",
       FFT + '<numeric name="mjfloat/spreading" data="-1"/>'),
  Case("choppiness_5", "choppiness 5", "ValueError naming choppiness",
       FFT + '<numeric name="mjfloat/choppiness" data="5"/>'),
  Case("spectrum_unknown", "spectrum 'bretschneider'", "ValueError naming spectrum",
       FFT + '<text name="mjfloat/spectrum" data="bretschneider"/>'),
  Case("gerstner_without_waves", "gerstner, no waves", "ValueError naming mjfloat/waves", GERSTNER),
  Case("gerstner_four_numbers", "gerstner wave of 4 numbers", "ValueError naming mjfloat/waves",
       GERSTNER + '<numeric name="mjfloat/waves" data="1 10 0 0"/>'),
  Case("pressure_unknown", "pressure 'bernoulli'", "ValueError naming mjfloat/pressure",
       '<text name="mjfloat/pressure" data="bernoulli"/>'),
  Case("waves_without_gerstner", "waves, ocean not named", "ValueError naming mjfloat/waves and mjfloat/ocean",
       '<numeric name="mjfloat/waves" data="1 40 0 0 0.5"/>'),
  Case("waves_on_fft_ocean", "waves with ocean 'fft'", "ValueError naming mjfloat/waves and mjfloat/ocean",
       FFT + '<numeric name="mjfloat/waves" data="1 40 0 0 0.5"/>'),
  Case("gerstner_breaking", "gerstner A 5 m on λ 10 m", "ValueError: too steep",
       GERSTNER + '<numeric name="mjfloat/waves" data="5 10 0 0 0.5"/>'),
  Case("level_1e5", "level 1e5 m", "ValueError naming level", '<numeric name="mjfloat/level" data="1e5"/>'),
  Case("min_points_zero", "min_points_per_geom 0", "ValueError naming min_points_per_geom",
       '<numeric name="mjfloat/min_points_per_geom" data="0"/>'),
  Case("points_per_area_negative", "points_per_area -1", "ValueError naming points_per_area",
       '<numeric name="mjfloat/points_per_area" data="-1"/>'),
  Case("overlap_unknown", "overlap 'merge'", "ValueError naming mjfloat/overlap",
       '<text name="mjfloat/overlap" data="merge"/>'),
  # Silently accepted today:
  Case("added_mass_not_boolean", "added_mass 0.5", "ValueError naming mjfloat/added_mass",
       '<numeric name="mjfloat/added_mass" data="0.5"/>'),
  Case("radiation_damping_not_boolean", "radiation_damping 2", "ValueError naming mjfloat/radiation_damping",
       '<numeric name="mjfloat/radiation_damping" data="2"/>'),
  Case("groups_fractional", "groups 0.5", "ValueError naming mjfloat/groups",
       '<numeric name="mjfloat/groups" data="0.5"/>'),
  Case("hs_and_wind_speed", "hs 2 and wind_speed 10", "ValueError: give either, as Ocean.fft does",
       '<numeric name="mjfloat/hs" data="2"/><numeric name="mjfloat/wind_speed" data="10"/>'),
  Case("fft_field_on_calm_ocean", "ocean 'calm' with hs 3", "ValueError: hs needs an FFT ocean",
       '<text name="mjfloat/ocean" data="calm"/><numeric name="mjfloat/hs" data="3"/>'),
  Case("points_per_area_zero", "points_per_area 0", "ValueError: > 0, or leave it unset",
       '<numeric name="mjfloat/points_per_area" data="0"/>'),
  Case("gamma_without_jonswap", "gamma 7 on the Pierson–Moskowitz spectrum", "ValueError naming mjfloat/gamma",
       FFT + '<numeric name="mjfloat/gamma" data="7"/>'),
]

CONFIG_ERRORS = {
  "points_negative": r"points must be an int in \[1, 1000000\], got -5",
  "points_zero": r"points must be an int in \[1, 1000000\], got 0",
  "points_fractional": r"custom field 'mjfloat/points' must be an integer .*got 2\.5",
  "points_huge": r"points must be an int in \[1, 1000000\], got 10000000",
  "points_three_numbers": r"custom field 'mjfloat/points' needs 1 number\(s\).*got 3",
  "points_not_a_number": r"XML Error: bad format in attribute 'data'",
  "unknown_numeric_key": r"unknown custom field 'mjfloat/foo'",
  "unknown_text_key": r"unknown custom field 'mjfloat/foo'",
  "ocean_lava": r"custom field 'mjfloat/ocean' must be one of .*got 'lava'",
  "ocean_upper_case": r"custom field 'mjfloat/ocean' must be one of .*got 'FFT'",
  "numeric_given_as_text": r"custom field 'mjfloat/points' must be a <numeric> element",
  "text_given_as_numeric": r"custom field 'mjfloat/ocean' must be a <text> element",
  "drag_two_numbers": r"custom field 'mjfloat/drag' needs 3 number\(s\).*got 2",
  "drag_four_numbers": r"custom field 'mjfloat/drag' needs 3 number\(s\).*got 4",
  "drag_negative": r"custom field 'mjfloat/drag': drag_b must be in \[0\.0, 100\.0\], got -0\.1",
  "density_zero": r"custom field 'mjfloat/density': density must be in \[1\.0, 20000\.0\], got 0\.0",
  "density_negative": r"density must be in \[1\.0, 20000\.0\], got -1025\.0",
  "geoms_missing": r"mjfloat/geoms names geom 'keel', which the model does not have; geoms: \['hull'\]",
  "geoms_empty": r"XML Error: text field cannot be empty",
  "groups_without_geoms": r"mjfloat/groups \[4\] selects no geom that can float \(outside the world body, not a "
                          r"plane or height field\); the model's other geoms are in groups \[0\]",
  "fft_resolution_100": r"resolution must be a power of two in \[64, 1024\], got 100",
  "hs_50": r"hs must be in \[0\.01, 30\.0\], got 50\.0",
  "wind_zero": r"wind_speed must be in \[0\.1, 40\.0\] m/s, got 0\.0",
  "seed_negative": r"custom field 'mjfloat/seed': seed must be an int in \[0, 2147483647\], got -1",
  "ocean_seed_negative": r"custom field 'mjfloat/ocean_seed': seed must be a non-negative int, got -1",
  "fft_size_zero": r"size must be in \[1\.0, 100000\.0\] m, got 0\.0",
  "ocean_dt_zero": r"ocean_dt must be in \[0\.0001, 10\.0\], got 0\.0",
  "gamma_20": r"custom field 'mjfloat/gamma': gamma must be in \[1\.0, 10\.0\], got 20\.0",
  "spreading_negative": r"custom field 'mjfloat/spreading': spreading must be in \[0\.0, 100\.0\], got -1\.0",
  "choppiness_5": r"custom field 'mjfloat/choppiness': choppiness must be in \[0\.0, 2\.0\], got 5\.0",
  "spectrum_unknown": r"spectrum must be one of .*got 'bretschneider'",
  "gerstner_without_waves": r"custom field 'mjfloat/waves' needs 5 numbers per wave",
  "gerstner_four_numbers": r"custom field 'mjfloat/waves' needs 5 numbers per wave",
  "gerstner_breaking": r"custom field 'mjfloat/waves': GerstnerWave amplitude 5\.0 m is too steep for wavelength 10\.0 m",
  "level_1e5": r"custom field 'mjfloat/level': level must be in \[-10000\.0, 10000\.0\], got 100000\.0",
  "min_points_zero": r"min_points_per_geom must be an int in \[1, 10000\], got 0",
  "points_per_area_negative": r"points_per_area must be > 0 \(points per m² of surface\), got -1\.0",
  "points_per_area_zero": r"custom field 'mjfloat/points_per_area': points_per_area must be > 0 .*got 0\.0; leave it "
                          r"unset to use points",
  "gamma_without_jonswap": r"custom field 'mjfloat/gamma': gamma \(JONSWAP's peak enhancement\) applies to "
                           r"spectrum='jonswap' only",
  "overlap_unknown": r"custom field 'mjfloat/overlap' must be one of \('union', 'sum'\), got 'merge'",
  "added_mass_not_boolean": r"mjfloat/added_mass",
  "radiation_damping_not_boolean": r"custom field 'mjfloat/radiation_damping' must be 0 or 1 .*got 2\.0",
  "groups_fractional": r"mjfloat/groups",
  "hs_and_wind_speed": r"'mjfloat/hs' and 'mjfloat/wind_speed' both set the sea state",
  "fft_field_on_calm_ocean": r"mjfloat/hs",
  "pressure_unknown": r"custom field 'mjfloat/pressure' must be one of \('linear', 'hydrostatic'\), got 'bernoulli'",
  "waves_without_gerstner": r"'mjfloat/waves' describes Gerstner waves, but mjfloat/ocean is 'calm'",
  "waves_on_fft_ocean": r"'mjfloat/waves' describes Gerstner waves, but mjfloat/ocean is 'fft'",
}


@pytest.mark.parametrize("case", rows(CONFIG_CASES))
def test_configuration(case):
  with pytest.raises(ValueError, match=CONFIG_ERRORS[case.id]):
    mjfloat.Hydro(mujoco.MjModel.from_xml_string(custom_xml(case.data)))


def test_spreading_and_gamma_come_from_the_mjcf():
  ocean = mjfloat.Hydro(mujoco.MjModel.from_xml_string(custom_xml(
    FFT + '<text name="mjfloat/spectrum" data="jonswap"/><numeric name="mjfloat/gamma" data="1.5"/>'
    '<numeric name="mjfloat/spreading" data="4"/>'))).ocean
  assert (ocean.option.spectrum, ocean.option.gamma, ocean.option.spreading) == ("jonswap", 1.5, 4.0)


TWO_HULLS = """<mujoco><worldbody><body><freejoint/><geom name="hull" type="box" size=".5 .3 .2"/>
  <geom name="mast" type="cylinder" size=".02 .5" pos="0 0 .7"/></body></worldbody></mujoco>"""


def test_geoms_by_id_float_the_same_geoms_as_by_name():
  model = mujoco.MjModel.from_xml_string(TWO_HULLS)
  mast = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "mast")
  assert mjfloat.Hydro(model, geoms=[np.int64(mast)]).geom_ids == mjfloat.Hydro(model, geoms=["mast"]).geom_ids


@pytest.mark.parametrize("geoms, message", [
  ([7], r"geoms names geom id 7, outside the model's ids 0 to 1"),
  ([-1], r"geoms names geom id -1, outside the model's ids 0 to 1"),
  ([1.5], r"geoms takes geom names or ids, got 1\.5 \(float\)"),
  ([True], r"geoms takes geom names or ids, got True \(bool\)"),
])
def test_bad_geom_entries_are_named(geoms, message):
  with pytest.raises(ValueError, match=message):
    mjfloat.Hydro(mujoco.MjModel.from_xml_string(TWO_HULLS), geoms=geoms)


@pytest.mark.parametrize("kwargs, message", [
  ({"seed": -1}, r"^seed must be an int in \[0, 2147483647\], got -1"),
  ({"density": 0.0}, r"^density must be in \[1\.0, 20000\.0\], got 0\.0"),
  ({"drag": (1.0, -0.1, 1.0)}, r"^drag_b must be in \[0\.0, 100\.0\], got -0\.1"),
])
def test_a_bad_python_argument_is_named_as_the_argument_not_as_a_custom_field(kwargs, message):
  """The MJCF sets the same option validly; the Python argument that overrides it is the one at fault."""
  fields = '<numeric name="mjfloat/seed" data="1"/><numeric name="mjfloat/density" data="1025"/>' \
           '<numeric name="mjfloat/drag" data="1 0.1 1"/>'
  with pytest.raises(ValueError, match=message):
    mjfloat.Hydro(mujoco.MjModel.from_xml_string(custom_xml(fields)), **kwargs)


@pytest.mark.parametrize("kwargs, message", [
  ({"seed": 2**32}, r"^seed must be an int in \[0, 2147483647\], got 4294967296"),  # it gave seed 0's points
  ({"points": 2.5}, r"^points must be an int in \[1, 1000000\], got 2\.5"),
  ({"added_mass": "no"}, r"^added_mass must be True or False \(or 1 or 0\), got 'no'"),  # was read as True
  ({"radiation_damping": 1.0}, r"^radiation_damping must be True or False \(or 1 or 0\), got 1.0"),  # as depth_layers
  ({"points": 300, "points_per_area": 50.0}, r"^give points or points_per_area, not both"),
  ({"geoms": ["hull"], "groups": [0]}, r"^give geoms or groups, not both"),
  ({"groups": [0.5]}, r"^groups takes geom group numbers \(integers 0 to 5\), got \[0\.5\]"),
  ({"groups": "0"}, r"^groups takes geom group numbers \(integers 0 to 5\), got '0'"),
  ({"allow_open": "no"}, r"^allow_open must be True or False \(or 1 or 0\), got 'no'"),  # was read as True
  ({"points_per_area": 0}, r"^points_per_area must be > 0 .*got 0; leave it unset to use points"),  # fell back
  ({"drag": "1 0.1 1"}, r"^drag must be 3 numbers \(a, b, c\), got '1 0\.1 1'"),  # numpy's error named no argument
])
def test_arguments_that_would_be_ignored_or_misread_are_refused(kwargs, message):
  with pytest.raises(ValueError, match=message):
    mjfloat.Hydro(mujoco.MjModel.from_xml_string(TWO_HULLS), **kwargs)


@pytest.mark.parametrize("custom, message", [
  ('<text name="mjfloat/geoms" data="hull"/><numeric name="mjfloat/groups" data="2"/>',
   r"custom fields 'mjfloat/geoms' and 'mjfloat/groups' both choose the floating geoms"),  # groups was ignored
  ('<numeric name="mjfloat/groups" data="-1 0 99"/>', r"custom field 'mjfloat/groups' takes geom groups 0 to 5, "
                                                      r"got \[-1, 0, 99\]"),
  ('<numeric name="mjfloat/points" data="300"/><numeric name="mjfloat/points_per_area" data="2"/>',
   r"custom fields 'mjfloat/points' and 'mjfloat/points_per_area' both set the number of points"),
])
def test_fields_that_would_be_ignored_are_refused(custom, message):
  with pytest.raises(ValueError, match=message):
    mjfloat.Hydro(mujoco.MjModel.from_xml_string(TWO_HULLS.replace("<worldbody>", f"<custom>{custom}</custom><worldbody>")))


def test_a_points_keyword_overrides_the_files_points_per_area_and_the_reverse():
  """The file's points_per_area took precedence over points=300: 12 points a step, not 300."""
  model = mujoco.MjModel.from_xml_string(custom_xml('<numeric name="mjfloat/points_per_area" data="2"/>'))
  assert [b.points for b in mjfloat.Hydro(model, points=300).bodies] == [300]
  model = mujoco.MjModel.from_xml_string(custom_xml('<numeric name="mjfloat/points" data="300"/>'))
  area = mjfloat.Hydro(model).bodies[0].area
  assert [b.points for b in mjfloat.Hydro(model, points_per_area=100.0).bodies] == [round(100.0 * area)]
  model = mujoco.MjModel.from_xml_string(custom_xml('<numeric name="mjfloat/points_per_area" data="0"/>'))
  assert [b.points for b in mjfloat.Hydro(model, points=300).bodies] == [300]  # the keyword overrides a bad field


def test_numpy_integers_are_taken_for_points_and_seed():
  hydro = mjfloat.Hydro(mujoco.MjModel.from_xml_string(TWO_HULLS), points=np.int64(300), seed=np.int32(4))
  assert (hydro.option.points, hydro.option.seed) == (300, 4) and type(hydro.option.seed) is int


def test_the_settings_of_an_attached_child_model_are_read_under_its_prefix(models_dir):
  """MjSpec.attach(prefix=...) renames the child's custom fields to boat/mjfloat/...: they were ignored, so
  the cabin floated too (+14% buoyancy) on calm water instead of the file's sea."""
  parent = mujoco.MjSpec.from_string('<mujoco><worldbody><geom type="plane" size="50 50 .1" pos="0 0 -20"/>'
                                     '</worldbody></mujoco>')
  parent.attach(mujoco.MjSpec.from_file(str(models_dir / "boat.xml")), prefix="boat/", frame=parent.worldbody.add_frame())
  model = mjfloat.compile_model(parent)
  alone, alone_hydro = mjfloat.load(models_dir / "boat.xml", attach=False)
  hydro = mjfloat.Hydro(model)
  assert [model.geom(g).name for g in hydro.geom_ids] == ["boat/" + alone.geom(g).name for g in alone_hydro.geom_ids]
  assert hydro.ocean.kind == alone_hydro.ocean.kind and hydro.option == alone_hydro.option


def test_load_overrides_the_files_fft_sea_and_refuses_it_for_calm_water(models_dir):
  """Python keywords override the file's fields, the FFT ocean's too (load(path, hs=2.0) was a TypeError)."""
  _, hydro = mjfloat.load(models_dir / "boat.xml", attach=False, hs=2.0, resolution=64, ocean_seed=3)
  assert hydro.ocean.option.resolution == 64 and hydro.ocean.option.seed == 3
  assert hydro.ocean.hs_spectrum == pytest.approx(2.0, rel=1e-3)
  _, hydro = mjfloat.load(box_xml(), attach=False, hs=2.0)  # a file that names no ocean: as mjfloat/hs would
  assert hydro.ocean.kind == mjfloat.OceanKind.FFT
  calm_file = custom_xml('<text name="mjfloat/ocean" data="calm"/>')
  with pytest.raises(ValueError, match=r"\['hs'\] are FFT ocean parameters, but the file's ocean is 'calm'; add "
                     r"ocean=\"fft\""):
    mjfloat.load(calm_file, attach=False, hs=2.0)
  with pytest.raises(ValueError, match=r"give ocean=mjfloat.Ocean\(...\) or the ocean's parameters \['hs'\], not both"):
    mjfloat.load(models_dir / "boat.xml", attach=False, hs=2.0, ocean=mjfloat.Ocean.calm())


def test_load_overrides_the_files_ocean_kind_level_and_waves(models_dir):
  """``ocean`` as a kind replaces the file's sea, dropping its parameters of another kind; ``level`` and
  ``waves`` override as the FFT sea's do (load(path, level=1.0) was a TypeError naming Hydro.__init__)."""
  calm_file = custom_xml('<text name="mjfloat/ocean" data="calm"/>')
  _, hydro = mjfloat.load(calm_file, attach=False, ocean="fft", hs=2.0)
  assert hydro.ocean.kind == mjfloat.OceanKind.FFT and hydro.ocean.hs_spectrum == pytest.approx(2.0, rel=1e-3)
  _, hydro = mjfloat.load(models_dir / "boat.xml", attach=False, ocean="calm", level=0.5)
  assert hydro.ocean.kind == mjfloat.OceanKind.CALM and hydro.ocean.height(np.zeros((1, 2)), 0.0)[0] == 0.5
  wave = mjfloat.GerstnerWave(amplitude=0.5, wavelength=40.0, direction=30.0, phase=0.0, steepness=0.3)
  _, hydro = mjfloat.load(calm_file, attach=False, ocean="gerstner", waves=[wave])
  expected = mjfloat.Ocean.gerstner([wave]).height(np.array([[3.0, 1.0]]), 2.0)
  np.testing.assert_array_equal(hydro.ocean.height(np.array([[3.0, 1.0]]), 2.0), expected)
  with pytest.raises(ValueError, match=r"waves are Gerstner waves, but the file's ocean is 'calm'; add "
                     r"ocean=\"gerstner\""):
    mjfloat.load(calm_file, attach=False, waves=[wave])
  with pytest.raises(ValueError, match=r"ocean must be an mjfloat.Ocean or one of \('calm', 'fft', 'gerstner'\), "
                     r"got 'stormy'"):
    mjfloat.load(calm_file, attach=False, ocean="stormy")


def test_an_attached_child_that_names_its_geoms_leaves_the_parents_own_bodies_floating():
  """A scene of its own bodies (a buoy, floating by default), with a boat attached whose boat/mjfloat/geoms
  names its hull: the buoy stopped floating, silently, as the child's names replaced the default. With
  MjSpec.attach's suffix, the fields are not read, and the error says why."""
  boat = ('<mujoco><custom><text name="mjfloat/geoms" data="hull"/></custom><worldbody><body name="boat" pos="0 0 0">'
          '<freejoint/><geom name="hull" type="box" size="1 .5 .3" density="300"/><body name="mast"><geom '
          'type="cylinder" size=".05 1" pos="0 0 1.3"/></body></body></worldbody></mujoco>')
  scene = ('<mujoco><worldbody><body name="buoy" pos="5 0 0"><freejoint/><geom name="float" type="sphere" '
           'size=".4" density="300"/><body><geom name="lamp" size=".1" pos="0 0 .5"/></body></body></worldbody></mujoco>')
  parent = mujoco.MjSpec.from_string(scene)
  parent.attach(mujoco.MjSpec.from_string(boat), prefix="boat/", frame=parent.worldbody.add_frame())
  model = mjfloat.compile_model(parent)
  assert sorted(model.geom(g).name for g in mjfloat.Hydro(model).geom_ids) == ["boat/hull", "float", "lamp"]
  parent = mujoco.MjSpec.from_string(scene)
  parent.attach(mujoco.MjSpec.from_string(boat), prefix="boat/", suffix="_1", frame=parent.worldbody.add_frame())
  with pytest.raises(ValueError, match=r"unknown custom field 'boat/mjfloat/geoms_1' \(if '_1' is a suffix of "
                                       r"MjSpec.attach: mjfloat reads prefixed fields only"):
    mjfloat.Hydro(mjfloat.compile_model(parent))


def test_summary_weighs_a_hull_against_the_rigid_body_it_is_welded_into():
  """A 0.1 kg child body carrying the hull of a 128 kg body read a buoyancy of 10250 times its mass."""
  xml = ('<mujoco><custom><text name="mjfloat/geoms" data="hull"/></custom><worldbody><body><freejoint/>'
         '<geom type="box" size=".2 .2 .2" density="2000"/><body name="carrier"><geom name="hull" type="box" '
         'size=".5 .5 .5" mass="0.1"/></body></body></worldbody></mujoco>')
  row = mjfloat.Hydro(mjfloat.compile_model(xml)).summary().splitlines()[1]
  assert float(row.split()[-1]) == pytest.approx(1025.0 / (0.4**3 * 2000.0 + 0.1), rel=1e-3)


def test_a_floating_geom_on_a_mocap_body_warns():
  xml = TWO_HULLS.replace("</worldbody>", '<body name="target" mocap="true" pos="5 0 0"><geom name="marker" '
                          'type="sphere" size=".3"/></body></worldbody>')
  with pytest.warns(UserWarning, match=r"floating geoms \['marker'\] are on mocap bodies"):
    mjfloat.Hydro(mujoco.MjModel.from_xml_string(xml))


def test_two_prefixes_that_disagree_raise_and_a_near_miss_warns():
  fields = '<numeric name="a/mjfloat/points" data="300"/><numeric name="b/mjfloat/points" data="400"/>'
  with pytest.raises(ValueError, match=r"custom fields 'a/mjfloat/points' and 'b/mjfloat/points' set points differently"):
    mjfloat.Hydro(mujoco.MjModel.from_xml_string(custom_xml(fields)))
  with pytest.warns(UserWarning, match=r"custom field 'mjFloat/points' looks like an mjfloat setting but is not read"):
    mjfloat.Hydro(mujoco.MjModel.from_xml_string(custom_xml('<numeric name="mjFloat/points" data="300"/>')))


def test_a_floating_geom_on_a_body_fixed_to_the_world_warns():
  xml = TWO_HULLS.replace("</worldbody>", '<body name="pier" pos="5 0 0"><geom name="pile" type="cylinder" '
                          'size=".3 2"/></body></worldbody>')
  with pytest.warns(UserWarning, match=r"floating geoms \['pile'\] are on bodies fixed to the world"):
    mjfloat.Hydro(mujoco.MjModel.from_xml_string(xml))


# ------------------------------------------------------------------------------------------------------------
# Meshes: small OBJ/STL files written into tmp_path
# ------------------------------------------------------------------------------------------------------------

BOX_HALF = (0.5, 0.5, 0.2)
"""Half sizes of the mesh box, m: flat, so that it floats upright at 500 kg/m³."""
BOX_DENSITY = 500.0
BOX_VERTS = [(x, y, z) for x in (-BOX_HALF[0], BOX_HALF[0]) for y in (-BOX_HALF[1], BOX_HALF[1])
             for z in (-BOX_HALF[2], BOX_HALF[2])]
BOX_FACES = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1), (2, 3, 7), (2, 7, 6),
             (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]


def write_mesh(path, verts, faces):
  if str(path).endswith(".stl"):
    with open(path, "wb") as f:
      f.write(b"\0" * 80 + struct.pack("<I", len(faces)))
      for tri in faces:
        f.write(struct.pack("<3f", 0.0, 0.0, 0.0))
        for i in tri:
          f.write(struct.pack("<3f", *verts[i]))
        f.write(b"\0\0")
  else:
    with open(path, "w") as f:
      f.writelines(f"v {x:.9g} {y:.9g} {z:.9g}\n" for x, y, z in verts)
      f.writelines(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in faces)


def sliver_box():
  """The box with the edge v0–v1 split at its midpoint m: the triangle (v0, m, v1) has zero area, and the
  neighbouring face is re-triangulated through m, so the surface stays closed."""
  mid = len(BOX_VERTS)
  faces = [f for f in BOX_FACES if f != (0, 5, 1)] + [(mid, 0, 5), (1, mid, 5), (0, mid, 1)]
  return BOX_VERTS + [(-BOX_HALF[0], -BOX_HALF[1], 0.0)], faces


MESHES = {
  "closed": (BOX_VERTS, BOX_FACES),
  "open": (BOX_VERTS, BOX_FACES[:-2]),  # no top (z = +0.2) face
  "inverted": (BOX_VERTS, [f[::-1] for f in BOX_FACES]),
  "open_inverted": (BOX_VERTS, [f[::-1] for f in BOX_FACES[:-2]]),
  "one_face_flipped": (BOX_VERTS, BOX_FACES[:-1] + [BOX_FACES[-1][::-1]]),
  "sliver": sliver_box(),
  "repeated_vertex": (BOX_VERTS, BOX_FACES + [(0, 0, 1)]),
  "single_triangle": ([(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0)], [(0, 1, 2)]),
  "flat_sheet": ([(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.0, 1.0, 0.0), (0.0, 1.0, 0.0)], [(0, 1, 2), (0, 2, 3)]),
  # A catamaran's two hulls in one mesh, 1 m apart: MuJoCo's default ('legacy') mesh volume is 1.07 m³, not 0.8.
  "two_hulls": ([(x, y + s, z) for s in (1.0, -1.0) for x, y, z in BOX_VERTS],
                BOX_FACES + [tuple(i + len(BOX_VERTS) for i in f) for f in BOX_FACES]),
  # Two boxes that share one vertical edge (and its two vertices): four triangles meet on that edge.
  "bowtie": (BOX_VERTS + [(x + 1.0, y + 1.0, z) for x, y, z in BOX_VERTS[2:]],
             BOX_FACES + [tuple({0: 6, 1: 7}.get(i, i + 6) for i in f) for f in BOX_FACES]),
}
EXPLICIT_INERTIAL = '<inertial pos="0 0 0" mass="80" diaginertia="8 8 13"/>'


def mesh_xml(file, meshdir, scale=1.0, mesh_attrs="", inertial="", timestep=0.005):
  compiler = f'<compiler meshdir="{meshdir}"/>' if meshdir else ""
  return f"""<mujoco>{compiler}<option timestep="{timestep}" density="0" viscosity="0"/>
  <asset><mesh name="m" file="{file}" scale="{scale} {scale} {scale}" {mesh_attrs}/></asset>
  <worldbody><body name="float"><freejoint/>{inertial}
  <geom name="hull" type="mesh" mesh="m" density="{BOX_DENSITY}"/></body></worldbody></mujoco>"""


def settled_draft(model, data, hydro, seconds, parts, top=BOX_HALF[2]):
  """Depth (m) of the mesh box's bottom under calm water, averaged over the last 1/``parts`` of a ``seconds`` run
  from the model's initial state, whose top is ``top`` m over the body's origin; the run stays healthy."""
  z = []
  run(model, data, seconds, every=1, sample=lambda i: z.append(data.qpos[2]))
  assert_healthy(data, hydro)
  return top - np.mean(z[-(len(z) // parts):])


def check_floats_at_archimedes(model, data, hydro, scale=1.0, seconds=3.0, rtol=ARCHIMEDES_RTOL):
  draft = settled_draft(model, data, hydro, seconds, 5, top=BOX_HALF[2] * scale)
  assert draft == pytest.approx(2 * BOX_HALF[2] * scale * BOX_DENSITY / RHO, rel=rtol)


def check_floats_at_its_compiled_mass(model, data, hydro, seconds=6.0):
  """The draft of the body's mass as MuJoCo compiled it, on the waterplane of ``two_hulls``, over the last
  third of the run: its heave, of about a second's period, is lightly damped."""
  waterplane = 2 * (2 * BOX_HALF[0]) * (2 * BOX_HALF[1])
  draft = settled_draft(model, data, hydro, seconds, 3)
  assert draft == pytest.approx(model.body_mass[1] / (RHO * waterplane), rel=ARCHIMEDES_RTOL)


def check_finite(model, data, hydro, seconds=1.0):
  run(model, data, seconds)
  assert_healthy(data, hydro)


MESH_CASES = [
  Case("closed_obj", "closed box OBJ (control)", "floats at its Archimedes draft",
       dict(mesh="closed", check=check_floats_at_archimedes)),
  Case("closed_stl", "closed box STL, vertices repeated per face", "welded; floats at its Archimedes draft",
       dict(mesh="closed", fmt="stl", check=check_floats_at_archimedes)),
  Case("open", "box missing one face", "ValueError: geom 'hull' open",
       dict(mesh="open", error=r"geom 'hull': the mesh is open \(4 boundary edges\)")),
  Case("open_shell_inertia", "open box, inertia='shell'", "ValueError: geom 'hull' open",
       dict(mesh="open", mesh_attrs='inertia="shell"', error=r"geom 'hull': the mesh is open")),
  Case("open_explicit_inertial", "open box, explicit <inertial>", "ValueError: geom 'hull' open",
       dict(mesh="open", inertial=EXPLICIT_INERTIAL, error=r"geom 'hull': the mesh is open")),
  Case("open_allowed", "open box with allow_open=True", "stable (buoyancy wrong by design)",
       dict(mesh="open", inertial=EXPLICIT_INERTIAL, hydro=dict(allow_open=True), check=check_finite)),
  Case("inverted_obj", "every face reversed (MuJoCo compiles it)", "ValueError: geom 'hull' inside-out",
       dict(mesh="inverted", error=r"geom 'hull': the mesh is inside-out \(signed volume -0\.4 m³ <= 0\)")),
  Case("inverted_stl", "every face reversed, STL", "ValueError: geom 'hull' inside-out",
       dict(mesh="inverted", fmt="stl", error=r"geom 'hull': the mesh is inside-out")),
  Case("inverted_allowed", "every face reversed, allow_open=True", "ValueError: geom 'hull' inside-out",
       dict(mesh="inverted", hydro=dict(allow_open=True), error=r"geom 'hull': the mesh is inside-out .*allow_open "
            r"does not accept it: its buoyancy would point down")),  # it took a volume of −0.4 m³: it sank
  Case("open_inverted_allowed", "open box, faces reversed, allow_open=True", "ValueError: geom 'hull' inside-out",
       dict(mesh="open_inverted", hydro=dict(allow_open=True), error=r"geom 'hull': the mesh is inside-out")),
  Case("one_face_flipped", "one triangle wound the wrong way", "ValueError: geom 'hull' inconsistently wound",
       dict(mesh="one_face_flipped", error=r"geom 'hull': 3 edges are used twice in the same direction")),
  Case("bowtie", "two boxes sharing an edge", "ValueError: geom 'hull' non-manifold",
       dict(mesh="bowtie", error=r"geom 'hull': 1 edges are shared by more than two triangles \(non-manifold")),
  Case("sliver", "closed box plus a zero-area sliver triangle", "warns 'dropped 1'; floats at its draft",
       dict(mesh="sliver", warns=r"geom 'hull': dropped 1 degenerate \(zero-area\) triangles",
            check=check_floats_at_archimedes)),
  Case("sliver_stl", "the same, STL", "warns 'dropped 1'; floats at its draft",
       dict(mesh="sliver", fmt="stl", warns=r"geom 'hull': dropped 1 degenerate", check=check_floats_at_archimedes)),
  Case("repeated_vertex", "closed box plus a face (v0, v0, v1)", "warns 'dropped 1'; floats at its draft",
       dict(mesh="repeated_vertex", warns=r"geom 'hull': dropped 1 degenerate", check=check_floats_at_archimedes)),
  Case("two_hulls_legacy", "two hulls in one mesh, MuJoCo's default mesh inertia ('legacy')",
       "warns: mass from 1.07 m³, not 0.8; floats at that mass's draft",
       dict(mesh="two_hulls", warns=r"geom 'hull': MuJoCo compiled its mass and inertia under mesh inertia 'legacy' "
            r"\(MuJoCo's default\), from a volume of 1\.067 m³, where its closed mesh encloses 0\.8 m³.*1\.33 "
            r"times that density's.*inertia=\"exact\"", check=check_floats_at_its_compiled_mass)),
  Case("two_hulls_convex", "the same, inertia='convex'", "warns: mass from the hull's 1.2 m³",
       dict(mesh="two_hulls", mesh_attrs='inertia="convex"', warns=r"under mesh inertia 'convex', from a volume of "
            r"1\.2 m³", check=check_floats_at_its_compiled_mass)),
  Case("two_hulls_exact", "the same, inertia='exact'", "floats at its Archimedes draft",
       dict(mesh="two_hulls", mesh_attrs='inertia="exact"', check=check_floats_at_archimedes)),
  Case("single_triangle", "one triangle", "MuJoCo's ValueError (at least 4 vertices)",
       dict(mesh="single_triangle", error=r"at least 4 vertices required")),
  Case("single_triangle_shell", "one triangle, inertia='shell'", "MuJoCo's ValueError (at least 4 vertices)",
       dict(mesh="single_triangle", mesh_attrs='inertia="shell"', error=r"at least 4 vertices required")),
  Case("flat_sheet", "two coplanar triangles", "MuJoCo's ValueError (coplanar vertices)",
       dict(mesh="flat_sheet", inertial=EXPLICIT_INERTIAL, error=r"mesh 'm' has coplanar vertices")),
  Case("scale_1e-3", "closed box scaled by 1e-3 (1 mm)", "floats at its Archimedes draft within 3%",
       dict(mesh="closed", scale=1e-3, timestep=0.002,
            check=lambda m, d, h: check_floats_at_archimedes(m, d, h, scale=1e-3))),
  Case("scale_1e3", "closed box scaled by 1e3 (1 km)", "stays finite",
       dict(mesh="closed", scale=1e3, absolute=True, check=check_finite)),
]


@pytest.mark.parametrize("case", rows(MESH_CASES))
def test_meshes(case, tmp_path, floating):
  spec = case.data
  verts, faces = MESHES[spec["mesh"]]
  name = f"{spec['mesh']}.{spec.get('fmt', 'obj')}"
  write_mesh(tmp_path / name, verts, faces)
  file, meshdir = (tmp_path / name, None) if spec.get("absolute") else (name, tmp_path)
  xml = mesh_xml(file, meshdir, spec.get("scale", 1.0), spec.get("mesh_attrs", ""), spec.get("inertial", ""),
                 spec.get("timestep", 0.005))
  kwargs = dict(points=200, **spec.get("hydro", {}))
  if "error" in spec:
    with pytest.raises(ValueError, match=spec["error"]):
      mjfloat.Hydro(mujoco.MjModel.from_xml_string(xml), **kwargs)
    return
  if "warns" in spec:
    with pytest.warns(UserWarning, match=spec["warns"]):
      model, data, hydro = floating(xml, **kwargs)
  else:
    model, data, hydro = floating(xml, **kwargs)
  spec["check"](model, data, hydro)


@pytest.mark.parametrize("mesh_attrs, inertial", [('inertia="exact"', ""), ('inertia="shell"', ""),
                                                  ("", EXPLICIT_INERTIAL)])
def test_no_mesh_inertia_warning_for_an_exact_shell_or_explicit_inertia(tmp_path, mesh_attrs, inertial):
  """Only a mass taken from a volume other than the enclosed one warns: 'exact' takes that volume, 'shell' puts
  the mass on the surface on purpose, and an explicit <inertial> is the user's own."""
  write_mesh(tmp_path / "two_hulls.obj", *MESHES["two_hulls"])
  model = mujoco.MjModel.from_xml_string(mesh_xml("two_hulls.obj", tmp_path, mesh_attrs=mesh_attrs, inertial=inertial))
  with warnings.catch_warnings(record=True) as record:
    warnings.simplefilter("always")
    mjfloat.Hydro(model, points=200)
  assert not [w for w in record if "mesh inertia" in str(w.message)]


DECK = '<geom name="deck" type="box" size="0.4 1.2 0.05" pos="0.1 0.2 0.3" euler="0 5 10" density="{density}"/>'


@pytest.mark.parametrize("mesh_attrs, deck_density, warns",
                         [("", BOX_DENSITY, True), ('inertia="exact"', BOX_DENSITY, False), ("", 2 * BOX_DENSITY, False)],
                         ids=["legacy", "exact", "deck_of_another_density"])
def test_mesh_inertia_warning_on_a_body_of_several_geoms(tmp_path, mesh_attrs, deck_density, warns):
  """The two hulls turned and moved in their body, under a deck box: MuJoCo's mode is told by the body's centre
  of mass and inertia against its geoms' at one density; geoms of unequal density match no mode (no warning,
  as MuJoCo's masses of the geoms are not known apart)."""
  write_mesh(tmp_path / "two_hulls.obj", *MESHES["two_hulls"])
  xml = mesh_xml("two_hulls.obj", tmp_path, mesh_attrs=mesh_attrs).replace(
    '<geom name="hull" type="mesh" mesh="m"', '<geom name="hull" type="mesh" mesh="m" pos="0.2 -0.1 0" euler="3 4 30"')
  xml = xml.replace("</body></worldbody>", DECK.format(density=deck_density) + "</body></worldbody>")
  model = mujoco.MjModel.from_xml_string(xml)
  with warnings.catch_warnings(record=True) as record:
    warnings.simplefilter("always")
    mjfloat.Hydro(model, points=200)
  found = [str(w.message) for w in record if "mesh inertia" in str(w.message)]
  if warns:
    assert len(found) == 1 and re.search(r"geom 'hull': MuJoCo compiled its mass and inertia under mesh inertia "
                                          r"'legacy' .*1\.067 m³.*0\.8 m³", found[0])
  else:
    assert not found


def test_open_visual_mesh_floated_by_default_points_to_the_colliding_groups(tmp_path, floating):
  """Robot models pair colliding geoms with visual-only meshes (contype = conaffinity = 0), often open.
  Floated by default, such a mesh fails its closure check: the error says how to float the colliding
  geoms instead, and doing so works."""
  write_mesh(tmp_path / "open.obj", *MESHES["open"])
  xml = f"""<mujoco><compiler meshdir="{tmp_path}"/><option density="0" viscosity="0"/>
  <asset><mesh name="skin" file="open.obj"/></asset>
  <worldbody><body name="float"><freejoint/>
  <geom name="hull" type="box" size="{BOX_HALF[0]} {BOX_HALF[1]} {BOX_HALF[2]}" group="3" density="{BOX_DENSITY}"/>
  <geom name="skin" type="mesh" mesh="skin" group="1" contype="0" conaffinity="0" density="0"/>
  </body></worldbody></mujoco>"""
  with pytest.raises(ValueError, match=r"geom 'skin': the mesh is open .*this geom floats because the model "
                                       r"names no floating geoms.*mjfloat/groups\" data=\"3\".*groups=\[3\]"):
    mjfloat.Hydro(mujoco.MjModel.from_xml_string(xml), points=200)
  model, data, hydro = floating(xml, points=200, groups=[3])
  check_floats_at_archimedes(model, data, hydro)



def _robot_xml(tmp_path, collision_mesh: str) -> str:
  """A two-body robot as menagerie writes them: unnamed geoms, an open visual mesh per body (group 1) over a
  colliding geom (group 3) that is a box, or the same open mesh."""
  write_mesh(tmp_path / "open.obj", *MESHES["open"])
  collision = (f'<geom type="box" size="{BOX_HALF[0]} {BOX_HALF[1]} {BOX_HALF[2]}" group="3" density="{BOX_DENSITY}"/>'
               if collision_mesh == "box" else f'<geom type="mesh" mesh="skin" group="3" density="{BOX_DENSITY}"/>')
  visual = '<geom type="mesh" mesh="skin" group="1" contype="0" conaffinity="0" density="0"/>'
  return f"""<mujoco><compiler meshdir="{tmp_path}"/><option density="0" viscosity="0"/>
  <asset><mesh name="skin" file="open.obj"/></asset>
  <worldbody><body name="torso"><freejoint/>{collision}{visual}
  <body name="arm" pos="2 0 0"><joint type="hinge"/>{collision}{visual}</body></body></worldbody></mujoco>"""


def test_every_unusable_geom_is_listed_in_one_error_by_mesh_and_body(tmp_path):
  """Unnamed geoms (most robot models) are named by their mesh and body, all of them in one error, so that a
  model with many bad meshes needs one attempt, not one per mesh."""
  model = mujoco.MjModel.from_xml_string(_robot_xml(tmp_path, "box"))
  with pytest.raises(ValueError, match=r"(?s)^2 of 4 floating geoms have no usable closed surface:\n"
                                       r"  geom #1 \(mesh 'skin', body 'torso'\): the mesh is open .*allow_open=True.*\n"
                                       r"  geom #3 \(mesh 'skin', body 'arm'\): the mesh is open .*\n"
                                       r"these geoms float because the model names no floating geoms.*groups=\[3\]"):
    mjfloat.Hydro(model, points=200)


def test_suggested_colliding_groups_are_checked_and_allow_open_then_floats_them(tmp_path, floating):
  """Where the colliding geoms are open too, the error does not send the user to them as if they worked: it
  says they are not closed either and that allow_open=True floats them; doing so floats the robot."""
  model = mujoco.MjModel.from_xml_string(_robot_xml(tmp_path, "open"))
  with pytest.raises(ValueError, match=r"colliding geoms \(groups 3\) are not all closed either: 2 of 2, e.g. "
                                       r"geom #0 \(mesh 'skin', body 'torso'\); .*\(in Python, groups=\[3\], allow_open=True\)"):
    mjfloat.Hydro(model, points=200)
  _, data, hydro = floating(_robot_xml(tmp_path, "open"), points=200, groups=[3], allow_open=True)
  assert len(hydro.bodies) == 2


def test_allow_open_keeps_the_union_of_a_bodys_closed_geoms(tmp_path):
  """allow_open=True accepts the open geom, counted in full, and still takes the union of the closed ones: of
  two boxes that overlap by half, the shared half counts once (twice before, and a dense robot floated)."""
  write_mesh(tmp_path / "open.obj", *MESHES["open"])
  box = f'<geom type="box" size="{BOX_HALF[0]} {BOX_HALF[1]} {BOX_HALF[2]}" density="{BOX_DENSITY}"/>'
  xml = f"""<mujoco><compiler meshdir="{tmp_path}"/><option density="0" viscosity="0"/>
  <asset><mesh name="skin" file="open.obj"/></asset>
  <worldbody><body name="float"><freejoint/>{box}{box.replace("<geom", f'<geom pos="{BOX_HALF[0]} 0 0"')}
  <geom type="mesh" mesh="skin" pos="3 0 0" density="0"/></body></worldbody></mujoco>"""
  hydro = mjfloat.Hydro(mujoco.MjModel.from_xml_string(xml), points=200, allow_open=True)
  box_volume = 8 * BOX_HALF[0] * BOX_HALF[1] * BOX_HALF[2]
  open_surface = [s for s in hydro.surfaces if not s.closed]
  assert len(open_surface) == 1
  body = hydro.bodies[0]
  assert body.overlap == pytest.approx(box_volume / 2, rel=UNION_VOLUME_RTOL)
  assert body.volume - open_surface[0].volume == pytest.approx(1.5 * box_volume, rel=UNION_VOLUME_RTOL)



OPEN_SURFACE_FRAME_RTOL = 1e-6
"""Relative change of an open surface's volume and added mass as its geom moves in its body, and its volume
against the closed box's (seen: 1.5e-8, MuJoCo's float32 vertices;
before its holes were capped, its volume was that of tetrahedra from the body's origin: 0.42, −0.25 and
1.08 m³ for an open 0.5 m³ box at three offsets, and its heave added mass 736, 0 and 898 kg)."""


def test_an_open_surface_has_the_volume_and_added_mass_of_its_capped_solid_wherever_it_sits(tmp_path):
  """An open box (no top face, allow_open) takes the closed box's volume, exactly (its one hole is flat, and
  capped), and the same added mass at any offset of its geom in its body."""
  write_mesh(tmp_path / "open.obj", *MESHES["open"])
  results = []
  for pos in ("0 0 0", "0 0 2", "3 0 0", "0 -1 -2"):
    xml = f"""<mujoco><compiler meshdir="{tmp_path}"/><asset><mesh name="skin" file="open.obj"/></asset>
    <worldbody><body name="float"><freejoint/><geom type="mesh" mesh="skin" pos="{pos}" mass="10"/></body>
    </worldbody></mujoco>"""
    hydro = mjfloat.Hydro(mujoco.MjModel.from_xml_string(xml), points=200, allow_open=True)
    body = hydro.bodies[0]
    results.append((body.volume, np.sort(body.added_mass), np.sort(body.added_inertia)))
  box_volume = 8 * BOX_HALF[0] * BOX_HALF[1] * BOX_HALF[2]
  for volume, added_mass, added_inertia in results:
    assert volume == pytest.approx(box_volume, rel=OPEN_SURFACE_FRAME_RTOL)
    np.testing.assert_allclose(added_mass, results[0][1], atol=OPEN_SURFACE_FRAME_RTOL * results[0][1].max())
    np.testing.assert_allclose(added_inertia, results[0][2], atol=OPEN_SURFACE_FRAME_RTOL * results[0][2].max())
  assert results[0][1].min() > 0.0


def test_a_geom_repeating_another_of_its_body_counts_once_even_when_open(tmp_path):
  """A visual mesh over its identical collision copy (robot models) counts once under the union, also when
  both are open (allow_open), which no union can take: the copy, written with its triangles in another
  order and each starting at another vertex, is recognised and left out. Under overlap="sum" both count."""
  verts, faces = MESHES["open"]
  write_mesh(tmp_path / "open.obj", verts, faces)
  write_mesh(tmp_path / "copy.obj", verts, [f[1:] + f[:1] for f in faces[::-1]])
  xml = f"""<mujoco><compiler meshdir="{tmp_path}"/><option density="0" viscosity="0"/>
  <asset><mesh name="skin" file="open.obj"/><mesh name="copy" file="copy.obj"/></asset>
  <worldbody><body name="float"><freejoint/><geom type="mesh" mesh="skin" density="{BOX_DENSITY}"/>
  <geom type="mesh" mesh="copy" density="0"/></body></worldbody></mujoco>"""
  model = mujoco.MjModel.from_xml_string(xml)
  union = mjfloat.Hydro(model, points=200, allow_open=True)
  assert union.duplicate_geoms == {1: 0} and [s.geom_id for s in union.surfaces] == [0]
  summed = mjfloat.Hydro(model, points=200, allow_open=True, overlap="sum")
  assert summed.duplicate_geoms == {} and summed.bodies[0].volume == pytest.approx(2 * union.bodies[0].volume)

UNION_VOLUME_RTOL = 1e-5
"""Two boxes overlapping by half: their union's volume against the analytic one, relative (the union's
shared volume of aligned boxes is exact up to the general-position nudge, ~1e-6 of the size)."""


def test_degenerate_triangles_warning_points_at_the_users_call(tmp_path):
  """The warning of dropped zero-area triangles names the caller's line, not mjfloat's."""
  write_mesh(tmp_path / "sliver.obj", *MESHES["sliver"])
  model = mujoco.MjModel.from_xml_string(mesh_xml("sliver.obj", tmp_path))
  with pytest.warns(UserWarning, match=r"geom 'hull': dropped 1 degenerate \(zero-area\) triangles") as record:
    mjfloat.Hydro(model, points=200)
  assert [w.filename for w in record if "degenerate" in str(w.message)] == [__file__]


@pytest.mark.parametrize("density, viscosity, message", [
  (1000.0, 0.0, r"MuJoCo's fluid model is on \(opt.density=1000.0, opt.viscosity=0.0\): its forces add to "
                r"mjfloat's and count the water twice"),
  (0.0, 0.0009, r"opt.viscosity=0.0009\): its forces add to mjfloat's and count the water twice"),
  (1.225, 1.8e-05, r"opt.viscosity=1.8e-05\), a gas like air: it keeps acting under water too, .* at about "
                   r"1.2e-03 of their drag; keep it for a body that also moves through air"),
])
def test_mujoco_fluid_model_warns_as_water_counted_twice_or_as_air(density, viscosity, message):
  """MuJoCo's fluid model on: a liquid's counts the water twice; a gas's (a drone's air) only adds its own
  small drag under water, said so, with the choice left to the user."""
  model = mjfloat.compile_model(box_xml())
  model.opt.density, model.opt.viscosity = density, viscosity
  with pytest.warns(UserWarning, match=message):
    mjfloat.Hydro(model, points=200)


def test_load_warnings_point_at_the_users_call():
  """A warning of Hydro() raised through mjfloat.load named mjfloat's own line; an unnamed geom on a mocap
  body was 'geom 1', without its body."""
  xml = box_xml().replace("</worldbody>", '<body name="mark" mocap="true"><geom size=".1"/></body></worldbody>')
  with pytest.warns(UserWarning, match=r"floating geoms \['geom 1 \(body mark\)'\] are on mocap bodies") as record:
    mjfloat.load(xml, attach=False)
  assert [w.filename for w in record if "mocap" in str(w.message)] == [__file__]


def test_flex_objects_are_named_as_getting_no_hydro():
  """A flexcomp line fell through the water with no word: hydro floats geoms only."""
  xml = box_xml().replace("</worldbody>", '<flexcomp name="line" type="grid" count="8 1 1" spacing="0.1 0.1 0.1" '
                          'pos="2 0 -0.5" radius="0.03" dim="1" mass="0.05"><edge equality="true"/></flexcomp>'
                          "</worldbody>")
  model = mjfloat.compile_model(xml)
  with pytest.warns(UserWarning, match=r"flex objects \['line'\] \(cables, cloth, mooring lines from <flexcomp>\) "
                                       r"get no buoyancy or drag"):
    mjfloat.Hydro(model, points=200)


SCENERY_HFIELD = '<asset><hfield name="terrain" nrow="8" ncol="8" size="20 20 1 0.5"/></asset>'


@pytest.mark.parametrize("selection", [{}, {"groups": [0]}], ids=["default", "by_group"])
def test_scenery_does_not_float_and_bodies_beside_it_do(floating, selection):
  """A seabed plane and a heightfield, in the world and in a static body of their own (a dock placed with a
  body), a mocap body and a jointless body: planes and heightfields stay out, by default and by group, the
  others float, and the free box among them settles at its Archimedes draft."""
  box = f'type="box" size="{BOX_HALF[0]} {BOX_HALF[1]} {BOX_HALF[2]}" density="{BOX_DENSITY}"'
  xml = f"""<mujoco><option density="0" viscosity="0"/>{SCENERY_HFIELD}<worldbody>
  {SEABED}<geom type="hfield" hfield="terrain" pos="0 0 -15"/>
  <body name="dock" pos="10 0 -12"><geom type="plane" size="5 5 1"/><geom type="hfield" hfield="terrain"/></body>
  <body name="float"><freejoint/><geom name="hull" {box}/></body>
  <body name="moving_target" mocap="true" pos="4 0 0"><geom {box}/></body>
  <body name="pier" pos="-4 0 0"><geom {box}/></body></worldbody></mujoco>"""
  model, data, hydro = floating(xml, points=200, **selection)
  assert [b.name for b in hydro.bodies] == ["float", "moving_target", "pier"]
  check_floats_at_archimedes(model, data, hydro)


def test_heightfield_on_a_floating_body_is_refused_by_name():
  xml = f"""<mujoco>{SCENERY_HFIELD}<worldbody><body name="float"><freejoint/>
  <geom name="hull" type="box" size="{BOX_HALF[0]} {BOX_HALF[1]} {BOX_HALF[2]}"/>
  <geom name="terrain" type="hfield" hfield="terrain"/>
  </body></worldbody></mujoco>"""
  model = mujoco.MjModel.from_xml_string(xml)
  with pytest.raises(ValueError, match=r"geom 'terrain': a hfield has no closed surface and cannot float; leave "
                                       r"it out of mjfloat/geoms"):
    mjfloat.Hydro(model, geoms=["hull", "terrain"])
  assert [g for b in mjfloat.Hydro(model).bodies for g in b.geoms] == [0]  # by default it stays out


# ------------------------------------------------------------------------------------------------------------
# States: NaN, inf, absurd speeds, far away, airborne, deep, odd times
# ------------------------------------------------------------------------------------------------------------

STATE_BOX = (0.5, 0.5, 0.25)
"""Half sizes of the state-abuse box (500 kg/m³, 1 × 1 × 0.5 m), m."""
STATE_VOLUME = 8 * np.prod(STATE_BOX)


def state_box(floating, pos=(0.0, 0.0, 0.0), ocean=None, timestep=0.005, points=200):
  return floating(box_xml(STATE_BOX, 500.0, pos=pos, timestep=timestep), ocean=ocean, points=points)


def fft_sea():
  return mjfloat.Ocean.fft(hs=2.0, size=256.0, resolution=128)


def mild_fft_sea():
  """Short waves (k_p = 0.56 rad/m): e^{k_p·d} overflows float32 past 160 m down."""
  return mjfloat.Ocean.fft(hs=0.3, size=256.0, resolution=128)


def nan_in_step(field, index):
  def check(floating):
    model, data, hydro = state_box(floating)
    getattr(data, field)[index] = np.nan
    mujoco.mj_step(model, data)  # MuJoCo sees it first, warns and resets
    warning = mujoco.mjtWarning.mjWARN_BADQPOS if field == "qpos" else mujoco.mjtWarning.mjWARN_BADQVEL
    assert data.warning[warning].number == 1
    run(model, data, 1.0)
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    assert hydro._cpu_hook.errors == 0 and hydro.flags(data) == 0
  return check


def non_finite_in_forward(field, index, value, ocean=None):
  def check(floating):
    model, data, hydro = state_box(floating, ocean=ocean() if ocean else None)
    getattr(data, field)[index] = value
    with pytest.warns(RuntimeWarning, match="non-finite state"):
      mujoco.mj_forward(model, data)
    assert hydro.flags(data) & forces.FLAG_NAN_STATE
    assert np.all(hydro.wrench(data) == 0.0) and hydro._cpu_hook.errors == 0
    mujoco.mj_step(model, data)  # MuJoCo resets the bad state (time is left alone: reset it here)
    data.time = 0.0
    run(model, data, 0.5)
    assert np.all(np.isfinite(data.qpos)) and hydro.flags(data) == 0
  return check


def nan_time(floating):
  ocean = fft_sea()
  eta0 = float(ocean.height(np.zeros((1, 2)), 0.0)[0])
  model, data, hydro = state_box(floating, pos=(0.0, 0.0, eta0), ocean=ocean)
  data.time = np.nan
  with pytest.warns(RuntimeWarning, match="non-finite state"):
    mujoco.mj_forward(model, data)
  assert hydro.flags(data) & forces.FLAG_NAN_STATE
  assert np.all(hydro.wrench(data) == 0.0) and hydro._cpu_hook.errors == 0
  data.time = 0.0
  mujoco.mj_forward(model, data)
  assert hydro.flags(data) == 0 and hydro.wrench(data)[1, 2] > 0


def shot_down(floating):
  model, data, hydro = state_box(floating)
  data.qvel[2] = -HUGE_SPEED
  speeds = []
  run(model, data, 1.0, every=1, sample=lambda i: speeds.append(np.linalg.norm(data.qvel[:3])))
  assert_healthy(data, hydro)
  assert max(speeds) < HUGE_SPEED and speeds[-1] < HUGE_SPEED_SETTLED


def skimming(floating):
  """Sideways at the surface at 1e4 m/s: one step in the water spins the box up (~500 rad/s at 3e3 m/s), then
  it flies; MuJoCo's explicit Euler cannot integrate that free tumble and may reset the data (it does so
  without mjfloat for the same spin). What must hold: hydro raises no flag and fails no call, the water slows
  the box, and MuJoCo's state never holds a NaN."""
  model, data, hydro = state_box(floating)
  data.qvel[0] = HUGE_SPEED
  mujoco.mj_step(model, data)
  assert np.linalg.norm(data.qvel[:3]) < HUGE_SPEED
  for _ in range(steps_for(model, 0.5)):
    mujoco.mj_step(model, data)
    assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
  assert hydro._cpu_hook.errors == 0 and hydro._cpu_hook.nan_steps == 0


def overflow_speed(floating):
  model, data, hydro = state_box(floating)
  data.qvel[2] = -OVERFLOW_SPEED
  with pytest.warns(RuntimeWarning, match=r"non-finite state or force .*flags 2"):
    mujoco.mj_forward(model, data)
  assert hydro.flags(data) == forces.FLAG_NAN_FORCE
  assert np.all(hydro.wrench(data) == 0.0)


def float_height(floating, x, ocean=None, seconds=8.0):
  model, data, hydro = state_box(floating, pos=(x, 0.0, 0.0), ocean=ocean)
  z = []
  run(model, data, seconds, every=1, sample=lambda i: z.append(data.qpos[2]))
  assert_healthy(data, hydro)
  return np.mean(z[-steps_for(model, 2.0):]), model, data, hydro


def far_calm(floating):
  here, *_ = float_height(floating, 0.0)
  far, *_ = float_height(floating, 1e6)
  assert here == pytest.approx(STATE_BOX[2] - 2 * STATE_BOX[2] * 500.0 / RHO, abs=DRAFT_ATOL)
  assert far == pytest.approx(here, abs=FAR_DRAFT_ATOL)


def far_fft(floating):
  ocean = fft_sea()
  x = 1e6
  eta0 = float(ocean.height(np.array([[x, 0.0]]), 0.0)[0])
  model, data, hydro = state_box(floating, pos=(x, 0.0, eta0), ocean=ocean)
  gap = []
  run(model, data, 8.0, every=20, sample=lambda i: gap.append(data.xipos[1, 2] - surface_at(ocean, data)))
  assert_healthy(data, hydro)
  assert np.max(np.abs(gap)) < SURFACE_BAND


def beyond_range(floating):
  """Past ±POSITION_LIMIT float32 spaces positions metres apart and a Gerstner wave's phase k·x is noise: the
  box, set on the surface, had been taken for fully submerged (2.6 times its buoyancy) without a flag."""
  ocean = mjfloat.Ocean.gerstner([mjfloat.GerstnerWave(amplitude=0.5, wavelength=100.0, direction=0.0)])
  model, data, hydro = state_box(floating, pos=(1e8, 0.0, 0.0), ocean=ocean)
  with pytest.warns(RuntimeWarning, match=r"non-finite state .*beyond ±1e\+07 m counts as not finite"):
    mujoco.mj_forward(model, data)
  assert hydro.flags(data) & forces.FLAG_NAN_STATE
  assert np.all(hydro.wrench(data) == 0.0) and hydro._cpu_hook.errors == 0
  data.qpos[0] = 0.0
  mujoco.mj_forward(model, data)
  assert hydro.flags(data) == 0 and hydro.wrench(data)[1, 2] > 0


def airborne(floating):
  model, data, hydro = state_box(floating, pos=(0.0, 0.0, 100.0), ocean=fft_sea())
  data.qvel[:] = [3.0, -2.0, -1.0, 0.5, 0.2, 0.1]
  mujoco.mj_forward(model, data)
  assert np.all(hydro.wrench(data) == 0.0) and hydro.submerged(data)[0] == 0.0 and hydro.flags(data) == 0


def deep(ocean_factory, horizontal_tol):
  def check(floating):
    ocean = ocean_factory()
    model, data, hydro = state_box(floating, pos=(0.0, 0.0, -1000.0), ocean=ocean)
    mujoco.mj_forward(model, data)
    wrench = hydro.wrench(data)[1]
    weight = RHO * G * STATE_VOLUME
    assert wrench[2] == pytest.approx(weight, rel=DEEP_BUOYANCY_RTOL)
    assert hydro.submerged(data)[0] == 1.0 and hydro.flags(data) == 0
    if horizontal_tol is not None:
      assert np.all(np.abs(wrench[:2]) <= horizontal_tol * weight)
    run(model, data, 0.5)
    assert_healthy(data, hydro)
  return check


@pytest.mark.parametrize("depth", [5.0, 2000.0, 10000.0])
def test_a_deep_neutrally_buoyant_body_feels_its_weight_and_no_torque(depth):
  """Each water-plane cone began on the plane a depth above (its terms cancelled to float32's round-off of the
  depth: buoyancy 1e-5–6e-5 off, torques up to 5.7 kN·m on this 4 kN box at 10 km), and the added mass took
  the pressure's finite differences of heads a depth long (0.6% of the buoyancy at 5 km)."""
  xml = """<mujoco><option timestep="0.005" density="0" viscosity="0"/><worldbody>
  <body name="b"><freejoint/><geom type="box" size="0.5 0.5 0.2" density="1025"/></body></worldbody></mujoco>"""
  model = mjfloat.compile_model(xml)
  with mjfloat.Hydro(model, ocean=mjfloat.Ocean.calm(), seed=0) as hydro:
    data = mujoco.MjData(model)
    start = np.array([0.3, 0.2, -depth, 0.9, 0.1, 0.3, 0.2])
    data.qpos[:] = start
    mujoco.mj_forward(model, data)
    weight = RHO * G * hydro.bodies[0].volume
    wrench = hydro.wrench(data)[1]
    assert wrench[2] == pytest.approx(weight, rel=DEEP_NEUTRAL_RTOL)
    assert np.all(np.abs(wrench[3:]) < DEEP_NEUTRAL_RTOL * weight * 0.5)  # against the box's half width
    for _ in range(2000):
      mujoco.mj_step(model, data)
    assert np.abs(data.qpos[:3] - start[:3]).max() < DEEP_NEUTRAL_DRIFT


def negative_time(floating):
  model, data, hydro = state_box(floating, ocean=fft_sea())
  data.time = -5.0
  run(model, data, 2.0)
  assert_healthy(data, hydro)


def late_time(start):
  """The sea and the random points must keep changing from step to step at a late simulation time."""
  def check(floating):
    ocean = fft_sea()
    model, data, hydro = state_box(floating, pos=(0.0, 0.0, LATE_TIME_DEPTH), ocean=ocean, points=50)
    data.qvel[:] = [1.0, 0.5, 0.0, 0.0, 0.0, 0.3]
    heights, wrenches = [], []
    for k in range(20):
      data.time = start + k * model.opt.timestep
      mujoco.mj_forward(model, data)
      heights.append(float(ocean.height(np.zeros((1, 2)), data.time)[0]))
      wrenches.append(tuple(hydro.wrench(data)[1]))
    assert hydro._cpu_hook.errors == 0, hydro._cpu_hook.last_error
    assert len(set(heights)) >= LATE_TIME_DISTINCT * len(heights)
    assert len(set(wrenches)) >= LATE_TIME_DISTINCT * len(wrenches)
  return check


STATE_CASES = [
  Case("nan_qvel_step", "NaN in qvel, then mj_step", "MuJoCo resets; finite; no hydro flag", nan_in_step("qvel", 0)),
  Case("nan_qpos_step", "NaN in qpos, then mj_step", "MuJoCo resets; finite; no hydro flag", nan_in_step("qpos", 2)),
  Case("inf_qvel_forward", "inf in qvel, mj_forward", "FLAG_NAN_STATE, zero wrench, recovers",
       non_finite_in_forward("qvel", 3, np.inf)),
  Case("nan_quaternion_forward", "NaN quaternion, mj_forward", "FLAG_NAN_STATE, zero wrench, recovers",
       non_finite_in_forward("qpos", 4, np.nan)),
  Case("nan_qvel_forward_fft", "NaN in qvel on an FFT sea", "FLAG_NAN_STATE, zero wrench, recovers",
       non_finite_in_forward("qvel", 0, np.nan, fft_sea)),
  Case("nan_time_fft", "data.time = NaN on an FFT sea", "FLAG_NAN_STATE, zero wrench, no callback error",
       nan_time),
  Case("shot_down_1e4", "1e4 m/s straight down, half in calm water", "healthy; slowed; < 10 m/s after 1 s",
       shot_down),
  Case("skimming_1e4", "1e4 m/s sideways at the surface", "finite; slowed; no hydro flag", skimming),
  Case("overflow_1e20", "1e20 m/s (float32 drag overflows)", "FLAG_NAN_FORCE, zero wrench", overflow_speed),
  Case("far_calm_1e6", "x = 1e6 m, calm", "floats at the height it has at x = 0", far_calm),
  Case("far_fft_1e6", "x = 1e6 m on an FFT sea (periodic patch)", "healthy; within 2 m of the surface", far_fft),
  Case("beyond_range_1e8", "x = 1e8 m on a Gerstner sea (float32 positions 8 m apart)",
       "FLAG_NAN_STATE, zero wrench, a warning naming the range; recovers", beyond_range),
  Case("airborne_100m", "100 m up, moving, FFT sea", "zero wrench, submerged 0", airborne),
  Case("deep_calm_1000m", "−1000 m, calm", "Fz = ρgV within 1e-3, no horizontal force",
       deep(mjfloat.Ocean.calm, DEEP_HORIZONTAL_CALM)),
  Case("deep_fft_1000m", "−1000 m, FFT sea", "Fz = ρgV within 1e-3", deep(fft_sea, None)),
  Case("deep_mild_fft_1000m", "−1000 m under a sea of Hs 0.3 m (k_p·d = 560)", "Fz = ρgV within 1e-3, no flag",
       deep(mild_fft_sea, None)),
  Case("negative_time_fft", "data.time = −5 s on an FFT sea", "healthy", negative_time),
  Case("time_1e4s_fft", "t = 1e4 s (2.8 h) on an FFT sea", "sea and random points change every step",
       late_time(1e4)),
  Case("time_1e5s_fft", "t = 1e5 s (28 h) on an FFT sea", "sea and random points change every step",
       late_time(1e5)),
  Case("time_3e8s_fft", "t = 3e8 s (9.5 years, e.g. an epoch clock) on an FFT sea", "hydro still evaluates",
       late_time(3e8)),
]


@pytest.mark.parametrize("case", rows(STATE_CASES))
def test_states(case, floating):
  case.data(floating)


# ------------------------------------------------------------------------------------------------------------
# Sea states: Hs 0 to 15 m
# ------------------------------------------------------------------------------------------------------------

SEA_SECONDS = 30.0
"""Simulated time of each sea state, s."""

SEA_CASES = [Case("hs_0_calm", "Hs 0: Ocean.calm()", "healthy; floats", 0.0)] + [
  Case(f"hs_{hs:g}", f"Hs {hs:g} m FFT, patch >= 2 peak wavelengths", "healthy; within 2 m of the surface", hs)
  for hs in (0.5, 2.0, 5.0, 10.0, 15.0)]


@pytest.mark.parametrize("case", rows(SEA_CASES))
def test_sea_states(case, floating):
  ocean = sea(case.data) if case.data else mjfloat.Ocean.calm()
  eta0 = float(ocean.height(np.zeros((1, 2)), 0.0)[0])
  model, data, hydro = state_box(floating, pos=(0.0, 0.0, eta0), ocean=ocean)
  gap = []
  run(model, data, SEA_SECONDS, every=20, sample=lambda i: gap.append(data.xipos[1, 2] - surface_at(ocean, data)))
  assert_healthy(data, hydro)
  assert np.max(np.abs(gap)) < SURFACE_BAND


def test_zero_hs_fft_is_refused():
  with pytest.raises(ValueError, match=r"hs must be in \[0\.01, 30\.0\], got 0\.0"):
    mjfloat.Ocean.fft(hs=0.0)


# ------------------------------------------------------------------------------------------------------------
# Bodies: very light foam and steel
# ------------------------------------------------------------------------------------------------------------

DROP_HEIGHT = 1.0
"""Height of the box bottom above calm water at release, m."""

BODY_CASES = [
  Case("foam_15", "15 kg/m³ foam box dropped from 1 m", "healthy; never faster than entry; floats at its draft",
       dict(density=15.0)),
  Case("foam_30", "30 kg/m³ foam box dropped from 1 m", "healthy; never faster than entry; floats at its draft",
       dict(density=30.0)),
  Case("steel_7800", "7800 kg/m³ steel box dropped from 1 m", "healthy; rests on the seabed at z = −10; Fz = ρgV",
       dict(density=7800.0)),
  Case("foam_plate_30_dt10", "5 cm plate of 30 kg/m³ foam dropped from 1 m, dt 10 ms",
       "healthy; never faster than entry; floats at its draft", dict(density=30.0, half=0.025, timestep=0.01)),
  Case("plate_100_dt5", "2 cm plate of 100 kg/m³ dropped from 0.46 m (3 m/s), dt 5 ms",
       "healthy; never faster than entry; floats at its draft", dict(density=100.0, half=0.01, drop=0.46)),
]


@pytest.mark.parametrize("case", rows(BODY_CASES))
def test_bodies(case, floating):
  spec = dict(half=STATE_BOX[2], timestep=0.005, drop=DROP_HEIGHT) | case.data
  density, half, drop = spec["density"], spec["half"], spec["drop"]
  size = (STATE_BOX[0], STATE_BOX[1], half)
  model, data, hydro = floating(box_xml(size, density, pos=(0.0, 0.0, drop + half), timestep=spec["timestep"],
                                        extra=SEABED), points=200)
  speeds = []
  run(model, data, 8.0, every=1, sample=lambda i: speeds.append(np.linalg.norm(data.qvel[:3])))
  assert_healthy(data, hydro)
  if density < RHO:
    assert max(speeds) <= SPEED_OVERSHOOT * math.sqrt(2 * G * drop)
    assert np.mean(speeds[-steps_for(model, 1.0):]) < FOAM_REST_SPEED
    assert data.qpos[2] == pytest.approx(half - 2 * half * density / RHO, abs=DRAFT_ATOL)
  else:
    assert data.qpos[2] == pytest.approx(SEABED_Z + half, abs=SEABED_REST_ATOL)
    mujoco.mj_forward(model, data)
    assert hydro.wrench(data)[1, 2] == pytest.approx(RHO * G * STATE_VOLUME, rel=DEEP_BUOYANCY_RTOL)


# ------------------------------------------------------------------------------------------------------------
# Time steps: the boat on an FFT sea from 0.5 to 20 ms
# ------------------------------------------------------------------------------------------------------------

DT_SECONDS = 6.0
"""Simulated time of each time step case, s."""

DT_CASES = [Case(f"dt_{1e3 * dt:g}ms", f"boat at dt = {1e3 * dt:g} ms on Hs 2 m",
                 "healthy; COM within 2 m of the surface", dt) for dt in (0.0005, 0.001, 0.005, 0.01, 0.02)]


@pytest.mark.parametrize("case", rows(DT_CASES))
def test_time_steps(case, models_dir):
  ocean = fft_sea()
  model = mujoco.MjModel.from_xml_path(str(models_dir / "boat.xml"))
  model.opt.timestep = case.data
  with mjfloat.Hydro(model, ocean=ocean, seed=0).attach() as hydro:
    data = mujoco.MjData(model)
    gap = []
    run(model, data, DT_SECONDS, every=steps_for(model, 0.1),
        sample=lambda i: gap.append(data.xipos[1, 2] - surface_at(ocean, data)))
    assert_healthy(data, hydro)
    assert np.max(np.abs(gap)) < SURFACE_BAND


def test_timestep_changed_after_attach_still_draws_new_points_every_step(floating):
  model, data, hydro = state_box(floating, points=50)
  model.opt.timestep = 0.0005
  data.qvel[:] = [1.0, 0.5, 0.0, 0.0, 0.0, 0.3]
  wrenches = set()
  for k in range(20):
    data.time = k * model.opt.timestep
    mujoco.mj_forward(model, data)
    wrenches.add(tuple(hydro.wrench(data)[1]))
  assert len(wrenches) == 20


GRAVITY_RTOL = 1e-5
"""Buoyancy of a fully submerged box on calm water against ρ·g·V for the model's current gravity (float32)."""


def test_buoyancy_follows_the_models_gravity_changed_after_attach_and_vanishes_when_disabled(floating):
  """Domain randomization of gravity: buoyancy is ρ·g·V for the gravity of the step, not of the attach."""
  model, data, hydro = state_box(floating, pos=(0.0, 0.0, -3.0), points=50)
  for g in (9.81, 1.62, 24.79):
    model.opt.gravity[:] = (0.0, 0.0, -g)
    mujoco.mj_forward(model, data)
    assert hydro.wrench(data)[1, 2] == pytest.approx(RHO * g * STATE_VOLUME, rel=GRAVITY_RTOL)
  model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_GRAVITY
  mujoco.mj_forward(model, data)
  assert abs(hydro.wrench(data)[1, 2]) < GRAVITY_RTOL * RHO * 9.81 * STATE_VOLUME


def test_geometry_and_mass_changed_after_attach_are_followed(floating):
  """Domain randomization on the CPU path: a resized geom displaces its new volume, a geom moved in its body
  pushes at its new place (torque ρ·g·V·offset about the COM), and the drag step's inertia is the new mass."""
  model, data, hydro = state_box(floating, pos=(0.0, 0.0, -3.0), points=50)
  model.geom_size[0] = np.array(STATE_BOX) / 2
  mujoco.mj_forward(model, data)
  assert hydro.wrench(data)[1, 2] == pytest.approx(RHO * 9.81 * STATE_VOLUME / 8, rel=GRAVITY_RTOL)
  model.geom_size[0] = STATE_BOX
  model.geom_pos[0] = (0.3, 0.0, 0.0)
  mujoco.mj_forward(model, data)
  lift = RHO * 9.81 * STATE_VOLUME
  assert hydro.wrench(data)[1, 4] == pytest.approx(-0.3 * lift, rel=GRAVITY_RTOL)
  model.body_mass[1] *= 0.25
  mujoco.mj_forward(model, data)
  assert hydro._host["hbody_rigid_mass"][0] == pytest.approx(model.body_mass[1:].sum(), rel=1e-6)
  model.geom_pos[0] = 0.0
  model.geom_type[0] = mujoco.mjtGeom.mjGEOM_SPHERE  # radius 0.5: it kept the box's buoyancy
  mujoco.mj_forward(model, data)
  assert hydro.wrench(data)[1, 2] == pytest.approx(RHO * 9.81 * 4 / 3 * np.pi * 0.5**3, rel=GRAVITY_RTOL)


# ------------------------------------------------------------------------------------------------------------
# Callback hygiene: memory, caches, attach cycles
# ------------------------------------------------------------------------------------------------------------


def rss_mb() -> float:
  with open("/proc/self/statm") as f:
    return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def test_memory_does_not_grow_over_1e5_steps(floating):
  model, data, _ = floating(box_xml(pos=(0.0, 0.0, 0.05)), points=50)
  for _ in range(MEMORY_WARMUP_STEPS):
    mujoco.mj_step(model, data)
  before = rss_mb()
  for _ in range(MEMORY_STEPS):
    mujoco.mj_step(model, data)
  assert rss_mb() - before < MEMORY_GROWTH_MB
  assert np.all(np.isfinite(data.qpos))


def test_short_lived_mjdata_do_not_pile_up(floating):
  from mjfloat import cpu

  model, _, hydro = floating(box_xml(pos=(0.0, 0.0, 0.05)), points=50)
  mujoco.mj_step(model, mujoco.MjData(model))
  gc.collect()
  before = rss_mb()
  for _ in range(CHURN_DATAS):
    mujoco.mj_step(model, mujoco.MjData(model))
  gc.collect()
  assert rss_mb() - before < CHURN_GROWTH_MB
  hook = hydro._cpu_hook
  assert len(hook.views) <= cpu._VIEW_CACHE and len(hook.results) <= cpu._RESULT_CACHE


def test_attach_detach_cycles_leave_nothing_behind():
  from mjfloat import cpu

  before_cb = mujoco.get_mjcb_passive()
  before = None
  for i in range(ATTACH_CYCLES):
    model = mujoco.MjModel.from_xml_string(box_xml(pos=(0.0, 0.0, 0.05)))
    hydro = mjfloat.Hydro(model, points=50).attach()
    data = mujoco.MjData(model)
    mujoco.mj_step(model, data)
    assert hydro.wrench(data)[1, 2] > 0
    hydro.detach()
    del model, data, hydro
    gc.collect()
    if i == 0:
      before = rss_mb()
  assert rss_mb() - before < ATTACH_GROWTH_MB
  assert not cpu._registry and mujoco.get_mjcb_passive() is before_cb


# ------------------------------------------------------------------------------------------------------------
# Seeds: different seeds, statistically equal results
# ------------------------------------------------------------------------------------------------------------


def mean_draft(floating, ocean, seed):
  """Mean submerged depth (submerged fraction × height) of the state box over SEED_SECONDS, and its z(t)."""
  eta0 = float(ocean.height(np.zeros((1, 2)), 0.0)[0])
  model, data, hydro = floating(box_xml(STATE_BOX, 500.0, pos=(0.0, 0.0, eta0)), ocean=ocean, points=50, seed=seed)
  z, sub = [], []

  def sample(i):
    z.append(data.qpos[2])
    sub.append(hydro.submerged(data)[0])

  run(model, data, SEED_SECONDS, every=SEED_SAMPLE_EVERY, sample=sample)
  assert_healthy(data, hydro)
  hydro.detach()
  settle = steps_for(model, 2.0) // SEED_SAMPLE_EVERY
  return 2 * STATE_BOX[2] * np.mean(sub[settle:]), np.array(z)


def test_hydro_seeds_give_equal_statistics_and_different_trajectories(floating):
  ocean = mjfloat.Ocean.fft(hs=1.0, size=128.0, resolution=64)
  results = [mean_draft(floating, ocean, seed) for seed in SEEDS]
  drafts = [d for d, _ in results]
  assert np.ptp(drafts) < SEED_DRAFT_ATOL
  for _, z in results[1:]:
    assert not np.array_equal(z, results[0][1])


def test_ocean_seeds_give_equal_statistics_and_different_trajectories(floating):
  results = [mean_draft(floating, mjfloat.Ocean.fft(hs=1.0, size=128.0, resolution=64, seed=s), 0) for s in SEEDS]
  drafts = [d for d, _ in results]
  assert np.ptp(drafts) < OCEAN_SEED_DRAFT_ATOL
  assert np.all(np.abs(np.array(drafts) - 2 * STATE_BOX[2] * 500.0 / RHO) < OCEAN_SEED_DRAFT_ATOL)
  for _, z in results[1:]:
    assert np.max(np.abs(z - results[0][1])) > SEED_DRAFT_ATOL


THROWN_SETTLED_SPEED = 2.0
"""Largest speed (m/s) of a thrown foam body 20 s after it hits the water (thrown at 11.6 m/s)."""


@pytest.mark.parametrize("sea", ["calm", "fft_14ms"])
@pytest.mark.parametrize("timestep", [0.002, 0.01])
@pytest.mark.parametrize("shape, size", [("ellipsoid", "0.6 0.1 0.03"), ("capsule", "0.04 0.5")],
                         ids=["flat_ellipsoid", "thin_rod"])
def test_thrown_light_foam_bodies_stay_healthy(floating, shape, size, timestep, sea):
  """30 kg/m³ foam, a flat ellipsoid (added mass 100 times its own, very unequal over directions) and a thin
  rod, thrown tumbling into the water. Their added mass's velocity terms (Munk moment, the light direction's
  coupling) and the lift's stiffness across the flow are far beyond what one explicit step resolves; both
  made MuJoCo reset its state before they were made stable (the rod spun up to 170 rad/s at 10 ms)."""
  ocean = mjfloat.Ocean.calm() if sea == "calm" else mjfloat.Ocean.fft(wind_speed=14.0, resolution=128, size=128.0)
  xml = f"""<mujoco><option timestep="{timestep}"/><worldbody><body pos="0 0 0.5" euler="10 20 30"><freejoint/>
    <geom type="{shape}" size="{size}" density="30"/></body></worldbody></mujoco>"""
  model, data, hydro = floating(xml, ocean=ocean)
  data.qvel[:] = [10.0, 3.0, -5.0, 5.0, -8.0, 2.0]
  run(model, data, 20.0)
  assert_healthy(data, hydro)
  assert np.linalg.norm(data.qvel[:3]) < THROWN_SETTLED_SPEED
