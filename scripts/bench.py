#!/usr/bin/env python3
"""The performance figures (issue 7); same as ``tankctl bench``. ``--quick`` for a short run."""

from tankctl.cli.bench import main

raise SystemExit(main())
