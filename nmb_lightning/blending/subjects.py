"""What a blend is made of: a clip on a character, with everything the model conditions on.

A clip comes from the training cache (``Character/stem`` or a unique ``stem``), from a BVH file
(its folder's character prepared in memory by preprocessing's own ingest path,
``data.preprocess.prepare_character``, e.g. an unseen human), or is only a character's rest pose
(``Character``: retargeting needs the skeleton, not a motion).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..data.cache import CharacterRecord, MotionCache
from ..data.dataset import model_sample
from ..data.names import embed_names
from ..model.inference_config import TrainedCharacter, trained_stats
from ..motion.skeleton import same_topology

REST_ONLY_FRAMES = 2


@dataclass
class CharacterConditions:
    """A character's conditions in the model's normalisation."""

    name: str
    record: CharacterRecord
    names: np.ndarray  # (J, D) joint-name embeddings
    mean: np.ndarray
    std: np.ndarray

    @property
    def n_joints(self) -> int:
        return self.record.n_joints

    @property
    def arrays(self) -> dict[str, np.ndarray]:
        return self.record.arrays

    @property
    def parents(self) -> np.ndarray:
        return self.record.arrays["parents"]

    @property
    def offsets(self) -> np.ndarray:
        return self.record.arrays["offsets"]

    def same_skeleton(self, other: CharacterConditions) -> bool:
        return same_topology(
            self.record.joint_names, self.parents, other.record.joint_names, other.parents
        )


@dataclass
class Subject:
    """One clip (un-normalised features (T, J, 13)) on one character; ``clip`` None for a
    rest pose only."""

    character: CharacterConditions
    features: np.ndarray
    clip: str | None
    frame_time: float
    source: str = ""
    extra: dict = field(default_factory=dict)

    @property
    def n_frames(self) -> int:
        return len(self.features)

    def sample(self, features: np.ndarray | None = None) -> dict:
        """A dataset-style sample (normalised) for :func:`~nmb_lightning.data.collate_motion`."""
        c, a = self.character, self.character.arrays
        return model_sample(
            self.features if features is None else features,
            a["rest_features"],
            c.names,
            c.mean,
            c.std,
            a["relations"],
            a["distances"],
            character=c.name,
            clip=self.clip or "<rest pose>",
            source=self.source or c.name,
        )


class SubjectError(ValueError):
    """A clip reference that names nothing usable."""


def character_data(
    cache: MotionCache, name: str, trained: Mapping[str, TrainedCharacter] | None = None
) -> CharacterConditions:
    """A cached character's conditions (``trained``: see :func:`conditions`)."""
    return conditions(cache.characters[name], cache.name_embeddings(name), trained)


def conditions(
    rec: CharacterRecord,
    names: np.ndarray,
    trained: Mapping[str, TrainedCharacter] | None = None,
) -> CharacterConditions:
    """A prepared character's conditions, ``names`` its joints' embeddings; ``trained``: the
    model's characters, whose normalisation wins for the same skeleton (a BVH file of a
    trained character)."""
    stats = trained_stats(trained or {}, rec.name, rec.joint_names, rec.arrays["parents"])
    mean, std = (stats.mean, stats.std) if stats else (rec.arrays["mean"], rec.arrays["std"])
    return CharacterConditions(
        rec.name, rec, names, mean.astype(np.float32), std.astype(np.float32)
    )


def cache_stats(cache: MotionCache) -> dict[str, TrainedCharacter]:
    """A cache's characters as training statistics (checkpoints that do not carry theirs)."""
    return {n: TrainedCharacter.from_record(r) for n, r in cache.characters.items()}


def cached_subject(
    cache: MotionCache,
    character: str,
    stem: str,
    *,
    data: CharacterConditions | None = None,
    source: str | None = None,
) -> Subject:
    """A clip of the cache as a subject (``data``: the character's conditions, if at hand)."""
    clip = next(c for c in cache.characters[character].clips if c.stem == stem)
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
        rec = cache.characters.get(char)
        if rec is not None and any(c.stem == stem for c in rec.clips):
            return char, stem
        return None
    hits = [(n, c.stem) for n, r in cache.characters.items() for c in r.clips if c.stem == spec]
    return hits[0] if len(hits) == 1 else None


def load_subject(
    spec: str,
    cache: MotionCache | None,
    *,
    names_dir: Path,
    trained: Mapping[str, TrainedCharacter] | None = None,
    face_joints: list[str] | None = None,
    embedder: str = "minilm",
) -> Subject:
    """Resolve a clip reference (see the module docstring). ``cache`` None: no dataset cache
    at hand, only BVH files resolve; ``trained``: the model's characters (their
    normalisation), default the cache's; ``names_dir``: where BVH files' joint-name
    embeddings are kept between runs."""
    if trained is None:
        trained = cache_stats(cache) if cache is not None else {}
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
        rest = np.repeat(
            data.arrays["rest_features"][None].astype(np.float64), REST_ONLY_FRAMES, axis=0
        )
        ft = data.record.clips[0].frame_time if data.record.clips else 1 / 30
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
    trained: Mapping[str, TrainedCharacter],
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
    from ..data.preprocess import dataset_face_tables, dataset_groups, prepare_character
    from ..motion import choose_rest_file, read_clip

    path = path.resolve()
    folder = path.parent
    files = sorted(folder.glob("*.bvh"))
    name, rest_file, read = folder.name, choose_rest_file(files), {}
    if rest_file != path:
        read = {path: read_clip(path), rest_file: read_clip(rest_file)}
        mine, rest = read[path], read[rest_file]
        if not same_topology(mine.names, mine.parents, rest.names, rest.parents):
            # a folder mixing skeletons (e.g. humans from several sources): the file stands
            # alone, its own first frame giving the rest pose
            name, files = path.stem, [path]
    prep = prepare_character(
        name,
        files,
        folder,
        group=dataset_groups(folder).get(name, "unknown"),
        face_tables=dataset_face_tables(folder),
        face_joints=face_joints,
        read=read,
    )
    why = dict(prep.skipped).get(path.name)
    if why is not None:  # the file's own problem first: it says the most
        raise SubjectError(f"{path}: {why}")
    if prep.record is None or prep.character is None:
        raise SubjectError(f"{path}: cannot be prepared ({prep.empty_reason or 'no usable clip'})")
    rec = prep.record
    names = embed_names(rec.clean_names, embedder, names_dir / f"names-{embedder}.npz")
    return _whole_clip(conditions(rec, names, trained), prep.character, prep.motions[path], path)


def subject_from_raw(
    path: Path,
    data: CharacterConditions,
    raw_dir: Path,
    *,
    face_joints: list[str] | None = None,
) -> Subject:
    """A whole raw BVH clip (no 200-frame slicing) of a cached character, canonicalised
    against the character's rest clip found under ``raw_dir``, with the face joints the
    character was prepared with (``face_joints`` overrides them)."""
    from ..motion import Character, read_clip

    rec = data.record
    rest = read_clip(Path(raw_dir) / rec.rest_source)
    if not face_joints and rec.face_joints:
        face_joints = [rec.joint_names[i] for i in rec.face_joints]
    character = Character.from_rest_clip(rest, data.name, face_joints, group=rec.group)
    return _whole_clip(data, character, read_clip(path), path)


def _whole_clip(data: CharacterConditions, character, motion, path: Path) -> Subject:
    """A read clip's features on its character, as a subject (errors name the file)."""
    if motion.n_frames < 3:
        raise SubjectError(f"{path}: {motion.n_frames} frame(s); a clip needs at least 3")
    try:
        feats = character.features(motion)
    except ValueError as exc:
        raise SubjectError(f"{path}: {exc}") from None
    extra = {"character": character, "motion": motion}
    return Subject(data, feats, Path(path).stem, motion.frame_time, str(path), extra)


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
        subject.extra,
    )
