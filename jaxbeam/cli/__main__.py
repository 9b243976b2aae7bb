"""``python -m jaxbeam.cli``: the command line."""

import sys

from jaxbeam.cli.main import main

sys.exit(main())
