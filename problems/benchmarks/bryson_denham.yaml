# Bryson-Denham: double integrator with the state bound x1 <= l (Bryson, Denham & Dreyfus 1963).
name: bryson_denham
description: double integrator with a state bound x1 <= 1/9; J = 1/2 int u^2 (J* = 4)
reference:
  value: 4.0               # 4 / (9 l) with l = 1/9
  source: "Bryson & Ho, Applied Optimal Control (1975), sec. 3.11: J* = 4/(9 l) for l <= 1/6"
  rtol: 1.0e-3

parameters:
  l: 1/9                   # the state bound

states:
  x1: {}
  x2: {}
controls:
  u: {}

dynamics:
  x1: x2
  x2: u

constraints:
  path:
    - {name: x1_bound, expr: x1 - l, ub: 0}

cost:
  lagrange:
    - {name: effort, expr: 0.5*u^2}

scenarios:
  - name: nominal
    tf: 1.0
    N: 100
    initial: {x1: 0, x2: 1}
    final: {x1: 0, x2: -1}

transcription: {scheme: radau, degree: 3}
