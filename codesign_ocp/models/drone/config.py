"""How a drone co-design is posed: the configuration, its flights and the NLP's model.

`DroneProblemConfig` holds everything the YAML file states about a drone problem (the
system's constants, the co-design and long flights, the NLP's tether model, grid and
smoothing, the initial design); it makes the NLP's closed loop (`nlp_loop`) and the
validation model (`validation_loop`) of `system.ClosedLoop`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import casadi as ca
import numpy as np

from . import tether
from .flights import GROUND_CODESIGN, GROUND_LONG, Flight
from .station import DESIGN_NAMES, StationDesign
from .switching import EXACT, Switching
from .system import REF_NAMES, ClosedLoop, SystemParams
from .tether_parts import LumpedTether, TetherAtRest

XP_UNITS = {"xsmax": "m", "r": "m", "KINT": "1/s^2", "KPROP": "1/s", "XI": "m", "XII": "m"}
TETHER_MODELS = ("quasi_static", "dynamic")


@dataclass
class DroneProblemConfig:
    """How the co-design NLP is posed (defaults: SPEC §3.4's 60 s flight, ground station)."""

    params: SystemParams = field(default_factory=SystemParams)
    flight: Flight = GROUND_CODESIGN
    long_flight: Flight | None = GROUND_LONG  # the validation flight every design must hold
    N: int = 300
    tether_model: str = "quasi_static"  # or "dynamic"
    segments: int = 51
    sharpness: float = 1000.0
    design: StationDesign = field(default_factory=StationDesign)
    # the end stops of the spring as stiff one-sided springs (k_stop); False: no stop force in
    # the NLP, the stroke 0 <= xs <= xsmax is a path constraint instead (at the optimum the
    # stop force is zero, SPEC §3.4; the smoothed stops push before contact and are stiff)
    stops: bool = False
    # one design per station instead of one shared by every station (SPEC §5)
    per_station: bool = False
    # the pulley's inertia in the NLP (and its search): without it c_p ẋs = F_w - ks xs + F_stop;
    # with a taut tether the pulley is a lightly damped mode near 90 rad/s, unresolved at the
    # NLP's grid (the validation model keeps it)
    pulley_inertia: bool = False
    # the NLP (and its search) keep this much more ground clearance than the limit: the
    # dynamic tether of the validation model dips below the chain at rest by its waves
    clearance_margin: float = 0.5
    # the NLP (and its search) keep this much tether on the drum (lt <= L_tot - margin): a
    # design that unwinds the whole tether on the co-design flight runs it out on a longer one
    unwound_margin: float = 0.0
    # segments of the validation model's dynamic tethers (Table 3.2)
    validation_segments: int = 51
    # segments of the single-shooting search's chain at rest (3x faster at 10 than at 51,
    # the cost within 0.01 %: the NLP refines the design on its own chain)
    search_segments: int = 10
    #: SLSQP's tolerance in the design search and the shooting yardsticks (the NLP after the
    #: search converges the rest); with its simulations at CVODES rtol 1e-6 SLSQP meets their
    #: noise below 1e-5 and ends in "positive directional derivative for linesearch"
    search_ftol: float = 1e-5
    #: CVODES' relative tolerance in the search's simulations (absolute: a tenth of it).
    #: ground.yaml: 1e-8 with search_ftol 1e-6 converges to one design, where at 1e-6 SLSQP
    #: ended where the simulations' noise let it; above_ground.yaml: 1e-8 leads SLSQP to a
    #: worse local optimum (4.3138 against 4.2846 at 1e-6)
    search_rtol: float = 1e-6
    #: the search's simulations with their right-hand sides compiled by gcc (`compiled`):
    #: the same numbers, 10x faster per simulation after some 15 s of compiling once per
    #: process; CasADi's virtual machine if False, or if no compiler works
    search_jit: bool = True
    #: the flights the NLP (and its search) co-designs over, as scenarios sharing one design,
    #: with the weight of each flight's mean cost in the objective: the co-design flight alone
    #: (default), or also the long flight, so that the design holds it by construction
    nlp_flights: dict[str, float] = field(default_factory=lambda: {"codesign": 1.0})
    #: grid intervals over the long flight (None: the co-design flight's step): the long
    #: flight is in the NLP to hold its limits, which a coarser grid may do at less cost
    long_N: int | None = None

    def __post_init__(self) -> None:
        if self.tether_model not in TETHER_MODELS:
            raise ValueError(f"tether: 'quasi_static' or 'dynamic', got {self.tether_model!r}")
        tether.check_segments(self.segments)
        tether.check_segments(self.validation_segments)
        tether.check_segments(self.search_segments)
        if int(self.N) != self.N or self.N < 1:
            raise ValueError(f"N: a positive integer is needed, got {self.N}")
        if not self.sharpness > 0:
            raise ValueError(f"sharpness: must be positive, got {self.sharpness}")
        if isinstance(self.search_ftol, bool) or not (
            isinstance(self.search_ftol, int | float) and self.search_ftol > 0
        ):
            raise ValueError(f"search_ftol: must be a positive number, got {self.search_ftol!r}")
        if isinstance(self.search_rtol, bool) or not (
            isinstance(self.search_rtol, int | float) and 0 < self.search_rtol < 1
        ):
            raise ValueError(
                f"search_rtol: a number between 0 and 1 is needed, got {self.search_rtol!r}"
            )
        if not isinstance(self.search_jit, bool):
            raise ValueError(f"search_jit: true or false, got {self.search_jit!r}")
        if self.long_N is not None and (
            isinstance(self.long_N, bool) or not isinstance(self.long_N, int) or self.long_N < 1
        ):
            raise ValueError(f"long_N: a positive integer is needed, got {self.long_N!r}")
        if not self.clearance_margin >= 0:
            raise ValueError(f"clearance_margin: must be >= 0, got {self.clearance_margin}")
        if not 0 <= self.unwound_margin < self.params.station.L_tot:
            raise ValueError(
                f"unwound_margin: must be >= 0 and below L_tot, got {self.unwound_margin}"
            )
        p = self.params
        for fl in self.flights().values():
            if fl.n_drones != p.n_drones:
                raise ValueError(f"flight: {fl.n_drones} drone references for {p.n_drones} drones")
            fl.check(p.base, p.tether.ground_z, p.station.L_tot)
        known = self.flights()
        if "codesign" not in self.nlp_flights:
            raise ValueError("flights: the co-design flight 'codesign' must be one of them")
        for name, w in self.nlp_flights.items():
            if name not in known:
                raise ValueError(f"flights.{name}: no such flight (flights: {', '.join(known)})")
            if isinstance(w, bool) or not isinstance(w, int | float) or not w >= 0:
                raise ValueError(f"flights.{name}: a weight >= 0 is needed, got {w!r}")

    def flights(self) -> dict[str, Flight]:
        """The named flights of the configuration: ``codesign`` and ``long``."""
        out = {"codesign": self.flight}
        if self.long_flight is not None:
            out["long"] = self.long_flight
        return out

    def nlp_flight_grid(self) -> list[tuple[Flight, float, int]]:
        """(flight, weight of its mean cost, grid intervals N) of each flight of the NLP: the
        co-design flight on ``N`` intervals, the others at the same step."""
        fls = self.flights()
        return [
            (fls[n], float(w), self.grid_intervals(fls[n])) for n, w in self.nlp_flights.items()
        ]

    def grid_intervals(self, flight: Flight) -> int:
        """The NLP's grid intervals over `flight`: ``N`` over the co-design flight, ``long_N``
        (else the same step) over any other."""
        if flight.name == "codesign":
            return int(self.N)
        if self.long_N is not None:
            return int(self.long_N)
        return max(1, round(self.N * flight.duration / self.flight.duration))

    def tether_part(self):
        """The NLP's tether model."""
        tp = self.params.tether
        if self.tether_model == "dynamic":
            return LumpedTether(tp, self.segments)
        return TetherAtRest(tp, self.segments)

    def nlp_params(self) -> SystemParams:
        """The parameters of the NLP's model: without the stop springs unless ``stops``, the
        ground clearance raised by ``clearance_margin``, ``unwound_margin`` kept on every drum,
        the pulley's inertia if ``pulley_inertia``."""
        p = self.params
        tp = replace(p.tether, ground_clearance=p.tether.ground_clearance + self.clearance_margin)
        st = replace(
            p.station, pulley_inertia=self.pulley_inertia, drum_reserve=self.unwound_margin
        )
        st = st if self.stops else replace(st, k_stop=1e-12)
        return replace(p, tether=tp, station=st)

    def nlp_loop(self, sharpness) -> ClosedLoop:
        """The closed loop of the NLP: its tether model, the smoothed switching law."""
        return ClosedLoop(self.nlp_params(), self.tether_part(), Switching("smooth", sharpness))

    def search_loop(self, sharpness) -> ClosedLoop:
        """The single-shooting search's closed loop: the NLP's, with a chain of
        ``search_segments`` at rest solved inside the expression (an ODE) and hanging free:
        where the tether clears the ground, which the search's clearance limit demands, the
        same model."""
        if self.tether_model == "dynamic":
            return self.nlp_loop(sharpness)
        part = TetherAtRest(self.params.tether, self.search_segments, inline=True)
        return ClosedLoop(self.nlp_params(), part, Switching("smooth", sharpness))

    def validation_loop(self, segments: int | None = None) -> ClosedLoop:
        """The validation model: dynamic lumped tethers (``validation_segments`` unless
        `segments`), exact switching law."""
        part = LumpedTether(self.params.tether, segments or self.validation_segments)
        return ClosedLoop(self.params, part, EXACT)

    def design_names(self) -> list[str]:
        """Names of the NLP's design variables."""
        n = self.params.n_drones
        if n == 1 or not self.per_station:
            return list(DESIGN_NAMES)
        return [f"{d}_{k}" for k in range(1, n + 1) for d in DESIGN_NAMES]

    def initial_design_vector(self) -> np.ndarray:
        """The initial design in the order of `design_names`."""
        reps = self.params.n_drones if self.per_station and self.params.n_drones > 1 else 1
        return np.tile(self.design.vector, reps)

    def station_designs(self, design):
        """One design per station (a symbol or numbers) from the NLP's design variables."""
        if self.params.n_drones > 1 and not self.per_station:
            return ca.repmat(design, self.params.n_drones, 1)
        return design


def ref_names(n_drones: int) -> list[str]:
    """Names of the reference data inputs, drone by drone."""
    sfx = [""] if n_drones == 1 else [f"_{k}" for k in range(1, n_drones + 1)]
    return [r + s for s in sfx for r in REF_NAMES]


def at_rest(loop: ClosedLoop) -> list[str]:
    """States fixed at zero at the start: velocities, winch speeds, integrals."""
    _, zero, _ = loop.rest_roles
    return [loop.state_names[i] for i in zero]


def rest_state(
    cfg: DroneProblemConfig, design: np.ndarray, sharpness: float
) -> tuple[np.ndarray, np.ndarray]:
    """The NLP model's static equilibrium at the first waypoints for a numeric design:
    (states, algebraic unknowns)."""
    return cfg.nlp_loop(sharpness).rest_state(design, cfg.flight.start())
