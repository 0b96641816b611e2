"""Exit codes of every skyground command and process: the CLI, a run, a participant."""

EXIT_OK = 0
EXIT_FAILED = 1  # the run failed: a participant crashed, hung or left, or the coordinator is gone
EXIT_BAD_INPUT = 2  # a bad scenario, parameter or option: nothing was run
