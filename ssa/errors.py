"""Exceptions that the CLI maps to exit codes."""


class InputError(ValueError):
    """Bad user input (scenario, recording, command-line value): the CLI exits 2.

    The message names the field (a dotted path where there is one), the value given and
    what was expected; it is shown to the user as is, without a traceback.
    """


class ModelError(InputError):
    """A run the scenario's own model cannot continue (an observation that every state its
    belief allows rules out): the CLI exits 2; the message names the step, cell and sensor."""
