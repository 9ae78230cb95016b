"""`python -m crushbed.cli ...` is `crushbed ...`."""

from crushbed.cli import console

console()
