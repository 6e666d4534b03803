"""Sub-commands of ``handover-drake`` (one module each, see :mod:`handover_drake.cli`)."""
