"""Trained SB3 checkpoints as players: ``agents.make_policy("sb3", path=...)``."""

from __future__ import annotations

import json
import os
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.base_class import BaseAlgorithm

from overcooked_po.core.errors import ObservationError, OvercookedPOError

from . import CHECKPOINT_DIR
from .wrappers import BELIEF_CHANNELS, BeliefTracker

_RECURRENT_MODULE = "sb3_contrib"


def shipped_checkpoints() -> list[str]:
    """Names of the shipped checkpoints (``SB3Policy(name)`` loads one)."""
    return sorted(p.stem for p in CHECKPOINT_DIR.glob("*.zip"))


def is_recurrent(path: str | os.PathLike) -> bool:
    """Whether the SB3 checkpoint at ``path`` holds a recurrent (sb3-contrib) policy."""
    with zipfile.ZipFile(path) as archive:
        data = json.loads(archive.read("data"))
    return data.get("policy_class", {}).get("__module__", "").startswith(_RECURRENT_MODULE)


def load_model(path: str | os.PathLike) -> BaseAlgorithm:
    """A PPO or RecurrentPPO checkpoint on the CPU: a ``.zip`` path (the suffix may be left
    out) or the name of a shipped checkpoint (:func:`shipped_checkpoints`)."""
    p = Path(path)
    for candidate in (p, p.with_suffix(".zip"), CHECKPOINT_DIR / f"{p.name}.zip"):
        if candidate.is_file():
            p = candidate
            break
    else:
        raise OvercookedPOError(
            f"checkpoint {os.fspath(path)!r} does not exist; give a .zip path or a shipped "
            f"checkpoint: {', '.join(shipped_checkpoints()) or 'none'}"
        )
    if not zipfile.is_zipfile(p):
        raise OvercookedPOError(f"checkpoint {os.fspath(p)!r} is not an SB3 .zip checkpoint")
    if is_recurrent(p):
        from sb3_contrib import RecurrentPPO

        return RecurrentPPO.load(p, device="cpu")
    return PPO.load(p, device="cpu")


class SB3Policy:
    """A trained PPO / RecurrentPPO checkpoint acting through the agents policy interface.

    ``act(observation, info)`` takes the agent's grid observation. A checkpoint trained with
    belief channels (``belief: true``: the model expects ``len(BELIEF_CHANNELS)`` more channels
    than it is given) keeps its own belief with ``tracker`` from ``info["symbolic"]``, as in
    training. ``deterministic`` picks the most probable action, else samples from the policy
    with a generator seeded by ``reset(seed)``. A recurrent policy's memory is cleared by
    ``reset``.
    """

    def __init__(self, path: str | os.PathLike, deterministic: bool = True,
                 tracker: str = "lp") -> None:
        self.path = os.fspath(path)
        self.model = load_model(path)
        self.deterministic = bool(deterministic)
        self.tracker = tracker
        self.shape = tuple(self.model.observation_space.shape)
        self.recurrent = hasattr(self.model.policy, "lstm_actor")
        self._rng = np.random.default_rng()
        self._beliefs: BeliefTracker | None = None
        self._new_episode = True
        self._lstm: tuple[torch.Tensor, ...] | None = None

    def reset(self, seed: int | None = None) -> None:
        """Start an episode: clears the recurrent state and the belief; reseeds sampling."""
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        self._new_episode = True
        self._lstm = None

    def act(self, observation: Any, info: Mapping[str, Any]) -> int:
        """An action index 0..5 for the agent's grid observation (``info`` as the env gives
        it; ``symbolic`` and ``layout`` are read for belief checkpoints)."""
        obs = np.asarray(observation, np.float32)
        if obs.shape != self.shape:
            obs = self._with_belief(obs, info)
        elif self._beliefs is not None:
            raise ObservationError(
                f"checkpoint {self.path!r} expects observations of shape {self.shape} plus "
                f"belief channels, got {obs.shape}"
            )
        probs = self._probabilities(obs)
        self._new_episode = False
        if self.deterministic:
            return int(np.argmax(probs))
        return int(self._rng.choice(len(probs), p=probs / probs.sum()))

    def _with_belief(self, obs: np.ndarray, info: Mapping[str, Any]) -> np.ndarray:
        n = len(BELIEF_CHANNELS)
        if obs.ndim != 3 or (obs.shape[0] + n, *obs.shape[1:]) != self.shape:
            raise ObservationError(
                f"checkpoint {self.path!r} expects observations of shape {self.shape}, got "
                f"{obs.shape}: it was trained on another kitchen or observation type"
            )
        layout = info["layout"]
        if self._beliefs is None:
            self._beliefs = BeliefTracker(self.tracker, layout, layout.horizon)
        return self._beliefs.observe(obs, info, self._new_episode)

    def _probabilities(self, obs: np.ndarray) -> np.ndarray:
        policy = self.model.policy
        with torch.no_grad():
            x = torch.as_tensor(obs[None])
            if self.recurrent:
                if self._lstm is None:
                    shape = policy.lstm_hidden_state_shape
                    self._lstm = (torch.zeros(shape), torch.zeros(shape))
                start = torch.tensor([float(self._new_episode)])
                dist, self._lstm = policy.get_distribution(x, self._lstm, start)
            else:
                dist = policy.get_distribution(x)
            return dist.distribution.probs[0].numpy().astype(np.float64)
