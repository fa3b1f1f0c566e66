"""The CLI reference page of the docs, generated from the typer app itself."""

from __future__ import annotations

import click
import typer

from cli.main import app


def command_tree() -> click.Group:
    """The `ngsim` command as click sees it (the same object the console script runs)."""
    return typer.main.get_command(app)


def _cell(text: str) -> str:
    return " ".join(text.split()).replace("|", "\\|")


def _default(param: click.Parameter) -> str:
    if param.required:
        return "required"
    value = param.default
    if value is None or value == () or (isinstance(param, click.Option) and param.is_flag):
        return "" if not value else "on"
    if isinstance(value, (list, tuple)):
        return " ".join(str(v) for v in value)
    return str(getattr(value, "value", value))


def _names(param: click.Parameter) -> str:
    if isinstance(param, click.Argument):
        return f"`{param.human_readable_name}`" + (" ..." if param.nargs == -1 else "")
    names = [*param.opts, *param.secondary_opts]
    return ", ".join(f"`{n}`" for n in names)


def command_section(name: str, command: click.Command) -> str:
    """One command's section: its help and a table of its arguments and options."""
    lines = [f"## `ngsim {name}`", "", _cell(command.help or ""), ""]
    rows = []
    for param in command.params:
        if param.name == "help":
            continue
        kind = "argument" if isinstance(param, click.Argument) else param.type.name
        help_text = getattr(param, "help", None) or ""
        rows.append(f"| {_names(param)} | {kind} | {_cell(_default(param))} | {_cell(help_text)} |")
    if rows:
        lines += ["| name | type | default | meaning |", "| --- | --- | --- | --- |", *rows, ""]
    return "\n".join(lines)


def cli_reference() -> str:
    """Every `ngsim` command with its arguments and options, in the app's order."""
    group = command_tree()
    context = click.Context(group)
    parts = [f"`ngsim` {_cell(group.help or '')}", ""]
    for name in group.list_commands(context):
        parts.append(command_section(name, group.get_command(context, name)))
    return "\n".join(parts)
