"""``bc-human``: a behaviour-cloned partner from Overcooked-AI's 2019 human-human games.

One small MLP per classic kitchen (``baselines.bc`` trains them), as in Overcooked-AI: its
input is the Overcooked-AI feature vector of the acting player (``overcooked_po.envs.features``,
96 numbers for two players), its output a distribution over the six actions, from which the
policy samples (``deterministic=True``: the most probable action). Under a limited view the
vector is that of the world as the player sees it: loose objects outside its visible cells
(and soups in pots outside them, unless the observation model shows pots always) are left
out, as ``obs_type="features"`` does; the other player is seen as the observation model says
is always the case for the features (the ``paper`` model). The nets were trained on full-view
vectors and on view-masked copies of them (see the checkpoint's ``meta``), so they play under
``D4`` or ``V3`` too.

Checkpoints are plain ``.npz`` arrays (``W0, b0, W1, b1, W2, b2`` and a JSON ``meta``), read
with ``overcooked_po.files.load_npz``: no pickles (nothing in them can run code), the declared
sizes checked before anything is inflated, every weight finite and every meta field of its
type (:data:`META_FIELDS`); playing needs numpy only (training needs torch).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from functools import lru_cache
from importlib.resources import files
from pathlib import Path
from typing import Any

import numpy as np

from overcooked_po.core.errors import CheckpointError, ObservationError, RegistryError
from overcooked_po.core.layout import Layout, show
from overcooked_po.core.rules import N_ACTIONS
from overcooked_po.core.state import GameState
from overcooked_po.envs.features import feature_size, featurize_all

#: Where the shipped checkpoints are: ``bc_human_<kitchen>.npz``.
CHECKPOINT_DIR = Path(str(files("overcooked_po").joinpath("data", "checkpoints")))
#: The held-out human proxies: the same nets trained on the other half of the human games
#: (Overcooked-AI's test trials, which the ``bc-human`` nets never saw), for evaluation.
HELD_OUT_DIR = CHECKPOINT_DIR / "held_out"
PREFIX = "bc_human_"
_SEED_BOUND = 2**63
_ARRAYS = ("W0", "b0", "W1", "b1", "W2", "b2")
#: Feature rows per matrix product in :meth:`BCNet.logits`.
BLOCK = 32


def kitchens() -> list[str]:
    """The kitchens with a shipped ``bc-human`` checkpoint."""
    return sorted(p.name[len(PREFIX):-4] for p in CHECKPOINT_DIR.glob(f"{PREFIX}*.npz"))


def checkpoint_path(layout: str | Layout, held_out: bool = False) -> Path:
    """The shipped checkpoint of a kitchen (a name or a Layout; ``held_out``: its held-out
    human proxy, :data:`HELD_OUT_DIR`); RegistryError listing the kitchens with one
    otherwise."""
    name = layout.name if isinstance(layout, Layout) else layout
    if not isinstance(name, str):
        raise RegistryError(f"bc-human: layout {show(layout)} is not a kitchen name or Layout")
    path = (HELD_OUT_DIR if held_out else CHECKPOINT_DIR) / f"{PREFIX}{name}.npz"
    if not path.is_file():
        raise RegistryError(f"bc-human has no checkpoint for kitchen {name!r}; kitchens with "
                            f"one: {', '.join(kitchens())}")
    return path


#: The cooking rules a checkpoint's ``meta["dynamics"]`` names, by their first word: ``old``
#: (Overcooked-AI's 2019 rule, under which the human games were played: cooking starts by itself
#: at 3 ingredients, ``Layout.auto_cook``) or ``new`` (cooking starts on INTERACT).
DYNAMICS = {"old": True, "new": False}


def _rules(auto_cook: bool) -> str:
    return ("the 2019 rules (old dynamics: cooking starts by itself at 3 ingredients)" if auto_cook
            else "the current rules (cooking starts on INTERACT)")


class BCNet:
    """The MLP of a checkpoint: ``probs(x)`` for float feature rows ``(n, features)``.

    ``auto_cook``: the cooking rule of the games it was trained on (from ``meta["dynamics"]``;
    checkpoints without it are taken as trained on the 2019 rules).
    """

    def __init__(self, arrays: Mapping[str, np.ndarray], meta: Mapping[str, Any]) -> None:
        self.weights = [(np.asarray(arrays[f"W{i}"], np.float64),
                         np.asarray(arrays[f"b{i}"], np.float64)) for i in range(3)]
        self.meta = dict(meta)
        self.kitchen: str = self.meta.get("kitchen", "")
        self.n_features = self.weights[0][0].shape[0]
        word = str(self.meta.get("dynamics", "old")).split(" ", 1)[0].lower()
        if word not in DYNAMICS:
            raise CheckpointError(
                f"bc-human checkpoint of {self.kitchen!r}: dynamics {self.meta['dynamics']!r} "
                f"is unknown; it must start with one of {sorted(DYNAMICS)}")
        self.auto_cook: bool = DYNAMICS[word]

    def check_layout(self, layout: Layout) -> None:
        """Raise ``ObservationError`` naming the mismatch when ``layout`` is not the kitchen or
        the cooking rules this net was trained on."""
        if layout.name != self.kitchen or feature_size(layout) != self.n_features:
            raise ObservationError(f"bc-human was trained on {self.kitchen!r}, not on "
                                   f"{layout.name!r}; make one with layout={layout.name!r}")
        if bool(layout.auto_cook) != self.auto_cook:
            hint = (" (overcooked_po.compat.overcooked_ai.load_layout(name, old_dynamics=True)"
                    " gives the kitchen under them)" if self.auto_cook else "")
            raise ObservationError(
                f"bc-human of {self.kitchen!r} was trained on {_rules(self.auto_cook)}, but "
                f"kitchen {layout.name!r} plays by {_rules(bool(layout.auto_cook))}; play it "
                f"on a kitchen with the rules it learned{hint}")

    def logits(self, x: np.ndarray) -> np.ndarray:
        """Action logits ``(n, 6)`` (float64) of feature rows ``x`` ``(n, features)``, in
        blocks of :data:`BLOCK` rows (products that small stay on one BLAS thread; larger ones
        start threads that cost far more than they save on a net this small)."""
        x = np.asarray(x, np.float64)
        out = np.empty((len(x), self.weights[-1][1].shape[0]))
        for start in range(0, len(x), BLOCK):
            h = x[start:start + BLOCK]
            for k, (w, b) in enumerate(self.weights):
                h = h @ w + b
                if k < 2:
                    np.maximum(h, 0.0, out=h)
            out[start:start + BLOCK] = h
        return out

    def probs(self, x: np.ndarray) -> np.ndarray:
        """Action probabilities ``(n, 6)``, rows summing to 1."""
        z = self.logits(x)
        z -= z.max(axis=1, keepdims=True)
        np.exp(z, out=z)
        z /= z.sum(axis=1, keepdims=True)
        return z


def load_net(path: str | os.PathLike) -> BCNet:
    """Read a ``bc-human`` checkpoint safely (``allow_pickle=False``); CheckpointError naming
    the file for anything that is not one."""
    return _load_net(str(Path(path).resolve()))


#: The largest checkpoint file read, and the most its arrays may inflate to, in bytes.
MAX_CHECKPOINT_BYTES = 64 << 20
#: The meta fields a checkpoint must have, and their types (others are kept unchecked).
META_FIELDS: dict[str, type | tuple[type, ...]] = {"kitchen": str, "hidden": list,
                                                   "views": list}


@lru_cache(maxsize=16)
def _load_net(where: str) -> BCNet:
    from overcooked_po.files import ReadError, load_npz, parse_json

    try:
        arrays = load_npz(where, "bc-human checkpoint", max_bytes=MAX_CHECKPOINT_BYTES,
                          max_array_bytes=MAX_CHECKPOINT_BYTES)
    except ReadError as e:
        raise CheckpointError(str(e)) from None
    missing = [k for k in (*_ARRAYS, "meta") if k not in arrays]
    if missing:
        raise CheckpointError(f"bc-human checkpoint {where!r} lacks {missing}; it needs "
                              f"{[*_ARRAYS, 'meta']}")
    if arrays["meta"].dtype.kind != "U" or arrays["meta"].shape != ():
        raise CheckpointError(f"bc-human checkpoint {where!r}: meta is a {arrays['meta'].dtype} "
                              f"array of shape {arrays['meta'].shape}, not one JSON text")
    try:
        meta = parse_json(str(arrays["meta"]), f"bc-human checkpoint {where!r}: meta")
    except ReadError as e:
        raise CheckpointError(str(e)) from None
    if not isinstance(meta, dict):
        raise CheckpointError(f"bc-human checkpoint {where!r}: meta is {show(meta)}, not a "
                              "JSON object")
    for name, kind in META_FIELDS.items():
        if not isinstance(meta.get(name), kind):
            raise CheckpointError(
                f"bc-human checkpoint {where!r}: meta field {name!r} is "
                f"{show(meta.get(name))}, not a {getattr(kind, '__name__', kind)}")
    if not meta["kitchen"]:
        raise CheckpointError(f"bc-human checkpoint {where!r}: meta field 'kitchen' is empty")
    for k in _ARRAYS:
        a = arrays[k]
        if a.dtype.kind != "f":
            raise CheckpointError(f"bc-human checkpoint {where!r}: weight {k!r} is {a.dtype}, "
                                  "not floating point")
        if not np.isfinite(a).all():
            bad = int((~np.isfinite(a)).sum())
            raise CheckpointError(f"bc-human checkpoint {where!r}: weight {k!r} holds {bad} "
                                  "non-finite values (NaN or infinity)")
    shapes = [arrays[k].shape for k in _ARRAYS]
    ok = (len(shapes[0]) == 2
          and shapes[1] == (shapes[0][1],) and shapes[2][0] == shapes[0][1]
          and shapes[3] == (shapes[2][1],) and shapes[4][0] == shapes[2][1]
          and shapes[5] == (N_ACTIONS,) and shapes[4] == (shapes[2][1], N_ACTIONS))
    if not ok:
        given = dict(zip(_ARRAYS, shapes, strict=True))
        raise CheckpointError(f"bc-human checkpoint {where!r}: arrays {given} are not a "
                              "finite 3-layer MLP with 6 outputs")
    return BCNet(arrays, meta)


def seen_features(layout: Layout, state: GameState, agent: int,
                  seen: np.ndarray | None = None) -> np.ndarray:
    """Agent ``agent``'s feature vector (float32) of ``state`` with only the loose objects on
    ``seen`` cells ((height, width) bool, indexed [y, x]; None: every cell)."""
    if seen is not None and not seen.all():
        objects = {pos: o for pos, o in state.objects.items() if seen[pos[1], pos[0]]}
        state = GameState._of(state.players, objects, state.timestep, state.next_id)
    return featurize_all(layout, state)[agent]


def _seen_cells(layout: Layout, info: Mapping[str, Any]) -> np.ndarray | None:
    """The cells whose loose objects the agent sees, from its info (None: all)."""
    symbolic = info.get("symbolic")
    mask = getattr(symbolic, "mask", None)
    if mask is None:
        return info.get("visible_mask")
    model = getattr(symbolic, "model", None)
    if model is not None and model.pots == "always":
        mask = mask | _pot_cells(layout)
    return mask


@lru_cache(maxsize=32)
def _pot_cells(layout: Layout) -> np.ndarray:
    cells = np.array([[c == "P" for c in row] for row in layout.terrain])
    cells.flags.writeable = False
    return cells


def _sample(p: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Inverse-CDF draws: per row of ``p`` the action whose cumulative band holds ``u``."""
    return np.minimum((np.cumsum(p, axis=1) < u[:, None]).sum(axis=1), N_ACTIONS - 1)


class BCPolicy:
    """The ``bc-human`` partner of one kitchen (``make_policy("bc-human", layout=...)``).

    ``layout``: a kitchen name or Layout with a shipped checkpoint, or give ``path`` to another
    checkpoint. ``act`` reads ``info["state"]``, ``info["layout"]`` (if given), its
    ``agent_index`` and what it sees (``info["symbolic"]`` or ``info["visible_mask"]``); one
    random draw per tick from its own generator.
    """

    def __init__(self, layout: str | Layout | None = None, path: str | os.PathLike | None = None,
                 deterministic: bool = False, seed: int | None = None) -> None:
        if path is None:
            if layout is None:
                raise RegistryError(f"bc-human needs layout=... (kitchens with a checkpoint: "
                                    f"{', '.join(kitchens())}) or path=...")
            path = checkpoint_path(layout)
        self.net = load_net(path)
        self.kitchen = self.net.kitchen
        self.deterministic = bool(deterministic)
        self.rng = np.random.default_rng(seed)

    def reset(self, seed: int | None = None) -> None:
        """Reseed (None keeps the current generator)."""
        if seed is not None:
            self.rng = np.random.default_rng(seed)

    def probs(self, info: Mapping[str, Any]) -> np.ndarray:
        """The action probabilities ``(6,)`` for this tick's info."""
        layout = info.get("layout")
        state = info.get("state")
        if not isinstance(state, GameState) or not isinstance(layout, Layout):
            raise ObservationError("bc-human needs info['state'] and info['layout'] (the scalar "
                                   "envs and vector partners give them)")
        self.net.check_layout(layout)
        x = seen_features(layout, state, int(info.get("agent_index", 0)),
                          _seen_cells(layout, info))
        return self.net.probs(x[None])[0]

    def act(self, observation: Any, info: Mapping[str, Any]) -> int:
        """A sampled action index 0..5 (or the most probable one when deterministic)."""
        p = self.probs(info)
        if self.deterministic:
            return int(np.argmax(p))
        return int(_sample(p[None], np.array([self.rng.random()]))[0])


class BCBatchPartner:
    """``bc-human`` as a batch partner of the vector envs (``partner="bc-human"``): the features
    of every game at once (``vector.features.featurize_batch``) through the kitchen's net.

    Seeded as ``PolicyPartner("bc-human")`` is (one generator per game, each drawn from
    ``seed``), so the two give the same actions game for game. Without ``layout`` or ``path``
    it plays the checkpoint of the engine's kitchen.
    """

    observes = False

    def __init__(self, seed: int | None = None, deterministic: bool = False,
                 path: str | os.PathLike | None = None, layout: str | Layout | None = None
                 ) -> None:
        self.deterministic = bool(deterministic)
        if path is None and layout is not None:
            path = checkpoint_path(layout)
        self.path = path
        self.rng = np.random.default_rng(seed)
        self.games: list[np.random.Generator] = []
        self._net: BCNet | None = None if path is None else load_net(path)

    def reset(self, seed: int | None, n_games: int) -> None:
        """One generator per game, each seeded from ``seed``."""
        self.rng = np.random.default_rng(seed)
        self.games = [np.random.default_rng(int(self.rng.integers(_SEED_BOUND)))
                      for _ in range(n_games)]

    def reset_games(self, games: np.ndarray) -> None:
        """Fresh generators for the restarted games."""
        for g in np.asarray(games).tolist():
            self.games[g] = np.random.default_rng(int(self.rng.integers(_SEED_BOUND)))

    def net(self, layout: Layout) -> BCNet:
        """The net of the engine's kitchen (loaded once)."""
        if self._net is None or (self.path is None and self._net.kitchen != layout.name):
            self._net = load_net(self.path if self.path is not None else checkpoint_path(layout))
        return self._net

    def act_batch(self, observations: np.ndarray | None, engine: Any, seat: int) -> np.ndarray:
        """One action per game for the agent in ``seat``."""
        from overcooked_po.vector.features import featurize_batch

        net = self.net(engine.layout)
        net.check_layout(engine.layout)
        p = net.probs(featurize_batch(engine, seat))
        if self.deterministic:
            return np.argmax(p, axis=1).astype(np.int64)
        if len(self.games) != len(p):
            self.reset(None, len(p))
        u = np.fromiter((g.random() for g in self.games), np.float64, len(p))
        return _sample(p, u).astype(np.int64)


__all__ = ["BCBatchPartner", "BCNet", "BCPolicy", "checkpoint_path", "kitchens", "load_net",
           "seen_features"]
