"""``python -m granulargas``."""

import sys

from .cli import main

sys.exit(main())
