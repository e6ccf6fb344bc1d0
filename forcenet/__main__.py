import sys

from forcenet.cli import main

sys.exit(main())
