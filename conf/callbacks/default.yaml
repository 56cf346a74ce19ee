model_checkpoint:
  _target_: lightning.pytorch.callbacks.ModelCheckpoint
  dirpath: ${paths.output_dir}/checkpoints
  filename: "step{step:07d}"
  auto_insert_metric_name: false
  every_n_train_steps: 1000
  save_top_k: -1
  save_last: true
blend_preview:             # after each validation, one pair's blend strip (PNG; wandb media)
  _target_: nmb_lightning.evaluation.preview.BlendPreview
  dirpath: ${paths.output_dir}/previews
  steps: 10
  every: 1
  keep_input: true         # as blend makes it
  from_crossfade: 0.3
