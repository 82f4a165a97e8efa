"""`python -m maizedem.calibrate ...`: the calibration's command line (cli.main)."""

import sys

from .cli import main

sys.exit(main())
