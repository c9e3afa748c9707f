"""Benchmarks of visway (``make bench``); not collected by ``make test``."""
