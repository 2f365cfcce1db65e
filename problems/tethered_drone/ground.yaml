name: tethered_drone_ground
description: >-
  Tethered drone with a winch-spring ground station (SPEC §3, thesis ch. 3): simultaneous
  co-design of xp = [xsmax, r] and xc = [KINT, KPROP, XI, XII] over the 60 s flight
# `codesign solve ground.yaml`: the simultaneous co-design of the 60 s flight (strategy below),
# validated on both flights; `codesign simulate ground.yaml --design RUN_DIR --flight long`
# flies a run's design over the 200 s flight (51 segments, exact switching law).
# Values marked [R] are reconstructed (the thesis text stops in §3.3.1): see SPEC.md §3 and
# docs/results/tethered_drone.md. [fix] marks a deliberate correction of a printed formula.
model:
  name: tethered_drone
  options:
    # codesign: the NLP below; validation: the dynamic 51-segment tether with the exact law
    # over the long flight as a plain Problem (for the generic simulator)
    mode: codesign
    configuration:
      base: [0.0, 0.0, 0.0]       # the station on the ground
      drones: 1
    nlp:
      # quasi_static: the lumped chain of `segments` segments (the validation model's tether)
      # at rest; its unknowns (horizontal tension H, first vertical tension V0, length on the
      # ground Lg) are algebraic variables of the NLP; dynamic: the lumped tether with its
      # node states (stiff)
      tether: quasi_static
      segments: 51                # lumped segments of the NLP tether (Table 3.2)
      N: 300                      # grid intervals over 60 s (h = 0.2 s)
      sharpness: 1000             # smoothing of every switch: width = scale / sharpness
      stops: true                 # stop springs in the NLP (false: 0 <= xs <= xsmax constrained)
      # the NLP keeps this much more ground clearance than the limit (the dynamic tether of
      # the validation model dips below the chain at rest by its waves: 0.23 m measured)
      clearance_margin: 0.5
      search_segments: 10         # the design search's chain (the NLP refines on `segments`)
      # SLSQP's tolerance in the search and CVODES' there: with the simulations at rtol 1e-8
      # (compiled, 0.15 s each) ftol 1e-6 ends at the same design as 1e-7 (J 3.3755867 against
      # 3.3755869), from which the NLP takes 9 iterations; at rtol 1e-6 and ftol 1e-5 SLSQP ended
      # where the simulations' noise let it (J 3.3762 or 3.3784 with round-off), the NLP took 12-34
      search_ftol: 1.0e-6
      search_rtol: 1.0e-8
      # the pulley's inertia in the NLP: without it c_p dxs/dt = F_w - ks xs + F_stop (with a
      # taut tether the pulley is a lightly damped mode near 90 rad/s, which h = 0.2 s cannot
      # resolve; the validation model keeps it)
      pulley_inertia: false
    validation:
      segments: 51                # Table 3.2
      N: 2000                     # output intervals of the 200 s simulation
    quad:                         # Table 3.1
      Ix: 0.1032
      Iy: 0.1032
      Iz: 0.2472
      md: 10.92
      ar: 0.9
      b: 0.0017
      d: 2.4e-4
      JP: 3.4e-5
      omega_min: 0.0              # [R] rotor speed limits
      omega_max: 250.0            # [R]
      thrust_convention: fix      # [fix] R·[0,0,u1]; thesis: R^T as printed in (3.7)
    controller:                   # [R] closed-loop poles of the pole-placed loops
      attitude_poles: [-6.0, -7.0]
      altitude_poles: [-2.0, -3.0]
      velocity_pole: -2.0
      position_pole: -0.8
      tilt_limit_deg: 20.0
    tether:                       # Table 3.2
      beta: 5.0
      rho: 0.03
      f_max: 5000.0
      eps_break: 0.03
      stiffness_law: fix          # [fix] k = EA/ls; thesis: (3.21)
      damping_law: fix            # [fix] signed damping along the segment; thesis: (3.23)
      # [add] the ground (null: none): a slack tether lies on it (NLP: the chain at rest
      # with its length on the ground Lg; validation: nodes in frictionless contact).
      # Not in the thesis: without it a slack tether hangs below the station and its weight
      # makes the winch reel out without end (docs/results/tethered_drone.md)
      ground_z: 0.0
      ground_stiffness: 1000.0    # [add] N/m per m of tether
      ground_damping: 3.0e4       # [add] N s/m^2 per m (Hunt-Crossley)
      ground_clearance: 1.0       # [R] SPEC §3.4: the lowest point 1 m above the ground ...
      clearance_radius: 2.0       # [R] ... beyond 2 m (horizontally) from the base
    station:                      # [R] every value (SPEC §3.3)
      m_p: 0.5
      c_p: 20.0
      k_stop: 1.0e5
      ks_factor: 1.5              # ks = 1.5 rho g L_tot / xsmax
      L_tot: 100.0
      d_tau: 5.0e-3
      W: 0.15
      J0: 0.05
      m0: 5.0
      b_w: 0.01
      K_omega: 20.0
      T_max: 60.0
      torque_sign: fix            # [fix]; spec: the literal sign of SPEC §3.3
      adaptive_thresholds: false  # SPEC §3: fixed thresholds (chapter 4 adds adaptive ones)
    weights: {wp: 1.0, wF: 1.0, wT: 0.1}   # [R] SPEC §3.4
    initial_design: {xsmax: 0.5, r: 0.1, KINT: 2.0, KPROP: 10.0, XI: 0.15, XII: 0.35}  # [R]
    flights:                      # [R] SPEC §3.4
      codesign:
        times: [0, 20, 40, 60]
        waypoints: [[10, 0, 20], [25, 10, 35], [35, -5, 45], [15, 5, 25]]
      long:
        times: [0, 40, 80, 120, 160, 200]
        waypoints: [[10, 0, 20], [30, 15, 45], [40, -10, 55], [20, 5, 30], [35, 0, 50],
                    [15, 0, 20]]
# lift_designs: a copy of the station design per interval, tied to it (no dense design rows in
# the Hessian). Block derivatives no longer need it (the intervals' derived ks(xsmax) is chained
# through the design): ground.yaml unlifted took 57.7 s in all against 56.2 s lifted, the same
# optimum, so the file keeps it
transcription: {scheme: radau, degree: 3, lift_designs: true}
solver:
  expand: false
  # derivatives compiled: each interval's Jacobian and Lagrangian Hessian formed once in SX and
  # compiled by gcc (kept between runs): the final NLP's 9 iterations take 16.5 s where they
  # took 24.1 s (SPRAL is most of what is left), the same optimum (J 3.374826)
  derivatives: compiled
  # linear_solver spral: MUMPS (IPOPT's default) reports the KKT matrix of this 60 s NLP
  # numerically singular (INFO(1) = -10) at the very first iteration for every Hessian
  # perturbation up to 1e20 (the Restoration_Failed of earlier runs); SPRAL, in the same IPOPT
  # build, factors it and solves the fixed-design NLP in 4 iterations. Run with
  # OMP_NUM_THREADS=1 on a shared machine (SPRAL is OpenMP-parallel).
  # bound_push, bound_frac, mu_init: every solve of this problem starts from a good point (the
  # design search's trajectory): IPOPT's default bound push (1 % of a range) would move the
  # design variables that the search left at their bounds and break that start (infeasibility
  # 3.2 instead of 0.04 on ground_short.yaml, then 300 iterations without converging; 74 and
  # Solve_Succeeded with these). mu_init 1e-6: the start is nearly optimal; on ground.yaml the
  # final NLP took 51 iterations with 1e-3 and 8 with 1e-6 (same optimum, J 3.37521), and on
  # above_ground.yaml 1e-3 did not converge (see there)
  ipopt: {tol: 1.0e-6, max_iter: 1000, linear_solver: spral, bound_push: 1.0e-8,
          bound_frac: 1.0e-8, mu_init: 1.0e-6}
# The NLP is solved in warm-started stages (codesign_ocp/strategies/continuation.py): first the
# problem's own design search (`design_search: hook`: single shooting over the six design
# variables with CVODES sensitivities, the chain at rest solved inside the model), then the NLP
# from that model's trajectory with the design fixed, then the full NLP with every design
# variable free (the reported solution). See docs/results/tethered_drone.md.
strategy:
  name: continuation
  options:
    design_search: hook
    # if the NLP's design breaks a validated limit: the NLP again near the searched design
    validated_choice: true
    start: simulation
    fixed_start: false           # from the search straight to the full NLP (fixed at the searched
                                 # design, the NLP is infeasible where a limit is active)
    design_step: 0
    parameter: sharpness
    values: [1000]
output: {dir: runs/tethered_drone_ground}
