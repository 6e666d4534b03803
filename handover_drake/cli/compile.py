"""``handover-drake compile``: compile the controllers' Numba kernels once, ahead of a run.

The contact controller's tick, the eq. (27) solver's fast path and the IK's solve are compiled
with Numba on first use, about 15 s once per install, then cached next to the sources; without
this command the first simulation pays that at its first IK tick and its first contact tick,
which looks like a stall of its progress bar.  ``make`` runs it after installing.

It deletes every cache first (:func:`~handover_drake.kernel_mode.clear_caches`), so that what
it leaves is compiled from the sources as they are now, whatever was edited since (a kernel's
cache does not notice an edit of another module whose kernels it calls).  With
``HANDOVER_DRAKE_KERNELS=reference`` there is nothing to compile, and the caches are left alone.
"""

from handover_drake.handover.kernels import load_compiled_kernels


def register(subparsers):
    parser = subparsers.add_parser(
        "compile", help="compile the controllers' Numba kernels now, from scratch (once per install; make does it)")
    parser.set_defaults(func=run)


def run(args) -> int:
    from handover_drake import kernel_mode

    if not kernel_mode.COMPILED:
        print(f"{kernel_mode.ENVIRONMENT_VARIABLE}={kernel_mode.MODE}: the kernels run uncompiled, nothing to compile")
        return 0
    removed = kernel_mode.clear_caches()
    seconds = load_compiled_kernels()
    print(f"controller kernels ready in {seconds:.1f} s (cached for later runs; {removed} old cache files deleted)")
    return 0
