"""``python -m bendbench`` runs the command line."""

import sys

from bendbench.cli import main

sys.exit(main())
