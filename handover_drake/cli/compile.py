"""``handover-drake compile``: compile the controllers' Numba kernels once, ahead of a run.

The contact controller's tick, the eq. (27) solver's fast path and the IK's solve are compiled
with Numba on first use, about 15 s once per install, then cached next to the sources; without
this command the first simulation pays that at its first IK tick and its first contact tick,
which looks like a stall of its progress bar.  ``make`` runs it after installing.
"""

from handover_drake.handover.kernels import load_compiled_kernels


def register(subparsers):
    parser = subparsers.add_parser(
        "compile", help="compile the controllers' Numba kernels now (once per install; make does it)")
    parser.set_defaults(func=run)


def run(args) -> int:
    seconds = load_compiled_kernels()
    print(f"controller kernels ready in {seconds:.1f} s (cached for later runs)")
    return 0
