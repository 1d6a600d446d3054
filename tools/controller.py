"""``zenstage run FILE.py|stl``: a controller connected to a server.

A controller file defines ``main(client, args)`` (checked before anything connects) and may
declare options of its own with ``add_arguments(parser)``: the runner builds one parser from the
options every controller gets (:func:`add_controller_options`) and the hook's, so an option
neither declares is refused in one line. ``stl`` is the paper's controller
(``client/stl/run.py``, whose parser holds its own options).
"""

from __future__ import annotations

import argparse
import sys

from ..client.exitcodes import EXIT_USER_ERROR, for_cli
from ..client.options import count, positive_seconds, seed_int


def _fail(message: str) -> int:
    print(f"zenstage run: {message}", file=sys.stderr)
    return EXIT_USER_ERROR


def _load_controller(path: str):
    """The controller module at ``path``, or the one line that says why it is not one."""
    import importlib.util
    import inspect

    spec = importlib.util.spec_from_file_location("zenstage_controller", path)
    if spec is None or not path.endswith(".py"):
        return None, f"{path}: expected a Python file defining main(client, args)"
    try:
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    except FileNotFoundError:
        return None, f"{path}: no such file"
    except SyntaxError as e:
        return None, f"{path}:{e.lineno}: {e.msg}"
    except ImportError as e:
        return None, f"{path}: {e}"
    main = getattr(module, "main", None)
    if not callable(main):
        return None, f"{path}: defines no main(client, args)"
    try:
        inspect.signature(main).bind(None, None)
    except TypeError:
        return None, f"{path}: main{inspect.signature(main)} must take (client, args)"
    except ValueError:  # no signature to read (a builtin): let the call say
        pass
    return module, None


def _controller_parser(args: argparse.Namespace, module) -> argparse.ArgumentParser:
    """The run options and those the controller declares through its optional hook
    ``add_arguments(parser)``; what neither declares is refused."""
    u = args.parser
    p = type(u)(
        prog=f"zenstage run {args.controller}",
        add_help=False,
        description=(module.__doc__ or "").strip().split("\n\n")[0] or None,
        formatter_class=u.formatter_class,
    )
    add_controller_options(p)
    hook = getattr(module, "add_arguments", None)
    if callable(hook):
        hook(p)
    return p


def main(args: argparse.Namespace) -> int:
    """The ``zenstage run`` entry (options from commands.py)."""
    from ..proxies import PlayerClient, PlayerError

    path = args.controller
    if path == "stl":  # the paper's controller: zenstage run stl --genome FILE ...
        if args.show_help:  # the STL controller's options follow the run options
            from ..client.stl.run import parser as stl_parser

            args.parser.print_help()
            print()
            stl_parser().print_help()
            return 0
        from ..client.stl.run import main as stl_main

        return stl_main(args)
    if path is None:
        if args.show_help:
            args.parser.print_help()
            return 0
        return _fail("give a controller (PATH.py or stl; see zenstage run --help)")
    module, why = _load_controller(path)
    if module is None:
        if args.show_help:
            args.parser.print_help()
            return 0
        return _fail(why)
    try:
        parser = _controller_parser(args, module)
    except (argparse.ArgumentError, TypeError, ValueError) as e:
        return _fail(f"{path}: add_arguments(parser): {e}")
    if args.show_help:
        parser.print_help()
        return 0
    parser.parse_args(args.extra, namespace=args)  # the controller's own; unknown: exit 2
    try:
        client = PlayerClient(
            robot=args.robot,
            connect=args.connect,
            name=args.name,
            timeout=args.timeout,
            zenoh_config=args.zenoh_config,
        )
    except PlayerError as e:
        print(f"zenstage: {for_cli(e.GetErrorStr())}", file=sys.stderr)
        return EXIT_USER_ERROR
    try:
        rc = module.main(client, args)
    except PlayerError as e:
        print(f"zenstage: {e}", file=sys.stderr)
        return 1
    finally:
        client.close()
    return int(rc or 0)


def add_controller_options(u: argparse.ArgumentParser) -> None:
    """The options every controller gets (``zenstage run``)."""
    u.add_argument(
        "-h", "--help", action="store_true", dest="show_help", help="show this help and exit"
    )
    u.add_argument("--robot", help="robot name (none given: the only robot)")
    u.add_argument("--connect", help="server endpoint (none given: tcp/127.0.0.1:7447)")
    u.add_argument("--name", help="server name (key prefix) if several share the endpoint")
    u.add_argument(
        "--timeout", type=positive_seconds, default=2.0, help="seconds to find the server"
    )
    u.add_argument("--zenoh-config", help="a Zenoh JSON5 config file (credentials, TLS)")
    u.add_argument("--steps", type=count, default=0, help="stop after this many steps (0: episode)")
    u.add_argument("--seed", type=seed_int, default=0, help="seed for the controller's own choices")
