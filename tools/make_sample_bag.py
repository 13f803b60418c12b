#!/usr/bin/env python3
"""Write the sample run (bags/sample_run), the seeded scenario of docs/sample_run.md.

    python tools/make_sample_bag.py bags/sample_run

Same seed, same bag, byte for byte (with the same rosbags version: its name is in the MCAP
header). The scenario itself lives in corrugation_monitor/replay/sample.py, where the
benchmark and the tests can build it too.
"""

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from corrugation_monitor.replay.sample import main  # noqa: E402

if __name__ == "__main__":
    sys.exit(main())
