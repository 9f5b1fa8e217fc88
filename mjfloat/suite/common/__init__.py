"""Assets shared by the domains of the water suite: include files and meshes, read once.

The XML files include ``./common/materials.xml``, ``./common/skybox.xml`` and ``./common/visual.xml``
and set ``<compiler meshdir="./common/"/>``; every file of this folder is passed to MuJoCo as an asset
under the name ``./common/<file>``, so the models compile from strings without touching the disk again.
"""

import os

_SUITE_DIR = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
_COMMON_DIR = os.path.join(_SUITE_DIR, "common")
_ASSET_SUFFIXES = (".xml", ".obj", ".stl", ".png")


def _read(path: str) -> bytes:
  with open(path, "rb") as f:
    return f.read()


ASSETS = {
  f"./common/{name}": _read(os.path.join(_COMMON_DIR, name))
  for name in sorted(os.listdir(_COMMON_DIR))
  if name.endswith(_ASSET_SUFFIXES)
}
"""{asset name: bytes} for every include file and mesh in ``common/``."""


def read_model(model_filename: str) -> str:
  """The text of a domain's XML file (a name relative to the suite folder, e.g. ``"boat.xml"``)."""
  return _read(os.path.join(_SUITE_DIR, model_filename)).decode()
