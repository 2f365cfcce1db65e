# The suspension co-design of thesis.yaml on a coarse grid, for tests and quick looks: same model,
# roads, constraints and cost; 1 s at 200 Hz with u held over 2 samples (u changes every 10 ms
# and there are 100 inputs per road, as in the thesis). Each strategy solves in a few seconds.
# The optimum is not the thesis grid's (at 200 Hz the grid sees a smoother rough road and the
# trapezoidal rule is off by about 3 % against an accurate simulation): compare orderings here,
# values on thesis.yaml.
#   codesign compare problems/suspension/short.yaml
name: suspension_short
description: "quarter-car active suspension co-design on a coarse grid (1 s at 200 Hz) for tests"

model:
  name: suspension
  options:
    roads:
      - {name: ramp, kind: ramp, speed: 10.0, grade: 0.25, weight: 0.01}   # z0' = 2.5 m/s
      - {name: rough, kind: rough, speed: 20.0, weight: 1.0}               # IRI 7.37 profile

parameters:
  tf: 1.0          # horizon [s], as the thesis
  rate_hz: 200     # chosen: 200 intervals per road (thesis: 1000)
  hold: 2          # chosen: u held over 2 intervals, i.e. 10 ms as in the thesis
  u_max: 2000      # |u| <= 2000 N (thesis eq. 2.13)

transcription: {scheme: trapezoidal}
solver:
  expand: true
  ipopt: {tol: 1.0e-8, max_iter: 3000, mu_strategy: adaptive}
strategy: simultaneous
output: {dir: runs/suspension_short}
