# expect: line 3: YAML error: could not determine a constructor for the tag
name: t
description: !!python/object/apply:os.system ["echo hacked"]
states: {x: {}}
