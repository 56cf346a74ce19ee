# Neural Motion Blending: semantic encoder + stochastic decoder (defaults = the released code).
_target_: nmb_lightning.lit.NMBLitModule
net:
  _target_: nmb_lightning.model.build_model
  name_dim: ???            # filled from the data (the name embedder's dimension)
  kind: nmb
  d: 128
  layers: 4
  heads: 4
  ffn: 1024
  dropout: 0.1
  modulation: inside       # inside (code) | after (paper: after each layer)
  head_depth: 2            # projection head after GAP (0 = the paper's plain GAP)
  pool: mean               # mean (paper: GAP over real joints) | virtual (released default)
  virtual_joints: 5        # learned tokens of pool=virtual
  encoder_positions: crop  # crop (reference: the crop offset, as the decoder) | local
  ablation: none           # none | wo_rot | wo_vel (feature slots removed from the input)
  ablation_target: encoder # encoder | both
  bias_form: key_i         # key_i (reference) | standard
  shared_tables: null      # null: per layer for nmb, shared for anytop
  checkpointing: false     # recompute layer activations in backward (less memory)
  recompute_ffn: true      # CPU training: recompute the FFN's 1024-wide hidden layer in backward
                           # (same gradients; paper step 4.7 -> 4.0 GB peak, +6 % time)
  parameterization: x0     # x0 (paper: the decoder outputs x0) | v (x0 = sqrt(abar) x_t - sqrt(1-abar) F)
  diffusion_steps: ${model.diffusion_steps}
optimizer:
  _target_: torch.optim.AdamW
  _partial_: true
  lr: 1.0e-4
  weight_decay: 0.0
scheduler:                 # nmb_lightning/lit/schedules.py: kind step (released code) | cosine
  _target_: nmb_lightning.lit.schedules.lr_schedule
  _partial_: true
  kind: step
  step_size: 10000         # step: x gamma every step_size steps
  gamma: 0.99
  warmup_steps: 0          # cosine: linear warm-up, then a half cosine to min_lr_ratio x lr
  total_steps: ${trainer.max_steps}
  min_lr_ratio: 0.0
diffusion_steps: 100
lambda_rot: 1.0
lambda_vel: 0.0            # temporal-difference loss on x0_hat (0: paper)
low_t_fraction: 0.0        # share of training timesteps drawn from the first low_t_steps (0: paper)
low_t_steps: 10
nan_policy: skip           # skip | stop
compile: false
