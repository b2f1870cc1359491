import sys

from tsunamisph.cli import main

sys.exit(main())
