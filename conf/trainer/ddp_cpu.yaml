# Two CPU processes with DDP: proves the distributed code path without a GPU.
defaults:
  - default
accelerator: cpu
devices: 2
strategy: ddp
