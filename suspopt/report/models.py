"""The report's recommended models and castor levels: Markdown sections, CSV tables and figures.

Each section takes the :class:`~suspopt.statistics.analysis.Analysis`, the figures drawn (name ->
path, from :func:`draw_figures`) and the report's :class:`~suspopt.report.markdown.Captions`, and
returns its Markdown lines.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from suspopt.core.units import unit_of
from suspopt.figures import analysis as figures
from suspopt.report.markdown import VIF_ALIASED, md_table
from suspopt.statistics.levels import GAP_TO_WIDTH, MIN_SHARE, PD_POINTS
from suspopt.statistics.selection import ALIAS_TOL, MAX_DEGREE, VIF_MAX

SUMMARY_COLUMNS = ["unit", "degree", "terms", "r2", "cv_r2", "rmse_cv", "cond", "max_vif"]
SHOWN_ALIASED_DEGREE = 2  # aliased terms up to this degree are named in the report, the rest counted


def _num(value: float) -> str:
    """Three significant digits, never in exponent form (2000, 67.4, 0.00676)."""
    return np.format_float_positional(value, precision=3, unique=False, fractional=False, trim="-")


def _pm(value: float, unit: str) -> str:
    return f"±{_num(value)} {unit}".rstrip()


def _level_text(row) -> str:
    return f"{_castor_range(row.castor_min_deg, row.castor_max_deg)} (n = {int(row.n)})"


def _castor_range(low: float, high: float) -> str:
    """A castor level's range to two decimals; one value when they print alike."""
    lo, hi = f"{low:.2f}", f"{high:.2f}"
    return f"{lo}°" if lo == hi else f"{lo}–{hi}°"


def _image(figs: dict, name: str, alt: str) -> str:
    return f"![{alt}]({Path(figs[name]).name})"


def findings(a) -> list:
    """Up to two one-sentence findings with their numbers: the first response's recommended model,
    and its castor levels or the factor it depends on most."""
    out = []
    resp = a.responses[0]
    m = a.recommended.get(resp)
    if m is not None:
        against = ""
        if resp in a.models.index:
            t = a.models.loc[resp]
            against = (
                f", against {t['cv_r2']:.3f} for the thesis' eliminated degree-{int(t['degree'])} polynomial "
                f"with {int(t['terms'])} terms"
            )
        out.append(
            f"The recommended model of {resp} (degree {m.degree}, {m.terms} terms) predicts it to "
            f"{_pm(m.rmse_cv, m.unit)} out of sample (5-fold CV R² {m.cv_r2:.3f}{against})."
        )
    if len(a.castor_levels):
        levels = [_level_text(r) for r in a.castor_levels.itertuples()]
        out.append(f"Castor falls into {len(levels)} levels: {_join(levels)}.")
    elif a.partial_dependence is not None:
        f, span = _largest_dependence(a.partial_dependence)
        out.append(
            f"Castor forms no levels here (a continuous design); averaged over the rows, {resp} moves most "
            f"with {f}: by {_num(span)} {unit_of(resp)} across its range."
        )
    return out


def _join(items: list) -> str:
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def _largest_dependence(pd_table: pd.DataFrame) -> tuple[str, float]:
    span = pd_table.groupby("factor", sort=False)["prediction"].agg(lambda v: v.max() - v.min())
    return str(span.idxmax()), float(span.max())


def recommended_section(a, figs: dict, cap, heading: str = "## Recommended models") -> list:
    """The models chosen by cross-validation: a reading, the summary of every response, the
    coefficients of the first response and how its degree and size were chosen."""
    md = [heading, ""]
    resp = a.responses[0]
    m = a.recommended.get(resp)
    if m is None:
        return md + ["No recommended models: the analysed rows are too few for a linear model on the "
                     "design factors.", ""]  # fmt: skip
    md += [_reading(a, m), ""]
    summary = a.recommended_summary[SUMMARY_COLUMNS].rename(columns={
        "r2": "R²", "cv_r2": "CV R²", "rmse_cv": "CV RMSE", "cond": "condition number", "max_vif": "max VIF"})  # fmt: skip
    md += [
        md_table(summary, 4), "",
        cap.table(
            "Recommended model of each performance parameter: its degree and number of terms, in-sample R², "
            "5-fold cross-validated R² and the RMSE of those out-of-sample predictions (in the unit shown), "
            "the condition number of its design matrix and its largest VIF."
        ), "",
    ]  # fmt: skip
    table = m.table.copy()
    order = table.drop(index="Intercept")["std_estimate"].abs().sort_values(ascending=False).index
    table = table.loc[["Intercept", *order]].rename_axis("term").rename(columns={
        "estimate": f"estimate [{m.unit}/unit]" if m.unit else "estimate", "std_error": "std error",
        "std_estimate": f"per 1 sd [{m.unit}]" if m.unit else "per 1 sd"})  # fmt: skip
    md += [
        md_table(table, 4), "",
        cap.table(
            f"Coefficients of the recommended model of {resp}, largest effect first. The estimate and its "
            f"standard error are per unit of each monomial of the centred physical factors (the intercept is "
            f"{resp} at the factors' means); 'per 1 sd' is the change in {resp} for one standard deviation "
            "of each factor in the term, the number to compare terms by. All responses: recommended/*.csv."
        ), "",
        _aliased_sentence(m), "",
        md_table(_path_summary(m.path), 4, index=False), "",
        cap.table(
            f"How the model of {resp} was chosen: per highest degree, the candidates fitted, the best "
            "PRESS R² (leave-one-out) of its backward-elimination path and the terms there, and the fewest "
            "terms whose PRESS is within one standard error of the best of all degrees (the rule; '*' marks "
            "the model chosen)."
        ), "",
    ]  # fmt: skip
    return md


def _reading(a, m) -> str:
    resp = m.response
    text = (
        f"For {resp}, the model that predicts best out of sample with the fewest terms is of degree "
        f"{m.degree} with {m.terms} terms: it predicts {resp} to {_pm(m.rmse_cv, m.unit)} (RMSE of its 5-fold "
        f"cross-validated predictions; CV R² {m.cv_r2:.3f}, in-sample R² {m.r2:.3f})."
    )
    if resp in a.models.index:
        t = a.models.loc[resp]
        text += (
            f" The thesis' procedure (section on the thesis' regression) keeps {int(t['terms'])} terms for a CV "
            f"R² of {t['cv_r2']:.3f}."
        )
    return text + (
        f" It is fitted on the standardised factors, so it is well conditioned: condition number "
        f"{_num(m.cond)}, largest VIF {_num(m.max_vif)} (no candidate above {_sci(VIF_MAX)}). Among the monomials up "
        f"to degree {MAX_DEGREE}, {len(m.aliased)} are aliased (1 - R² on the terms before them below "
        f"{_sci(ALIAS_TOL)}) and not fitted. The degree and terms were chosen by backward elimination per degree, "
        "each model scored by its PRESS (leave-one-out error), and the fewest terms whose PRESS is within one "
        "standard error of the best taken."
    )


def _sci(v: float) -> str:
    """A power of ten as 1e6, 1e-6."""
    mantissa, exponent = f"{v:.0e}".split("e")
    return f"{mantissa}e{int(exponent)}"


def _aliased_sentence(m) -> str:
    if not m.aliased:
        return "No monomial is aliased: every candidate was fitted."
    low = [(t, w) for t, w in m.aliased.items() if _degree(t) <= SHOWN_ALIASED_DEGREE]
    # term names in code spans: their '*' would otherwise be read as emphasis
    named = [f"`{t}` (with {' and '.join(f'`{x}`' for x in w)})" if w else f"`{t}`" for t, w in low]
    rest = len(m.aliased) - len(low)
    tail = f"; and {rest} of degree {SHOWN_ALIASED_DEGREE + 1} or more" if rest else ""
    listing = "; ".join(named) if named else f"none of degree {SHOWN_ALIASED_DEGREE} or less"
    return (
        f"Aliased and not fitted, each with the kept terms it is mostly a combination of: {listing}{tail} "
        "(all in recommended_aliased.csv)."
    )


def _degree(term: str) -> int:
    return sum(int(p.partition("^")[2] or 1) for p in term.split("*"))


def _path_summary(path: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for d, p in path.groupby("degree"):
        top = p.loc[p["press_r2"].idxmax()]
        rows.append({
            "degree": int(d), "candidates": int(p["terms"].max()), "best PRESS R²": top["press_r2"],
            "terms at best": int(top["terms"]),
            "chosen": f"* {int(p.loc[p['chosen'], 'terms'].iloc[0])} terms" if p["chosen"].any() else "",
        })  # fmt: skip
    return pd.DataFrame(rows)


def levels_section(a, figs: dict, cap, heading: str = "## Castor levels") -> list:
    """The castor levels with their ranges, counts and per-level models; on a continuous design the
    partial dependence of the first response on each factor instead."""
    md = [heading, ""]
    resp = a.responses[0]
    rule = (
        f"levels are groups of castor values separated by gaps at least {GAP_TO_WIDTH:g} times the width of "
        f"either group beside them, each holding at least {MIN_SHARE:.0%} of the rows"
    )
    if "castor_deg" not in a.data.columns or "castor_deg" in a.constant:
        return md + ["Castor does not vary in this sweep, so there are no castor levels.", ""]
    if a.castor_level_labels is not None:
        counts = a.castor_level_labels.value_counts().sort_index()
        castor = a.data["castor_deg"].groupby(a.castor_level_labels)
        ranges = [f"{_castor_range(castor.min()[lv], castor.max()[lv])} (n = {int(counts[lv])})"
                  for lv in counts.index]  # fmt: skip
        md += [
            f"Castor falls into {len(ranges)} levels ({rule}): {_join(ranges)}. Within each level, "
            f"{resp} is modelled linearly on all design factors.", "",
        ]  # fmt: skip
        if len(a.castor_levels):
            md += [
                md_table(a.castor_levels, 4, index=False), "",
                cap.table(
                    f"Linear models of {resp} on all design factors within each castor level: the level's "
                    "castor range and row count, R², adjusted and 5-fold CV R², and its largest VIF "
                    f"({VIF_ALIASED}: a factor is a linear combination of the others within the level)."
                ), "",
            ]  # fmt: skip
        if "castor_levels" in figs:
            md += [
                _image(figs, "castor_levels", "castor levels"), "",
                cap.figure(f"Predicted against simulated {resp}, each castor level from its own linear model."),
                "",
            ]  # fmt: skip
        return md
    md += [f"Castor forms no levels here: its values show no such gaps ({rule}), as on a continuous design.", ""]
    if a.partial_dependence is None:
        return md
    f, span = _largest_dependence(a.partial_dependence)
    md += [
        f"Instead, the partial dependence of {resp} on each design factor from its recommended model: the mean "
        f"prediction over the analysed rows with that factor set to each of {PD_POINTS} values over its range. "
        f"{resp} moves most with {f}, by {_num(span)} {unit_of(resp)} across its range.", "",
    ]  # fmt: skip
    if "partial_dependence" in figs:
        m = a.recommended[resp]
        absent = [f for i, f in enumerate(m.factors) if not any(p[i] for p in m.powers)]
        one = len(absent) == 1
        flat = (
            f" {_join(absent)} {'is' if one else 'are'} in no term of the model, so {'its line is' if one else 'their lines are'} "
            f"flat: what {'it does' if one else 'they do'} is carried by the factors {'it is' if one else 'they are'} "
            "nearly a combination of."
            if absent else ""
        )
        md += [
            _image(figs, "partial_dependence", "partial dependence"), "",
            cap.figure(
                f"Partial dependence of {resp} on each design factor (recommended model); the ticks along the "
                f"axis are the analysed rows.{flat}"
            ), "",
        ]  # fmt: skip
    return md


def write_tables(a, out_dir) -> None:
    """recommended.csv (one row per response), recommended/<response>.csv (coefficients),
    recommended/<response>_path.csv (every model scored) and recommended_aliased.csv."""
    if not a.recommended:
        return
    out = Path(out_dir)
    (out / "recommended").mkdir(parents=True, exist_ok=True)
    a.recommended_summary.to_csv(out / "recommended.csv")
    for resp, m in a.recommended.items():
        m.table.to_csv(out / "recommended" / f"{resp}.csv", index_label="term")
        m.path.to_csv(out / "recommended" / f"{resp}_path.csv", index=False)
    aliased = next(iter(a.recommended.values())).aliased
    pd.DataFrame(
        [{"term": t, "mostly_1": w[0] if w else "", "mostly_2": w[1] if len(w) > 1 else ""}
         for t, w in aliased.items()], columns=["term", "mostly_1", "mostly_2"],
    ).to_csv(out / "recommended_aliased.csv", index=False)  # fmt: skip


def draw_figures(a, out_dir) -> dict:
    """The castor-level and partial-dependence figures the analysis has data for: name -> path."""
    out, resp = Path(out_dir), a.responses[0]
    figs = {}
    if a.castor_level_prediction is not None:
        figs["castor_levels"] = figures.castor_levels(
            a.data, resp, a.castor_levels["level"], a.castor_level_labels, a.castor_level_prediction,
            out / "castor_levels.png",
        )  # fmt: skip
    if a.partial_dependence is not None:
        figs["partial_dependence"] = figures.partial_dependence(
            a.partial_dependence, a.data, resp, unit_of(resp), out / "partial_dependence.png"
        )
    return figs
