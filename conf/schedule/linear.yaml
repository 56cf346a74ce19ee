# alpha = u over the transition
kind: linear
strength: 1.0
value: 0.5
