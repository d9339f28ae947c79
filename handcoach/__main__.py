from handcoach.cli import main

raise SystemExit(main())
