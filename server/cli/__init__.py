"""The ``rover`` command line."""
