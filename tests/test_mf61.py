"""MF 6.1 Fy and Mz against an independent implementation, published values and properties.

- Published values: issue 11 gives, for PacejkaBook_Defaults.tir in ISO-W axes, Fy = -2709.49 N
  at Fz = 4000 N, alpha = +4 deg, gamma = 0 and Fy = -139.56 N at alpha = 0, gamma = +2 deg.
- Second method: ``tests/mf61_reference.py`` evaluates the full combined-slip equations point by
  point in plain ``math``; both must agree to 1e-9 relative (the two differ only in rounding, so
  the tolerance leaves six orders of margin over the 1e-15 seen, and still fails on any term
  dropped: the smallest term tested, a shift of 1e-4 N, moves Fy by far more than 1e-9 of it).
- Properties: dFy/dalpha at alpha_y = 0 is B·C·D = Kya (the E term is O(alpha^3) there);
  camber thrust points the way the wheel top leans; a file without shifts or asymmetric
  curvature terms gives Fy and Mz odd in alpha at gamma = 0.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
from pathlib import Path
from types import MappingProxyType

import mf61_reference as reference
import numpy as np
import pandas as pd
import pytest

from suspopt.cli import main
from suspopt.core import maths
from suspopt.tyres.mf61 import aligning_moment, lateral_force, steady_state
from suspopt.tyres.tir import read_tir

TYRES = Path(__file__).resolve().parents[1] / "suspopt" / "data" / "tyres"
BOOK = TYRES / "PacejkaBook_Defaults.tir"
FULL = TYRES / "MagicFormula61_Paramerters.tir"
REL = 1e-9  # relative agreement with the reference (both are double-precision evaluations)


@pytest.fixture(scope="module")
def book():
    return read_tir(BOOK)


@pytest.fixture(scope="module")
def full():
    return read_tir(FULL)


def _with(tyre, **changes):
    """The tyre with some coefficients changed (to exercise scaling factors and caps)."""
    c = dict(tyre.coefficients)
    c.update(changes)
    return dataclasses.replace(tyre, coefficients=MappingProxyType(c))


# A tyre whose every scaling factor differs from 1, with pressure terms and friction decay on, and
# curvature pushed above 1 at some points so that the E <= 1 caps act.
SCALED = dict(
    LFZO=1.1, LCX=1.05, LMUX=0.93, LEX=0.9, LKX=1.2, LHX=1.3, LVX=0.7, LCY=0.97, LMUY=0.88, LEY=1.4,
    LKY=1.15, LHY=1.25, LVY=0.8, LTR=1.2, LRES=0.6, LXAL=1.1, LS=1.5, LKYC=0.9, LKZC=1.3, LMUV=0.05,
)  # fmt: skip


def _grid(tyre):
    loads = tyre["FNOMIN"] * np.array([0.25, 0.6, 1.0, 1.4, 2.0])
    slips = np.radians(np.r_[-30:30.1:2.5, -0.4, -0.05, 0.05, 0.4])
    cambers = np.radians([-6.0, -2.0, 0.0, 1.0, 5.0])
    pressures = tyre["NOMPRES"] * np.array([0.85, 1.0, 1.2])
    return list(itertools.product(loads, slips, cambers, pressures))


def _cases():
    book, full = read_tir(BOOK), read_tir(FULL)
    return {
        "book": book,
        "full": full,
        "full-scaled": _with(full, **SCALED),
        "book-scaled-capped": _with(
            book, **SCALED, PEY1=0.8, PEY3=0.5, QEZ1=0.9, QEZ4=0.5, PEX1=1.2, REX1=1.5
        ),
    }


@pytest.mark.parametrize("name", ["book", "full", "full-scaled", "book-scaled-capped"])
def test_against_reference_on_a_grid(name):
    tyre = _cases()[name]
    pts = np.array(_grid(tyre))
    fz, alpha, gamma, p = pts.T
    got = steady_state(tyre, fz, alpha, gamma, p)  # vectorised over the whole grid
    want = [reference.evaluate(dict(tyre.coefficients), *map(float, pt[:3]), p=float(pt[3])) for pt in pts]
    for ours, theirs, scale in (
        ("fy", "Fy", fz),
        ("mz", "Mz", fz * tyre["UNLOADED_RADIUS"]),
        ("fx", "Fx", fz),
    ):
        ref = np.array([w[theirs] for w in want])
        # relative to the value; where it crosses zero, relative to 1e-9 of the load's size
        np.testing.assert_allclose(getattr(got, ours), ref, rtol=REL, atol=1e-12 * scale.max(), err_msg=ours)


def test_reference_combined_terms_vanish_at_zero_longitudinal_slip(full):
    # the package drops Gyk and SVyk at kappa = 0; the reference computes them
    r = reference.evaluate(dict(full.coefficients), 5000.0, 0.1, 0.03)
    assert r["Gyk"] == 1.0 and r["SVyk"] == 0.0
    # ... and they do matter away from kappa = 0, so the reference's terms are live
    r2 = reference.evaluate(dict(full.coefficients), 5000.0, 0.1, 0.03, kappa=0.05)
    assert abs(r2["Fy"] - r["Fy"]) > 100.0


def test_published_sanity_values(book):
    # issue 11, ISO-W: printed to two decimals
    assert round(float(lateral_force(book, 4000.0, math.radians(4.0), 0.0)), 2) == -2709.49
    assert round(float(lateral_force(book, 4000.0, 0.0, math.radians(2.0))), 2) == -139.56


def test_book_by_hand(book):
    # PacejkaBook_Defaults at Fz = FNOMIN, p = NOMPRES: dfz = dpi = 0, so by the book
    # Kya = PKY1 Fz0 sin(PKY4 atan(1/PKY2)) = -15*4000*sin(2 atan 0.5) = -60000*0.8 = -48000 N/rad,
    # D = PDY1 Fz = 4000 N, C = 1.3, E = 0, B = Kya/(C D) (+eps), no shifts at gamma = 0.
    a = math.radians(4.0)
    b = -48000.0 / (1.3 * 4000.0 + 1e-6)
    fy = 4000.0 * math.sin(1.3 * math.atan(b * a))
    r = steady_state(book, 4000.0, a, 0.0)
    assert float(r.kya) == pytest.approx(-48000.0, rel=1e-14)
    assert float(r.fy) == pytest.approx(fy, rel=1e-14)
    # Mz = -t Fy with t = QDZ1 R0 cos(QCZ1 atan(QBZ1 a)) cos(alpha'), residual moment 0 at gamma = 0
    t = 0.12 * 0.3135 * math.cos(1.1 * math.atan(10.0 * a)) * math.cos(a)
    assert float(r.mz) == pytest.approx(-t * fy, rel=1e-7)  # 1e-7: cos(alpha') carries eps/Vx ~ 6e-8


@pytest.mark.parametrize("path", [BOOK, FULL])
@pytest.mark.parametrize("load", [0.5, 1.0, 1.6])
def test_cornering_stiffness_is_kya(path, load):
    tyre = read_tir(path)
    q = tyre.coefficients
    fz = load * q["FNOMIN"]
    dfz = (fz - q["FNOMIN"]) / q["FNOMIN"]
    alpha0 = -(q["PHY1"] + q["PHY2"] * dfz)  # alpha_y = 0 at gamma = 0 (4.E20, 4.E27)
    h = 1e-5  # central difference: error ~ h^2 * Fy''' / 6, below 1e-8 relative here
    slope = (lateral_force(tyre, fz, alpha0 + h, 0.0) - lateral_force(tyre, fz, alpha0 - h, 0.0)) / (2 * h)
    kya = steady_state(tyre, fz, alpha0, 0.0).kya
    assert slope == pytest.approx(kya, rel=1e-7)
    assert kya < 0  # ISO: positive slip, negative force


@pytest.mark.parametrize("path", [BOOK, FULL])
@pytest.mark.parametrize("load", [0.5, 1.0, 1.5])
def test_camber_thrust_points_where_the_wheel_top_leans(path, load):
    # ISO-W: gamma > 0 is the wheel top leaning to the wheel's right (-y_W), so the thrust at
    # zero slip is along -y_W: Fy(0, +g) - Fy(0, 0) < 0, and > 0 for the top leaning left
    tyre = read_tir(path)
    fz = load * tyre["FNOMIN"]
    g = math.radians(3.0)
    base = lateral_force(tyre, fz, 0.0, 0.0)
    assert lateral_force(tyre, fz, 0.0, g) - base < 0
    assert lateral_force(tyre, fz, 0.0, -g) - base > 0


def test_book_file_has_no_shifts_or_asymmetry(book):
    # the coefficients that would make Fy or Mz non-odd in alpha at gamma = 0 are all zero
    for key in ("PHY1", "PHY2", "PVY1", "PVY2", "PEY3", "QHZ1", "QHZ2", "QDZ6", "QDZ7", "QEZ4",
                "PHX1", "PHX2", "PVX1", "PVX2", "SSZ1", "SSZ2"):  # fmt: skip
        assert book[key] == 0.0, key


@pytest.mark.parametrize("load", [0.5, 1.0, 1.5])
def test_book_file_is_odd_in_slip(book, load):
    fz = load * book["FNOMIN"]
    a = np.radians(np.linspace(0.1, 25, 60))
    pos, neg = steady_state(book, fz, a, 0.0 * a), steady_state(book, fz, -a, 0.0 * a)
    np.testing.assert_allclose(neg.fy, -pos.fy, rtol=1e-13)
    np.testing.assert_allclose(neg.mz, -pos.mz, rtol=1e-12)
    assert float(lateral_force(book, fz, 0.0, 0.0)) == 0.0


def test_full_file_is_not_odd_in_slip(full):
    # its shifts make it asymmetric: the odd-symmetry test above can tell
    a = math.radians(2.0)
    fz = full["FNOMIN"]
    assert abs(lateral_force(full, fz, a, 0.0) + lateral_force(full, fz, -a, 0.0)) > 20.0
    assert abs(aligning_moment(full, fz, a, 0.0) + aligning_moment(full, fz, -a, 0.0)) > 1.0


def test_pressure_defaults_to_inflpres_and_matters(full):
    fz, a, g = 5000.0, math.radians(3.0), math.radians(-1.0)
    assert steady_state(full, fz, a, g).fy == steady_state(full, fz, a, g, full["INFLPRES"]).fy
    assert abs(steady_state(full, fz, a, g, 1.3 * full["NOMPRES"]).fy - steady_state(full, fz, a, g).fy) > 10


def test_lmuy_scales_the_book_curve(book):
    # book file at gamma = 0 (no shifts, E = 0): D -> l D and B -> B / l, so Fy_l(a) = l Fy_1(a / l)
    lam = 0.8
    scaled = _with(book, LMUY=lam)
    a = np.radians(np.linspace(-20, 20, 41))
    want = lam * lateral_force(book, 4500.0, a / lam, 0.0 * a)
    # 1e-9: B = Kya / (C D + eps) does not scale its eps = 1e-6 N, a 1e-10 relative change
    np.testing.assert_allclose(lateral_force(scaled, 4500.0, a, 0.0 * a), want, rtol=1e-9)


@pytest.mark.parametrize("path", [BOOK, FULL])
def test_casadi_and_numpy_agree(path):
    tyre = _with(read_tir(path), **SCALED)
    fz, a, g, p = (maths.sym(n) for n in ("fz", "a", "g", "p"))
    r = steady_state(tyre, fz, a, g, p, xp=maths)
    fn = maths.Function(
        "mf61", [fz, a, g, p], [r.fy, r.mz, r.kya], ["fz", "a", "g", "p"], ["fy", "mz", "kya"]
    )
    for fz_, a_, g_ in itertools.product(
        [2000.0, 4000.0, 7000.0], np.radians([-12, -1, 0, 3, 20]), np.radians([-4, 0, 2])
    ):
        p_ = tyre["NOMPRES"] * 1.1
        out = fn(fz=fz_, a=a_, g=g_, p=p_)
        ref = steady_state(tyre, fz_, a_, g_, p_)
        for k in ("fy", "mz", "kya"):
            assert maths.to_float(out[k]) == pytest.approx(float(getattr(ref, k)), rel=1e-12, abs=1e-9), k


# --- the `suspopt tyre` command -------------------------------------------------------------------


def test_tyre_command_defaults(tmp_path, book):
    assert main(["tyre", str(BOOK), "--out", str(tmp_path)]) == 0
    df = pd.read_csv(tmp_path / "tyre.csv")
    assert list(df.columns) == ["fz_N", "slip_deg", "camber_deg", "fy_N", "mz_Nm"]
    assert sorted(df["fz_N"].unique()) == [2000.0, 4000.0, 6000.0]  # FNOMIN x 0.5, 1, 1.5
    assert df["slip_deg"].min() == -15.0 and df["slip_deg"].max() == 15.0 and df["slip_deg"].nunique() == 61
    assert set(df["camber_deg"]) == {0.0}
    row = df[(df.fz_N == 4000) & (df.slip_deg == 4.0)].iloc[0]
    assert round(row.fy_N, 2) == -2709.49  # the published value, through the CSV
    assert (tmp_path / "tyre.png").stat().st_size > 10_000


def test_tyre_command_lists_and_ranges(tmp_path):
    out = tmp_path / "o"
    args = ["tyre", str(FULL), "--fz", "3000,6000", "--slip=-2:2:1", "--camber=-2,0,2", "--out", str(out)]
    assert main(args) == 0
    df = pd.read_csv(out / "tyre.csv")
    assert len(df) == 2 * 5 * 3
    assert sorted(df["slip_deg"].unique()) == [-2.0, -1.0, 0.0, 1.0, 2.0]
    tyre = read_tir(FULL)
    r = df[(df.fz_N == 6000) & (df.slip_deg == 1.0) & (df.camber_deg == -2.0)].iloc[0]
    assert r.fy_N == pytest.approx(
        float(lateral_force(tyre, 6000.0, math.radians(1.0), math.radians(-2.0))), rel=1e-12
    )
    assert r.mz_Nm == pytest.approx(
        float(aligning_moment(tyre, 6000.0, math.radians(1.0), math.radians(-2.0))), rel=1e-12
    )
    assert main(["tyre", str(FULL), "--slip", "1.5,3", "--out", str(out)]) == 0
    assert sorted(pd.read_csv(out / "tyre.csv")["slip_deg"].unique()) == [1.5, 3.0]


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--fz", "4000,abc"], "--fz: 'abc' is not a number"),
        (["--fz=-100"], "--fz: loads must be positive newtons, got -100"),
        (["--slip", "5:-5:1"], "--slip '5:-5:1': needs FROM <= TO and a positive STEP"),
        (["--slip=-5:5:0"], "--slip '-5:5:0': needs FROM <= TO and a positive STEP"),
        (["--slip", "1:2"], "--slip '1:2': a range is FROM:TO:STEP in degrees, e.g. -15:15:0.5"),
        (["--camber", "nan"], "--camber: must be finite numbers, got nan"),
        (["--slip=-90:90:0.0001"], "--slip '-90:90:0.0001': more than 100000 slip angles"),
        (["--pressure", "0"], "--pressure: must be a positive number of pascals, got 0"),
    ],
)
def test_tyre_command_bad_options(tmp_path, capsys, extra, message):
    assert main(["tyre", str(BOOK), "--out", str(tmp_path), *extra]) == 2
    assert message in capsys.readouterr().err


def test_tyre_command_bad_file(tmp_path, capsys):
    bad = tmp_path / "bad.tir"
    bad.write_text(BOOK.read_text().replace("FITTYP                   =    61", "FITTYP = 52"))
    assert main(["tyre", str(bad), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "bad.tir: line 14: FITTYP = 52" in err
    assert main(["tyre", str(tmp_path / "absent.tir"), "--out", str(tmp_path)]) == 2
    assert "absent.tir: no such file" in capsys.readouterr().err
