"""The `gesture-study` command line: one entry point, each step also a Python function.

One module per command group (`cli.demo`, `cli.corpus`, `cli.study`, `cli.serve`, `cli.robot`,
`cli.figures`, `cli.model`, `cli.stimulus`, `cli.analyze`: `GROUPS`, the order `--help` lists
them in), options they share in `cli.options`. Mistakes
a user can fix end with a one-line message naming the fix and exit code 2; `--debug` shows the
traceback instead. A library error names the parameter at fault (`core.errors.UserError`); here it
names the command's flag: the option of that name, or the command's own `flags` for a parameter
whose flag is named otherwise.
"""

from __future__ import annotations

import argparse
import os
import signal
import sys
import threading
import warnings

from cli import analyze, corpus, demo, figures, model, robot, serve, stimulus, study
from cli.options import PARAMETER_DESTS
from core.errors import UserError, UserNotice

GROUPS = (demo, corpus, study, serve, robot, figures, model, stimulus, analyze)  # the order `--help` lists them in


def build_parser() -> argparse.ArgumentParser:
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show the full traceback of an error")
    parser = argparse.ArgumentParser(
        prog="gesture-study",
        description="Co-speech gesture user studies end to end (Yoon et al., ICRA 2019, re-implemented).",
        parents=[common],
    )
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for group in GROUPS:
        group.add_commands(commands, common)
    for leaf in _leaves(parser):  # each command knows its own flags, to name them in errors
        options = {a.dest: a.option_strings[-1] if a.option_strings else a.dest.upper() for a in leaf._actions}
        leaf.set_defaults(options=options)
    return parser


def _leaves(parser: argparse.ArgumentParser):
    subcommands = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    if not subcommands:
        yield parser
    for action in subcommands:
        for sub in action.choices.values():
            yield from _leaves(sub)


def flag_for(args, param: str | None) -> str | None:
    """The command's flag for a library parameter: its own `flags`, else the option of that name
    (or of the name `PARAMETER_DESTS` gives it); None when the command has none."""
    if param is None:
        return None
    options = getattr(args, "options", {})
    return getattr(args, "flags", {}).get(param) or options.get(param) or options.get(PARAMETER_DESTS.get(param, ""))


def _terminated(signum, frame):
    raise KeyboardInterrupt  # SIGTERM unwinds like Ctrl-C, so every temporary file is removed


def _stdout_closed() -> bool:
    """Whether standard output's reader has gone; if so, later writes (the flush at exit) go nowhere."""
    import select

    try:
        poll = select.poll()
        poll.register(sys.stdout.fileno(), select.POLLOUT)
        closed = any(events & select.POLLERR for _, events in poll.poll(0))  # a pipe without a reader
    except (AttributeError, OSError, ValueError):  # no poll (Windows), or stdout replaced by an object
        return False
    if closed:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
    return closed


def main(argv: list[str] | None = None) -> int:
    from analysis.errors import AnalysisError

    parser = build_parser()
    args = parser.parse_args(argv)
    debug = getattr(args, "debug", False)
    on_main_thread = threading.current_thread() is threading.main_thread()
    previous_handler = signal.signal(signal.SIGTERM, _terminated) if on_main_thread else None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("default", UserNotice)
            others = warnings.showwarning

            def show(message, category, *where, **options):  # a notice for the user is one plain line
                if issubclass(category, UserNotice):
                    print(f"gesture-study: warning: {message}", file=sys.stderr)
                else:
                    others(message, category, *where, **options)

            warnings.showwarning = show
            code = args.run(args)
    except UserError as err:
        if debug:
            raise
        print(f"gesture-study: error: {err.render(flag_for(args, err.param))}", file=sys.stderr)
        return 2
    except AnalysisError as err:
        if debug:
            raise
        print(f"gesture-study: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("gesture-study: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        if not _stdout_closed():
            raise  # another pipe (a child process's) broke: a fault, not the reader going away
        return 128 + signal.SIGPIPE  # the reader stopped reading (`| head`): stop as a Unix tool does, quietly
    finally:
        if previous_handler is not None:
            signal.signal(signal.SIGTERM, previous_handler)
    return code or 0


if __name__ == "__main__":
    sys.exit(main())
