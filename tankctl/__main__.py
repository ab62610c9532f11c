from tankctl.cli.main import main

raise SystemExit(main())
