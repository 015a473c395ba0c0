"""The ``fuzzyrled`` application: registers the command groups.

Start-up time matters for ``fuzzyrled --help`` and ``fuzzyrled validate``, so:

- a command's module is imported when that command runs (or when ``--help`` lists it), not when
  the application starts: :data:`COMMANDS` names the module of every command, in the order
  ``--help`` lists them, and :class:`LazyGroup` imports a module the first time one of its
  commands is looked up. ``fuzzyrled validate`` thus imports :mod:`cli.ruleset_cmds` only
  (with the shared :mod:`cli._common` and :mod:`cli._figures`; the command modules never import
  each other);
- heavy imports (numpy, matplotlib, scipy, the plant) happen inside the commands that need them;
  ``validate`` imports pydantic and PyYAML but not numpy (``tests/test_startup.py`` checks this);
- the command modules do not use ``from __future__ import annotations``: typer reads the
  signature of every command when it builds the command, and with string annotations it
  evaluates them all again (twice per command). Names that exist only for the type checker are
  quoted where they appear in annotations;
- run as a program, the application tunes the garbage collector for a short-lived process
  (:meth:`LazyGroup.main`), and loading a ruleset skips pydantic's search for plugins
  (:func:`cli._common.no_pydantic_plugins`).

A new command goes into its module's ``register`` function and into :data:`COMMANDS`
(``tests/test_startup.py`` checks that the two agree).
"""

import atexit
import gc
import importlib
from collections.abc import Iterator, MutableMapping, Sequence
from typing import Annotated, Any, Final

import typer
import typer.core
import typer.main
from typer.models import CommandInfo

from cli._common import set_debug

COMMANDS: Final[dict[str, str]] = {
    "validate": "cli.ruleset_cmds",
    "show": "cli.ruleset_cmds",
    "eval": "cli.ruleset_cmds",
    "convert": "cli.convert_cmds",
    "simulate": "cli.simulate_cmds",
    "sweep": "cli.sweep_cmds",
    "plot": "cli.view_cmds",
    "surface": "cli.view_cmds",
    "schema": "cli.schema_cmds",
    "new": "cli.new_cmds",
    "fit": "cli.fit_cmds",
    "tune": "cli.tune_cmds",
    "edit": "cli.edit_cmds",
    "studio": "cli.studio_cmds",
    "bench": "cli.bench_cmds",
    "list": "cli.list_cmds",
}
"""Command name -> the module whose ``register(app)`` adds it; in the order of ``--help``."""

GC_THRESHOLD: Final[int] = 50_000
"""Generation-0 threshold of the garbage collector when the application runs as a program."""


class _LazyCommands(MutableMapping[str, Any]):
    """The group's commands by name, each built (its module imported) when first looked up.

    The names (:data:`COMMANDS`, in order) are known without importing anything, so a misspelt
    command is still answered with the nearest names. A name missing from :data:`COMMANDS` is
    looked for in every module, so it still works (slowly); ``tests/test_startup.py`` checks that
    the table is complete.
    """

    def __init__(self) -> None:
        self._built: dict[str, Any] = {}
        self._infos: dict[str, CommandInfo] = {}
        self._imported: set[str] = set()

    def _import(self, module: str) -> None:
        if module in self._imported:
            return
        self._imported.add(module)
        registry = typer.Typer()
        importlib.import_module(module).register(registry)
        for info in registry.registered_commands:
            name = info.name or typer.main.get_command_name(getattr(info.callback, "__name__", ""))
            self._infos.setdefault(name, info)

    def __getitem__(self, name: str) -> Any:
        if name in self._built:
            return self._built[name]
        if name not in self._infos and name in COMMANDS:
            self._import(COMMANDS[name])
        if name not in self._infos:
            for module in COMMANDS.values():
                self._import(module)
        command = typer.main.get_command_from_info(
            self._infos[name],
            pretty_exceptions_short=app.pretty_exceptions_short,
            rich_markup_mode=app.rich_markup_mode,
        )
        self._built[name] = command
        return command

    def __setitem__(self, name: str, command: Any) -> None:
        self._built[name] = command

    def __delitem__(self, name: str) -> None:
        if self._infos.pop(name, None) is None and name not in self._built:
            raise KeyError(name)
        self._built.pop(name, None)

    def __iter__(self) -> Iterator[str]:
        known = dict.fromkeys([*self._infos, *self._built])
        listed = [n for n in COMMANDS if n in known or COMMANDS[n] not in self._imported]
        return iter(listed + [n for n in known if n not in COMMANDS])

    def __len__(self) -> int:
        return sum(1 for _ in self)


class LazyGroup(typer.core.TyperGroup):
    """The application's command group, whose commands are built on first use."""

    def __init__(self, **attrs: Any) -> None:
        super().__init__(**attrs)
        commands = _LazyCommands()
        commands.update(self.commands)
        self.commands = commands

    def main(
        self,
        args: Sequence[str] | None = None,
        prog_name: str | None = None,
        complete_var: str | None = None,
        standalone_mode: bool = True,
        windows_expand_args: bool = True,
        **extra: Any,
    ) -> Any:
        """Run the application; as a program (arguments from ``sys.argv``), tune the collector.

        A command's start-up (typer, pydantic, the ruleset model and its validator) creates tens
        of thousands of long-lived objects and little garbage. With the default threshold (700
        allocations) the garbage collector walks the young ones about 70 times in a
        ``fuzzyrled validate`` run (10 ms), and at exit the interpreter collects and frees them
        all, nearly all of them in reference cycles (classes, functions, modules): 35 ms more,
        for memory the system reclaims anyway. Run as a program, the first collection therefore
        waits for :data:`GC_THRESHOLD` allocations, and the last exit handler freezes the
        objects (``gc.freeze``), so that the final collection leaves them to the system. Objects
        in reference cycles are then not finalised at exit, which the commands do not need: they
        close their files in ``with`` blocks, and stdout and stderr are flushed as always.
        Called from Python with explicit arguments (tests, ``CliRunner``), nothing changes.
        """
        if args is None:
            gc.set_threshold(GC_THRESHOLD, *gc.get_threshold()[1:])
            atexit.register(gc.freeze)
        return super().main(
            args, prog_name, complete_var, standalone_mode, windows_expand_args, **extra
        )


app = typer.Typer(
    name="fuzzyrled",
    help="Fuzzy rulesets in YAML: validate, inspect, evaluate; simulate the RLED arm.",
    cls=LazyGroup,
    no_args_is_help=True,
    add_completion=True,  # --install-completion / --show-completion (bash, zsh, fish, PowerShell)
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # plain click help: importing rich's renderer costs ~0.1 s per start
    context_settings={"help_option_names": ["-h", "--help"]},  # inherited by every command
)


def _print_version(value: bool) -> None:
    if value:
        from fuzzyrled import __version__

        typer.echo(f"fuzzyrled {__version__}")
        raise typer.Exit()


@app.callback()
def _main(
    debug: Annotated[
        bool, typer.Option("--debug", help="Show a traceback for input errors too.")
    ] = False,
    version: Annotated[
        bool,
        typer.Option(
            "--version", callback=_print_version, is_eager=True, help="Print the version and exit."
        ),
    ] = False,
) -> None:
    set_debug(debug)


if __name__ == "__main__":  # pragma: no cover
    app()
