"""The registries the app is assembled from (``app.teleop.openers``): ``app.sources`` opens
``demo`` and ``replay:FILE.mcap`` only through the openers registered above it, and every
``--bridge`` name has an opener."""

from __future__ import annotations

import pytest

from app.config import BRIDGES, AppConfig, SourceConfig
from app.errors import SourceError
from app.robot import RobotConfig
from app.sim import DemoSource
from app.sources import SourceOpeners, SourceSpec, open_source
from app.teleop.openers import BRIDGE_OPENERS, SOURCE_OPENERS, open_app_source, open_bridge


def test_sources_alone_refuse_a_kind_registered_above_them_and_say_where_it_is():
    with pytest.raises(SourceError, match="demo source is not available.*open_app_source"):
        open_source("demo", SourceConfig())


def test_the_app_opens_the_demo_through_its_registry():
    source = open_app_source("demo", SourceConfig())
    assert isinstance(source, DemoSource) and source.is_demo


def test_an_mcap_replay_goes_to_the_record_package_and_other_replays_stay_in_sources(tmp_path):
    with pytest.raises(SourceError, match=r"replay source: .*missing\.mcap not found"):
        open_app_source(f"replay:{tmp_path / 'missing.mcap'}", SourceConfig())
    assert SOURCE_OPENERS.find(SourceSpec("replay", str(tmp_path / "session"))) is None


def test_a_suffix_opener_wins_over_its_kind():
    by_suffix, by_kind = object(), object()
    openers = SourceOpeners({"replay": lambda s, c: by_kind, "replay:.mcap": lambda s, c: by_suffix})
    assert openers.find(SourceSpec("replay", "a.mcap"))(SourceSpec("replay"), SourceConfig()) \
        is by_suffix
    assert openers.find(SourceSpec("replay", "dir"))(SourceSpec("replay"), SourceConfig()) \
        is by_kind


def test_every_bridge_name_the_config_accepts_has_an_opener():
    assert tuple(BRIDGE_OPENERS) == BRIDGES
    bridge = open_bridge(AppConfig(bridge="sim"), RobotConfig.named("sawyer"))
    assert bridge.name == "sim"
