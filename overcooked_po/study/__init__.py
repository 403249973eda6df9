"""The browser study: participants play beside the robot in a browser and answer SAGAT
questions; every participant-round is recorded as an episode file that ``evaluate.py --study``
scores as it is.

- :mod:`.config`: the study TOML (``load_config``), the paper's protocol by default;
- :mod:`.game`: one participant-round (robot, key queue, SAGAT pauses, recording);
- :mod:`.session`: a participant's connection and game loop (asyncio, ``tick_hz``);
- :mod:`.server`: the FastAPI app (``create_app``, ``run_in_thread``); :mod:`.cli` the
  ``overcooked-po-study serve`` command. These two need the ``study`` extra.
"""

from .config import ConfigError, StageConfig, StudyConfig, load_config, paper_config
from .protocol import ProtocolError

__all__ = ["ConfigError", "ProtocolError", "StageConfig", "StudyConfig", "load_config",
           "paper_config"]
