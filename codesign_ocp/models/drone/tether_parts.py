"""A tether as a part of the closed loop: the dynamic lumped chain of the validation model
(`LumpedTether`, §3.2), or the same chain at rest for the NLP (`TetherAtRest`, §3.2, §4).

The validation model integrates the 4 (Ns - 1) node states. For the NLP:

the tether's axial modes (near 10³ rad/s) are two orders faster than the drone and the winch,
so the NLP models it in static equilibrium at every instant: the ``segments``-segment lumped
chain of the validation model at rest, without states or stiff modes. Its statics has a few
unknowns, which are **algebraic variables** of the NLP (their residuals are equality
constraints at every collocation point) and of the DAE simulations (IDAS):

- H, the horizontal tension (the same in every segment: nothing pushes sideways), and V0, the
  vertical tension of the first segment; segment i carries V0 + i W (W the node weight), its
  direction and stretched length ls (1 + T_i / EA) follow, and the segments must reach the
  drone (two residuals): a discrete catenary;
- with a ground (``tether.ground_z``), Lg, the length lying on it: the segments whose vertical
  tension would lie in [0, w Lg] lie flat (the ground carries their weight), so the chain
  hangs from its anchor down to a touchdown point, lies on the ground for Lg, and rises to the
  drone. Lg and the height of the lowest node above the ground are complementary (one is zero),
  written as a smoothed Fischer-Burmeister residual. The same holds for an anchor on the ground
  (then the chain lies from the anchor) and an anchor above it (it hangs below the anchor first).

A tether too long to lie straight on the ground and reach the drone (longer than the L-shaped
path down to the ground, along it and up) is taken as piled up on the ground without tension.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from .switching import Num, Switching
from .tether import (
    TetherForces,
    TetherParams,
    anchor_frame_term,
    catenary_start,
    check_segments,
    clearance,
    from_plane,
    n_states,
    plane_axis,
    state_names,
    static_nodes,
    tether_dynamics,
    to_plane,
)

#: magnitudes of the unknowns for the NLP's scaling
UNKNOWN_SCALES = {"H": 20.0, "V0": 20.0, "Lg": 10.0}


@dataclass(frozen=True)
class ChainShape:
    """The chain at rest for given unknowns: planar node positions and segment tensions."""

    x: Num  # row of the Ns + 1 node positions (anchor first), horizontal
    y: Num  # ... vertical, relative to the anchor
    V: Num  # row of the Ns segment vertical tensions
    T: Num  # row of the Ns segment tensions


@dataclass(frozen=True)
class TetherAtRest:
    """The lumped chain in static equilibrium between anchor and drone, with algebraic
    unknowns (H, V0) and, with a ground, Lg.

    ``inline``: no unknowns; (H, V0) of the chain hanging free (through the ground if it
    would reach it) by ``inline_steps`` Newton steps inside the expression from the closed-form
    catenary start: an ODE instead of a DAE, for the single-shooting search (CVODES). It is the
    same chain wherever the tether clears the ground, which the search's clearance limit
    demands."""

    params: TetherParams
    segments: int = 51
    inline: bool = False
    inline_steps: int = 4  # 1e-9 relative to the rootfinder's solution (tests)
    kind = "chain"
    n_states = 0

    @property
    def grounded(self) -> bool:
        return self.params.ground_z is not None and not self.inline

    @property
    def n_unknowns(self) -> int:
        return 0 if self.inline else 3 if self.grounded else 2

    @property
    def w(self) -> float:
        return self.params.rho * self.params.g

    @property
    def EA(self) -> float:
        return self.params.effective_EA(self.segments)

    def state_names(self, suffix: str = "") -> list[str]:
        return []

    def state_scales(self) -> list[float]:
        return []

    def unknown_names(self, suffix: str = "") -> list[str]:
        return [n + suffix for n in ("H", "V0", "Lg")[: self.n_unknowns]]

    def unknown_scales(self) -> list[float]:
        return [UNKNOWN_SCALES[n] for n in ("H", "V0", "Lg")[: self.n_unknowns]]

    def unknown_bounds(self) -> list[tuple[float, float]]:
        """H > 0 (the chain's direction is defined by it). Lg has no bound: its smoothed
        complementarity keeps it positive (about ε² / (2 gap) in the air), and a bound at 0
        would meet it there with a barrier multiplier of μ / Lg."""
        return [(1e-6, np.inf), (-np.inf, np.inf), (-np.inf, np.inf)][: self.n_unknowns]

    def rest_pairs(self, suffix: str = "") -> list[tuple[str, str]]:
        return []

    # ---- statics --------------------------------------------------------------------------
    def usable_length(self, L: Num, span: Num, rise: Num, height: Num, sw: Switching) -> Num:
        """The free length, less what would pile up on the ground: at most 0.99 of the
        L-shaped path down to the ground, along it and up to the drone."""
        if not self.grounded:
            return L
        path = height + span + height + rise
        return L - sw.max0(L - 0.99 * path, 1.0)

    def shape(self, H: Num, V0: Num, Lg: Num, L: Num, sw: Switching) -> ChainShape:
        """Node positions and tensions of the chain of unstretched length L at rest."""
        n = self.segments
        W = self.w * L / n
        u = V0 + ca.DM(np.arange(n)).T * W
        # on the ground: the verticals in [0, w Lg] are carried by it (flat segments)
        V = u - sw.clamp(u, 0, self.w * Lg, self.params.tension_scale) if self.grounded else u
        T = ca.sqrt(H**2 + V**2)
        stretch = (L / n) * (1 + T / self.EA) / T
        zero = ca.DM.zeros(1, 1)
        return ChainShape(
            ca.horzcat(zero, ca.cumsum(stretch * H, 1)),
            ca.horzcat(zero, ca.cumsum(stretch * V, 1)),
            V,
            T,
        )

    def residual(
        self, z: Num, span: Num, rise: Num, L: Num, height: Num, sw: Switching
    ) -> tuple[Num, ChainShape]:
        """The residuals of the unknowns z (zero at rest): the chain's end at the drone
        (divided by 1 m), and with a ground the complementarity of Lg and the height of the
        lowest interior node above the ground (a smoothed Fischer-Burmeister function, zero
        when one of them is and the other is not negative); and the chain's shape.
        `height`: the anchor's height above the ground."""
        Lg = z[2] if self.grounded else 0
        L = self.usable_length(L, span, rise, height, sw)
        c = self.shape(z[0], z[1], Lg, L, sw)
        res = [c.x[-1] - span, c.y[-1] - rise]
        if self.grounded:
            # the lowest interior node's height above the ground; a chain rising from its
            # anchor (V0 > 0) lies nowhere (else (V0, Lg) and (V0 + w d, Lg + d) would be the
            # same shape)
            gap = (
                sw.min(height + c.y[1:-1], 10.0) + sw.max0(z[1], self.params.tension_scale) / self.w
            )
            eps = 0.0 if sw.law == "exact" else 1.0 / sw.sharpness
            res.append(Lg + gap - ca.sqrt(Lg**2 + gap**2 + eps**2))
        return ca.vertcat(*res), c

    def inline_unknowns(self, span: Num, rise: Num, L: Num, sw: Switching) -> Num:
        """(H, V0) of the free chain by Newton steps from the closed-form catenary start (H
        kept positive and the steps bounded far from the solution, where an integrator may
        try states)."""
        z, p = ca.SX.sym("z", 2), ca.SX.sym("p", 4)  # span, rise, length, sharpness
        r, _ = self.residual(z, p[0], p[1], p[2], 0.0, Switching(sw.law, p[3]))
        J = ca.jacobian(r, z)
        det = J[0, 0] * J[1, 1] - J[0, 1] * J[1, 0]
        det = ca.if_else(ca.fabs(det) > 1e-200, det, 1e-200)
        dz = ca.vertcat(J[1, 1] * r[0] - J[0, 1] * r[1], -J[1, 0] * r[0] + J[0, 0] * r[1]) / det
        size = 0.5 * (ca.fabs(z[0]) + ca.fabs(z[1]))
        dz = ca.vertcat(ca.fmin(dz[0], 0.5 * z[0]), ca.fmin(ca.fmax(dz[1], -size), size))
        step = ca.Function("chain_newton", [z, p], [z - dz])
        H, VA = catenary_start(span, rise, L, self.w, self.EA)
        zk = ca.vertcat(H, VA + 0.5 * self.w * L / self.segments)
        pk = ca.vertcat(span, rise, L, sw.sharpness)
        for _ in range(self.inline_steps):
            zk = step(zk, pk)
        return zk

    def height_at(self, H: Num, VA: Num, x: Num) -> Num:
        """Height above the anchor of the hanging chain (horizontal tension H, vertical
        tension VA at the anchor) at horizontal distance x: the catenary
        (H/w)(cosh(a + wx/H) - cosh a), sinh a = VA/H, in a form that does not overflow
        (the stretch, T/EA, left out)."""
        u = ca.fmin(self.w * x / H, 30.0)
        a = ca.asinh(VA / H)
        return (H / self.w) * 2 * ca.sinh(a + u / 2) * ca.sinh(u / 2)

    def evaluate(self, xi, z, anchor_pos, anchor_vel, end_pos, end_vel, l_free, switching):
        axis = plane_axis(anchor_pos, end_pos)
        span, rise = to_plane(end_pos, anchor_pos, axis)
        height = anchor_pos[2] - (self.params.ground_z or 0.0)
        if self.inline:
            z = self.inline_unknowns(span, rise, l_free, switching)
        res, c = self.residual(z, span, rise, l_free, height, switching)
        if self.inline:
            res = ca.SX(0, 1)
        half = 0.5 * self.w * l_free / self.segments  # the end nodes carry half a segment each
        H = z[0]
        fa = (H, c.V[0] - half)
        fe = (-H, -(c.V[-1] + half))
        zero = ca.DM.zeros(3, 1)
        tension = ca.vertcat(c.T[0], c.T[-1])
        # besides the nodes, the chain's height where the clearance radius begins: a tether
        # rising from its anchor is lowest there, between nodes that a coarse chain (the
        # search's) places metres apart
        xr = ca.fmin(self.params.clearance_radius, span)
        yr = self.height_at(H, c.V[0] - half, xr)
        gap = clearance(
            ca.horzcat(c.x[1:-1], xr),
            anchor_pos[2] + ca.horzcat(c.y[1:-1], yr),
            self.params,
            switching,
        )
        return TetherForces(
            ca.SX(0, 1),
            res,
            from_plane(fa[0], fa[1], zero, axis),
            from_plane(fe[0], fe[1], zero, axis),
            tension,
            gap,
        )

    def anchor_acceleration(self, anchor_pos: Num, end_pos: Num, anchor_acc: Num) -> Num:
        """None: the chain at rest has no states (its statics holds in any frame)."""
        return ca.DM(0, 1)

    # ---- numbers ------------------------------------------------------------------------
    def solve(
        self, span: float, rise: float, L: float, anchor_z: float = 0.0,
        switching: Switching | None = None, z0: np.ndarray | None = None,
    ) -> np.ndarray:  # fmt: skip
        """The unknowns at rest for one geometry (Newton from the free elastic catenary, or
        from z0); ValueError if Newton does not converge."""
        sw = switching or Switching("smooth", 1000.0)
        height = anchor_z - (self.params.ground_z or 0.0)
        zs = ca.SX.sym("z", self.n_unknowns)
        res, _ = self.residual(zs, span, rise, L, height, sw)
        f = ca.Function("r", [zs], [res])
        starts = [z0] if z0 is not None else []
        H, VA = (float(v) for v in catenary_start(span, rise, L, self.w, self.EA))
        W = self.w * L / self.segments
        starts.append(np.r_[max(H, 1e-3), VA + 0.5 * W, 0.0][: self.n_unknowns])
        if self.grounded:  # lying on the ground from where the free catenary would dip
            starts.append(np.r_[max(H, 1e-3), 0.0, max(L - np.hypot(span, rise), 0.0)])
            # hanging straight down to the ground, lying, rising straight to the drone
            lying = max(L - height - (height + rise), 0.0)
            for h_frac in (1.0, 0.1):
                starts.append(np.r_[h_frac * self.w * height + 1e-3, -self.w * height,
                                    0.9 * lying])  # fmt: skip
        rf = ca.rootfinder("rest_tether", "newton", f,
                           {"abstol": 1e-10, "max_iter": 60, "error_on_fail": False})  # fmt: skip
        for s in starts:
            zz = np.array(rf(s)).ravel()
            r = np.array(f(zz)).ravel()
            if np.all(np.isfinite(r)) and np.abs(r).max() < 1e-8 and zz[0] > 0:
                return zz
        raise ValueError(
            f"tether at rest: no equilibrium found (span {span:.3g}, rise {rise:.3g}, "
            f"length {L:.4g})"
        )

    def rest_guess(
        self, span: float, rise: float, l_free: float, anchor_z: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray]:
        if self.inline:
            return np.zeros(0), np.zeros(0)
        return np.zeros(0), self.solve(span, rise, l_free, anchor_z)

    def shape_at_rest(
        self, span: float, rise: float, L: float, anchor_z: float = 0.0
    ) -> ChainShape:
        """The numeric shape of the chain at rest for one geometry (node rows as numpy)."""
        sw = Switching("smooth", 1000.0)
        z = self.solve(span, rise, L, anchor_z, sw)
        height = anchor_z - (self.params.ground_z or 0.0)
        _, c = self.residual(ca.DM(z), span, rise, L, height, sw)
        return ChainShape(*(np.array(ca.evalf(v)).ravel() for v in (c.x, c.y, c.V, c.T)))


@dataclass(frozen=True)
class LumpedTether:
    """The dynamic lumped-mass tether of §3.2 as a part of the closed loop (validation model):
    4 (Ns - 1) node states, no algebraic unknowns."""

    params: TetherParams
    segments: int = 51
    kind = "dynamic"
    n_unknowns = 0

    def __post_init__(self) -> None:
        check_segments(self.segments)

    @property
    def n_states(self) -> int:
        return n_states(self.segments)

    def state_names(self, suffix: str = "") -> list[str]:
        return state_names(self.segments, suffix)

    def state_scales(self) -> list[float]:
        return [10.0, 1.0, 10.0, 1.0] * (self.segments - 1)

    def unknown_names(self, suffix: str = "") -> list[str]:
        return []

    def unknown_scales(self) -> list[float]:
        return []

    def unknown_bounds(self) -> list[tuple[float, float]]:
        return []

    def rest_pairs(self, suffix: str = "") -> list[tuple[str, str]]:
        """(position-like state, its velocity) of every node: the unknowns of a rest state
        and the accelerations that vanish there."""
        return [
            (f"n{i}_{c}{suffix}", f"n{i}_v{c}{suffix}")
            for i in range(1, self.segments)
            for c in ("x", "y")
        ]

    def evaluate(self, xi, z, anchor_pos, anchor_vel, end_pos, end_vel, l_free, switching):
        out = tether_dynamics(
            xi, anchor_pos, anchor_vel, end_pos, end_vel, l_free, self.params, self.segments,
            switching,
        )  # fmt: skip
        inner = out.nodes[:, 1:-1]
        dist = ca.sqrt((inner[0, :] - anchor_pos[0]) ** 2 + (inner[1, :] - anchor_pos[1]) ** 2)
        gap = clearance(dist, inner[2, :], self.params, switching)
        return TetherForces(out.xi_dot, ca.SX(0, 1), out.f_anchor, out.f_end, out.tension.T, gap)

    def anchor_acceleration(self, anchor_pos: Num, end_pos: Num, anchor_acc: Num) -> Num:
        """The accelerating anchor's term in the node states' derivative (relative states)."""
        return anchor_frame_term(anchor_acc, anchor_pos, end_pos, self.segments)

    def rest_guess(
        self, span: float, rise: float, l_free: float, anchor_z: float = 0.0
    ) -> tuple[np.ndarray, np.ndarray]:
        """(node states, unknowns) of the chain at rest between the ends, for Newton: from the
        chain at rest of the NLP (with its ground), which the lumped chain with its contact
        reproduces within the contact's penetration."""
        start = None
        if self.params.ground_z is not None:
            c = TetherAtRest(self.params, self.segments).shape_at_rest(span, rise, l_free, anchor_z)
            start = (c.x[1:-1], c.y[1:-1])
        xi, _, _ = static_nodes(span, rise, l_free, self.params, self.segments, anchor_z, start)
        return xi, np.zeros(0)
