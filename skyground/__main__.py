"""``python -m skyground``: the skyground command (what ``skyground trials`` starts for each trial).

A stop signal while its modules are still being imported (1-4 s on a loaded 2-core
machine) ends it with one line and exit 1 (:func:`bridge.stop_signals.stopped_while_starting`)
instead of a KeyboardInterrupt traceback or SIGTERM's default action.
"""
import sys

from bridge.stop_signals import handling, stopped_while_starting

with handling(stopped_while_starting):
    from skyground.cli import main

sys.exit(main())
