# expect: line 4: YAML syntax error
name: t
states:
	x: {}
