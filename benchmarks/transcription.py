"""Build and solve time of the mapped transcription against a naive Opti build, N = 250 ... 8000;
and the suspension's co-design NLP with and without lifted designs, 2 x 500 ... 2 x 8000.

Part `cartpole`: the cart-pole swing-up (examples.cart_pole), trapezoidal scheme for the
side-by-side (the naive build writes the same defects one interval at a time with casadi.Opti),
and the mapped Radau-3 build as well. Part `lifting`: the suspension's two roads (7 design
variables, 8 derived quantities) at 2 x N intervals (N = rate_hz, 1 s), trapezoidal as
thesis.yaml, MX evaluation: build with the designs lifted (copies per interval tied by links,
a Hessian without dense design rows) and unlifted (the default), both with block derivatives,
and unlifted with CasADi's derivatives (up to --unlifted-max), with the solves where
--solve-max allows: same optimum. Build time = NLP assembly + nlpsol set-up (SX
expansion included where expanded); solve time = IPOPT's own wall time. Writes
benchmarks/results/transcription.json (each part keeps the other's last results).

    python benchmarks/transcription.py [--part cartpole|lifting|all] [--sizes ...]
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
from codesign_ocp.atomic import write_json
from codesign_ocp.nlp import TranscribedNLP
from codesign_ocp.solver import Solver

QUIET = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes"}


def mapped(N: int, scheme: str, expand: bool) -> dict:
    t = time.perf_counter()
    nlp = TranscribedNLP(examples.cart_pole(N), scheme, 3)
    t_assemble = time.perf_counter() - t
    solver = Solver(nlp, {"tol": 1e-8}, expand=expand)
    t = time.perf_counter()
    solver.function()
    t_setup = time.perf_counter() - t
    sol = solver.solve()
    return {
        "N": N,
        "scheme": scheme,
        "expand": expand,
        "build_s": t_assemble + t_setup,
        "assemble_s": t_assemble,
        "setup_s": t_setup,
        "solve_s": sol.time_solve_s,
        "objective": sol.objective,
        "status": sol.status,
        "iterations": sol.iterations,
        **nlp.sizes(),
    }


def naive(N: int) -> dict:
    """What a hand-written Opti script does: one constraint per interval, in a Python loop."""
    m1, m2, ell, g, T = 1.0, 0.3, 0.5, 9.81, 2.0
    t = time.perf_counter()
    opti = ca.Opti()
    X = opti.variable(4, N + 1)
    U = opti.variable(1, N)

    def f(x, u):
        c, s = ca.cos(x[1]), ca.sin(x[1])
        a1 = (ell * m2 * s * x[3] ** 2 + u + m2 * g * c * s) / (m1 + m2 * (1 - c**2))
        a2 = -(ell * m2 * c * s * x[3] ** 2 + u * c + (m1 + m2) * g * s) / (
            ell * m1 + ell * m2 * (1 - c**2)
        )
        return ca.vertcat(x[2], x[3], a1, a2)

    h = T / N
    J = 0
    for k in range(N):
        fk, fk1 = f(X[:, k], U[k]), f(X[:, k + 1], U[k])
        opti.subject_to(X[:, k + 1] == X[:, k] + h / 2 * (fk + fk1))
        opti.subject_to(opti.bounded(-20, U[k], 20))
        opti.subject_to(opti.bounded(-2, X[0, k + 1], 2))
        J = J + h * U[k] ** 2
    opti.subject_to(X[:, 0] == 0)
    opti.subject_to(X[:, N] == ca.vertcat(1.0, math.pi, 0, 0))
    opti.set_initial(X[0, :], np.linspace(0, 1, N + 1))
    opti.set_initial(X[1, :], np.linspace(0, math.pi, N + 1))
    opti.minimize(J)
    opti.solver("ipopt", {"expand": True, "record_time": True, **QUIET}, {"tol": 1e-8})
    t_assemble = time.perf_counter() - t
    t = time.perf_counter()
    sol = opti.solve()
    t_total = time.perf_counter() - t
    st = sol.stats()
    t_ipopt = float(st.get("t_wall_total", 0.0))
    return {
        "N": N,
        "scheme": "trapezoidal (Opti, loop)",
        "build_s": t_assemble + t_total - t_ipopt,
        "assemble_s": t_assemble,
        "setup_s": t_total - t_ipopt,
        "solve_s": t_ipopt,
        "objective": float(sol.value(J)),
        "status": st["return_status"],
        "iterations": st["iter_count"],
    }


def suspension(
    N: int, lift: bool, solve: bool, expand: bool = False, derivatives: str = "blocks"
) -> dict:
    """The suspension's NLP at 2 x N intervals: build (assembly + IPOPT set-up), solve.
    `derivatives`: `blocks` (formed block by block; unlifted, the derived quantities are
    chained through the design) or `casadi` (CasADi's AD of the NLP)."""
    from codesign_ocp.models.suspension_problem import SuspensionConfig, build_problem

    t = time.perf_counter()
    nlp = TranscribedNLP(
        build_problem(SuspensionConfig(rate_hz=N)), "trapezoidal", lift_designs=lift
    )
    t_assemble = time.perf_counter() - t
    solver = Solver(nlp, {"tol": 1e-8, "derivatives": derivatives}, expand=expand)
    t = time.perf_counter()
    solver.function()
    t_setup = time.perf_counter() - t
    row = {
        "N": N,
        "intervals": 2 * N,
        "lifted": lift,
        "expand": expand,
        "derivatives": derivatives,
        "build_s": t_assemble + t_setup,
        "assemble_s": t_assemble,
        "setup_s": t_setup,
        "ipopt_nonzeros": nlp.ipopt_nonzeros,
        **nlp.sizes(),
    }
    if solve:
        sol = solver.solve()
        row.update(
            solve_s=sol.time_solve_s,
            objective=sol.objective,
            status=sol.status,
            iterations=sol.iterations,
            design=sol.design,
        )
    return row


#: the lifting part's configurations: (name, lifted, derivatives); the last one only up to
#: --unlifted-max (CasADi's colouring of the dense design rows grows faster than N)
LIFTING_KINDS = (
    ("lifted", True, "blocks"),
    ("unlifted", False, "blocks"),
    ("unlifted_casadi", False, "casadi"),
)


def lifting_part(args) -> dict:
    out: dict = {
        "problem": "suspension (2 roads, trapezoidal, MX): lifted and unlifted with block "
        "derivatives (unlifted: `lift_designs: auto`, the toolkit's default), unlifted with "
        "CasADi's",
        "rows": [],
    }
    for N in args.lift_sizes:
        for kind, lift, derivatives in LIFTING_KINDS:
            if derivatives == "casadi" and N > args.unlifted_max:
                continue
            r = {"kind": kind, **suspension(N, lift, N <= args.solve_max, False, derivatives)}
            out["rows"].append(r)
            extra = (
                f"  solve {r['solve_s']:7.2f} s ({r['iterations']} it.)  J={r['objective']:.8f}"
                if "solve_s" in r
                else ""
            )
            print(
                f"suspension 2x{N:5d} {kind:16s} build {r['build_s']:7.2f} s "
                f"(set-up {r['setup_s']:6.2f} s){extra}",
                flush=True,
            )
    by_kind = {k: [r for r in out["rows"] if r["kind"] == k] for k, _, _ in LIFTING_KINDS}
    out["build_exponent"] = {k: growth_exponent(rs, "build_s") for k, rs in by_kind.items()}
    ref = {r["N"]: r for r in by_kind["unlifted_casadi"] if "objective" in r}
    out["same_optimum"] = {
        f"{r['kind']} {r['N']}": {
            "objective": r["objective"],
            "unlifted_casadi": ref[r["N"]]["objective"],
            "relative_difference": (r["objective"] - ref[r["N"]]["objective"])
            / abs(ref[r["N"]]["objective"]),
        }
        for r in out["rows"]
        if r["kind"] != "unlifted_casadi" and r["N"] in ref and "objective" in r
    }
    out["targets"] = {"build_at_2x8000_max_s": 5.0, "build_exponent_max": 1.1}
    for kind in ("unlifted", "lifted"):
        big = max(by_kind[kind], key=lambda r: r["N"])
        out["targets"][kind] = {
            "build_at_largest_s": big["build_s"],
            "largest_N": big["N"],
            "build_exponent": out["build_exponent"][kind],
        }
    return out


def growth_exponent(rows: list[dict], key: str) -> float:
    n = np.array([r["N"] for r in rows], float)
    y = np.array([r[key] for r in rows], float)
    return float(np.polyfit(np.log(n), np.log(y), 1)[0])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=("cartpole", "lifting", "all"), default="all")
    ap.add_argument("--sizes", type=int, nargs="+", default=[250, 500, 1000, 2000, 4000, 8000])
    ap.add_argument("--naive-max", type=int, default=2000)
    ap.add_argument("--lift-sizes", type=int, nargs="+", default=[500, 1000, 2000, 4000, 8000])
    ap.add_argument("--unlifted-max", type=int, default=2000)
    ap.add_argument("--solve-max", type=int, default=1000)
    ap.add_argument("--out", default=str(Path(__file__).parent / "results" / "transcription.json"))
    args = ap.parse_args()
    path = Path(args.out)
    previous = json.loads(path.read_text()) if path.is_file() else {}
    if args.part == "lifting":
        previous["suspension_lifting"] = lifting_part(args)
        previous["load_average"] = os.getloadavg()
        write_json(path, previous)
        for k, v in previous["suspension_lifting"]["targets"].items():
            print(f"{k}: {v}")
        print(f"wrote {args.out}")
        return
    results: dict = {
        "problem": "cart_pole",
        "machine": platform.processor() or platform.machine(),
        "python": platform.python_version(),
        "casadi": ca.__version__,
        "mapped": {},
        "naive": [],
    }
    for scheme, expand in (("trapezoidal", False), ("trapezoidal", True), ("radau", False)):
        rows = []
        for N in args.sizes:
            r = mapped(N, scheme, expand)
            rows.append(r)
            print(
                f"mapped {scheme:12s} expand={expand!s:5s} N={N:5d} build {r['build_s']:7.3f} s"
                f"  solve {r['solve_s']:7.3f} s  J={r['objective']:.6f} {r['status']}"
            )
        key = scheme + (" (SX expanded)" if expand else "")
        results["mapped"][key] = {
            "rows": rows,
            "build_exponent": growth_exponent(rows, "build_s"),
            "solve_exponent": growth_exponent(rows, "solve_s"),
        }
    for N in [n for n in args.sizes if n <= args.naive_max]:
        r = naive(N)
        results["naive"].append(r)
        print(
            f"naive  trapezoidal  N={N:5d} build {r['build_s']:7.3f} s  "
            f"solve {r['solve_s']:7.3f} s  J={r['objective']:.6f} {r['status']}"
        )
    ref = {r["N"]: r for r in results["mapped"]["trapezoidal"]["rows"]}
    results["speedup_build"] = {
        str(r["N"]): r["build_s"] / ref[r["N"]]["build_s"]
        for r in results["naive"]
        if r["N"] in ref
    }
    results["targets"] = {
        "build_exponent_max": 1.2,
        "build_exponent": results["mapped"]["trapezoidal"]["build_exponent"],
        "speedup_at_1000_min": 10.0,
        "speedup_at_1000": results["speedup_build"].get("1000"),
    }
    for k, v in results["targets"].items():
        print(f"{k}: {v}")
    if args.part == "all":
        results["suspension_lifting"] = lifting_part(args)
    elif "suspension_lifting" in previous:
        results["suspension_lifting"] = previous["suspension_lifting"]
    results["load_average"] = os.getloadavg()
    write_json(Path(args.out), results)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
