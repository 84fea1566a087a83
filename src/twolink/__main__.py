"""``python -m twolink``: the command line."""

import sys

from twolink.cli import main

sys.exit(main())
