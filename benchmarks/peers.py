"""The same problems solved by this toolkit and by peers (rockit, dymos), side by side in one run.

Cart-pole: Kelly (2017) swing-up (examples.cart_pole): T = 2 s, move 1 m, |F| <= 20 N,
|q1| <= 2 m, J = int F^2 dt; continuous optimum J* = 58.8076674582 (Legendre-3, N = 200 and 400
agree to 3e-10). The same IPOPT options for every tool, the toolkit's (tol 1e-8, MUMPS
without its permuting scaling: `ipopt_as_toolkit`), same scheme where both have it: Radau
collocation of degree 3 on N intervals.

- toolkit, held force (`parameterization: constant`, what rockit's controls are): the
  like-for-like comparison with rockit;
- toolkit, node controls (its default) and Legendre-3 nodes: its best settings, for the
  work-precision view (time to reach a given objective error) and the comparison with dymos;
- rockit (`pip install -e '.[peers]'`): DirectCollocation(degree=3, scheme="radau"), controls
  held per interval, Opti as rockit builds it, expanded to SX and with the simple bounds
  detected (`ROCKIT_CASADI`), as a rockit user sets the solver up;
- dymos (`pip install -e '.[peers]'`): Radau of order 3, controls at the nodes, IPOPT through
  cyipopt by the OpenMDAO driver of benchmarks/om_ipopt.py (pyOptSparse is not on PyPI; see
  the notes in the generated Markdown for why the comparison is fair and where it is not);
  each run in a fresh process, its peak memory recorded, and a run whose memory or time,
  extrapolated from the runs before, exceeds the machine is skipped with that reason.

Suspension: the simultaneous co-design of problems/suspension/thesis.yaml (two roads sharing
the plant, u held over 10 samples), by the toolkit (Radau-3, and the file's own trapezoidal
rule) and written in rockit (Radau-3: rockit has no trapezoidal collocation).

Build = problem construction + transcription + IPOPT set-up; solve = the IPOPT call (rockit's: a
second solve from the same start, its transcription and solver kept); total = build + solve.
Writes benchmarks/results/peers.json and peers.md. Peers that are not installed are skipped
with the reason.

    python benchmarks/peers.py [--sizes 100 400 1600] [--precision-sizes 25 50 100 200 400 800]
                               [--dymos-sizes 25 50 100 200 400 800 1600]
                               [--max-run-minutes 40] [--suspension-set KEY=VALUE]
                               [--no-suspension]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time
from pathlib import Path

import casadi as ca
import numpy as np

from codesign_ocp import examples
from codesign_ocp.atomic import write_json, write_text
from codesign_ocp.nlp import TranscribedNLP
from codesign_ocp.solver import Solver, ipopt_options

J_STAR = 58.8076674582
IPOPT = {"tol": 1e-8, "max_iter": 3000, "linear_solver": "mumps"}


def ipopt_as_toolkit(options: dict) -> dict:
    """The IPOPT options the toolkit's Solver runs with when given `options` (its defaults
    under them, among which MUMPS without its MC64 permuting scaling: see solver.DEFAULT_IPOPT), by
    bare name and without the print options: what every peer is given, so all run one IPOPT.
    Without it rockit's suspension took 179 iterations at 7.5 s each (tf = 0.1 s): MUMPS delayed
    pivots and reallocated its memory, IPOPT corrected the inertia at almost every iteration."""
    merged = {k[6:]: v for k, v in ipopt_options(options).items() if k.startswith("ipopt.")}
    return {k: v for k, v in merged.items() if k not in ("print_level", "sb")}


#: CasADi options a rockit user gives the NLP solver: one SX graph (rockit's own examples do),
#: and the bounds on single variables passed to IPOPT as bounds (rockit's Opti transcription
#: makes every bound a general constraint; CasADi's nlpsol detects them back)
ROCKIT_CASADI = {"expand": True, "detect_simple_bounds": True}


def rockit_solver_options(options: dict, print_level: int = 0) -> dict:
    """`ocp.solver("ipopt", ...)`'s options: the toolkit's IPOPT options (`ipopt_as_toolkit`)
    under CasADi's ``ipopt.`` prefix, with `ROCKIT_CASADI`."""
    ipopt = {f"ipopt.{k}": v for k, v in ipopt_as_toolkit(options).items()}
    ipopt.update({"ipopt.print_level": print_level, "ipopt.sb": "yes"})
    return {**ipopt, **ROCKIT_CASADI, "print_time": print_level > 0}


def toolkit(N: int, scheme: str = "radau", degree: int = 3, held: bool = False) -> dict:
    t = time.perf_counter()
    p = examples.cart_pole(N)
    if held:
        p.variables["F"].parameterization = "constant"
    solver = Solver(TranscribedNLP(p, scheme, degree), IPOPT)
    solver.function()
    build = time.perf_counter() - t
    sol = solver.solve()
    label = f"toolkit {scheme}-{degree} " + ("held" if held else "node")
    return row(label, N, build, sol.time_solve_s, sol.objective, sol.status, sol.iterations)


def rockit_run(N: int) -> dict:
    import rockit

    t = time.perf_counter()
    ocp = rockit.Ocp(T=2.0)
    q1, q2, w1, w2 = ocp.state(), ocp.state(), ocp.state(), ocp.state()
    F = ocp.control()
    m1, m2, ell, g = 1.0, 0.3, 0.5, 9.81
    c, s = ca.cos(q2), ca.sin(q2)
    a1 = (ell * m2 * s * w2**2 + F + m2 * g * c * s) / (m1 + m2 * (1 - c**2))
    a2 = -(ell * m2 * c * s * w2**2 + F * c + (m1 + m2) * g * s) / (
        ell * m1 + ell * m2 * (1 - c**2)
    )
    ocp.set_der(q1, w1)
    ocp.set_der(q2, w2)
    ocp.set_der(w1, a1)
    ocp.set_der(w2, a2)
    ocp.add_objective(ocp.integral(F**2))
    ocp.subject_to(-20 <= (F <= 20))
    ocp.subject_to(-2 <= (q1 <= 2))
    for x, v0, v1 in ((q1, 0, 1.0), (q2, 0, math.pi), (w1, 0, 0), (w2, 0, 0)):
        ocp.subject_to(ocp.at_t0(x) == v0)
        ocp.subject_to(ocp.at_tf(x) == v1)
    ocp.set_initial(q1, ocp.t / 2)
    ocp.set_initial(q2, math.pi * ocp.t / 2)
    ocp.solver("ipopt", rockit_solver_options(IPOPT))
    ocp.method(rockit.DirectCollocation(N=N, degree=3, scheme="radau"))
    sol = ocp.solve()
    total = time.perf_counter() - t
    # IPOPT's own time: rockit keeps its transcription and solver, so a second solve from the
    # same start is the solve alone (the stats of CasADi 3.8 have no total wall time)
    t = time.perf_counter()
    ocp.solve()
    ipopt_s = time.perf_counter() - t
    st = sol.stats
    J = float(sol.value(ocp.objective))
    return row(
        "rockit radau-3 held", N, total - ipopt_s, ipopt_s, J, st["return_status"], st["iter_count"]
    )


def dymos_run(N: int, scheme: str = "radau") -> dict:
    """dymos (OpenMDAO) with its own cart-pole ODE (dymos.examples.cart_pole, analytic partials,
    the same equations), Radau (or Gauss-Lobatto) of order 3 on N segments, compressed, controls
    at every node; IPOPT through cyipopt (benchmarks/om_ipopt.py) with the same options plus its
    quasi-Newton Hessian (OpenMDAO has no second derivatives). The cost F^2 is a state's final
    value (dymos has no Lagrange term). Build = setup, final_setup and the total colouring."""
    import dymos as dm
    import openmdao.api as om
    from dymos.examples.cart_pole.cartpole_dynamics import CartPoleDynamics
    from om_ipopt import CyIpoptDriver  # also keeps OpenMDAO's files out of the tree

    t = time.perf_counter()
    p = om.Problem(reports=False)
    tx = (dm.Radau if scheme == "radau" else dm.GaussLobatto)(num_segments=N, order=3)
    phase = dm.Phase(transcription=tx, ode_class=CartPoleDynamics)
    traj = p.model.add_subsystem("traj", dm.Trajectory())
    traj.add_phase("phase", phase)
    phase.set_time_options(fix_initial=True, fix_duration=True, duration_val=2.0, units="s")
    for name, rate, units, lim in (
        ("x", "x_dot", "m", 2.0),
        ("x_dot", "x_dotdot", "m/s", None),
        ("theta", "theta_dot", "rad", None),
        ("theta_dot", "theta_dotdot", "rad/s", None),
    ):
        kw = {"lower": -lim, "upper": lim} if lim else {}
        phase.add_state(
            name, fix_initial=True, fix_final=True, rate_source=rate, units=units, shape=(1,), **kw
        )
    phase.add_state("energy", fix_initial=True, rate_source="e_dot", units="N**2*s", shape=(1,))
    # the dymos example's control scaling (ref 0.01)
    phase.add_control(
        "f", lower=-20, upper=20, ref=0.01, units="N", shape=(1,), continuity=True,
        rate_continuity=False,
    )  # fmt: skip
    for name, val in (("m_cart", 1.0), ("m_pole", 0.3), ("l_pole", 0.5)):
        phase.add_parameter(name, val=val, opt=False, static_target=True)
    phase.add_objective("energy", loc="final")
    p.driver = CyIpoptDriver()
    p.driver.opt_settings.update({**ipopt_as_toolkit(IPOPT), "print_level": 0, "sb": "yes"})
    p.driver.declare_coloring(show_summary=False)
    p.setup(check=False)
    phase.set_time_val(initial=0.0, duration=2.0)
    for name, v1 in (("x", 1.0), ("x_dot", 0.0), ("theta", math.pi), ("theta_dot", 0.0)):
        phase.set_state_val(name, [0.0, v1])
    phase.set_state_val("energy", [0.0, 0.0])
    phase.set_control_val("f", [0.0, 0.0])
    p.final_setup()
    setup_s = time.perf_counter() - t
    t = time.perf_counter()
    p.run_driver()
    run_s = time.perf_counter() - t
    d = p.driver
    J = float(p.get_val("traj.phase.timeseries.energy")[-1, 0])
    info = d.ipopt_info
    status = "Solve_Succeeded" if info.get("status") == 0 else str(info.get("status_msg"))
    label = f"dymos {scheme}-3 node"
    build = setup_s + d.time_coloring_s
    return row(label, N, build, run_s - d.time_coloring_s, J, status, d.iterations)


THESIS = Path(__file__).resolve().parents[1] / "problems" / "suspension" / "thesis.yaml"


def suspension_spec(overrides: list[str], scheme: str, degree: int):
    """thesis.yaml loaded with `overrides`, on the transcription `scheme`-`degree`."""
    from codesign_ocp.io.loader import load_problem

    spec = load_problem(THESIS, [*overrides, f"transcription.scheme={scheme}"])
    return spec, {**spec.transcription, "scheme": scheme, "degree": degree}


#: the toolkit's second configuration of the suspension's Radau-3 NLP at the full horizon: the
#: design lifted (no dense design rows in the Hessian) with block derivatives, not expanded
#: (build about 1 s against 5.9 s for the file's expanded, unlifted NLP; 48 IPOPT iterations
#: against 49)
SUSPENSION_LIFTED = ("transcription.lift_designs=true", "solver.derivatives=blocks")


def suspension_toolkit(
    overrides: list[str], scheme: str = "radau", degree: int = 3, lifted: bool = False
) -> dict:
    """The file's simultaneous co-design (both roads sharing the plant, u held over `hold`
    samples) with the file's IPOPT options, on `scheme`-`degree` (`lifted`: with
    `SUSPENSION_LIFTED`, not expanded)."""
    t = time.perf_counter()
    extra = [*SUSPENSION_LIFTED, "solver.expand=false"] if lifted else []
    spec, tr = suspension_spec([*overrides, *extra], scheme, degree)
    opts = dict(spec.solver_options)
    expand = bool(opts.pop("expand", False))
    solver = Solver(TranscribedNLP(spec.problem, **tr), opts, expand=expand)
    solver.function()
    build = time.perf_counter() - t
    sol = solver.solve()
    label = f"toolkit {scheme}-{degree}" if scheme != "trapezoidal" else "toolkit trapezoidal"
    label += " lifted, blocks" if lifted else ""
    out = row(label, sol.nlp.layouts[0].scenario.N, build, sol.time_solve_s, sol.objective,
              sol.status, sol.iterations, J_ref=None)  # fmt: skip
    out["design"] = {k: float(v) for k, v in sol.design.items()}
    return out


def suspension_rockit(overrides: list[str], degree: int = 3, print_level: int = 0) -> dict:
    """The same co-design written in rockit: one stage holding both roads' quarter cars (the
    roads share tf and the grid), the seven plant variables as stage variables shared by both,
    u per road held over `hold` samples (DirectCollocation with N / hold control intervals of
    M = hold collocation intervals each, Radau-`degree`), the road velocities as CasADi
    interpolants through the exact values at every grid and collocation time, the plant
    constraints once, the state constraints at every integrator grid point (as the toolkit's at
    every grid point), the same initial guess and scaling as the toolkit's. The physics
    (dynamics, cost, constraint formulas) is the toolkit's model module, so both solve the same
    problem and only the transcription and NLP construction differ."""
    import rockit

    from codesign_ocp.models import suspension as q
    from codesign_ocp.models.suspension_problem import (
        DAMPER_LIMITS,
        STATE_SCALES,
        XI3_LIMITS,
        config_from_file,
    )

    t = time.perf_counter()
    spec, _ = suspension_spec(overrides, "radau", degree)
    cfg, pb = config_from_file(spec.config), spec.problem
    c = cfg.constants
    N = int(round(cfg.tf * cfg.rate_hz))
    ocp = rockit.Ocp(T=cfg.tf)
    dv = [pb.variables[n] for n in q.PLANT_NAMES]
    xp = ocp.variable(7, scale=ca.DM([v.scale for v in dv]))
    ocp.subject_to(ca.DM([v.lb for v in dv]) <= (xp <= ca.DM([v.ub for v in dv])))
    ocp.set_initial(xp, ca.DM([v.init for v in dv]))  # the toolkit's guess: mid-range
    d = q.derived(xp, c)
    ks, cs = d["ks"], d["cs"]
    bounds = dict(q.state_constraint_bounds(xp, c))
    bounds["damper_velocity"] = c.vmax
    # the collocation times of every interval: the interpolants are exact there
    h = cfg.tf / N
    taus = np.r_[0.0, ca.collocation_points(degree, "radau")]
    times = np.unique(np.round((np.arange(N)[:, None] + taus[None, :]).ravel() * h, 12))
    times = np.r_[times[times < cfg.tf], cfg.tf]
    J = 0
    for road in cfg.roads:
        xi = ocp.state(4, scale=ca.DM(STATE_SCALES))
        u = ocp.control(1, scale=pb.variables["u"].scale)
        ocp.subject_to(-cfg.u_max <= (u <= cfg.u_max))
        ocp.set_initial(u, 0.0)
        vals = np.asarray(road.velocity()(times), float)
        z0dot = ca.interpolant(f"z0dot_{road.name}", "linear", [times], vals)(ocp.t)
        # rockit's collocation equations are rates (x' - f = 0, divided by the state's scale);
        # the toolkit's defects are increments over h: the extra scale 1 / h makes them equal
        ocp.set_der(xi, q.dynamics(xi, u, z0dot, ks, cs, c), scale=1.0 / h)
        ocp.subject_to(ocp.at_t0(xi) == 0)
        ocp.set_initial(xi, ca.DM.zeros(4))
        J += road.weight * ocp.integral(q.integrand(xi, u, z0dot, ks, cs, c))
        for n in XI3_LIMITS[road.kind]:
            ocp.subject_to((xi[2] - bounds[n]) / 0.05 <= 0, grid="integrator")
        for n in DAMPER_LIMITS:
            ocp.subject_to(-1 <= ((xi[3] - xi[1]) / bounds[n] <= 1), grid="integrator")
    for g in q.plant_constraints(xp, c).values():
        ocp.subject_to(ocp.at_t0(g) <= 0)
    ocp.add_objective(J)
    opts = {k: v for k, v in spec.solver_options.items() if k != "expand"}
    ocp.solver("ipopt", {**rockit_solver_options(opts, print_level), "record_time": True})
    ocp.method(rockit.DirectCollocation(N=N // cfg.hold, M=cfg.hold, degree=degree, scheme="radau"))
    sol = ocp.solve()
    total = time.perf_counter() - t
    st = sol.stats
    ipopt_s = float(st["t_wall_total"])  # IPOPT's own time (record_time): one solve only
    out = row(f"rockit radau-{degree}", N, total - ipopt_s, ipopt_s, float(sol.value(J)),
              st["return_status"], st["iter_count"], J_ref=None)  # fmt: skip
    out["design"] = dict(zip(q.PLANT_NAMES, np.atleast_1d(sol.value(xp)).tolist()))
    return out


def row(label, N, build, solve, J, status, iterations, J_ref: float | None = J_STAR) -> dict:
    return {
        "tool": label,
        "N": N,
        "build_s": build,
        "solve_s": solve,
        "total_s": build + solve,
        "objective": J,
        "error": abs(J - J_ref) if J_ref is not None else None,
        "status": status,
        "iterations": int(iterations),
    }


def available(module: str) -> str | None:
    try:
        __import__(module)
    except ImportError as e:
        return str(e)
    return None


def work_precision(rows: list[dict], levels=(1e-2, 1e-4, 1e-6)) -> dict:
    """Per tool and error level: the fastest run (total time) whose objective error is below."""
    out: dict = {}
    for tool in sorted({r["tool"] for r in rows}):
        mine = [r for r in rows if r["tool"] == tool and r["status"] == "Solve_Succeeded"]
        out[tool] = {}
        for lev in levels:
            ok = [r for r in mine if r["error"] <= lev]
            best = min(ok, key=lambda r: r["total_s"]) if ok else None
            out[tool][f"{lev:g}"] = (
                {"N": best["N"], "total_s": best["total_s"], "error": best["error"]}
                if best
                else None
            )
    return out


def fmt_row(r: dict) -> str:
    err = f"{r['error']:.2e}" if r["error"] is not None else "–"
    return (
        f"| {r['tool']} | {r['N']} | {r['build_s']:.3f} | {r['solve_s']:.3f} | {r['total_s']:.3f} "
        f"| {r['cpu_s']:.3f} | {r['objective']:.8f} | {err} | {r['iterations']} | {r['status']} |"
    )


TABLE_HEAD = [
    "| tool | N | build [s] | solve [s] | total [s] | CPU [s] | J | error | iterations | status |",
    "|---|---|---|---|---|---|---|---|---|---|",
]


def markdown(res: dict) -> str:
    load = ", ".join(f"{x:.2f}" for x in res["load_average"])
    load0 = ", ".join(f"{x:.2f}" for x in res.get("load_average_start", res["load_average"]))
    lines = [
        "# Peers: the same problems side by side",
        "",
        f"Generated by `benchmarks/peers.py` ({res['machine']}, {res['cpus']} cores; load average "
        f"{load0} at the start, {load} at the end: times on a shared machine are noisy). "
        f"CasADi {res['casadi']}" + "".join(f", {k} {v}" for k, v in res["versions"].items()) + ".",
        "",
    ]
    if res.get("rows"):
        lines += [
            "## Cart-pole swing-up (Kelly 2017)",
            "",
            f"J* = {J_STAR}; the same IPOPT options for every tool ({res['ipopt']}).",
            "",
            *TABLE_HEAD,
        ]
        lines += [fmt_row(r) for r in res["rows"]]
        lines += [f"| {r['tool']} | {r['N']} | – | – | – | – | – | – | – | not run: "
                  f"{r['reason']} |" for r in res.get("not_run", [])]  # fmt: skip
        mem = [r for r in res["rows"] if "peak_rss_MiB" in r]
        if mem:
            lines += ["", "Peak memory of each dymos run (a fresh process each): " + ", ".join(
                f"N = {r['N']}: {r['peak_rss_MiB']:.0f} MiB" for r in mem) + "."]  # fmt: skip
    for key, text in (
        ("ratios", "rockit / toolkit (both Radau-3 with the force held per interval)"),
        ("dymos_ratios", "dymos / toolkit (both Radau-3 with node controls)"),
    ):
        if res.get(key):
            cpu = res.get(key.replace("ratios", "cpu_ratios"), {})
            lines += ["", f"Ratio {text}, total time (CPU time):", ""]
            lines += [
                f"- N = {n}: {v:.1f}x ({cpu.get(n, math.nan):.1f}x)" for n, v in res[key].items()
            ]
    if res.get("work_precision"):
        lines += ["", "Work-precision (fastest total time reaching each objective error):", ""]
        lines += ["| tool | " + " | ".join(f"error <= {k}" for k in res["levels"]) + " |"]
        lines += ["|---|" + "---|" * len(res["levels"])]
    for tool, d in res.get("work_precision", {}).items():
        cells = [f"{v['total_s']:.3f} s (N = {v['N']})" if v else "not reached" for v in d.values()]
        lines.append(f"| {tool} | " + " | ".join(cells) + " |")
    t = res.get("dymos_target")
    if t:
        lines += [
            "",
            f"dymos's N = {t['dymos_N']} accuracy (error {t['dymos_error']:.2e}) in "
            f"{t['dymos_total_s']:.3f} s; the toolkit's fastest run at least as accurate: "
            f"{t['toolkit_tool']} N = {t['toolkit_N']} in {t['toolkit_total_s']:.3f} s "
            f"(error {t['toolkit_error']:.2e}): **{t['speedup']:.1f}x faster**.",
        ]
    sus = res.get("suspension")
    if sus:
        lines += [
            "",
            "## Suspension co-design (problems/suspension/thesis.yaml)",
            "",
            "Both roads sharing the seven plant variables, u held over 10 samples, every plant "
            "and state constraint; the file's IPOPT options over the toolkit's defaults, the "
            "same for both tools. rockit: the same physics written as one rockit stage (see "
            "`suspension_rockit`). Overrides: "
            + (", ".join(sus["overrides"]) or "none")
            + ". Load average "
            + ", ".join(f"{x:.2f}" for x in sus.get("load_average_start", []))
            + " at its start, "
            + ", ".join(f"{x:.2f}" for x in sus.get("load_average_end", []))
            + " at its end.",
            "",
            *TABLE_HEAD,
        ]
        lines += [fmt_row(r) for r in sus["rows"]]
        if sus.get("ratio") is not None:
            lines += [
                "",
                f"Ratio rockit / toolkit (total time, both Radau-3): {sus['ratio']:.1f}x "
                f"(CPU time {sus['cpu_ratio']:.1f}x) against the file's settings"
                + (
                    f", {sus['ratio_lifted']:.1f}x (CPU {sus['cpu_ratio_lifted']:.1f}x) against "
                    "the toolkit with its design lifted and block derivatives"
                    if "ratio_lifted" in sus
                    else ""
                )
                + f"; objectives differ by {sus['objective_difference']:.2e} (relative).",
            ]
    lines += ["", "## Notes", ""] + [f"- {n}" for n in NOTES]
    lines += ["", "Skipped: " + ("; ".join(res.get("skipped", [])) or "none"), ""]
    return "\n".join(lines)


NOTES = (
    "Build = problem construction, transcription and IPOPT set-up (dymos: OpenMDAO's setup, "
    "final_setup and its total-derivative colouring); solve = the IPOPT call (rockit's cart-pole: "
    "a second solve from the same start, its transcription kept; rockit's suspension: IPOPT's "
    "own recorded wall time of its one solve); total = build + solve. CPU = the CPU time of the "
    "process over the whole row (dymos: of its own fresh process): every solver here runs on "
    "one thread, so on a quiet machine CPU and total agree, and on a loaded one the CPU time is "
    "the steadier measure.",
    "IPOPT options: every tool gets the toolkit's, i.e. the options shown over the toolkit's "
    "defaults (`ipopt_as_toolkit`), among them `mumps_permuting_scaling: 0`. Without it "
    "(IPOPT's default, MUMPS's MC64 scaling) rockit's suspension took 179 iterations at 7.5 s "
    "each at tf = 0.1 s in the previous version of this table. Measured at tf = 0.1 s, load "
    "about 1: of the first 50 iterations' 207.5 s, 203.2 s were in the linear solver (IPOPT's "
    "PDSystemSolverTotal) and 0.36 s in the NLP's function evaluations (already one expanded "
    "SX graph: the Hessian 2 ms, the Jacobian 2.5 ms per call); MUMPS reported INFO(1) = -9 "
    "and reallocated (ICNTL(14) 1000 to 4000 %), and IPOPT corrected the inertia at almost "
    "every iteration. So neither MX evaluation, nor the road interpolants, nor the Hessian: "
    "MUMPS's pivoting. With the toolkit's options the same NLP takes 40 iterations, 0.64 s; "
    "with the bounds detected as bounds as well, 29 iterations, 0.43 s (the toolkit: 30).",
    "rockit is set up as its users set it (`ROCKIT_CASADI`): `expand: True` (one SX graph) and "
    "CasADi's `detect_simple_bounds` (rockit's Opti transcription makes every bound a general "
    "constraint; CasADi hands the ones on single variables back to IPOPT as bounds). rockit's "
    "build is its transcription in Python, grid point by grid point (cProfile of the suspension "
    "at N = 100: 3.8 of 7.1 s in rockit's transcription, eval_at_integrator, substitute and one "
    "Opti.subject_to per constraint and point; most of the rest in the NLP solver's set-up), "
    "growing with N (5 s at N = 100, 119 s at N = 1000).",
    "Suspension in rockit: both roads in one stage (they share tf and the grid), the plant as "
    "stage variables, u per road held over 10 samples (DirectCollocation with tf x rate / 10 "
    "control intervals of M = 10), the road velocities as CasADi linear interpolants exact at "
    "every collocation time, the state constraints on the integrator grid (every grid point, as "
    "the toolkit's), the toolkit's scaling (states, controls, plant by their scales; the "
    "collocation equations scaled by h as the toolkit's defects) and guess. It reaches the "
    "toolkit's Radau-3 optimum (J and plant) at the full thesis horizon (1 s, N = 1000) in about "
    "the toolkit's number of iterations. rockit has no trapezoidal collocation, so the file's own "
    "scheme is shown for the toolkit only. The toolkit runs with the file's `expand: true` (a "
    "slower set-up for a faster solve).",
    "dymos drives IPOPT through pyOptSparse, which is not on PyPI; here it runs through "
    "`benchmarks/om_ipopt.py`, an OpenMDAO driver over cyipopt (cyipopt-wheels: IPOPT 3.14 with "
    "MUMPS) that gives IPOPT what pyOptSparseDriver gives it: the driver-scaled variables, the "
    "total Jacobian with its colouring's sparsity, and no Hessian. OpenMDAO has no second "
    "derivatives, so dymos's IPOPT runs with a quasi-Newton (L-BFGS) Hessian under any driver, "
    "the toolkit and rockit with CasADi's exact Hessian: that difference belongs to dymos, not "
    "to the driver. ScipyOptimizeDriver (SLSQP, trust-constr) was not used: dense, one "
    "constraint function per row, not what a dymos user would run at these sizes.",
    "dymos's memory: OpenMDAO's total Jacobian is a dense array (rows x columns of the NLP) "
    "filled through the colouring, so the peak memory grows with N^2 (measured per run in a "
    "fresh process, VmHWM: see the line under the table). From the runs at N = 400 and 800 "
    "the peak at N = 1600 would be about 29 GiB, more than the machine's 24 GiB (shared, no "
    "swap), so N = 1600 is not run; its time would have been within the limit.",
    "dymos: its own cart-pole ODE (dymos.examples.cart_pole, the same equations), Radau of "
    "order 3 (three LGR collocation nodes per segment, as the toolkit's Radau-3), compressed, "
    "controls at every node with value continuity (no rate continuity), the F^2 cost as a state, "
    "the example's control scaling (ref 0.01).",
    "Where a peer wins (see the tables): rockit's solve is faster than the toolkit's at every "
    "N with the force held (1.4-2.4x on the cart-pole, in fewer iterations at N = 1600: 13 "
    "against 28, the same NLP scaled differently) and, lifted, on the suspension at N = 1000 "
    "(10.1 s against 11.6 s in 48 iterations each, the lifted NLP's iterations 30 % dearer "
    "than the file's expanded ones, 9.3 s in 49); rockit's build is what costs it: 32-117x the "
    "toolkit's on the cart-pole, 15x on the suspension with the file's settings, 94x with the "
    "design lifted. On the suspension the toolkit is 6.6x (file's settings) or 8.0x (lifted, "
    "block derivatives) faster than rockit in total. The file's settings (unlifted, expanded) "
    "took 34 s, 25 s of it the set-up, before the block derivatives reached the unlifted NLP "
    "(the design's derived quantities chained through the design, docs/architecture.md): now "
    "its derivatives are the expanded block ones, 5.9 s of set-up. Unlifted and not expanded "
    "(the toolkit's defaults), measured apart: 12.3 s in 50 iterations. "
    "(The first lifting copied the derived quantities, tied to the design by nonlinear links: "
    "80 iterations instead of 49, 4.8x; copies of the design itself, tied by linear links, "
    "keep the unlifted NLP's iterations.) The toolkit runs its defaults: not expanded, and "
    "its derivatives block by block (`solver.derivatives: auto`; CasADi's own made the "
    "cart-pole's solves 15-25 % slower, and the toolkit under 20x faster than dymos at N = 25 "
    "and 50 in the previous version of this table; SX expansion, measured then, made the "
    "solve 1.5-1.8x faster and the build 4-5x slower, slower in total). dymos's controls "
    "(values at all four nodes of a segment, continuous across segments) are as accurate per "
    "interval as the toolkit's Radau node controls at N = 100 and more accurate at N = 400. "
    "The toolkit's held force (rockit's only control kind) is far less accurate per interval "
    "than node controls, which is why they are the toolkit's default.",
)


def dymos_target(rows: list[dict], n: int = 100) -> dict | None:
    """The toolkit's fastest run reaching dymos's accuracy at N = n, against dymos's time."""
    ref = [r for r in rows if r["tool"].startswith("dymos") and r["N"] == n]
    if not ref or ref[0]["status"] != "Solve_Succeeded":
        return None
    d = ref[0]
    ok = [
        r
        for r in rows
        if r["tool"].startswith("toolkit")
        and r["status"] == "Solve_Succeeded"
        and r["error"] <= d["error"]
    ]
    if not ok:
        return None
    best = min(ok, key=lambda r: r["total_s"])
    return {
        "dymos_N": n,
        "dymos_error": d["error"],
        "dymos_total_s": d["total_s"],
        "toolkit_tool": best["tool"],
        "toolkit_N": best["N"],
        "toolkit_error": best["error"],
        "toolkit_total_s": best["total_s"],
        "speedup": d["total_s"] / best["total_s"],
    }


def timed(fn, *args, **kw) -> dict:
    """fn's row with the CPU time of this process over the call (`cpu_s`): on a shared machine
    the wall times stretch with the load, the CPU time much less (every solver here runs on
    one thread)."""
    c = time.process_time()
    r = fn(*args, **kw)
    r["cpu_s"] = time.process_time() - c
    return r


def peak_rss_MiB() -> float:
    """This process's peak resident memory: Linux's VmHWM, which starts afresh at exec (the
    ru_maxrss of getrusage does not: a spawned child inherits its parent's high-water mark)."""
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    raise OSError("no VmHWM in /proc/self/status")


def _measured(fn, args: tuple) -> dict:
    r = timed(fn, *args)
    r["peak_rss_MiB"] = peak_rss_MiB()
    return r


def in_child(fn, *args) -> dict:
    """fn's timed row computed in a fresh process (spawned: nothing inherited), with that
    process's peak resident memory (`peak_rss_MiB`), which a run in this process would hide
    under the high-water mark of the runs before it."""
    import multiprocessing as mp

    with mp.get_context("spawn").Pool(1) as pool:
        return pool.apply(_measured, (fn, args))


def predicted(rows: list[dict], N: int) -> tuple[float, float] | None:
    """(peak memory [MiB], total time [s]) at N from the two largest measured runs: memory
    a + b N^2 (OpenMDAO's dense total Jacobian), time c N^p."""
    done = sorted((r for r in rows if "peak_rss_MiB" in r), key=lambda r: r["N"])[-2:]
    if len(done) < 2 or done[0]["N"] == done[1]["N"]:
        return None
    (n1, m1, t1), (n2, m2, t2) = ((r["N"], r["peak_rss_MiB"], r["total_s"]) for r in done)
    b = (m2 - m1) / (n2**2 - n1**2)
    p = math.log(t2 / t1) / math.log(n2 / n1)
    return m2 + b * (N**2 - n2**2), t2 * (N / n2) ** p


def machine_memory_MiB() -> float:
    return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES") / 2**20


def say(r: dict) -> None:
    err = f"({r['error']:.1e})" if r["error"] is not None else ""
    print(
        f"{r['tool']:26s} N={r['N']:5d} build {r['build_s']:7.3f} s solve {r['solve_s']:7.3f}"
        f" s total {r['total_s']:7.3f} s (CPU {r['cpu_s']:7.3f} s) J={r['objective']:.8f} {err} "
        f"{r['status']}",
        flush=True,
    )


def versions() -> dict:
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for name in ("rockit-meco", "dymos", "openmdao", "cyipopt-wheels"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            pass
    return out


def cart_pole_section(args) -> dict:
    """Every cart-pole row, the ratios, the work-precision view and dymos's target."""
    load_start = os.getloadavg()
    rows, skipped = [], []
    no_rockit = available("rockit")
    if no_rockit:
        skipped.append(f"rockit ({no_rockit}; pip install -e '.[peers]')")
    no_dymos = available("dymos") or available("cyipopt")
    if no_dymos:
        skipped.append(f"dymos ({no_dymos}; pip install -e '.[peers]')")
    for N in args.sizes:
        rows.append(timed(toolkit, N, held=True))
        say(rows[-1])
        if not no_rockit:
            rows.append(timed(rockit_run, N))
            say(rows[-1])
    for N in sorted(set(args.precision_sizes) | set(args.sizes)):
        rows.append(timed(toolkit, N))
        say(rows[-1])
        rows.append(timed(toolkit, N, "legendre", 3))
        say(rows[-1])
    not_run: list[dict] = []  # rows skipped for a measured reason
    if not no_dymos:
        limit_MiB, limit_s = 0.9 * machine_memory_MiB(), 60 * args.max_run_minutes
        for N in sorted(set(args.dymos_sizes or [25, 50, 100, 200, 800, *args.sizes])):
            guess = predicted(rows, N)
            if guess and (guess[0] > limit_MiB or guess[1] > limit_s):
                mem, secs = guess
                why = (
                    f"predicted peak memory {mem / 1024:.1f} GiB (90 % of the machine: "
                    f"{limit_MiB / 1024:.1f} GiB) and total time {secs / 60:.0f} min (limit "
                    f"{args.max_run_minutes:g} min), extrapolated from the measured runs at "
                    "the two largest N below (memory a + b N^2, time c N^p)"
                )
                not_run.append({"tool": "dymos radau-3 node", "N": N, "reason": why,
                                "predicted_peak_MiB": mem, "predicted_total_s": secs})  # fmt: skip
                skipped.append(f"dymos radau-3 node N = {N}: {why}")
                print(f"dymos N={N} skipped: {why}", flush=True)
                continue
            rows.append(in_child(dymos_run, N))
            say(rows[-1])
    by = {(r["tool"], r["N"]): r for r in rows}

    def ratio(peer: str, mine: str, key: str = "total_s") -> dict:
        return {
            str(N): by[(peer, N)][key] / by[(mine, N)][key]
            for N in sorted({n for _, n in by})
            if (peer, N) in by and (mine, N) in by
        }

    levels = (1e-2, 1e-4, 1e-6)
    return {
        "problem": "cart-pole swing-up (Kelly 2017)",
        "J_star": J_STAR,
        "ipopt": ipopt_as_toolkit(IPOPT),
        "rows": rows,
        "ratios": ratio("rockit radau-3 held", "toolkit radau-3 held"),
        "dymos_ratios": ratio("dymos radau-3 node", "toolkit radau-3 node"),
        "cpu_ratios": ratio("rockit radau-3 held", "toolkit radau-3 held", "cpu_s"),
        "dymos_cpu_ratios": ratio("dymos radau-3 node", "toolkit radau-3 node", "cpu_s"),
        "levels": [f"{x:g}" for x in levels],
        "work_precision": work_precision(rows, levels),
        "dymos_target": dymos_target(rows),
        "skipped": skipped,
        "not_run": not_run,
        "load_average_start": load_start,
    }


def suspension_section(overrides: list[str]) -> dict:
    """The suspension co-design by the toolkit (Radau-3, trapezoidal) and by rockit."""
    sus: dict = {"overrides": overrides, "rows": [], "load_average_start": os.getloadavg()}
    for scheme, degree, lifted in (
        ("radau", 3, False),
        ("radau", 3, True),
        ("trapezoidal", 1, False),
    ):
        sus["rows"].append(timed(suspension_toolkit, overrides, scheme, degree, lifted))
        say(sus["rows"][-1])
    if available("rockit") is None:
        sus["rows"].append(timed(suspension_rockit, overrides))
        say(sus["rows"][-1])
        mine, best, peer = sus["rows"][0], sus["rows"][1], sus["rows"][-1]
        sus["ratio"] = peer["total_s"] / mine["total_s"]
        sus["cpu_ratio"] = peer["cpu_s"] / mine["cpu_s"]
        sus["ratio_lifted"] = peer["total_s"] / best["total_s"]
        sus["cpu_ratio_lifted"] = peer["cpu_s"] / best["cpu_s"]
        sus["objective_difference"] = abs(peer["objective"] / mine["objective"] - 1)
    sus["load_average_end"] = os.getloadavg()
    return sus


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[100, 400, 1600])
    ap.add_argument("--precision-sizes", type=int, nargs="+", default=[25, 50, 100, 200, 400, 800])
    ap.add_argument(
        "--dymos-sizes",
        type=int,
        nargs="+",
        default=None,
        help="dymos's N (default: --sizes and 25, 50, 100, 200, 800; a run predicted to need "
        "more memory or time than the machine has is skipped with the measured reason)",
    )
    ap.add_argument(
        "--max-run-minutes",
        type=float,
        default=40.0,
        help="skip a dymos run whose total time, extrapolated from the measured ones, exceeds "
        "this (or whose peak memory exceeds 90 %% of the machine's)",
    )
    ap.add_argument(
        "--suspension-set",
        action="append",
        default=[],
        help="KEY=VALUE override of thesis.yaml for the suspension co-design (say "
        "parameters.tf=0.1 for a quick run)",
    )
    ap.add_argument(
        "--only",
        choices=("cartpole", "suspension"),
        default=None,
        help="run one section, keep the other from the existing --out file",
    )
    ap.add_argument("--merge", default=None, help="take the sections of this peers JSON too")
    ap.add_argument("--no-suspension", action="store_true")
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "peers.json"))
    args = ap.parse_args()
    out = Path(args.out)
    res: dict = json.loads(out.read_text()) if (args.only or args.merge) and out.exists() else {}
    res.update(
        machine=platform.processor() or platform.machine(),
        cpus=os.cpu_count(),
        casadi=ca.__version__,
        versions=versions(),
    )

    def save() -> None:  # after every section: an interrupted run keeps what it has
        res["load_average"] = os.getloadavg()
        write_json(out, res)
        write_text(out.with_suffix(".md"), markdown(res))

    if args.merge:
        other = json.loads(Path(args.merge).read_text())
        res.update({k: v for k, v in other.items() if k not in ("machine", "cpus", "versions")})
        save()
    if args.only in (None, "cartpole") and not args.merge:
        res.update(cart_pole_section(args))
        save()
        for key in ("ratios", "dymos_ratios"):
            for n, v in res[key].items():
                print(f"{key} at N = {n}: {v:.1f}x")
    if args.only in (None, "suspension") and not args.no_suspension and not args.merge:
        res["suspension"] = suspension_section(args.suspension_set)
        save()
    print(f"wrote {out} and {out.with_suffix('.md')}")


if __name__ == "__main__":
    np.seterr(all="ignore")
    main()
