"""The shape rules of app/ (``python -m app.devtools.layers``): the checker finds each kind
of broken rule in a made-up package, and app/ itself breaks none."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from app.devtools import layers

REPO = Path(__file__).resolve().parents[2]


def _package(tmp_path: Path, files: dict[str, str]) -> Path:
    root = tmp_path / "app"
    for name, text in {"__init__.py": "", **files}.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        for parent in path.relative_to(root).parents:
            (root / parent / "__init__.py").touch()
        path.write_text(text)
    return root


def _messages(root: Path, **kwargs) -> list[str]:
    return [str(p) for p in layers.check(root, "app", **kwargs)]


def test_a_clean_package_passes(tmp_path):
    root = _package(tmp_path, {"errors.py": "class E(Exception): ...\n",
                               "sources/a.py": "from app.errors import E\n",
                               "teleop/b.py": "from app.sources import a\nimport app.errors\n",
                               "ui/c.py": "from app.teleop.b import a\n"})
    assert _messages(root, allowed_inits={}) == []


def test_an_import_up_a_layer_is_reported_with_its_line(tmp_path):
    root = _package(tmp_path, {"sources/spec.py": "import os\n\ndef f():\n"
                               "    from app.sim.demo import D\n",
                               "sim/demo.py": "D = 1\n"})
    [message] = _messages(root, allowed_inits={})
    assert "sources/spec.py:4" in message and "app.sim.demo, up a layer" in message


def test_an_import_sideways_within_a_layer_is_reported(tmp_path):
    root = _package(tmp_path, {"geometry/g.py": "from app.robot import r\n",
                               "robot/r.py": ""})
    [message] = _messages(root, allowed_inits={})
    assert "sideways" in message and "app.geometry.g imports app.robot.r" in message


def test_an_allowed_upward_import_is_not_reported(tmp_path):
    root = _package(tmp_path, {"sources/spec.py": "from app.sim import demo\n",
                               "sim/demo.py": ""})
    allowed = {("app.sources.spec", "app.sim.demo"): "a reason"}
    assert _messages(root, allowed_upward=allowed, allowed_inits={}) == []


def test_a_circle_inside_one_package_is_reported(tmp_path):
    root = _package(tmp_path, {"geometry/a.py": "from . import b\n",
                               "geometry/b.py": "def f():\n    from app.geometry.c import x\n",
                               "geometry/c.py": "from app.geometry.a import y\n"})
    [message] = _messages(root, allowed_inits={})
    assert "import circle between app.geometry.a, app.geometry.b, app.geometry.c" in message


def test_a_type_checking_import_counts(tmp_path):
    root = _package(tmp_path, {"record/a.py": "from typing import TYPE_CHECKING\n"
                               "if TYPE_CHECKING:\n    from app.teleop.s import S\n",
                               "teleop/s.py": "S = 1\n"})
    [message] = _messages(root, allowed_inits={})
    assert "app.record.a imports app.teleop.s, up a layer" in message


def test_a_constructor_over_six_parameters_is_reported_unless_allowed(tmp_path):
    init = "class Big:\n    def __init__(self, a, b, c, d, e, f, *, g=1):\n        pass\n"
    root = _package(tmp_path, {"robot/big.py": init,
                               "robot/ok.py": init.replace(", *, g=1", "")})
    [message] = _messages(root, allowed_inits={})
    assert "app.robot.big.Big.__init__ takes 7 parameters" in message
    assert _messages(root, allowed_inits={"app.robot.big.Big": "a reason"}) == []


def test_a_stale_allow_list_entry_is_reported(tmp_path):
    root = _package(tmp_path, {"robot/small.py": "class S:\n    def __init__(self, a):\n"
                               "        pass\n"})
    [message] = _messages(root, allowed_inits={"app.robot.small.S": "was long"})
    assert "app.robot.small.S, which no longer takes over the limit" in message


def test_a_module_over_400_lines_is_reported(tmp_path):
    root = _package(tmp_path, {"gestures/long.py": "x = 1\n" * 401,
                               "gestures/fits.py": "x = 1\n" * 400})
    [message] = _messages(root, allowed_inits={})
    assert "gestures/long.py: 401 lines, over 400" in message


def test_a_package_in_no_layer_is_named(tmp_path):
    root = _package(tmp_path, {"newthing/a.py": "from app.errors import E\n",
                               "errors.py": "class E(Exception): ...\n"})
    with pytest.raises(KeyError, match="app.newthing is in no layer"):
        layers.check(root, "app", allowed_inits={})


def test_the_command_line_exits_1_on_a_problem_and_names_it(tmp_path):
    root = _package(tmp_path, {"sources/spec.py": "from app.ui import page\n",
                               "ui/page.py": ""})
    run = subprocess.run([sys.executable, "-m", "app.devtools.layers", str(root)], cwd=REPO,
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 1
    assert "app.sources.spec imports app.ui.page, up a layer" in run.stdout


def test_app_keeps_every_rule():
    problems = layers.check(REPO / "app")
    assert not problems, "\n".join(str(p) for p in problems)
