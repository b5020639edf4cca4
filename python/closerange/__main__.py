import sys

from closerange.cli import main

sys.exit(main())
