"""The command line (python -m mjfloat) and the renderer: outputs, the drawn water, bad input."""

import ctypes.util
import os
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

import mjfloat
from mjfloat import __main__ as cli
from mjfloat import render

ROOT = Path(__file__).resolve().parent.parent
BOAT = ROOT / "models" / "boat.xml"

BLUE_MARGIN = 40
"""A pixel is water-blue when its blue channel exceeds red by this much (and green by a quarter of it)."""
MIN_WATER_FRACTION = 0.5
"""Fraction of the lower half of the boat's overview picture that must be water-blue with the water drawn."""
MAX_DRY_FRACTION = 0.2
"""… and at most this fraction without it (the seabed is sand-coloured): the blue is the drawn water."""
EGL_TIMEOUT = 300
"""Seconds the EGL render subprocess may take (it imports Warp and loads cached kernels)."""


def _blue_fraction(img: np.ndarray) -> float:
  low = img[img.shape[0] // 2:].astype(int)
  blue = (low[..., 2] > low[..., 0] + BLUE_MARGIN) & (low[..., 2] > low[..., 1] + BLUE_MARGIN // 4)
  return float(blue.mean())


@pytest.fixture(scope="module")
def gl():
  """Skips the rendering tests where no OpenGL context can be made (conftest sets MUJOCO_GL=osmesa)."""
  try:
    r = mujoco.Renderer(mujoco.MjModel.from_xml_string("<mujoco/>"), 8, 8)
  except Exception as exc:
    pytest.skip(f"no OpenGL for rendering ({exc}); {render.GL_HELP}")
  r.close()


@pytest.fixture(scope="module")
def boat_model():
  model, hydro = mjfloat.load(BOAT)
  yield model, hydro
  hydro.detach()


@pytest.fixture
def boat(boat_model):
  """The boat with its hydro attached, and a fresh MjData for each test."""
  model, hydro = boat_model
  return model, mujoco.MjData(model), hydro


# -- the water drawn is the water the physics uses ---------------------------------------------------------


def test_water_triangles_lie_on_the_ocean_surface(boat):
  model, data, hydro = boat
  for _ in range(10):
    mujoco.mj_step(model, data)
  grid = render.WaterGrid(extent=8.0, n=4, far_cells=0)
  scene = mujoco.MjvScene(model, maxgeom=grid.triangles)
  added = render.add_water(scene, hydro.ocean, data.time, center=(1.0, -2.0), grid=grid)
  assert added == grid.triangles == scene.ngeom == 32
  pos = np.array([scene.geoms[i].pos for i in range(added)], float)
  mat = np.array([scene.geoms[i].mat for i in range(added)], float)
  # every vertex (origin, origin + edge 1, origin + edge 2) is on the surface the hydro forces query
  for verts in (pos, pos + mat[:, :, 0], pos + mat[:, :, 1]):
    expected = hydro.ocean.height(verts[:, :2], data.time)
    np.testing.assert_allclose(verts[:, 2], expected, atol=2e-3)
  assert np.ptp(pos[:, 2]) > 0.01  # waves, not a flat sheet
  assert np.all(mat[:, 2, 2] > 0)  # unit normals point up
  later = render.water_vertices(hydro.ocean, data.time + 1.0, (1.0, -2.0), grid)
  assert not np.allclose(later[..., 2], render.water_vertices(hydro.ocean, data.time, (1.0, -2.0), grid)[..., 2])


def test_water_coarsens_to_fit_the_scene(boat):
  model, data, hydro = boat
  grid = render.WaterGrid(extent=8.0, n=8, far_cells=0)
  scene = mujoco.MjvScene(model, maxgeom=40)
  with pytest.warns(UserWarning, match="room for 40"):
    added = render.add_water(scene, hydro.ocean, 0.0, grid=grid)
  assert 0 < added <= 40


def test_rendered_frame_shows_the_water(gl, boat):
  model, data, hydro = boat
  for _ in range(20):
    mujoco.mj_step(model, data)
  with render.WaterRenderer(model, hydro, 160, 120) as r:
    wet = r.render(data)
  with render.WaterRenderer(model, hydro, 160, 120, water=False) as r:
    dry = r.render(data)
  assert wet.shape == (120, 160, 3) and wet.dtype == np.uint8
  assert wet.std() > 5.0  # not blank
  assert _blue_fraction(wet) > MIN_WATER_FRACTION
  assert _blue_fraction(dry) < MAX_DRY_FRACTION


def test_render_frames_steps_and_records(gl, boat):
  model, data, hydro = boat
  frames = render.render_frames(model, data, hydro, steps=40, fps=20, width=64, height=48)
  assert len(frames) == 4  # one every 10 steps of 5 ms
  assert data.time == pytest.approx(40 * model.opt.timestep)


def test_no_gl_error_says_what_to_install(boat, monkeypatch):
  model, _, hydro = boat

  def broken(*args, **kwargs):
    raise mujoco.FatalError("an OpenGL platform library has not been loaded into this process")

  monkeypatch.setattr(mujoco, "Renderer", broken)
  with pytest.raises(RuntimeError, match=r"MUJOCO_GL=osmesa.*libosmesa6.*MUJOCO_GL=egl"):
    render.WaterRenderer(model, hydro, 64, 48)


def test_water_renderer_takes_whole_pixels_and_says_when_closed(gl, boat):
  model, data, hydro = boat
  with pytest.raises(ValueError, match=r"image size must be positive whole pixels, got 2\.7x3\.9"):
    render.WaterRenderer(model, hydro, 2.7, 3.9)
  r = render.WaterRenderer(model, hydro, 16, 12)
  r.close()
  with pytest.raises(RuntimeError, match=r"this WaterRenderer is closed"):
    r.render(data)


def test_water_grid_refuses_a_far_edge_that_is_not_a_distance():
  """far=NaN put NaN vertices into the scene."""
  with pytest.raises(ValueError, match=r"water far must be a number of metres >= half the extent \(32\)"):
    render.WaterGrid(far=float("nan"))
  assert render.WaterGrid(far=-5.0, far_cells=0).far_cells == 0  # no far ring: far unused


def test_save_formats(tmp_path):
  frame = np.zeros((8, 8, 3), np.uint8)
  with pytest.raises(ValueError, match=r"'\.jpg'.*\.png, \.gif, \.mp4"):
    render.save(tmp_path / "x.jpg", [frame])
  with pytest.raises(ValueError, match="has no file extension"):
    render.check_output(tmp_path / "x")
  with pytest.raises(ValueError, match=r"the output '.*' has no file extension; name a file ending in one of \.png"):
    render.check_output(tmp_path)  # a folder: the message had read 'unsupported output format no extension'
  with pytest.raises(ValueError, match=r"'\.gif'.*\.png"):
    render.save_image(tmp_path / "x.gif", frame)
  assert render.save(tmp_path / "x.png", [frame]).stat().st_size > 0
  assert render.save_video(tmp_path / "x.gif", [frame, frame + 50], fps=10).stat().st_size > 0


def test_mp4_without_ffmpeg_says_what_to_install(tmp_path, monkeypatch):
  monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import fails as if it were not installed
  with pytest.raises(RuntimeError, match="pip install imageio-ffmpeg.*gif"):
    render.save_video(tmp_path / "x.mp4", [np.zeros((8, 8, 3), np.uint8)], fps=10)


MP4_COLOUR_TOLERANCE = 12
"""Largest per-channel difference, 0–255, between a flat frame and its H.264 decode (chroma subsampling)."""


@pytest.mark.parametrize("shape", [(48, 64), (47, 63)], ids=["even", "odd"])
def test_mp4_round_trip(tmp_path, shape):
  """Frames come back in number, size and colour; odd sizes are padded by one row/column for yuv420p."""
  import imageio.v3 as iio

  colours = [(200, 40, 40), (40, 200, 40), (40, 40, 200), (220, 220, 30)]
  frames = [np.broadcast_to(np.array(c, np.uint8), (*shape, 3)) for c in colours]
  path = render.save_video(tmp_path / "x.mp4", frames, fps=8)
  back = iio.imread(path, index=None, plugin="FFMPEG")
  even = tuple(s + s % 2 for s in shape)
  assert back.shape == (len(colours), *even, 3)
  for got, want in zip(back, colours):
    assert np.abs(got[shape[0] // 2, shape[1] // 2].astype(int) - want).max() <= MP4_COLOUR_TOLERANCE


# -- python -m mjfloat ---------------------------------------------------------------------------------------


def test_demo_quick_writes_report_pictures_and_plots(gl, tmp_path, capsys):
  assert cli.main(["demo", "--quick", "--no-progress", "--out", str(tmp_path)]) == 0
  out = capsys.readouterr().out
  for text in ("boat *", "buoy", "lifebuoy_1", "draft m", "heave std m", "roll std", "pitch std", "submerged",
               "steps/s", "real-time factor", "Hs 2."):
    assert text in out, text
  for name in ("demo.png", "demo.gif", "heave.png", "drift.png"):
    assert (tmp_path / name).stat().st_size > 1000, name
  import imageio.v3 as iio

  picture = iio.imread(tmp_path / "demo.png")
  assert _blue_fraction(picture) > MIN_WATER_FRACTION
  assert len(iio.imread(tmp_path / "demo.gif", index=None)) >= 5


def test_render_gif(gl, tmp_path, capsys):
  out = tmp_path / "boat.gif"
  args = ["render", "boat", "-o", str(out), "--seconds", "0.3", "--fps", "10", "--width", "96", "--height", "64",
          "--camera", "track", "--hs", "1", "--no-progress"]
  assert cli.main(args) == 0
  assert "wrote" in capsys.readouterr().out
  import imageio.v3 as iio

  frames = iio.imread(out, index=None)
  assert frames.shape == (3, 64, 96, 3)


def test_render_mp4(gl, tmp_path, capsys):
  out = tmp_path / "boat.mp4"
  args = ["render", "boat", "-o", str(out), "--seconds", "0.5", "--fps", "10", "--width", "96", "--height", "64",
          "--hs", "1", "--no-progress"]
  assert cli.main(args) == 0
  import imageio.v3 as iio

  frames = iio.imread(out, index=None, plugin="FFMPEG")
  assert frames.shape == (5, 64, 96, 3)
  assert _blue_fraction(frames[-1]) > MIN_WATER_FRACTION


def test_render_mp4_of_odd_size_reports_the_padded_frames(gl, tmp_path, capsys):
  out = tmp_path / "boat.mp4"
  args = ["render", "boat", "-o", str(out), "--seconds", "0.1", "--fps", "10", "--width", "63", "--height", "47",
          "--no-progress"]
  assert cli.main(args) == 0
  import imageio.v3 as iio

  assert iio.imread(out, index=None, plugin="FFMPEG").shape[1:3] == (48, 64)
  assert "64x48 (padded from 63x47: H.264 needs even sides)" in capsys.readouterr().out


@pytest.mark.skipif(ctypes.util.find_library("EGL") is None,
                    reason="no libEGL (Debian: libegl1 libegl-mesa0, as README's test command installs)")
def test_render_through_egl(tmp_path):
  """The EGL backend, which headless GPU machines use, renders the same picture path. Here it runs on
  Mesa's software EGL device; on a GPU machine the same code gets NVIDIA's EGL."""
  out = tmp_path / "boat.png"
  env = {**os.environ, "MUJOCO_GL": "egl"}
  env.pop("PYOPENGL_PLATFORM", None)  # MuJoCo sets it from MUJOCO_GL; an inherited 'osmesa' would conflict
  code = ("import sys; from mjfloat import __main__ as cli; "
          "r = cli.main(['render', 'boat', '-o', sys.argv[1], '--seconds', '0.1', '--width', '96', "
          "'--height', '64', '--no-progress']); "
          "assert 'mujoco.egl' in sys.modules and 'mujoco.osmesa' not in sys.modules, sorted(sys.modules); "
          "sys.exit(r)")
  run = subprocess.run([sys.executable, "-c", code, str(out)], env=env, capture_output=True, text=True,
                       timeout=EGL_TIMEOUT)
  assert run.returncode == 0, run.stderr[-2000:]
  import imageio.v3 as iio

  assert _blue_fraction(iio.imread(out)) > MIN_WATER_FRACTION


def test_render_bad_extension(capsys):
  assert cli.main(["render", "boat", "-o", "out.jpg"]) == 2
  err = capsys.readouterr().err
  assert "unsupported output format '.jpg'" in err and ".png, .gif, .mp4" in err


def test_render_unknown_camera(capsys, tmp_path):
  assert cli.main(["render", "boat", "-o", str(tmp_path / "x.png"), "--camera", "nope"]) == 2
  assert "no camera named 'nope'" in capsys.readouterr().err


def test_render_size_beyond_an_offscreen_buffer(capsys, tmp_path):
  assert cli.main(["render", "boat", "-o", str(tmp_path / "x.png"), "--width", "100000", "--height", "100000"]) == 2
  assert "--width and --height must be in [1, 8192] pixels" in capsys.readouterr().err


def test_bench_only_matching_nothing_names_the_scripts(capsys):
  assert cli.main(["bench", "--only", "nosuchbench"]) == 2
  err = capsys.readouterr().err
  assert "--only 'nosuchbench' matches no benchmark script" in err and "bench_cpu" in err


def test_unknown_model(capsys):
  assert cli.main(["view", "no/such/model.xml", "--dry-run"]) == 2
  err = capsys.readouterr().err
  assert "model file not found: 'no/such/model.xml'" in err and "boat" in err


def test_mjcf_error_carries_mujocos_message(tmp_path, capsys):
  bad = tmp_path / "bad.xml"
  bad.write_text("<mujoco>\n  <worldbody>\n    <geom type='sphere' size='oops'/>\n  </worldbody>\n</mujoco>\n")
  assert cli.main(["render", str(bad), "-o", str(tmp_path / "x.png")]) == 2
  err = capsys.readouterr().err
  assert "cannot load MJCF" in err and "bad.xml" in err and "line" in err.lower()


def test_bad_sea_state_flags(capsys):
  assert cli.main(["view", "boat", "--dry-run", "--calm", "--hs", "2"]) == 2
  assert "--calm cannot go with" in capsys.readouterr().err


GERSTNER_BOX = """<mujoco><custom><text name="mjfloat/ocean" data="gerstner"/>
<numeric name="mjfloat/waves" data="0.5 30 0 0 0"/></custom><worldbody><body><freejoint/>
<geom type="box" size=".5 .5 .2" density="500"/></body></worldbody></mujoco>"""


def test_sea_state_flags_replace_a_models_gerstner_waves_and_name_themselves(tmp_path, capsys):
  """--hs on a model of Gerstner waves was refused, telling the user to edit the file; a flag's bad value was
  blamed on a custom field of the model."""
  model = tmp_path / "gerstner_box.xml"
  model.write_text(GERSTNER_BOX)
  assert cli.main(["view", str(model), "--dry-run", "--hs", "2"]) == 0
  assert cli.main(["view", "boat", "--dry-run", "--wind-speed", "100"]) == 2
  assert "error: --wind-speed: wind_speed must be in [0.1, 40.0] m/s, got 100.0" in capsys.readouterr().err


def test_an_output_that_cannot_be_written_is_refused_before_simulating(tmp_path, capsys):
  """It ended in a traceback after the whole run."""
  blocker = tmp_path / "a_file"
  blocker.write_text("")
  assert cli.main(["render", "boat", "-o", str(blocker / "x.png"), "--seconds", "1000"]) == 2
  assert f"-o: cannot make the folder '{blocker}'" in capsys.readouterr().err
  assert cli.main(["demo", "--quick", "--out", str(blocker)]) == 2
  assert f"--out: cannot make the folder '{blocker}'" in capsys.readouterr().err
  if Path("/proc").is_dir():  # root passes access(); /proc takes no new files: it failed after the run
    assert cli.main(["render", "boat", "-o", "/proc/x.png", "--seconds", "1000"]) == 2
    assert "-o: the folder '/proc' takes no new files" in capsys.readouterr().err
  assert cli.main(["render", "boat", "-o", str(tmp_path / "x.gif"), "--fps", "60"]) == 2
  assert "--fps 60: a GIF's frames must last at least 20 ms" in capsys.readouterr().err
  assert cli.main(["render", "boat", "-o", str(tmp_path / "x.gif"), "--seconds", "0.001"]) == 2
  assert "--seconds 0.001 is shorter than the model's time step (0.005 s)" in capsys.readouterr().err


GIF_TIME_ATOL = 0.01
"""s: a GIF's playing time against the simulated time of its frames (its delays are whole centiseconds)."""


def test_frames_are_written_at_the_rate_they_were_recorded_at(tmp_path):
  """At dt = 5 ms, 30 frames/s records every 7 steps (35 ms): written at 30 frames/s, the animation ran 13%
  fast (Pillow stored 33.3 ms as 30 ms besides)."""
  assert render.frame_every(30.0, 0.005) == 7 and render.recorded_fps(30.0, 0.005) == pytest.approx(1 / 0.035)
  frames = [np.full((8, 8, 3), i, np.uint8) for i in range(29)]
  path = render.save_video(tmp_path / "x.gif", frames, fps=render.recorded_fps(30.0, 0.005))
  from PIL import Image

  with Image.open(path) as gif:
    delays = []
    for i in range(gif.n_frames):
      gif.seek(i)
      delays.append(gif.info["duration"])
  assert sum(delays) / 1000.0 == pytest.approx(29 * 0.035, abs=GIF_TIME_ATOL)


def test_view_dry_run(capsys):
  assert cli.main(["view", "boat", "--dry-run", "--hs", "1.5", "--points", "100"]) == 0
  out = capsys.readouterr().out
  assert "no window opened" in out and "7200 water triangles" in out and "hs=1.5" in out
  args = cli.build_parser().parse_args(["view", "scene", "--wind-speed", "12", "--calm"])
  assert args.model == "scene" and args.wind_speed == 12 and args.calm and not args.dry_run


def test_bench_runs_each_script(tmp_path, monkeypatch, capsys):
  monkeypatch.setattr(cli, "BENCHMARKS", tmp_path)
  assert cli.main(["bench"]) == 0
  assert "no benchmark scripts" in capsys.readouterr().out
  (tmp_path / "bench_ok.py").write_text("import sys\nassert sys.argv[1:] == ['--quick']\n")
  (tmp_path / "bench_fails.py").write_text("raise SystemExit(3)\n")
  (tmp_path / "common.py").write_text("raise SystemExit('a helper module must not run')\n")
  monkeypatch.setattr(cli, "ROOT", tmp_path)
  assert cli.main(["bench", "--quick"]) == 1
  captured = capsys.readouterr()
  assert "bench_ok.py: exit 0" in captured.out and "bench_fails.py: exit 3" in captured.out
  assert "common.py" not in captured.out and "failed: bench_fails.py" in captured.err
  assert cli.main(["bench", "--quick", "--only", "ok"]) == 0


def test_module_entry_point_errors_without_traceback(tmp_path):
  env = dict(os.environ, PYTHONPATH=str(ROOT))
  run = subprocess.run([sys.executable, "-m", "mjfloat", "render", "nosuch", "-o", str(tmp_path / "x.png")],
                       capture_output=True, text=True, cwd=tmp_path, env=env, timeout=120)
  assert run.returncode == 2
  assert "model file not found: 'nosuch'" in run.stderr
  assert "Traceback" not in run.stderr
