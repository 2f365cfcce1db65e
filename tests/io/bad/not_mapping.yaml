# expect: line 2: must hold a mapping
- a
- b
