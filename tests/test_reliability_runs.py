"""Run folders of the compiled trainer (``baselines.jax_ppo``) and of the RL baselines script
(``scripts/rl_baselines.py``): one process at a time, and a run cut off while writing never
passes for a finished one."""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from overcooked_po.core import OvercookedPOError

jax = pytest.importorskip("jax")
pytest.importorskip("flax")
pytest.importorskip("optax")

from baselines import jax_ppo  # noqa: E402
from baselines.jax_ppo import Config, Trainer  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def _script():
    spec = importlib.util.spec_from_file_location("rl_baselines_runs",
                                                  ROOT / "scripts" / "rl_baselines.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.fixture()
def holder(tmp_path):
    """A process holding the output lock of ``tmp_path / "run"`` until its stdin closes."""
    folder = tmp_path / "run"
    folder.mkdir()
    proc = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
        import sys
        from overcooked_po.evaluation.output import OutputLock
        OutputLock({str(folder)!r}).acquire()
        print("held", flush=True)
        sys.stdin.read()""")], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline() == "held\n"
        yield folder, proc
    finally:
        proc.kill()
        proc.wait(10)


def _release(proc) -> None:
    proc.stdin.close()
    assert proc.wait(10) == 0


def test_a_trainer_on_a_folder_in_use_stops_before_training(holder, capsys):
    """A second trainer on a folder another process trains into stops at once (exit 2),
    naming the folder and the holder's PID, and writes nothing there."""
    run, proc = holder
    with pytest.raises(SystemExit) as stop:
        jax_ppo.main(["--out", str(run), "--steps", "512", "--num-envs", "4",
                      "--num-steps", "16", "--num-minibatches", "2"])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert f"{str(run)!r} is in use by another run (PID {proc.pid})" in err
    assert "choose another --out" in err and "--wait-for-lock" not in err
    assert [p.name for p in run.iterdir()] == [".lock"]  # the holder's, nothing else


def test_a_second_regeneration_stops_naming_the_first(holder, capsys):
    """Two regenerations of the RL tables on one runs folder: the second stops before any
    work, with the first's PID and what to do."""
    runs, proc = holder
    out = runs.parent / "page.md"
    with pytest.raises(SystemExit) as stop:
        _script().main(["--runs", str(runs), "--out", str(out), "--only", "po"])
    assert stop.value.code == 2
    err = capsys.readouterr().err
    assert f"{str(runs)!r} is in use by another run (PID {proc.pid})" in err
    assert "choose another --runs and --out, or pass --wait-for-lock" in err
    assert not out.exists()


def test_a_second_regeneration_of_one_page_stops_even_with_other_runs(holder, capsys):
    """Two regenerations writing one page (its figures and results file share a folder) on
    different runs folders: the second stops before any work, naming the page's folder."""
    figures, proc = holder
    with pytest.raises(SystemExit) as stop:
        _script().main(["--runs", str(figures.parent / "other_runs"), "--out",
                        str(figures.parent / f"{figures.name}.md"), "--only", "po"])
    assert stop.value.code == 2
    assert f"{str(figures)!r} is in use by another run (PID {proc.pid})" in capsys.readouterr().err
    assert [p.name for p in figures.iterdir()] == [".lock"]


@pytest.mark.slow
def test_a_regeneration_told_to_wait_runs_once_the_first_ends(holder, tmp_path):
    """With ``--wait-for-lock`` the second regeneration says whom it waits for and goes on
    when the first ends (here with nothing to train: ``--train-only`` of no kitchen's
    missing runs, ``--no-train``)."""
    runs, proc = holder
    waiter = subprocess.Popen(
        [sys.executable, str(ROOT / "scripts" / "rl_baselines.py"), "--runs", str(runs),
         "--out", str(tmp_path / "page.md"), "--only", "po", "--po-kitchens", "cramped_room",
         "--no-train", "--train-only", "--wait-for-lock"], stderr=subprocess.PIPE, text=True)
    try:
        line = waiter.stderr.readline()
        assert f"waiting for the run holding {str(runs)!r} (PID {proc.pid})" in line
        assert waiter.poll() is None
        _release(proc)
        assert waiter.wait(120) == 0, waiter.stderr.read()
    finally:
        waiter.kill()


def _rows(n: int = 2) -> list[dict]:
    return [{"steps": 512.0 * (u + 1), "episodes": 1.0, "return": 20.0 * u, "length": 400.0,
             "shaping": 1.0 - u / n, "loss": 0.1, "policy_loss": 0.0, "value_loss": 0.1,
             "entropy": 1.0, "seconds": 1.0 + u} for u in range(n)]


def test_a_run_cut_off_while_writing_is_never_taken_for_a_finished_one(tmp_path, monkeypatch):
    """Retraining a folder that holds a finished run and dying while writing (a full disk
    here) leaves no run there, not the new settings beside the old weights: loading it says
    so by name, and the baselines script trains it again rather than reuse it."""
    rl = _script()
    old = Config(num_envs=2, num_minibatches=2, seed=0)
    params = Trainer(old).init_params(jax.random.key(0))
    jax_ppo.write_run(tmp_path / "s0", old, params, _rows(), {"steps": 1024, "seed": 0})
    assert rl._train(old, tmp_path, [0], train=False) == [{"steps": 1024, "seed": 0}]
    assert jax_ppo.load_run(tmp_path / "s0")[0].cfg == old

    def full_disk(path, params):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(jax_ppo, "save_params", full_disk)
    new = dataclasses.replace(old, view="D4", obs_type="grid")
    with pytest.raises(OSError, match="No space left"):
        jax_ppo.write_run(tmp_path / "s0", new, params, _rows(), {"steps": 2048, "seed": 0})
    assert not (tmp_path / "s0" / "config.json").exists()
    assert rl._train(new, tmp_path, [0], train=False) is None
    assert rl._train(old, tmp_path, [0], train=False) is None
    with pytest.raises(OvercookedPOError, match="holds no finished run: it has no config.json"):
        jax_ppo.load_run(tmp_path / "s0")


def test_a_run_config_that_is_not_one_is_refused_by_name(tmp_path):
    """Loading the run, or a regeneration meeting it among its cached runs, names the file
    and its unknown settings instead of retraining over it or failing with a traceback."""
    (tmp_path / "config.json").write_text(json.dumps({"layout": "cramped_room", "lr2": 1}))
    with pytest.raises(OvercookedPOError, match=r"unknown settings \['lr2'\]; valid: \["):
        jax_ppo.load_run(tmp_path)
    (tmp_path / "s0").mkdir()
    (tmp_path / "config.json").replace(tmp_path / "s0" / "config.json")
    (tmp_path / "s0" / "params.msgpack").write_bytes(b"")
    with pytest.raises(OvercookedPOError, match=r"s0/config.json' is not a run's config"):
        _script()._train(Config(seed=0), tmp_path, [0], train=False)
    (tmp_path / "s0" / "config.json").replace(tmp_path / "config.json")
    (tmp_path / "config.json").write_text("{not json")
    with pytest.raises(OvercookedPOError, match="config.json"):
        jax_ppo.load_run(tmp_path)
    (tmp_path / "config.json").write_text("[1, 2]")
    with pytest.raises(OvercookedPOError, match=r"not a run's config: unknown settings \[1, 2\]"):
        jax_ppo.load_run(tmp_path)
