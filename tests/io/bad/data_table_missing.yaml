# expect: line 19: scenarios[0].data: no values for data input 'road'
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
data:
  road: {}
scenarios:
  - name: nominal
    tf: 1.0
    N: 10
    initial: {x: 0, v: 0}
    final: {x: 1, v: 0}
