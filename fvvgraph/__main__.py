import sys

from fvvgraph.cli import main

sys.exit(main())
