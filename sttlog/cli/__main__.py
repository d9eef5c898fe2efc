"""``python -m sttlog.cli ...``: the same as the ``sttlog`` command."""

from sttlog.cli import main

main(prog_name="sttlog")
