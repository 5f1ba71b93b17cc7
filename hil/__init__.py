"""Hardware/software-in-the-loop: MAVLink 2 links, the flight-computer and simulator
processes, lockstep, .tlog recording and replay (``docs/hil.md``).

The only package that does I/O with other programs; nothing imports it except
the CLI.
"""
