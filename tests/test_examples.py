"""Each script in examples/ runs with --quick and prints its report."""

import importlib.util
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _example(name: str):
  spec = importlib.util.spec_from_file_location(f"example_{name}", EXAMPLES / f"{name}.py")
  module = importlib.util.module_from_spec(spec)
  spec.loader.exec_module(module)
  return module


@pytest.mark.parametrize("name, expected", [
  ("boat_in_storm", ["hs=4", "heave (COM z)", "roll:", "pitch:", "submerged volume fraction"]),
  ("moored_buoy", ["excursion from above the anchor", "mooring length", "limit 27.40 m", "mooring tension"]),
  ("person_overboard", ["with jacket", "no jacket", "calm", "Hs 1.5 m", "mouth above", "face-up"]),
  ("batched_rollout", ["4 boats x 100 steps", "heave std", "worlds with hydro flags: 0; finite: True"]),
])
def test_example_quick(name, expected, capsys):
  assert _example(name).main(["--quick"]) == 0
  out = capsys.readouterr().out
  for text in expected:
    assert text in out, text


def test_boat_in_storm_rejects_bad_render_format(tmp_path):
  with pytest.raises(ValueError, match=r"'\.avi'.*\.png, \.gif, \.mp4"):
    _example("boat_in_storm").main(["--quick", "--render", str(tmp_path / "x.avi")])
