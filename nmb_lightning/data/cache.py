"""The preprocessed dataset cache: layout, records, and a reader that refuses stale caches.

Layout of a cache directory::

    manifest.json                    format version, settings, input hash, summary
    names.npz                        one vector per unique cleaned joint name
    characters/<Name>/character.json the character's record; written last, so its presence
                                     (with a matching hash) means every file below is complete
    characters/<Name>/skeleton.npz   arrays: parents, offsets, rest features, R_S, D_S, stats…
    characters/<Name>/clips/<stem>.npy   un-normalised features (T, J, 13), float32
    characters/<Name>/clips/<stem>.bvh   the canonical clip

Every file is written atomically (temp file + rename).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .. import __version__
from ..motion import Character
from ..utils.fs import atomic_write_text, save_npz
from .names import clean_joint_name

CACHE_FORMAT = "nmb-lightning-cache"
CACHE_VERSION = 2  # 2: raw_offsets, rest_rotations, facing
MANIFEST = "manifest.json"
NAMES_FILE = "names.npz"
CHARACTER_FILE = "character.json"
SKELETON_FILE = "skeleton.npz"


class CacheError(RuntimeError):
    """A cache that is missing, incomplete or made by incompatible settings or code."""


@dataclass
class ClipRecord:
    """One clip (or slice of a raw clip) in the cache."""

    stem: str
    n_frames: int  # feature frames T
    source: str  # raw file, relative to the raw folder
    frame_range: tuple[int, int]  # raw frames [start, stop) this slice came from
    frame_time: float


def character_dir(root: Path, name: str) -> Path:
    return root / "characters" / name


def write_character(
    root: Path, character: Character, clips: list[ClipRecord], input_hash: str
) -> None:
    """Write a prepared character's arrays, then its JSON record (the completion marker): the
    cache's on-disk format, unchanged since v2 (so caches made before this record still open)."""
    c = character
    d = character_dir(root, c.name)
    arrays = {
        "parents": c.parents,
        "offsets": c.offsets,
        "rest_features": np.asarray(c.rest_features, np.float32),
        "relations": c.relations,
        "distances": c.distances,
        "mean": np.asarray(c.mean, np.float32),
        "std": np.asarray(c.std, np.float32),
        # to export in the source files' space (spec A.4 undone); an AnyTop import has none
        "raw_offsets": c.raw_offsets,
        "rest_rotations": c.global_rotations,
        "facing": c.facing,
    }
    save_npz(d / SKELETON_FILE, **{k: v for k, v in arrays.items() if v is not None})
    meta = {
        "name": c.name,
        "group": c.group,
        "joint_names": list(c.names),
        "clean_names": clean_names(c),
        "face_joints": list(c.face_joints),
        "foot_joints": list(c.foot_joints),
        "kinematic_chains": c.kinematic_chains,
        "scale": c.scale,
        "ground": c.ground,
        "yaw_deg": c.yaw_deg,
        "rest_source": c.source,
        "clips": [asdict(clip) for clip in clips],
        "input_hash": input_hash,
    }
    atomic_write_text(d / CHARACTER_FILE, json.dumps(meta, indent=1) + "\n")


def clean_names(character: Character) -> list[str]:
    """The character's joint names as the name embedder reads them (spec B.4)."""
    return [clean_joint_name(n) for n in character.names]


def read_character(root: Path, name: str) -> tuple[Character, list[ClipRecord], str]:
    """A cached character (without its name embeddings: :func:`open_cache` adds them), its
    clips and the input hash it was made from."""
    d = character_dir(root, name)
    try:
        meta = json.loads((d / CHARACTER_FILE).read_text())
        with np.load(d / SKELETON_FILE) as z:
            a = {k: z[k] for k in z.files}
        character = Character(
            meta["name"],
            tuple(meta["joint_names"]),
            a["parents"],
            offsets=a["offsets"],
            global_rotations=a.get("rest_rotations"),
            scale=meta["scale"],
            ground=meta["ground"],
            face_joints=meta["face_joints"],
            foot_joints=meta["foot_joints"],
            yaw_deg=meta["yaw_deg"],
            source=meta["rest_source"],
            facing=a.get("facing"),
            raw_offsets=a.get("raw_offsets"),
            group=meta["group"],
            rest_features=a["rest_features"],
            mean=a["mean"],
            std=a["std"],
            relations=a["relations"],
            distances=a["distances"],
            kinematic_chains=meta["kinematic_chains"],
        )
        clips = [ClipRecord(**{**c, "frame_range": tuple(c["frame_range"])}) for c in meta["clips"]]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise CacheError(
            f"{d}: character record unreadable ({exc}); re-run preprocessing to repair the cache"
        ) from None
    return character, clips, meta["input_hash"]


@dataclass
class MotionCache:
    """A complete, compatible cache opened for reading."""

    root: Path
    manifest: dict
    characters: dict[str, Character]  # each with its joint-name embeddings
    clips: dict[str, list[ClipRecord]]  # character -> its clips

    @property
    def embedding_dim(self) -> int:
        return int(self.manifest["settings"]["embedding_dim"])

    def load_clip(self, character: str, stem: str) -> np.ndarray:
        path = self.clip_path(character, stem)
        try:
            return np.load(path)
        except (OSError, ValueError, EOFError) as exc:
            raise CacheError(
                f"{path}: unreadable clip array ({exc}); {rebuild_hint(self.manifest, self.root)}"
            ) from None

    def clip_path(self, character: str, stem: str, ext: str = "npy") -> Path:
        return character_dir(self.root, character) / "clips" / f"{stem}.{ext}"

    def clip(self, character: str, stem: str) -> ClipRecord:
        return next(c for c in self.clips[character] if c.stem == stem)


def rebuild_hint(manifest: dict | None, root: Path) -> str:
    raw = (manifest or {}).get("raw_dir", "<raw folder>")
    return (
        f"rebuild it with: python -m nmb_lightning.preprocess raw_dir={raw} out_dir={root} "
        "overwrite=true"
    )


def file_index(root: Path) -> dict[str, list]:
    """relative path -> [size, blake2b digest] of every file the cache's readers open (the
    manifest's ``files``: what :func:`verify_files` checks)."""
    root = Path(root)
    paths = [p for p in sorted((root / "characters").rglob("*")) if p.is_file()]
    paths += [root / NAMES_FILE] if (root / NAMES_FILE).is_file() else []
    out = {}
    for p in paths:
        if p.name.startswith("."):  # an atomic write's temporary file
            continue
        h = hashlib.blake2b(digest_size=16)
        with open(p, "rb") as f:
            for block in iter(lambda f=f: f.read(1 << 20), b""):
                h.update(block)
        out[p.relative_to(root).as_posix()] = [p.stat().st_size, h.hexdigest()]
    return out


def verify_files(root: Path, manifest: dict, digests: bool = False) -> None:
    """:class:`CacheError` naming the first file that is missing or whose size (``digests``:
    also content) differs from the manifest, with the command that rebuilds the cache. A
    cache written before the manifest listed its files is not checked."""
    files = manifest.get("files")
    if not files:
        return
    now = file_index(root) if digests else None
    for rel, (size, digest) in files.items():
        path = Path(root) / rel
        if not path.is_file():
            problem = "is missing"
        elif path.stat().st_size != size:
            problem = f"has {path.stat().st_size} bytes, the manifest says {size}"
        elif now is not None and now.get(rel, [None, None])[1] != digest:
            problem = "differs from what the manifest recorded (its digest)"
        else:
            continue
        raise CacheError(
            f"{path}: {problem}: the cache was changed or damaged; "
            f"{rebuild_hint(manifest, Path(root))}"
        )


def open_cache(
    root: str | Path, expect: dict | None = None, verify: str | None = "size"
) -> MotionCache:
    """Open a cache for reading; :class:`CacheError` (saying how to rebuild) when it is absent,
    incomplete, of another format version, made with settings that differ from ``expect``, or
    (``verify``: ``size``, ``digest`` or None) its files no longer match its manifest."""
    root = Path(root).expanduser()
    path = root / MANIFEST
    if not path.exists():
        raise CacheError(
            f"{root}: no dataset cache here (no {MANIFEST}); create it with: "
            f"python -m nmb_lightning.preprocess raw_dir=<raw folder> out_dir={root}"
        )
    try:
        manifest = json.loads(path.read_text())
    except ValueError as exc:
        hint = rebuild_hint(None, root)
        raise CacheError(f"{path}: unreadable manifest ({exc}); {hint}") from None
    if manifest.get("format") != CACHE_FORMAT or manifest.get("version") != CACHE_VERSION:
        raise CacheError(
            f"{root}: cache format {manifest.get('format')} v"
            f"{manifest.get('version')} is not v{CACHE_VERSION} (made by "
            f"nmb-lightning {manifest.get('code_version')}, this is {__version__}); "
            f"{rebuild_hint(manifest, root)}"
        )
    if not manifest.get("complete"):
        raise CacheError(
            f"{root}: the preprocessing run that made this cache did not finish; "
            "re-run the same preprocess command to complete it"
        )
    for key, want in (expect or {}).items():
        have = manifest["settings"].get(key)
        if have != want:
            raise CacheError(
                f"{root}: cache made with {key}={have!r}, this run needs {want!r}; "
                f"{rebuild_hint(manifest, root)}"
            )
    if verify:
        verify_files(root, manifest, digests=verify == "digest")
    read = {}
    for name, h in manifest["characters"].items():
        character, clips, input_hash = read_character(root, name)
        if input_hash != h:
            raise CacheError(
                f"{character_dir(root, name)}: record does not match the manifest "
                "(an interrupted run?); re-run the same preprocess command"
            )
        read[name] = character, clips
    try:
        with np.load(root / NAMES_FILE) as z:
            keys = [str(k) for k in z["names"]]
            vecs = z["vectors"]
    except (OSError, KeyError, ValueError) as exc:
        raise CacheError(
            f"{root / NAMES_FILE}: name embeddings unreadable ({exc}); "
            "re-run the same preprocess command"
        ) from None
    vectors = dict(zip(keys, vecs, strict=True))
    chars = {}
    for name, (character, _) in read.items():
        try:
            emb = np.stack([vectors[n] for n in clean_names(character)]).astype(np.float32)
        except KeyError as exc:
            raise CacheError(
                f"{root / NAMES_FILE}: no embedding of joint name {exc} of {name}; "
                "re-run the same preprocess command"
            ) from None
        chars[name] = character.replace(embeddings=emb)
    return MotionCache(root, manifest, chars, {n: clips for n, (_, clips) in read.items()})
