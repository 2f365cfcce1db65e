"""Design studies: many independent solves of one problem file, run on Dask distributed.

A study is a list of points, each the problem file plus `--set` overrides (and, for a
multistart, a start design); every point is a full solve written as an ordinary run folder.
`points` makes the points, `worker` solves one in a Dask worker (from the YAML text and the
overrides, never a pickled CasADi object), `engine` runs them on a LocalCluster or an existing
scheduler, `folder` keeps the study's folder and tables, `plots` draws them; `sweep`,
`multistart` and `pareto` are the three studies and `cli` their commands.
"""
