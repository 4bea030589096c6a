"""``python -m dele.collect``: the command line (:func:`dele.collect.cli.main`)."""

import sys

from .cli import main

sys.exit(main())
