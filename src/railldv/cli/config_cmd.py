"""``railldv config``: show presets and resolved configurations."""

from __future__ import annotations

from typing import Annotated

import typer

from railldv.cli._common import SetOption, console, resolve_config
from railldv.config import SIMULATION_PRESET, preset_names

app = typer.Typer(help="Show presets and resolved configurations.", no_args_is_help=True)


@app.command("show")
def show(
    preset: Annotated[
        str | None, typer.Option("--preset", "-p", help="Preset to show (default vtrack).")
    ] = None,
    config: Annotated[str | None, typer.Option(
        "--config", "-c", help="Preset name or a TOML file (instead of --preset).")] = None,
    overrides: SetOption = None,
) -> None:
    """Print the resolved configuration as TOML (of --preset or --config, default vtrack)."""
    from railldv.errors import InvalidParameterError

    if preset is not None and config is not None:
        raise InvalidParameterError(
            f"give either --preset or --config, not both (got --preset {preset} and --config "
            f"{config}); --preset names an embedded preset, --config a preset or TOML file")
    source = preset or config or SIMULATION_PRESET
    console.print(resolve_config(source, overrides).to_toml(), end="", markup=False)


@app.command("presets")
def presets() -> None:
    """List the embedded presets."""
    for name in preset_names():
        console.print(name)
