# expect: 1:1: expected a mapping
