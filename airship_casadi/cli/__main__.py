import sys

from . import main

__all__ = []

sys.exit(main())
