"""One module per command group of the ``lilac`` CLI."""
