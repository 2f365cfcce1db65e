# expect: line 18: scenarios[0].tf_bounds: the lower bound 0 is not after t0 = 0 (the horizon would be empty or negative)
name: t
states:
  x: {}
  v: {}
controls:
  u: {lb: -1, ub: 1}
dynamics:
  x: v
  v: u
cost:
  mayer:
    - {name: time, expr: tf}
scenarios:
  - tf: 1.0
    N: 10
    free_tf: true
    tf_bounds: [0, 5]
    initial: {x: 0, v: 0}
    final: {x: 1, v: 0}
