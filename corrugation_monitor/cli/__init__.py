"""Command-line tools: ``predict`` (one operating state) and ``growth_map`` (speed x wavelength).

Both exit with status 0 on success and 2 with one line on stderr for any bad input (argument,
preset, file); see ``docs/cli.md``. Shared argument handling lives in :mod:`.common`.
"""
