"""The paper's evaluation protocol (spec F): run each method on each benchmark pair, score
the transition with the four metrics, aggregate as the paper reports them."""

from __future__ import annotations

import time
from collections import defaultdict
from dataclasses import dataclass, field

import numpy as np

from ..blending.engine import BlendEngine
from ..blending.export import features_to_motion
from ..blending.schedules import Schedule
from ..blending.subjects import CharacterConditions, Subject, cached_subject, character_data
from ..blending.timeline import Timeline
from ..data.cache import MotionCache
from ..metrics import FID, IntraDivDiff, JerkRatio, Proximity, flatten_positions
from ..metrics import functional as F
from ..motion import positions_from_features
from ..motion.reconstruct import positions_of
from .baselines import crossfade
from .m2m import CorrespondenceError, transfer

SETTINGS = ("in_skel", "cross", "retarget")
# "gt": the target's own first transition-length frames, scored by the same code — what a
# real motion scores on these pairs (a reference row, not a method)
METHODS = {
    "in_skel": ("ours_ddim", "anytop", "nla_euler", "nla_quaternion", "gt"),
    "cross": ("ours_ddim", "ours_ddpm"),
    "retarget": ("ours_ddpm", "m2m"),
}
MIN_GT = 20  # GT clips must be longer than this (F.2)
STRIP_FILE = "blend_strip.npz"  # an evaluation's first NMB output frames, drawn by reports


@dataclass
class EvalConfig:
    steps: int = 100
    overlap: int = 30
    schedule: Schedule = field(default_factory=Schedule)
    repetitions: int = 5  # stochastic settings (cross, retarget); in_skel DDIM runs once
    pool_cap: int = 30
    fid_window: float = 2.0
    seed: int = 0
    reconstruction: str = "hybrid"
    metric_source: str = "export"  # export: the BVH as written (F.2) | features: before export

    def __post_init__(self) -> None:
        if self.metric_source not in ("export", "features"):
            raise ValueError(
                f"metric_source must be export or features, got {self.metric_source!r}"
            )


@dataclass
class _GroundTruthPool:
    data: CharacterConditions
    clips: dict[str, np.ndarray]  # stem -> metric positions (T, D)
    jerk: float
    intra_div: float


class Evaluator:
    """Scores methods on pairs. ``engine`` is the NMB model; ``anytop`` an optional
    unconditioned model for the AnyTop baseline; ``fid_engine`` the model whose encoder
    defines FID's space (default: ``engine``'s, as the paper; one fixed encoder makes the FIDs
    of different models comparable)."""

    def __init__(
        self,
        engine: BlendEngine,
        cache: MotionCache,
        cfg: EvalConfig,
        anytop: BlendEngine | None = None,
        fid_engine: BlendEngine | None = None,
    ):
        if not engine.semantic:
            raise ValueError(
                "evaluation needs the NMB checkpoint (its encoder defines FID); "
                "pass an AnyTop checkpoint as the anytop baseline instead"
            )
        if fid_engine is not None and not fid_engine.semantic:
            raise ValueError("fid_ckpt must be an NMB checkpoint: its encoder defines FID")
        self.engine, self.cache, self.cfg, self.anytop = engine, cache, cfg, anytop
        self.fid_engine = fid_engine or engine
        self._chars: dict[str, _GroundTruthPool] = {}
        self._sources: dict[str, list[str]] = defaultdict(list)
        # input clips' codes, shared by methods: (own encoder?, source) -> (T, d)
        self._codes: dict[tuple[bool, str], np.ndarray] = {}

    # --- ground truth ------------------------------------------------------------------------
    def character(self, name: str) -> _GroundTruthPool:
        if name not in self._chars:
            data = character_data(self.cache, name)
            names = data.record.joint_names
            clips = {
                c.stem: flatten_positions(
                    positions_from_features(self.cache.load_clip(name, c.stem).astype(np.float64)),
                    names,
                )
                for c in data.record.clips
                if c.n_frames > MIN_GT
            }
            rng = np.random.default_rng(self.cfg.seed)
            jerks = [F.jerk(x) for x in clips.values()]
            self._chars[name] = _GroundTruthPool(
                data,
                clips,
                float(np.nanmean(jerks)) if jerks else float("nan"),
                F.gt_intra_div(list(clips.values()), rng),
            )
        return self._chars[name]

    def pool(self, name: str) -> list[np.ndarray]:
        """At most ``pool_cap`` clips of a character: the pairs' sources first (F.2)."""
        ch = self.character(name)
        order = list(dict.fromkeys(self._sources[name] + sorted(ch.clips)))
        return [ch.clips[s] for s in order if s in ch.clips][: self.cfg.pool_cap]

    def subject(self, spec: str) -> Subject:
        char, stem = spec.split("/", 1)
        return cached_subject(self.cache, char, stem, data=self.character(char).data, source=spec)

    # --- one pair ----------------------------------------------------------------------------
    @property
    def common_fid(self) -> bool:
        """FID in another model's encoder: the evaluated model's own-encoder FID is kept beside."""
        return self.fid_engine is not self.engine

    def codes(
        self, subject: Subject, features: np.ndarray | None = None, own: bool = False
    ) -> np.ndarray:
        """Per-frame semantic codes (T, d) of a clip, the rest-pose slot dropped (F.6), in the
        FID encoder (``own``: the evaluated model's). An input clip's codes are computed once,
        whichever methods score it."""
        engine = self.engine if own else self.fid_engine
        key = (own, subject.source)
        if features is None and key in self._codes:
            return self._codes[key]
        b = engine.batch([subject.sample(features)])
        z = engine.encode(b)[0, 1:].double().cpu().numpy()
        if features is None:
            self._codes[key] = z
        return z

    def _fid_codes(
        self,
        setting: str,
        ref: Subject,
        tgt: Subject,
        tl: Timeline,
        outputs: list[np.ndarray],
        own: bool,
    ) -> tuple[np.ndarray, np.ndarray]:
        """(generated, reference) codes of one pair: the transition windows of the outputs
        against the real motion they should resemble."""
        s, e = tl.transition if setting != "retarget" else (0, tl.n_out)
        gen = np.concatenate([self.codes(ref, f, own)[s:e] for f in outputs])
        if setting == "retarget":
            return gen, self.codes(tgt, own=own)
        n = int(min(self.cfg.fid_window * self.cfg.overlap, s, tgt.n_frames))
        return gen, np.concatenate(
            [self.codes(tgt, own=own)[:n], self.codes(ref, own=own)[s - n : s]]
        )

    def run(self, setting: str, method: str, ref: Subject, tgt: Subject, seed: int) -> dict:
        """Generate and score one pair; returns the per-pair record."""
        cfg = self.cfg
        t0 = time.perf_counter()
        tl = Timeline(ref.n_frames, tgt.n_frames, cfg.overlap, setting)  # settings are modes
        alpha = tl.alpha(cfg.schedule)
        names = ref.character.record.joint_names
        outputs: list[tuple[np.ndarray, np.ndarray]] = []  # (metric positions, features)
        first = None  # the model's first sample, (T, J, 3) positions
        s, e = tl.transition if setting != "retarget" else (0, tl.n_out)
        if method == "gt":
            if setting != "in_skel":
                raise ValueError("the gt reference row exists for the in_skel setting only")
            # a hard cut at the transition's start: its window is the target's real opening,
            # with real motion on both sides for the encoder's temporal window
            feats = np.concatenate([ref.features[:s], tgt.features[: tl.n_out - s]])
            outputs.append((flatten_positions(positions_from_features(feats), names), feats))
        elif method == "m2m":
            if setting != "retarget":
                raise ValueError("m2m is a retargeting baseline: it runs in the retarget setting")
            feats = transfer(
                self.cache,
                ref.character,
                tgt.features,
                tgt.character,
                seed=seed,
                device=self.engine.device,
            )
            ex = features_to_motion(
                feats, ref.character, frame_time=tgt.frame_time, mode=cfg.reconstruction
            )
            first = positions_of(ex.motion)
            outputs.append((flatten_positions(first, names), feats))
        elif method.startswith("nla_"):
            _, pos, feats = crossfade(ref, tgt, tl, alpha, method.split("_", 1)[1])
            outputs.append((flatten_positions(pos, names), feats))
        else:
            engine = self.anytop if method == "anytop" else self.engine
            if engine is None:
                raise ValueError("the anytop baseline needs anytop_ckpt=<AnyTop checkpoint>")
            sampler = "ddpm" if method.endswith("ddpm") else "ddim"
            reps = 1 if (setting == "in_skel" and sampler == "ddim") else cfg.repetitions
            res = engine.blend(
                ref,
                tgt,
                overlap=cfg.overlap,
                schedule=cfg.schedule,
                mode=tl.mode,
                sampler=sampler,
                steps=cfg.steps,
                repetitions=reps,
                seed=seed,
            )
            for k in range(len(res.features)):
                if cfg.metric_source == "features":
                    pos = positions_from_features(res.features[k])
                else:
                    ex = features_to_motion(
                        res.features[k],
                        ref.character,
                        frame_time=ref.frame_time,
                        mode=cfg.reconstruction,
                    )
                    pos = positions_of(ex.motion)
                if k == 0:
                    first = pos  # (T, J, 3): what a report draws of this pair
                outputs.append((flatten_positions(pos, names), res.features[k]))
        feats = [f for _, f in outputs]
        gen_codes, ref_codes = self._fid_codes(setting, ref, tgt, tl, feats, own=False)
        rec = {
            "setting": setting,
            "method": method,
            "ref": ref.source,
            "tgt": tgt.source,
            "character": ref.character.name,
            "transition": [s, e],
            "samples": [o[0][s:e] for o in outputs],
            "gen_codes": gen_codes,
            "ref_codes": ref_codes,
            "seconds": time.perf_counter() - t0,
        }
        if first is not None:
            rec["positions"] = first
        if self.common_fid:
            rec["gen_codes_own"], rec["ref_codes_own"] = self._fid_codes(
                setting, ref, tgt, tl, feats, own=True
            )
        return rec


def evaluate_pairs(
    ev: Evaluator, setting: str, method: str, pairs: list[tuple[str, str]], progress=None
) -> dict:
    """Every pair through one method; the paper's aggregation plus per-character means."""
    for r, t in pairs:
        for spec in (r, t):
            ev._sources[spec.split("/")[0]].append(spec.split("/", 1)[1])
    metrics = {
        "fid": FID(),
        "proximity": Proximity(),
        "jerk_ratio": JerkRatio(),
        "intra_div_diff": IntraDivDiff(),
    }
    if ev.common_fid:  # the evaluated model's own encoder, beside the common one
        metrics["fid_own"] = FID()
    per_char: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    seconds = []
    strip = None
    skipped: list[dict] = []
    for k, (r, t) in enumerate(pairs):
        ref, tgt = ev.subject(r), ev.subject(t)
        try:
            rec = ev.run(setting, method, ref, tgt, seed=ev.cfg.seed + k)
        except CorrespondenceError as exc:  # M2M: a pair it cannot serve, listed, not guessed
            skipped.append({"ref": r, "tgt": t, "why": str(exc)})
            continue
        seconds.append(rec["seconds"])
        ch = ev.character(rec["character"])
        metrics["fid"].update(rec["gen_codes"], rec["ref_codes"])
        if "fid_own" in metrics:
            metrics["fid_own"].update(rec["gen_codes_own"], rec["ref_codes_own"])
        char_vals = per_char[rec["character"]]
        char_vals["fid"].append(metrics["fid"].last())
        pool = ev.pool(rec["character"])
        for j, x in enumerate(rec["samples"]):
            metrics["proximity"].update(x, pool)
            metrics["jerk_ratio"].update(x, ch.jerk)
            metrics["intra_div_diff"].update(x, ch.intra_div, seed=ev.cfg.seed + 1000 * k + j)
            if j == 0:  # the breakdown scores each pair by its first sample
                for key in ("proximity", "jerk_ratio"):
                    char_vals[key].append(metrics[key].last())
        if k == 0 and "positions" in rec:  # the first pair's frames, for reports to draw
            strip = {
                "positions": rec["positions"],
                "parents": ch.data.parents,
                "transition": np.asarray(rec["transition"]),
                "pair": np.asarray([r, t]),
            }
        if progress:
            progress(setting, method, k + 1, len(pairs), rec)
    summary = {n: {k: float(v) for k, v in m.compute().items()} for n, m in metrics.items()}
    chars = {c: {k: float(np.nanmean(v)) for k, v in d.items()} for c, d in per_char.items()}
    out = {
        "setting": setting,
        "method": method,
        "pairs": len(pairs) - len(skipped),
        "metrics": summary,
        "per_character": chars,
        "median_seconds_per_pair": float(np.median(seconds)) if seconds else float("nan"),
    }
    if skipped:
        out["skipped"] = skipped
    if strip is not None:
        out["_strip"] = strip  # not for JSON: evaluate.py saves it beside metrics.json
    return out


def _fmt(m: dict, se: bool = False) -> str:
    spread = m["se"] if se else m["std"]
    return f"{m['mean']:.3f} ± {spread:.3f}" if np.isfinite(m["mean"]) else "n/a"


def _quartiles(m: dict) -> str:
    if "q1" not in m or not np.isfinite(m["median"]):
        return "n/a"
    return f"{m['median']:.2f} [{m['q1']:.2f}, {m['q3']:.2f}]"


def format_table(results: list[dict]) -> str:
    """The paper's tables: FID mean ± SE, the others mean ± std (F.6, F.7); the Jerk ratio,
    heavy-tailed, also as median [quartiles]."""
    own = any("fid_own" in r["metrics"] for r in results)
    lines = [
        "| setting | method | pairs | FID ↓ | "
        + ("FID own encoder ↓ | " if own else "")
        + "Proximity ↓ | Jerk ratio ~1 | Jerk ratio median [IQR] | IntraDivDiff ↓ |",
        "|---|---|---|---|" + ("---|" if own else "") + "---|---|---|---|",
    ]
    for r in results:
        m = r["metrics"]
        own_cell = (_fmt(m["fid_own"], True) if "fid_own" in m else "n/a") + " | " if own else ""
        lines.append(
            f"| {r['setting']} | {r['method']} | {r['pairs']} | {_fmt(m['fid'], True)} | "
            f"{own_cell}{_fmt(m['proximity'])} | {_fmt(m['jerk_ratio'])} | "
            f"{_quartiles(m['jerk_ratio'])} | {_fmt(m['intra_div_diff'])} |"
        )
    return "\n".join(lines)


__all__ = ["EvalConfig", "Evaluator", "METHODS", "SETTINGS", "evaluate_pairs", "format_table"]
