"""The count line that trials and sweeps show on standard error."""

from __future__ import annotations

from bridge.progress import CountProgress


def test_the_line_counts_done_failed_and_running_and_ends_with_a_newline(capsys):
    bar = CountProgress(total=10, enabled=True, label="trials", done=2, failed=0, running=0)
    bar.running = 2
    bar.tick()
    bar.failed += 1
    bar.show()
    bar.close()
    err = capsys.readouterr().err
    last = err.split("\r")[-1]
    assert last.startswith("trials [#########---------------------] 3/10 trials, 1 failed, 2 running, ")
    assert err.endswith(" s\n")


def test_a_sweep_without_failures_or_children_shows_only_its_count(capsys):
    bar = CountProgress(total=4, enabled=True, label="sweep-epsilon")
    for _ in range(4):
        bar.tick()
    assert capsys.readouterr().err.split("\r")[-1].startswith("sweep-epsilon [" + "#" * 30 + "] 4/4 trials, ")


def test_disabled_it_writes_nothing(capsys):
    bar = CountProgress(total=4, enabled=False, label="x")
    bar.tick()
    bar.close()
    assert capsys.readouterr().err == ""
