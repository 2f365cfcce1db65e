"""Hand-built reference NLP of the active-suspension co-design (thesis ch. 2, SPEC §2).

Ground truth for the toolkit, so it is independent of it: the physics is written out again here
from SPEC §2 (nothing from ``codesign_ocp`` is used to build the NLP; the model module is only
cross-checked at the end). Thesis configuration: tf = 1 s, 1000 trapezoidal intervals, u held
over 10 intervals (100 inputs per road), |u| ≤ 2000 N, ramp (ż0 = 2.5 m/s) and rough road (IRI
7.37 at 20 m/s) sharing the plant, J = 0.01 J_ramp + J_rough, every constraint at every node.

    python benchmarks/reference/suspension_handbuilt.py [--random-starts K] [--verbose]

Compare J, ks, cs and the trajectories, not xp: the optimal plant is not unique. The cost sees
xp only through ks, cs and the active constraints (g8, g9, ramp rattle space), which leaves a
family of optimal xp with the same J (e.g. d anywhere in [0.019, 0.02] at the simultaneous
optimum); every start reaches the same J, ks, cs to 1e-9.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np
from scipy.interpolate import CubicSpline

ROOT = Path(__file__).resolve().parents[2]
ROAD_CSV = ROOT / "codesign_ocp" / "data" / "suspension" / "rough_road_iri737.csv"
RESULTS = ROOT / "benchmarks" / "results" / "suspension_handbuilt.json"

# --- configuration and constants (SPEC §2) ---------------------------------------------------
TF, N, HOLD, UMAX = 1.0, 1000, 10, 2000.0
H, NU = TF / N, N // HOLD
MS, MUS, KT, CT = 325.0, 65.0, 232.5e3, 0.0
R1, R2, R3 = 1e5, 0.5, 1e-5
WEIGHTS = {"ramp": 0.01, "rough": 1.0}
G, Q, RHO, KV, AFA, ETA, CD, PALLOW = 77.2e9, 1.75, 850.0, 7500.0, 0.1, 0.9, 0.7, 4.75e6
VMAX, LIFT, ND, A_UT, M_UT, GRAV = 5.0, 0.03, 1.2, 1974.0, 0.108, 9.81
L0MAX, DOMAX, DSC, DWT, LD1, LB, LD2, XI_C = 0.40, 0.25, 0.009, 0.002, 0.02, 0.02, 0.04, 0.9
XP_NAMES = ["d", "D", "p", "Na", "D0", "Dp", "Ds"]
XP_LB = np.array([0.005, 0.05, 0.02, 3.0, 0.003, 0.03, 0.1])
XP_UB = np.array([0.02, 0.4, 0.5, 16.0, 0.012, 0.08, 0.3])
G_NAMES = ["g1", "g2", "g3", "g4", "g5", "g6", "g7", "g8", "g9"]
G_SCALE = np.array([1, 1, L0MAX, L0MAX, DOMAX, DOMAX, 1, L0MAX, L0MAX])  # g / scale ≤ 0
XSCALE = np.array([0.01, 1.0, 0.05, 1.0])  # state scaling: ξ = XSCALE * X
USCALE = 1000.0  # u = USCALE * U
THESIS = {"passive": 3.8564, "sequential": 3.0938, "simultaneous": 2.7914}
THESIS_XP = {  # Table 2.1 (passive = sequential plant) and Table 2.4 (simultaneous)
    "passive": [0.0128, 0.0667, 0.0393, 5.8, 0.0046, 0.03, 0.17],
    "simultaneous": [0.0143, 0.1288, 0.05, 4.2587, 0.0072, 0.0356, 0.17],
}
T = np.linspace(0.0, TF, N + 1)


def road_inputs() -> dict[str, np.ndarray]:
    """ż0 at the N + 1 nodes: ramp 25 % at 10 m/s; rough road v dz/dx (cubic spline), 20 m/s."""
    xz = np.loadtxt(ROAD_CSV, delimiter=",", comments="#", skiprows=4)
    assert xz.shape == (10000, 2), xz.shape
    return {"ramp": np.full(N + 1, 10.0 * 0.25), "rough": 20.0 * CubicSpline(*xz.T)(20.0 * T, 1)}


def plant(xp):
    """Spring/damper physics of SPEC §2 for xp (SX or DM): ks, cs, g1..g9, state-limit data."""
    d, D, p, Na, D0, Dp, Ds = ca.vertsplit(xp)
    C = D / d
    ks = G * d**4 / (8 * D**3 * Na * (1 + 1 / (2 * C**2)))
    C2 = XI_C * AFA * ca.sqrt(np.pi * D0**2 / 4 * PALLOW / KV)
    cs = Dp**4 * np.sqrt(np.pi * KV * RHO / 2) / (8 * CD * C2 * D0**2)
    L0, Ls = p * Na + 2 * d, d * (Na + Q - 1)
    KB = (4 * C + 2) / (4 * C - 3)
    tau_s = KB * 8 * ks * (L0 - Ls) * D / (np.pi * d**3)
    Ssy = 0.65 * A_UT * 1e6 / (1000 * d) ** M_UT
    dg = MS * GRAV / ks
    g = ca.vertcat(
        4 - C, C - 12, L0 - 5.26 * D, L0 - L0MAX, d + D - DOMAX, d - D + Dp + 2 * (DSC + DWT),
        (tau_s * ND - Ssy) / Ssy, L0 - Ls - Ds, 2 * Ds + LD1 + LD2 - L0MAX,
    )  # fmt: skip
    a2 = (G * d * ND * (1000 * d) ** M_UT * (4 * C + 2)
          / (240000 * A_UT * D**2 * Na * np.pi * (1 + 1 / (2 * C**2)) * (4 * C - 3)))  # fmt: skip
    b2 = 1 - 981 * D * MS * (1000 * d) ** M_UT * (4 * C + 2) / (
        8125000 * A_UT * d**3 * np.pi * (4 * C - 3)
    )
    a3 = (
        3
        * G
        * d
        * (4 * C + 2)
        / (602500000 * D**2 * Na * np.pi * (1 + 1 / (2 * C**2)) * (4 * C - 3))
    )
    a4 = np.sqrt(RHO / (2 * PALLOW**3)) * KV * Dp**2 / (np.pi * ETA * AFA * CD * D0**3)
    a8 = np.sqrt(RHO / (32 * PALLOW)) * Dp**2 / (ETA * AFA * CD * LIFT * D0)
    return {
        "ks": ks, "cs": cs, "g": g / G_SCALE,
        # upper bounds on ξ3 per road, and k with |k (ξ4 − ξ2)| ≤ 1 (both roads)
        "xi3_ub": {"ramp": {"rattle_space": L0 - Ls - LB - dg},
                   "rough": {"spring_linearity": (L0 - Ls - 1.15 * dg) / (1.1 * 1.15),
                             "fatigue": b2 / a2, "zimmerli": 1 / a3}},
        "dv_gain": {"damper_pressure": a4, "damper_velocity": 1 / VMAX, "valve_lift": a8},
    }  # fmt: skip


def rhs(X, u, z0, ks, cs):
    """ξ̇ = A ξ + B ż0 + Bu u, column-wise over a 4×n trajectory."""
    x1, x2, x3, x4 = X[0, :], X[1, :], X[2, :], X[3, :]
    return ca.vertcat(
        x2 - z0,
        (-KT * x1 - (cs + CT) * x2 + ks * x3 + cs * x4 + CT * z0 - u) / MUS,
        x4 - x2,
        (cs * x2 - ks * x3 - cs * x4 + u) / MS,
    )


def simulate(xp, U, z0):
    """Trapezoidal recursion (same discretization as the NLP) → states 4×(N+1) and cost."""
    q = plant(ca.DM(xp))
    ks, cs = float(q["ks"]), float(q["cs"])
    Am = np.array([[0, 1, 0, 0], [-KT / MUS, -(cs + CT) / MUS, ks / MUS, cs / MUS],
                   [0, -1, 0, 1], [0, cs / MS, -ks / MS, -cs / MS]])  # fmt: skip
    Bz, Bu = np.array([-1, CT / MUS, 0, 0]), np.array([0, -1 / MUS, 0, 1 / MS])
    Mi = np.linalg.inv(np.eye(4) - H / 2 * Am)
    Mp = np.eye(4) + H / 2 * Am
    u = np.repeat(np.asarray(U, float), HOLD)
    X = np.zeros((4, N + 1))
    for k in range(N):
        X[:, k + 1] = Mi @ (Mp @ X[:, k] + H / 2 * Bz * (z0[k] + z0[k + 1]) + H * Bu * u[k])

    def L(Xs, z):  # running cost at the left or right ends of the intervals, with their u
        acc = np.asarray(rhs(ca.DM(Xs), ca.DM(u).T, ca.DM(z).T, ks, cs))[3]
        return R1 * Xs[0] ** 2 + R2 * acc**2 + R3 * u**2

    return X, float(H / 2 * np.sum(L(X[:, :-1], z0[:-1]) + L(X[:, 1:], z0[1:])))


def build(mode: str, z0: dict, xp_fixed=None):
    """NLP of one strategy: 'passive' (u ≡ 0), 'control' (plant fixed), 'codesign' (both)."""
    free_plant = xp_fixed is None
    w, lbw, ubw, parts = [], [], [], {}

    def var(name, shape, lb, ub):
        v = ca.SX.sym(name, *shape)
        w.append(ca.vec(v))
        lbw.append(np.broadcast_to(lb, shape).ravel(order="F"))
        ubw.append(np.broadcast_to(ub, shape).ravel(order="F"))
        parts[name] = v
        return v

    if free_plant:
        s = var("s", (7, 1), 0.0, 1.0)
        xp = XP_LB + (XP_UB - XP_LB) * s
    else:
        xp = ca.DM(xp_fixed)
    q = plant(xp)
    ks, cs = q["ks"], q["cs"]
    g, lbg, ubg, gtags = [], [], [], []

    def con(expr, lb, ub, tag):
        g.append(ca.vec(expr))
        lbg.append(np.full(expr.numel(), lb)), ubg.append(np.full(expr.numel(), ub))
        gtags.extend([tag] * expr.numel())

    for i, name in enumerate(G_NAMES):
        con(q["g"][i], -np.inf, 0.0, ("plant", name))
    J_road = {}
    x0_lb = np.zeros((4, N + 1))
    x0_lb[:, 1:] = -np.inf
    for road in ("ramp", "rough"):
        X = XSCALE[:, None] * var(f"X_{road}", (4, N + 1), x0_lb, -x0_lb)  # ξ(0) = 0 via bounds
        if mode == "passive":
            u = ca.DM.zeros(1, N)
        else:
            u = (
                USCALE
                * var(f"U_{road}", (1, NU), -UMAX / USCALE, UMAX / USCALE)[0, np.arange(N) // HOLD]
            )
        zl, zr = z0[road][:-1].reshape(1, -1), z0[road][1:].reshape(1, -1)
        fl, fr = rhs(X[:, :-1], u, zl, ks, cs), rhs(X[:, 1:], u, zr, ks, cs)
        defect = (X[:, 1:] - X[:, :-1] - H / 2 * (fl + fr)) / XSCALE[:, None]
        con(defect, 0.0, 0.0, ("defect", road))
        Ll = R1 * X[0, :-1] ** 2 + R2 * fl[3, :] ** 2 + R3 * u**2  # left end of each interval
        Lr = R1 * X[0, 1:] ** 2 + R2 * fr[3, :] ** 2 + R3 * u**2  # right end, same u
        J_road[road] = H / 2 * ca.sum2(Ll + Lr)
        for name, ub in q["xi3_ub"][road].items():  # (ξ3 − ub) / scale ≤ 0 at every node
            con((X[2, :] - ub) / XSCALE[2], -np.inf, 0.0, (road, name))
        for name, k in q["dv_gain"].items():  # −1 ≤ k (ξ4 − ξ2) ≤ 1 at every node
            con(k * (X[3, :] - X[1, :]), -1.0, 1.0, (road, name))
    w, g = ca.vertcat(*w), ca.vertcat(*g)
    lbg, ubg = np.concatenate(lbg), np.concatenate(ubg)
    # constraints on fixed quantities only (the plant constraints once xp is fixed) are dropped:
    # IPOPT cannot move them, and the passive optimum sits on g8, g9 up to ~1e-9.
    rows = np.unique(ca.jacobian(g, w).sparsity().get_triplet()[0])
    const = np.setdiff1d(np.arange(g.numel()), rows)
    dropped = {}
    if const.size:
        gval = np.asarray(ca.Function("gc", [], [g[const.tolist()]])()["o0"]).ravel()
        viol = np.maximum(gval - ubg[const], lbg[const] - gval)  # > 0: violated
        dropped = {gtags[i][1]: float(v) for i, v in zip(const, viol, strict=True)}
        print(f"  dropped {len(const)} constant constraints, max violation {viol.max():.2e}")
    keep = rows.tolist()
    J = WEIGHTS["ramp"] * J_road["ramp"] + WEIGHTS["rough"] * J_road["rough"]
    nlp = {"x": w, "f": J, "g": g[keep]}
    outs = ca.Function("outs", [w], [J_road["ramp"], J_road["rough"], ks, cs, q["g"], g])
    meta = {"lbw": np.concatenate(lbw), "ubw": np.concatenate(ubw), "lbg": lbg[keep],
            "ubg": ubg[keep], "lbg_all": lbg, "ubg_all": ubg, "tags": gtags,
            "dropped": dropped, "parts": parts, "outs": outs, "free_plant": free_plant,
            "xp_fixed": xp_fixed}  # fmt: skip
    return nlp, meta


def initial_guess(meta, xp0, U0, z0):
    """Plant xp0, inputs U0[road], states simulated with them (so the defects start at zero)."""
    vals = []
    for name in meta["parts"]:
        if name == "s":
            vals.append((np.asarray(xp0) - XP_LB) / (XP_UB - XP_LB))
        elif name.startswith("X_"):
            X, _ = simulate(xp0, U0[name[2:]], z0[name[2:]])
            vals.append((X / XSCALE[:, None]).ravel(order="F"))
        else:
            vals.append(np.asarray(U0[name[2:]]) / USCALE)
    return np.concatenate(vals)


def solve(nlp, meta, w0, verbose=False):
    opts = {"ipopt.tol": 1e-10, "ipopt.constr_viol_tol": 1e-9, "ipopt.max_iter": 3000,
            "ipopt.print_level": 5 if verbose else 0, "print_time": False,
            "ipopt.mu_strategy": "adaptive", "ipopt.linear_solver": "mumps"}  # fmt: skip
    solver = ca.nlpsol("suspension", "ipopt", nlp, opts)
    t0 = time.perf_counter()
    sol = solver(x0=w0, lbx=meta["lbw"], ubx=meta["ubw"], lbg=meta["lbg"], ubg=meta["ubg"])
    wall = time.perf_counter() - t0
    st = solver.stats()
    wopt = np.asarray(sol["x"]).ravel()
    Jr, Jq, ks, cs, gp, gall = (np.asarray(v).ravel() for v in meta["outs"](wopt))
    xp = _xp(meta, wopt)
    U = {r: USCALE * _part(meta, wopt, f"U_{r}") if f"U_{r}" in meta["parts"] else np.zeros(NU)
         for r in ("ramp", "rough")}  # fmt: skip
    res = {
        "J": float(sol["f"]), "J_ramp": float(Jr[0]), "J_rough": float(Jq[0]),
        "status": st["return_status"], "success": bool(st["success"]),
        "iterations": int(st["iter_count"]), "solve_time_s": round(wall, 3),
        "xp": dict(zip(XP_NAMES, map(float, xp), strict=True)),
        "ks": float(ks[0]), "cs": float(cs[0]),
        "plant_constraints": dict(zip(G_NAMES, map(float, gp * G_SCALE), strict=True)),
        "dropped_constant_constraints": meta["dropped"],
    }  # fmt: skip
    res.update(_activity(meta, gall, gp))
    sx = (xp - XP_LB) / (XP_UB - XP_LB)
    res["plant_at_bounds"] = [n for n, v in zip(XP_NAMES, sx, strict=True) if min(v, 1 - v) < 1e-6]
    res["u_at_bound"] = {r: int(np.sum(np.abs(U[r]) > UMAX * (1 - 1e-6))) for r in U}
    res["u_max_abs"] = {r: float(np.abs(U[r]).max()) for r in U}
    res["u"] = {r: np.round(U[r], 6).tolist() for r in U}  # held inputs [N], 10 intervals each
    z0 = road_inputs()
    Jsim = sum(WEIGHTS[r] * simulate(xp, U[r], z0[r])[1] for r in ("ramp", "rough"))
    res["J_resimulated"] = Jsim  # independent forward recursion with the optimal xp, u
    res["_w"], res["_U"] = wopt, U
    return res


def _part(meta, wopt, name):
    i = 0
    for n, v in meta["parts"].items():
        if n == name:
            return wopt[i : i + v.numel()]
        i += v.numel()
    raise KeyError(name)


def _xp(meta, wopt):
    if meta["free_plant"]:
        return XP_LB + (XP_UB - XP_LB) * _part(meta, wopt, "s")
    return np.asarray(meta["xp_fixed"])


def _activity(meta, gall, gp, tol=1e-6):
    """Active plant constraints and, per state constraint, the nodes where it is active."""
    lb, ub, tags = meta["lbg_all"], meta["ubg_all"], meta["tags"]
    slack = np.minimum(ub - gall, gall - lb)
    state = {}
    for i, tag in enumerate(tags):
        if tag[0] in ("ramp", "rough"):
            key = f"{tag[0]}:{tag[1]}"
            e = state.setdefault(key, {"min_slack": np.inf, "active_nodes": 0})
            e["min_slack"] = min(e["min_slack"], float(slack[i]))
            e["active_nodes"] += int(slack[i] < tol)
    return {
        "active_plant_constraints": [n for n, v in zip(G_NAMES, gp, strict=True) if v > -tol],
        "state_constraints": state,
        "max_violation": float(max(0.0, -slack.min())),
    }


def run(strategy, z0, starts, xp_fixed=None, U0=None, verbose=False):
    """Solve one strategy from each start; return the best result and a summary of all."""
    mode = {"passive": "passive", "sequential": "control", "simultaneous": "codesign"}[strategy]
    nlp, meta = build(mode, z0, xp_fixed)
    U0 = U0 or {r: np.zeros(NU) for r in ("ramp", "rough")}
    results = []
    for label, xp0 in starts.items():
        r = solve(nlp, meta, initial_guess(meta, xp0, U0, z0), verbose)
        r["start"] = label
        results.append(r)
        print(f"  {strategy:12s} start {label:16s} J = {r['J']:.6f}  {r['status']}  "
              f"{r['iterations']} it  {r['solve_time_s']:.2f} s")  # fmt: skip
    ok = [r for r in results if r["success"]] or results
    best = min(ok, key=lambda r: r["J"])
    best["starts"] = [{"start": r["start"], "J": r["J"], "status": r["status"],
                       "success": r["success"], "iterations": r["iterations"], "xp": r["xp"],
                       "ks": r["ks"], "cs": r["cs"]} for r in results]  # fmt: skip
    return best


def crosscheck_model(xp):
    """The toolkit's model module on the same plant (consistency of two implementations)."""
    try:
        from codesign_ocp.models import suspension as model
    except ImportError as exc:  # pragma: no cover
        return {"skipped": str(exc)}
    q, mine = model.derived(xp), plant(ca.DM(xp))
    g_model = np.array(list(model.plant_constraints(xp).values()))
    g_mine = np.asarray(mine["g"]).ravel() * G_SCALE
    return {"ks_rel_diff": abs(q["ks"] / float(mine["ks"]) - 1),
            "cs_rel_diff": abs(q["cs"] / float(mine["cs"]) - 1),
            "g_max_abs_diff": float(np.max(np.abs(g_model - g_mine)))}  # fmt: skip


def write_json(path: Path, data) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=path.name, suffix=".tmp")
    with os.fdopen(fd, "w") as fh:
        json.dump(data, fh, indent=2, default=float)
        fh.write("\n")
    os.chmod(tmp, 0o644)
    os.replace(tmp, path)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--random-starts", type=int, default=3, help="extra random plant starts")
    ap.add_argument("--verbose", action="store_true", help="IPOPT output")
    args = ap.parse_args()
    z0 = road_inputs()
    rng = np.random.default_rng(0)
    starts = {"mid_bounds": (XP_LB + XP_UB) / 2, "thesis_passive": THESIS_XP["passive"],
              "thesis_simultaneous": THESIS_XP["simultaneous"]}  # fmt: skip
    starts |= {f"random_{i}": XP_LB + (XP_UB - XP_LB) * rng.uniform(0.1, 0.9, 7)
               for i in range(args.random_starts)}  # fmt: skip
    res = {"passive": run("passive", z0, starts, verbose=args.verbose)}
    xp_pas = np.array(list(res["passive"]["xp"].values()))
    res["sequential"] = run("sequential", z0, {"passive_plant": xp_pas}, xp_fixed=xp_pas,
                            verbose=args.verbose)  # fmt: skip
    # the passive optimum is not unique in xp (only ks, cs and the active g8, g9, rattle space
    # matter): repeat the control step on the passive optima of the other starts
    others = res["sequential"]["other_passive_optima"] = []
    for st in res["passive"]["starts"]:
        x = np.array(list(st["xp"].values()))
        if st["success"] and not np.allclose(x, xp_pas):
            seq = run("sequential", z0, {f"passive_{st['start']}": x}, xp_fixed=x)
            others.append({"start": st["start"], "J": seq["J"], "status": seq["status"]})
    res["simultaneous"] = run("simultaneous", z0, {"sequential": xp_pas, **starts},
                              U0=res["sequential"]["_U"], verbose=args.verbose)  # fmt: skip
    print(f"\n{'strategy':14s}{'J (this)':>12s}{'J thesis':>10s}{'rel. err':>10s}  status / it / s")
    for k, r in res.items():
        r["J_thesis"], r["rel_err"] = THESIS[k], r["J"] / THESIS[k] - 1
        print(f"{k:14s}{r['J']:12.4f}{THESIS[k]:10.4f}{100 * r['rel_err']:9.2f}%  "
              f"{r['status']} / {r['iterations']} / {r['solve_time_s']:.1f}")  # fmt: skip
        print(f"{'':14s}xp = {np.round(list(r['xp'].values()), 5).tolist()}  ks = {r['ks']:.4g}"
              f"  cs = {r['cs']:.4g}  active: {r['active_plant_constraints']} + "
              f"{[s for s, v in r['state_constraints'].items() if v['active_nodes']]}")  # fmt: skip
        del r["_w"], r["_U"]
        r["model_crosscheck"] = crosscheck_model(list(r["xp"].values()))
    config = {"tf": TF, "intervals": N, "hold": HOLD, "umax": UMAX, "weights": WEIGHTS,
              "ramp": "25 % at 10 m/s (2.5 m/s)", "rough": "IRI 7.37 at 20 m/s, not-a-knot spline",
              "transcription": "trapezoidal defects and quadrature, u constant per interval",
              "casadi": ca.__version__,
              "notes": ["xp is not unique at the optima (J sees it through ks, cs and the active "
                        "g8, g9, rattle space): compare J, ks, cs, not xp",
                        "dropped_constant_constraints: g - ub of constraints on fixed quantities "
                        "only (> 0 is a violation), removed from the NLP"]}  # fmt: skip
    write_json(RESULTS, {"config": config, **res})
    print(f"\nwrote {RESULTS.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
