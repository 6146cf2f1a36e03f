"""``python -m cli COMMAND ...``: the `radiosity` command (cli/main.py)."""

from cli.main import run

run()
