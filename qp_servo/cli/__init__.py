"""The ``qp-servo`` command line: one module per command, over the public API
(:mod:`.main` parses and dispatches; :mod:`.entry` is the console script's entry)."""
