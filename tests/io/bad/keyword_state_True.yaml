# expect: line 8: states.True: 'True' is a keyword of the expression language; choose another name
name: t
parameters:
  g: 9.81
states:
  x: {lb: 0, ub: 10}
  v: {}
  'True': {}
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
