"""The layers hold (docs/architecture.md): a module imports only from its own layer or lower
ones, and no engine imports another engine. Read from the sources with `ast`, so a lazy import
inside a function counts as much as one at the top."""

from __future__ import annotations

import ast
from pathlib import Path

import crushbed

PACKAGE = Path(crushbed.__file__).parent

#: Lowest first. A module's layer is that of its first dotted part under crushbed.
LAYERS = [
    {"errors", "model", "cache", ""},
    {"physics"},
    {"engines"},
    {"scenes", "build"},  # build: the deprecated name of scenes (crushbed/build/__init__.py)
    {"plot"},
    {"sim"},
    {"analysis"},
    {"studies"},
    {"cli"},
]


def layer_of(module: str) -> int:
    parts = module.split(".")
    head = parts[1] if len(parts) > 1 else ""
    for k, names in enumerate(LAYERS):
        if head in names:
            return k
    raise AssertionError(f"{module}: in no layer; add its package to LAYERS and to "
                         "docs/architecture.md")


def modules() -> dict[str, Path]:
    out = {}
    for p in PACKAGE.rglob("*.py"):
        rel = p.relative_to(PACKAGE.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def imports(path: Path, module: str) -> list[tuple[int, str]]:
    """(line, imported crushbed module) for every import in the file."""
    tree = ast.parse(path.read_text())
    pkg = module if path.name == "__init__.py" else module.rsplit(".", 1)[0]
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                base = ".".join(up + ([base] if base else []))
            found.append((node.lineno, base))
            # "from crushbed import plot" imports the submodule plot
            found += [(node.lineno, f"{base}.{a.name}") for a in node.names
                      if f"{base}.{a.name}" in MODULES]
    return [(ln, m) for ln, m in found if m == "crushbed" or m.startswith("crushbed.")]


MODULES = modules()


def test_every_module_is_in_a_layer():
    for m in MODULES:
        layer_of(m)


def test_no_module_imports_a_higher_layer():
    bad = []
    for m, p in MODULES.items():
        for ln, imp in imports(p, m):
            if layer_of(imp) > layer_of(m):
                bad.append(f"{p.relative_to(PACKAGE.parent)}:{ln}: {m} (layer {layer_of(m)}) "
                           f"imports {imp} (layer {layer_of(imp)})")
    assert not bad, "\n".join(bad)


def test_no_engine_imports_another_engine():
    def engine_of(module: str) -> str | None:
        parts = module.split(".")
        return parts[2] if len(parts) > 2 and parts[1] == "engines" else None

    bad = []
    for m, p in MODULES.items():
        mine = engine_of(m)
        if mine is None:
            continue
        for ln, imp in imports(p, m):
            other = engine_of(imp)
            if other is not None and other != mine:
                bad.append(f"{p.relative_to(PACKAGE.parent)}:{ln}: engine {mine} imports {imp}")
    assert not bad, "\n".join(bad)


def test_the_reader_sees_a_violation(tmp_path):
    """The checks above can fail: a physics module importing the run loop is caught."""
    f = tmp_path / "bad.py"
    f.write_text("def f():\n    from crushbed.sim.simulation import Simulation\n")
    (ln, imp), = imports(f, "crushbed.physics.bad")
    assert layer_of(imp) > layer_of("crushbed.physics.bad") and ln == 2


def test_the_old_name_of_scenes_still_imports_with_a_warning():
    """crushbed.build (renamed crushbed.scenes in issue 24) gives the same modules, and says
    so, in a fresh interpreter (this one may have imported it already)."""
    import subprocess
    import sys

    code = ("import warnings; warnings.simplefilter('error')\n"
            "try:\n    import crushbed.build.scene\nexcept DeprecationWarning as e:\n"
            "    print('warned:', e)\n"
            "warnings.simplefilter('ignore')\n"
            "import crushbed.build.scene as old, crushbed.scenes.scene as new\n"
            "from crushbed.build.dense import pack_discs\n"
            "print(old is new, pack_discs.__module__)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.splitlines()
    assert out[0] == "warned: crushbed.build is now crushbed.scenes; import from crushbed.scenes"
    assert out[1] == "True crushbed.scenes.dense"
