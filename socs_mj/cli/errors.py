"""The error every `socs` command raises for bad input; main() turns it into one line on
stderr and exit code 2."""


class InputError(Exception):
    """Bad input from the user: reported in one line, exit code 2."""
