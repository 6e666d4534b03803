"""The exception that means "the user's input is wrong", as opposed to a bug.

:class:`InputError` is raised where input is parsed or checked: a scenario file
(:mod:`handover_drake.scenario_file`), a recording, a command-line value.  The command line
(:mod:`handover_drake.cli.main`) prints it as one line, ``handover-drake COMMAND: error: ...``,
with exit status 2 and no traceback; any other exception keeps its traceback, because it is a
bug to fix (or an input check still to add).

It subclasses ValueError, so code that already catches ValueError around a loader keeps working.
"""


class InputError(ValueError):
    """Bad user input; the message names the file and/or the field (e.g. ``s.yaml: mocap.rate ...``)."""
