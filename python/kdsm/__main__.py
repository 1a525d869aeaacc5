"""`python -m kdsm` is the `kdsm` command."""
import sys

from kdsm.cli import main

sys.exit(main())
