"""``python -m handctl`` is the ``handctl`` console script."""

import sys

from .cli import main

sys.exit(main())
