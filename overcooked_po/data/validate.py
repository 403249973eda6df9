"""Check episode files against the format: the JSON Schema, the record order, and a replay.

Command line: ``python -m overcooked_po.data.validate PATH...`` (files or folders, searched
recursively for ``*.jsonl`` / ``*.jsonl.gz``) prints one line per problem and exits with 0
when no file has errors (warnings allowed), 1 otherwise, 2 for a path that does not exist.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Callable, Sequence
from functools import cache
from pathlib import Path
from typing import Any

from .episode import DataError, Problem, _parse
from .study import episode_files

SCHEMA_PATH = Path(__file__).resolve().parent / "schema" / "episode.schema.json"


@cache
def load_schema() -> dict[str, Any]:
    """The episode record JSON Schema (draft 2020-12)."""
    return json.loads(SCHEMA_PATH.read_text())


@cache
def _schema_check() -> Callable[[dict[str, Any]], str | None] | None:
    """A per-record check by the JSON Schema, or None when ``jsonschema`` is not installed.

    Each record is checked against the ``$defs`` entry of its type, which is what the schema's
    ``if``/``then`` rules select, and gives the clearest message."""
    try:
        import jsonschema
    except ImportError:
        return None
    schema = load_schema()
    validators = {
        kind: jsonschema.Draft202012Validator({"$defs": schema["$defs"], "$ref": f"#/$defs/{kind}"})
        for kind in schema["properties"]["type"]["enum"]
    }

    def check(record: dict[str, Any]) -> str | None:
        validator = validators[record["type"]]
        if validator.is_valid(record):
            return None
        error = jsonschema.exceptions.best_match(validator.iter_errors(record))
        where = "/".join(str(p) for p in error.absolute_path)
        return f"{record.get('type')} record{' at ' + where if where else ''}: {error.message}"

    return check


def validate_file(path: str | os.PathLike, replay: bool = True) -> list[Problem]:
    """Every problem of one episode file (empty when it is sound).

    Checks each record against the JSON Schema (when ``jsonschema`` is installed; else the
    built-in checks of required keys and types only), the order of the records, and with
    ``replay`` that replaying the actions through the engine reproduces every stored state,
    the events and the score.
    """
    try:
        episode, problems = _parse(Path(path), collect=True, check=_schema_check())
    except DataError as e:
        return [e.problem]
    if episode is not None and replay:
        try:
            problems.extend(episode.verify())
        except DataError as e:
            problems.append(e.problem)
    return problems


def main(argv: Sequence[str] | None = None) -> int:
    """The command line (see the module docstring); returns the exit status."""
    parser = argparse.ArgumentParser(
        prog="python -m overcooked_po.data.validate",
        description="Check overcooked_po episode files (JSON Lines, optionally gzip).",
    )
    parser.add_argument("paths", nargs="+", help="episode files or folders of them")
    parser.add_argument("--no-replay", action="store_true",
                        help="skip replaying the actions through the engine")
    parser.add_argument("-q", "--quiet", action="store_true", help="print errors only")
    args = parser.parse_args(argv)
    files: list[Path] = []
    for p in map(Path, args.paths):
        if not p.exists():
            print(f"{p}: no such file or folder", file=sys.stderr)
            return 2
        files.extend(episode_files(p) if p.is_dir() else [p])
    if not files:
        print(f"no episode files (*.jsonl, *.jsonl.gz) in {', '.join(args.paths)}",
              file=sys.stderr)
        return 2
    if _schema_check() is None:
        print("jsonschema is not installed: checking required keys and types only "
              "(pip install jsonschema)", file=sys.stderr)
    bad = warned = 0
    for file in files:
        problems = validate_file(file, replay=not args.no_replay)
        errors = [p for p in problems if p.severity == "error"]
        bad += bool(errors)
        warned += bool(problems) and not errors
        for problem in errors if args.quiet else problems:
            print(problem)
    print(f"{len(files)} file(s) checked: {len(files) - bad} usable ({warned} with warnings), "
          f"{bad} with errors")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
