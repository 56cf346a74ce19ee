import os
import sys, statistics
from nmb_lightning.bench import in_fresh_process

def child(reuse, out):
    from nmb_lightning.bench import evaluate as E
    E.PAIRS["cross"] = 1
    import nmb_lightning.evaluation.protocol as P
    E._pairs_per_minute(os.environ["ZOO_CACHE"], 1, reuse, out)

if __name__ == "__main__":
    res = {False: [], True: []}
    for r in range(int(sys.argv[1])):
        for reuse in (False, True):
            out = in_fresh_process(child, reuse)
            res[reuse].append(out["in_skel"]); print(reuse, round(out["in_skel"], 2), flush=True)
    a, b = statistics.median(res[False]), statistics.median(res[True])
    print(f"one at a time {a:.2f}, default {b:.2f} pairs/min: {b/a:.2f}x")
