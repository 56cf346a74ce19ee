"""Why the paper's FID does not rank real motion first (issue 29): the same pairs, the same
encoder, the FID of each candidate split into its two terms.

FID (spec F.6) compares a pair's transition codes (30 frames) with a reference set made of the
codes on both sides of the transition (the reference clip's last n frames and the target's
first n, n ≤ 60). Its mean term ‖μ_gen − μ_ref‖² measures how close the transition's mean code
comes to the *mixture* of the two sides, whatever the motion looks like. Beside the methods the
study scores real frames:

- ``target_opening``: the target's own first frames, real and inside the reference set;
- ``reference_sample``: as many frames drawn at random from the reference set itself (real,
  inside the set, from both sides): the score of real motion at this sample size;
- on the zoo, ``real_transition``: the generator's exact walk→run (etc.) transition, real
  motion no method saw, against the same reference set built from the same clips.

On the zoo each candidate is also scored for realism (:mod:`.realism`): how its joints move,
window by window, against the character's takes in other zoo seeds and against its own clips.

``python -m nmb_lightning.evaluate ... fid_study=true`` adds the record ``fid_study`` and its
table to ``metrics.md``.
"""

from __future__ import annotations

import json
from collections import defaultdict

import numpy as np

from ..blending.subjects import character_data, subject_from_raw
from ..metrics import feature_positions
from ..metrics import functional as F
from ..motion import read_clip
from . import realism
from .protocol import Evaluator

REFERENCES = ("nla_euler", "gt")  # scored beside the evaluated method
REAL = ("target_opening", "reference_sample", "real_transition")


def fid_terms(gen: np.ndarray, ref: np.ndarray) -> dict[str, float]:
    """FID and its mean term ‖μ_gen − μ_ref‖² (the rest is the covariance term)."""
    diff = np.asarray(gen, np.float64).mean(0) - np.asarray(ref, np.float64).mean(0)
    return {"fid": F.fid(gen, ref), "mean_term": float(diff @ diff)}


def _scored(
    gen: dict[str, np.ndarray], ref: np.ndarray, rng: np.random.Generator
) -> dict[str, dict[str, float]]:
    w = len(next(iter(gen.values())))
    n = len(ref) // 2  # the reference set is the target's first n codes, then the ref's last n
    gen = {
        **gen,
        "target_opening": ref[: min(w, n)],
        "reference_sample": ref[rng.choice(len(ref), size=min(w, len(ref)), replace=False)],
    }
    return {name: fid_terms(g, ref) for name, g in gen.items()}


Codes = dict[tuple[str, str, str], tuple[np.ndarray, np.ndarray]]  # (method, ref, tgt) ->


Motions = dict[str, tuple[np.ndarray, tuple[int, int]]]  # name -> (positions, transition)


def _candidates(
    ev: Evaluator, ref, tgt, seed: int, method: str, made: Codes | None = None
) -> tuple[dict[str, np.ndarray], np.ndarray, Motions]:
    """The methods' transition codes of one pair and its reference set: taken from ``made``
    (what the evaluation already scored, so nothing is generated twice), else run here; and
    the metric positions of those run here, with their transitions."""
    gen, refs, motions = {}, None, {}
    for m in (method, *REFERENCES):
        key = (m, ref.source, tgt.source)
        if made is not None and key in made:
            gen[m], refs = made[key]
        else:
            rec = ev.run("in_skel", m, ref, tgt, seed=seed)
            gen[m], refs = rec["gen_codes"], rec["ref_codes"]
            motions[m] = (rec["features"], tuple(rec["transition"]))
    return gen, refs, motions


def study_pairs(
    ev: Evaluator,
    pairs: list[tuple[str, str]],
    method: str = "ours_ddim",
    made: Codes | None = None,
) -> list:
    """Per in-skeleton pair: every candidate's FID and mean term against the pair's own
    reference set (the evaluation's, in its FID encoder)."""
    rows = []
    for k, (r, t) in enumerate(pairs):
        seed = ev.cfg.seed + k
        gen, refs, _ = _candidates(ev, ev.subject(r), ev.subject(t), seed, method, made)
        rows.append({"ref": r, "tgt": t, "scores": _scored(gen, refs, np.random.default_rng(seed))})
    return rows


def study_ground_truth(
    ev: Evaluator, method: str = "ours_ddim", realism_seeds: tuple[int, ...] | None = None
) -> tuple[list, tuple[int, ...]]:
    """On the zoo: each ground-truth blend entry's exact transition beside the candidates,
    the pair being the entry's two whole clips; each also scored for realism against the
    character's takes in the zoos of ``realism_seeds`` (default: three seeds not the zoo's own);
    returns the rows and those seeds."""
    from .groundtruth import ground_truth_index

    index_path = ground_truth_index(ev.cache)
    if index_path is None:
        return [], ()
    raw = index_path.parent.parent
    seeds = realism.reference_seeds(raw) if realism_seeds is None else tuple(realism_seeds)
    rows, takes = [], {}
    for k, entry in enumerate(json.loads(index_path.read_text())["entries"]):
        if entry["kind"] != "blend" or entry["overlap"] != ev.cfg.overlap:
            continue
        data = character_data(ev.cache, entry["character"])
        ref = subject_from_raw(raw / entry["ref_clip"], data, raw)
        tgt = subject_from_raw(raw / entry["tgt_clip"], data, raw)
        gen, refs, motions = _candidates(ev, ref, tgt, ev.cfg.seed + k, method)
        width = len(gen["gt"])  # the transition's frames
        o = entry["zones"]["overlap_s"]  # the truth's own transition (its frames, not ref's)
        character = ref.character
        _, truth = character.process(read_clip(raw / entry["gt"]))
        truth = truth.astype(np.float64)
        gen["real_transition"] = ev.codes(ref, truth)[o : o + width]
        names = data.names
        motions["real_transition"] = (truth, (o, o + width))
        motions = {c: (feature_positions(f, names), span) for c, (f, span) in motions.items()}
        scored = _scored(gen, refs, np.random.default_rng(k))
        if entry["character"] not in takes:
            takes[entry["character"]] = realism.zoo_reference(raw, character, names, seeds)
        held_out = takes[entry["character"]]
        own_clips = list(ev.character(entry["character"]).clips.values())
        for reference, key in ((held_out, "realism"), (own_clips, "realism_clips")):
            for name, value in realism.scores(motions, reference).items():
                scored[name][key] = value
        rows.append(
            {
                "ref": entry["ref_clip"],
                "tgt": entry["tgt_clip"],
                "gt": entry["gt"],
                "scores": scored,
            }
        )
    return rows, seeds


def fid_study(
    ev: Evaluator,
    pairs: list[tuple[str, str]],
    method: str = "ours_ddim",
    made: Codes | None = None,
    realism_seeds: tuple[int, ...] | None = None,
) -> dict:
    """The record: per-row scores and, per block, each candidate's means over its rows;
    ``made``: the codes the evaluation kept (``evaluate_pairs(codes=)``)."""
    blocks = {"pairs": study_pairs(ev, pairs, method, made)}
    zoo, seeds = study_ground_truth(ev, method, realism_seeds)
    if zoo:
        blocks["zoo_ground_truth"] = zoo
    return {
        "method": method,
        "realism": {"window": realism.WINDOW, "reference_seeds": list(seeds)},
        **{name: {"rows": rows, "summary": _summary(rows)} for name, rows in blocks.items()},
    }


SCORES = ("fid", "realism", "realism_clips")  # ranked per row, lowest first


def _summary(rows: list[dict]) -> dict[str, dict[str, float]]:
    """Per candidate: each score's mean over the rows that have it, its mean rank among the
    row's candidates (1 = lowest) and the rows it ranks first in (FID's as ``rank``,
    ``first``; the realism scores' as ``<score>_rank``, ``<score>_first``)."""
    vals: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    ranks: dict[str, dict[str, list[int]]] = defaultdict(lambda: defaultdict(list))
    for row in rows:
        for score in SCORES:
            have = [c for c, v in row["scores"].items() if score in v]
            order = sorted(have, key=lambda c: row["scores"][c][score])
            for c in have:
                ranks[c][score].append(order.index(c) + 1)
        for c, v in row["scores"].items():
            for key, x in v.items():
                vals[c][key].append(x)
    out = {}
    for c, v in vals.items():
        out[c] = {
            "fid": float(np.mean(v["fid"])),
            "mean_term": float(np.mean(v["mean_term"])),
            "mean_term_share": float(np.mean(v["mean_term"]) / np.mean(v["fid"])),
            "rank": float(np.mean(ranks[c]["fid"])),
            "first": int(sum(r == 1 for r in ranks[c]["fid"])),
            "n": len(v["fid"]),
        }
        for score in SCORES[1:]:
            if v.get(score):
                out[c][score] = float(np.mean(v[score]))
                out[c][f"{score}_rank"] = float(np.mean(ranks[c][score]))
                out[c][f"{score}_first"] = int(sum(r == 1 for r in ranks[c][score]))
    return out


LABELS = {
    "ours_ddim": "ours (the evaluated model)",
    "nla_euler": "NLA crossfade",
    "gt": "hard cut (the protocol's gt row: the target's real opening)",
    "target_opening": "real: the target's first frames, from the reference set itself",
    "reference_sample": "real: frames drawn at random from the reference set itself",
    "real_transition": "real: the zoo generator's exact transition",
}


def _md(title: str, header: list[str], rows: list[str]) -> list[str]:
    """A titled markdown table's lines (``rows`` already joined), a blank line after it."""
    return [title, "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header), *rows, ""]


def table(study: dict) -> str:
    """The study's tables (one per block, candidates by mean FID; on the zoo also their
    realism, by its mean)."""
    out = []
    for name in ("pairs", "zoo_ground_truth"):
        if name not in study:
            continue
        summ = study[name]["summary"]
        n = max(v["n"] for v in summ.values())
        title = (
            f"FID study, {n} in-skeleton pairs (the evaluation's)"
            if name == "pairs"
            else f"FID study, {n} zoo ground-truth blends (their two whole clips)"
        )
        out += _md(
            title + ":",
            [
                "candidate",
                "FID ↓",
                "mean term ‖μ_gen − μ_ref‖²",
                "its share of FID",
                "mean rank (1 = lowest FID)",
                "rows ranked first",
            ],
            [
                f"| {LABELS.get(c, c)} | {v['fid']:.2f} | {v['mean_term']:.2f} | "
                f"{100 * v['mean_term_share']:.0f} % | {v['rank']:.1f} | {v['first']}/{v['n']} |"
                for c, v in sorted(summ.items(), key=lambda cv: cv[1]["fid"])
            ],
        )
        scored = {c: v for c, v in summ.items() if "realism" in v}
        window = study.get("realism", {}).get("window", realism.WINDOW)  # the record's own
        if scored:
            out += _md(
                f"Realism, the same {n} blends (windows of {window} frames; lower is "
                "closer to real motion; `docs/manual/evaluation.md`):",
                [
                    "candidate",
                    "realism against other takes ↓",
                    "mean rank",
                    "rows ranked first",
                    "against the character's own clips ↓",
                    "mean rank",
                    "rows ranked first",
                ],
                [
                    f"| {LABELS.get(c, c)} | {v['realism']:.3f} | {v['realism_rank']:.1f} | "
                    f"{v['realism_first']}/{v['n']} | "
                    f"{v.get('realism_clips', float('nan')):.3f} | "
                    f"{v.get('realism_clips_rank', float('nan')):.1f} | "
                    f"{v.get('realism_clips_first', 0)}/{v['n']} |"
                    for c, v in sorted(scored.items(), key=lambda cv: cv[1]["realism"])
                ],
            )
    return "\n".join(out).rstrip()
