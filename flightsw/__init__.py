"""Flight software: the peak-hold deployment trigger (pure, stdlib only, no I/O).

The trigger itself arrives with issue 3; this package exists now so the import
rule (``flightsw`` imports only the standard library) is enforced from the start.
"""
