"""``python -m bicycle_mb``: the ``bicycle-mb`` command line, as a process
(:func:`bicycle_mb.cli.process_exit.run`: its exit status, without the interpreter's teardown)."""

from .cli.process_exit import run

run()
