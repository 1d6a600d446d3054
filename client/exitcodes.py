"""The command line's conventions, for every zenstage command, the STL runner and the LTL phase
(one place, every layer uses it): exit codes, the user-error type whose message is the one line a
command prints, and library wording put in command-line terms."""

#: a run went wrong (a controller raised, a server died mid-run)
EXIT_RUN_ERROR = 1
#: the user's input was wrong: an option, a file, an endpoint (one line on stderr)
EXIT_USER_ERROR = 2
#: stopped by Ctrl-C (128 + SIGINT, as a shell reports it)
EXIT_INTERRUPTED = 130


class UserError(ValueError):
    """A bad option or file: its message is the one line a command prints."""


def for_cli(message: str) -> str:
    """A library message as the command line says it (``robot=NAME`` is ``--robot NAME``)."""
    return message.replace("robot=NAME", "--robot NAME")
