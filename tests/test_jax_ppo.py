"""The compiled PPO trainer (``baselines.jax_ppo``): settings, checkpoints, a short run."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from overcooked_po.core import OvercookedPOError

jax = pytest.importorskip("jax")
pytest.importorskip("flax")
pytest.importorskip("optax")

from baselines import jax_ppo  # noqa: E402
from baselines.jax_ppo import Config, Trainer, load_params, save_params  # noqa: E402


@pytest.mark.parametrize("bad, match", [
    (dict(algo="dqn"), "algo 'dqn'"), (dict(policy="lstm"), "policy 'lstm'"),
    (dict(num_envs=0), "num_envs 0"), (dict(num_envs=3, num_minibatches=4), "divide the 6"),
    (dict(lr=float("nan")), "lr nan"), (dict(shaping_steps=-1), "shaping_steps -1"),
    (dict(belief=True), "belief channels need obs_type 'grid'"),
    (dict(belief="yes", obs_type="grid"), "belief 'yes' must be true or false"),
    (dict(partner="bc"), "partner 'bc' is invalid; valid: self, bc-human"),
    (dict(partner="bc-human", obs_type="grid"), "needs obs_type 'features', got 'grid'"),
    (dict(partner="bc-human", num_envs=6), "divide the 6 learning actors"),
])
def test_config_refuses_bad_settings(bad, match):
    with pytest.raises(OvercookedPOError, match=match):
        Config(**bad)


def test_checkpoint_file_checks(tmp_path):
    """Fast tier, on a small tree: equal after a round trip; a NaN or a wrong shape is refused
    naming the weight."""
    params = {"actor": {"w": np.arange(6.0).reshape(2, 3), "b": np.zeros(3)}}
    path = tmp_path / "p.msgpack"
    save_params(path, params)
    assert np.array_equal(load_params(path, params)["actor"]["w"], params["actor"]["w"])
    save_params(path, {"actor": {"w": np.full((2, 3), np.inf), "b": np.zeros(3)}})
    with pytest.raises(OvercookedPOError, match=r"\['actor'\]\['w'\] is not finite"):
        load_params(path, params)
    save_params(path, {"actor": {"w": np.zeros((3, 3)), "b": np.zeros(3)}})
    with pytest.raises(OvercookedPOError, match=r"\['w'\] has shape \(3, 3\)"):
        load_params(path, params)
    path.write_bytes(b"not msgpack")
    with pytest.raises(OvercookedPOError, match="does not fit"):
        load_params(path, params)


@pytest.mark.slow
def test_checkpoint_round_trip_and_refusals(tmp_path):
    """Parameters come back equal; a non-finite weight or a wrong network is refused by
    name."""
    trainer = Trainer(Config(num_envs=2, num_minibatches=2))
    params = trainer.init_params(jax.random.key(0))
    path = tmp_path / "params.msgpack"
    save_params(path, params)
    back = load_params(path, params)
    for a, b in zip(jax.tree_util.tree_leaves(params), jax.tree_util.tree_leaves(back),
                    strict=True):
        assert np.array_equal(np.asarray(a), np.asarray(b))
    bad = jax.tree_util.tree_map(lambda a: a, params)
    bad["critic"]["params"]["Dense_0"]["bias"] = bad["critic"]["params"]["Dense_0"][
        "bias"].at[0].set(np.nan)
    save_params(path, bad)
    with pytest.raises(OvercookedPOError, match=r"critic.*Dense_0.*bias.*not finite"):
        load_params(path, params)
    wider = Trainer(Config(num_envs=2, num_minibatches=2, hidden=8)).init_params(
        jax.random.key(0))
    save_params(path, wider)
    with pytest.raises(OvercookedPOError, match="shape"):
        load_params(path, params)


def test_boolean_flags_refuse_what_is_not_true_or_false(capsys):
    ap = jax_ppo._parser()
    assert ap.parse_args(["--belief", "true"]).belief is True
    assert ap.parse_args(["--belief", "0"]).belief is False
    with pytest.raises(SystemExit):
        ap.parse_args(["--belief", "maybe"])
    assert "'maybe' is not true or false" in capsys.readouterr().err


def test_command_line_refuses_a_bad_setting_with_its_reason(capsys):
    with pytest.raises(SystemExit) as e:
        jax_ppo.main(["--partner", "bc", "--steps", "10"])
    assert e.value.code == 2
    assert "partner 'bc' is invalid; valid: self, bc-human" in capsys.readouterr().err
    with pytest.raises(SystemExit):  # the kitchen's cooking rules, checked before training
        jax_ppo.main(["--partner", "bc-human", "--steps", "10"])
    assert "--old-dynamics true" in capsys.readouterr().err


@pytest.mark.slow
def test_short_training_run_with_belief_channels(tmp_path):
    """A policy fed its belief channels trains on the JAX env, plays self-play and cross-play
    there, and is refused by name on the numpy engine, whose observations have none."""
    cfg = Config(obs_type="grid", view="V3", observation="strict", belief=True,
                 steps=2 * 8 * 16, num_envs=8, num_steps=16, num_minibatches=2,
                 update_epochs=1, horizon=20)
    summary = jax_ppo.train(cfg, tmp_path, progress=False)
    assert summary["steps"] == 2 * 8 * 16
    trainer, params = jax_ppo.load_run(tmp_path)
    assert trainer.env.obs_shape[0] == trainer.env.inner.obs_shape[0] + 10
    returns = jax_ppo.evaluate(trainer, params, params, episodes=2)
    assert returns.shape == (2,) and np.isfinite(returns).all()
    with pytest.raises(OvercookedPOError, match="belief channels plays on the JAX env only"):
        jax_ppo.evaluate_with_partner(trainer, params, "stay", episodes=1)


@pytest.mark.slow
@pytest.mark.parametrize("algo, policy, obs_type, view", [
    ("ippo", "ff", "features", "full"), ("mappo", "gru", "grid", "D4"),
])
def test_short_training_run(tmp_path, algo, policy, obs_type, view):
    """A few seconds of training write a loadable run folder with a finite learning curve;
    the trained policy plays a cross-play evaluation and beside a scripted partner on the
    numpy engine."""
    cfg = Config(algo=algo, policy=policy, obs_type=obs_type, view=view, steps=3 * 16 * 32,
                 num_envs=16, num_steps=32, num_minibatches=4, update_epochs=2, horizon=40,
                 shaping_steps=1000)
    summary = jax_ppo.train(cfg, tmp_path, progress=False)
    assert summary["steps"] == 3 * 16 * 32 and summary["steps_per_second"] > 0
    rows = list(csv.DictReader(open(tmp_path / "curve.csv")))
    assert len(rows) == 3
    # the shaping factor after 512, 1024, 1536 env steps, annealed to 0 at 1000
    assert [float(r["shaping"]) for r in rows] == pytest.approx([1 - 512 / 1000, 0.0, 0.0])
    assert all(np.isfinite(float(r["loss"])) for r in rows)
    # 40-tick episodes on 16 games: none ends in ticks 1-32, 16 in 33-64 and in 65-96
    assert [int(float(r["episodes"])) for r in rows] == [0, 16, 16]
    assert [float(r["length"]) for r in rows[1:]] == [40.0, 40.0]
    assert json.loads((tmp_path / "config.json").read_text())["algo"] == algo
    trainer, params = jax_ppo.load_run(tmp_path)
    returns = jax_ppo.evaluate(trainer, params, trainer.init_params(jax.random.key(1)),
                               episodes=4)
    assert returns.shape == (4,) and np.isfinite(returns).all()
    beside = jax_ppo.evaluate_with_partner(trainer, params, "batched-greedy", episodes=3)
    assert beside.shape == (3,) and (beside >= 0).all()
    assert (tmp_path / "curve.png").stat().st_size > 0


@pytest.mark.slow
@pytest.mark.parametrize("policy", ["ff", "gru"])
def test_seeds_train_together_and_differ(tmp_path, policy):
    """Two seeds in one run (vmapped; a GRU's, like grid observations', one after another):
    one folder each, different weights, the same steps."""
    cfg = Config(steps=2 * 8 * 16, num_envs=8, num_steps=16, num_minibatches=2,
                 update_epochs=1, horizon=20, policy=policy)
    summary = jax_ppo.train(cfg, tmp_path, progress=False, seeds=[3, 4])
    assert summary["seeds"] == [3, 4] and summary["steps"] == 2 * 2 * 8 * 16
    assert len(summary["final_return"]) == 2 and len(summary["curve"]) == 2
    (_, a), (_, b) = (jax_ppo.load_run(tmp_path / f"s{s}") for s in (3, 4))
    wa = np.asarray(a["actor"]["params"]["Dense_0"]["kernel"])
    wb = np.asarray(b["actor"]["params"]["Dense_0"]["kernel"])
    assert not np.array_equal(wa, wb)
    assert json.loads((tmp_path / "s4" / "config.json").read_text())["seed"] == 4


@pytest.mark.slow
def test_bc_partner_plays_bc_humans_actions_in_its_seats():
    """Beside ``bc-human`` the learner holds seat 0 in even games and seat 1 in odd ones; the
    other seat gets the action sampled from ``agents.bc``'s net on that seat's features."""
    from agents.bc import checkpoint_path, load_net

    cfg = Config(layout="cramped_room", old_dynamics=True, partner="bc-human", num_envs=6,
                 num_minibatches=2)
    trainer = Trainer(cfg)
    assert trainer.n_actors == 6
    assert np.asarray(trainer.learner_seats).tolist() == [0, 3, 4, 7, 8, 11]
    runner = trainer.init(0)
    both = runner.obs.reshape(12, -1)
    mine = jax.numpy.arange(6) % 6
    key = jax.random.key(5)
    joint = np.asarray(trainer._joint_action(key, both, mine))
    assert joint[[0, 1, 2, 3, 4, 5], [0, 1, 0, 1, 0, 1]].tolist() == [0, 1, 2, 3, 4, 5]
    net = load_net(checkpoint_path("cramped_room"))
    theirs = np.asarray(both)[[1, 2, 5, 6, 9, 10]]
    want = jax.random.categorical(key, jax.numpy.asarray(net.logits(theirs), jax.numpy.float32))
    assert joint[[0, 1, 2, 3, 4, 5], [1, 0, 1, 0, 1, 0]].tolist() == np.asarray(want).tolist()
    with pytest.raises(OvercookedPOError, match="old_dynamics=True"):
        Trainer(Config(partner="bc-human", num_envs=2, num_minibatches=2))
    with pytest.raises(OvercookedPOError, match="no checkpoint for kitchen 'RSMM3'"):
        Trainer(Config(layout="rsmm3", partner="bc-human", num_envs=2, num_minibatches=2))


@pytest.mark.slow
def test_training_beside_bc_human_learns_from_its_seat_only(tmp_path):
    """A short PPO_BC run: one learning actor per game, a loadable run that names its
    partner, and a policy that plays beside ``bc-human`` on the numpy engine."""
    cfg = Config(layout="cramped_room", old_dynamics=True, partner="bc-human",
                 steps=2 * 8 * 32, num_envs=8, num_steps=32, num_minibatches=2,
                 update_epochs=1, horizon=40)
    summary = jax_ppo.train(cfg, tmp_path, progress=False)
    assert summary["steps"] == 2 * 8 * 32
    assert json.loads((tmp_path / "config.json").read_text())["partner"] == "bc-human"
    trainer, params = jax_ppo.load_run(tmp_path)
    assert trainer.cfg.partner == "bc-human"
    beside = jax_ppo.evaluate_with_partner(trainer, params, "bc-human", episodes=3, seat=1)
    assert beside.shape == (3,) and (beside >= 0).all()
