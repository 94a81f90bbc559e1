"""A writer killed with SIGKILL leaves a bag that rosbags (and our reader) still read."""

from __future__ import annotations

import signal
import subprocess
import time

import pytest

from bag_helpers import HERE, python_env, read_with_rosbags, run_python
from cdpr_stability.bag import BagReader

FLUSH_PERIOD = 0.2


@pytest.mark.timeout(60)
@pytest.mark.parametrize("max_bag_size", [0, 16 * 1024], ids=["one-file", "split"])
def test_sigkill_loses_at_most_the_last_flush_period(tmp_path, ros_env, max_bag_size):
    bag = tmp_path / "crash"
    proc = run_python(
        [HERE / "crash_writer_script.py", bag, FLUSH_PERIOD, max_bag_size],
        python_env(ros_env), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    written: list[tuple[int, float]] = []
    try:
        assert proc.stdout is not None
        start = None
        for line in proc.stdout:
            _, index, when = line.split()
            written.append((int(index), float(when)))
            start = start or time.monotonic()
            if time.monotonic() - start > 1.5:
                break
        killed_at = time.monotonic()
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.kill()
        proc.wait(timeout=10)
    assert proc.returncode == -signal.SIGKILL, proc.stderr.read() if proc.stderr else ""
    assert len(written) > 200

    _, messages, _ = read_with_rosbags(bag)
    recorded = [int(m[3].data[:8]) for m in messages]
    # a prefix of what was written, in order, without duplicates
    assert recorded == list(range(len(recorded)))
    # every message older than one flush period (plus scheduling slack) made it
    old_enough = [i for i, when in written if when < killed_at - FLUSH_PERIOD - 0.15]
    assert old_enough, "test ran too briefly"
    assert len(recorded) > max(old_enough), (len(recorded), max(old_enough), len(written))
    if max_bag_size:
        assert len(list(bag.glob("*.mcap"))) >= 2

    # our own reader agrees
    with BagReader(bag) as reader:
        ours = [int(m.data[8:16]) for m in reader.messages()]  # after CDR header + string length
    assert ours[: len(recorded)] == recorded
