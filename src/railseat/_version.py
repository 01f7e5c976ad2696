"""The version of railseat: the one place it is written (pyproject.toml reads it from here).

A plain string rather than the installed package's metadata: reading that imports
importlib.metadata at every start (about 0.04 s), and an editable install's metadata keeps
the version of the day it was installed."""

__version__ = "0.16.0"
