"""Table helpers on hand-made data: the last-three average, the 1M-step pick, the bolding rule."""

import numpy as np
import pandas as pd
import pytest

from hr import tables


def evals_frame():
    """Two runs with evaluations at steps 0..4 (made-up successes)."""
    rows = []
    for seed, successes in ((0, [0.0, 0.1, 0.2, 0.4, 0.6]), (1, [0.0, 0.3, 0.3, 0.3, 0.9])):
        for step, s in enumerate(successes):
            rows.append(dict(task="puzzle-3x3", method="sharsa", size=1_000_000, seed=seed,
                             step=step * 100, success=s))
    # Shuffled, so the helper must sort by step itself.
    return pd.DataFrame(rows).sample(frac=1.0, random_state=0).reset_index(drop=True)


def test_last_three_average_takes_the_latest_three_steps():
    out = tables.last_k_average(evals_frame()).set_index("seed")
    assert out.loc[0, "success"] == pytest.approx((0.2 + 0.4 + 0.6) / 3)
    assert out.loc[1, "success"] == pytest.approx((0.3 + 0.3 + 0.9) / 3)
    assert (out.first_step == 200).all() and (out.last_step == 400).all()
    assert (out.n_evals == 3).all()


def test_last_k_average_refuses_short_runs_and_duplicates():
    df = evals_frame()
    short = df[~((df.seed == 1) & (df.step >= 200))]
    with pytest.raises(ValueError, match="'seed': 1.*2 evaluation"):
        tables.last_k_average(short)
    lenient = tables.last_k_average(short, strict=False).set_index("seed")
    assert lenient.loc[1, "success"] == pytest.approx(0.15)
    with pytest.raises(ValueError, match="two evaluations at step"):
        tables.last_k_average(pd.concat([df, df.iloc[:1]]))
    with pytest.raises(ValueError, match="missing column.*success"):
        tables.last_k_average(df.drop(columns="success"))


def test_at_step_picks_that_evaluation_and_names_missing_runs():
    out = tables.at_step(evals_frame(), 100).set_index("seed")
    assert out.loc[0, "success"] == pytest.approx(0.1) and out.loc[1, "success"] == pytest.approx(0.3)
    with pytest.raises(ValueError, match="no evaluation at step 150"):
        tables.at_step(evals_frame(), 150)


def test_seed_stats_mean_and_std_over_seeds():
    pts = tables.last_k_average(evals_frame())
    st = tables.seed_stats(pts)
    assert len(st) == 1
    vals = [0.4, 0.5]
    assert st["mean"].iloc[0] == pytest.approx(np.mean(vals))
    assert st["std"].iloc[0] == pytest.approx(np.std(vals, ddof=1))
    assert st["n"].iloc[0] == 2


def table():
    idx = pd.MultiIndex.from_tuples([("cube", 1_000_000), ("cube", 10_000_000), ("puzzle", 100_000)],
                                    names=["task", "size"])
    means = pd.DataFrame({"fbc": [0.50, 0.10, 0.0], "sacbc": [0.48, 0.30, 0.0],
                          "sharsa": [0.474, np.nan, 0.0]}, index=idx)
    errs = means * 0 + 0.01
    return means, errs


def test_bolding_rule_is_95_percent_of_the_row_best():
    means, _ = table()
    bold = tables.bold_mask(means)
    # Row 1: best 0.50; 0.48 >= 0.475 is bold, 0.474 < 0.475 is not.
    assert bold.iloc[0].tolist() == [True, True, False]
    # Row 2: only the best; NaN is never bold.
    assert bold.iloc[1].tolist() == [False, True, False]
    # Row 3: all zero: every value is at or above 95% of the best (0).
    assert bold.iloc[2].tolist() == [True, True, True]
    # The exact boundary counts as bold.
    edge = pd.DataFrame({"a": [1.0], "b": [0.95], "c": [0.9499]})
    assert tables.bold_mask(edge).iloc[0].tolist() == [True, True, False]
    with pytest.raises(ValueError, match="non-negative"):
        tables.bold_mask(pd.DataFrame({"a": [-0.1]}))


def test_results_table_pivots_and_refuses_unreduced_seeds():
    pts = pd.DataFrame(dict(task=["t"] * 4, size=[1, 1, 2, 2], method=["a", "b", "a", "b"],
                            mean=[0.1, 0.2, 0.3, 0.4], std=[0.0] * 4))
    means, errs = tables.results_table(pts, col_order=["b", "a"])
    assert list(means.columns) == ["b", "a"]
    assert means.loc[("t", 2), "a"] == pytest.approx(0.3)
    assert errs is not None and errs.shape == means.shape
    with pytest.raises(ValueError, match="more than one value"):
        tables.results_table(pd.concat([pts, pts]))


def test_size_labels():
    assert [tables.size_label(n) for n in (100_000, 300_300, 1_000_000, 10_000_000, 1_000_000_000)] == [
        "0.1M", "0.3M", "1M", "10M", "1B"]


def test_writers_mark_the_same_cells_bold(tmp_path):
    means, errs = table()
    md = tables.to_markdown(means, errs)
    assert "| task | size | fbc | sacbc | sharsa |" in md
    assert "| cube | 1M | **50.0 ± 1.0** | **48.0 ± 1.0** | 47.4 ± 1.0 |" in md
    assert "| cube | 10M | 10.0 ± 1.0 | **30.0 ± 1.0** | - |" in md
    tex = tables.to_latex(means, errs, caption="Full results", label="table:results_1")
    assert r"\textbf{30.0 {\tiny $\pm$ 1.0}}" in tex and r"\label{table:results_1}" in tex
    assert tex.count(r"\textbf") == int(tables.bold_mask(means).to_numpy().sum())
    paths = tables.write_table(means, errs, tmp_path / "results_1", caption="c")
    assert [p.suffix for p in paths] == [".csv", ".md", ".tex"] and all(p.stat().st_size for p in paths)
    long = pd.read_csv(paths[0])
    assert list(long.columns) == ["task", "size", "method", "mean", "std", "bold"]
    assert len(long) == 9 and long.bold.sum() == 6
    row = long[(long.task == "cube") & (long["size"] == 1_000_000) & (long.method == "sharsa")].iloc[0]
    assert row["mean"] == pytest.approx(0.474) and not row["bold"]
