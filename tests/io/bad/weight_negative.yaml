# expect: line 20: scenarios[0].weight: must be a non-negative number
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
    weight: -1
    initial: {x: 0, v: 0}
    final: {x: 1, v: 0}
