"""A stable-baselines3 ``VecEnv`` over :class:`~overcooked_po.vector.OvercookedPOVectorEnv`, so
SB3 algorithms train on the batched engine directly (the ``rl`` extra).

SB3's conventions: ``step`` returns ``(obs, rewards, dones, infos)`` with ``infos`` a list of
one dict per game; a game that ends is restarted in the same step, its last observation in
``infos[i]["terminal_observation"]`` and ``infos[i]["TimeLimit.truncated"]`` true when it hit
the horizon (ticks) without terminating.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode
from stable_baselines3.common.vec_env import VecEnv

from ..core.errors import OvercookedPOError
from .envs import OvercookedPOVectorEnv


class SB3VecEnv(VecEnv):
    """The SB3 ``VecEnv`` of an :class:`OvercookedPOVectorEnv` built with
    ``autoreset_mode="same_step"`` (or of one built here: ``SB3VecEnv(num_envs=8,
    layout="cramped_room", ...)`` passes the keywords on).
    """

    def __init__(self, env: OvercookedPOVectorEnv | None = None, **kwargs: Any) -> None:
        if env is None:
            env = OvercookedPOVectorEnv(autoreset_mode="same_step", **kwargs)
        elif kwargs:
            raise OvercookedPOError(
                f"keyword arguments {sorted(kwargs)} apply only when SB3VecEnv builds the env"
            )
        if env.metadata["autoreset_mode"] is not AutoresetMode.SAME_STEP:
            raise OvercookedPOError(
                "SB3VecEnv needs an OvercookedPOVectorEnv with autoreset_mode='same_step' (SB3 "
                "restarts a game in the step that ends it)"
            )
        self.env = env
        self._actions: np.ndarray | None = None
        super().__init__(env.num_envs, env.single_observation_space, env.single_action_space)

    def reset(self) -> np.ndarray:
        """Restart every game; the seed given to :meth:`seed` (if any) is used once."""
        seed = self._seeds[0] if self._seeds and self._seeds[0] is not None else None
        obs, _ = self.env.reset(seed=seed)
        self._reset_seeds()
        self._reset_options()
        return obs

    def step_async(self, actions: np.ndarray) -> None:
        """Remember the actions (one per game) for :meth:`step_wait`."""
        self._actions = np.asarray(actions).reshape(self.num_envs).astype(np.int64)

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        """Step every game with the remembered actions."""
        obs, rewards, terminated, truncated, infos = self.env.step(self._actions)
        dones = terminated | truncated
        out: list[dict[str, Any]] = [{} for _ in range(self.num_envs)]
        if dones.any():
            final = infos["final_obs"]
            for g in np.flatnonzero(dones).tolist():
                out[g]["terminal_observation"] = final[g]
                out[g]["TimeLimit.truncated"] = bool(truncated[g] and not terminated[g])
        return obs, rewards.astype(np.float32), dones, out

    def close(self) -> None:
        """Nothing to release."""

    def _indices(self, indices: Any) -> list[int]:
        return list(self._get_indices(indices))

    def get_attr(self, attr_name: str, indices: Any = None) -> list[Any]:
        """The attribute of the vector env, once per game asked for (games share it)."""
        return [getattr(self.env, attr_name)] * len(self._indices(indices))

    def set_attr(self, attr_name: str, value: Any, indices: Any = None) -> None:
        """Set an attribute of the vector env (all games share it)."""
        setattr(self.env, attr_name, value)

    def env_method(
        self, method_name: str, *method_args: Any, indices: Any = None, **method_kwargs: Any
    ) -> list[Any]:
        """Call a method of the vector env once; its result is returned once per game."""
        result = getattr(self.env, method_name)(*method_args, **method_kwargs)
        return [result] * len(self._indices(indices))

    def env_is_wrapped(self, wrapper_class: type, indices: Any = None) -> list[bool]:
        """False for every game: the games are not gymnasium envs that could be wrapped."""
        return [False] * len(self._indices(indices))

    def get_images(self) -> Sequence[np.ndarray | None]:
        """No rendering on the batched engine."""
        return [None] * self.num_envs

    def _get_indices(self, indices: Any) -> Iterable[int]:
        if indices is None:
            return range(self.num_envs)
        if isinstance(indices, int):
            return [indices]
        return indices
