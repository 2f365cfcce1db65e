# Brachistochrone: the curve of fastest descent from (0, 0) to (10, 5) under gravity (y down).
name: brachistochrone
description: minimum-time slide from (0, 0) to (10, 5) under gravity; free final time
reference:
  value: 1.8016            # t_f [s]
  source: "cycloid through (10, 5) with g = 9.80665: t_f = 1.8016031 s (e.g. Betts 2010, ex. 4.10)"
  rtol: 1.0e-4

parameters:
  g: 9.80665               # gravity [m/s^2]

states:
  x: {lb: 0, ub: 20, unit: m}
  y: {lb: 0, ub: 20, unit: m}
  v: {lb: 0, ub: 30, unit: m/s}
controls:
  theta: {lb: 0, ub: pi, init: 1, unit: rad}   # angle of the path from the vertical

dynamics:
  x: v*sin(theta)
  y: v*cos(theta)
  v: g*cos(theta)

cost:
  mayer:
    - {name: time, expr: tf}

scenarios:
  - name: slide
    tf: 2.0                # guess of the final time
    free_tf: true
    tf_bounds: [0.1, 10]
    N: 100
    initial: {x: 0, y: 0, v: 0}
    final: {x: 10, y: 5}

transcription: {scheme: radau, degree: 3}
