import os
import torch, time, statistics
torch.set_num_threads(2)
n = 28_000_000
x0 = torch.randn(n); keep = torch.rand(n) > 0.1; drop = ~keep; zero = torch.zeros(())
def t(f, r=7):
    ts=[]
    for _ in range(r):
        x = x0.clone(); t0=time.perf_counter(); f(x); ts.append(time.perf_counter()-t0)
    return statistics.median(ts)*1e3
print("mul_(bool)        ", t(lambda x: x.mul_(keep)))
print("masked_fill_(drop)", t(lambda x: x.masked_fill_(drop, 0.0)))
print("masked_fill_(~keep)", t(lambda x: x.masked_fill_(~keep, 0.0)))
print("where out=x       ", t(lambda x: torch.where(keep, x, zero, out=x)))
print("x * keep (new)    ", t(lambda x: x * keep))
print("where new         ", t(lambda x: torch.where(keep, x, zero)))
