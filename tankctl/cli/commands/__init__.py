"""One module per ``tankctl`` subcommand."""
