# expect: line 1: the file is empty
