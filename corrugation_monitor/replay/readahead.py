"""``python -m corrugation_monitor.replay.readahead SPEC``: the reading process of
:func:`corrugation_monitor.replay.reader.read_ahead` (a module of its own so that running it
does not re-execute reader.py)."""

from .reader import read_ahead_main

if __name__ == "__main__":
    raise SystemExit(read_ahead_main())
