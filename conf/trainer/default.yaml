_target_: lightning.pytorch.Trainer
max_steps: 500000
max_epochs: -1
val_check_interval: 1000         # steps between validations
check_val_every_n_epoch: null
limit_val_batches: 20
log_every_n_steps: 50
gradient_clip_val: null
deterministic: ${deterministic}
use_distributed_sampler: false   # our sampler shards by rank itself
num_sanity_val_steps: 0
enable_progress_bar: true
default_root_dir: ${paths.output_dir}
# Every other Lightning Trainer flag at Lightning's own default, so any of them is overridable
# as trainer.<flag>=... (a test keeps this list in step with lightning.Trainer's signature).
accelerator: auto
strategy: auto
devices: auto
num_nodes: 1
precision: null
fast_dev_run: false
min_epochs: null
min_steps: null
max_time: null
limit_train_batches: null
limit_test_batches: null
limit_predict_batches: null
overfit_batches: 0.0
enable_checkpointing: null
enable_model_summary: null
accumulate_grad_batches: 1
gradient_clip_algorithm: null
benchmark: null
inference_mode: true
profiler: null
detect_anomaly: false
barebones: false
sync_batchnorm: false
reload_dataloaders_every_n_epochs: 0
enable_autolog_hparams: true
model_registry: null
