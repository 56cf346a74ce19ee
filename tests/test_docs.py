"""The documentation holds together: a short README with the exact install and test commands,
a method-notes page with a section for every "spec X.Y" the code cites, a manual that builds
with ``mkdocs build --strict``, and README links that point at files that exist."""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
README = REPO / "README.md"
SPEC = REPO / "docs" / "manual" / "spec.md"
MKDOCS_YML = REPO / "docs" / "mkdocs.yml"

INSTALL = 'python3 -m venv .venv && . .venv/bin/activate && pip install -e ".[test]"'
TEST = "python -m pytest -q"
MAX_README_LINES = 250

ID = r"[A-G]\.[0-9]+"
# "spec E.2", and the further ids of "spec B.2, B.3, B.6", "spec G.1/G.5", "spec E.2-E.7"
CITATION = re.compile(rf"spec ({ID}(?:\s*(?:,|/|-|–|and)\s*{ID})*)")
HEADING = re.compile(rf"^#+\s+({ID})\b", re.M)
# [text](target) and ![alt](target), the target up to a space or the closing parenthesis
LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")


def _expand(ids: str) -> set[str]:
    """The ids of one citation; a range of one letter (E.2-E.7) stands for every id in it."""
    out = set(re.findall(ID, ids))
    for a, b in re.findall(rf"({ID})\s*[-–]\s*({ID})", ids):
        (la, na), (lb, nb) = a.split("."), b.split(".")
        if la == lb:
            out |= {f"{la}.{n}" for n in range(int(na), int(nb) + 1)}
    return out


def cited_spec_ids() -> dict[str, list[str]]:
    """Every spec id cited under nmb_lightning/, with the files citing it."""
    cited: dict[str, list[str]] = {}
    for path in sorted((REPO / "nmb_lightning").rglob("*")):
        if not path.is_file() or path.suffix in {".pyc", ".pt", ".npz", ".npy", ".zip"}:
            continue
        try:
            text = path.read_text(encoding="utf-8")
        except (UnicodeDecodeError, OSError):
            continue
        for m in CITATION.finditer(text):
            for sid in _expand(m.group(1)):
                cited.setdefault(sid, []).append(str(path.relative_to(REPO)))
    return cited


def test_readme_is_short_and_keeps_the_commands():
    text = README.read_text(encoding="utf-8")
    n = len(text.splitlines())
    assert n <= MAX_README_LINES, f"README.md has {n} lines (at most {MAX_README_LINES})"
    assert INSTALL in text, "README.md lost the exact install command"
    assert TEST in text, "README.md lost the exact test command"


def test_every_cited_spec_id_has_a_section():
    cited = cited_spec_ids()
    assert cited, "no 'spec X.Y' citation found under nmb_lightning/ (did the pattern change?)"
    headings = set(HEADING.findall(SPEC.read_text(encoding="utf-8")))
    missing = {sid: files for sid, files in cited.items() if sid not in headings}
    assert not missing, "spec ids cited in the code with no heading in docs/manual/spec.md: " + (
        "; ".join(f"{sid} ({', '.join(sorted(set(f)))})" for sid, f in sorted(missing.items()))
    )


def test_the_manual_builds_strictly(tmp_path):
    if importlib.util.find_spec("mkdocs") is None:
        pytest.skip("mkdocs is not installed (pip install -e '.[test]')")
    res = subprocess.run(
        [sys.executable, "-m", "mkdocs", "build", "--strict", "-f", str(MKDOCS_YML)]
        + ["-d", str(tmp_path / "site")],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    assert (tmp_path / "site" / "index.html").is_file()


def test_readme_links_point_at_files_that_exist():
    text = README.read_text(encoding="utf-8")
    text = re.sub(r"```.*?```", "", text, flags=re.S)  # code blocks hold no links
    broken = []
    for target in LINK.findall(text):
        if re.match(r"[a-z][a-z0-9+.-]*:", target, re.I) or target.startswith("#"):
            continue  # a URL (https:, mailto:) or an anchor of the README itself
        path = target.split("#", 1)[0].split("?", 1)[0]
        if path and not (README.parent / path).exists():
            broken.append(target)
    assert not broken, f"README.md links to missing files: {broken}"


RECORD_SUFFIXES = {".md", ".json", ".csv", ".txt", ".tsv", ".yaml", ".log"}
NUMBER = re.compile(r"(?<![\w.])\d+\.\d+(?![\w.])")
DURATION = re.compile(r"\d+ min \d+ s")


def _figures(text: str) -> set[str]:
    """A text's figures: decimal numbers and 'N min M s' durations outside code."""
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    text = re.sub(r"`[^`]*`", "", text)  # versions, paths, overrides
    return set(NUMBER.findall(text)) | set(DURATION.findall(text))


def unrecorded(text: str, records: str) -> list[str]:
    """The figures of ``text`` that ``records`` holds neither as written nor rounded from."""
    held = set(NUMBER.findall(records)) | set(DURATION.findall(records))
    rounded = {f"{float(x):.{d}f}" for x in held if "." in x for d in range(len(x.split(".")[1]))}
    return sorted(f for f in _figures(text) if f not in held and f not in rounded)


def linked_records(paragraph: str) -> str:
    """The text of the records a README paragraph links under reports/: each linked file (a
    folder: its README.md), whose own tables the committed-report tests rebuild from their
    records."""
    texts = []
    for target in LINK.findall(paragraph):
        path = README.parent / target.split("#", 1)[0]
        if path.is_dir():
            path = path / "README.md"
        if target.startswith("reports/") and path.is_file() and path.suffix in RECORD_SUFFIXES:
            texts.append(path.read_text(encoding="utf-8", errors="ignore"))
    return "\n".join(texts)


def test_every_figure_the_readme_quotes_is_in_a_record_it_links():
    """A figure the README states must be one that a record its paragraph links holds, as
    written or rounded from it (a README edited by hand drifts from its records otherwise)."""
    text = re.sub(r"```.*?```", "", README.read_text(encoding="utf-8"), flags=re.S)
    assert _figures(text), "no figure found in README.md (did the pattern change?)"
    missing = {}
    for paragraph in re.split(r"\n\s*\n", text):
        if _figures(paragraph):
            missing.update(
                dict.fromkeys(unrecorded(paragraph, linked_records(paragraph)), paragraph[:60])
            )
    assert not missing, f"README.md figures no record its paragraph links holds: {missing}"


def test_the_figure_check_finds_what_no_record_holds():
    text = "took 12 min 27 s, loss **0.407**, median 3.65 (`torch==2.13.0`)"
    assert _figures(text) == {"12 min 27 s", "0.407", "3.65"}
    assert unrecorded(text, "loss 0.40712, 3.6, ran 12 min 27 s") == ["3.65"]
