import sys

from brdffit.cli.main import main

sys.exit(main())
