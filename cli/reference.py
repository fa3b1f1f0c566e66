"""The CLI reference page of the docs, generated from the typer app itself."""

from __future__ import annotations

from typing import Any

import typer

from cli.main import app


def command_tree() -> Any:
    """The `ngsim` command group (the same object the console script runs)."""
    return typer.main.get_command(app)


def commands() -> dict[str, Any]:
    """Every `ngsim` subcommand by name, in the app's order."""
    return dict(command_tree().commands)


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def _default(param: Any) -> str:
    if param.required:
        return "required"
    value = param.default
    if getattr(param, "is_flag", False):
        return "on" if value else ""
    if value is None or value == () or value == []:
        return ""
    if isinstance(value, (list, tuple)):
        return " ".join(str(v) for v in value)
    return str(getattr(value, "value", value))


def _names(param: Any) -> str:
    if param.param_type_name == "argument":
        return f"`{param.name.upper()}`" + (" ..." if param.nargs == -1 else "")
    return ", ".join(f"`{n}`" for n in [*param.opts, *param.secondary_opts])


def command_section(name: str, command: Any) -> str:
    """One command's section: its help, then a table of its arguments and options."""
    lines = [f"## `ngsim {name}`", "", _cell(command.help or ""), ""]
    rows = []
    for param in command.params:
        kind = "argument" if param.param_type_name == "argument" else param.bare_type()
        help_text = getattr(param, "help", None) or ""
        rows.append(
            f"| {_names(param)} | `{kind}` | {_cell(_default(param))} | {_cell(help_text)} |"
        )
    if rows:
        lines += ["| name | type | default | meaning |", "| --- | --- | --- | --- |", *rows, ""]
    return "\n".join(lines)


def cli_reference() -> str:
    """Every `ngsim` command with its arguments and options, in the app's order."""
    parts = [f"`ngsim`: {_cell(command_tree().help or '')}", ""]
    parts += [command_section(name, command) for name, command in commands().items()]
    return "\n".join(parts)
