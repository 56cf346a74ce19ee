"""What a blend is made of: a clip on a character, with everything the model conditions on.

A clip comes from the training cache (``Character/stem`` or a unique ``stem``), from a BVH file
(its folder's character prepared in memory by preprocessing's own ingest path,
``data.preprocess.prepare_character``, e.g. an unseen human), or is only a character's rest pose
(``Character``: retargeting needs the skeleton, not a motion).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..data.cache import MotionCache, clean_names
from ..data.collate import Sample
from ..data.dataset import model_sample
from ..data.names import embed_names
from ..data.preprocess import NoUsableClip, dataset_face_tables, dataset_groups, prepare_character
from ..model.inference_config import trained_stats
from ..motion import BVHError, Character, Motion, choose_rest_file, read_clip
from ..motion.skeleton import same_topology

REST_ONLY_FRAMES = 2


@dataclass
class Subject:
    """One clip (un-normalised features (T, J, 13)) on one character (its conditions in the
    model's normalisation); ``clip`` None for a rest pose only; ``motion``: the raw clip as
    read, for a clip taken from a BVH file."""

    character: Character
    features: np.ndarray
    clip: str | None
    frame_time: float
    source: str = ""
    motion: Motion | None = None

    @property
    def n_frames(self) -> int:
        return len(self.features)

    def sample(self, features: np.ndarray | None = None) -> Sample:
        """A dataset-style sample (normalised) for :func:`~nmb_lightning.data.collate_motion`."""
        c = self.character
        return model_sample(
            self.features if features is None else features,
            c.rest_features,
            c.embeddings,
            c.mean,
            c.std,
            c.relations,
            c.distances,
            character=c.name,
            clip=self.clip or "<rest pose>",
            source=self.source or c.name,
        )


class SubjectError(ValueError):
    """A clip reference that names nothing usable."""


def character_data(
    cache: MotionCache, name: str, trained: Mapping[str, Character] | None = None
) -> Character:
    """A cached character's conditions (``trained``: see :func:`conditioned`)."""
    return conditioned(cache.characters[name], trained)


def conditioned(character: Character, trained: Mapping[str, Character] | None = None) -> Character:
    """A prepared character in the model's normalisation: ``trained``, the model's characters,
    whose statistics win for the same skeleton (a BVH file of a trained character)."""
    c = character
    stats = trained_stats(trained or {}, c.name, c.names, c.parents)
    mean, std = (stats.mean, stats.std) if stats else (c.mean, c.std)
    return c.replace(mean=np.asarray(mean, np.float32), std=np.asarray(std, np.float32))


def cached_subject(
    cache: MotionCache,
    character: str,
    stem: str,
    *,
    data: Character | None = None,
    source: str | None = None,
) -> Subject:
    """A clip of the cache as a subject (``data``: the character's conditions, if at hand)."""
    clip = cache.clip(character, stem)
    return Subject(
        data or character_data(cache, character),
        cache.load_clip(character, stem).astype(np.float64),
        stem,
        clip.frame_time,
        source or f"{cache.root}/{character}/{stem}",
    )


def find_cached_clip(cache: MotionCache, spec: str) -> tuple[str, str] | None:
    """(character, stem) of ``Character/stem`` or a unique stem; None when not in the cache."""
    if "/" in spec and not spec.endswith(".bvh"):
        char, stem = spec.split("/", 1)
        if any(c.stem == stem for c in cache.clips.get(char, ())):
            return char, stem
        return None
    hits = [(n, c.stem) for n, clips in cache.clips.items() for c in clips if c.stem == spec]
    return hits[0] if len(hits) == 1 else None


def load_subject(
    spec: str,
    cache: MotionCache | None,
    *,
    names_dir: Path,
    trained: Mapping[str, Character] | None = None,
    face_joints: list[str] | None = None,
    embedder: str = "minilm",
) -> Subject:
    """Resolve a clip reference (see the module docstring). ``cache`` None: no dataset cache
    at hand, only BVH files resolve; ``trained``: the model's characters (their
    normalisation), default the cache's; ``names_dir``: where BVH files' joint-name
    embeddings are kept between runs."""
    if trained is None:
        trained = cache.characters if cache is not None else {}
    path = Path(spec).expanduser()
    if cache is None:
        if path.suffix.lower() == ".bvh" or path.exists():
            return _subject_from_bvh(path, trained, names_dir, face_joints, embedder)
        raise SubjectError(
            f"{spec}: not a BVH file, and no dataset cache is at hand for cached "
            "clips or characters (pass cache_dir=<the training cache>)"
        )
    hit = find_cached_clip(cache, spec)
    if hit is not None:
        return cached_subject(cache, *hit)
    if spec in cache.characters:
        data = character_data(cache, spec)
        rest = np.repeat(data.rest_features[None].astype(np.float64), REST_ONLY_FRAMES, axis=0)
        ft = cache.clips[spec][0].frame_time if cache.clips[spec] else 1 / 30
        return Subject(data, rest, None, ft, f"{spec} rest pose")
    if path.suffix.lower() == ".bvh" or path.exists():
        return _subject_from_bvh(path, trained, names_dir, face_joints, embedder)
    names = ", ".join(sorted(cache.characters)[:8])
    raise SubjectError(
        f"{spec}: not a BVH file, a cached clip (Character/stem) or a character "
        f"of {cache.root} (e.g. {names})"
    )


def _subject_from_bvh(
    path: Path,
    trained: Mapping[str, Character],
    names_dir: Path,
    face_joints: list[str] | None,
    embedder: str,
) -> Subject:
    """A BVH file on its folder's character, read through the one ingest path (the folder's
    files each read once; its normalisation the trained character's when the model knows
    this skeleton, else the folder's); ``names_dir`` keeps the joint names' embeddings."""
    if path.is_dir():
        raise SubjectError(f"{path}: is a directory, not a BVH file")
    if not path.is_file():
        raise SubjectError(f"{path}: no such BVH file")
    path = path.resolve()
    folder = path.parent
    files = sorted(folder.glob("*.bvh"))
    name, rest_file = folder.name, choose_rest_file(files)
    try:
        read = {path: read_clip(path)}
    except BVHError as exc:
        line = f" (line {exc.line})" if exc.line else ""
        raise SubjectError(f"{path}: {exc.reason}{line}") from None
    try:
        if rest_file != path:
            read[rest_file] = read_clip(rest_file)
    except BVHError as exc:  # the folder's rest clip: named with its line
        raise SubjectError(f"{path}: the folder's rest clip is unreadable: {exc}") from None
    mine, rest = read[path], read[rest_file]
    if not same_topology(mine.names, mine.parents, rest.names, rest.parents):
        # a folder mixing skeletons (e.g. humans from several sources): the file stands
        # alone, its own first frame giving the rest pose
        name, files = path.stem, [path]
    try:
        character, _, skipped = prepare_character(
            name,
            files,
            folder,
            group=dataset_groups(folder).get(name, "unknown"),
            face_tables=dataset_face_tables(folder),
            face_joints=face_joints,
            read=read,
        )
    except NoUsableClip as exc:
        why = dict(exc.skipped).get(path.name)  # the file's own problem first: it says the most
        raise SubjectError(f"{path}: {why or f'cannot be prepared ({exc.reason})'}") from None
    why = dict(skipped).get(path.name)
    if why is not None:
        raise SubjectError(f"{path}: {why}")
    names = embed_names(clean_names(character), embedder, names_dir / f"names-{embedder}.npz")
    return _whole_clip(conditioned(character.replace(embeddings=names), trained), mine, path)


def subject_from_raw(
    path: Path,
    data: Character,
    raw_dir: Path,
    *,
    face_joints: list[str] | None = None,
) -> Subject:
    """A whole raw BVH clip (no 200-frame slicing) of a cached character, canonicalised
    against the character's rest pose as it was prepared (``face_joints``: other face
    joints, the rest clip under ``raw_dir`` prepared again with them)."""
    if face_joints:
        rest = Character.from_rest_clip(
            read_clip(Path(raw_dir) / data.source), data.name, face_joints, group=data.group
        )
        fields = ("offsets", "global_rotations", "scale", "ground", "face_joints", "facing")
        data = data.replace(**{f: getattr(rest, f) for f in fields})
    return _whole_clip(data, read_clip(path), path)


def _whole_clip(data: Character, motion: Motion, path: Path) -> Subject:
    """A read clip's features on its character, as a subject (errors name the file)."""
    if motion.n_frames < 3:
        raise SubjectError(f"{path}: {motion.n_frames} frame(s); a clip needs at least 3")
    try:
        feats = data.features(motion)
    except ValueError as exc:
        raise SubjectError(f"{path}: {exc}") from None
    return Subject(data, feats, Path(path).stem, motion.frame_time, str(path), motion)


def crop(subject: Subject, frames: list[int] | tuple[int, int] | None) -> Subject:
    """The subject restricted to feature frames [start, stop) (None: unchanged)."""
    if frames is None:
        return subject
    start, stop = int(frames[0]), int(frames[1])
    if not 0 <= start < stop <= subject.n_frames:
        raise SubjectError(
            f"{subject.source}: range [{start}, {stop}) is outside its {subject.n_frames} frames"
        )
    return Subject(
        subject.character,
        subject.features[start:stop],
        subject.clip,
        subject.frame_time,
        f"{subject.source}[{start}:{stop}]",
        subject.motion,
    )
