"""Writing an :class:`~suspopt.statistics.analysis.Analysis`: CSV tables, figures, report.md and
report.html.

Everything shown is computed by :func:`~suspopt.statistics.analysis.analyze`; this module only
formats it and has it drawn. Each section of the report is one function, returning its lines.
The report across suspension types is :mod:`suspopt.report.cross_type`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from suspopt.figures import analysis as figures
from suspopt.report.cross_type import write_cross_type_report
from suspopt.report.markdown import VIF_ALIASED, md_table, write_md_html
from suspopt.statistics.analysis import level_min_rows

__all__ = ["write_cross_type_report", "write_report"]  # the first for the command line


def write_report(a, out_dir, source: str = "") -> dict:
    """Write every table (CSV), figure (PNG), report.md and a self-contained report.html.

    Returns the figures drawn: name -> path.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    _write_tables(a, out)
    figs = _figures(a, out)
    md = [
        *_header(a, source),
        *_correlations(a),
        *_thesis_models(a),
        *_castor_trail(a, figs),
        *_castor_levels(a, figs),
        *_local(a),
        *_sobol(a),
        *_extended(a),
        *_against_thesis(a),
        *_not_computed(a),
    ]
    write_md_html(out, md, a.notes)
    return figs


def _finite_vifs(t: pd.DataFrame) -> pd.DataFrame:
    """A table for CSV with no ``inf``: an infinite VIF (an aliased term, or one whose VIF is
    meaningless beyond VIF_LIMIT) is written empty and marked in a ``..._aliased`` column."""
    t = t.copy()
    for col in [c for c in t.columns if c in ("vif", "max_vif")]:
        values = t[col].to_numpy(float)
        t[f"{col}_aliased"] = np.isinf(values)
        t[col] = np.where(np.isinf(values), np.nan, values)
    return t


def _write_tables(a, out: Path) -> None:
    (out / "models").mkdir(exist_ok=True)
    a.pearson.to_csv(out / "pearson.csv")
    _finite_vifs(a.models).to_csv(out / "models.csv")
    for resp, t in a.model_tables.items():
        _finite_vifs(t).to_csv(out / "models" / f"{resp}.csv")
    a.castor_trail.to_csv(out / "castor_trail.csv")
    _finite_vifs(a.castor_levels).to_csv(out / "castor_levels.csv", index=False)
    for name in ("local", "sobol", "extended"):
        t = getattr(a, name)
        if t is not None:
            t.to_csv(out / f"{name}.csv", index=name == "local")


def _figures(a, out: Path) -> dict:
    """Draw the figures the analysis has data for: name -> path."""
    ok, resp = a.data, a.responses[0]
    figs = {"pearson": figures.pearson_matrix(a.pearson, out / "pearson.png")}
    shown = [f for f in ("castor_deg", "castor_trail_mm") if f in ok]
    if shown:
        figs["scatter_castor"] = figures.castor_trail_scatter(
            ok, shown, resp, out / "scatter_castor_trail.png"
        )
    if {"kingpin_offset_wc_mm", "scrub_radius_mm"} <= set(ok.columns):
        figs["scatter_kpo"] = figures.kingpin_offsets(ok, out / "scatter_kpo.png")
    if a.castor_trail_prediction is not None:
        figs["castor_trail_model"] = figures.castor_trail_model(
            ok, resp, a.castor_trail_prediction, a.castor_trail_factors, a.castor_trail_surface,
            out / "castor_trail_model.png",
        )  # fmt: skip
    if a.castor_level_prediction is not None:
        figs["castor_levels"] = figures.castor_levels(
            ok, resp, a.castor_levels["level"], a.castor_level_labels, a.castor_level_prediction,
            out / "castor_levels.png",
        )  # fmt: skip
    if a.local is not None:
        figs["local"] = figures.local_sensitivity(a.local, out / "local_sensitivity.png")
    if a.sobol is not None and len(a.sobol):
        figs["sobol"] = figures.sobol_indices(a.sobol, out / "sobol.png")
    return figs


def _header(a, source: str) -> list:
    md = [
        "# Steering performance against suspension design factors",
        "",
        f"Sweep: {source}. {a.n_rows} configurations, {a.n_failed} left out because their evaluation "
        f"failed (converged = false), {a.n_rows - a.n_failed} analysed.",
        "",
    ]
    if not a.with_model:
        md += [f"This analysis reads the table only. {' '.join(a.skipped)}", ""]
    return md


def _determinant(a, block: str, digits: int = 3) -> str:
    """The determinant of a Pearson block in words: a number, or singular to working precision."""
    det = a.det_sdf if block == "sdf" else a.det_spp
    names = a.factors if block == "sdf" else a.responses
    if len(names) == 1:
        return f"1 (a single {'design factor' if block == 'sdf' else 'performance parameter'})"
    if not a.singular.get(block):
        return f"{det:.{digits}g}"
    pairs = [f"{x} and {y}" for x, y, _ in a.proportional if x in names and y in names]
    why = (
        f"{'; '.join(pairs)} are each a fixed linear function of the other, |r| = 1 to 9 digits"
        if pairs
        else "some of them are linear combinations of the others"
    )
    return f"zero to working precision (computed {det:.2g}, which is round-off: {why})"


def _correlations(a) -> list:
    """Section 1: the Pearson matrix, what it leaves out, and its blocks' determinants."""
    p, resp = a.pearson, a.responses[0]
    top = p.loc[a.factors, resp].abs().sort_values(ascending=False)
    f0 = top.index[0]
    reading = (
        f"Of the design factors, {f0} correlates most with {resp} (r = {p.loc[f0, resp]:.3f})"
        + (f", then {top.index[1]} (r = {p.loc[top.index[1], resp]:.3f})" if len(top) > 1 else "")
        + f". The determinant of the design-factor block is {_determinant(a, 'sdf')} and that of the "
        f"performance block {_determinant(a, 'spp')}: values near zero mean the factors (and the performance "
        "parameters) are strongly collinear, so single coefficients are hard to interpret even where the fit "
        "is good."
    )
    md = ["## 1. Correlations (thesis Table 5.4)", "", reading, ""]
    if a.constant:
        md += [
            "Left out of the correlations and every model because they do not vary over the analysed rows "
            "(a constant has no correlation with anything): "
            + ", ".join(f"{c} (= {v:.6g} on every row)" for c, v in a.constant.items())
            + ".",
            "",
        ]
    return md + [
        md_table(a.pearson, 3),
        "",
        f"Determinant of the design-factor block: {_determinant(a, 'sdf', 4)}; of the performance block: "
        f"{_determinant(a, 'spp', 4)}.",
        "",
        "![Pearson matrix](pearson.png)",
        "",
    ]


def _thesis_models(a) -> list:
    """Section 2: the thesis' eliminated polynomials (Tables 5.2, 5.3)."""
    m, resp = a.models, a.responses[0]
    reading = (
        f"With every monomial of the centred factors up to degree {int(m['degree'].max())} and backward "
        f"elimination, the in-sample R² of {resp} is {m.loc[resp, 'r2']:.3f} ({m.loc[resp, 'r2_class']}) and the "
        f"cross-validated R² {m.loc[resp, 'cv_r2']:.3f}. A large gap between the two would mean the many terms "
        "fit noise of this particular population rather than the physics."
    )
    if any(np.isinf(t["vif"]).any() for t in a.model_tables.values()):
        reading += (
            f" A VIF shown as {VIF_ALIASED} belongs to a term that is a linear combination of the other terms "
            "to within round-off (1 - R² of that term on the others below 1e-12); its computed value would be "
            "noise, possibly below 1 or negative."
        )
    return [
        "## 2. Regression as the thesis did it (Tables 5.2, 5.3)",
        "",
        reading,
        "",
        md_table(a.models.drop(columns=["n"]), 4),
        "",
        f"Parameter estimates of {resp} (thesis Table 5.3; all models in models/*.csv):",
        "",
        md_table(a.model_tables[resp].head(40), 4),
        "",
        "R² classes (thesis Table 5.2): < 0.3 very bad, 0.3-0.4 bad, 0.4-0.5 regular, 0.5-0.85 good, > 0.85 suspicious.",
        "",
    ]


def _castor_trail(a, figs: dict) -> list:
    """Section 3: the model on castor and castor trail alone (Figures 6.1-6.3)."""
    ct, resp = a.castor_trail, a.responses[0]
    if a.castor_trail_table is None:
        reading = (
            "Neither castor nor castor trail varies over the analysed rows (or the table has neither), so "
            "there is no model on them alone."
        )
    else:
        alone = (
            "Castor and castor trail alone explain"
            if len(a.castor_trail_factors) == 2
            else f"Only {a.castor_trail_factors[0]} of the two varies here; alone it explains"
        )
        reading = (
            f"{alone} R² = {ct.loc[resp, 'r2']:.3f} of {resp} (cross-validated {ct.loc[resp, 'cv_r2']:.3f}); "
            "the thesis found 0.25 for its maximum rack force."
        )
    md = ["## 3. Castor and castor trail alone (Figures 6.1-6.3)", "", reading, ""]
    if a.castor_trail_table is not None:
        md += [md_table(a.castor_trail, 4), "", md_table(a.castor_trail_table, 4), ""]
    return md + [
        "![scatter](scatter_castor_trail.png)" if "scatter_castor" in figs else "",
        "",
        "![model](castor_trail_model.png)" if "castor_trail_model" in figs else "",
        "",
    ]


def _castor_levels(a, figs: dict) -> list:
    """Section 4: the models split by castor level (Figure 5.5), and the kingpin offsets (Figure 6.4)."""
    return [
        "## 4. Split by castor level (Figure 5.5)",
        "",
        _levels_reading(a),
        "",
        md_table(a.castor_levels, 4, index=False) if len(a.castor_levels) else "",
        "",
        "![levels](castor_levels.png)" if "castor_levels" in figs else "",
        "",
        "![kingpin offsets](scatter_kpo.png)" if "scatter_kpo" in figs else "",
        "",
    ]


def _levels_reading(a) -> str:
    if not len(a.castor_levels):
        if "castor_deg" in a.constant or "castor_deg" not in a.data.columns:
            return "Castor does not vary in this sweep, so there are no castor levels to split it by."
        if a.castor_level_labels is None:
            return (
                "Castor did not split into levels: its values over the analysed rows show neither clear gaps "
                "nor enough distinct values for three equal groups, so there are no per-level models."
            )
        return (
            f"Castor splits into {int(a.castor_level_labels.nunique())} levels, but none holds enough rows "
            f"(at least {level_min_rows(a.factors)}) for a model on all design factors."
        )
    cl = a.castor_levels
    vifs = (
        f"VIFs above {VIF_ALIASED[1:]} in at least one level (a factor there is a linear combination of the "
        "others to within round-off)"
        if np.isinf(cl["max_vif"]).any()
        else f"VIFs up to {cl['max_vif'].max():.3g}"
    )
    n_levels, n_fit = int(a.castor_level_labels.nunique()), len(cl)
    split = (
        f"Split into {n_levels} castor levels, the linear models"
        if n_fit == n_levels
        else f"Castor splits into {n_levels} levels, {n_fit} of them with enough rows for a model; the "
        + ("linear models" if n_fit > 1 else "linear model")
    )
    r2 = f"{cl['r2'].min():.3f} to {cl['r2'].max():.3f}" if n_fit > 1 else f"{cl['r2'].iloc[0]:.3f}"
    return (
        f"{split} on all design factors {'reach' if n_fit > 1 else 'reaches'} R² {r2}, with {vifs}: within a level the factors are "
        "nearly linear combinations of each other, as the thesis warned."
    )


def _local(a) -> list:
    """Section 5: the exact local sensitivities at the base design."""
    if a.local is None:
        return []
    v = a.local.loc["max_rack_force_N"].abs().sort_values(ascending=False)
    reading = (
        f"At the base design the maximum rack force is most sensitive to {v.index[0]} "
        f"({a.local.loc['max_rack_force_N', v.index[0]]:+.2f} N/mm), {v.index[1]} "
        f"({a.local.loc['max_rack_force_N', v.index[1]]:+.2f} N/mm) and {v.index[2]} "
        f"({a.local.loc['max_rack_force_N', v.index[2]]:+.2f} N/mm). These are exact derivatives through "
        "the kinematics, not regression estimates."
    )
    return ["## 5. Exact local sensitivities at the base design", "", reading, "",
            md_table(a.local.T, 4), "", "![local](local_sensitivity.png)", ""]  # fmt: skip


def _sobol(a) -> list:
    """Section 6: the Sobol indices over the sweep's range."""
    if a.sobol is None or not len(a.sobol):
        return []
    resp = a.responses[0]
    s = a.sobol[a.sobol["response"] == resp].sort_values("ST", ascending=False)
    second = f" and {s['factor'].iloc[1]} {s['ST'].iloc[1]:.3f}" if len(s) > 1 else ""
    reading = (
        f"Over the sweep's range, {s['factor'].iloc[0]} carries a total Sobol index of {s['ST'].iloc[0]:.3f} "
        f"for {resp}{second}; the sum of first-order indices is "
        f"{s['S1'].sum():.3f}, so {'little' if s['S1'].sum() > 0.9 else 'a share'} of the variance comes from "
        "interactions between offsets."
    )
    return ["## 6. Global sensitivity (Sobol indices)", "", reading, "",
            md_table(a.sobol, 3, index=False), "", "![sobol](sobol.png)", ""]  # fmt: skip


def _extended(a) -> list:
    """Section 7: the extended factor set, on the sweep and on a random population."""
    if a.extended is None or not len(a.extended):
        return []
    resp = a.responses[0]
    e = a.extended[(a.extended["degree"] == 1) & (a.extended["response"] == resp)]
    parts = [f"{row.population}: R² {row.r2_sdf:.3f} -> {row.r2_extended:.3f}" for row in e.itertuples()]
    reading = (
        "Adding steering arm, roll-centre height, camber gain and bump steer to the "
        f"{'six' if len(a.factors) == 6 else len(a.factors)} steering-axis factors (linear models of {resp}) changes R² as follows: "
        f"{'; '.join(parts)}."
    )
    return ["## 7. Extended factors and a random population", "", reading, "",
            md_table(a.extended, 4, index=False), ""]  # fmt: skip


def _against_thesis(a) -> list:
    """Section 8: the design factors in both conventions, beside the thesis' Table 5.4 for its design."""
    tc = a.thesis_comparison
    if not tc:
        return []
    md = ["## 8. Against the thesis", "", _thesis_lead(a) + _trail_reading(a), ""]
    for caption, key in (
        ("Published (thesis Table 5.4, design-factor block):", "published"),
        ("Reproduced here with the thesis convention:", "thesis"),
        (
            "The same rows with the iso convention (corrected castor trail, signed lateral offsets):",
            "iso",
        ),
        (
            "Correlation of castor trail with each performance parameter, thesis formula against iso:",
            "trail",
        ),
    ):
        if key in tc:
            md += [caption, "", md_table(tc[key], 3), ""]
    return md


def _thesis_lead(a) -> str:
    tc = a.thesis_comparison
    if "published" not in tc:
        return (
            "This sweep is not the thesis' design (thesis512: the eight thesis offsets in two phases, at -r or 0 "
            "and at 0 or +r), so it is not compared with the published Table 5.4; below are its own rows' "
            "design factors in both conventions."
        )
    common = [f for f in tc["published"].index if f in tc["thesis"].index]
    reproduced = tc["thesis"].loc[common, common].round(3)
    diff = float((reproduced - tc["published"].loc[common, common]).abs().to_numpy().max())
    rng = ""
    if a.design_range_mm != 10:
        rng = (
            f" (the thesis swept +-10 mm, this sweep +-{a.design_range_mm:g} mm, so expect differences "
            "beyond rounding)"
        )
    return (
        f"This is the thesis' design (thesis512){rng}. With the thesis convention the design-factor block "
        f"matches the published Table 5.4 to within {diff:.3f}."
    )


def _trail_reading(a) -> str:
    tc = a.thesis_comparison
    trail = (
        f" The corrected (iso) castor trail averages {tc['trail_mean_mm'][1]:.2f} mm against the "
        f"thesis formula's {tc['trail_mean_mm'][0]:.2f} mm"
    )
    if "trail" not in tc:
        return trail + "; castor trail does not vary over these rows."
    return trail + (
        f"; the two correlate at r = {tc['trail_agreement']:.3f} over these rows, and their correlations "
        f"with {a.responses[0]} are {tc['trail'].iloc[0, 1]:.3f} (iso) and {tc['trail'].iloc[0, 0]:.3f} (thesis "
        "formula)."
    )


def _not_computed(a) -> list:
    """The parts the model could not give, when it ran (without it the header says so)."""
    if not (a.with_model and a.skipped):
        return []
    return ["## Not computed", "", *[line for s in a.skipped for line in (s, "")]]
