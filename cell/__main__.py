"""`python -m cell ...` is `cell ...`."""

import sys

from .cli import main

sys.exit(main())
