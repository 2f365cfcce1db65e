"""Validation of drone designs: re-simulation with the validation model over named flights.

The validation model is the configuration's closed loop with dynamic lumped tethers (51
segments, Table 3.2) and the exact switching law (`DroneProblemConfig.validation_loop`); every
reported design is validated on the co-design flight and on the long flight, with its cost,
its metrics and whether every limit of SPEC §3.4 held (`within_limits`).
"""

from __future__ import annotations

import time
from pathlib import Path

from ...errors import ProblemError
from .config import DroneProblemConfig
from .flights import Flight
from .shooting import design_vector
from .simulation import design_dict, simulate


def validate(
    design,
    cfg: DroneProblemConfig | None = None,
    flight: Flight | None = None,
    segments: int | None = None,
) -> dict:
    """The design re-simulated by the validation model over `flight` (default: the co-design
    flight) from its rest state: cost, metrics, limits. The record keeps the simulation
    itself under ``result`` (see `summary_entry`)."""
    cfg = cfg or DroneProblemConfig()
    fl = flight or cfg.flight
    t = time.perf_counter()
    loop = cfg.validation_loop(segments)
    segments = loop.tether.segments
    d = design_vector(design, cfg.design_names())
    res = simulate(loop, d, fl)
    limits = res.limits()
    return {
        "design": dict(zip(cfg.design_names(), map(float, d))),
        "station_designs": design_dict(loop, res.design) if loop.n_drones > 1 else None,
        "flight": fl.name,
        "completed": res.completed,
        "message": res.message,
        # a flight that stopped early has no cost; what it cost up to the stop is kept apart
        "cost": res.cost if res.completed else None,
        "cost_until_stop": None if res.completed else res.cost,
        "cost_terms": res.cost_terms,
        "metrics": res.metrics(),
        "limits": limits,
        "within_limits": res.completed and all(r["ok"] for r in limits.values()),
        "segments": segments,
        "law": "exact",
        "time_s": time.perf_counter() - t,
        "result": res,
    }


def validate_flights(
    design, cfg: DroneProblemConfig, segments: int | None = None
) -> dict[str, dict]:
    """`validate` on the configuration's flights, keyed by flight name (``codesign``, ``long``)."""
    return {name: validate(design, cfg, fl, segments) for name, fl in cfg.flights().items()}


def summary_entry(v: dict) -> dict:
    """A JSON-friendly validation record (without the trajectories)."""
    return {
        k: val
        for k, val in v.items()
        if k != "result" and not (k == "station_designs" and val is None)
    }


def validation_record(cfg: DroneProblemConfig, design: dict, segments: int | None = None) -> dict:
    """The design re-simulated with the validation model and the exact law on every
    flight of the configuration, keyed by flight name (JSON). The record of each flight the
    NLP co-designs over is marked ``nlp_scenario`` (the strategy compares it with that
    scenario's cost in the NLP)."""
    out = {k: summary_entry(v) for k, v in validate_flights(design, cfg, segments).items()}
    for name in cfg.nlp_flights:
        out[name]["nlp_scenario"] = name
    return out


def simulation_cases(
    cfg: DroneProblemConfig, design: dict | None, flight: str | None, folder: Path
) -> dict:
    """``codesign simulate`` of a drone problem: the design (default: the initial one) flown by
    the validation model over the named flight (default: every flight) from its rest state;
    records, trajectories, and the flight figures in ``folder/figures`` (for a chain, its
    figures as well, and the long flight as a GIF)."""
    from .chain_figures import chain_figures
    from .figures import flight_figures

    flights = cfg.flights()
    if flight is not None and flight not in flights:
        raise ProblemError(f"--flight: no flight {flight!r} (flights: {', '.join(flights)})")
    names = [flight] if flight else list(flights)
    d = design if design is not None else dict(zip(cfg.design_names(),
                                                   cfg.initial_design_vector()))  # fmt: skip
    records, trajectories = {}, {}
    for name in names:
        v = validate(d, cfg, flights[name])
        res = v["result"]
        records[name] = summary_entry(v)
        trajectories[name] = {
            "t": res.t,
            "states": dict(zip(res.loop.state_names, res.x.T)),
            "controls": {},
        }
        flight_figures({name: res}, Path(folder) / "figures", prefix=f"{name}_")
        if res.loop.n_drones > 1:  # the long flight also as a GIF (60 frames, 4.7 s)
            chain_figures({name: res}, Path(folder) / "figures", prefix=f"{name}_",
                          animation=name == "long")  # fmt: skip
    return {"design": v["design"], "records": records, "trajectories": trajectories}
