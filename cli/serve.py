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
    serve.set_defaults(run=_run_serve)


def _run_serve(args) -> None:
    from study.server.run import serve

    if not 0 <= args.port <= 65535:
        raise UserError(f"--port must be 0 to 65535, not {args.port}")
    if not 1 <= args.processes <= 64:
        raise UserError(f"--processes must be 1 to 64, not {args.processes}")
    serve(args.batch, args.db, args.host, args.port, os.environ.get(ADMIN_TOKEN_VARIABLE), local=args.local,
          processes=args.processes)
