# @package _global_
# A shorter CPU recipe (issue 27): zoo_smooth without dropout (each training step ~20 % faster
# on this CPU; the recipe search found dropout 0 did not move the blend metrics at 700 steps)
# and its cosine schedule ending at 3000 steps instead of 5000. The question it answers: does it
# reach zoo_base's final validation loss (0.407) in under half of zoo_base's 48 min 36 s?
#   python -m nmb_lightning.train experiment=zoo_fast
defaults:
  - zoo_smooth
model:
  net:
    dropout: 0.0
trainer:
  max_steps: 3000
