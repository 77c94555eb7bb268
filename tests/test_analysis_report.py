"""The analysis as a report an engineer reads: one form of each rate, warnings counted and not
shown, a step at a time, what was analysed at the top, numbered captions under every table and
figure, the thesis' procedure labelled as a reproduction with its aliased terms unprinted."""

import re
import warnings

import numpy as np
import pandas as pd
import pytest
from analysis_tables import synthetic_table

from suspopt.cli import main
from suspopt.errors import ProblemError
from suspopt.model.performance import PERFORMANCE
from suspopt.report.analysis import FINDINGS, write_report
from suspopt.statistics import analysis as analysis_module
from suspopt.statistics.analysis import analyze
from suspopt.statistics.table import default_responses


def _report(a, tmp_path, **kw) -> str:
    write_report(a, tmp_path, source="synthetic", **kw)
    return (tmp_path / "report.md").read_text()


@pytest.fixture(scope="module")
def plain(tmp_path_factory):
    """A clean degree-2 analysis of the synthetic table and its report, shared by the tests that
    only read it (drawing a report's figures takes seconds)."""
    a = analyze(synthetic_table(), degree=2)
    return a, _report(a, tmp_path_factory.mktemp("plain"))


# ----------------------------------------------------------------------------------------------
# one form of each rate


def test_each_rate_is_studied_in_one_form_by_default():
    per_deg, per_mps2 = default_responses("per_deg"), default_responses("per_mps2")
    assert len(per_deg) == len(per_mps2) == len(PERFORMANCE) - 2
    assert not any(r.endswith("_N_per_mps2") for r in per_deg)
    assert not any(r.endswith("_N_per_deg") for r in per_mps2)
    # the rest are shared, in the order of the performance table
    assert [r for r in per_deg if "rate" not in r] == [r for r in PERFORMANCE if "rate" not in r]
    a = analyze(synthetic_table(), degree=1)
    assert a.responses == per_deg and a.rates == "per_deg"
    assert not [c for c in a.pearson.columns if c.endswith("_N_per_mps2")]
    b = analyze(synthetic_table(), degree=1, rates="per_mps2")
    assert b.responses == per_mps2
    with pytest.raises(ProblemError, match="rates: must be one of per_deg, per_mps2"):
        analyze(synthetic_table(), degree=1, rates="per_g")


@pytest.mark.slow
def test_rates_option_on_the_command_line(tmp_path):
    sweep_dir = tmp_path / "sw"
    sweep_dir.mkdir()
    synthetic_table().to_csv(sweep_dir / "sweep.csv", index=False)
    assert main(["analyze", str(sweep_dir), "--out", str(tmp_path / "a"), "--degree", "1", "--quiet",
                 "--rates", "per_mps2"]) == 0  # fmt: skip
    pearson = pd.read_csv(tmp_path / "a" / "pearson.csv", index_col=0)
    assert "on_centre_rate_N_per_mps2" in pearson.columns
    assert "on_centre_rate_N_per_deg" not in pearson.columns
    assert main(["analyze", str(sweep_dir), "--rates", "per_g"]) == 2  # argparse's usage error


# ----------------------------------------------------------------------------------------------
# a quiet, visible run


@pytest.mark.slow  # writes a whole report (its figures take seconds)
def test_warnings_are_caught_and_counted_not_shown(tmp_path, monkeypatch):
    real, calls = analysis_module.ols, []

    def noisy(*args, **kw):  # a fit that warns, as statsmodels does on a rank-deficient matrix
        calls.append(1)
        warnings.warn("the design matrix is rank-deficient", RuntimeWarning, stacklevel=1)
        return real(*args, **kw)

    monkeypatch.setattr(analysis_module, "ols", noisy)
    with warnings.catch_warnings(record=True) as seen:
        warnings.simplefilter("always")
        a = analyze(synthetic_table(), degree=1)
    assert not seen  # nothing reached the caller
    # one warning per fit, grouped into one kind with its count
    assert len(calls) >= len(a.responses)
    assert a.warnings == [{"category": "RuntimeWarning", "message": "the design matrix is rank-deficient",
                           "count": len(calls)}]  # fmt: skip
    md = _report(a, tmp_path)
    section = md[md.index("## Warnings") :]
    assert f"{len(calls)} warnings of 1 kind" in section
    assert "rank-deficient" in section and "aliased" in section  # with what it means


def test_a_clean_analysis_has_no_warnings_section(plain):
    a, md = plain
    assert a.warnings == []
    assert "## Warnings" not in md


def test_progress_names_each_step_in_order():
    steps = []
    a = analyze(synthetic_table(), degree=2, progress=steps.append)
    assert steps[0].startswith("correlations")
    fits = [s for s in steps if s.startswith("the thesis' models")]
    assert len(fits) == len(a.responses)
    assert [s.split("(")[1].split(":")[0] for s in fits] == [f"{i}/{len(a.responses)}" for i in range(1, 6)]


@pytest.mark.slow
def test_the_command_line_prints_nothing_raw(tmp_path, capsys, monkeypatch):
    sweep_dir = tmp_path / "sw"
    sweep_dir.mkdir()
    synthetic_table().to_csv(sweep_dir / "sweep.csv", index=False)
    real = analysis_module.ols

    def noisy(*args, **kw):
        warnings.warn("something numerical", UserWarning, stacklevel=1)
        return real(*args, **kw)

    monkeypatch.setattr(analysis_module, "ols", noisy)
    assert main(["analyze", str(sweep_dir), "--out", str(tmp_path / "a"), "--degree", "1", "--quiet"]) == 0
    captured = capsys.readouterr()
    assert captured.out == "" and "Warning" not in captured.err and "something" not in captured.err
    assert "something numerical" in (tmp_path / "a" / "report.md").read_text()


# ----------------------------------------------------------------------------------------------
# the head of the report


def test_the_head_says_what_was_analysed(tmp_path):
    df = synthetic_table()
    df.loc[:4, "converged"] = False
    df["centring"] = True
    df.loc[10:12, "centring"] = False  # three analysed rows that are not centring
    a = analyze(df, degree=1)
    assert a.n_failed == 5 and a.n_not_centring == 3
    summary = {"problem": "demo", "problem_source": "problems/demo.toml", "suspension": "McPherson",
               "tyre": "pacejka87 (the thesis' tables)", "design": "lhs", "samples": 60, "range_mm": 10.0,
               "seed": 3, "factors": ["h3_dx_mm", "h4_dx_mm"], "convention": "iso"}  # fmt: skip
    md = _report(a, tmp_path, summary=summary)
    head = md[: md.index("## Findings")]
    assert head.startswith("# Steering performance against the suspension design factors: demo")
    for text in ("`demo` (problems/demo.toml)", "McPherson", "pacejka87", "Latin hypercube of 60 samples",
                 "±10 mm", "2 hardpoint offsets", "seed 3", "60 configurations: 55 analysed, 5 left out",
                 "3 of the analysed not centring", "rates per degree of slip angle"):  # fmt: skip
        assert text in head, text


def test_findings_are_numbered_sentences_with_numbers(plain):
    a, md = plain
    block = md[md.index("## Findings") :].split("\n## ")[0]
    findings = re.findall(r"(?m)^(\d+)\. (.+)$", block)
    assert 3 <= len(findings) <= FINDINGS
    assert [int(n) for n, _ in findings] == list(range(1, len(findings) + 1))
    for _, sentence in findings:
        assert sentence.endswith(".") and re.search(r"\d", sentence), sentence
    # the first finding is the strongest correlate, with its r, as the correlation table has it
    col = a.pearson.loc[a.factors, a.responses[0]]
    top = col.abs().idxmax()
    assert f"{top} correlates most with {a.responses[0]} (r = {col[top]:+.3f})" in findings[0][1]


def test_every_table_and_figure_has_a_numbered_caption_under_it(plain):
    _, md = plain
    lines = md.splitlines()
    tables = figures = 0
    for i, line in enumerate(lines):
        starts_table = line.startswith("|") and not lines[i - 1].startswith("|")
        ends_table = line.startswith("|") and (i + 1 == len(lines) or not lines[i + 1].startswith("|"))
        if ends_table:
            tables += 1
            assert lines[i + 1] == "" and lines[i + 2].startswith(f"Table {tables}. "), (i, lines[i + 2])
        if line.startswith("!["):
            figures += 1
            assert lines[i + 1] == "" and lines[i + 2].startswith(f"Figure {figures}. "), (i, lines[i + 2])
        assert not (starts_table and ends_table)  # a table has a head, a rule and rows
    assert tables >= 4 and figures >= 3
    assert len(re.findall(r"(?m)^Table \d+\. ", md)) == tables  # no caption without its table


# ----------------------------------------------------------------------------------------------
# the thesis' procedure as a labelled reproduction


def test_the_thesis_procedure_is_labelled_and_hides_aliased_estimates(tmp_path):
    a = analyze(synthetic_table(n=80), degree=1)
    resp = a.responses[0]
    t = a.model_tables[resp]
    # mark one linear term aliased, as vif() reports a term whose 1 - R² on the others is round-off
    # (thesis512's degree-4 model has dozens); the report must then print neither its estimate nor
    # the intercept's, which absorbs the linear terms' estimates times the factors' means
    term = next(c for c in t.index if c in a.factors)
    t.loc[term, "vif"] = np.inf
    md = _report(a, tmp_path)
    section = md[md.index("## Regression as the thesis did it") :].split("\n## ")[0]
    assert "as the thesis did it" in section
    for name in ("very bad (< 0.3)", "suspicious (> 0.85)"):
        assert name in section
    assert f"| {term} |" not in section and "| Intercept |" not in section
    assert f"1 of its {len(t) - 1} terms are aliased" in section and "nor the intercept's" in section
    others = [c for c in t.index if c not in (term, "Intercept")]
    assert all(f"| {c} |" in section for c in others)  # the rest are shown
    # the CSV keeps every estimate, the aliased one flagged
    csv = pd.read_csv(tmp_path / "models" / f"{resp}.csv", index_col=0)
    assert bool(csv.loc[term, "vif_aliased"]) and np.isfinite(csv.loc[term, "estimate"])
    # the R² classes appear in this section only, not beside other models
    assert "suspicious" not in md.replace(section, "")


def test_the_summary_of_a_results_directory(tmp_path):
    # read from the directory's problem.toml and manifest.json, without building the model
    import json
    import shutil

    from suspopt.io.sweep_results import sweep_summary

    assert sweep_summary(tmp_path) == {}  # a table copied without its directory: nothing to say
    shutil.copy("problems/thesis_vehicle.toml", tmp_path / "problem.toml")
    (tmp_path / "manifest.json").write_text(json.dumps({"design": "lhs", "samples": 12, "seed": 2}))
    s = sweep_summary(tmp_path)
    assert (s["problem"], s["suspension"], s["rear"]) == ("thesis_vehicle", "McPherson", "double wishbone")
    assert s["tyre"] == "pacejka87 (the thesis' tables)" and (s["design"], s["samples"]) == ("lhs", 12)
    shutil.copy("problems/thesis_mcpherson_mf61.toml", tmp_path / "problem.toml")
    s = sweep_summary(tmp_path)
    assert "rear" not in s and s["tyre"].startswith("mf61 (") and s["tyre"].endswith(".tir)")
