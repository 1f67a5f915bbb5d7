"""``python -m shadelab``: the command line (:func:`shadelab.cli.main`)."""

from .cli import main

raise SystemExit(main())
