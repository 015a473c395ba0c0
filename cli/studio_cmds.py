"""``fuzzyrled studio``: edit a ruleset in the browser (live surface, rule viewer, replay)."""

import ipaddress
import secrets
import socket
import threading
import webbrowser
from pathlib import Path
from typing import Annotated

import typer

from cli._common import EXIT_USAGE, fail, no_pydantic_plugins, user_errors


def register(app: typer.Typer) -> None:
    """Add this group's commands to ``app``."""
    app.command("studio")(studio)


def _is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


def _bind(host: str, port: int) -> socket.socket:
    """A listening socket (``port`` 0: a free one), or a clear message when it cannot be had."""
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((host, port))
    except OSError as exc:
        sock.close()
        fail(f"--host {host} --port {port}: cannot listen there ({exc.strerror or exc})")
    sock.listen(128)
    return sock


def studio(
    ruleset: Annotated[
        str,
        typer.Argument(help="Ruleset file (YAML, FLL, FIS, FCL), a built-in name, or 'new'."),
    ] = "new",
    port: Annotated[
        int, typer.Option("--port", min=0, max=65535, help="Port (0: any free port).")
    ] = 0,
    host: Annotated[
        str, typer.Option("--host", help="Address to listen on (default: this machine only).")
    ] = "127.0.0.1",
    no_browser: Annotated[
        bool, typer.Option("--no-browser", help="Print the URL; do not open a browser.")
    ] = False,
) -> None:
    """Edit a ruleset in the browser: terms, rules, live surface and rule viewer, replay, save."""
    try:
        import uvicorn

        from fuzzyrled.studio.server import create_app
    except ImportError as exc:
        fail(
            f"the studio needs Starlette and uvicorn ({exc.name} is missing): "
            'pip install "fuzzyrled[studio]"',
            EXIT_USAGE,
        )
    from fuzzyrled.studio.session import open_session

    with user_errors(), no_pydantic_plugins():
        session = open_session(ruleset, Path.cwd())
    if not _is_loopback(host):
        typer.echo(
            f"warning: listening on {host}, not only on this machine: anyone who can reach it "
            "and has the URL can read and write the ruleset",
            err=True,
        )
    token = secrets.token_urlsafe(24)
    sock = _bind(host, port)
    shown = f"[{host}]" if ":" in host else host
    url = f"http://{shown}:{sock.getsockname()[1]}/?token={token}"
    typer.echo(f"fuzzyrled studio: editing {session.display} (saves to {session.target})")
    typer.echo(f"  open {url}")
    typer.echo("  Ctrl-C stops it")
    config = uvicorn.Config(create_app(session, token), log_level="warning", lifespan="off")
    server = uvicorn.Server(config)
    if not no_browser:
        threading.Timer(0.5, webbrowser.open, args=(url,)).start()
    try:
        server.run(sockets=[sock])
    except KeyboardInterrupt:  # uvicorn re-raises the Ctrl-C it handled, once it has shut down
        pass
    finally:
        sock.close()
    typer.echo("fuzzyrled studio: stopped")
