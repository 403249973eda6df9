"""Populations of simulated participants, by name: ``NAME[:key=value,...]``.

Each population is a generating process for :class:`agents.human.SimulatedHuman` participants
(all play on their own belief and share the answering rules of :mod:`agents.human`); they
differ in where the belief comes from and how it fails, so that a belief model is not scored
on the assumptions of one simulator only.

``lp-noisy`` (:class:`agents.human.HumanPopulation`)
    The package's improved-LP tracker fed a degraded view: detection falls with distance,
    ``p = 1 / (1 + (r / d50) ** 3)`` per tick, an attention spotlight of ``attention_radius``
    cells with a full look every ``attend_every`` ticks; answers gated by a power-law memory,
    ACT-R's base-level activation ``A = ln(sum_j t_j ** -d)`` over one trace per second of
    looking, recalled with ``P = 1 / (1 + exp((tau - A) / s))``. Medians ``d = 0.5``,
    ``tau = 1.0``, ``s = 0.4``; medians and spread calibrated so that scores against the truth
    spread like the paper's (``docs/human_calibration.md``). Its belief *is* an LP tracker's
    (with noise), so the ``lp`` models are favoured by construction.
``actr-store``
    No tracker of this package: a store of sightings (:class:`agents.sightings.SightingStore`:
    per counter and pot the content last seen and when, no inference rule, so it never
    deduces a change it did not see), the same perception and attention, and ACT-R's
    base-level memory with literature values: decay ``d = 0.5`` (ACT-R's default, Anderson &
    Lebiere 1998, *The Atomic Components of Thought*; the ``:bll`` default), retrieval
    threshold ``tau = -0.704`` and activation noise ``s = 0.255`` (fitted to vocabulary
    learning by Pavlik & Anderson 2005, "Practice and forgetting effects on vocabulary
    memory", *Cognitive Science* 29, 559-586, doi:10.1207/s15516709cog0000_14; a different
    task, used here as typical values). Their model times traces in seconds, as this one does,
    but lets each trace's decay grow with the activation at its presentation,
    ``d_i = c exp(m_{i-1}) + a`` with ``c = 0.217`` and ``a = 0.177``; here ``d`` is fixed at
    ACT-R's default, so only ``tau`` and ``s`` are theirs.
``interference``
    Perfect perception and attention (every object in its view is seen every tick), a store of
    sightings with no inference, and forgetting by interference instead of time: a fact about
    a cell is recalled with probability ``exp(-n / lambda)`` after ``n`` new facts (changed
    contents) taken in elsewhere since the cell was last looked at, refreshed by every look.
    Interference rather than decay follows Waugh & Norman (1965, *Psychological Review* 72,
    89-104), whose probe-digit recall fell with the number of intervening items, to near
    floor after about a dozen; ``lambda = 4`` (recall 0.37 after 4 new facts, 0.05 after 12)
    is set to match that fall, not fitted.

Shared by all three: a latent skill per participant, reaction delays and random actions,
"No idea" when unsure, neighbouring-option slips (at least ``MIN_P_WRONG``) and log-normal
response times (:class:`agents.human.HumanPopulation`). Keys: the population's fields other
than ``seed`` and ``view`` (``astar_share``, ``skill_weight``, ``spread``), e.g.
``--population actr-store:spread=0.5``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import Any

from overcooked_po.core.errors import OvercookedPOError

from .human import HumanPopulation


@dataclass(frozen=True)
class ActrStorePopulation(HumanPopulation):
    """Sightings without inference, ACT-R base-level memory at literature values (see the
    module docstring)."""

    name = "actr-store"
    summary = ("a store of sightings without inference, ACT-R base-level memory "
               "(d = 0.5, tau = -0.704, s = 0.255; Anderson & Lebiere 1998, Pavlik & Anderson "
               "2005); not calibrated to the paper")

    def _mind(self, shift: Any) -> dict[str, Any]:
        return {
            "mind": "store",
            "memory_decay": round(min(1.0, max(0.05, 0.5 * math.exp(shift(0.2)))), 3),
            "retrieval_threshold": round(-0.704 + shift(0.3), 3),
            "retrieval_noise": 0.255,
        }


@dataclass(frozen=True)
class InterferencePopulation(HumanPopulation):
    """Perfect perception, sightings without inference, forgetting by interference (see the
    module docstring)."""

    name = "interference"
    summary = ("perfect perception, a store of sightings without inference, forgetting by "
               "interference (recall exp(-n / 4) after n new facts; after Waugh & Norman "
               "1965); not calibrated to the paper")

    def _mind(self, shift: Any) -> dict[str, Any]:
        return {
            "mind": "store",
            "forgetting": "interference",
            "detect_d50": math.inf,
            "attention_radius": math.inf,
            "attend_every": 1,
            "interference_scale": round(min(1000.0, 4.0 * math.exp(-shift(0.3))), 3),
        }


#: The populations by name.
POPULATIONS: dict[str, type[HumanPopulation]] = {
    cls.name: cls for cls in (HumanPopulation, ActrStorePopulation, InterferencePopulation)
}
#: The population a study is simulated with unless told otherwise.
DEFAULT_POPULATION = "lp-noisy"


def population_keys(name: str) -> tuple[str, ...]:
    """The keys ``NAME:key=value`` accepts for population ``name``."""
    return tuple(f.name for f in fields(POPULATIONS[name]) if f.name not in ("seed", "view"))


def _value(text: str) -> Any:
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return text


def make_population(spec: str | HumanPopulation, seed: int | None = None,
                    view: str = "D4") -> HumanPopulation:
    """A population from ``NAME[:key=value,...]`` (or a population object, returned as is),
    with ``seed`` and the participants' ``view``. An unknown name or key raises
    OvercookedPOError listing the valid ones; a bad value names the key and its range."""
    if isinstance(spec, HumanPopulation):
        return spec
    if not isinstance(spec, str):
        raise OvercookedPOError(f"population={spec!r} is invalid: expected a name such as "
                                f"{DEFAULT_POPULATION!r} (valid: {', '.join(POPULATIONS)})")
    name, _, rest = spec.strip().partition(":")
    cls = POPULATIONS.get(name)
    if cls is None:
        raise OvercookedPOError(f"unknown population {name!r}; valid populations: "
                                f"{', '.join(POPULATIONS)}")
    valid = population_keys(name)
    kwargs: dict[str, Any] = {}
    for item in filter(None, (p.strip() for p in rest.split(","))):
        key, eq, value = item.partition("=")
        key = key.strip()
        if not eq or key not in valid:
            raise OvercookedPOError(
                f"population {name!r}: {item!r} is not key=value with a valid key; valid "
                f"keys: {', '.join(valid)}")
        if key in kwargs:
            raise OvercookedPOError(f"population {name!r}: key {key!r} given twice")
        kwargs[key] = _value(value.strip())
    return cls(seed=seed, view=view, **kwargs)


def population_spec(population: HumanPopulation) -> str:
    """The ``NAME[:key=value,...]`` of a population (keys that differ from the defaults)."""
    cls = type(population)
    default = cls()
    parts = [f"{k}={getattr(population, k)}" for k in population_keys(population.name)
             if getattr(population, k) != getattr(default, k)]
    return population.name + (":" + ",".join(parts) if parts else "")
