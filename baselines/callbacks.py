"""Training callbacks: reward-shaping annealing, stopping at a step count, a tqdm progress bar."""

from __future__ import annotations

from typing import Any

from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecEnv

from overcooked_po.core.errors import OvercookedPOError


def shaping_factor(steps: int, horizon: int) -> float:
    """The shaped-reward weight after ``steps`` env steps: 1 at 0, falling linearly to 0 at
    ``horizon`` steps and staying there (Overcooked-AI's PPO schedule)."""
    return max(0.0, 1.0 - steps / horizon)


def set_shaping_factor(venv: Any, factor: float) -> None:
    """Set the shaped-reward weight in every env of an SB3 VecEnv of ``ShapedReward`` envs, or
    of SuperSuit's in-process vector env (``concat_vec_envs_v1(..., num_cpus=0)``) of
    ``ShapedParallelReward`` envs."""
    inner = venv
    while True:
        if hasattr(inner, "vec_envs"):
            for markov in inner.vec_envs:
                markov.par_env.set_shaping_factor(factor)
            return
        if not hasattr(inner, "venv"):
            break
        inner = inner.venv
    if not isinstance(inner, VecEnv):
        raise OvercookedPOError(
            f"cannot set the shaping factor inside {inner!r}: use an SB3 VecEnv or SuperSuit's "
            "in-process vector env (num_cpus=0)"
        )
    inner.env_method("set_shaping_factor", factor)


class AnnealShaping(BaseCallback):
    """Before every rollout, set the shaped-reward weight to
    :func:`shaping_factor` of the steps done so far; logs it as ``train/shaping_factor``."""

    def __init__(self, horizon: int, verbose: int = 0) -> None:
        super().__init__(verbose)
        self.horizon = horizon
        self.factor = 1.0

    def _on_rollout_start(self) -> None:
        self.factor = shaping_factor(self.num_timesteps, self.horizon)
        set_shaping_factor(self.training_env, self.factor)
        self.logger.record("train/shaping_factor", self.factor)

    def _on_step(self) -> bool:
        return True


class StopAtSteps(BaseCallback):
    """Ends training once ``total`` env steps are done (the first vector step that reaches it),
    also in the middle of a rollout: SB3 updates the policy on whole rollouts only, so the
    steps of an unfinished last rollout are played but not learned from."""

    def __init__(self, total: int) -> None:
        super().__init__()
        self.total = total

    def _on_step(self) -> bool:
        last_of_rollout = self.locals["n_steps"] + 1 >= self.locals["n_rollout_steps"]
        return self.num_timesteps < self.total or last_of_rollout


class TqdmProgress(BaseCallback):
    """A tqdm progress bar over env steps (for when SB3's own bar, which needs rich, is not
    available)."""

    def __init__(self, total: int) -> None:
        super().__init__()
        self.total = total
        self.bar: Any = None

    def _on_training_start(self) -> None:
        from tqdm.auto import tqdm

        self.bar = tqdm(total=self.total, initial=self.num_timesteps, unit="step",
                        dynamic_ncols=True)

    def _on_step(self) -> bool:
        self.bar.update(self.num_timesteps - self.bar.n)
        return True

    def _on_training_end(self) -> None:
        self.bar.close()
