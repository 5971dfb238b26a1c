"""Ray survives a lost node: a real two-node Ray cluster in a loopback-only network
namespace loses one worker node mid-campaign, and the campaign still ends with every
trial exactly once (tests/acceptance/ray_lost_node.py does the work)."""

import subprocess
import sys
from pathlib import Path

import pytest


@pytest.mark.slow
def test_ray_campaign_survives_losing_a_node():
    """A CPU-less head and two 1-CPU nodes; one worker node removed once 3 part files are
    written: collect exits 0 with 48 rows and 48 unique trial ids (minutes on a busy
    2-core machine, hence slow)."""
    pytest.importorskip("ray", reason="ray is in the test extras; install with .[test]")
    from loopback import unavailable

    if (why := unavailable()) is not None:
        pytest.skip(why)
    script = Path(__file__).with_name("ray_lost_node.py")
    done = subprocess.run([sys.executable, str(script), "--repetitions", "1"], capture_output=True,
                          text=True, timeout=1800)
    assert done.returncode == 0 and "PASS" in done.stdout, done.stdout[-3000:]
    assert "48 rows, 48 unique trial ids of 48" in done.stdout, done.stdout[-3000:]
