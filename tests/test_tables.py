"""Table helpers on hand-made data: the last-three average, the 1M-step pick, the bolding rule,
the writers (LaTeX compiled with pdflatex)."""

import latex_check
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
    # One seed: the spread is unknown (NaN), not 0.
    one = tables.seed_stats(pts[pts.seed == 0])
    assert one["n"].iloc[0] == 1 and np.isnan(one["std"].iloc[0])


def frame(rows, columns=("a", "b", "c")):
    return pd.DataFrame(rows, columns=list(columns), dtype=float)


def test_bold_needs_a_best_above_zero_that_beats_the_others_beyond_their_spread():
    means = frame([
        [0.50, 0.30, 0.10],    # 0: 0.50-0.05=0.45 > max(0.30+0.05, 0.10+0.05)=0.35: a bold
        [0.50, 0.42, 0.10],    # 1: 0.45 > 0.42+0.05=0.47? no: nothing bold
        [0.50, 0.48, 0.10],    # 2: top {a, b} (0.48 >= 0.475); both minus 0.05 > 0.15: both bold
        [0.50, 0.474, 0.10],   # 3: 0.474 < 0.475 is not top: a alone; 0.45 > 0.524? no: none
        [0.0, 0.0, 0.0],       # 4: best 0: none (the paper's rule bolds all three)
        [0.20, 0.20, 0.20],    # 5: all top, nothing beaten: none
        [0.30, np.nan, 0.0],   # 6: NaN ignored: 0.25 > 0.05: a bold
    ])
    errs = means * 0 + 0.05
    bold = tables.bold_mask(means, errs)
    assert bold.to_numpy().tolist() == [
        [True, False, False], [False, False, False], [True, True, False], [False, False, False],
        [False, False, False], [False, False, False], [True, False, False]]
    # Unknown spreads (one seed) decide nothing: no bold in a row that compares against one.
    errs1 = errs.copy()
    errs1.iloc[0, 1] = np.nan  # an "other" of row 0
    errs1.iloc[2, 0] = np.nan  # a top cell of row 2: b still beats c
    bold1 = tables.bold_mask(means, errs1)
    assert bold1.iloc[0].tolist() == [False, False, False]
    assert bold1.iloc[2].tolist() == [False, True, False]
    # Without spreads the values are taken as exact: the best is bold when strictly above.
    assert tables.bold_mask(frame([[0.2, 0.0, 0.1], [0.2, 0.2, 0.1]])).to_numpy().tolist() == [
        [True, False, False], [True, True, False]]
    # The intervals must not touch: 0.4 - 0.1 = 0.3 + 0 is no win.
    assert not tables.bold_mask(frame([[0.4, 0.3]], "ab"), frame([[0.1, 0.0]], "ab")).any().any()
    with pytest.raises(ValueError, match="non-negative"):
        tables.bold_mask(frame([[-0.1, 0.0, 0.0]]))


def test_cells_bold_the_mean_only_and_print_n_a_for_one_seed():
    means, errs = frame([[0.5, 0.1, 0.2]]), frame([[0.05, 0.01, 0.02]])
    md = tables.format_cells(means, errs, style="markdown").iloc[0].tolist()
    assert md == ["**50.0** ± 5.0", "10.0 ± 1.0", "20.0 ± 2.0"]
    tex = tables.format_cells(means, errs, style="latex").iloc[0].tolist()
    assert tex[0] == r"\textbf{50.0} {\tiny $\pm$ 5.0}" and tex[1] == r"10.0 {\tiny $\pm$ 1.0}"
    assert tables.format_cells(means, errs).iloc[0, 0] == "50.0* ± 5.0"
    # c from one seed: its spread is unknown, printed n/a, and a is not shown to beat it.
    errs.iloc[0, 2] = np.nan
    md = tables.format_cells(means, errs, style="markdown").iloc[0].tolist()
    assert md == ["50.0 ± 5.0", "10.0 ± 1.0", "20.0 ± n/a"]
    assert tables.format_cells(means, errs, style="latex").iloc[0, 2] == r"20.0 {\tiny $\pm$ n/a}"


def test_latex_escapes_labels_and_non_ascii():
    assert tables.tex_escape("SHARSA (κ 0.5)") == r"SHARSA ($\kappa$ 0.5)"
    assert tables.tex_escape("a_b & 50% #1 $x ~^") == r"a\_b \& 50\% \#1 \$x \textasciitilde{}\textasciicircum{}"
    assert tables.tex_escape("{x}\\") == r"\{x\}\textbackslash{}"
    assert tables.tex_escape("α≤β, é") == r"$\alpha$$\leq$$\beta$, \'{e}"
    assert tables.tex_escape("漢") == "[U+6F22]"
    assert all(tables.tex_escape(chr(c)).isascii() for c in range(0x80, 0x3000))


def test_horizon_reduction_type():
    assert tables.horizon_reduction_type(["sacbc"]) == "-"
    assert tables.horizon_reduction_type(["nsacbc"]) == "value"
    assert tables.horizon_reduction_type(["hiql"]) == "policy"
    assert tables.horizon_reduction_type(["sharsa", "dsharsa"]) == "value & policy"
    with pytest.raises(ValueError, match="different horizons"):
        tables.horizon_reduction_type(["sacbc", "sharsa"])


def table():
    idx = pd.MultiIndex.from_tuples([("cube", 1_000_000), ("cube", 10_000_000), ("puzzle", 100_000)],
                                    names=["task", "size"])
    means = pd.DataFrame({"fbc": [0.50, 0.10, 0.0], "sacbc": [0.48, 0.30, 0.0],
                          "sharsa": [0.474, np.nan, 0.0]}, index=idx)
    errs = means * 0 + 0.01
    return means, errs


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
    # Row 1: top {50, 48} (>= 47.5); 50 - 1 = 49 > 47.4 + 1 = 48.4 is bold, 48 - 1 = 47 is not.
    # Row 2: 30 - 1 > 10 + 1. Row 3: all 0, none (the paper's 95% rule bolds all three).
    assert "| cube | 1M | **50.0** ± 1.0 | 48.0 ± 1.0 | 47.4 ± 1.0 |" in md
    assert "| cube | 10M | 10.0 ± 1.0 | **30.0** ± 1.0 | - |" in md
    assert "| puzzle | 0.1M | 0.0 ± 1.0 | 0.0 ± 1.0 | 0.0 ± 1.0 |" in md
    tex = tables.to_latex(means, errs, caption="Full results", label="table:results_1")
    assert r"\textbf{30.0} {\tiny $\pm$ 1.0}" in tex and r"\label{table:results_1}" in tex
    assert tex.count(r"\textbf") == int(tables.bold_mask(means, errs).to_numpy().sum()) == 2
    paths = tables.write_table(means, errs, tmp_path / "results_1", caption="c")
    assert [p.suffix for p in paths] == [".csv", ".md", ".tex"] and all(p.stat().st_size for p in paths)
    long = pd.read_csv(paths[0])
    assert list(long.columns) == ["task", "size", "method", "mean", "std", "bold"]
    assert len(long) == 9 and long.bold.sum() == 2
    row = long[(long.task == "cube") & (long["size"] == 10_000_000) & (long.method == "sacbc")].iloc[0]
    assert row["mean"] == pytest.approx(0.30) and row["bold"]


def singletask_like():
    """A table like the singletask one: a Greek label, one seed (NaN spread), a header row."""
    means = pd.DataFrame({"SARSA": [0.2, 0.0], "SAC+BC": [0.0, 0.1], "SHARSA (κ 0.7)": [0.2, 0.9]},
                         index=pd.Index(["puzzle-3x3-singletask-task1", "cube_50%"], name="task"))
    errs = means * np.nan
    errs.loc["cube_50%"] = [0.01, 0.02, 0.05]
    rows = {"horizon reduction type": {"SARSA": "-", "SAC+BC": "-", "SHARSA (κ 0.7)": "value & policy"}}
    return means, errs, rows


def test_header_row_in_every_writer(tmp_path):
    means, errs, rows = singletask_like()
    md = tables.to_markdown(means, errs, header_rows=rows)
    assert md.splitlines()[2] == "| *horizon reduction type* | - | - | value & policy |"
    assert "| puzzle-3x3-singletask-task1 | 20.0 ± n/a | 0.0 ± n/a | 20.0 ± n/a |" in md
    assert "| cube_50% | 0.0 ± 1.0 | 10.0 ± 2.0 | **90.0** ± 5.0 |" in md
    tex = tables.to_latex(means, errs, header_rows=rows, caption="κ ≥ 0")
    assert r"horizon reduction type & - & - & value \& policy \\" in tex
    assert r"SHARSA ($\kappa$ 0.7)" in tex and r"\caption{$\kappa$ $\geq$ 0}" in tex
    assert tex.isascii()
    with pytest.raises(ValueError, match="not in the table"):
        tables.to_markdown(means, errs, header_rows={"x": {"IQL": "-"}})


def test_latex_tables_compile_with_pdflatex(tmp_path):
    means, errs, rows = singletask_like()
    a = tables.write_table(means, errs, tmp_path / "singletask", header_rows=rows, label="table:singletask",
                           caption="Reward-based tasks; success (\\%), mean $\\pm$ std over 1 seed(s), κ 0.7.")[2]
    b = tables.write_table(*table(), tmp_path / "results_1")[2]  # a bare tabular, MultiIndex rows
    weird = pd.DataFrame({"α_β & {x} ~ é 漢 <|>": [0.5]}, index=pd.Index(["t#1 $ \\ ^"], name="task_name"))
    c = tables.write_table(weird, weird * 0.1, tmp_path / "weird", caption="all of it: ±×→…")[2]
    rc, log = latex_check.compile_tables([a, b, c], tmp_path)
    assert rc == 0, log
    assert (tmp_path / "doc.pdf").stat().st_size > 1000
