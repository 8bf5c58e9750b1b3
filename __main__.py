"""``python -m dhscope``: the same as the ``dhscope`` console script."""

import sys

from dhscope.app.cli import main

sys.exit(main())
