# expect: line 8: states.sin: 'sin' is reserved
name: t
parameters:
  g: 9.81
states:
  x: {lb: 0, ub: 10}
  v: {}
  sin: {}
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
    initial: {x: 0, v: 0}
    final: {x: 1, v: 0}
