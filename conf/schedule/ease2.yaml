# a stronger ease: the symmetric power curve of the cosine ease, k = 2
kind: ease
strength: 2.0
value: 0.5
