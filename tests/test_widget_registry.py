"""One list of the lessons' widgets: ``content.source.WIDGETS``. The page has one module
per name in ``web/js/widgets/`` and mounts whatever name the server wrote, so a name
without its module, or a module the registry does not name, is an error here."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from lagrangelab.content.source import WIDGETS

FOLDER = Path(__file__).resolve().parents[1] / "web" / "js" / "widgets"
HELPERS = {"index"}  # the folder's shared module: mountWidgets and the widgets' helpers


def test_every_widget_module_is_in_the_registry():
    modules = {p.stem for p in FOLDER.glob("*.js")} - HELPERS
    assert modules == set(WIDGETS)


@pytest.mark.parametrize("name", sorted(WIDGETS))
def test_a_widget_has_a_module_that_mounts(name):
    source = (FOLDER / f"{name}.js").read_text()
    assert re.search(r"^export (async )?function mount\(", source, re.M), name
    assert re.fullmatch(r"[a-z][a-z0-9-]*", name)  # what widgets/index.js accepts


def test_the_authoring_guide_names_every_widget():
    guide = (FOLDER.parents[2] / "docs" / "authoring.md").read_text()
    section = guide[guide.index("### `{widget}`") :]
    section = section[: section.index("\n### ", 1)]
    named = set(re.findall(r"`([a-z][a-z0-9-]*)` \(", section))
    assert named == set(WIDGETS)
