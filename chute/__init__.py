"""The ``chute`` command line: the only module that formats output and exits."""
