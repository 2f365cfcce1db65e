# expect: line 25: scenarios[0].data.road: data 'road': the table covers [0, 0.5] s, the horizon is [0, 1] s (extend the table, or write extrapolate: hold to hold its end values)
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
    - {name: effort, expr: u^2 + road^2}
data:
  road: {}
scenarios:
  - name: nominal
    tf: 1.0
    N: 10
    initial: {x: 0, v: 0}
    final: {x: 1, v: 0}
    data:
      road: {t: [0, 0.25, 0.5], values: [0, 0.1, 0.2]}
