"""Hydro configuration carried by the MJCF itself, in ``<custom>`` fields under the ``mjfloat/`` prefix.

    <custom>
      <text name="mjfloat/geoms" data="hull keel"/>     floating geoms by name (default: every geom of every
      <numeric name="mjfloat/groups" data="0 2"/>       body but the world), or by geom group
      <numeric name="mjfloat/points" data="500"/>       surface points per body and step
      <numeric name="mjfloat/density" data="1025"/>     water density, kg/m³
      <numeric name="mjfloat/drag" data="1 0.1 1"/>     a, b, c of C_drag = a·cos α + b, C_lift = c·sin 2α
      <text name="mjfloat/overlap" data="union"/>       union | sum: volume shared by geoms of a body
      <text name="mjfloat/pressure" data="linear"/>     linear | hydrostatic: wave pressure with depth
      <text name="mjfloat/ocean" data="fft"/>           calm | fft | gerstner
      <numeric name="mjfloat/wind_speed" data="10"/>    … and the other ocean parameters below
    </custom>

Python arguments to ``mjfloat.Hydro`` or ``mjfloat.load`` override the file.
"""

from __future__ import annotations

import warnings

import mujoco
import numpy as np

from mjfloat import surface
from mjfloat.ocean import Ocean
from mjfloat.types import OVERLAP_RULES, PRESSURE_MODELS, GerstnerWave

PREFIX = "mjfloat/"
MAX_LISTED = 8
"""Geoms named in one warning; the rest are elided."""

# key: (kind, expected count or None for any, description)
NUMERIC_KEYS = {
  "points": (1, "surface points per body (int >= 1)"),
  "points_per_area": (1, "surface points per m² (> 0), instead of points"),
  "min_points_per_geom": (1, "points every floating geom gets at least (int >= 1)"),
  "density": (1, "water density, kg/m³"),
  "drag": (3, "drag a, drag b, lift c"),
  "added_mass": (1, "1 to add the added mass (potential flow around each body), 0 to leave it out"),
  "radiation_damping": (1, "1 to damp heave, pitch and roll by the radiated waves, 0 to leave it out"),
  "seed": (1, "seed of the random surface points (int >= 0)"),
  "groups": (None, "geom groups that float"),
  "wind_speed": (1, "FFT ocean wind speed at 19.5 m, m/s"),
  "hs": (1, "FFT ocean significant wave height, m"),
  "wind_direction": (1, "FFT ocean wave direction, degrees"),
  "resolution": (1, "FFT grid cells per edge, a power of two in [64, 1024]"),
  "size": (1, "FFT patch edge, m"),
  "choppiness": (1, "FFT horizontal displacement scale"),
  "ocean_seed": (1, "FFT ocean seed (int >= 0)"),
  "ocean_dt": (1, "FFT refresh interval, s"),
  "spreading": (1, "FFT directional spreading exponent s of cos^2s((θ − θ_w)/2), in [0, 100]"),
  "gamma": (1, "JONSWAP peak enhancement factor, in [1, 10]"),
  "depth_layers": (1, "FFT fields per wave component under the surface, 1 (default) or 0 (the peak's decay)"),
  "level": (1, "mean water level, m"),
  "waves": (None, "Gerstner waves, 5 numbers each: amplitude wavelength direction phase steepness"),
}
TEXT_KEYS = {
  "geoms": "floating geom names, space separated",
  "ocean": "calm | fft | gerstner",
  "spectrum": "pierson_moskowitz | jonswap",
  "overlap": "union | sum",
  "pressure": "linear | hydrostatic",
}
OCEAN_KINDS = ("calm", "fft", "gerstner")
FFT_KEYS = ("wind_speed", "hs", "wind_direction", "resolution", "size", "choppiness", "ocean_seed", "ocean_dt",
            "spectrum", "spreading", "gamma", "depth_layers")
INT_KEYS = ("points", "min_points_per_geom", "seed", "resolution", "ocean_seed")
FLAG_KEYS = ("added_mass", "radiation_damping", "depth_layers")


def _names(model: mujoco.MjModel, obj: int, count: int):
  for i in range(count):
    yield i, mujoco.mj_id2name(model, obj, i) or ""


GEOM_PREFIXES = "geom_prefixes"
"""``read_custom``'s entry (not a field) for the prefixes whose ``mjfloat/geoms`` chose geoms: "" for the
model's own, "boat/" for a child attached with that prefix."""


def owned_by(model: mujoco.MjModel, body: int, prefixes: set) -> bool:
  """Whether ``body`` came with a child attached under one of ``prefixes`` (non-empty; ``MjSpec.attach``
  prefixes the names of the bodies it attaches): by its name, or an unnamed body by its nearest named
  ancestor's."""
  while body > 0 and not model.body(body).name:
    body = int(model.body_parentid[body])
  name = model.body(body).name if body > 0 else ""
  return any(p and name.startswith(p) for p in prefixes)


def _field_key(name: str) -> tuple[str, str] | None:
  """(prefix, key) of a custom field named ``[prefix]mjfloat/key``, or None. A model composed with
  ``MjSpec.attach(prefix="boat/")`` names its child's fields ``boat/mjfloat/…``; dm_control's mjcf, which
  forbids '/' in identifiers unless ``escape_separators=True``, writes ``mjfloat\\…``."""
  normal = name.replace("\\", "/")
  at = normal.rfind(PREFIX)
  if at < 0 or (at > 0 and normal[at - 1] != "/"):
    if "mjfloat" in name.lower():
      warnings.warn(f"custom field '{name}' looks like an mjfloat setting but is not read: mjfloat reads fields "
                    f"named {PREFIX}<key> (after a prefix ending in '/', as MjSpec.attach adds)", stacklevel=3)
    return None
  return normal[:at], normal[at + len(PREFIX):]


def _unknown_field(name: str, key: str) -> ValueError:
  """The error for a custom field whose key mjfloat does not know, with the known keys."""
  known = sorted(NUMERIC_KEYS) + sorted(TEXT_KEYS)
  stem = max((k for k in known if key.startswith(k)), key=len, default=None)
  suffix = (f" (if '{key[len(stem):]}' is a suffix of MjSpec.attach: mjfloat reads prefixed fields only, so "
            "attach with prefix= alone)") if stem else ""
  return ValueError(f"unknown custom field '{name}'{suffix}; known mjfloat/ keys: {known}")


def ocean_kind(cfg: dict) -> str:
  """The ocean a configuration (``read_custom``'s dict) describes: its mjfloat/ocean, else an FFT sea where it
  gives a sea state (wind_speed or hs), else calm water."""
  return cfg.get("ocean", "fft" if ("wind_speed" in cfg or "hs" in cfg) else "calm")


def read_custom(model: mujoco.MjModel) -> dict:
  """The ``mjfloat/`` fields of a compiled model as a dict of Python values; raises ValueError naming
  the field for an unknown key or a value of the wrong type or count. Fields under a prefix (``boat/mjfloat/…``,
  from ``MjSpec.attach``) count too: their ``geoms`` name the geoms with that prefix, and the fields of several
  prefixes must agree, but for their geoms, which all float."""
  fields: list[tuple[str, str, str, object]] = []  # (field name, prefix, key, value)
  for i, name in _names(model, mujoco.mjtObj.mjOBJ_NUMERIC, model.nnumeric):
    split = _field_key(name)
    if split is None:
      continue
    prefix, key = split
    if key in TEXT_KEYS:
      raise ValueError(f"custom field '{name}' must be a <text> element ({TEXT_KEYS[key]}), not <numeric>")
    if key not in NUMERIC_KEYS:
      raise _unknown_field(name, key)
    adr, size = model.numeric_adr[i], model.numeric_size[i]
    values = np.array(model.numeric_data[adr:adr + size], float)
    count, what = NUMERIC_KEYS[key]
    if count is not None and len(values) != count:
      raise ValueError(f"custom field '{name}' needs {count} number(s) ({what}), got {len(values)}: {values.tolist()}")
    if not np.all(np.isfinite(values)):
      raise ValueError(f"custom field '{name}' must be finite ({what}), got {values.tolist()}")
    if key in INT_KEYS or key == "groups":
      if np.any(values != np.floor(values)):
        got = values[0] if len(values) == 1 else values.tolist()
        raise ValueError(f"custom field '{name}' must be an integer ({what}), got {got}")
    if key in FLAG_KEYS and values[0] not in (0.0, 1.0):
      raise ValueError(f"custom field '{name}' must be 0 or 1 ({what}), got {values[0]}")
    value = (bool(values[0]) if key in FLAG_KEYS else int(values[0]) if key in INT_KEYS
             else float(values[0]) if count == 1 else values)
    fields.append((name, prefix, key, value))
  for i, name in _names(model, mujoco.mjtObj.mjOBJ_TEXT, model.ntext):
    split = _field_key(name)
    if split is None:
      continue
    prefix, key = split
    if key in NUMERIC_KEYS:
      raise ValueError(f"custom field '{name}' must be a <numeric> element ({NUMERIC_KEYS[key][1]}), not <text>")
    if key not in TEXT_KEYS:
      raise _unknown_field(name, key)
    adr, size = model.text_adr[i], model.text_size[i]
    text = bytes(model.text_data[adr:adr + size]).split(b"\0")[0].decode()
    fields.append((name, prefix, key, " ".join(prefix + g for g in text.split()) if key == "geoms" else text))
  out: dict = {}
  set_by: dict = {}
  for name, prefix, key, value in fields:
    if key == "geoms":
      out.setdefault(GEOM_PREFIXES, set()).add(prefix)
    if key == "geoms" and key in out:
      out[key] += " " + value
    elif key in out and not np.array_equal(out[key], value):
      raise ValueError(f"custom fields '{set_by[key]}' and '{name}' set {key} differently ({out[key]!r} and "
                       f"{value!r}); one model has one hydro setting of each: keep one")
    else:
      out[key] = value
    set_by.setdefault(key, name)
  if "geoms" in out and "groups" in out:
    raise ValueError(f"custom fields '{set_by['geoms']}' and '{set_by['groups']}' both choose the floating geoms; "
                     "keep one (the geoms named would float and the groups be ignored)")
  if "groups" in out and not np.all((out["groups"] >= 0) & (out["groups"] < mujoco.mjNGROUP)):
    raise ValueError(f"custom field '{set_by['groups']}' takes geom groups 0 to {mujoco.mjNGROUP - 1}, got "
                     f"{out['groups'].astype(int).tolist()}")
  if "points" in out and "points_per_area" in out:
    raise ValueError(f"custom fields '{set_by['points']}' and '{set_by['points_per_area']}' both set the number of "
                     "points; keep one")
  if "overlap" in out and out["overlap"] not in OVERLAP_RULES:
    raise ValueError(f"custom field 'mjfloat/overlap' must be one of {OVERLAP_RULES}, got '{out['overlap']}'")
  if "pressure" in out and out["pressure"] not in PRESSURE_MODELS:
    raise ValueError(f"custom field 'mjfloat/pressure' must be one of {PRESSURE_MODELS}, got '{out['pressure']}'")
  if "ocean" in out and out["ocean"] not in OCEAN_KINDS:
    raise ValueError(f"custom field 'mjfloat/ocean' must be one of {OCEAN_KINDS}, got '{out['ocean']}'")
  if "hs" in out and "wind_speed" in out:
    raise ValueError("custom fields 'mjfloat/hs' and 'mjfloat/wind_speed' both set the sea state; keep one")
  kind = ocean_kind(out)
  stray = sorted(k for k in FFT_KEYS if k in out) if kind != "fft" else []
  if stray:
    raise ValueError(f"custom fields {['mjfloat/' + k for k in stray]} are FFT ocean parameters, but the ocean "
                     f"is '{kind}'; set <text name=\"mjfloat/ocean\" data=\"fft\"/> or remove them")
  return out


def compile_model(source) -> mujoco.MjModel:
  """MuJoCo's compile of an MJCF (a path, an XML string or an ``mujoco.MjSpec``), with an empty child body in
  each body that MuJoCo would make 'simple' and that has several dofs and a geom. MuJoCo stores the mass
  matrix of a simple body as a diagonal, with no place for the couplings of its added mass
  (``Hydro.uncoupled_bodies``); the empty body, with no mass, geom or joint, changes nothing else. Body ids
  after a body that gets one shift by one; names do not change."""
  if isinstance(source, mujoco.MjSpec):
    spec = source
  elif isinstance(source, str) and source.lstrip().startswith("<"):
    spec = mujoco.MjSpec.from_string(source)
  else:
    spec = mujoco.MjSpec.from_file(str(source))
  bodies = list(spec.bodies)  # in the order of the compiled model's body ids
  model = spec.compile()
  simple = [b for b in range(1, model.nbody)
            if model.body_simple[b] and model.body_dofnum[b] > 1 and model.body_geomnum[b]]
  if not simple:
    return model
  for b in simple:
    bodies[b].add_body()
  return spec.compile()


# The Ocean parameters whose mjfloat/ key differs from their name (Ocean.fft's seed is the ocean's own).
OCEAN_PARAMETER_KEYS = {"seed": "ocean_seed"}


def field_error(message: str, cfg: dict, keys: dict | None = None) -> str:
  """``message`` of a range check on a parameter (it starts with the parameter's name), prefixed with the
  custom field that set it where that field is in ``cfg``: 'seed must be …' from mjfloat/ocean_seed would
  otherwise read as the hydro's mjfloat/seed. ``keys`` maps parameter names to their keys where they differ."""
  if message.startswith("custom field") or PREFIX in message:
    return message
  word = message.split(" ", 1)[0]
  if word.startswith("Gerstner"):
    key = "waves"
  else:
    key = (keys or {}).get(word, word)
  if key not in cfg:
    return message
  return f"custom field '{PREFIX}{key}': {message}"


def ocean_from_config(cfg: dict) -> Ocean:
  """The ocean a model's custom fields describe (calm water when they name none); a value out of range gives
  a ValueError that names its field."""
  try:
    return _ocean_from_config(cfg)
  except ValueError as exc:
    raise ValueError(field_error(str(exc), cfg, OCEAN_PARAMETER_KEYS)) from None


def _ocean_from_config(cfg: dict) -> Ocean:
  kind = ocean_kind(cfg)
  level = cfg.get("level", 0.0)
  if "waves" in cfg and kind != "gerstner":
    raise ValueError(f"custom field 'mjfloat/waves' describes Gerstner waves, but mjfloat/ocean is '{kind}'; "
                     "add <text name=\"mjfloat/ocean\" data=\"gerstner\"/> or remove mjfloat/waves")
  if kind == "calm":
    return Ocean.calm(level=level)
  if kind == "gerstner":
    waves = cfg.get("waves")
    if waves is None or len(waves) == 0 or len(waves) % 5:
      raise ValueError("custom field 'mjfloat/waves' needs 5 numbers per wave "
                       "(amplitude wavelength direction phase steepness) for mjfloat/ocean 'gerstner'")
    return Ocean.gerstner([GerstnerWave(*map(float, w)) for w in np.reshape(waves, (-1, 5))], level=level)
  # Ocean.fft's keyword arguments by their own names; the sea state and the seed are taken apart below.
  kwargs = {k: cfg[k] for k in FFT_KEYS if k in cfg and k not in ("wind_speed", "hs", "ocean_seed")}
  if "ocean_seed" in cfg:
    kwargs["seed"] = cfg["ocean_seed"]
  if "hs" in cfg:
    kwargs["hs"] = cfg["hs"]
  else:
    kwargs["wind_speed"] = cfg.get("wind_speed", 10.0)
  return Ocean.fft(level=level, **kwargs)


_UNBOUNDED = (int(mujoco.mjtGeom.mjGEOM_PLANE), int(mujoco.mjtGeom.mjGEOM_HFIELD))


def _solid_geoms(model: mujoco.MjModel) -> list[int]:
  """The geoms that float by default: every geom of every body but the world, but planes and height fields,
  which bound no volume (a seabed or dock in a static body never floats)."""
  return [g for g in range(model.ngeom) if model.geom_bodyid[g] != 0 and int(model.geom_type[g]) not in _UNBOUNDED]


def floating_geoms(model: mujoco.MjModel, names=None, groups=None, composed_from: set | None = None) -> list[int]:
  """Geom ids that float: by name or id (``names``), by group, or every geom of every body but the world (by
  group or by default, planes and height fields are left out). ``composed_from``: the prefixes whose
  ``mjfloat/geoms`` gave ``names`` (``read_custom``'s ``GEOM_PREFIXES``); where the model's own fields name
  none (no "" among them), the bodies that no such child brought float by default beside the named geoms, as
  they would without the child."""
  if names is not None:
    if isinstance(names, str):
      names = names.split()
    ids = []
    for n in names:
      if isinstance(n, (int, np.integer)) and not isinstance(n, bool):
        if not 0 <= n < model.ngeom:
          raise ValueError(f"geoms names geom id {n}, outside the model's ids 0 to {model.ngeom - 1}")
        gid = int(n)
      elif isinstance(n, str):
        gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, n)
      else:
        raise ValueError(f"geoms takes geom names or ids, got {n!r} ({type(n).__name__})")
      if gid < 0:
        known = [nm for _, nm in _names(model, mujoco.mjtObj.mjOBJ_GEOM, model.ngeom) if nm]
        raise ValueError(f"mjfloat/geoms names geom '{n}', which the model does not have; geoms: {known}")
      ids.append(gid)
    if composed_from and "" not in composed_from:
      ids += [g for g in _solid_geoms(model) if not owned_by(model, int(model.geom_bodyid[g]), composed_from)]
  else:
    solid = _solid_geoms(model)
    if groups is not None:
      if isinstance(groups, str) or not all(isinstance(g, (int, float)) and not isinstance(g, bool)
                                             and float(g).is_integer() for g in np.atleast_1d(groups).tolist()):
        raise ValueError(f"groups takes geom group numbers (integers 0 to 5), got {groups!r}")
      groups = {int(g) for g in np.atleast_1d(groups)}
      ids = [g for g in solid if int(model.geom_group[g]) in groups]
    else:
      ids = solid
  ids = sorted(set(ids))
  mocap = [g for g in ids if model.body_mocapid[model.body_weldid[model.geom_bodyid[g]]] >= 0]
  if mocap:
    listed = [model.geom(g).name or f"geom {g} (body {model.body(model.geom_bodyid[g]).name or model.geom_bodyid[g]})"
              for g in mocap]
    warnings.warn(f"floating geoms {listed[:MAX_LISTED]}{' …' if len(listed) > MAX_LISTED else ''} are on mocap "
                  "bodies, which mocap_pos moves and no force does: their hydro wrench is computed but moves "
                  "nothing; name the geoms that float in mjfloat/geoms or mjfloat/groups to leave them out",
                  stacklevel=3)
  static = [g for g in ids if model.body_weldid[model.geom_bodyid[g]] == 0]
  if static:
    listed = [model.geom(g).name or f"geom {g} (body {model.body(model.geom_bodyid[g]).name or model.geom_bodyid[g]})"
              for g in static]
    warnings.warn(f"floating geoms {listed[:MAX_LISTED]}{' …' if len(listed) > MAX_LISTED else ''} are on bodies "
                  "fixed to the world (no joint): their hydro wrench is computed (hydro.wrench) but moves nothing; "
                  "name the geoms that float in mjfloat/geoms or mjfloat/groups to leave them out", stacklevel=3)
  if not ids and groups is not None and names is None:
    present = sorted({int(model.geom_group[g]) for g in range(model.ngeom) if model.geom_bodyid[g] != 0})
    raise ValueError(f"mjfloat/groups {sorted(groups)} selects no geom that can float (outside the world "
                     f"body, not a plane or height field); the model's other geoms are in groups {present}")
  if not ids:
    raise ValueError("the model has no floating geoms: name them in <custom><text name=\"mjfloat/geoms\" "
                     "data=\"...\"/></custom> or put geoms in bodies other than the world")
  return ids


def default_selection_hint(model: mujoco.MjModel, unusable: list[int]) -> str:
  """What to do when the geoms ``unusable``, which float only by default (no mjfloat/geoms or groups), have no
  usable surface: models often pair colliding geoms with visual-only meshes (contype = conaffinity = 0) that
  are not closed. The colliding groups are suggested only if their own geoms are closed (none of them is in
  ``unusable``, the result of trying every default floating geom); else the message says how many are not,
  and what is left to do."""
  solid = floating_geoms(model)
  colliding = sorted({int(model.geom_group[g]) for g in solid if model.geom_contype[g] or model.geom_conaffinity[g]})
  hint = (f"{'these geoms float' if len(unusable) > 1 else 'this geom floats'} because the model names no "
          "floating geoms; choose them with <text name=\"mjfloat/geoms\" data=\"...\"/> or <numeric "
          "name=\"mjfloat/groups\" data=\"...\"/>")
  if not colliding:
    return hint
  listed, in_python = " ".join(map(str, colliding)), ", ".join(map(str, colliding))
  in_colliding = [g for g in solid if int(model.geom_group[g]) in colliding]
  failed = set(unusable)
  closed_not = [g for g in in_colliding if g in failed]
  if not closed_not:
    return (f"{hint}, e.g. the groups of the model's colliding geoms: <numeric name=\"mjfloat/groups\" "
            f"data=\"{listed}\"/> (in Python, groups=[{in_python}])")
  return (f"{hint}. The model's colliding geoms (groups {listed}) are not all closed either: {len(closed_not)} of "
          f"{len(in_colliding)}, e.g. geom {surface.geom_label(model, closed_not[0])}; fix those meshes, or float "
          f"them with approximate buoyancy where they are not closed (in Python, groups=[{in_python}], "
          "allow_open=True)")
