"""Lumped-mass tether in the vertical plane through its ends (thesis §3.2, (3.16)-(3.28)).

Ns segments, Ns + 1 nodes; node 0 is the anchor (a base station, or a drone carrying one),
node Ns the drone it holds. The Ns - 1 interior nodes carry the states ξ_i = [x, ẋ, y, ẏ]
(3.18) in planar coordinates relative to the anchor: x horizontal towards the drone, y up.
Also the static elastic catenary (the reference the lumped model must reproduce) and the static
equilibrium of the lumped chain (initial states).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import casadi as ca
import numpy as np
from scipy.optimize import fsolve

from .switching import EXACT, Num, Switching

_REG = 1e-12  # [m^2] keeps lengths differentiable where two points coincide
# plain Newton: the stiff chain converges from a catenary guess, a line search stalls it
NEWTON_OPTS = {"abstol": 1e-7, "max_iter": 50, "line_search": False}


@dataclass(frozen=True)
class TetherParams:
    """Table 3.2 and the model options ([fix] defaults, thesis variants selectable).

    ``stiffness_law``: ``fix`` k = EA/ls with EA = Fmax/εt; ``thesis`` (3.21) k = Fmax/(l εt).
    ``damping_law``: ``fix`` β (v_{i+1} - v_i)·e_i; ``thesis`` (3.23) β |v_{i+1} - v_i|.
    ``tension_scale``: width of the smoothed max(0, ·) is tension_scale / sharpness [N].
    ``ground_z``: height of the ground [m] (None: no ground). A node at depth δ below it is
    pushed up by a one-sided frictionless contact of Hunt-Crossley type, ls δ max(0, k_g -
    c_g vz), k_g = ``ground_stiffness`` [N/m per m of tether], c_g = ``ground_damping``
    [N s/m² per m] (its default damps a 1 m segment resting on the ground about critically).
    Not in the thesis or SPEC (an addition, see docs/results/tethered_drone.md): without a
    ground, a slack tether hangs below a station on the ground, and its weight there pulls the
    spring and reels out more tether: a runaway no real station has.
    ``ground_clearance``, ``clearance_radius``: the tether's lowest point beyond
    clearance_radius (horizontally) from its anchor stays ground_clearance above the ground
    (SPEC §3.4 [R]: 1 m beyond 2 m): a limit of every flight.
    """

    beta: float = 5.0
    rho: float = 0.03
    f_max: float = 5000.0
    eps_break: float = 0.03
    g: float = 9.81
    stiffness_law: Literal["fix", "thesis"] = "fix"
    damping_law: Literal["fix", "thesis"] = "fix"
    tension_scale: float = 10.0
    ground_z: float | None = 0.0
    ground_stiffness: float = 1.0e3
    ground_damping: float = 3.0e4
    ground_clearance: float = 1.0
    clearance_radius: float = 2.0

    def __post_init__(self) -> None:
        for key in ("rho", "f_max", "eps_break", "g", "tension_scale", "ground_stiffness"):
            if getattr(self, key) <= 0:
                raise ValueError(f"{key}: must be positive, got {getattr(self, key)}")
        if self.beta < 0:
            raise ValueError(f"beta: must be >= 0, got {self.beta}")
        for key in ("ground_damping", "ground_clearance", "clearance_radius"):
            if getattr(self, key) < 0:
                raise ValueError(f"{key}: must be >= 0, got {getattr(self, key)}")
        for key in ("stiffness_law", "damping_law"):
            if getattr(self, key) not in ("fix", "thesis"):
                raise ValueError(f"{key}: 'fix' or 'thesis', got {getattr(self, key)!r}")

    def effective_EA(self, n_segments: int) -> float:
        """Axial rigidity k·ls of the chosen stiffness law [N]."""
        ea = self.f_max / self.eps_break
        return ea if self.stiffness_law == "fix" else ea / n_segments


def check_segments(n_segments: int) -> int:
    """Validate a segment count (an int >= 2, so that there is an interior node)."""
    if int(n_segments) != n_segments or n_segments < 2:
        raise ValueError(f"n_segments: an integer >= 2 is needed, got {n_segments}")
    return int(n_segments)


def n_states(n_segments: int) -> int:
    """4 (Ns - 1) states of the interior nodes."""
    return 4 * (check_segments(n_segments) - 1)


def state_names(n_segments: int, suffix: str = "") -> list[str]:
    """Names of the node states in their order ξ_i = [x, vx, y, vy], i = 1..Ns-1."""
    return [f"n{i}_{c}{suffix}" for i in range(1, n_segments) for c in ("x", "vx", "y", "vy")]


def plane_axis(anchor: Num, end: Num) -> Num:
    """Horizontal unit vector from the anchor towards the end, (3.17) without atan."""
    dx, dy = end[0] - anchor[0], end[1] - anchor[1]
    h = ca.sqrt(dx**2 + dy**2 + _REG)
    return ca.vertcat(dx / h, dy / h, 0)


def to_plane(point: Num, anchor: Num, axis: Num) -> tuple[Num, Num]:
    """(3.16): planar coordinates (x, y) of a 3-D point (or velocity difference)."""
    d = point - anchor
    return ca.dot(d, axis), d[2]


def from_plane(x: Num, y: Num, anchor: Num, axis: Num) -> Num:
    """(3.28): 3-D point from planar coordinates (row vectors give one column per node)."""
    n = x.shape[1] if hasattr(x, "shape") and len(x.shape) == 2 else 1
    return ca.repmat(anchor, 1, n) + ca.mtimes(axis, x) + ca.mtimes(ca.DM([0, 0, 1]), y)


def segment_forces(
    px: Num,
    py: Num,
    vx: Num,
    vy: Num,
    l_free: Num,
    tp: TetherParams,
    switching: Switching | None = EXACT,
) -> tuple[Num, Num, Num, Num]:
    """Tension of every segment and its unit vector, from all Ns + 1 node positions/velocities.

    (3.20)-(3.24) with the [fix]es: tension = max(0, k (L - ls) + Fβ) along e_i = d_i / L_i.
    ``switching=None`` drops the max (statics, where every segment is taut).
    Returns (tension, ex, ey, length) as row vectors of Ns entries.
    """
    ns = px.numel() - 1
    dx, dy = px[1:] - px[:-1], py[1:] - py[:-1]
    length = ca.sqrt(dx**2 + dy**2 + _REG)
    ex, ey = dx / length, dy / length
    dvx, dvy = vx[1:] - vx[:-1], vy[1:] - vy[:-1]
    ls = l_free / ns
    if tp.stiffness_law == "fix":
        k = tp.f_max / tp.eps_break / ls
    else:
        k = tp.f_max / (l_free * tp.eps_break)
    if tp.damping_law == "fix":
        f_beta = tp.beta * (dvx * ex + dvy * ey)
    else:
        f_beta = tp.beta * ca.sqrt(dvx**2 + dvy**2 + _REG)
    tension = k * (length - ls) + f_beta
    if switching is not None:
        tension = switching.max0(tension, tp.tension_scale)
    return tension, ex, ey, length


def ground_contact(
    z: Num, vz: Num, ls: Num, tp: TetherParams, switching: Switching | None = EXACT
) -> Num:
    """Upward force of the ground on nodes at heights z (rows), one-sided, frictionless."""
    if tp.ground_z is None:
        return 0 * z
    sw = switching or EXACT
    depth = sw.max0(tp.ground_z - z, 1e-2)
    # the factor, not the force, is clipped: the smoothed clip of a zero force would lift
    # every node in the air by scale·ln 2 / sharpness
    k = tp.ground_stiffness
    return ls * depth * sw.max0(k - tp.ground_damping * vz, k)


def clearance(x: Num, z: Num, tp: TetherParams, switching: Switching | None = EXACT) -> Num:
    """Height above the ground of the lowest of the nodes at horizontal distances x (a row)
    beyond ``clearance_radius`` from the anchor, at heights z (a row): nodes closer to the
    anchor are lifted out of the minimum by 100 m per m inside the radius. Smooth law: a
    soft minimum of width 10 m / sharpness (4 cm below the minimum of 51 nodes at 1000)."""
    if tp.ground_z is None:
        return ca.DM(1e3)
    sw = switching or EXACT
    inside = sw.max0(tp.clearance_radius - x, 0.1)
    return sw.min(z - tp.ground_z + 100.0 * inside, 10.0)


def unpack_nodes(xi: Num, n_segments: int) -> tuple[Num, Num, Num, Num]:
    """Interior node (x, vx, y, vy) as row vectors from the stacked state ξ."""
    m = ca.reshape(xi, 4, n_segments - 1)
    return m[0, :], m[1, :], m[2, :], m[3, :]


@dataclass(frozen=True)
class TetherOutputs:
    """Result of the tether model at one instant."""

    xi_dot: Num  # state derivative of the interior nodes
    f_anchor: Num  # 3-D force of the tether on the anchor
    f_end: Num  # 3-D force of the tether on the drone at its end
    # (both include the weight of the half segment lumped at the end node, so that the ends
    # carry the whole tether weight as the continuous catenary does; (3.27) leaves it out)
    tension: Num  # row vector of the Ns segment tensions
    nodes: Num  # 3 x (Ns + 1) node positions


def tether_dynamics(
    xi: Num,
    anchor_pos: Num,
    anchor_vel: Num,
    end_pos: Num,
    end_vel: Num,
    l_free: Num,
    tp: TetherParams,
    n_segments: int,
    switching: Switching | None = EXACT,
    contact: Switching | None = None,
) -> TetherOutputs:
    """(3.26)-(3.28): node accelerations and the end forces, in 3-D, for a tether of l_free.

    ``switching=None``: no max on the tension (statics); ``contact``: the law of the ground
    contact if not `switching`'s."""
    axis = plane_axis(anchor_pos, end_pos)
    xb, yb = to_plane(end_pos, anchor_pos, axis)
    vxb, vyb = to_plane(end_vel, anchor_vel, axis)
    x, vx, y, vy = unpack_nodes(xi, n_segments)
    px, py = ca.horzcat(0, x, xb), ca.horzcat(0, y, yb)
    tension, ex, ey, _ = segment_forces(
        px, py, ca.horzcat(0, vx, vxb), ca.horzcat(0, vy, vyb), l_free, tp, switching
    )
    fx, fy = tension * ex, tension * ey  # force of segment i on node i (node i+1: minus)
    m_node = tp.rho * l_free / n_segments
    ax = (fx[1:] - fx[:-1]) / m_node
    ay = (
        fy[1:]
        - fy[:-1]
        + ground_contact(anchor_pos[2] + y, vy, l_free / n_segments, tp, contact or switching)
    ) / m_node - tp.g
    xi_dot = ca.reshape(ca.vertcat(vx, ax, vy, ay), 4 * (n_segments - 1), 1)
    zero = ca.DM.zeros(3, 1)
    half_weight = ca.vertcat(0, 0, 0.5 * m_node * tp.g)  # end nodes carry half a segment
    return TetherOutputs(
        xi_dot=xi_dot,
        f_anchor=from_plane(fx[0], fy[0], zero, axis) - half_weight,
        f_end=-from_plane(fx[-1], fy[-1], zero, axis) - half_weight,
        tension=tension,
        nodes=from_plane(px, py, anchor_pos, axis),
    )


def anchor_frame_term(anchor_acc: Num, anchor_pos: Num, end_pos: Num, n_segments: int) -> Num:
    """The anchor's acceleration in the node states' coordinates (planar, relative to the
    anchor): the term to subtract from ξ̇ when the anchor accelerates (a drone carrying the
    station). The rotation of the plane about the vertical is neglected, as in (3.16)."""
    axis = plane_axis(anchor_pos, end_pos)
    node = ca.vertcat(0, ca.dot(anchor_acc, axis), 0, anchor_acc[2])
    return ca.repmat(node, n_segments - 1, 1)


@dataclass(frozen=True)
class TetherForces:
    """What a tether model gives the closed loop at one instant (any representation)."""

    xi_dot: Num  # derivative of the tether's own states (empty if it has none)
    residual: Num  # residuals of its algebraic unknowns (empty if it has none)
    f_anchor: Num  # 3-D force of the tether on its anchor (a station)
    f_end: Num  # 3-D force of the tether on the drone at its end
    tension: Num  # column of tensions (every segment, or the two ends)
    clearance: Num  # height above the ground of the lowest node beyond the clearance radius


# ---------------------------------------------------------------------------------------------
# statics


@dataclass(frozen=True)
class Catenary:
    """Static elastic catenary from A = (0, 0) to B = (span, rise) in its vertical plane.

    H: horizontal tension; VA, VB: vertical tension components at A and B (positive up along
    the tether from A to B); forces of the tether on A = (H, VA), on B = (-H, -VB).
    """

    span: float
    rise: float
    length: float
    w: float
    EA: float
    H: float
    VA: float

    @property
    def VB(self) -> float:
        return self.VA + self.w * self.length

    @property
    def f_start(self) -> np.ndarray:
        return np.array([self.H, self.VA])

    @property
    def f_end(self) -> np.ndarray:
        return -np.array([self.H, self.VB])

    def points(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Planar (x, y) of the material points at unstretched arc lengths s from A."""
        return catenary_xy(self.H, self.VA, np.asarray(s, float), self.w, self.EA)

    @property
    def sag(self) -> float:
        """Largest vertical distance of the tether below the chord AB."""
        x, y = self.points(np.linspace(0.0, self.length, 4001))
        return float(np.max(self.rise * x / self.span - y))


def catenary_xy(H: Num, VA: Num, s: Num, w: Num, EA: Num) -> tuple[Num, Num]:
    """Planar (x, y) of the elastic catenary's material point at unstretched arc length s from
    its start A = (0, 0), for horizontal tension H and vertical tension VA at A (symbols or
    numbers; numpy arrays of s give numpy arrays)."""
    numeric = all(isinstance(v, (float, int, np.ndarray, np.floating)) for v in (H, VA, s))
    asinh, sqrt = (np.arcsinh, np.sqrt) if numeric else (ca.asinh, ca.sqrt)
    V = VA + w * s
    x = H * s / EA + H / w * (asinh(V / H) - asinh(VA / H))
    y = (VA * s + 0.5 * w * s**2) / EA + (sqrt(H**2 + V**2) - sqrt(H**2 + VA**2)) / w
    return x, y


def touchdown_start(span, rise, L, w, steps: int = 12):
    """(H, VA) of the inextensible tether lying on the ground (at the base's height) from the
    base to a touchdown point and hanging from there to the end (VA < 0 encodes the length
    on the ground, -VA / w): the start of the Newton steps on a slack tether with a ground.

    a = H / w solves f(a) = span - L + √(rise² + 2 a rise) - a acosh(1 + rise / a) = 0
    (f decreases in a; Newton in log a, steps clipped)."""
    rise = ca.fmax(rise, 1e-3)
    u = ca.log(ca.fmax(0.1 * (span + rise), 1e-2))
    for _ in range(steps):
        a = ca.exp(u)
        q = rise / a
        f = span - L + ca.sqrt(rise**2 + 2 * a * rise) - a * ca.acosh(1 + q)
        df = 2 * ca.sqrt(q / (q + 2)) - ca.acosh(1 + q)
        u = u - ca.fmin(ca.fmax(f / (a * df - 1e-12), -2), 2)
    a = ca.exp(u)
    hang = ca.sqrt(rise**2 + 2 * a * rise)
    return w * a, -w * ca.fmax(L - hang, 0)


def catenary_start(
    span, rise, L, w, EA, lam_steps: int = 6, h_steps: int = 8, ground: bool = False
):
    """(H, VA) of the inextensible catenary through the ends (or of the straight stretched
    tether, whichever pulls harder): the start of the elastic Newton steps (`ground`: of the
    tether lying on the ground where the catenary would hang below the base).

    λ solves sinh(λ)/λ = √(L² - rise²)/span by Newton from √(6 (ratio - 1)), which lies to
    the right of the root of this convex function, so the steps decrease monotonically."""
    chord = ca.sqrt(span**2 + rise**2)
    ratio = ca.sqrt(ca.fmax(L**2 - rise**2, 0) + 1e-12) / span
    ratio = ca.fmax(ratio, 1 + 1e-6)
    lam = ca.sqrt(6 * (ratio - 1))
    for _ in range(lam_steps):
        sh, ch = ca.sinh(lam), ca.cosh(lam)
        lam = lam - (sh / lam - ratio) / ((ch * lam - sh) / lam**2)
    H = ca.fmax(w * span / (2 * lam), EA * (chord / L - 1) * span / chord)
    # refine H on the elastic parabola: stretch H c L / (s EA) minus sag w² s⁴ / (24 H² c)
    # closes the gap c - L (monotone in H; Newton in log H), good across taut and slack
    a, b = chord * L / (span * EA), w**2 * span**4 / (24 * chord)
    u = ca.log(ca.fmax(H, 1e-3))
    for _ in range(h_steps):
        Hu = ca.exp(u)
        u = u - (a * Hu - b / Hu**2 - (chord - L)) / (a * Hu + 2 * b / Hu**2)
    H = ca.exp(u)
    lam = w * span / (2 * H)
    VA = 0.5 * w * (rise / ca.tanh(lam) - L)
    if ground:  # hanging below the base: lying on the ground instead
        Ht, VAt = touchdown_start(span, rise, L, w)
        H, VA = ca.if_else(VA < 0, Ht, H), ca.if_else(VA < 0, VAt, VA)
    return H, VA


def elastic_catenary(span: float, rise: float, length: float, w: float, EA: float) -> Catenary:
    """Solve the elastic catenary (unknowns H, VA) through two fixed points.

    span > 0 horizontal distance, rise vertical (B above A if positive), length the unstretched
    length, w the weight per unstretched length [N/m], EA the axial rigidity [N].
    """
    if span <= 0:
        raise ValueError(f"span: must be positive (not a vertical tether), got {span}")
    for key, v in (("length", length), ("w", w), ("EA", EA)):
        if v <= 0:
            raise ValueError(f"{key}: must be positive, got {v}")
    # starts: Peyrot-Goulois inextensible catenary (or the straight stretched tether if
    # tighter); then the same refined on the elastic parabola (better when very slack)
    chord = np.hypot(span, rise)
    slack = (length**2 - rise**2) / span**2 - 1.0
    lam = np.sqrt(3.0 * slack) if slack > 1e-6 else 1e-3
    h_pg = max(w * span / (2.0 * lam), EA * (chord / length - 1.0) * span / chord)
    lam = w * span / (2.0 * h_pg)
    starts = [(h_pg, 0.5 * w * (rise / np.tanh(lam) - length))]
    starts.append(tuple(float(v) for v in catenary_start(span, rise, length, w, EA)))
    msg = ""
    for h0, va0 in starts:

        def residual(z, h0=h0):
            H, VA = h0 * np.exp(z[0]), z[1] * h0
            x, y = catenary_xy(H, VA, length, w, EA)
            return [x / span - 1.0, (y - rise) / span]

        z, _, _, msg = fsolve(residual, [0.0, va0 / h0], full_output=True, xtol=1e-13)
        if np.max(np.abs(residual(z))) <= 1e-9:  # (ier 5 at round-off is a solution too)
            return Catenary(span, rise, length, w, EA, float(h0 * np.exp(z[0])), float(z[1] * h0))
    raise RuntimeError(
        f"elastic catenary did not converge (span {span}, rise {rise}, length {length}): {msg}"
    )


def static_nodes(
    span: float,
    rise: float,
    l_free: float,
    tp: TetherParams,
    n_segments: int,
    anchor_z: float = 0.0,
    start: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Static equilibrium of the lumped chain between (0, 0) and (span, rise), the anchor at
    height anchor_z (for the ground contact).

    Newton (CasADi rootfinder) from `start` (planar x, y of the interior nodes), else from the
    elastic catenary at the nodes' material points.
    Returns (ξ with zero velocities, planar force on the anchor, planar force on the end).
    """
    n_segments = check_segments(n_segments)
    if start is None:
        cat = elastic_catenary(span, rise, l_free, tp.rho * tp.g, tp.effective_EA(n_segments))
        x0, y0 = cat.points(np.arange(1, n_segments) * l_free / n_segments)
    else:
        x0, y0 = (np.asarray(v, float).ravel() for v in start)
    # the dynamic model at rest, without the max (every segment is taut at equilibrium)
    n = n_segments - 1
    q = ca.SX.sym("q", 2 * n)
    xi = ca.vec(ca.vertcat(q[:n].T, ca.DM.zeros(1, n), q[n:].T, ca.DM.zeros(1, n)))
    zero, a = ca.DM.zeros(3), ca.DM([0, 0, anchor_z])
    # the contact smoothed over 10 µm: Newton cycles on the kink of nodes lying on the ground
    out = tether_dynamics(xi, a, zero, a + ca.DM([span, 0, rise]), zero, l_free, tp, n_segments,
                          None, Switching("smooth", 1e3))  # fmt: skip
    res = ca.vertcat(out.xi_dot[1::4], out.xi_dot[3::4])
    opts = {**NEWTON_OPTS, "max_iter": 200} if start is not None else NEWTON_OPTS
    solver = ca.rootfinder("static", "newton", ca.Function("r", [q], [res]), opts)
    q_sol = solver(ca.vertcat(x0, y0))
    results = ca.Function("f", [q], [xi, out.f_anchor[[0, 2]], out.f_end[[0, 2]], out.tension])
    xi_val, fa_val, fe_val, t_val = (np.array(v).ravel() for v in results(q_sol))
    if t_val.min() <= 0:
        raise RuntimeError("static tether: a segment is slack at equilibrium")
    return xi_val, fa_val, fe_val
