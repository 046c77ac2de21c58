import sys

from granflow.cli import main

sys.exit(main())
