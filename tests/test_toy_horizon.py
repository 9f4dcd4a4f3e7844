"""The combination-lock study's own code: a short run solves a short lock; its training groups
are run folders of the sweep (identity, verified done.json) with orbax checkpoints, and an
interrupted group resumes to the same numbers."""

import dataclasses

import numpy as np
import pandas as pd
import pytest

from hr import checkpoints, sweep
from hr.config import build
from hr.studies import toy_horizon as toy
from hr.studies.toy_horizon import ToyStudyConfig, run_study


def test_short_run_solves_h8():
    cfg = build(ToyStudyConfig, dict(horizons=[8], n_step=4, width=64, depth=2, batch_size=128,
                                     steps=2000, eval_interval=500, seeds=1, ablation_horizons=[],
                                     dataset_horizons=[]))
    summary, positions, curves = run_study(cfg, cache_dir=None, progress=False)
    assert set(summary.method) == {"1-step DQN", "n-step DQN"}
    assert (summary.final_success == 1.0).all(), summary
    assert (summary.q_error < 0.5).all(), summary
    assert len(positions) == 2 * 7  # one Q error per position before the goal, per run


def _small(**kw):
    cfg = build(ToyStudyConfig, {**dict(horizons=[8], n_step=4, width=16, depth=1, batch_size=16, steps=400,
                                        eval_interval=100, seeds=2, ablation_horizons=[], dataset_horizons=[],
                                        checkpoint_every=1), **kw})
    members = [r for r in toy.expand_runs(cfg) if r.method == "1-step DQN"]
    return cfg, members


def _same(a: dict, b: dict) -> bool:
    """Bitwise equal rows, curves and Q errors per position."""
    same = a["rows"] == b["rows"]
    for x, y in zip(a["per_position"] + a["curves"], b["per_position"] + b["curves"]):
        for u, v in (zip(x.values(), y.values()) if isinstance(x, dict) else [(x, y)]):
            same &= u.dtype == v.dtype and np.array_equal(u, v)
    return bool(same)


class _Steps:
    """A progress bar that records its updates and stops training (as Ctrl-C would) at ``stop``."""

    def __init__(self, stop=None):
        self.seen, self.stop = [], stop

    def update(self, n):
        self.seen.append(n)
        if self.stop is not None and sum(self.seen) >= self.stop:
            raise KeyboardInterrupt


def test_interrupted_group_resumes_to_the_same_numbers(tmp_path):
    cfg, members = _small()
    whole = toy.train_group(cfg, members, cache_dir=tmp_path / "whole")
    in_memory = toy.train_group(cfg, members, cache_dir=None)
    assert _same(whole, in_memory)  # the folder's logs read back exactly what was trained
    with pytest.raises(KeyboardInterrupt):  # stopped in the third chunk: checkpoints at steps 100, 200
        toy.train_group(cfg, members, cache_dir=tmp_path / "cut", progress=_Steps(stop=300))
    folder = sweep.run_dir(tmp_path / "cut", toy.group_of(cfg, members))
    assert not (folder / sweep.DONE).exists()
    assert checkpoints.Manager(folder / "checkpoints").latest_step() == 200
    steps = _Steps()
    resumed = toy.train_group(cfg, members, cache_dir=tmp_path / "cut", progress=steps)
    assert steps.seen == [200, 100, 100]  # the resumed steps first, then the two chunks left
    assert not resumed["from_cache"] and _same(whole, resumed)
    assert sweep.verify_run(folder) is None and not (folder / "checkpoints").exists()
    again = toy.train_group(cfg, members, cache_dir=tmp_path / "cut", progress=_Steps(stop=1))
    assert again["from_cache"] and _same(whole, again)


def test_damaged_group_is_set_aside_and_trained_again(tmp_path):
    cfg, members = _small(steps=200)
    first = toy.train_group(cfg, members, cache_dir=tmp_path)
    group = toy.group_of(cfg, members)
    folder = sweep.run_dir(tmp_path, group)
    with open(folder / toy.GROUP_FILES[0], "a") as f:
        f.write("0,0,0.0003,0.005,300,1.0,0.0,0.0\n")
    assert "curves.csv has" in sweep.verify_run(folder)
    again = toy.train_group(cfg, members, cache_dir=tmp_path)
    assert not again["from_cache"] and _same(first, again)
    assert [p.name.startswith(f"{group.id}.damaged-") for p in tmp_path.iterdir()].count(True) == 1


def test_group_identity_is_the_resolved_settings():
    cfg, members = _small()
    group = toy.group_of(cfg, members)
    assert group.id == sweep.digest(group.identity()) == toy.group_of(cfg, members).id
    assert group.identity()["dqn"]["lr_decay_steps"] == cfg.lr_decay["lr_decay_steps"]
    # What decides the numbers changes the id; how the group runs does not.
    assert toy.group_of(dataclasses.replace(cfg, batch_size=32), members).id != group.id
    assert toy.group_of(dataclasses.replace(cfg, lock_seed=1), members).id != group.id
    assert toy.group_of(dataclasses.replace(cfg, workers=1, checkpoint_every=3, preset="x"), members).id == group.id
    assert toy.group_of(cfg, members[:1]).id != group.id
    with pytest.raises(ValueError, match="group key"):
        toy.group_of(cfg, [r for r in toy.expand_runs(cfg)])


def _frames(td_late_1step: float, q_late_1step: float | None = None):
    """A two-horizon study by hand: 1 seed per learner, 20 chunks of 10 steps (T = 200); every
    TD curve flat (change 0) except 1-step DQN's at H = 40, whose last 5% is ``td_late_1step``;
    every Q-error curve flat at the run's Q error, except 1-step DQN's at H = 40, which is
    ``q_late_1step`` over the last 20% when given."""
    import numpy as np
    import pandas as pd

    rows, curves = [], []
    for h, (q1, qn) in {20: (0.2, 0.1), 40: (0.9, 0.3)}.items():
        for method, q, td in (("1-step DQN", q1, 1.0), ("n-step DQN", qn, 2.0)):
            key = {"method": method, "horizon": h, "dataset": "1step" if method[0] == "1" else "nstep",
                   "width": 8, "lr": 3e-4, "tau": 0.005, "seed": 0}
            rows.append({"study": "horizon", **key, "success": 0.4 if (h, method[0]) == (40, "1") else 0.9,
                         "final_success": 1.0, "td_error": td, "q_error": q})
            step = np.arange(1, 21) * 10
            loss, qe = np.full(20, td), np.full(20, q)
            if (h, method[0]) == (40, "1"):
                loss[step > 190] = td_late_1step
                if q_late_1step is not None:
                    qe[step > 160] = q_late_1step
            curves.append(pd.DataFrame({**key, "step": step, "td_loss": loss, "q_error": qe}))
    return pd.DataFrame(rows), pd.concat(curves, ignore_index=True)


def test_horizon_table_ratios_and_convergence_by_hand():
    summary, curves = _frames(td_late_1step=1.0)
    t = toy.horizon_table(summary, curves, steps=200)
    assert t.loc[20, "q_ratio"] == pytest.approx(2.0) and t.loc[40, "q_ratio"] == pytest.approx(3.0)
    assert t.loc[40, "td_ratio"] == pytest.approx(0.5)
    assert t.converged.all()
    # 1-step DQN's TD loss halves over the last fifth at H = 40: that horizon is not converged.
    t = toy.horizon_table(*_frames(td_late_1step=0.5), steps=200)
    assert t.loc[40, "td_change_1step"] == pytest.approx(0.5)
    assert t.converged.tolist() == [True, False]
    assert toy.falloff(t, "1-step") == 40 and toy.falloff(t, "n-step") is None


def test_reading_names_the_largest_converged_horizon():
    summary, curves = _frames(td_late_1step=1.0)
    cfg = ToyStudyConfig(horizons=(20, 40), n_step=4, steps=200, eval_interval=10, seeds=1,
                         ablation_horizons=(), dataset_horizons=())
    text = toy.reading(cfg, summary, curves)
    assert "Largest converged horizon: H = 40" in text
    assert "3.00x n-step DQN's (at least 3x)" in text and "grows at every step" in text
    assert "at H = 20, 40: there the Q-error ratio is 2.00, 3.00" in text


def test_q_error_levelling_by_hand():
    # 1-step DQN's Q error at H = 40: 0.9 over (0.6T, 0.8T], 0.45 over (0.8T, T]: it moved by -50%.
    summary, curves = _frames(td_late_1step=1.0, q_late_1step=0.45)
    t = toy.horizon_table(summary, curves, steps=200)
    assert t.loc[40, "q_change_1step"] == pytest.approx(-0.5) and t.loc[40, "q_change_nstep"] == 0
    assert t.q_levelled.tolist() == [True, False]
    cfg = ToyStudyConfig(horizons=(20, 40), n_step=4, steps=200, eval_interval=10, seeds=1,
                         ablation_horizons=(), dataset_horizons=(), lr_schedule="constant")
    text = toy.reading(cfg, summary, curves)
    assert "mean Q error moved -50% / +0% from 60-80% to 80-100% of training" in text
    assert "at H = 20: there the Q-error ratio is 2.00" in text
    assert "There the seed-mean Q errors still move (-50% 1-step, +0% 4-step" in text  # H = 40
    # Judged over the last fifth (the held rate's windows, (160, 170] vs (190, 200]) the same curve
    # has levelled: its fall came at 0.8T, before the fifth's first window ends.
    t = toy.horizon_table(summary, curves, steps=200, q_windows=toy.TD_WINDOWS)
    assert t.loc[40, "q_change_1step"] == 0 and t.q_levelled.all()
    held = toy.reading(dataclasses.replace(cfg, lr_schedule="cosine-hold"), summary, curves)
    assert "from 80-85% to 95-100% of training) at H = 20, 40" in held


def test_lr_schedules_give_the_dqn_decay_and_their_own_groups():
    const = ToyStudyConfig(steps=1000, lr_schedule="constant")
    hold = dataclasses.replace(const, lr_schedule="cosine-hold")
    assert const.lr_decay == {"lr_decay_steps": 0, "lr_final": 0.0}
    assert dataclasses.replace(const, lr_schedule="cosine").lr_decay == {"lr_decay_steps": 1000, "lr_final": 0.0}
    assert hold.lr_decay == {"lr_decay_steps": 800, "lr_final": 0.01}  # the last fifth at 1% of lr
    (run,) = [r for r in toy.expand_runs(dataclasses.replace(const, horizons=(20,), ablation_horizons=(),
                                                             dataset_horizons=(), seeds=1))
              if r.method == "1-step DQN"]
    ids = {toy.group_of(c, [run]).id for c in (const, hold)}
    assert len(ids) == 2  # an annealed group never reads a constant-lr group's cache
    assert "constant lr" in toy.lr_label(const) and "held there" in toy.lr_label(hold)
    # With the rate held over the last fifth, the Q-levelling check uses that fifth's windows.
    assert const.q_windows == toy.Q_WINDOWS and hold.q_windows == toy.TD_WINDOWS
    assert dataclasses.replace(const, lr_schedule="cosine").q_windows == toy.Q_WINDOWS  # no held phase
    assert toy.windows_label(toy.TD_WINDOWS) == "80-85% to 95-100%"


def test_redraw_reproduces_the_committed_tables(tmp_path):
    import shutil

    committed = toy.provenance.repo_root() / "results" / "toy_horizon" / "cpu"
    folder = tmp_path / "cpu"
    shutil.copytree(committed, folder)
    written = toy.redraw(folder)
    assert {"toy_horizon.png", "toy_abl.pdf", "horizons.csv", "convergence.csv"} <= set(written)
    for name in ("horizons.csv", "convergence.csv", "summary.csv", "curves.csv"):
        assert (folder / name).read_bytes() == (committed / name).read_bytes(), name


def test_error_claims_and_the_ratio_trend_by_hand():
    # 4 seeds at H = 20, 200, 2000 (a decade apart): n-step Q error 0.01 throughout; seed k's
    # 1-step Q error 0.01 * 10 ** (b_k * decades) with b = 0.9, 1.0, 1.1, 1.0: the log10 ratio
    # grows by b_k per decade, mean 1.0 (x10), sd 0.0816, t(3) 3.182: [0.870, 1.130]
    b = [0.9, 1.0, 1.1, 1.0]
    rows = [{"study": "horizon", "method": m, "horizon": h, "seed": k, "td_error": 1e-4,
             "q_error": 0.01 * (10 ** (b[k] * i) if m == "1-step DQN" else 1.0)}
            for i, h in enumerate((20, 200, 2000)) for k in range(4) for m in ("1-step DQN", "n-step DQN")]
    summary = pd.DataFrame(rows)
    verdict, iv, p = toy.ratio_trend(summary)
    assert verdict == "above" and iv.n == 4 and p < 1e-3
    assert (iv.mean, iv.low, iv.high) == pytest.approx((1.0, 0.870, 1.130), abs=1e-3)
    # at H = 2000 the 1-step log10 Q errors are -0.2, 0, 0.2, 0 against -2 (no spread): x100
    claims = toy.error_claims(summary, 2000)
    assert claims["q"].verdict == "holds" and claims["q"].diff == pytest.approx(2.0)
    assert claims["td"].verdict == "tie" and claims["td"].diff == 0  # equal values: exactly equal
    assert claims["q"].says("1-step DQN's Q error", "n-step DQN's").startswith(
        "1-step DQN's Q error is above n-step DQN's (100x")
    assert claims["td"].says("1-step DQN's TD error", "n-step DQN's").startswith(
        "1-step DQN's TD error and n-step DQN's are equal to within a factor 3 (1x by geometric mean")
    # the same as the table claims.csv: at the largest converged horizon, and the trend
    horizons = pd.DataFrame({"converged": [True, True, False]}, index=[20, 200, 2000])
    table = toy.claims_table(summary, horizons)
    assert list(table.horizon.fillna(0)) == [200, 200, 0] and list(table.verdict) == ["holds", "tie", "above"]
    assert table.factor.tolist() == pytest.approx([10.0, 1.0, 10.0]) and table.seeds.tolist() == [4, 4, 4]
    assert table.low[2] == pytest.approx(10 ** 0.870, rel=1e-2)
    # 3 seeds: reported, never claimed
    three = summary[summary.seed < 3]
    assert toy.error_claims(three, 2000)["q"].verdict == "cannot tell"
    assert toy.ratio_trend(three)[0] == "cannot tell"
