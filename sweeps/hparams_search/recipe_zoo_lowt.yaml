# @package _global_
# Stage 2 of the CPU recipe search: the low-t timestep share (model.low_t_fraction, a share of
# training timesteps drawn from the first 10 of 100), the one factor the first stage
# (hparams_search=recipe_zoo) did not have, on the quickstart recipe. Same trial budget, evaluation and objective.
#   python -m nmb_lightning.train -m hparams_search=recipe_zoo_lowt
defaults:
  - recipe_zoo
  - _self_

hydra:
  sweeper:
    study_name: recipe_zoo_lowt
    n_trials: 2
    params:
      model.low_t_fraction: choice(0.0, 0.2, 0.5)
    enqueue:                   # the quickstart recipe with a fifth and with half of the batch at low t
      - {model.scheduler.kind: step, model.optimizer.lr: 5.0e-4, callbacks: default, model.net.dropout: 0.1, model.lambda_rot: 1.0, model.net.d: 64, data.batch_size: 8, model.low_t_fraction: 0.2}
      - {model.scheduler.kind: step, model.optimizer.lr: 5.0e-4, callbacks: default, model.net.dropout: 0.1, model.lambda_rot: 1.0, model.net.d: 64, data.batch_size: 8, model.low_t_fraction: 0.5}
