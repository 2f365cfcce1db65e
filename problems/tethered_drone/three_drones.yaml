name: tethered_drone_three_drones
description: >-
  A chain of three tethered drones (SPEC §5, "a chain of N"): drone 1 tethered to the
  winch-spring station 30 m above the ground, drone k + 1 tethered to drone k, whose on-drone
  station (2 kg, carried by drone k) reels tether k + 1; one station design shared by the
  three stations
# `codesign simulate three_drones.yaml --flight long` flies the initial design (or a run's,
# `--design RUN_DIR`) over the 200 s flight (51 segments per tether, exact switching law);
# `codesign check three_drones.yaml` builds the co-design NLP of the 60 s flight. The
# co-design itself is not shipped for N = 3 (two_drones.yaml is the chapter's co-design).
# Drone 3's flights are reconstructed here [R], not in the thesis or SPEC: drone 3 flies
# beyond drone 2 (x < -30 m), 20-32 m from it, so that tether 3 pulls drone 2 against
# tether 2's pull towards drone 1 (docs/results/two_drones.md).
model:
  name: tethered_drone
  options:
    # codesign: the NLP below; validation: the dynamic 51-segment tether with the exact law
    # over the long flight as a plain Problem (for the generic simulator)
    mode: codesign
    configuration:
      base: [0.0, 0.0, 30.0]      # [R] SPEC §4/§5: on a building or a crane, the ground at z = 0
      drones: 3                   # drone k + 1 tethered to drone k (SPEC §5)
      station_mass: 2.0           # [R] SPEC §5: each on-drone station, added to its drone's mass
    nlp:
      # quasi_static: the lumped chain of `segments` segments (the validation model's tether)
      # at rest; its unknowns (horizontal tension H, first vertical tension V0, length on the
      # ground Lg) are algebraic variables of the NLP; dynamic: the lumped tether with its
      # node states (stiff)
      tether: quasi_static
      segments: 51                # lumped segments of the NLP tether (Table 3.2)
      N: 300                      # grid intervals over 60 s (h = 0.2 s)
      per_station: false          # one design shared by every station (SPEC §5)
      sharpness: 1000             # smoothing of every switch: width = scale / sharpness
      stops: true                 # stop springs in the NLP (false: 0 <= xs <= xsmax constrained)
      # the NLP keeps this much more ground clearance than the limit: a tether hanging below
      # this base swings in the validation model (above_ground.yaml: with 0.5 m the co-design
      # validated at 0.83 m, limit 1 m; with 1.5 m at 1.93 m)
      clearance_margin: 1.5
      search_segments: 10         # the design search's chain (the NLP refines on `segments`)
      search_ftol: 1.0e-5         # SLSQP's tolerance in the search (as above_ground.yaml)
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
      # SPEC §4 [R]: XI(lt) = XI + δ(lt), XII(lt) = XII + δ(lt), δ = ρt g lt / (2 ks), clipped
      # so that XII(lt) <= 0.95 xsmax; false: the fixed thresholds of §3 (the malfunction)
      adaptive_thresholds: true
    weights: {wp: 1.0, wF: 1.0, wT: 0.1}   # [R] SPEC §3.4
    initial_design: {xsmax: 0.5, r: 0.1, KINT: 2.0, KPROP: 10.0, XI: 0.15, XII: 0.35}  # [R]
    flights:                      # [R] SPEC §5 (Fig. 1.12, 5.4); drone 3 [R] here
      codesign:
        times: [0, 20, 40, 60]
        drones:
          - waypoints: [[20, 0, 20], [30, 10, 40], [40, -5, 50], [25, 5, 30]]
          - waypoints: [[-10, 5, 30], [-20, 20, 50], [-30, 10, 70], [-15, 25, 45]]
          - waypoints: [[-35, 0, 35], [-50, 20, 60], [-50, 0, 75], [-35, 25, 50]]    # [R]
      long:
        times: [0, 40, 80, 120, 160, 200]
        drones:
          - waypoints: [[20, 0, 20], [35, 15, 45], [40, -10, 55], [25, 5, 10], [30, 0, 40],
                        [20, 0, 20]]
          - waypoints: [[-10, 5, 30], [-25, 25, 60], [-30, 10, 80], [-15, 20, 40],
                        [-20, 30, 70], [-10, 5, 30]]
          - waypoints: [[-35, 0, 35], [-55, 25, 70], [-50, 0, 85], [-35, 15, 45],    # [R]
                        [-40, 35, 80], [-35, 0, 35]]
# lift_designs: a copy of the station design per interval, tied to it: the Hessian has no
# dense design rows, whose colouring dominated IPOPT's set-up of the chain with CasADi's
# derivatives (two drones, N = 300: set-up 35.3 s unlifted, 6.9 s lifted, 43 844 -> 45 644
# variables; quiet machine). `auto` does not lift (block derivatives need no colouring)
transcription: {scheme: radau, degree: 3, lift_designs: true}
solver:
  expand: false
  # linear_solver spral: MUMPS (IPOPT's default) reports the KKT matrix of this 60 s NLP
  # numerically singular (INFO(1) = -10) at the very first iteration for every Hessian
  # perturbation up to 1e20 (the Restoration_Failed of earlier runs); SPRAL, in the same IPOPT
  # build, factors it and solves the fixed-design NLP in 4 iterations. Run with
  # OMP_NUM_THREADS=1 on a shared machine (SPRAL is OpenMP-parallel).
  # bound_push, bound_frac, mu_init: every solve of this problem starts from a good point (the
  # design search's trajectory): IPOPT's default bound push (1 % of a range) would move the
  # design variables that the search left at their bounds and break that start (as in
  # above_ground.yaml; mu_init 1e-6 from a searched design with variables at their bounds)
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
    start: simulation
    fixed_start: false           # from the search straight to the full NLP
    design_step: 0
    parameter: sharpness
    values: [1000]
output: {dir: runs/tethered_drone_three_drones}
