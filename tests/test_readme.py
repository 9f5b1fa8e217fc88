"""README's quick start and CI agree: .ci/run runs README's test command verbatim."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def test_ci_runs_the_readme_test_command_verbatim():
  readme = (ROOT / "README.md").read_text()
  quick = readme.split("## Quick start", 1)[1].split("\n## ", 1)[0]
  commands = re.findall(r"```bash\n(.+?)\n```", quick, flags=re.S)
  assert len(commands) == 2, "the quick start is exactly two commands"
  assert "python -m mjfloat demo" in commands[0] and "pytest" in commands[1]
  assert commands[1] in (ROOT / ".ci" / "run").read_text()
