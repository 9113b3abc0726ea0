"""`gesture-study serve BATCH`: the study server (`study.server`): the batch's pages, videos and
submissions on the web, slots handed out under leases, everything in a database."""

from __future__ import annotations

import os
from pathlib import Path

from core.errors import UserError

ADMIN_TOKEN_VARIABLE = "GESTURE_STUDY_ADMIN_TOKEN"  # the admin page's token, if not a new one each start


def add_commands(commands, common) -> None:
    serve = commands.add_parser("serve", parents=[common], help="the study server: pages, slots, submissions")
    serve.add_argument("batch", type=Path, help="the batch folder (batch build)")
    serve.add_argument("--db", default=None, metavar="URL",
                       help="postgresql://USER@HOST/DATABASE (default: SQLite in the batch folder)")
    serve.add_argument("--host", default="127.0.0.1",
                       help="the address to listen on (default 127.0.0.1; behind a TLS reverse proxy for the public)")
    serve.add_argument("--port", type=int, default=8000, help="the port (default 8000)")
    serve.add_argument("--processes", type=int, default=1, metavar="N",
                       help="server processes sharing the port (default 1; more need --db postgresql://...)")
    serve.add_argument("--local", action="store_true",
                       help="a lab pilot: anyone opening /start takes a slot (?participant=ID names them) and ends on "
                            "the thank-you page, whatever the batch's platform")
    serve.add_argument("--places-per-address", type=int, default=None, metavar="N",
                       help="new places one address may take in an hour (default 3; 0: no limit; a pilot: none)")
    serve.add_argument("--places-per-minute", type=int, default=None, metavar="N",
                       help="new places everyone together may take in a minute (default 300; 0: no limit)")
    serve.set_defaults(run=_run_serve)


def _run_serve(args) -> None:
    from study.server.run import serve

    if not 0 <= args.port <= 65535:
        raise UserError(f"--port must be 0 to 65535, not {args.port}")
    if not 1 <= args.processes <= 64:
        raise UserError(f"--processes must be 1 to 64, not {args.processes}")
    from dataclasses import replace

    from study.server.limits import NO_LIMITS, ArrivalLimits

    given = {"per_address": getattr(args, "places_per_address", None),
             "per_minute": getattr(args, "places_per_minute", None)}
    for key, value in given.items():
        if value is not None and not 0 <= value <= 1_000_000:
            raise UserError(f"--places-{key.replace('_', '-')} must be 0 to 1000000, not {value}")
    base = NO_LIMITS if args.local else ArrivalLimits()
    limits = replace(base, **{k: v for k, v in given.items() if v is not None})
    serve(args.batch, args.db, args.host, args.port, os.environ.get(ADMIN_TOKEN_VARIABLE), local=args.local,
          processes=args.processes, limits=limits, token_variable=ADMIN_TOKEN_VARIABLE)
