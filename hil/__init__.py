"""Hardware/software-in-the-loop: MAVLink links and processes (arrives with issue 5).

The only package that does I/O with other programs; nothing imports it except
the CLI.
"""
