"""``evaluate.py`` / ``overcooked-po-eval``: benchmark belief models over robot views on a study.

    python evaluate.py                                   # the built-in study, paper-lp and lp
    python evaluate.py --study runs/study --workers 2 --out results
    python evaluate.py --models lp,examples/custom_model.py:ForgetfulLP --robot-views O9,D4
    python evaluate.py --models paper-lp,lp,llm --llm-model llama3.1 \\
        --llm-base-url http://localhost:11434/v1

Writes ``<out>/scores.csv`` (one row per scored answer; ``scores.parquet`` too when pyarrow is
installed), the figures and ``<out>/report.md``, and prints summary tables. Finished
participant-rounds are kept in ``<out>/parts``: after Ctrl-C, ``--resume`` continues.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

from ..core.errors import OvercookedPOError, RegistryError
from ..data import DataError, load_study
from ..visibility import PAPER_ROBOT_VIEWS, USER_VIEW, View
from .models import LLMModel, LLMSettings, load_model
from .sweep import SweepConfig, run_sweep, write_csv, write_parquet

__all__ = ["build_parser", "main"]

PROG = "overcooked-po-eval"


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def _workers(text: str) -> int:
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number of processes") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"{n} processes: need at least 1 (default: all "
                                         f"{_cores()} cores)")
    return n


def _list(text: str) -> list[str]:
    return list(dict.fromkeys(x.strip() for x in text.split(",") if x.strip()))


def build_parser() -> argparse.ArgumentParser:
    """The command-line parser."""
    p = argparse.ArgumentParser(
        prog=PROG, description="Benchmark belief models (which answer situation-awareness "
        "questions from the robot's estimate of the participant's belief) over robot view "
        "conditions on a recorded or simulated study.")
    p.add_argument("--study", metavar="PATH",
                   help="folder of episode files (default: the built-in synthetic study, "
                   "generated on first use)")
    p.add_argument("--robot", metavar="AGENT",
                   help="instead of --study, first simulate a study with this robot as A0 (an "
                   "agent name such as astar or sb3-ppo_astar_rsmm3_d4, or module:Class) and "
                   "--participants simulated participants on the four graded kitchens, into "
                   "OUT/study, then score it")
    p.add_argument("--participants", type=int, default=30,
                   help="simulated participants with --robot (default 30)")
    p.add_argument("--models", default="paper-lp,lp", type=_list,
                   help="comma-separated belief models: paper-lp, lp, llm, or a class as "
                   "module:Class or path/to/file.py:Class (default: paper-lp,lp)")
    p.add_argument("--robot-views", default=",".join(PAPER_ROBOT_VIEWS), type=_list,
                   help="comma-separated robot views, e.g. O9,D4,V3,full (default: the "
                   "paper's 14)")
    p.add_argument("--user-view", default=USER_VIEW, help="the participant's view (default D4)")
    p.add_argument("--workers", type=_workers, default=_cores(),
                   help=f"worker processes (default: all cores, here {_cores()})")
    p.add_argument("--out", default="results", metavar="DIR",
                   help="output folder (default: results)")
    p.add_argument("--resume", action="store_true",
                   help="keep the finished participant-rounds in OUT/parts and run the rest")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the bootstrap intervals and plot jitter (default 0)")
    g = p.add_argument_group("llm model")
    g.add_argument("--llm-model", help="model name (default: $OVERCOOKED_PO_LLM_MODEL)")
    g.add_argument("--llm-base-url", help="OpenAI-compatible server, e.g. "
                   "http://localhost:11434/v1 (default: $OPENAI_BASE_URL, else OpenAI); "
                   "the key comes from $OPENAI_API_KEY")
    g.add_argument("--llm-cache", metavar="PATH",
                   help="SQLite response cache (default: OUT/llm-cache.sqlite)")
    g.add_argument("--llm-cache-only", action="store_true",
                   help="answer from the cache only; a prompt without a stored reply stops "
                   "the run")
    g.add_argument("--llm-serializer", default="lines", choices=("lines", "json"),
                   help="prompt format: plain lines (the paper's) or the scene graph as JSON")
    return p


def _views(specs: list[str], flag: str) -> tuple[str, ...]:
    if not specs:
        raise OvercookedPOError(f"{flag}: no view given")
    out = []
    for spec in specs:
        try:
            out.append(str(View.parse(spec)))
        except OvercookedPOError as e:
            raise type(e)(f"{flag}: {e}") from None
    return tuple(dict.fromkeys(out))


def _default_study() -> Path:
    try:
        from ..data.simulate import default_study
    except ImportError:
        raise DataError("this installation has no built-in study "
                        "(overcooked_po.data.simulate); pass --study PATH") from None
    return default_study()


def _simulate(args: argparse.Namespace) -> Path:
    """The study that ``--robot`` asks for, simulated into OUT/study (kept for --resume)."""
    from agents import make_policy

    from ..data.simulate import simulate_study
    from ..layouts import GRADED

    if args.study:
        raise OvercookedPOError("give either --study (a recorded study) or --robot (simulate "
                                "one), not both")
    if args.participants < 1:
        raise OvercookedPOError(f"--participants {args.participants}: need at least 1")
    make_policy(args.robot)  # an unknown robot fails here, before any work
    return simulate_study(args.participants, GRADED, args.seed, Path(args.out) / "study",
                          robot=args.robot, workers=args.workers, resume=args.resume)


def _prepare(args: argparse.Namespace) -> tuple[SweepConfig, list]:
    """Check every setting before any work: views, models, the LLM server."""
    robot_views = _views(args.robot_views, "--robot-views")
    user_view = _views([args.user_view], "--user-view")[0]
    if not args.models:
        raise RegistryError("--models: no model given; known: paper-lp, lp, llm, module:Class")
    out = Path(args.out)
    llm = None
    if "llm" in args.models:
        llm = LLMSettings(args.llm_model, args.llm_base_url,
                          args.llm_cache or str(out / "llm-cache.sqlite"),
                          args.llm_cache_only, args.llm_serializer)
    models = [load_model(spec, llm) for spec in args.models]
    names = [m.name for m in models]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise RegistryError(f"--models: more than one model is named {', '.join(twice)}; "
                            "model names label the results and must differ")
    for m in models:
        if isinstance(m, LLMModel) and not llm.cache_only:
            m.answerer.backend.check()
    config = SweepConfig(tuple(args.models), robot_views, user_view, llm=llm)
    return config, models


def main(argv: list[str] | None = None) -> int:
    """Run the evaluation; the exit status (0 done, 1 stopped by the LLM server, 2 bad
    input, 130 interrupted)."""
    args = build_parser().parse_args(argv)
    started = time.perf_counter()
    try:
        config, models = _prepare(args)
        if args.robot:
            study_path = _simulate(args)
        else:
            study_path = Path(args.study) if args.study else _default_study()
        study = load_study(study_path, verify=False)
    except OvercookedPOError as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2
    if not len(study):
        print(f"{PROG}: error: no episode in {str(study_path)!r} can be read:", file=sys.stderr)
        for p in study.problems:
            print(f"  {p}", file=sys.stderr)
        return 2
    if study.errors:
        print(f"{len(study.errors)} file(s) cannot be read and are skipped (listed again at the "
              "end):", file=sys.stderr)
        for p in study.errors:
            print(f"  {p}", file=sys.stderr)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"Scoring {len(study)} participant-rounds of {str(study_path)!r}: models "
          f"{', '.join(m.name for m in models)}; robot views {', '.join(config.robot_views)}; "
          f"user view {config.user_view}; {args.workers} worker(s).", file=sys.stderr)
    from ..sa.llm_backends import LLMError

    try:
        result = run_sweep(study, config, out, args.workers, args.resume)
    except KeyboardInterrupt:
        print(f"\n{PROG}: interrupted; the finished participant-rounds are kept in "
              f"{str(out / 'parts')!r}: run again with --resume to continue.", file=sys.stderr)
        return 130
    except LLMError as e:
        print(f"{PROG}: error: {e}\nThe finished participant-rounds are kept in "
              f"{str(out / 'parts')!r}: fix the server and run again with --resume.",
              file=sys.stderr)
        return 1
    except OvercookedPOError as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2
    return _finish(args, study_path, config, result, out, started)


def _finish(args, study_path: Path, config: SweepConfig, result, out: Path,
            started: float) -> int:
    from .report import terminal_summary, write_figures, write_report
    from .stats import summarize

    csv_path = write_csv(result.rows, out / "scores.csv")
    written = [csv_path]
    parquet = write_parquet(result.rows, out / "scores.parquet")
    if parquet is not None:
        written.append(parquet)
    if not result.rows:
        print(f"{PROG}: error: no SA answer could be scored", file=sys.stderr)
        for p in result.problems:
            print(f"  {p}", file=sys.stderr)
        return 2
    summary = summarize(result.rows, args.seed)
    figures = write_figures(summary, out)
    scored = sum(t.ok for t in result.tasks)
    resumed = sum(t.resumed for t in result.tasks)
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg()) if hasattr(os, "getloadavg") else "?"
    timing = (f"Scored {scored} of {len(result.tasks)} participant-rounds ({resumed} resumed "
              f"from {str(out / 'parts')!r}) in {result.seconds:.1f} s "
              f"({time.perf_counter() - started:.1f} s in all) with {args.workers} worker(s) "
              f"on {_cores()} cores; load average {load} (1, 5, 15 min).")
    report = write_report(summary, out, figures, study=str(study_path),
                          settings=config.describe(), problems=result.problems,
                          usage=result.usage, timing=timing)
    written += [*figures, report]
    print(terminal_summary(summary, result.problems, result.usage, timing))
    print("\nWrote " + ", ".join(str(p) for p in written))
    return 0
