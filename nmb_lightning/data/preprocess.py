"""Raw BVH folder → dataset cache: characters in parallel, restartable, bad files reported.

Per character: choose the rest clip (spec G.2), canonicalise every clip slice (A.3–A.6),
extract features (A.2), pool statistics (A.7), derive the skeleton conditions (B), and write it
all atomically with the character's JSON record last. A re-run skips characters whose inputs and
settings hash to the recorded value, so an interrupted run resumes where it stopped.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .. import __version__
from ..motion import (
    HML_AVG_BONELEN,
    BVHError,
    Character,
    FaceJointsError,
    Motion,
    SkeletonMismatchError,
    choose_rest_file,
    read_clip,
    save_bvh,
    split_ranges,
    truebones_characters,
)
from ..motion.canonical import SPLIT_LENGTH, SPLIT_THRESHOLD
from ..motion.features import FOOT_CONTACT_HEIGHT_THRESH, FOOT_CONTACT_VEL_THRESH
from ..utils.fs import atomic_write_text, save_npy
from .cache import (
    CACHE_FORMAT,
    CACHE_VERSION,
    CHARACTER_FILE,
    MANIFEST,
    NAMES_FILE,
    CacheError,
    ClipRecord,
    character_dir,
    clean_names,
    file_index,
    read_character,
    write_character,
)
from .names import make_embedder, read_name_store, write_name_store
from .stats import pooled_stats

SUBSETS = (
    "all",
    "bipeds",
    "quadrupeds",
    "flying",
    "millipeds",
    "snakes",
    "fish",
    "millipeds_snakes",
)
DATASET_FACE_TABLE = "face_joints.tsv"
DATASET_GROUP_TABLE = "characters.tsv"


class PreprocessError(RuntimeError):
    """A user-facing preprocessing failure (bad folder, strict mode, settings clash)."""


@dataclass
class PreprocessOutcome:
    name: str
    status: str  # "done" | "up to date" | "empty" | "failed"
    clips: int = 0
    frames: int = 0
    skipped: list[tuple[str, str]] = field(default_factory=list)
    reason: str = ""
    input_hash: str = ""
    seconds: float = 0.0


@dataclass
class Summary:
    out_dir: Path
    results: list[PreprocessOutcome]
    seconds: float
    changed: bool
    job_seconds: float = 0.0  # wall time of the per-character work (no model loading)

    @property
    def frames(self) -> int:
        return sum(r.frames for r in self.results)

    def lines(self) -> list[str]:
        done = [r for r in self.results if r.status == "done"]
        fresh = [r for r in self.results if r.status == "up to date"]
        bad = [r for r in self.results if r.status in ("empty", "failed")]
        clips = sum(r.clips for r in self.results)
        out = [
            f"cache {self.out_dir}: {len(done) + len(fresh)} characters, {clips} clips, "
            f"{self.frames} frames ({len(done)} processed, {len(fresh)} up to date) in "
            f"{self.seconds:.1f} s"
        ]
        processed = sum(r.frames for r in done)
        if processed and self.job_seconds > 0:
            out.append(
                f"  processed {processed} frames at {processed / self.job_seconds:.0f} "
                "frames/s (parse, canonicalise, features, write)"
            )
        skipped = [(p, why) for r in self.results for p, why in r.skipped]
        if skipped:
            out.append(f"  skipped {len(skipped)} file(s):")
            out += [f"    {p}: {why}" for p, why in skipped]
        for r in bad:
            out.append(f"  character {r.name} has no usable clip: {r.reason}")
        if not self.changed:
            out.append("  nothing to do: the cache is up to date")
        return out


def settings_for(embedder: str, embedding_dim: int) -> dict:
    """Everything that changes the cache's content; a cache is only reused when it matches."""
    return {
        "cache_version": CACHE_VERSION,
        "embedder": embedder,
        "embedding_dim": embedding_dim,
        "split_threshold": SPLIT_THRESHOLD,
        "split_length": SPLIT_LENGTH,
        "bone_length": HML_AVG_BONELEN,
        "contact_vel": FOOT_CONTACT_VEL_THRESH,
        "contact_height": FOOT_CONTACT_HEIGHT_THRESH,
        "redundant_root_fix": True,
    }


# --- discovering the input ----------------------------------------------------------------------
def find_characters(raw_dir: Path, character: str | None = None) -> dict[str, list[Path]]:
    """``<raw>/<Character>/*.bvh`` (the Truebones layout), or one character's folder of BVHs."""
    if not raw_dir.is_dir():
        raise PreprocessError(f"{raw_dir}: no such folder")
    direct = sorted(p for p in raw_dir.glob("*.bvh"))
    if direct:
        return {character or raw_dir.name: direct}
    found = {d.name: sorted(d.rglob("*.bvh")) for d in sorted(raw_dir.iterdir()) if d.is_dir()}
    found = {k: v for k, v in found.items() if v}
    listed = _listed_characters(raw_dir)
    if listed is not None:  # a dataset's own table says which folders are characters
        found = {k: v for k, v in found.items() if k in listed}
    if character:
        if character not in found:
            raise PreprocessError(
                f"{raw_dir}: no folder for character {character!r} "
                f"(found: {', '.join(found) or 'none'})"
            )
        found = {character: found[character]}
    if not found:
        raise PreprocessError(
            f"{raw_dir}: no BVH files (expected <raw>/<Character>/*.bvh or a "
            "folder of BVH files of one character)"
        )
    return found


def _listed_characters(raw_dir: Path) -> set[str] | None:
    table = raw_dir / DATASET_GROUP_TABLE
    if not table.exists():
        return None
    rows = [
        ln.split("\t")[0]
        for ln in table.read_text().splitlines()[1:]
        if ln.strip() and not ln.startswith("#")
    ]
    return set(rows)


def dataset_tables(raw_dir: Path, name: str) -> list[Path]:
    """The dataset's own table ``name`` for ``raw_dir``, nearest first: its own, and for one
    character's folder (BVHs directly inside, as a blended file's folder) the dataset's above
    it, so a file of a generated zoo finds the zoo's face joints and groups."""
    dirs = [raw_dir, raw_dir.parent] if any(raw_dir.glob("*.bvh")) else [raw_dir]
    return [d / name for d in dirs if (d / name).is_file()]


def dataset_face_tables(raw_dir: Path) -> tuple[str, ...]:
    """The dataset's face-joint tables for ``raw_dir`` (:func:`dataset_tables`), as paths."""
    return tuple(str(t) for t in dataset_tables(raw_dir, DATASET_FACE_TABLE))


def dataset_groups(raw_dir: Path) -> dict[str, str]:
    """Character → group: the Truebones table, overridden by the dataset's ``characters.tsv``
    (:func:`dataset_tables`)."""
    groups = {k: v.group for k, v in truebones_characters().items()}
    for table in reversed(dataset_tables(raw_dir, DATASET_GROUP_TABLE)):  # nearest wins
        for ln in table.read_text().splitlines()[1:]:
            parts = ln.split("\t")
            if len(parts) >= 2 and not ln.startswith("#"):
                groups[parts[0]] = parts[1].strip()
    return groups


def select_subset(names: list[str], groups: dict[str, str], subset: str) -> list[str]:
    """Characters of a named subset (spec G.1); ``*_clean`` drops the ground-connected ones."""
    base, clean = (subset[:-6], True) if subset.endswith("_clean") else (subset, False)
    if base not in SUBSETS:
        raise PreprocessError(
            f"unknown subset {subset!r} (choose {', '.join(SUBSETS)}, or any of them with _clean)"
        )
    wanted = {"millipeds_snakes": {"millipeds", "snakes"}}.get(base, {base})
    table = truebones_characters()
    out = [n for n in names if base == "all" or groups.get(n) in wanted]
    if clean:
        out = [n for n in out if not (n in table and table[n].connected_to_ground)]
    return out


def _hash_inputs(files: list[Path], root: Path, extra: dict) -> str:
    h = hashlib.sha256(json.dumps(extra, sort_keys=True).encode())
    for f in files:
        h.update(str(f.relative_to(root)).encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:32]


# --- one character (runs in a worker process) ----------------------------------------------------
@dataclass
class _Job:
    name: str
    files: list[Path]
    raw_dir: Path
    out_dir: Path
    settings: dict
    group: str
    face_tables: tuple[str, ...]
    face_joints: tuple[str, ...] | None
    keep_bvh: bool
    strict: bool


def _inputs_digest(job: _Job) -> str:
    """The digest of everything a character's cache entry is made from: its BVH files, the
    settings, its group, face joints and tables."""
    extra = {
        "settings": job.settings,
        "group": job.group,
        "face_joints": job.face_joints,
        "tables": [Path(t).read_text() for t in job.face_tables],
        "bvh": job.keep_bvh,
    }
    return _hash_inputs(job.files, job.raw_dir, extra)


def _if_up_to_date(job: _Job, digest: str) -> PreprocessOutcome | None:
    """The "up to date" outcome when the cached character was made from these very inputs."""
    if not (character_dir(job.out_dir, job.name) / CHARACTER_FILE).exists():
        return None
    try:
        _, old_clips, old_hash = read_character(job.out_dir, job.name)
    except CacheError:
        return None
    if old_hash != digest:
        return None
    n_frames = sum(c.n_frames for c in old_clips)
    return PreprocessOutcome(job.name, "up to date", len(old_clips), n_frames, input_hash=digest)


def build_character(job: _Job, digest: str) -> PreprocessOutcome:
    """Build one character's cache entry from inputs hashing to ``digest`` (the caller found
    it stale or missing)."""
    t0 = time.perf_counter()
    cdir = character_dir(job.out_dir, job.name)
    if cdir.exists():  # stale or half-written: the record goes first, then everything else
        (cdir / CHARACTER_FILE).unlink(missing_ok=True)
        shutil.rmtree(cdir)
    result = PreprocessOutcome(job.name, "done", input_hash=digest)
    try:
        character, clips, result.skipped = prepare_character(
            job.name,
            job.files,
            job.raw_dir,
            group=job.group,
            face_tables=job.face_tables,
            face_joints=job.face_joints,
            strict=job.strict,
            keep_canonical=job.keep_bvh,
        )
    except NoUsableClip as exc:
        result.skipped = exc.skipped
        return _empty(result, exc.reason, t0)
    for clip in clips:
        save_npy(cdir / "clips" / f"{clip.record.stem}.npy", clip.features.astype(np.float32))
        if job.keep_bvh:
            save_bvh(clip.canonical, cdir / "clips" / f"{clip.record.stem}.bvh")
    records = [clip.record for clip in clips]
    write_character(job.out_dir, character, records, digest)
    result.clips, result.frames = len(records), sum(c.n_frames for c in records)
    result.seconds = time.perf_counter() - t0
    return result


@dataclass
class PreparedClip:
    """One usable clip slice of a prepared character: its cache record, features (T, J, 13)
    and, with ``keep_canonical``, its canonical motion (to write as a BVH)."""

    record: ClipRecord
    features: np.ndarray
    canonical: Motion | None = None


class NoUsableClip(PreprocessError):
    """A character none of whose files gave a usable clip; ``skipped`` says why per file."""

    def __init__(self, reason: str, skipped: list[tuple[str, str]]):
        super().__init__(reason)
        self.reason, self.skipped = reason, skipped


def prepare_character(
    name: str,
    files: list[Path],
    raw_dir: Path,
    *,
    group: str = "unknown",
    face_tables: tuple[str, ...] = (),
    face_joints: tuple[str, ...] | list[str] | None = None,
    strict: bool = False,
    keep_canonical: bool = False,
    read: dict[Path, Motion] | None = None,
) -> tuple[Character, list[PreparedClip], list[tuple[str, str]]]:
    """Read, canonicalise and featurise one character's files (spec G.2, A.3–A.7, B): the one
    ingest path of preprocessing and of blending a BVH file. Returns the character (rest
    pose, rest features, statistics), its usable clip slices, and the files skipped with why:
    unreadable ones and clips whose joints differ from the rest clip (``strict``: raise
    instead). :class:`NoUsableClip` when nothing is usable. ``read``: files the caller has
    read already (not read again)."""
    skipped: list[tuple[str, str]] = []

    def rel(p: Path) -> str:
        return str(p.relative_to(raw_dir))

    motions = {}
    for f in files:
        try:
            motions[f] = read[f] if read and f in read else read_clip(f)
        except BVHError as exc:
            if strict:
                raise PreprocessError(str(exc)) from None
            skipped.append((rel(f), exc.reason + (f" (line {exc.line})" if exc.line else "")))
    if not motions:
        raise NoUsableClip("no readable BVH file", skipped)
    rest_file = choose_rest_file(list(motions))
    try:
        character = Character.from_rest_clip(
            motions[rest_file],
            name,
            list(face_joints) if face_joints else None,
            face_tables=face_tables,
            group=group,
        )
    except (FaceJointsError, ValueError) as exc:
        if strict:
            raise PreprocessError(f"{name}: {exc}") from None
        raise NoUsableClip(str(exc), skipped) from None
    is_tpose = "tpos" in str(rest_file).lower()
    clips: list[PreparedClip] = []
    for f, motion in motions.items():
        if is_tpose and f == rest_file:
            continue  # a dedicated T-pose file conditions the model but is not a motion (G.2)
        try:
            for k, (a, b) in enumerate(split_ranges(motion.n_frames)):
                if b - a < 2:
                    skipped.append((rel(f), f"slice [{a}, {b}) has fewer than 2 frames"))
                    continue
                canon, x = character.process(motion.slice(a, b))
                stem = f"{name}_{f.stem}_{k}"
                record = ClipRecord(stem, len(x), rel(f), (a, b), motion.frame_time)
                clips.append(PreparedClip(record, x, canon if keep_canonical else None))
        except SkeletonMismatchError as exc:
            if strict:
                raise PreprocessError(str(exc)) from None
            skipped.append((rel(f), f"joints differ from the rest clip {rel(rest_file)}"))
    if not clips:
        raise NoUsableClip("every clip was skipped", skipped)
    rest_motion = motions[rest_file]
    if rest_motion.n_frames < 2:  # features need two frames; a still pose repeats itself
        rest_motion = rest_motion.replace(
            rotations=np.repeat(rest_motion.rotations, 2, 0),
            translations=np.repeat(rest_motion.translations, 2, 0),
        )
    mean, std = pooled_stats([c.features for c in clips])
    character = character.replace(
        source=rel(rest_file),
        rest_features=character.features(rest_motion)[0].astype(np.float32),
        mean=mean.astype(np.float32),
        std=std.astype(np.float32),
    )
    return character, clips, skipped


def _empty(result: PreprocessOutcome, reason: str, t0: float) -> PreprocessOutcome:
    result.status, result.reason = "empty", reason
    result.seconds = time.perf_counter() - t0
    return result


# --- the whole run -------------------------------------------------------------------------------
def preprocess(
    raw_dir: str | Path,
    out_dir: str | Path,
    *,
    workers: int = 1,
    strict: bool = False,
    subset: str = "all",
    embedder: str = "minilm",
    character: str | None = None,
    face_joints: list[str] | tuple[str, ...] | None = None,
    keep_bvh: bool = True,
    overwrite: bool = False,
    progress: bool = True,
) -> Summary:
    """Build or complete the cache ``out_dir`` from ``raw_dir``; see the module docstring."""
    t0 = time.perf_counter()
    raw_dir, out_dir = Path(raw_dir).expanduser().resolve(), Path(out_dir).expanduser()
    select_subset([], {}, subset)  # a bad option fails before any work
    found = find_characters(raw_dir, character)
    groups = dataset_groups(raw_dir)
    names = select_subset(list(found), groups, subset)
    if not names:
        raise PreprocessError(f"{raw_dir}: no character of subset {subset!r}")
    emb = make_embedder(embedder)
    settings = settings_for(embedder, emb.dim)
    old_manifest = _check_out_dir(out_dir, settings, overwrite)
    tables = dataset_face_tables(raw_dir)
    jobs = [
        _Job(
            n,
            found[n],
            raw_dir,
            out_dir,
            settings,
            groups.get(n, "unknown"),
            tables,
            tuple(face_joints) if face_joints else None,
            keep_bvh,
            strict,
        )
        for n in names
    ]
    t_jobs = time.perf_counter()
    results = _run_jobs(jobs, workers, progress)
    t_jobs = time.perf_counter() - t_jobs
    good = {r.name: r.input_hash for r in results if r.status in ("done", "up to date")}
    if strict and len(good) < len(results):
        bad = [r for r in results if r.name not in good]
        raise PreprocessError(f"{bad[0].name}: no usable clip ({bad[0].reason})")
    names_changed = _update_name_embeddings(out_dir, list(good), emb)
    changed = (
        names_changed
        or any(r.status == "done" for r in results)
        or (old_manifest is None or old_manifest.get("characters") != good)
    )
    manifest = build_manifest(settings, raw_dir, subset, results, good)
    # every file's size and digest: read again only when this run wrote something (the
    # DataModule runs this before each training, then checks the digests itself)
    kept = (old_manifest or {}).get("files")
    manifest["files"] = kept if kept and not changed else file_index(out_dir)
    if (
        changed
        or old_manifest is None
        or {k: v for k, v in old_manifest.items() if k != "created"} != manifest
    ):
        manifest["created"] = time.strftime("%Y-%m-%dT%H:%M:%S")
        atomic_write_text(out_dir / MANIFEST, json.dumps(manifest, indent=1) + "\n")
    return Summary(out_dir, results, time.perf_counter() - t0, changed, t_jobs)


def build_manifest(
    settings: dict,
    raw_dir: Path,
    subset: str,
    results: list[PreprocessOutcome],
    good: dict[str, str],
) -> dict:
    """The cache's manifest: what made it, which characters it holds (name → input hash) and
    what was skipped."""
    return {
        "format": CACHE_FORMAT,
        "version": CACHE_VERSION,
        "code_version": __version__,
        "settings": settings,
        "raw_dir": str(raw_dir),
        "subset": subset,
        "inputs_hash": hashlib.sha256(json.dumps(good, sort_keys=True).encode()).hexdigest()[:32],
        "characters": good,
        "skipped": [[r.name, p, why] for r in results for p, why in r.skipped],
        "empty_characters": {r.name: r.reason for r in results if r.name not in good},
        "complete": True,
    }


def _check_out_dir(out_dir: Path, settings: dict, overwrite: bool) -> dict | None:
    path = out_dir / MANIFEST
    if not path.exists():
        return None
    try:
        old = json.loads(path.read_text())
    except ValueError:
        old = None
    if old is None or old.get("settings") != settings:
        if not overwrite:
            have = (old or {}).get("settings")
            diff = sorted(k for k in settings if (have or {}).get(k) != settings[k])
            raise PreprocessError(
                f"{out_dir}: holds a cache made with other settings ({', '.join(diff)} differ); "
                "choose another out_dir or pass overwrite=true to rebuild it"
            )
        shutil.rmtree(out_dir / "characters", ignore_errors=True)
        (out_dir / NAMES_FILE).unlink(missing_ok=True)
        path.unlink()
        return None
    return old


def _run_jobs(jobs: list[_Job], workers: int, progress: bool) -> list[PreprocessOutcome]:
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    bar = Progress(
        TextColumn("preprocess {task.fields[name]:<18}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        disable=not progress,
        transient=True,
    )
    # Up-to-date characters are found here, before any worker starts: a pool costs a fresh
    # interpreter per worker where the start method is not fork, as in a joblib sweep's job
    # (loky). Measured 2026-12-25 on the zoo: such a job took 9.7 s from its Trainer to its
    # first step (the check's two new interpreters), 0.5 s with the check here; a two-job
    # joblib sweep, 33.5 s -> 19.7 s.
    digests = {j.name: _inputs_digest(j) for j in jobs}
    results = [r for j in jobs if (r := _if_up_to_date(j, digests[j.name])) is not None]
    fresh = {r.name for r in results}
    jobs_left = [j for j in jobs if j.name not in fresh]
    with bar:
        task = bar.add_task("chars", total=len(jobs), completed=len(results), name="")
        if workers <= 1 or len(jobs_left) <= 1:
            for job in jobs_left:
                bar.update(task, name=job.name)
                results.append(build_character(job, digests[job.name]))
                bar.advance(task)
        else:
            with ProcessPoolExecutor(max_workers=workers) as pool:
                futures = {
                    pool.submit(build_character, j, digests[j.name]): j.name for j in jobs_left
                }
                for fut in as_completed(futures):
                    results.append(fut.result())
                    bar.update(task, name=futures[fut])
                    bar.advance(task)
    order = {j.name: i for i, j in enumerate(jobs)}
    return sorted(results, key=lambda r: order[r.name])


def _update_name_embeddings(out_dir: Path, characters: list[str], emb) -> bool:
    """Embed every cleaned name not yet in ``names.npz``; True when the file changed."""
    wanted = sorted({n for c in characters for n in clean_names(read_character(out_dir, c)[0])})
    path = out_dir / NAMES_FILE
    have = read_name_store(path, emb)
    missing = [n for n in wanted if n not in have]
    if not missing and path.exists() and set(have) == set(wanted):
        return False
    if missing:
        have.update(zip(missing, emb.embed(missing), strict=True))
    write_name_store(path, {k: have[k] for k in wanted}, emb)
    return True
