"""`python -m motionprior ...` (what `torchrun -m motionprior train ...` runs on each rank)."""

import sys

from motionprior.cli.main import main

sys.exit(main())
