"""`python -m crushbed.cli ...` is `crushbed ...`."""

import sys

from crushbed.cli import main

sys.exit(main())
