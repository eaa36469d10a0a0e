"""``python -m arm_selforg`` is the ``arm_selforg`` command."""
import sys

from .cli import main

sys.exit(main())
