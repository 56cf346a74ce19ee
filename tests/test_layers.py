"""The package's floors: every module imports only its own room and the rooms below it, and
no library module imports command code (issue 28). Function-local imports count too: they
hide a dependency, they do not remove it."""

from __future__ import annotations

import ast
from pathlib import Path

PKG = Path(__file__).resolve().parents[1] / "nmb_lightning"

# lowest first; rooms on one floor may import each other
FLOORS: list[set[str]] = [
    {"utils"},
    {"motion", "metrics"},
    {"viz", "zoo"},
    {"data"},
    {"diffusion"},
    {"model", "pretrained"},
    {"lit"},
    {"blending"},
    {"evaluation", "blender"},
    {"sweeps", "_plugins"},
    {"report"},
    {"bench"},
    {"commands"},
]
FLOOR = {room: k for k, rooms in enumerate(FLOORS) for room in rooms}
# Blender's own Python runs the add-on and the headless scripts: never imported by the package
SKIP = ("blender/nmb_blend", "conf", "sweep_configs")


def room_of(module: str) -> str:
    """``nmb_lightning.a.b`` -> ``a``; the top-level command modules are the commands room."""
    parts = module.split(".")
    if module in ("nmb_lightning", "nmb_lightning.__version__"):
        return "utils"  # the package's root holds its version only
    name = parts[1]
    return name if name in FLOOR else "commands"


def imports_of(path: Path, module: str) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text(), str(path))
    out = []
    package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.startswith("nmb_lightning")]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.startswith("nmb_lightning"):
                if node.module is None or target.count(".") == 0:
                    out += [(node.lineno, f"{target}.{a.name}") for a in node.names]
                else:
                    out.append((node.lineno, target))
    return out


def modules():
    for path in sorted(PKG.rglob("*.py")):
        rel = path.relative_to(PKG).as_posix()
        if rel.startswith(SKIP):
            continue
        parts = ["nmb_lightning", *path.relative_to(PKG).with_suffix("").parts]
        if parts[-1] == "__init__":
            parts = parts[:-1]
        yield path, ".".join(parts)


def violations() -> list[str]:
    bad = []
    for path, module in modules():
        here = room_of(module)
        if module == "nmb_lightning":
            continue
        for line, target in imports_of(path, module):
            there = room_of(target)
            if FLOOR[there] > FLOOR[here]:
                rel = path.relative_to(PKG.parent)
                bad.append(f"{rel}:{line}: {here} imports {target} ({there}, a floor above)")
    return bad


def test_every_module_imports_only_below_it():
    assert violations() == []


def test_the_check_sees_a_function_local_import_running_up(tmp_path):
    fake = tmp_path / "nmb_lightning" / "motion"
    fake.mkdir(parents=True)
    (fake / "x.py").write_text("def f():\n    from ..blending.engine import BlendEngine\n")
    got = imports_of(fake / "x.py", "nmb_lightning.motion.x")
    assert got == [(2, "nmb_lightning.blending.engine")]
    assert FLOOR[room_of(got[0][1])] > FLOOR[room_of("nmb_lightning.motion.x")]


def test_every_internal_import_names_a_module_that_exists():
    """A move that leaves an import behind (a function-local one runs only when called):
    ``import a.b`` and ``from a.b import c`` need the module ``a.b``."""
    import importlib.util

    missing = []
    for path, module in modules():
        package = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + [node.module]) if node.level else node.module
                names = [target]
            elif isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            else:
                continue
            for target in names:
                if target.startswith("nmb_lightning") and importlib.util.find_spec(target) is None:
                    missing.append(f"{path.relative_to(PKG.parent)}:{node.lineno}: {target}")
    assert missing == []
