"""``railldv config``: show presets and resolved configurations."""

from __future__ import annotations

from typing import Annotated

import typer

from railldv.cli._common import ConfigOption, SetOption, console, resolve_config
from railldv.config import SIMULATION_PRESET, preset_names

app = typer.Typer(help="Show presets and resolved configurations.", no_args_is_help=True)


@app.command("show")
def show(
    preset: Annotated[
        str | None, typer.Option("--preset", "-p", help="Preset to show (default vtrack).")
    ] = None,
    config: ConfigOption = SIMULATION_PRESET,
    overrides: SetOption = None,
) -> None:
    """Print the resolved configuration as TOML."""
    source = preset if preset is not None else config
    console.print(resolve_config(source, overrides).to_toml(), end="", markup=False)


@app.command("presets")
def presets() -> None:
    """List the embedded presets."""
    for name in preset_names():
        console.print(name)
