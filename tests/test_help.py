"""Every subcommand's --help (and each study's) speaks to a user: it cites the thesis's
sections and figures, never the project's own specification ("SPEC 9")."""

from __future__ import annotations

import contextlib
import io
import re

import pytest

from crushbed import studies
from crushbed.cli import COMMANDS, main


def help_text(argv: list[str]) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.suppress(SystemExit):
        main(argv)
    return out.getvalue()


@pytest.mark.parametrize("argv", [["--help"]] + [[c, "--help"] for c in COMMANDS]
                         + [["study", s, "--help"] for s in studies.STUDIES])
def test_help_cites_no_internal_spec(argv):
    text = help_text(argv)
    assert text.strip(), f"{argv}: no help printed"
    assert not re.search(r"\bSPEC\b", text), f"{' '.join(argv)}: {text}"
