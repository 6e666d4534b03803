"""``python -m handover_drake.cli``: the same as the ``handover-drake`` script."""

import sys

from handover_drake.cli.main import main

sys.exit(main())
