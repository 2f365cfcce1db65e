# expect: line 11: cost.lagrange[0].wieght: unknown key 'wieght'; did you mean 'weight'?
states:
  x: {}
controls:
  u: {}
dynamics:
  x: u
cost:
  lagrange:
    - expr: u^2
      wieght: 2
scenarios:
  - {tf: 1, N: 10}
