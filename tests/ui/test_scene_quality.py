"""``--scene-quality light``: the page is told to draw the 3-D view without shadows and
without the environment map (what costs a software-rendering browser most of a frame);
``full`` leaves viser's lighting as it is."""

from __future__ import annotations

import pytest
from apphelpers import RawViewer, make_app

from app.config import ServerConfig
from app.errors import ConfigError
from app.ui.serve import build_parser, config_from_args


def _lighting(app) -> dict[str, dict]:
    viewer = RawViewer(app)
    try:
        return {m["type"]: m for m in viewer.received_until_marker(app)
                if m.get("type") in ("EnableLightsMessage", "EnvironmentMapMessage")}
    finally:
        viewer.close()


@pytest.mark.parametrize("quality", ["light", "full"])
def test_the_page_is_told_the_lighting_of_the_chosen_quality(quality) -> None:
    app = make_app(robot_shapes=True, scene_quality=quality)
    try:
        sent = _lighting(app)
    finally:
        app.stop()
    if quality == "light":
        assert sent["EnableLightsMessage"]["enabled"] is True
        assert sent["EnableLightsMessage"]["cast_shadow"] is False
        assert sent["EnvironmentMapMessage"]["hdri_data"] is None
    else:
        assert sent == {}, "full quality keeps viser's own lights, shadows and environment"


def test_the_option_reaches_the_server_config_and_a_bad_one_is_named() -> None:
    args = build_parser().parse_args(["--scene-quality", "light"])
    assert config_from_args(args).server.scene_quality == "light"
    assert config_from_args(build_parser().parse_args([])).server.scene_quality == "full"
    with pytest.raises(ConfigError, match="--scene-quality 'low'.*full, light"):
        ServerConfig(scene_quality="low")
