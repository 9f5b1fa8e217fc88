"""Pictures and the interactive viewer, with the water surface the physics uses.

The water is drawn from the same ``Ocean`` object that the hydro forces query (``hydro.ocean``), at the
data's own ``d.time``: every frame, the surface heights on a grid are read with ``ocean.height`` and the
grid is appended to the abstract scene as flat-shaded, translucent triangles (``mjGEOM_TRIANGLE``), after
``mjv_updateScene``. This needs no change to the model, works in the offscreen ``mujoco.Renderer`` (EGL,
OSMesa, GLFW) and in ``mujoco.viewer`` (through ``viewer.user_scn``).

The grid is fine (``WaterGrid.extent`` m, ``WaterGrid.n`` cells across) around the point the camera looks
at, widened for a camera farther away (``WaterGrid.for_distance``: same cell count, larger cells). Its
centre is snapped to whole fine cells, so the vertices stay put in the world while a tracking camera
moves. Beyond the patch a ring of cells growing geometrically out to ``WaterGrid.far`` m carries the sea to
the horizon: it ramps from the patch's edge to the mean water level and is flat there, because cells that
large would alias the waves. Inside the patch every vertex is on the surface the physics uses.

Functions:
  add_water(scene, ocean, t, center, extent, n): append the surface to an ``MjvScene``.
  WaterRenderer(model, ocean_or_hydro, width, height): offscreen frames with water.
  render_frames(model, data, hydro, steps, fps, camera, width, height): step and record.
  save_image / save_video / save: write .png, .gif or .mp4 (H.264 through imageio-ffmpeg's bundled ffmpeg).
  launch_viewer(model, data, hydro): the passive MuJoCo viewer with live water.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import sys
import time
import warnings
from pathlib import Path
from typing import Callable, Sequence

import mujoco
import numpy as np

from mjfloat.ocean import Ocean
from mjfloat.types import OceanKind

IMAGE_FORMATS = (".png",)
VIDEO_FORMATS = (".gif", ".mp4")
SUPPORTED_FORMATS = IMAGE_FORMATS + VIDEO_FORMATS
"""Output formats of ``save``: a still image or an animation."""

WATER_RGBA = (0.08, 0.30, 0.52, 0.72)
"""Colour of the water in its troughs (RGBA)."""

CREST_RGBA = (0.30, 0.55, 0.72, 0.80)
"""Colour of the water on its crests (RGBA): the colour is blended from trough to crest by height."""

PATCH_FIT = 2.5
"""The fine patch is at least this many times the camera's distance to the point it looks at."""

DEFAULT_MAX_GEOM = 10000
"""Room left in the renderer's scene for the model's own geoms, on top of the water's triangles."""

GL_HELP = ("set MUJOCO_GL=osmesa and install Debian's libosmesa6 (apt-get install libosmesa6) for software "
           "rendering, or MUJOCO_GL=egl on a machine with a GPU; MUJOCO_GL must be set before mujoco is imported")


@dataclasses.dataclass(frozen=True)
class WaterGrid:
  """Layout of the drawn water surface, in metres around its centre.

  Attributes:
    extent: edge of the fine, uniform patch, m.
    n: cells across the fine patch (cell edge ``extent / n``).
    far: half-width of the whole drawn surface, m; beyond the patch the cells grow geometrically.
    far_cells: coarse cells on each side beyond the patch (0: only the patch).
  """

  extent: float = 64.0
  n: int = 48
  far: float = 600.0
  far_cells: int = 6

  def __post_init__(self):
    if not (math.isfinite(self.extent) and self.extent > 0):
      raise ValueError(f"water extent must be a positive number of metres, got {self.extent}")
    if int(self.n) != self.n or self.n < 1:
      raise ValueError(f"water grid n must be a positive integer, got {self.n}")
    if int(self.far_cells) != self.far_cells or self.far_cells < 0:
      raise ValueError(f"water far_cells must be an integer >= 0, got {self.far_cells}")
    if not math.isfinite(self.far) or (self.far_cells and self.far < 0.5 * self.extent):
      raise ValueError(f"water far must be a number of metres >= half the extent ({0.5 * self.extent:g}) where "
                       f"far_cells > 0, got {self.far}")

  def for_distance(self, distance: float, fit: float = PATCH_FIT) -> "WaterGrid":
    """This grid with the patch widened, in steps of √2 and with the same cells and triangles, to at least
    ``fit`` × ``distance`` m: what a camera ``distance`` m from the patch centre sees well."""
    need = fit * float(distance)
    if not math.isfinite(need) or need <= self.extent:
      return self
    extent = self.extent * 2.0 ** (math.ceil(2.0 * math.log2(need / self.extent)) / 2.0)
    return dataclasses.replace(self, extent=extent, far=max(self.far, 4.0 * extent))

  @property
  def cell(self) -> float:
    """Edge of a fine cell, m."""
    return self.extent / self.n

  @property
  def nodes(self) -> int:
    """Grid nodes along one axis."""
    return len(_axis_offsets(self))

  @property
  def triangles(self) -> int:
    """Triangles of the whole surface."""
    return 2 * (self.nodes - 1) ** 2


@functools.lru_cache(maxsize=32)
def _axis_offsets(grid: WaterGrid) -> np.ndarray:
  half = 0.5 * grid.extent
  inner = np.linspace(-half, half, grid.n + 1)
  if grid.far_cells == 0 or grid.far <= half * (1.0 + 1e-6):
    return inner
  k = np.arange(1, grid.far_cells + 1) / grid.far_cells
  outer = half * (grid.far / half) ** k
  return np.concatenate([-outer[::-1], inner, outer])


def water_vertices(ocean: Ocean, t: float, center=(0.0, 0.0), grid: WaterGrid = WaterGrid()) -> np.ndarray:
  """Surface points on ``grid`` around ``center`` (snapped to whole fine cells) at time ``t``:
  (m, m, 3) in m, index [iy, ix]. On the fine patch the heights are ``ocean.height``, the query the physics
  uses; the far ring beyond it is at the mean level ``ocean.level``."""
  cell = grid.cell
  cx = round(float(center[0]) / cell) * cell
  cy = round(float(center[1]) / cell) * cell
  off = _axis_offsets(grid)
  xx, yy = np.meshgrid(off + cx, off + cy)
  zz = np.full(xx.shape, float(ocean.level))
  if ocean.kind != OceanKind.CALM:
    inner = np.flatnonzero(np.abs(off) <= 0.5 * grid.extent * (1.0 + 1e-9))
    block = np.ix_(inner, inner)
    pts = np.stack([xx[block].ravel(), yy[block].ravel()], axis=1)
    zz[block] = ocean.height(pts, float(t)).reshape(len(inner), len(inner))
  return np.stack([xx, yy, zz], axis=-1)


def _triangles(v: np.ndarray):
  """Two triangles per grid cell: origins (k, 3) and frames (k, 9) whose columns are the two edges and the
  unit normal. MuJoCo draws an ``mjGEOM_TRIANGLE`` as (0, 0, 0), (s0, 0, 0), (0, s1, 0) in its frame; with
  size (1, 1, 1) and these (non-orthonormal) frames the triangles are exactly the grid's."""
  p00, p10 = v[:-1, :-1], v[:-1, 1:]
  p01, p11 = v[1:, :-1], v[1:, 1:]
  origin = np.concatenate([p00.reshape(-1, 3), p00.reshape(-1, 3)])
  e1 = np.concatenate([(p10 - p00).reshape(-1, 3), (p11 - p00).reshape(-1, 3)])
  e2 = np.concatenate([(p11 - p00).reshape(-1, 3), (p01 - p00).reshape(-1, 3)])
  normal = np.cross(e1, e2)
  normal /= np.maximum(np.linalg.norm(normal, axis=1, keepdims=True), 1e-12)
  frames = np.stack([e1, e2, normal], axis=-1).reshape(-1, 9)
  return origin, frames


def add_water(scene: mujoco.MjvScene, ocean: Ocean, t: float, center=(0.0, 0.0), extent: float | None = None,
              n: int | None = None, *, grid: WaterGrid | None = None, rgba=WATER_RGBA, crest_rgba=CREST_RGBA) -> int:
  """Appends the water surface of ``ocean`` at time ``t`` (s) to ``scene`` as triangles; returns how many.

  Call after ``mjv_updateScene`` (``Renderer.update_scene``), or on a viewer's ``user_scn``. ``center``
  (x, y) is where the fine patch goes (m); ``extent`` (m) and ``n`` (cells) override those of ``grid``.
  If the scene has no room for the whole grid, the grid is coarsened (with a warning) until it fits.
  """
  grid = grid or WaterGrid()
  if extent is not None or n is not None:
    grid = dataclasses.replace(grid, extent=float(extent if extent is not None else grid.extent),
                               n=int(n if n is not None else grid.n))
  room = scene.maxgeom - scene.ngeom
  if grid.triangles > room:
    fitted = grid
    while fitted.triangles > room and (fitted.n > 1 or fitted.far_cells > 0):
      fitted = dataclasses.replace(fitted, n=max(1, fitted.n // 2), far_cells=fitted.far_cells // 2)
    if fitted.triangles > room:
      warnings.warn(f"mjfloat.render: no room for the water in the scene ({room} free geoms)", stacklevel=2)
      return 0
    warnings.warn(f"mjfloat.render: the scene has room for {room} more geoms, not the {grid.triangles} water "
                  f"triangles; drawing {fitted.n} cells across instead of {grid.n}", stacklevel=2)
    grid = fitted
  v = water_vertices(ocean, t, center, grid)
  origin, frames = _triangles(v)
  # Colour by the height of each triangle's first vertex: troughs darker, crests lighter.
  level = ocean.level
  span = max(0.5 * ocean.hs, 1e-3) if ocean.kind != OceanKind.CALM else 1.0
  w = np.clip(0.5 + 0.5 * (origin[:, 2] - level) / span, 0.0, 1.0)[:, None]
  colours = ((1.0 - w) * np.asarray(rgba, np.float32) + w * np.asarray(crest_rgba, np.float32)).astype(np.float32)
  size = np.ones(3)
  kind = int(mujoco.mjtGeom.mjGEOM_TRIANGLE)
  init = mujoco.mjv_initGeom
  start = scene.ngeom
  geoms = scene.geoms
  for i in range(len(origin)):
    init(geoms[start + i], kind, size, origin[i], frames[i], colours[i])
  scene.ngeom = start + len(origin)
  return len(origin)


def _scene_camera(scene: mujoco.MjvScene) -> tuple[np.ndarray, np.ndarray]:
  cams = [scene.camera[0], scene.camera[1]] if scene.stereo else [scene.camera[0]]
  pos = np.mean([np.asarray(c.pos, float) for c in cams], axis=0)
  fwd = np.mean([np.asarray(c.forward, float) for c in cams], axis=0)
  return pos, fwd / max(np.linalg.norm(fwd), 1e-12)


def view_point(scene: mujoco.MjvScene, level: float = 0.0, max_distance: float = 300.0) -> tuple[np.ndarray, float]:
  """Where the scene's camera (after ``mjv_updateScene``) looks on the water plane z = ``level``, and how
  far that is: ((x, y) m, distance m). Looking up or far away, the point ``max_distance`` m ahead."""
  pos, fwd = _scene_camera(scene)
  dist = max_distance
  if fwd[2] < -1e-6:
    dist = min((level - pos[2]) / fwd[2], max_distance)
  return (pos + dist * fwd)[:2], float(dist)


def gl_error(exc: BaseException) -> RuntimeError:
  """The RuntimeError to raise when no OpenGL context can be made."""
  backend = os.environ.get("MUJOCO_GL", "") or "default (glfw)"
  return RuntimeError(f"cannot create an OpenGL context for rendering (MUJOCO_GL={backend}): {exc}. "
                      f"Headless, {GL_HELP}.")


def _as_ocean(source) -> Ocean:
  if isinstance(source, Ocean):
    return source
  ocean = getattr(source, "ocean", None)
  if isinstance(ocean, Ocean):
    return ocean
  raise ValueError(f"expected a mjfloat.Ocean or a Hydro, got {type(source).__name__}")


def _camera(model: mujoco.MjModel, camera):
  """A camera argument for ``Renderer.update_scene``: a name, an id, a MjvCamera, or None for the model's
  ``overview`` camera if it has one, else the free camera. Raises ValueError for an unknown name."""
  if camera is None:
    return "overview" if mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, "overview") >= 0 else -1
  if isinstance(camera, str):
    if camera in ("free", "-1"):
      return -1
    if camera.lstrip("-").isdigit():
      camera = int(camera)
    elif mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera) < 0:
      names = [model.camera(i).name for i in range(model.ncam)]
      raise ValueError(f"the model has no camera named '{camera}'; cameras: {names + ['free']}")
  if isinstance(camera, int) and not -1 <= camera < model.ncam:
    raise ValueError(f"camera id {camera} is out of range [-1, {model.ncam})")
  return camera


class WaterRenderer:
  """Offscreen frames of a model with the water surface drawn in.

  Args:
    model: the ``mujoco.MjModel``.
    source: ``hydro`` (its ``.ocean`` is used) or an ``Ocean``.
    width, height: image size in pixels; the model's offscreen buffer is enlarged if needed.
    camera: default camera (see ``render``).
    grid: the ``WaterGrid`` drawn.
    water: draw the water (False: MuJoCo's plain picture).

  Raises:
    RuntimeError: no OpenGL context (see ``GL_HELP``).
  """

  def __init__(self, model: mujoco.MjModel, source, width: int = 640, height: int = 480, camera=None,
               grid: WaterGrid | None = None, water: bool = True):
    self.model = model
    self.ocean = _as_ocean(source)
    self.grid = grid or WaterGrid()
    self.water = water
    if not all(isinstance(v, (int, np.integer)) and not isinstance(v, bool) and v >= 1 for v in (width, height)):
      raise ValueError(f"image size must be positive whole pixels, got {width!r}x{height!r}")  # 2.7 drew 2 pixels
    self.width, self.height = int(width), int(height)
    self.camera = _camera(model, camera)
    vis = model.vis.global_
    vis.offwidth = max(int(vis.offwidth), self.width)
    vis.offheight = max(int(vis.offheight), self.height)
    try:
      self.renderer = mujoco.Renderer(model, self.height, self.width,
                                      max_geom=DEFAULT_MAX_GEOM + (self.grid.triangles if water else 0))
    except Exception as exc:  # glfw without a display, a missing libOSMesa or libEGL, …
      raise gl_error(exc) from exc

  @property
  def scene(self) -> mujoco.MjvScene:
    return self.renderer.scene

  def render(self, data: mujoco.MjData, camera=None, center=None) -> np.ndarray:
    """The frame of ``data`` at its ``data.time``: (height, width, 3) uint8. ``camera``: a camera name, id,
    ``MjvCamera``, or None for this renderer's default. ``center``: (x, y) of the fine water patch;
    default: where the camera looks."""
    cam = self.camera if camera is None else _camera(self.model, camera)
    if self.renderer is None:
      raise RuntimeError("this WaterRenderer is closed: make a new one")
    self.renderer.update_scene(data, cam)
    if self.water:
      if center is None:
        center, dist = view_point(self.scene, self.ocean.level)
      else:
        pos, _ = _scene_camera(self.scene)
        dist = float(np.linalg.norm(pos - np.array([center[0], center[1], self.ocean.level])))
      add_water(self.scene, self.ocean, data.time, center, grid=self.grid.for_distance(dist))
    return self.renderer.render()

  def close(self):
    if getattr(self, "renderer", None) is not None:
      self.renderer.close()
      self.renderer = None

  def __enter__(self):
    return self

  def __exit__(self, *exc):
    self.close()

  def __del__(self):
    try:
      self.close()
    except Exception:  # interpreter shutdown
      pass


GIF_MIN_DELAY = 0.02
"""s: the shortest GIF frame delay that browsers honour (shorter ones are shown for 0.1 s)."""


def frame_every(fps: float, timestep: float) -> int:
  """Steps between recorded frames for ``fps`` frames per simulated second at ``timestep`` s a step."""
  return max(1, round(1.0 / (fps * timestep)))


def recorded_fps(fps: float, timestep: float) -> float:
  """The frame rate that frames recorded every ``frame_every`` steps play at in simulated time, frames/s: the
  rate to write them at (asking 30 at dt = 5 ms records a frame every 7 steps, 28.6 per second)."""
  return 1.0 / (frame_every(fps, timestep) * timestep)


def render_frames(model: mujoco.MjModel, data: mujoco.MjData, hydro, steps: int, fps: float = 30.0, camera=None,
                  width: int = 640, height: int = 480, *, grid: WaterGrid | None = None,
                  control: Callable[[mujoco.MjModel, mujoco.MjData], None] | None = None,
                  progress: bool = False, renderer: WaterRenderer | None = None) -> list[np.ndarray]:
  """Steps ``data`` ``steps`` times with ``mujoco.mj_step`` and records a frame every ``frame_every`` steps,
  the nearest to 1/``fps`` s of simulated time (the first before the first step): a list of (height, width, 3)
  uint8 frames, to be written at ``recorded_fps``.

  ``hydro`` must be attached (``mjfloat.load`` does it); its ocean is drawn. ``control(model, data)`` runs
  before each step. ``progress`` shows a tqdm bar. ``renderer`` reuses a ``WaterRenderer``.
  """
  steps = int(steps)
  if steps < 0:
    raise ValueError(f"steps must be >= 0, got {steps}")
  if not (math.isfinite(fps) and fps > 0):
    raise ValueError(f"fps must be > 0, got {fps}")
  every = frame_every(fps, model.opt.timestep)
  own = renderer is None
  r = renderer or WaterRenderer(model, hydro, width, height, camera, grid)
  frames = []
  bar = None
  if progress:
    from tqdm import tqdm

    bar = tqdm(total=steps, unit="step", desc="render")
  try:
    for i in range(steps):
      if i % every == 0:
        frames.append(r.render(data, camera))
      if control is not None:
        control(model, data)
      mujoco.mj_step(model, data)
      if bar is not None:
        bar.update(1)
  finally:
    if bar is not None:
      bar.close()
    if own:
      r.close()
  return frames


# ----------------------------------------------------------------------------------------------------------
# Files
# ----------------------------------------------------------------------------------------------------------


def check_output(path) -> str:
  """The lower-case extension of ``path`` if it is a supported output format; else ValueError."""
  ext = Path(path).suffix.lower()
  if not ext:
    raise ValueError(f"the output '{path}' has no file extension; name a file ending in one of "
                     f"{', '.join(SUPPORTED_FORMATS)}")
  if ext not in SUPPORTED_FORMATS:
    raise ValueError(f"unsupported output format '{ext}' for '{path}'; supported: {', '.join(SUPPORTED_FORMATS)}")
  if ext == ".mp4":
    _need_ffmpeg()
  return ext


def _need_ffmpeg():
  try:
    import imageio_ffmpeg  # noqa: F401
  except ImportError:
    raise RuntimeError("writing .mp4 needs the imageio-ffmpeg package: pip install imageio-ffmpeg, "
                       "or write a .gif instead") from None


def save_image(path, frame: np.ndarray) -> Path:
  """Writes one frame as a PNG; returns the path."""
  path = Path(path)
  ext = path.suffix.lower()
  if ext not in IMAGE_FORMATS:
    raise ValueError(f"unsupported image format '{ext}' for '{path}'; supported: {', '.join(IMAGE_FORMATS)} "
                     f"(animations: {', '.join(VIDEO_FORMATS)})")
  import imageio.v3 as iio

  path.parent.mkdir(parents=True, exist_ok=True)
  iio.imwrite(path, np.asarray(frame, np.uint8))
  return path


def save_video(path, frames: Sequence[np.ndarray], fps: float = 30.0) -> Path:
  """Writes frames as an animated GIF (looping) or an H.264 MP4; returns the path."""
  path = Path(path)
  ext = path.suffix.lower()
  if ext not in VIDEO_FORMATS:
    raise ValueError(f"unsupported video format '{ext}' for '{path}'; supported: {', '.join(VIDEO_FORMATS)} "
                     f"(still images: {', '.join(IMAGE_FORMATS)})")
  if len(frames) == 0:
    raise ValueError("no frames to write")
  if not (math.isfinite(fps) and fps > 0):
    raise ValueError(f"fps must be > 0, got {fps}")
  if ext == ".gif" and 1.0 / fps < GIF_MIN_DELAY - 1e-9:
    raise ValueError(f"a GIF at {fps:.3g} frames/s has frames of {1000.0 / fps:.3g} ms, which browsers show for "
                     f"100 ms: use at most {1.0 / GIF_MIN_DELAY:.0f} frames/s, or write an .mp4")
  import imageio.v3 as iio

  path.parent.mkdir(parents=True, exist_ok=True)
  stack = np.stack([np.asarray(f, np.uint8) for f in frames])
  if ext == ".gif":
    # GIF delays are whole centiseconds: each frame's is the rounded difference of the cumulative times, so
    # that the animation keeps the simulated time (a fixed 33.3 ms delay was stored as 30 ms: 11% fast).
    ticks = np.round(np.arange(len(stack) + 1) * (100.0 / fps)).astype(int)
    iio.imwrite(path, stack, extension=".gif", duration=(np.diff(ticks) * 10).tolist(), loop=0)
  else:
    _need_ffmpeg()
    import imageio

    # H.264 in yuv420p needs even dimensions: repeat the last row/column rather than let ffmpeg fail.
    pad = ((0, 0), (0, stack.shape[1] % 2), (0, stack.shape[2] % 2), (0, 0))
    stack = np.pad(stack, pad, mode="edge")
    with imageio.get_writer(path, fps=fps, codec="libx264", macro_block_size=1, ffmpeg_log_level="error") as writer:
      for f in stack:
        writer.append_data(f)
  return path


def save(path, frames: Sequence[np.ndarray], fps: float = 30.0) -> Path:
  """Writes ``frames`` by the extension of ``path``: .png keeps the last frame, .gif/.mp4 all of them."""
  ext = check_output(path)
  if ext in IMAGE_FORMATS:
    return save_image(path, frames[-1])
  return save_video(path, frames, fps)


# ----------------------------------------------------------------------------------------------------------
# Interactive viewer
# ----------------------------------------------------------------------------------------------------------


def _viewer_water(scene: mujoco.MjvScene, ocean: Ocean, t: float, center, grid: WaterGrid) -> int:
  scene.ngeom = 0
  return add_water(scene, ocean, t, center, grid=grid)


def _aim_free_camera(model: mujoco.MjModel, data: mujoco.MjData, cam: mujoco.MjvCamera, level: float,
                     name: str = "overview"):
  """Points the viewer's free (orbiting) camera like the model's ``overview`` camera, if it has one."""
  cid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, name)
  if cid < 0:
    return
  pos = np.array(data.cam_xpos[cid], float)
  fwd = -np.array(data.cam_xmat[cid], float).reshape(3, 3)[:, 2]
  dist = 20.0
  if fwd[2] < -1e-3:
    dist = min((level - pos[2]) / fwd[2], 200.0)
  cam.type = mujoco.mjtCamera.mjCAMERA_FREE
  cam.lookat[:] = pos + dist * fwd
  cam.distance = dist
  cam.azimuth = math.degrees(math.atan2(fwd[1], fwd[0]))
  cam.elevation = math.degrees(math.asin(max(-1.0, min(1.0, fwd[2]))))


def launch_viewer(model: mujoco.MjModel, data: mujoco.MjData, hydro, *, grid: WaterGrid | None = None,
                  fps: float = 30.0, seconds: float | None = None, dry_run: bool = False,
                  control: Callable[[mujoco.MjModel, mujoco.MjData], None] | None = None) -> dict:
  """Runs the simulation in ``mujoco.viewer.launch_passive`` in real time, with the water in ``user_scn``
  refreshed ``fps`` times a second around the viewer camera's look-at point, until the window closes (or
  ``seconds`` of simulated time have passed). The patch widens as the camera zooms out. ``dry_run`` builds the same water scene and steps one frame
  without opening a window. Returns {"steps", "sim_time", "water_triangles"}."""
  ocean = _as_ocean(hydro)
  grid = grid or WaterGrid()
  frame_steps = max(1, round(1.0 / (fps * model.opt.timestep)))
  stats = {"steps": 0, "sim_time": 0.0, "water_triangles": 0}

  def advance(k: int):
    for _ in range(k):
      if control is not None:
        control(model, data)
      mujoco.mj_step(model, data)
    stats["steps"] += k

  import mujoco.viewer as mj_viewer  # imported in a dry run too, to check that it can be

  if dry_run:
    scene = mujoco.MjvScene(model, maxgeom=grid.triangles)
    advance(frame_steps)
    center = data.subtree_com[0][:2] if model.nbody > 1 else (0.0, 0.0)
    stats["water_triangles"] = _viewer_water(scene, ocean, data.time, center, grid.for_distance(model.stat.extent))
    stats["sim_time"] = float(data.time)
    return stats

  if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
    raise RuntimeError("the MuJoCo viewer needs a display and none is set (DISPLAY, WAYLAND_DISPLAY); headless, "
                       "render to a file instead (python -m mjfloat render MODEL -o out.gif) or use view --dry-run")
  try:
    handle = mj_viewer.launch_passive(model, data)
  except Exception as exc:
    raise RuntimeError(f"cannot open the MuJoCo viewer window: {exc}. It needs a display; headless, render "
                       "to a file instead (python -m mjfloat render MODEL -o out.gif)") from exc
  with handle as viewer:
    with viewer.lock():
      _aim_free_camera(model, data, viewer.cam, ocean.level)
    t_start = time.perf_counter()
    sim_start = data.time
    while viewer.is_running():
      if seconds is not None and data.time - sim_start >= seconds:
        break
      advance(frame_steps)
      with viewer.lock():
        stats["water_triangles"] = _viewer_water(viewer.user_scn, ocean, data.time, viewer.cam.lookat[:2],
                                                 grid.for_distance(viewer.cam.distance))
      viewer.sync()
      lag = (data.time - sim_start) - (time.perf_counter() - t_start)
      if lag > 0:
        time.sleep(lag)
  stats["sim_time"] = float(data.time)
  return stats
