"""Experiments built on the runtime and the batch simulator: reproduce, studies, reports."""
