# Multi-GPU (and multi-node with num_nodes, e.g. under SLURM) through Lightning's DDP.
defaults:
  - default
accelerator: gpu
devices: -1
num_nodes: 1
strategy: ddp
sync_batchnorm: false
