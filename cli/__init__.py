"""The ``localize`` command line (installed as the ``localize_cli`` package)."""
