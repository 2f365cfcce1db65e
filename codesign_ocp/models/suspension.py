"""Quarter-car active suspension with a designed coil spring and damper (SPEC §2, thesis ch. 2).

Pure physics: every function accepts floats / numpy arrays as well as CasADi ``SX`` / ``MX``
symbols, so the same expressions serve the NLP, simulations and tests. The plant vector is
``xp = [d, D, p, Na, D0, Dp, Ds]`` (wire diameter, helix diameter, pitch, active coils, valve
diameter, piston diameter, damper stroke); the state is ``xi = [zus - z0, zus', zs - zus, zs']``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from typing import Any

import casadi as ca
import numpy as np
from scipy.interpolate import CubicSpline

PLANT_NAMES: tuple[str, ...] = ("d", "D", "p", "Na", "D0", "Dp", "Ds")
PLANT_LOWER: tuple[float, ...] = (0.005, 0.05, 0.02, 3.0, 0.003, 0.03, 0.1)
PLANT_UPPER: tuple[float, ...] = (0.02, 0.4, 0.5, 16.0, 0.012, 0.08, 0.3)

PLANT_CONSTRAINT_NAMES: tuple[str, ...] = (
    "g1_spring_index_min",
    "g2_spring_index_max",
    "g3_buckling",
    "g4_free_length",
    "g5_outer_diameter",
    "g6_spring_damper_interference",
    "g7_shear_at_solid_height",
    "g8_damper_stroke",
    "g9_damper_length",
)

#: (ξ3 upper bounds and damper-velocity limits); which road uses which: see state_constraint_bounds
XI3_BOUND_NAMES: tuple[str, ...] = ("rattle_space", "spring_linearity", "fatigue", "zimmerli")
DAMPER_VELOCITY_NAMES: tuple[str, ...] = ("damper_pressure", "damper_velocity", "valve_lift")

Num = Any  # float, numpy array, casadi SX / MX / DM


@dataclass(frozen=True)
class SuspensionConstants:
    """Every constant of SPEC §2 (SI units)."""

    ms: float = 325.0  # sprung mass [kg]
    mus: float = 65.0  # unsprung mass [kg]
    kt: float = 232.5e3  # tyre stiffness [N/m]
    ct: float = 0.0  # tyre damping [N s/m]
    G: float = 77.2e9  # spring shear modulus [Pa]
    Q: float = 1.75  # solid-height coil factor
    rho: float = 850.0  # oil density [kg/m^3]
    kv: float = 7500.0  # valve spring rate [N/m]
    Afa: float = 0.1  # valve area factor
    eta: float = 0.9  # valve circumference factor
    Cd: float = 0.7  # discharge coefficient
    Pallow: float = 4.75e6  # allowed damper pressure [Pa]
    vmax: float = 5.0  # maximum damper velocity [m/s]
    lift_max: float = 0.03  # maximum valve lift [m]
    nd: float = 1.2  # design safety factor
    A: float = 1974.0  # tensile-strength law Sut = A 1e6 / (1000 d)^m
    m: float = 0.108
    L0max: float = 0.40  # spring pocket length [m]
    DoMax: float = 0.25  # outer spring diameter [m]
    dsc: float = 0.009  # spring/damper clearance [m]
    dwt: float = 0.002  # damper wall thickness [m]
    ld1: float = 0.02  # damper length above/below the piston range [m]
    LB: float = 0.02  # rattle-space margin [m]
    ld2: float = 0.04  # damper length [m]
    xi_c: float = 0.9  # exposed-circumference limit of the valve
    g: float = 9.81  # gravity [m/s^2]
    r1: float = 1e5  # weight of (zus - z0)^2 (handling)
    r2: float = 0.5  # weight of zs''^2 (comfort)
    r3: float = 1e-5  # weight of u^2 (energy)


DEFAULT_CONSTANTS = SuspensionConstants()


def _is_casadi(*args: Any) -> bool:
    return any(isinstance(a, (ca.SX, ca.MX, ca.DM)) for a in args)


def _sqrt(x: Num) -> Num:
    return ca.sqrt(x) if _is_casadi(x) else np.sqrt(x)


def _unpack(xp: Num) -> tuple[Num, ...]:
    if _is_casadi(xp):
        if xp.numel() != 7:
            raise ValueError(f"plant vector must have 7 entries, got {xp.numel()}")
        return tuple(xp[i] for i in range(7))
    vals = tuple(xp[i] for i in range(len(xp)))
    if len(vals) != 7:
        raise ValueError(f"plant vector must have 7 entries, got {len(vals)}")
    return vals


def derived(xp: Num, c: SuspensionConstants = DEFAULT_CONSTANTS) -> dict[str, Num]:
    """Derived spring and damper quantities of the plant ``xp`` (SPEC §2, 'Derived')."""
    d, D, p, Na, D0, Dp, Ds = _unpack(xp)
    C = D / d
    ks = c.G * d**4 / (8 * D**3 * Na * (1 + 1 / (2 * C**2)))
    A0 = math.pi * D0**2 / 4
    xm = A0 * c.Pallow / c.kv
    C2 = c.xi_c * c.Afa * _sqrt(xm)
    cs = Dp**4 * math.sqrt(math.pi * c.kv * c.rho / 2) / (8 * c.Cd * C2 * D0**2)
    L0 = p * Na + 2 * d
    Ls = d * (Na + c.Q - 1)
    Fs = ks * (L0 - Ls)
    KB = (4 * C + 2) / (4 * C - 3)
    tau_s = KB * 8 * Fs * D / (math.pi * d**3)
    Sut = c.A * 1e6 / (1000 * d) ** c.m
    Ssy = 0.65 * Sut
    delta_g = c.ms * c.g / ks
    # coefficients of the state constraints (SPEC §2, 'State constraints')
    a2 = (
        c.G
        * d
        * c.nd
        * (1000 * d) ** c.m
        * (4 * C + 2)
        / (240000 * c.A * D**2 * Na * math.pi * (1 + 1 / (2 * C**2)) * (4 * C - 3))
    )
    b2 = 1 - 981 * D * c.ms * (1000 * d) ** c.m * (4 * C + 2) / (
        8125000 * c.A * d**3 * math.pi * (4 * C - 3)
    )
    a3 = (
        3
        * c.G
        * d
        * (4 * C + 2)
        / (602500000 * D**2 * Na * math.pi * (1 + 1 / (2 * C**2)) * (4 * C - 3))
    )
    a4 = (
        math.sqrt(c.rho / (2 * c.Pallow**3))
        * c.kv
        * Dp**2
        / (math.pi * c.eta * c.Afa * c.Cd * D0**3)
    )
    a8 = math.sqrt(c.rho / (32 * c.Pallow)) * Dp**2 / (c.eta * c.Afa * c.Cd * c.lift_max * D0)
    return {
        "C": C, "ks": ks, "A0": A0, "xm": xm, "C2": C2, "cs": cs, "L0": L0, "Ls": Ls,
        "Fs": Fs, "KB": KB, "tau_s": tau_s, "Sut": Sut, "Ssy": Ssy, "delta_g": delta_g,
        "a2": a2, "b2": b2, "a3": a3, "a4": a4, "a8": a8,
    }  # fmt: skip


def plant_constraints(
    xp: Num, c: SuspensionConstants = DEFAULT_CONSTANTS, q: dict[str, Num] | None = None
) -> dict[str, Num]:
    """The nine plant constraints g1..g9 (feasible when ≤ 0), keyed by PLANT_CONSTRAINT_NAMES
    (`q`: `derived(xp, c)` if the caller has it)."""
    d, D, p, Na, D0, Dp, Ds = _unpack(xp)
    q = derived(xp, c) if q is None else q
    L0, Ls = q["L0"], q["Ls"]
    values = (
        4 - q["C"],
        q["C"] - 12,
        L0 - 5.26 * D,
        L0 - c.L0max,
        d + D - c.DoMax,
        d - D + Dp + 2 * (c.dsc + c.dwt),
        (q["tau_s"] * c.nd - q["Ssy"]) / q["Ssy"],
        L0 - Ls - Ds,
        2 * Ds + c.ld1 + c.ld2 - c.L0max,
    )
    return dict(zip(PLANT_CONSTRAINT_NAMES, values, strict=True))


def state_constraint_bounds(
    xp: Num, c: SuspensionConstants = DEFAULT_CONSTANTS, q: dict[str, Num] | None = None
) -> dict[str, Num]:
    """Upper bounds on ξ3 and limits on |ξ4 − ξ2| for the plant ``xp`` (impose each separately;
    `q`: `derived(xp, c)` if the caller has it).

    ``rattle_space`` applies to the ramp only; ``spring_linearity``, ``fatigue`` and ``zimmerli``
    to the rough road only; the three damper limits (``damper_pressure`` 1/a4,
    ``damper_velocity`` vmax, ``valve_lift`` 1/a8) to both roads, as |ξ4 − ξ2| ≤ limit.
    """
    q = derived(xp, c) if q is None else q
    L0, Ls, dg = q["L0"], q["Ls"], q["delta_g"]
    return {
        "rattle_space": L0 - Ls - c.LB - dg,
        "spring_linearity": (L0 - Ls - 1.15 * dg) / (1.1 * 1.15),
        "fatigue": q["b2"] / q["a2"],
        "zimmerli": 1 / q["a3"],
        "damper_pressure": 1 / q["a4"],
        "damper_velocity": c.vmax,
        "valve_lift": 1 / q["a8"],
    }


def _rows(xi: Num) -> list[Num]:
    """The four state components of a 4-vector or of a 4×N trajectory (one row per state)."""
    if _is_casadi(xi):
        return [xi[i, :] for i in range(4)]
    arr = np.asarray(xi, dtype=float)
    return [arr[i] for i in range(4)]


def _coerce_state(xi: Num, *others: Num) -> Num:
    """A numeric state mixed with symbolic parameters becomes a DM, so that CasADi broadcasts."""
    if _is_casadi(*others) and not _is_casadi(xi):
        return ca.DM(np.asarray(xi, dtype=float))
    return xi


def dynamics(
    xi: Num, u: Num, z0dot: Num, ks: Num, cs: Num, c: SuspensionConstants = DEFAULT_CONSTANTS
) -> Num:
    """ξ̇ = A ξ + B ż0 + Bu u (SPEC §2). ``xi`` is a 4-vector or a 4×N trajectory."""
    xi = _coerce_state(xi, u, z0dot, ks, cs)
    x1, x2, x3, x4 = _rows(xi)
    ct = c.ct
    dx1 = x2 - z0dot
    dx2 = (-c.kt * x1 - (cs + ct) * x2 + ks * x3 + cs * x4 + ct * z0dot - u) / c.mus
    dx3 = x4 - x2
    dx4 = (cs * x2 - ks * x3 - cs * x4 + u) / c.ms
    if _is_casadi(xi):
        return ca.vertcat(dx1, dx2, dx3, dx4)
    return np.stack(np.broadcast_arrays(dx1, dx2, dx3, dx4))


def state_matrices(
    ks: float, cs: float, c: SuspensionConstants = DEFAULT_CONSTANTS
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Numeric A, B, Bu of SPEC §2 for given ks, cs."""
    ms, mus, kt, ct = c.ms, c.mus, c.kt, c.ct
    A = np.array(
        [
            [0.0, 1.0, 0.0, 0.0],
            [-kt / mus, -(cs + ct) / mus, ks / mus, cs / mus],
            [0.0, -1.0, 0.0, 1.0],
            [0.0, cs / ms, -ks / ms, -cs / ms],
        ]
    )
    B = np.array([-1.0, ct / mus, 0.0, 0.0])
    Bu = np.array([0.0, -1.0 / mus, 0.0, 1.0 / ms])
    return A, B, Bu


def integrand(
    xi: Num, u: Num, z0dot: Num, ks: Num, cs: Num, c: SuspensionConstants = DEFAULT_CONSTANTS
) -> Num:
    """Running cost r1 ξ1² + r2 ξ̇4² + r3 u² (ξ̇4 = sprung-mass acceleration, from the dynamics)."""
    xi = _coerce_state(xi, u, z0dot, ks, cs)
    xdot = dynamics(xi, u, z0dot, ks, cs, c)
    x1, acc = _rows(xi)[0], _rows(xdot)[3]
    return c.r1 * x1**2 + c.r2 * acc**2 + c.r3 * u**2


# ---------------------------------------------------------------------------------------------
# road inputs
# ---------------------------------------------------------------------------------------------
ROUGH_ROAD_FILE = "rough_road_iri737.csv"


@lru_cache(maxsize=1)
def rough_road_profile() -> tuple[np.ndarray, np.ndarray]:
    """The shipped IRI 7.37 profile: distance x [m] and height z [m] (read-only arrays)."""
    path = resources.files("codesign_ocp") / "data" / "suspension" / ROUGH_ROAD_FILE
    rows = [
        line
        for line in path.read_text().splitlines()
        if line.strip() and not line.startswith("#") and not line[0].isalpha()
    ]
    data = np.array([[float(v) for v in line.split(",")] for line in rows])
    x, z = data[:, 0], data[:, 1]
    x.flags.writeable = False
    z.flags.writeable = False
    return x, z


@lru_cache(maxsize=1)
def rough_road_spline() -> CubicSpline:
    """Not-a-knot cubic spline z(x) of the rough road profile."""
    x, z = rough_road_profile()
    return CubicSpline(x, z)


def rough_road_velocity(t: Num, speed: float = 20.0) -> np.ndarray:
    """Road vertical velocity ż0(t) = v · dz/dx(v t) on the rough road driven at ``speed``."""
    t = np.asarray(t, dtype=float)
    x = speed * t
    x_data, _ = rough_road_profile()
    if np.any(x < x_data[0]) or np.any(x > x_data[-1]):
        raise ValueError(
            f"rough road covers x in [{x_data[0]}, {x_data[-1]}] m; asked for "
            f"[{x.min():.3f}, {x.max():.3f}] m (speed {speed} m/s)"
        )
    return speed * rough_road_spline()(x, 1)


def ramp_road_velocity(t: Num, speed: float = 10.0, grade: float = 0.25) -> np.ndarray:
    """Road vertical velocity on a constant-grade ramp: ż0 = v · grade (2.5 m/s by default)."""
    return np.full(np.shape(t), speed * grade, dtype=float)
