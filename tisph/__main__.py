import sys

from tisph.cli import main

sys.exit(main())
