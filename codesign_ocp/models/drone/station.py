"""Winch-spring base station, reconstructed [R] (SPEC §3.3; the thesis text stops at §3.3.1).

The tether runs from the winch drum over a pulley on the movable end of a spring (compression
xs, end stops at 0 and xsmax), then to the drone; the free length is l_free = lt + xs. The winch
follows a reel speed computed from xs alone by a dead-zone law with three zones:
xs < XI reel in, XI <= xs <= XII hold (the integral holds too), xs > XII reel out.
State ``[xs, vxs, lt, omega, eint]`` (``[xs, lt, omega, eint]`` without the pulley's inertia);
design ``xp = [xsmax, r]``, ``xc = [KINT, KPROP, XI, XII]``.
"""

from __future__ import annotations

from dataclasses import astuple, dataclass, fields
from typing import Literal

import casadi as ca
import numpy as np

from .switching import EXACT, Num, Switching

STATE_NAMES: tuple[str, ...] = ("xs", "vxs", "lt", "omega", "eint")
#: the states without the pulley's inertia (c_p ẋs = F_w - ks xs + F_stop)
STATE_NAMES_QUASI_STATIC: tuple[str, ...] = ("xs", "lt", "omega", "eint")
XP_NAMES: tuple[str, ...] = ("xsmax", "r")
XC_NAMES: tuple[str, ...] = ("KINT", "KPROP", "XI", "XII")
DESIGN_NAMES = XP_NAMES + XC_NAMES
#: box bounds of the design variables; the thresholds also obey check_thresholds
BOUNDS: dict[str, tuple[float, float]] = {
    "xsmax": (0.1, 1.0),
    "r": (0.03, 0.3),
    "KINT": (0.0, 50.0),
    "KPROP": (0.0, 50.0),
    "XI": (0.0, 0.95),
    "XII": (0.0, 0.95),
}


@dataclass(frozen=True)
class StationParams:
    """Fixed station constants of SPEC §3.3 (SI units) and model options.

    ``torque_sign``: ``fix`` (default) the tether tension pulls the drum in the reel-out
    direction, d(Jω)/dt = T + R F_w - b_w ω, with the speed-loop compensation -R F_w;
    ``spec`` is the literal SPEC text, T - R F_w with +R F_w (same unless T saturates).
    ``adaptive_thresholds``: add δ(lt) = ρt g lt / (2 ks) to both thresholds (SPEC §4).
    ``pulley_inertia``: False drops m_p ẍs (c_p ẋs = F_w - ks xs + F_stop): the NLP's model,
    where the pulley on a taut tether (its axial stiffness EA / l_free, some 4000 N/m) is a
    lightly damped mode near 90 rad/s that its grid cannot resolve.
    ``drum_reserve``: tether length the limit lt <= L_tot - drum_reserve keeps on the drum (0:
    the drum may run empty; the NLP's margin, ``nlp.unwound_margin``).
    """

    m_p: float = 0.5
    c_p: float = 20.0
    k_stop: float = 1e5
    ks_factor: float = 1.5
    L_tot: float = 100.0
    d_tau: float = 5e-3
    W: float = 0.15
    J0: float = 0.05
    m0: float = 5.0
    b_w: float = 0.01
    K_omega: float = 20.0
    T_max: float = 60.0
    rho: float = 0.03
    g: float = 9.81
    torque_sign: Literal["fix", "spec"] = "fix"
    adaptive_thresholds: bool = False
    pulley_inertia: bool = True
    drum_reserve: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if type(v) is float and v <= 0 and f.name not in ("c_p", "b_w", "drum_reserve"):
                raise ValueError(f"{f.name}: must be positive, got {v}")
            if type(v) is float and v < 0:
                raise ValueError(f"{f.name}: must be >= 0, got {v}")
        for key in ("adaptive_thresholds", "pulley_inertia"):
            if not isinstance(getattr(self, key), bool):
                raise ValueError(f"{key}: true or false, got {getattr(self, key)!r}")
        if self.torque_sign not in ("fix", "spec"):
            raise ValueError(f"torque_sign: 'fix' or 'spec', got {self.torque_sign!r}")


@dataclass(frozen=True)
class StationDesign:
    """Design variables with the SPEC's initial design; ``vector`` is [xp, xc]."""

    xsmax: float = 0.5
    r: float = 0.1
    KINT: float = 2.0
    KPROP: float = 10.0
    XI: float = 0.15
    XII: float = 0.35

    def __post_init__(self) -> None:
        check_design(self)

    @property
    def vector(self) -> np.ndarray:
        return np.array(astuple(self), dtype=float)

    @property
    def xp(self) -> np.ndarray:
        return self.vector[:2]

    @property
    def xc(self) -> np.ndarray:
        return self.vector[2:]

    @classmethod
    def from_vector(cls, v: np.ndarray) -> StationDesign:
        v = np.asarray(v, dtype=float).ravel()
        if v.size != len(DESIGN_NAMES):
            raise ValueError(f"design: expected {len(DESIGN_NAMES)} values, got {v.size}")
        return cls(*v)


def check_thresholds(xsmax: float, XI: float, XII: float) -> None:
    """0.02 xsmax <= XI <= XII - 0.05 xsmax and XII <= 0.95 xsmax; ValueError names the key.
    A design an optimizer left on one of these constraints may miss it by round-off: 1e-9
    xsmax is allowed (a search's XI at 0.02 xsmax failed by 1e-18)."""
    tol = 1e-9 * abs(xsmax)
    if XI < 0.02 * xsmax - tol:
        raise ValueError(f"XI: {XI} is below 0.02 xsmax = {0.02 * xsmax}")
    if XI > XII - 0.05 * xsmax + tol:
        raise ValueError(f"XI: {XI} must not exceed XII - 0.05 xsmax = {XII - 0.05 * xsmax}")
    if XII > 0.95 * xsmax + tol:
        raise ValueError(f"XII: {XII} exceeds 0.95 xsmax = {0.95 * xsmax}")


def check_design(d: StationDesign) -> None:
    """Bounds and threshold order of a numeric design; ValueError names the key at fault."""
    for key in DESIGN_NAMES:
        v, (lo, hi) = getattr(d, key), BOUNDS[key]
        if not lo <= v <= hi:
            raise ValueError(f"{key}: {v} is outside its bounds [{lo}, {hi}]")
    check_thresholds(d.xsmax, d.XI, d.XII)


def project_design(d: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """One station design with the round-off optimizers leave outside the bounds or the
    threshold order (up to `tol`) projected back; larger faults are kept (`check_design`
    refuses them)."""
    d = np.asarray(d, float).ravel().copy()
    for i, n in enumerate(DESIGN_NAMES):
        lo, hi = BOUNDS[n]
        if lo - tol <= d[i] <= hi + tol:
            d[i] = min(max(d[i], lo), hi)
    xsmax = d[0]

    def clip(v: float, lo: float, hi: float) -> float:
        return min(max(v, lo), hi) if lo - tol <= v <= hi + tol else v

    # XII within [0.07, 0.95] xsmax (the least XII leaves room for XI above 0.02 xsmax), then
    # XI within [0.02 xsmax, XII - 0.05 xsmax]
    d[5] = clip(d[5], 0.07 * xsmax, 0.95 * xsmax)
    d[4] = clip(d[4], 0.02 * xsmax, d[5] - 0.05 * xsmax)
    return d


def design_constraints(design: Num) -> Num:
    """The threshold conditions as expressions <= 0 (for the NLP)."""
    xsmax, XI, XII = design[0], design[4], design[5]
    return ca.vertcat(0.02 * xsmax - XI, XI - XII + 0.05 * xsmax, XII - 0.95 * xsmax)


def spring_stiffness(xsmax: Num, sp: StationParams) -> Num:
    """ks = 1.5 p_t / xsmax with p_t = ρt g L_tot, (1.10)."""
    return sp.ks_factor * sp.rho * sp.g * sp.L_tot / xsmax


def drum_radius(lw: Num, r: Num, sp: StationParams) -> Num:
    """R(lw) = sqrt(r² + lw dτ² / (π W)) with lw the wrapped length."""
    return ca.sqrt(r**2 + lw * sp.d_tau**2 / (np.pi * sp.W))


def drum_inertia(lw: Num, r: Num, sp: StationParams) -> Num:
    """J(lw) = J0 + ρt lw R(lw)²."""
    return sp.J0 + sp.rho * lw * drum_radius(lw, r, sp) ** 2


def winch_mass(lw: Num, sp: StationParams) -> Num:
    """m(lw) = m0 + ρt lw (matters when the station rides on a drone)."""
    return sp.m0 + sp.rho * lw


def threshold_shift(design: Num, lt: Num, sp: StationParams, switching: Switching = EXACT):
    """δ(lt) = ρt g lt / (2 ks) of SPEC §4 (about the static compression of the hanging part
    of the tether), clipped so that XII + δ <= 0.95 xsmax; zero with fixed thresholds."""
    if not sp.adaptive_thresholds:
        return 0 * lt
    delta = sp.rho * sp.g * lt / (2 * spring_stiffness(design[0], sp))
    room = 0.95 * design[0] - design[5]
    return delta - switching.max0(delta - room, design[0])


def thresholds(
    design: Num, lt: Num, sp: StationParams, switching: Switching = EXACT
) -> tuple[Num, Num]:
    """XI(lt), XII(lt) in use: shifted by δ(lt) if adaptive (SPEC §4)."""
    delta = threshold_shift(design, lt, sp, switching)
    return design[4] + delta, design[5] + delta


def dead_zone(xs: Num, XI: Num, XII: Num, switching: Switching, scale: Num) -> Num:
    """e = xs - XII above XII, xs - XI below XI, 0 between (zone II)."""
    return switching.max0(xs - XII, scale) - switching.max0(XI - xs, scale)


@dataclass(frozen=True)
class StationOutputs:
    """Station state derivative and the signals the cost and the tether need."""

    s_dot: Num
    l_free: Num  # free tether length lt + xs
    torque: Num  # motor torque after saturation
    error: Num  # dead-zone error e
    f_stop: Num  # end-stop force on the pulley


def state_names(sp: StationParams) -> tuple[str, ...]:
    """The station's states (without ``vxs`` if the pulley has no inertia)."""
    return STATE_NAMES if sp.pulley_inertia else STATE_NAMES_QUASI_STATIC


def station_rhs(
    s: Num, f_w: Num, design: Num, sp: StationParams, switching: Switching = EXACT
) -> StationOutputs:
    """Pulley/spring, drum and speed loop under the tether tension f_w at the base.

    Every switch (dead zone, stops, torque limit) is smoothed at its scale / sharpness in the
    smooth law: xsmax for lengths, T_max for the torque.
    """
    if sp.pulley_inertia:
        xs, vxs, lt, omega, eint = s[0], s[1], s[2], s[3], s[4]
    else:
        xs, lt, omega, eint = s[0], s[1], s[2], s[3]
    xsmax, r, KINT, KPROP = design[0], design[1], design[2], design[3]
    lw = sp.L_tot - lt
    R = drum_radius(lw, r, sp)
    J = drum_inertia(lw, r, sp)
    dJ_dlw = sp.rho * (r**2 + 2 * lw * sp.d_tau**2 / (np.pi * sp.W))
    # pulley on the spring, end stops as stiff one-sided springs
    f_stop = sp.k_stop * (switching.max0(-xs, xsmax) - switching.max0(xs - xsmax, xsmax))
    f_net = f_w - spring_stiffness(xsmax, sp) * xs + f_stop
    # dead-zone reel-speed reference, integral holds in zone II
    XI, XII = thresholds(design, lt, sp, switching)
    e = dead_zone(xs, XI, XII, switching, xsmax)
    omega_ref = (KPROP * e + KINT * eint) / R
    # speed loop with tension compensation and torque saturation; d(Jω)/dt = torques
    sign = 1.0 if sp.torque_sign == "fix" else -1.0
    load = sign * R * f_w
    T = switching.clamp(sp.K_omega * (omega_ref - omega) - load, -sp.T_max, sp.T_max, sp.T_max)
    lt_dot = R * omega
    J_dot = -dJ_dlw * lt_dot
    omega_dot = (T + load - sp.b_w * omega - J_dot * omega) / J
    if sp.pulley_inertia:
        s_dot = ca.vertcat(vxs, (f_net - sp.c_p * vxs) / sp.m_p, lt_dot, omega_dot, e)
    else:
        s_dot = ca.vertcat(f_net / sp.c_p, lt_dot, omega_dot, e)
    return StationOutputs(s_dot=s_dot, l_free=lt + xs, torque=T, error=e, f_stop=f_stop)
