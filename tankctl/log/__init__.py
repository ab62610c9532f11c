"""The MCAP run log (docs/log-format.md): schemas, the writer, reading runs back."""
