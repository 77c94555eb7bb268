"""Writing a :class:`~suspopt.statistics.cross_type.CrossType`: the study across suspension types as
CSV tables, a figure, report.md and report.html. The verdict comes first, the evidence after it.
Each section of the report is one function, returning its lines; every table and figure has a
numbered caption under it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from suspopt import corners
from suspopt.core.units import unit_of
from suspopt.figures.cross_type import out_of_type_prediction
from suspopt.report.markdown import Captions, md_table, write_md_html
from suspopt.statistics.cross_type import COLLINEAR_VIF, TRANSFER_R2, VERDICTS

RUNAWAY_R2 = -100.0  # an out-of-type R² below this, level removed: the prediction has left the data
SET_NAMES = {
    "design": "the design factors",
    "design+geometry": "the design factors with steering arm and roll-centre height",
    "design+geometry+gains": "the design factors with steering arm, roll-centre height, camber gain and bump steer",
}


def type_name(label) -> str:
    """How a population's label reads in a sentence: its corner type's label (McPherson, double
    wishbone), or the label itself."""
    label = str(label)
    return corners.get(label).label if label in corners.names() else label


def _on(label) -> str:
    """'McPherson', 'the double wishbone': the name as an object in a sentence (a proper name
    without the article)."""
    name = type_name(label)
    return name if str(label) in corners.names() and name[:1].isupper() else f"the {name}"


def _n(v: float) -> str:
    """A number for a sentence: 3 decimals, or 3 significant digits when it is large."""
    return f"{v:.3f}" if abs(v) < 1e3 else f"{v:.3g}"


def _unit(name: str) -> str:
    """The unit of ``name`` after a space (" N"), or nothing for a quantity without one."""
    return (" " + unit_of(name)) if unit_of(name) else ""


def write_cross_type_report(ct, out_dir, sources: dict | None = None) -> dict:
    """Write a :class:`~suspopt.statistics.cross_type.CrossType`: cross_type.csv (every out-of-type fit),
    pooled.csv (the pooled models), ranges.csv, cross_type_rows.csv (the analysed rows with their
    type and extra factors), cross_type.png, report.md and a self-contained report.html."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ct.transfer.to_csv(out / "cross_type.csv", index=False)
    ct.pooled.to_csv(out / "pooled.csv", index=False)
    ct.ranges.to_csv(out / "ranges.csv")
    ct.data.to_csv(out / "cross_type_rows.csv", index=False)
    figs = {"cross_type": _figure(ct, out)}
    cap = Captions()
    md = [
        *_header(ct, sources or {}),
        *_verdicts(ct, cap),
        *_populations(ct, cap),
        *_pooled(ct, cap),
        *_transfer(ct, cap),
    ]
    write_md_html(out, md, ct.notes)
    return figs


def _figure(ct, out: Path) -> Path:
    """The first response, out of type, at the lowest degree: every direction and factor set."""
    low = min(ct.degrees)
    predictions = {(src, dst, fs): p for (src, dst, fs, deg), p in ct.predictions.items() if deg == low}
    names = {lb: type_name(lb) for lb in ct.labels}
    return out_of_type_prediction(ct.data[ct.responses[0]], predictions, names, low, out / "cross_type.png")


def _directions(ct):
    """One row per ordered pair of types (design factors, lowest degree): its share of rows inside
    the fitted type's ranges."""
    t = ct.transfer
    return t[(t["factor_set"] == "design") & (t["degree"] == min(ct.degrees))].drop_duplicates(
        ["fitted_on", "predicts"]
    )


def _header(ct, sources: dict) -> list:
    md = ["# Steering performance across suspension types", ""]
    for lb in ct.labels:
        src = f" from {sources[lb]}" if lb in sources else ""
        md.append(
            f"- {type_name(lb)}{src}: {ct.n_rows[lb]} configurations, {ct.n_failed[lb]} left out because their "
            f"evaluation failed, {ct.n_rows[lb] - ct.n_failed[lb]} analysed."
        )
    md += ["", _summary(ct), ""]
    if ct.skipped:
        md += [" ".join(ct.skipped), ""]
    if ct.left_out:
        md += [
            "Left out of every model: " + "; ".join(f"{k} ({v})" for k, v in ct.left_out.items()) + ".",
            "",
        ]
    return md


def _summary(ct) -> str:
    """The thesis' hypothesis and what the verdicts say of it."""
    v, low, limit = ct.verdicts, min(ct.degrees), f"{TRANSFER_R2:g}"
    d1 = v[(v["degree"] == low) & (v["verdict"] != "does not hold") & (v["factor_set"] == "design")]
    return (
        f"The thesis' hypothesis, a relation between design factors and steering performance independent of the "
        f"suspension type, is tested here as: does the regression fitted on one type predict the other (R² ≥ {limit} "
        "both ways)? "
        + (
            f"It holds for {', '.join(v[v['verdict'] == 'holds']['response'].unique())} in at least one model. "
            if (v["verdict"] == "holds").any()
            else "It holds for no performance parameter in any model. "
        )
        + (
            f"With the level removed the degree-{low} models on the design factors carry over for "
            f"{', '.join(d1['response'])}: the slopes are shared, the level is not."
            if len(d1)
            else f"Even with the level removed, no degree-{low} model on the design factors carries over."
        )
    )


def _populations(ct, cap: Captions) -> list:
    """Section 2: how far the types' ranges overlap, how their problems differ, the ranges."""
    md = ["## 2. The populations", "", _ranges_reading(ct), ""]
    differences = _differences_reading(ct)
    if differences:
        md += [differences, "", md_table(ct.differences, 4), "",
               cap.table("The problem settings that differ between the sweeps."), ""]  # fmt: skip
    return md + [md_table(ct.ranges, 4), "",
                 cap.table("The range of every design factor in each type's analysed rows."), ""]  # fmt: skip


def _ranges_reading(ct) -> str:
    labels, inside = ct.labels, _directions(ct)
    share = "; ".join(
        f"{row.inside_range:.0%} of the {type_name(row.predicts)} rows lie inside the {type_name(row.fitted_on)} "
        "ranges of every design factor"
        for row in inside.itertuples()
    )
    apart = [
        f for f in ct.factors
        if all(
            ct.ranges.at[f, f"max_{a}"] < ct.ranges.at[f, f"min_{b}"]
            for a in labels for b in labels if a != b and labels.index(a) < labels.index(b)
        ) or all(
            ct.ranges.at[f, f"min_{a}"] > ct.ranges.at[f, f"max_{b}"]
            for a in labels for b in labels if a != b and labels.index(a) < labels.index(b)
        )
    ]  # fmt: skip
    text = (
        f"{share}. Every out-of-type prediction below is therefore "
        + ("largely " if inside["inside_range"].max() > 0 else "")
        + "an extrapolation"
        + (f": the types' ranges of {', '.join(apart)} do not even overlap." if apart else ".")
    )
    collinear = {lb: v for lb, v in ct.max_vif.items() if v > COLLINEAR_VIF}
    if collinear:
        text += (
            " Within "
            + " and ".join(f"the {type_name(lb)} (largest VIF {v:.3g})" for lb, v in collinear.items())
            + " the design factors are near-exact functions of one another: castor trail and scrub follow from "
            "castor, KPI, the two offsets at the wheel centre and the wheel radius. A model can then carry large "
            "opposite weights that cancel on its own type's rows and not on the other's; a set of independent "
            "factors (e.g. `--factors castor_deg,kpi_deg,kingpin_offset_wc_mm,castor_offset_wc_mm`) avoids that."
        )
    return text


def _differences_reading(ct) -> str | None:
    """The problem settings other than the linkage that differ between the types, if any."""
    if ct.differences is None:
        return None
    others = [k for k in ct.differences.index if k != "suspension.type"]
    if not others:
        return None
    return (
        "The sweeps' problems differ in more than the linkage: "
        + "; ".join(
            f"{k} " + " against ".join(f"{ct.differences.at[k, lb]} ({type_name(lb)})" for lb in ct.labels)
            for k in others
        )
        + ". The type indicator and any level shift below stand for all of these together (the "
        "front-axle mass, for one, scales every force), not for the linkage alone."
    )


def _pooled(ct, cap: Captions) -> list:
    """Section 3: the pooled models, with the type as a factor."""
    p, resp, low = ct.pooled, ct.responses[0], min(ct.degrees)
    row = p[(p["factor_set"] == "design") & (p["degree"] == low) & (p["response"] == resp)].iloc[0]
    effects = "; ".join(
        f"at equal design factors the {type_name(lb)} differs from {_on(ct.labels[0])} by {_n(row[f'{ind}_effect'])} "
        f"± {_n(row[f'{ind}_std_error'])}{_unit(resp)} (one standard error)"
        for lb, ind in ct.indicators.items()
    )
    slopes = (
        f"letting every coefficient differ by type raises it to {_n(row.r2_separate)} (F = {_n(row.f_slopes)}, "
        f"p = {row.p_slopes:.2g}"
        + (
            "; a simulation has no noise, so any systematic difference is significant: judge by the R² gained"
            if row.p_slopes < 0.05 else ""
        )
        + ")"
        if np.isfinite(row.f_slopes)
        else "the model with every coefficient free per type has too many terms for the rows"
    )  # fmt: skip
    reading = (
        f"Pooled over {' and '.join(type_name(lb) for lb in ct.labels)} ({row.n} rows), the degree-{low} model of "
        f"{resp} on the design factors reaches R² = {_n(row.r2_pooled)} without the type and {_n(row.r2_type)} with "
        f"an indicator per type ({effects}); {slopes}."
    )
    shown = [c for c in ct.pooled.columns if c not in ("n",)]
    caption = cap.table(
        "The pooled models: R² without the type, with an indicator per type (and cross-validated) and with "
        "every coefficient free per type; the indicators' effects and standard errors; the F test of the "
        "separate slopes."
    )
    return ["## 3. Pooled, with the suspension type as a factor", "", reading, "",
            md_table(ct.pooled[shown], 4, index=False), "", caption, ""]  # fmt: skip


DEFINITION = (
    "Out-of-type R² = 1 - SS_res / SS_tot over the predicted type's rows, SS_tot about that type's own mean: "
    "1 is a perfect prediction, 0 is no better than knowing the other type's mean, and it is negative when the "
    "model does worse than that mean (an offset in level alone makes it negative). 'With the level removed' "
    "shifts the prediction by its mean error first: what is left is whether the relation's shape, its slopes, "
    "carries over. The benchmark is the predicted type's own model of the same form, cross-validated. Models "
    "are of degree 1 and 2 only: degree 4 on eight factors has 494 terms, about one per row of a 512-row "
    "sweep, so it reproduces one type's rows and its high powers explode outside them."
)
TRANSFER_COLUMNS = ["fitted_on", "predicts", "factor_set", "degree", "response", "terms", "r2_in", "cv_r2_in",
                    "r2_out", "r2_out_shifted", "bias", "cv_r2_own"]  # fmt: skip


def _transfer(ct, cap: Captions) -> list:
    """Section 4: every model fitted on one type, predicting the other."""
    t = ct.transfer
    md = ["## 4. Fitted on one type, predicting the other", "", DEFINITION, ""]
    for rr in ct.responses:
        md += [f"### {rr}", ""]
        for fs in dict.fromkeys(t["factor_set"]):
            for deg in ct.degrees:
                g = t[(t["response"] == rr) & (t["factor_set"] == fs) & (t["degree"] == deg)]
                md += [
                    f"Degree {deg}, {SET_NAMES.get(fs, fs)}: "
                    + "; ".join(_transfer_sentence(row, _unit(rr)).rstrip(".") for row in g.itertuples())
                    + ".",
                    "",
                ]
    if len(set(t["factor_set"])) > 1:
        md += [_extra_reading(ct), ""]
    figure = cap.figure(
        f"{ct.responses[0]} predicted by the degree-{min(ct.degrees)} model fitted on the other type, against its "
        "simulated value: a row per direction, a column per factor set; the dashed line is a perfect prediction."
    )
    table = cap.table(
        "Every model fitted on one type and predicting the other: R² on its own rows (and cross-validated), "
        "out of type, out of type with the level removed, the mean error, and the predicted type's own model."
    )
    return md + ["![out-of-type prediction](cross_type.png)", "", figure, "",
                 md_table(t[TRANSFER_COLUMNS], 4, index=False), "", table, ""]  # fmt: skip


def _r2_words(v: float, other: str) -> str:
    if not np.isfinite(v):
        return "n/a (too few rows for its terms)"
    if v < 0:
        return f"{_n(v)} (negative: worse than the {other} rows' own mean)"
    return _n(v)


def _transfer_sentence(row, unit_bias: str) -> str:
    src, dst = _on(row.fitted_on), type_name(row.predicts)
    if not np.isfinite(row.r2_out):
        return f"Fitted on {src}, the model has more terms than half that type's rows; it is not fitted."
    runaway = (
        " (the fitted terms run away outside that type's ranges)" if row.r2_out_shifted < RUNAWAY_R2 else ""
    )
    return (
        f"fitted on {src} (R² {_n(row.r2_in)} there, cross-validated {_n(row.cv_r2_in)}), the model of "
        f"{row.response} predicts the {dst} with R² = {_r2_words(row.r2_out, dst)}; it is off by "
        f"{_n(row.bias)}{unit_bias} on average, and with that level removed R² = {_n(row.r2_out_shifted)}"
        f"{runaway}, against {_n(row.cv_r2_own)} for the {dst}'s own model (cross-validated)."
    )


def _extra_reading(ct) -> str:
    """What the factors beside the design factors change, for the first response at the lowest degree."""
    t, resp, low = ct.transfer, ct.responses[0], min(ct.degrees)
    parts = []
    for fs in dict.fromkeys(t["factor_set"]):
        g = t[(t["response"] == resp) & (t["factor_set"] == fs) & (t["degree"] == low)]
        parts.append(f"{fs}: " + " / ".join(_n(x) for x in g["r2_out"]) + " (level removed "
                     + " / ".join(_n(x) for x in g["r2_out_shifted"]) + ")")  # fmt: skip
    order = " / ".join(
        f"fitted on {_on(a)}" for a, b in _directions(ct)[["fitted_on", "predicts"]].itertuples(index=False)
    )
    return f"The extra factors, degree {low}, out-of-type R² of {resp} ({order}): {'; '.join(parts)}."


def _verdicts(ct, cap: Captions) -> list:
    """Section 1, the answer: the relations by verdict, and the verdicts as a table."""
    v, limit = ct.verdicts, f"{TRANSFER_R2:g}"
    md = ["## 1. What holds and what does not", ""]
    for verdict in ("holds", "holds one way", "holds up to a level shift", "does not hold"):
        rows = v[v["verdict"] == verdict]
        if len(rows):
            what = "; ".join(
                f"{row.response} (degree {row.degree}, {row.factor_set})" for row in rows.itertuples()
            )
            md += [f"{verdict.capitalize()} ({VERDICTS[verdict].format(limit=limit)}): {what}.", ""]
    table = v.pivot_table(
        index="response", columns=["factor_set", "degree"], values="verdict", aggfunc="first", sort=False
    )
    table.columns = [f"{fs}, degree {deg}" for fs, deg in table.columns]
    caption = cap.table("The verdict for each response, factor set and degree, as defined above.")
    return md + [md_table(table, 4), "", caption, ""]
