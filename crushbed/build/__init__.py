"""Deprecated: `crushbed.build` is now `crushbed.scenes` (issue 24: tools that skip build/
folders did not see it). `import crushbed.build.scene` and the like still work, with a
DeprecationWarning, and give the same modules as crushbed.scenes.*."""

from __future__ import annotations

import importlib
import sys
import warnings

warnings.warn("crushbed.build is now crushbed.scenes; import from crushbed.scenes",
              DeprecationWarning, stacklevel=2)

for _name in ("builder", "checks", "dense", "generate", "microscenes", "scene"):
    sys.modules[f"{__name__}.{_name}"] = importlib.import_module(f"crushbed.scenes.{_name}")
