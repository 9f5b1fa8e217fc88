"""Command line: ``python -m mjfloat {demo,view,render,bench}`` (also installed as ``mjfloat``).

  demo                 float the default scene (models/scene.xml) on its ocean; report, picture, GIF, plots
  view MODEL           the interactive MuJoCo viewer with the water drawn (needs a display; --dry-run without)
  render MODEL -o F    headless picture (.png) or animation (.gif, .mp4)
  bench                run the scripts in benchmarks/ (with --quick if given)

MODEL is the path of an MJCF file, or the name of a bundled model (``boat`` for models/boat.xml).
Exit status: 0 on success, 2 for bad input (unknown model, MJCF error, unsupported output format, bad
flag), 1 when the work itself fails (no OpenGL, a benchmark failing).
"""

from __future__ import annotations

import argparse
import ctypes.util
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
import warp as wp

from mjfloat import mjcf
from mjfloat.hydro import Hydro
from mjfloat.ocean import Ocean
from mjfloat.types import OceanKind

ROOT = Path(__file__).resolve().parent.parent
MODELS = ROOT / "models"
"""The bundled models: ``Path(__file__).parent.parent / "models"``."""
BENCHMARKS = ROOT / "benchmarks"

SAMPLE_INTERVAL = 0.05
"""Seconds of simulated time between the demo's samples of the motions."""

DEMO_SECONDS = 20.0
DEMO_GIF = {"seconds": 4.0, "fps": 12.0, "width": 480, "height": 320}
DEMO_PNG = {"width": 960, "height": 640}
MAX_RENDER_SIDE = 8192
"""Largest --width or --height, pixels: OpenGL implementations cap offscreen buffers at 8192–16384."""
QUICK = {"seconds": 3.0, "gif": {"seconds": 1.5, "fps": 8.0, "width": 320, "height": 240},
         "png": {"width": 480, "height": 320}}


class CliError(Exception):
  """Bad input from the command line: printed without a traceback, exit status 2."""


# ----------------------------------------------------------------------------------------------------------
# Building a model, its ocean and its hydro
# ----------------------------------------------------------------------------------------------------------


def bundled_models() -> list[str]:
  return sorted(p.stem for p in MODELS.glob("*.xml"))


def resolve_model(name: str | os.PathLike) -> Path:
  """The MJCF file for ``name``: a path, or a bundled model's name (with or without .xml)."""
  path = Path(name).expanduser()
  if path.is_file():
    return path
  if path.is_dir():
    raise CliError(f"model path '{name}' is a directory, not an MJCF file")
  if not path.is_absolute() and len(path.parts) == 1:
    for candidate in (MODELS / path.name, MODELS / f"{path.name}.xml"):
      if candidate.is_file():
        return candidate
  raise CliError(f"model file not found: '{name}' (give the path of an MJCF .xml file, or a bundled model: "
                 f"{', '.join(bundled_models())})")


def sea_state(model: mujoco.MjModel, args) -> Ocean | None:
  """The ocean the sea-state flags ask for, keeping the model's other FFT settings; None: the model's own."""
  wind, hs, calm = getattr(args, "wind_speed", None), getattr(args, "hs", None), getattr(args, "calm", False)
  seed = getattr(args, "ocean_seed", None)
  if calm and (wind is not None or hs is not None):
    raise CliError("--calm cannot go with --wind-speed or --hs")
  if wind is not None and hs is not None:
    raise CliError("give either --wind-speed or --hs, not both")
  cfg = mjcf.read_custom(model)
  if calm:
    return Ocean.calm(level=cfg.get("level", 0.0))
  if wind is None and hs is None and seed is None:
    return None
  if wind is None and hs is None and cfg.get("ocean", "fft") != "fft":
    raise CliError("--ocean-seed needs an FFT ocean: give --wind-speed or --hs too")
  cfg = dict(cfg, ocean="fft")
  cfg.pop("waves", None)  # a model's Gerstner waves give way to the FFT sea the flags ask for
  if wind is not None or hs is not None:
    cfg.pop("wind_speed", None)
    cfg.pop("hs", None)
    if wind is not None:
      cfg["wind_speed"] = wind
    else:
      cfg["hs"] = hs
  if seed is not None:
    cfg["ocean_seed"] = seed
  flags = {"wind_speed": "--wind-speed", "hs": "--hs", "ocean_seed": "--ocean-seed"}
  try:
    return mjcf.ocean_from_config(cfg)
  except ValueError as exc:  # a flag's bad value: name the flag, not the model's custom field
    message = str(exc)
    for key, flag in flags.items():
      if f"'mjfloat/{key}'" in message and getattr(args, key, None) is not None:
        raise CliError(f"{flag}: {message.split(': ', 1)[-1]}") from None
    raise


def build(model_arg, args):
  """Compiles the model and attaches its hydro: (path, model, data, hydro)."""
  path = resolve_model(model_arg)
  try:
    model = mjcf.compile_model(path)
  except ValueError as exc:  # MuJoCo's message names the file and line
    raise CliError(f"cannot load MJCF '{path}': {exc}") from None
  try:
    hydro = Hydro(model, ocean=sea_state(model, args), points=getattr(args, "points", None))
  except ValueError as exc:
    raise CliError(f"{path}: {exc}") from None
  hydro.attach()
  data = mujoco.MjData(model)
  mujoco.mj_forward(model, data)
  return path, model, data, hydro


def select_gl_backend():
  """Headless (no DISPLAY) with MUJOCO_GL unset, picks OSMesa, else EGL, before the first renderer is made.
  MuJoCo reads MUJOCO_GL when it is imported, so its GL-context module is reloaded after the change."""
  if os.environ.get("MUJOCO_GL") or os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"):
    return
  if sys.platform != "linux":
    return
  if ctypes.util.find_library("OSMesa"):
    backend = "osmesa"
  elif ctypes.util.find_library("EGL"):
    backend = "egl"
  else:
    return
  os.environ["MUJOCO_GL"] = backend
  try:
    import importlib

    from mujoco.rendering.classic import gl_context

    importlib.reload(gl_context)
  except Exception:  # keep MuJoCo's own choice; the renderer reports what is missing
    pass


def _check_positive(name, value):
  if value is not None and not (math.isfinite(value) and value > 0):
    raise CliError(f"{name} must be > 0, got {value}")


def _main_body(model: mujoco.MjModel, hydro: Hydro) -> int:
  """Index into ``hydro.bodies`` of the body the ``track`` camera follows, else the first floating body."""
  cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "track")
  if cam >= 0:
    target = int(model.cam_targetbodyid[cam]) if model.cam_targetbodyid[cam] > 0 else int(model.cam_bodyid[cam])
    for i, b in enumerate(hydro.bodies):
      if b.body_id == target:
        return i
  return 0


def _lowest_points(model: mujoco.MjModel, geom_ids) -> list[tuple[int, np.ndarray]]:
  """Per geom, points in its frame whose lowest one in the world approximates the geom's lowest point: the
  mesh vertices, else the corners of its bounding box."""
  out = []
  corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
  for g in geom_ids:
    if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH:
      mid = model.geom_dataid[g]
      adr, num = model.mesh_vertadr[mid], model.mesh_vertnum[mid]
      out.append((g, np.array(model.mesh_vert[adr:adr + num], float)))
    else:
      aabb = model.geom_aabb[g]
      out.append((g, aabb[:3] + corners * aabb[3:]))
  return out


def _lowest_z(data: mujoco.MjData, points) -> float:
  return min(float(np.min(data.geom_xpos[g][2] + pts @ data.geom_xmat[g].reshape(3, 3)[2])) for g, pts in points)


def _roll_pitch(xmat: np.ndarray) -> tuple[float, float]:
  r = xmat.reshape(3, 3)
  return math.degrees(math.atan2(r[2, 1], r[2, 2])), math.degrees(math.asin(max(-1.0, min(1.0, -r[2, 0]))))


# ----------------------------------------------------------------------------------------------------------
# demo
# ----------------------------------------------------------------------------------------------------------


def check_writable_folder(folder: Path, flag: str) -> None:
  """CliError, before any simulation, unless ``folder`` is or can be made a writable directory."""
  try:
    folder.mkdir(parents=True, exist_ok=True)
  except OSError as exc:
    raise CliError(f"{flag}: cannot make the folder '{folder}': {exc.strerror or exc}") from None
  try:  # a file made and removed: access() passes root anywhere, and /proc takes no new files
    tempfile.TemporaryFile(dir=folder).close()
  except OSError as exc:
    raise CliError(f"{flag}: the folder '{folder}' takes no new files: {exc.strerror or exc}") from None


def cmd_demo(args) -> int:
  quick = args.quick
  seconds = args.seconds if args.seconds is not None else (QUICK["seconds"] if quick else DEMO_SECONDS)
  _check_positive("--seconds", seconds)
  gif = QUICK["gif"] if quick else DEMO_GIF
  png = QUICK["png"] if quick else DEMO_PNG
  out = Path(args.out)
  check_writable_folder(out, "--out")
  path, model, data, hydro = build(args.model, args)
  try:
    return _demo(args, path, model, data, hydro, seconds, gif, png, out)
  finally:
    hydro.detach()


def _demo(args, path, model, data, hydro, seconds, gif, png, out) -> int:
  from tqdm import tqdm

  from mjfloat import render

  ocean = hydro.ocean
  dt = model.opt.timestep
  nsteps = max(1, round(seconds / dt))
  sample_every = max(1, round(SAMPLE_INTERVAL / dt))
  main = _main_body(model, hydro)
  bodies = hydro.bodies
  ids = np.array([b.body_id for b in bodies])
  lowest = [_lowest_points(model, b.geoms) for b in bodies]
  print(f"mjfloat demo: {path}")
  print(f"ocean: {ocean!r}")
  if ocean.kind != OceanKind.CALM:
    print(f"  Hs {ocean.hs:.2f} m, peak period {ocean.peak_period:.1f} s")
  print(hydro.summary())

  do_render = not args.no_render
  gif_frames: list[np.ndarray] = []
  renderer = None
  if do_render:
    out.mkdir(parents=True, exist_ok=True)
    select_gl_backend()
    renderer = render.WaterRenderer(model, hydro, gif["width"], gif["height"], camera=args.camera or _gif_camera(model))
  frame_every = render.frame_every(gif["fps"], dt)
  gif_start = nsteps - round(min(gif["seconds"], seconds) / dt)

  samples = {k: [] for k in ("t", "xyz", "eta", "roll", "pitch", "draft", "sub")}

  def sample():
    xy = data.xipos[ids, :2]
    eta = ocean.height(xy, data.time)
    samples["t"].append(data.time)
    samples["xyz"].append(data.xipos[ids].copy())
    samples["eta"].append(eta)
    samples["roll"].append([_roll_pitch(data.xmat[b])[0] for b in ids])
    samples["pitch"].append([_roll_pitch(data.xmat[b])[1] for b in ids])
    samples["draft"].append([eta[i] - _lowest_z(data, lowest[i]) for i in range(len(ids))])
    samples["sub"].append(hydro.submerged(data).copy())

  physics_s = 0.0
  render_s = 0.0
  sample()
  try:
    with tqdm(total=nsteps, unit="step", desc="simulate", mininterval=0.5, disable=args.no_progress) as bar:
      for i in range(nsteps):
        if renderer is not None and i >= gif_start and (i - gif_start) % frame_every == 0:
          t0 = time.perf_counter()
          gif_frames.append(renderer.render(data))
          render_s += time.perf_counter() - t0
        t0 = time.perf_counter()
        mujoco.mj_step(model, data)
        physics_s += time.perf_counter() - t0
        if (i + 1) % sample_every == 0:
          sample()
        if (i + 1) % 200 == 0:
          bar.update(200)
      bar.update(nsteps - bar.n)
  finally:
    if renderer is not None:
      renderer.close()

  t = np.array(samples["t"])
  xyz = np.array(samples["xyz"])
  eta = np.array(samples["eta"])
  # Unwrapped, so a body that rolls through ±180° (a tumbling ring) does not jump by 360°.
  tumbled = np.any(np.abs(np.array(samples["roll"])) > 90.0, axis=0) | np.any(np.abs(np.array(samples["pitch"])) > 80.0,
                                                                           axis=0)
  roll = np.unwrap(np.array(samples["roll"]), period=360.0, axis=0)
  pitch = np.array(samples["pitch"])
  draft, sub = np.array(samples["draft"]), np.array(samples["sub"])
  print()
  print(f"{'body':<14}{'draft m':>9}{'heave std m':>13}{'roll std °':>12}{'pitch std °':>13}{'submerged':>11}")
  for i, b in enumerate(bodies):
    mark = " *" if i == main else ""
    print(f"{(b.name or str(b.body_id)) + mark:<14}{draft[:, i].mean():>9.3f}{xyz[:, i, 2].std():>13.3f}"
          f"{roll[:, i].std():>12.2f}{pitch[:, i].std():>13.2f}{sub[:, i].mean():>11.3f}"
          f"{'  tumbled (|roll| > 90° or |pitch| > 80°)' if tumbled[i] else ''}")
  print("(* main body; draft: mean depth of the lowest point below the local surface; submerged: mean fraction "
        "of the volume)")
  if ocean.kind != OceanKind.CALM:
    print(f"ocean Hs {ocean.hs:.2f} m (4·std of the elevation met by the main body over {t[-1]:.0f} s: "
          f"{4 * eta[:, main].std():.2f} m)")
  else:
    print("ocean: calm water")
  rate = nsteps / max(physics_s, 1e-9)
  print(f"physics: {nsteps} steps ({nsteps * dt:.1f} s simulated) in {physics_s:.2f} s: {rate:.0f} steps/s, "
        f"real-time factor {rate * dt:.2f}")
  written = []
  if do_render:
    t0 = time.perf_counter()
    with render.WaterRenderer(model, hydro, png["width"], png["height"], camera=args.camera) as r:
      written.append(render.save_image(out / "demo.png", r.render(data)))
    if gif_frames:
      written.append(render.save_video(out / "demo.gif", gif_frames, fps=render.recorded_fps(gif["fps"], dt)))
    render_s += time.perf_counter() - t0
    print(f"rendering: {len(gif_frames)} GIF frames and a picture in {render_s:.1f} s")
  if not args.no_plots:
    out.mkdir(parents=True, exist_ok=True)
    written += _demo_plots(out, t, xyz, eta, bodies, main, ocean)
  if written:
    print("wrote " + ", ".join(str(p) for p in written))
  return 0


def _gif_camera(model: mujoco.MjModel):
  for name in ("track", "overview"):
    if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name) >= 0:
      return name
  return None


def _demo_plots(out: Path, t, xyz, eta, bodies, main, ocean) -> list[Path]:
  import matplotlib

  matplotlib.use("Agg")
  import matplotlib.pyplot as plt

  name = bodies[main].name or f"body {bodies[main].body_id}"
  fig, ax = plt.subplots(figsize=(8, 3.5), constrained_layout=True)
  ax.plot(t, eta[:, main], color="tab:blue", lw=1.2, label="wave elevation η at the body")
  ax.plot(t, xyz[:, main, 2] - xyz[0, main, 2], color="tab:red", lw=1.2, label=f"heave of {name} (COM z − z₀)")
  ax.axhline(0.0, color="0.6", lw=0.6)
  ax.set_xlabel("time [s]")
  ax.set_ylabel("[m]")
  ax.set_title(f"{name}: heave and wave elevation (Hs {ocean.hs:.2f} m)")
  ax.legend(loc="upper right", fontsize=8)
  heave = out / "heave.png"
  fig.savefig(heave, dpi=110)
  plt.close(fig)

  fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 4), constrained_layout=True)
  for i, b in enumerate(bodies):
    d = xyz[:, i, :2] - xyz[0, i, :2]
    lw = 2.0 if i == main else 1.0
    label = b.name or str(b.body_id)
    a1.plot(t, np.linalg.norm(d, axis=1), lw=lw, label=label)
    a2.plot(d[:, 0], d[:, 1], lw=lw, label=label)
  a1.set_xlabel("time [s]")
  a1.set_ylabel("horizontal drift from start [m]")
  a1.set_title("drift")
  a1.legend(fontsize=8)
  a2.set_xlabel("Δx [m]")
  a2.set_ylabel("Δy [m]")
  a2.set_title("horizontal track (relative to start)")
  a2.set_aspect("equal", adjustable="datalim")
  drift = out / "drift.png"
  fig.savefig(drift, dpi=110)
  plt.close(fig)
  return [heave, drift]


# ----------------------------------------------------------------------------------------------------------
# view, render, bench
# ----------------------------------------------------------------------------------------------------------


def cmd_view(args) -> int:
  from mjfloat import render

  _check_positive("--seconds", args.seconds)
  path, model, data, hydro = build(args.model, args)
  try:
    if args.dry_run:
      stats = render.launch_viewer(model, data, hydro, dry_run=True)
      bodies = f"{len(hydro.bodies)} floating bod{'y' if len(hydro.bodies) == 1 else 'ies'}"
      print(f"dry run: {path}: {bodies}, ocean {hydro.ocean!r}; stepped "
            f"{stats['steps']} steps to t={stats['sim_time']:.3f} s and built {stats['water_triangles']} water "
            "triangles; no window opened")
      return 0
    stats = render.launch_viewer(model, data, hydro, seconds=args.seconds)
    print(f"viewer closed at t={stats['sim_time']:.2f} s after {stats['steps']} steps")
    return 0
  finally:
    hydro.detach()


def cmd_render(args) -> int:
  from tqdm import tqdm

  from mjfloat import render

  try:
    ext = render.check_output(args.output)
  except (ValueError, RuntimeError) as exc:  # unsupported, or .mp4 without imageio-ffmpeg
    raise CliError(str(exc)) from None
  if ext == ".gif" and args.fps > 1.0 / render.GIF_MIN_DELAY:
    raise CliError(f"--fps {args.fps:g}: a GIF's frames must last at least {1000 * render.GIF_MIN_DELAY:.0f} ms "
                   f"(browsers show shorter ones for 100 ms): use --fps <= {1.0 / render.GIF_MIN_DELAY:.0f}, or an .mp4")
  if Path(args.output).is_dir():
    raise CliError(f"-o: '{args.output}' is a folder; give a file name, e.g. {Path(args.output) / 'out'}{ext}")
  check_writable_folder(Path(args.output).parent, "-o")
  for name in ("--seconds", "--fps"):
    _check_positive(name, getattr(args, name[2:]))
  if not (1 <= args.width <= MAX_RENDER_SIDE and 1 <= args.height <= MAX_RENDER_SIDE):
    raise CliError(f"--width and --height must be in [1, {MAX_RENDER_SIDE}] pixels (an offscreen OpenGL buffer), "
                   f"got {args.width}x{args.height}")
  path, model, data, hydro = build(args.model, args)
  try:
    try:
      render._camera(model, args.camera)
    except ValueError as exc:
      raise CliError(str(exc)) from None
    select_gl_backend()
    steps = round(args.seconds / model.opt.timestep)
    if steps < 1:
      raise CliError(f"--seconds {args.seconds:g} is shorter than the model's time step ({model.opt.timestep:g} s)")
    with render.WaterRenderer(model, hydro, args.width, args.height, camera=args.camera) as r:
      if ext in render.IMAGE_FORMATS:
        with tqdm(total=steps, unit="step", desc="simulate", mininterval=0.5, disable=args.no_progress) as bar:
          for i in range(steps):
            mujoco.mj_step(model, data)
            if (i + 1) % 200 == 0:
              bar.update(200)
          bar.update(steps - bar.n)
        frames = [r.render(data)]
      else:
        frames = render.render_frames(model, data, hydro, steps, fps=args.fps, renderer=r,
                                      progress=not args.no_progress)
    written = render.save(args.output, frames, fps=render.recorded_fps(args.fps, model.opt.timestep))
    size = f"{args.width}x{args.height}"
    if ext == ".mp4" and (args.width % 2 or args.height % 2):  # render.save_video pads H.264 frames to even sides
      size = f"{args.width + args.width % 2}x{args.height + args.height % 2} (padded from {size}: H.264 needs even sides)"
    print(f"wrote {written} ({len(frames)} frame{'s' if len(frames) != 1 else ''}, {size}, "
          f"t={data.time:.2f} s, ocean {hydro.ocean!r})")
    return 0
  finally:
    hydro.detach()


def benchmark_scripts() -> list[Path]:
  """The scripts ``bench`` runs: benchmarks/bench_*.py, or, if there are none, every benchmarks/*.py whose
  name does not start with '_' (helper modules such as common.py sit beside bench_*.py)."""
  scripts = sorted(BENCHMARKS.glob("bench_*.py"))
  return scripts or sorted(p for p in BENCHMARKS.glob("*.py") if not p.name.startswith("_"))


def cmd_bench(args) -> int:
  scripts = benchmark_scripts()
  if args.only:
    scripts = [p for p in scripts if args.only in p.stem]
  if not scripts:
    if args.only:
      names = " ".join(p.stem for p in benchmark_scripts())
      raise CliError(f"--only '{args.only}' matches no benchmark script in {BENCHMARKS}/; they are: {names}")
    print(f"no benchmark scripts in {BENCHMARKS}/ (nothing to run)")
    return 0
  env = dict(os.environ)
  env["PYTHONPATH"] = str(ROOT) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
  failed = []
  for script in scripts:
    extra = ["--quick"] if args.quick else []
    cmd = [sys.executable, str(script)] + extra
    print(f"== {' '.join([str(script.relative_to(ROOT))] + extra)}", flush=True)
    t0 = time.perf_counter()
    rc = subprocess.call(cmd, cwd=ROOT, env=env)
    print(f"== {script.name}: exit {rc} in {time.perf_counter() - t0:.1f} s", flush=True)
    if rc != 0:
      failed.append(script.name)
  if failed:
    print(f"failed: {', '.join(failed)}", file=sys.stderr)
    return 1
  return 0


# ----------------------------------------------------------------------------------------------------------
# Parser
# ----------------------------------------------------------------------------------------------------------


def _sea_flags(p: argparse.ArgumentParser, calm: bool = True):
  g = p.add_argument_group("sea state (default: the model's own ocean)")
  g.add_argument("--wind-speed", type=float, metavar="M_S", help="FFT ocean with this wind speed at 19.5 m, m/s")
  g.add_argument("--hs", type=float, metavar="M", help="FFT ocean with this significant wave height, m")
  if calm:
    g.add_argument("--calm", action="store_true", help="flat water")
  g.add_argument("--ocean-seed", type=int, metavar="N", help="seed of the FFT ocean")
  g.add_argument("--points", type=int, metavar="N", help="surface points per floating body per step")


def build_parser() -> argparse.ArgumentParser:
  parser = argparse.ArgumentParser(prog="python -m mjfloat", description="MuJoCo bodies floating on ocean waves.")
  sub = parser.add_subparsers(dest="command", required=True, metavar="{demo,view,render,bench}")

  p = sub.add_parser("demo", help="float the default scene; report, picture, GIF and plots",
                     description="Floats models/scene.xml (a boat, a moored buoy and two lifebuoys) on its FFT "
                                 "ocean, prints the motions, writes demo.png, demo.gif, heave.png and drift.png.")
  p.add_argument("--model", default=str(MODELS / "scene.xml"), help="MJCF file or bundled model (default: scene)")
  p.add_argument("--seconds", type=float, help=f"simulated seconds (default {DEMO_SECONDS:g}, --quick {QUICK['seconds']:g})")
  p.add_argument("--out", default="out", help="output folder (default out/)")
  p.add_argument("--quick", action="store_true", help="a few seconds and small pictures (for tests)")
  p.add_argument("--camera", help="camera of the pictures (default: overview; GIF: track)")
  p.add_argument("--no-render", action="store_true", help="no picture or GIF (no OpenGL needed)")
  p.add_argument("--no-plots", action="store_true", help="no matplotlib plots")
  p.add_argument("--no-progress", action="store_true", help="no progress bar")
  _sea_flags(p)
  p.set_defaults(func=cmd_demo)

  p = sub.add_parser("view", help="interactive viewer with the water drawn",
                     description="Opens mujoco.viewer (passive) on MODEL and runs it in real time, with the water "
                                 "surface drawn around the camera's look-at point.")
  p.add_argument("model", help="MJCF file or bundled model name")
  p.add_argument("--seconds", type=float, help="close after this many simulated seconds")
  p.add_argument("--dry-run", action="store_true", help="build everything and step one frame, open no window")
  _sea_flags(p)
  p.set_defaults(func=cmd_view)

  p = sub.add_parser("render", help="headless picture or animation",
                     description="Simulates MODEL and writes a .png (the last frame), .gif or .mp4 (H.264).")
  p.add_argument("model", help="MJCF file or bundled model name")
  p.add_argument("-o", "--output", required=True, help="output file: .png, .gif or .mp4")
  p.add_argument("--seconds", type=float, default=4.0, help="simulated seconds (default 4)")
  p.add_argument("--fps", type=float, default=30.0, help="frames per simulated second (default 30)")
  p.add_argument("--width", type=int, default=640, help="pixels (default 640)")
  p.add_argument("--height", type=int, default=480, help="pixels (default 480)")
  p.add_argument("--camera", help="camera name or id, or 'free' (default: overview if the model has it)")
  p.add_argument("--no-progress", action="store_true", help="no progress bar")
  _sea_flags(p)
  p.set_defaults(func=cmd_render)

  p = sub.add_parser("bench", help="run the benchmark scripts in benchmarks/")
  p.add_argument("--quick", action="store_true", help="pass --quick to each script")
  p.add_argument("--only", metavar="TEXT", help="only the scripts whose name contains TEXT")
  p.set_defaults(func=cmd_bench)
  return parser


def main(argv=None) -> int:
  parser = build_parser()
  args = parser.parse_args(argv)
  wp.config.log_level = wp.LOG_WARNING  # the report, not Warp's module-load lines
  try:
    return int(args.func(args) or 0)
  except CliError as exc:
    print(f"mjfloat {args.command}: error: {exc}", file=sys.stderr)
    return 2
  except ValueError as exc:  # bad values found deeper down (sea state, options)
    print(f"mjfloat {args.command}: error: {exc}", file=sys.stderr)
    return 2
  except RuntimeError as exc:  # no OpenGL, no display, missing imageio-ffmpeg
    print(f"mjfloat {args.command}: error: {exc}", file=sys.stderr)
    return 1
  except OSError as exc:  # a file that could not be written after all (disk full, permissions changed)
    print(f"mjfloat {args.command}: error: {exc}", file=sys.stderr)
    return 1
  except KeyboardInterrupt:
    print(f"mjfloat {args.command}: interrupted", file=sys.stderr)
    return 130


if __name__ == "__main__":
  sys.exit(main())
