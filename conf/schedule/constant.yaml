# alpha constant (the intersection benchmark); set schedule.value
kind: constant
strength: 1.0
value: 0.5
