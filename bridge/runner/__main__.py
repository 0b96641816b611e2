"""``python -m bridge.runner``: one participant process (docs/multihost.md)."""

import sys

from bridge.runner.process import main

sys.exit(main())
