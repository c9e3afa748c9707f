"""The ``visway`` command line: every command body lives here; the library never prints."""

from visway.cli.main import main

__all__ = ["main"]
