# expect: line 18: constraints.path[0].scenarios[0]: unknown scenario 'nominl'; did you mean 'nominal'?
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
constraints:
  path:
    - {name: c, expr: x + v, ub: 1, scenarios: [nominl]}
scenarios:
  - name: nominal
    tf: 1.0
    N: 10
    initial: {x: 0, v: 0}
    final: {x: 1, v: 0}
