"""Benchmark scenes: data only. Each runner reads these and prints `scene.metric value` lines."""

from pathlib import Path

MODELS = Path(__file__).resolve().parent.parent / "models"

OCEAN_SIZES = (128, 256, 512)
"""FFT resolutions whose refresh is timed."""

QUERY_POINTS = {"cpu": 200_000, "cuda": 16_000_000}
"""Points per height+velocity query batch."""

CPU_SCENES = {
  # per-body cost: N identical boxes, so the per-call overhead is amortised and reported separately
  "boxes": {"mjcf": "boxes", "nbody": 10, "points": (500, 1000), "ocean": {"kind": "fft", "wind_speed": 10.0, "resolution": 256}},
  "boxes_calm": {"mjcf": "boxes", "nbody": 10, "points": (500, 1000), "ocean": {"kind": "calm"}},
  "fleet": {"mjcf": MODELS / "fleet.xml", "timestep": 0.005, "ocean": {"kind": "fft", "wind_speed": 10.0, "resolution": 256}},
  # environments of one model reset at different moments, stepped in turn (a vectorised RL environment)
  "envs": {"mjcf": MODELS / "boat.xml", "envs": 8, "stagger": 0.37, "ocean": {"kind": "fft", "wind_speed": 10.0, "resolution": 256}},
}

GPU_SCENES = {
  "boat": {"mjcf": MODELS / "boat.xml", "nworld": (1024, 8192, 32768), "points": (500, 1000),
           "ocean": {"kind": "fft", "wind_speed": 12.0, "resolution": 256}},
}
