# Active-suspension co-design of the thesis, chapter 2 (SPEC §2): a quarter car whose coil spring
# (wire d, helix D, pitch p, active coils Na) and damper (valve D0, piston Dp, stroke Ds) are
# designed together with the actuator force u, over two roads that share the plant.
#   J = 0.01 J_ramp + J_rough,  J_road = int_0^tf (r1 xi1^2 + r2 xi4'^2 + r3 u^2) dt
# Nine plant constraints g1..g9 and every state constraint of SPEC §2 at every grid point.
# Published (thesis Tables 2.3, 2.5, 2.6): J_passive 3.8564, J_sequential 3.0938,
# J_simultaneous 2.7914, J_nested 2.9030, J_MPC 50/100/200 ms 3.4072/3.0731/2.9355.
# Run every strategy side by side:  codesign compare problems/suspension/thesis.yaml
name: suspension_thesis
description: "quarter-car active suspension co-design, thesis configuration (1 s at 1000 Hz, u held 10 samples)"
reference:
  value: 2.7914
  source: "thesis Table 2.3, simultaneous co-design (MATLAB active-set); the hand-built NLP in benchmarks/reference gives 2.78923"
  rtol: 5.0e-3

model:
  name: suspension
  options:
    roads:
      # ramp: 25 % grade at 10 m/s, i.e. z0' = 2.5 m/s for the whole run (thesis §2.1)
      - {name: ramp, kind: ramp, speed: 10.0, grade: 0.25, weight: 0.01}
      # rough: the IRI 7.37 profile (codesign_ocp/data/suspension), z0' = v dz/dx from a
      # not-a-knot cubic spline of z(x); 20 m/s is the thesis's speed (public re-implementations
      # of reference [1] use 10 m/s with tf = 2 s)
      - {name: rough, kind: rough, speed: 20.0, weight: 1.0}
    # published values that `codesign compare` prints beside ours (not used to build the model)
    published:
      source: "thesis chapter 2: Tables 2.3 (passive, sequential, simultaneous), 2.5 (nested), 2.6 (MPC), 2.4 (plant)"
      objective:
        passive: 3.8564
        sequential: 3.0938
        simultaneous: 2.7914
        nested: 2.9030
        nested_qp: 2.9030            # §2.3.1: "the same result as the previous nested optimization"
        "nested_mpc:horizon_s=0.05": 3.4072
        "nested_mpc:horizon_s=0.1": 3.0731
        "nested_mpc:horizon_s=0.2": 2.9355
      design:                        # Table 2.4 (Table 2.1 for the passive = sequential plant)
        sequential: {d: 0.0128, D: 0.0667, p: 0.0393, Na: 5.8, D0: 0.0046, Dp: 0.030, Ds: 0.17}
        simultaneous: {d: 0.0143, D: 0.1288, p: 0.050, Na: 4.2587, D0: 0.0072, Dp: 0.0356, Ds: 0.17}
      derived:                       # eq. (2.10), passive = sequential plant
        sequential: {ks: 3.86e4, cs: 2.30e3}
      notes:
        - "The cost sees the plant only through ks, cs and the active constraints (g8, g9 and the
          ramp's rattle space), so the optimal xp is not unique: compare ks and cs, not xp. The
          thesis's ks and cs of the passive plant (eq. 2.10: 3.86e4 N/m, 2.30e3 N s/m) are ours;
          its printed plants (Tables 2.1, 2.4, four digits) do not reproduce them: by SPEC §2's
          formulas they give ks = 1.48e5 and 4.41e4 N/m and violate g7 (shear at solid height)."
        - "Transcription: the trapezoidal rule at 1000 Hz, as the thesis's own QP; the thesis's
          J come from MATLAB (active set for passive, sequential, simultaneous; interior point
          for nested). Our passive, sequential and simultaneous J are within 0.2 % of them."
        - "In theory an exactly solved nested problem has the simultaneous optimum (SPEC §1):
          ours does; the thesis's nested J (2.9030) is 4 % above its simultaneous J, a gap that
          comes from its solvers. nested_qp condenses the inner problem into a QP (2.17)-(2.39)."
        - "nested_mpc: the inner loop is a receding-horizon MPC that sees only the next H of road;
          the outer search minimizes the closed-loop cost of the full run (Table 2.6), with the
          closed loop keeping the full problem's constraints (its windows soften them). At
          H = 50 ms a search without that constraint finds J = 3.38, below the thesis's 3.4072,
          with a loop that breaks the ramp's rattle space by 2.7 cm; kept feasible, J is 4 %
          above the thesis's. The closed-loop cost is piecewise smooth (the windows' QPs change
          active sets), so the outer gradient's forward differences take a step of 1e-7 of each
          bound range, between its kinks; a derivative-free search (COBYLA) from the point SLSQP
          stops at gains less than 2e-6 at H = 50 and 200 ms, 0.03 % at H = 100 ms (where, from
          the outer start, it finds another local minimum 0.1 % lower)."
        - "The iterative strategy (alternating plant-only and control-only solves) is not in the
          thesis; it settles (a cycle gains less than 1e-4) after 12 cycles, 2 % above the
          simultaneous optimum, as coupled problems do."

parameters:
  tf: 1.0          # horizon [s] (thesis: 1 s)
  rate_hz: 1000    # grid rate [Hz]: 1000 intervals (thesis: sampling at 1000 Hz)
  hold: 10         # u held over 10 samples: 100 inputs per road, 200 in all (thesis eq. 2.11)
  u_max: 2000      # |u| <= 2000 N (thesis eq. 2.13)
  # every constant of SPEC §2 can be changed here too (ms, mus, kt, ct, r1, r2, r3, G, ...)

# the trapezoidal rule is the thesis's discretization (it builds its QP with it, §2.3.1)
transcription: {scheme: trapezoidal}
solver:
  expand: true                 # one SX graph: slower set-up, fastest solve here
  ipopt: {tol: 1.0e-8, max_iter: 3000, mu_strategy: adaptive}
strategy: simultaneous
output: {dir: runs/suspension_thesis}
