import sys

from dcc.driver import main

sys.exit(main())
