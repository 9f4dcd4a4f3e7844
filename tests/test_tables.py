"""Table helpers on hand-made data: the last-three average, the 1M-step pick, the interval cells,
the bolding rule (ties included), the caption line, the writers (LaTeX compiled with pdflatex)."""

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


def seeds_table(rows: dict, seeds: int = 4):
    """``(means, errs)`` from per-seed values: ``{row: {column: [values]}}`` (a value as a
    float: that many seeds of it with a small alternating spread)."""
    recs = []
    for r, cols in rows.items():
        for c, v in cols.items():
            vals = v if isinstance(v, list) else [max(0.0, v + (0.01 if k % 2 else -0.01)) if v else 0.0
                                                  for k in range(seeds)]
            recs += [{"task": r, "method": c, "seed": k, "success": x} for k, x in enumerate(vals)]
    st = tables.seed_stats(pd.DataFrame(recs), by=("task", "method"))
    return tables.results_table(st, rows=("task",), col_order=list(next(iter(rows.values()))))


def test_bold_is_the_best_shown_above_every_other_value_of_its_row():
    means, errs = seeds_table({
        "clear": {"a": 0.50, "b": 0.30, "c": 0.10},   # a above b and c: bold
        "close": {"a": 0.50, "b": 0.49, "c": 0.10},   # a not shown above b (the 95% rule bolded both)
        "far": {"a": 0.50, "b": 0.10, "c": 0.45},     # every other value, not only those below 95%
        "tie": {"a": 0.40, "b": 0.40, "c": 0.0},      # two share the best: none
        "zero": {"a": 0.0, "b": 0.0, "c": 0.0},       # best 0: none (the paper's rule bolds all three)
    })
    bold = tables.bold_mask(means, errs)
    assert bold.to_dict("index") == {
        "clear": {"a": True, "b": False, "c": False}, "close": {"a": False, "b": False, "c": False},
        "far": {"a": True, "b": False, "c": False}, "tie": {"a": False, "b": False, "c": False},
        "zero": {"a": False, "b": False, "c": False}}
    assert bold.to_numpy().sum(axis=1).max() <= 1  # at most one a row
    # 3 seeds: no claim, so no bold, however clear the gap
    few = tables.bold_mask(*seeds_table({"clear": {"a": 0.5, "b": 0.1}}, seeds=3))
    assert not few.any().any()
    # a tie with exact values too: nothing bold
    exact = tables.bold_mask(*seeds_table({"t": {"a": [0.3] * 4, "b": [0.3] * 4, "c": [0.1] * 4}}))
    assert not exact.any().any()
    # numbers without intervals (exact or quoted) are never bolded by the rule
    assert not tables.bold_mask(means, None).any().any()
    with pytest.raises(ValueError, match="non-negative"):
        tables.bold_mask(means * -1, errs)


def test_cells_print_the_interval_and_n_a_for_one_seed():
    means, errs = seeds_table({"r": {"a": [0.5, 0.6, 0.7, 0.6], "b": [0.1, 0.0, 0.1, 0.0], "c": [0.2]}})
    iv = errs.loc["r", "a"]
    md = tables.format_cells(means, errs, style="markdown").loc["r"].tolist()
    assert md == [f"60.0 {iv.text()}", "5.0 [0.0, 14.2]", "20.0 [n/a]"]
    assert tables.format_cells(means, errs, style="latex").loc["r", "c"] == r"20.0 {\tiny [n/a]}"
    # with c at one seed a is not shown above it: no bold; without c, a is
    assert "**" not in "".join(md)
    means2, errs2 = means[["a", "b"]], errs[["a", "b"]]
    assert tables.format_cells(means2, errs2, style="markdown").loc["r", "a"] == f"**60.0** {iv.text()}"
    assert tables.format_cells(means2, errs2, style="latex").loc["r", "a"] == rf"\textbf{{60.0}} {{\tiny {iv.text()}}}"
    # a quoted table: numbers are std, bold is given
    q, qe = pd.DataFrame({"x": [0.6], "y": [0.5]}), pd.DataFrame({"x": [0.08], "y": [0.09]})
    given = pd.DataFrame({"x": [True], "y": [True]})
    assert tables.format_cells(q, qe, style="markdown", digits=0, bold=given).iloc[0].tolist() == [
        "**60** ± 8", "**50** ± 9"]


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
    recs = []
    for (task, size), cells in zip(idx, ({"fbc": 0.5, "sacbc": 0.2, "sharsa": 0.1},
                                         {"fbc": 0.1, "sacbc": 0.3}, {"fbc": 0.0, "sacbc": 0.0, "sharsa": 0.0})):
        for m, v in cells.items():
            recs += [{"task": task, "size": size, "method": m, "seed": k, "success": v + (0.01 * (k % 2) if v else 0)}
                     for k in range(4)]
    return tables.results_table(tables.seed_stats(pd.DataFrame(recs)), col_order=["fbc", "sacbc", "sharsa"])


def test_results_table_pivots_and_refuses_unreduced_seeds():
    pts = pd.DataFrame(dict(task=["t"] * 4, size=[1, 1, 2, 2], method=["a", "b", "a", "b"],
                            seed=[0] * 4, success=[0.1, 0.2, 0.3, 0.4]))
    st = tables.seed_stats(pts)
    means, errs = tables.results_table(st, col_order=["b", "a"])
    assert list(means.columns) == ["b", "a"]
    assert means.loc[("t", 2), "a"] == pytest.approx(0.3)
    assert errs is not None and errs.shape == means.shape and errs.loc[("t", 2), "a"].n == 1
    with pytest.raises(ValueError, match="more than one value"):
        tables.results_table(pd.concat([st, st]))


def test_size_labels():
    assert [tables.size_label(n) for n in (100_000, 300_300, 1_000_000, 10_000_000, 1_000_000_000)] == [
        "0.1M", "0.3M", "1M", "10M", "1B"]


def test_writers_mark_the_same_cells_bold_and_carry_the_caption(tmp_path):
    means, errs = table()
    cap = tables.caption("Table results_1", "step 10,000", errs, "15 episodes per goal per evaluation")
    assert cap.startswith("Table results_1: success (%) at step 10,000, mean [95% Student-t interval")
    assert "over 4 seeds; 15 episodes per goal per evaluation; bold: " in cap
    md = tables.to_markdown(means, errs, caption=cap)
    assert md.splitlines()[0] == f"*{cap}*"
    assert "| task | size | fbc | sacbc | sharsa |" in md
    assert "| cube | 1M | **50.5** [" in md and "| cube | 10M | 10.5 [" in md and " - |" in md
    assert "| puzzle | 0.1M | 0.0 [0.0, 0.0] | 0.0 [0.0, 0.0] | 0.0 [0.0, 0.0] |" in md
    tex = tables.to_latex(means, errs, caption=cap, label="table:results_1")
    assert r"\label{table:results_1}" in tex and r"success (\%) at step 10,000" in tex
    assert tex.count(r"\textbf") == int(tables.bold_mask(means, errs).to_numpy().sum()) == 2
    paths = tables.write_table(means, errs, tmp_path / "results_1", caption=cap)
    assert [p.suffix for p in paths] == [".csv", ".md", ".tex"] and all(p.stat().st_size for p in paths)
    assert paths[1].read_text().startswith(f"*{cap}*")
    long = pd.read_csv(paths[0])
    assert list(long.columns) == ["task", "size", "method", "mean", "std", "n", "low", "high", "bold"]
    assert len(long) == 9 and long.bold.sum() == 2
    row = long[(long.task == "cube") & (long["size"] == 10_000_000) & (long.method == "sacbc")].iloc[0]
    assert row["mean"] == pytest.approx(0.305) and row["bold"] and row["n"] == 4


def test_seed_note_names_columns_with_other_seed_counts():
    recs = [{"task": "t", "method": m, "seed": k, "success": 0.1} for m, n in (("a", 3), ("b", 2), ("c", 2))
            for k in range(n)]
    _, errs = tables.results_table(tables.seed_stats(pd.DataFrame(recs), by=("task", "method")), rows=("task",))
    assert tables.seed_note(errs) == "2-3 seeds (3: a; 2: the others)"
    # A column whose cells have different counts: each column's range instead
    recs += [{"task": "u", "method": m, "seed": k, "success": 0.1} for m, n in (("a", 4), ("b", 1), ("c", 2))
             for k in range(n)]
    _, errs = tables.results_table(tables.seed_stats(pd.DataFrame(recs), by=("task", "method")), rows=("task",))
    assert tables.seed_note(errs) == "1-4 seeds (a: 3-4; b: 1-2; c: 2)"


def singletask_like():
    """A table like the singletask one: a Greek label, one seed (no interval), a header row."""
    recs = [{"task": "puzzle-3x3-singletask-task1", "method": m, "seed": 0, "success": v}
            for m, v in (("SARSA", 0.2), ("SAC+BC", 0.0), ("SHARSA (κ 0.7)", 0.2))]
    recs += [{"task": "cube_50%", "method": m, "seed": k, "success": v + 0.01 * (k % 2)}
             for m, v in (("SARSA", 0.0), ("SAC+BC", 0.1), ("SHARSA (κ 0.7)", 0.9)) for k in range(4)]
    means, errs = tables.results_table(tables.seed_stats(pd.DataFrame(recs), by=("task", "method")),
                                       rows=("task",), col_order=["SARSA", "SAC+BC", "SHARSA (κ 0.7)"],
                                       row_order=["puzzle-3x3-singletask-task1", "cube_50%"])
    rows = {"horizon reduction type": {"SARSA": "-", "SAC+BC": "-", "SHARSA (κ 0.7)": "value & policy"}}
    return means, errs, rows


def test_header_row_in_every_writer(tmp_path):
    means, errs, rows = singletask_like()
    md = tables.to_markdown(means, errs, header_rows=rows)
    assert md.splitlines()[2] == "| *horizon reduction type* | - | - | value & policy |"
    assert "| puzzle-3x3-singletask-task1 | 20.0 [n/a] | 0.0 [n/a] | 20.0 [n/a] |" in md
    assert "| cube_50% | 0.5 [0.0, 1.4] | 10.5 [9.6, 11.4] | **90.5** [89.6, 91.4] |" in md
    tex = tables.to_latex(means, errs, header_rows=rows, caption="κ ≥ 0")
    assert r"horizon reduction type & - & - & value \& policy \\" in tex
    assert r"SHARSA ($\kappa$ 0.7)" in tex and r"\caption{$\kappa$ $\geq$ 0}" in tex
    assert tex.isascii()
    with pytest.raises(ValueError, match="not in the table"):
        tables.to_markdown(means, errs, header_rows={"x": {"IQL": "-"}})


def test_latex_tables_compile_with_pdflatex(tmp_path):
    means, errs, rows = singletask_like()
    a = tables.write_table(means, errs, tmp_path / "singletask", header_rows=rows, label="table:singletask",
                           caption="Reward-based tasks; success (%), mean [interval] over 1 seed, κ 0.7.")[2]
    b = tables.write_table(*table(), tmp_path / "results_1")[2]  # a bare tabular, MultiIndex rows
    weird = pd.DataFrame({"α_β & {x} ~ é 漢 <|>": [0.5]}, index=pd.Index(["t#1 $ \\ ^"], name="task_name"))
    c = tables.write_table(weird, weird * 0.1, tmp_path / "weird", caption="all of it: ±×→… 50% $x_1 & {y}")[2]
    rc, log = latex_check.compile_tables([a, b, c], tmp_path)
    assert rc == 0, log
    assert (tmp_path / "doc.pdf").stat().st_size > 1000
