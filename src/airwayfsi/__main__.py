"""``python -m airwayfsi`` runs the command line (:mod:`airwayfsi.cli`)."""

from .cli import app

app(prog_name="airwayfsi")
