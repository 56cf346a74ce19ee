import os
import torch, math, sys
import nmb_lightning.model.attention as A
import nmb_lightning.model.layers as L
from nmb_lightning.data.datamodule import MotionDataModule
from nmb_lightning.lit import NMBLitModule
from nmb_lightning.model import build_model
torch.set_num_threads(2)
dm = MotionDataModule(raw_dir=None, cache_dir=sys.argv[1], embedder="zeros", batch_size=4); dm.setup()
b = next(iter(dm.train_dataloader()))
def plain_attn(q, k, v, mask, keep, scale):
    scores = torch.matmul(q * (1.0 / math.sqrt(q.shape[-1])), k.transpose(-1, -2)).add_(mask)
    probs = torch.softmax(scores, dim=-1)
    return torch.matmul(probs * keep, v).mul_(scale)
lean_attn, lean_ffn = A.dropout_attention, L.STTLayer._ffn
def run(lean, recompute=False):
    A.dropout_attention = lean_attn if lean else plain_attn
    L.STTLayer._ffn = lean_ffn if lean else (lambda self, h: self.ffn(h))
    torch.manual_seed(0)
    m = NMBLitModule(build_model(dm.embedding_dim, d=64, layers=2, heads=4, ffn=256), optimizer=lambda p: torch.optim.AdamW(p, lr=1e-4)); m.train()
    for mod in m.modules():
        if isinstance(mod, L.STTLayer): mod.recompute_ffn = recompute
    torch.manual_seed(1)
    loss = m._loss(b)["loss"]; loss.backward()
    return loss.detach(), {n: p.grad.clone() for n, p in m.named_parameters() if p.grad is not None}
l0, g0 = run(False); l1, g1 = run(True)
l2, g2 = run(True, True)
print("recompute: equal loss", torch.equal(l0, l2), "grads bit-identical", sum(torch.equal(g0[n], g2[n]) for n in g0), "of", len(g0))
print("loss", l0.item(), l1.item(), "equal bits", torch.equal(l0, l1))
worst = max(((g0[n]-g1[n]).abs().max().item() / (g0[n].abs().max().item() + 1e-12), n) for n in g0)
exact = sum(torch.equal(g0[n], g1[n]) for n in g0)
print("grads:", len(g0), "params;", exact, "bit-identical; worst relative max diff", worst)
