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
