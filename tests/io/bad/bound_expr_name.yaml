# expect: line 6: states.x.ub: must be a number or a constant expression: in '2*gg': unknown name 'gg'; did you mean 'g'?
name: t
parameters:
  g: 9.81
states:
  x: {lb: 0, ub: 2*gg}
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
    initial: {x: 0, v: 0}
    final: {x: 1, v: 0}
