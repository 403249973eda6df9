"""scripts/rl_baselines.py: the partial-observability table's comparisons, on hand-built
returns."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

pytest.importorskip("jax")
pytest.importorskip("flax")

ROOT = Path(__file__).resolve().parents[1]


def _script():
    spec = importlib.util.spec_from_file_location("rl_baselines", ROOT / "scripts" /
                                                  "rl_baselines.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["rl_baselines"] = module
    spec.loader.exec_module(module)
    return module


def test_po_tests_name_only_the_differences_that_survive_holm():
    rl = _script()
    same = [10.0, 12.0, 11.0]
    po = {(v, m, p): {"self_play": list(same)} for v in ("full", "V3") for m in ("paper",)
          for p in ("ff", "ff-belief")}
    po["V3", "paper", "ff"] = {"self_play": [0.0, 0.5, 1.0]}  # V3 costs the feed-forward policy
    lines = rl.po_tests(po)
    views, policies, caveat = lines
    # Welch's t on (10, 12, 11) against (0, 0.5, 1): p about 0.003, Holm over 2 comparisons
    assert views.startswith("- Views compared (2 comparisons, Welch's t over 3 seeds, Holm): "
                            "V3 vs full, paper, feed-forward (-10.5, Holm p = 0.0")
    assert "feed-forward + belief" not in views  # no difference there: not named
    assert "feed-forward + belief vs feed-forward, V3 paper (+10.5" in policies
    assert "no equivalence is claimed" in caveat
    assert rl._p_below(0.0497) == "0.0497" and rl._p_below(0.027) == "0.027"
    flat = {k: {"self_play": list(same)} for k in po}
    assert "none differs significantly" in rl.po_tests(flat)[0]


def test_views_that_see_the_same_cells_are_named_with_their_identical_rows():
    rl = _script()
    # on cramped_room (5 x 4 cells) D4 and D6 see the same cells from every pose; V3 does not
    assert rl._same_views("cramped_room", ["full", "D6", "D4", "V3"]) == [["D6", "D4"]]
    po = {(v, m, "ff"): {"self_play": [1.0, 2.0]} for v in ("full", "D6", "D4")
          for m in ("paper", "strict")}
    text = rl._same_observations(po)[0]
    assert "the views D6 and D4 see the same cells" in text and "end identical" in text
    po["full", "strict", "ff"] = {"self_play": [3.0, 2.0]}
    assert "yet end differently" in rl._same_observations(po)[0]


def test_ppo_bc_comparison_averages_both_seats_and_names_holm_survivors():
    rl = _script()
    flat = [10.0, 11.0, 12.0]
    cls = {k: {"bc_human": list(flat), "bc_human_seat1": list(flat),
               "ppo_bc": {"bc_human": list(flat), "bc_human_seat1": list(flat)}}
           for k in ("cramped_room", "coordination_ring")}
    # PPO_BC well ahead on cramped_room in both seats; on coordination_ring ahead in seat 0
    # only and behind by as much in seat 1, which the mean over both seats cancels
    cls["cramped_room"]["ppo_bc"] = {"bc_human": [30.0, 31.0, 32.0],
                                     "bc_human_seat1": [30.0, 31.0, 32.0]}
    cls["coordination_ring"]["ppo_bc"] = {"bc_human": [40.0, 41.0, 42.0],
                                          "bc_human_seat1": [-20.0, -19.0, -18.0]}
    first, caveat = rl.beside_bc(cls)
    # Welch's t on (30, 31, 32) against (10, 11, 12): p about 1e-4, Holm over 2 kitchens
    assert first.startswith("- Beside `bc-human` (both seats), PPO_BC against self-play PPO "
                            "(2 kitchens, Welch's t over seeds, Holm): higher on cramped_room "
                            "(+20.0, Holm p = 0.")
    assert "coordination_ring" not in first and "lower on" not in first
    assert "training partner" in caveat
    cls["cramped_room"]["ppo_bc"] = {"bc_human": [0.0, 0.5, 1.0],
                                     "bc_human_seat1": [0.0, 0.5, 1.0]}
    assert "higher on none, lower on cramped_room (-10.5" in rl.beside_bc(cls)[0]
    # the same comparison beside the held-out proxy reads the proxy's returns
    for r in cls.values():
        r["proxy"], r["proxy_seat1"] = r.pop("bc_human"), r.pop("bc_human_seat1")
        b = r["ppo_bc"]
        b["proxy"], b["proxy_seat1"] = b.pop("bc_human"), b.pop("bc_human_seat1")
    first, caveat = rl.beside_bc(cls, "proxy")
    assert first.startswith("- Beside the held-out human proxy (both seats)")
    assert "lower on cramped_room (-10.5" in first and "no equivalence test" in caveat


def test_po_cells_count_the_seeds_that_cook():
    rl = _script()
    # half a soup per episode counts as cooking: 10 points on a classic kitchen (a soup is
    # 20), 0.5 in the study's (a soup is 1)
    assert rl._cooks([0.0, 9.9, 10.0, 95.0], "cramped_room").endswith("(2/4)")
    assert rl._cooks([0.0, 9.9, 10.0, 95.0], "cramped_room").startswith("28.7 ± ")
    assert rl._cooks([0.0, 0.49, 0.5, 2.5], "RSMM3").endswith("(2/4)")


def test_study_kitchen_cells_train_under_the_study_rules():
    """The study kitchen's table trains on its own rules (no 2019 override) and 930-tick
    rounds, and the page names the study kitchens left untrained."""
    rl = _script()
    seen = []
    rl._train = lambda cfg, folder, seeds, train=True: seen.append(cfg) or [
        {"final_return": 1.0, "steps_per_second": 1.0, "seed": s} for s in seeds]
    args = rl.argparse.Namespace(po_steps=1000, full=False, views=list(rl.PO_VIEWS),
                                 models=list(rl.PO_MODELS), policies=list(rl.POLICY_NAMES),
                                 num_envs=8, num_steps=16, shaping_steps=None,
                                 no_train=False, train_only=False, runs=Path("unused"))
    po = rl.partial_observability(args, [0], "RSMM3")
    assert seen and all(not cfg.old_dynamics and cfg.horizon is None for cfg in seen)
    assert rl.jax_ppo.make_env(seen[0]).horizon == 930
    section = "\n".join(rl._po_section(po, "RSMM3", args))
    assert "(RSMM3, study rules)" in section and "half a soup per episode, 0.5 points" in section
    assert "at most 5 soups, 5 points a round" in section  # its stock: 15 ingredients
    assert rl.ceiling("cramped_room") == ""  # dispensers never run out
    assert [cfg.layout for cfg in seen] == ["RSMM3"] * len(rl.PO_MORE["RSMM3"]["cells"])
