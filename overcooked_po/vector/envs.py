"""Vector envs on the batched engine: one learner per game with batched partners (a Gymnasium
``VectorEnv``) and every agent learning (a batched multi-agent env for self-play).

Autoreset follows Gymnasium 1.x. ``autoreset_mode="next_step"`` (the default, Gymnasium's
``AutoresetMode.NEXT_STEP``): the step that ends a game returns its last observation; the next
``step`` ignores that game's actions, restarts it and returns its first observation with reward
0 and ``terminated = truncated = False``. ``"same_step"`` (``AutoresetMode.SAME_STEP``): the
step that ends a game restarts it at once and returns the first observation of the new episode;
the last one is in ``infos["final_obs"]`` (an object array, None for games that did not end,
masked by ``infos["_final_obs"]``) and the ended games' infos in ``infos["final_info"]``.

Infos stay small: ``sparse_reward`` and ``shaped_reward`` (each agent's own, float64 per game),
``event_counts`` (int64 (games, 7), ``core.EVENT_KINDS`` order), each with its ``_key`` mask as
Gymnasium's vector infos have; no Layout or GameState objects. ``engine.get_state(i)`` gives a
game's state when one is wanted.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import gymnasium
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..core.errors import (
    ActionError,
    LayoutError,
    ObservationError,
    OvercookedPOError,
    StateError,
    suggest,
)
from ..core.layout import Layout
from ..core.rules import N_ACTIONS
from ..envs.encoding import GridEncoder
from ..envs.features import feature_space
from ..envs.parallel import check_seed
from ..visibility import USER_VIEW, ObservationLike, View, ViewLike
from .engine import VectorEngine
from .features import featurize_batch
from .masks import legal_actions
from .partners import BatchPartner, make_partner

AUTORESET_MODES = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP}
_SEED_BOUND = 2**63


def _mode(mode: Any) -> AutoresetMode:
    if isinstance(mode, AutoresetMode) and mode in AUTORESET_MODES.values():
        return mode
    if isinstance(mode, str) and mode.lower().replace("-", "_") in AUTORESET_MODES:
        return AUTORESET_MODES[mode.lower().replace("-", "_")]
    raise OvercookedPOError(
        f"autoreset_mode {mode!r} is invalid; valid: 'next_step', 'same_step' (or "
        "gymnasium.vector.AutoresetMode.NEXT_STEP / SAME_STEP)"
    )


def _num_envs(num_envs: Any) -> int:
    if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
        raise LayoutError(f"num_envs {num_envs!r} must be a whole number of games >= 1")
    return int(num_envs)


def _first_seed(seed: Any) -> int | None:
    """The seed of a vector reset: None, a whole number, or a list (its first entry)."""
    if isinstance(seed, (list, tuple)):
        if not seed:
            return None
        seed = seed[0]
    return check_seed(seed)


def _reset_mask(options: Mapping[str, Any] | None, n: int) -> np.ndarray | None:
    if options is None:
        return None
    if not isinstance(options, Mapping) or set(options) - {"reset_mask"}:
        raise StateError(f"reset options {options!r} must be None or {{'reset_mask': bool array}}")
    mask = options.get("reset_mask")
    if mask is None:
        return None
    mask = np.asarray(mask)
    if mask.dtype != bool or mask.shape != (n,):
        raise StateError(f"options['reset_mask'] must be a bool array of shape ({n},)")
    return mask


class _Batch:
    """The autoreset bookkeeping shared by both envs."""

    def __init__(self, engine: VectorEngine, mode: AutoresetMode) -> None:
        self.engine = engine
        self.mode = mode
        self.pending = np.zeros(engine.n_games, bool)
        self.started = False

    def advance(self, joint: np.ndarray) -> tuple[Any, np.ndarray, np.ndarray, np.ndarray]:
        """Step every game; returns ``(result, terminated, truncated, restarted)``:
        ``restarted`` are the games reset before observing (their step is void in NEXT_STEP
        mode; in SAME_STEP mode the caller restarts the ended games itself)."""
        if not self.started:
            raise StateError("call reset() before step()")
        engine = self.engine
        result = engine.step(joint)
        if self.mode is AutoresetMode.NEXT_STEP:
            restarted = self.pending
            terminated, truncated = engine.terminated(), engine.truncated()
            if restarted.any():
                engine.reset(restarted)
                result.sparse[restarted] = 0
                result.shaped[restarted] = 0
                result.event_counts[restarted] = 0
                terminated &= ~restarted
                truncated &= ~restarted
            self.pending = terminated | truncated
            return result, terminated, truncated, restarted
        return result, engine.terminated(), engine.truncated(), np.zeros(engine.n_games, bool)


def _infos(sparse: np.ndarray, shaped: np.ndarray, counts: np.ndarray,
           every: np.ndarray) -> dict[str, np.ndarray]:
    """One agent's vector infos; ``every``: the all-true mask of its keys."""
    return {
        "sparse_reward": sparse, "_sparse_reward": every,
        "shaped_reward": shaped, "_shaped_reward": every,
        "event_counts": counts, "_event_counts": every,
    }


def _subset_infos(infos: dict[str, np.ndarray], mask: np.ndarray) -> dict[str, np.ndarray]:
    return {k: (mask.copy() if k.startswith("_") else v.copy()) for k, v in infos.items()}


def _final_obs(obs: np.ndarray, done: np.ndarray) -> np.ndarray:
    out = np.empty(obs.shape[0], object)
    for g in np.flatnonzero(done).tolist():
        out[g] = obs[g].copy()
    return out


class OvercookedPOVectorEnv(VectorEnv):
    """``num_envs`` games of one kitchen for one learner each (a Gymnasium 1.x ``VectorEnv``).

    Description:
        The game of ``gym.make("OvercookedPO-v0")`` on the batched engine
        (:class:`~overcooked_po.vector.VectorEngine`): the learner plays ``learner_seat`` in
        every game, a batch partner plays the other seats.

    Observation:
        ``(num_envs, channels, height, width)`` float32: each game's grid observation of the
        learner through ``view``, equal to the scalar env's; with ``obs_type="features"``
        ``(num_envs, 96)`` float32 for two players, Overcooked-AI's feature vectors
        (:mod:`overcooked_po.envs.features`), equal to the scalar env's.

    Actions:
        ``MultiDiscrete([6] * num_envs)``: 0 N, 1 S, 2 E, 3 W, 4 STAY, 5 INTERACT.

    Rewards:
        The team's sparse reward of the tick per game; ``infos`` have the learner's
        ``sparse_reward`` / ``shaped_reward`` and ``partner_action``.

    Termination:
        Per game: terminated when no soup can be delivered any more, truncated at the horizon
        (ticks); the game restarts by the autoreset mode (module docstring).

    Arguments:
        num_envs: number of games.
        layout, view, partner_view, horizon, line_of_sight: as ``OvercookedPO-v0``.
        observation: the observation model of every seat (docs/rules.md#observation-models):
            ``"paper"`` (default), ``"strict"`` (the partner and what it holds are zero outside the
            learner's view),
            parts or a ``visibility.ObservationModel``.
        partner: ``"random"`` (default), ``"stay"``, ``"batched-greedy"`` (a greedy cook for
            all games at once), a batch partner (:mod:`overcooked_po.vector.partners`), or a
            policy name or class (``"greedy"``, ``"astar"``: one policy per game, asked in a
            Python loop).
        learner_seat: the learner's agent index.
        autoreset_mode: ``"next_step"`` (default) or ``"same_step"``.
        partner_kwargs: keyword arguments for a partner given by name or class.
        obs_type: ``"grid"`` (default) or ``"features"`` (the learner's; partners that
            observe get grids).
        backend: the engine's code, ``"auto"`` (default), ``"numba"`` or ``"numpy"``
            (:class:`~overcooked_po.vector.VectorEngine`); the same games either way.
    """

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}

    def __init__(
        self,
        num_envs: int,
        layout: str | os.PathLike | Layout = "RSMM3",
        view: ViewLike = USER_VIEW,
        partner: Any = "random",
        learner_seat: int = 0,
        partner_view: ViewLike = USER_VIEW,
        horizon: int | None = None,
        line_of_sight: bool = False,
        autoreset_mode: Any = "next_step",
        partner_kwargs: Mapping[str, Any] | None = None,
        observation: ObservationLike = "paper",
        obs_type: str = "grid",
        backend: str = "auto",
    ) -> None:
        n = _num_envs(num_envs)
        mode = _mode(autoreset_mode)
        engine = VectorEngine(layout, n, horizon, observation=observation, backend=backend)
        p = engine.n_players
        if p < 2:
            raise LayoutError(
                f"layout {engine.layout.name!r} has 1 player; the single-agent env needs a seat "
                "for a partner (use OvercookedPOVectorParallelEnv)"
            )
        if isinstance(learner_seat, bool) or not isinstance(learner_seat, (int, np.integer)) or (
            not 0 <= learner_seat < p
        ):
            raise OvercookedPOError(f"learner_seat {learner_seat!r} is invalid; valid: 0..{p - 1}")
        seat = int(learner_seat)
        views = {f"agent_{i}": partner_view for i in range(p)}
        views[f"agent_{seat}"] = view
        engine.set_views(views)
        if line_of_sight:
            engine.set_views(_with_los(engine.views))
        self.engine = engine
        self.seat = seat
        self.partner_seats = [i for i in range(p) if i != seat]
        self.partners: list[BatchPartner] = [
            make_partner(partner, **dict(partner_kwargs or {})) for _ in self.partner_seats
        ]
        self.num_envs = n
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.obs_type = _obs_type(obs_type, engine)
        self.single_observation_space = _space(self.obs_type, engine)
        self.single_action_space = gymnasium.spaces.Discrete(N_ACTIONS)
        self.observation_space = batch_space(self.single_observation_space, n)
        self.action_space = batch_space(self.single_action_space, n)
        self._batch = _Batch(engine, mode)

    @property
    def layout(self) -> Layout:
        """The kitchen of every game."""
        return self.engine.layout

    def reset(
        self, *, seed: int | list[int] | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Restart every game (``options={"reset_mask": bool array}``: only those). ``seed``
        (a whole number, or a list whose first entry is used) seeds the partners."""
        seed = _first_seed(seed)
        mask = _reset_mask(options, self.num_envs)
        if seed is not None:
            self._np_random, self._np_random_seed = gymnasium.utils.seeding.np_random(seed)
        rng = self.np_random
        engine = self.engine
        if mask is None or not self._batch.started:
            engine.reset()
            for partner in self.partners:
                partner.reset(int(rng.integers(_SEED_BOUND)), self.num_envs)
            self._batch.pending[:] = False
        else:
            engine.reset(mask)
            for partner in self.partners:
                partner.reset_games(np.flatnonzero(mask))
            self._batch.pending[mask] = False
        self._batch.started = True
        return self._observe(), {}

    def _partner_actions(self) -> np.ndarray:
        engine = self.engine
        joint = np.empty((self.num_envs, engine.n_players), np.int64)
        for seat, partner in zip(self.partner_seats, self.partners, strict=True):
            obs = engine.observe(seat) if partner.observes else None
            a = np.asarray(partner.act_batch(obs, engine, seat))
            if a.shape != (self.num_envs,) or a.dtype.kind not in "iu" or (
                ((a < 0) | (a >= N_ACTIONS)).any()
            ):
                raise ActionError(
                    f"partner of agent_{seat} returned {a!r}; expected {self.num_envs} actions "
                    "0..5"
                )
            joint[:, seat] = a
        return joint

    def step(
        self, actions: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """One tick of every game with the learner's ``actions`` (one index 0..5 per game)."""
        if not self._batch.started:
            raise StateError("call reset() before step()")
        a = np.asarray(actions)
        if a.shape != (self.num_envs,) or a.dtype.kind not in "iu" or (
            ((a < 0) | (a >= N_ACTIONS)).any()
        ):
            raise ActionError(
                f"actions must be {self.num_envs} integers 0..5 (0 N, 1 S, 2 E, 3 W, 4 STAY, "
                f"5 INTERACT) for agent_{self.seat}, got {a!r}"
            )
        joint = self._partner_actions()
        joint[:, self.seat] = a
        engine = self.engine
        result, terminated, truncated, restarted = self._batch.advance(joint)
        if restarted.any():
            for partner in self.partners:
                partner.reset_games(np.flatnonzero(restarted))
        s = self.seat
        rewards = result.sparse.sum(1)
        infos = _infos(result.sparse[:, s], result.shaped[:, s], result.event_counts,
                       np.ones(self.num_envs, bool))
        partner_action = joint[:, self.partner_seats[0]] if len(self.partners) == 1 else (
            joint[:, self.partner_seats]
        )
        infos["partner_action"], infos["_partner_action"] = partner_action, infos["_sparse_reward"]
        obs = self._observe()
        if self._batch.mode is AutoresetMode.SAME_STEP:
            done = terminated | truncated
            if done.any():
                idx = np.flatnonzero(done)
                infos["final_obs"], infos["_final_obs"] = _final_obs(obs, done), done
                infos["final_info"], infos["_final_info"] = _subset_infos(infos, done), done
                engine.reset(idx)
                for partner in self.partners:
                    partner.reset_games(idx)
                obs[idx] = self._observe(idx)
        return obs, rewards, terminated, truncated, infos

    def action_masks(self) -> np.ndarray:
        """Bool ``(num_envs, 6)``: the learner's legal actions in each game
        (:mod:`overcooked_po.vector.masks`), as sb3-contrib's ``MaskablePPO`` reads them."""
        return legal_actions(self.engine, self.seat)

    def _observe(self, games: np.ndarray | None = None) -> np.ndarray:
        """The learner's observations in ``games`` (None: all)."""
        if self.obs_type == "features":
            return featurize_batch(self.engine, self.seat, games)
        return self.engine.observe(self.seat, games)

    def __repr__(self) -> str:
        return (
            f"OvercookedPOVectorEnv({self.layout.name!r}, num_envs={self.num_envs}, "
            f"seat={self.seat}, views=[{', '.join(map(str, self.engine.views))}])"
        )


def _obs_type(obs_type: Any, engine: VectorEngine) -> str:
    """``obs_type`` checked: ``"grid"`` or ``"features"`` (under a model that shows every agent
    and held item)."""
    if obs_type not in ("grid", "features"):
        raise ObservationError(f"unknown obs_type {obs_type!r}"
                               f"{suggest(obs_type, ('grid', 'features'))}; valid: grid, features")
    model = engine.observation
    if obs_type == "features" and (model.hides_agents or model.hides_held):
        raise ObservationError(
            "obs_type='features' needs a model that shows every agent and held item "
            f"(agents=always, held=always), got observation={str(model)!r}"
        )
    return obs_type


def _space(obs_type: str, engine: VectorEngine) -> gymnasium.spaces.Box:
    """One game's observation space."""
    if obs_type == "features":
        return feature_space(engine.layout)
    return GridEncoder(engine.layout, engine.horizon).observation_space()


def _with_los(views: list[View]) -> dict[str, View]:
    """The views with line of sight switched on, keyed by agent."""
    return {f"agent_{i}": View(v.kind, v.radius, True) for i, v in enumerate(views)}


class OvercookedPOVectorParallelEnv:
    """``num_envs`` games where every agent learns (self-play): dicts keyed by agent of arrays
    over the games, like a PettingZoo ``ParallelEnv`` batched.

    ``reset(seed)`` -> ``(observations, infos)``; ``step(actions)`` with ``actions[agent]`` one
    index 0..5 per game -> ``(observations, rewards, terminations, truncations, infos)``;
    ``observations[agent]`` is float32 ``(num_envs, channels, height, width)`` (each game's
    ``parallel_env`` observation), ``rewards[agent]`` the team's sparse reward per game,
    ``infos[agent]`` that agent's small vector infos (module docstring). Autoreset as the
    module docstring says; agents never leave ``agents``.

    Arguments: ``num_envs``, ``layout``, ``views`` (as ``parallel_env``), ``horizon``,
    ``line_of_sight``, ``autoreset_mode``, ``observation``, ``obs_type``, ``backend`` (as
    :class:`OvercookedPOVectorEnv`; features are ``(num_envs, 96)`` for two players).
    """

    metadata = {"name": "overcooked_po_vector_v0", "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int,
        layout: str | os.PathLike | Layout = "RSMM3",
        views: Mapping[str, ViewLike] | ViewLike | None = None,
        horizon: int | None = None,
        line_of_sight: bool = False,
        autoreset_mode: Any = "next_step",
        observation: ObservationLike = "paper",
        obs_type: str = "grid",
        backend: str = "auto",
    ) -> None:
        n = _num_envs(num_envs)
        mode = _mode(autoreset_mode)
        engine = VectorEngine(layout, n, horizon, views, observation, backend)
        if line_of_sight:
            engine.set_views(_with_los(engine.views))
        self.engine = engine
        self.num_envs = n
        self.metadata = {**type(self).metadata, "autoreset_mode": mode}
        self.possible_agents = [f"agent_{i}" for i in range(engine.n_players)]
        self.agents = list(self.possible_agents)
        self.obs_type = _obs_type(obs_type, engine)
        space = _space(self.obs_type, engine)
        self.observation_spaces = dict.fromkeys(self.possible_agents, space)
        action = gymnasium.spaces.Discrete(N_ACTIONS)
        self.action_spaces = dict.fromkeys(self.possible_agents, action)
        self._batch = _Batch(engine, mode)

    def observation_space(self, agent: str) -> gymnasium.spaces.Space:
        """One game's observation space of ``agent``."""
        return self.observation_spaces[self._agent(agent)]

    def action_space(self, agent: str) -> gymnasium.spaces.Space:
        """``Discrete(6)``: one game's action space of ``agent``."""
        return self.action_spaces[self._agent(agent)]

    def _agent(self, agent: str) -> str:
        if agent not in self.observation_spaces:
            raise ActionError(f"unknown agent {agent!r}{suggest(agent, self.possible_agents)}; "
                              f"agents: {self.possible_agents}")
        return agent

    def action_masks(self) -> dict[str, np.ndarray]:
        """Each agent's legal actions: bool ``(num_envs, 6)`` per agent
        (:mod:`overcooked_po.vector.masks`)."""
        return {a: legal_actions(self.engine, i) for i, a in enumerate(self.possible_agents)}

    def _observe(self, games: np.ndarray | None = None) -> dict[str, np.ndarray]:
        engine = self.engine
        if self.obs_type == "features":
            return {a: featurize_batch(engine, i, games)
                    for i, a in enumerate(self.possible_agents)}
        block = engine.observe_all(games)
        return {a: block[i] for i, a in enumerate(self.possible_agents)}

    def reset(
        self, seed: int | None = None, options: Mapping[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, dict]]:
        """Restart every game (``options={"reset_mask": bool array}``: only those); the game
        draws no random numbers, ``seed`` is checked and ignored."""
        _first_seed(seed)
        mask = _reset_mask(options, self.num_envs)
        self.engine.reset(mask)
        self._batch.pending[slice(None) if mask is None else mask] = False
        self._batch.started = True
        return self._observe(), {a: {} for a in self.possible_agents}

    def step(self, actions: Mapping[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        """One tick of every game; ``actions[agent]``: one index 0..5 per game."""
        if not self._batch.started:
            raise StateError("call reset() before step()")
        if not isinstance(actions, Mapping) or set(actions) != set(self.possible_agents):
            raise ActionError(
                f"actions must be a dict with one array of {self.num_envs} actions for each of "
                f"{self.possible_agents}"
            )
        engine = self.engine
        joint = np.empty((self.num_envs, engine.n_players), np.int64)
        for i, agent in enumerate(self.possible_agents):
            a = np.asarray(actions[agent])
            if a.shape != (self.num_envs,) or a.dtype.kind not in "iu":
                raise ActionError(
                    f"actions[{agent!r}] must be {self.num_envs} integers 0..5, got {a!r}"
                )
            joint[:, i] = a
        try:  # the engine checks the values (and changes nothing when one is out of range)
            result, terminated, truncated, _ = self._batch.advance(joint)
        except ActionError:
            agent = self.possible_agents[int(np.flatnonzero(
                ((joint < 0) | (joint >= N_ACTIONS)).any(0))[0])]
            raise ActionError(f"actions[{agent!r}] must be {self.num_envs} integers 0..5, got "
                              f"{np.asarray(actions[agent])!r}") from None
        team = result.sparse.sum(1)
        agents = self.possible_agents
        every = np.ones(self.num_envs, bool)
        infos = {a: _infos(result.sparse[:, i], result.shaped[:, i], result.event_counts, every)
                 for i, a in enumerate(agents)}
        obs = self._observe()
        if self._batch.mode is AutoresetMode.SAME_STEP:
            done = terminated | truncated
            if done.any():
                idx = np.flatnonzero(done)
                for a in agents:
                    info = infos[a]
                    info["final_obs"], info["_final_obs"] = _final_obs(obs[a], done), done
                    info["final_info"], info["_final_info"] = _subset_infos(info, done), done
                engine.reset(idx)
                fresh = self._observe(idx)
                for a in agents:
                    obs[a][idx] = fresh[a]
        return (
            obs,
            {a: team.copy() for a in agents},
            {a: terminated.copy() for a in agents},
            {a: truncated.copy() for a in agents},
            infos,
        )

    def close(self) -> None:
        """Nothing to release."""

    def __repr__(self) -> str:
        return (
            f"OvercookedPOVectorParallelEnv({self.engine.layout.name!r}, "
            f"num_envs={self.num_envs}, views=[{', '.join(map(str, self.engine.views))}])"
        )
