"""Training loss (spec D.2): masked MSE in normalised space + λ_rot × geodesic rotation loss."""

from __future__ import annotations

import roma
import torch

ROT = slice(3, 9)


def _valid(frame_mask: torch.Tensor, joint_mask: torch.Tensor) -> torch.Tensor:
    """(B, T, J) float validity and the per-sample count length · n_joints."""
    valid = (frame_mask[:, :, None] & joint_mask[:, None, :]).to(torch.float32)
    return valid, valid.sum(dim=(1, 2)).clamp(min=1.0)


def masked_mse(
    x0: torch.Tensor, x0_hat: torch.Tensor, frame_mask: torch.Tensor, joint_mask: torch.Tensor
) -> torch.Tensor:
    """Per-sample Σ (x0 − x̂0)² / (length · n_joints · F) over valid frames and joints. (B,)"""
    valid, count = _valid(frame_mask, joint_mask)
    err = ((x0 - x0_hat) ** 2).sum(-1) * valid
    return err.sum(dim=(1, 2)) / (count * x0.shape[-1])


def temporal_difference_mse(
    x0: torch.Tensor, x0_hat: torch.Tensor, frame_mask: torch.Tensor, joint_mask: torch.Tensor
) -> torch.Tensor:
    """Per-sample masked MSE of the frame-to-frame differences of x̂0 against x0's: penalises
    jitter that the per-frame L2 averages away. (B,)"""
    pair = frame_mask[:, 1:] & frame_mask[:, :-1]
    d, d_hat = x0[:, 1:] - x0[:, :-1], x0_hat[:, 1:] - x0_hat[:, :-1]
    return masked_mse(d, d_hat, pair, joint_mask)


def sixd_to_rotmat(d6: torch.Tensor) -> torch.Tensor:
    """6D [col0, col1] (..., 6) -> (..., 3, 3) by Gram–Schmidt (roma), NaN-safe as the
    reference's 'safe' variant (nan_to_num, +1e-8)."""
    d6 = torch.nan_to_num(d6) + 1e-8
    # epsilon clamps the norms: a zero or parallel pair (which +1e-8 alone does not fix, the
    # two vectors then being parallel) stays finite instead of NaN
    return roma.special_gramschmidt(
        d6.reshape(*d6.shape[:-1], 2, 3).transpose(-1, -2), epsilon=1e-8
    )


def geodesic_loss(
    rot: torch.Tensor, rot_hat: torch.Tensor, frame_mask: torch.Tensor, joint_mask: torch.Tensor
) -> torch.Tensor:
    """Per-sample mean angle (rad) between de-normalised 6D rotations (B, T, J, 6). (B,)"""
    valid, count = _valid(frame_mask, joint_mask)
    # Padding holds zeros, whose Gram–Schmidt is undefined: put the identity there so neither
    # the loss nor its gradient sees a NaN.
    ident = rot.new_tensor([1.0, 0.0, 0.0, 0.0, 1.0, 0.0])
    keep = valid[..., None] > 0
    r = sixd_to_rotmat(torch.where(keep, rot, ident))
    r_hat = sixd_to_rotmat(torch.where(keep, rot_hat, ident))
    cos = ((r_hat.transpose(-1, -2) @ r).diagonal(dim1=-2, dim2=-1).sum(-1) - 1) / 2
    theta = torch.acos(cos.clamp(-1 + 1e-6, 1 - 1e-6))
    return (theta * valid).sum(dim=(1, 2)) / count


def diffusion_loss(
    x0: torch.Tensor,
    x0_hat: torch.Tensor,
    mean: torch.Tensor,
    std: torch.Tensor,
    frame_mask: torch.Tensor,
    joint_mask: torch.Tensor,
    lambda_rot: float = 1.0,
    eps: float = 1e-6,
    lambda_vel: float = 0.0,
) -> dict[str, torch.Tensor]:
    """``loss``, ``loss_simple``, ``loss_rot`` (and ``loss_vel`` when ``lambda_vel`` > 0), batch
    means. x0, x̂0: (B, T, J, 13) normalised; mean, std: (B, J, 13)."""
    simple = masked_mse(x0, x0_hat, frame_mask, joint_mask)
    out = {"loss_simple": simple.mean()}
    if lambda_rot:
        scale, shift = (std + eps)[:, None, :, ROT], mean[:, None, :, ROT]
        rot = geodesic_loss(
            x0[..., ROT] * scale + shift, x0_hat[..., ROT] * scale + shift, frame_mask, joint_mask
        )
        out["loss_rot"] = rot.mean()
        out["loss"] = out["loss_simple"] + lambda_rot * out["loss_rot"]
    else:
        out["loss_rot"] = torch.zeros((), device=x0.device)
        out["loss"] = out["loss_simple"]
    if lambda_vel:
        out["loss_vel"] = temporal_difference_mse(x0, x0_hat, frame_mask, joint_mask).mean()
        out["loss"] = out["loss"] + lambda_vel * out["loss_vel"]
    return out
