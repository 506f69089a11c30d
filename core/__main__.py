"""`python -m core SUBCOMMAND ...`: see core/cli.py."""
import sys

from .cli import main

sys.exit(main())
