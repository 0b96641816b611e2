"""python -m bridge: the skyground command."""
import sys

from bridge.cli import main

sys.exit(main())
