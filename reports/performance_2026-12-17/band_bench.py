import os
import time, torch, statistics
import nmb_lightning.model.band as band
from nmb_lightning.model.attention import TemporalAttention
from nmb_lightning.data.collate import temporal_window_mask
torch.set_num_threads(2)
def run(d, J, T, B=1, lengths=None, reps=5):
    torch.manual_seed(0)
    att = TemporalAttention(d, 4).eval()
    h = torch.randn(B, T+1, J, d)
    L = torch.tensor(lengths or [T]*B)
    cond = {"temporal_mask": temporal_window_mask(L, T)}
    res = {}
    with torch.no_grad():
        att.banded=False; ref = att(h, dict(cond))
        for blk in (None, 8, 16, 32, 64):
            if blk is None:
                att.banded=False
            else:
                att.banded=True; band.BLOCK=blk
            ts=[]
            for _ in range(reps):
                c=dict(cond); t0=time.perf_counter(); out=att(h,c); ts.append(time.perf_counter()-t0)
            err=(out-ref).abs().max().item()
            res[blk]=(statistics.median(ts), err)
    print(f"d={d} J={J} T={T} B={B}", " ".join(f"{k}:{v[0]*1e3:.1f}ms({v[1]:.1e})" for k,v in res.items()))
for d in (64,128):
    for T in (40, 112, 200, 240):
        run(d, 48, T)
run(64, 35, 200, B=2, lengths=[200, 130])
