"""Semantic encoder (spec C.7), stochastic decoder (C.8), and the autoencoder that pairs them.

Tensors are (B, T, J, 13) for motion; ``cond`` is the batch's skeleton conditions
(:class:`~nmb_lightning.data.collate.Conditions`, from ``MotionBatch.condition()``).
"""

from __future__ import annotations

import torch
from torch import nn

from ..data.collate import Conditions
from ..diffusion.schedule import NoiseSchedule
from .attention import RelationTables
from .dropout import FastDropout
from .embedding import EnrichmentBlock, sinusoidal
from .layers import STTLayer

ABLATION_SLOTS = {
    "none": list(range(13)),
    "wo_rot": [0, 1, 2, 9, 10, 11, 12],  # without the 6D rotation slots 3:9
    "wo_vel": [0, 1, 2, 3, 4, 5, 6, 7, 8, 12],  # without the velocity slots 9:12
    # the released code's semantic_feat_mode rots / vel: only that group (it zeroes the other
    # slots; a Linear's weights on always-zero inputs learn nothing, so reading fewer is alike)
    "only_rot": [3, 4, 5, 6, 7, 8],
    "only_vel": [9, 10, 11],
}


def ablation_slots(name: str) -> list[int]:
    try:
        return ABLATION_SLOTS[name]
    except KeyError:
        raise ValueError(
            f"unknown feature ablation {name!r} (choose {', '.join(ABLATION_SLOTS)})"
        ) from None


def run_layer(layer: nn.Module, checkpoint: bool, *args) -> torch.Tensor:
    """One layer, with activation checkpointing while training when asked: its activations
    are recomputed in the backward pass instead of kept (less memory, ~1/3 more compute)."""
    if checkpoint and torch.is_grad_enabled() and layer.training:
        from torch.utils.checkpoint import checkpoint as ckpt

        return ckpt(layer, *args, use_reentrant=False)
    return layer(*args)


def _layers(
    n: int, shared_tables: bool, d: int, heads: int, n_codes: int = 6, **kw
) -> nn.ModuleList:
    tables = RelationTables(d, heads, n_codes, n_codes) if shared_tables else None
    return nn.ModuleList(STTLayer(d, heads, tables=tables, n_codes=n_codes, **kw) for _ in range(n))


POOLS = ("mean", "virtual")
ENCODER_POSITIONS = ("crop", "local")
# Relation codes of the virtual-joint encoder (spec B.2/B.3): one code past the skeleton's
# for real↔virtual pairs, the next for virtual↔virtual, in both the distance and relation maps.
REAL_VIRTUAL, VIRTUAL_VIRTUAL = 6, 7


def with_virtual_joints(
    h: torch.Tensor, tokens: torch.Tensor, cond: Conditions
) -> tuple[torch.Tensor, Conditions]:
    """Append learned tokens (V, d) as extra joints of every frame, with their masks and codes.

    As the released code does, the joints' own diagonal codes become 0 (so an end effector's
    relation code 5 is not seen by this encoder) and pairs involving padding get code 0.
    """
    b, n_t, j, d = h.shape
    v = tokens.shape[0]
    h = torch.cat([h, tokens.to(h.dtype)[None, None].expand(b, n_t, v, d)], dim=2)
    mask = torch.cat([cond.joint_mask, cond.joint_mask.new_ones(b, v)], dim=1)
    pair_ok = mask[:, :, None] & mask[:, None, :]
    eye = torch.eye(j + v, dtype=torch.bool, device=h.device)

    def extend(codes: torch.Tensor) -> torch.Tensor:
        out = codes.new_full((b, j + v, j + v), VIRTUAL_VIRTUAL)
        out[:, :j, :j] = codes
        out[:, :j, j:] = REAL_VIRTUAL
        out[:, j:, :j] = REAL_VIRTUAL
        return out.masked_fill(eye | ~pair_ok, 0)

    # a new batch shape: none of the caller's shared masks apply
    return h, cond.replace(
        joint_mask=mask, distances=extend(cond.distances), relations=extend(cond.relations)
    )


class SemanticEncoder(nn.Module):
    """Enrichment + L STT layers + pooling over joints + projection head: one d-dim code per
    frame, the rest-pose token included (B, T+1, d).

    ``pool``: ``mean`` (the paper's model: masked mean over real joints) or ``virtual`` (the
    released code's default: ``virtual_joints`` learned tokens join spatial attention and the
    head reads their concatenation). ``positions``: ``crop`` (as the reference: the clip's
    crop offset, as in the decoder) or ``local`` (frames 1..T whatever the crop).
    """

    def __init__(
        self,
        name_dim: int,
        d: int = 128,
        layers: int = 4,
        heads: int = 4,
        ffn: int = 1024,
        dropout: float = 0.1,
        head_depth: int = 2,
        slots: list[int] | None = None,
        bias_form: str = "key_i",
        shared_tables: bool = False,
        checkpointing: bool = False,
        pool: str = "mean",
        virtual_joints: int = 5,
        positions: str = "crop",
        recompute_ffn: bool = False,
    ):
        super().__init__()
        if pool not in POOLS:
            raise ValueError(f"pool must be one of {', '.join(POOLS)}, got {pool!r}")
        if positions not in ENCODER_POSITIONS:
            raise ValueError(
                f"encoder positions must be one of {', '.join(ENCODER_POSITIONS)}, "
                f"got {positions!r}"
            )
        if pool == "virtual" and virtual_joints < 1:
            raise ValueError(f"pool=virtual needs virtual_joints >= 1, got {virtual_joints}")
        self.checkpointing, self.positions = checkpointing, positions
        self.embed = EnrichmentBlock(d, name_dim, slots=slots)
        self.virtual = None
        if pool == "virtual":
            self.virtual = nn.Parameter(torch.empty(virtual_joints, d))
            with torch.no_grad():  # orthogonal × 0.02, as released: diverse tokens at the start
                nn.init.orthogonal_(self.virtual).mul_(0.02)
        self.layers = _layers(
            layers,
            shared_tables,
            d,
            heads,
            ffn=ffn,
            dropout=dropout,
            bias_form=bias_form,
            n_codes=8 if self.virtual is not None else 6,
            recompute_ffn=recompute_ffn,
        )
        in_d = d * (virtual_joints if self.virtual is not None else 1)
        dims = [in_d] + [(in_d + d) // 2] * (head_depth - 1) + [d]
        head: list[nn.Module] = []
        for k in range(head_depth):
            head.append(nn.Linear(dims[k], dims[k + 1]))
            if k < head_depth - 1:
                head += [nn.GELU(), FastDropout(dropout)]
        self.head = nn.Sequential(*head)

    def forward(self, x0: torch.Tensor, cond: Conditions) -> torch.Tensor:
        crop = cond.crop_start if self.positions == "crop" else torch.zeros_like(cond.crop_start)
        h = self.embed(x0, cond.rest, cond.names, crop)
        if self.virtual is not None:
            h, cond = with_virtual_joints(h, self.virtual, cond)
        for layer in self.layers:
            h = run_layer(layer, self.checkpointing, h, cond)
        if self.virtual is not None:
            pooled = h[:, :, -self.virtual.shape[0] :].flatten(2)
        else:
            w = cond.joint_mask.to(h.dtype)[:, None, :, None]
            pooled = (h * w).sum(2) / w.sum(2).clamp(min=1.0)
        return self.head(pooled)


class StochasticDecoder(nn.Module):
    """Enrichment on x_t + L decoder layers (timestep embedding, optional semantic modulation)
    + root/joint output heads → x̂0 (B, T, J, 13)."""

    def __init__(
        self,
        name_dim: int,
        d: int = 128,
        layers: int = 4,
        heads: int = 4,
        ffn: int = 1024,
        dropout: float = 0.1,
        modulation: str | None = "inside",
        slots: list[int] | None = None,
        bias_form: str = "key_i",
        shared_tables: bool = False,
        n_features: int = 13,
        checkpointing: bool = False,
        recompute_ffn: bool = False,
    ):
        super().__init__()
        self.d = d
        self.checkpointing = checkpointing
        self.embed = EnrichmentBlock(d, name_dim, slots=slots)
        self.layers = _layers(
            layers,
            shared_tables,
            d,
            heads,
            ffn=ffn,
            dropout=dropout,
            timestep=True,
            modulation=modulation,
            bias_form=bias_form,
            recompute_ffn=recompute_ffn,
        )
        self.root_head = nn.Linear(d, n_features)
        self.joint_head = nn.Linear(d, n_features)
        self.modulated = modulation is not None

    def forward(
        self, x_t: torch.Tensor, t: torch.Tensor, cond: Conditions, z: torch.Tensor | None = None
    ) -> torch.Tensor:
        if self.modulated and z is None:
            raise ValueError("this decoder is conditioned: pass the semantic codes z")
        h = self.embed(x_t, cond.rest, cond.names, cond.crop_start)
        temb = sinusoidal(t, self.d)
        for layer in self.layers:
            h = run_layer(layer, self.checkpointing, h, cond, temb, z)
        h = h[:, 1:]  # drop the rest-pose token
        return torch.cat([self.root_head(h[:, :, :1]), self.joint_head(h[:, :, 1:])], dim=2)


PARAMETERIZATIONS = ("x0", "v")


class MotionAutoencoder(nn.Module):
    """NMB: semantic encoder + stochastic decoder. With ``encoder=None`` it is the AnyTop
    baseline (an unconditioned decoder from the same blocks).

    ``parameterization`` is what the decoder's raw output F means; the forward always returns
    x̂0. ``x0`` (the paper): x̂0 = F. ``v``: x̂0 = √ᾱ_t·x_t − √(1−ᾱ_t)·F, i.e. F predicts
    v = √ᾱ_t·ε − √(1−ᾱ_t)·x0 (EDM's preconditioning with σ_data = 1 on z-scored features).
    At small t the skip term carries x_t itself, so x̂0 is near-exact by construction: the
    x̂0 error that DDIM inversion's first step multiplies by 1/√(1−ᾱ_0) ≈ 40 shrinks by the
    same factor (spec E.2; issue 26).
    """

    def __init__(
        self,
        decoder: StochasticDecoder,
        encoder: SemanticEncoder | None = None,
        parameterization: str = "x0",
        diffusion_steps: int = 100,
    ):
        super().__init__()
        if (encoder is None) == decoder.modulated:
            raise ValueError("a modulated decoder needs an encoder and an unmodulated one none")
        if parameterization not in PARAMETERIZATIONS:
            raise ValueError(f"unknown parameterization {parameterization!r} (choose x0 or v)")
        self.encoder, self.decoder = encoder, decoder
        self.parameterization = parameterization
        abar = NoiseSchedule.cosine(diffusion_steps).alphas_cumprod
        # not persistent: derived from the schedule, and older checkpoints have no such keys
        self.register_buffer("sqrt_abar", torch.tensor(abar**0.5, dtype=torch.float32), False)
        self.register_buffer(
            "sqrt_one_minus_abar", torch.tensor((1 - abar) ** 0.5, dtype=torch.float32), False
        )

    def encode(self, x0: torch.Tensor, cond: Conditions) -> torch.Tensor | None:
        return None if self.encoder is None else self.encoder(x0, cond)

    def forward(
        self, x_t: torch.Tensor, t: torch.Tensor, cond: Conditions, z: torch.Tensor | None = None
    ) -> torch.Tensor:
        out = self.decoder(x_t, t, cond, z)
        if self.parameterization == "x0":
            return out
        shape = (-1,) + (1,) * (x_t.dim() - 1)
        skip = self.sqrt_abar[t].reshape(shape).to(x_t.dtype)
        scale = self.sqrt_one_minus_abar[t].reshape(shape).to(x_t.dtype)
        return skip * x_t - scale * out


def build_model(
    name_dim: int,
    kind: str = "nmb",
    d: int = 128,
    layers: int = 4,
    heads: int = 4,
    ffn: int = 1024,
    dropout: float = 0.1,
    modulation: str = "inside",
    head_depth: int = 2,
    ablation: str = "none",
    ablation_target: str = "encoder",
    bias_form: str = "key_i",
    shared_tables: bool | None = None,
    checkpointing: bool = False,
    pool: str = "mean",
    virtual_joints: int = 5,
    encoder_positions: str = "crop",
    recompute_ffn: bool = False,
    parameterization: str = "x0",
    diffusion_steps: int = 100,
) -> MotionAutoencoder:
    """The model from plain config values (Hydra calls this).

    kind: ``nmb`` or ``anytop``. ablation: ``none``/``wo_rot``/``wo_vel`` removes feature slots
    from the encoder's input (``ablation_target="both"``: from the decoder's input too).
    shared_tables: relation tables shared by all layers (AnyTop) or per layer (NMB, default).
    checkpointing: recompute each layer's activations in the backward pass (memory for time).
    recompute_ffn: recompute only the FFN's wide hidden layer there (CPU training; bit-identical
    gradients, one more matmul per layer).
    pool / virtual_joints / encoder_positions: see :class:`SemanticEncoder`.
    parameterization / diffusion_steps: see :class:`MotionAutoencoder`.
    """
    if kind not in ("nmb", "anytop"):
        raise ValueError(f"unknown model kind {kind!r} (choose nmb or anytop)")
    if ablation_target not in ("encoder", "both"):
        raise ValueError(f"ablation_target must be 'encoder' or 'both', got {ablation_target!r}")
    slots = ablation_slots(ablation)
    shared = (kind == "anytop") if shared_tables is None else shared_tables
    common = dict(
        d=d,
        layers=layers,
        heads=heads,
        ffn=ffn,
        dropout=dropout,
        bias_form=bias_form,
        shared_tables=shared,
        checkpointing=checkpointing,
        recompute_ffn=recompute_ffn,
    )
    dec_slots = slots if ablation_target == "both" else None
    decoder = StochasticDecoder(
        name_dim, modulation=None if kind == "anytop" else modulation, slots=dec_slots, **common
    )
    encoder = None
    if kind == "nmb":
        encoder = SemanticEncoder(
            name_dim,
            head_depth=head_depth,
            slots=slots,
            pool=pool,
            virtual_joints=virtual_joints,
            positions=encoder_positions,
            **common,
        )
    return MotionAutoencoder(decoder, encoder, parameterization, diffusion_steps)
