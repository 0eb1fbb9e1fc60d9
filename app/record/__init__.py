"""Recording demonstrations: episodes as a LeRobotDataset v3.0 and the session as MCAP.

- ``sample.py``: :class:`RecordSample`, one frame's record, built from a snapshot;
- ``episode.py``: :class:`EpisodeModel` / :class:`EpisodeStatus` (start, stop, discard,
  task, counter, elapsed);
- ``recorder.py``: :class:`Recorder`, the pipeline listener tying them together (its
  writes go through :class:`app.write_queue.WriteQueue`);
- ``lerobot_layout.py`` / ``lerobot_writer.py`` / ``video.py`` / ``stats.py``: the dataset;
- ``mcap_writer.py`` / ``mcap_schemas.py`` / ``mcap_replay.py``: MCAP out and back in;
- ``inspect.py`` / ``cli.py``: ``handsfree dataset info|check DIR``.
"""

from app.record.episode import EpisodeModel, EpisodeStatus
from app.record.lerobot_writer import LeRobotWriter, SavedEpisode
from app.record.recorder import AutoSplit, Recorder
from app.record.sample import RecordSample, sample_of

__all__ = ["AutoSplit", "EpisodeModel", "EpisodeStatus", "LeRobotWriter", "RecordSample",
           "Recorder", "SavedEpisode", "sample_of"]
