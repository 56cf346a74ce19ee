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
import io
import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .. import __version__
from ..utils.fs import atomic_path, atomic_write_text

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


@dataclass
class CharacterRecord:
    """Everything the model needs about one character (arrays live in ``skeleton.npz``)."""

    name: str
    group: str
    joint_names: list[str]
    clean_names: list[str]
    face_joints: list[int]
    foot_joints: list[int]
    kinematic_chains: list[list[int]]
    scale: float
    ground: float
    yaw_deg: float
    rest_source: str
    clips: list[ClipRecord]
    input_hash: str
    arrays: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    def clip_path(self, root: Path, stem: str, ext: str = "npy") -> Path:
        return root / "characters" / self.name / "clips" / f"{stem}.{ext}"


def character_dir(root: Path, name: str) -> Path:
    return root / "characters" / name


def save_npy(path: Path, array: np.ndarray) -> None:
    buf = io.BytesIO()
    np.save(buf, array)
    with atomic_path(path) as tmp:
        tmp.write_bytes(buf.getvalue())


def save_npz(path: Path, **arrays: np.ndarray) -> None:
    buf = io.BytesIO()
    np.savez(buf, **arrays)
    with atomic_path(path) as tmp:
        tmp.write_bytes(buf.getvalue())


def write_character(root: Path, rec: CharacterRecord) -> None:
    """Write a character's arrays, then its JSON record (the completion marker)."""
    d = character_dir(root, rec.name)
    save_npz(d / SKELETON_FILE, **rec.arrays)
    meta = asdict(rec)
    meta.pop("arrays")
    atomic_write_text(d / CHARACTER_FILE, json.dumps(meta, indent=1) + "\n")


def read_character(root: Path, name: str) -> CharacterRecord:
    d = character_dir(root, name)
    try:
        meta = json.loads((d / CHARACTER_FILE).read_text())
        with np.load(d / SKELETON_FILE) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise CacheError(
            f"{d}: character record unreadable ({exc}); re-run preprocessing to repair the cache"
        ) from None
    meta["clips"] = [
        ClipRecord(**{**c, "frame_range": tuple(c["frame_range"])}) for c in meta["clips"]
    ]
    return CharacterRecord(**meta, arrays=arrays)


@dataclass
class MotionCache:
    """A complete, compatible cache opened for reading."""

    root: Path
    manifest: dict
    characters: dict[str, CharacterRecord]
    name_vectors: dict[str, np.ndarray]

    @property
    def embedding_dim(self) -> int:
        return int(self.manifest["settings"]["embedding_dim"])

    def load_clip(self, character: str, stem: str) -> np.ndarray:
        path = self.characters[character].clip_path(self.root, stem)
        try:
            return np.load(path)
        except (OSError, ValueError, EOFError) as exc:
            raise CacheError(
                f"{path}: unreadable clip array ({exc}); {rebuild_hint(self.manifest, self.root)}"
            ) from None

    def name_embeddings(self, character: str) -> np.ndarray:
        """(J, D) embeddings of a character's joints."""
        rec = self.characters[character]
        return np.stack([self.name_vectors[n] for n in rec.clean_names]).astype(np.float32)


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
    chars = {}
    for name, h in manifest["characters"].items():
        rec = read_character(root, name)
        if rec.input_hash != h:
            raise CacheError(
                f"{character_dir(root, name)}: record does not match the manifest "
                "(an interrupted run?); re-run the same preprocess command"
            )
        chars[name] = rec
    try:
        with np.load(root / NAMES_FILE) as z:
            keys = [str(k) for k in z["names"]]
            vecs = z["vectors"]
    except (OSError, KeyError, ValueError) as exc:
        raise CacheError(
            f"{root / NAMES_FILE}: name embeddings unreadable ({exc}); "
            "re-run the same preprocess command"
        ) from None
    return MotionCache(root, manifest, chars, dict(zip(keys, vecs, strict=True)))
