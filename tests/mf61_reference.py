"""A second, independent MF 6.1 evaluation for the tests: one point at a time, plain ``math``.

Written from Pacejka (2012) §4.3.2 and from the departures MFeval documents for TNO MF-Tyre 6.1
(Besselink et al. 2010, equations A54-A60), not from ``suspopt.tyres.mf61``. Unlike the package it
evaluates the full combined-slip equations at any longitudinal slip kappa (Gyk, SVyk, Gxa and the
equivalent slips of the trail and the residual moment), so that the tests check, at kappa = 0,
the reductions the package relies on. Each step carries its equation number.

Conventions: ISO-W axes, wheel rolling forward (sign(Vx) = +1); alpha and gamma used as given
(no alpha* = tan(alpha), no gamma* = sin(gamma)); A_mu = 1; turn slip off (zeta_i = 1);
eps = 1e-6 with the sign of the guarded quantity, sign(0) read as +1 there; E <= 1.
"""

from __future__ import annotations

import math

EPS = 1e-6


def _sgn_guard(x: float) -> float:
    """Sign for the epsilon guards and for sgn(alpha_y): zero counts as positive."""
    return -1.0 if x < 0 else 1.0


def _sgn(x: float) -> float:
    """Plain sign, 0 at 0 (as in Ex, 4.E14, where kappa_x = 0 means no driving/braking term)."""
    return float(x > 0) - float(x < 0)


def _mf(B: float, C: float, D: float, E: float, x: float) -> float:
    """The sine version of the Magic Formula, y = D sin[C arctan{Bx - E(Bx - arctan Bx)}]."""
    return D * math.sin(C * math.atan(B * x - E * (B * x - math.atan(B * x))))


def _mf_cos(B: float, C: float, E: float, x: float) -> float:
    """The cosine version used for the weighting functions G and the trail."""
    return math.cos(C * math.atan(B * x - E * (B * x - math.atan(B * x))))


def evaluate(P: dict, Fz: float, alpha: float, gamma: float, kappa: float = 0.0, p=None, Vx=None) -> dict:
    """Forces [N] and moments [N m] of the tyre ``P`` (coefficients by name, SI) at one point."""
    get = P.__getitem__
    LMUV = P.get("LMUV", 0.0)
    p = get("INFLPRES") if p is None else p
    Vx = get("LONGVL") if Vx is None else Vx
    R0, Fz0, V0 = get("UNLOADED_RADIUS"), get("FNOMIN"), get("LONGVL")

    # --- 4.E1 - 4.E8: nominal load, increments, slip speeds, friction scaling
    Fz0_ = get("LFZO") * Fz0  # 4.E1  F'z0
    dfz = (Fz - Fz0_) / Fz0_  # 4.E2a
    dpi = (p - get("NOMPRES")) / get("NOMPRES")  # 4.E2b
    Vsx = -kappa * abs(Vx)  # 4.E5
    Vsy = math.tan(alpha) * abs(Vx)  # 4.E3 (ISO sign)
    Vs = math.hypot(Vsx, Vsy)
    Vc = math.hypot(Vx, Vsy)  # contact-centre speed with Vcy = Vsy
    alpha_p = math.acos(Vx / (Vc + EPS * _sgn_guard(Vc)))  # 4.E6 with 4.E6a
    lam_mux_s = get("LMUX") / (1 + LMUV * Vs / V0)  # 4.E7
    lam_muy_s = get("LMUY") / (1 + LMUV * Vs / V0)
    A_mu = 1.0  # 4.E8 with TNO's A_mu = 1
    lam_mux_p = A_mu * lam_mux_s / (1 + (A_mu - 1) * lam_mux_s)
    lam_muy_p = A_mu * lam_muy_s / (1 + (A_mu - 1) * lam_muy_s)

    # --- 4.E9 - 4.E18: pure longitudinal slip
    SHx = (get("PHX1") + get("PHX2") * dfz) * get("LHX")  # 4.E17
    kx = kappa + SHx  # 4.E10
    Cx = get("PCX1") * get("LCX")  # 4.E11
    mux = (get("PDX1") + get("PDX2") * dfz) * (1 + get("PPX3") * dpi + get("PPX4") * dpi**2)
    mux *= (1 - get("PDX3") * gamma**2) * lam_mux_s  # 4.E13
    Dx = mux * Fz  # 4.E12
    Ex = (get("PEX1") + get("PEX2") * dfz + get("PEX3") * dfz**2) * (1 - get("PEX4") * _sgn(kx)) * get("LEX")
    Ex = min(Ex, 1.0)  # 4.E14
    Kxk = Fz * (get("PKX1") + get("PKX2") * dfz) * math.exp(get("PKX3") * dfz)
    Kxk *= (1 + get("PPX1") * dpi + get("PPX2") * dpi**2) * get("LKX")  # 4.E15
    Bx = Kxk / (Cx * Dx + EPS * _sgn_guard(Dx))  # 4.E16
    SVx = Fz * (get("PVX1") + get("PVX2") * dfz) * get("LVX") * lam_mux_p  # 4.E18
    Fx0 = _mf(Bx, Cx, Dx, Ex, kx) + SVx  # 4.E9

    # --- 4.E19 - 4.E30: pure lateral slip, as a function of the inclination
    def pure_lateral(g):
        Kya = get("PKY1") * Fz0_ * (1 + get("PPY1") * dpi) * (1 - get("PKY3") * abs(g))
        Kya *= math.sin(
            get("PKY4")
            * math.atan(Fz / Fz0_ / ((get("PKY2") + get("PKY5") * g**2) * (1 + get("PPY2") * dpi)))
        )
        Kya *= get("LKY")  # 4.E25
        SVyg = Fz * (get("PVY3") + get("PVY4") * dfz) * g * get("LKYC") * lam_muy_p  # 4.E28
        Kyg0 = Fz * (get("PKY6") + get("PKY7") * dfz) * (1 + get("PPY5") * dpi) * get("LKYC")  # 4.E30
        SHy = (get("PHY1") + get("PHY2") * dfz) * get("LHY") + (Kyg0 * g - SVyg) / (
            Kya + EPS * _sgn_guard(Kya)
        )
        SVy = Fz * (get("PVY1") + get("PVY2") * dfz) * get("LVY") * lam_muy_p + SVyg  # 4.E29
        ay = alpha + SHy  # 4.E20
        Cy = get("PCY1") * get("LCY")  # 4.E21
        muy = (get("PDY1") + get("PDY2") * dfz) * (1 + get("PPY3") * dpi + get("PPY4") * dpi**2)
        muy *= (1 - get("PDY3") * g**2) * lam_muy_s  # 4.E23
        Dy = muy * Fz  # 4.E22
        Ey = (get("PEY1") + get("PEY2") * dfz) * (
            1 + get("PEY5") * g**2 - (get("PEY3") + get("PEY4") * g) * _sgn_guard(ay)
        )
        Ey = min(Ey * get("LEY"), 1.0)  # 4.E24
        By = Kya / (Cy * Dy + EPS * _sgn_guard(Dy))  # 4.E26
        Fy0 = _mf(By, Cy, Dy, Ey, ay) + SVy  # 4.E19
        return dict(Fy0=Fy0, Kya=Kya, SHy=SHy, SVy=SVy, By=By, Cy=Cy, muy=muy)

    pl = pure_lateral(gamma)
    pl0 = pure_lateral(0.0)

    # --- 4.E50 - 4.E57: combined slip, longitudinal
    Bxa = (get("RBX1") + get("RBX3") * gamma**2) * math.cos(math.atan(get("RBX2") * kappa)) * get("LXAL")
    Cxa = get("RCX1")
    Exa = min(get("REX1") + get("REX2") * dfz, 1.0)
    SHxa = get("RHX1")
    alpha_s = alpha + SHxa  # 4.E53
    Gxa = _mf_cos(Bxa, Cxa, Exa, alpha_s) / _mf_cos(Bxa, Cxa, Exa, SHxa)  # 4.E51, 4.E52
    Fx = Gxa * Fx0  # 4.E50

    # --- 4.E58 - 4.E67: combined slip, lateral
    def weight_lateral(g, muy):
        Byk = (
            (get("RBY1") + get("RBY4") * g**2)
            * math.cos(math.atan(get("RBY2") * (alpha - get("RBY3"))))
            * get("LYKA")
        )
        Cyk = get("RCY1")
        Eyk = min(get("REY1") + get("REY2") * dfz, 1.0)
        SHyk = get("RHY1") + get("RHY2") * dfz
        ks = kappa + SHyk  # 4.E61
        Gyk = _mf_cos(Byk, Cyk, Eyk, ks) / _mf_cos(Byk, Cyk, Eyk, SHyk)  # 4.E59, 4.E60
        DVyk = (
            muy
            * Fz
            * (get("RVY1") + get("RVY2") * dfz + get("RVY3") * g)
            * math.cos(math.atan(get("RVY4") * alpha))
        )
        SVyk = DVyk * math.sin(get("RVY5") * math.atan(get("RVY6") * kappa)) * get("LVYKA")  # 4.E66
        return Gyk, SVyk

    Gyk, SVyk = weight_lateral(gamma, pl["muy"])
    Fy = Gyk * pl["Fy0"] + SVyk  # 4.E58

    # --- aligning moment: trail (4.E33-4.E44 with A58, A60) and residual moment (4.E45-4.E47)
    SHt = get("QHZ1") + get("QHZ2") * dfz + (get("QHZ3") + get("QHZ4") * dfz) * gamma  # 4.E35
    at = alpha + SHt  # 4.E34
    Kya_ = pl["Kya"] + EPS * _sgn_guard(pl["Kya"])  # 4.E39
    ar = alpha + pl["SHy"] + pl["SVy"] / Kya_  # 4.E37, 4.E38
    Bt = (get("QBZ1") + get("QBZ2") * dfz + get("QBZ3") * dfz**2) * (
        1 + get("QBZ4") * gamma + get("QBZ5") * abs(gamma)
    )
    Bt *= get("LKY") / lam_muy_s  # A58
    Ct = get("QCZ1")  # 4.E41
    Dt = (
        (get("QDZ1") + get("QDZ2") * dfz)
        * (1 - get("PPZ1") * dpi)
        * (1 + get("QDZ3") * gamma + get("QDZ4") * gamma**2)
    )
    Dt *= Fz * (R0 / Fz0_) * get("LTR")  # A60
    Et = get("QEZ1") + get("QEZ2") * dfz + get("QEZ3") * dfz**2
    Et *= 1 + (get("QEZ4") + get("QEZ5") * gamma) * (2 / math.pi) * math.atan(Bt * Ct * at)
    Et = min(Et, 1.0)  # 4.E44
    Br = get("QBZ9") * get("LKY") / lam_muy_s + get("QBZ10") * pl["By"] * pl["Cy"]  # 4.E45
    Cr = 1.0  # 4.E46 with zeta7 = 1
    Dr = (get("QDZ6") + get("QDZ7") * dfz) * get("LRES")
    Dr += (
        (
            (get("QDZ8") + get("QDZ9") * dfz) * (1 + get("PPZ2") * dpi)
            + (get("QDZ10") + get("QDZ11") * dfz) * abs(gamma)
        )
        * gamma
        * get("LKZC")
    )
    Dr *= Fz * R0 * lam_muy_s * math.cos(alpha)  # 4.E47, sign(Vcx) = 1

    # --- combined aligning moment (4.E71 - 4.E78, with A54, A55, A56)
    ratio = Kxk / Kya_
    ar_eq = math.atan(math.sqrt(math.tan(ar) ** 2 + ratio**2 * kappa**2)) * _sgn(ar)  # A54
    at_eq = math.atan(math.sqrt(math.tan(at) ** 2 + ratio**2 * kappa**2)) * _sgn(at)  # A55
    s = (
        R0 * (get("SSZ1") + get("SSZ2") * (Fy / Fz0) + (get("SSZ3") + get("SSZ4") * dfz) * gamma) * get("LS")
    )  # A56
    Mzr = Dr * math.cos(Cr * math.atan(Br * ar_eq))  # 4.E75
    Gyk_g0, _ = weight_lateral(gamma, pl0["muy"])
    Fy_ = Gyk_g0 * pl0["Fy0"]  # 4.E74: Fy at gamma = 0 without SVyk
    t = Dt * _mf_cos(Bt, Ct, Et, at_eq) * math.cos(alpha_p) * get("LFZO")  # 4.E73, times LFZO as TNO does
    Mz_ = -t * Fy_  # 4.E72
    Mz = Mz_ + Mzr + s * Fx  # 4.E71
    return dict(Fx=Fx, Fy=Fy, Mz=Mz, Kya=pl["Kya"], t=t, Mzr=Mzr, Fx0=Fx0, Fy0=pl["Fy0"], Gyk=Gyk, SVyk=SVyk)
