"""Regenerate ``docs/rl_baselines.md``: PPO baselines of the compiled trainer
(``baselines.jax_ppo``) on the classic kitchens (self-play and beside ``bc-human``), the cost
of partial observability on cramped_room, counter_circuit and RSMM3, and a cross-play matrix.

    python scripts/rl_baselines.py                    # the budget that fits 2 CPU cores
    python scripts/rl_baselines.py --full             # the full budget: 1e7 steps, 5 seeds
    python scripts/rl_baselines.py --steps 1e6 --seeds 0 1 2 --po-steps 5e5
    python scripts/rl_baselines.py --no-train         # the page from the results file alone

The page is written from its results file, ``docs/rl_baselines/results.json`` beside it
(``--out``'s name without ``.md``, with the figures): each run's settings, its training
summaries and what it was evaluated to, by run name. A run whose settings are in the file is
neither trained nor evaluated again; any other is trained under ``--runs`` (default
``runs/rl_baselines``; a run whose parameters are there already is reused), evaluated, and
recorded in the file at once, so an interrupted regeneration resumes run by run and the file is
never half written. A run the file records with other settings (another budget, say) stops the
script before it trains, naming the run and what changed, unless ``--replace`` (a trial with
other settings belongs in another ``--out``). ``--no-train`` trains nothing: runs neither in
the file nor under ``--runs`` are left out of the page. Both folders are locked while the
script runs: a second regeneration on either is refused, naming the first's PID, or with
``--wait-for-lock`` waits for it and then reuses its runs. Every return is the sparse team
return of a 400-tick episode (20 per soup), mean over ``--episodes`` games per seed, then mean
and 95% t-interval over seeds. The classic kitchens are played under Overcooked-AI's 2019 rules
(``old_dynamics=True``: cooking starts by itself at 3 ingredients), the rules of the published
results and of the human games ``bc-human`` learned from.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import platform
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from baselines import jax_ppo  # noqa: E402
from baselines.jax_ppo import Config  # noqa: E402
from overcooked_po.core.errors import OvercookedPOError  # noqa: E402
from overcooked_po.evaluation.output import lock_output, say_waiting  # noqa: E402
from overcooked_po.files import ReadError, read_json, write_figure, write_text  # noqa: E402
from overcooked_po.layouts import CLASSIC, load  # noqa: E402

PO_VIEWS = ("full", "D6", "D4", "V3")
PO_MODELS = ("paper", "strict")
PO_LAYOUT = "cramped_room"
#: Kitchens of further partial-observability tables, where a view hides more of the kitchen:
#: the budget each needs before its policies cook (env steps per seed), the seeds, the cells
#: (view, model, policy) trained there in the order they are trained, and why those cells.
PO_MORE = {"counter_circuit_o_1order": {
    "steps": 3_000_000, "seeds": (0, 1, 2, 3, 4),
    "cells": tuple((view, "strict", policy) for policy in ("ff", "ff-belief")
                   for view in ("full", "D6", "D4", "V3")) + (("V3", "strict", "gru"),),
    "why": "Here only the question the table asks most directly: what each smaller view "
           "under `strict` costs a feed-forward policy and what belief channels win back, "
           "with the belief channels under the full view as their control (there they carry "
           "nothing the observation does not show, so a gain there is not one of memory), "
           "five seeds each, and a GRU policy at V3 (memory it learns). The GRU at the other "
           "views and the `paper` model did not fit the cores' time at this kitchen's "
           "budget."},
    "RSMM3": {
    "steps": 3_000_000, "seeds": (0, 1, 2),
    "cells": tuple((view, "strict", policy) for policy in ("ff", "ff-belief", "gru")
                   for view in PO_VIEWS),
    "why": "RSMM3 is the first graded kitchen of the study, played under the study's rules "
           "(no dispensers: a fixed stock of onions, tomatoes and dishes on the counters; "
           "cooking starts by itself; 50-tick cooks; a soup is worth 1 point; 930-tick "
           "rounds). Here every view under `strict` (D4 is the participants' view, V3 the "
           "narrowest of the paper's robot views), feed-forward against GRU against belief "
           "channels, three seeds each. Both agents act every tick (self-play), not the "
           "study's robot that acts every fifth. The `paper` model and RSMM4-RSMM6 did not "
           "fit the cores' time."}}
POLICY_NAMES = {"ff": "feed-forward", "gru": "GRU", "ff-belief": "feed-forward + belief"}
#: The classic table's budget by default: env steps per seed and the seeds.
STEPS, SEEDS = 1_000_000, [0, 1, 2, 3, 4]
#: The partial-observability table's.
PO_STEPS, PO_SEEDS = 500_000, [0, 1, 2]
PARTNERS = ("batched-greedy", "random", "stay", "bc-human", "bc-proxy")
#: The study's graded kitchens.
STUDY = ("RSMM3", "RSMM4", "RSMM5", "RSMM6")
#: The partners the script builds itself: the held-out human proxy of a kitchen.
PROXY = "bc-proxy"
#: The version of the results file's layout (:func:`read_results`).
RESULTS_FORMAT = 1
#: What an evaluated run's entry holds (:func:`_evaluate_classic`).
EVALUATION = frozenset({"self_play", "cross_play", "bc_human", "bc_human_seat1", "proxy",
                        "proxy_seat1", "greedy", "matrix"})


def _ci(values: list[float]) -> tuple[float, float]:
    """Mean and half-width of the 95% t-interval (0 for one value)."""
    from scipy import stats

    a = np.asarray(values, np.float64)
    if a.size < 2:
        return float(a.mean()), 0.0
    return float(a.mean()), float(stats.t.ppf(0.975, a.size - 1) * stats.sem(a))


def _cell(values: list[float]) -> str:
    m, h = _ci(values)
    return f"{m:.1f} ± {h:.1f}" if len(values) > 1 else f"{m:.1f}"


def soup_value(layout: str) -> float:
    """The sparse return of one full soup of onions on ``layout``."""
    kitchen = load(layout)
    return kitchen.recipe_value(("onion",) * kitchen.max_ingredients)


def stock_soups(layout: str) -> float:
    """The most soups a round of ``layout`` can deliver (inf where dispensers never run
    out)."""
    from overcooked_po.core.rules import deliverable_soups

    kitchen = load(layout)
    return deliverable_soups(kitchen, kitchen.initial_state())


def ceiling(layout: str) -> str:
    """A sentence on the most a round can score where the stock runs out, else ``""``."""
    soups = stock_soups(layout)
    if soups == float("inf"):
        return ""
    return (f"The ceiling: {layout}'s stock makes at most {soups:g} soups, "
            f"{soups * soup_value(layout):g} points a round.")


def cooks(layout: str) -> float:
    """The return per episode from which a seed counts as cooking on ``layout``: half a soup
    (a soup in every other episode on average)."""
    return soup_value(layout) / 2


def _cooks(values: list[float], layout: str) -> str:
    """A cell of returns with how many of them cook: ``"31.2 ± 40.1 (2/5)"``."""
    return f"{_cell(values)} ({sum(v >= cooks(layout) for v in values)}/{len(values)})"


def _train(cfg: Config, folder: Path, seeds: list[int], train: bool = True) -> list[dict] | None:
    """Train (unless done; never when ``train`` is false) and return each seed's summary, or
    None for a run that is not there and is not to be trained."""
    def finished(seed: int) -> bool:
        sub = folder / f"s{seed}"
        if not (sub / "params.msgpack").is_file() or not (sub / "config.json").is_file():
            return False
        return jax_ppo.read_config(sub) == dataclasses.replace(cfg, seed=seed)

    todo = [s for s in seeds if not finished(s)]
    if todo and not train:
        return None
    if len(todo) == 1:  # ``train`` writes a single seed into the folder it is given
        jax_ppo.train(dataclasses.replace(cfg, seed=todo[0]), folder / f"s{todo[0]}")
    elif todo:  # only the seeds not there yet: an interrupted table resumes seed by seed
        jax_ppo.train(cfg, folder, seeds=todo)
    return [json.loads((folder / f"s{s}" / "summary.json").read_text()) for s in seeds]


def _load(folder: Path, seeds: list[int]):
    """One trainer and each seed's parameters."""
    trainer, first = jax_ppo.load_run(folder / f"s{seeds[0]}")
    rest = [jax_ppo.load_params(folder / f"s{s}" / "params.msgpack", first) for s in seeds[1:]]
    return trainer, [first, *rest]


def results_path(out: Path) -> Path:
    """The results file of the page ``out``: ``docs/rl_baselines.md`` ->
    ``docs/rl_baselines/results.json`` (the folder of its figures)."""
    return out.with_suffix("") / "results.json"


def read_results(path: Path) -> dict[str, dict]:
    """Each run's entry in the results file ``path`` by run name (``{}`` if there is none
    yet); a file that is not one is refused by name, and nothing is written."""
    if not path.exists():
        return {}
    fix = "restore it (git checkout) or delete it to train and evaluate every run again"
    try:
        data = read_json(path, "results file")
    except ReadError as e:
        raise OvercookedPOError(f"{e}; {fix}") from None
    runs = data.get("runs") if isinstance(data, dict) else None
    if (not isinstance(data, dict) or data.get("format") != RESULTS_FORMAT
            or not isinstance(runs, dict)
            or not all(isinstance(v, dict) and {"config", "seeds", "summaries"} <= v.keys()
                       for v in runs.values())):
        raise OvercookedPOError(
            f"results file {str(path)!r} is not a results file of format {RESULTS_FORMAT} "
            "(an object with 'format' and 'runs', each run with its 'config', 'seeds' and "
            f"'summaries'); {fix}")
    for name, run in runs.items():
        try:
            _config(run["config"])
        except (TypeError, OvercookedPOError) as e:
            raise OvercookedPOError(f"results file {str(path)!r}: run {name!r} has settings "
                                    f"that are not a run's ({e}); {fix}") from None
        seeds, summaries = run["seeds"], run["summaries"]
        if (not isinstance(seeds, list) or not seeds
                or not all(isinstance(x, int) and not isinstance(x, bool) for x in seeds)
                or not isinstance(summaries, list) or len(summaries) != len(seeds)
                or not all(isinstance(x, dict) for x in summaries)):
            raise OvercookedPOError(
                f"results file {str(path)!r}: run {name!r} needs 'seeds', a list of whole "
                f"numbers, and one summary object per seed in 'summaries'; got seeds "
                f"{seeds!r} and {_count(summaries)}; {fix}")
        evaluation = run.get("evaluation", {})
        missing = (sorted(EVALUATION - evaluation.keys()) if isinstance(evaluation, dict)
                   else sorted(EVALUATION))
        if "evaluation" in run and missing:
            raise OvercookedPOError(f"results file {str(path)!r}: run {name!r} has an "
                                    f"'evaluation' without {missing}; {fix}")
    return runs


def _count(summaries) -> str:
    if isinstance(summaries, list):
        return f"{len(summaries)} summaries"
    return f"summaries {summaries!r}"


def _config(settings: dict) -> Config:
    """The settings of a results entry as a run's :class:`Config` (seed 0; settings added
    to ``Config`` since the entry was written take their defaults)."""
    if not isinstance(settings, dict):
        raise TypeError(f"not an object: {settings!r}")
    return Config(**{**settings, "seed": 0})


def _save_results(path: Path, runs: dict[str, dict]) -> None:
    text = json.dumps({"format": RESULTS_FORMAT, "runs": dict(sorted(runs.items()))},
                      indent=1, allow_nan=False)
    write_text(path, text + "\n")


def _settings(cfg: Config) -> dict:
    """A run's settings as the results file holds them (the seed is the entry's list)."""
    out = dataclasses.asdict(cfg)
    del out["seed"]
    return out


def _changes(entry: dict, settings: Config, want: dict) -> list[str]:
    """How a recorded run's settings differ from ``settings`` and ``want``:
    ``"steps 500000 -> 1000000"`` for each."""
    old = _config(entry["config"])
    out = [f"{f.name} {getattr(old, f.name)!r} -> {getattr(settings, f.name)!r}"
           for f in dataclasses.fields(Config) if getattr(old, f.name) != getattr(settings,
                                                                                  f.name)]
    return out + [f"{k} {entry.get(k)!r} -> {v!r}" for k, v in want.items() if entry.get(k) != v]


def _run(args, name: str, cfg: Config, seeds: list[int], evaluate=None,
         curves: bool = False) -> dict | None:
    """The results of run ``name``: the entry of the results file if its settings, seeds (and
    evaluation episodes, for an evaluated run) are these; else the run trained (unless
    ``--no-train`` and it is not under ``--runs``), evaluated with ``evaluate(args, folder,
    seeds)`` and recorded. A recorded run with other settings is replaced only with
    ``--replace``. None when it is not to be trained, or with ``--train-only``."""
    want: dict = {"seeds": list(seeds)}
    if evaluate is not None:
        want["episodes"] = args.episodes
    old = args.results.get(name)
    if old is not None:
        changed = _changes(old, dataclasses.replace(cfg, seed=0), want)
        if not changed:
            return old
        if not args.replace:
            raise OvercookedPOError(
                f"run {name!r} is recorded in {str(args.results_file)!r} with other settings "
                f"({'; '.join(changed)}); pass --replace to train it anew in its place, or "
                "--out another page for other settings")
    folder = args.runs / name
    summaries = _train(cfg, folder, seeds, train=not args.no_train)
    if summaries is None or args.train_only:
        return None
    entry = {"config": _settings(cfg), **want, "summaries": summaries,
             "trained_on": {"cpus": os.cpu_count(), "machine": platform.machine(),
                            "python": platform.python_version()}}
    if curves:
        entry["curves"] = [_curve(folder / f"s{s}") for s in seeds]
    if evaluate is not None:
        entry["evaluation"] = evaluate(args, folder, seeds)
    args.results[name] = entry
    _save_results(args.results_file, args.results)
    return entry


def classic(args, seeds: list[int]) -> dict:
    """On each classic kitchen, IPPO self-play and PPO beside ``bc-human`` (PPO_BC), each
    evaluated with itself, in cross-play between seeds, with the scripted greedy cook and with
    ``bc-human`` in both seats."""
    out: dict = {}
    for kitchen in args.kitchens:
        cfg = Config(layout=kitchen, old_dynamics=True, obs_type="features", view="full",
                     steps=args.steps, num_envs=args.num_envs, num_steps=args.num_steps,
                     shaping_steps=args.shaping_steps or args.steps)
        sp = _run(args, f"classic_{kitchen}", cfg, seeds, _evaluate_classic, curves=True)
        bc = _run(args, f"ppo_bc_{kitchen}", dataclasses.replace(cfg, partner="bc-human"),
                  seeds, _evaluate_classic)
        if sp is None or bc is None:
            continue
        out[kitchen] = {**sp["evaluation"], "summaries": sp["summaries"],
                        "curves": sp["curves"], "trained_on": sp["trained_on"],
                        "ppo_bc": {**bc["evaluation"], "summaries": bc["summaries"],
                                   "trained_on": bc["trained_on"]}}
    return out


def _partner(name: str, kitchen: str):
    """A partner of :data:`PARTNERS` for ``evaluate_with_partner``: a batch-partner name, or
    for :data:`PROXY` the kitchen's held-out human proxy (``agents.bc``)."""
    if name != PROXY:
        return name
    from agents.bc import BCBatchPartner, checkpoint_path

    return BCBatchPartner(path=checkpoint_path(kitchen, held_out=True))


def _evaluate_classic(args, folder: Path, seeds: list[int]) -> dict:
    """The returns of a run's seeds: the cross-play matrix over its seeds and the partners
    it did not train with (seat 0 against seat 1), and beside ``bc-human`` and beside the
    held-out human proxy with the policy in seat 0 (``bc_human``, ``proxy``) and in seat 1
    (``bc_human_seat1``, ``proxy_seat1``)."""
    trainer, params = _load(folder, seeds)
    kitchen = trainer.cfg.layout
    sp, xp, greedy = [], [], []
    beside: dict[str, list[float]] = {k: [] for k in ("bc_human", "bc_human_seat1", "proxy",
                                                      "proxy_seat1")}
    matrix = np.zeros((len(seeds), len(seeds) + len(PARTNERS)))
    for i, p in enumerate(params):
        for j, q in enumerate(params):
            matrix[i, j] = jax_ppo.evaluate(trainer, p, q, args.episodes, seed=i * 10 + j
                                            ).mean()
        for k, partner in enumerate(PARTNERS):
            matrix[i, len(seeds) + k] = jax_ppo.evaluate_with_partner(
                trainer, p, _partner(partner, kitchen), args.episodes, seed=i).mean()
        sp.append(matrix[i, i])
        others = [matrix[i, j] for j in range(len(seeds)) if j != i]
        if others:
            xp.append(float(np.mean(others)))
        greedy.append(matrix[i, len(seeds)])
        for key, name in (("bc_human", "bc-human"), ("proxy", PROXY)):
            beside[key].append(matrix[i, len(seeds) + PARTNERS.index(name)])
            beside[f"{key}_seat1"].append(float(jax_ppo.evaluate_with_partner(
                trainer, p, _partner(name, kitchen), args.episodes, seed=i, seat=1).mean()))
    return {"self_play": sp, "cross_play": xp, **beside, "greedy": greedy,
            "matrix": matrix.tolist()}


def beside_bc(cls: dict, key: str = "bc_human") -> list[str]:
    """Sentences comparing PPO_BC with self-play PPO per kitchen beside ``bc-human`` (``key``
    ``"bc_human"``) or the held-out human proxy (``"proxy"``): each seed's return averaged
    over both seats; Welch's t over seeds, Holm over the kitchens."""
    from scipy.stats import ttest_ind
    from statsmodels.stats.multitest import multipletests

    rows = []
    for kitchen, r in cls.items():
        sp = np.add(r[key], r[f"{key}_seat1"]) / 2
        bc = np.add(r["ppo_bc"][key], r["ppo_bc"][f"{key}_seat1"]) / 2
        p = (ttest_ind(bc, sp, equal_var=False).pvalue
             if len(sp) > 1 and np.std(sp) + np.std(bc) > 0 else 1.0)
        rows.append((kitchen, float(bc.mean() - sp.mean()), p))
    holm = multipletests([r[2] for r in rows], method="holm")[1]
    found = [(d, f"{k} ({d:+.1f}, Holm p = {_p_below(q)})")
             for (k, d, _), q in zip(rows, holm, strict=True) if q < 0.05]
    better = [text for d, text in found if d > 0]
    worse = [text for d, text in found if d < 0]
    partner = "`bc-human`" if key == "bc_human" else "the held-out human proxy"
    first = (f"- Beside {partner} (both seats), PPO_BC against self-play PPO ({len(rows)} "
             "kitchens, Welch's t over seeds, Holm): "
             + (f"higher on {'; '.join(better)}" if better else "higher on none")
             + (f", lower on {'; '.join(worse)}" if worse else "") + ".")
    if key == "bc_human":
        return [first, "- `bc-human` is PPO_BC's training partner, so this row favours it."]
    return [first, "- Carroll et al. report PPO_BC ahead of self-play PPO beside such a "
            "held-out proxy. A kitchen where the two do not differ is not shown to be equal "
            "(no equivalence test at this many seeds)."]


def _curve(folder: Path) -> tuple[list[int], list[float | None]]:
    """A run's learning curve: env steps and the mean sparse return of the episodes that
    ended in each update (None where none ended)."""
    import csv

    with open(folder / "curve.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    returns = [float(r["return"]) for r in rows]
    return ([int(float(r["steps"])) for r in rows],
            [round(v, 3) if math.isfinite(v) else None for v in returns])


def partial_observability(args, seeds: list[int], layout: str = PO_LAYOUT) -> dict:
    """Return by view and observation model, feed-forward against recurrent (grid
    observations) on ``layout`` (:data:`PO_MORE` sets the budget and the cells of the kitchens
    beyond cramped_room): each seed's sparse return per training episode over its last 5
    updates (self-play under the view it trains with; one compile per run instead of two)."""
    out: dict = {}
    more = PO_MORE.get(layout)
    steps = args.po_steps if more is None or args.full else more["steps"]
    seeds = seeds if more is None or args.full else list(more["seeds"])
    prefix = "po" if layout == PO_LAYOUT else f"po_{layout}"
    for view, model, policy in _cells(layout):
        if view not in args.views or model not in args.models or policy not in args.policies:
            continue
        cfg = Config(layout=layout, old_dynamics=layout in CLASSIC, obs_type="grid", view=view,
                     observation=model, policy=policy.removesuffix("-belief"),
                     belief=policy.endswith("-belief"), steps=steps, num_envs=args.num_envs,
                     num_steps=args.num_steps, shaping_steps=args.shaping_steps or steps)
        run = _run(args, f"{prefix}_{view}_{model}_{policy}", cfg, seeds)
        if run is None:
            continue
        out[view, model, policy] = {"self_play": [s["final_return"] for s in run["summaries"]],
                                    "summaries": run["summaries"], "steps": steps,
                                    "trained_on": run["trained_on"]}
    return out


def _figures(cls: dict, po: dict, seeds: list[int], folder: Path) -> list[str]:
    """Write the page's figures into ``folder``; their file names."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = []
    if cls:
        fig, axes = plt.subplots(1, len(cls), figsize=(max(6.0, 3.2 * len(cls)), 3.2),
                                 sharey=True, squeeze=False)
        axes = axes[0]
        for ax, (kitchen, r) in zip(np.atleast_1d(axes), cls.items(), strict=True):
            for s, (x, y) in zip(seeds, r["curves"], strict=True):
                x, y = np.asarray(x, float), np.asarray(y, float)  # None: nan
                ok = np.isfinite(y)  # updates in which some episode ended
                ax.plot(x[ok] / 1e6, y[ok], label=f"seed {s}")
            ax.set_title(kitchen, fontsize=9)
            ax.set_xlabel("M env steps")
        np.atleast_1d(axes)[0].set_ylabel("sparse return per episode\n(training episodes)")
        np.atleast_1d(axes)[0].legend(fontsize=7)
        fig.suptitle("IPPO self-play learning curves (2019 rules, features, full view)",
                     fontsize=10)
        fig.tight_layout()
        write_figure(fig, folder / "curves.png", dpi=100)
        plt.close(fig)
        names.append("curves.png")
        first = next(iter(cls))
        m = np.asarray(cls[first]["matrix"])
        cols = [f"seed {s}" for s in seeds] + [p for p in PARTNERS]
        fig, ax = plt.subplots(figsize=(0.9 * len(cols) + 2.0, 0.5 * len(seeds) + 2.0))
        im = ax.imshow(m, cmap="viridis", vmin=0, aspect="auto")
        ax.set_xticks(range(len(cols)), cols, rotation=30, ha="right", fontsize=8)
        ax.set_yticks(range(len(seeds)), [f"seed {s}" for s in seeds], fontsize=8)
        for (i, j), v in np.ndenumerate(m):
            ax.text(j, i, f"{v:.0f}", ha="center", va="center",
                    color="white" if v < m.max() / 2 else "black", fontsize=8)
        ax.set_xlabel("partner (seat 1)")
        ax.set_ylabel("IPPO policy (seat 0)")
        ax.set_title(f"Cross-play on {first}: sparse return per episode", fontsize=9)
        fig.colorbar(im, ax=ax, fraction=0.046)
        fig.tight_layout()
        write_figure(fig, folder / "crossplay.png", dpi=100)
        plt.close(fig)
        names.append("crossplay.png")
    for layout, table in po.items():
        if table:
            names.append(_po_figure(table, layout, folder))
    return names


def _cells(layout: str) -> list[tuple[str, str, str]]:
    """The (view, model, policy) cells of a kitchen's partial-observability table."""
    if layout in PO_MORE:
        return list(PO_MORE[layout]["cells"])
    return [(v, m, p) for v in PO_VIEWS for m in PO_MODELS for p in POLICY_NAMES]


def _po_figure(po: dict, layout: str, folder: Path) -> str:
    """The bar chart of one kitchen's partial-observability table, written into ``folder``;
    returns its file name."""
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8.5, 3.2))
    labels, x, labelled = [], 0, set()
    for view in dict.fromkeys(k[0] for k in po):
        for model in dict.fromkeys(k[1] for k in po):
            for k, policy in enumerate(POLICY_NAMES):  # one colour per policy
                if (view, model, policy) not in po:
                    continue
                values = po[view, model, policy]["self_play"]
                m, h = _ci(values)
                ax.bar(x + 0.28 * k, m, 0.26, yerr=h, color=f"C{k}", alpha=0.75,
                       label=None if policy in labelled else POLICY_NAMES[policy])
                ax.scatter(np.full(len(values), x + 0.28 * k), values, s=9, color="black",
                           zorder=3, label=None if labelled else "one seed")
                labelled.add(policy)
            labels.append(f"{view}\n{model}")
            x += 1
    soups = stock_soups(layout)
    if soups < float("inf"):
        ax.axhline(soups * soup_value(layout), color="grey", ls="--", lw=1,
                   label="ceiling (the stock's soups)")
    shift = 0.14 * (len(POLICY_NAMES) - 1)
    ax.set_xticks(np.arange(len(labels)) + shift, labels, fontsize=8)
    ax.set_ylabel("sparse return per episode")
    n = sorted({len(r["self_play"]) for r in po.values()})
    steps = "/".join(f"{s / 1e6:g}M" for s in sorted({r["steps"] for r in po.values()}))
    ax.set_title(f"Partial observability on {layout} (self-play, {steps} steps; mean and 95% "
                 f"CI over {'/'.join(map(str, n))} seeds)", fontsize=9)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0), frameon=False)
    fig.tight_layout()
    name = "po.png" if layout == PO_LAYOUT else f"po_{layout}.png"
    write_figure(fig, folder / name, dpi=100)
    plt.close(fig)
    return name


def _same_views(layout: str, views: list[str]) -> list[list[str]]:
    """Groups of ``views`` that see the same cells from every pose on ``layout``."""
    from overcooked_po.vector import VectorEngine

    groups: list[tuple[list[np.ndarray], list[str]]] = []
    for v in views:
        masks = VectorEngine(layout, 1, None, v)._masks
        for known, names in groups:
            if all(np.array_equal(a, b) for a, b in zip(known, masks, strict=True)):
                names.append(v)
                break
        else:
            groups.append((masks, [v]))
    return [names for _, names in groups if len(names) > 1]


def _same_observations(po: dict, layout: str = PO_LAYOUT) -> list[str]:
    """Sentences on the table's rows that train on identical observations: views that see the
    same cells of the kitchen, and the full view under both models."""
    out = []
    views = list(dict.fromkeys(k[0] for k in po))
    for group in _same_views(layout, views):
        out.append(f"On {layout} the views {' and '.join(group)} see the same cells from "
                   "every pose, so their rows come from runs on identical observations.")
    pairs = [(po["full", m, p]["self_play"], po["full", PO_MODELS[0], p]["self_play"])
             for m in PO_MODELS[1:] for p in POLICY_NAMES if ("full", m, p) in po
             and ("full", PO_MODELS[0], p) in po]
    if pairs:
        same = all(a == b for a, b in pairs)
        out.append("Under the full view both models show everything, so the two full-view rows "
                   "come from separate runs on identical observations"
                   + (" and end identical: a check of the setup, not a finding." if same else
                      ", yet end differently: those runs did not repeat each other."))
    return [" ".join(out), ""] if out else []


def _p_below(q: float) -> str:
    """A p-value below 0.05 to 3 decimals, or 4 where 3 would round it up to 0.050."""
    return f"{q:.4f}" if round(q, 3) >= 0.05 else f"{q:.3f}"


def po_tests(po: dict) -> list[str]:
    """Sentences on the partial-observability table: each reduced view against ``full`` (per
    model and policy) and each policy against feed-forward (per view and model), Welch's
    t-test over the seeds' returns, Holm-corrected within each of the two families."""
    from scipy.stats import ttest_ind
    from statsmodels.stats.multitest import multipletests

    def family(pairs: list[tuple[str, list[float], list[float]]]) -> list[str]:
        tested = [(name, a, b, ttest_ind(b, a, equal_var=False).pvalue) for name, a, b in pairs
                  if len(a) > 1 and len(b) > 1 and np.std(a) + np.std(b) > 0]
        if not tested:
            return []
        holm = multipletests([t[3] for t in tested], method="holm")[1]
        return [f"{name} ({np.mean(b) - np.mean(a):+.1f}, Holm p = {_p_below(q)})"
                for (name, a, b, _), q in zip(tested, holm, strict=True) if q < 0.05]

    views = [v for v in PO_VIEWS if v != "full"]
    by_view = [(f"{v} vs full, {m}, {POLICY_NAMES[p]}", po["full", m, p]["self_play"],
                po[v, m, p]["self_play"]) for m in PO_MODELS for p in POLICY_NAMES
               for v in views if ("full", m, p) in po and (v, m, p) in po]
    by_policy = [(f"{POLICY_NAMES[p]} vs feed-forward, {v} {m}", po[v, m, "ff"]["self_play"],
                  po[v, m, p]["self_play"]) for v in PO_VIEWS for m in PO_MODELS
                 for p in POLICY_NAMES if p != "ff" and (v, m, "ff") in po and (v, m, p) in po]
    seeds = {len(r["self_play"]) for r in po.values()}
    out = []
    for what, pairs in (("views", by_view), ("policies", by_policy)):
        sig = family(pairs)
        out.append(f"- {what.capitalize()} compared ({len(pairs)} comparisons, Welch's t over "
                   f"{'/'.join(map(str, sorted(seeds)))} seeds, Holm): "
                   + ("; ".join(sig) if sig else "none differs significantly") + ".")
    out.append("- A comparison that does not differ is not shown to be equal: with this few "
               "seeds only large effects could be found, and no equivalence is claimed.")
    return out


def _missing(po: dict, layout: str = PO_LAYOUT) -> str:
    """A sentence naming the cells of the kitchen's table that were not trained this time."""
    every = _cells(layout)
    cells = [f"{v} {m} {POLICY_NAMES[p]}" for v, m, p in every if (v, m, p) not in po]
    if not cells:
        return ""
    return (f"Not trained this time, these cells ({len(cells)} of {len(every)}): "
            f"{'; '.join(cells)}: their "
            "runs did not fit in the time the shared cores gave (`--views`, `--models`, "
            "`--policies` choose what is trained; `-` in the table).")


def _content_args(argv: list[str]) -> list[str]:
    """``argv`` without the flags that do not change the page (where runs train, locking,
    training or not, replacing, the page's own path)."""
    out, skip = [], False
    for a in argv:
        if skip:
            skip = False
        elif a in ("--runs", "--out"):
            skip = True
        elif a not in ("--no-train", "--wait-for-lock", "--replace") and not a.startswith(
                ("--runs=", "--out=")):
            out.append(a)
    return out


def write(args, cls: dict, po_tables: dict, seeds: list[int], po_seeds: list[int]) -> str:
    """The markdown document (``po_tables``: each kitchen's partial-observability table)."""
    cells = [r for table in po_tables.values() for r in table.values()]
    rates = [s["steps_per_second"] for r in cls.values() for s in r["summaries"][:1]]
    rates += [r["ppo_bc"]["summaries"][0]["steps_per_second"] for r in cls.values()]
    rates += [r["summaries"][0]["steps_per_second"] for r in cells]
    cpu = [s["steps_per_cpu_second"] for r in cls.values() for s in r["summaries"][:1]]
    cpu += [r["ppo_bc"]["summaries"][0]["steps_per_cpu_second"] for r in cls.values()]
    cpu += [r["summaries"][0]["steps_per_cpu_second"] for r in cells]
    loads = [r["summaries"][0]["load_average"][0] for r in [*cls.values(), *cells]]
    machines = [dict(m) for m in sorted({tuple(sorted(r["trained_on"].items())) for r in [
        *cls.values(), *(r["ppo_bc"] for r in cls.values()), *cells]})]
    cores = "/".join(str(n) for n in sorted({m["cpus"] for m in machines}))
    where = "; ".join(f"{m['machine']}, Python {m['python']}" for m in machines)
    more = [f"{r['steps']:,.0f} per seed, seeds "
            f"{', '.join(str(x['seed']) for x in r['summaries'])}, on {k}"
            for k, table in po_tables.items() if k != PO_LAYOUT for r in list(table.values())[:1]]
    cfg = Config()
    command = " ".join(["python", "scripts/rl_baselines.py", *_content_args(args.argv)])
    lines = [
        "# RL baselines",
        "",
        f"Regenerated by `{command}`, this page and its figures from the results file "
        f"beside it, `{args.out.stem}/results.json` (each run's settings, training summaries "
        "and evaluations; a run recorded there is not trained again, and `--no-train` "
        "rewrites the page from the file alone). Trainer: "
        "`python -m baselines.jax_ppo` (IPPO with one "
        "policy shared by both seats, flax + optax, the whole update jitted; "
        "its docstring in `baselines/jax_ppo.py` has the settings).",
        "",
        "## Budget",
        "",
        f"**{args.steps:,.0f} env steps per seed, seeds {', '.join(map(str, seeds))}** on the "
        f"classic kitchens; **{args.po_steps:,.0f} per seed, seeds "
        f"{', '.join(map(str, po_seeds))}, on {PO_LAYOUT}"
        + "".join(f"; {m}" for m in more) + "** for the partial-observability tables. An "
        "env step "
        f"is one tick of one game (both seats act). This is what fits on "
        f"{cores} shared CPU cores (no GPU) in the time available: the published "
        "baselines train 1e6-1e7 steps per run, so these policies are far from converged and "
        "the tables compare settings at a small budget, not final performance. The full "
        "budget of the field (1e7 steps x 5 classic kitchens x 5 seeds) is "
        "`python scripts/rl_baselines.py --full` on a machine with a GPU (or days of CPU).",
        "",
        f"Training speed here: {min(rates):,.0f}-{max(rates):,.0f} env steps per second of wall "
        f"time ({min(cpu):,.0f}-{max(cpu):,.0f} per CPU-second of the process), load average "
        f"{min(loads):.1f}-{max(loads):.1f} on the {cores} cores during the runs "
        f"({where}); "
        f"{args.num_envs} games x {args.num_steps} ticks per update, "
        f"{cfg.update_epochs} epochs of {cfg.num_minibatches} minibatches, 64-unit tanh MLPs, "
        f"lr {cfg.lr}, shaped reward annealed from 1 to 0 over "
        + (f"{args.shaping_steps:,.0f} steps." if args.shaping_steps else "each run's steps."),
        "",
        "Returns are the sparse team return of a 400-tick episode (20 per soup) with both "
        f"seats sampling from their policies, mean of {args.episodes} episodes per seed, then "
        "mean ± 95% t-interval over seeds. All partners here are programs: `bc-human` and its "
        "held-out proxy are behaviour-cloned models of the 2019 human players, not people.",
        "",
    ]
    if cls:
        lines += [
            "## The classic kitchens (2019 rules)",
            "",
            "IPPO self-play (features, full view), each policy evaluated with its training "
            "partner (itself), in cross-play with the other seeds' policies, with the scripted "
            "greedy cook (`batched-greedy`) and with `bc-human`, all in seat 0.",
            "",
            "| kitchen | self-play | cross-play (other seeds) | with greedy | with bc-human |",
            "|---|---|---|---|---|",
        ]
        for kitchen, r in cls.items():
            lines.append(f"| {kitchen} | {_cell(r['self_play'])} | "
                         f"{_cell(r['cross_play']) if r['cross_play'] else '-'} | "
                         f"{_cell(r['greedy'])} | {_cell(r['bc_human'])} |")
        lines += [
            "",
            "### PPO beside bc-human (PPO_BC)",
            "",
            "PPO trained beside `bc-human` (`--partner bc-human`: the learner in seat 0 in "
            "half the games and seat 1 in the others, the same budget of env steps and the "
            "same settings, so it learns from one seat's ticks per game where self-play learns "
            "from both), against "
            "the self-play policies above, both beside `bc-human` with the trained policy in "
            "seat 0 and in seat 1; PPO_BC also with the greedy cook (policy in seat 0) and in "
            "cross-play between its seeds.",
            "",
            "| kitchen | self-play PPO + bc-human, policy in seat 0 | policy in seat 1 | "
            "PPO_BC + bc-human, policy in seat 0 | policy in seat 1 | PPO_BC with greedy | "
            "PPO_BC cross-play |",
            "|---|---|---|---|---|---|---|",
        ]
        for kitchen, r in cls.items():
            b = r["ppo_bc"]
            lines.append(f"| {kitchen} | {_cell(r['bc_human'])} | {_cell(r['bc_human_seat1'])} "
                         f"| {_cell(b['bc_human'])} | {_cell(b['bc_human_seat1'])} | "
                         f"{_cell(b['greedy'])} | "
                         f"{_cell(b['cross_play']) if b['cross_play'] else '-'} |")
        lines += [
            "",
            *beside_bc(cls),
            "",
            "### Beside the held-out human proxy",
            "",
            "The same policies beside a partner none of them met in training: the held-out "
            "human proxy, the `bc-human` net cloned from the other half of the 2019 human "
            "games (Overcooked-AI's test trials, which `bc-human` never saw; "
            "`agents.bc.checkpoint_path(kitchen, held_out=True)`), as Carroll et al. evaluate.",
            "",
            "| kitchen | self-play PPO + proxy, policy in seat 0 | policy in seat 1 | "
            "PPO_BC + proxy, policy in seat 0 | policy in seat 1 |",
            "|---|---|---|---|---|",
            *[f"| {k} | {_cell(r['proxy'])} | {_cell(r['proxy_seat1'])} | "
              f"{_cell(r['ppo_bc']['proxy'])} | {_cell(r['ppo_bc']['proxy_seat1'])} |"
              for k, r in cls.items()],
            "",
            *beside_bc(cls, "proxy"),
            "",
            "Published numbers to compare with, at their budgets (not reproduced here; read "
            "them in the sources, which give them as figures rather than tables): Carroll et "
            "al., *On the Utility of Learning about Humans for Human-AI Coordination*, NeurIPS "
            "2019 (arXiv:1910.05789), PPO self-play and PPO beside the BC human model on these "
            "five kitchens under the same 2019 rules and 400-tick episodes; Rutherford et al., "
            "*JaxMARL: Multi-Agent RL Environments and Algorithms in JAX* (arXiv:2311.10090), "
            "IPPO on the same five kitchens. Both train 10-100x more steps per run than the "
            "runs here, so their returns are not comparable cell for cell.",
            "",
            f"![learning curves]({args.out.stem}/curves.png)",
            "",
            f"### Cross-play on {next(iter(cls))}",
            "",
            "Rows: the IPPO policy of each seed in seat 0; columns: its partner in seat 1, "
            "the policies of the training seeds (the diagonal is self-play) and held-out "
            "partners none of them trained with (the scripted greedy cook, a random and a "
            "standing partner, `bc-human`, and `bc-proxy`: the held-out human proxy).",
            "",
        ]
        m = np.asarray(cls[next(iter(cls))]["matrix"])
        cols = [f"seed {s}" for s in seeds] + list(PARTNERS)
        lines += ["| seat 0 \\ seat 1 | " + " | ".join(cols) + " |",
                  "|---|" + "---|" * len(cols)]
        for i, s in enumerate(seeds):
            lines.append(f"| seed {s} | " + " | ".join(f"{v:.1f}" for v in m[i]) + " |")
        lines += ["", f"![cross-play]({args.out.stem}/crossplay.png)", ""]
    for layout, po in po_tables.items():
        if po:
            lines += _po_section(po, layout, args)
    untrained = [k for k in STUDY if k not in po_tables]
    if po_tables and untrained:
        lines += [f"Not trained: the study kitchens {', '.join(untrained)}. Their cells did not "
                  "fit the cores' time beside the tables above.", ""]
    return "\n".join(lines)


def _po_section(po: dict, layout: str, args) -> list[str]:
    """The markdown of one kitchen's partial-observability table."""
    policies = [p for p in POLICY_NAMES if any(k[2] == p for k in po)]
    steps = "/".join(f"{s:,.0f}" for s in sorted({r["steps"] for r in po.values()}))
    threshold, top = cooks(layout), ceiling(layout)
    lines = [
        f"## What partial observability costs ({layout}, "
        f"{'2019 rules' if layout in CLASSIC else 'study rules'})",
        "",
        f"IPPO self-play with grid observations through each view ({steps} env steps per "
        "seed), under the `paper` model (every agent and what it holds always "
        "seen, loose objects and pot contents only in view) and the `strict` one (the partner "
        "too only in view): a feed-forward policy, a GRU policy (memory it learns), and a "
        "feed-forward policy given belief channels (each agent's last-seen contents of every "
        "cell beside its observation, `overcooked_po.jax.MemoryEnv`). Each cell: the sparse "
        "return per training episode over each seed's last 5 updates that ended episodes "
        "(self-play, sampling, under the view it trained with), mean ± 95% t-interval over "
        "seeds, and in brackets "
        "how many seeds cook (on average at least half a soup per episode, "
        f"{threshold:g} point{'s' if threshold != 1 else ''}).",
        "",
        "| view | model | " + " | ".join(POLICY_NAMES[p] for p in policies) + " |",
        "|---|---|" + "---|" * len(policies),
    ]
    for view in dict.fromkeys(k[0] for k in po):
        for model in dict.fromkeys(k[1] for k in po):
            if not any((view, model, p) in po for p in policies):
                continue
            lines.append(f"| {view} | {model} | " + " | ".join(
                _cooks(po[view, model, p]["self_play"], layout) if (view, model, p) in po else "-"
                for p in policies) + " |")
    name = "po.png" if layout == PO_LAYOUT else f"po_{layout}.png"
    missing = _missing(po, layout)
    why = PO_MORE.get(layout, {}).get("why")
    return [
        *lines,
        "",
        *([why, ""] if why else []),
        *([top, ""] if top else []),
        *_same_observations(po, layout),
        *po_tests(po),
        "",
        f"![partial observability on {layout}]({args.out.stem}/{name})",
        "",
        *([missing, ""] if missing else []),
    ]


def main(argv: list[str] | None = None) -> int:
    """Train what is missing, evaluate, write the page and its figures."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=lambda s: int(float(s)), default=STEPS)
    ap.add_argument("--seeds", type=int, nargs="+", default=SEEDS)
    ap.add_argument("--po-steps", type=lambda s: int(float(s)), default=PO_STEPS)
    ap.add_argument("--po-seeds", type=int, nargs="+", default=PO_SEEDS)
    ap.add_argument("--num-envs", type=int, default=32)
    ap.add_argument("--num-steps", type=int, default=128)
    ap.add_argument("--shaping-steps", type=lambda s: int(float(s)), default=None,
                    help="default: the run's steps")
    ap.add_argument("--episodes", type=int, default=16)
    ap.add_argument("--kitchens", nargs="+", choices=CLASSIC, default=list(CLASSIC))
    ap.add_argument("--views", nargs="+", default=list(PO_VIEWS),
                    help="views of the partial-observability table")
    ap.add_argument("--models", nargs="+", choices=PO_MODELS, default=list(PO_MODELS),
                    help="observation models of the partial-observability table")
    ap.add_argument("--policies", nargs="+", choices=tuple(POLICY_NAMES),
                    default=list(POLICY_NAMES),
                    help="policies of the partial-observability table (ff-belief: "
                    "feed-forward with the belief channels of overcooked_po.jax.MemoryEnv)")
    ap.add_argument("--po-kitchens", nargs="+", choices=(PO_LAYOUT, *PO_MORE),
                    default=[PO_LAYOUT, *PO_MORE],
                    help="kitchens of the partial-observability tables (the ones beyond "
                    f"{PO_LAYOUT} train their own budget and cells, PO_MORE in this script)")
    ap.add_argument("--only", nargs="+", choices=("classic", "po"), default=["classic", "po"])
    ap.add_argument("--full", action="store_true", help="1e7 steps, 5 seeds, 2.5e6 shaping")
    ap.add_argument("--train-only", action="store_true", help="train what is missing, no page")
    ap.add_argument("--no-train", action="store_true",
                    help="train nothing: the page from the results file and the runs already "
                    "under --runs")
    ap.add_argument("--replace", action="store_true",
                    help="train anew a run the results file records with other settings (and "
                    "replace its entry); without it such a run stops the script, naming it")
    ap.add_argument("--runs", type=Path, default=Path("runs/rl_baselines"))
    ap.add_argument("--wait-for-lock", action="store_true",
                    help="if another regeneration holds --runs or the results file's folder, "
                    "wait for it (then reuse its runs) instead of stopping")
    ap.add_argument("--out", type=Path, default=Path("docs/rl_baselines.md"),
                    help="the page; its figures and results file go in the folder of its name "
                    "without .md")
    args = ap.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    if args.out.suffix != ".md":
        ap.error(f"--out {str(args.out)!r} must name a markdown page (.md)")
    if args.out.with_suffix("").exists() and not args.out.with_suffix("").is_dir():
        ap.error(f"--out {str(args.out)!r} keeps its figures and results file in "
                 f"{str(args.out.with_suffix(''))!r}, which is a file; move it or choose "
                 "another --out")
    if args.full:
        args.steps = args.po_steps = 10_000_000
        args.seeds = args.po_seeds = [0, 1, 2, 3, 4]
        args.num_envs, args.num_steps, args.shaping_steps = 64, 256, 2_500_000
    try:
        advice = ("wait for it to finish, choose another --runs and --out, or pass "
                  "--wait-for-lock")
        figures = args.out.with_suffix("")
        with (lock_output(args.runs, args.wait_for_lock, say_waiting(ap.prog, args.runs),
                          advice),
              lock_output(figures, args.wait_for_lock, say_waiting(ap.prog, figures), advice)):
            args.results_file = results_path(args.out)
            args.results = read_results(args.results_file)
            return _regenerate(args)
    except OvercookedPOError as e:
        ap.error(str(e))


def _regenerate(args) -> int:
    """:func:`main` with ``args.runs`` and the results file's folder locked."""
    cls = classic(args, args.seeds) if "classic" in args.only else {}
    po = {layout: partial_observability(args, args.po_seeds, layout)
          for layout in args.po_kitchens} if "po" in args.only else {}
    if args.train_only:
        return 0
    if not cls and not any(po.values()):
        raise OvercookedPOError(
            f"nothing to write: no run asked for is in {str(args.results_file)!r} or under "
            f"{str(args.runs)!r}; run without --no-train to train them")
    _figures(cls, po, args.seeds, args.results_file.parent)
    write_text(args.out, write(args, cls, po, args.seeds, args.po_seeds) + "\n")
    print(f"wrote {args.out} from {args.results_file}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
