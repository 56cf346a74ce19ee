import os
from nmb_lightning.bench import in_fresh_process

def child(reuse, out):
    from nmb_lightning.bench import evaluate as E
    E.PAIRS["in_skel"], E.PAIRS["cross"] = 70, 1
    E._pairs_per_minute(os.environ["ZOO_CACHE"], 1, reuse, out)

if __name__ == "__main__":
    for reuse in (False, True):
        out = in_fresh_process(child, reuse)
        print("reuse", reuse, {k: round(v, 2) for k, v in out.items()}, flush=True)
