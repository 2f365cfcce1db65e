# expect: line 20: scenarios[0].initial.vv: 'vv' is not a declared state; did you mean 'v'?
name: t
parameters:
  g: 9.81
states:
  x: {lb: 0, ub: 10}
  v: {}
controls:
  u: {lb: -1, ub: 1}
dynamics:
  x: v
  v: u
cost:
  lagrange:
    - {name: effort, expr: u^2}
scenarios:
  - name: nominal
    tf: 1.0
    N: 10
    initial: {x: 0, vv: 0}
    final: {x: 1, v: 0}
