"""One palette: crushbed.plot defines the figure colours; nothing else spells them out."""

from __future__ import annotations

import re
from pathlib import Path

from crushbed import plot

PACKAGE = Path(plot.__file__).resolve().parents[1]
PALETTE = {k: v for k, v in vars(plot).items()
           if k.isupper() and (k.endswith(("_COLOUR", "_FACE", "_EDGE", "_ANIMATION")))}


def test_the_palette_is_public_and_complete():
    assert {"DISC_FACE", "DISC_EDGE", "FRAGMENT_FACE", "REFRAGMENT_FACE", "BROKE_EDGE",
            "BROKE_EDGE_ANIMATION", "FORCE_COLOUR", "WALL_COLOUR", "CURVE_COLOUR",
            "COUNT_COLOUR", "NOTE_COLOUR"} <= set(PALETTE) <= set(plot.__all__)


def test_no_module_copies_a_palette_colour():
    hexes = {v.lower() for v in PALETTE.values() if v.startswith("#")}
    copies = []
    for path in PACKAGE.rglob("*.py"):
        if path == Path(plot.__file__).resolve():
            continue
        for n, line in enumerate(path.read_text().splitlines(), 1):
            found = {h.lower() for h in re.findall(r"#[0-9a-fA-F]{6}\b", line)} & hexes
            if found:
                copies.append(f"{path.relative_to(PACKAGE)}:{n}: {sorted(found)}")
    assert not copies, copies
