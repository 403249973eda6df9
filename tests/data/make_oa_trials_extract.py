"""Cut tests/data/oa_trials_extract_{train,test}.pickle.gz from Overcooked-AI's 2019 trials.

Run from the repository root with the two pickles of ``overcooked-ai==1.1.0``
(``overcooked_ai_py/data/human_data/``):

    python tests/data/make_oa_trials_extract.py \\
        /path/to/human_data/clean_train_trials.pickle /path/to/human_data/clean_test_trials.pickle

For each of the five layouts it keeps the first ``TRAIN_TICKS`` rows of the first training
trial and the whole first test trial (lowest ``workerid_num``), every column unchanged, and
writes them as a pickled DataFrame of the same form as the originals (the same pandas and
numpy globals, the same BlockManager state), gzip-compressed. pandas is not needed: the
columns come from ``overcooked_po.data.overcooked_ai_trials.read_table`` and the pickle is
written with stand-ins that carry the pandas names.
"""

from __future__ import annotations

import copyreg
import gzip
import pickle
import sys
import types
from pathlib import Path

import numpy as np

from overcooked_po.data.overcooked_ai_trials import KITCHENS, read_table

TRAIN_TICKS = 300
HERE = Path(__file__).resolve().parent


class _Frame:
    def __init__(self, state: dict) -> None:
        self.state = state

    def __reduce_ex__(self, protocol: int):
        return copyreg.__newobj__, (_Frame,), self.state


class _Manager:
    def __init__(self, state: tuple) -> None:
        self.state = state

    def __reduce_ex__(self, protocol: int):
        return copyreg.__newobj__, (_Manager,), self.state


class _Index:
    def __init__(self, cls: object, data: np.ndarray) -> None:
        self.cls = cls
        self.data = data

    def __reduce_ex__(self, protocol: int):
        return _new_index, (self.cls, {"data": self.data, "name": None})


def _new_index(cls, d):  # pragma: no cover - only its pickled name is used
    raise AssertionError


class _IndexClass:
    pass


class _Int64IndexClass:
    pass


NAMES = {
    _Frame: ("pandas.core.frame", "DataFrame"),
    _Manager: ("pandas.core.internals.managers", "BlockManager"),
    _new_index: ("pandas.core.indexes.base", "_new_Index"),
    _IndexClass: ("pandas.core.indexes.base", "Index"),
    _Int64IndexClass: ("pandas.core.indexes.numeric", "Int64Index"),
}


class _Pickler(pickle._Pickler):
    """Writes the stand-ins under their pandas names."""

    def save_global(self, obj, name=None):
        if obj in NAMES:
            module, qualname = NAMES[obj]
            self.save(module)
            self.save(qualname)
            self.write(pickle.STACK_GLOBAL)
            self.memoize(obj)
            return
        super().save_global(obj, name)

    dispatch = pickle._Pickler.dispatch.copy()
    dispatch[types.FunctionType] = save_global


def frame(columns: dict[str, np.ndarray], index: np.ndarray) -> _Frame:
    """The DataFrame pickle state of pandas 0.2x: one 2-d block per dtype."""
    names = list(columns)
    by_dtype: dict[str, list[int]] = {}
    for i, n in enumerate(names):
        by_dtype.setdefault(columns[n].dtype.str, []).append(i)
    blocks = [{"values": np.stack([columns[names[i]] for i in locs]),
               "mgr_locs": np.array(locs, dtype=np.int64)} for locs in by_dtype.values()]
    axes = [_Index(_IndexClass, np.array(names, dtype=object)),
            _Index(_Int64IndexClass, index.astype(np.int64))]
    state = ([], [b["values"] for b in blocks], [], {"0.14.1": {"axes": axes, "blocks": blocks}})
    return _Frame({"_data": _Manager(state), "_typ": "dataframe", "_metadata": []})


def cut(path: Path, ticks: int | None) -> tuple[dict[str, np.ndarray], np.ndarray]:
    table = read_table(path)
    keep = []
    for name in KITCHENS:
        mask = table["layout_name"] == name
        worker = int(table["workerid_num"][mask].min())
        rows = np.flatnonzero(mask & (table["workerid_num"] == worker))
        rows = rows[np.argsort(table["cur_gameloop"][rows], kind="stable")]
        keep.append(rows if ticks is None else rows[:ticks])
    rows = np.concatenate(keep)
    return {k: v[rows] for k, v in table.items()}, rows


def write(columns: dict[str, np.ndarray], rows: np.ndarray, out: Path) -> None:
    with open(out, "wb") as raw, gzip.GzipFile(filename="", mode="wb", fileobj=raw,
                                               mtime=0, compresslevel=9) as f:
        _Pickler(f, protocol=4).dump(frame(columns, rows))
    print(f"wrote {out} ({out.stat().st_size} bytes, {len(rows)} rows)")


def main(argv: list[str]) -> None:
    train, test = map(Path, argv)
    write(*cut(train, TRAIN_TICKS), HERE / "oa_trials_extract_train.pickle.gz")
    write(*cut(test, None), HERE / "oa_trials_extract_test.pickle.gz")


if __name__ == "__main__":
    main(sys.argv[1:])
