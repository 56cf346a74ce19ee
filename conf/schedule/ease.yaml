# the cosine ease (spec E.3), the default
kind: ease
strength: 1.0
value: 0.5
