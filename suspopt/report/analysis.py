"""Writing an :class:`~suspopt.analysis.Analysis`: CSV tables, figures, report.md, report.html.

Everything shown is computed by :func:`~suspopt.analysis.analyze`; this module only formats it
and draws it.
"""

from __future__ import annotations

import base64
import html
import re
from pathlib import Path

import numpy as np
import pandas as pd

from suspopt.core.units import unit_of
from suspopt.figures.curves import _save, new_figure
from suspopt.statistics.regression import VIF_LIMIT

VIF_COLUMNS = ("vif", "max_vif")
VIF_ALIASED = f">{VIF_LIMIT:.0e}".replace("e+", "e")  # how an infinite (aliased) VIF is shown


def _fmt(df: pd.DataFrame, digits: int = 4) -> pd.DataFrame:
    def cell(v):
        if isinstance(v, float | np.floating):
            if not np.isfinite(v):
                return "" if np.isnan(v) else str(v)
            return f"{v:.{digits}g}" if abs(v) < 1e-3 or abs(v) >= 1e5 else f"{v:.{digits}f}"
        return str(v)

    shown = df.map(cell)
    for c in VIF_COLUMNS:
        if c in df.columns:
            shown.loc[np.isinf(df[c].to_numpy(float)), c] = VIF_ALIASED
    return shown


def md_table(df: pd.DataFrame, digits: int = 4, index: bool = True) -> str:
    d = _fmt(df, digits)
    if index:
        d = d.reset_index()
    head = "| " + " | ".join(map(str, d.columns)) + " |"
    rule = "|" + "|".join("---" for _ in d.columns) + "|"
    rows = ["| " + " | ".join(map(str, r)) + " |" for r in d.to_numpy()]
    return "\n".join([head, rule, *rows])


# ----------------------------------------------------------------------------------------------
# figures


def _figures(a, out: Path) -> dict:
    ok = a.data
    figs = {}
    resp = a.responses[0]
    # Pearson heatmap
    fig, ax = new_figure(figsize=(8, 6.6))
    im = ax.imshow(a.pearson.to_numpy(), vmin=-1, vmax=1, cmap="RdBu_r")
    names = list(a.pearson.columns)
    ax.set_xticks(range(len(names)), names, rotation=70, ha="right", fontsize=7)
    ax.set_yticks(range(len(names)), names, fontsize=7)
    for i in range(len(names)):
        for j in range(len(names)):
            ax.text(j, i, f"{a.pearson.iat[i, j]:.2f}", ha="center", va="center", fontsize=5.5)
    fig.colorbar(im, ax=ax, shrink=0.8)
    ax.set_title("Pearson matrix of design factors and performance (thesis Table 5.4)", fontsize=9)
    figs["pearson"] = _save(fig, out / "pearson.png", tight=True)
    # scatter plots: Figures 5.4, 6.1, 6.4
    shown = [f for f in ("castor_deg", "castor_trail_mm") if f in ok]
    if shown:
        fig, axes = new_figure(1, len(shown), figsize=(5 * len(shown), 4), squeeze=False)
        for ax, f in zip(axes[0], shown, strict=True):
            ax.scatter(ok[f], ok[resp], s=8, alpha=0.6)
            ax.set_xlabel(f)
            ax.set_ylabel(resp)
            ax.grid(alpha=0.4)
        fig.suptitle("Castor and castor trail against the first response (thesis Figures 5.4, 6.1)")
        figs["scatter_castor"] = _save(fig, out / "scatter_castor_trail.png", tight=True)
    if {"kingpin_offset_wc_mm", "scrub_radius_mm"} <= set(ok.columns):
        fig, ax = new_figure(figsize=(5.5, 4.2))
        ax.scatter(ok["kingpin_offset_wc_mm"], ok["scrub_radius_mm"], s=8, alpha=0.6)
        ax.set_xlabel("kingpin_offset_wc_mm")
        ax.set_ylabel("scrub_radius_mm (kingpin offset at ground)")
        ax.set_title("Kingpin offsets at the wheel centre and at the ground (Figure 6.4)", fontsize=9)
        ax.grid(alpha=0.4)
        figs["scatter_kpo"] = _save(fig, out / "scatter_kpo.png", tight=True)
    # castor + trail model: Figures 6.2 and 6.3
    if a.castor_trail_prediction is not None:
        pred, surface = a.castor_trail_prediction, a.castor_trail_surface
        fig, axes = new_figure(1, 2 if surface else 1, figsize=(11 if surface else 5.5, 4.4), squeeze=False)
        axes = axes[0]
        axes[0].scatter(pred, ok[resp], s=8, alpha=0.6)
        lim = [min(pred.min(), ok[resp].min()), max(pred.max(), ok[resp].max())]
        axes[0].plot(lim, lim, "k--", lw=1)
        axes[0].set_xlabel(f"predicted {resp} ({', '.join(a.castor_trail_factors)})")
        axes[0].set_ylabel(f"simulated {resp}")
        axes[0].grid(alpha=0.4)
        if surface:
            cs = axes[1].contourf(surface["castor_deg"], surface["castor_trail_mm"], surface["value"],
                                  levels=15, cmap="viridis")  # fmt: skip
            axes[1].scatter(ok["castor_deg"], ok["castor_trail_mm"], c="w", s=4, alpha=0.5)
            fig.colorbar(cs, ax=axes[1], label=resp)
            axes[1].set_xlabel("castor_deg")
            axes[1].set_ylabel("castor_trail_mm")
        fig.suptitle("Model on castor and castor trail alone (thesis Figures 6.2, 6.3)")
        figs["castor_trail_model"] = _save(fig, out / "castor_trail_model.png", tight=True)
    # models split by castor level: Figure 5.5
    if a.castor_level_prediction is not None:
        fig, ax = new_figure(figsize=(6, 4.4))
        for lv in a.castor_levels["level"]:
            rows = a.castor_level_labels == lv
            ax.scatter(a.castor_level_prediction[rows], ok.loc[rows, resp], s=8, alpha=0.6,
                       label=f"castor {ok.loc[rows, 'castor_deg'].mean():.2f} deg")  # fmt: skip
        ax.set_xlabel(f"predicted {resp} (all design factors, per level)")
        ax.set_ylabel(f"simulated {resp}")
        ax.legend(fontsize=8)
        ax.grid(alpha=0.4)
        ax.set_title("Models split by castor level (thesis Figure 5.5)", fontsize=9)
        figs["castor_levels"] = _save(fig, out / "castor_levels.png", tight=True)
    if a.local is not None:
        fig, axes = new_figure(2, 1, figsize=(11, 6.5))
        for ax, r in zip(axes, ("max_rack_force_N", "on_centre_rate_N_per_deg"), strict=True):
            v = a.local.loc[r]
            ax.bar(range(len(v)), v.to_numpy(), color=["tab:red" if x < 0 else "tab:blue" for x in v])
            ax.set_xticks(range(len(v)), [c.replace("_mm", "") for c in v.index], rotation=60, fontsize=7)
            ax.set_ylabel(f"d {r} / d mm", fontsize=8)
            ax.grid(alpha=0.4, axis="y")
        fig.suptitle("Exact local sensitivities at the base design (AD through the rootfinders)")
        figs["local"] = _save(fig, out / "local_sensitivity.png", tight=True)
    if a.sobol is not None and len(a.sobol):
        resps = list(dict.fromkeys(a.sobol["response"]))
        fig, axes = new_figure(1, len(resps), figsize=(3.2 * len(resps), 3.8), sharey=True, squeeze=False)
        axes = axes[0]
        for ax, r in zip(axes, resps, strict=True):
            d = a.sobol[a.sobol["response"] == r]
            xs = np.arange(len(d))
            ax.bar(xs - 0.2, d["S1"], 0.4, label="first order")
            ax.bar(xs + 0.2, d["ST"], 0.4, label="total")
            ax.set_xticks(xs, [f.replace("_mm", "") for f in d["factor"]], rotation=70, fontsize=7)
            ax.set_title(r, fontsize=8)
            ax.grid(alpha=0.4, axis="y")
        axes[0].legend(fontsize=7)
        fig.suptitle("Global (Sobol) sensitivity to the hardpoint offsets over the sweep's range")
        figs["sobol"] = _save(fig, out / "sobol.png", tight=True)
    return figs


# ----------------------------------------------------------------------------------------------
# text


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


def _reading(a) -> dict:
    """A few sentences of reading per section, from the numbers."""
    p = a.pearson
    resp = a.responses[0]
    r = {}
    top = p.loc[a.factors, resp].abs().sort_values(ascending=False)
    f0 = top.index[0]
    r["pearson"] = (
        f"Of the design factors, {f0} correlates most with {resp} (r = {p.loc[f0, resp]:.3f})"
        + (f", then {top.index[1]} (r = {p.loc[top.index[1], resp]:.3f})" if len(top) > 1 else "")
        + f". The determinant of the design-factor block is {_determinant(a, 'sdf')} and that of the "
        f"performance block {_determinant(a, 'spp')}: values near zero mean the factors (and the performance "
        "parameters) are strongly collinear, so single coefficients are hard to interpret even where the fit "
        "is good."
    )
    if a.constant:
        r["constant"] = (
            "Left out of the correlations and every model because they do not vary over the analysed rows "
            "(a constant has no correlation with anything): "
            + ", ".join(f"{c} (= {v:.6g} on every row)" for c, v in a.constant.items())
            + "."
        )
    m = a.models
    r["models"] = (
        f"With every monomial of the centred factors up to degree {int(m['degree'].max())} and backward "
        f"elimination, the in-sample R² of {resp} is {m.loc[resp, 'r2']:.3f} ({m.loc[resp, 'r2_class']}) and the "
        f"cross-validated R² {m.loc[resp, 'cv_r2']:.3f}. A large gap between the two would mean the many terms "
        "fit noise of this particular population rather than the physics."
    )
    if any(np.isinf(t["vif"]).any() for t in a.model_tables.values()):
        r["models"] += (
            f" A VIF shown as {VIF_ALIASED} belongs to a term that is a linear combination of the other terms "
            "to within round-off (1 - R² of that term on the others below 1e-12); its computed value would be "
            "noise, possibly below 1 or negative."
        )
    ct = a.castor_trail
    if a.castor_trail_table is None:
        r["castor_trail"] = (
            "Neither castor nor castor trail varies over the analysed rows (or the table has neither), so "
            "there is no model on them alone."
        )
    else:
        alone = (
            "Castor and castor trail alone explain"
            if len(a.castor_trail_factors) == 2
            else f"Only {a.castor_trail_factors[0]} of the two varies here; alone it explains"
        )
        r["castor_trail"] = (
            f"{alone} R² = {ct.loc[resp, 'r2']:.3f} of {resp} (cross-validated {ct.loc[resp, 'cv_r2']:.3f}); "
            "the thesis found 0.25 for its maximum rack force."
        )
    if len(a.castor_levels):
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
        r["levels"] = (
            f"{split} on all design factors {'reach' if n_fit > 1 else 'reaches'} R² {r2}, with {vifs}: within a level the factors are "
            "nearly linear combinations of each other, as the thesis warned."
        )
    elif "castor_deg" in a.constant or "castor_deg" not in a.data.columns:
        r["levels"] = "Castor does not vary in this sweep, so there are no castor levels to split it by."
    elif a.castor_level_labels is None:
        r["levels"] = (
            "Castor did not split into levels: its values over the analysed rows show neither clear gaps "
            "nor enough distinct values for three equal groups, so there are no per-level models."
        )
    else:
        r["levels"] = (
            f"Castor splits into {int(a.castor_level_labels.nunique())} levels, but none holds enough rows "
            f"(at least {len(a.factors) + 5}) for a model on all design factors."
        )
    if a.local is not None:
        v = a.local.loc["max_rack_force_N"].abs().sort_values(ascending=False)
        r["local"] = (
            f"At the base design the maximum rack force is most sensitive to {v.index[0]} "
            f"({a.local.loc['max_rack_force_N', v.index[0]]:+.2f} N/mm), {v.index[1]} "
            f"({a.local.loc['max_rack_force_N', v.index[1]]:+.2f} N/mm) and {v.index[2]} "
            f"({a.local.loc['max_rack_force_N', v.index[2]]:+.2f} N/mm). These are exact derivatives through "
            "the kinematics, not regression estimates."
        )
    if a.sobol is not None and len(a.sobol):
        s = a.sobol[a.sobol["response"] == resp].sort_values("ST", ascending=False)
        second = f" and {s['factor'].iloc[1]} {s['ST'].iloc[1]:.3f}" if len(s) > 1 else ""
        r["sobol"] = (
            f"Over the sweep's range, {s['factor'].iloc[0]} carries a total Sobol index of {s['ST'].iloc[0]:.3f} "
            f"for {resp}{second}; the sum of first-order indices is "
            f"{s['S1'].sum():.3f}, so {'little' if s['S1'].sum() > 0.9 else 'a share'} of the variance comes from "
            "interactions between offsets."
        )
    if a.extended is not None and len(a.extended):
        e = a.extended[(a.extended["degree"] == 1) & (a.extended["response"] == resp)]
        parts = [f"{row.population}: R² {row.r2_sdf:.3f} -> {row.r2_extended:.3f}" for row in e.itertuples()]
        r["extended"] = (
            "Adding steering arm, roll-centre height, camber gain and bump steer to the "
            f"{'six' if len(a.factors) == 6 else len(a.factors)} steering-axis factors (linear models of {resp}) changes R² as follows: "
            f"{'; '.join(parts)}."
        )
    tc = a.thesis_comparison
    if tc:
        if "published" in tc:
            common = [f for f in tc["published"].index if f in tc["thesis"].index]
            reproduced = tc["thesis"].loc[common, common].round(3)
            diff = float((reproduced - tc["published"].loc[common, common]).abs().to_numpy().max())
            rng = ""
            if a.design_range_mm != 10:
                rng = (
                    f" (the thesis swept +-10 mm, this sweep +-{a.design_range_mm:g} mm, so expect differences "
                    "beyond rounding)"
                )
            lead = (
                f"This is the thesis' design (thesis512){rng}. With the thesis convention the design-factor block "
                f"matches the published Table 5.4 to within {diff:.3f}."
            )
        else:
            lead = (
                "This sweep is not the thesis' design (thesis512: the eight thesis offsets in two phases, at -r or 0 "
                "and at 0 or +r), so it is not compared with the published Table 5.4; below are its own rows' "
                "design factors in both conventions."
            )
        trail = (
            f" The corrected (iso) castor trail averages {tc['trail_mean_mm'][1]:.2f} mm against the "
            f"thesis formula's {tc['trail_mean_mm'][0]:.2f} mm"
        )
        if "trail" in tc:
            trail += (
                f"; the two correlate at r = {tc['trail_agreement']:.3f} over these rows, and their correlations "
                f"with {resp} are {tc['trail'].iloc[0, 1]:.3f} (iso) and {tc['trail'].iloc[0, 0]:.3f} (thesis "
                "formula)."
            )
        else:
            trail += "; castor trail does not vary over these rows."
        r["thesis"] = lead + trail
    return r


def write_report(a, out_dir, source: str = "") -> dict:
    """Write every table (CSV), figure (PNG), report.md and a self-contained report.html."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "models").mkdir(exist_ok=True)
    a.pearson.to_csv(out / "pearson.csv")
    a.models.to_csv(out / "models.csv")
    for resp, t in a.model_tables.items():
        t.to_csv(out / "models" / f"{resp}.csv")
    a.castor_trail.to_csv(out / "castor_trail.csv")
    a.castor_levels.to_csv(out / "castor_levels.csv", index=False)
    for name in ("local", "sobol", "extended"):
        t = getattr(a, name)
        if t is not None:
            t.to_csv(out / f"{name}.csv", index=name == "local")
    figs = _figures(a, out)
    text = _reading(a)
    resp = a.responses[0]
    md = [
        "# Steering performance against suspension design factors",
        "",
        f"Sweep: {source}. {a.n_rows} configurations, {a.n_failed} left out because their evaluation "
        f"failed (converged = false), {a.n_rows - a.n_failed} analysed.",
        "",
    ]
    if not a.with_model:
        md += [f"This analysis reads the table only. {' '.join(a.skipped)}", ""]
    md += [
        "## 1. Correlations (thesis Table 5.4)",
        "",
        text["pearson"],
        "",
    ]
    if "constant" in text:
        md += [text["constant"], ""]
    md += [
        md_table(a.pearson, 3),
        "",
        f"Determinant of the design-factor block: {_determinant(a, 'sdf', 4)}; of the performance block: "
        f"{_determinant(a, 'spp', 4)}.",
        "",
        "![Pearson matrix](pearson.png)",
        "",
        "## 2. Regression as the thesis did it (Tables 5.2, 5.3)",
        "",
        text["models"],
        "",
        md_table(a.models.drop(columns=["n"]), 4),
        "",
        f"Parameter estimates of {resp} (thesis Table 5.3; all models in models/*.csv):",
        "",
        md_table(a.model_tables[resp].head(40), 4),
        "",
        "R² classes (thesis Table 5.2): < 0.3 very bad, 0.3-0.4 bad, 0.4-0.5 regular, 0.5-0.85 good, > 0.85 suspicious.",
        "",
        "## 3. Castor and castor trail alone (Figures 6.1-6.3)",
        "",
        text["castor_trail"],
        "",
    ]
    if a.castor_trail_table is not None:
        md += [md_table(a.castor_trail, 4), "", md_table(a.castor_trail_table, 4), ""]
    md += [
        "![scatter](scatter_castor_trail.png)" if "scatter_castor" in figs else "",
        "",
        "![model](castor_trail_model.png)" if "castor_trail_model" in figs else "",
        "",
        "## 4. Split by castor level (Figure 5.5)",
        "",
        text["levels"],
        "",
        md_table(a.castor_levels, 4, index=False) if len(a.castor_levels) else "",
        "",
        "![levels](castor_levels.png)" if "castor_levels" in figs else "",
        "",
        "![kingpin offsets](scatter_kpo.png)" if "scatter_kpo" in figs else "",
        "",
    ]
    if a.local is not None:
        md += ["## 5. Exact local sensitivities at the base design", "", text["local"], "",
               md_table(a.local.T, 4), "", "![local](local_sensitivity.png)", ""]  # fmt: skip
    if a.sobol is not None and len(a.sobol):
        md += ["## 6. Global sensitivity (Sobol indices)", "", text["sobol"], "",
               md_table(a.sobol, 3, index=False), "", "![sobol](sobol.png)", ""]  # fmt: skip
    if a.extended is not None and len(a.extended):
        md += ["## 7. Extended factors and a random population", "", text["extended"], "",
               md_table(a.extended, 4, index=False), ""]  # fmt: skip
    if a.thesis_comparison:
        tc = a.thesis_comparison
        md += ["## 8. Against the thesis", "", text["thesis"], ""]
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
    if a.with_model and a.skipped:
        md += ["## Not computed", "", *[line for s in a.skipped for line in (s, "")]]
    _write_md_html(out, md, a.notes)
    return figs


def _write_md_html(out: Path, md: list, notes) -> None:
    """The report's lines and notes as report.md and as a self-contained report.html."""
    text = "\n".join([*md, *(line for note in notes for line in (f"Note: {note}", ""))])
    (out / "report.md").write_text(text)
    (out / "report.html").write_text(_html(text, out))


def _html(md: str, out: Path) -> str:
    """A self-contained HTML rendering of the report (figures inlined as base64)."""
    body, table = [], []

    def flush():
        if table:
            rows = [r for r in table if not re.match(r"^\|[-|]+\|$", r)]
            cells = [[html.escape(c.strip()) for c in r.strip("|").split("|")] for r in rows]
            h = "".join(f"<th>{c}</th>" for c in cells[0])
            b = "".join("<tr>" + "".join(f"<td>{c}</td>" for c in r) + "</tr>" for r in cells[1:])
            body.append(f"<table><thead><tr>{h}</tr></thead><tbody>{b}</tbody></table>")
            table.clear()

    for line in md.splitlines():
        if line.startswith("|"):
            table.append(line)
            continue
        flush()
        img = re.match(r"!\[(.*)\]\((.*)\)", line)
        if img:
            data = base64.b64encode((out / img.group(2)).read_bytes()).decode()
            body.append(
                f'<figure><img alt="{html.escape(img.group(1))}" src="data:image/png;base64,{data}"></figure>'
            )
        elif line.startswith("### "):
            body.append(f"<h3>{html.escape(line[4:])}</h3>")
        elif line.startswith("## "):
            body.append(f"<h2>{html.escape(line[3:])}</h2>")
        elif line.startswith("# "):
            body.append(f"<h1>{html.escape(line[2:])}</h1>")
        elif line.strip():
            body.append(f"<p>{html.escape(line)}</p>")
    flush()
    style = (
        "body{font-family:sans-serif;max-width:1100px;margin:2em auto;color:#222}"
        "table{border-collapse:collapse;font-size:11px;margin:1em 0}td,th{border:1px solid #ccc;padding:2px 5px;"
        "text-align:right}img{max-width:100%}"
    )
    return f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>suspopt analysis</title><style>{style}</style></head><body>{''.join(body)}</body></html>"


# ----------------------------------------------------------------------------------------------
# across suspension types

RUNAWAY_R2 = -100.0  # an out-of-type R² below this, level removed: the prediction has left the data
TYPE_NAMES = {"mcpherson": "McPherson", "double_wishbone": "double wishbone"}
SET_NAMES = {
    "design": "the design factors",
    "design+geometry": "the design factors with steering arm and roll-centre height",
    "design+geometry+gains": "the design factors with steering arm, roll-centre height, camber gain and bump steer",
}


def type_name(label) -> str:
    """How a population's label reads in a sentence: McPherson, double wishbone, or the label."""
    return TYPE_NAMES.get(str(label), str(label))


def _on(label) -> str:
    """'McPherson', 'the double wishbone': the name as an object in a sentence."""
    return type_name(label) if str(label) == "mcpherson" else f"the {type_name(label)}"


def _n(v: float) -> str:
    """A number for a sentence: 3 decimals, or 3 significant digits when it is large."""
    return f"{v:.3f}" if abs(v) < 1e3 else f"{v:.3g}"


def _r2_words(v: float, other: str) -> str:
    if not np.isfinite(v):
        return "n/a (too few rows for its terms)"
    if v < 0:
        return f"{_n(v)} (negative: worse than the {other} rows' own mean)"
    return _n(v)


def _transfer_sentence(ct, row, unit_bias: str) -> str:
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


def _cross_reading(ct) -> dict:
    from suspopt.statistics.cross_type import COLLINEAR_VIF, TRANSFER_R2

    r = {}
    t, labels = ct.transfer, ct.labels
    names = [type_name(lb) for lb in labels]
    inside = t[(t["factor_set"] == "design") & (t["degree"] == t["degree"].min())].drop_duplicates(
        ["fitted_on", "predicts"]
    )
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
    r["ranges"] = (
        f"{share}. Every out-of-type prediction below is therefore "
        + ("largely " if inside["inside_range"].max() > 0 else "")
        + "an extrapolation"
        + (f": the types' ranges of {', '.join(apart)} do not even overlap." if apart else ".")
    )
    collinear = {lb: v for lb, v in ct.max_vif.items() if v > COLLINEAR_VIF}
    if collinear:
        r["ranges"] += (
            " Within "
            + " and ".join(f"the {type_name(lb)} (largest VIF {v:.3g})" for lb, v in collinear.items())
            + " the design factors are near-exact functions of one another: castor trail and scrub follow from "
            "castor, KPI, the two offsets at the wheel centre and the wheel radius. A model can then carry large "
            "opposite weights that cancel on its own type's rows and not on the other's; a set of independent "
            "factors (e.g. `--factors castor_deg,kpi_deg,kingpin_offset_wc_mm,castor_offset_wc_mm`) avoids that."
        )
    if ct.differences is not None:
        others = [k for k in ct.differences.index if k != "suspension.type"]
        if others:
            r["differences"] = (
                "The sweeps' problems differ in more than the linkage: "
                + "; ".join(
                    f"{k} "
                    + " against ".join(f"{ct.differences.at[k, lb]} ({type_name(lb)})" for lb in labels)
                    for k in others
                )
                + ". The type indicator and any level shift below stand for all of these together (the "
                "front-axle mass, for one, scales every force), not for the linkage alone."
            )
    p = ct.pooled
    resp = ct.responses[0]
    low = int(p["degree"].min())
    row = p[(p["factor_set"] == "design") & (p["degree"] == low) & (p["response"] == resp)].iloc[0]
    effects = "; ".join(
        f"at equal design factors the {type_name(lb)} differs from {_on(labels[0])} by {_n(row[f'{ind}_effect'])} "
        f"± {_n(row[f'{ind}_std_error'])}{unit_of(resp) and ' ' + unit_of(resp)} (one standard error)"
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
    r["pooled"] = (
        f"Pooled over {' and '.join(names)} ({row.n} rows), the degree-{low} model of {resp} on the design factors "
        f"reaches R² = {_n(row.r2_pooled)} without the type and {_n(row.r2_type)} with an indicator per type "
        f"({effects}); {slopes}."
    )
    r["definition"] = (
        "Out-of-type R² = 1 - SS_res / SS_tot over the predicted type's rows, SS_tot about that type's own mean: "
        "1 is a perfect prediction, 0 is no better than knowing the other type's mean, and it is negative when the "
        "model does worse than that mean (an offset in level alone makes it negative). 'With the level removed' "
        "shifts the prediction by its mean error first: what is left is whether the relation's shape, its slopes, "
        "carries over. The benchmark is the predicted type's own model of the same form, cross-validated. Models "
        "are of degree 1 and 2 only: degree 4 on eight factors has 494 terms, about one per row of a 512-row "
        "sweep, so it reproduces one type's rows and its high powers explode outside them."
    )
    unit = {rr: (" " + unit_of(rr)) if unit_of(rr) else "" for rr in ct.responses}
    paragraphs = []
    for rr in ct.responses:
        lines = []
        for fs in dict.fromkeys(t["factor_set"]):
            for deg in ct.degrees:
                g = t[(t["response"] == rr) & (t["factor_set"] == fs) & (t["degree"] == deg)]
                lines.append(
                    f"Degree {deg}, {SET_NAMES.get(fs, fs)}: "
                    + "; ".join(_transfer_sentence(ct, row, unit[rr]).rstrip(".") for row in g.itertuples())
                    + "."
                )
        paragraphs.append((rr, lines))
    r["transfer"] = paragraphs
    v = ct.verdicts
    limit = f"{TRANSFER_R2:g}"
    groups = []
    for verdict in ("holds", "holds one way", "holds up to a level shift", "does not hold"):
        rows = v[v["verdict"] == verdict]
        if len(rows):
            what = "; ".join(
                f"{row.response} (degree {row.degree}, {row.factor_set})" for row in rows.itertuples()
            )
            groups.append(f"{verdict.capitalize()} ({_verdict_rule(verdict, limit)}): {what}.")
    r["verdicts"] = groups
    d1 = v[(v["degree"] == low) & (v["verdict"] != "does not hold") & (v["factor_set"] == "design")]
    r["summary"] = (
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
    if len(set(t["factor_set"])) > 1:
        parts = []
        for fs in dict.fromkeys(t["factor_set"]):
            g = t[(t["response"] == resp) & (t["factor_set"] == fs) & (t["degree"] == low)]
            parts.append(f"{fs}: " + " / ".join(_n(x) for x in g["r2_out"]) + " (level removed "
                         + " / ".join(_n(x) for x in g["r2_out_shifted"]) + ")")  # fmt: skip
        order = " / ".join(
            f"fitted on {_on(a)}" for a, b in inside[["fitted_on", "predicts"]].itertuples(index=False)
        )
        r["extra"] = (
            f"The extra factors, degree {low}, out-of-type R² of {resp} ({order}): {'; '.join(parts)}."
        )
    return r


def _verdict_rule(verdict: str, limit: str) -> str:
    from suspopt.statistics.cross_type import VERDICTS

    return VERDICTS[verdict].format(limit=limit)


def _cross_figure(ct, out: Path):
    """The first response: out-of-type prediction against simulation, per direction and factor set."""
    resp, data = ct.responses[0], ct.data
    keys = [k for k in ct.predictions if k[3] == min(ct.degrees)]
    sets = list(dict.fromkeys(k[2] for k in keys))
    pairs = list(dict.fromkeys((k[0], k[1]) for k in keys))
    fig, axes = new_figure(len(pairs), len(sets), figsize=(4.2 * len(sets), 3.8 * len(pairs)), squeeze=False)
    for i, (src, dst) in enumerate(pairs):
        for j, fs in enumerate(sets):
            ax = axes[i][j]
            pred = ct.predictions[(src, dst, fs, min(ct.degrees))]
            y = data.loc[pred.index, resp]
            ax.scatter(y, pred, s=6, alpha=0.5)
            lim = [min(y.min(), pred.min()), max(y.max(), pred.max())]
            ax.plot(lim, lim, "k--", lw=1)
            ax.set_xlabel(f"simulated {resp}, {type_name(dst)}", fontsize=8)
            ax.set_ylabel(f"predicted, fitted on {type_name(src)}", fontsize=8)
            ax.set_title(fs, fontsize=8)
            ax.grid(alpha=0.4)
    fig.suptitle(f"Out-of-type prediction of {resp} (degree {min(ct.degrees)})")
    return _save(fig, out / "cross_type.png", tight=True)


def write_cross_type_report(ct, out_dir, sources: dict | None = None) -> dict:
    """Write a :class:`~suspopt.analysis.CrossType`: cross_type.csv (every out-of-type fit),
    pooled.csv (the pooled models), ranges.csv, cross_type_rows.csv (the analysed rows with their
    type and extra factors), cross_type.png, report.md and a self-contained report.html."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    ct.transfer.to_csv(out / "cross_type.csv", index=False)
    ct.pooled.to_csv(out / "pooled.csv", index=False)
    ct.ranges.to_csv(out / "ranges.csv")
    ct.data.to_csv(out / "cross_type_rows.csv", index=False)
    figs = {"cross_type": _cross_figure(ct, out)}
    text = _cross_reading(ct)
    sources = sources or {}
    md = ["# Steering performance across suspension types", ""]
    for lb in ct.labels:
        src = f" from {sources[lb]}" if lb in sources else ""
        md.append(
            f"- {type_name(lb)}{src}: {ct.n_rows[lb]} configurations, {ct.n_failed[lb]} left out because their "
            f"evaluation failed, {ct.n_rows[lb] - ct.n_failed[lb]} analysed."
        )
    md += ["", text["summary"], ""]
    if ct.skipped:
        md += [" ".join(ct.skipped), ""]
    if ct.left_out:
        md += [
            "Left out of every model: " + "; ".join(f"{k} ({v})" for k, v in ct.left_out.items()) + ".",
            "",
        ]
    md += ["## 1. The populations", "", text["ranges"], ""]
    if "differences" in text:
        md += [text["differences"], "", md_table(ct.differences, 4), ""]
    md += [md_table(ct.ranges, 4), ""]
    md += ["## 2. Pooled, with the suspension type as a factor", "", text["pooled"], ""]
    pooled_cols = [c for c in ct.pooled.columns if c not in ("n",)]
    md += [md_table(ct.pooled[pooled_cols], 4, index=False), ""]
    md += ["## 3. Fitted on one type, predicting the other", "", text["definition"], ""]
    for rr, lines in text["transfer"]:
        md += [f"### {rr}", ""]
        for line in lines:
            md += [line, ""]
    if "extra" in text:
        md += [text["extra"], ""]
    md += ["![out-of-type prediction](cross_type.png)", ""]
    cols = ["fitted_on", "predicts", "factor_set", "degree", "response", "terms", "r2_in", "cv_r2_in",
            "r2_out", "r2_out_shifted", "bias", "cv_r2_own"]  # fmt: skip
    md += [md_table(ct.transfer[cols], 4, index=False), ""]
    md += ["## 4. What holds and what does not", ""]
    for line in text["verdicts"]:
        md += [line, ""]
    verdicts = ct.verdicts.pivot_table(
        index="response", columns=["factor_set", "degree"], values="verdict", aggfunc="first", sort=False
    )
    verdicts.columns = [f"{fs}, degree {deg}" for fs, deg in verdicts.columns]
    md += [md_table(verdicts, 4), ""]
    _write_md_html(out, md, ct.notes)
    return figs
