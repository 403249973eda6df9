"""The evaluation harness behind ``evaluate.py``: sweeps, models, statistics and reports.

    from overcooked_po.data import load_study
    from overcooked_po.evaluation import SweepConfig, run_sweep, summarize

    study = load_study("runs/study")
    result = run_sweep(study, SweepConfig(models=("paper-lp", "lp")), "results", workers=2)
    summary = summarize(result.rows)

The command line is :func:`overcooked_po.evaluation.cli.main`; a model is any class with
``name``, ``tracker`` and ``answer(query, belief, respondent)`` (see
:mod:`overcooked_po.evaluation.models`).
"""

from .models import (
    BUILTIN_MODELS,
    BeliefModel,
    LLMModel,
    LLMSettings,
    LPModel,
    load_model,
    option_score,
)
from .stats import Stat, Summary, TTest, summarize, ttest
from .sweep import (
    COLUMNS,
    COMPARISONS,
    EpisodeBeliefs,
    SweepConfig,
    SweepResult,
    TaskResult,
    run_sweep,
    score_episode,
    write_csv,
    write_parquet,
)

__all__ = [
    "BUILTIN_MODELS", "COLUMNS", "COMPARISONS", "BeliefModel", "EpisodeBeliefs", "LLMModel",
    "LLMSettings", "LPModel", "Stat", "Summary", "SweepConfig", "SweepResult", "TTest",
    "TaskResult", "load_model", "option_score", "run_sweep", "score_episode", "summarize",
    "ttest", "write_csv", "write_parquet",
]
