from cbmc.cli import main

raise SystemExit(main())
