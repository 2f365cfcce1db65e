# Co-design: size an actuator gain b (plant) together with its input u (control).
#   x'' = b u, rest to rest over 1 m in 1 s, J = int u^2 dt + c b^2.
# For fixed b the least energy is 12 / b^2 (acceleration 6 - 12 t), so J(b) = 12 / b^2 + c b^2,
# minimal at b* = (12 / c)^(1/4) = sqrt(2) with J* = 2 sqrt(12 c) = 12 for c = 3.
name: actuator_sizing
description: "co-design of an actuator gain and its input: x'' = b u, J = int u^2 + c b^2 (J* = 12)"
reference:
  value: 12.0
  design: {b: 1.4142135623730951}
  source: "closed form: b* = (12/c)^(1/4), J* = 2 sqrt(12 c) with c = 3"
  rtol: 1.0e-3

parameters:
  c: 3.0                   # price of actuator size

states:
  x: {unit: m}
  v: {unit: m/s}
controls:
  u: {}
design:
  b: {group: plant, lb: 0.1, ub: 10, init: 1}

dynamics:
  x: v
  v: b*u

cost:
  lagrange:
    - {name: energy, expr: u^2}
  mayer:
    - {name: actuator, expr: c*b^2}

scenarios:
  - name: move
    tf: 1.0
    N: 100
    initial: {x: 0, v: 0}
    final: {x: 1, v: 0}

transcription: {scheme: radau, degree: 3}
strategy: simultaneous
