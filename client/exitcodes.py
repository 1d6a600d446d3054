"""The exit codes of every zenstage command and controller (one place, both layers use it)."""

#: a run went wrong (a controller raised, a server died mid-run)
EXIT_RUN_ERROR = 1
#: the user's input was wrong: an option, a file, an endpoint (one line on stderr)
EXIT_USER_ERROR = 2
#: stopped by Ctrl-C (128 + SIGINT, as a shell reports it)
EXIT_INTERRUPTED = 130
