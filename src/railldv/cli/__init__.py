"""The ``railldv`` command line.

Each command lives in its own module; this one builds the app and turns
railldv errors into one clear line and exit code 2 (never a traceback for a
user's mistake).
"""

from __future__ import annotations

import sys

import typer

from railldv.errors import RailLdvError

app = typer.Typer(
    name="railldv",
    help="Train-borne LDV measurement of railway track: simulate, separate, study, process.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)


def _register() -> None:
    from railldv.cli import (
        assess_cmd,
        bench_cmd,
        calibrate_cmd,
        campaign_cmd,
        config_cmd,
        import_cmd,
        process_cmd,
        query_cmd,
        separate_cmd,
        simulate_cmd,
        speckle_cmd,
        study_cmd,
        synth_cmd,
        validate_cmd,
    )

    app.command("study")(study_cmd.study)
    app.command("simulate")(simulate_cmd.simulate)
    app.command("speckle")(speckle_cmd.speckle)
    app.command("separate")(separate_cmd.separate)
    app.command("import")(import_cmd.import_recording)
    app.command("query")(query_cmd.query)
    app.add_typer(config_cmd.app, name="config")
    app.command("bench")(bench_cmd.bench)
    app.command("process")(process_cmd.process)
    app.command("synth-recording")(synth_cmd.synth_recording)
    app.command("validate")(validate_cmd.validate)
    app.command("calibrate")(calibrate_cmd.calibrate)
    app.command("assess")(assess_cmd.assess)
    app.command("campaign")(campaign_cmd.campaign)


def _print_version(value: bool) -> None:
    if value:
        from railldv.provenance import package_version

        typer.echo(package_version())
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", help="Print the version and exit.", callback=_print_version,
        is_eager=True,
    ),
) -> None:
    """Train-borne LDV measurement of railway track."""


_register()


def main(argv: list[str] | None = None) -> None:
    """Console-script entry point: railldv errors become one line and exit code 2."""
    from railldv.cli._common import err_console, styled

    try:
        app(args=argv)
    except RailLdvError as exc:
        err_console.print(styled("error:", "bold red", exc), highlight=False, soft_wrap=True)
        sys.exit(2)
    except KeyboardInterrupt:
        err_console.print(styled("interrupted", "bold red", ""))
        sys.exit(130)
