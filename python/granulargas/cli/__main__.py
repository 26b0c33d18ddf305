"""``python -m granulargas.cli``, as ``python -m granulargas``."""

import sys

from granulargas.cli import main

sys.exit(main())
