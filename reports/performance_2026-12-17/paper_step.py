import os
import sys, statistics, json
from nmb_lightning.bench import in_fresh_process
from nmb_lightning.bench.train import _measure
if __name__ == "__main__":
    # the session start's _measure (98789f0: no recompute_ffn argument); run with PYTHONPATH
    # at a worktree of that commit
    caches = {"zoo": os.environ["ZOO_CACHE"], "truebones": os.environ["TB_CACHE"]}
    for name in caches:
        times, mem, joints, flops, limit = in_fresh_process(_measure, caches[name], False, int(sys.argv[1]))
        med = statistics.median(times)
        print(f"{name}: step median {med:.2f} s (min {min(times):.2f}, max {max(times):.2f}), peak RSS {mem:.2f} GB, J {joints:.0f}, {flops/1e9:.0f} GFLOP -> {flops/med/1e9:.0f} GFLOP/s = {100*flops/med/1e9/limit:.0f}% of matmul ({limit:.0f})", flush=True)
