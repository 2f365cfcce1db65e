# expect: line 15: scenarios[0].guess.b: 20 is outside the bounds [0.1, 10] of 'b'
name: t
states:
  x: {}
  v: {}
controls:
  u: {}
design:
  b: {lb: 0.1, ub: 10}
dynamics: {x: v, v: b*u}
cost:
  lagrange: [{name: energy, expr: u^2}]
scenarios:
  - {tf: 1, N: 10, initial: {x: 0, v: 0}, final: {x: 1, v: 0},
     guess: {b: 20}}
