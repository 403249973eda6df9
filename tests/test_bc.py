"""The ``bc-human`` partner: its shipped checkpoints, the policy, the batched partner and the
training command (``baselines.bc``).

The validation test reads ``tests/data/oa_trials_extract_test.pickle.gz``: one whole test
trial per kitchen cut from Overcooked-AI's ``clean_test_trials.pickle``
(``tests/data/make_oa_trials_extract.py``); the checkpoints never saw the test trials.
"""

from __future__ import annotations

import io
import json
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import agents
from agents.bc import (
    BCBatchPartner,
    BCPolicy,
    checkpoint_path,
    kitchens,
    load_net,
    seen_features,
)
from overcooked_po.compat.overcooked_ai import load_layout
from overcooked_po.core.errors import CheckpointError, ObservationError, RegistryError
from overcooked_po.data.overcooked_ai_trials import KITCHENS, load_trials
from overcooked_po.vector.engine import VectorEngine
from overcooked_po.vector.partners import PolicyPartner, make_partner
from overcooked_po.visibility import visible_mask

DATA = Path(__file__).parent / "data"
TEST = DATA / "oa_trials_extract_test.pickle.gz"
TRAIN = DATA / "oa_trials_extract_train.pickle.gz"


def test_a_checkpoint_for_every_classic_kitchen_small_and_plain_arrays():
    assert kitchens() == sorted(KITCHENS.values())
    for kitchen in kitchens():
        path = checkpoint_path(kitchen)
        assert path.stat().st_size < 200_000
        with np.load(path, allow_pickle=False) as data:  # no pickled objects inside
            assert sorted(data.files) == ["W0", "W1", "W2", "b0", "b1", "b2", "meta"]
        net = load_net(path)
        assert net.kitchen == kitchen and net.n_features == 96
        assert net.meta["views"] == ["full", "D4", "V3"]


def test_a_checkpoint_that_would_unpickle_or_is_corrupt_is_refused(tmp_path):
    marker = tmp_path / "marker"

    class Payload:
        def __reduce__(self):
            return exec, (f"open({str(marker)!r}, 'w').write('ran')",)

    good = dict(np.load(checkpoint_path("cramped_room"), allow_pickle=False))
    evil = tmp_path / "evil.npz"
    np.savez(evil, **{**good, "meta": np.array([Payload()], dtype=object)})
    with pytest.raises(CheckpointError, match="evil.npz"):
        load_net(evil)
    assert not marker.exists()
    cut = tmp_path / "cut.npz"
    cut.write_bytes(checkpoint_path("cramped_room").read_bytes()[:500])
    with pytest.raises(CheckpointError, match="cut.npz.*cannot be read"):
        load_net(cut)
    short = tmp_path / "short.npz"
    np.savez(short, **{k: v for k, v in good.items() if k != "W2"})
    with pytest.raises(CheckpointError, match=r"lacks \['W2'\]"):
        load_net(short)
    wrong = tmp_path / "wrong.npz"
    np.savez(wrong, **{**good, "W1": good["W1"][:10]})
    with pytest.raises(CheckpointError, match="not a finite 3-layer MLP"):
        load_net(wrong)
    with zipfile.ZipFile(tmp_path / "pickled.npz", "w") as z:  # an .npy holding a pickle
        buf = io.BytesIO()
        np.save(buf, np.array([Payload()], dtype=object), allow_pickle=True)
        z.writestr("W0.npy", buf.getvalue())
    with pytest.raises(CheckpointError, match="pickled.npz"):
        load_net(tmp_path / "pickled.npz")
    assert not marker.exists()


def test_make_policy_by_kitchen_and_unknown_kitchens():
    policy = agents.make_policy("bc-human", layout="cramped_room")
    assert isinstance(policy, BCPolicy) and policy.kitchen == "cramped_room"
    with pytest.raises(RegistryError, match=r"'RSMM3'.*cramped_room"):
        agents.make_policy("bc-human", layout="RSMM3")
    with pytest.raises(RegistryError, match="needs layout="):
        agents.make_policy("bc-human")
    with pytest.raises(RegistryError, match="'RSMM3'"):
        make_partner("bc-human", layout="RSMM3")


def _play(partner_view: str, steps: int = 150) -> list[int]:
    """The partner's actions beside a random learner in the gym env."""
    layout = load_layout("cramped_room", old_dynamics=True, horizon=steps)
    env = gym.make("OvercookedPO-v0", layout=layout, view="full", partner="bc-human",
                   partner_view=partner_view, partner_kwargs={"layout": "cramped_room"})
    env.reset(seed=3)
    rng = np.random.default_rng(0)
    actions = []
    for _ in range(steps):
        *_, term, trunc, info = env.step(int(rng.integers(6)))
        actions.append(info["partner_action"])
        if term or trunc:
            break
    return actions


@pytest.mark.parametrize("view", ["full", "D4"])
def test_bc_human_partners_the_gym_env_legally_under_any_view(view):
    actions = _play(view)
    assert all(0 <= a < 6 for a in actions)
    counts = np.bincount(actions, minlength=6)
    assert counts[4] < len(actions) and (counts[:4] > 0).sum() >= 3  # it moves, not only STAY


def test_under_a_limited_view_it_acts_on_what_it_sees():
    trial = load_trials(TEST, ["cramped_room"])[0]
    layout, policy = trial.layout, BCPolicy("cramped_room", deterministic=True)
    differ = 0
    for state in trial.states[::10]:
        p = state.players[1]
        mask = visible_mask("D4", p.position, p.orientation, (layout.height, layout.width))
        full = policy.probs({"layout": layout, "state": state, "agent_index": 1})
        seen = policy.probs({"layout": layout, "state": state, "agent_index": 1,
                             "visible_mask": mask})
        expected = policy.net.probs(seen_features(layout, state, 1, mask)[None])[0]
        np.testing.assert_allclose(seen, expected)
        differ += not np.allclose(full, seen)
    assert differ > 0  # objects out of view change its choice
    with pytest.raises(ObservationError, match="trained on 'coordination_ring', not on 'cramped"):
        BCPolicy("coordination_ring").act(None, {"layout": layout, "state": trial.states[0]})


def test_two_bc_humans_cook_together_in_the_old_dynamics():
    # the 2019 players' pairs delivered about 18 soups in 1200 ticks of cramped_room; two
    # clones sampling their actions must still deliver some in 400 ticks
    layout = load_layout("cramped_room", old_dynamics=True, horizon=400)
    engine = VectorEngine(layout, 16, views="full")
    a, b = BCBatchPartner(), BCBatchPartner()
    a.reset(0, 16)
    b.reset(1, 16)
    soups = np.zeros(16)
    for _ in range(400):
        result = engine.step(np.stack([a.act_batch(None, engine, 0),
                                       b.act_batch(None, engine, 1)], axis=1))
        soups += result.sparse.sum(axis=1) / 20
    assert soups.mean() >= 1.0


@pytest.mark.slow
def test_validation_on_the_extract_beats_state_blind_guessing():
    # The players STAY in half to two thirds of the ticks, and a net fitted to the
    # cross-entropy answers STAY less often than "always STAY" does, so raw accuracy is no
    # floor (it stays within a few points of the STAY rate). The floors: on the ticks where the
    # player moved or interacted, the net's most probable action other than STAY is the one
    # taken at least twice as often as the most frequent such action (the best guess blind to
    # the state); over the five kitchens its cross-entropy is 15% below that of the test
    # trials' own action frequencies (the best state-blind distribution, fitted to the labels).
    from baselines.bc import metrics, read_games, samples

    games = read_games(TEST)
    ce, blind = [], []
    for kitchen in kitchens():
        x, y = samples([g for g in games if g.layout.name == kitchen])
        m = metrics(load_net(checkpoint_path(kitchen)), x, y)
        freq = np.bincount(y, minlength=6) / len(y)
        moves = np.bincount(y[y != 4], minlength=6)
        assert m["move_accuracy"] >= 2 * moves.max() / moves.sum(), (kitchen, m)
        assert m["accuracy"] >= freq.max() - 0.05, (kitchen, m)
        ce.append(m["cross_entropy"])
        blind.append(float(-np.log(freq[y]).mean()))
    assert np.mean(ce) <= 0.85 * np.mean(blind), (ce, blind)


def test_the_batched_partner_equals_the_single_policy_action_for_action():
    layout = load_layout("cramped_room", old_dynamics=True, horizon=60)
    n = 6
    engine = VectorEngine(layout, n, views={"agent_0": "full", "agent_1": "D4"})
    batch, single = BCBatchPartner(), PolicyPartner("bc-human", layout="cramped_room")
    batch.reset(11, n)
    single.reset(11, n)
    rng = np.random.default_rng(5)
    for t in range(60):
        mine = batch.act_batch(None, engine, 1)
        assert np.array_equal(mine, single.act_batch(None, engine, 1)), t
        engine.step(np.stack([rng.integers(0, 6, n), mine], axis=1))
        if t == 30:  # a restart draws the same fresh generators
            batch.reset_games(np.array([1, 4]))
            single.reset_games(np.array([1, 4]))
    deterministic = BCBatchPartner(deterministic=True, layout="cramped_room")
    greedy = [BCPolicy("cramped_room", deterministic=True) for _ in range(n)]
    acts = deterministic.act_batch(None, engine, 0)
    for g in range(n):
        info = {"layout": layout, "state": engine.get_state(g), "agent_index": 0}
        assert acts[g] == greedy[g].act(None, info)


def test_the_vector_env_takes_bc_human_as_partner():
    from overcooked_po.vector import OvercookedPOVectorEnv

    layout = load_layout("cramped_room", old_dynamics=True, horizon=50)
    env = OvercookedPOVectorEnv(4, layout=layout, partner="bc-human", obs_type="features")
    env.reset(seed=0)
    seen = []
    for _ in range(50):
        *_, infos = env.step(np.full(4, 4))
        seen.append(infos["partner_action"])
    assert np.concatenate(seen).max() < 6 and len(set(np.concatenate(seen).tolist())) > 2


@pytest.mark.slow
def test_training_command_is_seeded_and_writes_a_playable_checkpoint(tmp_path, capsys):
    from baselines.bc import main

    argv = ["--trials", str(TRAIN), "--test-trials", str(TEST), "--kitchens", "random0",
            "--epochs", "1", "--views", "full,V3", "--no-progress"]
    assert main([*argv, "--out", str(tmp_path / "a")]) == 0
    assert "forced_coordination: test accuracy" in capsys.readouterr().out
    assert main([*argv, "--out", str(tmp_path / "b")]) == 0
    a = tmp_path / "a" / "bc_human_forced_coordination.npz"
    b = tmp_path / "b" / "bc_human_forced_coordination.npz"
    with np.load(a) as x, np.load(b) as y:
        for k in x.files:
            assert np.array_equal(x[k], y[k]), k
        meta = json.loads(str(x["meta"]))
    assert meta["kitchen"] == "forced_coordination" and meta["train_games"] == 1
    assert set(meta["validation"]) == {"full", "V3"}
    policy = BCPolicy(path=a)
    trial = load_trials(TEST, ["random0"])[0]
    assert 0 <= policy.act(None, {"layout": trial.layout, "state": trial.states[0]}) < 6
    assert main([*argv, "--out", str(tmp_path / "c"), "--trials",
                 str(tmp_path / "missing.pickle")]) == 2
    assert "missing.pickle" in capsys.readouterr().err



@pytest.mark.parametrize("kitchen", kitchens())
def test_held_out_proxies_were_cloned_from_the_other_human_games(kitchen):
    """Each kitchen's held-out human proxy (``checkpoint_path(..., held_out=True)``) was
    trained on the trials ``bc-human`` was only validated on, and the other way round, so
    a policy trained beside ``bc-human`` meets in it a partner it never trained with."""
    net, proxy = load_net(checkpoint_path(kitchen)), load_net(checkpoint_path(kitchen, True))
    assert proxy.kitchen == net.kitchen == kitchen
    assert "--trials clean_train_trials.pickle --test-trials clean_test_trials" in \
        net.meta["command"]
    assert "--trials clean_test_trials.pickle --test-trials clean_train_trials" in \
        proxy.meta["command"]
    assert proxy.meta["train_action_counts"] == net.meta["test_action_counts"]
    assert not np.allclose(net.weights[0][0], proxy.weights[0][0])
    readme = " ".join((checkpoint_path(kitchen, True).parents[1] / "README.md").read_text().split())
    assert f"{kitchen} {proxy.meta['validation']['full']['accuracy']:.3f}" in readme
    engine = VectorEngine(load_layout(kitchen, old_dynamics=True), 4)
    actions = BCBatchPartner(seed=0, path=checkpoint_path(kitchen, True)).act_batch(
        None, engine, 1)
    assert actions.shape == (4,) and ((actions >= 0) & (actions < 6)).all()
