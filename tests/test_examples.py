"""Every script in examples/ runs, briefly, in its own process and does what it says."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"

#: script -> a short run of it: (arguments, files it must write, text its output must contain,
#: modules it needs beyond the core dependencies)
RUNS = {
    "random_rollout.py": (["--layout", "cramped_room", "--seed", "1"], [],
                          "cramped_room: 400 ticks", []),
    "manual_control.py": (
        ["--headless-steps", "5", "--png", "frame.png", "--partner", "random"],
        ["frame.png"],
        "5 ticks",
        [],
    ),
    "rllib_ppo.py": (["--iterations", "1"], [], "iteration 1:", ["ray"]),
    "custom_model.py": (
        ["--robot-views", "O9", "--workers", "1", "--out", "out"],
        [],
        "forgetful-lp",
        ["matplotlib"],
    ),
}
#: Runs that take minutes; test_rllib_env_steps covers rllib_ppo.py's env quickly.
SLOW = {"rllib_ppo.py"}


def run_example(script: str, args: list[str], cwd: Path, timeout: float = 120) -> str:
    env = {
        **os.environ,
        "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]),
        "MPLBACKEND": "Agg",
        "SDL_VIDEODRIVER": "dummy",
    }
    done = subprocess.run(
        [sys.executable, str(EXAMPLES / script), *args],
        cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout,
    )
    assert done.returncode == 0, f"{script} failed:\n{done.stdout}\n{done.stderr}"
    return done.stdout


def test_every_example_has_a_smoke_test():
    assert {p.name for p in EXAMPLES.glob("*.py")} == set(RUNS) | {"belief_demo.py"}


@pytest.mark.parametrize(
    "script", [pytest.param(s, marks=pytest.mark.slow) if s in SLOW else s for s in sorted(RUNS)]
)
def test_example_runs(script, tmp_path):
    args, files, expected, needs = RUNS[script]
    for module in needs:
        pytest.importorskip(module)
    out = run_example(script, args, tmp_path, timeout=600 if script in SLOW else 120)
    assert expected in out
    for name in files:
        assert (tmp_path / name).read_bytes().startswith(PNG_SIGNATURE)


def test_belief_demo_png_strip_and_gif(tmp_path):
    pytest.importorskip("matplotlib")
    from PIL import Image

    out = run_example(
        "belief_demo.py",
        ["--ticks", "30", "--frames", "2", "--robot-view", "V3", "--out", "strip.png"],
        tmp_path,
    )
    assert "2 frame(s) written" in out
    assert (tmp_path / "strip.png").read_bytes().startswith(PNG_SIGNATURE)
    out = run_example(
        "belief_demo.py",
        ["--human", "dishes", "--tracker", "lp", "--ticks", "20", "--frames", "3",
         "--out", "demo.gif"],
        tmp_path,
    )
    assert "human dishes" in out
    with Image.open(tmp_path / "demo.gif") as gif, Image.open(tmp_path / "strip.png") as strip:
        assert gif.format == "GIF" and gif.n_frames == 3
        # The strip stacks one four-panel figure per frame, each the size of a GIF frame.
        assert strip.size == (gif.size[0], 2 * gif.size[1])


def test_rllib_env_steps():
    pytest.importorskip("ray")
    import importlib.util

    spec = importlib.util.spec_from_file_location("rllib_ppo", EXAMPLES / "rllib_ppo.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    env = module.make_env({"layout": "cramped_room", "view": "V3", "shaping": 0.5})
    obs, _ = env.reset(seed=0)
    for _ in range(3):
        assert set(obs) == {"agent_0", "agent_1"}
        assert all(env.observation_space[a].contains(o) for a, o in obs.items())
        obs, rewards, terminated, truncated, _ = env.step(dict.fromkeys(obs, 4))
        assert not terminated["__all__"] and not truncated["__all__"]
