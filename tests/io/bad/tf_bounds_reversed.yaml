# expect: line 21: scenarios[0].tf_bounds: lower bound 5 is above upper bound 1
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
    free_tf: true
    tf_bounds: [5, 1]
    initial: {x: 0, v: 0}
    final: {x: 1, v: 0}
