"""The ``fuzzyrled`` command-line application."""
