# expect: line 5: YAML syntax error
name: t
states:
  x: {lb: 0
  v: {}
