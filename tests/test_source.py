"""Source hygiene that the interpreter does not check."""

import ast
import collections
import pathlib

import pytest

PACKAGE = pathlib.Path(__file__).resolve().parent.parent / "mjfloat"


@pytest.mark.parametrize("module", sorted(PACKAGE.glob("*.py")), ids=lambda p: p.name)
def test_module_level_names_are_defined_once(module):
  """A second ``@wp.func`` (or def, or class) of the same name silently replaces the first, so an edit to
  the first one never runs."""
  tree = ast.parse(module.read_text())
  names = collections.Counter(node.name for node in tree.body
                              if isinstance(node, (ast.FunctionDef, ast.ClassDef)))
  assert not [name for name, count in names.items() if count > 1]
