"""The command line: entry point, subcommands, the run session's screen half, bench."""
