"""``python -m parawrist``: the same as the ``parawrist`` command."""

import sys

from .cli import main

sys.exit(main())
